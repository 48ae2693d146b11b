//! Online planning throughput: one POMCP decision of 5 000 simulations
//! with random rollouts from the start of RockSample[7,8] (the published
//! sensor, half-efficiency distance 20, and the rule of the DESPOT
//! authors' code that an illegal move or sample costs -100 and leaves the
//! rover in place), on the explicit model and on its simulator
//! (`RockSample::simulator`), from the exact belief and from 4 096
//! particles. Simulations per second are 5 000 over the time per
//! iteration; docs/benchmarks.md compares them with the DESPOT authors'
//! POMCP.
//!
//! Run with `cargo bench --bench online`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use pomdp_classic::rocksample::RockSampleParams;
use pomdp_core::seeded::stream;
use pomdp_core::{BeliefFilter, Check, GenerativePomdp, ParticleFilter};
use pomdp_solvers::online::{Planner, Pomcp, PomcpParams, StepBudget};

const SIMULATIONS: usize = 5_000;

fn pomcp_decision(c: &mut Criterion) {
    let problem = RockSampleParams {
        half_efficiency_distance: Some(20.0),
        illegal_actions_stay: true,
        ..RockSampleParams::new(7, 8)
    }
    .check()
    .expect("a valid instance");
    let model = problem.build().expect("RockSample builds");
    let sim = problem.simulator();
    let config = PomcpParams {
        budget: StepBudget::simulations(SIMULATIONS).expect("a positive count"),
        ..PomcpParams::default()
    }
    .check()
    .expect("valid parameters");
    let mut filter = ParticleFilter::new(4096).expect("a positive count");
    let particles = filter
        .initial_belief(&sim, &mut stream(0, 0, 0))
        .expect("the start particles");
    let exact = model.start_belief();
    let mut group = c.benchmark_group(format!("POMCP decision, {SIMULATIONS} simulations, RockSample[7,8]"));
    group.sample_size(10);
    let mut planner = Pomcp::new(&model, config.clone());
    let mut rng = stream(1, 0, 0);
    group.bench_function("explicit model, exact belief", |b| {
        b.iter(|| planner.plan(black_box(&exact), &mut rng).expect("a plan"))
    });
    let mut planner = Pomcp::new(&model, config.clone());
    group.bench_function("explicit model, 4096 particles", |b| {
        b.iter(|| planner.plan(black_box(&particles), &mut rng).expect("a plan"))
    });
    let mut planner = Pomcp::new(&sim, config);
    assert_eq!(sim.num_actions(), model.num_actions());
    group.bench_function("simulator, 4096 particles", |b| {
        b.iter(|| planner.plan(black_box(&particles), &mut rng).expect("a plan"))
    });
    group.finish();
}

criterion_group!(benches, pomcp_decision);
criterion_main!(benches);
