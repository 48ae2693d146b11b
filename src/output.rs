//! The files a command writes. Before any work, [`Files::check`] makes
//! sure that every output can be written where it is named and that no
//! output names an input or another output. Every file is then written by
//! [`write_file`]: into a temporary file in the target's folder, synced,
//! then renamed over the target, so that a failed write (a full disk, an
//! I/O error, a second interrupt) leaves the old file as it was and never a
//! truncated one.

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

use anyhow::{Context, Result, bail};
use pomdp_core::format::folder_of;
use pomdp_core::{ModelFormat, Pomdp};

use crate::cli::shown;

/// Held while a file is being written; a second interrupt waits for it
/// before it exits (see [`crate::cli::interrupt_flag`]).
static WRITING: Mutex<()> = Mutex::new(());

/// Blocks until no file is being written and holds off further writes
/// while the guard lives.
pub fn writing() -> MutexGuard<'static, ()> {
    WRITING.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, synced
/// to disk, then renamed over it. The new file keeps the old one's
/// permissions, or gets the usual ones (`0o666` less the umask) when there
/// was none.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    let _guard = writing();
    let context = || format!("cannot write {}", shown(path));
    pomdp_core::write_atomically(path, bytes).with_context(context)
}

/// Writes a model file atomically, in the format its extension names
/// (`.pomdp`/`.POMDP`, `.pomdpx` or `.ron`), as [`pomdp_core::save_model`] writes it.
pub fn save_model(model: &Pomdp, path: &Path) -> Result<()> {
    let text = match ModelFormat::from_path(path)? {
        ModelFormat::Cassandra => pomdp_core::write_pomdp(model),
        ModelFormat::Ron => pomdp_core::write_ron(model)?,
        ModelFormat::Pomdpx => pomdp_core::write_pomdpx(model),
    };
    write_file(path, text.as_bytes())
}

/// Creates a folder for outputs and its missing parents.
pub fn create_folder(dir: &Path) -> Result<()> {
    fs::create_dir_all(dir).with_context(|| format!("cannot create the folder {}", shown(dir)))
}

/// A command's inputs and outputs, checked together before any work.
#[derive(Debug, Default)]
pub struct Files {
    inputs: Vec<PathBuf>,
    outputs: Vec<PathBuf>,
    /// Output folders that the command creates when they are missing.
    folders: Vec<PathBuf>,
}

/// What a path names once symbolic links, `.` and the current folder are
/// resolved, for a path that may not exist yet: the canonical form of its
/// longest existing part, followed by the rest.
fn identity(path: &Path) -> PathBuf {
    let Ok(absolute) = std::path::absolute(path) else {
        return path.to_path_buf();
    };
    let mut existing = absolute.as_path();
    let mut rest = Vec::new();
    loop {
        if let Ok(canonical) = existing.canonicalize() {
            return rest.iter().rev().fold(canonical, |p, name| p.join(name));
        }
        match (existing.parent(), existing.file_name()) {
            (Some(parent), Some(name)) => {
                rest.push(name.to_os_string());
                existing = parent;
            }
            _ => return absolute,
        }
    }
}

/// Whether two existing paths are one file (hard links included).
#[cfg(unix)]
fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (fs::metadata(a), fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn same_file(_: &Path, _: &Path) -> bool {
    false
}

/// Checks that a file can be created in `dir` by creating one and removing
/// it again.
fn check_writable_folder(dir: &Path) -> Result<()> {
    tempfile::Builder::new()
        .prefix(".pomdp-write-check.")
        .tempfile_in(dir)
        .with_context(|| format!("cannot write in the folder {}", shown(dir)))?;
    Ok(())
}

impl Files {
    /// No inputs or outputs yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// A file the command reads.
    pub fn input(mut self, path: impl AsRef<Path>) -> Self {
        self.inputs.push(path.as_ref().to_path_buf());
        self
    }

    /// A file the command writes; its folder must exist.
    pub fn output(mut self, path: impl AsRef<Path>) -> Self {
        self.outputs.push(path.as_ref().to_path_buf());
        self
    }

    /// Files named `names` that the command writes in `dir`, a folder it
    /// creates if it is missing.
    pub fn outputs_in(mut self, dir: &Path, names: &[&str]) -> Self {
        self.folders.push(dir.to_path_buf());
        self.outputs.extend(names.iter().map(|n| dir.join(n)));
        self
    }

    /// Fails, naming the file, if an output is also an input or another
    /// output, is a folder or read-only, or lies in a folder that is
    /// missing or cannot be written.
    pub fn check(&self) -> Result<()> {
        let inputs: Vec<PathBuf> = self.inputs.iter().map(|p| identity(p)).collect();
        let mut seen: Vec<PathBuf> = Vec::new();
        for (out, id) in self.outputs.iter().map(|p| (p, identity(p))) {
            for (input, input_id) in self.inputs.iter().zip(&inputs) {
                if id == *input_id || same_file(out, input) {
                    bail!(
                        "refusing to write {}: it is the input {}; name another output",
                        shown(out),
                        shown(input)
                    );
                }
            }
            if seen.contains(&id) {
                bail!("two outputs name {}; name each output once", shown(out));
            }
            seen.push(id);
            if let Ok(meta) = fs::metadata(out) {
                if meta.is_dir() {
                    bail!("cannot write {}: it is a folder", shown(out));
                }
                if meta.permissions().readonly() {
                    bail!("cannot write {}: it is read-only", shown(out));
                }
            }
        }
        let mut checked: Vec<PathBuf> = Vec::new();
        for out in &self.outputs {
            let dir = folder_of(out);
            let creatable = self.folders.iter().any(|f| f == dir);
            // A folder the command creates: the nearest existing ancestor
            // must take it.
            let mut target = dir;
            if creatable {
                while !target.exists() {
                    match target.parent() {
                        Some(p) if !p.as_os_str().is_empty() => target = p,
                        _ => {
                            target = Path::new(".");
                            break;
                        }
                    }
                }
            }
            if checked.iter().any(|c| c == target) {
                continue;
            }
            match fs::metadata(target) {
                Ok(meta) if meta.is_dir() => check_writable_folder(target)?,
                Ok(_) => bail!("cannot write {}: {} is not a folder", shown(out), shown(target)),
                Err(_) => bail!(
                    "cannot write {}: the folder {} does not exist",
                    shown(out),
                    shown(target)
                ),
            }
            checked.push(target.to_path_buf());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_output_that_names_an_input_is_refused_before_it_exists_too() {
        let dir = tempfile::tempdir().unwrap();
        let model = dir.path().join("m.ron");
        fs::write(&model, "x").unwrap();
        // The same file by another spelling.
        let other = dir.path().join(".").join("m.ron");
        let e = Files::new().input(&model).output(&other).check().unwrap_err();
        assert!(e.to_string().starts_with("refusing to write"), "{e}");
        // Through a symbolic link to the folder, the file not yet there.
        #[cfg(unix)]
        {
            let link = dir.path().join("link");
            std::os::unix::fs::symlink(dir.path(), &link).unwrap();
            let input = dir.path().join("later.ron");
            let e = Files::new()
                .input(&input)
                .output(link.join("later.ron"))
                .check()
                .unwrap_err();
            assert!(e.to_string().contains("it is the input"), "{e}");
        }
        let e = Files::new()
            .outputs_in(dir.path(), &["a.csv"])
            .output(dir.path().join("a.csv"))
            .check()
            .unwrap_err();
        assert!(e.to_string().starts_with("two outputs name"), "{e}");
        Files::new()
            .input(&model)
            .output(dir.path().join("p.policy"))
            .check()
            .unwrap();
    }

    #[test]
    fn missing_folders_are_errors_unless_the_command_creates_them() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("no").join("such");
        let e = Files::new().output(missing.join("p.policy")).check().unwrap_err();
        assert!(e.to_string().contains("does not exist"), "{e}");
        Files::new().outputs_in(&missing, &["results.csv"]).check().unwrap();
        assert!(!missing.exists(), "the check creates nothing");
        let e = Files::new().output(dir.path()).check().unwrap_err();
        assert!(e.to_string().ends_with("it is a folder"), "{e}");
    }

    #[test]
    fn atomic_writes_replace_the_file_and_leave_no_temporary_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.csv");
        write_file(&path, b"old").unwrap();
        write_file(&path, b"new").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"new");
        let names: Vec<_> = fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["out.csv"]);
        // A write that cannot start keeps the old file.
        let e = write_file(&dir.path().join("missing").join("x"), b"x").unwrap_err();
        assert!(format!("{e:#}").contains("cannot write"), "{e:#}");
        assert_eq!(fs::read(&path).unwrap(), b"new");
    }
}
