//! Feasibility of each contact state at an observation `(theta1, theta2)`
//! (`docs/grasp-domain.md`, "The model in words"), as exact intervals of
//! the unknowns.
//!
//! - Link 2 (states 3-5 and 9-11): the set of contact lengths `s` is an
//!   intersection of intervals: the link itself, the friction ratio `r(s)`
//!   (affine in `s`) in the state's range, and `|F| <= Fmax` (a quadratic in
//!   `1/s`). The weight is its length.
//! - Tip (6-8): the set of surface-normal angles `beta` in
//!   `[-90 deg, 90 deg]` for which `T/N` is in the state's range is one
//!   interval modulo `2 pi`; the weight is its length over `pi`.
//! - Link 1 (1, 13), on the line `theta2 = phi2`: `max(0, l1 - |tau1| / Fmax) / l1`.
//! - J2 corner (2, 12), on the same line: the feasible fraction of the
//!   `(nu, r)` square, sampled at the midpoints of a
//!   [`CORNER_SAMPLES`] x [`CORNER_SAMPLES`] grid.
//!
//! State 9 follows the correction of the paper that `docs/grasp-domain.md`
//! gives ("The correction to state 9"): an outside
//! contact (`Fn >= 0`) with `Ft / Fn` in `[-mu_max, -mu_min]`.
//!
//! The weights are the unnormalised densities of `gripper-model.md`,
//! section 4: a link-2 state's is the feasible contact length in metres, a
//! tip or corner state's a fraction, a link-1 state's a fraction of `l1`.
//! [`crate::observation`] normalises each state's row, so only their shape
//! over the observations matters.

use nalgebra::Vector2;

use crate::config::GripperConfig;
use crate::kinematics::{Finger, n};
use crate::states::{ContactState, GraspState};

/// Samples per axis of the corner's `(nu, r)` square: the corner weight is
/// the feasible share of `64 x 64` midpoints.
pub const CORNER_SAMPLES: usize = 64;

/// A closed interval `[lo, hi]`; empty when `lo > hi`.
///
/// # Examples
///
/// ```
/// use pomdp_gripper::Interval;
///
/// let i = Interval::new(0.01, 0.05).intersect(Interval::new(0.03, f64::INFINITY));
/// assert_eq!(i, Interval::new(0.03, 0.05));
/// assert!((i.length() - 0.02).abs() < 1e-15 && i.contains(0.04));
/// assert_eq!(i.intersect(Interval::new(0.06, 0.07)).length(), 0.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// The lower end (may be `-inf`).
    pub lo: f64,
    /// The upper end (may be `+inf`); below `lo` for an empty interval.
    pub hi: f64,
}

impl Interval {
    /// An empty interval (`[1, 0]`): length 0, contains nothing, and its
    /// intersection with anything is empty.
    pub const EMPTY: Interval = Interval { lo: 1.0, hi: 0.0 };

    /// The interval `[lo, hi]`, empty when `lo > hi`.
    pub fn new(lo: f64, hi: f64) -> Self {
        Self { lo, hi }
    }

    /// The intersection of two intervals (empty when they do not meet).
    pub fn intersect(self, other: Interval) -> Interval {
        Interval::new(self.lo.max(other.lo), self.hi.min(other.hi))
    }

    /// `hi - lo`, or 0 for an empty interval.
    pub fn length(self) -> f64 {
        (self.hi - self.lo).max(0.0)
    }

    /// Whether `lo <= x <= hi`.
    pub fn contains(self, x: f64) -> bool {
        self.lo <= x && x <= self.hi
    }
}

/// `{x : lo <= c1 x + c0 <= hi}`.
fn affine_preimage(c1: f64, c0: f64, lo: f64, hi: f64) -> Interval {
    if c1 > 0.0 {
        Interval::new((lo - c0) / c1, (hi - c0) / c1)
    } else if c1 < 0.0 {
        Interval::new((hi - c0) / c1, (lo - c0) / c1)
    } else if lo <= c0 && c0 <= hi {
        Interval::new(f64::NEG_INFINITY, f64::INFINITY)
    } else {
        Interval::EMPTY
    }
}

/// The friction-ratio range `r = Ft / N` of a link-2 or tip state.
fn ratio_range(state: ContactState, mu_min: f64, mu_max: f64) -> Option<(f64, f64)> {
    use ContactState::*;
    match state {
        Link2InSlipUp | Link2OutSlipUp | Tip2SlipIn => Some((-mu_max, -mu_min)),
        Link2InRoll | Link2OutRoll | Tip2Stick => Some((-mu_max, mu_max)),
        Link2InSlipDown | Link2OutSlipDown | Tip2SlipOut => Some((mu_min, mu_max)),
        _ => None,
    }
}

/// Computes state weights at observations for one configuration: the
/// unnormalised density of each contact state at joint angles
/// `(theta1, theta2)` (radians), before sensor noise.
#[derive(Debug, Clone)]
pub struct Feasibility<'c> {
    config: &'c GripperConfig,
    finger: Finger,
}

impl<'c> Feasibility<'c> {
    /// The weights of a configuration: its finger ([`Finger::from_config`]),
    /// friction range, `Fmax` and geometry prior.
    pub fn new(config: &'c GripperConfig) -> Self {
        Self {
            config,
            finger: Finger::from_config(config),
        }
    }

    /// The finger whose statics the weights use.
    pub fn finger(&self) -> &Finger {
        &self.finger
    }

    /// The feasible contact lengths `s` (m from J2) on link 2 for a link-2
    /// state (3-5, 9-11) at `(theta1, theta2)`, or `None` for other states:
    /// the `s` in the link (from `l_low` for an inside state) at which the
    /// force that the deflections balance is on the state's side, has its
    /// friction ratio `Ft / |Fn|` in the state's range, and has
    /// `|F| <= Fmax`. Empty where `|sin(theta2)| < 1e-3`, where
    /// `theta2 = phi2`, and where the side does not match the sign of
    /// `theta2 - phi2`.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_gripper::{ContactState, Feasibility, GripperConfig};
    ///
    /// let config = GripperConfig::default_config()?;
    /// let f = Feasibility::new(&config);
    /// // J1 flexed 10 deg and J2 5 deg past rest: an outside contact.
    /// let (th1, th2) = (config.phi1 + 10f64.to_radians(), config.phi2 + 5f64.to_radians());
    /// let s = f.link2_interval(ContactState::Link2OutRoll, th1, th2).unwrap();
    /// assert!(s.length() > 0.01);
    /// // Nearer J2 the force would pass Fmax (2 N); farther out its friction
    /// // ratio would pass mu_max (1).
    /// let (ft, fn_) = f.finger().link2_force(th1, th2, s.lo).unwrap();
    /// assert!((ft.hypot(fn_) - 2.0).abs() < 1e-9);
    /// let (ft, fn_) = f.finger().link2_force(th1, th2, s.hi).unwrap();
    /// assert!(fn_ > 0.0 && (ft / fn_ - 1.0).abs() < 1e-9);
    /// // No inside contact gives an outside deflection.
    /// assert_eq!(f.link2_interval(ContactState::Link2InRoll, th1, th2).unwrap().length(), 0.0);
    /// assert!(f.link2_interval(ContactState::Tip2Stick, th1, th2).is_none());
    /// # Ok::<(), pomdp_gripper::Error>(())
    /// ```
    pub fn link2_interval(&self, state: ContactState, theta1: f64, theta2: f64) -> Option<Interval> {
        let p = &self.config.params;
        let (rlo, rhi) = ratio_range(state, p.mu_min, p.mu_max)?;
        let inside = match state {
            ContactState::Link2InSlipUp | ContactState::Link2InRoll | ContactState::Link2InSlipDown => true,
            ContactState::Link2OutSlipUp | ContactState::Link2OutRoll | ContactState::Link2OutSlipDown => false,
            _ => return None,
        };
        let tau = self.finger.torques(theta1, theta2);
        let (tau1, tau2) = (tau.x, tau.y);
        let (sin2, cos2) = theta2.sin_cos();
        // Fn = tau2 / s: an inside contact needs Fn < 0, an outside one Fn > 0.
        if sin2.abs() < 1e-3 || tau2 == 0.0 || (inside && tau2 > 0.0) || (!inside && tau2 < 0.0) {
            return Some(Interval::EMPTY);
        }
        let l1 = p.l1;
        let link = if inside {
            Interval::new(self.config.l_low(theta2), p.l2)
        } else {
            // (0, l2]; the open end has measure zero.
            Interval::new(0.0, p.l2)
        };
        // r(s) = c1 s + c0.
        let c1 = (tau1 - tau2) / (tau2.abs() * l1 * sin2);
        let c0 = -tau2.signum() * cos2 / sin2;
        let friction = affine_preimage(c1, c0, rlo, rhi);
        // |F|^2 = a u^2 + b u + A^2 with u = 1 / s.
        let big_a = (tau1 - tau2) / (l1 * sin2);
        let big_b = tau2 * cos2 / sin2;
        let a = tau2 * tau2 / (sin2 * sin2);
        let b = -2.0 * big_a * big_b;
        let c = big_a * big_a - p.f_max * p.f_max;
        let disc = b * b - 4.0 * a * c;
        if disc < 0.0 {
            return Some(Interval::EMPTY);
        }
        let root = disc.sqrt();
        // Stable roots of the quadratic.
        let q = -0.5 * (b + b.signum() * root);
        let (r1, r2) = if q != 0.0 { (q / a, c / q) } else { (0.0, 0.0) };
        let (u1, u2) = (r1.min(r2), r1.max(r2));
        if u2 <= 0.0 {
            return Some(Interval::EMPTY);
        }
        let force = Interval::new(1.0 / u2, if u1 > 0.0 { 1.0 / u1 } else { f64::INFINITY });
        Some(link.intersect(friction).intersect(force))
    }

    /// The feasible fraction of tip normal directions for a tip state (6-8)
    /// at `(theta1, theta2)`: the share of the finger's outward surface
    /// normals at the tip, `beta` uniform in `[-90 deg, 90 deg]` from `t2`
    /// toward `n2`, for which the tip force has `N >= 0` and `T / N` in the
    /// state's range. 0 for other states, where `|sin(theta2)| < 1e-3`, at
    /// rest (no force) and where `|F| > Fmax`.
    ///
    /// # Examples
    ///
    /// ```
    /// use std::f64::consts::PI;
    /// use pomdp_gripper::{ContactState, Feasibility, GripperConfig};
    ///
    /// let config = GripperConfig::default_config()?;
    /// let f = Feasibility::new(&config);
    /// // J2 at rest and J1 pushed open: the object pushes the tip straight
    /// // back along the distal link (Ft < 0, Fn = 0).
    /// let (th1, th2) = (config.phi1 - 5f64.to_radians(), config.phi2);
    /// // It sticks where the object's surface normal is within
    /// // atan(mu_max) = 45 deg of the force: half of the 180 deg scanned.
    /// let stick = f.tip_weight(ContactState::Tip2Stick, th1, th2);
    /// assert!((stick - 0.5).abs() < 1e-12);
    /// let slip_in = f.tip_weight(ContactState::Tip2SlipIn, th1, th2);
    /// assert!((slip_in - (1f64.atan() - 0.2f64.atan()) / PI).abs() < 1e-12);
    /// # Ok::<(), pomdp_gripper::Error>(())
    /// ```
    pub fn tip_weight(&self, state: ContactState, theta1: f64, theta2: f64) -> f64 {
        let p = &self.config.params;
        let Some((rlo, rhi)) = ratio_range(state, p.mu_min, p.mu_max) else {
            return 0.0;
        };
        if !matches!(
            state,
            ContactState::Tip2SlipOut | ContactState::Tip2Stick | ContactState::Tip2SlipIn
        ) {
            return 0.0;
        }
        let Some((ft, fn_)) = self.finger.link2_force(theta1, theta2, p.l2) else {
            return 0.0;
        };
        let magnitude = ft.hypot(fn_);
        if magnitude > p.f_max || magnitude == 0.0 {
            return 0.0;
        }
        // T/N = -tan(delta): T/N in [rlo, rhi] <=> delta in [-atan rhi, -atan rlo].
        let (dlo, dhi) = (-rhi.atan(), -rlo.atan());
        let gamma = fn_.atan2(ft);
        let c = gamma - std::f64::consts::PI;
        // beta = c - delta, an interval of length dhi - dlo, modulo 2 pi.
        let betas = Interval::new(c - dhi, c - dlo);
        let half = std::f64::consts::FRAC_PI_2;
        let window = Interval::new(-half, half);
        let tau = std::f64::consts::TAU;
        let covered: f64 = (-3..=3)
            .map(|k| {
                let shifted = Interval::new(betas.lo + k as f64 * tau, betas.hi + k as f64 * tau);
                shifted.intersect(window).length()
            })
            .sum();
        covered / std::f64::consts::PI
    }

    /// The weight of a line state (1, 2, 12, 13) at `theta1`, on the line
    /// `theta2 = phi2` (`theta2` is not asked: off the line these states
    /// have no density). Link 1: `max(0, l1 - |tau1| / Fmax) / l1` on its
    /// side of `phi1` (`tau1 <= 0` inside, `>= 0` outside), the share of
    /// contact lengths at which the force stays within `Fmax`; J2 corner:
    /// the feasible share of the `(nu, r)` square. 0 for other states.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_gripper::{ContactState, Feasibility, GripperConfig};
    ///
    /// let config = GripperConfig::default_config()?;
    /// let f = Feasibility::new(&config);
    /// let d = 5f64.to_radians();
    /// // tau1 = 0.5 N m/rad * 5 deg = 0.0436 N m: a contact nearer J1 than
    /// // tau1 / Fmax = 21.8 mm would need more than 2 N.
    /// let want = (0.07 - 0.5 * d / 2.0) / 0.07;
    /// assert!((f.line_weight(ContactState::Link1Out, config.phi1 + d) - want).abs() < 1e-12);
    /// // Link1 In needs theta1 <= phi1.
    /// assert_eq!(f.line_weight(ContactState::Link1In, config.phi1 + d), 0.0);
    /// # Ok::<(), pomdp_gripper::Error>(())
    /// ```
    pub fn line_weight(&self, state: ContactState, theta1: f64) -> f64 {
        let p = &self.config.params;
        let tau1 = self.finger.k1 * (theta1 - self.config.phi1);
        match state {
            ContactState::Link1In | ContactState::Link1Out => {
                let side_ok = if state == ContactState::Link1In {
                    tau1 <= 0.0
                } else {
                    tau1 >= 0.0
                };
                if side_ok {
                    (p.l1 - tau1.abs() / p.f_max).max(0.0) / p.l1
                } else {
                    0.0
                }
            }
            ContactState::Tip1In | ContactState::Tip1Out => self.corner_weight(state == ContactState::Tip1Out, theta1),
            _ => 0.0,
        }
    }

    /// The feasible fraction of the `(nu, r)` square at the J2 corner.
    fn corner_weight(&self, outer: bool, theta1: f64) -> f64 {
        let p = &self.config.params;
        let tau1 = self.finger.k1 * (theta1 - self.config.phi1);
        let n1 = n(theta1);
        let n2 = n(theta1 + self.config.phi2);
        let (from, to) = if outer { (-n1, -n2) } else { (n1, n2) };
        let a0 = from.y.atan2(from.x);
        let mut sweep = to.y.atan2(to.x) - a0;
        // The cone is the shorter arc between the two normals.
        while sweep > std::f64::consts::PI {
            sweep -= std::f64::consts::TAU;
        }
        while sweep < -std::f64::consts::PI {
            sweep += std::f64::consts::TAU;
        }
        let k = CORNER_SAMPLES;
        let mut feasible = 0usize;
        for i in 0..k {
            let angle = a0 + sweep * (i as f64 + 0.5) / k as f64;
            let nu = Vector2::new(angle.cos(), angle.sin());
            let tangent = Vector2::new(-nu.y, nu.x);
            for j in 0..k {
                let r = -p.mu_max + 2.0 * p.mu_max * (j as f64 + 0.5) / k as f64;
                let d = -nu + r * tangent;
                let along = p.l1 * d.dot(&n1);
                let ok = if tau1 == 0.0 {
                    true
                } else if along == 0.0 {
                    false
                } else {
                    let normal = tau1 / along;
                    normal >= 0.0 && normal * d.norm() <= p.f_max
                };
                feasible += usize::from(ok);
            }
        }
        feasible as f64 / (k * k) as f64
    }

    /// The weight of an area state (3-11) at `(theta1, theta2)`: feasible
    /// contact length (m) for link-2 states, feasible fraction of normals
    /// for tip states; 0 for the other states.
    pub fn area_weight(&self, state: ContactState, theta1: f64, theta2: f64) -> f64 {
        match self.link2_interval(state, theta1, theta2) {
            Some(i) => i.length(),
            None => self.tip_weight(state, theta1, theta2),
        }
    }
}

impl Feasibility<'_> {
    /// The weight of a possibly refined state at `(theta1, theta2)`: a link
    /// state's feasible contact lengths are cut to its sub-region. Summing
    /// the weights of a link state's sub-regions gives the unrefined weight.
    /// Line states are weighed as on the line `theta2 = phi2` whatever
    /// `theta2` is; No Contact, a point mass, has weight 0 here (the
    /// observation model places it).
    pub fn weight(&self, state: GraspState, theta1: f64, theta2: f64) -> f64 {
        let p = &self.config.params;
        let region = |len: f64| {
            state
                .region
                .map_or(Interval::new(f64::NEG_INFINITY, f64::INFINITY), |(k, of)| {
                    Interval::new(len * k as f64 / of as f64, len * (k + 1) as f64 / of as f64)
                })
        };
        match state.contact {
            ContactState::Link1In | ContactState::Link1Out if state.region.is_some() => {
                let tau1 = self.finger.k1 * (theta1 - self.config.phi1);
                let side_ok = if state.contact == ContactState::Link1In {
                    tau1 <= 0.0
                } else {
                    tau1 >= 0.0
                };
                if !side_ok {
                    return 0.0;
                }
                // Feasible l: |tau1| / l <= Fmax, l in [0, l1].
                Interval::new(tau1.abs() / p.f_max, p.l1)
                    .intersect(region(p.l1))
                    .length()
                    / p.l1
            }
            c if is_line_state(c) => self.line_weight(c, theta1),
            c => match self.link2_interval(c, theta1, theta2) {
                Some(i) => i.intersect(region(p.l2)).length(),
                None => self.tip_weight(c, theta1, theta2),
            },
        }
    }
}

/// Whether a state's support is the line `theta2 = phi2`: states 1, 2, 12
/// and 13, whose contacts leave J2 unloaded.
pub fn is_line_state(state: ContactState) -> bool {
    matches!(
        state,
        ContactState::Link1In | ContactState::Tip1In | ContactState::Tip1Out | ContactState::Link1Out
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::GripperConfig;
    use ContactState::*;
    use rand::{Rng, SeedableRng};

    fn config() -> GripperConfig {
        GripperConfig::default_config().unwrap()
    }

    /// The fraction of contact lengths in (0, l2] that satisfy the state's
    /// constraints, by dense sampling of `s` and the closed-form force.
    fn sampled_link2_fraction(f: &Feasibility<'_>, c: &GripperConfig, state: ContactState, th1: f64, th2: f64) -> f64 {
        let p = &c.params;
        let (rlo, rhi) = ratio_range(state, p.mu_min, p.mu_max).unwrap();
        let inside = (3..=5).contains(&state.number());
        let m = 200_000;
        let mut ok = 0;
        for k in 0..m {
            let s = p.l2 * (k as f64 + 0.5) / m as f64;
            if inside && s < c.l_low(th2) {
                continue;
            }
            let Some((ft, fn_)) = f.finger().link2_force(th1, th2, s) else {
                continue;
            };
            let side = if inside { fn_ < 0.0 } else { fn_ > 0.0 };
            let r = ft / fn_.abs();
            if side && (rlo..=rhi).contains(&r) && ft.hypot(fn_) <= p.f_max {
                ok += 1;
            }
        }
        ok as f64 / m as f64
    }

    #[test]
    fn exact_link2_intervals_agree_with_dense_sampling() {
        let c = config();
        let f = Feasibility::new(&c);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut nonzero = 0;
        for _ in 0..40 {
            let th1 = c.theta1_range.0 + rng.random::<f64>() * (c.theta1_range.1 - c.theta1_range.0);
            let th2 = c.theta2_range.0 + rng.random::<f64>() * (c.theta2_range.1 - c.theta2_range.0);
            for state in [
                Link2InSlipUp,
                Link2InRoll,
                Link2InSlipDown,
                Link2OutSlipUp,
                Link2OutRoll,
                Link2OutSlipDown,
            ] {
                let exact = f.link2_interval(state, th1, th2).unwrap().length() / c.params.l2;
                let sampled = sampled_link2_fraction(&f, &c, state, th1, th2);
                assert!(
                    (exact - sampled).abs() < 1e-3,
                    "{state} at ({th1}, {th2}): {exact} vs {sampled}"
                );
                nonzero += usize::from(exact > 0.0);
            }
        }
        assert!(nonzero > 10, "the random observations should hit feasible states");
    }

    #[test]
    fn tip_weights_agree_with_dense_sampling_of_normals() {
        let c = config();
        let f = Feasibility::new(&c);
        let p = &c.params;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let mut nonzero = 0;
        for _ in 0..40 {
            let th1 = c.phi1 + (rng.random::<f64>() - 0.5) * 0.6;
            let th2 = c.phi2 + (rng.random::<f64>() - 0.5) * 0.6;
            let Some((ft, fn_)) = f.finger().link2_force(th1, th2, p.l2) else {
                continue;
            };
            let t2 = crate::kinematics::t(th1 + th2);
            let n2 = crate::kinematics::n(th1 + th2);
            let force = ft * t2 + fn_ * n2;
            for state in [Tip2SlipOut, Tip2Stick, Tip2SlipIn] {
                let (rlo, rhi) = ratio_range(state, p.mu_min, p.mu_max).unwrap();
                let m = 100_000;
                let mut ok = 0;
                for k in 0..m {
                    let beta = -std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * (k as f64 + 0.5) / m as f64;
                    let nu = beta.cos() * t2 + beta.sin() * n2;
                    let tangent = -beta.sin() * t2 + beta.cos() * n2;
                    let normal = -force.dot(&nu);
                    let ratio = force.dot(&tangent) / normal;
                    if force.norm() <= p.f_max && normal >= 0.0 && (rlo..=rhi).contains(&ratio) {
                        ok += 1;
                    }
                }
                let sampled = ok as f64 / m as f64;
                let exact = f.tip_weight(state, th1, th2);
                assert!((exact - sampled).abs() < 1e-3, "{state}: {exact} vs {sampled}");
                nonzero += usize::from(exact > 0.0);
            }
        }
        assert!(nonzero > 10);
    }

    #[test]
    fn supports_by_side() {
        let c = config();
        let f = Feasibility::new(&c);
        let d = 5f64.to_radians();
        // Outside link-2 states need theta2 > phi2, inside ones theta2 < phi2.
        for th1 in [c.phi1 - d, c.phi1, c.phi1 + d] {
            for state in [Link2OutSlipUp, Link2OutRoll, Link2OutSlipDown] {
                assert_eq!(f.area_weight(state, th1, c.phi2 - d), 0.0);
            }
            for state in [Link2InSlipUp, Link2InRoll, Link2InSlipDown] {
                assert_eq!(f.area_weight(state, th1, c.phi2 + d), 0.0);
            }
        }
        // Link 1: inside only for theta1 <= phi1, outside only above.
        assert_eq!(f.line_weight(Link1In, c.phi1 + d), 0.0);
        assert!(f.line_weight(Link1In, c.phi1 - d) > 0.0);
        assert_eq!(f.line_weight(Link1Out, c.phi1 - d), 0.0);
        // By hand: tau1 = 0.5 * 5 deg = 0.0436 N m; l1 - tau1 / Fmax = 0.0482.
        let want = (0.07 - 0.5 * d / 2.0) / 0.07;
        assert!((f.line_weight(Link1Out, c.phi1 + d) - want).abs() < 1e-12);
        // The inner crease pushes the finger out (tau1 < 0), the outer
        // corner in.
        assert_eq!(f.line_weight(Tip1In, c.phi1 + d), 0.0);
        assert!(f.line_weight(Tip1In, c.phi1 - d) > 0.0);
        assert_eq!(f.line_weight(Tip1Out, c.phi1 - d), 0.0);
        assert!(f.line_weight(Tip1Out, c.phi1 + d) > 0.0);
    }
}
