//! The statements of a `.POMDP` file: `T:`, `O:` and `R:`, read against a
//! complete [`Preamble`] and stored as given, cell by cell, later statements
//! overriding earlier ones.
//!
//! The three statements share one grammar, "index specifiers (names,
//! numbers or `*`), then a value, a row or a matrix", and one routine reads
//! it: [`read_indexed`], driven by a [`Shape`] per statement that says which
//! namespaces the positions index, how many must be given, whether the
//! numbers are probabilities, and which words may stand for them. What a
//! statement then sets is each statement's own: sparse rows of `T`, cells
//! of the dense `O`, and the `R` statements themselves, kept for
//! [`super::assemble`] to take their expectation once `T` and `O` are known.

use std::collections::HashMap;
use std::convert::Infallible;

use super::assemble::RewardSpec;
use super::lexer::{Pos, Token, TokenKind, Tokens};
use super::preamble::{Preamble, Space, element};
use super::rows::{self, Row, RowOp, Size};
use super::{Sel, not_a_statement};
use crate::error::Result;
use crate::format::footprint::Footprint;

/// What a word that stands in place of the numbers means.
#[derive(Clone, Copy)]
enum Word<K> {
    /// Every cell covered is `1/n`, `n` the size of the last position.
    Uniform,
    /// A meaning of this statement's own.
    Special(K),
    /// Refused, with this message.
    Refused(&'static str),
}

/// The grammar of one statement: `KEYWORD: p1 : p2 ... numbers`. The
/// positions not given are covered by the numbers: one number when all are
/// given, a row over the last position when one is missing, a matrix over
/// the last two (row-major) when two are.
struct Shape<K: 'static> {
    keyword: &'static str,
    /// `a` or `an`, before the keyword in messages.
    article: &'static str,
    /// The namespace of each position, and its name in messages.
    positions: &'static [(Space, &'static str)],
    /// How many positions a statement must give; at most two may be missing.
    required: usize,
    /// Probabilities in [0, 1] rather than any number.
    probabilities: bool,
    /// Words allowed in place of the numbers, by how many positions precede.
    words: &'static [(usize, &'static str, Word<K>)],
}

/// The words only `T:` has.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum TWord {
    /// `T: a identity`: each state stays where it is.
    Identity,
    /// `T: a : s reset`: the row becomes the start belief, known only at
    /// the end.
    Reset,
}

const IDENTITY_ROW: &str = "`identity` gives a whole matrix: write `T: action identity`";
const IDENTITY_O: &str = "`identity` is only defined for T matrices";

const T_SHAPE: Shape<TWord> = Shape {
    keyword: "T",
    article: "a",
    positions: &[
        (Space::Action, "action"),
        (Space::State, "start-state"),
        (Space::State, "end-state"),
    ],
    required: 1,
    probabilities: true,
    words: &[
        (1, "uniform", Word::Uniform),
        (1, "identity", Word::Special(TWord::Identity)),
        (2, "uniform", Word::Uniform),
        (2, "reset", Word::Special(TWord::Reset)),
        (2, "identity", Word::Refused(IDENTITY_ROW)),
    ],
};

const O_SHAPE: Shape<Infallible> = Shape {
    keyword: "O",
    article: "an",
    positions: &[
        (Space::Action, "action"),
        (Space::State, "end-state"),
        (Space::Observation, "observation"),
    ],
    required: 1,
    probabilities: true,
    words: &[
        (1, "uniform", Word::Uniform),
        (1, "identity", Word::Refused(IDENTITY_O)),
        (2, "uniform", Word::Uniform),
    ],
};

const R_SHAPE: Shape<Infallible> = Shape {
    keyword: "R",
    article: "an",
    positions: &[
        (Space::Action, "action"),
        (Space::State, "start-state"),
        (Space::State, "end-state"),
        (Space::Observation, "observation"),
    ],
    required: 2,
    probabilities: false,
    words: &[],
};

// `read_indexed` reads at most a matrix, over two missing positions.
const _: () = assert!(T_SHAPE.positions.len() - T_SHAPE.required <= 2);
const _: () = assert!(O_SHAPE.positions.len() - O_SHAPE.required <= 2);
const _: () = assert!(R_SHAPE.positions.len() - R_SHAPE.required <= 2);

/// The most numbers reserved for ahead of reading them. A matrix's size
/// comes from the preamble, not from the text that follows: a short file
/// may declare a million states, and reserving `|S|^2` numbers for its first
/// `T` matrix would abort the process instead of reporting the missing
/// entries.
const MAX_RESERVED: usize = 1 << 16;

/// The numbers of a statement.
#[derive(Debug, PartialEq)]
pub(super) enum Values<K> {
    One(f64),
    /// Over the last position.
    Row(Vec<f64>),
    /// Over the last two positions, row-major, with where each row starts
    /// so that a bad row sum can point at the row itself.
    Matrix {
        values: Vec<f64>,
        cols: usize,
        row_starts: Vec<Pos>,
    },
    Special(K),
}

impl Values<Infallible> {
    /// The value of the cell in `row` of the second-last position and
    /// `col` of the last.
    pub fn at(&self, row: usize, col: usize) -> f64 {
        match self {
            Values::One(v) => *v,
            Values::Row(r) => r[col],
            Values::Matrix { values, cols, .. } => values[row * cols + col],
            Values::Special(never) => match *never {},
        }
    }
}

/// One statement as read: a selector per position (`*` for those not
/// given) and its numbers.
#[derive(Debug, PartialEq)]
struct Indexed<K> {
    pos: Pos,
    sel: [Sel; 4],
    values: Values<K>,
}

impl<K> Indexed<K> {
    /// Where `row` of the second-last position was given: its first number
    /// in a matrix, the statement otherwise.
    fn origin(&self, row: usize) -> Pos {
        match &self.values {
            Values::Matrix { row_starts, .. } => row_starts[row],
            _ => self.pos,
        }
    }
}

/// Reads a statement of `shape` whose keyword `kw` was just read.
fn read_indexed<K: Copy>(
    tokens: &mut Tokens<'_>,
    pre: &Preamble,
    shape: &Shape<K>,
    kw: &Token<'_>,
) -> Result<Indexed<K>> {
    let keyword = shape.keyword;
    tokens.expect_colon(keyword)?;
    let mut sel = [Sel::All; 4];
    let mut given = 0;
    for &(space, _) in shape.positions {
        let t = tokens.next()?;
        sel[given] = if t.kind == TokenKind::Star {
            Sel::All
        } else {
            Sel::One(element(tokens, &t, pre.names(space), space, true)?)
        };
        given += 1;
        let next = tokens.peek()?;
        if next.kind != TokenKind::Colon {
            if given < shape.required {
                let said: Vec<&str> = shape.positions[..given].iter().map(|p| p.1).collect();
                let wanted = shape.positions[given].1.replace('-', " ");
                return Err(tokens.error(
                    &next,
                    format!(
                        "expected `:` and a {wanted} after `{keyword}: {}`, found {}",
                        said.join(" : "),
                        next.kind
                    ),
                ));
            }
            break;
        }
        if given == shape.positions.len() {
            let all: Vec<&str> = shape.positions.iter().map(|p| p.1).collect();
            let value = if shape.probabilities { "probability" } else { "value" };
            return Err(tokens.error(
                &next,
                format!(
                    "too many `:` in {} {keyword} statement: it takes at most `{keyword}: {} {value}`",
                    shape.article,
                    all.join(" : ")
                ),
            ));
        }
        tokens.next()?;
    }
    let values = read_values(tokens, pre, shape, given)?;
    Ok(Indexed {
        pos: kw.pos(),
        sel,
        values,
    })
}

/// The numbers, or the word in their place, after `given` positions.
fn read_values<K: Copy>(tokens: &mut Tokens<'_>, pre: &Preamble, shape: &Shape<K>, given: usize) -> Result<Values<K>> {
    let t = tokens.peek()?;
    let word = t
        .word()
        .and_then(|w| shape.words.iter().find(|(g, name, _)| *g == given && *name == w));
    if let Some(&(_, _, meaning)) = word {
        return match meaning {
            Word::Refused(message) => Err(tokens.error(&t, message)),
            Word::Uniform => {
                tokens.next()?;
                let last = shape.positions.last().map_or(1, |&(space, _)| pre.names(space).len());
                Ok(Values::One(1.0 / last as f64))
            }
            Word::Special(k) => {
                tokens.next()?;
                Ok(Values::Special(k))
            }
        };
    }
    let keyword = shape.keyword;
    match &shape.positions[given..] {
        [] => Ok(Values::One(number(tokens, shape, || {
            format!("{} {keyword} entry", shape.article)
        })?)),
        [(space, _)] => {
            let n = pre.names(*space).len();
            let mut row = Vec::with_capacity(n.min(MAX_RESERVED));
            for k in 0..n {
                row.push(number(tokens, shape, || {
                    format!("entry {} of {n} of the {keyword} row", k + 1)
                })?);
            }
            Ok(Values::Row(row))
        }
        [.., (row_space, _), (col_space, _)] => {
            let (rows, cols) = (pre.names(*row_space).len(), pre.names(*col_space).len());
            let n = rows * cols;
            let mut values = Vec::with_capacity(n.min(MAX_RESERVED));
            let mut row_starts = Vec::with_capacity(rows.min(MAX_RESERVED));
            for k in 0..n {
                if k % cols == 0 {
                    row_starts.push(tokens.peek()?.pos());
                }
                values.push(number(tokens, shape, || {
                    format!(
                        "entry {} of {n} of the {keyword} matrix (row {}, column {})",
                        k + 1,
                        k / cols,
                        k % cols
                    )
                })?);
            }
            Ok(Values::Matrix {
                values,
                cols,
                row_starts,
            })
        }
    }
}

/// A number of the statement: a probability or, for rewards, any number.
fn number<K>(tokens: &mut Tokens<'_>, shape: &Shape<K>, what: impl FnOnce() -> String) -> Result<f64> {
    if shape.probabilities {
        tokens.probability(what)
    } else {
        tokens.real(what)
    }
}

/// Bytes the reader keeps per (action, state) pair besides the row's own
/// entries: the row ([`Row`]) and where its `T` and `O` rows were last set.
const STORAGE_PER_ROW: u64 = 56;

/// The reader's storage for the statements of a model of these sizes,
/// besides the transition rows' entries: one [`Row`] and two origins per
/// (action, state) pair, and the dense `O` table.
pub(super) fn storage_bytes(ns: usize, na: usize, no: usize) -> u64 {
    let rows = (ns as u64).saturating_mul(na as u64);
    rows.saturating_mul(STORAGE_PER_ROW)
        .saturating_add(rows.saturating_mul(no as u64).saturating_mul(8))
}

/// The statements of a file, sized by its preamble. The tables are
/// allocated by the first statement that needs them: a file that ends
/// early or is refused before its first `T:` or `O:` allocates nothing.
pub(super) struct Body {
    /// `T(a, s, .)` at `a * ns + s`; empty until the first `T:` statement.
    pub trans: Vec<Row>,
    /// Where each T row was last set; `None` where no statement set it.
    pub trans_origin: Vec<Option<Pos>>,
    /// The memory of the rows in `trans`.
    pub trans_size: Size,
    /// `O(a, s', o)` at `(a * ns + s') * no + o`; empty until the first
    /// `O:` statement.
    pub obs: Vec<f64>,
    pub obs_origin: Vec<Option<Pos>>,
    pub rewards: Vec<RewardSpec>,
    /// Indices into `rewards` by `(action, start state)`, `None` for `*`.
    pub reward_index: HashMap<(Option<u32>, Option<u32>), Vec<u32>>,
    /// The end of the file, where errors without a statement point.
    pub eof: Pos,
}

impl Body {
    /// Reads the statements up to the end of the file. The settings that
    /// may stand among them go to `pre`.
    pub fn parse(tokens: &mut Tokens<'_>, pre: &mut Preamble) -> Result<Self> {
        let mut body = Body {
            trans: Vec::new(),
            trans_origin: Vec::new(),
            trans_size: Size::default(),
            obs: Vec::new(),
            obs_origin: Vec::new(),
            rewards: Vec::new(),
            reward_index: HashMap::new(),
            eof: Pos { line: 1, column: 1 },
        };
        loop {
            let t = tokens.next()?;
            match t.kind {
                TokenKind::Eof => {
                    body.eof = t.pos();
                    return Ok(body);
                }
                TokenKind::Word("T") => {
                    let st = read_indexed(tokens, pre, &T_SHAPE, &t)?;
                    body.set_transitions(tokens, pre, st)?;
                }
                TokenKind::Word("O") => body.set_observations(pre, read_indexed(tokens, pre, &O_SHAPE, &t)?),
                TokenKind::Word("R") => body.add_reward(read_indexed(tokens, pre, &R_SHAPE, &t)?),
                TokenKind::Word(_) => pre.read_late_item(tokens, &t)?,
                _ => return Err(not_a_statement(tokens, &t)),
            }
        }
    }

    /// The memory of the read with the transition rows of `size`: what the
    /// preamble `declared`, and the rows' entries, each `reset` row's
    /// counted as `start_entries`.
    pub fn footprint(declared: Footprint, size: Size, start_entries: u64) -> Footprint {
        Footprint {
            entries: size.entries.saturating_add(size.resets.saturating_mul(start_entries)),
            reader: declared.reader.saturating_add(size.bytes),
            ..declared
        }
    }

    fn set_transitions(&mut self, tokens: &Tokens<'_>, pre: &Preamble, st: Indexed<TWord>) -> Result<()> {
        let ns = pre.ns;
        let [a, s, s2, _] = st.sel;
        if self.trans.is_empty() {
            self.trans = vec![Row::default(); pre.na * ns];
            self.trans_origin = vec![None; pre.na * ns];
        }
        let op = |s: usize| match &st.values {
            Values::One(p) => match s2 {
                Sel::One(j) => RowOp::Set(j, *p),
                Sel::All => RowOp::Fill(*p),
            },
            Values::Row(v) => RowOp::Assign(v),
            Values::Matrix { values, cols, .. } => RowOp::Assign(&values[s * cols..(s + 1) * cols]),
            Values::Special(TWord::Identity) => RowOp::Identity(s as u32),
            Values::Special(TWord::Reset) => RowOp::Reset,
        };
        // The size of each assigned row of the file, counted once however
        // many rows it is copied to.
        let nonzeros = |v: &[f64]| v.iter().filter(|&&p| p != 0.0).count();
        let (row_size, matrix_sizes) = match &st.values {
            Values::Row(v) => (rows::assigned_size(nonzeros(v), ns), Vec::new()),
            Values::Matrix { values, cols, .. } => (
                Size::default(),
                values
                    .chunks(*cols)
                    .map(|row| rows::assigned_size(nonzeros(row), ns))
                    .collect(),
            ),
            _ => (Size::default(), Vec::new()),
        };
        let assigned_at = |s: usize| matrix_sizes.get(s).copied().unwrap_or(row_size);
        // What the rows will take once the statement is applied, checked
        // against the budget before any of them changes.
        let mut after = self.trans_size;
        for a in a.range(pre.na) {
            for s in s.range(ns) {
                let row = &self.trans[a * ns + s];
                after = after.replace(row.size(ns), row.size_after(op(s), assigned_at(s), ns));
            }
        }
        if after.bytes > self.trans_size.bytes || after.entries > self.trans_size.entries {
            let rows = a.range(pre.na).len() * s.range(ns).len();
            tokens.check_budget(st.pos, &Self::footprint(pre.footprint, after, 0), || {
                let noun = if rows == 1 { "row" } else { "rows" };
                format!("the `T:` statement here ({rows} {noun} of {ns} states)")
            })?;
        }
        for a in a.range(pre.na) {
            for s in s.range(ns) {
                let r = a * ns + s;
                self.trans_origin[r] = Some(st.origin(s));
                self.trans[r].apply(op(s), ns);
            }
        }
        self.trans_size = after;
        Ok(())
    }

    fn set_observations(&mut self, pre: &Preamble, st: Indexed<Infallible>) {
        let (ns, no) = (pre.ns, pre.no);
        let [a, s2, o, _] = st.sel;
        if self.obs.is_empty() {
            self.obs = vec![0.0; pre.na * ns * no];
            self.obs_origin = vec![None; pre.na * ns];
        }
        for a in a.range(pre.na) {
            for s in s2.range(ns) {
                self.obs_origin[a * ns + s] = Some(st.origin(s));
                let base = (a * ns + s) * no;
                for o in o.range(no) {
                    self.obs[base + o] = st.values.at(s, o);
                }
            }
        }
    }

    fn add_reward(&mut self, st: Indexed<Infallible>) {
        let [a, s, s2, o] = st.sel;
        let id = self.rewards.len() as u32;
        self.rewards.push(RewardSpec {
            s2,
            o,
            values: st.values,
        });
        self.reward_index.entry((a.key(), s.key())).or_default().push(id);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "states: a b c\nactions: x y\nobservations: o1 o2\n";

    /// Reads one statement of `shape` from `text`, after the header.
    fn read<K: Copy>(shape: &Shape<K>, text: &str) -> Result<Indexed<K>> {
        let full = format!("{HEADER}{text}");
        let mut tokens = Tokens::new(&full, "b.pomdp");
        let pre = Preamble::parse(&mut tokens)?;
        let kw = tokens.next()?;
        let st = read_indexed(&mut tokens, &pre, shape, &kw)?;
        assert_eq!(tokens.next()?.kind, TokenKind::Eof, "{text}: input left over");
        Ok(st)
    }

    fn error<K: Copy + std::fmt::Debug>(shape: &Shape<K>, text: &str) -> String {
        match read(shape, text) {
            Ok(st) => panic!("{text}: read as {st:?}"),
            Err(e) => e.to_string(),
        }
    }

    const fn at(line: u32, column: u32) -> Pos {
        Pos { line, column }
    }

    #[test]
    fn every_position_given_reads_one_number() {
        let st = read(&T_SHAPE, "T: y : 2 : a 0.25").unwrap();
        assert_eq!(st.sel, [Sel::One(1), Sel::One(2), Sel::One(0), Sel::All]);
        assert_eq!(st.values, Values::One(0.25));
        assert_eq!(st.pos, at(4, 1));
        let st = read(&R_SHAPE, "R: * : b : * : o2\n-3.5").unwrap();
        assert_eq!(st.sel, [Sel::All, Sel::One(1), Sel::All, Sel::One(1)]);
        assert_eq!(st.values, Values::One(-3.5));
    }

    #[test]
    fn one_position_missing_reads_a_row_over_it() {
        // O's last position is the observation: a row of 2.
        let st = read(&O_SHAPE, "O: x : c 0.2 0.8").unwrap();
        assert_eq!(st.sel, [Sel::One(0), Sel::One(2), Sel::All, Sel::All]);
        assert_eq!(st.values, Values::Row(vec![0.2, 0.8]));
        // T's is the end state: a row of 3.
        let st = read(&T_SHAPE, "T: x : *\n0 0.5\n0.5").unwrap();
        assert_eq!(st.values, Values::Row(vec![0.0, 0.5, 0.5]));
    }

    #[test]
    fn two_positions_missing_read_a_matrix_with_its_row_starts() {
        // R: a : s, then (end state x observation) = 3 x 2.
        let st = read(&R_SHAPE, "R: y : a\n1 2\n3 4\n  5 6").unwrap();
        let Values::Matrix {
            values,
            cols,
            row_starts,
        } = &st.values
        else {
            panic!("{st:?}")
        };
        assert_eq!(values, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        assert_eq!(*cols, 2);
        assert_eq!(row_starts, &[at(5, 1), at(6, 1), at(7, 3)]);
        assert_eq!(st.origin(2), at(7, 3));
        assert_eq!(st.values.at(1, 1), 4.0);
        // O: a, then (end state x observation).
        let st = read(&O_SHAPE, "O: x 1 0 0 1 0.5 0.5").unwrap();
        assert_eq!(st.values.at(2, 0), 0.5);
        assert_eq!(st.origin(1), at(4, 10));
    }

    #[test]
    fn words_stand_for_the_numbers_where_the_shape_allows() {
        let st = read(&T_SHAPE, "T: x uniform").unwrap();
        assert_eq!(st.values, Values::One(1.0 / 3.0));
        let st = read(&O_SHAPE, "O: * : a uniform").unwrap();
        assert_eq!(st.values, Values::One(0.5));
        assert_eq!(
            read(&T_SHAPE, "T: x identity").unwrap().values,
            Values::Special(TWord::Identity)
        );
        assert_eq!(
            read(&T_SHAPE, "T: x : b reset").unwrap().values,
            Values::Special(TWord::Reset)
        );
        // A word the shape does not list is read as a number, and refused as one.
        assert_eq!(
            error(&T_SHAPE, "T: x reset"),
            "b.pomdp:4:6: expected a probability for entry 1 of 9 of the T matrix (row 0, column 0), found `reset`"
        );
        assert_eq!(
            error(&O_SHAPE, "O: x identity"),
            "b.pomdp:4:6: `identity` is only defined for T matrices"
        );
        assert!(error(&R_SHAPE, "R: x : a uniform").contains("expected a number for entry 1 of 6 of the R matrix"));
    }

    #[test]
    fn a_short_matrix_of_a_huge_model_is_reported_not_reserved() {
        let text = "states: 262144 actions: 1 observations: 1 T: 0 1";
        let mut tokens = Tokens::new(text, "h.pomdp");
        let pre = Preamble::parse(&mut tokens).unwrap();
        let kw = tokens.next().unwrap();
        let e = read_indexed(&mut tokens, &pre, &T_SHAPE, &kw).unwrap_err().to_string();
        assert!(
            e.contains("for entry 2 of 68719476736 of the T matrix (row 0, column 1), found end of file"),
            "{e}"
        );
    }

    #[test]
    fn malformed_indices_say_what_was_expected() {
        assert_eq!(
            error(&R_SHAPE, "R: x 1.0"),
            "b.pomdp:4:6: expected `:` and a start state after `R: action`, found number `1.0`"
        );
        assert_eq!(
            error(&O_SHAPE, "O: x : a : o1 : o2 1"),
            "b.pomdp:4:15: too many `:` in an O statement: it takes at most \
             `O: action : end-state : observation probability`"
        );
        assert_eq!(
            error(&R_SHAPE, "R: x : a : b : o1 : 1"),
            "b.pomdp:4:19: too many `:` in an R statement: it takes at most \
             `R: action : start-state : end-state : observation value`"
        );
        assert_eq!(
            error(&T_SHAPE, "T: x : : a 1"),
            "b.pomdp:4:8: expected state name or index or `*`, found `:`"
        );
        assert!(error(&T_SHAPE, "T x identity").ends_with("expected `:` after `T`, found `x`"));
        assert!(error(&O_SHAPE, "O: x : a : o1 1.5").ends_with("probability `1.5` is outside [0, 1] (an O entry)"));
    }
}
