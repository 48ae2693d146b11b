//! The gripper configuration: RON parameters ([`GripperParams`]) checked
//! into a validated type ([`GripperConfig`]) with angles in radians and the
//! observation grid derived.
//!
//! The gripper's parameters are those of section 5 of `gripper-model.md`;
//! the sections of the pipeline's stages are in [`sections`]. The embedded
//! default is `domains/gripper/configs/default.ron` ([`DEFAULT_CONFIG`]);
//! the file's format is described in `docs/file-formats.md`, "Gripper
//! configurations", and the checks in `docs/grasp-domain.md`,
//! "Configuration". An out-of-range value is an error that names its field
//! (`section.field` for a section's); a largest deflection that leaves the
//! observation grid is only a warning ([`GripperConfig::warnings`]).
//!
//! # Examples
//!
//! ```
//! use pomdp_gripper::{Error, GripperConfig, GripperParams};
//!
//! let config = GripperConfig::default_config()?;
//! assert_eq!((config.n1, config.n2), (30, 30));
//! assert!((config.phi2.to_degrees() - 45.0).abs() < 1e-12);
//!
//! // A reversed size range names its section and field.
//! let mut params = GripperParams::default_params();
//! params.scenes.size = (0.03, 0.01);
//! let e = params.check().unwrap_err();
//! assert!(e.to_string().contains("`scenes.size`"), "{e}");
//! # Ok::<(), Error>(())
//! ```

use serde::{Deserialize, Serialize};

pub mod sections;

pub use sections::{
    ActionParams, EstimationParams, ExplorationParams, PadNoise, PositionGridParams, SceneParams, SolveParams,
    TrialParams,
};

use crate::error::{Error, Number, Result, in_section};
use sections::{invalid, positive_up_to, product_up_to, within};

/// Most cells of the joint-angle observation grid, `n1 * n2` (the default
/// has 900).
pub const MAX_GRID_CELLS: usize = 40_000;

/// Most fine-grid points at which the observation model evaluates the
/// states' densities, over all states (the default evaluates 14 x 280 x 280,
/// about 1.1 million; see [`crate::observation::fine_grid_points`]).
pub const MAX_FINE_POINTS: usize = 100_000_000;

/// Most entries of the largest observation matrix a configuration leads
/// to: the joint angles and the pads' 32 readings, for the refined states
/// and No Contact between the fingers (the default has
/// 15 x 900 x 32 = 432 000).
pub const MAX_OBSERVATION_ENTRIES: usize = 50_000_000;

/// The text of the default configuration, `domains/gripper/configs/default.ron`,
/// embedded in the crate (`docs/grasp-domain.md`, "Configuration"). Read it
/// with [`GripperParams::default_params`], or edit the text and parse it
/// with [`GripperParams::from_ron`].
pub const DEFAULT_CONFIG: &str = include_str!("../../configs/default.ron");

/// The joint-angle observation grid, in degrees: square cells over
/// `[theta1_min_deg, theta1_max_deg] x [theta2_min_deg, theta2_max_deg]`,
/// cell `(i, j)` being observation `o = i * n2 + j` (theta1-major).
///
/// The edges are also the simulator's joint stops (stiff springs beyond
/// them), so every reading lies on the grid. Each range must hold a whole
/// number of cells and contain the rest angle of its joint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObservationGrid {
    /// Lower edge of the `theta1` range, in degrees, in [-180, 180] and
    /// below the upper edge (-5 by default).
    pub theta1_min_deg: f64,
    /// Upper edge of the `theta1` range, in degrees, in [-180, 180] (55 by
    /// default).
    pub theta1_max_deg: f64,
    /// Lower edge of the `theta2` range, in degrees, in [-180, 180] and
    /// below the upper edge (15 by default).
    pub theta2_min_deg: f64,
    /// Upper edge of the `theta2` range, in degrees, in [-180, 180] (75 by
    /// default).
    pub theta2_max_deg: f64,
    /// Width of the square cells, in degrees, in (0, 360] (2 by default,
    /// giving 30 x 30 = 900 observations). Each range must hold a whole
    /// number of cells, at most [`MAX_GRID_CELLS`] in all, and the
    /// observation model's fine grid at most [`MAX_FINE_POINTS`] points.
    pub cell_deg: f64,
}

/// Gripper parameters as written in a RON file (lengths in metres, angles in
/// degrees, stiffnesses in N m/rad, forces in N). Check them with
/// [`GripperParams::check`].
///
/// The gripper's fields are required (`r_min` may be left out); each
/// section after them and the two refinements are optional in the file, a
/// missing one taking its
/// [`Default`] (which can differ from the embedded file's value, as for
/// [`TrialParams::max_steps`]). The defaults quoted here are those of the
/// embedded file, [`DEFAULT_CONFIG`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GripperParams {
    /// Length of the base (proximal) link, J1 to J2, in metres; in
    /// [0.001, 1] (0.070).
    pub l1: f64,
    /// Length of the distal link, J2 to the tip, in metres; in [0.001, 1]
    /// (0.050).
    pub l2: f64,
    /// Rest angle of J1, `phi1`: the base link's angle from the palm normal
    /// with no contact force, in degrees, positive in flexion (toward the
    /// centreline); inside the grid's `theta1` range (25).
    pub phi1_deg: f64,
    /// Rest angle of J2, `phi2`: the distal link's angle relative to the
    /// base link with no contact force, in degrees; in (0, 180) and inside
    /// the grid's `theta2` range (45).
    pub phi2_deg: f64,
    /// Stiffness of J1, in N m/rad: `tau1 = k1 (theta1 - phi1)`; in
    /// [0.001, 1e6] (0.5).
    pub k1: f64,
    /// Stiffness of J2, in N m/rad: `tau2 = k2 (theta2 - phi2)`; in
    /// [0.001, 1e6] (0.2).
    pub k2: f64,
    /// Smallest kinetic friction coefficient of a slipping contact,
    /// non-negative and at most `mu_max` (0.2). The scenes' friction is
    /// drawn from `[mu_min, mu_max]`.
    pub mu_min: f64,
    /// Largest friction coefficient, in (0, 10] (1.0): it bounds a rolling
    /// or sticking contact's `|Ft / N|` and a slipping one's kinetic `mu`.
    pub mu_max: f64,
    /// `Fmax`, the largest contact force, in newtons; in [0.001, 100]
    /// (2.0). Every contact state's feasible set requires `|F| <= Fmax`,
    /// and a motion stops once a contact force exceeds it.
    pub f_max: f64,
    /// The optional geometry prior: objects are round with radius at least
    /// this, in metres, so an inside link-2 contact needs
    /// `s >= r_min tan(theta2 / 2)` ([`GripperConfig::l_low`]). `None` (the
    /// default, the paper's general case) turns it off; in (0, 1] when
    /// given.
    pub r_min: Option<f64>,
    /// Standard deviation `sigma` of the Gaussian joint-angle sensor noise,
    /// in degrees; in [1e-6, 30] (1.0).
    pub sigma_deg: f64,
    /// The joint-angle observation grid (30 x 30 cells of 2 degrees).
    pub grid: ObservationGrid,
    /// The observation floor `eta`: each row of `P(o | s)` becomes
    /// `(1 - eta) P(o | s) + eta / |O|`, so no observation is impossible in
    /// every state; in [0, 1) (1e-3).
    pub eta: f64,
    /// Distance `w` between the two J1 joints, in metres; in [0.001, 2]
    /// (0.190, 37 mm between the resting tips). The left finger is the mirror image
    /// of the right one in the centreline `x = -w / 2`; the observation
    /// model does not depend on it.
    pub palm_width: f64,
    /// Sub-regions of equal contact length that each link-2 state is split
    /// into (the paper's proposed refinement), 1 to 16; 1 (the default)
    /// keeps the paper's states. The refined states times the grid's cells
    /// must keep the observation model within [`MAX_FINE_POINTS`] and
    /// [`MAX_OBSERVATION_ENTRIES`].
    #[serde(default = "one")]
    pub refine_link2: usize,
    /// Sub-regions of equal contact length that each link-1 state is split
    /// into, 1 to 16; 1 (the default) keeps the paper's states.
    #[serde(default = "one")]
    pub refine_link1: usize,
    /// The simulator's scene distribution (section `scenes`).
    #[serde(default)]
    pub scenes: SceneParams,
    /// Motion sizes and rewards (section `actions`).
    #[serde(default)]
    pub actions: ActionParams,
    /// The paper model's Monte Carlo estimate of `Q(a)` and `R(s, a)`
    /// (section `estimation`).
    #[serde(default)]
    pub estimation: EstimationParams,
    /// Closed-loop trials of the grasp pipeline (section `trials`); the
    /// trials' seed must differ from both estimates' seeds.
    #[serde(default)]
    pub trials: TrialParams,
    /// The position model's grid of where the object lies relative to the
    /// hand (section `position`).
    #[serde(default)]
    pub position: PositionGridParams,
    /// The exploring-start estimate of the position model (section
    /// `exploration`).
    #[serde(default)]
    pub exploration: ExplorationParams,
    /// The pipeline's offline solves (section `solve`).
    #[serde(default)]
    pub solve: SolveParams,
    /// Contact-pad error rates, for the sensor suites with pads (section
    /// `pads`).
    #[serde(default)]
    pub pads: PadNoise,
    /// The grasp POMDPs' discount factor, in (0, 1) (0.95, also the default
    /// when absent).
    #[serde(default = "default_discount")]
    pub discount: f64,
}

fn default_discount() -> f64 {
    0.95
}

fn one() -> usize {
    1
}

/// A checked configuration, with angles in radians and the observation
/// grid's size derived; made by [`GripperParams::check`].
#[derive(Debug, Clone, PartialEq)]
pub struct GripperConfig {
    /// The parameters as checked, sections included, in the file's units.
    pub params: GripperParams,
    /// Rest angle of J1, in radians (`params.phi1_deg`).
    pub phi1: f64,
    /// Rest angle of J2, in radians (`params.phi2_deg`).
    pub phi2: f64,
    /// Joint-angle sensor noise (standard deviation), in radians
    /// (`params.sigma_deg`).
    pub sigma: f64,
    /// The grid's `theta1` range `(min, max)`, in radians: the sensed range
    /// of J1 and its joint stops.
    pub theta1_range: (f64, f64),
    /// The grid's `theta2` range `(min, max)`, in radians: the sensed range
    /// of J2 and its joint stops.
    pub theta2_range: (f64, f64),
    /// Width of a grid cell, in radians.
    pub cell: f64,
    /// Cells along `theta1` (30 by default).
    pub n1: usize,
    /// Cells along `theta2` (30 by default).
    pub n2: usize,
    /// Problems that do not stop the model from being built: a largest
    /// deflection (`Fmax` times the lever arm over the stiffness) that leaves
    /// the grid, where the joint stops then hold the finger.
    pub warnings: Vec<String>,
}

impl GripperParams {
    /// Reads parameters from RON text; `file` names the source in errors.
    /// A field that the configuration does not have (a misspelt name) is an
    /// error naming it.
    pub fn from_ron(text: &str, file: &str) -> Result<Self> {
        crate::error::from_ron(text, file)
    }

    /// The embedded default parameters, [`DEFAULT_CONFIG`], unchecked.
    pub fn default_params() -> Self {
        // The embedded file is part of the crate and checked by its tests.
        Self::from_ron(DEFAULT_CONFIG, "configs/default.ron").unwrap_or_else(|e| panic!("embedded default: {e}"))
    }

    /// Checks every parameter against the range in its doc and derives the
    /// grid: each section's fields (errors name `section.field`), the
    /// discount, the trials' seed against both estimates', the visits that
    /// the exploring-start estimate plans on the position grid, the
    /// gripper's lengths, stiffnesses, friction bounds, noise, floor and
    /// refinements, and the grid (ranges holding a whole number of cells,
    /// at most [`MAX_GRID_CELLS`], the rest pose inside), and the sizes of
    /// the observation models these lead to ([`MAX_FINE_POINTS`],
    /// [`MAX_OBSERVATION_ENTRIES`]). Deflections that can leave the grid
    /// are [`GripperConfig::warnings`], not errors.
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
        let (columns, rows) = self.position.cells(self.actions.step).map_err(in_section("position"))?;
        let classes = self.position.size_bounds.len().saturating_add(1);
        // `cells` has checked the product against MAX_CELLS.
        let cells = columns.saturating_mul(rows).saturating_mul(classes);
        self.exploration
            .check_visits(cells)
            .map_err(in_section("exploration"))?;
        self.solve.validate().map_err(in_section("solve"))?;
        self.pads = self.pads.check().map_err(in_section("pads"))?;
        if !(self.discount > 0.0 && self.discount < 1.0) {
            return Err(invalid(
                "discount",
                format!("{} is outside (0, 1)", Number(self.discount)),
            ));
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
        within("l1", self.l1, (1e-3, 1.0), " m")?;
        within("l2", self.l2, (1e-3, 1.0), " m")?;
        within("k1", self.k1, (1e-3, 1e6), " N m/rad")?;
        within("k2", self.k2, (1e-3, 1e6), " N m/rad")?;
        within("f_max", self.f_max, (1e-3, 100.0), " N")?;
        within("sigma_deg", self.sigma_deg, (1e-6, 30.0), " degrees")?;
        within("palm_width", self.palm_width, (1e-3, 2.0), " m")?;
        within("phi1_deg", self.phi1_deg, (-180.0, 180.0), " degrees")?;
        if !(self.mu_min >= 0.0 && self.mu_min.is_finite()) {
            return Err(invalid(
                "mu_min",
                format!("{} must be a non-negative number", Number(self.mu_min)),
            ));
        }
        positive_up_to("mu_max", self.mu_max, 10.0, "")?;
        if self.mu_min > self.mu_max {
            return Err(invalid(
                "mu_min",
                format!("mu_min {} is above mu_max {}", Number(self.mu_min), Number(self.mu_max)),
            ));
        }
        if !(self.eta >= 0.0 && self.eta < 1.0) {
            return Err(invalid("eta", format!("{} is outside [0, 1)", Number(self.eta))));
        }
        if let Some(r) = self.r_min {
            positive_up_to("r_min", r, 1.0, " m")?;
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
        positive_up_to("grid.cell_deg", g.cell_deg, 360.0, " degrees")?;
        for (field, lo, hi) in [
            ("grid.theta1", g.theta1_min_deg, g.theta1_max_deg),
            ("grid.theta2", g.theta2_min_deg, g.theta2_max_deg),
        ] {
            within(field, lo, (-180.0, 180.0), " degrees")?;
            within(field, hi, (-180.0, 180.0), " degrees")?;
            if lo >= hi {
                return Err(invalid(field, format!("empty range [{}, {}]", Number(lo), Number(hi))));
            }
        }
        // Counted in floating point and compared with the bound before any
        // conversion, so that a tiny cell cannot overflow the count.
        let cells = |field: &'static str, lo: f64, hi: f64| -> Result<usize> {
            let n = ((hi - lo) / g.cell_deg).round();
            if n > MAX_GRID_CELLS as f64 {
                return Err(invalid(
                    "grid",
                    format!(
                        "{} degree cells make {} cells along {field}, more than the {MAX_GRID_CELLS} the grid may have",
                        Number(g.cell_deg),
                        Number(n)
                    ),
                ));
            }
            if n < 1.0 || ((hi - lo) - n * g.cell_deg).abs() > 1e-9 * (hi - lo).abs().max(1.0) {
                return Err(invalid(
                    field,
                    format!(
                        "the range [{}, {}] is not a whole number of {} degree cells",
                        Number(lo),
                        Number(hi),
                        Number(g.cell_deg)
                    ),
                ));
            }
            // In 1..=MAX_GRID_CELLS, so the conversion is exact.
            Ok(n as usize)
        };
        let n1 = cells("grid.theta1", g.theta1_min_deg, g.theta1_max_deg)?;
        let n2 = cells("grid.theta2", g.theta2_min_deg, g.theta2_max_deg)?;
        if product_up_to(&[n1, n2], MAX_GRID_CELLS).is_none() {
            return Err(invalid(
                "grid",
                format!("{n1} x {n2} cells is more than the {MAX_GRID_CELLS} the grid may have"),
            ));
        }
        let inside = |v: f64, lo: f64, hi: f64| v >= lo && v <= hi;
        if !inside(self.phi1_deg, g.theta1_min_deg, g.theta1_max_deg)
            || !inside(self.phi2_deg, g.theta2_min_deg, g.theta2_max_deg)
        {
            return Err(invalid(
                "grid",
                format!(
                    "the rest pose ({}, {}) deg lies outside the grid",
                    Number(self.phi1_deg),
                    Number(self.phi2_deg)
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
        let config = GripperConfig {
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
        };
        config.check_model_sizes()?;
        Ok(config)
    }
}

impl GripperConfig {
    /// Checks the sizes of the observation models that the configuration
    /// leads to: the fine-grid points over all states (at most
    /// [`MAX_FINE_POINTS`]) and the entries of the joint-and-pad
    /// observation matrix over the refined states and No Contact between
    /// the fingers (at most [`MAX_OBSERVATION_ENTRIES`]), naming `grid`.
    fn check_model_sizes(&self) -> Result<()> {
        // One more state: No Contact between the fingers, in split models.
        let states = self.states().len().saturating_add(1);
        let (p1, p2) = crate::observation::fine_grid_points(self);
        let fine = states as f64 * p1 * p2;
        if fine.is_nan() || fine > MAX_FINE_POINTS as f64 {
            return Err(invalid(
                "grid",
                format!(
                    "the observation model would evaluate {states} states at {} x {} fine points, more than {MAX_FINE_POINTS}: \
                     use larger cells, fewer sub-regions, or less deflection (Fmax times the lever arm over the stiffness) or noise",
                    Number(p1),
                    Number(p2)
                ),
            ));
        }
        let readings = 1usize << crate::sensors::PADS.len();
        if product_up_to(&[states, self.n1, self.n2, readings], MAX_OBSERVATION_ENTRIES).is_none() {
            return Err(invalid(
                "grid",
                format!(
                    "{states} states x {} x {} cells x {readings} pad readings is more than {MAX_OBSERVATION_ENTRIES} observation probabilities: \
                     use larger cells or fewer sub-regions",
                    self.n1, self.n2
                ),
            ));
        }
        Ok(())
    }

    /// The embedded default configuration, [`DEFAULT_CONFIG`], checked.
    pub fn default_config() -> Result<Self> {
        GripperParams::default_params().check()
    }

    /// `l_low = R_min tan(theta2 / 2)`, the shortest inside contact on link
    /// 2 that the geometry prior allows (0 without the prior).
    pub fn l_low(&self, theta2: f64) -> f64 {
        self.params.r_min.map_or(0.0, |r| (r * (theta2 / 2.0).tan()).max(0.0))
    }

    /// The paper model's states under this configuration's refinement
    /// (`refine_link2`, `refine_link1`): the fourteen without one.
    pub fn states(&self) -> Vec<crate::states::GraspState> {
        crate::states::GraspState::refined(self.params.refine_link2, self.params.refine_link1)
    }

    /// Number of joint-angle observation cells, `n1 * n2` (900 by default).
    pub fn num_observations(&self) -> usize {
        self.n1 * self.n2
    }

    /// Centre `(theta1, theta2)` of cell `(i, j)` in degrees, computed in
    /// degrees so that printed centres are exact.
    ///
    /// # Examples
    ///
    /// ```
    /// let config = pomdp_gripper::GripperConfig::default_config()?;
    /// // The first cell spans [-5, -3] x [15, 17] degrees.
    /// assert_eq!(config.cell_centre_deg(0, 0), (-4.0, 16.0));
    /// assert_eq!(config.cell_centre_deg(29, 29), (54.0, 74.0));
    /// # Ok::<(), pomdp_gripper::Error>(())
    /// ```
    pub fn cell_centre_deg(&self, i: usize, j: usize) -> (f64, f64) {
        let g = &self.params.grid;
        (
            g.theta1_min_deg + (i as f64 + 0.5) * g.cell_deg,
            g.theta2_min_deg + (j as f64 + 0.5) * g.cell_deg,
        )
    }

    /// Centre `(theta1, theta2)` of cell `(i, j)` in radians.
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
    use pomdp_core::InvalidParameter;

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

    /// A configuration that leaves a section out gets what the embedded
    /// file says, so the file and the sections' defaults must agree.
    #[test]
    fn each_sections_default_is_the_embedded_files() {
        let p = GripperParams::default_params();
        assert_eq!(p.scenes, SceneParams::default());
        assert_eq!(p.actions, ActionParams::default());
        assert_eq!(p.estimation, EstimationParams::default());
        assert_eq!(p.trials, TrialParams::default());
        assert_eq!(p.position, PositionGridParams::default());
        assert_eq!(p.exploration, ExplorationParams::default());
        assert_eq!(p.solve, SolveParams::default());
        assert_eq!(p.pads, PadNoise::default());
    }

    #[test]
    fn section_errors_name_the_field_at_fault() {
        let field = |r: Result<GripperConfig>| match r {
            Err(Error::InvalidSection { field, .. }) => field,
            other => panic!("expected an invalid-section error, got {other:?}"),
        };
        assert_eq!(field(with(|p| p.estimation.episode_length = 0)), "episode_length");
        assert_eq!(field(with(|p| p.estimation.scenes = 0)), "scenes");
        assert_eq!(field(with(|p| p.trials.max_steps = 0)), "max_steps");
        assert_eq!(field(with(|p| p.trials.episodes = 0)), "episodes");
        assert_eq!(field(with(|p| p.exploration.walk_length = 5000)), "walk_length");
        assert_eq!(field(with(|p| p.exploration.max_approach = 5000)), "max_approach");
        assert_eq!(field(with(|p| p.scenes.corner_radius = f64::NAN)), "corner_radius");
        assert_eq!(field(with(|p| p.solve.solvers = vec!["fib".into()])), "solvers");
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
