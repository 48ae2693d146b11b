//! A generative simulator and Monte Carlo policy evaluation.
//!
//! Each episode draws its random numbers from its own ChaCha stream, keyed
//! by the seed and the episode index, and the returns are summed in episode
//! order, so a seed gives the same figures whatever the thread count.

use rand::{Rng, RngCore};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::agent::{Agent, FilterAgent};
use crate::belief::Belief;
use crate::check::Check;
use crate::checked;
use crate::error::InvalidParameter;
use crate::error::{Error, Result};
use crate::generative::{GenerativePomdp, Step as GenStep, sample_index};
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

/// Runs agents on a generative model, step by step or whole episodes.
///
/// # Examples
///
/// ```
/// use pomdp_core::{FilterAgent, FixedActionPolicy, ModelParts, ObservationMatrix, Pomdp, Simulator, SparseMatrix};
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
/// let step = sim.step(&0, 0, &mut rng);
/// assert_eq!((step.next_state, step.observation, step.reward), (1, 1, 2.0));
///
/// // Step through an episode: each record holds (s, b, a, o, r, s').
/// let go = FixedActionPolicy::new(&model, "go")?;
/// let mut agent = FilterAgent::policy(&model, &go);
/// let history = sim.record(&mut agent, 0, 3, &mut rng)?;
/// assert_eq!(history.steps.len(), 3);
/// assert_eq!(history.steps[1].belief.get(1), 1.0); // the agent knows it is in b
/// assert!((history.discounted_return - 2.0).abs() < 1e-12);
/// # Ok::<(), pomdp_core::Error>(())
/// ```
pub struct Simulator<'m, M: GenerativePomdp + ?Sized = Pomdp> {
    model: &'m M,
}

impl<M: GenerativePomdp + ?Sized> Clone for Simulator<'_, M> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<M: GenerativePomdp + ?Sized> Copy for Simulator<'_, M> {}

/// One step of an episode as [`Simulator::episode`] yields it.
#[derive(Debug, Clone, PartialEq)]
pub struct StepRecord<S, B> {
    /// The state the step started in.
    pub state: S,
    /// The agent's belief when it chose the action.
    pub belief: B,
    /// The action the agent chose.
    pub action: usize,
    /// The observation that followed.
    pub observation: usize,
    /// The step's reward (undiscounted).
    pub reward: f64,
    /// The state the step ended in.
    pub next_state: S,
}

/// A recorded episode: its steps and its discounted return.
#[derive(Debug, Clone, PartialEq)]
pub struct History<S, B> {
    /// The steps in order.
    pub steps: Vec<StepRecord<S, B>>,
    /// `sum_t gamma^t r_t` over the steps.
    pub discounted_return: f64,
    /// True when the episode ended in a terminal state rather than at the
    /// horizon.
    pub reached_terminal: bool,
}

/// The steps of one episode, as an iterator: each item is a
/// [`StepRecord`], or the error that ended the episode. It ends at the
/// horizon, at a terminal state, or after an error.
pub struct Episode<'s, M: GenerativePomdp + ?Sized, A: Agent> {
    model: &'s M,
    agent: &'s mut A,
    rng: &'s mut dyn RngCore,
    state: Option<M::State>,
    remaining: usize,
    started: bool,
}

impl<M: GenerativePomdp + ?Sized, A: Agent> Episode<'_, M, A> {
    /// The agent, whose belief is the one after the last step yielded.
    pub fn agent(&self) -> &A {
        self.agent
    }
}

impl<M: GenerativePomdp + ?Sized, A: Agent> Iterator for Episode<'_, M, A> {
    type Item = Result<StepRecord<M::State, A::Belief>>;

    fn next(&mut self) -> Option<Self::Item> {
        if !self.started {
            self.started = true;
            if let Err(e) = self.agent.reset(self.rng) {
                self.state = None;
                return Some(Err(e));
            }
        }
        let state = self.state.take()?;
        if self.remaining == 0 || self.model.is_terminal(&state) {
            return None;
        }
        self.remaining -= 1;
        let belief = self.agent.belief().clone();
        match advance(self.model, self.agent, &state, self.rng) {
            Ok((action, step)) => {
                let terminal = self.model.is_terminal(&step.next_state);
                if !terminal {
                    self.state = Some(step.next_state.clone());
                }
                Some(Ok(StepRecord {
                    state,
                    belief,
                    action,
                    observation: step.observation,
                    reward: step.reward,
                    next_state: step.next_state,
                }))
            }
            Err(e) => Some(Err(e)),
        }
    }
}

/// One step of `agent` in `state`: it acts, the model steps, and the agent
/// observes, unless the end state is terminal.
fn advance<M: GenerativePomdp + ?Sized, A: Agent>(
    model: &M,
    agent: &mut A,
    state: &M::State,
    rng: &mut dyn RngCore,
) -> Result<(usize, GenStep<M::State>)> {
    let a = agent.act(rng)?;
    if a >= model.num_actions() {
        return Err(Error::InvalidParameter(InvalidParameter {
            name: "agent",
            message: format!("chose action {a}, but the model has {}", model.num_actions()),
        }));
    }
    let step = model.step(state, a, rng);
    if !model.is_terminal(&step.next_state) {
        agent.observe(a, step.observation, rng)?;
    }
    Ok((a, step))
}

impl<'m, M: GenerativePomdp + ?Sized> Simulator<'m, M> {
    /// A simulator of `model`.
    pub fn new(model: &'m M) -> Self {
        Self { model }
    }

    /// A state drawn from the model's start distribution.
    pub fn initial_state(&self, rng: &mut dyn RngCore) -> M::State {
        self.model.initial_state(rng)
    }

    /// Takes `action` in `state` ([`GenerativePomdp::step`]); for an
    /// explicit model, draws the end state from the transition row, then
    /// the observation from the end state's observation row.
    pub fn step(&self, state: &M::State, action: usize, rng: &mut dyn RngCore) -> GenStep<M::State> {
        self.model.step(state, action, rng)
    }

    /// The steps of an episode of at most `horizon` steps of `agent` from
    /// `state`, one at a time. The agent is reset first.
    pub fn episode<'s, A: Agent>(
        &'s self,
        agent: &'s mut A,
        state: M::State,
        horizon: usize,
        rng: &'s mut dyn RngCore,
    ) -> Episode<'s, M, A> {
        Episode {
            model: self.model,
            agent,
            rng,
            state: Some(state),
            remaining: horizon,
            started: false,
        }
    }

    /// An episode of at most `horizon` steps of `agent` from `state`,
    /// recorded step by step (a history recorder).
    pub fn record<A: Agent>(
        &self,
        agent: &mut A,
        state: M::State,
        horizon: usize,
        rng: &mut dyn RngCore,
    ) -> Result<History<M::State, A::Belief>> {
        let gamma = self.model.discount();
        let steps = self.episode(agent, state, horizon, rng).collect::<Result<Vec<_>>>()?;
        let mut weight = 1.0;
        let mut discounted_return = 0.0;
        for s in &steps {
            discounted_return += weight * s.reward;
            weight *= gamma;
        }
        let reached_terminal = steps.last().is_some_and(|s| self.model.is_terminal(&s.next_state));
        Ok(History {
            steps,
            discounted_return,
            reached_terminal,
        })
    }

    /// The discounted return `sum_t gamma^t r_t` of an episode of at most
    /// `horizon` steps of `agent` from `state`; it stops early at a
    /// terminal state. Unlike [`Simulator::record`] it keeps no beliefs.
    pub fn run<A: Agent>(&self, agent: &mut A, state: M::State, horizon: usize, rng: &mut dyn RngCore) -> Result<f64> {
        agent.reset(rng)?;
        let gamma = self.model.discount();
        let mut state = state;
        let mut total = 0.0;
        let mut weight = 1.0;
        for _ in 0..horizon {
            if self.model.is_terminal(&state) {
                break;
            }
            let (_, step) = advance(self.model, agent, &state, rng)?;
            total += weight * step.reward;
            weight *= gamma;
            state = step.next_state;
        }
        Ok(total)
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
    /// least 1.
    ///
    /// Errors ([`Error::InvalidParameter`]): `tolerance` is not a finite
    /// positive number (`tolerance`), or the model is undiscounted
    /// (`discount`), which has no such horizon. (Before, an undiscounted
    /// model gave `None` and a NaN tolerance a horizon of 1; callers that
    /// used the `Option` with `?`, `unwrap` or anyhow's `context` compile
    /// unchanged.)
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
    /// assert_eq!(EvaluationParams::horizon_for(&model, 0.01)?, 8);
    /// assert!(EvaluationParams::horizon_for(&model, f64::NAN).is_err());
    /// # Ok::<(), pomdp_core::Error>(())
    /// ```
    pub fn horizon_for(model: &Pomdp, tolerance: f64) -> Result<usize> {
        if !(tolerance.is_finite() && tolerance > 0.0) {
            return Err(Error::InvalidParameter(InvalidParameter::new(
                "tolerance",
                format!("{tolerance} is not a finite positive number"),
            )));
        }
        if model.is_undiscounted() {
            return Err(Error::InvalidParameter(InvalidParameter::new(
                "discount",
                "1 (undiscounted) gives no horizon beyond which the rest of the return is below a tolerance",
            )));
        }
        let s = model.summary();
        let rmax = s.reward_min.abs().max(s.reward_max.abs()).max(1e-12);
        let g = model.discount();
        let h = ((tolerance * (1.0 - g) / rmax).ln() / g.ln()).ceil();
        Ok(h.clamp(1.0, 10_000.0) as usize)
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
    crate::seeded::stream(seed, 0, episode)
}

/// Runs one episode of at most `horizon` steps of `agent` from a state
/// drawn from the model's start distribution, and returns its discounted
/// return `sum_t gamma^t r_t`. It stops early at a terminal state
/// ([`GenerativePomdp::is_terminal`]).
///
/// [`Error::InvalidParameter`] if the agent chooses an action the model
/// lacks; the agent's error if it fails (a belief update, a planner).
pub fn run_episode<M: GenerativePomdp + ?Sized, A: Agent>(
    model: &M,
    agent: &mut A,
    horizon: usize,
    rng: &mut dyn RngCore,
) -> Result<f64> {
    let state = model.initial_state(rng);
    Simulator::new(model).run(agent, state, horizon, rng)
}

/// Evaluates an offline policy on the exact belief by simulation, in
/// parallel over episodes: episode `e` draws from
/// [`episode_rng`]`(seed, e)` and the returns are gathered in episode
/// order, so the report does not depend on the thread count.
pub fn evaluate(model: &Pomdp, policy: &dyn Policy, params: &EvaluationConfig) -> Result<EvaluationReport> {
    evaluate_agent(model, params, || FilterAgent::policy(model, policy))
}

/// [`evaluate`] from a chosen belief: each episode's state is drawn from
/// `start`, and the policy's belief starts there too. A point belief
/// ([`Belief::point`]) evaluates from a known state.
pub fn evaluate_from(
    model: &Pomdp,
    policy: &dyn Policy,
    start: &Belief,
    params: &EvaluationConfig,
) -> Result<EvaluationReport> {
    if start.dim() != model.num_states() {
        return Err(Error::SizeMismatch {
            what: "start belief".into(),
            expected: model.num_states(),
            found: start.dim(),
        });
    }
    let draw = |rng: &mut dyn RngCore| sample_index(start.iter(), 1.0, rng);
    evaluate_agent_from(model, params, &draw, || {
        FilterAgent::policy(model, policy).starting_from(start.clone())
    })
}

/// Evaluates agents on any generative model by simulation, each episode
/// from a state drawn from the model's start distribution.
///
/// `make_agent` builds one agent per worker thread; each episode resets
/// it. Episode `e` draws every random number (the start state, the
/// model's steps, the agent's choices) from [`episode_rng`]`(seed, e)` and
/// returns are gathered in episode order, so a seed gives the same report
/// on any number of threads, as long as the agent's choices depend only on
/// its stream (an online planner with a simulation budget rather than a
/// time budget).
pub fn evaluate_agent<M, A, F>(model: &M, params: &EvaluationConfig, make_agent: F) -> Result<EvaluationReport>
where
    M: GenerativePomdp + ?Sized,
    A: Agent,
    F: Fn() -> A + Sync,
{
    let draw = |rng: &mut dyn RngCore| model.initial_state(rng);
    evaluate_agent_from(model, params, &draw, make_agent)
}

/// [`evaluate_agent`] with each episode's state drawn by `initial` (a fixed
/// state, or another distribution than the model's) instead of the model's
/// start distribution.
pub fn evaluate_agent_from<M, A, F>(
    model: &M,
    params: &EvaluationConfig,
    initial: &(dyn Fn(&mut dyn RngCore) -> M::State + Sync),
    make_agent: F,
) -> Result<EvaluationReport>
where
    M: GenerativePomdp + ?Sized,
    A: Agent,
    F: Fn() -> A + Sync,
{
    let name = make_agent().name();
    let sim = Simulator::new(model);
    let returns: Vec<f64> = (0..params.episodes as u64)
        .into_par_iter()
        .map_init(&make_agent, |agent, e| {
            let mut rng = episode_rng(params.seed, e);
            let state = initial(&mut rng);
            sim.run(agent, state, params.horizon, &mut rng)
        })
        .collect::<Result<_>>()?;
    Ok(EvaluationReport::from_returns(name, params, returns))
}

impl EvaluationReport {
    /// The summary of `returns`, the episodes' discounted returns in
    /// episode order (at least two).
    fn from_returns(policy: String, params: &EvaluationConfig, returns: Vec<f64>) -> Self {
        let n = returns.len() as f64;
        let mean = returns.iter().sum::<f64>() / n;
        let var = returns.iter().map(|r| (r - mean) * (r - mean)).sum::<f64>() / (n - 1.0);
        let std_dev = var.sqrt();
        let stderr = std_dev / n.sqrt();
        EvaluationReport {
            policy,
            episodes: params.episodes,
            horizon: params.horizon,
            seed: params.seed,
            mean,
            stderr,
            ci95: (mean - Z95 * stderr, mean + Z95 * stderr),
            std_dev,
            returns,
        }
    }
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
        let heard_left = (0..n).filter(|_| sim.step(&0, 0, &mut rng).observation == 0).count();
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
        assert_eq!(EvaluationParams::horizon_for(&m, 1e-3).unwrap(), 283);
        // A tolerance that is not a positive number has no horizon; nor
        // has an undiscounted model.
        let refused = |m: &Pomdp, tolerance: f64| match EvaluationParams::horizon_for(m, tolerance) {
            Err(Error::InvalidParameter(p)) => p.name,
            other => panic!("tolerance {tolerance}: {other:?}"),
        };
        for tolerance in [f64::NAN, 0.0, -1e-3, f64::INFINITY, f64::NEG_INFINITY] {
            assert_eq!(refused(&m, tolerance), "tolerance");
        }
        let mut parts = crate::model::tests::tiger_parts();
        parts.discount = 1.0;
        assert_eq!(refused(&Pomdp::new(parts).unwrap(), 1e-3), "discount");
    }
}
