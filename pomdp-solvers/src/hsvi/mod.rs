//! Heuristic search value iteration, HSVI2 (Smith, Simmons, "Point-based
//! POMDP algorithms: improved analysis and implementation", UAI 2005; the
//! first HSVI is their UAI 2004 paper), with two ideas from SARSOP
//! (Kurniawati, Hsu, Lee, "SARSOP: efficient point-based POMDP planning by
//! approximating optimally reachable belief spaces", RSS 2008) and one from
//! MOMDPs (Ong, Png, Hsu, Lee, IJRR 2010).
//!
//! This module holds the solver: its parameters and the trials. Beneath it,
//! `tree` holds the belief tree, its cached bounds and the backup; `stores`
//! the alpha vectors and sawtooth points per state class, with their
//! pruning; `kernels` the dot products and the sawtooth reading; `schedule`
//! a parallel map that hands out its largest tasks first.
//!
//! - **Lower bound**: alpha vectors, started from the blind-policy bound and
//!   improved by a point-based backup at each belief of a trial, deepest
//!   first.
//! - **Upper bound**: the FIB values at the corners plus a point set, read
//!   with the sawtooth interpolation
//!   `V(b) = min(c . b, min_i c . b + (v_i - c . b_i) min_{s in b_i} b(s) / b_i(s))`.
//! - **Trials**: from b0, the action maximises the upper bound's Q value and
//!   the observation maximises `P(o | b, a) (gap(tau(b, a, o)) - eps gamma^-(d+1))`
//!   (weighted excess uncertainty). A trial stops once the gap at depth `d`
//!   is at most `eps gamma^-d`. On the way back each belief gets an
//!   upper-bound point and a backed-up vector.
//! - **Pruning**: a new upper-bound point removes the points it implies
//!   (HSVI2), and a vector that is the best one at no expanded belief of
//!   the tree goes (SARSOP's pruning over sampled beliefs, without its
//!   delta neighbourhoods).
//!
//! Departures from the papers, and why:
//! - Each trial aims at half the current gap at b0 (never below the target
//!   precision) rather than at the target itself: early trials stay shallow
//!   and later ones go deeper, which reaches given bounds sooner. SARSOP's
//!   selective deep sampling was tried with its upper-bound targets but
//!   without its learned value predictor, and trials then ended at the
//!   first step; it is not offered.
//! - The observed part of the state is taken from the model's declared
//!   fully observed variables where they satisfy the invariants of
//!   [`StateClasses`] (a POMDPX file's `fullyObs="true"`), else detected
//!   in the flat model, and vectors and points are kept per class: the
//!   MOMDP idea.
//! - Vector pruning looks at the tree's expanded beliefs only; a leaf whose
//!   best vector is pruned starts its lower bound over when next needed.
//! - The points a new point implies are found and removed during the next
//!   backup of the trial (the last one's at the trial's end), beside its
//!   other work, not before the new point is added; until then they stay
//!   in the sawtooth's minimum, which they do not lower.

use pomdp_core::{Check, InvalidParameter, Pomdp, checked};

use crate::bounds::{Fib, check_at_least_one, check_precision, run_within};
use crate::catalog::SolverKind;
use crate::error::{Error, Result};
use crate::horizon::{Horizon, check_model_value_scale};
use crate::point_based::{initial_lower_bound, optimistic_value, pessimistic_start};
use crate::policy::{AlphaVectorPolicy, BoundKind};
use crate::run::{Budget, Metrics, Solver, Status, StepOutcome};
use crate::structure::{ClassOrigin, ObservationSupport, StateClasses};
use std::sync::Arc;

#[cfg(test)]
mod brute;
mod kernels;
mod schedule;
mod stores;
mod tree;

use tree::{NodeId, SearchTree};

/// The share of the current gap at b0 that a trial aims to close.
const TRIAL_FRACTION: f64 = 0.5;

/// HSVI parameters before checking.
#[derive(Debug, Clone, PartialEq)]
pub struct HsviParams {
    /// Target gap at b0: the solver converges once `upper - lower` there is
    /// at most this. Also the precision of its starting FIB and blind
    /// bounds. Positive.
    pub precision: f64,
    /// Deepest trial, in steps from b0 (at least 1).
    pub max_depth: usize,
    /// Detect the observed part of the state ([`StateClasses`]) and keep
    /// vectors and points per class. Off, the model is one class.
    pub detect_structure: bool,
    /// Memory for the belief tree, in MiB (at least 1), as estimated by
    /// [`Hsvi::tree_bytes`]. Once the tree holds this much, the beliefs
    /// its nodes store, most of its memory, are dropped (those of the
    /// unexpanded nodes first) and computed again from their parents',
    /// bit for bit, when a trial or a backup reads them: the search goes
    /// on as it would have, only slower. Only if the nodes' bounds and
    /// links alone fill this memory is no new belief expanded: trials then
    /// stop at the tree's leaves, and backups keep improving the bounds
    /// over the beliefs it has.
    pub tree_memory_mib: usize,
}

impl Default for HsviParams {
    fn default() -> Self {
        Self {
            precision: 1e-3,
            max_depth: 200,
            detect_structure: true,
            tree_memory_mib: 128,
        }
    }
}

checked! {
    /// Checked [`HsviParams`].
    #[derive(Debug, Clone, PartialEq)]
    pub struct HsviConfig(HsviParams);
}

impl Check for HsviParams {
    type Checked = HsviConfig;
    type Error = Error;

    fn check(self) -> Result<HsviConfig> {
        check_precision(self.precision)?;
        check_at_least_one("tree_memory_mib", self.tree_memory_mib)?;
        check_at_least_one("max_depth", self.max_depth)?;
        Ok(HsviConfig::from_checked(self))
    }
}

/// The share of the time left that the set-up gives the FIB corners of the
/// upper bound; the blind lower bound gets the same share of what is left.
const CORNER_SHARE: f64 = 0.5;

/// The HSVI2 solver: the belief tree of its trials and the two bound stores
/// it updates, alpha vectors for the lower bound and sawtooth points for
/// the upper one.
pub struct Hsvi<'m> {
    model: &'m Pomdp,
    config: HsviParams,
    discount: f64,
    /// Indexed once, read by FIB's sweeps and by the tree's backups.
    support: Arc<ObservationSupport>,
    tree: SearchTree<'m>,
    trials: usize,
    /// Where the state classes came from, once [`Solver::init`] has run
    /// with `detect_structure`.
    class_origin: Option<ClassOrigin>,
}

/// The root of the search tree.
const ROOT: NodeId = 0;

impl<'m> Hsvi<'m> {
    /// The solver on a discounted model, its bounds still the trivial ones
    /// (`max R / (1 - gamma)` above, the blind vectors' start below) until
    /// [`Solver::init`] computes its starting bounds and state classes.
    /// An undiscounted model is [`Error::NeedsHorizon`], as for every
    /// solver, and a finite horizon [`Error::InvalidParameter`]: HSVI
    /// plans for the discounted infinite horizon only.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_classic::tiger::TigerParams;
    /// use pomdp_solvers::{Check, Horizon, Hsvi, HsviParams, Termination, solve};
    ///
    /// let model = TigerParams::default().build()?;
    /// let mut hsvi = Hsvi::new(&model, HsviParams::default().check()?, Horizon::Infinite)?;
    /// let rule = Termination { max_iterations: Some(2000), ..Default::default() }.check()?;
    /// let report = solve(&mut hsvi, &rule, &mut [])?.report;
    /// let (lower, upper) = (report.lower_bound.unwrap(), report.upper_bound.unwrap());
    /// // The bounds close to the default precision (1e-3) around Tiger's
    /// // optimum at the uniform belief, 19.3714 (exact incremental pruning).
    /// assert!(upper - lower <= 1e-3);
    /// assert!(lower <= 19.3714 + 1e-4 && upper >= 19.3714 - 1e-4);
    /// // Tiger observes no part of its state for sure: one class.
    /// assert_eq!(hsvi.num_classes(), 1);
    /// assert!(Hsvi::new(&model, HsviParams::default().check()?, Horizon::Finite(3)).is_err());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn new(model: &'m Pomdp, config: HsviConfig, horizon: Horizon) -> Result<Self> {
        let config = config.into_params();
        // As every solver: an undiscounted model needs a horizon first.
        horizon.require_discount(model)?;
        if !matches!(horizon, Horizon::Infinite) {
            return Err(Error::InvalidParameter(InvalidParameter {
                name: "horizon",
                message: "HSVI plans for the discounted infinite horizon only; use another solver for a finite one"
                    .into(),
            }));
        }
        check_model_value_scale(model, horizon)?;
        // The bounds before `init` are the cheapest valid ones, a constant
        // each: `init` replaces this tree, and a model of millions of
        // states should not hold a second one's vectors meanwhile.
        let corners = vec![optimistic_value(model, horizon); model.num_states()];
        let support = Arc::new(ObservationSupport::new(model)?);
        let tree = SearchTree::new(
            model,
            Arc::clone(&support),
            StateClasses::single(model.num_states()),
            corners,
            &pessimistic_start(model, horizon),
            model.start_belief(),
        );
        Ok(Self {
            model,
            config,
            discount: model.discount(),
            support,
            tree,
            trials: 0,
            class_origin: None,
        })
    }

    /// Where the state classes came from: the model's declared fully
    /// observed variables, or detection (with the reason the declared
    /// split was not taken); `None` before [`Solver::init`] or with
    /// `detect_structure` off.
    pub fn class_origin(&self) -> Option<&ClassOrigin> {
        self.class_origin.as_ref()
    }

    /// Number of state classes found in the model (1 when there is no
    /// observed part of the state to exploit).
    pub fn num_classes(&self) -> usize {
        self.tree.num_classes()
    }

    /// An estimate of the belief tree's memory, in bytes.
    pub fn tree_bytes(&self) -> usize {
        self.tree.node_bytes()
    }

    /// Whether the tree may grow: it is within its memory, or dropping
    /// stored beliefs brought it back within: those of the unexpanded
    /// nodes first, then, if that was not enough, those of the expanded
    /// ones. Each drop is a pass over every node, so it is made only when
    /// it frees at least an eighth of the memory.
    fn tree_has_room(&mut self) -> bool {
        let cap = self.config.tree_memory_mib << 20;
        if self.tree.node_bytes() >= cap && self.tree.droppable_bytes() >= cap / 8 {
            self.tree.evict(false);
        }
        if self.tree.node_bytes() >= cap && self.tree.stored_bytes() >= cap / 8 {
            self.tree.evict(true);
        }
        self.tree.node_bytes() < cap
    }

    fn gap(&self, id: NodeId) -> f64 {
        self.tree.upper(id) - self.tree.lower(id)
    }

    /// One trial from the root: down by the upper bound's best action and
    /// the observation of largest weighted excess uncertainty, then backups
    /// on the way back.
    fn trial(&mut self, epsilon: f64, budget: &Budget) {
        let mut path = Vec::new();
        // Lower-bound refreshes the backups will need, done early beside
        // serial work (see the tree's module doc).
        let mut pending = Vec::new();
        let mut id = ROOT;
        let mut threshold = epsilon;
        loop {
            self.tree.refresh(id);
            if path.len() >= self.config.max_depth || self.gap(id) <= threshold || budget.exhausted() {
                break;
            }
            if !self.tree.is_expanded(id) && !self.tree_has_room() {
                break;
            }
            self.tree.expand(id, &mut pending);
            // The action needs every child's upper bound; the observation
            // needs the gaps under that action only.
            self.tree.refresh_children_upper(id, &mut pending);
            let q = self.tree.upper_q_values(id);
            let a = q
                .iter()
                .enumerate()
                .fold(
                    (0, f64::NEG_INFINITY),
                    |best, (a, &x)| if x > best.1 { (a, x) } else { best },
                )
                .0;
            self.tree.refresh_branch(id, a);
            self.tree.defer_other_children(id, a, &mut pending);
            path.push(id);
            threshold /= self.discount;
            let Some(outcomes) = self.tree.outcomes(id, a) else {
                break;
            };
            // A belief already on this trial's path (a fixed point of the
            // update, as in aloha) would only repeat the same backups.
            let choice = outcomes
                .iter()
                .filter(|&&(_, _, c)| !path.contains(&c))
                .map(|&(_, p, c)| (p * (self.gap(c) - threshold), c))
                .max_by(|x, y| x.0.total_cmp(&y.0));
            match choice {
                Some((excess, child)) if excess > 0.0 => id = child,
                _ => break,
            }
        }
        for (k, &id) in path.iter().enumerate().rev() {
            let next = k.checked_sub(1).map(|j| path[j]);
            self.tree.backup(id, next, &mut pending);
        }
        self.tree.finish_backups();
    }
}

impl Solver for Hsvi<'_> {
    fn name(&self) -> &'static str {
        SolverKind::Hsvi.name()
    }

    /// The FIB values at the corners of the upper bound and the blind lower
    /// bound, each within a share of the time left (valid when cut short),
    /// then the state classes, and the tree over them.
    fn init(&mut self, budget: &Budget) -> Result<()> {
        let model = self.model;
        let horizon = Horizon::Infinite;
        let mut fib = Fib::with_support(
            model,
            Arc::clone(&self.support),
            model.start_belief(),
            horizon,
            self.config.precision,
        )?;
        run_within(&mut fib, &budget.share(CORNER_SHARE))?;
        let q = fib.q_vectors();
        let corners = (0..model.num_states())
            .map(|s| q.iter().map(|qa| qa[s]).fold(f64::NEG_INFINITY, f64::max))
            .collect();
        drop(fib);
        let lower = initial_lower_bound(model, horizon, self.config.precision, &budget.share(CORNER_SHARE))?;
        let classes = if self.config.detect_structure {
            let (classes, origin) = StateClasses::declared_or_detected(model);
            self.class_origin = Some(origin);
            classes
        } else {
            StateClasses::single(model.num_states())
        };
        self.tree = SearchTree::new(
            model,
            Arc::clone(&self.support),
            classes,
            corners,
            &lower,
            model.start_belief(),
        );
        Ok(())
    }

    fn metrics(&self) -> Metrics {
        let (nodes, expanded) = self.tree.node_counts();
        vec![
            ("trials", self.trials as f64),
            ("tree_bytes", self.tree.node_bytes() as f64),
            ("store_bytes", self.tree.store_bytes() as f64),
            ("tree_nodes", nodes as f64),
            ("expanded_nodes", expanded as f64),
            ("tree_evictions", self.tree.evictions() as f64),
            ("tree_deep_evictions", self.tree.deep_evictions() as f64),
            ("state_classes", self.tree.num_classes() as f64),
            (
                "declared_classes",
                f64::from(u8::from(self.class_origin == Some(ClassOrigin::Declared))),
            ),
        ]
    }

    fn step(&mut self, budget: &Budget) -> Result<StepOutcome> {
        if self.gap(ROOT) <= self.config.precision {
            return Ok(StepOutcome::Converged);
        }
        // Trials aim at half the current gap at b0 (never below the
        // target): early trials stay shallow, later ones go deeper.
        let epsilon = (TRIAL_FRACTION * self.gap(ROOT)).max(self.config.precision);
        // Run the trial on a rayon worker, so that the parallel refreshes
        // inside it start on a thread of the pool instead of waking one.
        rayon::scope(|_| self.trial(epsilon, budget));
        self.trials += 1;
        Ok(if self.gap(ROOT) <= self.config.precision {
            StepOutcome::Converged
        } else {
            StepOutcome::Continue
        })
    }

    fn status(&self) -> Status {
        Status {
            lower: Some(self.tree.lower(ROOT)),
            upper: Some(self.tree.upper(ROOT)),
            alpha_vectors: self.tree.num_vectors(),
            belief_points: 0,
            upper_points: self.tree.num_points(),
        }
    }

    fn policy(&self) -> AlphaVectorPolicy {
        AlphaVectorPolicy::new(self.name(), BoundKind::Lower, self.tree.alpha_set()).for_model(self.model)
    }
}
