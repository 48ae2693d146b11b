//! Closed-loop grasp trials: a controller acts in the simulator on what the
//! sensors report, over fresh scenes, and the trials count how often the
//! grasp holds (the last step of the offline pipeline, issue 5).
//!
//! Every controller meets the same scenes (drawn with the trials' seed, a
//! different one from the estimate's) and the same sensor noise (one seeded
//! stream per episode), so the comparison between controllers is paired.
//! An episode ends with Grasp, with a simulation failure (counted apart),
//! or after `max_steps` actions without a grasp (a failure to grasp).

use nalgebra::Point2;
use pomdp_core::{Belief, BeliefUpdater, Policy, Pomdp};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::actions::{ActionParams, perform};
use crate::config::GripperConfig;
use crate::error::{Error, Result};
use crate::hand::HandSim;
use crate::scene::{SceneParams, draw_scene};
use crate::sensors::{SensorSuite, SuiteObservations, sample_observation};
use crate::states::{ContactState, GraspAction};

/// Trial settings, as written in RON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TrialParams {
    /// Episodes (scenes) per controller.
    pub episodes: usize,
    /// Actions before an episode is cut as a failure to grasp.
    pub max_steps: usize,
    /// Seed of the trial scenes and sensor noise; must differ from the
    /// estimate's.
    pub seed: u64,
}

impl Default for TrialParams {
    fn default() -> Self {
        Self {
            episodes: 300,
            max_steps: 30,
            seed: 1,
        }
    }
}

impl TrialParams {
    pub fn check(self) -> Result<Self> {
        if self.episodes == 0 || self.max_steps == 0 {
            return Err(Error::InvalidConfig {
                field: "episodes",
                message: "episodes and max_steps must be at least 1".into(),
            });
        }
        Ok(self)
    }
}

/// One episode of a controller: it is told what each action observed and
/// picks the next action.
pub trait ControllerEpisode {
    fn act(&mut self, rng: &mut ChaCha8Rng) -> GraspAction;
    /// The observation (index in the suite's observation space) after
    /// `action`.
    fn observe(&mut self, action: GraspAction, observation: usize);
    /// Times the belief met an observation the model gives probability 0
    /// and restarted from the observation alone.
    fn belief_resets(&self) -> u64 {
        0
    }
}

/// A way of choosing grasp actions.
pub trait GraspController: Sync {
    fn name(&self) -> String;
    fn start(&self) -> Box<dyn ControllerEpisode + '_>;
}

/// A POMDP policy acting on the belief, updated by `p' = p Q(a) B(o) / N`.
pub struct BeliefController<'a> {
    pub name: String,
    pub model: &'a Pomdp,
    pub policy: &'a dyn Policy,
}

struct BeliefEpisode<'a> {
    controller: &'a BeliefController<'a>,
    updater: BeliefUpdater<'a>,
    belief: Belief,
    resets: u64,
}

impl ControllerEpisode for BeliefEpisode<'_> {
    fn act(&mut self, rng: &mut ChaCha8Rng) -> GraspAction {
        let a = self.controller.policy.action(&self.belief, rng);
        GraspAction::ALL.get(a).copied().unwrap_or(GraspAction::Grasp)
    }

    fn observe(&mut self, action: GraspAction, observation: usize) {
        let a = GraspAction::ALL.iter().position(|&x| x == action).unwrap_or(0);
        match self.updater.update(&self.belief, a, observation) {
            Ok(post) => self.belief = post.belief,
            Err(_) => {
                // The model rules this observation out after this action
                // from this belief: start again from what it says alone.
                self.resets += 1;
                let likelihood = self.controller.model.observation(a).column(observation);
                let total: f64 = likelihood.iter().sum();
                if total > 0.0 {
                    let posterior: Vec<f64> = likelihood.iter().map(|p| p / total).collect();
                    if let Ok(b) = Belief::from_dense(&posterior) {
                        self.belief = b;
                    }
                }
            }
        }
    }

    fn belief_resets(&self) -> u64 {
        self.resets
    }
}

impl GraspController for BeliefController<'_> {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn start(&self) -> Box<dyn ControllerEpisode + '_> {
        Box::new(BeliefEpisode {
            controller: self,
            updater: BeliefUpdater::new(self.model),
            belief: self.model.start_belief(),
            resets: 0,
        })
    }
}

/// Baseline: Grasp at once.
pub struct GraspImmediately;

struct Immediate;

impl ControllerEpisode for Immediate {
    fn act(&mut self, _: &mut ChaCha8Rng) -> GraspAction {
        GraspAction::Grasp
    }

    fn observe(&mut self, _: GraspAction, _: usize) {}
}

impl GraspController for GraspImmediately {
    fn name(&self) -> String {
        "grasp-immediately".into()
    }

    fn start(&self) -> Box<dyn ControllerEpisode + '_> {
        Box::new(Immediate)
    }
}

/// Baseline: move down until the sensors report contact, then grasp. A
/// reading reports contact when its most likely state (under the suite's
/// observation model) is not No Contact. After `max_descents` moves without
/// contact it grasps anyway.
pub struct ScriptedDescent<'a> {
    pub observations: &'a SuiteObservations,
    pub max_descents: usize,
}

struct Descent<'a> {
    script: &'a ScriptedDescent<'a>,
    descents: usize,
    contact: bool,
}

impl ControllerEpisode for Descent<'_> {
    fn act(&mut self, _: &mut ChaCha8Rng) -> GraspAction {
        if self.contact || self.descents >= self.script.max_descents {
            GraspAction::Grasp
        } else {
            self.descents += 1;
            GraspAction::Down
        }
    }

    fn observe(&mut self, _: GraspAction, observation: usize) {
        let probs = &self.script.observations.probs;
        let no_contact = ContactState::NoContact.number() - 1;
        let best = (0..probs.len()).max_by(|&a, &b| probs[a][observation].total_cmp(&probs[b][observation]));
        self.contact = best.is_some_and(|s| s != no_contact);
    }
}

impl GraspController for ScriptedDescent<'_> {
    fn name(&self) -> String {
        "scripted-descent".into()
    }

    fn start(&self) -> Box<dyn ControllerEpisode + '_> {
        Box::new(Descent {
            script: self,
            descents: 0,
            contact: false,
        })
    }
}

/// What one episode did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EpisodeResult {
    pub success: bool,
    /// Actions taken, Grasp included.
    pub steps: usize,
    /// Whether the episode ended with Grasp (else it ran out of steps or
    /// the simulation failed).
    pub grasped: bool,
    pub simulation_failed: bool,
    /// Largest contact force met on any finger or the palm (N).
    pub max_force: f64,
    pub force_stops: usize,
    /// Discounted sum of rewards.
    pub discounted_return: f64,
    pub belief_resets: u64,
}

/// A controller's results over the trial scenes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrialSummary {
    pub name: String,
    pub episodes: usize,
    pub successes: usize,
    pub success_rate: f64,
    /// Wilson score interval at 95%.
    pub ci95: (f64, f64),
    pub mean_steps: f64,
    /// Mean over episodes of the largest force met, and the largest overall.
    pub mean_max_force: f64,
    pub max_force: f64,
    pub mean_discounted_return: f64,
    pub simulation_failures: usize,
    /// Episodes cut at `max_steps` without a grasp.
    pub timeouts: usize,
    pub belief_resets: u64,
}

/// The Wilson score interval of `k` successes in `n` trials at 95%.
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

/// Everything a trial needs besides the controller.
pub struct TrialSetup<'a> {
    pub config: &'a GripperConfig,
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

    /// Runs one episode on trial scene `index`.
    pub fn episode(&self, controller: &dyn GraspController, index: u64) -> EpisodeResult {
        let mut result = EpisodeResult {
            success: false,
            steps: 0,
            grasped: false,
            simulation_failed: false,
            max_force: 0.0,
            force_stops: 0,
            discounted_return: 0.0,
            belief_resets: 0,
        };
        let config = self.config;
        let scene = draw_scene(config, self.scenes(), self.trials().seed, index);
        let hand = scene
            .as_ref()
            .ok()
            .map(|s| HandSim::new(config, s.shape.clone(), s.mu, Point2::origin()));
        let (Ok(scene), Some(Ok(mut hand))) = (scene.as_ref(), hand) else {
            result.simulation_failed = true;
            return result;
        };
        let mut rng = ChaCha8Rng::seed_from_u64(self.trials().seed ^ 0x7121_a15e);
        rng.set_stream(index);
        let mut episode = controller.start();
        let mut discount = 1.0;
        for _ in 0..self.trials().max_steps {
            let action = episode.act(&mut rng);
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
            if let Some(success) = outcome.grasp_success {
                result.grasped = true;
                result.success = success;
                break;
            }
            let theta = hand.right().equilibrium().theta;
            let observation = sample_observation(config, self.suite, outcome.label.state, theta, &mut rng);
            episode.observe(action, observation);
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

/// Sums episodes up.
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
    use crate::observation::ObservationModel;
    use crate::states::GraspState;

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
        let obs = SuiteObservations::new(&ObservationModel::build(&c), SensorSuite::JointAngles);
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
        };
        assert_eq!(setup.run(&controller, &|| {}), now);
        // The scripted descent moves down until a reading points to contact:
        // it takes more than one step and never exceeds the step limit.
        let script = ScriptedDescent {
            observations: &obs,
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
        let obs = SuiteObservations::new(&ObservationModel::build(&c), SensorSuite::JointAngles);
        let script = ScriptedDescent {
            observations: &obs,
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
