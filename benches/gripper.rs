//! Building the default grasp observation model (14 states, 900 cells).
//! Run with `cargo bench --bench gripper`; `RAYON_NUM_THREADS=1` for the
//! one-core figure.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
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

criterion_group!(benches, observation_model);
criterion_main!(benches);
