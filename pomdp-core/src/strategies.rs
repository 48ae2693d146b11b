//! `proptest` strategies for random models and beliefs, for property tests
//! in any crate of the project (feature `proptest`, as nalgebra exports its
//! own strategies). Rows and beliefs are sparse: weights under 0.3 become
//! zeros, but every row keeps a positive entry.
//!
//! ```
//! use pomdp_core::strategies::{ModelSizes, random_model};
//! use proptest::strategy::{Strategy, ValueTree};
//! use proptest::test_runner::TestRunner;
//!
//! let mut runner = TestRunner::deterministic();
//! let sizes = ModelSizes { states: 2..5, actions: 1..3, observations: 1..3, discount: 0.9 };
//! let model = random_model(sizes).new_tree(&mut runner).unwrap().current();
//! assert!((2..5).contains(&model.num_states()));
//! ```

use std::ops::Range;

use proptest::prelude::*;

use crate::belief::Belief;
use crate::model::{ModelParts, ObservationMatrix, Pomdp};
use crate::sparse::SparseMatrix;

/// The ranges of a random model's sizes, and its discount. The default is
/// 1 to 6 states, 1 to 3 actions, 1 to 4 observations and discount 0.9.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelSizes {
    /// Number of states, drawn from this half-open range; start at 1 or
    /// above.
    pub states: Range<usize>,
    /// Number of actions, drawn from this half-open range; start at 1 or
    /// above.
    pub actions: Range<usize>,
    /// Number of observations, drawn from this half-open range; start at 1
    /// or above.
    pub observations: Range<usize>,
    /// The discount of every model, in (0, 1].
    pub discount: f64,
}

impl Default for ModelSizes {
    fn default() -> Self {
        Self {
            states: 1..7,
            actions: 1..4,
            observations: 1..5,
            discount: 0.9,
        }
    }
}

/// A distribution from raw weights in [0, 1): weights under 0.3 become
/// zeros, so rows and beliefs are sparse, but one entry stays positive (the
/// first becomes 1 when all are under 0.3). The result sums to one; an empty
/// input gives an empty output.
///
/// # Examples
///
/// ```
/// use pomdp_core::strategies::sparse_distribution;
///
/// assert_eq!(sparse_distribution(&[0.1, 0.5, 0.5]), vec![0.0, 0.5, 0.5]);
/// assert_eq!(sparse_distribution(&[0.1, 0.2]), vec![1.0, 0.0]);
/// ```
pub fn sparse_distribution(raw: &[f64]) -> Vec<f64> {
    let mut w: Vec<f64> = raw.iter().map(|&x| if x < 0.3 { 0.0 } else { x }).collect();
    if w.iter().all(|&x| x == 0.0)
        && let Some(first) = w.first_mut()
    {
        *first = 1.0;
    }
    let s: f64 = w.iter().sum();
    w.iter().map(|x| x / s).collect()
}

/// A random valid model with sizes in `sizes`, rewards in [-10, 10),
/// sparse rows and start belief (see [`sparse_distribution`]), and names
/// `s0, s1, ...`, `a0, ...` and `o0, ...`.
pub fn random_model(sizes: ModelSizes) -> impl Strategy<Value = Pomdp> {
    let discount = sizes.discount;
    (sizes.states, sizes.actions, sizes.observations)
        .prop_flat_map(|(ns, na, no)| {
            (
                prop::collection::vec(prop::collection::vec(0.0f64..1.0, ns), na * ns),
                prop::collection::vec(prop::collection::vec(0.0f64..1.0, no), na * ns),
                prop::collection::vec(-10.0f64..10.0, na * ns),
                prop::collection::vec(0.0f64..1.0, ns),
                Just((ns, na, no)),
            )
        })
        .prop_filter_map("a valid model", move |(t, o, r, start, (ns, na, no))| {
            let transitions = (0..na)
                .map(|a| {
                    SparseMatrix::from_rows(
                        ns,
                        (0..ns).map(|s| {
                            sparse_distribution(&t[a * ns + s])
                                .into_iter()
                                .enumerate()
                                .map(|(j, p)| (j as u32, p))
                                .collect::<Vec<_>>()
                        }),
                    )
                })
                .collect::<Result<Vec<_>, _>>()
                .ok()?;
            let observation_probs = (0..na)
                .map(|a| {
                    let rows: Vec<Vec<f64>> = (0..ns).map(|s| sparse_distribution(&o[a * ns + s])).collect();
                    ObservationMatrix::from_rows(&rows)
                })
                .collect::<Result<Vec<_>, _>>()
                .ok()?;
            Pomdp::new(ModelParts {
                states: (0..ns).map(|i| format!("s{i}")).collect(),
                actions: (0..na).map(|i| format!("a{i}")).collect(),
                observations: (0..no).map(|i| format!("o{i}")).collect(),
                discount,
                start: sparse_distribution(&start),
                transitions,
                observation_probs,
                rewards: (0..na).map(|a| r[a * ns..(a + 1) * ns].to_vec()).collect(),
            })
            .ok()
        })
}

/// A random sparse belief over `states` states (over one state when
/// `states` is 0).
pub fn random_belief(states: usize) -> impl Strategy<Value = Belief> {
    prop::collection::vec(0.0f64..1.0, states.max(1))
        .prop_filter_map("a belief", |raw| Belief::from_dense(&sparse_distribution(&raw)).ok())
}
