//! Where the shared benchmark models live.
//!
//! Their licences forbid copying them into the project, so tests and
//! benchmarks look them up at run time: the folder named by the environment
//! variable `POMDP_CORPUS`, or else `../shared/pomdp-files` beside the
//! workspace root.
//!
//! A helper of the workspace's own tests and benchmarks, compiled only with
//! the `corpus` feature, which they enable as a dev-dependency; it is not
//! part of the library's API.

use std::path::PathBuf;

/// The environment variable that names the corpus folder.
pub const CORPUS_ENV: &str = "POMDP_CORPUS";

/// The corpus folder, if it exists: the folder that `POMDP_CORPUS` names
/// when the variable is set (and `None` if that is not a folder, with no
/// fallback), else `../shared/pomdp-files` relative to the workspace root,
/// located from where `pomdp-core` was compiled.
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

/// A file of the corpus by its file name (`"tiger.95.POMDP"`), if the
/// corpus and the file exist.
pub fn corpus_file(name: &str) -> Option<PathBuf> {
    corpus_dir().map(|d| d.join(name)).filter(|p| p.is_file())
}

/// One row of the first table of the corpus's `REFERENCE.md`: the bounds an
/// established solver (SARSOP) reached at the start belief.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceBounds {
    /// The model's file name in the corpus, as in [`corpus_file`].
    pub file: String,
    /// Number of states the table gives.
    pub states: usize,
    /// Number of actions the table gives.
    pub actions: usize,
    /// Number of observations the table gives.
    pub observations: usize,
    /// The model's discount factor.
    pub discount: f64,
    /// SARSOP's lower bound on the optimal value at the start belief.
    pub lower: f64,
    /// SARSOP's upper bound on the optimal value at the start belief.
    pub upper: f64,
    /// The exact optimum, where the table gives one.
    pub exact: Option<f64>,
}

/// The reference bounds of the corpus files, in table order, if the corpus
/// and its `REFERENCE.md` are there. A row counts when its first cell names
/// a `.pomdp` file (any case) and it has at least nine cells: file, the
/// three sizes, discount, lower and upper bound, a cell that is skipped (how
/// the run stopped), and the exact value, which may be empty. Rows that do
/// not parse are skipped.
pub fn reference_bounds() -> Option<Vec<ReferenceBounds>> {
    let text = std::fs::read_to_string(corpus_dir()?.join("REFERENCE.md")).ok()?;
    let rows = text
        .lines()
        .filter_map(|line| {
            let cells: Vec<&str> = line.trim().trim_matches('|').split('|').map(str::trim).collect();
            if cells.len() < 9 || !cells[0].to_ascii_lowercase().ends_with("pomdp") {
                return None;
            }
            Some(ReferenceBounds {
                file: cells[0].to_string(),
                states: cells[1].parse().ok()?,
                actions: cells[2].parse().ok()?,
                observations: cells[3].parse().ok()?,
                discount: cells[4].parse().ok()?,
                lower: cells[5].parse().ok()?,
                upper: cells[6].parse().ok()?,
                exact: cells.get(8).and_then(|c| c.parse().ok()),
            })
        })
        .collect();
    Some(rows)
}
