//! The RON model reader's checks: each part is checked where it stands
//! (the error carries RON's line and column and the field path), unknown
//! fields are errors, and names must be ones a `.POMDP` file can hold.

use pomdp_core::format::ron_file::ModelData;
use pomdp_core::{Error, Pomdp, PomdpBuilder, SourcePos, parse_pomdp, parse_ron, write_pomdp, write_ron};

/// A two-state model in RON, its first transition row `row` (on line 2)
/// and `extra` before the closing parenthesis.
fn model_with(row: &str, extra: &str) -> String {
    format!(
        "ModelData(states: [\"a\", \"b\"], actions: [\"x\"], observations: [\"o\"], discount: 0.9, start: [1.0, 0.0],\n\
         transitions: [[{row}, [(1, 1.0)]]], observation_probs: [[[1.0], [1.0]]], rewards: [[0.0, 0.0]]{extra})"
    )
}

/// The column of the end of `part` on line `line` of `text`.
fn column_after(text: &str, line: usize, part: &str) -> usize {
    let l = text.lines().nth(line - 1).unwrap_or_default();
    let at = l.find(part).unwrap_or_else(|| panic!("{part} not on line {line}: {l}"));
    l[..at + part.len()].chars().count()
}

/// The error's line, column and message.
fn error(text: &str) -> (usize, usize, String) {
    match parse_ron(text, "m.ron") {
        Ok(_) => panic!("read without error: {text}"),
        Err(Error::Parse {
            pos: SourcePos { line, column, .. },
            message,
        }) => (line, column, message),
        Err(e) => panic!("not a parse error: {e}"),
    }
}

#[test]
fn a_transition_row_names_each_end_state_once_and_sums_to_one() {
    // At the first row's closing bracket, on line 2.
    for (row, expected) in [
        (
            "[(0, NaN), (0, 1.0)]",
            "transitions[0][0][0]: NaN is not a probability in [0, 1]",
        ),
        (
            "[(0, 0.7), (0, 1.0)]",
            "transitions[0][0]: end state 0 is given twice (entries 0 and 1)",
        ),
    ] {
        let text = model_with(row, "");
        assert_eq!(error(&text), (2, column_after(&text, 2, row), expected.to_string()));
    }
    let (_, _, message) = error(&model_with("[(0, 0.7), (1, 1.0)]", ""));
    assert_eq!(message, "transitions[0][0]: sums to 1.7, expected 1 (within 1e-5)");
    let (_, _, message) = error(&model_with("[]", ""));
    assert_eq!(message, "transitions[0][0]: sums to 0, expected 1 (within 1e-5)");
    // What needs the whole model names the path.
    let (line, column, message) = error(&model_with("[(7, 1.0)]", ""));
    assert_eq!((line, column), (1, 1));
    assert_eq!(
        message,
        "invalid model: transitions[0][0][0]: end state 7 is out of range: there are 2 states"
    );
    let (_, _, message) = error(&model_with("[(0, 1.0)]", "").replace("[[[1.0], [1.0]]]", "[[[1.0]]]"));
    assert_eq!(
        message,
        "invalid model: observation_probs[0]: has 1 entries, expected 2 (one per end state)"
    );
}

#[test]
fn every_number_is_checked_where_it_stands() {
    let valid = model_with("[(0, 1.0)]", "");
    assert!(parse_ron(&valid, "m.ron").is_ok());
    for (from, to, expected) in [
        ("discount: 0.9", "discount: NaN", "discount: NaN is outside (0, 1]"),
        (
            "start: [1.0, 0.0]",
            "start: [1.0, inf]",
            "start[1]: inf is not a probability in [0, 1]",
        ),
        (
            "start: [1.0, 0.0]",
            "start: [0.5, 0.0]",
            "start: sums to 0.5, expected 1 (within 1e-5)",
        ),
        (
            "[[1.0], [1.0]]",
            "[[1.0], [NaN]]",
            "observation_probs[0][1][0]: NaN is not a probability in [0, 1]",
        ),
        (
            "rewards: [[0.0, 0.0]]",
            "rewards: [[0.0, -inf]]",
            "rewards[0][1]: -inf is not finite",
        ),
    ] {
        let (line, column, message) = error(&valid.replacen(from, to, 1));
        assert_eq!(message, expected);
        assert_ne!((line, column), (1, 1), "{message}");
    }
}

#[test]
fn unknown_fields_are_errors() {
    let text = model_with("[(0, 1.0)]", ", bogus: 3");
    let (line, column, message) = error(&text);
    // At the field's name.
    assert_eq!((line, column), (2, column_after(&text, 2, ", b")));
    assert!(
        message.starts_with("unknown field `bogus` in `ModelData`; expected one of `states`, `actions`"),
        "{message}"
    );
}

#[test]
fn names_that_a_pomdp_file_cannot_hold_are_refused_where_they_stand() {
    let valid = model_with("[(0, 1.0)]", "");
    for (name, problem) in [
        ("T", "`T` starts a statement of the .POMDP format"),
        ("states", "`states` starts a statement of the .POMDP format"),
        (
            "é",
            "`é` does not start with an ASCII letter or `_`, as a .POMDP name must",
        ),
        (
            "#",
            "`#` does not start with an ASCII letter or `_`, as a .POMDP name must",
        ),
        (
            "a:b",
            "`a:b` holds ':', which a .POMDP name cannot (letters, digits and `_-.'/+` only)",
        ),
        ("", "a name cannot be empty"),
    ] {
        let quoted = format!("\"{name}\"");
        let text = valid.replacen("\"b\"", &quoted, 1);
        let (line, column, message) = error(&text);
        assert_eq!(message, format!("states[1]: {problem}"));
        // Just after the name's closing quote, on line 1.
        assert_eq!((line, column), (1, column_after(&text, 1, &quoted) + 1), "{message}");
    }
    let (_, _, message) = error(&valid.replacen("\"x\"", "\"x\", \"x\"", 1));
    assert_eq!(message, "actions[1]: `x` is given twice (first at actions[0])");
    // Numbers in order are names a count stands for; out of order they are not.
    let numbered = valid.replacen("[\"a\", \"b\"]", "[\"0\", \"1\"]", 1);
    assert_eq!(
        parse_ron(&numbered, "m.ron").unwrap().model.states().as_slice(),
        ["0", "1"]
    );
    let (_, _, message) = error(&valid.replacen("[\"a\", \"b\"]", "[\"1\", \"0\"]", 1));
    assert_eq!(
        message,
        "states[0]: `1` does not start with an ASCII letter or `_`, as a .POMDP name must"
    );
}

#[test]
fn every_ron_model_that_reads_converts_to_pomdp_and_back() {
    let text = model_with("[(0, 0.25), (1, 0.75)]", ", terminal: []").replacen(
        "[\"a\", \"b\"]",
        "[\"in_1\", \"out.2'+/-\"]",
        1,
    );
    let model = parse_ron(&text, "m.ron").unwrap().model;
    let back = parse_pomdp(&write_pomdp(&model), "m.pomdp").unwrap().model;
    assert_eq!(back, model);
    assert_eq!(parse_ron(&write_ron(&model).unwrap(), "m.ron").unwrap().model, model);
}

#[test]
fn a_model_built_in_code_with_any_names_writes_a_readable_pomdp_file() {
    let model = PomdpBuilder::new(["T", "é"], ["#", "a:b"], ["states", "o", "p"])
        .transition(0, 0, 1, 1.0)
        .transition(1, 0, 0, 1.0)
        .transition(0, 1, 0, 0.5)
        .transition(0, 1, 1, 0.5)
        .transition(1, 1, 1, 1.0)
        .shared_observations_from(|s| [(s, 1.0)])
        .reward(1, 1, 2.5)
        .build()
        .unwrap()
        .model;
    let text = write_pomdp(&model);
    let back = parse_pomdp(&text, "m.pomdp").unwrap().model;
    // Every namespace is written by index, and reads back numbered.
    for (names, n) in [(back.states(), 2), (back.actions(), 2), (back.observations(), 3)] {
        let numbered: Vec<String> = (0..n).map(|i| i.to_string()).collect();
        assert_eq!(names.as_slice(), numbered.as_slice());
    }
    for a in 0..2 {
        assert_eq!(back.transition(a), model.transition(a));
        assert_eq!(back.reward_column(a), model.reward_column(a));
        assert_eq!(back.observation(a), model.observation(a));
    }
    assert!(text.contains("# the state names are not all .POMDP names"), "{text}");
}

#[test]
fn model_data_built_in_code_names_an_end_state_once_per_row() {
    let model = parse_ron(&model_with("[(0, 1.0)]", ""), "m.ron").unwrap().model;
    let mut data = ModelData::from(&model);
    data.transitions[0][1] = vec![(1, 0.5), (1, 0.5)];
    let e = Pomdp::try_from(data).unwrap_err();
    assert!(
        matches!(&e, Error::InvalidField { path, .. } if path == "transitions[0][1]"),
        "{e}"
    );
    assert_eq!(
        e.to_string(),
        "transitions[0][1]: end state 1 is given twice (entries 0 and 1)"
    );
}
