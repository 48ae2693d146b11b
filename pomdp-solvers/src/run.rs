//! The loop that runs a solver, separate from the solvers themselves (as in
//! the argmin crate's `Executor`): it owns the time limit, the iteration
//! limit, the target gap and the stop flag, and reports to observers.
//!
//! A run has two phases. [`Solver::init`] does the set-up (the bounds a
//! solver starts from, its belief set) under the run's budget; then
//! [`Solver::step`] runs one iteration at a time. Observers hear of both
//! phases and of the end ([`Observer::observe_init`],
//! [`Observer::observe_iter`], [`Observer::observe_final`]). Departing from
//! argmin, the budget is also checked inside iterations: a solver whose
//! iteration is long asks [`Budget::exhausted`] between units of work and
//! keeps a valid result.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use pomdp_core::{Check, checked};
use serde::Serialize;

use crate::error::{Error, Result};
use crate::policy::AlphaVectorPolicy;
use pomdp_core::InvalidParameter;

/// When to stop, before checking.
#[derive(Debug, Clone, Default)]
pub struct Termination {
    /// Wall-clock budget, set-up included.
    pub time_limit: Option<Duration>,
    /// Number of solver iterations.
    pub max_iterations: Option<usize>,
    /// Stop once `upper - lower` at the start belief is at most this.
    pub target_gap: Option<f64>,
    /// Set from elsewhere (a Ctrl-C handler) to stop at the next check.
    pub stop: Option<Arc<AtomicBool>>,
}

checked! {
    /// A checked [`Termination`], the only form [`solve`] takes.
    #[derive(Debug, Clone)]
    pub struct TerminationRule(Termination);
}

impl Check for Termination {
    type Checked = TerminationRule;
    type Error = Error;

    fn check(self) -> Result<TerminationRule> {
        if let Some(g) = self.target_gap
            && !(g >= 0.0 && g.is_finite())
        {
            return Err(Error::InvalidParameter(InvalidParameter {
                name: "target_gap",
                message: format!("{g} is not a non-negative number"),
            }));
        }
        if self.time_limit.is_some_and(|t| t.is_zero()) {
            return Err(Error::InvalidParameter(InvalidParameter {
                name: "time_limit",
                message: "must be positive".into(),
            }));
        }
        Ok(TerminationRule::from_checked(self))
    }
}

/// What a solver may consult inside its set-up and its iterations to stop
/// early.
#[derive(Debug, Clone)]
pub struct Budget {
    deadline: Option<Instant>,
    stop: Option<Arc<AtomicBool>>,
}

impl Budget {
    /// A budget that never runs out.
    pub fn unlimited() -> Self {
        Self {
            deadline: None,
            stop: None,
        }
    }

    /// A budget already spent: work that checks it does none.
    pub fn exhausted_now() -> Self {
        Self {
            deadline: Some(Instant::now()),
            stop: None,
        }
    }

    /// A budget of `limit` from now (none for `None`), stopped early by
    /// `stop`. A limit too far away to be an instant is no limit.
    pub fn new(limit: Option<Duration>, stop: Option<Arc<AtomicBool>>) -> Self {
        Self {
            deadline: limit.and_then(|t| Instant::now().checked_add(t)),
            stop,
        }
    }

    /// True once the deadline has passed or the stop flag is set. Solvers
    /// with long iterations call this between units of work and keep what
    /// they have.
    pub fn exhausted(&self) -> bool {
        self.deadline.is_some_and(|d| Instant::now() >= d) || self.interrupted()
    }

    /// True once the stop flag is set.
    pub fn interrupted(&self) -> bool {
        self.stop.as_ref().is_some_and(|s| s.load(Ordering::Relaxed))
    }

    /// True once the deadline has passed.
    pub fn timed_out(&self) -> bool {
        self.deadline.is_some_and(|d| Instant::now() >= d)
    }

    /// The budget for one part of the work: `share` of the time left (all
    /// of it at 1), with the same stop flag. A set-up uses it so that a
    /// dear starting bound leaves time for the iterations.
    pub fn share(&self, share: f64) -> Budget {
        let deadline = self.deadline.map(|d| {
            let now = Instant::now();
            let left = d.saturating_duration_since(now);
            now + left.mul_f64(share.clamp(0.0, 1.0))
        });
        Budget {
            deadline,
            stop: self.stop.clone(),
        }
    }
}

/// The state of a solver after its set-up or an iteration.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Status {
    /// Lower bound on the optimal value at the start belief, if the solver
    /// has one.
    pub lower: Option<f64>,
    /// Upper bound at the start belief, if the solver has one.
    pub upper: Option<f64>,
    /// Vectors of the lower bound or the policy.
    pub alpha_vectors: usize,
    /// Beliefs the solver backs up at (PBVI's and Perseus's belief sets).
    pub belief_points: usize,
    /// Points of a point-set upper bound (HSVI's sawtooth points).
    pub upper_points: usize,
}

/// A solver's own figures, reported beside its [`Status`] (argmin's `KV`):
/// name and value.
pub type Metrics = Vec<(&'static str, f64)>;

/// The outcome of one iteration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepOutcome {
    /// More iterations may improve the result.
    Continue,
    /// The solver has converged (or finished its finite horizon).
    Converged,
}

/// A solver that improves its result one iteration at a time.
///
/// A solver is built cheaply; [`Solver::init`] does its set-up, under the
/// run's budget, before the first [`Solver::step`]. Its status and policy
/// are valid after `init`, also when the budget cut the set-up short.
pub trait Solver {
    /// The algorithm's short name (`qmdp`, `pbvi`, ...).
    fn name(&self) -> &'static str;

    /// The set-up before the first iteration. `budget` covers it: a set-up
    /// that runs out keeps valid (looser) starting bounds.
    fn init(&mut self, _budget: &Budget) -> Result<()> {
        Ok(())
    }

    /// Runs one iteration. `budget` lets a long iteration stop early; the
    /// solver then keeps a valid result.
    fn step(&mut self, budget: &Budget) -> Result<StepOutcome>;

    /// Bounds and sizes now.
    fn status(&self) -> Status;

    /// The solver's own figures now (none by default).
    fn metrics(&self) -> Metrics {
        Metrics::new()
    }

    /// The best policy so far.
    fn policy(&self) -> AlphaVectorPolicy;
}

/// One row of progress: after the set-up (iteration 0) or an iteration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Progress {
    /// Iterations done: 0 after the set-up, then 1, 2, ...
    pub iteration: usize,
    /// Wall-clock seconds since the run started, set-up included.
    pub seconds: f64,
    /// The solver's bounds and sizes then (its fields sit beside the
    /// others when serialized).
    #[serde(flatten)]
    pub status: Status,
    /// The solver's own figures then ([`Solver::metrics`]).
    pub metrics: Metrics,
}

impl Progress {
    /// `upper - lower`, where both exist.
    pub fn gap(&self) -> Option<f64> {
        Some(self.status.upper? - self.status.lower?)
    }
}

/// Hears of a run's phases. Every hook does nothing by default.
pub trait Observer {
    /// After the set-up, with iteration 0.
    fn observe_init(&mut self, _progress: &Progress) {}
    /// After every iteration.
    fn observe_iter(&mut self, _progress: &Progress) {}
    /// At the end, with the run's report.
    fn observe_final(&mut self, _report: &SolveReport) {}
}

/// A closure observes every progress report, the set-up's and each
/// iteration's.
///
/// # Examples
///
/// ```
/// use pomdp_classic::tiger::TigerParams;
/// use pomdp_solvers::{Check, Horizon, Qmdp, Termination, solve};
///
/// let model = TigerParams::default().build()?;
/// let mut qmdp = Qmdp::new(&model, model.start_belief(), Horizon::Infinite, 1e-3)?;
/// let mut uppers = Vec::new();
/// let mut record = |p: &pomdp_solvers::Progress| uppers.push(p.status.upper.unwrap());
/// let rule = Termination { max_iterations: Some(5), ..Termination::default() }.check()?;
/// let report = solve(&mut qmdp, &rule, &mut [&mut record])?.report;
/// // The set-up and each iteration, each upper bound no higher than the last.
/// assert_eq!(uppers.len(), report.iterations + 1);
/// assert!(uppers.windows(2).all(|w| w[1] <= w[0]));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
impl<F: FnMut(&Progress)> Observer for F {
    fn observe_init(&mut self, progress: &Progress) {
        self(progress)
    }

    fn observe_iter(&mut self, progress: &Progress) {
        self(progress)
    }
}

/// Why the run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// The solver converged, or finished its finite horizon
    /// ([`StepOutcome::Converged`]).
    Converged,
    /// The gap at the start belief reached [`Termination::target_gap`].
    TargetGap,
    /// [`Termination::time_limit`] ran out.
    TimeLimit,
    /// [`Termination::max_iterations`] iterations ran.
    IterationLimit,
    /// The stop flag ([`Termination::stop`]) was set.
    Interrupted,
}

/// What a run did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SolveReport {
    /// The solver's short name ([`Solver::name`]).
    pub solver: String,
    /// Why the run ended.
    pub stop_reason: StopReason,
    /// Iterations run after the set-up.
    pub iterations: usize,
    /// The whole run, set-up included.
    pub seconds: f64,
    /// The set-up phase ([`Solver::init`]).
    pub init_seconds: f64,
    /// The final lower bound at the start belief, if the solver has one.
    pub lower_bound: Option<f64>,
    /// The final upper bound at the start belief, if the solver has one.
    pub upper_bound: Option<f64>,
    /// Vectors of the final lower bound or policy.
    pub alpha_vectors: usize,
    /// Beliefs of the final belief set (PBVI and Perseus; 0 for the others).
    pub belief_points: usize,
    /// Points of the final point-set upper bound (HSVI; 0 for the others).
    pub upper_points: usize,
    /// The solver's own figures at the end.
    pub metrics: Metrics,
    /// Progress after the set-up, after every iteration that moved a
    /// bound, and after the last iteration: a curve of the bounds over
    /// time without the runs of iterations that left both as they were
    /// (a tree search at its memory may make millions of those), so the
    /// first time each bound reached a value is always in it.
    pub history: Vec<Progress>,
}

/// A policy and the report of the run that made it.
#[derive(Debug, Clone)]
pub struct Solution {
    /// The solver's policy at the end ([`Solver::policy`]).
    pub policy: AlphaVectorPolicy,
    /// What the run did.
    pub report: SolveReport,
}

/// Runs `solver`'s set-up, then its iterations until a termination rule
/// fires, reporting to `observers`. When time runs out or the stop flag is
/// set, the best policy so far is returned.
///
/// A bound at b0 that becomes NaN or infinite after the set-up or an
/// iteration, and a policy vector with such an entry at the end, stop the
/// run with [`Error::NonFinite`] instead of a "converged" report: the
/// solver's arithmetic overflowed.
///
/// # Examples
///
/// ```
/// use pomdp_classic::tiger::TigerParams;
/// use pomdp_solvers::{Check, Horizon, Qmdp, StopReason, Termination, solve};
///
/// let model = TigerParams::default().build()?;
/// let b0 = model.start_belief();
/// let mut qmdp = Qmdp::new(&model, b0.clone(), Horizon::Infinite, 1e-3)?;
/// let solution = solve(&mut qmdp, &Termination::default().check()?, &mut [])?;
/// let report = &solution.report;
/// // QMDP on Tiger reaches its fixed point in one sweep (-1 + 0.95 * 200
/// // at b0: listen, then the MDP's value) and sees no change in the next.
/// assert_eq!((report.stop_reason, report.iterations), (StopReason::Converged, 2));
/// assert_eq!(report.history.len(), 3);
/// let upper = report.upper_bound.unwrap();
/// assert!((upper - 189.0).abs() < 1e-9);
/// assert!((solution.policy.vector_value(&b0) - upper).abs() < 1e-12);
/// // A limit of one iteration stops the run before it converges.
/// let mut qmdp = Qmdp::new(&model, b0, Horizon::Infinite, 1e-3)?;
/// let once = Termination { max_iterations: Some(1), ..Termination::default() }.check()?;
/// let report = solve(&mut qmdp, &once, &mut [])?.report;
/// assert_eq!((report.stop_reason, report.iterations), (StopReason::IterationLimit, 1));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn solve(
    solver: &mut dyn Solver,
    termination: &TerminationRule,
    observers: &mut [&mut dyn Observer],
) -> Result<Solution> {
    let start = Instant::now();
    let budget = Budget::new(termination.time_limit, termination.stop.clone());
    let snapshot = |solver: &dyn Solver, iteration: usize| Progress {
        iteration,
        seconds: start.elapsed().as_secs_f64(),
        status: solver.status(),
        metrics: solver.metrics(),
    };
    solver.init(&budget)?;
    let init = snapshot(solver, 0);
    check_finite(&init.status, 0)?;
    let init_seconds = init.seconds;
    for o in observers.iter_mut() {
        o.observe_init(&init);
    }
    let mut history = vec![init];
    let mut unrecorded: Option<Progress> = None;
    let mut iteration = 0;
    let reason = loop {
        if budget.interrupted() {
            break StopReason::Interrupted;
        }
        if budget.timed_out() {
            break StopReason::TimeLimit;
        }
        if termination.max_iterations.is_some_and(|m| iteration >= m) {
            break StopReason::IterationLimit;
        }
        let outcome = solver.step(&budget)?;
        iteration += 1;
        let progress = snapshot(solver, iteration);
        check_finite(&progress.status, iteration)?;
        for o in observers.iter_mut() {
            o.observe_iter(&progress);
        }
        let gap = progress.gap();
        let moved = history.last().is_none_or(|last: &Progress| {
            let same = |x: Option<f64>, y: Option<f64>| x.map(f64::to_bits) == y.map(f64::to_bits);
            !(same(last.status.lower, progress.status.lower) && same(last.status.upper, progress.status.upper))
        });
        if moved {
            history.push(progress);
            unrecorded = None;
        } else {
            unrecorded = Some(progress);
        }
        if outcome == StepOutcome::Converged {
            break StopReason::Converged;
        }
        if let (Some(target), Some(gap)) = (termination.target_gap, gap)
            && gap <= target
        {
            break StopReason::TargetGap;
        }
    };
    history.extend(unrecorded);
    let status = solver.status();
    let policy = solver.policy();
    if let Some((k, s, value)) = policy.alphas.first_non_finite() {
        return Err(Error::NonFinite {
            what: format!("entry {s} of alpha vector {k} of the policy"),
            iteration,
            value,
        });
    }
    let report = SolveReport {
        solver: solver.name().to_string(),
        stop_reason: reason,
        iterations: iteration,
        seconds: start.elapsed().as_secs_f64(),
        init_seconds,
        lower_bound: status.lower,
        upper_bound: status.upper,
        alpha_vectors: status.alpha_vectors,
        belief_points: status.belief_points,
        upper_points: status.upper_points,
        metrics: solver.metrics(),
        history,
    };
    for o in observers.iter_mut() {
        o.observe_final(&report);
    }
    Ok(Solution { policy, report })
}

/// [`Error::NonFinite`] for a bound at b0 that is NaN or infinite: a
/// solver's arithmetic overflowed, and its "bound" bounds nothing.
fn check_finite(status: &Status, iteration: usize) -> Result<()> {
    for (what, bound) in [("lower bound at b0", status.lower), ("upper bound at b0", status.upper)] {
        if let Some(value) = bound.filter(|v| !v.is_finite()) {
            return Err(Error::NonFinite {
                what: what.to_string(),
                iteration,
                value,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::alpha::AlphaSet;
    use crate::policy::BoundKind;

    /// A solver whose bounds close by halves: lower `-gap`, upper `+gap`
    /// with the gap halving every iteration, converging at `converge_at`
    /// and setting the stop flag at `interrupt_at`.
    struct Halving {
        gap: f64,
        iterations: usize,
        converge_at: usize,
        interrupt_at: Option<(usize, Arc<AtomicBool>)>,
        init_runs: usize,
        sleep: Duration,
        /// The gap halves on every iteration that is a multiple of this.
        halve_every: usize,
    }

    impl Halving {
        fn new(converge_at: usize) -> Self {
            Self {
                gap: 1.0,
                iterations: 0,
                converge_at,
                interrupt_at: None,
                init_runs: 0,
                sleep: Duration::ZERO,
                halve_every: 1,
            }
        }
    }

    impl Solver for Halving {
        fn name(&self) -> &'static str {
            "halving"
        }

        fn init(&mut self, _budget: &Budget) -> Result<()> {
            self.init_runs += 1;
            self.gap = 2.0;
            Ok(())
        }

        fn step(&mut self, _budget: &Budget) -> Result<StepOutcome> {
            std::thread::sleep(self.sleep);
            self.iterations += 1;
            if self.iterations.is_multiple_of(self.halve_every) {
                self.gap /= 2.0;
            }
            if let Some((at, flag)) = &self.interrupt_at
                && self.iterations == *at
            {
                flag.store(true, Ordering::Relaxed);
            }
            Ok(if self.iterations >= self.converge_at {
                StepOutcome::Converged
            } else {
                StepOutcome::Continue
            })
        }

        fn status(&self) -> Status {
            Status {
                lower: Some(-self.gap / 2.0),
                upper: Some(self.gap / 2.0),
                alpha_vectors: 1,
                ..Status::default()
            }
        }

        fn metrics(&self) -> Metrics {
            vec![("init_runs", self.init_runs as f64)]
        }

        fn policy(&self) -> AlphaVectorPolicy {
            let mut set = AlphaSet::new(1);
            set.push(0, &[0.0]);
            AlphaVectorPolicy::new("halving", BoundKind::Lower, set)
        }
    }

    /// A solver whose upper bound becomes `bad` at iteration `at`, or, with
    /// `at` 0, whose policy holds `bad`.
    struct Overflowing {
        bad: f64,
        at: usize,
        iterations: usize,
    }

    impl Solver for Overflowing {
        fn name(&self) -> &'static str {
            "overflowing"
        }

        fn step(&mut self, _budget: &Budget) -> Result<StepOutcome> {
            self.iterations += 1;
            Ok(if self.iterations >= 5 {
                StepOutcome::Converged
            } else {
                StepOutcome::Continue
            })
        }

        fn status(&self) -> Status {
            let upper = if self.at > 0 && self.iterations >= self.at {
                self.bad
            } else {
                1.0
            };
            Status {
                lower: Some(0.0),
                upper: Some(upper),
                ..Status::default()
            }
        }

        fn policy(&self) -> AlphaVectorPolicy {
            let mut set = AlphaSet::new(2);
            set.push(0, &[1.0, if self.at == 0 { self.bad } else { 2.0 }]);
            AlphaVectorPolicy::new("overflowing", BoundKind::Upper, set)
        }
    }

    #[test]
    fn a_bound_or_vector_that_goes_non_finite_stops_the_run_with_an_error() {
        let rule = Termination::default().check().unwrap();
        let run = |bad: f64, at: usize| {
            let mut s = Overflowing { bad, at, iterations: 0 };
            match solve(&mut s, &rule, &mut []) {
                Err(Error::NonFinite { what, iteration, value }) => (what, iteration, value),
                Err(e) => panic!("{e}"),
                Ok(s) => panic!("{:?}", s.report.stop_reason),
            }
        };
        let (what, iteration, value) = run(f64::INFINITY, 3);
        assert_eq!(
            (what.as_str(), iteration, value),
            ("upper bound at b0", 3, f64::INFINITY)
        );
        let (what, iteration, value) = run(f64::NAN, 1);
        assert_eq!((what.as_str(), iteration), ("upper bound at b0", 1));
        assert!(value.is_nan());
        // Bounds fine to the end, a vector not: caught at the end, after
        // the run's five iterations.
        let (what, iteration, _) = run(f64::NEG_INFINITY, 0);
        assert_eq!(
            (what.as_str(), iteration),
            ("entry 1 of alpha vector 0 of the policy", 5)
        );
        let e = Error::NonFinite {
            what: "upper bound at b0".into(),
            iteration: 3,
            value: f64::INFINITY,
        };
        assert_eq!(
            e.to_string(),
            "upper bound at b0 is inf after iteration 3 (0: the set-up): the solver's arithmetic overflowed"
        );
    }

    /// Records which hooks ran, in order.
    #[derive(Default)]
    struct Log(Vec<String>);

    impl Observer for Log {
        fn observe_init(&mut self, p: &Progress) {
            self.0.push(format!("init {}", p.iteration));
        }
        fn observe_iter(&mut self, p: &Progress) {
            self.0.push(format!("iter {}", p.iteration));
        }
        fn observe_final(&mut self, r: &SolveReport) {
            self.0.push(format!("final {:?}", r.stop_reason));
        }
    }

    fn run(solver: &mut Halving, termination: Termination) -> (SolveReport, Vec<String>) {
        let mut log = Log::default();
        let rule = termination.check().unwrap();
        let report = solve(solver, &rule, &mut [&mut log]).unwrap().report;
        (report, log.0)
    }

    #[test]
    fn the_history_keeps_the_iterations_that_moved_a_bound_and_the_last() {
        let mut s = Halving::new(100);
        s.halve_every = 3;
        let termination = Termination {
            max_iterations: Some(10),
            ..Termination::default()
        };
        let (r, log) = run(&mut s, termination);
        // Observers still see every iteration.
        assert_eq!(log.iter().filter(|l| l.starts_with("iter")).count(), 10);
        let kept: Vec<usize> = r.history.iter().map(|p| p.iteration).collect();
        assert_eq!(kept, [0, 3, 6, 9, 10]);
        assert_eq!(r.history[3].gap(), Some(0.25));
        assert_eq!(r.history[4].gap(), Some(0.25));
    }

    #[test]
    fn convergence_ends_the_run_after_the_set_up_and_every_hook() {
        let mut s = Halving::new(3);
        let (r, log) = run(&mut s, Termination::default());
        assert_eq!(r.stop_reason, StopReason::Converged);
        assert_eq!(r.iterations, 3);
        assert_eq!(log, ["init 0", "iter 1", "iter 2", "iter 3", "final Converged"]);
        // The set-up ran once, before the first iteration: the gap starts
        // at init's 2 and halves three times.
        assert_eq!(r.metrics, vec![("init_runs", 1.0)]);
        assert_eq!(r.history.len(), 4);
        assert_eq!(r.history[0].gap(), Some(2.0));
        assert_eq!(r.history[3].gap(), Some(0.25));
        assert!(r.init_seconds <= r.seconds);
    }

    #[test]
    fn the_target_gap_and_the_iteration_limit_stop_the_run() {
        // Gaps 1, 0.5, 0.25, ...: at most 0.3 after two iterations.
        let (r, _) = run(
            &mut Halving::new(100),
            Termination {
                target_gap: Some(0.3),
                ..Termination::default()
            },
        );
        assert_eq!((r.stop_reason, r.iterations), (StopReason::TargetGap, 3));
        let (r, _) = run(
            &mut Halving::new(100),
            Termination {
                max_iterations: Some(5),
                ..Termination::default()
            },
        );
        assert_eq!((r.stop_reason, r.iterations), (StopReason::IterationLimit, 5));
    }

    #[test]
    fn the_stop_flag_interrupts_after_the_iteration_that_set_it() {
        let flag = Arc::new(AtomicBool::new(false));
        let mut s = Halving::new(100);
        s.interrupt_at = Some((4, flag.clone()));
        let (r, log) = run(
            &mut s,
            Termination {
                stop: Some(flag),
                ..Termination::default()
            },
        );
        assert_eq!((r.stop_reason, r.iterations), (StopReason::Interrupted, 4));
        assert_eq!(log.last().map(String::as_str), Some("final Interrupted"));
    }

    #[test]
    fn the_time_limit_stops_the_run() {
        // Each iteration sleeps 20 ms against a 1-ms budget: the first
        // check after it finds the time gone, whatever the machine's speed.
        let mut s = Halving::new(100);
        s.sleep = Duration::from_millis(20);
        let (r, _) = run(
            &mut s,
            Termination {
                time_limit: Some(Duration::from_millis(1)),
                ..Termination::default()
            },
        );
        assert_eq!(r.stop_reason, StopReason::TimeLimit);
        assert!(r.iterations <= 1, "{}", r.iterations);
    }

    #[test]
    fn bad_rules_are_errors_and_huge_limits_are_no_limit() {
        let bad = |t: Termination| t.check().is_err();
        assert!(bad(Termination {
            target_gap: Some(f64::NAN),
            ..Termination::default()
        }));
        assert!(bad(Termination {
            target_gap: Some(-1.0),
            ..Termination::default()
        }));
        assert!(bad(Termination {
            time_limit: Some(Duration::ZERO),
            ..Termination::default()
        }));
        // A limit past any instant is accepted and never runs out.
        let budget = Budget::new(Some(Duration::MAX), None);
        assert!(!budget.exhausted());
        assert!(!budget.share(0.5).exhausted());
    }
}
