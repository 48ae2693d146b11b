//! Policies represented by alpha vectors: acting on the best vector at the
//! belief ([`AlphaVectorPolicy`]), or by a one-step lookahead on their value
//! ([`LookaheadPolicy`]).

use pomdp_core::{Belief, BeliefUpdater, Policy, Pomdp};
use rand::RngCore;
use serde::{Deserialize, Serialize};

use crate::alpha::AlphaSet;
use crate::error::{Error, Result};

/// What the value `max_k b . alpha_k` of a policy's vectors means.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum BoundKind {
    /// A lower bound on the optimal value (and the value of the policy the
    /// vectors describe): PBVI, Perseus, HSVI, blind policies, and the
    /// vectors of `.alpha` and `.policy` files.
    Lower,
    /// An upper bound on the optimal value: QMDP, FIB.
    Upper,
    /// Neither: the greedy rule's immediate rewards.
    None,
}

/// Acts by `argmax_k b . alpha_k` and takes the action of the best vector.
///
/// # Examples
///
/// ```
/// use pomdp_core::{Belief, Policy};
/// use pomdp_solvers::{AlphaSet, AlphaVectorPolicy, BoundKind};
///
/// // Tiger's one-step rewards: listen (0), open the left (1) or the right
/// // door (2), with the tiger behind the left (state 0) or the right one.
/// let alphas = AlphaSet::from_vectors(2, [(0, vec![-1.0, -1.0]), (1, vec![-100.0, 10.0]), (2, vec![10.0, -100.0])])?;
/// let policy = AlphaVectorPolicy::new("one step", BoundKind::Lower, alphas);
/// let uniform = Belief::from_dense(&[0.5, 0.5])?;
/// // Listening (-1) beats opening a door (-45) when unsure...
/// assert_eq!(policy.best_action(&uniform), 0);
/// assert_eq!(policy.value(&uniform), Some(-1.0));
/// // ...but not when the tiger is surely on the left: 0.95 * 10 - 0.05 * 100.
/// assert_eq!(policy.best_action(&Belief::from_dense(&[0.95, 0.05])?), 2);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AlphaVectorPolicy {
    /// Name of the solver that made it (`file` for a policy read from an
    /// `.alpha` or `.policy` file).
    pub solver: String,
    /// What the vectors' value `max_k b . alpha_k` bounds; only a lower
    /// bound is reported as the policy's value ([`Policy::value`]).
    pub bound: BoundKind,
    /// The vectors, each tagged with the action its plan starts with.
    pub alphas: AlphaSet,
}

impl AlphaVectorPolicy {
    /// A policy from the name of the solver that made it, what its vectors
    /// bound, and the vectors.
    pub fn new(solver: impl Into<String>, bound: BoundKind, alphas: AlphaSet) -> Self {
        Self {
            solver: solver.into(),
            bound,
            alphas,
        }
    }

    /// The action of the best vector at `belief` (action 0 for an empty set).
    pub fn best_action(&self, belief: &Belief) -> usize {
        self.alphas.best(belief).map_or(0, |(k, _)| self.alphas.action(k))
    }

    /// `max_k b . alpha_k`.
    pub fn vector_value(&self, belief: &Belief) -> f64 {
        self.alphas.value(belief)
    }

    /// Checks that the vectors fit a model: one entry per state and actions
    /// the model has.
    pub fn check_fits(&self, model: &Pomdp) -> Result<()> {
        if self.alphas.num_states() != model.num_states() {
            return Err(Error::PolicyMismatch(format!(
                "vectors have {} entries, the model has {} states",
                self.alphas.num_states(),
                model.num_states()
            )));
        }
        if let Some((k, (a, _))) = self
            .alphas
            .iter()
            .enumerate()
            .find(|(_, (a, _))| *a >= model.num_actions())
        {
            return Err(Error::PolicyMismatch(format!(
                "vector {k} has action {a}, the model has {} actions",
                model.num_actions()
            )));
        }
        if self.alphas.is_empty() {
            return Err(Error::PolicyMismatch("the policy has no vectors".into()));
        }
        Ok(())
    }
}

impl Policy for AlphaVectorPolicy {
    fn action(&self, belief: &Belief, _rng: &mut dyn RngCore) -> usize {
        self.best_action(belief)
    }

    /// The vectors' value where it is a lower bound, so that an evaluation
    /// can be checked against it; `None` otherwise.
    fn value(&self, belief: &Belief) -> Option<f64> {
        (self.bound == BoundKind::Lower).then(|| self.vector_value(belief))
    }

    fn name(&self) -> String {
        self.solver.clone()
    }
}

/// One-step lookahead on a value function:
/// `argmax_a R(b, a) + gamma sum_o Pr(o | b, a) V(tau(b, a, o))`.
pub struct LookaheadPolicy<'m> {
    model: &'m Pomdp,
    values: AlphaVectorPolicy,
}

impl<'m> LookaheadPolicy<'m> {
    /// The lookahead over the value of `values` on `model`; an error
    /// ([`Error::PolicyMismatch`]) if the vectors do not fit the model (see
    /// [`AlphaVectorPolicy::check_fits`]).
    pub fn new(model: &'m Pomdp, values: AlphaVectorPolicy) -> Result<Self> {
        values.check_fits(model)?;
        Ok(Self { model, values })
    }

    /// The lookahead value of each action at `belief`.
    pub fn action_values(&self, belief: &Belief) -> Vec<f64> {
        let m = self.model;
        // One updater per call: lookahead already costs |A||O| value
        // evaluations, so the O(|S|) scratch does not dominate.
        let mut updater = BeliefUpdater::new(m);
        (0..m.num_actions())
            .map(|a| {
                let future: f64 = updater
                    .update_all(belief, a)
                    .into_iter()
                    .flatten()
                    .map(|u| u.probability * self.values.vector_value(&u.belief))
                    .sum();
                belief.dot(m.reward_column(a)) + m.discount() * future
            })
            .collect()
    }
}

impl Policy for LookaheadPolicy<'_> {
    fn action(&self, belief: &Belief, _rng: &mut dyn RngCore) -> usize {
        let q = self.action_values(belief);
        (0..q.len()).fold(0, |best, a| if q[a] > q[best] { a } else { best })
    }

    fn value(&self, belief: &Belief) -> Option<f64> {
        (self.values.bound == BoundKind::Lower)
            .then(|| self.action_values(belief).into_iter().fold(f64::NEG_INFINITY, f64::max))
    }

    fn name(&self) -> String {
        format!("{}+lookahead", self.values.solver)
    }
}
