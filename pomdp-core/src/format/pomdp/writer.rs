//! The `.POMDP` writer. Its output is the reader's input: numbers in Rust's
//! shortest round-trip form, so that writing then reading gives the
//! identical model; `T` rows as single entries where sparse and as full rows
//! where dense; `O` once for all actions (`O: * : s'`) where every action has
//! the same matrix; one `R: a : s : * : * v` line per nonzero `R(s, a)`.

use std::fmt::Write as _;

use super::is_pomdp_name;
use crate::model::{Names, Pomdp};

/// How a namespace is written: by its names, or by index where the names
/// are `0, 1, ...` in order or where one of them is not a `.POMDP` name.
struct Written<'m> {
    names: &'m Names,
    by_index: bool,
    renamed: bool,
}

impl<'m> Written<'m> {
    fn new(names: &'m Names) -> Self {
        let numbered = names.is_numbered();
        let renamed = !numbered && !names.as_slice().iter().all(|n| is_pomdp_name(n));
        Self {
            names,
            by_index: numbered || renamed,
            renamed,
        }
    }

    /// What follows `states:` (or `actions:`, `observations:`).
    fn declaration(&self) -> String {
        if self.by_index {
            self.names.len().to_string()
        } else {
            self.names.as_slice().join(" ")
        }
    }

    /// Element `i` in a statement.
    fn name(&self, i: usize) -> String {
        if self.by_index {
            i.to_string()
        } else {
            self.names.name(i).to_string()
        }
    }
}

/// Writes a model in `.POMDP` format. Reading the text back gives an
/// identical model: numbers are printed in Rust's shortest round-trip form.
///
/// The format has no quoting, so a name it cannot hold ([`is_pomdp_name`]
/// is false) cannot be written: a namespace with such a name is written by
/// index (`states: 3`, a comment saying so), and reads back with the names
/// `0, 1, ...`, in the model's order. Everything else reads back
/// identically; so does every model read from a file, whose names the
/// readers check.
///
/// # Examples
///
/// ```
/// use pomdp_core::{PomdpBuilder, parse_pomdp, write_pomdp};
///
/// // `T` starts a statement and `é` is not ASCII: the states are numbered.
/// let model = PomdpBuilder::new(["T", "é"], ["stay"], ["o"])
///     .transition(0, 0, 0, 1.0)
///     .transition(1, 0, 1, 1.0)
///     .shared_observations_from(|_| [(0, 1.0)])
///     .build()?
///     .model;
/// let back = parse_pomdp(&write_pomdp(&model), "m.pomdp")?.model;
/// assert_eq!(back.states().as_slice(), ["0", "1"]);
/// assert_eq!(back.actions().as_slice(), ["stay"]);
/// assert_eq!(back.transition(0), model.transition(0));
/// # Ok::<(), pomdp_core::Error>(())
/// ```
pub fn write_pomdp(model: &Pomdp) -> String {
    let mut out = String::new();
    let ns = model.num_states();
    let no = model.num_observations();
    let states = Written::new(model.states());
    let actions = Written::new(model.actions());
    let observations = Written::new(model.observations());
    let sn = |s: usize| states.name(s);
    let an = |a: usize| actions.name(a);
    // Writing to a String cannot fail.
    let _ = writeln!(out, "# written by pomdp-core {}", env!("CARGO_PKG_VERSION"));
    for (written, kind) in [(&states, "state"), (&actions, "action"), (&observations, "observation")] {
        if written.renamed {
            let _ = writeln!(
                out,
                "# the {kind} names are not all .POMDP names: {kind}s are written by index, in the model's order"
            );
        }
    }
    let _ = writeln!(out, "discount: {:?}", model.discount());
    let _ = writeln!(out, "values: reward");
    let _ = writeln!(out, "states: {}", states.declaration());
    let _ = writeln!(out, "actions: {}", actions.declaration());
    let _ = writeln!(out, "observations: {}", observations.declaration());
    let _ = write!(out, "start:");
    for p in model.start() {
        let _ = write!(out, " {p:?}");
    }
    out.push_str("\n\n");

    for a in 0..model.num_actions() {
        let t = model.transition(a);
        for s in 0..ns {
            let (cols, vals) = t.row(s);
            if cols.len() * 3 > ns {
                let _ = write!(out, "T: {} : {}\n ", an(a), sn(s));
                let mut k = 0;
                for j in 0..ns {
                    let v = if k < cols.len() && cols[k] as usize == j {
                        k += 1;
                        vals[k - 1]
                    } else {
                        0.0
                    };
                    let _ = write!(out, " {v:?}");
                }
                out.push('\n');
            } else {
                for (&c, &v) in cols.iter().zip(vals) {
                    let _ = writeln!(out, "T: {} : {} : {} {v:?}", an(a), sn(s), sn(c as usize));
                }
            }
        }
    }
    out.push('\n');

    let shared = model.observations_independent_of_action();
    let actions: Vec<(String, usize)> = if shared {
        vec![("*".to_string(), 0)]
    } else {
        (0..model.num_actions()).map(|a| (an(a), a)).collect()
    };
    for (label, a) in actions {
        let b = model.observation(a);
        for s in 0..ns {
            let _ = write!(out, "O: {label} : {}\n ", sn(s));
            for o in 0..no {
                let _ = write!(out, " {:?}", b.get(s, o));
            }
            out.push('\n');
        }
    }
    out.push('\n');

    for a in 0..model.num_actions() {
        for (s, &r) in model.reward_column(a).iter().enumerate() {
            if r != 0.0 {
                let _ = writeln!(out, "R: {} : {} : * : * {r:?}", an(a), sn(s));
            }
        }
    }
    out
}
