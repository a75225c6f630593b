//! The whole parse-to-certificate compile (issue 4 item 9): check, derive, synthesise and
//! certify an example. Target for examples/f16.rt: under 20 ms (docs/performance.md).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn compile(path: &str, src: &str) -> bool {
    let Ok(spec) = robc::check(path, src) else {
        return false;
    };
    let Ok(d) = robc::derive::derive(&spec) else {
        return false;
    };
    let Ok(design) = robc::synth::design(&spec, &d) else {
        return false;
    };
    robc::verify::certify(&d, &design.gains).certified
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("compile");
    group.sample_size(20);
    for name in ["f16", "f16_auto"] {
        let path = format!("examples/{name}.rt");
        let src = std::fs::read_to_string(&path).expect("example exists");
        assert!(compile(&path, &src), "{path} must compile to a certificate");
        group.bench_function(name, |b| b.iter(|| compile(&path, black_box(&src))));
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
