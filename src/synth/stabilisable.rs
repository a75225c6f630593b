//! Why a design can fail for structural reasons: modes of the augmented pair (A~(q), b~(q))
//! (method.md section 2) that the input cannot move. Every gain leaves such a mode where it
//! is, so if one lies in the closed right half-plane at some q, no fixed gain stabilises the
//! loop there and the staircase search cannot succeed. A plant zero at s = 0 is the common
//! case: it makes the integrator's mode s = 0 uncontrollable.
//!
//! The test is numeric (f64), used to explain a failed search, never to reject a spec on its
//! own: an orthonormal Krylov basis of b~ (Arnoldi with twice-repeated Gram-Schmidt) spans
//! the controllable subspace; in a basis that completes it, A~ is block upper triangular and
//! the uncontrollable modes are the eigenvalues of its lower right block.

use nalgebra::Complex;

/// The modes of the single-input pair (a, b) (a row-major n x n) that b cannot move, by the
/// controllability staircase; empty when the pair is controllable. A Krylov direction counts
/// as new only if it is longer than `1e-9 * max(|A|_F, |b|, 1)` after orthogonalisation.
pub fn uncontrollable_modes(a: &[f64], b: &[f64], n: usize) -> Vec<Complex<f64>> {
    if n == 0 || a.len() != n * n || b.len() != n {
        return Vec::new();
    }
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let scale = norm(a).max(norm(b)).max(1.0);
    let tol = 1e-9 * scale;
    let mut basis: Vec<Vec<f64>> = Vec::with_capacity(n);
    // Adds v to the basis if it has a part of length > tol outside it.
    let push = |basis: &mut Vec<Vec<f64>>, mut v: Vec<f64>, tol: f64| -> bool {
        for _ in 0..2 {
            for q in basis.iter() {
                let d: f64 = q.iter().zip(&v).map(|(x, y)| x * y).sum();
                for (vi, qi) in v.iter_mut().zip(q) {
                    *vi -= d * qi;
                }
            }
        }
        let len = norm(&v);
        if len > tol {
            basis.push(v.iter().map(|x| x / len).collect());
            true
        } else {
            false
        }
    };
    let mut next = b.to_vec();
    while basis.len() < n && push(&mut basis, next, tol) {
        let q = &basis[basis.len() - 1];
        next = (0..n)
            .map(|i| (0..n).map(|j| a[i * n + j] * q[j]).sum())
            .collect();
    }
    let k = basis.len();
    if k == n {
        return Vec::new();
    }
    // Complete the basis with unit vectors (each has a part of length >= 1 / sqrt(n)
    // outside a subspace of smaller dimension, so one always qualifies).
    let mut complement = Vec::with_capacity(n - k);
    for i in 0..n {
        if basis.len() == n {
            break;
        }
        let mut e = vec![0.0; n];
        e[i] = 1.0;
        if push(&mut basis, e, 0.5 / (n as f64).sqrt()) {
            complement.push(basis.len() - 1);
        }
    }
    let m = complement.len();
    let block: Vec<Vec<f64>> = (0..m)
        .map(|r| {
            (0..m)
                .map(|c| {
                    let (qr, qc) = (&basis[complement[r]], &basis[complement[c]]);
                    (0..n)
                        .map(|i| qr[i] * (0..n).map(|j| a[i * n + j] * qc[j]).sum::<f64>())
                        .sum()
                })
                .collect()
        })
        .collect();
    // The bounded kernel: a non-finite block (an entry of A~ that overflows) gives no
    // modes rather than an endless QR iteration (issue 14 item 1).
    let Some(eigs) = crate::numeric::eigenvalues(&block) else {
        return Vec::new();
    };
    let mut modes: Vec<Complex<f64>> = eigs.iter().map(|&(re, im)| Complex::new(re, im)).collect();
    modes.sort_by(|x, y| y.re.total_cmp(&x.re).then(y.im.total_cmp(&x.im)));
    modes
}

/// The largest |entry| of A~, at least 1: the scale of the thresholds below.
fn entry_scale(a: &[f64]) -> f64 {
    a.iter().map(|x| x.abs()).fold(1.0, f64::max)
}

/// The uncontrollable modes with real part >= -1e-9 (at the scale of A~) at `q`: the ones
/// no gain can stabilise.
pub fn unstabilisable_modes(a: &[f64], b: &[f64], n: usize) -> Vec<Complex<f64>> {
    let scale = entry_scale(a);
    uncontrollable_modes(a, b, n)
        .into_iter()
        .filter(|s| s.re >= -1e-9 * scale)
        .collect()
}

/// Whether the input reaches nothing at all: every entry of b~ below 1e-12 at the scale of
/// A~ (a vanishing input gain).
pub fn input_vanishes(a: &[f64], b: &[f64]) -> bool {
    let scale = entry_scale(a);
    b.iter().all(|x| x.abs() <= 1e-12 * scale)
}

/// Whether a mode is s = 0 as [`describe_mode`] prints it.
pub fn at_origin(s: Complex<f64>) -> bool {
    s.re.abs() < 1e-9 && s.im.abs() < 1e-9
}

/// `s = 1.5`, `s = 0`, `s = 0.3 ± 2i`.
pub fn describe_mode(s: Complex<f64>) -> String {
    let clean = |x: f64| if x.abs() < 1e-9 { 0.0 } else { x };
    let (re, im) = (clean(s.re), clean(s.im));
    let re = super::sig(re, 6);
    if im == 0.0 {
        format!("s = {re}")
    } else {
        format!("s = {re} ± {}i", super::sig(im.abs(), 6))
    }
}
