//! Random POMDPs for scaling studies: seeded, with the sizes and the
//! sparsity as parameters.
//!
//! Each transition row `T(s, a, .)` has `successors` end states drawn
//! uniformly without replacement, with probabilities from a flat Dirichlet
//! (normalised exponential draws). Each observation row `O(a, s', .)` has
//! `observations_per_state` observations, drawn the same way. Rewards are
//! uniform in [-1, 1]; the start belief is uniform. Equal parameters give
//! equal models.

use pomdp_core::{ModelParts, ObservationMatrix, Pomdp, SparseMatrix};
use rand::seq::index::sample;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use pomdp_core::{Check, checked};

use crate::{Error, check_discount};
use pomdp_core::InvalidParameter;

/// The most states, actions or observations: each has a name, kept with
/// an index (about 100 bytes each).
pub const MAX_NAMES: usize = 1_000_000;

/// The most transition entries, `states x actions x successors` (12 bytes
/// each stored, 16 more while a matrix is built).
pub const MAX_TRANSITION_ENTRIES: usize = 20_000_000;

/// The most observation cells, `states x actions x observations`: the
/// observation matrices are dense (8 bytes a cell, twice while built).
pub const MAX_OBSERVATION_CELLS: usize = 50_000_000;

/// The most rewards, `states x actions` (8 bytes each, twice while built).
pub const MAX_REWARDS: usize = 10_000_000;

/// Parameters of a random model. The defaults: 100 states, 4 actions,
/// 10 observations, 5 successors, 3 observations per state, discount 0.95,
/// seed 0. The sizes are bounded so that a model fits in about 2 GB:
/// [`MAX_NAMES`], [`MAX_TRANSITION_ENTRIES`], [`MAX_OBSERVATION_CELLS`]
/// and [`MAX_REWARDS`].
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
pub struct RandomParams {
    /// Number of states, 1 to 1 000 000; `states x actions` (the rewards)
    /// at most 10 000 000.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = RandomParams::default().states))]
    pub states: usize,
    /// Number of actions, 1 to 1 000 000.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = RandomParams::default().actions))]
    pub actions: usize,
    /// Number of observations, 1 to 1 000 000; `states x actions x
    /// observations` at most 50 000 000 (the observation matrices are
    /// dense).
    #[cfg_attr(feature = "cli", arg(long, default_value_t = RandomParams::default().observations))]
    pub observations: usize,
    /// End states per `(s, a)`, each row's support: 1 to `states`; `states
    /// x actions x successors` (the transition entries) at most
    /// 20 000 000.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = RandomParams::default().successors))]
    pub successors: usize,
    /// Observations possible per `(a, s')`, each row's support: 1 to
    /// `observations`.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = RandomParams::default().observations_per_state))]
    pub observations_per_state: usize,
    /// Discount, in (0, 1].
    #[cfg_attr(feature = "cli", arg(long, default_value_t = RandomParams::default().discount))]
    pub discount: f64,
    /// Seed of the random draws.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = RandomParams::default().seed))]
    pub seed: u64,
}

impl Default for RandomParams {
    fn default() -> Self {
        Self {
            states: 100,
            actions: 4,
            observations: 10,
            successors: 5,
            observations_per_state: 3,
            discount: 0.95,
            seed: 0,
        }
    }
}

/// Probabilities from a flat Dirichlet: exponential draws, normalised.
fn simplex(rng: &mut ChaCha8Rng, n: usize) -> Vec<f64> {
    let draws: Vec<f64> = (0..n).map(|_| -(1.0 - rng.random::<f64>()).ln()).collect();
    let total: f64 = draws.iter().sum();
    draws.iter().map(|d| d / total).collect()
}

checked! {
    /// Checked [`RandomParams`], ready to build.
    #[derive(Debug, Clone, PartialEq)]
    pub struct RandomModel(RandomParams);
}

impl Check for RandomParams {
    type Checked = RandomModel;
    type Error = Error;

    fn check(self) -> Result<RandomModel, Error> {
        self.validate()?;
        check_discount(self.discount)?;
        Ok(RandomModel::from_checked(self))
    }
}

impl RandomParams {
    /// Checks the parameters and builds the model: `check()?.build()`.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_classic::random::RandomParams;
    ///
    /// let params = RandomParams { states: 20, successors: 3, ..RandomParams::default() };
    /// let model = params.build()?;
    /// assert_eq!((model.num_states(), model.num_actions(), model.num_observations()), (20, 4, 10));
    /// assert!((0..20).all(|s| model.transition(0).row(s).0.len() == 3));
    /// // Equal parameters, equal models.
    /// assert_eq!(params.build()?, model);
    /// # Ok::<(), pomdp_classic::Error>(())
    /// ```
    pub fn build(&self) -> Result<Pomdp, Error> {
        self.clone().check()?.build()
    }

    fn validate(&self) -> Result<(), Error> {
        let bad =
            |name: &'static str, message: String| Err(Error::InvalidParameter(InvalidParameter { name, message }));
        for (name, v) in [
            ("states", self.states),
            ("actions", self.actions),
            ("observations", self.observations),
            ("successors", self.successors),
            ("observations_per_state", self.observations_per_state),
        ] {
            if v == 0 {
                return bad(name, "must be at least 1".into());
            }
        }
        if self.successors > self.states {
            return bad(
                "successors",
                format!("{} exceeds the {} states", self.successors, self.states),
            );
        }
        if self.observations_per_state > self.observations {
            return bad(
                "observations_per_state",
                format!(
                    "{} exceeds the {} observations",
                    self.observations_per_state, self.observations
                ),
            );
        }
        for (name, v) in [
            ("states", self.states),
            ("actions", self.actions),
            ("observations", self.observations),
        ] {
            if v > MAX_NAMES {
                return bad(name, format!("{v} is more than the limit of {MAX_NAMES}"));
            }
        }
        // Every structure the model keeps, with checked products.
        let (s, a) = (self.states, self.actions);
        for (name, what, factor, limit) in [
            ("actions", "rewards", None, MAX_REWARDS),
            (
                "successors",
                "transition entries",
                Some(self.successors),
                MAX_TRANSITION_ENTRIES,
            ),
            (
                "observations",
                "observation cells",
                Some(self.observations),
                MAX_OBSERVATION_CELLS,
            ),
        ] {
            let size = s
                .checked_mul(a)
                .and_then(|sa| factor.map_or(Some(sa), |f| sa.checked_mul(f)));
            if size.is_none_or(|n| n > limit) {
                let factors = match factor {
                    None => format!("states x actions = {s} x {a}"),
                    Some(f) => format!("states x actions x {name} = {s} x {a} x {f}"),
                };
                return bad(name, format!("{factors} {what} is more than the limit of {limit}"));
            }
        }
        Ok(())
    }
}

impl RandomModel {
    /// Builds the model, with states named `s0, s1, ...`, actions `a0, ...`
    /// and observations `o0, ...`.
    pub fn build(&self) -> Result<Pomdp, Error> {
        let (ns, na, no) = (self.states, self.actions, self.observations);
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let mut transitions = Vec::with_capacity(na);
        for _ in 0..na {
            let rows: Vec<Vec<(u32, f64)>> = (0..ns)
                .map(|_| {
                    let mut to: Vec<usize> = sample(&mut rng, ns, self.successors).into_vec();
                    to.sort_unstable();
                    let p = simplex(&mut rng, to.len());
                    to.iter().zip(p).map(|(&s, p)| (s as u32, p)).collect()
                })
                .collect();
            transitions.push(SparseMatrix::from_rows(ns, rows)?);
        }
        let mut observation_probs = Vec::with_capacity(na);
        for _ in 0..na {
            let mut dense = vec![vec![0.0; no]; ns];
            for row in dense.iter_mut() {
                let seen = sample(&mut rng, no, self.observations_per_state).into_vec();
                for (o, p) in seen.into_iter().zip(simplex(&mut rng, self.observations_per_state)) {
                    row[o] = p;
                }
            }
            observation_probs.push(ObservationMatrix::from_rows(&dense)?);
        }
        let rewards = (0..na)
            .map(|_| (0..ns).map(|_| rng.random_range(-1.0..=1.0)).collect())
            .collect();
        Ok(Pomdp::new(ModelParts {
            states: (0..ns).map(|s| format!("s{s}")).collect(),
            actions: (0..na).map(|a| format!("a{a}")).collect(),
            observations: (0..no).map(|o| format!("o{o}")).collect(),
            discount: self.discount,
            start: vec![1.0 / ns as f64; ns],
            transitions,
            observation_probs,
            rewards,
        })?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_sparsity_and_seeds() {
        let p = RandomParams {
            states: 50,
            actions: 3,
            observations: 7,
            successors: 4,
            observations_per_state: 2,
            ..RandomParams::default()
        };
        let m = p.build().unwrap();
        assert_eq!((m.num_states(), m.num_actions(), m.num_observations()), (50, 3, 7));
        for a in 0..3 {
            for s in 0..50 {
                assert_eq!(m.transition(a).row(s).0.len(), 4);
                let support = (0..7).filter(|&o| m.observation(a).get(s, o) > 0.0).count();
                assert_eq!(support, 2);
                assert!((-1.0..=1.0).contains(&m.reward(s, a)));
            }
        }
        let again = p.build().unwrap();
        assert_eq!(pomdp_core::write_pomdp(&m), pomdp_core::write_pomdp(&again));
        let other = RandomParams { seed: 1, ..p.clone() }.build().unwrap();
        assert_ne!(pomdp_core::write_pomdp(&m), pomdp_core::write_pomdp(&other));
    }

    #[test]
    fn every_structure_is_bounded_before_anything_is_built() {
        let error = |p: RandomParams| match p.build() {
            Err(Error::InvalidParameter(InvalidParameter { name, message })) => (name, message),
            other => panic!("{other:?}"),
        };
        // Ten million states pass the observation bound (5e7 cells) but
        // would need gigabytes of transitions, names and rewards.
        let big = RandomParams {
            states: 10_000_000,
            actions: 1,
            observations: 5,
            ..RandomParams::default()
        };
        assert_eq!(
            error(big.clone()),
            ("states", "10000000 is more than the limit of 1000000".to_string())
        );
        let many = |states, actions, observations, successors| RandomParams {
            states,
            actions,
            observations,
            successors,
            observations_per_state: 1,
            ..big.clone()
        };
        assert_eq!(
            error(many(1_000_000, 11, 1, 1)),
            (
                "actions",
                "states x actions = 1000000 x 11 rewards is more than the limit of 10000000".to_string()
            )
        );
        assert_eq!(
            error(many(1_000_000, 5, 1, 5)),
            (
                "successors",
                "states x actions x successors = 1000000 x 5 x 5 transition entries is more than the limit of 20000000"
                    .to_string()
            )
        );
        assert_eq!(
            error(many(100_000, 10, 51, 1)),
            (
                "observations",
                "states x actions x observations = 100000 x 10 x 51 observation cells is more than the limit of 50000000"
                    .to_string()
            )
        );
        assert_eq!(error(many(1_000_000, 1_000_000, 1_000_000, 1_000_000)).0, "actions");
        // The largest sizes within every bound are accepted by the check.
        many(1_000_000, 10, 5, 2).check().unwrap();
    }

    #[test]
    fn impossible_sparsity_is_an_error() {
        let p = RandomParams {
            successors: 200,
            ..RandomParams::default()
        };
        assert!(matches!(
            p.build(),
            Err(Error::InvalidParameter(InvalidParameter { name: "successors", .. }))
        ));
        let p = RandomParams {
            observations: 0,
            ..RandomParams::default()
        };
        assert!(p.build().is_err());
    }
}
