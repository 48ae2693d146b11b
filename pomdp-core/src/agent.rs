//! Agents: decision makers that keep their own belief, the unit that
//! simulations and evaluations run.
//!
//! An [`Agent`] is reset at the start of an episode, asked for an action,
//! and told the observation that followed. An offline policy on the exact
//! belief is one ([`FilterAgent::policy`]); so is a rule on a particle
//! belief ([`FilterAgent::new`] with a [`ParticleFilter`](crate::ParticleFilter)),
//! and so are the online planners of `pomdp-solvers`, which plan at every
//! [`Agent::act`].
//!
//! # Examples
//!
//! ```
//! use pomdp_core::{Agent, FilterAgent, FixedActionPolicy, parse_pomdp};
//! use pomdp_core::seeded::stream;
//!
//! let text = "discount: 0.95\nvalues: reward\nstates: left right\nactions: listen\n\
//!             observations: left right\nstart: uniform\nT: listen identity\n\
//!             O: listen\n0.85 0.15\n0.15 0.85\nR: listen : * : * : * -1\n";
//! let model = parse_pomdp(text, "tiger.pomdp")?.model;
//! let listen = FixedActionPolicy::new(&model, "listen")?;
//! let mut agent = FilterAgent::policy(&model, &listen);
//! let mut rng = stream(0, 0, 0);
//! agent.reset(&mut rng)?;
//! let a = agent.act(&mut rng)?;
//! agent.observe(a, 0, &mut rng)?; // heard the tiger on the left
//! assert!((agent.belief().get(0) - 0.85).abs() < 1e-12);
//! # Ok::<(), pomdp_core::Error>(())
//! ```

use rand::RngCore;

use crate::belief::{Belief, BeliefUpdater};
use crate::error::{Error, Result};
use crate::generative::GenerativePomdp;
use crate::model::Pomdp;
use crate::particle::BeliefFilter;
use crate::simulate::Policy;

/// A decision maker with its own belief state.
///
/// The simulator calls [`Agent::reset`] once per episode, then alternates
/// [`Agent::act`] and [`Agent::observe`]. Every random choice draws from
/// the `rng` passed in, the episode's own stream, so seeded episodes are
/// reproducible.
pub trait Agent {
    /// What the agent believes: a [`Belief`], a particle set.
    type Belief: Clone;

    /// A short name for reports.
    fn name(&self) -> String;

    /// Starts an episode: the belief returns to the agent's start belief.
    fn reset(&mut self, rng: &mut dyn RngCore) -> Result<()>;

    /// The action to take now (planning first, for an online planner).
    fn act(&mut self, rng: &mut dyn RngCore) -> Result<usize>;

    /// Takes in that `action` was followed by `observation`.
    fn observe(&mut self, action: usize, observation: usize, rng: &mut dyn RngCore) -> Result<()>;

    /// The current belief.
    ///
    /// # Panics
    ///
    /// May panic before the first [`Agent::reset`].
    fn belief(&self) -> &Self::Belief;
}

/// The choice rule of a [`FilterAgent`]: the action for a belief.
type Choose<'a, B> = Box<dyn FnMut(&B, &mut dyn RngCore) -> Result<usize> + 'a>;

/// An agent made of a belief filter and a rule that chooses from the
/// filter's belief: an offline policy on the exact belief, or a hand-made
/// rule on a particle belief.
pub struct FilterAgent<'a, M: GenerativePomdp + ?Sized, F: BeliefFilter<M>> {
    model: &'a M,
    filter: F,
    choose: Choose<'a, F::Belief>,
    name: String,
    start: Option<F::Belief>,
    belief: Option<F::Belief>,
}

impl<'a, M: GenerativePomdp + ?Sized, F: BeliefFilter<M>> FilterAgent<'a, M, F> {
    /// An agent named `name` that tracks its belief with `filter` and acts
    /// by `choose`.
    pub fn new(
        model: &'a M,
        filter: F,
        name: impl Into<String>,
        choose: impl FnMut(&F::Belief, &mut dyn RngCore) -> usize + 'a,
    ) -> Self {
        let mut choose = choose;
        Self {
            model,
            filter,
            choose: Box::new(move |b, rng| Ok(choose(b, rng))),
            name: name.into(),
            start: None,
            belief: None,
        }
    }

    /// The same agent, starting each episode from `belief` instead of the
    /// filter's initial belief (evaluation from a chosen belief).
    pub fn starting_from(mut self, belief: F::Belief) -> Self {
        self.start = Some(belief);
        self
    }
}

impl<'a> FilterAgent<'a, Pomdp, BeliefUpdater<'a>> {
    /// An offline `policy` acting on the exact belief of `model`, from the
    /// model's start belief. An action the model lacks is an
    /// [`Error::InvalidParameter`] at [`Agent::act`].
    pub fn policy(model: &'a Pomdp, policy: &'a dyn Policy) -> Self {
        let actions = model.num_actions();
        Self {
            model,
            filter: BeliefUpdater::new(model),
            choose: Box::new(move |b: &Belief, rng: &mut dyn RngCore| {
                let a = policy.action(b, rng);
                if a >= actions {
                    return Err(Error::InvalidParameter(crate::InvalidParameter {
                        name: "policy",
                        message: format!("chose action {a}, but the model has {actions}"),
                    }));
                }
                Ok(a)
            }),
            name: policy.name(),
            start: None,
            belief: None,
        }
    }
}

impl<'a, M: GenerativePomdp + ?Sized, F: BeliefFilter<M>> Agent for FilterAgent<'a, M, F> {
    type Belief = F::Belief;

    fn name(&self) -> String {
        self.name.clone()
    }

    fn reset(&mut self, rng: &mut dyn RngCore) -> Result<()> {
        self.belief = Some(match &self.start {
            Some(b) => b.clone(),
            None => self.filter.initial_belief(self.model, rng)?,
        });
        Ok(())
    }

    fn act(&mut self, rng: &mut dyn RngCore) -> Result<usize> {
        let belief = self.belief.as_ref().ok_or_else(not_reset)?;
        (self.choose)(belief, rng)
    }

    fn observe(&mut self, action: usize, observation: usize, rng: &mut dyn RngCore) -> Result<()> {
        let belief = self.belief.as_ref().ok_or_else(not_reset)?;
        let next = self.filter.update(self.model, belief, action, observation, rng)?;
        self.belief = Some(next);
        Ok(())
    }

    fn belief(&self) -> &F::Belief {
        self.belief
            .as_ref()
            .expect("FilterAgent::belief called before Agent::reset")
    }
}

fn not_reset() -> Error {
    Error::Belief("the agent was asked to act before Agent::reset".into())
}
