//! The quasi-static simulation of the right finger against a fixed object,
//! and the classifier that labels each configuration with one of the 14
//! contact states (`docs/grasp-domain.md`, "The simulator").
//!
//! The base moves in increments of at most [`MAX_INCREMENT`]; after each,
//! the finger settles into equilibrium with stick/slip friction, its joints
//! held inside their limits. An increment whose solve fails is halved, up to
//! [`MAX_SUBDIVISIONS`] times, then retried with fresh friction anchors; only
//! then is it an error. The palm, the left finger, the `Fmax` stop and the
//! actions are in [`crate::hand`] and [`crate::actions`].
//!
//! Positions are in the scene frame: the palm frame's axes, with the
//! object fixed and J1 moving (see [`crate::hand`]).
//!
//! ```
//! use nalgebra::{Point2, Vector2};
//! use pomdp_gripper::{ContactState, GripperConfig, geometry::Shape, sim::FingerSim};
//!
//! let config = GripperConfig::default_config()?;
//! let far = Shape::Circle { centre: (0.3, -0.3), radius: 0.01 };
//! let mut finger = FingerSim::new(&config, far, 0.5, Point2::origin())?;
//! // Nothing touches: No Contact, at the rest angles, wherever the base goes.
//! finger.move_base(Vector2::new(0.0, -0.001), |_| {})?;
//! assert_eq!(finger.label().state, ContactState::NoContact);
//! let (theta1, theta2) = finger.equilibrium().theta;
//! assert!((theta1 - config.phi1).abs() < 1e-12 && (theta2 - config.phi2).abs() < 1e-12);
//! # Ok::<(), pomdp_gripper::Error>(())
//! ```

use nalgebra::{Point2, Vector2};

use crate::config::GripperConfig;
use crate::equilibrium::{ContactMemory, ContactModel, Equilibrium, solve_with_friction};
use crate::error::{Error, Result};
use crate::geometry::{PreparedShape, Shape};
use crate::kinematics::{ContactPoint, Finger, n, t};
use crate::scene::finger_of;
use crate::states::ContactState;

/// Largest base motion between two equilibrium solves (m): 0.25 mm, the
/// quasi-static increment of `gripper-model.md`, section 7.
pub const MAX_INCREMENT: f64 = 0.25e-3;

/// Longest base motion of one call (m), [`FingerSim::move_base`] or
/// [`crate::hand::HandSim::move_until`]: 1 m, 4000 increments. The
/// configuration's motions are at most 0.5 m.
pub const MAX_MOTION: f64 = 1.0;

/// The number of increments of at most [`MAX_INCREMENT`] that a base
/// motion `delta` (m) takes: at least one.
///
/// # Errors
///
/// [`Error::Simulation`] when `delta` is not finite or longer than
/// [`MAX_MOTION`].
pub(crate) fn increments(delta: Vector2<f64>) -> Result<usize> {
    let length = delta.norm();
    if !length.is_finite() || length > MAX_MOTION {
        return Err(Error::Simulation(format!(
            "a base motion of {} m is not a finite length of at most {MAX_MOTION} m",
            crate::error::Number(length)
        )));
    }
    // At most MAX_MOTION / MAX_INCREMENT, so the conversion is exact.
    Ok((length / MAX_INCREMENT).ceil().max(1.0) as usize)
}

/// How many times a failed increment is halved before its friction anchors
/// are reset (and, if that fails too, the failure counts): down to a
/// sixteenth of the increment.
pub const MAX_SUBDIVISIONS: u32 = 4;

/// The label of a configuration, from [`classify`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Label {
    /// The contact state of the contact with the largest normal force, or
    /// No Contact.
    pub state: ContactState,
    /// Distinct contact features touching (link 1, J2 corner, link 2, tip),
    /// 0 to 4; more than 1 is a multiple contact.
    pub features: usize,
    /// Largest normal force (N), that of the contact that gives the state;
    /// 0 without contact.
    pub normal_force: f64,
}

/// Labels a configuration from its contacts: the contact with the largest
/// normal force decides; its feature (link 1, J2 corner, link 2, tip), its
/// side (sign of the force along the link's inside normal: positive is an
/// outside contact) and, on link 2 and the tip, stick or slip and the slip
/// direction (sign of the friction along the link, positive toward the tip,
/// or of `T/N` at the tip).
///
/// A contact slips when its friction spring is saturated
/// ([`crate::equilibrium::ContactForce::slipping`]). The largest normal
/// force is the deepest penetration, the normal springs all having the same
/// stiffness.
pub fn classify(finger: &Finger, eq: &Equilibrium) -> Label {
    use ContactState::*;
    let Some(main) = eq.contacts.iter().max_by(|a, b| a.depth.total_cmp(&b.depth)) else {
        return Label {
            state: NoContact,
            features: 0,
            normal_force: 0.0,
        };
    };
    let (th1, th2) = eq.theta;
    let feature = |at: ContactPoint| match at {
        ContactPoint::Link1(_) => 0,
        // The deepest-point search returns the exact ends for the corner and
        // the tip; the margin only absorbs rounding.
        ContactPoint::Link2(s) if s <= 1e-9 * finger.l2 => 1,
        ContactPoint::Link2(s) if s >= finger.l2 * (1.0 - 1e-9) => 3,
        ContactPoint::Link2(_) => 2,
    };
    let mut seen = [false; 4];
    for c in &eq.contacts {
        seen[feature(c.at)] = true;
    }
    let features = seen.iter().filter(|&&x| x).count();
    let f = main.force;
    let n1 = n(th1);
    let (t2, n2) = (t(th1 + th2), n(th1 + th2));
    let state = match feature(main.at) {
        0 => {
            if f.dot(&n1) > 0.0 {
                Link1Out
            } else {
                Link1In
            }
        }
        1 => {
            if f.dot(&n1) > 0.0 {
                Tip1Out
            } else {
                Tip1In
            }
        }
        2 => {
            let outside = f.dot(&n2) > 0.0;
            let ft = f.dot(&t2);
            match (outside, main.slipping, ft > 0.0) {
                (true, false, _) => Link2OutRoll,
                (true, true, true) => Link2OutSlipDown,
                (true, true, false) => Link2OutSlipUp,
                (false, false, _) => Link2InRoll,
                (false, true, true) => Link2InSlipDown,
                (false, true, false) => Link2InSlipUp,
            }
        }
        _ => {
            // The finger's outward normal at the tip is minus the object's.
            let nu = -main.normal;
            let beta = nu.dot(&n2).atan2(nu.dot(&t2));
            let tangent = -beta.sin() * t2 + beta.cos() * n2;
            let ratio = f.dot(&tangent) / f.dot(&main.normal).max(f64::MIN_POSITIVE);
            match (main.slipping, ratio > 0.0) {
                (false, _) => Tip2Stick,
                (true, true) => Tip2SlipOut,
                (true, false) => Tip2SlipIn,
            }
        }
    };
    Label {
        state,
        features,
        normal_force: f.dot(&main.normal),
    }
}

/// The right finger moving against one object: its base (J1) position, its
/// current equilibrium and the friction state carried from one increment to
/// the next. The left finger is simulated as one of these in the mirrored
/// scene ([`crate::hand::HandSim`]).
///
/// A step or a change of rest angles that fails leaves the finger as it was
/// before it ([`FingerSim::step`], [`FingerSim::set_rest`]).
#[derive(Debug, Clone)]
pub struct FingerSim {
    finger: Finger,
    /// The object, prepared once for the many proximity queries.
    shape: PreparedShape,
    mu: f64,
    model: ContactModel,
    base: Point2<f64>,
    memory: ContactMemory,
    equilibrium: Equilibrium,
    /// Increments that only converged with fresh friction anchors.
    friction_resets: u64,
}

/// What a step or a change of rest angles changes in a [`FingerSim`], to
/// put back when it fails.
#[derive(Debug, Clone)]
pub(crate) struct Snapshot {
    rest: (f64, f64),
    base: Point2<f64>,
    memory: ContactMemory,
    equilibrium: Equilibrium,
    friction_resets: u64,
}

impl FingerSim {
    /// The state that [`FingerSim::restore`] puts back.
    pub(crate) fn snapshot(&self) -> Snapshot {
        Snapshot {
            rest: (self.finger.phi1, self.finger.phi2),
            base: self.base,
            memory: self.memory.clone(),
            equilibrium: self.equilibrium.clone(),
            friction_resets: self.friction_resets,
        }
    }

    /// Puts back the state of a [`FingerSim::snapshot`].
    pub(crate) fn restore(&mut self, saved: Snapshot) {
        (self.finger.phi1, self.finger.phi2) = saved.rest;
        self.base = saved.base;
        self.memory = saved.memory;
        self.equilibrium = saved.equilibrium;
        self.friction_resets = saved.friction_resets;
    }

    /// Runs `change`, and puts the finger back as it was when it fails.
    fn atomically(&mut self, change: impl FnOnce(&mut Self) -> Result<()>) -> Result<()> {
        let saved = self.snapshot();
        let outcome = change(self);
        if outcome.is_err() {
            self.restore(saved);
        }
        outcome
    }

    /// Starts with J1 at `base` (scene frame, m) and the finger settled
    /// against the object from its rest angles, with Coulomb friction `mu`
    /// between them. The shape is not checked here ([`HandSim::new`] checks
    /// it).
    ///
    /// [`HandSim::new`]: crate::hand::HandSim::new
    ///
    /// # Errors
    ///
    /// [`Error::Simulation`] when the first equilibrium solve fails.
    pub fn new(config: &GripperConfig, shape: Shape, mu: f64, base: Point2<f64>) -> Result<Self> {
        let finger = finger_of(config);
        let model = ContactModel::default();
        let mut memory = ContactMemory::default();
        let shape = shape.prepare();
        let equilibrium = solve_with_friction(
            &finger,
            base,
            &shape,
            &model,
            mu,
            (finger.phi1, finger.phi2),
            &mut memory,
        )?;
        Ok(Self {
            finger,
            shape,
            mu,
            model,
            base,
            memory,
            equilibrium,
            friction_resets: 0,
        })
    }

    /// The current equilibrium: the joint angles (radians) and the
    /// contacts with their forces.
    pub fn equilibrium(&self) -> &Equilibrium {
        &self.equilibrium
    }

    /// Where J1 is now (scene frame, m).
    pub fn base(&self) -> Point2<f64> {
        self.base
    }

    /// Increments that converged only after their friction anchors were
    /// reset (see [`FingerSim::step`]).
    pub fn friction_resets(&self) -> u64 {
        self.friction_resets
    }

    /// The contact state of the current equilibrium ([`classify`]).
    pub fn label(&self) -> Label {
        classify(&self.finger, &self.equilibrium)
    }

    /// One increment of base motion, `increment` in metres (no longer than
    /// [`MAX_INCREMENT`] for the quasi-static assumption to hold; it is not
    /// split here). A failed solve is retried as two half increments, up to
    /// [`MAX_SUBDIVISIONS`] halvings deep, and a smallest piece that still
    /// fails once more with fresh friction anchors (counted by
    /// [`FingerSim::friction_resets`]).
    ///
    /// # Errors
    ///
    /// [`Error::Simulation`] when the increment is not finite or when a
    /// smallest piece fails even with fresh anchors. The finger is then as
    /// it was before the step: its base, equilibrium, friction state and
    /// [`FingerSim::friction_resets`] unchanged.
    pub fn step(&mut self, increment: Vector2<f64>) -> Result<()> {
        if !(increment.x.is_finite() && increment.y.is_finite()) {
            return Err(Error::Simulation("the base motion is not finite".into()));
        }
        self.atomically(|finger| finger.step_subdivided(increment, MAX_SUBDIVISIONS))
    }

    /// A failed solve is retried as two half increments, down to
    /// `MAX_INCREMENT / 2^MAX_SUBDIVISIONS`; only then is it an error.
    fn step_subdivided(&mut self, increment: Vector2<f64>, depth: u32) -> Result<()> {
        let (base, memory, equilibrium) = (self.base, self.memory.clone(), self.equilibrium.clone());
        self.base += increment;
        match self.resolve() {
            Ok(()) => Ok(()),
            Err(e) if depth == 0 => {
                // A friction spring whose contact moved to another slot of
                // the link mid-solve leaves the residual discontinuous, and
                // where a finger snaps off a corner no equilibrium holds the
                // springs near the warm start. Without springs (losing one
                // increment's friction history) the solve descends the
                // energy and finds where the finger comes to rest.
                self.memory = ContactMemory::default();
                self.resolve().map_err(|_| e)?;
                self.friction_resets += 1;
                Ok(())
            }
            Err(_) => {
                self.base = base;
                self.memory = memory;
                self.equilibrium = equilibrium;
                self.step_subdivided(increment / 2.0, depth - 1)?;
                self.step_subdivided(increment / 2.0, depth - 1)
            }
        }
    }

    fn resolve(&mut self) -> Result<()> {
        self.equilibrium = solve_with_friction(
            &self.finger,
            self.base,
            &self.shape,
            &self.model,
            self.mu,
            self.equilibrium.theta,
            &mut self.memory,
        )?;
        Ok(())
    }

    /// Sets the penalty contacts' stiffness, for tests that need every
    /// solve in contact to fail (a stiffness that is not a number).
    #[cfg(test)]
    pub(crate) fn set_contact_stiffness(&mut self, stiffness: f64) {
        self.model.stiffness = stiffness;
    }

    /// The joints' rest angles `(phi1, phi2)` (radians), raised by
    /// [`FingerSim::set_rest`] while the hand closes.
    pub fn rest(&self) -> (f64, f64) {
        (self.finger.phi1, self.finger.phi2)
    }

    /// Changes the rest angles (radians; the hand closing) and settles
    /// again from the current angles.
    ///
    /// # Errors
    ///
    /// [`Error::Simulation`] when an angle is not finite or the equilibrium
    /// solve fails; the finger then keeps its rest angles, equilibrium and
    /// friction state.
    pub fn set_rest(&mut self, phi1: f64, phi2: f64) -> Result<()> {
        if !(phi1.is_finite() && phi2.is_finite()) {
            return Err(Error::Simulation("the rest angles are not finite".into()));
        }
        self.atomically(|finger| {
            finger.finger.phi1 = phi1;
            finger.finger.phi2 = phi2;
            finger.resolve()
        })
    }

    /// Moves the base by `delta` (m) in equal increments of at most
    /// [`MAX_INCREMENT`], calling `each` after every increment. There is no
    /// `Fmax` stop here (see [`crate::hand::HandSim::move_until`]).
    ///
    /// # Errors
    ///
    /// [`Error::Simulation`] when `delta` is not finite or longer than
    /// [`MAX_MOTION`], or when an increment fails ([`FingerSim::step`]); the
    /// finger is then where the last increment that succeeded left it.
    pub fn move_base(&mut self, delta: Vector2<f64>, mut each: impl FnMut(&FingerSim)) -> Result<()> {
        let steps = increments(delta)?;
        let step = delta / steps as f64;
        for _ in 0..steps {
            self.step(step)?;
            each(self);
        }
        Ok(())
    }

    /// Position along link 2 (distance from J2, m) of the deepest contact,
    /// if it is on link 2 strictly between J2 and the tip.
    pub fn link2_contact_length(&self) -> Option<f64> {
        let main = self
            .equilibrium
            .contacts
            .iter()
            .max_by(|a, b| a.depth.total_cmp(&b.depth))?;
        match main.at {
            ContactPoint::Link2(s) if s > 0.0 && s < self.finger.l2 => Some(s),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config() -> GripperConfig {
        GripperConfig::default_config().unwrap()
    }

    /// A disc that the finger never reaches.
    fn far_disc() -> Shape {
        Shape::Circle {
            centre: (0.3, -0.3),
            radius: 0.01,
        }
    }

    #[test]
    fn no_contact_is_state_14_at_rest() {
        let c = config();
        let far = far_disc();
        let sim = FingerSim::new(&c, far, 0.5, Point2::origin()).unwrap();
        let label = sim.label();
        assert_eq!(label.state, ContactState::NoContact);
        assert_eq!(label.features, 0);
        let (th1, th2) = sim.equilibrium().theta;
        assert!((th1 - c.phi1).abs() < 1e-12 && (th2 - c.phi2).abs() < 1e-12);
    }

    /// A disc pressing on the outside of link 2 at its middle, with J1 at
    /// the origin.
    fn disc_on_link2_outside(c: &GripperConfig) -> (Shape, Vector2<f64>) {
        let f = finger_of(c);
        let (t1, t2, n2) = (t(f.phi1), t(f.phi1 + f.phi2), n(f.phi1 + f.phi2));
        let mid = Point2::origin() + f.l1 * t1 + 0.5 * f.l2 * t2;
        let r = 0.005;
        // The outside of link 2 faces -n2; the disc overlaps it by 1 mm.
        let centre = mid - (r - 0.001) * n2;
        (
            Shape::Circle {
                centre: (centre.x, centre.y),
                radius: r,
            },
            t2,
        )
    }

    #[test]
    fn sliding_contacts_get_the_slip_label_of_their_motion() {
        let c = config();
        for (sign, want) in [
            (1.0, ContactState::Link2OutSlipUp),
            (-1.0, ContactState::Link2OutSlipDown),
        ] {
            let (disc, t2) = disc_on_link2_outside(&c);
            let mut sim = FingerSim::new(&c, disc, 0.3, Point2::origin()).unwrap();
            assert!(
                matches!(sim.label().state, ContactState::Link2OutRoll),
                "{:?}",
                sim.label()
            );
            // Moving the base along +t2 slides the finger down past the disc:
            // the contact moves up the link, toward J2 (and the reverse).
            let mut trace: Vec<(f64, ContactState)> = Vec::new();
            sim.move_base(sign * 0.006 * t2, |s| {
                if let Some(len) = s.link2_contact_length() {
                    trace.push((len, s.label().state));
                }
            })
            .unwrap();
            assert!(trace.len() > 10, "the contact was lost: {trace:?}");
            let (first, last) = (trace[0].0, trace[trace.len() - 1].0);
            // The contact point really moves the way the label says ...
            if sign > 0.0 {
                assert!(last < first - 0.002, "{first} -> {last}");
            } else {
                assert!(last > first + 0.002, "{first} -> {last}");
            }
            // ... and once sliding, every label is the slip of that direction.
            let tail = &trace[trace.len() / 2..];
            assert!(tail.iter().all(|(_, s)| *s == want), "{tail:?}");
            // The friction is at its Coulomb limit while slipping.
            let main = sim
                .equilibrium()
                .contacts
                .iter()
                .max_by(|a, b| a.depth.total_cmp(&b.depth))
                .unwrap();
            let normal = main.force.dot(&main.normal);
            let tangential = (main.force - normal * main.normal).norm();
            assert!(
                (tangential - 0.3 * normal).abs() < 1e-4 * normal.max(1e-3),
                "{tangential} vs {}",
                0.3 * normal
            );
        }
    }

    #[test]
    fn bad_motions_are_errors_not_nan() {
        let c = config();
        let (disc, _) = disc_on_link2_outside(&c);
        let mut sim = FingerSim::new(&c, disc, 0.3, Point2::origin()).unwrap();
        let e = sim.move_base(Vector2::new(f64::NAN, 0.0), |_| {}).unwrap_err();
        assert!(matches!(e, Error::Simulation(_)), "{e}");
        let (th1, th2) = sim.equilibrium().theta;
        assert!(th1.is_finite() && th2.is_finite());
    }

    /// Everything that a step may change, to compare before and after.
    fn state(sim: &FingerSim) -> (Point2<f64>, Equilibrium, ContactMemory, u64, (f64, f64)) {
        (
            sim.base(),
            sim.equilibrium().clone(),
            sim.memory.clone(),
            sim.friction_resets(),
            sim.rest(),
        )
    }

    #[test]
    fn a_failed_step_or_rest_change_leaves_the_finger_as_it_was() {
        let c = config();
        let (disc, t2) = disc_on_link2_outside(&c);
        let mut sim = FingerSim::new(&c, disc, 0.3, Point2::origin()).unwrap();
        // Slide a little, so that the contact carries a friction spring.
        sim.move_base(0.001 * t2, |_| {}).unwrap();
        assert!(!sim.equilibrium().contacts.is_empty());
        let untouched = sim.clone();
        let before = state(&sim);
        // With a contact stiffness that is not a number every solve in
        // contact fails, down to the smallest piece with fresh anchors.
        sim.set_contact_stiffness(f64::NAN);
        let e = sim.step(0.0002 * t2).unwrap_err();
        assert!(matches!(&e, Error::Simulation(m) if m.contains("equilibrium")), "{e}");
        assert_eq!(state(&sim), before);
        let e = sim.set_rest(c.phi1 + 0.01, c.phi2).unwrap_err();
        assert!(matches!(e, Error::Simulation(_)), "{e}");
        assert_eq!(state(&sim), before);
        let e = sim.set_rest(f64::NAN, c.phi2).unwrap_err();
        assert!(matches!(&e, Error::Simulation(m) if m.contains("not finite")), "{e}");
        assert_eq!(state(&sim), before);
        // Repaired, it goes on exactly as a finger that never failed.
        sim.set_contact_stiffness(ContactModel::default().stiffness);
        let mut reference = untouched;
        sim.step(0.0002 * t2).unwrap();
        reference.step(0.0002 * t2).unwrap();
        assert_eq!(state(&sim), state(&reference));
    }

    #[test]
    fn motions_longer_than_a_metre_are_errors_not_hangs() {
        let c = config();
        let far = far_disc();
        let mut sim = FingerSim::new(&c, far, 0.5, Point2::origin()).unwrap();
        for delta in [
            Vector2::new(0.0, -1e300),
            Vector2::new(1.5, 0.0),
            Vector2::new(f64::INFINITY, 0.0),
        ] {
            let e = sim.move_base(delta, |_| {}).unwrap_err();
            assert!(
                matches!(&e, Error::Simulation(m) if m.contains("at most 1 m") && m.len() < 120),
                "{e}"
            );
            assert_eq!(sim.base(), Point2::origin());
        }
        // A metre is allowed: 4000 increments.
        let mut count = 0;
        sim.move_base(Vector2::new(0.0, MAX_MOTION), |_| count += 1).unwrap();
        assert_eq!(count, 4000);
    }

    #[test]
    fn equal_inputs_give_equal_trajectories() {
        let c = config();
        let run = || {
            let (disc, t2) = disc_on_link2_outside(&c);
            let mut sim = FingerSim::new(&c, disc, 0.3, Point2::origin()).unwrap();
            let mut thetas = Vec::new();
            sim.move_base(0.003 * t2, |s| thetas.push(s.equilibrium().theta))
                .unwrap();
            thetas
        };
        assert_eq!(run(), run());
    }
}
