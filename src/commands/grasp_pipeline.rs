//! `pomdp grasp run`, `pomdp grasp compare-sensors` and `pomdp grasp
//! replay`: the command line of the grasp pipeline in
//! `pomdp_gripper::pipeline`. This module parses arguments, shows progress,
//! writes the files and the report, and prints.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{Context, Result, bail};
use clap::Args;
use pomdp_core::Check;
use pomdp_gripper::pipeline::{
    Estimate, ModelKind, PipelineConfig, PipelineOptions, PipelineProgress, PolicyRow, Prepared, SuiteRun, prepare,
    run_suite,
};
use pomdp_gripper::position_model::ObservationSource;
use pomdp_gripper::{GripperConfig, GripperParams, SensorSuite, SuiteKind};
use pomdp_solvers::{SolverKind, write_policy};
use serde::{Deserialize, Serialize};

use crate::cli::{
    Bars, GraspConfigArg, JsonArg, SetArgs, check_grasp_sizes, count, fmt_opt, interrupt_flag, limits,
    load_grasp_params, seconds_in_a_day, seed_grasp_params, shown,
};
use crate::output::{Files, create_folder, save_model, write_file};
use crate::plots::{Bar, grouped_rates};

/// Options shared by `grasp run` and `grasp compare-sensors`.
#[derive(Args, Clone)]
pub struct PipelineArgs {
    #[command(flatten)]
    pub config: GraspConfigArg,
    /// Directory for the model, the estimate, the policies and the report.
    #[arg(long, default_value = "grasp-run")]
    pub out: PathBuf,
    /// The POMDP: `position` (where the object lies relative to the hand,
    /// both fingers sensed) or `paper` (the paper's 14 contact states of the
    /// right finger).
    #[arg(long, default_value = "position")]
    pub model: ModelKind,
    /// Where the position model's P(o|s) comes from: analytic (the paper's
    /// statics), empirical (simulated readings) or mixed.
    #[arg(long, default_value = "analytic")]
    pub observations: ObservationSource,
    /// Offline solvers, comma-separated: greedy, qmdp, pbvi, perseus, hsvi
    /// [default: the configuration's `solve.solvers`, greedy,qmdp,hsvi].
    #[arg(long, value_delimiter = ',')]
    pub solver: Option<Vec<SolverKind>>,
    #[command(flatten)]
    pub set: SetArgs,
    /// Trial episodes per policy, 1 to 100 000 [default: the
    /// configuration's, 300].
    #[arg(long, value_parser = count(limits::TRIAL_EPISODES))]
    pub episodes: Option<usize>,
    /// Seed of the estimates; the trials use the next one [default: the
    /// configuration's].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Scenes simulated for the paper model's estimate, 1 to 50 000
    /// [default: the configuration's, 2000].
    #[arg(long, value_parser = count(limits::SCENES))]
    pub scenes: Option<usize>,
    /// Wall-clock budget of each offline solve, in seconds, in (0, 86400];
    /// Ctrl-C (or SIGTERM) also stops it and keeps its best policy
    /// [default: the configuration's `solve.time_limit`, 30].
    #[arg(long, value_name = "SECONDS", value_parser = seconds_in_a_day)]
    pub time_limit: Option<Duration>,
    #[command(flatten)]
    pub json: JsonArg,
}

#[derive(Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub pipeline: PipelineArgs,
    /// Sensor suite: joints, joints+pads or pads.
    #[arg(long, default_value = "joints")]
    pub suite: SuiteKind,
}

#[derive(Args)]
pub struct ReplayArgs {
    /// The directory of a `grasp run`.
    #[arg(long, default_value = "grasp-run")]
    pub run: PathBuf,
    /// The policy or rule to replay, as named in the results table.
    #[arg(long)]
    pub policy: String,
    /// The trial episode (scene index, from 0).
    #[arg(long)]
    pub episode: u64,
    /// The figure to write (.svg or .png).
    #[arg(long)]
    pub out: PathBuf,
}

/// What `grasp replay` needs to find a run's models and policies.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Manifest {
    model: String,
    observations: String,
    suite: String,
    /// `(row name, model file, policy file)`, in row order.
    policies: Vec<(String, String, String)>,
}

/// The configuration with the command line's overrides, checked.
fn configure(args: &PipelineArgs) -> Result<GripperConfig> {
    let mut params = load_grasp_params(args.config.config.as_ref())?;
    if let Some(n) = args.episodes {
        params.trials.episodes = n;
    }
    if let Some(n) = args.scenes {
        params.estimation.scenes = n;
    }
    if let Some(s) = args.seed {
        seed_grasp_params(&mut params, s);
    }
    if let Some(kinds) = &args.solver {
        params.solve.solvers = kinds.iter().map(|k| k.name().to_string()).collect();
    }
    params.solve.set.extend(args.set.set.iter().cloned());
    if let Some(t) = args.time_limit {
        params.solve.time_limit = t.as_secs_f64();
    }
    check_grasp_sizes(&params)?;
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

fn options(args: &PipelineArgs, config: &GripperConfig) -> Result<PipelineConfig> {
    Ok(PipelineOptions {
        model: args.model,
        observations: args.observations,
        stop: Some(interrupt_flag()),
        ..PipelineOptions::from_config(config)?
    }
    .check()?)
}

/// The files `grasp run` writes in its folder besides a suite's
/// ([`suite_files`]).
const RUN_FILES: [&str; 7] = [
    "estimate.ron",
    "cells.svg",
    "success.svg",
    "report.md",
    "results.json",
    "replay-success.svg",
    "replay-failure.svg",
];

/// Says on standard error which policies' episodes the simulator cut,
/// which the table counts as not held.
fn warn_of_simulation_failures(rows: &[PolicyRow]) {
    for t in rows.iter().map(|r| &r.trials).filter(|t| t.simulation_failures > 0) {
        eprintln!(
            "warning: the simulator failed in {} of the {} episodes of `{}`; they count as not held{}",
            t.simulation_failures,
            t.episodes,
            t.name,
            if t.simulation_failures == t.episodes {
                " (every episode: check the scene ranges and the actions of the configuration)"
            } else {
                ""
            }
        );
    }
}

/// The results table, as Markdown.
pub fn table(rows: &[PolicyRow]) -> String {
    let mut out = String::from(
        "| policy | success | 95% CI | mean steps | max force (N) | sim. failures | return in the simulator | return in the POMDP | difference | model bounds at b0 | solve (s) |\n\
         |---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let t = &r.trials;
        let _ = writeln!(
            out,
            "| {} | {:.3} ({}/{}) | [{:.3}, {:.3}] | {:.1} | {:.2} | {} | {:.2} | {} | {} | {} | {} |",
            t.name,
            t.success_rate,
            t.successes,
            t.episodes,
            t.ci95.0,
            t.ci95.1,
            t.mean_steps,
            t.max_force,
            t.simulation_failures,
            t.mean_discounted_return,
            r.model_return.map_or_else(
                || "-".to_string(),
                |(m, ci)| format!("{m:.2} [{:.2}, {:.2}]", ci.0, ci.1)
            ),
            r.model_disagreement()
                .map_or_else(|| "-".to_string(), |d| format!("{:+.0} %", 100.0 * d)),
            match (r.lower_bound, r.upper_bound) {
                (None, None) => "-".to_string(),
                (lo, hi) => format!("[{}, {}]", fmt_opt(lo, 2), fmt_opt(hi, 2)),
            },
            fmt_opt(r.solve_seconds, 1)
        );
    }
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

/// What the estimate did, in one line.
fn estimate_summary(prepared: &Prepared) -> String {
    match &prepared.estimate {
        Estimate::Position { grid, exploration, .. } => {
            let e = exploration;
            let reached = (0..grid.len()).filter(|&c| e.reached(c)).count();
            let (nx, ny) = grid.shape();
            format!(
                "exploring starts over {} cells ({nx} x {ny}{}), {reached} reached, {} unreachable; {} simulated actions in {:.1} s over {} rounds, {} failed ({:.2} %); {} of {} (state, action) rows with fewer than {} samples",
                grid.len(),
                if grid.size_classes() > 1 {
                    format!(" x {} sizes", grid.size_classes())
                } else {
                    String::new()
                },
                e.unreachable.len(),
                e.simulated,
                prepared.estimate_seconds,
                e.rounds,
                e.failures,
                100.0 * e.failures as f64 / e.simulated.max(1) as f64,
                e.short_rows().len(),
                reached * e.samples.len(),
                e.params.min_samples
            )
        }
        Estimate::Paper(e) => {
            let c = &e.counts;
            let steps: u64 = c.samples.iter().flatten().sum();
            format!(
                "{} scenes, {steps} simulated steps in {:.1} s; {} of {} grasps held; {} failed steps; {} of 98 (action, state) rows with fewer than {} samples",
                e.params.scenes,
                prepared.estimate_seconds,
                c.grasp_successes,
                c.grasps,
                c.failures,
                e.flagged_rows.len(),
                e.params.min_samples
            )
        }
    }
}

/// The files `write_suite` may write in a suite's folder, for the chosen
/// solvers: the manifest, the configuration, every model the pipeline
/// builds and each solver's policies (with the split model's).
fn suite_files(options: &PipelineConfig) -> Vec<String> {
    let mut names = vec!["run.ron".to_string(), "config.ron".to_string()];
    for model in ["grasp-position", "grasp", "grasp-split"] {
        names.extend(["pomdp", "ron"].map(|ext| format!("{model}.{ext}")));
    }
    for solver in &options.solvers {
        for policy in [solver.kind().name().to_string(), format!("{}-split", solver.kind())] {
            names.extend(["policy", "ron"].map(|ext| format!("{policy}.{ext}")));
        }
    }
    names
}

/// Checks, before any work, that a pipeline's folder (made at the end) and
/// its subfolders `suites` can take `top` and each suite's files, none of
/// which may be the configuration file.
fn check_pipeline_files(args: &PipelineArgs, options: &PipelineConfig, top: &[&str], suites: &[PathBuf]) -> Result<()> {
    let mut files = Files::new().outputs_in(&args.out, top);
    if let Some(c) = &args.config.config {
        files = files.input(c);
    }
    let names = suite_files(options);
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    for dir in suites {
        files = files.outputs_in(dir, &names);
    }
    files.check()
}

fn write_estimate(prepared: &Prepared, dir: &Path) -> Result<PathBuf> {
    let path = dir.join("estimate.ron");
    let pretty = ron::ser::PrettyConfig::new().depth_limit(3);
    let text = match &prepared.estimate {
        Estimate::Position { exploration, .. } => ron::ser::to_string_pretty(exploration.as_ref(), pretty),
        Estimate::Paper(e) => ron::ser::to_string_pretty(e.as_ref(), pretty),
    }
    .context("cannot serialise the estimate")?;
    write_file(&path, text.as_bytes())?;
    Ok(path)
}

/// Writes a suite's models and policies, and the manifest `grasp replay`
/// reads. Returns the files written.
fn write_suite(run: &SuiteRun, options: &PipelineConfig, dir: &Path, formats: &[&str]) -> Result<Vec<String>> {
    let mut files = Vec::new();
    let mut model_files = Vec::new();
    for m in &run.models {
        for ext in formats {
            let path = dir.join(format!("{}.{ext}", m.name));
            save_model(&m.pomdp, &path)?;
            files.push(path.display().to_string());
        }
        model_files.push(format!("{}.{}", m.name, formats.first().copied().unwrap_or("pomdp")));
    }
    let mut policies = Vec::new();
    for p in &run.policies {
        for ext in ["policy", "ron"] {
            let path = dir.join(format!("{}.{ext}", p.name));
            // The writer's errors name the file; a second interrupt waits
            // for the write.
            let _no_exit_while_writing = crate::output::writing();
            write_policy(&p.policy, &path).context("cannot write the policy")?;
            files.push(path.display().to_string());
        }
        policies.push((p.name.clone(), model_files[p.model].clone(), format!("{}.ron", p.name)));
    }
    let manifest = Manifest {
        model: options.model.name().to_string(),
        observations: options.observations.name().to_string(),
        suite: run.suite.name().to_string(),
        policies,
    };
    let path = dir.join("run.ron");
    let text = ron::ser::to_string_pretty(&manifest, ron::ser::PrettyConfig::new())
        .context("cannot serialise the manifest")?;
    write_file(&path, text.as_bytes())?;
    files.push(path.display().to_string());
    let path = dir.join("config.ron");
    let text = ron::ser::to_string_pretty(&run.config.params, ron::ser::PrettyConfig::new())
        .context("cannot serialise the configuration")?;
    write_file(&path, text.as_bytes())?;
    files.push(path.display().to_string());
    Ok(files)
}

/// The verdict lines under the table: the best POMDP policy against the
/// oracle and against the best hand-written rule.
fn verdict(run: &SuiteRun) -> String {
    let mut out = String::new();
    let oracle = run
        .rows
        .iter()
        .find(|r| r.trials.name == pomdp_gripper::pipeline::ORACLE);
    if let (Some(best), Some(rule)) = (run.best_policy_row(), run.best_rule_row()) {
        let (b, r) = (&best.trials, &rule.trials);
        let _ = writeln!(
            out,
            "- Best POMDP policy: **{}**, {:.1} % [{:.1}, {:.1}].",
            b.name,
            100.0 * b.success_rate,
            100.0 * b.ci95.0,
            100.0 * b.ci95.1
        );
        if let Some(o) = oracle {
            let _ = writeln!(
                out,
                "- Oracle (the ceiling): {:.1} % [{:.1}, {:.1}]; the best POMDP policy reaches {:.2} of it.",
                100.0 * o.trials.success_rate,
                100.0 * o.trials.ci95.0,
                100.0 * o.trials.ci95.1,
                b.success_rate / o.trials.success_rate.max(1e-9)
            );
        }
        let _ = writeln!(
            out,
            "- Best hand-written rule: {}, {:.1} % [{:.1}, {:.1}]: the POMDP policy is {:+.1} points above it; the 95 % intervals {}.",
            r.name,
            100.0 * r.success_rate,
            100.0 * r.ci95.0,
            100.0 * r.ci95.1,
            100.0 * (b.success_rate - r.success_rate),
            if b.ci95.0 > r.ci95.1 {
                "do not overlap"
            } else {
                "overlap"
            }
        );
    }
    out
}

/// The first successful and the first failed episode of a row.
fn examples(run: &SuiteRun, row: usize) -> (Option<u64>, Option<u64>) {
    let episodes = &run.episodes[row];
    (
        episodes.iter().position(|e| e.success).map(|i| i as u64),
        episodes.iter().position(|e| !e.success).map(|i| i as u64),
    )
}

fn replay_figure(run: &SuiteRun, row: usize, episode: u64, path: &Path) -> Result<()> {
    let controllers = run.controllers();
    let setup = pomdp_gripper::trials::TrialSetup {
        config: &run.config,
        suite: run.suite,
    };
    let trace = setup.trace(controllers[row].as_ref(), episode)?;
    crate::plots::replay(
        &run.config,
        &run.classes,
        &controllers[row].name(),
        episode,
        &trace,
        path,
    )
}

/// `pomdp grasp run`.
pub fn run(args: &RunArgs) -> Result<()> {
    let p = &args.pipeline;
    let config = configure(p)?;
    let options = options(p, &config)?;
    let suite = args.suite.with_noise(config.params.pads)?;
    check_pipeline_files(p, &options, &RUN_FILES, std::slice::from_ref(&p.out))?;
    let started = std::time::Instant::now();
    let progress = Bars::new();
    let prepared = prepare(&config, &options, &progress)?;
    progress.note(&format!("estimate: {}", estimate_summary(&prepared)));
    let run = run_suite(&prepared, suite, &options, &progress)?;
    progress.clear();
    // The folder and every file come once the work is done, so that a
    // failed run leaves nothing behind.
    create_folder(&p.out)?;
    let estimate_file = write_estimate(&prepared, &p.out)?;
    if let Estimate::Position {
        grid,
        exploration,
        start,
    } = &prepared.estimate
    {
        crate::plots::position_cells(&config, grid, exploration, start, &p.out.join("cells.svg"))?;
    }
    let formats: &[&str] = if options.model == ModelKind::Paper {
        &["pomdp", "ron"]
    } else {
        &["pomdp"]
    };
    let mut files = write_suite(&run, &options, &p.out, formats)?;
    files.push(estimate_file.display().to_string());
    let figure = p.out.join("success.svg");
    grouped_rates(
        &[(suite.name().to_string(), bars(&run.rows))],
        "Grasp success rate on fresh scenes (95% Wilson intervals)",
        "success rate",
        &figure,
    )?;
    let mut report = String::from("# Grasp pipeline report\n\n");
    let m = &run.models[0].pomdp;
    let _ = writeln!(
        report,
        "Configuration: {}. Model: {} ({} states, {} actions, {} observations, discount {}); observation model: {}. Sensor suite: {}.\n",
        p.config
            .config
            .as_ref()
            .map_or_else(|| "the embedded default".to_string(), |c| c.display().to_string()),
        options.model.name(),
        m.num_states(),
        m.num_actions(),
        m.num_observations(),
        m.discount(),
        options.observations.name(),
        suite.name()
    );
    let _ = writeln!(report, "Estimate: {}.\n", estimate_summary(&prepared));
    if let Estimate::Position { exploration, .. } = &prepared.estimate {
        let m = &exploration.markov;
        let _ = writeln!(
            report,
            "Markov check: split by the motion that led to the cell, the transition rows differ from their whole by a total variation of {:.3} on average ({} samples); with those motions shuffled, sampling alone gives {:.3}.\n\n![cells](cells.svg)\n",
            m.history_tv, m.samples, m.shuffled_tv
        );
    }
    let _ = writeln!(
        report,
        "Trials: {} fresh scenes (seed {}), the same scenes and sensor noise for every policy, at most {} actions each.\n",
        config.params.trials.episodes, config.params.trials.seed, config.params.trials.max_steps
    );
    report.push_str(&table(&run.rows));
    report.push('\n');
    report.push_str(&verdict(&run));
    report.push_str(
        "\nThe return in the simulator is the mean discounted return of the trial episodes; the return in the POMDP is \
         the same policy's mean discounted return over the same step budget when the POMDP itself is simulated \
         (Monte Carlo); their difference measures how well the abstraction predicts the simulator.\n\n\
         ![success rates](success.svg)\n",
    );
    // Replays of the best POMDP policy.
    if let Some(best) = run.best_policy_row() {
        let row = run.rows.iter().position(|r| std::ptr::eq(r, best)).unwrap_or(0);
        let (success, failure) = examples(&run, row);
        for (kind, episode) in [("success", success), ("failure", failure)] {
            if let Some(e) = episode {
                let name = format!("replay-{kind}.svg");
                replay_figure(&run, row, e, &p.out.join(&name))?;
                files.push(p.out.join(&name).display().to_string());
                let _ = writeln!(
                    report,
                    "\n## A {kind} of {} (trial episode {e})\n\n`pomdp grasp replay --run {} --policy {} --episode {e} --out {name}`\n\n![{kind}]({name})",
                    best.trials.name,
                    p.out.display(),
                    best.trials.name
                );
            }
        }
    }
    let report_path = p.out.join("report.md");
    write_file(&report_path, report.as_bytes())?;
    let results = p.out.join("results.json");
    let value = serde_json::json!({
        "model": options.model.name(),
        "observations": options.observations.name(),
        "suite": suite.name(),
        "states": m.num_states(),
        "observations_count": m.num_observations(),
        "out": p.out.display().to_string(),
        "seconds": started.elapsed().as_secs_f64(),
        "policies": run.rows,
        "files": files,
        "report": report_path.display().to_string(),
    });
    write_file(&results, serde_json::to_string_pretty(&value)?.as_bytes())?;
    warn_of_simulation_failures(&run.rows);
    if p.json.json {
        println!("{}", serde_json::to_string(&value)?);
    } else {
        print!("{}", table(&run.rows));
        print!("{}", verdict(&run));
        eprintln!(
            "wrote {} and {} ({:.0} s)",
            report_path.display(),
            figure.display(),
            started.elapsed().as_secs_f64()
        );
    }
    Ok(())
}

/// `pomdp grasp compare-sensors`.
pub fn compare_sensors(args: &PipelineArgs) -> Result<()> {
    let config = configure(args)?;
    let options = options(args, &config)?;
    let suites = SuiteKind::ALL
        .into_iter()
        .map(|kind| {
            Ok((
                kind.with_noise(config.params.pads)?,
                args.out.join(kind.name().replace('+', "-")),
            ))
        })
        .collect::<Result<Vec<_>>>()?;
    let dirs: Vec<PathBuf> = suites.iter().map(|(_, dir)| dir.clone()).collect();
    check_pipeline_files(args, &options, &["estimate.ron", "sensors.svg", "report.md"], &dirs)?;
    let progress = Bars::new();
    let prepared = prepare(&config, &options, &progress)?;
    progress.note(&format!("estimate: {}", estimate_summary(&prepared)));
    let mut runs = Vec::new();
    for (suite, _) in &suites {
        runs.push(run_suite(&prepared, *suite, &options, &progress)?);
        progress.clear();
    }
    // The folders and every file come once the work is done.
    create_folder(&args.out)?;
    write_estimate(&prepared, &args.out)?;
    for (run, dir) in runs.iter().zip(&dirs) {
        create_folder(dir)?;
        write_suite(run, &options, dir, &["pomdp"])?;
    }
    let figure = args.out.join("sensors.svg");
    let groups: Vec<(String, Vec<Bar>)> = runs
        .iter()
        .map(|r| (r.suite.name().to_string(), bars(&r.rows)))
        .collect();
    grouped_rates(
        &groups,
        "Grasp success rate per sensor suite (95% Wilson intervals)",
        "success rate",
        &figure,
    )?;
    let mut report = String::from("# Sensor-suite comparison\n\n");
    let _ = writeln!(
        report,
        "One estimate ({}), one model per suite; every policy meets the same {} trial scenes.\n",
        estimate_summary(&prepared),
        config.params.trials.episodes
    );
    let _ = writeln!(
        report,
        "| suite | best POMDP policy | success [95% CI] | tactile search [95% CI] | difference (points) |\n|---|---|---|---|---|"
    );
    for r in &runs {
        let tactile = r.rows.iter().find(|x| x.trials.name == "tactile-search");
        if let (Some(best), Some(t)) = (r.best_policy_row(), tactile) {
            let _ = writeln!(
                report,
                "| {} | {} | {:.3} [{:.3}, {:.3}] | {:.3} [{:.3}, {:.3}] | {:+.1} |",
                r.suite.name(),
                best.trials.name,
                best.trials.success_rate,
                best.trials.ci95.0,
                best.trials.ci95.1,
                t.trials.success_rate,
                t.trials.ci95.0,
                t.trials.ci95.1,
                100.0 * (best.trials.success_rate - t.trials.success_rate)
            );
        }
    }
    report.push('\n');
    for r in &runs {
        let _ = writeln!(
            report,
            "## {} ({} observations)\n\n{}\n{}",
            r.suite.name(),
            r.models[0].pomdp.num_observations(),
            table(&r.rows),
            verdict(r)
        );
    }
    report.push_str("![success per suite](sensors.svg)\n");
    let report_path = args.out.join("report.md");
    write_file(&report_path, report.as_bytes())?;
    if args.json.json {
        let suites: Vec<serde_json::Value> = runs
            .iter()
            .map(|r| serde_json::json!({"suite": r.suite.name(), "policies": r.rows}))
            .collect();
        let value = serde_json::json!({ "suites": suites, "report": report_path.display().to_string() });
        println!("{}", serde_json::to_string(&value)?);
    } else {
        for r in &runs {
            println!("suite {}:", r.suite.name());
            print!("{}", table(&r.rows));
            print!("{}", verdict(r));
        }
        eprintln!("wrote {} and {}", report_path.display(), figure.display());
    }
    Ok(())
}

/// Checks, before any work, that the figure of `grasp replay` can be
/// written and is none of the run's files it reads (`run.ron`,
/// `config.ron`, and `more`, names in the run's folder).
fn check_replay_files(args: &ReplayArgs, more: &[&String]) -> Result<()> {
    crate::plots::check_figure_path(&args.out)?;
    let mut files = Files::new().output(&args.out);
    for name in ["run.ron", "config.ron"]
        .into_iter()
        .chain(more.iter().map(|s| s.as_str()))
    {
        files = files.input(args.run.join(name));
    }
    files.check()
}

/// `pomdp grasp replay`: one trial episode of a finished run, redrawn.
pub fn replay(args: &ReplayArgs) -> Result<()> {
    check_replay_files(args, &[])?;
    let read = |name: &str| -> Result<String> {
        let path = args.run.join(name);
        std::fs::read_to_string(&path)
            .with_context(|| format!("cannot read {} (is {} a grasp run?)", shown(&path), shown(&args.run)))
    };
    let manifest: Manifest = pomdp_gripper::error::from_ron(&read("run.ron")?, "run.ron")?;
    let params = GripperParams::from_ron(&read("config.ron")?, &args.run.join("config.ron").display().to_string())?;
    let config = params.check()?;
    if args.episode >= config.params.trials.episodes as u64 {
        bail!(
            "--episode {}: the run has trial episodes 0 to {}",
            args.episode,
            config.params.trials.episodes.saturating_sub(1)
        );
    }
    let suite = SensorSuite::from_name(&manifest.suite, config.params.pads)?;
    let joints = pomdp_gripper::ObservationModel::build(&config);
    let classes = pomdp_gripper::finger_readings::ReadingClasses::new(&joints, suite);
    let rules = pomdp_gripper::pipeline::rule_controllers(&config, &classes);
    let setup = pomdp_gripper::trials::TrialSetup { config: &config, suite };
    let trace = if let Some(rule) = rules.iter().find(|r| r.name() == args.policy) {
        setup.trace(rule.as_ref(), args.episode)?
    } else {
        let Some((_, model_file, policy_file)) = manifest.policies.iter().find(|(n, _, _)| *n == args.policy) else {
            let mut names: Vec<String> = rules.iter().map(|r| r.name()).collect();
            names.extend(manifest.policies.iter().map(|p| p.0.clone()));
            bail!(
                "no policy `{}` in {}; the run has {}",
                shown(&args.policy),
                shown(&args.run),
                names.join(", ")
            );
        };
        check_replay_files(args, &[model_file, policy_file])?;
        let model = pomdp_core::load_model_with(args.run.join(model_file), &crate::cli::read_options())?.model;
        let policy = pomdp_solvers::read_policy(args.run.join(policy_file))?;
        policy.check_fits(&model)?;
        let encoder: &dyn pomdp_gripper::controllers::ObservationEncoder = if manifest.model == "position" {
            &classes
        } else {
            &pomdp_gripper::controllers::RightFingerReading
        };
        let controller = pomdp_gripper::controllers::BeliefController {
            name: args.policy.clone(),
            model: &model,
            policy: &policy,
            encoder,
        };
        setup.trace(&controller, args.episode)?
    };
    crate::plots::replay(&config, &classes, &args.policy, args.episode, &trace, &args.out)?;
    eprintln!(
        "episode {} of {}: {} in {} steps; wrote {}",
        args.episode,
        args.policy,
        if trace.result.success { "held" } else { "not held" },
        trace.result.steps,
        args.out.display()
    );
    Ok(())
}
