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

use crate::numeric::sort::CompactSort;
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
    modes.compact_sort_by(|x, y| y.re.total_cmp(&x.re).then(y.im.total_cmp(&x.im)));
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

/// Samples per line of [`controllability_losses`].
const LINE_SAMPLES: usize = 257;
/// Most points [`controllability_losses`] returns (a pair that is uncontrollable on a whole
/// line would otherwise give every sample).
const MAX_LOSSES: usize = 64;

/// The sign of det[b, A b, ..., A^(n-1) b] with every column scaled to unit length (so the
/// value lies in [-1, 1] whatever the scale of b), 0 when a column vanishes: zero exactly
/// where the pair (a, b) is not controllable.
fn controllability_measure(a: &[f64], b: &[f64], n: usize) -> f64 {
    let mut cols: Vec<Vec<f64>> = Vec::with_capacity(n);
    let mut v = b.to_vec();
    for _ in 0..n {
        let len = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if !(len > 0.0 && len.is_finite()) {
            return 0.0;
        }
        let unit: Vec<f64> = v.iter().map(|x| x / len).collect();
        v = (0..n)
            .map(|i| (0..n).map(|j| a[i * n + j] * unit[j]).sum())
            .collect();
        cols.push(unit);
    }
    // The determinant of the transpose (the columns as rows): the same value.
    super::hurwitz::det(cols)
}

/// A function giving the pair (A~, b~) (row-major A~) at a point of Q.
pub type PairAt<'a> = dyn Fn(&[f64]) -> (Vec<f64>, Vec<f64>) + 'a;

/// Points of the box [lo, hi] where the pair returned by `pair_at` loses controllability or
/// its input vector vanishes, which a grid of sample points misses when they lie between
/// its points (issue 14 item 10). Searched along the lines parallel to each axis through
/// each of `bases`: a sign change of the controllability determinant between two samples
/// is refined by bisection, a local minimum of its magnitude or of |b| by golden section.
/// Each point is a candidate for [`unstabilisable_modes`], which decides.
pub fn controllability_losses(
    pair_at: &PairAt<'_>,
    n: usize,
    lo: &[f64],
    hi: &[f64],
    bases: &[Vec<f64>],
) -> Vec<Vec<f64>> {
    let mut found: Vec<Vec<f64>> = Vec::new();
    let width: Vec<f64> = lo.iter().zip(hi).map(|(l, h)| h - l).collect();
    let mut keep = |q: Vec<f64>| {
        if found.len() >= MAX_LOSSES {
            return;
        }
        let near = |p: &Vec<f64>| {
            p.iter()
                .zip(&q)
                .zip(&width)
                .all(|((a, b), w)| (a - b).abs() <= 1e-9 * w.max(1e-300))
        };
        if !found.iter().any(near) {
            found.push(q);
        }
    };
    for base in bases {
        for axis in 0..lo.len() {
            if width[axis].is_nan() || width[axis] <= 0.0 {
                continue;
            }
            let at = |t: f64| {
                let mut q = base.clone();
                q[axis] = lo[axis] + t * width[axis];
                q
            };
            let measures = |t: f64| {
                let (a, b) = pair_at(&at(t));
                let scale = a.iter().chain(&b).map(|x| x.abs()).fold(1.0, f64::max);
                let b_size = b.iter().map(|x| x.abs()).fold(0.0, f64::max) / scale;
                (controllability_measure(&a, &b, n), b_size)
            };
            let ts: Vec<f64> = (0..LINE_SAMPLES)
                .map(|i| i as f64 / (LINE_SAMPLES - 1) as f64)
                .collect();
            let values: Vec<(f64, f64)> = ts.iter().map(|&t| measures(t)).collect();
            for i in 0..LINE_SAMPLES {
                let (g, bs) = values[i];
                if g == 0.0 || bs == 0.0 {
                    keep(at(ts[i]));
                    continue;
                }
                if i + 1 < LINE_SAMPLES && g * values[i + 1].0 < 0.0 {
                    let (mut a, mut b) = (ts[i], ts[i + 1]);
                    for _ in 0..60 {
                        let m = 0.5 * (a + b);
                        if measures(m).0 * g > 0.0 {
                            a = m;
                        } else {
                            b = m;
                        }
                    }
                    keep(at(0.5 * (a + b)));
                }
                if i == 0 || i + 1 == LINE_SAMPLES {
                    continue;
                }
                // Local minima of |g| and of |b| (roots of even multiplicity, b -> 0).
                for which in [0, 1] {
                    let pick = |v: (f64, f64)| if which == 0 { v.0.abs() } else { v.1 };
                    let (l, c, r) = (pick(values[i - 1]), pick(values[i]), pick(values[i + 1]));
                    if !(c < l && c <= r && c < 1e-2) {
                        continue;
                    }
                    let f = |t: f64| pick(measures(t));
                    let (t, _) = super::eps::golden_section(ts[i - 1], ts[i + 1], &f);
                    keep(at(t));
                }
            }
        }
    }
    found
}
