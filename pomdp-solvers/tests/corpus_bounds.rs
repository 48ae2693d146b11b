//! Every discounted corpus file: after a short run, our lower bounds stay
//! at or below the reference solver's upper bound, our upper bounds at or
//! above its lower bound, and our own lower bound below our own upper bound
//! at every reported iteration.

use std::time::Duration;

use pomdp_core::corpus::{corpus_dir, reference_bounds};
use pomdp_core::load_model;
use pomdp_solvers::{Check, SolverConfig, SolverKind, Termination, solve};

#[test]
fn bounds_respect_the_reference_bounds() {
    let (Some(dir), Some(rows)) = (corpus_dir(), reference_bounds()) else {
        println!("corpus or REFERENCE.md not found (set POMDP_CORPUS); skipping");
        return;
    };
    let mut failures = Vec::new();
    for r in &rows {
        let model = load_model(&dir.join(&r.file)).unwrap().model;
        let slack = 1e-6 * (1.0 + r.upper.abs());
        for kind in SolverKind::ALL {
            let mut solver = SolverConfig::default_for(kind).unwrap().build(&model, None).unwrap();
            let termination = Termination {
                time_limit: Some(Duration::from_millis(300)),
                max_iterations: Some(if matches!(kind, SolverKind::Pbvi | SolverKind::Perseus) {
                    20
                } else {
                    100_000
                }),
                ..Default::default()
            }
            .check()
            .unwrap();
            let s = solve(solver.as_mut(), &termination, &mut []).unwrap();
            if let Some(lower) = s.report.lower_bound
                && lower > r.upper + slack
            {
                failures.push(format!(
                    "{} {kind}: lower {lower} above reference upper {}",
                    r.file, r.upper
                ));
            }
            if let Some(upper) = s.report.upper_bound
                && upper < r.lower - slack
            {
                failures.push(format!(
                    "{} {kind}: upper {upper} below reference lower {}",
                    r.file, r.lower
                ));
            }
            for p in &s.report.history {
                if let (Some(l), Some(u)) = (p.status.lower, p.status.upper)
                    && l > u + slack
                {
                    failures.push(format!(
                        "{} {kind}: iteration {}: lower {l} above upper {u}",
                        r.file, p.iteration
                    ));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
