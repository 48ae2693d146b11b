//! Solver benchmarks: one point-based backup sweep on Hallway2 and TagAvoid,
//! QMDP and FIB to convergence on TagAvoid, and HSVI: RockSample[5,5] to
//! convergence, a fixed number of trials on Hallway and Tag, and FIB on
//! RockSample[7,8], each on 1 and 2 threads. The memory-relevant
//! structures: HSVI's trials on RockSample[7,8] with its tree held to a
//! few MiB (dropping and recomputing beliefs) against unheld, and its
//! policy's best action with restricted vectors against the same vectors
//! spelled out over every state.
//!
//! Run with `cargo bench --bench solvers`. The corpus benchmarks need the
//! shared corpus (`POMDP_CORPUS` or `../shared/pomdp-files`); without it
//! they are skipped.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use pomdp_classic::rocksample::RockSampleParams;
use pomdp_classic::tag::TagParams;
use pomdp_core::corpus::corpus_file;
use pomdp_core::{Pomdp, load_model};
use pomdp_solvers::backup::PointBackup;
use pomdp_solvers::structure::ObservationSupport;
use pomdp_solvers::{
    AlphaSet, Budget, Check, Fib, Horizon, Hsvi, HsviParams, Perseus, PerseusParams, Qmdp, Solver, StepOutcome, sweep,
};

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
        perseus.init(&Budget::unlimited()).expect("Perseus samples its beliefs");
        for _ in 0..30 {
            if perseus.step(&Budget::unlimited()).expect("stage runs") == StepOutcome::Converged {
                break;
            }
        }
        let alphas = perseus.policy().alphas;
        let beliefs = perseus.beliefs().to_vec();
        let backup = PointBackup::new(&model).expect("the support is indexed");
        let label = format!("{name}: {} beliefs, {} vectors", beliefs.len(), alphas.len());
        group.bench_function(label, |b| {
            b.iter(|| sweep(&backup, black_box(&beliefs), &alphas, true, &Budget::unlimited()).unwrap())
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

/// Runs `f` on a pool of `threads` threads.
fn on_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool")
        .install(f)
}

/// `trials` HSVI trials (solver steps) from scratch.
/// HSVI after `trials` trials with its tree held to `tree_memory_mib`.
fn hsvi_held(model: &Pomdp, trials: usize, tree_memory_mib: usize) -> Hsvi<'_> {
    let params = HsviParams {
        tree_memory_mib,
        ..HsviParams::default()
    };
    let mut solver = Hsvi::new(model, params.check().expect("valid"), Horizon::Infinite).expect("starts");
    solver.init(&Budget::unlimited()).expect("the set-up runs");
    for _ in 0..trials {
        if solver.step(&Budget::unlimited()).expect("trial runs") == StepOutcome::Converged {
            break;
        }
    }
    solver
}

fn hsvi_memory(c: &mut Criterion) {
    let mut group = c.benchmark_group("hsvi memory");
    group.sample_size(10);
    let rs78 = RockSampleParams::new(7, 8).build().expect("RockSample[7,8]");
    // 200 trials grow the tree to about 120 MB: held to 16 MiB it drops
    // its beliefs several times.
    for mib in [4096, 16] {
        group.bench_function(format!("RockSample[7,8]: 200 trials, tree held to {mib} MiB"), |b| {
            b.iter(|| hsvi_held(&rs78, 200, mib).status().lower)
        });
    }
    // The observation support that FIB and the tree share: 12 545 end
    // states, one table per distinct observation matrix (9 of 13 actions).
    group.bench_function("observation support of RockSample[7,8]", |b| {
        b.iter(|| ObservationSupport::new(black_box(&rs78)).expect("indexed").num_tables())
    });
    let policy = hsvi_held(&rs78, 200, 4096).policy();
    let restricted = policy.alphas;
    let full = AlphaSet::from_vectors(
        restricted.num_states(),
        restricted.iter().map(|(a, v)| (a, v.into_owned())),
    )
    .expect("the same vectors");
    let b0 = rs78.start_belief();
    for (label, set) in [("restricted", &restricted), ("spelled out", &full)] {
        group.bench_function(format!("best of {} vectors at b0, {label}", set.len()), |b| {
            b.iter(|| set.best(black_box(&b0)))
        });
    }
    group.finish();
}

fn hsvi_trials(model: &Pomdp, trials: usize) -> Option<f64> {
    hsvi_held(model, trials, HsviParams::default().tree_memory_mib)
        .status()
        .lower
}

fn hsvi(c: &mut Criterion) {
    let mut group = c.benchmark_group("hsvi");
    group.sample_size(10);
    let rs55 = RockSampleParams::new(5, 5).build().expect("RockSample[5,5]");
    group.bench_function("RockSample[5,5] to precision 1e-3", |b| {
        b.iter(|| hsvi_trials(&rs55, usize::MAX))
    });
    let tag = TagParams::default().build().expect("Tag");
    let mut problems = vec![("Tag", tag, 100)];
    if let Some(hallway) = corpus_model("sarsop-Hallway.pomdp") {
        problems.push(("Hallway", hallway, 50));
    } else {
        eprintln!("corpus not found: skipping HSVI on Hallway");
    }
    for (name, model, trials) in &problems {
        for threads in [1, 2] {
            group.bench_function(format!("{name}: {trials} trials, {threads} threads"), |b| {
                b.iter(|| on_threads(threads, || hsvi_trials(model, *trials)))
            });
        }
    }
    let rs78 = RockSampleParams::new(7, 8).build().expect("RockSample[7,8]");
    for threads in [1, 2] {
        group.bench_function(format!("FIB corners of RockSample[7,8], {threads} threads"), |b| {
            b.iter(|| {
                on_threads(threads, || {
                    let mut f = Fib::new(&rs78, rs78.start_belief(), Horizon::Infinite, 1e-3).expect("valid");
                    run_to_convergence(&mut f);
                    f.status().upper
                })
            })
        });
    }
    group.finish();
}

criterion_group!(benches, backup_sweeps, mdp_bounds, hsvi, hsvi_memory);
criterion_main!(benches);
