//! # pomdp-solvers
//!
//! Offline solvers for [`pomdp_core::Pomdp`] models, behind one interface:
//! a [`Solver`] improves its result one iteration at a time, and [`solve`]
//! runs it under a [`Termination`] rule (time limit, iteration limit, target
//! gap at `b0`, stop flag) while reporting [`Progress`] to observers.
//!
//! | solver | algorithm | bound |
//! |---|---|---|
//! | [`Greedy`] | immediate expected reward `argmax_a sum_i p(i) R(i, a)`, the rule of the grasp domain's source paper ("Guiding Grasping with Proprioception and Markov Models") | none |
//! | [`Qmdp`] | QMDP (Littman, Cassandra, Kaelbling 1995) | upper |
//! | [`Fib`] | fast informed bound (Hauskrecht 2000) | upper |
//! | [`Blind`] | blind policies (Hauskrecht 2000) | lower |
//! | [`Pbvi`] | point-based value iteration (Pineau, Gordon, Thrun 2003) | lower |
//! | [`Perseus`] | randomized point-based value iteration (Spaan, Vlassis 2005) | lower |
//! | [`Hsvi`] | heuristic search value iteration, HSVI2 (Smith, Simmons 2004, 2005), with SARSOP's vector pruning (Kurniawati, Hsu, Lee 2008) | lower and upper |
//!
//! ```
//! use pomdp_classic::tiger::TigerParams;
//! use pomdp_solvers::{Check, SolverConfig, SolverKind, Termination, solve};
//!
//! let model = TigerParams::default().build()?;
//! let mut solver = SolverConfig::default_for(SolverKind::Pbvi)?.build(&model, None)?;
//! let termination = Termination { max_iterations: Some(200), target_gap: Some(1e-3), ..Default::default() }.check()?;
//! let solution = solve(solver.as_mut(), &termination, &mut [])?;
//! let lower = solution.report.lower_bound.unwrap();
//! // The optimal value of Tiger at the uniform belief is 19.3714.
//! assert!(lower <= 19.3714 + 1e-4 && lower > 19.3);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

/// The examples of `docs/solvers.md`, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../../docs/solvers.md")]
pub struct SolversGuide;

/// The example of `docs/domains.md` (a domain built with
/// `pomdp_core::PomdpBuilder`, solved and simulated), compiled and run as a
/// doctest.
#[cfg(doctest)]
#[doc = include_str!("../../docs/domains.md")]
pub struct DomainsGuide;

pub mod alpha;
pub mod backup;
pub mod bounds;
pub mod catalog;
pub mod error;
pub mod fingerprint;
pub mod horizon;
pub mod hsvi;
pub mod online;
pub mod pbvi;
pub mod perseus;
mod point_based;
pub mod policy;
pub mod policy_file;
pub mod run;
pub mod structure;

pub use alpha::AlphaSet;
pub use bounds::{Blind, Fib, Greedy, Qmdp};
pub use catalog::{BoundConfig, BoundParams, Settable, SolverConfig, SolverKind, SolverSettings, configure};
pub use error::{Error, Result};
pub use fingerprint::ModelFingerprint;
pub use horizon::Horizon;
pub use hsvi::{Hsvi, HsviConfig, HsviParams};
pub use pbvi::{Pbvi, PbviConfig, PbviParams, sweep};
pub use perseus::{Perseus, PerseusConfig, PerseusParams};
pub use policy::{AlphaVectorPolicy, BoundKind, LookaheadPolicy};
pub use policy_file::{LoadedPolicy, PolicyFormat, read_policy, read_policy_for, write_policy};
pub use pomdp_core::Check;
pub use run::{
    Budget, Metrics, Observer, Progress, Solution, SolveReport, Solver, Status, StepOutcome, StopReason, Termination,
    TerminationRule, solve,
};
