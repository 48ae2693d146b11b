//! Generative models and particle beliefs against the explicit model:
//! the particle filter tracks the exact belief, and a RockSample written
//! as a simulator (from the published rules, not from the generator's
//! code) gives the explicit model's returns.

use pomdp_classic::rocksample::RockSampleParams;
use pomdp_core::seeded::stream;
use pomdp_core::{
    BeliefFilter, BeliefUpdater, Check, EvaluationParams, FilterAgent, GenerativePomdp, ParticleFilter, Pomdp, RngCore,
    Step, evaluate_agent,
};
use rand::Rng;

/// The standard RockSample[7,8] of Smith & Simmons (UAI 2004): the sensor's
/// half-efficiency distance is 20.
fn rocksample_7_8() -> Pomdp {
    RockSampleParams {
        half_efficiency_distance: Some(20.0),
        ..RockSampleParams::new(7, 8)
    }
    .build()
    .unwrap()
}

/// Total variation distance between two distributions over the same states.
fn total_variation(p: &[f64], q: &[f64]) -> f64 {
    0.5 * p.iter().zip(q).map(|(a, b)| (a - b).abs()).sum::<f64>()
}

#[test]
fn a_thousand_particles_track_the_exact_rocksample_belief_after_20_steps() {
    let model = rocksample_7_8();
    let k = 8;
    let episodes = 100;
    let mut distances = Vec::new();
    let mut marginal = Vec::new();
    let mut unfiltered = Vec::new();
    for e in 0..episodes {
        let mut rng = stream(11, 0, e);
        let mut exact = BeliefUpdater::new(&model);
        let mut filter = ParticleFilter::new(1000).unwrap();
        let mut state = model.initial_state(&mut rng);
        let mut b = BeliefFilter::initial_belief(&mut exact, &model, &mut rng).unwrap();
        let mut p = filter.initial_belief(&model, &mut rng).unwrap();
        let prior = p.to_belief(model.num_states()).unwrap().to_dense();
        // Check the rocks in turn from the start cell: the belief over the
        // 256 rock configurations narrows as the readings come in.
        for t in 0..20 {
            let a = 4 + t % k;
            let step = model.step(&state, a, &mut rng);
            b = BeliefFilter::update(&mut exact, &model, &b, a, step.observation, &mut rng).unwrap();
            p = filter.update(&model, &p, a, step.observation, &mut rng).unwrap();
            state = step.next_state;
        }
        let approx = p.to_belief(model.num_states()).unwrap().to_dense();
        let exact = b.to_dense();
        distances.push(total_variation(&approx, &exact));
        unfiltered.push(total_variation(&prior, &exact));
        // Each rock's marginal Pr(good): the rocks stay independent.
        let masks = 1 << k;
        let good = |dense: &[f64], i: usize| -> f64 {
            dense[..dense.len() - 1]
                .iter()
                .enumerate()
                .filter(|(s, _)| (s % masks) >> i & 1 == 1)
                .map(|(_, p)| p)
                .sum()
        };
        let worst = (0..k)
            .map(|i| (good(&approx, i) - good(&exact, i)).abs())
            .fold(0.0, f64::max);
        marginal.push(worst);
    }
    let mean = distances.iter().sum::<f64>() / episodes as f64;
    let mean_marginal = marginal.iter().sum::<f64>() / episodes as f64;
    let mean_unfiltered = unfiltered.iter().sum::<f64>() / episodes as f64;
    eprintln!(
        "joint TV {mean} {distances:?}; worst marginal {mean_marginal} {marginal:?}; without updates {mean_unfiltered}"
    );
    // Measured: 0.036 on average, against 0.97 for the particles left
    // un-updated (the module docs of `pomdp_core::particle` give the other
    // resampling thresholds).
    assert!(mean <= 0.05, "mean total variation {mean} over {distances:?}");
    assert!(
        mean <= 0.5 * mean_unfiltered,
        "{mean} vs {mean_unfiltered} without updates"
    );
    assert!(mean_marginal <= 0.05, "{marginal:?}");
}

/// RockSample as a simulator, from the rules of Smith & Simmons (UAI 2004):
/// a rover at `(x, y)` on a 7 x 7 grid with 8 rocks, each good or bad.
struct RockSampleSim {
    rocks: Vec<(i64, i64)>,
    n: i64,
}

/// The rover's cell and which rocks are good, or `None` once it has left.
type Rover = Option<(i64, i64, u32)>;

impl GenerativePomdp for RockSampleSim {
    type State = Rover;

    fn num_actions(&self) -> usize {
        self.rocks.len() + 5
    }

    fn discount(&self) -> f64 {
        0.95
    }

    fn initial_state(&self, rng: &mut dyn RngCore) -> Rover {
        let mask = (0..self.rocks.len()).fold(0, |m, i| m | (u32::from(rng.random::<bool>()) << i));
        Some((0, self.n / 2, mask))
    }

    fn step(&self, state: &Rover, action: usize, rng: &mut dyn RngCore) -> Step<Rover> {
        let Some((x, y, mask)) = *state else {
            return Step {
                next_state: None,
                observation: 0,
                reward: 0.0,
            };
        };
        let k = self.rocks.len();
        let moved = |x2: i64, y2: i64| (0..self.n).contains(&x2) && (0..self.n).contains(&y2);
        let (next_state, reward) = match action {
            0..4 => {
                let (dx, dy) = [(0, 1), (1, 0), (0, -1), (-1, 0)][action];
                if moved(x + dx, y + dy) {
                    (Some((x + dx, y + dy, mask)), 0.0)
                } else {
                    (None, if action == 1 { 10.0 } else { -100.0 })
                }
            }
            a if a == k + 4 => match self.rocks.iter().position(|&r| r == (x, y)) {
                Some(i) => {
                    let good = mask >> i & 1 == 1;
                    (Some((x, y, mask & !(1 << i))), if good { 10.0 } else { -10.0 })
                }
                None => (None, -100.0),
            },
            _ => (*state, 0.0),
        };
        let observation = match self.observation_likelihood(action, &next_state, 1) {
            Some(p_good) if rng.random::<f64>() < p_good => 1,
            _ => 0,
        };
        Step {
            next_state,
            observation,
            reward,
        }
    }

    fn is_terminal(&self, state: &Rover) -> bool {
        state.is_none()
    }

    fn observation_likelihood(&self, action: usize, next_state: &Rover, observation: usize) -> Option<f64> {
        let p_good = match (*next_state, action.checked_sub(4)) {
            (Some((x, y, mask)), Some(i)) if i < self.rocks.len() => {
                let (rx, ry) = self.rocks[i];
                let d = (((x - rx).pow(2) + (y - ry).pow(2)) as f64).sqrt();
                let correct = 0.5 * (1.0 + 2f64.powf(-d / 20.0));
                if mask >> i & 1 == 1 { correct } else { 1.0 - correct }
            }
            _ => 0.0,
        };
        Some(if observation == 1 { p_good } else { 1.0 - p_good })
    }
}

#[test]
fn rocksample_as_a_simulator_earns_what_the_explicit_model_earns() {
    let explicit = rocksample_7_8();
    let sim = RockSampleSim {
        rocks: RockSampleParams::new(7, 8)
            .check()
            .unwrap()
            .layout()
            .iter()
            .map(|&(x, y)| (x as i64, y as i64))
            .collect(),
        n: 7,
    };
    // The same randomised rule on both: east, a check, north or south, or
    // a sample, each a quarter of the time.
    let params = EvaluationParams {
        episodes: 2000,
        horizon: 60,
        seed: 5,
    }
    .check()
    .unwrap();
    let rule = |rng: &mut dyn RngCore| -> usize {
        match rng.random_range(0..4) {
            0 => 1,
            1 => 4 + rng.random_range(0..8),
            2 => [0, 2][rng.random_range(0..2)],
            _ => 12,
        }
    };
    let explicit_report = evaluate_agent(&explicit, &params, || {
        FilterAgent::new(&explicit, BeliefUpdater::new(&explicit), "rule", move |_, rng| {
            rule(rng)
        })
    })
    .unwrap();
    let generative_report = evaluate_agent(&sim, &params, || {
        FilterAgent::new(&sim, ParticleFilter::new(50).unwrap(), "rule", move |_, rng| rule(rng))
    })
    .unwrap();
    let (a, b) = (explicit_report, generative_report);
    let z = (a.mean - b.mean) / (a.stderr.powi(2) + b.stderr.powi(2)).sqrt();
    assert!(
        z.abs() < 3.0,
        "explicit {} ± {}, simulator {} ± {}",
        a.mean,
        a.stderr,
        b.mean,
        b.stderr
    );
    // Not a vacuous agreement: the rule's returns vary and are not zero.
    assert!(a.std_dev > 1.0 && a.mean.abs() > 1.0, "{a:?}");
}
