//! Longer runs against the reference solver's 60-second lower bounds.
//! Ignored by default (each takes up to 30 s); run with
//! `cargo test --release -p pomdp-solvers --test reference_runs -- --ignored`.

use std::time::Duration;

use pomdp_core::corpus::{corpus_dir, reference_bounds};
use pomdp_core::load_model;
use pomdp_solvers::{Check, SolverConfig, SolverKind, Termination, solve};

/// Within 30 s, Perseus reaches 85% of the reference's 60-s lower bound
/// (for a negative bound: at most 15% of its magnitude below it).
fn reaches_85_percent(file: &str) {
    let (Some(dir), Some(rows)) = (corpus_dir(), reference_bounds()) else {
        println!("corpus not found; skipping");
        return;
    };
    let reference = rows.iter().find(|r| r.file == file).expect("a reference row").lower;
    let target = reference - 0.15 * reference.abs();
    let model = load_model(&dir.join(file)).unwrap().model;
    let mut solver = SolverConfig::default_for(SolverKind::Perseus)
        .unwrap()
        .build(&model, None)
        .unwrap();
    let termination = Termination {
        time_limit: Some(Duration::from_secs(30)),
        ..Default::default()
    }
    .check()
    .unwrap();
    let s = solve(solver.as_mut(), &termination, &mut []).unwrap();
    let lower = s.report.lower_bound.unwrap();
    println!(
        "{file}: lower {lower} after {:.1} s; reference {reference}, target {target}",
        s.report.seconds
    );
    assert!(lower >= target, "{file}: {lower} < {target}");
}

#[test]
#[ignore = "30-second run; use --ignored"]
fn hallway2_reaches_85_percent_of_the_reference() {
    reaches_85_percent("sarsop-Hallway2.pomdp");
}

#[test]
#[ignore = "30-second run; use --ignored"]
fn tag_avoid_reaches_85_percent_of_the_reference() {
    reaches_85_percent("sarsop-TagAvoid.pomdp");
}
