//! Synthesis tests on hand-built A** (method.md section 7 and small plants), independent of
//! the derivation: A** is computed here exactly from A~(q), b~(q) by Faddeev–LeVerrier at
//! rational points and interpolated to monomials in one uncertain parameter.

// Test fixtures index small exact matrices directly.
#![allow(clippy::needless_range_loop, clippy::type_complexity)]

use super::basis::{CoefficientMatrix, FunctionBasis, ParamBox};
use super::*;
use crate::cas::Rational;
use crate::cas::interval::{Interval, IntervalBox};
use num_traits::{One, Zero};

pub(crate) type Q = Rational;

pub(crate) fn dec(s: &str) -> Q {
    let neg = s.starts_with('-');
    let s = s.trim_start_matches('-');
    let (i, f) = s.split_once('.').unwrap_or((s, ""));
    let digits: num_bigint::BigInt = format!("{i}{f}").parse().unwrap();
    let den = num_bigint::BigInt::from(10u32).pow(f.len() as u32);
    let v = Q::ratio(digits, den);
    if neg { -v } else { v }
}

pub(crate) fn q(n: i64) -> Q {
    Q::from_integer(n.into())
}

/// Monomials 1, p, p^2, ... of one parameter.
pub(crate) struct Monomials {
    pub degree: usize,
    pub name: String,
}

impl FunctionBasis for Monomials {
    fn len(&self) -> usize {
        self.degree + 1
    }
    fn eval(&self, x: &[f64]) -> Vec<f64> {
        (0..=self.degree).map(|k| x[0].powi(k as i32)).collect()
    }
    fn eval_interval(&self, b: &IntervalBox) -> Vec<Interval> {
        (0..=self.degree)
            .map(|k| b.0[0].powi(k as i32).unwrap_or(Interval::ENTIRE))
            .collect()
    }
    fn gradient_interval(&self, b: &IntervalBox) -> Option<Vec<Vec<Interval>>> {
        Some(
            (0..=self.degree)
                .map(|k| {
                    vec![if k == 0 {
                        Interval::ZERO
                    } else {
                        Interval::point(k as f64)
                            * b.0[0].powi(k as i32 - 1).unwrap_or(Interval::ENTIRE)
                    }]
                })
                .collect(),
        )
    }
    fn name(&self, m: usize) -> String {
        match m {
            0 => "1".into(),
            1 => self.name.clone(),
            _ => format!("{}^{m}", self.name),
        }
    }
}

fn mat_mul(a: &[Vec<Q>], b: &[Vec<Q>]) -> Vec<Vec<Q>> {
    let n = a.len();
    (0..n)
        .map(|i| {
            (0..n)
                .map(|j| (0..n).fold(Q::zero(), |acc, k| acc + &a[i][k] * &b[k][j]))
                .collect()
        })
        .collect()
}

/// A** at one point, exactly (method.md section 3): column 0 the coefficients of
/// det(sI - A~), column j minus those of the j-th entry of adj(sI - A~) b~.
pub(crate) fn a_star_star_at(a: &[Vec<Q>], b: &[Q]) -> Vec<Vec<Q>> {
    let n = a.len();
    let id: Vec<Vec<Q>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| if i == j { Q::one() } else { Q::zero() })
                .collect()
        })
        .collect();
    let mut m = id.clone();
    let mut coeffs = vec![Q::one()];
    let mut ms = Vec::new();
    for k in 1..=n {
        ms.push(m.clone());
        let am = mat_mul(a, &m);
        let tr = (0..n).fold(Q::zero(), |acc, i| acc + &am[i][i]);
        let ak = -tr / q(k as i64);
        coeffs.push(ak.clone());
        m = am;
        for (i, row) in m.iter_mut().enumerate() {
            row[i] += &ak;
        }
    }
    let mut out = vec![vec![Q::zero(); n + 1]; n + 1];
    for (i, c) in coeffs.iter().enumerate() {
        out[i][0] = c.clone();
    }
    for (k, mk) in ms.iter().enumerate() {
        // v_k = M_(k+1) b is the coefficient of s^(n-1-k): row k + 1.
        for j in 0..n {
            let v = (0..n).fold(Q::zero(), |acc, l| acc + &mk[j][l] * &b[l]);
            out[k + 1][j + 1] = -v;
        }
    }
    out
}

/// A~, b~ for x' = A x + b u, y = c x and order r (method.md section 2).
pub(crate) fn augment(a: &[Vec<Q>], b: &[Q], c: &[Q], r: usize) -> (Vec<Vec<Q>>, Vec<Q>) {
    let n = a.len();
    let big = n + r;
    let mut at = vec![vec![Q::zero(); big]; big];
    for i in 0..r - 1 {
        at[i][i + 1] = Q::one();
    }
    at[r - 1][r..r + n].clone_from_slice(c);
    for i in 0..n {
        for j in 0..n {
            at[r + i][r + j] = a[i][j].clone();
        }
    }
    let mut bt = vec![Q::zero(); big];
    bt[r..r + n].clone_from_slice(b);
    (at, bt)
}

/// A** over monomials of one parameter from a plant whose matrices are polynomial in it:
/// exact values at degree+1 integer points, exact Lagrange interpolation.
/// A plant at one parameter value: (A~, b~).
pub(crate) type Plant<'a> = &'a dyn Fn(&Q) -> (Vec<Vec<Q>>, Vec<Q>);

pub(crate) fn a_star_star_poly(plant: Plant, degree: usize) -> CoefficientMatrix {
    let pts: Vec<Q> = (0..=degree).map(|k| q(k as i64)).collect();
    let vals: Vec<Vec<Vec<Q>>> = pts
        .iter()
        .map(|p| {
            let (a, b) = plant(p);
            a_star_star_at(&a, &b)
        })
        .collect();
    let size = vals[0].len();
    let mut cm = CoefficientMatrix::zeros(size, degree + 1);
    // Newton divided differences to monomial coefficients, per entry.
    for i in 0..size {
        for j in 0..size {
            let ys: Vec<Q> = vals.iter().map(|v| v[i][j].clone()).collect();
            let coef = interpolate(&pts, &ys);
            for (m, c) in coef.into_iter().enumerate() {
                cm.set(i, j, m, c);
            }
        }
    }
    cm
}

/// Monomial coefficients of the interpolating polynomial through (xs, ys).
fn interpolate(xs: &[Q], ys: &[Q]) -> Vec<Q> {
    let n = xs.len();
    let mut out = vec![Q::zero(); n];
    for i in 0..n {
        // basis polynomial L_i
        let mut poly = vec![Q::one()];
        let mut den = Q::one();
        for j in 0..n {
            if i == j {
                continue;
            }
            let mut next = vec![Q::zero(); poly.len() + 1];
            for (k, c) in poly.iter().enumerate() {
                next[k + 1] += c;
                next[k] -= c * &xs[j];
            }
            poly = next;
            den *= &xs[i] - &xs[j];
        }
        for (k, c) in poly.iter().enumerate() {
            out[k] += c * &ys[i] / &den;
        }
    }
    out
}

/// The F-16 short-period plant of method.md section 7 at C_La = cla, with r = 1.
pub(crate) fn f16_plant(cla: &Q) -> (Vec<Vec<Q>>, Vec<Q>) {
    f16_plant2(cla, &dec("0.1146"))
}

/// The F-16 with C_ma uncertain as well (two parameters).
pub(crate) fn f16_plant2(cla: &Q, cma: &Q) -> (Vec<Vec<Q>>, Vec<Q>) {
    let rho = dec("0.65381");
    let s = dec("27.87899");
    let cbar = dec("3.450336");
    let m = dec("9530.302");
    let u = dec("284.4");
    let iyy = dec("73046.53");
    let (clq, clde, cmq, cmde) = (dec("3.162"), dec("0.55"), dec("-2.382"), dec("-0.6933"));
    let two = q(2);
    let a = vec![
        vec![
            -cla * &rho * &s * &u / (&two * &m),
            Q::one() - &cbar * &clq * &rho * &s / (&two * &m),
            -&clde * &rho * &s * &u / (&two * &m),
        ],
        vec![
            &cbar * cma * &rho * &s * &u * &u / (&two * &iyy),
            &cbar * &cbar * &cmq * &rho * &s * &u / (q(4) * &iyy),
            &cbar * &cmde * &rho * &s * &u * &u / (&two * &iyy),
        ],
        vec![Q::zero(), Q::zero(), q(-20)],
    ];
    let b = vec![Q::zero(), Q::zero(), q(20)];
    let c = vec![Q::one(), Q::zero(), Q::zero()];
    augment(&a, &b, &c, 1)
}

pub(crate) fn f16_params() -> ParamBox {
    ParamBox::from_f64(vec!["CLa".into()], vec![1.5], vec![6.0])
}

pub(crate) fn f16_a_star_star() -> CoefficientMatrix {
    a_star_star_poly(&f16_plant, 4)
}

pub(crate) fn paper_t() -> Vec<Vec<Q>> {
    [
        [1, 0, 0, 0, 0],
        [0, -1, 1, 1, 1],
        [0, 0, 1, 0, 0],
        [0, 0, 0, 0, 1],
        [0, -1, 0, 0, 0],
    ]
    .iter()
    .map(|r| r.iter().map(|&x| q(x)).collect())
    .collect()
}

pub(crate) fn design_options(t: Option<Vec<Vec<Q>>>, epsilon: ir::EpsChoice) -> ir::DesignOptions {
    ir::DesignOptions {
        order: 1,
        order_span: Span::default(),
        t: t.map(|rows| ir::Matrix {
            rows,
            span: Span::new(10, 20),
        }),
        epsilon,
        core_degree: None,
        gain_bound: None,
        controller: None,
        span: Span::new(0, 100),
    }
}

fn f16_problem<'a>(
    a: &'a CoefficientMatrix,
    basis: &'a Monomials,
    params: &'a ParamBox,
) -> Problem<'a> {
    Problem {
        a_star_star: a,
        basis,
        params,
        order: 1,
        states: vec!["alpha".into(), "q".into(), "de".into()],
        output: "alpha".into(),
        span: Span::new(0, 5),
        work: Default::default(),
    }
}

fn cla() -> Monomials {
    Monomials {
        degree: 4,
        name: "CLa".into(),
    }
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-300)
}

#[test]
fn f16_a_star_star_matches_method_section_7() {
    let a = f16_a_star_star();
    let at = |i, j, m| a.get(i, j, m).to_f64();
    // (row, col, constant, CLa coefficient) from method.md section 7
    let table = [
        (1, 0, 20.5031, 0.27197),
        (2, 0, 6.11355, 5.57624),
        (3, 0, -78.9731, 2.73662),
        (3, 1, 2.99167, 0.0),
        (4, 1, 479.272, 0.0),
        (2, 2, 2.99167, 0.0),
        (3, 2, 479.272, 0.0),
        (2, 3, 482.804, 0.0),
        (3, 3, 11.9376, 131.308),
        (1, 4, -20.0, 0.0),
        (2, 4, -10.0622, -5.43941),
        (3, 4, 78.9731, -2.73662),
    ];
    for (i, j, c0, c1) in table {
        assert!(
            close(at(i, j, 0), c0, 1e-5),
            "A**[{i},{j}] constant {}",
            at(i, j, 0)
        );
        assert!(
            (c1 == 0.0 && at(i, j, 1) == 0.0) || close(at(i, j, 1), c1, 1e-5),
            "A**[{i},{j}] CLa coefficient {}",
            at(i, j, 1)
        );
    }
    // Linear in CLa: no higher monomials anywhere.
    for i in 0..5 {
        for j in 0..5 {
            for m in 2..5 {
                assert!(a.get(i, j, m).is_zero());
            }
        }
    }
    assert_eq!(at(0, 0, 0), 1.0);
    assert!(a.get(4, 0, 0).is_zero() && a.get(4, 0, 1).is_zero());
}

#[test]
fn f16_paper_design_reproduces_section_7() {
    let a = f16_a_star_star();
    let basis = cla();
    let params = f16_params();
    let p = f16_problem(&a, &basis, &params);
    let eps: Vec<(Q, Span)> = ["0.9", "0.12", "0.0004"]
        .iter()
        .enumerate()
        .map(|(i, s)| (dec(s), Span::new(30 + i, 31 + i)))
        .collect();
    let opts = design_options(Some(paper_t()), ir::EpsChoice::Explicit(eps));
    let d = synthesise(&p, &opts).expect("the paper's design is admissible");
    assert_eq!(d.staircase.staircase_columns(), vec![0, 1, 2, 3]);
    assert_eq!(d.staircase.core_degree, 1);
    let core = &d.staircase.columns[3];
    let phi = basis.eval(&[3.0]);
    assert!(close(core.rows[3].eval_with(&phi), 2.99167, 1e-5));
    assert!(close(core.rows[4].eval_with(&phi), 479.272, 1e-5));
    // Regions (method.md section 7 table).
    let r: Vec<Vec<(f64, f64)>> = d
        .steps
        .iter()
        .map(|s| {
            s.region
                .intervals
                .iter()
                .map(|(l, h)| (l.value, h.value))
                .collect()
        })
        .collect();
    assert_eq!(r[0], vec![(0.0, f64::INFINITY)]);
    assert_eq!(r[1].len(), 2, "{r:?}");
    assert_eq!(r[1][0].0, 0.0);
    assert!(close(r[1][0].1, 0.1246398, 1e-6), "{r:?}");
    assert!(close(r[1][1].0, 1.1560112, 1e-6), "{r:?}");
    assert!(close(r[1][1].1, 1.9, 1e-9), "{r:?}");
    assert_eq!(r[2].len(), 1);
    // robc's value 0.00044649855 (the paper prints 0.000446414), worst at CLa = 1.5.
    assert!(close(r[2][0].1, 0.00044649855, 1e-7), "{r:?}");
    assert_eq!(d.steps[2].region.intervals[0].1.at, Some(vec![1.5]));
    let exact: Vec<Q> = d.gains_exact.clone().unwrap();
    assert_eq!(exact, vec![q(4450), q(2250), q(0), q(-300)]);
    assert!((d.margin + 0.0019).abs() < 0.0002, "margin {}", d.margin);
    assert_eq!(d.margin_at, vec![1.5]);
    assert_eq!(
        control_law(&d),
        "u = 4450 * int_0^t (alpha - alpha_ref) dt + 2250 * alpha + 0 * q - 300 * de"
    );
}

#[test]
fn f16_explicit_eps_outside_its_region_is_a_located_error() {
    let a = f16_a_star_star();
    let basis = cla();
    let params = f16_params();
    let p = f16_problem(&a, &basis, &params);
    let eps: Vec<(Q, Span)> = ["0.9", "0.5", "0.0004"]
        .iter()
        .enumerate()
        .map(|(i, s)| (dec(s), Span::new(30 + 2 * i, 31 + 2 * i)))
        .collect();
    let opts = design_options(Some(paper_t()), ir::EpsChoice::Explicit(eps));
    let err = synthesise(&p, &opts).unwrap_err();
    let SynthError::EpsOutside { step, .. } = &err else {
        panic!("{err:?}")
    };
    assert_eq!(*step, 2);
    let diag = to_diagnostic(&err, &p, &opts);
    assert_eq!(diag.code, "E0406");
    assert_eq!(diag.primary_span(), Some(Span::new(32, 33)));
    assert!(
        diag.message.contains("(0, 0.12463978) U (1.1560112, 1.9)"),
        "{}",
        diag.message
    );
}

#[test]
fn f16_search_finds_t_and_the_default_eps_beats_the_paper() {
    let a = f16_a_star_star();
    let basis = cla();
    let params = f16_params();
    let p = f16_problem(&a, &basis, &params);
    let opts = design_options(None, ir::EpsChoice::Optimise);
    let d = synthesise(&p, &opts).expect("a T exists for the F-16");
    assert!(!d.staircase.given);
    assert!(linalg::is_invertible(&d.staircase.t));
    // Every chosen column satisfies the staircase shape exactly.
    for (k, c) in d.staircase.columns.iter().enumerate() {
        assert_eq!(c.leading_row, k);
        assert!(c.rows[..k].iter().all(|r| r.is_zero()));
        assert!(c.conditions.iter().all(|x| x.outcome.is_proven()));
    }
    eprintln!("{}", report(&d));
    assert!(d.margin <= -1.0, "margin {}\n{}", d.margin, report(&d));
    assert!(
        d.gains.iter().all(|g| g.abs() <= 4450.0),
        "{:?}\n{}",
        d.gains,
        report(&d)
    );
    for s in &d.steps {
        assert!(s.region.contains(s.eps));
    }
}

#[test]
fn an_input_gain_of_unknown_sign_has_no_staircase() {
    // x' = x + b u, y = x, b in [-1, 1]: row 1 of A** t is -b t_2 for every admissible t.
    let plant = |b: &Q| augment(&[vec![q(1)]], std::slice::from_ref(b), &[q(1)], 1);
    let a = a_star_star_poly(&plant, 2);
    let basis = Monomials {
        degree: 2,
        name: "b".into(),
    };
    let params = ParamBox::from_f64(vec!["b".into()], vec![-1.0], vec![1.0]);
    let p = Problem {
        a_star_star: &a,
        basis: &basis,
        params: &params,
        order: 1,
        states: vec!["x".into()],
        output: "x".into(),
        span: Span::new(3, 9),
        work: Default::default(),
    };
    let opts = design_options(None, ir::EpsChoice::Optimise);
    let err = synthesise(&p, &opts).unwrap_err();
    let diag = to_diagnostic(&err, &p, &opts);
    assert_eq!(diag.code, "E0401");
    assert!(diag.message.contains("row 1"), "{}", diag.message);
    // The search tried every core degree: the help does not suggest a higher one.
    let help = diag.help.as_deref().unwrap_or_default();
    assert!(!help.contains("core degree`"), "{help}");
    assert!(help.contains("tried every core degree"), "{help}");
    assert!(
        diag.notes.iter().any(|n| n.contains("not positive on Q")),
        "{:?}",
        diag.notes
    );
    // With b in [0.5, 2] the same plant is solvable.
    let params = ParamBox::from_f64(vec!["b".into()], vec![0.5], vec![2.0]);
    let p = Problem {
        params: &params,
        ..p
    };
    let d = synthesise(&p, &opts).expect("solvable for a positive input gain");
    assert!(d.margin < 0.0);
}

#[test]
fn a_given_singular_t_is_rejected() {
    let a = f16_a_star_star();
    let basis = cla();
    let params = f16_params();
    let p = f16_problem(&a, &basis, &params);
    let mut t = paper_t();
    t[4] = t[2].clone();
    let opts = design_options(Some(t), ir::EpsChoice::Optimise);
    let err = synthesise(&p, &opts).unwrap_err();
    assert_eq!(to_diagnostic(&err, &p, &opts).code, "E0403");
}

/// Monomials k^a c^b (a, b <= degree) of two parameters, index a * (degree + 1) + b.
pub(crate) struct Monomials2 {
    pub degree: usize,
    pub names: [String; 2],
}

impl FunctionBasis for Monomials2 {
    fn len(&self) -> usize {
        (self.degree + 1).pow(2)
    }
    fn eval(&self, x: &[f64]) -> Vec<f64> {
        let d = self.degree as i32;
        (0..=d)
            .flat_map(|a| (0..=d).map(move |b| x[0].powi(a) * x[1].powi(b)))
            .collect()
    }
    fn eval_interval(&self, q: &IntervalBox) -> Vec<Interval> {
        let d = self.degree as i32;
        let p = |i: Interval, e: i32| i.powi(e).unwrap_or(Interval::ENTIRE);
        (0..=d)
            .flat_map(|a| (0..=d).map(move |b| p(q.0[0], a) * p(q.0[1], b)))
            .collect()
    }
    fn name(&self, m: usize) -> String {
        let (a, b) = (m / (self.degree + 1), m % (self.degree + 1));
        match (a, b) {
            (0, 0) => "1".into(),
            _ => format!("{}^{a} {}^{b}", self.names[0], self.names[1]),
        }
    }
}

/// A** over Monomials2 from a plant polynomial in two parameters (exact tensor
/// interpolation on the integer grid 0..=degree squared).
pub(crate) fn a_star_star_poly2(
    plant: &dyn Fn(&Q, &Q) -> (Vec<Vec<Q>>, Vec<Q>),
    degree: usize,
) -> CoefficientMatrix {
    let pts: Vec<Q> = (0..=degree).map(|k| q(k as i64)).collect();
    let vals: Vec<Vec<Vec<Vec<Q>>>> = pts
        .iter()
        .map(|x| {
            pts.iter()
                .map(|y| {
                    let (a, b) = plant(x, y);
                    a_star_star_at(&a, &b)
                })
                .collect()
        })
        .collect();
    let size = vals[0][0].len();
    let nb = degree + 1;
    let mut cm = CoefficientMatrix::zeros(size, nb * nb);
    for i in 0..size {
        for j in 0..size {
            // interpolate in y for every x, then in x for every power of y
            let in_y: Vec<Vec<Q>> = (0..nb)
                .map(|xi| {
                    let ys: Vec<Q> = (0..nb).map(|yi| vals[xi][yi][i][j].clone()).collect();
                    interpolate(&pts, &ys)
                })
                .collect();
            for b in 0..nb {
                let col: Vec<Q> = (0..nb).map(|xi| in_y[xi][b].clone()).collect();
                for (a, c) in interpolate(&pts, &col).into_iter().enumerate() {
                    cm.set(i, j, a * nb + b, c);
                }
            }
        }
    }
    cm
}

/// Mass-spring-damper with uncertain stiffness k and damping c (two parameters), r = 1.
pub(crate) fn spring_plant(k: &Q, c: &Q) -> (Vec<Vec<Q>>, Vec<Q>) {
    let a = vec![vec![q(0), q(1)], vec![-k.clone(), -c.clone()]];
    augment(&a, &[q(0), q(1)], &[q(1), q(0)], 1)
}

pub(crate) fn spring_params() -> ParamBox {
    ParamBox::from_f64(vec!["k".into(), "c".into()], vec![1.0, 0.5], vec![4.0, 2.0])
}

#[test]
fn two_parameter_regions_are_the_worst_case_over_the_box() {
    // The F-16 with C_La in [1.5, 6] and C_ma in [0.1, 0.13], the paper's T, fraction rule.
    let a = a_star_star_poly2(&|x: &Q, y: &Q| f16_plant2(x, &(y / q(100))), 2);
    let basis = Monomials2 {
        degree: 2,
        names: ["CLa".into(), "Cma100".into()],
    };
    let params = ParamBox::from_f64(
        vec!["CLa".into(), "Cma100".into()],
        vec![1.5, 10.0],
        vec![6.0, 13.0],
    );
    let p = Problem {
        a_star_star: &a,
        basis: &basis,
        params: &params,
        order: 1,
        states: vec!["alpha".into(), "q".into(), "de".into()],
        output: "alpha".into(),
        span: Span::new(0, 1),
        work: Default::default(),
    };
    let opts = design_options(
        Some(paper_t()),
        ir::EpsChoice::Fraction(0.5, Span::default()),
    );
    let d = synthesise(&p, &opts).expect("solvable with the paper's T");
    assert!(d.margin < 0.0);
    let finite = d
        .steps
        .iter()
        .flat_map(|s| &s.region.intervals)
        .filter(|(_, h)| h.value.is_finite())
        .count();
    assert!(finite >= 2, "{}", report(&d));
    // Check every finite region end against a dense sample of Q: no q may admit less.
    for (j, s) in d.steps.iter().enumerate() {
        let earlier: Vec<f64> = d.steps[..j].iter().map(|s| s.eps).collect();
        for (lo, hi) in &s.region.intervals {
            for q0 in 0..=40 {
                for q1 in 0..=40 {
                    let qv = [1.5 + 4.5 * q0 as f64 / 40.0, 10.0 + 3.0 * q1 as f64 / 40.0];
                    let at = eps::a_star_at(&d.staircase, &basis, &qv);
                    let (lead, rest) = eps::step_polynomial(&at, j + 1, &earlier);
                    let e = eps::admissible_at(&lead, &rest);
                    // the region's interval is inside some interval of E(q)
                    let covered = e.iter().any(|&(l, h)| {
                        l <= lo.value * (1.0 + 1e-9) && h >= hi.value * (1.0 - 1e-9)
                    });
                    assert!(
                        covered,
                        "step {}: {:?} not inside E({qv:?}) = {e:?}",
                        j + 1,
                        (lo, hi)
                    );
                }
            }
            if let Some(at) = &hi.at {
                // the end is attained: at its q, E(q) has an end equal to it
                let a_at = eps::a_star_at(&d.staircase, &basis, at);
                let (lead, rest) = eps::step_polynomial(&a_at, j + 1, &earlier);
                let e = eps::admissible_at(&lead, &rest);
                assert!(
                    e.iter().any(|&(_, h)| close(h, hi.value, 1e-6)),
                    "{e:?} vs {}",
                    hi.value
                );
            }
        }
    }
}

#[test]
fn a_given_t_with_a_negative_staircase_entry_is_rejected_with_the_point() {
    let a = f16_a_star_star();
    let basis = cla();
    let params = f16_params();
    let p = f16_problem(&a, &basis, &params);
    // Flip the sign of the paper's columns 2 and 4 (the two with leading row 2): row 2
    // becomes -2.99 and -482.8.
    let mut t = paper_t();
    for row in t.iter_mut() {
        row[2] = -row[2].clone();
        row[4] = -row[4].clone();
    }
    let opts = design_options(Some(t), ir::EpsChoice::Optimise);
    let err = synthesise(&p, &opts).unwrap_err();
    let d = to_diagnostic(&err, &p, &opts);
    assert_eq!(d.code, "E0404");
    assert!(d.message.contains("row 2"), "{}", d.message);
    assert!(
        d.notes
            .iter()
            .any(|n| n.contains("column 2 of T") && n.contains("CLa =")),
        "{:?}",
        d.notes
    );
    assert_eq!(d.primary_span(), Some(Span::new(10, 20)));
}

/// A random orthogonal n x n matrix (Gram-Schmidt of a random matrix), row-major.
fn random_orthogonal(n: usize, rng: &mut crate::sim::core::SplitMix64) -> Vec<f64> {
    let mut rows: Vec<Vec<f64>> = Vec::new();
    while rows.len() < n {
        let mut v: Vec<f64> = (0..n).map(|_| rng.next_open01() - 0.5).collect();
        for r in &rows {
            let d: f64 = r.iter().zip(&v).map(|(a, b)| a * b).sum();
            v.iter_mut().zip(r).for_each(|(x, y)| *x -= d * y);
        }
        let len = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if len > 1e-3 {
            rows.push(v.iter().map(|x| x / len).collect());
        }
    }
    rows.concat()
}

fn mat_mul_f64(a: &[f64], b: &[f64], n: usize) -> Vec<f64> {
    (0..n * n)
        .map(|ij| (0..n).map(|k| a[ij / n * n + k] * b[k * n + ij % n]).sum())
        .collect()
}

/// Pairs built block upper triangular, [[A11, A12], [0, A22]] with b = [b1; 0], then
/// hidden by a random orthogonal change of basis: the uncontrollable modes found are the
/// eigenvalues of A22 (chosen: real, complex, at 0, stable and not), and a pair with every
/// block random is controllable.
#[test]
fn uncontrollable_modes_are_the_hidden_block_eigenvalues() {
    use nalgebra::Complex;
    use stabilisable::{
        at_origin, describe_mode, input_vanishes, uncontrollable_modes, unstabilisable_modes,
    };
    let mut rng = crate::sim::core::SplitMix64::new(5);
    // (A22 row-major, its eigenvalues as (re, im) sorted by re descending, im descending)
    let cases: [(Vec<f64>, Vec<(f64, f64)>); 4] = [
        (vec![1.5], vec![(1.5, 0.0)]),
        (vec![0.0], vec![(0.0, 0.0)]),
        (vec![-0.5, 2.0, -2.0, -0.5], vec![(-0.5, 2.0), (-0.5, -2.0)]),
        (vec![-3.0, 1.0, 0.0, 0.25], vec![(0.25, 0.0), (-3.0, 0.0)]),
    ];
    for (k, (a22, want)) in cases.iter().enumerate() {
        let m = want.len();
        for c in 1..4 {
            let n = c + m;
            let mut a = vec![0.0; n * n];
            for i in 0..n {
                for j in 0..n {
                    a[i * n + j] = if i >= c && j >= c {
                        a22[(i - c) * m + (j - c)]
                    } else if i < c {
                        4.0 * rng.next_open01() - 2.0
                    } else {
                        0.0
                    };
                }
            }
            // b1 reaches every controllable direction: a companion-like chain.
            for i in 1..c {
                a[i * n + i - 1] = 1.0 + rng.next_open01();
            }
            let mut b = vec![0.0; n];
            b[0] = 1.0 + rng.next_open01();
            let q = random_orthogonal(n, &mut rng);
            let qt: Vec<f64> = (0..n * n).map(|ij| q[ij % n * n + ij / n]).collect();
            let a_hidden = mat_mul_f64(&mat_mul_f64(&q, &a, n), &qt, n);
            let b_hidden: Vec<f64> = (0..n)
                .map(|i| (0..n).map(|j| q[i * n + j] * b[j]).sum())
                .collect();
            let got = uncontrollable_modes(&a_hidden, &b_hidden, n);
            assert_eq!(got.len(), m, "case {k}, c = {c}: {got:?}");
            for (g, (re, im)) in got.iter().zip(want) {
                assert!(
                    (g.re - re).abs() < 1e-8 && (g.im - im).abs() < 1e-8,
                    "case {k}, c = {c}: {got:?}"
                );
            }
            let unstable = unstabilisable_modes(&a_hidden, &b_hidden, n);
            let expect: Vec<_> = want.iter().filter(|w| w.0 >= 0.0).collect();
            assert_eq!(unstable.len(), expect.len(), "case {k}, c = {c}");
        }
    }
    for n in 1..7 {
        let a: Vec<f64> = (0..n * n).map(|_| rng.next_open01() - 0.5).collect();
        let b: Vec<f64> = (0..n).map(|_| rng.next_open01() - 0.5).collect();
        assert!(uncontrollable_modes(&a, &b, n).is_empty(), "n = {n}");
    }
    assert_eq!(
        uncontrollable_modes(&[2.0, 0.0, 0.0, -1.0], &[0.0, 0.0], 2).len(),
        2
    );
    assert!(at_origin(Complex::new(1e-12, -1e-12)) && !at_origin(Complex::new(1e-6, 0.0)));
    let a = [2.0, 0.0, 0.0, -1.0];
    assert!(input_vanishes(&a, &[0.0, 1e-13]) && !input_vanishes(&a, &[0.0, 1e-3]));
    assert_eq!(describe_mode(Complex::new(1e-12, 0.0)), "s = 0");
    assert_eq!(describe_mode(Complex::new(-0.5, -2.0)), "s = -0.5 ± 2i");
}

/// Issue 18 item 6: the synthesis's work is metered, and a budget that runs out is the
/// coded error E0410 naming the stage and the sizes, whatever the stages returned.
#[test]
fn a_spent_work_budget_is_a_coded_error_naming_the_stage() {
    let a = f16_a_star_star();
    let basis = cla();
    let params = f16_params();
    let opts = design_options(None, ir::EpsChoice::Optimise);
    // With the default budget the search spends a small part of it.
    let p = f16_problem(&a, &basis, &params);
    synthesise(&p, &opts).expect("a T exists for the F-16");
    let spent = p.work.spent();
    assert!(spent > 0 && spent < work::SYNTH_WORK / 1000, "{spent}");
    // Budgets too small for each stage in turn: the T search first, then the eps stages.
    let mut stages = Vec::new();
    for limit in [10, spent / 4, spent - 1] {
        let p = Problem {
            work: work::Work::new(limit),
            ..f16_problem(&a, &basis, &params)
        };
        let err = synthesise(&p, &opts).unwrap_err();
        let SynthError::TooLarge(e) = &err else {
            panic!("limit {limit}: {err:?}");
        };
        assert_eq!(e.limit, limit);
        assert!(e.reached > limit);
        stages.push(e.stage);
        let d = to_diagnostic(&err, &p, &opts);
        assert_eq!(d.code, "E0410");
        assert!(d.notes[0].contains(e.stage.describe()), "{:?}", d.notes);
        assert!(d.notes[1].contains("order N = 4"), "{:?}", d.notes);
        assert!(d.notes[1].contains("5 functions"), "{:?}", d.notes);
        assert!(d.notes[1].contains("1 of the 1 uncertain"), "{:?}", d.notes);
    }
    assert_eq!(stages[0], work::Stage::TSearch);
    assert_ne!(stages[2], work::Stage::TSearch);
    // The exact budget the design needs is enough: the meter refuses only what passes it.
    let p = Problem {
        work: work::Work::new(spent),
        ..f16_problem(&a, &basis, &params)
    };
    let d = synthesise(&p, &opts).expect("the budget it needs");
    assert_eq!(p.work.spent(), spent);
    assert!(d.margin <= -1.0);
}
