//! pomdp-gripper's integration tests: one test binary, a module per topic.

mod config_limits;
mod monte_carlo;
mod pipeline;
