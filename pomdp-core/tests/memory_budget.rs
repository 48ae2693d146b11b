//! Size bombs: short files whose declared sizes or statements imply far
//! more memory than they hold. Each must be refused with the memory-budget
//! error at the declaration or statement, before the memory is allocated.

use pomdp_core::{Error, ReadOptions, SourcePos, load_model_with, parse_pomdp_with, parse_ron_with};

/// 64 MiB: far more than any of the bombs' text, far less than their model.
const BUDGET: u64 = 64 << 20;

fn small() -> ReadOptions {
    ReadOptions::with_memory_budget(BUDGET)
}

/// The budget error's position and what it names, or a panic.
fn refused(e: Error) -> (usize, usize, String, u64) {
    match e {
        Error::MemoryBudget {
            pos: SourcePos { line, column, .. },
            what,
            estimated,
            budget,
        } => {
            assert_eq!(budget, BUDGET);
            assert!(estimated > budget, "{estimated} <= {budget}");
            (line, column, what, estimated)
        }
        other => panic!("not the memory-budget error: {other}"),
    }
}

fn pomdp_bomb(text: &str) -> (usize, usize, String, u64) {
    refused(parse_pomdp_with(text, "bomb.pomdp", &small()).unwrap_err())
}

#[test]
fn a_million_states_and_a_whole_matrix_of_one_number() {
    // 52 bytes: `T: 0` followed by a matrix would be 10^12 numbers.
    let text = "states: 1000000\nactions: 1\nobservations: 1\nT: 0\n1.0\n";
    assert_eq!(text.len(), 52);
    // The names of a million states alone take more than 64 MiB.
    let (line, column, what, _) = pomdp_bomb(text);
    assert_eq!((line, column), (1, 9));
    assert_eq!(what, "the names of `states: 1000000`");
    // With room for the names, not for the tables.
    let e = parse_pomdp_with(text, "bomb.pomdp", &ReadOptions::with_memory_budget(200 << 20)).unwrap_err();
    assert!(
        matches!(&e, Error::MemoryBudget { pos, what, .. } if (pos.line, pos.column) == (4, 1)
            && what == "the model declared (1000000 states, 1 action, 1 observation)"),
        "{e}"
    );
    // With room for the declared model, the missing numbers are reported.
    let e = parse_pomdp_with(text, "bomb.pomdp", &ReadOptions::with_memory_budget(1 << 30)).unwrap_err();
    assert!(
        e.to_string().ends_with(
            "expected a probability for entry 2 of 1000000000000 of the T matrix (row 0, column 1), found end of file"
        ),
        "{e}"
    );
}

#[test]
fn dense_rows_from_one_word_or_one_row() {
    // Every row of 46 341 states made uniform: 2^31 probabilities.
    let (line, column, what, estimated) = pomdp_bomb("states: 46341\nactions: 1\nobservations: 1\nT: * uniform\n");
    assert_eq!((line, column), (4, 1));
    assert_eq!(what, "the `T:` statement here (46341 rows of 46341 states)");
    // At least the 8-byte probabilities themselves.
    assert!(estimated >= 8 * 46341 * 46341, "{estimated}");
    // One dense row of the file copied to every start state.
    let row = vec!["0.00005"; 20000].join(" ");
    let text = format!("states: 20000\nactions: 1\nobservations: 1\nT: 0 : *\n{row}\n");
    let (line, _, what, _) = pomdp_bomb(&text);
    assert_eq!(
        (line, what.as_str()),
        (4, "the `T:` statement here (20000 rows of 20000 states)")
    );
    // `reset` rows take the start belief, known at the end: refused there,
    // before the matrices are built.
    let text = "states: 20000\nactions: 1\nobservations: 1\nstart: uniform\nT: * : * reset\nO: * uniform\n";
    let (line, _, what, _) = pomdp_bomb(text);
    assert_eq!(
        (line, what.as_str()),
        (7, "the model with its 400000000 transition probabilities")
    );
}

#[test]
fn millions_of_actions() {
    // 2^24 actions: the names alone, before any table.
    let (line, column, what, _) = pomdp_bomb("states: 1\nactions: 16777216\nobservations: 1\nT: * identity\n");
    assert_eq!((line, column), (2, 10));
    assert_eq!(what, "the names of `actions: 16777216`");
    // 4 000 000 actions of one state: with room for the names, the
    // per-action matrices are refused.
    let text = "states: 1\nactions: 4000000\nobservations: 1\nT: * identity\nO: * uniform\n";
    let e = parse_pomdp_with(text, "bomb.pomdp", &ReadOptions::with_memory_budget(1 << 30)).unwrap_err();
    match e {
        Error::MemoryBudget { pos, what, .. } => {
            assert_eq!((pos.line, pos.column), (4, 1));
            assert_eq!(what, "the model declared (1 state, 4000000 actions, 1 observation)");
        }
        other => panic!("{other}"),
    }
}

#[test]
fn the_message_states_the_estimate_and_the_budget() {
    let e = parse_pomdp_with(
        "states: 46341\nactions: 1\nobservations: 1\nT: * uniform\n",
        "m.pomdp",
        &small(),
    )
    .unwrap_err();
    let Error::MemoryBudget { estimated, .. } = &e else {
        panic!("{e}")
    };
    let gib = *estimated as f64 / f64::from(1 << 30);
    assert_eq!(
        e.to_string(),
        format!(
            "m.pomdp:4:1: the `T:` statement here (46341 rows of 46341 states) would need about {gib:.1} GiB \
             ({estimated} bytes), more than the memory budget of 64.0 MiB (67108864 bytes)"
        )
    );
}

#[test]
fn models_within_the_budget_still_read() {
    // The same kinds of statements on a model that fits.
    let text =
        "states: 1000\nactions: 2\nobservations: 1\nstart: uniform\nT: 0 uniform\nT: 1 : * reset\nO: * uniform\n";
    let model = parse_pomdp_with(text, "m.pomdp", &small()).unwrap().model;
    assert_eq!(model.transition(0).nnz() + model.transition(1).nnz(), 2_000_000);
}

#[test]
fn a_ron_model_over_the_budget_is_refused_before_it_is_built() {
    // 300 states and 300 actions, every row one entry: the data as read
    // and the model built beside it take several times the text.
    let n = 300;
    let list = |item: &str| vec![item; n].join(", ");
    let names = |prefix: &str| {
        (0..n)
            .map(|i| format!("\"{prefix}{i}\""))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let text = format!(
        "(states: [{}], actions: [{}], observations: [\"o\"], discount: 0.9, start: [1.0{}], \
         transitions: [{}], observation_probs: [{}], rewards: [{}])",
        names("s"),
        names("a"),
        ", 0.0".repeat(n - 1),
        list(&format!("[{}]", list("[(0, 1.0)]"))),
        list(&format!("[{}]", list("[1.0]"))),
        list(&format!("[{}]", list("0.0"))),
    );
    let twice_the_text = ReadOptions::with_memory_budget(2 * text.len() as u64);
    match parse_ron_with(&text, "m.ron", &twice_the_text).unwrap_err() {
        Error::MemoryBudget {
            pos, what, estimated, ..
        } => {
            assert_eq!((pos.line, pos.column), (1, 1));
            assert_eq!(
                what,
                "the model read (300 states, 300 actions, 1 observation, 90000 transition probabilities)"
            );
            assert!(estimated > 2 * text.len() as u64);
        }
        other => panic!("{other}"),
    }
    let model = parse_ron_with(&text, "m.ron", &small()).unwrap().model;
    assert_eq!((model.num_actions(), model.transition(299).nnz()), (300, 300));
}

#[test]
fn a_file_longer_than_the_budget_is_not_read() {
    let dir = std::env::temp_dir().join(format!("pomdp-core-budget-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("long.pomdp");
    std::fs::write(&path, format!("# {}\n", "x".repeat(4096))).unwrap();
    let e = load_model_with(&path, &ReadOptions::with_memory_budget(4096)).unwrap_err();
    std::fs::remove_dir_all(&dir).unwrap();
    match e {
        Error::MemoryBudget {
            pos,
            what,
            estimated,
            budget,
        } => {
            assert_eq!((pos.line, pos.column, what.as_str()), (1, 1, "the file"));
            assert_eq!((estimated, budget), (4099, 4096));
        }
        other => panic!("{other}"),
    }
}

#[test]
fn the_default_budget_is_half_of_the_physical_memory_at_most() {
    let budget = pomdp_core::system_memory_budget();
    assert_eq!(ReadOptions::default().memory_budget, budget);
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok();
    let total = meminfo.as_deref().and_then(|m| {
        let kib: u64 = m
            .lines()
            .find(|l| l.starts_with("MemTotal:"))?
            .split_whitespace()
            .nth(1)?
            .parse()
            .ok()?;
        Some(kib * 1024)
    });
    match total {
        Some(total) => assert!(budget > 0 && budget <= total / 2, "{budget} of {total}"),
        // Without /proc/meminfo: half of the assumed 8 GiB.
        None => assert_eq!(budget, 4 << 30),
    }
}
