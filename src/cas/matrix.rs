//! Matrices over a commutative ring (`Poly`, `Rational`, `f64`): consumes square matrices
//! and vectors, produces the characteristic polynomial (Berkowitz, division free), the
//! determinant and adj(sI - M) b in Krylov form (method.md section 3).

use super::packed::{
    Engine, Int, Layout, PackedPoly, Unpacker, exponent_range, scale_to_int, vars_of,
};
use super::poly::{Poly, denominator_lcm_of};
use super::rational::Rational;
use super::reduce::{PowerDivisors, Split};
use num_bigint::BigInt;
use num_traits::One;
use smallvec::SmallVec;

/// `(det(sI - M) coefficients, adj(sI - M) b)` as [`charpoly_and_adj_b`] returns them.
pub type CharpolyAdj<R> = (Vec<R>, Vec<Vec<R>>);

/// Where [`Ring::charpoly_and_adj_b_in`] takes the characteristic polynomial of M from.
#[derive(Debug)]
pub enum Charpoly<'a, R> {
    /// Berkowitz's algorithm on M.
    Berkowitz,
    /// It is known: `[1, c_1, ..., c_n]`.
    Given(&'a [R]),
    /// M = [[N, C], [0, A]] with N an r x r strictly upper triangular block (the augmented
    /// A~ of method.md section 2, N the integrators' shift), so det(sI - M) = s^r
    /// det(sI - A): Berkowitz runs on A alone. The structure is checked; without it,
    /// Berkowitz runs on M.
    Block(usize),
}

// By hand: the derives would require R: Copy, and only a reference is copied.
impl<R> Clone for Charpoly<'_, R> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<R> Copy for Charpoly<'_, R> {}

impl<R: Ring> Charpoly<'_, R> {
    /// The r of a [`Charpoly::Block`] whose structure `m` has (None otherwise).
    fn block_of(&self, m: &Matrix<R>) -> Option<usize> {
        let Charpoly::Block(r) = *self else {
            return None;
        };
        let n = m.rows;
        // Zero below the diagonal of N and under N: column j < r is zero from row j on.
        let structured = r <= n && (0..r).all(|j| (j..n).all(|i| m.get(i, j).is_zero()));
        structured.then_some(r)
    }
}

/// A budget for the division-free algorithms (issue 18 item 6: a 10 x 10 matrix of
/// distinct symbols has a characteristic polynomial of 10! terms), in two measures:
/// - work, in term products: a sum of products `sum x_i y_i` costs
///   `sum terms(x_i) terms(y_i)` (one monomial product each), charged before it is
///   computed, so no single step runs far past the limit;
/// - size, in 64-bit words of the results formed (monomials and coefficients), charged
///   as each is formed: a result is at most its work in terms, but a term of a
///   polynomial in many symbols with big coefficients is many words.
#[derive(Clone, Debug)]
pub struct Budget {
    work: u64,
    words: u64,
    max_work: u64,
    max_words: u64,
}

/// What a [`Budget`] measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Measure {
    /// Term products.
    Work,
    /// 64-bit words of results.
    Size,
}

/// A computation stopped because it would exceed its [`Budget`]: the measure, the total
/// it would have reached and the limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TooLarge {
    /// What ran out: work or size.
    pub measure: Measure,
    /// The total the computation would have reached.
    pub reached: u64,
    /// The limit.
    pub limit: u64,
}

impl Budget {
    /// At most `max_work` term products and `max_words` words of results.
    pub fn new(max_work: u64, max_words: u64) -> Budget {
        Budget {
            work: 0,
            words: 0,
            max_work,
            max_words,
        }
    }

    /// No limit.
    pub fn unlimited() -> Budget {
        Budget::new(u64::MAX, u64::MAX)
    }

    /// The work charged so far, in term products.
    pub fn work(&self) -> u64 {
        self.work
    }

    /// The size charged so far, in words.
    pub fn words(&self) -> u64 {
        self.words
    }

    /// Charges `amount` of `measure`, or refuses it (charging nothing) if the total would
    /// pass the limit.
    fn charge(&mut self, measure: Measure, amount: u64) -> Result<(), TooLarge> {
        let (used, limit) = match measure {
            Measure::Work => (&mut self.work, self.max_work),
            Measure::Size => (&mut self.words, self.max_words),
        };
        let reached = used.saturating_add(amount);
        if reached > limit {
            return Err(TooLarge {
                measure,
                reached,
                limit,
            });
        }
        *used = reached;
        Ok(())
    }
}

/// The ring operations the division-free algorithms need.
pub trait Ring: Clone {
    /// The additive identity.
    fn zero() -> Self;
    /// The multiplicative identity.
    fn one() -> Self;
    /// `self + o`.
    fn add(&self, o: &Self) -> Self;
    /// `self - o`.
    fn sub(&self, o: &Self) -> Self;
    /// `self * o`.
    fn mul(&self, o: &Self) -> Self;
    /// `-self`.
    fn neg(&self) -> Self;
    /// Whether the value is exactly zero (used to skip products).
    fn is_zero(&self) -> bool;
    /// The number of terms, the unit of a [`Budget`]'s work (1 for a number).
    fn terms(&self) -> u64 {
        1
    }
    /// The size in 64-bit words, the unit of a [`Budget`]'s size (1 for a number).
    fn words(&self) -> u64 {
        1
    }
    /// `sum x_i * y_i` over the pairs (rings with a faster fused form override it).
    fn dot_pairs(pairs: &[(&Self, &Self)]) -> Self {
        let mut acc = Self::zero();
        for (x, y) in pairs {
            acc = acc.add(&x.mul(y));
        }
        acc
    }
    /// [`charpoly_and_adj_b`] in this ring, with shortcuts: a known characteristic
    /// polynomial or a block structure (`cp`, [`Charpoly`]) skips Berkowitz or shortens
    /// it, and an empty `b` skips adj(sI - M) b (the second result is then empty). Rings
    /// with a cheaper route than the generic one ([`charpoly_and_adj_b_generic`]) override
    /// it. Stops with [`TooLarge`] when the work would exceed `budget`.
    fn charpoly_and_adj_b_in(
        m: &Matrix<Self>,
        b: &[Self],
        cp: Charpoly<'_, Self>,
        budget: &mut Budget,
    ) -> Result<CharpolyAdj<Self>, TooLarge> {
        charpoly_and_adj_b_generic(m, b, cp, budget)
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
    fn terms(&self) -> u64 {
        self.len() as u64
    }
    fn words(&self) -> u64 {
        self.size_in_words()
    }
    fn dot_pairs(pairs: &[(&Self, &Self)]) -> Self {
        Poly::sum_of_products(pairs)
    }
    /// On packed integer polynomials over one layout set up for the whole computation
    /// (`charpoly_and_adj_b_packed`); the generic route only if the exponents cannot be
    /// packed at all.
    fn charpoly_and_adj_b_in(
        m: &Matrix<Self>,
        b: &[Self],
        cp: Charpoly<'_, Self>,
        budget: &mut Budget,
    ) -> Result<CharpolyAdj<Self>, TooLarge> {
        match charpoly_and_adj_b_packed(m, b, cp, budget)? {
            Some(done) => Ok(done),
            None => charpoly_and_adj_b_generic(m, b, cp, budget),
        }
    }
}

/// [`Ring::charpoly_and_adj_b_in`] for polynomials, on packed integer polynomials.
///
/// Denominators are cleared first: for integers d, e with dM and eb integral,
/// c_k(M) = c_k(dM) / d^k and v_k(M, b) = v_k(dM, eb) / (e d^k) (c_k and v_k are
/// homogeneous of degree k in M and v_k is linear in b: induction on the Krylov
/// recurrence), so the O(n^4) products run on integers with no gcd and only the results
/// are divided, once per term. With a block structure ([`Charpoly::Block`]) Berkowitz runs on
/// the packed trailing block and the Krylov recurrence on the whole M over the same
/// packing. Negative exponents are cleared the same way by monomials:
/// with x^lo the lowest power of each variable in M (lo <= 0) and x^lb in b,
/// M' = x^(-lo) M and b' = x^(-lb) b are polynomials and c_k(M) = x^(k lo) c_k(M'),
/// v_k = x^(k lo + lb) v_k(M', b'). A known `cp` enters as c_k(M') = d^k x^(-k lo) c_k(M).
///
/// Every exponent of the computation is then bounded in advance: with D_M and D_b the
/// degrees of M' and b' in a variable and D_c that of the known c_k(M'), every
/// intermediate of Berkowitz has degree <= n D_M and v_k has degree <= k D_M + D_b + D_c
/// (D_c = 0 when Berkowitz computes the c_k, of degree <= k D_M), so one layout with radix
/// n D_M + D_b + D_c + 1 per variable serves every product. `None` if the exponents
/// cannot be packed or `cp` is not a charpoly of `m` (an exponent out of range); the
/// generic route then starts with `budget` as it was.
fn charpoly_and_adj_b_packed(
    m: &Matrix<Poly>,
    b: &[Poly],
    cp: Charpoly<'_, Poly>,
    budget: &mut Budget,
) -> Result<Option<CharpolyAdj<Poly>>, TooLarge> {
    let before = budget.clone();
    let done = charpoly_and_adj_b_packed_within(m, b, cp, budget)?;
    if done.is_none() {
        *budget = before;
    }
    Ok(done)
}

/// [`charpoly_and_adj_b_packed`]'s work: `Ok(None)` if the exponents cannot be packed.
fn charpoly_and_adj_b_packed_within(
    m: &Matrix<Poly>,
    b: &[Poly],
    cp: Charpoly<'_, Poly>,
    budget: &mut Budget,
) -> Result<Option<CharpolyAdj<Poly>>, TooLarge> {
    let n = m.rows;
    let block = cp.block_of(m).unwrap_or(0);
    let cp = match cp {
        Charpoly::Given(cp) => Some(cp),
        Charpoly::Berkowitz | Charpoly::Block(_) => None,
    };
    let vars = vars_of(m.data.iter().chain(b).chain(cp.into_iter().flatten()));
    let nv = vars.len();
    // Exponent ranges per variable, on the stack for a few variables.
    type Exps = SmallVec<[i64; 8]>;
    let zeros = || -> Exps { SmallVec::from_elem(0, nv) };
    let range_of = |ps: &[Poly]| {
        let (mut lo, mut hi) = (zeros(), zeros());
        let (mut l, mut h) = (zeros(), zeros());
        for p in ps {
            exponent_range(p, &vars, &mut l, &mut h);
            for i in 0..nv {
                lo[i] = lo[i].min(l[i]);
                hi[i] = hi[i].max(h[i]);
            }
        }
        (lo, hi)
    };
    let (lo_m, hi_m) = range_of(&m.data);
    let (lo_b, hi_b) = range_of(b);
    let n64 = n as i64;
    // Degrees of the known c_k(M') = x^(-k lo) c_k(M).
    let mut deg_c = zeros();
    if let Some(cp) = cp {
        let (mut l, mut h) = (zeros(), zeros());
        for (k, c) in cp.iter().enumerate() {
            exponent_range(c, &vars, &mut l, &mut h);
            for i in 0..nv {
                deg_c[i] = deg_c[i].max(h[i] - k as i64 * lo_m[i]);
            }
        }
    }
    let max: Option<Vec<u64>> = (0..nv)
        .map(|i| {
            let bound = n64
                .checked_mul(hi_m[i] - lo_m[i])?
                .checked_add(hi_b[i] - lo_b[i])?
                .checked_add(deg_c[i])?;
            u64::try_from(bound).ok()
        })
        .collect();
    let Some(layout) = max.and_then(|max| Layout::new(vars, &max)) else {
        return Ok(None);
    };
    let words = layout.words();
    let (d, e) = (denominator_lcm_of(&m.data), denominator_lcm_of(b));
    let (d_int, e_int) = (Int::of_big(d.clone()), Int::of_big(e.clone()));
    let pack = |p: &Poly, origin: &[i64], s: &Int| {
        PackedPoly::pack(p, &layout, origin, |c| Some(scale_to_int(c, s)))
    };
    let m_packed: Option<Vec<PackedPoly>> = m.data.iter().map(|p| pack(p, &lo_m, &d_int)).collect();
    let b_packed: Option<Vec<PackedPoly>> = b.iter().map(|p| pack(p, &lo_b, &e_int)).collect();
    let (Some(m_packed), Some(b_packed)) = (m_packed, b_packed) else {
        return Ok(None);
    };
    // The exponent origin of c_k (k lo_m) for k = 0..=n, flat: row k is origin_k(k).
    let origins: Vec<i64> = (0..=n as i64)
        .flat_map(|k| lo_m.iter().map(move |&l| k * l))
        .collect();
    let origin_k = |k: usize| &origins[k * nv..(k + 1) * nv];
    let mut ops = PackedOps {
        engine: Engine::new(&layout),
        words,
    };
    let cp_packed: Vec<PackedPoly> = match cp {
        Some(cp) => {
            let mut dk = BigInt::one();
            let mut out = Vec::with_capacity(cp.len());
            for (k, c) in cp.iter().enumerate() {
                let Some(c) = pack(c, origin_k(k), &Int::of_big(dk.clone())) else {
                    return Ok(None);
                };
                out.push(c);
                dk *= &d;
            }
            out
        }
        None => {
            // Of the trailing block, times s^block (zeros after its last coefficient).
            let mut cp = berkowitz_with(&mut ops, Square::block(&m_packed, n, block), budget)?;
            cp.resize_with(n + 1, PackedPoly::zero);
            cp
        }
    };
    let split_d = Split::of(&d);
    let mut buf = Unpacker::default();
    let cp_out: Vec<Poly> = match cp {
        Some(cp) => cp.to_vec(),
        None => {
            let one = BigInt::one();
            let divisors = PowerDivisors::new(&d, split_d.as_ref(), &one, n + 1);
            cp_packed
                .iter()
                .enumerate()
                .map(|(k, c)| c.unpack(&layout, origin_k(k), &mut buf, |x| divisors.divide(k, x)))
                .collect()
        }
    };
    if b.is_empty() {
        return Ok(Some((cp_out, Vec::new())));
    }
    let vs = krylov_with(&mut ops, n, &m_packed, &b_packed, &cp_packed, budget)?;
    // The origins of the Krylov vectors' entries, k lo_m + lo_b, flat as `origins`.
    let shifts: Vec<i64> = (0..n)
        .flat_map(|k| origin_k(k).iter().zip(&lo_b).map(|(a, c)| a + c))
        .collect();
    let shift_k = |k: usize| &shifts[k * nv..(k + 1) * nv];
    let divisors = PowerDivisors::new(&d, split_d.as_ref(), &e, n);
    let entries = (0..n)
        .map(|i| {
            (0..n)
                .map(|k| vs[k][i].unpack(&layout, shift_k(k), &mut buf, |x| divisors.divide(k, x)))
                .collect()
        })
        .collect();
    Ok(Some((cp_out, entries)))
}

/// The ring operations of Berkowitz's algorithm and the Krylov recurrence, with the state
/// they share (the packed engine's layout and reusable buffers).
trait RingOps {
    type E: Clone;
    fn one(&self) -> Self::E;
    fn neg(&mut self, x: &Self::E) -> Self::E;
    fn is_zero(x: &Self::E) -> bool;
    /// The number of terms ([`Ring::terms`]).
    fn terms(x: &Self::E) -> u64;
    /// The size in words ([`Ring::words`]).
    fn words(x: &Self::E) -> u64;
    /// `sum x_i * y_i` over pairs of non-zero factors.
    fn dot(&mut self, pairs: &[(&Self::E, &Self::E)]) -> Self::E;

    /// [`RingOps::dot`] after charging its work to `budget`.
    fn dot_within(
        &mut self,
        pairs: &[(&Self::E, &Self::E)],
        budget: &mut Budget,
    ) -> Result<Self::E, TooLarge> {
        let work = pairs.iter().fold(0u64, |w, (x, y)| {
            w.saturating_add(Self::terms(x).saturating_mul(Self::terms(y)))
        });
        budget.charge(Measure::Work, work)?;
        let out = self.dot(pairs);
        budget.charge(Measure::Size, Self::words(&out))?;
        Ok(out)
    }
}

/// A [`Ring`]'s own operations.
struct Plain<R>(std::marker::PhantomData<R>);

impl<R: Ring> RingOps for Plain<R> {
    type E = R;
    fn one(&self) -> R {
        R::one()
    }
    fn neg(&mut self, x: &R) -> R {
        x.neg()
    }
    fn is_zero(x: &R) -> bool {
        x.is_zero()
    }
    fn terms(x: &R) -> u64 {
        x.terms()
    }
    fn words(x: &R) -> u64 {
        x.words()
    }
    fn dot(&mut self, pairs: &[(&R, &R)]) -> R {
        R::dot_pairs(pairs)
    }
}

/// Packed integer polynomials over one layout.
struct PackedOps {
    engine: Engine,
    words: usize,
}

impl RingOps for PackedOps {
    type E = PackedPoly;
    fn one(&self) -> PackedPoly {
        PackedPoly::one(self.words)
    }
    fn neg(&mut self, x: &PackedPoly) -> PackedPoly {
        x.neg()
    }
    fn is_zero(x: &PackedPoly) -> bool {
        x.is_zero()
    }
    fn terms(x: &PackedPoly) -> u64 {
        x.len() as u64
    }
    fn words(x: &PackedPoly) -> u64 {
        x.size_in_words()
    }
    fn dot(&mut self, pairs: &[(&PackedPoly, &PackedPoly)]) -> PackedPoly {
        self.engine.sum_of_products(pairs)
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

/// Intervals: every operation is an outward-rounded enclosure, so a division-free algorithm
/// run on enclosures of the entries encloses its exact result.
impl Ring for super::Interval {
    fn zero() -> Self {
        super::Interval::ZERO
    }
    fn one() -> Self {
        super::Interval::ONE
    }
    fn add(&self, o: &Self) -> Self {
        *self + *o
    }
    fn sub(&self, o: &Self) -> Self {
        *self - *o
    }
    fn mul(&self, o: &Self) -> Self {
        *self * *o
    }
    fn neg(&self) -> Self {
        -*self
    }
    fn is_zero(&self) -> bool {
        *self == super::Interval::ZERO
    }
}

/// A dense row-major matrix.
#[derive(Clone, Debug, PartialEq)]
pub struct Matrix<R> {
    /// The number of rows.
    pub rows: usize,
    /// The number of columns.
    pub cols: usize,
    /// The entries, row by row.
    pub data: Vec<R>,
}

impl<R: Ring> Matrix<R> {
    /// The `rows x cols` zero matrix.
    pub fn zeros(rows: usize, cols: usize) -> Matrix<R> {
        Matrix {
            rows,
            cols,
            // Built, not cloned: a clone per entry costs more than a zero.
            data: std::iter::repeat_with(R::zero).take(rows * cols).collect(),
        }
    }

    /// The matrix of these rows (all of one length).
    pub fn from_rows(rows: Vec<Vec<R>>) -> Matrix<R> {
        let r = rows.len();
        let c = rows.first().map_or(0, |x| x.len());
        Matrix {
            rows: r,
            cols: c,
            data: rows.into_iter().flatten().collect(),
        }
    }

    /// The entry at row `i`, column `j`.
    pub fn get(&self, i: usize, j: usize) -> &R {
        &self.data[i * self.cols + j]
    }

    /// Sets the entry at row `i`, column `j`.
    pub fn set(&mut self, i: usize, j: usize, v: R) {
        self.data[i * self.cols + j] = v;
    }

    /// Row `i`.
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
    unlimited(charpoly_within(m, &mut Budget::unlimited()))
}

/// [`charpoly`] within `budget`.
pub fn charpoly_within<R: Ring>(m: &Matrix<R>, budget: &mut Budget) -> Result<Vec<R>, TooLarge> {
    Ok(R::charpoly_and_adj_b_in(m, &[], Charpoly::Berkowitz, budget)?.0)
}

/// The result of a computation run with [`Budget::unlimited`].
pub fn unlimited<T>(r: Result<T, TooLarge>) -> T {
    match r {
        Ok(v) => v,
        // A charge fails only if the saturating total passes the limit, and no total passes
        // u64::MAX.
        Err(e) => unreachable!("an unlimited budget was exceeded: {e:?}"),
    }
}

/// The factor pairs of one sum of products (on the stack for the usual sizes).
type Pairs<'a, E> = smallvec::SmallVec<[(&'a E, &'a E); 16]>;

/// Sum of products over the pairs of non-zero factors.
fn dot_with<O: RingOps>(
    ops: &mut O,
    a: &[O::E],
    b: &[O::E],
    budget: &mut Budget,
) -> Result<O::E, TooLarge> {
    let pairs: Pairs<'_, O::E> = a
        .iter()
        .zip(b)
        .filter(|(x, y)| !O::is_zero(x) && !O::is_zero(y))
        .collect();
    ops.dot_within(&pairs, budget)
}

/// A square block of a row-major matrix: rows and columns `off..off + n` of a matrix with
/// `stride` columns.
#[derive(Clone, Copy)]
struct Square<'a, E> {
    data: &'a [E],
    stride: usize,
    off: usize,
    n: usize,
}

impl<'a, E> Square<'a, E> {
    /// The trailing block of the `size` x `size` row-major `data` without its first `r`
    /// rows and columns.
    fn block(data: &'a [E], size: usize, r: usize) -> Square<'a, E> {
        Square {
            data,
            stride: size,
            off: r,
            n: size - r,
        }
    }

    /// Entry (i, j) of the block.
    fn at(&self, i: usize, j: usize) -> &'a E {
        &self.data[(self.off + i) * self.stride + self.off + j]
    }

    /// The first `k` entries of row `i` of the block.
    fn row_head(&self, i: usize, k: usize) -> &'a [E] {
        let start = (self.off + i) * self.stride + self.off;
        &self.data[start..start + k]
    }
}

/// Berkowitz's algorithm on the square block `m`.
fn berkowitz_with<O: RingOps>(
    ops: &mut O,
    m: Square<'_, O::E>,
    budget: &mut Budget,
) -> Result<Vec<O::E>, TooLarge> {
    let n = m.n;
    if n == 0 {
        return Ok(vec![ops.one()]);
    }
    // Leading 1x1 block: s - m00.
    let mut poly = vec![ops.one(), ops.neg(m.at(0, 0))];
    for k in 1..n {
        // Leading (k+1)x(k+1) block [[A_k, C], [R, a]] with A_k the leading k x k block.
        let c: Vec<O::E> = (0..k).map(|i| m.at(i, k).clone()).collect();
        let r: Vec<O::E> = (0..k).map(|j| ops.neg(m.at(k, j))).collect();
        let a = ops.neg(m.at(k, k));
        // items = [1, a, R C, R A C, ..., R A^(k-1) C]  (k + 2 entries).
        let mut items = Vec::with_capacity(k + 2);
        items.push(ops.one());
        items.push(a);
        let mut v = c;
        for i in 0..k {
            items.push(dot_with(ops, &r, &v, budget)?);
            if i + 1 < k {
                v = (0..k)
                    .map(|row| dot_with(ops, m.row_head(row, k), &v, budget))
                    .collect::<Result<_, _>>()?;
            }
        }
        // Toeplitz product: new[i] = sum_j items[i - j] * poly[j].
        let mut next = Vec::with_capacity(k + 2);
        for i in 0..k + 2 {
            let pairs: Pairs<'_, O::E> = poly
                .iter()
                .enumerate()
                .take(i + 1)
                .map(|(j, pj)| (&items[i - j], pj))
                .filter(|(x, y)| !O::is_zero(x) && !O::is_zero(y))
                .collect();
            next.push(ops.dot_within(&pairs, budget)?);
        }
        poly = next;
    }
    Ok(poly)
}

/// The Krylov vectors v_0 = b, v_k = M v_(k-1) + c_k b (k < n) for the n x n row-major
/// `m`; each entry is one fused sum of products.
fn krylov_with<O: RingOps>(
    ops: &mut O,
    n: usize,
    m: &[O::E],
    b: &[O::E],
    cp: &[O::E],
    budget: &mut Budget,
) -> Result<Vec<Vec<O::E>>, TooLarge> {
    let mut vs: Vec<Vec<O::E>> = Vec::with_capacity(n);
    if n == 0 {
        return Ok(vs);
    }
    vs.push(b.to_vec());
    for k in 1..n {
        let prev = &vs[k - 1];
        let v: Vec<O::E> = (0..n)
            .map(|i| {
                let mut pairs: Pairs<'_, O::E> = m[i * n..(i + 1) * n]
                    .iter()
                    .zip(prev)
                    .filter(|(x, y)| !O::is_zero(x) && !O::is_zero(y))
                    .collect();
                if !O::is_zero(&cp[k]) && !O::is_zero(&b[i]) {
                    pairs.push((&cp[k], &b[i]));
                }
                ops.dot_within(&pairs, budget)
            })
            .collect::<Result<_, _>>()?;
        vs.push(v);
    }
    Ok(vs)
}

/// det(M), from the characteristic polynomial: det M = (-1)^n c_n.
pub fn det<R: Ring>(m: &Matrix<R>) -> R {
    unlimited(det_within(m, &mut Budget::unlimited()))
}

/// [`det`] within `budget`.
pub fn det_within<R: Ring>(m: &Matrix<R>, budget: &mut Budget) -> Result<R, TooLarge> {
    let cp = charpoly_within(m, budget)?;
    let cn = cp[m.rows].clone();
    Ok(if m.rows % 2 == 1 { cn.neg() } else { cn })
}

/// adj(sI - M) b in Krylov form, given `cp = charpoly(M)`: returns `v_0..v_(n-1)` with
/// v_0 = b, v_k = M v_(k-1) + c_k b, so adj(sI - M) b = sum_k s^(n-1-k) v_k. Entry `i` of
/// the result vector has coefficients `[v_0[i], ..., v_(n-1)[i]]`, s^(n-1) first.
pub fn adj_times_krylov<R: Ring>(m: &Matrix<R>, b: &[R], cp: &[R]) -> Vec<Vec<R>> {
    unlimited(adj_times_krylov_within(m, b, cp, &mut Budget::unlimited()))
}

/// [`adj_times_krylov`] within `budget`.
fn adj_times_krylov_within<R: Ring>(
    m: &Matrix<R>,
    b: &[R],
    cp: &[R],
    budget: &mut Budget,
) -> Result<Vec<Vec<R>>, TooLarge> {
    krylov_with(
        &mut Plain(std::marker::PhantomData),
        m.rows,
        &m.data,
        b,
        cp,
        budget,
    )
}

/// `(det(sI - M) coefficients, adj(sI - M) b)`: the characteristic polynomial
/// `[1, c_1..c_n]` and, for every entry `i` of adj(sI - M) b, its `n` coefficients,
/// s^(n-1) first (method.md section 3).
pub fn charpoly_and_adj_b<R: Ring>(m: &Matrix<R>, b: &[R]) -> CharpolyAdj<R> {
    unlimited(R::charpoly_and_adj_b_in(
        m,
        b,
        Charpoly::Berkowitz,
        &mut Budget::unlimited(),
    ))
}

/// adj(sI - M) b as in [`charpoly_and_adj_b`] when the characteristic polynomial `cp` of
/// `M` is already known (e.g. from a block structure): only the Krylov recurrence runs.
pub fn adj_b_with_charpoly<R: Ring>(m: &Matrix<R>, b: &[R], cp: &[R]) -> Vec<Vec<R>> {
    unlimited(adj_b_with_charpoly_within(
        m,
        b,
        cp,
        &mut Budget::unlimited(),
    ))
}

/// [`adj_b_with_charpoly`] within `budget`.
pub fn adj_b_with_charpoly_within<R: Ring>(
    m: &Matrix<R>,
    b: &[R],
    cp: &[R],
    budget: &mut Budget,
) -> Result<Vec<Vec<R>>, TooLarge> {
    Ok(R::charpoly_and_adj_b_in(m, b, Charpoly::Given(cp), budget)?.1)
}

/// [`charpoly_and_adj_b`] of M = [[N, C], [0, A]] with N an r x r strictly upper
/// triangular block ([`Charpoly::Block`]): Berkowitz runs on A alone, and for polynomials
/// both parts share one packing. Without that structure, the same as
/// [`charpoly_and_adj_b`]. Within `budget`.
pub fn charpoly_and_adj_b_of_block_within<R: Ring>(
    m: &Matrix<R>,
    b: &[R],
    r: usize,
    budget: &mut Budget,
) -> Result<CharpolyAdj<R>, TooLarge> {
    R::charpoly_and_adj_b_in(m, b, Charpoly::Block(r), budget)
}

/// [`Ring::charpoly_and_adj_b_in`] by Berkowitz (unless `cp` is given) and the Krylov
/// recurrence (unless `b` is empty) directly in `R`.
pub fn charpoly_and_adj_b_generic<R: Ring>(
    m: &Matrix<R>,
    b: &[R],
    cp: Charpoly<'_, R>,
    budget: &mut Budget,
) -> Result<CharpolyAdj<R>, TooLarge> {
    let r = cp.block_of(m).unwrap_or(0);
    let cp = match cp {
        Charpoly::Given(cp) => cp.to_vec(),
        Charpoly::Berkowitz | Charpoly::Block(_) => {
            let mut cp = berkowitz_with(
                &mut Plain(std::marker::PhantomData),
                Square::block(&m.data, m.rows, r),
                budget,
            )?;
            cp.resize(m.rows + 1, R::zero());
            cp
        }
    };
    if b.is_empty() {
        return Ok((cp, Vec::new()));
    }
    let vs = adj_times_krylov_within(m, b, &cp, budget)?;
    let n = m.rows;
    let entries = (0..n)
        .map(|i| vs.iter().map(|v| v[i].clone()).collect())
        .collect();
    Ok((cp, entries))
}

#[cfg(test)]
mod tests;
