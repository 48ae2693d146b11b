//! Closed-loop grasp trials: a controller acts in the simulator on what the
//! sensors report, over fresh scenes, and the trials count how often the
//! grasp holds (the last step of the offline pipeline).
//!
//! Every controller meets the same scenes (drawn with the trials' seed, a
//! different one from the estimate's) and the same sensor noise (one seeded
//! stream per episode), so the comparison between controllers is paired.
//! An episode ends with Grasp, with a simulation failure (counted apart),
//! or after `max_steps` actions without a grasp (a failure to grasp).

use nalgebra::Point2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;

use crate::actions::{ActionParams, perform};
use crate::config::GripperConfig;
use crate::controllers::{GraspController, Sensed, Truth};
use crate::error::Result;
use crate::hand::HandSim;
use crate::position_grid::HandFrame;
use crate::scene::{Scene, SceneParams, draw_scene};
use crate::sensors::{SensorSuite, sample_observation};
use crate::states::{ContactState, GraspAction};

pub use crate::config::sections::TrialParams;

/// What one episode did.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct EpisodeResult {
    /// Whether the episode ended with a Grasp that held the object.
    pub success: bool,
    /// Actions taken, Grasp included.
    pub steps: usize,
    /// Whether the episode ended with Grasp (else it ran out of steps or
    /// the simulation failed).
    pub grasped: bool,
    /// Whether a simulation failure cut the episode (or no scene could be
    /// drawn, or the hand not set up in it).
    pub simulation_failed: bool,
    /// Largest contact force met on any finger or the palm (N).
    pub max_force: f64,
    /// Motions stopped by `Fmax`.
    pub force_stops: usize,
    /// Discounted sum of rewards, `sum_t discount^t r_t` with the
    /// configuration's discount.
    pub discounted_return: f64,
    /// Times the controller's belief met an observation its model rules out
    /// and restarted (see [`ControllerEpisode::belief_resets`]).
    ///
    /// [`ControllerEpisode::belief_resets`]: crate::controllers::ControllerEpisode::belief_resets
    pub belief_resets: u64,
}

/// A controller's results over the trial scenes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrialSummary {
    /// The controller's row name.
    pub name: String,
    /// Episodes run.
    pub episodes: usize,
    /// Episodes whose grasp held.
    pub successes: usize,
    /// `successes / episodes` (0 without episodes).
    pub success_rate: f64,
    /// Wilson score interval of the success rate at 95% (see
    /// [`wilson_interval`]).
    pub ci95: (f64, f64),
    /// Mean actions per episode, Grasp included.
    pub mean_steps: f64,
    /// Mean over episodes of the largest contact force met (N).
    pub mean_max_force: f64,
    /// Largest contact force met in any episode (N).
    pub max_force: f64,
    /// Mean of the episodes' discounted returns.
    pub mean_discounted_return: f64,
    /// Episodes cut by a simulation failure.
    pub simulation_failures: usize,
    /// Episodes cut at `max_steps` without a grasp.
    pub timeouts: usize,
    /// Belief restarts over all episodes.
    pub belief_resets: u64,
}

/// The Wilson score interval of `k` successes in `n` trials at 95% (Wilson
/// 1927), `(0, 1)` when `n` is 0; its bounds are exactly 0 at `k = 0` and 1
/// at `k = n`.
///
/// # Examples
///
/// ```
/// use pomdp_gripper::trials::wilson_interval;
///
/// // 8 of 10, z = 1.96: centre (0.8 + z^2 / 20) / (1 + z^2 / 10) = 0.7167,
/// // half width z / (1 + z^2 / 10) sqrt(0.016 + z^2 / 400) = 0.2266.
/// let (lo, hi) = wilson_interval(8, 10);
/// assert!((lo - 0.4902).abs() < 1e-3 && (hi - 0.9433).abs() < 1e-3);
/// // 300 of 300: the upper bound is exactly 1.
/// let (lo, hi) = wilson_interval(300, 300);
/// assert!((lo - 0.9874).abs() < 1e-3 && hi == 1.0);
/// ```
pub fn wilson_interval(k: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let z = 1.959_963_984_540_054_f64;
    let (n, p) = (n as f64, k as f64 / n as f64);
    let centre = (p + z * z / (2.0 * n)) / (1.0 + z * z / n);
    let half = z / (1.0 + z * z / n) * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt();
    // At k = 0 and k = n the bounds are exactly 0 and 1; rounding would
    // leave them a hair inside.
    let lo = if k == 0 { 0.0 } else { (centre - half).max(0.0) };
    let hi = if k as f64 == n { 1.0 } else { (centre + half).min(1.0) };
    (lo, hi)
}

/// One step of a recorded episode, for replays.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Frame {
    /// The right J1's position in the scene's frame, in metres.
    pub base: (f64, f64),
    /// The right finger's `(theta1, theta2)`, in radians.
    pub right: (f64, f64),
    /// The left finger's `(theta1, theta2)`, in radians, in its own
    /// convention (flexion toward the centreline).
    pub left: (f64, f64),
    /// Contact points on either finger, in the palm frame.
    pub contacts: Vec<(f64, f64)>,
    /// The true contact states of the right and the left finger.
    pub states: (ContactState, ContactState),
    /// The action taken from here (absent on the last frame).
    pub action: Option<GraspAction>,
    /// What the sensors then reported: raw readings and the stop.
    pub sensed: Option<(usize, usize, bool)>,
    /// What the controller believed before acting.
    pub belief: Option<String>,
}

/// A recorded episode: its scene and every frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EpisodeTrace {
    /// The trial scene the episode ran on.
    pub scene: Scene,
    /// What the episode did.
    pub result: EpisodeResult,
    /// The frame before every action the simulator completed, then the
    /// final one.
    pub frames: Vec<Frame>,
}

fn frame_of(hand: &HandSim) -> Frame {
    let pose = hand.pose();
    let base = hand.base();
    // The left finger is simulated in the mirrored scene: its contact
    // points mirror back in the hand's centreline.
    let axis = hand.mirror_axis();
    let mut contacts: Vec<(f64, f64)> = hand
        .right()
        .equilibrium()
        .contacts
        .iter()
        .map(|c| (c.point.x, c.point.y))
        .collect();
    contacts.extend(
        hand.left()
            .equilibrium()
            .contacts
            .iter()
            .map(|c| (2.0 * axis - c.point.x, c.point.y)),
    );
    debug_assert!((pose.base - base).norm() == 0.0);
    Frame {
        base: (base.x, base.y),
        right: hand.right().equilibrium().theta,
        left: hand.left().equilibrium().theta,
        contacts,
        states: (hand.label().state, hand.left().label().state),
        action: None,
        sensed: None,
        belief: None,
    }
}

/// Everything a trial needs besides the controller: the configuration (its
/// scenes, actions, trials and discount) and the sensor suite whose noisy
/// readings the controllers receive.
pub struct TrialSetup<'a> {
    /// The checked configuration.
    pub config: &'a GripperConfig,
    /// The sensors both fingers read.
    pub suite: SensorSuite,
}

impl TrialSetup<'_> {
    fn scenes(&self) -> &SceneParams {
        &self.config.params.scenes
    }

    fn actions(&self) -> &ActionParams {
        &self.config.params.actions
    }

    fn trials(&self) -> &TrialParams {
        &self.config.params.trials
    }

    /// Runs one episode on trial scene `index` (drawn with the trials' seed).
    pub fn episode(&self, controller: &dyn GraspController, index: u64) -> EpisodeResult {
        self.run_episode(controller, index, None)
    }

    /// Runs one episode on trial scene `index` and records every frame.
    pub fn trace(&self, controller: &dyn GraspController, index: u64) -> Result<EpisodeTrace> {
        let scene = draw_scene(self.config, self.scenes(), self.trials().seed, index)?;
        let mut frames = Vec::new();
        let result = self.run_episode(controller, index, Some(&mut frames));
        Ok(EpisodeTrace { scene, result, frames })
    }

    fn run_episode(
        &self,
        controller: &dyn GraspController,
        index: u64,
        frames: Option<&mut Vec<Frame>>,
    ) -> EpisodeResult {
        match draw_scene(self.config, self.scenes(), self.trials().seed, index) {
            Ok(scene) => self.episode_on(controller, &scene, index, frames),
            Err(_) => EpisodeResult {
                simulation_failed: true,
                ..EpisodeResult::default()
            },
        }
    }

    /// Runs one episode of `controller` on `scene`, with the sensor noise
    /// of trial episode `index`, recording its frames when asked.
    pub fn episode_on(
        &self,
        controller: &dyn GraspController,
        scene: &Scene,
        index: u64,
        mut frames: Option<&mut Vec<Frame>>,
    ) -> EpisodeResult {
        let mut result = EpisodeResult::default();
        let config = self.config;
        let Ok(mut hand) = HandSim::new(config, scene.shape.clone(), scene.mu, Point2::origin()) else {
            result.simulation_failed = true;
            return result;
        };
        let frame = HandFrame::of(config);
        let mut rng = ChaCha8Rng::seed_from_u64(self.trials().seed ^ 0x7121_a15e);
        rng.set_stream(index);
        let mut episode = controller.start();
        let mut discount = 1.0;
        for _ in 0..self.trials().max_steps {
            let truth = Truth {
                relative: frame.relative(hand.base(), scene.centre),
            };
            let belief = frames.as_ref().and_then(|_| episode.describe());
            let action = episode.act(&truth, &mut rng);
            let mut shot = frames.as_ref().map(|_| frame_of(&hand));
            result.steps += 1;
            let outcome = match perform(&mut hand, action, self.actions(), scene.centre) {
                Ok(o) => o,
                Err(_) => {
                    result.simulation_failed = true;
                    break;
                }
            };
            result.max_force = result.max_force.max(outcome.max_force);
            result.force_stops += usize::from(outcome.stopped_by_force);
            result.discounted_return += discount * outcome.reward;
            discount *= config.params.discount;
            let finished = outcome.grasp_success;
            let sensed = Sensed {
                action,
                right: sample_observation(
                    config,
                    self.suite,
                    outcome.label.state,
                    hand.right().equilibrium().theta,
                    &mut rng,
                ),
                left: sample_observation(
                    config,
                    self.suite,
                    hand.left().label().state,
                    hand.left().equilibrium().theta,
                    &mut rng,
                ),
                stopped: outcome.stopped_by_force,
            };
            if let (Some(frames), Some(mut f)) = (frames.as_mut(), shot.take()) {
                f.action = Some(action);
                f.sensed = Some((sensed.right, sensed.left, sensed.stopped));
                f.belief = belief;
                frames.push(f);
            }
            if let Some(success) = finished {
                result.grasped = true;
                result.success = success;
                break;
            }
            episode.observe(&sensed);
        }
        if let Some(frames) = frames {
            frames.push(frame_of(&hand));
        }
        result.belief_resets = episode.belief_resets();
        result
    }

    /// Runs every trial episode, in parallel; the results are in scene
    /// order and the same on any number of threads.
    pub fn run(&self, controller: &dyn GraspController, progress: &(dyn Fn() + Sync)) -> Vec<EpisodeResult> {
        (0..self.trials().episodes as u64)
            .into_par_iter()
            .map(|i| {
                let r = self.episode(controller, i);
                progress();
                r
            })
            .collect()
    }
}

/// Sums episodes up under the row name `name`.
pub fn summarise(name: &str, results: &[EpisodeResult]) -> TrialSummary {
    let n = results.len();
    let successes = results.iter().filter(|r| r.success).count();
    let mean = |f: &dyn Fn(&EpisodeResult) -> f64| {
        if n == 0 {
            0.0
        } else {
            results.iter().map(f).sum::<f64>() / n as f64
        }
    };
    TrialSummary {
        name: name.to_string(),
        episodes: n,
        successes,
        success_rate: if n == 0 { 0.0 } else { successes as f64 / n as f64 },
        ci95: wilson_interval(successes, n),
        mean_steps: mean(&|r| r.steps as f64),
        mean_max_force: mean(&|r| r.max_force),
        max_force: results.iter().map(|r| r.max_force).fold(0.0, f64::max),
        mean_discounted_return: mean(&|r| r.discounted_return),
        simulation_failures: results.iter().filter(|r| r.simulation_failed).count(),
        timeouts: results.iter().filter(|r| !r.grasped && !r.simulation_failed).count(),
        belief_resets: results.iter().map(|r| r.belief_resets).sum(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controllers::{BeliefController, GraspImmediately, RightFingerReading, ScriptedDescent};
    use crate::finger_readings::ReadingClasses;
    use crate::observation::ObservationModel;
    use crate::sensors::SuiteObservations;
    use crate::states::GraspState;
    use pomdp_core::Pomdp;

    fn small_config() -> GripperConfig {
        let mut p = crate::GripperParams::default_params();
        p.trials.episodes = 12;
        p.trials.max_steps = 8;
        p.check().unwrap()
    }

    /// Motions keep the state, Grasp resets: enough to drive a belief.
    fn toy_model(obs: &SuiteObservations) -> Pomdp {
        crate::build_pomdp(obs, &GraspState::paper_states(), &crate::builder::tests::dynamics()).unwrap()
    }

    #[test]
    fn baselines_and_a_fixed_policy_behave_as_scripted() {
        let c = small_config();
        let joints = ObservationModel::build(&c);
        let obs = SuiteObservations::new(&joints, SensorSuite::JointAngles);
        let classes = ReadingClasses::new(&joints, SensorSuite::JointAngles);
        let setup = TrialSetup {
            config: &c,
            suite: SensorSuite::JointAngles,
        };
        // Every scene starts with the object below the resting tips, so its
        // centre is outside the grasp polygon: grasping at once never holds.
        let now = setup.run(&GraspImmediately, &|| {});
        assert!(now.iter().all(|r| r.steps == 1 && r.grasped && !r.success), "{now:?}");
        // A belief policy that always grasps does exactly the same.
        let model = toy_model(&obs);
        let always = pomdp_core::FixedActionPolicy::new(&model, "grasp").unwrap();
        let controller = BeliefController {
            name: "always-grasp".into(),
            model: &model,
            policy: &always,
            encoder: &RightFingerReading,
        };
        assert_eq!(setup.run(&controller, &|| {}), now);
        // The scripted descent moves down until a reading points to contact:
        // it takes more than one step and never exceeds the step limit.
        let script = ScriptedDescent {
            classes: &classes,
            max_descents: 7,
        };
        let scripted = setup.run(&script, &|| {});
        assert!(scripted.iter().all(|r| r.steps > 1 && r.steps <= 8));
        assert!(scripted.iter().any(|r| r.max_force > 0.0));
        let s = summarise("scripted", &scripted);
        assert_eq!(s.episodes, 12);
        assert!(s.ci95.0 <= s.success_rate && s.success_rate <= s.ci95.1);
    }

    #[test]
    fn trials_are_the_same_on_one_and_two_threads() {
        let c = small_config();
        let joints = ObservationModel::build(&c);
        let classes = ReadingClasses::new(&joints, SensorSuite::JointAngles);
        let script = ScriptedDescent {
            classes: &classes,
            max_descents: 7,
        };
        let setup = TrialSetup {
            config: &c,
            suite: SensorSuite::JointAngles,
        };
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| setup.run(&script, &|| {}))
        };
        assert_eq!(run(1), run(2));
    }

    #[test]
    fn wilson_interval_by_hand() {
        // 8 of 10: centre (0.8 + 1.92 / 10) / 1.384 = 0.7167, half width
        // 1.96 / 1.384 sqrt(0.016 + 0.0096) = 0.2266 (Wilson 1927).
        let (lo, hi) = wilson_interval(8, 10);
        assert!((lo - 0.4902).abs() < 1e-3 && (hi - 0.9433).abs() < 1e-3, "{lo} {hi}");
        let (lo, hi) = wilson_interval(0, 50);
        assert_eq!(lo, 0.0);
        assert!((hi - 0.0714).abs() < 1e-3, "{hi}");
    }
}
