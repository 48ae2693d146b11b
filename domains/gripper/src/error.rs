//! The one error type of `pomdp-gripper`.

use pomdp_core::{InvalidParameter, SourcePos};

/// Everything that can go wrong in the gripper domain.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A configuration parameter outside its range.
    #[error("invalid gripper configuration: `{}`: {}", .0.name, .0.message)]
    InvalidConfig(pomdp_core::InvalidParameter),

    /// A parameter of one section of the configuration (`scenes`,
    /// `actions`, `estimation`, `exploration`, `position`, `trials`,
    /// `solve`, `pads`) outside its range, or the trials' seed equal to an
    /// estimate's. Displayed as `` `section.field`: message ``.
    #[error("invalid gripper configuration: `{section}.{field}`: {message}")]
    InvalidSection {
        /// The section's name in the RON file, such as `"scenes"`.
        section: &'static str,
        /// The field's name within the section, such as `"size"`.
        field: &'static str,
        /// What is wrong with the value.
        message: String,
    },

    /// A RON file (a configuration, dynamics or an estimate) that is not
    /// valid RON of the expected shape.
    #[error("{pos}: {message}")]
    Parse {
        /// The file, line and column where RON reported the error.
        pos: SourcePos,
        /// RON's description of the error.
        message: String,
    },

    /// The simulator could not find a configuration (never a NaN result).
    #[error("simulation failed: {0}")]
    Simulation(String),

    /// A Monte Carlo estimate whose simulations failed too often for its
    /// counts to mean anything: more than [`MAX_FAILED_FRACTION`] of its
    /// scenes failed before their first action, or of its simulated actions
    /// failed. `reason` is the first failure's message, in scene order.
    #[error(
        "the estimate is meaningless: {failed} of {attempted} {what} failed (more than {}%); the first failure: {reason}",
        MAX_FAILED_FRACTION * 100.0
    )]
    FailedEstimate {
        /// What failed: `"scenes"` (before their first action) or
        /// `"simulated actions"`.
        what: &'static str,
        /// How many of them failed.
        failed: u64,
        /// How many were attempted.
        attempted: u64,
        /// The first failure's message.
        reason: String,
    },

    /// An error from the model layer (`pomdp-core`): an invalid POMDP, a
    /// belief update or an evaluation.
    #[error(transparent)]
    Core(#[from] pomdp_core::Error),

    /// An error from a solver (`pomdp-solvers`): unknown names or
    /// parameters, or a failed solve.
    #[error(transparent)]
    Solver(#[from] pomdp_solvers::Error),
}

/// The largest fraction of an estimate's scenes, or of its simulated
/// actions, that may fail before the estimate is an error
/// ([`Error::FailedEstimate`]): one half.
pub const MAX_FAILED_FRACTION: f64 = 0.5;

/// A number for an error message: as Rust prints it when that takes at
/// most ten characters, else in scientific notation, so that a value such as `1e300` read from a
/// file is echoed as `1e300` and not as 301 digits.
///
/// # Examples
///
/// ```
/// use pomdp_gripper::error::Number;
///
/// assert_eq!(Number(0.005).to_string(), "0.005");
/// assert_eq!(Number(1e300).to_string(), "1e300");
/// assert_eq!(Number(-1.4e-8).to_string(), "-1.4e-8");
/// assert_eq!(Number(-86400.0).to_string(), "-86400");
/// assert_eq!(Number(f64::NAN).to_string(), "NaN");
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Number(pub f64);

impl std::fmt::Display for Number {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let plain = self.0.to_string();
        if plain.len() <= 10 {
            f.write_str(&plain)
        } else {
            write!(f, "{:e}", self.0)
        }
    }
}

/// Reads any of the crate's RON files into `T`; `file` names the source in
/// errors, which carry the file, line and column of a syntax error
/// ([`Error::Parse`]).
///
/// # Examples
///
/// ```
/// use pomdp_gripper::error::{Error, from_ron};
///
/// let pair: (f64, f64) = from_ron("(0.01, 0.03)", "size.ron")?;
/// assert_eq!(pair, (0.01, 0.03));
/// // A bad value on the second line is reported there.
/// let e = from_ron::<(f64, f64)>("(0.01,\n oops)", "size.ron").unwrap_err();
/// assert!(matches!(e, Error::Parse { ref pos, .. } if pos.line == 2));
/// # Ok::<(), Error>(())
/// ```
pub fn from_ron<T: serde::de::DeserializeOwned>(text: &str, file: &str) -> Result<T> {
    ron::from_str(text).map_err(|e| Error::Parse {
        pos: SourcePos::of_ron(file, &e),
        message: tidy(&e.code.to_string()),
    })
}

/// Longest token, in characters, that a message quotes whole (see
/// [`tidy`]).
const LONGEST_TOKEN: usize = 40;

/// A message that quotes what a user wrote, made safe to print: control
/// characters escaped (as `\u{7}`), and every token between backticks
/// longer than 40 characters cut to its first 40, with its length after it.
///
/// # Examples
///
/// ```
/// use pomdp_gripper::error::tidy;
///
/// assert_eq!(tidy("unknown field `l3`"), "unknown field `l3`");
/// assert_eq!(tidy("found `a\u{7}b`"), "found `a\\u{7}b`");
/// let long = format!("unknown field `{}`, expected `l2`", "x".repeat(100));
/// let cut = format!("unknown field `{}...` (100 characters), expected `l2`", "x".repeat(40));
/// assert_eq!(tidy(&long), cut);
/// ```
pub fn tidy(message: &str) -> String {
    let mut out = String::new();
    let mut note: Option<String> = None;
    for (k, part) in message.split('`').enumerate() {
        if k > 0 {
            out.push('`');
            out.extend(note.take());
        }
        let length = part.chars().count();
        let cut = k % 2 == 1 && length > LONGEST_TOKEN;
        for c in part.chars().take(if cut { LONGEST_TOKEN } else { length }) {
            if c.is_control() {
                out.extend(c.escape_default());
            } else {
                out.push(c);
            }
        }
        if cut {
            out.push_str("...");
            note = Some(format!(" ({length} characters)"));
        }
    }
    out.extend(note);
    out
}

/// Names the configuration section of a field error: maps
/// [`Error::InvalidConfig`] for `field` to [`Error::InvalidSection`] for
/// `section.field`, and passes every other error through. Used as
/// `params.check().map_err(in_section("scenes"))`.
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
