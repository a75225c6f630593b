//! Hurwitz machinery in f64 for the eps steps (method.md section 5): Hurwitz matrices and
//! Lienard–Chipart tests of coefficient vectors, the same conditions as polynomials in one
//! free coefficient parameter eps, their real roots, and spectral abscissae.
//!
//! Coefficient vectors are written highest power first: `[a_0, a_1, ..., a_d]` is
//! a_0 s^d + a_1 s^(d-1) + ... + a_d. Polynomials in eps are written lowest power first.

/// Entry (i, j) (0-based) of the d x d Hurwitz matrix of `a`: a_(2j - i + 1), zero outside
/// 0..=d.
fn hurwitz_entry<T: Clone>(a: &[T], zero: &T, i: usize, j: usize) -> T {
    let k = 2 * j + 1;
    if k < i {
        return zero.clone();
    }
    a.get(k - i).cloned().unwrap_or_else(|| zero.clone())
}

/// Determinant of a small dense f64 matrix by Gaussian elimination with partial pivoting.
pub fn det(mut m: Vec<Vec<f64>>) -> f64 {
    let n = m.len();
    let mut d = 1.0;
    for c in 0..n {
        let p = (c..n)
            .max_by(|&x, &y| m[x][c].abs().total_cmp(&m[y][c].abs()))
            .unwrap_or(c);
        if m[p][c] == 0.0 {
            return 0.0;
        }
        if p != c {
            m.swap(p, c);
            d = -d;
        }
        d *= m[c][c];
        let (top, below) = m.split_at_mut(c + 1);
        let pivot = &top[c];
        for row in below.iter_mut() {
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
    let m = (0..k)
        .map(|i| (0..k).map(|j| hurwitz_entry(a, &0.0, i, j)).collect())
        .collect();
    det(m)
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
pub type EpsPoly = Vec<f64>;

fn poly_mul(a: &[f64], b: &[f64]) -> EpsPoly {
    if a.is_empty() || b.is_empty() {
        return Vec::new();
    }
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

fn poly_add_scaled(acc: &mut EpsPoly, p: &[f64], s: f64) {
    if acc.len() < p.len() {
        acc.resize(p.len(), 0.0);
    }
    for (a, x) in acc.iter_mut().zip(p) {
        *a += s * x;
    }
}

/// Determinant of a matrix of polynomials in eps by Laplace expansion with memoisation over
/// column subsets (exact in the ring, O(2^k k) polynomial products; k is at most N).
fn poly_det(m: &[Vec<EpsPoly>]) -> EpsPoly {
    let k = m.len();
    // minors[mask] = determinant of rows (k - popcount(mask))..k and columns in mask.
    let mut minors: Vec<Option<EpsPoly>> = vec![None; 1 << k];
    minors[0] = Some(vec![1.0]);
    for mask in 1usize..(1 << k) {
        let row = k - mask.count_ones() as usize;
        let mut acc = Vec::new();
        let mut sign = 1.0;
        #[allow(clippy::needless_range_loop)]
        for c in 0..k {
            if mask & (1 << c) == 0 {
                continue;
            }
            let rest = mask & !(1 << c);
            if let Some(sub) = &minors[rest] {
                poly_add_scaled(&mut acc, &poly_mul(&m[row][c], sub), sign);
            }
            sign = -sign;
        }
        minors[mask] = Some(acc);
    }
    minors[(1 << k) - 1].take().unwrap_or_default()
}

/// The Lienard–Chipart conditions of the coefficient vector `a + eps * b` as polynomials in
/// eps: every coefficient, then Delta_(d-1), Delta_(d-3), ... (method.md section 5).
pub fn conditions_in_eps(a: &[f64], b: &[f64]) -> Vec<EpsPoly> {
    let coeffs: Vec<EpsPoly> = a.iter().zip(b).map(|(&x, &y)| vec![x, y]).collect();
    let d = coeffs.len().saturating_sub(1);
    let mut out = coeffs.clone();
    let mut k = d.saturating_sub(1);
    let zero: EpsPoly = vec![0.0];
    while k >= 2 {
        let m: Vec<Vec<EpsPoly>> = (0..k)
            .map(|i| {
                (0..k)
                    .map(|j| hurwitz_entry(&coeffs, &zero, i, j))
                    .collect()
            })
            .collect();
        out.push(poly_det(&m));
        k = k.saturating_sub(2);
    }
    out
}

/// Evaluates a polynomial in eps (lowest power first) by Horner's rule.
pub fn eval_poly(p: &[f64], x: f64) -> f64 {
    p.iter().rev().fold(0.0, |acc, c| acc * x + c)
}

/// Candidate sign-change points of `p` on (0, inf): the real parts of all its roots that are
/// positive (complex roots are included so that a nearly double real root is never lost;
/// extra points only split intervals that are tested anyway). `None` when the roots cannot
/// be computed (a coefficient is not finite).
pub fn positive_root_candidates(p: &[f64]) -> Option<Vec<f64>> {
    let mut p: Vec<f64> = p.to_vec();
    let scale = p.iter().fold(0.0f64, |m, c| m.max(c.abs()));
    if !scale.is_finite() {
        return None;
    }
    if scale == 0.0 {
        return Some(Vec::new());
    }
    while p.last().is_some_and(|c| c.abs() <= 1e-14 * scale) {
        p.pop();
    }
    let deg = p.len().saturating_sub(1);
    match deg {
        0 => Some(Vec::new()),
        1 => {
            let r = -p[0] / p[1];
            Some(if r > 0.0 { vec![r] } else { Vec::new() })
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
    fn root_candidates_find_positive_roots() {
        // (x - 0.5)(x - 2)(x + 1) = x^3 - 1.5x^2 - 1.5x + 1
        let mut r = positive_root_candidates(&[1.0, -1.5, -1.5, 1.0]).unwrap();
        r.sort_by(f64::total_cmp);
        assert_eq!(r.len(), 2);
        assert!((r[0] - 0.5).abs() < 1e-12 && (r[1] - 2.0).abs() < 1e-12);
    }
}
