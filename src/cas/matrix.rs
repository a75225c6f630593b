//! Matrices over a commutative ring (`Poly`, `Rational`, `f64`): consumes square matrices
//! and vectors, produces the characteristic polynomial (Berkowitz, division free), the
//! determinant and adj(sI - M) b in Krylov form (method.md section 3).

use super::poly::{Poly, denominator_lcm_of};
use super::rational::Rational;
use num_bigint::BigInt;
use num_traits::One;

/// The ring operations the division-free algorithms need.
pub trait Ring: Clone {
    fn zero() -> Self;
    fn one() -> Self;
    fn add(&self, o: &Self) -> Self;
    fn sub(&self, o: &Self) -> Self;
    fn mul(&self, o: &Self) -> Self;
    fn neg(&self) -> Self;
    fn is_zero(&self) -> bool;
    /// `sum x_i * y_i` over the pairs (rings with a faster fused form override it).
    fn dot_pairs(pairs: &[(&Self, &Self)]) -> Self {
        let mut acc = Self::zero();
        for (x, y) in pairs {
            acc = acc.add(&x.mul(y));
        }
        acc
    }
    /// [`charpoly_and_adj_b`] in this ring, with two shortcuts: a known characteristic
    /// polynomial `cp` skips Berkowitz, and an empty `b` skips adj(sI - M) b (the second
    /// result is then empty). Rings with a cheaper route than the generic one
    /// ([`charpoly_and_adj_b_generic`]) override it.
    fn charpoly_and_adj_b_in(
        m: &Matrix<Self>,
        b: &[Self],
        cp: Option<&[Self]>,
    ) -> (Vec<Self>, Vec<Vec<Self>>) {
        charpoly_and_adj_b_generic(m, b, cp)
    }
}

impl Ring for Poly {
    fn zero() -> Self {
        Poly::zero()
    }
    fn one() -> Self {
        Poly::one()
    }
    fn add(&self, o: &Self) -> Self {
        Poly::add(self, o)
    }
    fn sub(&self, o: &Self) -> Self {
        Poly::sub(self, o)
    }
    fn mul(&self, o: &Self) -> Self {
        Poly::mul(self, o)
    }
    fn neg(&self) -> Self {
        Poly::neg(self)
    }
    fn is_zero(&self) -> bool {
        Poly::is_zero(self)
    }
    fn dot_pairs(pairs: &[(&Self, &Self)]) -> Self {
        Poly::sum_of_products(pairs)
    }
    /// With rational coefficients, clears denominators first: for integers d, e with dM
    /// and eb integral, c_k(M) = c_k(dM) / d^k and v_k(M, b) = v_k(dM, eb) / (e d^k)
    /// (induction on the Krylov recurrence), so the O(n^4) products run on integers with
    /// no gcd and only the results are divided, once per term. A known `cp` enters the
    /// integer recurrence as c_k(dM) = d^k c_k(M).
    fn charpoly_and_adj_b_in(
        m: &Matrix<Self>,
        b: &[Self],
        cp: Option<&[Self]>,
    ) -> (Vec<Self>, Vec<Vec<Self>>) {
        let (d, e) = (denominator_lcm_of(&m.data), denominator_lcm_of(b));
        if d.is_one() && e.is_one() {
            return charpoly_and_adj_b_generic(m, b, cp);
        }
        // d and e are common multiples of the denominators, so the scaling is exact.
        let scaled = |p: &Poly, l: &BigInt| {
            p.scale_to_integers(l)
                .unwrap_or_else(|| p.scale(&Rational::from_integer(l.clone())))
        };
        let m_int = m.map(|p| scaled(p, &d));
        let b_int: Vec<Poly> = b.iter().map(|p| scaled(p, &e)).collect();
        // c_k(M) d^k is c_k(dM), an integer polynomial, and d^k is a common multiple of
        // the denominators of c_k(M) (so `scaled` divides exactly).
        let cp_int: Option<Vec<Poly>> = cp.map(|cp| {
            let mut dk = BigInt::one();
            cp.iter()
                .map(|c| {
                    let s = scaled(c, &dk);
                    dk *= &d;
                    s
                })
                .collect()
        });
        let (mut cp_out, mut adj) = charpoly_and_adj_b_generic(&m_int, &b_int, cp_int.as_deref());
        // d^0 .. d^n, shared by every division below.
        let d_pows: Vec<BigInt> = std::iter::successors(Some(BigInt::one()), |p| Some(p * &d))
            .take(m.rows + 1)
            .collect();
        match cp {
            Some(cp) => cp_out = cp.to_vec(),
            None => {
                let one = BigInt::one();
                for (k, ck) in cp_out.iter_mut().enumerate().skip(1) {
                    *ck = ck.div_by_power(&d_pows, k as u32, &one);
                }
            }
        }
        for entry in adj.iter_mut() {
            for (k, v) in entry.iter_mut().enumerate() {
                *v = v.div_by_power(&d_pows, k as u32, &e);
            }
        }
        (cp_out, adj)
    }
}

/// `Ring` for a type with the arithmetic operators on references (`Rational`, `f64`):
/// every method is the operator, so one body serves both.
macro_rules! ring_by_operators {
    ($t:ty, $zero:expr, $one:expr) => {
        impl Ring for $t {
            fn zero() -> Self {
                $zero
            }
            fn one() -> Self {
                $one
            }
            fn add(&self, o: &Self) -> Self {
                self + o
            }
            fn sub(&self, o: &Self) -> Self {
                self - o
            }
            fn mul(&self, o: &Self) -> Self {
                self * o
            }
            fn neg(&self) -> Self {
                -self
            }
            fn is_zero(&self) -> bool {
                *self == $zero
            }
        }
    };
}

ring_by_operators!(Rational, Rational::ZERO, Rational::ONE);
ring_by_operators!(f64, 0.0, 1.0);

/// A dense row-major matrix.
#[derive(Clone, Debug, PartialEq)]
pub struct Matrix<R> {
    pub rows: usize,
    pub cols: usize,
    pub data: Vec<R>,
}

impl<R: Ring> Matrix<R> {
    pub fn zeros(rows: usize, cols: usize) -> Matrix<R> {
        Matrix {
            rows,
            cols,
            data: vec![R::zero(); rows * cols],
        }
    }

    pub fn from_rows(rows: Vec<Vec<R>>) -> Matrix<R> {
        let r = rows.len();
        let c = rows.first().map_or(0, |x| x.len());
        Matrix {
            rows: r,
            cols: c,
            data: rows.into_iter().flatten().collect(),
        }
    }

    pub fn get(&self, i: usize, j: usize) -> &R {
        &self.data[i * self.cols + j]
    }

    pub fn set(&mut self, i: usize, j: usize, v: R) {
        self.data[i * self.cols + j] = v;
    }

    pub fn row(&self, i: usize) -> &[R] {
        &self.data[i * self.cols..(i + 1) * self.cols]
    }

    /// Applies `f` to every entry.
    pub fn map<S: Ring>(&self, f: impl FnMut(&R) -> S) -> Matrix<S> {
        Matrix {
            rows: self.rows,
            cols: self.cols,
            data: self.data.iter().map(f).collect(),
        }
    }

    /// `self * v`.
    pub fn mul_vec(&self, v: &[R]) -> Vec<R> {
        (0..self.rows).map(|i| dot(self.row(i), v)).collect()
    }
}

/// Sum of products, skipping zero factors.
fn dot<R: Ring>(a: &[R], b: &[R]) -> R {
    let pairs: Vec<(&R, &R)> = a
        .iter()
        .zip(b)
        .filter(|(x, y)| !x.is_zero() && !y.is_zero())
        .collect();
    R::dot_pairs(&pairs)
}

/// Coefficients `[1, c_1, ..., c_n]` of det(sI - M) = s^n + c_1 s^(n-1) + ... + c_n, by
/// Berkowitz's algorithm (no division, O(n^4) ring operations) in the ring's best route
/// (for rational polynomials: on integers after clearing denominators). `m` must be
/// square.
pub fn charpoly<R: Ring>(m: &Matrix<R>) -> Vec<R> {
    R::charpoly_and_adj_b_in(m, &[], None).0
}

/// Berkowitz's algorithm directly in `R`.
fn berkowitz<R: Ring>(m: &Matrix<R>) -> Vec<R> {
    let n = m.rows;
    if n == 0 {
        return vec![R::one()];
    }
    // Leading 1x1 block: s - m00.
    let mut poly = vec![R::one(), m.get(0, 0).neg()];
    for k in 1..n {
        // Leading (k+1)x(k+1) block [[A_k, C], [R, a]] with A_k the leading k x k block.
        let c: Vec<R> = (0..k).map(|i| m.get(i, k).clone()).collect();
        let r: Vec<R> = (0..k).map(|j| m.get(k, j).neg()).collect();
        let a = m.get(k, k).neg();
        // items = [1, a, R C, R A C, ..., R A^(k-1) C]  (k + 2 entries).
        let mut items = Vec::with_capacity(k + 2);
        items.push(R::one());
        items.push(a);
        let mut v = c;
        for i in 0..k {
            items.push(dot(&r, &v));
            if i + 1 < k {
                v = (0..k)
                    .map(|row| dot(&m.data[row * m.cols..row * m.cols + k], &v))
                    .collect();
            }
        }
        // Toeplitz product: new[i] = sum_j items[i - j] * poly[j].
        let mut next = Vec::with_capacity(k + 2);
        for i in 0..k + 2 {
            let pairs: Vec<(&R, &R)> = poly
                .iter()
                .enumerate()
                .take(i + 1)
                .map(|(j, pj)| (&items[i - j], pj))
                .filter(|(x, y)| !x.is_zero() && !y.is_zero())
                .collect();
            next.push(R::dot_pairs(&pairs));
        }
        poly = next;
    }
    poly
}

/// det(M), from the characteristic polynomial: det M = (-1)^n c_n.
pub fn det<R: Ring>(m: &Matrix<R>) -> R {
    let cp = charpoly(m);
    let cn = cp[m.rows].clone();
    if m.rows % 2 == 1 { cn.neg() } else { cn }
}

/// adj(sI - M) b in Krylov form, given `cp = charpoly(M)`: returns `v_0..v_(n-1)` with
/// v_0 = b, v_k = M v_(k-1) + c_k b, so adj(sI - M) b = sum_k s^(n-1-k) v_k. Entry `i` of
/// the result vector has coefficients `[v_0[i], ..., v_(n-1)[i]]`, s^(n-1) first.
pub fn adj_times_krylov<R: Ring>(m: &Matrix<R>, b: &[R], cp: &[R]) -> Vec<Vec<R>> {
    let n = m.rows;
    let mut vs: Vec<Vec<R>> = Vec::with_capacity(n);
    if n == 0 {
        return vs;
    }
    vs.push(b.to_vec());
    for k in 1..n {
        let mut v = m.mul_vec(&vs[k - 1]);
        if !cp[k].is_zero() {
            for (vi, bi) in v.iter_mut().zip(b) {
                if !bi.is_zero() {
                    *vi = vi.add(&cp[k].mul(bi));
                }
            }
        }
        vs.push(v);
    }
    vs
}

/// `(det(sI - M) coefficients, adj(sI - M) b)`: the characteristic polynomial
/// `[1, c_1..c_n]` and, for every entry `i` of adj(sI - M) b, its `n` coefficients,
/// s^(n-1) first (method.md section 3).
pub fn charpoly_and_adj_b<R: Ring>(m: &Matrix<R>, b: &[R]) -> (Vec<R>, Vec<Vec<R>>) {
    R::charpoly_and_adj_b_in(m, b, None)
}

/// adj(sI - M) b as in [`charpoly_and_adj_b`] when the characteristic polynomial `cp` of
/// `M` is already known (e.g. from a block structure): only the Krylov recurrence runs.
pub fn adj_b_with_charpoly<R: Ring>(m: &Matrix<R>, b: &[R], cp: &[R]) -> Vec<Vec<R>> {
    R::charpoly_and_adj_b_in(m, b, Some(cp)).1
}

/// [`Ring::charpoly_and_adj_b_in`] by Berkowitz (unless `cp` is given) and the Krylov
/// recurrence (unless `b` is empty) directly in `R`.
pub fn charpoly_and_adj_b_generic<R: Ring>(
    m: &Matrix<R>,
    b: &[R],
    cp: Option<&[R]>,
) -> (Vec<R>, Vec<Vec<R>>) {
    let cp = cp.map_or_else(|| berkowitz(m), <[R]>::to_vec);
    if b.is_empty() {
        return (cp, Vec::new());
    }
    let vs = adj_times_krylov(m, b, &cp);
    let n = m.rows;
    let entries = (0..n)
        .map(|i| vs.iter().map(|v| v[i].clone()).collect())
        .collect();
    (cp, entries)
}

#[cfg(test)]
mod tests;
