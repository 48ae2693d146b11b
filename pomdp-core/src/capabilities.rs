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
    fn num_states(&self) -> usize;
    fn num_actions(&self) -> usize;
    fn num_observations(&self) -> usize;
    fn discount(&self) -> f64;
}

/// Expected immediate rewards `R(s, a)`.
pub trait Rewards: Sizes {
    /// `R(., a)` as a vector over states.
    fn reward_column(&self, action: usize) -> &[f64];
}

/// Transition matrices `Q(a)`.
pub trait Transitions: Sizes {
    fn transition(&self, action: usize) -> &SparseMatrix;
}

/// Observation matrices `B(a)[s', o]`.
pub trait Observations: Sizes {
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
