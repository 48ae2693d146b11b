//! `pomdp convert`: between `.pomdp` and `.ron`, chosen by extension.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use crate::model_source::{check_model_output, load, print_warnings};

#[derive(Args)]
pub struct ConvertArgs {
    /// Input model file or `gen:NAME`.
    pub input: String,
    /// Output file; `.pomdp` or `.ron`.
    pub output: PathBuf,
}

pub fn run(args: &ConvertArgs) -> Result<()> {
    // Check the output before doing any work.
    check_model_output(Some(&args.input), &args.output)?;
    let loaded = load(&args.input)?;
    print_warnings(&loaded.warnings);
    crate::output::save_model(&loaded.model, &args.output)?;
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
