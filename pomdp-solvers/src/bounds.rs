//! The greedy rule and the value-iteration bounds: QMDP, the fast informed
//! bound and blind policies. Each is a [`Solver`] whose iteration is one
//! Bellman step, so the run loop can stop it at any time with a valid bound.
//!
//! - Greedy expected reward, the rule of the grasp domain's source paper
//!   ("Guiding Grasping with Proprioception and Markov Models", see
//!   `docs/grasp-domain.md`): `a = argmax_a sum_i p(i) R(i, a)`.
//! - QMDP (Littman, Cassandra, Kaelbling, "Learning policies for partially
//!   observable environments: scaling up", ICML 1995): value iteration on the
//!   underlying MDP; `max_a b . Q(., a)` is an upper bound.
//! - Fast informed bound (Hauskrecht, "Value-function approximations for
//!   partially observable Markov decision processes", JAIR 13, 2000):
//!   `Q(s, a) = R(s, a) + gamma sum_o max_a' sum_s' T(s, a, s') O(a, s', o) Q(s', a')`,
//!   an upper bound no looser than QMDP's.
//! - Blind policies (Hauskrecht 2000): the value of repeating one action
//!   forever, a lower bound, one vector per action.
//!
//! In the infinite-horizon case the upper bounds start from
//! `max R / (1 - gamma)` and the blind bound from `min_s R(s, a) / (1 - gamma)`,
//! so that every iterate is a valid bound, not only the limit. A finite
//! horizon `H` starts from zero and takes exactly `H` steps.
//!
//! Departures from plain value iteration, all in the infinite horizon and
//! all keeping every iterate a bound and the stopping rule valid (the
//! updates are monotone, with the same fixed point, and contract by at
//! least `gamma`):
//! - a state that every action may leave where it is (an absorbing state,
//!   such as RockSample's exit) is updated again within a QMDP or FIB sweep
//!   until it settles, instead of approaching its value by a factor `gamma`
//!   per sweep;
//! - FIB starts with QMDP's sweeps, which cost a fraction of its own, and
//!   turns to its own once QMDP's have converged;
//! - a blind policy solves each state's self-loop exactly.
//!
//! Their effect on the setup of HSVI is in `docs/benchmarks.md`.

use pomdp_core::Belief;
use pomdp_core::capabilities::{Observations, Rewards, Transitions};

use rayon::prelude::*;

use crate::alpha::AlphaSet;
use crate::catalog::SolverKind;
use crate::error::{Error, Result};
use crate::horizon::{Horizon, check_indexed_value_scale};
use crate::policy::{AlphaVectorPolicy, BoundKind};
use crate::run::{Budget, Solver, Status, StepOutcome};
use crate::structure::ObservationSupport;
use pomdp_core::InvalidParameter;
use std::sync::Arc;

/// Checks a convergence precision.
pub(crate) fn check_precision(precision: f64) -> Result<f64> {
    if precision > 0.0 && precision.is_finite() {
        Ok(precision)
    } else {
        Err(Error::InvalidParameter(InvalidParameter {
            name: "precision",
            message: format!("{precision} is not a positive number"),
        }))
    }
}

/// Checks that a count parameter is at least one.
pub(crate) fn check_at_least_one(name: &'static str, value: usize) -> Result<()> {
    if value == 0 {
        return Err(Error::InvalidParameter(InvalidParameter {
            name,
            message: "must be at least 1".into(),
        }));
    }
    Ok(())
}

/// One vector per action, vector `a` for action `a`.
fn vectors_to_set(vectors: &[Vec<f64>]) -> AlphaSet {
    let n = vectors.first().map_or(0, Vec::len);
    let mut set = AlphaSet::new(n);
    for (a, v) in vectors.iter().enumerate() {
        set.push(a, v);
    }
    set
}

fn max_value(vectors: &[Vec<f64>], b: &Belief) -> f64 {
    vectors.iter().map(|v| b.dot(v)).fold(f64::NEG_INFINITY, f64::max)
}

/// The greedy expected-reward rule: one vector `R(., a)` per action. Its
/// one iteration converges at once, and it reports no bound.
pub struct Greedy {
    alphas: AlphaSet,
}

impl Greedy {
    /// The rule for `model`: vector `a` is `R(., a)`, so the policy takes
    /// `argmax_a b . R(., a)`.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_classic::tiger::TigerParams;
    /// use pomdp_core::Belief;
    /// use pomdp_solvers::{Budget, Greedy, Solver, StepOutcome};
    ///
    /// let model = TigerParams::default().build()?;
    /// let mut greedy = Greedy::new(&model);
    /// assert_eq!(greedy.step(&Budget::unlimited())?, StepOutcome::Converged);
    /// assert_eq!((greedy.status().lower, greedy.status().upper), (None, None));
    /// let policy = greedy.policy();
    /// // Unsure where the tiger is, listening (-1) beats either door
    /// // (0.5 * 10 - 0.5 * 100 = -45)...
    /// assert_eq!(policy.best_action(&model.start_belief()), model.action_index("listen")?);
    /// // ...but where the tiger is on the left with probability 0.95, the
    /// // right door is worth 0.95 * 10 - 0.05 * 100 = 4.5.
    /// let left = Belief::from_dense(&[0.95, 0.05])?;
    /// assert_eq!(policy.best_action(&left), model.action_index("open-right")?);
    /// assert!((policy.vector_value(&left) - 4.5).abs() < 1e-12);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn new(model: &impl Rewards) -> Self {
        let vectors: Vec<Vec<f64>> = (0..model.num_actions())
            .map(|a| model.reward_column(a).to_vec())
            .collect();
        Self {
            alphas: vectors_to_set(&vectors),
        }
    }
}

impl Solver for Greedy {
    fn name(&self) -> &'static str {
        SolverKind::Greedy.name()
    }

    fn step(&mut self, _budget: &Budget) -> Result<StepOutcome> {
        Ok(StepOutcome::Converged)
    }

    fn status(&self) -> Status {
        Status {
            lower: None,
            upper: None,
            alpha_vectors: self.alphas.len(),
            ..Status::default()
        }
    }

    fn policy(&self) -> AlphaVectorPolicy {
        AlphaVectorPolicy::new(self.name(), BoundKind::None, self.alphas.clone())
    }
}

/// Shared state of the three value-iteration bounds: one vector per action,
/// improved by one Bellman step per iteration.
struct VectorIteration {
    name: &'static str,
    bound: BoundKind,
    start: Belief,
    horizon: Horizon,
    precision: f64,
    discount: f64,
    done: usize,
    vectors: Vec<Vec<f64>>,
    /// The vectors before the last sweep, for the next sweep to write
    /// into: freeing and allocating `|A|` vectors of millions of entries a
    /// sweep has the allocator hand them back and fault them in again.
    spare: Vec<Vec<f64>>,
    /// Per action, the reward bound for each step a finite-horizon run has
    /// not planned yet ([`Horizon::unplanned_weight`]).
    per_step: Vec<f64>,
}

impl VectorIteration {
    /// Starts from zero for a finite horizon, else from `per_step(a) / (1 -
    /// gamma)` for every state: the value of earning `per_step(a)`, a bound
    /// of the right side for vector `a`'s rewards, at every step. An
    /// undiscounted model needs a finite horizon ([`Error::NeedsHorizon`]),
    /// and rewards whose values stay finite ([`Error::ValueOverflow`]).
    fn new(
        name: &'static str,
        bound: BoundKind,
        model: &impl Rewards,
        start: Belief,
        horizon: Horizon,
        precision: f64,
        per_step: impl Fn(usize) -> f64,
    ) -> Result<Self> {
        horizon.require_discount(model)?;
        check_indexed_value_scale(model, horizon)?;
        let (ns, na) = (model.num_states(), model.num_actions());
        let per_step: Vec<f64> = (0..na).map(per_step).collect();
        let vectors = per_step
            .iter()
            .map(|&r| match horizon {
                Horizon::Finite(_) => vec![0.0; ns],
                Horizon::Infinite => vec![r / (1.0 - model.discount()); ns],
            })
            .collect();
        Ok(Self {
            name,
            bound,
            start,
            horizon,
            precision: check_precision(precision)?,
            discount: model.discount(),
            done: 0,
            vectors,
            spare: Vec::new(),
            per_step,
        })
    }

    /// Buffers for the next sweep's vectors, one per action and as long
    /// as the current ones; their contents are stale.
    fn take_spare(&mut self) -> Vec<Vec<f64>> {
        let mut spare = std::mem::take(&mut self.spare);
        let ns = self.vectors.first().map_or(0, Vec::len);
        spare.resize_with(self.vectors.len(), || vec![0.0; ns]);
        spare
    }

    /// The vectors as bounds of the whole horizon: the iterates, plus for
    /// a finite-horizon run cut short the per-step bound over the steps
    /// not planned yet.
    fn horizon_vectors(&self) -> Vec<Vec<f64>> {
        let weight = self.horizon.unplanned_weight(self.done, self.discount);
        self.vectors
            .iter()
            .zip(&self.per_step)
            .map(|(v, r)| {
                let c = if weight == 0.0 { 0.0 } else { weight * r };
                v.iter().map(|x| x + c).collect()
            })
            .collect()
    }

    /// An upper bound's iteration, from `max R / (1 - gamma)` everywhere.
    fn optimistic(
        kind: SolverKind,
        model: &impl Rewards,
        start: Belief,
        horizon: Horizon,
        precision: f64,
    ) -> Result<Self> {
        let top = reward_max(model);
        Self::new(kind.name(), BoundKind::Upper, model, start, horizon, precision, |_| top)
    }

    /// Replaces the vectors and says whether to stop: after `H` steps, or
    /// once the distance to the fixed point, at most `gamma / (1 - gamma)`
    /// times the largest change, is below the precision.
    fn advance(&mut self, next: Vec<Vec<f64>>) -> StepOutcome {
        // A largest value, the same in any order: the same on any number
        // of threads.
        let residual = self
            .vectors
            .par_iter()
            .zip(&next)
            .map(|(x, y)| x.iter().zip(y).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max))
            .reduce(|| 0.0, f64::max);
        self.spare = std::mem::replace(&mut self.vectors, next);
        self.conclude(residual)
    }

    /// Counts a sweep whose largest change was `residual`, and says whether
    /// to stop, as [`VectorIteration::advance`] does.
    fn conclude(&mut self, residual: f64) -> StepOutcome {
        self.done += 1;
        let finished = match self.horizon {
            Horizon::Finite(h) => self.done >= h,
            Horizon::Infinite => residual * self.discount / (1.0 - self.discount) < self.precision,
        };
        if finished {
            StepOutcome::Converged
        } else {
            StepOutcome::Continue
        }
    }

    fn status(&self) -> Status {
        let value = if self.horizon.unplanned_weight(self.done, self.discount) == 0.0 {
            // The iterates are the bounds: no copy of millions of entries.
            Some(max_value(&self.vectors, &self.start))
        } else {
            Some(max_value(&self.horizon_vectors(), &self.start))
        };
        let (lower, upper) = match self.bound {
            BoundKind::Lower => (value, None),
            BoundKind::Upper => (None, value),
            BoundKind::None | BoundKind::Unknown => (None, None),
        };
        Status {
            lower,
            upper,
            alpha_vectors: self.vectors.len(),
            ..Status::default()
        }
    }

    fn policy(&self) -> AlphaVectorPolicy {
        AlphaVectorPolicy::new(self.name, self.bound, vectors_to_set(&self.horizon_vectors()))
    }
}

fn reward_max(model: &impl Rewards) -> f64 {
    (0..model.num_actions())
        .flat_map(|a| model.reward_column(a).iter().copied())
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The states that every action may leave where they are.
fn absorbing_states(model: &impl Transitions) -> Vec<usize> {
    (0..model.num_states())
        .filter(|&s| (0..model.num_actions()).all(|a| model.transition(a).row(s).0.contains(&(s as u32))))
        .collect()
}

/// `max_a q[a][s]` for every state, read one vector at a time (a state at
/// a time would read `|A|` vectors at once, a cache miss each).
fn state_values(q: &[Vec<f64>], ns: usize) -> Vec<f64> {
    let mut v = vec![f64::NEG_INFINITY; ns];
    for qa in q {
        for (x, &y) in v.iter_mut().zip(qa) {
            *x = x.max(y);
        }
    }
    v
}

/// One QMDP sweep, `R(., a) + gamma T(a) max_a' q[a']`, every value from
/// the last sweep's. With `absorbing` (the infinite horizon), each of those
/// states is then updated again, reading its own new value, until it moves
/// by at most `tolerance`: see [`Fib::sweep`] for why, and why the bound
/// and the stopping rule still hold.
fn qmdp_sweep(
    model: &(impl Rewards + Transitions),
    q: &[Vec<f64>],
    mut next: Vec<Vec<f64>>,
    absorbing: Option<&[usize]>,
    tolerance: f64,
) -> Vec<Vec<f64>> {
    let (ns, gamma) = (model.num_states(), model.discount());
    let v = state_values(q, ns);
    // Each action's vector alone on a thread: the same values on any
    // number of threads.
    let actions: Vec<_> = (0..model.num_actions())
        .map(|a| (model.transition(a), model.reward_column(a)))
        .collect();
    next.par_iter_mut().zip(&actions).for_each(|(out, &(t, rewards))| {
        for (s, y) in out.iter_mut().enumerate() {
            let (cols, vals) = t.row(s);
            let future: f64 = cols.iter().zip(vals).map(|(&c, &p)| p * v[c as usize]).sum();
            *y = rewards[s] + gamma * future;
        }
    });
    for &s in absorbing.unwrap_or_default() {
        settle(&mut next, s, tolerance, |own, fresh| {
            let own = own.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            for (a, y) in fresh.iter_mut().enumerate() {
                let (cols, vals) = model.transition(a).row(s);
                let future: f64 = cols
                    .iter()
                    .zip(vals)
                    .map(|(&c, &p)| p * if c as usize == s { own } else { v[c as usize] })
                    .sum();
                *y = model.reward_column(a)[s] + gamma * future;
            }
        });
    }
    next
}

/// Updates the absorbing state `s` of the sweep's new values `next[a][s]`
/// again and again, `update(own, fresh)` writing every action's value in
/// `fresh` from their current values in `own`, until none moves by more
/// than `tolerance` (or [`SETTLE_ROUNDS`] times): see [`Fib::sweep`].
fn settle(next: &mut [Vec<f64>], s: usize, tolerance: f64, mut update: impl FnMut(&[f64], &mut [f64])) {
    let mut own: Vec<f64> = next.iter().map(|qa| qa[s]).collect();
    let mut fresh = vec![0.0; next.len()];
    for _ in 0..SETTLE_ROUNDS {
        update(&own, &mut fresh);
        let mut moved = 0.0f64;
        for ((qa, &y), x) in next.iter_mut().zip(&fresh).zip(own.iter_mut()) {
            moved = moved.max((qa[s] - y).abs());
            qa[s] = y;
            *x = y;
        }
        if moved <= tolerance {
            break;
        }
    }
}

/// The largest change a sweep may make for the values to be within
/// `precision` of the fixed point ([`VectorIteration::advance`]).
fn settle_tolerance(precision: f64, gamma: f64) -> f64 {
    precision * (1.0 - gamma) / gamma
}

/// Most updates of an absorbing state in one sweep ([`Fib::sweep`]).
const SETTLE_ROUNDS: usize = 1000;

/// QMDP: value iteration on the fully observable MDP. Its value at the
/// start belief is an upper bound at every iterate.
///
/// # Examples
///
/// ```
/// use pomdp_classic::tiger::TigerParams;
/// use pomdp_solvers::{Budget, Horizon, Qmdp, Solver, StepOutcome};
///
/// let model = TigerParams::default().build()?;
/// let mut qmdp = Qmdp::new(&model, model.start_belief(), Horizon::Finite(2), 1e-3)?;
/// assert_eq!(qmdp.step(&Budget::unlimited())?, StepOutcome::Continue);
/// assert_eq!(qmdp.step(&Budget::unlimited())?, StepOutcome::Converged);
/// // Two steps at the uniform belief: listen (-1), then open the door
/// // away from the tiger, whose side the MDP knows (+10).
/// let upper = qmdp.status().upper.unwrap();
/// assert!((upper - (-1.0 + 0.95 * 10.0)).abs() < 1e-12);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct Qmdp<'m, M> {
    model: &'m M,
    state: VectorIteration,
    /// Found at the first infinite-horizon sweep.
    absorbing: Option<Vec<usize>>,
}

impl<'m, M: Rewards + Transitions> Qmdp<'m, M> {
    /// QMDP on `model`, its bound read at `start`. The infinite horizon
    /// (which needs a discount below 1) starts from `max R / (1 - gamma)`
    /// in every state and stops once within `precision` of the fixed
    /// point; a finite horizon `H` starts from zero and stops after `H`
    /// steps. An error if `precision` is not a positive number.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_classic::tiger::TigerParams;
    /// use pomdp_solvers::{Check, Error, Horizon, Qmdp, Solver, Termination, solve};
    ///
    /// let model = TigerParams::default().build()?;
    /// let mut qmdp = Qmdp::new(&model, model.start_belief(), Horizon::Infinite, 1e-3)?;
    /// solve(&mut qmdp, &Termination::default().check()?, &mut [])?;
    /// // QMDP knows the state after one step: listening (-1), then opening
    /// // the door without the tiger forever (10 / (1 - 0.95) = 200) gives
    /// // -1 + 0.95 * 200 = 189, far above Tiger's optimum of 19.3714.
    /// let upper = qmdp.status().upper.unwrap();
    /// assert!((upper - 189.0).abs() < 1e-9);
    /// assert!(Qmdp::new(&model, model.start_belief(), Horizon::Infinite, 0.0).is_err());
    /// // Without a discount, the infinite horizon has no finite start.
    /// let undiscounted = TigerParams { discount: 1.0, ..TigerParams::default() }.build()?;
    /// let start = undiscounted.start_belief();
    /// assert!(matches!(Qmdp::new(&undiscounted, start, Horizon::Infinite, 1e-3), Err(Error::NeedsHorizon)));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn new(model: &'m M, start: Belief, horizon: Horizon, precision: f64) -> Result<Self> {
        let state = VectorIteration::optimistic(SolverKind::Qmdp, model, start, horizon, precision)?;
        Ok(Self {
            model,
            state,
            absorbing: None,
        })
    }

    /// The current `Q(., a)` vectors.
    pub fn q_vectors(&self) -> &[Vec<f64>] {
        &self.state.vectors
    }
}

impl<M: Rewards + Transitions> Solver for Qmdp<'_, M> {
    fn name(&self) -> &'static str {
        self.state.name
    }

    /// One QMDP sweep; in the infinite horizon the absorbing states are
    /// settled within the sweep ([`Fib::sweep`] says why).
    fn step(&mut self, _budget: &Budget) -> Result<StepOutcome> {
        let absorbing = match self.state.horizon {
            Horizon::Infinite => Some(
                self.absorbing
                    .get_or_insert_with(|| absorbing_states(self.model))
                    .as_slice(),
            ),
            Horizon::Finite(_) => None,
        };
        let tolerance = settle_tolerance(self.state.precision, self.state.discount);
        let out = self.state.take_spare();
        let next = qmdp_sweep(self.model, &self.state.vectors, out, absorbing, tolerance);
        Ok(self.state.advance(next))
    }

    fn status(&self) -> Status {
        self.state.status()
    }

    fn policy(&self) -> AlphaVectorPolicy {
        self.state.policy()
    }
}

/// The fast informed bound: an upper bound at every iterate, no looser than
/// QMDP's, since it takes the best next action per observation rather
/// than per next state.
pub struct Fib<'m, M> {
    model: &'m M,
    support: Arc<ObservationSupport>,
    state: VectorIteration,
    /// The states that every action may leave where they are, found at
    /// the first infinite-horizon sweep.
    absorbing: Option<Vec<usize>>,
    /// Whether the sweeps are still QMDP's.
    warming: bool,
    /// The last sweep's values state by state ([`to_state_major`]), kept
    /// for the next sweep to write into.
    by_state: Vec<f64>,
}

impl<'m, M: Rewards + Transitions + Observations> Fib<'m, M> {
    /// The fast informed bound on `model`, read at `start`, with the same
    /// start and stopping rule as [`Qmdp::new`]. An error if `precision` is
    /// not a positive number.
    ///
    /// In the infinite horizon the first sweeps are QMDP's, until they
    /// converge: QMDP's values lie above FIB's, so they are a valid start
    /// for FIB's monotone update, and a QMDP sweep reads one value per next
    /// state where FIB's reads one per next state, action and observation.
    /// On RockSample, where QMDP's values are close to FIB's, FIB then needs
    /// only a few sweeps of its own.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_classic::tiger::TigerParams;
    /// use pomdp_solvers::{Check, Fib, Horizon, Qmdp, Solver, Termination, solve};
    ///
    /// let model = TigerParams::default().build()?;
    /// let rule = Termination::default().check()?;
    /// let mut fib = Fib::new(&model, model.start_belief(), Horizon::Infinite, 1e-3)?;
    /// solve(&mut fib, &rule, &mut [])?;
    /// let mut qmdp = Qmdp::new(&model, model.start_belief(), Horizon::Infinite, 1e-3)?;
    /// solve(&mut qmdp, &rule, &mut [])?;
    /// let (fib, qmdp) = (fib.status().upper.unwrap(), qmdp.status().upper.unwrap());
    /// // FIB knows the state only until a door resets it: listen (-1), open
    /// // the door without the tiger (+10), and start over from the uniform
    /// // belief, so x = -1 + 0.95 (10 + 0.95 x), x = 8.5 / 0.0975.
    /// assert!((fib - 8.5 / 0.0975).abs() < 1e-3);
    /// // Above Tiger's optimum, and no looser than QMDP's 189.
    /// assert!(19.3714 <= fib && fib <= qmdp);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn new(model: &'m M, start: Belief, horizon: Horizon, precision: f64) -> Result<Self> {
        let support = Arc::new(ObservationSupport::new(model)?);
        Self::with_support(model, support, start, horizon, precision)
    }

    /// [`Fib::new`] reading `support`, the model's observation support
    /// already indexed (a solver that also keeps it saves a copy).
    pub fn with_support(
        model: &'m M,
        support: Arc<ObservationSupport>,
        start: Belief,
        horizon: Horizon,
        precision: f64,
    ) -> Result<Self> {
        let state = VectorIteration::optimistic(SolverKind::Fib, model, start, horizon, precision)?;
        Ok(Self {
            model,
            support,
            state,
            absorbing: None,
            warming: horizon == Horizon::Infinite,
            by_state: Vec::new(),
        })
    }

    /// The current `Q(., a)` vectors.
    pub fn q_vectors(&self) -> &[Vec<f64>] {
        &self.state.vectors
    }

    /// Inner-loop updates of one sweep:
    /// `|A| sum_a sum_s sum_{s' in T(s, a)} |{o : O(a, s', o) > 0}|`.
    pub fn sweep_cost(&self) -> u64 {
        let m = self.model;
        let na = m.num_actions() as u64;
        (0..m.num_actions())
            .map(|a| {
                let t = m.transition(a);
                (0..m.num_states())
                    .map(|s| {
                        t.row(s)
                            .0
                            .iter()
                            .map(|&s2| self.support.by_state(a, s2 as usize).0.len() as u64)
                            .sum::<u64>()
                    })
                    .sum::<u64>()
            })
            .sum::<u64>()
            * na
    }
}

impl<M: Rewards + Transitions + Observations> Fib<'_, M> {
    /// One sweep: every value from the last sweep's, states in fixed chunks
    /// over rayon's threads, so the result is the same on any number of
    /// threads.
    ///
    /// In the infinite horizon, each state that every action may leave
    /// where it is (an absorbing state) is then updated again, reading its
    /// own new values, until it stops moving: such a state approaches its
    /// value by only a factor `gamma` per sweep, and left alone it sets the
    /// number of sweeps (on RockSample[11,11], QMDP takes 238 sweeps with
    /// its exit left alone and 120 with it settled). Each update is
    /// monotone with the same fixed point, so from the optimistic start
    /// every iterate is still an upper bound, and a sweep still brings the
    /// values `gamma` times closer to the fixed point, so the stopping rule
    /// holds. A finite horizon updates each state once, so that iterate `k`
    /// is the `k`-step bound.
    fn sweep(&mut self) -> Vec<Vec<f64>> {
        let m = self.model;
        let (na, no) = (m.num_actions(), m.num_observations());
        to_state_major(&self.state.vectors, &mut self.by_state);
        let q_by_state = &self.by_state;
        let mut next = self.state.take_spare();
        let (support, gamma) = (&self.support, self.state.discount);
        const CHUNK: usize = 512;
        for (a, qa) in next.iter_mut().enumerate() {
            let (t, rewards) = (m.transition(a), m.reward_column(a));
            let q_by_state = &q_by_state;
            qa.par_chunks_mut(CHUNK).enumerate().for_each_init(
                || FibScratch::new(no, na),
                |scratch, (chunk, outs)| {
                    for (i, out) in outs.iter_mut().enumerate() {
                        let s = chunk * CHUNK + i;
                        let future = scratch.future(t, support, a, s, |s2| &q_by_state[s2 * na..(s2 + 1) * na]);
                        *out = rewards[s] + gamma * future;
                    }
                },
            );
        }
        if self.state.horizon == Horizon::Infinite {
            let absorbing = self.absorbing.get_or_insert_with(|| absorbing_states(m));
            let tolerance = settle_tolerance(self.state.precision, gamma);
            let mut scratch = FibScratch::new(no, na);
            for &s in absorbing.iter() {
                settle(&mut next, s, tolerance, |own, fresh| {
                    for (a, y) in fresh.iter_mut().enumerate() {
                        let future = scratch.future(m.transition(a), support, a, s, |s2| {
                            if s2 == s {
                                own
                            } else {
                                &q_by_state[s2 * na..(s2 + 1) * na]
                            }
                        });
                        *y = m.reward_column(a)[s] + gamma * future;
                    }
                });
            }
        }
        next
    }
}

/// `q[a][s]` laid out state by state, `out[s * na + a]`: FIB's inner loop
/// reads every action's value at one next state, which then sits in one
/// cache line instead of in `na` vectors.
fn to_state_major(q: &[Vec<f64>], out: &mut Vec<f64>) {
    let na = q.len();
    let ns = q.first().map_or(0, Vec::len);
    out.resize(ns * na, 0.0);
    if na == 0 {
        return;
    }
    const CHUNK: usize = 4096;
    out.par_chunks_mut(CHUNK * na).enumerate().for_each(|(chunk, rows)| {
        let first = chunk * CHUNK;
        for (a, qa) in q.iter().enumerate() {
            for (i, &x) in qa[first..first + rows.len() / na].iter().enumerate() {
                rows[i * na + a] = x;
            }
        }
    });
}

/// Scratch of one FIB update, `acc[o * na + a']`, and the observations it
/// touched.
struct FibScratch {
    na: usize,
    acc: Vec<f64>,
    live: Vec<u32>,
    seen: Vec<bool>,
}

impl FibScratch {
    fn new(no: usize, na: usize) -> Self {
        Self {
            na,
            acc: vec![0.0; no * na],
            live: Vec::new(),
            seen: vec![false; no],
        }
    }

    /// `sum_o max_a' sum_s' T(s, a, s') O(a, s', o) Q(s', a')`, with
    /// `Q(s', .)` read from `q_at(s')`.
    #[inline]
    fn future<'q>(
        &mut self,
        t: &pomdp_core::SparseMatrix,
        support: &ObservationSupport,
        a: usize,
        s: usize,
        q_at: impl Fn(usize) -> &'q [f64],
    ) -> f64 {
        let na = self.na;
        let (cols, vals) = t.row(s);
        for (&s2, &p) in cols.iter().zip(vals) {
            let q2 = q_at(s2 as usize);
            let (obs, probs) = support.by_state(a, s2 as usize);
            for (&o, &po) in obs.iter().zip(probs) {
                let w = p * po;
                let o = o as usize;
                if !self.seen[o] {
                    self.seen[o] = true;
                    self.live.push(o as u32);
                }
                for (x, &v) in self.acc[o * na..(o + 1) * na].iter_mut().zip(q2) {
                    *x += w * v;
                }
            }
        }
        let mut future = 0.0;
        for &o in &self.live {
            let row = &mut self.acc[o as usize * na..(o as usize + 1) * na];
            future += row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            row.fill(0.0);
            self.seen[o as usize] = false;
        }
        self.live.clear();
        future
    }
}

impl<M: Rewards + Transitions + Observations> Solver for Fib<'_, M> {
    fn name(&self) -> &'static str {
        self.state.name
    }

    /// One sweep: of QMDP's while warming up (see [`Fib::new`]), else of
    /// FIB's.
    fn step(&mut self, _budget: &Budget) -> Result<StepOutcome> {
        if self.warming {
            let absorbing = self.absorbing.get_or_insert_with(|| absorbing_states(self.model));
            let tolerance = settle_tolerance(self.state.precision, self.state.discount);
            let out = self.state.take_spare();
            let next = qmdp_sweep(self.model, &self.state.vectors, out, Some(absorbing), tolerance);
            if self.state.advance(next) == StepOutcome::Converged {
                self.warming = false;
            }
            return Ok(StepOutcome::Continue);
        }
        let next = self.sweep();
        Ok(self.state.advance(next))
    }

    fn status(&self) -> Status {
        self.state.status()
    }

    fn policy(&self) -> AlphaVectorPolicy {
        self.state.policy()
    }
}

/// Blind policies: `alpha_a = R(., a) + gamma T(a) alpha_a`, the value of
/// taking action `a` forever, a lower bound at every iterate.
pub struct Blind<'m, M> {
    model: &'m M,
    state: VectorIteration,
}

impl<'m, M: Rewards + Transitions> Blind<'m, M> {
    /// The blind policies of `model`, their bound read at `start`. The
    /// infinite horizon (which needs a discount below 1) starts vector `a`
    /// at `min_s R(s, a) / (1 - gamma)` and stops once within `precision` of
    /// the fixed point; a finite horizon `H` starts from zero and stops
    /// after `H` steps. An error if `precision` is not a positive number.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_classic::tiger::TigerParams;
    /// use pomdp_solvers::{Blind, Check, Horizon, Solver, Termination, solve};
    ///
    /// let model = TigerParams::default().build()?;
    /// let mut blind = Blind::new(&model, model.start_belief(), Horizon::Infinite, 1e-3)?;
    /// solve(&mut blind, &Termination::default().check()?, &mut [])?;
    /// // The best blind policy listens forever: -1 / (1 - 0.95) = -20, below
    /// // Tiger's optimum of 19.3714.
    /// let lower = blind.status().lower.unwrap();
    /// assert!((lower + 20.0).abs() < 1e-9);
    /// // Opening the left door forever earns -45 a step on average from the
    /// // uniform belief it resets to, -45 / (1 - 0.95) = -900 in all.
    /// let open_left = &blind.vectors()[model.action_index("open-left")?];
    /// assert!((open_left[0] - (-100.0 - 0.95 * 900.0)).abs() < 1e-3);
    /// assert!((open_left[1] - (10.0 - 0.95 * 900.0)).abs() < 1e-3);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn new(model: &'m M, start: Belief, horizon: Horizon, precision: f64) -> Result<Self> {
        let state = VectorIteration::new(
            SolverKind::Blind.name(),
            BoundKind::Lower,
            model,
            start,
            horizon,
            precision,
            |a| model.reward_column(a).iter().copied().fold(f64::INFINITY, f64::min),
        )?;
        Ok(Self { model, state })
    }

    /// The blind vectors, one per action.
    pub fn vectors(&self) -> &[Vec<f64>] {
        &self.state.vectors
    }

    /// The vectors as an alpha set.
    pub fn alpha_set(&self) -> AlphaSet {
        vectors_to_set(&self.state.vectors)
    }
}

impl<M: Rewards + Transitions> Solver for Blind<'_, M> {
    fn name(&self) -> &'static str {
        self.state.name
    }

    /// One step of every action's policy evaluation, the actions in
    /// parallel (each alone, so the result does not depend on the thread
    /// count). The infinite horizon solves each state's own loop exactly,
    /// `alpha(s) = (R(s, a) + gamma sum_{s' != s} T(s, a, s') alpha(s')) /
    /// (1 - gamma T(s, a, s))`: a state that the action leaves where it is
    /// (a wall, a sensing action, an absorbing state) would otherwise
    /// approach its value by only a factor `gamma` per step. This update is
    /// monotone with the same fixed point, so from the pessimistic start
    /// every iterate is still a lower bound, and it is a
    /// `gamma`-contraction, so the stopping rule holds.
    fn step(&mut self, _budget: &Budget) -> Result<StepOutcome> {
        let m = self.model;
        let (gamma, exact_loops) = (self.state.discount, self.state.horizon == Horizon::Infinite);
        let actions: Vec<_> = (0..m.num_actions())
            .map(|a| (m.transition(a), m.reward_column(a)))
            .collect();
        let mut next = self.state.take_spare();
        next.par_iter_mut()
            .zip(self.state.vectors.par_iter())
            .zip(&actions)
            .for_each(|((out, x), &(t, rewards))| {
                for (s, y) in out.iter_mut().enumerate() {
                    let (cols, vals) = t.row(s);
                    let (mut future, mut stay) = (0.0, 0.0);
                    for (&c, &p) in cols.iter().zip(vals) {
                        if exact_loops && c as usize == s {
                            stay += p;
                        } else {
                            future += p * x[c as usize];
                        }
                    }
                    *y = (rewards[s] + gamma * future) / (1.0 - gamma * stay);
                }
            });
        Ok(self.state.advance(next))
    }

    fn status(&self) -> Status {
        self.state.status()
    }

    fn policy(&self) -> AlphaVectorPolicy {
        self.state.policy()
    }
}

/// Sweeps a bound solver until it converges (or ends its horizon) or the
/// budget runs out, for solvers that start from its bound. Every iterate
/// is a valid bound, so stopping early loses only tightness. The sweeps
/// converge geometrically; [`BOUND_SWEEPS`] only guards against a
/// precision that rounding never lets them reach.
pub(crate) fn run_within(solver: &mut dyn Solver, budget: &Budget) -> Result<()> {
    for _ in 0..BOUND_SWEEPS {
        if budget.exhausted() || solver.step(budget)? == StepOutcome::Converged {
            break;
        }
    }
    Ok(())
}

/// Most sweeps of a starting bound.
pub(crate) const BOUND_SWEEPS: usize = 100_000;
