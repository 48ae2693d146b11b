//! `pomdp grasp ...`: the compliant-gripper domain.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use pomdp_gripper::{ContactState, DEFAULT_CONFIG, GripperConfig, GripperParams, ObservationModel};

#[derive(Args)]
pub struct GraspArgs {
    #[command(subcommand)]
    pub command: GraspCommand,
}

#[derive(Subcommand)]
pub enum GraspCommand {
    /// Derive the discrete observation model P(o|s) from the finger statics.
    ObservationModel(ObservationModelArgs),
}

#[derive(Args)]
pub struct ObservationModelArgs {
    /// Gripper configuration (RON); the embedded default when absent.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Write `state,observation,theta1_deg,theta2_deg,p` rows here.
    #[arg(long)]
    pub csv: Option<PathBuf>,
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
    }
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
                    let (t1, t2) = config.cell_centre(i, j);
                    let _ = writeln!(
                        out,
                        "{},{},{},{},{:e}",
                        state.number(),
                        i * config.n2 + j,
                        t1.to_degrees(),
                        t2.to_degrees(),
                        model.prob(s, i, j)
                    );
                }
            }
        }
        std::fs::write(path, out).with_context(|| format!("cannot write {}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    if args.json {
        let states: Vec<serde_json::Value> = model
            .states
            .iter()
            .zip(&model.mass_inside)
            .map(|(s, m)| serde_json::json!({"state": s.number(), "name": s.name(), "mass_inside_grid": m}))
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
            println!("{:>5}  {:<20}  {m:.6}", s.number(), s.name());
        }
        if ContactState::ALL.len() != model.states.len() {
            println!("(refined states)");
        }
    }
    Ok(())
}
