//! The Monte Carlo options that `simulate` and `evaluate` share.

use anyhow::{Context, Result};
use clap::Args;
use pomdp_core::{Check, EvaluationConfig, EvaluationParams, Pomdp};

use crate::cli::{count, limits};

#[derive(Args)]
pub struct EpisodeArgs {
    /// Number of episodes, 2 to 10 000 000.
    #[arg(long, default_value_t = 1000, value_parser = count(limits::EPISODES))]
    pub episodes: usize,
    /// Steps per episode, 1 to 1 000 000. Defaults to the horizon after
    /// which the discounted rewards change the return by less than 1e-3;
    /// required for undiscounted models.
    #[arg(long, value_parser = count(limits::HORIZON))]
    pub horizon: Option<usize>,
    /// Seed of the random streams.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

impl EpisodeArgs {
    /// Checked evaluation parameters for `model`.
    pub fn params(&self, model: &Pomdp) -> Result<EvaluationConfig> {
        let horizon = match self.horizon {
            Some(h) => h,
            None => EvaluationParams::horizon_for(model, 1e-3)
                .context("the model is undiscounted (discount 1): give a finite --horizon H")?,
        };
        Ok(EvaluationParams {
            episodes: self.episodes,
            horizon,
            seed: self.seed,
        }
        .check()?)
    }
}
