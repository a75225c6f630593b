//! Exact rationals with a small-integer fast path: consumes integers, `BigRational`s and
//! decimal-exact inputs, produces canonical `Rational` values (method.md section 3 needs
//! exact arithmetic for the symbolic part).
//!
//! A value is `Small(n, d)` (reduced, `d > 0`, both fit in i128) whenever it fits, and
//! `Big(..)` only when it does not, so the representation is canonical and derived equality
//! and hashing are value equality. Arithmetic on two small values uses overflow-checked
//! i128 operations and falls back to `BigRational` only on overflow.

use super::gcd::{div_big, gcd_big, gcd_u128};
use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};
use std::borrow::Cow;
use std::cmp::Ordering;
use std::fmt;
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};
use std::sync::Arc;

/// An exact rational number in canonical form (see the module docs).
#[derive(Clone, PartialEq, Eq, Hash)]
pub enum Rational {
    /// Numerator and denominator, reduced, the denominator positive.
    Small(i128, i128),
    /// Shared: a value is immutable, so a clone is a reference count, not three
    /// allocations (the box and the two limb vectors).
    Big(Arc<BigRational>),
}

/// gcd(|a|, |b|) (0 only for gcd(0, 0)).
fn gcd_u(a: i128, b: i128) -> u128 {
    gcd_u128(a.unsigned_abs(), b.unsigned_abs())
}

/// gcd(|a|, |b|) as an i128, or 1 in the one case it does not fit (both i128::MIN or 0).
fn gcd_i128(a: i128, b: i128) -> i128 {
    i128::try_from(gcd_u(a, b)).unwrap_or(1)
}

impl Rational {
    /// Zero.
    pub const ZERO: Rational = Rational::Small(0, 1);
    /// One.
    pub const ONE: Rational = Rational::Small(1, 1);

    /// The integer `n`.
    pub fn int(n: i64) -> Rational {
        Rational::Small(n as i128, 1)
    }

    /// `n / d`; `d` must not be 0 (returns 0 for `d == 0` rather than panicking — callers
    /// check divisors first).
    pub fn new(n: i64, d: i64) -> Rational {
        Rational::from_i128(n as i128, d as i128)
    }

    pub(crate) fn from_i128(n: i128, d: i128) -> Rational {
        if d == 0 {
            return Rational::ZERO;
        }
        let g = gcd_u(n, d);
        let normalised = i128::try_from(g).ok().and_then(|g| {
            let (n, d) = (n / g, d / g);
            if d < 0 {
                Some((n.checked_neg()?, d.checked_neg()?))
            } else {
                Some((n, d))
            }
        });
        match normalised {
            Some((n, d)) => Rational::Small(n, d),
            None => Rational::from_big(BigRational::new(BigInt::from(n), BigInt::from(d))),
        }
    }

    /// From a `BigRational` (any form; it is reduced).
    pub fn from_big(r: BigRational) -> Rational {
        let (n, d) = r.into_raw();
        if d.is_zero() {
            return Rational::ZERO;
        }
        let g = gcd_big(&n, &d);
        let (n, d) = if g.is_one() { (n, d) } else { (n / &g, d / &g) };
        let r = if d.is_negative() {
            BigRational::new_raw(-n, -d)
        } else {
            BigRational::new_raw(n, d)
        };
        match (r.numer().to_i128(), r.denom().to_i128()) {
            (Some(n), Some(d)) => Rational::Small(n, d),
            _ => Rational::Big(Arc::new(r)),
        }
    }

    /// `n / d` for any integers, `d` not 0 (reduced here; 0 for `d == 0` rather than
    /// panicking, as [`Rational::new`]).
    pub fn ratio(n: BigInt, d: BigInt) -> Rational {
        Rational::from_big(BigRational::new_raw(n, d))
    }

    /// The value of a finite f64, exactly (None for NaN and infinities).
    pub fn from_f64(x: f64) -> Option<Rational> {
        BigRational::from_float(x).map(Rational::from_big)
    }

    /// The integer `n` (small when it fits in i128).
    pub fn from_integer(n: BigInt) -> Rational {
        match n.to_i128() {
            Some(k) => Rational::Small(k, 1),
            None => Rational::Big(Arc::new(BigRational::from_integer(n))),
        }
    }

    /// From a `BigRational` that is already reduced with a positive denominator (every
    /// result of `BigRational` arithmetic on reduced operands is): skips the gcd.
    fn from_reduced_big(r: BigRational) -> Rational {
        match (r.numer().to_i128(), r.denom().to_i128()) {
            (Some(n), Some(d)) => Rational::Small(n, d),
            _ => Rational::Big(Arc::new(r)),
        }
    }

    /// `n / d` for coprime `n` and `d > 0` (the caller has established both): no gcd.
    pub(crate) fn from_coprime(n: BigInt, d: BigInt) -> Rational {
        if d.is_one() {
            return Rational::from_integer(n);
        }
        Rational::from_reduced_big(BigRational::new_raw(n, d))
    }

    /// The denominator (positive; 1 for integers).
    pub fn denom(&self) -> BigInt {
        match self {
            Rational::Small(_, d) => BigInt::from(*d),
            Rational::Big(b) => b.denom().clone(),
        }
    }

    /// The numerator (sign included).
    pub fn numer(&self) -> BigInt {
        match self {
            Rational::Small(n, _) => BigInt::from(*n),
            Rational::Big(b) => b.numer().clone(),
        }
    }

    /// The integer part, rounded towards zero.
    pub fn trunc(&self) -> BigInt {
        match self {
            Rational::Small(n, d) => BigInt::from(n / d),
            Rational::Big(b) => b.to_integer(),
        }
    }

    /// The integer value if the value is an integer (small or big).
    pub fn to_integer(&self) -> Option<BigInt> {
        match self {
            Rational::Small(n, 1) => Some(BigInt::from(*n)),
            Rational::Big(b) if b.is_integer() => Some(b.numer().clone()),
            _ => None,
        }
    }

    /// The integer value without copying a big one (`None` if not an integer).
    pub(crate) fn integer_ref(&self) -> Option<Cow<'_, BigInt>> {
        match self {
            Rational::Small(n, 1) => Some(Cow::Owned(BigInt::from(*n))),
            Rational::Big(b) if b.is_integer() => Some(Cow::Borrowed(b.numer())),
            _ => None,
        }
    }

    /// The value as a `BigRational`.
    pub fn to_big(&self) -> BigRational {
        match self {
            Rational::Small(n, d) => BigRational::new_raw(BigInt::from(*n), BigInt::from(*d)),
            Rational::Big(b) => (**b).clone(),
        }
    }

    /// Bits of the numerator and the denominator together (a size, for budgets).
    pub fn bits(&self) -> u64 {
        match self {
            Rational::Small(n, d) => {
                (128 - n.unsigned_abs().leading_zeros() + 128 - d.unsigned_abs().leading_zeros())
                    as u64
            }
            Rational::Big(b) => b.numer().bits() + b.denom().bits(),
        }
    }

    /// Whether the value is 0.
    pub fn is_zero(&self) -> bool {
        matches!(self, Rational::Small(0, _))
    }

    /// Whether the value is 1.
    pub fn is_one(&self) -> bool {
        matches!(self, Rational::Small(1, 1))
    }

    /// Whether the denominator is 1.
    pub fn is_integer(&self) -> bool {
        match self {
            Rational::Small(_, d) => *d == 1,
            Rational::Big(b) => b.is_integer(),
        }
    }

    /// Whether the value is above 0.
    pub fn is_positive(&self) -> bool {
        !self.is_zero() && !self.is_negative()
    }

    /// Whether the value is below 0.
    pub fn is_negative(&self) -> bool {
        match self {
            Rational::Small(n, _) => *n < 0,
            Rational::Big(b) => b.is_negative(),
        }
    }

    /// The value as an i64 if it is an integer that fits.
    pub fn to_i64(&self) -> Option<i64> {
        match self {
            Rational::Small(n, 1) => i64::try_from(*n).ok(),
            _ => None,
        }
    }

    /// Nearest f64 (correctly rounded for small values up to 2^53; within an ulp otherwise).
    pub fn to_f64(&self) -> f64 {
        match self {
            Rational::Small(n, 1) => *n as f64,
            Rational::Small(n, d) => {
                if n.unsigned_abs() < (1 << 53) && d.unsigned_abs() < (1 << 53) {
                    // Both exact in f64, so the quotient is correctly rounded.
                    *n as f64 / *d as f64
                } else {
                    self.to_big().to_f64().unwrap_or(f64::NAN)
                }
            }
            Rational::Big(b) => b.to_f64().unwrap_or(f64::NAN),
        }
    }

    /// An interval that certainly contains the value: a point when the f64 conversion is
    /// exact, otherwise one ulp either side of the nearest f64.
    pub fn to_interval(&self) -> super::Interval {
        let f = self.to_f64();
        match self {
            Rational::Small(n, 1) if n.unsigned_abs() <= (1 << 53) => super::Interval::point(f),
            _ => {
                if BigRational::from_float(f).is_some_and(|e| e == self.to_big()) {
                    super::Interval::point(f)
                } else {
                    super::Interval::around(f)
                }
            }
        }
    }

    /// The absolute value.
    pub fn abs(&self) -> Rational {
        if self.is_negative() {
            -self
        } else {
            self.clone()
        }
    }

    /// `1 / self`, or `None` for 0.
    pub fn recip(&self) -> Option<Rational> {
        match self {
            Rational::Small(0, _) => None,
            Rational::Small(n, d) => Some(Rational::from_i128(*d, *n)),
            Rational::Big(b) => Some(Rational::from_reduced_big(b.recip())),
        }
    }

    /// `self / o`, or `None` when `o` is 0.
    pub fn checked_div(&self, o: &Rational) -> Option<Rational> {
        Some(self * &o.recip()?)
    }

    /// `self^e` for any integer `e` (`None` for 0 to a negative power).
    pub fn pow(&self, e: i32) -> Option<Rational> {
        let base = if e < 0 { self.recip()? } else { self.clone() };
        let mut result = Rational::ONE;
        let mut b = base;
        let mut k = e.unsigned_abs();
        while k > 0 {
            if k & 1 == 1 {
                result = &result * &b;
            }
            k >>= 1;
            if k > 0 {
                b = &b * &b;
            }
        }
        Some(result)
    }

    /// The exact k-th root if the value is the k-th power of a rational (negative values
    /// only for odd k).
    pub fn root(&self, k: u32) -> Option<Rational> {
        if k == 0 {
            return None;
        }
        if k == 1 {
            return Some(self.clone());
        }
        if self.is_negative() && k.is_multiple_of(2) {
            return None;
        }
        let b = self.to_big();
        let neg = b.is_negative();
        let (n, d) = (b.numer().abs(), b.denom().clone());
        let rn = n.nth_root(k);
        let rd = d.nth_root(k);
        if num_traits::pow(rn.clone(), k as usize) == n
            && num_traits::pow(rd.clone(), k as usize) == d
        {
            let r = Rational::from_big(BigRational::new(rn, rd));
            Some(if neg { -r } else { r })
        } else {
            None
        }
    }

    /// Parses `123`, `-4/5` or a decimal `0.65381` / `1e-3` exactly.
    pub fn parse(s: &str) -> Option<Rational> {
        let s = s.trim();
        if let Some((n, d)) = s.split_once('/') {
            let n: BigInt = n.trim().parse().ok()?;
            let d: BigInt = d.trim().parse().ok()?;
            if d.is_zero() {
                return None;
            }
            return Some(Rational::from_big(BigRational::new(n, d)));
        }
        let (mant, exp) = match s.find(['e', 'E']) {
            Some(i) => (&s[..i], s[i + 1..].parse::<i32>().ok()?),
            None => (s, 0),
        };
        let (int, frac) = mant.split_once('.').unwrap_or((mant, ""));
        let digits = format!("{int}{frac}");
        let n: BigInt = digits.parse().ok()?;
        let scale = exp - frac.len() as i32;
        let pow10 = num_traits::pow(BigInt::from(10), scale.unsigned_abs() as usize);
        let r = if scale < 0 {
            BigRational::new(n, pow10)
        } else {
            BigRational::from_integer(n * pow10)
        };
        Some(Rational::from_big(r))
    }
}

impl Default for Rational {
    fn default() -> Rational {
        Rational::ZERO
    }
}

impl From<i64> for Rational {
    fn from(n: i64) -> Rational {
        Rational::int(n)
    }
}

impl From<&BigRational> for Rational {
    fn from(r: &BigRational) -> Rational {
        Rational::from_big(r.clone())
    }
}

impl Ord for Rational {
    fn cmp(&self, other: &Rational) -> Ordering {
        match (self, other) {
            (Rational::Small(a, b), Rational::Small(c, d)) => {
                match (a.checked_mul(*d), c.checked_mul(*b)) {
                    (Some(x), Some(y)) => x.cmp(&y),
                    _ => self.to_big().cmp(&other.to_big()),
                }
            }
            _ => self.to_big().cmp(&other.to_big()),
        }
    }
}

impl PartialOrd for Rational {
    fn partial_cmp(&self, other: &Rational) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Add for &Rational {
    type Output = Rational;
    fn add(self, o: &Rational) -> Rational {
        if let (Rational::Small(a, b), Rational::Small(c, d)) = (self, o) {
            if *b == 1 && *d == 1 {
                if let Some(s) = a.checked_add(*c) {
                    return Rational::Small(s, 1);
                }
            } else if let (Some(ad), Some(cb), Some(bd)) =
                (a.checked_mul(*d), c.checked_mul(*b), b.checked_mul(*d))
                && let Some(n) = ad.checked_add(cb)
            {
                return Rational::from_i128(n, bd);
            }
        }
        if let (Some(x), Some(y)) = (self.integer_ref(), o.integer_ref()) {
            // num-rational reduces even integer sums by a binary gcd with 1, which costs
            // a shift per bit; integers need none.
            return Rational::from_integer(&*x + &*y);
        }
        // a/b + c/d with g = gcd(b, d): t = a (d/g) + c (b/g) over (b/g) d, and only
        // gcd(t, g) can still divide (Henrici), so the gcds are with the small g.
        let (a, b, c, d) = (self.numer(), self.denom(), o.numer(), o.denom());
        let g = gcd_big(&b, &d);
        if g.is_one() {
            let n = a * &d + c * &b;
            return Rational::from_coprime(n, b * d);
        }
        let (bg, dg) = (div_big(&b, &g), div_big(&d, &g));
        let t = a * &dg + c * &bg;
        if t.is_zero() {
            return Rational::ZERO;
        }
        let h = gcd_big(&t, &g);
        if h.is_one() {
            return Rational::from_coprime(t, bg * d);
        }
        Rational::from_coprime(div_big(&t, &h), bg * div_big(&d, &h))
    }
}

impl Sub for &Rational {
    type Output = Rational;
    fn sub(self, o: &Rational) -> Rational {
        self + &(-o)
    }
}

impl Mul for &Rational {
    type Output = Rational;
    fn mul(self, o: &Rational) -> Rational {
        if let (Rational::Small(a, b), Rational::Small(c, d)) = (self, o) {
            if *b == 1 && *d == 1 {
                if let Some(p) = a.checked_mul(*c) {
                    return Rational::Small(p, 1);
                }
            } else {
                // Cross-reduce first: (a/g1 * c/g2) / (b/g2 * d/g1) is already reduced.
                let g1 = gcd_i128(*a, *d).max(1);
                let g2 = gcd_i128(*c, *b).max(1);
                if let (Some(n), Some(m)) =
                    ((a / g1).checked_mul(c / g2), (b / g2).checked_mul(d / g1))
                {
                    return Rational::Small(n, m);
                }
            }
        }
        if let (Some(x), Some(y)) = (self.integer_ref(), o.integer_ref()) {
            return Rational::from_integer(&*x * &*y);
        }
        // Cross-reduction as num-rational does, but skipping the gcds with a denominator
        // 1 (a binary gcd with 1 costs a shift per bit of the other operand).
        let (a, b, c, d) = (self.numer(), self.denom(), o.numer(), o.denom());
        let g1 = if d.is_one() {
            BigInt::one()
        } else {
            gcd_big(&a, &d)
        };
        let g2 = if b.is_one() {
            BigInt::one()
        } else {
            gcd_big(&c, &b)
        };
        let (n, m) = if g1.is_one() && g2.is_one() {
            (a * c, b * d)
        } else {
            ((&a / &g1) * (&c / &g2), (&b / &g2) * (&d / &g1))
        };
        if m.is_one() {
            return Rational::from_integer(n);
        }
        // a/b and c/d are reduced, so (a/g1)(c/g2) and (b/g2)(d/g1) are coprime.
        Rational::from_reduced_big(BigRational::new_raw(n, m))
    }
}

impl Neg for &Rational {
    type Output = Rational;
    fn neg(self) -> Rational {
        match self {
            Rational::Small(n, d) => match n.checked_neg() {
                Some(m) => Rational::Small(m, *d),
                None => Rational::from_big(-self.to_big()),
            },
            Rational::Big(b) => Rational::from_reduced_big(-(**b).clone()),
        }
    }
}

impl Neg for Rational {
    type Output = Rational;
    /// By value: a big value not shared elsewhere is negated in place, with no clone.
    fn neg(self) -> Rational {
        match self {
            Rational::Big(mut b) => {
                let r = Arc::make_mut(&mut b);
                let v = std::mem::take(r);
                *r = -v;
                // -(2^127) fits an i128 although 2^127 does not.
                match (r.numer().to_i128(), r.denom().to_i128()) {
                    (Some(n), Some(d)) => Rational::Small(n, d),
                    _ => Rational::Big(b),
                }
            }
            small => -&small,
        }
    }
}

impl Add for Rational {
    type Output = Rational;
    fn add(self, o: Rational) -> Rational {
        &self + &o
    }
}

impl Sub for Rational {
    type Output = Rational;
    fn sub(self, o: Rational) -> Rational {
        &self - &o
    }
}

impl Mul for Rational {
    type Output = Rational;
    fn mul(self, o: Rational) -> Rational {
        &self * &o
    }
}

impl Div for &Rational {
    type Output = Rational;
    /// `self / o`. Panics when `o` is 0, as `BigRational`'s division does: callers divide
    /// only by what they have checked is not 0 ([`Rational::checked_div`] otherwise).
    fn div(self, o: &Rational) -> Rational {
        match self.checked_div(o) {
            Some(q) => q,
            None => panic!("Rational division by zero"),
        }
    }
}

impl Div for Rational {
    type Output = Rational;
    fn div(self, o: Rational) -> Rational {
        &self / &o
    }
}

/// The mixed forms `a op &b` and `&a op b` of the four operations.
macro_rules! mixed_ops {
    ($($tr:ident $f:ident),*) => {$(
        impl $tr<&Rational> for Rational {
            type Output = Rational;
            fn $f(self, o: &Rational) -> Rational {
                (&self).$f(o)
            }
        }
        impl $tr<Rational> for &Rational {
            type Output = Rational;
            fn $f(self, o: Rational) -> Rational {
                self.$f(&o)
            }
        }
    )*};
}
mixed_ops!(Add add, Sub sub, Mul mul, Div div);

/// The compound assignments `a op= &b` and `a op= b` of the four operations.
macro_rules! assign_ops {
    ($($tr:ident $f:ident $op:tt),*) => {$(
        impl $tr<&Rational> for Rational {
            fn $f(&mut self, o: &Rational) {
                *self = &*self $op o;
            }
        }
        impl $tr for Rational {
            fn $f(&mut self, o: Rational) {
                *self = &*self $op &o;
            }
        }
    )*};
}
assign_ops!(AddAssign add_assign +, SubAssign sub_assign -, MulAssign mul_assign *, DivAssign div_assign /);

impl num_traits::Zero for Rational {
    fn zero() -> Rational {
        Rational::ZERO
    }
    fn is_zero(&self) -> bool {
        Rational::is_zero(self)
    }
}

impl num_traits::One for Rational {
    fn one() -> Rational {
        Rational::ONE
    }
}

impl std::iter::Sum for Rational {
    fn sum<I: Iterator<Item = Rational>>(iter: I) -> Rational {
        iter.fold(Rational::ZERO, |acc, x| &acc + &x)
    }
}

/// `n` or `n/d`, honouring width, fill, alignment and sign flags as integers do (and as
/// `BigRational` does: `{:>3}` of 1 is `  1`).
impl fmt::Display for Rational {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let text = match self {
            Rational::Small(n, 1) => n.to_string(),
            Rational::Small(n, d) => format!("{n}/{d}"),
            Rational::Big(b) => {
                if b.is_integer() {
                    b.numer().to_string()
                } else {
                    format!("{}/{}", b.numer(), b.denom())
                }
            }
        };
        match text.strip_prefix('-') {
            Some(magnitude) => f.pad_integral(false, "", magnitude),
            None => f.pad_integral(true, "", &text),
        }
    }
}

impl fmt::Debug for Rational {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(self, f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn big(n: i64, d: i64) -> BigRational {
        BigRational::new(BigInt::from(n), BigInt::from(d))
    }

    proptest! {
        #[test]
        fn agrees_with_bigrational(a in any::<i64>(), b in 1i64..i64::MAX, c in any::<i64>(), d in 1i64..i64::MAX) {
            let (x, y) = (Rational::new(a, b), Rational::new(c, d));
            let (bx, by) = (big(a, b), big(c, d));
            prop_assert_eq!((&x + &y).to_big(), &bx + &by);
            prop_assert_eq!((&x - &y).to_big(), &bx - &by);
            prop_assert_eq!((&x * &y).to_big(), &bx * &by);
            prop_assert_eq!(x.cmp(&y), bx.cmp(&by));
            // Canonical: the same value has the same representation.
            prop_assert_eq!(Rational::from_big(&bx + &by), &x + &y);
            if c != 0 {
                prop_assert_eq!(x.checked_div(&y).unwrap().to_big(), &bx / &by);
            }
        }
    }

    proptest! {
        /// The big path (values beyond i128: cubes of i64 ratios), integers included.
        #[test]
        fn big_agrees_with_bigrational(a in any::<i64>(), b in 1i64..i64::MAX, c in any::<i64>(), d in 1i64..i64::MAX, int_a: bool, int_c: bool) {
            let (b, d) = (if int_a { 1 } else { b }, if int_c { 1 } else { d });
            let (x, y) = (Rational::new(a, b).pow(3).unwrap(), Rational::new(c, d).pow(3).unwrap());
            let (bx, by) = (big(a, b).pow(3), big(c, d).pow(3));
            prop_assert_eq!(&x * &y, Rational::from_big(&bx * &by));
            prop_assert_eq!(&x + &y, Rational::from_big(&bx + &by));
            prop_assert_eq!(&x - &y, Rational::from_big(&bx - &by));
            prop_assert_eq!((&x * &y).to_big(), &bx * &by);
        }
    }

    proptest! {
        /// What the front end, the IR and the synthesis took from `BigRational` before they
        /// used this type: division, truncation, the f64 value and the text (with width and
        /// sign flags, which the report's matrices use), on small and big values alike.
        #[test]
        fn replaces_bigrational(a in any::<i64>(), b in 1i64..i64::MAX, c in any::<i64>(), d in 1i64..i64::MAX, cube: bool) {
            let k = if cube { 3 } else { 1 };
            let (x, y) = (Rational::new(a, b).pow(k).unwrap(), Rational::new(c, d).pow(k).unwrap());
            let (bx, by) = (big(a, b).pow(k), big(c, d).pow(k));
            if c != 0 {
                prop_assert_eq!((&x / &y).to_big(), &bx / &by);
                let mut z = x.clone();
                z /= &y;
                prop_assert_eq!(z.to_big(), &bx / &by);
            }
            prop_assert_eq!(x.trunc(), bx.to_integer());
            prop_assert_eq!(x.to_f64(), num_traits::ToPrimitive::to_f64(&bx).unwrap());
            prop_assert_eq!(x.is_positive(), num_traits::Signed::is_positive(&bx));
            prop_assert_eq!(format!("{x}"), format!("{bx}"));
            prop_assert_eq!(format!("{x:>40}"), format!("{bx:>40}"));
            prop_assert_eq!(format!("{x:<30}|"), format!("{bx:<30}|"));
            prop_assert_eq!(format!("{x:+}"), format!("{bx:+}"));
            prop_assert_eq!(format!("{x:08}"), format!("{bx:08}"));
            prop_assert_eq!(Rational::ratio(BigInt::from(a), BigInt::from(b)), Rational::new(a, b));
            prop_assert_eq!(Rational::from_f64(x.to_f64()).map(|r| r.to_big()), BigRational::from_float(x.to_f64()));
        }
    }

    #[test]
    fn parses_decimals_exactly() {
        assert_eq!(
            Rational::parse("0.65381").unwrap(),
            Rational::new(65381, 100000)
        );
        assert_eq!(
            Rational::parse("-2.382").unwrap(),
            Rational::new(-2382, 1000)
        );
        assert_eq!(Rational::parse("1e-3").unwrap(), Rational::new(1, 1000));
        assert_eq!(Rational::parse("3/6").unwrap(), Rational::new(1, 2));
    }

    #[test]
    fn roots_and_powers() {
        assert_eq!(
            Rational::parse("80883.36").unwrap().root(2),
            Some(Rational::parse("284.4").unwrap())
        );
        assert_eq!(Rational::int(2).root(2), None);
        assert_eq!(Rational::int(-8).root(3), Some(Rational::int(-2)));
        assert_eq!(Rational::new(2, 3).pow(-2), Some(Rational::new(9, 4)));
        assert!(Rational::int(i64::MAX).pow(3).unwrap().to_big() > big(i64::MAX, 1));
    }

    #[test]
    fn intervals_enclose() {
        let r = Rational::new(1, 3);
        let i = r.to_interval();
        assert!(BigRational::from_float(i.lo).unwrap() < r.to_big());
        assert!(BigRational::from_float(i.hi).unwrap() > r.to_big());
        assert_eq!(
            Rational::new(1, 4).to_interval(),
            super::super::Interval::point(0.25)
        );
    }

    /// Negation by value: in place when the big value is not shared, a copy when it is
    /// (the other holder keeps its value), and canonical at the i128 boundary.
    #[test]
    fn negation_by_value() {
        let two127: BigInt = BigInt::one() << 127;
        let big_pos = Rational::from_integer(two127.clone());
        assert!(matches!(big_pos, Rational::Big(_)));
        assert_eq!(-big_pos, Rational::Small(i128::MIN, 1));
        let shared = Rational::ratio(two127.clone() + 1, BigInt::from(3));
        let other = shared.clone();
        let neg = -shared;
        assert_eq!(neg.to_big(), -other.to_big());
        assert!(!other.is_negative() && neg.is_negative());
        assert_eq!(-neg.clone(), other);
        assert_eq!(-&neg, other);
        assert_eq!(
            -Rational::Small(i128::MIN, 7),
            Rational::ratio(two127, BigInt::from(7))
        );
        assert_eq!(-Rational::new(-3, 4), Rational::new(3, 4));
    }
}
