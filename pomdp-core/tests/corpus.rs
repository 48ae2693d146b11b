//! Conformance on the shared corpus of public `.POMDP` files.
//!
//! The corpus may not be copied into the project; when it cannot be found
//! these tests say so and pass.

use pomdp_core::corpus::corpus_dir;
use pomdp_core::{Error, Pomdp, SourcePos, load_model, parse_pomdp, write_pomdp};

/// Sizes and discounts as the files' headers state them (read off the files
/// by eye, and for the discounted ones also listed in `REFERENCE.md`).
const HEADERS: &[(&str, usize, usize, usize, f64)] = &[
    ("1d.POMDP", 4, 2, 2, 0.75),
    ("4x3.95.POMDP", 11, 4, 6, 0.95),
    ("aloha-10max.POMDP", 30, 9, 3, 0.999),
    ("bridge-repair.POMDP", 5, 12, 5, 1.0),
    ("cheese.95.POMDP", 11, 4, 7, 0.95),
    ("concert.POMDP", 2, 3, 2, 1.0),
    ("ejs1.POMDP", 3, 4, 2, 1.0),
    ("ejs2.POMDP", 2, 2, 2, 1.0),
    ("ejs3.POMDP", 2, 2, 2, 1.0),
    ("ejs4.POMDP", 3, 2, 2, 1.0),
    ("ejs5.POMDP", 2, 2, 2, 1.0),
    ("ejs6.POMDP", 2, 2, 2, 1.0),
    ("manuel-hartman.2013-09-19.POMDP", 2, 2, 2, 1.0),
    ("parr95.95.POMDP", 7, 3, 6, 0.95),
    ("sarsop-Hallway.pomdp", 60, 5, 21, 0.95),
    ("sarsop-Hallway2.pomdp", 92, 5, 17, 0.95),
    ("sarsop-TagAvoid.pomdp", 870, 5, 30, 0.95),
    ("sarsop-Tiger.pomdp", 2, 3, 2, 0.95),
    ("shuttle.95.POMDP", 8, 3, 5, 0.95),
    ("tiger.95.POMDP", 2, 3, 2, 0.95),
    ("tiger.aaai.POMDP", 2, 3, 2, 0.75),
    ("uav-search.raissa-bravo.orig.POMDP", 8, 8, 2, 0.95),
];

fn corpus() -> Option<std::path::PathBuf> {
    let dir = corpus_dir();
    if dir.is_none() {
        println!("corpus not found (set POMDP_CORPUS or place ../shared/pomdp-files beside the workspace); skipping");
    }
    dir
}

fn load(dir: &std::path::Path, name: &str) -> Pomdp {
    match load_model(dir.join(name)) {
        Ok(p) => p.model,
        Err(e) => panic!("{name}: {e}"),
    }
}

#[test]
fn every_file_parses_with_the_sizes_its_header_states() {
    let Some(dir) = corpus() else { return };
    for &(name, s, a, o, discount) in HEADERS {
        let m = load(&dir, name);
        assert_eq!(
            (m.num_states(), m.num_actions(), m.num_observations()),
            (s, a, o),
            "{name}"
        );
        assert_eq!(m.discount(), discount, "{name}");
        assert_eq!(m.is_undiscounted(), discount == 1.0, "{name}");
        let b = m.start_belief();
        assert!((b.probs().iter().sum::<f64>() - 1.0).abs() < 1e-12, "{name}");
    }
}

#[test]
fn every_file_round_trips_through_the_writer() {
    let Some(dir) = corpus() else { return };
    for &(name, ..) in HEADERS {
        let m = load(&dir, name);
        let text = write_pomdp(&m);
        let back = parse_pomdp(&text, "written")
            .unwrap_or_else(|e| panic!("{name}: written text does not read back: {e}"))
            .model;
        assert!(back == m, "{name}: model changed through the writer");
    }
}

/// ejs7 gives `O: 1` a row `0.4 0.7`, which sums to 1.1. No reading of that
/// row is unambiguous, so the file is refused, at the statement that gave the
/// row.
#[test]
fn ejs7_is_refused_at_its_bad_observation_row() {
    let Some(dir) = corpus() else { return };
    let e = load_model(dir.join("ejs7.POMDP")).unwrap_err();
    match &e {
        Error::Parse {
            pos: SourcePos { line, .. },
            message,
        } => {
            assert_eq!(*line, 22, "{e}");
            assert!(message.contains("O row") && message.contains("1.1"), "{e}");
        }
        other => panic!("expected a parse error, got {other}"),
    }
}

#[test]
fn tiger_rewards_by_hand() {
    let Some(dir) = corpus() else { return };
    let m = load(&dir, "tiger.95.POMDP");
    let (listen, left, right) = (0, 1, 2);
    let (tl, tr) = (0, 1);
    assert_eq!(m.reward(tl, listen), -1.0);
    assert_eq!(m.reward(tr, listen), -1.0);
    assert_eq!(m.reward(tl, left), -100.0);
    assert_eq!(m.reward(tr, left), 10.0);
    assert_eq!(m.reward(tl, right), 10.0);
    assert_eq!(m.reward(tr, right), -100.0);
    // A state name that is also an observation name.
    assert_eq!(
        m.state_index("tiger-left").unwrap(),
        m.observation_index("tiger-left").unwrap()
    );
}

#[test]
fn four_by_three_rewards_by_hand() {
    let Some(dir) = corpus() else { return };
    let m = load(&dir, "4x3.95.POMDP");
    for a in 0..4 {
        for s in 0..11 {
            let expected = match s {
                3 => 1.0,
                6 => -1.0,
                _ => -0.04,
            };
            assert_eq!(m.reward(s, a), expected, "R({s}, {a})");
        }
    }
}

#[test]
fn expected_rewards_over_end_states() {
    let Some(dir) = corpus() else { return };
    // Hallway pays 1 on entering the goal states 56-59: R(s, a) is the
    // probability of entering them.
    let m = load(&dir, "sarsop-Hallway.pomdp");
    for a in 0..m.num_actions() {
        for s in 0..m.num_states() {
            let goal: f64 = (56..60).map(|g| m.transition(a).get(s, g)).sum();
            let (_, vals) = m.transition(a).row(s);
            let mass: f64 = vals.iter().sum();
            assert!((m.reward(s, a) - goal / mass).abs() < 1e-12, "R({s}, {a})");
        }
    }
    // ejs1 has end-state rewards under Manufacture: from none-bad,
    // 0.81 * 1 + 0.18 * 0.5 + 0.01 * 0.25 = 0.9025.
    let m = load(&dir, "ejs1.POMDP");
    assert!((m.reward(0, 0) - 0.9025).abs() < 1e-12);
    // bridge-repair gives costs: they are negated.
    let m = load(&dir, "bridge-repair.POMDP");
    assert!(m.summary().reward_max <= 0.0);
}

#[test]
fn tolerated_quirks_come_with_warnings() {
    let Some(dir) = corpus() else { return };
    let p = load_model(dir.join("ejs4.POMDP")).unwrap();
    let msgs: Vec<String> = p.warnings.iter().map(ToString::to_string).collect();
    assert!(msgs.iter().any(|m| m.contains("values: rewards")), "{msgs:?}");
    assert!(msgs.iter().any(|m| m.contains("discount")), "{msgs:?}");
    assert!(p.model.is_undiscounted());
    let p = load_model(dir.join("tiger.95.POMDP")).unwrap();
    assert!(p.warnings.is_empty(), "{:?}", p.warnings);
}

#[test]
fn start_include_and_reset_forms() {
    let Some(dir) = corpus() else { return };
    let m = load(&dir, "parr95.95.POMDP");
    assert_eq!(m.start(), &[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    let m = load(&dir, "sarsop-TagAvoid.pomdp");
    assert_eq!(m.start_belief().nnz(), 841);
}

#[test]
fn reference_table_matches_the_headers() {
    let Some(rows) = pomdp_core::corpus::reference_bounds() else {
        println!("REFERENCE.md not found; skipping");
        return;
    };
    assert_eq!(rows.len(), 13);
    for r in &rows {
        let &(_, s, a, o, d) = HEADERS.iter().find(|h| h.0 == r.file).expect("a known file");
        assert_eq!(
            (r.states, r.actions, r.observations, r.discount),
            (s, a, o, d),
            "{}",
            r.file
        );
        assert!(r.lower <= r.upper);
    }
    let tiger = rows.iter().find(|r| r.file == "tiger.95.POMDP").unwrap();
    assert_eq!(tiger.exact, Some(19.3714));
}
