//! A lower bound is a promise about the policy handed out: on every
//! discounted corpus file and on generated models, every solver's policy
//! earns at least its reported lower bound at b0, within 3 standard errors
//! of a Monte Carlo evaluation (plus the return the evaluation's horizon
//! leaves out). The runs are capped by iterations, as in `corpus_bounds`,
//! so that they end the same way on any machine.

use pomdp_core::{Check, EvaluationParams, Pomdp, evaluate, load_model};
use pomdp_solvers::SolverKind;

use crate::common::{reference_corpus, run_default};

/// The episodes of each evaluation.
const EPISODES: usize = 300;
/// What the evaluation's horizon may leave out of the return.
const TAIL: f64 = 1e-2;

/// Every solver's shortfall on `model`, as messages.
fn shortfalls(name: &str, model: &Pomdp) -> Vec<String> {
    let horizon = EvaluationParams::horizon_for(model, TAIL).expect("a discounted model");
    let params = EvaluationParams {
        episodes: EPISODES,
        horizon,
        seed: 3,
    }
    .check()
    .unwrap();
    let mut failures = Vec::new();
    for kind in SolverKind::ALL {
        let max_iterations = match kind {
            SolverKind::Pbvi | SolverKind::Perseus => 20,
            SolverKind::Hsvi => 50,
            _ => 100_000,
        };
        let solution = run_default(kind, model, max_iterations, None);
        let Some(lower) = solution.report.lower_bound else {
            continue;
        };
        let report = evaluate(model, &solution.policy, &params).unwrap();
        let slack = 3.0 * report.stderr + TAIL + 1e-9 * (1.0 + lower.abs());
        if report.mean + slack < lower {
            failures.push(format!(
                "{name} {kind}: lower bound {lower} but the policy earns {} ± {}",
                report.mean, report.stderr
            ));
        }
    }
    failures
}

#[test]
fn generated_models_policies_earn_their_lower_bounds() {
    let models = [
        ("tiger", pomdp_classic::tiger::TigerParams::default().build().unwrap()),
        (
            "rocksample[4,4]",
            pomdp_classic::rocksample::RockSampleParams::new(4, 4).build().unwrap(),
        ),
        (
            "rocksample[5,5], d0 = 4",
            pomdp_classic::rocksample::RockSampleParams {
                half_efficiency_distance: Some(4.0),
                ..pomdp_classic::rocksample::RockSampleParams::new(5, 5)
            }
            .build()
            .unwrap(),
        ),
    ];
    let failures: Vec<String> = models.iter().flat_map(|(name, m)| shortfalls(name, m)).collect();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn corpus_policies_earn_their_lower_bounds() {
    let Some((dir, rows)) = reference_corpus() else {
        return;
    };
    let mut failures = Vec::new();
    for r in &rows {
        let model = load_model(dir.join(&r.file)).unwrap().model;
        failures.extend(shortfalls(&r.file, &model));
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
