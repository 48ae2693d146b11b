//! Every discounted corpus file: after a short run (a fixed number of
//! iterations, so that it ends the same way on any machine), our lower bounds stay
//! at or below SARSOP's upper bound (the corpus's `REFERENCE.md`), our upper
//! bounds at or above its lower bound, and our own lower bound below our own
//! upper bound at every reported iteration.

use pomdp_core::load_model;
use pomdp_solvers::SolverKind;

use crate::common::{reference_corpus, run_default};

#[test]
fn bounds_respect_the_reference_bounds() {
    let Some((dir, rows)) = reference_corpus() else {
        return;
    };
    let mut failures = Vec::new();
    for r in &rows {
        let model = load_model(dir.join(&r.file)).unwrap().model;
        let slack = 1e-6 * (1.0 + r.upper.abs());
        for kind in SolverKind::ALL {
            // The value-iteration bounds stop at their precision well
            // before their cap; a point-based iteration or a trial costs
            // far more, so those get a few.
            let max_iterations = match kind {
                SolverKind::Pbvi | SolverKind::Perseus => 20,
                SolverKind::Hsvi => 50,
                _ => 100_000,
            };
            let s = run_default(kind, &model, max_iterations, None);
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
