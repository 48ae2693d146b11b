//! The POMDPX writer: a flat model as one state variable (or its declared
//! state variables), one observation variable, one action variable and one
//! reward function, every table as sparse entries where it is sparse.

use std::fmt::Write as _;

use quick_xml::escape::escape;

use crate::factors::StateFactors;
use crate::model::{Names, Pomdp};

/// The values of one variable as the file writes them: the model's names,
/// or their indices where a name is `*` or `-`, which `<Instance>` reads
/// as wildcards.
struct Values {
    names: Vec<String>,
    renamed: bool,
}

impl Values {
    fn new(names: &[String]) -> Self {
        let renamed = names.iter().any(|n| n == "*" || n == "-");
        let names = if renamed {
            (0..names.len()).map(|i| i.to_string()).collect()
        } else {
            names.iter().map(|n| escape(n.as_str()).into_owned()).collect()
        };
        Self { names, renamed }
    }

    fn of(names: &Names) -> Self {
        Self::new(names.as_slice())
    }

    fn list(&self) -> String {
        self.names.join(" ")
    }
}

/// A state variable as written: its two names, values and observability.
struct WrittenVar {
    prev: String,
    curr: String,
    values: Values,
    fully_observed: bool,
}

/// Writes a model as POMDPX. Reading the text back with
/// [`parse_pomdpx`](super::parse_pomdpx) gives an identical model: numbers
/// are printed in Rust's shortest round-trip form.
///
/// A model without declared state factors is written with one state
/// variable `state` (previous step `state_prev`) whose values are the
/// states, one observation variable `observation`, the action variable
/// `action` and one reward function of `action` and `state_prev`. A model
/// with [`StateFactors`] whose split holds ([`StateFactors::check_split`])
/// is written with its variables, each transition conditioned on the
/// action and every previous variable, when its transitions and start
/// belief are products of the variables' marginals (exactly, as the reader
/// multiplies them); otherwise it is written flat, with a comment saying
/// why, and reads back without factors. A factored model reads back with
/// the reader's state names (`var.value/...`).
///
/// A name `*` or `-`, which an `<Instance>` reads as a wildcard, cannot be
/// written: a namespace holding one is written by index (`0, 1, ...`),
/// with a comment.
///
/// # Examples
///
/// ```
/// use pomdp_core::{parse_pomdp, parse_pomdpx, write_pomdpx};
///
/// let text = "discount: 0.9\nvalues: reward\nstates: left right\nactions: stay\nobservations: o\n\
///             T: stay identity\nO: * uniform\nR: stay : right : * : * 1\n";
/// let model = parse_pomdp(text, "m.pomdp")?.model;
/// let xml = write_pomdpx(&model);
/// assert!(xml.contains("<ValueEnum>left right</ValueEnum>"));
/// assert_eq!(parse_pomdpx(&xml, "m.pomdpx")?.model, model);
/// # Ok::<(), pomdp_core::Error>(())
/// ```
pub fn write_pomdpx(model: &Pomdp) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>");
    let _ = writeln!(out, "<!-- written by pomdp-core {} -->", env!("CARGO_PKG_VERSION"));
    let factored = match model.state_factors() {
        None => None,
        Some(f) => match factor_problem(model, f) {
            None => Some(f),
            Some(why) => {
                let _ = writeln!(
                    out,
                    "<!-- the model's state variables are not written: {why}; the states are one variable -->"
                );
                None
            }
        },
    };
    let actions = Values::of(model.actions());
    let observations = Values::of(model.observations());
    let mut taken: Vec<String> = vec!["action".into(), "observation".into(), "reward".into()];
    let mut fresh = |base: &str| {
        let mut name = base.to_string();
        while taken.contains(&name) {
            name.push('_');
        }
        taken.push(name.clone());
        name
    };
    let vars: Vec<WrittenVar> = match factored {
        None => vec![WrittenVar {
            curr: fresh("state"),
            prev: fresh("state_prev"),
            values: Values::of(model.states()),
            fully_observed: false,
        }],
        Some(f) => {
            let curr: Vec<String> = f.variables().iter().map(|v| fresh(&escape(v.name.as_str()))).collect();
            f.variables()
                .iter()
                .zip(curr)
                .map(|(v, curr)| WrittenVar {
                    prev: fresh(&format!("{curr}_prev")),
                    curr,
                    values: Values::new(&v.values),
                    fully_observed: v.fully_observed,
                })
                .collect()
        }
    };
    for (values, kind) in [(&actions, "action"), (&observations, "observation")]
        .into_iter()
        .chain(vars.iter().map(|v| (&v.values, "state")))
    {
        if values.renamed {
            let _ = writeln!(
                out,
                "<!-- a {kind} name is `*` or `-`, which <Instance> reads as a wildcard: written by index -->"
            );
        }
    }
    let _ = writeln!(out, "<pomdpx version=\"0.1\" id=\"pomdp-core\">");
    let _ = writeln!(out, "<Description>written by pomdp-core</Description>");
    let _ = writeln!(out, "<Discount>{:?}</Discount>", model.discount());
    out.push_str("<Variable>\n");
    for v in &vars {
        let _ = writeln!(
            out,
            "  <StateVar vnamePrev=\"{}\" vnameCurr=\"{}\" fullyObs=\"{}\"><ValueEnum>{}</ValueEnum></StateVar>",
            v.prev,
            v.curr,
            v.fully_observed,
            v.values.list()
        );
    }
    let _ = writeln!(
        out,
        "  <ObsVar vname=\"observation\"><ValueEnum>{}</ValueEnum></ObsVar>",
        observations.list()
    );
    let _ = writeln!(
        out,
        "  <ActionVar vname=\"action\"><ValueEnum>{}</ValueEnum></ActionVar>",
        actions.list()
    );
    out.push_str("  <RewardVar vname=\"reward\"/>\n</Variable>\n");

    let ns = model.num_states();
    // The values of every variable in flat state `s`, as written.
    let values_of = |s: usize| -> Vec<&str> {
        match factored {
            None => vec![vars[0].values.names[s].as_str()],
            Some(f) => vars
                .iter()
                .enumerate()
                .map(|(i, v)| v.values.names[f.value_of(s, i)].as_str())
                .collect(),
        }
    };
    let prev_names: Vec<&str> = vars.iter().map(|v| v.prev.as_str()).collect();
    let curr_names: Vec<&str> = vars.iter().map(|v| v.curr.as_str()).collect();

    out.push_str("<InitialStateBelief>\n");
    for (i, v) in vars.iter().enumerate() {
        let marginal = marginal(
            ns,
            v.values.names.len(),
            |s| value_index(factored, s, i),
            |s| model.start()[s],
        );
        cond_prob_open(&mut out, &v.prev, "null");
        entry(&mut out, "-", &numbers(&marginal));
        cond_prob_close(&mut out, "CondProb");
    }
    out.push_str("</InitialStateBelief>\n");

    out.push_str("<StateTransitionFunction>\n");
    let parents = format!("action {}", prev_names.join(" "));
    for (i, v) in vars.iter().enumerate() {
        cond_prob_open(&mut out, &v.curr, &parents);
        let n = v.values.names.len();
        for a in 0..model.num_actions() {
            let t = model.transition(a);
            for s in 0..ns {
                let (cols, probs) = t.row(s);
                let instance = format!("{} {}", actions.names[a], values_of(s).join(" "));
                let marginal = sparse_marginal(n, cols, probs, |s2| value_index(factored, s2, i));
                sparse_or_dense(&mut out, &instance, &marginal, n, |k| v.values.names[k].as_str());
            }
        }
        cond_prob_close(&mut out, "CondProb");
    }
    out.push_str("</StateTransitionFunction>\n");

    out.push_str("<ObsFunction>\n");
    let shared = model.observations_independent_of_action();
    let parents = if shared {
        curr_names.join(" ")
    } else {
        format!("action {}", curr_names.join(" "))
    };
    cond_prob_open(&mut out, "observation", &parents);
    let no = model.num_observations();
    let acting: Vec<usize> = if shared {
        vec![0]
    } else {
        (0..model.num_actions()).collect()
    };
    for a in acting {
        let b = model.observation(a);
        for s in 0..ns {
            let row: Vec<(usize, f64)> = (0..no).map(|o| (o, b.get(s, o))).filter(|&(_, p)| p != 0.0).collect();
            let instance = if shared {
                values_of(s).join(" ")
            } else {
                format!("{} {}", actions.names[a], values_of(s).join(" "))
            };
            sparse_or_dense(&mut out, &instance, &row, no, |o| observations.names[o].as_str());
        }
    }
    cond_prob_close(&mut out, "CondProb");
    out.push_str("</ObsFunction>\n");

    out.push_str("<RewardFunction>\n");
    let _ = write!(
        out,
        "  <Func>\n    <Var>reward</Var>\n    <Parent>action {}</Parent>\n    <Parameter type=\"TBL\">\n",
        prev_names.join(" ")
    );
    let mut any = false;
    for a in 0..model.num_actions() {
        for (s, &r) in model.reward_column(a).iter().enumerate() {
            if r != 0.0 {
                any = true;
                let instance = format!("{} {}", actions.names[a], values_of(s).join(" "));
                value_entry(&mut out, &instance, r);
            }
        }
    }
    if !any {
        let stars = vec!["*"; vars.len() + 1].join(" ");
        value_entry(&mut out, &stars, 0.0);
    }
    cond_prob_close(&mut out, "Func");
    out.push_str("</RewardFunction>\n</pomdpx>\n");
    out
}

/// The value of variable `i` in flat state `s`: the state itself when the
/// states are one variable.
fn value_index(factored: Option<&StateFactors>, s: usize, i: usize) -> usize {
    factored.map_or(s, |f| f.value_of(s, i))
}

/// The marginal of a variable with `n` values under the distribution `p`
/// over the `ns` flat states.
fn marginal(ns: usize, n: usize, value: impl Fn(usize) -> usize, p: impl Fn(usize) -> f64) -> Vec<f64> {
    let mut m = vec![0.0; n];
    for s in 0..ns {
        m[value(s)] += p(s);
    }
    m
}

/// The nonzero entries `(value, probability)` of a variable's marginal
/// under a sparse row, in value order.
fn sparse_marginal(n: usize, cols: &[u32], probs: &[f64], value: impl Fn(usize) -> usize) -> Vec<(usize, f64)> {
    let mut m = vec![0.0; n];
    for (&c, &p) in cols.iter().zip(probs) {
        m[value(c as usize)] += p;
    }
    m.into_iter().enumerate().filter(|&(_, p)| p != 0.0).collect()
}

/// Why the model's transitions or start belief are not the product of the
/// state variables' marginals, exactly as the reader multiplies them; or
/// why its split does not hold. `None` when the factors can be written.
fn factor_problem(model: &Pomdp, f: &StateFactors) -> Option<String> {
    if let Err(e) = f.check_split(model) {
        return Some(format!(
            "the fully observed variables are not what the observations reveal ({e})"
        ));
    }
    let ns = model.num_states();
    let counts: Vec<usize> = f.variables().iter().map(|v| v.values.len()).collect();
    let product = |marginals: &[Vec<f64>], s: usize| {
        marginals
            .iter()
            .enumerate()
            .fold(1.0f64, |p, (i, m)| p * m[f.value_of(s, i)])
    };
    let start: Vec<Vec<f64>> = counts
        .iter()
        .enumerate()
        .map(|(i, &n)| marginal(ns, n, |s| f.value_of(s, i), |s| model.start()[s]))
        .collect();
    if (0..ns).any(|s| product(&start, s).to_bits() != model.start()[s].to_bits()) {
        return Some("the start belief is not the product of its marginals".into());
    }
    for a in 0..model.num_actions() {
        let t = model.transition(a);
        for s in 0..ns {
            let (cols, probs) = t.row(s);
            let marginals: Vec<Vec<f64>> = counts
                .iter()
                .enumerate()
                .map(|(i, &n)| {
                    let mut m = vec![0.0; n];
                    for (v, p) in sparse_marginal(n, cols, probs, |c| f.value_of(c, i)) {
                        m[v] = p;
                    }
                    m
                })
                .collect();
            let support: usize = marginals
                .iter()
                .map(|m| m.iter().filter(|&&p| p != 0.0).count())
                .product();
            let exact = support == cols.len()
                && cols
                    .iter()
                    .zip(probs)
                    .all(|(&c, &p)| product(&marginals, c as usize).to_bits() == p.to_bits());
            if !exact {
                return Some(format!(
                    "the transitions of action `{}` from state `{}` are not the product of the variables' marginals",
                    crate::echo(model.actions().name(a)),
                    crate::echo(model.states().name(s))
                ));
            }
        }
    }
    None
}

fn cond_prob_open(out: &mut String, var: &str, parents: &str) {
    let _ = write!(
        out,
        "  <CondProb>\n    <Var>{var}</Var>\n    <Parent>{parents}</Parent>\n    <Parameter type=\"TBL\">\n"
    );
}

fn cond_prob_close(out: &mut String, element: &str) {
    let _ = writeln!(out, "    </Parameter>\n  </{element}>");
}

fn entry(out: &mut String, instance: &str, table: &str) {
    let _ = writeln!(
        out,
        "      <Entry><Instance>{instance}</Instance><ProbTable>{table}</ProbTable></Entry>"
    );
}

fn value_entry(out: &mut String, instance: &str, value: f64) {
    let _ = writeln!(
        out,
        "      <Entry><Instance>{instance}</Instance><ValueTable>{value:?}</ValueTable></Entry>"
    );
}

fn numbers(values: &[f64]) -> String {
    let shown: Vec<String> = values.iter().map(|v| format!("{v:?}")).collect();
    shown.join(" ")
}

/// A row of a conditional probability: one entry per nonzero value where
/// the row is sparse, the whole row after `-` where it is dense.
fn sparse_or_dense<'n>(
    out: &mut String,
    instance: &str,
    row: &[(usize, f64)],
    n: usize,
    name: impl Fn(usize) -> &'n str,
) {
    if row.len() * 3 > n {
        let mut dense = vec![0.0; n];
        for &(v, p) in row {
            dense[v] = p;
        }
        entry(out, &format!("{instance} -"), &numbers(&dense));
    } else {
        for &(v, p) in row {
            entry(out, &format!("{instance} {}", name(v)), &format!("{p:?}"));
        }
    }
}
