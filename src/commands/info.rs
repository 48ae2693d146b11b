//! `pomdp info`: sizes, discount, sparsity and warnings.

use anyhow::Result;
use clap::Args;

use crate::model_source::{load, print_warnings};

#[derive(Args)]
pub struct InfoArgs {
    /// Model file (`.pomdp`, `.POMDP`, `.ron`) or `gen:NAME` (e.g. `gen:tiger`).
    pub model: String,
    /// Print one JSON object on standard output.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &InfoArgs) -> Result<()> {
    let loaded = load(&args.model)?;
    let s = loaded.model.summary();
    if args.json {
        let mut value = serde_json::to_value(&s)?;
        value["model"] = loaded.label.clone().into();
        value["warnings"] = serde_json::to_value(&loaded.warnings)?;
        println!("{}", serde_json::to_string(&value)?);
        return Ok(());
    }
    print_warnings(&loaded.warnings);
    // Counted in u128, which no product of three sizes of a loaded model
    // can overflow (each is below 2^32, as the sparse matrices index them).
    let cells = |a: usize, b: usize, c: usize| (a as u128).saturating_mul(b as u128).saturating_mul(c as u128);
    let density = |nnz: usize, cells: u128| 100.0 * nnz as f64 / cells.max(1) as f64;
    let t_cells = cells(s.actions, s.states, s.states);
    let o_cells = cells(s.actions, s.states, s.observations);
    println!("model          {}", loaded.label);
    println!("states         {}", s.states);
    println!("actions        {}", s.actions);
    println!("observations   {}", s.observations);
    println!(
        "discount       {}{}",
        s.discount,
        if s.undiscounted {
            "  (undiscounted: solvers need --horizon)"
        } else {
            ""
        }
    );
    println!("start support  {} of {} states", s.start_support, s.states);
    println!(
        "T nonzeros     {} ({:.3}% of {} cells)",
        s.transition_nonzeros,
        density(s.transition_nonzeros, t_cells),
        t_cells
    );
    println!(
        "O nonzeros     {} ({:.3}% of {} cells){}",
        s.observation_nonzeros,
        density(s.observation_nonzeros, o_cells),
        o_cells,
        if s.observations_action_independent {
            ", the same for every action"
        } else {
            ""
        }
    );
    println!("rewards        [{}, {}]", s.reward_min, s.reward_max);
    println!("warnings       {}", loaded.warnings.len());
    Ok(())
}
