//! The one error type of `pomdp-gripper`.

use pomdp_core::{InvalidParameter, SourcePos};

/// Everything that can go wrong in the gripper domain.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A configuration parameter outside its range.
    #[error("invalid gripper configuration: `{}`: {}", .0.name, .0.message)]
    InvalidConfig(pomdp_core::InvalidParameter),

    /// A parameter of one section of the configuration (scenes, actions,
    /// estimation, trials, pads) outside its range.
    #[error("invalid gripper configuration: `{section}.{field}`: {message}")]
    InvalidSection {
        section: &'static str,
        field: &'static str,
        message: String,
    },

    /// A configuration file that is not valid RON of the expected shape.
    #[error("{pos}: {message}")]
    Parse { pos: SourcePos, message: String },

    /// The simulator could not find a configuration (never a NaN result).
    #[error("simulation failed: {0}")]
    Simulation(String),

    /// An error from the model layer.
    #[error(transparent)]
    Core(#[from] pomdp_core::Error),

    /// An error from a solver.
    #[error(transparent)]
    Solver(#[from] pomdp_solvers::Error),
}

/// Reads any of the crate's RON files, with the file, line and column of a
/// syntax error.
pub fn from_ron<T: serde::de::DeserializeOwned>(text: &str, file: &str) -> Result<T> {
    ron::from_str(text).map_err(|e| Error::Parse {
        pos: SourcePos::of_ron(file, &e),
        message: e.code.to_string(),
    })
}

/// Names the configuration section of a field error.
pub fn in_section(section: &'static str) -> impl Fn(Error) -> Error {
    move |e| match e {
        Error::InvalidConfig(InvalidParameter { name: field, message }) => Error::InvalidSection {
            section,
            field,
            message,
        },
        other => other,
    }
}

/// Result alias for `pomdp-gripper`.
pub type Result<T, E = Error> = std::result::Result<T, E>;
