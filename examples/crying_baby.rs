//! The crying baby (Kochenderfer, Wheeler and Wray, "Algorithms for
//! Decision Making", 2022), built in code with `PomdpBuilder`, solved with
//! HSVI and checked by simulation.
//!
//! A baby is hungry or sated. Feeding makes it sated and costs 5; a sated
//! baby turns hungry with probability 0.1 a step; a hungry one stays hungry
//! until fed and costs 10 a step. It cries with probability 0.8 when hungry
//! and 0.1 when sated. Discount 0.9.
//!
//! Run with `cargo run --release --example crying_baby`.

use pomdp_core::{Belief, Check, EvaluationParams, Policy, Pomdp, PomdpBuilder, evaluate};
use pomdp_solvers::{Horizon, Hsvi, HsviParams, Termination, solve};

/// States, actions and observations, by index.
const HUNGRY: usize = 0;
const SATED: usize = 1;
const FEED: usize = 0;
const CRYING: usize = 0;

/// The model.
pub fn crying_baby() -> pomdp_core::Result<Pomdp> {
    let built = PomdpBuilder::new(["hungry", "sated"], ["feed", "ignore"], ["crying", "quiet"])
        .discount(0.9)
        .start([(SATED, 1.0)])
        .transitions_from(|s, a| match (s, a) {
            (_, FEED) => vec![(SATED, 1.0)],
            (HUNGRY, _) => vec![(HUNGRY, 1.0)],
            _ => vec![(HUNGRY, 0.1), (SATED, 0.9)],
        })
        // Crying depends on the state only: one matrix serves both actions.
        .shared_observations_from(|s2| {
            let cry = if s2 == HUNGRY { 0.8 } else { 0.1 };
            [(CRYING, cry), (1 - CRYING, 1.0 - cry)]
        })
        .rewards_from(|s, a| if s == HUNGRY { -10.0 } else { 0.0 } + if a == FEED { -5.0 } else { 0.0 })
        .build()?;
    Ok(built.model)
}

/// Solves the model and returns HSVI's bounds at the start and the
/// policy's simulated return with its 95 % interval.
pub fn main() -> Result<(), Box<dyn std::error::Error>> {
    let model = crying_baby()?;
    let mut solver = Hsvi::new(&model, HsviParams::default().check()?, Horizon::Infinite)?;
    let rule = Termination {
        target_gap: Some(1e-3),
        max_iterations: Some(10_000),
        ..Termination::default()
    }
    .check()?;
    let solution = solve(&mut solver, &rule, &mut [])?;
    let (lower, upper) = (
        solution.report.lower_bound.ok_or("no lower bound")?,
        solution.report.upper_bound.ok_or("no upper bound")?,
    );
    println!(
        "HSVI bounds at b0: [{lower:.4}, {upper:.4}] after {} trials",
        solution.report.iterations
    );

    // A baby surely hungry is fed; a baby surely sated is not.
    let policy = &solution.policy;
    let hungry = Belief::from_dense(&[1.0, 0.0])?;
    let sated = Belief::from_dense(&[0.0, 1.0])?;
    // The policy is deterministic; any generator serves.
    let mut rng = pomdp_core::seeded::stream(0, 0, 0);
    assert_eq!(policy.action(&hungry, &mut rng), FEED);
    assert_ne!(policy.action(&sated, &mut rng), FEED);

    let params = EvaluationParams {
        episodes: 2000,
        horizon: 100,
        seed: 1,
    }
    .check()?;
    let report = evaluate(&model, policy, &params)?;
    println!(
        "simulated return: {:.3} [{:.3}, {:.3}] over {} episodes",
        report.mean, report.ci95.0, report.ci95.1, report.episodes
    );
    // The policy earns its lower bound (truncation at 100 steps costs at
    // most 0.9^100 * 15 / 0.1, far below the interval).
    assert!(report.mean + 3.0 * report.stderr >= lower && lower <= upper);
    Ok(())
}
