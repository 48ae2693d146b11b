//! The examples in `examples/` run, with their own checks, as part of the
//! test suite.

#[path = "../examples/light_dark.rs"]
mod light_dark;

#[test]
fn light_dark_runs() {
    light_dark::main().unwrap();
}

// `main` is the example's entry point, unused here.
#[allow(dead_code)]
#[path = "../examples/rocksample_online.rs"]
mod rocksample_online;

#[test]
fn rocksample_online_runs_and_counts_its_simulations() {
    let budget = pomdp_solvers::online::StepBudget::simulations(50).unwrap();
    let t = rocksample_online::run(budget, 2).unwrap();
    assert_eq!(t.returns.len(), 2);
    // Every decision ran its 50 simulations; an episode is 1 to 90 steps.
    assert!((2..=180).contains(&t.decisions), "{}", t.decisions);
    assert!(t.simulations_per_second > 0.0);
    // No return beats sampling all eight rocks at once and leaving (8 x 10
    // + 10) nor falls below 90 illegal steps at -100.
    assert!(
        t.returns.iter().all(|r| (-2000.0..=90.0).contains(r)),
        "{:?}",
        t.returns
    );
}
