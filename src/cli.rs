//! What the subcommands share, so that no command imports another: the
//! common options, the Ctrl-C flag, progress bars, the formatting of
//! optional figures, the grasp configuration's loading, the one rule that
//! derives the trials' seed from `--seed`, and solver selection with
//! `--set`.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use pomdp_gripper::pipeline::PipelineProgress;
use pomdp_gripper::{DEFAULT_CONFIG, GripperParams};
use pomdp_solvers::{SolverKind, SolverSettings, configure};

/// `--json`: one JSON object on standard output at the end.
#[derive(Args, Clone, Copy, Debug)]
pub struct JsonArg {
    /// Print one JSON object on standard output at the end.
    #[arg(long)]
    pub json: bool,
}

/// `--config FILE`: a gripper configuration.
#[derive(Args, Clone, Debug)]
pub struct GraspConfigArg {
    /// Gripper configuration (RON); the embedded default when absent.
    #[arg(long)]
    pub config: Option<PathBuf>,
}

/// `--set [SOLVER.]KEY=VALUE`, repeatable: a solver's parameters.
#[derive(Args, Clone, Debug, Default)]
pub struct SetArgs {
    /// Set a solver parameter, `[SOLVER.]KEY=VALUE`, repeatable: for example
    /// `--set hsvi.tree_memory_mib=512` or `--set precision=1e-4` (every
    /// chosen solver with that key). Unknown keys list the known ones.
    #[arg(long = "set", value_name = "[SOLVER.]KEY=VALUE")]
    pub set: Vec<String>,
}

impl SetArgs {
    /// The chosen solvers' settings, with `--set` applied.
    pub fn settings(&self, kinds: &[SolverKind]) -> Result<Vec<SolverSettings>> {
        Ok(configure(kinds, self.set.iter().map(String::as_str))?)
    }
}

/// The seed rule of every command with `--seed S`: the estimates use `S`,
/// the trials `S + 1`, so that trials never meet the scenes an estimate
/// saw.
pub fn trial_seed(seed: u64) -> u64 {
    seed.wrapping_add(1)
}

/// Applies `--seed S` to a gripper configuration by [`trial_seed`].
pub fn seed_grasp_params(params: &mut GripperParams, seed: u64) {
    params.estimation.seed = seed;
    params.exploration.seed = seed;
    params.trials.seed = trial_seed(seed);
}

/// The parameters of a gripper configuration file, or the embedded default.
pub fn load_grasp_params(path: Option<&PathBuf>) -> Result<GripperParams> {
    Ok(match path {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("cannot read {}", p.display()))?;
            GripperParams::from_ron(&text, &p.display().to_string())?
        }
        None => GripperParams::from_ron(DEFAULT_CONFIG, "<embedded default.ron>")?,
    })
}

/// A `--time-limit` in seconds as a duration: positive, finite, and at most
/// a year (a longer one is no limit on any run).
pub fn time_limit(seconds: Option<f64>) -> Result<Option<Duration>> {
    const YEAR: f64 = 365.0 * 86_400.0;
    match seconds {
        None => Ok(None),
        Some(t) if t > 0.0 && t.is_finite() => Ok(Some(Duration::from_secs_f64(t.min(YEAR)))),
        Some(t) => bail!("--time-limit {t}: give a positive number of seconds"),
    }
}

/// A figure or `-` where there is none.
pub fn fmt_opt(x: Option<f64>, digits: usize) -> String {
    x.map_or_else(|| "-".to_string(), |v| format!("{v:.digits$}"))
}

/// A stop flag set by Ctrl-C; a second Ctrl-C exits at once.
pub fn interrupt_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let handler_flag = flag.clone();
    let installed = ctrlc::set_handler(move || {
        if handler_flag.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        eprintln!("\ninterrupted: finishing the current iteration and keeping the best result (Ctrl-C again to quit)");
    });
    if installed.is_err() {
        eprintln!("note: cannot install a Ctrl-C handler; Ctrl-C will not keep the result");
    }
    flag
}

/// A progress bar on a terminal (hidden elsewhere): `total` units, or a
/// spinner when `total` is 0.
pub fn progress_bar(total: u64, what: &str) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let (bar, template) = if total > 0 {
        (
            ProgressBar::new(total),
            format!("{{bar:40}} {{pos}}/{{len}} {what} {{elapsed_precise}} (eta {{eta}})"),
        )
    } else {
        (
            ProgressBar::new_spinner(),
            format!("{{spinner}} {{pos}} {what} {{elapsed_precise}}"),
        )
    };
    bar.set_style(ProgressStyle::with_template(&template).unwrap_or_else(|_| ProgressStyle::default_bar()));
    bar
}

/// The grasp pipeline's progress: one bar per stage, notes on standard
/// error.
pub struct Bars {
    bar: Mutex<Option<ProgressBar>>,
}

impl Bars {
    pub fn new() -> Self {
        Self { bar: Mutex::new(None) }
    }

    /// Removes the current bar.
    pub fn clear(&self) {
        if let Ok(mut b) = self.bar.lock()
            && let Some(bar) = b.take()
        {
            bar.finish_and_clear();
        }
    }
}

impl PipelineProgress for Bars {
    fn stage(&self, name: &str, total: u64) {
        self.clear();
        if let Ok(mut b) = self.bar.lock() {
            *b = Some(progress_bar(total, name));
        }
    }

    fn advance(&self, done: u64) {
        if let Ok(b) = self.bar.lock()
            && let Some(bar) = b.as_ref()
        {
            bar.set_position(done);
        }
    }

    fn note(&self, message: &str) {
        self.clear();
        eprintln!("{message}");
    }
}

/// Sets the global thread pool's size from `--threads` (none: rayon's
/// default, one thread per core).
pub fn use_threads(threads: Option<usize>) -> Result<()> {
    let Some(n) = threads else { return Ok(()) };
    anyhow::ensure!(n >= 1, "--threads must be at least 1");
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build_global()
        .context("--threads: cannot start the thread pool")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_limits_are_checked_and_capped() {
        assert_eq!(time_limit(None).unwrap(), None);
        assert_eq!(time_limit(Some(1.5)).unwrap(), Some(Duration::from_millis(1500)));
        // Past a year is a year: no overflow on 1e19 or the largest float.
        assert_eq!(
            time_limit(Some(f64::MAX)).unwrap(),
            Some(Duration::from_secs(365 * 86_400))
        );
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(time_limit(Some(bad)).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_trials_never_share_the_estimates_seed() {
        let mut p = load_grasp_params(None).unwrap();
        for s in [0, 7, u64::MAX] {
            seed_grasp_params(&mut p, s);
            assert_ne!(p.trials.seed, p.estimation.seed);
            assert_ne!(p.trials.seed, p.exploration.seed);
        }
        assert_eq!(fmt_opt(Some(1.23456), 2), "1.23");
        assert_eq!(fmt_opt(None, 2), "-");
    }
}
