//! Solvers on Tiger, whose optimal value at the uniform belief is 19.3714
//! (exact incremental pruning, `REFERENCE.md`), and finite-horizon values
//! worked by hand.

use pomdp_classic::tiger::TigerParams;
use pomdp_core::InvalidParameter;
use pomdp_core::{Belief, EvaluationParams, Pomdp, evaluate, load_model};
use pomdp_solvers::{
    Blind, Check, Error, Fib, Horizon, Hsvi, HsviParams, Pbvi, PbviParams, Perseus, PerseusParams, Qmdp, Solver,
    SolverKind, SolverSettings, Termination, solve,
};

use crate::common::capped;

/// What the tests vary: the horizon (`None`: discounted), the precision and
/// the seed.
#[derive(Clone, Copy, Default)]
struct Options {
    horizon: Option<usize>,
    precision: Option<f64>,
    seed: Option<u64>,
}

fn build<'m>(kind: SolverKind, model: &'m Pomdp, o: &Options) -> Result<Box<dyn Solver + 'm>, Error> {
    let mut settings = SolverSettings::new(kind);
    if let Some(p) = o.precision {
        settings.set_precision(p);
    }
    if let Some(seed) = o.seed {
        settings.set_seed(seed);
    }
    settings.check()?.build(model, o.horizon)
}

const TIGER_OPTIMUM: f64 = 19.3714;

fn models() -> Vec<(String, Pomdp)> {
    let mut v = vec![("generated".to_string(), TigerParams::default().build().unwrap())];
    match pomdp_core::corpus::corpus_file("tiger.95.POMDP") {
        Some(p) => v.push(("tiger.95.POMDP".into(), load_model(&p).unwrap().model)),
        None => println!("corpus not found; testing the generated Tiger only"),
    }
    v
}

fn run(kind: SolverKind, model: &Pomdp, options: &Options, iterations: usize) -> pomdp_solvers::Solution {
    let mut solver = build(kind, model, options).unwrap();
    solve(solver.as_mut(), &capped(iterations, Some(1e-4)), &mut []).unwrap()
}

#[test]
fn point_based_lower_bounds_reach_the_optimum() {
    for (name, m) in models() {
        for kind in [SolverKind::Pbvi, SolverKind::Perseus] {
            // At the default precision of 1e-3 Perseus stops 1.03e-3 short on
            // its 14 sampled beliefs; a tighter stall rule closes that.
            let options = Options {
                precision: Some(1e-5),
                ..Options::default()
            };
            let s = run(kind, &m, &options, 2000);
            let lower = s.report.lower_bound.unwrap();
            assert!(
                (lower - TIGER_OPTIMUM).abs() < 1e-3,
                "{name} {kind}: lower bound {lower}"
            );
            // Lower bounds never rise above the optimum (up to its rounding).
            assert!(lower <= TIGER_OPTIMUM + 5e-5, "{name} {kind}: {lower}");
            for p in &s.report.history {
                assert!(p.status.lower.unwrap() <= p.status.upper.unwrap() + 1e-9);
            }
            // And never fall from one iteration to the next.
            for w in s.report.history.windows(2) {
                assert!(
                    w[1].status.lower.unwrap() >= w[0].status.lower.unwrap() - 1e-9,
                    "{name} {kind}"
                );
            }
        }
    }
}

#[test]
fn upper_bounds_are_above_the_optimum_and_fib_below_qmdp() {
    for (name, m) in models() {
        let q = run(SolverKind::Qmdp, &m, &Options::default(), 10_000);
        let f = run(SolverKind::Fib, &m, &Options::default(), 10_000);
        let (qu, fu) = (q.report.upper_bound.unwrap(), f.report.upper_bound.unwrap());
        assert!(qu >= TIGER_OPTIMUM && fu >= TIGER_OPTIMUM, "{name}: {qu} {fu}");
        assert!(fu <= qu + 1e-9, "{name}: FIB {fu} above QMDP {qu}");
        for k in 0..=20 {
            let p = k as f64 / 20.0;
            let b = Belief::from_dense(&[p, 1.0 - p]).unwrap();
            let (qv, fv) = (q.policy.vector_value(&b), f.policy.vector_value(&b));
            assert!(fv <= qv + 1e-9, "{name} at {p}: FIB {fv} QMDP {qv}");
        }
        // QMDP on Tiger, by hand: knowing the side, the MDP opens the other
        // door every step, V = 10 / (1 - 0.95) = 200 in both states. At the
        // uniform belief, listening then scores -1 + 0.95 * 200 = 189, and
        // opening a door 0.5 * 200 + 0.5 * (-100 + 0.95 * 200) = 145.
        assert!((qu - 189.0).abs() < 1e-2, "{name}: QMDP {qu}");
    }
}

#[test]
fn blind_and_greedy_by_hand() {
    let m = TigerParams::default().build().unwrap();
    let s = run(SolverKind::Blind, &m, &Options::default(), 100_000);
    // Listening forever: -1 / (1 - 0.95) = -20; opening a door forever:
    // -45 / (1 - 0.95) = -900. The bound is the larger, within precision.
    let lower = s.report.lower_bound.unwrap();
    assert!((lower + 20.0).abs() < 1e-3, "{lower}");
    let g = run(SolverKind::Greedy, &m, &Options::default(), 1);
    assert_eq!(g.report.lower_bound, None);
    // Uniform belief: listen (-1) beats opening (-45).
    assert_eq!(g.policy.best_action(&m.start_belief()), 0);
    let sure_left = Belief::from_dense(&[0.99, 0.01]).unwrap();
    assert_eq!(g.policy.best_action(&sure_left), 2);
}

#[test]
fn finite_horizons_by_hand() {
    let m = TigerParams::default().build().unwrap();
    let options = |h| Options {
        horizon: Some(h),
        ..Options::default()
    };
    // One step: the best immediate reward, listening: -1.
    // Two steps: listening twice, -1 - 0.95 = -1.95 (opening after one
    // listen earns 0.85 * 10 - 0.15 * 100 = -6.5 < -1).
    for (h, want) in [(1, -1.0), (2, -1.95)] {
        for kind in [SolverKind::Pbvi, SolverKind::Perseus, SolverKind::Blind] {
            let s = run(kind, &m, &options(h), 1000);
            assert_eq!(s.report.iterations, h, "{kind}");
            let lower = s.report.lower_bound.unwrap();
            assert!((lower - want).abs() < 1e-12, "{kind} H={h}: {lower}");
        }
    }
    // QMDP, two steps: listen, then the best reward knowing the side, 10.
    let s = run(SolverKind::Qmdp, &m, &options(2), 1000);
    assert!((s.report.upper_bound.unwrap() - (-1.0 + 0.95 * 10.0)).abs() < 1e-12);
}

#[test]
fn undiscounted_models_need_a_horizon() {
    let m = TigerParams {
        discount: 1.0,
        ..TigerParams::default()
    }
    .build()
    .unwrap();
    for kind in SolverKind::ALL {
        if kind == SolverKind::Greedy {
            continue;
        }
        let e = build(kind, &m, &Options::default()).err().expect("an error");
        assert!(matches!(e, Error::NeedsHorizon), "{kind}: {e}");
        let options = Options {
            horizon: Some(3),
            ..Options::default()
        };
        if kind == SolverKind::Hsvi {
            // Heuristic search needs discounting; a horizon is refused clearly.
            let e = build(kind, &m, &options).err().expect("an error");
            assert!(
                matches!(e, Error::InvalidParameter(InvalidParameter { name: "horizon", .. })),
                "{e}"
            );
            continue;
        }
        let s = run(kind, &m, &options, 10);
        assert_eq!(s.report.iterations, 3, "{kind}");
    }
    // The constructors refuse the infinite horizon themselves, not only
    // the catalog: their values would start from infinity.
    let b0 = m.start_belief();
    assert!(matches!(
        Qmdp::new(&m, b0.clone(), Horizon::Infinite, 1e-3),
        Err(Error::NeedsHorizon)
    ));
    assert!(matches!(
        Fib::new(&m, b0.clone(), Horizon::Infinite, 1e-3),
        Err(Error::NeedsHorizon)
    ));
    assert!(matches!(
        Blind::new(&m, b0, Horizon::Infinite, 1e-3),
        Err(Error::NeedsHorizon)
    ));
    assert!(matches!(
        Pbvi::new(&m, PbviParams::default().check().unwrap(), Horizon::Infinite),
        Err(Error::NeedsHorizon)
    ));
    assert!(matches!(
        Perseus::new(&m, PerseusParams::default().check().unwrap(), Horizon::Infinite),
        Err(Error::NeedsHorizon)
    ));
    // HSVI says the same as the others: the missing horizon is the fault,
    // not a wrong horizon parameter.
    let e = Hsvi::new(&m, HsviParams::default().check().unwrap(), Horizon::Infinite)
        .err()
        .expect("an error");
    assert!(matches!(e, Error::NeedsHorizon), "{e}");
    // Three undiscounted steps of listening: -3 is the blind bound.
    let s = run(
        SolverKind::Blind,
        &m,
        &Options {
            horizon: Some(3),
            ..Options::default()
        },
        10,
    );
    assert_eq!(s.report.lower_bound, Some(-3.0));
}

#[test]
fn evaluation_agrees_with_the_lower_bound() {
    let m = TigerParams::default().build().unwrap();
    let s = run(SolverKind::Perseus, &m, &Options::default(), 500);
    let lower = s.report.lower_bound.unwrap();
    let params = EvaluationParams {
        episodes: 4000,
        horizon: 200,
        seed: 11,
    }
    .check()
    .unwrap();
    let r = evaluate(&m, &s.policy, &params).unwrap();
    // 99% interval: mean + 2.576 stderr must reach the lower bound.
    assert!(r.mean + 2.576 * r.stderr >= lower, "{r:?} vs {lower}");
    // And the optimum is not beaten beyond noise.
    assert!(r.mean - 2.576 * r.stderr <= TIGER_OPTIMUM, "{r:?}");
}

#[test]
fn same_seed_same_policy_on_one_and_two_threads() {
    let m = TigerParams {
        listen_accuracy: 0.7,
        ..TigerParams::default()
    }
    .build()
    .unwrap();
    for kind in [SolverKind::Pbvi, SolverKind::Perseus] {
        let solve_on = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    let options = Options {
                        seed: Some(5),
                        ..Options::default()
                    };
                    run(kind, &m, &options, 40)
                })
        };
        let (a, b) = (solve_on(1), solve_on(2));
        assert_eq!(a.policy, b.policy, "{kind}");
        assert_eq!(a.report.lower_bound, b.report.lower_bound, "{kind}");
        assert_eq!(a.report.belief_points, b.report.belief_points, "{kind}");
    }
}

#[test]
fn time_limit_returns_the_best_policy_so_far() {
    let m = TigerParams::default().build().unwrap();
    let mut solver = build(SolverKind::Pbvi, &m, &Options::default()).unwrap();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(true));
    let termination = Termination {
        stop: Some(stop),
        ..Default::default()
    }
    .check()
    .unwrap();
    let s = solve(solver.as_mut(), &termination, &mut []).unwrap();
    assert_eq!(s.report.stop_reason, pomdp_solvers::StopReason::Interrupted);
    assert_eq!(s.report.iterations, 0);
    // The stop also cut the set-up short: no blind sweep ran, and the bound
    // is the blind bound's start, the best action's worst reward forever,
    // listening: -1 / (1 - 0.95). It is a valid policy already.
    assert!(!s.policy.alphas.is_empty());
    assert!((s.report.lower_bound.unwrap() + 20.0).abs() < 1e-9);
}

#[test]
fn direct_construction_reports_q_vectors() {
    let m = TigerParams::default().build().unwrap();
    let mut q = Qmdp::new(&m, m.start_belief(), Horizon::Finite(1), 1e-3).unwrap();
    q.step(&pomdp_solvers::Budget::unlimited()).unwrap();
    assert_eq!(q.q_vectors()[1], vec![-100.0, 10.0]);
    let mut f = Fib::new(&m, m.start_belief(), Horizon::Finite(1), 1e-3).unwrap();
    f.step(&pomdp_solvers::Budget::unlimited()).unwrap();
    assert_eq!(f.q_vectors()[2], vec![10.0, -100.0]);
}
