//! Simulator benchmark (issue 5): the F-16 paper scenario (gusts, elevator fault, actuator
//! limits; 10 s at 1 ms output; runs at C_La = min, nominal, max) with the default
//! integrator and tolerances. Before timing, the accuracy of alpha(10 s) is checked against a
//! tight reference solution (Dormand-Prince at rtol 1e-13) and printed, and the CPU time
//! per iteration is printed (from /proc/self/stat, 30 iterations) next to criterion's wall
//! time, since the build machine is loaded.
//!
//! Run: `cargo bench --bench sim`. Results: docs/performance.md.

#[path = "../tests/support/cpu.rs"]
mod cpu;
#[path = "../tests/support/mini.rs"]
mod mini;
use cpu::cpu_seconds;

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
    // Stopping exactly at every 1 ms sample instead of interpolating (`--no-dense`).
    let exact = SimOptions {
        dense_output: false,
        ..SimOptions::default()
    };
    // The loosest decade of rtol that still meets 1e-8 on alpha(10 s) (about 5e-9 with
    // Rodas5P; rtol 1e-5 gives 1.2e-7): the accuracy target.
    let loose = SimOptions {
        rtol: 1e-6,
        atol: 1e-9,
        ..SimOptions::default()
    };
    let reference = sim::simulate(&spec, &mini::F16_GAINS, &sc, &tight, &mut |_| {}).unwrap();
    for (name, opts) in [
        ("default (dense output)", &default),
        ("exact stops", &exact),
        ("dense, rtol 1e-6", &loose),
    ] {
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
        ("sim/f16_paper_3_runs_exact_stops", &exact),
        ("sim/f16_paper_3_runs_rtol_1e-6", &loose),
    ] {
        if let Some(cpu) = cpu_seconds() {
            let reps = 30;
            for _ in 0..reps {
                let _ = sim::simulate(&spec, black_box(&mini::F16_GAINS), &sc, opts, &mut |_| {});
            }
            let used = cpu_seconds().unwrap_or(cpu) - cpu;
            println!(
                "{name}: CPU time {:.2} ms per iteration (3 runs)",
                1e3 * used / reps as f64
            );
        }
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
