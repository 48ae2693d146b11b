//! A finite-horizon run cut short after `k` of its `H` steps reports its
//! `k`-step values plus the best (upper bounds) or worst (lower bounds)
//! reward for each step left: its bounds stay bounds of the `H`-step
//! problem, checked against Tiger's exact `H`-step optimum, and its policy
//! earns its lower bound over `H` steps.

use pomdp_classic::tiger::TigerParams;
use pomdp_core::{Check, EvaluationParams, evaluate};
use pomdp_solvers::{SolverConfig, SolverKind, solve};

use crate::common::{capped, tiger_finite_horizon_optimum};

#[test]
fn runs_cut_short_keep_bounds_of_the_whole_horizon() {
    let p = TigerParams::default();
    let model = p.build().unwrap();
    let h = 10;
    let exact = tiger_finite_horizon_optimum(&p, h);
    let params = EvaluationParams {
        episodes: 2_000,
        horizon: h,
        seed: 5,
    }
    .check()
    .unwrap();
    let mut checked = 0;
    for kind in SolverKind::ALL.into_iter().filter(|k| *k != SolverKind::Hsvi) {
        for k in [1, 2, 4, 7, 10, 40] {
            let mut solver = SolverConfig::default_for(kind).unwrap().build(&model, Some(h)).unwrap();
            let solution = solve(solver.as_mut(), &capped(k, None), &mut []).unwrap();
            let (lower, upper) = (solution.report.lower_bound, solution.report.upper_bound);
            if let Some(hi) = upper {
                assert!(
                    hi >= exact - 1e-9,
                    "{kind} after {k}: upper {hi} below the optimum {exact}"
                );
                checked += 1;
            }
            if let Some(lo) = lower {
                assert!(
                    lo <= exact + 1e-9,
                    "{kind} after {k}: lower {lo} above the optimum {exact}"
                );
                let earned = evaluate(&model, &solution.policy, &params).unwrap();
                assert!(
                    earned.mean + 3.0 * earned.stderr + 1e-9 >= lo,
                    "{kind} after {k}: lower bound {lo}, the policy earns {} ± {}",
                    earned.mean,
                    earned.stderr
                );
                checked += 1;
            }
        }
    }
    // QMDP, FIB (upper), blind (lower), PBVI and Perseus (both).
    assert_eq!(checked, 7 * 6);
}
