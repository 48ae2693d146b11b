//! Reader and writer for Cassandra's `.POMDP` format.
//!
//! The reader is a tokenizer ([`super::lexer`]) plus a recursive-descent
//! parser over the whole grammar: preamble items in any order, `start:` in
//! all its forms, `T:`/`O:`/`R:` entries, rows and matrices, `uniform`,
//! `identity` and `reset`, and `*` in any index position. Later statements
//! override earlier ones cell by cell.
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

use std::collections::HashMap;
use std::fmt::{self, Write as _};

use super::lexer::{LexError, Lexer, Token, TokenKind};
use crate::error::{Error, Result, SourcePos};
use crate::model::{ModelParts, Names, ObservationMatrix, PROBABILITY_TOLERANCE, Pomdp};
use crate::sparse::SparseMatrix;

/// A problem the reader tolerated.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Warning {
    #[serde(flatten)]
    pub pos: SourcePos,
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
    pub model: Pomdp,
    pub warnings: Vec<Warning>,
}

/// Reads a model from `.POMDP` text. `file` names the source in messages.
pub fn parse_pomdp(text: &str, file: &str) -> Result<Parsed> {
    Parser::new(text, file).parse()
}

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

/// Which of the three namespaces an index refers to.
#[derive(Clone, Copy)]
enum Space {
    State,
    Action,
    Observation,
}

impl Space {
    fn noun(self) -> &'static str {
        match self {
            Space::State => "state",
            Space::Action => "action",
            Space::Observation => "observation",
        }
    }
}

/// An index position: one element or `*`.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Sel {
    One(u32),
    All,
}

impl Sel {
    fn range(self, n: usize) -> std::ops::Range<usize> {
        match self {
            Sel::One(i) => i as usize..i as usize + 1,
            Sel::All => 0..n,
        }
    }

    fn matches(self, i: usize) -> bool {
        match self {
            Sel::One(j) => j as usize == i,
            Sel::All => true,
        }
    }

    fn key(self) -> Option<u32> {
        match self {
            Sel::One(i) => Some(i),
            Sel::All => None,
        }
    }
}

/// A transition row while parsing: sparse until it fills up.
#[derive(Clone)]
enum Row {
    Sparse(Vec<(u32, f64)>),
    Dense(Vec<f64>),
}

impl Row {
    fn set(&mut self, j: u32, p: f64, n: usize) {
        match self {
            Row::Dense(v) => v[j as usize] = p,
            Row::Sparse(e) => {
                match e.binary_search_by_key(&j, |&(c, _)| c) {
                    Ok(k) if p == 0.0 => {
                        e.remove(k);
                    }
                    Ok(k) => e[k].1 = p,
                    Err(_) if p == 0.0 => {}
                    Err(k) => e.insert(k, (j, p)),
                }
                if e.len() > 16 && e.len() * 4 > n {
                    let mut d = vec![0.0; n];
                    for &(c, v) in e.iter() {
                        d[c as usize] = v;
                    }
                    *self = Row::Dense(d);
                }
            }
        }
    }

    fn fill(&mut self, p: f64, n: usize) {
        *self = if p == 0.0 {
            Row::Sparse(Vec::new())
        } else {
            Row::Dense(vec![p; n])
        };
    }

    fn assign(&mut self, values: &[f64]) {
        let nnz = values.iter().filter(|&&v| v != 0.0).count();
        *self = if nnz * 4 > values.len() {
            Row::Dense(values.to_vec())
        } else {
            Row::Sparse(
                values
                    .iter()
                    .enumerate()
                    .filter(|(_, v)| **v != 0.0)
                    .map(|(i, &v)| (i as u32, v))
                    .collect(),
            )
        };
    }

    fn entries(&self) -> Vec<(u32, f64)> {
        match self {
            Row::Sparse(e) => e.clone(),
            Row::Dense(d) => d
                .iter()
                .enumerate()
                .filter(|(_, v)| **v != 0.0)
                .map(|(i, &v)| (i as u32, v))
                .collect(),
        }
    }
}

/// The values an `R:` statement gives.
enum RewardValues {
    One(f64),
    /// One value per observation, for a fixed end state.
    Row(Vec<f64>),
    /// One value per (end state, observation), row-major.
    Matrix(Vec<f64>),
}

struct RewardSpec {
    s2: Sel,
    o: Sel,
    values: RewardValues,
}

impl RewardSpec {
    fn value(&self, s2: usize, o: usize, no: usize) -> f64 {
        match &self.values {
            RewardValues::One(v) => *v,
            RewardValues::Row(r) => r[o],
            RewardValues::Matrix(m) => m[s2 * no + o],
        }
    }

    fn covers_everything(&self) -> bool {
        self.s2 == Sel::All && self.o == Sel::All && matches!(self.values, RewardValues::One(_))
    }
}

/// The part of the file after the preamble, sized once the three
/// namespaces are known.
struct Body {
    ns: usize,
    na: usize,
    no: usize,
    trans: Vec<Row>,
    /// Index into `statements` of the last statement that set each T row.
    trans_origin: Vec<u32>,
    obs: Vec<f64>,
    obs_origin: Vec<u32>,
    reward_specs: Vec<RewardSpec>,
    /// Spec indices by `(action, start state)`, `None` for `*`.
    reward_index: HashMap<(Option<u32>, Option<u32>), Vec<u32>>,
    resets: Vec<(usize, usize)>,
}

const NEVER: u32 = u32::MAX;

/// Largest count a `states:`, `actions:` or `observations:` line may give;
/// beyond it the names alone would take gigabytes.
const MAX_NAMES: u64 = 1 << 24;

struct Parser<'a> {
    lexer: Lexer<'a>,
    peeked: Option<Token<'a>>,
    file: &'a str,
    warnings: Vec<Warning>,
    discount: Option<f64>,
    cost: Option<bool>,
    states: Option<Names>,
    actions: Option<Names>,
    observations: Option<Names>,
    /// Where each namespace was declared, for "declared twice" messages.
    declared: HashMap<&'static str, u32>,
    start: Option<Vec<f64>>,
    start_pos: (u32, u32),
    body: Option<Body>,
    /// Positions of the T/O statements, for row-sum messages.
    statements: Vec<(u32, u32)>,
    eof: (u32, u32),
}

type PResult<T> = std::result::Result<T, Error>;

impl<'a> Parser<'a> {
    fn new(text: &'a str, file: &'a str) -> Self {
        Self {
            lexer: Lexer::new(text),
            peeked: None,
            file,
            warnings: Vec::new(),
            discount: None,
            cost: None,
            states: None,
            actions: None,
            observations: None,
            declared: HashMap::new(),
            start: None,
            start_pos: (1, 1),
            body: None,
            statements: Vec::new(),
            eof: (1, 1),
        }
    }

    fn err_at(&self, line: u32, column: u32, message: impl Into<String>) -> Error {
        Error::parse(SourcePos::new(self.file, line as usize, column as usize), message)
    }

    fn err(&self, tok: &Token<'_>, message: impl Into<String>) -> Error {
        self.err_at(tok.line, tok.column, message)
    }

    fn warn(&mut self, line: u32, column: u32, message: impl Into<String>) {
        self.warnings.push(Warning {
            pos: SourcePos::new(self.file, line as usize, column as usize),
            message: message.into(),
        });
    }

    fn lex_error(&self, e: LexError) -> Error {
        self.err_at(e.line, e.column, e.message)
    }

    fn next(&mut self) -> PResult<Token<'a>> {
        if let Some(t) = self.peeked.take() {
            return Ok(t);
        }
        let t = self.lexer.next_token().map_err(|e| self.lex_error(e))?;
        if t.kind == TokenKind::Eof {
            self.eof = (t.line, t.column);
        }
        Ok(t)
    }

    fn peek(&mut self) -> PResult<Token<'a>> {
        if self.peeked.is_none() {
            let t = self.next()?;
            self.peeked = Some(t);
        }
        // The branch above filled it.
        Ok(self.peeked.unwrap_or(Token {
            kind: TokenKind::Eof,
            line: self.eof.0,
            column: self.eof.1,
        }))
    }

    fn expect_colon(&mut self, after: &str) -> PResult<()> {
        let t = self.next()?;
        if t.kind == TokenKind::Colon {
            Ok(())
        } else {
            Err(self.err(&t, format!("expected `:` after `{after}`, found {}", t.kind)))
        }
    }

    fn parse(mut self) -> Result<Parsed> {
        let first = self.peek()?;
        if first.kind == TokenKind::Eof {
            return Err(self.err(
                &first,
                "empty model: expected a preamble (`discount:`, `values:`, `states:`, `actions:`, `observations:`)",
            ));
        }
        loop {
            let t = self.next()?;
            match t.kind {
                TokenKind::Eof => break,
                TokenKind::Word("discount") => self.discount_item(&t)?,
                TokenKind::Word("values") => self.values_item(&t)?,
                TokenKind::Word("states") => self.names_item(&t, "states")?,
                TokenKind::Word("actions") => self.names_item(&t, "actions")?,
                TokenKind::Word("observations") => self.names_item(&t, "observations")?,
                TokenKind::Word("start") => self.start_item(&t)?,
                TokenKind::Word("T") => self.transition_item(&t)?,
                TokenKind::Word("O") => self.observation_item(&t)?,
                TokenKind::Word("R") => self.reward_item(&t)?,
                TokenKind::Number { .. } => {
                    return Err(self.err(
                        &t,
                        format!(
                            "unexpected {}: expected a statement (`T:`, `O:`, `R:` or a preamble item); \
                             the vector or matrix before it may have more entries than the model's sizes allow",
                            t.kind
                        ),
                    ));
                }
                _ => {
                    return Err(self.err(
                        &t,
                        format!(
                            "expected a statement (`discount:`, `values:`, `states:`, `actions:`, `observations:`, \
                             `start:`, `T:`, `O:` or `R:`), found {}",
                            t.kind
                        ),
                    ));
                }
            }
        }
        self.finish()
    }

    fn discount_item(&mut self, kw: &Token<'a>) -> PResult<()> {
        self.expect_colon("discount")?;
        let t = self.next()?;
        let TokenKind::Number { value, .. } = t.kind else {
            return Err(self.err(&t, format!("expected a number after `discount:`, found {}", t.kind)));
        };
        if !(value > 0.0 && value <= 1.0) {
            return Err(self.err(&t, format!("discount {value} is outside (0, 1]")));
        }
        if self.discount.is_some() {
            self.warn(kw.line, kw.column, "`discount:` given again; the later value wins");
        }
        self.discount = Some(value);
        Ok(())
    }

    fn values_item(&mut self, kw: &Token<'a>) -> PResult<()> {
        self.expect_colon("values")?;
        let t = self.next()?;
        let cost = match t.kind {
            TokenKind::Word("reward") => false,
            TokenKind::Word("cost") => true,
            TokenKind::Word("rewards") => {
                self.warn(t.line, t.column, "`values: rewards` read as `values: reward`");
                false
            }
            TokenKind::Word("costs") => {
                self.warn(t.line, t.column, "`values: costs` read as `values: cost`");
                true
            }
            _ => {
                return Err(self.err(
                    &t,
                    format!("expected `reward` or `cost` after `values:`, found {}", t.kind),
                ));
            }
        };
        if self.cost.is_some() {
            self.warn(kw.line, kw.column, "`values:` given again; the later value wins");
        }
        self.cost = Some(cost);
        Ok(())
    }

    fn names_item(&mut self, kw: &Token<'a>, kind: &'static str) -> PResult<()> {
        self.expect_colon(kind)?;
        if let Some(line) = self.declared.get(kind) {
            return Err(self.err(kw, format!("`{kind}:` declared twice (first at line {line})")));
        }
        if self.body.is_some() {
            return Err(self.err(
                kw,
                format!("`{kind}:` must come before the first `T:`, `O:` or `R:` statement"),
            ));
        }
        self.declared.insert(kind, kw.line);
        let t = self.peek()?;
        let names = match t.kind {
            TokenKind::Number { integer: Some(n), .. } => {
                self.next()?;
                if n == 0 {
                    return Err(self.err(&t, format!("`{kind}:` needs at least one element")));
                }
                if n > MAX_NAMES {
                    return Err(self.err(&t, format!("`{kind}: {n}` is too large (at most {MAX_NAMES})")));
                }
                Names::numbered(kind, n as usize)?
            }
            TokenKind::Word(w) if !SECTION_KEYWORDS.contains(&w) => {
                let mut list: Vec<String> = Vec::new();
                let mut seen: HashMap<&'a str, u32> = HashMap::new();
                while let TokenKind::Word(w) = self.peek()?.kind {
                    if SECTION_KEYWORDS.contains(&w) {
                        break;
                    }
                    let t = self.next()?;
                    if let Some(first) = seen.insert(w, t.line) {
                        return Err(self.err(&t, format!("duplicate name `{w}` in `{kind}:` (first at line {first})")));
                    }
                    list.push(w.to_string());
                }
                Names::new(kind, list).map_err(|e| self.err(&t, e.to_string()))?
            }
            _ => {
                return Err(self.err(
                    &t,
                    format!("expected a count or a list of names after `{kind}:`, found {}", t.kind),
                ));
            }
        };
        match kind {
            "states" => self.states = Some(names),
            "actions" => self.actions = Some(names),
            _ => self.observations = Some(names),
        }
        Ok(())
    }

    fn names(&self, space: Space) -> Option<&Names> {
        match space {
            Space::State => self.states.as_ref(),
            Space::Action => self.actions.as_ref(),
            Space::Observation => self.observations.as_ref(),
        }
    }

    /// One index position: a name, a number or `*`.
    fn selector(&mut self, space: Space, allow_star: bool) -> PResult<Sel> {
        let t = self.next()?;
        let names = self
            .names(space)
            .ok_or_else(|| self.err(&t, "internal: namespace missing"))?;
        let n = names.len();
        match t.kind {
            TokenKind::Star if allow_star => Ok(Sel::All),
            TokenKind::Number { integer: Some(i), .. } => {
                if (i as usize) < n {
                    Ok(Sel::One(i as u32))
                } else {
                    Err(self.err(
                        &t,
                        format!(
                            "{} index {i} is out of range: there are {n} {}s",
                            space.noun(),
                            space.noun()
                        ),
                    ))
                }
            }
            TokenKind::Word(w) => match names.index_of(w) {
                Some(i) => Ok(Sel::One(i as u32)),
                None => Err(self.err(&t, format!("unknown {} `{w}`{}", space.noun(), suggestions(names)))),
            },
            _ => Err(self.err(
                &t,
                format!(
                    "expected {} name or index{}, found {}",
                    space.noun(),
                    if allow_star { " or `*`" } else { "" },
                    t.kind
                ),
            )),
        }
    }

    fn start_item(&mut self, kw: &Token<'a>) -> PResult<()> {
        let Some(ns) = self.states.as_ref().map(Names::len) else {
            return Err(self.err(kw, "`start:` before `states:`: declare the states first"));
        };
        if self.start.is_some() {
            self.warn(kw.line, kw.column, "`start` given again; the later one wins");
        }
        self.start_pos = (kw.line, kw.column);
        let t = self.next()?;
        let mode = match t.kind {
            TokenKind::Colon => None,
            TokenKind::Word(m @ ("include" | "exclude")) => {
                self.expect_colon(m)?;
                Some(m)
            }
            _ => {
                return Err(self.err(
                    &t,
                    format!("expected `:`, `include:` or `exclude:` after `start`, found {}", t.kind),
                ));
            }
        };
        if let Some(mode) = mode {
            let mut chosen = vec![false; ns];
            let mut any = false;
            loop {
                let p = self.peek()?;
                let is_ref = match p.kind {
                    TokenKind::Word(w) => !SECTION_KEYWORDS.contains(&w),
                    TokenKind::Number { integer: Some(_), .. } => true,
                    _ => false,
                };
                if !is_ref {
                    break;
                }
                let Sel::One(i) = self.selector(Space::State, false)? else {
                    unreachable!("stars are refused above")
                };
                chosen[i as usize] = true;
                any = true;
            }
            if !any {
                let p = self.peek()?;
                return Err(self.err(
                    &p,
                    format!("expected state names after `start {mode}:`, found {}", p.kind),
                ));
            }
            let include = mode == "include";
            let count = chosen.iter().filter(|&&c| c == include).count();
            if count == 0 {
                return Err(self.err(kw, "`start exclude:` excludes every state"));
            }
            let p = 1.0 / count as f64;
            self.start = Some(chosen.iter().map(|&c| if c == include { p } else { 0.0 }).collect());
            return Ok(());
        }
        let t = self.peek()?;
        let start = match t.kind {
            TokenKind::Word("uniform") => {
                self.next()?;
                vec![1.0 / ns as f64; ns]
            }
            TokenKind::Word(w) if !SECTION_KEYWORDS.contains(&w) => {
                let Sel::One(i) = self.selector(Space::State, false)? else {
                    unreachable!("stars are refused above")
                };
                let mut v = vec![0.0; ns];
                v[i as usize] = 1.0;
                v
            }
            TokenKind::Number { .. } => {
                let mut v = Vec::with_capacity(ns);
                for k in 0..ns {
                    v.push(self.probability(|| format!("entry {} of {ns} of the start vector", k + 1))?);
                }
                v
            }
            _ => {
                return Err(self.err(
                    &t,
                    format!(
                        "expected a probability vector, `uniform` or a state name after `start:`, found {}",
                        t.kind
                    ),
                ));
            }
        };
        self.start = Some(start);
        Ok(())
    }

    /// A number in [0, 1]; `what` describes it for messages.
    fn probability(&mut self, what: impl FnOnce() -> String) -> PResult<f64> {
        let t = self.next()?;
        match t.kind {
            TokenKind::Number { value, .. } if (0.0..=1.0).contains(&value) => Ok(value),
            TokenKind::Number { text, .. } => {
                Err(self.err(&t, format!("probability `{text}` is outside [0, 1] ({})", what())))
            }
            _ => Err(self.err(&t, format!("expected a probability for {}, found {}", what(), t.kind))),
        }
    }

    /// Reads `rows * cols` probabilities and records where each row starts,
    /// as statement ids, so that a bad row sum points at the row itself.
    fn probability_matrix(&mut self, matrix: &str, rows: usize, cols: usize) -> PResult<(Vec<f64>, Vec<u32>)> {
        let mut v = Vec::with_capacity(rows * cols);
        let mut starts = Vec::with_capacity(rows);
        for k in 0..rows * cols {
            if k % cols == 0 {
                let t = self.peek()?;
                starts.push(self.statement_id(&t));
            }
            v.push(self.probability(|| {
                format!(
                    "entry {} of {} of the {matrix} matrix (row {}, column {})",
                    k + 1,
                    rows * cols,
                    k / cols,
                    k % cols
                )
            })?);
        }
        Ok((v, starts))
    }

    fn real(&mut self, what: impl FnOnce() -> String) -> PResult<f64> {
        let t = self.next()?;
        match t.kind {
            TokenKind::Number { value, .. } => Ok(value),
            _ => Err(self.err(&t, format!("expected a number for {}, found {}", what(), t.kind))),
        }
    }

    /// Sizes the body when the first T/O/R statement arrives.
    fn body(&mut self, kw: &Token<'a>) -> PResult<&mut Body> {
        if self.body.is_none() {
            let missing: Vec<&str> = [
                ("states", self.states.is_none()),
                ("actions", self.actions.is_none()),
                ("observations", self.observations.is_none()),
            ]
            .iter()
            .filter(|(_, m)| *m)
            .map(|(n, _)| *n)
            .collect();
            if !missing.is_empty() {
                let what = missing.iter().map(|m| format!("`{m}:`")).collect::<Vec<_>>().join(", ");
                return Err(self.err(
                    kw,
                    format!("missing preamble: {what} must be declared before the first `T:`, `O:` or `R:` statement"),
                ));
            }
            let ns = self.states.as_ref().map_or(0, Names::len);
            let na = self.actions.as_ref().map_or(0, Names::len);
            let no = self.observations.as_ref().map_or(0, Names::len);
            let cells = na.checked_mul(ns).and_then(|x| x.checked_mul(no));
            if cells.is_none_or(|c| c > 1 << 31) {
                return Err(self.err(
                    kw,
                    format!("model too large: {ns} states x {na} actions x {no} observations"),
                ));
            }
            self.body = Some(Body {
                ns,
                na,
                no,
                trans: vec![Row::Sparse(Vec::new()); na * ns],
                trans_origin: vec![NEVER; na * ns],
                obs: vec![0.0; na * ns * no],
                obs_origin: vec![NEVER; na * ns],
                reward_specs: Vec::new(),
                reward_index: HashMap::new(),
                resets: Vec::new(),
            });
        }
        match self.body.as_mut() {
            Some(b) => Ok(b),
            None => unreachable!("initialised above"),
        }
    }

    fn statement_id(&mut self, kw: &Token<'a>) -> u32 {
        self.statements.push((kw.line, kw.column));
        (self.statements.len() - 1) as u32
    }

    fn transition_item(&mut self, kw: &Token<'a>) -> PResult<()> {
        self.body(kw)?;
        let id = self.statement_id(kw);
        self.expect_colon("T")?;
        let a = self.selector(Space::Action, true)?;
        let ns = self.body_mut().ns;
        let (s, fill) = if self.peek()?.kind != TokenKind::Colon {
            // Whole matrix.
            let fill = match word(&self.peek()?) {
                Some("uniform") => TFill::Uniform,
                Some("identity") => TFill::Identity,
                _ => {
                    let (v, starts) = self.probability_matrix("T", ns, ns)?;
                    TFill::Matrix(v, starts)
                }
            };
            (Sel::All, fill)
        } else {
            self.next()?;
            let s = self.selector(Space::State, true)?;
            let fill = if self.peek()?.kind != TokenKind::Colon {
                // One row.
                let t = self.peek()?;
                match word(&t) {
                    Some("uniform") => TFill::Uniform,
                    Some("reset") => TFill::Reset,
                    Some("identity") => {
                        return Err(self.err(&t, "`identity` gives a whole matrix: write `T: action identity`"));
                    }
                    _ => {
                        let mut v = Vec::with_capacity(ns);
                        for k in 0..ns {
                            v.push(self.probability(|| format!("entry {} of {ns} of the T row", k + 1))?);
                        }
                        TFill::Row(v)
                    }
                }
            } else {
                self.next()?;
                let s2 = self.selector(Space::State, true)?;
                let t = self.peek()?;
                if t.kind == TokenKind::Colon {
                    return Err(self.err(
                        &t,
                        "too many `:` in a T statement: it takes at most `T: action : start-state : end-state probability`",
                    ));
                }
                TFill::Entry(s2, self.probability(|| "a T entry".into())?)
            };
            (s, fill)
        };
        if matches!(fill, TFill::Uniform | TFill::Identity | TFill::Reset) {
            self.next()?;
        }
        let body = self.body_mut();
        for a in a.range(body.na) {
            for s in s.range(ns) {
                let r = a * ns + s;
                body.trans_origin[r] = id;
                match &fill {
                    TFill::Uniform => body.trans[r].fill(1.0 / ns as f64, ns),
                    TFill::Identity => body.trans[r] = Row::Sparse(vec![(s as u32, 1.0)]),
                    TFill::Reset => body.resets.push((a, s)),
                    TFill::Row(v) => body.trans[r].assign(v),
                    TFill::Matrix(v, starts) => {
                        body.trans_origin[r] = starts[s];
                        body.trans[r].assign(&v[s * ns..(s + 1) * ns]);
                    }
                    TFill::Entry(Sel::One(j), p) => body.trans[r].set(*j, *p, ns),
                    TFill::Entry(Sel::All, p) => body.trans[r].fill(*p, ns),
                }
            }
        }
        Ok(())
    }

    fn body_mut(&mut self) -> &mut Body {
        match self.body.as_mut() {
            Some(b) => b,
            None => unreachable!("callers size the body first"),
        }
    }

    fn observation_item(&mut self, kw: &Token<'a>) -> PResult<()> {
        self.body(kw)?;
        let id = self.statement_id(kw);
        self.expect_colon("O")?;
        let a = self.selector(Space::Action, true)?;
        let Some((ns, no)) = self.body.as_ref().map(|b| (b.ns, b.no)) else {
            unreachable!("body initialised")
        };
        // (end states, observations, values): a value list of length
        // |s2| * |o| or a single value for every cell.
        let (s2, o, fill): (Sel, Sel, Fill) = if self.peek()?.kind != TokenKind::Colon {
            let t = self.peek()?;
            let fill = match t.kind {
                TokenKind::Word("uniform") => {
                    self.next()?;
                    Fill::Constant(1.0 / no as f64)
                }
                TokenKind::Word("identity") => {
                    return Err(self.err(&t, "`identity` is only defined for T matrices"));
                }
                _ => {
                    let (v, starts) = self.probability_matrix("O", ns, no)?;
                    Fill::Matrix(v, starts)
                }
            };
            (Sel::All, Sel::All, fill)
        } else {
            self.next()?;
            let s2 = self.selector(Space::State, true)?;
            if self.peek()?.kind != TokenKind::Colon {
                let t = self.peek()?;
                let fill = match t.kind {
                    TokenKind::Word("uniform") => {
                        self.next()?;
                        Fill::Constant(1.0 / no as f64)
                    }
                    _ => {
                        let mut v = Vec::with_capacity(no);
                        for k in 0..no {
                            v.push(self.probability(|| format!("entry {} of {no} of the O row", k + 1))?);
                        }
                        Fill::Row(v)
                    }
                };
                (s2, Sel::All, fill)
            } else {
                self.next()?;
                let o = self.selector(Space::Observation, true)?;
                let t = self.peek()?;
                if t.kind == TokenKind::Colon {
                    return Err(self.err(
                        &t,
                        "too many `:` in an O statement: it takes at most `O: action : end-state : observation probability`",
                    ));
                }
                let p = self.probability(|| "an O entry".into())?;
                (s2, o, Fill::Constant(p))
            }
        };
        let body = self.body_mut();
        for a in a.range(body.na) {
            for s in s2.range(ns) {
                body.obs_origin[a * ns + s] = match &fill {
                    Fill::Matrix(_, starts) => starts[s],
                    _ => id,
                };
                let base = (a * ns + s) * no;
                for o in o.range(no) {
                    body.obs[base + o] = match &fill {
                        Fill::Constant(p) => *p,
                        Fill::Row(v) => v[o],
                        Fill::Matrix(m, _) => m[s * no + o],
                    };
                }
            }
        }
        Ok(())
    }

    fn reward_item(&mut self, kw: &Token<'a>) -> PResult<()> {
        self.body(kw)?;
        self.expect_colon("R")?;
        let a = self.selector(Space::Action, true)?;
        let t = self.next()?;
        if t.kind != TokenKind::Colon {
            return Err(self.err(
                &t,
                format!("expected `:` and a start state after `R: action`, found {}", t.kind),
            ));
        }
        let s = self.selector(Space::State, true)?;
        let Some((ns, no)) = self.body.as_ref().map(|b| (b.ns, b.no)) else {
            unreachable!("body initialised")
        };
        let spec = if self.peek()?.kind != TokenKind::Colon {
            let mut v = Vec::with_capacity(ns * no);
            for k in 0..ns * no {
                v.push(self.real(|| format!("entry {} of {} of the R matrix", k + 1, ns * no))?);
            }
            RewardSpec {
                s2: Sel::All,
                o: Sel::All,
                values: RewardValues::Matrix(v),
            }
        } else {
            self.next()?;
            let s2 = self.selector(Space::State, true)?;
            if self.peek()?.kind != TokenKind::Colon {
                let mut v = Vec::with_capacity(no);
                for k in 0..no {
                    v.push(self.real(|| format!("entry {} of {no} of the R row", k + 1))?);
                }
                RewardSpec {
                    s2,
                    o: Sel::All,
                    values: RewardValues::Row(v),
                }
            } else {
                self.next()?;
                let o = self.selector(Space::Observation, true)?;
                let t = self.peek()?;
                if t.kind == TokenKind::Colon {
                    return Err(self.err(
                        &t,
                        "too many `:` in an R statement: it takes at most `R: action : start-state : end-state : observation value`",
                    ));
                }
                let v = self.real(|| "an R entry".into())?;
                RewardSpec {
                    s2,
                    o,
                    values: RewardValues::One(v),
                }
            }
        };
        let body = self.body_mut();
        let id = body.reward_specs.len() as u32;
        body.reward_specs.push(spec);
        body.reward_index.entry((a.key(), s.key())).or_default().push(id);
        Ok(())
    }

    fn finish(mut self) -> Result<Parsed> {
        let (eof_line, eof_col) = self.eof;
        let Some(mut body) = self.body.take() else {
            let missing = ["states", "actions", "observations"]
                .into_iter()
                .find(|k| !self.declared.contains_key(k));
            return Err(self.err_at(
                eof_line,
                eof_col,
                match missing {
                    Some(k) => format!("missing preamble: no `{k}:` declaration"),
                    None => "the model has no `T:` and `O:` statements".to_string(),
                },
            ));
        };
        let (ns, na, no) = (body.ns, body.na, body.no);
        let discount = match self.discount {
            Some(d) => d,
            None => {
                self.warn(
                    1,
                    1,
                    "no `discount:` line; the model is taken as undiscounted (discount 1)",
                );
                1.0
            }
        };
        let cost = match self.cost {
            Some(c) => c,
            None => {
                self.warn(1, 1, "no `values:` line; the numbers in `R:` are taken as rewards");
                false
            }
        };
        let start = self.start.take().unwrap_or_else(|| vec![1.0 / ns as f64; ns]);
        let start_sum: f64 = start.iter().sum();
        if (start_sum - 1.0).abs() > PROBABILITY_TOLERANCE {
            let (l, c) = self.start_pos;
            return Err(self.err_at(
                l,
                c,
                format!("start belief sums to {start_sum}, expected 1 (within 1e-5)"),
            ));
        }
        for &(a, s) in &body.resets {
            body.trans[a * ns + s].assign(&start);
        }

        let states = self.states.take().unwrap_or_else(|| unreachable!("checked by body()"));
        let actions = self.actions.take().unwrap_or_else(|| unreachable!("checked by body()"));
        let observations = self
            .observations
            .take()
            .unwrap_or_else(|| unreachable!("checked by body()"));

        let row_error = |this: &Self, matrix: &str, origin: u32, a: usize, s: usize, sum: f64| {
            let (line, col) = if origin == NEVER {
                (eof_line, eof_col)
            } else {
                this.statements[origin as usize]
            };
            let never = if origin == NEVER {
                " (no statement gives this row)"
            } else {
                ""
            };
            this.err_at(
                line,
                col,
                format!(
                    "{matrix} row for action `{}` and state `{}` sums to {sum}, expected 1 (within 1e-5){never}",
                    actions.name(a),
                    states.name(s),
                ),
            )
        };
        let mut transitions = Vec::with_capacity(na);
        for a in 0..na {
            let mut rows = Vec::with_capacity(ns);
            for s in 0..ns {
                let r = a * ns + s;
                let entries = body.trans[r].entries();
                let sum: f64 = entries.iter().map(|e| e.1).sum();
                if (sum - 1.0).abs() > PROBABILITY_TOLERANCE {
                    return Err(row_error(&self, "T", body.trans_origin[r], a, s, sum));
                }
                rows.push(entries);
                body.trans[r] = Row::Sparse(Vec::new());
            }
            transitions
                .push(SparseMatrix::from_rows(ns, rows).map_err(|e| self.err_at(eof_line, eof_col, e.to_string()))?);
        }
        let mut observation_probs = Vec::with_capacity(na);
        for a in 0..na {
            for s in 0..ns {
                let base = (a * ns + s) * no;
                let sum: f64 = body.obs[base..base + no].iter().sum();
                if (sum - 1.0).abs() > PROBABILITY_TOLERANCE {
                    return Err(row_error(&self, "O", body.obs_origin[a * ns + s], a, s, sum));
                }
            }
            let obs = &body.obs;
            observation_probs.push(ObservationMatrix::from_fn(ns, no, |s, o| obs[(a * ns + s) * no + o]));
        }
        let sign = if cost { -1.0 } else { 1.0 };
        let rewards = expected_rewards(&body, &transitions, &observation_probs, sign);

        let model = Pomdp::new(ModelParts {
            states: states.as_slice().to_vec(),
            actions: actions.as_slice().to_vec(),
            observations: observations.as_slice().to_vec(),
            discount,
            start,
            transitions,
            observation_probs,
            rewards,
        })
        .map_err(|e| self.err_at(eof_line, eof_col, e.to_string()))?;
        Ok(Parsed {
            model,
            warnings: self.warnings,
        })
    }
}

fn word<'a>(t: &Token<'a>) -> Option<&'a str> {
    match t.kind {
        TokenKind::Word(w) => Some(w),
        _ => None,
    }
}

/// What a `T:` statement sets in each row it covers. Matrix values come
/// with the statement id of each row's first number.
enum TFill {
    Uniform,
    Identity,
    Reset,
    Row(Vec<f64>),
    Matrix(Vec<f64>, Vec<u32>),
    Entry(Sel, f64),
}

enum Fill {
    Constant(f64),
    Row(Vec<f64>),
    Matrix(Vec<f64>, Vec<u32>),
}

/// `R(s, a) = sum_{s', o} T(s, a, s') O(a, s', o) R(a, s, s', o)`, normalised by
/// the row's mass, with the last matching statement deciding each cell.
fn expected_rewards(
    body: &Body,
    transitions: &[SparseMatrix],
    observation_probs: &[ObservationMatrix],
    sign: f64,
) -> Vec<Vec<f64>> {
    let (ns, na, no) = (body.ns, body.na, body.no);
    let mut rewards = vec![vec![0.0; ns]; na];
    if body.reward_specs.is_empty() {
        return rewards;
    }
    let empty = Vec::new();
    let mut candidates: Vec<u32> = Vec::new();
    for (a, rewards_a) in rewards.iter_mut().enumerate() {
        let b = &observation_probs[a];
        // Observations with positive probability, per end state.
        let support: Vec<Vec<(u32, f64)>> = (0..ns)
            .map(|s2| {
                (0..no)
                    .filter_map(|o| {
                        let p = b.get(s2, o);
                        (p > 0.0).then_some((o as u32, p))
                    })
                    .collect()
            })
            .collect();
        for (s, reward) in rewards_a.iter_mut().enumerate() {
            candidates.clear();
            for key in [
                (Some(a as u32), Some(s as u32)),
                (Some(a as u32), None),
                (None, Some(s as u32)),
                (None, None),
            ] {
                candidates.extend(body.reward_index.get(&key).unwrap_or(&empty));
            }
            if candidates.is_empty() {
                continue;
            }
            candidates.sort_unstable_by(|x, y| y.cmp(x));
            let top = &body.reward_specs[candidates[0] as usize];
            if top.covers_everything() {
                *reward = sign * top.value(0, 0, no);
                continue;
            }
            let (cols, vals) = transitions[a].row(s);
            let (mut num, mut den) = (0.0, 0.0);
            let mut single: Option<f64> = None;
            let mut uniform_value = true;
            for (&s2, &t) in cols.iter().zip(vals) {
                for &(o, p) in &support[s2 as usize] {
                    let v = candidates
                        .iter()
                        .map(|&k| &body.reward_specs[k as usize])
                        .find(|spec| spec.s2.matches(s2 as usize) && spec.o.matches(o as usize))
                        .map_or(0.0, |spec| spec.value(s2 as usize, o as usize, no));
                    match single {
                        None => single = Some(v),
                        Some(x) if x != v => uniform_value = false,
                        _ => {}
                    }
                    num += t * p * v;
                    den += t * p;
                }
            }
            // A cell set that shares one value gets that value exactly, so
            // that writing `R: a : s : * : * v` reads back bit for bit.
            *reward = sign
                * match single {
                    Some(v) if uniform_value => v,
                    _ if den > 0.0 => num / den,
                    _ => 0.0,
                };
        }
    }
    rewards
}

fn suggestions(names: &Names) -> String {
    let list = names.as_slice();
    if list.len() <= 12 {
        format!(" (expected one of: {})", list.join(", "))
    } else {
        format!(" ({} names, e.g. {}, ...)", list.len(), list[..5].join(", "))
    }
}

/// Writes a model in `.POMDP` format. Reading the text back gives an
/// identical model: numbers are printed in Rust's shortest round-trip form.
pub fn write_pomdp(model: &Pomdp) -> String {
    let mut out = String::new();
    let ns = model.num_states();
    let no = model.num_observations();
    let sn = |s: usize| model.states().name(s).to_string();
    let an = |a: usize| model.actions().name(a).to_string();
    let names = |n: &Names| {
        if n.is_numbered() {
            n.len().to_string()
        } else {
            n.as_slice().join(" ")
        }
    };
    // Writing to a String cannot fail.
    let _ = writeln!(out, "# written by pomdp-core {}", env!("CARGO_PKG_VERSION"));
    let _ = writeln!(out, "discount: {:?}", model.discount());
    let _ = writeln!(out, "values: reward");
    let _ = writeln!(out, "states: {}", names(model.states()));
    let _ = writeln!(out, "actions: {}", names(model.actions()));
    let _ = writeln!(out, "observations: {}", names(model.observations()));
    let _ = write!(out, "start:");
    for p in model.start() {
        let _ = write!(out, " {p:?}");
    }
    out.push_str("\n\n");

    for a in 0..model.num_actions() {
        let t = model.transition(a);
        for s in 0..ns {
            let (cols, vals) = t.row(s);
            if cols.len() * 3 > ns {
                let _ = write!(out, "T: {} : {}\n ", an(a), sn(s));
                let mut k = 0;
                for j in 0..ns {
                    let v = if k < cols.len() && cols[k] as usize == j {
                        k += 1;
                        vals[k - 1]
                    } else {
                        0.0
                    };
                    let _ = write!(out, " {v:?}");
                }
                out.push('\n');
            } else {
                for (&c, &v) in cols.iter().zip(vals) {
                    let _ = writeln!(out, "T: {} : {} : {} {v:?}", an(a), sn(s), sn(c as usize));
                }
            }
        }
    }
    out.push('\n');

    let shared = model.observations_independent_of_action();
    let actions: Vec<(String, usize)> = if shared {
        vec![("*".to_string(), 0)]
    } else {
        (0..model.num_actions()).map(|a| (an(a), a)).collect()
    };
    for (label, a) in actions {
        let b = model.observation(a);
        for s in 0..ns {
            let _ = write!(out, "O: {label} : {}\n ", sn(s));
            for o in 0..no {
                let _ = write!(out, " {:?}", b.get(s, o));
            }
            out.push('\n');
        }
    }
    out.push('\n');

    for a in 0..model.num_actions() {
        for (s, &r) in model.reward_column(a).iter().enumerate() {
            if r != 0.0 {
                let _ = writeln!(out, "R: {} : {} : * : * {r:?}", an(a), sn(s));
            }
        }
    }
    out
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
}
