//! Exact rationals with a small-integer fast path: consumes integers, `BigRational`s and
//! decimal-exact inputs, produces canonical `Rational` values (method.md section 3 needs
//! exact arithmetic for the symbolic part).
//!
//! A value is `Small(n, d)` (reduced, `d > 0`, both fit in i64) whenever it fits, and
//! `Big(..)` only when it does not, so the representation is canonical and derived equality
//! and hashing are value equality. Arithmetic on two small values runs in i128 and falls back
//! to `BigRational` only on overflow.

use num_bigint::BigInt;
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};
use std::cmp::Ordering;
use std::fmt;
use std::ops::{Add, Mul, Neg, Sub};

/// An exact rational number in canonical form (see the module docs).
#[derive(Clone, PartialEq, Eq, Hash)]
pub enum Rational {
    Small(i64, i64),
    Big(Box<BigRational>),
}

fn gcd_i128(mut a: i128, mut b: i128) -> i128 {
    a = a.abs();
    b = b.abs();
    while b != 0 {
        let t = a % b;
        a = b;
        b = t;
    }
    a
}

impl Rational {
    pub const ZERO: Rational = Rational::Small(0, 1);
    pub const ONE: Rational = Rational::Small(1, 1);

    pub fn int(n: i64) -> Rational {
        Rational::Small(n, 1)
    }

    /// `n / d`; `d` must not be 0 (returns 0 for `d == 0` rather than panicking — callers
    /// check divisors first).
    pub fn new(n: i64, d: i64) -> Rational {
        Rational::from_i128(n as i128, d as i128)
    }

    fn from_i128(n: i128, d: i128) -> Rational {
        if d == 0 {
            return Rational::ZERO;
        }
        let g = gcd_i128(n, d);
        let (mut n, mut d) = (n / g, d / g);
        if d < 0 {
            n = -n;
            d = -d;
        }
        match (i64::try_from(n), i64::try_from(d)) {
            (Ok(n), Ok(d)) => Rational::Small(n, d),
            _ => Rational::Big(Box::new(BigRational::new_raw(
                BigInt::from(n),
                BigInt::from(d),
            ))),
        }
    }

    /// From a `BigRational` (any form; it is reduced).
    pub fn from_big(r: BigRational) -> Rational {
        let r = if r.denom().is_negative() || !r.numer().gcd(r.denom()).is_one() {
            BigRational::new(r.numer().clone(), r.denom().clone())
        } else {
            r
        };
        match (r.numer().to_i64(), r.denom().to_i64()) {
            (Some(n), Some(d)) => Rational::Small(n, d),
            _ => Rational::Big(Box::new(r)),
        }
    }

    pub fn to_big(&self) -> BigRational {
        match self {
            Rational::Small(n, d) => BigRational::new_raw(BigInt::from(*n), BigInt::from(*d)),
            Rational::Big(b) => (**b).clone(),
        }
    }

    pub fn is_zero(&self) -> bool {
        matches!(self, Rational::Small(0, _))
    }

    pub fn is_one(&self) -> bool {
        matches!(self, Rational::Small(1, 1))
    }

    pub fn is_integer(&self) -> bool {
        match self {
            Rational::Small(_, d) => *d == 1,
            Rational::Big(b) => b.is_integer(),
        }
    }

    pub fn is_negative(&self) -> bool {
        match self {
            Rational::Small(n, _) => *n < 0,
            Rational::Big(b) => b.is_negative(),
        }
    }

    /// The value as an i64 if it is an integer that fits.
    pub fn to_i64(&self) -> Option<i64> {
        match self {
            Rational::Small(n, 1) => Some(*n),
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
            Rational::Small(n, d) => Some(Rational::from_i128(*d as i128, *n as i128)),
            Rational::Big(b) => Some(Rational::from_big(b.recip())),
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
                (*a as i128 * *d as i128).cmp(&(*c as i128 * *b as i128))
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
        match (self, o) {
            (Rational::Small(a, b), Rational::Small(c, d)) => {
                if *b == 1 && *d == 1 {
                    return match a.checked_add(*c) {
                        Some(s) => Rational::Small(s, 1),
                        None => Rational::from_i128(*a as i128 + *c as i128, 1),
                    };
                }
                let (a, b, c, d) = (*a as i128, *b as i128, *c as i128, *d as i128);
                // |a d|, |c b| < 2^126, so the sum fits in i128.
                Rational::from_i128(a * d + c * b, b * d)
            }
            _ => Rational::from_big(self.to_big() + o.to_big()),
        }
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
        match (self, o) {
            (Rational::Small(a, b), Rational::Small(c, d)) => {
                if *b == 1 && *d == 1 {
                    return match a.checked_mul(*c) {
                        Some(p) => Rational::Small(p, 1),
                        None => Rational::from_i128(*a as i128 * *c as i128, 1),
                    };
                }
                Rational::from_i128(*a as i128 * *c as i128, *b as i128 * *d as i128)
            }
            _ => Rational::from_big(self.to_big() * o.to_big()),
        }
    }
}

impl Neg for &Rational {
    type Output = Rational;
    fn neg(self) -> Rational {
        match self {
            Rational::Small(n, d) => match n.checked_neg() {
                Some(m) => Rational::Small(m, *d),
                None => Rational::from_i128(-(*n as i128), *d as i128),
            },
            Rational::Big(b) => Rational::from_big(-(**b).clone()),
        }
    }
}

impl Neg for Rational {
    type Output = Rational;
    fn neg(self) -> Rational {
        -&self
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

impl fmt::Display for Rational {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Rational::Small(n, 1) => write!(f, "{n}"),
            Rational::Small(n, d) => write!(f, "{n}/{d}"),
            Rational::Big(b) => {
                if b.is_integer() {
                    write!(f, "{}", b.numer())
                } else {
                    write!(f, "{}/{}", b.numer(), b.denom())
                }
            }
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
}
