//! Small capability traits, so that an algorithm asks only for the parts of
//! a model it needs: the greedy rule needs rewards, QMDP needs rewards and
//! transitions, the informed bounds also need observations.
//!
//! [`Pomdp`] implements them all; a domain may implement them for a model
//! held in another form.

use crate::model::{ObservationMatrix, Pomdp};
use crate::sparse::SparseMatrix;

/// Sizes and discount.
pub trait Sizes {
    /// Number of states, |S|.
    fn num_states(&self) -> usize;
    /// Number of actions, |A|.
    fn num_actions(&self) -> usize;
    /// Number of observations, |O|.
    fn num_observations(&self) -> usize;
    /// The discount factor, in (0, 1].
    fn discount(&self) -> f64;
}

/// Expected immediate rewards `R(s, a)`.
pub trait Rewards: Sizes {
    /// `R(., a)` as a vector over states, of length |S|.
    fn reward_column(&self, action: usize) -> &[f64];
}

/// Transition matrices `Q(a)`.
pub trait Transitions: Sizes {
    /// `Q(a)`, the |S| x |S| row-stochastic matrix with
    /// `Q(a)[s, s'] = Pr(s' | s, a)`.
    fn transition(&self, action: usize) -> &SparseMatrix;
}

/// Observation matrices `B(a)[s', o]`.
pub trait Observations: Sizes {
    /// `B(a)`, the |S| x |O| matrix with `B(a)[s', o] = Pr(o | s', a)`.
    fn observation(&self, action: usize) -> &ObservationMatrix;
}

impl Sizes for Pomdp {
    fn num_states(&self) -> usize {
        Pomdp::num_states(self)
    }
    fn num_actions(&self) -> usize {
        Pomdp::num_actions(self)
    }
    fn num_observations(&self) -> usize {
        Pomdp::num_observations(self)
    }
    fn discount(&self) -> f64 {
        Pomdp::discount(self)
    }
}

impl Rewards for Pomdp {
    fn reward_column(&self, action: usize) -> &[f64] {
        Pomdp::reward_column(self, action)
    }
}

impl Transitions for Pomdp {
    fn transition(&self, action: usize) -> &SparseMatrix {
        Pomdp::transition(self, action)
    }
}

impl Observations for Pomdp {
    fn observation(&self, action: usize) -> &ObservationMatrix {
        Pomdp::observation(self, action)
    }
}
