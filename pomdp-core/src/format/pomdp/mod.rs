//! Reader and writer for Cassandra's `.POMDP` format.
//!
//! The reader is a tokenizer plus a recursive-descent parser over the whole
//! grammar: preamble items in any order, `start:` in all its forms,
//! `T:`/`O:`/`R:` entries, rows and matrices, `uniform`, `identity` and
//! `reset`, and `*` in any index position. Later statements override earlier
//! ones cell by cell.
//!
//! It runs in three stages, one module each, so that each stage starts from
//! what the one before has settled:
//! - `preamble` reads the items up to the first `T:`, `O:` or `R:` into a
//!   `Preamble` with all three namespaces known;
//! - `body` reads the statements against those names and sizes, each
//!   through one routine for "index specifiers, then a value, row or matrix";
//! - `assemble` checks the rows, takes the expectation of the rewards and
//!   builds the [`Pomdp`].
//!
//! `lexer` holds the tokens and the cursor over them, `writer` the writer,
//! and this module what the stages share: the statement keywords and the
//! index positions.
//!
//! Rules where the format is silent or files disagree (each documented in
//! `docs/file-formats.md`):
//! - no `discount:` line: the model is undiscounted (discount 1), with a
//!   warning;
//! - no `values:` line: rewards, with a warning; `values: rewards` or
//!   `costs` are read as `reward` or `cost`, with a warning;
//! - no `start:` line: the uniform belief;
//! - `R(a, s, s', o)` becomes `R(s, a)`, the expectation over `s'` and `o`
//!   under `T` and `O`, normalised by the row's mass so that numerical noise
//!   in a row does not scale the reward.

mod assemble;
mod body;
mod lexer;
mod preamble;
mod rows;
mod writer;

use std::fmt;

pub use writer::write_pomdp;

use crate::error::{Error, Result, SourcePos, echo};
use crate::format::ReadOptions;
use crate::model::Pomdp;
use lexer::{Token, TokenKind, Tokens};

/// A problem the reader tolerated. It prints as `FILE:LINE:COLUMN: warning:
/// message`, and serialises with the position's fields beside the message.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Warning {
    /// Where the problem lies (line 1, column 1 for a missing line).
    #[serde(flatten)]
    pub pos: SourcePos,
    /// What was tolerated and how it was read.
    pub message: String,
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: warning: {}", self.pos, self.message)
    }
}

/// A model read from a file, with the warnings met on the way.
#[derive(Debug, Clone)]
pub struct Parsed {
    /// The validated model.
    pub model: Pomdp,
    /// The warnings, in the order met; empty for a RON file.
    pub warnings: Vec<Warning>,
}

/// Reads a model from `.POMDP` text. `file` names the source in messages.
///
/// Errors are [`Error::Parse`] at the offending token, or at the statement
/// or matrix row that gave a row which does not sum to one, and
/// [`Error::MemoryBudget`] where the model would take more memory than
/// [`crate::system_memory_budget`] ([`parse_pomdp_with`] sets another).
///
/// # Examples
///
/// ```
/// use pomdp_core::parse_pomdp;
///
/// let text = "states: 2\nactions: stay\nobservations: 1\n\
///             T: stay identity\nO: stay uniform\nR: stay : 1 : * : * 5\n";
/// let parsed = parse_pomdp(text, "two.pomdp")?;
/// assert_eq!(parsed.model.states().name(1), "1");
/// assert_eq!(parsed.model.reward(1, 0), 5.0);
/// // No `discount:` line: undiscounted, with a warning; no `values:`: rewards.
/// assert!(parsed.model.is_undiscounted());
/// assert_eq!(parsed.warnings.len(), 2);
///
/// let e = parse_pomdp("states: 2\nactions: 1\nobservations: 1\nT: * : 0\n0.5 0.4\n", "bad.pomdp")
///     .unwrap_err();
/// assert!(e.to_string().starts_with("bad.pomdp:"), "{e}");
/// # Ok::<(), pomdp_core::Error>(())
/// ```
pub fn parse_pomdp(text: &str, file: &str) -> Result<Parsed> {
    parse_pomdp_with(text, file, &ReadOptions::default())
}

/// [`parse_pomdp`] with `options`: a file whose declared sizes or
/// statements would take more memory than [`ReadOptions::memory_budget`]
/// is refused with [`Error::MemoryBudget`] at the declaration or statement,
/// before the memory is allocated.
///
/// # Examples
///
/// ```
/// use pomdp_core::{Error, ReadOptions, parse_pomdp_with};
///
/// // Ten thousand states whose every row is made uniform: 800 MB of
/// // probabilities from a line of text.
/// let text = "states: 10000\nactions: 1\nobservations: 1\nT: * uniform\nO: * uniform\n";
/// let small = ReadOptions::with_memory_budget(64 << 20);
/// let e = parse_pomdp_with(text, "dense.pomdp", &small).unwrap_err();
/// assert!(matches!(&e, Error::MemoryBudget { pos, .. } if pos.line == 4), "{e}");
/// // With a tenth of the states it fits.
/// let text = text.replace("10000", "1000");
/// assert_eq!(parse_pomdp_with(&text, "dense.pomdp", &small)?.model.transition(0).nnz(), 1_000_000);
/// # Ok::<(), Error>(())
/// ```
pub fn parse_pomdp_with(text: &str, file: &str, options: &ReadOptions) -> Result<Parsed> {
    let text = super::without_bom(text);
    let mut tokens = Tokens::new(text, file).with_budget(options.memory_budget);
    let mut preamble = preamble::Preamble::parse(&mut tokens)?;
    let body = body::Body::parse(&mut tokens, &mut preamble)?;
    assemble::assemble(preamble, body, tokens)
}

/// Whether `name` can stand as a state, action or observation name in a
/// `.POMDP` file and be read back as itself: a letter or `_`, then letters,
/// digits and `_-.'/+` (ASCII), and none of the words that start a
/// statement (`discount`, `values`, `states`, `actions`, `observations`,
/// `start`, `T`, `O`, `R`). The format has no quoting. A namespace whose
/// names are the numbers `0, 1, 2, ...` in order is written as a count
/// instead, so those need not be names.
///
/// # Examples
///
/// ```
/// use pomdp_core::format::pomdp::is_pomdp_name;
///
/// assert!(is_pomdp_name("tiger-left") && is_pomdp_name("x0y0-GBBB") && is_pomdp_name("_1"));
/// for bad in ["T", "states", "é", "#", ":", "a:b", "1a", ""] {
///     assert!(!is_pomdp_name(bad), "{bad}");
/// }
/// ```
pub fn is_pomdp_name(name: &str) -> bool {
    pomdp_name_problem(name).is_none()
}

/// Why `name` is not a `.POMDP` name ([`is_pomdp_name`]), for messages.
pub(crate) fn pomdp_name_problem(name: &str) -> Option<String> {
    let Some(first) = name.chars().next() else {
        return Some("a name cannot be empty".into());
    };
    if is_keyword(name) {
        return Some(format!("`{name}` starts a statement of the .POMDP format"));
    }
    if !(first.is_ascii() && lexer::is_word_start(first as u8)) {
        return Some(format!(
            "`{}` does not start with an ASCII letter or `_`, as a .POMDP name must",
            echo(name)
        ));
    }
    let bad = name
        .chars()
        .find(|&c| !(c.is_ascii() && lexer::is_word_char(c as u8)))?;
    Some(format!(
        "`{}` holds {:?}, which a .POMDP name cannot (letters, digits and `_-.'/+` only)",
        echo(name),
        bad
    ))
}

/// The words that start a statement. A list of names ends at one of them.
const SECTION_KEYWORDS: [&str; 9] = [
    "discount",
    "values",
    "states",
    "actions",
    "observations",
    "start",
    "T",
    "O",
    "R",
];

fn is_keyword(word: &str) -> bool {
    SECTION_KEYWORDS.contains(&word)
}

/// The error for a token that starts no statement, in either stage.
fn not_a_statement(tokens: &Tokens<'_>, t: &Token<'_>) -> Error {
    let message = if let TokenKind::Number { .. } = t.kind {
        // Numbers left over after a statement: the usual cause is a size.
        format!(
            "unexpected {}: expected a statement (`T:`, `O:`, `R:` or a preamble item); \
             the vector or matrix before it may have more entries than the model's sizes allow",
            t.kind
        )
    } else {
        format!(
            "expected a statement (`discount:`, `values:`, `states:`, `actions:`, `observations:`, \
             `start:`, `T:`, `O:` or `R:`), found {}",
            t.kind
        )
    };
    tokens.error(t, message)
}

/// An index position: one element or `*`.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Sel {
    One(u32),
    All,
}

impl Sel {
    pub fn range(self, n: usize) -> std::ops::Range<usize> {
        match self {
            Sel::One(i) => i as usize..i as usize + 1,
            Sel::All => 0..n,
        }
    }

    pub fn matches(self, i: usize) -> bool {
        match self {
            Sel::One(j) => j as usize == i,
            Sel::All => true,
        }
    }

    pub fn key(self) -> Option<u32> {
        match self {
            Sel::One(i) => Some(i),
            Sel::All => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PRE: &str = "discount: 0.9\nvalues: reward\nstates: a b c\nactions: x y\nobservations: o1 o2\n";

    fn model(body: &str) -> Pomdp {
        match parse_pomdp(&format!("{PRE}{body}"), "t.pomdp") {
            Ok(p) => p.model,
            Err(e) => panic!("{e}"),
        }
    }

    const OBS: &str = "O: * uniform\n";

    #[test]
    fn wildcards_and_later_lines_override_cell_by_cell() {
        let m = model(&format!(
            "T: * : * : * 0.0\nT: * : * : a 1.0\nT: y : b : a 0.25\nT: y : b\n: c 0.75\n{OBS}"
        ));
        for a in 0..2 {
            assert_eq!(m.transition(a).get(0, 0), 1.0);
            assert_eq!(m.transition(a).get(2, 0), 1.0);
        }
        assert_eq!(m.transition(0).get(1, 0), 1.0);
        assert_eq!(m.transition(1).get(1, 0), 0.25);
        assert_eq!(m.transition(1).get(1, 2), 0.75);
        assert_eq!(m.transition(1).row(1).0.len(), 2);
    }

    #[test]
    fn value_on_the_line_after_its_indices_and_exponents() {
        let m = model(&format!(
            "T: * identity\n{OBS}O: x : a : o1\n7.5e-1\nO: x : a : o2\n2.5E-1\n"
        ));
        assert_eq!(m.observation(0).get(0, 0), 0.75);
        assert_eq!(m.observation(0).get(0, 1), 0.25);
        assert_eq!(m.observation(1).get(0, 0), 0.5);
    }

    #[test]
    fn rows_matrices_uniform_identity_and_reset() {
        let m = model(&format!(
            "start: 0.2 0.3 0.5\nT: x\n0 1 0\n0 0 1\n1 0 0\nT: y uniform\nT: y : c reset\n{OBS}"
        ));
        assert_eq!(m.transition(0).get(0, 1), 1.0);
        assert_eq!(m.transition(0).get(2, 0), 1.0);
        assert_eq!(m.transition(1).get(0, 2), 1.0 / 3.0);
        assert_eq!(m.transition(1).row(2).1, &[0.2, 0.3, 0.5]);
        let m = model(&format!("T: x identity\nT: y : * uniform\n{OBS}O: y : b 0.1 0.9\n"));
        assert_eq!(m.transition(0).row(1), (&[1u32][..], &[1.0][..]));
        assert_eq!(m.observation(1).get(1, 1), 0.9);
        assert_eq!(m.observation(0).get(1, 1), 0.5);
    }

    #[test]
    fn later_statements_override_a_reset_row() {
        let start = "start: 0.2 0.3 0.5\n";
        // A whole row after `reset` replaces it.
        let m = model(&format!("{start}T: * identity\nT: x : a reset\nT: x : a 0 1 0\n{OBS}"));
        assert_eq!(m.transition(0).row(0), (&[1u32][..], &[1.0][..]));
        // Single cells override the start belief's, the others stay.
        let m = model(&format!(
            "{start}T: * identity\nT: y : c reset\nT: y : c : a 0.7\nT: y : c : c 0.0\n{OBS}"
        ));
        assert_eq!(m.transition(1).row(2), (&[0u32, 1][..], &[0.7, 0.3][..]));
        // `reset` over a row given before it, and the start given last.
        let m = model(&format!(
            "T: * identity\nT: x : * reset\nT: x : b uniform\n{OBS}{start}"
        ));
        assert_eq!(m.transition(0).row(0).1, &[0.2, 0.3, 0.5]);
        assert_eq!(m.transition(0).row(1).1, &[1.0 / 3.0; 3]);
        assert_eq!(m.transition(0).row(2).1, &[0.2, 0.3, 0.5]);
    }

    #[test]
    fn start_forms() {
        let body = format!("T: * identity\n{OBS}");
        assert_eq!(model(&body).start(), &[1.0 / 3.0; 3]);
        assert_eq!(model(&format!("start: b\n{body}")).start(), &[0.0, 1.0, 0.0]);
        assert_eq!(model(&format!("start: uniform\n{body}")).start(), &[1.0 / 3.0; 3]);
        assert_eq!(model(&format!("start include: a 2\n{body}")).start(), &[0.5, 0.0, 0.5]);
        assert_eq!(model(&format!("start exclude: a\n{body}")).start(), &[0.0, 0.5, 0.5]);
        assert_eq!(
            model(&format!("start:\n0.1\n0.2 0.7\n{body}")).start(),
            &[0.1, 0.2, 0.7]
        );
    }

    #[test]
    fn rewards_are_expected_over_end_states_and_observations() {
        // T(x, a) = (0.5, 0.5, 0); O(x, b) = (0.2, 0.8).
        let body = "T: * identity\nT: x : a 0.5 0.5 0\nO: * uniform\nO: x : b 0.2 0.8\n";
        let m = model(&format!("{body}R: * : * : * : * -1\nR: x : a : b : o2 10\n"));
        // 0.5 * (-1) + 0.5 * (0.2 * -1 + 0.8 * 10) = 3.4.
        assert!((m.reward(0, 0) - 3.4).abs() < 1e-12);
        assert_eq!(m.reward(1, 0), -1.0);
        assert_eq!(m.reward(0, 1), -1.0);
        // Row form over observations and matrix form over (end state, observation).
        let m = model(&format!("{body}R: x : a : b\n4 6\nR: y : c\n1 1\n2 2\n3 3\n"));
        assert!((m.reward(0, 0) - 0.5 * (0.2 * 4.0 + 0.8 * 6.0)).abs() < 1e-12);
        assert_eq!(m.reward(2, 1), 3.0);
        assert_eq!(m.reward(0, 1), 0.0);
    }

    #[test]
    fn costs_are_negated_and_numbered_names_are_indices() {
        let text = "discount: 0.5\nvalues: cost\nstates: 2\nactions: 2\nobservations: 1\n\
                    T: * identity\nO: * uniform\nR: 1 : 0 : * : * 3\n";
        let p = parse_pomdp(text, "t").unwrap();
        assert_eq!(p.model.reward(0, 1), -3.0);
        assert_eq!(p.model.states().name(1), "1");
        assert!(p.warnings.is_empty());
    }

    #[test]
    fn writer_round_trips_exactly() {
        let m = model(&format!(
            "start: 0.1 0.2 0.7\nT: x\n0.1 0.2 0.7\n0 1 0\n0.3 0.3 0.4\nT: y identity\n{OBS}O: y : a 0.123456789 0.876543211\n\
             R: * : * : * : * -1e-7\nR: y : b : * : * 1234.5\n"
        ));
        let text = write_pomdp(&m);
        let back = parse_pomdp(&text, "w").unwrap();
        assert_eq!(back.model, m);
        assert!(back.warnings.is_empty(), "{:?}", back.warnings);
    }

    #[test]
    fn warnings_print_and_serialise_with_their_position() {
        let p = parse_pomdp(
            "states: 1\nactions: 1\nobservations: 1\nT: * identity\nO: * uniform\n",
            "w.pomdp",
        )
        .unwrap();
        let shown: Vec<String> = p.warnings.iter().map(ToString::to_string).collect();
        assert_eq!(
            shown,
            [
                "w.pomdp:1:1: warning: no `discount:` line; the model is taken as undiscounted (discount 1)",
                "w.pomdp:1:1: warning: no `values:` line; the numbers in `R:` are taken as rewards",
            ]
        );
        // The JSON of `pomdp info` keeps the position's fields beside the message.
        let json = serde_json::to_value(&p.warnings[0]).unwrap();
        assert_eq!(json["file"], "w.pomdp");
        assert_eq!(json["line"], 1);
        assert_eq!(json["column"], 1);
    }
}
