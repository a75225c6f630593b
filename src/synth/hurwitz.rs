//! Hurwitz machinery in f64 for the eps steps (method.md section 5): Hurwitz matrices and
//! Lienard–Chipart tests of coefficient vectors, the same conditions as polynomials in one
//! free coefficient parameter eps, their real roots, and spectral abscissae.
//!
//! Coefficient vectors are written highest power first: `[a_0, a_1, ..., a_d]` is
//! a_0 s^d + a_1 s^(d-1) + ... + a_d. Polynomials in eps are written lowest power first.

use smallvec::{SmallVec, smallvec};

/// Entry (i, j) (0-based) of the d x d Hurwitz matrix of `a`: a_(2j - i + 1), zero outside
/// 0..=d.
fn hurwitz_entry<T: Clone>(a: &[T], zero: &T, i: usize, j: usize) -> T {
    let k = 2 * j + 1;
    if k < i {
        return zero.clone();
    }
    a.get(k - i).cloned().unwrap_or_else(|| zero.clone())
}

/// The leading k x k Hurwitz matrix of `a` (highest power first), row by row.
pub(crate) fn hurwitz_matrix<T: Clone>(a: &[T], zero: &T, k: usize) -> Vec<Vec<T>> {
    (0..k)
        .map(|i| (0..k).map(|j| hurwitz_entry(a, zero, i, j)).collect())
        .collect()
}

/// Matrices up to this size are worked on the stack: the Hurwitz tests run in the
/// optimiser's innermost loop, where a heap allocation per test would dominate.
const SMALL: usize = 16;

/// Determinant of a small dense f64 matrix by Gaussian elimination with partial pivoting.
pub fn det(m: Vec<Vec<f64>>) -> f64 {
    let n = m.len();
    let mut flat: Vec<f64> = m.into_iter().flatten().collect();
    det_flat(&mut flat, n)
}

/// [`det`] of the n x n matrix stored row by row in `m` (overwritten).
fn det_flat(m: &mut [f64], n: usize) -> f64 {
    let mut d = 1.0;
    for c in 0..n {
        let p = (c..n)
            .max_by(|&x, &y| m[x * n + c].abs().total_cmp(&m[y * n + c].abs()))
            .unwrap_or(c);
        if m[p * n + c] == 0.0 {
            return 0.0;
        }
        if p != c {
            for j in 0..n {
                m.swap(p * n + j, c * n + j);
            }
            d = -d;
        }
        d *= m[c * n + c];
        let (top, below) = m[..n * n].split_at_mut((c + 1) * n);
        let pivot = &top[c * n..];
        for row in below.chunks_exact_mut(n) {
            let f = row[c] / pivot[c];
            for (x, v) in row[c..].iter_mut().zip(&pivot[c..]) {
                *x -= f * v;
            }
        }
    }
    d
}

/// The leading principal minor Delta_k (k = 1..=d) of the Hurwitz matrix of `a`.
pub fn hurwitz_minor(a: &[f64], k: usize) -> f64 {
    // Sized to the usual case: zeroing the whole buffer would cost as much as the test.
    let mut small = [0.0f64; SMALL * SMALL / 4];
    let mut stack;
    let mut heap;
    let m: &mut [f64] = if k <= SMALL / 2 {
        &mut small[..k * k]
    } else if k <= SMALL {
        stack = [0.0f64; SMALL * SMALL];
        &mut stack[..k * k]
    } else {
        heap = vec![0.0; k * k];
        &mut heap
    };
    for i in 0..k {
        for j in 0..k {
            m[i * k + j] = hurwitz_entry(a, &0.0, i, j);
        }
    }
    det_flat(m, k)
}

/// Lienard–Chipart: `a` (with a_0 > 0) is Hurwitz iff every a_i > 0 and
/// Delta_(d-1), Delta_(d-3), ... > 0. Leading zeros are not allowed (the degree is fixed).
pub fn is_hurwitz(a: &[f64]) -> bool {
    let d = a.len().saturating_sub(1);
    if a.is_empty() || a.iter().any(|&x| x.is_nan() || x <= 0.0) {
        return false;
    }
    let mut k = d.saturating_sub(1);
    while k >= 2 {
        let delta = hurwitz_minor(a, k);
        if delta.is_nan() || delta <= 0.0 {
            return false;
        }
        k = k.saturating_sub(2);
    }
    true
}

/// A polynomial in eps with f64 coefficients, lowest power first.
pub type EpsPoly = SmallVec<[f64; 8]>;

/// Determinant of the k x k matrix of polynomials in eps `entry(i, j)` (each of length 1
/// or 2, lowest power first) by Laplace expansion with memoisation over column subsets
/// (exact in the ring, O(2^k k) polynomial products; k is at most N). The memo is one flat
/// buffer: a minor over r rows has at most r + 1 coefficients.
fn poly_det(k: usize, entry: &dyn Fn(usize, usize) -> ([f64; 2], usize)) -> EpsPoly {
    let stride = k + 1;
    // minor(mask) = determinant of rows (k - popcount(mask))..k and columns in mask.
    let mut store: SmallVec<[f64; 256]> = smallvec![0.0; (1usize << k) * stride];
    let mut len: SmallVec<[usize; 64]> = smallvec![0; 1 << k];
    store[0] = 1.0;
    len[0] = 1;
    let mut prod: EpsPoly = smallvec![0.0; stride];
    for mask in 1usize..(1 << k) {
        let row = k - mask.count_ones() as usize;
        let (done, acc) = store.split_at_mut(mask * stride);
        let acc = &mut acc[..stride];
        let mut acc_len = 0;
        let mut sign = 1.0;
        for c in 0..k {
            if mask & (1 << c) == 0 {
                continue;
            }
            let rest = mask & !(1 << c);
            let sub = &done[rest * stride..rest * stride + len[rest]];
            let (e, e_len) = entry(row, c);
            let e = &e[..e_len];
            if !sub.is_empty() {
                // acc += sign * (e * sub), the product formed first.
                let p_len = e.len() + sub.len() - 1;
                prod[..p_len].fill(0.0);
                for (i, x) in e.iter().enumerate() {
                    for (j, y) in sub.iter().enumerate() {
                        prod[i + j] += x * y;
                    }
                }
                acc_len = acc_len.max(p_len);
                for (a, x) in acc.iter_mut().zip(&prod[..p_len]) {
                    *a += sign * x;
                }
            }
            sign = -sign;
        }
        len[mask] = acc_len;
    }
    let full = (1usize << k) - 1;
    EpsPoly::from_slice(&store[full * stride..full * stride + len[full]])
}

/// The Lienard–Chipart conditions of the coefficient vector `a + eps * b` as polynomials in
/// eps: every coefficient, then Delta_(d-1), Delta_(d-3), ... (method.md section 5).
pub fn conditions_in_eps(a: &[f64], b: &[f64]) -> Vec<EpsPoly> {
    let coeffs: SmallVec<[[f64; 2]; 16]> = a.iter().zip(b).map(|(&x, &y)| [x, y]).collect();
    let d = coeffs.len().saturating_sub(1);
    let mut out: Vec<EpsPoly> = Vec::with_capacity(coeffs.len() + d / 2);
    out.extend(coeffs.iter().map(|c| EpsPoly::from_slice(c)));
    // Entry (i, j) of the Hurwitz matrix of the coefficients, zero outside 0..=d.
    let entry = |i: usize, j: usize| -> ([f64; 2], usize) {
        match (2 * j + 1).checked_sub(i).and_then(|t| coeffs.get(t)) {
            Some(c) => (*c, 2),
            None => ([0.0, 0.0], 1),
        }
    };
    let mut k = d.saturating_sub(1);
    while k >= 2 {
        if k > POLY_LAPLACE_MAX {
            // Not formed (see POLY_LAPLACE_MAX): a condition that cannot be evaluated
            // admits nothing, so no eps is claimed admissible here, and the smaller
            // minors would not change that.
            out.push(smallvec![f64::NAN]);
            break;
        }
        out.push(poly_det(k, &entry));
        k = k.saturating_sub(2);
    }
    out
}

/// The largest Hurwitz minor [`conditions_in_eps`] expands (by Laplace over its 2^k
/// column subsets, with 2^k minors of up to k + 1 coefficients in memory: 176 MiB at 20).
/// A step polynomial of degree above 21, which only loops of order 22 and more have, is
/// refused by the work budget ([`admissible_cost`] saturates) before its minors would be
/// formed. Division-free alternatives lose the minors to cancellation in f64 (Berkowitz's
/// powers of a 17 x 17 Hurwitz matrix reach 1e27 for a minor of 0.1).
const POLY_LAPLACE_MAX: usize = 20;

/// The operations of one [`is_hurwitz`] of a coefficient vector of length `len` (its
/// Hurwitz minors by elimination), an estimate for the synthesis's work budget.
pub fn hurwitz_test_cost(len: usize) -> u64 {
    let d = len.saturating_sub(1) as u64;
    let mut ops = d + 1;
    let mut k = d.saturating_sub(1);
    while k >= 2 {
        ops += k * k * k / 3 + k;
        k -= 2;
    }
    ops
}

/// The operations of one [`spectral_abscissa`] of a coefficient vector of length `len`
/// (the QR iteration on its companion matrix), for the work budget.
pub fn abscissa_cost(len: usize) -> u64 {
    let d = len.saturating_sub(1) as u64;
    10 * d * d * d + 1
}

/// The operations of one admissible set of eps for a step polynomial of length `len`
/// ([`conditions_in_eps`] by Laplace over 2^k column subsets, the roots of every condition,
/// and the Hurwitz tests between them), for the work budget.
pub fn admissible_cost(len: usize) -> u64 {
    let d = len.saturating_sub(1) as u64;
    let mut ops = d + 1;
    let mut k = d.saturating_sub(1);
    while k >= 2 {
        if k as usize > POLY_LAPLACE_MAX {
            return u64::MAX;
        }
        // Measured: about 5e8 of these per second.
        ops = ops.saturating_add((1u64 << k) * k * k / 2 + 10 * k * k * k);
        k -= 2;
    }
    ops.saturating_add(d * d * hurwitz_test_cost(len))
}

/// Evaluates a polynomial in eps (lowest power first) by Horner's rule.
pub fn eval_poly(p: &[f64], x: f64) -> f64 {
    p.iter().rev().fold(0.0, |acc, c| acc * x + c)
}

/// Candidate sign-change points of `p` on (0, inf): the real parts of all its roots that are
/// positive (complex roots are included so that a nearly double real root is never lost;
/// extra points only split intervals that are tested anyway). `None` when the roots cannot
/// be computed (a coefficient is not finite).
pub fn positive_root_candidates(p: &[f64]) -> Option<SmallVec<[f64; 16]>> {
    let mut p: SmallVec<[f64; 16]> = SmallVec::from_slice(p);
    let scale = p.iter().fold(0.0f64, |m, c| m.max(c.abs()));
    if !scale.is_finite() {
        return None;
    }
    if scale == 0.0 {
        return Some(SmallVec::new());
    }
    while p.last().is_some_and(|c| c.abs() <= 1e-14 * scale) {
        p.pop();
    }
    let deg = p.len().saturating_sub(1);
    match deg {
        0 => Some(SmallVec::new()),
        1 => {
            let r = -p[0] / p[1];
            Some(if r > 0.0 {
                smallvec![r]
            } else {
                SmallVec::new()
            })
        }
        _ => {
            // Highest power first for the root finder.
            p.reverse();
            let roots = crate::numeric::poly_roots(&p)?;
            Some(
                roots
                    .iter()
                    .map(|z| z.0)
                    .filter(|&r| r > 0.0 && r.is_finite())
                    .collect(),
            )
        }
    }
}

/// How far below a bound [`clearly_left_of`] asks the roots to be, relative to the bound:
/// far more than the rounding of the roots computed by [`spectral_abscissa`] (or of the
/// shifted test), so that a polynomial it dismisses never has a computed abscissa at or
/// above the bound.
const CLEARANCE: f64 = 1e-3;

/// Whether every root of `a` (highest power first) has real part below `c` with room to
/// spare (below c - CLEARANCE |c|), decided without computing the roots: a(s + c') is
/// Hurwitz for that c' (a Taylor shift, then Lienard–Chipart). False when it cannot say,
/// so that a caller only ever skips work on a true answer. This is how the optimiser
/// compares a closed loop with the worst one so far: the comparison is all it needs, and
/// it costs a fraction of the eigenvalues of the companion matrix.
pub fn clearly_left_of(a: &[f64], c: f64) -> bool {
    if !c.is_finite() || c == 0.0 || a.is_empty() {
        return false;
    }
    let shift = c - CLEARANCE * c.abs();
    let mut b: SmallVec<[f64; 16]> = SmallVec::from_slice(a);
    let d = b.len() - 1;
    for i in 0..d {
        for j in 1..=d - i {
            b[j] += shift * b[j - 1];
        }
    }
    is_hurwitz(&b)
}

/// The spectral abscissa (largest real part of a root) of a coefficient vector, highest power
/// first, with a_0 != 0; +inf when the degree collapses or the roots cannot be computed (a
/// coefficient is not finite), so that such a loop never counts as stable.
pub fn spectral_abscissa(a: &[f64]) -> f64 {
    if a.is_empty() || a[0] == 0.0 {
        return f64::INFINITY;
    }
    crate::numeric::poly_spectral_abscissa(a).unwrap_or(f64::INFINITY)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn from_roots(roots: &[f64]) -> Vec<f64> {
        // highest power first
        let mut p = vec![1.0];
        for &r in roots {
            let mut q = vec![0.0; p.len() + 1];
            for (i, c) in p.iter().enumerate() {
                q[i] += c;
                q[i + 1] -= r * c;
            }
            p = q;
        }
        p
    }

    #[test]
    fn hurwitz_tests_match_root_locations() {
        assert!(is_hurwitz(&from_roots(&[-1.0, -2.0, -3.0, -4.0])));
        assert!(!is_hurwitz(&from_roots(&[-1.0, -2.0, 0.5, -4.0])));
        // s^3 + s^2 + s + 2: positive coefficients, Delta_2 = 1 - 2 < 0.
        assert!(!is_hurwitz(&[1.0, 1.0, 1.0, 2.0]));
        assert!(is_hurwitz(&[1.0, 2.0, 1.0, 1.0]));
        let a = from_roots(&[-0.5, -1.5, -2.5]);
        assert!((spectral_abscissa(&a) + 0.5).abs() < 1e-12);
    }

    #[test]
    fn clearly_left_of_agrees_with_the_roots() {
        let a = from_roots(&[-0.5, -1.5, -2.5]);
        assert!(clearly_left_of(&a, -0.49));
        assert!(clearly_left_of(&a, 0.1));
        assert!(!clearly_left_of(&a, -0.5));
        assert!(!clearly_left_of(&a, -0.5003));
        assert!(!clearly_left_of(&a, -0.6));
        // A lightly damped pair beside a fast pole (the F-16's spread).
        let mut p = from_roots(&[-6019.0]);
        let pair = [1.0, 2.0 * 0.0019363, 0.0019363f64.powi(2) + 13.3f64.powi(2)];
        let mut q = vec![0.0; p.len() + 2];
        for (i, x) in p.iter().enumerate() {
            for (j, y) in pair.iter().enumerate() {
                q[i + j] += x * y;
            }
        }
        p = q;
        assert!(clearly_left_of(&p, -0.0019));
        assert!(!clearly_left_of(&p, -0.00194));
        assert!(!clearly_left_of(&[1.0, 1.0], f64::INFINITY));
        assert!(!clearly_left_of(&[1.0, 1.0], 0.0));
    }

    #[test]
    fn hurwitz_minor_of_a_cubic() {
        // Delta_2 of a0 s^3 + a1 s^2 + a2 s + a3 is a1 a2 - a0 a3.
        let a = [2.0, 3.0, 5.0, 7.0];
        assert!((hurwitz_minor(&a, 2) - (3.0 * 5.0 - 2.0 * 7.0)).abs() < 1e-12);
        assert!((hurwitz_minor(&a, 3) - 7.0 * (3.0 * 5.0 - 2.0 * 7.0)).abs() < 1e-12);
    }

    #[test]
    fn conditions_in_eps_agree_with_pointwise_values() {
        let a = [0.0, 1.0, 3.0, 2.0, 5.0];
        let b = [1.0, 4.0, -1.0, 0.5, 2.0];
        let conds = conditions_in_eps(&a, &b);
        for &eps in &[0.01, 0.3, 1.7, 12.0] {
            let c: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x + eps * y).collect();
            let d = c.len() - 1;
            assert!((eval_poly(&conds[d + 1], eps) - hurwitz_minor(&c, d - 1)).abs() < 1e-9);
            for i in 0..=d {
                assert!((eval_poly(&conds[i], eps) - c[i]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn minors_past_the_laplace_limit_are_refused_not_formed() {
        // Degree 22: Delta_21 would need 2^21 minors. Its cost saturates (the work budget
        // refuses it), and a direct call admits nothing instead of allocating them.
        let d = POLY_LAPLACE_MAX + 2;
        assert_eq!(admissible_cost(d + 1), u64::MAX);
        assert!(admissible_cost(d) < u64::MAX);
        let a: Vec<f64> = (0..=d).map(|i| 1.0 + 0.1 * i as f64).collect();
        let b = vec![0.5; d + 1];
        let conds = conditions_in_eps(&a, &b);
        assert!(conds[d + 1].iter().all(|x| x.is_nan()));
        assert!(super::super::eps::admissible_at(&b, &a).is_empty());
    }

    #[test]
    fn root_candidates_find_positive_roots() {
        // (x - 0.5)(x - 2)(x + 1) = x^3 - 1.5x^2 - 1.5x + 1
        let mut r = positive_root_candidates(&[1.0, -1.5, -1.5, 1.0]).unwrap();
        r.sort_by(f64::total_cmp);
        assert_eq!(r.len(), 2);
        assert!((r[0] - 0.5).abs() < 1e-12 && (r[1] - 2.0).abs() < 1e-12);
    }
}
