//! Rigorous argument reduction for the interval trigonometric functions: consumes a finite
//! f64 `x`, produces the exact integer `k = floor(x / (pi/2))` (as a small residue and a
//! big integer) and an enclosure of `r = x - k pi/2` in [0, pi/2].
//!
//! x is a dyadic rational M 2^E, so x * (2/pi) is computed exactly against a fixed-point
//! enclosure of 2/pi with enough bits for every finite double (about 1300: x < 2^1024 and
//! no double comes closer than about 2^-62 to a multiple of pi/2, so 160 bits below the
//! binary point of x * 2/pi decide k with a wide margin). The enclosure of pi comes from
//! Machin's formula with a counted truncation error, computed once. Whatever the inputs,
//! an undecided floor (the enclosure of x * 2/pi straddling an integer) is reported as
//! `None`, never guessed.

use num_bigint::BigUint;
use num_integer::Integer;
use num_traits::{One, ToPrimitive, Zero};
use std::sync::OnceLock;

/// Fraction bits of the master enclosure of 2/pi: the largest double has exponent 971
/// over its 53-bit integer mantissa, plus [`GUARD`] bits below the binary point, plus
/// room.
const MASTER_BITS: u64 = 1400;

/// Bits of x * 2/pi kept below the binary point.
const GUARD: u64 = 160;

/// Fixed-point enclosures: 2/pi in [two_over_pi.0, two_over_pi.1] / 2^MASTER_BITS and
/// pi/2 in [half_pi.0, half_pi.1] (f64, outward).
struct Constants {
    two_over_pi: (BigUint, BigUint),
    half_pi: (f64, f64),
}

/// `sum_k (-1)^k / ((2k+1) n^(2k+1))` scaled by 2^bits, each term truncated: the result
/// is within `terms + 1` units of the true atan(1/n) 2^bits (one unit per truncated term,
/// one for the tail of the alternating series, which is below the first omitted term).
fn atan_inv(n: u32, bits: u64) -> (BigUint, u64) {
    let one = BigUint::one() << bits;
    let n2 = BigUint::from(n) * BigUint::from(n);
    let mut power = one / BigUint::from(n); // 2^bits / n^(2k+1), truncated
    let mut sum_pos = BigUint::zero();
    let mut sum_neg = BigUint::zero();
    let mut k: u64 = 0;
    while !power.is_zero() {
        let term = &power / BigUint::from(2 * k + 1);
        if k.is_multiple_of(2) {
            sum_pos += term;
        } else {
            sum_neg += term;
        }
        power /= &n2;
        k += 1;
    }
    // Truncating power itself loses less than one unit per step too; count both.
    (sum_pos - sum_neg, 2 * k + 2)
}

fn constants() -> &'static Constants {
    static C: OnceLock<Constants> = OnceLock::new();
    C.get_or_init(|| {
        // pi = 16 atan(1/5) - 4 atan(1/239) (Machin), at W bits with error <= err units.
        let w = MASTER_BITS + 64;
        let (a5, e5) = atan_inv(5, w);
        let (a239, e239) = atan_inv(239, w);
        let pi = a5 * 16u32 - a239 * 4u32;
        let err = BigUint::from(16 * e5 + 4 * e239);
        let (pi_lo, pi_hi) = (&pi - &err, &pi + &err);
        // 2/pi = 2^(W + MASTER_BITS + 1) / (pi 2^W) / 2^MASTER_BITS.
        let num = BigUint::one() << (w + MASTER_BITS + 1);
        let lo = &num / &pi_hi;
        let hi = num.div_ceil(&pi_lo);
        let half_pi = (
            to_f64_directed(&pi_lo, w + 1, false),
            to_f64_directed(&pi_hi, w + 1, true),
        );
        Constants {
            two_over_pi: (lo, hi),
            half_pi,
        }
    })
}

/// An enclosure of pi/2 in f64 (lower end below pi/2, upper end above).
pub(super) fn half_pi() -> (f64, f64) {
    constants().half_pi
}

/// `n / 2^shift` rounded down (`up == false`) or up, for n >= 0 with a value below 2^1000
/// (the callers' values are at most about 2). Gradual underflow is handled by widening.
pub(super) fn to_f64_directed(n: &BigUint, shift: u64, up: bool) -> f64 {
    if n.is_zero() {
        return 0.0;
    }
    let bits = n.bits();
    // t = the top 64 bits of n (exact when n has at most 64 bits), n = t 2^e (+ rest).
    let (t, e) = if bits > 64 {
        (
            (n >> (bits - 64)).to_u64().unwrap_or(u64::MAX),
            bits as i64 - 64,
        )
    } else {
        (n.to_u64().unwrap_or(u64::MAX), 0)
    };
    let exp = e - shift as i64;
    // u64 -> f64 rounds to nearest; one ulp outward covers that and the dropped bits
    // (t >= 2^63 when bits were dropped, so one ulp of t is 2^11 > 1).
    let near = t as f64;
    let base = if up { near.next_up() } else { near.next_down() };
    let v = scale2(base, exp);
    if v != 0.0 && v.abs() >= f64::MIN_POSITIVE {
        v
    } else if up {
        // The scaling rounded in the subnormal range: one more ulp outward.
        v.next_up()
    } else {
        v.next_down().max(0.0)
    }
}

/// `x 2^e` by exact power-of-two steps (exact while the result is a normal number).
fn scale2(mut x: f64, mut e: i64) -> f64 {
    while e > 0 {
        let s = e.min(1000);
        x *= f64::from_bits(((1023 + s) as u64) << 52);
        e -= s;
    }
    while e < 0 {
        let s = (-e).min(1000);
        x *= f64::from_bits(((1023 - s) as u64) << 52);
        e += s;
    }
    x
}

/// `x = k pi/2 + r` with `k` an exact integer and `r` in [0, pi/2] (enclosed).
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Reduced {
    /// k mod 4, in 0..4.
    pub quadrant: u8,
    /// k itself (sign and magnitude), for differences between the two ends of a box.
    pub negative: bool,
    pub magnitude: BigUint,
    /// An enclosure of r (outward rounded; may reach slightly below 0 or above pi/2).
    pub r: (f64, f64),
}

impl Reduced {
    /// `other.k - self.k`, or None when it is not small (at least 2^32).
    pub fn steps_to(&self, other: &Reduced) -> Option<i64> {
        let v = |x: &Reduced| -> Option<i64> {
            let m = x.magnitude.to_i64()?;
            Some(if x.negative { -m } else { m })
        };
        match (v(self), v(other)) {
            (Some(a), Some(b)) => b.checked_sub(a),
            _ if self.negative == other.negative => {
                let (a, b) = (&self.magnitude, &other.magnitude);
                let d = if a > b { a - b } else { b - a };
                let d = d.to_i64().filter(|d| *d < 1 << 32)?;
                // Same sign: k_other - k_self has the sign of |b| - |a| flipped for negatives.
                let pos = (b > a) != self.negative;
                Some(if pos { d } else { -d })
            }
            _ => None,
        }
    }
}

/// Reduces a finite `x`; None for non-finite input or when the floor is undecided (which
/// the precision chosen makes impossible for doubles, but the answer is never guessed).
pub(super) fn reduce(x: f64) -> Option<Reduced> {
    if !x.is_finite() {
        return None;
    }
    let c = constants();
    if x == 0.0 {
        return Some(Reduced {
            quadrant: 0,
            negative: false,
            magnitude: BigUint::zero(),
            r: (0.0, 0.0),
        });
    }
    // |x| = m 2^e exactly.
    let bits = x.abs().to_bits();
    let exp_field = (bits >> 52) as i64;
    let frac = bits & ((1u64 << 52) - 1);
    let (m, e) = if exp_field == 0 {
        (frac, -1074i64)
    } else {
        (frac | (1u64 << 52), exp_field - 1075)
    };
    // |x| 2/pi in [m T_lo, m T_hi] / 2^s with T at w fraction bits: s = w - e >= GUARD.
    let w = (e.max(0) as u64 + GUARD).min(MASTER_BITS);
    let drop = MASTER_BITS - w;
    let t_lo = &c.two_over_pi.0 >> drop;
    let t_hi = (&c.two_over_pi.1 >> drop) + 1u32;
    let s = (w as i64 - e) as u64;
    let mb = BigUint::from(m);
    let n_lo = &mb * t_lo;
    let n_hi = &mb * t_hi;
    let k = &n_lo >> s;
    if (&n_hi >> s) != k {
        return None;
    }
    let base = &k << s;
    let (f_lo, f_hi) = (n_lo - &base, n_hi - &base);
    // r' = frac * pi/2, outward.
    let (p_lo, p_hi) = c.half_pi;
    let r_lo = (to_f64_directed(&f_lo, s, false) * p_lo)
        .next_down()
        .max(0.0);
    let r_hi = (to_f64_directed(&f_hi, s, true) * p_hi).next_up();
    let quadrant = (&k % 4u32).to_u8().unwrap_or(0);
    if x > 0.0 {
        return Some(Reduced {
            quadrant,
            negative: false,
            magnitude: k,
            r: (r_lo, r_hi),
        });
    }
    // x = -|x| = -(k pi/2 + r') = (-k - 1) pi/2 + (pi/2 - r'); r' > 0 here because a
    // non-zero double is never a multiple of pi/2 (pi is irrational), and the floor was
    // decided, so the enclosure of r' is positive unless it underflowed to 0.
    let r = ((p_lo - r_hi).next_down(), (p_hi - r_lo).next_up());
    Some(Reduced {
        quadrant: ((4 - quadrant as u32 % 4 + 3) % 4) as u8,
        negative: true,
        magnitude: k + 1u32,
        r,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pi_enclosure_is_tight_and_correct() {
        let (lo, hi) = half_pi();
        assert!(lo < hi && hi - lo < 1e-15);
        assert!(lo <= std::f64::consts::FRAC_PI_2 && std::f64::consts::FRAC_PI_2 <= hi);
        let c = constants();
        // The fixed-point enclosure of 2/pi is a few units wide.
        assert!(&c.two_over_pi.1 - &c.two_over_pi.0 < BigUint::from(4u32));
    }

    #[test]
    fn small_arguments_reduce_to_the_obvious_quadrant() {
        let r = reduce(1.0).unwrap();
        assert_eq!((r.quadrant, r.negative), (0, false));
        assert!(r.r.0 <= 1.0 && 1.0 <= r.r.1);
        let r = reduce(2.0).unwrap();
        assert_eq!(r.quadrant, 1);
        let r = reduce(-1.0).unwrap();
        // -1 = -1 * pi/2 + (pi/2 - 1).
        assert_eq!((r.quadrant, r.negative), (3, true));
        assert_eq!(r.magnitude, BigUint::one());
        let want = std::f64::consts::FRAC_PI_2 - 1.0;
        assert!(r.r.0 <= want && want <= r.r.1, "{:?}", r.r);
        assert!(reduce(f64::INFINITY).is_none());
    }

    #[test]
    fn steps_between_ends() {
        let a = reduce(-1.0).unwrap();
        let b = reduce(2.0).unwrap();
        assert_eq!(a.steps_to(&b), Some(2));
        // One ulp of 1e15 is 0.125: at most one multiple of pi/2 between neighbours.
        let c = reduce(1e15).unwrap();
        let d = reduce(1e15_f64.next_up()).unwrap();
        assert!(matches!(c.steps_to(&d), Some(0..=1)));
        // One ulp of 1e300 spans about 1e284 multiples.
        let e = reduce(1e300).unwrap();
        assert_eq!(e.steps_to(&reduce(1e300_f64.next_up()).unwrap()), None);
        assert_eq!(reduce(-1e300).unwrap().steps_to(&e), None);
    }
}
