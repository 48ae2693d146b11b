//! POMDPX round trips of the generated benchmarks, and SARSOP's own
//! example files where the corpus holds them.

use pomdp_classic::random::RandomParams;
use pomdp_classic::rocksample::RockSampleParams;
use pomdp_classic::tiger::TigerParams;
use pomdp_core::corpus::corpus_file;
use pomdp_core::{load_model, parse_pomdp, parse_pomdpx, write_pomdp, write_pomdpx};

/// `.pomdp` -> `.pomdpx` -> `.pomdp` gives the model back, equal in every
/// name and number.
fn round_trips(model: &pomdp_core::Pomdp) {
    let flat = parse_pomdp(&write_pomdp(model), "m.pomdp").unwrap().model;
    let xml = write_pomdpx(&flat);
    let back = parse_pomdpx(&xml, "m.pomdpx").unwrap();
    assert!(back.warnings.is_empty(), "{:?}", back.warnings);
    assert_eq!(back.model, flat);
    assert_eq!(parse_pomdp(&write_pomdp(&back.model), "m.pomdp").unwrap().model, flat);
}

#[test]
fn generated_benchmarks_round_trip_through_pomdpx() {
    round_trips(&TigerParams::default().build().unwrap());
    round_trips(&RockSampleParams::new(4, 4).build().unwrap());
    for seed in 0..3 {
        let params = RandomParams {
            states: 12,
            actions: 3,
            observations: 4,
            successors: 3,
            observations_per_state: 2,
            seed,
            ..RandomParams::default()
        };
        round_trips(&params.build().unwrap());
    }
}

#[test]
fn sarsop_tiger_example_reads_as_tiger_95() {
    let Some(path) = corpus_file("Tiger.pomdpx") else {
        eprintln!("skipped: Tiger.pomdpx is not in the corpus (POMDP_CORPUS)");
        return;
    };
    let model = load_model(&path).unwrap().model;
    let tiger = TigerParams::default().build().unwrap();
    assert_eq!(
        (model.num_states(), model.num_actions(), model.num_observations()),
        (2, 3, 2)
    );
    assert_eq!(model.discount(), tiger.discount());
    for a in 0..3 {
        for s in 0..2 {
            assert_eq!(model.reward(s, a), tiger.reward(s, a), "R({s}, {a})");
            for o in 0..2 {
                assert!((model.observation(a).get(s, o) - tiger.observation(a).get(s, o)).abs() < 1e-12);
            }
        }
    }
}

#[test]
fn sarsop_rocksample_7_8_example_is_the_generated_rocksample_7_8() {
    let Some(path) = corpus_file("RockSample_7_8.pomdpx") else {
        eprintln!("skipped: RockSample_7_8.pomdpx is not in the corpus (POMDP_CORPUS)");
        return;
    };
    let x = load_model(&path).unwrap().model;
    let g = RockSampleParams::new(7, 8).build().unwrap();
    assert_eq!((x.num_states(), x.num_actions()), (50 * 256, 13));
    let f = x.state_factors().unwrap();
    assert!(f.variables()[0].fully_observed);
    // SARSOP's robot at `sIJ` is the generator's `xIyJ`; its exit value
    // `st`, with any rocks, the generator's one terminal state.
    let to_gen = |s: usize| -> usize {
        let robot = &f.variables()[0].values[f.value_of(s, 0)];
        if robot == "st" {
            return g.state_index("terminal").unwrap();
        }
        let rocks: String = (1..9)
            .map(|k| {
                if f.variables()[k].values[f.value_of(s, k)] == "good" {
                    'G'
                } else {
                    'B'
                }
            })
            .collect();
        g.state_index(&format!("x{}y{}-{rocks}", &robot[1..2], &robot[2..3]))
            .unwrap()
    };
    let good = x.observation_index("ogood").unwrap();
    for s in 0..x.num_states() {
        let gs = to_gen(s);
        if g.is_terminal(gs) {
            continue;
        }
        assert_eq!(x.start()[s], g.start()[gs]);
        for a in 0..13 {
            let (cols, probs) = x.transition(a).row(s);
            let mapped: Vec<(u32, f64)> = cols
                .iter()
                .zip(probs)
                .map(|(&c, &p)| (to_gen(c as usize) as u32, p))
                .collect();
            let (gc, gp) = g.transition(a).row(gs);
            assert_eq!(
                mapped,
                gc.iter().copied().zip(gp.iter().copied()).collect::<Vec<_>>(),
                "T({a}, {s})"
            );
            assert_eq!(x.reward(s, a), g.reward(gs, a), "R({s}, {a})");
            // The checks (actions 4 to 11) read `ogood` as `good`; SARSOP
            // prints six digits. After the other actions the observation is
            // certain in both, under different names.
            if (4..12).contains(&a) {
                let gg = g.observation_index("good").unwrap();
                assert!((x.observation(a).get(s, good) - g.observation(a).get(gs, gg)).abs() < 1e-6);
            } else {
                assert_eq!(x.observation(a).nnz(), x.num_states());
            }
        }
    }
}
