//! Integer gcds for the exact arithmetic: consumes `u128`s and `BigInt`s, produces their
//! greatest common divisors (and gcd(c, d^k) without forming d^k).
//!
//! num-bigint's gcd is a binary (Stein) gcd that shifts the whole number once per bit, so
//! a gcd of two 300-bit numbers costs hundreds of multi-limb shifts and subtractions. Here
//! a multi-limb pair is first reduced by Lehmer steps (a 2 x 2 cofactor matrix computed on
//! the leading 63 bits replaces dozens of single quotient steps), and as soon as the
//! smaller operand fits in a `u128`, one remainder brings the other down and the rest is a
//! binary gcd on machine words.

use num_bigint::{BigInt, BigUint, Sign};
use num_integer::Integer;
use num_traits::{One, ToPrimitive, Zero};
use smallvec::SmallVec;

/// A binary gcd on one unsigned word type; `$finish(a, b)` may end the loop early with
/// gcd(a, b) for the odd `a` and the current `b` (the common power of two is restored).
macro_rules! binary_gcd {
    ($(#[$doc:meta])* $name:ident, $t:ty, $finish:expr) => {
        $(#[$doc])*
        pub fn $name(mut a: $t, mut b: $t) -> $t {
            if a == 0 {
                return b;
            }
            if b == 0 {
                return a;
            }
            let shift = (a | b).trailing_zeros();
            a >>= a.trailing_zeros();
            let finish: fn($t, $t) -> Option<$t> = $finish;
            loop {
                b >>= b.trailing_zeros();
                if a > b {
                    std::mem::swap(&mut a, &mut b);
                }
                b -= a;
                if b == 0 {
                    return a << shift;
                }
                if let Some(g) = finish(a, b) {
                    return g << shift;
                }
            }
        }
    };
}

binary_gcd!(
    /// gcd(a, b) on machine words (binary gcd); gcd(0, 0) = 0. Once both fit in one
    /// word, it finishes with word operations (half the cost).
    gcd_u128,
    u128,
    |a, b| ((a | b) >> 64 == 0).then(|| u128::from(gcd_u64(a as u64, b as u64)))
);

binary_gcd!(
    /// gcd(a, b) on one word (binary gcd); gcd(0, 0) = 0.
    gcd_u64,
    u64,
    |_, _| None
);

/// gcd(|a|, |b|) (non-negative; gcd(0, 0) = 0).
pub fn gcd_big(a: &BigInt, b: &BigInt) -> BigInt {
    BigInt::from(gcd_biguint(a.magnitude(), b.magnitude()))
}

/// lcm(|a|, |b|) (0 if either is 0).
pub fn lcm_big(a: &BigInt, b: &BigInt) -> BigInt {
    if a.is_zero() || b.is_zero() {
        return BigInt::zero();
    }
    // Usually b already divides a (shared denominators): one remainder, no gcd.
    if divides(b, a) {
        return BigInt::from(a.magnitude().clone());
    }
    let g = gcd_big(a, b);
    let l = if g.is_one() {
        a * b
    } else {
        div_big(a, &g) * b
    };
    BigInt::from(l.into_parts().1)
}

/// gcd(a, b) for unsigned big integers.
pub fn gcd_biguint(a: &BigUint, b: &BigUint) -> BigUint {
    let (a, b) = if a >= b { (a, b) } else { (b, a) };
    if b.is_zero() {
        return a.clone();
    }
    if let Some(bs) = b.to_u128() {
        return BigUint::from(gcd_u128_big(a, bs));
    }
    lehmer(a.clone(), b.clone())
}

/// gcd(a, b) for a big `a` and a word-sized `b > 0`: one remainder, then words.
fn gcd_u128_big(a: &BigUint, b: u128) -> u128 {
    let r = match a.to_u128() {
        Some(x) => x % b,
        None => div_rem_u128(a, b, false).1,
    };
    gcd_u128(b, r)
}

/// `(a / b, a % b)` truncated toward zero as num-bigint's (`b != 0`), with the
/// allocation-free [`div_rem_u128`] whenever `b` fits in two words.
pub fn div_rem_big(a: &BigInt, b: &BigInt) -> (BigInt, BigInt) {
    match b.magnitude().to_u128() {
        Some(m) if m != 0 => {
            let (q, r) = div_rem_u128(a.magnitude(), m, true);
            let qs = if a.sign() == b.sign() {
                Sign::Plus
            } else {
                Sign::Minus
            };
            (
                BigInt::from_biguint(qs, q),
                BigInt::from_biguint(a.sign(), BigUint::from(r)),
            )
        }
        _ => a.div_rem(b),
    }
}

/// Whether `b` (non-zero) divides `a`, with no quotient computed.
pub fn divides(b: &BigInt, a: &BigInt) -> bool {
    match b.magnitude().to_u128() {
        Some(m) if m != 0 => match a.magnitude().to_u128() {
            Some(x) => x % m == 0,
            None => div_rem_u128(a.magnitude(), m, false).1 == 0,
        },
        _ => (a % b).is_zero(),
    }
}

/// `a / b` truncated toward zero (`b != 0`); see [`div_rem_big`].
pub fn div_big(a: &BigInt, b: &BigInt) -> BigInt {
    div_rem_big(a, b).0
}

/// `(a / m, a % m)` for `m >= 1` that fits in two words, by schoolbook division over the
/// 64-bit limbs with no allocation but the quotient's (none when `want_quotient` is
/// false; the quotient is then 0). num-bigint's general division normalises both
/// operands into fresh vectors first, which costs several times more for such divisors.
pub fn div_rem_u128(a: &BigUint, m: u128, want_quotient: bool) -> (BigUint, u128) {
    if m == 0 {
        // Not reached (callers divide by non-zero values); no panic on any input.
        return (BigUint::zero(), 0);
    }
    let mut limbs: SmallVec<[u64; 16]> = a.iter_u64_digits().collect();
    let r = div_rem_limbs(&mut limbs, m);
    let q = if want_quotient {
        biguint_from_limbs(&limbs)
    } else {
        BigUint::zero()
    };
    (q, r)
}

/// The unsigned integer of little-endian 64-bit limbs.
pub fn biguint_from_limbs(x: &[u64]) -> BigUint {
    let digits: SmallVec<[u32; 32]> = x
        .iter()
        .flat_map(|&l| [l as u32, (l >> 32) as u32])
        .collect();
    BigUint::from_slice(&digits)
}

/// `x / m` in place over little-endian 64-bit limbs, returning `x % m`, for `m >= 1`
/// that fits in two words (`m == 0` leaves `x` and returns 0).
pub fn div_rem_limbs(x: &mut [u64], m: u128) -> u128 {
    if m == 0 {
        return 0;
    }
    if let Ok(m64) = u64::try_from(m) {
        // Two-by-one word steps: r < m < 2^64, so (r:x) / m fits in a word.
        let mut r: u64 = 0;
        for l in x.iter_mut().rev() {
            let n = (u128::from(r) << 64) | u128::from(*l);
            *l = (n / u128::from(m64)) as u64;
            r = (n % u128::from(m64)) as u64;
        }
        return u128::from(r);
    }
    // Three-by-two steps on the normalised divisor (top bit set): the estimate from the
    // leading words is at most 2 too large (Knuth, TAOCP 4.3.1, Theorem B).
    let s = m.leading_zeros();
    let mn = m << s;
    let m1 = (mn >> 64) as u64;
    let len = x.len();
    let mut r: u128 = 0; // < mn
    for i in (0..=len).rev() {
        // Limb i of (x << s), for i in 0..=len. Step i reads limbs i and i - 1 and
        // writes the quotient into limb i only, which no later (lower) step reads.
        let lo = if i == 0 || s == 0 {
            0
        } else {
            x[i - 1] >> (64 - s)
        };
        let hi = if i < len { x[i] << s } else { 0 };
        let xi = hi | lo;
        // N = r * 2^64 + xi < mn * 2^64; estimate q = floor(N / mn) from r / m1.
        let rh = (r >> 64) as u64;
        let mut qh: u64 = if rh >= m1 {
            u64::MAX
        } else {
            (r / u128::from(m1)) as u64
        };
        // N - qh * mn as a signed 192-bit value: (top word, low 128 bits).
        let prod_lo = u128::from(qh) * (mn & u128::from(u64::MAX));
        let prod_hi = u128::from(qh) * u128::from(m1);
        // qh * mn = prod_hi * 2^64 + prod_lo.
        let (p_low128, c1) = (prod_hi << 64).overflowing_add(prod_lo);
        let p_top = (prod_hi >> 64) as u64 + u64::from(c1);
        let n_low128 = (r << 64) | u128::from(xi);
        let n_top = (r >> 64) as u64;
        let (mut rem_lo, b1) = n_low128.overflowing_sub(p_low128);
        let mut rem_top = (n_top as i128) - (p_top as i128) - i128::from(b1);
        while rem_top < 0 {
            qh -= 1;
            let (v, c) = rem_lo.overflowing_add(mn);
            rem_lo = v;
            rem_top += i128::from(c);
        }
        r = rem_lo;
        // Quotient word i of (x << s) / mn is word i of x / m for i < len; the extra top
        // word is always 0 since x < 2^(64 len).
        if i < len {
            x[i] = qh;
        }
    }
    r >> s
}

/// Lehmer's gcd (Knuth, TAOCP 4.5.2, Algorithm L) for `a >= b > 0`, finishing in words.
fn lehmer(mut a: BigUint, mut b: BigUint) -> BigUint {
    loop {
        if b.is_zero() {
            return a;
        }
        if let Some(bs) = b.to_u128() {
            return BigUint::from(gcd_u128_big(&a, bs));
        }
        let bits = a.bits();
        // A quotient of more than a word: one plain division step.
        if bits - b.bits() >= 62 {
            let r = &a % &b;
            a = std::mem::replace(&mut b, r);
            continue;
        }
        // The leading 63 bits of both (same shift), so x >= y >= 0 and x < 2^63.
        let shift = bits - 63;
        let mut x = i128::from((&a >> shift).to_u64().unwrap_or(0));
        let mut y = i128::from((&b >> shift).to_u64().unwrap_or(0));
        let (mut ca, mut cb, mut cc, mut cd) = (1i128, 0i128, 0i128, 1i128);
        // Quotient steps are taken while the quotients of the two extreme cases agree,
        // so (ca, cb; cc, cd) are exactly the cofactors the full Euclid would produce.
        // Every cofactor and x + c stays within [-2^63, 2^63] (Knuth's bounds), so the
        // i128 arithmetic cannot overflow and the final cofactors fit in i64.
        loop {
            let (ya, yd) = (y + cc, y + cd);
            if ya == 0 || yd == 0 {
                break;
            }
            let q = (x + ca) / ya;
            if q != (x + cb) / yd {
                break;
            }
            (ca, cc) = (cc, ca - q * cc);
            (cb, cd) = (cd, cb - q * cd);
            (x, y) = (y, x - q * y);
        }
        if cb == 0 {
            let r = &a % &b;
            a = std::mem::replace(&mut b, r);
        } else {
            let (ai, bi) = (
                BigInt::from_biguint(Sign::Plus, a),
                BigInt::from_biguint(Sign::Plus, b),
            );
            let na = &ai * ca + &bi * cb;
            let nb = &ai * cc + &bi * cd;
            // The cofactors are those of exact Euclid steps, so both results are the
            // remainders of the sequence: non-negative.
            a = na.into_parts().1;
            b = nb.into_parts().1;
        }
    }
}

/// `(c / g, d^k / g)` for g = gcd(c, d^k) and `d >= 1`, without forming g or dividing by
/// anything larger than d. `d_pows[j]` must be d^j for j = 0..=k. A prime p with p^a || d
/// and p^b || c loses min(a, what is left) per round of g_i = gcd(rest, d), so k rounds
/// (stopping at the first g_i = 1) remove min(b, k a) in all, and
/// d^k / g = (d / g_1) ... (d / g_r) d^(k - r): every division is by a g_i <= d.
pub fn cancel_power(c: &BigInt, d: &BigInt, k: u32, d_pows: &[BigInt]) -> (BigInt, BigInt) {
    if let Some(dw) = d.to_u128().filter(|&w| w > 1) {
        return cancel_power_word(c, dw, k, d_pows);
    }
    let mut rest = c.clone();
    let mut den = BigInt::one();
    let mut rounds = 0;
    if !d.is_one() {
        while rounds < k {
            let g = gcd_big(&rest, d);
            if g.is_one() {
                break;
            }
            rest = div_big(&rest, &g);
            if g != *d {
                den *= div_big(d, &g);
            }
            rounds += 1;
        }
    }
    (rest, den * power(d, k - rounds, d_pows))
}

/// d^j, from the table `d_pows` (d^0, d^1, ..) when it is long enough.
pub fn power(d: &BigInt, j: u32, d_pows: &[BigInt]) -> BigInt {
    power_with(j, d_pows, || d.clone())
}

/// [`power`] with d built only when the table is too short (a word-sized d then costs no
/// BigInt on a table hit).
fn power_with(j: u32, d_pows: &[BigInt], d: impl FnOnce() -> BigInt) -> BigInt {
    d_pows
        .get(j as usize)
        .cloned()
        .unwrap_or_else(|| num_traits::pow(d(), j as usize))
}

/// [`cancel_power`] for a word-sized `d = dw > 1`. g_(i+1) divides g_i (its valuations
/// are capped by what is left of c), so gcd(rest, d) = gcd(rest, g_i): each round is one
/// division of the big rest by the word g_i, and a word gcd with the remainder only when
/// g_i does not divide it.
fn cancel_power_word(c: &BigInt, dw: u128, k: u32, d_pows: &[BigInt]) -> (BigInt, BigInt) {
    // The rest of c as limbs, divided in place: no allocation per round.
    let mut rest: SmallVec<[u64; 16]> = c.magnitude().iter_u64_digits().collect();
    let mut trial: SmallVec<[u64; 16]> = SmallVec::new();
    let mut cap = dw;
    // (d / g_1) ... (d / g_r), in a word while it fits.
    let mut den_w: u128 = 1;
    let mut den_big = BigInt::one();
    let mut rounds = 0;
    while rounds < k {
        trial.clear();
        trial.extend_from_slice(&rest);
        let r = div_rem_limbs(&mut trial, cap);
        if r == 0 {
            std::mem::swap(&mut rest, &mut trial);
        } else {
            cap = gcd_u128(cap, r);
            if cap == 1 {
                break;
            }
            div_rem_limbs(&mut rest, cap);
        }
        // cap = g_i divides d.
        let f = dw / cap;
        match den_w.checked_mul(f) {
            Some(p) => den_w = p,
            None => {
                den_big *= den_w;
                den_w = f;
            }
        }
        rounds += 1;
    }
    let mut den = power_with(k - rounds, d_pows, || BigInt::from(dw));
    if den_w != 1 {
        den *= den_w;
    }
    if !den_big.is_one() {
        den *= den_big;
    }
    (
        BigInt::from_biguint(c.sign(), biguint_from_limbs(&rest)),
        den,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A big integer from limbs (0 to 6 of them, so below, at and above the u128 size).
    fn big_strategy() -> impl Strategy<Value = BigInt> {
        (
            proptest::collection::vec(any::<u32>(), 0..12),
            any::<bool>(),
        )
            .prop_map(|(ds, neg)| {
                let m = BigUint::new(ds);
                BigInt::from_biguint(if neg { Sign::Minus } else { Sign::Plus }, m)
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(512))]
        #[test]
        fn big_gcd_matches_num_bigint(a in big_strategy(), b in big_strategy(), f in big_strategy()) {
            prop_assert_eq!(gcd_big(&a, &b), a.gcd(&b));
            prop_assert_eq!(lcm_big(&a, &b), a.lcm(&b));
            // With a large common factor, so the Lehmer steps run to a non-trivial gcd.
            let (x, y) = (&a * &f, &b * &f);
            prop_assert_eq!(gcd_big(&x, &y), x.gcd(&y));
        }

        #[test]
        fn word_gcd_matches_num_bigint(a: u128, b: u128, s in 0u32..100) {
            prop_assert_eq!(BigUint::from(gcd_u128(a, b)), BigUint::from(a).gcd(&BigUint::from(b)));
            // Operands that reach the one-word finish at different stages.
            let (x, y) = (a >> s, b >> (s / 2));
            prop_assert_eq!(BigUint::from(gcd_u128(x, y)), BigUint::from(x).gcd(&BigUint::from(y)));
        }

        #[test]
        fn cancel_power_matches_direct(c in big_strategy(), d in 1u64..=1_000_000, k in 0u32..6, e in 0u32..8, wide: bool) {
            // d beyond a word too (the rounds then use the Lehmer gcd).
            let d = if wide { BigInt::from(d).pow(7) } else { BigInt::from(d) };
            // c times some power of d, so the gcd is often large.
            let c = &c * num_traits::pow(d.clone(), e as usize);
            let dk = num_traits::pow(d.clone(), k as usize);
            let g = c.gcd(&dk);
            let pows: Vec<BigInt> = (0..=k).map(|j| num_traits::pow(d.clone(), j as usize)).collect();
            let want = if g.is_zero() { (c.clone(), dk.clone()) } else { (&c / &g, &dk / &g) };
            prop_assert_eq!(cancel_power(&c, &d, k, &pows), want.clone());
            prop_assert_eq!(cancel_power(&c, &d, k, &[]), want);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(1024))]
        #[test]
        fn word_division_matches_num_bigint(a in big_strategy(), lo: u64, hi: u64, small: bool) {
            let a = a.magnitude().clone();
            let m = if small { u128::from(lo) } else { (u128::from(hi) << 64) | u128::from(lo) };
            prop_assume!(m != 0);
            let (q, r) = div_rem_u128(&a, m, true);
            let mb = BigUint::from(m);
            prop_assert_eq!(&q, &(&a / &mb));
            prop_assert_eq!(BigUint::from(r), &a % &mb);
            prop_assert_eq!(div_rem_u128(&a, m, false).1, r);
            for sa in [Sign::Plus, Sign::Minus] {
                for sb in [Sign::Plus, Sign::Minus] {
                    let (x, y) = (BigInt::from_biguint(sa, a.clone()), BigInt::from_biguint(sb, mb.clone()));
                    prop_assert_eq!(div_rem_big(&x, &y), x.div_rem(&y));
                }
            }
            // Exact multiples and their neighbours (remainders 0 and m - 1).
            let x = &a * &mb;
            prop_assert_eq!(div_rem_u128(&x, m, true), (a.clone(), 0));
            if !x.is_zero() {
                let y = &x - 1u32;
                prop_assert_eq!(BigUint::from(div_rem_u128(&y, m, true).1), &y % &mb);
            }
        }
    }

    #[test]
    fn consecutive_fibonacci_numbers_are_coprime() {
        // The worst case of Euclid: every quotient is 1.
        let (mut a, mut b) = (BigUint::one(), BigUint::one());
        for _ in 0..400 {
            let t = &a + &b;
            a = std::mem::replace(&mut b, t);
        }
        assert!(gcd_biguint(&a, &b).is_one());
        let f = BigUint::from(3u32).pow(100);
        assert_eq!(gcd_biguint(&(&a * &f), &(&b * &f)), f);
    }
}
