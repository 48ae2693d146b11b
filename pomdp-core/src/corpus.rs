//! Where the shared benchmark models live.
//!
//! Their licences forbid copying them into the project, so tests and
//! benchmarks look them up at run time: the folder named by the environment
//! variable `POMDP_CORPUS`, or else `../shared/pomdp-files` beside the
//! workspace root.

use std::path::PathBuf;

/// The environment variable that names the corpus folder.
pub const CORPUS_ENV: &str = "POMDP_CORPUS";

/// The corpus folder, if it exists.
pub fn corpus_dir() -> Option<PathBuf> {
    if let Some(dir) = std::env::var_os(CORPUS_ENV) {
        let dir = PathBuf::from(dir);
        return dir.is_dir().then_some(dir);
    }
    // pomdp-core sits one level below the workspace root.
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let dir = root.join("..").join("shared").join("pomdp-files");
    dir.is_dir().then_some(dir)
}

/// A file of the corpus, if the corpus and the file exist.
pub fn corpus_file(name: &str) -> Option<PathBuf> {
    corpus_dir().map(|d| d.join(name)).filter(|p| p.is_file())
}
