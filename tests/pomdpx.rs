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
