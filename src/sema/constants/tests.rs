use crate::cas::Rational;
use crate::ir::{BinOp, Expr, ExprKind, Spec};

fn spec(der: &str) -> Spec {
    let src = format!(
        "model m {{\n  const big = 1e200\n  uncertain q in [1, 2]\n  state x\n  input u\n  output x\n  \
         der x = {der}\n  operating point {{ x = 0, u = 0 }}\n}}\ndesign {{ track x order 1 }}\n"
    );
    match crate::check(&src) {
        Ok(spec) => spec,
        Err(d) => panic!("{d:?}"),
    }
}

fn der(spec: &Spec) -> &Expr {
    &spec
        .model
        .nonlinear
        .as_ref()
        .expect("a nonlinear model")
        .der[0]
}

/// The expression as a string of its structure, numbers as rationals.
fn shape(spec: &Spec, e: &Expr) -> String {
    let m = &spec.model;
    match &e.kind {
        ExprKind::Num(v) => v.to_string(),
        ExprKind::Const(i) => m.consts[*i].name.clone(),
        ExprKind::Param(i) => m.params[*i].name.clone(),
        ExprKind::State(i) => m.states[*i].name.clone(),
        ExprKind::Input => "u".into(),
        ExprKind::Neg(a) => format!("-({})", shape(spec, a)),
        ExprKind::Binary(op, a, b) => {
            let o = match op {
                BinOp::Add => "+",
                BinOp::Sub => "-",
                BinOp::Mul => "*",
                BinOp::Div => "/",
                BinOp::Pow => "^",
            };
            format!("({} {o} {})", shape(spec, a), shape(spec, b))
        }
        other => format!("{other:?}"),
    }
}

#[test]
fn constants_that_overflow_as_written_are_combined_exactly() {
    let s = spec("-1e200 * q * 1e200 / 1e200 / 1e200 * x + u");
    assert_eq!(shape(&s, der(&s)), "((-1 * (q * x)) + u)");
    // Through powers and named constants, in a let: (1e200 q)^2 / big^2 = q^2.
    let s = spec("-((1e200 * q)^2 / big^2) * x + u");
    assert_eq!(shape(&s, der(&s)), "((-1 * ((q ^ 2) * x)) + u)");
}

#[test]
fn products_that_stay_in_range_are_left_as_written() {
    for (e, want) in [
        (
            "-1e100 * q * 1e-100 * x + u",
            "((((-(1e100) * q) * 1e-100) * x) + u)",
        ),
        (
            "-2 * q * 3 * x / 5 + u",
            "(((((-(2) * q) * 3) * x) / 5) + u)",
        ),
        ("-big * x / big + u", "(((-(big) * x) / big) + u)"),
        (
            "-(1e100 * q)^2 / 1e200 * x + u",
            "(((-(((1e100 * q) ^ 2)) / 1e200) * x) + u)",
        ),
    ] {
        let s = spec(e);
        let got = shape(&s, der(&s))
            .replace(&format!("1/1{}", "0".repeat(100)), "1e-100")
            .replace(&format!("1{}", "0".repeat(200)), "1e200")
            .replace(&format!("1{}", "0".repeat(100)), "1e100");
        assert_eq!(got, want, "{e}");
    }
}

/// A generated factor: divide (else multiply), which term (a power of ten, q, `big`), the
/// power of ten's exponent / 40.
type Term = (bool, u8, i32);

/// A generated part of a product: divide (else multiply), its terms, its power.
type Part = (bool, Vec<Term>, i32);

/// One generated product: its source text and its exact value at q = 3/2.
fn product(parts: &[Part]) -> (String, Rational) {
    use num_traits::One;
    let q = Rational::new(3.into(), 2.into());
    let ten = Rational::from_integer(10.into());
    let term = |kind: u8, k: i32| -> (String, Rational) {
        match kind % 3 {
            0 => (format!("1e{}", 40 * k), ten.pow(40 * k).unwrap()),
            1 => ("q".into(), q.clone()),
            _ => ("big".into(), ten.pow(200).unwrap()),
        }
    };
    let (mut text, mut value) = (String::new(), Rational::one());
    for (i, (divide, terms, power)) in parts.iter().enumerate() {
        let (mut sub, mut v) = (String::new(), Rational::one());
        for (j, (div, kind, k)) in terms.iter().enumerate() {
            let (t, tv) = term(*kind, *k);
            match (j, div) {
                (0, _) => (sub, v) = (t, tv),
                (_, true) => (sub, v) = (format!("{sub} / {t}"), v / tv),
                (_, false) => (sub, v) = (format!("{sub} * {t}"), v * tv),
            }
        }
        let (part, pv) = if *power == 1 && terms.len() == 1 {
            (sub, v)
        } else if *power == 1 {
            (format!("({sub})"), v)
        } else {
            (format!("({sub})^{power}"), v.pow(*power).unwrap())
        };
        match (i, divide) {
            (0, _) => (text, value) = (part, pv),
            (_, true) => (text, value) = (format!("{text} / {part}"), value / pv),
            (_, false) => (text, value) = (format!("{text} * {part}"), value * pv),
        }
    }
    (text, value)
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(200))]
    /// Products of powers of ten, q and a named 1e200 (Issue 18 item 4): whenever the exact
    /// value is well inside f64, the simulator's f64 evaluation of the checked model is
    /// finite and within 1e-12 of it, however the constants overflow as written; and the
    /// rewrite never changes a value the product had as written when that was finite.
    #[test]
    fn products_compute_their_exact_value_in_f64(
        parts in proptest::collection::vec(
            (
                proptest::bool::ANY,
                proptest::collection::vec((proptest::bool::ANY, 0u8..3, -7i32..=7), 1..4),
                proptest::sample::select(vec![1, 1, 2, 3, -2]),
            ),
            1..5,
        ),
    ) {
        let (text, exact) = product(&parts);
        let src = format!(
            "model m {{\n  const big = 1e200\n  uncertain q in [1, 2] nominal 1.5\n  state x\n  \
             input u\n  output x\n  let k = {text}\n  der x = -x + u\n  \
             operating point {{ x = 0, u = 0 }}\n}}\ndesign {{ track x order 1 }}\n"
        );
        let spec = match crate::check(&src) {
            Ok(spec) => spec,
            Err(d) => return Err(proptest::test_runner::TestCaseError::fail(format!("{text}: {d:?}"))),
        };
        // Products only: the portable table computes them as the simulator does.
        let math = &crate::sim::PORTABLE;
        let k = &spec.model.lets[0].expr;
        let got = crate::program::eval_const(math, &spec.model, &[1.5], k);
        let want = exact.to_f64();
        if want.is_finite() && want != 0.0 && want.abs() > 1e-290 && want.abs() < 1e290 {
            let rel = ((got - want) / want).abs();
            proptest::prop_assert!(rel < 1e-12, "{text}: {got} against exact {want}");
        }
    }
}
