//! Domain knowledge for online search: which actions are worth trying at
//! a history.
//!
//! Silver and Veness ("Monte-Carlo Planning in Large POMDPs", NIPS 2010,
//! section 5) give POMCP two kinds of knowledge: the *legal* actions at a
//! history, the only ones the search tries, and the *preferred* actions,
//! which start with a few visits of a good value and which rollouts choose
//! among. An [`ActionKnowledge`] supplies both from a summary of the
//! history ([`ActionKnowledge::Summary`]), which the planner starts from
//! its belief at the root and advances along each simulated action and
//! observation, together with the simulated state.
//!
//! Knowledge must depend only on what the agent could know: the summary,
//! and those parts of the state that every state consistent with the
//! history shares (a robot's known position, say). Reading the rest of the
//! state (a rock's hidden value) would let the search see through the
//! observations.
//!
//! # Examples
//!
//! A corridor of cells `0..10` where moving left of cell 0 is pointless:
//! the knowledge forbids it there, and prefers moving right everywhere.
//!
//! ```
//! use pomdp_core::knowledge::{ActionKnowledge, ActionSets};
//! use pomdp_core::{GenerativePomdp, RngCore, Step};
//!
//! struct Corridor;
//! impl GenerativePomdp for Corridor {
//!     type State = u32;
//!     fn num_actions(&self) -> usize { 2 } // left, right
//!     fn discount(&self) -> f64 { 0.9 }
//!     fn initial_state(&self, _rng: &mut dyn RngCore) -> u32 { 0 }
//!     fn step(&self, s: &u32, a: usize, _rng: &mut dyn RngCore) -> Step<u32> {
//!         let next = if a == 0 { s.saturating_sub(1) } else { (s + 1).min(9) };
//!         Step { next_state: next, observation: 0, reward: f64::from(next) }
//!     }
//! }
//!
//! struct GoRight;
//! impl ActionKnowledge<Corridor> for GoRight {
//!     type Summary = ();
//!     fn root(&self, _model: &Corridor, _draw: &mut dyn FnMut() -> u32) {}
//!     fn advance(&self, _model: &Corridor, _summary: &mut (), _action: usize, _observation: usize) {}
//!     fn actions(&self, _model: &Corridor, _summary: &(), state: &u32, sets: &mut ActionSets) {
//!         // The position is observable: every state of the history shares it.
//!         if *state > 0 {
//!             sets.legal.push(0);
//!         }
//!         sets.legal.push(1);
//!         sets.preferred.push(1);
//!     }
//! }
//!
//! let mut sets = ActionSets::default();
//! GoRight.actions(&Corridor, &(), &0, &mut sets);
//! assert_eq!((sets.legal.as_slice(), sets.preferred.as_slice()), (&[1][..], &[1][..]));
//! ```

use crate::generative::GenerativePomdp;

/// The actions knowledge allows and prefers at one history, filled in by
/// [`ActionKnowledge::actions`]. An empty `legal` set allows every action;
/// an empty `preferred` set prefers none. Planners ignore indices outside
/// the model's actions.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ActionSets {
    /// The actions the search may try; empty for all of them.
    pub legal: Vec<usize>,
    /// The actions that start with prior visits and that rollouts choose
    /// among; they should be legal.
    pub preferred: Vec<usize>,
}

impl ActionSets {
    /// Empties both sets, keeping their storage.
    pub fn clear(&mut self) {
        self.legal.clear();
        self.preferred.clear();
    }
}

/// Knowledge of the actions worth trying, for a search over histories of
/// model `M` (see the module docs).
pub trait ActionKnowledge<M: GenerativePomdp + ?Sized>: Sync {
    /// What the knowledge keeps of a history: counts of observations, a
    /// position, or `()`.
    type Summary: Clone + Send;

    /// A short name for reports, such as `rocksample`; `None` for no
    /// knowledge. By default `knowledge`.
    fn name(&self) -> Option<String> {
        Some("knowledge".into())
    }

    /// The summary at the planner's root, from the states `draw` returns,
    /// each drawn from the current belief; it may draw none.
    fn root(&self, model: &M, draw: &mut dyn FnMut() -> M::State) -> Self::Summary;

    /// Advances `summary` past `action` and the `observation` it gave.
    fn advance(&self, model: &M, summary: &mut Self::Summary, action: usize, observation: usize);

    /// Fills `sets` (empty on entry) with the legal and preferred actions
    /// at the history `summary` stands for, where `state` is a state
    /// consistent with it.
    fn actions(&self, model: &M, summary: &Self::Summary, state: &M::State, sets: &mut ActionSets);
}

/// No knowledge: every action legal, none preferred. A planner given it
/// searches as without knowledge, and draws nothing for it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct NoKnowledge;

impl<M: GenerativePomdp + ?Sized> ActionKnowledge<M> for NoKnowledge {
    type Summary = ();

    fn name(&self) -> Option<String> {
        None
    }

    fn root(&self, _model: &M, _draw: &mut dyn FnMut() -> M::State) {}

    fn advance(&self, _model: &M, _summary: &mut (), _action: usize, _observation: usize) {}

    fn actions(&self, _model: &M, _summary: &(), _state: &M::State, _sets: &mut ActionSets) {}
}

/// Knowledge by reference is knowledge, so that one value serves many
/// planners.
impl<M: GenerativePomdp + ?Sized, K: ActionKnowledge<M>> ActionKnowledge<M> for &K {
    type Summary = K::Summary;

    fn name(&self) -> Option<String> {
        (**self).name()
    }

    fn root(&self, model: &M, draw: &mut dyn FnMut() -> M::State) -> K::Summary {
        (**self).root(model, draw)
    }

    fn advance(&self, model: &M, summary: &mut K::Summary, action: usize, observation: usize) {
        (**self).advance(model, summary, action, observation);
    }

    fn actions(&self, model: &M, summary: &K::Summary, state: &M::State, sets: &mut ActionSets) {
        (**self).actions(model, summary, state, sets);
    }
}
