//! `pomdp bench`: every solver on every problem, with bounds, time, Monte
//! Carlo return, alpha-vector count and peak memory, written as CSV,
//! Markdown and a figure of the bounds against time.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, Result};
use clap::Args;
use pomdp_core::{EvaluationParams, Pomdp, evaluate};
use pomdp_solvers::{Check, Progress, SolverConfig, SolverKind, Termination, solve};
use serde::Serialize;

use super::online::{OnlineArgs, OnlinePlanner, evaluate_online};
use crate::cli::{
    SetArgs, count, fmt_opt, interrupt_flag, limits, load_grasp_params, seed_grasp_params, shown, time_limit,
};
use crate::model_source::{ModelSource, load};
use crate::output::{Files, create_folder, write_file};
use crate::plots::{BoundSeries, bounds_against_time};
use pomdp_classic::rocksample::RockSampleKnowledge;

/// The default problems: the classic benchmarks, the grasp POMDP last.
const DEFAULT_PROBLEMS: &str = "tiger,rocksample-4-4,rocksample-5-5,rocksample-7-8,tag,grasp";
const QUICK_PROBLEMS: &str = "tiger,rocksample-4-4";

#[derive(Args)]
pub struct BenchArgs {
    /// Comma-separated problems: generated names (tiger, tag,
    /// rocksample-N-K, random-S-A-O, grasp) or model files [default: tiger,
    /// rocksample-4-4, rocksample-5-5, rocksample-7-8, tag, grasp].
    #[arg(long)]
    pub problems: Option<String>,
    /// Comma-separated solvers [default: every solver].
    #[arg(long, value_delimiter = ',')]
    pub solvers: Option<Vec<SolverKind>>,
    #[command(flatten)]
    pub set: SetArgs,
    /// Wall-clock budget per solver and problem, in seconds, in (0,
    /// 31536000] [default: 20; 2 with --quick].
    #[arg(long, value_name = "SECONDS", value_parser = time_limit)]
    pub time_limit: Option<Duration>,
    /// Monte Carlo episodes per policy, 2 to 10 000 000 [default: 500; 100
    /// with --quick].
    #[arg(long, value_parser = count(limits::EPISODES))]
    pub episodes: Option<usize>,
    /// Seed of the solvers and of the Monte Carlo runs.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output directory for results.csv, results.md and bounds.svg.
    #[arg(long, default_value = "bench")]
    pub out: PathBuf,
    /// A smoke test: Tiger and RockSample[4,4], 2 s per solver, 100
    /// episodes; under a minute.
    // The text is also the option's --help, which would show escaping
    // backslashes as they are: `[4,4]` stays as written.
    #[allow(rustdoc::broken_intra_doc_links)]
    #[arg(long)]
    pub quick: bool,
    /// Online planners to add as rows (comma-separated: pomcp, despot),
    /// each planning `--per-step` seconds (or `--simulations`) at every
    /// step of `--online-episodes` episodes.
    #[arg(long, value_enum, value_delimiter = ',')]
    pub online: Vec<OnlinePlanner>,
    /// Episodes per online planner and problem, 2 to 10 000 000 [default:
    /// 100; 20 with --quick].
    #[arg(long, value_parser = count(limits::EPISODES))]
    pub online_episodes: Option<usize>,
    #[command(flatten)]
    pub planner: OnlineArgs,
}

/// One (problem, solver) row of the results.
#[derive(Debug, Clone, Serialize)]
pub struct BenchRow {
    pub problem: String,
    pub solver: String,
    /// An online planner's budget per step (`0.1 s`, `1000 simulations`).
    pub per_step: Option<String>,
    pub lower_bound: Option<f64>,
    pub upper_bound: Option<f64>,
    pub seconds: f64,
    pub return_mean: Option<f64>,
    pub return_ci_low: Option<f64>,
    pub return_ci_high: Option<f64>,
    pub alpha_vectors: Option<usize>,
    pub peak_memory_mb: Option<f64>,
}

/// Resets the process's peak resident set (Linux: `5` to
/// `/proc/self/clear_refs`), so that the next reading is this solve's.
fn reset_peak_memory() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

/// Peak resident set since the last reset, in MB (Linux `VmHWM`).
fn peak_memory_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// The model a problem name stands for: a file (a name with `/` or `.`),
/// `gen:NAME`, or a bare generated name.
fn problem_source(name: &str) -> String {
    let looks_like_file = name.contains('/') || name.contains('.');
    if looks_like_file || name.starts_with("gen:") {
        name.to_string()
    } else {
        format!("gen:{name}")
    }
}

/// The problem `name` names, with its domain's search knowledge where it
/// has some.
fn load_problem(name: &str, seed: u64) -> Result<(Pomdp, Option<RockSampleKnowledge>)> {
    if name == "grasp" {
        return Ok((grasp_model(seed)?, None));
    }
    let loaded = load(&problem_source(name))?;
    Ok((loaded.model, loaded.knowledge))
}

/// The files `bench` writes in its `--out` folder.
const OUTPUTS: [&str; 3] = ["results.csv", "results.md", "bounds.svg"];

/// The position-aware grasp POMDP of the default configuration (joint
/// angles, analytic observations), from a fresh exploring-start estimate.
fn grasp_model(seed: u64) -> Result<Pomdp> {
    use pomdp_gripper::pipeline::{NoProgress, PipelineOptions, build_models, prepare};
    let mut params = load_grasp_params(None)?;
    seed_grasp_params(&mut params, seed);
    let config = params.check()?;
    eprintln!("estimating the grasp POMDP (exploring starts over the position grid)");
    let options = PipelineOptions::from_config(&config)?.check()?;
    let prepared = prepare(&config, &options, &NoProgress)?;
    let classes =
        pomdp_gripper::finger_readings::ReadingClasses::new(&prepared.joints, pomdp_gripper::SensorSuite::JointAngles);
    let (mut models, _) = build_models(&prepared, &classes, options.observations)?;
    Ok(models.swap_remove(0).pomdp)
}

/// A CSV field: the full figure, or empty.
fn fmt(x: Option<f64>) -> String {
    x.map_or_else(String::new, |v| format!("{v}"))
}

pub fn run(args: &BenchArgs) -> Result<()> {
    let problems = args
        .problems
        .clone()
        .unwrap_or_else(|| if args.quick { QUICK_PROBLEMS } else { DEFAULT_PROBLEMS }.to_string());
    let kinds = args.solvers.clone().unwrap_or_else(|| SolverKind::ALL.to_vec());
    let mut solvers = args.set.settings(&kinds)?;
    for s in &mut solvers {
        s.set_seed(args.seed);
    }
    let solvers = solvers
        .into_iter()
        .map(Check::check)
        .collect::<Result<Vec<SolverConfig>, _>>()?;
    let time_limit = Some(
        args.time_limit
            .unwrap_or(Duration::from_secs(if args.quick { 2 } else { 20 })),
    );
    let episodes = args.episodes.unwrap_or(if args.quick { 100 } else { 500 });
    let online_episodes = args.online_episodes.unwrap_or(if args.quick { 20 } else { 100 });
    args.planner.budget()?;
    let names: Vec<&str> = problems.split(',').map(str::trim).filter(|s| !s.is_empty()).collect();
    // The outputs are checked before any work; the folder is made at the end.
    let mut files = Files::new().outputs_in(&args.out, &OUTPUTS);
    for name in &names {
        if let Some(path) = ModelSource::parse(&problem_source(name)).file() {
            files = files.input(path);
        }
    }
    files.check()?;
    let stop = interrupt_flag();
    let mut rows = Vec::new();
    let mut series = Vec::new();
    for name in names {
        let (model, knowledge) = load_problem(name, args.seed).with_context(|| format!("problem `{}`", shown(name)))?;
        let horizon = EvaluationParams::horizon_for(&model, 1e-2).with_context(|| {
            format!(
                "{} is undiscounted; the benchmark needs discounted problems",
                shown(name)
            )
        })?;
        let mc = EvaluationParams {
            episodes,
            horizon,
            seed: args.seed,
        }
        .check()?;
        let mut curves = Vec::new();
        for config in &solvers {
            let kind = config.kind();
            eprintln!(
                "{name} ({} states): {kind}, up to {} s",
                model.num_states(),
                time_limit.map_or(0.0, |t| t.as_secs_f64())
            );
            reset_peak_memory();
            let mut solver = config.build(&model, None)?;
            let termination = Termination {
                time_limit,
                stop: Some(stop.clone()),
                ..Termination::default()
            }
            .check()?;
            let solution = solve(solver.as_mut(), &termination, &mut [])?;
            let peak = peak_memory_mb();
            let report = &solution.report;
            let evaluation = evaluate(&model, &solution.policy, &mc)?;
            rows.push(BenchRow {
                problem: name.to_string(),
                solver: kind.name().to_string(),
                lower_bound: report.lower_bound,
                upper_bound: report.upper_bound,
                seconds: report.seconds,
                return_mean: Some(evaluation.mean),
                return_ci_low: Some(evaluation.ci95.0),
                return_ci_high: Some(evaluation.ci95.1),
                per_step: None,
                alpha_vectors: (report.alpha_vectors > 0).then_some(report.alpha_vectors),
                peak_memory_mb: peak,
            });
            curves.push(BoundSeries {
                label: kind.name().to_string(),
                points: report
                    .history
                    .iter()
                    .map(|p: &Progress| (p.seconds, p.status.lower, p.status.upper))
                    .collect(),
            });
        }
        series.push((name.to_string(), curves));
        let online = EvaluationParams {
            episodes: online_episodes,
            ..*mc
        }
        .check()?;
        for &planner in &args.online {
            if stop.load(std::sync::atomic::Ordering::Relaxed) {
                break;
            }
            eprintln!(
                "{name}: {planner:?} online, {} a step, {online_episodes} episodes",
                args.planner.budget_label()
            );
            reset_peak_memory();
            // A bench over several problems uses the knowledge of those
            // that have some and says which run without.
            let mut settings = args.planner.clone();
            if settings.knowledge && (knowledge.is_none() || planner != OnlinePlanner::Pomcp) {
                eprintln!("{name}: {planner:?} runs without domain knowledge (it has none for it)");
                settings.knowledge = false;
            }
            let outcome = evaluate_online(&model, knowledge.as_ref(), planner, &settings, &online)?;
            let report = &outcome.report;
            rows.push(BenchRow {
                problem: name.to_string(),
                solver: report.policy.clone(),
                per_step: Some(args.planner.budget_label()),
                lower_bound: None,
                upper_bound: None,
                seconds: outcome.totals.elapsed.as_secs_f64(),
                return_mean: Some(report.mean),
                return_ci_low: Some(report.ci95.0),
                return_ci_high: Some(report.ci95.1),
                alpha_vectors: None,
                peak_memory_mb: peak_memory_mb(),
            });
        }
    }
    let mut csv = String::from(
        "problem,solver,per_step,lower_bound,upper_bound,seconds,return_mean,return_ci_low,return_ci_high,alpha_vectors,peak_memory_mb\n",
    );
    let mut md = String::from(
        "| problem | solver | per step | lower | upper | seconds | return (95% CI) | alpha vectors | peak MB |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in &rows {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{}",
            r.problem,
            r.solver,
            r.per_step.as_deref().unwrap_or(""),
            fmt(r.lower_bound),
            fmt(r.upper_bound),
            r.seconds,
            fmt(r.return_mean),
            fmt(r.return_ci_low),
            fmt(r.return_ci_high),
            r.alpha_vectors.map_or_else(String::new, |n| n.to_string()),
            fmt(r.peak_memory_mb)
        );
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {:.2} | {} [{}, {}] | {} | {} |",
            r.problem,
            r.solver,
            r.per_step.as_deref().unwrap_or("-"),
            fmt_opt(r.lower_bound, 4),
            fmt_opt(r.upper_bound, 4),
            r.seconds,
            fmt_opt(r.return_mean, 3),
            fmt_opt(r.return_ci_low, 3),
            fmt_opt(r.return_ci_high, 3),
            r.alpha_vectors.map_or_else(|| "-".to_string(), |n| n.to_string()),
            fmt_opt(r.peak_memory_mb, 0)
        );
    }
    create_folder(&args.out)?;
    let [csv_name, md_name, svg_name] = OUTPUTS;
    let csv_path = args.out.join(csv_name);
    write_file(&csv_path, csv.as_bytes())?;
    let md_path = args.out.join(md_name);
    write_file(&md_path, md.as_bytes())?;
    let svg_path = args.out.join(svg_name);
    bounds_against_time(&series, &svg_path)?;
    print!("{md}");
    eprintln!(
        "wrote {}, {} and {}",
        csv_path.display(),
        md_path.display(),
        svg_path.display()
    );
    Ok(())
}
