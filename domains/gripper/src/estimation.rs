//! Monte Carlo estimation of the grasp POMDP's transitions `Q(a)` and
//! rewards `R(s, a)` from simulated episodes (`docs/grasp-domain.md`, "The
//! paper model's estimate").
//!
//! Data-collection policy: every episode starts in a fresh scene with the
//! hand at rest and no contact, moves down a random number of times (0 to
//! `approach_steps`, uniformly), then acts at random, for at most
//! `episode_length` steps in all, with weights that depend on whether the right
//! finger touches (the simulator's true label, which the data policy may
//! see): without contact it favours moving down, since objects start below
//! the hand (`free_weights`) and grasps with probability
//! `grasp_probability_free`; in contact it explores every motion
//! (`contact_weights`) and grasps with probability
//! `grasp_probability_contact`. Grasp ends the episode. A uniform random
//! policy would spend nine steps in ten without contact and almost never
//! grasp with an object between the fingers.
//!
//! Every labelled configuration also yields a noisy joint reading (the true
//! angles plus Gaussian noise of `sigma`, binned on the grid and clamped),
//! from which the empirical `P(o|s)` is set beside the analytic model.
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
use rand::distr::weighted::WeightedIndex;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::actions::{ActionParams, perform};
use crate::config::GripperConfig;
use crate::error::{Error, MAX_FAILED_FRACTION, Result, in_section};
use crate::hand::HandSim;
use crate::scene::{HandPose, SceneParams, draw_scene};
use crate::sensors::sample_joint_cell;
use crate::states::{ContactState, GraspAction};

pub use crate::config::sections::EstimationParams;

/// Labels counted: the paper's fourteen states (labels 0 to 13, state
/// number minus one) and No Contact with the object between the fingers
/// ([`BETWEEN_FINGERS`]).
pub const LABELS: usize = 15;
/// The label (0-based, state 15) of No Contact with the object wholly
/// inside the resting hand's outline: its circumscribed disc inside the
/// grasp polygon J1L, J2L, tipL, tipR, J2R, J1R of the fingers at rest, at
/// the hand's current base.
pub const BETWEEN_FINGERS: usize = 14;
const NS: usize = LABELS;
const NA: usize = 7;

/// Counts from the simulation, over [`LABELS`] labels (or the paper's
/// fourteen, after [`Counts::merged`]); actions in the order of
/// [`GraspAction::ALL`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Counts {
    /// `n_a(s, s')` as `[a][s][s']`: motions from label `s` that ended in
    /// `s'` (Grasp, which ends the episode, has none).
    pub transitions: Vec<Vec<Vec<u64>>>,
    /// `[a][s]`: the sum of the rewards of the row's samples.
    pub reward_sum: Vec<Vec<f64>>,
    /// `[a][s]`: the number of samples of the row (actions taken from `s`
    /// that did not fail).
    pub samples: Vec<Vec<u64>>,
    /// Steps whose right finger touched more than one feature.
    pub multiple_contacts: u64,
    /// Steps whose simulation failed (the episode was cut there).
    pub failures: u64,
    /// Grasps that held.
    pub grasp_successes: u64,
    /// Grasps tried.
    pub grasps: u64,
    /// `[s]`: grasps that held, by the label they were tried from.
    #[serde(default)]
    pub held_by_state: Vec<u64>,
    /// `[s][cell]`: noisy joint readings per true label, one before every
    /// action that did not fail (empty until the first is counted).
    pub readings: Vec<Vec<u64>>,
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
            held_by_state: vec![0; NS],
            readings: Vec::new(),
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
        self.held_by_state.resize(NS, 0);
        for (mine, theirs) in self.held_by_state.iter_mut().zip(&other.held_by_state) {
            *mine += theirs;
        }
    }

    /// The counts of the paper's fourteen states: No Contact between the
    /// fingers merged into No Contact.
    pub fn merged(&self) -> Counts {
        let no_contact = ContactState::NoContact.number() - 1;
        let to = |s: usize| if s == BETWEEN_FINGERS { no_contact } else { s };
        let n = ContactState::ALL.len();
        let mut out = Counts {
            transitions: vec![vec![vec![0; n]; n]; NA],
            reward_sum: vec![vec![0.0; n]; NA],
            samples: vec![vec![0; n]; NA],
            held_by_state: vec![0; n],
            readings: Vec::new(),
            ..self.clone()
        };
        for a in 0..NA {
            for s in 0..self.samples[a].len() {
                for (s2, &k) in self.transitions[a][s].iter().enumerate() {
                    out.transitions[a][to(s)][to(s2)] += k;
                }
                out.reward_sum[a][to(s)] += self.reward_sum[a][s];
                out.samples[a][to(s)] += self.samples[a][s];
            }
        }
        for (s, &k) in self.held_by_state.iter().enumerate() {
            out.held_by_state[to(s)] += k;
        }
        if let Some(cells) = self.readings.first().map(Vec::len) {
            out.readings = vec![vec![0; cells]; n];
            for (s, row) in self.readings.iter().enumerate() {
                for (o, &k) in row.iter().enumerate() {
                    out.readings[to(s)][o] += k;
                }
            }
        }
        out
    }

    fn add_readings(&mut self, readings: &[(usize, usize)], cells: usize) {
        if self.readings.is_empty() {
            self.readings = vec![vec![0; cells]; NS];
        }
        for &(s, o) in readings {
            self.readings[s][o] += 1;
        }
    }
}

/// The estimate, with everything needed to reproduce it; written as RON by
/// `pomdp grasp estimate --out` (see `docs/file-formats.md`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraspEstimate {
    /// The scene distribution the episodes were drawn from.
    pub scene_distribution: SceneParams,
    /// The estimation settings, seed included.
    pub params: EstimationParams,
    /// The data-collection policy, in words.
    pub data_policy: String,
    /// Counts over the fifteen labels (see [`LABELS`]); [`Counts::merged`]
    /// gives the paper's fourteen.
    pub counts: Counts,
    /// The smoothed `Q(a)` over the paper's fourteen states, `[a][s][s']`;
    /// each row sums to 1.
    pub transitions: Vec<Vec<Vec<f64>>>,
    /// `R(s, a)` over the fourteen states, `[a][s]`: the mean reward, or the
    /// nominal one where a row has no sample.
    pub rewards: Vec<Vec<f64>>,
    /// `(action name, state number)` rows with fewer than `min_samples`
    /// samples.
    pub flagged_rows: Vec<(String, usize)>,
    /// The same over fifteen states, No Contact split by whether the
    /// object is between the fingers (state 15).
    pub split: SmoothedModel,
}

/// Smoothed transitions and mean rewards over some set of states.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SmoothedModel {
    /// The smoothed `Q(a)`, `[a][s][s']`; Grasp's rows lead to No Contact.
    pub transitions: Vec<Vec<Vec<f64>>>,
    /// `R(s, a)`, `[a][s]`: the mean reward, or the nominal one where a row
    /// has no sample.
    pub rewards: Vec<Vec<f64>>,
    /// `(action name, state number)` rows with fewer than `min_samples`
    /// samples.
    pub flagged_rows: Vec<(String, usize)>,
}

/// The empirical `P(o|s)` of the simulated readings against the analytic
/// model: `(state number, readings, total variation)` for each of the
/// fourteen states that has readings, in state order.
pub fn observation_validation(
    estimate: &GraspEstimate,
    model: &crate::observation::ObservationModel,
) -> Vec<(usize, u64, f64)> {
    let mut out = Vec::new();
    let counts = estimate.counts.merged();
    for (s, row) in counts.readings.iter().enumerate() {
        let n: u64 = row.iter().sum();
        if n == 0 || s >= model.probs.len() {
            continue;
        }
        let tv = 0.5
            * row
                .iter()
                .zip(&model.probs[s])
                .map(|(&k, &p)| (k as f64 / n as f64 - p).abs())
                .sum::<f64>();
        out.push((s + 1, n, tv));
    }
    out
}

/// What one scene's episode gave: its counts, its readings `(label,
/// cell)`, and the first failure's message, if any (a scene that could not
/// be set up has no samples).
struct SceneRecord {
    counts: Counts,
    readings: Vec<(usize, usize)>,
    failure: Option<String>,
}

/// The data policy's two samplers, built once from checked weights.
struct DataPolicy {
    free: WeightedIndex<f64>,
    contact: WeightedIndex<f64>,
}

impl DataPolicy {
    fn new(params: &EstimationParams) -> Result<Self> {
        let sampler = |field: &'static str, weights: [f64; 6]| {
            WeightedIndex::new(weights).map_err(|e| Error::InvalidSection {
                section: "estimation",
                field,
                message: e.to_string(),
            })
        };
        Ok(Self {
            free: sampler("free_weights", params.free_weights)?,
            contact: sampler("contact_weights", params.contact_weights)?,
        })
    }
}

fn one_scene(
    config: &GripperConfig,
    scenes: &SceneParams,
    actions: &ActionParams,
    params: &EstimationParams,
    policy: &DataPolicy,
    index: u64,
) -> SceneRecord {
    let mut record = SceneRecord {
        counts: Counts::zero(),
        readings: Vec::new(),
        failure: None,
    };
    let setup = draw_scene(config, scenes, params.seed, index).and_then(|scene| {
        let hand = HandSim::new(config, scene.shape.clone(), scene.mu, Point2::origin())?;
        Ok((scene, hand))
    });
    let (scene, mut hand) = match setup {
        Ok(setup) => setup,
        Err(e) => {
            record.counts.failures += 1;
            record.failure = Some(format!("scene {index}: {e}"));
            return record;
        }
    };
    let SceneRecord {
        counts,
        readings,
        failure,
    } = &mut record;
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed ^ 0x5eed);
    rng.set_stream(index);
    let (free, contact) = (&policy.free, &policy.contact);
    let approach = rng.random_range(0..=params.approach_steps);
    let label_of = |hand: &HandSim| {
        let state = hand.label().state;
        // The resting outline, not the deflected one: a finger pushed aside
        // by the object must not decide where the object is.
        let outline = HandPose::new(
            config,
            hand.base(),
            (config.phi1, config.phi2),
            (config.phi1, config.phi2),
        );
        let (_, radius) = scene.shape.bounding_circle();
        if state == ContactState::NoContact
            && outline.contains_disc(Point2::new(scene.centre.0, scene.centre.1), radius)
        {
            BETWEEN_FINGERS
        } else {
            state.number() - 1
        }
    };
    for step in 0..params.episode_length {
        let s = label_of(&hand);
        let reading = (s, sample_joint_cell(config, hand.right().equilibrium().theta, &mut rng));
        let touching = hand.label().state != ContactState::NoContact;
        let (grasp_probability, weights) = if touching {
            (params.grasp_probability_contact, contact)
        } else {
            (params.grasp_probability_free, free)
        };
        let action = if step < approach {
            GraspAction::Down
        } else if rng.random::<f64>() < grasp_probability {
            GraspAction::Grasp
        } else {
            GraspAction::ALL[rng.sample(weights)]
        };
        let a = GraspAction::ALL.iter().position(|&x| x == action).unwrap_or(0);
        match perform(&mut hand, action, actions, scene.centre) {
            Ok(outcome) => {
                readings.push(reading);
                let s2 = label_of(&hand);
                counts.reward_sum[a][s] += outcome.reward;
                counts.samples[a][s] += 1;
                if outcome.label.features > 1 {
                    counts.multiple_contacts += 1;
                }
                if let Some(success) = outcome.grasp_success {
                    counts.grasps += 1;
                    counts.grasp_successes += u64::from(success);
                    counts.held_by_state[s] += u64::from(success);
                    // Grasp's transition is fixed to the start distribution.
                    break;
                }
                counts.transitions[a][s][s2] += 1;
            }
            Err(e) => {
                counts.failures += 1;
                *failure = Some(format!("scene {index}, step {step}, {}: {e}", action.name()));
                break;
            }
        }
    }
    record
}

/// Scenes simulated in parallel at a time, their counts then summed in
/// scene order: this bounds the memory that per-scene counts hold.
const SCENE_CHUNK: u64 = 256;

/// Simulates `params.scenes` scenes, one episode each, and estimates `Q(a)`
/// and `R(s, a)` as the module describes. A seed gives the same estimate on
/// any number of threads. `progress` is called with the number of scenes
/// done (from any thread). A simulation failure cuts its episode and is
/// counted.
///
/// # Errors
///
/// [`Error::InvalidSection`] when `scenes`, `actions` or `params` are out
/// of the ranges that their `check` enforces (they are checked here, as
/// they need not come from the configuration), and
/// [`Error::FailedEstimate`] when more than [`MAX_FAILED_FRACTION`] of the
/// scenes failed before their first action, or of the simulated actions
/// failed: the message gives the first failure.
pub fn estimate(
    config: &GripperConfig,
    scenes: &SceneParams,
    actions: &ActionParams,
    params: &EstimationParams,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<GraspEstimate> {
    let scenes = &scenes.clone().check().map_err(in_section("scenes"))?;
    let actions = &actions.check().map_err(in_section("actions"))?;
    let params = &params.clone().check().map_err(in_section("estimation"))?;
    let policy = DataPolicy::new(params)?;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let mut counts = Counts::zero();
    let (mut unstarted, mut first_failure) = (0u64, None);
    let total = params.scenes as u64;
    for chunk in (0..total).step_by(SCENE_CHUNK as usize) {
        let records: Vec<SceneRecord> = (chunk..total.min(chunk + SCENE_CHUNK))
            .into_par_iter()
            .map(|i| {
                let r = one_scene(config, scenes, actions, params, &policy, i);
                progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1);
                r
            })
            .collect();
        for r in records {
            let samples: u64 = r.counts.samples.iter().flatten().sum();
            unstarted += u64::from(samples == 0 && r.failure.is_some());
            if first_failure.is_none() {
                first_failure = r.failure;
            }
            counts.add(&r.counts);
            counts.add_readings(&r.readings, config.num_observations());
        }
    }
    let samples: u64 = counts.samples.iter().flatten().sum();
    judge_failures(
        (unstarted, total),
        (counts.failures, samples.saturating_add(counts.failures)),
        first_failure.as_deref(),
    )?;
    Ok(finish(scenes.clone(), params.clone(), actions, counts))
}

/// The estimate's verdict on its failures: `(failed, attempted)` scenes
/// (failed before their first action) and simulated actions (a scene that
/// could not be set up counting as one failed action), and the first
/// failure's message. More than [`MAX_FAILED_FRACTION`] of either is
/// [`Error::FailedEstimate`].
fn judge_failures(scenes: (u64, u64), actions: (u64, u64), first: Option<&str>) -> Result<()> {
    for (what, (failed, attempted)) in [("scenes", scenes), ("simulated actions", actions)] {
        if failed as f64 > MAX_FAILED_FRACTION * attempted as f64 {
            return Err(Error::FailedEstimate {
                what,
                failed,
                attempted,
                reason: first.unwrap_or("none recorded").to_string(),
            });
        }
    }
    Ok(())
}

/// Smoothed transitions and mean rewards from counts over any number of
/// states; Grasp returns to No Contact.
fn smooth(counts: &Counts, params: &EstimationParams, actions: &ActionParams) -> SmoothedModel {
    let ns = counts.samples.first().map_or(0, Vec::len);
    let no_contact = ContactState::NoContact.number() - 1;
    let mut transitions = vec![vec![vec![0.0; ns]; ns]; NA];
    let mut rewards = vec![vec![0.0; ns]; NA];
    let mut flagged = Vec::new();
    for (a, action) in GraspAction::ALL.iter().enumerate() {
        for s in 0..ns {
            if *action == GraspAction::Grasp {
                transitions[a][s][no_contact] = 1.0;
            } else {
                let row = &counts.transitions[a][s];
                let total: u64 = row.iter().sum();
                for s2 in 0..ns {
                    transitions[a][s][s2] = (row[s2] as f64 + params.alpha) / (total as f64 + ns as f64 * params.alpha);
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
    SmoothedModel {
        transitions,
        rewards,
        flagged_rows: flagged,
    }
}

/// The estimate from counts over the fifteen labels: the smoothed
/// fourteen-state model (the counts merged) and the fifteen-state split
/// model, with the data policy described from `params`.
pub fn finish(scenes: SceneParams, params: EstimationParams, actions: &ActionParams, counts: Counts) -> GraspEstimate {
    let paper = smooth(&counts.merged(), &params, actions);
    let split = smooth(&counts, &params, actions);
    GraspEstimate {
        scene_distribution: scenes,
        data_policy: format!(
            "down a uniform number of times in 0..={}, then random motions with weights (right, left, up, down, trace-down, trace-up) {:?} without contact and {:?} in contact; Grasp with probability {} without contact and {} in contact; at most {} steps per scene",
            params.approach_steps,
            params.free_weights,
            params.contact_weights,
            params.grasp_probability_free,
            params.grasp_probability_contact,
            params.episode_length
        ),
        params,
        counts,
        transitions: paper.transitions,
        rewards: paper.rewards,
        flagged_rows: paper.flagged_rows,
        split,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small(scenes: usize, seed: u64) -> GraspEstimate {
        with_length(scenes, seed, 4)
    }

    fn with_length(scenes: usize, seed: u64, episode_length: usize) -> GraspEstimate {
        let c = GripperConfig::default_config().unwrap();
        let params = EstimationParams {
            scenes,
            episode_length,
            seed,
            ..EstimationParams::default()
        }
        .check()
        .unwrap();
        estimate(&c, &SceneParams::default(), &ActionParams::default(), &params, &|_| {}).unwrap()
    }

    #[test]
    fn more_than_half_failed_is_an_error_that_says_why() {
        // Half is still an estimate; one more is not.
        assert!(judge_failures((5, 10), (50, 100), Some("x")).is_ok());
        let e = judge_failures((6, 10), (0, 100), Some("scene 3: no scene")).unwrap_err();
        assert!(
            matches!(&e, Error::FailedEstimate { what: "scenes", failed: 6, attempted: 10, reason } if reason == "scene 3: no scene"),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            "the estimate is meaningless: 6 of 10 scenes failed (more than 50%); the first failure: scene 3: no scene"
        );
        let e = judge_failures((0, 10), (51, 100), None).unwrap_err();
        assert!(
            matches!(
                &e,
                Error::FailedEstimate {
                    what: "simulated actions",
                    failed: 51,
                    attempted: 100,
                    ..
                }
            ),
            "{e:?}"
        );
        // No scene at all attempted: nothing failed.
        assert!(judge_failures((0, 0), (0, 0), None).is_ok());
    }

    #[test]
    fn rows_are_stochastic_and_empty_rows_take_the_prior() {
        let e = small(6, 1);
        let merged = e.counts.merged();
        for (a, rows) in e.transitions.iter().enumerate() {
            for (s, row) in rows.iter().enumerate() {
                assert!(
                    (row.iter().sum::<f64>() - 1.0).abs() < 1e-12,
                    "action {a} state {}",
                    s + 1
                );
                if a < 6 && merged.transitions[a][s].iter().sum::<u64>() == 0 {
                    assert!(row.iter().all(|&p| (p - 1.0 / 14.0).abs() < 1e-15));
                }
            }
        }
        // Grasp returns to No Contact.
        assert!(e.transitions[6].iter().all(|r| r[13] == 1.0));
        // Every episode starts without contact, so No Contact has samples.
        let from_rest: u64 = (0..7).map(|a| merged.samples[a][13]).sum();
        assert!(from_rest >= 6);
        // Unvisited rows are flagged and take the nominal reward.
        assert!(!e.flagged_rows.is_empty());
        // A failed solve ends its episode and is counted; they are rare
        // (about one step in 200).
        assert!(e.counts.failures <= 1, "{} failures", e.counts.failures);
    }

    #[test]
    fn the_split_model_has_fifteen_states_and_merges_back_to_fourteen() {
        let e = with_length(40, 4, 14);
        assert_eq!(e.split.transitions.len(), 7);
        for rows in &e.split.transitions {
            assert_eq!(rows.len(), LABELS);
            assert!(
                rows.iter()
                    .all(|r| r.len() == LABELS && (r.iter().sum::<f64>() - 1.0).abs() < 1e-12)
            );
        }
        // Merging moves counts, never loses them.
        let m = e.counts.merged();
        let total = |c: &Counts| c.transitions.iter().flatten().flatten().sum::<u64>();
        assert_eq!(total(&m), total(&e.counts));
        assert_eq!(
            m.samples.iter().flatten().sum::<u64>(),
            e.counts.samples.iter().flatten().sum::<u64>()
        );
        // Objects do get between the fingers; every episode starts outside.
        let between: u64 = e.counts.samples.iter().map(|r| r[BETWEEN_FINGERS]).sum();
        assert!(between > 0);
        assert!(e.counts.transitions.iter().all(|rows| rows.len() == LABELS));
    }

    #[test]
    fn readings_are_counted_per_label_and_no_contact_matches_the_model() {
        let e = small(40, 2);
        let c = GripperConfig::default_config().unwrap();
        let model = crate::observation::ObservationModel::build(&c);
        let total: u64 = e.counts.readings.iter().flatten().sum();
        let steps: u64 = e.counts.samples.iter().flatten().sum();
        // One reading before every action taken.
        assert_eq!(total, steps);
        let v = observation_validation(&e, &model);
        // No Contact sits at the rest pose: its readings follow the model's
        // row up to sampling noise (about 0.5 sqrt(4 / n) over its four cells).
        let (_, n, tv) = v.iter().copied().find(|x| x.0 == 14).unwrap();
        assert!(n >= 40);
        assert!(tv < 0.05 + 2.0 / (n as f64).sqrt(), "TV {tv} with {n} readings");
    }

    /// Sample-weighted mean total variation between the motion rows of two
    /// estimates.
    fn row_distance(a: &GraspEstimate, b: &GraspEstimate) -> f64 {
        let (mut sum, mut weight) = (0.0, 0.0);
        let (ca, cb) = (a.counts.merged(), b.counts.merged());
        for act in 0..6 {
            for s in 0..a.transitions[act].len() {
                let w = (ca.samples[act][s] + cb.samples[act][s]) as f64;
                let tv: f64 = 0.5
                    * a.transitions[act][s]
                        .iter()
                        .zip(&b.transitions[act][s])
                        .map(|(x, y)| (x - y).abs())
                        .sum::<f64>();
                sum += w * tv;
                weight += w;
            }
        }
        sum / weight
    }

    #[test]
    fn two_independent_halves_agree_better_with_more_scenes() {
        let few = row_distance(&small(12, 10), &small(12, 11));
        let many = row_distance(&small(96, 12), &small(96, 13));
        // The sampling error of a row falls like 1 / sqrt(n): eight times the
        // scenes should cut the distance by about 2.8.
        assert!(many < 0.75 * few, "{few} with 12 scenes, {many} with 96");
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
