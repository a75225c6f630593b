//! The paper scenario (10 s, 1 ms output, the three C_La runs) with the generated simulator
//! (issue 6), in the two modes of the in-process simulator's bench (benches/sim.rs): exact
//! stops at every sample (Rodas4, rtol 1e-9, atol 1e-12: the settings `robc simulate` and
//! the generated CSV use) and dense output (Rodas4, rtol 1e-7, atol 1e-10). Before timing,
//! alpha(10 s) of every run is checked against a tight reference (Dormand-Prince at rtol
//! 1e-13) to 1e-8. Run: `cargo bench -p f16-controller`; results in docs/performance.md.

use criterion::{Criterion, criterion_group, criterion_main};
use f16_controller::f16::sim::{self, Method, ScenarioDef};
use std::hint::black_box;

/// alpha(10 s) of every run.
fn final_alpha(def: &ScenarioDef) -> Vec<f64> {
    let mut last = vec![0.0; def.runs.len()];
    let mut k = 0;
    let mut prev_label = def.runs[0].label;
    sim::simulate(def, &mut |run, s| {
        if run.label != prev_label {
            prev_label = run.label;
            k += 1;
        }
        last[k] = s.x[0];
    })
    .expect("no run fails");
    last
}

fn paper(c: &mut Criterion) {
    let exact = sim::scenario("paper").expect("the spec has the paper scenario");
    let mut dense = exact.clone();
    dense.settings.dense = true;
    dense.settings.rtol = 1e-7;
    dense.settings.atol = 1e-10;
    let mut tight = exact.clone();
    tight.settings.method = Method::DormandPrince;
    tight.settings.rtol = 1e-13;
    tight.settings.atol = 1e-16;
    let reference = final_alpha(&tight);
    for (name, def) in [("exact stops", &exact), ("dense output", &dense)] {
        for ((run, a), b) in def.runs.iter().zip(final_alpha(def)).zip(&reference) {
            println!(
                "{name}, {}: alpha(10 s) = {a:.12}, reference {b:.12}, |error| = {:.2e}",
                run.label,
                (a - b).abs()
            );
            assert!((a - b).abs() < 1e-8, "{name} is not accurate to 1e-8");
        }
    }
    for (id, def) in [
        ("generated/f16_paper_3_runs", &exact),
        ("generated/f16_paper_3_runs_dense", &dense),
    ] {
        c.bench_function(id, |b| {
            b.iter(|| {
                let mut last = 0.0;
                sim::simulate(black_box(def), &mut |_, s| last = s.x[0]).expect("no run fails");
                black_box(last)
            })
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = paper
}
criterion_main!(benches);
