//! # pomdp-gripper
//!
//! The compliant two-finger gripper of the source paper ("Guiding Grasping
//! with Proprioception and Markov Models"): a planar gripper whose only
//! sensors are the joint angles of its compliant fingers. The crate holds
//! the configuration ([`config`]) and its one error type ([`error`]), the
//! kinematics and statics of a finger, the paper's fourteen contact states,
//! their feasibility at an observation, and the discrete observation model
//! `P(o | s)` derived from them. The conventions are those of
//! `gripper-model.md` (see `docs/grasp-domain.md`).
//!
//! It also holds the quasi-static simulator of the hand against a rigid
//! object ([`hand`], [`actions`]); the position-aware POMDP of where the
//! object lies relative to the hand ([`position_grid`], [`finger_readings`],
//! [`position_model`]) and its exploring-start estimate ([`exploration`]);
//! the paper's 14-state model's estimate ([`estimation`], [`builder`]); the
//! controllers that the trials compare ([`controllers`]); closed-loop trials
//! in the simulator ([`trials`]); and the whole offline pipeline
//! ([`pipeline`]).
//!
//! ```
//! use pomdp_gripper::{GripperConfig, ObservationModel};
//!
//! let config = GripperConfig::default_config()?;
//! let model = ObservationModel::build(&config);
//! assert_eq!(model.probs.len(), 14);
//! assert_eq!(model.num_observations(), 900);
//! let row_sum: f64 = model.probs[4].iter().sum();
//! assert!((row_sum - 1.0).abs() < 1e-12);
//!
//! // One simulated action: the hand moves 5 mm down, far from an object.
//! use pomdp_gripper::{actions::perform, geometry::Shape, hand::HandSim, GraspAction};
//! let far = Shape::Circle { centre: (0.5, -0.5), radius: 0.01 };
//! let mut hand = HandSim::new(&config, far, 0.5, nalgebra::Point2::origin())?;
//! let outcome = perform(&mut hand, GraspAction::Down, &config.params.actions, (0.5, -0.5))?;
//! assert_eq!(outcome.reward, -1.0);
//! # Ok::<(), pomdp_gripper::Error>(())
//! ```

pub mod actions;
pub mod builder;
pub mod config;
pub mod controllers;
pub mod equilibrium;
pub mod error;
pub mod estimation;
pub mod exploration;
pub mod feasibility;
pub mod finger_readings;
pub mod geometry;
pub mod hand;
pub mod kinematics;
pub mod observation;
pub mod pipeline;
pub mod position_grid;
pub mod position_model;
pub mod scene;
pub mod sensors;
pub mod sim;
pub mod states;
pub mod trials;

pub use builder::{GraspDynamics, build_pomdp};
pub use config::{DEFAULT_CONFIG, GripperConfig, GripperParams, ObservationGrid};
pub use error::{Error, Result};
pub use feasibility::{Feasibility, Interval};
pub use kinematics::{ContactPoint, Finger, FingerPose};
pub use observation::ObservationModel;
pub use sensors::{PADS, PadNoise, SensorSuite, SuiteKind, SuiteObservations};
pub use states::{ContactState, GraspAction, GraspState};
