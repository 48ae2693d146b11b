//! The `.POMDP` writer. Its output is the reader's input: numbers in Rust's
//! shortest round-trip form, so that writing then reading gives the
//! identical model; `T` rows as single entries where sparse and as full rows
//! where dense; `O` once for all actions (`O: * : s'`) where every action has
//! the same matrix; one `R: a : s : * : * v` line per nonzero `R(s, a)`.

use std::fmt::Write as _;

use crate::model::{Names, Pomdp};

/// Writes a model in `.POMDP` format. Reading the text back gives an
/// identical model: numbers are printed in Rust's shortest round-trip form.
pub fn write_pomdp(model: &Pomdp) -> String {
    let mut out = String::new();
    let ns = model.num_states();
    let no = model.num_observations();
    let sn = |s: usize| model.states().name(s).to_string();
    let an = |a: usize| model.actions().name(a).to_string();
    let names = |n: &Names| {
        if n.is_numbered() {
            n.len().to_string()
        } else {
            n.as_slice().join(" ")
        }
    };
    // Writing to a String cannot fail.
    let _ = writeln!(out, "# written by pomdp-core {}", env!("CARGO_PKG_VERSION"));
    let _ = writeln!(out, "discount: {:?}", model.discount());
    let _ = writeln!(out, "values: reward");
    let _ = writeln!(out, "states: {}", names(model.states()));
    let _ = writeln!(out, "actions: {}", names(model.actions()));
    let _ = writeln!(out, "observations: {}", names(model.observations()));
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
