//! The whole `robc compile` work without file output (issue 12 item 2): every stage the
//! pipeline runs by default (check, derive, design with the limit-aware eps search,
//! certificate, actuator-limit check), one entry per `examples/*.rt`. Targets on the 2-core
//! reference machine: every example under 100 ms median, `f16.rt` under 5 ms
//! (docs/performance.md).

use criterion::{Criterion, criterion_group, criterion_main};
use robc::pipeline::{self, Options};
use std::hint::black_box;

fn compile(path: &str, src: &str) -> bool {
    let outcome = pipeline::run(path, src, &Options::default());
    outcome.is_ok() && outcome.certificate.is_some_and(|c| c.certified)
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("compile");
    group.sample_size(10);
    let mut paths: Vec<_> = std::fs::read_dir("examples")
        .expect("examples/ exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "rt"))
        .collect();
    paths.sort();
    for path in paths {
        let name = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("?")
            .to_string();
        let path = path.to_string_lossy().into_owned();
        let src = std::fs::read_to_string(&path).expect("example readable");
        assert!(compile(&path, &src), "{path} must compile to a certificate");
        group.bench_function(&name, |b| b.iter(|| compile(&path, black_box(&src))));
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
