//! The one error type of `pomdp-core`, and the two parts of an error that
//! every crate of the toolkit shares: where in a file a reader stopped
//! ([`SourcePos`]) and which extensions a file name may have
//! ([`UnsupportedExtension`]). Sharing them keeps every reader's messages in
//! one form, `FILE:LINE:COLUMN: message`.

use std::borrow::Cow;
use std::fmt;
use std::path::PathBuf;

/// The most characters of a user's token that a message repeats; a longer
/// token is cut there and ends in `…`.
pub const ECHO_CHARS: usize = 40;

/// A token of user input as a message repeats it: at most [`ECHO_CHARS`]
/// characters (then `…`), control and other invisible characters escaped
/// as Rust escapes them (`\n`, `\u{b}`), so that a message stays one short
/// line whatever the input holds. Every error of the toolkit that echoes a
/// name, a number or another piece of a file goes through it.
///
/// # Examples
///
/// ```
/// use pomdp_core::echo;
///
/// assert_eq!(echo("tiger-left"), "tiger-left");
/// assert_eq!(echo("1\u{b}5"), "1\\u{b}5");
/// assert_eq!(echo("é'\"\\"), "é'\"\\"); // printable characters stay as they are
/// let long = "x".repeat(500_000);
/// assert_eq!(echo(&long), format!("{}…", "x".repeat(40)));
/// ```
pub fn echo(token: &str) -> Cow<'_, str> {
    echo_at_most(token, ECHO_CHARS)
}

/// [`echo`] with another limit: `max_chars` characters of `text`, then `…`.
/// For text that is longer than a token but still comes from the input,
/// such as another library's message that quotes it.
pub fn echo_at_most(text: &str, max_chars: usize) -> Cow<'_, str> {
    let plain = |c: char| matches!(c, '\\' | '\'' | '"') || c.escape_debug().len() == 1;
    let mut chars = text.char_indices();
    let cut = chars.nth(max_chars).map(|(i, _)| i);
    let kept = &text[..cut.unwrap_or(text.len())];
    if cut.is_none() && kept.chars().all(plain) {
        return Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(kept.len() + 4);
    for c in kept.chars() {
        if plain(c) {
            out.push(c);
        } else {
            out.extend(c.escape_debug());
        }
    }
    if cut.is_some() {
        out.push('…');
    }
    Cow::Owned(out)
}

/// A place in a text file: the file's name as given to the reader, and the
/// 1-based line and column. Columns count characters, not bytes, so that an
/// accented name earlier on the line does not shift them.
#[derive(Debug, Clone, PartialEq, Eq, Hash, serde::Serialize)]
pub struct SourcePos {
    /// The file's name as the caller gave it to the reader (a path or a
    /// label such as `"tiger.pomdp"`).
    pub file: String,
    /// The line, counting from 1.
    pub line: usize,
    /// The column in characters, counting from 1.
    pub column: usize,
}

impl SourcePos {
    /// A position from its parts: `line` and `column` count from 1, the
    /// column in characters.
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
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_core::SourcePos;
    ///
    /// // `é` takes two bytes (3 and 4) but one column.
    /// let text = "ab\né x";
    /// let at = |offset| SourcePos::at_offset("f", text, offset);
    /// assert_eq!(at(3), SourcePos::new("f", 2, 1));
    /// assert_eq!(at(4), at(3)); // inside `é`: its start
    /// assert_eq!(at(5), SourcePos::new("f", 2, 2));
    /// assert_eq!(at(99).to_string(), "f:2:4"); // past the end: the end
    /// ```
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

    /// Where a RON syntax or shape error starts (RON counts lines and
    /// columns from 1, columns in characters, as [`SourcePos`] does).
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
    /// The file name as given.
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
    Parse {
        /// Where the problem lies: usually the start of the offending
        /// token; line 1, column 1 when it belongs to no one place.
        pos: SourcePos,
        /// What was found or what is wrong.
        message: String,
    },

    /// A row of a stochastic matrix does not sum to one within tolerance.
    #[error(
        "{matrix} for action `{}`, {row_kind} `{}` sums to {sum}, expected 1 (within {tolerance:e})",
        echo(.action),
        echo(.row)
    )]
    RowSum {
        /// The matrix: `"T"` (transitions) or `"O"` (observations).
        matrix: &'static str,
        /// The name of the action whose matrix it is.
        action: String,
        /// What a row stands for: `"start state"` in `T`, `"end state"` in
        /// `O`.
        row_kind: &'static str,
        /// The name of the row's state.
        row: String,
        /// The row's sum.
        sum: f64,
        /// The allowed distance from 1, [`crate::PROBABILITY_TOLERANCE`].
        tolerance: f64,
    },

    /// A probability is negative, above one, or not finite.
    #[error("{what} is {value}, which is not a probability in [0, 1]")]
    ProbabilityOutOfRange {
        /// Which probability, e.g. `T(listen, left, right)`.
        what: String,
        /// The offending value.
        value: f64,
    },

    /// A reward or other real quantity is NaN or infinite.
    #[error("{what} is {value}, which is not finite")]
    NotFinite {
        /// Which quantity, e.g. `R(left, listen)`.
        what: String,
        /// The offending value (NaN or infinite).
        value: f64,
    },

    /// The discount is not in (0, 1].
    #[error("discount {0} is outside (0, 1]")]
    Discount(f64),

    /// Two parts of a model disagree on a size.
    #[error("{what} has size {found}, expected {expected}")]
    SizeMismatch {
        /// Which list, row or matrix dimension has the wrong size.
        what: String,
        /// The size the rest of the model implies.
        expected: usize,
        /// The size given.
        found: usize,
    },

    /// The start belief does not sum to one within tolerance.
    #[error("start belief sums to {sum}, expected 1 (within {tolerance:e})")]
    StartBelief {
        /// The start belief's sum.
        sum: f64,
        /// The allowed distance from 1, [`crate::PROBABILITY_TOLERANCE`].
        tolerance: f64,
    },

    /// A namespace is empty or holds the same name twice.
    #[error("{kind}: {message}")]
    Names {
        /// The namespace: `"states"`, `"actions"` or `"observations"`.
        kind: &'static str,
        /// What is wrong with it.
        message: String,
    },

    /// A state, action or observation name or index that the model lacks.
    #[error("unknown {kind} `{}`", echo(.name))]
    UnknownName {
        /// What was looked up: `"state"`, `"action"` or `"observation"`.
        kind: &'static str,
        /// The name or index as given.
        name: String,
    },

    /// A belief vector that is not a probability distribution.
    #[error("invalid belief: {0}")]
    Belief(String),

    /// The observation cannot occur after the action from the belief, so the
    /// posterior is undefined.
    #[error("observation `{observation}` has probability zero after action `{action}` from this belief")]
    ZeroProbabilityObservation {
        /// The name of the action taken.
        action: String,
        /// The name of the impossible observation.
        observation: String,
    },

    /// A particle filter's posterior is empty: no particle explained the
    /// observation, and no reinvigoration refilled it.
    #[error("particle depletion: no particle explains observation {observation} after action {action}")]
    ParticleDepletion {
        /// The action taken.
        action: usize,
        /// The observation no particle explained.
        observation: usize,
    },

    /// A parameter outside its allowed range.
    #[error(transparent)]
    InvalidParameter(#[from] InvalidParameter),

    /// A part of a model's data ([`crate::format::ron_file::ModelData`])
    /// is invalid: the part's field path and what is wrong.
    #[error("{path}: {message}")]
    InvalidField {
        /// The field path, e.g. `transitions[2][5]`.
        path: String,
        /// What is wrong with it.
        message: String,
    },

    /// Reading a model would take more memory than the reader's budget
    /// ([`crate::ReadOptions::memory_budget`]) allows. The reader estimates
    /// the memory from the sizes that the file declares or that a statement
    /// implies, and refuses before it allocates any of it.
    #[error(
        "{pos}: {what} would need about {}, more than the memory budget of {}",
        crate::format::footprint::show_bytes(*.estimated),
        crate::format::footprint::show_bytes(*.budget)
    )]
    MemoryBudget {
        /// Where the reader stopped: the declaration or statement that
        /// implies the memory.
        pos: SourcePos,
        /// What needs it, e.g. ``the model declared (1000000 states, 1
        /// action, 1 observation)``.
        what: String,
        /// The reader's estimate of its peak memory, in bytes.
        estimated: u64,
        /// The budget, in bytes.
        budget: u64,
    },

    /// A file name whose extension names no supported format.
    #[error("{}: unsupported extension; expected {}", .0.path.display(), .0.expected())]
    UnsupportedExtension(UnsupportedExtension),

    /// Reading or writing a file failed: what the crate's own file
    /// functions ([`crate::load_model`], [`crate::save_model`]) report.
    /// Displayed as the path alone; the operating system's error is its
    /// [`source`](std::error::Error::source), so that a chain of causes
    /// (`{:#}` of `anyhow`) shows each once: `m.pomdp: No such file or
    /// directory (os error 2)`.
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
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_core::{Error, Result, parse_pomdp};
    ///
    /// fn read_and_parse(text: &mut dyn std::io::Read) -> Result<usize> {
    ///     let mut buffer = String::new();
    ///     text.read_to_string(&mut buffer)?;
    ///     Ok(parse_pomdp(&buffer, "<stdin>")?.model.num_states())
    /// }
    ///
    /// let states = "discount: 0.9\nvalues: reward\nstates: 3\nactions: 1\nobservations: 1\n\
    ///               T: * identity\nO: * uniform\n";
    /// assert_eq!(read_and_parse(&mut states.as_bytes())?, 3);
    /// // Bytes that are not UTF-8: the reader's error, without a path.
    /// let e = read_and_parse(&mut &b"\xff\xfe"[..]).unwrap_err();
    /// assert!(matches!(&e, Error::IoWithoutPath(io) if io.kind() == std::io::ErrorKind::InvalidData));
    /// # Ok::<(), Error>(())
    /// ```
    #[error(transparent)]
    IoWithoutPath(#[from] std::io::Error),

    /// Serialising to RON failed.
    #[error("cannot serialise to RON: {0}")]
    RonWrite(String),
}

impl Error {
    /// A parse error at `pos`: [`Error::Parse`] with `message`.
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
    /// What is wrong with its value, e.g. `0 is outside (0, 1]`.
    pub message: String,
}

impl InvalidParameter {
    /// The error for parameter `name`, with a message saying what is wrong.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_core::InvalidParameter;
    ///
    /// let e = InvalidParameter::new("horizon", "must be at least 1");
    /// assert_eq!(e.to_string(), "invalid parameter `horizon`: must be at least 1");
    /// ```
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
    fn question_mark_turns_an_io_error_into_one_without_a_path() {
        fn read(path: &std::path::Path) -> Result<String> {
            Ok(std::fs::read_to_string(path)?)
        }
        let missing = std::env::temp_dir().join(format!("pomdp-core-{}-absent", std::process::id()));
        let e = read(&missing.join("m.pomdp")).unwrap_err();
        assert!(
            matches!(&e, Error::IoWithoutPath(io) if io.kind() == std::io::ErrorKind::NotFound),
            "{e:?}"
        );
        // Shown as the I/O error alone, which is also its source.
        let io = std::io::Error::new(std::io::ErrorKind::InvalidData, "bad bytes");
        let e: Error = io.into();
        assert_eq!(e.to_string(), "bad bytes");
        // The library's own readers keep the path.
        let e = crate::load_model(missing.join("m.pomdp")).unwrap_err();
        assert!(
            matches!(&e, Error::Io { path, .. } if path.ends_with("m.pomdp")),
            "{e:?}"
        );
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
