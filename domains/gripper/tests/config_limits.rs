//! The configuration's ranges: every numeric field out of its documented
//! range, every size derived from several fields past its bound, and every
//! misspelt field is an error that names the field, never a panic, a hang
//! or an allocation that the machine cannot make; and an estimate whose
//! scenes all fail is an error that says why.

use pomdp_gripper::config::{MAX_FINE_POINTS, MAX_GRID_CELLS};
use pomdp_gripper::estimation::estimate;
use pomdp_gripper::{Error, GripperConfig, GripperParams};

/// The default parameters with one change, checked.
fn with(change: impl FnOnce(&mut GripperParams)) -> pomdp_gripper::Result<GripperConfig> {
    let mut p = GripperParams::default_params();
    change(&mut p);
    p.check()
}

/// The field an error names: `field` for the gripper's own fields,
/// `section.field` for a section's, and its message.
fn named(r: pomdp_gripper::Result<GripperConfig>) -> (String, String) {
    match r {
        Err(Error::InvalidConfig(p)) => (p.name.to_string(), p.message),
        Err(Error::InvalidSection {
            section,
            field,
            message,
        }) => (format!("{section}.{field}"), message),
        Err(other) => panic!("expected an invalid-configuration error, got {other:?}"),
        Ok(_) => panic!("the configuration was accepted"),
    }
}

fn field_of(r: pomdp_gripper::Result<GripperConfig>) -> String {
    named(r).0
}

#[test]
fn cells_too_small_for_the_grid_are_refused_before_any_overflow() {
    // 1.4e-8 and 1.3e-8 degree cells: over 4e9 cells a side, whose product
    // overflows a 64-bit count; 0.06 degrees: a million cells, whose
    // observation model took a minute and 1.8 GB.
    for cell in [1.4e-8, 1.3e-8, 1e-300, f64::MIN_POSITIVE, 0.06] {
        let (field, message) = named(with(|p| p.grid.cell_deg = cell));
        assert_eq!(field, "grid", "{cell}");
        assert!(
            message.contains(&format!("more than the {MAX_GRID_CELLS}")),
            "{cell}: {message}"
        );
        assert!(message.len() < 200, "{message}");
    }
    // 0.5-degree cells (120 x 120) are allowed.
    let c = with(|p| p.grid.cell_deg = 0.5).unwrap();
    assert_eq!((c.n1, c.n2), (120, 120));
}

#[test]
fn the_observation_models_work_and_size_are_bounded() {
    // Noise of 30 degrees widens each axis of 1-degree cells by 150
    // degrees a side: 15 states at 2880 x 2880 fine points, though the
    // 60 x 60 cells are few.
    let (field, message) = named(with(|p| {
        p.sigma_deg = 30.0;
        p.grid.cell_deg = 1.0;
    }));
    assert_eq!(field, "grid");
    assert!(message.contains(&MAX_FINE_POINTS.to_string()), "{message}");
    assert!(message.contains("15 states at 2880 x 2880 fine points"), "{message}");
    // A deflection of kilometres (soft joints, a large Fmax) stretches the
    // fine grid past the bound too.
    let (field, message) = named(with(|p| {
        p.k1 = 1e-3;
        p.f_max = 100.0;
    }));
    assert_eq!(field, "grid");
    assert!(message.contains("deflection"), "{message}");
    // The refinement multiplies the states: 135 of them at 1-degree cells
    // is 135 x 560 x 560 fine points, 42 million, within the bound, and
    // 135 x 3600 x 32 = 15.6 million pad-and-joint probabilities.
    with(|p| {
        p.grid.cell_deg = 1.0;
        p.refine_link1 = 16;
        p.refine_link2 = 16;
    })
    .unwrap();
    // At 0.6-degree cells, 100 x 100 of them, 135 x 934 x 934 fine points
    // are not.
    let (field, _) = named(with(|p| {
        p.grid.cell_deg = 0.6;
        p.refine_link1 = 16;
        p.refine_link2 = 16;
    }));
    assert_eq!(field, "grid");
}

#[test]
fn weights_with_an_infinite_sum_are_an_error_not_a_panic() {
    let huge = [1e308, 1e308, 0.2, 6.0, 0.3, 0.3];
    let (field, message) = named(with(|p| p.estimation.free_weights = huge));
    assert_eq!(field, "estimation.free_weights");
    assert!(message.contains("[1e308, 1e308, 0.2, 6, 0.3, 0.3]"), "{message}");
    let (field, _) = named(with(|p| {
        p.estimation.contact_weights = [0.0, 0.0, 0.0, f64::NAN, 0.0, 0.0]
    }));
    assert_eq!(field, "estimation.contact_weights");
}

#[test]
fn polygon_sides_and_motion_steps_are_bounded() {
    for sides in [usize::MAX, 1_000_000, 65, 2, 0] {
        let (field, message) = named(with(|p| p.scenes.polygon_sides = vec![4, sides]));
        assert_eq!(field, "scenes.polygon_sides", "{sides}");
        assert!(message.contains(&format!("{sides} sides")), "{message}");
    }
    with(|p| p.scenes.polygon_sides = vec![3, 64]).unwrap();
    // A step of 1e300 m is refused, and echoed as 1e300.
    let (field, message) = named(with(|p| p.actions.step = 1e300));
    assert_eq!(field, "actions.step");
    assert_eq!(message, "1e300 is not in [0.0001, 0.1] m");
    // A position grid of 1e300 m is refused by its own range, shortly.
    let (field, message) = named(with(|p| p.position.x = (-1e300, 1e300)));
    assert_eq!(field, "position.x");
    assert!(message.starts_with("[-1e300, 1e300] is not a range"), "{message}");
}

#[test]
fn offsets_of_1e308_are_refused() {
    let (field, message) = named(with(|p| p.scenes.offset_x = (-1e308, 1e308)));
    assert_eq!(field, "scenes.offset_x");
    assert!(message.starts_with("[-1e308, 1e308] is not a valid range"), "{message}");
}

#[test]
fn corner_radii_must_fit_the_smallest_polygon() {
    // Triangles of 4 mm circumdiameter have an inradius of 1 mm: a corner
    // radius of 1.5 mm does not fit (every such triangle would fail to be
    // built), though it is below half the smallest size.
    let (field, message) = named(with(|p| {
        p.scenes.size = (0.004, 0.010);
        p.scenes.polygon_sides = vec![3, 6];
        p.scenes.corner_radius = 0.0015;
    }));
    assert_eq!(field, "scenes.corner_radius");
    assert!(
        message.contains("inradius of the smallest 3-sided polygon"),
        "{message}"
    );
    // Hexagons alone have an inradius of 2 mm cos(30 deg) = 1.73 mm.
    with(|p| {
        p.scenes.size = (0.004, 0.010);
        p.scenes.polygon_sides = vec![6];
        p.scenes.corner_radius = 0.0015;
    })
    .unwrap();
}

/// Every numeric field just outside its documented range, and its named
/// error. The ranges are those of the fields' docs and of
/// `docs/file-formats.md`, "Gripper configurations".
#[test]
fn every_numeric_field_outside_its_range_is_an_error_naming_it() {
    type Change = fn(&mut GripperParams);
    let cases: Vec<(Change, &str)> = vec![
        (|p| p.l1 = 1.01, "l1"),
        (|p| p.l1 = 9e-4, "l1"),
        (|p| p.l2 = f64::INFINITY, "l2"),
        (|p| p.phi1_deg = 181.0, "phi1_deg"),
        (|p| p.phi2_deg = 180.0, "phi2_deg"),
        (|p| p.k1 = 2e6, "k1"),
        (|p| p.k2 = 1e-4, "k2"),
        (|p| p.mu_min = -0.1, "mu_min"),
        (|p| p.mu_max = 10.5, "mu_max"),
        (|p| p.f_max = 101.0, "f_max"),
        (|p| p.f_max = 1e-4, "f_max"),
        (|p| p.r_min = Some(1.5), "r_min"),
        (|p| p.sigma_deg = 31.0, "sigma_deg"),
        (|p| p.grid.theta1_min_deg = -181.0, "grid.theta1"),
        (|p| p.grid.theta2_max_deg = 1e300, "grid.theta2"),
        (|p| p.grid.cell_deg = 361.0, "grid.cell_deg"),
        (|p| p.eta = -0.1, "eta"),
        (|p| p.palm_width = 2.5, "palm_width"),
        (|p| p.refine_link1 = 17, "refine_link1"),
        (|p| p.discount = 1.0, "discount"),
        (|p| p.scenes.circle_probability = 7.0, "scenes.circle_probability"),
        (|p| p.scenes.size = (0.01, 1.5), "scenes.size"),
        (|p| p.scenes.offset_x = (-1.5, 0.0), "scenes.offset_x"),
        (|p| p.scenes.gap_below_tips = (0.0, 0.01), "scenes.gap_below_tips"),
        (|p| p.scenes.corner_radius = -1e-3, "scenes.corner_radius"),
        (|p| p.actions.step = 5e-5, "actions.step"),
        (|p| p.actions.max_trace = 0.6, "actions.max_trace"),
        (|p| p.actions.min_trace = 0.0, "actions.min_trace"),
        (|p| p.actions.rest_tolerance_deg = 200.0, "actions.rest_tolerance_deg"),
        (|p| p.actions.motion_reward = -2e6, "actions.motion_reward"),
        (|p| p.actions.force_stop_reward = f64::NAN, "actions.force_stop_reward"),
        (
            |p| p.actions.grasp_success_reward = 1e300,
            "actions.grasp_success_reward",
        ),
        (
            |p| p.actions.grasp_failure_reward = f64::NEG_INFINITY,
            "actions.grasp_failure_reward",
        ),
        (|p| p.estimation.scenes = 1_000_001, "estimation.scenes"),
        (|p| p.estimation.episode_length = 1001, "estimation.episode_length"),
        (|p| p.estimation.approach_steps = 1001, "estimation.approach_steps"),
        (
            |p| p.estimation.grasp_probability_free = 1.5,
            "estimation.grasp_probability_free",
        ),
        (
            |p| p.estimation.grasp_probability_contact = -0.5,
            "estimation.grasp_probability_contact",
        ),
        (|p| p.estimation.free_weights = [0.0; 6], "estimation.free_weights"),
        (|p| p.estimation.contact_weights[0] = 2e6, "estimation.contact_weights"),
        (|p| p.estimation.alpha = 0.0, "estimation.alpha"),
        (|p| p.estimation.alpha = 1001.0, "estimation.alpha"),
        (|p| p.estimation.min_samples = 1_000_000_001, "estimation.min_samples"),
        (|p| p.exploration.min_samples = 100_001, "exploration.min_samples"),
        (|p| p.exploration.walk_length = 1001, "exploration.walk_length"),
        (|p| p.exploration.max_rounds = 0, "exploration.max_rounds"),
        (|p| p.exploration.give_up_after = 1001, "exploration.give_up_after"),
        (|p| p.exploration.max_approach = 0, "exploration.max_approach"),
        (|p| p.position.y = (0.0, 1.5), "position.y"),
        (|p| p.position.size_bounds = vec![0.02, 1.5], "position.size_bounds"),
        (|p| p.trials.episodes = 1_000_001, "trials.episodes"),
        (|p| p.trials.max_steps = 10_001, "trials.max_steps"),
        (|p| p.solve.time_limit = 1e6, "solve.time_limit"),
        (|p| p.pads.false_positive = 1.0, "pads.false_positive"),
        (|p| p.pads.false_negative = f64::NAN, "pads.false_negative"),
    ];
    for (change, expected) in cases {
        assert_eq!(field_of(with(change)), expected);
    }
}

#[test]
fn sizes_that_fields_multiply_are_bounded_without_overflow() {
    // 1 000 000 scenes of 1000 actions: 1e9 simulated actions.
    let (field, message) = named(with(|p| {
        p.estimation.scenes = 1_000_000;
        p.estimation.episode_length = 1000;
    }));
    assert_eq!(field, "estimation.scenes");
    assert!(message.contains("more than 10000000 simulated actions"), "{message}");
    with(|p| {
        p.estimation.scenes = 500_000;
        p.estimation.episode_length = 20;
    })
    .unwrap();
    let (field, _) = named(with(|p| {
        p.trials.episodes = 1_000_000;
        p.trials.max_steps = 11;
    }));
    assert_eq!(field, "trials.episodes");
    // 504 cells x 100 000 samples x 1001 visits overflows nothing and is
    // refused; 504 x 990 x 2 = 997 920 visits is allowed.
    let (field, message) = named(with(|p| {
        p.exploration.min_samples = 100_000;
        p.exploration.walk_length = 1000;
    }));
    assert_eq!(field, "exploration.min_samples");
    assert!(message.contains("504 cells"), "{message}");
    with(|p| p.exploration.min_samples = 990).unwrap();
    assert_eq!(
        field_of(with(|p| p.exploration.min_samples = 993)),
        "exploration.min_samples"
    );
}

#[test]
fn solver_names_are_echoed_with_control_characters_escaped() {
    let (field, message) = named(with(|p| p.solve.solvers = vec!["hs\u{7}vi\n".into()]));
    assert_eq!(field, "solve.solvers");
    assert!(message.contains(r"hs\u{7}vi\n"), "{message}");
    assert!(!message.chars().any(char::is_control), "{message:?}");
}

#[test]
fn a_misspelt_field_is_an_error_naming_it() {
    let text = pomdp_gripper::DEFAULT_CONFIG.replace("circle_probability: 0.5", "circle_probabilty: 7.0");
    let e = GripperParams::from_ron(&text, "typo.ron").unwrap_err();
    match &e {
        Error::Parse { pos, message } => {
            let line = text.lines().position(|l| l.contains("circle_probabilty")).unwrap() + 1;
            assert_eq!((pos.file.as_str(), pos.line), ("typo.ron", line));
            assert!(message.contains("circle_probabilty"), "{message}");
        }
        other => panic!("expected a parse error, got {other:?}"),
    }
    // A long misspelt name is quoted cut short.
    let long = "x".repeat(5000);
    let text = pomdp_gripper::DEFAULT_CONFIG.replace("circle_probability: 0.5", &format!("{long}: 0.5"));
    let e = GripperParams::from_ron(&text, "typo.ron").unwrap_err();
    let shown = e.to_string();
    assert!(
        shown.contains(&format!("`{}...` (5000 characters)", "x".repeat(40))),
        "{shown}"
    );
    assert!(shown.len() < 400, "{} characters", shown.len());
    // The same at the top level, in the grid and in every section.
    for (from, to) in [
        ("    l2: 0.050,", "    l2: 0.050,\n    l3: 0.1,"),
        ("cell_deg: 2.0", "cell_degs: 2.0"),
        ("step: 0.005", "stepp: 0.005"),
        ("scenes: 2000", "scenes: 2000, scene: 3"),
        ("episodes: 300", "episode: 300"),
        ("size_bounds: []", "size_bound: []"),
        ("time_limit: 30.0", "timelimit: 30.0"),
        ("walk_length: 1", "walk_lenght: 1"),
        ("false_positive: 0.05", "false_positives: 0.05"),
    ] {
        assert!(pomdp_gripper::DEFAULT_CONFIG.contains(from), "{from}");
        let text = pomdp_gripper::DEFAULT_CONFIG.replacen(from, to, 1);
        let wrong = to
            .split([',', '\n'])
            .map(str::trim)
            .find(|part| !from.contains(part))
            .and_then(|part| part.split(':').next())
            .unwrap();
        let e = GripperParams::from_ron(&text, "typo.ron").unwrap_err();
        assert!(
            matches!(&e, Error::Parse { message, .. } if message.contains(wrong)),
            "{to}: {e}"
        );
    }
}

#[test]
fn the_estimate_checks_its_parameters_and_an_estimate_whose_scenes_all_fail_is_an_error() {
    // The estimate checks what it is given, as its parameters need not come
    // from a checked configuration: weights with an infinite sum panicked
    // in the sampler, and offsets of 1e308 failed every scene.
    let c = GripperConfig::default_config().unwrap();
    let p = &c.params;
    let small = pomdp_gripper::estimation::EstimationParams {
        scenes: 4,
        ..p.estimation.clone()
    };
    let mut params = small.clone();
    params.free_weights = [1e308, 1e308, 0.2, 6.0, 0.3, 0.3];
    let e = estimate(&c, &p.scenes, &p.actions, &params, &|_| {}).unwrap_err();
    assert!(
        matches!(
            &e,
            Error::InvalidSection {
                section: "estimation",
                field: "free_weights",
                ..
            }
        ),
        "{e:?}"
    );
    let mut scenes = p.scenes.clone();
    scenes.offset_x = (-1e308, 1e308);
    let e = estimate(&c, &scenes, &p.actions, &small, &|_| {}).unwrap_err();
    assert!(
        matches!(
            &e,
            Error::InvalidSection {
                section: "scenes",
                field: "offset_x",
                ..
            }
        ),
        "{e:?}"
    );
    // A valid configuration in which no scene can be drawn: fingers that
    // point up (J1 at 135 degrees), and objects half a metre across whose
    // top lies just below the raised tips, so that the palm is inside
    // every one of them.
    let c = with(|p| {
        p.phi1_deg = 135.0;
        p.grid.theta1_min_deg = 105.0;
        p.grid.theta1_max_deg = 165.0;
        p.scenes.size = (0.5, 0.6);
        p.scenes.circle_probability = 1.0;
    })
    .unwrap();
    let p = &c.params;
    let e = estimate(&c, &p.scenes, &p.actions, &small, &|_| {}).unwrap_err();
    match &e {
        Error::FailedEstimate {
            what,
            failed,
            attempted,
            reason,
        } => {
            assert_eq!((*what, *failed, *attempted), ("scenes", 4, 4));
            assert!(
                reason.starts_with("scene 0: simulation failed: no scene without initial contact"),
                "{reason}"
            );
        }
        other => panic!("expected a failed estimate, got {other:?}"),
    }
    assert!(e.to_string().contains("4 of 4 scenes failed"), "{e}");
}
