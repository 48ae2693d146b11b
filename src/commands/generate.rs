//! `pomdp generate`: write a benchmark model built in code, so that other
//! tools can solve the same model.

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, Subcommand};
use pomdp_classic::random::RandomParams;
use pomdp_classic::rocksample::RockSampleParams;
use pomdp_classic::tag::TagParams;
use pomdp_classic::tiger::TigerParams;
use pomdp_core::Pomdp;

use crate::model_source::check_model_output;

#[derive(Args)]
pub struct GenerateArgs {
    #[command(subcommand)]
    pub model: GeneratedModel,
    /// Output file; `.pomdp` or `.ron`.
    #[arg(long, global = true)]
    pub out: Option<PathBuf>,
}

/// The generators, each with its own parameters as options.
#[derive(Subcommand)]
pub enum GeneratedModel {
    /// Tiger (Kaelbling, Littman, Cassandra 1998).
    Tiger(TigerParams),
    /// Tag (Pineau, Gordon, Thrun 2003): 870 states, 5 actions, 30
    /// observations.
    Tag(TagParams),
    /// RockSample[n, k] (Smith, Simmons 2004): standard rock layouts for
    /// [4,4], [5,5], [5,7], [7,8] and [11,11], a seeded one otherwise.
    // The text is also the subcommand's --help, which would show escaping
    // backslashes as they are: the sizes stay as written.
    #[allow(rustdoc::broken_intra_doc_links)]
    Rocksample(RockSampleParams),
    /// A seeded random model for scaling studies.
    Random(RandomParams),
}

fn build(model: &GeneratedModel) -> Result<Pomdp> {
    Ok(match model {
        GeneratedModel::Tiger(p) => p.build()?,
        GeneratedModel::Tag(p) => p.build()?,
        GeneratedModel::Rocksample(p) => p.build()?,
        GeneratedModel::Random(p) => p.build()?,
    })
}

pub fn run(args: &GenerateArgs) -> Result<()> {
    let Some(out) = &args.out else {
        anyhow::bail!("name the output with --out FILE.pomdp or --out FILE.ron");
    };
    check_model_output(None, out)?;
    let started = std::time::Instant::now();
    let model = build(&args.model)?;
    let seconds = started.elapsed().as_secs_f64();
    crate::output::save_model(&model, out)?;
    eprintln!(
        "wrote {} ({} states, {} actions, {} observations; built in {seconds:.3} s)",
        out.display(),
        model.num_states(),
        model.num_actions(),
        model.num_observations()
    );
    Ok(())
}
