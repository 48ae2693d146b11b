//! Sets of alpha vectors, stored contiguously.
//!
//! A value function over beliefs `V(b) = max_k b . alpha_k` is a list of
//! vectors over states, each tagged with the action that starts the plan it
//! values. The vectors sit in one row-major buffer, so that scanning the set
//! for the best vector at a belief walks memory in order.

use std::collections::HashSet;

use faer::{Accum, Mat, Par};
use pomdp_core::Belief;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Alpha vectors over `num_states` states, each with an action.
///
/// # Examples
///
/// ```
/// use pomdp_core::Belief;
/// use pomdp_solvers::AlphaSet;
///
/// let mut set = AlphaSet::from_vectors(2, [(0, vec![1.0, 0.0]), (1, vec![0.0, 1.0]), (2, vec![0.4, 0.4])])?;
/// let uniform = Belief::from_dense(&[0.5, 0.5])?;
/// // Both corner vectors are worth 0.5 there; the lower index wins the tie.
/// assert_eq!(set.best(&uniform), Some((0, 0.5)));
/// set.push(2, &[0.6, 0.6]);
/// assert_eq!(set.value(&uniform), 0.6);
/// // (0.4, 0.4) is below (0.6, 0.6) in every state, so pruning drops it.
/// set.prune();
/// assert_eq!(set.len(), 3);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// Serialised (as in a `.ron` policy file) it is its three fields:
/// `num_states`, the vectors' `actions`, and their `values` one vector
/// after the other. Reading checks them as [`AlphaSet::from_vectors`] does:
/// at least one state, exactly `num_states` values per action, every value
/// finite, and no other field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "AlphaSetData")]
pub struct AlphaSet {
    num_states: usize,
    actions: Vec<usize>,
    /// Row-major: vector `k` is `values[k * num_states..(k + 1) * num_states]`.
    values: Vec<f64>,
}

/// An [`AlphaSet`]'s fields as a file gives them, before the checks of
/// [`AlphaSet::try_from`].
#[derive(Deserialize)]
#[serde(rename = "AlphaSet", deny_unknown_fields)]
struct AlphaSetData {
    num_states: usize,
    actions: Vec<usize>,
    values: Vec<f64>,
}

/// `n` and the noun for it: `1 vector`, `3 vectors`.
pub(crate) fn count(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

impl TryFrom<AlphaSetData> for AlphaSet {
    type Error = String;

    /// The set, if the values fill exactly one vector of `num_states`
    /// finite entries per action.
    fn try_from(data: AlphaSetData) -> std::result::Result<Self, String> {
        let AlphaSetData {
            num_states,
            actions,
            values,
        } = data;
        if num_states == 0 {
            return Err("num_states is 0: a vector needs at least one entry".into());
        }
        let expected = actions.len().checked_mul(num_states).ok_or_else(|| {
            format!(
                "{} actions of {num_states} states are more values than memory holds",
                actions.len()
            )
        })?;
        if values.len() != expected {
            return Err(format!(
                "values has {} entries, but {} of num_states {num_states} entries (one vector per action) need {expected}",
                values.len(),
                count(actions.len(), "vector", "vectors")
            ));
        }
        if let Some((i, x)) = values.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(format!(
                "entry {} of vector {} (values[{i}]) is {x}, not a finite number",
                i % num_states,
                i / num_states
            ));
        }
        Ok(Self {
            num_states,
            actions,
            values,
        })
    }
}

impl AlphaSet {
    /// An empty set.
    pub fn new(num_states: usize) -> Self {
        Self {
            num_states,
            actions: Vec::new(),
            values: Vec::new(),
        }
    }

    /// A set from `(action, vector)` pairs; every vector must have
    /// `num_states` finite entries, and `num_states` must be at least 1
    /// ([`Error::PolicyMismatch`] otherwise).
    pub fn from_vectors(num_states: usize, vectors: impl IntoIterator<Item = (usize, Vec<f64>)>) -> Result<Self> {
        if num_states == 0 {
            return Err(Error::PolicyMismatch(
                "vectors of 0 entries: a model has at least one state".into(),
            ));
        }
        let vectors: Vec<(usize, Vec<f64>)> = vectors.into_iter().collect();
        for (k, (_, v)) in vectors.iter().enumerate() {
            if v.len() != num_states {
                return Err(Error::PolicyMismatch(format!(
                    "vector {k} has {} entries, the model has {num_states} states",
                    v.len()
                )));
            }
            if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                return Err(Error::PolicyMismatch(format!("vector {k} has a non-finite entry {x}")));
            }
        }
        // The set copies the vectors into one buffer: a policy too large
        // for memory is an error, not an abort.
        let mut set = Self::new(num_states);
        let reserved = vectors.len().checked_mul(num_states).is_some_and(|n| {
            set.values.try_reserve_exact(n).is_ok() && set.actions.try_reserve_exact(vectors.len()).is_ok()
        });
        if !reserved {
            return Err(Error::PolicyMismatch(format!(
                "{} vectors of {num_states} entries do not fit in memory",
                vectors.len()
            )));
        }
        for (a, v) in &vectors {
            set.push(*a, v);
        }
        Ok(set)
    }

    /// Entries of each vector: the state count of the model it values.
    pub fn num_states(&self) -> usize {
        self.num_states
    }

    /// Number of vectors in the set.
    pub fn len(&self) -> usize {
        self.actions.len()
    }

    /// Whether the set has no vector (its value is then minus infinity at
    /// every belief).
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    /// The action of vector `k`.
    ///
    /// # Panics
    ///
    /// If `k` is not below [`AlphaSet::len`].
    pub fn action(&self, k: usize) -> usize {
        self.actions[k]
    }

    /// Vector `k`.
    ///
    /// # Panics
    ///
    /// If `k` is not below [`AlphaSet::len`].
    #[inline]
    pub fn vector(&self, k: usize) -> &[f64] {
        &self.values[k * self.num_states..(k + 1) * self.num_states]
    }

    /// The set with `c` added to every entry of every vector: every
    /// value moves by `c` (a belief's entries sum to 1) and every choice of
    /// vector stays.
    pub fn shifted(&self, c: f64) -> AlphaSet {
        let mut out = self.clone();
        if c != 0.0 {
            out.values.iter_mut().for_each(|x| *x += c);
        }
        out
    }

    /// `(action, vector)` pairs, one per vector (also for vectors of no
    /// entries).
    pub fn iter(&self) -> impl Iterator<Item = (usize, &[f64])> + '_ {
        (0..self.len()).map(|k| (self.actions[k], self.vector(k)))
    }

    /// Appends a vector.
    ///
    /// # Panics
    ///
    /// If `vector` does not have [`AlphaSet::num_states`] entries: the set
    /// would no longer be one vector per action (a file's vectors are
    /// checked by [`AlphaSet::from_vectors`] instead).
    pub fn push(&mut self, action: usize, vector: &[f64]) {
        assert_eq!(
            vector.len(),
            self.num_states,
            "a vector of {} entries pushed onto a set over {} states",
            vector.len(),
            self.num_states
        );
        self.actions.push(action);
        self.values.extend_from_slice(vector);
    }

    /// Appends every vector of `other`.
    ///
    /// # Panics
    ///
    /// If `other`'s vectors have another number of entries.
    pub fn extend(&mut self, other: &AlphaSet) {
        assert_eq!(
            other.num_states, self.num_states,
            "a set over {} states extended with one over {}",
            other.num_states, self.num_states
        );
        self.actions.extend_from_slice(&other.actions);
        self.values.extend_from_slice(&other.values);
    }

    /// The best vector at `belief` and its value; the lowest index wins
    /// ties. `None` for an empty set.
    pub fn best(&self, belief: &Belief) -> Option<(usize, f64)> {
        let mut best: Option<(usize, f64)> = None;
        for k in 0..self.len() {
            let v = belief.dot(self.vector(k));
            if best.is_none_or(|(_, b)| v > b) {
                best = Some((k, v));
            }
        }
        best
    }

    /// The best vector and its value at each belief, in parallel.
    ///
    /// Beliefs are taken in fixed chunks, whatever the thread count, so
    /// the figures do not depend on it. A chunk of dense beliefs goes
    /// through one sequential dense matrix product with all vectors; a chunk
    /// of sparse ones through sparse dot products.
    pub fn best_at_many(&self, beliefs: &[Belief]) -> Vec<Option<(usize, f64)>> {
        const CHUNK: usize = 64;
        let n = self.num_states;
        beliefs
            .par_chunks(CHUNK)
            .flat_map_iter(|chunk| {
                let nnz: usize = chunk.iter().map(Belief::nnz).sum();
                if self.len() < 8 || nnz * 4 < chunk.len() * n {
                    return chunk.iter().map(|b| self.best(b)).collect::<Vec<_>>();
                }
                let dense = Mat::from_fn(chunk.len(), n, |i, s| chunk[i].get(s));
                let vectors = Mat::from_fn(n, self.len(), |s, k| self.values[k * n + s]);
                let mut out = Mat::<f64>::zeros(chunk.len(), self.len());
                faer::linalg::matmul::matmul(
                    out.as_mut(),
                    Accum::Replace,
                    dense.as_ref(),
                    vectors.as_ref(),
                    1.0,
                    Par::Seq,
                );
                (0..chunk.len())
                    .map(|i| {
                        let mut best: Option<(usize, f64)> = None;
                        for k in 0..self.len() {
                            let v = out[(i, k)];
                            if best.is_none_or(|(_, b)| v > b) {
                                best = Some((k, v));
                            }
                        }
                        best
                    })
                    .collect::<Vec<_>>()
            })
            .collect()
    }

    /// `max_k b . alpha_k`, or minus infinity for an empty set.
    pub fn value(&self, belief: &Belief) -> f64 {
        self.best(belief).map_or(f64::NEG_INFINITY, |(_, v)| v)
    }

    /// Keeps the vectors for which `keep(k)` holds, in order.
    pub fn retain_indices(&mut self, mut keep: impl FnMut(usize) -> bool) {
        let n = self.num_states;
        let mut w = 0;
        for k in 0..self.len() {
            if keep(k) {
                if w != k {
                    self.actions[w] = self.actions[k];
                    self.values.copy_within(k * n..(k + 1) * n, w * n);
                }
                w += 1;
            }
        }
        self.actions.truncate(w);
        self.values.truncate(w * n);
    }

    /// Removes exact duplicates (same action and bits), keeping the first.
    pub fn dedup(&mut self) {
        let mut seen = HashSet::new();
        let keys: Vec<(usize, Vec<u64>)> = self
            .iter()
            .map(|(a, v)| (a, v.iter().map(|x| x.to_bits()).collect()))
            .collect();
        self.retain_indices(|k| seen.insert(keys[k].clone()));
    }

    /// Largest set that [`AlphaSet::prune`] checks for pointwise dominance.
    pub const PRUNE_LIMIT: usize = 1000;

    /// Removes duplicates, and dominated vectors where the set is at most
    /// [`AlphaSet::PRUNE_LIMIT`] long (the check is quadratic). Values at
    /// every belief are unchanged.
    pub fn prune(&mut self) {
        self.dedup();
        if self.len() <= Self::PRUNE_LIMIT {
            self.prune_pointwise_dominated();
        }
    }

    /// Adds `other`'s vectors, keeping the set free of pointwise-dominated
    /// vectors: a new vector that a kept one dominates is left out, and kept
    /// vectors that a new one dominates leave. The value at every belief
    /// becomes the larger of the two sets' values.
    ///
    /// Point-based solvers keep the union of every stage's vectors this
    /// way, so that each vector's continuations, the vectors of the stage
    /// before, stay in the policy (or are replaced by vectors at least as
    /// large everywhere): the greedy policy on the union then earns at least
    /// the union's value at every belief.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_solvers::AlphaSet;
    ///
    /// let mut kept = AlphaSet::from_vectors(2, [(0, vec![1.0, 0.0]), (1, vec![0.0, 1.0])])?;
    /// let stage = AlphaSet::from_vectors(2, [(2, vec![0.5, 0.5]), (0, vec![2.0, 0.0])])?;
    /// kept.absorb(&stage);
    /// // (2, 0) replaces (1, 0); (0.5, 0.5) is dominated by nothing and stays.
    /// let vectors: Vec<(usize, Vec<f64>)> = kept.iter().map(|(a, v)| (a, v.to_vec())).collect();
    /// assert_eq!(vectors, [(1, vec![0.0, 1.0]), (2, vec![0.5, 0.5]), (0, vec![2.0, 0.0])]);
    /// # Ok::<(), pomdp_solvers::Error>(())
    /// ```
    pub fn absorb(&mut self, other: &AlphaSet) {
        let dominates = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| x >= y);
        for (action, v) in other.iter() {
            if (0..self.len()).any(|k| dominates(self.vector(k), v)) {
                continue;
            }
            let dominated: Vec<bool> = (0..self.len()).map(|k| dominates(v, self.vector(k))).collect();
            if dominated.contains(&true) {
                self.retain_indices(|k| !dominated[k]);
            }
            self.push(action, v);
        }
    }

    /// Removes every vector that another vector dominates pointwise (at
    /// least as large in every state). Of equal vectors the first stays.
    /// Quadratic in the set size, so meant for sets of modest size.
    pub fn prune_pointwise_dominated(&mut self) {
        let n = self.len();
        let mut dead = vec![false; n];
        for i in 0..n {
            if dead[i] {
                continue;
            }
            for j in 0..n {
                if i == j || dead[j] {
                    continue;
                }
                let (vi, vj) = (self.vector(i), self.vector(j));
                // Does j dominate i?
                if vj.iter().zip(vi).all(|(a, b)| a >= b) && (j < i || vj != vi) {
                    dead[i] = true;
                    break;
                }
            }
        }
        self.retain_indices(|k| !dead[k]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set() -> AlphaSet {
        AlphaSet::from_vectors(
            2,
            vec![
                (0, vec![1.0, 0.0]),
                (1, vec![0.0, 1.0]),
                (2, vec![0.4, 0.4]),
                (0, vec![1.0, 0.0]),
                (1, vec![0.6, 0.6]),
            ],
        )
        .unwrap()
    }

    #[test]
    fn best_vector_and_value() {
        let s = set();
        let b = Belief::from_dense(&[0.5, 0.5]).unwrap();
        assert_eq!(s.best(&b), Some((4, 0.6)));
        let b = Belief::from_dense(&[0.9, 0.1]).unwrap();
        assert_eq!(s.best(&b), Some((0, 0.9)));
        assert_eq!(AlphaSet::new(2).value(&b), f64::NEG_INFINITY);
    }

    #[test]
    fn dedup_and_dominance_pruning() {
        let mut s = set();
        s.dedup();
        assert_eq!(s.len(), 4);
        s.prune_pointwise_dominated();
        // (0.4, 0.4) is dominated by (0.6, 0.6).
        assert_eq!(s.len(), 3);
        assert!(s.iter().all(|(_, v)| v != [0.4, 0.4]));
        let mut equal = AlphaSet::from_vectors(1, vec![(0, vec![1.0]), (1, vec![1.0])]).unwrap();
        equal.prune_pointwise_dominated();
        assert_eq!(equal.len(), 1);
        assert_eq!(equal.action(0), 0);
    }

    #[test]
    fn batched_values_match_single_ones() {
        // Enough vectors and dense beliefs to take the matrix-product path.
        let n = 6;
        let vectors: Vec<(usize, Vec<f64>)> = (0..20)
            .map(|k| (k % 3, (0..n).map(|s| ((k * 7 + s * 3) % 11) as f64 - 5.0).collect()))
            .collect();
        let set = AlphaSet::from_vectors(n, vectors).unwrap();
        let beliefs: Vec<Belief> = (0..150)
            .map(|i| {
                let w: Vec<f64> = (0..n).map(|s| 1.0 + ((i * 13 + s * 5) % 7) as f64).collect();
                let t: f64 = w.iter().sum();
                Belief::from_dense(&w.iter().map(|x| x / t).collect::<Vec<_>>()).unwrap()
            })
            .chain((0..n).map(|s| Belief::point(n, s).unwrap()))
            .collect();
        let many = set.best_at_many(&beliefs);
        for (b, got) in beliefs.iter().zip(many) {
            let (k, v) = got.unwrap();
            let (_, want) = set.best(b).unwrap();
            assert!((v - want).abs() < 1e-12);
            assert!((b.dot(set.vector(k)) - want).abs() < 1e-12);
        }
    }

    #[test]
    fn rejects_wrong_lengths_and_non_finite_entries() {
        assert!(AlphaSet::from_vectors(2, vec![(0, vec![1.0])]).is_err());
        assert!(AlphaSet::from_vectors(1, vec![(0, vec![f64::NAN])]).is_err());
        let e = AlphaSet::from_vectors(0, vec![(0, vec![])]).unwrap_err();
        assert!(e.to_string().contains("at least one state"), "{e}");
    }

    #[test]
    fn a_serialised_set_is_checked_against_its_declared_shape() {
        let read = |text: &str| ron::from_str::<AlphaSet>(text).map_err(|e| e.code.to_string());
        assert_eq!(
            read("(num_states: 2, actions: [0, 1], values: [1.0, 2.0, 3.0, 4.0])").unwrap(),
            AlphaSet::from_vectors(2, [(0, vec![1.0, 2.0]), (1, vec![3.0, 4.0])]).unwrap()
        );
        // Three actions of two states need six values: too few, and too many.
        let e = read("(num_states: 2, actions: [0, 1, 2], values: [1.0, 2.0])").unwrap_err();
        assert!(e.contains("values has 2 entries") && e.contains("need 6"), "{e}");
        let e = read("(num_states: 2, actions: [0], values: [1.0, 2.0, 3.0])").unwrap_err();
        assert!(e.contains("values has 3 entries") && e.contains("need 2"), "{e}");
        let e = read("(num_states: 0, actions: [0], values: [])").unwrap_err();
        assert!(e.contains("num_states is 0"), "{e}");
        // A count whose product overflows is an error, not a panic.
        let e = read("(num_states: 18446744073709551615, actions: [0, 1], values: [])").unwrap_err();
        assert!(e.contains("more values than memory holds"), "{e}");
        for bad in ["NaN", "inf", "-inf"] {
            let e = read(&format!("(num_states: 2, actions: [0], values: [1.0, {bad}])")).unwrap_err();
            assert!(e.contains("entry 1 of vector 0 (values[1])"), "{bad}: {e}");
        }
        let e = read("(num_states: 1, actions: [0], values: [1.0], extra: 2)").unwrap_err();
        assert!(e.contains("extra"), "{e}");
    }

    #[test]
    fn an_empty_vector_is_still_one_vector() {
        let mut set = AlphaSet::new(0);
        set.push(3, &[]);
        assert_eq!(set.len(), 1);
        assert_eq!(set.iter().collect::<Vec<_>>(), vec![(3, &[][..])]);
    }

    #[test]
    #[should_panic(expected = "a vector of 1 entries pushed onto a set over 2 states")]
    fn pushing_a_vector_of_the_wrong_length_panics() {
        AlphaSet::new(2).push(0, &[1.0]);
    }
}
