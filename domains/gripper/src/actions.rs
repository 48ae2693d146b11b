//! The seven actions in the simulator, with their rewards
//! (`docs/grasp-domain.md`, "The simulator").
//!
//! The four straight motions move the base by [`ActionParams::step`]; the
//! traces move it along the right distal link (`+t2` for trace-down, `-t2`
//! for trace-up, the direction taken when the action starts) until `theta2`
//! is back within [`ActionParams::rest_tolerance_deg`] of `phi2` after at
//! least [`ActionParams::min_trace`], or for [`ActionParams::max_trace`].
//! Every motion stops early once a contact force exceeds `Fmax`
//! ([`HandSim::move_until`]). A motion earns
//! [`ActionParams::motion_reward`] (-1 by default), plus
//! [`ActionParams::force_stop_reward`] (-10) when `Fmax` stopped it; Grasp
//! earns [`ActionParams::grasp_success_reward`] (+100) or
//! [`ActionParams::grasp_failure_reward`] (-50).

use nalgebra::Vector2;

use crate::error::Result;
use crate::hand::HandSim;
use crate::kinematics::t;
use crate::sim::Label;
use crate::states::GraspAction;

pub use crate::config::sections::ActionParams;

/// What an action did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActionOutcome {
    /// The right finger's state afterwards.
    pub label: Label,
    /// The action's reward (see the module docs).
    pub reward: f64,
    /// Distance the base moved (m); 0 for Grasp.
    pub travelled: f64,
    /// Whether a contact force past `Fmax` stopped the motion early (always
    /// false for Grasp).
    pub stopped_by_force: bool,
    /// For a motion, the largest contact force (N) on either finger or the
    /// palm at its start and after each accepted increment; for Grasp, the
    /// largest once the hand has closed.
    pub max_force: f64,
    /// For Grasp: whether it held the object. The episode ends. `None` for
    /// a motion.
    pub grasp_success: Option<bool>,
}

/// Performs an action on the simulated hand and returns what it did;
/// `object_centre` (scene frame, m) serves the Grasp success test
/// ([`HandSim::grasp`]) and is ignored by the motions.
///
/// # Errors
///
/// [`crate::Error::Simulation`] when an equilibrium solve fails; the hand
/// is then left partway through the action.
///
/// # Examples
///
/// ```
/// use nalgebra::Point2;
/// use pomdp_gripper::actions::{ActionParams, perform};
/// use pomdp_gripper::{GraspAction, GripperConfig, geometry::Shape, hand::HandSim};
///
/// let config = GripperConfig::default_config()?;
/// let far = Shape::Circle { centre: (0.5, -0.5), radius: 0.01 };
/// let mut hand = HandSim::new(&config, far, 0.5, Point2::origin())?;
/// // Closing on empty space fails: -50, and the fingers touch nothing.
/// let outcome = perform(&mut hand, GraspAction::Grasp, &ActionParams::default(), (0.5, -0.5))?;
/// assert_eq!((outcome.grasp_success, outcome.reward), (Some(false), -50.0));
/// assert_eq!(outcome.max_force, 0.0);
/// # Ok::<(), pomdp_gripper::Error>(())
/// ```
pub fn perform(
    hand: &mut HandSim,
    action: GraspAction,
    params: &ActionParams,
    object_centre: (f64, f64),
) -> Result<ActionOutcome> {
    let straight = |dx: f64, dy: f64| Vector2::new(dx, dy) * params.step;
    let motion = match action {
        GraspAction::Right => Some(hand.move_base(straight(1.0, 0.0))?),
        GraspAction::Left => Some(hand.move_base(straight(-1.0, 0.0))?),
        GraspAction::Up => Some(hand.move_base(straight(0.0, 1.0))?),
        GraspAction::Down => Some(hand.move_base(straight(0.0, -1.0))?),
        GraspAction::TraceDown | GraspAction::TraceUp => {
            let (th1, th2) = hand.right().equilibrium().theta;
            let sign = if action == GraspAction::TraceDown { 1.0 } else { -1.0 };
            let direction = sign * t(th1 + th2);
            let phi2 = hand.right().rest().1;
            Some(hand.move_until(direction * params.max_trace, |h, travelled| {
                travelled >= params.min_trace
                    && (h.right().equilibrium().theta.1 - phi2).abs() <= params.rest_tolerance_deg.to_radians()
            })?)
        }
        GraspAction::Grasp => None,
    };
    Ok(match motion {
        Some(m) => ActionOutcome {
            label: hand.label(),
            reward: params.motion_reward
                + if m.stopped_by_force {
                    params.force_stop_reward
                } else {
                    0.0
                },
            travelled: m.travelled,
            stopped_by_force: m.stopped_by_force,
            max_force: m.max_force,
            grasp_success: None,
        },
        None => {
            let success = hand.grasp(object_centre)?;
            ActionOutcome {
                label: hand.label(),
                reward: if success {
                    params.grasp_success_reward
                } else {
                    params.grasp_failure_reward
                },
                travelled: 0.0,
                stopped_by_force: false,
                max_force: hand.max_force(),
                grasp_success: Some(success),
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::GripperConfig;
    use crate::geometry::Shape;
    use crate::states::ContactState;
    use nalgebra::Point2;

    fn config() -> GripperConfig {
        GripperConfig::default_config().unwrap()
    }

    #[test]
    fn free_motions_cost_one_and_travel_their_length() {
        let c = config();
        let far = Shape::Circle {
            centre: (0.5, -0.5),
            radius: 0.01,
        };
        let p = ActionParams::default().check().unwrap();
        for action in [
            GraspAction::Right,
            GraspAction::Left,
            GraspAction::Up,
            GraspAction::Down,
        ] {
            let mut hand = HandSim::new(&c, far.clone(), 0.5, Point2::origin()).unwrap();
            let o = perform(&mut hand, action, &p, (0.5, -0.5)).unwrap();
            assert_eq!(o.reward, -1.0);
            assert!((o.travelled - 0.005).abs() < 1e-12, "{action:?}: {}", o.travelled);
            assert_eq!(o.label.state, ContactState::NoContact);
        }
        // Without contact theta2 stays at rest: a trace stops after its
        // minimum travel.
        let mut hand = HandSim::new(&c, far, 0.5, Point2::origin()).unwrap();
        let o = perform(&mut hand, GraspAction::TraceDown, &p, (0.5, -0.5)).unwrap();
        assert!((o.travelled - 0.002).abs() < 0.25e-3 + 1e-12, "{}", o.travelled);
    }

    #[test]
    fn pushing_into_a_block_is_stopped_and_penalised_and_grasping_air_fails() {
        let c = config();
        let block = crate::hand::tests::block_below_the_tips(&c);
        let centre = block.bounding_circle().0;
        // A long push: the compliant fingers take over 20 mm to reach Fmax.
        let p = ActionParams {
            step: 0.04,
            ..ActionParams::default()
        };
        let mut hand = HandSim::new(&c, block, 0.5, Point2::origin()).unwrap();
        let o = perform(&mut hand, GraspAction::Down, &p, (centre.x, centre.y)).unwrap();
        assert!(o.stopped_by_force);
        assert_eq!(o.reward, -11.0);
        assert!(o.label.state != ContactState::NoContact);
        let far = Shape::Circle {
            centre: (0.5, -0.5),
            radius: 0.01,
        };
        let mut hand = HandSim::new(&c, far, 0.5, Point2::origin()).unwrap();
        let o = perform(&mut hand, GraspAction::Grasp, &p, (0.5, -0.5)).unwrap();
        assert_eq!((o.grasp_success, o.reward), (Some(false), -50.0));
    }
}
