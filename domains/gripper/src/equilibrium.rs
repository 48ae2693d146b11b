//! Quasi-static equilibrium of one compliant finger against a rigid object,
//! with penalty contacts (section 7 of the reference).
//!
//! Each link is a segment; its contact is the point of the segment deepest
//! inside the object, found in closed form
//! ([`crate::geometry::PreparedShape::segment_distance`]), so a contact
//! slides along the link continuously. The finger's angles minimise the potential energy
//! `E(theta) = 1/2 sum_i k_i (theta_i - phi_i)^2 + 1/2 k_c sum_c depth_c^2`
//! (plus a stiff spring past each joint limit);
//! at the minimum `K (theta - phi) = sum_c J_c^T F_c`, `F_c = k_c depth_c n_c`.
//! The solver is a damped Newton method with the Gauss-Newton Hessian
//! `K + k_c sum_p J_p^T n_p n_p^T J_p` and a backtracking line search on `E`,
//! warm-started from the previous configuration.
//!
//! Friction (Coulomb, stick/slip) comes from tangential springs anchored on
//! the object: a sample that touches is anchored where it touched, the
//! spring `F_t = -k_t u` (with `u` the sample's tangential displacement from
//! its anchor) holds it while `|F_t| <= mu N`, and past that the anchor is
//! dragged along so that `|F_t| = mu N` (the return map); the equilibrium is
//! solved again until no anchor moves.

use nalgebra::{Matrix2, Point2, Vector2};

use crate::error::{Error, Result};
use crate::geometry::{AsPrepared, PreparedShape};
use crate::kinematics::{ContactPoint, Finger, LIMIT_STIFFNESS, t};

/// `|u| / (mu depth)` beyond which a regularised friction spring counts as
/// sliding: `tanh(3) = 0.995` of the Coulomb limit.
pub const SATURATION: f64 = 3.0;

/// Residual torque (N m) accepted when the solve can make no more progress
/// (a contact entering or leaving, or a friction spring saturating, makes
/// the residual non-smooth there): 1e-4 N m moves J2 (stiffness 0.2 N m/rad)
/// by 5e-4 rad, 0.03 deg, against a sensor noise of 1 deg.
const STALL_TOLERANCE: f64 = 1e-4;

/// Iterations over which the residual must at least halve; a solve that
/// does not is stalled.
const STALL_WINDOW: usize = 8;

/// Penalty-contact settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactModel {
    /// Normal stiffness of the penalty springs (N/m).
    pub stiffness: f64,
    /// Golden-section iterations that located a link's deepest point. The
    /// point is now found in closed form
    /// ([`crate::geometry::PreparedShape::segment_distance`]) and this is
    /// ignored; the field stays so that code that sets it still builds.
    pub search_iterations: usize,
}

impl Default for ContactModel {
    fn default() -> Self {
        Self {
            stiffness: 1e4,
            // 0.618^48 of a 70-mm link is below 1e-11 m.
            search_iterations: 48,
        }
    }
}

/// One penetrating contact sample at equilibrium.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactForce {
    /// The contact slot: `3 * link + k` with `k` 0 for a point inside the
    /// link, 1 for its upper end and 2 for its lower end (link 2 owns the
    /// J2 corner).
    pub sample: usize,
    pub at: ContactPoint,
    pub point: Point2<f64>,
    /// Penetration depth (positive).
    pub depth: f64,
    /// The object's outward normal.
    pub normal: Vector2<f64>,
    /// Force by the object on the finger (normal and friction).
    pub force: Vector2<f64>,
    /// Whether the sample slipped during the last solve.
    pub slipping: bool,
}

/// The friction state of one sample in contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Friction {
    /// Held by a spring along `tangent` (the object's tangent when the
    /// spring was set, kept fixed so that the spring has an exact
    /// potential) to an anchor on the object.
    Stick {
        anchor: Point2<f64>,
        tangent: Vector2<f64>,
        /// The finger's material point that the spring holds.
        material: ContactPoint,
    },
    /// Sliding: friction `mu N` opposes the tangential direction `sign`
    /// (+1 along the object's tangent `(-n_y, n_x)`).
    Slip(f64),
}

/// The friction state of the samples, carried from one increment to the
/// next.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ContactMemory {
    friction: Vec<Option<Friction>>,
}

/// A solved configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Equilibrium {
    pub theta: (f64, f64),
    pub contacts: Vec<ContactForce>,
    pub iterations: usize,
}

impl Equilibrium {
    /// The total contact force on the finger.
    pub fn total_force(&self) -> Vector2<f64> {
        self.contacts.iter().map(|c| c.force).sum()
    }
}

/// The finger's joints and link directions at one configuration. A Newton
/// evaluation needs them for the contact search, every contact's Jacobian
/// and every friction spring's material point: computing the sines and
/// cosines once per evaluation rather than per use is a tenth of the
/// simulator's time.
struct Frame {
    j1: Point2<f64>,
    j2: Point2<f64>,
    t1: Vector2<f64>,
    n1: Vector2<f64>,
    t2: Vector2<f64>,
    n2: Vector2<f64>,
    l1: f64,
}

impl Frame {
    fn new(finger: &Finger, j1: Point2<f64>, th: Vector2<f64>) -> Self {
        let (t1, t2) = (t(th.x), t(th.x + th.y));
        Self {
            j1,
            j2: j1 + finger.l1 * t1,
            t1,
            // n(a) = (-cos a, sin a) from t(a) = (-sin a, -cos a).
            n1: Vector2::new(t1.y, -t1.x),
            t2,
            n2: Vector2::new(t2.y, -t2.x),
            l1: finger.l1,
        }
    }

    /// Where a material point of the finger is, in the palm frame.
    fn point(&self, at: ContactPoint) -> Point2<f64> {
        match at {
            ContactPoint::Link1(l) => self.j1 + l * self.t1,
            ContactPoint::Link2(s) => self.j2 + s * self.t2,
        }
    }

    /// [`Finger::jacobian`] at this configuration.
    fn jacobian(&self, at: ContactPoint) -> Matrix2<f64> {
        match at {
            ContactPoint::Link1(l) => Matrix2::from_columns(&[l * self.n1, Vector2::zeros()]),
            ContactPoint::Link2(s) => Matrix2::from_columns(&[self.l1 * self.n1 + s * self.n2, s * self.n2]),
        }
    }
}

/// The contacts of the two links: for each, the point of the link deepest
/// inside the object, if it is inside. A link-1 contact at J2 itself is left
/// to link 2, which owns the corner.
fn link_contacts(
    finger: &Finger,
    frame: &Frame,
    shape: &PreparedShape,
) -> Vec<(usize, ContactPoint, Point2<f64>, crate::geometry::Proximity)> {
    let mut out = Vec::new();
    let (centre, radius) = shape.bounding_circle();
    for link in 0..2 {
        let (start, along, len) = if link == 0 {
            (frame.j1, frame.t1, finger.l1)
        } else {
            (frame.j2, frame.t2, finger.l2)
        };
        let at = |x: f64| {
            if link == 0 {
                ContactPoint::Link1(x)
            } else {
                ContactPoint::Link2(x)
            }
        };
        let end = start + len * along;
        // Most of the time a link is nowhere near the object: skip the
        // search when the segment misses the object's bounding circle.
        let u = (centre - start).dot(&along).clamp(0.0, len);
        if (start + u * along - centre).norm() > radius {
            continue;
        }
        // The signed distance to a convex object is convex along a link.
        let depth = shape.segment_depth(start, end);
        // A deepest point inside the link is one contact. When the deepest
        // point is an end, every end that is inside is a contact: a link
        // lying flat on a face presses with both ends, and keeping only the
        // deeper one would make the contact jump from end to end.
        let at_end = depth.at_a <= depth.deepest || depth.at_b <= depth.deepest;
        let candidates: &[usize] = if at_end { &[1, 2] } else { &[0] };
        for &slot in candidates {
            // A link-1 contact at J2 belongs to link 2, which owns the corner.
            if link == 0 && slot == 2 {
                continue;
            }
            let (p, x) = match slot {
                1 => (start, 0.0),
                2 => (end, len),
                _ => (start + depth.t * len * along, depth.t * len),
            };
            let prox = shape.proximity(p);
            if prox.signed_distance < 0.0 {
                out.push((link * 3 + slot, at(x), p, prox));
            }
        }
    }
    out
}

/// Contact slots: for each link, an interior contact and one per end.
const SLOTS: usize = 6;

/// Hands each touching slot without a friction state the state of a slot
/// on the same link that no longer touches: a contact whose deepest point
/// moved between the link's interior and an end is the same contact, and
/// dropping its spring would make the force jump.
fn inherit_siblings(friction: &mut [Option<Friction>], touching: &[usize]) {
    for &k in touching {
        if friction.get(k).copied().flatten().is_some() {
            continue;
        }
        let sibling = (3 * (k / 3)..3 * (k / 3) + 3)
            .find(|&j| j != k && !touching.contains(&j) && friction.get(j).copied().flatten().is_some());
        if let Some(j) = sibling {
            friction[k] = friction[j].take();
        }
    }
}

struct Evaluation {
    /// Potential energy, counting stuck friction springs (sliding friction
    /// has none).
    energy: f64,
    gradient: Vector2<f64>,
    hessian: Matrix2<f64>,
    contacts: Vec<ContactForce>,
}

fn evaluate(
    finger: &Finger,
    j1: Point2<f64>,
    shape: &PreparedShape,
    model: &ContactModel,
    mu: f64,
    friction: &[Option<Friction>],
    th: Vector2<f64>,
) -> Evaluation {
    let defl = Vector2::new(th.x - finger.phi1, th.y - finger.phi2);
    let k = Matrix2::new(finger.k1, 0.0, 0.0, finger.k2);
    let mut energy = 0.5 * (finger.k1 * defl.x * defl.x + finger.k2 * defl.y * defl.y);
    let mut gradient = k * defl;
    let mut hessian = k;
    for (joint, ((lo, hi), angle)) in finger.limits.iter().zip([th.x, th.y]).enumerate() {
        let beyond = if angle < *lo {
            angle - lo
        } else if angle > *hi {
            angle - hi
        } else {
            continue;
        };
        energy += 0.5 * LIMIT_STIFFNESS * beyond * beyond;
        gradient[joint] += LIMIT_STIFFNESS * beyond;
        hessian[(joint, joint)] += LIMIT_STIFFNESS;
    }
    let mut contacts = Vec::new();
    let kc = model.stiffness;
    let frame = Frame::new(finger, j1, th);
    let found = link_contacts(finger, &frame, shape);
    let mut friction = friction.to_vec();
    friction.resize(SLOTS, None);
    inherit_siblings(&mut friction, &found.iter().map(|c| c.0).collect::<Vec<_>>());
    for (sample, at, p, prox) in found {
        let depth = -prox.signed_distance;
        let n = prox.normal;
        let tangent = Vector2::new(-n.y, n.x);
        let jac = frame.jacobian(at);
        let jn = jac.transpose() * n;
        let normal_force = kc * depth * n;
        energy += 0.5 * kc * depth * depth;
        gradient -= jac.transpose() * normal_force;
        hessian += kc * jn * jn.transpose();
        let mut force = normal_force;
        let mut slipping = false;
        match friction.get(sample).copied().flatten() {
            Some(Friction::Stick {
                anchor,
                tangent: fixed,
                material,
            }) => {
                // The spring holds a material point, so it has an exact
                // potential; over one small increment that point stays at
                // the contact.
                let q = frame.point(material);
                let u = (q - anchor).dot(&fixed);
                // Regularised Coulomb friction: a spring of stiffness k_c for
                // small u that saturates smoothly at mu N (tanh), so that the
                // stick/slip boundary has no kink for Newton to stall on.
                let scale = (mu * depth).max(1e-12);
                let x = u / scale;
                let spring = -mu * kc * depth * x.tanh() * fixed;
                let sech2 = 1.0 - x.tanh() * x.tanh();
                let jm = frame.jacobian(material);
                let jf = jm.transpose() * fixed;
                gradient -= jm.transpose() * spring;
                hessian += kc * sech2 * jf * jf.transpose();
                force += spring;
                slipping = x.abs() >= SATURATION;
            }
            Some(Friction::Slip(sign)) => {
                // F_t = -sign mu kc depth tangent; depth falls as the point
                // moves along n.
                let sliding = -sign * mu * kc * depth * tangent;
                gradient -= jac.transpose() * sliding;
                hessian -= sign * mu * kc * (jac.transpose() * tangent) * jn.transpose();
                force += sliding;
                slipping = true;
            }
            None => {}
        }
        contacts.push(ContactForce {
            sample,
            at,
            point: p,
            depth,
            normal: n,
            force,
            slipping,
        });
    }
    Evaluation {
        energy,
        gradient,
        hessian,
        contacts,
    }
}

/// Solves for the frictionless equilibrium of the right finger with J1 at
/// `j1`, starting from `start` (the previous angles).
pub fn solve_equilibrium(
    finger: &Finger,
    j1: Point2<f64>,
    shape: &(impl AsPrepared + ?Sized),
    model: &ContactModel,
    start: (f64, f64),
) -> Result<Equilibrium> {
    newton(finger, j1, &shape.as_prepared(), model, 0.0, &[], start)
}

/// Solves for the equilibrium with Coulomb friction `mu`, updating the
/// friction states in `memory` (warm start from `start`).
///
/// Every contact starts the increment sticking (a slipping one anchored at
/// the edge of its friction cone); a stuck contact whose spring leaves the
/// cone switches to slipping and the equilibrium is solved again, until no
/// contact switches. A new contact sticks where it touched.
pub fn solve_with_friction(
    finger: &Finger,
    j1: Point2<f64>,
    shape: &(impl AsPrepared + ?Sized),
    model: &ContactModel,
    mu: f64,
    start: (f64, f64),
    memory: &mut ContactMemory,
) -> Result<Equilibrium> {
    let shape = &*shape.as_prepared();
    memory.friction.resize(SLOTS, None);
    // Re-anchor every stuck contact at its current contact point, keeping
    // its friction force, so that a rolling contact point carries its force
    // along.
    let th0 = Vector2::new(start.0, start.1);
    let frame0 = Frame::new(finger, j1, th0);
    let current = link_contacts(finger, &frame0, shape);
    inherit_siblings(&mut memory.friction, &current.iter().map(|c| c.0).collect::<Vec<_>>());
    for slot in 0..SLOTS {
        let Some((_, at, p, prox)) = current.iter().find(|c| c.0 == slot).copied() else {
            memory.friction[slot] = None;
            continue;
        };
        if let Some(Friction::Stick {
            anchor,
            tangent,
            material,
        }) = memory.friction[slot]
        {
            let u = (frame0.point(material) - anchor).dot(&tangent);
            let fresh = Vector2::new(-prox.normal.y, prox.normal.x);
            memory.friction[slot] = Some(Friction::Stick {
                anchor: p - u * fresh,
                tangent: fresh,
                material: at,
            });
        }
    }
    let eq = newton(finger, j1, shape, model, mu, &memory.friction, start)?;
    let touching: Vec<usize> = eq.contacts.iter().map(|c| c.sample).collect();
    inherit_siblings(&mut memory.friction, &touching);
    for (k, slot) in memory.friction.iter_mut().enumerate() {
        if !touching.contains(&k) {
            *slot = None;
        }
    }
    let frame = Frame::new(finger, j1, Vector2::new(eq.theta.0, eq.theta.1));
    for c in &eq.contacts {
        let tangent = Vector2::new(-c.normal.y, c.normal.x);
        let slot = &mut memory.friction[c.sample];
        *slot = match *slot {
            // A new contact sticks where it touched.
            None | Some(Friction::Slip(_)) => Some(Friction::Stick {
                anchor: c.point,
                tangent,
                material: c.at,
            }),
            // A saturated spring slid: drag its anchor (the return map) so
            // that it starts the next increment at the saturation point.
            Some(Friction::Stick {
                anchor,
                tangent: fixed,
                material,
            }) => {
                let u = (frame.point(material) - anchor).dot(&fixed);
                let limit = SATURATION * mu * c.depth;
                let anchor = if u.abs() > limit {
                    frame.point(material) - u.signum() * limit * fixed
                } else {
                    anchor
                };
                Some(Friction::Stick {
                    anchor,
                    tangent: fixed,
                    material,
                })
            }
        };
    }
    Ok(eq)
}

fn newton(
    finger: &Finger,
    j1: Point2<f64>,
    shape: &PreparedShape,
    model: &ContactModel,
    mu: f64,
    friction: &[Option<Friction>],
    start: (f64, f64),
) -> Result<Equilibrium> {
    let mut th = Vector2::new(start.0, start.1);
    // Converged when the torque residual is below 1e-9 N m. The line search
    // decreases the potential energy, or, when a contact slides (sliding
    // friction has no potential), the residual norm.
    // Frictionless solves descend the energy; with friction (which may
    // slide, and then has no potential) the residual norm.
    let conservative = mu == 0.0;
    let merit = |e: &Evaluation| if conservative { e.energy } else { e.gradient.norm() };
    // The Gauss-Newton matrix is exact for frictionless contacts on straight
    // faces; with friction springs or a contact on a curved face a step may
    // then make slow progress, and from there on the solve uses the
    // residual's finite-difference Jacobian (exact Newton).
    let mut exact_jacobian = false;
    let mut history: Vec<f64> = Vec::new();
    for iteration in 0..200 {
        let e = evaluate(finger, j1, shape, model, mu, friction, th);
        let residual = e.gradient.norm();
        let stalled = iteration >= STALL_WINDOW && residual > 0.5 * history[iteration - STALL_WINDOW];
        history.push(residual);
        if residual <= 1e-9 || (stalled && residual <= STALL_TOLERANCE) {
            return Ok(Equilibrium {
                theta: (th.x, th.y),
                contacts: e.contacts,
                iterations: iteration,
            });
        }
        if stalled {
            return Err(Error::Simulation(format!(
                "the equilibrium solve stalled with a residual torque of {residual:e} N m"
            )));
        }
        let analytic = e.hessian.try_inverse().map(|h| -(h * e.gradient));
        let step = if exact_jacobian {
            finite_difference_jacobian(|x| evaluate(finger, j1, shape, model, mu, friction, x).gradient, th)
                .try_inverse()
                .map(|j| -(j * e.gradient))
                .or(analytic)
        } else {
            analytic
        }
        .ok_or_else(|| Error::Simulation("singular equilibrium Jacobian".into()))?;
        let mut alpha = 1.0;
        loop {
            let trial = th + alpha * step;
            let moved = trial != th;
            let decrease = if conservative {
                1e-4 * alpha * step.dot(&-e.gradient)
            } else {
                1e-4 * alpha * residual
            };
            let next = evaluate(finger, j1, shape, model, mu, friction, trial);
            if moved && merit(&next) <= merit(&e) - decrease {
                if !conservative && next.gradient.norm() > 0.5 * residual {
                    exact_jacobian = true;
                }
                th = trial;
                break;
            }
            alpha *= 0.5;
            if alpha < 1e-10 || !moved {
                // Contacts entering and leaving between samples make the
                // residual piecewise smooth; a stall at a tiny residual is
                // an equilibrium.
                if residual <= STALL_TOLERANCE {
                    return Ok(Equilibrium {
                        theta: (th.x, th.y),
                        contacts: e.contacts,
                        iterations: iteration,
                    });
                }
                // The Gauss-Newton matrix leaves out the friction springs'
                // and the contact geometry's curvature, which matter at a
                // stick/slip transition: fall back to Levenberg-Marquardt
                // steps on the residual with its finite-difference Jacobian.
                match levenberg_marquardt_step(
                    |x| evaluate(finger, j1, shape, model, mu, friction, x).gradient,
                    th,
                    e.gradient,
                ) {
                    Some(next) => {
                        th = next;
                        break;
                    }
                    None => {
                        return Err(Error::Simulation(format!(
                            "the equilibrium solve stalled with a residual torque of {residual:e} N m"
                        )));
                    }
                }
            }
        }
        if !(th.x.is_finite() && th.y.is_finite()) {
            return Err(Error::Simulation("the equilibrium solve diverged".into()));
        }
    }
    Err(Error::Simulation(
        "the equilibrium solve did not converge in 200 iterations".into(),
    ))
}

/// The Jacobian of `residual` at `th` by central differences.
fn finite_difference_jacobian(residual: impl Fn(Vector2<f64>) -> Vector2<f64>, th: Vector2<f64>) -> Matrix2<f64> {
    // 1e-7 rad is far above rounding in the angles and far below the
    // quasi-static motion of one increment.
    let h = 1e-7;
    let column = |k: usize| {
        let mut d = Vector2::zeros();
        d[k] = h;
        (residual(th + d) - residual(th - d)) / (2.0 * h)
    };
    Matrix2::from_columns(&[column(0), column(1)])
}

/// One Levenberg-Marquardt step on the residual `r(theta)`: the damping
/// grows until `|r|` falls, `None` when no damping helps.
fn levenberg_marquardt_step(
    residual: impl Fn(Vector2<f64>) -> Vector2<f64>,
    th: Vector2<f64>,
    r: Vector2<f64>,
) -> Option<Vector2<f64>> {
    let jac = finite_difference_jacobian(&residual, th);
    let jtj = jac.transpose() * jac;
    let jtr = jac.transpose() * r;
    let scale = jtj.trace().max(1e-12);
    let norm = r.norm();
    for k in 0..24 {
        let lambda = if k == 0 { 0.0 } else { scale * 1e-8 * 10f64.powi(k / 2) };
        let Some(inv) = (jtj + Matrix2::identity() * lambda).try_inverse() else {
            continue;
        };
        let trial = th - inv * jtr;
        if trial.x.is_finite() && trial.y.is_finite() && trial != th && residual(trial).norm() < norm * (1.0 - 1e-6) {
            return Some(trial);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Shape;
    use crate::kinematics::n;

    fn finger() -> Finger {
        crate::scene::finger_of(&crate::config::GripperConfig::default_config().unwrap())
    }

    #[test]
    fn no_contact_stays_at_rest() {
        let f = finger();
        let far = Shape::Circle {
            centre: (0.5, 0.5),
            radius: 0.01,
        };
        let e = solve_equilibrium(&f, Point2::origin(), &far, &ContactModel::default(), (0.3, 0.9)).unwrap();
        assert!((e.theta.0 - f.phi1).abs() < 1e-9 && (e.theta.1 - f.phi2).abs() < 1e-9);
        assert!(e.contacts.is_empty());
    }

    #[test]
    fn joint_stops_hold_the_finger_inside_its_limits() {
        // A wall 20 mm above the resting tip pushes J2 far into flexion.
        let free = Finger {
            limits: crate::kinematics::UNLIMITED,
            ..finger()
        };
        let rest = free.pose(Point2::origin(), free.phi1, free.phi2);
        let top = rest.tip.y + 0.020;
        let wall = Shape::Polygon {
            vertices: vec![(-1.0, top - 1.0), (1.0, top - 1.0), (1.0, top), (-1.0, top)],
            corner_radius: 0.0,
        };
        let m = ContactModel::default();
        let unlimited = solve_equilibrium(&free, Point2::origin(), &wall, &m, (free.phi1, free.phi2)).unwrap();
        let hi = free.phi2 + 0.1;
        assert!(unlimited.theta.1 > hi + 0.05, "{:?}", unlimited.theta);
        let stopped = Finger {
            limits: [(f64::NEG_INFINITY, f64::INFINITY), (0.0, hi)],
            ..free
        };
        let e = solve_equilibrium(&stopped, Point2::origin(), &wall, &m, (free.phi1, free.phi2)).unwrap();
        // The stop gives way by its torque over LIMIT_STIFFNESS at most.
        let k2_torque = free.k2 * (e.theta.1 - free.phi2);
        let give = e.theta.1 - hi;
        assert!(give > 0.0 && give < 0.5 / LIMIT_STIFFNESS, "give {give}");
        // Joint 2's balance: k2 (theta2 - phi2) + stop torque = the contact's.
        let contact: Vector2<f64> = e
            .contacts
            .iter()
            .map(|c| stopped.jacobian(e.theta.0, e.theta.1, c.at).transpose() * c.force)
            .sum();
        assert!((k2_torque + LIMIT_STIFFNESS * give - contact.y).abs() < 1e-9);
    }

    #[test]
    fn frictionless_wall_at_the_tip_matches_the_closed_form() {
        let f = finger();
        let rest = f.pose(Point2::origin(), f.phi1, f.phi2);
        // A wide square whose top face sits 2 mm above the resting tip: the
        // tip presses straight down on it.
        let top = rest.tip.y + 0.002;
        let wall = Shape::Polygon {
            vertices: vec![(-1.0, top - 1.0), (1.0, top - 1.0), (1.0, top), (-1.0, top)],
            corner_radius: 0.0,
        }
        .check()
        .unwrap();
        let e = solve_equilibrium(&f, Point2::origin(), &wall, &ContactModel::default(), (f.phi1, f.phi2)).unwrap();
        let (th1, th2) = e.theta;
        // Equilibrium: K (theta - phi) = sum J^T F.
        let tau = f.torques(th1, th2);
        let jt_f: Vector2<f64> = e
            .contacts
            .iter()
            .map(|c| f.jacobian(th1, th2, c.at).transpose() * c.force)
            .sum();
        assert!((tau - jt_f).norm() < 1e-9, "{tau:?} vs {jt_f:?}");
        // Only the tip touches, and the force is the wall's normal (+y).
        assert!(
            e.contacts.iter().all(|c| c.at == ContactPoint::Link2(f.l2)),
            "{:?}",
            e.contacts
        );
        let force = e.total_force();
        assert!(force.x.abs() < 1e-12 && force.y > 0.0);
        // The closed form for a tip contact recovers the force from the
        // deflections alone.
        let (ft, fn_) = f.link2_force(th1, th2, f.l2).unwrap();
        let (t2, n2) = (t(th1 + th2), n(th1 + th2));
        // The residual torque is below 1e-9 N m; through 1 / (l1 sin theta2)
        // that leaves the force good to about 1e-7 N.
        assert!(
            (ft * t2 + fn_ * n2 - force).norm() < 1e-6,
            "{:?}",
            ft * t2 + fn_ * n2 - force
        );
        // And the penetration is what the spring needs: |F| / k_c.
        assert!((e.contacts[0].depth - force.norm() / 1e4).abs() < 1e-12);
    }
}
