//! One module per subcommand.

pub mod convert;
pub mod evaluate;
pub mod info;
pub mod simulate;
pub mod solve;
