//! RockSample[n, k] (Smith, Simmons, "Heuristic search value iteration for
//! POMDPs", UAI 2004), in the form the established solvers benchmark.
//!
//! A rover on an `n x n` grid (`x` = 0..n-1 west to east, `y` = 0..n-1 south
//! to north) starts at `(0, floor(n/2))` among `k` rocks, each good with
//! probability 1/2, independently. Actions, in this order: north, east,
//! south, west, `check-i` for each rock, sample.
//!
//! - Moving east off the grid gives +10 and ends in an absorbing terminal
//!   state; moving off any other edge, or sampling where there is no rock,
//!   gives -100 and ends there too (or, with
//!   [`RockSampleParams::illegal_actions_stay`], leaves the state as it
//!   was).
//! - Sampling a rock gives +10 if it is good and -10 if it is bad, and the
//!   rock becomes bad.
//! - `check-i` reads rock `i` correctly with probability `(1 + eta) / 2`,
//!   `d` the Euclidean distance to it, with the efficiency `eta = 2^(-d /
//!   d0)` for a half-efficiency distance `d0` (the form of Smith and
//!   Simmons's paper) or `eta = e^-d` (the case `d0 = ln 2`). Each standard
//!   instance has its own sensor ([`standard_sensor`]), as the authors'
//!   generators write them (zmdp, `gen_RockSample_N_K`): `e^-d` for
//!   `[4,4]`, `d0 = 4` for `[5,5]`, `d0 = 20` for `[5,7]` and `[7,8]`;
//!   and `d0 = 20` for `[11,11]`, as in the DESPOT authors' C++ code.
//!   Other sizes get `e^-d`. [`RockSampleParams::half_efficiency_distance`]
//!   and [`RockSampleParams::exponential_sensor`] choose another. Its
//!   "bad" reading and every other action's observation are one symbol,
//!   `none`, so that there are two observations in all (`none`, `good`),
//!   as in the standard files.
//! - Discount 0.95.
//!
//! Sizes: `|S| = n^2 2^k + 1` (257, 801, 3201 and 12545 for `[4,4]`, `[5,5]`,
//! `[5,7]` and `[7,8]`), `|A| = k + 5`, `|O| = 2`. Every transition is
//! deterministic, so `Q(a)` has one entry per row.
//!
//! ```
//! use pomdp_classic::rocksample::RockSampleParams;
//!
//! let model = RockSampleParams::new(7, 8).build()?;
//! assert_eq!((model.num_states(), model.num_actions(), model.num_observations()), (12545, 13, 2));
//! # Ok::<(), pomdp_classic::Error>(())
//! ```

use pomdp_core::{ModelParts, ObservationMatrix, Pomdp, SparseMatrix};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use pomdp_core::{Check, checked};

use crate::{Error, check_discount};
use pomdp_core::InvalidParameter;

pub mod knowledge;
pub use knowledge::{RockSampleKnowledge, RockSampleSummary};

/// A grid cell `(x, y)`.
type Cell = (usize, usize);

/// The standard rock layouts, `(n, k, [(x, y)])`.
const STANDARD_LAYOUTS: [(usize, usize, &[Cell]); 5] = [
    (4, 4, &[(3, 1), (2, 1), (1, 3), (1, 0)]),
    (5, 5, &[(2, 4), (0, 4), (3, 3), (2, 2), (4, 1)]),
    (5, 7, &[(1, 0), (2, 1), (1, 2), (2, 2), (4, 2), (0, 3), (3, 4)]),
    (7, 8, &[(2, 0), (0, 1), (3, 1), (6, 3), (2, 4), (3, 4), (5, 5), (1, 6)]),
    // The layout of the online-planning literature's RockSample[11,11]
    // (Somani et al., NIPS 2013; Silver & Veness, NIPS 2010).
    (
        11,
        11,
        &[
            (0, 3),
            (0, 7),
            (1, 8),
            (2, 4),
            (3, 3),
            (3, 8),
            (4, 3),
            (5, 8),
            (6, 1),
            (9, 3),
            (9, 9),
        ],
    ),
];

/// The sensor of the `check-i` actions: a rock at distance `d` reads
/// right with probability `(1 + eta(d)) / 2`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sensor {
    /// `eta = e^-d`, RockSample[4,4]'s.
    Exponential,
    /// `eta = 2^(-d / d0)` with this half-efficiency distance `d0`.
    HalfEfficiency(f64),
}

impl Sensor {
    /// The efficiency `eta` at distance `d`.
    pub fn efficiency(self, d: f64) -> f64 {
        match self {
            Self::Exponential => (-d).exp(),
            Self::HalfEfficiency(d0) => (-d / d0).exp2(),
        }
    }
}

/// The sensor of the standard instance RockSample[n, k], or `None` for a
/// size without one. `[4,4]`, `[5,5]`, `[5,7]` and `[7,8]` are those of the
/// RockSample authors' public generators (zmdp, `gen_RockSample_N_K`), the
/// files the offline solvers' papers benchmark: `e^-d`, `d0 = 4`, `d0 = 20`
/// and `d0 = 20`. `[11,11]` is the online-planning literature's (Silver &
/// Veness 2010; Somani et al. 2013), with the DESPOT authors' C++ code's
/// `d0 = 20`.
///
/// # Examples
///
/// ```
/// use pomdp_classic::rocksample::{Sensor, standard_sensor};
///
/// assert_eq!(standard_sensor(7, 8), Some(Sensor::HalfEfficiency(20.0)));
/// assert_eq!(standard_sensor(4, 4), Some(Sensor::Exponential));
/// assert_eq!(standard_sensor(6, 3), None);
/// ```
pub fn standard_sensor(n: usize, k: usize) -> Option<Sensor> {
    match (n, k) {
        (4, 4) => Some(Sensor::Exponential),
        (5, 5) => Some(Sensor::HalfEfficiency(4.0)),
        (5, 7) | (7, 8) | (11, 11) => Some(Sensor::HalfEfficiency(20.0)),
        _ => None,
    }
}

/// The most states a RockSample model may have, the terminal state
/// included: RockSample[16,16] exactly (`16^2 2^16 + 1`). The state index
/// is 32-bit throughout, and the model takes about 1 KB a state.
pub const MAX_STATES: usize = (1 << 24) + 1;

/// Parameters of RockSample.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
pub struct RockSampleParams {
    /// Side of the square grid, in cells: 1 to 64.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = RockSampleParams::default().n))]
    pub n: usize,
    /// Number of rocks: at most 16 and at most `n^2`. `n^2 2^k + 1` states
    /// may be at most [`MAX_STATES`], RockSample[16,16]'s. The model
    /// takes about 1 KB a state (RockSample[15,15], 7.4 million states,
    /// about 8 GB), HSVI about as much again.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = RockSampleParams::default().k))]
    pub k: usize,
    /// Seed of the rock layout for sizes without a standard one; ignored for
    /// the standard sizes.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = RockSampleParams::default().seed))]
    pub seed: u64,
    /// Discount, in (0, 1].
    #[cfg_attr(feature = "cli", arg(long, default_value_t = RockSampleParams::default().discount))]
    pub discount: f64,
    /// The sensor's half-efficiency distance `d0`: a check at distance `d`
    /// is right with probability `(1 + 2^(-d / d0)) / 2`. Must be positive
    /// and finite. `None` (with `exponential_sensor` false) is the standard
    /// instance's sensor ([`standard_sensor`]: `e^-d` for [4,4], `d0` = 4
    /// for [5,5], 20 for [5,7], [7,8] and [11,11]), and `e^-d` for other
    /// sizes.
    #[cfg_attr(
        feature = "cli",
        arg(long = "half-efficiency", conflicts_with = "exponential_sensor")
    )]
    pub half_efficiency_distance: Option<f64>,
    /// The sensor `(1 + e^-d) / 2` (RockSample[4,4]'s) whatever the size,
    /// instead of the standard instance's.
    #[cfg_attr(feature = "cli", arg(long))]
    pub exponential_sensor: bool,
    /// When true, a move off the north, south or west edge, or a sample
    /// where there is no rock, costs -100 and leaves the rover where it
    /// was, as in the DESPOT authors' C++ RockSample (Somani et al., NIPS
    /// 2013), instead of ending the episode as in the zmdp encoding. The
    /// optimal policies of both avoid such actions.
    #[cfg_attr(feature = "cli", arg(long))]
    pub illegal_actions_stay: bool,
}

impl Default for RockSampleParams {
    fn default() -> Self {
        Self {
            n: 4,
            k: 4,
            seed: 0,
            discount: 0.95,
            half_efficiency_distance: None,
            exponential_sensor: false,
            illegal_actions_stay: false,
        }
    }
}

const NORTH: usize = 0;
const EAST: usize = 1;
const SOUTH: usize = 2;
const WEST: usize = 3;

impl RockSampleParams {
    /// RockSample[n, k] with the other parameters at their defaults: the
    /// standard instance (its rock layout and its sensor,
    /// [`standard_sensor`]) for `[4,4]`, `[5,5]`, `[5,7]`, `[7,8]` and
    /// `[11,11]`; for other sizes a layout drawn with seed 0 and the sensor
    /// `e^-d`.
    pub fn new(n: usize, k: usize) -> Self {
        Self {
            n,
            k,
            ..Self::default()
        }
    }

    /// Checks the parameters and builds the model: `check()?.build()`.
    pub fn build(&self) -> Result<Pomdp, Error> {
        self.clone().check()?.build()
    }

    fn validate(&self) -> Result<(), Error> {
        let bad =
            |name: &'static str, message: String| Err(Error::InvalidParameter(InvalidParameter { name, message }));
        if self.n == 0 || self.n > 64 {
            return bad("n", format!("{} is outside 1..=64", self.n));
        }
        if self.k > 16 {
            return bad(
                "k",
                format!("{} rocks make 2^{} rock states; at most 16", self.k, self.k),
            );
        }
        if let Some(d0) = self.half_efficiency_distance
            && !(d0.is_finite() && d0 > 0.0)
        {
            return bad("half_efficiency_distance", format!("{d0} is not a positive distance"));
        }
        if self.half_efficiency_distance.is_some() && self.exponential_sensor {
            return bad(
                "exponential_sensor",
                "a sensor is either exponential or has a half-efficiency distance, not both".into(),
            );
        }
        if self.k > self.n * self.n {
            return bad("k", format!("{} rocks do not fit on {} cells", self.k, self.n * self.n));
        }
        let states = ((self.n * self.n) << self.k) + 1;
        if states > MAX_STATES {
            return bad(
                "n",
                format!(
                    "{} cells and {} rocks make {states} states, more than the {MAX_STATES} allowed",
                    self.n * self.n,
                    self.k
                ),
            );
        }
        Ok(())
    }
}

checked! {
    /// Checked [`RockSampleParams`], ready to build.
    #[derive(Debug, Clone, PartialEq)]
    pub struct RockSample(RockSampleParams);
}

impl Check for RockSampleParams {
    type Checked = RockSample;
    type Error = Error;

    fn check(self) -> Result<RockSample, Error> {
        self.validate()?;
        check_discount(self.discount)?;
        Ok(RockSample::from_checked(self))
    }
}

impl RockSample {
    /// The rock positions `(x, y)`, rock `i` at index `i`: the standard
    /// layout for `[4,4]`, `[5,5]`, `[5,7]`, `[7,8]` and `[11,11]`, else `k` distinct cells
    /// drawn with `seed`.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_classic::rocksample::RockSampleParams;
    /// use pomdp_core::Check;
    ///
    /// let standard = RockSampleParams::new(4, 4).check()?;
    /// assert_eq!(standard.layout(), [(3, 1), (2, 1), (1, 3), (1, 0)]);
    ///
    /// let drawn = RockSampleParams { seed: 5, ..RockSampleParams::new(3, 4) }.check()?;
    /// let rocks = drawn.layout();
    /// assert_eq!(rocks, drawn.layout()); // the same seed, the same layout
    /// assert!(rocks.iter().all(|&(x, y)| x < 3 && y < 3));
    /// assert!((1..rocks.len()).all(|i| !rocks[..i].contains(&rocks[i])));
    /// # Ok::<(), pomdp_classic::Error>(())
    /// ```
    pub fn layout(&self) -> Vec<(usize, usize)> {
        if let Some((_, _, rocks)) = STANDARD_LAYOUTS.iter().find(|(n, k, _)| *n == self.n && *k == self.k) {
            return rocks.to_vec();
        }
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let mut rocks: Vec<(usize, usize)> = Vec::with_capacity(self.k);
        while rocks.len() < self.k {
            let cell = (rng.random_range(0..self.n), rng.random_range(0..self.n));
            if !rocks.contains(&cell) {
                rocks.push(cell);
            }
        }
        rocks
    }

    /// The sensor: the half-efficiency distance if one is given, `e^-d`
    /// if asked, else the standard instance's ([`standard_sensor`]), else
    /// `e^-d`.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_classic::rocksample::{RockSampleParams, Sensor};
    /// use pomdp_core::Check;
    ///
    /// assert_eq!(RockSampleParams::new(7, 8).check()?.sensor(), Sensor::HalfEfficiency(20.0));
    /// let exponential = RockSampleParams { exponential_sensor: true, ..RockSampleParams::new(7, 8) };
    /// assert_eq!(exponential.check()?.sensor(), Sensor::Exponential);
    /// # Ok::<(), pomdp_classic::Error>(())
    /// ```
    pub fn sensor(&self) -> Sensor {
        match (self.half_efficiency_distance, self.exponential_sensor) {
            (Some(d0), _) => Sensor::HalfEfficiency(d0),
            (None, true) => Sensor::Exponential,
            (None, false) => standard_sensor(self.n, self.k).unwrap_or(Sensor::Exponential),
        }
    }

    /// The probability that checking the rock at `rock` from `cell` reads
    /// it right: `(1 + eta) / 2` for the [`RockSample::sensor`]'s `eta`.
    fn check_accuracy(&self, cell: Cell, rock: Cell) -> f64 {
        let d = ((cell.0 as f64 - rock.0 as f64).powi(2) + (cell.1 as f64 - rock.1 as f64).powi(2)).sqrt();
        0.5 * (1.0 + self.sensor().efficiency(d))
    }

    /// An estimate of the memory [`RockSample::build`] takes at its peak, in
    /// bytes, for a caller that refuses a model too large before it is
    /// built: per state, the transitions (`|A|` entries of 12 bytes and an
    /// offset of 4), the `k + 1` distinct dense observation matrices (16
    /// bytes), the rewards and their two working copies (24 bytes an
    /// action), and the state's name with its index entry (about 150
    /// bytes). Measured peaks: 259 MB for RockSample[11,11] (the estimate
    /// 243 MB), 9.24 GB for RockSample[15,15] (8.89 GB).
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_classic::rocksample::RockSampleParams;
    /// use pomdp_core::Check;
    ///
    /// let rs1515 = RockSampleParams::new(15, 15).check()?;
    /// let gb = rs1515.estimated_bytes() as f64 / 1e9;
    /// assert!((8.0..10.0).contains(&gb), "{gb}");
    /// # Ok::<(), pomdp_classic::Error>(())
    /// ```
    pub fn estimated_bytes(&self) -> u64 {
        let states = (((self.n * self.n) << self.k) + 1) as u64;
        let (actions, tables) = ((self.k + 5) as u64, (self.k + 1) as u64);
        states * (actions * 16 + tables * 16 + actions * 24 + 150)
    }

    /// The same problem as a simulator ([`RockSampleSim`]), with the
    /// state indices, actions and observations of [`RockSample::build`]'s
    /// model but no tables over the states: what online planners step
    /// through millions of times.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_classic::rocksample::RockSampleParams;
    /// use pomdp_core::{Check, GenerativePomdp};
    /// use pomdp_core::seeded::stream;
    ///
    /// let problem = RockSampleParams::new(4, 4).check()?;
    /// let (model, sim) = (problem.build()?, problem.simulator());
    /// // Sampling rock 0 at (3, 1) while it is good, in both forms.
    /// let on_good = model.state_index("x3y1-GBBB")?;
    /// let sample = model.action_index("sample")?;
    /// let step = sim.step(&on_good, sample, &mut stream(0, 0, 0));
    /// assert_eq!((step.reward, step.next_state), (10.0, model.state_index("x3y1-BBBB")?));
    /// # Ok::<(), pomdp_classic::Error>(())
    /// ```
    pub fn simulator(&self) -> RockSampleSim {
        let (n, k) = (self.n, self.k);
        let rocks = self.layout();
        let cells = n * n;
        let mut moves = vec![None; cells * 4];
        let mut rock_at = vec![None; cells];
        let mut accuracy = vec![0.0; cells * k];
        for x in 0..n {
            for y in 0..n {
                let cell = x * n + y;
                let to = [
                    (y + 1 < n).then(|| x * n + y + 1),
                    (x + 1 < n).then(|| (x + 1) * n + y),
                    y.checked_sub(1).map(|y| x * n + y),
                    x.checked_sub(1).map(|x| x * n + y),
                ];
                moves[cell * 4..cell * 4 + 4].copy_from_slice(&to);
                rock_at[cell] = rocks.iter().position(|&r| r == (x, y));
                for (i, &rock) in rocks.iter().enumerate() {
                    accuracy[cell * k + i] = self.check_accuracy((x, y), rock);
                }
            }
        }
        RockSampleSim {
            k,
            start_cell: n / 2,
            terminal: cells << k,
            discount: self.discount,
            illegal_actions_stay: self.illegal_actions_stay,
            moves,
            rock_at,
            accuracy,
        }
    }

    /// Builds the model. State `(x, y, rocks)` is named `x{x}y{y}-{rocks}`,
    /// `rocks` one letter per rock, `G` (good) or `B` (bad), rock 0 first,
    /// and has index `(x n + y) 2^k + mask`, bit `i` of `mask` set when rock
    /// `i` is good; the terminal state, `terminal`, comes last. Actions are
    /// named `north`, `east`, `south`, `west`, `check-0` ... `check-{k-1}`,
    /// `sample`; observations `none` and `good`. The terminal state is
    /// marked ([`Pomdp::is_terminal`]).
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_classic::rocksample::RockSampleParams;
    ///
    /// let model = RockSampleParams::new(4, 4).build()?;
    /// // Rock 0 lies at (3, 1): sampling it while good pays 10 and spoils it.
    /// let on_good = model.state_index("x3y1-GBBB")?;
    /// let sample = model.action_index("sample")?;
    /// assert_eq!(model.reward(on_good, sample), 10.0);
    /// let after = model.transition(sample).row(on_good).0[0] as usize;
    /// assert_eq!(model.states().name(after), "x3y1-BBBB");
    /// # Ok::<(), pomdp_classic::Error>(())
    /// ```
    pub fn build(&self) -> Result<Pomdp, Error> {
        let rocks = self.layout();
        let (n, k) = (self.n, self.k);
        let masks = 1usize << k;
        let terminal = n * n * masks;
        let ns = terminal + 1;
        let na = k + 5;
        let sample = k + 4;
        let index = |x: usize, y: usize, mask: usize| (x * n + y) * masks + mask;
        let rock_at = |x: usize, y: usize| rocks.iter().position(|&r| r == (x, y));
        // One successor and one reward per (state, action).
        let mut next = vec![vec![terminal; ns]; na];
        let mut rewards = vec![vec![0.0; ns]; na];
        for x in 0..n {
            for y in 0..n {
                for mask in 0..masks {
                    let s = index(x, y, mask);
                    let moves = [
                        (NORTH, (y + 1 < n).then(|| (x, y + 1))),
                        (EAST, (x + 1 < n).then(|| (x + 1, y))),
                        (SOUTH, y.checked_sub(1).map(|y| (x, y))),
                        (WEST, x.checked_sub(1).map(|x| (x, y))),
                    ];
                    let illegal = if self.illegal_actions_stay { s } else { terminal };
                    for (a, to) in moves {
                        match to {
                            Some((x2, y2)) => next[a][s] = index(x2, y2, mask),
                            None if a == EAST => rewards[a][s] = 10.0,
                            None => (next[a][s], rewards[a][s]) = (illegal, -100.0),
                        }
                    }
                    for i in 0..k {
                        next[4 + i][s] = s;
                    }
                    match rock_at(x, y) {
                        Some(i) => {
                            let good = mask >> i & 1 == 1;
                            rewards[sample][s] = if good { 10.0 } else { -10.0 };
                            next[sample][s] = index(x, y, mask & !(1 << i));
                        }
                        None => (next[sample][s], rewards[sample][s]) = (illegal, -100.0),
                    }
                }
            }
        }
        let transitions = next
            .iter()
            .map(|to| SparseMatrix::from_rows(ns, to.iter().map(|&s2| vec![(s2 as u32, 1.0)])))
            .collect::<Result<Vec<_>, _>>()?;
        // Observations after the action, in the end state: `none` = 0,
        // `good` = 1.
        let nothing = ObservationMatrix::from_fn(ns, 2, |_, o| if o == 0 { 1.0 } else { 0.0 });
        let mut observation_probs = vec![nothing; 4];
        for (i, &(rx, ry)) in rocks.iter().enumerate() {
            observation_probs.push(ObservationMatrix::from_fn(ns, 2, |s, o| {
                if s == terminal {
                    return if o == 0 { 1.0 } else { 0.0 };
                }
                let (cell, mask) = (s / masks, s % masks);
                let correct = self.check_accuracy((cell / n, cell % n), (rx, ry));
                let good = mask >> i & 1 == 1;
                let p_good = if good { correct } else { 1.0 - correct };
                if o == 1 { p_good } else { 1.0 - p_good }
            }));
        }
        observation_probs.push(ObservationMatrix::from_fn(ns, 2, |_, o| if o == 0 { 1.0 } else { 0.0 }));
        let (sx, sy) = (0, n / 2);
        let mut start = vec![0.0; ns];
        for mask in 0..masks {
            start[index(sx, sy, mask)] = 1.0 / masks as f64;
        }
        let mut states: Vec<String> = Vec::with_capacity(ns);
        for x in 0..n {
            for y in 0..n {
                for mask in 0..masks {
                    let rocks: String = (0..k).map(|i| if mask >> i & 1 == 1 { 'G' } else { 'B' }).collect();
                    states.push(format!("x{x}y{y}-{rocks}"));
                }
            }
        }
        states.push("terminal".into());
        let mut actions: Vec<String> = ["north", "east", "south", "west"].map(String::from).to_vec();
        actions.extend((0..k).map(|i| format!("check-{i}")));
        actions.push("sample".into());
        let model = Pomdp::new(ModelParts {
            states,
            actions,
            observations: vec!["none".into(), "good".into()],
            discount: self.discount,
            start,
            transitions,
            observation_probs,
            rewards,
        })?;
        // Marked, so that simulated episodes end when the rover leaves.
        Ok(model.with_terminal_states(&[terminal])?)
    }
}

/// RockSample as a simulator ([`RockSample::simulator`]): states are the
/// explicit model's indices, `(x n + y) 2^k + mask` and the terminal state
/// `n^2 2^k`, and a step decodes them with a few small tables (moves, rock
/// cells, check accuracies) instead of reading `|S| x |A|` tables.
#[derive(Debug, Clone)]
pub struct RockSampleSim {
    k: usize,
    start_cell: usize,
    terminal: usize,
    discount: f64,
    illegal_actions_stay: bool,
    /// The cell north, east, south and west of each cell, where there is
    /// one.
    moves: Vec<Option<usize>>,
    rock_at: Vec<Option<usize>>,
    /// `accuracy[cell k + i]`: the probability that checking rock `i` from
    /// `cell` reads it right.
    accuracy: Vec<f64>,
}

impl RockSampleSim {
    /// The rover's cell `x n + y` and the good rocks' mask of a
    /// non-terminal state.
    fn decode(&self, state: usize) -> (usize, usize) {
        (state >> self.k, state & ((1 << self.k) - 1))
    }

    /// The state an illegal move or sample leads to: the same state, or
    /// the end.
    fn after_illegal(&self, state: usize) -> usize {
        if self.illegal_actions_stay {
            state
        } else {
            self.terminal
        }
    }
}

impl pomdp_core::GenerativePomdp for RockSampleSim {
    type State = usize;

    fn num_actions(&self) -> usize {
        self.k + 5
    }

    fn discount(&self) -> f64 {
        self.discount
    }

    fn initial_state(&self, rng: &mut dyn rand::RngCore) -> usize {
        let mask = rng.random_range(0..1usize << self.k);
        (self.start_cell << self.k) | mask
    }

    fn step(&self, state: &usize, action: usize, rng: &mut dyn rand::RngCore) -> pomdp_core::Step {
        let s = *state;
        let step = |next_state, observation, reward| pomdp_core::Step {
            next_state,
            observation,
            reward,
        };
        if s >= self.terminal {
            return step(self.terminal, 0, 0.0);
        }
        let (cell, mask) = self.decode(s);
        let k = self.k;
        match action {
            EAST if self.moves[cell * 4 + EAST].is_none() => step(self.terminal, 0, 10.0),
            NORTH..=WEST => match self.moves[cell * 4 + action] {
                Some(to) => step((to << k) | mask, 0, 0.0),
                None => step(self.after_illegal(s), 0, -100.0),
            },
            a if a >= 4 && a < 4 + k => {
                let i = a - 4;
                let good = mask >> i & 1 == 1;
                let right = rng.random::<f64>() < self.accuracy[cell * k + i];
                step(s, usize::from(good == right), 0.0)
            }
            _ => match self.rock_at[cell] {
                Some(i) if mask >> i & 1 == 1 => step(s & !(1 << i), 0, 10.0),
                Some(_) => step(s, 0, -10.0),
                None => step(self.after_illegal(s), 0, -100.0),
            },
        }
    }

    fn is_terminal(&self, state: &usize) -> bool {
        *state >= self.terminal
    }

    fn observation_likelihood(&self, action: usize, next_state: &usize, observation: usize) -> Option<f64> {
        let check = action.checked_sub(4).filter(|&i| i < self.k);
        Some(match check {
            Some(i) if *next_state < self.terminal => {
                let (cell, mask) = self.decode(*next_state);
                let p_right = self.accuracy[cell * self.k + i];
                let p_good = if mask >> i & 1 == 1 { p_right } else { 1.0 - p_right };
                if observation == 1 { p_good } else { 1.0 - p_good }
            }
            _ => f64::from(u8::from(observation == 0)),
        })
    }

    fn reward_range(&self) -> Option<(f64, f64)> {
        Some((-100.0, 10.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pomdp_core::BeliefUpdater;

    #[test]
    fn standard_sizes() {
        for (n, k, states) in [(4, 4, 257), (5, 5, 801), (5, 7, 3201)] {
            let m = RockSampleParams::new(n, k).build().unwrap();
            assert_eq!(
                (m.num_states(), m.num_actions(), m.num_observations()),
                (states, k + 5, 2)
            );
            assert_eq!(m.discount(), 0.95);
            // The start: 2^k states at (0, floor(n/2)), uniform.
            let b0 = m.start_belief();
            assert_eq!(b0.nnz(), 1 << k);
            assert!(b0.iter().all(|(s, p)| (p - 1.0 / (1 << k) as f64).abs() < 1e-15
                && m.states().name(s).starts_with(&format!("x0y{}-", n / 2))));
        }
    }

    #[test]
    fn rewards_and_moves_by_hand() {
        let m = RockSampleParams::new(4, 4).build().unwrap();
        let s = |name: &str| m.state_index(name).unwrap();
        let a = |name: &str| m.action_index(name).unwrap();
        // Rock 0 at (3, 1), good in mask bit 0.
        let on_good = s("x3y1-GBBB");
        assert_eq!(m.reward(on_good, a("sample")), 10.0);
        assert_eq!(m.transition(a("sample")).row(on_good).0, &[s("x3y1-BBBB") as u32]);
        assert_eq!(m.reward(s("x3y1-BBBB"), a("sample")), -10.0);
        // No rock at (0, 2): -100 and the end.
        let terminal = m.state_index("terminal").unwrap();
        assert_eq!(m.reward(s("x0y2-GGGG"), a("sample")), -100.0);
        assert_eq!(m.transition(a("sample")).row(s("x0y2-GGGG")).0, &[terminal as u32]);
        // East off the grid pays, west off it costs; both end.
        assert_eq!(m.reward(s("x3y0-BBBB"), a("east")), 10.0);
        assert_eq!(m.reward(s("x0y0-BBBB"), a("west")), -100.0);
        assert_eq!(m.reward(s("x0y3-BBBB"), a("north")), -100.0);
        assert_eq!(m.transition(a("east")).row(s("x3y0-BBBB")).0, &[terminal as u32]);
        assert_eq!(m.transition(a("north")).row(s("x0y2-BBBB")).0, &[s("x0y3-BBBB") as u32]);
        // The terminal state absorbs with no reward.
        for act in 0..m.num_actions() {
            assert_eq!(m.transition(act).row(terminal).0, &[terminal as u32]);
            assert_eq!(m.reward(terminal, act), 0.0);
        }
    }

    #[test]
    fn the_simulator_steps_as_the_explicit_model_does() {
        use pomdp_core::GenerativePomdp;
        for stay in [false, true] {
            for (n, k, d0) in [(4, 4, None), (5, 7, Some(20.0)), (3, 2, Some(4.0))] {
                let problem = RockSampleParams {
                    half_efficiency_distance: d0,
                    illegal_actions_stay: stay,
                    ..RockSampleParams::new(n, k)
                }
                .check()
                .unwrap();
                let (m, sim) = (problem.build().unwrap(), problem.simulator());
                let mut rng = pomdp_core::seeded::stream(1, 0, 0);
                assert_eq!(GenerativePomdp::num_actions(&sim), m.num_actions());
                for s in 0..m.num_states() {
                    assert_eq!(GenerativePomdp::is_terminal(&sim, &s), m.is_terminal(s), "{s}");
                    if m.is_terminal(s) {
                        continue;
                    }
                    for a in 0..m.num_actions() {
                        // Every transition is deterministic.
                        let step = sim.step(&s, a, &mut rng);
                        assert_eq!(m.transition(a).row(s).0, &[step.next_state as u32], "{s} {a}");
                        assert_eq!(step.reward, m.reward(s, a), "{s} {a}");
                        for o in 0..2 {
                            let p = sim.observation_likelihood(a, &step.next_state, o).unwrap();
                            let q = m.observation(a).get(step.next_state, o);
                            assert!((p - q).abs() < 1e-15, "{s} {a} {o}: {p} vs {q}");
                        }
                    }
                }
                let start = sim.initial_state(&mut rng);
                assert!(m.start()[start] > 0.0);
            }
        }
    }

    #[test]
    fn illegal_actions_can_cost_without_ending_the_episode() {
        let m = RockSampleParams {
            illegal_actions_stay: true,
            ..RockSampleParams::new(4, 4)
        }
        .build()
        .unwrap();
        let s = |name: &str| m.state_index(name).unwrap();
        let a = |name: &str| m.action_index(name).unwrap();
        let terminal = m.state_index("terminal").unwrap();
        for (state, action) in [
            ("x0y0-BBBB", "west"),
            ("x0y3-BBBB", "north"),
            ("x2y0-GBGB", "south"),
            ("x0y2-GGGG", "sample"),
        ] {
            assert_eq!(m.reward(s(state), a(action)), -100.0, "{state} {action}");
            assert_eq!(
                m.transition(a(action)).row(s(state)).0,
                &[s(state) as u32],
                "{state} {action}"
            );
        }
        // The exit is unchanged: +10 and the end.
        assert_eq!(m.reward(s("x3y0-BBBB"), a("east")), 10.0);
        assert_eq!(m.transition(a("east")).row(s("x3y0-BBBB")).0, &[terminal as u32]);
        assert!(m.is_terminal(terminal));
    }

    #[test]
    fn checking_a_rock_at_distance_d_is_right_with_probability_half_one_plus_e_minus_d() {
        let m = RockSampleParams::new(4, 4).build().unwrap();
        let mut u = BeliefUpdater::new(&m);
        // From the start (0, 2), rock 2 at (1, 3) is sqrt(2) away.
        let check = m.action_index("check-2").unwrap();
        let p = u.observation_probabilities(&m.start_belief(), check);
        // Half the rocks are good: P(good) = 1/2 whatever the accuracy.
        assert!((p[1] - 0.5).abs() < 1e-12);
        let post = u.update(&m.start_belief(), check, 1).unwrap();
        let eta = 0.5 * (1.0 + (-(2f64.sqrt())).exp());
        let good: f64 = post
            .belief
            .iter()
            .filter(|&(s, _)| m.states().name(s).as_bytes()[5 + 2] == b'G')
            .map(|(_, p)| p)
            .sum();
        assert!((good - eta).abs() < 1e-12, "{good} vs {eta}");
    }

    #[test]
    fn the_generated_7_8_is_the_standard_instance() {
        // The published structure (Smith & Simmons 2004; the authors'
        // generator, zmdp `gen_RockSample_7_8`): 7 x 7 cells, 8 rocks,
        // start at (0, 3) with each rock good with probability 1/2, +10 for
        // the exit east, and the sensor 2^(-d / 20).
        let m = RockSampleParams::new(7, 8).build().unwrap();
        assert_eq!((m.num_states(), m.num_actions(), m.num_observations()), (12_545, 13, 2));
        assert_eq!(m.discount(), 0.95);
        let s = |name: &str| m.state_index(name).unwrap();
        let a = |name: &str| m.action_index(name).unwrap();
        let start = m.start_belief();
        assert_eq!(start.nnz(), 256);
        assert!(
            start
                .iter()
                .all(|(st, p)| m.states().name(st).starts_with("x0y3-") && (p - 1.0 / 256.0).abs() < 1e-15)
        );
        assert_eq!(m.reward(s("x6y3-BBBBBBBB"), a("east")), 10.0);
        // The rocks, in order, as the generator places them: sampling each
        // while it alone is good earns +10.
        for (i, (x, y)) in [(2, 0), (0, 1), (3, 1), (6, 3), (2, 4), (3, 4), (5, 5), (1, 6)]
            .into_iter()
            .enumerate()
        {
            let mut rocks = *b"BBBBBBBB";
            rocks[i] = b'G';
            let name = format!("x{x}y{y}-{}", std::str::from_utf8(&rocks).unwrap());
            assert_eq!(m.reward(s(&name), a("sample")), 10.0, "rock {i}");
        }
        // By hand: from (0, 3), rock 0 at (2, 0) is sqrt(13) = 3.60555 away;
        // 2^(-3.60555 / 20) = e^(-0.124959) = 0.882532, so a check reads it
        // right with probability (1 + 0.882532) / 2 = 0.941266.
        let good = s("x0y3-GBBBBBBB");
        let check = a("check-0");
        assert!((m.observation(check).get(good, 1) - 0.941266).abs() < 1e-6);
        // Another size keeps e^-d unless asked: [6,3] at distance 1 reads
        // right with probability (1 + e^-1) / 2.
        let other = RockSampleParams::new(6, 3).check().unwrap();
        assert_eq!(other.sensor(), Sensor::Exponential);
        let both = RockSampleParams {
            half_efficiency_distance: Some(20.0),
            exponential_sensor: true,
            ..RockSampleParams::new(7, 8)
        };
        assert!(both.build().is_err());
    }

    #[test]
    fn a_half_efficiency_distance_sets_the_sensor() {
        // d0 = ln 2 is the default sensor; d0 = 2 at distance sqrt 2
        // reads right with probability (1 + 2^(-sqrt(2) / 2)) / 2.
        let default = RockSampleParams::new(4, 4).build().unwrap();
        let same = RockSampleParams {
            half_efficiency_distance: Some(std::f64::consts::LN_2),
            ..RockSampleParams::new(4, 4)
        }
        .build()
        .unwrap();
        let check = 4 + 2;
        let s = default.start_belief().indices()[0] as usize;
        let (a, b) = (default.observation(check).get(s, 1), same.observation(check).get(s, 1));
        assert!((a - b).abs() < 1e-12, "{a} {b}");
        let sharp = RockSampleParams {
            half_efficiency_distance: Some(2.0),
            ..RockSampleParams::new(4, 4)
        }
        .build()
        .unwrap();
        let p = sharp
            .observation(check)
            .get(s, 1)
            .max(sharp.observation(check).get(s, 0));
        assert!((p - 0.5 * (1.0 + (-(2f64.sqrt()) / 2.0).exp2())).abs() < 1e-12, "{p}");
        let bad = RockSampleParams {
            half_efficiency_distance: Some(0.0),
            ..RockSampleParams::new(4, 4)
        };
        assert!(bad.build().is_err());
    }

    #[test]
    fn other_sizes_get_a_seeded_layout_and_bad_sizes_are_errors() {
        let a = RockSampleParams {
            seed: 3,
            ..RockSampleParams::new(6, 3)
        };
        let a = a.check().unwrap();
        assert_eq!(a.layout(), a.layout());
        let l = a.layout();
        assert_eq!(l.len(), 3);
        assert!(l.iter().all(|&(x, y)| x < 6 && y < 6));
        assert_eq!(a.build().unwrap().num_states(), 36 * 8 + 1);
        assert!(RockSampleParams::new(2, 5).build().is_err());
        assert!(RockSampleParams::new(0, 1).build().is_err());
        assert!(RockSampleParams::new(8, 20).build().is_err());
    }
}
