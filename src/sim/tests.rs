//! Unit tests of the self-contained core: LU, signals, random numbers, breakpoints.

use super::core::*;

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
    let v: Vec<f64> = (0..n).map(|_| r.next_gaussian()).collect();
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
    assert_eq!(a.value(0.05 * 7.0, 0.05 * 7.0 + 0.01), values[7]);
}

#[test]
fn signals_take_their_branch_from_the_side() {
    let s = Signal::Step {
        amplitude: 2.0,
        start: 1.0,
    };
    assert_eq!(s.value(1.0, 0.99), 0.0);
    assert_eq!(s.value(1.0, 1.01), 2.0);
    let g = Signal::OneMinusCosine {
        amplitude: 10.0,
        start: 4.0,
        length: 2.0,
    };
    assert!((g.value(5.0, 5.0) - 10.0).abs() < 1e-12);
    assert_eq!(g.value(6.5, 6.5), 0.0);
    let sine = Signal::Sine {
        amplitude: 0.02,
        frequency: 0.5,
        phase: 0.0,
        start: 6.0,
        stop: 9.0,
    };
    assert!((sine.value(6.5, 6.5) - 0.02 * (0.5 * std::f64::consts::PI).sin()).abs() < 1e-15);
    assert_eq!(sine.value(9.0, 9.0), 0.0);
    let t = Signal::Table(vec![(0.0, 0.0), (1.0, 2.0), (3.0, -2.0)]);
    assert_eq!(t.value(0.5, 0.5), 1.0);
    assert_eq!(t.value(2.0, 2.0), 0.0);
    assert_eq!(t.value(5.0, 5.0), -2.0);
    // On the piece chosen by the side, the table extends linearly (smooth in a segment).
    assert_eq!(t.value(1.0, 0.5), 2.0);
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
