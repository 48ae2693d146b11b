//! The gripper configuration: RON parameters checked into a validated type.

use serde::{Deserialize, Serialize};

pub mod sections;

pub use sections::{
    ActionParams, EstimationParams, ExplorationParams, PadNoise, PositionGridParams, SceneParams, SolveParams,
    TrialParams,
};

use crate::error::{Error, Result, in_section};
use pomdp_core::InvalidParameter;

/// The default configuration (`docs/grasp-domain.md`, "Configuration"),
/// embedded.
pub const DEFAULT_CONFIG: &str = include_str!("../../configs/default.ron");

/// The joint-angle observation grid, in degrees.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObservationGrid {
    pub theta1_min_deg: f64,
    pub theta1_max_deg: f64,
    pub theta2_min_deg: f64,
    pub theta2_max_deg: f64,
    /// Width of the square cells.
    pub cell_deg: f64,
}

/// Gripper parameters as written in a RON file (lengths in metres, angles in
/// degrees, stiffnesses in N m/rad, forces in N). Check them with
/// [`GripperParams::check`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GripperParams {
    /// Base (proximal) link length.
    pub l1: f64,
    /// Distal link length.
    pub l2: f64,
    /// Rest angles of J1 and J2.
    pub phi1_deg: f64,
    pub phi2_deg: f64,
    /// Joint stiffnesses.
    pub k1: f64,
    pub k2: f64,
    /// Bounds on the kinetic friction coefficient.
    pub mu_min: f64,
    pub mu_max: f64,
    /// Largest contact force before a motion stops.
    pub f_max: f64,
    /// Optional geometry prior: objects are round with radius at least this.
    pub r_min: Option<f64>,
    /// Joint-angle sensor noise (standard deviation).
    pub sigma_deg: f64,
    pub grid: ObservationGrid,
    /// Observation floor.
    pub eta: f64,
    /// Distance between the two J1 joints.
    pub palm_width: f64,
    /// Sub-regions of equal contact length on link 2 (the paper's future
    /// work); 1 keeps the paper's states.
    #[serde(default = "one")]
    pub refine_link2: usize,
    /// Sub-regions on link 1; 1 keeps the paper's states.
    #[serde(default = "one")]
    pub refine_link1: usize,
    /// The simulator's scene distribution.
    #[serde(default)]
    pub scenes: SceneParams,
    /// Motion sizes and rewards.
    #[serde(default)]
    pub actions: ActionParams,
    /// Monte Carlo estimation of `Q(a)` and `R(s, a)`.
    #[serde(default)]
    pub estimation: EstimationParams,
    /// Closed-loop trials of the grasp pipeline.
    #[serde(default)]
    pub trials: TrialParams,
    /// The position model's grid of where the object lies relative to the
    /// hand.
    #[serde(default)]
    pub position: PositionGridParams,
    /// The exploring-start estimate of the position model.
    #[serde(default)]
    pub exploration: ExplorationParams,
    /// The pipeline's offline solves.
    #[serde(default)]
    pub solve: SolveParams,
    /// Contact-pad error rates (for the sensor suites with pads).
    #[serde(default)]
    pub pads: PadNoise,
    /// The grasp POMDP's discount.
    #[serde(default = "default_discount")]
    pub discount: f64,
}

fn default_discount() -> f64 {
    0.95
}

fn one() -> usize {
    1
}

/// A checked configuration, with angles in radians.
#[derive(Debug, Clone, PartialEq)]
pub struct GripperConfig {
    pub params: GripperParams,
    pub phi1: f64,
    pub phi2: f64,
    pub sigma: f64,
    pub theta1_range: (f64, f64),
    pub theta2_range: (f64, f64),
    pub cell: f64,
    /// Cells along `theta1` and `theta2`.
    pub n1: usize,
    pub n2: usize,
    /// Problems that do not stop the model from being built.
    pub warnings: Vec<String>,
}

fn invalid(field: &'static str, message: impl Into<String>) -> Error {
    Error::InvalidConfig(InvalidParameter {
        name: field,
        message: message.into(),
    })
}

fn positive(field: &'static str, v: f64) -> Result<()> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(invalid(field, format!("{v} must be a positive number")))
    }
}

fn finite(field: &'static str, v: f64) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(invalid(field, format!("{v} is not a finite number")))
    }
}

impl GripperParams {
    /// Reads parameters from RON text; `file` names the source in errors.
    pub fn from_ron(text: &str, file: &str) -> Result<Self> {
        crate::error::from_ron(text, file)
    }

    /// The embedded default parameters.
    pub fn default_params() -> Self {
        // The embedded file is part of the crate and checked by its tests.
        Self::from_ron(DEFAULT_CONFIG, "configs/default.ron").unwrap_or_else(|e| panic!("embedded default: {e}"))
    }

    /// Checks every parameter and derives the grid.
    pub fn check(mut self) -> Result<GripperConfig> {
        self.scenes = std::mem::take(&mut self.scenes).check().map_err(in_section("scenes"))?;
        self.actions = self.actions.check().map_err(in_section("actions"))?;
        self.estimation = std::mem::take(&mut self.estimation)
            .check()
            .map_err(in_section("estimation"))?;
        self.trials = std::mem::take(&mut self.trials).check().map_err(in_section("trials"))?;
        self.exploration = std::mem::take(&mut self.exploration)
            .check()
            .map_err(in_section("exploration"))?;
        self.position.cells(self.actions.step).map_err(in_section("position"))?;
        self.solve.validate().map_err(in_section("solve"))?;
        self.pads = self.pads.check().map_err(in_section("pads"))?;
        if !(self.discount > 0.0 && self.discount < 1.0) {
            return Err(invalid("discount", format!("{} is outside (0, 1)", self.discount)));
        }
        if self.trials.seed == self.estimation.seed || self.trials.seed == self.exploration.seed {
            return Err(Error::InvalidSection {
                section: "trials",
                field: "seed",
                message: format!(
                    "{} is also the estimation seed: the trials must run on scenes the estimate never saw",
                    self.trials.seed
                ),
            });
        }
        positive("l1", self.l1)?;
        positive("l2", self.l2)?;
        positive("k1", self.k1)?;
        positive("k2", self.k2)?;
        positive("f_max", self.f_max)?;
        positive("sigma_deg", self.sigma_deg)?;
        positive("palm_width", self.palm_width)?;
        finite("phi1_deg", self.phi1_deg)?;
        finite("phi2_deg", self.phi2_deg)?;
        if !(self.mu_min >= 0.0 && self.mu_min.is_finite()) {
            return Err(invalid(
                "mu_min",
                format!("{} must be a non-negative number", self.mu_min),
            ));
        }
        positive("mu_max", self.mu_max)?;
        if self.mu_min > self.mu_max {
            return Err(invalid(
                "mu_min",
                format!("mu_min {} is above mu_max {}", self.mu_min, self.mu_max),
            ));
        }
        if !(self.eta >= 0.0 && self.eta < 1.0) {
            return Err(invalid("eta", format!("{} is outside [0, 1)", self.eta)));
        }
        if let Some(r) = self.r_min {
            positive("r_min", r)?;
        }
        for (field, k) in [("refine_link2", self.refine_link2), ("refine_link1", self.refine_link1)] {
            if !(1..=16).contains(&k) {
                return Err(invalid(field, format!("{k} sub-regions; expected 1 to 16")));
            }
        }
        if !(self.phi2_deg > 0.0 && self.phi2_deg < 180.0) {
            return Err(invalid("phi2_deg", "the rest angle of J2 must be in (0, 180) degrees"));
        }
        let g = &self.grid;
        positive("grid.cell_deg", g.cell_deg)?;
        for (field, lo, hi) in [
            ("grid.theta1", g.theta1_min_deg, g.theta1_max_deg),
            ("grid.theta2", g.theta2_min_deg, g.theta2_max_deg),
        ] {
            finite(field, lo)?;
            finite(field, hi)?;
            if lo >= hi {
                return Err(invalid(field, format!("empty range [{lo}, {hi}]")));
            }
        }
        let cells = |lo: f64, hi: f64| ((hi - lo) / g.cell_deg).round() as usize;
        let (n1, n2) = (
            cells(g.theta1_min_deg, g.theta1_max_deg),
            cells(g.theta2_min_deg, g.theta2_max_deg),
        );
        for (field, lo, hi, n) in [
            ("grid.theta1", g.theta1_min_deg, g.theta1_max_deg, n1),
            ("grid.theta2", g.theta2_min_deg, g.theta2_max_deg, n2),
        ] {
            if n == 0 || ((hi - lo) - n as f64 * g.cell_deg).abs() > 1e-9 * (hi - lo).abs().max(1.0) {
                return Err(invalid(
                    field,
                    format!(
                        "the range [{lo}, {hi}] is not a whole number of {} degree cells",
                        g.cell_deg
                    ),
                ));
            }
        }
        if n1 * n2 > 1_000_000 {
            return Err(invalid("grid", format!("{n1} x {n2} cells is too many")));
        }
        let inside = |v: f64, lo: f64, hi: f64| v >= lo && v <= hi;
        if !inside(self.phi1_deg, g.theta1_min_deg, g.theta1_max_deg)
            || !inside(self.phi2_deg, g.theta2_min_deg, g.theta2_max_deg)
        {
            return Err(invalid(
                "grid",
                format!(
                    "the rest pose ({}, {}) deg lies outside the grid",
                    self.phi1_deg, self.phi2_deg
                ),
            ));
        }
        let mut warnings = Vec::new();
        // Largest deflections: Fmax at the tip, lever arm l1 + l2 for J1 and
        // l2 for J2.
        let d1 = (self.f_max * (self.l1 + self.l2) / self.k1).to_degrees();
        let d2 = (self.f_max * self.l2 / self.k2).to_degrees();
        if self.phi1_deg - d1 < g.theta1_min_deg || self.phi1_deg + d1 > g.theta1_max_deg {
            warnings.push(format!(
                "theta1 can deflect by up to {d1:.1} deg (Fmax (l1 + l2) / k1), beyond the grid [{}, {}]; \
                 the joint stops at the grid's edge hold it there",
                g.theta1_min_deg, g.theta1_max_deg
            ));
        }
        if self.phi2_deg - d2 < g.theta2_min_deg || self.phi2_deg + d2 > g.theta2_max_deg {
            warnings.push(format!(
                "theta2 can deflect by up to {d2:.1} deg (Fmax l2 / k2), beyond the grid [{}, {}]; \
                 the joint stops at the grid's edge hold it there",
                g.theta2_min_deg, g.theta2_max_deg
            ));
        }
        Ok(GripperConfig {
            phi1: self.phi1_deg.to_radians(),
            phi2: self.phi2_deg.to_radians(),
            sigma: self.sigma_deg.to_radians(),
            theta1_range: (g.theta1_min_deg.to_radians(), g.theta1_max_deg.to_radians()),
            theta2_range: (g.theta2_min_deg.to_radians(), g.theta2_max_deg.to_radians()),
            cell: g.cell_deg.to_radians(),
            n1,
            n2,
            warnings,
            params: self,
        })
    }
}

impl GripperConfig {
    /// The embedded default configuration, checked.
    pub fn default_config() -> Result<Self> {
        GripperParams::default_params().check()
    }

    /// `l_low = R_min tan(theta2 / 2)`, the shortest inside contact on link
    /// 2 that the geometry prior allows (0 without the prior).
    pub fn l_low(&self, theta2: f64) -> f64 {
        self.params.r_min.map_or(0.0, |r| (r * (theta2 / 2.0).tan()).max(0.0))
    }

    /// The POMDP's states under this configuration's refinement.
    pub fn states(&self) -> Vec<crate::states::GraspState> {
        crate::states::GraspState::refined(self.params.refine_link2, self.params.refine_link1)
    }

    /// Number of observation cells.
    pub fn num_observations(&self) -> usize {
        self.n1 * self.n2
    }

    /// Centre of cell `(i, j)` in degrees, computed in degrees so that
    /// printed centres are exact.
    pub fn cell_centre_deg(&self, i: usize, j: usize) -> (f64, f64) {
        let g = &self.params.grid;
        (
            g.theta1_min_deg + (i as f64 + 0.5) * g.cell_deg,
            g.theta2_min_deg + (j as f64 + 0.5) * g.cell_deg,
        )
    }

    /// Centre of cell `(i, j)` in radians.
    pub fn cell_centre(&self, i: usize, j: usize) -> (f64, f64) {
        (
            self.theta1_range.0 + (i as f64 + 0.5) * self.cell,
            self.theta2_range.0 + (j as f64 + 0.5) * self.cell,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_section_five() {
        let c = GripperConfig::default_config().unwrap();
        assert_eq!((c.n1, c.n2), (30, 30));
        assert_eq!(c.num_observations(), 900);
        assert!(c.warnings.is_empty(), "{:?}", c.warnings);
        assert_eq!(c.params.l1, 0.070);
        assert_eq!(c.params.f_max, 2.0);
        assert!((c.phi2 - 45f64.to_radians()).abs() < 1e-15);
        let (t1, t2) = c.cell_centre(0, 29);
        assert!((t1.to_degrees() + 4.0).abs() < 1e-9 && (t2.to_degrees() - 74.0).abs() < 1e-9);
        assert_eq!(c.l_low(1.0), 0.0);
    }

    fn with(f: impl FnOnce(&mut GripperParams)) -> Result<GripperConfig> {
        let mut p = GripperParams::default_params();
        f(&mut p);
        p.check()
    }

    #[test]
    fn bad_configurations_are_clear_errors() {
        let field = |r: Result<GripperConfig>| match r {
            Err(Error::InvalidConfig(InvalidParameter { name: field, .. })) => field,
            other => panic!("expected an invalid-config error, got {other:?}"),
        };
        assert_eq!(field(with(|p| p.l1 = -0.1)), "l1");
        assert_eq!(field(with(|p| p.k2 = 0.0)), "k2");
        assert_eq!(field(with(|p| p.mu_min = 1.5)), "mu_min");
        assert_eq!(field(with(|p| p.eta = 1.0)), "eta");
        assert_eq!(field(with(|p| p.grid.theta1_max_deg = -10.0)), "grid.theta1");
        assert_eq!(field(with(|p| p.grid.cell_deg = 7.0)), "grid.theta1");
        assert_eq!(field(with(|p| p.phi1_deg = 80.0)), "grid");
        assert_eq!(field(with(|p| p.sigma_deg = f64::NAN)), "sigma_deg");
        assert_eq!(field(with(|p| p.r_min = Some(-1.0))), "r_min");
    }

    #[test]
    fn warns_when_deflections_leave_the_grid() {
        let c = with(|p| p.k2 = 0.05).unwrap();
        assert_eq!(c.warnings.len(), 1);
        assert!(c.warnings[0].contains("theta2"), "{:?}", c.warnings);
    }

    #[test]
    fn ron_errors_have_positions() {
        let e = GripperParams::from_ron("GripperParams(\n  l1: oops,\n)", "g.ron").unwrap_err();
        assert!(matches!(&e, Error::Parse { pos, .. } if pos.line == 2), "{e}");
    }
}
