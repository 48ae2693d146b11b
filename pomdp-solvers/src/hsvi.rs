//! Heuristic search value iteration, HSVI2 (Smith, Simmons, "Point-based
//! POMDP algorithms: improved analysis and implementation", UAI 2005; the
//! first HSVI is their UAI 2004 paper).
//!
//! - **Lower bound**: an alpha-vector set, started from the blind-policy
//!   bound and improved by point-based backups at the beliefs of each trial,
//!   deepest first. Vectors are never dropped except when pointwise
//!   dominated, so the greedy policy of the set carries out the plans that
//!   its vectors stand for.
//! - **Upper bound**: the FIB values at the corners plus a point set, read
//!   with the sawtooth interpolation
//!   `V(b) = min(c . b, min_i c . b + (v_i - c . b_i) min_{s in b_i} b(s) / b_i(s))`.
//! - **Trials**: from b0, the action maximises the upper bound's Q value and
//!   the observation maximises `P(o | b, a) (gap(tau(b, a, o)) - eps gamma^-(d+1))`
//!   (weighted excess uncertainty). A trial stops once the gap at depth `d`
//!   is at most `eps gamma^-d`, `eps` the target precision. On the way back
//!   each belief gets an upper-bound point and a backed-up vector.
//!
//! Departures from the paper, for now: no pruning of upper-bound points,
//! and vectors pruned only when pointwise dominated. Each trial aims at half
//! the current gap at b0 (never below the target precision) rather than at
//! the target itself, so that early trials stay shallow, as SARSOP does.

use pomdp_core::{Belief, BeliefUpdater, Pomdp};

use crate::alpha::AlphaSet;
use crate::backup::{BackupScratch, PointBackup};
use crate::bounds::{Fib, check_precision, run_to_convergence};
use crate::error::{Error, Result};
use crate::horizon::Horizon;
use crate::point_based::initial_lower_bound;
use crate::policy::{AlphaVectorPolicy, BoundKind};
use crate::run::{Budget, Solver, Status, StepOutcome};

/// The share of the current gap at b0 that a trial aims to close.
const TRIAL_FRACTION: f64 = 0.5;

/// HSVI parameters before checking.
#[derive(Debug, Clone, PartialEq)]
pub struct HsviParams {
    /// Target gap at b0.
    pub precision: f64,
    /// Deepest trial.
    pub max_depth: usize,
}

impl Default for HsviParams {
    fn default() -> Self {
        Self {
            precision: 1e-3,
            max_depth: 200,
        }
    }
}

/// Checked HSVI parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct HsviConfig(HsviParams);

impl HsviParams {
    pub fn check(self) -> Result<HsviConfig> {
        check_precision(self.precision)?;
        if self.max_depth == 0 {
            return Err(Error::InvalidParameter {
                name: "max_depth",
                message: "must be at least 1".into(),
            });
        }
        Ok(HsviConfig(self))
    }
}

/// The sawtooth upper bound: corner values and belief points.
struct SawtoothBound {
    corners: Vec<f64>,
    /// `(belief, value, c . belief)`.
    points: Vec<(Belief, f64, f64)>,
}

impl SawtoothBound {
    fn value(&self, b: &Belief) -> f64 {
        let base = b.dot(&self.corners);
        let mut best = base;
        for (bi, vi, ci) in &self.points {
            let gain = vi - ci;
            if gain >= 0.0 {
                continue;
            }
            // min over the point's support of b(s) / b_i(s).
            let mut ratio = f64::INFINITY;
            for (s, p) in bi.iter() {
                ratio = ratio.min(b.get(s) / p);
                if ratio == 0.0 {
                    break;
                }
            }
            best = best.min(base + gain * ratio);
        }
        best
    }

    fn add(&mut self, b: Belief, v: f64) {
        let c = b.dot(&self.corners);
        if v < c {
            self.points.push((b, v, c));
        }
    }
}

/// The HSVI2 solver.
pub struct Hsvi<'m> {
    model: &'m Pomdp,
    config: HsviParams,
    backup: PointBackup<'m>,
    scratch: BackupScratch<'m>,
    updater: BeliefUpdater<'m>,
    start: Belief,
    lower: AlphaSet,
    upper: SawtoothBound,
    trials: usize,
}

impl<'m> Hsvi<'m> {
    pub fn new(model: &'m Pomdp, config: HsviConfig, horizon: Horizon) -> Result<Self> {
        let config = config.0;
        if !matches!(horizon, Horizon::Infinite) {
            return Err(Error::InvalidParameter {
                name: "horizon",
                message: "HSVI needs a discounted model (no finite horizon)".into(),
            });
        }
        let mut fib = Fib::new(model, model.start_belief(), horizon, config.precision)?;
        run_to_convergence(&mut fib, 100_000)?;
        let q = fib.q_vectors();
        let corners = (0..model.num_states())
            .map(|s| q.iter().map(|qa| qa[s]).fold(f64::NEG_INFINITY, f64::max))
            .collect();
        let lower = initial_lower_bound(model, horizon, config.precision)?;
        let backup = PointBackup::new(model);
        let scratch = backup.scratch();
        Ok(Self {
            model,
            config,
            scratch,
            backup,
            updater: BeliefUpdater::new(model),
            start: model.start_belief(),
            lower,
            upper: SawtoothBound {
                corners,
                points: Vec::new(),
            },
            trials: 0,
        })
    }

    fn gap(&self, b: &Belief) -> f64 {
        self.upper.value(b) - self.lower.value(b)
    }

    /// `max_a Q_U(b, a)` and its action, with the posteriors of that action.
    fn upper_backup(&mut self, b: &Belief) -> (usize, f64, Vec<Option<pomdp_core::Updated>>) {
        let m = self.model;
        let gamma = m.discount();
        let mut best = (0, f64::NEG_INFINITY, Vec::new());
        for a in 0..m.num_actions() {
            let posts = self.updater.update_all(b, a);
            let future: f64 = posts
                .iter()
                .flatten()
                .map(|u| u.probability * self.upper.value(&u.belief))
                .sum();
            let q = b.dot(m.reward_column(a)) + gamma * future;
            if q > best.1 {
                best = (a, q, posts);
            }
        }
        best
    }

    fn trial(&mut self, b: Belief, depth: usize, epsilon: f64, budget: &Budget) {
        let gamma = self.model.discount();
        let threshold = epsilon * gamma.powi(-(depth as i32));
        if depth >= self.config.max_depth || self.gap(&b) <= threshold || budget.exhausted() {
            return;
        }
        let (_, _, posts) = self.upper_backup(&b);
        let next_threshold = threshold / gamma;
        let choice = posts
            .iter()
            .flatten()
            .map(|u| (u.probability * (self.gap(&u.belief) - next_threshold), u))
            .max_by(|x, y| x.0.total_cmp(&y.0));
        if let Some((excess, u)) = choice
            && excess > 0.0
        {
            let next = u.belief.clone();
            self.trial(next, depth + 1, epsilon, budget);
        }
        // Back up both bounds here, on the way back.
        let (_, v, _) = self.upper_backup(&b);
        let v = v.min(self.upper.value(&b));
        let backed = self.backup.backup(&b, &self.lower, &mut self.scratch);
        if backed.value > self.lower.value(&b) {
            self.lower.push(backed.action, &backed.vector);
        }
        self.upper.add(b, v);
    }
}

impl Solver for Hsvi<'_> {
    fn name(&self) -> &'static str {
        "hsvi"
    }

    fn step(&mut self, budget: &Budget) -> Result<StepOutcome> {
        if self.gap(&self.start) <= self.config.precision {
            return Ok(StepOutcome::Converged);
        }
        // Trials aim at half the current gap at b0 (never below the
        // target): early trials stay shallow, later ones go deeper.
        let epsilon = (TRIAL_FRACTION * self.gap(&self.start)).max(self.config.precision);
        self.trial(self.start.clone(), 0, epsilon, budget);
        self.trials += 1;
        if self.trials % 16 == 0 {
            self.lower.prune();
        }
        Ok(if self.gap(&self.start) <= self.config.precision {
            StepOutcome::Converged
        } else {
            StepOutcome::Continue
        })
    }

    fn status(&self) -> Status {
        Status {
            lower: Some(self.lower.value(&self.start)),
            upper: Some(self.upper.value(&self.start)),
            alpha_vectors: self.lower.len(),
            beliefs: self.upper.points.len(),
        }
    }

    fn policy(&self) -> AlphaVectorPolicy {
        AlphaVectorPolicy::new("hsvi", BoundKind::Lower, self.lower.clone())
    }
}
