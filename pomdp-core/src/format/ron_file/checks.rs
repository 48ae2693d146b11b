//! The checks of a RON model's parts, each naming its field path
//! (`transitions[2][5]`): run on each part as it is deserialised, so that
//! RON places the error at the part, and again on a whole [`ModelData`]
//! when it becomes a [`crate::Pomdp`], with the sizes that only the whole
//! knows.

use std::collections::HashMap;
use std::fmt;
use std::marker::PhantomData;

use serde::Deserialize;
use serde::de::{self, DeserializeSeed, Deserializer, SeqAccess, Visitor};

use super::ModelData;
use crate::error::{Error, Result, echo};
use crate::format::pomdp::pomdp_name_problem;
use crate::model::{PROBABILITY_TOLERANCE, row_sum};

/// A problem with one part: its path and what is wrong.
pub(super) struct Problem {
    path: String,
    message: String,
}

impl Problem {
    fn new(path: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            path: path.into(),
            message: message.into(),
        }
    }
}

impl From<Problem> for Error {
    fn from(p: Problem) -> Self {
        Error::InvalidField {
            path: p.path,
            message: p.message,
        }
    }
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path, self.message)
    }
}

type Checked = std::result::Result<(), Problem>;

fn probability(path: impl FnOnce() -> String, p: f64) -> Checked {
    if p.is_finite() && (0.0..=1.0).contains(&p) {
        Ok(())
    } else {
        Err(Problem::new(path(), format!("{p} is not a probability in [0, 1]")))
    }
}

fn sums_to_one(path: impl FnOnce() -> String, values: impl Iterator<Item = f64>) -> Checked {
    let sum = row_sum(values);
    if (sum - 1.0).abs() <= PROBABILITY_TOLERANCE {
        Ok(())
    } else {
        Err(Problem::new(
            path(),
            format!("sums to {sum}, expected 1 (within {PROBABILITY_TOLERANCE:e})"),
        ))
    }
}

/// Name `i` of the namespace `kind`, after the names `seen` (with their
/// positions). A namespace is either numbered (`"0"`, `"1"`, ... in
/// order, written as a count) or a list of `.POMDP` names, so that a model
/// read from RON can always be written as `.POMDP` and read back.
fn name(kind: &str, i: usize, name: &str, seen: &HashMap<String, usize>, numbered: bool) -> Checked {
    let path = || format!("{kind}[{i}]");
    if let Some(first) = seen.get(name) {
        return Err(Problem::new(
            path(),
            format!("`{}` is given twice (first at {kind}[{first}])", echo(name)),
        ));
    }
    if numbered && name == i.to_string() {
        return Ok(());
    }
    if numbered && i > 0 && pomdp_name_problem(name).is_none() {
        return Err(Problem::new(
            path(),
            format!(
                "`{}` follows the numbered names 0 to {}: the names are either the numbers 0, 1, 2, ... \
                 in order or all .POMDP names",
                echo(name),
                i - 1
            ),
        ));
    }
    match pomdp_name_problem(name) {
        None => Ok(()),
        Some(problem) => Err(Problem::new(path(), problem)),
    }
}

fn transition_row(a: usize, s: usize, row: &[(u32, f64)]) -> Checked {
    for (k, &(_, p)) in row.iter().enumerate() {
        probability(|| format!("transitions[{a}][{s}][{k}]"), p)?;
    }
    // Rows are short: a sorted copy finds a column given twice.
    let mut columns: Vec<(u32, usize)> = row.iter().enumerate().map(|(k, &(c, _))| (c, k)).collect();
    columns.sort_unstable();
    if let Some(w) = columns.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(Problem::new(
            format!("transitions[{a}][{s}]"),
            format!(
                "end state {} is given twice (entries {} and {})",
                w[0].0, w[0].1, w[1].1
            ),
        ));
    }
    sums_to_one(|| format!("transitions[{a}][{s}]"), row.iter().map(|e| e.1))
}

fn observation_row(a: usize, s: usize, row: &[f64]) -> Checked {
    for (o, &p) in row.iter().enumerate() {
        probability(|| format!("observation_probs[{a}][{s}][{o}]"), p)?;
    }
    sums_to_one(|| format!("observation_probs[{a}][{s}]"), row.iter().copied())
}

fn reward_row(a: usize, row: &[f64]) -> Checked {
    match row.iter().position(|r| !r.is_finite()) {
        None => Ok(()),
        Some(s) => Err(Problem::new(
            format!("rewards[{a}][{s}]"),
            format!("{} is not finite", row[s]),
        )),
    }
}

fn start(row: &[f64]) -> Checked {
    for (s, &p) in row.iter().enumerate() {
        probability(|| format!("start[{s}]"), p)?;
    }
    sums_to_one(|| "start".to_string(), row.iter().copied())
}

fn discount(d: f64) -> Checked {
    if d > 0.0 && d <= 1.0 {
        Ok(())
    } else {
        Err(Problem::new("discount", format!("{d} is outside (0, 1]")))
    }
}

fn size(path: impl FnOnce() -> String, found: usize, expected: usize, one_per: &str) -> Checked {
    if found == expected {
        Ok(())
    } else {
        Err(Problem::new(
            path(),
            format!("has {found} entries, expected {expected} (one per {one_per})"),
        ))
    }
}

/// Every check of a whole model's data: each part's, then the sizes and
/// indices that depend on the namespaces.
pub(super) fn model(d: &ModelData) -> Result<()> {
    let (ns, na, no) = (d.states.len(), d.actions.len(), d.observations.len());
    for (kind, names) in [
        ("states", &d.states),
        ("actions", &d.actions),
        ("observations", &d.observations),
    ] {
        if names.is_empty() {
            return Err(Problem::new(kind, "there must be at least one").into());
        }
    }
    discount(d.discount)?;
    size(|| "start".into(), d.start.len(), ns, "state")?;
    start(&d.start)?;
    size(|| "transitions".into(), d.transitions.len(), na, "action")?;
    for (a, rows) in d.transitions.iter().enumerate() {
        size(|| format!("transitions[{a}]"), rows.len(), ns, "start state")?;
        for (s, row) in rows.iter().enumerate() {
            if let Some(k) = row.iter().position(|&(c, _)| c as usize >= ns) {
                return Err(Problem::new(
                    format!("transitions[{a}][{s}][{k}]"),
                    format!("end state {} is out of range: there are {ns} states", row[k].0),
                )
                .into());
            }
            transition_row(a, s, row)?;
        }
    }
    size(|| "observation_probs".into(), d.observation_probs.len(), na, "action")?;
    for (a, rows) in d.observation_probs.iter().enumerate() {
        size(|| format!("observation_probs[{a}]"), rows.len(), ns, "end state")?;
        for (s, row) in rows.iter().enumerate() {
            size(|| format!("observation_probs[{a}][{s}]"), row.len(), no, "observation")?;
            observation_row(a, s, row)?;
        }
    }
    size(|| "rewards".into(), d.rewards.len(), na, "action")?;
    for (a, row) in d.rewards.iter().enumerate() {
        size(|| format!("rewards[{a}]"), row.len(), ns, "state")?;
        reward_row(a, row)?;
    }
    if let Some(k) = d.terminal.iter().position(|&s| s >= ns) {
        return Err(Problem::new(
            format!("terminal[{k}]"),
            format!("state {} is out of range: there are {ns} states", d.terminal[k]),
        )
        .into());
    }
    Ok(())
}

/// A sequence whose `k`-th element is read with the seed `element(k)`.
struct SeqOf<F>(F);

impl<'de, F, S> DeserializeSeed<'de> for SeqOf<F>
where
    F: FnMut(usize) -> S,
    S: DeserializeSeed<'de>,
{
    type Value = Vec<S::Value>;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> std::result::Result<Self::Value, D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de, F, S> Visitor<'de> for SeqOf<F>
where
    F: FnMut(usize) -> S,
    S: DeserializeSeed<'de>,
{
    type Value = Vec<S::Value>;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a list")
    }

    fn visit_seq<A: SeqAccess<'de>>(mut self, mut seq: A) -> std::result::Result<Self::Value, A::Error> {
        let mut out = Vec::new();
        while let Some(v) = seq.next_element_seed((self.0)(out.len()))? {
            out.push(v);
        }
        Ok(out)
    }
}

/// A value of type `T`, refused with RON's position at it when `check`
/// finds a problem.
struct Check<T, F>(F, PhantomData<T>);

fn check<T, F: FnOnce(&T) -> Checked>(f: F) -> Check<T, F> {
    Check(f, PhantomData)
}

impl<'de, T, F> DeserializeSeed<'de> for Check<T, F>
where
    T: Deserialize<'de>,
    F: FnOnce(&T) -> Checked,
{
    type Value = T;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> std::result::Result<T, D::Error> {
        let value = T::deserialize(d)?;
        (self.0)(&value).map_err(de::Error::custom)?;
        Ok(value)
    }
}

/// The names of a namespace, each checked as it is read.
fn names<'de, D: Deserializer<'de>>(d: D, kind: &'static str) -> std::result::Result<Vec<String>, D::Error> {
    struct Names(&'static str);
    impl<'de> Visitor<'de> for Names {
        type Value = Vec<String>;

        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str("a list of names")
        }

        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> std::result::Result<Vec<String>, A::Error> {
            let kind = self.0;
            let mut out = Vec::new();
            let mut seen = HashMap::new();
            let mut numbered = true;
            while let Some(n) = seq.next_element::<String>()? {
                let i = out.len();
                name(kind, i, &n, &seen, numbered).map_err(de::Error::custom)?;
                numbered = numbered && n == i.to_string();
                seen.insert(n.clone(), i);
                out.push(n);
            }
            if out.is_empty() {
                return Err(de::Error::custom(Problem::new(kind, "there must be at least one")));
            }
            Ok(out)
        }
    }
    d.deserialize_seq(Names(kind))
}

/// `states`, each name checked as it is read.
pub(super) fn states<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<Vec<String>, D::Error> {
    names(d, "states")
}

/// `actions`, each name checked as it is read.
pub(super) fn actions<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<Vec<String>, D::Error> {
    names(d, "actions")
}

/// `observations`, each name checked as it is read.
pub(super) fn observations<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<Vec<String>, D::Error> {
    names(d, "observations")
}

/// `discount`, checked.
pub(super) fn discount_field<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<f64, D::Error> {
    check(|&d: &f64| discount(d)).deserialize(d)
}

/// `start`, checked.
pub(super) fn start_field<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<Vec<f64>, D::Error> {
    check(|row: &Vec<f64>| start(row)).deserialize(d)
}

/// `[action][start state] -> [(end state, probability)]`.
type Transitions = Vec<Vec<Vec<(u32, f64)>>>;

/// `transitions`, each row checked as it is read.
pub(super) fn transitions<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<Transitions, D::Error> {
    SeqOf(|a| SeqOf(move |s| check(move |row: &Vec<(u32, f64)>| transition_row(a, s, row)))).deserialize(d)
}

/// `observation_probs`, each row checked as it is read.
pub(super) fn observation_probs<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<Vec<Vec<Vec<f64>>>, D::Error> {
    SeqOf(|a| SeqOf(move |s| check(move |row: &Vec<f64>| observation_row(a, s, row)))).deserialize(d)
}

/// `rewards`, each action's row checked as it is read.
pub(super) fn rewards<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<Vec<Vec<f64>>, D::Error> {
    SeqOf(|a| check(move |row: &Vec<f64>| reward_row(a, row))).deserialize(d)
}
