//! Sets of alpha vectors, stored contiguously.
//!
//! A value function over beliefs `V(b) = max_k b . alpha_k` is a list of
//! vectors over states, each tagged with the action that starts the plan it
//! values. The vectors sit in one row-major buffer, so that scanning the set
//! for the best vector at a belief walks memory in order.
//!
//! A set may also hold vectors *restricted* to a support, a list of states,
//! with one common floor value everywhere else ([`AlphaSet::with_floor`]):
//! a solver that works per class of states (HSVI on a model with a fully
//! observed part, after Ong et al., "POMDPs for robotic tasks with mixed
//! observability", RSS 2009) hands out its vectors that way instead of
//! spelling each out over every state. On RockSample[7,8] a vector then
//! takes its class's 256 entries instead of 12 545.

use std::borrow::Cow;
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
/// Serialised (as in a `.ron` policy file) a set of full vectors is its
/// three fields: `num_states`, the vectors' `actions`, and their `values`
/// one vector after the other. Reading checks them as
/// [`AlphaSet::from_vectors`] does: at least one state, exactly
/// `num_states` values per action, every value finite, and no other field.
/// A set of restricted vectors ([`AlphaSet::with_floor`]) adds its `floor`,
/// its `supports` (increasing state lists) and each vector's `support_of`,
/// and `values` holds each vector's entries over its support only: a
/// structured model's policy takes the room of its vectors, not of
/// vectors times states. Reading checks that each support is increasing
/// and within `num_states`, that every vector names a support, and that
/// the values fill exactly the supports named.
#[derive(Debug, Clone, Deserialize)]
#[serde(try_from = "AlphaSetData")]
pub struct AlphaSet {
    num_states: usize,
    actions: Vec<usize>,
    /// Without `restricted`, row-major: vector `k` is
    /// `values[k * num_states..(k + 1) * num_states]`. With it, vector `k`'s
    /// entries over its support, `values[offsets[k]..offsets[k + 1]]`.
    values: Vec<f64>,
    restricted: Option<Restricted>,
}

/// The supports of a set of restricted vectors.
#[derive(Debug, Clone)]
struct Restricted {
    /// The value of every vector outside its support.
    floor: f64,
    /// State lists, each increasing.
    supports: Vec<Box<[u32]>>,
    /// The support of each vector.
    support_of: Vec<u32>,
    /// Where each vector's entries start in `values`, and the end.
    offsets: Vec<usize>,
    /// The support of every state, once a full vector has been pushed.
    all_states: Option<u32>,
}

impl PartialEq for AlphaSet {
    /// Equal when the vectors are, entry for entry and action for action,
    /// however each set stores them.
    fn eq(&self, other: &Self) -> bool {
        self.num_states == other.num_states
            && self.actions == other.actions
            && (0..self.len()).all(|k| match (&self.restricted, &other.restricted) {
                // Two restricted vectors over the same states and floor (as a
                // set and the one its file reads back to) compare without
                // being spelled out over every state.
                (Some(r), Some(q))
                    if r.floor == q.floor && self.restricted_vector(r, k).0 == other.restricted_vector(q, k).0 =>
                {
                    self.restricted_vector(r, k).1 == other.restricted_vector(q, k).1
                }
                _ => self.vector(k) == other.vector(k),
            })
    }
}

impl Serialize for AlphaSet {
    /// The fields of the file form: a set of full vectors spelled out,
    /// written as they are made; a set of restricted ones over their
    /// supports, with the floor and the supports.
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        use serde::ser::{SerializeSeq, SerializeStruct};
        if let Some(r) = &self.restricted {
            let mut st = serializer.serialize_struct("AlphaSet", 6)?;
            st.serialize_field("num_states", &self.num_states)?;
            st.serialize_field("actions", &self.actions)?;
            st.serialize_field("floor", &r.floor)?;
            st.serialize_field("supports", &r.supports)?;
            st.serialize_field("support_of", &r.support_of)?;
            st.serialize_field("values", &self.values)?;
            return st.end();
        }
        struct Values<'a>(&'a AlphaSet);
        impl Serialize for Values<'_> {
            fn serialize<S: serde::Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
                let set = self.0;
                let mut seq = serializer.serialize_seq(Some(set.len() * set.num_states))?;
                for k in 0..set.len() {
                    for x in set.vector(k).iter() {
                        seq.serialize_element(x)?;
                    }
                }
                seq.end()
            }
        }
        let mut st = serializer.serialize_struct("AlphaSet", 3)?;
        st.serialize_field("num_states", &self.num_states)?;
        st.serialize_field("actions", &self.actions)?;
        st.serialize_field("values", &Values(self))?;
        st.end()
    }
}

/// An [`AlphaSet`]'s fields as a file gives them, before the checks of
/// [`AlphaSet::try_from`].
#[derive(Deserialize)]
#[serde(rename = "AlphaSet", deny_unknown_fields)]
struct AlphaSetData {
    num_states: usize,
    actions: Vec<usize>,
    /// The restricted form's fields; a set of full vectors has none.
    #[serde(default, deserialize_with = "present")]
    floor: Option<f64>,
    #[serde(default)]
    supports: Vec<Vec<u32>>,
    #[serde(default)]
    support_of: Vec<u32>,
    values: Vec<f64>,
}

/// A field that, when the file has it, is a plain number (not `Some(..)`).
fn present<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Option<f64>, D::Error> {
    f64::deserialize(d).map(Some)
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
            floor,
            supports,
            support_of,
            values,
        } = data;
        if num_states == 0 {
            return Err("num_states is 0: a vector needs at least one entry".into());
        }
        if let Some(floor) = floor {
            return Self::restricted_from(num_states, actions, floor, &supports, &support_of, &values);
        }
        if !supports.is_empty() || !support_of.is_empty() {
            return Err("supports and support_of need the floor of a set of restricted vectors".into());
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
            restricted: None,
        })
    }
}

impl AlphaSet {
    /// The restricted form of the file, checked: see the type's doc.
    fn restricted_from(
        num_states: usize,
        actions: Vec<usize>,
        floor: f64,
        supports: &[Vec<u32>],
        support_of: &[u32],
        values: &[f64],
    ) -> std::result::Result<Self, String> {
        if !floor.is_finite() {
            return Err(format!("floor is {floor}, not a finite number"));
        }
        // A vector spelled out takes `num_states` entries, which the file
        // no longer holds: the same limit as SARSOP's sparse vectors keeps
        // a small file from claiming gigabytes.
        let limit = crate::policy_file::SPARSE_ENTRY_LIMIT;
        if num_states > limit {
            return Err(format!(
                "num_states is {num_states}, more than the {limit} a vector of a restricted set may spell out to"
            ));
        }
        if support_of.len() != actions.len() {
            return Err(format!(
                "support_of names {} but actions has {}",
                count(support_of.len(), "support", "supports"),
                count(actions.len(), "vector", "vectors")
            ));
        }
        let mut set = Self::with_floor(num_states, floor);
        for (i, states) in supports.iter().enumerate() {
            set.add_support(states).map_err(|e| format!("supports[{i}]: {e}"))?;
        }
        let mut start = 0usize;
        for (k, (&action, &support)) in actions.iter().zip(support_of).enumerate() {
            let Some(states) = supports.get(support as usize) else {
                return Err(format!(
                    "support_of[{k}] is {support}, but there are {}",
                    count(supports.len(), "support", "supports")
                ));
            };
            let end = start.saturating_add(states.len());
            let Some(entries) = values.get(start..end) else {
                return Err(format!(
                    "values has {} entries, too few for the supports that support_of names (vector {k} needs entries {start} to {end})",
                    values.len()
                ));
            };
            set.push_restricted(action, support as usize, entries)
                .map_err(|e| format!("vector {k}: {e}"))?;
            start = end;
        }
        if start != values.len() {
            return Err(format!(
                "values has {} entries, but the supports that support_of names hold {start}",
                values.len()
            ));
        }
        Ok(set)
    }

    /// An empty set.
    pub fn new(num_states: usize) -> Self {
        Self {
            num_states,
            actions: Vec::new(),
            values: Vec::new(),
            restricted: None,
        }
    }

    /// An empty set for restricted vectors: each pushed with
    /// [`AlphaSet::push_restricted`] over a support of
    /// [`AlphaSet::add_support`], and worth `floor` in every other state.
    /// A full vector ([`AlphaSet::push`]) takes every state as its support.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_core::Belief;
    /// use pomdp_solvers::AlphaSet;
    ///
    /// // Four states in two classes, {0, 1} and {2, 3}, and a floor of -100.
    /// let mut set = AlphaSet::with_floor(4, -100.0);
    /// let left = set.add_support(&[0, 1])?;
    /// let right = set.add_support(&[2, 3])?;
    /// set.push_restricted(0, left, &[5.0, 1.0])?;
    /// set.push_restricted(1, right, &[2.0, 4.0])?;
    /// assert_eq!(&*set.vector(1), &[-100.0, -100.0, 2.0, 4.0]);
    /// // At a belief within a class, that class's vector is the best.
    /// let b = Belief::from_dense(&[0.0, 0.0, 0.5, 0.5])?;
    /// assert_eq!(set.best(&b), Some((1, 3.0)));
    /// // Across both, each vector pays the floor on the other half.
    /// let b = Belief::from_dense(&[0.5, 0.0, 0.5, 0.0])?;
    /// assert_eq!(set.value(&b), 0.5 * 5.0 - 0.5 * 100.0);
    /// # Ok::<(), pomdp_solvers::Error>(())
    /// ```
    pub fn with_floor(num_states: usize, floor: f64) -> Self {
        Self {
            restricted: Some(Restricted {
                floor,
                supports: Vec::new(),
                support_of: Vec::new(),
                offsets: vec![0],
                all_states: None,
            }),
            ..Self::new(num_states)
        }
    }

    /// Adds a support, increasing states below [`AlphaSet::num_states`],
    /// to a set made by [`AlphaSet::with_floor`]; its index for
    /// [`AlphaSet::push_restricted`]. [`Error::PolicyMismatch`] for a set
    /// of full vectors or a list that is not increasing or names a state
    /// the set does not have.
    pub fn add_support(&mut self, states: &[u32]) -> Result<usize> {
        let n = self.num_states;
        let Some(r) = self.restricted.as_mut() else {
            return Err(Error::PolicyMismatch(
                "a support added to a set of full vectors (made by AlphaSet::new)".into(),
            ));
        };
        if !states.windows(2).all(|w| w[0] < w[1]) || states.last().is_some_and(|&s| s as usize >= n) {
            return Err(Error::PolicyMismatch(format!(
                "a support must list states below {n} in increasing order"
            )));
        }
        r.supports.push(states.into());
        Ok(r.supports.len() - 1)
    }

    /// Appends a vector restricted to support `support` (from
    /// [`AlphaSet::add_support`]): `values` gives its entries in the
    /// support's order. [`Error::PolicyMismatch`] for a set of full
    /// vectors, an unknown support, the wrong number of values or a value
    /// that is not finite.
    pub fn push_restricted(&mut self, action: usize, support: usize, values: &[f64]) -> Result<()> {
        let Some(r) = self.restricted.as_mut() else {
            return Err(Error::PolicyMismatch(
                "a restricted vector pushed onto a set of full vectors (made by AlphaSet::new)".into(),
            ));
        };
        let Some(states) = r.supports.get(support) else {
            return Err(Error::PolicyMismatch(format!(
                "support {support} does not exist: the set has {}",
                r.supports.len()
            )));
        };
        if states.len() != values.len() {
            return Err(Error::PolicyMismatch(format!(
                "{} values for a support of {} states",
                values.len(),
                states.len()
            )));
        }
        if let Some(x) = values.iter().find(|x| !x.is_finite()) {
            return Err(Error::PolicyMismatch(format!("a vector with a non-finite entry {x}")));
        }
        r.support_of.push(support as u32);
        self.values.extend_from_slice(values);
        r.offsets.push(self.values.len());
        self.actions.push(action);
        Ok(())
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

    /// Vector `k` over every state: borrowed from a set of full vectors,
    /// spelled out (the floor outside its support) for a restricted one.
    ///
    /// # Panics
    ///
    /// If `k` is not below [`AlphaSet::len`].
    #[inline]
    pub fn vector(&self, k: usize) -> Cow<'_, [f64]> {
        match &self.restricted {
            None => Cow::Borrowed(self.dense_vector(k)),
            Some(r) => {
                let mut full = vec![r.floor; self.num_states];
                let (states, values) = self.restricted_vector(r, k);
                for (&s, &x) in states.iter().zip(values) {
                    full[s as usize] = x;
                }
                Cow::Owned(full)
            }
        }
    }

    /// Whether the set holds restricted vectors ([`AlphaSet::with_floor`]).
    pub fn is_restricted(&self) -> bool {
        self.restricted.is_some()
    }

    /// Vector `k` of a set of full vectors, borrowed: for HSVI's per-class
    /// stores, made by [`AlphaSet::new`] and never handed a caller's set
    /// (code that takes a caller's set reads [`AlphaSet::vector`]).
    #[inline]
    pub(crate) fn dense_vector(&self, k: usize) -> &[f64] {
        debug_assert!(self.restricted.is_none(), "a restricted set read as full vectors");
        &self.values[k * self.num_states..(k + 1) * self.num_states]
    }

    /// Vector `k`'s support and its entries there.
    fn restricted_vector<'a>(&'a self, r: &'a Restricted, k: usize) -> (&'a [u32], &'a [f64]) {
        (
            &r.supports[r.support_of[k] as usize],
            &self.values[r.offsets[k]..r.offsets[k + 1]],
        )
    }

    /// The set with `c` added to every entry of every vector: every
    /// value moves by `c` (a belief's entries sum to 1) and every choice of
    /// vector stays.
    pub fn shifted(&self, c: f64) -> AlphaSet {
        let mut out = self.clone();
        if c != 0.0 {
            out.values.iter_mut().for_each(|x| *x += c);
            if let Some(r) = out.restricted.as_mut() {
                r.floor += c;
            }
        }
        out
    }

    /// The first entry, in vector order then state order, that is NaN or
    /// infinite, as `(vector, state, value)`. It reads the stored entries
    /// only: a restricted set's vectors are not spelled out, which over
    /// millions of states would write every vector whole.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_solvers::AlphaSet;
    ///
    /// let mut set = AlphaSet::with_floor(3, f64::NEG_INFINITY);
    /// let left = set.add_support(&[0, 1])?;
    /// set.push_restricted(0, left, &[1.0, 2.0])?;
    /// // Vector 0 is the floor at state 2.
    /// assert_eq!(set.first_non_finite(), Some((0, 2, f64::NEG_INFINITY)));
    /// let mut full = AlphaSet::new(2);
    /// full.push(1, &[0.0, f64::NAN]);
    /// assert!(full.first_non_finite().is_some_and(|(k, s, x)| (k, s) == (0, 1) && x.is_nan()));
    /// # Ok::<(), pomdp_solvers::Error>(())
    /// ```
    pub fn first_non_finite(&self) -> Option<(usize, usize, f64)> {
        (0..self.len()).find_map(|k| match &self.restricted {
            None => {
                let v = self.dense_vector(k);
                v.iter().position(|x| !x.is_finite()).map(|s| (k, s, v[s]))
            }
            Some(r) => {
                let (states, values) = self.restricted_vector(r, k);
                let stored = states.iter().zip(values).find(|(_, x)| !x.is_finite());
                // The first state outside the (increasing) support, where
                // the floor stands: the first `i` with `states[i] != i`.
                let gap = if r.floor.is_finite() {
                    None
                } else {
                    let i = states
                        .iter()
                        .enumerate()
                        .position(|(i, &t)| t as usize != i)
                        .unwrap_or(states.len());
                    (i < self.num_states).then_some(i)
                };
                match (stored, gap) {
                    (Some((&s, _)), Some(g)) if g < s as usize => Some((k, g, r.floor)),
                    (Some((&s, &x)), _) => Some((k, s as usize, x)),
                    (None, Some(g)) => Some((k, g, r.floor)),
                    (None, None) => None,
                }
            }
        })
    }

    /// `(action, vector)` pairs, one per vector (also for vectors of no
    /// entries), each over every state as [`AlphaSet::vector`] gives it.
    pub fn iter(&self) -> impl Iterator<Item = (usize, Cow<'_, [f64]>)> + '_ {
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
        if let Some(r) = self.restricted.as_mut() {
            let all = match r.all_states {
                Some(i) => i,
                None => {
                    r.supports.push((0..self.num_states as u32).collect());
                    let i = (r.supports.len() - 1) as u32;
                    r.all_states = Some(i);
                    i
                }
            };
            r.support_of.push(all);
            self.values.extend_from_slice(vector);
            r.offsets.push(self.values.len());
        } else {
            self.values.extend_from_slice(vector);
        }
        self.actions.push(action);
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
        if self.restricted.is_none() && other.restricted.is_none() {
            self.actions.extend_from_slice(&other.actions);
            self.values.extend_from_slice(&other.values);
        } else {
            for (a, v) in other.iter() {
                self.push(a, &v);
            }
        }
    }

    /// The best vector at `belief` and its value; the lowest index wins
    /// ties. `None` for an empty set.
    pub fn best(&self, belief: &Belief) -> Option<(usize, f64)> {
        let mut best: Option<(usize, f64)> = None;
        let mut consider = |k: usize, v: f64| {
            if best.is_none_or(|(_, b)| v > b) {
                best = Some((k, v));
            }
        };
        match &self.restricted {
            None => (0..self.len()).for_each(|k| consider(k, belief.dot(self.dense_vector(k)))),
            Some(r) => {
                // b . alpha = sum over the support of b(s) alpha(s), plus
                // the floor times the belief's mass off the support.
                let mut dense = vec![0.0; self.num_states];
                for (&s, &p) in belief.indices().iter().zip(belief.probs()) {
                    dense[s as usize] = p;
                }
                // A support the belief puts no mass on leaves its vectors
                // at the floor: with one class per observed value, most of
                // them.
                let mut mass: Vec<Option<f64>> = vec![None; r.supports.len()];
                for k in 0..self.len() {
                    let support = r.support_of[k] as usize;
                    let m = *mass[support]
                        .get_or_insert_with(|| r.supports[support].iter().map(|&s| dense[s as usize]).sum());
                    if m == 0.0 {
                        consider(k, r.floor);
                        continue;
                    }
                    let (states, values) = self.restricted_vector(r, k);
                    let on: f64 = states.iter().zip(values).map(|(&s, &x)| dense[s as usize] * x).sum();
                    consider(k, on + r.floor * (1.0 - m).max(0.0));
                }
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
                if self.restricted.is_some() || self.len() < 8 || nnz * 4 < chunk.len() * n {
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
        if let Some(r) = self.restricted.as_mut() {
            let (mut w, mut end) = (0, 0);
            for k in 0..self.actions.len() {
                if keep(k) {
                    let (start, stop) = (r.offsets[k], r.offsets[k + 1]);
                    self.values.copy_within(start..stop, end);
                    end += stop - start;
                    self.actions[w] = self.actions[k];
                    r.support_of[w] = r.support_of[k];
                    r.offsets[w + 1] = end;
                    w += 1;
                }
            }
            self.actions.truncate(w);
            r.support_of.truncate(w);
            r.offsets.truncate(w + 1);
            self.values.truncate(end);
            return;
        }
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
            if (0..self.len()).any(|k| dominates(&self.vector(k), &v)) {
                continue;
            }
            let dominated: Vec<bool> = (0..self.len()).map(|k| dominates(&v, &self.vector(k))).collect();
            if dominated.contains(&true) {
                self.retain_indices(|k| !dominated[k]);
            }
            self.push(action, &v);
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
                if vj.iter().zip(vi.iter()).all(|(a, b)| a >= b) && (j < i || vj != vi) {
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

    /// The first non-finite entry found by spelling every vector out.
    fn spelled_out_first_non_finite(set: &AlphaSet) -> Option<(usize, usize, f64)> {
        set.iter()
            .enumerate()
            .find_map(|(k, (_, v))| v.iter().position(|x| !x.is_finite()).map(|s| (k, s, v[s])))
    }

    #[test]
    fn first_non_finite_reads_only_the_stored_entries_and_agrees_with_the_spelled_out_vectors() {
        let same = |a: Option<(usize, usize, f64)>, b: Option<(usize, usize, f64)>| match (a, b) {
            (Some((k, s, x)), Some((l, t, y))) => (k, s) == (l, t) && (x == y || x.is_nan() && y.is_nan()),
            (a, b) => a.is_none() && b.is_none(),
        };
        for floor in [-5.0, f64::NEG_INFINITY] {
            for bad in [None, Some(0), Some(3)] {
                let mut set = AlphaSet::with_floor(5, floor);
                let middle = set.add_support(&[1, 2, 3]).unwrap();
                let left = set.add_support(&[0, 1]).unwrap();
                set.push_restricted(1, middle, &[1.0, 2.0, 3.0]).unwrap();
                set.push_restricted(0, left, &[4.0, 5.0]).unwrap();
                // A vector over every state, as HSVI's blind vectors: the
                // one place a restricted set stores what it was given.
                let mut whole = vec![0.0; 5];
                if let Some(s) = bad {
                    whole[s] = f64::NAN;
                }
                set.push(0, &whole);
                let found = set.first_non_finite();
                assert!(
                    same(found, spelled_out_first_non_finite(&set)),
                    "floor {floor}, {bad:?}: {found:?}"
                );
                assert_eq!(found.is_some(), floor.is_infinite() || bad.is_some());
            }
        }
    }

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
        assert!(s.iter().all(|(_, v)| *v != [0.4, 0.4]));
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
            assert!((b.dot(&set.vector(k)) - want).abs() < 1e-12);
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
        assert_eq!(
            set.iter().map(|(a, v)| (a, v.to_vec())).collect::<Vec<_>>(),
            vec![(3, vec![])]
        );
    }

    /// Five states in classes {0, 1, 2} and {3, 4}, a floor of -50: two
    /// vectors on each class and one full vector.
    fn restricted() -> AlphaSet {
        let mut set = AlphaSet::with_floor(5, -50.0);
        let left = set.add_support(&[0, 1, 2]).unwrap();
        let right = set.add_support(&[3, 4]).unwrap();
        set.push_restricted(0, left, &[4.0, 1.0, -2.0]).unwrap();
        set.push_restricted(1, right, &[3.0, 3.5]).unwrap();
        set.push(2, &[-1.0, -1.0, -1.0, -1.0, -1.0]);
        set.push_restricted(3, left, &[0.0, 2.5, 2.0]).unwrap();
        set.push_restricted(1, right, &[6.0, -9.0]).unwrap();
        set
    }

    /// The same vectors written out over every state.
    fn spelled_out(set: &AlphaSet) -> AlphaSet {
        AlphaSet::from_vectors(set.num_states(), set.iter().map(|(a, v)| (a, v.to_vec()))).unwrap()
    }

    #[test]
    fn restricted_vectors_value_beliefs_as_their_full_form_does() {
        let set = restricted();
        assert_eq!(&*set.vector(1), &[-50.0, -50.0, -50.0, 3.0, 3.5]);
        let full = spelled_out(&set);
        assert!(set.is_restricted() && !full.is_restricted());
        assert_eq!(set, full);
        // Beliefs inside each class, across both, and at single states.
        let mut beliefs: Vec<Belief> = (0..5).map(|s| Belief::point(5, s).unwrap()).collect();
        for w in [
            [0.2, 0.5, 0.3, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.9, 0.1],
            [0.1, 0.1, 0.1, 0.3, 0.4],
            [0.0, 0.5, 0.0, 0.5, 0.0],
        ] {
            beliefs.push(Belief::from_dense(&w).unwrap());
        }
        for b in &beliefs {
            let (k, v) = set.best(b).unwrap();
            let (k_full, v_full) = full.best(b).unwrap();
            assert_eq!(k, k_full, "{b:?}");
            assert!((v - v_full).abs() < 1e-12, "{v} against {v_full}");
            assert!((b.dot(&set.vector(k)) - v).abs() < 1e-12);
        }
        assert_eq!(
            set.best_at_many(&beliefs),
            beliefs.iter().map(|b| set.best(b)).collect::<Vec<_>>()
        );
        // Shifting moves the floor with the entries.
        let up = set.shifted(10.0);
        assert_eq!(&*up.vector(1), &[-40.0, -40.0, -40.0, 13.0, 13.5]);
    }

    #[test]
    fn restricted_sets_keep_prune_and_serialise_over_their_supports() {
        let mut set = restricted();
        let mut full = spelled_out(&set);
        set.retain_indices(|k| k != 0 && k != 2);
        full.retain_indices(|k| k != 0 && k != 2);
        assert_eq!(set.len(), 3);
        assert_eq!(set, full);
        assert_eq!(set.action(1), 3);
        // The file form lists each vector's entries over its support (3, 2
        // and 2 of them, not 3 x 5) with the floor, and reads back as the
        // same vectors, still restricted.
        let text = ron::to_string(&set).unwrap();
        assert!(
            text.contains("floor:-50.0") && text.contains("support_of:[1,0,1]"),
            "{text}"
        );
        assert!(text.contains("values:[3.0,3.5,0.0,2.5,2.0,6.0,-9.0]"), "{text}");
        let back = ron::from_str::<AlphaSet>(&text).unwrap();
        assert!(back.is_restricted());
        assert_eq!(back, set);
        // Equal as vectors, whatever the supports that hold them.
        let over = |support: &[u32], values: &[f64]| {
            let mut s = AlphaSet::with_floor(3, -5.0);
            let i = s.add_support(support).unwrap();
            s.push_restricted(0, i, values).unwrap();
            s
        };
        assert_eq!(over(&[0, 1, 2], &[1.0, 2.0, -5.0]), over(&[0, 1], &[1.0, 2.0]));
        assert_ne!(over(&[0, 1, 2], &[1.0, 2.0, -4.0]), over(&[0, 1], &[1.0, 2.0]));
        assert_ne!(over(&[0, 1], &[1.0, 2.5]), over(&[0, 1], &[1.0, 2.0]));
        assert_eq!(ron::from_str::<AlphaSet>(&ron::to_string(&full).unwrap()).unwrap(), set);
        let mut extended = AlphaSet::new(5);
        extended.extend(&set);
        assert_eq!(extended, full);
    }

    #[test]
    fn a_restricted_file_form_is_checked() {
        let read = |fields: &str| ron::from_str::<AlphaSet>(&format!("(num_states:4,actions:[0,1],{fields})"));
        let good = "floor:-1.0,supports:[[0,3],[1]],support_of:[0,1],values:[1.0,2.0,3.0]";
        let set = read(good).unwrap();
        assert_eq!(&*set.vector(0), &[1.0, -1.0, -1.0, 2.0]);
        assert_eq!(&*set.vector(1), &[-1.0, 3.0, -1.0, -1.0]);
        for (fields, says) in [
            (
                "floor:-1.0,supports:[[0,3],[1]],support_of:[0,1],values:[1.0,2.0]",
                "too few",
            ),
            (
                "floor:-1.0,supports:[[0,3],[1]],support_of:[0,1],values:[1.0,2.0,3.0,4.0]",
                "hold 3",
            ),
            (
                "floor:-1.0,supports:[[0,3],[1]],support_of:[0,2],values:[1.0,2.0,3.0]",
                "support_of[1] is 2",
            ),
            (
                "floor:-1.0,supports:[[3,0],[1]],support_of:[0,1],values:[1.0,2.0,3.0]",
                "supports[0]",
            ),
            (
                "floor:-1.0,supports:[[0,4],[1]],support_of:[0,1],values:[1.0,2.0,3.0]",
                "supports[0]",
            ),
            (
                "floor:-1.0,supports:[[0,3]],support_of:[0],values:[1.0,2.0]",
                "support_of names 1 support",
            ),
            (
                "floor:-1.0,supports:[[0,3],[1]],support_of:[0,1],values:[1.0,inf,3.0]",
                "vector 0",
            ),
            (
                "supports:[[0,3],[1]],support_of:[0,1],values:[1.0,2.0,3.0]",
                "need the floor",
            ),
        ] {
            let e = read(fields).unwrap_err().to_string();
            assert!(e.contains(says), "{fields}: {e}");
        }
        let huge = format!(
            "(num_states:{},actions:[0],floor:0.0,supports:[[0]],support_of:[0],values:[1.0])",
            crate::policy_file::SPARSE_ENTRY_LIMIT + 1
        );
        let e = ron::from_str::<AlphaSet>(&huge).unwrap_err().to_string();
        assert!(e.contains("more than the"), "{e}");
    }

    #[test]
    fn restricted_vectors_are_checked() {
        let mut set = AlphaSet::with_floor(4, -1.0);
        assert!(set.add_support(&[1, 0]).is_err());
        assert!(set.add_support(&[2, 4]).is_err());
        let s = set.add_support(&[0, 3]).unwrap();
        let e = set.push_restricted(0, s, &[1.0]).unwrap_err();
        assert!(e.to_string().contains("1 values for a support of 2 states"), "{e}");
        assert!(set.push_restricted(0, s, &[1.0, f64::NAN]).is_err());
        assert!(set.push_restricted(0, 7, &[1.0, 2.0]).is_err());
        assert!(AlphaSet::new(4).add_support(&[0]).is_err());
        assert!(AlphaSet::new(4).push_restricted(0, 0, &[0.0]).is_err());
        assert!(set.is_empty());
    }

    #[test]
    #[should_panic(expected = "a vector of 1 entries pushed onto a set over 2 states")]
    fn pushing_a_vector_of_the_wrong_length_panics() {
        AlphaSet::new(2).push(0, &[1.0]);
    }
}
