//! CAS benchmarks (docs/performance.md): the F-16 derivation of A** and the characteristic
//! polynomial + adj(sI - A) b of the shared benchmark matrices (n = 4..12), and of larger
//! ones from the same generator (n = 14, 16; three parameters).

mod matrices;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use robc::cas::charpoly_and_adj_b;
use std::hint::black_box;

fn f16_derivation(c: &mut Criterion) {
    let src = include_str!("../examples/f16.rt");
    let spec = robc::check(src).expect("f16.rt checks");
    c.bench_function(
        "derive/f16 (symbolic and numeric A**, continuity, evaluators)",
        |b| b.iter(|| robc::derive::derive(black_box(&spec)).expect("derives")),
    );
    let d = robc::derive::derive(&spec).expect("derives");
    // The algebra alone (A~, det, adj, A**) from the linearised A, b, c, as SymPy measures it.
    for (label, forms) in [
        ("constants exact", &d.numeric),
        ("constants as symbols", &d.symbolic),
    ] {
        c.bench_function(&format!("derive/f16 A** from A, b, c ({label})"), |bench| {
            bench.iter(|| {
                robc::derive::build_forms(
                    black_box(forms.a()),
                    black_box(forms.b().to_vec()),
                    black_box(forms.c().to_vec()),
                    1,
                )
            })
        });
    }
    c.bench_function("derive/f16 A** f64 evaluation", |b| {
        let mut scratch = Vec::new();
        let mut out = vec![0.0; 25];
        b.iter(|| {
            d.a_star_star_eval
                .eval_f64_into(black_box(&[2.5]), &mut scratch, &mut out)
        })
    });
    c.bench_function("derive/f16 A** interval evaluation", |b| {
        let q = [robc::cas::Interval::new(2.0, 2.5)];
        let mut scratch = Vec::new();
        let mut out = vec![robc::cas::Interval::ZERO; 25];
        b.iter(|| {
            d.a_star_star_eval
                .eval_interval_into(black_box(&q), &mut scratch, &mut out)
        })
    });
}

fn charpoly_adj(c: &mut Criterion) {
    let mut g = c.benchmark_group("charpoly+adj_b");
    for n in [4usize, 6, 8, 10, 12] {
        let (a, b) = matrices::bench_matrix(n);
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |bench, _| {
            bench.iter(|| charpoly_and_adj_b(black_box(&a), black_box(&b)))
        });
    }
    g.finish();
}

/// Growth beyond the shared matrices: n = 14, 16 in two parameters, and n = 4..16 in
/// three (the same generator, `benches/matrices.rs`).
fn charpoly_adj_scaling(c: &mut Criterion) {
    let mut g = c.benchmark_group("charpoly+adj_b scaling");
    g.sample_size(10);
    for (params, sizes) in [(2usize, &[14usize, 16][..]), (3, &[4, 8, 12, 14, 16][..])] {
        for &n in sizes {
            let (a, b) = matrices::bench_matrix_params(n, params);
            g.bench_with_input(
                BenchmarkId::new(format!("{params} params"), n),
                &n,
                |bench, _| bench.iter(|| charpoly_and_adj_b(black_box(&a), black_box(&b))),
            );
        }
    }
    g.finish();
}

criterion_group!(benches, f16_derivation, charpoly_adj, charpoly_adj_scaling);
criterion_main!(benches);
