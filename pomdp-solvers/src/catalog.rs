//! Every solver by name, behind one constructor, for the CLI, the benchmarks
//! and the grasp pipeline.

use std::fmt;
use std::str::FromStr;

use pomdp_core::Pomdp;

use crate::bounds::{Blind, Fib, Greedy, Qmdp};
use crate::error::{Error, Result};
use crate::horizon::Horizon;
use crate::hsvi::{Hsvi, HsviParams};
use crate::pbvi::{Pbvi, PbviParams};
use crate::perseus::{Perseus, PerseusParams};
use crate::run::Solver;

/// The available solvers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SolverKind {
    Greedy,
    Qmdp,
    Fib,
    Blind,
    Pbvi,
    Perseus,
    Hsvi,
}

impl SolverKind {
    pub const ALL: [SolverKind; 7] = [
        SolverKind::Greedy,
        SolverKind::Qmdp,
        SolverKind::Fib,
        SolverKind::Blind,
        SolverKind::Pbvi,
        SolverKind::Perseus,
        SolverKind::Hsvi,
    ];

    pub fn name(self) -> &'static str {
        match self {
            SolverKind::Greedy => "greedy",
            SolverKind::Qmdp => "qmdp",
            SolverKind::Fib => "fib",
            SolverKind::Blind => "blind",
            SolverKind::Pbvi => "pbvi",
            SolverKind::Perseus => "perseus",
            SolverKind::Hsvi => "hsvi",
        }
    }
}

impl fmt::Display for SolverKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for SolverKind {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| Error::InvalidParameter {
                name: "solver",
                message: format!(
                    "unknown solver `{s}`; expected one of {}",
                    Self::ALL.map(SolverKind::name).join(", ")
                ),
            })
    }
}

/// Settings common to every solver.
#[derive(Debug, Clone, PartialEq)]
pub struct SolverOptions {
    /// `None` for the discounted infinite horizon.
    pub horizon: Option<usize>,
    /// Convergence precision of the value iterations and point-based solvers.
    pub precision: f64,
    pub seed: u64,
}

impl Default for SolverOptions {
    fn default() -> Self {
        Self {
            horizon: None,
            precision: 1e-3,
            seed: 0,
        }
    }
}

/// Builds a solver for a model.
pub fn build_solver<'m>(kind: SolverKind, model: &'m Pomdp, options: &SolverOptions) -> Result<Box<dyn Solver + 'm>> {
    let horizon = Horizon::for_model(model, options.horizon)?;
    let start = model.start_belief();
    let p = options.precision;
    Ok(match kind {
        SolverKind::Greedy => Box::new(Greedy::new(model)),
        SolverKind::Qmdp => Box::new(Qmdp::new(model, start, horizon, p)?),
        SolverKind::Fib => Box::new(Fib::new(model, start, horizon, p)?),
        SolverKind::Blind => Box::new(Blind::new(model, start, horizon, p)?),
        SolverKind::Pbvi => {
            let params = PbviParams {
                precision: p,
                seed: options.seed,
                ..PbviParams::default()
            };
            Box::new(Pbvi::new(model, params.check()?, horizon)?)
        }
        SolverKind::Perseus => {
            let params = PerseusParams {
                precision: p,
                seed: options.seed,
                ..PerseusParams::default()
            };
            Box::new(Perseus::new(model, params.check()?, horizon)?)
        }
        SolverKind::Hsvi => {
            let params = HsviParams {
                precision: p,
                ..HsviParams::default()
            };
            Box::new(Hsvi::new(model, params.check()?, horizon)?)
        }
    })
}
