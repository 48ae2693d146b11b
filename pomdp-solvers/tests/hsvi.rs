//! HSVI2: the exact Tiger value, SARSOP's RockSample bounds, monotone
//! bounds, and a policy whose Monte Carlo return agrees with its bound.
//!
//! Every run stops on a target gap or an iteration cap, never on the wall
//! clock, so each assertion holds or fails the same way on any machine.

use pomdp_core::{Check, EvaluationParams, Pomdp, evaluate};
use pomdp_solvers::{Solution, SolverKind, StopReason, solve};

use crate::common::{capped, run_default};

/// Trials allowed to reach a gap of 1e-3: about ten times what Tiger and
/// RockSample [4,4] and [5,5] need (125, 116 and 186 trials).
const TRIALS: usize = 2000;

/// Runs HSVI to a gap of 1e-3 at b0, or `TRIALS` trials.
fn run(model: &Pomdp) -> Solution {
    run_default(SolverKind::Hsvi, model, TRIALS, Some(1e-3))
}

/// The run reached its target gap before the cap.
fn assert_converged(s: &Solution) {
    assert!(
        matches!(s.report.stop_reason, StopReason::Converged | StopReason::TargetGap),
        "stopped by {:?} after {} trials",
        s.report.stop_reason,
        s.report.iterations
    );
    let (l, u) = (s.report.lower_bound.unwrap(), s.report.upper_bound.unwrap());
    assert!(u - l <= 1e-3, "gap {}", u - l);
}

/// The lower bound never falls, the upper bound never rises, and the lower
/// stays at or below the upper at every report.
fn assert_monotone(s: &Solution) {
    let mut last = (f64::NEG_INFINITY, f64::INFINITY);
    for p in &s.report.history {
        let (l, u) = (p.status.lower.unwrap(), p.status.upper.unwrap());
        assert!(l <= u + 1e-9, "iteration {}: {l} > {u}", p.iteration);
        assert!(l >= last.0 - 1e-12 && u <= last.1 + 1e-12, "iteration {}", p.iteration);
        last = (l, u);
    }
}

#[test]
fn tiger_bounds_bracket_the_exact_value_and_meet() {
    let m = pomdp_classic::tiger::TigerParams::default().build().unwrap();
    let s = run(&m);
    let (l, u) = (s.report.lower_bound.unwrap(), s.report.upper_bound.unwrap());
    // 19.3714 is the exact optimum of tiger.95 (incremental pruning).
    assert!(l <= 19.3714 + 1e-4 && u >= 19.3714 - 1e-4, "[{l}, {u}]");
    assert_converged(&s);
    assert_monotone(&s);
}

#[test]
fn rocksample_reaches_the_reference_bounds() {
    // REFERENCE.md, SARSOP on the standard instances (the authors'
    // generators): [4,4] converged at 17.9245; [5,5] reached 19.2369
    // (upper 20.2671) in 120 s. The figures are rounded to 1e-4.
    let m = pomdp_classic::rocksample::RockSampleParams::new(4, 4).build().unwrap();
    let s = run(&m);
    let (l, u) = (s.report.lower_bound.unwrap(), s.report.upper_bound.unwrap());
    assert_converged(&s);
    assert!(l <= 17.9245 + 1e-4 && u >= 17.9245 - 1e-4, "[4,4]: [{l}, {u}]");
    assert!(l >= 17.9245 - 1e-3 - 1e-4, "[4,4]: lower {l}");
    assert_monotone(&s);
    // [5,5]'s sensor, 2^(-d/4), leaves a gap that closes slowly: after 1000
    // trials both bounds are at least as tight as SARSOP's after 120 s.
    let m = pomdp_classic::rocksample::RockSampleParams::new(5, 5).build().unwrap();
    let s = run_default(SolverKind::Hsvi, &m, 1000, Some(1e-3));
    let (l, u) = (s.report.lower_bound.unwrap(), s.report.upper_bound.unwrap());
    assert!(
        l >= 19.2369 - 1e-4 && u <= 20.2671 + 1e-4 && l <= u,
        "[5,5]: [{l}, {u}]"
    );
    assert_monotone(&s);
}

#[test]
fn the_policy_earns_its_lower_bound() {
    let m = pomdp_classic::rocksample::RockSampleParams::new(4, 4).build().unwrap();
    let s = run(&m);
    assert_converged(&s);
    let bound = s.report.lower_bound.unwrap();
    let horizon = EvaluationParams::horizon_for(&m, 1e-3).unwrap();
    let r = evaluate(
        &m,
        &s.policy,
        &EvaluationParams {
            episodes: 4000,
            horizon,
            seed: 7,
        }
        .check()
        .unwrap(),
    )
    .unwrap();
    // A valid lower bound the policy carries out: the return is at least the
    // bound, up to sampling error (3 standard errors, 99.7 %).
    assert!(
        r.mean >= bound - 3.0 * r.stderr,
        "return {} ± {} against bound {bound}",
        r.mean,
        r.stderr
    );
    assert!(r.mean <= s.report.upper_bound.unwrap() + 3.0 * r.stderr);
}

#[test]
fn the_observed_part_of_the_state_is_found_in_flat_models() {
    use pomdp_solvers::structure::StateClasses;
    // RockSample[4,4]: the rover's cell is observed, the rocks are not: one
    // class of 2^4 rock states per cell, and the terminal state alone.
    let m = pomdp_classic::rocksample::RockSampleParams::new(4, 4).build().unwrap();
    let c = StateClasses::detect(&m);
    assert_eq!(c.num_classes(), 16 + 1);
    assert_eq!(c.largest(), 16);
    let start = c.class_of_belief(&m.start_belief()).expect("b0 lies in one cell");
    assert!(
        c.members(start)
            .iter()
            .all(|&s| m.states().name(s as usize).starts_with("x0y2-"))
    );
    // Tag: the robot's cell is observed, the opponent's is not. b0 spreads
    // over every cell, so it lies in no single class.
    let tag = pomdp_classic::tag::TagParams::default().build().unwrap();
    let c = StateClasses::detect(&tag);
    assert!(c.num_classes() >= 29, "{} classes", c.num_classes());
    assert_eq!(c.class_of_belief(&tag.start_belief()), None);
    // Tiger: nothing is observed for sure, so one class.
    let tiger = pomdp_classic::tiger::TigerParams::default().build().unwrap();
    assert_eq!(StateClasses::detect(&tiger).num_classes(), 1);
}

#[test]
fn per_class_bounds_converge_to_the_flat_value() {
    use pomdp_solvers::{Horizon, Hsvi, HsviParams, Solver};
    let m = pomdp_classic::rocksample::RockSampleParams::new(4, 4).build().unwrap();
    let termination = capped(TRIALS, Some(1e-3));
    let mut values = Vec::new();
    for detect_structure in [true, false] {
        let params = HsviParams {
            detect_structure,
            ..HsviParams::default()
        };
        let mut solver = Hsvi::new(&m, params.check().unwrap(), Horizon::Infinite).unwrap();
        let s = solve(&mut solver as &mut dyn Solver, &termination, &mut []).unwrap();
        assert_converged(&s);
        assert_monotone(&s);
        values.push((s.report.lower_bound.unwrap(), s.report.upper_bound.unwrap()));
    }
    // Each interval holds the other's value.
    for &(l, u) in &values {
        for &(l2, u2) in &values {
            assert!(l <= u2 + 1e-9 && l2 <= u + 1e-9, "{values:?}");
        }
    }
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    // Tag's trials refresh many children at once, which goes parallel;
    // RockSample[5,5]'s beliefs (32 states under 10 actions at the start)
    // are large enough for its expansions to go parallel too.
    let models = [
        (pomdp_classic::tag::TagParams::default().build().unwrap(), 150),
        (
            pomdp_classic::rocksample::RockSampleParams::new(5, 5).build().unwrap(),
            60,
        ),
    ];
    for (m, trials) in &models {
        let run_on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let s = run_default(SolverKind::Hsvi, m, *trials, None);
                let last = s.report.history.last().unwrap().status;
                (
                    last.lower.unwrap().to_bits(),
                    last.upper.unwrap().to_bits(),
                    last.alpha_vectors,
                    last.upper_points,
                )
            })
        };
        assert_eq!(run_on(1), run_on(2), "{} states", m.num_states());
    }
}

#[test]
fn a_tree_that_drops_beliefs_gives_the_same_results_on_any_thread_count() {
    // Beliefs dropped for memory are freed on the pool, computed again
    // when read, and refreshed beside expansions: none of it may depend on
    // the thread count.
    use pomdp_solvers::{Horizon, Hsvi, HsviParams, Solver};
    let m = pomdp_classic::tag::TagParams::default().build().unwrap();
    let run_on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let params = HsviParams {
                tree_memory_mib: 2,
                ..HsviParams::default()
            };
            let mut solver = Hsvi::new(&m, params.check().unwrap(), Horizon::Infinite).unwrap();
            let s = solve(&mut solver as &mut dyn Solver, &capped(300, None), &mut []).unwrap();
            let metric = |name: &str| solver.metrics().iter().find(|(n, _)| *n == name).map(|&(_, v)| v);
            let evictions = metric("tree_evictions").unwrap();
            let last = s.report.history.last().unwrap().status;
            (
                last.lower.unwrap().to_bits(),
                last.upper.unwrap().to_bits(),
                last.alpha_vectors,
                last.upper_points,
                evictions.to_bits(),
            )
        })
    };
    let one = run_on(1);
    assert!(
        f64::from_bits(one.4) > 0.0,
        "no belief was dropped: the test shows nothing"
    );
    assert_eq!(one, run_on(2));
}

#[test]
fn a_full_tree_stops_growing_and_the_bounds_stay_valid() {
    use pomdp_solvers::{Horizon, Hsvi, HsviParams, Solver};
    let m = pomdp_classic::tag::TagParams::default().build().unwrap();
    let params = HsviParams {
        tree_memory_mib: 1,
        ..HsviParams::default()
    };
    let mut solver = Hsvi::new(&m, params.check().unwrap(), Horizon::Infinite).unwrap();
    let s = solve(&mut solver as &mut dyn Solver, &capped(400, None), &mut []).unwrap();
    assert_monotone(&s);
    // One expansion past the limit at most: Tag's 5 x 30 children of at
    // most 30 states each are well under another MiB.
    assert!(solver.tree_bytes() < 2 << 20, "{} bytes", solver.tree_bytes());
    // It still improved on the blind bound (-20) and brackets the value
    // that longer runs reach (about -6.0).
    let (l, u) = (s.report.lower_bound.unwrap(), s.report.upper_bound.unwrap());
    assert!(l > -19.0 && l <= -5.9 && u >= -6.1, "[{l}, {u}]");
    assert!(
        HsviParams {
            tree_memory_mib: 0,
            ..HsviParams::default()
        }
        .check()
        .is_err()
    );
}

/// A rover on four cells in a row (fully observed, deterministic moves)
/// and two rocks at cells 1 and 3 (hidden, each good or bad): `right`,
/// `left`, `sample` (a good rock +10 and it turns bad, a bad one -10) and
/// `check` (the nearer rock, seen right 90% of the time at its cell, 70%
/// elsewhere). States `cell * 4 + rock1 * 2 + rock3`.
fn factored_rover() -> Pomdp {
    use pomdp_core::{PomdpBuilder, StateFactors, StateVariable};
    let split = |s: usize| (s / 4, (s / 2) % 2, s % 2);
    let join = |c: usize, r1: usize, r3: usize| c * 4 + r1 * 2 + r3;
    let (right, left, sample, check) = (0, 1, 2, 3);
    let states: Vec<String> = (0..16).map(|s| format!("s{s}")).collect();
    let model = PomdpBuilder::new(states, ["right", "left", "sample", "check"], ["good", "bad", "none"])
        .discount(0.95)
        .start((0..4).map(|rocks| (rocks, 0.25)))
        .transitions_from(|s, a| {
            let (c, r1, r3) = split(s);
            let next = match a {
                _ if a == right => join((c + 1).min(3), r1, r3),
                _ if a == left => join(c.saturating_sub(1), r1, r3),
                _ if a == sample && c == 1 => join(c, 1, r3),
                _ if a == sample && c == 3 => join(c, r1, 1),
                _ => s,
            };
            [(next, 1.0)]
        })
        .observations_from(|a, s| {
            let (c, r1, r3) = split(s);
            let (rock, at) = if c <= 1 { (r1, 1) } else { (r3, 3) };
            let right_p = if c == at { 0.9 } else { 0.7 };
            if a == check {
                vec![(rock, right_p), (1 - rock, 1.0 - right_p)]
            } else {
                vec![(2, 1.0)]
            }
        })
        .rewards_from(|s, a| {
            let (c, r1, r3) = split(s);
            match (a == sample, c) {
                (true, 1) => [10.0, -10.0][r1],
                (true, 3) => [10.0, -10.0][r3],
                (true, _) => -10.0,
                _ => 0.0,
            }
        })
        .build()
        .unwrap()
        .model;
    let var = |name: &str, values: &[&str], fully_observed| StateVariable {
        name: name.into(),
        values: values.iter().map(|v| v.to_string()).collect(),
        fully_observed,
    };
    let factors = StateFactors::new(vec![
        var("cell", &["c0", "c1", "c2", "c3"], true),
        var("rock1", &["good", "bad"], false),
        var("rock3", &["good", "bad"], false),
    ])
    .unwrap();
    model.with_state_factors(factors).unwrap()
}

#[test]
fn hsvi_takes_the_declared_split_when_it_holds() {
    use pomdp_solvers::structure::{ClassOrigin, StateClasses};
    use pomdp_solvers::{Horizon, Hsvi, HsviParams, Solver};
    let m = factored_rover();
    // The declared classes are the cells, as detection finds them.
    let declared = StateClasses::declared(&m).unwrap();
    assert_eq!(declared.num_classes(), 4);
    assert_eq!(declared.members(2), [8, 9, 10, 11]);
    assert_eq!(declared, StateClasses::detect(&m));
    // Written as POMDPX with its variables and read back: the same split.
    let back = pomdp_core::parse_pomdpx(&pomdp_core::write_pomdpx(&m), "rover.pomdpx")
        .unwrap()
        .model;
    assert_eq!(StateClasses::declared(&back).unwrap(), declared);
    assert_eq!(back.transition(2), m.transition(2));

    let termination = capped(TRIALS, Some(1e-3));
    let mut values = Vec::new();
    for model in [&m, &m.clone().without_state_factors()] {
        let params = HsviParams::default().check().unwrap();
        let mut solver = Hsvi::new(model, params, Horizon::Infinite).unwrap();
        let s = solve(&mut solver as &mut dyn Solver, &termination, &mut []).unwrap();
        assert_converged(&s);
        let origin = solver.class_origin().unwrap();
        match origin {
            ClassOrigin::Declared => assert!(model.state_factors().is_some()),
            ClassOrigin::Detected { declared_refused } => {
                assert!(model.state_factors().is_none());
                assert!(declared_refused.contains("no fully observed"), "{declared_refused}");
            }
        }
        values.push((s.report.lower_bound.unwrap(), s.report.upper_bound.unwrap()));
    }
    for &(l, u) in &values {
        for &(l2, u2) in &values {
            assert!(l <= u2 + 1e-9 && l2 <= u + 1e-9, "{values:?}");
        }
    }
}

#[test]
fn a_declared_split_the_observations_do_not_reveal_falls_back_to_detection() {
    use pomdp_core::{StateFactors, StateVariable};
    use pomdp_solvers::structure::{ClassOrigin, StateClasses};
    // Tag (s = robot * 30 + opponent) with the robot declared fully
    // observed: its b0 spreads over every cell, and `yes` (the opponent is
    // here) does not say which, so the split breaks invariant (1).
    let tag = pomdp_classic::tag::TagParams::default().build().unwrap();
    let var = |name: &str, n: usize, fully_observed| StateVariable {
        name: name.into(),
        values: (0..n).map(|i| format!("v{i}")).collect(),
        fully_observed,
    };
    let tag = tag
        .with_state_factors(StateFactors::new(vec![var("robot", 29, true), var("opponent", 30, false)]).unwrap())
        .unwrap();
    let e = StateClasses::declared(&tag).unwrap_err().to_string();
    assert!(e.contains("the start belief leads to states"), "{e}");
    let (classes, origin) = StateClasses::declared_or_detected(&tag);
    assert_eq!(classes, StateClasses::detect(&tag));
    assert!(matches!(origin, ClassOrigin::Detected { declared_refused } if declared_refused == e));
}
