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

use crate::error::{Error, Number, Result, tidy};
use pomdp_core::InvalidParameter;

/// Largest number of cells of the position grid, over all size classes
/// together (the default grid has 504).
pub const MAX_CELLS: usize = 20_000;

/// Most sides of a scene's polygons ([`SceneParams::polygon_sides`]): each
/// proximity query visits every side.
pub const MAX_POLYGON_SIDES: usize = 64;

/// Most simulated actions that a section may plan: the estimate's
/// `scenes * episode_length` and the trials' `episodes * max_steps` (per
/// controller). The defaults plan 40 000 and 12 000.
pub const MAX_ACTIONS: usize = 10_000_000;

/// Largest reward magnitude of [`ActionParams`]: discounted sums of larger
/// rewards come near the largest finite `f64`.
pub const MAX_REWARD: f64 = 1e6;

/// Largest data-policy weight of [`EstimationParams`]: the weights of a
/// row then sum to a finite number.
pub const MAX_WEIGHT: f64 = 1e6;

/// The error for a field, with a message saying what is wrong.
pub(crate) fn invalid(field: &'static str, message: impl Into<String>) -> Error {
    Error::InvalidConfig(InvalidParameter {
        name: field,
        message: message.into(),
    })
}

/// Checks that `v` lies in `[lo, hi]` (`unit` follows the interval in the
/// message, as in `" m"`); NaN is outside every range.
pub(crate) fn within(field: &'static str, v: f64, (lo, hi): (f64, f64), unit: &str) -> Result<()> {
    if v >= lo && v <= hi {
        Ok(())
    } else {
        Err(invalid(
            field,
            format!("{} is not in [{}, {}]{unit}", Number(v), Number(lo), Number(hi)),
        ))
    }
}

/// Checks that `v` lies in `(0, hi]`.
pub(crate) fn positive_up_to(field: &'static str, v: f64, hi: f64, unit: &str) -> Result<()> {
    if v > 0.0 && v <= hi {
        Ok(())
    } else {
        Err(invalid(
            field,
            format!("{} is not in (0, {}]{unit}", Number(v), Number(hi)),
        ))
    }
}

/// Checks that a count lies in `lo..=hi`.
pub(crate) fn count_within(field: &'static str, v: usize, lo: usize, hi: usize) -> Result<()> {
    if v < lo {
        Err(invalid(field, format!("{v} is below the least allowed, {lo}")))
    } else if v > hi {
        Err(invalid(field, format!("{v} is more than the most allowed, {hi}")))
    } else {
        Ok(())
    }
}

/// Checks a number of episodes, `(field, count, most)`, of up to
/// `(field, length, most)` actions each: both at least 1 and at most their
/// `most`, and at most [`MAX_ACTIONS`] simulated actions in all, naming the
/// count's field. `what` names the episodes in the message.
fn episodes(
    what: &str,
    (field, count, most): (&'static str, usize, usize),
    (length_field, length, most_length): (&'static str, usize, usize),
) -> Result<()> {
    count_within(field, count, 1, most)?;
    count_within(length_field, length, 1, most_length)?;
    if product_up_to(&[count, length], MAX_ACTIONS).is_none() {
        return Err(invalid(
            field,
            format!("{count} {what} of up to {length} actions plan more than {MAX_ACTIONS} simulated actions"),
        ));
    }
    Ok(())
}

/// The product of `factors`, or `None` when it is more than `most` (or
/// would overflow): a planned size checked without overflow.
pub(crate) fn product_up_to(factors: &[usize], most: usize) -> Option<usize> {
    factors
        .iter()
        .try_fold(1usize, |total, &f| total.checked_mul(f))
        .filter(|&total| total <= most)
}

// ---- from scene.rs
/// The scene distribution, as written in RON (metres): an object drawn
/// below and beside the resting hand, used by [`crate::scene::draw_scene`]
/// for the estimates' and the trials' scenes. Each range is `(low, high)`,
/// drawn from uniformly; the friction coefficient is drawn from
/// `[mu_min, mu_max]` of the gripper's parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SceneParams {
    /// Probability that an object is a circle, else a regular polygon at a
    /// uniform orientation; in [0, 1] (0.5).
    pub circle_probability: f64,
    /// Polygon side counts to choose from, uniformly; each 3 to
    /// [`MAX_POLYGON_SIDES`] (64), and at least one unless
    /// `circle_probability` is 1 (`[3, 4, 5, 6]`).
    pub polygon_sides: Vec<usize>,
    /// Range of the object's size, in metres: the diameter of a circle, the
    /// circumdiameter of a polygon; `0 < low <= high <= 1` (10 to 30 mm).
    pub size: (f64, f64),
    /// Range of the object centre's `x` relative to the hand's centreline,
    /// in metres, positive to the right; `-1 <= low <= high <= 1` (-40 to
    /// 40 mm).
    pub offset_x: (f64, f64),
    /// Range of the gap between the resting fingertips' line and the top of
    /// the object's circumscribed circle, in metres; `0 < low <= high <= 1`
    /// (2 to 30 mm). A scene in which the resting hand would touch the
    /// object is drawn again.
    pub gap_below_tips: (f64, f64),
    /// Radius of the polygons' rounded corners, in metres (1 mm; see
    /// [`Shape::Polygon`]): at a sharp corner the contact normal would
    /// jump, and the equilibrium solve stall. Non-negative and below the
    /// inradius of the smallest polygon that can be drawn,
    /// `size.0 / 2 cos(pi / n)` for the fewest sides `n` (below
    /// `size.0 / 2` when every object is a circle).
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
    /// Checks the probability, the side counts, the three ranges and the
    /// corner radius against the ranges in the fields' docs, naming the
    /// field at fault.
    pub fn check(self) -> Result<Self> {
        self.validate()?;
        Ok(self)
    }

    /// [`SceneParams::check`] without taking the parameters.
    pub(crate) fn validate(&self) -> Result<()> {
        within("circle_probability", self.circle_probability, (0.0, 1.0), "")?;
        let polygons = self.circle_probability < 1.0;
        if polygons && self.polygon_sides.is_empty() {
            return Err(invalid("polygon_sides", "give side counts of at least 3"));
        }
        if let Some(&n) = self
            .polygon_sides
            .iter()
            .find(|&&n| !(3..=MAX_POLYGON_SIDES).contains(&n))
        {
            return Err(invalid(
                "polygon_sides",
                format!("{n} sides; give side counts of at least 3 and at most {MAX_POLYGON_SIDES}"),
            ));
        }
        range("size", self.size, true)?;
        range("offset_x", self.offset_x, false)?;
        range("gap_below_tips", self.gap_below_tips, true)?;
        // A radius that does not fit in the smallest polygon's corners
        // would only fail later, when a scene's shape is built: the rounded
        // corners' centres lie on the polygon shrunk by the radius, whose
        // inradius must stay positive.
        let smallest = self.size.0 / 2.0;
        let fewest = self.polygon_sides.iter().copied().min().filter(|_| polygons);
        let (most, what) = match fewest {
            Some(n) => (
                smallest * (std::f64::consts::PI / n as f64).cos(),
                format!("the inradius of the smallest {n}-sided polygon"),
            ),
            None => (smallest, "half the smallest size".to_string()),
        };
        if !(self.corner_radius >= 0.0 && self.corner_radius < most) {
            return Err(invalid(
                "corner_radius",
                format!(
                    "{} must be non-negative and below {what}, {}",
                    Number(self.corner_radius),
                    Number(most)
                ),
            ));
        }
        Ok(())
    }
}

fn default_corner_radius() -> f64 {
    1e-3
}

/// Largest length, in metres, of the scenes' ranges and the position
/// grid's: the hand spans 0.3 m.
const MAX_RANGE: f64 = 1.0;

/// Checks a `(low, high)` range of lengths: `low <= high`, both in
/// `[-1, 1]` m, and `low` positive when `positive`.
fn range(field: &'static str, (lo, hi): (f64, f64), positive: bool) -> Result<()> {
    let inside = |v: f64| (-MAX_RANGE..=MAX_RANGE).contains(&v);
    if !(inside(lo) && inside(hi) && lo <= hi) || (positive && lo <= 0.0) {
        return Err(invalid(
            field,
            format!(
                "[{}, {}] is not a valid range{} inside [-{MAX_RANGE}, {MAX_RANGE}] m",
                Number(lo),
                Number(hi),
                if positive { " of positive values" } else { "" },
            ),
        ));
    }
    Ok(())
}

// ---- from actions.rs
/// Motion sizes and rewards, as written in RON (metres, degrees): the
/// actions of `gripper-model.md`, section 6, and the rewards of section 7.
/// Every motion stops early once a contact force exceeds `Fmax`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ActionParams {
    /// Length of each of the four straight motions (right, left, up, down)
    /// of the base, in metres; in [0.1 mm, 100 mm] (5 mm). It is also the
    /// side of the position grid's cells. A motion is simulated in
    /// increments of 0.25 mm ([`crate::sim::MAX_INCREMENT`]).
    pub step: f64,
    /// Largest travel of a trace action along `+-t2`, the distal link's
    /// direction, in metres; in [0.1 mm, 500 mm] (30 mm).
    pub max_trace: f64,
    /// Travel before a trace may stop on `theta2` returning to rest, in
    /// metres; positive and at most `max_trace` (2 mm). Without contact a
    /// trace stops after exactly this travel.
    pub min_trace: f64,
    /// How close `theta2` must come back to `phi2` for a trace to stop, in
    /// degrees; in (0, 180] (1 deg).
    pub rest_tolerance_deg: f64,
    /// Reward of every motion, in `[-1e6, 1e6]` ([`MAX_REWARD`]) as are the
    /// three others (-1).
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
    /// Checks the lengths, the tolerance and the rewards against the ranges
    /// in the fields' docs and that `min_trace <= max_trace`, naming the
    /// field at fault.
    pub fn check(self) -> Result<Self> {
        within("step", self.step, (1e-4, 0.1), " m")?;
        within("max_trace", self.max_trace, (1e-4, 0.5), " m")?;
        positive_up_to("min_trace", self.min_trace, 0.5, " m")?;
        positive_up_to("rest_tolerance_deg", self.rest_tolerance_deg, 180.0, " degrees")?;
        for (field, v) in [
            ("motion_reward", self.motion_reward),
            ("force_stop_reward", self.force_stop_reward),
            ("grasp_success_reward", self.grasp_success_reward),
            ("grasp_failure_reward", self.grasp_failure_reward),
        ] {
            within(field, v, (-MAX_REWARD, MAX_REWARD), "")?;
        }
        if self.min_trace > self.max_trace {
            return Err(invalid("min_trace", "must not exceed max_trace"));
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
#[serde(default, deny_unknown_fields)]
pub struct EstimationParams {
    /// Scenes simulated, one episode each; 1 to 1 000 000, and
    /// `scenes * episode_length` at most [`MAX_ACTIONS`] (2000).
    pub scenes: usize,
    /// Most actions per episode, the approach included; 1 to 1000 (20).
    pub episode_length: usize,
    /// Each episode first moves down a number of times drawn uniformly from
    /// `0..=approach_steps` (the object starts below), then explores; 0 to
    /// 1000 (10).
    pub approach_steps: usize,
    /// Probability of Grasp at a step without contact, in [0, 1] (0.06).
    pub grasp_probability_free: f64,
    /// Probability of Grasp at a step in contact, in [0, 1] (0.1).
    pub grasp_probability_contact: f64,
    /// Relative weights of right, left, up, down, trace-down, trace-up
    /// without contact: each in `[0, 1e6]` ([`MAX_WEIGHT`]) with a positive
    /// sum (`[0.5, 0.5, 0.2, 6, 0.3, 0.3]`, mostly down, toward the
    /// object).
    pub free_weights: [f64; 6],
    /// The same in contact (`[1, 1, 0.5, 3, 1, 1]`).
    pub contact_weights: [f64; 6],
    /// Additive smoothing `alpha` of the transition counts,
    /// `Q(a)_{s,s'} = (n_a(s, s') + alpha) / (sum n + alpha |S|)`; in
    /// (0, 1000] (0.5).
    pub alpha: f64,
    /// Rows `(action, state)` with fewer samples than this are flagged in
    /// the estimate; 0 (none flagged) to 1 000 000 000 (20).
    pub min_samples: usize,
    /// Seed of the scenes and of the data policy's streams, any `u64` (0);
    /// the trials' seed must differ from it.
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
    /// Checks the counts, the probabilities, the smoothing and the weights
    /// against the ranges in the fields' docs, naming the field at fault.
    pub fn check(self) -> Result<Self> {
        episodes(
            "scenes",
            ("scenes", self.scenes, 1_000_000),
            ("episode_length", self.episode_length, 1000),
        )?;
        count_within("approach_steps", self.approach_steps, 0, 1000)?;
        for (field, p) in [
            ("grasp_probability_free", self.grasp_probability_free),
            ("grasp_probability_contact", self.grasp_probability_contact),
        ] {
            within(field, p, (0.0, 1.0), "")?;
        }
        positive_up_to("alpha", self.alpha, 1000.0, "")?;
        count_within("min_samples", self.min_samples, 0, 1_000_000_000)?;
        for (field, w) in [
            ("free_weights", &self.free_weights),
            ("contact_weights", &self.contact_weights),
        ] {
            // Bounded weights have a finite sum, which the sampler needs.
            if w.iter().any(|w| !(*w >= 0.0 && *w <= MAX_WEIGHT)) || w.iter().sum::<f64>() <= 0.0 {
                return Err(invalid(
                    field,
                    format!(
                        "{} must each be in [0, {}] with a positive sum",
                        show_all(w),
                        Number(MAX_WEIGHT)
                    ),
                ));
            }
        }
        Ok(self)
    }
}

/// Numbers for a message, as `[a, b, c]` (see [`Number`]), the first
/// eight of a longer list followed by how many more there are.
fn show_all(values: &[f64]) -> String {
    const SHOWN: usize = 8;
    let mut shown: Vec<String> = values.iter().take(SHOWN).map(|&v| Number(v).to_string()).collect();
    if values.len() > SHOWN {
        shown.push(format!("... {} more", values.len() - SHOWN));
    }
    format!("[{}]", shown.join(", "))
}

// ---- from exploration.rs
/// Settings of the position model's exploring-start estimate
/// ([`crate::exploration`]), as written in RON, with its defaults in
/// parentheses.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExplorationParams {
    /// Samples wanted in every `(state, action)` row, 1 to 100 000 (20).
    /// With the position grid's cells and `walk_length` it sets the visits
    /// that a round may plan: `cells * min_samples * (walk_length + 1)` at
    /// most [`MAX_VISITS`] (10 080 by default).
    pub min_samples: usize,
    /// Random motions after an episode lands, each followed by another
    /// visit (a sample of every action), 0 to 1000 (1).
    pub walk_length: usize,
    /// Most rounds of episodes on the cells still short of samples, 1 to
    /// 1000 (6).
    pub max_rounds: usize,
    /// Attempts on a cell that no episode lands in before it counts as
    /// unreachable and leaves the model; 1 to 1000 (12).
    pub give_up_after: usize,
    /// Most motion steps of an approach: how far, in cells, from the target
    /// an episode may start; 1 to 1000 (16).
    pub max_approach: usize,
    /// Seed of the episodes' streams, of the start distribution's scenes and
    /// of the empirical observation model's readings, any `u64` (2, apart
    /// from the paper model's estimate's 0). The trials' seed must differ
    /// from it.
    pub seed: u64,
}

/// Most samples per row of the exploring-start estimate,
/// [`ExplorationParams::min_samples`].
pub(crate) const MOST_ROW_SAMPLES: usize = 100_000;

/// Most walk motions, rounds, attempts and approach steps of
/// [`ExplorationParams`].
pub(crate) const MOST_EXPLORATION_COUNT: usize = 1000;

/// Most visits (samples of every action from one configuration) that a
/// round of the exploring-start estimate may plan,
/// `cells * min_samples * (walk_length + 1)`: each visit simulates the
/// seven actions and is kept in memory until its round ends.
pub const MAX_VISITS: usize = 1_000_000;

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
    /// Checks the counts against the ranges in the fields' docs, naming
    /// the field at fault. The visits a round may plan depend on the
    /// position grid too: see [`ExplorationParams::check_visits`].
    pub fn check(self) -> Result<Self> {
        for (field, v, least, most) in [
            ("min_samples", self.min_samples, 1, MOST_ROW_SAMPLES),
            ("walk_length", self.walk_length, 0, MOST_EXPLORATION_COUNT),
            ("max_rounds", self.max_rounds, 1, MOST_EXPLORATION_COUNT),
            ("give_up_after", self.give_up_after, 1, MOST_EXPLORATION_COUNT),
            ("max_approach", self.max_approach, 1, MOST_EXPLORATION_COUNT),
        ] {
            count_within(field, v, least, most)?;
        }
        Ok(self)
    }

    /// Checks that a round on a grid of `cells` cells plans at most
    /// [`MAX_VISITS`] visits, `cells * min_samples * (walk_length + 1)`,
    /// naming `min_samples`.
    pub fn check_visits(&self, cells: usize) -> Result<()> {
        let visits = [cells, self.min_samples, self.walk_length.saturating_add(1)];
        if product_up_to(&visits, MAX_VISITS).is_none() {
            return Err(invalid(
                "min_samples",
                format!(
                    "{} samples per row in {cells} cells with walks of {} motions plan more than {MAX_VISITS} visits a round",
                    self.min_samples, self.walk_length
                ),
            ));
        }
        Ok(())
    }
}

// ---- from position_grid.rs
/// The position model's grid as written in RON (metres, in the hand frame
/// of [`crate::position_grid`]); its cells' side is the motion step,
/// [`ActionParams::step`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PositionGridParams {
    /// Range of the object centre's `x` relative to the hand's centreline,
    /// in metres, positive to the right: `-1 <= low < high <= 1` and a
    /// whole number of motion steps (-60 to 60 mm, 24 columns of 5 mm).
    /// The grid has at most [`MAX_CELLS`] cells over its columns, rows
    /// and size classes.
    pub x: (f64, f64),
    /// Range of the object centre's `y` relative to the resting-tip line,
    /// in metres, positive up: `-1 <= low < high <= 1` and a whole number
    /// of motion steps (-50 to 55 mm, 21 rows).
    pub y: (f64, f64),
    /// Diameters, in metres, that split the objects into size classes:
    /// ascending, each in (0, 1]; empty (the default) for one class.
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
        if !(cell > 0.0 && cell.is_finite()) {
            return Err(invalid("cell", format!("{} must be a positive length", Number(cell))));
        }
        let count = |field: &'static str, (lo, hi): (f64, f64)| -> Result<usize> {
            let inside = |v: f64| (-MAX_RANGE..=MAX_RANGE).contains(&v);
            if !(inside(lo) && inside(hi) && lo < hi) {
                return Err(invalid(
                    field,
                    format!(
                        "[{}, {}] is not a range inside [-{MAX_RANGE}, {MAX_RANGE}] m",
                        Number(lo),
                        Number(hi)
                    ),
                ));
            }
            let n = ((hi - lo) / cell).round();
            if !(n >= 1.0 && n <= MAX_CELLS as f64) || ((hi - lo) - n * cell).abs() > 1e-9 {
                return Err(invalid(
                    field,
                    format!(
                        "the range [{}, {}] must hold a whole number (1 to {MAX_CELLS}) of cells of the motion step {}",
                        Number(lo),
                        Number(hi),
                        Number(cell)
                    ),
                ));
            }
            // In 1..=MAX_CELLS, so the conversion is exact.
            Ok(n as usize)
        };
        let nx = count("x", self.x)?;
        let ny = count("y", self.y)?;
        if self.size_bounds.iter().any(|&d| !(d > 0.0 && d <= MAX_RANGE))
            || self.size_bounds.windows(2).any(|w| w[0] >= w[1])
        {
            return Err(invalid(
                "size_bounds",
                format!(
                    "{} must be diameters in (0, {MAX_RANGE}] m in ascending order",
                    show_all(&self.size_bounds)
                ),
            ));
        }
        let classes = self.size_bounds.len().saturating_add(1);
        if product_up_to(&[nx, ny, classes], MAX_CELLS).is_none() {
            return Err(invalid(
                "x, y and size_bounds",
                format!("{nx} x {ny} cells x {classes} size classes is more than {MAX_CELLS}"),
            ));
        }
        Ok((nx, ny))
    }
}

// ---- from sensors.rs
/// Error rates of the five binary contact pads of a finger, each reading
/// independent of the others and of the joint angles given the state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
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
                return Err(invalid(field, format!("{} is outside [0, 1)", Number(v))));
            }
        }
        Ok(self)
    }
}

// ---- from trials.rs
/// Settings of the closed-loop trials ([`crate::trials`]), as written in
/// RON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrialParams {
    /// Episodes (scenes) per controller, 1 to 1 000 000, and
    /// `episodes * max_steps` at most [`MAX_ACTIONS`] (300).
    pub episodes: usize,
    /// Most actions of an episode, Grasp included, before it is cut as a
    /// failure to grasp; 1 to 10 000 (40). It is also the horizon of each
    /// policy's evaluation in its own POMDP.
    pub max_steps: usize,
    /// Seed of the trial scenes and sensor noise, any `u64` (1); it must
    /// differ from both estimates' seeds, so the trials run on scenes the
    /// estimates never saw.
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
    /// Checks `episodes` and `max_steps` against the ranges in the fields'
    /// docs, naming the field at fault.
    pub fn check(self) -> Result<Self> {
        episodes(
            "episodes",
            ("episodes", self.episodes, 1_000_000),
            ("max_steps", self.max_steps, 10_000),
        )?;
        Ok(self)
    }
}

/// The grasp pipeline's offline solves, as written in RON (read by
/// [`crate::pipeline::PipelineOptions::from_config`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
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
                    message: tidy(&e.to_string()),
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
                message: tidy(&e.to_string()),
            })
        })?;
        if !(self.time_limit > 0.0 && self.time_limit <= 86_400.0) {
            return Err(Error::InvalidConfig(InvalidParameter {
                name: "time_limit",
                message: format!("{} s is not in (0, 86400]", Number(self.time_limit)),
            }));
        }
        Ok(())
    }
}
