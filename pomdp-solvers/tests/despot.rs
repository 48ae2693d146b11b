//! AR-DESPOT: the finite-horizon optimum of Tiger at a fixed trial count,
//! seeded runs on any number of threads, the root's bounds on RockSample
//! [4,4], terminal states, and parameter checks.
//!
//! Every planner here runs a fixed number of trials per step, never a
//! time, so each assertion holds or fails the same way on any machine.

use pomdp_classic::rocksample::RockSampleParams;
use pomdp_classic::tiger::TigerParams;
use pomdp_core::seeded::stream;
use pomdp_core::{
    Agent, Belief, BeliefUpdater, Check, EvaluationParams, EvaluationReport, GenerativePomdp, ParticleFilter, Pomdp,
    RngCore, Step, evaluate_agent,
};
use pomdp_solvers::backup::PointBackup;
use pomdp_solvers::online::despot::{
    BlindLowerBound, MdpUpperBound, ScenarioLowerBound, ScenarioUpperBound, SearchStats, TrivialUpperBound,
};
use pomdp_solvers::online::{Despot, DespotConfig, DespotParams, Planner, PlanningAgent, StepBudget};
use pomdp_solvers::{AlphaSet, Budget, Error, sweep};

use crate::common::tiger_finite_horizon_optimum;

fn params(trials: usize) -> DespotParams {
    DespotParams {
        budget: StepBudget::Simulations(trials),
        ..DespotParams::default()
    }
}

/// The mean discounted return of DESPOT with the bounds `bounds()` makes
/// (once per worker), on the exact belief.
fn evaluate<U, L>(
    model: &Pomdp,
    config: &DespotConfig,
    bounds: impl Fn() -> (U, L) + Sync,
    episodes: usize,
    horizon: usize,
    seed: u64,
) -> EvaluationReport
where
    U: ScenarioUpperBound<Pomdp>,
    L: ScenarioLowerBound<Pomdp>,
{
    let eval = EvaluationParams {
        episodes,
        horizon,
        seed,
    }
    .check()
    .unwrap();
    evaluate_agent(model, &eval, || {
        let (upper, lower) = bounds();
        let despot = Despot::with_bounds(model, config.clone(), upper, lower).unwrap();
        PlanningAgent::new(model, BeliefUpdater::new(model), despot)
    })
    .unwrap()
}

#[test]
fn tiger_dynamic_programme_agrees_with_the_solvers() {
    let p = TigerParams::default();
    let model = p.build().unwrap();
    // Long horizons reach the infinite-horizon optimum, 19.3714 (exact
    // incremental pruning): 0.95^400 * 110 / 0.05 < 3e-6.
    assert!((tiger_finite_horizon_optimum(&p, 400) - 19.3714).abs() < 1e-4);
    // By hand: one step, listen (-1); two, listen twice (-1.95).
    assert!((tiger_finite_horizon_optimum(&p, 1) + 1.0).abs() < 1e-12);
    assert!((tiger_finite_horizon_optimum(&p, 2) + 1.95).abs() < 1e-12);
    // Point-based backups at every belief reachable in `h` steps, `h`
    // sweeps from zero: the exact `h`-step value at those beliefs.
    for h in [5, 10] {
        let beliefs: Vec<Belief> = (-(h as i32)..=h as i32)
            .map(|n| {
                let left = 1.0 / (1.0 + (0.15f64 / 0.85).powi(n));
                Belief::from_dense(&[left, 1.0 - left]).unwrap()
            })
            .collect();
        let backup = PointBackup::new(&model).unwrap();
        let mut alphas = AlphaSet::new(2);
        alphas.push(0, &[0.0, 0.0]);
        for _ in 0..h {
            alphas = sweep(&backup, &beliefs, &alphas, false, &Budget::unlimited())
                .unwrap()
                .0;
        }
        let (dp, backed) = (tiger_finite_horizon_optimum(&p, h), alphas.value(&model.start_belief()));
        assert!((dp - backed).abs() < 1e-9, "H={h}: {dp} by hand, {backed} by backups");
    }
}

#[test]
fn despot_reaches_the_finite_horizon_optimum_of_tiger() {
    let p = TigerParams::default();
    let model = p.build().unwrap();
    let horizon = 10;
    let optimum = tiger_finite_horizon_optimum(&p, horizon); // 6.6934
    let blind = BlindLowerBound::new(&model).unwrap();
    let mdp = MdpUpperBound::new(&model).unwrap();
    // 200 scenarios and 50 trials a step.
    let config = DespotParams {
        scenarios: 200,
        ..params(50)
    }
    .check()
    .unwrap();
    let r = evaluate(&model, &config, || (&mdp, &blind), 800, horizon, 1);
    println!(
        "Tiger H={horizon}: mean {:.4}, 95% CI [{:.4}, {:.4}], optimum {optimum:.4}",
        r.mean, r.ci95.0, r.ci95.1
    );
    assert!(r.ci95.0 <= optimum && optimum <= r.ci95.1, "{r:?} vs {optimum}");
    // The interval is narrow enough to tell the optimum from listening
    // forever, -(1 - 0.95^10) / 0.05 = -8.03.
    assert!(r.ci95.0 > -8.03 + 10.0);
}

#[test]
fn seeded_runs_agree_on_one_and_two_threads() {
    let model = TigerParams::default().build().unwrap();
    // The default bounds: random rollouts, which draw from the scenarios'
    // streams too.
    let config = DespotParams {
        scenarios: 100,
        depth: 10,
        ..params(20)
    }
    .check()
    .unwrap();
    let run = |threads: usize, seed: u64| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let eval = EvaluationParams {
                    episodes: 8,
                    horizon: 6,
                    seed,
                }
                .check()
                .unwrap();
                evaluate_agent(&model, &eval, || {
                    let despot = Despot::new(&model, config.clone()).unwrap();
                    PlanningAgent::new(&model, BeliefUpdater::new(&model), despot)
                })
                .unwrap()
                .returns
            })
    };
    let one = run(1, 3);
    assert_eq!(one, run(2, 3));
    // Not the same episodes under every seed: the seed reaches them.
    assert_ne!(one, run(1, 4));
}

/// The bounds of a plan at `trials` trials from RockSample [4,4]'s b0.
fn rocksample_plan<U, L>(model: &Pomdp, trials: usize, upper: U, lower: L) -> (f64, SearchStats)
where
    U: ScenarioUpperBound<Pomdp>,
    L: ScenarioLowerBound<Pomdp>,
{
    let mut despot = Despot::with_bounds(model, params(trials).check().unwrap(), upper, lower).unwrap();
    let plan = despot.plan(&model.start_belief(), &mut stream(5, 0, 0)).unwrap();
    let stats = despot.last_search().unwrap();
    assert_eq!(plan.simulations, stats.trials);
    (plan.value, stats)
}

#[test]
fn root_bounds_on_rocksample_are_ordered_tighten_and_bracket_the_optimum() {
    let model = RockSampleParams::new(4, 4).build().unwrap();
    // SARSOP's converged value of RockSample [4,4] (REFERENCE.md).
    let optimum = 17.9245;
    // The root's bounds are empirical, over 500 scenarios: they bracket
    // the optimum up to the scenarios' sampling error, which for returns
    // within [-100, 50] is below 1 (two standard errors).
    let slack = 2.0;
    let mdp = MdpUpperBound::new(&model).unwrap();
    let blind = BlindLowerBound::new(&model).unwrap();
    let mut last: Option<SearchStats> = None;
    for trials in [150, 300, 600] {
        let (value, s) = rocksample_plan(&model, trials, &mdp, &blind);
        println!("RockSample [4,4], {trials} trials: [{:.4}, {:.4}]", s.lower, s.upper);
        assert!(s.lower <= s.upper, "{s:?}");
        assert!(s.lower <= optimum + slack && s.upper >= optimum - slack, "{s:?}");
        // The chosen action's bound is the root's, or below it.
        assert!(value <= s.lower + 1e-12 && value > -100.0, "{value} {s:?}");
        // The same seed replays the same first trials: more trials only
        // tighten the bounds.
        if let Some(l) = last {
            assert!(
                s.lower >= l.lower - 1e-12 && s.upper <= l.upper + 1e-12,
                "{l:?} then {s:?}"
            );
            assert!(s.upper - s.lower < l.upper - l.lower);
        }
        last = Some(s);
    }
    // The default bounds (the trivial upper bound, random rollouts) are
    // looser, and still ordered around the optimum.
    let config = params(30).check().unwrap();
    let upper = TrivialUpperBound::new(&model, &config).unwrap();
    let (_, s) = rocksample_plan(
        &model,
        30,
        upper,
        pomdp_solvers::online::despot::PolicyLowerBound::random(&config),
    );
    assert!(s.lower <= optimum + slack && optimum - slack <= s.upper, "{s:?}");
    // The trivial bound at the root: at most 10 per step for 90 steps.
    assert!(s.upper <= 10.0 * (1.0 - 0.95f64.powi(90)) / 0.05 + 1e-9);
}

/// Two steps to the end: from `Start`, `wait` (action 0) earns nothing and
/// leads to `Ready`, `cash` (action 1) earns 9 and ends; from `Ready`,
/// every action earns 10 and ends. The best is to wait: 0.95 * 10 = 9.5.
struct TwoSteps {
    range: bool,
}

impl GenerativePomdp for TwoSteps {
    type State = u8;

    fn num_actions(&self) -> usize {
        2
    }

    fn discount(&self) -> f64 {
        0.95
    }

    fn initial_state(&self, _rng: &mut dyn RngCore) -> u8 {
        0
    }

    fn step(&self, state: &u8, action: usize, _rng: &mut dyn RngCore) -> Step<u8> {
        let (next_state, reward) = match (state, action) {
            (0, 0) => (1, 0.0),
            (0, _) => (2, 9.0),
            _ => (2, 10.0),
        };
        Step {
            next_state,
            observation: 0,
            reward,
        }
    }

    fn is_terminal(&self, state: &u8) -> bool {
        *state == 2
    }

    fn reward_range(&self) -> Option<(f64, f64)> {
        self.range.then_some((0.0, 10.0))
    }
}

/// A point belief on a state of [`TwoSteps`].
struct At(u8);

impl pomdp_core::SampleBelief<u8> for At {
    fn sample_state(&self, _rng: &mut dyn RngCore) -> u8 {
        self.0
    }
}

#[test]
fn terminal_states_end_their_scenarios() {
    let model = TwoSteps { range: true };
    let mut despot = Despot::new(&model, params(100).check().unwrap()).unwrap();
    let plan = despot.plan(&At(0), &mut stream(0, 0, 0)).unwrap();
    assert_eq!(plan.action, 0);
    assert!((plan.value - 9.5).abs() < 1e-12, "{plan:?}");
    // Every scenario ends within two steps, so the bounds meet at once:
    // the root's expansion, then its one child's.
    let s = despot.last_search().unwrap();
    assert_eq!((s.trials, s.max_depth), (2, 1), "{s:?}");
    assert!((s.upper - 9.5).abs() < 1e-12 && (s.lower - 9.5).abs() < 1e-12);
    // From a terminal state nothing is left to plan.
    let plan = despot.plan(&At(2), &mut stream(0, 0, 0)).unwrap();
    assert_eq!((plan.simulations, plan.value), (0, 0.0));
}

#[test]
fn plans_from_a_particle_belief() {
    let model = TigerParams::default().build().unwrap();
    let config = DespotParams {
        scenarios: 100,
        depth: 10,
        ..params(100)
    }
    .check()
    .unwrap();
    let despot = Despot::new(&model, config).unwrap();
    let mut agent = PlanningAgent::new(&model, ParticleFilter::new(500).unwrap(), despot);
    let mut rng = stream(8, 0, 0);
    agent.reset(&mut rng).unwrap();
    // Uniform belief: listen.
    assert_eq!(agent.act(&mut rng).unwrap(), 0);
    assert_eq!(agent.last_plan().unwrap().simulations, 100);
}

#[test]
fn invalid_parameters_are_refused() {
    let refused = |p: DespotParams| match p.check() {
        Err(Error::InvalidParameter(e)) => e.name,
        other => panic!("accepted: {other:?}"),
    };
    let d = DespotParams::default;
    assert_eq!(refused(DespotParams { scenarios: 0, ..d() }), "scenarios");
    assert_eq!(refused(DespotParams { depth: 0, ..d() }), "depth");
    for xi in [0.0, -0.5, 1.5, f64::NAN] {
        assert_eq!(refused(DespotParams { xi, ..d() }), "xi");
    }
    for lambda in [-0.1, f64::INFINITY, f64::NAN] {
        assert_eq!(refused(DespotParams { lambda, ..d() }), "lambda");
    }
    for budget in [
        StepBudget::Simulations(0),
        StepBudget::Time(std::time::Duration::ZERO),
        StepBudget::Time(std::time::Duration::from_secs(100_000)),
    ] {
        assert_eq!(refused(DespotParams { budget, ..d() }), "budget");
    }
    // The published defaults are accepted.
    let c = d().check().unwrap();
    assert_eq!((c.scenarios, c.depth, c.xi, c.lambda), (500, 90, 0.95, 0.0));
    // Without a reward range the trivial bound cannot be made: the default
    // planner is refused, and one with a bound of its own is not.
    let model = TwoSteps { range: false };
    let e = Despot::new(&model, c.clone()).err().expect("an error");
    assert!(
        matches!(&e, Error::InvalidParameter(p) if p.name == "upper_bound"),
        "{e}"
    );
    struct Ten;
    impl ScenarioUpperBound<TwoSteps> for Ten {
        fn value(&self, _: &TwoSteps, _: &u8, _: usize) -> f64 {
            10.0
        }
    }
    let lower = pomdp_solvers::online::despot::PolicyLowerBound::random(&c);
    assert!(Despot::with_bounds(&model, c, Ten, lower).is_ok());
    // The vector bounds need a discount below 1.
    let undiscounted = TigerParams {
        discount: 1.0,
        ..TigerParams::default()
    }
    .build()
    .unwrap();
    assert!(matches!(BlindLowerBound::new(&undiscounted), Err(Error::NeedsHorizon)));
    assert!(matches!(MdpUpperBound::new(&undiscounted), Err(Error::NeedsHorizon)));
}
