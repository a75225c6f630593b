//! Packed polynomials, the CAS's multiplication engine: consumes [`Poly`]s (integer or
//! rational coefficients, Laurent exponents) and a variable list with exponent bounds set
//! up once per computation, produces sums of products (method.md section 3: every entry
//! of det(sI - A) and adj(sI - A) b is such a sum).
//!
//! A monomial is a few machine words: each variable's exponent (minus a per-computation
//! origin, so every stored exponent is >= 0) is a digit of a mixed-radix number whose
//! radix is one more than the largest exponent any product of the computation can reach.
//! A monomial product is then one word addition per word and never carries from one
//! variable into the next, and with one word the packed monomial is also the index of a
//! dense accumulator. Coefficients are integers stored flat, every coefficient of one
//! polynomial in the same number of 64-bit limbs (two's complement): one limb (an `i64`)
//! while they fit, as many as the largest needs otherwise, so no coefficient is ever a
//! separate allocation. Products of one-limb coefficients accumulate in `i128`; wider
//! ones in fixed-width limb accumulators sized from a bound on the sum, so no sum can
//! overflow and none is checked.
//!
//! The order of terms inside a packed polynomial is the order of their packed words;
//! converting back to a [`Poly`] restores the canonical `Mono` order.

use super::poly::{Mono, Poly, Var};
use super::rational::Rational;
use num_bigint::{BigInt, Sign};
use num_traits::ToPrimitive;
use smallvec::SmallVec;

/// Where each variable's exponent lives in a packed monomial: variable `vars[i]` is the
/// digit of radix `radix[i]` at `stride[i]` in word `word[i]`.
#[derive(Clone, Debug)]
pub(crate) struct Layout {
    vars: Vec<Var>,
    word: Vec<usize>,
    stride: Vec<u64>,
    radix: Vec<u64>,
    /// floor((2^64 - 1) / radix): decoding divides by multiplication.
    recip: Vec<u64>,
    words: usize,
}

impl Layout {
    /// A layout for the sorted variables `vars`, where the stored exponent of `vars[i]`
    /// never exceeds `max[i]`. Variables share a word while the product of their radices
    /// stays below 2^63. `None` only if one exponent bound alone needs more than 63 bits.
    pub(crate) fn new(vars: Vec<Var>, max: &[u64]) -> Option<Layout> {
        let mut word = Vec::with_capacity(vars.len());
        let mut radix = Vec::with_capacity(vars.len());
        let (mut w, mut size) = (0usize, 1u64);
        for &m in max {
            let r = m.checked_add(1).filter(|&r| r < 1 << 63)?;
            match size.checked_mul(r).filter(|&s| s < 1 << 63) {
                Some(s) => size = s,
                None => {
                    w += 1;
                    size = r;
                }
            }
            word.push(w);
            radix.push(r);
        }
        // Within a word the first variable is the most significant digit, and keys
        // compare word by word from the first, so the order of keys is the
        // lexicographic order of exponent vectors (what `unpack` relies on). Each
        // stride is below its word's radix product (< 2^63).
        let mut stride = vec![1u64; radix.len()];
        for i in (0..radix.len().saturating_sub(1)).rev() {
            if word[i] == word[i + 1] {
                stride[i] = stride[i + 1] * radix[i + 1];
            }
        }
        let recip = radix.iter().map(|&r| u64::MAX / r).collect();
        Some(Layout {
            vars,
            word,
            stride,
            radix,
            recip,
            // At least one word, so a constant has a key (0) too.
            words: w + 1,
        })
    }

    pub(crate) fn words(&self) -> usize {
        self.words
    }

    /// The packed key of `m` with every exponent reduced by `origin` (one entry per
    /// variable), written to `key`; `None` if an exponent falls outside the layout.
    fn pack_mono(&self, m: &Mono, origin: &[i64], key: &mut [u64]) -> Option<()> {
        key.fill(0);
        let mut next = 0;
        for (i, &o) in origin.iter().enumerate() {
            let e = match m.get(next) {
                Some(&(v, e)) if v == self.vars[i] => {
                    next += 1;
                    i64::from(e)
                }
                _ => 0,
            };
            let d = u64::try_from(e - o).ok().filter(|&d| d < self.radix[i])?;
            key[self.word[i]] += d * self.stride[i];
        }
        // Every variable of m is in the layout.
        (next == m.len()).then_some(())
    }

    /// The exponents of `key` with `shift[i]` added to that of `vars[i]`, into `out`. The
    /// digits of a word are its remainders by the radices in turn, from its last
    /// variable (the least significant digit) back.
    #[inline(always)]
    fn decode(&self, key: &[u64], shift: &[i64], out: &mut [i64]) {
        let mut word = usize::MAX;
        let mut rest = 0u64;
        for (i, o) in out.iter_mut().enumerate().rev() {
            if self.word[i] != word {
                word = self.word[i];
                rest = key[word];
            }
            let r = self.radix[i];
            // q is floor(rest / r) or one less (recip = floor((2^64 - 1) / r)).
            let mut q = ((u128::from(rest) * u128::from(self.recip[i])) >> 64) as u64;
            let mut d = rest - q * r;
            if d >= r {
                q += 1;
                d -= r;
            }
            rest = q;
            *o = d as i64 + shift[i];
        }
    }
}

/// Reusable buffers for [`PackedPoly::unpack`].
#[derive(Default)]
pub(crate) struct Unpacker {
    /// Exponent rows, one per term in key order (lexicographic), `nv` per row.
    exps: Vec<i64>,
    /// Per row, one past its last non-zero exponent (0 for the constant).
    ends: Vec<usize>,
    /// The rows in canonical `Mono` order.
    order: Vec<usize>,
}

/// The exponent rows of one [`PackedPoly::unpack`], read while its `order` is written.
struct Rows<'a> {
    exps: &'a [i64],
    ends: &'a [usize],
    nv: usize,
}

impl Rows<'_> {
    /// Appends rows `lo..hi` of `exps` to `order` in the canonical `Mono` order. The rows
    /// are distinct, sorted lexicographically and equal in variables `0..i`. `Mono`
    /// compares the sparse `(var, exp)` lists lexicographically, so among such rows the
    /// one that is zero from variable `i` on (its list is a prefix of the others') comes
    /// first, then the rows by their exponent of variable `i` with the zero exponents
    /// last (an absent variable meets a later variable of the other list, which
    /// compares greater), each group ordered the same way from variable `i + 1`.
    /// `prefix_done`: that first row, if the range has one, is already in `order`.
    /// Linear in the rows times the variables: the lexicographic order of the keys
    /// already does the sorting.
    fn mono_order(
        &self,
        order: &mut Vec<usize>,
        (lo, hi): (usize, usize),
        i: usize,
        prefix_done: bool,
    ) {
        let nv = self.nv;
        if hi - lo == 1 || i == nv {
            // Distinct rows equal in every variable: one row.
            for r in lo..hi {
                if !(prefix_done && self.ends[r] <= i) {
                    order.push(r);
                }
            }
            return;
        }
        let col = |r: usize| self.exps[r * nv + i];
        if i + 1 == nv {
            // Rows differing only in the last variable: its zero row (the one zero from
            // i on) first, then the others in order.
            let zero = (lo..hi).find(|&r| col(r) == 0);
            if let Some(z) = zero.filter(|_| !prefix_done) {
                order.push(z);
            }
            order.extend((lo..hi).filter(|&r| Some(r) != zero));
            return;
        }
        // The rows lo..hi are sorted by their exponent of variable i: the zero ones are
        // zs..ze (found by a scan only when negative exponents precede them).
        let (mut zs, mut ze) = (lo, lo);
        if col(lo) < 0 {
            zs = (lo..hi).find(|&r| col(r) >= 0).unwrap_or(hi);
            ze = zs;
        }
        while ze < hi && col(ze) == 0 {
            ze += 1;
        }
        if !prefix_done {
            // The row that is zero from i on has a zero exponent of i.
            if let Some(r) = (zs..ze).find(|&r| self.ends[r] <= i) {
                order.push(r);
            }
        }
        for (a, b) in [(lo, zs), (ze, hi)] {
            let mut g = a;
            while g < b {
                let e = col(g);
                let mut g2 = g + 1;
                while g2 < b && col(g2) == e {
                    g2 += 1;
                }
                if g2 - g == 1 {
                    order.push(g);
                } else {
                    self.mono_order(order, (g, g2), i + 1, false);
                }
                g = g2;
            }
        }
        if ze > zs {
            self.mono_order(order, (zs, ze), i + 1, true);
        }
    }
}

/// A polynomial over a [`Layout`]: `len` terms with `words` key words and `limbs`
/// coefficient limbs each, sorted by key, no zero coefficient.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct PackedPoly {
    len: usize,
    /// The keys (`len * words` words) and then the coefficients (`len * limbs` limbs),
    /// in one allocation.
    data: Vec<u64>,
    /// Where the coefficients start in `data`.
    split: usize,
    limbs: usize,
    /// The largest bit length of a coefficient's magnitude.
    bits: u32,
}

/// An integer coefficient on its way in or out: a word pair while it fits, else big.
#[derive(Clone, Debug)]
pub(crate) enum Int {
    Small(i128),
    Big(BigInt),
}

impl Int {
    pub(crate) fn of_big(b: BigInt) -> Int {
        match b.to_i128() {
            Some(n) => Int::Small(n),
            None => Int::Big(b),
        }
    }

    /// `self * s`.
    fn scaled(self, s: &Int) -> Int {
        match (&self, s) {
            (_, Int::Small(1)) => self,
            (Int::Small(a), Int::Small(b)) => match a.checked_mul(*b) {
                Some(p) => Int::Small(p),
                None => Int::Big(BigInt::from(*a) * b),
            },
            // A word times a big one: one scalar product, no clone of either.
            (Int::Small(a), Int::Big(b)) => Int::Big(b * *a),
            (Int::Big(a), Int::Small(b)) => Int::Big(a * *b),
            (Int::Big(a), Int::Big(b)) => Int::Big(a * b),
        }
    }

    pub(crate) fn to_big(&self) -> BigInt {
        match self {
            Int::Small(n) => BigInt::from(*n),
            Int::Big(b) => b.clone(),
        }
    }

    /// The value as a `BigInt`, moved out when it is one already.
    pub(crate) fn into_big(self) -> BigInt {
        match self {
            Int::Small(n) => BigInt::from(n),
            Int::Big(b) => b,
        }
    }

    /// Bit length of the magnitude.
    fn bits(&self) -> u32 {
        match self {
            Int::Small(n) => 128 - n.unsigned_abs().leading_zeros(),
            Int::Big(b) => b.bits() as u32,
        }
    }

    /// Writes the value in two's complement over `out.len()` limbs (it must fit).
    fn write(&self, out: &mut [u64]) {
        match self {
            Int::Small(n) => {
                let fill = if *n < 0 { u64::MAX } else { 0 };
                for (i, l) in out.iter_mut().enumerate() {
                    *l = match i {
                        0 => *n as u64,
                        1 => (*n >> 64) as u64,
                        _ => fill,
                    };
                }
            }
            Int::Big(b) => {
                out.fill(0);
                for (l, d) in out.iter_mut().zip(b.magnitude().iter_u64_digits()) {
                    *l = d;
                }
                if b.sign() == Sign::Minus {
                    negate(out);
                }
            }
        }
    }

    /// The value of a two's complement limb slice.
    pub(crate) fn read(x: &[u64]) -> Int {
        match x {
            [a] => Int::Small(i128::from(*a as i64)),
            [a, b] => Int::Small(i128::from(*a) | (i128::from(*b as i64) << 64)),
            _ => {
                // On the stack up to 16 limbs: the one allocation is the BigUint's.
                let mut mag: SmallVec<[u64; 16]> = SmallVec::from_slice(x);
                let neg = is_negative(x);
                if neg {
                    negate(&mut mag);
                }
                let m = super::gcd::biguint_from_limbs(&mag);
                let b = BigInt::from_biguint(if neg { Sign::Minus } else { Sign::Plus }, m);
                // Normalise: a value that fits a word pair is `Small`.
                match b.to_i128() {
                    Some(n) => Int::Small(n),
                    None => Int::Big(b),
                }
            }
        }
    }
}

/// Limbs for a two's complement number whose magnitude has `bits` bits.
fn limbs_for(bits: u32) -> usize {
    (bits as usize + 1).div_ceil(64).max(1)
}

pub(crate) fn is_negative(x: &[u64]) -> bool {
    x.last().is_some_and(|&t| t >> 63 == 1)
}

/// Two's complement negation in place.
pub(crate) fn negate(x: &mut [u64]) {
    let mut carry = true;
    for l in x.iter_mut() {
        let (v, c) = (!*l).overflowing_add(u64::from(carry));
        *l = v;
        carry = c;
    }
}

/// Bit length of the magnitude of a two's complement number.
fn magnitude_bits(x: &[u64], scratch: &mut Vec<u64>) -> u32 {
    load_magnitude(x, scratch);
    bit_length(scratch)
}

fn bit_length(mag: &[u64]) -> u32 {
    match mag.iter().rposition(|&l| l != 0) {
        Some(i) => 64 * i as u32 + 64 - mag[i].leading_zeros(),
        None => 0,
    }
}

/// The magnitude of `x` into `mag` (trimmed of high zero limbs); returns whether `x < 0`.
fn load_magnitude(x: &[u64], mag: &mut Vec<u64>) -> bool {
    mag.clear();
    mag.extend_from_slice(x);
    let neg = is_negative(x);
    if neg {
        negate(mag);
    }
    while mag.len() > 1 && mag.last() == Some(&0) {
        mag.pop();
    }
    neg
}

/// `acc += (neg ? -1 : 1) * a * b` for magnitudes `a`, `b` into the two's complement
/// `acc`, which is wide enough for the exact result (the caller's bound), so the wrapping
/// carries are exact. `prod` is scratch.
fn mul_add_into(acc: &mut [u64], a: &[u64], b: &[u64], neg: bool, prod: &mut Vec<u64>) {
    prod.clear();
    prod.resize(a.len() + b.len(), 0);
    for (i, &x) in a.iter().enumerate() {
        let mut carry: u64 = 0;
        for (j, &y) in b.iter().enumerate() {
            let t = u128::from(x) * u128::from(y) + u128::from(prod[i + j]) + u128::from(carry);
            prod[i + j] = t as u64;
            carry = (t >> 64) as u64;
        }
        prod[i + b.len()] = carry;
    }
    // The product is below 2^(64 acc.len() - 1), so its limbs past acc are zero.
    let n = prod.len().min(acc.len());
    if neg {
        let mut borrow = false;
        for (i, l) in acc.iter_mut().enumerate() {
            let p = if i < n { prod[i] } else { 0 };
            if i >= n && !borrow {
                break;
            }
            let (v, b1) = l.overflowing_sub(p);
            let (v, b2) = v.overflowing_sub(u64::from(borrow));
            *l = v;
            borrow = b1 || b2;
        }
    } else {
        let mut carry = false;
        for (i, l) in acc.iter_mut().enumerate() {
            let p = if i < n { prod[i] } else { 0 };
            if i >= n && !carry {
                break;
            }
            let (v, c1) = l.overflowing_add(p);
            let (v, c2) = v.overflowing_add(u64::from(carry));
            *l = v;
            carry = c1 || c2;
        }
    }
}

/// `acc += x` for two's complement numbers of the same width (wrapping; exact when the
/// sum fits).
fn add_same_width(acc: &mut [u64], x: &[u64]) {
    let mut carry = false;
    for (l, &y) in acc.iter_mut().zip(x) {
        let (v, c1) = l.overflowing_add(y);
        let (v, c2) = v.overflowing_add(u64::from(carry));
        *l = v;
        carry = c1 || c2;
    }
}

/// ceil(log2(n)) for n >= 1 (0 for n <= 1).
fn clog2(n: usize) -> u32 {
    usize::BITS - n.saturating_sub(1).leading_zeros()
}

impl PackedPoly {
    pub(crate) fn zero() -> PackedPoly {
        PackedPoly {
            len: 0,
            data: Vec::new(),
            split: 0,
            limbs: 1,
            bits: 0,
        }
    }

    /// The constant 1 over a layout with `words` key words.
    pub(crate) fn one(words: usize) -> PackedPoly {
        let mut data = vec![0; words + 1];
        data[words] = 1;
        PackedPoly {
            len: 1,
            data,
            split: words,
            limbs: 1,
            bits: 1,
        }
    }

    pub(crate) fn is_zero(&self) -> bool {
        self.len == 0
    }

    /// The number of terms.
    pub(crate) fn len(&self) -> usize {
        self.len
    }

    /// The words its keys and coefficients take.
    pub(crate) fn size_in_words(&self) -> u64 {
        self.data.len() as u64
    }

    fn keys(&self) -> &[u64] {
        &self.data[..self.split]
    }

    fn coefs(&self) -> &[u64] {
        &self.data[self.split..]
    }

    fn key(&self, i: usize, words: usize) -> &[u64] {
        &self.data[i * words..(i + 1) * words]
    }

    fn coef(&self, i: usize) -> &[u64] {
        let at = self.split + i * self.limbs;
        &self.data[at..at + self.limbs]
    }

    /// `-self`.
    pub(crate) fn neg(&self) -> PackedPoly {
        let mut out = self.clone();
        // The width leaves room for the sign (see `limbs_for`), so -c fits.
        for c in out.data[self.split..].chunks_mut(self.limbs) {
            negate(c);
        }
        out
    }

    /// From `(key, coefficient)` pairs with distinct keys, non-zero coefficients, any
    /// order.
    fn from_terms(words: usize, keys: &[u64], coefs: &[Int]) -> PackedPoly {
        let len = coefs.len();
        let bits = coefs.iter().map(Int::bits).max().unwrap_or(0);
        let limbs = limbs_for(bits);
        let split = len * words;
        let mut data = Vec::with_capacity(split + len * limbs);
        // Terms that arrive in key order (the usual case: `Poly`'s canonical order and
        // the lexicographic key order differ only around absent variables) keep their
        // keys and need no permutation. `words >= 1` for every layout.
        if keys.chunks(words).is_sorted() {
            data.extend_from_slice(keys);
            data.resize(split + len * limbs, 0);
            for (t, c) in coefs.iter().enumerate() {
                c.write(&mut data[split + t * limbs..split + (t + 1) * limbs]);
            }
        } else {
            let mut order: SmallVec<[usize; 16]> = (0..len).collect();
            if words == 1 {
                order.sort_unstable_by_key(|&i| keys[i]);
            } else {
                order.sort_unstable_by(|&i, &j| {
                    keys[i * words..(i + 1) * words].cmp(&keys[j * words..(j + 1) * words])
                });
            }
            for &i in &order {
                data.extend_from_slice(&keys[i * words..(i + 1) * words]);
            }
            data.resize(split + len * limbs, 0);
            for (t, &i) in order.iter().enumerate() {
                coefs[i].write(&mut data[split + t * limbs..split + (t + 1) * limbs]);
            }
        }
        PackedPoly {
            len,
            data,
            split,
            limbs,
            bits,
        }
    }

    /// `p` with every exponent reduced by `origin` and every coefficient multiplied by
    /// `scale`; `None` if a coefficient is not an integer after scaling or an exponent
    /// falls outside the layout.
    pub(crate) fn pack(
        p: &Poly,
        layout: &Layout,
        origin: &[i64],
        coef: impl Fn(&Rational) -> Option<Int>,
    ) -> Option<PackedPoly> {
        let w = layout.words;
        // On the stack for small polynomials: the one allocation is the result's.
        let mut keys: SmallVec<[u64; 16]> = SmallVec::from_elem(0, p.len() * w);
        let mut coefs: SmallVec<[Int; 8]> = SmallVec::with_capacity(p.len());
        for (t, (m, c)) in p.terms().iter().enumerate() {
            layout.pack_mono(m, origin, &mut keys[t * w..(t + 1) * w])?;
            coefs.push(coef(c)?);
        }
        Some(PackedPoly::from_terms(w, &keys, &coefs))
    }

    /// Back to a [`Poly`]: exponents shifted by `shift`, coefficients mapped by `coef`
    /// (which must not return 0), terms in canonical order.
    pub(crate) fn unpack(
        &self,
        layout: &Layout,
        shift: &[i64],
        buf: &mut Unpacker,
        mut coef: impl FnMut(&[u64]) -> Rational,
    ) -> Poly {
        let (w, nv) = (layout.words, layout.vars.len());
        buf.exps.clear();
        buf.exps.resize(self.len * nv, 0);
        buf.ends.clear();
        for t in 0..self.len {
            let e = &mut buf.exps[t * nv..(t + 1) * nv];
            layout.decode(self.key(t, w), shift, e);
            buf.ends
                .push(e.iter().rposition(|&x| x != 0).map_or(0, |p| p + 1));
        }
        buf.order.clear();
        if self.len > 0 {
            let rows = Rows {
                exps: &buf.exps,
                ends: &buf.ends,
                nv,
            };
            rows.mono_order(&mut buf.order, (0, self.len), 0, false);
        }
        let mut terms: Vec<(Mono, Rational)> = Vec::with_capacity(self.len);
        for &t in &buf.order {
            let e = &buf.exps[t * nv..t * nv + buf.ends[t]];
            let mut m = Mono::new();
            for (i, &x) in e.iter().enumerate() {
                if x != 0 {
                    // |exponent| < 2^31 for every input (i32 exponents, bounded products).
                    m.push((layout.vars[i], x as i32));
                }
            }
            terms.push((m, coef(self.coef(t))));
        }
        Poly::from_sorted_terms(terms)
    }
}

/// The sums of products over one layout, with scratch buffers reused from call to call.
pub(crate) struct Engine {
    words: usize,
    acc_small: Vec<i128>,
    acc: Vec<u64>,
    sparse_small: Vec<(u64, i128)>,
    mag_a: Vec<u64>,
    mag_b: Vec<u64>,
    prod: Vec<u64>,
    /// A result's coefficients while its keys go to the front of its one vector.
    coefs: Vec<u64>,
}

/// A dense accumulator is used when its key range is at most this many slots per product
/// plus a constant (scanning empty slots costs less than sorting beyond that).
const DENSE_SLOTS_PER_PRODUCT: usize = 4;
const DENSE_SLOTS_EXTRA: usize = 64;
/// Upper limit on a dense accumulator's slots.
const DENSE_MAX_SLOTS: usize = 1 << 22;

impl Engine {
    pub(crate) fn new(layout: &Layout) -> Engine {
        Engine {
            words: layout.words,
            acc_small: Vec::new(),
            acc: Vec::new(),
            sparse_small: Vec::new(),
            mag_a: Vec::new(),
            mag_b: Vec::new(),
            prod: Vec::new(),
            coefs: Vec::new(),
        }
    }

    /// `sum_k a_k * b_k`, exactly.
    pub(crate) fn sum_of_products(&mut self, pairs: &[(&PackedPoly, &PackedPoly)]) -> PackedPoly {
        let w = self.words;
        let mut work = 0usize;
        let mut bits = 0u32;
        let mut live = 0usize;
        let mut small = true;
        let (mut lo, mut hi) = (u64::MAX, 0u64);
        for (a, b) in pairs {
            if a.is_zero() || b.is_zero() {
                continue;
            }
            live += 1;
            work += a.len * b.len;
            // (sum |a_i|)(sum |b_j|) < len_a 2^bits_a len_b 2^bits_b.
            bits = bits.max(a.bits + b.bits + clog2(a.len) + clog2(b.len));
            small &= a.limbs == 1 && b.limbs == 1;
            if w == 1 {
                lo = lo.min(a.data[0] + b.data[0]);
                hi = hi.max(a.data[a.len - 1] + b.data[b.len - 1]);
            }
        }
        if live == 0 {
            return PackedPoly::zero();
        }
        // Every partial sum of every slot is below 2^bits.
        let bits = bits + clog2(live);
        let acc_limbs = limbs_for(bits);
        let small = small && bits < 127;
        if w == 1 {
            let range = (hi - lo) as usize + 1;
            if range <= DENSE_MAX_SLOTS
                && range <= DENSE_SLOTS_PER_PRODUCT * work + DENSE_SLOTS_EXTRA
            {
                return if small {
                    self.dense_small(pairs, lo, range)
                } else {
                    self.dense_wide(pairs, lo, range, acc_limbs)
                };
            }
            if small {
                return self.sparse_small(pairs, work);
            }
        }
        self.sparse_wide(pairs, work, acc_limbs)
    }

    fn dense_small(
        &mut self,
        pairs: &[(&PackedPoly, &PackedPoly)],
        lo: u64,
        range: usize,
    ) -> PackedPoly {
        let acc = &mut self.acc_small;
        acc.clear();
        acc.resize(range, 0);
        for (a, b) in pairs {
            for (&ka, &ca) in a.keys().iter().zip(a.coefs()) {
                let base = ka.wrapping_sub(lo);
                let ca = i128::from(ca as i64);
                for (&kb, &cb) in b.keys().iter().zip(b.coefs()) {
                    // lo <= ka + kb <= hi, and no partial sum reaches 2^127.
                    acc[base.wrapping_add(kb) as usize] += ca * i128::from(cb as i64);
                }
            }
        }
        small_result(
            &mut self.coefs,
            acc.iter()
                .enumerate()
                .filter(|t| *t.1 != 0)
                .map(|(i, &c)| (lo + i as u64, c)),
        )
    }

    fn sparse_small(&mut self, pairs: &[(&PackedPoly, &PackedPoly)], work: usize) -> PackedPoly {
        let prods = &mut self.sparse_small;
        prods.clear();
        prods.reserve(work);
        for (a, b) in pairs {
            for (&ka, &ca) in a.keys().iter().zip(a.coefs()) {
                let ca = i128::from(ca as i64);
                for (&kb, &cb) in b.keys().iter().zip(b.coefs()) {
                    prods.push((ka + kb, ca * i128::from(cb as i64)));
                }
            }
        }
        prods.sort_unstable_by_key(|t| t.0);
        // Combine equal keys in place; sums are bounded like every partial sum (see
        // `sum_of_products`).
        let mut out = 0;
        for i in 0..prods.len() {
            if out > 0 && prods[out - 1].0 == prods[i].0 {
                prods[out - 1].1 += prods[i].1;
            } else {
                prods[out] = prods[i];
                out += 1;
            }
        }
        prods.truncate(out);
        small_result(&mut self.coefs, prods.iter().copied().filter(|t| t.1 != 0))
    }

    fn dense_wide(
        &mut self,
        pairs: &[(&PackedPoly, &PackedPoly)],
        lo: u64,
        range: usize,
        limbs: usize,
    ) -> PackedPoly {
        self.acc.clear();
        self.acc.resize(range * limbs, 0);
        for (a, b) in pairs {
            for i in 0..a.len {
                let neg_a = load_magnitude(a.coef(i), &mut self.mag_a);
                let base = a.data[i].wrapping_sub(lo);
                for j in 0..b.len {
                    let neg_b = load_magnitude(b.coef(j), &mut self.mag_b);
                    let slot = base.wrapping_add(b.data[j]) as usize;
                    mul_add_into(
                        &mut self.acc[slot * limbs..(slot + 1) * limbs],
                        &self.mag_a,
                        &self.mag_b,
                        neg_a != neg_b,
                        &mut self.prod,
                    );
                }
            }
        }
        let acc = std::mem::take(&mut self.acc);
        // Counted first, so both vectors are allocated once.
        let len = acc
            .chunks(limbs)
            .filter(|c| c.iter().any(|&l| l != 0))
            .count();
        // One pass: keys into the result, coefficients into scratch, appended after.
        let mut data = Vec::with_capacity(len * (1 + limbs));
        self.coefs.clear();
        for (i, c) in acc.chunks(limbs).enumerate() {
            if c.iter().any(|&l| l != 0) {
                data.push(lo + i as u64);
                self.coefs.extend_from_slice(c);
            }
        }
        data.extend_from_slice(&self.coefs);
        self.acc = acc;
        self.wide_result(data, len, limbs)
    }

    fn sparse_wide(
        &mut self,
        pairs: &[(&PackedPoly, &PackedPoly)],
        work: usize,
        limbs: usize,
    ) -> PackedPoly {
        let w = self.words;
        let mut keys = Vec::with_capacity(work * w);
        let mut vals = vec![0u64; work * limbs];
        let mut t = 0;
        for (a, b) in pairs {
            for i in 0..a.len {
                let neg_a = load_magnitude(a.coef(i), &mut self.mag_a);
                for j in 0..b.len {
                    let neg_b = load_magnitude(b.coef(j), &mut self.mag_b);
                    for (x, y) in a.key(i, w).iter().zip(b.key(j, w)) {
                        keys.push(x + y);
                    }
                    mul_add_into(
                        &mut vals[t * limbs..(t + 1) * limbs],
                        &self.mag_a,
                        &self.mag_b,
                        neg_a != neg_b,
                        &mut self.prod,
                    );
                    t += 1;
                }
            }
        }
        let mut order: Vec<usize> = (0..t).collect();
        order.sort_unstable_by(|&i, &j| keys[i * w..(i + 1) * w].cmp(&keys[j * w..(j + 1) * w]));
        // At most one term per product: allocated once.
        let mut out_keys = Vec::with_capacity(order.len() * w);
        let mut out_vals: Vec<u64> = Vec::with_capacity(order.len() * limbs);
        let mut run = 0;
        while run < order.len() {
            let first = order[run];
            let key = &keys[first * w..(first + 1) * w];
            let start = out_vals.len();
            out_vals.extend_from_slice(&vals[first * limbs..(first + 1) * limbs]);
            run += 1;
            while run < order.len() && keys[order[run] * w..(order[run] + 1) * w] == *key {
                let i = order[run];
                add_same_width(&mut out_vals[start..], &vals[i * limbs..(i + 1) * limbs]);
                run += 1;
            }
            if out_vals[start..].iter().all(|&l| l == 0) {
                out_vals.truncate(start);
            } else {
                out_keys.extend_from_slice(key);
            }
        }
        let len = out_vals.len() / limbs;
        let mut data = out_keys;
        data.extend_from_slice(&out_vals);
        self.wide_result(data, len, limbs)
    }

    /// The result from `data` (the keys of `len` terms, one word each or `words`, then
    /// their coefficients of width `limbs`), narrowed to the width its largest
    /// coefficient needs.
    fn wide_result(&mut self, mut data: Vec<u64>, len: usize, limbs: usize) -> PackedPoly {
        let split = data.len() - len * limbs;
        let coefs = &mut data[split..];
        let bits = coefs
            .chunks(limbs)
            .map(|c| magnitude_bits(c, &mut self.mag_a))
            .max()
            .unwrap_or(0);
        let narrow = limbs_for(bits);
        if narrow < limbs {
            // Two's complement truncation keeps the value when it fits the narrow width;
            // compacted in place (term t's narrow limbs move down from t * limbs to
            // t * narrow, never over a limb still to be read).
            for t in 0..len {
                coefs.copy_within(t * limbs..t * limbs + narrow, t * narrow);
            }
            data.truncate(split + len * narrow);
        }
        PackedPoly {
            len,
            data,
            split,
            limbs: narrow,
            bits,
        }
    }
}

/// A result of the `i128` paths from its non-zero terms in key order: one limb per
/// coefficient unless one needs two. Two passes, so both vectors are allocated once.
fn small_result<I: Iterator<Item = (u64, i128)> + Clone>(
    scratch: &mut Vec<u64>,
    terms: I,
) -> PackedPoly {
    let (mut len, mut bits) = (0usize, 0u32);
    for (_, c) in terms.clone() {
        len += 1;
        bits = bits.max(128 - c.unsigned_abs().leading_zeros());
    }
    let limbs = limbs_for(bits);
    // One pass: keys into the result, coefficients into scratch, appended after.
    let mut data = Vec::with_capacity(len * (1 + limbs));
    scratch.clear();
    for (k, c) in terms {
        data.push(k);
        scratch.push(c as u64);
        if limbs == 2 {
            scratch.push((c >> 64) as u64);
        }
    }
    data.extend_from_slice(scratch);
    PackedPoly {
        len,
        data,
        split: len,
        limbs,
        bits,
    }
}

/// Per variable, the lowest and highest exponent over the terms of `p` (0 for absent
/// variables, so the range always contains 0), for the sorted `vars`.
pub(crate) fn exponent_range(p: &Poly, vars: &[Var], lo: &mut [i64], hi: &mut [i64]) {
    lo.fill(0);
    hi.fill(0);
    for (m, _) in p.terms() {
        for &(v, e) in m.iter() {
            if let Ok(i) = vars.binary_search(&v) {
                lo[i] = lo[i].min(i64::from(e));
                hi[i] = hi[i].max(i64::from(e));
            }
        }
    }
}

/// The sorted distinct variables of some polynomials.
pub(crate) fn vars_of<'a>(ps: impl IntoIterator<Item = &'a Poly>) -> Vec<Var> {
    let mut vars: Vec<Var> = ps
        .into_iter()
        .flat_map(|p| p.terms().iter().flat_map(|(m, _)| m.iter().map(|t| t.0)))
        .collect();
    vars.sort_unstable();
    vars.dedup();
    vars
}

/// [`Poly::sum_of_products`] through the packed engine: exponents relative to a common
/// origin (so Laurent polynomials work), rational coefficients over a common denominator
/// `l` (pair k scaled by l / (den a_k den b_k)), the result divided by `l` once per term.
/// `None` only if the exponents cannot be packed at all (bounds beyond 2^62).
pub(crate) fn poly_sum_of_products(pairs: &[(&Poly, &Poly)]) -> Option<Poly> {
    let live: Vec<(&Poly, &Poly)> = pairs
        .iter()
        .filter(|(a, b)| !a.is_zero() && !b.is_zero())
        .copied()
        .collect();
    if live.is_empty() {
        return Some(Poly::zero());
    }
    let vars = vars_of(live.iter().flat_map(|(a, b)| [*a, *b]));
    let nv = vars.len();
    // Per pair: exponent ranges of a and b.
    let mut ranges = Vec::with_capacity(live.len());
    let (mut origin, mut top) = (vec![i64::MAX; nv], vec![i64::MIN; nv]);
    for (a, b) in &live {
        let (mut la, mut ha, mut lb, mut hb) = (vec![0; nv], vec![0; nv], vec![0; nv], vec![0; nv]);
        exponent_range(a, &vars, &mut la, &mut ha);
        exponent_range(b, &vars, &mut lb, &mut hb);
        for i in 0..nv {
            origin[i] = origin[i].min(la[i] + lb[i]);
            top[i] = top[i].max(ha[i] + hb[i]);
        }
        ranges.push(lb);
    }
    let max: Vec<u64> = (0..nv).map(|i| (top[i] - origin[i]) as u64).collect();
    let layout = Layout::new(vars, &max)?;
    // Denominators: every pair over the common l.
    let dens: Vec<(Int, Int)> = live.iter().map(|(a, b)| (den_int(a), den_int(b))).collect();
    let integral = dens
        .iter()
        .all(|(x, y)| matches!((x, y), (Int::Small(1), Int::Small(1))));
    let mut l = Int::Small(1);
    let mut scales = Vec::with_capacity(live.len());
    if !integral {
        let prods: Vec<BigInt> = dens.iter().map(|(x, y)| x.to_big() * y.to_big()).collect();
        let lb = prods
            .iter()
            .fold(BigInt::from(1), |acc, d| super::gcd::lcm_big(&acc, d));
        for d in &prods {
            scales.push(Int::of_big(super::gcd::div_big(&lb, d)));
        }
        l = Int::of_big(lb);
    }
    let mut packed = Vec::with_capacity(live.len());
    for (k, ((a, b), lb)) in live.iter().zip(&ranges).enumerate() {
        let oa: Vec<i64> = (0..nv).map(|i| origin[i] - lb[i]).collect();
        let (da, db) = &dens[k];
        let sa = match scales.get(k) {
            Some(s) => da.clone().scaled(s),
            None => da.clone(),
        };
        let pa = PackedPoly::pack(a, &layout, &oa, |c| Some(scale_to_int(c, &sa)))?;
        let pb = PackedPoly::pack(b, &layout, lb, |c| Some(scale_to_int(c, db)))?;
        packed.push((pa, pb));
    }
    let refs: Vec<(&PackedPoly, &PackedPoly)> = packed.iter().map(|(a, b)| (a, b)).collect();
    let mut engine = Engine::new(&layout);
    let sum = engine.sum_of_products(&refs);
    Some(sum.unpack(&layout, &origin, &mut Unpacker::default(), |c| {
        let c = Int::read(c);
        match (&c, &l) {
            (Int::Small(n), Int::Small(1)) => Rational::Small(*n, 1),
            (Int::Small(n), Int::Small(d)) => Rational::from_i128(*n, *d),
            _ if matches!(l, Int::Small(1)) => Rational::from_integer(c.into_big()),
            _ => Rational::from_big(num_rational::BigRational::new(c.into_big(), l.to_big())),
        }
    }))
}

/// The lcm of the coefficients' denominators of `p`.
fn den_int(p: &Poly) -> Int {
    Int::of_big(p.denominator_lcm())
}

/// `c * s` for a multiple `s` of `c`'s denominator, as an integer.
pub(crate) fn scale_to_int(c: &Rational, s: &Int) -> Int {
    match (c, s) {
        (Rational::Small(n, 1), _) => Int::Small(*n).scaled(s),
        (Rational::Small(n, d), Int::Small(s)) => Int::Small(*n).scaled(&Int::Small(s / d)),
        (Rational::Small(n, d), Int::Big(s)) => {
            // n (s / d): d divides s, so one word division of s's limbs, then the
            // scalar product (instead of the big product n s and a big division).
            let mut q: SmallVec<[u64; 16]> = s.magnitude().iter_u64_digits().collect();
            // d > 0 (a reduced denominator).
            super::gcd::div_rem_limbs(&mut q, d.unsigned_abs());
            let q = BigInt::from_biguint(s.sign(), super::gcd::biguint_from_limbs(&q));
            Int::of_big(q * *n)
        }
        _ => Int::of_big(super::gcd::div_big(&(c.numer() * s.to_big()), &c.denom())),
    }
}

#[cfg(test)]
mod tests;
