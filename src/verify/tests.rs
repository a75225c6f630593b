//! Verification tests on hand-built plants (the F-16 of method.md section 7 written out in
//! f64 here, independently of synth's fixtures).

use super::*;

/// A~(q) = A0 + sum_p q_p A_p, b~ constant: uncertain parameters entering affinely.
pub(super) struct Affine {
    pub(super) a0: Vec<Vec<f64>>,
    pub(super) a1: Vec<Vec<Vec<f64>>>,
    pub(super) b: Vec<f64>,
}

impl ClosedLoopPlant for Affine {
    fn dim(&self) -> usize {
        self.b.len()
    }
    fn eval(&self, q: &[f64]) -> (Vec<Vec<f64>>, Vec<f64>) {
        let mut a = self.a0.clone();
        for (ap, qp) in self.a1.iter().zip(q) {
            for (row, rp) in a.iter_mut().zip(ap) {
                for (x, y) in row.iter_mut().zip(rp) {
                    *x += qp * y;
                }
            }
        }
        (a, self.b.clone())
    }
    fn enclose(&self, q: &IntervalBox) -> Option<(Vec<Vec<Interval>>, Vec<Interval>)> {
        let iv = |x: f64| {
            if x == 0.0 || x.fract() == 0.0 {
                Interval::point(x)
            } else {
                Interval::around(x)
            }
        };
        let mut a: Vec<Vec<Interval>> = self
            .a0
            .iter()
            .map(|r| r.iter().map(|&x| iv(x)).collect())
            .collect();
        for (ap, qp) in self.a1.iter().zip(&q.0) {
            for (row, rp) in a.iter_mut().zip(ap) {
                for (x, &y) in row.iter_mut().zip(rp) {
                    if y != 0.0 {
                        *x = *x + *qp * iv(y);
                    }
                }
            }
        }
        Some((a, self.b.iter().map(|&x| iv(x)).collect()))
    }
}

/// The F-16 short period with r = 1: x~ = [e, alpha', q', de'] (method.md sections 2, 7).
pub(super) fn f16() -> Affine {
    let (rho, s, cbar, m, u, iyy) = (0.65381, 27.87899, 3.450336, 9530.302, 284.4, 73046.53);
    let (clq, clde, cma, cmq, cmde) = (3.162, 0.55, 0.1146, -2.382, -0.6933);
    let z = 0.0;
    let a0 = vec![
        vec![z, 1.0, z, z],
        vec![
            z,
            z,
            1.0 - cbar * clq * rho * s / (2.0 * m),
            -clde * rho * s * u / (2.0 * m),
        ],
        vec![
            z,
            cbar * cma * rho * s * u * u / (2.0 * iyy),
            cbar * cbar * cmq * rho * s * u / (4.0 * iyy),
            cbar * cmde * rho * s * u * u / (2.0 * iyy),
        ],
        vec![z, z, z, -20.0],
    ];
    let mut a1 = vec![vec![z; 4]; 4];
    a1[1][1] = -rho * s * u / (2.0 * m);
    Affine {
        a0,
        a1: vec![a1],
        b: vec![z, z, z, 20.0],
    }
}

pub(super) fn f16_box() -> IntervalBox {
    IntervalBox::new(vec![Interval::new(1.5, 6.0)])
}

pub(super) fn names() -> Vec<String> {
    vec!["CLa".to_string()]
}

#[test]
fn the_papers_gains_are_certified_but_barely() {
    let c = verify(
        &f16(),
        &[4450.0, 2250.0, 0.0, -300.0],
        &f16_box(),
        &names(),
        &Options::default(),
    );
    assert!(c.certified, "{}", report(&c));
    // method.md section 7: slowest poles -0.0019 +- 13.3j at CLa = 1.5, damping ~1.5e-4.
    assert!(
        (c.worst_spectral_abscissa + 0.0019).abs() < 1e-4,
        "{}",
        report(&c)
    );
    assert_eq!(c.worst_at, vec![1.5]);
    assert!(c.min_damping_ratio > 1.0e-4 && c.min_damping_ratio < 2.0e-4);
    let e = eigenvalues(&f16(), &[4450.0, 2250.0, 0.0, -300.0], &[3.0]);
    let sa = e.iter().map(|x| x.0).fold(f64::NEG_INFINITY, f64::max);
    assert!((sa + 0.203).abs() < 2e-3, "CLa = 3: {sa}");
    let json = to_json(&c);
    assert_eq!(json["certified"], serde_json::json!(true));
    assert_eq!(json["worst_at"]["CLa"], serde_json::json!(1.5));
}

#[test]
fn a_gain_that_destabilises_part_of_q_gets_a_counterexample() {
    // eps_2 far beyond its region: f = [(1 + 0.9 - 0.5)/0.0004, 0.9/0.0004, 0, -0.5/0.0004]
    let f = [3500.0, 2250.0, 0.0, -1250.0];
    let c = verify(&f16(), &f, &f16_box(), &names(), &Options::default());
    assert!(!c.certified);
    match &c.proof {
        Proof::Counterexample { q, abscissa, .. } => {
            assert!(*abscissa > 0.0);
            let e = eigenvalues(&f16(), &f, q);
            assert!(e.iter().any(|x| x.0 > 0.0));
        }
        other => panic!("expected a counterexample, got {other:?}"),
    }
    assert_eq!(
        to_diagnostic(&c, crate::diag::Span::new(0, 1))
            .unwrap()
            .code,
        "E0408"
    );
}

#[test]
fn kharitonov_and_routh_agree_with_known_polynomials() {
    assert!(routh_hurwitz_exact(&[1.0, 10.0, 35.0, 50.0, 24.0])); // (s+1)(s+2)(s+3)(s+4)
    assert!(!routh_hurwitz_exact(&[1.0, 1.0, 1.0, 2.0]));
    assert!(!routh_hurwitz_exact(&[1.0, 0.0, 1.0])); // s^2 + 1: marginal
    assert!(routh_hurwitz_exact(&[2.0, 3.0]));
    // s^3 + a s^2 + b s + c: Hurwitz iff ab > c; the box a in [2, 3], b in [2, 3], c in [1, 3.9]
    // has the worst vertex a = b = 2, c = 3.9 (4 > 3.9): Hurwitz; c up to 4.1 is not.
    let iv = |a, b| Interval::new(a, b);
    assert!(kharitonov_hurwitz(&[
        Interval::ONE,
        iv(2.0, 3.0),
        iv(2.0, 3.0),
        iv(1.0, 3.9)
    ]));
    assert!(!kharitonov_hurwitz(&[
        Interval::ONE,
        iv(2.0, 3.0),
        iv(2.0, 3.0),
        iv(1.0, 4.1)
    ]));
}

#[test]
fn interval_charpoly_encloses_the_exact_one() {
    // [[1, 2], [3, 4]]: s^2 - 5 s - 2
    let m = vec![
        vec![Interval::point(1.0), Interval::point(2.0)],
        vec![Interval::point(3.0), Interval::point(4.0)],
    ];
    let c = charpoly_interval(&m);
    assert!(c[1].contains(-5.0) && c[2].contains(-2.0));
    assert!(c[1].width() < 1e-12 && c[2].width() < 1e-12);
    // With feedback b f = [0; 1] [1, 1]: M = [[1, 2], [4, 5]], s^2 - 6 s - 3.
    let b = [Interval::ZERO, Interval::ONE];
    let f = [Interval::ONE, Interval::ONE];
    let c = closed_loop_charpoly_interval(&m, &b, &f);
    assert!(c[1].contains(-6.0) && c[2].contains(-3.0), "{c:?}");
}

proptest::proptest! {
    #[test]
    fn routh_agrees_with_eigenvalues(roots in proptest::collection::vec((-5.0f64..5.0, 0.0f64..3.0), 1..4)) {
        // real-coefficient polynomial from conjugate pairs (re +- im j)
        let mut p = vec![1.0];
        for &(re, im) in &roots {
            let q = [1.0, -2.0 * re, re * re + im * im];
            let mut out = vec![0.0; p.len() + 2];
            for (i, a) in p.iter().enumerate() {
                for (j, b) in q.iter().enumerate() {
                    out[i + j] += a * b;
                }
            }
            p = out;
        }
        let stable = roots.iter().all(|r| r.0 < -1e-6);
        let unstable = roots.iter().any(|r| r.0 > 1e-6);
        if stable || unstable {
            proptest::prop_assert_eq!(routh_hurwitz_exact(&p), stable);
        }
    }
}

#[test]
fn a_two_parameter_design_from_synth_is_certified_on_the_whole_box() {
    use crate::synth::tests as fx;
    // Mass-spring-damper, k in [1, 4], c in [0.5, 2]; x~ = [e, x', v'].
    let a = fx::a_star_star_poly2(&fx::spring_plant, 2);
    let basis = fx::Monomials2 {
        degree: 2,
        names: ["k".into(), "c".into()],
    };
    let params = fx::spring_params();
    let p = crate::synth::Problem {
        a_star_star: &a,
        basis: &basis,
        params: &params,
        order: 1,
        states: vec!["x".into(), "v".into()],
        output: "x".into(),
        span: crate::diag::Span::new(0, 1),
        work: Default::default(),
    };
    let opts = fx::design_options(None, crate::ir::EpsChoice::Optimise);
    let d = crate::synth::synthesise(&p, &opts).expect("solvable");
    let z = 0.0;
    let plant = Affine {
        a0: vec![vec![z, 1.0, z], vec![z, z, 1.0], vec![z, z, z]],
        a1: vec![
            vec![vec![z; 3], vec![z; 3], vec![z, -1.0, z]],
            vec![vec![z; 3], vec![z; 3], vec![z, z, -1.0]],
        ],
        b: vec![z, z, 1.0],
    };
    let q = IntervalBox::new(vec![Interval::new(1.0, 4.0), Interval::new(0.5, 2.0)]);
    let names = vec!["k".to_string(), "c".to_string()];
    let c = verify(&plant, &d.gains, &q, &names, &Options::default());
    assert!(c.certified, "{}", report(&c));
    // The sweep and the synthesis estimate agree on the margin (different code paths).
    assert!(
        (c.worst_spectral_abscissa - d.margin).abs() <= 0.05 * d.margin.abs(),
        "{} vs {}",
        c.worst_spectral_abscissa,
        d.margin
    );
    // A gain scaled to positive feedback is caught.
    let bad: Vec<f64> = d.gains.iter().map(|g| -g).collect();
    assert!(!verify(&plant, &bad, &q, &names, &Options::default()).certified);
}

/// A plant whose f64 evaluation lies (as a badly conditioned eigenvalue solver would):
/// `eval` returns an unstable matrix, `exact` and `enclose` the true, stable one.
struct Lying {
    truth: Affine,
}

impl ClosedLoopPlant for Lying {
    fn dim(&self) -> usize {
        self.truth.dim()
    }
    fn eval(&self, q: &[f64]) -> (Vec<Vec<f64>>, Vec<f64>) {
        let (mut a, b) = self.truth.eval(q);
        // A wrong sign on the diagonal: an eigenvalue near +10 in f64.
        a[0][0] = 10.0;
        (a, b)
    }
    fn enclose(&self, q: &IntervalBox) -> Option<(Vec<Vec<Interval>>, Vec<Interval>)> {
        self.truth.enclose(q)
    }
    fn exact(
        &self,
        q: &[f64],
    ) -> Option<(Vec<Vec<crate::cas::Rational>>, Vec<crate::cas::Rational>)> {
        let (a, b) = self.truth.eval(q);
        let r = |x: f64| crate::cas::Rational::from_f64(x);
        Some((
            a.iter()
                .map(|row| row.iter().map(|&x| r(x)).collect::<Option<_>>())
                .collect::<Option<_>>()?,
            b.iter().map(|&x| r(x)).collect::<Option<_>>()?,
        ))
    }
}

#[test]
fn a_counterexample_is_claimed_only_when_a_routh_test_confirms_it() {
    // Issue 18 item 2: the f64 sweep saw an unstable loop; the loop is stable on Q.
    let plant = Lying { truth: f16() };
    let f = [4450.0, 2250.0, 0.0, -300.0];
    let c = verify(&plant, &f, &f16_box(), &names(), &Options::default());
    assert!(c.certified, "{}", report(&c));
    // The wrong f64 figure was replaced by the proven one (method.md section 7: -0.0019).
    assert!(c.worst_checked && c.sweep_misses > 0, "{}", report(&c));
    assert!(
        (c.worst_spectral_abscissa + 0.0019).abs() < 1e-4,
        "{}",
        report(&c)
    );
    assert!(report(&c).contains("were wrong at"), "{}", report(&c));
    // A truly unstable gain is still disproved, by an exact Routh test at the point.
    let bad = [3500.0, 2250.0, 0.0, -1250.0];
    let c = verify(&plant, &bad, &f16_box(), &names(), &Options::default());
    match &c.proof {
        Proof::Counterexample { q, abscissa, exact } => {
            assert!(*exact && *abscissa > 0.0);
            let p = pointwise::closed_loop_at(&plant, &bad, q).unwrap();
            assert_eq!(p.verdict(), pointwise::Verdict::NotHurwitz);
        }
        other => panic!("expected a counterexample, got {other:?}"),
    }
}

#[test]
fn entries_of_very_different_sizes_get_a_true_verdict() {
    // The closed loop s^3 + 2 s^2 + (q^64 + 1) s + 1 of issue 18 item 2 on q in [1, 2]:
    // Hurwitz for every q (2 (q^64 + 1) > 1); its rightmost root is real, near -1/q^64.
    let spec = robc_spec(
        "model m \"q64\" {\n uncertain q in [1, 2]\n state x1\n state x2\n input u\n output x1\n\
         A = [[0, 1], [-q^64 - 2, -3]]\n b = [0, 1]\n}\ndesign { track x1 order 1 epsilon = [1, 1] }\n",
    );
    let d = crate::derive::derive(&spec).unwrap();
    // f = [-1, -1, -1] closes the loop to s^3 + 4 s^2 + (q^64 + 3) s + 1.
    let c = certify(&d, &[-1.0, -1.0, -1.0]);
    assert!(c.certified, "{}", report(&c));
    assert!(c.worst_checked, "{}", report(&c));
    assert_eq!(c.worst_at, vec![2.0]);
    let k = 2f64.powi(64) + 3.0;
    assert!(
        (c.worst_spectral_abscissa * k + 1.0).abs() < 1e-3,
        "{}",
        report(&c)
    );
}

fn robc_spec(src: &str) -> crate::ir::Spec {
    crate::check(src).unwrap_or_else(|d| panic!("{}", crate::diag::render::plain("t.rt", src, &d)))
}

#[test]
fn the_symbolic_proofs_box_budget_scales_with_the_conditions_size() {
    let q = |varying: usize, fixed: usize| {
        IntervalBox::new(
            (0..varying)
                .map(|_| Interval::new(0.9, 1.1))
                .chain((0..fixed).map(|_| Interval::point(1.0)))
                .collect(),
        )
    };
    // The examples' conditions (tens of terms) keep the whole box limit.
    assert_eq!(symbolic::box_budget(20, &q(3, 0), 200_000), 200_000);
    // 50,000 terms in six varying parameters: 2e8 / (50,000 x 8) boxes; the parameters
    // held at a point cost nothing.
    assert_eq!(symbolic::box_budget(50_000, &q(6, 4), 200_000), 500);
    assert_eq!(
        symbolic::box_budget(50_000, &q(6, 4), 200_000),
        symbolic::box_budget(50_000, &q(6, 0), 200_000)
    );
    // Never below one box, never above the limit.
    assert_eq!(symbolic::box_budget(usize::MAX, &q(10, 0), 200_000), 1);
    assert_eq!(symbolic::box_budget(0, &q(1, 0), 7), 7);
}

#[test]
fn the_kharitonov_fallback_budget_shrinks_with_the_order() {
    assert_eq!(kharitonov_fallback_boxes(4), KHARITONOV_FALLBACK_BOXES);
    assert_eq!(kharitonov_fallback_boxes(7), 5830);
    assert_eq!(kharitonov_fallback_boxes(13), 910);
    assert_eq!(kharitonov_fallback_boxes(200), 1);
    assert_eq!(kharitonov_fallback_boxes(0), KHARITONOV_FALLBACK_BOXES);
}

/// The "verification" JSON of a counterexample and an undecided proof, field for field as
/// the documents have it (issue 15 item 4: the view keeps the JSON; the snapshots in
/// tests/json_documents.rs cover a proven certificate).
#[test]
fn the_verification_json_of_a_counterexample_and_an_undecided_proof() {
    let f = [3500.0, 2250.0, 0.0, -1250.0];
    let mut c = verify(&f16(), &f, &f16_box(), &names(), &Options::default());
    let Proof::Counterexample { q, abscissa, exact } = c.proof.clone() else {
        panic!("expected a counterexample, got {:?}", c.proof);
    };
    let mut want = serde_json::json!({
        "certified": false,
        "worst_spectral_abscissa": c.worst_spectral_abscissa,
        "worst_at": {"CLa": c.worst_at[0]},
        "min_damping_ratio": c.min_damping_ratio,
        "damping_at": {"CLa": c.damping_at[0]},
        "grid_points": c.grid_points,
        "proof": {
            "result": "counterexample",
            "at": {"CLa": q[0]},
            "abscissa": abscissa,
            "confirmed_by": if exact { "exact Routh test" } else { "interval Routh test" }
        },
    });
    assert_eq!(to_json(&c), want);
    c.proof = Proof::Undecided {
        q: vec![2.0],
        reason: "the box budget is spent".into(),
    };
    want["proof"] = serde_json::json!({
        "result": "undecided", "at": {"CLa": 2.0}, "reason": "the box budget is spent"
    });
    assert_eq!(to_json(&c), want);
    // A non-finite figure is null, as before.
    c.min_damping_ratio = f64::NAN;
    want["min_damping_ratio"] = serde_json::Value::Null;
    assert_eq!(to_json(&c), want);
}

/// A lightly damped loop (min damping ratio about 0.027 on Q, found by a fuzz of random
/// plants): its Hurwitz determinants are small differences of large terms, whose interval
/// forms used up the symbolic proof's budget (the design was refused with E0408); the
/// closed-loop coefficients, enclosed by the same forms, prove it by Kharitonov's theorem.
/// The verdict is checked against the closed loop's eigenvalues on a grid of Q.
#[test]
fn a_lightly_damped_loop_is_proven_by_its_coefficients() {
    let spec = robc_spec(
        "model fz {\n uncertain q1 in [2, 3.0]\n uncertain q2 in [2, 4]\n\
         state x1\n state x2\n state x3\n state x4\n input u\n output x1\n\
         A = [[-2/q2 + 1.5*sin(q2), 1, 0, 0], [1 + -2/q2, 0, 2*q1*q2, 0], \
         [1.5*sqrt(q1), 0, 0, 2*sqrt(q2) + -2*q2^2], [3/q2, 0, 2, 1.5]]\n\
         b = [0, 0, 0, 2 + q1]\n}\ndesign { track x1 order 2 }\n",
    );
    let d = crate::derive::derive(&spec).unwrap();
    // robc's own design for this spec.
    let f = [
        722.7499508461991,
        722.7499508461991,
        232.4195656999372,
        30.99877670329869,
        29.664768035701027,
        -6.2334020730404145,
    ];
    let c = certify(&d, &f);
    assert!(c.certified, "{}", report(&c));
    assert!(matches!(c.method, Method::Symbolic), "{}", report(&c));
    // Independently: nalgebra's eigenvalues of A~(q) + b~(q) f on a 41 x 41 grid.
    let plant = from_derive::DerivedPlant { derivation: &d };
    let (mut worst, mut least_damping) = (f64::NEG_INFINITY, f64::INFINITY);
    for i in 0..=40 {
        for j in 0..=40 {
            let q = [2.0 + f64::from(i) / 40.0, 2.0 + 2.0 * f64::from(j) / 40.0];
            let (a, b) = plant.eval(&q);
            let n = a.len();
            let m = nalgebra::DMatrix::from_fn(n, n, |r, s| a[r][s] + b[r] * f[s]);
            for e in m.complex_eigenvalues().iter() {
                worst = worst.max(e.re);
                least_damping = least_damping.min(-e.re / e.norm());
            }
        }
    }
    assert!(
        worst < -1.6 && least_damping > 0.02,
        "{worst} {least_damping}"
    );
    assert!(
        (worst - c.worst_spectral_abscissa).abs() < 1e-6,
        "{worst} vs {}",
        report(&c)
    );
}
