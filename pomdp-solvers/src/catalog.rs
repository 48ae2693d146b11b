//! Every solver by name, with its parameters, behind one constructor: the
//! one path by which the CLI, the benchmarks and the grasp pipeline choose
//! and configure a solver.
//!
//! [`SolverSettings`] holds a solver's unchecked parameters, set by name
//! (`--set key=value` on the command line); [`Check::check`] turns them
//! into a [`SolverConfig`], which builds the solver for a model.
//!
//! ```
//! use pomdp_classic::tiger::TigerParams;
//! use pomdp_solvers::{Check, SolverKind, SolverSettings, Termination, solve};
//!
//! let model = TigerParams::default().build()?;
//! let mut settings = SolverSettings::new(SolverKind::Pbvi);
//! settings.set("expansions", "8")?;
//! let mut solver = settings.clone().check()?.build(&model, None)?;
//! let rule = Termination { target_gap: Some(1e-3), ..Default::default() }.check()?;
//! let lower = solve(solver.as_mut(), &rule, &mut [])?.report.lower_bound.unwrap();
//! assert!(lower <= 19.3714 + 1e-4 && lower > 19.3);
//! // Unknown keys name the keys the solver has.
//! assert!(settings.set("beliefs", "10").unwrap_err().to_string().contains("expansions"));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::fmt;
use std::str::FromStr;

use pomdp_core::{Check, Pomdp, checked};

use crate::bounds::{Blind, Fib, Greedy, Qmdp, check_precision};
use crate::error::{Error, Result};
use crate::horizon::{Horizon, check_model_value_scale};
use crate::hsvi::{Hsvi, HsviConfig, HsviParams};
use crate::pbvi::{Pbvi, PbviConfig, PbviParams};
use crate::perseus::{Perseus, PerseusConfig, PerseusParams};
use crate::policy::AlphaVectorPolicy;
use crate::run::{Budget, Metrics, Solver, Status, StepOutcome};
use pomdp_core::InvalidParameter;

/// The available solvers, named on the command line by [`SolverKind::name`]
/// (and parsed back by `FromStr`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SolverKind {
    /// The greedy expected-reward rule ([`Greedy`]): a policy without a
    /// bound.
    Greedy,
    /// QMDP ([`Qmdp`]): an upper bound.
    Qmdp,
    /// The fast informed bound ([`Fib`]): an upper bound no looser than
    /// QMDP's.
    Fib,
    /// Blind policies ([`Blind`]): a lower bound.
    Blind,
    /// Point-based value iteration ([`Pbvi`]): a lower bound and its
    /// policy.
    Pbvi,
    /// Randomized point-based value iteration ([`Perseus`]): a lower bound
    /// and its policy.
    Perseus,
    /// Heuristic search value iteration, HSVI2 ([`Hsvi`]): lower and upper
    /// bounds, and the lower bound's policy.
    Hsvi,
}

impl SolverKind {
    /// Every solver, from the cheapest to the dearest: the order in which
    /// `pomdp bench` runs them and error messages list their names.
    pub const ALL: [SolverKind; 7] = [
        SolverKind::Greedy,
        SolverKind::Qmdp,
        SolverKind::Fib,
        SolverKind::Blind,
        SolverKind::Pbvi,
        SolverKind::Perseus,
        SolverKind::Hsvi,
    ];

    /// The solver's name: the one place it is written.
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

    /// Whether the solver's vectors are a policy worth acting on (FIB's and
    /// the blind bound's are bounds).
    pub fn gives_policy(self) -> bool {
        !matches!(self, SolverKind::Fib | SolverKind::Blind)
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
        Self::ALL.into_iter().find(|k| k.name() == s).ok_or_else(|| {
            Error::InvalidParameter(InvalidParameter {
                name: "solver",
                message: format!(
                    "unknown solver `{s}`; expected one of {}",
                    Self::ALL.map(SolverKind::name).join(", ")
                ),
            })
        })
    }
}

/// Parameters of the value-iteration bounds (QMDP, FIB, blind policies),
/// before checking.
#[derive(Debug, Clone, PartialEq)]
pub struct BoundParams {
    /// Stop once the iterate is within this of its fixed point.
    pub precision: f64,
}

impl Default for BoundParams {
    fn default() -> Self {
        Self { precision: 1e-3 }
    }
}

checked! {
    /// Checked [`BoundParams`].
    #[derive(Debug, Clone, PartialEq)]
    pub struct BoundConfig(BoundParams);
}

impl Check for BoundParams {
    type Checked = BoundConfig;
    type Error = Error;

    fn check(self) -> Result<BoundConfig> {
        check_precision(self.precision)?;
        Ok(BoundConfig::from_checked(self))
    }
}

/// Parameter structs whose fields can be set by name, from text.
pub trait Settable {
    /// The keys, each with what it sets.
    fn keys() -> &'static [(&'static str, &'static str)];
    /// Sets `key` from `value`.
    fn set(&mut self, key: &str, value: &str) -> Result<()>;
}

fn parse<T: FromStr>(key: &'static str, value: &str) -> Result<T> {
    value.trim().parse().map_err(|_| {
        Error::InvalidParameter(InvalidParameter {
            name: key,
            message: format!("cannot read `{value}` as a {}", std::any::type_name::<T>()),
        })
    })
}

/// Implements [`Settable`] for a parameter struct from its settable fields.
macro_rules! settable {
    ($params:ty { $($field:ident: $doc:literal),* $(,)? }) => {
        impl Settable for $params {
            fn keys() -> &'static [(&'static str, &'static str)] {
                &[$((stringify!($field), $doc)),*]
            }

            fn set(&mut self, key: &str, value: &str) -> Result<()> {
                match key {
                    $(stringify!($field) => self.$field = parse(stringify!($field), value)?,)*
                    _ => return Err(unknown_key(key, Self::keys())),
                }
                Ok(())
            }
        }
    };
}

fn unknown_key(key: &str, keys: &[(&'static str, &'static str)]) -> Error {
    Error::InvalidParameter(InvalidParameter {
        name: "set",
        message: format!(
            "unknown key `{key}`; this solver has {}",
            if keys.is_empty() {
                "no settings".to_string()
            } else {
                keys.iter().map(|k| k.0).collect::<Vec<_>>().join(", ")
            }
        ),
    })
}

settable!(BoundParams {
    precision: "stop once the iterate is within this of its fixed point",
});
settable!(PbviParams {
    expansions: "how many times the belief set may grow",
    sweeps_per_expansion: "backup sweeps between expansions",
    max_beliefs: "largest belief set",
    precision: "stop, with no expansion left, once a sweep raises no belief's value by precision (1 - gamma) / gamma",
    seed: "seed of the belief expansions",
});
settable!(PerseusParams {
    beliefs: "largest size of the sampled belief set",
    walk_length: "steps of each random walk before it restarts at b0",
    precision: "stop once several stages in a row raise no belief's value by precision (1 - gamma) / gamma",
    seed: "seed of the belief walks and the stages",
});
settable!(HsviParams {
    precision: "target gap at b0",
    max_depth: "deepest trial",
    detect_structure: "keep vectors and points per detected state class (true or false)",
    tree_memory_mib: "memory of the belief tree, in MiB",
});

/// `kind()` for the enums with one variant per solver ([`SolverSettings`],
/// [`SolverConfig`]), whose variants are named as [`SolverKind`]'s.
macro_rules! solver_kind_of {
    ($enum:ident) => {
        impl $enum {
            /// The solver this is for.
            pub fn kind(&self) -> SolverKind {
                match self {
                    Self::Greedy => SolverKind::Greedy,
                    Self::Qmdp(_) => SolverKind::Qmdp,
                    Self::Fib(_) => SolverKind::Fib,
                    Self::Blind(_) => SolverKind::Blind,
                    Self::Pbvi(_) => SolverKind::Pbvi,
                    Self::Perseus(_) => SolverKind::Perseus,
                    Self::Hsvi(_) => SolverKind::Hsvi,
                }
            }
        }
    };
}

solver_kind_of!(SolverSettings);
solver_kind_of!(SolverConfig);

/// A solver and its parameters, before checking.
#[derive(Debug, Clone, PartialEq)]
pub enum SolverSettings {
    /// The greedy rule, which has no parameters.
    Greedy,
    /// QMDP and its precision.
    Qmdp(BoundParams),
    /// The fast informed bound and its precision.
    Fib(BoundParams),
    /// Blind policies and their precision.
    Blind(BoundParams),
    /// PBVI and its parameters.
    Pbvi(PbviParams),
    /// Perseus and its parameters.
    Perseus(PerseusParams),
    /// HSVI and its parameters.
    Hsvi(HsviParams),
}

impl SolverSettings {
    /// The solver with its default parameters.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_classic::tiger::TigerParams;
    /// use pomdp_solvers::{BoundParams, Check, SolverKind, SolverSettings, Termination, solve};
    ///
    /// let settings = SolverSettings::new(SolverKind::Blind);
    /// assert_eq!(settings, SolverSettings::Blind(BoundParams { precision: 1e-3 }));
    /// assert_eq!(settings.kind(), SolverKind::Blind);
    /// let model = TigerParams::default().build()?;
    /// let mut blind = settings.check()?.build(&model, None)?;
    /// let report = solve(blind.as_mut(), &Termination::default().check()?, &mut [])?.report;
    /// // Listening forever, -1 / (1 - 0.95): a lower bound, and no upper one.
    /// assert!((report.lower_bound.unwrap() + 20.0).abs() < 1e-9);
    /// assert_eq!(report.upper_bound, None);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn new(kind: SolverKind) -> Self {
        match kind {
            SolverKind::Greedy => Self::Greedy,
            SolverKind::Qmdp => Self::Qmdp(BoundParams::default()),
            SolverKind::Fib => Self::Fib(BoundParams::default()),
            SolverKind::Blind => Self::Blind(BoundParams::default()),
            SolverKind::Pbvi => Self::Pbvi(PbviParams::default()),
            SolverKind::Perseus => Self::Perseus(PerseusParams::default()),
            SolverKind::Hsvi => Self::Hsvi(HsviParams::default()),
        }
    }

    /// The keys [`SolverSettings::set`] takes, each with what it sets.
    pub fn keys(&self) -> &'static [(&'static str, &'static str)] {
        match self {
            Self::Greedy => &[],
            Self::Qmdp(_) | Self::Fib(_) | Self::Blind(_) => BoundParams::keys(),
            Self::Pbvi(_) => PbviParams::keys(),
            Self::Perseus(_) => PerseusParams::keys(),
            Self::Hsvi(_) => HsviParams::keys(),
        }
    }

    /// Sets one parameter by name (`expansions`, `tree_memory_mib`, ...).
    pub fn set(&mut self, key: &str, value: &str) -> Result<()> {
        match self {
            Self::Greedy => Err(unknown_key(key, &[])),
            Self::Qmdp(p) | Self::Fib(p) | Self::Blind(p) => p.set(key, value),
            Self::Pbvi(p) => p.set(key, value),
            Self::Perseus(p) => p.set(key, value),
            Self::Hsvi(p) => p.set(key, value),
        }
    }

    /// Applies `key=value` assignments in order.
    pub fn apply<'a>(&mut self, assignments: impl IntoIterator<Item = &'a str>) -> Result<()> {
        for a in assignments {
            let (key, value) = a.split_once('=').ok_or_else(|| {
                Error::InvalidParameter(InvalidParameter {
                    name: "set",
                    message: format!("`{a}` is not of the form key=value"),
                })
            })?;
            self.set(key.trim(), value)?;
        }
        Ok(())
    }

    /// Sets the convergence precision, where the solver has one.
    pub fn set_precision(&mut self, precision: f64) {
        match self {
            Self::Greedy => {}
            Self::Qmdp(p) | Self::Fib(p) | Self::Blind(p) => p.precision = precision,
            Self::Pbvi(p) => p.precision = precision,
            Self::Perseus(p) => p.precision = precision,
            Self::Hsvi(p) => p.precision = precision,
        }
    }

    /// Sets the seed, where the solver draws random numbers.
    pub fn set_seed(&mut self, seed: u64) {
        match self {
            Self::Pbvi(p) => p.seed = seed,
            Self::Perseus(p) => p.seed = seed,
            _ => {}
        }
    }
}

/// The settings of several solvers from `key=value` assignments: a key
/// may name its solver (`hsvi.tree_memory_mib=512`), or stand alone and set
/// every listed solver that has it (`precision=1e-4`). A named solver that
/// is not listed keeps nothing (so one set of assignments serves any
/// choice of solvers), but its key must exist; an unnamed key must belong
/// to a listed solver.
///
/// # Examples
///
/// ```
/// use pomdp_classic::tiger::TigerParams;
/// use pomdp_solvers::{BoundParams, Check, SolverKind, SolverSettings, Termination, configure, solve};
///
/// let kinds = [SolverKind::Fib, SolverKind::Pbvi];
/// // `hsvi.max_depth` names a solver that is not listed: checked, then dropped.
/// let settings = configure(&kinds, ["precision=1e-4", "pbvi.expansions=4", "hsvi.max_depth=50"])?;
/// assert_eq!(settings.len(), 2);
/// assert_eq!(settings[0], SolverSettings::Fib(BoundParams { precision: 1e-4 }));
/// let SolverSettings::Pbvi(pbvi) = &settings[1] else { panic!("{:?}", settings[1]) };
/// assert_eq!((pbvi.precision, pbvi.expansions), (1e-4, 4));
/// // Each solver of the list brackets Tiger's optimum of 19.3714.
/// let model = TigerParams::default().build()?;
/// let rule = Termination { max_iterations: Some(100), ..Termination::default() }.check()?;
/// let mut bounds = Vec::new();
/// for s in settings {
///     let mut solver = s.check()?.build(&model, None)?;
///     bounds.push(solve(solver.as_mut(), &rule, &mut [])?.report);
/// }
/// let (upper, lower) = (bounds[0].upper_bound.unwrap(), bounds[1].lower_bound.unwrap());
/// assert!(lower <= 19.3714 + 1e-4 && 19.3714 <= upper);
/// // A key that no listed solver has is an error.
/// assert!(configure(&[SolverKind::Fib], ["expansions=4"]).is_err());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn configure<'a>(
    kinds: &[SolverKind],
    assignments: impl IntoIterator<Item = &'a str>,
) -> Result<Vec<SolverSettings>> {
    let mut settings: Vec<SolverSettings> = kinds.iter().map(|&k| SolverSettings::new(k)).collect();
    for a in assignments {
        let (key, value) = a.split_once('=').ok_or_else(|| {
            Error::InvalidParameter(InvalidParameter {
                name: "set",
                message: format!("`{a}` is not of the form [solver.]key=value"),
            })
        })?;
        let key = key.trim();
        match key.split_once('.') {
            Some((solver, key)) => {
                let kind = solver.parse::<SolverKind>()?;
                let mut probe = SolverSettings::new(kind);
                probe.set(key, value)?;
                for s in settings.iter_mut().filter(|s| s.kind() == kind) {
                    s.set(key, value)?;
                }
            }
            None => {
                let mut applied = false;
                for s in settings.iter_mut().filter(|s| s.keys().iter().any(|(k, _)| *k == key)) {
                    s.set(key, value)?;
                    applied = true;
                }
                if !applied {
                    let known: Vec<String> = settings
                        .iter()
                        .flat_map(|s| s.keys().iter().map(move |(k, _)| format!("{}.{k}", s.kind())))
                        .collect();
                    return Err(Error::InvalidParameter(InvalidParameter {
                        name: "set",
                        message: format!(
                            "no chosen solver has `{key}`; their keys are {}",
                            if known.is_empty() {
                                "none".to_string()
                            } else {
                                known.join(", ")
                            }
                        ),
                    }));
                }
            }
        }
    }
    Ok(settings)
}

/// A solver and its checked parameters, ready to [`build`](SolverConfig::build).
#[derive(Debug, Clone, PartialEq)]
pub enum SolverConfig {
    /// The greedy rule, which has no parameters.
    Greedy,
    /// QMDP and its checked precision.
    Qmdp(BoundConfig),
    /// The fast informed bound and its checked precision.
    Fib(BoundConfig),
    /// Blind policies and their checked precision.
    Blind(BoundConfig),
    /// PBVI and its checked parameters.
    Pbvi(PbviConfig),
    /// Perseus and its checked parameters.
    Perseus(PerseusConfig),
    /// HSVI and its checked parameters.
    Hsvi(HsviConfig),
}

impl Check for SolverSettings {
    type Checked = SolverConfig;
    type Error = Error;

    fn check(self) -> Result<SolverConfig> {
        Ok(match self {
            Self::Greedy => SolverConfig::Greedy,
            Self::Qmdp(p) => SolverConfig::Qmdp(p.check()?),
            Self::Fib(p) => SolverConfig::Fib(p.check()?),
            Self::Blind(p) => SolverConfig::Blind(p.check()?),
            Self::Pbvi(p) => SolverConfig::Pbvi(p.check()?),
            Self::Perseus(p) => SolverConfig::Perseus(p.check()?),
            Self::Hsvi(p) => SolverConfig::Hsvi(p.check()?),
        })
    }
}

impl SolverConfig {
    /// A solver of this kind with its default parameters.
    pub fn default_for(kind: SolverKind) -> Result<Self> {
        SolverSettings::new(kind).check()
    }

    /// Builds the solver for `model`, with a finite horizon or (`None`)
    /// the discounted infinite one. The set-up waits for
    /// [`Solver::init`], so building is cheap.
    ///
    /// An error for an undiscounted model without a horizon
    /// ([`Error::NeedsHorizon`]), a horizon of 0, HSVI with a finite
    /// horizon, or rewards whose values would overflow
    /// ([`Error::ValueOverflow`]: `max |R| / (1 - gamma)`, or `H max |R|`,
    /// above [`crate::horizon::VALUE_LIMIT`]), for every solver alike.
    ///
    /// Every solver's policy records `model`'s fingerprint
    /// ([`crate::AlphaVectorPolicy::model`]).
    pub fn build<'m>(&self, model: &'m Pomdp, horizon: Option<usize>) -> Result<Box<dyn Solver + 'm>> {
        let horizon = Horizon::for_model(model, horizon)?;
        check_model_value_scale(model, horizon)?;
        let start = model.start_belief();
        // The bounds are generic over the model's parts, which have no
        // names: their policies get the fingerprint here.
        let for_model = |solver: Box<dyn Solver + 'm>| -> Box<dyn Solver + 'm> { Box::new(ForModel { solver, model }) };
        Ok(match self {
            Self::Greedy => for_model(Box::new(Greedy::new(model))),
            Self::Qmdp(p) => for_model(Box::new(Qmdp::new(model, start, horizon, p.precision)?)),
            Self::Fib(p) => for_model(Box::new(Fib::new(model, start, horizon, p.precision)?)),
            Self::Blind(p) => for_model(Box::new(Blind::new(model, start, horizon, p.precision)?)),
            Self::Pbvi(p) => Box::new(Pbvi::new(model, p.clone(), horizon)?),
            Self::Perseus(p) => Box::new(Perseus::new(model, p.clone(), horizon)?),
            Self::Hsvi(p) => Box::new(Hsvi::new(model, p.clone(), horizon)?),
        })
    }
}

/// A solver whose policy records the fingerprint of `model`, the model it
/// solves; everything else is the solver's own.
struct ForModel<'m> {
    solver: Box<dyn Solver + 'm>,
    model: &'m Pomdp,
}

impl Solver for ForModel<'_> {
    fn name(&self) -> &'static str {
        self.solver.name()
    }

    fn init(&mut self, budget: &Budget) -> Result<()> {
        self.solver.init(budget)
    }

    fn step(&mut self, budget: &Budget) -> Result<StepOutcome> {
        self.solver.step(budget)
    }

    fn status(&self) -> Status {
        self.solver.status()
    }

    fn metrics(&self) -> Metrics {
        self.solver.metrics()
    }

    fn policy(&self) -> AlphaVectorPolicy {
        self.solver.policy().for_model(self.model)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_settings_parse_by_key() {
        for kind in SolverKind::ALL {
            assert_eq!(kind.name().parse::<SolverKind>().unwrap(), kind);
            assert_eq!(SolverSettings::new(kind).kind(), kind);
        }
        assert!("sarsop".parse::<SolverKind>().is_err());
        let mut s = SolverSettings::new(SolverKind::Hsvi);
        s.apply(["tree_memory_mib=64", "detect_structure=false"]).unwrap();
        let SolverSettings::Hsvi(p) = &s else { unreachable!() };
        assert_eq!((p.tree_memory_mib, p.detect_structure), (64, false));
        // Wrong keys, values and shapes are errors that say what is wrong.
        let e = s.set("beliefs", "3").unwrap_err().to_string();
        assert!(
            e.contains("unknown key `beliefs`") && e.contains("tree_memory_mib"),
            "{e}"
        );
        assert!(s.set("max_depth", "-1").is_err());
        assert!(s.apply(["max_depth"]).is_err());
        assert!(SolverSettings::new(SolverKind::Greedy).set("precision", "1").is_err());
        // Scoped and unscoped assignments over several solvers.
        let kinds = [SolverKind::Qmdp, SolverKind::Hsvi, SolverKind::Perseus];
        let c = configure(&kinds, ["precision=1e-4", "perseus.beliefs=50"]).unwrap();
        assert!(matches!(&c[0], SolverSettings::Qmdp(p) if p.precision == 1e-4));
        assert!(matches!(&c[1], SolverSettings::Hsvi(p) if p.precision == 1e-4));
        assert!(matches!(&c[2], SolverSettings::Perseus(p) if p.beliefs == 50 && p.precision == 1e-4));
        let e = configure(&kinds, ["hsvi.beliefs=50"]).unwrap_err().to_string();
        assert!(
            e.contains("unknown key `beliefs`") && e.contains("tree_memory_mib"),
            "{e}"
        );
        assert!(configure(&kinds, ["sarsop.x=1"]).is_err());
        assert!(configure(&kinds, ["expansions=3"]).is_err());
        // A named solver that is not chosen keeps nothing, but its key and
        // value must be right.
        let c = configure(&[SolverKind::Qmdp], ["pbvi.expansions=3"]).unwrap();
        assert_eq!(c, vec![SolverSettings::new(SolverKind::Qmdp)]);
        assert!(configure(&[SolverKind::Qmdp], ["pbvi.expansions=x"]).is_err());
        // A value that parses but is out of range fails the check.
        let mut p = SolverSettings::new(SolverKind::Perseus);
        p.set("beliefs", "0").unwrap();
        assert!(p.check().is_err());
    }
}
