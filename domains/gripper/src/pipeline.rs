//! The offline grasp pipeline, callable from Rust: the observation model,
//! the Monte Carlo estimate, the POMDP, offline solves, and closed-loop
//! trials of every policy against hand-written rules and the oracle on the
//! same fresh scenes (see `docs/grasp-domain.md`, "The pipeline").
//!
//! ```no_run
//! use pomdp_core::Check;
//! use pomdp_gripper::pipeline::{PipelineOptions, prepare, run_suite, NoProgress};
//! use pomdp_gripper::{GripperConfig, SensorSuite};
//!
//! let config = GripperConfig::default_config()?;
//! let options = PipelineOptions::from_config(&config)?.check()?;
//! let prepared = prepare(&config, &options, &NoProgress)?;
//! let run = run_suite(&prepared, SensorSuite::JointAngles, &options, &NoProgress)?;
//! let best = run.best_policy_row().expect("the default run solves POMDPs");
//! println!("{}: {:.3}", best.trials.name, best.trials.success_rate);
//! # Ok::<(), pomdp_gripper::Error>(())
//! ```
//!
//! Two models can be built:
//! - `position` (the default): the position-aware POMDP of
//!   [`crate::position_model`], estimated with exploring starts;
//! - `paper`: the paper's fourteen contact states of the right finger (and
//!   the split model with No Contact told apart by where the object is),
//!   estimated by [`crate::estimation`], kept as the comparison the new
//!   model has to beat.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use pomdp_core::{Check, EvaluationParams, Pomdp, checked, evaluate};
use pomdp_solvers::{
    AlphaVectorPolicy, SolveReport, SolverConfig, SolverKind, SolverSettings, Termination, configure, solve,
};
use serde::Serialize;

use crate::builder::{GraspDynamics, build_pomdp};
use crate::config::GripperConfig;
use crate::controllers::{
    BeliefController, GraspController, GraspImmediately, ObservationEncoder, Oracle, RightFingerReading,
    ScriptedDescent, TactileSearch,
};
use crate::error::{Error, Result};
use crate::estimation::{GraspEstimate, estimate};
use crate::exploration::{Exploration, explore};
use crate::finger_readings::ReadingClasses;
use crate::observation::ObservationModel;
use crate::position_grid::PositionGrid;
use crate::position_model::{ObservationSource, PositionModel, build_position_model, start_distribution};
use crate::sensors::{SensorSuite, SuiteObservations};
use crate::states::GraspState;
use crate::trials::{EpisodeResult, TrialSetup, TrialSummary, summarise};
use pomdp_core::InvalidParameter;

/// Which abstraction the POMDP uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModelKind {
    /// Where the object lies relative to the hand, seen by both fingers.
    Position,
    /// The paper's fourteen contact states of the right finger.
    Paper,
}

impl ModelKind {
    /// The model's name on the command line (`--model`): `position` or
    /// `paper`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Position => "position",
            Self::Paper => "paper",
        }
    }

    /// The model of a name; an unknown name is an error naming the field
    /// `model`.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_gripper::pipeline::ModelKind;
    ///
    /// assert_eq!(ModelKind::from_name("paper")?, ModelKind::Paper);
    /// assert_eq!("position".parse::<ModelKind>()?.name(), "position");
    /// assert!(ModelKind::from_name("contact").is_err());
    /// # Ok::<(), pomdp_gripper::Error>(())
    /// ```
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "position" => Ok(Self::Position),
            "paper" => Ok(Self::Paper),
            _ => Err(Error::InvalidConfig(InvalidParameter {
                name: "model",
                message: format!("unknown model `{name}`; expected position or paper"),
            })),
        }
    }
}

impl std::str::FromStr for ModelKind {
    type Err = Error;

    fn from_str(name: &str) -> Result<Self> {
        Self::from_name(name)
    }
}

/// Episodes of the Monte Carlo evaluation of a policy inside its own POMDP,
/// each over the trials' `max_steps`.
pub const MODEL_EPISODES: usize = 4000;

/// What the pipeline builds and solves, before checking (with
/// [`Check::check`] into a [`PipelineConfig`]).
#[derive(Debug, Clone)]
pub struct PipelineOptions {
    /// The abstraction of the POMDP (the position model by default).
    pub model: ModelKind,
    /// Where the position model's `P(classes | s')` comes from; the paper's
    /// model takes only [`ObservationSource::Analytic`].
    pub observations: ObservationSource,
    /// The offline solvers with their parameters, each giving one policy
    /// row; at least one, and each must give a policy.
    pub solvers: Vec<SolverSettings>,
    /// Wall-clock budget of each solve, in seconds, in (0, 86400].
    pub time_limit: f64,
    /// Set from elsewhere (a Ctrl-C handler) to stop the solves; each keeps
    /// its best policy so far.
    pub stop: Option<Arc<AtomicBool>>,
}

impl PipelineOptions {
    /// The options of a configuration's `solve` section, on the position
    /// model with the analytic observations.
    pub fn from_config(config: &GripperConfig) -> Result<Self> {
        let solve = &config.params.solve;
        let kinds = solve
            .solvers
            .iter()
            .map(|s| s.parse::<SolverKind>())
            .collect::<std::result::Result<Vec<_>, _>>()?;
        Ok(Self {
            model: ModelKind::Position,
            observations: ObservationSource::Analytic,
            solvers: configure(&kinds, solve.set.iter().map(String::as_str))?,
            time_limit: solve.time_limit,
            stop: None,
        })
    }
}

checked! {
    /// Checked [`PipelineOptions`]: each solver's parameters checked too.
    #[derive(Debug, Clone)]
    pub struct PipelineConfig(CheckedPipelineParts);
}

/// The parts of [`PipelineConfig`], read through it: the fields of
/// [`PipelineOptions`] once checked.
#[derive(Debug, Clone)]
pub struct CheckedPipelineParts {
    /// The abstraction of the POMDP.
    pub model: ModelKind,
    /// Where the position model's `P(classes | s')` comes from.
    pub observations: ObservationSource,
    /// The checked solvers, each giving one policy row.
    pub solvers: Vec<SolverConfig>,
    /// Wall-clock budget of each solve, in seconds, in (0, 86400].
    pub time_limit: f64,
    /// Set from elsewhere to stop the solves; each keeps its best policy.
    pub stop: Option<Arc<AtomicBool>>,
}

impl Check for PipelineOptions {
    type Checked = PipelineConfig;
    type Error = Error;

    fn check(self) -> Result<PipelineConfig> {
        let invalid =
            |field: &'static str, message: String| Error::InvalidConfig(InvalidParameter { name: field, message });
        if !(self.time_limit > 0.0 && self.time_limit <= 86_400.0) {
            return Err(invalid(
                "time_limit",
                format!("{} s is not in (0, 86400]", self.time_limit),
            ));
        }
        if self.solvers.is_empty() {
            return Err(invalid("solvers", "give at least one solver".into()));
        }
        if let Some(k) = self
            .solvers
            .iter()
            .map(SolverSettings::kind)
            .find(|k| !k.gives_policy())
        {
            return Err(invalid(
                "solvers",
                format!("{k} gives a bound, not a policy; choose greedy, qmdp, pbvi, perseus or hsvi"),
            ));
        }
        if self.model == ModelKind::Paper && self.observations != ObservationSource::Analytic {
            return Err(invalid(
                "observations",
                "the paper's model uses the analytic P(o|s); empirical and mixed are for the position model".into(),
            ));
        }
        let solvers = self
            .solvers
            .into_iter()
            .map(Check::check)
            .collect::<std::result::Result<Vec<_>, _>>()?;
        Ok(PipelineConfig::from_checked(CheckedPipelineParts {
            model: self.model,
            observations: self.observations,
            solvers,
            time_limit: self.time_limit,
            stop: self.stop,
        }))
    }
}

/// Reports the pipeline's progress: stages with a known amount of work.
/// Every method does nothing by default; the calls may come from any
/// thread.
pub trait PipelineProgress: Sync {
    /// A stage starts with `total` units of work (0 when unknown).
    fn stage(&self, _name: &str, _total: u64) {}
    /// `done` units of the current stage are finished.
    fn advance(&self, _done: u64) {}
    /// A line worth telling the user.
    fn note(&self, _message: &str) {}
}

/// Reports nothing.
pub struct NoProgress;

impl PipelineProgress for NoProgress {}

/// The estimate behind the models.
#[derive(Debug, Clone)]
pub enum Estimate {
    /// The position model's exploring-start estimate.
    Position {
        /// The grid of the configuration's `position` section.
        grid: PositionGrid,
        /// The counts over the grid's cells.
        exploration: Box<Exploration>,
        /// The scene distribution's starting cells: a distribution over the
        /// grid from [`START_DRAWS`] scenes.
        start: Vec<f64>,
    },
    /// The paper model's estimate over the fourteen (and fifteen) labels.
    Paper(Box<GraspEstimate>),
}

/// What every suite's run shares: the configuration, the joint-angle model
/// and the estimate.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// The configuration everything was built from.
    pub config: GripperConfig,
    /// The analytic joint-angle model `P(o | s)` of the fourteen states.
    pub joints: ObservationModel,
    /// The estimate of the chosen model.
    pub estimate: Estimate,
    /// Wall-clock time of the estimate, in seconds.
    pub estimate_seconds: f64,
}

/// Builds the observation model and runs the estimate of `options.model`:
/// the exploring-start estimate and the start distribution for the
/// position model, the paper model's Monte Carlo estimate otherwise (steps
/// 1 and 2 of `docs/grasp-domain.md`, "The pipeline"). This is the slow
/// part shared by every sensor suite.
pub fn prepare(config: &GripperConfig, options: &PipelineConfig, progress: &dyn PipelineProgress) -> Result<Prepared> {
    let started = Instant::now();
    let joints = ObservationModel::build(config);
    progress.note(&format!(
        "observation model: 14 states x {} cells in {:.2} s",
        joints.num_observations(),
        started.elapsed().as_secs_f64()
    ));
    let p = &config.params;
    let started = Instant::now();
    let estimate = match options.model {
        ModelKind::Position => {
            let grid = PositionGrid::new(&p.position, p.actions.step)?;
            progress.stage("exploring-start episodes", 0);
            let exploration = explore(config, &grid, &p.exploration, &|done, _| progress.advance(done as u64));
            let start = start_distribution(config, &grid, &p.scenes, p.exploration.seed, START_DRAWS)?;
            Estimate::Position {
                grid,
                exploration: Box::new(exploration),
                start,
            }
        }
        ModelKind::Paper => {
            progress.stage("scenes simulated", p.estimation.scenes as u64);
            let e = estimate(config, &p.scenes, &p.actions, &p.estimation, &|done| {
                progress.advance(done as u64)
            })?;
            Estimate::Paper(Box::new(e))
        }
    };
    Ok(Prepared {
        config: config.clone(),
        joints,
        estimate,
        estimate_seconds: started.elapsed().as_secs_f64(),
    })
}

/// Scenes drawn for the start distribution of the position model (with the
/// exploration's seed, not the trials').
pub const START_DRAWS: usize = 20_000;

/// A solved policy.
#[derive(Debug, Clone)]
pub struct SolvedPolicy {
    /// The row's name: the solver's, with the model's suffix.
    pub name: String,
    /// Which of the suite's models it solves (an index into
    /// [`SuiteRun::models`]).
    pub model: usize,
    /// The policy, as alpha vectors.
    pub policy: AlphaVectorPolicy,
    /// The solver's report: time, bounds at b0, why it stopped.
    pub report: SolveReport,
}

/// One row of the results table.
#[derive(Debug, Clone, Serialize)]
pub struct PolicyRow {
    /// The row's trials in the simulator, its name included.
    #[serde(flatten)]
    pub trials: TrialSummary,
    /// Whether the row is a POMDP policy (else a rule or the oracle).
    pub pomdp: bool,
    /// Seconds to solve (POMDP policies only).
    pub solve_seconds: Option<f64>,
    /// The solver's lower bound on the value at b0, where it has one.
    pub lower_bound: Option<f64>,
    /// The solver's upper bound on the value at b0, where it has one.
    pub upper_bound: Option<f64>,
    /// The policy's discounted return inside its own POMDP over the trials'
    /// step budget (Monte Carlo over [`MODEL_EPISODES`] episodes), with its
    /// 95 % interval; POMDP policies only.
    pub model_return: Option<(f64, (f64, f64))>,
}

impl PolicyRow {
    /// `(simulator - model) / |model|`, the relative difference between the
    /// mean discounted return in the simulator and in the model, where the
    /// row has a model return.
    pub fn model_disagreement(&self) -> Option<f64> {
        self.model_return
            .map(|(m, _)| (self.trials.mean_discounted_return - m) / m.abs().max(1e-9))
    }
}

/// A named POMDP built for a suite.
#[derive(Debug, Clone)]
pub struct SuiteModel {
    /// The model's name, also its file's stem: `grasp-position`, or `grasp`
    /// and `grasp-split` for the paper's.
    pub name: String,
    /// The POMDP.
    pub pomdp: Pomdp,
}

/// Everything one suite's run produced.
#[derive(Debug, Clone)]
pub struct SuiteRun {
    /// The configuration of the run.
    pub config: GripperConfig,
    /// The sensor suite both fingers read.
    pub suite: SensorSuite,
    /// The POMDPs solved: the position model, or the paper's and its split
    /// variant.
    pub models: Vec<SuiteModel>,
    /// The position model with its map from states to cells (position
    /// model only).
    pub position: Option<PositionModel>,
    /// Each finger's reading classes under the suite.
    pub classes: ReadingClasses,
    /// The solved policies, in row order after the [`RULE_ROWS`] rules.
    pub policies: Vec<SolvedPolicy>,
    /// The results table: the oracle, the rules, then the POMDP policies.
    pub rows: Vec<PolicyRow>,
    /// Every episode of every row, in row order and scene order.
    pub episodes: Vec<Vec<EpisodeResult>>,
}

impl SuiteRun {
    /// The POMDP policy row with the highest success rate (the first on a
    /// tie).
    pub fn best_policy_row(&self) -> Option<&PolicyRow> {
        self.rows
            .iter()
            .filter(|r| r.pomdp)
            .fold(None, |best: Option<&PolicyRow>, r| match best {
                Some(b) if b.trials.successes >= r.trials.successes => Some(b),
                _ => Some(r),
            })
    }

    /// The rule row (tactile search, scripted descent, grasp at once) with
    /// the highest success rate (the first on a tie).
    pub fn best_rule_row(&self) -> Option<&PolicyRow> {
        self.rows
            .iter()
            .filter(|r| !r.pomdp && r.trials.name != ORACLE)
            .fold(None, |best: Option<&PolicyRow>, r| match best {
                Some(b) if b.trials.successes >= r.trials.successes => Some(b),
                _ => Some(r),
            })
    }

    /// The controllers of this run, in row order: the oracle and the rules,
    /// then the POMDP policies.
    pub fn controllers(&self) -> Vec<Box<dyn GraspController + '_>> {
        let encoder: &dyn ObservationEncoder = if self.position.is_some() {
            &self.classes
        } else {
            &RightFingerReading
        };
        controllers(&self.config, &self.classes, &self.models, &self.policies, encoder)
    }
}

/// The oracle's row name.
pub const ORACLE: &str = "oracle";

/// How far above the resting-tip line the oracle brings the object's
/// centre before grasping: inside the band where every size of the default
/// scenes is held when centred (see `docs/grasp-domain.md`).
pub const ORACLE_GRASP_HEIGHT: f64 = 0.030;

/// The tactile rule's settings for a configuration: grasp once the hand is
/// as deep as an object of the mean starting depth needs to sit at the
/// oracle's grasp height; lift two steps and move four over.
fn tactile_rule<'a>(config: &GripperConfig, classes: &'a ReadingClasses) -> TactileSearch<'a> {
    let s = &config.params.scenes;
    let mean_depth = 0.5 * (s.gap_below_tips.0 + s.gap_below_tips.1) + 0.25 * (s.size.0 + s.size.1);
    let step = config.params.actions.step;
    TactileSearch {
        classes,
        grasp_depth: ((mean_depth + ORACLE_GRASP_HEIGHT) / step).round() as i32,
        lift: 2,
        over: 4,
    }
}

/// The oracle and the hand-written rules, in row order: the oracle, tactile
/// search, scripted descent and grasping at once ([`RULE_ROWS`] rows), with
/// the settings the pipeline uses for this configuration.
pub fn rule_controllers<'a>(
    config: &'a GripperConfig,
    classes: &'a ReadingClasses,
) -> Vec<Box<dyn GraspController + 'a>> {
    vec![
        Box::new(Oracle {
            step: config.params.actions.step,
            grasp_height: ORACLE_GRASP_HEIGHT,
        }),
        Box::new(tactile_rule(config, classes)),
        Box::new(ScriptedDescent {
            classes,
            max_descents: config.params.trials.max_steps.saturating_sub(1),
        }),
        Box::new(GraspImmediately),
    ]
}

fn controllers<'a>(
    config: &'a GripperConfig,
    classes: &'a ReadingClasses,
    models: &'a [SuiteModel],
    policies: &'a [SolvedPolicy],
    encoder: &'a dyn ObservationEncoder,
) -> Vec<Box<dyn GraspController + 'a>> {
    let mut out = rule_controllers(config, classes);
    for p in policies {
        out.push(Box::new(BeliefController {
            name: p.name.clone(),
            model: &models[p.model].pomdp,
            policy: &p.policy,
            encoder,
        }));
    }
    out
}

/// Rows before the POMDP policies: the oracle and the three rules.
pub const RULE_ROWS: usize = 4;

fn solve_one(
    model: &Pomdp,
    solver: &SolverConfig,
    options: &PipelineConfig,
) -> Result<(AlphaVectorPolicy, SolveReport)> {
    let mut solver = solver.build(model, None)?;
    let termination = Termination {
        time_limit: Some(Duration::from_secs_f64(options.time_limit)),
        stop: options.stop.clone(),
        ..Termination::default()
    }
    .check()?;
    let solution = solve(solver.as_mut(), &termination, &mut [])?;
    Ok((solution.policy, solution.report))
}

/// The suite's POMDPs from the estimate: the position model, or the paper's
/// fourteen-state model and its split variant.
pub fn build_models(
    prepared: &Prepared,
    classes: &ReadingClasses,
    observations: ObservationSource,
) -> Result<(Vec<SuiteModel>, Option<PositionModel>)> {
    let config = &prepared.config;
    let suite = classes.suite;
    Ok(match &prepared.estimate {
        Estimate::Position {
            grid,
            exploration,
            start,
        } => {
            let m = build_position_model(config, grid, exploration, classes, observations, start)?;
            (
                vec![SuiteModel {
                    name: "grasp-position".into(),
                    pomdp: m.pomdp.clone(),
                }],
                Some(m),
            )
        }
        Estimate::Paper(estimate) => {
            let observations = SuiteObservations::new(&prepared.joints, suite);
            let paper = |split: bool| -> Result<Pomdp> {
                let (states, transitions, rewards) = if split {
                    (
                        GraspState::split_states(),
                        &estimate.split.transitions,
                        &estimate.split.rewards,
                    )
                } else {
                    (GraspState::paper_states(), &estimate.transitions, &estimate.rewards)
                };
                build_pomdp(
                    &observations,
                    &states,
                    &GraspDynamics {
                        discount: config.params.discount,
                        transitions: transitions.clone(),
                        rewards: rewards.clone(),
                        start: None,
                    },
                )
            };
            (
                vec![
                    SuiteModel {
                        name: "grasp".into(),
                        pomdp: paper(false)?,
                    },
                    SuiteModel {
                        name: "grasp-split".into(),
                        pomdp: paper(true)?,
                    },
                ],
                None,
            )
        }
    })
}

/// Builds a suite's models, solves them, and runs the trials of every
/// policy, rule and the oracle on the same scenes (steps 3 to 5 of
/// `docs/grasp-domain.md`, "The pipeline"). Every solver solves the first
/// model; on the paper's, the last solver also solves the split model (row
/// `<solver>-split`). Each POMDP policy is also evaluated in its own model
/// ([`PolicyRow::model_return`]).
pub fn run_suite(
    prepared: &Prepared,
    suite: SensorSuite,
    options: &PipelineConfig,
    progress: &dyn PipelineProgress,
) -> Result<SuiteRun> {
    let config = &prepared.config;
    let classes = ReadingClasses::new(&prepared.joints, suite);
    let (models, position) = build_models(prepared, &classes, options.observations)?;
    // Every solver on the first model; on the paper's, the split model
    // with the last solver too.
    let mut jobs: Vec<(usize, &SolverConfig, String)> = options
        .solvers
        .iter()
        .map(|s| (0, s, s.kind().name().to_string()))
        .collect();
    if models.len() > 1
        && let Some(last) = options.solvers.last()
    {
        jobs.push((1, last, format!("{}-split", last.kind())));
    }
    let mut policies = Vec::new();
    for (m, solver, name) in jobs {
        progress.note(&format!(
            "solving the {} POMDP ({} states, {} observations) with {}",
            models[m].name,
            models[m].pomdp.num_states(),
            models[m].pomdp.num_observations(),
            solver.kind()
        ));
        let (policy, report) = solve_one(&models[m].pomdp, solver, options)?;
        policies.push(SolvedPolicy {
            name,
            model: m,
            policy,
            report,
        });
    }
    let mut run = SuiteRun {
        config: config.clone(),
        suite,
        models,
        position,
        classes,
        policies,
        rows: Vec::new(),
        episodes: Vec::new(),
    };
    let setup = TrialSetup { config, suite };
    let max_steps = config.params.trials.max_steps;
    let mut rows = Vec::new();
    let mut episodes = Vec::new();
    {
        let controllers = run.controllers();
        let per = config.params.trials.episodes as u64;
        progress.stage("trial episodes", per * controllers.len() as u64);
        let done = std::sync::atomic::AtomicU64::new(0);
        for (k, controller) in controllers.iter().enumerate() {
            let results = setup.run(controller.as_ref(), &|| {
                progress.advance(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1)
            });
            let solved = k.checked_sub(RULE_ROWS).map(|p| &run.policies[p]);
            let model_return = match solved {
                Some(p) => {
                    let params = EvaluationParams {
                        episodes: MODEL_EPISODES,
                        horizon: max_steps,
                        seed: config.params.trials.seed,
                    }
                    .check()?;
                    let r = evaluate(&run.models[p.model].pomdp, &p.policy, &params)?;
                    Some((r.mean, r.ci95))
                }
                None => None,
            };
            rows.push(PolicyRow {
                trials: summarise(&controller.name(), &results),
                pomdp: solved.is_some(),
                solve_seconds: solved.map(|p| p.report.seconds),
                lower_bound: solved.and_then(|p| p.report.lower_bound),
                upper_bound: solved.and_then(|p| p.report.upper_bound),
                model_return,
            });
            episodes.push(results);
        }
    }
    run.rows = rows;
    run.episodes = episodes;
    Ok(run)
}
