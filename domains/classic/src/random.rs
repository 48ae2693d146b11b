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

/// Parameters of a random model. The defaults: 100 states, 4 actions,
/// 10 observations, 5 successors, 3 observations per state, discount 0.95,
/// seed 0.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
pub struct RandomParams {
    /// Number of states, at least 1.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = RandomParams::default().states))]
    pub states: usize,
    /// Number of actions, at least 1.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = RandomParams::default().actions))]
    pub actions: usize,
    /// Number of observations, at least 1. `states x observations x
    /// actions` may be at most 50 000 000 (the observation matrices are
    /// dense).
    #[cfg_attr(feature = "cli", arg(long, default_value_t = RandomParams::default().observations))]
    pub observations: usize,
    /// End states per `(s, a)`, each row's support: 1 to `states`.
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
        // The observation matrices are dense: states x observations each;
        // 5e7 cells are 400 MB.
        let cells = self.states as u64 * self.observations as u64 * self.actions as u64;
        if cells > 50_000_000 {
            return bad("states", format!("{cells} observation cells is too many"));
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
