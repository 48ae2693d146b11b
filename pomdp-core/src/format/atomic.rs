//! Writing a file all at once or not at all.

use std::path::Path;

/// The folder a file name lies in: its parent, or `.` for a bare name.
pub fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// Writes `bytes` to `path` atomically: into a temporary file in the same
/// folder (so that the rename stays on one file system), synced to disk,
/// then renamed over `path`. On any failure (a full disk, a folder that is
/// not there) the temporary file is removed and what `path` held before is
/// untouched, so a reader never sees a truncated file. The new file keeps
/// the permissions of the one it replaces, or gets those of a new file
/// (`0o666` less the umask) when there was none, not the owner-only ones of
/// a temporary file.
///
/// Every writer of the toolkit ([`crate::save_model`], the policy writers,
/// the command line's outputs) goes through it.
///
/// # Examples
///
/// ```
/// let dir = std::env::temp_dir().join(format!("write-atomically-{}", std::process::id()));
/// std::fs::create_dir_all(&dir)?;
/// let path = dir.join("notes.txt");
/// pomdp_core::write_atomically(&path, b"first")?;
/// pomdp_core::write_atomically(&path, b"second")?;
/// assert_eq!(std::fs::read(&path)?, b"second");
/// // A folder that is not there: an error, and nothing is written.
/// assert!(pomdp_core::write_atomically(dir.join("absent/notes.txt"), b"x").is_err());
/// std::fs::remove_dir_all(&dir)?;
/// # Ok::<(), std::io::Error>(())
/// ```
pub fn write_atomically(path: impl AsRef<Path>, bytes: &[u8]) -> std::io::Result<()> {
    write_atomically_with(path, |w| w.write_all(bytes))
}

/// [`write_atomically`] for a file made by `write` as it goes, through a
/// buffer, so that a large file is never held whole in memory. `write`'s
/// error, or an I/O error (`E: From<std::io::Error>`), leaves `path` as it
/// was.
///
/// # Examples
///
/// ```
/// use std::io::Write;
///
/// let path = std::env::temp_dir().join(format!("write-atomically-with-{}.txt", std::process::id()));
/// pomdp_core::write_atomically_with(&path, |w| (0..3).try_for_each(|i| writeln!(w, "line {i}")))?;
/// assert_eq!(std::fs::read_to_string(&path)?, "line 0\nline 1\nline 2\n");
/// std::fs::remove_file(&path)?;
/// # Ok::<(), std::io::Error>(())
/// ```
pub fn write_atomically_with<E: From<std::io::Error>>(
    path: impl AsRef<Path>,
    write: impl FnOnce(&mut dyn std::io::Write) -> Result<(), E>,
) -> Result<(), E> {
    let path = path.as_ref();
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let prefix = format!(".{name}.");
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(".tmp");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let permissions =
            std::fs::metadata(path).map_or_else(|_| std::fs::Permissions::from_mode(0o666), |m| m.permissions());
        builder.permissions(permissions);
    }
    let file = builder.tempfile_in(folder_of(path))?;
    let mut buffered = std::io::BufWriter::with_capacity(1 << 16, file);
    write(&mut buffered)?;
    let file = buffered.into_inner().map_err(std::io::IntoInnerError::into_error)?;
    file.as_file().sync_all()?;
    file.persist(path).map_err(|e| e.error)?;
    Ok(())
}
