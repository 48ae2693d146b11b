//! Models whose values overflow `f64` are refused before solving, naming
//! the reward, and a bound that still goes non-finite during a run stops it
//! with an error instead of "converged".

use pomdp_core::{Pomdp, parse_pomdp};
use pomdp_solvers::horizon::VALUE_LIMIT;
use pomdp_solvers::{
    Check, Error, Fib, Horizon, Hsvi, HsviParams, Pbvi, PbviParams, Perseus, PerseusParams, Qmdp, SolverConfig,
    SolverKind, Termination, solve,
};

/// Two states and two actions, rewards of plus and minus `reward`, under
/// `discount`.
fn model(reward: &str, discount: f64) -> Pomdp {
    let text = format!(
        "discount: {discount}\nvalues: reward\nstates: a b\nactions: x y\nobservations: o p\n\
         T: * identity\nO: * uniform\nR: x : a : * : * {reward}\nR: y : b : * : * -{reward}\n"
    );
    parse_pomdp(&text, "big.pomdp").unwrap().model
}

#[test]
fn every_solver_refuses_rewards_whose_values_overflow() {
    // 1e308 / (1 - 0.95) is infinite: every solver once "converged" on
    // infinite or NaN bounds (PBVI and Perseus panicked in a debug build).
    let m = model("1e308", 0.95);
    for kind in SolverKind::ALL {
        let e = SolverConfig::default_for(kind)
            .unwrap()
            .build(&m, None)
            .err()
            .expect("an error");
        match &e {
            Error::ValueOverflow {
                state,
                action,
                reward,
                over,
                scale,
            } => {
                assert_eq!((state.as_str(), action.as_str(), *reward), ("a", "x", 1e308), "{kind}");
                assert_eq!(over, "/ (1 - discount 0.95)", "{kind}");
                assert_eq!(*scale, f64::INFINITY, "{kind}");
            }
            other => panic!("{kind}: {other}"),
        }
        assert!(e.to_string().starts_with("R(a, x) = 1e308 is too large"), "{kind}: {e}");
    }
    // The constructors check too: with the model's names where they have
    // them, by index where they see only the model's parts.
    let b0 = m.start_belief();
    let e = Qmdp::new(&m, b0.clone(), Horizon::Infinite, 1e-3)
        .err()
        .expect("an error");
    assert!(e.to_string().starts_with("R(state 0, action 0) = 1e308"), "{e}");
    let e = Fib::new(&m, b0, Horizon::Infinite, 1e-3).err().expect("an error");
    assert!(matches!(e, Error::ValueOverflow { .. }), "{e}");
    let overflow = |e: Error| matches!(&e, Error::ValueOverflow { state, .. } if state == "a");
    assert!(overflow(
        Pbvi::new(&m, PbviParams::default().check().unwrap(), Horizon::Infinite)
            .err()
            .unwrap()
    ));
    assert!(overflow(
        Perseus::new(&m, PerseusParams::default().check().unwrap(), Horizon::Infinite)
            .err()
            .unwrap()
    ));
    assert!(overflow(
        Hsvi::new(&m, HsviParams::default().check().unwrap(), Horizon::Infinite)
            .err()
            .unwrap()
    ));
}

#[test]
fn the_limit_is_on_the_values_not_the_rewards() {
    // A finite reward whose discounted sum passes the limit.
    let m = model("1e299", 0.95);
    let e = SolverConfig::default_for(SolverKind::Blind)
        .unwrap()
        .build(&m, None)
        .err()
        .expect("an error");
    assert!(
        matches!(&e, Error::ValueOverflow { scale, .. } if *scale > VALUE_LIMIT),
        "{e}"
    );
    // Below it, the solvers run and their bounds are finite: QMDP's is
    // 1e298 / (1 - 0.5) = 2e298 in the rewarding state.
    let m = model("1e298", 0.5);
    for kind in SolverKind::ALL {
        let mut solver = SolverConfig::default_for(kind).unwrap().build(&m, None).unwrap();
        let rule = Termination {
            max_iterations: Some(20),
            ..Termination::default()
        }
        .check()
        .unwrap();
        let report = solve(solver.as_mut(), &rule, &mut []).unwrap().report;
        for bound in [report.lower_bound, report.upper_bound].into_iter().flatten() {
            assert!(bound.is_finite(), "{kind}: {bound}");
        }
    }
    let mut qmdp = Qmdp::new(&m, m.start_belief(), Horizon::Infinite, 1e-3).unwrap();
    solve(&mut qmdp, &Termination::default().check().unwrap(), &mut []).unwrap();
    let q = &qmdp.q_vectors()[0];
    assert!((q[0] / 2e298 - 1.0).abs() < 1e-9, "{}", q[0]);
}

#[test]
fn a_finite_horizon_bounds_the_values_by_its_steps() {
    // Undiscounted: H steps of 1e298 reach H x 1e298.
    let m = model("1e298", 1.0);
    let e = SolverConfig::default_for(SolverKind::Qmdp)
        .unwrap()
        .build(&m, Some(1000))
        .err()
        .expect("an error");
    match &e {
        Error::ValueOverflow { over, scale, .. } => {
            assert_eq!(over, "x 1000 steps");
            assert!((scale / 1e301 - 1.0).abs() < 1e-12, "{scale}");
        }
        other => panic!("{other}"),
    }
    let mut qmdp = SolverConfig::default_for(SolverKind::Qmdp)
        .unwrap()
        .build(&m, Some(10))
        .unwrap();
    let report = solve(qmdp.as_mut(), &Termination::default().check().unwrap(), &mut [])
        .unwrap()
        .report;
    // Ten steps of `x` from the uniform start: 1e298 a step in `a`, nothing
    // in `b` (where `y` would cost 1e298): half of 1e299.
    let upper = report.upper_bound.unwrap();
    assert!((upper / 5e298 - 1.0).abs() < 1e-12, "{upper}");
}
