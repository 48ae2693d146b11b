//! The loop that runs a solver, separate from the solvers themselves (as in
//! the argmin crate): it owns the time limit, the iteration limit, the
//! target gap and the stop flag, and reports progress to observers.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use serde::Serialize;

use crate::error::{Error, Result};
use crate::policy::AlphaVectorPolicy;

/// When to stop.
#[derive(Debug, Clone, Default)]
pub struct Termination {
    /// Wall-clock budget.
    pub time_limit: Option<Duration>,
    /// Number of solver iterations.
    pub max_iterations: Option<usize>,
    /// Stop once `upper - lower` at the start belief is at most this.
    pub target_gap: Option<f64>,
    /// Set from elsewhere (a Ctrl-C handler) to stop at the next check.
    pub stop: Option<Arc<AtomicBool>>,
}

impl Termination {
    /// Checks the limits.
    pub fn check(self) -> Result<Self> {
        if let Some(g) = self.target_gap
            && !(g >= 0.0 && g.is_finite())
        {
            return Err(Error::InvalidParameter {
                name: "target_gap",
                message: format!("{g} is not a non-negative number"),
            });
        }
        Ok(self)
    }
}

/// What a solver may consult inside an iteration to stop early.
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

    /// True once the deadline has passed or the stop flag is set. Solvers
    /// with long iterations call this between units of work and keep what
    /// they have.
    pub fn exhausted(&self) -> bool {
        self.deadline.is_some_and(|d| Instant::now() >= d)
            || self.stop.as_ref().is_some_and(|s| s.load(Ordering::Relaxed))
    }
}

/// The state of a solver after an iteration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Status {
    /// Lower bound on the optimal value at the start belief, if the solver
    /// has one.
    pub lower: Option<f64>,
    /// Upper bound at the start belief, if the solver has one.
    pub upper: Option<f64>,
    pub alpha_vectors: usize,
    pub beliefs: usize,
}

/// The outcome of one iteration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepOutcome {
    /// More iterations may improve the result.
    Continue,
    /// The solver has converged (or finished its finite horizon).
    Converged,
}

/// A solver that improves its result one iteration at a time.
pub trait Solver {
    /// The algorithm's short name (`qmdp`, `pbvi`, ...).
    fn name(&self) -> &'static str;

    /// Runs one iteration. `budget` lets a long iteration stop early; the
    /// solver then keeps a valid result.
    fn step(&mut self, budget: &Budget) -> Result<StepOutcome>;

    /// Bounds and sizes now.
    fn status(&self) -> Status;

    /// The best policy so far.
    fn policy(&self) -> AlphaVectorPolicy;
}

/// One row of progress.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Progress {
    pub iteration: usize,
    pub seconds: f64,
    #[serde(flatten)]
    pub status: Status,
}

impl Progress {
    /// `upper - lower`, where both exist.
    pub fn gap(&self) -> Option<f64> {
        Some(self.status.upper? - self.status.lower?)
    }
}

/// Receives progress after every iteration.
pub trait Observer {
    fn observe(&mut self, progress: &Progress);
}

/// Why the run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    Converged,
    TargetGap,
    TimeLimit,
    IterationLimit,
    Interrupted,
}

/// What a run did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SolveReport {
    pub solver: String,
    pub stop_reason: StopReason,
    pub iterations: usize,
    pub seconds: f64,
    pub lower_bound: Option<f64>,
    pub upper_bound: Option<f64>,
    pub alpha_vectors: usize,
    pub beliefs: usize,
    /// Progress after every iteration.
    pub history: Vec<Progress>,
}

/// A policy and the report of the run that made it.
#[derive(Debug, Clone)]
pub struct Solution {
    pub policy: AlphaVectorPolicy,
    pub report: SolveReport,
}

/// Runs `solver` until a termination rule fires, reporting to `observers`
/// after every iteration. When time runs out or the stop flag is set, the
/// best policy so far is returned.
pub fn solve(
    solver: &mut dyn Solver,
    termination: &Termination,
    observers: &mut [&mut dyn Observer],
) -> Result<Solution> {
    let start = Instant::now();
    let budget = Budget {
        deadline: termination.time_limit.map(|t| start + t),
        stop: termination.stop.clone(),
    };
    let interrupted = || termination.stop.as_ref().is_some_and(|s| s.load(Ordering::Relaxed));
    let mut history = Vec::new();
    let mut iteration = 0;
    let reason = loop {
        if interrupted() {
            break StopReason::Interrupted;
        }
        if budget.deadline.is_some_and(|d| Instant::now() >= d) {
            break StopReason::TimeLimit;
        }
        if termination.max_iterations.is_some_and(|m| iteration >= m) {
            break StopReason::IterationLimit;
        }
        let outcome = solver.step(&budget)?;
        iteration += 1;
        let progress = Progress {
            iteration,
            seconds: start.elapsed().as_secs_f64(),
            status: solver.status(),
        };
        for o in observers.iter_mut() {
            o.observe(&progress);
        }
        history.push(progress);
        if outcome == StepOutcome::Converged {
            break StopReason::Converged;
        }
        if let (Some(target), Some(gap)) = (termination.target_gap, progress.gap())
            && gap <= target
        {
            break StopReason::TargetGap;
        }
    };
    let status = solver.status();
    Ok(Solution {
        policy: solver.policy(),
        report: SolveReport {
            solver: solver.name().to_string(),
            stop_reason: reason,
            iterations: iteration,
            seconds: start.elapsed().as_secs_f64(),
            lower_bound: status.lower,
            upper_bound: status.upper,
            alpha_vectors: status.alpha_vectors,
            beliefs: status.beliefs,
            history,
        },
    })
}
