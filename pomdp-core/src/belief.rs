//! Beliefs and the Bayesian belief update `p' = p Q(a) B(a, o) / N`.
//!
//! Beliefs are stored sparse (sorted state indices with positive
//! probabilities), and the update costs in proportion to the nonzeros it
//! touches, not to the number of states: [`BeliefUpdater`] keeps a scratch
//! accumulator that it clears entry by entry.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::model::{PROBABILITY_TOLERANCE, Pomdp};

/// A probability distribution over states, stored sparse.
///
/// Invariants: indices are strictly increasing and below `dim`, every stored
/// probability is positive, and they sum to one up to rounding.
#[derive(Debug, Clone, PartialEq)]
pub struct Belief {
    dim: usize,
    indices: Vec<u32>,
    probs: Vec<f64>,
}

impl Belief {
    /// A belief from a dense vector, one probability per state. It must be
    /// non-negative and finite and sum to one within
    /// [`PROBABILITY_TOLERANCE`] ([`Error::Belief`] otherwise); it is then
    /// divided by its sum, and zero entries are dropped.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_core::Belief;
    ///
    /// let b = Belief::from_dense(&[0.0, 0.25, 0.75])?;
    /// assert_eq!((b.dim(), b.nnz()), (3, 2));
    /// assert_eq!(b.indices(), &[1, 2]);
    /// assert_eq!(b.dot(&[1.0, 2.0, 4.0]), 0.25 * 2.0 + 0.75 * 4.0);
    /// assert!(Belief::from_dense(&[0.5, 0.4]).is_err());
    /// # Ok::<(), pomdp_core::Error>(())
    /// ```
    pub fn from_dense(p: &[f64]) -> Result<Self> {
        Self::from_sparse(p.len(), p.iter().enumerate().map(|(i, &v)| (i, v)))
    }

    /// A belief over `dim` states from `(state, probability)` pairs in
    /// strictly increasing state order, every state below `dim`. Zero entries
    /// are dropped. The same checks and renormalisation as
    /// [`Belief::from_dense`].
    pub fn from_sparse(dim: usize, entries: impl IntoIterator<Item = (usize, f64)>) -> Result<Self> {
        let mut indices = Vec::new();
        let mut probs = Vec::new();
        let mut last: Option<usize> = None;
        for (i, p) in entries {
            if i >= dim {
                return Err(Error::Belief(format!("state {i} out of range ({dim} states)")));
            }
            if last.is_some_and(|l| i <= l) {
                return Err(Error::Belief("state indices must increase".into()));
            }
            last = Some(i);
            if !(p.is_finite() && p >= 0.0) {
                return Err(Error::Belief(format!(
                    "probability {p} of state {i} is not a non-negative number"
                )));
            }
            if p > 0.0 {
                indices.push(i as u32);
                probs.push(p);
            }
        }
        let sum = crate::model::row_sum(probs.iter().copied());
        if (sum - 1.0).abs() > PROBABILITY_TOLERANCE {
            return Err(Error::Belief(format!(
                "probabilities sum to {sum}, expected 1 (within {PROBABILITY_TOLERANCE:e})"
            )));
        }
        probs.iter_mut().for_each(|p| *p /= sum);
        Ok(Self { dim, indices, probs })
    }

    /// The uniform distribution over `n` states, `n` at least 1.
    ///
    /// For `n = 0` there is no distribution: the result is the one belief
    /// that breaks the invariants, of dimension 0 and without support
    /// ([`Belief::nnz`] is 0, [`Belief::dot`] gives 0, [`Belief::to_dense`]
    /// is empty), and an update of it reports
    /// [`Error::ZeroProbabilityObservation`] for every observation. Where `n`
    /// comes from input, [`Belief::from_dense`] refuses the empty vector.
    pub fn uniform(n: usize) -> Self {
        Self {
            dim: n,
            indices: (0..n as u32).collect(),
            probs: vec![1.0 / n as f64; n],
        }
    }

    /// All mass on `state` of `n` states; [`Error::Belief`] if `state` is
    /// not below `n`.
    pub fn point(n: usize, state: usize) -> Result<Self> {
        Self::from_sparse(n, [(state, 1.0)])
    }

    /// Number of states of the model.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of states with positive probability.
    pub fn nnz(&self) -> usize {
        self.indices.len()
    }

    /// States with positive probability, increasing.
    pub fn indices(&self) -> &[u32] {
        &self.indices
    }

    /// The probabilities of the states of [`Belief::indices`], in the same
    /// order; all positive.
    pub fn probs(&self) -> &[f64] {
        &self.probs
    }

    /// `(state, probability)` pairs over the support.
    pub fn iter(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.indices.iter().map(|&i| i as usize).zip(self.probs.iter().copied())
    }

    /// The probability of one state, zero outside the support (found by
    /// binary search, in time logarithmic in the support).
    pub fn get(&self, state: usize) -> f64 {
        match self.indices.binary_search(&(state as u32)) {
            Ok(k) => self.probs[k],
            Err(_) => 0.0,
        }
    }

    /// The belief as a dense vector.
    pub fn to_dense(&self) -> Vec<f64> {
        let mut d = vec![0.0; self.dim];
        for (i, p) in self.iter() {
            d[i] = p;
        }
        d
    }

    /// `sum_s b(s) v(s)`, in time proportional to the support. `v` holds one
    /// value per state.
    #[inline]
    pub fn dot(&self, v: &[f64]) -> f64 {
        self.indices
            .iter()
            .zip(&self.probs)
            .map(|(&i, &p)| p * v[i as usize])
            .sum()
    }

    /// The most likely state (the lowest index among ties; 0 for a belief
    /// without support).
    pub fn most_likely(&self) -> usize {
        let mut best = (0usize, f64::NEG_INFINITY);
        for (i, p) in self.iter() {
            if p > best.1 {
                best = (i, p);
            }
        }
        best.0
    }
}

impl Pomdp {
    /// The start belief as a [`Belief`], renormalised so that it sums to one
    /// up to rounding.
    pub fn start_belief(&self) -> Belief {
        let sum: f64 = self.start().iter().sum();
        let (indices, probs) = self
            .start()
            .iter()
            .enumerate()
            .filter(|(_, p)| **p > 0.0)
            .map(|(i, &p)| (i as u32, p / sum))
            .unzip();
        Belief {
            dim: self.num_states(),
            indices,
            probs,
        }
    }
}

/// The result of one belief update.
#[derive(Debug, Clone, PartialEq)]
pub struct Updated {
    /// The posterior `p'`.
    pub belief: Belief,
    /// `N = Pr(o | p, a)`, the probability of the observation after the
    /// action from the prior belief; always positive.
    pub probability: f64,
}

/// Performs belief updates on one model with reusable scratch space.
///
/// Create one per thread and reuse it: it holds an |S| accumulator, so
/// creating it costs O(|S|) once, and every update afterwards costs in
/// proportion to the entries it touches.
///
/// # Examples
///
/// ```
/// use pomdp_core::{Belief, BeliefUpdater, ModelParts, ObservationMatrix, Pomdp, SparseMatrix};
///
/// // Tiger's listening: the tiger stays, and is heard on its side with 0.85.
/// let model = Pomdp::new(ModelParts {
///     states: vec!["left".into(), "right".into()],
///     actions: vec!["listen".into()],
///     observations: vec!["hear-left".into(), "hear-right".into()],
///     discount: 0.95,
///     start: vec![0.5, 0.5],
///     transitions: vec![SparseMatrix::identity(2)],
///     observation_probs: vec![ObservationMatrix::from_rows(&[vec![0.85, 0.15], vec![0.15, 0.85]])?],
///     rewards: vec![vec![-1.0, -1.0]],
/// })?;
/// let mut updater = BeliefUpdater::new(&model);
/// let prior = Belief::from_dense(&[0.3, 0.7])?;
///
/// // Pr(hear-left) = 0.3 * 0.85 + 0.7 * 0.15 = 0.36.
/// let probs = updater.observation_probabilities(&prior, 0);
/// assert!((probs[0] - 0.36).abs() < 1e-12);
///
/// // Bayes' rule: Pr(left | hear-left) = 0.3 * 0.85 / 0.36.
/// let all = updater.update_all(&prior, 0);
/// let heard_left = all[0].as_ref().unwrap();
/// assert!((heard_left.belief.get(0) - 0.255 / 0.36).abs() < 1e-12);
/// assert!((heard_left.probability - 0.36).abs() < 1e-12);
/// # Ok::<(), pomdp_core::Error>(())
/// ```
pub struct BeliefUpdater<'m> {
    model: &'m Pomdp,
    acc: Vec<f64>,
    touched: Vec<u32>,
    seen: Vec<bool>,
    /// Set when the last prediction scattered without tracking: the whole
    /// accumulator is then live.
    dense: bool,
}

impl<'m> BeliefUpdater<'m> {
    /// An updater for `model`, with its scratch space allocated (O(|S|)).
    pub fn new(model: &'m Pomdp) -> Self {
        let n = model.num_states();
        Self {
            model,
            acc: vec![0.0; n],
            touched: Vec::new(),
            seen: vec![false; n],
            dense: false,
        }
    }

    /// The model whose beliefs this updater updates.
    pub fn model(&self) -> &'m Pomdp {
        self.model
    }

    /// Accumulates `p Q(a)` into the scratch. For a sparse belief it records
    /// the touched states in increasing order; for a dense one, tracking
    /// would cost more than sweeping all states, so it does not.
    fn predict(&mut self, belief: &Belief, action: usize) {
        let t = self.model.transition(action);
        let n = self.acc.len();
        self.dense = belief.nnz() * 4 > n;
        if self.dense {
            for (s, p) in belief.iter() {
                let (cols, vals) = t.row(s);
                for (&c, &q) in cols.iter().zip(vals) {
                    self.acc[c as usize] += p * q;
                }
            }
            return;
        }
        for (s, p) in belief.iter() {
            let (cols, vals) = t.row(s);
            for (&c, &q) in cols.iter().zip(vals) {
                let c_us = c as usize;
                if !self.seen[c_us] {
                    self.seen[c_us] = true;
                    self.touched.push(c);
                }
                self.acc[c_us] += p * q;
            }
        }
        if self.touched.len() * 8 > n {
            self.touched.clear();
            self.touched.extend((0..n as u32).filter(|&i| self.seen[i as usize]));
        } else {
            self.touched.sort_unstable();
        }
    }

    fn clear(&mut self) {
        if self.dense {
            self.acc.fill(0.0);
            self.dense = false;
            return;
        }
        for &i in &self.touched {
            self.acc[i as usize] = 0.0;
            self.seen[i as usize] = false;
        }
        self.touched.clear();
    }

    /// Calls `f(state, p Q(a) B(a, o))` for every state with positive mass
    /// in the prediction and returns the sum.
    #[inline]
    fn for_each_posterior(&self, col: &[f64], mut f: impl FnMut(u32, f64)) -> f64 {
        let mut norm = 0.0;
        let mut visit = |i: u32| {
            let v = self.acc[i as usize] * col[i as usize];
            if v > 0.0 {
                f(i, v);
                norm += v;
            }
        };
        if self.dense {
            (0..self.acc.len() as u32).for_each(&mut visit);
        } else {
            self.touched.iter().copied().for_each(&mut visit);
        }
        norm
    }

    /// Posterior for one observation from the prediction in the scratch.
    fn correct(&self, action: usize, observation: usize) -> Option<Updated> {
        let col = self.model.observation(action).column(observation);
        // Count first so that the belief is allocated at its exact size:
        // solvers keep many beliefs.
        let mut count = 0;
        let norm = self.for_each_posterior(col, |_, _| count += 1);
        if norm <= 0.0 || !norm.is_finite() {
            return None;
        }
        let mut indices = Vec::with_capacity(count);
        let mut probs = Vec::with_capacity(count);
        let inv = 1.0 / norm;
        self.for_each_posterior(col, |i, v| {
            indices.push(i);
            probs.push(v * inv);
        });
        Some(Updated {
            belief: Belief {
                dim: self.acc.len(),
                indices,
                probs,
            },
            probability: norm,
        })
    }

    fn zero_probability(&self, action: usize, observation: usize) -> Error {
        Error::ZeroProbabilityObservation {
            action: self.model.actions().name(action).to_string(),
            observation: self.model.observations().name(observation).to_string(),
        }
    }

    /// `p' = p Q(a) B(a, o) / N` with `N = Pr(o | p, a)`: the posterior after
    /// taking `action` in `belief` and observing `observation`.
    ///
    /// An observation that cannot occur gives
    /// [`Error::ZeroProbabilityObservation`], never NaN.
    ///
    /// # Panics
    ///
    /// If `action` or `observation` is out of range for the model, or the
    /// belief gives mass to a state the model lacks.
    pub fn update(&mut self, belief: &Belief, action: usize, observation: usize) -> Result<Updated> {
        self.predict(belief, action);
        let out = self.correct(action, observation);
        self.clear();
        out.ok_or_else(|| self.zero_probability(action, observation))
    }

    /// `Pr(o | p, a)` for every observation `o`, in observation order; they
    /// sum to one up to rounding.
    pub fn observation_probabilities(&mut self, belief: &Belief, action: usize) -> Vec<f64> {
        self.predict(belief, action);
        let b = self.model.observation(action);
        let out = (0..self.model.num_observations())
            .map(|o| self.for_each_posterior(b.column(o), |_, _| {}))
            .collect();
        self.clear();
        out
    }

    /// The posterior for every observation, `None` where the observation
    /// has probability zero. One prediction serves all observations.
    pub fn update_all(&mut self, belief: &Belief, action: usize) -> Vec<Option<Updated>> {
        self.predict(belief, action);
        let out = (0..self.model.num_observations())
            .map(|o| self.correct(action, o))
            .collect();
        self.clear();
        out
    }
}

/// Updates many beliefs with the same action and observation, in parallel.
/// The output is in input order and does not depend on the thread count.
pub fn update_batch(model: &Pomdp, beliefs: &[Belief], action: usize, observation: usize) -> Vec<Result<Updated>> {
    beliefs
        .par_iter()
        .map_init(|| BeliefUpdater::new(model), |u, b| u.update(b, action, observation))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::tests::tiger;

    #[test]
    fn tiger_listen_then_hear_left_by_hand() {
        let m = tiger();
        let mut u = BeliefUpdater::new(&m);
        let b = m.start_belief();
        let r = u.update(&b, 0, 0).unwrap();
        assert!((r.probability - 0.5).abs() < 1e-12);
        assert!((r.belief.get(0) - 0.85).abs() < 1e-12);
        assert!((r.belief.get(1) - 0.15).abs() < 1e-12);
        // A second "left": 0.85^2 / (0.85^2 + 0.15^2) = 0.7225 / 0.745.
        let r2 = u.update(&r.belief, 0, 0).unwrap();
        assert!((r2.belief.get(0) - 0.7225 / 0.745).abs() < 1e-12);
        assert!((r2.probability - (0.85 * 0.85 + 0.15 * 0.15)).abs() < 1e-12);
    }

    #[test]
    fn the_uniform_belief_over_no_states_has_no_mass_and_updates_to_an_error() {
        let b = Belief::uniform(0);
        assert_eq!((b.dim(), b.nnz(), b.to_dense()), (0, 0, vec![]));
        assert_eq!(b.dot(&[]), 0.0);
        let m = tiger();
        let mut u = BeliefUpdater::new(&m);
        for o in 0..2 {
            let e = u.update(&b, 0, o).unwrap_err();
            assert!(matches!(e, Error::ZeroProbabilityObservation { .. }), "{e}");
        }
        assert_eq!(u.observation_probabilities(&b, 0), [0.0, 0.0]);
        // The empty vector is refused where a belief comes from input.
        assert!(matches!(Belief::from_dense(&[]), Err(Error::Belief(_))));
    }

    #[test]
    fn zero_probability_observation_is_an_error_not_nan() {
        let mut p = crate::model::tests::tiger_parts();
        p.observation_probs[0] = crate::model::ObservationMatrix::from_rows(&[vec![1.0, 0.0], vec![1.0, 0.0]]).unwrap();
        let m = Pomdp::new(p).unwrap();
        let mut u = BeliefUpdater::new(&m);
        let e = u.update(&m.start_belief(), 0, 1).unwrap_err();
        assert!(matches!(e, Error::ZeroProbabilityObservation { .. }), "{e}");
        assert_eq!(u.update_all(&m.start_belief(), 0)[1], None);
        // The scratch was cleared: the next update is unaffected.
        assert_eq!(u.update(&m.start_belief(), 0, 0).unwrap().belief, m.start_belief());
    }

    #[test]
    fn batch_matches_single_updates() {
        let m = tiger();
        let beliefs: Vec<Belief> = (0..=10)
            .map(|k| Belief::from_dense(&[k as f64 / 10.0, 1.0 - k as f64 / 10.0]).unwrap())
            .collect();
        let batch = update_batch(&m, &beliefs, 0, 1);
        let mut u = BeliefUpdater::new(&m);
        for (b, r) in beliefs.iter().zip(batch) {
            assert_eq!(r.unwrap(), u.update(b, 0, 1).unwrap());
        }
    }

    #[test]
    fn observation_probabilities_sum_to_one() {
        let m = tiger();
        let mut u = BeliefUpdater::new(&m);
        let b = Belief::from_dense(&[0.3, 0.7]).unwrap();
        let p = u.observation_probabilities(&b, 0);
        assert!((p[0] - (0.3 * 0.85 + 0.7 * 0.15)).abs() < 1e-12);
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn belief_constructors_check_their_input() {
        assert!(Belief::from_dense(&[0.5, 0.4]).is_err());
        assert!(Belief::from_dense(&[1.5, -0.5]).is_err());
        assert!(Belief::from_dense(&[f64::NAN, 1.0]).is_err());
        assert!(Belief::from_sparse(2, [(1, 0.5), (0, 0.5)]).is_err());
        assert!(Belief::point(3, 3).is_err());
        let b = Belief::from_dense(&[0.0, 0.25, 0.75]).unwrap();
        assert_eq!(b.nnz(), 2);
        assert_eq!(b.to_dense(), vec![0.0, 0.25, 0.75]);
        assert_eq!(b.dot(&[1.0, 2.0, 4.0]), 3.5);
        assert_eq!(b.most_likely(), 2);
    }
}
