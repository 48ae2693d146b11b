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

/// `y = x T(a)^T`, i.e. `y(s) = sum_s' T(s, a, s') x(s')`.
#[inline]
pub(crate) fn expect_next(model: &impl Transitions, a: usize, x: &[f64], y: &mut [f64]) {
    let t = model.transition(a);
    for (s, ys) in y.iter_mut().enumerate() {
        let (cols, vals) = t.row(s);
        *ys = cols.iter().zip(vals).map(|(&c, &p)| p * x[c as usize]).sum();
    }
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
            per_step,
        })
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
        self.done += 1;
        let residual = self
            .vectors
            .iter()
            .zip(&next)
            .flat_map(|(x, y)| x.iter().zip(y).map(|(a, b)| (a - b).abs()))
            .fold(0.0, f64::max);
        self.vectors = next;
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
        let value = Some(max_value(&self.horizon_vectors(), &self.start));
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

/// `R(., a) + gamma T(a) x_a` for every action, with `x_a = pick(a)`.
fn bellman_with(model: &(impl Rewards + Transitions), pick: impl Fn(usize) -> Vec<f64>) -> Vec<Vec<f64>> {
    let ns = model.num_states();
    let gamma = model.discount();
    (0..model.num_actions())
        .map(|a| {
            let mut out = vec![0.0; ns];
            expect_next(model, a, &pick(a), &mut out);
            for (x, r) in out.iter_mut().zip(model.reward_column(a)) {
                *x = r + gamma * *x;
            }
            out
        })
        .collect()
}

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
        Ok(Self { model, state })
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

    fn step(&mut self, _budget: &Budget) -> Result<StepOutcome> {
        let q = &self.state.vectors;
        let v: Vec<f64> = (0..self.model.num_states())
            .map(|s| q.iter().map(|qa| qa[s]).fold(f64::NEG_INFINITY, f64::max))
            .collect();
        let next = bellman_with(self.model, |_| v.clone());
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
    support: ObservationSupport,
    state: VectorIteration,
}

impl<'m, M: Rewards + Transitions + Observations> Fib<'m, M> {
    /// The fast informed bound on `model`, read at `start`, with the same
    /// start and stopping rule as [`Qmdp::new`]. An error if `precision` is
    /// not a positive number.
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
        let state = VectorIteration::optimistic(SolverKind::Fib, model, start, horizon, precision)?;
        Ok(Self {
            model,
            support: ObservationSupport::new(model),
            state,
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
                            .map(|&s2| self.support.by_state(a, s2 as usize).len() as u64)
                            .sum::<u64>()
                    })
                    .sum::<u64>()
            })
            .sum::<u64>()
            * na
    }
}

impl<M: Rewards + Transitions + Observations> Solver for Fib<'_, M> {
    fn name(&self) -> &'static str {
        self.state.name
    }

    fn step(&mut self, _budget: &Budget) -> Result<StepOutcome> {
        let m = self.model;
        let q = &self.state.vectors;
        let (ns, na, no) = (m.num_states(), m.num_actions(), m.num_observations());
        let mut next = vec![vec![0.0; ns]; na];
        // The last sweep's values state by state, `q_by_state[s' * na + a']`:
        // the inner loop reads every action's value at one next state, which
        // then sits in one cache line instead of in `na` vectors of `ns`
        // values each. The sums are the same, in the same order.
        let mut q_by_state = vec![0.0; ns * na];
        for (a2, qa) in q.iter().enumerate() {
            for (s2, &x) in qa.iter().enumerate() {
                q_by_state[s2 * na + a2] = x;
            }
        }
        // States in fixed chunks over rayon's threads: each state's value
        // depends only on the last sweep, so the result is the same on any
        // number of threads.
        const CHUNK: usize = 512;
        for (a, qa) in next.iter_mut().enumerate() {
            let t = m.transition(a);
            let rewards = m.reward_column(a);
            let support = &self.support;
            let gamma = self.state.discount;
            let q_by_state = &q_by_state;
            qa.par_chunks_mut(CHUNK).enumerate().for_each_init(
                // acc[o * na + a'] = sum_s' T(s, a, s') O(a, s', o) Q(s', a').
                || (vec![0.0; no * na], Vec::<u32>::new(), vec![false; no]),
                |(acc, live, seen), (chunk, outs)| {
                    for (i, out) in outs.iter_mut().enumerate() {
                        let s = chunk * CHUNK + i;
                        let (cols, vals) = t.row(s);
                        for (&s2, &p) in cols.iter().zip(vals) {
                            for &(o, po) in support.by_state(a, s2 as usize) {
                                let w = p * po;
                                if !seen[o as usize] {
                                    seen[o as usize] = true;
                                    live.push(o);
                                }
                                let row = &mut acc[o as usize * na..(o as usize + 1) * na];
                                let q2 = &q_by_state[s2 as usize * na..(s2 as usize + 1) * na];
                                for (x, &v) in row.iter_mut().zip(q2) {
                                    *x += w * v;
                                }
                            }
                        }
                        let mut future = 0.0;
                        for &o in live.iter() {
                            let row = &mut acc[o as usize * na..(o as usize + 1) * na];
                            future += row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                            row.fill(0.0);
                            seen[o as usize] = false;
                        }
                        live.clear();
                        *out = rewards[s] + gamma * future;
                    }
                },
            );
        }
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

    fn step(&mut self, _budget: &Budget) -> Result<StepOutcome> {
        let next = bellman_with(self.model, |a| self.state.vectors[a].clone());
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
