//! `pomdp evaluate`: Monte Carlo evaluation of a policy file.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use pomdp_core::{Policy, evaluate};
use pomdp_solvers::{LookaheadPolicy, read_policy};

use super::online::{OnlinePlanner, evaluate_online};
use crate::model_source::{load, print_warnings};

#[derive(Args)]
pub struct EvaluateArgs {
    /// Model file or `gen:NAME`.
    pub model: String,
    /// Policy file: `.policy` (SARSOP XML), `.alpha` (pomdp-solve) or `.ron`.
    /// Omitted with `--online`.
    #[arg(required_unless_present = "online", conflicts_with = "online")]
    pub policy: Option<PathBuf>,
    #[command(flatten)]
    pub run: super::episodes::EpisodeArgs,
    #[command(flatten)]
    pub planner: super::online::OnlineArgs,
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
    let policy_path = match (&args.policy, args.planner.online) {
        (_, Some(planner)) => return run_online(args, &loaded.label, model, planner),
        (Some(p), None) => p,
        (None, None) => anyhow::bail!("give a policy file, or --online PLANNER"),
    };
    let policy = read_policy(policy_path).with_context(|| format!("cannot read policy {}", policy_path.display()))?;
    policy
        .check_fits(model)
        .with_context(|| format!("{} does not fit {}", policy_path.display(), loaded.label))?;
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
        value["policy_file"] = policy_path.display().to_string().into();
        value["lower_bound"] = bound.into();
        println!("{}", serde_json::to_string(&value)?);
    } else {
        println!("model       {}", loaded.label);
        println!(
            "policy      {} ({} vectors)",
            policy_path.display(),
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

/// `--online`: plans at every step and reports the returns with the
/// planning cost.
fn run_online(args: &EvaluateArgs, label: &str, model: &pomdp_core::Pomdp, planner: OnlinePlanner) -> Result<()> {
    let params = args.run.params(model)?;
    let outcome = evaluate_online(model, planner, &args.planner, &params)?;
    let report = &outcome.report;
    let totals = outcome.totals;
    let per_decision = |x: f64| {
        if totals.decisions > 0 {
            x / totals.decisions as f64
        } else {
            0.0
        }
    };
    if args.json {
        let mut value = serde_json::to_value(report)?;
        value["model"] = label.into();
        value["planner"] = report.policy.clone().into();
        value["budget"] = match args.planner.simulations {
            Some(n) => serde_json::json!({ "simulations": n }),
            None => serde_json::json!({ "seconds": args.planner.per_step }),
        };
        value["decisions"] = totals.decisions.into();
        value["simulations_per_decision"] = per_decision(totals.simulations as f64).into();
        value["seconds_per_decision"] = per_decision(totals.elapsed.as_secs_f64()).into();
        value["simulations_per_second"] = totals.simulations_per_second().into();
        println!("{}", serde_json::to_string(&value)?);
    } else {
        println!("model       {label}");
        match args.planner.simulations {
            Some(n) => println!("planner     {} online, {n} simulations per step", report.policy),
            None => println!(
                "planner     {} online, {} s per step",
                report.policy, args.planner.per_step
            ),
        }
        println!(
            "episodes    {} x up to {} steps, seed {}",
            report.episodes, report.horizon, report.seed
        );
        println!("mean        {:.6}", report.mean);
        println!("stderr      {:.6}", report.stderr);
        println!("95% CI      [{:.6}, {:.6}]", report.ci95.0, report.ci95.1);
        println!(
            "planning    {} decisions, {:.0} simulations and {:.4} s each, {:.0} simulations/s",
            totals.decisions,
            per_decision(totals.simulations as f64),
            per_decision(totals.elapsed.as_secs_f64()),
            totals.simulations_per_second()
        );
    }
    Ok(())
}
