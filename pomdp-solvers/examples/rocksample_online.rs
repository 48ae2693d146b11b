//! POMCP on RockSample as a simulator: the throughput of online planning
//! on a domain written as code rather than tables.
//!
//! RockSample[7,8] with the published sensor (half-efficiency distance
//! 20) and the rule that an illegal move or sample costs -100 and leaves
//! the rover in place, stepped by `RockSample::simulator`. POMCP plans
//! with random rollouts on a 4 096-particle belief, one episode after
//! another on one thread, for at most 90 steps each; the example prints
//! the mean discounted return and the simulations per second of planning.
//!
//! Run with `cargo run --release -p pomdp-solvers --example
//! rocksample_online -- SECONDS EPISODES` (defaults 0.1 and 20).

use pomdp_classic::rocksample::RockSampleParams;
use pomdp_core::{Check, ParticleFilter, run_episode};
use pomdp_solvers::online::{PlanningAgent, Pomcp, PomcpParams, StepBudget};

/// What [`run`] measured.
pub struct Throughput {
    /// Each episode's discounted return.
    pub returns: Vec<f64>,
    /// Simulations per second of planning.
    pub simulations_per_second: f64,
    /// Decisions over all episodes.
    pub decisions: u64,
    /// Simulations over all decisions.
    pub simulations: u64,
}

/// Runs `episodes` episodes of POMCP at `budget` per step.
pub fn run(budget: StepBudget, episodes: u64) -> Result<Throughput, Box<dyn std::error::Error>> {
    let problem = RockSampleParams {
        half_efficiency_distance: Some(20.0),
        illegal_actions_stay: true,
        ..RockSampleParams::new(7, 8)
    }
    .check()?;
    let sim = problem.simulator();
    let config = PomcpParams {
        budget,
        ..PomcpParams::default()
    }
    .check()?;
    let mut agent = PlanningAgent::new(&sim, ParticleFilter::new(4096)?, Pomcp::new(&sim, config));
    let returns = (0..episodes)
        .map(|e| run_episode(&sim, &mut agent, 90, &mut pomdp_core::seeded::stream(0, 7, e)))
        .collect::<Result<Vec<f64>, _>>()?;
    let totals = agent.totals();
    Ok(Throughput {
        returns,
        simulations_per_second: totals.simulations_per_second(),
        decisions: totals.decisions,
        simulations: totals.simulations,
    })
}

/// Reads the seconds per step and the episodes from the command line and
/// prints the return and the throughput.
pub fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let seconds: f64 = args.next().map_or(Ok(0.1), |a| a.parse())?;
    let episodes: u64 = args.next().map_or(Ok(20), |a| a.parse())?;
    let t = run(StepBudget::seconds(seconds)?, episodes)?;
    let n = t.returns.len() as f64;
    let mean = t.returns.iter().sum::<f64>() / n;
    let var = t.returns.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    println!("POMCP on the RockSample[7,8] simulator, {seconds} s a step, {episodes} episodes");
    println!("mean discounted return {mean:.3} ± {:.3}", (var / n).sqrt());
    println!(
        "{} decisions, {} simulations, {:.0} simulations per second of planning",
        t.decisions, t.simulations, t.simulations_per_second
    );
    Ok(())
}
