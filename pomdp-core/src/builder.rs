//! Building a [`Pomdp`] in code, from entries or closures.
//!
//! [`PomdpBuilder`] takes the names of the states, actions and observations,
//! then the model's entries by index, one at a time or from closures:
//!
//! - transitions `T(s, a, s')`;
//! - observations `O(a, s', o)`, per action or shared by every action (then
//!   stored once);
//! - rewards `R(s, a)`, or `R(s, a, s')`, which is taken in expectation over
//!   `T(s, a, .)` as the `.POMDP` reader does;
//! - terminal states, which are made absorbing with zero reward and end
//!   simulated episodes.
//!
//! Entries given more than once are summed (a move that slips into two walls
//! lands on the same cell twice), and [`Built::warnings`] says where that
//! happened. [`PomdpBuilder::build`] then validates the model as
//! [`Pomdp::new`] does, with errors that name the state, action and
//! observation at fault.
//!
//! # Examples
//!
//! The tiger problem (Kaelbling, Littman and Cassandra 1998):
//!
//! ```
//! use pomdp_core::PomdpBuilder;
//!
//! let (left, right) = (0, 1);
//! let (listen, open_left, open_right) = (0, 1, 2);
//! let built = PomdpBuilder::new(
//!     ["tiger-left", "tiger-right"],
//!     ["listen", "open-left", "open-right"],
//!     ["hear-left", "hear-right"],
//! )
//! .discount(0.95)
//! .transitions_from(|s, a| if a == listen { vec![(s, 1.0)] } else { vec![(left, 0.5), (right, 0.5)] })
//! .observations_from(|a, s2| match a {
//!     0 => vec![(s2, 0.85), (1 - s2, 0.15)],
//!     _ => vec![(0, 0.5), (1, 0.5)],
//! })
//! .rewards_from(|s, a| match (s, a) {
//!     (_, 0) => -1.0,
//!     (0, 1) | (1, 2) => -100.0,
//!     _ => 10.0,
//! })
//! .build()?;
//! let model = built.model;
//! assert!(built.warnings.is_empty());
//! assert_eq!(model.reward(right, open_right), -100.0);
//! assert_eq!(model.transition(open_left).get(left, right), 0.5);
//! assert_eq!(model.observation(listen).get(left, 0), 0.85);
//! # Ok::<(), pomdp_core::Error>(())
//! ```

use std::collections::BTreeMap;

use crate::error::{Error, InvalidParameter, Result};
use crate::model::{ModelParts, ObservationMatrix, Pomdp};
use crate::sparse::SparseMatrix;

/// A closure giving `R(s, a, s')`, evaluated on the support of `T(s, a, .)`.
type TransitionReward<'f> = Box<dyn Fn(usize, usize, usize) -> f64 + 'f>;

/// Where the entries of one matrix were given, and how often.
#[derive(Debug, Default, Clone)]
struct Entries {
    /// Key to (sum of the values, times given).
    values: BTreeMap<(usize, usize, usize), (f64, u32)>,
}

impl Entries {
    fn add(&mut self, key: (usize, usize, usize), value: f64) {
        let e = self.values.entry(key).or_insert((0.0, 0));
        e.0 += value;
        e.1 += 1;
    }

    /// Drops the entries from source state `s` (the key's middle index),
    /// returning how many there were.
    fn remove_from_state(&mut self, s: usize) -> usize {
        let before = self.values.len();
        self.values.retain(|k, _| k.1 != s);
        before - self.values.len()
    }
}

/// A model under construction: names first, then entries by index. See the
/// [module docs](self) for an example.
///
/// Indices are checked when the model is built, so that each entry's
/// error can name the states, action and observation it refers to.
pub struct PomdpBuilder<'f> {
    states: Vec<String>,
    actions: Vec<String>,
    observations: Vec<String>,
    discount: f64,
    start: Option<Vec<(usize, f64)>>,
    /// Keyed `(a, s, s')`.
    transitions: Entries,
    /// Keyed `(a, s', o)`.
    observations_per_action: Entries,
    /// Keyed `(0, s', o)`, for every action.
    observations_shared: Entries,
    /// Keyed `(a, s, 0)`.
    rewards: Entries,
    transition_rewards: Vec<TransitionReward<'f>>,
    terminal: Vec<usize>,
}

/// A model the builder made, and what it noticed on the way (entries given
/// more than once, entries from terminal states that were replaced).
#[derive(Debug, Clone)]
pub struct Built {
    /// The validated model.
    pub model: Pomdp,
    /// One message per kind of repeated or replaced entry, with an example.
    pub warnings: Vec<String>,
}

impl<'f> PomdpBuilder<'f> {
    /// A builder over these names, with discount 1, a uniform start belief
    /// and no entries yet.
    pub fn new<S, A, O>(
        states: impl IntoIterator<Item = S>,
        actions: impl IntoIterator<Item = A>,
        observations: impl IntoIterator<Item = O>,
    ) -> Self
    where
        S: Into<String>,
        A: Into<String>,
        O: Into<String>,
    {
        Self {
            states: states.into_iter().map(Into::into).collect(),
            actions: actions.into_iter().map(Into::into).collect(),
            observations: observations.into_iter().map(Into::into).collect(),
            discount: 1.0,
            start: None,
            transitions: Entries::default(),
            observations_per_action: Entries::default(),
            observations_shared: Entries::default(),
            rewards: Entries::default(),
            transition_rewards: Vec::new(),
            terminal: Vec::new(),
        }
    }

    /// The discount, in (0, 1]; 1 (undiscounted) unless set.
    pub fn discount(mut self, discount: f64) -> Self {
        self.discount = discount;
        self
    }

    /// The start belief as `(state, probability)` pairs; states left out
    /// have probability 0. Uniform unless set.
    pub fn start(mut self, entries: impl IntoIterator<Item = (usize, f64)>) -> Self {
        self.start = Some(entries.into_iter().collect());
        self
    }

    /// Adds `p` to `T(s, a, s2)`.
    pub fn transition(mut self, s: usize, a: usize, s2: usize, p: f64) -> Self {
        self.transitions.add((a, s, s2), p);
        self
    }

    /// Adds `f(s, a)`, a list of `(s', p)`, to `T(s, a, .)` for every state
    /// and action.
    pub fn transitions_from<I>(mut self, mut f: impl FnMut(usize, usize) -> I) -> Self
    where
        I: IntoIterator<Item = (usize, f64)>,
    {
        for s in 0..self.states.len() {
            for a in 0..self.actions.len() {
                for (s2, p) in f(s, a) {
                    self.transitions.add((a, s, s2), p);
                }
            }
        }
        self
    }

    /// Adds `p` to `O(a, s2, o)`, the probability of observing `o` after
    /// action `a` ends in `s2`.
    pub fn observation(mut self, a: usize, s2: usize, o: usize, p: f64) -> Self {
        self.observations_per_action.add((a, s2, o), p);
        self
    }

    /// Adds `f(a, s')`, a list of `(o, p)`, to `O(a, s', .)` for every
    /// action and state.
    pub fn observations_from<I>(mut self, mut f: impl FnMut(usize, usize) -> I) -> Self
    where
        I: IntoIterator<Item = (usize, f64)>,
    {
        for a in 0..self.actions.len() {
            for s2 in 0..self.states.len() {
                for (o, p) in f(a, s2) {
                    self.observations_per_action.add((a, s2, o), p);
                }
            }
        }
        self
    }

    /// Adds `f(s')`, a list of `(o, p)`, to `O(a, s', .)` of every action.
    /// The model stores the matrix once when no per-action entry is given.
    pub fn shared_observations_from<I>(mut self, mut f: impl FnMut(usize) -> I) -> Self
    where
        I: IntoIterator<Item = (usize, f64)>,
    {
        for s2 in 0..self.states.len() {
            for (o, p) in f(s2) {
                self.observations_shared.add((0, s2, o), p);
            }
        }
        self
    }

    /// Adds `r` to `R(s, a)`.
    pub fn reward(mut self, s: usize, a: usize, r: f64) -> Self {
        self.rewards.add((a, s, 0), r);
        self
    }

    /// Adds `f(s, a)` to `R(s, a)` for every state and action.
    pub fn rewards_from(mut self, mut f: impl FnMut(usize, usize) -> f64) -> Self {
        for s in 0..self.states.len() {
            for a in 0..self.actions.len() {
                self.rewards.add((a, s, 0), f(s, a));
            }
        }
        self
    }

    /// Adds the expectation of `f(s, a, s')` over `s' ~ T(s, a, .)` to
    /// `R(s, a)`. `f` is called at build time, on the support of the
    /// finished transitions only, so a large model does not pay `|S|^2`.
    pub fn transition_rewards_from(mut self, f: impl Fn(usize, usize, usize) -> f64 + 'f) -> Self {
        self.transition_rewards.push(Box::new(f));
        self
    }

    /// Marks `s` terminal: it becomes absorbing under every action with
    /// zero reward, and a simulated episode that reaches it ends. Entries
    /// given from it are replaced, with a warning.
    pub fn terminal(mut self, s: usize) -> Self {
        self.terminal.push(s);
        self
    }

    /// Validates the entries and builds the model.
    pub fn build(mut self) -> Result<Built> {
        let (ns, na, no) = (self.states.len(), self.actions.len(), self.observations.len());
        let names = Names3 {
            states: &self.states,
            actions: &self.actions,
            observations: &self.observations,
        };
        let mut warnings = Vec::new();

        let mut terminal = vec![false; ns];
        for &s in &self.terminal {
            names.check_state(s, || "a terminal state".into())?;
            terminal[s] = true;
        }
        for s in (0..ns).filter(|&s| terminal[s]) {
            let replaced = self.transitions.remove_from_state(s) + self.rewards.remove_from_state(s);
            if replaced > 0 {
                warnings.push(format!(
                    "{replaced} transition or reward entries from terminal state `{}` were replaced: a terminal state is absorbing with zero reward",
                    self.states[s]
                ));
            }
            for a in 0..na {
                self.transitions.add((a, s, s), 1.0);
            }
        }

        for &(a, s, s2) in self.transitions.values.keys() {
            let entry = || format!("the entry T(s = {s}, a = {a}, s' = {s2})");
            names.check_action(a, entry)?;
            names.check_state(s, entry)?;
            names.check_state(s2, entry)?;
        }
        warnings.extend(repeated(&self.transitions, "T", |&(a, s, s2)| {
            format!("T({}, {}, {})", self.states[s], self.actions[a], self.states[s2])
        }));
        let mut rows: Vec<Vec<Vec<(u32, f64)>>> = vec![vec![Vec::new(); ns]; na];
        for (&(a, s, s2), &(p, _)) in &self.transitions.values {
            rows[a][s].push((index_u32(s2)?, p));
        }
        let transitions = rows
            .into_iter()
            .map(|r| SparseMatrix::from_rows(ns, r))
            .collect::<Result<Vec<_>>>()?;

        let mut rewards = vec![vec![0.0; ns]; na];
        for (&(a, s, _), &(r, _)) in &self.rewards.values {
            let entry = || format!("the entry R(s = {s}, a = {a})");
            names.check_action(a, entry)?;
            names.check_state(s, entry)?;
            rewards[a][s] = r;
        }
        warnings.extend(repeated(&self.rewards, "R", |&(a, s, _)| {
            format!("R({}, {})", self.states[s], self.actions[a])
        }));
        for f in &self.transition_rewards {
            for (a, t) in transitions.iter().enumerate() {
                for (s, (cols, vals)) in t.rows().enumerate().filter(|&(s, _)| !terminal[s]) {
                    rewards[a][s] += cols
                        .iter()
                        .zip(vals)
                        .map(|(&s2, &p)| p * f(s, a, s2 as usize))
                        .sum::<f64>();
                }
            }
        }

        for &(a, s2, o) in self.observations_per_action.values.keys() {
            let entry = || format!("the entry O(a = {a}, s' = {s2}, o = {o})");
            names.check_action(a, entry)?;
            names.check_state(s2, entry)?;
            names.check_observation(o, entry)?;
        }
        for &(_, s2, o) in self.observations_shared.values.keys() {
            let entry = || format!("the shared entry O(s' = {s2}, o = {o})");
            names.check_state(s2, entry)?;
            names.check_observation(o, entry)?;
        }
        warnings.extend(repeated(&self.observations_per_action, "O", |&(a, s2, o)| {
            format!("O({}, {}, {})", self.actions[a], self.states[s2], self.observations[o])
        }));
        warnings.extend(repeated(&self.observations_shared, "O", |&(_, s2, o)| {
            format!("O(*, {}, {})", self.states[s2], self.observations[o])
        }));
        let mut shared = vec![vec![0.0; no]; ns];
        for (&(_, s2, o), &(p, _)) in &self.observations_shared.values {
            shared[s2][o] = p;
        }
        let observation_probs = (0..na)
            .map(|a| {
                let mut m = shared.clone();
                for (&(_, s2, o), &(p, _)) in self.observations_per_action.values.range((a, 0, 0)..(a + 1, 0, 0)) {
                    m[s2][o] += p;
                }
                ObservationMatrix::from_rows(&m)
            })
            .collect::<Result<Vec<_>>>()?;

        let start = match &self.start {
            None if ns > 0 => vec![1.0 / ns as f64; ns],
            None => Vec::new(),
            Some(entries) => {
                let mut b = vec![0.0; ns];
                for &(s, p) in entries {
                    names.check_state(s, || format!("the start entry ({s}, {p})"))?;
                    b[s] += p;
                }
                b
            }
        };

        let model = Pomdp::new(ModelParts {
            states: self.states.clone(),
            actions: self.actions.clone(),
            observations: self.observations.clone(),
            discount: self.discount,
            start,
            transitions,
            observation_probs,
            rewards,
        })?
        .with_terminal_states(&(0..ns).filter(|&s| terminal[s]).collect::<Vec<_>>())?;
        Ok(Built { model, warnings })
    }
}

/// One warning for the entries of a matrix given more than once: how many,
/// and the first of them.
fn repeated(entries: &Entries, matrix: &str, name: impl Fn(&(usize, usize, usize)) -> String) -> Option<String> {
    let mut times = entries.values.iter().filter(|(_, v)| v.1 > 1);
    let (first, &(sum, n)) = times.next()?;
    let others = times.count();
    Some(format!(
        "{} {matrix} entries were given more than once and summed, e.g. {} given {n} times, summed to {sum}",
        others + 1,
        name(first),
    ))
}

fn index_u32(i: usize) -> Result<u32> {
    u32::try_from(i).map_err(|_| {
        Error::InvalidParameter(InvalidParameter {
            name: "states",
            message: "more than 2^32 states".into(),
        })
    })
}

/// The names, for index checks that say what an index refers to.
struct Names3<'a> {
    states: &'a [String],
    actions: &'a [String],
    observations: &'a [String],
}

impl Names3<'_> {
    fn check(kind: &'static str, index: usize, names: &[String], context: impl FnOnce() -> String) -> Result<()> {
        if index < names.len() {
            Ok(())
        } else {
            Err(Error::InvalidParameter(InvalidParameter {
                name: kind,
                message: format!(
                    "{} refers to {kind} {index}, but there are {} {kind}s (indices from 0)",
                    context(),
                    names.len()
                ),
            }))
        }
    }

    fn check_state(&self, s: usize, context: impl FnOnce() -> String) -> Result<()> {
        Self::check("state", s, self.states, context)
    }

    fn check_action(&self, a: usize, context: impl FnOnce() -> String) -> Result<()> {
        Self::check("action", a, self.actions, context)
    }

    fn check_observation(&self, o: usize, context: impl FnOnce() -> String) -> Result<()> {
        Self::check("observation", o, self.observations, context)
    }
}
