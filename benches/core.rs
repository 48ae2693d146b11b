//! pomdp-core benchmarks: parsing TagAvoid and single belief updates.
//!
//! Run with `cargo bench --bench core`. The TagAvoid benchmarks need the
//! shared corpus (`POMDP_CORPUS` or `../shared/pomdp-files`); without it
//! they are skipped with a note.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use pomdp_core::corpus::corpus_file;
use pomdp_core::{Belief, BeliefUpdater, parse_pomdp};

fn tag_avoid(c: &mut Criterion) {
    let Some(path) = corpus_file("sarsop-TagAvoid.pomdp") else {
        eprintln!("corpus not found: skipping the TagAvoid benchmarks");
        return;
    };
    let text = std::fs::read_to_string(&path).expect("the corpus file is readable");
    c.bench_function("parse sarsop-TagAvoid.pomdp", |b| {
        b.iter(|| parse_pomdp(black_box(&text), "TagAvoid").expect("TagAvoid parses"))
    });

    let model = parse_pomdp(&text, "TagAvoid").expect("TagAvoid parses").model;
    let mut updater = BeliefUpdater::new(&model);
    let start = model.start_belief();
    let north = model.action_index("North").expect("TagAvoid has North");
    // An observation that is possible after North from the start belief.
    let probs = updater.observation_probabilities(&start, north);
    let obs = (0..probs.len())
        .max_by(|&a, &b| probs[a].total_cmp(&probs[b]))
        .unwrap_or(0);
    c.bench_function("belief update TagAvoid, uniform start (841 nonzeros)", |b| {
        b.iter(|| {
            updater
                .update(black_box(&start), north, obs)
                .expect("possible observation")
        })
    });

    // Five states that share the robot cell of state 0's observation.
    let picked: Vec<usize> = (0..model.num_states())
        .filter(|&s| model.observation(north).get(s, obs) > 0.0)
        .take(5)
        .collect();
    let sparse = Belief::from_sparse(model.num_states(), picked.iter().map(|&s| (s, 0.2))).expect("valid belief");
    let probs = updater.observation_probabilities(&sparse, north);
    let obs5 = (0..probs.len())
        .max_by(|&a, &b| probs[a].total_cmp(&probs[b]))
        .unwrap_or(0);
    c.bench_function("belief update TagAvoid, 5 nonzeros", |b| {
        b.iter(|| {
            updater
                .update(black_box(&sparse), north, obs5)
                .expect("possible observation")
        })
    });
}

fn tiger(c: &mut Criterion) {
    let model = pomdp_classic::tiger::TigerParams::default()
        .build()
        .expect("Tiger builds");
    let mut updater = BeliefUpdater::new(&model);
    let start = model.start_belief();
    c.bench_function("belief update Tiger", |b| {
        b.iter(|| updater.update(black_box(&start), 0, 0).expect("possible observation"))
    });
}

criterion_group!(benches, tag_avoid, tiger);
criterion_main!(benches);
