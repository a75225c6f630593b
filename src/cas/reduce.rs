//! Reduction of c / (e d^k) in machine words, for the cleared-denominator route of
//! `matrix::charpoly_and_adj_b_packed` (method.md section 3): consumes the integer
//! coefficients the packed engine produces (two's complement limbs) and the split of e
//! and d into small primes and a cofactor, produces the reduced [`Rational`].
//!
//! The denominators of a model's entries are mostly products of small primes (decimal
//! constants give powers of 2 and 5) times a few larger factors. With d = prod p^a_p * m
//! over the primes below 64 and m coprime to them, gcd(c, e d^k) is the product of
//! p^min(v_p(c), cap_p) and of gcd(c, m_e) gcd(c', m^k). Each valuation is found by
//! exact divisions by p^j (Hensel's division by an odd word: a multiplication by its
//! inverse modulo 2^64 per limb, no hardware division), and gcd(c, m) for a word m is
//! gcd(B, m) where B is the borrow the same division leaves (c = Q m - B 2^(64 L) and m is
//! odd). So a reduction is a few passes over c's limbs, on the stack, and one binary gcd
//! of words per round; the general gcd route ([`super::poly::PowerDivisor`]) stays for
//! cofactors that do not fit a word.

use super::gcd::gcd_u64;
use super::packed::{Int, is_negative, negate};
use super::poly::PowerDivisor;
use super::rational::Rational;
use num_bigint::{BigInt, Sign};
use num_traits::{One, Zero};
use smallvec::SmallVec;
use std::cell::{OnceCell, RefCell};

/// The odd primes split off a denominator before its cofactor (2 is handled by shifts).
const SMALL_PRIMES: [u64; 17] = [
    3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53, 59, 61,
];

/// The most limbs a coefficient or e d^k may have for the word route (2,560 bits);
/// larger ones take the general route.
const CAP: usize = 40;

/// A magnitude of at most [`CAP`] limbs on the stack, little-endian, no zero limb on
/// top once trimmed.
#[derive(Clone)]
struct Num {
    len: usize,
    w: [u64; CAP],
}

impl Num {
    fn zero() -> Num {
        Num {
            len: 0,
            w: [0; CAP],
        }
    }

    fn limbs(&self) -> &[u64] {
        &self.w[..self.len]
    }

    /// Drops the zero limbs at the top.
    fn trim(&mut self) {
        while self.len > 0 && self.w[self.len - 1] == 0 {
            self.len -= 1;
        }
    }

    /// `self *= w` (the product must fit; every caller multiplies divisors of a value
    /// that does).
    fn mul_word(&mut self, m: u64) {
        let mut carry = 0u64;
        for l in &mut self.w[..self.len] {
            let p = u128::from(*l) * u128::from(m) + u128::from(carry);
            *l = p as u64;
            carry = (p >> 64) as u64;
        }
        if carry != 0 && self.len < CAP {
            self.w[self.len] = carry;
            self.len += 1;
        }
    }

    /// `self >>= s` for `s` below the bit length.
    fn shift_right(&mut self, s: u32) {
        if s == 0 {
            return;
        }
        let (words, bits) = ((s / 64) as usize, s % 64);
        let words = words.min(self.len);
        self.w.copy_within(words..self.len, 0);
        self.len -= words;
        if bits > 0 {
            let len = self.len;
            for i in 0..len {
                let hi = if i + 1 < len {
                    self.w[i + 1] << (64 - bits)
                } else {
                    0
                };
                self.w[i] = (self.w[i] >> bits) | hi;
            }
        }
        self.trim();
    }

    /// `self <<= s` (the result must fit).
    fn shift_left(&mut self, s: u32) {
        let (words, bits) = ((s / 64) as usize, s % 64);
        if bits > 0 {
            let mut carry = 0u64;
            for l in &mut self.w[..self.len] {
                let v = *l;
                *l = (v << bits) | carry;
                carry = v >> (64 - bits);
            }
            if carry != 0 && self.len < CAP {
                self.w[self.len] = carry;
                self.len += 1;
            }
        }
        if words > 0 && self.len + words <= CAP {
            self.w.copy_within(0..self.len, words);
            self.w[..words].fill(0);
            self.len += words;
        }
    }
}

/// The inverse of an odd `q` modulo 2^64 (Newton's iteration: each step doubles the
/// number of correct low bits, from the 5 of `3q xor 2`).
const fn inverse_mod_word(q: u64) -> u64 {
    let mut inv = q.wrapping_mul(3) ^ 2;
    let mut i = 0;
    while i < 4 {
        inv = inv.wrapping_mul(2u64.wrapping_sub(q.wrapping_mul(inv)));
        i += 1;
    }
    inv
}

/// Hensel's division of `x` by the odd word `q` (`inv` its inverse modulo 2^64): writes
/// Q into `out` (trimmed) and returns B with x = Q q - B 2^(64 len). B = 0 exactly when q
/// divides x (B < q, and B = q would make x negative), and gcd(x, q) = gcd(B, q).
fn hensel_div(x: &Num, q: u64, inv: u64, out: &mut Num) -> u64 {
    let mut borrow = 0u64;
    for (o, &l) in out.w.iter_mut().zip(x.limbs()) {
        let (t, under) = l.overflowing_sub(borrow);
        let qi = t.wrapping_mul(inv);
        *o = qi;
        // hi < q <= 2^64 - 1, so hi + 1 does not overflow.
        borrow = ((u128::from(qi) * u128::from(q)) >> 64) as u64 + u64::from(under);
    }
    out.len = x.len;
    out.trim();
    borrow
}

/// The trailing zero bits of a non-zero magnitude.
fn trailing_zeros(x: &[u64]) -> u32 {
    let mut z = 0;
    for &l in x {
        if l != 0 {
            return z + l.trailing_zeros();
        }
        z += 64;
    }
    z
}

/// The largest exponent of an odd small prime whose power fits a word (3^40 < 2^64).
const MAX_CHUNK: usize = 40;

/// For each odd small prime p: p^j for j = 0..=J (J the largest with p^J < 2^64, zeros
/// beyond), the inverses of those powers modulo 2^64, and J.
struct PrimeTables {
    pow: [[u64; MAX_CHUNK + 1]; SMALL_PRIMES.len()],
    inv: [[u64; MAX_CHUNK + 1]; SMALL_PRIMES.len()],
    chunk: [u32; SMALL_PRIMES.len()],
}

static TABLES: PrimeTables = {
    let mut t = PrimeTables {
        pow: [[0; MAX_CHUNK + 1]; SMALL_PRIMES.len()],
        inv: [[0; MAX_CHUNK + 1]; SMALL_PRIMES.len()],
        chunk: [0; SMALL_PRIMES.len()],
    };
    let mut i = 0;
    while i < SMALL_PRIMES.len() {
        let p = SMALL_PRIMES[i];
        let pinv = inverse_mod_word(p);
        let (mut x, mut xi, mut j) = (1u64, 1u64, 0usize);
        loop {
            t.pow[i][j] = x;
            t.inv[i][j] = xi;
            match x.checked_mul(p) {
                Some(next) if j < MAX_CHUNK => {
                    x = next;
                    xi = xi.wrapping_mul(pinv);
                    j += 1;
                }
                _ => break,
            }
        }
        t.chunk[i] = j as u32;
        i += 1;
    }
    t
};

/// The exponent of the odd small prime `SMALL_PRIMES[i]` in the non-zero word `b`
/// (divisibility of a word by an odd p: b p^-1 mod 2^64 <= (2^64 - 1) / p).
fn word_valuation(i: usize, mut b: u64) -> u32 {
    let (p, inv) = (SMALL_PRIMES[i], TABLES.inv[i][1]);
    let limit = u64::MAX / p;
    let mut v = 0;
    loop {
        let q = b.wrapping_mul(inv);
        if q > limit {
            return v;
        }
        b = q;
        v += 1;
    }
}

/// Divides the magnitude `x` by p^v, p = `SMALL_PRIMES[i]`, for the largest v <= `cap`
/// with p^v dividing it, and returns v: per word-sized chunk of p^j one Hensel division,
/// whose borrow B gives the rest of the valuation when p^j does not divide x
/// (gcd(x, p^j) = gcd(B, p^j)), so at most one more pass.
fn remove_prime<'n>(i: usize, cap: u32, x: &mut &'n mut Num, tmp: &mut &'n mut Num) -> u32 {
    let chunk = TABLES.chunk[i];
    let mut v = 0;
    while v < cap {
        let j = chunk.min(cap - v) as usize;
        let b = hensel_div(x, TABLES.pow[i][j], TABLES.inv[i][j], tmp);
        if b == 0 {
            std::mem::swap(x, tmp);
            v += j as u32;
            continue;
        }
        // B < p^j, so its valuation is below j.
        let w = word_valuation(i, b) as usize;
        if w > 0 {
            hensel_div(x, TABLES.pow[i][w], TABLES.inv[i][w], tmp);
            std::mem::swap(x, tmp);
            v += w as u32;
        }
        break;
    }
    v
}

/// A positive integer as 2^twos * prod p^exp (odd primes below 64) * cofactor, the
/// cofactor a word coprime to those primes.
#[derive(Clone, Debug, Default)]
pub(crate) struct Split {
    twos: u32,
    /// (index into [`SMALL_PRIMES`], exponent), exponents > 0.
    odd: SmallVec<[(usize, u32); 6]>,
    cofactor: u64,
}

impl Split {
    /// The split of `n > 0`, or `None` when its cofactor needs more than a word.
    pub(crate) fn of(n: &BigInt) -> Option<Split> {
        if n.sign() != Sign::Plus {
            return None;
        }
        if n.is_one() {
            return Some(Split {
                twos: 0,
                odd: SmallVec::new(),
                cofactor: 1,
            });
        }
        let (mut a, mut b) = (Num::zero(), Num::zero());
        for l in n.magnitude().iter_u64_digits() {
            if a.len == CAP {
                return None;
            }
            a.w[a.len] = l;
            a.len += 1;
        }
        let (mut x, mut tmp) = (&mut a, &mut b);
        let twos = trailing_zeros(x.limbs());
        x.shift_right(twos);
        let mut odd = SmallVec::new();
        for i in 0..SMALL_PRIMES.len() {
            if x.limbs() == [1] {
                break;
            }
            let e = remove_prime(i, u32::MAX, &mut x, &mut tmp);
            if e > 0 {
                odd.push((i, e));
            }
        }
        let cofactor = match x.limbs() {
            [] => 1,
            [w] => *w,
            _ => return None,
        };
        Some(Split {
            twos,
            odd,
            cofactor,
        })
    }
}

/// The reduction of c / (e d^k) for one k, from the splits of e and d.
#[derive(Clone, Debug)]
pub(crate) struct WordReducer {
    /// The exponent of 2 in e d^k.
    twos: u32,
    /// (index into [`SMALL_PRIMES`], exponent of p in e d^k) for the odd small primes
    /// that divide it.
    odd: SmallVec<[(usize, u32); 6]>,
    /// e's cofactor (appears once) and d's (appears k times).
    cof_e: u64,
    cof_d: u64,
    k: u32,
    /// Whether e d^k surely fits [`CAP`] limbs (so does every divisor of it).
    fits: bool,
}

impl WordReducer {
    /// The reducer for e d^k.
    pub(crate) fn new(e: &Split, d: &Split, k: u32) -> WordReducer {
        // The exponents of e d^k: the two sorted lists merged.
        let mut odd: SmallVec<[(usize, u32); 6]> = SmallVec::new();
        let (mut i, mut j) = (0, 0);
        while i < e.odd.len() || j < d.odd.len() {
            let pe = e.odd.get(i).map_or(usize::MAX, |t| t.0);
            let pd = d.odd.get(j).map_or(usize::MAX, |t| t.0);
            let p = pe.min(pd);
            let mut a = 0u32;
            if pe == p {
                a = e.odd[i].1;
                i += 1;
            }
            if pd == p {
                a = a.saturating_add(d.odd[j].1.saturating_mul(k));
                j += 1;
            }
            if a > 0 {
                odd.push((p, a));
            }
        }
        let twos = e.twos.saturating_add(d.twos.saturating_mul(k));
        let cof_d = if k == 0 { 1 } else { d.cofactor };
        // Bits of e d^k, bounded above: p < 2^6 for every small prime.
        let bits = u64::from(twos)
            + odd
                .iter()
                .map(|&(_, a): &(usize, u32)| 6 * u64::from(a))
                .sum::<u64>()
            + 64
            + 64 * u64::from(k);
        WordReducer {
            twos,
            odd,
            cof_e: e.cofactor,
            cof_d,
            k,
            fits: bits < 64 * CAP as u64,
        }
    }

    /// `c / (e d^k)` reduced, `c` in two's complement limbs; `None` when c or e d^k
    /// could need more than [`CAP`] limbs.
    pub(crate) fn divide(&self, c: &[u64], scratch: &mut Scratch) -> Option<Rational> {
        if !self.fits || c.len() > CAP {
            return None;
        }
        if self.twos == 0 && self.odd.is_empty() && self.cof_e == 1 && self.cof_d == 1 {
            // e d^k = 1: the integer itself.
            return Some(integer(c));
        }
        let negative = is_negative(c);
        let Scratch { a, b, den } = scratch;
        a.w[..c.len()].copy_from_slice(c);
        a.len = c.len();
        if negative {
            negate(&mut a.w[..a.len]);
        }
        a.trim();
        if a.len == 0 {
            return Some(Rational::ZERO);
        }
        let (mut x, mut tmp) = (a, b);
        // The denominator left after cancelling, built up as a product.
        den.w[0] = 1;
        den.len = 1;
        let v2 = trailing_zeros(x.limbs()).min(self.twos);
        x.shift_right(v2);
        for &(i, cap) in &self.odd {
            let v = remove_prime(i, cap, &mut x, &mut tmp);
            // p^(cap - v) stays in the denominator.
            let mut left = cap - v;
            while left > 0 {
                let j = TABLES.chunk[i].min(left);
                den.mul_word(TABLES.pow[i][j as usize]);
                left -= j;
            }
        }
        // e's cofactor, once: gcd(x, m_e) = gcd(B, m_e).
        if self.cof_e > 1 {
            let g = cancel_word(&mut x, &mut tmp, self.cof_e);
            if g != self.cof_e {
                den.mul_word(self.cof_e / g);
            }
        }
        // d's cofactor m, k times: rounds g_i = gcd(rest, g_(i-1)) as in
        // `gcd::cancel_power`, the first with g_0 = m.
        if self.cof_d > 1 {
            let mut cap = self.cof_d;
            let mut rounds = 0;
            while rounds < self.k {
                let g = cancel_word(&mut x, &mut tmp, cap);
                if g == 1 {
                    break;
                }
                cap = g;
                if g != self.cof_d {
                    den.mul_word(self.cof_d / g);
                }
                rounds += 1;
            }
            for _ in rounds..self.k {
                den.mul_word(self.cof_d);
            }
        }
        den.shift_left(self.twos - v2);
        Some(coprime_ratio(negative, x.limbs(), den.limbs()))
    }
}

/// The working numbers of [`WordReducer::divide`], reused from call to call (only the
/// limbs below each length are ever read).
pub(crate) struct Scratch {
    a: Num,
    b: Num,
    den: Num,
}

impl Scratch {
    pub(crate) fn new() -> Scratch {
        Scratch {
            a: Num::zero(),
            b: Num::zero(),
            den: Num::zero(),
        }
    }
}

/// Divides `x` by g = gcd(x, q) for an odd word `q` and returns g.
fn cancel_word<'n>(x: &mut &'n mut Num, tmp: &mut &'n mut Num, q: u64) -> u64 {
    let b = hensel_div(x, q, inverse_mod_word(q), tmp);
    if b == 0 {
        std::mem::swap(x, tmp);
        return q;
    }
    let g = gcd_u64(q, b);
    if g > 1 {
        // g divides x exactly, so the borrow is 0.
        hensel_div(x, g, inverse_mod_word(g), tmp);
        std::mem::swap(x, tmp);
    }
    g
}

/// The division by e d^k for each k of one computation: in words when e and d split
/// ([`Split::of`]), by the general gcd route otherwise.
pub(crate) struct PowerDivisors<'a> {
    d: &'a BigInt,
    e: &'a BigInt,
    /// d^j for j = 0..n, built when the general route is first taken.
    d_pows: OnceCell<Vec<BigInt>>,
    n: usize,
    /// One [`WordReducer`] per k, empty when e or d does not split.
    words: Vec<WordReducer>,
    /// e = d = 1: every coefficient is its own quotient.
    ones: bool,
    scratch: RefCell<Scratch>,
}

impl<'a> PowerDivisors<'a> {
    /// The divisors by e d^k for k = 0..n, `split_d` d's [`Split`] if it has one.
    pub(crate) fn new(
        d: &'a BigInt,
        split_d: Option<&Split>,
        e: &'a BigInt,
        n: usize,
    ) -> PowerDivisors<'a> {
        let words = match (split_d, Split::of(e)) {
            (Some(sd), Some(se)) => (0..n)
                .map(|k| WordReducer::new(&se, sd, k as u32))
                .collect(),
            _ => Vec::new(),
        };
        PowerDivisors {
            d,
            e,
            d_pows: OnceCell::new(),
            n,
            words,
            ones: d.is_one() && e.is_one(),
            scratch: RefCell::new(Scratch::new()),
        }
    }

    /// `c / (e d^k)` reduced, `c` in two's complement limbs; `k < n`.
    pub(crate) fn divide(&self, k: usize, c: &[u64]) -> Rational {
        if self.ones {
            return integer(c);
        }
        let words = self.words.get(k);
        if let Some(r) = words.and_then(|w| w.divide(c, &mut self.scratch.borrow_mut())) {
            return r;
        }
        let d_pows = self.d_pows.get_or_init(|| {
            std::iter::successors(Some(BigInt::one()), |p| Some(p * self.d))
                .take(self.n.max(k + 1))
                .collect()
        });
        PowerDivisor::new(d_pows, k as u32, self.e).divide(Int::read(c))
    }
}

/// The integer of the two's complement limbs `c`.
fn integer(c: &[u64]) -> Rational {
    match Int::read(c) {
        Int::Small(n) => Rational::Small(n, 1),
        Int::Big(b) => Rational::from_integer(b),
    }
}

/// The canonical [`Rational`] of the coprime magnitudes `num` (non-zero) and `den` (> 0).
fn coprime_ratio(negative: bool, num: &[u64], den: &[u64]) -> Rational {
    let word_pair = |x: &[u64]| -> Option<u128> {
        match x {
            [] => Some(0),
            [a] => Some(u128::from(*a)),
            [a, b] => Some(u128::from(*a) | (u128::from(*b) << 64)),
            _ => None,
        }
    };
    if let (Some(n), Some(d)) = (word_pair(num), word_pair(den)) {
        let n = if negative {
            // -2^127 is the one negative value whose magnitude does not fit an i128.
            0i128.checked_sub_unsigned(n)
        } else {
            i128::try_from(n).ok()
        };
        if let (Some(n), Ok(d)) = (n, i128::try_from(d)) {
            return Rational::Small(n, d);
        }
    }
    let big = |x: &[u64]| super::gcd::biguint_from_limbs(x);
    let sign = if negative { Sign::Minus } else { Sign::Plus };
    let n = BigInt::from_biguint(sign, big(num));
    let d = BigInt::from_biguint(Sign::Plus, big(den));
    debug_assert!(!n.is_zero() && !d.is_zero());
    if d.is_one() {
        Rational::from_integer(n)
    } else {
        Rational::from_coprime(n, d)
    }
}

#[cfg(test)]
mod tests;
