//! Both fingers and the palm against one object: base motions that stop at
//! `Fmax`, and the Grasp closure with its success test
//! (`docs/grasp-domain.md`, "The simulator").
//!
//! The left finger is simulated as a right finger in the mirror image of the
//! scene (mirrored in the hand's starting centreline), so one equilibrium
//! solver serves both.
//!
//! Positions are in the scene frame: the axes of the palm frame of
//! `gripper-model.md` (`x` right, `y` up), its origin fixed where the scene
//! puts it, usually at the right J1 of the hand's start; the hand only
//! translates in it.
//!
//! The palm (the segment between the two J1s) is not simulated as a
//! contact: it does not push the fingers, but its penalty force (its
//! penetration times the contact stiffness) counts toward the `Fmax` stop.
//!
//! ```
//! use nalgebra::{Point2, Vector2};
//! use pomdp_gripper::{GripperConfig, geometry::Shape, hand::HandSim};
//!
//! let config = GripperConfig::default_config()?;
//! let far = Shape::Circle { centre: (0.5, -0.5), radius: 0.01 };
//! let mut hand = HandSim::new(&config, far, 0.5, Point2::origin())?;
//! // 5 mm down in free space: no force, the whole way.
//! let outcome = hand.move_base(Vector2::new(0.0, -0.005))?;
//! assert!(!outcome.stopped_by_force && (outcome.travelled - 0.005).abs() < 1e-12);
//! assert!((hand.base() - Point2::new(0.0, -0.005)).norm() < 1e-15);
//! # Ok::<(), pomdp_gripper::Error>(())
//! ```

use nalgebra::{Point2, Vector2};

use crate::config::GripperConfig;
use crate::error::Result;
use crate::geometry::{PreparedShape, Shape};
use crate::scene::HandPose;
use crate::sim::{FingerSim, Label, increments};

/// The whole hand (palm and both fingers) in a scene with one fixed
/// object: the base's position and each finger's simulated equilibrium.
#[derive(Debug, Clone)]
pub struct HandSim {
    config: GripperConfig,
    /// The object, prepared for the palm's contact search.
    shape: PreparedShape,
    right: FingerSim,
    /// The left finger, in the mirrored scene.
    left: FingerSim,
    base: Point2<f64>,
    /// The mirror line `x = axis` of the left finger's scene.
    axis: f64,
}

/// How far above `Fmax` a stopped motion or a grasp may leave a contact
/// force, as a fraction of `Fmax` (see [`HandSim::move_until`]): 0.1, so at
/// most 2.2 N with the default `Fmax` of 2 N.
pub const FORCE_MARGIN: f64 = 0.1;

/// Halvings of an increment, at most, while looking for where the force
/// crosses `Fmax`: down to 0.25 mm / 1024, 0.24 um, where a contact as
/// stiff as the penalty spring (1e4 N/m) changes its force by 2.4 mN.
pub const FORCE_BISECTIONS: u32 = 10;

/// How a base motion ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionOutcome {
    /// Base travel actually made (m).
    pub travelled: f64,
    /// True when the motion stopped early because a contact force exceeded
    /// `Fmax` (the object would be pushed away).
    pub stopped_by_force: bool,
    /// Largest contact force met (N), as [`HandSim::max_force`] measures
    /// it: at the start and after every increment kept.
    pub max_force: f64,
}

fn mirror_shape(shape: &Shape, axis: f64) -> Shape {
    let m = |(x, y): (f64, f64)| (2.0 * axis - x, y);
    match shape {
        Shape::Circle { centre, radius } => Shape::Circle {
            centre: m(*centre),
            radius: *radius,
        },
        // Mirroring reverses the orientation; reversing the order keeps the
        // vertices counter-clockwise.
        Shape::Polygon {
            vertices,
            corner_radius,
        } => Shape::Polygon {
            vertices: vertices.iter().rev().map(|&v| m(v)).collect(),
            corner_radius: *corner_radius,
        },
    }
}

impl HandSim {
    /// The hand with the right J1 at `base` (scene frame, m) and the fingers
    /// at rest, settled against the object, whose friction coefficient
    /// with the fingers is `mu`. The left finger's mirror line is the
    /// centreline at this base, `x = base.x - palm_width / 2`.
    ///
    /// # Errors
    ///
    /// [`crate::Error::InvalidConfig`] for a bad shape ([`Shape::check`]),
    /// [`crate::Error::Simulation`] when a finger's first equilibrium solve
    /// fails.
    pub fn new(config: &GripperConfig, shape: Shape, mu: f64, base: Point2<f64>) -> Result<Self> {
        let shape = shape.check()?;
        let axis = base.x - config.params.palm_width / 2.0;
        let right = FingerSim::new(config, shape.clone(), mu, base)?;
        let left = FingerSim::new(config, mirror_shape(&shape, axis), mu, base)?;
        Ok(Self {
            config: config.clone(),
            shape: shape.prepare(),
            right,
            left,
            base,
            axis,
        })
    }

    /// Where the right finger's J1 is now (scene frame, m).
    pub fn base(&self) -> Point2<f64> {
        self.base
    }

    /// The right finger's contact state, feature count and normal force
    /// (see [`crate::sim::classify`]).
    pub fn label(&self) -> Label {
        self.right.label()
    }

    /// The right finger's simulation.
    pub fn right(&self) -> &FingerSim {
        &self.right
    }

    /// The left finger's simulation, in the mirrored scene: its angles are
    /// its own (positive in flexion), its positions and forces those of the
    /// mirror image (see [`HandSim::mirror_axis`]).
    pub fn left(&self) -> &FingerSim {
        &self.left
    }

    /// Both fingers' joint positions in the scene (scene frame, m).
    pub fn pose(&self) -> HandPose {
        HandPose::new(
            &self.config,
            self.base,
            self.right.equilibrium().theta,
            self.left.equilibrium().theta,
        )
    }

    /// The largest contact force (N): the larger of each finger's total
    /// contact force and the palm's penalty force (its penetration times
    /// the contact stiffness).
    pub fn max_force(&self) -> f64 {
        let finger = |f: &FingerSim| f.equilibrium().total_force().norm();
        let pose = self.pose();
        let palm = palm_penetration(&self.shape, pose.left.j1, pose.right.j1)
            * crate::equilibrium::ContactModel::default().stiffness;
        finger(&self.right).max(finger(&self.left)).max(palm)
    }

    /// Moves the base by `delta` (m) in increments of at most
    /// [`crate::sim::MAX_INCREMENT`], stopping early once a contact force exceeds `Fmax`
    /// (see [`HandSim::move_until`]).
    ///
    /// # Errors
    ///
    /// [`crate::Error::Simulation`] when an increment's equilibrium solve
    /// fails even subdivided ([`FingerSim::step`]).
    pub fn move_base(&mut self, delta: Vector2<f64>) -> Result<MotionOutcome> {
        self.move_until(delta, |_, _| false)
    }

    /// Like [`HandSim::move_base`], and also stops once `done(self,
    /// travelled)` holds after an increment (`travelled` in metres so far).
    ///
    /// A motion that starts at or below `Fmax` ends with every contact force
    /// at most `Fmax (1 + FORCE_MARGIN)`: an increment that would press
    /// beyond that is undone and retried in halves, down to
    /// `MAX_INCREMENT / 2^FORCE_BISECTIONS`, so the motion stops close to
    /// where the force crosses `Fmax`. Without this a stop overshot by up to
    /// one increment against a stiff contact (a palm, a finger pushed along
    /// its base link or against a joint stop: 2.5 N per 0.25 mm), and a
    /// solve warm-started a whole increment away could jump to a deep,
    /// spurious equilibrium (up to 55 N) that smaller steps do not reach.
    /// Where the force jumps even over the smallest piece (a snap-through),
    /// the motion stops before the jump. A motion that starts above `Fmax`
    /// (at most the margin, after a stop) undoes an increment that pushes
    /// harder, so that repeated motions into a blocked direction cannot
    /// ratchet the force up.
    ///
    /// # Errors
    ///
    /// [`crate::Error::Simulation`] when `delta` is not finite or longer
    /// than [`crate::sim::MAX_MOTION`], or when an increment's equilibrium
    /// solve fails even subdivided ([`FingerSim::step`]); the hand is then
    /// left after the last increment that succeeded, both fingers and the
    /// base together.
    pub fn move_until(
        &mut self,
        delta: Vector2<f64>,
        mut done: impl FnMut(&HandSim, f64) -> bool,
    ) -> Result<MotionOutcome> {
        let steps = increments(delta)?;
        let step = delta / steps as f64;
        let mut outcome = MotionOutcome {
            travelled: 0.0,
            stopped_by_force: false,
            max_force: self.max_force(),
        };
        let f_max = self.config.params.f_max;
        let limit = f_max * (1.0 + FORCE_MARGIN);
        let smallest = 0.5f64.powi(FORCE_BISECTIONS as i32);
        'motion: for _ in 0..steps {
            let before = self.max_force();
            if before > f_max {
                let saved = self.save();
                self.advance(step)?;
                outcome.travelled += step.norm();
                let force = self.max_force();
                if force > f_max {
                    outcome.stopped_by_force = true;
                    if force > before {
                        self.restore(saved);
                        outcome.travelled -= step.norm();
                    } else {
                        outcome.max_force = outcome.max_force.max(force);
                    }
                    break;
                }
                outcome.max_force = outcome.max_force.max(force);
                if done(self, outcome.travelled) {
                    break;
                }
                continue;
            }
            // The fraction of this increment still to go, and the piece of
            // it to try next. Both stay dyadic, so they sum exactly.
            let (mut to_go, mut piece) = (1.0f64, 1.0f64);
            while to_go > 0.0 {
                let h = piece.min(to_go);
                let saved = self.save();
                self.advance(step * h)?;
                let force = self.max_force();
                if force > limit {
                    self.restore(saved);
                    if h <= smallest {
                        outcome.stopped_by_force = true;
                        break 'motion;
                    }
                    piece = h / 2.0;
                    continue;
                }
                outcome.travelled += (step * h).norm();
                outcome.max_force = outcome.max_force.max(force);
                to_go -= h;
                piece = to_go;
                if force > f_max {
                    outcome.stopped_by_force = true;
                    break 'motion;
                }
                if done(self, outcome.travelled) {
                    break 'motion;
                }
            }
        }
        Ok(outcome)
    }

    /// Both fingers and the base, to undo a trial increment.
    fn save(&self) -> (FingerSim, FingerSim, Point2<f64>) {
        (self.right.clone(), self.left.clone(), self.base)
    }

    fn restore(&mut self, (right, left, base): (FingerSim, FingerSim, Point2<f64>)) {
        self.right = right;
        self.left = left;
        self.base = base;
    }

    /// Moves the base by one increment (the left finger in its mirrored
    /// scene). When either finger fails, both are left as they were, so the
    /// hand stays whole.
    fn advance(&mut self, step: Vector2<f64>) -> Result<()> {
        let right = self.right.snapshot();
        self.right.step(step)?;
        if let Err(e) = self.left.step(Vector2::new(-step.x, step.y)) {
            self.right.restore(right);
            return Err(e);
        }
        self.base += step;
        Ok(())
    }

    /// Closes the hand: each finger's J1 rest angle rises in steps of
    /// 0.1 deg (the base joint leads, as in a tendon-driven underactuated
    /// finger; J2 keeps its preshape and its compliance) until the finger
    /// touches the object or J1 reaches the top of its range, then tests
    /// success: the object's centre inside the polygon J1L, J2L, tipL,
    /// tipR, J2R, J1R with a contact on each finger.
    ///
    /// A step that would press beyond `Fmax (1 + FORCE_MARGIN)` is undone
    /// and retried in halves, as in [`HandSim::move_until`], so that a
    /// grasp ends with every finger force within that bound. A finger whose
    /// force jumps even over the smallest step stops just before the jump;
    /// it is that close to touching, and counts as touching.
    ///
    /// `object_centre` is in the scene frame (m). The fingers stay closed
    /// afterwards.
    ///
    /// # Errors
    ///
    /// [`crate::Error::Simulation`] when an equilibrium solve fails.
    pub fn grasp(&mut self, object_centre: (f64, f64)) -> Result<bool> {
        let limit = self.config.theta1_range.1;
        let f_max = self.config.params.f_max * (1.0 + FORCE_MARGIN);
        // 0.1 deg at the fingertip's reach of 0.12 m is 0.2 mm: the first
        // touch presses about 2 N into the penalty spring at most.
        let step = 0.1f64.to_radians();
        let smallest = step * 0.5f64.powi(FORCE_BISECTIONS as i32);
        let mut blocked = [false; 2];
        for (k, finger) in [&mut self.right, &mut self.left].into_iter().enumerate() {
            let mut piece = step;
            while finger.equilibrium().contacts.is_empty() && finger.rest().0 < limit {
                let (phi1, phi2) = finger.rest();
                let saved = finger.clone();
                finger.set_rest((phi1 + piece).min(limit), phi2)?;
                if finger.equilibrium().total_force().norm() > f_max {
                    *finger = saved;
                    if piece <= smallest {
                        blocked[k] = true;
                        break;
                    }
                    piece /= 2.0;
                }
            }
        }
        let touches = |f: &FingerSim, blocked: bool| blocked || !f.equilibrium().contacts.is_empty();
        let touching = touches(&self.right, blocked[0]) && touches(&self.left, blocked[1]);
        let centre = Point2::new(object_centre.0, object_centre.1);
        Ok(touching && self.pose().encloses(centre))
    }

    /// The mirror line `x = axis` (scene frame, m) of the left finger's
    /// scene: the hand's centreline where the hand started. A point `(x, y)`
    /// of the left finger's simulation is `(2 axis - x, y)` in the scene
    /// (for tests and figures).
    pub fn mirror_axis(&self) -> f64 {
        self.axis
    }
}

/// How deep the palm segment reaches into the object (0 when clear).
fn palm_penetration(shape: &PreparedShape, a: Point2<f64>, b: Point2<f64>) -> f64 {
    (-shape.segment_distance(a, b).0).max(0.0)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::config::GripperParams;

    fn config() -> GripperConfig {
        GripperConfig::default_config().unwrap()
    }

    #[test]
    fn grasping_an_object_between_the_fingers_succeeds_and_nothing_fails() {
        let c = config();
        let w = c.params.palm_width;
        // A disc on the centreline, 40 mm below the palm: between the
        // fingers, above their resting tips.
        let centre = (-w / 2.0, -0.040);
        let disc = Shape::Circle { centre, radius: 0.006 };
        let mut hand = HandSim::new(&c, disc, 0.5, Point2::origin()).unwrap();
        assert_eq!(hand.label().state, crate::states::ContactState::NoContact);
        assert!(hand.grasp(centre).unwrap());
        // Far away: the fingers close on nothing.
        let far_centre = (0.3, -0.3);
        let far = Shape::Circle {
            centre: far_centre,
            radius: 0.01,
        };
        let mut hand = HandSim::new(&c, far, 0.5, Point2::origin()).unwrap();
        assert!(!hand.grasp(far_centre).unwrap());
    }

    /// A wide block 1 mm below the resting tips.
    pub(crate) fn block_below_the_tips(c: &GripperConfig) -> Shape {
        let rest = HandPose::new(c, Point2::origin(), (c.phi1, c.phi2), (c.phi1, c.phi2));
        let top = rest.right.tip.y - 0.001;
        Shape::Polygon {
            vertices: vec![(-0.3, top - 0.1), (0.3, top - 0.1), (0.3, top), (-0.3, top)],
            corner_radius: 0.0,
        }
    }

    #[test]
    fn a_failed_increment_leaves_both_fingers_and_the_base_together() {
        let c = config();
        let block = block_below_the_tips(&c);
        let mut hand = HandSim::new(&c, block, 0.5, Point2::origin()).unwrap();
        // Both tips press on the block.
        hand.move_base(Vector2::new(0.0, -0.002)).unwrap();
        assert!(!hand.right().equilibrium().contacts.is_empty());
        assert!(!hand.left().equilibrium().contacts.is_empty());
        let before = (hand.base(), hand.right().clone(), hand.left().equilibrium().clone());
        // Only the left finger's solves fail: the right one's increment
        // succeeds first and must be undone.
        hand.left.set_contact_stiffness(f64::NAN);
        let e = hand.move_base(Vector2::new(0.001, 0.0)).unwrap_err();
        assert!(matches!(e, crate::Error::Simulation(_)), "{e}");
        assert_eq!(hand.base(), before.0);
        assert_eq!(hand.right().base(), before.1.base());
        assert_eq!(hand.right().equilibrium(), before.1.equilibrium());
        assert_eq!(hand.left().equilibrium(), &before.2);
        assert_eq!(hand.right().base(), hand.base());
    }

    #[test]
    fn pressing_down_stops_once_the_force_exceeds_fmax() {
        let c = config();
        let block = block_below_the_tips(&c);
        let mut hand = HandSim::new(&c, block, 0.5, Point2::origin()).unwrap();
        let outcome = hand.move_base(Vector2::new(0.0, -0.030)).unwrap();
        assert!(outcome.stopped_by_force, "{outcome:?}");
        assert!(outcome.travelled < 0.030 && outcome.travelled > 0.001, "{outcome:?}");
        assert!(outcome.max_force > c.params.f_max);
        // Pushing on into the blocked direction moves nothing and cannot
        // ratchet the force up.
        let stopped_at = hand.max_force();
        for _ in 0..3 {
            let again = hand.move_base(Vector2::new(0.0, -0.005)).unwrap();
            assert!(again.stopped_by_force && again.travelled == 0.0, "{again:?}");
        }
        assert!((hand.max_force() - stopped_at).abs() < 1e-9);
        // Both tips touch the block, symmetric about the centreline.
        let (r, l) = (hand.right().equilibrium().theta, hand.left().equilibrium().theta);
        assert!((r.0 - l.0).abs() < 1e-6 && (r.1 - l.1).abs() < 1e-6, "{r:?} vs {l:?}");
    }

    /// The bound of [`HandSim::move_until`]: a stopped motion ends with
    /// the force past `Fmax` by at most the margin, during the motion and
    /// after it.
    fn assert_stops_within_the_margin(c: &GripperConfig, hand: &mut HandSim, delta: Vector2<f64>) {
        let f_max = c.params.f_max;
        let outcome = hand.move_base(delta).unwrap();
        assert!(outcome.stopped_by_force && outcome.travelled > 0.0, "{outcome:?}");
        let bound = f_max * (1.0 + FORCE_MARGIN);
        assert!(outcome.max_force > f_max && outcome.max_force <= bound, "{outcome:?}");
        let left = hand.max_force();
        assert!(left > f_max && left <= bound, "{left}");
    }

    #[test]
    fn stopped_motions_end_within_the_force_margin() {
        let c = config();
        // Both tips pressing down on a wide block.
        let block = block_below_the_tips(&c);
        let mut hand = HandSim::new(&c, block, 0.5, Point2::origin()).unwrap();
        assert_stops_within_the_margin(&c, &mut hand, Vector2::new(0.0, -0.030));
        // Sideways into a disc beside the right finger's base link, 5 mm
        // from J1: the short lever makes the finger stiff there (the force
        // rises by over 1 N per 0.25-mm increment), so stopping at the
        // first increment past Fmax would overshoot beyond the margin.
        let (t1, n1) = (crate::kinematics::t(c.phi1), crate::kinematics::n(c.phi1));
        let r = 0.005;
        let centre = Point2::origin() + 0.005 * t1 - (r + 0.001) * n1;
        let disc = Shape::Circle {
            centre: (centre.x, centre.y),
            radius: r,
        };
        let mut hand = HandSim::new(&c, disc, 0.5, Point2::origin()).unwrap();
        assert_stops_within_the_margin(&c, &mut hand, Vector2::new(0.005, 0.0));
        assert_eq!(hand.label().state, crate::states::ContactState::Link1Out);
        // Pushing on does not raise the force.
        let stopped_at = hand.max_force();
        let again = hand.move_base(Vector2::new(0.005, 0.0)).unwrap();
        assert!(again.stopped_by_force && again.travelled == 0.0, "{again:?}");
        assert!((hand.max_force() - stopped_at).abs() < 1e-12);
    }

    #[test]
    fn a_grasp_with_long_stiff_fingers_ends_within_the_force_margin() {
        // A 0.1-deg step of J1's rest angle moves a fingertip at reach R by
        // R * 0.1 deg. With the default hand (R = 0.12 m) and the penalty
        // spring that presses the first touch with 2.1 N at most; with the
        // hand scaled by two and joints stiff enough not to give way, with
        // up to 4.2 N.
        let mut params = GripperParams::default_params();
        params.l1 *= 2.0;
        params.l2 *= 2.0;
        params.palm_width *= 2.0;
        params.k1 = 5000.0;
        params.k2 = 2000.0;
        let c = params.check().unwrap();
        let bound = c.params.f_max * (1.0 + FORCE_MARGIN);
        let w = c.params.palm_width;
        let force = |f: &FingerSim| f.equilibrium().total_force().norm();
        let mut largest: f64 = 0.0;
        for k in 0..10 {
            let centre = (-w / 2.0, -0.080 - 0.001 * k as f64);
            let disc = Shape::Circle { centre, radius: 0.012 };
            let mut hand = HandSim::new(&c, disc, 0.5, Point2::origin()).unwrap();
            assert!(hand.grasp(centre).unwrap(), "{k}");
            for f in [hand.right(), hand.left()] {
                assert!(force(f) > 0.0 && force(f) <= bound, "{k}: {}", force(f));
                largest = largest.max(force(f));
            }
        }
        // The fingers do press: stepping on without halving the last step
        // went to 2.8 N in one of these.
        assert!(largest > c.params.f_max * 0.5, "{largest}");
    }
}
