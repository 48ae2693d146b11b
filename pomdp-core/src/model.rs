//! The validated POMDP model.
//!
//! A [`Pomdp`] can only be built through [`Pomdp::new`], which checks every
//! stochastic row, every size and the discount, so that code holding a
//! `Pomdp` never has to check again.

use std::collections::HashMap;

use faer::Mat;

use crate::error::{Error, Result};
use crate::sparse::SparseMatrix;

/// Rows of stochastic matrices and the start belief must sum to one within
/// this tolerance. Published model files print probabilities with six digits,
/// so a tighter tolerance would reject most of them.
pub const PROBABILITY_TOLERANCE: f64 = 1e-5;

/// The names of one namespace (states, actions or observations), with a
/// reverse index.
#[derive(Debug, Clone)]
pub struct Names {
    names: Vec<String>,
    index: HashMap<String, usize>,
}

impl Names {
    /// A namespace from a list of distinct, non-empty names.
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
                    message: format!("name {i} `{name}` is empty or contains white space"),
                });
            }
            if let Some(first) = index.insert(name.clone(), i) {
                return Err(Error::Names {
                    kind,
                    message: format!("`{name}` is given twice (positions {first} and {i})"),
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

    pub fn len(&self) -> usize {
        self.names.len()
    }

    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    pub fn name(&self, i: usize) -> &str {
        &self.names[i]
    }

    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.index.get(name).copied()
    }

    pub fn as_slice(&self) -> &[String] {
        &self.names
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
    /// Builds the matrix entry by entry.
    pub fn from_fn(states: usize, observations: usize, f: impl FnMut(usize, usize) -> f64) -> Self {
        Self {
            mat: Mat::from_fn(states, observations, f),
        }
    }

    /// Builds the matrix from its rows; all rows must have the same length.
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

    /// `Pr(o | s', a)`.
    #[inline]
    pub fn get(&self, state: usize, observation: usize) -> f64 {
        self.mat[(state, observation)]
    }

    /// `Pr(o | s', a)` for every `s'`.
    #[inline]
    pub fn column(&self, observation: usize) -> &[f64] {
        self.mat.col_as_slice(observation)
    }

    /// Number of nonzero entries.
    pub fn nnz(&self) -> usize {
        (0..self.observations())
            .map(|o| self.column(o).iter().filter(|&&p| p != 0.0).count())
            .sum()
    }

    /// The faer matrix, for dense kernels.
    pub fn as_faer(&self) -> &Mat<f64> {
        &self.mat
    }
}

/// The parts of a model before validation.
///
/// Domains fill this in and pass it to [`Pomdp::new`].
#[derive(Debug, Clone)]
pub struct ModelParts {
    pub states: Vec<String>,
    pub actions: Vec<String>,
    pub observations: Vec<String>,
    /// In (0, 1]; 1 means undiscounted.
    pub discount: f64,
    /// A distribution over states.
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
    observation_probs: Vec<ObservationMatrix>,
    /// |S| x |A|, so that `R(., a)` is a contiguous column.
    rewards: Mat<f64>,
}

fn check_probability(what: impl FnOnce() -> String, p: f64) -> Result<()> {
    if p.is_finite() && (0.0..=1.0).contains(&p) {
        Ok(())
    } else {
        Err(Error::ProbabilityOutOfRange { what: what(), value: p })
    }
}

fn check_sum(sum: f64) -> bool {
    (sum - 1.0).abs() <= PROBABILITY_TOLERANCE
}

impl Pomdp {
    /// Validates the parts and builds the model.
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
            check_probability(|| format!("start probability of state `{}`", states.name(s)), p)?;
        }
        let sum: f64 = parts.start.iter().sum();
        if !check_sum(sum) {
            return Err(Error::StartBelief {
                sum,
                tolerance: PROBABILITY_TOLERANCE,
            });
        }

        for (a, t) in parts.transitions.iter().enumerate() {
            let an = actions.name(a);
            size(&format!("rows of T({an})"), ns, t.nrows())?;
            size(&format!("columns of T({an})"), ns, t.ncols())?;
            for (s, (cols, vals)) in t.rows().enumerate() {
                for (&c, &p) in cols.iter().zip(vals) {
                    check_probability(
                        || format!("T({an}, {}, {})", states.name(s), states.name(c as usize)),
                        p,
                    )?;
                }
                let sum: f64 = vals.iter().sum();
                if !check_sum(sum) {
                    return Err(Error::RowSum {
                        matrix: "T",
                        action: an.to_string(),
                        row_kind: "start state",
                        row: states.name(s).to_string(),
                        sum,
                        tolerance: PROBABILITY_TOLERANCE,
                    });
                }
            }
        }

        for (a, b) in parts.observation_probs.iter().enumerate() {
            let an = actions.name(a);
            size(&format!("rows of O({an})"), ns, b.states())?;
            size(&format!("columns of O({an})"), no, b.observations())?;
            for s in 0..ns {
                let mut sum = 0.0;
                for o in 0..no {
                    let p = b.get(s, o);
                    check_probability(|| format!("O({an}, {}, {})", states.name(s), observations.name(o)), p)?;
                    sum += p;
                }
                if !check_sum(sum) {
                    return Err(Error::RowSum {
                        matrix: "O",
                        action: an.to_string(),
                        row_kind: "end state",
                        row: states.name(s).to_string(),
                        sum,
                        tolerance: PROBABILITY_TOLERANCE,
                    });
                }
            }
        }

        for (a, r) in parts.rewards.iter().enumerate() {
            size(&format!("rewards of action `{}`", actions.name(a)), ns, r.len())?;
            if let Some((s, &v)) = r.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(Error::NotFinite {
                    what: format!("R({}, {})", states.name(s), actions.name(a)),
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
            observation_probs: parts.observation_probs,
            rewards,
        })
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
            observation_probs: self.observation_probs.clone(),
            rewards: (0..self.num_actions())
                .map(|a| self.reward_column(a).to_vec())
                .collect(),
        }
    }

    pub fn num_states(&self) -> usize {
        self.states.len()
    }

    pub fn num_actions(&self) -> usize {
        self.actions.len()
    }

    pub fn num_observations(&self) -> usize {
        self.observations.len()
    }

    pub fn states(&self) -> &Names {
        &self.states
    }

    pub fn actions(&self) -> &Names {
        &self.actions
    }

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

    /// The start belief as given (it sums to one within tolerance).
    pub fn start(&self) -> &[f64] {
        &self.start
    }

    /// `Q(a)`.
    pub fn transition(&self, action: usize) -> &SparseMatrix {
        &self.transitions[action]
    }

    /// `B(a)`.
    pub fn observation(&self, action: usize) -> &ObservationMatrix {
        &self.observation_probs[action]
    }

    /// `R(s, a)`.
    #[inline]
    pub fn reward(&self, state: usize, action: usize) -> f64 {
        self.rewards[(state, action)]
    }

    /// `R(., a)` as a vector over states.
    pub fn reward_column(&self, action: usize) -> &[f64] {
        self.rewards.col_as_slice(action)
    }

    /// The index of a state by name.
    pub fn state_index(&self, name: &str) -> Result<usize> {
        lookup(&self.states, "state", name)
    }

    /// The index of an action by name.
    pub fn action_index(&self, name: &str) -> Result<usize> {
        lookup(&self.actions, "action", name)
    }

    /// The index of an observation by name.
    pub fn observation_index(&self, name: &str) -> Result<usize> {
        lookup(&self.observations, "observation", name)
    }

    /// True when every action has the same observation matrix, the paper's
    /// `B(o)` case.
    pub fn observations_independent_of_action(&self) -> bool {
        self.observation_probs.windows(2).all(|w| w[0] == w[1])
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
            observation_nonzeros: self.observation_probs.iter().map(ObservationMatrix::nnz).sum(),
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

/// Sizes and counts of a model.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ModelSummary {
    pub states: usize,
    pub actions: usize,
    pub observations: usize,
    pub discount: f64,
    pub undiscounted: bool,
    pub start_support: usize,
    pub transition_nonzeros: usize,
    pub observation_nonzeros: usize,
    pub observations_action_independent: bool,
    pub reward_min: f64,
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
