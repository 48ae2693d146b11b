//! # pomdp-core
//!
//! The domain-agnostic base of the POMDP toolkit: a validated discrete
//! [`Pomdp`] with sparse transition matrices `Q(a)`, observation matrices
//! `B(a)[s', o] = Pr(o | s', a)`, expected rewards `R(s, a)`, a discount and a
//! start belief; the belief update `p' = p Q(a) B(a, o) / N`; readers and
//! writers for Cassandra's `.POMDP` format, SARSOP's POMDPX and the native
//! RON form; and a
//! simulator that evaluates policies by Monte Carlo.
//!
//! ```
//! use pomdp_core::{BeliefUpdater, Check, EvaluationParams, FixedActionPolicy, evaluate, parse_pomdp};
//!
//! let text = "
//!     discount: 0.95
//!     values: reward
//!     states: tiger-left tiger-right
//!     actions: listen open-left open-right
//!     observations: tiger-left tiger-right
//!     start: uniform
//!     T: listen identity
//!     T: open-left uniform
//!     T: open-right uniform
//!     O: listen
//!       0.85 0.15
//!       0.15 0.85
//!     O: open-left uniform
//!     O: open-right uniform
//!     R: listen : * : * : * -1
//!     R: open-left : tiger-left : * : * -100
//!     R: open-left : tiger-right : * : * 10
//!     R: open-right : tiger-left : * : * 10
//!     R: open-right : tiger-right : * : * -100
//! ";
//! let model = parse_pomdp(text, "tiger.pomdp")?.model;
//!
//! // Listen, hear the tiger on the left.
//! let mut updater = BeliefUpdater::new(&model);
//! let listen = model.action_index("listen")?;
//! let left = model.observation_index("tiger-left")?;
//! let posterior = updater.update(&model.start_belief(), listen, left)?;
//! assert!((posterior.belief.get(0) - 0.85).abs() < 1e-12);
//! assert!((posterior.probability - 0.5).abs() < 1e-12);
//!
//! // Always listening earns -1 per step.
//! let policy = FixedActionPolicy::new(&model, "listen")?;
//! let params = EvaluationParams { episodes: 100, horizon: 20, seed: 7 }.check()?;
//! let report = evaluate(&model, &policy, &params)?;
//! assert!((report.mean + (1.0 - 0.95f64.powi(20)) / 0.05).abs() < 1e-9);
//! # Ok::<(), pomdp_core::Error>(())
//! ```

pub mod agent;
pub mod belief;
pub mod builder;
pub mod capabilities;
pub mod check;
// Only with the `corpus` feature, which the workspace's own tests and
// benchmarks enable: not part of the library's API.
#[cfg(feature = "corpus")]
pub mod corpus;
pub mod error;
pub mod factors;
pub mod format;
pub mod generative;
pub mod knowledge;
pub mod model;
pub mod particle;
pub mod seeded;
pub mod simulate;
pub mod sparse;
#[cfg(feature = "proptest")]
pub mod strategies;

pub use agent::{Agent, FilterAgent};
pub use belief::{Belief, BeliefUpdater, Updated, update_batch};
pub use builder::{Built, PomdpBuilder};
pub use check::Check;
pub use error::{ECHO_CHARS, Error, InvalidParameter, Result, SourcePos, UnsupportedExtension, echo, echo_at_most};
pub use factors::{StateFactors, StateVariable};
pub use format::{
    ModelFormat, Parsed, ReadOptions, Warning, load_model, load_model_with, parse_pomdp, parse_pomdp_with,
    parse_pomdpx, parse_pomdpx_with, parse_ron, parse_ron_with, save_model, system_memory_budget, write_atomically,
    write_atomically_with, write_pomdp, write_pomdpx, write_ron,
};
pub use generative::{GenerativePomdp, Step};
pub use knowledge::{ActionKnowledge, ActionSets, NoKnowledge};
pub use model::{ModelParts, ModelSummary, Names, ObservationMatrix, PROBABILITY_TOLERANCE, Pomdp};
pub use particle::{BeliefFilter, NoReinvigoration, ParticleBelief, ParticleFilter, Reinvigoration, SampleBelief};
pub use simulate::{
    Episode, EvaluationConfig, EvaluationParams, EvaluationReport, FixedActionPolicy, FnPolicy, History, Policy,
    RandomPolicy, Simulator, StepRecord, evaluate, evaluate_agent, evaluate_agent_from, evaluate_from, run_episode,
};
pub use sparse::SparseMatrix;

/// The random-number trait that [`Policy::action`] and [`Simulator`] take,
/// re-exported so that a domain implements them against this crate's
/// `rand` version, whatever version it uses itself.
pub use rand::RngCore;
