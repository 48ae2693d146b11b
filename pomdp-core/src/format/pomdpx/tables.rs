//! The functions of a POMDPX file (`<CondProb>` and `<Func>`) as dense
//! tables over their parents' values: entries with `*` and `-`, the
//! keywords `uniform` and `identity`, and the checks of every row.

use super::variables::{VarRef, Variables, unknown_element};
use super::xml::{Located, Node};
use crate::error::{Result, echo};
use crate::model::PROBABILITY_TOLERANCE;

/// Which section a function belongs to: it decides the element, the
/// variables its `<Var>` and `<Parent>` may name, and its table's element.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Section {
    InitialBelief,
    Transition,
    Observation,
    Reward,
}

impl Section {
    pub fn element(self) -> &'static str {
        match self {
            Self::InitialBelief => "InitialStateBelief",
            Self::Transition => "StateTransitionFunction",
            Self::Observation => "ObsFunction",
            Self::Reward => "RewardFunction",
        }
    }

    /// `CondProb` or `Func`.
    pub fn function(self) -> &'static str {
        if self == Self::Reward { "Func" } else { "CondProb" }
    }

    fn table(self) -> &'static str {
        if self == Self::Reward {
            "ValueTable"
        } else {
            "ProbTable"
        }
    }
}

/// A function as its `<Var>` and `<Parent>` declare it, before its table
/// is read: enough to know its size.
pub(super) struct Declared<'n> {
    pub node: &'n Node,
    pub section: Section,
    pub target: VarRef,
    pub parents: Vec<VarRef>,
    /// The parents' value counts, then the target's (1 for a reward).
    pub dims: Vec<usize>,
    parameter: &'n Node,
}

impl Declared<'_> {
    /// The number of cells of the table (saturating).
    pub fn cells(&self) -> u64 {
        self.dims.iter().fold(1u64, |n, &d| n.saturating_mul(d as u64))
    }
}

/// A function's table: `values[row * width + v]` for the parents' joint
/// value `row` (mixed radix, the first parent slowest) and the target's
/// value `v`.
pub(super) struct Table {
    pub parents: Vec<VarRef>,
    pub width: usize,
    values: Vec<f64>,
    /// The stride of each parent in the row index.
    strides: Vec<usize>,
}

impl Table {
    /// The row for the parents' values that `value_of` gives.
    pub fn row(&self, value_of: impl Fn(VarRef) -> usize) -> &[f64] {
        let row: usize = self
            .parents
            .iter()
            .zip(&self.strides)
            .map(|(&p, &s)| value_of(p) * s)
            .sum();
        &self.values[row * self.width..(row + 1) * self.width]
    }

    /// Whether some parent is a state variable of the current step.
    pub fn has_current_parent(&self) -> bool {
        self.parents.iter().any(|p| matches!(p, VarRef::Curr(_)))
    }
}

/// The single child of `node` named `name`; an error if it is missing or
/// given twice.
pub(super) fn only_child<'n>(node: &'n Node, name: &str, at: &Located<'_>) -> Result<&'n Node> {
    let mut found = node.children_named(name);
    let first = found
        .next()
        .ok_or_else(|| at.error(node, format!("<{}> lacks <{name}>", node.name)))?;
    if let Some(second) = found.next() {
        return Err(at.error(second, format!("a second <{name}> in <{}>", node.name)));
    }
    Ok(first)
}

/// Reads a function's `<Var>` and `<Parent>`.
pub(super) fn declare<'n>(
    node: &'n Node,
    section: Section,
    vars: &Variables,
    at: &Located<'_>,
) -> Result<Declared<'n>> {
    let function = section.function();
    if node.name != function {
        return Err(unknown_element(node, &node.name, section.element(), at));
    }
    for child in &node.children {
        if !matches!(child.name.as_str(), "Var" | "Parent" | "Parameter") {
            return Err(unknown_element(child, &child.name, function, at));
        }
    }
    let var_node = only_child(node, "Var", at)?;
    let var_name = var_node.text.trim();
    let found = vars.lookup(var_name);
    let target = match (section, found) {
        (Section::InitialBelief, Some(VarRef::Prev(i) | VarRef::Curr(i))) => VarRef::Prev(i),
        (Section::Transition, Some(r @ VarRef::Curr(_))) => r,
        (Section::Transition, Some(VarRef::Prev(_))) => {
            return Err(at.error(
                var_node,
                format!(
                    "<Var> `{}` is a state variable of the previous step (vnamePrev); a transition gives the current one (vnameCurr)",
                    echo(var_name)
                ),
            ));
        }
        (Section::Observation, Some(r @ VarRef::Obs(_))) | (Section::Reward, Some(r @ VarRef::Reward(_))) => r,
        (_, found) => {
            let expected = match section {
                Section::InitialBelief | Section::Transition => "a state variable",
                Section::Observation => "an observation variable",
                Section::Reward => "a reward variable",
            };
            let what = if found.is_some() {
                "is not"
            } else {
                "is not declared in <Variable>; expected"
            };
            return Err(at.error(
                var_node,
                format!(
                    "<Var> `{}` {what} {expected} of <{}>",
                    echo(var_name),
                    section.element()
                ),
            ));
        }
    };
    let parent_node = only_child(node, "Parent", at)?;
    let mut parents = Vec::new();
    let tokens: Vec<&str> = parent_node.text.split_whitespace().collect();
    if section == Section::InitialBelief {
        if tokens != ["null"] {
            return Err(at.error(
                parent_node,
                "<Parent> of an initial belief must be `null`: this reader takes the start belief as a product of one distribution per state variable",
            ));
        }
    } else {
        for token in tokens {
            let Some(parent) = vars.lookup(token) else {
                return Err(at.error(
                    parent_node,
                    format!("<Parent>: `{}` is not declared in <Variable>", echo(token)),
                ));
            };
            let allowed = match (section, parent) {
                (_, VarRef::Action) => Ok(()),
                (Section::Transition | Section::Reward, VarRef::Prev(_)) => Ok(()),
                (Section::Observation | Section::Reward, VarRef::Curr(_)) => Ok(()),
                (Section::Transition, VarRef::Curr(_)) => Err(
                    "a state variable of the current step: this reader takes transitions conditioned on the action and the previous step only",
                ),
                (Section::Observation, VarRef::Prev(_)) => {
                    Err("a state variable of the previous step: observations depend on the action and the current step")
                }
                (_, VarRef::Obs(_)) => Err("an observation variable, which this reader takes as a parent of nothing"),
                (_, _) => Err("not a variable that a parent can be"),
            };
            if let Err(why) = allowed {
                return Err(at.error(parent_node, format!("<Parent>: `{}` is {why}", echo(token))));
            }
            if parents.contains(&parent) {
                return Err(at.error(parent_node, format!("<Parent>: `{}` is given twice", echo(token))));
            }
            parents.push(parent);
        }
    }
    let mut dims: Vec<usize> = parents.iter().map(|&p| vars.count(p)).collect();
    dims.push(vars.count(target));
    let parameter = only_child(node, "Parameter", at)?;
    Ok(Declared {
        node,
        section,
        target,
        parents,
        dims,
        parameter,
    })
}

/// One position of an `<Instance>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Token {
    /// One value.
    Value(usize),
    /// `*`: every value, each given the same number.
    Every,
    /// `-`: every value, each given its own number, in order.
    Each,
}

/// Reads the table of a declared function, checking every entry, and for a
/// `<CondProb>` that every row is given and sums to one.
pub(super) fn fill(d: &Declared<'_>, vars: &Variables, at: &Located<'_>) -> Result<Table> {
    let section = d.section;
    let target_name = vars.name(d.target);
    match d.parameter.attribute("type") {
        None | Some("TBL") => {}
        Some("DD") => {
            return Err(at.error(
                d.parameter,
                "<Parameter type=\"DD\">: decision diagrams are not supported (nor are they by SARSOP); use type=\"TBL\"",
            ));
        }
        Some(other) => {
            return Err(at.error(
                d.parameter,
                format!("<Parameter type=\"{}\">: expected \"TBL\"", echo(other)),
            ));
        }
    }
    let cells = usize::try_from(d.cells()).unwrap_or(usize::MAX);
    let width = *d.dims.last().unwrap_or(&1);
    let rows = cells / width.max(1);
    let mut values = vec![0.0; cells];
    // The entry (1-based) that last set each row, 0 for none.
    let mut set_by = vec![0u32; if section == Section::Reward { 0 } else { rows }];
    let mut entry_offsets = Vec::new();
    // The targets of each position: the parents, then the function's own
    // variable (which a `<Func>`'s instance leaves out).
    let mut slots: Vec<VarRef> = d.parents.clone();
    let dims: &[usize] = if section == Section::Reward {
        &d.dims[..d.dims.len() - 1]
    } else {
        slots.push(d.target);
        &d.dims
    };
    let mut strides = vec![1usize; d.dims.len()];
    for i in (0..d.dims.len().saturating_sub(1)).rev() {
        strides[i] = strides[i + 1] * d.dims[i + 1];
    }
    let table_name = section.table();
    for entry in &d.parameter.children {
        if entry.name != "Entry" {
            return Err(unknown_element(entry, &entry.name, "Parameter", at));
        }
        for child in &entry.children {
            if child.name != "Instance" && child.name != table_name {
                return Err(unknown_element(child, &child.name, "Entry", at));
            }
        }
        entry_offsets.push(entry.offset);
        let entry_number = u32::try_from(entry_offsets.len()).unwrap_or(u32::MAX);
        let instance = only_child(entry, "Instance", at)?;
        let table = only_child(entry, table_name, at)?;
        let words: Vec<&str> = instance.text.split_whitespace().collect();
        // The initial belief's instance names the variable alone.
        if words.len() != slots.len() {
            let expected: Vec<&str> = slots.iter().map(|&s| vars.name(s)).collect();
            return Err(at.error(
                instance,
                format!(
                    "<Instance> of `{}` has {} values, expected {} (one each for {})",
                    echo(target_name),
                    words.len(),
                    slots.len(),
                    expected
                        .iter()
                        .map(|n| echo(n).into_owned())
                        .collect::<Vec<_>>()
                        .join(" ")
                ),
            ));
        }
        let mut tokens = Vec::with_capacity(words.len());
        for (&word, &slot) in words.iter().zip(&slots) {
            tokens.push(match word {
                "*" => Token::Every,
                "-" => Token::Each,
                name => {
                    let var = vars.var(slot);
                    Token::Value(var.and_then(|v| v.value(name)).ok_or_else(|| {
                        at.error(
                            instance,
                            format!(
                                "<Instance> of `{}`: `{}` is not a value of `{}` (expected one of {}, `*` or `-`)",
                                echo(target_name),
                                echo(name),
                                echo(vars.name(slot)),
                                var.map_or(String::new(), |v| v.listed())
                            ),
                        )
                    })?)
                }
            });
        }
        let content = table.text.trim();
        let keyword = content.to_ascii_lowercase();
        let each: Vec<usize> = (0..tokens.len()).filter(|&i| tokens[i] == Token::Each).collect();
        let own = tokens.len() - 1;
        enum Fill {
            Numbers(Vec<f64>),
            Uniform,
            Identity(usize),
        }
        let fill = match keyword.as_str() {
            "uniform" | "identity" if section == Section::Reward => {
                return Err(at.error(
                    table,
                    format!("<ValueTable>: `{keyword}` is a keyword of <ProbTable> only"),
                ));
            }
            "uniform" => {
                if matches!(tokens[own], Token::Value(_)) {
                    return Err(at.error(
                        table,
                        format!(
                            "<ProbTable>uniform</ProbTable> needs `-` or `*` for `{}`, the last value of <Instance>",
                            echo(target_name)
                        ),
                    ));
                }
                Fill::Uniform
            }
            "identity" => {
                let parent_each: Vec<usize> = each.iter().copied().filter(|&i| i != own).collect();
                let valid = tokens[own] == Token::Each && parent_each.len() == 1;
                let parent = parent_each.first().copied().filter(|_| valid).ok_or_else(|| {
                    at.error(
                        table,
                        "<ProbTable>identity</ProbTable> needs `-` for exactly one parent and for the variable itself, \
                         the last value of <Instance>",
                    )
                })?;
                if d.dims[parent] != width {
                    return Err(at.error(
                        table,
                        format!(
                            "<ProbTable>identity</ProbTable>: the parent `{}` has {} values but `{}` has {width}",
                            echo(vars.name(slots[parent])),
                            d.dims[parent],
                            echo(target_name)
                        ),
                    ));
                }
                Fill::Identity(parent)
            }
            _ => {
                let expected = each.iter().fold(1u64, |n, &i| n.saturating_mul(dims[i] as u64));
                let words: Vec<&str> = content.split_whitespace().collect();
                if words.len() as u64 != expected {
                    return Err(at.error(
                        table,
                        format!(
                            "<{table_name}> of `{}` has {} numbers, expected {expected} (the product of the value counts at the `-` of <Instance>)",
                            echo(target_name),
                            words.len()
                        ),
                    ));
                }
                let mut numbers = Vec::with_capacity(words.len());
                for word in words {
                    let v: f64 = word.parse().map_err(|_| {
                        at.error(
                            table,
                            format!(
                                "<{table_name}> of `{}`: `{}` is not a number",
                                echo(target_name),
                                echo(word)
                            ),
                        )
                    })?;
                    let ok = if section == Section::Reward {
                        v.is_finite()
                    } else {
                        v.is_finite() && (0.0..=1.0).contains(&v)
                    };
                    if !ok {
                        let expected = if section == Section::Reward {
                            "a finite number"
                        } else {
                            "a probability in [0, 1]"
                        };
                        return Err(at.error(
                            table,
                            format!(
                                "<{table_name}> of `{}`: `{}` is not {expected}",
                                echo(target_name),
                                echo(word)
                            ),
                        ));
                    }
                    numbers.push(v);
                }
                Fill::Numbers(numbers)
            }
        };
        // Every cell the instance covers, as an odometer over the positions.
        let mut current: Vec<usize> = tokens
            .iter()
            .map(|t| if let Token::Value(v) = *t { v } else { 0 })
            .collect();
        'cells: loop {
            let cell: usize = current.iter().zip(&strides).map(|(&v, &s)| v * s).sum();
            let value = match &fill {
                Fill::Numbers(numbers) => {
                    let k = each.iter().fold(0usize, |k, &i| k * dims[i] + current[i]);
                    numbers[k]
                }
                Fill::Uniform => 1.0 / width as f64,
                Fill::Identity(parent) => {
                    if current[*parent] == current[own] {
                        1.0
                    } else {
                        0.0
                    }
                }
            };
            values[cell] = value;
            if let Some(by) = set_by.get_mut(cell / width) {
                *by = entry_number;
            }
            for i in (0..tokens.len()).rev() {
                if matches!(tokens[i], Token::Value(_)) {
                    continue;
                }
                current[i] += 1;
                if current[i] < dims[i] {
                    continue 'cells;
                }
                current[i] = 0;
            }
            break;
        }
    }
    if section != Section::Reward {
        for (row, &by) in set_by.iter().enumerate() {
            let given = || describe_row(vars, &d.parents, &d.dims, row);
            if by == 0 {
                return Err(at.error(
                    d.node,
                    format!(
                        "<{}> of `{}` gives no probabilities for {}",
                        section.function(),
                        echo(target_name),
                        given()
                    ),
                ));
            }
            let sum = crate::model::row_sum(values[row * width..(row + 1) * width].iter().copied());
            if (sum - 1.0).abs() > PROBABILITY_TOLERANCE {
                let offset = entry_offsets.get(by as usize - 1).copied().unwrap_or(d.node.offset);
                return Err(at.error_at(
                    offset,
                    format!(
                        "the probabilities of `{}` for {} sum to {sum}, expected 1 (within {PROBABILITY_TOLERANCE:e}); \
                         the last <Entry> to set them is here",
                        echo(target_name),
                        given()
                    ),
                ));
            }
        }
    }
    let parent_strides = strides[..d.parents.len()].iter().map(|&s| s / width).collect();
    Ok(Table {
        parents: d.parents.clone(),
        width,
        values,
        strides: parent_strides,
    })
}

/// The parents' values of row `row`, for a message: `action_agent=listen
/// state_0=tiger-left`, or `the start` for a function without parents.
fn describe_row(vars: &Variables, parents: &[VarRef], dims: &[usize], row: usize) -> String {
    if parents.is_empty() {
        return "the start".into();
    }
    let mut rest = row;
    let mut parts = Vec::with_capacity(parents.len());
    for (i, &p) in parents.iter().enumerate().rev() {
        let v = rest % dims[i];
        rest /= dims[i];
        let value = vars
            .var(p)
            .and_then(|var| var.values.get(v))
            .map_or("?", String::as_str);
        parts.push(format!("{}={}", echo(vars.name(p)), echo(value)));
    }
    parts.reverse();
    parts.join(" ")
}
