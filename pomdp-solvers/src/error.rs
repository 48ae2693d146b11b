//! The one error type of `pomdp-solvers`.

use std::path::PathBuf;

use pomdp_core::{SourcePos, UnsupportedExtension};

use crate::policy::BoundKind;

/// Everything that can go wrong in a solver or a policy file.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An undiscounted model without a finite horizon.
    #[error("the model is undiscounted (discount 1): give a finite horizon")]
    NeedsHorizon,

    /// A solver parameter outside its range.
    #[error(transparent)]
    InvalidParameter(#[from] pomdp_core::InvalidParameter),

    /// A policy file that does not fit the expected grammar or the model.
    #[error("{pos}: {message}")]
    PolicyFile {
        /// The file's name and the 1-based line and column of the fault.
        pos: SourcePos,
        /// What is wrong there.
        message: String,
    },

    /// A policy whose vectors do not fit the model.
    #[error("policy does not fit the model: {0}")]
    PolicyMismatch(String),

    /// A policy was assumed to bound its value one way
    /// ([`crate::AlphaVectorPolicy::assuming`]) but records another.
    #[error("the policy marks its vectors' bound as `{recorded}`, not `{assumed}`")]
    BoundConflict {
        /// What the policy records.
        recorded: BoundKind,
        /// What the caller assumed.
        assumed: BoundKind,
    },

    /// A file name whose extension names no policy format.
    #[error("{}: unsupported policy extension; expected {}", .0.path.display(), .0.expected())]
    UnsupportedExtension(UnsupportedExtension),

    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file being read or written.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },

    /// An error from the model layer (for example a belief update).
    #[error(transparent)]
    Core(#[from] pomdp_core::Error),
}

/// Result alias for `pomdp-solvers`.
pub type Result<T, E = Error> = std::result::Result<T, E>;
