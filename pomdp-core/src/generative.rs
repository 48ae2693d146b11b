//! Generative models: a POMDP given by a simulator rather than by its
//! matrices.
//!
//! A [`GenerativePomdp`] draws a start state, and from a state and an
//! action draws the next state, the observation and the reward. That is all
//! the online planners (POMCP, DESPOT) and the particle filter
//! ([`crate::particle`]) need, so a domain whose state is continuous, or too
//! large to enumerate, plans without an explicit model. Observations and
//! actions stay discrete indices: planners branch on them.
//!
//! Every explicit [`Pomdp`] is a generative model whose states are their
//! indices, so the same planners, simulators and evaluations run on both.
//!
//! # Examples
//!
//! A walk on the integers that observes its parity, with no model matrix:
//!
//! ```
//! use pomdp_core::{GenerativePomdp, RngCore, Step};
//! use rand::Rng;
//!
//! struct Walk;
//!
//! impl GenerativePomdp for Walk {
//!     type State = i64;
//!     fn num_actions(&self) -> usize { 2 } // left, right
//!     fn discount(&self) -> f64 { 0.9 }
//!     fn initial_state(&self, _rng: &mut dyn RngCore) -> i64 { 0 }
//!     fn step(&self, s: &i64, a: usize, rng: &mut dyn RngCore) -> Step<i64> {
//!         // The intended move succeeds with probability 0.8, else the walker stays.
//!         let moved = rng.random::<f64>() < 0.8;
//!         let next = if moved { s + if a == 0 { -1 } else { 1 } } else { *s };
//!         Step { next_state: next, observation: next.rem_euclid(2) as usize, reward: -(next.abs() as f64) }
//!     }
//!     fn is_terminal(&self, s: &i64) -> bool { s.abs() >= 10 }
//! }
//!
//! let mut rng = pomdp_core::seeded::stream(1, 0, 0);
//! let step = Walk.step(&Walk.initial_state(&mut rng), 1, &mut rng);
//! assert!(step.next_state == 0 || step.next_state == 1);
//! assert_eq!(step.observation, step.next_state as usize % 2);
//! ```

use rand::{Rng, RngCore};

use crate::model::Pomdp;

/// One simulated step: where the action led, what was observed, and what
/// it earned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step<S = usize> {
    /// The end state `s'`.
    pub next_state: S,
    /// The observation made in the end state, an index (below
    /// [`Pomdp::num_observations`] for an explicit model).
    pub observation: usize,
    /// The step's reward. For an explicit model, `R(s, a)`, the expected
    /// immediate reward of the start state and action.
    pub reward: f64,
}

/// A POMDP given by a simulator: a start-state sampler, a step function and
/// terminal states, and where the domain has one, the observation
/// likelihood that weights particles.
///
/// `Sync`, so that evaluations share one model across threads. Every random
/// choice draws from the `rng` passed in, so a seeded stream gives the same
/// trajectory every time; the planners rely on that to replay scenarios
/// (DESPOT) and to be independent of the thread count.
pub trait GenerativePomdp: Sync {
    /// The state type: an index for an explicit model, anything clonable
    /// for a generative domain (a position in the plane, a tuple).
    type State: Clone + Send + Sync;

    /// Number of actions; actions are the indices below it.
    fn num_actions(&self) -> usize;

    /// The discount factor, in (0, 1].
    fn discount(&self) -> f64;

    /// A state drawn from the start distribution.
    fn initial_state(&self, rng: &mut dyn RngCore) -> Self::State;

    /// `n` states to start a particle filter with: by default `n`
    /// independent draws of [`GenerativePomdp::initial_state`]. A domain
    /// that knows its start distribution can draw with less variance; the
    /// explicit [`Pomdp`] samples it systematically, so that a state of
    /// probability `p` gets `floor(n p)` or `ceil(n p)` particles and none
    /// of weight at least `1 / n` is missed.
    fn initial_states(&self, n: usize, rng: &mut dyn RngCore) -> Vec<Self::State> {
        (0..n).map(|_| self.initial_state(rng)).collect()
    }

    /// Takes `action` (below [`GenerativePomdp::num_actions`]) in `state`:
    /// draws the end state, the observation and the reward.
    fn step(&self, state: &Self::State, action: usize, rng: &mut dyn RngCore) -> Step<Self::State>;

    /// True when `state` ends an episode: no step is taken from it. None
    /// is terminal unless the domain says so.
    fn is_terminal(&self, _state: &Self::State) -> bool {
        false
    }

    /// `Pr(o | s', a)`, the probability (or, for a continuous observation
    /// discretised into bins, the bin's probability) of `observation` in
    /// `next_state` after `action`, where the domain can compute it.
    ///
    /// A particle filter weights particles by it; without it
    /// (`None`, the default) the filter keeps only the particles whose
    /// simulated observation equals the real one, as POMCP's rejection
    /// update does, which depletes faster when observations are many.
    fn observation_likelihood(&self, _action: usize, _next_state: &Self::State, _observation: usize) -> Option<f64> {
        None
    }

    /// The lowest and highest reward a step can earn, where known. Planners
    /// use it to scale exploration (POMCP's UCB constant) and for default
    /// value bounds; `None` (the default) leaves them to their settings.
    fn reward_range(&self) -> Option<(f64, f64)> {
        None
    }
}

/// Draws an index from weights that sum to `total`. Rows that sum to one
/// only within tolerance are handled by scaling the draw by their sum.
pub(crate) fn sample_index(weights: impl Iterator<Item = (usize, f64)>, total: f64, rng: &mut dyn RngCore) -> usize {
    let mut u = rng.random::<f64>() * total;
    let mut last = 0;
    for (i, w) in weights {
        if w > 0.0 {
            last = i;
            if u < w {
                return i;
            }
            u -= w;
        }
    }
    last
}

/// An explicit model as a simulator: states are indices, the end state is
/// drawn from `Q(a)[s, .]`, the observation from `B(a)[s', .]`, the reward
/// is `R(s, a)`, terminal states are [`Pomdp::is_terminal`]'s and the
/// likelihood is `B(a)[s', o]`.
impl GenerativePomdp for Pomdp {
    type State = usize;

    fn num_actions(&self) -> usize {
        Pomdp::num_actions(self)
    }

    fn discount(&self) -> f64 {
        Pomdp::discount(self)
    }

    fn initial_state(&self, rng: &mut dyn RngCore) -> usize {
        let start = self.start();
        let total = start.iter().sum();
        sample_index(start.iter().copied().enumerate(), total, rng)
    }

    fn initial_states(&self, n: usize, rng: &mut dyn RngCore) -> Vec<usize> {
        let (states, weights): (Vec<usize>, Vec<f64>) = self
            .start()
            .iter()
            .copied()
            .enumerate()
            .filter(|&(_, p)| p > 0.0)
            .unzip();
        crate::particle::systematic_resample(&states, &weights, n, rng)
    }

    fn step(&self, state: &usize, action: usize, rng: &mut dyn RngCore) -> Step {
        // A row with one outcome (deterministic moves, an observation that
        // is certain) takes no draw: simulators spend most of their steps
        // on such rows.
        let (cols, vals) = self.transition(action).row(*state);
        let next_state = match cols {
            [only] => *only as usize,
            _ => sample_index(
                cols.iter().map(|&c| c as usize).zip(vals.iter().copied()),
                vals.iter().sum(),
                rng,
            ),
        };
        let b = self.observation(action);
        let no = self.num_observations();
        let (mut total, mut outcomes, mut last) = (0.0, 0, 0);
        for o in 0..no {
            let p = b.get(next_state, o);
            if p > 0.0 {
                (total, outcomes, last) = (total + p, outcomes + 1, o);
            }
        }
        let observation = if outcomes == 1 {
            last
        } else {
            sample_index((0..no).map(|o| (o, b.get(next_state, o))), total, rng)
        };
        Step {
            next_state,
            observation,
            reward: self.reward(*state, action),
        }
    }

    fn is_terminal(&self, state: &usize) -> bool {
        Pomdp::is_terminal(self, *state)
    }

    fn observation_likelihood(&self, action: usize, next_state: &usize, observation: usize) -> Option<f64> {
        Some(self.observation(action).get(*next_state, observation))
    }

    fn reward_range(&self) -> Option<(f64, f64)> {
        // Only the rewards: `summary` would also compare every observation
        // matrix, and planners ask for this once per agent.
        let (lo, hi) = (0..Pomdp::num_actions(self))
            .flat_map(|a| self.reward_column(a).iter().copied())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), r| (lo.min(r), hi.max(r)));
        Some((lo, hi))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::tests::tiger;

    #[test]
    fn an_explicit_models_start_particles_are_systematic_draws() {
        let m = tiger();
        let mut rng = crate::seeded::stream(5, 0, 0);
        // Tiger starts at (1/2, 1/2): 101 draws give 50 or 51 of each.
        let states = m.initial_states(101, &mut rng);
        let left = states.iter().filter(|&&s| s == 0).count();
        assert_eq!(states.len(), 101);
        assert!(left == 50 || left == 51, "{left}");
    }

    #[test]
    fn an_explicit_models_reward_range_is_its_lowest_and_highest_reward() {
        // Tiger: -100 for the tiger's door, 10 for the other, -1 to listen.
        assert_eq!(GenerativePomdp::reward_range(&tiger()), Some((-100.0, 10.0)));
    }
}
