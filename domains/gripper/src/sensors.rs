//! Sensor suites (`docs/grasp-domain.md`, "Sensor suites"): the joint angles alone (the
//! paper's baseline), joint angles plus binary contact pads, or the pads
//! alone.
//!
//! Five pads sit on the right finger: link 1 inside and outside, link 2
//! inside and outside, and the tip. A pad reads "touched" with probability
//! `1 - false_negative` when the state presses it and `false_positive`
//! otherwise, independently of the other pads and of the joint angles given
//! the state. The J2 corner states press both pads beside the corner: the
//! inner crease (state 2) the two inside pads, the outer corner (state 12)
//! the two outside pads.
//!
//! A pad reading is a bit mask over [`PADS`] (32 readings); a joint reading
//! is a cell `o = i * n2 + j` of the observation grid; a joints-and-pads
//! reading is `cell * 32 + mask`.
//!
//! ```
//! use pomdp_gripper::{ContactState, PadNoise, sensors::pad_likelihood};
//!
//! let noise = PadNoise { false_positive: 0.05, false_negative: 0.1 };
//! // A tip contact, only the tip pad (bit 4) reading "touched": the tip pad
//! // is right (0.9) and the four others are right (0.95 each).
//! let p = pad_likelihood(ContactState::Tip2Stick, 1 << 4, noise);
//! assert!((p - 0.9 * 0.95f64.powi(4)).abs() < 1e-15);
//! ```

use rand::Rng;
use rand_distr::Normal;

use crate::config::GripperConfig;

use crate::error::{Error, Result};
use crate::observation::ObservationModel;
use crate::states::ContactState;
use pomdp_core::InvalidParameter;

pub use crate::config::sections::PadNoise;

/// The pads' names, in bit order of a pad reading: bit `k` of a mask is
/// pad `PADS[k]`.
pub const PADS: [&str; 5] = ["link1-in", "link1-out", "link2-in", "link2-out", "tip"];

/// Which sensors the observation holds, with the pads' error rates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SensorSuite {
    /// The joint angles alone, binned on the observation grid (the paper's
    /// baseline).
    JointAngles,
    /// The joint-angle cell and the five pads, independent given the state.
    JointAnglesAndPads(PadNoise),
    /// The five pads alone.
    PadsOnly(PadNoise),
}

/// Which sensors a suite holds, without the pads' noise: what `--suite`
/// names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SuiteKind {
    /// `joints`: [`SensorSuite::JointAngles`].
    Joints,
    /// `joints+pads`: [`SensorSuite::JointAnglesAndPads`].
    JointsAndPads,
    /// `pads`: [`SensorSuite::PadsOnly`].
    Pads,
}

impl SuiteKind {
    /// The three suites, in the order the sensor comparison lists them.
    pub const ALL: [SuiteKind; 3] = [Self::Joints, Self::JointsAndPads, Self::Pads];

    /// The suite's name on the command line and in files: `joints`,
    /// `joints+pads` or `pads` (what [`str::parse`] reads back).
    pub fn name(self) -> &'static str {
        match self {
            Self::Joints => "joints",
            Self::JointsAndPads => "joints+pads",
            Self::Pads => "pads",
        }
    }

    /// The suite with the pads' error rates (unused by
    /// [`SuiteKind::Joints`]).
    ///
    /// # Errors
    ///
    /// [`Error::InvalidConfig`] when a suite with pads gets a rate outside
    /// `[0, 1)`.
    pub fn with_noise(self, noise: PadNoise) -> Result<SensorSuite> {
        Ok(match self {
            Self::Joints => SensorSuite::JointAngles,
            Self::JointsAndPads => SensorSuite::JointAnglesAndPads(noise.check()?),
            Self::Pads => SensorSuite::PadsOnly(noise.check()?),
        })
    }
}

impl std::str::FromStr for SuiteKind {
    type Err = Error;

    fn from_str(name: &str) -> Result<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name).ok_or_else(|| {
            Error::InvalidConfig(InvalidParameter {
                name: "suite",
                message: format!("unknown sensor suite `{name}`; expected joints, joints+pads or pads"),
            })
        })
    }
}

impl SensorSuite {
    /// A suite by name: `joints`, `joints+pads` or `pads`, with the pads'
    /// error rates.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidConfig`] for an unknown name (naming `suite`) or a
    /// bad error rate.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_gripper::{PadNoise, SensorSuite};
    ///
    /// let suite = SensorSuite::from_name("joints+pads", PadNoise::default())?;
    /// assert_eq!(suite, SensorSuite::JointAnglesAndPads(PadNoise::default()));
    /// assert_eq!(suite.name(), "joints+pads");
    /// assert!(SensorSuite::from_name("camera", PadNoise::default()).is_err());
    /// # Ok::<(), pomdp_gripper::Error>(())
    /// ```
    pub fn from_name(name: &str, noise: PadNoise) -> Result<Self> {
        name.parse::<SuiteKind>()?.with_noise(noise)
    }

    /// The suite's name, as [`SuiteKind::name`] gives it.
    pub fn name(&self) -> &'static str {
        match self {
            Self::JointAngles => "joints",
            Self::JointAnglesAndPads(_) => "joints+pads",
            Self::PadsOnly(_) => "pads",
        }
    }
}

/// The pads a state presses, as a bit mask over [`PADS`]: the pad of the
/// touched face, both pads beside the J2 corner for states 2 and 12, none
/// for No Contact.
pub fn pressed_pads(state: ContactState) -> u32 {
    use ContactState::*;
    let bit = |name: &str| 1u32 << PADS.iter().position(|p| *p == name).unwrap_or(0);
    match state {
        Link1In => bit("link1-in"),
        Link1Out => bit("link1-out"),
        Tip1In => bit("link1-in") | bit("link2-in"),
        Tip1Out => bit("link1-out") | bit("link2-out"),
        Link2InSlipUp | Link2InRoll | Link2InSlipDown => bit("link2-in"),
        Link2OutSlipUp | Link2OutRoll | Link2OutSlipDown => bit("link2-out"),
        Tip2SlipOut | Tip2Stick | Tip2SlipIn => bit("tip"),
        NoContact => 0,
    }
}

/// `P(pad reading | state)` for a reading given as a bit mask over
/// [`PADS`]: the product over the five pads of `1 - false_negative` or
/// `false_negative` for a pressed pad read on or off, and `false_positive`
/// or `1 - false_positive` for one not pressed. Bits above the fifth are
/// ignored.
pub fn pad_likelihood(state: ContactState, reading: u32, noise: PadNoise) -> f64 {
    let pressed = pressed_pads(state);
    (0..PADS.len())
        .map(|k| {
            let on = reading >> k & 1 == 1;
            let touched = pressed >> k & 1 == 1;
            match (touched, on) {
                (true, true) => 1.0 - noise.false_negative,
                (true, false) => noise.false_negative,
                (false, true) => noise.false_positive,
                (false, false) => 1.0 - noise.false_positive,
            }
        })
        .product()
}

/// The grid cell `o = i * n2 + j` of a noisy joint reading: the true angles
/// `theta` (radians) plus independent Gaussian noise of standard deviation
/// `sigma` on each, binned on the grid, a reading off the grid clamped onto
/// its edge cell.
pub fn sample_joint_cell(config: &GripperConfig, theta: (f64, f64), rng: &mut impl Rng) -> usize {
    let noise = Normal::new(0.0, config.sigma).unwrap_or_else(|_| unreachable!("sigma is checked positive"));
    let (t1, t2) = (theta.0 + rng.sample(noise), theta.1 + rng.sample(noise));
    let bin = |x: f64, lo: f64, n: usize| (((x - lo) / config.cell).floor().max(0.0) as usize).min(n - 1);
    bin(t1, config.theta1_range.0, config.n1) * config.n2 + bin(t2, config.theta2_range.0, config.n2)
}

/// A noisy pad reading (bit mask over [`PADS`]) in a true state: each pad
/// independently on with probability `1 - false_negative` when the state
/// presses it and `false_positive` otherwise.
pub fn sample_pads(state: ContactState, noise: PadNoise, rng: &mut impl Rng) -> u32 {
    let pressed = pressed_pads(state);
    (0..PADS.len())
        .filter(|&k| {
            let p_on = if pressed >> k & 1 == 1 {
                1.0 - noise.false_negative
            } else {
                noise.false_positive
            };
            rng.random::<f64>() < p_on
        })
        .fold(0, |mask, k| mask | 1 << k)
}

/// A simulated observation of a suite, indexed as in [`SuiteObservations`]:
/// the joint cell, the pad mask, or `cell * 32 + mask`. `theta` (radians)
/// feeds the joint reading, `state` the pads.
pub fn sample_observation(
    config: &GripperConfig,
    suite: SensorSuite,
    state: ContactState,
    theta: (f64, f64),
    rng: &mut impl Rng,
) -> usize {
    let readings = 1usize << PADS.len();
    match suite {
        SensorSuite::JointAngles => sample_joint_cell(config, theta, rng),
        SensorSuite::PadsOnly(noise) => sample_pads(state, noise, rng) as usize,
        SensorSuite::JointAnglesAndPads(noise) => {
            let cell = sample_joint_cell(config, theta, rng);
            cell * readings + sample_pads(state, noise, rng) as usize
        }
    }
}

/// The observation matrix of a suite: one row per state.
#[derive(Debug, Clone, PartialEq)]
pub struct SuiteObservations {
    /// The sensors the observations hold.
    pub suite: SensorSuite,
    /// Observation names: `c{cell}`, `p{mask}` or `c{cell}-p{mask}`.
    pub names: Vec<String>,
    /// `P(o | s)`: one row per state, in the order of the joint model's
    /// states, one entry per observation (as [`SuiteObservations::names`]),
    /// each row summing to one.
    pub probs: Vec<Vec<f64>>,
}

impl SuiteObservations {
    /// The suite's `P(o | s)` for the states of a joint-angle model: its
    /// rows for the joint angles, the pad likelihoods for the pads, and for
    /// both their product, observation `cell * 32 + mask`.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_gripper::{GripperConfig, ObservationModel, PadNoise, SensorSuite, SuiteObservations};
    ///
    /// let config = GripperConfig::default_config()?;
    /// let joints = ObservationModel::build(&config);
    /// let pads = SuiteObservations::new(&joints, SensorSuite::PadsOnly(PadNoise::default()));
    /// assert_eq!((pads.probs.len(), pads.num_observations()), (14, 32));
    /// // No Contact reads nothing with probability 0.95^5.
    /// assert!((pads.probs[13][0] - 0.95f64.powi(5)).abs() < 1e-12);
    /// # Ok::<(), pomdp_gripper::Error>(())
    /// ```
    pub fn new(joints: &ObservationModel, suite: SensorSuite) -> Self {
        let readings = 1u32 << PADS.len();
        let cells = joints.num_observations();
        let (names, probs) = match suite {
            SensorSuite::JointAngles => ((0..cells).map(|o| format!("c{o}")).collect(), joints.probs.clone()),
            SensorSuite::PadsOnly(noise) => (
                (0..readings).map(|m| format!("p{m}")).collect(),
                joints
                    .states
                    .iter()
                    .map(|s| (0..readings).map(|m| pad_likelihood(s.contact, m, noise)).collect())
                    .collect(),
            ),
            SensorSuite::JointAnglesAndPads(noise) => (
                (0..cells)
                    .flat_map(|o| (0..readings).map(move |m| format!("c{o}-p{m}")))
                    .collect(),
                joints
                    .states
                    .iter()
                    .zip(&joints.probs)
                    .map(|(s, row)| {
                        let pads: Vec<f64> = (0..readings).map(|m| pad_likelihood(s.contact, m, noise)).collect();
                        row.iter().flat_map(|&p| pads.iter().map(move |&q| p * q)).collect()
                    })
                    .collect(),
            ),
        };
        Self { suite, names, probs }
    }

    /// The rows for `states`: a No Contact state between the fingers reads
    /// like No Contact (no pad pressed, joints at rest), so its row is No
    /// Contact's. Other rows are kept as they are.
    ///
    /// `states` must be this matrix's states followed by the
    /// between-the-fingers states (as [`GraspState::split_states`] gives
    /// them): one copy of No Contact's row (the last row) is appended per
    /// between-the-fingers state. When the count does not match, the
    /// matrix is returned unchanged.
    ///
    /// [`GraspState::split_states`]: crate::states::GraspState::split_states
    pub fn for_states(&self, states: &[crate::states::GraspState]) -> SuiteObservations {
        // No Contact is the last of the paper's states and of the refined ones.
        let no_contact = self.probs.len().checked_sub(1);
        let mut out = self.clone();
        if let Some(nc) = no_contact
            && states.len() == self.probs.len() + states.iter().filter(|s| s.between_fingers).count()
        {
            for _ in states.iter().filter(|s| s.between_fingers) {
                out.probs.push(self.probs[nc].clone());
            }
        }
        out
    }

    /// Number of observations (columns of [`SuiteObservations::probs`]).
    pub fn num_observations(&self) -> usize {
        self.names.len()
    }

    /// The matrix `B[s, o] = P(o | s)` for pomdp-core, the same for every
    /// action.
    pub fn to_observation_matrix(&self) -> pomdp_core::ObservationMatrix {
        pomdp_core::ObservationMatrix::from_fn(self.probs.len(), self.num_observations(), |s, o| self.probs[s][o])
    }

    /// For each true state, the expected posterior over states after one
    /// observation from a uniform prior:
    /// `E[P(s' | o) | s] = sum_o P(o | s) P(o | s') / sum_s'' P(o | s'')`.
    /// Row `s` says how often proprioception (or the suite) points to `s'`.
    pub fn distinguishability(&self) -> Vec<Vec<f64>> {
        let ns = self.probs.len();
        let mut table = vec![vec![0.0; ns]; ns];
        for o in 0..self.num_observations() {
            let total: f64 = (0..ns).map(|s| self.probs[s][o]).sum();
            if total <= 0.0 {
                continue;
            }
            for (s, row) in table.iter_mut().enumerate() {
                let ps = self.probs[s][o];
                for (s2, cell) in row.iter_mut().enumerate() {
                    *cell += ps * self.probs[s2][o] / total;
                }
            }
        }
        table
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::GripperConfig;

    #[test]
    fn pad_likelihoods_sum_to_one_and_match_by_hand() {
        let noise = PadNoise::default();
        for s in ContactState::ALL {
            let total: f64 = (0..32).map(|m| pad_likelihood(s, m, noise)).sum();
            assert!((total - 1.0).abs() < 1e-12, "{s}");
        }
        // No contact, nothing read: 0.95^5.
        assert!((pad_likelihood(ContactState::NoContact, 0, noise) - 0.95f64.powi(5)).abs() < 1e-12);
        // Tip stick, only the tip pad read: 0.9 * 0.95^4.
        let tip = 1 << 4;
        assert!((pad_likelihood(ContactState::Tip2Stick, tip, noise) - 0.9 * 0.95f64.powi(4)).abs() < 1e-12);
        assert!(
            PadNoise {
                false_positive: 1.0,
                false_negative: 0.0
            }
            .check()
            .is_err()
        );
    }

    #[test]
    fn suites_have_the_documented_sizes_and_pads_sharpen_the_posterior() {
        let c = GripperConfig::default_config().unwrap();
        let joints = ObservationModel::build(&c);
        let noise = PadNoise::default();
        let j = SuiteObservations::new(&joints, SensorSuite::JointAngles);
        let jp = SuiteObservations::new(&joints, SensorSuite::JointAnglesAndPads(noise));
        let p = SuiteObservations::new(&joints, SensorSuite::PadsOnly(noise));
        assert_eq!(
            (j.num_observations(), jp.num_observations(), p.num_observations()),
            (900, 28_800, 32)
        );
        for suite in [&j, &jp, &p] {
            for row in &suite.probs {
                assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-9);
            }
            for row in suite.distinguishability() {
                assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-9);
            }
        }
        // Adding pads never makes the true state less likely on average.
        let (dj, djp) = (j.distinguishability(), jp.distinguishability());
        for s in 0..14 {
            assert!(
                djp[s][s] >= dj[s][s] - 1e-9,
                "state {}: {} < {}",
                s + 1,
                djp[s][s],
                dj[s][s]
            );
        }
        // Pads alone cannot tell the three link-2-inside states apart.
        let dp = p.distinguishability();
        assert!((dp[2][2] - dp[2][3]).abs() < 1e-12 && (dp[2][3] - dp[2][4]).abs() < 1e-12);
    }
}
