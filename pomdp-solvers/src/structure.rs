//! Sparsity structure of a model that several solvers share.

use pomdp_core::SparseMatrix;
use pomdp_core::capabilities::Observations;

use crate::error::Result;

/// The nonzero observation probabilities `Pr(o | s', a)` of every action,
/// by end state: what the backups of an upper bound (FIB's, and the
/// sawtooth's in HSVI) read for each end state.
///
/// Actions whose observation matrices are one matrix (the same reference,
/// as a [`pomdp_core::Pomdp`] shares equal matrices) share one table: in
/// RockSample every move and the sample action observe alike, so
/// RockSample[11,11] keeps 12 tables for its 16 actions. Each table is a
/// [`SparseMatrix`], 12 bytes an entry and 4 an end state.
///
/// # Examples
///
/// ```
/// use pomdp_classic::tiger::TigerParams;
/// use pomdp_solvers::structure::ObservationSupport;
///
/// let model = TigerParams::default().build()?;
/// let support = ObservationSupport::new(&model)?;
/// // Listening hears the tiger right with probability 0.85; opening a door
/// // hears either side with probability 0.5. The two doors share a table.
/// let listen = model.action_index("listen")?;
/// let (observations, probabilities) = support.by_state(listen, 0);
/// assert_eq!((observations, probabilities[0]), (&[0u32, 1][..], 0.85));
/// assert_eq!(support.num_tables(), 2);
/// // Indexed by observation instead: the end states where `o` is possible.
/// let columns = support.by_observation()?;
/// assert_eq!(columns.states(listen, 1).0, &[0u32, 1]);
/// assert_eq!(columns.states(listen, 1).1[1], 0.85);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub struct ObservationSupport {
    /// `[a]`: the table of action `a`.
    table_of: Vec<u32>,
    /// `states x observations`, one per distinct observation matrix.
    tables: Vec<SparseMatrix>,
}

impl ObservationSupport {
    /// Indexes the positive entries `Pr(o | s', a)` of every action's
    /// observation matrix. An error only for a matrix of more than 2^32
    /// positive entries.
    pub fn new(model: &impl Observations) -> Result<Self> {
        let no = model.num_observations();
        let mut table_of = Vec::with_capacity(model.num_actions());
        let mut tables = Vec::new();
        let mut firsts: Vec<usize> = Vec::new();
        for a in 0..model.num_actions() {
            let b = model.observation(a);
            if let Some(t) = firsts.iter().position(|&f| std::ptr::eq(model.observation(f), b)) {
                table_of.push(t as u32);
                continue;
            }
            let rows = (0..b.states()).map(|s| {
                (0..no).filter_map(move |o| {
                    let p = b.get(s, o);
                    (p > 0.0).then_some((o as u32, p))
                })
            });
            table_of.push(tables.len() as u32);
            tables.push(SparseMatrix::from_rows_reserving(no, b.nnz(), rows)?);
            firsts.push(a);
        }
        Ok(Self { table_of, tables })
    }

    /// Observations possible in end state `s` after action `a`, increasing,
    /// and their probabilities.
    #[inline]
    pub fn by_state(&self, a: usize, s: usize) -> (&[u32], &[f64]) {
        self.tables[self.table_of[a] as usize].row(s)
    }

    /// Number of distinct tables (observation matrices) indexed.
    pub fn num_tables(&self) -> usize {
        self.tables.len()
    }

    /// The same support indexed by observation, for backups that read one
    /// observation's end states at a time.
    pub fn by_observation(&self) -> Result<ObservationColumns> {
        Ok(ObservationColumns {
            table_of: self.table_of.clone(),
            tables: self
                .tables
                .iter()
                .map(SparseMatrix::transpose)
                .collect::<pomdp_core::Result<_>>()?,
        })
    }
}

/// [`ObservationSupport`] indexed by observation: per action and
/// observation `o`, the end states `s'` with `Pr(o | s', a) > 0`.
#[derive(Debug, Clone)]
pub struct ObservationColumns {
    table_of: Vec<u32>,
    /// `observations x states`.
    tables: Vec<SparseMatrix>,
}

impl ObservationColumns {
    /// End states in which observation `o` is possible after action `a`,
    /// increasing, and its probability in each.
    #[inline]
    pub fn states(&self, a: usize, o: usize) -> (&[u32], &[f64]) {
        self.tables[self.table_of[a] as usize].row(o)
    }
}

/// A partition of the states into classes such that, after the first step,
/// every reachable belief puts all its mass in one class: the part of the
/// state that the observations reveal (the robot's cell in RockSample and
/// Tag), the "fully observed" variable of a mixed-observability model
/// (Ong, Png, Hsu, Lee, "Planning under uncertainty for robotic tasks with
/// mixed observability", IJRR 2010), detected in a flat model.
///
/// It is the finest partition that (1) puts the support of each posterior
/// of `b0` in one class and (2) maps each class, under every action and
/// observation, into one class. Partitions with property (2) are closed
/// under intersection, so the finest one exists; a union-find closure finds
/// it. A model without such structure gets one class of every state.
///
/// # Examples
///
/// ```
/// use pomdp_classic::rocksample::RockSampleParams;
/// use pomdp_solvers::structure::StateClasses;
///
/// // RockSample[4,4]: the rover's cell is observed, the four rocks are
/// // not. One class of 2^4 rock states per cell, and the terminal state.
/// let model = RockSampleParams::new(4, 4).build()?;
/// let classes = StateClasses::detect(&model);
/// assert_eq!(classes.num_classes(), 16 + 1);
/// assert_eq!(classes.largest(), 16);
/// // b0 knows the rover's cell, so it lies in one class.
/// assert!(classes.class_of_belief(&model.start_belief()).is_some());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct StateClasses {
    class_of: Vec<u32>,
    /// Position of each state in its class's member list.
    local: Vec<u32>,
    members: Vec<Vec<u32>>,
}

/// Where a [`StateClasses`] came from
/// ([`StateClasses::declared_or_detected`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ClassOrigin {
    /// The model's declared fully observed state variables.
    Declared,
    /// Detected in the flat model.
    Detected {
        /// Why the declared split was not taken: none declared, or the
        /// invariant it breaks.
        declared_refused: String,
    },
}

/// Union-find over states with path halving.
struct Partition {
    parent: Vec<u32>,
}

impl Partition {
    fn find(&mut self, mut x: u32) -> u32 {
        while self.parent[x as usize] != x {
            let grand = self.parent[self.parent[x as usize] as usize];
            self.parent[x as usize] = grand;
            x = grand;
        }
        x
    }

    /// Merges the classes of `x` and `y`; true if they were apart.
    fn union(&mut self, x: u32, y: u32) -> bool {
        let (rx, ry) = (self.find(x), self.find(y));
        if rx == ry {
            return false;
        }
        self.parent[rx.max(ry) as usize] = rx.min(ry);
        true
    }
}

impl StateClasses {
    /// One class holding every state.
    pub fn single(num_states: usize) -> Self {
        Self {
            class_of: vec![0; num_states],
            local: (0..num_states as u32).collect(),
            members: vec![(0..num_states as u32).collect()],
        }
    }

    /// The partition the model declares: one class per joint value of its
    /// fully observed state variables
    /// ([`pomdp_core::Pomdp::observed_class`]), numbered in the order of
    /// their first states. It must satisfy the invariants above, which
    /// [`pomdp_core::StateFactors::check_split`] checks; the error says why
    /// not, or that the model declares no fully observed variable.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_core::{PomdpBuilder, StateFactors, StateVariable};
    /// use pomdp_solvers::structure::StateClasses;
    ///
    /// // A cell seen exactly, and a coin seen not at all.
    /// let model = PomdpBuilder::new(["l-h", "l-t", "r-h", "r-t"], ["stay"], ["saw-l", "saw-r"])
    ///     .transitions_from(|s, _| [(s, 1.0)])
    ///     .shared_observations_from(|s| [(s / 2, 1.0)])
    ///     .build()?
    ///     .model;
    /// assert!(StateClasses::declared(&model).is_err()); // no factors declared
    /// let var = |name: &str, values: [&str; 2], fully_observed| StateVariable {
    ///     name: name.into(),
    ///     values: values.map(String::from).to_vec(),
    ///     fully_observed,
    /// };
    /// let factors = StateFactors::new(vec![var("cell", ["l", "r"], true), var("coin", ["h", "t"], false)])?;
    /// let model = model.with_state_factors(factors)?;
    /// let declared = StateClasses::declared(&model)?;
    /// assert_eq!(declared, StateClasses::detect(&model));
    /// assert_eq!(declared.members(1), [2, 3]);
    /// # Ok::<(), pomdp_core::Error>(())
    /// ```
    pub fn declared(model: &pomdp_core::Pomdp) -> Result<Self, pomdp_core::Error> {
        let no_split = || {
            pomdp_core::Error::InvalidParameter(pomdp_core::InvalidParameter::new(
                "state factors",
                "the model declares no fully observed state variable",
            ))
        };
        let factors = model
            .state_factors()
            .filter(|f| f.has_observed())
            .ok_or_else(no_split)?;
        factors.check_split(model)?;
        let keys = factors.num_observed_classes();
        Ok(Self::by_key(model.num_states(), keys, |s| {
            factors.observed_class(s) as usize
        }))
    }

    /// The declared partition ([`StateClasses::declared`]) where the model
    /// has one that holds, else the detected one ([`StateClasses::detect`]),
    /// with the reason the declared one was not taken.
    pub fn declared_or_detected(model: &pomdp_core::Pomdp) -> (Self, ClassOrigin) {
        match Self::declared(model) {
            Ok(classes) => (classes, ClassOrigin::Declared),
            Err(e) => (
                Self::detect(model),
                ClassOrigin::Detected {
                    declared_refused: e.to_string(),
                },
            ),
        }
    }

    /// The finest partition described above.
    pub fn detect(model: &pomdp_core::Pomdp) -> Self {
        let n = model.num_states();
        let mut part = Partition {
            parent: (0..n as u32).collect(),
        };
        let mut updater = pomdp_core::BeliefUpdater::new(model);
        let start = model.start_belief();
        for a in 0..model.num_actions() {
            for post in updater.update_all(&start, a).into_iter().flatten() {
                let first = post.belief.indices()[0];
                for &s in &post.belief.indices()[1..] {
                    part.union(first, s);
                }
            }
        }
        const NONE: u32 = u32::MAX;
        let mut rep = vec![NONE; n];
        loop {
            let mut changed = false;
            for a in 0..model.num_actions() {
                let t = model.transition(a);
                let b = model.observation(a);
                for o in 0..model.num_observations() {
                    let column = b.column(o);
                    rep.fill(NONE);
                    for s in 0..n as u32 {
                        let root = part.find(s) as usize;
                        let (cols, _) = t.row(s as usize);
                        for &s2 in cols {
                            if column[s2 as usize] > 0.0 {
                                if rep[root] == NONE {
                                    rep[root] = s2;
                                } else {
                                    changed |= part.union(rep[root], s2);
                                }
                            }
                        }
                    }
                }
            }
            if !changed {
                break;
            }
        }
        Self::by_key(n, n, |s| part.find(s as u32) as usize)
    }

    /// The partition of `n` states by `key(s)` (below `keys`), classes
    /// numbered in the order of their first states.
    fn by_key(n: usize, keys: usize, mut key: impl FnMut(usize) -> usize) -> Self {
        const NONE: u32 = u32::MAX;
        let mut class_of = vec![0u32; n];
        let mut local = vec![0u32; n];
        let mut members: Vec<Vec<u32>> = Vec::new();
        let mut class_of_key = vec![NONE; keys];
        for s in 0..n {
            let k = key(s);
            if class_of_key[k] == NONE {
                class_of_key[k] = members.len() as u32;
                members.push(Vec::new());
            }
            let c = class_of_key[k];
            class_of[s] = c;
            local[s] = members[c as usize].len() as u32;
            members[c as usize].push(s as u32);
        }
        Self {
            class_of,
            local,
            members,
        }
    }

    /// How many classes the partition has: 1 where the model has no
    /// observed part of the state to find.
    pub fn num_classes(&self) -> usize {
        self.members.len()
    }

    /// Number of states partitioned: the model's state count.
    pub fn num_states(&self) -> usize {
        self.class_of.len()
    }

    /// The class of state `s`, below [`StateClasses::num_classes`].
    #[inline]
    pub fn class_of(&self, s: usize) -> usize {
        self.class_of[s] as usize
    }

    /// Position of `s` among its class's members.
    #[inline]
    pub fn local(&self, s: usize) -> usize {
        self.local[s] as usize
    }

    /// States of class `c`, increasing.
    pub fn members(&self, c: usize) -> &[u32] {
        &self.members[c]
    }

    /// Number of states in the largest class (0 when there are no states).
    pub fn largest(&self) -> usize {
        self.members.iter().map(Vec::len).max().unwrap_or(0)
    }

    /// The class that holds all of `belief`'s mass, if one does.
    pub fn class_of_belief(&self, belief: &pomdp_core::Belief) -> Option<usize> {
        let mut it = belief.indices().iter();
        let first = self.class_of[*it.next()? as usize];
        it.all(|&s| self.class_of[s as usize] == first)
            .then_some(first as usize)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pomdp_classic::rocksample::RockSampleParams;

    /// The positive entries `(j, value(j))` for `j` below `n`, in order.
    fn positive(n: usize, value: impl Fn(usize) -> f64) -> Vec<(u32, f64)> {
        (0..n).map(|j| (j as u32, value(j))).filter(|e| e.1 > 0.0).collect()
    }

    fn pairs((indices, values): (&[u32], &[f64])) -> Vec<(u32, f64)> {
        indices.iter().copied().zip(values.iter().copied()).collect()
    }

    #[test]
    fn the_support_holds_every_positive_entry_both_ways_and_one_table_per_distinct_matrix() {
        let model = RockSampleParams::new(3, 2).build().unwrap();
        let support = ObservationSupport::new(&model).unwrap();
        let columns = support.by_observation().unwrap();
        let (ns, no) = (model.num_states(), model.num_observations());
        for a in 0..model.num_actions() {
            let b = model.observation(a);
            for s in 0..ns {
                assert_eq!(pairs(support.by_state(a, s)), positive(no, |o| b.get(s, o)), "{a} {s}");
            }
            for o in 0..no {
                assert_eq!(pairs(columns.states(a, o)), positive(ns, |s| b.get(s, o)), "{a} {o}");
            }
        }
        // Four moves and the sample action see nothing; each check sees
        // its own rock.
        assert_eq!(support.num_tables(), 1 + 2);
    }
}
