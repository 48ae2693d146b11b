//! The position-aware grasp POMDP, assembled from an exploring-start
//! estimate ([`crate::exploration`]).
//!
//! - **States**: the cells of the position grid that the estimate reached
//!   (where the object's centre lies relative to the hand, and its size
//!   class), and `done`, which Grasp leads to and never leaves (reward 0).
//!   A model value at `b0` is then the expected discounted return of one
//!   episode, the figure the trials measure.
//! - **Transitions**: `Q(a)_{s,s'} = (n_a(s, s') + alpha [s' = shift_a(s)])
//!   / (n_a(s) + alpha)`, the counts with a prior on the cell a free motion
//!   would lead to (the prior spreads nothing over cells the motion cannot
//!   reach).
//! - **Rewards**: the mean reward of the row's samples, or the nominal
//!   reward of the action where there are none.
//! - **Observations** `B(a)[s', o]`, `o = (right class, left class,
//!   stopped)`: `P(stopped | a, s')` from the motions that ended in `s'`
//!   (smoothed toward the cell's rate over all motions, never below
//!   [`STOP_FLOOR`]) times `P(classes | s')`, which comes from one of
//!   - `analytic`: `sum P^(l_R, l_L | s') P(c_R | l_R) P(c_L | l_L)`, the
//!     paper's `P(o | s)` of each finger's contact state, weighted by the
//!     contact states seen in the cell;
//!   - `empirical`: the classes of simulated noisy readings of the
//!     configurations seen in the cell, smoothed;
//!   - `mixed`: the mean of the two.
//! - **Start**: the distribution of the trial scenes' starting cells.

use serde::{Deserialize, Serialize};

use pomdp_core::{ModelParts, ObservationMatrix, Pomdp, SparseMatrix};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::actions::ActionParams;
use crate::config::GripperConfig;
use crate::error::{Error, Result};
use crate::exploration::Exploration;
use crate::finger_readings::{CLASSES, HandObservation, ReadingClasses};
use crate::position_grid::{HandFrame, PositionGrid};
use crate::scene::{SceneParams, draw_scene};
use crate::sensors::sample_observation;
use crate::states::GraspAction;
use pomdp_core::InvalidParameter;

/// Where the model's `P(classes | s')` comes from (`--observations` of
/// `pomdp grasp run`).
///
/// # Examples
///
/// ```
/// use pomdp_gripper::position_model::ObservationSource;
///
/// let source: ObservationSource = "empirical".parse()?;
/// assert_eq!(source, ObservationSource::Empirical);
/// assert_eq!(source.name(), "empirical");
/// assert!("measured".parse::<ObservationSource>().is_err());
/// # Ok::<(), pomdp_gripper::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ObservationSource {
    /// The paper's analytic `P(o | s)` of each finger's contact state,
    /// summed over the class and weighted by the contact states seen in the
    /// cell (the default).
    Analytic,
    /// The classes of simulated noisy readings of the configurations seen
    /// in the cell, smoothed toward uniform.
    Empirical,
    /// The mean of the analytic and the empirical distributions.
    Mixed,
}

impl ObservationSource {
    /// Every source, in the order of their names in errors.
    pub const ALL: [ObservationSource; 3] = [Self::Analytic, Self::Empirical, Self::Mixed];

    /// The source's name on the command line: `analytic`, `empirical` or
    /// `mixed`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Analytic => "analytic",
            Self::Empirical => "empirical",
            Self::Mixed => "mixed",
        }
    }

    /// The source of a name; an unknown name is an error naming the field
    /// `observations`.
    pub fn from_name(name: &str) -> Result<Self> {
        Self::ALL.into_iter().find(|s| s.name() == name).ok_or_else(|| {
            Error::InvalidConfig(InvalidParameter {
                name: "observations",
                message: format!("unknown observation model `{name}`; expected analytic, empirical or mixed"),
            })
        })
    }
}

impl std::str::FromStr for ObservationSource {
    type Err = Error;

    fn from_str(name: &str) -> Result<Self> {
        Self::from_name(name)
    }
}

/// Smallest `P(stopped | a, s')` and `P(not stopped | a, s')`: a stop the
/// estimate never saw in a cell is unlikely, not impossible.
pub const STOP_FLOOR: f64 = 1e-3;

/// Noisy readings drawn per configuration seen, for the empirical model.
const READINGS_PER_CONFIGURATION: usize = 4;

/// The prior weight of the free-motion cell in a transition row, and of the
/// pooled rates in the smoothed observation parts.
const ALPHA: f64 = 0.5;

/// The position POMDP and how its states map to the grid.
#[derive(Debug, Clone)]
pub struct PositionModel {
    /// The POMDP: the reached cells, then `done`; the seven actions of
    /// [`GraspAction::ALL`]; the [`HandObservation::COUNT`] observations.
    pub pomdp: Pomdp,
    /// The grid whose cells the states are.
    pub grid: PositionGrid,
    /// The grid cell of each state but the last (`done`).
    pub cells: Vec<usize>,
    /// The state of each grid cell, if the model has it.
    pub state_of_cell: Vec<Option<usize>>,
    /// The start distribution's mass on cells the model does not have
    /// (dropped and renormalised).
    pub start_mass_dropped: f64,
}

impl PositionModel {
    /// Index of the `done` state, the last one.
    pub fn done(&self) -> usize {
        self.cells.len()
    }
}

/// The nominal displacement `(dx, dy)` of the base by a motion in free
/// space, in metres: one motion step for the straight motions, the minimum
/// trace travel along `+-t2` at rest for the traces (a trace without
/// contact stops there), and none for Grasp.
///
/// # Examples
///
/// ```
/// use pomdp_gripper::{GraspAction, GripperConfig, position_model::free_motion};
///
/// let config = GripperConfig::default_config()?;
/// let actions = &config.params.actions;
/// assert_eq!(free_motion(GraspAction::Down, actions, &config), (0.0, -0.005));
/// // At rest the distal link points 70 degrees from the palm normal: a
/// // trace-down of 2 mm goes toward the centreline (-x) and down.
/// let (dx, dy) = free_motion(GraspAction::TraceDown, actions, &config);
/// assert!((dx + 0.002 * 70f64.to_radians().sin()).abs() < 1e-12);
/// assert!((dy + 0.002 * 70f64.to_radians().cos()).abs() < 1e-12);
/// # Ok::<(), pomdp_gripper::Error>(())
/// ```
pub fn free_motion(action: GraspAction, actions: &ActionParams, config: &GripperConfig) -> (f64, f64) {
    let d = actions.step;
    match action {
        GraspAction::Right => (d, 0.0),
        GraspAction::Left => (-d, 0.0),
        GraspAction::Up => (0.0, d),
        GraspAction::Down => (0.0, -d),
        GraspAction::TraceDown | GraspAction::TraceUp => {
            // Without contact a trace stops after its minimum travel.
            let t = crate::kinematics::t(config.phi1 + config.phi2);
            let sign = if action == GraspAction::TraceDown { 1.0 } else { -1.0 };
            (sign * actions.min_trace * t.x, sign * actions.min_trace * t.y)
        }
        GraspAction::Grasp => (0.0, 0.0),
    }
}

/// The starting cells of the scene distribution: a histogram over the grid
/// of `draws` scenes drawn with `seed`, with the hand at its start,
/// normalised to sum 1 (the pipeline draws [`START_DRAWS`] with the
/// exploration's seed). Each object is placed by its centre and its
/// circumdiameter.
///
/// [`START_DRAWS`]: crate::pipeline::START_DRAWS
pub fn start_distribution(
    config: &GripperConfig,
    grid: &PositionGrid,
    scenes: &SceneParams,
    seed: u64,
    draws: usize,
) -> Result<Vec<f64>> {
    let frame = HandFrame::of(config);
    let mut counts = vec![0.0; grid.len()];
    for i in 0..draws as u64 {
        let scene = draw_scene(config, scenes, seed, i)?;
        let (_, radius) = scene.shape.bounding_circle();
        let cell = grid.locate(frame.relative(nalgebra::Point2::origin(), scene.centre), 2.0 * radius);
        counts[cell] += 1.0;
    }
    let total: f64 = counts.iter().sum();
    if total > 0.0 {
        for c in &mut counts {
            *c /= total;
        }
    }
    Ok(counts)
}

/// `P(classes | cell)` over the `CLASSES x CLASSES` pairs (right-major).
fn class_distribution(
    config: &GripperConfig,
    exploration: &Exploration,
    readings: &ReadingClasses,
    source: ObservationSource,
    cell: usize,
) -> Vec<f64> {
    let n = CLASSES.len();
    let seen = &exploration.seen[cell];
    let mut analytic = vec![0.0; n * n];
    let mut empirical = vec![0.0; n * n];
    if seen.is_empty() {
        return vec![1.0 / (n * n) as f64; n * n];
    }
    let mut rng = ChaCha8Rng::seed_from_u64(exploration.params.seed ^ 0x0b5e_77ed);
    rng.set_stream(cell as u64);
    for s in seen {
        let (lr, ll) = (s.right_state(), s.left_state());
        let (pr, pl) = (
            &readings.likelihood[lr.number() - 1],
            &readings.likelihood[ll.number() - 1],
        );
        for r in 0..n {
            for l in 0..n {
                analytic[r * n + l] += pr[r] * pl[l];
            }
        }
        if source != ObservationSource::Analytic {
            for _ in 0..READINGS_PER_CONFIGURATION {
                let right = sample_observation(config, readings.suite, lr, (s.theta[0], s.theta[1]), &mut rng);
                let left = sample_observation(config, readings.suite, ll, (s.theta[2], s.theta[3]), &mut rng);
                empirical[readings.class(right) * n + readings.class(left)] += 1.0;
            }
        }
    }
    let total = seen.len() as f64;
    for p in &mut analytic {
        *p /= total;
    }
    let draws = total * READINGS_PER_CONFIGURATION as f64;
    for p in &mut empirical {
        *p = (*p + ALPHA / (n * n) as f64) / (draws + ALPHA);
    }
    match source {
        ObservationSource::Analytic => analytic,
        ObservationSource::Empirical => empirical,
        ObservationSource::Mixed => analytic.iter().zip(&empirical).map(|(a, e)| 0.5 * (a + e)).collect(),
    }
}

/// Builds the position POMDP described in the module's documentation from
/// an exploring-start estimate and one finger's reading classes; `start`
/// is a distribution over the grid's cells (as from
/// [`start_distribution`]). The start mass on cells the estimate never
/// reached is dropped and the rest renormalised
/// ([`PositionModel::start_mass_dropped`]).
///
/// Errors: an estimate or start of another grid's size, an estimate that
/// reached no cell or none of the starting cells.
pub fn build_position_model(
    config: &GripperConfig,
    grid: &PositionGrid,
    exploration: &Exploration,
    readings: &ReadingClasses,
    source: ObservationSource,
    start: &[f64],
) -> Result<PositionModel> {
    let invalid = |message: String| {
        Error::InvalidConfig(InvalidParameter {
            name: "position model",
            message,
        })
    };
    if exploration.seen.len() != grid.len() || start.len() != grid.len() {
        return Err(invalid(format!(
            "the estimate has {} cells and the start {}, the grid {}",
            exploration.seen.len(),
            start.len(),
            grid.len()
        )));
    }
    let actions = &config.params.actions;
    let cells: Vec<usize> = (0..grid.len()).filter(|&c| exploration.reached(c)).collect();
    if cells.is_empty() {
        return Err(invalid(format!(
            "the exploration reached no cell of the grid's {}: of its {} simulated actions {} failed; check the position section's offsets and the exploration's episodes",
            grid.len(),
            exploration.simulated,
            exploration.failures
        )));
    }
    let mut state_of_cell = vec![None; grid.len()];
    for (s, &c) in cells.iter().enumerate() {
        state_of_cell[c] = Some(s);
    }
    let done = cells.len();
    let ns = done + 1;
    let na = GraspAction::ALL.len();
    let mut transitions = Vec::with_capacity(na);
    let mut rewards = vec![vec![0.0; ns]; na];
    for (a, &action) in GraspAction::ALL.iter().enumerate() {
        let mut rows: Vec<Vec<(u32, f64)>> = Vec::with_capacity(ns);
        for (s, &c) in cells.iter().enumerate() {
            let n = exploration.samples[a][c];
            rewards[a][s] = if n > 0 {
                exploration.reward_sum[a][c] / f64::from(n)
            } else if action == GraspAction::Grasp {
                actions.grasp_failure_reward
            } else {
                actions.motion_reward
            };
            if action == GraspAction::Grasp {
                rows.push(vec![(done as u32, 1.0)]);
                continue;
            }
            let counts = &exploration.transitions[a][c];
            let total: f64 = counts.values().map(|&k| f64::from(k)).sum::<f64>() + ALPHA;
            let prior = state_of_cell[grid.shifted(c, free_motion(action, actions, config))].unwrap_or(s);
            let mut row: Vec<(u32, f64)> = counts
                .iter()
                .filter_map(|(&next, &k)| state_of_cell[next as usize].map(|t| (t as u32, f64::from(k) / total)))
                .collect();
            row.push((prior as u32, ALPHA / total));
            // Counts toward cells the model lacks cannot happen: every
            // arrival is a configuration seen, so its cell is reached.
            let sum: f64 = row.iter().map(|e| e.1).sum();
            for e in &mut row {
                e.1 /= sum;
            }
            merge_duplicates(&mut row);
            rows.push(row);
        }
        rows.push(vec![(done as u32, 1.0)]);
        transitions.push(SparseMatrix::from_rows(ns, rows)?);
    }
    // Observations.
    let no = HandObservation::COUNT;
    let classes: Vec<Vec<f64>> = cells
        .iter()
        .map(|&c| class_distribution(config, exploration, readings, source, c))
        .collect();
    let motions: Vec<usize> = (0..na).filter(|&a| GraspAction::ALL[a] != GraspAction::Grasp).collect();
    let mut observation_probs = Vec::with_capacity(na);
    for a in 0..na {
        let mut rows = vec![vec![0.0; no]; ns];
        for (s, &c) in cells.iter().enumerate() {
            let pooled = {
                let (arrived, stopped) = motions.iter().fold((0.0, 0.0), |(n, k), &m| {
                    let [x, y] = exploration.arrivals[m][c];
                    (n + f64::from(x), k + f64::from(y))
                });
                if arrived > 0.0 { stopped / arrived } else { 0.0 }
            };
            let [arrived, stopped] = exploration.arrivals[a][c];
            let p_stop = ((f64::from(stopped) + ALPHA * pooled) / (f64::from(arrived) + ALPHA))
                .clamp(STOP_FLOOR, 1.0 - STOP_FLOOR);
            for (pair, &p) in classes[s].iter().enumerate() {
                let (r, l) = (pair / CLASSES.len(), pair % CLASSES.len());
                for stopped in [false, true] {
                    let o = HandObservation {
                        right: r,
                        left: l,
                        stopped,
                    }
                    .index();
                    rows[s][o] = p * if stopped { p_stop } else { 1.0 - p_stop };
                }
            }
        }
        rows[done][0] = 1.0;
        observation_probs.push(ObservationMatrix::from_rows(&rows)?);
    }
    let mut start_model: Vec<f64> = cells.iter().map(|&c| start[c]).collect();
    let kept: f64 = start_model.iter().sum();
    if kept <= 0.0 {
        return Err(invalid(
            "no starting cell of the scenes was reached by the estimate".into(),
        ));
    }
    for p in &mut start_model {
        *p /= kept;
    }
    start_model.push(0.0);
    let mut states: Vec<String> = cells.iter().map(|&c| grid.name(c)).collect();
    states.push("done".into());
    let pomdp = Pomdp::new(ModelParts {
        states,
        actions: GraspAction::ALL.iter().map(|a| a.name().to_string()).collect(),
        observations: (0..no).map(|o| HandObservation::from_index(o).name()).collect(),
        discount: config.params.discount,
        start: start_model,
        transitions,
        observation_probs,
        rewards,
    })?;
    Ok(PositionModel {
        pomdp,
        grid: grid.clone(),
        cells,
        state_of_cell,
        start_mass_dropped: 1.0 - kept.min(1.0),
    })
}

/// Sums entries of a row that share a column (sorted by column).
fn merge_duplicates(row: &mut Vec<(u32, f64)>) {
    row.sort_by_key(|e| e.0);
    let mut out: Vec<(u32, f64)> = Vec::with_capacity(row.len());
    for &(c, p) in row.iter() {
        match out.last_mut() {
            Some(last) if last.0 == c => last.1 += p,
            _ => out.push((c, p)),
        }
    }
    *row = out;
}
