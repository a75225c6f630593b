//! The paper scenario (10 s, 1 ms output, the three C_La runs) with the generated simulator,
//! at the in-process simulator's default accuracy (Rodas4, rtol 1e-9, atol 1e-12; see
//! docs/performance.md). Run: `cargo bench -p f16-controller`.

use criterion::{Criterion, criterion_group, criterion_main};
use f16_controller::f16::sim;
use std::hint::black_box;

fn paper(c: &mut Criterion) {
    let def = sim::scenario("paper").expect("the spec has the paper scenario");
    c.bench_function("generated f16 paper scenario (3 runs)", |b| {
        b.iter(|| {
            let mut last = 0.0;
            sim::simulate(black_box(&def), &mut |_, s| last = s.x[0]).expect("no run fails");
            black_box(last)
        })
    });
}

criterion_group!(benches, paper);
criterion_main!(benches);
