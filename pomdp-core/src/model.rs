//! The validated POMDP model.
//!
//! A [`Pomdp`] can only be built through [`Pomdp::new`], which checks every
//! stochastic row, every size and the discount, so that code holding a
//! `Pomdp` never has to check again.

use std::collections::HashMap;
use std::sync::Arc;

use faer::Mat;

use crate::error::{Error, InvalidParameter, Result, echo};
use crate::factors::StateFactors;
use crate::sparse::SparseMatrix;

/// Rows of stochastic matrices and the start belief must sum to one within
/// this tolerance. Published model files print probabilities with six digits,
/// so a tighter tolerance would reject most of them.
pub const PROBABILITY_TOLERANCE: f64 = 1e-5;

/// The names of one namespace (states, actions or observations), with a
/// reverse index from name to position.
///
/// Equality compares the names in order.
#[derive(Debug, Clone)]
pub struct Names {
    names: Vec<String>,
    index: HashMap<String, usize>,
}

impl Names {
    /// A namespace from a list of distinct names, each non-empty and free of
    /// white space (the `.POMDP` format separates names by white space).
    /// `kind` (`"states"`, `"actions"` or `"observations"`) names the
    /// namespace in errors.
    ///
    /// Returns [`Error::Names`] for an empty list, an empty or spaced name,
    /// or a name given twice.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_core::Names;
    ///
    /// let doors = Names::new("actions", vec!["open-left".into(), "open-right".into()])?;
    /// assert_eq!((doors.len(), doors.index_of("open-right")), (2, Some(1)));
    /// assert_eq!(doors.name(0), "open-left");
    /// assert!(Names::new("actions", vec!["a".into(), "a".into()]).is_err());
    /// assert!(Names::new("actions", vec!["open left".into()]).is_err());
    /// # Ok::<(), pomdp_core::Error>(())
    /// ```
    pub fn new(kind: &'static str, names: Vec<String>) -> Result<Self> {
        if names.is_empty() {
            return Err(Error::Names {
                kind,
                message: "there must be at least one".into(),
            });
        }
        let mut index = HashMap::with_capacity(names.len());
        for (i, name) in names.iter().enumerate() {
            if name.is_empty() || name.chars().any(char::is_whitespace) {
                return Err(Error::Names {
                    kind,
                    message: format!("name {i} `{}` is empty or contains white space", echo(name)),
                });
            }
            if let Some(first) = index.insert(name.clone(), i) {
                return Err(Error::Names {
                    kind,
                    message: format!("`{}` is given twice (positions {first} and {i})", echo(name)),
                });
            }
        }
        Ok(Self { names, index })
    }

    /// The names `0`, `1`, ..., `n - 1`, as a `.POMDP` file that gives only a
    /// count implies.
    pub fn numbered(kind: &'static str, n: usize) -> Result<Self> {
        Self::new(kind, (0..n).map(|i| i.to_string()).collect())
    }

    /// Whether these are exactly the names `0..n`, so that a writer can give
    /// the count instead.
    pub fn is_numbered(&self) -> bool {
        self.names.iter().enumerate().all(|(i, n)| n.parse::<usize>() == Ok(i))
    }

    /// Number of names; at least 1 in a namespace built by [`Names::new`].
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Whether there are no names; never true for a namespace built by
    /// [`Names::new`], which refuses an empty list.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// The name at position `i`.
    ///
    /// # Panics
    ///
    /// If `i` is not below [`Names::len`].
    pub fn name(&self, i: usize) -> &str {
        &self.names[i]
    }

    /// The position of `name`, if it is one of the names. Only exact names
    /// match; [`Pomdp::state_index`] and its siblings also accept a position
    /// written as a number.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.index.get(name).copied()
    }

    /// All names, in position order.
    pub fn as_slice(&self) -> &[String] {
        &self.names
    }

    /// The names in position order, without the index (for a reader that
    /// hands them on to [`Pomdp::new`], which builds its own).
    pub(crate) fn into_vec(self) -> Vec<String> {
        self.names
    }
}

impl PartialEq for Names {
    fn eq(&self, other: &Self) -> bool {
        self.names == other.names
    }
}

/// `B(a)[s', o] = Pr(o | s', a)`: one row per end state, one column per
/// observation. Stored column-major, so that the column of one observation,
/// which the belief update and the backups read, is contiguous.
#[derive(Debug, Clone, PartialEq)]
pub struct ObservationMatrix {
    mat: Mat<f64>,
}

impl ObservationMatrix {
    /// Builds the `states x observations` matrix entry by entry:
    /// `f(s', o)` gives `Pr(o | s', a)`. Nothing is checked here;
    /// [`Pomdp::new`] checks the rows.
    pub fn from_fn(states: usize, observations: usize, f: impl FnMut(usize, usize) -> f64) -> Self {
        Self {
            mat: Mat::from_fn(states, observations, f),
        }
    }

    /// Builds the matrix from its rows, one per end state `s'`, each giving
    /// `Pr(o | s', a)` for every observation `o`. All rows must have the same
    /// length ([`Error::SizeMismatch`] otherwise); the values are checked
    /// only by [`Pomdp::new`].
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_core::ObservationMatrix;
    ///
    /// let hear = ObservationMatrix::from_rows(&[vec![0.85, 0.15], vec![0.15, 0.85]])?;
    /// assert_eq!((hear.states(), hear.observations()), (2, 2));
    /// assert_eq!(hear.get(1, 0), 0.15);
    /// // Column-major: the column of observation 0 is `Pr(0 | s')` over `s'`.
    /// assert_eq!(hear.column(0), &[0.85, 0.15]);
    /// assert!(ObservationMatrix::from_rows(&[vec![1.0], vec![0.5, 0.5]]).is_err());
    /// # Ok::<(), pomdp_core::Error>(())
    /// ```
    pub fn from_rows(rows: &[Vec<f64>]) -> Result<Self> {
        let ncols = rows.first().map_or(0, Vec::len);
        if let Some((i, r)) = rows.iter().enumerate().find(|(_, r)| r.len() != ncols) {
            return Err(Error::SizeMismatch {
                what: format!("observation row {i}"),
                expected: ncols,
                found: r.len(),
            });
        }
        Ok(Self::from_fn(rows.len(), ncols, |s, o| rows[s][o]))
    }

    /// Number of end states (rows).
    pub fn states(&self) -> usize {
        self.mat.nrows()
    }

    /// Number of observations (columns).
    pub fn observations(&self) -> usize {
        self.mat.ncols()
    }

    /// `Pr(o | s', a)` for end state `state` = `s'` and observation
    /// `observation` = `o`.
    #[inline]
    pub fn get(&self, state: usize, observation: usize) -> f64 {
        self.mat[(state, observation)]
    }

    /// `Pr(o | s', a)` for every `s'`, as a contiguous slice of length
    /// [`ObservationMatrix::states`].
    #[inline]
    pub fn column(&self, observation: usize) -> &[f64] {
        self.mat.col_as_slice(observation)
    }

    /// Number of nonzero entries (the matrix is stored dense; this counts
    /// the entries that are not zero).
    pub fn nnz(&self) -> usize {
        (0..self.observations())
            .map(|o| self.column(o).iter().filter(|&&p| p != 0.0).count())
            .sum()
    }
}

/// The parts of a model before validation.
///
/// Domains fill this in and pass it to [`Pomdp::new`]; indices into every
/// list follow the order of the names in `states`, `actions` and
/// `observations`.
#[derive(Debug, Clone)]
pub struct ModelParts {
    /// State names: distinct, non-empty, without white space, at least one
    /// (see [`Names::new`]).
    pub states: Vec<String>,
    /// Action names, under the same rules as `states`.
    pub actions: Vec<String>,
    /// Observation names, under the same rules as `states`. A name may
    /// also appear in another namespace.
    pub observations: Vec<String>,
    /// In (0, 1]; 1 means undiscounted.
    pub discount: f64,
    /// The start belief: one probability per state, summing to one within
    /// [`PROBABILITY_TOLERANCE`].
    pub start: Vec<f64>,
    /// `Q(a)`, one |S| x |S| row-stochastic matrix per action.
    pub transitions: Vec<SparseMatrix>,
    /// `B(a)`, one |S| x |O| row-stochastic matrix per action.
    pub observation_probs: Vec<ObservationMatrix>,
    /// `R(s, a)` indexed `[a][s]`.
    pub rewards: Vec<Vec<f64>>,
}

/// A validated, discrete POMDP.
///
/// States, actions and observations are separate namespaces. Transitions
/// are sparse (CSR); observation matrices are dense and may depend on the
/// action. Rewards are expected immediate rewards `R(s, a)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Pomdp {
    states: Names,
    actions: Names,
    observations: Names,
    discount: f64,
    start: Vec<f64>,
    transitions: Vec<SparseMatrix>,
    /// One per action; actions whose matrices are equal share one.
    observation_probs: Vec<Arc<ObservationMatrix>>,
    /// |S| x |A|, so that `R(., a)` is a contiguous column.
    rewards: Mat<f64>,
    /// Whether each state ends an episode; empty when none does.
    terminal: Vec<bool>,
    /// The state variables whose joint value the state is, if declared.
    factors: Option<Arc<StateFactors>>,
}

fn check_probability(what: impl FnOnce() -> String, p: f64) -> Result<()> {
    if p.is_finite() && (0.0..=1.0).contains(&p) {
        Ok(())
    } else {
        Err(Error::ProbabilityOutOfRange { what: what(), value: p })
    }
}

/// The matrices, each equal one stored once: a model whose observations do
/// not depend on the action holds one matrix, not one per action.
fn share_equal(matrices: Vec<ObservationMatrix>) -> Vec<Arc<ObservationMatrix>> {
    // A weighted sum tells most unequal matrices apart without comparing
    // them entry by entry.
    let fingerprint = |m: &ObservationMatrix| -> f64 {
        let mut h = 0.0;
        for o in 0..m.observations() {
            for (s, &p) in m.column(o).iter().enumerate() {
                h += p * (1.0 + ((s * 31 + o * 17) % 101) as f64);
            }
        }
        h
    };
    let mut distinct: Vec<(u64, Arc<ObservationMatrix>)> = Vec::new();
    let mut shared = Vec::with_capacity(matrices.len());
    for m in matrices {
        let key = fingerprint(&m).to_bits();
        let same = distinct
            .iter()
            .find(|(k, b)| *k == key && **b == m)
            .map(|(_, b)| Arc::clone(b));
        let b = same.unwrap_or_else(|| {
            let b = Arc::new(m);
            distinct.push((key, Arc::clone(&b)));
            b
        });
        shared.push(b);
    }
    shared
}

fn check_sum(sum: f64) -> bool {
    (sum - 1.0).abs() <= PROBABILITY_TOLERANCE
}

/// The sum of a row's probabilities as messages show it: from `+0`, so that
/// an empty row sums to `0` (`Iterator::sum` of no `f64` gives `-0`).
pub(crate) fn row_sum(values: impl IntoIterator<Item = f64>) -> f64 {
    values.into_iter().fold(0.0, |sum, p| sum + p)
}

impl Pomdp {
    /// Validates the parts and builds the model.
    ///
    /// Checks the names ([`Names::new`]), the discount (in (0, 1]), that
    /// every list has one entry per action and every matrix the sizes of
    /// the namespaces, that every probability lies in [0, 1], that every row
    /// of `Q(a)` and `B(a)` and the start belief sum to one within
    /// [`PROBABILITY_TOLERANCE`], and that every reward is finite. The first
    /// failure is returned, naming the matrix, action and row.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_core::{ModelParts, ObservationMatrix, Pomdp, SparseMatrix};
    ///
    /// // A two-state coin that stays put, observed through a noisy sensor.
    /// let parts = ModelParts {
    ///     states: vec!["heads".into(), "tails".into()],
    ///     actions: vec!["look".into()],
    ///     observations: vec!["saw-heads".into(), "saw-tails".into()],
    ///     discount: 0.9,
    ///     start: vec![0.5, 0.5],
    ///     transitions: vec![SparseMatrix::identity(2)],
    ///     observation_probs: vec![ObservationMatrix::from_rows(&[vec![0.9, 0.1], vec![0.2, 0.8]])?],
    ///     rewards: vec![vec![0.0, -1.0]],
    /// };
    /// let model = Pomdp::new(parts.clone())?;
    /// assert_eq!((model.num_states(), model.num_actions(), model.num_observations()), (2, 1, 2));
    /// assert_eq!(model.reward(1, 0), -1.0);
    ///
    /// // A row that sums to 1.1 is refused.
    /// let mut bad = parts;
    /// bad.observation_probs[0] = ObservationMatrix::from_rows(&[vec![0.9, 0.2], vec![0.2, 0.8]])?;
    /// assert!(Pomdp::new(bad).is_err());
    /// # Ok::<(), pomdp_core::Error>(())
    /// ```
    pub fn new(parts: ModelParts) -> Result<Self> {
        let states = Names::new("states", parts.states)?;
        let actions = Names::new("actions", parts.actions)?;
        let observations = Names::new("observations", parts.observations)?;
        let (ns, na, no) = (states.len(), actions.len(), observations.len());

        if !(parts.discount > 0.0 && parts.discount <= 1.0) {
            return Err(Error::Discount(parts.discount));
        }
        let size = |what: &str, expected: usize, found: usize| -> Result<()> {
            if expected == found {
                Ok(())
            } else {
                Err(Error::SizeMismatch {
                    what: what.to_string(),
                    expected,
                    found,
                })
            }
        };
        size("start belief", ns, parts.start.len())?;
        size("transition matrix list (one per action)", na, parts.transitions.len())?;
        size(
            "observation matrix list (one per action)",
            na,
            parts.observation_probs.len(),
        )?;
        size("reward list (one per action)", na, parts.rewards.len())?;

        for (s, &p) in parts.start.iter().enumerate() {
            check_probability(|| format!("start probability of state `{}`", echo(states.name(s))), p)?;
        }
        let sum = row_sum(parts.start.iter().copied());
        if !check_sum(sum) {
            return Err(Error::StartBelief {
                sum,
                tolerance: PROBABILITY_TOLERANCE,
            });
        }

        for (a, t) in parts.transitions.iter().enumerate() {
            let an = echo(actions.name(a));
            size(&format!("rows of T({an})"), ns, t.nrows())?;
            size(&format!("columns of T({an})"), ns, t.ncols())?;
            for (s, (cols, vals)) in t.rows().enumerate() {
                for (&c, &p) in cols.iter().zip(vals) {
                    check_probability(
                        || format!("T({an}, {}, {})", echo(states.name(s)), echo(states.name(c as usize))),
                        p,
                    )?;
                }
                let sum = row_sum(vals.iter().copied());
                if !check_sum(sum) {
                    return Err(Error::RowSum {
                        matrix: "T",
                        action: actions.name(a).to_string(),
                        row_kind: "start state",
                        row: states.name(s).to_string(),
                        sum,
                        tolerance: PROBABILITY_TOLERANCE,
                    });
                }
            }
        }

        for (a, b) in parts.observation_probs.iter().enumerate() {
            let an = echo(actions.name(a));
            size(&format!("rows of O({an})"), ns, b.states())?;
            size(&format!("columns of O({an})"), no, b.observations())?;
            for s in 0..ns {
                let mut sum = 0.0;
                for o in 0..no {
                    let p = b.get(s, o);
                    check_probability(
                        || format!("O({an}, {}, {})", echo(states.name(s)), echo(observations.name(o))),
                        p,
                    )?;
                    sum += p;
                }
                if !check_sum(sum) {
                    return Err(Error::RowSum {
                        matrix: "O",
                        action: actions.name(a).to_string(),
                        row_kind: "end state",
                        row: states.name(s).to_string(),
                        sum,
                        tolerance: PROBABILITY_TOLERANCE,
                    });
                }
            }
        }

        for (a, r) in parts.rewards.iter().enumerate() {
            size(&format!("rewards of action `{}`", echo(actions.name(a))), ns, r.len())?;
            if let Some((s, &v)) = r.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(Error::NotFinite {
                    what: format!("R({}, {})", echo(states.name(s)), echo(actions.name(a))),
                    value: v,
                });
            }
        }
        let rewards = Mat::from_fn(ns, na, |s, a| parts.rewards[a][s]);

        Ok(Self {
            states,
            actions,
            observations,
            discount: parts.discount,
            start: parts.start,
            transitions: parts.transitions,
            observation_probs: share_equal(parts.observation_probs),
            rewards,
            terminal: Vec::new(),
            factors: None,
        })
    }

    /// This model with `states` marked terminal: reaching one ends a
    /// simulated episode ([`crate::simulate::run_episode`]). Each must already be
    /// absorbing with zero reward under every action, so that solvers,
    /// which see only the matrices, value it as the end it is. The RON
    /// form keeps the marks; the `.POMDP` form keeps only the encoding.
    /// Replaces any earlier marks; an empty list clears them.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_core::PomdpBuilder;
    ///
    /// let model = PomdpBuilder::new(["go", "end"], ["a"], ["o"])
    ///     .transition(0, 0, 1, 1.0)
    ///     .transition(1, 0, 1, 1.0)
    ///     .shared_observations_from(|_| [(0, 1.0)])
    ///     .build()?
    ///     .model;
    /// assert!(model.clone().with_terminal_states(&[0]).is_err()); // not absorbing
    /// let model = model.with_terminal_states(&[1])?;
    /// assert!(model.is_terminal(1) && !model.is_terminal(0));
    /// # Ok::<(), pomdp_core::Error>(())
    /// ```
    pub fn with_terminal_states(mut self, states: &[usize]) -> Result<Self> {
        let ns = self.num_states();
        let mut terminal = vec![false; ns];
        for &s in states {
            if s >= ns {
                return Err(Error::SizeMismatch {
                    what: format!("terminal state index {s}"),
                    expected: ns,
                    found: s + 1,
                });
            }
            for a in 0..self.num_actions() {
                let absorbing = self.transitions[a].row(s) == (&[s as u32][..], &[1.0][..]);
                if !absorbing || self.reward(s, a) != 0.0 {
                    return Err(Error::InvalidParameter(InvalidParameter {
                        name: "terminal states",
                        message: format!(
                            "state `{}` must go to itself with probability 1 and reward 0 under every action to be terminal, but not under `{}`",
                            echo(self.states.name(s)),
                            echo(self.actions.name(a))
                        ),
                    }));
                }
            }
            terminal[s] = true;
        }
        self.terminal = if terminal.contains(&true) { terminal } else { Vec::new() };
        Ok(self)
    }

    /// Whether reaching `state` ends an episode (see
    /// [`Pomdp::with_terminal_states`]).
    pub fn is_terminal(&self, state: usize) -> bool {
        self.terminal.get(state).copied().unwrap_or(false)
    }

    /// The terminal states, in index order.
    pub fn terminal_states(&self) -> Vec<usize> {
        (0..self.terminal.len()).filter(|&s| self.terminal[s]).collect()
    }

    /// This model with its states declared the joint values of `factors`'
    /// variables (see [`StateFactors`] for the order), some of which may be
    /// fully observed. Nothing but the count is checked against the model:
    /// [`StateFactors::check_split`] checks that the observations reveal
    /// the fully observed variables. The RON form keeps the factors; the
    /// `.POMDP` form cannot hold them. [`Error::SizeMismatch`] when the
    /// variables' joint values are not the model's states.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_core::{PomdpBuilder, StateFactors, StateVariable};
    ///
    /// let model = PomdpBuilder::new(["a", "b"], ["stay"], ["o"])
    ///     .transition(0, 0, 0, 1.0)
    ///     .transition(1, 0, 1, 1.0)
    ///     .shared_observations_from(|_| [(0, 1.0)])
    ///     .build()?
    ///     .model;
    /// assert_eq!(model.observed_class(1), None);
    /// let side = StateVariable { name: "side".into(), values: vec!["a".into(), "b".into()], fully_observed: true };
    /// let model = model.with_state_factors(StateFactors::new(vec![side])?)?;
    /// assert_eq!(model.observed_class(1), Some(1));
    /// # Ok::<(), pomdp_core::Error>(())
    /// ```
    pub fn with_state_factors(mut self, factors: StateFactors) -> Result<Self> {
        if factors.num_states() != self.num_states() {
            return Err(Error::SizeMismatch {
                what: "joint values of the state variables".into(),
                expected: self.num_states(),
                found: factors.num_states(),
            });
        }
        self.factors = Some(Arc::new(factors));
        Ok(self)
    }

    /// This model without declared state factors.
    pub fn without_state_factors(mut self) -> Self {
        self.factors = None;
        self
    }

    /// The declared state variables ([`Pomdp::with_state_factors`]), if any.
    pub fn state_factors(&self) -> Option<&StateFactors> {
        self.factors.as_deref()
    }

    /// The joint value of the fully observed state variables in `state`
    /// ([`StateFactors::observed_class`]), when the model declares state
    /// variables; `None` otherwise.
    pub fn observed_class(&self, state: usize) -> Option<u32> {
        self.factors.as_ref().map(|f| f.observed_class(state))
    }

    /// The parts this model was built from (for writers and for domains that
    /// derive a variant of a model).
    pub fn to_parts(&self) -> ModelParts {
        ModelParts {
            states: self.states.as_slice().to_vec(),
            actions: self.actions.as_slice().to_vec(),
            observations: self.observations.as_slice().to_vec(),
            discount: self.discount,
            start: self.start.clone(),
            transitions: self.transitions.clone(),
            observation_probs: self
                .observation_probs
                .iter()
                .map(|b| ObservationMatrix::clone(b))
                .collect(),
            rewards: (0..self.num_actions())
                .map(|a| self.reward_column(a).to_vec())
                .collect(),
        }
    }

    /// Number of states, |S| (at least 1).
    pub fn num_states(&self) -> usize {
        self.states.len()
    }

    /// Number of actions, |A| (at least 1).
    pub fn num_actions(&self) -> usize {
        self.actions.len()
    }

    /// Number of observations, |O| (at least 1).
    pub fn num_observations(&self) -> usize {
        self.observations.len()
    }

    /// The state names, in index order.
    pub fn states(&self) -> &Names {
        &self.states
    }

    /// The action names, in index order.
    pub fn actions(&self) -> &Names {
        &self.actions
    }

    /// The observation names, in index order.
    pub fn observations(&self) -> &Names {
        &self.observations
    }

    /// The discount factor, in (0, 1].
    pub fn discount(&self) -> f64 {
        self.discount
    }

    /// True for a discount of 1: such a model needs a finite horizon.
    pub fn is_undiscounted(&self) -> bool {
        self.discount >= 1.0
    }

    /// The start belief as given, one probability per state (it sums to one
    /// within [`PROBABILITY_TOLERANCE`]); [`Pomdp::start_belief`] gives it
    /// renormalised, as a [`Belief`](crate::Belief).
    pub fn start(&self) -> &[f64] {
        &self.start
    }

    /// `Q(a)`, the |S| x |S| row-stochastic matrix with
    /// `Q(a)[s, s'] = Pr(s' | s, a)`.
    ///
    /// # Panics
    ///
    /// If `action` is not below [`Pomdp::num_actions`].
    pub fn transition(&self, action: usize) -> &SparseMatrix {
        &self.transitions[action]
    }

    /// `B(a)`, the |S| x |O| matrix with `B(a)[s', o] = Pr(o | s', a)`.
    ///
    /// # Panics
    ///
    /// If `action` is not below [`Pomdp::num_actions`].
    pub fn observation(&self, action: usize) -> &ObservationMatrix {
        &self.observation_probs[action]
    }

    /// `R(s, a)`, the expected immediate reward of `action` in `state`.
    #[inline]
    pub fn reward(&self, state: usize, action: usize) -> f64 {
        self.rewards[(state, action)]
    }

    /// `R(., a)` as a vector over states, of length |S|.
    pub fn reward_column(&self, action: usize) -> &[f64] {
        self.rewards.col_as_slice(action)
    }

    /// The index of a state by name, or by its index written as a number
    /// (`"3"`, below the number of states) when no state has that name.
    /// [`Error::UnknownName`] when it is neither.
    pub fn state_index(&self, name: &str) -> Result<usize> {
        lookup(&self.states, "state", name)
    }

    /// The index of an action by name, or by its index written as a number;
    /// see [`Pomdp::state_index`].
    pub fn action_index(&self, name: &str) -> Result<usize> {
        lookup(&self.actions, "action", name)
    }

    /// The index of an observation by name, or by its index written as a
    /// number; see [`Pomdp::state_index`].
    pub fn observation_index(&self, name: &str) -> Result<usize> {
        lookup(&self.observations, "observation", name)
    }

    /// True when every action has the same observation matrix (compared
    /// exactly), the case where `B(a, o)` reduces to `B(o)`.
    pub fn observations_independent_of_action(&self) -> bool {
        self.observation_probs
            .windows(2)
            .all(|w| Arc::ptr_eq(&w[0], &w[1]) || w[0] == w[1])
    }

    /// Sizes and counts, for `pomdp info`.
    pub fn summary(&self) -> ModelSummary {
        let r = self.rewards.as_ref();
        let (mut rmin, mut rmax) = (f64::INFINITY, f64::NEG_INFINITY);
        for a in 0..self.num_actions() {
            for s in 0..self.num_states() {
                rmin = rmin.min(r[(s, a)]);
                rmax = rmax.max(r[(s, a)]);
            }
        }
        ModelSummary {
            states: self.num_states(),
            actions: self.num_actions(),
            observations: self.num_observations(),
            discount: self.discount,
            undiscounted: self.is_undiscounted(),
            start_support: self.start.iter().filter(|&&p| p > 0.0).count(),
            transition_nonzeros: self.transitions.iter().map(SparseMatrix::nnz).sum(),
            observation_nonzeros: self.observation_probs.iter().map(|b| b.nnz()).sum(),
            observations_action_independent: self.observations_independent_of_action(),
            reward_min: rmin,
            reward_max: rmax,
        }
    }
}

fn lookup(names: &Names, kind: &'static str, name: &str) -> Result<usize> {
    names
        .index_of(name)
        .or_else(|| name.parse::<usize>().ok().filter(|&i| i < names.len()))
        .ok_or_else(|| Error::UnknownName {
            kind,
            name: name.to_string(),
        })
}

/// Sizes and counts of a model, as [`Pomdp::summary`] gives them.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ModelSummary {
    /// Number of states, |S|.
    pub states: usize,
    /// Number of actions, |A|.
    pub actions: usize,
    /// Number of observations, |O|.
    pub observations: usize,
    /// The discount factor, in (0, 1].
    pub discount: f64,
    /// Whether the discount is 1 (see [`Pomdp::is_undiscounted`]).
    pub undiscounted: bool,
    /// Number of states with positive start probability.
    pub start_support: usize,
    /// Stored entries of all transition matrices `Q(a)` together.
    pub transition_nonzeros: usize,
    /// Nonzero entries of all observation matrices `B(a)` together.
    pub observation_nonzeros: usize,
    /// Whether every action has the same observation matrix (see
    /// [`Pomdp::observations_independent_of_action`]).
    pub observations_action_independent: bool,
    /// The least `R(s, a)` over all states and actions.
    pub reward_min: f64,
    /// The greatest `R(s, a)` over all states and actions.
    pub reward_max: f64,
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Tiger (Kaelbling, Littman, Cassandra 1998), built by hand so that the
    /// core tests need no other crate.
    pub(crate) fn tiger_parts() -> ModelParts {
        let reset = || SparseMatrix::from_rows(2, vec![vec![(0, 0.5), (1, 0.5)]; 2]).unwrap();
        let hear = ObservationMatrix::from_rows(&[vec![0.85, 0.15], vec![0.15, 0.85]]).unwrap();
        let noise = ObservationMatrix::from_rows(&[vec![0.5, 0.5], vec![0.5, 0.5]]).unwrap();
        ModelParts {
            states: vec!["tiger-left".into(), "tiger-right".into()],
            actions: vec!["listen".into(), "open-left".into(), "open-right".into()],
            observations: vec!["tiger-left".into(), "tiger-right".into()],
            discount: 0.95,
            start: vec![0.5, 0.5],
            transitions: vec![SparseMatrix::identity(2), reset(), reset()],
            observation_probs: vec![hear, noise.clone(), noise],
            rewards: vec![vec![-1.0, -1.0], vec![-100.0, 10.0], vec![10.0, -100.0]],
        }
    }

    pub(crate) fn tiger() -> Pomdp {
        Pomdp::new(tiger_parts()).unwrap()
    }

    #[test]
    fn tiger_validates_and_reports_sizes() {
        let m = tiger();
        let s = m.summary();
        assert_eq!((s.states, s.actions, s.observations), (2, 3, 2));
        assert_eq!(s.transition_nonzeros, 2 + 4 + 4);
        assert_eq!(s.observation_nonzeros, 12);
        assert_eq!((s.reward_min, s.reward_max), (-100.0, 10.0));
        assert!(!s.observations_action_independent);
        assert_eq!(m.reward(0, 1), -100.0);
        assert_eq!(m.reward_column(2), &[10.0, -100.0]);
        assert_eq!(m.state_index("tiger-right").unwrap(), 1);
        assert_eq!(m.observation_index("tiger-right").unwrap(), 1);
        assert!(matches!(m.action_index("jump"), Err(Error::UnknownName { .. })));
    }

    #[test]
    fn rejects_row_that_sums_to_point_nine() {
        let mut p = tiger_parts();
        p.transitions[0] = SparseMatrix::from_rows(2, vec![vec![(0, 0.9)], vec![(1, 1.0)]]).unwrap();
        let e = Pomdp::new(p).unwrap_err();
        assert!(
            matches!(e, Error::RowSum { matrix: "T", sum, .. } if (sum - 0.9).abs() < 1e-12),
            "{e}"
        );
    }

    #[test]
    fn rejects_probability_above_one_and_bad_discount() {
        let mut p = tiger_parts();
        p.observation_probs[0] = ObservationMatrix::from_rows(&[vec![1.5, -0.5], vec![0.5, 0.5]]).unwrap();
        assert!(matches!(Pomdp::new(p).unwrap_err(), Error::ProbabilityOutOfRange { value, .. } if value == 1.5));
        for d in [0.0, -0.5, 1.5, f64::NAN] {
            let mut p = tiger_parts();
            p.discount = d;
            assert!(matches!(Pomdp::new(p).unwrap_err(), Error::Discount(_)));
        }
        let mut p = tiger_parts();
        p.discount = 1.0;
        assert!(Pomdp::new(p).unwrap().is_undiscounted());
    }

    #[test]
    fn rejects_size_mismatch_duplicates_and_bad_start() {
        let mut p = tiger_parts();
        p.rewards.pop();
        assert!(matches!(
            Pomdp::new(p).unwrap_err(),
            Error::SizeMismatch {
                expected: 3,
                found: 2,
                ..
            }
        ));
        let mut p = tiger_parts();
        p.actions[1] = "listen".into();
        assert!(matches!(
            Pomdp::new(p).unwrap_err(),
            Error::Names { kind: "actions", .. }
        ));
        let mut p = tiger_parts();
        p.start = vec![0.5, 0.4];
        assert!(matches!(Pomdp::new(p).unwrap_err(), Error::StartBelief { .. }));
        let mut p = tiger_parts();
        p.rewards[0][0] = f64::INFINITY;
        assert!(matches!(Pomdp::new(p).unwrap_err(), Error::NotFinite { .. }));
    }

    #[test]
    fn names_can_be_shared_across_namespaces_and_numbered() {
        let m = tiger();
        assert_eq!(m.states().name(0), m.observations().name(0));
        let n = Names::numbered("states", 3).unwrap();
        assert!(n.is_numbered());
        assert!(!m.states().is_numbered());
    }
}
