//! Sparse multivariate (Laurent) polynomials with exact rational coefficients over interned
//! variables: consumes [`Var`] ids from a [`super::Context`], produces canonical `Poly`
//! values (method.md sections 3-4: the entries of A**).
//!
//! A monomial is a sorted sparse exponent vector `[(var, exp)]` with non-zero exponents
//! (negative exponents allowed: `1/m` is `m^-1`). A polynomial is its terms sorted by
//! monomial with non-zero coefficients, so equal polynomials have equal representations.
//! The arithmetic here needs no context; atoms (sin(q), sqrt(..)) are just variables whose
//! meaning the context knows.

use super::gcd::{cancel_power, div_big, gcd_big, gcd_u128, lcm_big, power};
use super::interval::{DomainError, Interval};
use super::packed::{self, Int};
use super::rational::Rational;
use crate::numeric::math;
use num_bigint::BigInt;
use num_traits::{One, ToPrimitive};
use smallvec::SmallVec;
use std::cmp::Ordering;

/// An interned variable: a plain symbol or an atom (see [`super::Context`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Var(pub u32);

impl Var {
    /// The variable's position in its context.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// A monomial: sorted `(var, exponent)` pairs, no zero exponent.
pub type Mono = SmallVec<[(Var, i32); 4]>;

/// A sparse polynomial: terms sorted by monomial, no zero coefficient.
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash)]
pub struct Poly {
    terms: Vec<(Mono, Rational)>,
}

/// Product of two monomials (merge of sorted exponent vectors).
pub fn mono_mul(a: &Mono, b: &Mono) -> Mono {
    if a.is_empty() {
        return b.clone();
    }
    if b.is_empty() {
        return a.clone();
    }
    // Not `with_capacity(a.len() + b.len())`: asking for more than the inline capacity
    // allocates even when the product (common variables merge) fits inline.
    let mut out = Mono::new();
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        match a[i].0.cmp(&b[j].0) {
            Ordering::Less => {
                out.push(a[i]);
                i += 1;
            }
            Ordering::Greater => {
                out.push(b[j]);
                j += 1;
            }
            Ordering::Equal => {
                let e = a[i].1 + b[j].1;
                if e != 0 {
                    out.push((a[i].0, e));
                }
                i += 1;
                j += 1;
            }
        }
    }
    out.extend_from_slice(&a[i..]);
    out.extend_from_slice(&b[j..]);
    out
}

impl Poly {
    /// The zero polynomial.
    pub fn zero() -> Poly {
        Poly { terms: Vec::new() }
    }

    /// The constant 1.
    pub fn one() -> Poly {
        Poly::constant(Rational::ONE)
    }

    /// The constant `c`.
    pub fn constant(c: Rational) -> Poly {
        if c.is_zero() {
            Poly::zero()
        } else {
            Poly {
                terms: vec![(Mono::new(), c)],
            }
        }
    }

    /// The integer `n`.
    pub fn int(n: i64) -> Poly {
        Poly::constant(Rational::int(n))
    }

    /// The variable `v` to the power `e`.
    pub fn var_pow(v: Var, e: i32) -> Poly {
        if e == 0 {
            return Poly::one();
        }
        let mut m = Mono::new();
        m.push((v, e));
        Poly {
            terms: vec![(m, Rational::ONE)],
        }
    }

    /// The variable `v`.
    pub fn var(v: Var) -> Poly {
        Poly::var_pow(v, 1)
    }

    /// `c * m` for a monomial in canonical form.
    pub fn term(m: Mono, c: Rational) -> Poly {
        if c.is_zero() {
            Poly::zero()
        } else {
            Poly {
                terms: vec![(m, c)],
            }
        }
    }

    /// Builds a polynomial from arbitrary terms (any order, repeats, zeros): sorts and
    /// combines them into canonical form. Monomials must themselves be canonical.
    pub fn from_terms(mut terms: Vec<(Mono, Rational)>) -> Poly {
        terms.sort_unstable_by(|a, b| a.0.cmp(&b.0));
        let mut out: Vec<(Mono, Rational)> = Vec::with_capacity(terms.len());
        for (m, c) in terms {
            match out.last_mut() {
                Some(last) if last.0 == m => last.1 = &last.1 + &c,
                _ => {
                    if let Some(last) = out.last()
                        && last.1.is_zero()
                    {
                        out.pop();
                    }
                    out.push((m, c));
                }
            }
        }
        out.retain(|t| !t.1.is_zero());
        Poly { terms: out }
    }

    /// From terms already in canonical order with non-zero coefficients (not checked).
    pub(crate) fn from_sorted_terms(terms: Vec<(Mono, Rational)>) -> Poly {
        debug_assert!(terms.windows(2).all(|w| w[0].0 < w[1].0));
        debug_assert!(terms.iter().all(|t| !t.1.is_zero()));
        Poly { terms }
    }

    /// The terms, in canonical order.
    pub fn terms(&self) -> &[(Mono, Rational)] {
        &self.terms
    }

    /// The terms, by value.
    pub fn into_terms(self) -> Vec<(Mono, Rational)> {
        self.terms
    }

    /// The number of terms.
    pub fn len(&self) -> usize {
        self.terms.len()
    }

    /// About the 64-bit words the terms take (each monomial's factors and vector header,
    /// each coefficient inline), for budgets ([`crate::cas::Budget`]).
    pub fn size_in_words(&self) -> u64 {
        self.terms.iter().map(|(m, _)| 7 + m.len() as u64).sum()
    }

    /// Whether there are no terms (the polynomial is zero).
    pub fn is_empty(&self) -> bool {
        self.terms.is_empty()
    }

    /// Whether the polynomial is zero.
    pub fn is_zero(&self) -> bool {
        self.terms.is_empty()
    }

    /// The value if the polynomial is a constant (0 included).
    pub fn as_constant(&self) -> Option<Rational> {
        match self.terms.as_slice() {
            [] => Some(Rational::ZERO),
            [(m, c)] if m.is_empty() => Some(c.clone()),
            _ => None,
        }
    }

    /// The single term if the polynomial has exactly one.
    pub fn as_term(&self) -> Option<(&Mono, &Rational)> {
        match self.terms.as_slice() {
            [(m, c)] => Some((m, c)),
            _ => None,
        }
    }

    /// The least common multiple of the coefficients' denominators (1 when every
    /// coefficient is an integer).
    pub fn denominator_lcm(&self) -> BigInt {
        denominator_lcm_of(std::slice::from_ref(self))
    }

    /// `c * self`.
    pub fn scale(&self, c: &Rational) -> Poly {
        if c.is_zero() {
            return Poly::zero();
        }
        Poly {
            terms: self.terms.iter().map(|(m, k)| (m.clone(), k * c)).collect(),
        }
    }

    /// `(c * m) * self`: multiplication by one term.
    pub fn mul_term(&self, m: &Mono, c: &Rational) -> Poly {
        if c.is_zero() {
            return Poly::zero();
        }
        // Multiplying every monomial by the same monomial keeps the order only when no
        // exponent cancels; re-sort in general.
        let terms: Vec<_> = self
            .terms
            .iter()
            .map(|(a, k)| (mono_mul(a, m), k * c))
            .collect();
        let sorted = terms.windows(2).all(|w| w[0].0 < w[1].0);
        if sorted {
            Poly { terms }
        } else {
            Poly::from_terms(terms)
        }
    }

    /// `self + o`.
    pub fn add(&self, o: &Poly) -> Poly {
        self.add_scaled(o, &Rational::ONE)
    }

    /// `self - o`.
    pub fn sub(&self, o: &Poly) -> Poly {
        self.add_scaled(o, &Rational::int(-1))
    }

    /// `self + k * o` by merging the sorted term lists.
    pub fn add_scaled(&self, o: &Poly, k: &Rational) -> Poly {
        if o.is_zero() || k.is_zero() {
            return self.clone();
        }
        let (a, b) = (&self.terms, &o.terms);
        let mut out = Vec::with_capacity(a.len() + b.len());
        let (mut i, mut j) = (0, 0);
        while i < a.len() && j < b.len() {
            match a[i].0.cmp(&b[j].0) {
                Ordering::Less => {
                    out.push(a[i].clone());
                    i += 1;
                }
                Ordering::Greater => {
                    out.push((b[j].0.clone(), &b[j].1 * k));
                    j += 1;
                }
                Ordering::Equal => {
                    let c = &a[i].1 + &(&b[j].1 * k);
                    if !c.is_zero() {
                        out.push((a[i].0.clone(), c));
                    }
                    i += 1;
                    j += 1;
                }
            }
        }
        out.extend(a[i..].iter().cloned());
        out.extend(b[j..].iter().map(|(m, c)| (m.clone(), c * k)));
        Poly { terms: out }
    }

    /// `-self`.
    pub fn neg(&self) -> Poly {
        // Negation keeps the order and every coefficient non-zero; a big coefficient is
        // negated, not multiplied by -1 and reduced again.
        Poly {
            terms: self.terms.iter().map(|(m, k)| (m.clone(), -k)).collect(),
        }
    }

    /// `-self`, by value: the terms are negated in place (see `Neg for Rational`).
    pub fn negated(mut self) -> Poly {
        for (_, k) in self.terms.iter_mut() {
            *k = -std::mem::take(k);
        }
        self
    }

    /// `self * o`.
    pub fn mul(&self, o: &Poly) -> Poly {
        if self.is_zero() || o.is_zero() {
            return Poly::zero();
        }
        if let Some((m, c)) = o.as_term() {
            return self.mul_term(m, c);
        }
        if let Some((m, c)) = self.as_term() {
            return o.mul_term(m, c);
        }
        Poly::sum_of_products(&[(self, o)])
    }

    /// `sum_k a_k * b_k`, accumulated in one pass by the packed engine
    /// (`cas::packed`: packed monomials, flat integer coefficients, a dense accumulator
    /// when the exponent box is small, sorting otherwise). The term-by-term merge below is
    /// only for exponents too large to pack (bounds beyond 2^62).
    pub fn sum_of_products(pairs: &[(&Poly, &Poly)]) -> Poly {
        packed::poly_sum_of_products(pairs).unwrap_or_else(|| {
            let mut terms = Vec::new();
            for (a, b) in pairs {
                for (ma, ca) in &a.terms {
                    for (mb, cb) in &b.terms {
                        terms.push((mono_mul(ma, mb), ca * cb));
                    }
                }
            }
            Poly::from_terms(terms)
        })
    }

    /// `self^e` for `e >= 0`.
    pub fn pow(&self, e: u32) -> Poly {
        let mut result = Poly::one();
        let mut base = self.clone();
        let mut k = e;
        while k > 0 {
            if k & 1 == 1 {
                result = result.mul(&base);
            }
            k >>= 1;
            if k > 0 {
                base = base.mul(&base);
            }
        }
        result
    }

    /// Highest exponent of `v` (0 if absent; the lowest if all are negative is not reported).
    pub fn degree_in(&self, v: Var) -> i32 {
        self.terms
            .iter()
            .map(|(m, _)| exponent_of(m, v))
            .max()
            .unwrap_or(0)
    }

    /// Lowest exponent of `v` over the terms (0 if absent).
    pub fn low_degree_in(&self, v: Var) -> i32 {
        self.terms
            .iter()
            .map(|(m, _)| exponent_of(m, v))
            .min()
            .unwrap_or(0)
    }

    /// Collection in `v`: `result[k]` is the coefficient of `v^k`. `None` if `v` has a
    /// negative exponent somewhere.
    pub fn coeffs_in(&self, v: Var) -> Option<Vec<Poly>> {
        if self.low_degree_in(v) < 0 {
            return None;
        }
        let d = self.degree_in(v).max(0) as usize;
        let mut parts: Vec<Vec<(Mono, Rational)>> = vec![Vec::new(); d + 1];
        for (m, c) in &self.terms {
            let e = exponent_of(m, v);
            let rest: Mono = m.iter().copied().filter(|(w, _)| *w != v).collect();
            parts[e as usize].push((rest, c.clone()));
        }
        Some(parts.into_iter().map(Poly::from_terms).collect())
    }

    /// Whether `v` occurs.
    pub fn contains_var(&self, v: Var) -> bool {
        self.terms.iter().any(|(m, _)| exponent_of(m, v) != 0)
    }

    /// The distinct variables, ascending.
    pub fn vars(&self) -> Vec<Var> {
        let mut vs: Vec<Var> = self
            .terms
            .iter()
            .flat_map(|(m, _)| m.iter().map(|p| p.0))
            .collect();
        vs.sort_unstable();
        vs.dedup();
        vs
    }

    /// Partial derivative treating every variable as independent (atoms are handled by
    /// [`super::Context::diff`], which adds the chain-rule terms).
    pub fn diff_var(&self, v: Var) -> Poly {
        let mut terms = Vec::new();
        for (m, c) in &self.terms {
            let e = exponent_of(m, v);
            if e == 0 {
                continue;
            }
            let mut nm = Mono::new();
            for &(w, k) in m.iter() {
                if w == v {
                    if k != 1 {
                        nm.push((w, k - 1));
                    }
                } else {
                    nm.push((w, k));
                }
            }
            terms.push((nm, c * &Rational::int(e as i64)));
        }
        Poly::from_terms(terms)
    }

    /// Value at `vals` (indexed by variable id) in f64.
    pub fn eval_f64(&self, vals: &[f64]) -> f64 {
        let mut sum = 0.0;
        for (m, c) in &self.terms {
            let mut t = c.to_f64();
            for &(v, e) in m.iter() {
                t *= math::powi(vals[v.index()], e);
            }
            sum += t;
        }
        sum
    }

    /// An enclosure of the value over `vals` (indexed by variable id).
    pub fn eval_interval(&self, vals: &[Interval]) -> Result<Interval, DomainError> {
        let mut sum = Interval::ZERO;
        for (m, c) in &self.terms {
            let mut t = c.to_interval();
            for &(v, e) in m.iter() {
                t = t * vals[v.index()].powi(e)?;
            }
            sum = sum + t;
        }
        Ok(sum)
    }
}

/// The least common multiple of the coefficients' denominators over several polynomials
/// (1 when all are integers), in a machine word while it fits.
pub fn denominator_lcm_of(ps: &[Poly]) -> BigInt {
    let mut word: u128 = 1;
    let mut big: Option<BigInt> = None;
    for (_, c) in ps.iter().flat_map(|p| p.terms.iter()) {
        match (c, &mut big) {
            (Rational::Small(_, 1), _) => {}
            (Rational::Small(_, den), None) => {
                // den > 0 (canonical form), so it converts.
                let den = den.unsigned_abs();
                if !word.is_multiple_of(den) {
                    let l = (word / gcd_u128(word, den)).checked_mul(den);
                    match l {
                        Some(l) => word = l,
                        None => big = Some(lcm_big(&BigInt::from(word), &BigInt::from(den))),
                    }
                }
            }
            _ if c.is_integer() => {}
            (_, slot) => {
                let l = slot.take().unwrap_or_else(|| BigInt::from(word));
                *slot = Some(lcm_big(&l, &c.denom()));
            }
        }
    }
    big.unwrap_or_else(|| BigInt::from(word))
}

/// Division of integer coefficients by e d^k with the result reduced, for the
/// cleared-denominator route (see `matrix::charpoly_and_adj_b_packed`): the reduction
/// needs gcd(c, e d^k) per coefficient c, which is gcd(c, e) times
/// gcd(c / gcd(c, e), d^k), and the latter is a few gcds with the small d
/// ([`cancel_power`]); no gcd with e d^k itself. `d_pows[j]` must be d^j for j = 0..=k
/// (shared by the divisors for one d).
pub(crate) struct PowerDivisor<'a> {
    d_pows: &'a [BigInt],
    k: u32,
    e: &'a BigInt,
    /// e d^k, and the same in a word when it fits.
    big_d: BigInt,
    small_d: Option<i128>,
}

impl<'a> PowerDivisor<'a> {
    pub(crate) fn new(d_pows: &'a [BigInt], k: u32, e: &'a BigInt) -> PowerDivisor<'a> {
        let one = BigInt::one();
        let d = d_pows.get(1).unwrap_or(&one);
        let dk = power(d, k, d_pows);
        let big_d = if e.is_one() { dk } else { e * dk };
        let small_d = big_d.to_i128();
        PowerDivisor {
            d_pows,
            k,
            e,
            big_d,
            small_d,
        }
    }

    /// `c / (e d^k)`, reduced.
    pub(crate) fn divide(&self, c: Int) -> Rational {
        match (c, self.small_d) {
            (Int::Small(n), Some(1)) => Rational::Small(n, 1),
            // Word-sized: one i128 gcd.
            (Int::Small(n), Some(sd)) => Rational::from_i128(n, sd),
            (c, _) if self.big_d.is_one() => Rational::from_integer(c.into_big()),
            (c, _) => {
                let ci = c.into_big();
                let one = BigInt::one();
                let d = self.d_pows.get(1).unwrap_or(&one);
                let ge = if self.e.is_one() {
                    BigInt::one()
                } else {
                    gcd_big(&ci, self.e)
                };
                let (rest, e_left) = if ge.is_one() {
                    (ci, self.e.clone())
                } else {
                    (div_big(&ci, &ge), div_big(self.e, &ge))
                };
                let (num, den) = cancel_power(&rest, d, self.k, self.d_pows);
                // Every common factor with e d^k is gone, so num / den is reduced.
                let den = if e_left.is_one() { den } else { e_left * den };
                Rational::from_coprime(num, den)
            }
        }
    }
}

/// The exponent of `v` in `m` (0 if absent).
pub fn exponent_of(m: &Mono, v: Var) -> i32 {
    m.iter().find(|p| p.0 == v).map_or(0, |p| p.1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_integer::Integer;

    fn x() -> Poly {
        Poly::var(Var(0))
    }
    fn y() -> Poly {
        Poly::var(Var(1))
    }

    #[test]
    fn canonical_and_cancelling() {
        let a = x().add(&y()).pow(2);
        let b = x()
            .pow(2)
            .add(&x().mul(&y()).scale(&Rational::int(2)))
            .add(&y().pow(2));
        assert_eq!(a, b);
        assert!(a.sub(&b).is_zero());
        let inv = Poly::var_pow(Var(0), -1);
        assert_eq!(inv.mul(&x()), Poly::one());
    }

    #[test]
    fn collect_and_differentiate() {
        // (x + 1)^3 in x: 1, 3, 3, 1.
        let p = x().add(&Poly::one()).pow(3).mul(&y());
        let c = p.coeffs_in(Var(0)).unwrap();
        let want: Vec<Poly> = [1, 3, 3, 1]
            .iter()
            .map(|&k| y().scale(&Rational::int(k)))
            .collect();
        assert_eq!(c, want);
        assert_eq!(p.diff_var(Var(1)), x().add(&Poly::one()).pow(3));
        assert_eq!(
            Poly::var_pow(Var(0), -2).diff_var(Var(0)),
            Poly::var_pow(Var(0), -3).scale(&Rational::int(-2))
        );
    }

    proptest::proptest! {
        /// Multiplication (dense accumulation, integer and rational coefficients, negative
        /// exponents falling back to the sparse merge) equals the term-by-term definition.
        #[test]
        fn products_match_definition(
            ta in proptest::collection::vec((-4i64..=4, 1i64..=3, -1i32..=3, 0i32..=2), 0..6),
            tb in proptest::collection::vec((-4i64..=4, 1i64..=3, 0i32..=3, 0i32..=2), 0..6),
        ) {
            let build = |ts: &[(i64, i64, i32, i32)]| {
                ts.iter().fold(Poly::zero(), |p, &(n, d, e0, e1)| {
                    p.add(&Poly::var_pow(Var(0), e0).mul(&Poly::var_pow(Var(1), e1)).scale(&Rational::new(n, d)))
                })
            };
            let (a, b) = (build(&ta), build(&tb));
            let mut terms = Vec::new();
            for (ma, ca) in a.terms() {
                for (mb, cb) in b.terms() {
                    terms.push((mono_mul(ma, mb), ca * cb));
                }
            }
            proptest::prop_assert_eq!(a.mul(&b), Poly::from_terms(terms));
            proptest::prop_assert_eq!(
                Poly::sum_of_products(&[(&a, &b), (&b, &a)]),
                a.mul(&b).scale(&Rational::int(2))
            );
        }

        /// Negation equals scaling by -1, with big coefficients (beyond i128, where the
        /// Small form's negation overflows, and big fractions) as well as small ones.
        #[test]
        fn negation_is_scaling_by_minus_one(
            ts in proptest::collection::vec((proptest::num::i64::ANY, 1i64..=7, 0u32..3, -1i32..=2), 0..6),
        ) {
            let p = ts.iter().fold(Poly::zero(), |p, &(n, d, wide, e)| {
                let n = BigInt::from(n) << (70 * wide as usize);
                let c = match wide {
                    // i128::MIN itself: its negation does not fit the Small form.
                    2 => Rational::Small(i128::MIN, 1),
                    _ => Rational::from_big(num_rational::BigRational::new(n, BigInt::from(d))),
                };
                p.add(&Poly::var_pow(Var(0), e).scale(&c))
            });
            proptest::prop_assert_eq!(p.neg(), p.scale(&Rational::int(-1)));
            proptest::prop_assert!(p.add(&p.neg()).is_zero());
        }
    }

    proptest::proptest! {
        /// The word-then-big lcm of the denominators equals num-integer's lcm fold, also
        /// when it outgrows a word (many coprime denominators near 2^40, big ones too).
        #[test]
        fn denominator_lcm_matches_definition(
            cs in proptest::collection::vec((-50i64..=50, 1i64..=(1 << 40), 1u32..=3), 0..12),
        ) {
            let polys: Vec<Poly> = cs
                .iter()
                .enumerate()
                .map(|(i, &(n, d, p))| {
                    let c = Rational::new(n, d).pow(p as i32).unwrap_or(Rational::ZERO);
                    Poly::var_pow(Var(i as u32 % 3), 1).scale(&c)
                })
                .collect();
            let want = polys
                .iter()
                .flat_map(|p| p.terms().iter().map(|t| t.1.denom()))
                .fold(BigInt::one(), |l, d| l.lcm(&d));
            proptest::prop_assert_eq!(denominator_lcm_of(&polys), want.clone());
            let one: Poly = polys.iter().fold(Poly::zero(), |a, p| a.add(p));
            proptest::prop_assert_eq!(one.denominator_lcm(), one.terms().iter().fold(BigInt::one(), |l, t| l.lcm(&t.1.denom())));
        }
    }

    proptest::proptest! {
        /// The dense path (three variables, enough work) emits its terms in canonical
        /// order and equals the sorted term-by-term definition.
        #[test]
        fn dense_products_are_canonical(
            ts in proptest::collection::vec(
                proptest::collection::vec((-4i64..=4, 0i32..=3, 0i32..=2, 0i32..=3), 4..9),
                2..6,
            ),
        ) {
            let build = |ts: &[(i64, i32, i32, i32)]| {
                ts.iter().fold(Poly::zero(), |p, &(n, e0, e1, e2)| {
                    p.add(&Poly::var_pow(Var(0), e0).mul(&Poly::var_pow(Var(2), e1)).mul(&Poly::var_pow(Var(5), e2)).scale(&Rational::int(n)))
                })
            };
            let polys: Vec<Poly> = ts.iter().map(|t| build(t)).collect();
            let pairs: Vec<(&Poly, &Poly)> = polys.iter().zip(polys.iter().rev()).collect();
            let mut terms = Vec::new();
            for (a, b) in &pairs {
                for (ma, ca) in a.terms() {
                    for (mb, cb) in b.terms() {
                        terms.push((mono_mul(ma, mb), ca * cb));
                    }
                }
            }
            let got = Poly::sum_of_products(&pairs);
            proptest::prop_assert!(got.terms().windows(2).all(|w| w[0].0 < w[1].0));
            proptest::prop_assert_eq!(got, Poly::from_terms(terms));
        }
    }

    proptest::proptest! {
        /// Sparse sums of products with integer coefficients beyond i128 (cubes of i64
        /// values, mixed with small ones) equal the sorted term-by-term definition.
        #[test]
        fn big_integer_products_match_definition(
            ts in proptest::collection::vec(
                proptest::collection::vec((proptest::prelude::any::<i64>(), proptest::prelude::any::<bool>(), 0i32..=2, 0i32..=2), 1..4),
                2..5,
            ),
        ) {
            let build = |ts: &[(i64, bool, i32, i32)]| {
                ts.iter().fold(Poly::zero(), |p, &(n, cube, e0, e1)| {
                    let c = if cube { Rational::int(n).pow(3).unwrap_or(Rational::ZERO) } else { Rational::int(n % 7) };
                    p.add(&Poly::var_pow(Var(0), e0).mul(&Poly::var_pow(Var(1), e1)).scale(&c))
                })
            };
            let polys: Vec<Poly> = ts.iter().map(|t| build(t)).collect();
            let pairs: Vec<(&Poly, &Poly)> = polys.iter().zip(polys.iter().skip(1)).collect();
            let mut terms = Vec::new();
            for (a, b) in &pairs {
                for (ma, ca) in a.terms() {
                    for (mb, cb) in b.terms() {
                        terms.push((mono_mul(ma, mb), ca * cb));
                    }
                }
            }
            proptest::prop_assert_eq!(Poly::sum_of_products(&pairs), Poly::from_terms(terms));
        }
    }

    #[test]
    fn evaluation() {
        let p = x().pow(2).sub(&y().scale(&Rational::new(1, 2)));
        assert_eq!(p.eval_f64(&[3.0, 4.0]), 7.0);
        let i = p
            .eval_interval(&[Interval::new(1.0, 2.0), Interval::point(2.0)])
            .unwrap();
        assert!(i.contains(0.0) && i.contains(3.0) && i.lo > -0.01 && i.hi < 3.01);
    }
}
