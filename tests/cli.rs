//! Runs the built `pomdp` binary on good and bad inputs.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::{Mutex, MutexGuard, PoisonError};

/// Held while a test starts a process. A process forked by one test's
/// thread holds copies of every pipe then open in this binary until it
/// execs, so a test that closes its child's standard output would
/// otherwise find, now and then, a reader still there (and its child
/// exit 0 instead of on SIGPIPE).
static SPAWNING: Mutex<()> = Mutex::new(());

fn spawning() -> MutexGuard<'static, ()> {
    SPAWNING.lock().unwrap_or_else(PoisonError::into_inner)
}

/// `cmd.spawn()` under [`SPAWNING`].
fn spawn(cmd: &mut Command) -> Child {
    let _guard = spawning();
    cmd.spawn().expect("the command starts")
}

/// `cmd.output()`, started under [`SPAWNING`].
fn output(cmd: &mut Command) -> Output {
    let child = spawn(cmd.stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped()));
    child.wait_with_output().expect("the command ends")
}

fn pomdp(args: &[&str]) -> Output {
    output(Command::new(env!("CARGO_BIN_EXE_pomdp")).args(args))
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn json(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "stderr: {}", stderr(o));
    serde_json::from_str(stdout(o).trim()).unwrap_or_else(|e| panic!("not JSON ({e}): {}", stdout(o)))
}

/// A fresh scratch folder per test.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pomdp-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

#[test]
fn info_json_on_a_generated_model() {
    let v = json(&pomdp(&["info", "gen:tiger", "--json"]));
    assert_eq!(v["states"], 2);
    assert_eq!(v["actions"], 3);
    assert_eq!(v["observations"], 2);
    assert_eq!(v["discount"], 0.95);
    assert_eq!(v["transition_nonzeros"], 10);
}

#[test]
fn info_reports_warnings_and_undiscounted_models() {
    let dir = scratch("warn");
    let f = write(
        &dir,
        "m.POMDP",
        "values: rewards\nstates: 2\nactions: 1\nobservations: 1\nT: * identity\nO: * uniform\n",
    );
    let v = json(&pomdp(&["info", &f, "--json"]));
    assert_eq!(v["discount"], 1.0);
    assert_eq!(v["undiscounted"], true);
    assert_eq!(v["warnings"].as_array().map(Vec::len), Some(2));
    let o = pomdp(&["info", &f]);
    assert!(o.status.success());
    assert!(stderr(&o).contains("warning: `values: rewards`"), "{}", stderr(&o));
    assert!(stdout(&o).contains("undiscounted"), "{}", stdout(&o));
}

#[test]
fn bad_file_prints_file_line_column_and_fails() {
    let dir = scratch("bad");
    let f = write(
        &dir,
        "bad.pomdp",
        "discount: 0.9\nvalues: reward\nstates: 2\nactions: 1\nobservations: 1\nT: 0 : 0 : 0 1.5\n",
    );
    let o = pomdp(&["info", &f]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(
        err.contains(&format!("{f}:6:14: probability `1.5` is outside [0, 1]")),
        "{err}"
    );
    let o = pomdp(&["info", &dir.join("absent.pomdp").display().to_string()]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("absent.pomdp"), "{}", stderr(&o));
    let o = pomdp(&["info", "gen:nonesuch"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("gen:tiger"), "{}", stderr(&o));
}

#[test]
fn convert_round_trips_between_formats() {
    let dir = scratch("convert");
    let ron = dir.join("tiger.ron").display().to_string();
    let text = dir.join("tiger.pomdp").display().to_string();
    assert!(pomdp(&["convert", "gen:tiger", &ron]).status.success());
    assert!(pomdp(&["convert", &ron, &text]).status.success());
    let a = json(&pomdp(&["info", &ron, "--json"]));
    let b = json(&pomdp(&["info", &text, "--json"]));
    for key in [
        "states",
        "actions",
        "observations",
        "discount",
        "transition_nonzeros",
        "reward_min",
    ] {
        assert_eq!(a[key], b[key], "{key}");
    }
    let o = pomdp(&["convert", "gen:tiger", &dir.join("tiger.txt").display().to_string()]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("unsupported extension"), "{}", stderr(&o));
}

#[test]
fn convert_writes_and_reads_pomdpx() {
    let dir = scratch("pomdpx");
    let xml = dir.join("rs.pomdpx").display().to_string();
    let text = dir.join("rs.pomdp").display().to_string();
    let o = pomdp(&["convert", "gen:rocksample-4-4", &xml]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::read_to_string(&xml).unwrap().contains("<pomdpx"));
    let o = pomdp(&["convert", &xml, &text]);
    assert!(o.status.success(), "{}", stderr(&o));
    let a = json(&pomdp(&["info", "gen:rocksample-4-4", "--json"]));
    let b = json(&pomdp(&["info", &xml, "--json"]));
    let c = json(&pomdp(&["info", &text, "--json"]));
    for key in [
        "states",
        "actions",
        "observations",
        "discount",
        "transition_nonzeros",
        "reward_min",
        "reward_max",
    ] {
        assert_eq!(a[key], b[key], "{key}");
        assert_eq!(a[key], c[key], "{key}");
    }
    // A broken file: its name, line and column.
    let bad = write(
        &dir,
        "bad.pomdpx",
        "<pomdpx>\n<Discount>0.9</Discount>\n<Variable>\n<StateVar/>\n</Variable>\n</pomdpx>\n",
    );
    let o = pomdp(&["info", &bad]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains(&format!("{bad}:4:1: <StateVar> lacks the attribute vnamePrev")),
        "{}",
        stderr(&o)
    );
}

#[test]
fn simulate_listening_forever_in_tiger() {
    let v = json(&pomdp(&[
        "simulate",
        "gen:tiger",
        "--policy",
        "action:listen",
        "--episodes",
        "50",
        "--horizon",
        "10",
        "--seed",
        "3",
        "--json",
    ]));
    let expected = -(1.0 - 0.95f64.powi(10)) / 0.05;
    assert!((v["mean"].as_f64().unwrap() - expected).abs() < 1e-9);
    assert!(v["stderr"].as_f64().unwrap() < 1e-9);
    assert_eq!(v["ci95"].as_array().map(Vec::len), Some(2));
    assert_eq!(v["episodes"], 50);
}

#[test]
fn simulate_is_reproducible_and_checks_its_arguments() {
    let args = [
        "simulate",
        "gen:tiger",
        "--episodes",
        "300",
        "--horizon",
        "20",
        "--seed",
        "9",
        "--json",
    ];
    assert_eq!(json(&pomdp(&args))["mean"], json(&pomdp(&args))["mean"]);
    let o = pomdp(&["simulate", "gen:tiger", "--policy", "action:jump"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("unknown action `jump`"), "{}", stderr(&o));
    let o = pomdp(&["simulate", "gen:tiger", "--episodes", "1"]);
    assert!(!o.status.success());
    let dir = scratch("undiscounted");
    let f = write(
        &dir,
        "u.pomdp",
        "discount: 1\nvalues: reward\nstates: 2\nactions: 1\nobservations: 1\nT: * identity\nO: * uniform\n",
    );
    let o = pomdp(&["simulate", &f]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--horizon"), "{}", stderr(&o));
    assert!(pomdp(&["simulate", &f, "--horizon", "5"]).status.success());
}

#[test]
fn solve_tiger_writes_policies_that_evaluate_near_their_bound() {
    let dir = scratch("solve");
    for ext in ["policy", "alpha", "ron"] {
        let out = dir.join(format!("tiger.{ext}")).display().to_string();
        let v = json(&pomdp(&[
            "solve",
            "gen:tiger",
            "--solver",
            "pbvi",
            "--precision",
            "1e-5",
            "--out",
            &out,
            "--json",
        ]));
        let lower = v["lower_bound"].as_f64().unwrap();
        assert!((lower - 19.3714).abs() < 1e-3, "{ext}: {lower}");
        assert!(v["upper_bound"].as_f64().unwrap() >= 19.3714);
        assert_eq!(v["solver"], "pbvi");
        assert!(v["alpha_vectors"].as_u64().unwrap() >= 2);
        let e = json(&pomdp(&[
            "evaluate",
            "gen:tiger",
            &out,
            "--episodes",
            "3000",
            "--horizon",
            "150",
            "--seed",
            "4",
            "--json",
        ]));
        let (mean, stderr) = (e["mean"].as_f64().unwrap(), e["stderr"].as_f64().unwrap());
        assert_eq!(e["episodes"], 3000);
        // `.policy` and `.ron` keep the lower bound; `.alpha` has no room
        // to say what its vectors bound.
        if ext == "alpha" {
            assert_eq!(e["bound"], "unknown");
            assert!(e["lower_bound"].is_null() && e["upper_bound"].is_null(), "{e}");
        } else {
            assert_eq!(e["bound"], "lower", "{ext}");
            let own = e["lower_bound"].as_f64().unwrap();
            assert!((own - lower).abs() < 1e-6, "{ext}: {own} vs {lower}");
        }
        // Within a 99% interval of the bound, or above it.
        assert!(
            mean + 2.576 * stderr >= lower - 0.95f64.powi(150) * 200.0,
            "{ext}: {mean} ± {stderr} vs {lower}"
        );
    }
}

#[test]
fn evaluate_reports_a_qmdp_policy_as_an_upper_bound_never_a_lower_one() {
    let dir = scratch("qmdp-bound");
    let evaluate = |file: &str, extra: &[&str]| {
        let mut args = vec![
            "evaluate",
            "gen:tiger",
            file,
            "--episodes",
            "200",
            "--horizon",
            "60",
            "--json",
        ];
        args.extend_from_slice(extra);
        pomdp(&args)
    };
    for ext in ["policy", "alpha", "ron"] {
        let out = dir.join(format!("tiger-qmdp.{ext}")).display().to_string();
        let solved = json(&pomdp(&[
            "solve",
            "gen:tiger",
            "--solver",
            "qmdp",
            "--out",
            &out,
            "--json",
        ]));
        // Listening, then acting on the fully observed MDP: -1 + 0.95 * 200.
        assert!(
            (solved["upper_bound"].as_f64().unwrap() - 189.0).abs() < 1e-2,
            "{solved}"
        );
        let e = json(&evaluate(&out, &[]));
        assert!(e["lower_bound"].is_null(), "{ext}: {e}");
        assert!(e["mean"].as_f64().unwrap() < 100.0, "{ext}: {e}");
        if ext == "alpha" {
            // pomdp-solve's format has no room for the mark: no bound at all.
            assert_eq!(e["bound"], "unknown");
            assert!(e["upper_bound"].is_null(), "{e}");
            assert_eq!(e["policy"], "file");
        } else {
            assert_eq!(e["bound"], "upper", "{ext}");
            assert_eq!(e["policy"], "qmdp", "{ext}");
            assert!((e["upper_bound"].as_f64().unwrap() - 189.0).abs() < 1e-2, "{ext}: {e}");
        }
        // The caller may say what a file does not; never against the file.
        let told = evaluate(&out, &["--bound", "upper"]);
        assert!(
            (json(&told)["upper_bound"].as_f64().unwrap() - 189.0).abs() < 1e-2,
            "{ext}"
        );
        let wrong = evaluate(&out, &["--bound", "lower"]);
        if ext == "alpha" {
            assert_eq!(json(&wrong)["bound"], "lower");
        } else {
            assert!(!wrong.status.success(), "{ext}");
            assert!(
                stderr(&wrong).contains("marks its vectors' bound as `upper`, not `lower`"),
                "{ext}: {}",
                stderr(&wrong)
            );
        }
    }
    // The text report names the bound's side.
    let out = dir.join("tiger-qmdp.policy").display().to_string();
    let o = pomdp(&["evaluate", "gen:tiger", &out, "--episodes", "50", "--horizon", "20"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("upper bound 189.0"), "{}", stdout(&o));
    assert!(!stdout(&o).contains("lower bound"), "{}", stdout(&o));
    let o = pomdp(&["evaluate", "gen:tiger", &out, "--bound", "sideways"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("`sideways` is not lower, upper, none or unknown"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn solve_reports_missing_horizon_and_unknown_solver() {
    let dir = scratch("solve-bad");
    let f = write(
        &dir,
        "u.pomdp",
        "discount: 1\nvalues: reward\nstates: 2\nactions: 1\nobservations: 1\nT: * identity\nO: * uniform\nR: 0 : * : * : * 1\n",
    );
    let o = pomdp(&["solve", &f, "--solver", "qmdp"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--horizon"), "{}", stderr(&o));
    let v = json(&pomdp(&["solve", &f, "--solver", "qmdp", "--horizon", "4", "--json"]));
    // Four undiscounted steps of reward 1.
    assert_eq!(v["upper_bound"], 4.0);
    let o = pomdp(&["solve", "gen:tiger", "--solver", "magic"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("perseus"), "{}", stderr(&o));
    let o = pomdp(&["solve", "gen:tiger", "--out", &dir.join("p.txt").display().to_string()]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("unsupported policy extension"), "{}", stderr(&o));
    // A setting of another solver than the run's says which to choose; one
    // that solver lacks is its unknown key; the run's own may be named.
    let o = pomdp(&["solve", "gen:tiger", "--solver", "qmdp", "--set", "hsvi.max_depth=3"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o)
            .contains("`max_depth` is a setting of hsvi, but this run's solver is qmdp; choose it with --solver hsvi"),
        "{}",
        stderr(&o)
    );
    let o = pomdp(&["solve", "gen:tiger", "--solver", "qmdp", "--set", "hsvi.depth=3"]);
    assert!(
        stderr(&o).contains("unknown key `depth`") && stderr(&o).contains("max_depth"),
        "{}",
        stderr(&o)
    );
    let args = [
        "solve",
        "gen:tiger",
        "--solver",
        "hsvi",
        "--max-iterations",
        "3",
        "--json",
    ];
    let v = json(&pomdp(&[&args[..], &["--set", "hsvi.max_depth=1"]].concat()));
    // Depth 1: trials stop below b0, the one belief expanded.
    assert_eq!(v["metrics"]["expanded_nodes"], 1.0, "{v}");
}

#[test]
fn greedy_solve_has_null_bounds_and_evaluate_rejects_misfits() {
    let v = json(&pomdp(&["solve", "gen:tiger", "--solver", "greedy", "--json"]));
    assert!(v["lower_bound"].is_null() && v["upper_bound"].is_null());
    let dir = scratch("misfit");
    let p = write(&dir, "p.alpha", "0\n1.0 2.0 3.0\n");
    let o = pomdp(&["evaluate", "gen:tiger", &p]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("3 entries, the model has 2 states"),
        "{}",
        stderr(&o)
    );
    let p = write(&dir, "bad.alpha", "0\n1.0 oops\n");
    let o = pomdp(&["evaluate", "gen:tiger", &p]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("bad.alpha:2:5"), "{}", stderr(&o));
    // A fitting file without a model fingerprint is evaluated, with a
    // warning that only its sizes were checked.
    let p = write(&dir, "fits.alpha", "0\n1.0 2.0\n");
    let o = pomdp(&["evaluate", "gen:tiger", &p, "--episodes", "4", "--horizon", "3"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("fits.alpha:1:1: warning: the policy records no model fingerprint"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn grasp_observation_model_writes_csv_json_and_svg() {
    let dir = scratch("grasp");
    let csv = dir.join("om.csv").display().to_string();
    let svg = dir.join("om.svg").display().to_string();
    let v = json(&pomdp(&[
        "grasp",
        "observation-model",
        "--csv",
        &csv,
        "--plot",
        &svg,
        "--json",
    ]));
    assert_eq!(v["states"], 14);
    assert_eq!(v["observations"], 900);
    assert_eq!(v["per_state"].as_array().map(Vec::len), Some(14));
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("state,observation,theta1_deg,theta2_deg,p"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse::<f64>().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 14 * 900);
    // Each state's probabilities sum to one; cell 31 is (i = 1, j = 1),
    // centred at (-5 + 3, 15 + 3) degrees.
    for s in 1..=14 {
        let total: f64 = rows.iter().filter(|r| r[0] == s as f64).map(|r| r[4]).sum();
        assert!((total - 1.0).abs() < 1e-9, "state {s}: {total}");
    }
    let r = rows.iter().find(|r| r[1] == 31.0).unwrap();
    assert_eq!((r[2], r[3]), (-2.0, 18.0));
    assert!(std::fs::read_to_string(&svg).unwrap().starts_with("<svg"));
}

#[test]
fn grasp_distinguishability_and_bad_configs() {
    let v = json(&pomdp(&[
        "grasp",
        "distinguishability",
        "--suite",
        "joints+pads",
        "--json",
    ]));
    let table = v["table"].as_array().unwrap();
    assert_eq!(table.len(), 14);
    for row in table {
        let sum: f64 = row.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).sum();
        assert!((sum - 1.0).abs() < 1e-9);
    }
    let o = pomdp(&["grasp", "distinguishability", "--suite", "x-ray"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("joints+pads"), "{}", stderr(&o));
    let dir = scratch("grasp-bad");
    let text = pomdp_gripper::DEFAULT_CONFIG.replace("mu_min: 0.2", "mu_min: 1.5");
    let f = write(&dir, "bad.ron", &text);
    let o = pomdp(&["grasp", "observation-model", "--config", &f]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("mu_min 1.5 is above mu_max 1"), "{}", stderr(&o));
    let f = write(&dir, "broken.ron", "GripperParams(l1: 0.07,\n  l2: nope)");
    let o = pomdp(&["grasp", "observation-model", "--config", &f]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("broken.ron:2:"), "{}", stderr(&o));
    let png = dir.join("x.png");
    let o = pomdp(&["grasp", "distinguishability", "--plot", &png.display().to_string()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let pdf = dir.join("x.pdf").display().to_string();
    let o = pomdp(&["grasp", "observation-model", "--plot", &pdf]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains(".svg or .png"), "{}", stderr(&o));
}

/// The success rate of the named policy in a `grasp run --json` list.
fn success_of(policies: &[serde_json::Value], name: &str) -> f64 {
    row_of(policies, name)["success_rate"].as_f64().unwrap()
}

fn row_of<'a>(policies: &'a [serde_json::Value], name: &str) -> &'a serde_json::Value {
    policies
        .iter()
        .find(|p| p["name"] == name)
        .unwrap_or_else(|| panic!("no policy {name} in {policies:?}"))
}

/// The default grasp configuration with objects at most 20 mm off-centre,
/// a grid to match, three samples per row and `episodes` trial scenes.
fn small_grasp_config(episodes: usize) -> String {
    let mut text = pomdp_gripper::DEFAULT_CONFIG.to_string();
    for (from, to) in [
        ("offset_x: (-0.040, 0.040)", "offset_x: (-0.020, 0.020)".to_string()),
        ("x: (-0.060, 0.060)", "x: (-0.030, 0.030)".to_string()),
        (
            "min_samples: 20,\n        walk_length",
            "min_samples: 3,\n        walk_length".to_string(),
        ),
        ("episodes: 300", format!("episodes: {episodes}")),
    ] {
        assert!(text.contains(from), "the default configuration has no `{from}`");
        text = text.replace(from, &to);
    }
    text
}

#[test]
fn grasp_run_writes_every_output_and_agrees_with_the_library() {
    let dir = scratch("grasp-run");
    let config_file = write(&dir, "small.ron", &small_grasp_config(40));
    let out = dir.join("run");
    let o = pomdp(&[
        "grasp",
        "run",
        "--config",
        &config_file,
        "--solver",
        "qmdp,hsvi",
        "--time-limit",
        "1",
        "--out",
        &out.display().to_string(),
        "--json",
    ]);
    let v = json(&o);
    for file in [
        "config.ron",
        "estimate.ron",
        "run.ron",
        "grasp-position.pomdp",
        "qmdp.policy",
        "qmdp.ron",
        "hsvi.policy",
        "results.json",
        "report.md",
        "success.svg",
        "cells.svg",
        "replay-success.svg",
    ] {
        assert!(out.join(file).is_file(), "{file} missing; stderr: {}", stderr(&o));
    }
    let policies = v["policies"].as_array().unwrap();
    let names: Vec<&str> = policies.iter().map(|p| p["name"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        [
            "oracle",
            "tactile-search",
            "scripted-descent",
            "grasp-immediately",
            "qmdp",
            "hsvi"
        ]
    );
    for p in policies {
        let rate = p["success_rate"].as_f64().unwrap();
        let ci = p["ci95"].as_array().unwrap();
        let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
        assert!((0.0..=1.0).contains(&rate) && lo <= rate && rate <= hi, "{p}");
        assert!(p["mean_steps"].as_f64().unwrap() >= 1.0, "{p}");
        assert_eq!(p["episodes"], 40);
    }
    // Grasping at once never holds: every scene starts below the tips.
    assert_eq!(success_of(policies, "grasp-immediately"), 0.0);
    let hsvi = row_of(policies, "hsvi");
    assert!(hsvi["lower_bound"].as_f64().unwrap() <= hsvi["upper_bound"].as_f64().unwrap() + 1e-9);
    assert!(hsvi["model_return"].is_array(), "{hsvi}");
    // The written model reads back with the sizes of the report.
    let info = json(&pomdp(&[
        "info",
        &out.join("grasp-position.pomdp").display().to_string(),
        "--json",
    ]));
    assert_eq!(info["states"], v["states"]);
    assert_eq!(info["actions"], 7);
    assert_eq!(info["observations"], 72);
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        report.contains("| hsvi |") && report.contains("Markov check"),
        "{report}"
    );
    // The library, on the same configuration, gives the same rows for
    // everything that does not depend on a solver's wall clock.
    use pomdp_core::Check;
    use pomdp_gripper::pipeline::{NoProgress, PipelineOptions, prepare, run_suite};
    let config = pomdp_gripper::GripperParams::from_ron(&small_grasp_config(40), "small.ron")
        .unwrap()
        .check()
        .unwrap();
    let options = PipelineOptions {
        solvers: vec![pomdp_solvers::SolverSettings::new(pomdp_solvers::SolverKind::Qmdp)],
        ..PipelineOptions::from_config(&config).unwrap()
    }
    .check()
    .unwrap();
    let prepared = prepare(&config, &options, &NoProgress).unwrap();
    let run = run_suite(
        &prepared,
        pomdp_gripper::SensorSuite::JointAngles,
        &options,
        &NoProgress,
    )
    .unwrap();
    for row in &run.rows {
        let cli = row_of(policies, &row.trials.name);
        assert_eq!(cli["successes"], row.trials.successes, "{}", row.trials.name);
        assert_eq!(
            cli["mean_steps"].as_f64().unwrap(),
            row.trials.mean_steps,
            "{}",
            row.trials.name
        );
    }
    // A replay redraws a trial episode: a valid SVG whose title names the
    // policy and the episode, and whose outcome is the trial's.
    let qmdp_row = run.rows.iter().position(|r| r.trials.name == "qmdp").unwrap();
    for (policy, row) in [("qmdp", qmdp_row), ("tactile-search", 1)] {
        let figure = dir.join(format!("replay-{policy}.svg"));
        let o = pomdp(&[
            "grasp",
            "replay",
            "--run",
            &out.display().to_string(),
            "--policy",
            policy,
            "--episode",
            "0",
            "--out",
            &figure.display().to_string(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let held = run.episodes[row][0].success;
        assert!(
            stderr(&o).contains(if held { ": held in" } else { ": not held in" }),
            "{}",
            stderr(&o)
        );
        let svg = std::fs::read_to_string(&figure).unwrap();
        let tree = resvg::usvg::Tree::from_str(&svg, &resvg::usvg::Options::default());
        assert!(tree.is_ok(), "{policy}: not a valid SVG");
        assert!(svg.contains(&format!("{policy}, trial episode 0")), "{policy}");
    }
    let o = pomdp(&[
        "grasp",
        "replay",
        "--run",
        &out.display().to_string(),
        "--policy",
        "nope",
        "--episode",
        "0",
        "--out",
        &dir.join("x.svg").display().to_string(),
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("qmdp, hsvi"), "{}", stderr(&o));
}

#[test]
fn grasp_compare_sensors_runs_each_suite_on_the_same_scenes() {
    let dir = scratch("grasp-sensors");
    let config_file = write(&dir, "small.ron", &small_grasp_config(12));
    let out = dir.join("cmp");
    let v = json(&pomdp(&[
        "grasp",
        "compare-sensors",
        "--config",
        &config_file,
        "--solver",
        "qmdp",
        "--out",
        &out.display().to_string(),
        "--json",
    ]));
    let suites = v["suites"].as_array().unwrap();
    let names: Vec<&str> = suites.iter().map(|s| s["suite"].as_str().unwrap()).collect();
    assert_eq!(names, ["joints", "joints+pads", "pads"]);
    // Grasping at once and the oracle ignore the sensors: identical on
    // every suite.
    for rule in ["grasp-immediately", "oracle"] {
        let rates: Vec<f64> = suites
            .iter()
            .map(|s| success_of(s["policies"].as_array().unwrap(), rule))
            .collect();
        assert!(rates.iter().all(|&r| r == rates[0]), "{rule}: {rates:?}");
    }
    assert!(out.join("sensors.svg").is_file() && out.join("report.md").is_file());
    assert!(out.join("joints-pads").join("grasp-position.pomdp").is_file());
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        report.contains("| joints+pads | qmdp |") && report.contains("| pads | qmdp |"),
        "{report}"
    );
}

#[test]
fn grasp_run_rejects_bad_configurations_and_options_clearly() {
    let dir = scratch("grasp-run-bad");
    let out = dir.join("never").display().to_string();
    let cases = [
        ("size: (0.010, 0.030)", "size: (0.030, 0.010)", "`scenes.size`"),
        ("episodes: 300", "episodes: 0", "`trials.episodes`"),
        ("        seed: 2,\n    ),", "        seed: 1,\n    ),", "`trials.seed`"),
        ("discount: 0.95", "discount: 1.5", "`discount`"),
        ("x: (-0.060, 0.060)", "x: (-0.060, 0.061)", "`position.x`"),
        (
            "min_samples: 20,\n        walk_length",
            "min_samples: 0,\n        walk_length",
            "`exploration.min_samples`",
        ),
        (
            "refine_link2: 1",
            "refine_link2: 2",
            "refine_link2 and refine_link1 to 1",
        ),
    ];
    for (from, to, expected) in cases {
        assert!(pomdp_gripper::DEFAULT_CONFIG.contains(from), "{from}");
        let f = write(&dir, "bad.ron", &pomdp_gripper::DEFAULT_CONFIG.replace(from, to));
        let o = pomdp(&["grasp", "run", "--config", &f, "--out", &out]);
        assert!(!o.status.success(), "{to} was accepted");
        assert!(stderr(&o).contains(expected), "{to}: {}", stderr(&o));
    }
    for (args, expected) in [
        (&["--solver", "fib"][..], "gives a bound, not a policy"),
        (&["--model", "tiny"][..], "expected position or paper"),
        (
            &["--observations", "guessed"][..],
            "expected analytic, empirical or mixed",
        ),
        (&["--time-limit", "0"][..], "expected a number of seconds in (0, 86400]"),
        (&["--model", "paper", "--observations", "empirical"][..], "analytic"),
    ] {
        let mut all = vec!["grasp", "run", "--out", &out];
        all.extend_from_slice(args);
        let o = pomdp(&all);
        assert!(!o.status.success(), "{args:?} was accepted");
        assert!(stderr(&o).contains(expected), "{args:?}: {}", stderr(&o));
    }
    assert!(!dir.join("never").exists(), "a rejected run left a folder behind");
}

#[test]
fn generate_writes_models_that_read_back_with_their_sizes() {
    let dir = scratch("generate");
    for (args, sizes) in [
        (vec!["rocksample", "--n", "5", "--k", "5"], (801, 10, 2)),
        (vec!["tiger"], (2, 3, 2)),
        (vec!["tag"], (870, 5, 30)),
        (
            vec![
                "random",
                "--states",
                "30",
                "--actions",
                "4",
                "--observations",
                "6",
                "--seed",
                "9",
            ],
            (30, 4, 6),
        ),
    ] {
        for ext in ["pomdp", "ron"] {
            let out = dir.join(format!("{}.{ext}", args[0])).display().to_string();
            let mut full = vec!["generate"];
            full.extend(args.iter().copied());
            full.extend(["--out", &out]);
            let o = pomdp(&full);
            assert!(o.status.success(), "{full:?}: {}", stderr(&o));
            let v = json(&pomdp(&["info", &out, "--json"]));
            assert_eq!(
                (v["states"].as_u64(), v["actions"].as_u64(), v["observations"].as_u64()),
                (Some(sizes.0), Some(sizes.1), Some(sizes.2)),
                "{full:?}"
            );
        }
    }
    // Tiger's rewards are parameters.
    let f = dir.join("t.pomdp").display().to_string();
    let o = pomdp(&["generate", "tiger", "--tiger-reward", "-50", "--out", &f]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&f).unwrap();
    assert!(text.contains("-50"), "{text}");
    // gen: names build the same models without a file.
    let v = json(&pomdp(&["info", "gen:rocksample-4-4", "--json"]));
    assert_eq!(v["states"], 257);
    let o = pomdp(&["generate", "rocksample", "--n", "2", "--k", "9", "--out", "x.pomdp"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("`k`"), "{}", stderr(&o));
    let o = pomdp(&["generate", "tiger"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--out"), "{}", stderr(&o));
    // The sensor's half-efficiency distance changes the observation
    // probabilities only; a non-positive distance is refused by name.
    let (plain, sharp) = (dir.join("rs.pomdp"), dir.join("rs-sharp.pomdp"));
    for (file, extra) in [(&plain, vec![]), (&sharp, vec!["--half-efficiency", "20"])] {
        let mut args = vec!["generate", "rocksample", "--n", "3", "--k", "2"];
        args.extend(extra);
        let f = file.display().to_string();
        args.extend(["--out", &f]);
        let o = pomdp(&args);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let (a, b) = (
        std::fs::read_to_string(&plain).unwrap(),
        std::fs::read_to_string(&sharp).unwrap(),
    );
    assert_ne!(a, b);
    // Each differing line is a row under an `O:` header.
    let lines: Vec<&str> = a.lines().collect();
    for (i, (x, y)) in a.lines().zip(b.lines()).enumerate() {
        if x != y {
            assert!(i > 0 && lines[i - 1].starts_with("O:"), "line {i}: {x} / {y}");
        }
    }
    let o = pomdp(&[
        "generate",
        "rocksample",
        "--n",
        "3",
        "--k",
        "2",
        "--half-efficiency",
        "0",
        "--out",
        "y.pomdp",
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("half_efficiency_distance"), "{}", stderr(&o));
}

#[test]
fn bench_quick_completes_and_every_bound_pair_is_ordered() {
    let dir = scratch("bench");
    let out = dir.join("quick");
    let o = pomdp(&["bench", "--quick", "--out", &out.display().to_string()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some(
            "problem,solver,per_step,lower_bound,upper_bound,seconds,return_mean,return_ci_low,return_ci_high,alpha_vectors,peak_memory_mb"
        )
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    // Tiger and RockSample[4,4], all seven solvers.
    assert_eq!(rows.len(), 2 * 7, "{csv}");
    for r in &rows {
        assert_eq!(r.len(), 11, "{r:?}");
        assert_eq!(r[2], "", "an offline solver has no per-step budget: {r:?}");
        if let (Ok(lo), Ok(hi)) = (r[3].parse::<f64>(), r[4].parse::<f64>()) {
            assert!(lo <= hi + 1e-9, "{r:?}");
        }
        let (mean, low, high): (f64, f64, f64) = (r[6].parse().unwrap(), r[7].parse().unwrap(), r[8].parse().unwrap());
        assert!(low <= mean && mean <= high, "{r:?}");
    }
    assert!(out.join("results.md").is_file() && out.join("bounds.svg").is_file());
    let o = pomdp(&[
        "bench",
        "--quick",
        "--solvers",
        "magic",
        "--out",
        &out.display().to_string(),
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("unknown solver"), "{}", stderr(&o));
}

#[test]
fn bench_adds_online_rows_with_their_budget_and_return_interval() {
    let dir = scratch("bench-online");
    let out = dir.join("online");
    let out_arg = out.display().to_string();
    // A QMDP row and the online rows of `extra` on `problems`.
    let bench = |problems: &str, extra: &[&str]| {
        let mut args = vec![
            "bench",
            "--problems",
            problems,
            "--solvers",
            "qmdp",
            "--time-limit",
            "1",
            "--episodes",
            "20",
        ];
        args.extend_from_slice(extra);
        args.extend(["--out", out_arg.as_str()]);
        pomdp(&args)
    };
    let o = bench(
        "tiger",
        &[
            "--online",
            "pomcp,despot",
            "--simulations",
            "100",
            "--scenarios",
            "50",
            "--online-episodes",
            "5",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv.lines().skip(1).map(|l| l.split(',').collect()).collect();
    let solvers: Vec<&str> = rows.iter().map(|r| r[1]).collect();
    assert_eq!(solvers, ["qmdp", "pomcp", "despot"], "{csv}");
    for r in &rows[1..] {
        assert_eq!(r[2], "100 simulations", "{r:?}");
        assert_eq!((r[3], r[4], r[9]), ("", "", ""), "no bounds or vectors online: {r:?}");
        let (mean, low, high): (f64, f64, f64) = (r[6].parse().unwrap(), r[7].parse().unwrap(), r[8].parse().unwrap());
        // No planner beats Tiger's optimum, 19.3714 over an infinite
        // horizon (less over the benchmark's 90 steps).
        assert!(low <= mean && mean <= high && low <= 19.3714, "{r:?}");
    }
    let md = std::fs::read_to_string(out.join("results.md")).unwrap();
    assert!(md.contains("| tiger | despot | 100 simulations |"), "{md}");
    // With --knowledge, POMCP uses it where the problem has some and says
    // where it runs without.
    let o = bench(
        "tiger,rocksample-4-4",
        &[
            "--online",
            "pomcp",
            "--knowledge",
            "--simulations",
            "50",
            "--online-episodes",
            "2",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("tiger: Pomcp runs without domain knowledge"),
        "{}",
        stderr(&o)
    );
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let solvers: Vec<&str> = csv.lines().skip(1).map(|l| l.split(',').nth(1).unwrap()).collect();
    assert_eq!(solvers, ["qmdp", "pomcp", "qmdp", "pomcp+rocksample"], "{csv}");
}

#[test]
fn evaluate_online_plans_tiger_and_reports_its_planning_cost() {
    // Small budgets: the binary's own code is built unoptimised for tests.
    for (planner, sims) in [("pomcp", "200"), ("despot", "20")] {
        let args = [
            "evaluate",
            "gen:tiger",
            "--online",
            planner,
            "--simulations",
            sims,
            "--bounds",
            "mdp-blind",
            "--scenarios",
            "100",
            "--episodes",
            "10",
            "--horizon",
            "8",
            "--seed",
            "4",
            "--json",
        ];
        let out = pomdp(&args);
        assert!(out.status.success(), "{planner}: {}", stderr(&out));
        let v = json(&out);
        assert_eq!(v["planner"], planner);
        assert_eq!(v["decisions"].as_u64(), Some(80), "{v}");
        let per_decision = v["simulations_per_decision"].as_f64().unwrap();
        // DESPOT may stop early once its bounds meet; POMCP never does.
        assert!(
            per_decision <= sims.parse::<f64>().unwrap() && per_decision >= 1.0,
            "{v}"
        );
        // Listening first beats opening a door blindly (-45 a step).
        assert!(v["mean"].as_f64().unwrap() > -10.0, "{v}");
        // The same seed and budget give the same figures, on one thread too.
        assert_eq!(json(&pomdp(&args))["mean"], v["mean"]);
        let one_thread: Vec<&str> = args.iter().copied().chain(["--threads", "1"]).collect();
        assert_eq!(json(&pomdp(&one_thread))["mean"], v["mean"]);
    }
    let cpu = pomdp(&[
        "evaluate",
        "gen:tiger",
        "--online",
        "pomcp",
        "--clock",
        "cpu",
        "--per-step",
        "0.005",
        "--episodes",
        "2",
        "--horizon",
        "2",
        "--json",
    ]);
    assert!(cpu.status.success(), "{}", stderr(&cpu));
    let v = json(&cpu);
    assert_eq!(v["budget"]["clock"], "cpu", "{v}");
    assert!(v["seconds_per_decision"].as_f64().unwrap() >= 0.005, "{v}");
    let out = pomdp(&["evaluate", "gen:tiger", "--online", "pomcp", "--threads", "0"]);
    assert!(!out.status.success());
    assert!(stderr(&out).contains("--threads"), "{}", stderr(&out));
    // A policy file and --online are exclusive; a bad time is refused.
    let out = pomdp(&["evaluate", "gen:tiger", "--online", "pomcp", "--per-step", "inf"]);
    assert!(!out.status.success());
    assert!(stderr(&out).contains("per-step"), "{}", stderr(&out));
}

#[test]
fn evaluate_online_with_knowledge_needs_a_domain_that_has_some() {
    let run = |extra: &[&str]| {
        let mut args = vec![
            "evaluate",
            "--simulations",
            "50",
            "--episodes",
            "2",
            "--horizon",
            "3",
            "--json",
        ];
        args.extend_from_slice(extra);
        pomdp(&args)
    };
    assert_error(
        &run(&["gen:tiger", "--online", "pomcp", "--knowledge"]),
        "this model has no domain knowledge; gen:rocksample-* has",
    );
    assert_error(
        &run(&["gen:rocksample-4-4", "--online", "despot", "--knowledge"]),
        "--knowledge is POMCP's",
    );
    assert_error(
        &run(&[
            "gen:rocksample-4-4",
            "--online",
            "pomcp",
            "--knowledge",
            "--prior-value",
            "nan",
        ]),
        "`prior_value`: NaN is not finite",
    );
    // The prior's settings mean nothing without knowledge: a usage error.
    let out = run(&["gen:rocksample-4-4", "--online", "pomcp", "--prior-visits", "3"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("--knowledge"), "{}", stderr(&out));
    // With knowledge and a prior, a run plans its budget at every step.
    let out = run(&[
        "gen:rocksample-4-4",
        "--online",
        "pomcp",
        "--knowledge",
        "--prior-visits",
        "2",
        "--prior-value",
        "-1",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v = json(&out);
    assert_eq!(v["simulations_per_decision"].as_f64(), Some(50.0), "{v}");
}

/// An error of the work: status 1 and `expected` in the message.
fn assert_error(o: &Output, expected: &str) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains(expected), "expected `{expected}` in: {err}");
}

/// A usage error: status 2, clap's `invalid value` message for `flag`
/// with `expected`, and no panic.
fn assert_usage_error(args: &[&str], flag: &str, expected: &str) {
    let o = pomdp(args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert!(
        err.contains(&format!("for '{flag} ")) && err.contains(expected),
        "{args:?}: {err}"
    );
    assert!(!err.contains("panicked"), "{args:?}: {err}");
}

#[test]
fn every_seconds_flag_is_checked_when_the_command_line_is_parsed() {
    let dir = scratch("seconds");
    let out = dir.join("never");
    let out = out.display().to_string();
    let year = "expected a number of seconds in (0, 31536000]";
    let day = "expected a number of seconds in (0, 86400]";
    // What used to overflow an `Instant` or panic converting to a
    // `Duration`, and what was accepted though meaningless.
    // `--flag=VALUE`, so that `-1` reaches the flag's parser.
    for bad in ["1e19", "1e308", "inf", "NaN", "0", "-1"] {
        let (limit, per_step) = (format!("--time-limit={bad}"), format!("--per-step={bad}"));
        for (args, flag, expected) in [
            (vec!["solve", "gen:tiger", &limit], "--time-limit", year),
            (vec!["bench", "--quick", "--out", &out, &limit], "--time-limit", year),
            (
                vec!["evaluate", "gen:tiger", "--online", "pomcp", &per_step],
                "--per-step",
                day,
            ),
            (vec!["bench", "--quick", "--out", &out, &per_step], "--per-step", day),
            (vec!["grasp", "run", "--out", &out, &limit], "--time-limit", day),
            (
                vec!["grasp", "compare-sensors", "--out", &out, &limit],
                "--time-limit",
                day,
            ),
        ] {
            assert_usage_error(&args, flag, expected);
        }
    }
    assert!(!dir.join("never").exists(), "a rejected command left a folder behind");
}

#[test]
fn every_count_flag_has_a_documented_range_checked_before_any_work() {
    let huge = "18446744073709551615";
    let online = "evaluate gen:tiger --online pomcp";
    for (command, flag, value, range) in [
        ("grasp estimate", "--scenes", huge, "1..=50000"),
        ("grasp estimate", "--scenes", "1000000000000", "1..=50000"),
        ("grasp estimate", "--episode-length", "10001", "1..=10000"),
        ("grasp run", "--scenes", "50001", "1..=50000"),
        ("grasp run", "--episodes", "100001", "1..=100000"),
        ("simulate gen:tiger", "--episodes", huge, "2..=10000000"),
        ("simulate gen:tiger", "--horizon", "0", "1..=1000000"),
        ("solve gen:tiger", "--horizon", "1000001", "1..=1000000"),
        ("solve gen:tiger", "--max-iterations", "0", "1..=1000000000"),
        ("bench", "--online-episodes", "1", "2..=10000000"),
        ("bench", "--episodes", huge, "2..=10000000"),
        (online, "--particles", "100000000000", "1..=1000000"),
        (online, "--simulations", "0", "1..=1000000"),
        (online, "--rollout-depth", huge, "0..=1000000"),
        (
            "evaluate gen:tiger --online despot",
            "--scenarios",
            "100001",
            "1..=100000",
        ),
        ("info gen:tiger", "--threads", "100000", "1..=1024"),
        ("info gen:tiger", "--threads", "0", "1..=1024"),
    ] {
        let args: Vec<&str> = command.split(' ').chain([flag, value]).collect();
        assert_usage_error(&args, flag, &format!("is not in {range}"));
    }
    // A value past 2^64 is refused by the same parser.
    assert_usage_error(
        &["simulate", "gen:tiger", "--episodes", "18446744073709551616"],
        "--episodes",
        "too large",
    );
    // The help says the range.
    for (args, text) in [
        (vec!["simulate", "--help"], "Number of episodes, 2 to 10 000 000"),
        (vec!["grasp", "estimate", "--help"], "1 to 50 000"),
        (vec!["evaluate", "--help"], "1 to 1 000 000"),
        (vec!["info", "--help"], "1 to 1024"),
    ] {
        let o = pomdp(&args);
        assert!(
            o.status.success() && stdout(&o).contains(text),
            "{args:?}: {}",
            stdout(&o)
        );
    }
    // A configuration file may not ask for more than the flags may.
    let dir = scratch("counts");
    let text = pomdp_gripper::DEFAULT_CONFIG.replace("scenes: 2000", "scenes: 1000000000000");
    assert_ne!(text, pomdp_gripper::DEFAULT_CONFIG);
    let f = write(&dir, "huge.ron", &text);
    let o = pomdp(&["grasp", "estimate", "--config", &f]);
    assert_error(
        &o,
        "`estimation.scenes` is 1000000000000; this command takes 1 to 50000",
    );
    let o = pomdp(&["grasp", "estimate", "--scenes", "50000", "--episode-length", "10000"]);
    assert_error(&o, "at most 10000000 steps");
}

#[test]
fn generate_random_bounds_every_structure_before_building() {
    let dir = scratch("random-size");
    let out = dir.join("big.pomdp");
    let out_arg = out.display().to_string();
    let args = "generate random --states 10000000 --actions 1 --observations 5 --out";
    let o = pomdp(&args.split(' ').chain([out_arg.as_str()]).collect::<Vec<_>>());
    assert_error(
        &o,
        "invalid parameter `states`: 10000000 is more than the limit of 1000000",
    );
    assert!(!out.exists());
    let o = pomdp(&["info", "gen:random-1000000-30-1"]);
    assert_error(
        &o,
        "invalid parameter `actions`: states x actions = 1000000 x 30 rewards is more than the limit of 10000000",
    );
}

/// Runs `pomdp` with a model or configuration read from a named pipe, its
/// standard output a pipe whose reader is gone before the command can
/// print: every print then meets a closed pipe.
#[cfg(unix)]
fn run_with_closed_stdout(dir: &Path, fifo_name: &str, text: &str, args: &[&str]) -> Output {
    let fifo = dir.join(fifo_name);
    let _ = std::fs::remove_file(&fifo);
    let made = spawn(Command::new("mkfifo").arg(&fifo)).wait().expect("mkfifo runs");
    assert!(made.success());
    let fifo_arg = fifo.display().to_string();
    let args: Vec<&str> = args
        .iter()
        .map(|a| if *a == "FIFO" { fifo_arg.as_str() } else { a })
        .collect();
    // The reader goes away, before any other test can start a process
    // that would hold a copy of it; then the command gets its input and
    // can print.
    let guard = spawning();
    let mut child = Command::new(env!("CARGO_BIN_EXE_pomdp"))
        .args(&args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the pomdp binary runs");
    drop(child.stdout.take());
    drop(guard);
    std::fs::write(&fifo, text).expect("the command opens its input");
    child.wait_with_output().expect("the command ends")
}

#[cfg(unix)]
#[test]
fn a_closed_standard_output_ends_every_command_quietly() {
    use std::os::unix::process::ExitStatusExt;
    let dir = scratch("pipe");
    let tiger = pomdp_core::write_pomdp(&pomdp_classic::tiger::TigerParams::default().build().unwrap());
    for (name, text, args) in [
        ("m.pomdp", tiger.as_str(), vec!["info", "FIFO"]),
        ("m.pomdp", tiger.as_str(), vec!["info", "FIFO", "--json"]),
        (
            "m.pomdp",
            tiger.as_str(),
            vec!["simulate", "FIFO", "--episodes", "10", "--horizon", "5"],
        ),
        (
            "m.pomdp",
            tiger.as_str(),
            vec!["solve", "FIFO", "--solver", "qmdp", "--json"],
        ),
        (
            "c.ron",
            pomdp_gripper::DEFAULT_CONFIG,
            vec!["grasp", "observation-model", "--config", "FIFO"],
        ),
    ] {
        let o = run_with_closed_stdout(&dir, name, text, &args);
        // Ended by SIGPIPE, as `cat` is, with nothing on standard error
        // (no "failed printing to stdout" panic).
        assert_eq!(o.status.signal(), Some(13), "{args:?}: {:?} {}", o.status, stderr(&o));
        assert!(
            !stderr(&o).contains("panicked") && !stderr(&o).contains("Broken pipe"),
            "{args:?}: {}",
            stderr(&o)
        );
    }
}

/// Tiger written by `pomdp generate` as `dir/name`: the path, as an
/// argument, and the file's bytes.
fn generated_tiger(dir: &Path, name: &str) -> (PathBuf, String, Vec<u8>) {
    let path = dir.join(name);
    let arg = path.display().to_string();
    let o = pomdp(&["generate", "tiger", "--out", &arg]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(&path).unwrap();
    (path, arg, bytes)
}

#[test]
fn no_output_may_name_an_input_or_another_output() {
    let dir = scratch("overwrite");
    let (model, model_arg, model_text) = generated_tiger(&dir, "m.ron");
    let config = write(&dir, "c.ron", pomdp_gripper::DEFAULT_CONFIG);
    let same_model = dir.join(".").join("m.ron").display().to_string();
    let svg = dir.join("x.svg").display().to_string();
    let run = dir.join("run");
    std::fs::create_dir_all(&run).unwrap();
    let run_config = write(&run, "config.ron", pomdp_gripper::DEFAULT_CONFIG);
    let run_arg = run.display().to_string();
    for (args, expected) in [
        (vec!["solve", &model_arg, "--out", &model_arg], "refusing to write"),
        (vec!["solve", &model_arg, "--out", &same_model], "it is the input"),
        (vec!["convert", &model_arg, &same_model], "it is the input"),
        (
            vec!["grasp", "estimate", "--config", &config, "--out", &config],
            "it is the input",
        ),
        (
            vec!["grasp", "observation-model", "--config", &config, "--csv", &config],
            "it is the input",
        ),
        (
            vec!["grasp", "observation-model", "--csv", &svg, "--plot", &svg],
            "two outputs name",
        ),
        (
            vec!["grasp", "run", "--config", &run_config, "--out", &run_arg],
            "it is the input",
        ),
    ] {
        let o = pomdp(&args);
        assert_error(&o, expected);
    }
    assert_eq!(std::fs::read(&model).unwrap(), model_text, "the model was overwritten");
    assert_eq!(std::fs::read_to_string(&config).unwrap(), pomdp_gripper::DEFAULT_CONFIG);
    assert_eq!(
        std::fs::read_to_string(&run_config).unwrap(),
        pomdp_gripper::DEFAULT_CONFIG
    );
    assert!(!dir.join("x.svg").exists());
}

#[cfg(unix)]
#[test]
fn a_write_that_fails_keeps_the_old_file_whole() {
    let dir = scratch("full");
    let (out, out_arg, old) = generated_tiger(&dir, "m.pomdp");
    // A file-size limit of a few kB stands for a full disk: RockSample[4,4]
    // is larger (SIGXFSZ ignored, so that the write fails with EFBIG).
    let o = output(
        Command::new("sh")
            .arg("-c")
            .arg("ulimit -f 8; trap '' XFSZ; exec \"$0\" \"$@\"")
            .arg(env!("CARGO_BIN_EXE_pomdp"))
            .args(["generate", "rocksample", "--n", "4", "--k", "4", "--out", &out_arg]),
    );
    assert_error(&o, &format!("cannot write {out_arg}"));
    assert_eq!(std::fs::read(&out).unwrap(), old, "the old file was truncated");
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["m.pomdp"], "a temporary file was left behind");
}

/// A solve that runs for minutes unless something stops it: HSVI on
/// RockSample[7,8], with ten minutes.
const LONG_SOLVE: [&str; 6] = ["solve", "gen:rocksample-7-8", "--solver", "hsvi", "--time-limit", "600"];

#[test]
fn outputs_are_checked_before_any_work() {
    let dir = scratch("early");
    let file = write(&dir, "plain", "x");
    let missing = dir.join("no").join("such");
    let policy = missing.join("p.policy").display().to_string();
    let under_file = Path::new(&file).join("sub").display().to_string();
    let csv = missing.join("x.csv").display().to_string();
    let svg = missing.join("x.svg").display().to_string();
    let ron = missing.join("e.ron").display().to_string();
    let model = missing.join("m.pomdp").display().to_string();
    // Each would work for a long time first if its outputs were checked
    // only at the end.
    for (args, expected) in [
        (
            LONG_SOLVE.iter().copied().chain(["--out", &policy]).collect(),
            "does not exist",
        ),
        (
            vec!["bench", "--time-limit", "600", "--out", &under_file],
            "is not a folder",
        ),
        (vec!["grasp", "run", "--out", &under_file], "is not a folder"),
        (
            vec!["grasp", "compare-sensors", "--out", &under_file],
            "is not a folder",
        ),
        (
            vec!["grasp", "estimate", "--scenes", "50000", "--out", &ron],
            "does not exist",
        ),
        (vec!["grasp", "observation-model", "--csv", &csv], "does not exist"),
        (vec!["grasp", "distinguishability", "--plot", &svg], "does not exist"),
        (vec!["generate", "tag", "--out", &model], "does not exist"),
        (vec!["convert", "gen:tag", &model], "does not exist"),
        (
            vec!["solve", "gen:tiger", "--out", dir.to_str().unwrap()],
            "unsupported policy extension",
        ),
    ] {
        let o = pomdp(&args);
        assert_error(&o, expected);
        let err = stderr(&o);
        assert!(err.starts_with("error: "), "{args:?}: {err}");
        // Nothing ran: no progress table, no estimate.
        assert!(!err.contains("seconds") && stdout(&o).is_empty(), "{args:?}: {err}");
    }
    assert!(!missing.exists());
}

#[cfg(unix)]
#[test]
fn sigterm_stops_a_solve_and_keeps_its_best_policy() {
    use std::io::{BufRead, BufReader};
    let dir = scratch("sigterm");
    let out = dir.join("p.policy");
    let mut child = spawn(
        Command::new(env!("CARGO_BIN_EXE_pomdp"))
            .args(LONG_SOLVE)
            .args(["--json", "--out"])
            .arg(&out)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped()),
    );
    // The progress table's header comes once the handler is installed.
    let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
    let started = lines
        .by_ref()
        .map_while(Result::ok)
        .find(|l| l.trim_start().starts_with("seconds"));
    assert!(started.is_some(), "the solve never started");
    let killed = spawn(Command::new("kill").args(["-TERM", &child.id().to_string()]))
        .wait()
        .unwrap();
    assert!(killed.success());
    let rest: Vec<String> = lines.map_while(Result::ok).collect();
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{:?}: {}", o.status, rest.join("\n"));
    let v: serde_json::Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    assert_eq!(v["stop_reason"], "interrupted", "{v}");
    let policy = pomdp_solvers::read_policy(&out).expect("the policy reads back");
    let model = pomdp_classic::rocksample::RockSampleParams::new(7, 8).build().unwrap();
    policy.check_fits(&model).unwrap();
    assert!(!policy.alphas.is_empty());
}

#[test]
fn usage_errors_exit_2_and_file_errors_name_the_path_and_the_cause_once() {
    let o = pomdp(&["info", "gen:tiger", "--frobnicate"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(pomdp(&["info"]).status.code(), Some(2));
    let dir = scratch("messages");
    let absent = dir.join("absent");
    for (args, path) in [
        (
            vec!["info".to_string(), format!("{}.pomdp", absent.display())],
            "absent.pomdp",
        ),
        (
            vec![
                "evaluate".to_string(),
                "gen:tiger".into(),
                format!("{}.policy", absent.display()),
            ],
            "absent.policy",
        ),
        (
            vec![
                "grasp".to_string(),
                "estimate".into(),
                "--config".into(),
                format!("{}.ron", absent.display()),
            ],
            "absent.ron",
        ),
    ] {
        let o = output(Command::new(env!("CARGO_BIN_EXE_pomdp")).args(&args));
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert_eq!(err.matches(path).count(), 1, "{args:?}: {err}");
        assert_eq!(err.matches("(os error 2)").count(), 1, "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
    }
    // Text of the user's comes back escaped.
    let o = pomdp(&["simulate", "gen:tiger", "--policy", "x\ny"]);
    assert_error(&o, "unknown policy `x\\ny`");
    // So does a token in a usage error (exit 2): escaped and shortened.
    let long = "9".repeat(100_000);
    for (args, echo) in [
        (vec!["solve", "gen:tiger", "--time-limit", "1\u{b}2"], "'1\\u{b}2'"),
        (vec!["solve", "gen:tiger", "--bogus\n"], "'--bogus\\n'"),
        (vec!["solve", "gen:tiger", "--time-limit", long.as_str()], "..."),
    ] {
        let o = pomdp(&args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(echo), "{args:?}: {err}");
        assert!(err.len() < 1_000 && !err.contains('\u{b}'), "{args:?}: {err}");
        assert!(!err.contains("--bogus\n'"), "{args:?}: {err}");
    }
}

#[test]
fn pad_rates_are_checked_for_every_suite() {
    for suite in ["joints", "joints+pads", "pads"] {
        for (flag, value) in [
            ("--false-positive", "1.5"),
            ("--false-negative", "-0.1"),
            ("--false-positive", "NaN"),
        ] {
            assert_usage_error(
                &[
                    "grasp",
                    "distinguishability",
                    "--suite",
                    suite,
                    &format!("{flag}={value}"),
                ],
                flag,
                "expected a rate in [0, 1)",
            );
        }
    }
}

#[test]
fn memory_budget_flag_refuses_a_model_beyond_it_before_reading() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("wide.pomdp");
    std::fs::write(
        &model,
        "discount: 0.95\nvalues: reward\nstates: 100000\nactions: 2\nobservations: 2\nstart: uniform\nT: * identity\nO: * uniform\nR: * : * : * : * 1\n",
    )
    .unwrap();
    let path = model.to_str().unwrap();
    // The default budget (half the memory) reads it; 1 MiB refuses it,
    // naming the statement and the estimate.
    let o = pomdp(&["info", path]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = pomdp(&["--memory-budget", "1M", "info", path]);
    assert_error(&o, "wide.pomdp:3:9: the names of `states: 100000` would need about");
    assert!(
        stderr(&o).contains("more than the memory budget of 1.0 MiB"),
        "{}",
        stderr(&o)
    );
    let o = pomdp(&["--memory-budget", "1K", "info", path]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
fn a_generated_rocksample_larger_than_the_memory_budget_is_refused_before_it_is_built() {
    // RockSample[11,11] takes about 1 KB a state, 247 809 states: over
    // 100 MiB, within the default budget.
    let o = pomdp(&["--memory-budget", "100M", "info", "gen:rocksample-11-11"]);
    assert_error(&o, "gen:rocksample-11-11 would need about ");
    assert!(
        stderr(&o).contains("MiB to build, more than the memory budget of 100 MiB (--memory-budget)"),
        "{}",
        stderr(&o)
    );
    let o = pomdp(&["info", "gen:rocksample-11-11"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}
