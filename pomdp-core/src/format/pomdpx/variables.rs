//! The `<Variable>` section: state, observation, action and reward
//! variables, their values, and the names by which tables refer to them.

use std::collections::HashMap;

use super::xml::{Located, Node};
use crate::error::{Error, Result, echo};
use crate::format::footprint;

/// What a name in `<Var>` or `<Parent>` stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum VarRef {
    /// State variable `i` at the previous time step (its `vnamePrev`).
    Prev(usize),
    /// State variable `i` at the current time step (its `vnameCurr`).
    Curr(usize),
    /// Observation variable `i`.
    Obs(usize),
    /// The action variable.
    Action,
    /// Reward variable `i`.
    Reward(usize),
}

/// A variable with named values.
#[derive(Debug)]
pub(super) struct Var {
    pub name: String,
    pub values: Vec<String>,
    index: HashMap<String, usize>,
    /// The declaring element's offset, for messages.
    pub offset: usize,
}

impl Var {
    pub fn len(&self) -> usize {
        self.values.len()
    }

    pub fn value(&self, token: &str) -> Option<usize> {
        self.index.get(token).copied()
    }

    /// The values for a message: the first few, then how many more.
    pub fn listed(&self) -> String {
        const SHOWN: usize = 6;
        let mut shown: Vec<String> = self.values.iter().take(SHOWN).map(|v| echo(v).into_owned()).collect();
        if self.values.len() > SHOWN {
            shown.push(format!("… ({} values)", self.values.len()));
        }
        shown.join(" ")
    }
}

/// A state variable: its two names and whether it is fully observed.
#[derive(Debug)]
pub(super) struct StateVar {
    pub prev: String,
    /// `vnameCurr`, with the values.
    pub var: Var,
    pub fully_observed: bool,
}

/// Everything `<Variable>` declares.
#[derive(Debug)]
pub(super) struct Variables {
    pub states: Vec<StateVar>,
    pub observations: Vec<Var>,
    pub action: Var,
    pub rewards: Vec<String>,
    names: HashMap<String, VarRef>,
}

impl Variables {
    /// Reads `<Variable>`. Names of `NumValues` values are SARSOP's: `s0,
    /// s1, ...` for states, `o0, ...` for observations, `a0, ...` for
    /// actions.
    pub fn parse(node: &Node, at: &Located<'_>, budget: u64) -> Result<Self> {
        let mut states = Vec::new();
        let mut observations = Vec::new();
        let mut actions: Vec<Var> = Vec::new();
        let mut rewards = Vec::new();
        let mut names: HashMap<String, VarRef> = HashMap::new();
        let mut declare = |name: &str, what: VarRef, child: &Node| -> Result<()> {
            if name.is_empty() || name.chars().any(char::is_whitespace) {
                return Err(at.error(
                    child,
                    format!(
                        "<{}>: the variable name `{}` is empty or holds white space",
                        child.name,
                        echo(name)
                    ),
                ));
            }
            if names.insert(name.to_string(), what).is_some() {
                return Err(at.error(
                    child,
                    format!("<{}>: the variable name `{}` is declared twice", child.name, echo(name)),
                ));
            }
            Ok(())
        };
        for child in &node.children {
            match child.name.as_str() {
                "StateVar" => {
                    let i = states.len();
                    let prev = required_attribute(child, "vnamePrev", at)?;
                    let curr = required_attribute(child, "vnameCurr", at)?;
                    declare(prev, VarRef::Prev(i), child)?;
                    declare(curr, VarRef::Curr(i), child)?;
                    let fully_observed = match child.attribute("fullyObs") {
                        None | Some("false") => false,
                        Some("true") => true,
                        Some(other) => {
                            return Err(at.error(
                                child,
                                format!(
                                    "<StateVar>: fullyObs=\"{}\" is neither \"true\" nor \"false\"",
                                    echo(other)
                                ),
                            ));
                        }
                    };
                    let var = values(child, curr, 's', at, budget)?;
                    states.push(StateVar {
                        prev: prev.to_string(),
                        var,
                        fully_observed,
                    });
                }
                "ObsVar" => {
                    let name = required_attribute(child, "vname", at)?;
                    declare(name, VarRef::Obs(observations.len()), child)?;
                    observations.push(values(child, name, 'o', at, budget)?);
                }
                "ActionVar" => {
                    if !actions.is_empty() {
                        return Err(at.error(
                            child,
                            "a second <ActionVar>: this reader takes one action variable, as SARSOP does",
                        ));
                    }
                    let name = required_attribute(child, "vname", at)?;
                    declare(name, VarRef::Action, child)?;
                    actions.push(values(child, name, 'a', at, budget)?);
                }
                "RewardVar" => {
                    let name = required_attribute(child, "vname", at)?;
                    declare(name, VarRef::Reward(rewards.len()), child)?;
                    rewards.push(name.to_string());
                }
                other => return Err(unknown_element(child, other, "Variable", at)),
            }
        }
        if states.is_empty() {
            return Err(at.error(node, "<Variable> declares no <StateVar>"));
        }
        let Some(action) = actions.pop() else {
            return Err(at.error(node, "<Variable> declares no <ActionVar>"));
        };
        Ok(Self {
            states,
            observations,
            action,
            rewards,
            names,
        })
    }

    pub fn lookup(&self, name: &str) -> Option<VarRef> {
        self.names.get(name).copied()
    }

    /// The variable's values; `None` for a reward variable, which has none.
    pub fn var(&self, r: VarRef) -> Option<&Var> {
        match r {
            VarRef::Prev(i) | VarRef::Curr(i) => self.states.get(i).map(|s| &s.var),
            VarRef::Obs(i) => self.observations.get(i),
            VarRef::Action => Some(&self.action),
            VarRef::Reward(_) => None,
        }
    }

    /// The name by which the file refers to `r`.
    pub fn name(&self, r: VarRef) -> &str {
        match r {
            VarRef::Prev(i) => self.states.get(i).map_or("", |s| s.prev.as_str()),
            VarRef::Reward(i) => self.rewards.get(i).map_or("", String::as_str),
            other => self.var(other).map_or("", |v| v.name.as_str()),
        }
    }

    /// The number of values of `r` (1 for a reward variable).
    pub fn count(&self, r: VarRef) -> usize {
        self.var(r).map_or(1, Var::len)
    }
}

fn required_attribute<'n>(node: &'n Node, name: &str, at: &Located<'_>) -> Result<&'n str> {
    node.attribute(name)
        .ok_or_else(|| at.error(node, format!("<{}> lacks the attribute {name}", node.name)))
}

/// The error for an element that `parent` does not hold.
pub(super) fn unknown_element(node: &Node, name: &str, parent: &str, at: &Located<'_>) -> Error {
    at.error(node, format!("unknown element <{}> in <{parent}>", echo(name)))
}

/// The values of a variable element: its one `<ValueEnum>` or `<NumValues>`.
fn values(node: &Node, name: &str, prefix: char, at: &Located<'_>, budget: u64) -> Result<Var> {
    let mut found: Option<Vec<String>> = None;
    for child in &node.children {
        let list = match child.name.as_str() {
            "ValueEnum" => {
                let list: Vec<String> = child.text.split_whitespace().map(String::from).collect();
                if let Some(bad) = list.iter().find(|v| matches!(v.as_str(), "*" | "-")) {
                    return Err(at.error(
                        child,
                        format!(
                            "<ValueEnum> of `{}`: `{bad}` cannot be a value name, it is a wildcard of <Instance>",
                            echo(name)
                        ),
                    ));
                }
                list
            }
            "NumValues" => {
                let text = child.text.trim();
                let n: u64 = text.parse().ok().filter(|&n| n > 0).ok_or_else(|| {
                    at.error(
                        child,
                        format!(
                            "<NumValues> of `{}`: `{}` is not a positive integer",
                            echo(name),
                            echo(text)
                        ),
                    )
                })?;
                let estimated = footprint::numbered_names(n).bytes().saturating_add(n);
                if estimated > budget {
                    return Err(Error::MemoryBudget {
                        pos: at.pos(child.offset),
                        what: format!("the {n} value names of `{}`", echo(name)),
                        estimated,
                        budget,
                    });
                }
                (0..n).map(|i| format!("{prefix}{i}")).collect()
            }
            other => return Err(unknown_element(child, other, &node.name, at)),
        };
        if found.is_some() {
            return Err(at.error(
                child,
                format!("`{}` has a second <ValueEnum> or <NumValues>", echo(name)),
            ));
        }
        if list.is_empty() {
            return Err(at.error(child, format!("<ValueEnum> of `{}` lists no values", echo(name))));
        }
        found = Some(list);
    }
    let values = found.ok_or_else(|| {
        at.error(
            node,
            format!(
                "<{}> `{}` has neither <ValueEnum> nor <NumValues>",
                node.name,
                echo(name)
            ),
        )
    })?;
    let mut index = HashMap::with_capacity(values.len());
    for (i, v) in values.iter().enumerate() {
        if index.insert(v.clone(), i).is_some() {
            return Err(at.error(
                node,
                format!(
                    "<{}> `{}`: the value `{}` is listed twice",
                    node.name,
                    echo(name),
                    echo(v)
                ),
            ));
        }
    }
    Ok(Var {
        name: name.to_string(),
        values,
        index,
        offset: node.offset,
    })
}
