//! Policy files keep what a policy's vectors bound and which solver made
//! them where their format has room (`.policy`, `.ron`), and a file that
//! does not say (`.alpha`, SARSOP's own `.policy`) never reads as a lower
//! bound (docs/solvers.md).

use pomdp_classic::tiger::TigerParams;
use pomdp_core::{Belief, Policy, Pomdp};
use pomdp_solvers::policy_file::parse_sarsop_policy;
use pomdp_solvers::{AlphaVectorPolicy, BoundKind, Error, SolverKind, read_policy, write_policy};
use tempfile::TempDir;

use crate::common::run_default;

fn tiger() -> Pomdp {
    TigerParams::default().build().unwrap()
}

/// QMDP on Tiger. In the fully observed MDP the agent always opens the
/// door away from the tiger, worth `10 / (1 - 0.95) = 200` in either state,
/// so listening is worth `-1 + 0.95 * 200 = 189` in both, opening the
/// wrong door `-100 + 190 = 90`. At the uniform belief listening is best:
/// the QMDP upper bound there is 189.
fn qmdp_tiger(model: &Pomdp) -> AlphaVectorPolicy {
    run_default(SolverKind::Qmdp, model, 10_000, None).policy
}

/// A fresh folder, removed with everything in it when dropped.
fn scratch() -> TempDir {
    tempfile::Builder::new()
        .prefix("pomdp-solvers-policy-files-")
        .tempdir()
        .unwrap()
}

#[test]
fn scratch_folders_are_removed_with_their_files() {
    let dir = scratch();
    let path = dir.path().to_path_buf();
    write_policy(&qmdp_tiger(&tiger()), path.join("p.ron")).unwrap();
    assert!(path.join("p.ron").is_file());
    drop(dir);
    assert!(!path.exists(), "{}", path.display());
}

#[test]
fn qmdp_on_tiger_is_an_upper_bound_of_189_at_the_uniform_belief() {
    let model = tiger();
    let p = qmdp_tiger(&model);
    assert_eq!((p.solver.as_str(), p.bound), ("qmdp", BoundKind::Upper));
    let b0 = model.start_belief();
    assert!((p.vector_value(&b0) - 189.0).abs() < 1e-2, "{}", p.vector_value(&b0));
    // Where the tiger is surely on the left, opening the right door: 200.
    let left = Belief::from_dense(&[1.0, 0.0]).unwrap();
    assert!((p.vector_value(&left) - 200.0).abs() < 1e-2);
    // An upper bound is not the policy's value.
    assert_eq!(p.value(&b0), None);
}

#[test]
fn sarsop_and_ron_files_keep_the_bound_kind_and_the_solver() {
    let model = tiger();
    let p = qmdp_tiger(&model);
    let dir = scratch();
    for ext in ["policy", "ron"] {
        let path = dir.path().join(format!("tiger-qmdp.{ext}"));
        write_policy(&p, &path).unwrap();
        let back = read_policy(&path).unwrap();
        assert_eq!(back.bound, BoundKind::Upper, "{ext}");
        assert_eq!(back.solver, "qmdp", "{ext}");
        assert_eq!(back.alphas, p.alphas, "{ext}");
        assert_eq!(back.value(&model.start_belief()), None, "{ext}");
        // What the file records is not overridden by a caller's guess.
        let e = back.assuming(BoundKind::Lower).unwrap_err();
        assert!(
            matches!(
                e,
                Error::BoundConflict {
                    recorded: BoundKind::Upper,
                    assumed: BoundKind::Lower
                }
            ),
            "{ext}: {e}"
        );
    }
    // A lower bound survives too, and is then the policy's value.
    let lower = AlphaVectorPolicy::new("pbvi", BoundKind::Lower, p.alphas.clone());
    let path = dir.path().join("lower.policy");
    write_policy(&lower, &path).unwrap();
    let back = read_policy(&path).unwrap();
    assert_eq!((back.solver.as_str(), back.bound), ("pbvi", BoundKind::Lower));
    let v = back.value(&model.start_belief()).unwrap();
    assert!((v - 189.0).abs() < 1e-2, "{v}");
}

#[test]
fn alpha_files_keep_the_vectors_and_read_as_an_unknown_bound() {
    let model = tiger();
    let p = qmdp_tiger(&model);
    let dir = scratch();
    let path = dir.path().join("tiger-qmdp.alpha");
    write_policy(&p, &path).unwrap();
    // pomdp-solve's reader takes numbers only: no comment, no mark.
    let text = std::fs::read_to_string(&path).unwrap();
    for word in text.split_whitespace() {
        assert!(word.parse::<f64>().is_ok(), "`{word}` in {text}");
    }
    let back = read_policy(&path).unwrap();
    assert_eq!(back.alphas, p.alphas);
    assert_eq!((back.solver.as_str(), back.bound), ("file", BoundKind::Unknown));
    let b0 = model.start_belief();
    assert_eq!(back.value(&b0), None);
    // The caller knows what it wrote.
    let known = back.assuming(BoundKind::Upper).unwrap();
    assert_eq!(known.bound, BoundKind::Upper);
    assert!((known.vector_value(&b0) - 189.0).abs() < 1e-2);
}

#[test]
fn a_sarsop_file_without_the_marks_does_not_read_as_a_lower_bound() {
    // The form SARSOP writes: no solver, no bound.
    let text = "<?xml version=\"1.0\" encoding=\"ISO-8859-1\"?>\n\
        <Policy version=\"0.1\" type=\"value\" model=\"tiger.95.POMDP\">\n\
        <AlphaVector vectorLength=\"2\" numObsValue=\"1\" numVectors=\"3\">\n\
        <Vector action=\"0\" obsValue=\"0\">189 189 </Vector>\n\
        <Vector action=\"1\" obsValue=\"0\">90 200 </Vector>\n\
        <Vector action=\"2\" obsValue=\"0\">200 90 </Vector>\n\
        </AlphaVector> </Policy>\n";
    let p = parse_sarsop_policy(text, "sarsop.policy").unwrap();
    assert_eq!((p.solver.as_str(), p.bound), ("file", BoundKind::Unknown));
    let b0 = tiger().start_belief();
    assert_eq!(p.value(&b0), None);
    assert_eq!(p.vector_value(&b0), 189.0);
    // Told that these are SARSOP's lower bounds, the policy reports one.
    assert_eq!(p.assuming(BoundKind::Lower).unwrap().value(&b0), Some(189.0));
}
