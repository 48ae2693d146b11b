//! The discrete observation model `P(o | s)` (`docs/grasp-domain.md`, "The
//! model in words").
//!
//! 1. Each state's noiseless density over `(theta1, theta2)` is evaluated on
//!    a fine grid, [`SUPERSAMPLE`] points per cell and axis, over the grid
//!    widened to hold every deflection up to `Fmax` plus `5 sigma`.
//! 2. Gaussian sensor noise is integrated over cells exactly, with erf
//!    differences; the outermost cells reach to infinity, so a reading off
//!    the grid is clamped onto its edge. The noise is separable, so a state's
//!    cell masses are the matrix product `A W B^T` of the per-axis cell
//!    probabilities `A`, `B` and the fine density `W`.
//! 3. Each row is normalised and mixed with the floor:
//!    `P(o|s) = (1 - eta) P(o|s) + eta / |O|`.
//!
//! Observation `o = i * n2 + j` is cell `i` along `theta1` and `j` along
//! `theta2`.
//!
//! The line states (1, 2, 12, 13) have their density on the line
//! `theta2 = phi2` and No Contact a point mass at `(phi1, phi2)`; the noise
//! spreads both over cells like the area states' densities.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

use crate::config::GripperConfig;
use crate::feasibility::{Feasibility, is_line_state};
use crate::states::{ContactState, GraspState};

/// Fine points per cell and axis of the grid on which each state's density
/// is evaluated (8, so 64 per cell).
pub const SUPERSAMPLE: usize = 8;

/// `P(o | s)` for the fourteen states (or their refinement): the paper's
/// `B(o)` for the joint-angle observation, the same for every action.
#[derive(Debug, Clone, PartialEq)]
pub struct ObservationModel {
    /// The states, one per row, in the configuration's order
    /// ([`GripperConfig::states`]).
    pub states: Vec<GraspState>,
    /// Cells along `theta1`.
    pub n1: usize,
    /// Cells along `theta2`.
    pub n2: usize,
    /// One row per state, `n1 * n2` entries each, summing to one.
    pub probs: Vec<Vec<f64>>,
    /// Per state, the probability that a noisy reading falls inside the grid
    /// before clamping.
    pub mass_inside: Vec<f64>,
    /// Per state, the total unnormalised weight (fine-grid sum, in the
    /// units of [`crate::feasibility`]'s weights; 1 for No Contact), so that
    /// refined rows can be merged back: the unrefined row is the
    /// `raw_mass`-weighted mean of its sub-regions' rows.
    pub raw_mass: Vec<f64>,
}

fn normal_cdf(x: f64) -> f64 {
    0.5 * libm::erfc(-x / std::f64::consts::SQRT_2)
}

/// One axis of the grid: cell edges, fine sample points and the noise
/// matrix from fine points to cells.
struct Axis {
    lo: f64,
    hi: f64,
    /// Fine sample points (radians).
    points: Vec<f64>,
    /// `cells x points`: `P(point + noise in cell)`, outer cells clamped.
    noise: DMatrix<f64>,
}

/// One axis's fine grid, as `(step, below, above)`: the spacing (radians)
/// and how many points extend it below `lo` and above `hi`, so that it
/// holds every deflection up to `deflection` from `rest` plus `5 sigma`.
/// The counts are whole numbers as `f64`, to be checked before they are
/// converted.
fn fine_extent(lo: f64, hi: f64, cells: usize, rest: f64, deflection: f64, sigma: f64) -> (f64, f64, f64) {
    let h = (hi - lo) / cells as f64;
    let step = h / SUPERSAMPLE as f64;
    let from = lo.min(rest - deflection) - 5.0 * sigma;
    let to = hi.max(rest + deflection) + 5.0 * sigma;
    (step, ((lo - from) / step).ceil(), ((to - hi) / step).ceil())
}

/// The largest deflections of J1 and J2 (radians): `Fmax` at the tip, over
/// the lever arms `l1 + l2` and `l2`, divided by the stiffnesses.
fn deflections(config: &GripperConfig) -> (f64, f64) {
    let p = &config.params;
    (p.f_max * (p.l1 + p.l2) / p.k1, p.f_max * p.l2 / p.k2)
}

/// How many fine points, along `theta1` and along `theta2`, the
/// observation model evaluates each state's density at: [`SUPERSAMPLE`] per
/// cell, and more beyond the grid to hold every deflection up to `Fmax` and
/// five standard deviations of the noise. [`ObservationModel::build`]
/// evaluates a state at their product; [`GripperParams::check`] bounds it.
/// As `f64`, so that a configuration far out of range gives a large number
/// rather than an overflow.
///
/// [`GripperParams::check`]: crate::config::GripperParams::check
///
/// # Examples
///
/// ```
/// let config = pomdp_gripper::GripperConfig::default_config()?;
/// // 30 cells of 8 points, and 20 more on each side of each axis: theta1
/// // deflects to 25 - 27.5 deg, 10 deg (5 sigma) below the grid's -5 deg.
/// assert_eq!(pomdp_gripper::observation::fine_grid_points(&config), (280.0, 280.0));
/// # Ok::<(), pomdp_gripper::Error>(())
/// ```
pub fn fine_grid_points(config: &GripperConfig) -> (f64, f64) {
    let (d1, d2) = deflections(config);
    let count = |(lo, hi): (f64, f64), cells: usize, rest: f64, deflection: f64| {
        let (_, below, above) = fine_extent(lo, hi, cells, rest, deflection, config.sigma);
        (cells * SUPERSAMPLE) as f64 + below + above
    };
    (
        count(config.theta1_range, config.n1, config.phi1, d1),
        count(config.theta2_range, config.n2, config.phi2, d2),
    )
}

impl Axis {
    fn new(lo: f64, hi: f64, cells: usize, rest: f64, deflection: f64, sigma: f64) -> Self {
        let h = (hi - lo) / cells as f64;
        // Fine points aligned with the cells, extended both ways; a checked
        // configuration keeps the counts far below `i64::MAX`.
        let (step, below, above) = fine_extent(lo, hi, cells, rest, deflection, sigma);
        let (below, above) = (below as i64, above as i64);
        let points: Vec<f64> = (-below..(cells * SUPERSAMPLE) as i64 + above)
            .map(|k| lo + (k as f64 + 0.5) * step)
            .collect();
        let noise = DMatrix::from_fn(cells, points.len(), |i, k| {
            Self::cell_probability(lo, h, cells, i, points[k], sigma)
        });
        Self { lo, hi, points, noise }
    }

    /// `P(x + noise in cell i)`, with the outer cells reaching to infinity.
    fn cell_probability(lo: f64, h: f64, cells: usize, i: usize, x: f64, sigma: f64) -> f64 {
        let upper = if i + 1 == cells {
            1.0
        } else {
            normal_cdf((lo + (i + 1) as f64 * h - x) / sigma)
        };
        let lower = if i == 0 {
            0.0
        } else {
            normal_cdf((lo + i as f64 * h - x) / sigma)
        };
        (upper - lower).max(0.0)
    }

    /// The noise column for a single point.
    fn column_at(&self, x: f64, sigma: f64) -> DVector<f64> {
        let cells = self.noise.nrows();
        let h = (self.hi - self.lo) / cells as f64;
        DVector::from_fn(cells, |i, _| Self::cell_probability(self.lo, h, cells, i, x, sigma))
    }

    /// `P(x + noise inside [lo, hi])`.
    fn inside(&self, x: f64, sigma: f64) -> f64 {
        normal_cdf((self.hi - x) / sigma) - normal_cdf((self.lo - x) / sigma)
    }
}

impl ObservationModel {
    /// Builds the model of a configuration: the densities of
    /// [`Feasibility::weight`] on the fine grid, the sensor noise `sigma`,
    /// the grid and the floor `eta`. A state infeasible everywhere gets a
    /// uniform row. The states are built in parallel (rayon); the result
    /// does not depend on the number of threads.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_gripper::{ContactState, GripperConfig, ObservationModel};
    ///
    /// let config = GripperConfig::default_config()?;
    /// let model = ObservationModel::build(&config);
    /// // 30 x 30 cells of 2 deg over [-5, 55] x [15, 75] deg.
    /// assert_eq!((model.n1, model.n2, model.num_observations()), (30, 30, 900));
    /// // The rest pose (25, 45) deg is the corner of cells 14 and 15 on both
    /// // axes. With sigma = 1 deg a reading falls in cell (15, 15) with
    /// // probability (Phi(2) - Phi(0))^2 = 0.47725^2, before the floor.
    /// let no_contact = model.states.iter().position(|s| s.contact == ContactState::NoContact).unwrap();
    /// let want = (1.0 - 1e-3) * 0.4772498681f64.powi(2) + 1e-3 / 900.0;
    /// assert!((model.prob(no_contact, 15, 15) - want).abs() < 1e-9);
    /// // The floor: no observation is impossible.
    /// assert!(model.probs.iter().flatten().all(|&p| p >= config.params.eta / 900.0 * (1.0 - 1e-12)));
    /// # Ok::<(), pomdp_gripper::Error>(())
    /// ```
    pub fn build(config: &GripperConfig) -> Self {
        let p = &config.params;
        let sigma = config.sigma;
        let (d1, d2) = deflections(config);
        let a1 = Axis::new(
            config.theta1_range.0,
            config.theta1_range.1,
            config.n1,
            config.phi1,
            d1,
            sigma,
        );
        let a2 = Axis::new(
            config.theta2_range.0,
            config.theta2_range.1,
            config.n2,
            config.phi2,
            d2,
            sigma,
        );
        let feasibility = Feasibility::new(config);
        let states = config.states();
        let no = config.n1 * config.n2;
        let phi2_column = a2.column_at(config.phi2, sigma);
        let phi2_inside = a2.inside(config.phi2, sigma);
        let rows: Vec<(Vec<f64>, f64, f64)> = states
            .par_iter()
            .map(|&state| {
                let (cells, total, inside) = if state.contact == ContactState::NoContact {
                    let c = a1.column_at(config.phi1, sigma) * phi2_column.transpose();
                    (c, 1.0, a1.inside(config.phi1, sigma) * phi2_inside)
                } else if is_line_state(state.contact) {
                    let w = DVector::from_iterator(
                        a1.points.len(),
                        a1.points.iter().map(|&t1| feasibility.weight(state, t1, config.phi2)),
                    );
                    let inside: f64 = a1
                        .points
                        .iter()
                        .zip(w.iter())
                        .map(|(&t1, &wk)| wk * a1.inside(t1, sigma))
                        .sum();
                    let total = w.sum();
                    ((&a1.noise * w) * phi2_column.transpose(), total, inside * phi2_inside)
                } else {
                    let w = DMatrix::from_fn(a1.points.len(), a2.points.len(), |k1, k2| {
                        feasibility.weight(state, a1.points[k1], a2.points[k2])
                    });
                    let in1 = DVector::from_iterator(a1.points.len(), a1.points.iter().map(|&x| a1.inside(x, sigma)));
                    let in2 = DVector::from_iterator(a2.points.len(), a2.points.iter().map(|&x| a2.inside(x, sigma)));
                    let inside = (in1.transpose() * &w * in2)[(0, 0)];
                    let total = w.sum();
                    (&a1.noise * &w * a2.noise.transpose(), total, inside)
                };
                let sum = cells.sum();
                let row: Vec<f64> = if sum > 0.0 {
                    (0..config.n1)
                        .flat_map(|i| (0..config.n2).map(move |j| (i, j)))
                        .map(|(i, j)| (1.0 - p.eta) * cells[(i, j)] / sum + p.eta / no as f64)
                        .collect()
                } else {
                    // A state infeasible everywhere: only the floor is left.
                    vec![1.0 / no as f64; no]
                };
                (row, if total > 0.0 { inside / total } else { 0.0 }, sum)
            })
            .collect();
        let mut probs = Vec::with_capacity(rows.len());
        let mut mass_inside = Vec::with_capacity(rows.len());
        let mut raw_mass = Vec::with_capacity(rows.len());
        for (row, inside, raw) in rows {
            probs.push(row);
            mass_inside.push(inside);
            raw_mass.push(raw);
        }
        Self {
            states,
            n1: config.n1,
            n2: config.n2,
            probs,
            mass_inside,
            raw_mass,
        }
    }

    /// Number of observation cells, `n1 * n2`.
    pub fn num_observations(&self) -> usize {
        self.n1 * self.n2
    }

    /// `P(o | s)` for state index `s` (0-based, into
    /// [`ObservationModel::states`]) and cell `(i, j)`, `i` along `theta1`
    /// and `j` along `theta2`.
    pub fn prob(&self, s: usize, i: usize, j: usize) -> f64 {
        self.probs[s][i * self.n2 + j]
    }

    /// The matrix `B[s, o] = P(o | s)` for pomdp-core, the same for every
    /// action.
    pub fn to_observation_matrix(&self) -> pomdp_core::ObservationMatrix {
        pomdp_core::ObservationMatrix::from_fn(self.states.len(), self.num_observations(), |s, o| self.probs[s][o])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::GripperParams;

    fn model() -> (GripperConfig, ObservationModel) {
        let c = GripperConfig::default_config().unwrap();
        let m = ObservationModel::build(&c);
        (c, m)
    }

    #[test]
    fn rows_sum_to_one_above_the_floor() {
        let (c, m) = model();
        let floor = c.params.eta / 900.0;
        assert_eq!(m.probs.len(), 14);
        for (s, row) in m.probs.iter().enumerate() {
            assert_eq!(row.len(), 900);
            let sum: f64 = row.iter().sum();
            assert!((sum - 1.0).abs() < 1e-12, "state {}: {sum}", s + 1);
            assert!(row.iter().all(|&p| p >= floor * (1.0 - 1e-12)), "state {}", s + 1);
        }
        // The default grid holds every deflection: nearly all mass inside.
        for (s, &inside) in m.mass_inside.iter().enumerate() {
            assert!(inside > 0.97 && inside <= 1.0 + 1e-12, "state {}: {inside}", s + 1);
        }
    }

    /// The noiseless, floorless model: tiny sigma, no floor.
    fn sharp() -> (GripperConfig, ObservationModel) {
        let mut p = GripperParams::default_params();
        p.sigma_deg = 1e-4;
        p.eta = 0.0;
        let c = p.check().unwrap();
        let m = ObservationModel::build(&c);
        (c, m)
    }

    #[test]
    fn supports_without_noise() {
        let (c, m) = sharp();
        // Closed cell ranges: a rest angle on a cell edge touches two cells.
        let t1_cell = |i: usize| {
            (
                c.theta1_range.0 + i as f64 * c.cell,
                c.theta1_range.0 + (i + 1) as f64 * c.cell,
            )
        };
        let t2_cell = |j: usize| {
            (
                c.theta2_range.0 + j as f64 * c.cell,
                c.theta2_range.0 + (j + 1) as f64 * c.cell,
            )
        };
        let holds = |(lo, hi): (f64, f64), x: f64| lo - 1e-9 <= x && x <= hi + 1e-9;
        for (s, row) in m.probs.iter().enumerate() {
            let number = s + 1;
            for i in 0..c.n1 {
                for j in 0..c.n2 {
                    let p = row[i * c.n2 + j];
                    if p < 1e-12 {
                        continue;
                    }
                    let (t2_lo, t2_hi) = t2_cell(j);
                    match number {
                        // Outside link 2 only above phi2, inside only below.
                        9..=11 => assert!(t2_hi > c.phi2, "state {number} at cell ({i}, {j})"),
                        3..=5 => assert!(t2_lo < c.phi2, "state {number} at cell ({i}, {j})"),
                        1 | 2 | 12 | 13 => assert!(holds(t2_cell(j), c.phi2), "state {number} off the line"),
                        14 => assert!(holds(t1_cell(i), c.phi1) && holds(t2_cell(j), c.phi2)),
                        _ => {}
                    }
                }
            }
        }
    }

    #[test]
    fn merged_sub_regions_reproduce_the_unrefined_rows() {
        let mut p = GripperParams::default_params();
        p.eta = 0.0;
        let plain = ObservationModel::build(&p.clone().check().unwrap());
        p.refine_link2 = 2;
        p.refine_link1 = 2;
        let refined = ObservationModel::build(&p.check().unwrap());
        assert_eq!(refined.states.len(), 22);
        for (s, state) in plain.states.iter().enumerate() {
            let parts: Vec<usize> = (0..refined.states.len())
                .filter(|&k| refined.states[k].contact == state.contact)
                .collect();
            let total: f64 = parts.iter().map(|&k| refined.raw_mass[k]).sum();
            assert!(
                (total - plain.raw_mass[s]).abs() <= 1e-9 * plain.raw_mass[s].max(1.0),
                "{}",
                state.label()
            );
            for o in 0..plain.num_observations() {
                let merged: f64 = parts
                    .iter()
                    .map(|&k| refined.raw_mass[k] * refined.probs[k][o])
                    .sum::<f64>()
                    / total;
                assert!((merged - plain.probs[s][o]).abs() < 1e-12, "{} at {o}", state.label());
            }
        }
        // Regions near the tip and near J2 look different to the joints.
        let link2_in_roll: Vec<usize> = (0..22)
            .filter(|&k| refined.states[k].contact == ContactState::Link2InRoll)
            .collect();
        let tv: f64 = 0.5
            * (0..900)
                .map(|o| (refined.probs[link2_in_roll[0]][o] - refined.probs[link2_in_roll[1]][o]).abs())
                .sum::<f64>();
        assert!(tv > 0.2, "{tv}");
    }

    #[test]
    fn builds_the_default_quickly_enough_for_tests() {
        let (_, m) = model();
        assert_eq!(m.num_observations(), 900);
        let b = m.to_observation_matrix();
        assert_eq!((b.states(), b.observations()), (14, 900));
    }
}
