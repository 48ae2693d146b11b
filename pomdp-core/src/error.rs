//! The one error type of `pomdp-core`.

use std::path::PathBuf;

/// Everything that can go wrong in `pomdp-core`.
///
/// Parse errors carry `FILE:LINE:COLUMN` so that a user can jump to the
/// offending token; validation errors name the matrix, action and row.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A model file could not be read as text of the expected grammar.
    #[error("{file}:{line}:{column}: {message}")]
    Parse {
        file: String,
        line: usize,
        column: usize,
        message: String,
    },

    /// A row of a stochastic matrix does not sum to one within tolerance.
    #[error("{matrix} for action `{action}`, {row_kind} `{row}` sums to {sum}, expected 1 (within {tolerance:e})")]
    RowSum {
        matrix: &'static str,
        action: String,
        row_kind: &'static str,
        row: String,
        sum: f64,
        tolerance: f64,
    },

    /// A probability is negative, above one, or not finite.
    #[error("{what} is {value}, which is not a probability in [0, 1]")]
    ProbabilityOutOfRange { what: String, value: f64 },

    /// A reward or other real quantity is NaN or infinite.
    #[error("{what} is {value}, which is not finite")]
    NotFinite { what: String, value: f64 },

    /// The discount is not in (0, 1].
    #[error("discount {0} is outside (0, 1]")]
    Discount(f64),

    /// Two parts of a model disagree on a size.
    #[error("{what} has size {found}, expected {expected}")]
    SizeMismatch {
        what: String,
        expected: usize,
        found: usize,
    },

    /// The start belief does not sum to one within tolerance.
    #[error("start belief sums to {sum}, expected 1 (within {tolerance:e})")]
    StartBelief { sum: f64, tolerance: f64 },

    /// A namespace is empty or holds the same name twice.
    #[error("{kind}: {message}")]
    Names { kind: &'static str, message: String },

    /// A state, action or observation name or index that the model lacks.
    #[error("unknown {kind} `{name}`")]
    UnknownName { kind: &'static str, name: String },

    /// A belief vector that is not a probability distribution.
    #[error("invalid belief: {0}")]
    Belief(String),

    /// The observation cannot occur after the action from the belief, so the
    /// posterior is undefined.
    #[error("observation `{observation}` has probability zero after action `{action}` from this belief")]
    ZeroProbabilityObservation { action: String, observation: String },

    /// A parameter outside its allowed range.
    #[error("invalid parameter `{name}`: {message}")]
    InvalidParameter { name: &'static str, message: String },

    /// A file name whose extension names no supported format.
    #[error("{path}: unsupported extension; expected {expected}")]
    UnsupportedExtension { path: PathBuf, expected: &'static str },

    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },

    /// Serialising to RON failed.
    #[error("cannot serialise to RON: {0}")]
    RonWrite(String),
}

/// Result alias for `pomdp-core`.
pub type Result<T, E = Error> = std::result::Result<T, E>;
