//! `pomdp grasp ...`: the compliant-gripper domain.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use pomdp_gripper::{
    DEFAULT_CONFIG, GripperConfig, GripperParams, ObservationModel, PadNoise, SensorSuite, SuiteObservations,
};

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
}

#[derive(Args)]
pub struct DistinguishabilityArgs {
    /// Gripper configuration (RON); the embedded default when absent.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Sensor suite: joints, joints+pads or pads.
    #[arg(long, default_value = "joints")]
    pub suite: String,
    /// Contact-pad false-positive rate.
    #[arg(long, default_value_t = 0.05)]
    pub false_positive: f64,
    /// Contact-pad false-negative rate.
    #[arg(long, default_value_t = 0.1)]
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
pub fn load_config(path: Option<&PathBuf>) -> Result<GripperConfig> {
    let params = match path {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("cannot read {}", p.display()))?;
            GripperParams::from_ron(&text, &p.display().to_string())?
        }
        None => GripperParams::from_ron(DEFAULT_CONFIG, "<embedded default.ron>")?,
    };
    let config = params.check()?;
    for w in &config.warnings {
        eprintln!("warning: {w}");
    }
    Ok(config)
}

pub fn run(args: &GraspArgs) -> Result<()> {
    match &args.command {
        GraspCommand::ObservationModel(a) => observation_model(a),
        GraspCommand::Distinguishability(a) => distinguishability(a),
    }
}

fn distinguishability(args: &DistinguishabilityArgs) -> Result<()> {
    let config = load_config(args.config.as_ref())?;
    let noise = PadNoise {
        false_positive: args.false_positive,
        false_negative: args.false_negative,
    };
    let suite = SensorSuite::from_name(&args.suite, noise)?;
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
        std::fs::write(path, out).with_context(|| format!("cannot write {}", path.display()))?;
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
