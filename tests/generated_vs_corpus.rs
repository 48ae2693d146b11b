//! Models generated in code agree with the published files of the same
//! problems, where the corpus is available.

use pomdp_core::corpus::corpus_file;
use pomdp_core::{Pomdp, load_model};

/// Largest absolute difference between two models of the same shape, over
/// every transition, observation, reward and start entry; `None` when the
/// names or the discount differ.
fn max_difference(a: &Pomdp, b: &Pomdp) -> Option<f64> {
    if a.states() != b.states() || a.actions() != b.actions() || a.observations() != b.observations() {
        return None;
    }
    if a.discount() != b.discount() {
        return None;
    }
    let (ns, na, no) = (a.num_states(), a.num_actions(), a.num_observations());
    let mut d: f64 = a
        .start()
        .iter()
        .zip(b.start())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    for act in 0..na {
        for s in 0..ns {
            d = d.max((a.reward(s, act) - b.reward(s, act)).abs());
            for s2 in 0..ns {
                d = d.max((a.transition(act).get(s, s2) - b.transition(act).get(s, s2)).abs());
            }
            for o in 0..no {
                d = d.max((a.observation(act).get(s, o) - b.observation(act).get(s, o)).abs());
            }
        }
    }
    Some(d)
}

#[test]
fn generated_tiger_equals_tiger_95() {
    let Some(path) = corpus_file("tiger.95.POMDP") else {
        println!("corpus not found (set POMDP_CORPUS); skipping");
        return;
    };
    let file = load_model(&path).unwrap().model;
    let generated = pomdp_classic::tiger::TigerParams::default().build().unwrap();
    // 1 - 0.85 is 0.15000000000000002 in floating point; the file says 0.15.
    let d = max_difference(&file, &generated).expect("same names and discount");
    assert!(d < 1e-15, "largest difference {d}");
}

/// A written `.pomdp` file of each generated model reads back to the same
/// model (the writer prints every probability exactly).
#[test]
fn generated_models_round_trip_through_pomdp_files() {
    let models = [
        ("tiger", pomdp_classic::tiger::TigerParams::default().build().unwrap()),
        ("tag", pomdp_classic::tag::TagParams::default().build().unwrap()),
        (
            "rocksample[4,4]",
            pomdp_classic::rocksample::RockSampleParams::new(4, 4).build().unwrap(),
        ),
        (
            "rocksample[3,2], seeded layout",
            pomdp_classic::rocksample::RockSampleParams::new(3, 2).build().unwrap(),
        ),
        (
            "random 40 x 3 x 5",
            pomdp_classic::random::RandomParams {
                states: 40,
                actions: 3,
                observations: 5,
                ..Default::default()
            }
            .build()
            .unwrap(),
        ),
    ];
    for (name, model) in models {
        let text = pomdp_core::write_pomdp(&model);
        let back = pomdp_core::parse_pomdp(&text, name).unwrap().model;
        let d = max_difference(&model, &back).unwrap_or_else(|| panic!("{name}: names or discount differ"));
        assert!(d == 0.0, "{name}: largest difference {d}");
    }
}

#[test]
fn generated_tag_equals_the_corpus_tag_avoid_file_but_four_opponent_rows() {
    let Some(path) = corpus_file("sarsop-TagAvoid.pomdp") else {
        println!("corpus not found (set POMDP_CORPUS); skipping");
        return;
    };
    let file = load_model(&path).unwrap().model;
    let tag = pomdp_classic::tag::TagParams::default().build().unwrap();
    assert_eq!(file.states(), tag.states());
    assert_eq!(file.actions(), tag.actions());
    assert_eq!(file.observations(), tag.observations());
    assert_eq!(file.discount(), tag.discount());
    // The file prints the start's 1/841 as 0.00118906.
    let start = file
        .start()
        .iter()
        .zip(tag.start())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(start < 1e-8, "start differs by {start}");
    let mut differing = Vec::new();
    for a in 0..5 {
        for s in 0..870 {
            assert_eq!(file.reward(s, a), tag.reward(s, a), "R({s}, {a})");
            for o in 0..30 {
                assert_eq!(
                    file.observation(a).get(s, o),
                    tag.observation(a).get(s, o),
                    "O({a}, {s}, {o})"
                );
            }
            let d: f64 = (0..870)
                .map(|s2| (file.transition(a).get(s, s2) - tag.transition(a).get(s, s2)).abs())
                .sum();
            if d > 1e-5 {
                differing.push((a, s / 30, s % 30));
            }
        }
    }
    // Where the file's generator departs from the published rule: the
    // opponent's moves with (robot, opponent) in cells (19, 19), (25, 23),
    // (27, 24) and (27, 27), after each of the four moves (docs/benchmarks.md).
    let expected: Vec<(usize, usize, usize)> = (0..4)
        .flat_map(|a| [(a, 19, 19), (a, 25, 23), (a, 27, 24), (a, 27, 27)])
        .collect();
    assert_eq!(differing, expected);
}
