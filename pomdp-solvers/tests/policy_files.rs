//! Policy files keep what a policy's vectors bound and which solver made
//! them where their format has room (`.policy`, `.ron`), and a file that
//! does not say (`.alpha`, SARSOP's own `.policy`) never reads as a lower
//! bound (docs/solvers.md).

use pomdp_classic::tiger::TigerParams;
use pomdp_core::{Belief, Policy, Pomdp, SourcePos};
use pomdp_solvers::policy_file::{
    parse_alpha, parse_ron_policy, parse_sarsop_policy, write_alpha, write_ron_policy, write_sarsop_policy,
};
use pomdp_solvers::{AlphaSet, AlphaVectorPolicy, BoundKind, Error, SolverKind, read_policy, write_policy};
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
fn no_writer_and_reader_pair_turns_a_bound_into_a_lower_one() {
    let model = tiger();
    let b0 = model.start_belief();
    let qmdp = qmdp_tiger(&model);
    let dir = scratch();
    for kind in BoundKind::ALL {
        let p = AlphaVectorPolicy {
            bound: kind,
            ..qmdp.clone()
        };
        for ext in ["alpha", "policy", "ron"] {
            let path = dir.path().join(format!("{kind}.{ext}"));
            write_policy(&p, &path).unwrap();
            let back = read_policy(&path).unwrap();
            // `.alpha` has no room for the kind: it reads as unknown, never
            // as the lower bound an upper one was once taken for.
            let want = if ext == "alpha" { BoundKind::Unknown } else { kind };
            assert_eq!(back.bound, want, "{kind} as .{ext}");
            assert_eq!(back.alphas, p.alphas, "{kind} as .{ext}");
            // Only a recorded lower bound is reported as the policy's value
            // (QMDP's 189 at b0 is far above what the policy earns).
            let value = back.value(&b0);
            if back.bound == BoundKind::Lower {
                assert!((value.unwrap() - 189.0).abs() < 1e-2, "{kind} as .{ext}");
            } else {
                assert_eq!(value, None, "{kind} as .{ext}");
            }
        }
    }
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

/// A small policy whose entries change value when cut short (`24.5` reads
/// as `24.` and `24` too): three vectors over three states.
fn small_policy() -> AlphaVectorPolicy {
    let alphas = AlphaSet::from_vectors(
        3,
        [
            (0, vec![24.5, -1.25e-7, 300.0]),
            (2, vec![-81.5975, 3.01448, 19.3714]),
            (1, vec![0.5, 12.0, -7.75]),
        ],
    )
    .unwrap();
    AlphaVectorPolicy::new("pbvi", BoundKind::Lower, alphas)
}

/// The message of a policy-file error, or a panic naming what came instead.
fn file_error(result: Result<AlphaVectorPolicy, Error>) -> (SourcePos, String) {
    match result {
        Err(Error::PolicyFile { pos, message }) => (pos, message),
        other => panic!("expected a policy-file error, got {other:?}"),
    }
}

#[test]
fn a_ron_policy_is_checked_against_its_declared_shape() {
    // Three actions of two states need six values, not two: once a panic
    // when the vectors were read.
    let text = "(solver: \"qmdp\", bound: Upper, alphas: (num_states: 2, actions: [0, 1, 2], values: [1.0, 2.0]))";
    let (pos, message) = file_error(parse_ron_policy(text, "short.ron"));
    assert_eq!((pos.file.as_str(), pos.line), ("short.ron", 1));
    assert!(
        message.contains("values has 2 entries") && message.contains("need 6"),
        "{message}"
    );
    // Surplus values are refused as well, not ignored.
    let text = "(solver: \"qmdp\", bound: Upper, alphas: (num_states: 2, actions: [0], values: [1.0, 2.0, 3.0]))";
    let (_, message) = file_error(parse_ron_policy(text, "long.ron"));
    assert!(
        message.contains("values has 3 entries") && message.contains("need 2"),
        "{message}"
    );
    // NaN and infinities are not values.
    for bad in ["NaN", "inf", "-inf"] {
        let text =
            format!("(solver: \"qmdp\", bound: Upper, alphas: (num_states: 2, actions: [0], values: [{bad}, 1.0]))");
        let (_, message) = file_error(parse_ron_policy(&text, "nan.ron"));
        assert!(
            message.contains("entry 0 of vector 0") && message.contains("not a finite number"),
            "{bad}: {message}"
        );
    }
    // Fields the format does not have, at either level.
    let text = "(solver: \"qmdp\", bound: Upper, alphas: (num_states: 1, actions: [0], values: [1.0]), extra: 1)";
    let (_, message) = file_error(parse_ron_policy(text, "extra.ron"));
    assert!(message.contains("extra"), "{message}");
    let text = "(solver: \"qmdp\", bound: Upper, alphas: (num_states: 1, actions: [0], values: [1.0], bounds: [2.0]))";
    let (_, message) = file_error(parse_ron_policy(text, "extra.ron"));
    assert!(message.contains("bounds"), "{message}");
    // A policy with no vector to act on.
    let text = "(solver: \"qmdp\", bound: Upper, alphas: (num_states: 2, actions: [], values: []))";
    let (_, message) = file_error(parse_ron_policy(text, "empty.ron"));
    assert!(message.contains("no vectors"), "{message}");
}

#[test]
fn a_sarsop_policy_is_checked_against_its_declared_shape() {
    let policy = |header: &str, vectors: &str| {
        format!(
            "<?xml version=\"1.0\"?>\n<Policy version=\"0.1\" type=\"value\">\n<AlphaVector {header}>\n{vectors}</AlphaVector></Policy>\n"
        )
    };
    let two = "<Vector action=\"0\" obsValue=\"0\">1 2</Vector>\n<Vector action=\"1\" obsValue=\"0\">3 4</Vector>\n";
    let read = |text: String| file_error(parse_sarsop_policy(&text, "p.policy"));
    let good = parse_sarsop_policy(
        &policy("vectorLength=\"2\" numObsValue=\"1\" numVectors=\"2\"", two),
        "p.policy",
    )
    .unwrap();
    assert_eq!(&*good.alphas.vector(1), &[3.0, 4.0]);
    // The count of vectors, at the <AlphaVector> that declares it.
    let (pos, message) = read(policy("vectorLength=\"2\" numVectors=\"3\"", two));
    assert_eq!((pos.line, pos.column), (3, 1));
    assert_eq!(message, "numVectors says 3, the <AlphaVector> holds 2");
    // Declared sizes that are not counts, or not a flat model's.
    for (header, want) in [
        ("vectorLength=\"x\"", "vectorLength=\"x\" is not a non-negative integer"),
        (
            "vectorLength=\"2\" numVectors=\"-2\"",
            "numVectors=\"-2\" is not a non-negative integer",
        ),
        (
            "vectorLength=\"0\"",
            "vectorLength=\"0\": a vector has at least one entry",
        ),
        ("numVectors=\"2\"", "<AlphaVector> needs vectorLength"),
        ("vectorLength=\"2\" numObsValue=\"2\"", "numObsValue=\"2\""),
    ] {
        let (pos, message) = read(policy(header, two));
        assert_eq!(pos.line, 3, "{header}");
        assert!(message.starts_with(want), "{header}: {message}");
    }
    let (pos, message) = read(policy(
        "vectorLength=\"2\"",
        "<Vector action=\"0\" obsValue=\"1\">1 2</Vector>\n",
    ));
    assert_eq!(pos.line, 4);
    assert!(message.starts_with("obsValue=\"1\""), "{message}");
    // A vector's entries against vectorLength, at the vector; a bad number
    // at the number.
    let (pos, message) = read(policy("vectorLength=\"3\"", two));
    assert_eq!(
        (pos.line, message.as_str()),
        (4, "vector has 2 entries, vectorLength says 3")
    );
    let (pos, message) = read(policy("vectorLength=\"2\"", "<Vector action=\"0\">1 NaN</Vector>\n"));
    assert_eq!((pos.line, pos.column), (4, 22));
    assert_eq!(message, "`NaN` is not a finite number");
    // An attribute written twice is malformed.
    let (pos, message) = read(policy("vectorLength=\"2\" vectorLength=\"3\"", two));
    assert_eq!(pos.line, 3);
    assert!(message.starts_with("malformed attribute"), "{message}");
    // No vector at all.
    let (_, message) = read(policy("vectorLength=\"2\" numVectors=\"0\"", ""));
    assert_eq!(message, "the <AlphaVector> holds no vector");
}

#[test]
fn a_sarsop_element_out_of_place_is_an_error_at_its_line() {
    let wrap = |body: &str| {
        format!(
            "<?xml version=\"1.0\"?>\n<Policy>\n<AlphaVector vectorLength=\"2\">\n{body}\n</AlphaVector>\n</Policy>\n"
        )
    };
    let read = |text: String| file_error(parse_sarsop_policy(&text, "p.policy"));
    // A vector inside another once dropped the outer one without a word.
    let (pos, message) = read(wrap(
        "<Vector action=\"1\">1\n<Vector action=\"0\">5 5</Vector> 2</Vector>",
    ));
    assert_eq!((pos.line, pos.column), (5, 1));
    assert_eq!(
        message,
        "<Vector> inside <Vector> (opened on line 4): it belongs directly in <AlphaVector>"
    );
    let (pos, message) = read(wrap(
        "<Vector action=\"1\">1 <SparseVector action=\"0\"></SparseVector></Vector>",
    ));
    assert_eq!(pos.line, 4);
    assert!(message.starts_with("<SparseVector> inside <Vector>"), "{message}");
    let (_, message) = read(wrap("<AlphaVector vectorLength=\"2\"></AlphaVector>"));
    assert!(message.starts_with("<AlphaVector> inside <AlphaVector>"), "{message}");
    let (_, message) = read(wrap("<Entry>0 1</Entry>"));
    assert!(message.starts_with("<Entry> inside <AlphaVector>"), "{message}");
    let (pos, message) = read(wrap("<Vector action=\"0\">1 2</Vector><Row>3</Row>"));
    assert_eq!((pos.line, pos.column), (4, 32));
    assert!(
        message.starts_with("<Row> is not an element of a SARSOP policy"),
        "{message}"
    );
    let (pos, message) = read(wrap("<Vector action=\"0\">1 2</Vector> 7"));
    assert_eq!((pos.line, pos.column), (4, 33));
    assert_eq!(message, "text `7` in <AlphaVector>: numbers belong in a vector");
    let (_, message) = read(wrap("<Vector action=\"0\">1 <!-- two --> 2</Vector>"));
    assert_eq!(message, "markup inside <Vector>: a vector holds numbers only");
    let (_, message) = read(wrap("<Vector action=\"0\">1 &#50;</Vector>"));
    assert!(message.contains("entity reference"), "{message}");
    // Outside its place, and twice.
    let (pos, message) = read("<Policy>\n<Vector action=\"0\">1 2</Vector>\n</Policy>".into());
    assert_eq!(pos.line, 2);
    assert!(message.starts_with("<Vector> inside <Policy>"), "{message}");
    let (_, message) = read(format!(
        "{}<Policy></Policy>",
        wrap("<Vector action=\"0\">1 2</Vector>")
    ));
    assert_eq!(message, "<Policy> after </Policy>");
    let (_, message) = read(wrap("<Vector action=\"0\">1 2</Vector>").replace(
        "</AlphaVector>",
        "</AlphaVector><AlphaVector vectorLength=\"2\"></AlphaVector>",
    ));
    assert_eq!(message, "a second <AlphaVector>: a policy holds one");
}

#[test]
fn sarsop_sparse_vectors_read_as_dense_ones() {
    // SARSOP's sparse form: the entries it does not list are zero.
    let text = "<Policy version=\"0.1\" type=\"value\">\n<AlphaVector vectorLength=\"3\" numObsValue=\"1\" numVectors=\"2\">\n\
        <SparseVector action=\"1\" obsValue=\"0\"><Entry>2 -4.5</Entry><Entry>0 1.5</Entry></SparseVector>\n\
        <Vector action=\"0\" obsValue=\"0\">1 2 3 </Vector>\n</AlphaVector> </Policy>\n";
    let p = parse_sarsop_policy(text, "sparse.policy").unwrap();
    assert_eq!(p.alphas.len(), 2);
    assert_eq!((p.alphas.action(0), &*p.alphas.vector(0)), (1, &[1.5, 0.0, -4.5][..]));
    assert_eq!((p.alphas.action(1), &*p.alphas.vector(1)), (0, &[1.0, 2.0, 3.0][..]));
    let sparse = |entries: &str| {
        let text = text.replace("<Entry>2 -4.5</Entry><Entry>0 1.5</Entry>", entries);
        file_error(parse_sarsop_policy(&text, "sparse.policy")).1
    };
    assert_eq!(
        sparse("<Entry>3 1</Entry>"),
        "entry index 3 is not below vectorLength 3"
    );
    assert_eq!(sparse("<Entry>0 1</Entry><Entry>0 2</Entry>"), "entry 0 is given twice");
    assert_eq!(
        sparse("<Entry>0</Entry>"),
        "<Entry> holds 1 word, expected an index and a value"
    );
    assert_eq!(sparse("<Entry>0 inf</Entry>"), "`inf` is not a finite number");
    assert_eq!(
        sparse("<Entry>-1 2</Entry>"),
        "entry index `-1` is not a non-negative integer"
    );
}

/// A policy file's reader: text and a file name to a policy.
type Reader = fn(&str, &str) -> Result<AlphaVectorPolicy, Error>;

/// Whether `offset` of `text` (an `.alpha` file) lies just after the line
/// break that ends a vector, or after the blank line that follows it.
fn at_vector_boundary(text: &str, offset: usize) -> bool {
    let before = &text[..offset];
    let lines: Vec<&str> = before.lines().filter(|l| !l.trim().is_empty()).collect();
    before.ends_with('\n') && lines.len() % 2 == 0
}

#[test]
fn every_cut_of_a_policy_file_is_an_error_or_no_other_policy() {
    let p = small_policy();
    let formats: [(&str, String, Reader); 3] = [
        ("alpha", write_alpha(&p), parse_alpha),
        ("policy", write_sarsop_policy(&p), parse_sarsop_policy),
        ("ron", write_ron_policy(&p).unwrap(), parse_ron_policy),
    ];
    for (ext, text, parse) in formats {
        assert_eq!(parse(&text, ext).unwrap().alphas, p.alphas, "{ext}");
        let mut prefixes_read = 0;
        for cut in (0..text.len()).filter(|&c| text.is_char_boundary(c)) {
            let Ok(read) = parse(&text[..cut], ext) else { continue };
            // Only white space after the last mark may go...
            if read.alphas == p.alphas {
                assert!(
                    text[cut..].trim().is_empty(),
                    "{ext} cut at {cut} read whole: {:?}",
                    &text[cut..]
                );
                continue;
            }
            // ...except in `.alpha`, which has no count nor end mark: a cut
            // right after a vector reads as the vectors before it.
            assert_eq!(ext, "alpha", "cut at {cut}: {:?} read as {read:?}", &text[..cut]);
            assert!(
                at_vector_boundary(&text, cut),
                "alpha cut at {cut} read as {read:?}: {:?}",
                &text[..cut]
            );
            let k = read.alphas.len();
            assert!(k < p.alphas.len());
            assert!(
                read.alphas.iter().zip(p.alphas.iter()).all(|(x, y)| x == y),
                "cut at {cut}"
            );
            prefixes_read += 1;
        }
        // Two vectors of three, each after its vector line or its blank line.
        assert_eq!(prefixes_read, if ext == "alpha" { 4 } else { 0 }, "{ext}");
    }
    // The cut that once read `24.5` as `24.`.
    let text = write_alpha(&p);
    let cut = text.find("24.").unwrap() + 3;
    let (pos, message) = file_error(parse_alpha(&text[..cut], "cut.alpha"));
    assert_eq!((pos.line, pos.column), (2, 1));
    assert!(message.contains("cut short"), "{message}");
}

/// The names in a folder, sorted.
fn listing(dir: &std::path::Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn a_rewritten_policy_file_is_replaced_whole_not_overwritten_in_place() {
    let dir = scratch();
    let first = small_policy();
    let second = AlphaVectorPolicy::new("qmdp", BoundKind::Upper, qmdp_tiger(&tiger()).alphas);
    for ext in ["alpha", "policy", "ron"] {
        let path = dir.path().join(format!("p.{ext}"));
        let link = dir.path().join(format!("old.{ext}"));
        write_policy(&first, &path).unwrap();
        std::fs::hard_link(&path, &link).unwrap();
        write_policy(&second, &path).unwrap();
        assert_eq!(read_policy(&path).unwrap().alphas, second.alphas, "{ext}");
        // The old file is whole under its other name: the new text went to
        // a new file, renamed over the path. Writing in place (truncating,
        // then writing) would have changed both names, and left a partial
        // file had it failed half-way.
        assert_eq!(read_policy(&link).unwrap().alphas, first.alphas, "{ext}");
    }
    assert_eq!(
        listing(dir.path()),
        ["old.alpha", "old.policy", "old.ron", "p.alpha", "p.policy", "p.ron"]
    );
}

#[test]
fn a_failed_write_leaves_what_was_there_and_no_temporary_file() {
    let dir = scratch();
    let p = small_policy();
    // The path is a folder with a file in it: the rename fails.
    let taken = dir.path().join("taken.policy");
    std::fs::create_dir(&taken).unwrap();
    std::fs::write(taken.join("keep.txt"), "kept").unwrap();
    let e = write_policy(&p, &taken).unwrap_err();
    assert!(matches!(&e, Error::Io { path, .. } if *path == taken), "{e}");
    assert_eq!(std::fs::read_to_string(taken.join("keep.txt")).unwrap(), "kept");
    // The path's folder is a file: nothing can be created there.
    let file = dir.path().join("file.txt");
    std::fs::write(&file, "a file").unwrap();
    let e = write_policy(&p, file.join("p.policy")).unwrap_err();
    assert!(
        matches!(&e, Error::Io { path, .. } if path.ends_with("file.txt/p.policy")),
        "{e}"
    );
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "a file");
    // No temporary file is left behind.
    assert_eq!(listing(dir.path()), ["file.txt", "taken.policy"]);
}

#[cfg(unix)]
#[test]
fn a_policy_file_gets_the_permissions_of_any_new_file() {
    use std::os::unix::fs::PermissionsExt;
    let dir = scratch();
    let plain = dir.path().join("plain.txt");
    std::fs::write(&plain, "x").unwrap();
    let path = dir.path().join("p.ron");
    write_policy(&small_policy(), &path).unwrap();
    let mode = |p: &std::path::Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
    // Not the owner-only mode of a temporary file.
    assert_eq!(mode(&path), mode(&plain));
}

#[test]
fn sparse_vectors_cannot_claim_more_memory_than_the_limit() {
    use pomdp_solvers::policy_file::SPARSE_ENTRY_LIMIT;
    // A hundred bytes that would fill more than 2^27 entries (1 GiB): refused
    // before any of it is allocated.
    let width = SPARSE_ENTRY_LIMIT + 1;
    let text = format!(
        "<Policy>\n<AlphaVector vectorLength=\"{width}\">\n<SparseVector action=\"0\"><Entry>0 1</Entry></SparseVector>\n\
         </AlphaVector></Policy>\n"
    );
    let (pos, message) = file_error(parse_sarsop_policy(&text, "bomb.policy"));
    assert_eq!((pos.line, pos.column), (3, 1));
    assert_eq!(
        message,
        format!(
            "the sparse vectors so far fill {width} entries, more than the {SPARSE_ENTRY_LIMIT} a file may expand to"
        )
    );
}
