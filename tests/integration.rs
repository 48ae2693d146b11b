//! The `pomdp` binary and the generators, end to end: one test binary, a
//! module per topic.

mod builder;
mod cli;
mod examples;
mod generated_vs_corpus;
mod generative;
mod pomdpx;
