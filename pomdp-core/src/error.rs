//! The one error type of `pomdp-core`, and the two parts of an error that
//! every crate of the toolkit shares: where in a file a reader stopped
//! ([`SourcePos`]) and which extensions a file name may have
//! ([`UnsupportedExtension`]). Sharing them keeps every reader's messages in
//! one form, `FILE:LINE:COLUMN: message`.

use std::fmt;
use std::path::PathBuf;

/// A place in a text file: the file's name as given to the reader, and the
/// 1-based line and column. Columns count characters, not bytes, so that an
/// accented name earlier on the line does not shift them.
#[derive(Debug, Clone, PartialEq, Eq, Hash, serde::Serialize)]
pub struct SourcePos {
    pub file: String,
    pub line: usize,
    pub column: usize,
}

impl SourcePos {
    pub fn new(file: impl Into<String>, line: usize, column: usize) -> Self {
        Self {
            file: file.into(),
            line,
            column,
        }
    }

    /// The position of byte `offset` of `text`. Readers such as XML parsers
    /// report byte offsets that may fall inside a multi-byte character or
    /// past the end; those count as the character's start and as the end.
    pub fn at_offset(file: impl Into<String>, text: &str, offset: usize) -> Self {
        let mut end = offset.min(text.len());
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        let prefix = &text[..end];
        let line = prefix.matches('\n').count() + 1;
        let column = prefix.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        Self::new(file, line, column)
    }

    /// Where a RON syntax or shape error starts.
    pub fn of_ron(file: impl Into<String>, error: &ron::error::SpannedError) -> Self {
        Self::new(file, error.span.start.line, error.span.start.col)
    }
}

impl fmt::Display for SourcePos {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.file, self.line, self.column)
    }
}

/// A file name whose extension names none of the formats accepted for it,
/// as [`crate::format::by_extension`] finds it. Each crate wraps it in its
/// own error, which says what kind of file was expected.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UnsupportedExtension {
    pub path: PathBuf,
    /// The accepted extensions, without the dot, in the order given.
    pub accepted: Vec<&'static str>,
}

impl UnsupportedExtension {
    /// The accepted extensions for a message: `.svg or .png`,
    /// `.alpha, .policy or .ron`.
    pub fn expected(&self) -> String {
        let dotted: Vec<String> = self.accepted.iter().map(|e| format!(".{e}")).collect();
        match dotted.split_last() {
            None => "no extension at all".to_string(),
            Some((last, [])) => last.clone(),
            Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
        }
    }
}

/// Everything that can go wrong in `pomdp-core`.
///
/// Parse errors carry `FILE:LINE:COLUMN` so that a user can jump to the
/// offending token; validation errors name the matrix, action and row.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A model file could not be read as text of the expected grammar.
    #[error("{pos}: {message}")]
    Parse { pos: SourcePos, message: String },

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
    #[error(transparent)]
    InvalidParameter(#[from] InvalidParameter),

    /// A file name whose extension names no supported format.
    #[error("{}: unsupported extension; expected {}", .0.path.display(), .0.expected())]
    UnsupportedExtension(UnsupportedExtension),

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

impl Error {
    /// A parse error at `pos`.
    pub fn parse(pos: SourcePos, message: impl Into<String>) -> Self {
        Self::Parse {
            pos,
            message: message.into(),
        }
    }
}

/// A parameter outside its allowed range: which one, and what is wrong.
/// Every crate of the project reports bad parameters with it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("invalid parameter `{name}`: {message}")]
pub struct InvalidParameter {
    /// The parameter (a field or option name).
    pub name: &'static str,
    pub message: String,
}

impl InvalidParameter {
    pub fn new(name: &'static str, message: impl Into<String>) -> Self {
        Self {
            name,
            message: message.into(),
        }
    }
}

/// Result alias for `pomdp-core`.
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_become_lines_and_character_columns() {
        let text = "ab\ncdé\nx";
        let at = |offset| {
            let p = SourcePos::at_offset("f", text, offset);
            (p.line, p.column)
        };
        assert_eq!(at(0), (1, 1));
        assert_eq!(at(2), (1, 3));
        assert_eq!(at(3), (2, 1));
        // `é` takes bytes 5 and 6: inside it counts as its start, after it
        // as one column further.
        assert_eq!(at(6), (2, 3));
        assert_eq!(at(7), (2, 4));
        assert_eq!(at(8), (3, 1));
        assert_eq!(at(100), (3, 2));
    }

    #[test]
    fn positions_and_parse_errors_print_as_file_line_column() {
        let pos = SourcePos::new("m.pomdp", 12, 7);
        assert_eq!(pos.to_string(), "m.pomdp:12:7");
        assert_eq!(Error::parse(pos, "bad").to_string(), "m.pomdp:12:7: bad");
    }

    #[test]
    fn accepted_extensions_are_listed_in_order() {
        let listed = |accepted: Vec<&'static str>| {
            UnsupportedExtension {
                path: "x".into(),
                accepted,
            }
            .expected()
        };
        assert_eq!(listed(vec!["svg"]), ".svg");
        assert_eq!(listed(vec!["svg", "png"]), ".svg or .png");
        assert_eq!(listed(vec!["alpha", "policy", "ron"]), ".alpha, .policy or .ron");
        let e = Error::UnsupportedExtension(UnsupportedExtension {
            path: "dir/model.txt".into(),
            accepted: vec!["pomdp", "POMDP", "ron"],
        });
        assert_eq!(
            e.to_string(),
            "dir/model.txt: unsupported extension; expected .pomdp, .POMDP or .ron"
        );
    }
}
