//! Both fingers and the palm against one object: base motions that stop at
//! `Fmax`, and the Grasp closure with its success test (sections 6 and 7 of
//! the reference).
//!
//! The left finger is simulated as a right finger in the mirror image of the
//! scene (mirrored in the hand's starting centreline), so one equilibrium
//! solver serves both.

use nalgebra::{Point2, Vector2};

use crate::config::GripperConfig;
use crate::error::Result;
use crate::geometry::{PreparedShape, Shape};
use crate::scene::HandPose;
use crate::sim::{FingerSim, Label, MAX_INCREMENT};

/// The hand in a scene.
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

/// How a base motion ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionOutcome {
    /// Base travel actually made.
    pub travelled: f64,
    /// True when the motion stopped early because a contact force exceeded
    /// `Fmax` (the object would be pushed away).
    pub stopped_by_force: bool,
    /// Largest contact force met.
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
    /// The hand with the right J1 at `base`, settled against the object.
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

    pub fn base(&self) -> Point2<f64> {
        self.base
    }

    /// The right finger's label.
    pub fn label(&self) -> Label {
        self.right.label()
    }

    pub fn right(&self) -> &FingerSim {
        &self.right
    }

    pub fn left(&self) -> &FingerSim {
        &self.left
    }

    /// Both fingers' poses in the scene.
    pub fn pose(&self) -> HandPose {
        HandPose::new(
            &self.config,
            self.base,
            self.right.equilibrium().theta,
            self.left.equilibrium().theta,
        )
    }

    /// The largest contact force on either finger or the palm.
    pub fn max_force(&self) -> f64 {
        let finger = |f: &FingerSim| f.equilibrium().total_force().norm();
        let pose = self.pose();
        let palm = palm_penetration(&self.shape, pose.left.j1, pose.right.j1)
            * crate::equilibrium::ContactModel::default().stiffness;
        finger(&self.right).max(finger(&self.left)).max(palm)
    }

    /// Moves the base by `delta` in increments of at most
    /// [`MAX_INCREMENT`], stopping early once a contact force exceeds `Fmax`.
    pub fn move_base(&mut self, delta: Vector2<f64>) -> Result<MotionOutcome> {
        self.move_until(delta, |_, _| false)
    }

    /// Like [`HandSim::move_base`], and also stops once `done(self,
    /// travelled)` holds after an increment.
    pub fn move_until(
        &mut self,
        delta: Vector2<f64>,
        mut done: impl FnMut(&HandSim, f64) -> bool,
    ) -> Result<MotionOutcome> {
        let steps = (delta.norm() / MAX_INCREMENT).ceil().max(1.0) as usize;
        let step = delta / steps as f64;
        let mirrored = Vector2::new(-step.x, step.y);
        let mut outcome = MotionOutcome {
            travelled: 0.0,
            stopped_by_force: false,
            max_force: self.max_force(),
        };
        let f_max = self.config.params.f_max;
        for _ in 0..steps {
            let before = self.max_force();
            // Already over Fmax: an increment that pushes harder is undone,
            // so that repeated motions into a blocked direction cannot
            // ratchet the force up.
            let saved = (before > f_max).then(|| (self.right.clone(), self.left.clone()));
            self.right.step(step)?;
            self.left.step(mirrored)?;
            self.base += step;
            outcome.travelled += step.norm();
            let force = self.max_force();
            if force > f_max {
                outcome.stopped_by_force = true;
                if let Some((right, left)) = saved
                    && force > before
                {
                    self.right = right;
                    self.left = left;
                    self.base -= step;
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
        }
        Ok(outcome)
    }

    /// Closes the hand: each finger's J1 rest angle rises in steps of
    /// 0.1 deg (the base joint leads, as in a tendon-driven underactuated
    /// finger; J2 keeps its preshape and its compliance) until the finger
    /// touches the object or J1 reaches the top of its range, then tests
    /// success: the object's centre inside the polygon J1L, J2L, tipL,
    /// tipR, J2R, J1R with a contact on each finger.
    pub fn grasp(&mut self, object_centre: (f64, f64)) -> Result<bool> {
        let limit = self.config.theta1_range.1;
        // 0.1 deg at the fingertip's reach of 0.12 m is 0.2 mm: the first
        // touch presses about 2 N into the penalty spring at most.
        let step = 0.1f64.to_radians();
        for finger in [&mut self.right, &mut self.left] {
            while finger.equilibrium().contacts.is_empty() && finger.rest().0 < limit {
                let (phi1, phi2) = finger.rest();
                finger.set_rest((phi1 + step).min(limit), phi2)?;
            }
        }
        let touching = !self.right.equilibrium().contacts.is_empty() && !self.left.equilibrium().contacts.is_empty();
        let centre = Point2::new(object_centre.0, object_centre.1);
        Ok(touching && self.pose().encloses(centre))
    }

    /// The mirror line of the left finger's scene (for tests and figures).
    pub fn mirror_axis(&self) -> f64 {
        self.axis
    }
}

/// How deep the palm segment reaches into the object (0 when clear).
fn palm_penetration(shape: &PreparedShape, a: Point2<f64>, b: Point2<f64>) -> f64 {
    (-shape.segment_distance(a, b).0).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn pressing_down_stops_once_the_force_exceeds_fmax() {
        let c = config();
        let rest = HandPose::new(&c, Point2::origin(), (c.phi1, c.phi2), (c.phi1, c.phi2));
        // A wide block just below the tips.
        let top = rest.right.tip.y - 0.001;
        let block = Shape::Polygon {
            vertices: vec![(-0.3, top - 0.1), (0.3, top - 0.1), (0.3, top), (-0.3, top)],
            corner_radius: 0.0,
        };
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
}
