//! Models built in code with `PomdpBuilder` are the models the `.POMDP`
//! reader gives for the same problems, entry for entry.

use pomdp_classic::rocksample::RockSampleParams;
use pomdp_core::corpus::corpus_file;
use pomdp_core::{Check, Pomdp, PomdpBuilder, load_model, parse_pomdp, write_pomdp};

const TIGER: &str = "
discount: 0.95
values: reward
states: tiger-left tiger-right
actions: listen open-left open-right
observations: tiger-left tiger-right
start: uniform
T: listen identity
T: open-left uniform
T: open-right uniform
O: listen
0.85 0.15
0.15 0.85
O: open-left uniform
O: open-right uniform
R: listen : * : * : * -1
R: open-left : tiger-left : * : * -100
R: open-left : tiger-right : * : * 10
R: open-right : tiger-left : * : * 10
R: open-right : tiger-right : * : * -100
";

/// Tiger from entries: `R(s, a, s')` with the opening rewards attached to
/// the end state's reset, so that the expectation over `T` has to be taken.
fn tiger_built() -> Pomdp {
    let (listen, open_left, open_right) = (0, 1, 2);
    let mut b = PomdpBuilder::new(
        ["tiger-left", "tiger-right"],
        ["listen", "open-left", "open-right"],
        ["tiger-left", "tiger-right"],
    )
    .discount(0.95)
    .start([(0, 0.5), (1, 0.5)]);
    for s in 0..2 {
        b = b.transition(s, listen, s, 1.0);
        for open in [open_left, open_right] {
            for s2 in 0..2 {
                b = b.transition(s, open, s2, 0.5);
            }
        }
        b = b.observation(listen, s, s, 0.85).observation(listen, s, 1 - s, 0.15);
        for open in [open_left, open_right] {
            b = b.observation(open, s, 0, 0.5).observation(open, s, 1, 0.5);
        }
    }
    b.reward(0, listen, -0.5)
        .reward(0, listen, -0.5)
        .reward(1, listen, -1.0)
        .transition_rewards_from(move |s, a, _| match (s, a) {
            (0, 1) | (1, 2) => -100.0,
            (_, 0) => 0.0,
            _ => 10.0,
        })
        .build()
        .unwrap()
        .model
}

#[test]
fn the_builder_gives_the_readers_tiger() {
    let parsed = parse_pomdp(TIGER, "tiger.pomdp").unwrap().model;
    assert_eq!(tiger_built(), parsed);
    match corpus_file("tiger.95.POMDP") {
        Some(path) => {
            let corpus = load_model(&path).unwrap().model;
            // The corpus file names its observations and states the same way.
            assert_eq!(tiger_built(), corpus);
        }
        None => eprintln!("corpus not found: tiger.95.POMDP skipped (set POMDP_CORPUS)"),
    }
}

#[test]
fn repeated_entries_sum_and_say_so() {
    // A move that slips into two walls lands on its own cell twice.
    let built = PomdpBuilder::new(["a", "b"], ["go"], ["o"])
        .transition(0, 0, 0, 0.4)
        .transition(0, 0, 0, 0.4)
        .transition(0, 0, 1, 0.2)
        .transition(1, 0, 1, 1.0)
        .shared_observations_from(|_| [(0, 1.0)])
        .build()
        .unwrap();
    assert!((built.model.transition(0).get(0, 0) - 0.8).abs() < 1e-15);
    assert_eq!(built.warnings.len(), 1, "{:?}", built.warnings);
    assert!(
        built.warnings[0].contains("T(a, go, a) given 2 times"),
        "{}",
        built.warnings[0]
    );
}

#[test]
fn errors_name_the_entry_and_the_row() {
    let base = || {
        PomdpBuilder::new(["a", "b"], ["go"], ["o"])
            .transition(1, 0, 1, 1.0)
            .shared_observations_from(|_| [(0, 1.0)])
    };
    let out_of_range = base().transition(0, 0, 2, 1.0).build().unwrap_err().to_string();
    assert!(
        out_of_range.contains("T(s = 0, a = 0, s' = 2)") && out_of_range.contains("2 states"),
        "{out_of_range}"
    );
    let short = base().transition(0, 0, 0, 0.3).build().unwrap_err().to_string();
    assert!(
        short.contains("T for action `go`, start state `a` sums to 0.3"),
        "{short}"
    );
}

#[test]
fn terminal_states_absorb_with_zero_reward_and_replace_given_entries() {
    let built = PomdpBuilder::new(["run", "done"], ["step", "wait"], ["o"])
        .discount(0.9)
        .start([(0, 1.0)])
        .transitions_from(|_, _| [(1, 1.0)])
        .rewards_from(|_, _| 1.0)
        .shared_observations_from(|_| [(0, 1.0)])
        .terminal(1)
        .build()
        .unwrap();
    let m = &built.model;
    assert!(m.is_terminal(1) && !m.is_terminal(0));
    for a in 0..2 {
        assert_eq!(m.transition(a).get(1, 1), 1.0);
        assert_eq!(m.reward(1, a), 0.0);
        assert_eq!(m.reward(0, a), 1.0);
    }
    assert_eq!(built.warnings.len(), 1, "{:?}", built.warnings);
    // One shared observation matrix serves both actions.
    assert!(std::ptr::eq(m.observation(0), m.observation(1)));
}

/// RockSample[n, k] written again from its definition (see
/// `pomdp_classic::rocksample`), with the builder's closures.
fn rocksample_built(n: usize, rocks: &[(usize, usize)]) -> Pomdp {
    let k = rocks.len();
    let masks = 1usize << k;
    let terminal = n * n * masks;
    let index = |x: usize, y: usize, mask: usize| (x * n + y) * masks + mask;
    let decode = |s: usize| ((s / masks) / n, (s / masks) % n, s % masks);
    let mut states = Vec::new();
    for s in 0..terminal {
        let (x, y, mask) = decode(s);
        let rocks: String = (0..k).map(|i| if mask >> i & 1 == 1 { 'G' } else { 'B' }).collect();
        states.push(format!("x{x}y{y}-{rocks}"));
    }
    states.push("terminal".into());
    let mut actions: Vec<String> = ["north", "east", "south", "west"].map(String::from).to_vec();
    actions.extend((0..k).map(|i| format!("check-{i}")));
    actions.push("sample".into());
    let sample = k + 4;
    let rock_at = |x: usize, y: usize| rocks.iter().position(|&r| r == (x, y));
    let step = move |s: usize, a: usize| -> (usize, f64) {
        let (x, y, mask) = decode(s);
        let off = |edge_reward: f64| (terminal, edge_reward);
        match a {
            0 if y + 1 < n => (index(x, y + 1, mask), 0.0),
            1 if x + 1 < n => (index(x + 1, y, mask), 0.0),
            2 if y > 0 => (index(x, y - 1, mask), 0.0),
            3 if x > 0 => (index(x - 1, y, mask), 0.0),
            1 => off(10.0),
            0 | 2 | 3 => off(-100.0),
            a if a == sample => match rock_at(x, y) {
                Some(i) => (
                    index(x, y, mask & !(1 << i)),
                    if mask >> i & 1 == 1 { 10.0 } else { -10.0 },
                ),
                None => off(-100.0),
            },
            _ => (s, 0.0),
        }
    };
    let start = (0..masks).map(|mask| (index(0, n / 2, mask), 1.0 / masks as f64));
    PomdpBuilder::new(states, actions, ["none", "good"])
        .discount(0.95)
        .start(start)
        .transitions_from(|s, a| {
            if s == terminal {
                vec![]
            } else {
                vec![(step(s, a).0, 1.0)]
            }
        })
        .rewards_from(|s, a| if s == terminal { 0.0 } else { step(s, a).1 })
        .observations_from(|a, s2| {
            let good = match a.checked_sub(4) {
                Some(i) if i < k && s2 != terminal => {
                    let (x, y, mask) = decode(s2);
                    let (rx, ry) = rocks[i];
                    let d = ((x as f64 - rx as f64).powi(2) + (y as f64 - ry as f64).powi(2)).sqrt();
                    let correct = 0.5 * (1.0 + (-d).exp());
                    if mask >> i & 1 == 1 { correct } else { 1.0 - correct }
                }
                _ => 0.0,
            };
            [(0, 1.0 - good), (1, good)]
        })
        .terminal(terminal)
        .build()
        .unwrap()
        .model
}

#[test]
fn the_builder_gives_the_readers_rocksample_4_4() {
    let generated = RockSampleParams::new(4, 4).build().unwrap();
    let layout = RockSampleParams::new(4, 4).check().unwrap().layout();
    let read = parse_pomdp(&write_pomdp(&generated), "rocksample-4-4.pomdp")
        .unwrap()
        .model;
    let terminal = read.state_index("terminal").unwrap();
    let read = read.with_terminal_states(&[terminal]).unwrap();
    assert_eq!(rocksample_built(4, &layout), read);
}

/// Counts the decisions it is asked for, always choosing action 0.
struct Counting(std::sync::atomic::AtomicUsize);

impl pomdp_core::Policy for Counting {
    fn action(&self, _: &pomdp_core::Belief, _: &mut dyn pomdp_core::RngCore) -> usize {
        self.0.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        0
    }

    fn name(&self) -> String {
        "counting".into()
    }
}

#[test]
fn an_episode_ends_at_a_terminal_state() {
    use pomdp_core::{EvaluationParams, evaluate};
    // From `run`, `step` pays 1 and ends in `done` with probability 1/2.
    let built = PomdpBuilder::new(["run", "done"], ["step"], ["o"])
        .discount(0.9)
        .start([(0, 1.0)])
        .transition(0, 0, 0, 0.5)
        .transition(0, 0, 1, 0.5)
        .reward(0, 0, 1.0)
        .shared_observations_from(|_| [(0, 1.0)])
        .terminal(1)
        .build()
        .unwrap();
    let policy = Counting(Default::default());
    let episodes = 4000;
    let params = EvaluationParams {
        episodes,
        horizon: 200,
        seed: 3,
    }
    .check()
    .unwrap();
    let report = evaluate(&built.model, &policy, &params).unwrap();
    // The return is sum_t 0.9^t over the steps before the end, of mean
    // 1 / (1 - 0.45).
    let expected = 1.0 / (1.0 - 0.45);
    assert!((report.mean - expected).abs() < 4.0 * report.stderr, "{report:?}");
    // An episode takes a geometric number of steps, 2 on average, not the
    // horizon's 200: 8000 decisions, within 4 standard deviations
    // (sqrt(2 * 4000) = 89).
    let decisions = policy.0.into_inner() as f64;
    assert!((decisions - 2.0 * episodes as f64).abs() < 4.0 * 89.0, "{decisions}");
}

#[test]
fn ron_keeps_the_terminal_marks_and_pomdp_text_keeps_their_encoding() {
    let built = PomdpBuilder::new(["run", "done"], ["step"], ["o"])
        .discount(0.9)
        .transition(0, 0, 1, 1.0)
        .reward(0, 0, 1.0)
        .shared_observations_from(|_| [(0, 1.0)])
        .terminal(1)
        .build()
        .unwrap();
    let ron = pomdp_core::write_ron(&built.model).unwrap();
    let back = pomdp_core::parse_ron(&ron, "m.ron").unwrap().model;
    assert_eq!(back, built.model);
    assert!(back.is_terminal(1));
    // The .POMDP form has no mark: the state reads back absorbing, unmarked.
    let text = parse_pomdp(&write_pomdp(&built.model), "m.pomdp").unwrap().model;
    assert!(!text.is_terminal(1));
    assert_eq!(text.with_terminal_states(&[1]).unwrap(), built.model);
}
