//! What the subcommands share, so that no command imports another: the
//! common options, the Ctrl-C flag, progress bars, the formatting of
//! optional figures, the grasp configuration's loading, the one rule that
//! derives the trials' seed from `--seed`, and solver selection with
//! `--set`.

use std::io::IsTerminal;
use std::ops::RangeInclusive;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Duration;

use anyhow::{Context, Result};
use clap::Args;
use clap::builder::RangedU64ValueParser;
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
            let text = std::fs::read_to_string(p).with_context(|| format!("cannot read {}", shown(p)))?;
            GripperParams::from_ron(&text, &p.display().to_string())?
        }
        None => GripperParams::from_ron(DEFAULT_CONFIG, "<embedded default.ron>")?,
    })
}

/// The ranges of the count flags, checked when the command line is
/// parsed, before any work or allocation; each flag's help and
/// docs/cli.md state them.
pub mod limits {
    use std::ops::RangeInclusive;

    /// `--episodes` and `--online-episodes` of `simulate`, `evaluate` and
    /// `bench`: each episode's return is kept (8 bytes).
    pub const EPISODES: RangeInclusive<u64> = 2..=10_000_000;
    /// `--horizon`: steps per episode, or a solver's finite horizon.
    pub const HORIZON: RangeInclusive<u64> = 1..=1_000_000;
    /// `solve --max-iterations`.
    pub const ITERATIONS: RangeInclusive<u64> = 1..=1_000_000_000;
    /// `--simulations`: an online planner's search tree grows with each.
    pub const SIMULATIONS: RangeInclusive<u64> = 1..=1_000_000;
    /// `--particles` of the particle filter, per agent and thread.
    pub const PARTICLES: RangeInclusive<u64> = 1..=1_000_000;
    /// `--scenarios`, DESPOT's `K`.
    pub const SCENARIOS: RangeInclusive<u64> = 1..=100_000;
    /// `--rollout-depth`, POMCP's longest rollout.
    pub const ROLLOUT_DEPTH: RangeInclusive<u64> = 0..=1_000_000;
    /// `--prior-visits`: POMCP's counts are `u32`.
    pub const PRIOR_VISITS: RangeInclusive<u64> = 0..=1_000_000;
    /// `--threads`.
    pub const THREADS: RangeInclusive<u64> = 1..=1024;
    /// `--scenes` of the grasp estimate: the estimate keeps each scene's
    /// counts (about 17 kB) until it sums them.
    pub const SCENES: RangeInclusive<u64> = 1..=50_000;
    /// `grasp estimate --episode-length`.
    pub const EPISODE_LENGTH: RangeInclusive<u64> = 1..=10_000;
    /// Scenes times steps of a grasp estimate: each step's reading is kept
    /// until the estimate sums them.
    pub const ESTIMATE_STEPS: u64 = 10_000_000;
    /// `--episodes` of the grasp trials, per controller.
    pub const TRIAL_EPISODES: RangeInclusive<u64> = 1..=100_000;
}

/// The parser of a count flag whose range is `range` (one of [`limits`]).
pub fn count(range: RangeInclusive<u64>) -> RangedU64ValueParser<usize> {
    RangedU64ValueParser::new().range(range)
}

/// Seconds in a day: the longest `--per-step` and grasp `--time-limit`
/// (the online planners' and the grasp pipeline's own bound).
pub const DAY_SECONDS: u64 = 86_400;
/// Seconds in a year of 365 days: the longest `--time-limit` of `solve` and
/// `bench`.
pub const YEAR_SECONDS: u64 = 365 * DAY_SECONDS;

/// A number of seconds in `(0, max]` as a duration: finite, positive, at
/// most `max` and at least a nanosecond.
fn seconds_at_most(text: &str, max: u64) -> Result<Duration, String> {
    let expected = format!("expected a number of seconds in (0, {max}]");
    let seconds: f64 = text.trim().parse().map_err(|_| expected.clone())?;
    if !(seconds.is_finite() && seconds > 0.0 && seconds <= max as f64) {
        return Err(expected);
    }
    match Duration::try_from_secs_f64(seconds) {
        Ok(d) if !d.is_zero() => Ok(d),
        _ => Err(format!("{expected}, at least a nanosecond")),
    }
}

/// The parser of `--time-limit` in `solve` and `bench`: seconds in (0, a
/// year].
pub fn time_limit(text: &str) -> Result<Duration, String> {
    seconds_at_most(text, YEAR_SECONDS)
}

/// The parser of `--per-step` and of the grasp pipeline's `--time-limit`:
/// seconds in (0, a day].
pub fn seconds_in_a_day(text: &str) -> Result<Duration, String> {
    seconds_at_most(text, DAY_SECONDS)
}

/// The parser of the contact pads' error rates: a probability in [0, 1),
/// as [`pomdp_gripper::PadNoise::check`] requires.
pub fn pad_rate(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(p) if (0.0..1.0).contains(&p) => Ok(p),
        _ => Err("expected a rate in [0, 1)".to_string()),
    }
}

/// Checks the sizes of a grasp configuration (after the command line's
/// overrides) that the CLI's flags bound, so that a configuration file
/// cannot ask for more than the flags may: the estimate's scenes, its
/// scenes times steps, and the trials' episodes.
pub fn check_grasp_sizes(params: &GripperParams) -> Result<()> {
    let within = |field: &str, value: usize, range: RangeInclusive<u64>| -> Result<()> {
        let v = u64::try_from(value).unwrap_or(u64::MAX);
        anyhow::ensure!(
            range.contains(&v),
            "`{field}` is {value}; this command takes {} to {}",
            range.start(),
            range.end()
        );
        Ok(())
    };
    let e = &params.estimation;
    within("estimation.scenes", e.scenes, limits::SCENES)?;
    within("estimation.episode_length", e.episode_length, limits::EPISODE_LENGTH)?;
    let steps = (e.scenes as u64).checked_mul(e.episode_length as u64);
    anyhow::ensure!(
        steps.is_some_and(|s| s <= limits::ESTIMATE_STEPS),
        "`estimation.scenes` x `estimation.episode_length` is {} x {}; this command takes at most {} steps",
        e.scenes,
        e.episode_length,
        limits::ESTIMATE_STEPS
    );
    within("trials.episodes", params.trials.episodes, limits::TRIAL_EPISODES)
}

/// The longest user token an error message repeats; longer ones keep their
/// start and end.
const SHOWN_CHARS: usize = 120;

/// `e` with the user's tokens in its context (the invalid value, the
/// unknown flag, the suggestions) escaped and shortened as [`shown`]
/// shows every other echo, so that a usage error stays one readable line
/// however long or odd the token.
pub fn shown_usage_error(mut e: clap::Error) -> clap::Error {
    use clap::error::ContextValue;
    let escaped: Vec<_> = e
        .context()
        .filter_map(|(kind, value)| match value {
            ContextValue::String(s) => Some((kind, ContextValue::String(shown(s)))),
            ContextValue::Strings(v) => Some((kind, ContextValue::Strings(v.iter().map(shown).collect()))),
            ContextValue::StyledStr(s) => Some((kind, ContextValue::StyledStr(shown(s.to_string()).into()))),
            ContextValue::StyledStrs(v) => Some((
                kind,
                ContextValue::StyledStrs(v.iter().map(|s| shown(s.to_string()).into()).collect()),
            )),
            _ => None,
        })
        .collect();
    for (kind, value) in escaped {
        e.insert(kind, value);
    }
    e
}

/// A user's text (a name, a path) as an error message repeats it:
/// control characters escaped (a newline as `\n`) and, past 120
/// characters, shortened to its start and end around `...`.
pub fn shown(text: impl AsRef<std::ffi::OsStr>) -> String {
    let text = text.as_ref().to_string_lossy();
    let escaped: Vec<String> = text
        .chars()
        .map(|c| {
            if c.is_control() {
                c.escape_default().to_string()
            } else {
                c.to_string()
            }
        })
        .collect();
    if escaped.len() <= SHOWN_CHARS {
        return escaped.concat();
    }
    let keep = SHOWN_CHARS / 2;
    format!(
        "{}...{}",
        escaped[..keep].concat(),
        escaped[escaped.len() - keep..].concat()
    )
}

/// An error and its causes in one line, `error: cause: cause`, as anyhow's
/// `{:#}` prints them, except that a cause whose text the line already
/// ends with is left out: an error that prints its source as part of its
/// own message is then not followed by that source again.
pub fn error_line(error: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in error.chain() {
        let text = cause.to_string();
        if line.is_empty() {
            line = text;
        } else if !line.ends_with(&text) {
            line.push_str(": ");
            line.push_str(&text);
        }
    }
    line
}

/// A figure or `-` where there is none.
pub fn fmt_opt(x: Option<f64>, digits: usize) -> String {
    x.map_or_else(|| "-".to_string(), |v| format!("{v:.digits$}"))
}

/// The stop flag of [`interrupt_flag`].
fn stop_flag() -> &'static Arc<AtomicBool> {
    static STOP: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    STOP.get_or_init(|| Arc::new(AtomicBool::new(false)))
}

/// Whether the command keeps its best result on a first signal
/// ([`interrupt_flag`] was called).
static KEEPS_RESULT: AtomicBool = AtomicBool::new(false);

/// Whether [`install_signal_handler`] could install its handler.
static HANDLER_INSTALLED: AtomicBool = AtomicBool::new(false);

/// Installs, once at start-up, the handler of Ctrl-C, SIGTERM and SIGHUP.
/// In a command that keeps its best result ([`interrupt_flag`]) the first
/// signal sets the stop flag; otherwise, and at a second signal, the
/// process exits with status 130, but never while a file is being
/// written: it waits for the write to finish (see
/// [`crate::output::writing`]), so that no partial or temporary file is
/// left.
pub fn install_signal_handler() {
    let installed = ctrlc::set_handler(|| {
        if KEEPS_RESULT.load(Ordering::SeqCst) && !stop_flag().swap(true, Ordering::SeqCst) {
            eprintln!(
                "\ninterrupted: finishing the current iteration and keeping the best result (Ctrl-C again to quit)"
            );
            return;
        }
        let _no_write_under_way = crate::output::writing();
        std::process::exit(130);
    });
    HANDLER_INSTALLED.store(installed.is_ok(), Ordering::SeqCst);
}

/// The stop flag that Ctrl-C, SIGTERM or SIGHUP sets, for a command that
/// then finishes its current step and keeps its best result; a second
/// signal exits (see [`install_signal_handler`]).
pub fn interrupt_flag() -> Arc<AtomicBool> {
    KEEPS_RESULT.store(true, Ordering::SeqCst);
    if !HANDLER_INSTALLED.load(Ordering::SeqCst) {
        eprintln!("note: cannot install a Ctrl-C handler; Ctrl-C will not keep the result");
    }
    stop_flag().clone()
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
/// default, one thread per core); clap checks the range
/// ([`limits::THREADS`]).
/// `--memory-budget`: a size in bytes with an optional binary suffix
/// (`K`, `M`, `G`, `T`, each 1024 times the last; a trailing `B` or `iB` is
/// allowed), from 1 MiB to 1 PiB.
pub fn memory_budget(text: &str) -> Result<u64, String> {
    let expected = || "expected a size from 1M to 1P, such as 512M or 8G".to_string();
    let t = text.trim().to_ascii_uppercase();
    let t = t.strip_suffix("IB").or_else(|| t.strip_suffix('B')).unwrap_or(&t);
    let (digits, shift) = match t.chars().last() {
        Some('K') => (&t[..t.len() - 1], 10),
        Some('M') => (&t[..t.len() - 1], 20),
        Some('G') => (&t[..t.len() - 1], 30),
        Some('T') => (&t[..t.len() - 1], 40),
        Some('P') => (&t[..t.len() - 1], 50),
        _ => (t, 0),
    };
    let value: f64 = digits.trim().parse().map_err(|_| expected())?;
    let bytes = value * (1u64 << shift) as f64;
    if !(bytes.is_finite() && ((1u64 << 20) as f64..=(1u64 << 50) as f64).contains(&bytes)) {
        return Err(expected());
    }
    Ok(bytes as u64)
}

/// The model readers' memory budget for this process (`--memory-budget`),
/// set once before any model is read.
static MEMORY_BUDGET: std::sync::OnceLock<u64> = std::sync::OnceLock::new();

/// Sets the readers' memory budget; without the flag they keep
/// [`pomdp_core::system_memory_budget`].
pub fn use_memory_budget(bytes: Option<u64>) {
    if let Some(b) = bytes {
        let _ = MEMORY_BUDGET.set(b);
    }
}

/// The options every model file is read with.
pub fn read_options() -> pomdp_core::ReadOptions {
    MEMORY_BUDGET.get().map_or_else(pomdp_core::ReadOptions::default, |&b| {
        pomdp_core::ReadOptions::with_memory_budget(b)
    })
}

pub fn use_threads(threads: Option<usize>) -> Result<()> {
    let Some(n) = threads else { return Ok(()) };
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build_global()
        .context("--threads: cannot start the thread pool")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn memory_budgets_take_binary_suffixes_within_1m_to_1p() {
        assert_eq!(memory_budget("512M"), Ok(512 << 20));
        assert_eq!(memory_budget("8g"), Ok(8 << 30));
        assert_eq!(memory_budget("1.5GiB"), Ok(3 << 29));
        assert_eq!(memory_budget("2097152"), Ok(2 << 20));
        assert_eq!(memory_budget("1P"), Ok(1 << 50));
        for bad in ["", "x", "0", "1K", "1048575", "2P", "-1G", "NaN", "infG", "1e400", "5Q"] {
            assert!(memory_budget(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn seconds_are_positive_finite_and_bounded() {
        assert_eq!(time_limit("1.5"), Ok(Duration::from_millis(1500)));
        assert_eq!(time_limit("31536000"), Ok(Duration::from_secs(YEAR_SECONDS)));
        assert_eq!(seconds_in_a_day("86400"), Ok(Duration::from_secs(86_400)));
        // What used to overflow an `Instant` or panic in `Duration`.
        for bad in ["0", "-1", "NaN", "inf", "1e19", "1e308", "31536001", "", "x"] {
            assert_eq!(
                time_limit(bad),
                Err("expected a number of seconds in (0, 31536000]".to_string()),
                "{bad}"
            );
        }
        assert!(seconds_in_a_day("86401").is_err());
        assert!(time_limit("1e-300").unwrap_err().ends_with("at least a nanosecond"));
        assert_eq!(pad_rate("0"), Ok(0.0));
        for bad in ["1", "1.5", "-0.1", "NaN"] {
            assert!(pad_rate(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn user_text_in_messages_is_escaped_and_shortened() {
        assert_eq!(shown("a\nb\u{1b}[31m"), "a\\nb\\u{1b}[31m");
        let long = format!("{}{}", "a".repeat(200), "end.pomdp");
        let s = shown(&long);
        assert!(
            s.starts_with("aaaa") && s.contains("a...a") && s.ends_with("end.pomdp"),
            "{s}"
        );
        assert_eq!(s.chars().count(), SHOWN_CHARS + 3);
    }

    #[test]
    fn a_cause_that_its_wrapper_already_shows_is_printed_once() {
        /// An error that shows its source in its own message.
        #[derive(Debug)]
        struct Shows(std::io::Error);
        impl std::fmt::Display for Shows {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                write!(f, "m.pomdp: {}", self.0)
            }
        }
        impl std::error::Error for Shows {
            fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
                Some(&self.0)
            }
        }
        let io = std::io::Error::from(std::io::ErrorKind::NotFound);
        let e = anyhow::Error::new(Shows(io)).context("cannot load model");
        assert_eq!(error_line(&e), "cannot load model: m.pomdp: entity not found");
        let e = anyhow::anyhow!("inner").context("outer");
        assert_eq!(error_line(&e), "outer: inner");
    }

    #[test]
    fn grasp_sizes_beyond_the_flags_ranges_are_refused_by_field() {
        let mut p = load_grasp_params(None).unwrap();
        check_grasp_sizes(&p).unwrap();
        p.estimation.scenes = usize::MAX;
        let e = check_grasp_sizes(&p).unwrap_err().to_string();
        assert_eq!(
            e,
            format!("`estimation.scenes` is {}; this command takes 1 to 50000", usize::MAX)
        );
        p.estimation.scenes = 50_000;
        p.estimation.episode_length = 10_000;
        let e = check_grasp_sizes(&p).unwrap_err().to_string();
        assert!(e.contains("at most 10000000 steps"), "{e}");
        p.estimation.episode_length = 20;
        p.trials.episodes = 0;
        assert!(
            check_grasp_sizes(&p)
                .unwrap_err()
                .to_string()
                .starts_with("`trials.episodes` is 0")
        );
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
