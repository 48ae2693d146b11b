//! AR-DESPOT: anytime regularised DESPOT (Somani, Ye, Hsu & Lee, "DESPOT:
//! Online POMDP Planning with Regularization", NIPS 2013; Ye, Somani, Hsu &
//! Lee, "DESPOT: Online POMDP Planning with Regularization", JAIR 58,
//! 2017, Algorithms 1 to 4 there).
//!
//! At every decision the planner draws `K` *scenarios*: a start state from
//! the belief and a random stream for every depth. A DESPOT is the belief
//! tree that contains every scenario's path under every policy: from a
//! belief node, each action leads to an action node, which steps every
//! scenario of the node with that action and groups the results by
//! observation into the child belief nodes. Because a scenario's step at
//! depth `d` draws from a stream fixed by (the decision's seed, the
//! scenario, `d`), the tree re-simulates the same outcome whenever it steps
//! that scenario again.
//!
//! - **Bounds.** A belief node `b` at depth `d` with scenarios `Φ_b` has a
//!   lower bound from a [`ScenarioLowerBound`] (by default the value of a
//!   default policy simulated on each scenario, [`PolicyLowerBound`]) and an
//!   upper bound from a [`ScenarioUpperBound`] (by default
//!   [`TrivialUpperBound`]), both weighted by `|Φ_b| / K` and discounted by
//!   `γ^d`, so that a node's bounds are its share of the root's value. For
//!   explicit models, [`BlindLowerBound`] and [`MdpUpperBound`] use the
//!   blind-policy and QMDP vectors of the offline solvers.
//! - **Trials** (Explore): from the root, repeatedly take the action of
//!   highest upper bound and the observation of highest weighted excess
//!   uncertainty `WEU(b') = ε(b') − ξ (|Φ_b'| / K) ε(b0)`, where `ε` is the
//!   (weighted, discounted) gap `U − L`; a leaf on the way is expanded one
//!   level. A trial ends at depth `D`, or at a node whose excess
//!   uncertainty is not positive.
//! - **Backup**: on the way back, `L(b, a) = ρ(b, a) + Σ_o L(b')`, likewise
//!   `U`, with `ρ(b, a)` the scenarios' discounted mean reward less `λ`;
//!   `L(b) = max(ℓ0(b), max_a L(b, a))` and `U(b) = max(ℓ0(b), max_a U(b, a))`,
//!   `ℓ0` the default policy's value. Bounds only tighten: a lower bound
//!   never falls and an upper bound never rises.
//! - **Regularisation**: every node of the policy costs `λ` (the pruning
//!   constant). With `λ > 0`, a node whose unregularised upper bound, less
//!   `λ` for each node on the path to it, does not beat its default policy
//!   blocks the path: the blocked nodes become default-policy leaves (the
//!   paper's Prune).
//! - **Anytime**: trials run until the [`StepBudget`] is spent or the gap
//!   at the root is below a millionth of the root's bounds; the action is the
//!   root's action of highest lower bound, and [`Plan::value`] that lower
//!   bound.
//!
//! A terminal state ([`GenerativePomdp::is_terminal`]) ends its scenario:
//! it earns the step's reward and nothing after; its bounds are 0.
//!
//! Departures from the papers, and why:
//! - **Depth**: belief nodes at depth `D` are default-policy leaves whose
//!   upper bound is set to their lower bound, as Explore leaves them in the
//!   papers, and the default policy is simulated up to depth `D` with
//!   nothing counted after it, rather than for an unbounded scenario: the
//!   search values exactly `D` steps, in both bounds.
//! - **Trivial upper bound**: `R_max (1 − γ^(D−d)) / (1 − γ)`, the most the
//!   `D − d` steps left can earn (`R_max (D − d)` undiscounted), rather than
//!   `R_max / (1 − γ)`: the same as `D` grows when rewards are positive, and
//!   still a bound when every reward is negative.
//! - **Default policy**: [`PolicyLowerBound`] simulates each scenario on its
//!   own with a [`Rollout`] that sees the scenario's state (the rollouts of
//!   POMCP), rather than one action per observation history. The rollout's
//!   choices draw from a second stream per (scenario, depth), so a rollout
//!   steps a scenario exactly as the tree would with the same action. A
//!   rollout that reads the hidden state makes the bound a heuristic
//!   estimate rather than a lower bound; [`RandomRollout`] does not.
//! - **Root action**: the action of highest lower bound among the root's
//!   actions, as in the JAIR paper's Algorithm 1; the default policy's
//!   first action only when no trial expanded the root (its gap was closed
//!   from the start).
//! - **Stalled search**: a trial that expands and prunes no node leaves
//!   the tree as it was (the bounds are backed up after every trial), so
//!   every later trial would retrace it; the search stops there rather than
//!   spend the rest of its budget. This happens when a node's own upper
//!   bound is below its children's, so that its gap no longer decides where
//!   trials go.
//! - **Streams**: SplitMix64 generators keyed by a seed drawn once per
//!   decision from the planner's stream, the scenario and the depth
//!   ([`ScenarioRng`]): cheap to start at every step, and independent of
//!   the thread count.
//!
//! # Examples
//!
//! Tiger at the uniform belief: opening a door blindly is worth
//! `0.5 · 10 + 0.5 · (−100) = −45` at once, so DESPOT listens.
//!
//! ```
//! use pomdp_classic::tiger::TigerParams;
//! use pomdp_core::seeded::stream;
//! use pomdp_solvers::Check;
//! use pomdp_solvers::online::{Despot, DespotParams, Planner, StepBudget};
//!
//! let model = TigerParams::default().build()?;
//! let params = DespotParams { budget: StepBudget::simulations(100)?, ..DespotParams::default() };
//! let mut despot = Despot::new(&model, params.check()?)?;
//! let plan = despot.plan(&model.start_belief(), &mut stream(1, 0, 0))?;
//! assert_eq!(plan.action, model.action_index("listen")?);
//! assert_eq!(plan.simulations, 100);
//! // The root's bounds bracket Tiger's optimum, 19.3714: the default bounds
//! // (random rollouts below, the most the steps left can earn above) are
//! // loose, and the action's lower bound is at most the root's.
//! let stats = despot.last_search().unwrap();
//! assert!(stats.lower <= 19.3714 && 19.3714 <= stats.upper);
//! assert!(plan.value <= stats.lower);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::time::Duration;

use pomdp_core::{Check, GenerativePomdp, InvalidParameter, Pomdp, RngCore, SampleBelief, checked};

use super::{Plan, Planner, RandomRollout, Rollout, StepBudget, bad};
use crate::bounds::{Blind, run_within};
use crate::error::{Error, Result};
use crate::horizon::Horizon;
use crate::run::Budget;

/// Most scenarios per decision.
const MAX_SCENARIOS: usize = 10_000_000;
/// Deepest search.
const MAX_DEPTH: usize = 100_000;
/// Relative root gap at which trials stop.
const ROOT_GAP: f64 = 1e-6;
/// Precision of the offline vectors behind [`BlindLowerBound`] and
/// [`MdpUpperBound`].
const VECTOR_PRECISION: f64 = 1e-6;
/// No node.
const NONE: usize = usize::MAX;

/// DESPOT parameters before checking; the defaults are the published ones
/// (JAIR 2017, Section 6).
#[derive(Debug, Clone, PartialEq)]
pub struct DespotParams {
    /// `K`, the number of scenarios drawn at each decision: 1 to 10 000 000.
    pub scenarios: usize,
    /// `D`, the search depth: the tree plans this many steps ahead (1 to
    /// 100 000).
    pub depth: usize,
    /// `ξ`, the target gap ratio in (0, 1]: a trial stops at a node whose
    /// gap is at most `ξ` times its share of the root's gap.
    pub xi: f64,
    /// `λ`, the regularisation (pruning) constant: what each node of a
    /// policy costs. Finite, at least 0; 0 switches pruning off.
    pub lambda: f64,
    /// Planning per decision: trials, or a time.
    pub budget: StepBudget,
}

impl Default for DespotParams {
    fn default() -> Self {
        Self {
            scenarios: 500,
            depth: 90,
            xi: 0.95,
            lambda: 0.0,
            budget: StepBudget::Time(Duration::from_secs(1)),
        }
    }
}

checked! {
    /// Checked [`DespotParams`], the form [`Despot`] takes.
    #[derive(Debug, Clone, PartialEq)]
    pub struct DespotConfig(DespotParams);
}

impl Check for DespotParams {
    type Checked = DespotConfig;
    type Error = Error;

    /// Refuses a count outside its range, a ratio outside (0, 1], a
    /// negative or non-finite `λ`, and an empty or unbounded budget.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_solvers::Check;
    /// use pomdp_solvers::online::DespotParams;
    ///
    /// assert!(DespotParams::default().check().is_ok());
    /// assert!(DespotParams { xi: 0.0, ..DespotParams::default() }.check().is_err());
    /// assert!(DespotParams { lambda: f64::NAN, ..DespotParams::default() }.check().is_err());
    /// ```
    fn check(self) -> Result<DespotConfig> {
        if !(1..=MAX_SCENARIOS).contains(&self.scenarios) {
            return Err(bad(
                "scenarios",
                format!("{} is outside 1..={MAX_SCENARIOS}", self.scenarios),
            ));
        }
        if !(1..=MAX_DEPTH).contains(&self.depth) {
            return Err(bad("depth", format!("{} is outside 1..={MAX_DEPTH}", self.depth)));
        }
        if !(self.xi > 0.0 && self.xi <= 1.0) {
            return Err(bad("xi", format!("{} is outside (0, 1]", self.xi)));
        }
        if !(self.lambda.is_finite() && self.lambda >= 0.0) {
            return Err(bad(
                "lambda",
                format!("{} is not a finite number at least 0", self.lambda),
            ));
        }
        match self.budget {
            StepBudget::Simulations(0) => {
                return Err(bad("budget", "needs at least one trial per step".into()));
            }
            StepBudget::Time(t) | StepBudget::CpuTime(t) if t.is_zero() || t > Duration::from_secs(86_400) => {
                return Err(bad("budget", format!("{t:?} is not a time per step in (0, 86400 s]")));
            }
            _ => {}
        }
        Ok(DespotConfig::from_checked(self))
    }
}

/// SplitMix64's output function (Steele, Lea & Flood, "Fast splittable
/// pseudorandom number generators", OOPSLA 2014).
#[inline]
fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

/// A key from two numbers, each bit of both reaching every bit of it.
#[inline]
fn combine(a: u64, b: u64) -> u64 {
    mix64(a ^ mix64(b.wrapping_add(GOLDEN)))
}

/// The random stream of one scenario at one depth: a SplitMix64 generator,
/// cheap enough to start at every simulated step.
///
/// # Examples
///
/// ```
/// use pomdp_solvers::online::despot::ScenarioRng;
/// use rand::RngCore;
///
/// let (mut a, mut b) = (ScenarioRng::new(7), ScenarioRng::new(7));
/// assert_eq!(a.next_u64(), b.next_u64());
/// assert_ne!(a.next_u64(), ScenarioRng::new(8).next_u64());
/// ```
#[derive(Debug, Clone)]
pub struct ScenarioRng {
    state: u64,
}

impl ScenarioRng {
    /// The generator whose stream `seed` starts.
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }
}

impl RngCore for ScenarioRng {
    #[inline]
    fn next_u32(&mut self) -> u32 {
        (self.next_u64() >> 32) as u32
    }

    #[inline]
    fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GOLDEN);
        mix64(self.state)
    }

    fn fill_bytes(&mut self, dst: &mut [u8]) {
        for chunk in dst.chunks_mut(8) {
            let bytes = self.next_u64().to_le_bytes();
            chunk.copy_from_slice(&bytes[..chunk.len()]);
        }
    }
}

/// One scenario at a belief node: its state there, and its random streams.
#[derive(Debug, Clone)]
pub struct Scenario<S> {
    state: S,
    key: u64,
}

impl<S> Scenario<S> {
    /// The scenario's state at the node.
    pub fn state(&self) -> &S {
        &self.state
    }

    /// The stream the model's step draws from at `depth` (steps below the
    /// root): the same generator whenever this scenario steps at that depth.
    pub fn stream(&self, depth: usize) -> ScenarioRng {
        ScenarioRng::new(combine(self.key, 2 * depth as u64))
    }

    /// A second stream at `depth`, for a default policy's own random
    /// choices, so that they leave [`Scenario::stream`] to the model.
    pub fn policy_stream(&self, depth: usize) -> ScenarioRng {
        ScenarioRng::new(combine(self.key, 2 * depth as u64 + 1))
    }
}

/// An upper bound on the value of one scenario's state: the node's upper
/// bound is its scenarios' mean, weighted and discounted by the planner.
///
/// The value is the discounted return from the node on (not discounted to
/// the root), an upper bound on what any policy earns from `state` in the
/// `D − depth` steps the search has left. A bound that is not one (a
/// heuristic) still gives a planner, but its gaps mislead the trials.
pub trait ScenarioUpperBound<M: GenerativePomdp + ?Sized> {
    /// The bound at `state`, `depth` steps below the root.
    fn value(&self, model: &M, state: &M::State, depth: usize) -> f64;
}

/// A lower bound on the value of a set of scenarios at a node, and the
/// action that starts the policy achieving it (the node's default action).
///
/// The value is the mean over `scenarios` (never empty, never terminal) of
/// their discounted return from the node on; the planner weights and
/// discounts it. It should be a value some policy achieves from the node's
/// history, so that it bounds the node's value from below.
pub trait ScenarioLowerBound<M: GenerativePomdp + ?Sized> {
    /// The bound and its first action, `depth` steps below the root.
    fn value(&self, model: &M, scenarios: &[Scenario<M::State>], depth: usize) -> (f64, usize);
}

impl<M: GenerativePomdp + ?Sized, T: ScenarioUpperBound<M> + ?Sized> ScenarioUpperBound<M> for &T {
    fn value(&self, model: &M, state: &M::State, depth: usize) -> f64 {
        (**self).value(model, state, depth)
    }
}

impl<M: GenerativePomdp + ?Sized, T: ScenarioLowerBound<M> + ?Sized> ScenarioLowerBound<M> for &T {
    fn value(&self, model: &M, scenarios: &[Scenario<M::State>], depth: usize) -> (f64, usize) {
        (**self).value(model, scenarios, depth)
    }
}

/// The most the steps left can earn: `R_max (1 − γ^(D−d)) / (1 − γ)` at
/// depth `d`, `R_max (D − d)` undiscounted, with `R_max` from
/// [`GenerativePomdp::reward_range`].
#[derive(Debug, Clone)]
pub struct TrivialUpperBound {
    values: Vec<f64>,
}

impl TrivialUpperBound {
    /// The bound for `model` under the search depth of `config`. An error if
    /// the model gives no reward range, or a non-finite one, or a discount
    /// outside (0, 1].
    pub fn new<M: GenerativePomdp + ?Sized>(model: &M, config: &DespotConfig) -> Result<Self> {
        let gamma = check_discount(model)?;
        let Some((_, r_max)) = model.reward_range() else {
            return Err(bad(
                "upper_bound",
                "the model gives no reward range: supply an upper bound (Despot::with_bounds)".into(),
            ));
        };
        if !r_max.is_finite() {
            return Err(bad("upper_bound", format!("the model's largest reward is {r_max}")));
        }
        // values[d] = R_max (1 + γ + ... + γ^(D-d-1)), built from the bottom.
        let mut values = vec![0.0; config.depth + 1];
        for d in (0..config.depth).rev() {
            values[d] = r_max + gamma * values[d + 1];
        }
        Ok(Self { values })
    }
}

impl<M: GenerativePomdp + ?Sized> ScenarioUpperBound<M> for TrivialUpperBound {
    fn value(&self, _model: &M, _state: &M::State, depth: usize) -> f64 {
        self.values.get(depth).copied().unwrap_or(0.0)
    }
}

/// The value of a default policy: each scenario simulated with the
/// [`Rollout`]'s actions and the scenario's own streams up to the search
/// depth `D`, its discounted returns averaged. The first action is the
/// rollout's in the first scenario. With [`RandomRollout`] (the default)
/// it is the value of acting at random, a lower bound.
#[derive(Debug, Clone)]
pub struct PolicyLowerBound<R = RandomRollout> {
    rollout: R,
    depth: usize,
}

impl PolicyLowerBound {
    /// Random rollouts up to the search depth of `config`.
    pub fn random(config: &DespotConfig) -> Self {
        Self::new(RandomRollout, config)
    }
}

impl<R> PolicyLowerBound<R> {
    /// Rollouts of `rollout` up to the search depth of `config`. The rollout
    /// must choose actions below the model's number of actions.
    pub fn new(rollout: R, config: &DespotConfig) -> Self {
        Self {
            rollout,
            depth: config.depth,
        }
    }
}

impl<M: GenerativePomdp + ?Sized, R: Rollout<M>> ScenarioLowerBound<M> for PolicyLowerBound<R> {
    fn value(&self, model: &M, scenarios: &[Scenario<M::State>], depth: usize) -> (f64, usize) {
        let gamma = model.discount();
        let mut first = 0;
        let mut total = 0.0;
        for (i, scenario) in scenarios.iter().enumerate() {
            let a = self
                .rollout
                .action(model, scenario.state(), depth, &mut scenario.policy_stream(depth));
            if i == 0 {
                first = a;
            }
            if depth >= self.depth {
                continue;
            }
            let step = model.step(scenario.state(), a, &mut scenario.stream(depth));
            let mut ret = step.reward;
            let mut weight = gamma;
            let mut state = step.next_state;
            for d in depth + 1..self.depth {
                if model.is_terminal(&state) {
                    break;
                }
                let a = self.rollout.action(model, &state, d, &mut scenario.policy_stream(d));
                let step = model.step(&state, a, &mut scenario.stream(d));
                ret += weight * step.reward;
                weight *= gamma;
                state = step.next_state;
            }
            total += ret;
        }
        (total / scenarios.len().max(1) as f64, first)
    }
}

/// The model's discount, refused outside (0, 1].
fn check_discount<M: GenerativePomdp + ?Sized>(model: &M) -> Result<f64> {
    let gamma = model.discount();
    if gamma > 0.0 && gamma <= 1.0 {
        Ok(gamma)
    } else {
        Err(Error::Core(pomdp_core::Error::Discount(gamma)))
    }
}

/// The blind-policy lower bound of an explicit model (Hauskrecht, JAIR 13,
/// 2000), from [`Blind`]'s vectors: `α_a` is the value of taking `a`
/// forever, and a set of scenarios is worth `max_a` of their mean
/// `α_a(s)`, with that `a` as its first action.
///
/// The vectors are the infinite-horizon values; the search treats them as
/// the value left at its nodes, which differs from the `D − d` steps left by
/// at most `γ^(D−d) max|R| / (1 − γ)`.
#[derive(Debug, Clone)]
pub struct BlindLowerBound {
    /// `α_a(s)` at `s * num_actions + a`: a state's values side by side.
    by_state: Vec<f64>,
    num_actions: usize,
    floor: f64,
}

/// Actions whose sums [`BlindLowerBound`] keeps on the stack.
const STACK_ACTIONS: usize = 32;

impl BlindLowerBound {
    /// The blind vectors of `model`, converged to within 1e-6. An error for
    /// an undiscounted model ([`Error::NeedsHorizon`]).
    ///
    /// The sweeps visit every state and action: a few hundred of them on
    /// RockSample \[11,11\]'s quarter-million states take tens of seconds.
    /// Build the bound once and share it (`&BlindLowerBound` is a bound
    /// too).
    pub fn new(model: &Pomdp) -> Result<Self> {
        Self::with_precision(model, VECTOR_PRECISION)
    }

    /// [`BlindLowerBound::new`] with the sweeps stopped within `precision`
    /// (positive) of the fixed point; every sweep's vectors are a lower
    /// bound, so a coarser precision only loosens it.
    pub fn with_precision(model: &Pomdp, precision: f64) -> Result<Self> {
        let mut blind = Blind::new(model, model.start_belief(), Horizon::Infinite, precision)?;
        run_within(&mut blind, &Budget::unlimited())?;
        let vectors = blind.vectors();
        let by_state = (0..model.num_states())
            .flat_map(|s| vectors.iter().map(move |alpha| alpha[s]))
            .collect();
        Ok(Self {
            by_state,
            num_actions: vectors.len(),
            floor: model.summary().reward_min / (1.0 - model.discount()),
        })
    }

    /// `α_a(state)` for every action `a`; `None` for a state the model
    /// lacks.
    pub fn values(&self, state: usize) -> Option<&[f64]> {
        let start = state.checked_mul(self.num_actions)?;
        self.by_state.get(start..start.checked_add(self.num_actions)?)
    }
}

impl ScenarioLowerBound<Pomdp> for BlindLowerBound {
    fn value(&self, _model: &Pomdp, scenarios: &[Scenario<usize>], _depth: usize) -> (f64, usize) {
        let mut stack = [0.0; STACK_ACTIONS];
        let mut heap = Vec::new();
        let sums: &mut [f64] = if self.num_actions <= STACK_ACTIONS {
            &mut stack[..self.num_actions]
        } else {
            heap.resize(self.num_actions, 0.0);
            &mut heap
        };
        for s in scenarios {
            match self.values(s.state) {
                Some(row) => sums.iter_mut().zip(row).for_each(|(x, v)| *x += v),
                // A state the vectors do not cover (another model's) gets
                // the worst reward forever, a bound on anything.
                None => sums.iter_mut().for_each(|x| *x += self.floor),
            }
        }
        let mut best = (f64::NEG_INFINITY, 0);
        for (a, &sum) in sums.iter().enumerate() {
            if sum > best.0 {
                best = (sum, a);
            }
        }
        (best.0 / scenarios.len().max(1) as f64, best.1)
    }
}

/// The MDP upper bound of an explicit model: `max_a Q(s, a)` from
/// [`Qmdp`](crate::Qmdp)'s vectors, the value of the state were it observed (Littman,
/// Cassandra & Kaelbling, ICML 1995).
///
/// Like [`BlindLowerBound`], an infinite-horizon value.
#[derive(Debug, Clone)]
pub struct MdpUpperBound {
    values: Vec<f64>,
    ceiling: f64,
}

impl MdpUpperBound {
    /// The QMDP values of `model`, converged to within 1e-6 (every iterate
    /// bounds the optimum from above). An error for an undiscounted model
    /// ([`Error::NeedsHorizon`]). Like [`BlindLowerBound::new`], costly on
    /// large models: build it once.
    pub fn new(model: &Pomdp) -> Result<Self> {
        Self::with_precision(model, VECTOR_PRECISION)
    }

    /// [`MdpUpperBound::new`] with the sweeps stopped within `precision`
    /// (positive) of the fixed point, a looser bound sooner.
    pub fn with_precision(model: &Pomdp, precision: f64) -> Result<Self> {
        let mdp = super::MdpValues::new(model, precision)?;
        let values = (0..model.num_states()).map(|s| mdp.value(s)).collect();
        let ceiling = model.summary().reward_max / (1.0 - model.discount());
        Ok(Self { values, ceiling })
    }

    /// `max_a Q(s, a)` for every state.
    pub fn values(&self) -> &[f64] {
        &self.values
    }
}

impl ScenarioUpperBound<Pomdp> for MdpUpperBound {
    fn value(&self, _model: &Pomdp, state: &usize, _depth: usize) -> f64 {
        self.values.get(*state).copied().unwrap_or(self.ceiling)
    }
}

/// What the last decision's search found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchStats {
    /// Trials run.
    pub trials: usize,
    /// The root's lower bound `L(b0)`.
    pub lower: f64,
    /// The root's upper bound `U(b0)`.
    pub upper: f64,
    /// Belief nodes in the tree.
    pub belief_nodes: usize,
    /// Depth of the deepest belief node.
    pub max_depth: usize,
    /// Scenarios at the root that were not in a terminal state.
    pub live_scenarios: usize,
}

/// A belief node: its scenarios, a range of the particle arena.
#[derive(Debug, Clone)]
struct VNode {
    start: usize,
    len: usize,
    depth: usize,
    /// The action node above, [`NONE`] at the root.
    parent: usize,
    /// The first of its action nodes (one per action, in order), [`NONE`]
    /// while a leaf.
    children: usize,
    /// Made a default-policy leaf by pruning.
    pruned: bool,
    lower: f64,
    upper: f64,
    /// The upper bound without regularisation.
    utility: f64,
    default_value: f64,
    default_action: usize,
}

/// An action node: its belief children, contiguous in the node arena.
#[derive(Debug, Clone)]
struct QNode {
    parent: usize,
    first: usize,
    count: usize,
    step_reward: f64,
    lower: f64,
    upper: f64,
    utility: f64,
}

/// The root.
const ROOT: usize = 0;

/// The AR-DESPOT planner (see the module docs) on `model`, with upper bound
/// `U` and lower bound `L`.
pub struct Despot<'m, M: GenerativePomdp + ?Sized, U = TrivialUpperBound, L = PolicyLowerBound> {
    model: &'m M,
    config: DespotParams,
    upper: U,
    lower: L,
    num_actions: usize,
    /// `γ^d` for `d` in `0..=D`.
    discounts: Vec<f64>,
    vnodes: Vec<VNode>,
    qnodes: Vec<QNode>,
    particles: Vec<Scenario<M::State>>,
    /// An expansion's stepped scenarios, before grouping.
    stepped: Vec<Option<Scenario<M::State>>>,
    /// `(observation, index into stepped)`, sorted to group.
    order: Vec<(usize, usize)>,
    /// Scratch of [`group_by_observation`].
    counts: Vec<usize>,
    regrouped: Vec<(usize, usize)>,
    /// The first fault of a bound or the model met in this decision.
    fault: Option<pomdp_core::Error>,
    max_depth: usize,
    last: Option<SearchStats>,
}

impl<'m, M: GenerativePomdp + ?Sized> Despot<'m, M> {
    /// DESPOT with the default bounds: [`TrivialUpperBound`] (an error if
    /// the model gives no reward range) and random rollouts
    /// ([`PolicyLowerBound::random`]).
    pub fn new(model: &'m M, config: DespotConfig) -> Result<Self> {
        let upper = TrivialUpperBound::new(model, &config)?;
        let lower = PolicyLowerBound::random(&config);
        Despot::with_bounds(model, config, upper, lower)
    }
}

impl<'m, M, U, L> Despot<'m, M, U, L>
where
    M: GenerativePomdp + ?Sized,
    U: ScenarioUpperBound<M>,
    L: ScenarioLowerBound<M>,
{
    /// DESPOT with the bounds given. An error if the model has no actions
    /// or a discount outside (0, 1].
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_classic::rocksample::RockSampleParams;
    /// use pomdp_core::seeded::stream;
    /// use pomdp_solvers::Check;
    /// use pomdp_solvers::online::despot::{BlindLowerBound, MdpUpperBound};
    /// use pomdp_solvers::online::{Despot, DespotParams, Planner, StepBudget};
    ///
    /// let model = RockSampleParams::new(4, 4).build()?;
    /// let params = DespotParams { budget: StepBudget::simulations(50)?, ..DespotParams::default() };
    /// let (upper, lower) = (MdpUpperBound::new(&model)?, BlindLowerBound::new(&model)?);
    /// let mut despot = Despot::with_bounds(&model, params.check()?, upper, lower)?;
    /// let plan = despot.plan(&model.start_belief(), &mut stream(2, 0, 0))?;
    /// let stats = despot.last_search().unwrap();
    /// // The chosen action's lower bound is at most the root's, which is at
    /// // most its upper bound.
    /// assert!(plan.value <= stats.lower && stats.lower <= stats.upper);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn with_bounds(model: &'m M, config: DespotConfig, upper: U, lower: L) -> Result<Self> {
        let gamma = check_discount(model)?;
        let num_actions = model.num_actions();
        if num_actions == 0 {
            return Err(Error::InvalidParameter(InvalidParameter {
                name: "model",
                message: "has no actions to plan".into(),
            }));
        }
        let config = config.into_params();
        let discounts = std::iter::successors(Some(1.0), |g| Some(g * gamma))
            .take(config.depth + 1)
            .collect();
        Ok(Self {
            model,
            config,
            upper,
            lower,
            num_actions,
            discounts,
            vnodes: Vec::new(),
            qnodes: Vec::new(),
            particles: Vec::new(),
            stepped: Vec::new(),
            order: Vec::new(),
            counts: Vec::new(),
            regrouped: Vec::new(),
            fault: None,
            max_depth: 0,
            last: None,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &DespotParams {
        &self.config
    }

    /// What the last decision's search found; `None` before the first.
    pub fn last_search(&self) -> Option<SearchStats> {
        self.last
    }

    fn gap(&self, v: usize) -> f64 {
        self.vnodes[v].upper - self.vnodes[v].lower
    }

    /// Weighted excess uncertainty of a belief node.
    fn weu(&self, v: usize) -> f64 {
        let share = self.vnodes[v].len as f64 / self.config.scenarios as f64;
        self.gap(v) - self.config.xi * share * self.gap(ROOT)
    }

    /// Records the first fault of the decision.
    fn fail(&mut self, error: pomdp_core::Error) {
        if self.fault.is_none() {
            self.fault = Some(error);
        }
    }

    /// A belief node over `particles[start..start + len]` at `depth`, its
    /// bounds from the bound objects.
    fn new_vnode(&mut self, start: usize, len: usize, depth: usize, parent: usize) -> usize {
        let scenarios = &self.particles[start..start + len];
        let (lower, action) = self.lower.value(self.model, scenarios, depth);
        let upper = scenarios
            .iter()
            .map(|s| self.upper.value(self.model, &s.state, depth))
            .sum::<f64>()
            / len as f64;
        if !lower.is_finite() {
            self.fail(not_finite(format!("the lower bound at depth {depth}"), lower));
        }
        if !upper.is_finite() {
            self.fail(not_finite(format!("the upper bound at depth {depth}"), upper));
        }
        if action >= self.num_actions {
            self.fail(pomdp_core::Error::InvalidParameter(InvalidParameter {
                name: "lower_bound",
                message: format!("chose action {action}, but the model has {}", self.num_actions),
            }));
        }
        let scale = self.discounts[depth.min(self.config.depth)] * len as f64 / self.config.scenarios as f64;
        let lower = scale * lower;
        let utility = scale * upper;
        let mut upper = utility - self.config.lambda;
        // A leaf at the search depth cannot be refined: its gap is closed,
        // and so is one whose bounds cross.
        if depth >= self.config.depth || upper < lower {
            upper = lower;
        }
        self.max_depth = self.max_depth.max(depth);
        self.vnodes.push(VNode {
            start,
            len,
            depth,
            parent,
            children: NONE,
            pruned: false,
            lower,
            upper,
            utility,
            default_value: lower,
            default_action: action.min(self.num_actions - 1),
        });
        self.vnodes.len() - 1
    }

    /// Expands a leaf one level: an action node per action, each with its
    /// belief children, one per observation its scenarios made.
    fn expand(&mut self, v: usize) {
        let VNode { start, len, depth, .. } = self.vnodes[v];
        let discount = self.discounts[depth];
        let k = self.config.scenarios as f64;
        let lambda = self.config.lambda;
        self.vnodes[v].children = self.qnodes.len();
        for a in 0..self.num_actions {
            self.stepped.clear();
            self.order.clear();
            let mut reward = 0.0;
            for p in &self.particles[start..start + len] {
                let step = self.model.step(&p.state, a, &mut p.stream(depth));
                reward += step.reward;
                if !self.model.is_terminal(&step.next_state) {
                    self.order.push((step.observation, self.stepped.len()));
                    self.stepped.push(Some(Scenario {
                        state: step.next_state,
                        key: p.key,
                    }));
                }
            }
            if !reward.is_finite() {
                self.fail(not_finite(format!("a reward of action {a} at depth {depth}"), reward));
            }
            group_by_observation(&mut self.order, &mut self.counts, &mut self.regrouped);
            let step_reward = discount * reward / k - lambda;
            let q = self.qnodes.len();
            let first = self.vnodes.len();
            let (mut lower, mut upper, mut utility) = (step_reward, step_reward, step_reward + lambda);
            let mut j = 0;
            while j < self.order.len() {
                let observation = self.order[j].0;
                let begin = self.particles.len();
                while j < self.order.len() && self.order[j].0 == observation {
                    if let Some(p) = self.stepped[self.order[j].1].take() {
                        self.particles.push(p);
                    }
                    j += 1;
                }
                let child = self.new_vnode(begin, self.particles.len() - begin, depth + 1, q);
                let c = &self.vnodes[child];
                lower += c.lower;
                upper += c.upper;
                utility += c.utility;
            }
            self.qnodes.push(QNode {
                parent: v,
                first,
                count: self.vnodes.len() - first,
                step_reward,
                lower,
                upper,
                utility,
            });
        }
    }

    /// The action node of highest upper bound below `v` (the first of
    /// equals).
    fn best_upper_action(&self, v: usize) -> usize {
        let first = self.vnodes[v].children;
        let mut best = first;
        for q in first + 1..first + self.num_actions {
            if self.qnodes[q].upper > self.qnodes[best].upper {
                best = q;
            }
        }
        best
    }

    /// The child of `q` of highest weighted excess uncertainty; `None` if
    /// every scenario ended.
    fn best_weu_child(&self, q: usize) -> Option<usize> {
        let QNode { first, count, .. } = self.qnodes[q];
        let mut best = None;
        let mut best_weu = f64::NEG_INFINITY;
        for c in first..first + count {
            let weu = self.weu(c);
            if weu > best_weu {
                best_weu = weu;
                best = Some(c);
            }
        }
        best
    }

    /// One trial from the root (Explore); returns the node it ended at,
    /// and whether it changed the tree (expanded or pruned a node).
    fn trial(&mut self) -> (usize, bool) {
        let mut cur = ROOT;
        let mut changed = false;
        loop {
            if self.config.lambda > 0.0 {
                changed |= self.exploit_blockers(cur);
            }
            if self.gap(cur) <= 0.0 {
                break;
            }
            if self.vnodes[cur].children == NONE {
                self.expand(cur);
                changed = true;
            }
            let q = self.best_upper_action(cur);
            let Some(next) = self.best_weu_child(q) else {
                break;
            };
            cur = next;
            if self.vnodes[cur].depth >= self.config.depth || self.weu(cur) <= 0.0 {
                break;
            }
        }
        (cur, changed)
    }

    /// Backs the bounds up from `v` to the root.
    fn backup(&mut self, mut v: usize) {
        loop {
            self.update_belief(v);
            let q = self.vnodes[v].parent;
            if q == NONE {
                break;
            }
            self.update_action(q);
            v = self.qnodes[q].parent;
        }
    }

    fn update_belief(&mut self, v: usize) {
        let node = &self.vnodes[v];
        if node.children == NONE || node.pruned {
            return;
        }
        let (mut lower, mut upper, mut utility) = (node.default_value, node.default_value, f64::NEG_INFINITY);
        for q in &self.qnodes[node.children..node.children + self.num_actions] {
            lower = lower.max(q.lower);
            upper = upper.max(q.upper);
            utility = utility.max(q.utility);
        }
        let node = &mut self.vnodes[v];
        node.lower = node.lower.max(lower);
        node.upper = node.upper.min(upper);
        node.utility = node.utility.min(utility);
    }

    fn update_action(&mut self, q: usize) {
        let QNode {
            first,
            count,
            step_reward,
            ..
        } = self.qnodes[q];
        let (mut lower, mut upper, mut utility) = (step_reward, step_reward, step_reward + self.config.lambda);
        for c in &self.vnodes[first..first + count] {
            lower += c.lower;
            upper += c.upper;
            utility += c.utility;
        }
        let node = &mut self.qnodes[q];
        node.lower = node.lower.max(lower);
        node.upper = node.upper.min(upper);
        node.utility = node.utility.min(utility);
    }

    /// The belief node two levels up, `None` at the root.
    fn grandparent(&self, v: usize) -> Option<usize> {
        match self.vnodes[v].parent {
            NONE => None,
            q => Some(self.qnodes[q].parent),
        }
    }

    /// The first node on the path from `v` to the root whose unregularised
    /// upper bound, less `λ` for each node from it down to `v`, does not
    /// beat its default policy.
    fn find_blocker(&self, v: usize) -> Option<usize> {
        let mut cur = Some(v);
        let mut count = 1.0;
        while let Some(c) = cur {
            let node = &self.vnodes[c];
            if node.utility - count * self.config.lambda <= node.default_value {
                return Some(c);
            }
            count += 1.0;
            cur = self.grandparent(c);
        }
        None
    }

    /// Makes a belief node a default-policy leaf; false if it was one.
    fn make_default(&mut self, v: usize) -> bool {
        let node = &mut self.vnodes[v];
        if node.pruned {
            return false;
        }
        node.pruned = true;
        node.lower = node.default_value;
        node.upper = node.default_value;
        node.utility = node.default_value;
        true
    }

    /// The paper's Prune: while a node on the path from `v` up is blocked,
    /// make it (or, below the root, it and its siblings) default leaves and
    /// back the change up. Returns whether it pruned a node.
    fn exploit_blockers(&mut self, v: usize) -> bool {
        let mut pruned = false;
        let mut cur = Some(v);
        while let Some(c) = cur {
            let Some(blocker) = self.find_blocker(c) else {
                break;
            };
            let parent = self.vnodes[c].parent;
            if parent == NONE || blocker == c {
                pruned |= self.make_default(c);
            } else {
                let QNode { first, count, .. } = self.qnodes[parent];
                for s in first..first + count {
                    pruned |= self.make_default(s);
                }
            }
            self.backup(c);
            cur = self.grandparent(c);
        }
        pruned
    }

    /// The root's action of highest lower bound and that bound; the default
    /// action and the root's bound if the root was never expanded.
    fn root_action(&self) -> (usize, f64) {
        let root = &self.vnodes[ROOT];
        if root.children == NONE {
            return (root.default_action, root.lower);
        }
        let first = root.children;
        let mut best = first;
        for q in first + 1..first + self.num_actions {
            if self.qnodes[q].lower > self.qnodes[best].lower {
                best = q;
            }
        }
        (best - first, self.qnodes[best].lower)
    }

    fn search<B: SampleBelief<M::State>>(&mut self, belief: &B, rng: &mut dyn RngCore) -> pomdp_core::Result<Plan> {
        let deadline = self.config.budget.start();
        self.vnodes.clear();
        self.qnodes.clear();
        self.particles.clear();
        self.fault = None;
        self.max_depth = 0;
        let seed = rng.next_u64();
        for k in 0..self.config.scenarios {
            let state = belief.sample_state(rng);
            if !self.model.is_terminal(&state) {
                self.particles.push(Scenario {
                    state,
                    key: combine(seed, k as u64),
                });
            }
        }
        let live = self.particles.len();
        if live == 0 {
            // Every scenario has ended: nothing is left to earn.
            self.last = Some(SearchStats {
                trials: 0,
                lower: 0.0,
                upper: 0.0,
                belief_nodes: 0,
                max_depth: 0,
                live_scenarios: 0,
            });
            return Ok(Plan {
                action: 0,
                simulations: 0,
                elapsed: deadline.elapsed(),
                value: 0.0,
            });
        }
        self.new_vnode(0, live, 0, NONE);
        let mut trials = 0;
        while self.fault.is_none() && !deadline.exhausted(trials) {
            let root = &self.vnodes[ROOT];
            let scale = root.lower.abs().max(root.upper.abs()).max(1.0);
            if root.upper - root.lower <= ROOT_GAP * scale {
                break;
            }
            let (leaf, changed) = self.trial();
            self.backup(leaf);
            trials += 1;
            // The tree is backed up after every trial, so a trial that
            // neither expanded nor pruned a node changed no bound, and every
            // later trial would retrace it.
            if !changed {
                break;
            }
        }
        if let Some(error) = self.fault.take() {
            return Err(error);
        }
        let (action, value) = self.root_action();
        let root = &self.vnodes[ROOT];
        self.last = Some(SearchStats {
            trials,
            lower: root.lower,
            upper: root.upper,
            belief_nodes: self.vnodes.len(),
            max_depth: self.max_depth,
            live_scenarios: live,
        });
        Ok(Plan {
            action,
            simulations: trials,
            elapsed: deadline.elapsed(),
            value,
        })
    }
}

/// Widest range of observations that [`group_by_observation`] counts
/// rather than sorts.
const COUNTED_OBSERVATIONS: usize = 4096;

/// Sorts `order`, pairs `(observation, index)` in index order, by
/// observation, keeping index order within each: the scenarios of each
/// child in their order. Observations in a narrow range (the common case)
/// are grouped by a counting sort, linear and without the mispredicted
/// branches of comparisons; one observation needs no work.
fn group_by_observation(order: &mut Vec<(usize, usize)>, counts: &mut Vec<usize>, regrouped: &mut Vec<(usize, usize)>) {
    let (min, max) = order
        .iter()
        .fold((usize::MAX, 0), |(lo, hi), &(o, _)| (lo.min(o), hi.max(o)));
    if max <= min {
        return;
    }
    let span = max - min + 1;
    if span > COUNTED_OBSERVATIONS.max(order.len()) {
        order.sort_unstable();
        return;
    }
    counts.clear();
    counts.resize(span, 0);
    for &(o, _) in order.iter() {
        counts[o - min] += 1;
    }
    let mut start = 0;
    for c in counts.iter_mut() {
        let n = *c;
        *c = start;
        start += n;
    }
    regrouped.clear();
    regrouped.resize(order.len(), (0, 0));
    for &entry in order.iter() {
        let slot = &mut counts[entry.0 - min];
        regrouped[*slot] = entry;
        *slot += 1;
    }
    std::mem::swap(order, regrouped);
}

fn not_finite(what: String, value: f64) -> pomdp_core::Error {
    pomdp_core::Error::NotFinite { what, value }
}

impl<M, U, L, B> Planner<B> for Despot<'_, M, U, L>
where
    M: GenerativePomdp + ?Sized,
    U: ScenarioUpperBound<M>,
    L: ScenarioLowerBound<M>,
    B: SampleBelief<M::State>,
{
    fn name(&self) -> String {
        "despot".into()
    }

    fn plan(&mut self, belief: &B, rng: &mut dyn RngCore) -> pomdp_core::Result<Plan> {
        self.search(belief, rng)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pomdp_classic::tiger::TigerParams;
    use pomdp_core::seeded::stream;

    fn config(budget: usize) -> DespotConfig {
        DespotParams {
            budget: StepBudget::Simulations(budget),
            ..DespotParams::default()
        }
        .check()
        .unwrap()
    }

    #[test]
    fn grouping_sorts_by_observation_and_keeps_scenario_order() {
        let (mut counts, mut scratch) = (Vec::new(), Vec::new());
        // Observation `offset + (7 i) mod n` for scenario i: one
        // observation, a few, and ranges counted or sorted.
        for (n, offset) in [(1, 0), (3, 5), (40, 0), (1000, usize::MAX - 2000), (100, 1 << 40)] {
            let mut order: Vec<(usize, usize)> = (0..300).map(|i| (offset + (7 * i) % n, i)).collect();
            if n == 100 {
                // A range wider than both the count limit and the entries.
                order[0].0 = 0;
            }
            let mut sorted = order.clone();
            sorted.sort();
            group_by_observation(&mut order, &mut counts, &mut scratch);
            assert_eq!(order, sorted, "{n} observations from {offset}");
        }
    }

    #[test]
    fn streams_depend_on_seed_scenario_and_depth() {
        let s = |seed, k, d| {
            let p = Scenario {
                state: 0usize,
                key: combine(seed, k),
            };
            p.stream(d).next_u64()
        };
        assert_eq!(s(1, 2, 3), s(1, 2, 3));
        assert_ne!(s(1, 2, 3), s(1, 2, 4));
        assert_ne!(s(1, 2, 3), s(1, 3, 3));
        assert_ne!(s(1, 2, 3), s(2, 2, 3));
        let p = Scenario { state: 0usize, key: 9 };
        assert_ne!(p.stream(0).next_u64(), p.policy_stream(0).next_u64());
        // Uniform enough: the mean of many draws in [0, 1) is near 1/2.
        use rand::Rng;
        let mut rng = ScenarioRng::new(3);
        let mean = (0..100_000).map(|_| rng.random::<f64>()).sum::<f64>() / 1e5;
        assert!((mean - 0.5).abs() < 0.005, "{mean}");
        let mut bytes = [0u8; 11];
        rng.fill_bytes(&mut bytes);
        assert!(bytes.iter().any(|&b| b != 0));
    }

    #[test]
    fn trivial_bound_sums_the_steps_left() {
        let model = TigerParams::default().build().unwrap();
        let c = DespotParams {
            depth: 3,
            ..DespotParams::default()
        }
        .check()
        .unwrap();
        let u = TrivialUpperBound::new(&model, &c).unwrap();
        let v = |d| ScenarioUpperBound::<Pomdp>::value(&u, &model, &0, d);
        assert!((v(0) - 10.0 * (1.0 + 0.95 + 0.95 * 0.95)).abs() < 1e-12);
        assert_eq!(v(2), 10.0);
        assert_eq!(v(3), 0.0);
        let undiscounted = TigerParams {
            discount: 1.0,
            ..TigerParams::default()
        }
        .build()
        .unwrap();
        let u = TrivialUpperBound::new(&undiscounted, &c).unwrap();
        assert_eq!(ScenarioUpperBound::<Pomdp>::value(&u, &undiscounted, &0, 1), 20.0);
    }

    #[test]
    fn blind_and_mdp_bounds_on_tiger() {
        let model = TigerParams::default().build().unwrap();
        let blind = BlindLowerBound::new(&model).unwrap();
        let scenarios: Vec<Scenario<usize>> = (0..4)
            .map(|k| Scenario {
                state: k % 2,
                key: k as u64,
            })
            .collect();
        // Listening forever, -1 / (1 - 0.95) = -20, beats opening forever.
        let (value, action) = blind.value(&model, &scenarios, 0);
        assert!((value + 20.0).abs() < 1e-4, "{value}");
        assert_eq!(action, 0);
        // Knowing the side, the MDP opens the other door forever: 200.
        let mdp = MdpUpperBound::new(&model).unwrap();
        assert!((mdp.value(&model, &1, 0) - 200.0).abs() < 1e-4);
        // A state the vectors lack gets R_max / (1 - gamma).
        assert!((mdp.value(&model, &7, 0) - 200.0).abs() < 1e-9);
    }

    #[test]
    fn the_same_seed_replays_the_same_plan() {
        let model = TigerParams::default().build().unwrap();
        let mut a = Despot::new(&model, config(40)).unwrap();
        let mut b = Despot::new(&model, config(40)).unwrap();
        let b0 = model.start_belief();
        let pa = a.plan(&b0, &mut stream(4, 0, 0)).unwrap();
        let pb = b.plan(&b0, &mut stream(4, 0, 0)).unwrap();
        assert_eq!(
            (pa.action, pa.simulations, pa.value),
            (pb.action, pb.simulations, pb.value)
        );
        assert_eq!(a.last_search(), b.last_search());
        // And planning again from the same stream on the same planner too.
        let pc = a.plan(&b0, &mut stream(4, 0, 0)).unwrap();
        assert_eq!(pa.value, pc.value);
    }

    #[test]
    fn a_lower_bound_that_is_nan_is_an_error() {
        let model = TigerParams::default().build().unwrap();
        struct Nan;
        impl ScenarioLowerBound<Pomdp> for Nan {
            fn value(&self, _: &Pomdp, _: &[Scenario<usize>], _: usize) -> (f64, usize) {
                (f64::NAN, 0)
            }
        }
        let c = config(5);
        let upper = TrivialUpperBound::new(&model, &c).unwrap();
        let mut d = Despot::with_bounds(&model, c, upper, Nan).unwrap();
        let e = d.plan(&model.start_belief(), &mut stream(0, 0, 0)).unwrap_err();
        assert!(matches!(e, pomdp_core::Error::NotFinite { .. }), "{e}");
    }
}
