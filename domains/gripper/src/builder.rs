//! Assembles the paper's grasp POMDP from a sensor suite's observation
//! model and given transitions and rewards (estimated by the simulator in
//! [`crate::estimation`], or read from RON), with the start belief on No
//! Contact (`docs/grasp-domain.md`, "The paper's POMDP").

use pomdp_core::{ModelParts, Pomdp, SparseMatrix};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::sensors::SuiteObservations;
use crate::states::{ContactState, GraspAction, GraspState};
use pomdp_core::InvalidParameter;

/// Transitions and rewards of the grasp POMDP, one entry per action in the
/// order of [`GraspAction::ALL`]; states are indexed in the order of the
/// state list given to [`build_pomdp`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraspDynamics {
    /// The POMDP's discount factor, in (0, 1] (the configuration's
    /// `discount`, 0.95 by default).
    pub discount: f64,
    /// `Q(a)` as `[action][state][next state]`: each row sums to 1.
    pub transitions: Vec<Vec<Vec<f64>>>,
    /// `R(s, a)` as `[action][state]`: the expected immediate reward of
    /// taking the action in the state.
    pub rewards: Vec<Vec<f64>>,
    /// The start belief over the states; when absent, all mass on No
    /// Contact (the one not between the fingers, in the split model).
    pub start: Option<Vec<f64>>,
}

impl GraspDynamics {
    /// Reads dynamics from RON text (`GraspDynamics(discount: ..., ...)`);
    /// `file` names the source in errors.
    pub fn from_ron(text: &str, file: &str) -> Result<Self> {
        crate::error::from_ron(text, file)
    }
}

/// Builds the POMDP over `states` (the paper's fourteen, a refinement, or
/// the split fifteen) with the suite's `P(o | s)` as the observation matrix
/// of every action (the paper's `B(o)`; a No Contact state between the
/// fingers reads like No Contact). The states are named by
/// [`GraspState::identifier`], the actions by [`GraspAction::name`].
///
/// Errors: observation rows, transitions or rewards whose sizes do not
/// match the states and the seven actions name the part at fault
/// ([`Error::InvalidConfig`]); a row that is not a distribution is refused
/// by the model layer ([`Error::Core`]).
///
/// # Examples
///
/// Motions that keep the state and a Grasp that returns to No Contact, on
/// a coarse 6-degree observation grid:
///
/// ```
/// use pomdp_gripper::sensors::{SensorSuite, SuiteObservations};
/// use pomdp_gripper::{GraspAction, GraspDynamics, GraspState, GripperParams, ObservationModel, build_pomdp};
///
/// let mut params = GripperParams::default_params();
/// params.grid.cell_deg = 6.0;
/// let config = params.check()?;
/// let joints = ObservationModel::build(&config);
/// let observations = SuiteObservations::new(&joints, SensorSuite::JointAngles);
/// let states = GraspState::paper_states();
/// let n = states.len();
/// let stay: Vec<Vec<f64>> = (0..n).map(|i| (0..n).map(|j| f64::from(u8::from(i == j))).collect()).collect();
/// let reset: Vec<Vec<f64>> = (0..n).map(|_| (0..n).map(|j| f64::from(u8::from(j == n - 1))).collect()).collect();
/// let mut transitions = vec![stay; 6];
/// transitions.push(reset);
/// let dynamics = GraspDynamics {
///     discount: 0.95,
///     transitions,
///     rewards: vec![vec![-1.0; n]; GraspAction::ALL.len()],
///     start: None,
/// };
/// let pomdp = build_pomdp(&observations, &states, &dynamics)?;
/// // 14 states, 7 actions, 10 x 10 joint cells; the start is No Contact.
/// assert_eq!((pomdp.num_states(), pomdp.num_actions(), pomdp.num_observations()), (14, 7, 100));
/// assert_eq!(pomdp.start_belief().get(13), 1.0);
/// # Ok::<(), pomdp_gripper::Error>(())
/// ```
pub fn build_pomdp(observations: &SuiteObservations, states: &[GraspState], dynamics: &GraspDynamics) -> Result<Pomdp> {
    let ns = states.len();
    let na = GraspAction::ALL.len();
    let observations = &observations.for_states(states);
    if observations.probs.len() != ns {
        return Err(Error::InvalidConfig(InvalidParameter {
            name: "observations",
            message: format!("{} observation rows for {ns} states", observations.probs.len()),
        }));
    }
    let size = |field: &'static str, got: usize, want: usize| -> Result<()> {
        if got == want {
            Ok(())
        } else {
            Err(Error::InvalidConfig(InvalidParameter {
                name: field,
                message: format!("{got} entries, expected {want}"),
            }))
        }
    };
    size("transitions", dynamics.transitions.len(), na)?;
    size("rewards", dynamics.rewards.len(), na)?;
    let transitions = dynamics
        .transitions
        .iter()
        .map(|rows| {
            size("transitions (rows)", rows.len(), ns)?;
            for r in rows {
                size("transitions (columns)", r.len(), ns)?;
            }
            Ok(SparseMatrix::from_rows(
                ns,
                rows.iter()
                    .map(|r| r.iter().enumerate().map(|(j, &p)| (j as u32, p)).collect::<Vec<_>>()),
            )?)
        })
        .collect::<Result<Vec<_>>>()?;
    let start = match &dynamics.start {
        Some(s) => s.clone(),
        None => states
            .iter()
            .map(|s| {
                if s.contact == ContactState::NoContact && !s.between_fingers {
                    1.0
                } else {
                    0.0
                }
            })
            .collect(),
    };
    let b = observations.to_observation_matrix();
    Ok(Pomdp::new(ModelParts {
        states: states.iter().map(|s| s.identifier()).collect(),
        actions: GraspAction::ALL.iter().map(|a| a.name().to_string()).collect(),
        observations: observations.names.clone(),
        discount: dynamics.discount,
        start,
        transitions,
        observation_probs: vec![b; na],
        rewards: dynamics.rewards.clone(),
    })?)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::config::GripperConfig;
    use crate::observation::ObservationModel;
    use crate::sensors::SensorSuite;
    use pomdp_core::BeliefUpdater;

    /// Motions keep the state; Grasp resets to No Contact and pays off only
    /// from state 7.
    pub(crate) fn dynamics() -> GraspDynamics {
        let stay: Vec<Vec<f64>> = (0..14)
            .map(|i| (0..14).map(|j| f64::from(u8::from(i == j))).collect())
            .collect();
        let reset: Vec<Vec<f64>> = (0..14)
            .map(|_| (0..14).map(|j| f64::from(u8::from(j == 13))).collect())
            .collect();
        let mut transitions = vec![stay; 6];
        transitions.push(reset);
        let mut rewards = vec![vec![-1.0; 14]; 6];
        rewards.push((0..14).map(|s| if s == 6 { 100.0 } else { -50.0 }).collect());
        GraspDynamics {
            discount: 0.95,
            transitions,
            rewards,
            start: None,
        }
    }

    #[test]
    fn assembles_a_valid_pomdp_whose_updates_follow_b() {
        let c = GripperConfig::default_config().unwrap();
        let om = ObservationModel::build(&c);
        let obs = SuiteObservations::new(&om, SensorSuite::JointAngles);
        let m = build_pomdp(&obs, &GraspState::paper_states(), &dynamics()).unwrap();
        assert_eq!((m.num_states(), m.num_actions(), m.num_observations()), (14, 7, 900));
        assert_eq!(m.start_belief().get(13), 1.0);
        assert!(m.observations_independent_of_action());
        // From a uniform belief, a motion that keeps the state gives the
        // posterior P(o|s) / sum_s P(o|s).
        let mut u = BeliefUpdater::new(&m);
        let uniform = pomdp_core::Belief::uniform(14);
        let o = 15 * 30 + 15;
        let post = u.update(&uniform, 0, o).unwrap();
        let total: f64 = (0..14).map(|s| om.probs[s][o]).sum();
        for s in 0..14 {
            assert!((post.belief.get(s) - om.probs[s][o] / total).abs() < 1e-12);
        }
    }

    #[test]
    fn bad_dynamics_are_errors() {
        let c = GripperConfig::default_config().unwrap();
        let obs = SuiteObservations::new(&ObservationModel::build(&c), SensorSuite::JointAngles);
        let mut d = dynamics();
        d.transitions.pop();
        assert!(build_pomdp(&obs, &GraspState::paper_states(), &d).is_err());
        let mut d = dynamics();
        d.transitions[0][0][0] = 0.5;
        assert!(matches!(
            build_pomdp(&obs, &GraspState::paper_states(), &d),
            Err(Error::Core(_))
        ));
        assert!(GraspDynamics::from_ron("GraspDynamics(discount: x)", "d.ron").is_err());
    }
}
