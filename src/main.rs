//! `pomdp`: the command-line tool of the POMDP planning toolkit.

mod cli;
mod commands;
mod model_source;
mod output;
mod plots;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "pomdp", version, about = "Solve, evaluate and convert POMDP models", long_about = None)]
struct Cli {
    /// Worker threads for parallel work (episodes, solver sweeps), 1 to
    /// 1024; by default one per core. Seeded results do not depend on it.
    #[arg(long, global = true, value_name = "N", value_parser = cli::count(cli::limits::THREADS))]
    threads: Option<usize>,
    /// The most memory reading one model file (or generating a large
    /// `gen:` model) may take, by the reader's estimate, such as 512M or 8G
    /// (1M to 1P); a larger model is refused before it is allocated. By
    /// default half of the memory this process may use.
    #[arg(long, global = true, value_name = "SIZE", value_parser = cli::memory_budget)]
    memory_budget: Option<u64>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the sizes, discount, sparsity and warnings of a model.
    Info(commands::info::InfoArgs),
    /// Convert a model between `.pomdp` and `.ron`, chosen by extension.
    Convert(commands::convert::ConvertArgs),
    /// Evaluate a baseline policy by Monte Carlo simulation.
    Simulate(commands::simulate::SimulateArgs),
    /// Solve a model offline and write the policy.
    Solve(commands::solve::SolveArgs),
    /// Evaluate a policy file by Monte Carlo simulation.
    Evaluate(commands::evaluate::EvaluateArgs),
    /// Run every solver on every problem and write results.csv, results.md
    /// and bounds.svg.
    Bench(commands::bench::BenchArgs),
    /// Write a benchmark model built in code (tiger, tag, rocksample, random).
    Generate(commands::generate::GenerateArgs),
    /// The compliant-gripper grasp domain.
    Grasp(commands::grasp::GraspArgs),
}

/// Restores the default action of SIGPIPE, which the Rust runtime sets to
/// "ignore" before `main`: a write to a pipe whose reader has gone (`pomdp
/// info M | head -1`) then ends the process quietly, as it ends `cat` or
/// `grep` (status 141 in a shell), instead of failing with a broken-pipe
/// error or a panic in whatever print met it. Every output file is written
/// atomically (`output::write_file`), so an end at a print never leaves a
/// partial file.
fn default_sigpipe() {
    #[cfg(unix)]
    // SAFETY: `signal` with `SIG_DFL` installs no handler and touches no
    // memory; it runs before any other thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() -> ExitCode {
    default_sigpipe();
    // Usage errors (an unknown flag, a value outside a flag's range) exit
    // with status 2, as clap does; every other error with status 1.
    let cli = Cli::try_parse().unwrap_or_else(|e| cli::shown_usage_error(e).exit());
    cli::install_signal_handler();
    cli::use_memory_budget(cli.memory_budget);
    let result = cli::use_threads(cli.threads).and_then(|()| match cli.command {
        Command::Info(args) => commands::info::run(&args),
        Command::Convert(args) => commands::convert::run(&args),
        Command::Simulate(args) => commands::simulate::run(&args),
        Command::Solve(args) => commands::solve::run(&args),
        Command::Evaluate(args) => commands::evaluate::run(&args),
        Command::Bench(args) => commands::bench::run(&args),
        Command::Generate(args) => commands::generate::run(&args),
        Command::Grasp(args) => commands::grasp::run(&args),
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", cli::error_line(&e));
            ExitCode::FAILURE
        }
    }
}
