//! The POMDPX reader and writer: hand-written files whose flat model is
//! worked out by hand, round trips through the writer, located errors for
//! bad input, the memory budget, and the declared observed/hidden split.

use pomdp_core::strategies::{ModelSizes, random_model};
use pomdp_core::{
    Error, ReadOptions, SourcePos, parse_pomdp, parse_pomdpx, parse_pomdpx_with, parse_ron, write_pomdp, write_pomdpx,
    write_ron,
};
use proptest::prelude::*;

/// Tiger (Kaelbling, Littman, Cassandra 1998) in POMDPX, one element per
/// line so that errors have known positions.
const TIGER: &str = r#"<?xml version="1.0" encoding="ISO-8859-1"?>
<pomdpx version="0.1" id="tiger">
<Description>Tiger, written for these tests</Description>
<Discount>0.95</Discount>
<Variable>
<StateVar vnamePrev="tiger_0" vnameCurr="tiger_1" fullyObs="false">
<ValueEnum>tiger-left tiger-right</ValueEnum>
</StateVar>
<ObsVar vname="hear">
<ValueEnum>tiger-left tiger-right</ValueEnum>
</ObsVar>
<ActionVar vname="act">
<ValueEnum>listen open-left open-right</ValueEnum>
</ActionVar>
<RewardVar vname="reward"/>
</Variable>
<InitialStateBelief>
<CondProb>
<Var>tiger_0</Var>
<Parent>null</Parent>
<Parameter type="TBL">
<Entry>
<Instance>-</Instance>
<ProbTable>uniform</ProbTable>
</Entry>
</Parameter>
</CondProb>
</InitialStateBelief>
<StateTransitionFunction>
<CondProb>
<Var>tiger_1</Var>
<Parent>act tiger_0</Parent>
<Parameter type="TBL">
<Entry>
<Instance>listen - -</Instance>
<ProbTable>identity</ProbTable>
</Entry>
<Entry>
<Instance>open-left - -</Instance>
<ProbTable>0.5 0.5 0.5 0.5</ProbTable>
</Entry>
<Entry>
<Instance>open-right * -</Instance>
<ProbTable>uniform</ProbTable>
</Entry>
</Parameter>
</CondProb>
</StateTransitionFunction>
<ObsFunction>
<CondProb>
<Var>hear</Var>
<Parent>act tiger_1</Parent>
<Parameter type="TBL">
<Entry>
<Instance>* - -</Instance>
<ProbTable>0.5 0.5 0.5 0.5</ProbTable>
</Entry>
<Entry>
<Instance>listen tiger-left tiger-left</Instance>
<ProbTable>0.85</ProbTable>
</Entry>
<Entry>
<Instance>listen tiger-left tiger-right</Instance>
<ProbTable>0.15</ProbTable>
</Entry>
<Entry>
<Instance>listen tiger-right -</Instance>
<ProbTable>0.15 0.85</ProbTable>
</Entry>
</Parameter>
</CondProb>
</ObsFunction>
<RewardFunction>
<Func>
<Var>reward</Var>
<Parent>act tiger_0</Parent>
<Parameter type="TBL">
<Entry>
<Instance>listen *</Instance>
<ValueTable>-1</ValueTable>
</Entry>
<Entry>
<Instance>open-left -</Instance>
<ValueTable>-100 10</ValueTable>
</Entry>
<Entry>
<Instance>open-right -</Instance>
<ValueTable>10 -100</ValueTable>
</Entry>
</Parameter>
</Func>
</RewardFunction>
</pomdpx>
"#;

const TIGER_POMDP: &str = "discount: 0.95\nvalues: reward\nstates: tiger-left tiger-right\n\
    actions: listen open-left open-right\nobservations: tiger-left tiger-right\nstart: uniform\n\
    T: listen identity\nT: open-left uniform\nT: open-right uniform\n\
    O: listen\n0.85 0.15\n0.15 0.85\nO: open-left uniform\nO: open-right uniform\n\
    R: listen : * : * : * -1\nR: open-left : tiger-left : * : * -100\nR: open-left : tiger-right : * : * 10\n\
    R: open-right : tiger-left : * : * 10\nR: open-right : tiger-right : * : * -100\n";

#[test]
fn tiger_in_pomdpx_is_the_tiger_of_the_pomdp_format() {
    let parsed = parse_pomdpx(TIGER, "tiger.pomdpx").unwrap();
    assert!(parsed.warnings.is_empty(), "{:?}", parsed.warnings);
    let model = parsed.model;
    assert_eq!(model, parse_pomdp(TIGER_POMDP, "tiger.pomdp").unwrap().model);
    // One hidden variable: no factors to declare.
    assert!(model.state_factors().is_none());
    assert_eq!(model.observation(0).get(0, 1), 0.15);
    assert_eq!(model.reward(1, 1), 10.0);
}

/// A rover on three cells `c0 c1 c2` (fully observed) and a rock at `c2`
/// (hidden, good or bad); `right` moves right with probability `p_right`
/// (else stays), `sample` at `c2` makes the rock bad, `check` senses the
/// rock better the closer the rover is. Rewards: sampling at `c2` (+10
/// good, -10 bad), a move cost of 1 (a second reward variable), and 5 for
/// ending a step at `c2` (a reward on the next state).
fn rover(p_right: &str) -> String {
    let stay = if p_right == "1" {
        "0".to_string()
    } else {
        format!("{}", 1.0 - p_right.parse::<f64>().unwrap())
    };
    format!(
        r#"<pomdpx version="0.1">
<Discount>0.9</Discount>
<Variable>
<StateVar vnamePrev="x0" vnameCurr="x" fullyObs="true"><ValueEnum>c0 c1 c2</ValueEnum></StateVar>
<StateVar vnamePrev="rock0" vnameCurr="rock"><ValueEnum>good bad</ValueEnum></StateVar>
<ObsVar vname="sense"><ValueEnum>good bad none</ValueEnum></ObsVar>
<ActionVar vname="a"><ValueEnum>left right sample check</ValueEnum></ActionVar>
<RewardVar vname="gain"/>
<RewardVar vname="cost"/>
</Variable>
<InitialStateBelief>
<CondProb><Var>x0</Var><Parent>null</Parent><Parameter><Entry><Instance>-</Instance><ProbTable>1 0 0</ProbTable></Entry></Parameter></CondProb>
<CondProb><Var>rock0</Var><Parent>null</Parent><Parameter><Entry><Instance>-</Instance><ProbTable>uniform</ProbTable></Entry></Parameter></CondProb>
</InitialStateBelief>
<StateTransitionFunction>
<CondProb><Var>rock</Var><Parent>a x0 rock0</Parent><Parameter>
<Entry><Instance>* * - -</Instance><ProbTable>identity</ProbTable></Entry>
<Entry><Instance>sample c2 * -</Instance><ProbTable>0 1</ProbTable></Entry>
</Parameter></CondProb>
<CondProb><Var>x</Var><Parent>a x0</Parent><Parameter>
<Entry><Instance>* - -</Instance><ProbTable>identity</ProbTable></Entry>
<Entry><Instance>left - -</Instance><ProbTable>1 0 0 1 0 0 0 1 0</ProbTable></Entry>
<Entry><Instance>right c0 -</Instance><ProbTable>{stay} {p_right} 0</ProbTable></Entry>
<Entry><Instance>right c1 -</Instance><ProbTable>0 {stay} {p_right}</ProbTable></Entry>
</Parameter></CondProb>
</StateTransitionFunction>
<ObsFunction>
<CondProb><Var>sense</Var><Parent>a x rock</Parent><Parameter>
<Entry><Instance>* * * -</Instance><ProbTable>0 0 1</ProbTable></Entry>
<Entry><Instance>check - - -</Instance><ProbTable>0.6 0.4 0 0.4 0.6 0 0.8 0.2 0 0.2 0.8 0 1 0 0 0 1 0</ProbTable></Entry>
</Parameter></CondProb>
</ObsFunction>
<RewardFunction>
<Func><Var>gain</Var><Parent>a x0 rock0</Parent><Parameter>
<Entry><Instance>sample c2 -</Instance><ValueTable>10 -10</ValueTable></Entry>
</Parameter></Func>
<Func><Var>cost</Var><Parent>a</Parent><Parameter>
<Entry><Instance>-</Instance><ValueTable>-1 -1 0 0</ValueTable></Entry>
</Parameter></Func>
<Func><Var>gain</Var><Parent>x</Parent><Parameter>
<Entry><Instance>c2</Instance><ValueTable>5</ValueTable></Entry>
</Parameter></Func>
</RewardFunction>
</pomdpx>
"#
    )
}

#[test]
fn a_factored_rover_flattens_as_worked_out_by_hand() {
    // The rock variable is declared second but the rover first: states are
    // x * 2 + rock.
    let parsed = parse_pomdpx(&rover("1"), "rover.pomdpx").unwrap();
    assert!(parsed.warnings.is_empty(), "{:?}", parsed.warnings);
    let m = parsed.model;
    assert_eq!(
        m.states().as_slice(),
        [
            "x.c0/rock.good",
            "x.c0/rock.bad",
            "x.c1/rock.good",
            "x.c1/rock.bad",
            "x.c2/rock.good",
            "x.c2/rock.bad"
        ]
    );
    // The one observation variable: its names as they are.
    assert_eq!(m.observations().as_slice(), ["good", "bad", "none"]);
    assert_eq!(m.start(), [0.5, 0.5, 0.0, 0.0, 0.0, 0.0]);
    let (left, right, sample, check) = (0, 1, 2, 3);
    // right: c0 -> c1 -> c2 -> c2, the rock unchanged.
    for (s, s2) in [(0, 2), (1, 3), (2, 4), (3, 5), (4, 4), (5, 5)] {
        assert_eq!(
            m.transition(right).row(s),
            (&[s2 as u32][..], &[1.0][..]),
            "right from {s}"
        );
    }
    // left: c1 -> c0, c0 stays, c2 -> c1.
    assert_eq!(m.transition(left).row(3), (&[1u32][..], &[1.0][..]));
    assert_eq!(m.transition(left).row(0), (&[0u32][..], &[1.0][..]));
    assert_eq!(m.transition(left).row(4), (&[2u32][..], &[1.0][..]));
    // sample at c2 spoils the rock; elsewhere it changes nothing.
    assert_eq!(m.transition(sample).row(4), (&[5u32][..], &[1.0][..]));
    assert_eq!(m.transition(sample).row(2), (&[2u32][..], &[1.0][..]));
    // check senses at c1 with 0.8, at c2 exactly; other actions see `none`.
    assert_eq!(
        (0..3).map(|o| m.observation(check).get(3, o)).collect::<Vec<_>>(),
        [0.2, 0.8, 0.0]
    );
    assert_eq!(
        (0..3).map(|o| m.observation(check).get(4, o)).collect::<Vec<_>>(),
        [1.0, 0.0, 0.0]
    );
    assert_eq!(m.observation(left).get(3, 2), 1.0);
    // R = gain(a, x0, rock0) + cost(a) + 5 * Pr(x' = c2 | s, a).
    assert_eq!(m.reward(4, sample), 10.0 + 5.0);
    assert_eq!(m.reward(5, sample), -10.0 + 5.0);
    assert_eq!(m.reward(2, right), -1.0 + 5.0);
    assert_eq!(m.reward(0, left), -1.0);
    assert_eq!(m.reward(4, left), -1.0);
    assert_eq!(m.reward(1, check), 0.0);
    // The split: x is fully observed, and its value is the observed class.
    let factors = m.state_factors().unwrap();
    assert_eq!(factors.variables().len(), 2);
    assert!(factors.variables()[0].fully_observed && !factors.variables()[1].fully_observed);
    assert_eq!(
        (0..6).map(|s| m.observed_class(s).unwrap()).collect::<Vec<_>>(),
        [0, 0, 1, 1, 2, 2]
    );
    assert!(factors.check_split(&m).is_ok());
}

#[test]
fn a_fully_observed_variable_the_observations_hide_joins_them() {
    // `right` now fails one time in five: the sensor does not say where the
    // rover is, so the flat observation must.
    let parsed = parse_pomdpx(&rover("0.8"), "slip.pomdpx").unwrap();
    let m = parsed.model;
    assert_eq!(m.num_observations(), 9);
    assert_eq!(m.observations().name(0), "sense.good/x.c0");
    assert_eq!(m.observations().name(5), "sense.bad/x.c2");
    assert_eq!(parsed.warnings.len(), 1);
    let w = &parsed.warnings[0];
    assert_eq!((w.pos.line, w.pos.column), (4, 1));
    assert!(
        w.message.contains("do not reveal the fully observed `x`"),
        "{}",
        w.message
    );
    // From c0, right: c0 w.p. 0.2, c1 w.p. 0.8; `none` joined with the cell.
    let t = m.transition(1);
    assert_eq!(t.row(0), (&[0u32, 2][..], &[0.19999999999999996, 0.8][..]));
    let none_at = |cell: usize| 2 * 3 + cell;
    assert_eq!(m.observation(1).get(2, none_at(1)), 1.0);
    assert_eq!(m.observation(1).get(2, none_at(0)), 0.0);
    assert!(m.state_factors().unwrap().check_split(&m).is_ok());
}

#[test]
fn the_factors_survive_the_writer_and_the_ron_form() {
    let m = parse_pomdpx(&rover("1"), "rover.pomdpx").unwrap().model;
    let xml = write_pomdpx(&m);
    assert!(xml.contains("vnameCurr=\"x\" fullyObs=\"true\""), "{xml}");
    assert_eq!(parse_pomdpx(&xml, "back.pomdpx").unwrap().model, m);
    let ron = write_ron(&m).unwrap();
    assert!(ron.contains("state_factors"), "{ron}");
    // `x.c0/rock.good` is a .POMDP name, which the RON form requires.
    assert_eq!(parse_ron(&ron, "m.ron").unwrap().model, m);
    // The .POMDP form keeps the flat model and its names, not the factors.
    let flat = parse_pomdp(&write_pomdp(&m), "m.pomdp").unwrap().model;
    assert!(flat.state_factors().is_none());
    assert_eq!(flat, m.clone().without_state_factors());
}

#[test]
fn ron_files_without_factors_still_read_and_with_them_keep_them() {
    let tiger = parse_pomdp(TIGER_POMDP, "tiger.pomdp").unwrap().model;
    let ron = write_ron(&tiger).unwrap();
    assert!(!ron.contains("state_factors"));
    assert_eq!(parse_ron(&ron, "t.ron").unwrap().model, tiger);
    let side = pomdp_core::StateVariable {
        name: "side".into(),
        values: vec!["tiger-left".into(), "tiger-right".into()],
        fully_observed: false,
    };
    let declared = tiger
        .clone()
        .with_state_factors(pomdp_core::StateFactors::new(vec![side]).unwrap())
        .unwrap();
    let back = parse_ron(&write_ron(&declared).unwrap(), "t.ron").unwrap().model;
    assert_eq!(back, declared);
    assert_ne!(back, tiger);
}

#[test]
fn flat_models_round_trip_through_pomdpx() {
    let tiger = parse_pomdp(TIGER_POMDP, "tiger.pomdp").unwrap().model;
    let xml = write_pomdpx(&tiger);
    let back = parse_pomdpx(&xml, "tiger.pomdpx").unwrap();
    assert!(back.warnings.is_empty());
    assert_eq!(back.model, tiger);
    // And on to `.pomdp`: the same model again.
    assert_eq!(parse_pomdp(&write_pomdp(&back.model), "t.pomdp").unwrap().model, tiger);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn random_models_round_trip_through_pomdpx(
        model in random_model(ModelSizes { states: 1..7, actions: 1..4, observations: 1..5, discount: 0.95 })
    ) {
        let pomdp = parse_pomdp(&write_pomdp(&model), "m.pomdp").unwrap().model;
        let back = parse_pomdpx(&write_pomdpx(&pomdp), "m.pomdpx").unwrap().model;
        prop_assert_eq!(&back, &pomdp);
        let again = parse_pomdp(&write_pomdp(&back), "m.pomdp").unwrap().model;
        prop_assert_eq!(again, pomdp);
    }
}

/// The error of reading `text`, with its line, column and message.
fn located(text: &str) -> (usize, usize, String) {
    match parse_pomdpx(text, "bad.pomdpx") {
        Err(Error::Parse {
            pos: SourcePos { file, line, column },
            message,
        }) => {
            assert_eq!(file, "bad.pomdpx");
            (line, column, message)
        }
        Err(other) => panic!("not a parse error: {other}"),
        Ok(_) => panic!("read without error"),
    }
}

#[test]
fn bad_files_are_refused_at_the_element_at_fault() {
    let cases: Vec<(&str, String, (usize, usize), &str)> = vec![
        (
            "malformed XML: a closing tag of another element",
            TIGER.replace("<Discount>0.95</Discount>", "<Discount>0.95</Discunt>"),
            (4, 15),
            "malformed XML",
        ),
        (
            "an unknown variable in <Var>",
            TIGER.replace("<Var>tiger_1</Var>", "<Var>tigre_1</Var>"),
            (31, 1),
            "<Var> `tigre_1` is not declared in <Variable>; expected a state variable of <StateTransitionFunction>",
        ),
        (
            "an unknown value in <Instance>",
            TIGER.replace(
                "<Instance>listen tiger-left tiger-right</Instance>",
                "<Instance>listen tiger-left tiger-middle</Instance>",
            ),
            (63, 1),
            "<Instance> of `hear`: `tiger-middle` is not a value of `hear` (expected one of tiger-left tiger-right, `*` or `-`)",
        ),
        (
            "a table of the wrong size",
            TIGER.replace("<ValueTable>-100 10</ValueTable>", "<ValueTable>-100 10 7</ValueTable>"),
            (84, 1),
            "<ValueTable> of `reward` has 3 numbers, expected 2 (the product of the value counts at the `-` of <Instance>)",
        ),
        (
            "a missing section",
            TIGER.replace("<Discount>0.95</Discount>\n", ""),
            (2, 1),
            "<pomdpx> has no <Discount>",
        ),
        (
            "a variable name declared twice",
            TIGER.replace("<ObsVar vname=\"hear\">", "<ObsVar vname=\"act\">"),
            (12, 1),
            "<ActionVar>: the variable name `act` is declared twice",
        ),
        (
            "a row that does not sum to one",
            TIGER.replace("<ProbTable>0.15 0.85</ProbTable>", "<ProbTable>0.15 0.75</ProbTable>"),
            (66, 1),
            "the probabilities of `hear` for act=listen tiger_1=tiger-right sum to 0.9, expected 1 (within 1e-5)",
        ),
        (
            "a probability above one",
            TIGER.replace("<ProbTable>0.85</ProbTable>", "<ProbTable>1.5</ProbTable>"),
            (60, 1),
            "<ProbTable> of `hear`: `1.5` is not a probability in [0, 1]",
        ),
        (
            "a row no entry sets",
            TIGER.replace(
                "<Instance>open-right * -</Instance>",
                "<Instance>open-right tiger-left -</Instance>",
            ),
            (30, 1),
            "<CondProb> of `tiger_1` gives no probabilities for act=open-right tiger_0=tiger-right",
        ),
        (
            "a character XML allows nowhere, here in a name (it could not be written back)",
            TIGER.replace("<ObsVar vname=\"hear\">", "<ObsVar vname=\"he\u{1}ar\">"),
            (9, 18),
            "character U+0001 ('\\u{1}') is not allowed in XML",
        ),
        (
            "an unknown element",
            TIGER.replace("<RewardVar vname=\"reward\"/>", "<RewardVariable vname=\"reward\"/>"),
            (15, 1),
            "unknown element <RewardVariable> in <Variable>",
        ),
        (
            "a discount out of range",
            TIGER.replace("<Discount>0.95</Discount>", "<Discount>1.5</Discount>"),
            (4, 1),
            "<Discount> `1.5` is not a number in (0, 1]",
        ),
        (
            "identity without a parent to copy",
            TIGER.replace(
                "<Instance>listen - -</Instance>",
                "<Instance>listen tiger-left -</Instance>",
            ),
            (36, 1),
            "<ProbTable>identity</ProbTable> needs `-` for exactly one parent",
        ),
    ];
    for (name, text, (line, column), message) in cases {
        let (l, c, m) = located(&text);
        assert!(m.starts_with(message), "{name}: {m}");
        assert_eq!((l, c), (line, column), "{name}: {m}");
    }
}

#[test]
fn garbage_is_refused_without_a_panic() {
    for text in [
        "",
        "not xml at all",
        "<pomdpx>",
        "<pomdpx></pomdpx><pomdpx/>",
        "<other/>",
        "<pomdpx>&bogus;</pomdpx>",
        "<pomdpx><Discount>0.9</Discount><Variable/></pomdpx>",
        &"<a>".repeat(100_000),
        &TIGER[..TIGER.len() / 2],
    ] {
        assert!(parse_pomdpx(text, "g.pomdpx").is_err(), "{:.40}", text);
    }
}

#[test]
fn a_declared_huge_model_is_refused_before_it_is_built() {
    // A million states and a thousand actions in a few lines.
    let text = TIGER
        .replace(
            "<ValueEnum>tiger-left tiger-right</ValueEnum>\n</StateVar>",
            "<NumValues>1000000</NumValues>\n</StateVar>",
        )
        .replace(
            "<ValueEnum>listen open-left open-right</ValueEnum>",
            "<NumValues>1000</NumValues>",
        );
    let budget = 256 << 20;
    let e = parse_pomdpx_with(&text, "huge.pomdpx", &ReadOptions::with_memory_budget(budget)).unwrap_err();
    match e {
        Error::MemoryBudget {
            pos, what, estimated, ..
        } => {
            assert_eq!((pos.line, pos.column), (5, 1));
            assert!(
                what.starts_with("the model declared (1000000 states, 1000 actions, 2 observations"),
                "{what}"
            );
            assert!(estimated > budget);
        }
        other => panic!("{other}"),
    }
}
