//! Decisions at one point of Q that do not trust f64 eigenvalues (issue 18 item 2): consumes
//! the closed-loop polynomial det(sI - A~(q) - b~(q) f) at a point q, exactly (rational
//! A~(q), b~(q)) or as an interval enclosure, and produces a three-valued Hurwitz verdict
//! and an enclosure of its spectral abscissa (bisection on shifted polynomials).
//!
//! An f64 eigenvalue solver can be wrong by far more than the margin (entries of 1e19 make
//! its absolute error about 2048): its results only choose where to look; every claim robc
//! prints about a point comes from here.

use super::{ClosedLoopPlant, closed_loop_charpoly_interval, kharitonov_hurwitz};
use crate::cas::{Interval, IntervalBox, Matrix, Rational, charpoly};
use crate::numeric::math;

/// The closed-loop polynomial at one point, highest power first.
#[derive(Clone, Debug)]
pub enum PointPoly {
    /// The exact coefficients (the point and the gains are exact).
    Exact(Vec<Rational>),
    /// Enclosures of the coefficients.
    Enclosed(Vec<Interval>),
}

/// Whether a polynomial (or every polynomial of an enclosure) is Hurwitz.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Every root in the open left half-plane.
    Hurwitz,
    /// A root with real part >= 0.
    NotHurwitz,
    /// The enclosure holds both kinds (or could not be decided).
    Unknown,
}

/// det(sI - A~(q) - b~(q) f) at `q`: exact when the plant is rational at q, else enclosed.
pub fn closed_loop_at(plant: &dyn ClosedLoopPlant, f: &[f64], q: &[f64]) -> Option<PointPoly> {
    let n = plant.dim();
    if let Some((a, b)) = plant.exact(q) {
        let fr: Option<Vec<Rational>> = f.iter().map(|&x| Rational::from_f64(x)).collect();
        if let Some(fr) = fr {
            let mut m: Matrix<Rational> = Matrix::zeros(n, n);
            for i in 0..n {
                for j in 0..n {
                    m.set(i, j, &a[i][j] + &(&b[i] * &fr[j]));
                }
            }
            return Some(PointPoly::Exact(charpoly(&m)));
        }
    }
    let point = IntervalBox::new(q.iter().map(|&x| Interval::point(x)).collect());
    let (a, b) = plant.enclose(&point)?;
    let f_iv: Vec<Interval> = f.iter().map(|&x| Interval::point(x)).collect();
    Some(PointPoly::Enclosed(closed_loop_charpoly_interval(
        &a, &b, &f_iv,
    )))
}

/// Routh's test on exact coefficients: Hurwitz iff every first-column entry is positive.
fn routh_exact(c: &[Rational]) -> bool {
    if c.is_empty() || c[0] <= Rational::ZERO {
        return false;
    }
    let mut r0: Vec<Rational> = c.iter().step_by(2).cloned().collect();
    let mut r1: Vec<Rational> = c.iter().skip(1).step_by(2).cloned().collect();
    for _ in 1..c.len() {
        let Some(lead) = r1.first().cloned() else {
            return false;
        };
        if lead <= Rational::ZERO {
            return false;
        }
        let Some(ratio) = r0[0].checked_div(&lead) else {
            return false;
        };
        let next: Vec<Rational> = (0..r0.len().saturating_sub(1))
            .map(|i| {
                let a = r0.get(i + 1).cloned().unwrap_or(Rational::ZERO);
                let b = r1.get(i + 1).cloned().unwrap_or(Rational::ZERO);
                &a - &(&ratio * &b)
            })
            .collect();
        r0 = r1;
        r1 = next;
        while r1.len() > 1 && r1.last().is_some_and(Rational::is_zero) {
            r1.pop();
        }
    }
    true
}

/// Routh's test on an enclosure: Hurwitz when Kharitonov's four polynomials are; not
/// Hurwitz when a coefficient is certainly <= 0 (the leading one positive) or the interval
/// Routh array reaches a certainly non-positive first-column entry after certainly
/// positive ones (every polynomial of the enclosure then fails Routh's criterion).
fn routh_enclosed(c: &[Interval]) -> Verdict {
    if c.is_empty() || c.iter().any(|x| x.is_nan()) || c[0].lo <= 0.0 {
        return Verdict::Unknown;
    }
    if kharitonov_hurwitz(c) {
        return Verdict::Hurwitz;
    }
    if c.iter().any(|x| x.hi <= 0.0) {
        return Verdict::NotHurwitz;
    }
    let mut r0: Vec<Interval> = c.iter().step_by(2).copied().collect();
    let mut r1: Vec<Interval> = c.iter().skip(1).step_by(2).copied().collect();
    for _ in 1..c.len() {
        let Some(&lead) = r1.first() else {
            return Verdict::Unknown;
        };
        if lead.hi <= 0.0 {
            return Verdict::NotHurwitz;
        }
        if lead.lo <= 0.0 {
            return Verdict::Unknown;
        }
        let ratio = r0[0] / lead;
        let next: Vec<Interval> = (0..r0.len().saturating_sub(1))
            .map(|i| {
                let a = r0.get(i + 1).copied().unwrap_or(Interval::ZERO);
                let b = r1.get(i + 1).copied().unwrap_or(Interval::ZERO);
                a - ratio * b
            })
            .collect();
        r0 = r1;
        r1 = next;
    }
    Verdict::Unknown
}

impl PointPoly {
    /// The Hurwitz verdict of the polynomial itself.
    pub fn verdict(&self) -> Verdict {
        self.shifted_verdict(0.0)
    }

    /// The verdict for p(s + sigma): Hurwitz exactly when every root has real part below
    /// sigma.
    fn shifted_verdict(&self, sigma: f64) -> Verdict {
        match self {
            PointPoly::Exact(c) => {
                let Some(s) = Rational::from_f64(sigma) else {
                    return Verdict::Unknown;
                };
                if routh_exact(&taylor_shift(c, &s)) {
                    Verdict::Hurwitz
                } else {
                    Verdict::NotHurwitz
                }
            }
            PointPoly::Enclosed(c) => routh_enclosed(&taylor_shift_enclosed(c, sigma)),
        }
    }

    /// Cauchy's bound: every root has modulus at most 1 + max |c_i / c_0|.
    fn root_bound(&self) -> Option<f64> {
        let b = match self {
            PointPoly::Exact(c) => {
                let lead = c.first()?.abs();
                c.iter()
                    .skip(1)
                    .filter_map(|x| x.abs().checked_div(&lead))
                    .map(|x| x.to_f64())
                    .fold(0.0, f64::max)
            }
            PointPoly::Enclosed(c) => {
                let lead = c.first()?.mig();
                if lead == 0.0 {
                    return None;
                }
                c.iter().skip(1).map(|x| x.mag() / lead).fold(0.0, f64::max)
            }
        };
        // The f64 quotient may round down: widen.
        let b = (1.0 + b) * (1.0 + 1e-12);
        b.is_finite().then_some(b)
    }

    /// An enclosure [lo, hi] of the spectral abscissa alpha (the largest real part of a
    /// root): alpha >= lo and alpha < hi, proven, to about 1e-7 relative. Tries `estimate`
    /// first (one test each way when the estimate is right); otherwise finds the binary
    /// exponent of |alpha| (about 11 tests) and bisects its mantissa (about 24). None when
    /// the sign of alpha is not decided.
    pub fn abscissa(&self, estimate: f64) -> Option<Abscissa> {
        const REL: f64 = 1e-7;
        if estimate.is_finite() && estimate != 0.0 {
            let t = REL * estimate.abs();
            let (lo, hi) = (estimate - t, estimate + t);
            if self.shifted_verdict(hi) == Verdict::Hurwitz
                && self.shifted_verdict(lo) == Verdict::NotHurwitz
            {
                return Some(Abscissa {
                    lo,
                    hi,
                    value: estimate,
                });
            }
        }
        self.bisect_abscissa(REL).map(|(lo, hi)| Abscissa {
            lo,
            hi,
            value: 0.5 * lo + 0.5 * hi,
        })
    }

    /// The search of [`PointPoly::abscissa`] without an estimate.
    fn bisect_abscissa(&self, rel: f64) -> Option<(f64, f64)> {
        let bound = self.root_bound()?;
        // alpha < 0: p(s - x) is Hurwitz iff x < |alpha|; alpha >= 0: p(s + x) is Hurwitz
        // iff x > alpha. `below(x)` says whether x lies below |alpha|.
        let negative = match self.verdict() {
            Verdict::Hurwitz => true,
            Verdict::NotHurwitz => false,
            Verdict::Unknown => return None,
        };
        let sign = if negative { -1.0 } else { 1.0 };
        let below = |x: f64| -> Option<bool> {
            match (self.shifted_verdict(sign * x), negative) {
                (Verdict::Unknown, _) => None,
                (v, true) => Some(v == Verdict::Hurwitz),
                (v, false) => Some(v == Verdict::NotHurwitz),
            }
        };
        let enclosure = |x_lo: f64, x_hi: f64| {
            if negative {
                (-x_hi, -x_lo)
            } else {
                (x_lo, x_hi)
            }
        };
        // |alpha| <= bound < 2^e_hi.
        let mut e_hi = math::log2(bound).ceil() as i32 + 1;
        let mut e_lo = -1074;
        if below(math::powi(2f64, e_hi))? {
            return None;
        }
        if !below(f64::from_bits(1))? {
            // |alpha| <= 2^-1074 (alpha = 0 for a root on the axis).
            return Some(enclosure(0.0, f64::from_bits(1)));
        }
        let pow2 = |e: i32| {
            if e < -1022 {
                f64::from_bits(1u64 << (e + 1074))
            } else {
                math::powi(2f64, e)
            }
        };
        while e_hi - e_lo > 1 {
            let mid = e_lo + (e_hi - e_lo) / 2;
            match below(pow2(mid)) {
                Some(true) => e_lo = mid,
                Some(false) => e_hi = mid,
                None => return Some(enclosure(pow2(e_lo), pow2(e_hi))),
            }
        }
        let (mut x_lo, mut x_hi) = (pow2(e_lo), pow2(e_hi));
        while x_hi - x_lo > rel * x_lo {
            let mid = x_lo + 0.5 * (x_hi - x_lo);
            if mid <= x_lo || mid >= x_hi {
                break;
            }
            match below(mid) {
                Some(true) => x_lo = mid,
                Some(false) => x_hi = mid,
                None => break,
            }
        }
        Some(enclosure(x_lo, x_hi))
    }
}

/// The coefficients of p(s + sigma), highest power first, by repeated synthetic division.
fn taylor_shift(c: &[Rational], sigma: &Rational) -> Vec<Rational> {
    let mut a = c.to_vec();
    let n = a.len();
    if sigma.is_zero() {
        return a;
    }
    for i in 0..n {
        for j in 1..n - i {
            let t = &a[j - 1] * sigma;
            a[j] = &a[j] + &t;
        }
    }
    a
}

fn taylor_shift_enclosed(c: &[Interval], sigma: f64) -> Vec<Interval> {
    let mut a = c.to_vec();
    let n = a.len();
    if sigma == 0.0 {
        return a;
    }
    let s = Interval::point(sigma);
    for i in 0..n {
        for j in 1..n - i {
            a[j] = a[j] + a[j - 1] * s;
        }
    }
    a
}

/// A proven enclosure of a spectral abscissa: alpha >= lo and alpha < hi; `value` is the
/// figure to print (the f64 estimate when it was confirmed, else the midpoint).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Abscissa {
    /// A proven lower bound.
    pub lo: f64,
    /// A proven strict upper bound.
    pub hi: f64,
    /// The figure to print.
    pub value: f64,
}

/// What robc may say about the closed loop at one point.
#[derive(Clone, Debug, PartialEq)]
pub struct PointCheck {
    /// Hurwitz, not, or undecided.
    pub verdict: Verdict,
    /// Whether the verdict came from exact arithmetic (else from an interval enclosure).
    pub exact: bool,
    /// A proven enclosure of the spectral abscissa, when one was found.
    pub abscissa: Option<Abscissa>,
}

/// Checks the closed loop at `q`: its Hurwitz verdict and its spectral abscissa, with the
/// f64 `estimate` tried first.
pub fn check_point(plant: &dyn ClosedLoopPlant, f: &[f64], q: &[f64], estimate: f64) -> PointCheck {
    let Some(p) = closed_loop_at(plant, f, q) else {
        return PointCheck {
            verdict: Verdict::Unknown,
            exact: false,
            abscissa: None,
        };
    };
    let verdict = p.verdict();
    PointCheck {
        verdict,
        exact: matches!(p, PointPoly::Exact(_)),
        abscissa: p.abscissa(estimate),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(n: i64) -> Rational {
        Rational::int(n)
    }

    #[test]
    fn exact_routh_and_shift() {
        // (s + 1)(s + 2)(s + 3) = s^3 + 6 s^2 + 11 s + 6: abscissa -1.
        let p = PointPoly::Exact(vec![r(1), r(6), r(11), r(6)]);
        assert_eq!(p.verdict(), Verdict::Hurwitz);
        let a = p.abscissa(-1.0).unwrap();
        assert!(a.lo <= -1.0 && -1.0 < a.hi && a.hi - a.lo < 1e-6 && a.value == -1.0);
        // A wrong estimate is replaced by bisection.
        let a = p.abscissa(2048.0).unwrap();
        assert!(a.lo <= -1.0 && -1.0 < a.hi && a.hi - a.lo < 1e-6, "{a:?}");
        assert!((a.value + 1.0).abs() < 1e-6);
        // s^3 + s^2 + s + 6 = (s + 2)(s^2 - s + 3): abscissa 1/2.
        let u = PointPoly::Exact(vec![r(1), r(1), r(1), r(6)]);
        assert_eq!(u.verdict(), Verdict::NotHurwitz);
        let a = u.abscissa(f64::NAN).unwrap();
        assert!(a.lo <= 0.5 && 0.5 < a.hi && a.hi - a.lo < 1e-6, "{a:?}");
        // s^2 + 1: roots on the axis are not Hurwitz; abscissa 0.
        let axis = PointPoly::Exact(vec![r(1), r(0), r(1)]);
        assert_eq!(axis.verdict(), Verdict::NotHurwitz);
        let a = axis.abscissa(0.0).unwrap();
        assert!(a.lo <= 0.0 && 0.0 < a.hi && a.hi < 1e-300, "{a:?}");
    }

    #[test]
    fn enclosed_routh_decides_only_what_it_can() {
        let iv = |a: f64, b: f64| Interval::new(a, b);
        let p = PointPoly::Enclosed(vec![
            iv(1.0, 1.0),
            iv(6.0, 6.0),
            iv(11.0, 11.0),
            iv(6.0, 6.0),
        ]);
        assert_eq!(p.verdict(), Verdict::Hurwitz);
        let u = PointPoly::Enclosed(vec![iv(1.0, 1.0), iv(1.0, 1.0), iv(1.0, 1.0), iv(6.0, 6.0)]);
        assert_eq!(u.verdict(), Verdict::NotHurwitz);
        // s^2 + [-1, 1] s + 1 holds both.
        let w = PointPoly::Enclosed(vec![iv(1.0, 1.0), iv(-1.0, 1.0), iv(1.0, 1.0)]);
        assert_eq!(w.verdict(), Verdict::Unknown);
    }

    #[test]
    fn the_issues_polynomial_is_hurwitz_exactly() {
        // s^3 + 2 s^2 + (q^64 + 1) s + 1 at q = 2 (issue 18 item 2): f64 eigenvalues of its
        // companion matrix claim a real part near 2048; the exact test says Hurwitz.
        let q64 = Rational::int(2).pow(64).unwrap();
        let p = PointPoly::Exact(vec![r(1), r(2), &q64 + &r(1), r(1)]);
        assert_eq!(p.verdict(), Verdict::Hurwitz);
        let a = p.abscissa(2048.0).unwrap();
        // The rightmost root is the real one near -1/K (the pair near +-4.3e9 j has real
        // part about -1): Hurwitz, with an abscissa of about -5.4e-20.
        let k = 2f64.powi(64);
        assert!(a.hi < 0.0 && (a.value * k + 1.0).abs() < 1e-5, "{a:?}");
    }
}
