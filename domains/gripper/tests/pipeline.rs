//! The grasp pipeline end to end on a small configuration: the position
//! model's POMDP policy grasps far more often than the scripted descent on
//! the same seeded scenes, which the paper's model never did.

use pomdp_core::Check;
use pomdp_gripper::pipeline::{NoProgress, PipelineOptions, prepare, run_suite};
use pomdp_gripper::{DEFAULT_CONFIG, GripperConfig, GripperParams, SensorSuite};
use pomdp_solvers::{SolverKind, SolverSettings};

/// The default configuration with objects at most 20 mm off-centre, a grid
/// to match, three samples per row and 60 trial scenes.
fn small_config() -> GripperConfig {
    let mut text = DEFAULT_CONFIG.to_string();
    for (from, to) in [
        ("offset_x: (-0.040, 0.040)", "offset_x: (-0.020, 0.020)"),
        ("x: (-0.060, 0.060)", "x: (-0.030, 0.030)"),
        (
            "min_samples: 20,\n        walk_length",
            "min_samples: 3,\n        walk_length",
        ),
        ("episodes: 300", "episodes: 60"),
    ] {
        assert!(text.contains(from), "the default configuration has no `{from}`");
        text = text.replace(from, to);
    }
    GripperParams::from_ron(&text, "small.ron").unwrap().check().unwrap()
}

#[test]
fn the_position_policy_beats_the_scripted_descent_by_a_significant_margin() {
    let config = small_config();
    let options = PipelineOptions {
        solvers: vec![SolverSettings::new(SolverKind::Qmdp)],
        ..PipelineOptions::from_config(&config).unwrap()
    }
    .check()
    .unwrap();
    let prepared = prepare(&config, &options, &NoProgress).unwrap();
    let run = run_suite(&prepared, SensorSuite::JointAngles, &options, &NoProgress).unwrap();
    let row = |name: &str| run.rows.iter().find(|r| r.trials.name == name).unwrap();
    let (qmdp, scripted, oracle) = (row("qmdp"), row("scripted-descent"), row("oracle"));
    assert_eq!(qmdp.trials.episodes, 60);
    // Non-overlapping 95 % Wilson intervals on the same 60 scenes.
    assert!(
        qmdp.trials.ci95.0 > scripted.trials.ci95.1,
        "qmdp {:?} vs scripted {:?}",
        qmdp.trials,
        scripted.trials
    );
    // The oracle is the ceiling of every policy on these scenes.
    assert!(oracle.trials.successes >= qmdp.trials.successes);
    // The model's own return is reported beside the simulator's.
    assert!(qmdp.model_return.is_some() && scripted.model_return.is_none());
    // Every row of the estimate holds its samples.
    let pomdp_gripper::pipeline::Estimate::Position { exploration, .. } = &prepared.estimate else {
        panic!("the default model is the position model");
    };
    assert!(exploration.short_rows().is_empty(), "{:?}", exploration.short_rows());
}
