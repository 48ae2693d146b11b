//! `pomdp grasp ...`: the compliant-gripper domain.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use pomdp_gripper::{GripperConfig, ObservationModel, PadNoise, SuiteKind, SuiteObservations};

use crate::cli::{check_grasp_sizes, count, limits, load_grasp_params, pad_rate, seed_grasp_params};
use crate::output::{Files, write_file};

/// The inputs and outputs of a grasp command with `--config`, checked
/// before any work: a figure's name (`--plot`) too.
fn check_files(config: Option<&PathBuf>, outputs: &[Option<&PathBuf>], plot: Option<&PathBuf>) -> Result<()> {
    let mut files = Files::new();
    if let Some(c) = config {
        files = files.input(c);
    }
    if let Some(p) = plot {
        crate::plots::check_figure_path(p)?;
    }
    for out in outputs.iter().chain([&plot]).flatten() {
        files = files.output(out);
    }
    files.check()
}

#[derive(Args)]
pub struct GraspArgs {
    #[command(subcommand)]
    pub command: GraspCommand,
}

#[derive(Subcommand)]
pub enum GraspCommand {
    /// Derive the discrete observation model P(o|s) from the finger statics.
    ObservationModel(ObservationModelArgs),
    /// For each true state, the expected posterior over states after one
    /// observation from a uniform prior (a 14 x 14 table).
    Distinguishability(DistinguishabilityArgs),
    /// Estimate Q(a) and R(s,a) of the paper's 14-state model by Monte
    /// Carlo simulation over scenes.
    Estimate(EstimateArgs),
    /// The offline pipeline: observation model, estimate, POMDP, solves,
    /// closed-loop trials against baselines, and a report.
    Run(super::grasp_pipeline::RunArgs),
    /// The pipeline for each sensor suite (joints, joints+pads, pads) on
    /// the same scenes.
    CompareSensors(super::grasp_pipeline::PipelineArgs),
    /// Redraw one trial episode of a finished run as a figure: the hand,
    /// the object, the contacts, the actions, the readings and the belief.
    Replay(super::grasp_pipeline::ReplayArgs),
}

#[derive(Args)]
pub struct EstimateArgs {
    /// Gripper configuration (RON); the embedded default when absent.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Number of simulated scenes, 1 to 50 000 [default: the
    /// configuration's, 2000].
    #[arg(long, value_parser = count(limits::SCENES))]
    pub scenes: Option<usize>,
    /// Steps per scene under the data-collection policy, 1 to 10 000, at
    /// most 10 000 000 over all scenes [default: the configuration's, 20].
    #[arg(long, value_parser = count(limits::EPISODE_LENGTH))]
    pub episode_length: Option<usize>,
    /// Seed of the scenes and the data policy [default: the configuration's].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Write the estimate (counts, seeds, scene distribution) as RON.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print a JSON summary.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args)]
pub struct DistinguishabilityArgs {
    /// Gripper configuration (RON); the embedded default when absent.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Sensor suite: joints, joints+pads or pads.
    #[arg(long, default_value = "joints")]
    pub suite: SuiteKind,
    /// Contact-pad false-positive rate, in [0, 1); checked for every suite.
    #[arg(long, default_value = "0.05", value_parser = pad_rate)]
    pub false_positive: f64,
    /// Contact-pad false-negative rate, in [0, 1); checked for every suite.
    #[arg(long, default_value = "0.1", value_parser = pad_rate)]
    pub false_negative: f64,
    /// Draw the table as a heat map (SVG).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Print the table as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args)]
pub struct ObservationModelArgs {
    /// Gripper configuration (RON); the embedded default when absent.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Write `state,observation,theta1_deg,theta2_deg,p` rows here.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Draw one heat map of P(o|s) per state (SVG).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Print a JSON summary on standard output.
    #[arg(long)]
    pub json: bool,
}

/// Reads and checks a gripper configuration, printing its warnings.
fn load_config(path: Option<&PathBuf>) -> Result<GripperConfig> {
    let config = load_grasp_params(path)?.check()?;
    for w in &config.warnings {
        eprintln!("warning: {w}");
    }
    Ok(config)
}

pub fn run(args: &GraspArgs) -> Result<()> {
    match &args.command {
        GraspCommand::ObservationModel(a) => observation_model(a),
        GraspCommand::Distinguishability(a) => distinguishability(a),
        GraspCommand::Estimate(a) => estimate(a),
        GraspCommand::Run(a) => super::grasp_pipeline::run(a),
        GraspCommand::CompareSensors(a) => super::grasp_pipeline::compare_sensors(a),
        GraspCommand::Replay(a) => super::grasp_pipeline::replay(a),
    }
}

fn estimate(args: &EstimateArgs) -> Result<()> {
    check_files(args.config.as_ref(), &[args.out.as_ref()], None)?;
    let mut params = load_grasp_params(args.config.as_ref())?;
    if let Some(n) = args.scenes {
        params.estimation.scenes = n;
    }
    if let Some(n) = args.episode_length {
        params.estimation.episode_length = n;
    }
    if let Some(s) = args.seed {
        seed_grasp_params(&mut params, s);
    }
    check_grasp_sizes(&params)?;
    let config = params.check()?;
    for w in &config.warnings {
        eprintln!("warning: {w}");
    }
    let params = &config.params.estimation;
    let started = std::time::Instant::now();
    let result =
        pomdp_gripper::estimation::estimate(&config, &config.params.scenes, &config.params.actions, params, &|_| {})?;
    let seconds = started.elapsed().as_secs_f64();
    if let Some(path) = &args.out {
        let text = ron::ser::to_string_pretty(&result, ron::ser::PrettyConfig::new().depth_limit(3))
            .context("cannot serialise the estimate")?;
        write_file(path, text.as_bytes())?;
        eprintln!("wrote {}", path.display());
    }
    let steps = result
        .counts
        .samples
        .iter()
        .flatten()
        .try_fold(0u64, |total, &n| total.checked_add(n))
        .context("the estimate counts more steps than a u64 holds")?;
    let analytic = ObservationModel::build(&config);
    let validation = pomdp_gripper::estimation::observation_validation(&result, &analytic);
    if args.json {
        let value = serde_json::json!({
            "scenes": params.scenes,
            "steps": steps,
            "seconds": seconds,
            "grasps": result.counts.grasps,
            "grasp_successes": result.counts.grasp_successes,
            "multiple_contacts": result.counts.multiple_contacts,
            "failures": result.counts.failures,
            "flagged_rows": result.flagged_rows.len(),
            // Empirical P(o|s) of the simulated readings against the analytic model.
            "observation_tv": validation
                .iter()
                .map(|&(state, n, tv)| serde_json::json!({"state": state, "readings": n, "total_variation": tv}))
                .collect::<Vec<_>>(),
        });
        println!("{}", serde_json::to_string(&value)?);
    } else {
        println!(
            "{} scenes, {steps} steps in {seconds:.1} s; {} of {} grasps held; {} steps with several contacts; {} failed steps; {} rows with fewer than {} samples",
            params.scenes,
            result.counts.grasp_successes,
            result.counts.grasps,
            result.counts.multiple_contacts,
            result.counts.failures,
            result.flagged_rows.len(),
            params.min_samples
        );
        println!("state  readings  TV(empirical P(o|s), analytic)");
        for (state, n, tv) in &validation {
            println!("{state:>5}  {n:>8}  {tv:.3}");
        }
    }
    Ok(())
}

fn distinguishability(args: &DistinguishabilityArgs) -> Result<()> {
    check_files(args.config.as_ref(), &[], args.plot.as_ref())?;
    // Checked for every suite, also those without pads, which ignore it.
    let noise = PadNoise {
        false_positive: args.false_positive,
        false_negative: args.false_negative,
    }
    .check()?;
    let config = load_config(args.config.as_ref())?;
    let suite = args.suite.with_noise(noise)?;
    let joints = ObservationModel::build(&config);
    let observations = SuiteObservations::new(&joints, suite);
    let table = observations.distinguishability();
    if let Some(path) = &args.plot {
        let labels: Vec<String> = joints
            .states
            .iter()
            .map(|s| format!("{} {}", s.contact.number(), s.label()))
            .collect();
        let title = format!("Expected posterior after one observation, suite {}", suite.name());
        crate::plots::distinguishability_map(&labels, &table, &title, path)?;
        eprintln!("wrote {}", path.display());
    }
    if args.json {
        let value = serde_json::json!({
            "suite": suite.name(),
            "states": joints.states.iter().map(|s| s.label()).collect::<Vec<_>>(),
            "table": table,
        });
        println!("{}", serde_json::to_string(&value)?);
        return Ok(());
    }
    println!(
        "suite {}: row = true state, column = expected posterior after one observation from a uniform prior",
        suite.name()
    );
    print!("{:<22}", "true state");
    for s in &joints.states {
        print!("{:>6}", s.contact.number());
    }
    println!();
    for (s, row) in joints.states.iter().zip(&table) {
        print!("{:>2} {:<19}", s.contact.number(), s.label());
        for p in row {
            print!("{:>6.3}", p);
        }
        println!();
    }
    let mean_truth = table.iter().enumerate().map(|(i, r)| r[i]).sum::<f64>() / table.len() as f64;
    println!("mean posterior of the true state: {mean_truth:.3}");
    Ok(())
}

fn observation_model(args: &ObservationModelArgs) -> Result<()> {
    check_files(args.config.as_ref(), &[args.csv.as_ref()], args.plot.as_ref())?;
    let config = load_config(args.config.as_ref())?;
    let started = std::time::Instant::now();
    let model = ObservationModel::build(&config);
    let seconds = started.elapsed().as_secs_f64();
    if let Some(path) = &args.csv {
        let mut out = String::from("state,observation,theta1_deg,theta2_deg,p\n");
        for (s, state) in model.states.iter().enumerate() {
            for i in 0..config.n1 {
                for j in 0..config.n2 {
                    let (t1, t2) = config.cell_centre_deg(i, j);
                    let _ = writeln!(
                        out,
                        "{},{},{},{},{:e}",
                        state.contact.number(),
                        i * config.n2 + j,
                        t1,
                        t2,
                        model.prob(s, i, j)
                    );
                }
            }
        }
        write_file(path, out.as_bytes())?;
        eprintln!("wrote {}", path.display());
    }
    if let Some(path) = &args.plot {
        crate::plots::observation_heatmaps(&config, &model, path)?;
        eprintln!("wrote {}", path.display());
    }
    if args.json {
        let states: Vec<serde_json::Value> = model
            .states
            .iter()
            .zip(&model.mass_inside)
            .map(|(s, m)| serde_json::json!({"state": s.contact.number(), "name": s.label(), "mass_inside_grid": m}))
            .collect();
        let value = serde_json::json!({
            "states": model.states.len(),
            "observations": model.num_observations(),
            "grid": [config.n1, config.n2],
            "seconds": seconds,
            "per_state": states,
            "warnings": config.warnings,
        });
        println!("{}", serde_json::to_string(&value)?);
    } else {
        println!(
            "{} states x {} observations ({} x {} cells), built in {:.3} s",
            model.states.len(),
            model.num_observations(),
            config.n1,
            config.n2,
            seconds
        );
        println!("state  name                  mass inside the grid");
        for (s, m) in model.states.iter().zip(&model.mass_inside) {
            println!("{:>5}  {:<26}  {m:.6}", s.contact.number(), s.label());
        }
    }
    Ok(())
}
