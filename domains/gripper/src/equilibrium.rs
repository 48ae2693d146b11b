//! Quasi-static equilibrium of one compliant finger against a rigid object,
//! with penalty contacts (section 7 of the reference).
//!
//! The finger's angles minimise the potential energy
//! `E(theta) = 1/2 sum_i k_i (theta_i - phi_i)^2 + 1/2 k_c sum_p depth_p^2`,
//! where `depth_p` is the penetration of contact sample `p` into the object;
//! at the minimum `K (theta - phi) = sum_p J_p^T F_p`, `F_p = k_c depth_p n_p`.
//! The solver is a damped Newton method with the Gauss-Newton Hessian
//! `K + k_c sum_p J_p^T n_p n_p^T J_p` and a backtracking line search on `E`,
//! warm-started from the previous configuration. Friction is not modelled
//! here yet: the contacts are frictionless.

use nalgebra::{Matrix2, Point2, Vector2};

use crate::error::{Error, Result};
use crate::geometry::Shape;
use crate::kinematics::{ContactPoint, Finger};

/// Penalty-contact settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactModel {
    /// Normal stiffness of the penalty springs (N/m).
    pub stiffness: f64,
    /// Contact samples along each link (the J2 corner and the tip are
    /// always sampled).
    pub samples_per_link: usize,
}

impl Default for ContactModel {
    fn default() -> Self {
        Self {
            stiffness: 1e4,
            samples_per_link: 32,
        }
    }
}

/// One penetrating contact sample at equilibrium.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactForce {
    pub at: ContactPoint,
    pub point: Point2<f64>,
    /// Penetration depth (positive).
    pub depth: f64,
    /// The object's outward normal.
    pub normal: Vector2<f64>,
    /// Force by the object on the finger.
    pub force: Vector2<f64>,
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

/// The points where contact is checked, nearest J1 first.
fn samples(finger: &Finger, k: usize) -> Vec<ContactPoint> {
    let k = k.max(1);
    let mut out: Vec<ContactPoint> = (1..=k)
        .map(|i| ContactPoint::Link1(finger.l1 * i as f64 / (k + 1) as f64))
        .collect();
    out.push(ContactPoint::Link2(0.0));
    out.extend((1..=k).map(|i| ContactPoint::Link2(finger.l2 * i as f64 / k as f64)));
    out
}

struct Evaluation {
    energy: f64,
    gradient: Vector2<f64>,
    hessian: Matrix2<f64>,
    contacts: Vec<ContactForce>,
}

fn evaluate(
    finger: &Finger,
    j1: Point2<f64>,
    shape: &Shape,
    model: &ContactModel,
    pts: &[ContactPoint],
    th: Vector2<f64>,
) -> Evaluation {
    let defl = Vector2::new(th.x - finger.phi1, th.y - finger.phi2);
    let k = Matrix2::new(finger.k1, 0.0, 0.0, finger.k2);
    let mut energy = 0.5 * (finger.k1 * defl.x * defl.x + finger.k2 * defl.y * defl.y);
    let mut gradient = k * defl;
    let mut hessian = k;
    let mut contacts = Vec::new();
    for &at in pts {
        let p = j1 + (finger.point(th.x, th.y, at) - Point2::origin());
        let prox = shape.proximity(p);
        if prox.signed_distance >= 0.0 {
            continue;
        }
        let depth = -prox.signed_distance;
        let n = prox.normal;
        let jac = finger.jacobian(th.x, th.y, at);
        let force = model.stiffness * depth * n;
        energy += 0.5 * model.stiffness * depth * depth;
        // dE/dtheta of the penalty = -J^T F.
        gradient -= jac.transpose() * force;
        let jn = jac.transpose() * n;
        hessian += model.stiffness * jn * jn.transpose();
        contacts.push(ContactForce {
            at,
            point: p,
            depth,
            normal: n,
            force,
        });
    }
    Evaluation {
        energy,
        gradient,
        hessian,
        contacts,
    }
}

/// Solves for the equilibrium of the right finger with J1 at `j1`,
/// starting from `start` (the previous angles).
pub fn solve_equilibrium(
    finger: &Finger,
    j1: Point2<f64>,
    shape: &Shape,
    model: &ContactModel,
    start: (f64, f64),
) -> Result<Equilibrium> {
    let pts = samples(finger, model.samples_per_link);
    let mut th = Vector2::new(start.0, start.1);
    // Converged when the torque residual is below 1e-9 N m (a billionth of
    // the default stiffness per radian), or when the step no longer moves
    // the angles (the residual is then at rounding level).
    for iteration in 0..200 {
        let e = evaluate(finger, j1, shape, model, &pts, th);
        if e.gradient.norm() <= 1e-9 {
            return Ok(Equilibrium {
                theta: (th.x, th.y),
                contacts: e.contacts,
                iterations: iteration,
            });
        }
        let step = e
            .hessian
            .try_inverse()
            .map(|h| -(h * e.gradient))
            .ok_or_else(|| Error::Simulation("singular equilibrium Hessian".into()))?;
        if step.norm() <= 1e-13 {
            return Ok(Equilibrium {
                theta: (th.x, th.y),
                contacts: e.contacts,
                iterations: iteration,
            });
        }
        // Backtracking line search on the energy.
        let mut alpha = 1.0;
        loop {
            let trial = th + alpha * step;
            if evaluate(finger, j1, shape, model, &pts, trial).energy
                <= e.energy - 1e-4 * alpha * step.dot(&-e.gradient)
            {
                th = trial;
                break;
            }
            alpha *= 0.5;
            if alpha < 1e-12 {
                // No decrease possible: the gradient is numerically zero.
                return Ok(Equilibrium {
                    theta: (th.x, th.y),
                    contacts: e.contacts,
                    iterations: iteration,
                });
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{n, t};

    fn finger() -> Finger {
        Finger {
            l1: 0.07,
            l2: 0.05,
            k1: 0.5,
            k2: 0.2,
            phi1: 25f64.to_radians(),
            phi2: 45f64.to_radians(),
        }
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
    fn frictionless_wall_at_the_tip_matches_the_closed_form() {
        let f = finger();
        let rest = f.pose(Point2::origin(), f.phi1, f.phi2);
        // A wide square whose top face sits 2 mm above the resting tip: the
        // tip presses straight down on it.
        let top = rest.tip.y + 0.002;
        let wall = Shape::Polygon {
            vertices: vec![(-1.0, top - 1.0), (1.0, top - 1.0), (1.0, top), (-1.0, top)],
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
