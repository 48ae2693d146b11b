//! Kinematics and statics of one finger (`docs/grasp-domain.md`, "The model
//! in words").
//!
//! Palm frame: origin at the right finger's J1, `x` away from the hand's
//! centreline, `y` up; a finger at zero angles points along `-y`. Angles are
//! positive in flexion (toward the centreline). For an absolute link angle
//! `a`, `t(a) = (-sin a, -cos a)` runs along the link toward its tip and
//! `n(a) = (-cos a, sin a)` is the inside normal. `theta1` is the base
//! link's angle from the palm normal (`-y`), `theta2` the distal link's
//! angle relative to the base link, so the distal link's absolute angle is
//! `theta1 + theta2`. Lengths are in metres, angles in radians, stiffnesses
//! in N m/rad, torques in N m.
//!
//! ```
//! use nalgebra::Point2;
//! use pomdp_gripper::Finger;
//! use pomdp_gripper::kinematics::UNLIMITED;
//!
//! let finger = Finger { l1: 0.07, l2: 0.05, k1: 0.5, k2: 0.2, phi1: 0.0, phi2: 0.0, limits: UNLIMITED };
//! // Straight, the finger points down from J1: the tip is 120 mm below it.
//! let straight = finger.pose(Point2::origin(), 0.0, 0.0);
//! assert!((straight.tip - Point2::new(0.0, -0.12)).norm() < 1e-15);
//! // Both joints flexed by 90 deg: the base link points at the centreline
//! // (-x) and the distal link back up (+y).
//! let h = std::f64::consts::FRAC_PI_2;
//! let bent = finger.pose(Point2::origin(), h, h);
//! assert!((bent.j2 - Point2::new(-0.07, 0.0)).norm() < 1e-15);
//! assert!((bent.tip - Point2::new(-0.07, 0.05)).norm() < 1e-15);
//! ```

use nalgebra::{Matrix2, Point2, Vector2};

/// Unit vector along a link of absolute angle `a` (radians), toward its
/// tip: `t(a) = (-sin a, -cos a)`, so `t(0)` is `-y`. "Down" a link is `+t`.
pub fn t(a: f64) -> Vector2<f64> {
    Vector2::new(-a.sin(), -a.cos())
}

/// Inside normal of a link of absolute angle `a` (radians), toward the
/// hand's centreline: `n(a) = (-cos a, sin a)`, so `n(0)` is `-x`. It is
/// `t(a)` turned by -90 deg; a force on a finger with a positive component
/// along it (`Fn > 0`) comes from a contact on the link's outside.
///
/// # Examples
///
/// ```
/// use pomdp_gripper::kinematics::{n, t};
///
/// let a = 0.4;
/// assert!(t(a).dot(&n(a)).abs() < 1e-15);
/// // Turning t by -90 deg: (x, y) -> (y, -x).
/// assert!((n(a).x - t(a).y).abs() < 1e-15 && (n(a).y + t(a).x).abs() < 1e-15);
/// ```
pub fn n(a: f64) -> Vector2<f64> {
    Vector2::new(-a.cos(), a.sin())
}

/// One finger of the hand: its link lengths, its compliant joints' rest
/// angles and stiffnesses, and its joint stops. The same values serve both
/// fingers; the left one is the mirror image of the right one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Finger {
    /// Length of the base link, J1 to J2 (m).
    pub l1: f64,
    /// Length of the distal link, J2 to the tip (m).
    pub l2: f64,
    /// Stiffness of J1 (N m/rad): `tau1 = k1 (theta1 - phi1)`.
    pub k1: f64,
    /// Stiffness of J2 (N m/rad): `tau2 = k2 (theta2 - phi2)`.
    pub k2: f64,
    /// Rest angle of J1 (radians, positive in flexion): where `theta1`
    /// settles without contact.
    pub phi1: f64,
    /// Rest angle of J2 (radians, relative to the base link, positive in
    /// flexion).
    pub phi2: f64,
    /// Joint ranges `[(theta1 lo, hi), (theta2 lo, hi)]` in radians: hard
    /// stops, modelled as stiff springs ([`LIMIT_STIFFNESS`]) beyond them.
    /// [`UNLIMITED`] has none.
    pub limits: [(f64, f64); 2],
}

/// Stiffness (N m/rad) of a joint stop, 100 times the default `k1`: a stop
/// gives way by 0.01 rad under 0.5 N m, more than `Fmax` at full reach.
pub const LIMIT_STIFFNESS: f64 = 50.0;

/// Joint ranges without stops (every angle allowed), for
/// [`Finger::limits`].
pub const UNLIMITED: [(f64, f64); 2] = [(f64::NEG_INFINITY, f64::INFINITY); 2];

/// Joint positions of a finger at given angles, in the palm frame (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FingerPose {
    /// The base joint J1, where the finger meets the palm.
    pub j1: Point2<f64>,
    /// The joint J2 between the base and the distal link: `J1 + l1 t1`.
    pub j2: Point2<f64>,
    /// The fingertip: `J2 + l2 t2`.
    pub tip: Point2<f64>,
}

/// Where on the finger a force acts: a material point given by its link and
/// its distance (m) along that link.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContactPoint {
    /// On link 1 at distance `l` from J1.
    Link1(f64),
    /// On link 2 at distance `s` from J2 (`s = 0` is the J2 corner, `s = l2`
    /// the tip).
    Link2(f64),
}

impl Finger {
    /// The finger of a configuration: its link lengths, stiffnesses and rest
    /// angles, with joint stops at the edges of the observation grid's
    /// ranges (`theta1_range`, `theta2_range`), so that every reading lies
    /// on the grid.
    pub fn from_config(config: &crate::config::GripperConfig) -> Self {
        let p = &config.params;
        Self {
            l1: p.l1,
            l2: p.l2,
            k1: p.k1,
            k2: p.k2,
            phi1: config.phi1,
            phi2: config.phi2,
            // The joints stop at the edges of the sensed range, so every
            // reading lies on the observation grid.
            limits: [config.theta1_range, config.theta2_range],
        }
    }

    /// Forward kinematics of the right finger with J1 at `j1` and joint
    /// angles `theta1`, `theta2` (radians): `J2 = J1 + l1 t(theta1)`, tip
    /// `= J2 + l2 t(theta1 + theta2)`.
    pub fn pose(&self, j1: Point2<f64>, theta1: f64, theta2: f64) -> FingerPose {
        let j2 = j1 + self.l1 * t(theta1);
        let tip = j2 + self.l2 * t(theta1 + theta2);
        FingerPose { j1, j2, tip }
    }

    /// Forward kinematics of the left finger, the mirror image of the right
    /// one in the centreline `x = -w/2` (`w = palm_width`, the distance
    /// between the J1s, in metres), with the right J1 at the origin. The
    /// angles are the left finger's own, positive in flexion (toward the
    /// centreline, so `+x` for this finger).
    ///
    /// # Examples
    ///
    /// ```
    /// use nalgebra::Point2;
    /// use pomdp_gripper::Finger;
    /// use pomdp_gripper::kinematics::UNLIMITED;
    ///
    /// let finger = Finger { l1: 0.07, l2: 0.05, k1: 0.5, k2: 0.2, phi1: 0.0, phi2: 0.0, limits: UNLIMITED };
    /// let (right, left) = (finger.pose(Point2::origin(), 0.4, 0.8), finger.mirrored_pose(0.19, 0.4, 0.8));
    /// assert!((left.j1 - Point2::new(-0.19, 0.0)).norm() < 1e-15);
    /// // Mirror images in x = -0.095.
    /// assert!((left.tip.x + right.tip.x + 0.19).abs() < 1e-15 && left.tip.y == right.tip.y);
    /// ```
    pub fn mirrored_pose(&self, palm_width: f64, theta1: f64, theta2: f64) -> FingerPose {
        let right = self.pose(Point2::origin(), theta1, theta2);
        let mirror = |p: Point2<f64>| Point2::new(-palm_width - p.x, p.y);
        FingerPose {
            j1: mirror(right.j1),
            j2: mirror(right.j2),
            tip: mirror(right.tip),
        }
    }

    /// The position of the material point `at` at joint angles `theta1`,
    /// `theta2` (radians), with J1 at the origin.
    pub fn point(&self, theta1: f64, theta2: f64, at: ContactPoint) -> Point2<f64> {
        let j2 = Point2::origin() + self.l1 * t(theta1);
        match at {
            ContactPoint::Link1(l) => Point2::origin() + l * t(theta1),
            ContactPoint::Link2(s) => j2 + s * t(theta1 + theta2),
        }
    }

    /// The Jacobian `d p / d theta` of the material point `at` (m/rad), one
    /// column per joint: `[l n1, 0]` on link 1, `[l1 n1 + s n2, s n2]` on
    /// link 2. A force `F` on the finger there loads the joints with
    /// `J^T F`, and equilibrium is `K (theta - phi) = J^T F`.
    ///
    /// # Examples
    ///
    /// ```
    /// use nalgebra::Vector2;
    /// use pomdp_gripper::{ContactPoint, Finger};
    /// use pomdp_gripper::kinematics::{UNLIMITED, n};
    ///
    /// let finger = Finger { l1: 0.07, l2: 0.05, k1: 0.5, k2: 0.2, phi1: 0.0, phi2: 0.0, limits: UNLIMITED };
    /// // 1 N pushing inward at the tip of a straight finger: J2 sees
    /// // l2 * 1 N, J1 the whole reach (l1 + l2) * 1 N.
    /// let force = n(0.0);
    /// let tau = finger.jacobian(0.0, 0.0, ContactPoint::Link2(0.05)).transpose() * force;
    /// assert!((tau - Vector2::new(0.12, 0.05)).norm() < 1e-15);
    /// ```
    pub fn jacobian(&self, theta1: f64, theta2: f64, at: ContactPoint) -> Matrix2<f64> {
        let (n1, n2) = (n(theta1), n(theta1 + theta2));
        match at {
            ContactPoint::Link1(l) => Matrix2::from_columns(&[l * n1, Vector2::zeros()]),
            ContactPoint::Link2(s) => Matrix2::from_columns(&[self.l1 * n1 + s * n2, s * n2]),
        }
    }

    /// Joint torques (N m) from deflections, `tau_i = k_i (theta_i -
    /// phi_i)`, as `(tau1, tau2)`: positive when a contact flexes the joint
    /// past its rest angle. Joint stops are not included.
    pub fn torques(&self, theta1: f64, theta2: f64) -> Vector2<f64> {
        Vector2::new(self.k1 * (theta1 - self.phi1), self.k2 * (theta2 - self.phi2))
    }

    /// The force (N) by the object on link 2 at distance `s` (m) from J2
    /// that the deflections at `(theta1, theta2)` balance, as `(Ft, Fn)`
    /// along `t2` and `n2`: `Fn = tau2 / s` and
    /// `Ft = (tau1 - tau2 (1 + l1 cos(theta2) / s)) / (l1 sin(theta2))`
    /// (`gripper-model.md`, section 2). `Fn > 0` is an outside contact;
    /// `Ft > 0` points toward the tip. `None` where `|sin(theta2)| < 1e-3`,
    /// too small for `Ft` to be observable, or where `s <= 0`.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_gripper::Finger;
    /// use pomdp_gripper::kinematics::UNLIMITED;
    ///
    /// let h = std::f64::consts::FRAC_PI_2;
    /// let finger = Finger { l1: 0.07, l2: 0.05, k1: 0.5, k2: 0.2, phi1: 0.0, phi2: h, limits: UNLIMITED };
    /// // J2 at its rest angle of 90 deg (tau2 = 0), J1 deflected by 0.14 rad
    /// // (tau1 = 0.07 N m): no normal force, and Ft = tau1 / l1 = 1 N.
    /// let (ft, fn_) = finger.link2_force(0.14, h, 0.03).unwrap();
    /// assert!((ft - 1.0).abs() < 1e-12 && fn_ == 0.0);
    /// ```
    pub fn link2_force(&self, theta1: f64, theta2: f64, s: f64) -> Option<(f64, f64)> {
        let tau = self.torques(theta1, theta2);
        let sin2 = theta2.sin();
        if sin2.abs() < 1e-3 || s <= 0.0 {
            return None;
        }
        let fn_ = tau.y / s;
        let ft = (tau.x - tau.y * (1.0 + self.l1 * theta2.cos() / s)) / (self.l1 * sin2);
        Some((ft, fn_))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn finger() -> Finger {
        Finger {
            l1: 0.07,
            l2: 0.05,
            k1: 0.5,
            k2: 0.2,
            phi1: 25f64.to_radians(),
            phi2: 45f64.to_radians(),
            limits: UNLIMITED,
        }
    }

    #[test]
    fn frame_identities() {
        for (a, th2) in [(0.3, 0.7), (-0.2, 1.1), (1.0, 0.4)] {
            let (t1, n1, t2, n2) = (t(a), n(a), t(a + th2), n(a + th2));
            assert!((t2 - (th2.cos() * t1 + th2.sin() * n1)).norm() < 1e-12);
            assert!((n2 - (-th2.sin() * t1 + th2.cos() * n1)).norm() < 1e-12);
            assert!(t1.dot(&n1).abs() < 1e-12);
        }
        // At zero angles the finger points down and flexion moves the tip
        // toward the centreline (-x).
        let f = finger();
        let p = f.pose(Point2::origin(), 0.0, 0.0);
        assert!((p.tip - Point2::new(0.0, -0.12)).norm() < 1e-12);
        let bent = f.pose(Point2::origin(), 0.1, 0.0);
        assert!(bent.tip.x < 0.0);
        let left = f.mirrored_pose(0.08, 0.1, 0.0);
        assert!((left.tip.x - (-0.08 - bent.tip.x)).abs() < 1e-12);
    }

    #[test]
    fn jacobians_match_finite_differences() {
        let f = finger();
        let h = 1e-6;
        for at in [
            ContactPoint::Link1(0.04),
            ContactPoint::Link2(0.02),
            ContactPoint::Link2(0.05),
        ] {
            for (a, b) in [(0.4, 0.8), (0.1, 1.2)] {
                let j = f.jacobian(a, b, at);
                let d1 = (f.point(a + h, b, at) - f.point(a - h, b, at)) / (2.0 * h);
                let d2 = (f.point(a, b + h, at) - f.point(a, b - h, at)) / (2.0 * h);
                assert!((j.column(0) - d1).norm() < 1e-8, "{at:?}");
                assert!((j.column(1) - d2).norm() < 1e-8, "{at:?}");
            }
        }
    }

    #[test]
    fn link1_and_corner_torques_follow_tau_equals_jt_f() {
        let f = finger();
        for k in 0..20 {
            let x = k as f64;
            let force = Vector2::new((x * 0.41).sin(), (x * 0.77).cos());
            let (th1, th2) = (0.3 + 0.2 * (x * 0.5).sin(), 0.8);
            // Link 1 at l: tau = (l F . n1, 0), so theta2 stays at phi2 and
            // the tangential component is unseen.
            let l = 0.01 + 0.05 * (x * 0.23).sin().abs();
            let tau = f.jacobian(th1, th2, ContactPoint::Link1(l)).transpose() * force;
            assert!((tau.x - l * force.dot(&n(th1))).abs() < 1e-12 && tau.y == 0.0);
            let along = force.dot(&t(th1)) * t(th1);
            let tau_t = f.jacobian(th1, th2, ContactPoint::Link1(l)).transpose() * along;
            assert!(tau_t.norm() < 1e-12);
            // The J2 corner (s = 0 on link 2): tau = (l1 F . n1, 0).
            let tau = f.jacobian(th1, th2, ContactPoint::Link2(0.0)).transpose() * force;
            assert!((tau.x - f.l1 * force.dot(&n(th1))).abs() < 1e-12 && tau.y.abs() < 1e-15);
        }
    }

    #[test]
    fn closed_form_link2_force_inverts_tau_equals_jt_f() {
        let f = finger();
        // Deterministic pseudo-random forces and contacts.
        for k in 0..50 {
            let x = k as f64;
            let (ft, fn_) = ((x * 0.37).sin() * 1.5, (x * 0.91).cos() * 1.5);
            let s = 0.005 + 0.045 * ((x * 0.13).sin() * 0.5 + 0.5);
            let (th1, th2) = (0.2 + 0.3 * (x * 0.7).sin(), 0.5 + 0.4 * (x * 0.3).cos());
            let (t2, n2) = (t(th1 + th2), n(th1 + th2));
            let force = ft * t2 + fn_ * n2;
            let tau = f.jacobian(th1, th2, ContactPoint::Link2(s)).transpose() * force;
            // Angles that produce these torques.
            let (a1, a2) = (f.phi1 + tau.x / f.k1, f.phi2 + tau.y / f.k2);
            // The closed forms are taken at the deflected angles.
            let jt = f.jacobian(a1, a2, ContactPoint::Link2(s)).transpose();
            let (t2a, n2a) = (t(a1 + a2), n(a1 + a2));
            let force_a = jt.try_inverse().unwrap() * f.torques(a1, a2);
            let (want_t, want_n) = (force_a.dot(&t2a), force_a.dot(&n2a));
            let (got_t, got_n) = f.link2_force(a1, a2, s).unwrap();
            assert!(
                (got_t - want_t).abs() < 1e-9 && (got_n - want_n).abs() < 1e-9,
                "case {k}"
            );
            // tau2 = s Fn, tau1 = l1 (Ft sin th2 + Fn cos th2) + s Fn.
            let tq = f.torques(a1, a2);
            assert!((tq.y - s * got_n).abs() < 1e-12);
            assert!((tq.x - (f.l1 * (got_t * a2.sin() + got_n * a2.cos()) + s * got_n)).abs() < 1e-12);
        }
    }
}
