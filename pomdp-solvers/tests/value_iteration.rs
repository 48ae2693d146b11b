//! The infinite-horizon shortcuts of QMDP, FIB and the blind bound (settled
//! absorbing states, FIB's QMDP start, exact self-loops) reach the same
//! limit as plain value iteration, checked against hand-worked values and
//! against long finite horizons, which iterate plainly from zero.

use pomdp_classic::rocksample::RockSampleParams;
use pomdp_classic::tiger::TigerParams;
use pomdp_core::{Pomdp, PomdpBuilder};
use pomdp_solvers::{Blind, Fib, Horizon, Qmdp, Solver, solve};

use crate::common::capped;

/// A solver of either kind, for a table of them.
type Boxed<'m> = Box<dyn Solver + 'm>;

/// Runs `solver` to its own stopping rule; returns its bounds at the start
/// belief and its iteration count.
fn converge(solver: &mut dyn Solver) -> (Option<f64>, Option<f64>, usize) {
    let solution = solve(solver, &capped(100_000, None), &mut []).unwrap();
    let r = solution.report;
    (r.lower_bound, r.upper_bound, r.iterations)
}

/// Fully observed, discount 0.95, from `start`: in `start`, `collect` earns
/// 10 and ends in `exit`, `wait` earns 0 and moves to `aside`; in `aside`
/// either action earns 1 and returns to `start`; `exit` is absorbing with
/// reward 0. By hand: V(exit) = 0, V(start) = max(10, 0.95 V(aside)),
/// V(aside) = 1 + 0.95 V(start), so V(start) = 10 (waiting forever earns
/// 0.95 / (1 - 0.95^2) = 9.74) and V(aside) = 10.5.
fn exit_chain() -> Pomdp {
    let (start, aside, exit) = (0, 1, 2);
    let (collect, wait) = (0, 1);
    PomdpBuilder::new(
        ["start", "aside", "exit"],
        ["collect", "wait"],
        ["start", "aside", "exit"],
    )
    .discount(0.95)
    .start([(start, 1.0)])
    .transition(start, collect, exit, 1.0)
    .transition(start, wait, aside, 1.0)
    .transition(aside, collect, start, 1.0)
    .transition(aside, wait, start, 1.0)
    .terminal(exit)
    .reward(start, collect, 10.0)
    .reward(aside, collect, 1.0)
    .reward(aside, wait, 1.0)
    .observations_from(|_, s2| [(s2, 1.0)])
    .build()
    .unwrap()
    .model
}

#[test]
fn an_absorbing_state_settles_within_a_sweep() {
    let m = exit_chain();
    let b = m.start_belief();
    let precision = 1e-3;
    let (_, qmdp, qmdp_sweeps) = converge(&mut Qmdp::new(&m, b.clone(), Horizon::Infinite, precision).unwrap());
    let (_, fib, fib_sweeps) = converge(&mut Fib::new(&m, b.clone(), Horizon::Infinite, precision).unwrap());
    for (name, upper) in [("QMDP", qmdp), ("FIB", fib)] {
        let upper = upper.unwrap();
        // Fully observed: both bounds are the optimum, 10, and stay above it.
        assert!((10.0..10.0 + precision).contains(&upper), "{name}: {upper}");
    }
    // Left to decay by 0.95 per sweep from max R / (1 - 0.95) = 200, the
    // exit state alone would need 237 sweeps for the stopping rule
    // (200 * 0.05 * 0.95^k * 0.95 / 0.05 < 1e-3). Settled, the start-aside
    // loop sets the count: its values fall towards waiting forever's
    // (9.74, 10.25) by 0.95 per sweep from 200, and start's stays above 10
    // until aside's is below 10 / 0.95 = 10.53, after
    // ln(190 / 0.28) / -ln(0.95) = 127 sweeps, and a few more for the
    // precision.
    assert!((127..200).contains(&qmdp_sweeps), "QMDP took {qmdp_sweeps} sweeps");
    // Fully observed, FIB's update is QMDP's: its own sweeps after QMDP's
    // have nothing left to do.
    assert!(
        fib_sweeps <= qmdp_sweeps + 2,
        "FIB took {fib_sweeps} sweeps, QMDP's and its own"
    );
    let (lower, _, _) = converge(&mut Blind::new(&m, b, Horizon::Infinite, precision).unwrap());
    // Collecting forever: 10 and then nothing.
    let lower = lower.unwrap();
    assert!((10.0 - precision..=10.0).contains(&lower), "blind: {lower}");
}

#[test]
fn a_blind_self_loop_is_solved_exactly() {
    let m = TigerParams::default().build().unwrap();
    let (lower, _, _) = converge(&mut Blind::new(&m, m.start_belief(), Horizon::Infinite, 1e-3).unwrap());
    // Listening leaves the tiger where it is: -1 / (1 - 0.95) = -20, exact
    // after one step, not only to the precision.
    let lower = lower.unwrap();
    assert!((lower + 20.0).abs() < 1e-9, "{lower}");
}

#[test]
fn infinite_horizon_bounds_are_the_limits_of_plain_iteration() {
    // RockSample[4,4]: its exit is absorbing and its checks are self-loops.
    // 600 plain steps from zero are within 200 * 0.95^600 < 1e-11 of the
    // limit.
    let m = RockSampleParams::new(4, 4).build().unwrap();
    let b = m.start_belief();
    let precision = 1e-4;
    let long = Horizon::Finite(600);
    let pairs: [(&str, Boxed<'_>, Boxed<'_>); 3] = [
        (
            "QMDP",
            Box::new(Qmdp::new(&m, b.clone(), Horizon::Infinite, precision).unwrap()),
            Box::new(Qmdp::new(&m, b.clone(), long, precision).unwrap()),
        ),
        (
            "FIB",
            Box::new(Fib::new(&m, b.clone(), Horizon::Infinite, precision).unwrap()),
            Box::new(Fib::new(&m, b.clone(), long, precision).unwrap()),
        ),
        (
            "blind",
            Box::new(Blind::new(&m, b.clone(), Horizon::Infinite, precision).unwrap()),
            Box::new(Blind::new(&m, b.clone(), long, precision).unwrap()),
        ),
    ];
    for (name, mut infinite, mut finite) in pairs {
        let (lo, up, _) = converge(infinite.as_mut());
        let (flo, fup, steps) = converge(finite.as_mut());
        assert_eq!(steps, 600, "{name}");
        match (lo, up, flo, fup) {
            // Upper bounds come from above, lower bounds from below.
            (None, Some(up), None, Some(fup)) => {
                assert!(up >= fup - 1e-9 && up - fup < precision, "{name}: {up} against {fup}")
            }
            (Some(lo), None, Some(flo), None) => {
                assert!(lo <= flo + 1e-9 && flo - lo < precision, "{name}: {lo} against {flo}")
            }
            other => panic!("{name}: unexpected bounds {other:?}"),
        }
    }
}
