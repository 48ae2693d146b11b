//! `pomdp simulate`: Monte Carlo evaluation of a baseline policy.

use anyhow::{Context, Result, bail};
use clap::Args;
use pomdp_core::{FixedActionPolicy, Policy, RandomPolicy, evaluate};

use crate::model_source::{load, print_warnings};

#[derive(Args)]
pub struct SimulateArgs {
    /// Model file or `gen:NAME`.
    pub model: String,
    /// `random`, or `action:NAME` to always take one action.
    #[arg(long, default_value = "random")]
    pub policy: String,
    #[command(flatten)]
    pub run: super::episodes::EpisodeArgs,
    /// Print one JSON object on standard output.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &SimulateArgs) -> Result<()> {
    let loaded = load(&args.model)?;
    print_warnings(&loaded.warnings);
    let model = &loaded.model;
    let policy: Box<dyn Policy> = match args.policy.as_str() {
        "random" => Box::new(RandomPolicy::new(model)),
        p => match p.strip_prefix("action:") {
            Some(name) => Box::new(
                FixedActionPolicy::new(model, name)
                    .with_context(|| format!("actions are: {}", model.actions().as_slice().join(", ")))?,
            ),
            None => bail!(
                "unknown policy `{}`: expected `random` or `action:NAME`",
                crate::cli::shown(p)
            ),
        },
    };
    let params = args.run.params(model)?;
    let report = evaluate(model, policy.as_ref(), &params)?;
    if args.json {
        let mut value = serde_json::to_value(&report)?;
        value["model"] = loaded.label.into();
        println!("{}", serde_json::to_string(&value)?);
    } else {
        println!("model     {}", loaded.label);
        println!("policy    {}", report.policy);
        println!(
            "episodes  {} x {} steps, seed {}",
            report.episodes, report.horizon, report.seed
        );
        println!("mean      {:.6}", report.mean);
        println!("stderr    {:.6}", report.stderr);
        println!("95% CI    [{:.6}, {:.6}]", report.ci95.0, report.ci95.1);
    }
    Ok(())
}
