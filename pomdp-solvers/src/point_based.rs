//! Pieces that PBVI and Perseus share: the starting bounds, the reported
//! upper bound, sampling successor beliefs, and belief distances.

use pomdp_core::{Belief, BeliefUpdater, Pomdp, Simulator};
use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::alpha::AlphaSet;
use crate::bounds::{Blind, Fib, run_within};
use crate::error::Result;
use crate::horizon::Horizon;
use crate::run::{Budget, Solver};

/// Perseus's start (Spaan and Vlassis): one vector `min R / (1 - gamma)`
/// (zero for a finite horizon), a lower bound that any backup improves.
pub(crate) fn pessimistic_start(model: &Pomdp, horizon: Horizon) -> AlphaSet {
    let ns = model.num_states();
    let value = match horizon {
        Horizon::Finite(_) => 0.0,
        Horizon::Infinite => {
            let rmin = (0..model.num_actions())
                .flat_map(|a| model.reward_column(a).iter().copied())
                .fold(f64::INFINITY, f64::min);
            rmin / (1.0 - model.discount())
        }
    };
    let mut set = AlphaSet::new(ns);
    set.push(0, &vec![value; ns]);
    set
}

/// `max R / (1 - gamma)`, or `max R sum_{t < H} gamma^t` for `H` steps: the
/// upper bound a solver reports before its set-up has computed a better
/// one.
pub(crate) fn optimistic_value(model: &Pomdp, horizon: Horizon) -> f64 {
    let rmax = (0..model.num_actions())
        .flat_map(|a| model.reward_column(a).iter().copied())
        .fold(f64::NEG_INFINITY, f64::max);
    match horizon {
        Horizon::Finite(_) => rmax * horizon.unplanned_weight(0, model.discount()),
        Horizon::Infinite => rmax / (1.0 - model.discount()),
    }
}

/// The smallest reward: the per-step lower bound of the steps a
/// finite-horizon run has not planned yet ([`Horizon::unplanned_weight`]).
pub(crate) fn worst_reward(model: &Pomdp) -> f64 {
    (0..model.num_actions())
        .flat_map(|a| model.reward_column(a).iter().copied())
        .fold(f64::INFINITY, f64::min)
}

/// The share of the time left that a point-based solver's set-up gives
/// each of its starting bounds, so that a dear bound (FIB over many dense
/// observations) leaves time for the iterations: it stops early with a
/// valid, looser bound.
pub(crate) const SETUP_SHARE: f64 = 0.25;

/// The starting value function: blind-policy vectors for the infinite
/// horizon (a lower bound at every iterate, so a set-up cut short keeps a
/// valid one), the zero vector for a finite one.
pub(crate) fn initial_lower_bound(
    model: &Pomdp,
    horizon: Horizon,
    precision: f64,
    budget: &Budget,
) -> Result<AlphaSet> {
    match horizon {
        Horizon::Finite(_) => {
            let mut set = AlphaSet::new(model.num_states());
            set.push(0, &vec![0.0; model.num_states()]);
            Ok(set)
        }
        Horizon::Infinite => {
            let mut blind = Blind::new(model, model.start_belief(), horizon, precision)?;
            run_within(&mut blind, budget)?;
            Ok(blind.alpha_set())
        }
    }
}

/// The fast informed bound at the start belief, reported beside the lower
/// bound so that the point-based solvers show a gap. Every FIB iterate is
/// an upper bound, so one that `budget` cuts short is still valid.
pub(crate) fn reference_upper_bound(model: &Pomdp, horizon: Horizon, precision: f64, budget: &Budget) -> Result<f64> {
    let mut fib = Fib::new(model, model.start_belief(), horizon, precision)?;
    run_within(&mut fib, budget)?;
    Ok(fib.status().upper.unwrap_or(f64::INFINITY))
}

/// A value iteration whose largest change per step is below
/// `precision (1 - gamma) / gamma` is within `precision` of its fixed point;
/// the point-based solvers stop on that rule.
pub(crate) fn stall_factor(discount: f64) -> f64 {
    if discount >= 1.0 {
        0.0
    } else {
        (1.0 - discount) / discount
    }
}

/// The largest gain of new values over old ones, belief by belief.
pub(crate) fn max_improvement(new: &[f64], old: &[f64]) -> f64 {
    new.iter()
        .zip(old)
        .map(|(n, o)| n - o)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The random stream for one unit of work, keyed so that results do not
/// depend on how work is spread over threads.
pub(crate) fn stream(seed: u64, key: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(key);
    rng
}

/// Draws a state from a belief.
pub(crate) fn sample_state(belief: &Belief, rng: &mut dyn RngCore) -> usize {
    let mut u = rng.random::<f64>();
    for (s, p) in belief.iter() {
        if u < p {
            return s;
        }
        u -= p;
    }
    belief.indices().last().map_or(0, |&s| s as usize)
}

/// A successor of `belief` under `action`, with the observation drawn by
/// simulating a state drawn from the belief.
pub(crate) fn sample_successor(
    model: &Pomdp,
    updater: &mut BeliefUpdater<'_>,
    belief: &Belief,
    action: usize,
    rng: &mut dyn RngCore,
) -> Result<Belief> {
    let s = sample_state(belief, rng);
    let step = Simulator::new(model).step(&s, action, rng);
    Ok(updater.update(belief, action, step.observation)?.belief)
}

/// `||x - y||_1` for two sparse distributions, by merging their supports.
pub(crate) fn l1_distance(x: &Belief, y: &Belief) -> f64 {
    let (xi, xp) = (x.indices(), x.probs());
    let (yi, yp) = (y.indices(), y.probs());
    let (mut i, mut j, mut d) = (0, 0, 0.0);
    while i < xi.len() && j < yi.len() {
        match xi[i].cmp(&yi[j]) {
            std::cmp::Ordering::Less => {
                d += xp[i];
                i += 1;
            }
            std::cmp::Ordering::Greater => {
                d += yp[j];
                j += 1;
            }
            std::cmp::Ordering::Equal => {
                d += (xp[i] - yp[j]).abs();
                i += 1;
                j += 1;
            }
        }
    }
    d + xp[i..].iter().sum::<f64>() + yp[j..].iter().sum::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn l1_distance_by_hand() {
        let x = Belief::from_dense(&[0.5, 0.5, 0.0, 0.0]).unwrap();
        let y = Belief::from_dense(&[0.0, 0.25, 0.25, 0.5]).unwrap();
        assert!((l1_distance(&x, &y) - 1.5).abs() < 1e-12);
        assert_eq!(l1_distance(&x, &x), 0.0);
    }
}
