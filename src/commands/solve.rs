//! `pomdp solve`: run a solver with a progress table, keep the best policy
//! on a time limit or Ctrl-C.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use pomdp_solvers::{
    Check, Observer, Progress, SolveReport, SolverKind, SolverSettings, Termination, solve, write_policy,
};

use crate::cli::{JsonArg, SetArgs, count, fmt_opt, interrupt_flag, limits, time_limit};
use crate::model_source::{ModelSource, load, print_warnings};
use crate::output::Files;

#[derive(Args)]
pub struct SolveArgs {
    /// Model file or `gen:NAME`.
    pub model: String,
    /// greedy, qmdp, fib, blind, pbvi, perseus or hsvi.
    #[arg(long, default_value = "perseus")]
    pub solver: SolverKind,
    #[command(flatten)]
    pub set: SetArgs,
    /// Wall-clock budget in seconds, in (0, 31536000] (a year); the best
    /// policy so far is kept.
    #[arg(long, value_name = "SECONDS", value_parser = time_limit)]
    pub time_limit: Option<Duration>,
    /// Convergence precision.
    #[arg(long, default_value_t = 1e-3)]
    pub precision: f64,
    /// Stop once the gap between the bounds at b0 is at most this.
    #[arg(long)]
    pub target_gap: Option<f64>,
    /// Largest number of solver iterations, 1 to 1 000 000 000.
    #[arg(long, value_parser = count(limits::ITERATIONS))]
    pub max_iterations: Option<usize>,
    /// Finite horizon, 1 to 1 000 000; required for undiscounted models.
    #[arg(long, value_parser = count(limits::HORIZON))]
    pub horizon: Option<usize>,
    /// Seed for the randomized solvers.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Write the policy here: `.policy` (SARSOP XML), `.alpha` (pomdp-solve) or `.ron`.
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub json: JsonArg,
}

/// Prints progress rows, at most a few per second, on standard error; on a
/// terminal they go above a spinner that shows the latest figures.
struct ProgressTable {
    bar: Option<ProgressBar>,
    last_print: Option<Instant>,
    pending: Option<Progress>,
}

fn fmt_bound(x: Option<f64>) -> String {
    fmt_opt(x, 6)
}

fn row(p: &Progress) -> String {
    format!(
        "{:>9.2} {:>14} {:>14} {:>12} {:>8} {:>8} {:>7}",
        p.seconds,
        fmt_bound(p.status.lower),
        fmt_bound(p.status.upper),
        fmt_bound(p.gap()),
        p.status.alpha_vectors,
        p.status.belief_points + p.status.upper_points,
        p.iteration
    )
}

/// `points` counts PBVI's and Perseus's beliefs, or HSVI's upper-bound
/// points.
const HEADER: &str = "  seconds          lower          upper          gap   alphas   points    iter";

impl ProgressTable {
    fn new() -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = ProgressBar::new_spinner();
            bar.set_style(
                ProgressStyle::with_template("{spinner} {elapsed_precise} {msg}")
                    .unwrap_or_else(|_| ProgressStyle::default_spinner()),
            );
            bar.enable_steady_tick(Duration::from_millis(120));
            bar
        });
        eprintln!("{HEADER}");
        Self {
            bar,
            last_print: None,
            pending: None,
        }
    }

    fn print(&self, line: String) {
        match &self.bar {
            Some(bar) => bar.println(line),
            None => eprintln!("{line}"),
        }
    }
}

impl Observer for ProgressTable {
    fn observe_init(&mut self, p: &Progress) {
        self.print(row(p));
        self.last_print = Some(Instant::now());
    }

    fn observe_final(&mut self, _: &SolveReport) {
        if let Some(p) = self.pending.take() {
            self.print(row(&p));
        }
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }

    fn observe_iter(&mut self, p: &Progress) {
        if let Some(bar) = &self.bar {
            bar.set_message(format!(
                "lower {} upper {} iteration {}",
                fmt_bound(p.status.lower),
                fmt_bound(p.status.upper),
                p.iteration
            ));
        }
        let due = self
            .last_print
            .is_none_or(|t| t.elapsed() >= Duration::from_millis(500));
        if due {
            self.print(row(p));
            self.last_print = Some(Instant::now());
            self.pending = None;
        } else {
            self.pending = Some(p.clone());
        }
    }
}

pub fn run(args: &SolveArgs) -> Result<()> {
    let kind = args.solver;
    // The output is checked before any work: its format, its folder, and
    // that it is not the model.
    if let Some(out) = &args.out {
        pomdp_solvers::PolicyFormat::from_path(out)?;
        let mut files = Files::new().output(out);
        if let Some(model) = ModelSource::parse(&args.model).file() {
            files = files.input(model);
        }
        files.check()?;
    }
    let loaded = load(&args.model)?;
    print_warnings(&loaded.warnings);
    let model = &loaded.model;
    let mut settings = SolverSettings::new(kind);
    settings.set_precision(args.precision);
    settings.set_seed(args.seed);
    settings.apply(own_settings(kind, &args.set.set)?)?;
    let config = settings.check()?;
    let termination = Termination {
        time_limit: args.time_limit,
        max_iterations: args.max_iterations,
        target_gap: args.target_gap,
        stop: Some(interrupt_flag()),
    }
    .check()?;
    let mut solver = config
        .build(model, args.horizon)
        .map_err(|e| match e {
            pomdp_solvers::Error::NeedsHorizon => anyhow::anyhow!("{e}: pass --horizon H"),
            e => e.into(),
        })
        .with_context(|| format!("cannot start {kind} on {}", loaded.label))?;
    let mut table = ProgressTable::new();
    let solution = solve(solver.as_mut(), &termination, &mut [&mut table])?;
    let r = &solution.report;
    if let Some(out) = &args.out {
        // The writer's errors name the file; a second interrupt waits for
        // the write.
        let _no_exit_while_writing = crate::output::writing();
        write_policy(&solution.policy, out).context("cannot write the policy")?;
        eprintln!("wrote {} ({} vectors)", out.display(), solution.policy.alphas.len());
    }
    if args.json.json {
        let value = serde_json::json!({
            "model": loaded.label,
            "solver": r.solver,
            "lower_bound": r.lower_bound,
            "upper_bound": r.upper_bound,
            "seconds": r.seconds,
            // The set-up (starting bounds, belief sampling), part of `seconds`.
            "init_seconds": r.init_seconds,
            "iterations": r.iterations,
            "alpha_vectors": r.alpha_vectors,
            "belief_points": r.belief_points,
            "upper_points": r.upper_points,
            "metrics": r.metrics.iter().map(|(k, v)| ((*k).to_string(), *v)).collect::<std::collections::BTreeMap<String, f64>>(),
            "stop_reason": r.stop_reason,
            "policy_file": args.out.as_ref().map(|p| p.display().to_string()),
            // [seconds, lower, upper] after every iteration.
            "history": r.history.iter().map(|p| (p.seconds, p.status.lower, p.status.upper)).collect::<Vec<_>>(),
        });
        println!("{}", serde_json::to_string(&value)?);
    } else {
        println!("solver        {}", r.solver);
        println!(
            "stopped       {:?} after {} iterations, {:.3} s",
            r.stop_reason, r.iterations, r.seconds
        );
        println!("lower bound   {}", fmt_bound(r.lower_bound));
        println!("upper bound   {}", fmt_bound(r.upper_bound));
        println!("alpha vectors {}", r.alpha_vectors);
        if args.out.is_none() {
            println!("(use --out FILE.policy|.alpha|.ron to save the policy)");
        }
    }
    Ok(())
}

/// The `--set` assignments for the one solver of a run, its name taken off
/// where they give it. An assignment that names another solver is an error
/// that says which solver to choose, rather than an unknown key of this one
/// (or, as `bench` does with a solver it does not run, nothing).
fn own_settings(kind: SolverKind, assignments: &[String]) -> Result<Vec<&str>> {
    assignments
        .iter()
        .map(|a| {
            // Without `=`, the settings' own error says what form it needs.
            let Some((key, value)) = a.split_once('=') else {
                return Ok(a.as_str());
            };
            match key.trim().split_once('.') {
                Some((solver, key)) if solver != kind.name() => {
                    let other: SolverKind = solver.parse()?;
                    // The key must be the other solver's, as `bench` checks.
                    SolverSettings::new(other).set(key, value)?;
                    anyhow::bail!(
                        "--set {a}: `{key}` is a setting of {other}, but this run's solver is {kind}; choose it with --solver {other}"
                    )
                }
                Some(_) => Ok(a.trim_start().split_once('.').map_or(a.as_str(), |(_, rest)| rest)),
                None => Ok(a.as_str()),
            }
        })
        .collect()
}
