//! Online planners: POMCP plays Tiger as its optimal policy does, at a
//! fixed simulation count, and seeded runs do not depend on the thread
//! count.

use pomdp_classic::tiger::TigerParams;
use pomdp_core::{BeliefUpdater, Check, EvaluationParams, ParticleFilter, evaluate_agent};
use pomdp_solvers::online::{PlanningAgent, Pomcp, PomcpParams, StepBudget};

use crate::common::tiger_optimal_return;

#[test]
fn tiger_optimal_return_is_the_exact_values_limit() {
    // Over a long horizon the optimal policy earns Tiger's optimal value,
    // 19.3714, less the discounted tail (0.95^300 * 19.37 < 1e-5).
    assert!((tiger_optimal_return(300) - 19.3714).abs() < 1e-3);
    // One step: listen, -1.
    assert_eq!(tiger_optimal_return(1), -1.0);
}

fn pomcp_config(simulations: usize) -> pomdp_solvers::online::PomcpConfig {
    PomcpParams {
        budget: StepBudget::simulations(simulations).unwrap(),
        // Value new nodes at 0: random rollouts in Tiger (opening doors at
        // random, -45 a step) would make listening look good only because
        // it delays them.
        rollout_depth: Some(0),
        ..PomcpParams::default()
    }
    .check()
    .unwrap()
}

#[test]
fn pomcp_earns_tigers_optimal_return_at_a_fixed_simulation_count() {
    let model = TigerParams::default().build().unwrap();
    let horizon = 20;
    let optimal = tiger_optimal_return(horizon);
    let params = EvaluationParams {
        episodes: 100,
        horizon,
        seed: 3,
    }
    .check()
    .unwrap();
    let config = pomcp_config(3000);
    let report = evaluate_agent(&model, &params, || {
        PlanningAgent::new(&model, BeliefUpdater::new(&model), Pomcp::new(&model, config.clone()))
    })
    .unwrap();
    assert!(
        report.ci95.0 <= optimal && optimal <= report.ci95.1,
        "optimal {optimal}, POMCP {report:?}"
    );
    // Always listening earns -(1 - 0.95^20) / 0.05 = -12.83: far outside.
    assert!(report.ci95.0 > -12.83, "{report:?}");
}

#[test]
fn seeded_pomcp_gives_the_same_returns_on_one_and_two_threads() {
    let model = TigerParams::default().build().unwrap();
    let params = EvaluationParams {
        episodes: 8,
        horizon: 6,
        seed: 9,
    }
    .check()
    .unwrap();
    let config = pomcp_config(200);
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                evaluate_agent(&model, &params, || {
                    PlanningAgent::new(
                        &model,
                        ParticleFilter::new(300).unwrap(),
                        Pomcp::new(&model, config.clone()),
                    )
                })
                .unwrap()
            })
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one.returns, two.returns);
    assert!(one.std_dev > 0.0, "{one:?}");
}

#[test]
fn pomcp_parameters_are_checked() {
    let bad = |p: PomcpParams| p.check().is_err();
    assert!(bad(PomcpParams {
        exploration: Some(f64::NAN),
        ..PomcpParams::default()
    }));
    assert!(bad(PomcpParams {
        max_depth: 0,
        ..PomcpParams::default()
    }));
    assert!(bad(PomcpParams {
        discount_epsilon: 1.0,
        ..PomcpParams::default()
    }));
    assert!(bad(PomcpParams {
        budget: StepBudget::Simulations(0),
        ..PomcpParams::default()
    }));
}

#[test]
fn a_cpu_time_budget_plans_until_the_thread_has_spent_it() {
    use pomdp_solvers::online::{Despot, DespotParams, Planner};
    let model = TigerParams::default().build().unwrap();
    let budget = StepBudget::cpu_seconds(0.02).unwrap();
    assert_eq!(budget.time(), Some(std::time::Duration::from_millis(20)));
    let mut rng = pomdp_core::seeded::stream(8, 0, 0);
    let b0 = model.start_belief();
    let pomcp = PomcpParams {
        budget,
        ..PomcpParams::default()
    };
    let plan = Pomcp::new(&model, pomcp.check().unwrap()).plan(&b0, &mut rng).unwrap();
    // The loop stops only once the thread's CPU clock has passed the
    // budget, and Tiger's POMCP never stops early.
    assert!(plan.elapsed >= std::time::Duration::from_millis(20), "{plan:?}");
    assert!(plan.simulations > 1, "{plan:?}");
    let despot = DespotParams {
        budget,
        ..DespotParams::default()
    };
    let plan = Despot::new(&model, despot.check().unwrap())
        .unwrap()
        .plan(&b0, &mut rng)
        .unwrap();
    assert!(plan.simulations >= 1, "{plan:?}");
}

/// Tiger knowledge that allows only listening (action 0) and prefers it.
struct OnlyListen;

impl pomdp_core::ActionKnowledge<pomdp_core::Pomdp> for OnlyListen {
    type Summary = u32;

    fn root(&self, _model: &pomdp_core::Pomdp, _draw: &mut dyn FnMut() -> usize) -> u32 {
        0
    }

    fn advance(&self, _model: &pomdp_core::Pomdp, depth: &mut u32, _action: usize, _observation: usize) {
        *depth += 1;
    }

    fn actions(&self, _model: &pomdp_core::Pomdp, depth: &u32, _state: &usize, sets: &mut pomdp_core::ActionSets) {
        // At the root only listening; below it, every action, and an
        // index past the model's actions, which planners ignore.
        if *depth == 0 {
            sets.legal.push(0);
        }
        sets.preferred.push(0);
        sets.preferred.push(99);
    }
}

#[test]
fn knowledge_confines_the_root_to_its_legal_actions_and_counts_prior_visits() {
    use pomdp_solvers::online::Planner;
    let model = TigerParams::default().build().unwrap();
    let listen = model.action_index("listen").unwrap();
    // Opening a door at the uniform belief is worth -45 at once, and yet
    // from a point belief on the left it is the best action: knowledge
    // that allows only listening must still listen.
    let sure_left = pomdp_core::Belief::point(2, 0).unwrap();
    let config = PomcpParams {
        budget: StepBudget::simulations(500).unwrap(),
        prior_visits: 7,
        prior_value: 3.0,
        ..PomcpParams::default()
    }
    .check()
    .unwrap();
    let mut rng = pomdp_core::seeded::stream(4, 0, 0);
    let mut free = Pomcp::new(&model, config.clone());
    assert_ne!(free.plan(&sure_left, &mut rng).unwrap().action, listen);
    let mut pomcp = Pomcp::new(&model, config).with_knowledge(OnlyListen);
    let plan = pomcp.plan(&sure_left, &mut rng).unwrap();
    assert_eq!(plan.action, listen);
    let root = pomcp.root_values();
    // Every simulation listens at the root, on top of the 7 prior visits;
    // the doors show as never tried.
    assert_eq!(root[listen].0, 500 + 7);
    for (a, &(visits, value)) in root.iter().enumerate() {
        if a != listen {
            assert_eq!((visits, value), (0, f64::NEG_INFINITY), "action {a}");
        }
    }
}

#[test]
fn rocksample_knowledge_lifts_pomcp_at_a_fixed_simulation_count() {
    use pomdp_classic::rocksample::RockSampleParams;
    // RockSample[5,5] with the DESPOT authors' rules (an illegal move
    // costs -100 and stays): random rollouts stray off the grid and back
    // and make every plan look poor; the preferred actions head for the
    // rocks and then east.
    let rs = RockSampleParams {
        illegal_actions_stay: true,
        ..RockSampleParams::new(5, 5)
    }
    .check()
    .unwrap();
    let model = rs.build().unwrap();
    let knowledge = rs.knowledge();
    let params = EvaluationParams {
        episodes: 40,
        horizon: 60,
        seed: 5,
    }
    .check()
    .unwrap();
    let config = PomcpParams {
        budget: StepBudget::simulations(400).unwrap(),
        ..PomcpParams::default()
    }
    .check()
    .unwrap();
    let plain = evaluate_agent(&model, &params, || {
        PlanningAgent::new(&model, BeliefUpdater::new(&model), Pomcp::new(&model, config.clone()))
    })
    .unwrap();
    let guided = evaluate_agent(&model, &params, || {
        PlanningAgent::new(
            &model,
            BeliefUpdater::new(&model),
            Pomcp::new(&model, config.clone()).with_knowledge(&knowledge),
        )
    })
    .unwrap();
    assert!(
        guided.ci95.0 > plain.ci95.1,
        "with knowledge {guided:?}, without {plain:?}"
    );
    // No policy earns more than sampling all five rocks good and leaving:
    // an upper end no run can pass.
    let best: f64 = (0..6).map(|i| 10.0 * 0.95f64.powi(i)).sum();
    assert!(guided.mean < best, "{guided:?}");
}
