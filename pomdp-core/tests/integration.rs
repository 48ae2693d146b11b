//! pomdp-core's integration tests: one test binary, a module per topic.

mod bad_input;
mod belief_props;
mod corpus;
mod memory_budget;
mod pomdpx;
mod ron_models;
