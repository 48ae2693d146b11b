//! `pomdp evaluate`: Monte Carlo evaluation of a policy file.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use pomdp_core::{Policy, evaluate};
use pomdp_solvers::{BoundKind, LookaheadPolicy, read_policy};

use super::online::{OnlinePlanner, evaluate_online};
use crate::cli::shown;
use crate::model_source::{Loaded, load, print_warnings};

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
    /// Plan online at every step with this planner instead of reading a
    /// policy file.
    #[arg(long, value_enum)]
    pub online: Option<OnlinePlanner>,
    #[command(flatten)]
    pub planner: super::online::OnlineArgs,
    /// Act by one-step lookahead on the policy's value function.
    #[arg(long)]
    pub lookahead: bool,
    /// What the policy's vectors bound (lower, upper or none), for a file
    /// that does not say: an `.alpha` file, or a `.policy` file of
    /// SARSOP's (lower bounds). An error if the file says otherwise.
    #[arg(long, value_name = "KIND")]
    pub bound: Option<BoundKind>,
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &EvaluateArgs) -> Result<()> {
    let loaded = load(&args.model)?;
    print_warnings(&loaded.warnings);
    let model = &loaded.model;
    let policy_path = match (&args.policy, args.online) {
        (_, Some(planner)) => return run_online(args, &loaded, planner),
        (Some(p), None) => p,
        (None, None) => anyhow::bail!("give a policy file, or --online PLANNER"),
    };
    // The reader's errors name the file.
    let mut policy = read_policy(policy_path).context("cannot read policy")?;
    if let Some(bound) = args.bound {
        policy = policy
            .assuming(bound)
            .with_context(|| format!("--bound {bound} for {}", shown(policy_path)))?;
    }
    let unchecked = policy
        .check_model(model, &policy_path.display().to_string())
        .with_context(|| format!("{} does not fit {}", shown(policy_path), shown(&loaded.label)))?;
    print_warnings(&unchecked);
    let params = args.run.params(model)?;
    let lookahead = if args.lookahead {
        Some(LookaheadPolicy::new(model, policy.clone())?)
    } else {
        None
    };
    let acting: &dyn Policy = match &lookahead {
        Some(l) => l,
        None => &policy,
    };
    // The vectors' value at b0, as a lower or an upper bound where the
    // policy says which; with lookahead, the one-step backup of that
    // value, which bounds the optimum on the same side.
    let b0 = model.start_belief();
    let own = match &lookahead {
        Some(l) => l.action_values(&b0).into_iter().fold(f64::NEG_INFINITY, f64::max),
        None => policy.vector_value(&b0),
    };
    let (lower, upper) = match policy.bound {
        BoundKind::Lower => (Some(own), None),
        BoundKind::Upper => (None, Some(own)),
        BoundKind::None | BoundKind::Unknown => (None, None),
    };
    let report = evaluate(model, acting, &params)?;
    if args.json {
        let mut value = serde_json::to_value(&report)?;
        value["model"] = loaded.label.into();
        value["policy_file"] = policy_path.display().to_string().into();
        value["bound"] = policy.bound.name().into();
        value["lower_bound"] = lower.into();
        value["upper_bound"] = upper.into();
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
        println!("bound       {} (solver {})", policy.bound, policy.solver);
        if let Some(b) = lower {
            println!("lower bound {b:.6} (the policy's own value at b0)");
        }
        if let Some(b) = upper {
            println!("upper bound {b:.6} (on the optimal value at b0)");
        }
    }
    Ok(())
}

/// `--online`: plans at every step and reports the returns with the
/// planning cost.
fn run_online(args: &EvaluateArgs, loaded: &Loaded, planner: OnlinePlanner) -> Result<()> {
    let (label, model) = (loaded.label.as_str(), &loaded.model);
    let params = args.run.params(model)?;
    let outcome = evaluate_online(model, loaded.knowledge.as_ref(), planner, &args.planner, &params)?;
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
            None => serde_json::json!({
                "seconds": args.planner.per_step.as_secs_f64(),
                "clock": format!("{:?}", args.planner.clock).to_lowercase(),
            }),
        };
        value["decisions"] = totals.decisions.into();
        value["simulations_per_decision"] = per_decision(totals.simulations as f64).into();
        value["seconds_per_decision"] = per_decision(totals.elapsed.as_secs_f64()).into();
        value["simulations_per_second"] = totals.simulations_per_second().into();
        println!("{}", serde_json::to_string(&value)?);
    } else {
        println!("model       {label}");
        println!(
            "planner     {} online, {} per step",
            report.policy,
            args.planner.budget_label()
        );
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
