//! The one error type of `pomdp-solvers`.

use std::path::PathBuf;

use pomdp_core::{SourcePos, UnsupportedExtension};

use crate::fingerprint::{ModelDifference, ModelFingerprint, hex_hash};
use crate::policy::BoundKind;

/// Everything that can go wrong in a solver or a policy file.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An undiscounted model without a finite horizon.
    #[error("the model is undiscounted (discount 1): give a finite horizon")]
    NeedsHorizon,

    /// A model whose values would overflow the solvers' arithmetic: its
    /// largest reward times the horizon's factor (`1 / (1 - gamma)`, or the
    /// number of steps) exceeds [`crate::horizon::VALUE_LIMIT`].
    #[error(
        "R({state}, {action}) = {reward:e} is too large: values reach |R| {over} = {scale:e}, beyond {limit:e}, where the solvers' sums of values overflow; scale the rewards down",
        limit = crate::horizon::VALUE_LIMIT
    )]
    ValueOverflow {
        /// The state of the largest reward (its name, or `state N`).
        state: String,
        /// The action of the largest reward (its name, or `action N`).
        action: String,
        /// The reward.
        reward: f64,
        /// How the largest value follows from it: `/ (1 - discount 0.95)`,
        /// `x 100 steps`.
        over: String,
        /// The product, the largest value the model implies.
        scale: f64,
    },

    /// A solver's bound or vector became NaN or infinite during a run:
    /// its arithmetic overflowed, and its result is no bound.
    #[error("{what} is {value} after iteration {iteration} (0: the set-up): the solver's arithmetic overflowed")]
    NonFinite {
        /// What went non-finite: `upper bound at b0`, `entry 3 of vector 7`.
        what: String,
        /// The iteration after which it was seen (0 for the set-up).
        iteration: usize,
        /// The value, NaN or infinite.
        value: f64,
    },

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

    /// A policy's recorded model ([`crate::AlphaVectorPolicy::model`]) is
    /// not the model it is used on.
    #[error("{}", other_model(*.differs, .recorded, .model))]
    OtherModel {
        /// What differs first: the sizes, the names or the numbers.
        differs: ModelDifference,
        /// The fingerprint the policy records.
        recorded: ModelFingerprint,
        /// The fingerprint of the model it is used on.
        model: ModelFingerprint,
    },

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

    /// Reading or writing a file failed: what the crate's own file
    /// functions ([`crate::read_policy`], [`crate::write_policy`]) report.
    /// Displayed as the path alone; the operating system's error is its
    /// [`source`](std::error::Error::source), so that a chain of causes
    /// (`{:#}` of `anyhow`) shows each once.
    #[error("{}", .path.display())]
    Io {
        /// The file being read or written.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },

    /// An I/O error that names no file: what `?` makes of a
    /// [`std::io::Error`] in a function returning this crate's errors.
    /// Displayed as the I/O error itself.
    #[error(transparent)]
    IoWithoutPath(#[from] std::io::Error),

    /// An error from the model layer (for example a belief update).
    #[error(transparent)]
    Core(#[from] pomdp_core::Error),
}

/// Result alias for `pomdp-solvers`.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// The message of [`Error::OtherModel`].
fn other_model(differs: ModelDifference, recorded: &ModelFingerprint, model: &ModelFingerprint) -> String {
    let part = match differs {
        ModelDifference::Sizes => {
            return format!(
                "the policy was computed for a model of {}, not this one of {}",
                recorded.sizes(),
                model.sizes()
            );
        }
        ModelDifference::Names => format!(
            "other names of states, actions or observations (names hash {}, this model's {})",
            hex_hash::format(recorded.names),
            hex_hash::format(model.names)
        ),
        ModelDifference::Numbers => format!(
            "the same names but other numbers: discount, start belief, transitions, observations or rewards (numbers hash {}, this model's {})",
            hex_hash::format(recorded.numbers),
            hex_hash::format(model.numbers)
        ),
    };
    format!("the policy was computed for another model of the same sizes, with {part}")
}

/// Characters of a user's token that a message echoes; a longer token is
/// cut there and marked with `...`.
const ECHO_CHARS: usize = 40;

/// A token from a user's file as an error message shows it: at most
/// [`ECHO_CHARS`] characters, with control characters escaped (`\n`,
/// `\u{7f}`), so that a message stays on one line and short whatever the
/// file holds.
pub(crate) fn echo(token: &str) -> String {
    let mut out = String::new();
    for (i, c) in token.chars().enumerate() {
        if i == ECHO_CHARS {
            out.push_str("...");
            break;
        }
        if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn echoed_tokens_are_short_and_on_one_line() {
        assert_eq!(echo("24.5"), "24.5");
        assert_eq!(echo("a\tb\nc\u{7f}"), "a\\tb\\nc\\u{7f}");
        let long = "x".repeat(100);
        assert_eq!(echo(&long), format!("{}...", "x".repeat(ECHO_CHARS)));
        // Characters, not bytes: a multi-byte name is not cut inside a character.
        assert_eq!(echo(&"é".repeat(41)), format!("{}...", "é".repeat(40)));
    }

    #[test]
    fn question_mark_turns_an_io_error_into_one_without_a_path() {
        fn read_vectors(text: &mut dyn std::io::Read) -> Result<usize> {
            let mut buffer = String::new();
            text.read_to_string(&mut buffer)?;
            Ok(crate::policy_file::parse_alpha(&buffer, "<stdin>")?.alphas.len())
        }
        assert_eq!(read_vectors(&mut "0\n1 2\n\n1\n2 1\n".as_bytes()).unwrap(), 2);
        let e = read_vectors(&mut &b"0\n\xff"[..]).unwrap_err();
        assert!(
            matches!(&e, Error::IoWithoutPath(io) if io.kind() == std::io::ErrorKind::InvalidData),
            "{e:?}"
        );
        let e: Error = std::io::Error::other("disk on fire").into();
        assert_eq!(e.to_string(), "disk on fire");
        // The crate's own file functions keep the path.
        let absent = std::env::temp_dir().join(format!("pomdp-solvers-{}-absent", std::process::id()));
        let e = crate::read_policy(absent.join("p.alpha")).unwrap_err();
        assert!(
            matches!(&e, Error::Io { path, .. } if path.ends_with("p.alpha")),
            "{e:?}"
        );
        // Shown as the path; the OS error is the source, so that a chain
        // of causes names each once.
        assert_eq!(e.to_string(), absent.join("p.alpha").display().to_string());
        let source = std::error::Error::source(&e).map(|s| s.to_string()).unwrap_or_default();
        assert!(source.contains("os error 2"), "{source}");
    }
}
