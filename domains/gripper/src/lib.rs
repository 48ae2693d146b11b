//! # pomdp-gripper
//!
//! The compliant two-finger gripper grasp domain of the source paper. Its
//! configuration, statics, contact states and observation model are being
//! built; see `docs/` and the open issues.
