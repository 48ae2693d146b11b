//! Search episodes: how often the simulator fails and how far contact forces
//! overshoot `Fmax` when the hand keeps moving while it touches an object.
//!
//! The estimate's data policy grasps early and spends most steps without
//! contact; a controller searching for an object does the opposite: it
//! moves down until it touches, then pushes and traces in every direction.
//! Those are the steps where the equilibrium solve is hardest and where a
//! motion is most often stopped by force, so this study runs them on
//! purpose:
//!
//! - palm width 0.190 m (the default) and objects offset up to
//!   60 mm from the centreline, so that the fingers meet objects on both
//!   faces and at the tips;
//! - for each seeded scene (`scene::draw_scene`), up to 40 actions: without
//!   contact on either finger, down with weight 6 against 1 for each other
//!   motion; in contact, the six motions uniformly; Grasp with probability
//!   0.02 in contact (it ends the episode);
//! - it counts steps, failed steps (a simulation error ends the episode),
//!   motions stopped by force, the largest force met per episode, and the
//!   largest contact force left at the end of each stopped motion.
//!
//! Run: `cargo run --release -p pomdp-gripper --example search_study --
//! [--scenes N] [--seed S] [--steps L] [--verbose]`; `--verbose` prints
//! every failure (scene, step, action, error) and every motion whose peak
//! force exceeds `Fmax` by more than 10 %; `--trace K` prints every step
//! of scene `K` alone, with the joint angles. Scenes run in parallel; the
//! results do not depend on the number of threads.
//!
//! The figures before and after the bounded force stop and the solver fixes
//! are in `docs/grasp-domain.md`, "Search episodes".

use nalgebra::Point2;
use pomdp_gripper::actions::perform;
use pomdp_gripper::hand::HandSim;
use pomdp_gripper::scene::{SceneParams, draw_scene};
use pomdp_gripper::{GraspAction, GripperConfig, GripperParams};
use rand::distr::weighted::WeightedIndex;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// What one episode did.
#[derive(Debug, Default, Clone)]
struct Episode {
    steps: usize,
    failed: Option<String>,
    stopped: usize,
    /// Largest force met during the episode (any increment).
    peak: f64,
    /// The largest contact force at the end of each motion stopped by force.
    stopped_final: Vec<f64>,
    /// The largest force met during each motion stopped by force.
    stopped_peak: Vec<f64>,
    /// Largest force reported by a Grasp.
    grasp_force: Option<f64>,
    /// Steps that started with a finger touching the object.
    in_contact: usize,
    /// Increments that converged only with fresh friction anchors.
    resets: u64,
    nan: bool,
    log: Vec<String>,
}

fn run_episode(
    config: &GripperConfig,
    scenes: &SceneParams,
    seed: u64,
    index: u64,
    length: usize,
    trace: bool,
) -> Episode {
    let mut ep = Episode::default();
    let scene = match draw_scene(config, scenes, seed, index) {
        Ok(s) => s,
        Err(e) => {
            ep.failed = Some(format!("scene: {e}"));
            return ep;
        }
    };
    let mut hand = match HandSim::new(config, scene.shape.clone(), scene.mu, Point2::origin()) {
        Ok(h) => h,
        Err(e) => {
            ep.failed = Some(format!("start: {e}"));
            return ep;
        }
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5ea4c4);
    rng.set_stream(index);
    // Right, left, up, down, trace-down, trace-up.
    let (Ok(free), Ok(contact)) = (
        WeightedIndex::new([1.0, 1.0, 1.0, 6.0, 1.0, 1.0]),
        WeightedIndex::new([1.0; 6]),
    ) else {
        ep.failed = Some("bad weights".into());
        return ep;
    };
    let f_max = config.params.f_max;
    for step in 0..length {
        let touching =
            !hand.right().equilibrium().contacts.is_empty() || !hand.left().equilibrium().contacts.is_empty();
        let action = if touching && rng.random::<f64>() < 0.02 {
            GraspAction::Grasp
        } else {
            GraspAction::ALL[rng.sample(if touching { &contact } else { &free })]
        };
        ep.steps += 1;
        ep.in_contact += usize::from(touching);
        match perform(&mut hand, action, &config.params.actions, scene.centre) {
            Ok(outcome) => {
                let theta = [hand.right().equilibrium().theta, hand.left().equilibrium().theta];
                if trace {
                    println!(
                        "step {step} {}: right {:?} left {:?} force {:e} travelled {:e} stopped {}",
                        action.name(),
                        theta[0],
                        theta[1],
                        outcome.max_force,
                        outcome.travelled,
                        outcome.stopped_by_force
                    );
                }
                if !outcome.max_force.is_finite() || theta.iter().any(|t| !(t.0.is_finite() && t.1.is_finite())) {
                    ep.nan = true;
                }
                ep.peak = ep.peak.max(outcome.max_force);
                if outcome.max_force > 1.1 * f_max {
                    ep.log.push(format!(
                        "scene {index} step {step} {}: peak {:.2} N, ends at {:.2} N, stopped {}, travelled {:.2} mm",
                        action.name(),
                        outcome.max_force,
                        hand.max_force(),
                        outcome.stopped_by_force,
                        outcome.travelled * 1e3
                    ));
                }
                if outcome.stopped_by_force {
                    ep.stopped += 1;
                    ep.stopped_final.push(hand.max_force());
                    ep.stopped_peak.push(outcome.max_force);
                }
                if outcome.grasp_success.is_some() {
                    ep.grasp_force = Some(outcome.max_force);
                    break;
                }
            }
            Err(e) => {
                ep.failed = Some(format!("{e}"));
                let kind = match &scene.shape {
                    pomdp_gripper::geometry::Shape::Circle { .. } => "circle".to_string(),
                    pomdp_gripper::geometry::Shape::Polygon { vertices, .. } => format!("{}-gon", vertices.len()),
                };
                ep.log.push(format!(
                    "scene {index} step {step} {}: FAILED ({kind}): {e}",
                    action.name()
                ));
                break;
            }
        }
    }
    ep.resets = hand.right().friction_resets() + hand.left().friction_resets();
    ep
}

fn quantiles(values: &mut [f64]) -> String {
    if values.is_empty() {
        return "none".into();
    }
    values.sort_by(f64::total_cmp);
    let q = |p: f64| values[((values.len() - 1) as f64 * p).round() as usize];
    format!(
        "n {}, median {:.2}, 90 % {:.2}, 99 % {:.2}, max {:.2} N",
        values.len(),
        q(0.5),
        q(0.9),
        q(0.99),
        q(1.0)
    )
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut scenes_n = 300u64;
    let mut seed = 0u64;
    let mut length = 40usize;
    let mut verbose = false;
    let mut trace: Option<u64> = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or_else(|| format!("{a} needs a value"));
        match a.as_str() {
            "--scenes" => scenes_n = value()?.parse()?,
            "--seed" => seed = value()?.parse()?,
            "--steps" => length = value()?.parse()?,
            "--verbose" => verbose = true,
            "--trace" => trace = Some(value()?.parse()?),
            other => return Err(format!("unknown argument {other}").into()),
        }
    }
    let mut params = GripperParams::default_params();
    params.palm_width = 0.190;
    params.scenes.offset_x = (-0.060, 0.060);
    let config = params.check()?;
    let scenes = config.params.scenes.clone().check()?;
    if let Some(index) = trace {
        let e = run_episode(&config, &scenes, seed, index, length, true);
        println!("{:?}", e.failed);
        return Ok(());
    }
    let start = std::time::Instant::now();
    let episodes: Vec<Episode> = (0..scenes_n)
        .into_par_iter()
        .map(|i| run_episode(&config, &scenes, seed, i, length, false))
        .collect();
    let seconds = start.elapsed().as_secs_f64();
    let steps: usize = episodes.iter().map(|e| e.steps).sum();
    let failed = episodes.iter().filter(|e| e.failed.is_some()).count();
    let stopped: usize = episodes.iter().map(|e| e.stopped).sum();
    let nan = episodes.iter().filter(|e| e.nan).count();
    if verbose {
        for e in &episodes {
            for line in &e.log {
                println!("{line}");
            }
        }
    }
    let mut kinds: std::collections::BTreeMap<String, usize> = Default::default();
    for e in episodes.iter().filter_map(|e| e.failed.as_ref()) {
        // Group messages by their text without the numbers.
        let kind: String = e
            .chars()
            .map(|c| if c.is_ascii_digit() { '#' } else { c })
            .collect::<String>()
            .replace("#.#", "#")
            .replace("##", "#");
        *kinds.entry(kind).or_default() += 1;
    }
    println!(
        "search study: {scenes_n} scenes, seed {seed}, up to {length} actions, palm width 0.190 m, offset_x (-0.060, 0.060), Fmax {} N ({seconds:.1} s)",
        config.params.f_max
    );
    println!(
        "steps {steps}, failed {failed} ({:.2} % of steps), episodes with NaN {nan}",
        100.0 * failed as f64 / steps.max(1) as f64
    );
    for (kind, n) in &kinds {
        println!("  {n} x {kind}");
    }
    let in_contact: usize = episodes.iter().map(|e| e.in_contact).sum();
    let resets: u64 = episodes.iter().map(|e| e.resets).sum();
    println!(
        "steps starting in contact {in_contact}, motions stopped by force {stopped}, increments solved only with fresh friction anchors {resets}"
    );
    let mut peaks: Vec<f64> = episodes.iter().map(|e| e.peak).filter(|&p| p > 0.0).collect();
    println!(
        "peak force per episode (episodes with contact): {}",
        quantiles(&mut peaks)
    );
    let mut finals: Vec<f64> = episodes.iter().flat_map(|e| e.stopped_final.clone()).collect();
    let below = finals.iter().filter(|&&f| f <= config.params.f_max).count();
    println!(
        "force at the end of a stopped motion: {} ({below} at or below Fmax)",
        quantiles(&mut finals)
    );
    let mut stopped_peaks: Vec<f64> = episodes.iter().flat_map(|e| e.stopped_peak.clone()).collect();
    println!("peak force of a stopped motion: {}", quantiles(&mut stopped_peaks));
    let mut grasps: Vec<f64> = episodes.iter().filter_map(|e| e.grasp_force).collect();
    println!("force after a grasp: {}", quantiles(&mut grasps));
    Ok(())
}
