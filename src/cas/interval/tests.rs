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

/// A high-precision reference for sin, cos and tan, independent of `reduce`: pi from
/// Gauss's formula 48 atan(1/18) + 32 atan(1/57) - 20 atan(1/239) (the implementation uses
/// Machin's), the argument reduced exactly modulo 2 pi in fixed point, then Taylor series.
mod reference {
    use num_bigint::{BigInt, Sign};
    use num_integer::Integer;
    use num_rational::BigRational;
    use num_traits::{One, Signed, Zero};
    use std::sync::OnceLock;

    /// Fixed-point fraction bits of the reference (values are BigInt / 2^BITS).
    pub const BITS: u32 = 1300;
    /// Bits kept after reduction (the Taylor series runs at this precision).
    const TAYLOR_BITS: u32 = 240;

    fn atan_inv(n: u32, bits: u32) -> BigInt {
        let one = BigInt::one() << bits;
        let n2 = BigInt::from(n * n);
        let mut power = one / BigInt::from(n);
        let mut sum = BigInt::zero();
        let mut k = 0u32;
        while !power.is_zero() {
            let term = &power / BigInt::from(2 * k + 1);
            if k.is_multiple_of(2) {
                sum += term;
            } else {
                sum -= term;
            }
            power /= &n2;
            k += 1;
        }
        sum
    }

    /// pi 2^BITS (error a few hundred units at most).
    pub fn pi() -> &'static BigInt {
        static PI: OnceLock<BigInt> = OnceLock::new();
        PI.get_or_init(|| {
            let w = BITS + 32;
            let p = atan_inv(18, w) * 48 + atan_inv(57, w) * 32 - atan_inv(239, w) * 20;
            p >> 32u32
        })
    }

    /// x 2^BITS exactly.
    pub fn fixed(x: f64) -> BigInt {
        let r = BigRational::from_float(x).unwrap();
        (r.numer() << BITS) / r.denom()
    }

    /// The nearest double to v / 2^BITS (|v| < 2^(1000 + BITS)).
    pub fn to_f64(v: &BigInt) -> f64 {
        let r = BigRational::new(v.clone(), BigInt::one() << BITS);
        num_traits::ToPrimitive::to_f64(&r).unwrap()
    }

    /// sin and cos of x, as fixed-point values with TAYLOR_BITS fraction bits, accurate to
    /// a few units of 2^-TAYLOR_BITS.
    pub fn sin_cos(x: f64) -> (BigRational, BigRational) {
        let two_pi: BigInt = pi() * 2;
        let (_, mut y) = fixed(x).div_mod_floor(&two_pi);
        if y > *pi() {
            y -= &two_pi;
        }
        let y = y >> (BITS - TAYLOR_BITS);
        let one = BigInt::one() << TAYLOR_BITS;
        let (mut s, mut c) = (BigInt::zero(), BigInt::zero());
        // term_k = y^k / k!, in fixed point.
        let mut term = one.clone();
        let mut k = 0u32;
        while !term.is_zero() {
            match k % 4 {
                0 => c += &term,
                1 => s += &term,
                2 => c -= &term,
                _ => s -= &term,
            }
            k += 1;
            term = ((term * &y) >> TAYLOR_BITS) / BigInt::from(k);
        }
        let den = BigInt::one() << TAYLOR_BITS;
        (BigRational::new(s, den.clone()), BigRational::new(c, den))
    }

    /// The reference's error bound on sin_cos (generous).
    pub fn error() -> BigRational {
        BigRational::new(BigInt::one(), BigInt::one() << (TAYLOR_BITS - 32))
    }

    /// The integers j with j pi/2 in [lo, hi] (as j mod 4, at most 5 of them), or None
    /// when there are more than 4.
    pub fn multiples_of_half_pi(lo: f64, hi: f64) -> Option<Vec<u8>> {
        let half: BigInt = pi() / 2;
        // j pi/2 >= lo  <=>  j >= ceil(lo / (pi/2)); j pi/2 <= hi <=> j <= floor(hi/(pi/2)).
        let (a, ra) = fixed(lo).div_mod_floor(&half);
        let a = if ra.is_zero() { a } else { a + 1 };
        let b = fixed(hi).div_floor(&half);
        if b < a {
            return Some(Vec::new());
        }
        if &b - &a > BigInt::from(4) {
            return None;
        }
        let mut out = Vec::new();
        let mut j = a;
        while j <= b {
            let m = j.mod_floor(&BigInt::from(4));
            out.push(match m.sign() {
                Sign::NoSign => 0,
                _ => m.to_u32_digits().1[0] as u8,
            });
            j += 1;
        }
        Some(out)
    }

    /// The double nearest to j pi/2.
    pub fn near_multiple(j: &BigInt) -> f64 {
        let v: BigInt = j * pi() / 2;
        to_f64(&v)
    }

    pub fn abs(x: &BigRational) -> BigRational {
        x.abs()
    }
}

/// The reference value v (within `reference::error()`) is consistent with `iv`.
fn consistent(iv: Interval, v: &BigRational) -> bool {
    let e = reference::error();
    (iv.lo == f64::NEG_INFINITY || exact(iv.lo) <= v + &e)
        && (iv.hi == f64::INFINITY || v - &e <= exact(iv.hi))
}

/// Checks sin, cos and tan on [lo, hi] against the reference: every enclosure holds the
/// reference values at both ends and at `inner`, reaches +-1 exactly when the reference
/// finds an extremum inside, fails for tan exactly when a pole is inside (or within an ulp),
/// and is tight when no critical point is inside.
fn check_trig(lo: f64, hi: f64, inner: f64) -> Result<(), String> {
    let iv = Interval::new(lo, hi);
    let (s, c) = (iv.sin(), iv.cos());
    for x in [lo, hi, inner] {
        let (rs, rc) = reference::sin_cos(x);
        if !consistent(s, &rs) {
            return Err(format!("sin {iv} misses sin({x:e}) = {rs}"));
        }
        if !consistent(c, &rc) {
            return Err(format!("cos {iv} misses cos({x:e}) = {rc}"));
        }
    }
    let Some(crit) = reference::multiples_of_half_pi(lo, hi) else {
        // More than a full period: both ranges are [-1, 1].
        if s != Interval::new(-1.0, 1.0) || c != Interval::new(-1.0, 1.0) {
            return Err(format!("{iv} spans a period: {s} {c}"));
        }
        return match iv.tan() {
            Err(DomainError::TanPole) => Ok(()),
            other => Err(format!("tan {iv} spans poles: {other:?}")),
        };
    };
    let must = |cond: bool, what: &str| {
        if cond {
            Ok(())
        } else {
            Err(format!(
                "{iv}: {what} (critical residues {crit:?}; sin {s}, cos {c})"
            ))
        }
    };
    must(!crit.contains(&1) || s.hi == 1.0, "sin reaches 1")?;
    must(!crit.contains(&3) || s.lo == -1.0, "sin reaches -1")?;
    must(!crit.contains(&0) || c.hi == 1.0, "cos reaches 1")?;
    must(!crit.contains(&2) || c.lo == -1.0, "cos reaches -1")?;
    let pole = crit.iter().any(|j| j % 2 == 1);
    match iv.tan() {
        Ok(t) => {
            must(!pole, "tan has a pole inside")?;
            for x in [lo, hi, inner] {
                let (rs, rc) = reference::sin_cos(x);
                let rt = &rs / &rc;
                if !consistent(t, &rt) {
                    return Err(format!("tan {iv} = {t} misses tan({x:e})"));
                }
            }
        }
        Err(e) => {
            must(e == DomainError::TanPole, "tan fails only at poles")?;
            // A refusal without a pole inside is allowed only within an ulp of one.
            if !pole {
                let near = reference::multiples_of_half_pi(lo.next_down(), hi.next_up())
                    .is_none_or(|v| v.iter().any(|j| j % 2 == 1));
                must(near, "tan refused away from every pole")?;
            }
        }
    }
    // Without a critical point inside, the enclosures are tight (monotone pieces).
    if crit.is_empty() {
        let (sa, ca) = reference::sin_cos(lo);
        let (sb, cb) = reference::sin_cos(hi);
        let slack = exact(1e-13);
        let width = |i: Interval| exact(i.hi) - exact(i.lo);
        must(
            width(s) <= reference::abs(&(&sb - &sa)) + &slack,
            "sin is tight",
        )?;
        must(
            width(c) <= reference::abs(&(&cb - &ca)) + &slack,
            "cos is tight",
        )?;
    }
    Ok(())
}

/// A double with a random mantissa and a binary exponent in `exp`, random sign.
fn any_magnitude(exp: std::ops::Range<i32>) -> impl Strategy<Value = f64> {
    (exp, 0u64..(1u64 << 52), any::<bool>()).prop_map(|(e, m, neg)| {
        let x = (1.0 + m as f64 / (1u64 << 52) as f64) * 2f64.powi(e);
        if neg { -x } else { x }
    })
}

fn ulps(x: f64, n: i64) -> f64 {
    let mut y = x;
    for _ in 0..n.unsigned_abs() {
        y = if n > 0 { y.next_up() } else { y.next_down() };
    }
    y
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn trig_matches_the_reference_on_random_boxes(
        x in any_magnitude(-40..1023),
        width_ulps in 0i64..2000,
        rel in prop_oneof![Just(0.0), 1e-12..1e-3, 0.1..3.0],
        t in 0.0..=1.0f64,
    ) {
        let lo = x;
        let hi = if rel == 0.0 { ulps(x, width_ulps) } else { x + x.abs() * rel };
        prop_assume!(hi.is_finite());
        let inner = (lo + t * (hi - lo)).clamp(lo, hi);
        prop_assert!(check_trig(lo, hi, inner).is_ok(), "{}", check_trig(lo, hi, inner).unwrap_err());
    }

    #[test]
    fn trig_matches_the_reference_next_to_multiples_of_half_pi(
        mantissa in 1u64..(1u64 << 53),
        shift in 0u32..1000,
        below in 0i64..4,
        above in 0i64..4,
        neg in any::<bool>(),
    ) {
        // j pi/2 for j up to about 2^1024 / (pi/2), odd and even alike.
        let j = num_bigint::BigInt::from(mantissa) << shift;
        let j = if neg { -j } else { j };
        let x = reference::near_multiple(&j);
        prop_assume!(x.is_finite());
        let (lo, hi) = (ulps(x, -below), ulps(x, above));
        prop_assert!(check_trig(lo, hi, x).is_ok(), "{}", check_trig(lo, hi, x).unwrap_err());
    }
}

#[test]
fn trig_is_rigorous_for_huge_arguments() {
    // Issue 18 item 1: the maximum of sin inside a box above 1e8 was missed, and the period
    // loop never ended above 2^53.
    // sin = 1 at j pi/2 for j = 1 mod 4; here j pi/2 is about 2.5e8.
    let j = num_bigint::BigInt::from(4 * 40_000_000 + 1);
    let x = reference::near_multiple(&j);
    check_trig(x - 1e-7, x + 1e-7, x).unwrap();
    assert_eq!(Interval::new(x - 1e-7, x + 1e-7).sin().hi, 1.0);
    // A pole of tan near 5.03e10 inside a narrow box.
    let k = num_bigint::BigInt::from(2 * 16_011_000_000i64 + 1);
    let pole = reference::near_multiple(&k);
    assert!((pole - 5.03e10).abs() < 1e8, "{pole}");
    assert_eq!(
        Interval::new(pole - 1e-5, pole + 1e-5).tan(),
        Err(DomainError::TanPole)
    );
    check_trig(pole - 1e-5, pole + 1e-5, pole).unwrap();
    // The whole range for boxes longer than a period, at once (no loop over periods).
    assert_eq!(Interval::new(1.0, 1e17).sin(), Interval::new(-1.0, 1.0));
    assert_eq!(Interval::new(1.0, 1e300).cos(), Interval::new(-1.0, 1.0));
    assert_eq!(Interval::new(1.0, 1e17).tan(), Err(DomainError::TanPole));
    // The double closest to a multiple of pi/2 (Kahan and McDonald: 6381956970095103 2^797).
    let hard = 6381956970095103.0 * 2f64.powi(797);
    check_trig(hard, hard, hard).unwrap();
    check_trig(hard.next_down(), hard.next_up(), hard).unwrap();
    // Subnormal and extreme arguments.
    check_trig(5e-324, 1e-300, 1e-310).unwrap();
    check_trig(-f64::MAX, -f64::MAX, -f64::MAX).unwrap();
    check_trig(f64::MAX.next_down(), f64::MAX, f64::MAX).unwrap();
    check_trig(-1e-300, 1e-300, 0.0).unwrap();
}

/// `Mul` as it was before its sign cases (every corner rounded outward, exact zeros kept):
/// the reference the fast path must match bit for bit.
fn mul_reference(a: Interval, o: Interval) -> Interval {
    if a == Interval::ZERO || o == Interval::ZERO {
        return Interval::ZERO;
    }
    if a == Interval::ONE {
        return o;
    }
    if o == Interval::ONE {
        return a;
    }
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for (x, y) in [(a.lo, o.lo), (a.lo, o.hi), (a.hi, o.lo), (a.hi, o.hi)] {
        let p = if x == 0.0 || y == 0.0 { 0.0 } else { x * y };
        if x == 0.0 || y == 0.0 {
            lo = lo.min(p);
            hi = hi.max(p);
        } else {
            lo = lo.min(p.next_down());
            hi = hi.max(p.next_up());
        }
    }
    Interval { lo, hi }
}

/// Bounds that stress the sign cases: zeros of both signs, subnormals, the extremes,
/// infinities, and doubles of any magnitude (products overflow and underflow).
fn adversarial_bound() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => any_magnitude(-1074..1024),
        2 => any_magnitude(-30..30),
        1 => prop::sample::select(vec![
            0.0,
            -0.0,
            5e-324,
            -5e-324,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            1.0,
            -1.0,
            f64::MAX,
            f64::MIN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ]),
    ]
}

fn adversarial_interval() -> impl Strategy<Value = Interval> {
    prop_oneof![
        3 => (adversarial_bound(), adversarial_bound()).prop_map(|(a, b)| Interval::new(a, b)),
        1 => adversarial_bound().prop_map(Interval::point),
    ]
}

fn same_bits(a: Interval, b: Interval) -> bool {
    a.lo.to_bits() == b.lo.to_bits() && a.hi.to_bits() == b.hi.to_bits()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4000))]

    #[test]
    fn mul_matches_the_four_corner_product_bit_for_bit(
        a in adversarial_interval(),
        b in adversarial_interval(),
    ) {
        let (got, want) = (a * b, mul_reference(a, b));
        prop_assert!(same_bits(got, want), "{} * {}: {} vs {}", a, b, got, want);
    }

    #[test]
    fn mul_encloses_the_exact_product_of_finite_points(
        a in adversarial_interval(),
        b in adversarial_interval(),
        s in 0.0..=1.0f64,
        t in 0.0..=1.0f64,
    ) {
        let pick = |iv: Interval, t: f64| {
            // A finite point of the interval (its bounds when the interpolation overflows).
            let x = iv.lo + t * (iv.hi - iv.lo);
            if x.is_finite() { x.clamp(iv.lo, iv.hi) } else if iv.lo.is_finite() { iv.lo } else { iv.hi }
        };
        let (x, y) = (pick(a, s), pick(b, t));
        prop_assume!(x.is_finite() && y.is_finite());
        prop_assert!(encloses_exact(a * b, &(exact(x) * exact(y))), "{} * {} misses {} * {}", a, b, x, y);
    }
}

#[test]
fn mul_sign_cases_keep_the_exact_zero_conventions() {
    let iv = Interval::new;
    // A 0 bound: the general case, products with an exact 0 factor stay exactly 0.
    assert_eq!(
        iv(0.0, 2.0) * iv(3.0, 4.0),
        Interval {
            lo: 0.0,
            hi: 8.0f64.next_up()
        }
    );
    assert_eq!(
        iv(-1.0, 0.0) * iv(f64::INFINITY, f64::INFINITY),
        iv(f64::NEG_INFINITY, 0.0)
    );
    // An underflowing product of non-zero bounds is still widened past 0.
    let tiny = iv(1e-200, 1e-200) * iv(1e-200, 1e-200);
    assert!(tiny.lo < 0.0 && tiny.hi > 0.0);
    // Each sign case.
    let (p, n, z) = (iv(2.0, 3.0), iv(-3.0, -2.0), iv(-1.0, 5.0));
    let w = |lo: f64, hi: f64| Interval {
        lo: lo.next_down(),
        hi: hi.next_up(),
    };
    assert_eq!(p * p, w(4.0, 9.0));
    assert_eq!(p * n, w(-9.0, -4.0));
    assert_eq!(p * z, w(-3.0, 15.0));
    assert_eq!(n * p, w(-9.0, -4.0));
    assert_eq!(n * n, w(4.0, 9.0));
    assert_eq!(n * z, w(-15.0, 3.0));
    assert_eq!(z * p, w(-3.0, 15.0));
    assert_eq!(z * n, w(-15.0, 3.0));
    assert_eq!(z * z, w(-5.0, 25.0));
}
