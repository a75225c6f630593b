//! Front-end throughput: parse + check of the example specs (syntax and sema only).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn frontend(c: &mut Criterion) {
    for name in ["f16", "f16_linear", "motor_two_params"] {
        let path = format!("examples/{name}.rt");
        let src = std::fs::read_to_string(&path).expect("example exists");
        c.bench_function(&format!("check {name}"), |b| {
            b.iter(|| robc::check(black_box(&src)).is_ok())
        });
    }
}

criterion_group!(benches, frontend);
criterion_main!(benches);
