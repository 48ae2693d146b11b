//! The greedy rule and the value-iteration bounds: QMDP, the fast informed
//! bound and blind policies. Each is a [`Solver`] whose iteration is one
//! Bellman step, so the run loop can stop it at any time with a valid bound.
//!
//! - Greedy expected reward, the source paper's rule:
//!   `a = argmax_a sum_i p(i) R(i, a)`.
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

use crate::alpha::AlphaSet;
use crate::error::{Error, Result};
use crate::horizon::Horizon;
use crate::policy::{AlphaVectorPolicy, BoundKind};
use crate::run::{Budget, Solver, Status, StepOutcome};
use crate::structure::ObservationSupport;

/// Checks a convergence precision.
pub(crate) fn check_precision(precision: f64) -> Result<f64> {
    if precision > 0.0 && precision.is_finite() {
        Ok(precision)
    } else {
        Err(Error::InvalidParameter {
            name: "precision",
            message: format!("{precision} is not a positive number"),
        })
    }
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

/// The greedy expected-reward rule: one vector `R(., a)` per action.
pub struct Greedy {
    alphas: AlphaSet,
}

impl Greedy {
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
        "greedy"
    }

    fn step(&mut self, _budget: &Budget) -> Result<StepOutcome> {
        Ok(StepOutcome::Converged)
    }

    fn status(&self) -> Status {
        Status {
            lower: None,
            upper: None,
            alpha_vectors: self.alphas.len(),
            beliefs: 0,
        }
    }

    fn policy(&self) -> AlphaVectorPolicy {
        AlphaVectorPolicy::new("greedy", BoundKind::None, self.alphas.clone())
    }
}

/// Shared state of the three value-iteration bounds.
struct Iteration {
    horizon: Horizon,
    precision: f64,
    discount: f64,
    done: usize,
    /// Largest change in the last step.
    residual: f64,
}

impl Iteration {
    fn new(discount: f64, horizon: Horizon, precision: f64) -> Result<Self> {
        Ok(Self {
            horizon,
            precision: check_precision(precision)?,
            discount,
            done: 0,
            residual: f64::INFINITY,
        })
    }

    /// Records a step and says whether to stop: after `H` steps, or once the
    /// distance to the fixed point, at most `gamma / (1 - gamma)` times the
    /// residual, is below the precision.
    fn record(&mut self, old: &[Vec<f64>], new: &[Vec<f64>]) -> StepOutcome {
        self.done += 1;
        self.residual = old
            .iter()
            .zip(new)
            .flat_map(|(x, y)| x.iter().zip(y).map(|(a, b)| (a - b).abs()))
            .fold(0.0, f64::max);
        let finished = match self.horizon {
            Horizon::Finite(h) => self.done >= h,
            Horizon::Infinite => self.residual * self.discount / (1.0 - self.discount) < self.precision,
        };
        if finished {
            StepOutcome::Converged
        } else {
            StepOutcome::Continue
        }
    }

    fn initial(&self, ns: usize, na: usize, infinite_value: impl Fn(usize) -> f64) -> Vec<Vec<f64>> {
        (0..na)
            .map(|a| match self.horizon {
                Horizon::Finite(_) => vec![0.0; ns],
                Horizon::Infinite => vec![infinite_value(a); ns],
            })
            .collect()
    }
}

fn reward_max(model: &impl Rewards) -> f64 {
    (0..model.num_actions())
        .flat_map(|a| model.reward_column(a).iter().copied())
        .fold(f64::NEG_INFINITY, f64::max)
}

/// QMDP: value iteration on the fully observable MDP.
pub struct Qmdp<'m, M> {
    model: &'m M,
    start: Belief,
    it: Iteration,
    /// `Q(., a)` per action.
    q: Vec<Vec<f64>>,
}

impl<'m, M: Rewards + Transitions> Qmdp<'m, M> {
    pub fn new(model: &'m M, start: Belief, horizon: Horizon, precision: f64) -> Result<Self> {
        let it = Iteration::new(model.discount(), horizon, precision)?;
        let top = reward_max(model) / (1.0 - model.discount());
        let q = it.initial(model.num_states(), model.num_actions(), |_| top);
        Ok(Self { model, start, it, q })
    }

    /// The current `Q(., a)` vectors.
    pub fn q_vectors(&self) -> &[Vec<f64>] {
        &self.q
    }
}

impl<M: Rewards + Transitions> Solver for Qmdp<'_, M> {
    fn name(&self) -> &'static str {
        "qmdp"
    }

    fn step(&mut self, _budget: &Budget) -> Result<StepOutcome> {
        let m = self.model;
        let ns = m.num_states();
        let v: Vec<f64> = (0..ns)
            .map(|s| self.q.iter().map(|qa| qa[s]).fold(f64::NEG_INFINITY, f64::max))
            .collect();
        let mut next = vec![vec![0.0; ns]; m.num_actions()];
        for (a, qa) in next.iter_mut().enumerate() {
            expect_next(m, a, &v, qa);
            for (x, r) in qa.iter_mut().zip(m.reward_column(a)) {
                *x = r + self.it.discount * *x;
            }
        }
        let outcome = self.it.record(&self.q, &next);
        self.q = next;
        Ok(outcome)
    }

    fn status(&self) -> Status {
        Status {
            lower: None,
            upper: Some(max_value(&self.q, &self.start)),
            alpha_vectors: self.q.len(),
            beliefs: 0,
        }
    }

    fn policy(&self) -> AlphaVectorPolicy {
        AlphaVectorPolicy::new("qmdp", BoundKind::Upper, vectors_to_set(&self.q))
    }
}

/// The fast informed bound.
pub struct Fib<'m, M> {
    model: &'m M,
    start: Belief,
    support: ObservationSupport,
    it: Iteration,
    q: Vec<Vec<f64>>,
}

impl<'m, M: Rewards + Transitions + Observations> Fib<'m, M> {
    pub fn new(model: &'m M, start: Belief, horizon: Horizon, precision: f64) -> Result<Self> {
        let it = Iteration::new(model.discount(), horizon, precision)?;
        let top = reward_max(model) / (1.0 - model.discount());
        let q = it.initial(model.num_states(), model.num_actions(), |_| top);
        Ok(Self {
            model,
            start,
            support: ObservationSupport::new(model),
            it,
            q,
        })
    }

    /// The current `Q(., a)` vectors.
    pub fn q_vectors(&self) -> &[Vec<f64>] {
        &self.q
    }
}

impl<M: Rewards + Transitions + Observations> Solver for Fib<'_, M> {
    fn name(&self) -> &'static str {
        "fib"
    }

    fn step(&mut self, _budget: &Budget) -> Result<StepOutcome> {
        let m = self.model;
        let (ns, na, no) = (m.num_states(), m.num_actions(), m.num_observations());
        let mut next = vec![vec![0.0; ns]; na];
        // acc[o * na + a'] = sum_s' T(s, a, s') O(a, s', o) Q(s', a').
        let mut acc = vec![0.0; no * na];
        let mut live: Vec<u32> = Vec::new();
        let mut seen = vec![false; no];
        for (a, qa) in next.iter_mut().enumerate() {
            let t = m.transition(a);
            for (s, out) in qa.iter_mut().enumerate() {
                let (cols, vals) = t.row(s);
                for (&s2, &p) in cols.iter().zip(vals) {
                    for &(o, po) in self.support.by_state(a, s2 as usize) {
                        let w = p * po;
                        if !seen[o as usize] {
                            seen[o as usize] = true;
                            live.push(o);
                        }
                        let row = &mut acc[o as usize * na..(o as usize + 1) * na];
                        for (x, q2) in row.iter_mut().zip(&self.q) {
                            *x += w * q2[s2 as usize];
                        }
                    }
                }
                let mut future = 0.0;
                for &o in &live {
                    let row = &mut acc[o as usize * na..(o as usize + 1) * na];
                    future += row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                    row.fill(0.0);
                    seen[o as usize] = false;
                }
                live.clear();
                *out = m.reward_column(a)[s] + self.it.discount * future;
            }
        }
        let outcome = self.it.record(&self.q, &next);
        self.q = next;
        Ok(outcome)
    }

    fn status(&self) -> Status {
        Status {
            lower: None,
            upper: Some(max_value(&self.q, &self.start)),
            alpha_vectors: self.q.len(),
            beliefs: 0,
        }
    }

    fn policy(&self) -> AlphaVectorPolicy {
        AlphaVectorPolicy::new("fib", BoundKind::Upper, vectors_to_set(&self.q))
    }
}

/// Blind policies: `alpha_a = R(., a) + gamma T(a) alpha_a`.
pub struct Blind<'m, M> {
    model: &'m M,
    start: Belief,
    it: Iteration,
    alphas: Vec<Vec<f64>>,
}

impl<'m, M: Rewards + Transitions> Blind<'m, M> {
    pub fn new(model: &'m M, start: Belief, horizon: Horizon, precision: f64) -> Result<Self> {
        let it = Iteration::new(model.discount(), horizon, precision)?;
        let gamma = model.discount();
        let alphas = it.initial(model.num_states(), model.num_actions(), |a| {
            model.reward_column(a).iter().copied().fold(f64::INFINITY, f64::min) / (1.0 - gamma)
        });
        Ok(Self {
            model,
            start,
            it,
            alphas,
        })
    }

    /// The blind vectors, one per action.
    pub fn vectors(&self) -> &[Vec<f64>] {
        &self.alphas
    }

    /// The vectors as an alpha set.
    pub fn alpha_set(&self) -> AlphaSet {
        vectors_to_set(&self.alphas)
    }
}

impl<M: Rewards + Transitions> Solver for Blind<'_, M> {
    fn name(&self) -> &'static str {
        "blind"
    }

    fn step(&mut self, _budget: &Budget) -> Result<StepOutcome> {
        let m = self.model;
        let ns = m.num_states();
        let mut next = vec![vec![0.0; ns]; m.num_actions()];
        for (a, na) in next.iter_mut().enumerate() {
            expect_next(m, a, &self.alphas[a], na);
            for (x, r) in na.iter_mut().zip(m.reward_column(a)) {
                *x = r + self.it.discount * *x;
            }
        }
        let outcome = self.it.record(&self.alphas, &next);
        self.alphas = next;
        Ok(outcome)
    }

    fn status(&self) -> Status {
        Status {
            lower: Some(max_value(&self.alphas, &self.start)),
            upper: None,
            alpha_vectors: self.alphas.len(),
            beliefs: 0,
        }
    }

    fn policy(&self) -> AlphaVectorPolicy {
        AlphaVectorPolicy::new("blind", BoundKind::Lower, self.alpha_set())
    }
}

/// Runs a bound solver to convergence (or its horizon) without limits, for
/// solvers that need a bound to start from.
pub(crate) fn run_to_convergence(solver: &mut dyn Solver, max_iterations: usize) -> Result<()> {
    let budget = Budget::unlimited();
    for _ in 0..max_iterations {
        if solver.step(&budget)? == StepOutcome::Converged {
            break;
        }
    }
    Ok(())
}
