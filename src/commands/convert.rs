//! `pomdp convert`: between `.pomdp` and `.ron`, chosen by extension.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use crate::model_source::{check_output_path, load, print_warnings};

#[derive(Args)]
pub struct ConvertArgs {
    /// Input model file or `gen:NAME`.
    pub input: String,
    /// Output file; `.pomdp` or `.ron`.
    pub output: PathBuf,
}

pub fn run(args: &ConvertArgs) -> Result<()> {
    // Check the output name before doing any work.
    check_output_path(&args.output)?;
    let loaded = load(&args.input)?;
    print_warnings(&loaded.warnings);
    pomdp_core::save_model(&loaded.model, &args.output)
        .with_context(|| format!("cannot write {}", args.output.display()))?;
    let m = &loaded.model;
    eprintln!(
        "wrote {} ({} states, {} actions, {} observations)",
        args.output.display(),
        m.num_states(),
        m.num_actions(),
        m.num_observations()
    );
    Ok(())
}
