//! Building the classic benchmark models in code: RockSample[7,8]
//! (12 545 states, to be built in under 1 s) and Tag (870 states).
//! Run with `cargo bench --bench classic`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use pomdp_classic::rocksample::RockSampleParams;
use pomdp_classic::tag::TagParams;

fn build(c: &mut Criterion) {
    let mut group = c.benchmark_group("classic models");
    group.sample_size(10);
    let rs78 = RockSampleParams::new(7, 8);
    group.bench_function("build RockSample[7,8]", |b| {
        b.iter(|| black_box(&rs78).build().expect("RockSample[7,8] builds"))
    });
    group.bench_function("build Tag", |b| {
        b.iter(|| black_box(TagParams::default()).build().expect("Tag builds"))
    });
    group.finish();
}

criterion_group!(benches, build);
criterion_main!(benches);
