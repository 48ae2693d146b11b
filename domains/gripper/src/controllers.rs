//! The ways of choosing grasp actions that the trials compare: POMDP
//! policies acting on their belief, the hand-written rules a roboticist
//! would try first, and an oracle that reads the object's pose from the
//! simulator (the ceiling, reported and never tuned).
//!
//! Every controller but the oracle acts on what the sensors report
//! ([`Sensed`]): each finger's raw reading in its suite's space and whether
//! the last motion stopped short. The oracle alone reads the [`Truth`].

use pomdp_core::{Belief, BeliefUpdater, Policy, Pomdp};
use rand_chacha::ChaCha8Rng;

use crate::finger_readings::{HandObservation, ReadingClasses, class_of_state};
use crate::states::{ContactState, GraspAction};

/// What the sensors reported after an action.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sensed {
    /// The action just taken.
    pub action: GraspAction,
    /// The right finger's raw reading, an index in the suite's space (a
    /// joint-angle cell, a pad mask, or both).
    pub right: usize,
    /// The left finger's raw reading, read in its own mirrored convention.
    pub left: usize,
    /// Whether `Fmax` stopped the motion.
    pub stopped: bool,
}

/// The simulator's ground truth, which only the oracle may read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Truth {
    /// The object's centre in the hand frame (from the centreline and the
    /// resting-tip line, see [`crate::position_grid::HandFrame`]), in
    /// metres.
    pub relative: (f64, f64),
}

/// One episode of a controller: the state it keeps between actions (a
/// belief, a plan, odometry). The trials alternate [`act`] and [`observe`]
/// until the episode ends.
///
/// [`act`]: ControllerEpisode::act
/// [`observe`]: ControllerEpisode::observe
pub trait ControllerEpisode {
    /// The next action. `truth` is there for the oracle; every other
    /// controller ignores it.
    fn act(&mut self, truth: &Truth, rng: &mut ChaCha8Rng) -> GraspAction;
    /// What the sensors reported after the last action.
    fn observe(&mut self, sensed: &Sensed);
    /// Times the belief met an observation the model gives probability 0
    /// and restarted from the observation alone.
    fn belief_resets(&self) -> u64 {
        0
    }
    /// What the controller believes, for replays (the most likely state).
    fn describe(&self) -> Option<String> {
        None
    }
}

/// A way of choosing grasp actions; the trials run its episodes in
/// parallel, one per scene.
pub trait GraspController: Sync {
    /// The controller's row name in the results (`oracle`,
    /// `tactile-search`, a solver's name, ...).
    fn name(&self) -> String;
    /// A fresh episode, from the hand's start.
    fn start(&self) -> Box<dyn ControllerEpisode + '_>;
}

/// Turns what the sensors reported into an observation of a POMDP.
pub trait ObservationEncoder: Sync {
    /// The observation index of what the sensors reported.
    fn encode(&self, sensed: &Sensed) -> usize;
}

/// The paper's model sees the right finger's reading alone.
pub struct RightFingerReading;

impl ObservationEncoder for RightFingerReading {
    fn encode(&self, sensed: &Sensed) -> usize {
        sensed.right
    }
}

/// The position model sees both fingers' classes and the stop.
impl ObservationEncoder for ReadingClasses {
    fn encode(&self, sensed: &Sensed) -> usize {
        HandObservation {
            right: self.class(sensed.right),
            left: self.class(sensed.left),
            stopped: sensed.stopped,
        }
        .index()
    }
}

/// A POMDP policy acting on the belief, updated by `p' = p Q(a) B(o) / N`
/// from the model's start belief. An observation that the model rules out
/// restarts the belief from that observation's likelihood alone (counted
/// in [`ControllerEpisode::belief_resets`]).
pub struct BeliefController<'a> {
    /// The row name in the results.
    pub name: String,
    /// The POMDP whose belief the policy acts on.
    pub model: &'a Pomdp,
    /// The solved policy.
    pub policy: &'a dyn Policy,
    /// How the sensors' reports become the model's observations.
    pub encoder: &'a dyn ObservationEncoder,
}

struct BeliefEpisode<'a> {
    controller: &'a BeliefController<'a>,
    updater: BeliefUpdater<'a>,
    belief: Belief,
    resets: u64,
}

impl ControllerEpisode for BeliefEpisode<'_> {
    fn act(&mut self, _: &Truth, rng: &mut ChaCha8Rng) -> GraspAction {
        let a = self.controller.policy.action(&self.belief, rng);
        GraspAction::ALL.get(a).copied().unwrap_or(GraspAction::Grasp)
    }

    fn observe(&mut self, sensed: &Sensed) {
        let a = GraspAction::ALL.iter().position(|&x| x == sensed.action).unwrap_or(0);
        let observation = self.controller.encoder.encode(sensed);
        match self.updater.update(&self.belief, a, observation) {
            Ok(post) => self.belief = post.belief,
            Err(_) => {
                // The model rules this observation out after this action
                // from this belief: start again from what it says alone.
                self.resets += 1;
                let model = self.controller.model;
                if observation < model.num_observations() {
                    let likelihood = model.observation(a).column(observation);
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
    }

    fn belief_resets(&self) -> u64 {
        self.resets
    }

    fn describe(&self) -> Option<String> {
        let s = self.belief.most_likely();
        Some(format!(
            "{} ({:.2})",
            self.controller.model.states().name(s),
            self.belief.get(s)
        ))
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

/// Baseline: Grasp at once, from the start pose (row `grasp-immediately`).
pub struct GraspImmediately;

struct Immediate;

impl ControllerEpisode for Immediate {
    fn act(&mut self, _: &Truth, _: &mut ChaCha8Rng) -> GraspAction {
        GraspAction::Grasp
    }

    fn observe(&mut self, _: &Sensed) {}
}

impl GraspController for GraspImmediately {
    fn name(&self) -> String {
        "grasp-immediately".into()
    }

    fn start(&self) -> Box<dyn ControllerEpisode + '_> {
        Box::new(Immediate)
    }
}

/// Baseline: move down until the right finger's reading points to contact
/// (its most likely state is not No Contact), then grasp; after
/// `max_descents` moves without contact, grasp anyway.
pub struct ScriptedDescent<'a> {
    /// The reading classes that give the right finger's most likely state.
    pub classes: &'a ReadingClasses,
    /// Most moves down before grasping anyway (the pipeline uses the trials'
    /// `max_steps` minus one).
    pub max_descents: usize,
}

struct Descent<'a> {
    script: &'a ScriptedDescent<'a>,
    descents: usize,
    contact: bool,
}

impl ControllerEpisode for Descent<'_> {
    fn act(&mut self, _: &Truth, _: &mut ChaCha8Rng) -> GraspAction {
        if self.contact || self.descents >= self.script.max_descents {
            GraspAction::Grasp
        } else {
            self.descents += 1;
            GraspAction::Down
        }
    }

    fn observe(&mut self, sensed: &Sensed) {
        self.contact = self.script.classes.state(sensed.right) != ContactState::NoContact;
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

/// A tactile search rule on the most likely contact state of each finger:
///
/// - no contact: move down; once the hand is `grasp_depth` steps below its
///   start, or a descent is stopped short, grasp;
/// - an outside contact (link 1 or 2, or the J2 corner, on the outside):
///   the object is beyond that finger, so lift `lift` steps, move
///   `over` steps toward that side, and come down again;
/// - a fingertip contact: the same, one step over;
/// - an inside contact: the object is between the fingers, next to that
///   finger: move one step toward it (centring the hand), then grasp.
pub struct TactileSearch<'a> {
    /// The reading classes that give each finger's most likely state.
    pub classes: &'a ReadingClasses,
    /// Motion steps below the start, by odometry (downs minus ups, a
    /// stopped descent not counted), at which a hand without contact grasps
    /// (11 in the pipeline's default).
    pub grasp_depth: i32,
    /// Steps up after an outside or fingertip contact (2 in the pipeline).
    pub lift: usize,
    /// Steps toward the touched side after an outside contact (4 in the
    /// pipeline).
    pub over: usize,
}

struct Search<'a> {
    rule: &'a TactileSearch<'a>,
    /// Motions queued by the last decision.
    plan: Vec<GraspAction>,
    /// Steps below the start (odometry).
    depth: i32,
    last: Option<Sensed>,
}

impl Search<'_> {
    fn decide(&self) -> Vec<GraspAction> {
        use GraspAction::*;
        let Some(sensed) = self.last else {
            return vec![Down];
        };
        let class = |reading: usize| class_of_state(self.rule.classes.state(reading));
        let (right, left) = (class(sensed.right), class(sensed.left));
        let lift_over = |side: GraspAction, over: usize| {
            let mut plan = vec![Up; self.rule.lift];
            plan.extend(std::iter::repeat_n(side, over));
            plan
        };
        // Classes: 0 rest, 1-2 inside, 3 tip, 4-5 outside.
        match (right, left) {
            (1 | 2, _) => vec![Right, Grasp],
            (_, 1 | 2) => vec![Left, Grasp],
            (4 | 5, _) => lift_over(Right, self.rule.over),
            (_, 4 | 5) => lift_over(Left, self.rule.over),
            (3, _) => lift_over(Right, 1),
            (_, 3) => lift_over(Left, 1),
            _ if sensed.action == Down && sensed.stopped => vec![Grasp],
            _ if self.depth >= self.rule.grasp_depth => vec![Grasp],
            _ => vec![Down],
        }
    }
}

impl ControllerEpisode for Search<'_> {
    fn act(&mut self, _: &Truth, _: &mut ChaCha8Rng) -> GraspAction {
        if self.plan.is_empty() {
            self.plan = self.decide();
            self.plan.reverse();
        }
        let action = self.plan.pop().unwrap_or(GraspAction::Grasp);
        match action {
            GraspAction::Down => self.depth += 1,
            GraspAction::Up => self.depth -= 1,
            _ => {}
        }
        action
    }

    fn observe(&mut self, sensed: &Sensed) {
        if sensed.stopped && sensed.action == GraspAction::Down {
            // A stopped descent did not reach its depth.
            self.depth -= 1;
        }
        self.last = Some(*sensed);
    }
}

impl GraspController for TactileSearch<'_> {
    fn name(&self) -> String {
        "tactile-search".into()
    }

    fn start(&self) -> Box<dyn ControllerEpisode + '_> {
        Box::new(Search {
            rule: self,
            plan: Vec::new(),
            depth: 0,
            last: None,
        })
    }
}

/// The ceiling: reads the object's centre from the simulator, centres the
/// hand over it in motion steps (to within half a step), descends until
/// the centre is `grasp_height` above the resting-tip line (or a descent
/// stops short), and grasps.
pub struct Oracle {
    /// The motion step, in metres: the hand is centred once the object lies
    /// within half of it of the centreline.
    pub step: f64,
    /// Height of the object's centre above the resting-tip line at which
    /// the oracle grasps, in metres (30 mm in the pipeline).
    pub grasp_height: f64,
}

struct OracleEpisode<'a> {
    oracle: &'a Oracle,
    blocked: bool,
}

impl ControllerEpisode for OracleEpisode<'_> {
    fn act(&mut self, truth: &Truth, _: &mut ChaCha8Rng) -> GraspAction {
        let (x, y) = truth.relative;
        let half = 0.5 * self.oracle.step;
        if self.blocked {
            GraspAction::Grasp
        } else if x > half {
            GraspAction::Right
        } else if x < -half {
            GraspAction::Left
        } else if y < self.oracle.grasp_height {
            GraspAction::Down
        } else {
            GraspAction::Grasp
        }
    }

    fn observe(&mut self, sensed: &Sensed) {
        self.blocked = sensed.stopped && sensed.action == GraspAction::Down;
    }
}

impl GraspController for Oracle {
    fn name(&self) -> String {
        "oracle".into()
    }

    fn start(&self) -> Box<dyn ControllerEpisode + '_> {
        Box::new(OracleEpisode {
            oracle: self,
            blocked: false,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::GripperConfig;
    use crate::finger_readings::CLASSES;
    use crate::geometry::Shape;
    use crate::observation::ObservationModel;
    use crate::position_grid::HandFrame;
    use crate::scene::Scene;
    use crate::sensors::SensorSuite;
    use crate::trials::TrialSetup;
    use rand::SeedableRng;

    fn config() -> GripperConfig {
        let mut p = crate::GripperParams::default_params();
        p.palm_width = 0.190;
        p.check().unwrap()
    }

    #[test]
    fn the_oracle_centres_descends_and_holds_a_disc_off_to_one_side() {
        let c = config();
        // A 20-mm disc 25 mm right of the centreline, its top 10 mm below
        // the resting tips: under the right finger's distal link.
        let frame = HandFrame::of(&c);
        let centre = frame.absolute(nalgebra::Point2::origin(), (0.025, -0.020));
        let scene = Scene {
            shape: Shape::Circle { centre, radius: 0.010 },
            mu: 0.5,
            centre,
        };
        let setup = TrialSetup {
            config: &c,
            suite: SensorSuite::JointAngles,
        };
        let oracle = Oracle {
            step: c.params.actions.step,
            grasp_height: 0.030,
        };
        let mut frames = Vec::new();
        let r = setup.episode_on(&oracle, &scene, 0, Some(&mut frames));
        assert!(r.success, "{r:?}");
        // Five steps right centre it (25 mm), ten down lift it 50 mm
        // from 20 mm below the tip line to 30 mm above, then Grasp.
        let actions: Vec<GraspAction> = frames.iter().filter_map(|f| f.action).collect();
        assert_eq!(
            actions.iter().filter(|&&a| a == GraspAction::Right).count(),
            5,
            "{actions:?}"
        );
        assert_eq!(
            actions.iter().filter(|&&a| a == GraspAction::Down).count(),
            10,
            "{actions:?}"
        );
        assert_eq!(actions.last(), Some(&GraspAction::Grasp));
    }

    /// A reading whose most likely state is `state`.
    fn reading_of(classes: &ReadingClasses, state: ContactState) -> usize {
        (0..classes.class_of.len())
            .find(|&o| classes.state(o) == state)
            .unwrap()
    }

    /// The pipeline's tactile rule on the default configuration.
    fn rule(classes: &ReadingClasses) -> TactileSearch<'_> {
        TactileSearch {
            classes,
            grasp_depth: 11,
            lift: 2,
            over: 4,
        }
    }

    #[test]
    fn the_tactile_rule_lifts_moves_toward_a_touched_outside_and_comes_down() {
        let c = config();
        let classes = ReadingClasses::new(&ObservationModel::build(&c), SensorSuite::JointAngles);
        let rule = rule(&classes);
        let out = reading_of(&classes, ContactState::Link2OutRoll);
        assert_eq!(CLASSES[classes.class(out)], "out2");
        let rest = reading_of(&classes, ContactState::NoContact);
        let truth = Truth { relative: (0.0, 0.0) };
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        for (right, left, side) in [(out, rest, GraspAction::Right), (rest, out, GraspAction::Left)] {
            let mut e = rule.start();
            assert_eq!(e.act(&truth, &mut rng), GraspAction::Down);
            e.observe(&Sensed {
                action: GraspAction::Down,
                right,
                left,
                stopped: false,
            });
            let plan: Vec<GraspAction> = (0..7)
                .map(|_| {
                    let a = e.act(&truth, &mut rng);
                    e.observe(&Sensed {
                        action: a,
                        right: rest,
                        left: rest,
                        stopped: false,
                    });
                    a
                })
                .collect();
            use GraspAction::*;
            assert_eq!(
                plan,
                [Up, Up, side, side, side, side, Down],
                "outside contact on the {side:?} side"
            );
        }
    }

    #[test]
    fn the_tactile_rule_centres_on_an_inside_contact_and_grasps() {
        let c = config();
        let classes = ReadingClasses::new(&ObservationModel::build(&c), SensorSuite::JointAngles);
        let rule = rule(&classes);
        let inside = reading_of(&classes, ContactState::Link2InRoll);
        let rest = reading_of(&classes, ContactState::NoContact);
        let truth = Truth { relative: (0.0, 0.0) };
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut e = rule.start();
        e.act(&truth, &mut rng);
        e.observe(&Sensed {
            action: GraspAction::Down,
            right: rest,
            left: inside,
            stopped: false,
        });
        assert_eq!(e.act(&truth, &mut rng), GraspAction::Left);
        assert_eq!(e.act(&truth, &mut rng), GraspAction::Grasp);
    }
}
