//! Simulator benchmark (issue 5): the F-16 paper scenario (gusts, elevator fault, actuator
//! limits; 10 s at 1 ms output; runs at C_La = min, nominal, max) with the default
//! integrator and tolerances. Before timing, the accuracy of alpha(10 s) is checked against a
//! tight reference solution (Dormand-Prince at rtol 1e-13) and printed.
//!
//! Run: `cargo bench --bench sim`. Results: docs/performance.md.

#[path = "../tests/support/mini.rs"]
mod mini;

use criterion::{Criterion, criterion_group, criterion_main};
use robc::ir::Integrator;
use robc::sim::{self, SimOptions};
use std::hint::black_box;

fn paper(c: &mut Criterion) {
    let spec = mini::spec(mini::f16_model(), 1, vec![]);
    let sc = mini::f16_paper_scenario();
    let default = SimOptions::default();
    let tight = SimOptions {
        integrator: Some(Integrator::DormandPrince),
        rtol: 1e-13,
        atol: 1e-16,
        ..SimOptions::default()
    };
    // Dense output: Rodas4 steps past the 1 ms samples and interpolates them.
    let dense = SimOptions {
        dense_output: true,
        rtol: 1e-7,
        atol: 1e-10,
        ..SimOptions::default()
    };
    let reference = sim::simulate(&spec, &mini::F16_GAINS, &sc, &tight, &mut |_| {}).unwrap();
    for (name, opts) in [("exact stops", &default), ("dense output", &dense)] {
        let fast = sim::simulate(&spec, &mini::F16_GAINS, &sc, opts, &mut |_| {}).unwrap();
        for (a, b) in fast.runs.iter().zip(&reference.runs) {
            let (x, y) = (a.states[0].last().unwrap(), b.states[0].last().unwrap());
            println!(
                "{name}, {}: alpha(10 s) = {x:.12}, reference {y:.12}, |error| = {:.2e}; {:?}",
                a.label,
                (x - y).abs(),
                a.stats
            );
            assert!((x - y).abs() < 1e-8);
        }
    }
    for (name, opts) in [
        ("sim/f16_paper_3_runs", &default),
        ("sim/f16_paper_3_runs_dense", &dense),
    ] {
        c.bench_function(name, |b| {
            b.iter(|| sim::simulate(&spec, black_box(&mini::F16_GAINS), &sc, opts, &mut |_| {}))
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = paper
}
criterion_main!(benches);
