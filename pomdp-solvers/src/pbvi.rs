//! PBVI: point-based value iteration (Pineau, Gordon, Thrun, "Point-based
//! value iteration: an anytime algorithm for POMDPs", IJCAI 2003).
//!
//! The value function is backed up at every belief of a finite set `B`,
//! starting from `B = {b0}`. After a configurable number of backup sweeps,
//! `B` grows by stochastic simulation with exploratory actions: from every
//! belief, one successor per action is sampled and the one farthest (in L1)
//! from `B` is added.
//!
//! Departures from the paper, for anytime behaviour: a belief keeps its old
//! vector when the backup does not improve its value (as Perseus does),
//! so the lower bound never falls; and the backups of a sweep run in
//! parallel over beliefs, each with its own work, so the result does not
//! depend on the thread count.
//!
//! The policy handed out, and the lower bound reported at `b0`, are the
//! union of every iteration's vectors for the infinite horizon, pruned of
//! pointwise-dominated ones ([`AlphaSet::absorb`]), not the last
//! iteration's alone: a vector's plan continues with the vectors it was
//! backed up from, and only a policy that keeps them (or vectors at least
//! as large everywhere) is sure to earn the vector's value. With the last
//! iteration's vectors alone, a policy could earn far less than its
//! bound (RockSample[4,4]: a bound of 17.23, 4.29 earned; the integration
//! test `bounds_earned` checks every solver on the corpus).

use pomdp_core::{Belief, BeliefUpdater, Pomdp};
use rayon::prelude::*;

use crate::alpha::AlphaSet;
use crate::backup::{Backed, PointBackup};
use crate::bounds::{check_at_least_one, check_precision};
use crate::catalog::SolverKind;
use crate::error::{Error, Result};
use crate::horizon::{Horizon, check_model_value_scale};
use crate::point_based::{
    SETUP_SHARE, initial_lower_bound, l1_distance, optimistic_value, pessimistic_start, reference_upper_bound,
    sample_successor, stream, worst_reward,
};
use crate::point_based::{max_improvement, stall_factor};
use crate::policy::{AlphaVectorPolicy, BoundKind};
use crate::run::{Budget, Solver, Status, StepOutcome};
use pomdp_core::{Check, checked};

/// PBVI parameters before checking.
#[derive(Debug, Clone, PartialEq)]
pub struct PbviParams {
    /// How many times the belief set may grow.
    pub expansions: usize,
    /// Backup sweeps between expansions.
    pub sweeps_per_expansion: usize,
    /// Largest belief set.
    pub max_beliefs: usize,
    /// Stop (infinite horizon) when no expansion is left and a sweep raises
    /// no belief's value by `precision (1 - gamma) / gamma` or more, which
    /// puts the values within about `precision` of their fixed point.
    /// Positive.
    pub precision: f64,
    /// Seed of the random streams from which the expansions sample
    /// successor beliefs, one stream per belief and expansion, so that a
    /// seed gives the same run on any number of threads.
    pub seed: u64,
}

impl Default for PbviParams {
    fn default() -> Self {
        Self {
            expansions: 12,
            sweeps_per_expansion: 5,
            max_beliefs: 4096,
            precision: 1e-3,
            seed: 0,
        }
    }
}

checked! {
    /// Checked [`PbviParams`].
    #[derive(Debug, Clone, PartialEq)]
    pub struct PbviConfig(PbviParams);
}

impl Check for PbviParams {
    type Checked = PbviConfig;
    type Error = Error;

    fn check(self) -> Result<PbviConfig> {
        check_at_least_one("sweeps_per_expansion", self.sweeps_per_expansion)?;
        check_at_least_one("max_beliefs", self.max_beliefs)?;
        check_precision(self.precision)?;
        Ok(PbviConfig::from_checked(self))
    }
}

/// The PBVI solver: its belief set with each belief's value, the alpha
/// vectors of the lower bound, and the FIB upper bound at b0 reported
/// beside it.
pub struct Pbvi<'m> {
    backup: PointBackup<'m>,
    config: PbviParams,
    horizon: Horizon,
    start: Belief,
    beliefs: Vec<Belief>,
    /// The current value at each belief.
    values: Vec<f64>,
    alphas: AlphaSet,
    /// The policy's vectors: for the infinite horizon, every stage's
    /// vectors, pruned ([`AlphaSet::absorb`]); for a finite one, the last
    /// stage's.
    kept: AlphaSet,
    upper: f64,
    /// The smallest reward, the per-step bound of the steps a
    /// finite-horizon run has not planned yet.
    worst_reward: f64,
    sweeps: usize,
    expansions: usize,
}

/// Backs up every belief against `alphas`, in parallel, and returns the
/// pruned set of the new vectors with each belief's value under it. With
/// `keep_old` (the solvers pass it for the infinite horizon), a belief
/// keeps its old best vector where that is worth more than the backup; a
/// belief not backed up before `budget` ran out keeps it too.
///
/// An error if a belief or `alphas` does not fit the backup's model, or
/// if `alphas` is empty ([`PointBackup::check`]).
pub fn sweep(
    backup: &PointBackup<'_>,
    beliefs: &[Belief],
    alphas: &AlphaSet,
    keep_old: bool,
    budget: &Budget,
) -> Result<(AlphaSet, Vec<f64>)> {
    let old = alphas.best_at_many(beliefs);
    let backed: Vec<Option<Backed>> = beliefs
        .par_iter()
        .map_init(
            || backup.scratch(),
            |scratch, b| {
                (!budget.exhausted())
                    .then(|| backup.backup(b, alphas, scratch))
                    .transpose()
            },
        )
        .collect::<Result<_>>()?;
    let mut set = AlphaSet::new(alphas.num_states());
    for (new, old) in backed.into_iter().zip(&old) {
        match (new, old) {
            (Some(n), Some((k, v))) if keep_old && n.value < *v => set.push(alphas.action(*k), &alphas.vector(*k)),
            (Some(n), _) => set.push(n.action, &n.vector),
            // Out of time: the old vector stands in.
            (None, Some((k, _))) => set.push(alphas.action(*k), &alphas.vector(*k)),
            (None, None) => {}
        }
    }
    set.prune();
    let values = set
        .best_at_many(beliefs)
        .into_iter()
        .map(|b| b.map_or(f64::NEG_INFINITY, |x| x.1))
        .collect();
    Ok((set, values))
}

impl<'m> Pbvi<'m> {
    /// What the lower bound adds for the steps of a finite horizon not
    /// planned yet ([`Horizon::unplanned_weight`]); 0 otherwise.
    fn unplanned(&self) -> f64 {
        let weight = self
            .horizon
            .unplanned_weight(self.sweeps, self.backup.model().discount());
        if weight == 0.0 { 0.0 } else { weight * self.worst_reward }
    }

    /// The solver, with its starting bounds still to compute in
    /// [`Solver::init`]: until then its lower bound is one vector of
    /// `min R / (1 - gamma)` (zero for a finite horizon) and its upper bound
    /// `max R / (1 - gamma)` (infinite for a finite horizon).
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_classic::tiger::TigerParams;
    /// use pomdp_solvers::{Check, Horizon, Pbvi, PbviParams, Solver, Termination, solve};
    ///
    /// let model = TigerParams::default().build()?;
    /// let config = PbviParams::default().check()?;
    /// let mut pbvi = Pbvi::new(&model, config, Horizon::Infinite)?;
    /// // Before the set-up: -100 / (1 - 0.95) below, 10 / (1 - 0.95) above.
    /// let (lower, upper) = (pbvi.status().lower.unwrap(), pbvi.status().upper.unwrap());
    /// assert!((lower + 2000.0).abs() < 1e-9 && (upper - 200.0).abs() < 1e-9);
    /// let rule = Termination { max_iterations: Some(400), ..Termination::default() }.check()?;
    /// let report = solve(&mut pbvi, &rule, &mut [])?.report;
    /// let (lower, upper) = (report.lower_bound.unwrap(), report.upper_bound.unwrap());
    /// // The lower bound rises from the blind policies' -20 to near Tiger's
    /// // optimum of 19.3714; the upper bound is FIB's, 8.5 / 0.0975.
    /// assert!(lower > 19.3 && lower <= 19.3714 + 1e-4, "{lower}");
    /// assert!((upper - 8.5 / 0.0975).abs() < 1e-3);
    /// assert!(pbvi.beliefs().len() > 1);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn new(model: &'m Pomdp, config: PbviConfig, horizon: Horizon) -> Result<Self> {
        horizon.require_discount(model)?;
        check_model_value_scale(model, horizon)?;
        let config = config.into_params();
        let start = model.start_belief();
        let alphas = pessimistic_start(model, horizon);
        let values = vec![alphas.value(&start)];
        Ok(Self {
            backup: PointBackup::new(model)?,
            config,
            horizon,
            beliefs: vec![start.clone()],
            start,
            values,
            kept: alphas.clone(),
            alphas,
            upper: optimistic_value(model, horizon),
            worst_reward: worst_reward(model),
            sweeps: 0,
            expansions: 0,
        })
    }

    /// The belief set.
    pub fn beliefs(&self) -> &[Belief] {
        &self.beliefs
    }

    fn can_expand(&self) -> bool {
        self.expansions < self.config.expansions && self.beliefs.len() < self.config.max_beliefs
    }

    /// Adds, for each belief, its sampled successor farthest from the set.
    fn expand(&mut self, budget: &Budget) -> Result<()> {
        let model = self.backup.model();
        let seed = self.config.seed;
        let round = self.expansions as u64;
        let current = &self.beliefs;
        let candidates: Vec<Result<Option<(Belief, f64)>>> = current
            .par_iter()
            .enumerate()
            .map_init(
                || BeliefUpdater::new(model),
                |updater, (i, b)| {
                    if budget.exhausted() {
                        return Ok(None);
                    }
                    let mut rng = stream(seed, (round << 32) | i as u64);
                    let mut best: Option<(Belief, f64)> = None;
                    for a in 0..model.num_actions() {
                        let next = sample_successor(model, updater, b, a, &mut rng)?;
                        let d = current
                            .iter()
                            .map(|x| l1_distance(x, &next))
                            .fold(f64::INFINITY, f64::min);
                        if best.as_ref().is_none_or(|(_, bd)| d > *bd) {
                            best = Some((next, d));
                        }
                    }
                    Ok(best)
                },
            )
            .collect();
        let start_len = self.beliefs.len();
        for c in candidates {
            if self.beliefs.len() >= self.config.max_beliefs {
                break;
            }
            if let Some((b, d)) = c? {
                let fresh = d > 1e-9 && self.beliefs[start_len..].iter().all(|x| l1_distance(x, &b) > 1e-9);
                if fresh {
                    self.values.push(self.alphas.value(&b));
                    self.beliefs.push(b);
                }
            }
        }
        self.expansions += 1;
        Ok(())
    }
}

impl Solver for Pbvi<'_> {
    fn name(&self) -> &'static str {
        SolverKind::Pbvi.name()
    }

    /// The blind-policy lower bound and the FIB upper bound, each within a
    /// share of the time left.
    fn init(&mut self, budget: &Budget) -> Result<()> {
        let model = self.backup.model();
        let precision = self.config.precision;
        self.alphas = initial_lower_bound(model, self.horizon, precision, &budget.share(SETUP_SHARE))?;
        self.kept = self.alphas.clone();
        self.upper = reference_upper_bound(model, self.horizon, precision, &budget.share(SETUP_SHARE))?;
        self.values = vec![self.alphas.value(&self.start)];
        Ok(())
    }

    fn step(&mut self, budget: &Budget) -> Result<StepOutcome> {
        let keep_old = self.horizon == Horizon::Infinite;
        let (alphas, values) = sweep(&self.backup, &self.beliefs, &self.alphas, keep_old, budget)?;
        if !keep_old && budget.exhausted() {
            // A sweep the budget may have cut mixes `k`- and `k + 1`-step
            // vectors, which no one count of steps describes: it is dropped.
            return Ok(StepOutcome::Continue);
        }
        let improvement = max_improvement(&values, &self.values);
        match self.horizon {
            Horizon::Infinite => self.kept.absorb(&alphas),
            Horizon::Finite(_) => self.kept = alphas.clone(),
        }
        self.alphas = alphas;
        self.values = values;
        self.sweeps += 1;
        if let Horizon::Finite(h) = self.horizon
            && self.sweeps >= h
        {
            return Ok(StepOutcome::Converged);
        }
        if self.sweeps % self.config.sweeps_per_expansion == 0 && self.can_expand() {
            self.expand(budget)?;
            return Ok(StepOutcome::Continue);
        }
        if self.horizon == Horizon::Infinite
            && !self.can_expand()
            && improvement < self.config.precision * stall_factor(self.backup.model().discount())
        {
            return Ok(StepOutcome::Converged);
        }
        Ok(StepOutcome::Continue)
    }

    fn status(&self) -> Status {
        Status {
            lower: Some(self.kept.value(&self.start) + self.unplanned()),
            upper: Some(self.upper),
            alpha_vectors: self.kept.len(),
            belief_points: self.beliefs.len(),
            upper_points: 0,
        }
    }

    fn policy(&self) -> AlphaVectorPolicy {
        AlphaVectorPolicy::new(self.name(), BoundKind::Lower, self.kept.shifted(self.unplanned()))
            .for_model(self.backup.model())
    }
}
