//! One module per subcommand.

pub mod bench;
pub mod convert;
pub mod episodes;
pub mod evaluate;
pub mod generate;
pub mod grasp;
pub mod grasp_pipeline;
pub mod info;
pub mod online;
pub mod simulate;
pub mod solve;
