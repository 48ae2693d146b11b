//! A robot localises itself in a small maze and drives to a goal, a model
//! written with the builder's closures.
//!
//! The robot knows the map but not where it starts (uniformly on any free
//! cell but the goal). Each move goes the intended way with probability
//! 0.8 and slips to either side with 0.1; a move into a wall stays put, so
//! a move between two walls lands on its own cell two or three ways, and
//! the builder sums them. After each move it senses which of its four
//! neighbours are walls: right with probability 0.9, else one of the four
//! patterns that differ in one wall. A step costs 1, reaching the goal
//! pays 10 (an `R(s, a, s')` reward) and ends the episode (a terminal
//! state). Discount 0.95.
//!
//! Run with `cargo run --release --example grid_localisation`.

use std::time::Duration;

use pomdp_core::{Check, EvaluationParams, Pomdp, PomdpBuilder, evaluate};
use pomdp_solvers::{Horizon, Hsvi, HsviParams, Termination, solve};

const MAP: [&str; 6] = ["#######", "#.....#", "#.#.#.#", "#.....#", "#.#G#.#", "#######"];

/// North, east, south, west, as (column, row) steps; rows grow southward.
const MOVES: [(i64, i64); 4] = [(0, -1), (1, 0), (0, 1), (-1, 0)];

/// The maze's free cells, in reading order, and the goal's index among them.
fn cells() -> (Vec<(i64, i64)>, usize) {
    let mut cells = Vec::new();
    let mut goal = 0;
    for (y, row) in MAP.iter().enumerate() {
        for (x, c) in row.chars().enumerate() {
            if c != '#' {
                if c == 'G' {
                    goal = cells.len();
                }
                cells.push((x as i64, y as i64));
            }
        }
    }
    (cells, goal)
}

fn is_wall((x, y): (i64, i64)) -> bool {
    MAP.get(y as usize)
        .and_then(|row| row.as_bytes().get(x as usize))
        .is_none_or(|&c| c == b'#')
}

/// The model, and how many transition entries the builder summed.
pub fn maze() -> pomdp_core::Result<(Pomdp, Vec<String>)> {
    let (cells, goal) = cells();
    let index = |cell: (i64, i64)| cells.iter().position(|&c| c == cell);
    let step = |s: usize, m: usize| {
        let (x, y) = cells[s];
        let (dx, dy) = MOVES[m];
        index((x + dx, y + dy)).unwrap_or(s)
    };
    let walls = |s: usize| -> usize {
        let (x, y) = cells[s];
        (0..4)
            .filter(|&m| is_wall((x + MOVES[m].0, y + MOVES[m].1)))
            .map(|m| 1 << m)
            .sum()
    };
    let states: Vec<String> = cells.iter().map(|(x, y)| format!("x{x}y{y}")).collect();
    let others = (0..cells.len()).filter(|&s| s != goal);
    let start: Vec<(usize, f64)> = others.map(|s| (s, 1.0 / (cells.len() - 1) as f64)).collect();
    let built = PomdpBuilder::new(
        states,
        ["north", "east", "south", "west"],
        (0..16).map(|m| format!("walls{m}")),
    )
    .discount(0.95)
    .start(start)
    .transitions_from(|s, a| {
        [
            (step(s, a), 0.8),
            (step(s, (a + 1) % 4), 0.1),
            (step(s, (a + 3) % 4), 0.1),
        ]
    })
    .shared_observations_from(|s2| {
        let truth = walls(s2);
        let mut o = vec![(truth, 0.9)];
        o.extend((0..4).map(|bit| (truth ^ (1 << bit), 0.025)));
        o
    })
    .rewards_from(|_, _| -1.0)
    .transition_rewards_from(move |s, _, s2| if s2 == goal && s != goal { 10.0 } else { 0.0 })
    .terminal(goal)
    .build()?;
    Ok((built.model, built.warnings))
}

/// Builds, solves and simulates the maze.
pub fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (model, warnings) = maze()?;
    for w in &warnings {
        println!("builder: {w}");
    }
    let mut solver = Hsvi::new(&model, HsviParams::default().check()?, Horizon::Infinite)?;
    let rule = Termination {
        target_gap: Some(0.05),
        max_iterations: Some(2000),
        time_limit: Some(Duration::from_secs(30)),
        ..Termination::default()
    }
    .check()?;
    let solution = solve(&mut solver, &rule, &mut [])?;
    let r = &solution.report;
    let lower = r.lower_bound.ok_or("no lower bound")?;
    let upper = r.upper_bound.ok_or("no upper bound")?;
    println!(
        "{} states; HSVI bounds at b0: [{lower:.3}, {upper:.3}] after {} trials ({:?})",
        model.num_states(),
        r.iterations,
        r.stop_reason
    );
    let params = EvaluationParams {
        episodes: 2000,
        horizon: 200,
        seed: 1,
    }
    .check()?;
    let report = evaluate(&model, &solution.policy, &params)?;
    println!(
        "simulated return: {:.3} [{:.3}, {:.3}]",
        report.mean, report.ci95.0, report.ci95.1
    );
    // The policy earns its lower bound, within Monte Carlo error.
    assert!(lower <= upper && report.mean + 3.0 * report.stderr >= lower);
    // Reaching the goal pays: the policy does better than wandering
    // forever at -1 a step, -1 / (1 - 0.95) = -20.
    assert!(report.mean > -20.0);
    Ok(())
}
