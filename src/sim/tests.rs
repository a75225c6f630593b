//! Unit tests of the self-contained core: LU, signals, random numbers, breakpoints.

use super::core::*;

const STD: &Math = &Math::STD;

#[test]
fn lu_solves_random_systems() {
    let mut rng = SplitMix64::new(7);
    for n in 1..7 {
        let a: Vec<f64> = (0..n * n).map(|_| rng.next_open01() - 0.5).collect();
        let x: Vec<f64> = (0..n).map(|_| rng.next_open01() - 0.5).collect();
        let b: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|j| a[i * n + j] * x[j]).sum())
            .collect();
        let mut lu = a.clone();
        let mut piv = vec![0; n];
        assert!(lu_factor(&mut lu, n, &mut piv));
        let mut sol = b.clone();
        lu_solve(&lu, n, &piv, &mut sol);
        for i in 0..n {
            assert!((sol[i] - x[i]).abs() < 1e-9, "n={n} {sol:?} {x:?}");
        }
    }
    let mut singular = vec![1.0, 2.0, 2.0, 4.0];
    assert!(!lu_factor(&mut singular, 2, &mut [0, 0]));
}

#[test]
fn splitmix_matches_reference_sequence() {
    // First outputs of SplitMix64 with seed 0 (Vigna's reference implementation).
    let mut r = SplitMix64::new(0);
    assert_eq!(r.next_u64(), 0xE220_A839_7B1D_CDAF);
    assert_eq!(r.next_u64(), 0x6E78_9E6A_A1B9_65F4);
}

#[test]
fn gaussian_moments() {
    let mut r = SplitMix64::new(42);
    let n = 200_000;
    let v: Vec<f64> = (0..n).map(|_| r.next_gaussian(STD)).collect();
    let mean = v.iter().sum::<f64>() / n as f64;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
    assert!(mean.abs() < 0.01, "{mean}");
    assert!((var - 1.0).abs() < 0.01, "{var}");
}

#[test]
fn dryden_is_deterministic_and_has_its_variance() {
    let a = Signal::dryden(1.5, 500.0, 250.0, 9, 0.05, 4000.0);
    let b = Signal::dryden(1.5, 500.0, 250.0, 9, 0.05, 4000.0);
    let c = Signal::dryden(1.5, 500.0, 250.0, 10, 0.05, 4000.0);
    assert_eq!(a, b);
    assert_ne!(a, c);
    let Signal::Sampled { values, .. } = &a else {
        panic!("dryden is pre-sampled")
    };
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
    // sigma^2 = 2.25; tau = 2 s, 2000 correlation times: a 10% band is generous.
    assert!((var / 2.25 - 1.0).abs() < 0.1, "{var}");
    // The piecewise-linear interpolation passes through the samples.
    assert_eq!(a.value(STD, 0.05 * 7.0, 0.05 * 7.0 + 0.01), values[7]);
}

#[test]
fn signals_take_their_branch_from_the_side() {
    let s = Signal::Step {
        amplitude: 2.0,
        start: 1.0,
    };
    assert_eq!(s.value(STD, 1.0, 0.99), 0.0);
    assert_eq!(s.value(STD, 1.0, 1.01), 2.0);
    let g = Signal::OneMinusCosine {
        amplitude: 10.0,
        start: 4.0,
        length: 2.0,
    };
    assert!((g.value(STD, 5.0, 5.0) - 10.0).abs() < 1e-12);
    assert_eq!(g.value(STD, 6.5, 6.5), 0.0);
    let sine = Signal::Sine {
        amplitude: 0.02,
        frequency: 0.5,
        phase: 0.0,
        start: 6.0,
        stop: 9.0,
    };
    assert!((sine.value(STD, 6.5, 6.5) - 0.02 * (0.5 * std::f64::consts::PI).sin()).abs() < 1e-15);
    assert_eq!(sine.value(STD, 9.0, 9.0), 0.0);
    let t = Signal::Table(vec![(0.0, 0.0), (1.0, 2.0), (3.0, -2.0)]);
    assert_eq!(t.value(STD, 0.5, 0.5), 1.0);
    assert_eq!(t.value(STD, 2.0, 2.0), 0.0);
    assert_eq!(t.value(STD, 5.0, 5.0), -2.0);
    // On the piece chosen by the side, the table extends linearly (smooth in a segment).
    assert_eq!(t.value(STD, 1.0, 0.5), 2.0);
    let mut bp = Vec::new();
    t.breakpoints(&mut bp);
    assert_eq!(bp, vec![0.0, 1.0, 3.0]);
}

#[test]
fn references() {
    let r = Reference::Ramp {
        slope: 2.0,
        start: 1.0,
    };
    assert_eq!(r.value(3.0, 3.0), 4.0);
    assert_eq!(r.value(0.5, 0.5), 0.0);
    let p = Reference::Poly(vec![1.0, 2.0, 3.0]);
    assert_eq!(p.value(2.0, 2.0), 1.0 + 4.0 + 12.0);
}

#[test]
fn sample_times_hit_the_duration() {
    assert_eq!(sample_times(1.0, 0.25), vec![0.0, 0.25, 0.5, 0.75, 1.0]);
    assert_eq!(sample_times(1.0, 0.3).last(), Some(&1.0));
    assert_eq!(sample_times(10.0, 1e-3).len(), 10_001);
}

#[test]
fn core_is_self_contained_for_codegen() {
    // Code generation emits core.rs verbatim inside a module of the generated crate, so it
    // may not refer to anything outside itself.
    let src = include_str!("core.rs");
    for (no, line) in src.lines().enumerate() {
        let code = line.split("//").next().unwrap_or("");
        for banned in ["use ", "crate::", "super::", "std::", "extern crate"] {
            assert!(
                !code.contains(banned),
                "core.rs line {}: `{banned}` in {line}",
                no + 1
            );
        }
    }
}

/// The segments found the slow way, walking every sample time (as the run driver once did).
fn segments_sample_by_sample(times: &[f64], breaks: &[f64], step: f64) -> Vec<Segment> {
    let mut out = Vec::new();
    let mut b = 0;
    let mut start = 1;
    for (k, &t) in times.iter().enumerate() {
        while b < breaks.len() && breaks[b] < t - 1e-9 * step {
            out.push(Segment {
                end: breaks[b],
                at_end: None,
                inner: start..k,
            });
            start = k;
            b += 1;
        }
        let mut merged = k + 1 == times.len();
        while b < breaks.len() && breaks[b] <= t + 1e-9 * step {
            merged = true;
            b += 1;
        }
        if merged && k > 0 {
            out.push(Segment {
                end: t,
                at_end: Some(k),
                inner: start..k,
            });
            start = k + 1;
        }
    }
    out
}

#[test]
fn segments_cover_every_sample_once_and_end_at_every_breakpoint() {
    let mut rng = SplitMix64::new(11);
    for case in 0..200 {
        let step = [1e-3, 0.25, 0.3][case % 3];
        let duration = 0.5 + 3.0 * rng.next_open01();
        let times = sample_times(duration, step);
        // Breakpoints anywhere, some exactly on or within 1e-10 step of a sample time.
        let mut breaks: Vec<f64> = (0..case % 7)
            .map(|i| {
                let t = duration * rng.next_open01();
                match i % 3 {
                    0 => t,
                    1 => (t / step).round() * step,
                    _ => (t / step).round() * step + 1e-10 * step,
                }
            })
            .filter(|t| *t > 0.0 && *t < duration)
            .collect();
        breaks.sort_by(f64::total_cmp);
        breaks.dedup();
        let segs = segments(&times, &breaks, step);
        assert_eq!(
            segs,
            segments_sample_by_sample(&times, &breaks, step),
            "case {case}"
        );
        let mut next = 1;
        let mut t = 0.0;
        for s in &segs {
            assert!(s.end > t, "case {case}: segments must advance");
            assert_eq!(s.inner.start, next, "case {case}");
            for k in s.inner.clone() {
                assert!(times[k] > t && times[k] < s.end, "case {case}: sample {k}");
            }
            next = s.inner.end;
            if let Some(k) = s.at_end {
                assert_eq!((k, s.end), (next, times[k]), "case {case}");
                next += 1;
            }
            t = s.end;
        }
        assert_eq!(next, times.len(), "case {case}: every sample once");
        assert_eq!(segs.last().map(|s| s.end), times.last().copied());
        // A breakpoint within 1e-9 step of t = 0 merges into the initial sample.
        for b in breaks.iter().filter(|b| **b > 1e-9 * step) {
            let hit = segs
                .iter()
                .any(|s| s.end == *b || (s.at_end.is_some() && (s.end - b).abs() <= 1e-9 * step));
            assert!(hit, "case {case}: breakpoint {b} is no segment end");
        }
    }
}

#[test]
fn filled_signals_equal_their_values_bit_for_bit() {
    let signals = [
        Signal::Zero,
        Signal::Step {
            amplitude: 2.0,
            start: 0.3,
        },
        Signal::OneMinusCosine {
            amplitude: 10.0,
            start: 0.2,
            length: 0.5,
        },
        Signal::Sine {
            amplitude: 0.02,
            frequency: 3.0,
            phase: 0.1,
            start: 0.1,
            stop: 0.8,
        },
        Signal::Table(vec![(0.0, 1.0), (0.4, -1.0), (0.9, 2.0)]),
        Signal::dryden(1.0, 100.0, 200.0, 5, 0.01, 1.0),
    ];
    let t = sample_times(1.0, 0.01);
    for s in &signals {
        let mut out = vec![f64::NAN; 2 * t.len()];
        s.fill(STD, &t, &mut out[1..], 2);
        for (k, tk) in t.iter().enumerate() {
            assert_eq!(
                out[1 + 2 * k].to_bits(),
                s.value(STD, *tk, *tk).to_bits(),
                "{s:?} {tk}"
            );
            assert!(out[2 * k].is_nan(), "the other stride slots stay untouched");
        }
    }
    for r in [
        Reference::Step {
            amplitude: 0.05,
            start: 0.25,
        },
        Reference::Ramp {
            slope: 2.0,
            start: 0.5,
        },
        Reference::Poly(vec![1.0, -2.0, 0.5]),
    ] {
        let mut out = vec![0.0; t.len()];
        r.fill(&t, &mut out);
        for (o, tk) in out.iter().zip(&t) {
            assert_eq!(o.to_bits(), r.value(*tk, *tk).to_bits(), "{r:?} {tk}");
        }
    }
}

/// x' = -x + u on one state, for the block-sampling tests.
struct Decay;

impl Plant for Decay {
    fn n_states(&self) -> usize {
        1
    }
    fn n_disturbances(&self) -> usize {
        1
    }
    fn derivatives(&mut self, x: &[f64], u: f64, w: &[f64], dx: &mut [f64]) {
        dx[0] = -x[0] + u + w[0];
    }
    fn output(&mut self, x: &[f64], _w: &[f64]) -> f64 {
        x[0]
    }
}

fn decay_loop() -> LoopConfig {
    LoopConfig {
        order: 1,
        gains: vec![-2.0, -1.0],
        x0: vec![0.0],
        u0: 0.0,
        reference: Reference::Step {
            amplitude: 1.0,
            start: 0.0,
        },
        disturbances: vec![Signal::Step {
            amplitude: 0.5,
            start: 0.55,
        }],
        faults: vec![Fault {
            start: 0.3,
            end: 0.6,
            efficiency: 0.5,
        }],
        limits: vec![],
        sampling: None,
    }
}

#[test]
fn blocks_deliver_every_sample_in_order_with_consistent_columns() {
    let config = decay_loop();
    for dense in [true, false] {
        let settings = Settings {
            method: Method::Rodas5P,
            rtol: 1e-8,
            atol: 1e-11,
            h_max: 1.0,
            blow_up: 1e12,
            max_steps: 100_000,
            dense,
        };
        let mut next = 0;
        let mut biggest = 0;
        let mut check = |b: &Samples<'_>| {
            assert_eq!(b.first, next, "dense {dense}");
            next += b.len();
            biggest = biggest.max(b.len());
            let x: Vec<f64> = b.state(0).collect();
            let w: Vec<f64> = b.disturbance(0).collect();
            for k in 0..b.len() {
                let s = b.get(k);
                assert_eq!((s.index, s.t), (b.first + k, b.t[k]));
                assert_eq!((s.x, s.w), (&x[k..=k], &w[k..=k]));
                assert_eq!(s.error, x[k] - s.reference);
                assert_eq!(s.reference, 1.0);
                assert_eq!(w[k], if s.t >= 0.55 { 0.5 } else { 0.0 });
                let eta = if (0.3..0.6).contains(&s.t) { 0.5 } else { 1.0 };
                assert_eq!(b.efficiency[k], eta);
            }
        };
        run(&mut Decay, &config, settings, 1.0, 0.01, &mut check).unwrap();
        assert_eq!(next, 101, "dense {dense}: every sample once");
        if dense {
            assert!(
                biggest > 1,
                "dense output hands on several samples per step"
            );
        } else {
            assert_eq!(biggest, 1, "exact stops hand on one sample at a time");
        }
    }
}

#[test]
fn divergence_hands_on_the_samples_before_it() {
    let config = decay_loop();
    let mut plant = Decay;
    let mut sys = ClosedLoop::new(&mut plant, &config);
    let t = [0.1, 0.2, 0.3, 0.4];
    // Rows of (x, z); x is not finite at the third sample.
    let rows = [0.1, 0.0, 0.2, 0.0, f64::NAN, 0.0, 0.3, 0.0];
    let mut seen = Vec::new();
    let mut on = |b: &Samples<'_>| {
        seen.extend_from_slice(b.t);
        true
    };
    let err = sys.sample_block(7, &t, &rows, &mut on);
    assert_eq!(err, Err(Failure::Diverged { t: 0.3 }));
    assert_eq!(seen, [0.1, 0.2]);
    let mut none = |_: &Samples<'_>| -> bool { panic!("nothing finite to hand on") };
    let err = sys.sample_block(9, &t[2..], &rows[4..], &mut none);
    assert_eq!(err, Err(Failure::Diverged { t: 0.3 }));
}

/// The control law one state at a time (`command`, every evaluation) and block by block
/// (`command_block`, the samples) give the same bits; the efficiency is the product of the
/// faults active at each time.
#[test]
fn command_agrees_with_its_block_form_and_active_faults_multiply() {
    let mut rng = SplitMix64::new(29);
    for case in 0..100 {
        let (n, r) = (1 + case % 5, 1 + case % 3);
        let mut draw =
            |k: usize| -> Vec<f64> { (0..k).map(|_| 20.0 * rng.next_open01() - 10.0).collect() };
        let config = LoopConfig {
            gains: draw(n + r),
            x0: draw(n),
            u0: draw(1)[0],
            faults: vec![
                Fault {
                    start: 0.2,
                    end: 0.6,
                    efficiency: 0.3,
                },
                Fault {
                    start: 0.5,
                    end: 0.9,
                    efficiency: 0.7,
                },
            ],
            order: r,
            ..decay_loop()
        };
        let rows = draw(7 * (n + r));
        let mut u = vec![f64::NAN; 7];
        config.command_block(&rows, &mut u);
        for (uk, row) in u.iter().zip(rows.chunks_exact(n + r)) {
            assert_eq!(uk.to_bits(), config.command(row).to_bits(), "case {case}");
        }
        if case == 0 {
            // Faults on [0.2, 0.6) and [0.5, 0.9): none, the first, both, the second, none.
            let t = [0.1, 0.2, 0.5, 0.6, 0.9];
            let mut eta = [f64::NAN; 5];
            config.efficiency_block(&t, &mut eta);
            assert_eq!(eta, [1.0, 0.3, 0.3 * 0.7, 0.7, 1.0]);
            assert_eq!(config.efficiency(0.5), 0.3 * 0.7);
        }
    }
}
