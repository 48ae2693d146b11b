//! Longer runs against SARSOP's 60-second lower bounds (the corpus's
//! `REFERENCE.md`). Each run is capped by a number of Perseus stages, not
//! by time, so that it ends the same way on any machine. Ignored by default
//! (each takes a few seconds in release, far more unoptimised); run with
//! `cargo test --release -p pomdp-solvers --test integration reference_runs -- --ignored`.

use pomdp_core::load_model;
use pomdp_solvers::SolverKind;

use crate::common::{reference_corpus, run_default};

/// Within `stages` Perseus stages, Perseus reaches 85% of SARSOP's
/// 60-s lower bound (for a negative bound: at most 15% of its magnitude
/// below it).
fn reaches_85_percent(file: &str, stages: usize) {
    let Some((dir, rows)) = reference_corpus() else {
        return;
    };
    let reference = rows.iter().find(|r| r.file == file).expect("a reference row").lower;
    let target = reference - 0.15 * reference.abs();
    let model = load_model(dir.join(file)).unwrap().model;
    let s = run_default(SolverKind::Perseus, &model, stages, None);
    let lower = s.report.lower_bound.unwrap();
    println!(
        "{file}: lower {lower} after {} stages ({:.1} s); reference {reference}, target {target}",
        s.report.iterations, s.report.seconds
    );
    assert!(lower >= target, "{file}: {lower} < {target}");
}

// The caps are about twice the stages the target took when they were set
// (41 on Hallway2, 106 on TagAvoid).

#[test]
#[ignore = "long run; use --ignored"]
fn hallway2_reaches_85_percent_of_the_reference() {
    reaches_85_percent("sarsop-Hallway2.pomdp", 80);
}

#[test]
#[ignore = "long run; use --ignored"]
fn tag_avoid_reaches_85_percent_of_the_reference() {
    reaches_85_percent("sarsop-TagAvoid.pomdp", 200);
}
