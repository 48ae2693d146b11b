//! What the topic modules share: solvers run with their default parameters
//! under an iteration cap (never the wall clock, so that a run ends the
//! same way on any machine), and the corpus with its table of SARSOP's
//! bounds.

use std::path::PathBuf;

use pomdp_classic::tiger::TigerParams;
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

/// The optimal `h`-step discounted value of Tiger at the uniform belief, by
/// dynamic programming over the beliefs listening reaches: after hearing
/// the tiger on the left `n` times more than on the right, the belief in
/// `tiger-left` is `1 / (1 + ((1 - q) / q)^n)`; opening a door resets it to
/// uniform (`n = 0`). Only `|n| <= h` is reachable in `h` steps.
pub fn tiger_finite_horizon_optimum(p: &TigerParams, h: usize) -> f64 {
    let q = p.listen_accuracy;
    let g = p.discount;
    let centre = h + 1;
    // v[centre + n] = V_t(n); the two outermost entries stay 0 and are
    // read only by beliefs that the remaining steps cannot reach.
    let mut v = vec![0.0; 2 * h + 3];
    for _ in 0..h {
        let mut next = vec![0.0; 2 * h + 3];
        for i in 1..=2 * h + 1 {
            let n = i as i32 - centre as i32;
            let left = 1.0 / (1.0 + ((1.0 - q) / q).powi(n));
            let hear_left = q * left + (1.0 - q) * (1.0 - left);
            let listen = p.listen_reward + g * (hear_left * v[i + 1] + (1.0 - hear_left) * v[i - 1]);
            let reset = g * v[centre];
            let open_left = left * p.tiger_reward + (1.0 - left) * p.treasure_reward + reset;
            let open_right = left * p.treasure_reward + (1.0 - left) * p.tiger_reward + reset;
            next[i] = listen.max(open_left).max(open_right);
        }
        v = next;
    }
    v[centre]
}
