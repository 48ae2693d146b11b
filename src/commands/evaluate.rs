//! `pomdp evaluate`: Monte Carlo evaluation of a policy file.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use pomdp_core::{Policy, evaluate};
use pomdp_solvers::{LookaheadPolicy, read_policy};

use crate::model_source::{load, print_warnings};

#[derive(Args)]
pub struct EvaluateArgs {
    /// Model file or `gen:NAME`.
    pub model: String,
    /// Policy file: `.policy` (SARSOP XML), `.alpha` (pomdp-solve) or `.ron`.
    pub policy: PathBuf,
    #[command(flatten)]
    pub run: super::episodes::EpisodeArgs,
    /// Act by one-step lookahead on the policy's value function.
    #[arg(long)]
    pub lookahead: bool,
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &EvaluateArgs) -> Result<()> {
    let loaded = load(&args.model)?;
    print_warnings(&loaded.warnings);
    let model = &loaded.model;
    let policy = read_policy(&args.policy).with_context(|| format!("cannot read policy {}", args.policy.display()))?;
    policy
        .check_fits(model)
        .with_context(|| format!("{} does not fit {}", args.policy.display(), loaded.label))?;
    let params = args.run.params(model)?;
    let lookahead;
    let acting: &dyn Policy = if args.lookahead {
        lookahead = LookaheadPolicy::new(model, policy.clone())?;
        &lookahead
    } else {
        &policy
    };
    let bound = acting.value(&model.start_belief());
    let report = evaluate(model, acting, &params)?;
    if args.json {
        let mut value = serde_json::to_value(&report)?;
        value["model"] = loaded.label.into();
        value["policy_file"] = args.policy.display().to_string().into();
        value["lower_bound"] = bound.into();
        println!("{}", serde_json::to_string(&value)?);
    } else {
        println!("model       {}", loaded.label);
        println!(
            "policy      {} ({} vectors)",
            args.policy.display(),
            policy.alphas.len()
        );
        println!(
            "episodes    {} x {} steps, seed {}",
            report.episodes, report.horizon, report.seed
        );
        println!("mean        {:.6}", report.mean);
        println!("stderr      {:.6}", report.stderr);
        println!("95% CI      [{:.6}, {:.6}]", report.ci95.0, report.ci95.1);
        if let Some(b) = bound {
            println!("lower bound {b:.6} (the policy's own value at b0)");
        }
    }
    Ok(())
}
