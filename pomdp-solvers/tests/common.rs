//! What the topic modules share: solvers run with their default parameters
//! under an iteration cap (never the wall clock, so that a run ends the
//! same way on any machine), and the corpus with its table of SARSOP's
//! bounds.

use std::path::PathBuf;

use pomdp_core::corpus::{ReferenceBounds, corpus_dir, reference_bounds};
use pomdp_core::{Check, Pomdp};
use pomdp_solvers::{Solution, SolverConfig, SolverKind, Termination, TerminationRule, solve};

/// Stops after `max_iterations` iterations, or once the gap at b0 is at
/// most `target_gap` where one is given.
pub fn capped(max_iterations: usize, target_gap: Option<f64>) -> TerminationRule {
    Termination {
        max_iterations: Some(max_iterations),
        target_gap,
        ..Termination::default()
    }
    .check()
    .unwrap()
}

/// Runs the solver `kind` with its default parameters on the discounted
/// `model`, under [`capped`].
pub fn run_default(kind: SolverKind, model: &Pomdp, max_iterations: usize, target_gap: Option<f64>) -> Solution {
    let mut solver = SolverConfig::default_for(kind).unwrap().build(model, None).unwrap();
    solve(solver.as_mut(), &capped(max_iterations, target_gap), &mut []).unwrap()
}

/// The corpus folder and the rows of its `REFERENCE.md`, or `None` (with a
/// message saying the test skips) where either is missing.
pub fn reference_corpus() -> Option<(PathBuf, Vec<ReferenceBounds>)> {
    match (corpus_dir(), reference_bounds()) {
        (Some(dir), Some(rows)) => Some((dir, rows)),
        _ => {
            println!("corpus or REFERENCE.md not found (set POMDP_CORPUS); skipping");
            None
        }
    }
}
