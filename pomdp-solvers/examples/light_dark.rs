//! Light-Dark: a continuous-state domain planned online, with no explicit
//! model (Platt, Tedrake, Kaelbling & Lozano-Pérez, "Belief space planning
//! assuming maximum likelihood observations", RSS 2010; in the
//! one-dimensional form of Sunberg & Kochenderfer, "Online algorithms for
//! POMDPs with continuous state, action, and observation spaces", ICAPS
//! 2018).
//!
//! A robot on a line starts at `x ~ N(2, 3^2)` and must stop within 1 of
//! the origin: stopping there earns 10, elsewhere -10, and ends the
//! episode. It moves by -1 or +1 a step. It senses its position with noise
//! of standard deviation `|x - 5| / sqrt(2) + 0.01`: precise near the
//! light at `x = 5`, poor far from it. The observation is discretised into
//! bins of width 0.5, so a planner can branch on it, and the bins'
//! probabilities are the likelihood the particle filter weights by. The
//! good plan walks to the light, localises, walks back and stops.
//!
//! POMCP plans on a particle belief; the particle filter adds a little
//! noise to the particles when it resamples, since a deterministic motion
//! would otherwise leave copies of few positions (the reinvigoration hook).
//!
//! Run with `cargo run --release -p pomdp-solvers --example light_dark`.

use pomdp_core::{
    BeliefFilter, Check, EvaluationParams, FilterAgent, GenerativePomdp, ParticleFilter, RngCore, Step, evaluate_agent,
};
use pomdp_solvers::online::{PlanningAgent, Pomcp, PomcpParams, StepBudget};
use rand_distr::{Distribution, Normal, StandardNormal};

/// The robot's position, or `None` once it has stopped.
pub type Position = Option<f64>;

/// The Light-Dark domain (see the module docs).
pub struct LightDark;

/// Actions: stop, left, right.
const STOP: usize = 0;
/// Bins of width 0.5 from -20 to 20; the two end bins are open.
const BIN_WIDTH: f64 = 0.5;
const BINS: usize = 81;
const LOWEST: f64 = -20.0;

impl LightDark {
    /// The sensor's standard deviation at `x`.
    fn noise(x: f64) -> f64 {
        (x - 5.0).abs() / std::f64::consts::SQRT_2 + 0.01
    }

    /// The bin of a continuous reading.
    fn bin(reading: f64) -> usize {
        let i = ((reading - LOWEST) / BIN_WIDTH).floor();
        i.clamp(0.0, (BINS - 1) as f64) as usize
    }

    /// The standard normal distribution function.
    fn phi(z: f64) -> f64 {
        0.5 * (1.0 + libm::erf(z / std::f64::consts::SQRT_2))
    }
}

impl GenerativePomdp for LightDark {
    type State = Position;

    fn num_actions(&self) -> usize {
        3
    }

    fn discount(&self) -> f64 {
        0.9
    }

    fn initial_state(&self, rng: &mut dyn RngCore) -> Position {
        let z: f64 = StandardNormal.sample(rng);
        Some(2.0 + 3.0 * z)
    }

    fn step(&self, state: &Position, action: usize, rng: &mut dyn RngCore) -> Step<Position> {
        let Some(x) = *state else {
            return Step {
                next_state: None,
                observation: 0,
                reward: 0.0,
            };
        };
        if action == STOP {
            let reward = if x.abs() < 1.0 { 10.0 } else { -10.0 };
            return Step {
                next_state: None,
                observation: 0,
                reward,
            };
        }
        let next = x + if action == 1 { -1.0 } else { 1.0 };
        let z: f64 = StandardNormal.sample(rng);
        Step {
            next_state: Some(next),
            observation: Self::bin(next + Self::noise(next) * z),
            reward: 0.0,
        }
    }

    fn is_terminal(&self, state: &Position) -> bool {
        state.is_none()
    }

    fn observation_likelihood(&self, _action: usize, next_state: &Position, observation: usize) -> Option<f64> {
        let x = (*next_state)?;
        let sigma = Self::noise(x);
        let lo = LOWEST + observation as f64 * BIN_WIDTH;
        let below = |edge: f64| Self::phi((edge - x) / sigma);
        let p = match observation {
            0 => below(lo + BIN_WIDTH),
            o if o == BINS - 1 => 1.0 - below(lo),
            _ => below(lo + BIN_WIDTH) - below(lo),
        };
        Some(p.max(0.0))
    }

    fn reward_range(&self) -> Option<(f64, f64)> {
        Some((-10.0, 10.0))
    }
}

/// Jitters resampled positions by `N(0, 0.1^2)` so that copies spread out.
// The hook's signature takes the vector, so that other remedies can refill it.
#[allow(clippy::ptr_arg)]
fn jitter(_: &LightDark, _: usize, _: usize, particles: &mut Vec<Position>, _: usize, rng: &mut dyn RngCore) {
    let noise = Normal::new(0.0, 0.1).unwrap_or_else(|_| unreachable!("a positive deviation"));
    for p in particles.iter_mut().flatten() {
        *p += noise.sample(rng);
    }
}

/// POMCP's mean return against stopping at once, over `episodes` episodes
/// with `simulations` per step.
pub fn compare(episodes: usize, simulations: usize) -> Result<(f64, f64, f64, f64), Box<dyn std::error::Error>> {
    let model = LightDark;
    let params = EvaluationParams {
        episodes,
        horizon: 40,
        seed: 1,
    }
    .check()?;
    let filter = ParticleFilter::new(1000)?.with_reinvigoration(jitter);
    let config = PomcpParams {
        budget: StepBudget::simulations(simulations)?,
        rollout_depth: Some(10),
        ..PomcpParams::default()
    }
    .check()?;
    let pomcp = evaluate_agent(&model, &params, || {
        PlanningAgent::new(&model, filter.clone(), Pomcp::new(&model, config.clone()))
    })?;
    let stop = evaluate_agent(&model, &params, || {
        FilterAgent::new(&model, filter.clone(), "stop-at-once", |_, _| STOP)
    })?;
    Ok((pomcp.mean, pomcp.stderr, stop.mean, stop.stderr))
}

/// Tracks the robot with the particle filter, then compares POMCP with
/// stopping at once.
pub fn main() -> Result<(), Box<dyn std::error::Error>> {
    // The filter follows the robot: after a few readings near the light,
    // the particles sit within a step of the true position.
    let model = LightDark;
    let mut rng = pomdp_core::seeded::stream(4, 0, 0);
    let mut filter = ParticleFilter::new(1000)?.with_reinvigoration(jitter);
    let mut belief = filter.initial_belief(&model, &mut rng)?;
    let mut x = Some(5.3);
    for _ in 0..3 {
        // Step right and left around the light.
        for a in [2, 1] {
            let step = model.step(&x, a, &mut rng);
            belief = filter.update(&model, &belief, a, step.observation, &mut rng)?;
            x = step.next_state;
        }
    }
    let near = belief.fraction(|p| p.is_some_and(|p| (p - 5.3).abs() < 1.0));
    println!(
        "after six readings near the light, {:.0} % of the belief is within 1 of the robot",
        100.0 * near
    );
    assert!(near > 0.9, "{near}");

    let (mean, stderr, stop, stop_err) = compare(40, 1000)?;
    println!("POMCP, 1000 simulations a step: {mean:.2} ± {stderr:.2}");
    println!("stopping at once:               {stop:.2} ± {stop_err:.2}");
    // Stopping at once is right with probability Pr(|N(2, 9)| < 1) = 0.21:
    // 10 (0.21) - 10 (0.79) = -5.8.
    assert!(
        mean - 2.0 * stderr > stop + 2.0 * stop_err,
        "POMCP {mean} ± {stderr}, stop {stop} ± {stop_err}"
    );
    Ok(())
}
