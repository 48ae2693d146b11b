//! `pomdp grasp run` and `pomdp grasp compare-sensors`: the offline grasp
//! pipeline. Observation model, Monte Carlo estimate of `Q(a)` and
//! `R(s, a)`, the POMDP, offline solves, and closed-loop trials on fresh
//! scenes against two baselines.

use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use pomdp_core::{Pomdp, save_model};
use pomdp_gripper::estimation::{BETWEEN_FINGERS, GraspEstimate, estimate};
use pomdp_gripper::trials::{
    BeliefController, GraspController, GraspImmediately, ScriptedDescent, TrialSetup, TrialSummary, summarise,
};
use pomdp_gripper::{
    ContactState, GraspAction, GraspDynamics, GraspState, GripperConfig, ObservationModel, SensorSuite,
    SuiteObservations, build_pomdp,
};
use pomdp_solvers::{SolveReport, SolverKind, SolverOptions, Termination, build_solver, solve, write_policy};
use serde::Serialize;

use crate::plots::{Bar, grouped_rates};

/// Options shared by `grasp run` and `grasp compare-sensors`.
#[derive(Args, Clone)]
pub struct PipelineArgs {
    /// Gripper configuration (RON); the embedded default when absent.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Directory for the model, the estimate, the policies and the report.
    #[arg(long, default_value = "grasp-run")]
    pub out: PathBuf,
    /// The offline solver besides greedy and QMDP: perseus or pbvi.
    #[arg(long, default_value = "perseus")]
    pub solver: String,
    /// Trial episodes per policy [default: the configuration's, 300].
    #[arg(long)]
    pub episodes: Option<usize>,
    /// Seed of the estimate; the trials use the next one [default: the
    /// configuration's].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Scenes simulated for the estimate [default: the configuration's, 2000].
    #[arg(long)]
    pub scenes: Option<usize>,
    /// Wall-clock budget of the offline solver, in seconds; Ctrl-C also
    /// stops it and keeps its best policy.
    #[arg(long, default_value_t = 20.0)]
    pub time_limit: f64,
    /// Print one JSON object on standard output at the end.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub pipeline: PipelineArgs,
    /// Sensor suite: joints, joints+pads or pads.
    #[arg(long, default_value = "joints")]
    pub suite: String,
}

/// The configuration with the command line's overrides, checked.
fn configure(args: &PipelineArgs) -> Result<GripperConfig> {
    let mut params = super::grasp::load_params(args.config.as_ref())?;
    if let Some(n) = args.episodes {
        params.trials.episodes = n;
    }
    if let Some(n) = args.scenes {
        params.estimation.scenes = n;
    }
    if let Some(s) = args.seed {
        params.estimation.seed = s;
        params.trials.seed = s.wrapping_add(1);
    }
    let config = params.check()?;
    for w in &config.warnings {
        eprintln!("warning: {w}");
    }
    if config.params.refine_link2 != 1 || config.params.refine_link1 != 1 {
        bail!(
            "the simulator labels the paper's 14 states: set refine_link2 and refine_link1 to 1 to run the grasp pipeline"
        );
    }
    Ok(config)
}

fn progress_bar(len: u64, what: &str) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{bar:40}} {{pos}}/{{len}} {what} {{elapsed_precise}} (eta {{eta}})"
        ))
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

/// The Monte Carlo estimate, with a progress bar on a terminal.
pub fn run_estimate(config: &GripperConfig) -> Result<(GraspEstimate, f64)> {
    let p = &config.params;
    let bar = progress_bar(p.estimation.scenes as u64, "scenes simulated");
    let started = Instant::now();
    let result = estimate(config, &p.scenes, &p.actions, &p.estimation, &|done| {
        bar.set_position(done as u64)
    })?;
    bar.finish_and_clear();
    Ok((result, started.elapsed().as_secs_f64()))
}

/// The grasp POMDP of the paper's fourteen states, or of the split model's
/// fifteen, for a suite's observations and an estimate.
pub fn grasp_pomdp(
    config: &GripperConfig,
    observations: &SuiteObservations,
    estimate: &GraspEstimate,
    split: bool,
) -> Result<Pomdp> {
    let (states, transitions, rewards) = if split {
        (
            GraspState::split_states(),
            &estimate.split.transitions,
            &estimate.split.rewards,
        )
    } else {
        (GraspState::paper_states(), &estimate.transitions, &estimate.rewards)
    };
    let dynamics = GraspDynamics {
        discount: config.params.discount,
        transitions: transitions.clone(),
        rewards: rewards.clone(),
        start: None,
    };
    Ok(build_pomdp(observations, &states, &dynamics)?)
}

/// A solved policy with its solve report.
struct Solved {
    policy: pomdp_solvers::AlphaVectorPolicy,
    report: SolveReport,
}

fn run_solver(model: &Pomdp, kind: SolverKind, time_limit: f64, stop: &Arc<AtomicBool>) -> Result<Solved> {
    let mut solver = build_solver(kind, model, &SolverOptions::default())?;
    let termination = Termination {
        time_limit: Some(Duration::from_secs_f64(time_limit)),
        stop: Some(stop.clone()),
        ..Termination::default()
    }
    .check()?;
    let solution = solve(solver.as_mut(), &termination, &mut [])?;
    Ok(Solved {
        policy: solution.policy,
        report: solution.report,
    })
}

/// One row of the results table.
#[derive(Debug, Clone, Serialize)]
pub struct PolicyRow {
    #[serde(flatten)]
    pub trials: TrialSummary,
    /// Seconds to solve (absent for the baselines).
    pub solve_seconds: Option<f64>,
    /// The solver's lower and upper bound at b0, where it has them.
    pub lower_bound: Option<f64>,
    pub upper_bound: Option<f64>,
}

/// Everything one suite's pipeline produced.
#[derive(Debug, Clone, Serialize)]
pub struct SuiteResult {
    pub suite: String,
    pub states: usize,
    pub observations: usize,
    pub policies: Vec<PolicyRow>,
    pub files: Vec<String>,
}

/// Builds the POMDPs of a suite (the paper's fourteen states, and the split
/// model with fifteen), writes them, solves the first with greedy, QMDP and
/// `solver` and the second with `solver`, writes the policies and runs the
/// trials of every policy and both baselines.
fn run_suite(prepared: &Prepared, suite: SensorSuite, dir: &Path, formats: &[&str]) -> Result<SuiteResult> {
    let Prepared {
        config,
        solver,
        joints,
        estimate,
        args,
        stop,
        ..
    } = prepared;
    let (config, solver) = (config, *solver);
    let observations = SuiteObservations::new(joints, suite);
    let model = grasp_pomdp(config, &observations, estimate, false)?;
    let split_model = grasp_pomdp(config, &observations, estimate, true)?;
    let mut files = Vec::new();
    for (stem, m) in [("grasp", &model), ("grasp-split", &split_model)] {
        for ext in formats {
            let path = dir.join(format!("{stem}.{ext}"));
            save_model(m, &path).with_context(|| format!("cannot write {}", path.display()))?;
            files.push(path.display().to_string());
        }
    }
    // The paper's model with every solver, and the split model (No Contact
    // told apart by where the object is) with the chosen one.
    let mut jobs: Vec<(SolverKind, &Pomdp, String)> = Vec::new();
    for kind in [SolverKind::Greedy, SolverKind::Qmdp, solver] {
        if !jobs.iter().any(|j| j.0 == kind) {
            jobs.push((kind, &model, kind.name().to_string()));
        }
    }
    jobs.push((solver, &split_model, format!("{solver}-split")));
    let mut solved = Vec::new();
    for (kind, m, name) in &jobs {
        eprintln!(
            "solving the {} POMDP ({} states) with {kind}",
            suite.name(),
            m.num_states()
        );
        let s = run_solver(m, *kind, args.time_limit, stop)?;
        let path = dir.join(format!("{name}.policy"));
        write_policy(&s.policy, &path).with_context(|| format!("cannot write {}", path.display()))?;
        files.push(path.display().to_string());
        solved.push(s);
    }
    let setup = TrialSetup { config, suite };
    let belief_controllers: Vec<BeliefController> = solved
        .iter()
        .zip(&jobs)
        .map(|(s, (_, m, name))| BeliefController {
            name: name.clone(),
            model: m,
            policy: &s.policy,
        })
        .collect();
    let scripted = ScriptedDescent {
        observations: &observations,
        max_descents: config.params.trials.max_steps.saturating_sub(1),
    };
    let mut controllers: Vec<(&dyn GraspController, Option<&Solved>)> = Vec::new();
    for (c, s) in belief_controllers.iter().zip(&solved) {
        controllers.push((c, Some(s)));
    }
    controllers.push((&GraspImmediately, None));
    controllers.push((&scripted, None));
    let episodes = config.params.trials.episodes as u64;
    let bar = progress_bar(episodes * controllers.len() as u64, "trial episodes");
    let mut policies = Vec::new();
    for (controller, solved) in controllers {
        let results = setup.run(controller, &|| bar.inc(1));
        policies.push(PolicyRow {
            trials: summarise(&controller.name(), &results),
            solve_seconds: solved.map(|s| s.report.seconds),
            lower_bound: solved.and_then(|s| s.report.lower_bound),
            upper_bound: solved.and_then(|s| s.report.upper_bound),
        });
    }
    bar.finish_and_clear();
    Ok(SuiteResult {
        suite: suite.name().to_string(),
        states: model.num_states(),
        observations: model.num_observations(),
        policies,
        files,
    })
}

fn fmt_opt(x: Option<f64>, digits: usize) -> String {
    x.map_or_else(|| "-".to_string(), |v| format!("{v:.digits$}"))
}

/// The results table, as Markdown.
fn table(rows: &[PolicyRow]) -> String {
    let mut out = String::from(
        "| policy | success | 95% CI | mean steps | mean max force (N) | max force (N) | discounted return | model bounds at b0 | solve (s) |\n\
         |---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let t = &r.trials;
        let _ = writeln!(
            out,
            "| {} | {:.3} ({}/{}) | [{:.3}, {:.3}] | {:.2} | {:.2} | {:.2} | {:.2} | {} | {} |",
            t.name,
            t.success_rate,
            t.successes,
            t.episodes,
            t.ci95.0,
            t.ci95.1,
            t.mean_steps,
            t.mean_max_force,
            t.max_force,
            t.mean_discounted_return,
            match (r.lower_bound, r.upper_bound) {
                (None, None) => "-".to_string(),
                (lo, hi) => format!("[{}, {}]", fmt_opt(lo, 2), fmt_opt(hi, 2)),
            },
            fmt_opt(r.solve_seconds, 2)
        );
    }
    out
}

fn estimate_summary(estimate: &GraspEstimate, seconds: f64) -> String {
    let c = &estimate.counts;
    let steps: u64 = c.samples.iter().flatten().sum();
    format!(
        "{} scenes, {steps} simulated steps in {seconds:.1} s; {} of {} grasps held; {} steps with several contacts; \
         {} failed steps; {} of 98 (action, state) rows with fewer than {} samples",
        estimate.params.scenes,
        c.grasp_successes,
        c.grasps,
        c.multiple_contacts,
        c.failures,
        estimate.flagged_rows.len(),
        estimate.params.min_samples
    )
}

/// Per state: grasps tried by the data policy and how many held, and the
/// empirical P(o|s) of the simulated readings against the analytic model.
fn estimate_tables(estimate: &GraspEstimate, joints: &ObservationModel) -> String {
    let grasp = GraspAction::ALL
        .iter()
        .position(|&a| a == GraspAction::Grasp)
        .unwrap_or(6);
    let validation = pomdp_gripper::estimation::observation_validation(estimate, joints);
    let mut out = String::from(
        "| state | visits | grasps | held | readings | TV(empirical P(o|s), analytic) |\n|---|---|---|---|---|---|\n",
    );
    let merged = estimate.counts.merged();
    let raw = &estimate.counts;
    let row = |counts: &pomdp_gripper::estimation::Counts, s: usize| {
        let visits: u64 = counts.samples.iter().map(|r| r[s]).sum();
        let grasps = counts.samples[grasp][s];
        let held = counts.held_by_state.get(s).copied().unwrap_or(0);
        (visits, grasps, held)
    };
    for (s, state) in ContactState::ALL.iter().enumerate() {
        let (visits, grasps, held) = row(&merged, s);
        let (readings, tv) = validation
            .iter()
            .find(|v| v.0 == s + 1)
            .map_or((0, "-".to_string()), |v| (v.1, format!("{:.3}", v.2)));
        let _ = writeln!(
            out,
            "| {} {} | {visits} | {grasps} | {held} | {readings} | {tv} |",
            state.number(),
            state.name()
        );
    }
    // The split model's fifteenth state, part of No Contact above.
    let (visits, grasps, held) = row(raw, BETWEEN_FINGERS);
    let _ = writeln!(
        out,
        "| of which 15, No Contact between the fingers | {visits} | {grasps} | {held} | | |"
    );
    out
}

fn bars(rows: &[PolicyRow]) -> Vec<Bar> {
    rows.iter()
        .map(|r| Bar {
            label: r.trials.name.clone(),
            value: r.trials.success_rate,
            interval: r.trials.ci95,
        })
        .collect()
}

/// What every suite's run shares: the checked configuration, the solver,
/// the joint-angle model and the estimate.
struct Prepared {
    config: GripperConfig,
    solver: SolverKind,
    joints: ObservationModel,
    estimate: GraspEstimate,
    estimate_seconds: f64,
    args: PipelineArgs,
    stop: Arc<AtomicBool>,
}

fn prepare(args: &PipelineArgs) -> Result<Prepared> {
    let config = configure(args)?;
    let solver: SolverKind = args.solver.parse()?;
    if !matches!(
        solver,
        SolverKind::Perseus | SolverKind::Pbvi | SolverKind::Hsvi | SolverKind::Qmdp | SolverKind::Greedy
    ) {
        bail!("--solver {solver}: choose a solver that returns a policy (perseus, pbvi, hsvi, qmdp or greedy)");
    }
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let started = Instant::now();
    let joints = ObservationModel::build(&config);
    eprintln!(
        "observation model: 14 states x {} cells in {:.2} s",
        joints.num_observations(),
        started.elapsed().as_secs_f64()
    );
    let (estimate, seconds) = run_estimate(&config)?;
    eprintln!("estimate: {}", estimate_summary(&estimate, seconds));
    let path = args.out.join("estimate.ron");
    let text = ron::ser::to_string_pretty(&estimate, ron::ser::PrettyConfig::new().depth_limit(3))
        .context("cannot serialise the estimate")?;
    std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(Prepared {
        config,
        solver,
        joints,
        estimate,
        estimate_seconds: seconds,
        args: args.clone(),
        stop: super::solve::interrupt_flag(),
    })
}

/// `pomdp grasp run`.
pub fn run(args: &RunArgs) -> Result<()> {
    let p = &args.pipeline;
    let prepared = prepare(p)?;
    let (config, estimate, joints) = (&prepared.config, &prepared.estimate, &prepared.joints);
    let estimate_seconds = prepared.estimate_seconds;
    let suite = SensorSuite::from_name(&args.suite, config.params.pads)?;
    let result = run_suite(&prepared, suite, &p.out, &["pomdp", "ron"])?;
    let figure = p.out.join("success.svg");
    grouped_rates(
        &[(suite.name().to_string(), bars(&result.policies))],
        "Grasp success rate on fresh scenes (95% Wilson intervals)",
        "success rate",
        &figure,
    )?;
    let mut report = String::from("# Grasp pipeline report\n\n");
    let _ = writeln!(
        report,
        "Configuration: {}. Sensor suite: {}. POMDP: {} states, 7 actions, {} observations, discount {}.\n",
        p.config
            .as_ref()
            .map_or_else(|| "the embedded default".to_string(), |c| c.display().to_string()),
        suite.name(),
        result.states,
        result.observations,
        config.params.discount
    );
    let _ = writeln!(report, "Estimate: {}.\n", estimate_summary(estimate, estimate_seconds));
    let _ = writeln!(report, "Data-collection policy: {}.\n", estimate.data_policy);
    let _ = writeln!(
        report,
        "Trials: {} fresh scenes (seed {}), the same for every policy, at most {} actions each.\n",
        config.params.trials.episodes, config.params.trials.seed, config.params.trials.max_steps
    );
    report.push_str(&table(&result.policies));
    report.push_str("\n![success rates](success.svg)\n\n");
    report.push_str(
        "The model bounds at b0 are the solver's lower and upper bounds on the value of the estimated POMDP, \
         where it has them; the discounted return is what the policy earned in the simulator over one episode. \
         In the POMDP, Grasp starts the next episode, so its value counts every episode to come: a Grasp pays \
         there only when its success rate beats a third (100 p - 50 (1 - p) > -1).\n\n## The estimate, state by state\n\n",
    );
    report.push_str(&estimate_tables(estimate, joints));
    let report_path = p.out.join("report.md");
    std::fs::write(&report_path, &report).with_context(|| format!("cannot write {}", report_path.display()))?;
    if p.json {
        let value = serde_json::json!({
            "suite": result.suite,
            "out": p.out.display().to_string(),
            "policies": result.policies,
            "files": result.files,
            "report": report_path.display().to_string(),
        });
        println!("{}", serde_json::to_string(&value)?);
    } else {
        print!("{}", table(&result.policies));
        eprintln!("wrote {} and {}", report_path.display(), figure.display());
    }
    Ok(())
}

/// `pomdp grasp compare-sensors`.
pub fn compare_sensors(args: &PipelineArgs) -> Result<()> {
    let prepared = prepare(args)?;
    let (config, estimate) = (&prepared.config, &prepared.estimate);
    let estimate_seconds = prepared.estimate_seconds;
    let mut results = Vec::new();
    for name in ["joints", "joints+pads", "pads"] {
        let suite = SensorSuite::from_name(name, config.params.pads)?;
        let dir = args.out.join(name.replace('+', "-"));
        std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
        // One format per model: the joints+pads models have 28,800
        // observations, and their RON text runs to tens of megabytes.
        results.push(run_suite(&prepared, suite, &dir, &["pomdp"])?);
    }
    let figure = args.out.join("sensors.svg");
    let groups: Vec<(String, Vec<Bar>)> = results.iter().map(|r| (r.suite.clone(), bars(&r.policies))).collect();
    grouped_rates(
        &groups,
        "Grasp success rate per sensor suite (95% Wilson intervals)",
        "success rate",
        &figure,
    )?;
    let mut report = String::from("# Sensor-suite comparison\n\n");
    let _ = writeln!(
        report,
        "One estimate of Q(a) and R(s,a) ({}), three observation models; every policy meets the same {} trial scenes.\n",
        estimate_summary(estimate, estimate_seconds),
        config.params.trials.episodes
    );
    for r in &results {
        let _ = writeln!(
            report,
            "## {} ({} observations)\n\n{}",
            r.suite,
            r.observations,
            table(&r.policies)
        );
    }
    report.push_str("![success per suite](sensors.svg)\n");
    let report_path = args.out.join("report.md");
    std::fs::write(&report_path, &report).with_context(|| format!("cannot write {}", report_path.display()))?;
    if args.json {
        let value = serde_json::json!({ "suites": results, "report": report_path.display().to_string() });
        println!("{}", serde_json::to_string(&value)?);
    } else {
        for r in &results {
            println!("suite {}:", r.suite);
            print!("{}", table(&r.policies));
        }
        eprintln!("wrote {} and {}", report_path.display(), figure.display());
    }
    Ok(())
}
