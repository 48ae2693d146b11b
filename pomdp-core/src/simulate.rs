//! A generative simulator and Monte Carlo policy evaluation.
//!
//! Each episode draws its random numbers from its own ChaCha stream, keyed
//! by the seed and the episode index, and the returns are summed in episode
//! order, so a seed gives the same figures whatever the thread count.

use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::belief::{Belief, BeliefUpdater};
use crate::check::Check;
use crate::checked;
use crate::error::InvalidParameter;
use crate::error::{Error, Result};
use crate::model::Pomdp;

/// Chooses actions from beliefs.
///
/// `Sync`, so that [`evaluate`] can share one policy across the threads
/// that run the episodes.
pub trait Policy: Sync {
    /// The action to take in `belief`, an index below the model's number of
    /// actions. `rng` serves randomised policies.
    fn action(&self, belief: &Belief, rng: &mut dyn RngCore) -> usize;

    /// The policy's own estimate of its value at `belief`, if it has one
    /// (for an alpha-vector policy, its lower bound).
    fn value(&self, _belief: &Belief) -> Option<f64> {
        None
    }

    /// A short name for reports ([`EvaluationReport::policy`]).
    fn name(&self) -> String;
}

/// A policy given as a closure from the belief (and a random stream, for
/// randomised rules) to an action: a hand-written rule without a type of
/// its own.
///
/// # Examples
///
/// ```
/// use pomdp_core::{Check, EvaluationParams, FnPolicy, evaluate};
/// # let model = pomdp_core::PomdpBuilder::new(["a", "b"], ["stay", "swap"], ["o"])
/// #     .transitions_from(|s, a| [(if a == 0 { s } else { 1 - s }, 1.0)])
/// #     .rewards_from(|s, _| if s == 0 { 1.0 } else { 0.0 })
/// #     .shared_observations_from(|_| [(0, 1.0)])
/// #     .discount(0.5)
/// #     .start([(0, 1.0)])
/// #     .build()?
/// #     .model;
/// // In state `a` (reward 1 a step), a rule that stays while `a` is likely.
/// let rule = FnPolicy::new("stay-in-a", |b, _| if b.get(0) > 0.5 { 0 } else { 1 });
/// let params = EvaluationParams { episodes: 10, horizon: 30, seed: 0 }.check()?;
/// let report = evaluate(&model, &rule, &params)?;
/// // 1 + 0.5 + 0.25 + ... over 30 steps.
/// assert!((report.mean - (1.0 - 0.5f64.powi(30)) / 0.5).abs() < 1e-12);
/// # Ok::<(), pomdp_core::Error>(())
/// ```
pub struct FnPolicy<F> {
    name: String,
    choose: F,
}

impl<F> FnPolicy<F>
where
    F: Fn(&Belief, &mut dyn RngCore) -> usize + Sync,
{
    /// The policy `choose`, named `name` in reports.
    pub fn new(name: impl Into<String>, choose: F) -> Self {
        Self {
            name: name.into(),
            choose,
        }
    }
}

impl<F> Policy for FnPolicy<F>
where
    F: Fn(&Belief, &mut dyn RngCore) -> usize + Sync,
{
    fn action(&self, belief: &Belief, rng: &mut dyn RngCore) -> usize {
        (self.choose)(belief, rng)
    }

    fn name(&self) -> String {
        self.name.clone()
    }
}

/// Picks an action uniformly at random: a baseline.
#[derive(Debug, Clone)]
pub struct RandomPolicy {
    actions: usize,
}

impl RandomPolicy {
    /// The uniform random policy over the actions of `model`.
    pub fn new(model: &Pomdp) -> Self {
        Self {
            actions: model.num_actions(),
        }
    }
}

impl Policy for RandomPolicy {
    fn action(&self, _belief: &Belief, rng: &mut dyn RngCore) -> usize {
        rng.random_range(0..self.actions)
    }

    fn name(&self) -> String {
        "random".into()
    }
}

/// Always takes the same action: a baseline.
#[derive(Debug, Clone)]
pub struct FixedActionPolicy {
    action: usize,
    label: String,
}

impl FixedActionPolicy {
    /// The policy that always takes the named (or numbered) action;
    /// [`Error::UnknownName`] if the model has no such action. Its name in
    /// reports is `action:NAME`.
    pub fn new(model: &Pomdp, action: &str) -> Result<Self> {
        let a = model.action_index(action)?;
        Ok(Self {
            action: a,
            label: format!("action:{}", model.actions().name(a)),
        })
    }
}

impl Policy for FixedActionPolicy {
    fn action(&self, _belief: &Belief, _rng: &mut dyn RngCore) -> usize {
        self.action
    }

    fn name(&self) -> String {
        self.label.clone()
    }
}

/// One simulated step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// The end state `s'`, drawn from `Q(a)[s, .]`.
    pub next_state: usize,
    /// The observation, drawn from `B(a)[s', .]` in the end state.
    pub observation: usize,
    /// `R(s, a)`, the expected immediate reward of the step's state and
    /// action.
    pub reward: f64,
}

/// Samples states, observations and rewards from a model.
#[derive(Debug, Clone, Copy)]
pub struct Simulator<'m> {
    model: &'m Pomdp,
}

/// Draws an index from weights that sum to `total`. Rows that sum to one
/// only within tolerance are handled by scaling the draw by their sum.
fn sample_index(weights: impl Iterator<Item = (usize, f64)> + Clone, total: f64, rng: &mut dyn RngCore) -> usize {
    let mut u = rng.random::<f64>() * total;
    let mut last = 0;
    for (i, w) in weights {
        if w > 0.0 {
            last = i;
            if u < w {
                return i;
            }
            u -= w;
        }
    }
    last
}

impl<'m> Simulator<'m> {
    /// A simulator of `model`.
    pub fn new(model: &'m Pomdp) -> Self {
        Self { model }
    }

    /// A state drawn from the start belief.
    pub fn initial_state(&self, rng: &mut dyn RngCore) -> usize {
        let start = self.model.start();
        let total = start.iter().sum();
        sample_index(start.iter().copied().enumerate(), total, rng)
    }

    /// Takes `action` in `state`: draws the end state from the transition
    /// row, then the observation from the end state's observation row.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_core::{ModelParts, ObservationMatrix, Pomdp, Simulator, SparseMatrix};
    /// use pomdp_core::seeded::stream;
    ///
    /// // From state 0, action 0 always moves to state 1, where observation 1 is certain.
    /// let model = Pomdp::new(ModelParts {
    ///     states: vec!["a".into(), "b".into()],
    ///     actions: vec!["go".into()],
    ///     observations: vec!["at-a".into(), "at-b".into()],
    ///     discount: 0.9,
    ///     start: vec![1.0, 0.0],
    ///     transitions: vec![SparseMatrix::from_rows(2, [vec![(1, 1.0)], vec![(1, 1.0)]])?],
    ///     observation_probs: vec![ObservationMatrix::from_rows(&[vec![1.0, 0.0], vec![0.0, 1.0]])?],
    ///     rewards: vec![vec![2.0, 0.0]],
    /// })?;
    /// let sim = Simulator::new(&model);
    /// let mut rng = stream(1, 0, 0);
    /// assert_eq!(sim.initial_state(&mut rng), 0);
    /// let step = sim.step(0, 0, &mut rng);
    /// assert_eq!((step.next_state, step.observation, step.reward), (1, 1, 2.0));
    /// # Ok::<(), pomdp_core::Error>(())
    /// ```
    pub fn step(&self, state: usize, action: usize, rng: &mut dyn RngCore) -> Step {
        let (cols, vals) = self.model.transition(action).row(state);
        let total = vals.iter().sum();
        let next_state = sample_index(cols.iter().map(|&c| c as usize).zip(vals.iter().copied()), total, rng);
        let b = self.model.observation(action);
        let no = self.model.num_observations();
        let total = (0..no).map(|o| b.get(next_state, o)).sum();
        let observation = sample_index((0..no).map(|o| (o, b.get(next_state, o))), total, rng);
        Step {
            next_state,
            observation,
            reward: self.model.reward(state, action),
        }
    }
}

/// Parameters of a Monte Carlo evaluation, before checking.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvaluationParams {
    /// Episodes to simulate: at least 2, for a standard error.
    pub episodes: usize,
    /// Steps per episode: at least 1.
    pub horizon: usize,
    /// Seed of the episodes' random streams (see [`episode_rng`]); the same
    /// seed gives the same report on any number of threads.
    pub seed: u64,
}

checked! {
    /// Checked [`EvaluationParams`], the form [`evaluate`] takes.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct EvaluationConfig(EvaluationParams);
}

impl Check for EvaluationParams {
    type Checked = EvaluationConfig;
    type Error = Error;

    fn check(self) -> Result<EvaluationConfig> {
        if self.episodes < 2 {
            return Err(Error::InvalidParameter(InvalidParameter {
                name: "episodes",
                message: format!(
                    "{} is too few; at least 2 are needed for a standard error",
                    self.episodes
                ),
            }));
        }
        if self.horizon == 0 {
            return Err(Error::InvalidParameter(InvalidParameter {
                name: "horizon",
                message: "must be at least 1".into(),
            }));
        }
        Ok(EvaluationConfig::from_checked(self))
    }
}

impl EvaluationParams {
    /// The horizon beyond which rewards of a discounted model change the
    /// discounted return by less than `tolerance`:
    /// `gamma^H * max|R| / (1 - gamma) < tolerance`, capped at 10 000 and at
    /// least 1. `tolerance` must be positive. Undiscounted models have no
    /// such horizon and get `None`.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_core::{EvaluationParams, parse_pomdp};
    ///
    /// let text = "discount: 0.5\nvalues: reward\nstates: 1\nactions: 1\nobservations: 1\n\
    ///             T: * identity\nO: * uniform\nR: * : * : * : * 1\n";
    /// let model = parse_pomdp(text, "one.pomdp")?.model;
    /// // 0.5^H * 1 / 0.5 < 0.01 first holds at H = 8 (2^-7 = 0.0078).
    /// assert_eq!(EvaluationParams::horizon_for(&model, 0.01), Some(8));
    /// # Ok::<(), pomdp_core::Error>(())
    /// ```
    pub fn horizon_for(model: &Pomdp, tolerance: f64) -> Option<usize> {
        if model.is_undiscounted() {
            return None;
        }
        let s = model.summary();
        let rmax = s.reward_min.abs().max(s.reward_max.abs()).max(1e-12);
        let g = model.discount();
        let h = ((tolerance * (1.0 - g) / rmax).ln() / g.ln()).ceil();
        Some(h.clamp(1.0, 10_000.0) as usize)
    }
}

/// The outcome of a Monte Carlo evaluation.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EvaluationReport {
    /// The policy's name ([`Policy::name`]).
    pub policy: String,
    /// Number of episodes simulated.
    pub episodes: usize,
    /// Steps per episode.
    pub horizon: usize,
    /// The seed of the episodes' random streams.
    pub seed: u64,
    /// Mean discounted return over the episodes, each from a state drawn
    /// from the start belief.
    pub mean: f64,
    /// Standard error of the mean.
    pub stderr: f64,
    /// Normal-approximation 95% confidence interval of the mean.
    pub ci95: (f64, f64),
    /// Sample standard deviation of the returns (with the `n - 1`
    /// denominator).
    pub std_dev: f64,
    /// Each episode's discounted return, in episode order (the same on
    /// any number of threads). Left out of serialised reports, which
    /// give the summary only.
    #[serde(skip)]
    pub returns: Vec<f64>,
}

/// z-value of a two-sided 95% normal interval.
pub const Z95: f64 = 1.959_963_984_540_054;

/// The random stream of one episode: [`crate::seeded::stream`] with
/// domain 0, so episode `e` of `seed` draws from stream `e`.
pub fn episode_rng(seed: u64, episode: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(episode);
    rng
}

/// Runs one episode of `horizon` steps, or until it reaches a terminal state
/// ([`Pomdp::is_terminal`]), and returns its discounted return
/// `sum_t gamma^t r_t`: the state is drawn from the start belief, the
/// policy acts on the belief, which `updater` updates after each step.
///
/// [`Error::InvalidParameter`] if the policy chooses an action the model
/// lacks; the belief update's error if it fails.
pub fn run_episode(
    model: &Pomdp,
    policy: &dyn Policy,
    updater: &mut BeliefUpdater<'_>,
    horizon: usize,
    rng: &mut dyn RngCore,
) -> Result<f64> {
    let sim = Simulator::new(model);
    let mut state = sim.initial_state(rng);
    let mut belief = model.start_belief();
    let mut total = 0.0;
    let mut weight = 1.0;
    for _ in 0..horizon {
        let a = policy.action(&belief, rng);
        if a >= model.num_actions() {
            return Err(Error::InvalidParameter(InvalidParameter {
                name: "policy",
                message: format!("chose action {a}, but the model has {}", model.num_actions()),
            }));
        }
        let step = sim.step(state, a, rng);
        total += weight * step.reward;
        weight *= model.discount();
        if model.is_terminal(step.next_state) {
            break;
        }
        belief = updater.update(&belief, a, step.observation)?.belief;
        state = step.next_state;
    }
    Ok(total)
}

/// Evaluates a policy by simulation, in parallel over episodes: episode `e`
/// draws from [`episode_rng`]`(seed, e)` and the returns are gathered in
/// episode order, so the report does not depend on the thread count.
pub fn evaluate(model: &Pomdp, policy: &dyn Policy, params: &EvaluationConfig) -> Result<EvaluationReport> {
    let returns: Vec<f64> = (0..params.episodes as u64)
        .into_par_iter()
        .map_init(
            || BeliefUpdater::new(model),
            |updater, e| {
                let mut rng = episode_rng(params.seed, e);
                run_episode(model, policy, updater, params.horizon, &mut rng)
            },
        )
        .collect::<Result<_>>()?;
    let n = returns.len() as f64;
    let mean = returns.iter().sum::<f64>() / n;
    let var = returns.iter().map(|r| (r - mean) * (r - mean)).sum::<f64>() / (n - 1.0);
    let std_dev = var.sqrt();
    let stderr = std_dev / n.sqrt();
    Ok(EvaluationReport {
        policy: policy.name(),
        episodes: params.episodes,
        horizon: params.horizon,
        seed: params.seed,
        mean,
        stderr,
        ci95: (mean - Z95 * stderr, mean + Z95 * stderr),
        std_dev,
        returns,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::tests::tiger;

    #[test]
    fn always_listening_in_tiger_returns_minus_one_per_step() {
        let m = tiger();
        let p = FixedActionPolicy::new(&m, "listen").unwrap();
        let r = evaluate(
            &m,
            &p,
            &EvaluationParams {
                episodes: 20,
                horizon: 10,
                seed: 1,
            }
            .check()
            .unwrap(),
        )
        .unwrap();
        let expected = -(1.0 - 0.95f64.powi(10)) / (1.0 - 0.95);
        assert!((r.mean - expected).abs() < 1e-9, "{}", r.mean);
        assert!(r.stderr < 1e-9);
        // Every episode's own return is there, and each is the same.
        assert_eq!(r.returns.len(), 20);
        assert!(r.returns.iter().all(|x| (x - expected).abs() < 1e-9));
    }

    #[test]
    fn opening_a_door_blindly_averages_minus_45() {
        // One step: R = 0.5 * (-100) + 0.5 * 10 = -45 in expectation.
        let m = tiger();
        let p = FixedActionPolicy::new(&m, "open-left").unwrap();
        let r = evaluate(
            &m,
            &p,
            &EvaluationParams {
                episodes: 20_000,
                horizon: 1,
                seed: 7,
            }
            .check()
            .unwrap(),
        )
        .unwrap();
        assert!(r.ci95.0 - 0.5 < -45.0 && -45.0 < r.ci95.1 + 0.5, "{r:?}");
        assert!((r.mean + 45.0).abs() < 4.0 * r.stderr + 1e-9, "{r:?}");
    }

    #[test]
    fn same_seed_same_figures_on_one_and_two_threads() {
        let m = tiger();
        let p = RandomPolicy::new(&m);
        let params = EvaluationParams {
            episodes: 200,
            horizon: 30,
            seed: 42,
        }
        .check()
        .unwrap();
        let run = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| evaluate(&m, &p, &params).unwrap())
        };
        assert_eq!(run(1), run(2));
        let other = evaluate(
            &m,
            &p,
            &EvaluationParams {
                episodes: 200,
                horizon: 30,
                seed: 43,
            }
            .check()
            .unwrap(),
        )
        .unwrap();
        assert_ne!(run(1).mean, other.mean);
    }

    #[test]
    fn simulator_frequencies_match_the_model() {
        let m = tiger();
        let sim = Simulator::new(&m);
        let mut rng = episode_rng(3, 0);
        let n = 20_000;
        let heard_left = (0..n).filter(|_| sim.step(0, 0, &mut rng).observation == 0).count();
        let f = heard_left as f64 / n as f64;
        // Binomial(20000, 0.85): standard deviation 0.0025.
        assert!((f - 0.85).abs() < 0.0125, "{f}");
    }

    #[test]
    fn parameters_are_checked() {
        assert!(
            EvaluationParams {
                episodes: 1,
                horizon: 10,
                seed: 0
            }
            .check()
            .is_err()
        );
        assert!(
            EvaluationParams {
                episodes: 10,
                horizon: 0,
                seed: 0
            }
            .check()
            .is_err()
        );
        let m = tiger();
        // 0.95^H * 100 / 0.05 < 1e-3  =>  H = ceil(ln(5e-7) / ln(0.95)) = 283.
        assert_eq!(EvaluationParams::horizon_for(&m, 1e-3), Some(283));
    }
}
