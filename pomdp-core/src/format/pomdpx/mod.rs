//! Reader and writer for POMDPX, the factored XML model format of the
//! SARSOP solver (APPL; Kurniawati, Hsu, Lee, RSS 2008; "POMDPX File
//! Format", version 0.1).
//!
//! A POMDPX file declares state, observation, action and reward variables
//! and gives the model as conditional probability tables (`<CondProb>`)
//! and reward functions (`<Func>`) over them. The reader makes the model
//! flat: a flat state is the joint value of the state variables, the first
//! declared slowest; a flat observation the joint value of the observation
//! variables; `T` and `O` are the products of the tables, `R` their sum,
//! the start belief the product of the variables' start distributions.
//! The state variables and which of them are fully observed
//! (`fullyObs="true"`) stay with the model as its
//! [`StateFactors`](crate::StateFactors).
//!
//! It runs in stages, one module each:
//! - `xml` makes quick-xml's events a tree of elements with their offsets;
//! - `variables` reads `<Variable>`;
//! - `tables` reads each function's `<Var>` and `<Parent>`, so that the
//!   memory is estimated before any table exists, then its entries;
//! - `flatten` builds the flat model.
//!
//! `writer` writes a flat model back (see [`write_pomdpx`]).
//!
//! Rules where SARSOP's format leaves a choice (each documented in
//! `docs/file-formats.md`):
//! - names: with one state variable the flat states are its value names;
//!   with several, `x.3/rock.good` (`vnameCurr.value`, joined by `/`), and
//!   the same for observations;
//! - a fully observed variable that the observations do not reveal (the
//!   split fails [`StateFactors::check_split`](crate::StateFactors::check_split)) joins the flat
//!   observation, after the observation variables, with a warning: the
//!   flat model must let the agent see what the file says it sees;
//! - later entries of a table override earlier ones cell by cell; a
//!   transition or observation row that no entry sets is an error, and
//!   unset rewards are zero.

mod flatten;
mod tables;
mod variables;
mod writer;
mod xml;

pub use writer::write_pomdpx;

use self::flatten::{ObservationSpace, Space, Tables};
use self::tables::{Declared, Section};
use self::variables::{VarRef, Variables, unknown_element};
use self::xml::{Located, Node};
use crate::error::{Error, Result, SourcePos, echo};
use crate::format::footprint::{self, Footprint};
use crate::format::{Parsed, ReadOptions, Warning};

/// Reads a model from POMDPX text. `file` names the source in messages.
///
/// Errors are [`Error::Parse`] at the element that is wrong (its line and
/// column), for malformed XML, a missing or repeated section, an unknown
/// element, variable or value, a table of the wrong size, a probability
/// outside [0, 1] or a row that does not sum to one; and
/// [`Error::MemoryBudget`] where the flat model would take more memory than
/// [`crate::system_memory_budget`] ([`parse_pomdpx_with`] sets another).
///
/// # Examples
///
/// ```
/// use pomdp_core::parse_pomdpx;
///
/// // A coin that stays as it is, seen through a sensor right 80% of the time.
/// let text = r#"<pomdpx version="0.1">
///   <Discount>0.9</Discount>
///   <Variable>
///     <StateVar vnamePrev="coin_0" vnameCurr="coin_1"><ValueEnum>heads tails</ValueEnum></StateVar>
///     <ObsVar vname="seen"><ValueEnum>saw-heads saw-tails</ValueEnum></ObsVar>
///     <ActionVar vname="act"><ValueEnum>look</ValueEnum></ActionVar>
///     <RewardVar vname="r"/>
///   </Variable>
///   <InitialStateBelief><CondProb><Var>coin_0</Var><Parent>null</Parent>
///     <Parameter><Entry><Instance>-</Instance><ProbTable>uniform</ProbTable></Entry></Parameter>
///   </CondProb></InitialStateBelief>
///   <StateTransitionFunction><CondProb><Var>coin_1</Var><Parent>coin_0</Parent>
///     <Parameter><Entry><Instance>- -</Instance><ProbTable>identity</ProbTable></Entry></Parameter>
///   </CondProb></StateTransitionFunction>
///   <ObsFunction><CondProb><Var>seen</Var><Parent>coin_1</Parent>
///     <Parameter><Entry><Instance>- -</Instance><ProbTable>0.8 0.2 0.2 0.8</ProbTable></Entry></Parameter>
///   </CondProb></ObsFunction>
///   <RewardFunction><Func><Var>r</Var><Parent>coin_0</Parent>
///     <Parameter><Entry><Instance>tails</Instance><ValueTable>-1</ValueTable></Entry></Parameter>
///   </Func></RewardFunction>
/// </pomdpx>"#;
/// let model = parse_pomdpx(text, "coin.pomdpx")?.model;
/// assert_eq!(model.states().as_slice(), ["heads", "tails"]);
/// assert_eq!(model.observation(0).get(1, 0), 0.2);
/// assert_eq!((model.reward(0, 0), model.reward(1, 0)), (0.0, -1.0));
///
/// let bad = text.replace("0.8 0.2 0.2 0.8", "0.8 0.2 0.2");
/// let e = parse_pomdpx(&bad, "coin.pomdpx").unwrap_err();
/// assert!(e.to_string().starts_with("coin.pomdpx:16:47: <ProbTable> of `seen` has 3 numbers, expected 4"), "{e}");
/// # Ok::<(), pomdp_core::Error>(())
/// ```
pub fn parse_pomdpx(text: &str, file: &str) -> Result<Parsed> {
    parse_pomdpx_with(text, file, &ReadOptions::default())
}

/// [`parse_pomdpx`] with `options`: a file whose declared variables imply
/// a flat model larger than [`ReadOptions::memory_budget`] is refused with
/// [`Error::MemoryBudget`] at `<Variable>` before any table is allocated,
/// and at `<StateTransitionFunction>` when the transitions' nonzero
/// entries, counted from the tables, would take too much.
///
/// # Examples
///
/// ```
/// use pomdp_core::{Error, ReadOptions, parse_pomdpx_with};
///
/// // Forty binary state variables: 2^40 flat states.
/// let vars: String = (0..40)
///     .map(|i| format!("<StateVar vnamePrev=\"p{i}\" vnameCurr=\"c{i}\"><NumValues>2</NumValues></StateVar>"))
///     .collect();
/// let text = format!(
///     "<pomdpx><Discount>0.9</Discount>\n<Variable>{vars}<ActionVar vname=\"a\"><NumValues>1</NumValues></ActionVar></Variable></pomdpx>"
/// );
/// let e = parse_pomdpx_with(&text, "huge.pomdpx", &ReadOptions::with_memory_budget(1 << 30)).unwrap_err();
/// assert!(matches!(&e, Error::MemoryBudget { pos, .. } if pos.line == 2), "{e}");
/// ```
pub fn parse_pomdpx_with(text: &str, file: &str, options: &ReadOptions) -> Result<Parsed> {
    let text = super::without_bom(text);
    let at = Located { text, file };
    let budget = options.memory_budget;
    // The tree: the text once more, and at most one element per `<`.
    let tree = tree_bytes(text.len() as u64, text.bytes().filter(|&b| b == b'<').count() as u64);
    if tree > budget {
        return Err(Error::MemoryBudget {
            pos: SourcePos::new(file, 1, 1),
            what: "the file's XML elements".into(),
            estimated: tree,
            budget,
        });
    }
    let (root, elements) = xml::parse(&at)?;
    let tree = tree_bytes(text.len() as u64, elements);
    if root.name != "pomdpx" {
        return Err(at.error(
            &root,
            format!("the root element is <{}>, expected <pomdpx>", echo(&root.name)),
        ));
    }
    let sections = Sections::find(&root, &at)?;
    let discount = discount(sections.required(&root, "Discount", &at)?, &at)?;
    let variable_node = sections.required(&root, "Variable", &at)?;
    let vars = Variables::parse(variable_node, &at, budget)?;

    // The flat sizes alone, before the tables are even declared.
    let mut estimate = Estimate {
        tree,
        cells: 0,
        states: vars
            .states
            .iter()
            .fold(1u64, |n, s| n.saturating_mul(s.var.len() as u64)),
        actions: vars.action.len() as u64,
        observations: ObservationSpace::new(&vars, false).count as u64,
        entries: 0,
        name_chars: name_chars(&vars),
    };
    estimate.check(budget, at.pos(variable_node.offset), "the model declared")?;

    let belief = functions(&sections, &root, Section::InitialBelief, &vars, &at)?;
    let transitions = functions(&sections, &root, Section::Transition, &vars, &at)?;
    let observations = if vars.observations.is_empty() {
        match sections.get("ObsFunction") {
            Some(node) => functions_in(node, Section::Observation, &vars, &at)?,
            None => Vec::new(),
        }
    } else {
        functions(&sections, &root, Section::Observation, &vars, &at)?
    };
    let rewards = functions(&sections, &root, Section::Reward, &vars, &at)?;
    let belief = one_per_variable(belief, Section::InitialBelief, &sections, &vars, &at)?;
    let transitions = one_per_variable(transitions, Section::Transition, &sections, &vars, &at)?;
    let observations = one_per_variable(observations, Section::Observation, &sections, &vars, &at)?;

    let obs = ObservationSpace::new(&vars, false);
    let cells: u64 = [&belief, &transitions, &observations, &rewards]
        .into_iter()
        .flatten()
        .map(Declared::cells)
        .fold(0, u64::saturating_add);
    estimate.cells = cells;
    estimate.check(budget, at.pos(variable_node.offset), "the model declared")?;
    let Some(space) = Space::new(&vars) else {
        return Err(at.error(
            variable_node,
            "the state variables have more than 2^32 joint values, more flat states than a model can index",
        ));
    };
    let too_many = || {
        at.error(
            variable_node,
            "the flat observation matrices would have more cells than this machine can index",
        )
    };
    space.states.checked_mul(obs.count).ok_or_else(too_many)?;

    let fill = |list: Vec<Declared<'_>>| -> Result<Vec<tables::Table>> {
        list.iter().map(|d| tables::fill(d, &vars, &at)).collect()
    };
    let tables = Tables {
        belief: fill(belief)?,
        transitions: fill(transitions)?,
        observations: fill(observations)?,
        rewards: fill(rewards)?,
    };
    estimate.entries = flatten::transition_entries(&space, vars.action.len(), &tables);
    let transition_node = sections.required(&root, "StateTransitionFunction", &at)?;
    estimate.check(budget, at.pos(transition_node.offset), "the flat model's transitions")?;

    let invalid = |e: Error| at.error(&root, format!("invalid model: {e}"));
    let mut parts = flatten::flatten(&space, &vars, &tables, discount).map_err(invalid)?;
    let factors = flatten::state_factors(&vars).transpose().map_err(invalid)?;
    flatten::observation_parts(&mut parts, &space, &obs, &vars, &tables);
    let mut model = flatten::build(parts, factors.as_ref()).map_err(invalid)?;
    let mut warnings = Vec::new();
    if let Some(f) = factors.as_ref().filter(|f| f.has_observed()) {
        if let Err(why) = f.check_split(&model) {
            let observed: Vec<String> = vars
                .states
                .iter()
                .filter(|s| s.fully_observed)
                .map(|s| format!("`{}`", echo(&s.var.name)))
                .collect();
            let with = ObservationSpace::new(&vars, true);
            space.states.checked_mul(with.count).ok_or_else(too_many)?;
            estimate.observations = with.count as u64;
            estimate.check(
                budget,
                at.pos(variable_node.offset),
                "the flat model with the fully observed variables observed",
            )?;
            let first = vars
                .states
                .iter()
                .find(|s| s.fully_observed)
                .map_or(0, |s| s.var.offset);
            warnings.push(Warning {
                pos: at.pos(first),
                message: format!(
                    "the observation variables do not reveal the fully observed {} ({}); \
                     the flat observations are their joint values with the observation variables'",
                    observed.join(", "),
                    reason(&why)
                ),
            });
            let mut parts = model.to_parts();
            flatten::observation_parts(&mut parts, &space, &with, &vars, &tables);
            model = flatten::build(parts, Some(f)).map_err(invalid)?;
        }
    }
    Ok(Parsed { model, warnings })
}

/// The message of a split that fails, without its parameter's prefix.
fn reason(e: &Error) -> String {
    match e {
        Error::InvalidParameter(p) => p.message.clone(),
        other => other.to_string(),
    }
}

/// The memory of the element tree: its text and its elements.
fn tree_bytes(text: u64, elements: u64) -> u64 {
    text.saturating_mul(2)
        .saturating_add(elements.saturating_mul(xml::BYTES_PER_ELEMENT))
}

/// Characters of the flat names, estimated: each flat state's name holds
/// every variable's name and longest value; actions and observations
/// likewise.
fn name_chars(vars: &Variables) -> u64 {
    let longest = |values: &[String]| values.iter().map(String::len).max().unwrap_or(0) as u64;
    let per_state: u64 = vars
        .states
        .iter()
        .map(|s| s.var.name.len() as u64 + 2 + longest(&s.var.values))
        .sum();
    let states = vars
        .states
        .iter()
        .fold(1u64, |n, s| n.saturating_mul(s.var.len() as u64));
    let per_obs: u64 = vars
        .observations
        .iter()
        .map(|o| o.name.len() as u64 + 2 + longest(&o.values))
        .sum();
    let observations = vars
        .observations
        .iter()
        .fold(1u64, |n, o| n.saturating_mul(o.len() as u64));
    states
        .saturating_mul(per_state)
        .saturating_add(observations.saturating_mul(per_obs))
        .saturating_add((vars.action.len() as u64).saturating_mul(longest(&vars.action.values)))
}

/// What the memory estimate counts.
struct Estimate {
    tree: u64,
    cells: u64,
    states: u64,
    actions: u64,
    observations: u64,
    /// Nonzero transition probabilities; 0 before they are counted (then
    /// one per row, the least a model holds).
    entries: u64,
    name_chars: u64,
}

impl Estimate {
    fn check(&self, budget: u64, pos: SourcePos, what: &str) -> Result<()> {
        let rows = self.states.saturating_mul(self.actions);
        // The building storage: one action's observation cells and one
        // action's transition rows beside the finished matrices.
        let building = self
            .states
            .saturating_mul(self.observations)
            .saturating_mul(8)
            .saturating_add(self.entries.saturating_mul(16) / self.actions.max(1));
        let f = Footprint {
            text: 0,
            names: self
                .states
                .saturating_add(self.actions)
                .saturating_add(self.observations),
            name_chars: self.name_chars,
            states: self.states,
            actions: self.actions,
            observations: self.observations,
            entries: self.entries.max(rows),
            // Each table cell: its value and its row's entry number.
            reader: self
                .tree
                .saturating_add(self.cells.saturating_mul(12))
                .saturating_add(building),
        };
        let estimated = f.bytes();
        if estimated > budget {
            return Err(Error::MemoryBudget {
                pos,
                what: format!(
                    "{what} ({}, {})",
                    f.sizes(),
                    footprint::count(self.cells, "table cell", "table cells")
                ),
                estimated,
                budget,
            });
        }
        Ok(())
    }
}

/// The sections of `<pomdpx>`, each at most once.
struct Sections<'n> {
    found: Vec<(&'static str, &'n Node)>,
}

impl<'n> Sections<'n> {
    const NAMES: [&'static str; 7] = [
        "Description",
        "Discount",
        "Variable",
        "InitialStateBelief",
        "StateTransitionFunction",
        "ObsFunction",
        "RewardFunction",
    ];

    fn find(root: &'n Node, at: &Located<'_>) -> Result<Self> {
        let mut found: Vec<(&'static str, &'n Node)> = Vec::new();
        for child in &root.children {
            let Some(&name) = Self::NAMES.iter().find(|&&n| n == child.name) else {
                let message = if child.name == "TerminalStateRewardFunction" {
                    "<TerminalStateRewardFunction> is not supported: give terminal rewards in <RewardFunction>".into()
                } else {
                    format!("unknown element <{}> in <pomdpx>", echo(&child.name))
                };
                return Err(at.error(child, message));
            };
            if found.iter().any(|(n, _)| *n == name) {
                return Err(at.error(child, format!("a second <{name}> in <pomdpx>")));
            }
            found.push((name, child));
        }
        Ok(Self { found })
    }

    fn get(&self, name: &str) -> Option<&'n Node> {
        self.found.iter().find(|(n, _)| *n == name).map(|(_, node)| *node)
    }

    fn required(&self, root: &Node, name: &str, at: &Located<'_>) -> Result<&'n Node> {
        self.get(name)
            .ok_or_else(|| at.error(root, format!("<pomdpx> has no <{name}>")))
    }
}

/// The `<Discount>`, in (0, 1].
fn discount(node: &Node, at: &Located<'_>) -> Result<f64> {
    let text = node.text.trim();
    text.parse::<f64>()
        .ok()
        .filter(|d| *d > 0.0 && *d <= 1.0)
        .ok_or_else(|| at.error(node, format!("<Discount> `{}` is not a number in (0, 1]", echo(text))))
}

/// The declared functions of a section that must be present.
fn functions<'n>(
    sections: &Sections<'n>,
    root: &Node,
    section: Section,
    vars: &Variables,
    at: &Located<'_>,
) -> Result<Vec<Declared<'n>>> {
    functions_in(sections.required(root, section.element(), at)?, section, vars, at)
}

fn functions_in<'n>(node: &'n Node, section: Section, vars: &Variables, at: &Located<'_>) -> Result<Vec<Declared<'n>>> {
    node.children
        .iter()
        .map(|child| {
            if child.name != section.function() {
                return Err(unknown_element(child, &child.name, section.element(), at));
            }
            tables::declare(child, section, vars, at)
        })
        .collect()
}

/// The functions of a section of conditional probabilities in the order of
/// their variables, one each: a variable without one, or with two, is an
/// error.
fn one_per_variable<'n>(
    list: Vec<Declared<'n>>,
    section: Section,
    sections: &Sections<'n>,
    vars: &Variables,
    at: &Located<'_>,
) -> Result<Vec<Declared<'n>>> {
    let count = if section == Section::Observation {
        vars.observations.len()
    } else {
        vars.states.len()
    };
    let mut slots: Vec<Option<Declared<'n>>> = (0..count).map(|_| None).collect();
    for d in list {
        let (VarRef::Prev(i) | VarRef::Curr(i) | VarRef::Obs(i)) = d.target else {
            return Err(at.error(d.node, "a function of no variable of this section"));
        };
        let Some(slot) = slots.get_mut(i) else {
            return Err(at.error(d.node, "a function of no variable of this section"));
        };
        if slot.is_some() {
            return Err(at.error(
                d.node,
                format!(
                    "a second <{}> of `{}` in <{}>",
                    section.function(),
                    echo(vars.name(d.target)),
                    section.element()
                ),
            ));
        }
        *slot = Some(d);
    }
    let offset = sections.get(section.element()).map_or(0, |n| n.offset);
    slots
        .into_iter()
        .enumerate()
        .map(|(i, slot)| {
            slot.ok_or_else(|| {
                let name = if section == Section::Observation {
                    vars.observations[i].name.as_str()
                } else {
                    vars.states[i].var.name.as_str()
                };
                at.error_at(
                    offset,
                    format!("<{}> gives no <CondProb> of `{}`", section.element(), echo(name)),
                )
            })
        })
        .collect()
}
