//! The preamble of a `.POMDP` file: `discount:`, `values:`, `states:`,
//! `actions:`, `observations:` and `start`, in any order, up to the first
//! `T:`, `O:` or `R:` statement.
//!
//! Its result, [`Preamble`], holds the three namespaces as plain fields: the
//! body is parsed only once they are all known, so no later stage has to ask
//! whether they are. `discount:`, `values:` and `start` may also stand among
//! the statements; [`Settings`] holds them and reads them in either stage.

use std::borrow::Cow;

use super::lexer::{Pos, Token, TokenKind, Tokens};
use super::{is_keyword, not_a_statement};
use crate::error::{Error, Result, echo};
use crate::format::footprint::{self, Footprint};
use crate::model::Names;

/// Largest count a `states:`, `actions:` or `observations:` line may give:
/// indices are 32-bit, and beyond it the names alone would take gigabytes.
const MAX_NAMES: u64 = 1 << 24;

/// A namespace as declared: a count, whose names `0`, `1`, ... are made
/// only once the whole file has been read, or a list of names.
pub(super) enum Namespace {
    Numbered(usize),
    Listed(Names),
}

impl Namespace {
    pub fn len(&self) -> usize {
        match self {
            Namespace::Numbered(n) => *n,
            Namespace::Listed(names) => names.len(),
        }
    }

    /// The position of a name given as a word; a numbered namespace has
    /// none (its names are digits, which are read as indices).
    pub fn index_of(&self, name: &str) -> Option<usize> {
        match self {
            Namespace::Numbered(_) => None,
            Namespace::Listed(names) => names.index_of(name),
        }
    }

    /// The name at position `i`.
    pub fn name(&self, i: usize) -> Cow<'_, str> {
        match self {
            Namespace::Numbered(_) => Cow::Owned(i.to_string()),
            Namespace::Listed(names) => Cow::Borrowed(names.name(i)),
        }
    }

    /// The names and their characters, for the memory estimate.
    fn footprint(&self) -> Footprint {
        match self {
            Namespace::Numbered(n) => footprint::numbered_names(*n as u64),
            Namespace::Listed(names) => Footprint {
                names: names.len() as u64,
                name_chars: names.as_slice().iter().map(|n| n.len() as u64).sum(),
                ..Footprint::default()
            },
        }
    }

    /// The names in position order, for the model.
    pub fn into_names(self) -> Vec<String> {
        match self {
            Namespace::Numbered(n) => (0..n).map(|i| i.to_string()).collect(),
            Namespace::Listed(names) => names.into_vec(),
        }
    }
}

/// One of the three namespaces; an index position refers to one of them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Space {
    State = 0,
    Action = 1,
    Observation = 2,
}

impl Space {
    const ALL: [Space; 3] = [Space::State, Space::Action, Space::Observation];

    pub fn noun(self) -> &'static str {
        match self {
            Space::State => "state",
            Space::Action => "action",
            Space::Observation => "observation",
        }
    }

    /// The preamble keyword that declares it.
    fn keyword(self) -> &'static str {
        match self {
            Space::State => "states",
            Space::Action => "actions",
            Space::Observation => "observations",
        }
    }
}

/// The start belief as given, with where, for a bad sum.
pub(super) struct Start {
    pub belief: Vec<f64>,
    pub pos: Pos,
}

/// The items that may stand anywhere in the file; the last of each wins.
#[derive(Default)]
pub(super) struct Settings {
    pub discount: Option<f64>,
    pub cost: Option<bool>,
    pub start: Option<Start>,
}

/// The preamble with all three namespaces declared: what the body is read
/// against.
pub(super) struct Preamble {
    pub states: Namespace,
    pub actions: Namespace,
    pub observations: Namespace,
    pub ns: usize,
    pub na: usize,
    pub no: usize,
    /// The memory the declared sizes imply: the model with one transition
    /// probability per row, its observation tables, and the text.
    pub footprint: Footprint,
    /// The line that declared each namespace, by [`Space`].
    declared_at: [u32; 3],
    pub settings: Settings,
}

impl Preamble {
    /// Reads the preamble up to (not including) the first `T:`, `O:` or `R:`.
    pub fn parse(tokens: &mut Tokens<'_>) -> Result<Self> {
        let first = tokens.peek()?;
        if first.kind == TokenKind::Eof {
            return Err(tokens.error(
                &first,
                "empty model: expected a preamble (`discount:`, `values:`, `states:`, `actions:`, `observations:`)",
            ));
        }
        let mut declared: [Option<(Namespace, u32)>; 3] = [None, None, None];
        let mut settings = Settings::default();
        loop {
            let t = tokens.peek()?;
            let space = match t.kind {
                TokenKind::Word("T" | "O" | "R") => return Self::complete(tokens, &t, declared, settings),
                TokenKind::Eof => return Err(Self::missing_at_end(tokens, &t, &declared)),
                TokenKind::Word("states") => Space::State,
                TokenKind::Word("actions") => Space::Action,
                TokenKind::Word("observations") => Space::Observation,
                TokenKind::Word("start") => {
                    tokens.next()?;
                    let Some((states, _)) = &declared[Space::State as usize] else {
                        return Err(tokens.error(&t, "`start:` before `states:`: declare the states first"));
                    };
                    settings.read_start(tokens, &t, states)?;
                    continue;
                }
                _ => {
                    tokens.next()?;
                    settings.read(tokens, &t)?;
                    continue;
                }
            };
            tokens.next()?;
            tokens.expect_colon(space.keyword())?;
            if let Some((_, line)) = &declared[space as usize] {
                return Err(declared_twice(tokens, &t, space, *line));
            }
            declared[space as usize] = Some((read_names(tokens, space.keyword())?, t.line));
        }
    }

    /// The preamble once the first statement `kw` shows that it has ended.
    fn complete(
        tokens: &Tokens<'_>,
        kw: &Token<'_>,
        declared: [Option<(Namespace, u32)>; 3],
        settings: Settings,
    ) -> Result<Self> {
        let [
            Some((states, s_line)),
            Some((actions, a_line)),
            Some((observations, o_line)),
        ] = declared
        else {
            let what: Vec<String> = Space::ALL
                .iter()
                .filter(|s| declared[**s as usize].is_none())
                .map(|s| format!("`{}:`", s.keyword()))
                .collect();
            return Err(tokens.error(
                kw,
                format!(
                    "missing preamble: {} must be declared before the first `T:`, `O:` or `R:` statement",
                    what.join(", ")
                ),
            ));
        };
        let (ns, na, no) = (states.len(), actions.len(), observations.len());
        let [s, a, o] = [&states, &actions, &observations].map(Namespace::footprint);
        let footprint = Footprint {
            text: tokens.text_len(),
            names: s.names + a.names + o.names,
            name_chars: s.name_chars + a.name_chars + o.name_chars,
            states: ns as u64,
            actions: na as u64,
            observations: no as u64,
            reader: super::body::storage_bytes(ns, na, no),
            ..Footprint::default()
        };
        tokens.check_budget(kw.pos(), &footprint, || {
            format!("the model declared ({})", footprint.sizes())
        })?;
        Ok(Self {
            states,
            actions,
            observations,
            ns,
            na,
            no,
            footprint,
            declared_at: [s_line, a_line, o_line],
            settings,
        })
    }

    /// The error for a file that ends inside its preamble.
    fn missing_at_end(tokens: &Tokens<'_>, eof: &Token<'_>, declared: &[Option<(Namespace, u32)>; 3]) -> Error {
        let message = match Space::ALL.iter().find(|s| declared[**s as usize].is_none()) {
            Some(s) => format!("missing preamble: no `{}:` declaration", s.keyword()),
            None => "the model has no `T:` and `O:` statements".to_string(),
        };
        tokens.error(eof, message)
    }

    pub fn names(&self, space: Space) -> &Namespace {
        match space {
            Space::State => &self.states,
            Space::Action => &self.actions,
            Space::Observation => &self.observations,
        }
    }

    /// Reads a preamble item that stands among the statements, whose keyword
    /// `kw` was just read: a setting, or a namespace declared again.
    pub fn read_late_item(&mut self, tokens: &mut Tokens<'_>, kw: &Token<'_>) -> Result<()> {
        let space = match kw.kind {
            TokenKind::Word("start") => return self.settings.read_start(tokens, kw, &self.states),
            TokenKind::Word("states") => Space::State,
            TokenKind::Word("actions") => Space::Action,
            TokenKind::Word("observations") => Space::Observation,
            _ => return self.settings.read(tokens, kw),
        };
        tokens.expect_colon(space.keyword())?;
        Err(declared_twice(tokens, kw, space, self.declared_at[space as usize]))
    }
}

fn declared_twice(tokens: &Tokens<'_>, kw: &Token<'_>, space: Space, first: u32) -> Error {
    tokens.error(
        kw,
        format!("`{}:` declared twice (first at line {first})", space.keyword()),
    )
}

/// A count (names `0`, `1`, ...) or a list of names, after `kind:`.
fn read_names(tokens: &mut Tokens<'_>, kind: &'static str) -> Result<Namespace> {
    let t = tokens.peek()?;
    match t.kind {
        TokenKind::Number { integer: Some(n), .. } => {
            tokens.next()?;
            if n == 0 {
                return Err(tokens.error(&t, format!("`{kind}:` needs at least one element")));
            }
            if n > MAX_NAMES {
                return Err(tokens.error(&t, format!("`{kind}: {n}` is too large (at most {MAX_NAMES})")));
            }
            tokens.check_budget(t.pos(), &footprint::numbered_names(n), || {
                format!("the names of `{kind}: {n}`")
            })?;
            Ok(Namespace::Numbered(n as usize))
        }
        TokenKind::Word(w) if !is_keyword(w) => {
            let mut list: Vec<String> = Vec::new();
            let mut seen: std::collections::HashMap<&str, u32> = std::collections::HashMap::new();
            while let Some(w) = tokens.peek()?.word().filter(|w| !is_keyword(w)) {
                let name = tokens.next()?;
                if let Some(first) = seen.insert(w, name.line) {
                    return Err(tokens.error(
                        &name,
                        format!("duplicate name `{}` in `{kind}:` (first at line {first})", echo(w)),
                    ));
                }
                list.push(w.to_string());
            }
            Names::new(kind, list)
                .map(Namespace::Listed)
                .map_err(|e| tokens.error(&t, e.to_string()))
        }
        _ => Err(tokens.error(
            &t,
            format!("expected a count or a list of names after `{kind}:`, found {}", t.kind),
        )),
    }
}

/// One element of a namespace, by name or by number, from the token `t`
/// just read. `or_star` says, for the message, whether `*` was allowed too.
pub(super) fn element(
    tokens: &Tokens<'_>,
    t: &Token<'_>,
    names: &Namespace,
    space: Space,
    or_star: bool,
) -> Result<u32> {
    let noun = space.noun();
    match t.kind {
        TokenKind::Number { integer: Some(i), .. } => {
            if i < names.len() as u64 {
                Ok(i as u32)
            } else {
                let n = names.len();
                Err(tokens.error(t, format!("{noun} index {i} is out of range: there are {n} {noun}s")))
            }
        }
        TokenKind::Word(w) => match names.index_of(w) {
            Some(i) => Ok(i as u32),
            None => Err(tokens.error(t, format!("unknown {noun} `{}`{}", echo(w), suggestions(names)))),
        },
        _ => Err(tokens.error(
            t,
            format!(
                "expected {noun} name or index{}, found {}",
                if or_star { " or `*`" } else { "" },
                t.kind
            ),
        )),
    }
}

/// The names a misspelt one might have meant: all of a short list, the
/// first few of a long one.
fn suggestions(names: &Namespace) -> String {
    let list = match names {
        Namespace::Numbered(n) => return format!(" (they are numbered 0 to {})", n - 1),
        Namespace::Listed(names) => names.as_slice(),
    };
    let shown = |names: &[String]| names.iter().map(|n| echo(n)).collect::<Vec<_>>().join(", ");
    if list.len() <= 12 {
        format!(" (expected one of: {})", shown(list))
    } else {
        format!(" ({} names, e.g. {}, ...)", list.len(), shown(&list[..5]))
    }
}

impl Settings {
    /// Reads `discount:` or `values:`, whose keyword `kw` was just read;
    /// any other word starts no statement.
    fn read(&mut self, tokens: &mut Tokens<'_>, kw: &Token<'_>) -> Result<()> {
        match kw.kind {
            TokenKind::Word("discount") => self.read_discount(tokens, kw),
            TokenKind::Word("values") => self.read_values(tokens, kw),
            _ => Err(not_a_statement(tokens, kw)),
        }
    }

    fn read_discount(&mut self, tokens: &mut Tokens<'_>, kw: &Token<'_>) -> Result<()> {
        tokens.expect_colon("discount")?;
        let t = tokens.next()?;
        let TokenKind::Number { value, .. } = t.kind else {
            return Err(tokens.error(&t, format!("expected a number after `discount:`, found {}", t.kind)));
        };
        if !(value > 0.0 && value <= 1.0) {
            return Err(tokens.error(&t, format!("discount {value} is outside (0, 1]")));
        }
        if self.discount.is_some() {
            tokens.warn(kw.pos(), "`discount:` given again; the later value wins");
        }
        self.discount = Some(value);
        Ok(())
    }

    fn read_values(&mut self, tokens: &mut Tokens<'_>, kw: &Token<'_>) -> Result<()> {
        tokens.expect_colon("values")?;
        let t = tokens.next()?;
        let cost = match t.kind {
            TokenKind::Word("reward") => false,
            TokenKind::Word("cost") => true,
            TokenKind::Word("rewards") => {
                tokens.warn(t.pos(), "`values: rewards` read as `values: reward`");
                false
            }
            TokenKind::Word("costs") => {
                tokens.warn(t.pos(), "`values: costs` read as `values: cost`");
                true
            }
            _ => {
                return Err(tokens.error(
                    &t,
                    format!("expected `reward` or `cost` after `values:`, found {}", t.kind),
                ));
            }
        };
        if self.cost.is_some() {
            tokens.warn(kw.pos(), "`values:` given again; the later value wins");
        }
        self.cost = Some(cost);
        Ok(())
    }

    /// Reads `start:`, `start include:` or `start exclude:` over `states`.
    fn read_start(&mut self, tokens: &mut Tokens<'_>, kw: &Token<'_>, states: &Namespace) -> Result<()> {
        if self.start.is_some() {
            tokens.warn(kw.pos(), "`start` given again; the later one wins");
        }
        let t = tokens.next()?;
        let belief = match t.kind {
            TokenKind::Colon => read_start_belief(tokens, states)?,
            TokenKind::Word(mode @ ("include" | "exclude")) => {
                tokens.expect_colon(mode)?;
                read_start_subset(tokens, kw, states, mode)?
            }
            _ => {
                return Err(tokens.error(
                    &t,
                    format!("expected `:`, `include:` or `exclude:` after `start`, found {}", t.kind),
                ));
            }
        };
        self.start = Some(Start { belief, pos: kw.pos() });
        Ok(())
    }
}

/// After `start:`: `uniform`, one state, or a probability per state.
fn read_start_belief(tokens: &mut Tokens<'_>, states: &Namespace) -> Result<Vec<f64>> {
    let ns = states.len();
    let t = tokens.peek()?;
    match t.kind {
        TokenKind::Word("uniform") => {
            tokens.next()?;
            Ok(vec![1.0 / ns as f64; ns])
        }
        TokenKind::Word(w) if !is_keyword(w) => {
            let t = tokens.next()?;
            let i = element(tokens, &t, states, Space::State, false)?;
            let mut v = vec![0.0; ns];
            v[i as usize] = 1.0;
            Ok(v)
        }
        TokenKind::Number { .. } => (0..ns)
            .map(|k| tokens.probability(|| format!("entry {} of {ns} of the start vector", k + 1)))
            .collect(),
        _ => Err(tokens.error(
            &t,
            format!(
                "expected a probability vector, `uniform` or a state name after `start:`, found {}",
                t.kind
            ),
        )),
    }
}

/// After `start include:` or `start exclude:`: the uniform belief over the
/// states listed, or over the others.
fn read_start_subset(tokens: &mut Tokens<'_>, kw: &Token<'_>, states: &Namespace, mode: &str) -> Result<Vec<f64>> {
    let mut listed = vec![false; states.len()];
    let mut any = false;
    loop {
        let p = tokens.peek()?;
        let names_a_state = match p.kind {
            TokenKind::Word(w) => !is_keyword(w),
            TokenKind::Number { integer: Some(_), .. } => true,
            _ => false,
        };
        if !names_a_state {
            if !any {
                return Err(tokens.error(
                    &p,
                    format!("expected state names after `start {mode}:`, found {}", p.kind),
                ));
            }
            break;
        }
        let t = tokens.next()?;
        listed[element(tokens, &t, states, Space::State, false)? as usize] = true;
        any = true;
    }
    let include = mode == "include";
    let count = listed.iter().filter(|&&c| c == include).count();
    if count == 0 {
        return Err(tokens.error(kw, "`start exclude:` excludes every state"));
    }
    let p = 1.0 / count as f64;
    Ok(listed.iter().map(|&c| if c == include { p } else { 0.0 }).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn preamble(text: &str) -> Result<Preamble> {
        Preamble::parse(&mut Tokens::new(text, "h.pomdp"))
    }

    #[test]
    fn a_hand_written_header_in_any_order() {
        let p = preamble(
            "observations: 3 # numbered\nstart include: s1 s2\nvalues: cost\nstates: s0 s1 s2 s3\n\
             actions: go stay\ndiscount: 0.75\nstart exclude: 0\nT: * identity\n",
        );
        // `start` before `states:` is refused; declared later it reads.
        let e = p.err().map(|e| e.to_string());
        assert_eq!(
            e.as_deref(),
            Some("h.pomdp:2:1: `start:` before `states:`: declare the states first")
        );
        let p = preamble(
            "observations: 3 # numbered\nvalues: cost\nstates: s0 s1 s2 s3\n\
             actions: go stay\ndiscount: 0.75\nstart exclude: 0\nT: * identity\n",
        )
        .unwrap();
        assert_eq!((p.ns, p.na, p.no), (4, 2, 3));
        assert_eq!(p.states.name(3), "s3");
        assert_eq!(p.actions.index_of("stay"), Some(1));
        assert!(matches!(p.observations, Namespace::Numbered(3)));
        assert_eq!(p.settings.discount, Some(0.75));
        assert_eq!(p.settings.cost, Some(true));
        let start = p.settings.start.unwrap();
        assert_eq!(start.belief, [0.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0]);
        assert_eq!(start.pos, Pos { line: 6, column: 1 });
    }

    #[test]
    fn stops_before_the_first_statement() {
        let mut tokens = Tokens::new("states: 2 actions: 1 observations: 1 O: * uniform", "h");
        let p = Preamble::parse(&mut tokens).unwrap();
        assert_eq!(p.ns, 2);
        assert_eq!(tokens.next().unwrap().kind, TokenKind::Word("O"));
        assert!(p.settings.discount.is_none() && p.settings.start.is_none());
    }

    #[test]
    fn names_by_number_and_by_name() {
        let p = preamble("states: a b c actions: 2 observations: o T: * identity").unwrap();
        let tokens = Tokens::new("", "h");
        let tok = |kind| Token {
            kind,
            line: 1,
            column: 1,
        };
        let number = |i| {
            tok(TokenKind::Number {
                value: i as f64,
                integer: Some(i),
                text: "",
            })
        };
        assert_eq!(
            element(&tokens, &tok(TokenKind::Word("c")), &p.states, Space::State, true).unwrap(),
            2
        );
        assert_eq!(
            element(&tokens, &number(1), &p.actions, Space::Action, true).unwrap(),
            1
        );
        let e = element(&tokens, &number(2), &p.actions, Space::Action, true).unwrap_err();
        assert!(
            e.to_string()
                .ends_with("action index 2 is out of range: there are 2 actions"),
            "{e}"
        );
        let e = element(&tokens, &tok(TokenKind::Star), &p.states, Space::State, false).unwrap_err();
        assert!(
            e.to_string().ends_with("expected state name or index, found `*`"),
            "{e}"
        );
    }

    #[test]
    fn late_items_update_the_settings_and_refuse_namespaces() {
        let mut p = preamble("states: a b actions: x observations: o T:").unwrap();
        let mut tokens = Tokens::new("start: b\ndiscount: 0.5\nactions: y", "h");
        for _ in 0..2 {
            let kw = tokens.next().unwrap();
            p.read_late_item(&mut tokens, &kw).unwrap();
        }
        assert_eq!(
            p.settings.start.as_ref().map(|s| s.belief.clone()),
            Some(vec![0.0, 1.0])
        );
        assert_eq!(p.settings.discount, Some(0.5));
        let kw = tokens.next().unwrap();
        let e = p.read_late_item(&mut tokens, &kw).unwrap_err();
        assert_eq!(e.to_string(), "h:3:1: `actions:` declared twice (first at line 1)");
    }

    #[test]
    fn end_of_file_in_the_preamble_names_what_is_missing() {
        let e = preamble("states: 2\nactions: 2\n").err().map(|e| e.to_string());
        assert_eq!(
            e.as_deref(),
            Some("h.pomdp:3:1: missing preamble: no `observations:` declaration")
        );
        let e = preamble("actions: 2\nT: * identity").err().map(|e| e.to_string());
        assert_eq!(
            e.as_deref(),
            Some(
                "h.pomdp:2:1: missing preamble: `states:`, `observations:` must be declared before the first \
                 `T:`, `O:` or `R:` statement"
            )
        );
    }
}
