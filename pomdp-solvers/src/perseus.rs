//! Perseus: randomized point-based value iteration (Spaan, Vlassis,
//! "Perseus: randomized point-based value iteration for POMDPs", JAIR 24,
//! 2005).
//!
//! A belief set is sampled once by random walks from `b0`. Each iteration
//! (a Perseus stage) backs up randomly chosen beliefs that are not yet
//! improved, until every belief's value is at least what it was; a backup
//! that does not improve its own belief is replaced by that belief's old
//! best vector. Few backups improve many beliefs, so a stage is cheap.
//!
//! The initial value function is the paper's single vector
//! `min R / (1 - gamma)`. (Starting from the tighter blind-policy bound
//! stalls Perseus: one backup lifts every belief by a hair, the stage ends,
//! and the beliefs that would gain most are never backed up.)
//!
//! Departures from the paper: convergence is declared only after
//! [`STALL_STAGES`] consecutive stages whose improvement is below the
//! precision rule; with a finite horizon every stage backs up
//! every belief, because values of different horizons are not comparable;
//! when time runs out inside a stage, the beliefs not yet improved keep
//! their old vectors, so the bound stays valid.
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
use rand::Rng;
use rayon::prelude::*;

use crate::alpha::AlphaSet;
use crate::backup::PointBackup;
use crate::bounds::{check_at_least_one, check_precision};
use crate::catalog::SolverKind;
use crate::error::{Error, Result};
use crate::horizon::{Horizon, check_model_value_scale};
use crate::pbvi::sweep;
use crate::point_based::{
    SETUP_SHARE, l1_distance, optimistic_value, pessimistic_start, reference_upper_bound, sample_successor, stream,
    worst_reward,
};
use crate::point_based::{max_improvement, stall_factor};
use pomdp_core::{Check, checked};

/// Consecutive stalled stages before Perseus declares convergence.
pub const STALL_STAGES: usize = 3;

use crate::policy::{AlphaVectorPolicy, BoundKind};
use crate::run::{Budget, Solver, Status, StepOutcome};

/// Perseus parameters before checking.
#[derive(Debug, Clone, PartialEq)]
pub struct PerseusParams {
    /// Largest size of the sampled belief set (including `b0`). The random
    /// walks skip exact repeats and give up after `20 * beliefs` steps, so a
    /// model with few reachable beliefs gives fewer: on Tiger, 100 gives 13.
    pub beliefs: usize,
    /// Steps of each random walk before it restarts at `b0`.
    pub walk_length: usize,
    /// Stop (infinite horizon) after [`STALL_STAGES`] stages in a row each
    /// of which raises no belief's value by `precision (1 - gamma) / gamma`
    /// or more, which puts the values within about `precision` of their
    /// fixed point. Positive.
    pub precision: f64,
    /// Seed of the random walks that sample the belief set and of the
    /// order in which each stage picks beliefs to back up; the same seed
    /// gives the same run on any number of threads.
    pub seed: u64,
}

impl Default for PerseusParams {
    fn default() -> Self {
        Self {
            beliefs: 1000,
            walk_length: 50,
            precision: 1e-3,
            seed: 0,
        }
    }
}

checked! {
    /// Checked [`PerseusParams`].
    #[derive(Debug, Clone, PartialEq)]
    pub struct PerseusConfig(PerseusParams);
}

impl Check for PerseusParams {
    type Checked = PerseusConfig;
    type Error = Error;

    fn check(self) -> Result<PerseusConfig> {
        check_at_least_one("beliefs", self.beliefs)?;
        check_at_least_one("walk_length", self.walk_length)?;
        check_precision(self.precision)?;
        Ok(PerseusConfig::from_checked(self))
    }
}

/// The Perseus solver: its sampled belief set with each belief's value,
/// the alpha vectors of the lower bound, and the FIB upper bound at b0
/// reported beside it.
pub struct Perseus<'m> {
    backup: PointBackup<'m>,
    config: PerseusParams,
    horizon: Horizon,
    start: Belief,
    beliefs: Vec<Belief>,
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
    stages: usize,
    stalled: usize,
}

/// Random walks from `b0` with uniformly random actions. Exact repeats of a
/// belief already in the set are skipped (so a set may come out smaller when
/// the reachable set is small).
fn sample_beliefs(model: &Pomdp, config: &PerseusParams, budget: &Budget) -> Result<Vec<Belief>> {
    let start = model.start_belief();
    let mut updater = BeliefUpdater::new(model);
    let mut rng = stream(config.seed, u64::MAX);
    let mut set = vec![start.clone()];
    let mut b = start.clone();
    let mut t = 0;
    // Bounded so that a model with few reachable beliefs terminates.
    let attempts = config.beliefs.saturating_mul(20);
    for _ in 0..attempts {
        if set.len() >= config.beliefs || budget.exhausted() {
            break;
        }
        if t == config.walk_length {
            b = start.clone();
            t = 0;
        }
        let a = rng.random_range(0..model.num_actions());
        b = sample_successor(model, &mut updater, &b, a, &mut rng)?;
        t += 1;
        // Compare against the last few only: a full scan would be quadratic.
        if set.iter().rev().take(64).all(|x| l1_distance(x, &b) > 1e-9) {
            set.push(b.clone());
        }
    }
    Ok(set)
}

impl<'m> Perseus<'m> {
    /// What the lower bound adds for the steps of a finite horizon not
    /// planned yet ([`Horizon::unplanned_weight`]); 0 otherwise.
    fn unplanned(&self) -> f64 {
        let weight = self
            .horizon
            .unplanned_weight(self.stages, self.backup.model().discount());
        if weight == 0.0 { 0.0 } else { weight * self.worst_reward }
    }

    /// The solver, with its belief set and upper bound still to build in
    /// [`Solver::init`].
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_classic::tiger::TigerParams;
    /// use pomdp_solvers::{Check, Horizon, Perseus, PerseusParams, Solver, Termination, solve};
    ///
    /// let model = TigerParams::default().build()?;
    /// let config = PerseusParams { beliefs: 100, ..PerseusParams::default() }.check()?;
    /// let mut perseus = Perseus::new(&model, config, Horizon::Infinite)?;
    /// // Only b0, and the one vector -100 / (1 - 0.95), until the set-up.
    /// assert_eq!(perseus.beliefs().len(), 1);
    /// assert!((perseus.status().lower.unwrap() + 2000.0).abs() < 1e-9);
    /// let rule = Termination { max_iterations: Some(1000), ..Termination::default() }.check()?;
    /// let report = solve(&mut perseus, &rule, &mut [])?.report;
    /// let (lower, upper) = (report.lower_bound.unwrap(), report.upper_bound.unwrap());
    /// // The stages lift it to near Tiger's optimum of 19.3714, below FIB's
    /// // upper bound of 8.5 / 0.0975.
    /// assert!(lower > 19.3 && lower <= 19.3714 + 1e-4, "{lower}");
    /// assert!((upper - 8.5 / 0.0975).abs() < 1e-3);
    /// // Tiger reaches few distinct beliefs: the walks find fewer than the
    /// // 100 allowed (12 with the default seed).
    /// assert!(perseus.beliefs().len() > 1 && perseus.beliefs().len() < 100);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn new(model: &'m Pomdp, config: PerseusConfig, horizon: Horizon) -> Result<Self> {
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
            stages: 0,
            stalled: 0,
        })
    }

    /// The sampled belief set.
    pub fn beliefs(&self) -> &[Belief] {
        &self.beliefs
    }

    /// One randomized stage.
    fn stage(&mut self, budget: &Budget) -> Result<(AlphaSet, Vec<f64>)> {
        let mut rng = stream(self.config.seed, self.stages as u64);
        let mut scratch = self.backup.scratch();
        let n = self.beliefs.len();
        let mut next = AlphaSet::new(self.alphas.num_states());
        let mut new_values = vec![f64::NEG_INFINITY; n];
        let mut todo: Vec<usize> = (0..n).collect();
        while !todo.is_empty() {
            let j = todo[rng.random_range(0..todo.len())];
            let (action, vector) = if budget.exhausted() {
                // Out of time: the old best vector keeps the belief's value.
                match self.alphas.best(&self.beliefs[j]) {
                    Some((k, _)) => (self.alphas.action(k), self.alphas.vector(k).into_owned()),
                    None => break,
                }
            } else {
                let backed = self.backup.backup(&self.beliefs[j], &self.alphas, &mut scratch)?;
                if backed.value >= self.values[j] {
                    (backed.action, backed.vector)
                } else {
                    match self.alphas.best(&self.beliefs[j]) {
                        Some((k, _)) => (self.alphas.action(k), self.alphas.vector(k).into_owned()),
                        None => (backed.action, backed.vector),
                    }
                }
            };
            let beliefs = &self.beliefs;
            let gains: Vec<f64> = todo
                .par_iter()
                .with_min_len(256)
                .map(|&i| beliefs[i].dot(&vector))
                .collect();
            for (&i, g) in todo.iter().zip(gains) {
                if g > new_values[i] {
                    new_values[i] = g;
                }
            }
            next.push(action, &vector);
            // `j` itself is done whatever rounding says: batched and single
            // dot products may differ in the last bit.
            let old = &self.values;
            todo.retain(|&i| i != j && new_values[i] < old[i] - 1e-12 * (1.0 + old[i].abs()));
        }
        next.prune();
        let values = next
            .best_at_many(&self.beliefs)
            .into_iter()
            .map(|b| b.map_or(f64::NEG_INFINITY, |x| x.1))
            .collect();
        Ok((next, values))
    }
}

impl Solver for Perseus<'_> {
    fn name(&self) -> &'static str {
        SolverKind::Perseus.name()
    }

    /// The FIB upper bound within a share of the time left, then the belief
    /// set, sampled until it is full or the budget runs out.
    fn init(&mut self, budget: &Budget) -> Result<()> {
        let model = self.backup.model();
        self.upper = reference_upper_bound(model, self.horizon, self.config.precision, &budget.share(SETUP_SHARE))?;
        self.beliefs = sample_beliefs(model, &self.config, budget)?;
        self.values = self
            .alphas
            .best_at_many(&self.beliefs)
            .into_iter()
            .map(|b| b.map_or(f64::NEG_INFINITY, |x| x.1))
            .collect();
        Ok(())
    }

    fn step(&mut self, budget: &Budget) -> Result<StepOutcome> {
        let (alphas, values) = match self.horizon {
            Horizon::Infinite => self.stage(budget)?,
            Horizon::Finite(_) => sweep(&self.backup, &self.beliefs, &self.alphas, false, budget)?,
        };
        if self.horizon != Horizon::Infinite && budget.exhausted() {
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
        self.stages += 1;
        let stalled = improvement < self.config.precision * stall_factor(self.backup.model().discount());
        self.stalled = if stalled { self.stalled + 1 } else { 0 };
        let done = match self.horizon {
            Horizon::Finite(h) => self.stages >= h,
            Horizon::Infinite => self.stalled >= STALL_STAGES,
        };
        Ok(if done {
            StepOutcome::Converged
        } else {
            StepOutcome::Continue
        })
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
