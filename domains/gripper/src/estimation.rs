//! Monte Carlo estimation of the grasp POMDP's transitions `Q(a)` and
//! rewards `R(s, a)` from simulated episodes (section 7 of the reference).
//!
//! Data-collection policy: every episode starts in a fresh scene with the
//! hand at rest and no contact, then takes uniformly random actions among the
//! six motions, with Grasp chosen with probability `grasp_probability` at
//! each step, for at most `episode_length` steps; Grasp ends the episode.
//! Each step counts `n_a(s, s')` and the reward. Scenes are drawn from the
//! scene distribution with their own seed streams and simulated in parallel;
//! the counts are summed in scene order, so a seed gives the same estimate on
//! any number of threads.
//!
//! `Q(a)_{s,s'} = (n_a(s, s') + alpha) / (sum_s' n_a(s, s') + 14 alpha)`, so a
//! row with no data is uniform (the documented prior); Grasp's row is the
//! start distribution (the next episode begins without contact), as in the
//! classic benchmark files. `R(s, a)` is the mean observed reward, or the
//! action's nominal reward (a motion's cost; Grasp's failure reward) where a
//! row has no data. Rows with fewer than `min_samples` are flagged.

use nalgebra::Point2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::actions::{ActionParams, perform};
use crate::config::GripperConfig;
use crate::error::{Error, Result};
use crate::hand::HandSim;
use crate::scene::{SceneParams, draw_scene};
use crate::states::{ContactState, GraspAction};

const NS: usize = 14;
const NA: usize = 7;

/// Estimation settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EstimationParams {
    pub scenes: usize,
    pub episode_length: usize,
    pub grasp_probability: f64,
    /// Additive smoothing.
    pub alpha: f64,
    pub min_samples: usize,
    pub seed: u64,
}

impl Default for EstimationParams {
    fn default() -> Self {
        Self {
            scenes: 400,
            episode_length: 12,
            grasp_probability: 0.1,
            alpha: 0.5,
            min_samples: 20,
            seed: 0,
        }
    }
}

impl EstimationParams {
    pub fn check(self) -> Result<Self> {
        let bad = |field: &'static str, message: &str| Error::InvalidConfig {
            field,
            message: message.into(),
        };
        if self.scenes == 0 || self.episode_length == 0 {
            return Err(bad("scenes", "scenes and episode_length must be at least 1"));
        }
        if !(0.0..=1.0).contains(&self.grasp_probability) {
            return Err(bad("grasp_probability", "must be in [0, 1]"));
        }
        if !(self.alpha > 0.0 && self.alpha.is_finite()) {
            return Err(bad("alpha", "must be positive"));
        }
        Ok(self)
    }
}

/// Counts from the simulation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Counts {
    /// `[a][s][s']`.
    pub transitions: Vec<Vec<Vec<u64>>>,
    /// `[a][s]`: sum of rewards and number of samples.
    pub reward_sum: Vec<Vec<f64>>,
    pub samples: Vec<Vec<u64>>,
    /// Steps whose right finger touched more than one feature.
    pub multiple_contacts: u64,
    /// Steps whose simulation failed (the episode was cut there).
    pub failures: u64,
    pub grasp_successes: u64,
    pub grasps: u64,
}

impl Counts {
    fn zero() -> Self {
        Self {
            transitions: vec![vec![vec![0; NS]; NS]; NA],
            reward_sum: vec![vec![0.0; NS]; NA],
            samples: vec![vec![0; NS]; NA],
            multiple_contacts: 0,
            failures: 0,
            grasp_successes: 0,
            grasps: 0,
        }
    }

    fn add(&mut self, other: &Counts) {
        for a in 0..NA {
            for s in 0..NS {
                for s2 in 0..NS {
                    self.transitions[a][s][s2] += other.transitions[a][s][s2];
                }
                self.reward_sum[a][s] += other.reward_sum[a][s];
                self.samples[a][s] += other.samples[a][s];
            }
        }
        self.multiple_contacts += other.multiple_contacts;
        self.failures += other.failures;
        self.grasp_successes += other.grasp_successes;
        self.grasps += other.grasps;
    }
}

/// The estimate, with everything needed to reproduce it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraspEstimate {
    pub scene_distribution: SceneParams,
    pub params: EstimationParams,
    pub data_policy: String,
    pub counts: Counts,
    /// `[a][s][s']`.
    pub transitions: Vec<Vec<Vec<f64>>>,
    /// `[a][s]`.
    pub rewards: Vec<Vec<f64>>,
    /// `(action, state)` rows with fewer than `min_samples` samples.
    pub flagged_rows: Vec<(String, usize)>,
}

fn one_scene(
    config: &GripperConfig,
    scenes: &SceneParams,
    actions: &ActionParams,
    params: &EstimationParams,
    index: u64,
) -> Counts {
    let mut counts = Counts::zero();
    let Ok(scene) = draw_scene(config, scenes, params.seed, index) else {
        counts.failures += 1;
        return counts;
    };
    let Ok(mut hand) = HandSim::new(config, scene.shape.clone(), scene.mu, Point2::origin()) else {
        counts.failures += 1;
        return counts;
    };
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed ^ 0x5eed);
    rng.set_stream(index);
    for _ in 0..params.episode_length {
        let s = hand.label().state.number() - 1;
        let action = if rng.random::<f64>() < params.grasp_probability {
            GraspAction::Grasp
        } else {
            GraspAction::ALL[rng.random_range(0..6)]
        };
        let a = GraspAction::ALL.iter().position(|&x| x == action).unwrap_or(0);
        match perform(&mut hand, action, actions, scene.centre) {
            Ok(outcome) => {
                let s2 = outcome.label.state.number() - 1;
                counts.reward_sum[a][s] += outcome.reward;
                counts.samples[a][s] += 1;
                if outcome.label.features > 1 {
                    counts.multiple_contacts += 1;
                }
                if let Some(success) = outcome.grasp_success {
                    counts.grasps += 1;
                    counts.grasp_successes += u64::from(success);
                    // Grasp's transition is fixed to the start distribution.
                    break;
                }
                counts.transitions[a][s][s2] += 1;
            }
            Err(_) => {
                counts.failures += 1;
                break;
            }
        }
    }
    counts
}

/// Simulates `params.scenes` scenes and estimates `Q(a)` and `R(s, a)`.
/// `progress` is called with the number of scenes done (from any thread).
pub fn estimate(
    config: &GripperConfig,
    scenes: &SceneParams,
    actions: &ActionParams,
    params: &EstimationParams,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<GraspEstimate> {
    let done = std::sync::atomic::AtomicUsize::new(0);
    let per_scene: Vec<Counts> = (0..params.scenes as u64)
        .into_par_iter()
        .map(|i| {
            let c = one_scene(config, scenes, actions, params, i);
            progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1);
            c
        })
        .collect();
    let mut counts = Counts::zero();
    for c in &per_scene {
        counts.add(c);
    }
    Ok(finish(scenes.clone(), params.clone(), actions, counts))
}

/// Smoothed transitions and mean rewards from counts.
pub fn finish(scenes: SceneParams, params: EstimationParams, actions: &ActionParams, counts: Counts) -> GraspEstimate {
    let no_contact = ContactState::NoContact.number() - 1;
    let mut transitions = vec![vec![vec![0.0; NS]; NS]; NA];
    let mut rewards = vec![vec![0.0; NS]; NA];
    let mut flagged = Vec::new();
    for (a, action) in GraspAction::ALL.iter().enumerate() {
        for s in 0..NS {
            if *action == GraspAction::Grasp {
                transitions[a][s][no_contact] = 1.0;
            } else {
                let row = &counts.transitions[a][s];
                let total: u64 = row.iter().sum();
                for s2 in 0..NS {
                    transitions[a][s][s2] = (row[s2] as f64 + params.alpha) / (total as f64 + NS as f64 * params.alpha);
                }
            }
            let n = counts.samples[a][s];
            rewards[a][s] = if n > 0 {
                counts.reward_sum[a][s] / n as f64
            } else if *action == GraspAction::Grasp {
                actions.grasp_failure_reward
            } else {
                actions.motion_reward
            };
            if (n as usize) < params.min_samples {
                flagged.push((action.name().to_string(), s + 1));
            }
        }
    }
    GraspEstimate {
        scene_distribution: scenes,
        data_policy: format!(
            "uniform random motions, Grasp with probability {} per step, at most {} steps per scene",
            params.grasp_probability, params.episode_length
        ),
        params,
        counts,
        transitions,
        rewards,
        flagged_rows: flagged,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small(scenes: usize, seed: u64) -> GraspEstimate {
        let c = GripperConfig::default_config().unwrap();
        let params = EstimationParams {
            scenes,
            episode_length: 4,
            seed,
            ..EstimationParams::default()
        }
        .check()
        .unwrap();
        estimate(&c, &SceneParams::default(), &ActionParams::default(), &params, &|_| {}).unwrap()
    }

    #[test]
    fn rows_are_stochastic_and_empty_rows_take_the_prior() {
        let e = small(6, 1);
        for (a, rows) in e.transitions.iter().enumerate() {
            for (s, row) in rows.iter().enumerate() {
                assert!(
                    (row.iter().sum::<f64>() - 1.0).abs() < 1e-12,
                    "action {a} state {}",
                    s + 1
                );
                if a < 6 && e.counts.transitions[a][s].iter().sum::<u64>() == 0 {
                    assert!(row.iter().all(|&p| (p - 1.0 / 14.0).abs() < 1e-15));
                }
            }
        }
        // Grasp returns to No Contact.
        assert!(e.transitions[6].iter().all(|r| r[13] == 1.0));
        // Every episode starts without contact, so No Contact has samples.
        let from_rest: u64 = (0..7).map(|a| e.counts.samples[a][13]).sum();
        assert!(from_rest >= 6);
        // Unvisited rows are flagged and take the nominal reward.
        assert!(!e.flagged_rows.is_empty());
        assert_eq!(e.counts.failures, 0);
    }

    #[test]
    fn same_seed_same_estimate_on_one_and_two_threads() {
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| small(4, 3))
        };
        assert_eq!(run(1), run(2));
    }
}
