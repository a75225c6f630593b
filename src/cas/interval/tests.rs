use super::*;
use num_rational::BigRational;
use num_traits::One;
use proptest::prelude::*;

/// An interval with bounds in [-r, r] and a point inside it (given as a fraction t in [0,1]).
fn iv_and_point(r: f64) -> impl Strategy<Value = (Interval, f64)> {
    (-r..r, -r..r, 0.0..=1.0f64).prop_map(|(a, b, t)| {
        let iv = Interval::new(a, b);
        let x = (iv.lo + t * (iv.hi - iv.lo)).clamp(iv.lo, iv.hi);
        (iv, x)
    })
}

fn exact(x: f64) -> BigRational {
    BigRational::from_float(x).expect("finite")
}

/// The exact real `v` lies in `iv` (bounds compared exactly).
fn encloses_exact(iv: Interval, v: &BigRational) -> bool {
    (iv.lo == f64::NEG_INFINITY || exact(iv.lo) <= *v)
        && (iv.hi == f64::INFINITY || *v <= exact(iv.hi))
}

fn rpow(x: &BigRational, n: i32) -> BigRational {
    let mut r = BigRational::one();
    for _ in 0..n.unsigned_abs() {
        r *= x;
    }
    if n < 0 { r.recip() } else { r }
}

proptest! {
    #[test]
    fn arithmetic_encloses_exact_results((a, x) in iv_and_point(1e3), (b, y) in iv_and_point(1e3)) {
        let (ex, ey) = (exact(x), exact(y));
        prop_assert!(encloses_exact(a + b, &(&ex + &ey)));
        prop_assert!(encloses_exact(a - b, &(&ex - &ey)));
        prop_assert!(encloses_exact(a * b, &(&ex * &ey)));
        prop_assert!(encloses_exact(-a, &(-&ex)));
        if !b.contains_zero() {
            prop_assert!(encloses_exact(a.checked_div(b).unwrap(), &(&ex / &ey)));
            prop_assert!(encloses_exact(a / b, &(&ex / &ey)));
        } else {
            prop_assert_eq!(a.checked_div(b), Err(DomainError::DivisionByZero));
            prop_assert_eq!(a / b, Interval::ENTIRE);
        }
        prop_assert!(a.min(b).contains(x.min(y)));
        prop_assert!(a.max(b).contains(x.max(y)));
        prop_assert!(a.abs().contains(x.abs()));
    }

    #[test]
    fn integer_powers_enclose_exact_results((a, x) in iv_and_point(4.0), n in -6i32..12) {
        let ex = exact(x);
        match a.powi(n) {
            Ok(p) => prop_assert!(encloses_exact(p, &rpow(&ex, n)), "{a}^{n} = {p} at {x}"),
            Err(e) => {
                prop_assert!(n < 0 && a.contains_zero());
                prop_assert_eq!(e, DomainError::DivisionByZero);
            }
        }
        if n >= 0 && n % 2 == 0 {
            prop_assert!(a.powi(n).unwrap().lo >= 0.0);
        }
    }

    #[test]
    fn elementary_functions_contain_point_values((a, x) in iv_and_point(20.0)) {
        prop_assert!(a.exp().contains(x.exp()));
        prop_assert!(a.sin().contains(x.sin()), "sin {a} at {x}");
        prop_assert!(a.cos().contains(x.cos()), "cos {a} at {x}");
        prop_assert!(a.atan().contains(x.atan()));
        prop_assert!(a.tanh().contains(x.tanh()));
        match a.sqrt() {
            Ok(s) => prop_assert!(s.contains(x.sqrt())),
            Err(_) => prop_assert!(a.lo < 0.0),
        }
        match a.ln() {
            Ok(s) => prop_assert!(s.contains(x.ln())),
            Err(_) => prop_assert!(a.lo <= 0.0),
        }
        if let Ok(t) = a.tan() {
            prop_assert!(t.contains(x.tan()), "tan {a} at {x}");
        }
    }

    #[test]
    fn atan2_contains_point_values((y, py) in iv_and_point(5.0), (x, px) in iv_and_point(5.0)) {
        if let Ok(r) = y.atan2(x) {
            prop_assert!(r.contains(py.atan2(px)));
        } else {
            prop_assert!(x.contains_zero() && y.contains_zero() || x.lo < 0.0 && y.contains_zero());
        }
    }

    #[test]
    fn bisection_covers_the_box(sides in proptest::collection::vec(iv_and_point(10.0), 1..4)) {
        let bx = IntervalBox::new(sides.iter().map(|s| s.0).collect());
        let p: Vec<f64> = sides.iter().map(|s| s.1).collect();
        let (l, r) = bx.bisect_widest();
        prop_assert!(bx.contains(&p));
        prop_assert!(l.contains(&p) || r.contains(&p));
        let w = bx.widest().unwrap();
        prop_assert!(l.0[w].width() <= bx.0[w].width());
        prop_assert!(bx.contains(&bx.midpoint()));
    }
}

#[test]
fn even_powers_are_tight() {
    let a = Interval::new(-2.0, 3.0);
    assert_eq!(a.powi(2).unwrap().lo, 0.0);
    assert!(a.powi(2).unwrap().hi >= 9.0 && a.powi(2).unwrap().hi < 9.0001);
    let b = Interval::new(-3.0, -2.0);
    let c = b.powi(3).unwrap();
    assert!(c.contains(-27.0) && c.contains(-8.0) && c.hi < 0.0);
}

#[test]
fn sin_and_cos_find_interior_extrema() {
    let s = Interval::new(1.0, 2.0).sin();
    assert_eq!(s.hi, 1.0);
    assert!(s.lo > 0.84 && s.lo < 0.8415);
    let c = Interval::new(3.0, 3.5).cos();
    assert_eq!(c.lo, -1.0);
    assert_eq!(Interval::new(0.0, 10.0).sin(), Interval::new(-1.0, 1.0));
}

#[test]
fn tan_detects_poles() {
    assert_eq!(Interval::new(1.0, 2.0).tan(), Err(DomainError::TanPole));
    assert_eq!(Interval::new(4.0, 5.0).tan(), Err(DomainError::TanPole));
    assert!(Interval::new(-1.0, 1.0).tan().is_ok());
    assert!(Interval::new(2.0, 4.0).tan().is_ok());
}

#[test]
fn domain_errors_are_reported() {
    assert_eq!(
        Interval::new(-1.0, 4.0).sqrt(),
        Err(DomainError::SqrtOfNegative)
    );
    assert_eq!(
        Interval::new(0.0, 4.0).ln(),
        Err(DomainError::LogOfNonPositive)
    );
    assert_eq!(
        Interval::new(-1.0, 1.0).atan2(Interval::new(-2.0, -1.0)),
        Err(DomainError::Atan2Discontinuity)
    );
    assert!(
        Interval::new(-1.0, 1.0)
            .atan2(Interval::new(1.0, 2.0))
            .is_ok()
    );
}

#[test]
fn zero_and_infinite_bounds() {
    assert_eq!(Interval::ZERO * Interval::ENTIRE, Interval::ZERO);
    let r = Interval::new(0.0, 1.0) * Interval::new(1.0, f64::INFINITY);
    assert_eq!(r.lo, 0.0);
    assert_eq!(r.hi, f64::INFINITY);
}

#[test]
fn relative_bisection_refines_parameters_of_different_sizes_alike() {
    // A mass of 0.05..0.15 kg next to a resistance of 8..14 ohm: the widest side is always
    // the resistance, the relatively widest one alternates.
    let q = IntervalBox::new(vec![Interval::new(0.05, 0.15), Interval::new(8.0, 14.0)]);
    let (a, b) = q.bisect_relative(&q);
    assert_eq!(a.0[0], Interval::new(0.05, 0.1));
    assert_eq!(b.0[0], Interval::new(0.1, 0.15));
    assert_eq!(a.0[1], q.0[1]);
    let (c, _) = a.bisect_relative(&q);
    assert_eq!(c.0[0], a.0[0]);
    assert_eq!(c.0[1], Interval::new(8.0, 11.0));
    // A side of zero width in the scale is never split; with none left, the widest is.
    let flat = IntervalBox::new(vec![Interval::point(1.0), Interval::new(0.0, 2.0)]);
    let (d, _) = flat.bisect_relative(&flat);
    assert_eq!(d.0, vec![Interval::point(1.0), Interval::new(0.0, 1.0)]);
    let (e, f) = flat.bisect_relative(&IntervalBox::new(vec![Interval::point(1.0); 2]));
    assert_eq!(e.0[1], Interval::new(0.0, 1.0));
    assert_eq!(f.0[1], Interval::new(1.0, 2.0));
}
