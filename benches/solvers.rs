//! Solver benchmarks: one point-based backup sweep on Hallway2 and TagAvoid,
//! and QMDP and FIB to convergence on TagAvoid.
//!
//! Run with `cargo bench --bench solvers`. They need the shared corpus
//! (`POMDP_CORPUS` or `../shared/pomdp-files`); without it they are skipped.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use pomdp_core::corpus::corpus_file;
use pomdp_core::{Pomdp, load_model};
use pomdp_solvers::backup::PointBackup;
use pomdp_solvers::{Budget, Fib, Horizon, Perseus, PerseusParams, Qmdp, Solver, StepOutcome, sweep};

fn corpus_model(name: &str) -> Option<Pomdp> {
    let path = corpus_file(name)?;
    Some(load_model(&path).expect("corpus file parses").model)
}

fn backup_sweeps(c: &mut Criterion) {
    let mut group = c.benchmark_group("backup sweep");
    group.sample_size(10);
    for name in ["sarsop-Hallway2.pomdp", "sarsop-TagAvoid.pomdp"] {
        let Some(model) = corpus_model(name) else {
            eprintln!("corpus not found: skipping {name}");
            continue;
        };
        // A realistic value function: Perseus after 30 stages, over its
        // 1000 sampled beliefs.
        let config = PerseusParams::default().check().expect("valid parameters");
        let mut perseus = Perseus::new(&model, config, Horizon::Infinite).expect("Perseus starts");
        for _ in 0..30 {
            if perseus.step(&Budget::unlimited()).expect("stage runs") == StepOutcome::Converged {
                break;
            }
        }
        let alphas = perseus.policy().alphas;
        let beliefs = perseus.beliefs().to_vec();
        let backup = PointBackup::new(&model);
        let label = format!("{name}: {} beliefs, {} vectors", beliefs.len(), alphas.len());
        group.bench_function(label, |b| {
            b.iter(|| sweep(&backup, black_box(&beliefs), &alphas, true, &Budget::unlimited()))
        });
    }
    group.finish();
}

fn run_to_convergence(solver: &mut dyn Solver) {
    while solver.step(&Budget::unlimited()).expect("step runs") == StepOutcome::Continue {}
}

fn mdp_bounds(c: &mut Criterion) {
    let Some(model) = corpus_model("sarsop-TagAvoid.pomdp") else {
        eprintln!("corpus not found: skipping QMDP and FIB on TagAvoid");
        return;
    };
    let mut group = c.benchmark_group("TagAvoid bounds to precision 1e-3");
    group.sample_size(10);
    group.bench_function("qmdp", |b| {
        b.iter(|| {
            let mut q = Qmdp::new(&model, model.start_belief(), Horizon::Infinite, 1e-3).expect("valid");
            run_to_convergence(&mut q);
            q.status().upper
        })
    });
    group.bench_function("fib", |b| {
        b.iter(|| {
            let mut f = Fib::new(&model, model.start_belief(), Horizon::Infinite, 1e-3).expect("valid");
            run_to_convergence(&mut f);
            f.status().upper
        })
    });
    group.finish();
}

criterion_group!(benches, backup_sweeps, mdp_bounds);
criterion_main!(benches);
