//! Online planners: plan at every step from the current belief, on any
//! [`GenerativePomdp`].
//!
//! | planner | algorithm |
//! |---|---|
//! | [`Pomcp`] | POMCP: UCT over histories with particle beliefs (Silver & Veness, "Monte-Carlo Planning in Large POMDPs", NIPS 2010) |
//! | [`Despot`] | AR-DESPOT: anytime regularised search over K sampled scenarios (Somani, Ye, Hsu & Lee, NIPS 2013; Ye, Somani, Hsu & Lee, JAIR 58, 2017) |
//!
//! A planner implements [`Planner`]: from a belief it returns an action
//! within a [`StepBudget`], a number of simulations or a time per step.
//! [`PlanningAgent`] pairs it with a belief filter (a
//! [`ParticleFilter`](pomdp_core::ParticleFilter) or, on an explicit model,
//! the exact updater) into an [`Agent`] that the simulator and
//! [`pomdp_core::evaluate_agent`] run. Planning is single-threaded and draws
//! only from the stream it is given, so with a simulation budget a seed
//! gives the same episodes on any number of threads; evaluations run
//! episodes in parallel.

use std::time::{Duration, Instant};

use pomdp_core::{Agent, BeliefFilter, GenerativePomdp, InvalidParameter, RngCore};
use rand::Rng;

use crate::error::{Error, Result};

pub mod despot;
pub mod pomcp;

pub use despot::{Despot, DespotConfig, DespotParams};
pub use pomcp::{Pomcp, PomcpConfig, PomcpParams};

/// How much planning each decision gets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepBudget {
    /// A fixed number of simulations (POMCP) or trials (DESPOT): the same
    /// plan on any machine, for tests and seeded comparisons.
    Simulations(usize),
    /// A wall-clock time per decision.
    Time(Duration),
    /// A CPU time of the planning thread per decision: unlike
    /// [`StepBudget::Time`], it is not shortened when other work shares
    /// the machine, which makes comparisons with planners that budget CPU
    /// time fair.
    CpuTime(Duration),
}

impl StepBudget {
    /// A budget of `n` simulations per step; at least 1.
    pub fn simulations(n: usize) -> Result<Self> {
        if n == 0 {
            return Err(bad("budget", "needs at least one simulation per step".into()));
        }
        Ok(Self::Simulations(n))
    }

    /// A budget of `seconds` per step: finite, positive, at most a day.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_solvers::online::StepBudget;
    ///
    /// assert!(StepBudget::seconds(0.1).is_ok());
    /// assert!(StepBudget::seconds(f64::NAN).is_err());
    /// assert!(StepBudget::seconds(0.0).is_err());
    /// ```
    pub fn seconds(seconds: f64) -> Result<Self> {
        if !(seconds.is_finite() && seconds > 0.0 && seconds <= 86_400.0) {
            return Err(bad(
                "per-step",
                format!("{seconds} s is not a time per step in (0, 86400]"),
            ));
        }
        Ok(Self::Time(Duration::from_secs_f64(seconds)))
    }

    /// A budget of `seconds` of the planning thread's CPU time per step:
    /// finite, positive, at most a day.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_solvers::online::StepBudget;
    ///
    /// assert!(matches!(StepBudget::cpu_seconds(0.1), Ok(StepBudget::CpuTime(_))));
    /// assert!(StepBudget::cpu_seconds(-1.0).is_err());
    /// ```
    pub fn cpu_seconds(seconds: f64) -> Result<Self> {
        match Self::seconds(seconds)? {
            Self::Time(t) => Ok(Self::CpuTime(t)),
            other => Ok(other),
        }
    }

    /// The time a time budget allows, `None` for a simulation count.
    pub fn time(&self) -> Option<Duration> {
        match self {
            Self::Simulations(_) => None,
            Self::Time(t) | Self::CpuTime(t) => Some(*t),
        }
    }

    /// A clock for one decision under this budget.
    pub(crate) fn start(&self) -> Deadline {
        Deadline {
            started: Instant::now(),
            cpu_started: matches!(self, Self::CpuTime(_)).then(cpu_time::ThreadTime::now),
            budget: *self,
        }
    }
}

/// The budget of one decision, started.
pub(crate) struct Deadline {
    started: Instant,
    /// The thread's CPU clock at the start, for a CPU-time budget.
    cpu_started: Option<cpu_time::ThreadTime>,
    budget: StepBudget,
}

impl Deadline {
    /// True when `done` simulations exhaust the budget. A time budget
    /// always allows the first simulation, so that every decision rests on
    /// at least one.
    pub(crate) fn exhausted(&self, done: usize) -> bool {
        match self.budget {
            StepBudget::Simulations(n) => done >= n,
            StepBudget::Time(t) | StepBudget::CpuTime(t) => done > 0 && self.elapsed() >= t,
        }
    }

    /// Time since the decision started: the thread's CPU time under a
    /// CPU-time budget, wall-clock time otherwise.
    pub(crate) fn elapsed(&self) -> Duration {
        match &self.cpu_started {
            Some(cpu) => cpu.elapsed(),
            None => self.started.elapsed(),
        }
    }
}

pub(crate) fn bad(name: &'static str, message: String) -> Error {
    Error::InvalidParameter(InvalidParameter { name, message })
}

/// What one decision cost and found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plan {
    /// The action chosen.
    pub action: usize,
    /// Simulations (POMCP) or trials (DESPOT) run for it.
    pub simulations: usize,
    /// Time spent planning.
    pub elapsed: Duration,
    /// The planner's estimate of the value of the chosen action at the
    /// belief (POMCP: the mean return of its simulations; DESPOT: the
    /// root's lower bound).
    pub value: f64,
}

/// An online planner: an action for a belief of type `B`, planned within
/// the planner's budget.
pub trait Planner<B> {
    /// A short name for reports, e.g. `pomcp`.
    fn name(&self) -> String;

    /// Plans from `belief` and returns the action with its cost.
    fn plan(&mut self, belief: &B, rng: &mut dyn RngCore) -> pomdp_core::Result<Plan>;
}

/// The default policy of rollouts (POMCP) and of lower bounds (DESPOT):
/// an action for a simulated state at a depth below the tree.
///
/// It sees the state, which the real agent does not: rollouts are value
/// estimates, not the policy that is executed.
pub trait Rollout<M: GenerativePomdp + ?Sized>: Sync {
    /// The action to simulate in `state`, `depth` steps below the root.
    fn action(&self, model: &M, state: &M::State, depth: usize, rng: &mut dyn RngCore) -> usize;
}

/// Uniformly random rollouts: the default.
#[derive(Debug, Clone, Copy, Default)]
pub struct RandomRollout;

impl<M: GenerativePomdp + ?Sized> Rollout<M> for RandomRollout {
    fn action(&self, model: &M, _state: &M::State, _depth: usize, rng: &mut dyn RngCore) -> usize {
        rng.random_range(0..model.num_actions())
    }
}

/// A closure `(model, state, depth, rng) -> action` is a rollout policy.
impl<M, F> Rollout<M> for F
where
    M: GenerativePomdp + ?Sized,
    F: Fn(&M, &M::State, usize, &mut dyn RngCore) -> usize + Sync,
{
    fn action(&self, model: &M, state: &M::State, depth: usize, rng: &mut dyn RngCore) -> usize {
        self(model, state, depth, rng)
    }
}

/// The action values `Q(s, a)` of an explicit model's underlying MDP
/// (the states observed), from QMDP's value iteration to a precision: an
/// upper bound on every belief's value (`max_a Q(s, a)` per state), and a
/// rollout policy that takes the MDP's best action in the simulated state.
///
/// # Examples
///
/// ```
/// use pomdp_classic::tiger::TigerParams;
/// use pomdp_solvers::online::MdpValues;
///
/// let model = TigerParams::default().build()?;
/// let mdp = MdpValues::new(&model, 1e-9)?;
/// // Knowing the tiger's side, open the other door every step: 10 / (1 - 0.95).
/// assert!((mdp.value(0) - 200.0).abs() < 1e-6);
/// assert_eq!(model.actions().name(mdp.best_action(0)), "open-right");
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct MdpValues {
    /// `Q(., a)` for each action `a`, over the states.
    q: Vec<Vec<f64>>,
}

impl MdpValues {
    /// QMDP's vectors for `model`, iterated until within `precision` of
    /// the fixed point; [`Error::NeedsHorizon`] for an undiscounted model.
    pub fn new(model: &pomdp_core::Pomdp, precision: f64) -> Result<Self> {
        let mut qmdp = crate::Qmdp::new(model, model.start_belief(), crate::Horizon::Infinite, precision)?;
        crate::bounds::run_within(&mut qmdp, &crate::run::Budget::unlimited())?;
        Ok(Self {
            q: qmdp.q_vectors().to_vec(),
        })
    }

    /// `max_a Q(s, a)`: the value of `state` with the state known.
    pub fn value(&self, state: usize) -> f64 {
        self.q.iter().map(|qa| qa[state]).fold(f64::NEG_INFINITY, f64::max)
    }

    /// The first action of largest `Q(state, a)`.
    pub fn best_action(&self, state: usize) -> usize {
        let mut best = 0;
        for (a, qa) in self.q.iter().enumerate() {
            if qa[state] > self.q[best][state] {
                best = a;
            }
        }
        best
    }
}

/// Rollouts that take the MDP's best action in the simulated state.
impl Rollout<pomdp_core::Pomdp> for MdpValues {
    fn action(&self, _model: &pomdp_core::Pomdp, state: &usize, _depth: usize, _rng: &mut dyn RngCore) -> usize {
        self.best_action(*state)
    }
}

/// The number of steps after which `gamma^d` falls below `epsilon`, capped
/// at `max`: how deep planners search and roll out. An undiscounted model
/// gets `max`.
pub(crate) fn horizon_depth(discount: f64, epsilon: f64, max: usize) -> usize {
    if discount >= 1.0 {
        return max;
    }
    let d = (epsilon.ln() / discount.ln()).ceil();
    if d.is_finite() && d >= 1.0 {
        (d as usize).min(max)
    } else {
        1
    }
}

/// Totals over an agent's decisions, for throughput figures.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PlanTotals {
    /// Decisions planned.
    pub decisions: u64,
    /// Simulations (or trials) over all decisions.
    pub simulations: u64,
    /// Planning time over all decisions.
    pub elapsed: Duration,
}

impl PlanTotals {
    /// Simulations per second of planning; 0 before any planning.
    pub fn simulations_per_second(&self) -> f64 {
        let t = self.elapsed.as_secs_f64();
        if t > 0.0 { self.simulations as f64 / t } else { 0.0 }
    }
}

/// An online planner and a belief filter as one [`Agent`]: at each step it
/// plans from the filter's belief, and after the observation it updates
/// the belief with the filter.
///
/// # Examples
///
/// POMCP on Tiger with the exact belief, 2 000 simulations per step:
///
/// ```
/// use pomdp_classic::tiger::TigerParams;
/// use pomdp_core::{BeliefUpdater, Check, EvaluationParams, evaluate_agent};
/// use pomdp_solvers::online::{PlanningAgent, Pomcp, PomcpParams, StepBudget};
///
/// let model = TigerParams::default().build()?;
/// let config = PomcpParams { budget: StepBudget::simulations(2_000)?, ..PomcpParams::default() }.check()?;
/// let params = EvaluationParams { episodes: 20, horizon: 10, seed: 1 }.check()?;
/// let report = evaluate_agent(&model, &params, || {
///     PlanningAgent::new(&model, BeliefUpdater::new(&model), Pomcp::new(&model, config.clone()))
/// })?;
/// // Listening until sure beats opening a door at every step, which
/// // earns (10 - 100) / 2 = -45 a step on average.
/// assert!(report.ci95.0 > -45.0, "{report:?}");
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct PlanningAgent<'m, M: GenerativePomdp + ?Sized, F: BeliefFilter<M>, P> {
    model: &'m M,
    filter: F,
    planner: P,
    belief: Option<F::Belief>,
    totals: PlanTotals,
    last: Option<Plan>,
}

impl<'m, M, F, P> PlanningAgent<'m, M, F, P>
where
    M: GenerativePomdp + ?Sized,
    F: BeliefFilter<M>,
    P: Planner<F::Belief>,
{
    /// The agent that plans with `planner` on the belief `filter` keeps.
    pub fn new(model: &'m M, filter: F, planner: P) -> Self {
        Self {
            model,
            filter,
            planner,
            belief: None,
            totals: PlanTotals::default(),
            last: None,
        }
    }

    /// Totals over every decision since the agent was made (across
    /// episodes).
    pub fn totals(&self) -> PlanTotals {
        self.totals
    }

    /// The last decision's plan.
    pub fn last_plan(&self) -> Option<Plan> {
        self.last
    }
}

impl<M, F, P> Agent for PlanningAgent<'_, M, F, P>
where
    M: GenerativePomdp + ?Sized,
    F: BeliefFilter<M>,
    P: Planner<F::Belief>,
{
    type Belief = F::Belief;

    fn name(&self) -> String {
        self.planner.name()
    }

    fn reset(&mut self, rng: &mut dyn RngCore) -> pomdp_core::Result<()> {
        self.belief = Some(self.filter.initial_belief(self.model, rng)?);
        Ok(())
    }

    fn act(&mut self, rng: &mut dyn RngCore) -> pomdp_core::Result<usize> {
        let belief = self
            .belief
            .as_ref()
            .ok_or_else(|| pomdp_core::Error::Belief("the agent was asked to act before Agent::reset".into()))?;
        let plan = self.planner.plan(belief, rng)?;
        self.totals.decisions += 1;
        self.totals.simulations += plan.simulations as u64;
        self.totals.elapsed += plan.elapsed;
        self.last = Some(plan);
        Ok(plan.action)
    }

    fn observe(&mut self, action: usize, observation: usize, rng: &mut dyn RngCore) -> pomdp_core::Result<()> {
        let belief = self
            .belief
            .as_ref()
            .ok_or_else(|| pomdp_core::Error::Belief("the agent was told an observation before Agent::reset".into()))?;
        let next = self.filter.update(self.model, belief, action, observation, rng)?;
        self.belief = Some(next);
        Ok(())
    }

    fn belief(&self) -> &F::Belief {
        self.belief
            .as_ref()
            .expect("PlanningAgent::belief called before Agent::reset")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_is_where_the_discount_falls_below_epsilon() {
        // 0.95^d < 0.01 first at d = 90 (0.95^89 = 0.0104, 0.95^90 = 0.0099).
        assert_eq!(horizon_depth(0.95, 0.01, 1000), 90);
        assert_eq!(horizon_depth(0.95, 0.01, 50), 50);
        assert_eq!(horizon_depth(1.0, 0.01, 70), 70);
    }

    #[test]
    fn budgets_are_checked() {
        assert!(StepBudget::simulations(0).is_err());
        for s in [0.0, -1.0, f64::INFINITY, f64::NAN, 1e19] {
            assert!(StepBudget::seconds(s).is_err(), "{s}");
        }
        let d = StepBudget::simulations(3).unwrap().start();
        assert!(!d.exhausted(2) && d.exhausted(3));
        // A time budget lets the first simulation run however short it is.
        let t = StepBudget::seconds(1e-9).unwrap().start();
        assert!(!t.exhausted(0));
    }
}
