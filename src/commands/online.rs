//! `pomdp evaluate MODEL --online PLANNER`: Monte Carlo evaluation of an
//! online planner, which plans at every step from its belief.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use indicatif::ProgressBar;
use pomdp_classic::rocksample::RockSampleKnowledge;
use pomdp_core::{Agent, BeliefUpdater, Check, EvaluationConfig, EvaluationReport, ParticleFilter, Pomdp, RngCore};
use pomdp_solvers::online::despot::{
    BlindLowerBound, MdpUpperBound, PolicyLowerBound, ScenarioLowerBound, ScenarioUpperBound, TrivialUpperBound,
};
use pomdp_solvers::online::{
    Despot, DespotParams, MdpValues, PlanTotals, Planner, PlanningAgent, Pomcp, PomcpParams, StepBudget,
};

use crate::cli::{count, limits, seconds_in_a_day};

/// The online planners `--online` names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OnlinePlanner {
    /// POMCP (Silver & Veness 2010).
    Pomcp,
    /// AR-DESPOT (Somani et al. 2013; Ye et al. 2017).
    Despot,
}

/// DESPOT's bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum DespotBounds {
    /// The MDP's values above; the rollout policy's value below.
    Mdp,
    /// `R_max / (1 - gamma)` above; the rollout policy's value below.
    Trivial,
    /// The MDP's values above; the best blind (fixed-action) policy below.
    MdpBlind,
}

/// How the planner's belief is tracked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BeliefKind {
    /// The exact sparse belief update.
    Exact,
    /// A bootstrap particle filter (`--particles`).
    Particles,
}

/// The clock a time per step is measured on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PlanningClock {
    /// Wall-clock time.
    Wall,
    /// The planning thread's CPU time, which other work on the machine
    /// does not shorten.
    Cpu,
}

/// The rollout (default) policy of the planners' simulations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RolloutKind {
    /// Uniformly random actions.
    Random,
    /// The best action of the underlying MDP in the simulated state.
    Mdp,
}

/// The online planners' settings, shared by `evaluate --online` and
/// `bench --online`.
#[derive(Args, Debug, Clone)]
pub struct OnlineArgs {
    /// Planning time per step, in seconds, in (0, 86400] (a day).
    #[arg(
        long,
        value_name = "SECONDS",
        default_value = "1",
        value_parser = seconds_in_a_day,
        conflicts_with = "simulations"
    )]
    pub per_step: Duration,
    /// The clock `--per-step` is measured on.
    #[arg(long, value_enum, default_value_t = PlanningClock::Wall)]
    pub clock: PlanningClock,
    /// A fixed number of simulations (POMCP) or trials (DESPOT) per step
    /// instead of a time, 1 to 1 000 000: the same result on any machine.
    #[arg(long, value_parser = count(limits::SIMULATIONS))]
    pub simulations: Option<usize>,
    /// How the planner tracks its belief.
    #[arg(long, value_enum, default_value_t = BeliefKind::Exact)]
    pub belief: BeliefKind,
    /// Particles of the particle filter (`--belief particles`), 1 to
    /// 1 000 000.
    #[arg(long, default_value_t = 1000, value_parser = count(limits::PARTICLES))]
    pub particles: usize,
    /// Rollout policy (POMCP's rollouts, DESPOT's default policy).
    #[arg(long, value_enum, default_value_t = RolloutKind::Random)]
    pub rollout: RolloutKind,
    /// DESPOT's upper and lower bounds.
    #[arg(long, value_enum, default_value_t = DespotBounds::MdpBlind)]
    pub bounds: DespotBounds,
    /// DESPOT's number of scenarios `K`, 1 to 100 000.
    #[arg(long, default_value_t = 500, value_parser = count(limits::SCENARIOS))]
    pub scenarios: usize,
    /// POMCP's UCB1 exploration constant `c`; by default the range of
    /// discounted returns the model's rewards allow over the search depth.
    #[arg(long)]
    pub exploration: Option<f64>,
    /// POMCP's longest rollout below the tree, in steps, 0 to 1 000 000
    /// (0 values new nodes at 0); unlimited by default.
    #[arg(long, value_parser = count(limits::ROLLOUT_DEPTH))]
    pub rollout_depth: Option<usize>,
    /// POMCP with the domain's knowledge (Silver & Veness 2010, section
    /// 5): only legal actions, preferred ones first, rollouts among them.
    /// For gen:rocksample-*.
    #[arg(long)]
    pub knowledge: bool,
    /// With --knowledge, the visits a preferred action starts with
    /// (n_init), 0 to 1 000 000 [default: 0].
    #[arg(long, value_parser = count(limits::PRIOR_VISITS), requires = "knowledge")]
    pub prior_visits: Option<usize>,
    /// With --knowledge, the value a preferred action starts with (V_init)
    /// [default: 0].
    #[arg(long, requires = "knowledge", allow_negative_numbers = true)]
    pub prior_value: Option<f64>,
}

/// What an online evaluation found: the returns and the planning cost.
pub struct OnlineOutcome {
    pub report: EvaluationReport,
    pub totals: PlanTotals,
}

impl OnlineArgs {
    /// The per-step budget as text: `0.1 s` or `1000 simulations`.
    pub fn budget_label(&self) -> String {
        match self.simulations {
            Some(n) => format!("{n} simulations"),
            None if self.clock == PlanningClock::Cpu => format!("{} CPU s", self.per_step.as_secs_f64()),
            None => format!("{} s", self.per_step.as_secs_f64()),
        }
    }

    /// The per-step budget the flags give.
    pub fn budget(&self) -> Result<StepBudget> {
        Ok(match self.simulations {
            Some(n) => StepBudget::simulations(n)?,
            None if self.clock == PlanningClock::Cpu => {
                StepBudget::cpu_seconds(self.per_step.as_secs_f64()).context("--per-step")?
            }
            None => StepBudget::seconds(self.per_step.as_secs_f64()).context("--per-step")?,
        })
    }
}

/// Sums of the planning totals of every agent, gathered as agents finish.
#[derive(Default)]
struct SharedTotals {
    decisions: AtomicU64,
    simulations: AtomicU64,
    nanos: AtomicU64,
}

impl SharedTotals {
    fn add(&self, t: PlanTotals) {
        self.decisions.fetch_add(t.decisions, Ordering::Relaxed);
        self.simulations.fetch_add(t.simulations, Ordering::Relaxed);
        let nanos = u64::try_from(t.elapsed.as_nanos()).unwrap_or(u64::MAX);
        self.nanos.fetch_add(nanos, Ordering::Relaxed);
    }

    fn get(&self) -> PlanTotals {
        PlanTotals {
            decisions: self.decisions.load(Ordering::Relaxed),
            simulations: self.simulations.load(Ordering::Relaxed),
            elapsed: std::time::Duration::from_nanos(self.nanos.load(Ordering::Relaxed)),
        }
    }
}

/// A planning agent that ticks a progress bar at each finished episode and
/// adds its planning totals to a shared sum when dropped (at the end of its
/// worker thread's share of the episodes).
struct Tracked<'a, A: TotalsOf> {
    inner: A,
    bar: &'a ProgressBar,
    sink: &'a SharedTotals,
    started: bool,
}

trait TotalsOf: Agent {
    fn totals_of(&self) -> PlanTotals;
}

impl<M, F, P> TotalsOf for PlanningAgent<'_, M, F, P>
where
    M: pomdp_core::GenerativePomdp + ?Sized,
    F: pomdp_core::BeliefFilter<M>,
    P: Planner<F::Belief>,
{
    fn totals_of(&self) -> PlanTotals {
        self.totals()
    }
}

impl<A: TotalsOf> Drop for Tracked<'_, A> {
    fn drop(&mut self) {
        self.sink.add(self.inner.totals_of());
    }
}

impl<A: TotalsOf> Agent for Tracked<'_, A> {
    type Belief = A::Belief;

    fn name(&self) -> String {
        self.inner.name()
    }

    fn reset(&mut self, rng: &mut dyn RngCore) -> pomdp_core::Result<()> {
        if self.started {
            self.bar.inc(1);
        }
        self.started = true;
        self.inner.reset(rng)
    }

    fn act(&mut self, rng: &mut dyn RngCore) -> pomdp_core::Result<usize> {
        self.inner.act(rng)
    }

    fn observe(&mut self, action: usize, observation: usize, rng: &mut dyn RngCore) -> pomdp_core::Result<()> {
        self.inner.observe(action, observation, rng)
    }

    fn belief(&self) -> &A::Belief {
        self.inner.belief()
    }
}

/// Evaluates `agent()` on `model` under `params`, with a progress bar and
/// the planners' totals.
fn run_agents<A: TotalsOf>(
    model: &Pomdp,
    params: &EvaluationConfig,
    agent: impl Fn() -> A + Sync,
) -> Result<OnlineOutcome> {
    let bar = crate::cli::progress_bar(params.episodes as u64, "episodes");
    let sink = SharedTotals::default();
    let report = pomdp_core::evaluate_agent(model, params, || Tracked {
        inner: agent(),
        bar: &bar,
        sink: &sink,
        started: false,
    })?;
    bar.finish_and_clear();
    Ok(OnlineOutcome {
        report,
        totals: sink.get(),
    })
}

/// Evaluates the planner the flags name on `model`, whose domain's search
/// knowledge is `knowledge` where it has some.
pub fn evaluate_online(
    model: &Pomdp,
    knowledge: Option<&RockSampleKnowledge>,
    planner: OnlinePlanner,
    args: &OnlineArgs,
    params: &EvaluationConfig,
) -> Result<OnlineOutcome> {
    let budget = args.budget()?;
    let knowledge = match (args.knowledge, knowledge) {
        (false, _) => None,
        (true, _) if planner != OnlinePlanner::Pomcp => bail!("--knowledge is POMCP's (--online pomcp)"),
        (true, Some(k)) => Some(k),
        (true, None) => bail!("--knowledge: this model has no domain knowledge; gen:rocksample-* has"),
    };
    let mdp = match args.rollout {
        RolloutKind::Mdp => Some(MdpValues::new(model, 1e-6).context("the MDP rollout policy")?),
        RolloutKind::Random => None,
    };
    let rollouts = || match &mdp {
        Some(m) => Rollouts::Mdp(m),
        None => Rollouts::Random,
    };
    match planner {
        OnlinePlanner::Pomcp => {
            let config = PomcpParams {
                budget,
                exploration: args.exploration,
                rollout_depth: args.rollout_depth,
                prior_visits: args
                    .prior_visits
                    .map_or(Ok(0), u32::try_from)
                    .context("--prior-visits")?,
                prior_value: args.prior_value.unwrap_or(0.0),
                ..PomcpParams::default()
            }
            .check()?;
            let pomcp = || Pomcp::with_rollout(model, config.clone(), rollouts());
            match knowledge {
                Some(k) => with_filter(model, args, params, || pomcp().with_knowledge(k)),
                None => with_filter(model, args, params, pomcp),
            }
        }
        OnlinePlanner::Despot => {
            let config = DespotParams {
                budget,
                scenarios: args.scenarios,
                ..DespotParams::default()
            }
            .check()?;
            let upper: Box<dyn ScenarioUpperBound<Pomdp> + Sync> = match args.bounds {
                DespotBounds::Mdp | DespotBounds::MdpBlind => {
                    Box::new(MdpUpperBound::new(model).context("the MDP upper bound")?)
                }
                DespotBounds::Trivial => Box::new(TrivialUpperBound::new(model, &config)?),
            };
            let lower: Box<dyn ScenarioLowerBound<Pomdp> + Sync> = match args.bounds {
                DespotBounds::MdpBlind => Box::new(BlindLowerBound::new(model).context("the blind lower bound")?),
                _ => Box::new(PolicyLowerBound::new(rollouts(), &config)),
            };
            // Checked once here, so that the agents' construction cannot fail.
            Despot::with_bounds(model, config.clone(), &*upper, &*lower)?;
            with_filter(model, args, params, || {
                Despot::with_bounds(model, config.clone(), &*upper, &*lower)
                    .unwrap_or_else(|e| unreachable!("checked above: {e}"))
            })
        }
    }
}

/// Runs `planner()` with the belief filter the flags name.
fn with_filter<P>(
    model: &Pomdp,
    args: &OnlineArgs,
    params: &EvaluationConfig,
    planner: impl Fn() -> P + Sync,
) -> Result<OnlineOutcome>
where
    P: Planner<pomdp_core::Belief> + Planner<pomdp_core::ParticleBelief<usize>>,
{
    match args.belief {
        BeliefKind::Exact => run_agents(model, params, || {
            PlanningAgent::new(model, BeliefUpdater::new(model), planner())
        }),
        BeliefKind::Particles => {
            let filter = ParticleFilter::new(args.particles).context("--particles")?;
            run_agents(model, params, || PlanningAgent::new(model, filter.clone(), planner()))
        }
    }
}

/// The rollout policies the CLI offers, as one type.
enum Rollouts<'a> {
    Random,
    Mdp(&'a MdpValues),
}

impl pomdp_solvers::online::Rollout<Pomdp> for Rollouts<'_> {
    fn action(&self, model: &Pomdp, state: &usize, depth: usize, rng: &mut dyn RngCore) -> usize {
        match self {
            Rollouts::Random => pomdp_solvers::online::RandomRollout.action(model, state, depth, rng),
            Rollouts::Mdp(m) => m.action(model, state, depth, rng),
        }
    }
}
