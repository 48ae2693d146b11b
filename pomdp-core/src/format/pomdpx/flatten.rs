//! A factored POMDPX model made flat: states as the joint values of the
//! state variables, observations as the joint values of the observation
//! variables (and of the fully observed state variables where the
//! observations do not reveal them), `T`, `O`, `R` and the start belief as
//! products and sums of the tables.

use super::tables::Table;
use super::variables::{VarRef, Variables};
use crate::error::Result;
use crate::factors::{StateFactors, StateVariable};
use crate::model::{ModelParts, ObservationMatrix, Pomdp};
use crate::sparse::SparseMatrix;

/// The tables of a file, each section's in the order of its variables.
pub(super) struct Tables {
    /// One per state variable.
    pub belief: Vec<Table>,
    /// One per state variable.
    pub transitions: Vec<Table>,
    /// One per observation variable.
    pub observations: Vec<Table>,
    /// Any number, summed.
    pub rewards: Vec<Table>,
}

/// The flat state space: the value counts of the state variables and the
/// mixed-radix decoding of a flat state.
pub(super) struct Space {
    counts: Vec<usize>,
    pub states: usize,
}

impl Space {
    /// The space of `vars`' state variables; `None` when it has more than
    /// 2^32 states, which no flat model can index.
    pub fn new(vars: &Variables) -> Option<Self> {
        let counts: Vec<usize> = vars.states.iter().map(|s| s.var.len()).collect();
        let states = counts
            .iter()
            .try_fold(1usize, |n, &c| n.checked_mul(c))
            .filter(|&n| u32::try_from(n).is_ok())?;
        Some(Self { counts, states })
    }

    /// Writes the values of flat state `s` into `digits`.
    fn decode(&self, mut s: usize, digits: &mut [usize]) {
        for (d, &c) in digits.iter_mut().zip(&self.counts).rev() {
            *d = s % c;
            s /= c;
        }
    }
}

/// Calls `visit(a, s, supports)` for every action and state, with the
/// nonzero entries `(value, probability)` of each state variable's next
/// value.
fn for_each_row(
    space: &Space,
    actions: usize,
    tables: &Tables,
    mut visit: impl FnMut(usize, usize, &[Vec<(usize, f64)>]) -> Result<()>,
) -> Result<()> {
    let n = space.counts.len();
    let mut digits = vec![0usize; n];
    let mut supports: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    for a in 0..actions {
        for s in 0..space.states {
            space.decode(s, &mut digits);
            for (support, table) in supports.iter_mut().zip(&tables.transitions) {
                let row = table.row(|r| match r {
                    VarRef::Action => a,
                    VarRef::Prev(i) => digits[i],
                    _ => 0,
                });
                support.clear();
                support.extend(row.iter().enumerate().filter(|(_, p)| **p > 0.0).map(|(v, &p)| (v, p)));
            }
            visit(a, s, &supports)?;
        }
    }
    Ok(())
}

/// The number of nonzero transition probabilities the flat model will
/// hold, for the memory estimate.
pub(super) fn transition_entries(space: &Space, actions: usize, tables: &Tables) -> u64 {
    let mut total = 0u64;
    // `visit` never fails.
    let _ = for_each_row(space, actions, tables, |_, _, supports| {
        let row = supports.iter().fold(1u64, |n, s| n.saturating_mul(s.len() as u64));
        total = total.saturating_add(row);
        Ok(())
    });
    total
}

/// The flat transition matrices, one per action.
fn transitions(space: &Space, actions: usize, tables: &Tables) -> Result<Vec<SparseMatrix>> {
    let mut matrices = Vec::with_capacity(actions);
    let mut rows: Vec<Vec<(u32, f64)>> = Vec::with_capacity(space.states);
    for_each_row(space, actions, tables, |_, s, supports| {
        // The product of the supports, in increasing flat order (the first
        // variable slowest).
        let mut row = vec![(0u32, 1.0f64)];
        for (support, &count) in supports.iter().zip(&space.counts) {
            let mut next = Vec::with_capacity(row.len() * support.len());
            for &(base, p) in &row {
                for &(v, q) in support {
                    // Below the state count, which fits in `u32`.
                    next.push((base * count as u32 + v as u32, p * q));
                }
            }
            row = next;
        }
        rows.push(row);
        if s + 1 == space.states {
            matrices.push(SparseMatrix::from_rows(space.states, std::mem::take(&mut rows))?);
        }
        Ok(())
    })?;
    Ok(matrices)
}

/// How the flat observation is made: the observation variables' joint
/// value, then (when `with_observed`) the fully observed state variables'.
pub(super) struct ObservationSpace {
    /// `(value count, source)` per part, slowest first.
    parts: Vec<(usize, Part)>,
    pub count: usize,
}

#[derive(Clone, Copy)]
enum Part {
    Observation(usize),
    State(usize),
}

impl ObservationSpace {
    pub fn new(vars: &Variables, with_observed: bool) -> Self {
        let mut parts: Vec<(usize, Part)> = vars
            .observations
            .iter()
            .enumerate()
            .map(|(j, v)| (v.len(), Part::Observation(j)))
            .collect();
        if with_observed {
            for (i, s) in vars.states.iter().enumerate() {
                if s.fully_observed {
                    parts.push((s.var.len(), Part::State(i)));
                }
            }
        }
        let count = parts.iter().fold(1usize, |n, (c, _)| n.saturating_mul(*c));
        Self { parts, count }
    }

    /// The flat observations' names: one part's value names as they are;
    /// several parts as `var.value` joined by `/`; `none` for no part.
    fn names(&self, vars: &Variables) -> Vec<String> {
        let labels: Vec<(&str, &[String])> = self
            .parts
            .iter()
            .map(|&(_, part)| match part {
                Part::Observation(j) => (
                    vars.observations[j].name.as_str(),
                    vars.observations[j].values.as_slice(),
                ),
                Part::State(i) => (vars.states[i].var.name.as_str(), vars.states[i].var.values.as_slice()),
            })
            .collect();
        if labels.is_empty() {
            return vec!["none".into()];
        }
        joint_names(&labels)
    }
}

/// The names of the joint values of `parts` (name, values), the first
/// slowest: a lone part's values as they are, several as `name.value`
/// joined by `/`.
pub(super) fn joint_names(parts: &[(&str, &[String])]) -> Vec<String> {
    if let [(_, values)] = parts {
        return values.to_vec();
    }
    let mut names = vec![String::new()];
    for (i, (name, values)) in parts.iter().enumerate() {
        let mut next = Vec::with_capacity(names.len() * values.len());
        for prefix in &names {
            for value in values.iter() {
                let sep = if i == 0 { "" } else { "/" };
                next.push(format!("{prefix}{sep}{name}.{value}"));
            }
        }
        names = next;
    }
    names
}

/// The observation matrices, one per action.
fn observations(space: &Space, obs: &ObservationSpace, actions: usize, tables: &Tables) -> Vec<ObservationMatrix> {
    let (ns, no) = (space.states, obs.count);
    let mut digits = vec![0usize; space.counts.len()];
    let mut matrices = Vec::with_capacity(actions);
    let mut cells = vec![0.0f64; ns * no];
    for a in 0..actions {
        cells.fill(0.0);
        for s in 0..ns {
            space.decode(s, &mut digits);
            let mut joint = vec![(0usize, 1.0f64)];
            for &(count, part) in &obs.parts {
                let mut next = Vec::with_capacity(joint.len());
                match part {
                    Part::Observation(j) => {
                        let row = tables.observations[j].row(|r| match r {
                            VarRef::Action => a,
                            VarRef::Curr(i) => digits[i],
                            _ => 0,
                        });
                        for &(base, p) in &joint {
                            for (v, &q) in row.iter().enumerate() {
                                if q > 0.0 {
                                    next.push((base * count + v, p * q));
                                }
                            }
                        }
                    }
                    Part::State(i) => next.extend(joint.iter().map(|&(base, p)| (base * count + digits[i], p))),
                }
                joint = next;
            }
            for (o, p) in joint {
                cells[s * no + o] = p;
            }
        }
        matrices.push(ObservationMatrix::from_fn(ns, no, |s, o| cells[s * no + o]));
    }
    matrices
}

/// `R(s, a)`: the sum of the reward tables, each taken in expectation over
/// the next state where it depends on it.
fn rewards(space: &Space, actions: usize, tables: &Tables, t: &[SparseMatrix]) -> Vec<Vec<f64>> {
    let ns = space.states;
    let n = space.counts.len();
    let mut digits = vec![0usize; n];
    let mut next = vec![0usize; n];
    let mut rewards = vec![vec![0.0; ns]; actions];
    for (a, column) in rewards.iter_mut().enumerate() {
        for (s, r) in column.iter_mut().enumerate() {
            space.decode(s, &mut digits);
            for table in &tables.rewards {
                if table.has_current_parent() {
                    let (cols, probs) = t[a].row(s);
                    for (&s2, &p) in cols.iter().zip(probs) {
                        space.decode(s2 as usize, &mut next);
                        *r += p * table.row(|v| match v {
                            VarRef::Action => a,
                            VarRef::Prev(i) => digits[i],
                            VarRef::Curr(i) => next[i],
                            _ => 0,
                        })[0];
                    }
                } else {
                    *r += table.row(|v| match v {
                        VarRef::Action => a,
                        VarRef::Prev(i) => digits[i],
                        _ => 0,
                    })[0];
                }
            }
        }
    }
    rewards
}

/// The flat start belief: the product of the variables' start
/// distributions.
fn start(space: &Space, tables: &Tables) -> Vec<f64> {
    let mut digits = vec![0usize; space.counts.len()];
    (0..space.states)
        .map(|s| {
            space.decode(s, &mut digits);
            tables
                .belief
                .iter()
                .zip(&digits)
                .map(|(table, &v)| table.row(|_| 0)[v])
                .product()
        })
        .collect()
}

/// The declared state variables, when there is more to declare than one
/// hidden variable (whose only factor is the flat state itself).
pub(super) fn state_factors(vars: &Variables) -> Option<Result<StateFactors>> {
    let declares = vars.states.len() > 1 || vars.states.iter().any(|s| s.fully_observed);
    declares.then(|| {
        StateFactors::new(
            vars.states
                .iter()
                .map(|s| StateVariable {
                    name: s.var.name.clone(),
                    values: s.var.values.clone(),
                    fully_observed: s.fully_observed,
                })
                .collect(),
        )
    })
}

/// The flat model's parts but the observations, which [`observation_parts`]
/// adds.
pub(super) fn flatten(space: &Space, vars: &Variables, tables: &Tables, discount: f64) -> Result<ModelParts> {
    let actions = vars.action.len();
    let transitions = transitions(space, actions, tables)?;
    let rewards = rewards(space, actions, tables, &transitions);
    let parts: Vec<(&str, &[String])> = vars
        .states
        .iter()
        .map(|s| (s.var.name.as_str(), s.var.values.as_slice()))
        .collect();
    Ok(ModelParts {
        states: joint_names(&parts),
        actions: vars.action.values.clone(),
        observations: Vec::new(),
        discount,
        start: start(space, tables),
        transitions,
        observation_probs: Vec::new(),
        rewards,
    })
}

/// Sets the observations of `parts` as `obs` makes them.
pub(super) fn observation_parts(
    parts: &mut ModelParts,
    space: &Space,
    obs: &ObservationSpace,
    vars: &Variables,
    tables: &Tables,
) {
    parts.observations = obs.names(vars);
    parts.observation_probs = observations(space, obs, vars.action.len(), tables);
}

/// Builds the model from its parts, with its factors.
pub(super) fn build(parts: ModelParts, factors: Option<&StateFactors>) -> Result<Pomdp> {
    let model = Pomdp::new(parts)?;
    match factors {
        Some(f) => model.with_state_factors(f.clone()),
        None => Ok(model),
    }
}
