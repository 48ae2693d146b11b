//! The state of a flat model as the joint value of several variables, some
//! of them fully observed: the mixed-observability structure (MOMDP) of
//! Ong, Png, Hsu and Lee ("Planning under uncertainty for robotic tasks
//! with mixed observability", IJRR 2010) that POMDPX files declare with
//! `fullyObs="true"`.
//!
//! A [`Pomdp`] may carry one [`StateFactors`]
//! ([`Pomdp::with_state_factors`]); the RON form keeps it, the `.POMDP`
//! form cannot hold it. Flat state `s` is the joint value of the variables
//! in mixed radix, the first variable slowest: with variables of `n1, n2,
//! n3` values, `s = (v1 * n2 + v2) * n3 + v3`.

use serde::{Deserialize, Serialize};

use crate::error::{Error, InvalidParameter, Result, echo};
use crate::model::Pomdp;

/// One state variable: its name, its values in order, and whether the
/// agent observes it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateVariable {
    /// The variable's name (in a POMDPX file, its `vnameCurr`).
    pub name: String,
    /// The names of its values, at least one, distinct.
    pub values: Vec<String>,
    /// Whether the agent observes the variable's value (`fullyObs="true"`).
    pub fully_observed: bool,
}

/// The state variables of a model whose flat state is their joint value
/// (see the [module documentation](self) for the order). Built by
/// [`StateFactors::new`], which checks the variables.
///
/// # Examples
///
/// ```
/// use pomdp_core::{StateFactors, StateVariable};
///
/// let var = |name: &str, values: &[&str], fully_observed| StateVariable {
///     name: name.into(),
///     values: values.iter().map(|v| v.to_string()).collect(),
///     fully_observed,
/// };
/// let factors = StateFactors::new(vec![
///     var("rock", &["good", "bad"], false),
///     var("x", &["0", "1", "2"], true),
/// ])?;
/// assert_eq!(factors.num_states(), 6);
/// // State 4 is rock = bad (1), x = 1: 1 * 3 + 1.
/// assert_eq!((factors.value_of(4, 0), factors.value_of(4, 1)), (1, 1));
/// // Its observed class is the joint value of the fully observed variables.
/// assert_eq!(factors.observed_class(4), 1);
/// assert_eq!(factors.num_observed_classes(), 3);
/// # Ok::<(), pomdp_core::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "Vec<StateVariable>", into = "Vec<StateVariable>")]
pub struct StateFactors {
    variables: Vec<StateVariable>,
    /// The product of the value counts, the flat state count.
    states: usize,
}

impl StateFactors {
    /// Checks the variables: at least one, each with a name used once and at
    /// least one value, its values distinct, names and values non-empty and
    /// without white space (a POMDPX file separates them by it), and a product of
    /// value counts that fits in `u32` (the flat state index).
    /// [`Error::InvalidParameter`] (`state factors`) otherwise.
    pub fn new(variables: Vec<StateVariable>) -> Result<Self> {
        let bad = |message: String| Error::InvalidParameter(InvalidParameter::new("state factors", message));
        if variables.is_empty() {
            return Err(bad("there must be at least one state variable".into()));
        }
        let mut states: usize = 1;
        for (i, v) in variables.iter().enumerate() {
            let spaced = |n: &str| n.is_empty() || n.chars().any(char::is_whitespace);
            if spaced(&v.name) {
                return Err(bad(format!(
                    "variable {i}'s name `{}` is empty or holds white space",
                    echo(&v.name)
                )));
            }
            if let Some(value) = v.values.iter().find(|value| spaced(value)) {
                return Err(bad(format!(
                    "variable `{}` has the value `{}`, which is empty or holds white space",
                    echo(&v.name),
                    echo(value)
                )));
            }
            if variables[..i].iter().any(|w| w.name == v.name) {
                return Err(bad(format!("variable `{}` is given twice", echo(&v.name))));
            }
            if v.values.is_empty() {
                return Err(bad(format!("variable `{}` has no values", echo(&v.name))));
            }
            let mut seen = std::collections::HashSet::with_capacity(v.values.len());
            if let Some(twice) = v.values.iter().find(|value| !seen.insert(value.as_str())) {
                return Err(bad(format!(
                    "variable `{}` has the value `{}` twice",
                    echo(&v.name),
                    echo(twice)
                )));
            }
            states = states
                .checked_mul(v.values.len())
                .filter(|&n| u32::try_from(n).is_ok())
                .ok_or_else(|| bad("the joint values of the variables are more than 2^32 states".into()))?;
        }
        Ok(Self { variables, states })
    }

    /// The variables, slowest first.
    pub fn variables(&self) -> &[StateVariable] {
        &self.variables
    }

    /// The number of flat states: the product of the value counts.
    pub fn num_states(&self) -> usize {
        self.states
    }

    /// The value (its index) of variable `var` in flat state `state`.
    ///
    /// # Panics
    ///
    /// If `var` is not below the number of variables.
    pub fn value_of(&self, state: usize, var: usize) -> usize {
        let below: usize = self.variables[var + 1..].iter().map(|v| v.values.len()).product();
        (state / below) % self.variables[var].values.len()
    }

    /// Whether any variable is fully observed.
    pub fn has_observed(&self) -> bool {
        self.variables.iter().any(|v| v.fully_observed)
    }

    /// The number of joint values of the fully observed variables (1 when
    /// none is).
    pub fn num_observed_classes(&self) -> usize {
        self.variables
            .iter()
            .filter(|v| v.fully_observed)
            .map(|v| v.values.len())
            .product()
    }

    /// The joint value of the fully observed variables in flat state
    /// `state`, in mixed radix over those variables, the first slowest; 0
    /// for every state when no variable is fully observed.
    pub fn observed_class(&self, state: usize) -> u32 {
        let mut class = 0usize;
        let mut rest = state;
        let mut stride = 1usize;
        // From the fastest variable up, so that `rest % n` is its value.
        for v in self.variables.iter().rev() {
            let n = v.values.len();
            if v.fully_observed {
                class += (rest % n) * stride;
                stride *= n;
            }
            rest /= n;
        }
        // Below `num_states`, which fits in `u32`.
        class as u32
    }

    /// Checks that the observed classes ([`StateFactors::observed_class`])
    /// of `model` are what the observations reveal: (1) after each action
    /// and observation from the start belief, the possible states lie in
    /// one class, and (2) from the states of one class, each action and
    /// observation leads into one class. These are the invariants of a
    /// partition of the states into observed parts that the solvers rely
    /// on (`pomdp_solvers::structure::StateClasses`). The first case that
    /// breaks them is [`Error::InvalidParameter`] (`state factors`), naming
    /// the action, the observation and two states of different classes.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_core::{PomdpBuilder, StateFactors, StateVariable};
    ///
    /// // Two states, observed exactly: the split by the one variable holds.
    /// let model = PomdpBuilder::new(["l", "r"], ["stay"], ["saw-l", "saw-r"])
    ///     .transition(0, 0, 0, 1.0)
    ///     .transition(1, 0, 1, 1.0)
    ///     .shared_observations_from(|s| [(s, 1.0)])
    ///     .build()?
    ///     .model;
    /// let factors = |observed| {
    ///     let values = vec!["l".to_string(), "r".to_string()];
    ///     StateFactors::new(vec![StateVariable { name: "side".into(), values, fully_observed: observed }])
    /// };
    /// assert!(factors(true)?.check_split(&model).is_ok());
    /// // Observed through a coin: both sides may follow one observation.
    /// let blind = PomdpBuilder::new(["l", "r"], ["stay"], ["o"])
    ///     .transition(0, 0, 0, 1.0)
    ///     .transition(1, 0, 1, 1.0)
    ///     .shared_observations_from(|_| [(0, 1.0)])
    ///     .build()?
    ///     .model;
    /// assert!(factors(true)?.check_split(&blind).is_err());
    /// # Ok::<(), pomdp_core::Error>(())
    /// ```
    pub fn check_split(&self, model: &Pomdp) -> Result<()> {
        let ns = model.num_states();
        let bad = |message: String| Error::InvalidParameter(InvalidParameter::new("state factors", message));
        if self.states != ns {
            return Err(bad(format!(
                "the variables have {} joint values but the model has {ns} states",
                self.states
            )));
        }
        let class: Vec<u32> = (0..ns).map(|s| self.observed_class(s)).collect();
        let classes = self.num_observed_classes();
        // Group `classes` is the start belief's support; the others the classes.
        const NONE: (u32, u32) = (u32::MAX, u32::MAX);
        let mut reached = vec![NONE; classes + 1];
        let start = model.start();
        for a in 0..model.num_actions() {
            let t = model.transition(a);
            let b = model.observation(a);
            for o in 0..model.num_observations() {
                let column = b.column(o);
                reached.fill(NONE);
                for s in 0..ns {
                    let groups = [Some(class[s] as usize), (start[s] > 0.0).then_some(classes)];
                    for &next in t.row(s).0 {
                        if column[next as usize] <= 0.0 {
                            continue;
                        }
                        for g in groups.into_iter().flatten() {
                            let (first, witness) = reached[g];
                            if first == u32::MAX {
                                reached[g] = (class[next as usize], next);
                            } else if first != class[next as usize] {
                                let from = if g == classes {
                                    "the start belief".to_string()
                                } else {
                                    format!("state `{}`'s class", echo(model.states().name(s)))
                                };
                                return Err(bad(format!(
                                    "after action `{}` and observation `{}`, {from} leads to states `{}` and `{}`, \
                                     whose fully observed variables differ: the observations do not reveal them",
                                    echo(model.actions().name(a)),
                                    echo(model.observations().name(o)),
                                    echo(model.states().name(witness as usize)),
                                    echo(model.states().name(next as usize)),
                                )));
                            }
                        }
                    }
                }
            }
        }
        Ok(())
    }
}

impl TryFrom<Vec<StateVariable>> for StateFactors {
    type Error = Error;

    fn try_from(variables: Vec<StateVariable>) -> Result<Self> {
        Self::new(variables)
    }
}

impl From<StateFactors> for Vec<StateVariable> {
    fn from(factors: StateFactors) -> Self {
        factors.variables
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn var(name: &str, n: usize, fully_observed: bool) -> StateVariable {
        StateVariable {
            name: name.into(),
            values: (0..n).map(|i| format!("v{i}")).collect(),
            fully_observed,
        }
    }

    #[test]
    fn flat_states_are_mixed_radix_with_the_first_variable_slowest() {
        let f = StateFactors::new(vec![var("a", 2, true), var("b", 3, false), var("c", 4, true)]).unwrap();
        assert_eq!(f.num_states(), 24);
        // s = (a * 3 + b) * 4 + c: a = 1, b = 2, c = 3 is 23; a = 1, b = 0, c = 2 is 14.
        assert_eq!((0..3).map(|v| f.value_of(23, v)).collect::<Vec<_>>(), [1, 2, 3]);
        assert_eq!((0..3).map(|v| f.value_of(14, v)).collect::<Vec<_>>(), [1, 0, 2]);
        // Observed class: a * 4 + c.
        assert_eq!(f.observed_class(23), 7);
        assert_eq!(f.observed_class(14), 6);
        assert_eq!(f.num_observed_classes(), 8);
        let hidden = StateFactors::new(vec![var("a", 2, false)]).unwrap();
        assert!(!hidden.has_observed());
        assert_eq!((hidden.observed_class(1), hidden.num_observed_classes()), (0, 1));
    }

    #[test]
    fn bad_variables_are_refused() {
        let message = |vars| StateFactors::new(vars).unwrap_err().to_string();
        assert!(message(vec![]).contains("at least one"));
        assert!(message(vec![var("a", 2, false), var("a", 2, true)]).contains("`a` is given twice"));
        assert!(message(vec![var("a", 0, false)]).contains("no values"));
        assert!(message(vec![var("a b", 1, false)]).contains("white space"));
        let mut spaced = var("a", 2, false);
        spaced.values[0] = "v 0".into();
        assert!(message(vec![spaced]).contains("`v 0`, which is empty or holds white space"));
        let mut twice = var("a", 2, false);
        twice.values[1] = "v0".into();
        assert!(message(vec![twice]).contains("value `v0` twice"));
        let huge = (0..33).map(|i| var(&format!("b{i}"), 2, false)).collect();
        assert!(message(huge).contains("2^32"));
    }
}
