//! Policies record the model they were computed for (its fingerprint:
//! sizes, names and numbers), `.policy` and `.ron` files keep it, and a
//! policy loaded for another model is refused, naming what differs.

use pomdp_classic::random::RandomParams;
use pomdp_classic::rocksample::RockSampleParams;
use pomdp_classic::tiger::TigerParams;
use pomdp_core::{ModelParts, ObservationMatrix, Pomdp, parse_pomdp, parse_ron, write_pomdp, write_ron};
use pomdp_solvers::fingerprint::{ModelDifference, ModelFingerprint};
use pomdp_solvers::policy_file::{parse_ron_policy, parse_sarsop_policy, write_ron_policy, write_sarsop_policy};
use pomdp_solvers::{AlphaVectorPolicy, Error, SolverKind, read_policy_for, write_policy};

use crate::common::run_default;

fn tiger() -> Pomdp {
    TigerParams::default().build().unwrap()
}

/// Tiger with the state names `left` and `right`: the same sizes and
/// numbers, other names.
fn renamed_tiger() -> Pomdp {
    let parts = ModelParts {
        states: vec!["left".into(), "right".into()],
        ..tiger().to_parts()
    };
    Pomdp::new(parts).unwrap()
}

/// Tiger with a third observation that never occurs: two states and three
/// actions as Tiger, so that Tiger's vectors fit it, but other sizes.
fn tiger_with_a_silent_observation() -> Pomdp {
    let mut parts = tiger().to_parts();
    parts.observations.push("silence".into());
    parts.observation_probs = parts
        .observation_probs
        .iter()
        .map(|b| ObservationMatrix::from_fn(2, 3, |s, o| if o < 2 { b.get(s, o) } else { 0.0 }))
        .collect();
    Pomdp::new(parts).unwrap()
}

/// The error of a result that should be one.
fn error_of<T: std::fmt::Debug>(result: Result<T, Error>) -> Error {
    result.expect_err("an error")
}

#[test]
fn the_fingerprint_is_the_documented_hash() {
    // Worked independently from the module documentation's byte layout
    // (FNV-1a 64 over little-endian bytes; computed outside Rust): names
    // `2, (2, s0), (2, s1), 1, (2, go), 1, (1, o)`; numbers 0.9, start
    // 0.25 0.75, rows `(1: s1 1.0)` twice, O column [1, 1], R 2.5 and -1.
    let text = "discount: 0.9\nvalues: reward\nstates: s0 s1\nactions: go\nobservations: o\nstart: 0.25 0.75\n\
        T: go : s0 : s1 1.0\nT: go : s1 : s1 1.0\nO: go : * : o 1.0\nR: go : s0 : * : * 2.5\nR: go : s1 : * : * -1\n";
    let model = parse_pomdp(text, "tiny.pomdp").unwrap().model;
    let f = ModelFingerprint::of(&model);
    assert_eq!((f.states, f.actions, f.observations), (2, 1, 1));
    assert_eq!(f.names, 0x399cb26d6d58b0de);
    assert_eq!(f.numbers, 0xc0aa0ab1c07b8f6c);
}

#[test]
fn fingerprints_survive_the_model_files() {
    let models = [
        tiger(),
        RockSampleParams::default().build().unwrap(),
        RandomParams {
            states: 30,
            actions: 3,
            observations: 4,
            ..RandomParams::default()
        }
        .build()
        .unwrap(),
    ];
    for model in models {
        let f = ModelFingerprint::of(&model);
        let via_pomdp = parse_pomdp(&write_pomdp(&model), "m.pomdp").unwrap().model;
        assert_eq!(ModelFingerprint::of(&via_pomdp), f, "{} states", model.num_states());
        let via_ron = parse_ron(&write_ron(&model).unwrap(), "m.ron").unwrap().model;
        assert_eq!(ModelFingerprint::of(&via_ron), f, "{} states", model.num_states());
    }
}

#[test]
fn every_solver_records_the_model_it_solved() {
    let model = tiger();
    let want = Some(ModelFingerprint::of(&model));
    for kind in SolverKind::ALL {
        assert_eq!(run_default(kind, &model, 5, None).policy.model, want, "{kind}");
    }
}

#[test]
fn a_policy_for_another_model_is_refused_naming_what_differs() {
    let model = tiger();
    let policy = run_default(SolverKind::Qmdp, &model, 100, None).policy;
    let dir = tempfile::tempdir().unwrap();
    let keen = TigerParams {
        listen_accuracy: 0.9,
        ..TigerParams::default()
    }
    .build()
    .unwrap();
    for ext in ["policy", "ron"] {
        let path = dir.path().join(format!("tiger.{ext}"));
        write_policy(&policy, &path).unwrap();
        let loaded = read_policy_for(&path, &model).unwrap();
        assert_eq!(loaded.policy, policy, "{ext}");
        assert!(loaded.warnings.is_empty(), "{ext}: {:?}", loaded.warnings);
        // Each of these fits Tiger's vectors (two entries, actions 0 to 2),
        // and was once accepted.
        for (other, differs, says) in [
            (&keen, ModelDifference::Numbers, "other numbers"),
            (&renamed_tiger(), ModelDifference::Names, "other names"),
            (
                &tiger_with_a_silent_observation(),
                ModelDifference::Sizes,
                "a model of 2 states, 3 actions and 2 observations, not this one of 2 states, 3 actions and 3 observations",
            ),
        ] {
            let e = error_of(read_policy_for(&path, other));
            assert!(
                matches!(&e, Error::OtherModel { differs: d, .. } if *d == differs),
                "{ext}: {e}"
            );
            assert!(e.to_string().contains(says), "{ext}: {e}");
            // The same through the check every caller makes.
            assert!(matches!(policy.check_fits(other), Err(Error::OtherModel { .. })));
        }
    }
}

#[test]
fn files_without_a_fingerprint_read_with_a_warning() {
    let model = tiger();
    let dir = tempfile::tempdir().unwrap();
    // SARSOP's own form, and a `.ron` policy written before fingerprints.
    let sarsop = "<?xml version=\"1.0\" encoding=\"ISO-8859-1\"?>\n\
        <Policy version=\"0.1\" type=\"value\" model=\"tiger.95.POMDP\">\n\
        <AlphaVector vectorLength=\"2\" numObsValue=\"1\" numVectors=\"1\">\n\
        <Vector action=\"0\" obsValue=\"0\">-20 -20 </Vector>\n\
        </AlphaVector> </Policy>\n";
    let old_ron = "(solver: \"blind\", bound: Lower, alphas: (num_states: 2, actions: [0], values: [-20.0, -20.0]))\n";
    for (name, text) in [
        ("sarsop.policy", sarsop),
        ("old.ron", old_ron),
        ("blind.alpha", "0\n-20 -20\n"),
    ] {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        let loaded = read_policy_for(&path, &model).unwrap();
        assert_eq!(loaded.policy.model, None, "{name}");
        assert_eq!(&*loaded.policy.alphas.vector(0), &[-20.0, -20.0], "{name}");
        assert_eq!(loaded.warnings.len(), 1, "{name}");
        let warning = loaded.warnings[0].to_string();
        assert!(
            warning.starts_with(&format!(
                "{}:1:1: warning: the policy records no model fingerprint",
                path.display()
            )),
            "{warning}"
        );
    }
}

#[test]
fn a_recorded_fingerprint_must_fit_the_vectors_and_be_whole() {
    let model = tiger();
    let policy = run_default(SolverKind::Blind, &model, 100, None).policy;
    let f = policy.model.unwrap();
    // `.policy`: five attributes of <Policy>, all or none.
    let text = write_sarsop_policy(&policy);
    assert!(
        text.contains(&format!(
            "modelStates=\"2\" modelActions=\"3\" modelObservations=\"2\" modelNames=\"{:016x}\" modelNumbers=\"{:016x}\"",
            f.names, f.numbers
        )),
        "{text}"
    );
    assert_eq!(parse_sarsop_policy(&text, "p.policy").unwrap(), policy);
    let policy_error = |text: String| match parse_sarsop_policy(&text, "p.policy") {
        Err(Error::PolicyFile { pos, message }) => (pos.line, message),
        other => panic!("{other:?}"),
    };
    let (line, message) = policy_error(text.replace(" modelActions=\"3\"", ""));
    assert_eq!(line, 2);
    assert!(message.starts_with("modelActions is missing"), "{message}");
    let (_, message) = policy_error(text.replace(&format!("{:016x}", f.names), "12345"));
    assert!(
        message.starts_with("modelNames: `12345` is not a hash of 16 hexadecimal digits"),
        "{message}"
    );
    let (line, message) = policy_error(text.replace("modelStates=\"2\"", "modelStates=\"3\""));
    assert_eq!(line, 2);
    assert_eq!(
        message,
        "the vectors have 2 entries, but the recorded model has 3 states"
    );
    let (_, message) = policy_error(text.replace("modelActions=\"3\"", "modelActions=\"2\""));
    assert_eq!(message, "vector 2 has action 2, but the recorded model has 2 actions");
    // `.ron`: the `model` field, checked the same way.
    let text = write_ron_policy(&policy).unwrap();
    assert!(text.contains(&format!("names: \"{:016x}\"", f.names)), "{text}");
    assert_eq!(parse_ron_policy(&text, "p.ron").unwrap(), policy);
    let ron_error = |text: String| match parse_ron_policy(&text, "p.ron") {
        Err(Error::PolicyFile { message, .. }) => message,
        other => panic!("{other:?}"),
    };
    let message = ron_error(text.replace(" states: 2,", " states: 3,"));
    assert_eq!(
        message,
        "the vectors have 2 entries, but the recorded model has 3 states"
    );
    let message = ron_error(text.replace(&format!("{:016x}", f.numbers), "not a hash"));
    assert!(
        message.contains("`not a hash` is not a hash of 16 hexadecimal digits"),
        "{message}"
    );
    let message = ron_error(text.replace(" states: 2,", " states: 2, seed: 1,"));
    assert!(message.contains("seed"), "{message}");
    // A policy made in code records no model until told.
    let bare = AlphaVectorPolicy::new("blind", policy.bound, policy.alphas.clone());
    assert!(!write_sarsop_policy(&bare).contains("modelStates"));
    assert!(!write_ron_policy(&bare).unwrap().contains("model"));
    assert_eq!(bare.for_model(&model), policy);
}
