//! pomdp-solvers' integration tests: one test binary, a module per topic.
//!
//! The corpus tests read the model files of `POMDP_CORPUS` (or
//! `../shared/pomdp-files` beside the workspace) and skip, saying so, where
//! they are missing.

mod common;

mod bounds_earned;
mod corpus_bounds;
mod despot;
mod examples;
mod fingerprints;
mod finite_horizon;
mod hsvi;
mod online;
mod overflow;
mod policy_files;
mod properties;
mod reference_runs;
mod tiger;
mod value_iteration;
