//! The noiseless observation model against a brute-force Monte Carlo that
//! samples the unknowns (contact length, surface normal, friction ratio)
//! uniformly with the joint angles, keeps the samples that the statics and
//! the state's conditions allow, and bins their angles. This checks the
//! exact intervals, the tip's normal scan and the corner's sampled square
//! with code that shares only the closed-form force of a link-2 contact.

use nalgebra::Vector2;
use pomdp_gripper::kinematics::{n, t};
use pomdp_gripper::{ContactState, Feasibility, GripperConfig, GripperParams, ObservationModel};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

fn sharp_config() -> GripperConfig {
    let mut p = GripperParams::default_params();
    p.sigma_deg = 1e-4;
    p.eta = 0.0;
    p.check().unwrap()
}

/// The cell of an angle pair, clamped onto the grid.
fn cell(c: &GripperConfig, th1: f64, th2: f64) -> usize {
    let i = (((th1 - c.theta1_range.0) / c.cell).floor() as i64).clamp(0, c.n1 as i64 - 1) as usize;
    let j = (((th2 - c.theta2_range.0) / c.cell).floor() as i64).clamp(0, c.n2 as i64 - 1) as usize;
    i * c.n2 + j
}

/// Whether one sample of the unknowns is consistent with `state` at
/// `(th1, th2)`; `u` holds uniform numbers in [0, 1).
fn accept(c: &GripperConfig, f: &Feasibility<'_>, state: ContactState, th1: f64, th2: f64, u: [f64; 2]) -> bool {
    use ContactState::*;
    let p = &c.params;
    let tau1 = p.k1 * (th1 - c.phi1);
    let ratio_ok = |r: f64, slip_down_sign: f64| match state {
        Link2InSlipUp | Link2OutSlipUp => (-p.mu_max..=-p.mu_min).contains(&r),
        Link2InRoll | Link2OutRoll => r.abs() <= p.mu_max,
        Link2InSlipDown | Link2OutSlipDown => (p.mu_min..=p.mu_max).contains(&r),
        Tip2SlipOut => (p.mu_min..=p.mu_max).contains(&(slip_down_sign * r)),
        Tip2Stick => r.abs() <= p.mu_max,
        Tip2SlipIn => (-p.mu_max..=-p.mu_min).contains(&(slip_down_sign * r)),
        _ => false,
    };
    match state {
        Link2InSlipUp | Link2InRoll | Link2InSlipDown | Link2OutSlipUp | Link2OutRoll | Link2OutSlipDown => {
            let s = p.l2 * u[0];
            let Some((ft, fn_)) = f.finger().link2_force(th1, th2, s) else {
                return false;
            };
            let inside = state.number() <= 5;
            let side = if inside { fn_ < 0.0 } else { fn_ > 0.0 };
            side && ratio_ok(ft / fn_.abs(), 1.0) && ft.hypot(fn_) <= p.f_max
        }
        Tip2SlipOut | Tip2Stick | Tip2SlipIn => {
            let Some((ft, fn_)) = f.finger().link2_force(th1, th2, p.l2) else {
                return false;
            };
            let (t2, n2) = (t(th1 + th2), n(th1 + th2));
            let force = ft * t2 + fn_ * n2;
            let beta = std::f64::consts::PI * (u[0] - 0.5);
            let nu = beta.cos() * t2 + beta.sin() * n2;
            let tangent = -beta.sin() * t2 + beta.cos() * n2;
            let normal = -force.dot(&nu);
            normal >= 0.0 && force.norm() <= p.f_max && ratio_ok(force.dot(&tangent) / normal, 1.0)
        }
        Link1In | Link1Out => {
            let l = p.l1 * u[0];
            let side = if state == Link1In { tau1 <= 0.0 } else { tau1 >= 0.0 };
            side && tau1.abs() <= l * p.f_max
        }
        Tip1In | Tip1Out => {
            let (n1, n2) = (n(th1), n(th1 + c.phi2));
            let (from, to) = if state == Tip1Out { (-n1, -n2) } else { (n1, n2) };
            // Interpolate the normal's angle along the cone.
            let a0 = from.y.atan2(from.x);
            let mut sweep = to.y.atan2(to.x) - a0;
            if sweep > std::f64::consts::PI {
                sweep -= std::f64::consts::TAU;
            }
            if sweep < -std::f64::consts::PI {
                sweep += std::f64::consts::TAU;
            }
            let angle = a0 + sweep * u[0];
            let nu = Vector2::new(angle.cos(), angle.sin());
            let r = p.mu_max * (2.0 * u[1] - 1.0);
            let d = -nu + r * Vector2::new(-nu.y, nu.x);
            let normal = tau1 / (p.l1 * d.dot(&n1));
            normal >= 0.0 && normal * d.norm() <= p.f_max
        }
        NoContact => false,
    }
}

#[test]
fn noiseless_model_matches_brute_force_monte_carlo() {
    let c = sharp_config();
    let f = Feasibility::new(&c);
    let model = ObservationModel::build(&c);
    let p = &c.params;
    // Every allowed deflection lies in this box.
    let d1 = p.f_max * (p.l1 + p.l2) / p.k1;
    let d2 = p.f_max * p.l2 / p.k2;
    let mut worst: Vec<(usize, f64, usize)> = Vec::new();
    for (s, state) in model.states.iter().enumerate() {
        let state = state.contact;
        if state == ContactState::NoContact {
            continue;
        }
        let line = matches!(
            state,
            ContactState::Link1In | ContactState::Link1Out | ContactState::Tip1In | ContactState::Tip1Out
        );
        // Inside link-2 states live below phi2, outside ones above: sample
        // only that half.
        let (lo2, hi2) = match state.number() {
            3..=5 => (c.phi2 - d2, c.phi2),
            9..=11 => (c.phi2, c.phi2 + d2),
            _ => (c.phi2 - d2, c.phi2 + d2),
        };
        let chunks = if line { 4 } else { 64 };
        let per_chunk: Vec<(Vec<f64>, usize)> = (0..chunks)
            .into_par_iter()
            .map(|chunk| {
                let mut rng = ChaCha8Rng::seed_from_u64(state.number() as u64 * 1000 + chunk);
                let mut counts = vec![0.0; model.num_observations()];
                let mut accepted = 0;
                for _ in 0..100_000 {
                    let th1 = c.phi1 + d1 * (2.0 * rng.random::<f64>() - 1.0);
                    let th2 = if line {
                        c.phi2
                    } else {
                        lo2 + (hi2 - lo2) * rng.random::<f64>()
                    };
                    let u = [rng.random::<f64>(), rng.random::<f64>()];
                    if accept(&c, &f, state, th1, th2, u) {
                        // The line states sit on a cell edge (phi2 = 45 deg):
                        // split them as the analytic model's vanishing noise does.
                        if line {
                            counts[cell(&c, th1, th2 - 1e-9)] += 0.5;
                            counts[cell(&c, th1, th2 + 1e-9)] += 0.5;
                        } else {
                            counts[cell(&c, th1, th2)] += 1.0;
                        }
                        accepted += 1;
                    }
                }
                (counts, accepted)
            })
            .collect();
        let mut counts = vec![0.0; model.num_observations()];
        let mut accepted = 0;
        for (c_chunk, a) in per_chunk {
            counts.iter_mut().zip(c_chunk).for_each(|(x, y)| *x += y);
            accepted += a;
        }
        assert!(accepted > 20_000, "{state}: only {accepted} samples accepted");
        let total: f64 = counts.iter().sum();
        let tv: f64 = 0.5
            * counts
                .iter()
                .zip(&model.probs[s])
                .map(|(k, q)| (k / total - q).abs())
                .sum::<f64>();
        worst.push((state.number(), tv, accepted));
    }
    println!("total variation per state: {worst:?}");
    for (state, tv, _) in &worst {
        assert!(*tv < 0.03, "state {state}: total variation {tv}");
    }
}
