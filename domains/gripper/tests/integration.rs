//! pomdp-gripper's integration tests: one test binary, a module per topic.

mod monte_carlo;
mod pipeline;
