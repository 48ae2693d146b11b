//! Malformed model texts: each must give a parse error at the expected line
//! whose message says what was found or what is wrong. None may panic.

use pomdp_core::{Error, SourcePos, load_model, parse_pomdp};

const PREAMBLE: &str = "discount: 0.95\nvalues: reward\nstates: a b\nactions: x y\nobservations: o1 o2\n";

/// The preamble (lines 1-5), a valid body (lines 6-7), then `extra` from
/// line 8 on.
fn valid_then(extra: &str) -> String {
    format!("{PREAMBLE}T: * identity\nO: * uniform\n{extra}")
}

fn preamble_then(extra: &str) -> String {
    format!("{PREAMBLE}{extra}")
}

struct Case {
    name: &'static str,
    text: String,
    line: usize,
    message: &'static str,
}

fn case(name: &'static str, text: impl Into<String>, line: usize, message: &'static str) -> Case {
    Case {
        name,
        text: text.into(),
        line,
        message,
    }
}

fn cases() -> Vec<Case> {
    vec![
        case("empty file", "", 1, "empty model"),
        case("only comments", "# nothing here\n   \n", 3, "empty model"),
        case(
            "binary garbage as text",
            "\u{0}\u{1}\u{2}ELF",
            1,
            "unexpected character",
        ),
        case(
            "truncated T matrix",
            preamble_then("T: x\n1 0\n0"),
            8,
            "entry 4 of 4 of the T matrix",
        ),
        case(
            "truncated O row before the next statement",
            valid_then("O: x : a 0.5\nT: y identity\n"),
            9,
            "entry 2 of 2 of the O row, found `T`",
        ),
        case(
            "unknown state name",
            valid_then("T: x : c : a 1.0\n"),
            8,
            "unknown state `c`",
        ),
        case(
            "unknown action name",
            valid_then("O: jump uniform\n"),
            8,
            "unknown action `jump`",
        ),
        case(
            "unknown observation name",
            valid_then("O: x : a : o3 1.0\n"),
            8,
            "unknown observation `o3`",
        ),
        case(
            "probability 1.5",
            valid_then("T: x : a : a 1.5\n"),
            8,
            "probability `1.5` is outside [0, 1]",
        ),
        case(
            "negative probability",
            valid_then("O: x : a : o1 -0.1\n"),
            8,
            "outside [0, 1]",
        ),
        case(
            "T row summing to 0.9",
            valid_then("T: x : a 0.5 0.4\n"),
            8,
            "sums to 0.9",
        ),
        case(
            "O row summing to 1.2",
            valid_then("O: y : b 0.6 0.6\n"),
            8,
            "O row for action `y` and state `b` sums to 1.2",
        ),
        case(
            "row in a matrix summing to 0.9",
            preamble_then("T: * identity\nO: *\n0.5 0.5\n0.5 0.4\n"),
            9,
            "sums to 0.9",
        ),
        case(
            "missing preamble",
            "discount: 0.95\nvalues: reward\nstates: a b\nactions: x y\nT: x identity\n",
            5,
            "missing preamble: `observations:`",
        ),
        case(
            "no statements at all",
            "states: a b\nactions: x\n",
            3,
            "no `observations:` declaration",
        ),
        case(
            "count mismatch: start vector too long",
            preamble_then("start: 0.5 0.25 0.25\n"),
            6,
            "unexpected number `0.25`",
        ),
        case(
            "count mismatch: T row too long",
            valid_then("T: x : a 0.5 0.5 0.0\n"),
            8,
            "more entries than the model's sizes allow",
        ),
        case("leading dot", valid_then("T: x : a : a .5\n"), 8, "write `0.5`"),
        case(
            "T with too many colons",
            valid_then("T: x : a : b : a 1.0\n"),
            8,
            "too many `:`",
        ),
        case(
            "O with too many colons",
            valid_then("O: x : a : o1 : o2 1.0\n"),
            8,
            "too many `:`",
        ),
        case(
            "R with too many colons",
            valid_then("R: x : a : b : o1 : o2 1.0\n"),
            8,
            "too many `:`",
        ),
        case(
            "discount above one",
            "discount: 1.5\n",
            1,
            "discount 1.5 is outside (0, 1]",
        ),
        case("discount zero", "values: reward\ndiscount: 0\n", 2, "outside (0, 1]"),
        case(
            "discount not a number",
            "discount: high\n",
            1,
            "expected a number after `discount:`",
        ),
        case(
            "bad values keyword",
            "values: utility\n",
            1,
            "expected `reward` or `cost`",
        ),
        case(
            "states with nothing",
            "states:\nactions: x\n",
            2,
            "expected a count or a list of names",
        ),
        case("zero states", "states: 0\n", 1, "at least one"),
        case("absurd state count", "states: 99999999999\n", 1, "too large"),
        case("duplicate state name", "states: a b a\n", 1, "duplicate name `a`"),
        case("states declared twice", "states: a b\nstates: 3\n", 2, "declared twice"),
        case(
            "action index out of range",
            valid_then("T: 5 identity\n"),
            8,
            "action index 5 is out of range",
        ),
        case(
            "state index out of range",
            valid_then("T: x : 2 : 0 1.0\n"),
            8,
            "state index 2 is out of range",
        ),
        case(
            "missing colon after T",
            valid_then("T x identity\n"),
            8,
            "expected `:` after `T`",
        ),
        case("identity for O", valid_then("O: x identity\n"), 8, "only defined for T"),
        case(
            "identity for a T row",
            valid_then("T: x : a identity\n"),
            8,
            "whole matrix",
        ),
        case(
            "T rows never given",
            format!("{PREAMBLE}T: x identity\nO: * uniform\n"),
            8,
            "no statement gives this row",
        ),
        case(
            "R value not a number",
            valid_then("R: x : a : * : * lots\n"),
            8,
            "expected a number for an R entry",
        ),
        case(
            "R without a start state",
            valid_then("R: x 1.0\n"),
            8,
            "expected `:` and a start state",
        ),
        case(
            "start names an unknown state",
            preamble_then("start: c\n"),
            6,
            "unknown state `c`",
        ),
        case(
            "start include with no names",
            preamble_then("start include: *\n"),
            6,
            "expected state names",
        ),
        case(
            "start exclude of every state",
            valid_then("start exclude: a b\n"),
            8,
            "excludes every state",
        ),
        case(
            "start sums to 0.8",
            valid_then("start: 0.4 0.4\n"),
            8,
            "start belief sums to 0.8",
        ),
        case(
            "start before states",
            "start: uniform\nstates: a b\n",
            1,
            "before `states:`",
        ),
        case(
            "states again after T",
            valid_then("states: 3\n"),
            8,
            "declared twice (first at line 3)",
        ),
        case(
            "unexpected character",
            valid_then("T: x : a : a @\n"),
            8,
            "unexpected character '@'",
        ),
        case(
            "malformed number",
            valid_then("T: x : a : a 1.2.3\n"),
            8,
            "malformed number `1.2.3`",
        ),
        case(
            "number out of range",
            valid_then("R: x : a : * : * 1e999\n"),
            8,
            "out of range",
        ),
        case(
            "unknown statement",
            valid_then("Q: x : a 1.0\n"),
            8,
            "expected a statement",
        ),
    ]
}

#[test]
fn each_malformed_text_gives_the_expected_error_and_line() {
    let cases = cases();
    assert!(cases.len() >= 30);
    let mut failures = Vec::new();
    for c in &cases {
        match parse_pomdp(&c.text, "bad.pomdp") {
            Ok(_) => failures.push(format!("{}: parsed without error", c.name)),
            Err(Error::Parse {
                pos: SourcePos { file, line, .. },
                message,
            }) => {
                if file != "bad.pomdp" || line != c.line || !message.contains(c.message) {
                    failures.push(format!(
                        "{}: got bad.pomdp:{line}: {message:?}, expected line {} containing {:?}",
                        c.name, c.line, c.message
                    ));
                }
            }
            Err(e) => failures.push(format!("{}: not a parse error: {e}", c.name)),
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn errors_display_as_file_line_column() {
    let e = parse_pomdp(&valid_then("T: x : a : a 1.5\n"), "m.pomdp").unwrap_err();
    assert_eq!(
        e.to_string(),
        "m.pomdp:8:14: probability `1.5` is outside [0, 1] (a T entry)"
    );
}

#[test]
fn binary_file_is_refused_with_its_position() {
    let dir = std::env::temp_dir().join(format!("pomdp-core-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("garbage.pomdp");
    std::fs::write(&path, [b'd', b'i', b's', b'\n', 0xff, 0xfe, 0x00, 0x13]).unwrap();
    let e = load_model(&path).unwrap_err();
    let text = e.to_string();
    assert!(
        matches!(&e, Error::Parse { pos, .. } if (pos.line, pos.column) == (2, 1)),
        "{text}"
    );
    assert!(text.contains("not text"), "{text}");
    let missing = load_model(dir.join("missing.pomdp")).unwrap_err();
    assert!(matches!(missing, Error::Io { .. }), "{missing}");
    let wrong = load_model(dir.join("model.txt")).unwrap_err();
    assert!(matches!(wrong, Error::UnsupportedExtension { .. }), "{wrong}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_ron_gives_position_and_validation_errors() {
    let e = pomdp_core::parse_ron("ModelData(states: [\"a\"", "m.ron").unwrap_err();
    assert!(matches!(&e, Error::Parse { pos, .. } if pos.line == 1), "{e}");
    let text = r#"(states: ["a"], actions: ["x"], observations: ["o"], discount: 0.9, start: [1.0],
        transitions: [[[(0, 0.5)]]], observation_probs: [[[1.0]]], rewards: [[0.0]])"#;
    let e = pomdp_core::parse_ron(text, "m.ron").unwrap_err();
    assert!(e.to_string().contains("sums to 0.5"), "{e}");
    let text = text.replace("(0, 0.5)", "(3, 1.0)");
    let e = pomdp_core::parse_ron(&text, "m.ron").unwrap_err();
    assert!(e.to_string().contains("end state 3 is out of range"), "{e}");
}

/// The message of an error with its causes, as `anyhow` prints `{:#}`.
fn chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        text.push_str(&format!(": {c}"));
        cause = c.source();
    }
    text
}

#[test]
fn an_io_error_shows_the_path_and_the_os_error_once() {
    let dir = std::env::temp_dir().join(format!("pomdp-core-io-{}", std::process::id()));
    let path = dir.join("absent.pomdp");
    let e = load_model(&path).unwrap_err();
    assert!(matches!(&e, Error::Io { .. }), "{e:?}");
    let os = std::io::Error::from_raw_os_error(2).to_string();
    assert_eq!(chain(&e), format!("{}: {os}", path.display()));
}

#[test]
fn an_empty_row_sums_to_zero_not_minus_zero() {
    let e = parse_pomdp(&format!("{PREAMBLE}T: x identity\nO: * uniform\n"), "m.pomdp").unwrap_err();
    assert!(e.to_string().contains("state `a` sums to 0, expected 1"), "{e}");
    let text = r#"(states: ["a"], actions: ["x"], observations: ["o"], discount: 0.9, start: [1.0],
        transitions: [[[]]], observation_probs: [[[1.0]]], rewards: [[0.0]])"#;
    let e = pomdp_core::parse_ron(text, "m.ron").unwrap_err();
    assert!(e.to_string().contains("sums to 0, expected 1"), "{e}");
}

#[test]
fn a_byte_order_mark_is_skipped_by_both_readers() {
    let text = valid_then("");
    let plain = parse_pomdp(&text, "m.pomdp").unwrap().model;
    let marked = parse_pomdp(&format!("\u{feff}{text}"), "m.pomdp").unwrap().model;
    assert_eq!(marked, plain);
    // Columns count from the character after the mark, as editors show them.
    let e = parse_pomdp("\u{feff}discount: 2\n", "m.pomdp").unwrap_err();
    assert_eq!(e.to_string(), "m.pomdp:1:11: discount 2 is outside (0, 1]");
    let ron = pomdp_core::write_ron(&plain).unwrap();
    let back = pomdp_core::parse_ron(&format!("\u{feff}{ron}"), "m.ron").unwrap().model;
    assert_eq!(back, plain);
}

#[test]
fn echoed_tokens_are_shortened_and_escaped() {
    // A name of 500 000 characters: the message quotes 40 and `…`, in the
    // error and in the list of the names it might have meant.
    let long = "y".repeat(500_000);
    let text = format!("states: {long} b\nactions: x\nobservations: o\nT: x : {long}z 1\n");
    let e = parse_pomdp(&text, "m.pomdp").unwrap_err().to_string();
    let shown = format!("{}…", "y".repeat(40));
    assert!(
        e.starts_with(&format!("m.pomdp:4:8: unknown state `{shown}`")),
        "{e:.300}"
    );
    assert!(e.contains(&format!("expected one of: {shown}, b")), "{e:.300}");
    assert!(e.len() < 200, "{} bytes", e.len());
    // A control character inside a number is escaped; a vertical tab
    // separates tokens as any white space does.
    let e = parse_pomdp(&valid_then("T: x : a : a 1\u{1}5\n"), "m.pomdp").unwrap_err();
    assert_eq!(e.to_string(), "m.pomdp:8:14: malformed number `1\\u{1}5`");
    let e = parse_pomdp(&valid_then("T: x : a : a 1\u{b}5\n"), "m.pomdp").unwrap_err();
    let message = e.to_string();
    assert!(message.starts_with("m.pomdp:8:16: unexpected number `5`"), "{message}");
    assert!(!message.contains('\u{b}'), "{message:?}");
    // RON quotes input too: an unknown struct name, shortened.
    let e = pomdp_core::parse_ron(&format!("{long}(states: [])"), "m.ron").unwrap_err();
    let message = e.to_string();
    assert!(message.len() < 200, "{message:.300}");
    assert!(message.contains(&format!("`{shown}`")), "{message:.300}");
}
