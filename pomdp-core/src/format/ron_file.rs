//! The native RON form of a model, which domains write and read.
//!
//! Transitions are stored sparse, as `(end state, probability)` lists per
//! action and start state; observation matrices as dense rows per action and
//! end state; rewards as `R(s, a)` lists per action. Reading validates the
//! model as [`Pomdp::new`] does, and more strictly: a transition row may
//! name an end state only once, an unknown field is an error, and every
//! name must be one that a `.POMDP` file can hold
//! ([`crate::format::pomdp::is_pomdp_name`]) unless the names are the
//! numbers `0, 1, 2, ...`, so that a RON model converts to `.POMDP` and
//! back. Each part is checked where it stands, so that the error carries
//! RON's line and column; what needs the whole (sizes, end states below
//! the number of states) names the field path, `transitions[2][5]`.

mod checks;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, SourcePos, echo, echo_at_most};
use crate::factors::StateFactors;
use crate::format::footprint::{self, Footprint};
use crate::format::{Parsed, ReadOptions};
use crate::model::{ModelParts, ObservationMatrix, Pomdp};
use crate::sparse::SparseMatrix;

/// The serialised layout of a [`Pomdp`]. Built in code it is unvalidated:
/// converting it into a `Pomdp` (`TryFrom`) checks it as [`Pomdp::new`]
/// does, and refuses a transition row that names an end state twice.
/// Deserialised, each part is checked as it is read (names, probabilities,
/// row sums, end states given twice), and a field that is not one of these
/// is an error.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelData {
    /// State names, in index order.
    #[serde(deserialize_with = "checks::states")]
    pub states: Vec<String>,
    /// Action names, in index order.
    #[serde(deserialize_with = "checks::actions")]
    pub actions: Vec<String>,
    /// Observation names, in index order.
    #[serde(deserialize_with = "checks::observations")]
    pub observations: Vec<String>,
    /// The discount factor, in (0, 1].
    #[serde(deserialize_with = "checks::discount_field")]
    pub discount: f64,
    /// The start belief, one probability per state.
    #[serde(deserialize_with = "checks::start_field")]
    pub start: Vec<f64>,
    /// `[action][start state] -> [(end state, probability)]`, each end
    /// state at most once per row.
    #[serde(deserialize_with = "checks::transitions")]
    pub transitions: Vec<Vec<Vec<(u32, f64)>>>,
    /// `[action][end state][observation]`.
    #[serde(deserialize_with = "checks::observation_probs")]
    pub observation_probs: Vec<Vec<Vec<f64>>>,
    /// `[action][state]`.
    #[serde(deserialize_with = "checks::rewards")]
    pub rewards: Vec<Vec<f64>>,
    /// The terminal states ([`Pomdp::with_terminal_states`]); left out of
    /// the file when there are none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub terminal: Vec<usize>,
    /// The state variables whose joint value the state is
    /// ([`Pomdp::with_state_factors`]); left out of the file when the
    /// model declares none, so that files written before it read as they
    /// did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub state_factors: Option<StateFactors>,
}

impl From<&Pomdp> for ModelData {
    fn from(m: &Pomdp) -> Self {
        let na = m.num_actions();
        Self {
            states: m.states().as_slice().to_vec(),
            actions: m.actions().as_slice().to_vec(),
            observations: m.observations().as_slice().to_vec(),
            discount: m.discount(),
            start: m.start().to_vec(),
            transitions: (0..na)
                .map(|a| {
                    m.transition(a)
                        .rows()
                        .map(|(c, v)| c.iter().copied().zip(v.iter().copied()).collect())
                        .collect()
                })
                .collect(),
            observation_probs: (0..na)
                .map(|a| {
                    let b = m.observation(a);
                    (0..b.states())
                        .map(|s| (0..b.observations()).map(|o| b.get(s, o)).collect())
                        .collect()
                })
                .collect(),
            rewards: (0..na).map(|a| m.reward_column(a).to_vec()).collect(),
            terminal: m.terminal_states(),
            state_factors: m.state_factors().cloned(),
        }
    }
}

impl From<Pomdp> for ModelData {
    fn from(m: Pomdp) -> Self {
        Self::from(&m)
    }
}

impl TryFrom<ModelData> for Pomdp {
    type Error = Error;

    fn try_from(d: ModelData) -> Result<Self> {
        checks::model(&d)?;
        let ns = d.states.len();
        // Each action's rows are freed once its matrix is built.
        let transitions = d
            .transitions
            .into_iter()
            .map(|rows| SparseMatrix::from_rows(ns, rows))
            .collect::<Result<Vec<_>>>()?;
        // Each action's rows are freed once its matrix is built.
        let observation_probs = d
            .observation_probs
            .into_iter()
            .map(|rows| ObservationMatrix::from_rows(&rows))
            .collect::<Result<Vec<_>>>()?;
        let model = Pomdp::new(ModelParts {
            states: d.states,
            actions: d.actions,
            observations: d.observations,
            discount: d.discount,
            start: d.start,
            transitions,
            observation_probs,
            rewards: d.rewards,
        })?
        .with_terminal_states(&d.terminal)?;
        match d.state_factors {
            Some(factors) => model.with_state_factors(factors),
            None => Ok(model),
        }
    }
}

impl Serialize for Pomdp {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        ModelData::from(self).serialize(serializer)
    }
}

impl<'de> Deserialize<'de> for Pomdp {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> std::result::Result<Self, D::Error> {
        let data = ModelData::deserialize(deserializer)?;
        Pomdp::try_from(data).map_err(serde::de::Error::custom)
    }
}

/// Reads a model from RON text. `file` names the source in messages.
///
/// A syntax or shape error, or a part that fails its check (a name, a
/// probability, a row), is [`Error::Parse`] at the line and column RON
/// reports, its message naming the field path (`transitions[0][1]`); a
/// model whose parts disagree (sizes, end states out of range) is
/// [`Error::Parse`] at line 1, column 1, naming the path. A model over
/// [`crate::system_memory_budget`] is [`Error::MemoryBudget`]
/// ([`parse_ron_with`] sets another budget). The warnings are
/// those of [`parse_pomdp`](crate::parse_pomdp)'s kind; RON has none today,
/// so the list is empty, but callers handle both formats alike.
///
/// # Examples
///
/// ```
/// use pomdp_core::{parse_pomdp, parse_ron, write_ron};
///
/// let text = "discount: 0.9\nvalues: reward\nstates: 2\nactions: 1\nobservations: 1\n\
///             T: * uniform\nO: * uniform\nR: * : 0 : * : * 1\n";
/// let model = parse_pomdp(text, "m.pomdp")?.model;
/// let ron = write_ron(&model)?;
/// assert!(ron.starts_with("ModelData("));
/// assert_eq!(parse_ron(&ron, "m.ron")?.model, model);
/// assert!(parse_ron("ModelData(", "cut.ron").is_err());
/// # Ok::<(), pomdp_core::Error>(())
/// ```
pub fn parse_ron(text: &str, file: &str) -> Result<Parsed> {
    parse_ron_with(text, file, &ReadOptions::default())
}

/// [`parse_ron`] with `options`: a model that would take more memory than
/// [`ReadOptions::memory_budget`] once built is refused with
/// [`Error::MemoryBudget`] before it is built. (The RON text declares no
/// sizes: what it gives is read as it comes.)
pub fn parse_ron_with(text: &str, file: &str, options: &ReadOptions) -> Result<Parsed> {
    let text = super::without_bom(text);
    let data: ModelData =
        ron::from_str(text).map_err(|e| Error::parse(SourcePos::of_ron(file, &e), ron_message(&e.code)))?;
    let footprint = data.footprint(text.len() as u64);
    let estimated = footprint.bytes();
    if estimated > options.memory_budget {
        return Err(Error::MemoryBudget {
            pos: SourcePos::new(file, 1, 1),
            what: format!(
                "the model read ({}, {})",
                footprint.sizes(),
                footprint::count(footprint.entries, "transition probability", "transition probabilities"),
            ),
            estimated,
            budget: options.memory_budget,
        });
    }
    // A model that is well-formed RON but invalid has no one position; the
    // message names the matrix and row.
    let model =
        Pomdp::try_from(data).map_err(|e| Error::parse(SourcePos::new(file, 1, 1), format!("invalid model: {e}")))?;
    Ok(Parsed {
        model,
        warnings: Vec::new(),
    })
}

impl ModelData {
    /// The memory of building the model from this data, with the data
    /// itself (read from `text` bytes) held meanwhile.
    fn footprint(&self, text: u64) -> Footprint {
        let len = |n: usize| n as u64;
        let names = [&self.states, &self.actions, &self.observations];
        // A vector's header and its elements.
        let vec = |n: usize, each: u64| 24 + len(n) * each;
        let transitions: u64 = self.transitions.iter().flatten().map(|row| vec(row.len(), 16)).sum();
        let observations: u64 = self
            .observation_probs
            .iter()
            .flatten()
            .map(|row| vec(row.len(), 8))
            .sum();
        let rewards: u64 = self.rewards.iter().map(|row| vec(row.len(), 8)).sum();
        Footprint {
            text,
            names: names.iter().map(|n| len(n.len())).sum(),
            name_chars: names.iter().flat_map(|n| n.iter()).map(|n| len(n.len())).sum(),
            states: len(self.states.len()),
            actions: len(self.actions.len()),
            observations: len(self.observations.len()),
            entries: self.transitions.iter().flatten().map(|row| len(row.len())).sum(),
            reader: transitions + observations + rewards,
        }
    }
}

/// Writes a model as RON text: a pretty-printed [`ModelData`], which
/// [`parse_ron`] reads back to an equal model. [`Error::RonWrite`] if
/// serialisation fails.
pub fn write_ron(model: &Pomdp) -> Result<String> {
    let config = ron::ser::PrettyConfig::new().depth_limit(3).struct_names(true);
    ron::ser::to_string_pretty(&ModelData::from(model), config).map_err(|e| Error::RonWrite(e.to_string()))
}

/// The most characters of a RON error message repeated as it is: messages
/// of serde and RON may quote a whole string of the input.
const MAX_RON_MESSAGE_CHARS: usize = 200;

/// The message of a RON error, with every piece of the input it quotes
/// shortened and escaped by [`echo`].
fn ron_message(code: &ron::Error) -> String {
    use ron::Error as E;
    let one_of = |expected: &[&str]| {
        let quoted: Vec<String> = expected.iter().map(|e| format!("`{e}`")).collect();
        quoted.join(", ")
    };
    let inside = |outer: &Option<String>| outer.as_ref().map_or(String::new(), |o| format!(" in `{}`", echo(o)));
    match code {
        E::NoSuchStructField { expected, found, outer } => format!(
            "unknown field `{}`{}; expected one of {}",
            echo(found),
            inside(outer),
            one_of(expected)
        ),
        E::NoSuchEnumVariant { expected, found, outer } => format!(
            "unknown variant `{}`{}; expected one of {}",
            echo(found),
            inside(outer),
            one_of(expected)
        ),
        E::ExpectedDifferentStructName { expected, found } => {
            format!("expected struct `{expected}`, found `{}`", echo(found))
        }
        E::InvalidIdentifier(name) | E::SuggestRawIdentifier(name) => format!("invalid identifier `{}`", echo(name)),
        E::NoSuchExtension(name) => format!("no RON extension named `{}`", echo(name)),
        other => echo_at_most(&other.to_string(), MAX_RON_MESSAGE_CHARS).into_owned(),
    }
}
