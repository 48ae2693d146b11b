//! Quasi-static equilibrium of one compliant finger against a rigid object,
//! with penalty contacts (`docs/grasp-domain.md`, "The simulator").
//!
//! Each link is a segment; its contact is the point of the segment deepest
//! inside the object, found in closed form
//! ([`crate::geometry::PreparedShape::segment_distance`]), so a contact
//! slides along the link continuously. The finger's angles minimise the
//! potential energy
//! `E(theta) = 1/2 sum_i k_i (theta_i - phi_i)^2 + 1/2 k_c sum_c depth_c^2`
//! (plus a stiff spring past each joint limit);
//! at the minimum `K (theta - phi) = sum_c J_c^T F_c`, `F_c = k_c depth_c n_c`.
//! The solver is a damped Newton method warm-started from the previous
//! configuration, with the Gauss-Newton Hessian
//! `K + k_c sum_p J_p^T n_p n_p^T J_p`.
//!
//! Friction (Coulomb) comes from tangential springs anchored on the object
//! at the material point that touched, regularised so that they saturate
//! smoothly (`tanh`) at `mu N`; between increments a saturated spring's
//! anchor is dragged along (the return map). A spring whose limit depends on
//! the depth has no potential, so with springs the line search decreases the
//! residual norm, and without them (no friction, or an increment whose
//! contacts are all new or reset) the energy. Where a step makes slow
//! progress the solve switches to the residual's finite-difference Jacobian,
//! corrects rejected trial points back onto curved contact surfaces, and
//! last falls back to Levenberg-Marquardt steps.
//!
//! Units: angles in radians, lengths in metres, forces in newtons, torques
//! in N m; points in a fixed frame with the palm frame's axes
//! ([`crate::kinematics`]), J1 at `j1`.
//!
//! What still fails, rarely (0.07 % of the steps of search episodes, see
//! `examples/search_study.rs`): a link lying nearly flat across a polygon's
//! face, its deepest point jumping between the face's two corners as the
//! link tilts through parallel. With one point contact per link no
//! equilibrium exists there (the resultant would have to lie between the
//! corners); two-point face contacts would remove it.

use nalgebra::{Matrix2, Point2, Vector2};

use crate::error::{Error, Result};
use crate::geometry::{AsPrepared, PreparedShape};
use crate::kinematics::{ContactPoint, Finger, LIMIT_STIFFNESS, t};

/// `|u| / (mu depth)` beyond which a regularised friction spring counts as
/// sliding (`u` its stretch in metres): `tanh(3) = 0.995` of the Coulomb
/// limit.
pub const SATURATION: f64 = 3.0;

/// Residual torque (N m) accepted when the solve can make no more progress
/// (a contact entering or leaving, or a friction spring saturating, makes
/// the residual non-smooth there): 1e-4 N m moves J2 (stiffness 0.2 N m/rad)
/// by 5e-4 rad, 0.03 deg, against a sensor noise of 1 deg.
const STALL_TOLERANCE: f64 = 1e-4;

/// Iterations over which the residual must at least halve; a solve that
/// does not is stalled.
const STALL_WINDOW: usize = 8;

/// Penalty-contact settings. The simulator uses the default (1e4 N/m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactModel {
    /// Normal stiffness of the penalty springs (N/m).
    pub stiffness: f64,
    /// Unused: golden-section iterations for locating a link's deepest
    /// point, which is found in closed form
    /// ([`crate::geometry::PreparedShape::segment_distance`]). The field
    /// stays so that code that sets it still builds.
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
    /// The contact slot: `3 * link + k` (`link` 0 for the base link, 1 for
    /// the distal one) with `k` 0 for a point inside the link, 1 for its
    /// upper end (J1 or J2) and 2 for its lower end (J2 or the tip); link 2
    /// owns the J2 corner, so slot 2 is never used.
    pub sample: usize,
    /// Where on the finger the contact is.
    pub at: ContactPoint,
    /// The contact point on the finger (m).
    pub point: Point2<f64>,
    /// Penetration depth (m, positive).
    pub depth: f64,
    /// The object's outward unit normal at the nearest boundary point.
    pub normal: Vector2<f64>,
    /// Force by the object on the finger (N): the penalty
    /// normal force `k_c depth normal` plus the friction spring's force
    /// along its tangent.
    pub force: Vector2<f64>,
    /// Whether the contact slides: its friction spring is saturated, past
    /// [`SATURATION`], at the Coulomb limit `mu N`.
    pub slipping: bool,
}

/// The friction state of one sample in contact: a regularised spring,
/// which also models sliding (it saturates at `mu N`, see
/// [`solve_with_friction`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Friction {
    /// Held by a spring along `tangent` (the object's tangent when the
    /// spring was set, kept fixed so that the spring has an exact
    /// potential) to an anchor on the object.
    Stick {
        /// The spring's anchor on the object (m).
        anchor: Point2<f64>,
        /// The unit direction along which the spring acts.
        tangent: Vector2<f64>,
        /// The finger's material point that the spring holds.
        material: ContactPoint,
    },
}

/// The friction state of the samples, carried from one increment to the
/// next: one entry per contact slot. The default holds no friction
/// springs (every contact fresh).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ContactMemory {
    friction: Vec<Option<Friction>>,
}

/// A solved configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Equilibrium {
    /// The joint angles `(theta1, theta2)` at equilibrium (radians).
    pub theta: (f64, f64),
    /// The penetrating contacts, at most one per slot (empty without
    /// contact).
    pub contacts: Vec<ContactForce>,
    /// Newton iterations that the solve took.
    pub iterations: usize,
}

impl Equilibrium {
    /// The total contact force on the finger (N): the sum of
    /// the contacts' forces.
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
    /// Potential energy of the joints, their stops and the normal penalty
    /// springs; the merit only where no friction spring acts.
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
        let jac = frame.jacobian(at);
        let jn = jac.transpose() * n;
        let normal_force = kc * depth * n;
        energy += 0.5 * kc * depth * depth;
        gradient -= jac.transpose() * normal_force;
        hessian += kc * jn * jn.transpose();
        let mut force = normal_force;
        let mut slipping = false;
        if let Some(Friction::Stick {
            anchor,
            tangent: fixed,
            material,
        }) = friction.get(sample).copied().flatten()
        {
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
/// `j1` (m), starting from `start` (the previous angles,
/// radians): the minimum of the potential energy reached by a damped Newton
/// descent.
///
/// # Errors
///
/// [`Error::Simulation`] when the solve stalls with a residual torque above
/// 1e-4 N m, meets a singular Jacobian, diverges, or does not converge in
/// 200 iterations.
///
/// # Examples
///
/// ```
/// use nalgebra::Point2;
/// use pomdp_gripper::equilibrium::{ContactModel, solve_equilibrium};
/// use pomdp_gripper::{ContactPoint, Finger, GripperConfig, geometry::Shape};
///
/// let config = GripperConfig::default_config()?;
/// let finger = Finger::from_config(&config);
/// // A wide floor whose top is 2 mm above the resting fingertip.
/// let rest = finger.pose(Point2::origin(), finger.phi1, finger.phi2);
/// let top = rest.tip.y + 0.002;
/// let floor = Shape::Polygon {
///     vertices: vec![(-1.0, top - 1.0), (1.0, top - 1.0), (1.0, top), (-1.0, top)],
///     corner_radius: 0.0,
/// };
/// let start = (finger.phi1, finger.phi2);
/// let eq = solve_equilibrium(&finger, Point2::origin(), &floor, &ContactModel::default(), start)?;
/// // Only the tip touches, pushed straight up (no friction) ...
/// let tip = ContactPoint::Link2(finger.l2);
/// assert!(!eq.contacts.is_empty() && eq.contacts.iter().all(|c| c.at == tip));
/// let force = eq.total_force();
/// assert!(force.x.abs() < 1e-12 && force.y > 0.0);
/// // ... and the joints balance it: K (theta - phi) = J^T F.
/// let (th1, th2) = eq.theta;
/// let jt_f = finger.jacobian(th1, th2, tip).transpose() * force;
/// assert!((finger.torques(th1, th2) - jt_f).norm() < 1e-9);
/// # Ok::<(), pomdp_gripper::Error>(())
/// ```
pub fn solve_equilibrium(
    finger: &Finger,
    j1: Point2<f64>,
    shape: &(impl AsPrepared + ?Sized),
    model: &ContactModel,
    start: (f64, f64),
) -> Result<Equilibrium> {
    newton(finger, j1, &shape.as_prepared(), model, 0.0, &[], start)
}

/// Solves for the equilibrium with Coulomb friction `mu`, warm-started from
/// `start` (radians), reading and updating the friction states in `memory`:
/// one increment of the stick/slip return map.
///
/// Before the solve, every contact that still touches keeps its friction
/// spring, re-anchored at its current contact point along the current
/// surface tangent with the same stretch, so that a rolling contact carries
/// its friction force along; a contact whose deepest point moved to another
/// slot of its link keeps its spring, and the springs of contacts that no
/// longer touch are dropped. In the solve a spring's force saturates
/// smoothly at `mu N`, and a contact past [`SATURATION`] counts as
/// slipping. After it, a new contact gets a spring anchored where it
/// touched (it carries no friction in the increment where it appears), and
/// a saturated spring's anchor is dragged to the saturation point, so that
/// the next increment starts at the Coulomb limit.
///
/// # Errors
///
/// [`Error::Simulation`] as for [`solve_equilibrium`]; `memory` is then
/// left re-anchored but not updated.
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
            None => Some(Friction::Stick {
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
    // decreases the potential energy when no contact carries a friction
    // spring (without friction, or in an increment where every contact is
    // new or its anchors were reset), and the residual norm otherwise
    // (friction whose cone depends on the depth has no potential). The
    // energy is the better guide where it applies: where a finger snaps off
    // a corner no equilibrium lies near the warm start, and descending the
    // energy finds the one it snaps to, while the residual norm has local
    // minima that are not equilibria.
    let conservative = mu == 0.0 || friction.iter().all(Option::is_none);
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
            let mut next = evaluate(finger, j1, shape, model, mu, friction, trial);
            let mut trial = trial;
            if moved && merit(&next) > merit(&e) - decrease {
                if let Some(corrected) = second_order_correction(finger, j1, shape, &e, th, trial) {
                    let again = evaluate(finger, j1, shape, model, mu, friction, corrected);
                    if merit(&again) <= merit(&e) - decrease {
                        (trial, next) = (corrected, again);
                    }
                }
            }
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

/// The signed distance of a contact slot's point at `th`: the deepest point
/// of its link for an interior slot, the link's end otherwise (negative
/// inside).
fn slot_distance(finger: &Finger, frame: &Frame, shape: &PreparedShape, slot: usize) -> f64 {
    let (start, along, len) = if slot / 3 == 0 {
        (frame.j1, frame.t1, finger.l1)
    } else {
        (frame.j2, frame.t2, finger.l2)
    };
    match slot % 3 {
        1 => shape.signed_distance(start),
        2 => shape.signed_distance(start + len * along),
        _ => shape.segment_depth(start, start + len * along).deepest,
    }
}

/// A second-order correction of a rejected Newton trial point. The linear
/// model keeps a contact's depth constant along the surface, but a step
/// tangent to a curved surface (a fingertip on a disc or on a 1-mm rounded
/// corner) lifts the finger off it by `s^2 / 2R` for a travel `s` on a
/// radius `R`: the trial loses a contact of a few micrometres, and the
/// line search shrinks the step to a small fraction of it, iteration after
/// iteration, until the solve counts as stalled (the failures on discs in
/// the search study). Moving the trial back by the least change of angles that gives
/// the contacts their predicted depths follows the surface instead.
fn second_order_correction(
    finger: &Finger,
    j1: Point2<f64>,
    shape: &PreparedShape,
    current: &Evaluation,
    th: Vector2<f64>,
    trial: Vector2<f64>,
) -> Option<Vector2<f64>> {
    let contacts = &current.contacts;
    if contacts.is_empty() || contacts.len() > 2 {
        return None;
    }
    let (frame, moved) = (Frame::new(finger, j1, th), Frame::new(finger, j1, trial));
    // The change of each contact's signed distance per radian, and how far
    // the trial's distance is from the linear prediction.
    let rows: Vec<Vector2<f64>> = contacts
        .iter()
        .map(|c| frame.jacobian(c.at).transpose() * c.normal)
        .collect();
    let gaps: Vec<f64> = contacts
        .iter()
        .zip(&rows)
        .map(|(c, g)| slot_distance(finger, &moved, shape, c.sample) - (g.dot(&(trial - th)) - c.depth))
        .collect();
    let correction = if let [g] = rows[..] {
        let length2 = g.norm_squared();
        if length2 <= 0.0 {
            return None;
        }
        -g * (gaps[0] / length2)
    } else {
        let a = Matrix2::from_rows(&[rows[0].transpose(), rows[1].transpose()]);
        -(a.try_inverse()? * Vector2::new(gaps[0], gaps[1]))
    };
    let corrected = trial + correction;
    (corrected.x.is_finite() && corrected.y.is_finite()).then_some(corrected)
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
    use crate::kinematics::ContactPoint;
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

    /// The finger of the captured states: the default one, written out so
    /// that the states stay what they were if the defaults change.
    fn captured_finger() -> Finger {
        let r = f64::to_radians;
        Finger {
            l1: 0.07,
            l2: 0.05,
            k1: 0.5,
            k2: 0.2,
            phi1: r(25.0),
            phi2: r(45.0),
            limits: [(r(-5.0), r(55.0)), (r(15.0), r(75.0))],
        }
    }

    /// A state captured from the search study (seed 0, scene 53, the 13th
    /// action, a 16-um increment at the end of the subdivisions): the tip
    /// rests on a disc with a few micrometres of penetration and a friction
    /// spring. The old solve stalled here with a residual of 1.5e-3 N m;
    /// now it must solve it, and the result must balance.
    #[test]
    fn a_fingertip_on_a_disc_that_used_to_stall_solves_and_balances() {
        let f = captured_finger();
        let j1 = Point2::new(0.012598683396768305, -0.01076954532248276);
        let disc = Shape::Circle {
            centre: (-0.0737479607977885, -0.0970089438456248),
            radius: 0.011738484403332645,
        };
        let mu = 0.6596706404507944;
        let mut memory = ContactMemory {
            friction: vec![
                None,
                None,
                None,
                None,
                None,
                Some(Friction::Stick {
                    anchor: Point2::new(-0.06582496160594731, -0.08835656731649473),
                    tangent: Vector2::new(-0.7364206846532181, 0.6765238910895058),
                    material: ContactPoint::Link2(0.05),
                }),
            ],
        };
        let start = (0.4524526041116769, 0.8211195260441648);
        let model = ContactModel::default();
        let e = solve_with_friction(&f, j1, &disc, &model, mu, start, &mut memory).unwrap();
        let (th1, th2) = e.theta;
        assert!(th1.is_finite() && th2.is_finite());
        // K (theta - phi) = sum J^T F, to the accepted residual (no joint
        // is at its stop here).
        assert!(th1 > f.limits[0].0 && th1 < f.limits[0].1 && th2 > f.limits[1].0 && th2 < f.limits[1].1);
        let jt_f: Vector2<f64> = e
            .contacts
            .iter()
            .map(|c| f.jacobian(th1, th2, c.at).transpose() * c.force)
            .sum();
        assert!(
            (f.torques(th1, th2) - jt_f).norm() <= STALL_TOLERANCE,
            "{:?}",
            f.torques(th1, th2) - jt_f
        );
        // One contact, at the tip, pushing, its friction within the Coulomb
        // limit of its penalty force, mu k_c depth.
        assert_eq!(e.contacts.len(), 1, "{:?}", e.contacts);
        let c = e.contacts[0];
        assert_eq!(c.at, ContactPoint::Link2(f.l2));
        let penalty = model.stiffness * c.depth;
        let friction = c.force - penalty * c.normal;
        assert!(c.force.dot(&c.normal) > 0.0 && friction.norm() <= mu * penalty * (1.0 + 1e-9));
        // The tip is where the contact says, just inside the disc.
        let tip = j1 + (f.point(th1, th2, ContactPoint::Link2(f.l2)) - Point2::origin());
        let centre = Point2::new(-0.0737479607977885, -0.0970089438456248);
        assert!(((tip - centre).norm() - (0.011738484403332645 - c.depth)).abs() < 1e-12);
    }

    /// Another captured state (seed 0, scene 80): the tip on a pentagon's
    /// rounded corner, solved with fresh friction anchors (the last retry
    /// of an increment). No equilibrium lies near the start: the tip slides
    /// off the corner and comes to rest 11 mm along the next face.
    /// Descending the residual norm stalled at 4.8e-3 N m; descending the
    /// energy, which applies without friction springs, finds the rest.
    #[test]
    fn a_fingertip_slipping_off_a_rounded_corner_finds_where_it_comes_to_rest() {
        let f = captured_finger();
        let j1 = Point2::new(0.017272381669893748, -0.022835841618410666);
        let pentagon = Shape::Polygon {
            vertices: vec![
                (-0.07565790115762909, -0.0975933167761261),
                (-0.07573147619521681, -0.10871963850905064),
                (-0.0651724513456989, -0.11222783502834209),
                (-0.05857304006305439, -0.10326969798355375),
                (-0.06505340443415844, -0.09422506829470355),
            ],
            corner_radius: 0.001,
        }
        .check()
        .unwrap();
        let start = (0.498688765710879, 0.8676088838319521);
        let mut memory = ContactMemory::default();
        let e = solve_with_friction(
            &f,
            j1,
            &pentagon,
            &ContactModel::default(),
            0.4619971506684801,
            start,
            &mut memory,
        )
        .unwrap();
        let (th1, th2) = e.theta;
        let jt_f: Vector2<f64> = e
            .contacts
            .iter()
            .map(|c| f.jacobian(th1, th2, c.at).transpose() * c.force)
            .sum();
        assert!(th1 > f.limits[0].0 && th1 < f.limits[0].1 && th2 > f.limits[1].0 && th2 < f.limits[1].1);
        assert!(
            (f.torques(th1, th2) - jt_f).norm() <= STALL_TOLERANCE,
            "{:?}",
            f.torques(th1, th2) - jt_f
        );
        // Without friction springs every contact force is along its normal.
        for c in &e.contacts {
            assert!((c.force - c.force.norm() * c.normal).norm() < 1e-12, "{c:?}");
        }
        // It is a minimum of the energy: no small move lowers it.
        let energy =
            |x: Vector2<f64>| evaluate(&f, j1, &pentagon.prepare(), &ContactModel::default(), 0.0, &[], x).energy;
        let at = Vector2::new(th1, th2);
        for k in 0..8 {
            let a = k as f64 * std::f64::consts::FRAC_PI_4;
            assert!(energy(at + 1e-4 * Vector2::new(a.cos(), a.sin())) >= energy(at));
        }
    }
}
