//! Solver properties on random models: every reported lower bound stays
//! below every reported upper bound, each solver's bounds move only
//! toward each other, and HSVI's policy earns its lower bound within Monte
//! Carlo error.

use pomdp_core::strategies::{ModelSizes, random_model};
use pomdp_core::{Check, EvaluationParams, Pomdp, evaluate};
use pomdp_solvers::{AlphaVectorPolicy, SolveReport, SolverKind};
use proptest::prelude::*;

use crate::common::run_default;

fn small() -> ModelSizes {
    ModelSizes {
        states: 2..6,
        actions: 1..4,
        observations: 1..4,
        discount: 0.9,
    }
}

fn run(kind: SolverKind, model: &Pomdp, iterations: usize) -> (SolveReport, AlphaVectorPolicy) {
    let s = run_default(kind, model, iterations, None);
    (s.report, s.policy)
}

/// Bounds may only tighten from one report to the next (up to rounding).
fn assert_monotone(report: &SolveReport) -> Result<(), TestCaseError> {
    for w in report.history.windows(2) {
        let (a, b) = (&w[0].status, &w[1].status);
        if let (Some(x), Some(y)) = (a.lower, b.lower) {
            prop_assert!(y >= x - 1e-9, "{}: lower {x} -> {y}", report.solver);
        }
        if let (Some(x), Some(y)) = (a.upper, b.upper) {
            prop_assert!(y <= x + 1e-9, "{}: upper {x} -> {y}", report.solver);
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(40))]

    #[test]
    fn every_lower_bound_is_below_every_upper_bound(model in random_model(small())) {
        // Every solver with a bound (greedy has none).
        let kinds = SolverKind::ALL.into_iter().filter(|&k| k != SolverKind::Greedy);
        let reports: Vec<SolveReport> = kinds.map(|k| run(k, &model, 60).0).collect();
        let lowers: Vec<f64> = reports.iter().flat_map(|r| r.history.iter().filter_map(|p| p.status.lower)).collect();
        let uppers: Vec<f64> = reports.iter().flat_map(|r| r.history.iter().filter_map(|p| p.status.upper)).collect();
        let best_lower = lowers.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let best_upper = uppers.iter().copied().fold(f64::INFINITY, f64::min);
        prop_assert!(best_lower <= best_upper + 1e-6, "lower {best_lower} above upper {best_upper}");
        for r in &reports {
            assert_monotone(r)?;
        }
        // FIB is never looser than QMDP (Hauskrecht 2000); each stops within
        // its precision (1e-3) of its fixed point, at a different sweep.
        prop_assert!(reports[1].upper_bound.unwrap() <= reports[0].upper_bound.unwrap() + 2e-3);
    }

    #[test]
    fn hsvi_earns_its_lower_bound(model in random_model(small())) {
        let (report, policy) = run(SolverKind::Hsvi, &model, 200);
        let lower = report.lower_bound.unwrap();
        let horizon = EvaluationParams::horizon_for(&model, 1e-3).unwrap();
        let params = EvaluationParams { episodes: 2000, horizon, seed: 3 }.check().unwrap();
        let mc = evaluate(&model, &policy, &params).unwrap();
        // Three standard errors, plus the truncation at the horizon.
        prop_assert!(
            mc.mean >= lower - 3.0 * mc.stderr - 1e-2,
            "return {} ± {} below the lower bound {lower}",
            mc.mean,
            mc.stderr
        );
    }
}
