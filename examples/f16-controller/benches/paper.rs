//! The paper scenario (10 s, 1 ms output, the three C_La runs) with the generated simulator
//! (issue 6), in two modes of the in-process simulator's bench (benches/sim.rs): the spec's
//! settings (what `robc simulate` and the generated CSV use: Rodas5P, dense output, rtol
//! 1e-8, atol 1e-11) and the loosest decade of rtol that still meets the accuracy of
//! 1e-8 on alpha(10 s) (rtol 1e-6, atol 1e-9). Before timing, alpha(10 s) of every run is
//! checked against a tight reference (Dormand-Prince at rtol 1e-13) to 1e-8, and the CPU
//! time of 50 iterations is printed next to criterion's wall time (the machine is shared).
//! Run: `cargo bench -p f16-controller`; results in docs/performance.md.

#[path = "../../../tests/support/cpu.rs"]
mod cpu;

use cpu::cpu_seconds;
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
    let spec_settings = sim::scenario("paper").expect("the spec has the paper scenario");
    let mut loose = spec_settings.clone();
    loose.settings.rtol = 1e-6;
    loose.settings.atol = 1e-9;
    let mut tight = spec_settings.clone();
    tight.settings.method = Method::DormandPrince;
    tight.settings.rtol = 1e-13;
    tight.settings.atol = 1e-16;
    let reference = final_alpha(&tight);
    for (name, def) in [("spec settings", &spec_settings), ("rtol 1e-6", &loose)] {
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
        ("generated/f16_paper_3_runs", &spec_settings),
        ("generated/f16_paper_3_runs_rtol_1e-6", &loose),
    ] {
        if let Some(cpu) = cpu_seconds() {
            let reps = 50;
            for _ in 0..reps {
                let mut last = 0.0;
                sim::simulate(black_box(def), &mut |_, s| last = s.x[0]).expect("no run fails");
                black_box(last);
            }
            let used = cpu_seconds().unwrap_or(cpu) - cpu;
            println!(
                "{id}: CPU time {:.3} ms per iteration (3 runs)",
                1e3 * used / reps as f64
            );
        }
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
