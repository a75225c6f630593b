//! Interval arithmetic with outward rounding: consumes f64 bounds, produces enclosures
//! (`Interval`, `IntervalBox`) that robc uses wherever it claims "for all q in Q"
//! (method.md sections 3, 4 and 6).
//!
//! Every operation that rounds moves its lower bound down and its upper bound up by at least
//! one unit in the last place (`f64::next_down` / `f64::next_up`), so the result contains the
//! exact real result for every point of the inputs. Basic arithmetic and `sqrt` are correctly
//! rounded by IEEE 754, so one ulp is enough; the transcendental functions (`exp`, `log`,
//! `sin`, `cos`, `tan`, `atan`, `tanh`, `atan2`) come from [`crate::numeric::math`] (the
//! `libm` crate, musl's algorithms, the same bits on every platform), which is not correctly
//! rounded but accurate to within 1 ulp (`atan2` and `tanh` about 2 ulp), so they are
//! widened by [`LIBM_ULPS`] ulps. `sin`, `cos` and `tan` call libm only on arguments in
//! [0, pi/2]: every finite argument is first reduced exactly by multiples of pi/2
//! (`reduce`), so the critical points and poles inside an interval are found for huge
//! arguments too (issue 18 item 1).
//!
//! Partial functions never return a silently wrong enclosure:
//! - `a / b` (the `Div` operator) returns [`Interval::ENTIRE`] when `b` contains 0 — an
//!   enclosure of nothing useful but still correct. [`Interval::checked_div`] returns
//!   [`DomainError::DivisionByZero`] instead; the derivation uses it to prove continuity.
//! - `sqrt`, `log`, `tan`, `atan2` and `powi` with a negative exponent return a
//!   [`DomainError`] when the input meets a point outside the function's domain (or a pole).

mod reduce;

use crate::numeric::math;
use std::fmt;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// Extra ulps by which results of the transcendental functions ([`crate::numeric::math`])
/// are widened: twice their worst error (see the module docs).
pub const LIBM_ULPS: u32 = 4;

/// A closed interval `[lo, hi]` of reals, `lo <= hi`; bounds may be infinite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    /// The lower bound.
    pub lo: f64,
    /// The upper bound.
    pub hi: f64,
}

/// Why a partial function has no enclosure on an input interval.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DomainError {
    /// The divisor (or base of a negative power) contains 0.
    DivisionByZero,
    /// `sqrt` of an interval with negative points.
    SqrtOfNegative,
    /// `log` of an interval with points <= 0.
    LogOfNonPositive,
    /// `tan` on an interval containing (or too close to decide) a pole pi/2 + k pi.
    TanPole,
    /// `atan2(y, x)` on a box that contains the origin or crosses the branch cut
    /// (x < 0, y = 0), where atan2 is discontinuous.
    Atan2Discontinuity,
    /// A NaN bound appeared (an input was not a valid interval).
    NotANumber,
}

impl fmt::Display for DomainError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            DomainError::DivisionByZero => "the divisor can be zero",
            DomainError::SqrtOfNegative => "the argument of sqrt can be negative",
            DomainError::LogOfNonPositive => "the argument of log can be zero or negative",
            DomainError::TanPole => "the argument of tan can reach a pole (pi/2 + k pi)",
            DomainError::Atan2Discontinuity => {
                "atan2 can be evaluated at the origin or across its branch cut (x < 0, y = 0)"
            }
            DomainError::NotANumber => "an interval bound is not a number",
        })
    }
}

impl std::error::Error for DomainError {}

#[inline]
fn down(x: f64) -> f64 {
    x.next_down()
}

#[inline]
fn up(x: f64) -> f64 {
    x.next_up()
}

fn down_n(mut x: f64, n: u32) -> f64 {
    for _ in 0..n {
        x = x.next_down();
    }
    x
}

fn up_n(mut x: f64, n: u32) -> f64 {
    for _ in 0..n {
        x = x.next_up();
    }
    x
}

/// Product with the set convention 0 * inf = 0 (an endpoint 0 times an unbounded endpoint).
#[inline]
fn mul_ext(a: f64, b: f64) -> f64 {
    if a == 0.0 || b == 0.0 { 0.0 } else { a * b }
}

impl Interval {
    /// The whole real line.
    pub const ENTIRE: Interval = Interval {
        lo: f64::NEG_INFINITY,
        hi: f64::INFINITY,
    };
    /// The point 0.
    pub const ZERO: Interval = Interval { lo: 0.0, hi: 0.0 };
    /// The point 1.
    pub const ONE: Interval = Interval { lo: 1.0, hi: 1.0 };

    /// `[lo, hi]`; the bounds are swapped if given in the wrong order.
    pub fn new(lo: f64, hi: f64) -> Interval {
        if lo <= hi {
            Interval { lo, hi }
        } else {
            Interval { lo: hi, hi: lo }
        }
    }

    /// The degenerate interval `[x, x]` (exact: `x` is taken as the real number it denotes).
    pub fn point(x: f64) -> Interval {
        Interval { lo: x, hi: x }
    }

    /// An enclosure of a real known only to within one rounding of `x` (for example a
    /// decimal constant converted to f64): `[next_down(x), next_up(x)]`.
    pub fn around(x: f64) -> Interval {
        Interval {
            lo: down(x),
            hi: up(x),
        }
    }

    fn rounded(lo: f64, hi: f64) -> Interval {
        Interval {
            lo: down(lo),
            hi: up(hi),
        }
    }

    fn libm(lo: f64, hi: f64) -> Interval {
        Interval {
            lo: down_n(lo, LIBM_ULPS),
            hi: up_n(hi, LIBM_ULPS),
        }
    }

    /// Whether a bound is NaN (an undefined result).
    pub fn is_nan(self) -> bool {
        self.lo.is_nan() || self.hi.is_nan()
    }

    /// Whether `x` lies in the interval.
    pub fn contains(self, x: f64) -> bool {
        self.lo <= x && x <= self.hi
    }

    /// Whether `other` is a subset of `self`.
    pub fn contains_interval(self, other: Interval) -> bool {
        self.lo <= other.lo && other.hi <= self.hi
    }

    /// Whether 0 lies in the interval.
    pub fn contains_zero(self) -> bool {
        self.contains(0.0)
    }

    /// Every point is > 0.
    pub fn is_positive(self) -> bool {
        self.lo > 0.0
    }

    /// Every point is < 0.
    pub fn is_negative(self) -> bool {
        self.hi < 0.0
    }

    /// `hi - lo`, rounded up.
    pub fn width(self) -> f64 {
        up(self.hi - self.lo)
    }

    /// A point inside the interval near its centre (finite when the interval is bounded;
    /// 0 for the entire line; the finite bound for a half line).
    pub fn midpoint(self) -> f64 {
        match (self.lo.is_finite(), self.hi.is_finite()) {
            (true, true) => {
                let m = self.lo + 0.5 * (self.hi - self.lo);
                m.clamp(self.lo, self.hi)
            }
            (false, false) => 0.0,
            (true, false) => self.lo,
            (false, true) => self.hi,
        }
    }

    /// The two halves `[lo, m]` and `[m, hi]` at the midpoint.
    pub fn bisect(self) -> (Interval, Interval) {
        let m = self.midpoint();
        (
            Interval { lo: self.lo, hi: m },
            Interval { lo: m, hi: self.hi },
        )
    }

    /// Largest absolute value of a point (the magnitude).
    pub fn mag(self) -> f64 {
        self.lo.abs().max(self.hi.abs())
    }

    /// Smallest absolute value of a point (the mignitude).
    pub fn mig(self) -> f64 {
        if self.contains_zero() {
            0.0
        } else {
            self.lo.abs().min(self.hi.abs())
        }
    }

    /// Smallest interval containing both.
    pub fn hull(self, other: Interval) -> Interval {
        Interval {
            lo: self.lo.min(other.lo),
            hi: self.hi.max(other.hi),
        }
    }

    /// Intersection, or `None` when disjoint.
    pub fn intersect(self, other: Interval) -> Option<Interval> {
        let lo = self.lo.max(other.lo);
        let hi = self.hi.min(other.hi);
        (lo <= hi).then_some(Interval { lo, hi })
    }

    /// Pointwise minimum `{min(x, y)}` (exact, no rounding).
    pub fn min(self, other: Interval) -> Interval {
        Interval {
            lo: self.lo.min(other.lo),
            hi: self.hi.min(other.hi),
        }
    }

    /// Pointwise maximum `{max(x, y)}` (exact, no rounding).
    pub fn max(self, other: Interval) -> Interval {
        Interval {
            lo: self.lo.max(other.lo),
            hi: self.hi.max(other.hi),
        }
    }

    /// `self / other`, or an error when `other` contains 0.
    pub fn checked_div(self, other: Interval) -> Result<Interval, DomainError> {
        if other.is_nan() || self.is_nan() {
            return Err(DomainError::NotANumber);
        }
        if other.contains_zero() {
            return Err(DomainError::DivisionByZero);
        }
        if self == Interval::ZERO {
            return Ok(Interval::ZERO);
        }
        let c = [
            self.lo / other.lo,
            self.lo / other.hi,
            self.hi / other.lo,
            self.hi / other.hi,
        ];
        Ok(Self::rounded(min4(c), max4(c)))
    }

    /// `1 / self`, or an error when `self` contains 0.
    pub fn recip(self) -> Result<Interval, DomainError> {
        Interval::ONE.checked_div(self)
    }

    /// `|x|` over the interval (exact).
    pub fn abs(self) -> Interval {
        if self.lo >= 0.0 {
            self
        } else if self.hi <= 0.0 {
            -self
        } else {
            Interval {
                lo: 0.0,
                hi: self.mag(),
            }
        }
    }

    /// `x^2`, tight (never negative).
    pub fn sqr(self) -> Interval {
        self.powi_nonneg_exp(2)
    }

    /// `x^n` for `n >= 0`: tight, computed by repeated outward-rounded multiplication of the
    /// magnitudes. Even powers are non-negative and use the mignitude as the lower end.
    fn powi_nonneg_exp(self, n: u32) -> Interval {
        if n == 0 {
            return Interval::ONE;
        }
        if n == 1 {
            return self;
        }
        // Power of a non-negative interval [a, b], a >= 0: [a^n rounded down, b^n rounded up].
        let pos_pow =
            |a: f64, b: f64| -> (f64, f64) { (pow_round(a, n, false), pow_round(b, n, true)) };
        if self.lo >= 0.0 {
            let (l, h) = pos_pow(self.lo, self.hi);
            Interval { lo: l, hi: h }
        } else if self.hi <= 0.0 {
            let (l, h) = pos_pow(-self.hi, -self.lo);
            if n.is_multiple_of(2) {
                Interval { lo: l, hi: h }
            } else {
                Interval { lo: -h, hi: -l }
            }
        } else if n.is_multiple_of(2) {
            Interval {
                lo: 0.0,
                hi: pow_round(self.mag(), n, true),
            }
        } else {
            Interval {
                lo: -pow_round(-self.lo, n, true),
                hi: pow_round(self.hi, n, true),
            }
        }
    }

    /// `x^n` for any integer `n`; a negative `n` is `1 / x^|n|` and fails when the
    /// interval contains 0.
    pub fn powi(self, n: i32) -> Result<Interval, DomainError> {
        if self.is_nan() {
            return Err(DomainError::NotANumber);
        }
        if n >= 0 {
            Ok(self.powi_nonneg_exp(n as u32))
        } else {
            self.powi_nonneg_exp(n.unsigned_abs()).recip()
        }
    }

    /// Encloses sqrt over the interval; a domain error if it reaches below 0.
    pub fn sqrt(self) -> Result<Interval, DomainError> {
        if self.is_nan() {
            return Err(DomainError::NotANumber);
        }
        if self.lo < 0.0 {
            return Err(DomainError::SqrtOfNegative);
        }
        // sqrt is correctly rounded (IEEE 754): one ulp outward is enough.
        Ok(Interval {
            lo: down(self.lo.sqrt()).max(0.0),
            hi: up(self.hi.sqrt()),
        })
    }

    /// Encloses exp over the interval.
    pub fn exp(self) -> Interval {
        let r = Self::libm(math::exp(self.lo), math::exp(self.hi));
        Interval {
            lo: r.lo.max(0.0),
            hi: r.hi,
        }
    }

    /// Encloses ln over the interval; a domain error unless it is positive.
    pub fn ln(self) -> Result<Interval, DomainError> {
        if self.is_nan() {
            return Err(DomainError::NotANumber);
        }
        if self.lo <= 0.0 {
            return Err(DomainError::LogOfNonPositive);
        }
        Ok(Self::libm(math::ln(self.lo), math::ln(self.hi)))
    }

    /// Encloses sin over the interval.
    pub fn sin(self) -> Interval {
        self.periodic(Trig::Sin)
    }

    /// Encloses cos over the interval.
    pub fn cos(self) -> Interval {
        self.periodic(Trig::Cos)
    }

    /// Shared by sin and cos. Both ends are reduced exactly ([`reduce`]): x = k pi/2 + r
    /// with k an exact integer, so the critical points j pi/2 inside the interval are the
    /// j with k_lo < j <= k_hi, decided for every finite argument (sin has its maxima at
    /// j = 1 mod 4 and its minima at j = 3 mod 4, cos at j = 0 and j = 2 mod 4). The values
    /// at the ends come from the reduced r in [0, pi/2], where libm is accurate. An
    /// unreducible end (non-finite) gives the whole range [-1, 1].
    fn periodic(self, f: Trig) -> Interval {
        let full = Interval::new(-1.0, 1.0);
        // A computed width of 6.3 or more is a true width above 2 pi.
        if !(self.lo.is_finite() && self.hi.is_finite()) || self.hi - self.lo >= 6.3 {
            return full;
        }
        let (Some(a), Some(b)) = (reduce::reduce(self.lo), reduce::reduce(self.hi)) else {
            return full;
        };
        let steps = match a.steps_to(&b) {
            Some(s @ 0..4) => s,
            _ => return full,
        };
        let at_a = f.at(a.quadrant, a.r);
        let at_b = f.at(b.quadrant, b.r);
        let mut lo = at_a.lo.min(at_b.lo);
        let mut hi = at_a.hi.max(at_b.hi);
        for j in 1..=steps {
            match (a.quadrant as i64 + j).rem_euclid(4) as u8 {
                q if q == f.max_quadrant() => hi = 1.0,
                q if q == (f.max_quadrant() + 2) % 4 => lo = -1.0,
                _ => {}
            }
        }
        Interval {
            lo: lo.max(-1.0),
            hi: hi.min(1.0),
        }
    }

    /// `tan`, or an error when the interval may contain a pole pi/2 + k pi. The ends are
    /// reduced exactly as for sin: a pole j pi/2 (j odd) lies inside exactly when some odd
    /// j has k_lo < j <= k_hi; an end within rounding of a pole counts as one.
    pub fn tan(self) -> Result<Interval, DomainError> {
        if self.is_nan() {
            return Err(DomainError::NotANumber);
        }
        if !(self.lo.is_finite() && self.hi.is_finite()) || self.hi - self.lo >= 3.2 {
            return Err(DomainError::TanPole);
        }
        let (Some(a), Some(b)) = (reduce::reduce(self.lo), reduce::reduce(self.hi)) else {
            return Err(DomainError::TanPole);
        };
        let steps = a.steps_to(&b).ok_or(DomainError::TanPole)?;
        let odd = |r: &reduce::Reduced| r.quadrant % 2 == 1;
        // k_hi = k_lo + steps; an odd j in (k_lo, k_hi] exists unless steps == 0, or
        // steps == 1 with k_hi even.
        if steps >= 2 || steps == 1 && odd(&b) {
            return Err(DomainError::TanPole);
        }
        let lo = Self::tan_reduced(&a)?.lo;
        let hi = Self::tan_reduced(&b)?.hi;
        Ok(Interval { lo, hi })
    }

    /// An enclosure of tan(k pi/2 + r): tan(r) for even k, -cos(r)/sin(r) for odd k; an
    /// enclosure of r that reaches the pole next to it is a pole.
    fn tan_reduced(x: &reduce::Reduced) -> Result<Interval, DomainError> {
        let (half_pi_lo, _) = reduce::half_pi();
        let (r_lo, r_hi) = x.r;
        if x.quadrant.is_multiple_of(2) {
            if r_hi >= half_pi_lo {
                return Err(DomainError::TanPole);
            }
            Ok(Self::libm(math::tan(r_lo), math::tan(r_hi)))
        } else {
            let cos_r = Trig::Cos.at(0, x.r);
            let sin_r = Trig::Sin.at(0, x.r);
            let cot = cos_r.checked_div(sin_r).map_err(|_| DomainError::TanPole)?;
            Ok(-cot)
        }
    }

    /// Encloses atan over the interval.
    pub fn atan(self) -> Interval {
        use std::f64::consts::FRAC_PI_2;
        let r = Self::libm(math::atan(self.lo), math::atan(self.hi));
        // atan's range is (-pi/2, pi/2); up(FRAC_PI_2) > pi/2 keeps the bound valid.
        Interval {
            lo: r.lo.max(down(-FRAC_PI_2)),
            hi: r.hi.min(up(FRAC_PI_2)),
        }
    }

    /// Encloses tanh over the interval.
    pub fn tanh(self) -> Interval {
        let r = Self::libm(math::tanh(self.lo), math::tanh(self.hi));
        Interval {
            lo: r.lo.max(-1.0),
            hi: r.hi.min(1.0),
        }
    }

    /// `atan2(self, x)` (self is y). Defined when the box does not contain the origin and
    /// does not meet the branch cut {x < 0, y = 0}; then atan2 is continuous on the box and,
    /// the box being convex and not containing the origin, its extreme angles are attained at
    /// corners.
    pub fn atan2(self, x: Interval) -> Result<Interval, DomainError> {
        let y = self;
        if y.is_nan() || x.is_nan() {
            return Err(DomainError::NotANumber);
        }
        if x.contains_zero() && y.contains_zero() {
            return Err(DomainError::Atan2Discontinuity);
        }
        if x.lo < 0.0 && y.contains_zero() {
            return Err(DomainError::Atan2Discontinuity);
        }
        let c = [
            math::atan2(y.lo, x.lo),
            math::atan2(y.lo, x.hi),
            math::atan2(y.hi, x.lo),
            math::atan2(y.hi, x.hi),
        ];
        if c.iter().any(|v| v.is_nan()) {
            return Err(DomainError::NotANumber);
        }
        Ok(Self::libm(min4(c), max4(c)))
    }
}

/// `a^n` for `a >= 0` by binary powering, every product rounded in direction `upward`.
fn pow_round(a: f64, n: u32, upward: bool) -> f64 {
    let step = |x: f64| if upward { up(x) } else { down(x).max(0.0) };
    let mut result = 1.0;
    let mut base = a;
    let mut e = n;
    while e > 0 {
        if e & 1 == 1 {
            result = if result == 1.0 {
                base
            } else {
                step(mul_ext(result, base))
            };
        }
        e >>= 1;
        if e > 0 {
            base = step(mul_ext(base, base));
        }
    }
    result
}

/// sin or cos, as [`Interval::periodic`] evaluates them on reduced arguments.
#[derive(Clone, Copy)]
enum Trig {
    Sin,
    Cos,
}

impl Trig {
    /// The residue of j mod 4 at whose points j pi/2 the function has its maxima (its
    /// minima are two quadrants on).
    fn max_quadrant(self) -> u8 {
        match self {
            Trig::Sin => 1,
            Trig::Cos => 0,
        }
    }

    /// An enclosure of the function at k pi/2 + r, r enclosed in [0, pi/2] (up to
    /// rounding): sin there is one of sin r, cos r, -sin r, -cos r by quadrant.
    fn at(self, quadrant: u8, (r_lo, r_hi): (f64, f64)) -> Interval {
        let shift = match self {
            Trig::Sin => 0,
            Trig::Cos => 1,
        };
        let (half_pi_lo, _) = reduce::half_pi();
        // sin increases on [-pi/2, pi/2]; cos decreases on [0, pi]. An r enclosure that
        // reaches past pi/2 (or below 0) may contain the maximum 1 itself.
        let sin_r = Interval::libm(
            math::sin(r_lo),
            if r_hi >= half_pi_lo {
                1.0
            } else {
                math::sin(r_hi)
            },
        );
        let cos_r = Interval::libm(
            math::cos(r_hi),
            if r_lo <= 0.0 { 1.0 } else { math::cos(r_lo) },
        );
        match (quadrant + shift) % 4 {
            0 => sin_r,
            1 => cos_r,
            2 => -sin_r,
            _ => -cos_r,
        }
    }
}

fn min4(c: [f64; 4]) -> f64 {
    c[0].min(c[1]).min(c[2]).min(c[3])
}

fn max4(c: [f64; 4]) -> f64 {
    c[0].max(c[1]).max(c[2]).max(c[3])
}

impl From<f64> for Interval {
    fn from(x: f64) -> Interval {
        Interval::point(x)
    }
}

impl fmt::Display for Interval {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "[{}, {}]", self.lo, self.hi)
    }
}

impl Neg for Interval {
    type Output = Interval;
    fn neg(self) -> Interval {
        Interval {
            lo: -self.hi,
            hi: -self.lo,
        }
    }
}

impl Add for Interval {
    type Output = Interval;
    fn add(self, o: Interval) -> Interval {
        // x + [0, 0] is exact.
        if o == Interval::ZERO {
            return self;
        }
        if self == Interval::ZERO {
            return o;
        }
        // A sum that rounds to 0 is exactly 0 (gradual underflow), so 0 is not widened.
        let (l, h) = (self.lo + o.lo, self.hi + o.hi);
        Interval {
            lo: if l == 0.0 { 0.0 } else { down(l) },
            hi: if h == 0.0 { 0.0 } else { up(h) },
        }
    }
}

impl Sub for Interval {
    type Output = Interval;
    fn sub(self, o: Interval) -> Interval {
        self + (-o)
    }
}

impl Mul for Interval {
    type Output = Interval;
    fn mul(self, o: Interval) -> Interval {
        // Products with an exact 0 or 1 are exact.
        if self == Interval::ZERO || o == Interval::ZERO {
            return Interval::ZERO;
        }
        if self == Interval::ONE {
            return o;
        }
        if o == Interval::ONE {
            return self;
        }
        let (a, b, c, d) = (self.lo, self.hi, o.lo, o.hi);
        // Ordered bounds (not NaN), none of them 0: the corner with the least and the one
        // with the greatest product follow from the signs. Rounding is monotone, so their
        // outward-rounded products are the least and greatest of the four rounded corners:
        // the same bits as the general case below, from two products (four when both
        // intervals contain 0 inside). A 0 bound takes the general case, whose exact-zero
        // convention is not monotone in this sense.
        if a <= b && c <= d && a != 0.0 && b != 0.0 && c != 0.0 && d != 0.0 {
            let (lo, hi) = if a > 0.0 {
                if c > 0.0 {
                    (a * c, b * d)
                } else if d < 0.0 {
                    (b * c, a * d)
                } else {
                    (b * c, b * d)
                }
            } else if b < 0.0 {
                if c > 0.0 {
                    (a * d, b * c)
                } else if d < 0.0 {
                    (b * d, a * c)
                } else {
                    (a * d, a * c)
                }
            } else if c > 0.0 {
                (a * d, b * d)
            } else if d < 0.0 {
                (b * c, a * c)
            } else {
                ((a * d).min(b * c), (a * c).max(b * d))
            };
            return Interval {
                lo: down(lo),
                hi: up(hi),
            };
        }
        self.mul_corners(o)
    }
}

impl Interval {
    /// The product from all four corners (the general case of `Mul`).
    fn mul_corners(self, o: Interval) -> Interval {
        // Round each corner product outward, except products with an exact 0 factor
        // (exactly 0; a non-zero product that underflows to 0 is still widened).
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for (x, y) in [
            (self.lo, o.lo),
            (self.lo, o.hi),
            (self.hi, o.lo),
            (self.hi, o.hi),
        ] {
            let p = mul_ext(x, y);
            if x == 0.0 || y == 0.0 {
                lo = lo.min(p);
                hi = hi.max(p);
            } else {
                lo = lo.min(down(p));
                hi = hi.max(up(p));
            }
        }
        Interval { lo, hi }
    }
}

/// Division; returns [`Interval::ENTIRE`] when the divisor contains 0 (see
/// [`Interval::checked_div`] for the checked form).
impl Div for Interval {
    type Output = Interval;
    fn div(self, o: Interval) -> Interval {
        self.checked_div(o).unwrap_or(Interval::ENTIRE)
    }
}

/// A box of intervals, one per uncertain parameter (the box Q or a piece of it).
#[derive(Clone, Debug, PartialEq)]
pub struct IntervalBox(pub Vec<Interval>);

impl IntervalBox {
    /// The box of these intervals, one per coordinate.
    pub fn new(intervals: Vec<Interval>) -> IntervalBox {
        IntervalBox(intervals)
    }

    /// The number of coordinates.
    pub fn dim(&self) -> usize {
        self.0.len()
    }

    /// Index of the widest side (the first one on ties), `None` for a 0-dimensional box.
    pub fn widest(&self) -> Option<usize> {
        let mut best: Option<(usize, f64)> = None;
        for (i, iv) in self.0.iter().enumerate() {
            let w = iv.width();
            if best.is_none_or(|(_, bw)| w > bw) {
                best = Some((i, w));
            }
        }
        best.map(|(i, _)| i)
    }

    /// Splits the widest side at its midpoint. A 0-dimensional box is returned twice.
    pub fn bisect_widest(&self) -> (IntervalBox, IntervalBox) {
        let mut a = self.clone();
        let mut b = self.clone();
        if let Some(i) = self.widest() {
            let (l, r) = self.0[i].bisect();
            a.0[i] = l;
            b.0[i] = r;
        }
        (a, b)
    }

    /// The two halves of the box along side `i` (which must exist).
    pub fn bisect_side(&self, i: usize) -> (IntervalBox, IntervalBox) {
        let (l, r) = self.0[i].bisect();
        let (mut a, mut b) = (self.clone(), self.clone());
        a.0[i] = l;
        b.0[i] = r;
        (a, b)
    }

    /// Splits at its midpoint the side that is widest relative to the same side of `scale`
    /// (the box a branch and bound started from), so that parameters of very different sizes
    /// are refined alike; sides of zero width in `scale` are never split. Falls back to
    /// [`IntervalBox::bisect_widest`] when no side qualifies.
    pub fn bisect_relative(&self, scale: &IntervalBox) -> (IntervalBox, IntervalBox) {
        let mut best: Option<(usize, f64)> = None;
        for (i, (iv, s)) in self.0.iter().zip(&scale.0).enumerate() {
            // Plain differences: `width` rounds up, which makes a point look 5e-324 wide.
            let range = s.hi - s.lo;
            if range > 0.0 && range.is_finite() {
                let w = (iv.hi - iv.lo) / range;
                if w > 0.0 && best.is_none_or(|(_, bw)| w > bw) {
                    best = Some((i, w));
                }
            }
        }
        let Some((i, _)) = best else {
            return self.bisect_widest();
        };
        self.bisect_side(i)
    }

    /// The centre point.
    pub fn midpoint(&self) -> Vec<f64> {
        self.0.iter().map(|i| i.midpoint()).collect()
    }

    /// The 2^dim corners, in binary order (bit i set: upper end of side i).
    pub fn vertices(&self) -> Vec<Vec<f64>> {
        let d = self.0.len();
        (0..(1usize << d))
            .map(|mask| {
                (0..d)
                    .map(|i| {
                        if mask >> i & 1 == 1 {
                            self.0[i].hi
                        } else {
                            self.0[i].lo
                        }
                    })
                    .collect()
            })
            .collect()
    }

    /// Whether the point (of the same dimension) lies in the box.
    pub fn contains(&self, point: &[f64]) -> bool {
        point.len() == self.0.len() && self.0.iter().zip(point).all(|(i, &x)| i.contains(x))
    }

    /// Largest side width.
    pub fn max_width(&self) -> f64 {
        self.0.iter().map(|i| i.width()).fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests;
