//! Monte Carlo estimation of the position-aware grasp POMDP with exploring
//! starts: every cell of the position grid is sampled, not only those that
//! an approach from the start happens to reach.
//!
//! An episode aims at one cell. It draws an object of the cell's size class
//! from the scene distribution (shape, orientation, friction) and a point
//! of the cell. When the resting hand is clear of the object there, the
//! episode may start there; otherwise, and half of the time anyway, it
//! starts clear of the object along one of the four directions (the
//! nearest clear point below, above, left or right of the target, chosen
//! uniformly among those that exist) and moves toward the target in motion
//! steps, stopping early when a motion is stopped by `Fmax`. So every
//! configuration is one the hand can reach by its own motions.
//!
//! Where the episode lands it samples every action once, each from a copy
//! of the hand (a *visit*: one sample of every `(state, action)` row), and
//! it then walks on for `walk_length` random motions, taking each from the
//! copy already simulated and sampling every action again at each step.
//!
//! Rounds repeat the episodes on the cells whose rows hold fewer than
//! `min_samples` samples; a cell that no episode has landed in after
//! `give_up_after` attempts is unreachable (an object there would press
//! the hand past `Fmax`) and leaves the model.
//!
//! Each episode has its own seeded stream and the rounds merge their
//! episodes in a fixed order, so a seed gives the same estimate on any
//! number of threads.

use std::collections::BTreeMap;

use nalgebra::Point2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::actions::perform;
use crate::config::GripperConfig;
use crate::geometry::Shape;
use crate::hand::HandSim;
use crate::position_grid::{HandFrame, PositionGrid};
use crate::scene::{HandPose, SceneParams};
use crate::states::{ContactState, GraspAction};

pub use crate::config::sections::ExplorationParams;

/// A configuration seen in a cell: both fingers' true contact states and
/// joint angles, from which observation models are estimated.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Seen {
    /// The right finger's true contact state, by its number (1 to 14, see
    /// [`ContactState::number`]).
    pub right: u8,
    /// The left finger's true contact state, by its number, in its own
    /// mirrored convention.
    pub left: u8,
    /// `[theta1, theta2]` of the right and then the left finger, in
    /// radians, each in its own convention (flexion toward the centreline).
    pub theta: [f64; 4],
}

impl Seen {
    fn of(hand: &HandSim) -> Self {
        let (r, l) = (hand.right().equilibrium().theta, hand.left().equilibrium().theta);
        Self {
            right: hand.label().state.number() as u8,
            left: hand.left().label().state.number() as u8,
            theta: [r.0, r.1, l.0, l.1],
        }
    }

    /// The right finger's contact state (No Contact for an unknown
    /// number).
    pub fn right_state(&self) -> ContactState {
        ContactState::from_number(usize::from(self.right)).unwrap_or(ContactState::NoContact)
    }

    /// The left finger's contact state (No Contact for an unknown number).
    pub fn left_state(&self) -> ContactState {
        ContactState::from_number(usize::from(self.left)).unwrap_or(ContactState::NoContact)
    }
}

/// The counts of an exploring-start estimate over the cells of a grid,
/// made by [`explore`] and written as `estimate.ron` by `pomdp grasp run`.
/// Actions are indexed as in [`GraspAction::ALL`], cells as in
/// [`PositionGrid::index`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Exploration {
    /// The settings the estimate ran with.
    pub params: ExplorationParams,
    /// `[action][cell]`: the cells a motion led to, with counts (Grasp ends
    /// the episode and has none).
    pub transitions: Vec<Vec<BTreeMap<u32, u32>>>,
    /// `[action][cell]`: samples of the row (simulated actions from the
    /// cell that did not fail).
    pub samples: Vec<Vec<u32>>,
    /// `[action][cell]`: the rewards of the row's samples, summed.
    pub reward_sum: Vec<Vec<f64>>,
    /// `[cell]`: grasps from the cell that held.
    pub held: Vec<u32>,
    /// `[action][cell]`: motions that ended in the cell, and how many of
    /// them `Fmax` stopped.
    pub arrivals: Vec<Vec<[u32; 2]>>,
    /// `[cell]`: configurations seen there (visits and arrivals).
    pub seen: Vec<Vec<Seen>>,
    /// `[cell]`: episodes aimed at the cell, and how many landed in it.
    pub attempts: Vec<[u32; 2]>,
    /// Cells given up as unreachable.
    pub unreachable: Vec<u32>,
    /// Simulated actions, approaches included.
    pub simulated: u64,
    /// Simulated actions (or hands set up) whose simulation failed; a
    /// failure ends its episode or drops its sample.
    pub failures: u64,
    /// Rounds run.
    pub rounds: usize,
    /// How much a transition row depends on the motion that led to its
    /// cell (see [`MarkovCheck`]).
    pub markov: MarkovCheck,
    /// `(action, cell, via)` to the cells reached, for [`MarkovCheck`].
    #[serde(skip)]
    by_history: HistoryCounts,
}

/// A test of the Markov property against the last motion: each transition
/// row's samples are split by the motion that brought the hand to the cell,
/// and the total variation between each part (of at least
/// [`MARKOV_MIN_PART`] samples) and the whole row is averaged, weighted by
/// the part's samples. The same figure with the motions shuffled within
/// each row is what sampling alone gives; a Markov row leaves the two
/// alike.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MarkovCheck {
    /// The weighted mean total variation between the parts and their rows.
    pub history_tv: f64,
    /// The same with the parts' motions shuffled.
    pub shuffled_tv: f64,
    /// Samples in the parts compared.
    pub samples: u64,
}

/// Smallest part of a row, in samples, that the Markov check compares.
pub const MARKOV_MIN_PART: u32 = 5;

// Episode streams pack the round (16 bits), the cell (28) and the episode
// within its cell (20): the checked ranges of `max_rounds`, the grid's
// cells, and the episodes a cell may ask for in a round (at most
// `min_samples / 0.25`, or `give_up_after`) fit them.
const _STREAM_BITS: () = {
    use crate::config::sections::{MAX_CELLS, MOST_EXPLORATION_COUNT, MOST_ROW_SAMPLES};
    assert!(MOST_EXPLORATION_COUNT < 1 << 16 && MAX_CELLS < 1 << 28);
    assert!(4 * MOST_ROW_SAMPLES < 1 << 20 && MOST_EXPLORATION_COUNT < 1 << 20);
};

/// The start of an episode at its landing cell, without a motion before.
const DIRECT: u8 = u8::MAX;

impl Exploration {
    fn empty(params: ExplorationParams, cells: usize) -> Self {
        let na = GraspAction::ALL.len();
        Self {
            params,
            transitions: vec![vec![BTreeMap::new(); cells]; na],
            samples: vec![vec![0; cells]; na],
            reward_sum: vec![vec![0.0; cells]; na],
            held: vec![0; cells],
            arrivals: vec![vec![[0; 2]; cells]; na],
            seen: vec![Vec::new(); cells],
            attempts: vec![[0; 2]; cells],
            unreachable: Vec::new(),
            simulated: 0,
            failures: 0,
            rounds: 0,
            markov: MarkovCheck::default(),
            by_history: BTreeMap::new(),
        }
    }

    /// The fewest samples over a cell's rows.
    pub fn row_minimum(&self, cell: usize) -> u32 {
        self.samples.iter().map(|r| r[cell]).min().unwrap_or(0)
    }

    /// Whether any configuration was seen in the cell.
    pub fn reached(&self, cell: usize) -> bool {
        !self.seen[cell].is_empty()
    }

    /// `(action, cell)` rows of reached cells with fewer than `min_samples`.
    pub fn short_rows(&self) -> Vec<(usize, usize)> {
        let min = self.params.min_samples as u32;
        let mut out = Vec::new();
        for (a, row) in self.samples.iter().enumerate() {
            for (cell, &n) in row.iter().enumerate() {
                if self.reached(cell) && n < min {
                    out.push((a, cell));
                }
            }
        }
        out
    }

    fn merge(&mut self, episode: EpisodeRecord) {
        self.attempts[episode.target][0] += 1;
        self.attempts[episode.target][1] += u32::from(episode.landed);
        self.simulated += episode.simulated;
        self.failures += episode.failures;
        for (cell, seen) in episode.seen {
            self.seen[cell].push(seen);
        }
        for s in episode.samples {
            let (a, c) = (s.action, s.cell);
            self.samples[a][c] += 1;
            self.reward_sum[a][c] += s.reward;
            match s.next {
                Some(next) => {
                    *self.transitions[a][c].entry(next as u32).or_insert(0) += 1;
                    *self
                        .by_history
                        .entry((a as u8, c as u32, s.via))
                        .or_default()
                        .entry(next as u32)
                        .or_insert(0) += 1;
                    self.arrivals[a][next][0] += 1;
                    self.arrivals[a][next][1] += u32::from(s.stopped);
                }
                None => self.held[c] += u32::from(s.held),
            }
        }
    }
}

/// What one simulated action did.
struct Sample {
    cell: usize,
    action: usize,
    /// The motion that brought the hand to `cell` (its index in
    /// [`GraspAction::ALL`]), or [`DIRECT`] for a start there.
    via: u8,
    /// The cell after a motion.
    next: Option<usize>,
    stopped: bool,
    reward: f64,
    held: bool,
}

struct EpisodeRecord {
    target: usize,
    landed: bool,
    samples: Vec<Sample>,
    seen: Vec<(usize, Seen)>,
    simulated: u64,
    failures: u64,
}

/// An object drawn from the scene distribution, to be placed anywhere.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ObjectDraw {
    diameter: f64,
    /// `None` for a circle, else the polygon's sides and orientation.
    polygon: Option<(usize, f64)>,
    mu: f64,
}

impl ObjectDraw {
    fn sample(config: &GripperConfig, scenes: &SceneParams, sizes: (f64, f64), rng: &mut ChaCha8Rng) -> Self {
        let uniform = |rng: &mut ChaCha8Rng, (lo, hi): (f64, f64)| lo + (hi - lo) * rng.random::<f64>();
        let diameter = uniform(rng, sizes);
        let mu = uniform(rng, (config.params.mu_min, config.params.mu_max));
        let polygon =
            (rng.random::<f64>() >= scenes.circle_probability && !scenes.polygon_sides.is_empty()).then(|| {
                let sides = scenes.polygon_sides[rng.random_range(0..scenes.polygon_sides.len())];
                (sides, uniform(rng, (0.0, std::f64::consts::TAU)))
            });
        Self { diameter, polygon, mu }
    }

    fn at(&self, centre: (f64, f64), corner_radius: f64) -> Shape {
        match self.polygon {
            None => Shape::Circle {
                centre,
                radius: self.diameter / 2.0,
            },
            Some((sides, angle)) => Shape::regular_polygon(centre, self.diameter / 2.0, sides, angle, corner_radius),
        }
    }
}

/// Everything an episode needs.
struct Explorer<'a> {
    config: &'a GripperConfig,
    grid: &'a PositionGrid,
    frame: HandFrame,
    rest: HandPose,
    params: &'a ExplorationParams,
}

/// The motion that moves the object by `+direction` cells in the hand
/// frame (the hand moves the other way).
fn motion_toward(direction: (i32, i32)) -> GraspAction {
    match direction {
        (1, 0) => GraspAction::Left,
        (-1, 0) => GraspAction::Right,
        (0, 1) => GraspAction::Down,
        _ => GraspAction::Up,
    }
}

impl Explorer<'_> {
    fn clear_at(&self, object: &ObjectDraw, relative: (f64, f64)) -> bool {
        let shape = object.at(
            self.frame.absolute(Point2::origin(), relative),
            self.config.params.scenes.corner_radius,
        );
        self.rest.clearance(&shape) > 0.0
    }

    fn cell_of(&self, hand: &HandSim, centre: (f64, f64), object: &ObjectDraw) -> usize {
        self.grid
            .locate(self.frame.relative(hand.base(), centre), object.diameter)
    }

    fn episode(&self, target: usize, stream: u64) -> EpisodeRecord {
        let mut record = EpisodeRecord {
            target,
            landed: false,
            samples: Vec::new(),
            seen: Vec::new(),
            simulated: 0,
            failures: 0,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(self.params.seed ^ 0xe4_9105);
        rng.set_stream(stream);
        let cell = self.grid.cell(target);
        let scenes = &self.config.params.scenes;
        let sizes = self.grid.size_range(cell.size, scenes.size);
        let object = ObjectDraw::sample(self.config, scenes, sizes, &mut rng);
        let (x0, y0) = self.grid.corner(target);
        let h = self.grid.cell_size();
        let goal = (x0 + h * rng.random::<f64>(), y0 + h * rng.random::<f64>());
        // Starts: the goal itself when clear, and the nearest clear point in
        // each of the four directions.
        let mut starts: Vec<((i32, i32), usize)> = Vec::new();
        for direction in [(0, -1), (0, 1), (-1, 0), (1, 0)] {
            let found = (1..=self.params.max_approach).find(|&k| {
                let d = k as f64 * h;
                self.clear_at(
                    &object,
                    (goal.0 + d * f64::from(direction.0), goal.1 + d * f64::from(direction.1)),
                )
            });
            if let Some(k) = found {
                starts.push((direction, k));
            }
        }
        let direct = self.clear_at(&object, goal);
        let (direction, steps) = if direct && (starts.is_empty() || rng.random::<f64>() < 0.5) {
            ((0, 0), 0)
        } else if starts.is_empty() {
            return record;
        } else {
            starts[rng.random_range(0..starts.len())]
        };
        let d = steps as f64 * h;
        let start = (goal.0 + d * f64::from(direction.0), goal.1 + d * f64::from(direction.1));
        let centre = self.frame.absolute(Point2::origin(), start);
        let shape = object.at(centre, scenes.corner_radius);
        let Ok(mut hand) = HandSim::new(self.config, shape, object.mu, Point2::origin()) else {
            record.failures += 1;
            return record;
        };
        let actions = &self.config.params.actions;
        let approach = motion_toward((-direction.0, -direction.1));
        for _ in 0..steps {
            record.simulated += 1;
            match perform(&mut hand, approach, actions, centre) {
                Ok(o) if o.stopped_by_force => break,
                Ok(_) => {}
                Err(_) => {
                    record.failures += 1;
                    return record;
                }
            }
        }
        let mut here = self.cell_of(&hand, centre, &object);
        let mut via = if steps == 0 {
            DIRECT
        } else {
            GraspAction::ALL.iter().position(|&a| a == approach).unwrap_or(0) as u8
        };
        record.landed = here == target;
        for step in 0..=self.params.walk_length {
            record.seen.push((here, Seen::of(&hand)));
            let mut branches: Vec<Option<HandSim>> = Vec::with_capacity(GraspAction::ALL.len());
            for (a, &action) in GraspAction::ALL.iter().enumerate() {
                let mut copy = hand.clone();
                record.simulated += 1;
                match perform(&mut copy, action, actions, centre) {
                    Ok(o) => {
                        let next = o.grasp_success.is_none().then(|| self.cell_of(&copy, centre, &object));
                        if let Some(n) = next {
                            record.seen.push((n, Seen::of(&copy)));
                        }
                        record.samples.push(Sample {
                            cell: here,
                            action: a,
                            via,
                            next,
                            stopped: o.stopped_by_force,
                            reward: o.reward,
                            held: o.grasp_success == Some(true),
                        });
                        branches.push(next.map(|_| copy));
                    }
                    Err(_) => {
                        record.failures += 1;
                        branches.push(None);
                    }
                }
            }
            if step == self.params.walk_length {
                break;
            }
            // Walk on along one of the motions already simulated.
            let motions: Vec<usize> = (0..branches.len()).filter(|&a| branches[a].is_some()).collect();
            if motions.is_empty() {
                break;
            }
            let pick = motions[rng.random_range(0..motions.len())];
            let Some(next) = branches.swap_remove(pick) else {
                break;
            };
            hand = next;
            here = self.cell_of(&hand, centre, &object);
            via = pick as u8;
        }
        record
    }
}

/// Runs the exploring-start estimate over every cell of `grid`, in rounds of
/// parallel episodes, until every reached cell's rows hold
/// `params.min_samples` samples, every other cell is given up as
/// unreachable, or `params.max_rounds` have run; then runs the
/// [`MarkovCheck`]. A seed gives the same estimate on any number of
/// threads. `progress` is called with the episodes done and planned so far
/// (from any thread).
pub fn explore(
    config: &GripperConfig,
    grid: &PositionGrid,
    params: &ExplorationParams,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Exploration {
    let explorer = Explorer {
        config,
        grid,
        frame: HandFrame::of(config),
        rest: HandPose::new(
            config,
            Point2::origin(),
            (config.phi1, config.phi2),
            (config.phi1, config.phi2),
        ),
        params,
    };
    let cells = grid.len();
    let mut out = Exploration::empty(params.clone(), cells);
    let min = params.min_samples as u32;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let mut planned = 0;
    let mut given_up = vec![false; cells];
    for round in 0..params.max_rounds {
        let mut jobs: Vec<(usize, u64)> = Vec::new();
        for (cell, gave_up) in given_up.iter_mut().enumerate() {
            let [tried, landed] = out.attempts[cell];
            if *gave_up {
                continue;
            }
            if landed == 0 && tried as usize >= params.give_up_after {
                *gave_up = true;
                out.unreachable.push(cell as u32);
                continue;
            }
            let have = out.row_minimum(cell);
            if have >= min {
                continue;
            }
            // Aim more episodes at cells that episodes rarely land in.
            let rate = if tried == 0 {
                1.0
            } else {
                (f64::from(landed) / f64::from(tried)).max(0.25)
            };
            let wanted = (f64::from(min - have) / rate).ceil() as usize;
            let wanted = if landed == 0 {
                wanted.min(params.give_up_after)
            } else {
                wanted
            };
            // Round, cell and episode packed in one stream number: the
            // configuration's bounds keep each in its bits (`_STREAM_BITS`).
            for k in 0..wanted {
                jobs.push((cell, ((round as u64) << 48) | ((cell as u64) << 20) | k as u64));
            }
        }
        if jobs.is_empty() {
            break;
        }
        planned += jobs.len();
        let records: Vec<EpisodeRecord> = jobs
            .par_iter()
            .map(|&(cell, stream)| {
                let r = explorer.episode(cell, stream);
                progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1, planned);
                r
            })
            .collect();
        for r in records {
            out.merge(r);
        }
        out.rounds = round + 1;
    }
    out.markov = markov_check(&out.by_history, params.seed);
    out
}

fn total_variation(a: &BTreeMap<u32, f64>, b: &BTreeMap<u32, f64>) -> f64 {
    let keys: std::collections::BTreeSet<u32> = a.keys().chain(b.keys()).copied().collect();
    0.5 * keys
        .iter()
        .map(|k| (a.get(k).copied().unwrap_or(0.0) - b.get(k).copied().unwrap_or(0.0)).abs())
        .sum::<f64>()
}

fn normalised(counts: &BTreeMap<u32, u32>) -> BTreeMap<u32, f64> {
    let n: u32 = counts.values().sum();
    counts
        .iter()
        .map(|(&k, &v)| (k, f64::from(v) / f64::from(n.max(1))))
        .collect()
}

/// Next-cell counts, keyed by `(action, cell, via)`.
type HistoryCounts = BTreeMap<(u8, u32, u8), BTreeMap<u32, u32>>;

/// One row's parts: the motion that led to the cell, and its counts.
type RowParts<'a> = Vec<(u8, &'a BTreeMap<u32, u32>)>;

/// See [`MarkovCheck`].
fn markov_check(by_history: &HistoryCounts, seed: u64) -> MarkovCheck {
    use rand::seq::SliceRandom;
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x003a_7c0f);
    let mut rows: BTreeMap<(u8, u32), RowParts> = BTreeMap::new();
    for (&(a, c, via), counts) in by_history {
        rows.entry((a, c)).or_default().push((via, counts));
    }
    let (mut history, mut shuffled, mut weight) = (0.0, 0.0, 0u64);
    for parts in rows.values() {
        let mut whole: BTreeMap<u32, u32> = BTreeMap::new();
        let mut outcomes: Vec<u32> = Vec::new();
        let mut sizes = Vec::new();
        for (_, counts) in parts {
            for (&next, &k) in counts.iter() {
                *whole.entry(next).or_insert(0) += k;
                outcomes.extend(std::iter::repeat_n(next, k as usize));
            }
            sizes.push(counts.values().sum::<u32>());
        }
        if sizes.iter().filter(|&&n| n >= MARKOV_MIN_PART).count() < 2 {
            continue;
        }
        let whole = normalised(&whole);
        outcomes.shuffle(&mut rng);
        let mut offset = 0;
        for ((_, counts), &n) in parts.iter().zip(&sizes) {
            let part: Vec<u32> = outcomes[offset..offset + n as usize].to_vec();
            offset += n as usize;
            if n < MARKOV_MIN_PART {
                continue;
            }
            let mut random: BTreeMap<u32, u32> = BTreeMap::new();
            for next in part {
                *random.entry(next).or_insert(0) += 1;
            }
            history += f64::from(n) * total_variation(&normalised(counts), &whole);
            shuffled += f64::from(n) * total_variation(&normalised(&random), &whole);
            weight += u64::from(n);
        }
    }
    let w = (weight as f64).max(1.0);
    MarkovCheck {
        history_tv: history / w,
        shuffled_tv: shuffled / w,
        samples: weight,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::position_grid::PositionGridParams;

    fn small() -> (GripperConfig, PositionGrid, ExplorationParams) {
        let mut p = crate::GripperParams::default_params();
        p.palm_width = 0.190;
        let c = p.check().unwrap();
        let grid = PositionGrid::new(
            &PositionGridParams {
                x: (-0.010, 0.010),
                y: (-0.040, 0.030),
                size_bounds: Vec::new(),
            },
            c.params.actions.step,
        )
        .unwrap();
        let params = ExplorationParams {
            min_samples: 2,
            walk_length: 1,
            max_rounds: 3,
            give_up_after: 4,
            ..ExplorationParams::default()
        }
        .check()
        .unwrap();
        (c, grid, params)
    }

    #[test]
    fn every_reached_cell_gets_its_samples_and_free_motions_shift_one_cell() {
        let (c, grid, params) = small();
        let e = explore(&c, &grid, &params, &|_, _| {});
        assert!(e.short_rows().is_empty(), "{:?}", e.short_rows());
        // The cells between the fingers and below them are all reachable.
        assert!(e.unreachable.is_empty(), "{:?}", e.unreachable);
        // Far below the tips nothing touches: moving down lifts the object
        // one cell, and left moves it one cell right, every time.
        let down = GraspAction::ALL.iter().position(|&a| a == GraspAction::Down).unwrap();
        let left = GraspAction::ALL.iter().position(|&a| a == GraspAction::Left).unwrap();
        // The largest objects' top is at least 20 mm below the tips in the
        // second row from the bottom (the bottom row also holds every
        // position below the grid), 15 mm after the move.
        let low = grid.locate((0.0, -0.033), 0.02);
        assert_eq!(e.transitions[down][low].len(), 1);
        assert_eq!(
            e.transitions[down][low].keys().next().copied(),
            Some(grid.shifted(low, (0.0, -0.005)) as u32)
        );
        assert_eq!(
            e.transitions[left][low].keys().next().copied(),
            Some(grid.shifted(low, (-0.005, 0.0)) as u32)
        );
        // Every configuration far below the hand is without contact.
        assert!(e.seen[low].iter().all(|s| s.right == 14 && s.left == 14));
    }

    #[test]
    fn the_estimate_is_the_same_on_one_and_two_threads() {
        let (c, grid, params) = small();
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| explore(&c, &grid, &params, &|_, _| {}))
        };
        assert_eq!(run(1), run(2));
    }
}
