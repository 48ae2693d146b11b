//! The grasp domain: building the default observation model (14 states, 900
//! cells), one simulated 30-mm trace along the distal link against a disc,
//! and a 40-scene Monte Carlo estimate. Run with `cargo bench --bench
//! gripper`; `RAYON_NUM_THREADS=1` for the one-core figures.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Point2, Vector2};
use pomdp_gripper::estimation::{EstimationParams, estimate};
use pomdp_gripper::geometry::Shape;
use pomdp_gripper::hand::HandSim;
use pomdp_gripper::scene::HandPose;
use pomdp_gripper::{GripperConfig, ObservationModel};

fn observation_model(c: &mut Criterion) {
    let config = GripperConfig::default_config().expect("the default configuration is valid");
    let mut group = c.benchmark_group("grasp observation model");
    group.sample_size(10);
    group.bench_function("default, 14 x 900", |b| {
        b.iter(|| ObservationModel::build(black_box(&config)))
    });
    group.finish();
}

fn simulator(c: &mut Criterion) {
    let config = GripperConfig::default_config().expect("the default configuration is valid");
    let rest = HandPose::new(
        &config,
        Point2::origin(),
        (config.phi1, config.phi2),
        (config.phi1, config.phi2),
    );
    // A disc just under the right distal link: the push slides and rolls
    // the contact along the link, the simulator's dearest case.
    let disc = Shape::Circle {
        centre: (rest.right.tip.x + 0.025, rest.right.tip.y - 0.012),
        radius: 0.010,
    };
    let mut probe = HandSim::new(&config, disc.clone(), 0.6, Point2::origin()).expect("the scene is valid");
    probe.move_base(Vector2::new(0.0, -0.020)).expect("the push simulates");
    assert!(
        !probe.right().equilibrium().contacts.is_empty(),
        "the benchmark push must end in contact"
    );
    let mut group = c.benchmark_group("grasp simulator");
    group.sample_size(10);
    group.bench_function("20 mm down onto a disc under the distal link (80 increments)", |b| {
        b.iter(|| {
            let mut hand = HandSim::new(&config, disc.clone(), 0.6, Point2::origin()).expect("the scene is valid");
            black_box(hand.move_base(Vector2::new(0.0, -0.020)).expect("the push simulates"))
        })
    });
    let params = EstimationParams {
        scenes: 40,
        ..EstimationParams::default()
    };
    group.bench_function("estimate, 40 scenes of the default distribution", |b| {
        b.iter(|| {
            estimate(
                &config,
                &config.params.scenes,
                &config.params.actions,
                black_box(&params),
                &|_| {},
            )
        })
    });
    group.finish();
}

criterion_group!(benches, observation_model, simulator);
criterion_main!(benches);
