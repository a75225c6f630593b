//! Sampled-data certificate tests against independent computations (issue 13 item 6): the
//! discretisation against nalgebra's Pade matrix exponential, the spectral radius against a
//! closed loop built step by step from the controller's update (not from the block formula),
//! and the largest certified period against a bisection on a dense grid of that closed loop.
//! The plant is the F-16 of method.md section 7 written out in f64 (verify's test fixture).

use super::*;
use crate::verify::tests::{Affine, f16, f16_box, names};
use nalgebra::DMatrix;

/// The test plant's A~ is affine in q: its derivative along q_p is the constant A_p.
impl SampledPlant for Affine {
    fn enclose_derivative(
        &self,
        _q: &IntervalBox,
        p: usize,
    ) -> Option<(Vec<Vec<Interval>>, Vec<Interval>)> {
        let a = self.a1[p]
            .iter()
            .map(|row| row.iter().map(|&x| Interval::around(x)).collect())
            .collect();
        Some((a, vec![Interval::ZERO; self.b.len()]))
    }
}

/// The paper's gains (method.md section 7) and examples/f16_auto.rt's design.
const PAPER: [f64; 4] = [4450.0, 2250.0, 0.0, -300.0];
const AUTO: [f64; 4] = [6.11565, 4.66021, 2.13677, -2.13677];

/// A, b, c of the F-16 at C_La (r = 1: A~ = [[0, c], [0, A]], b~ = [0; b]), read off A~
/// directly.
fn abc(cla: f64) -> (DMatrix<f64>, Vec<f64>, Vec<f64>) {
    let (at, bt) = f16().eval(&[cla]);
    let a = DMatrix::from_fn(3, 3, |i, j| at[1 + i][1 + j]);
    (a, bt[1..].to_vec(), at[0][1..].to_vec())
}

/// (Phi, Gamma) by nalgebra's Pade exponential of [[A, b], [0, 0]] h.
fn pade(a: &DMatrix<f64>, b: &[f64], h: f64) -> (DMatrix<f64>, Vec<f64>) {
    let n = b.len();
    let x = DMatrix::from_fn(n + 1, n + 1, |i, j| {
        if i == n {
            0.0
        } else if j == n {
            b[i] * h
        } else {
            a[(i, j)] * h
        }
    });
    let e = x.exp();
    (
        DMatrix::from_fn(n, n, |i, j| e[(i, j)]),
        (0..n).map(|i| e[(i, n)]).collect(),
    )
}

/// The discrete closed loop, column by column: one sample period of the loop as it runs
/// (measure, integrate e with the exact chain of the generated controller, command, hold)
/// applied to each unit vector of the state [x, z_prev, v_prev]. r = 1 here.
fn independent_loop(gains: &[f64], cla: f64, h: f64, delay: usize) -> DMatrix<f64> {
    let (a, b, c) = abc(cla);
    let (phi, gamma) = pade(&a, &b, h);
    let dim = 4 + delay;
    let step = |s: &[f64]| -> Vec<f64> {
        let x = &s[..3];
        let y: f64 = c.iter().zip(x).map(|(ci, xi)| ci * xi).sum();
        let z = s[3] + h * y;
        let u = gains[0] * z + gains[1] * x[0] + gains[2] * x[1] + gains[3] * x[2];
        let applied = if delay == 0 { u } else { s[4] };
        let mut next: Vec<f64> = (0..3)
            .map(|i| (0..3).map(|j| phi[(i, j)] * x[j]).sum::<f64>() + gamma[i] * applied)
            .collect();
        next.push(z);
        if delay == 1 {
            next.push(u);
        }
        next
    };
    let mut m = DMatrix::zeros(dim, dim);
    for j in 0..dim {
        let mut e = vec![0.0; dim];
        e[j] = 1.0;
        for (i, v) in step(&e).into_iter().enumerate() {
            m[(i, j)] = v;
        }
    }
    m
}

fn independent_radius(gains: &[f64], cla: f64, h: f64, delay: usize) -> f64 {
    independent_loop(gains, cla, h, delay)
        .complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max)
}

fn dense_grid() -> Vec<f64> {
    (0..=450).map(|k| 1.5 + 4.5 * k as f64 / 450.0).collect()
}

/// The first period at which the independent loop is unstable somewhere on the dense grid
/// (bisection to 1e-6 relative inside a bracket found by doubling).
fn dense_critical_period(gains: &[f64], delay: usize) -> f64 {
    let grid = dense_grid();
    let stable = |h: f64| {
        grid.iter()
            .all(|&q| independent_radius(gains, q, h, delay) < 1.0)
    };
    let mut lo = 1e-6;
    assert!(stable(lo));
    let mut hi = 2.0 * lo;
    while stable(hi) {
        lo = hi;
        hi *= 2.0;
    }
    while hi - lo > 1e-6 * lo {
        let mid = 0.5 * (lo + hi);
        if stable(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

fn timing(h: f64, delay: usize) -> Timing {
    Timing { period: h, delay }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]

    #[test]
    fn discretisation_matches_nalgebras_pade_exponential(cla in 1.5f64..6.0, lh in -5.0f64..-0.5) {
        let h = 10f64.powf(lh);
        let (a, b, _) = abc(cla);
        let (phi, gamma) = pade(&a, &b, h);
        let flat: Vec<f64> = (0..9).map(|k| a[(k / 3, k % 3)]).collect();
        let (p2, g2) = discretise(&flat, &b, h);
        for k in 0..9 {
            let want = phi[(k / 3, k % 3)];
            proptest::prop_assert!((p2[k] - want).abs() <= 1e-12 * want.abs().max(1e-3), "Phi[{}]: {} vs {}", k, p2[k], want);
        }
        for i in 0..3 {
            proptest::prop_assert!((g2[i] - gamma[i]).abs() <= 1e-12 * gamma[i].abs().max(1e-6 * h), "Gamma[{}]: {} vs {}", i, g2[i], gamma[i]);
        }
    }

    #[test]
    fn interval_discretisation_encloses_every_point_of_its_box(
        lo in 1.5f64..5.9, w in 1e-6f64..0.1, t in 0.0f64..1.0, lh in -5.0f64..-1.0
    ) {
        let h = 10f64.powf(lh);
        let hi = (lo + w).min(6.0);
        let q = IntervalBox::new(vec![Interval::new(lo, hi)]);
        let (at, bt) = f16().enclose(&q).unwrap();
        let (a, b, _) = split(&at, &bt, 1);
        let (phi, gamma) = discretise_interval(&a, &b, h).unwrap();
        let point = lo + t * (hi - lo);
        let (am, bm, _) = abc(point);
        let (pp, gp) = pade(&am, &bm, h);
        // The enclosure is rigorous; the Pade value carries its own rounding (1e-14 relative).
        let inside = |iv: Interval, v: f64| {
            let slack = 1e-14 * v.abs() + 1e-300;
            iv.lo - slack <= v && v <= iv.hi + slack
        };
        for k in 0..9 {
            proptest::prop_assert!(inside(phi[k], pp[(k / 3, k % 3)]), "Phi[{}] = {} not in {}", k, pp[(k / 3, k % 3)], phi[k]);
        }
        for i in 0..3 {
            proptest::prop_assert!(inside(gamma[i], gp[i]), "Gamma[{}] = {} not in {}", i, gp[i], gamma[i]);
        }
    }
}

/// Bounds of any sign and magnitude, with zeros, subnormals and infinities.
fn any_bound() -> impl proptest::strategy::Strategy<Value = f64> {
    use proptest::prelude::*;
    prop_oneof![
        3 => (-1074i32..1024, 0u64..(1u64 << 52), any::<bool>()).prop_map(|(e, m, neg)| {
            let x = (1.0 + m as f64 / (1u64 << 52) as f64) * 2f64.powi(e);
            if neg { -x } else { x }
        }),
        1 => proptest::sample::select(vec![0.0, -0.0, 5e-324, -5e-324, 1.0, f64::MAX, f64::INFINITY, f64::NEG_INFINITY]),
    ]
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(2000))]

    #[test]
    fn interval_div_int_is_the_general_quotient_bit_for_bit(a in any_bound(), b in any_bound(), k in 1u32..50) {
        let x = Interval::new(a, b);
        let (got, want) = (x.div_int(k), x / Interval::point(f64::from(k)));
        proptest::prop_assert!(
            got.lo.to_bits() == want.lo.to_bits() && got.hi.to_bits() == want.hi.to_bits(),
            "{} / {}: {} vs {}", x, k, got, want
        );
    }

    #[test]
    fn expm_plan_chooses_the_degree_of_the_tail_bound(lnorm in -12.0f64..8.0) {
        let norm = 10f64.powf(lnorm);
        // The plan as it was: taylor_tail recomputed from scratch for every degree.
        let mut s = 0u32;
        let mut theta = norm;
        while theta > 0.5 && s < 1000 {
            theta *= 0.5;
            s += 1;
        }
        let mut k = 1u32;
        while k < 40 && taylor_tail(Interval::point(theta), k).hi > 5.4e-20 {
            k += 1;
        }
        proptest::prop_assert_eq!(expm_plan(norm), (s, k));
    }
}

/// Products that skip exact zeros give the same bits as the full sums, in intervals and
/// in dual numbers (the augmented matrices have a zero last row and zero derivatives).
#[test]
fn matrix_products_skip_exact_zeros_without_changing_a_bit() {
    let n = 4;
    let iv = |k: usize| {
        if k.is_multiple_of(3) {
            Interval::ZERO
        } else {
            Interval::new(0.1 * k as f64 - 0.7, 0.13 * k as f64 - 0.5)
        }
    };
    let a: Vec<Interval> = (0..n * n).map(iv).collect();
    let b: Vec<Interval> = (0..n * n).map(|k| iv(k + 1)).collect();
    let mut out = vec![Interval::ZERO; n * n];
    mat_mul_into(&a, &b, n, &mut out);
    for i in 0..n {
        for j in 0..n {
            let full = (0..n).fold(Interval::ZERO, |acc, k| acc + a[i * n + k] * b[k * n + j]);
            assert_eq!(out[i * n + j], full, "({i}, {j})");
        }
    }
    // Some with both parts 0, some with one.
    let dual = |k: usize| Dual {
        v: iv(k),
        d: [if k.is_multiple_of(2) {
            iv(k)
        } else {
            iv(k + 2)
        }],
    };
    let da: Vec<Dual> = (0..n * n).map(dual).collect();
    let db: Vec<Dual> = (0..n * n).map(|k| dual(k + 1)).collect();
    let mut dout = vec![Dual::constant(0.0); n * n];
    mat_mul_into(&da, &db, n, &mut dout);
    for i in 0..n {
        for j in 0..n {
            let full = (0..n).fold(Dual::constant(0.0), |acc, k| {
                acc + da[i * n + k] * db[k * n + j]
            });
            assert_eq!(dout[i * n + j], full, "({i}, {j})");
        }
    }
}

#[test]
fn point_enclosures_are_tight() {
    let q = IntervalBox::new(vec![Interval::point(1.5)]);
    let (at, bt) = f16().enclose(&q).unwrap();
    let (a, b, _) = split(&at, &bt, 1);
    let (phi, gamma) = discretise_interval(&a, &b, 1e-3).unwrap();
    for v in phi.iter().chain(&gamma) {
        assert!(v.width() <= 1e-14 * v.mag().max(1e-3), "{v}");
    }
}

#[test]
fn the_papers_gains_diverge_at_1_khz() {
    // Issue 13: a worst discrete spectral radius near 5 over C_La in [1.5, 6].
    let q = f16_box();
    let (rho, at, _) = worst_radius(&f16(), 1, &PAPER, timing(1e-3, 0), &q, 65);
    assert!((rho - 4.962458).abs() < 1e-5, "{rho}");
    assert_eq!(at, vec![1.5]);
    assert!((rho - independent_radius(&PAPER, 1.5, 1e-3, 0)).abs() < 1e-9);
    let c = verify(
        &f16(),
        1,
        &PAPER,
        Some(timing(1e-3, 1)),
        &q,
        &names(),
        &Options::default(),
    );
    assert!(!c.certified);
    match &c.proof {
        Some(SampledProof::Counterexample { radius, .. }) => assert!(*radius > 2.4, "{radius}"),
        other => panic!("expected a counterexample, got {other:?}"),
    }
}

#[test]
fn spectral_radius_agrees_with_the_independent_loop_on_a_dense_grid() {
    let q = f16_box();
    for (gains, h) in [(&PAPER, 3e-4), (&PAPER, 1e-4), (&AUTO, 1e-3), (&AUTO, 0.04)] {
        for delay in [0, 1] {
            let t = timing(h, delay);
            let mut dense_max = 0.0f64;
            for cla in dense_grid() {
                let mine = spectral_radius(&closed_loop_at(&f16(), 1, gains, t, &[cla]));
                let theirs = independent_radius(gains, cla, h, delay);
                assert!(
                    (mine - theirs).abs() <= 1e-9 * theirs.max(1.0),
                    "{gains:?} h {h} delay {delay} C_La {cla}: {mine} vs {theirs}"
                );
                dense_max = dense_max.max(theirs);
            }
            let (worst, _, _) = worst_radius(&f16(), 1, gains, t, &q, 65);
            assert!(
                worst >= dense_max - 1e-9 && worst <= dense_max + 1e-6,
                "{gains:?} h {h} delay {delay}: worst {worst}, dense grid {dense_max}"
            );
        }
    }
}

#[test]
fn largest_certified_period_is_just_below_a_dense_grid_bisection() {
    // Issue 13's independent figures: the paper's gains need a period below about 0.33 ms
    // (delay 0) and 0.17 ms (delay 1); f16_auto's stay stable to tens of milliseconds.
    let q = f16_box();
    let cases = [
        (&PAPER, 0, 3.333e-4),
        (&PAPER, 1, 1.669e-4),
        (&AUTO, 0, 4.643e-2),
        (&AUTO, 1, 2.185e-2),
    ];
    for (gains, delay, expected) in cases {
        let search = max_certified_period(&f16(), 1, gains, delay, &q, None, &Options::default());
        let proven = search.certified.expect("a certified period");
        let dense = dense_critical_period(gains, delay);
        assert!(
            (dense / expected - 1.0).abs() < 1e-3,
            "dense {dense} vs {expected}"
        );
        assert!(
            proven <= dense && proven >= 0.95 * dense,
            "{gains:?} delay {delay}: proven {proven}, dense-grid bisection {dense}"
        );
        let unstable = search.unstable.expect("an unstable period");
        assert!(unstable >= dense * (1.0 - 1e-3), "{unstable} vs {dense}");
        // Proven at the reported value, and the independent loop agrees it is stable there.
        assert!(matches!(
            prove(
                &f16(),
                1,
                gains,
                timing(proven, delay),
                &q,
                &Options::default()
            ),
            SampledProof::Proven { .. }
        ));
    }
}

#[test]
fn f16_autos_gains_are_certified_at_1_khz_with_and_without_delay() {
    for delay in [0, 1] {
        let c = verify(
            &f16(),
            1,
            &AUTO,
            Some(timing(1e-3, delay)),
            &f16_box(),
            &names(),
            &Options::default(),
        );
        assert!(c.certified, "{c:?}");
        let rho = c.worst_spectral_radius.unwrap();
        // exp(-1.198 h) at the continuous worst case, to first order.
        assert!(rho < 1.0 && rho > 0.998, "{rho}");
        assert!(c.max_certified_period().unwrap() > 0.02);
    }
}

#[test]
fn charpoly_and_routh_agree_with_eigenvalues() {
    // [[1, 2], [3, 4]]: x^2 - 5 x - 2.
    let c = charpoly(&[1.0, 2.0, 3.0, 4.0], 2);
    assert_eq!(c, vec![1.0, -5.0, -2.0]);
    // A 3 x 3 against nalgebra's eigenvalues: the coefficients are the elementary symmetric
    // functions of the eigenvalues (up to sign).
    let a = [0.5, -1.0, 2.0, 0.25, -3.0, 1.0, 4.0, 0.0, -1.5];
    let c = charpoly(&a, 3);
    let eig = DMatrix::from_row_slice(3, 3, &a).complex_eigenvalues();
    let sum: f64 = eig.iter().map(|z| z.re).sum();
    let prod = eig
        .iter()
        .fold(nalgebra::Complex::new(1.0, 0.0), |acc, z| acc * z);
    assert!(
        (c[1] + sum).abs() < 1e-12 && (c[3] + prod.re).abs() < 1e-12,
        "{c:?}"
    );
    // Routh: (s + 1)(s + 2)(s + 3) is Hurwitz, s^3 + s^2 + s + 2 is not.
    assert!(
        routh_column(&[1.0, 6.0, 11.0, 6.0])
            .iter()
            .all(|&v| v > 0.0)
    );
    assert!(!routh_column(&[1.0, 1.0, 1.0, 2.0]).iter().all(|&v| v > 0.0));
}

#[test]
fn schur_conditions_agree_with_the_spectral_radius() {
    // Delta = M - I for M a rotation by 0.1 rad scaled by 0.99 (Schur) and 1.01 (not), and a
    // real M with an eigenvalue just beyond -1.
    let rot = |s: f64| {
        let (c, sn) = (0.1f64.cos() * s, 0.1f64.sin() * s);
        vec![c - 1.0, -sn, sn, c - 1.0]
    };
    assert!(schur_conditions(&rot(0.99), 2).iter().all(|&v| v > 0.0));
    assert!(!schur_conditions(&rot(1.01), 2).iter().all(|&v| v > 0.0));
    let flip = [-2.01, 0.0, 0.0, -0.5];
    assert!(!schur_conditions(&flip, 2).iter().all(|&v| v > 0.0));
    let inside = [-1.99, 0.3, 0.0, -0.5];
    assert!(schur_conditions(&inside, 2).iter().all(|&v| v > 0.0));
}

#[test]
fn radius_text_never_rounds_a_stable_radius_to_one() {
    assert_eq!(radius_text(0.9999981), "0.999998");
    assert_eq!(radius_text(0.9999995), "1 - 5.000e-7");
    assert_eq!(radius_text(1.0000042), "1 + 4.200e-6");
    assert_eq!(radius_text(4.962458), "4.96246");
    assert_eq!(radius_text(1.0), "1");
}

/// Interval coefficients around a polynomial with random real and complex roots (highest
/// power first), widened by a relative amount per coefficient.
fn widened_polynomial(roots: &[(f64, f64)], widths: &[f64]) -> Vec<Interval> {
    let mut p = vec![1.0f64];
    let mut times = |factor: &[f64]| {
        let mut next = vec![0.0; p.len() + factor.len() - 1];
        for (i, a) in p.iter().enumerate() {
            for (j, b) in factor.iter().enumerate() {
                next[i + j] += a * b;
            }
        }
        p = next;
    };
    for &(re, im) in roots {
        if im == 0.0 {
            times(&[1.0, -re]);
        } else {
            times(&[1.0, -2.0 * re, re * re + im * im]);
        }
    }
    p.iter()
        .zip(widths.iter().cycle())
        .map(|(&c, &w)| Interval::new(c - w * c.abs(), c + w * c.abs()))
        .collect()
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(400))]

    /// The interval Routh test of the four Kharitonov polynomials never claims more than the
    /// exact rational one, and on coefficient boxes well inside the Hurwitz region (roots
    /// left of -0.1 widened by at most 1e-6) it claims the same.
    #[test]
    fn interval_kharitonov_agrees_with_the_exact_test(
        roots in proptest::collection::vec((-5.0f64..2.0, proptest::prop_oneof![proptest::strategy::Just(0.0), 0.1f64..4.0]), 1..4),
        widths in proptest::collection::vec(0.0f64..0.3, 1..7),
    ) {
        let coefs = widened_polynomial(&roots, &widths);
        let fast = kharitonov(&coefs);
        let exact = crate::verify::kharitonov_hurwitz(&coefs);
        proptest::prop_assert!(!fast || exact, "interval test claims {:?}", coefs);
        if roots.iter().all(|r| r.0 < -0.1) {
            let tight = widened_polynomial(&roots, &[1e-6]);
            proptest::prop_assert!(kharitonov(&tight), "stable {:?} not proven", tight);
        }
    }
}

#[test]
fn kharitonov_rejects_what_is_not_hurwitz_for_every_coefficient() {
    // s^2 + [0.5, 1] s + 1 is Hurwitz for every coefficient; s^2 + [-0.1, 1] s + 1 is not.
    let p = |lo: f64| {
        vec![
            Interval::point(1.0),
            Interval::new(lo, 1.0),
            Interval::point(1.0),
        ]
    };
    assert!(kharitonov(&p(0.5)));
    assert!(!kharitonov(&p(-0.1)));
    // s^3 + s^2 + s + [0.5, 1.5]: the Routh condition a1 a2 > a3 fails at the top end.
    let cubic = [1.0, 1.0, 1.0].map(Interval::point);
    let mut c = cubic.to_vec();
    c.push(Interval::new(0.5, 1.5));
    assert!(!kharitonov(&c));
    c[3] = Interval::new(0.5, 0.99);
    assert!(kharitonov(&c));
    // An enclosure that does not exclude a zero leading coefficient proves nothing.
    assert!(!kharitonov(&[
        Interval::new(-1e-9, 1.0),
        Interval::point(1.0)
    ]));
}

/// examples/motor_two_params.rt written out by hand: x~ = [e, omega, i], uncertain J and bf
/// entering as bf / J and 1 / J (A~ = [[0, c], [0, A]], c = [1, 0]).
struct Motor;

const MOTOR_GAINS: [f64; 3] = [
    -3.119060335851154,
    -1.6673288474010948,
    -0.10779867947551752,
];

impl Motor {
    const K: f64 = 0.01;
    const L: f64 = 0.5;
    fn q_box() -> IntervalBox {
        IntervalBox::new(vec![Interval::new(0.005, 0.02), Interval::new(0.05, 0.2)])
    }
}

impl ClosedLoopPlant for Motor {
    fn dim(&self) -> usize {
        3
    }
    fn eval(&self, q: &[f64]) -> (Vec<Vec<f64>>, Vec<f64>) {
        let (j, bf) = (q[0], q[1]);
        let a = vec![
            vec![0.0, 1.0, 0.0],
            vec![0.0, -bf / j, Motor::K / j],
            vec![0.0, -Motor::K / Motor::L, -1.0 / Motor::L],
        ];
        (a, vec![0.0, 0.0, 1.0 / Motor::L])
    }
    fn enclose(&self, q: &IntervalBox) -> Option<(Vec<Vec<Interval>>, Vec<Interval>)> {
        let (j, bf) = (q.0[0], q.0[1]);
        let p = Interval::point;
        let a = vec![
            vec![p(0.0), p(1.0), p(0.0)],
            vec![p(0.0), -(bf / j), p(Motor::K) / j],
            vec![p(0.0), p(-Motor::K / Motor::L), p(-1.0 / Motor::L)],
        ];
        Some((a, vec![p(0.0), p(0.0), p(1.0 / Motor::L)]))
    }
}

impl SampledPlant for Motor {
    fn enclose_derivative(&self, q: &IntervalBox, p: usize) -> Option<Derivative> {
        let (j, bf) = (q.0[0], q.0[1]);
        let z = Interval::ZERO;
        let mut a = vec![vec![z; 3]; 3];
        if p == 0 {
            // d(-bf / J)/dJ = bf / J^2, d(K / J)/dJ = -K / J^2.
            a[1][1] = bf / (j * j);
            a[1][2] = -(Interval::point(Motor::K) / (j * j));
        } else {
            a[1][1] = -(Interval::point(1.0) / j);
        }
        Some((a, vec![z; 3]))
    }
}

/// The unpaced proof for the motor at `fraction` of its screened stable edge, with at most
/// `max_boxes` boxes: the outcome and the boxes examined.
fn motor_proof(fraction: f64, max_boxes: usize) -> (SampledProof, usize) {
    let q = Motor::q_box();
    let search = max_certified_period(&Motor, 1, &MOTOR_GAINS, 0, &q, None, &Options::default());
    let edge = search.unstable.expect("an unstable period");
    let opts = Options {
        max_boxes,
        ..Options::default()
    };
    let h = fraction * edge;
    prove_counted(&Motor, 1, &MOTOR_GAINS, timing(h, 0), &q, &opts, false)
}

/// The Kharitonov test on the coefficients of q(w) settles boxes the Routh array's interval
/// conditions could not: the motor's loop at a tenth of its stable edge is proven over Q in
/// 125 boxes (213 before the affine enclosure), where the Routh conditions alone needed
/// about 4,200.
#[test]
fn the_coefficient_test_proves_in_few_boxes() {
    let (proof, boxes) = motor_proof(0.1, 600);
    assert!(
        matches!(proof, SampledProof::Proven { .. }),
        "{proof:?} after {boxes} boxes"
    );
}

/// A paced proof that cannot settle a period gives up after [`PACE_AFTER`] boxes instead of
/// spending its budget, and one that is on its way to a proof is not stopped. The motor's
/// loop near its stable edge is the first kind (its proof needs about 19,600 boxes); at 40 %
/// of the edge it is the second (about 1,200).
#[test]
fn a_paced_proof_gives_up_early_only_when_it_is_hopeless() {
    let q = Motor::q_box();
    let opts = Options {
        max_boxes: 3000,
        ..Options::default()
    };
    let search = max_certified_period(&Motor, 1, &MOTOR_GAINS, 0, &q, None, &Options::default());
    let edge = search.unstable.expect("an unstable period");
    let near_edge = timing(0.99 * edge, 0);
    let (paced, paced_boxes) = prove_counted(&Motor, 1, &MOTOR_GAINS, near_edge, &q, &opts, true);
    let (full, full_boxes) = prove_counted(&Motor, 1, &MOTOR_GAINS, near_edge, &q, &opts, false);
    assert!(matches!(paced, SampledProof::Undecided { .. }), "{paced:?}");
    assert!(matches!(full, SampledProof::Undecided { .. }), "{full:?}");
    // It judges at the first unproven box from PACE_AFTER on.
    assert!(
        (PACE_AFTER..PACE_AFTER + 20).contains(&paced_boxes),
        "{paced:?}"
    );
    assert!(full_boxes >= opts.max_boxes, "{full_boxes}");
    let inside = timing(0.4 * edge, 0);
    let unpaced = prove_counted(&Motor, 1, &MOTOR_GAINS, inside, &q, &opts, false);
    assert!(
        matches!(unpaced.0, SampledProof::Proven { .. }),
        "{unpaced:?}"
    );
    assert!(unpaced.1 > PACE_AFTER, "{unpaced:?}");
    assert_eq!(
        prove_counted(&Motor, 1, &MOTOR_GAINS, inside, &q, &opts, true),
        unpaced
    );
    // The search spent its first proof's budget on nothing, so it reports what it proved
    // at shorter periods, all of them below the edge.
    let certified = search.certified.expect("a certified period");
    assert!(certified < 0.99 * edge, "{certified} vs {edge}");
}

/// Without a declared rate the certificate still reports a worst spectral radius (issue 13
/// item 2): the one at the largest certified period, below 1 (the loop is proven Schur
/// stable there), at least the maximum of the independent discretisation (a Padé
/// exponential) on a dense grid of C_La, and at a point of Q.
#[test]
fn without_a_rate_the_worst_radius_is_reported_at_the_largest_certified_period() {
    for gains in [&PAPER, &AUTO] {
        let c = verify(
            &f16(),
            1,
            gains,
            None,
            &f16_box(),
            &names(),
            &Options::default(),
        );
        let h = c.max_certified_period().expect("a period is certified");
        let rho = c.worst_spectral_radius.expect("reported at that period");
        assert!(rho < 1.0, "{gains:?}: {rho} at {h}");
        let dense = dense_grid()
            .into_iter()
            .map(|cla| independent_radius(gains, cla, h, 0))
            .fold(0.0f64, f64::max);
        assert!(
            rho >= dense - 1e-9 && rho <= dense + 1e-6,
            "{gains:?}: reported {rho}, dense grid {dense} at {h}"
        );
        assert!((1.5..=6.0).contains(&c.worst_at[0]), "{:?}", c.worst_at);
        let report = report(&c);
        assert!(
            report.contains("worst discrete spectral radius"),
            "{report}"
        );
    }
}

/// The JSON section of a failed and an undecided proof, field for field as the documents
/// have it (issue 15 item 4: the view layer keeps the JSON the same; the snapshots in
/// tests/json_documents.rs cover the proven case).
#[test]
fn the_sampled_json_of_a_counterexample_and_an_undecided_proof() {
    let mut c = verify(
        &f16(),
        1,
        &PAPER,
        Some(timing(1e-3, 0)),
        &f16_box(),
        &names(),
        &Options::default(),
    );
    let Some(SampledProof::Counterexample { q, radius }) = c.proof.clone() else {
        panic!("the paper's gains diverge at 1 kHz: {:?}", c.proof);
    };
    let rho = c.worst_spectral_radius.unwrap();
    let num = |x: f64| serde_json::Number::from_f64(x).map_or(serde_json::Value::Null, Into::into);
    let opt = |x: Option<f64>| x.map_or(serde_json::Value::Null, num);
    let want = serde_json::json!({
        "period": 1e-3,
        "delay": 0,
        "certified": false,
        "worst_spectral_radius": rho,
        "worst_at": {"CLa": c.worst_at[0]},
        "max_certified_period": opt(c.search.certified),
        "unstable_period": opt(c.search.unstable),
        "proof": {"result": "counterexample", "at": {"CLa": q[0]}, "radius": radius},
    });
    assert_eq!(to_json(&c), want);
    c.proof = Some(SampledProof::Undecided {
        q: vec![2.0],
        reason: "the box budget is spent".into(),
    });
    let mut want = want;
    want["proof"] = serde_json::json!({
        "result": "undecided", "at": {"CLa": 2.0}, "reason": "the box budget is spent"
    });
    assert_eq!(to_json(&c), want);
    // Without a rate and without a certified period, every optional field is null.
    c.timing = None;
    c.proof = None;
    c.worst_spectral_radius = None;
    c.search.certified = None;
    let j = to_json(&c);
    for field in [
        "period",
        "certified",
        "worst_spectral_radius",
        "worst_at",
        "max_certified_period",
        "proof",
    ] {
        assert!(j[field].is_null(), "{field}: {j}");
    }
}

/// The proof halves each unproven box along the parameter whose slope terms widen the
/// coefficients of q(w) most, not along the relatively widest side: for the
/// motor, whose loop depends on J far more than on bf near its edge, the proof at half the
/// stable edge needs about 40 % fewer boxes (5,913; relative bisection: 9,531).
#[test]
fn bisection_follows_the_widest_slope_term() {
    let (proof, boxes) = motor_proof(0.5, 100_000);
    assert!(matches!(proof, SampledProof::Proven { .. }), "{proof:?}");
    assert!(boxes < 6_500, "{boxes} boxes");
}

/// Delta / h is Delta divided by h (the F-16 at several C_La, periods and both designs),
/// and as h goes to 0 its characteristic polynomial is the continuous loop's,
/// det(sI - A~ - b~ f), computed independently by nalgebra's determinant at several s.
#[test]
fn delta_over_h_is_delta_divided_by_h_and_tends_to_the_continuous_loop() {
    let plant = f16();
    for gains in [PAPER, AUTO] {
        for cla in [1.5, 3.5, 6.0] {
            let (at, bt) = plant.eval(&[cla]);
            for h in [1e-5, 1e-3, 2e-2] {
                let full = delta::<f64>(&at, &bt, 1, &gains, timing(h, 0)).unwrap();
                let over = delta_over_h::<f64>(&at, &bt, 1, &gains, h, 0).unwrap();
                let scale = full.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                for (f, o) in full.iter().zip(&over) {
                    assert!(
                        (f - o * h).abs() <= 1e-12 * scale,
                        "{f} against {o} h at h = {h}"
                    );
                }
                assert!(delta_over_h::<f64>(&at, &bt, 1, &gains, h, 1).is_none());
            }
            assert_limit_is_the_continuous_loop(&at, &bt, 1, &gains, "examples/f16.rt");
        }
    }
}

/// det(lambda I - Delta / h) at h = 1e-10 against nalgebra's det(sI - A~ - b~ f) at several s.
fn assert_limit_is_the_continuous_loop(
    at: &[Vec<f64>],
    bt: &[f64],
    r: usize,
    gains: &[f64],
    label: &str,
) {
    let n = bt.len();
    let d = delta_over_h::<f64>(at, bt, r, gains, 1e-10, 0).unwrap();
    let p = charpoly(&d, n);
    for s in [-2.0, 0.3, 1.7, 5.0] {
        let cl = DMatrix::from_fn(n, n, |i, j| {
            let e = if i == j { s } else { 0.0 };
            e - at[i][j] - bt[i] * gains[j]
        });
        let direct = cl.determinant();
        let horner = p.iter().fold(0.0, |acc, c| acc * s + c);
        assert!(
            (direct - horner).abs() <= 1e-6 * direct.abs().max(1.0),
            "{label} at s = {s}: {direct} against {horner}"
        );
    }
}

/// The same limit for r = 2 and r = 3 (examples/ramp_satellite.rt, and a triple
/// integrator chain): the integrator chain's rows of Delta / h tend to the continuous chain.
#[test]
fn delta_over_h_tends_to_the_continuous_loop_for_every_order() {
    let triple = "model t {\n uncertain p in [1, 2]\n state x\n state v\n input u\n \
                  output x\n A = [[0, 1], [-p, -1]]\n b = [0, 1]\n}\n\
                  design { track x order 3 }\n";
    let ramp = std::fs::read_to_string("examples/ramp_satellite.rt").unwrap();
    for (path, src) in [
        ("examples/ramp_satellite.rt", ramp.as_str()),
        ("triple.rt", triple),
    ] {
        let c = crate::compile(path, src).unwrap();
        let plant = DerivedSampledPlant::new(&c.derivation);
        let (r, gains) = (c.derivation.r, &c.design.gains);
        assert!(r >= 2, "{path}: r = {r}");
        let q = c.derivation.q_box();
        for point in [q.midpoint(), q.0.iter().map(|s| s.lo).collect()] {
            let (at, bt) = plant.eval(&point);
            assert_limit_is_the_continuous_loop(&at, &bt, r, gains, path);
        }
    }
}

/// An example compiled, with its screened stable edge (no delay).
fn compiled_with_edge(path: &str) -> (crate::Compilation, f64) {
    let src = std::fs::read_to_string(path).unwrap();
    let c = crate::compile(path, &src).unwrap();
    let edge = c.sampled.search.unstable.expect("an unstable period");
    (c, edge)
}

/// The enclosure of Q(v)'s coefficients for short periods holds Q at every point tried of
/// every box tried (two_mass, three parameters, boxes of several sizes at 0.1 %, 1 % and 10 %
/// of the edge), and at short periods one coefficient (the one whose interval computation
/// cancels) is far narrower than the interval computation's; the others are as wide as the
/// coefficients really vary on the box.
#[test]
fn the_short_period_enclosure_holds_every_point_and_is_narrow() {
    let mut narrower = 0;
    for path in [
        "examples/two_mass.rt",
        "examples/motor_two_params.rt",
        "examples/maglev.rt",
    ] {
        let narrow = short_period_enclosures_hold(path);
        if path == "examples/two_mass.rt" {
            narrower = narrow;
        }
    }
    assert_eq!(
        narrower, 6,
        "a coefficient is ten times narrower at every short period"
    );
}

/// Uniform numbers in [0, 1) from SplitMix64, reproducible from `seed`.
fn splitmix(mut state: u64) -> impl FnMut() -> f64 {
    move || {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The sides of a sub-box of `q` of relative size `size` at a random place.
fn sub_box(q: &IntervalBox, size: f64, uniform: &mut impl FnMut() -> f64) -> Vec<Interval> {
    q.0.iter()
        .map(|side| {
            let w = (side.hi - side.lo) * size;
            let lo = side.lo + (side.hi - side.lo - w) * uniform();
            Interval::new(lo, lo + w)
        })
        .collect()
}

/// The coefficients of q(w) in f64 at 20 random points of the box `sides`, with the points.
fn w_at_random_points(
    plant: &DerivedSampledPlant,
    sides: &[Interval],
    r: usize,
    gains: &[f64],
    t: Timing,
    uniform: &mut impl FnMut() -> f64,
) -> Vec<(Vec<f64>, Vec<f64>)> {
    (0..20)
        .map(|_| {
            let point: Vec<f64> = sides
                .iter()
                .map(|s| s.lo + (s.hi - s.lo) * uniform())
                .collect();
            let (af, bf) = plant.eval(&point);
            let w = w_polynomial(&delta::<f64>(&af, &bf, r, gains, t).unwrap(), plant.dim());
            (point, w)
        })
        .collect()
}

/// The containment check of [`the_short_period_enclosure_holds_every_point_and_is_narrow`]
/// on one example; returns at how many boxes of the two shortest periods a coefficient is
/// ten times narrower than the interval computation's.
fn short_period_enclosures_hold(path: &str) -> usize {
    let (c, edge) = compiled_with_edge(path);
    let plant = DerivedSampledPlant::new(&c.derivation);
    let (r, gains) = (c.derivation.r, &c.design.gains);
    let q = c.derivation.q_box();
    let m = plant.dim();
    let entire = vec![Interval::ENTIRE; m + 1];
    let mut uniform = splitmix(0x9e37_79b9_7f4a_7c15);
    let mut narrower = 0;
    for fraction in [0.001, 0.01, 0.1] {
        let h = fraction * edge;
        let t = timing(h, 0);
        for size in [1.0, 0.25, 0.05] {
            let sides = sub_box(&q, size, &mut uniform);
            let bx = IntervalBox::new(sides.clone());
            let (at, bt) = plant.enclose(&bx).unwrap();
            let coefs =
                short_period_coefficients(&plant, r, gains, t, &at, &bt, &bx, &entire, &entire)
                    .expect("an enclosure");
            let natural = w_polynomial(&delta(&at, &bt, r, gains, t).unwrap(), m);
            for (point, w) in w_at_random_points(&plant, &sides, r, gains, t, &mut uniform) {
                for (j, (wj, cj)) in w.iter().zip(&coefs).enumerate() {
                    let value = wj / crate::numeric::math::powi(h, j as i32);
                    let slack = 1e-9 * value.abs() + 1e-12;
                    assert!(
                        cj.lo - slack <= value && value <= cj.hi + slack,
                        "{path}: Q_{j} = {value} outside {cj:?} at {point:?}, h = {h}"
                    );
                }
            }
            // Where the interval computation cancels (two_mass: the coefficient of v), the
            // continuous coefficient's exact form is far narrower.
            if fraction <= 0.01 {
                let best = (0..=m)
                    .map(|j| {
                        let hj = crate::numeric::math::powi(h, j as i32);
                        (coefs[j].hi - coefs[j].lo) * hj / (natural[j].hi - natural[j].lo)
                    })
                    .fold(f64::INFINITY, f64::min);
                if best < 0.1 {
                    narrower += 1;
                }
            }
        }
    }
    narrower
}

/// [`DerivedSampledPlant`] without its continuous coefficients.
struct WithoutCoefficients<'a>(&'a DerivedSampledPlant<'a>);

impl ClosedLoopPlant for WithoutCoefficients<'_> {
    fn dim(&self) -> usize {
        self.0.dim()
    }
    fn eval(&self, q: &[f64]) -> (Vec<Vec<f64>>, Vec<f64>) {
        self.0.eval(q)
    }
    fn enclose(&self, q: &IntervalBox) -> Option<(Vec<Vec<Interval>>, Vec<Interval>)> {
        self.0.enclose(q)
    }
}

impl SampledPlant for WithoutCoefficients<'_> {
    fn enclose_derivative(&self, q: &IntervalBox, p: usize) -> Option<Derivative> {
        self.0.enclose_derivative(q, p)
    }
    fn enclose_derivatives(&self, q: &IntervalBox) -> Option<Vec<Derivative>> {
        self.0.enclose_derivatives(q)
    }
}

/// two_mass's loop at a thousandth of its stable edge: the proof for short periods settles
/// it in about 60 boxes, where without it the proof needed about 2,800.
#[test]
fn the_short_period_proof_settles_two_mass_in_few_boxes() {
    let (c, edge) = compiled_with_edge("examples/two_mass.rt");
    let plant = DerivedSampledPlant::new(&c.derivation);
    let (r, gains) = (c.derivation.r, &c.design.gains);
    let q = c.derivation.q_box();
    let opts = Options {
        max_boxes: 400,
        ..Options::default()
    };
    let t = timing(0.001 * edge, 0);
    let (with, boxes) = prove_counted(&plant, r, gains, t, &q, &opts, false);
    assert!(
        matches!(with, SampledProof::Proven { .. }),
        "{with:?} after {boxes} boxes"
    );
    let without = WithoutCoefficients(&plant);
    let (alone, _) = prove_counted(&without, r, gains, t, &q, &opts, false);
    assert!(!matches!(alone, SampledProof::Proven { .. }), "{alone:?}");
}

/// The affine enclosure of q(w) (first-order Taylor models through the discretisation)
/// settles boxes the natural and mean-value enclosures could not: the motor's loop at 40 %
/// of its stable edge is proven in about 1,200 boxes (3,479 without it) and at 80 % in about
/// 6,600 (undecided after 20,000 without it); and the period search, with the budget the
/// first proof leaves, certifies at least 40 % of the edge (10 % before).
#[test]
fn the_affine_enclosure_proves_the_motor_near_its_edge() {
    for (fraction, max_boxes) in [(0.4, 1500), (0.8, 8000)] {
        let (proof, boxes) = motor_proof(fraction, max_boxes);
        assert!(
            matches!(proof, SampledProof::Proven { .. }),
            "{fraction}: {proof:?} after {boxes} boxes"
        );
    }
    let q = Motor::q_box();
    let search = max_certified_period(&Motor, 1, &MOTOR_GAINS, 0, &q, None, &Options::default());
    let edge = search.unstable.expect("an unstable period");
    let certified = search.certified.expect("a certified period");
    assert!(
        (0.39 * edge..0.99 * edge).contains(&certified),
        "{certified} vs {edge}"
    );
}

/// A form in affine arithmetic from arbitrary parts (two parameters).
fn affine_form(c: f64, l0: f64, l1: f64, e: f64) -> AffineForm<2> {
    AffineForm::new(c, [l0, l1], e)
}

/// Whether `outer` holds `inner`, up to a relative 1e-12 for the rounding of the check's
/// own interval operations.
fn holds(outer: Interval, inner: Interval) -> bool {
    let slack = 1e-12 * (inner.lo.abs().max(inner.hi.abs()) + 1.0);
    outer.lo - slack <= inner.lo && inner.hi <= outer.hi + slack
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(3000))]

    /// Every operation of [`AffineForm`] holds, at every point eps of the parameters, every
    /// result of the operation on the numbers its operands stand for there (the interval
    /// operation on their values at eps, whose error terms are independent), and its range
    /// holds it at every point.
    #[test]
    fn affine_operations_hold_their_results_at_every_point(
        x in (-1e3f64..1e3, -10f64..10.0, -10f64..10.0, 0f64..1.0),
        y in (-1e3f64..1e3, -10f64..10.0, -10f64..10.0, 0f64..1.0),
        eps in (-1f64..=1.0, -1f64..=1.0),
        k in 1u32..40,
        tail in 0f64..1.0,
    ) {
        let (a, b) = (affine_form(x.0, x.1, x.2, x.3), affine_form(y.0, y.1, y.2, y.3));
        let eps = [eps.0, eps.1];
        let (av, bv) = (a.at(&eps), b.at(&eps));
        for (name, got, want) in [
            ("+", a + b, av + bv),
            ("-", a - b, av - bv),
            ("*", a * b, av * bv),
            ("/k", a.div_int(k), av.div_int(k)),
            ("/", a.div(b), av / bv),
            ("tail", a.with_tail(tail, &[]), av + Interval::new(-tail, tail)),
        ] {
            if want.is_nan() || !want.lo.is_finite() || !want.hi.is_finite() {
                continue;
            }
            proptest::prop_assert!(holds(got.at(&eps), want), "{} at {:?}: {:?} vs {}", name, eps, got, want);
            proptest::prop_assert!(holds(got.range(), got.at(&eps)), "{} range", name);
        }
    }
}

/// What [`affine_w_polynomial`] takes of a box: A~ and b~ enclosed at its centre and their
/// derivatives enclosed over it.
fn affine_inputs(
    plant: &DerivedSampledPlant,
    bx: &IntervalBox,
) -> (Vec<Vec<Interval>>, Vec<Interval>, Vec<Derivative>) {
    let centre = IntervalBox::new(bx.midpoint().into_iter().map(Interval::point).collect());
    let (ac, bc) = plant.enclose(&centre).unwrap();
    (ac, bc, plant.enclose_derivatives(bx).unwrap())
}

/// The affine enclosure of q(w)'s coefficients holds q at every point tried of every box
/// tried (two_mass with three parameters, motor_two_params and maglev, boxes of several sizes,
/// periods from a tenth of the edge to just below it), and on the small boxes, where the
/// proof spends its time, it is narrower than the natural interval enclosure in most
/// coefficients of every box.
#[test]
fn the_affine_enclosure_holds_every_point_and_is_narrow() {
    for path in [
        "examples/two_mass.rt",
        "examples/motor_two_params.rt",
        "examples/maglev.rt",
    ] {
        let (c, edge) = compiled_with_edge(path);
        let plant = DerivedSampledPlant::new(&c.derivation);
        let (r, gains) = (c.derivation.r, &c.design.gains);
        let q = c.derivation.q_box();
        let m = plant.dim();
        let mut uniform = splitmix(0x2545_f491_4f6c_dd1d);
        for fraction in [0.1, 0.5, 0.99] {
            let t = timing(fraction * edge, 0);
            for size in [1.0, 0.25, 0.02] {
                let sides = sub_box(&q, size, &mut uniform);
                let bx = IntervalBox::new(sides.clone());
                let (ac, bc, derivs) = affine_inputs(&plant, &bx);
                let Some(coefs) = affine_w_polynomial(&ac, &bc, &derivs, &bx, r, gains, t, m)
                else {
                    // No finite enclosure claims nothing; only the whole box may be that wide.
                    assert!(size == 1.0, "{path}: no enclosure on a box of size {size}");
                    continue;
                };
                for (point, w) in w_at_random_points(&plant, &sides, r, gains, t, &mut uniform) {
                    for (j, (wj, cj)) in w.iter().zip(&coefs).enumerate() {
                        let slack = 1e-9 * wj.abs() + 1e-300;
                        assert!(
                            cj.lo - slack <= *wj && *wj <= cj.hi + slack,
                            "{path}: q_{j} = {wj} outside {cj:?} at {point:?}, h = {}",
                            t.period
                        );
                    }
                }
                if size < 0.05 {
                    let (at, bt) = plant.enclose(&bx).unwrap();
                    let natural = w_polynomial(&delta(&at, &bt, r, gains, t).unwrap(), m);
                    let narrower = coefs
                        .iter()
                        .zip(&natural)
                        .filter(|(a, n)| a.hi - a.lo < n.hi - n.lo)
                        .count();
                    assert!(
                        2 * narrower > m + 1,
                        "{path} at {fraction} of the edge: narrower in {narrower} of {}",
                        m + 1
                    );
                }
            }
        }
    }
}

/// A form with more symbols than parameters gives the same bits (the WebAssembly build runs
/// [`AFFINE_PARAMS`] symbols for every spec): motor_two_params' two parameters and two_mass'
/// three, on boxes of several sizes and periods up to just below the edge.
#[test]
fn affine_forms_with_spare_symbols_give_the_same_bits() {
    for path in ["examples/motor_two_params.rt", "examples/two_mass.rt"] {
        let (c, edge) = compiled_with_edge(path);
        let plant = DerivedSampledPlant::new(&c.derivation);
        let (r, gains) = (c.derivation.r, &c.design.gains);
        let q = c.derivation.q_box();
        let m = plant.dim();
        let mut uniform = splitmix(0x0123_4567_89ab_cdef);
        let mut compared = 0;
        for fraction in [0.01, 0.4, 0.99] {
            let t = timing(fraction * edge, 0);
            for size in [1.0, 0.1, 0.01] {
                let bx = IntervalBox::new(sub_box(&q, size, &mut uniform));
                let (ac, bc, derivs) = affine_inputs(&plant, &bx);
                let args = (&ac[..], &bc[..], &derivs[..], &bx, r, &gains[..], t, m);
                let spare = affine_coefficients::<AFFINE_PARAMS>(args);
                let exact = match derivs.len() {
                    2 => affine_coefficients::<2>(args),
                    _ => affine_coefficients::<3>(args),
                };
                let bits = |w: &Option<Vec<Interval>>| -> Option<Vec<(u64, u64)>> {
                    w.as_ref()
                        .map(|w| w.iter().map(|v| (v.lo.to_bits(), v.hi.to_bits())).collect())
                };
                assert_eq!(
                    bits(&spare),
                    bits(&exact),
                    "{path} at {fraction}, size {size}"
                );
                compared += usize::from(exact.is_some());
            }
        }
        assert!(compared >= 6, "{path}: only {compared} finite enclosures");
    }
}
