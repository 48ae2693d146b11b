//! The sections of a gripper configuration file: the scene distribution,
//! the actions, the estimates, the position grid, the trials, the solves
//! and the pads.
//!
//! Each section is a plain RON struct with its defaults and a `check` that
//! names the field at fault; [`GripperParams::check`] prefixes the
//! section's name (`` `scenes.size` ``). Every field may be left out of a
//! file and takes its [`Default`], quoted in each field's doc. They depend
//! on nothing else in the crate, so the modules that use them and the
//! configuration that holds them import them from here, and no module
//! imports the configuration back through them.
//!
//! [`GripperParams::check`]: crate::config::GripperParams::check

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use pomdp_core::InvalidParameter;

/// Largest number of cells of the position grid, over all size classes
/// together (the default grid has 504).
pub const MAX_CELLS: usize = 20_000;

// ---- from scene.rs
/// The scene distribution, as written in RON (metres): an object drawn
/// below and beside the resting hand, used by [`crate::scene::draw_scene`]
/// for the estimates' and the trials' scenes. Each range is `(low, high)`,
/// drawn from uniformly; the friction coefficient is drawn from
/// `[mu_min, mu_max]` of the gripper's parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SceneParams {
    /// Probability that an object is a circle, else a regular polygon at a
    /// uniform orientation; in [0, 1] (0.5).
    pub circle_probability: f64,
    /// Polygon side counts to choose from, uniformly; each at least 3, and
    /// at least one unless `circle_probability` is 1 (`[3, 4, 5, 6]`).
    pub polygon_sides: Vec<usize>,
    /// Range of the object's size, in metres: the diameter of a circle, the
    /// circumdiameter of a polygon; positive (10 to 30 mm).
    pub size: (f64, f64),
    /// Range of the object centre's `x` relative to the hand's centreline,
    /// in metres, positive to the right (-40 to 40 mm).
    pub offset_x: (f64, f64),
    /// Range of the gap between the resting fingertips' line and the top of
    /// the object's circumscribed circle, in metres; positive (2 to 30 mm).
    /// A scene in which the resting hand would touch the object is drawn
    /// again.
    pub gap_below_tips: (f64, f64),
    /// Radius of the polygons' rounded corners, in metres (1 mm; see
    /// [`Shape::Polygon`]): at a sharp corner the contact normal would
    /// jump, and the equilibrium solve stall.
    ///
    /// [`Shape::Polygon`]: crate::geometry::Shape::Polygon
    #[serde(default = "default_corner_radius")]
    pub corner_radius: f64,
}

impl Default for SceneParams {
    fn default() -> Self {
        Self {
            circle_probability: 0.5,
            polygon_sides: vec![3, 4, 5, 6],
            size: (0.010, 0.030),
            offset_x: (-0.040, 0.040),
            gap_below_tips: (0.002, 0.030),
            corner_radius: default_corner_radius(),
        }
    }
}

impl SceneParams {
    /// Checks the probability, the side counts and the three ranges (`size`
    /// and `gap_below_tips` positive), naming the field at fault.
    pub fn check(self) -> Result<Self> {
        if !(0.0..=1.0).contains(&self.circle_probability) {
            return Err(Error::InvalidConfig(InvalidParameter {
                name: "circle_probability",
                message: format!("{} is not in [0, 1]", self.circle_probability),
            }));
        }
        if self.circle_probability < 1.0 && (self.polygon_sides.is_empty() || self.polygon_sides.iter().any(|&n| n < 3))
        {
            return Err(Error::InvalidConfig(InvalidParameter {
                name: "polygon_sides",
                message: "give side counts of at least 3".into(),
            }));
        }
        range("size", self.size, true)?;
        range("offset_x", self.offset_x, false)?;
        range("gap_below_tips", self.gap_below_tips, true)?;
        // A radius that does not fit in the smallest object's corners would
        // only fail later, when a scene's shape is built.
        if !(self.corner_radius >= 0.0 && self.corner_radius < self.size.0 / 2.0) {
            return Err(Error::InvalidConfig(InvalidParameter {
                name: "corner_radius",
                message: format!(
                    "{} must be non-negative and below half the smallest size, {}",
                    self.corner_radius,
                    self.size.0 / 2.0
                ),
            }));
        }
        Ok(self)
    }
}

fn default_corner_radius() -> f64 {
    1e-3
}

fn range(field: &'static str, (lo, hi): (f64, f64), positive: bool) -> Result<()> {
    if !(lo.is_finite() && hi.is_finite() && lo <= hi) || (positive && lo <= 0.0) {
        return Err(Error::InvalidConfig(InvalidParameter {
            name: field,
            message: format!(
                "[{lo}, {hi}] is not a valid range{}",
                if positive { " of positive values" } else { "" }
            ),
        }));
    }
    Ok(())
}

// ---- from actions.rs
/// Motion sizes and rewards, as written in RON (metres, degrees): the
/// actions of `gripper-model.md`, section 6, and the rewards of section 7.
/// Every motion stops early once a contact force exceeds `Fmax`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ActionParams {
    /// Length of each of the four straight motions (right, left, up, down)
    /// of the base, in metres; positive (5 mm). It is also the side of the
    /// position grid's cells.
    pub step: f64,
    /// Largest travel of a trace action along `+-t2`, the distal link's
    /// direction, in metres; positive (30 mm).
    pub max_trace: f64,
    /// Travel before a trace may stop on `theta2` returning to rest, in
    /// metres; positive and at most `max_trace` (2 mm). Without contact a
    /// trace stops after exactly this travel.
    pub min_trace: f64,
    /// How close `theta2` must come back to `phi2` for a trace to stop, in
    /// degrees; positive (1 deg).
    pub rest_tolerance_deg: f64,
    /// Reward of every motion (-1).
    pub motion_reward: f64,
    /// Further reward when a motion is stopped by `Fmax` (-10).
    pub force_stop_reward: f64,
    /// Reward of a Grasp that holds the object (+100).
    pub grasp_success_reward: f64,
    /// Reward of a Grasp that does not hold it (-50).
    pub grasp_failure_reward: f64,
}

impl Default for ActionParams {
    fn default() -> Self {
        Self {
            step: 0.005,
            max_trace: 0.030,
            min_trace: 0.002,
            rest_tolerance_deg: 1.0,
            motion_reward: -1.0,
            force_stop_reward: -10.0,
            grasp_success_reward: 100.0,
            grasp_failure_reward: -50.0,
        }
    }
}

impl ActionParams {
    /// Checks that the lengths and the tolerance are positive, the rewards
    /// finite and `min_trace <= max_trace`, naming the field at fault.
    pub fn check(self) -> Result<Self> {
        for (field, v) in [
            ("step", self.step),
            ("max_trace", self.max_trace),
            ("min_trace", self.min_trace),
            ("rest_tolerance_deg", self.rest_tolerance_deg),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(Error::InvalidConfig(InvalidParameter {
                    name: field,
                    message: format!("{v} must be a positive number"),
                }));
            }
        }
        for (field, v) in [
            ("motion_reward", self.motion_reward),
            ("force_stop_reward", self.force_stop_reward),
            ("grasp_success_reward", self.grasp_success_reward),
            ("grasp_failure_reward", self.grasp_failure_reward),
        ] {
            if !v.is_finite() {
                return Err(Error::InvalidConfig(InvalidParameter {
                    name: field,
                    message: format!("{v} is not a finite number"),
                }));
            }
        }
        if self.min_trace > self.max_trace {
            return Err(Error::InvalidConfig(InvalidParameter {
                name: "min_trace",
                message: "must not exceed max_trace".into(),
            }));
        }
        Ok(self)
    }
}

// ---- from estimation.rs
/// Settings of the paper model's Monte Carlo estimate
/// ([`crate::estimation`]): its sample size, its data-collection policy,
/// the smoothing and the seed. "Without contact" and "in contact" refer to
/// the right finger's true contact state, which the data policy sees.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct EstimationParams {
    /// Scenes simulated, one episode each; at least 1 (2000).
    pub scenes: usize,
    /// Most actions per episode, the approach included; at least 1 (20).
    pub episode_length: usize,
    /// Each episode first moves down a number of times drawn uniformly from
    /// `0..=approach_steps` (the object starts below), then explores (10).
    pub approach_steps: usize,
    /// Probability of Grasp at a step without contact, in [0, 1] (0.06).
    pub grasp_probability_free: f64,
    /// Probability of Grasp at a step in contact, in [0, 1] (0.1).
    pub grasp_probability_contact: f64,
    /// Relative weights of right, left, up, down, trace-down, trace-up
    /// without contact: non-negative with a positive sum
    /// (`[0.5, 0.5, 0.2, 6, 0.3, 0.3]`, mostly down, toward the object).
    pub free_weights: [f64; 6],
    /// The same in contact (`[1, 1, 0.5, 3, 1, 1]`).
    pub contact_weights: [f64; 6],
    /// Additive smoothing `alpha` of the transition counts,
    /// `Q(a)_{s,s'} = (n_a(s, s') + alpha) / (sum n + alpha |S|)`; positive
    /// (0.5).
    pub alpha: f64,
    /// Rows `(action, state)` with fewer samples than this are flagged in
    /// the estimate (20).
    pub min_samples: usize,
    /// Seed of the scenes and of the data policy's streams (0); the trials'
    /// seed must differ from it.
    pub seed: u64,
}

impl Default for EstimationParams {
    fn default() -> Self {
        Self {
            scenes: 2000,
            episode_length: 20,
            approach_steps: 10,
            grasp_probability_free: 0.06,
            grasp_probability_contact: 0.1,
            free_weights: [0.5, 0.5, 0.2, 6.0, 0.3, 0.3],
            contact_weights: [1.0, 1.0, 0.5, 3.0, 1.0, 1.0],
            alpha: 0.5,
            min_samples: 20,
            seed: 0,
        }
    }
}

impl EstimationParams {
    /// Checks the counts, the probabilities, the smoothing and the weights,
    /// naming the field at fault.
    pub fn check(self) -> Result<Self> {
        let bad = |field: &'static str, message: &str| {
            Error::InvalidConfig(InvalidParameter {
                name: field,
                message: message.into(),
            })
        };
        if self.scenes == 0 {
            return Err(bad("scenes", "must be at least 1"));
        }
        if self.episode_length == 0 {
            return Err(bad("episode_length", "must be at least 1"));
        }
        for (field, p) in [
            ("grasp_probability_free", self.grasp_probability_free),
            ("grasp_probability_contact", self.grasp_probability_contact),
        ] {
            if !(0.0..=1.0).contains(&p) {
                return Err(bad(field, "must be in [0, 1]"));
            }
        }
        if !(self.alpha > 0.0 && self.alpha.is_finite()) {
            return Err(bad("alpha", "must be positive"));
        }
        for (field, w) in [
            ("free_weights", &self.free_weights),
            ("contact_weights", &self.contact_weights),
        ] {
            if w.iter().any(|w| !(*w >= 0.0 && w.is_finite())) || w.iter().sum::<f64>() <= 0.0 {
                return Err(bad(field, "must be non-negative with a positive sum"));
            }
        }
        Ok(self)
    }
}

// ---- from exploration.rs
/// Settings of the position model's exploring-start estimate
/// ([`crate::exploration`]), as written in RON, with its defaults in
/// parentheses.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ExplorationParams {
    /// Samples wanted in every `(state, action)` row, 1 to 100 000 (20).
    pub min_samples: usize,
    /// Random motions after an episode lands, each followed by another
    /// visit (a sample of every action), at most 1000 (1).
    pub walk_length: usize,
    /// Most rounds of episodes on the cells still short of samples, 1 to
    /// 1000 (6).
    pub max_rounds: usize,
    /// Attempts on a cell that no episode lands in before it counts as
    /// unreachable and leaves the model; at least 1 (12).
    pub give_up_after: usize,
    /// Most motion steps of an approach: how far, in cells, from the target
    /// an episode may start; 1 to 1000 (16).
    pub max_approach: usize,
    /// Seed of the episodes' streams, of the start distribution's scenes and
    /// of the empirical observation model's readings (2, apart from the
    /// paper model's estimate's 0). The trials' seed must differ from it.
    pub seed: u64,
}

impl Default for ExplorationParams {
    fn default() -> Self {
        Self {
            min_samples: 20,
            walk_length: 1,
            max_rounds: 6,
            give_up_after: 12,
            max_approach: 16,
            seed: 2,
        }
    }
}

impl ExplorationParams {
    /// Checks that the counts are at least 1 (`walk_length` may be 0) and
    /// within their bounds, naming the field at fault.
    pub fn check(self) -> Result<Self> {
        for (field, v) in [
            ("min_samples", self.min_samples),
            ("max_rounds", self.max_rounds),
            ("give_up_after", self.give_up_after),
            ("max_approach", self.max_approach),
        ] {
            if v == 0 {
                return Err(Error::InvalidConfig(InvalidParameter {
                    name: field,
                    message: "must be at least 1".into(),
                }));
            }
        }
        for (field, v, most) in [
            ("min_samples", self.min_samples, 100_000),
            ("walk_length", self.walk_length, 1000),
            ("max_rounds", self.max_rounds, 1000),
            ("max_approach", self.max_approach, 1000),
        ] {
            if v > most {
                return Err(Error::InvalidConfig(InvalidParameter {
                    name: field,
                    message: format!("{v} is more than the most allowed, {most}"),
                }));
            }
        }
        Ok(self)
    }
}

// ---- from position_grid.rs
/// The position model's grid as written in RON (metres, in the hand frame
/// of [`crate::position_grid`]); its cells' side is the motion step,
/// [`ActionParams::step`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PositionGridParams {
    /// Range of the object centre's `x` relative to the hand's centreline,
    /// in metres, positive to the right: a whole number of motion steps
    /// (-60 to 60 mm, 24 columns of 5 mm).
    pub x: (f64, f64),
    /// Range of the object centre's `y` relative to the resting-tip line,
    /// in metres, positive up: a whole number of motion steps (-50 to
    /// 55 mm, 21 rows).
    pub y: (f64, f64),
    /// Diameters, in metres, that split the objects into size classes:
    /// positive and ascending; empty (the default) for one class.
    pub size_bounds: Vec<f64>,
}

impl Default for PositionGridParams {
    fn default() -> Self {
        Self {
            x: (-0.060, 0.060),
            y: (-0.050, 0.055),
            size_bounds: Vec::new(),
        }
    }
}

impl PositionGridParams {
    /// Checks the ranges against the cell size (the motion step), each of
    /// which must hold a whole number of cells, and returns the columns and
    /// rows.
    pub fn cells(&self, cell: f64) -> Result<(usize, usize)> {
        let invalid =
            |field: &'static str, message: String| Error::InvalidConfig(InvalidParameter { name: field, message });
        if !(cell > 0.0 && cell.is_finite()) {
            return Err(invalid("cell", format!("{cell} must be a positive length")));
        }
        let count = |field: &'static str, (lo, hi): (f64, f64)| -> Result<usize> {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(invalid(field, format!("[{lo}, {hi}] is not a range")));
            }
            let n = ((hi - lo) / cell).round();
            if n < 1.0 || ((hi - lo) - n * cell).abs() > 1e-9 || n > MAX_CELLS as f64 {
                return Err(invalid(
                    field,
                    format!(
                        "the range [{lo}, {hi}] must hold a whole number (1 to {MAX_CELLS}) of cells of the motion step {cell}"
                    ),
                ));
            }
            Ok(n as usize)
        };
        let nx = count("x", self.x)?;
        let ny = count("y", self.y)?;
        if self.size_bounds.iter().any(|d| !(d.is_finite() && *d > 0.0))
            || self.size_bounds.windows(2).any(|w| w[0] >= w[1])
        {
            return Err(invalid(
                "size_bounds",
                format!("{:?} must be positive diameters in ascending order", self.size_bounds),
            ));
        }
        let total = nx
            .checked_mul(ny)
            .and_then(|n| n.checked_mul(self.size_bounds.len() + 1))
            .filter(|&n| n <= MAX_CELLS)
            .ok_or_else(|| {
                invalid(
                    "x, y and size_bounds",
                    format!(
                        "{nx} x {ny} cells x {} size classes is more than {MAX_CELLS}",
                        self.size_bounds.len() + 1
                    ),
                )
            })?;
        debug_assert!(total > 0);
        Ok((nx, ny))
    }
}

// ---- from sensors.rs
/// Error rates of the five binary contact pads of a finger, each reading
/// independent of the others and of the joint angles given the state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PadNoise {
    /// Probability that a pad the state does not press reads "touched", in
    /// [0, 1) (0.05).
    pub false_positive: f64,
    /// Probability that a pad the state presses reads "not touched", in
    /// [0, 1) (0.1).
    pub false_negative: f64,
}

impl Default for PadNoise {
    fn default() -> Self {
        Self {
            false_positive: 0.05,
            false_negative: 0.1,
        }
    }
}

impl PadNoise {
    /// Checks that both rates are in [0, 1), naming the field at fault.
    pub fn check(self) -> Result<Self> {
        for (field, v) in [
            ("false_positive", self.false_positive),
            ("false_negative", self.false_negative),
        ] {
            if !(0.0..1.0).contains(&v) {
                return Err(Error::InvalidConfig(InvalidParameter {
                    name: field,
                    message: format!("{v} is outside [0, 1)"),
                }));
            }
        }
        Ok(self)
    }
}

// ---- from trials.rs
/// Settings of the closed-loop trials ([`crate::trials`]), as written in
/// RON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TrialParams {
    /// Episodes (scenes) per controller, at least 1 (300).
    pub episodes: usize,
    /// Most actions of an episode, Grasp included, before it is cut as a
    /// failure to grasp; at least 1 (40). It is also the horizon of each
    /// policy's evaluation in its own POMDP.
    pub max_steps: usize,
    /// Seed of the trial scenes and sensor noise (1); it must differ from
    /// both estimates' seeds, so the trials run on scenes the estimates
    /// never saw.
    pub seed: u64,
}

impl Default for TrialParams {
    fn default() -> Self {
        Self {
            episodes: 300,
            max_steps: 40,
            seed: 1,
        }
    }
}

impl TrialParams {
    /// Checks that `episodes` and `max_steps` are at least 1.
    pub fn check(self) -> Result<Self> {
        for (field, v) in [("episodes", self.episodes), ("max_steps", self.max_steps)] {
            if v == 0 {
                return Err(Error::InvalidConfig(InvalidParameter {
                    name: field,
                    message: "must be at least 1".into(),
                }));
            }
        }
        Ok(self)
    }
}

/// The grasp pipeline's offline solves, as written in RON (read by
/// [`crate::pipeline::PipelineOptions::from_config`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SolveParams {
    /// Solver names, each giving one policy row; at least one
    /// (`["greedy", "qmdp", "hsvi"]`).
    pub solvers: Vec<String>,
    /// Solver parameters, `[solver.]key=value` (as `--set` takes them)
    /// (`["hsvi.tree_memory_mib=1024"]`: HSVI's belief tree capped at
    /// 1 GiB).
    pub set: Vec<String>,
    /// Wall-clock budget of each solve, in seconds, in (0, 86400] (30).
    pub time_limit: f64,
}

impl Default for SolveParams {
    fn default() -> Self {
        Self {
            solvers: vec!["greedy".into(), "qmdp".into(), "hsvi".into()],
            set: vec!["hsvi.tree_memory_mib=1024".into()],
            time_limit: 30.0,
        }
    }
}

impl SolveParams {
    /// Checks the names, the assignments and the budget.
    pub fn validate(&self) -> Result<()> {
        let kinds = self
            .solvers
            .iter()
            .map(|s| s.parse::<pomdp_solvers::SolverKind>())
            .collect::<std::result::Result<Vec<_>, _>>()
            .map_err(|e| {
                Error::InvalidConfig(InvalidParameter {
                    name: "solvers",
                    message: e.to_string(),
                })
            })?;
        if kinds.is_empty() {
            return Err(Error::InvalidConfig(InvalidParameter {
                name: "solvers",
                message: "give at least one solver".into(),
            }));
        }
        if let Some(k) = kinds.iter().find(|k| !k.gives_policy()) {
            return Err(Error::InvalidConfig(InvalidParameter {
                name: "solvers",
                message: format!("{k} gives a bound, not a policy; choose greedy, qmdp, pbvi, perseus or hsvi"),
            }));
        }
        pomdp_solvers::configure(&kinds, self.set.iter().map(String::as_str)).map_err(|e| {
            Error::InvalidConfig(InvalidParameter {
                name: "set",
                message: e.to_string(),
            })
        })?;
        if !(self.time_limit > 0.0 && self.time_limit <= 86_400.0) {
            return Err(Error::InvalidConfig(InvalidParameter {
                name: "time_limit",
                message: format!("{} s is not in (0, 86400]", self.time_limit),
            }));
        }
        Ok(())
    }
}
