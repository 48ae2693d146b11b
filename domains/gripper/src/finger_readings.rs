//! What one finger's sensors report, reduced to a few contact classes: the
//! observation alphabet of the position-aware grasp POMDP.
//!
//! A finger's raw reading lives in its suite's space (900 joint-angle cells,
//! 32 pad masks, or their product). Each raw reading is assigned the class
//! of its most likely contact state under the analytic model `P(o | s)` of
//! the paper (a uniform prior over the fourteen states), and the fourteen
//! states fall into six classes that say where the finger touches:
//!
//! | class | states |
//! |---|---|
//! | `rest` | 14 No Contact |
//! | `in1` | 1 Link1 In, 2 Tip1 In |
//! | `in2` | 3-5 Link2 In |
//! | `tip` | 6-8 Tip2 |
//! | `out2` | 9-11 Link2 Out |
//! | `out1` | 12 Tip1 Out, 13 Link1 Out |
//!
//! `P(class | s)` is the analytic model summed over the readings of the
//! class, so the paper's derivation is still the sensor model; only the
//! resolution of what is passed on is coarser. Joint-angle cells that no
//! state can produce (every state at the floor `eta / |O|`) take the class
//! of the nearest cell that some state can produce.
//!
//! The left finger is the mirror image of the right one and is read with
//! the same model, in its own convention (flexion toward the centreline).

use crate::observation::ObservationModel;
use crate::sensors::{SensorSuite, SuiteObservations};
use crate::states::ContactState;

/// The names of the six contact classes, in index order: a class index is
/// a position in this list.
pub const CLASSES: [&str; 6] = ["rest", "in1", "in2", "tip", "out2", "out1"];

/// The class index of a contact state (into [`CLASSES`]), as in the
/// module's table.
///
/// # Examples
///
/// ```
/// use pomdp_gripper::ContactState;
/// use pomdp_gripper::finger_readings::{CLASSES, class_of_state};
///
/// assert_eq!(CLASSES[class_of_state(ContactState::NoContact)], "rest");
/// assert_eq!(CLASSES[class_of_state(ContactState::Tip2Stick)], "tip");
/// assert_eq!(CLASSES[class_of_state(ContactState::Link2OutRoll)], "out2");
/// ```
pub fn class_of_state(state: ContactState) -> usize {
    match state.number() {
        14 => 0,
        1 | 2 => 1,
        3..=5 => 2,
        6..=8 => 3,
        9..=11 => 4,
        _ => 5,
    }
}

/// A suite's reading classes for one finger: the class and the most
/// likely contact state of every raw reading, and `P(class | state)`.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadingClasses {
    /// The sensor suite whose raw readings are classed.
    pub suite: SensorSuite,
    /// The class index of each raw reading, indexed by the reading.
    pub class_of: Vec<u8>,
    /// `P(class | state)` for the fourteen states (in the order of
    /// [`ContactState::ALL`]), from the analytic model: each row sums to 1.
    pub likelihood: Vec<[f64; CLASSES.len()]>,
    /// The most likely contact state of each raw reading (uniform prior).
    pub most_likely: Vec<ContactState>,
}

impl ReadingClasses {
    /// Classes of the suite's readings, from the joint-angle model of the
    /// paper's fourteen states (`joints`, unrefined), which the suite
    /// combines with the pads' model where it has pads.
    pub fn new(joints: &ObservationModel, suite: SensorSuite) -> Self {
        let observations = SuiteObservations::new(joints, suite);
        let probs = &observations.probs;
        let readings = observations.num_observations();
        let states = probs.len();
        let mut most_likely = Vec::with_capacity(readings);
        let mut informative = Vec::with_capacity(readings);
        for o in 0..readings {
            let (mut best, mut hi, mut lo) = (0, f64::NEG_INFINITY, f64::INFINITY);
            for (s, row) in probs.iter().enumerate() {
                if row[o] > hi {
                    (best, hi) = (s, row[o]);
                }
                lo = lo.min(row[o]);
            }
            most_likely.push(ContactState::ALL[best.min(states - 1)]);
            // Every state at the same floor: the reading says nothing.
            informative.push(hi > 1.5 * lo);
        }
        if matches!(suite, SensorSuite::JointAngles) {
            fill_from_nearest(&mut most_likely, &informative, joints.n1, joints.n2);
        }
        let class_of: Vec<u8> = most_likely.iter().map(|&s| class_of_state(s) as u8).collect();
        let likelihood = probs
            .iter()
            .map(|row| {
                let mut p = [0.0; CLASSES.len()];
                for (o, &q) in row.iter().enumerate() {
                    p[usize::from(class_of[o])] += q;
                }
                p
            })
            .collect();
        Self {
            suite,
            class_of,
            likelihood,
            most_likely,
        }
    }

    /// The class of a raw reading (0, `rest`, for a reading out of range).
    pub fn class(&self, reading: usize) -> usize {
        self.class_of.get(reading).map_or(0, |&c| usize::from(c))
    }

    /// The most likely contact state of a raw reading.
    pub fn state(&self, reading: usize) -> ContactState {
        self.most_likely
            .get(reading)
            .copied()
            .unwrap_or(ContactState::NoContact)
    }
}

/// Gives each uninformative cell of the joint grid the state of the nearest
/// informative one (grid distance, ties to the lower index), so that the
/// classes are connected regions around what the statics allows.
fn fill_from_nearest(states: &mut [ContactState], informative: &[bool], n1: usize, n2: usize) {
    let known: Vec<(usize, usize)> = (0..states.len())
        .filter(|&o| informative[o])
        .map(|o| (o / n2, o % n2))
        .collect();
    if known.is_empty() {
        return;
    }
    let source = states.to_vec();
    for o in 0..states.len().min(n1 * n2) {
        if informative[o] {
            continue;
        }
        let (i, j) = (o / n2, o % n2);
        let nearest = known
            .iter()
            .min_by_key(|&&(a, b)| (a.abs_diff(i)).pow(2) + (b.abs_diff(j)).pow(2))
            .map(|&(a, b)| a * n2 + b);
        if let Some(k) = nearest {
            states[o] = source[k];
        }
    }
}

/// An observation of the position model: both fingers' classes and
/// whether the last motion stopped short (`Fmax`).
///
/// # Examples
///
/// ```
/// use pomdp_gripper::finger_readings::HandObservation;
///
/// // Six classes per finger and the stop flag: 6 x 6 x 2 observations.
/// assert_eq!(HandObservation::COUNT, 72);
/// let o = HandObservation { right: 4, left: 0, stopped: true };
/// assert_eq!(o.index(), (4 * 6 + 0) * 2 + 1);
/// assert_eq!(HandObservation::from_index(o.index()), o);
/// assert_eq!(o.name(), "r-out2.l-rest.stop");
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct HandObservation {
    /// The right finger's class index (into [`CLASSES`]).
    pub right: usize,
    /// The left finger's class index, read in its own mirrored convention.
    pub left: usize,
    /// Whether `Fmax` stopped the last motion.
    pub stopped: bool,
}

impl HandObservation {
    /// Number of distinct observations, 6 x 6 x 2 = 72.
    pub const COUNT: usize = CLASSES.len() * CLASSES.len() * 2;

    /// The observation's index in the position POMDP,
    /// `(right * 6 + left) * 2 + stopped`.
    pub fn index(self) -> usize {
        (self.right * CLASSES.len() + self.left) * 2 + usize::from(self.stopped)
    }

    /// The observation of an index: the inverse of
    /// [`HandObservation::index`] on `0..COUNT`.
    pub fn from_index(index: usize) -> Self {
        let n = CLASSES.len();
        Self {
            right: (index / 2 / n) % n,
            left: (index / 2) % n,
            stopped: index % 2 == 1,
        }
    }

    /// A name without spaces for model files: `r-<right class>.l-<left
    /// class>`, with `.stop` appended when `Fmax` stopped the motion (as
    /// `r-rest.l-out2.stop`).
    pub fn name(self) -> String {
        format!(
            "r-{}.l-{}{}",
            CLASSES[self.right],
            CLASSES[self.left],
            if self.stopped { ".stop" } else { "" }
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::GripperConfig;
    use crate::sensors::PadNoise;

    #[test]
    fn classes_partition_the_readings_and_likelihoods_sum_to_one() {
        let c = GripperConfig::default_config().unwrap();
        let joints = ObservationModel::build(&c);
        for suite in [
            SensorSuite::JointAngles,
            SensorSuite::PadsOnly(PadNoise::default()),
            SensorSuite::JointAnglesAndPads(PadNoise::default()),
        ] {
            let r = ReadingClasses::new(&joints, suite);
            for row in &r.likelihood {
                assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-9);
            }
            // No Contact reads rest far more often than anything else: at
            // least as often as the five pads all stay quiet (0.95^5).
            assert!(r.likelihood[13][0] > 0.77, "{:?}", r.likelihood[13]);
        }
        let r = ReadingClasses::new(&joints, SensorSuite::JointAngles);
        // The rest pose reads rest; a reading with theta2 far above its rest
        // angle (an outside push on link 2) reads out2.
        let cell = |t1: f64, t2: f64| {
            let i = ((t1 - c.params.grid.theta1_min_deg) / c.params.grid.cell_deg) as usize;
            let j = ((t2 - c.params.grid.theta2_min_deg) / c.params.grid.cell_deg) as usize;
            i * c.n2 + j
        };
        assert_eq!(r.class(cell(25.5, 45.5)), 0);
        assert_eq!(CLASSES[r.class(cell(30.5, 65.5))], "out2");
        assert_eq!(CLASSES[r.class(cell(20.5, 30.5))], "in2");
    }

    #[test]
    fn observation_indices_round_trip() {
        for i in 0..HandObservation::COUNT {
            assert_eq!(HandObservation::from_index(i).index(), i);
        }
        let o = HandObservation {
            right: 4,
            left: 0,
            stopped: true,
        };
        assert_eq!(o.name(), "r-out2.l-rest.stop");
    }
}
