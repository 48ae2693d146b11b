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

/// The expected discounted return over `horizon` steps of Tiger's optimal
/// (infinite-horizon, discount 0.95) policy from the uniform belief:
/// listen until two more readings point to one side than to the other,
/// then open the other door (the belief is then 0.97; the policy read off
/// the exact value function, 19.3714 at the uniform belief). Worked by
/// recursion over the tiger's side and the count difference.
pub fn tiger_optimal_return(horizon: usize) -> f64 {
    let gamma = 0.95;
    // value[side][diff + 2] with `t` steps to go, side 0 = tiger left,
    // diff = readings left minus readings right, in -2..=2.
    let mut value = [[0.0f64; 5]; 2];
    for _ in 0..horizon {
        let reset = 0.5 * (value[0][2] + value[1][2]);
        let mut next = [[0.0f64; 5]; 2];
        for side in 0..2 {
            for d in 0..5 {
                let diff = d as i32 - 2;
                next[side][d] = if diff.abs() >= 2 {
                    // Open the door away from the side the readings point to.
                    let safe = (diff > 0) == (side == 0);
                    (if safe { 10.0 } else { -100.0 }) + gamma * reset
                } else {
                    let hear_left = if side == 0 { 0.85 } else { 0.15 };
                    -1.0 + gamma * (hear_left * value[side][d + 1] + (1.0 - hear_left) * value[side][d - 1])
                };
            }
        }
        value = next;
    }
    0.5 * (value[0][2] + value[1][2])
}
