//! From the statements as read to a validated [`Pomdp`]: the defaults for
//! what the file left out, the `reset` rows, the row sums (each error
//! pointing at the statement or matrix row that gave the row), and the
//! expected rewards `R(s, a) = sum_s' T(s, a, s') sum_o O(a, s', o)
//! R(a, s, s', o)`.
//!
//! It is apart from the parsing because it needs the whole file: a later
//! statement may override any cell, and `reset` rows take the last `start`.

use std::convert::Infallible;

use super::body::{Body, Values};
use super::lexer::{Pos, Tokens};
use super::preamble::Preamble;
use super::{Parsed, Sel};
use crate::error::{Result, echo};
use crate::format::footprint::Footprint;
use crate::model::{ModelParts, ObservationMatrix, PROBABILITY_TOLERANCE, Pomdp, row_sum};
use crate::sparse::SparseMatrix;

/// An `R:` statement: the end states and observations it covers, and its
/// numbers over them.
pub(super) struct RewardSpec {
    pub s2: Sel,
    pub o: Sel,
    pub values: Values<Infallible>,
}

impl RewardSpec {
    fn value(&self, s2: usize, o: usize) -> f64 {
        self.values.at(s2, o)
    }

    /// Whether one number covers every end state and observation.
    fn covers_everything(&self) -> bool {
        self.s2 == Sel::All && self.o == Sel::All && matches!(self.values, Values::One(_))
    }
}

fn sums_to_one(sum: f64) -> bool {
    (sum - 1.0).abs() <= PROBABILITY_TOLERANCE
}

/// Checks and builds the model; the warnings met in the file come with it.
pub(super) fn assemble(pre: Preamble, mut body: Body, mut tokens: Tokens<'_>) -> Result<Parsed> {
    let (ns, na, no) = (pre.ns, pre.na, pre.no);
    let eof = body.eof;
    // Defaults are reported at the top of the file, where the line is missing.
    let top = Pos { line: 1, column: 1 };
    let discount = pre.settings.discount.unwrap_or_else(|| {
        tokens.warn(
            top,
            "no `discount:` line; the model is taken as undiscounted (discount 1)",
        );
        1.0
    });
    let cost = pre.settings.cost.unwrap_or_else(|| {
        tokens.warn(top, "no `values:` line; the numbers in `R:` are taken as rewards");
        false
    });
    let start = match pre.settings.start {
        Some(start) => {
            let sum = row_sum(start.belief.iter().copied());
            if !sums_to_one(sum) {
                return Err(tokens.error_at(
                    start.pos,
                    format!("start belief sums to {sum}, expected 1 (within {PROBABILITY_TOLERANCE:e})"),
                ));
            }
            start.belief
        }
        None => vec![1.0 / ns as f64; ns],
    };

    let row_error = |matrix: &str, origin: Option<Pos>, a: usize, s: usize, sum: f64| {
        let never = if origin.is_none() {
            " (no statement gives this row)"
        } else {
            ""
        };
        tokens.error_at(
            origin.unwrap_or(eof),
            format!(
                "{matrix} row for action `{}` and state `{}` sums to {sum}, expected 1 (within {PROBABILITY_TOLERANCE:e}){never}",
                echo(&pre.actions.name(a)),
                echo(&pre.states.name(s)),
            ),
        )
    };
    // Every row is checked before any matrix is built, and the entries of
    // the transition matrices counted, so that the memory they take is
    // checked against the budget before it is allocated.
    let start_sum = row_sum(start.iter().copied());
    let start_nonzeros = start.iter().filter(|&&p| p != 0.0).count();
    let mut entries = vec![0usize; na];
    for (a, entries) in entries.iter_mut().enumerate() {
        for s in 0..ns {
            let r = a * ns + s;
            let Some(row) = body.trans.get(r) else {
                return Err(row_error("T", None, a, s, 0.0));
            };
            let sum = row.sum(&start, start_sum);
            if !sums_to_one(sum) {
                return Err(row_error("T", body.trans_origin[r], a, s, sum));
            }
            *entries += row.nonzeros(start_nonzeros, &start);
        }
    }
    for a in 0..na {
        for s in 0..ns {
            let base = (a * ns + s) * no;
            let Some(row) = body.obs.get(base..base + no) else {
                return Err(row_error("O", None, a, s, 0.0));
            };
            let sum = row_sum(row.iter().copied());
            if !sums_to_one(sum) {
                return Err(row_error("O", body.obs_origin[a * ns + s], a, s, sum));
            }
        }
    }
    let total: usize = entries.iter().sum();
    let footprint = Footprint {
        entries: total as u64,
        ..Body::footprint(pre.footprint, body.trans_size, 0)
    };
    tokens.check_budget(eof, &footprint, || {
        format!("the model with its {total} transition probabilities")
    })?;

    let mut transitions = Vec::with_capacity(na);
    for (a, &nnz) in entries.iter().enumerate() {
        // Each row is freed once its entries are in the matrix, so that a
        // large model is not held twice.
        let rows = body.trans[a * ns..(a + 1) * ns]
            .iter_mut()
            .map(|row| std::mem::take(row).into_entries(&start));
        let matrix =
            SparseMatrix::from_rows_reserving(ns, nnz, rows).map_err(|e| tokens.error_at(eof, e.to_string()))?;
        transitions.push(matrix);
    }
    drop(std::mem::take(&mut body.trans));
    let observation_probs: Vec<ObservationMatrix> = (0..na)
        .map(|a| {
            let obs = &body.obs;
            ObservationMatrix::from_fn(ns, no, |s, o| obs[(a * ns + s) * no + o])
        })
        .collect();
    drop(std::mem::take(&mut body.obs));
    let sign = if cost { -1.0 } else { 1.0 };
    let rewards = expected_rewards(&body, ns, &transitions, &observation_probs, sign);

    let model = Pomdp::new(ModelParts {
        states: pre.states.into_names(),
        actions: pre.actions.into_names(),
        observations: pre.observations.into_names(),
        discount,
        start,
        transitions,
        observation_probs,
        rewards,
    })
    .map_err(|e| tokens.error_at(eof, e.to_string()))?;
    Ok(Parsed {
        model,
        warnings: tokens.into_warnings(),
    })
}

/// `R(s, a) = sum_{s', o} T(s, a, s') O(a, s', o) R(a, s, s', o)`, normalised by
/// the row's mass, with the last matching statement deciding each cell.
fn expected_rewards(
    body: &Body,
    ns: usize,
    transitions: &[SparseMatrix],
    observation_probs: &[ObservationMatrix],
    sign: f64,
) -> Vec<Vec<f64>> {
    let mut rewards = vec![vec![0.0; ns]; transitions.len()];
    if body.rewards.is_empty() {
        return rewards;
    }
    let empty = Vec::new();
    let mut candidates: Vec<u32> = Vec::new();
    for (a, rewards_a) in rewards.iter_mut().enumerate() {
        let b = &observation_probs[a];
        // Observations with positive probability, per end state.
        let support: Vec<Vec<(u32, f64)>> = (0..ns)
            .map(|s2| {
                (0..b.observations())
                    .filter_map(|o| {
                        let p = b.get(s2, o);
                        (p > 0.0).then_some((o as u32, p))
                    })
                    .collect()
            })
            .collect();
        for (s, reward) in rewards_a.iter_mut().enumerate() {
            candidates.clear();
            for key in [
                (Some(a as u32), Some(s as u32)),
                (Some(a as u32), None),
                (None, Some(s as u32)),
                (None, None),
            ] {
                candidates.extend(body.reward_index.get(&key).unwrap_or(&empty));
            }
            // The latest statement first: it overrides the others.
            candidates.sort_unstable_by(|x, y| y.cmp(x));
            let Some(&latest) = candidates.first() else {
                continue;
            };
            let top = &body.rewards[latest as usize];
            if top.covers_everything() {
                *reward = sign * top.value(0, 0);
                continue;
            }
            *reward = sign * expected_reward(body, &candidates, transitions[a].row(s), &support);
        }
    }
    rewards
}

/// The expectation of one `R(s, a)` over the end states of the row
/// `(cols, vals)` and the observations in `support`, each cell decided by
/// the first of `candidates` that covers it.
fn expected_reward(
    body: &Body,
    candidates: &[u32],
    (cols, vals): (&[u32], &[f64]),
    support: &[Vec<(u32, f64)>],
) -> f64 {
    let specs = || candidates.iter().map(|&k| &body.rewards[k as usize]);
    let (mut num, mut den) = (0.0, 0.0);
    let mut single: Option<f64> = None;
    let mut uniform_value = true;
    for (&s2, &t) in cols.iter().zip(vals) {
        for &(o, p) in &support[s2 as usize] {
            let (s2, o) = (s2 as usize, o as usize);
            let v = specs()
                .find(|spec: &&RewardSpec| spec.s2.matches(s2) && spec.o.matches(o))
                .map_or(0.0, |spec| spec.value(s2, o));
            match single {
                None => single = Some(v),
                Some(x) if x != v => uniform_value = false,
                _ => {}
            }
            num += t * p * v;
            den += t * p;
        }
    }
    // A cell set that shares one value gets that value exactly, so that
    // writing `R: a : s : * : * v` reads back bit for bit.
    match single {
        Some(v) if uniform_value => v,
        _ if den > 0.0 => num / den,
        _ => 0.0,
    }
}
