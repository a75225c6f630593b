//! Why a design can fail for structural reasons: modes of the augmented pair (A~(q), b~(q))
//! (method.md section 2) that the input cannot move. Every gain leaves such a mode where it
//! is, so if one lies in the closed right half-plane at some q, no fixed gain stabilises the
//! loop there and the staircase search cannot succeed. A plant zero at s = 0 is the common
//! case: it makes the integrator's mode s = 0 uncontrollable.
//!
//! The test at a point is numeric (f64), used to explain a failed search, never to reject a
//! spec on its own: an orthonormal Krylov basis of b~ (Arnoldi with twice-repeated
//! Gram-Schmidt) spans the controllable subspace; in a basis that completes it, A~ is block
//! upper triangular and the uncontrollable modes are the eigenvalues of its lower right block.
//!
//! The points to test between a grid's points come from the controllability determinant
//! det[b~, A~ b~, ...] on lines of Q ([`controllability_losses`]): its exact real roots where
//! A~ and b~ are polynomial in the parameters (the pair is then evaluated exactly at each
//! root, to far beyond f64 precision, so that what vanishes there is 0), interval exclusion
//! of the rest of the line where they are not.
#![warn(missing_docs)]

use crate::cas::roots::real_roots_within;
use crate::cas::{Budget, Interval, Matrix, Mono, Poly, Rational, Ring, Var, det_within};
use crate::numeric::sort::CompactSort;
use nalgebra::Complex;

/// The modes of the single-input pair (a, b) (a row-major n x n) that b cannot move, by the
/// controllability staircase; empty when the pair is controllable. b counts as a direction
/// if it is longer than `1e-12 * max(|A|_F, 1)` (as in [`input_vanishes`]); each further
/// Krylov direction `A q` counts as new only if its part outside the basis is longer than
/// `1e-9 |A q|`. A tolerance at the scale of |A| instead would call b negligible wherever
/// one entry of A is large, and report modes at points where the pair is controllable.
pub fn uncontrollable_modes(a: &[f64], b: &[f64], n: usize) -> Vec<Complex<f64>> {
    if n == 0 || a.len() != n * n || b.len() != n {
        return Vec::new();
    }
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let tol = 1e-12 * norm(a).max(1.0);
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
    let mut next_tol = tol;
    while basis.len() < n && push(&mut basis, next, next_tol) {
        let q = &basis[basis.len() - 1];
        next = (0..n)
            .map(|i| (0..n).map(|j| a[i * n + j] * q[j]).sum())
            .collect();
        next_tol = 1e-9 * norm(&next);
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
    let re = crate::numfmt::significant(re, 6);
    if im == 0.0 {
        format!("s = {re}")
    } else {
        format!("s = {re} ± {}i", crate::numfmt::significant(im.abs(), 6))
    }
}

/// Samples per line of the sampled search in [`controllability_losses`].
const LINE_SAMPLES: usize = 257;
/// Most points [`controllability_losses`] returns (a pair that is uncontrollable on a whole
/// line would otherwise give every sample).
const MAX_LOSSES: usize = 64;
/// Budget of the exact controllability determinant on one line, in term products and words
/// (see [`crate::cas::Budget`]).
const EXACT_WORK: u64 = 4_000_000;
const EXACT_WORDS: u64 = 4_000_000;
/// Budget of the exact root isolation on one line, in rational operations.
const ROOT_WORK: u64 = 1 << 26;
/// Most lines searched by interval exclusion (the others that exact roots cannot serve
/// are sampled), and the enclosures after which a line where none excluded anything falls
/// back to sampling (every piece of 1/128 of the line tried).
const INEXACT_LINES: usize = 12;
const HOPELESS_AFTER: usize = 255;
/// The width (relative to the line's) below which a piece of the line whose enclosure of
/// the controllability determinant contains 0 is not split further.
const INTERVAL_LEAF: f64 = 1.0 / 4096.0;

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

/// The Krylov vectors b, A b, ..., A^(n-1) b of a pair over any ring (a row-major).
fn krylov<R: Ring>(a: &[R], b: &[R], n: usize) -> Vec<Vec<R>> {
    let mut cols: Vec<Vec<R>> = Vec::with_capacity(n);
    let mut v = b.to_vec();
    for _ in 0..n {
        let next = (0..n)
            .map(|i| {
                (0..n).fold(R::zero(), |acc, j| {
                    if a[i * n + j].is_zero() || v[j].is_zero() {
                        acc
                    } else {
                        acc.add(&a[i * n + j].mul(&v[j]))
                    }
                })
            })
            .collect();
        cols.push(std::mem::replace(&mut v, next));
    }
    cols
}

/// A function giving the pair (A~, b~) (row-major A~) at a point of Q.
pub type PairAt<'a> = dyn Fn(&[f64]) -> (Vec<f64>, Vec<f64>) + 'a;
/// A function enclosing the pair (row-major A~, then b~) over a box of Q, `None` where it
/// cannot (a domain error).
pub type PairOver<'a> = dyn Fn(&[Interval]) -> Option<Vec<Interval>> + 'a;

/// The pair (A~(q), b~(q)) of a derivation in the three forms the search uses.
pub struct Pair<'a> {
    /// A~ (N x N) as polynomials over the parameters' symbols `params` and atoms.
    pub a: &'a Matrix<Poly>,
    /// b~, the same way.
    pub b: &'a [Poly],
    /// The uncertain parameters' symbols, in the order of the points of Q.
    pub params: &'a [Var],
    /// The pair in f64 at a point.
    pub at: &'a PairAt<'a>,
    /// Enclosures of the pair over a box.
    pub over: &'a PairOver<'a>,
    /// N.
    pub n: usize,
    /// The lower corner of the box Q, exactly.
    pub lo: &'a [Rational],
    /// The upper corner.
    pub hi: &'a [Rational],
}

/// A point of Q where the pair may lose controllability, with the pair there when it was
/// evaluated exactly (at an exact root the f64 evaluation of an expanded polynomial can
/// cancel into noise larger than the entry it should give).
#[derive(Clone, Debug, PartialEq)]
pub struct Loss {
    /// The point.
    pub q: Vec<f64>,
    /// (row-major A~, b~) at `q`, rounded from exact values.
    pub pair: Option<PairValue>,
}

/// The pair at a point: (row-major A~, b~).
pub type PairValue = (Vec<f64>, Vec<f64>);

/// A line of Q searched by [`controllability_losses`]: through `base`, along `axis`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Line {
    /// A point of the line; its coordinate along `axis` does not matter.
    pub base: Vec<Rational>,
    /// The parameter that varies along the line.
    pub axis: usize,
}

/// How a line was searched, the strongest first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Method {
    /// The real roots of the controllability determinant restricted to the line, isolated
    /// exactly ([`crate::cas::roots`]): every point of the line where the pair loses
    /// controllability.
    Exact,
    /// Interval enclosures of the determinant exclude every other part of the line (every
    /// such point lies in one of the pieces left); inside those pieces, the points are
    /// found from the f64 determinant (sign changes, local minima).
    Interval,
    /// Samples, sign changes and local minima of the determinant: may miss a point.
    Sampled,
}

/// Points of the box Q where the pair loses controllability or its input vector vanishes,
/// which a grid of sample points misses when they lie between its points (issue 14 item
/// 10), searched on each of `lines`: exactly where A~ and b~ are polynomial (or Laurent) in
/// the parameters, by interval exclusion otherwise, by sampling when neither finishes
/// within its budget (interval exclusion on the first `INEXACT_LINES` (12) lines that
/// need it, sampling on the others). Each point is a candidate for [`unstabilisable_modes`], which
/// decides; returned with the weakest method any line needed.
pub fn controllability_losses(pair: &Pair<'_>, lines: &[Line]) -> (Vec<Loss>, Method) {
    let mut found: Vec<Loss> = Vec::new();
    let mut weakest = Method::Exact;
    let width: Vec<f64> = pair
        .lo
        .iter()
        .zip(pair.hi)
        .map(|(l, h)| h.to_f64() - l.to_f64())
        .collect();
    let mut keep = |q: Vec<f64>, pair: Option<PairValue>| {
        if found.len() >= MAX_LOSSES {
            return;
        }
        let near = |p: &Loss| {
            p.q.iter()
                .zip(&q)
                .zip(&width)
                .all(|((a, b), w)| (a - b).abs() <= 1e-9 * w.max(1e-300))
        };
        if !found.iter().any(near) {
            found.push(Loss { q, pair });
        }
    };
    let mut inexact = 0;
    for line in lines {
        let axis = line.axis;
        if axis >= pair.lo.len() || pair.lo[axis] >= pair.hi[axis] {
            continue;
        }
        let base: Vec<f64> = line.base.iter().map(Rational::to_f64).collect();
        let at = |t: f64| {
            let mut q = base.clone();
            q[axis] = t;
            q
        };
        if let Some(roots) = exact_on_line(pair, line) {
            roots.into_iter().for_each(|(t, ab)| keep(at(t), Some(ab)));
            continue;
        }
        // Interval exclusion costs up to thousands of enclosures a line: on the first
        // lines only (the caller lists the ones through the nominal point first); the
        // others are sampled (257 f64 evaluations).
        inexact += 1;
        let enclosed = if inexact <= INEXACT_LINES {
            interval_on_line(pair, &base, axis)
        } else {
            None
        };
        if let Some(ts) = enclosed {
            weakest = weakest.max(Method::Interval);
            ts.into_iter().for_each(|t| keep(at(t), None));
        } else {
            weakest = weakest.max(Method::Sampled);
            sampled_on_line(pair, &base, axis, &mut |q| keep(q, None));
        }
    }
    (found, weakest)
}

/// `p` on the line: the other parameters replaced by their exact values in `base`; `None`
/// if `p` has an atom (sin(q), sqrt(..): not polynomial) or a parameter at 0 with a
/// negative power.
fn restrict(p: &Poly, params: &[Var], base: &[Rational], axis: usize) -> Option<Poly> {
    let mut terms = Vec::with_capacity(p.len());
    for (m, c) in p.terms() {
        let mut coef = c.clone();
        let mut mono = Mono::new();
        for &(v, e) in m {
            let k = params.iter().position(|&w| w == v)?;
            if k == axis {
                mono.push((v, e));
            } else {
                coef = &coef * &base[k].pow(e)?;
            }
        }
        terms.push((mono, coef));
    }
    Some(Poly::from_terms(terms))
}

/// The points of `line` where det[b~, A~ b~, ...] vanishes, from its exact roots; `None`
/// when the pair is not polynomial in the parameters, the determinant vanishes on the
/// whole line, or a budget ends. With each point, the pair there, evaluated exactly at the
/// rational midpoint of the root's isolating interval.
fn exact_on_line(pair: &Pair<'_>, line: &Line) -> Option<Vec<(f64, PairValue)>> {
    let (n, axis) = (pair.n, line.axis);
    let a: Vec<Poly> = pair
        .a
        .data
        .iter()
        .map(|p| restrict(p, pair.params, &line.base, axis))
        .collect::<Option<_>>()?;
    let b: Vec<Poly> = pair
        .b
        .iter()
        .map(|p| restrict(p, pair.params, &line.base, axis))
        .collect::<Option<_>>()?;
    if a.len() != n * n || b.len() != n {
        return None;
    }
    let cols = krylov(&a, &b, n);
    let v = pair.params[axis];
    let words: u64 = cols.iter().flatten().map(Poly::size_in_words).sum();
    if words > EXACT_WORDS {
        return None;
    }
    let mut budget = Budget::new(EXACT_WORK, EXACT_WORDS);
    let det = det_within(&Matrix::from_rows(cols), &mut budget).ok()?;
    if det.is_zero() {
        return None;
    }
    // A Laurent polynomial in the axis parameter: times its lowest power, the same roots
    // (the parameter's value 0, where a negative power is undefined, is not one of them).
    let low = det.low_degree_in(v).min(0);
    let shifted = det.mul(&Poly::var_pow(v, -low));
    // Every coefficient is a constant: the line's restriction left only `v`.
    let dense: Vec<Rational> = shifted
        .coeffs_in(v)?
        .iter()
        .map(Poly::as_constant)
        .collect::<Option<_>>()?;
    // Each root to 2^-256 of the line: the pair evaluated exactly there rounds to its
    // values at the root, so an entry that vanishes at the root is 0 or nearly.
    let width = &(&pair.hi[axis] - &pair.lo[axis]) * &Rational::new(1, 1 << 32).pow(8)?;
    let roots = real_roots_within(
        &dense,
        &pair.lo[axis],
        &pair.hi[axis],
        ROOT_WORK,
        Some(&width),
    )?;
    let at = |p: &Poly, x: &Rational| -> Option<f64> {
        let mut sum = Rational::ZERO;
        for (m, c) in p.terms() {
            let e = m.first().map_or(0, |&(_, e)| e);
            sum = &sum + &(c * &x.pow(e)?);
        }
        Some(sum.to_f64())
    };
    roots
        .iter()
        .map(|r| {
            let x = r.midpoint();
            let a_at = a.iter().map(|p| at(p, &x)).collect::<Option<Vec<_>>>()?;
            let b_at = b.iter().map(|p| at(p, &x)).collect::<Option<Vec<_>>>()?;
            Some((r.to_f64(), (a_at, b_at)))
        })
        .collect()
}

/// The points of the line through `base` along `axis` where the controllability
/// determinant vanishes (or nearly): the pieces of the line on which its interval
/// enclosure contains 0, split down to 1/4096 of the line (so at most 8191 enclosures),
/// exclude the rest of the line; inside each run of adjacent pieces, a sign change of the
/// f64 determinant between piece ends is refined by bisection, a local minimum of its
/// magnitude by golden section. `None` when the enclosures cannot be formed.
fn interval_on_line(pair: &Pair<'_>, base: &[f64], axis: usize) -> Option<Vec<f64>> {
    let n = pair.n;
    let (lo, hi) = (
        pair.lo[axis].to_interval().lo,
        pair.hi[axis].to_interval().hi,
    );
    let leaf = INTERVAL_LEAF * (hi - lo);
    if !leaf.is_finite() || leaf <= 0.0 {
        return None;
    }
    let mut enclosed_any = false;
    let mut may_vanish = |x: Interval| -> bool {
        let mut q: Vec<Interval> = base.iter().map(|&v| Interval::point(v)).collect();
        q[axis] = x;
        let Some(v) = (pair.over)(&q) else {
            return true;
        };
        if v.len() != n * n + n {
            return true;
        }
        enclosed_any = true;
        let (a, b) = v.split_at(n * n);
        let m = Matrix::from_rows(krylov(a, b, n));
        let det = crate::cas::charpoly(&m)[n];
        det.is_nan() || det.contains_zero()
    };
    let mut pieces: Vec<Interval> = Vec::new();
    let mut stack = vec![Interval::new(lo, hi)];
    let (mut evaluated, mut excluded) = (0, 0);
    while let Some(x) = stack.pop() {
        // Pieces of 1/128 of the line and not one excluded: the enclosures are too wide
        // here (wrapping grows with N), and splitting further would only cost time.
        if evaluated == HOPELESS_AFTER && excluded == 0 {
            return None;
        }
        evaluated += 1;
        if !may_vanish(x) {
            excluded += 1;
            continue;
        }
        if x.width() <= leaf {
            pieces.push(x);
            continue;
        }
        let (l, r) = x.bisect();
        stack.push(r);
        stack.push(l);
    }
    if !enclosed_any {
        return None;
    }
    // |det| of the raw Krylov vectors: the determinant itself, not the normalised
    // measure, which also falls where the Krylov vectors grow large.
    let det = |t: f64| {
        let mut q = base.to_vec();
        q[axis] = t;
        let (a, b) = (pair.at)(&q);
        super::hurwitz::det(krylov(&a, &b, n))
    };
    // Depth-first, left first: the pieces are in order.
    let mut points = Vec::new();
    let mut k = 0;
    while k < pieces.len() {
        let mut ends = vec![pieces[k].lo.max(lo), pieces[k].hi.min(hi)];
        while k + 1 < pieces.len() && pieces[k + 1].lo <= ends[ends.len() - 1] {
            k += 1;
            ends.push(pieces[k].hi.min(hi));
        }
        k += 1;
        let values: Vec<f64> = ends.iter().map(|&t| det(t)).collect();
        let last = ends.len() - 1;
        for i in 0..=last {
            if values[i] == 0.0 {
                points.push(ends[i]);
                continue;
            }
            if i < last && values[i] * values[i + 1] < 0.0 {
                points.push(sign_change(&det, ends[i], ends[i + 1], values[i]));
            }
            // A local minimum of |det| among the piece ends (ends of the run included):
            // a root of even multiplicity, or a near miss the caller's test rejects.
            let left = if i > 0 {
                values[i - 1].abs()
            } else {
                f64::INFINITY
            };
            let right = if i < last {
                values[i + 1].abs()
            } else {
                f64::INFINITY
            };
            let c = values[i].abs();
            if c < left && c <= right {
                let (a, b) = (ends[i.saturating_sub(1)], ends[(i + 1).min(last)]);
                let (t, _) = super::eps::golden_section(a, b, &|t| det(t).abs());
                points.push(t);
            }
        }
        if points.len() >= MAX_LOSSES {
            break;
        }
    }
    Some(points)
}

/// The point in [a, b] where `f` changes sign (`f(a) = fa`, `f(b)` of the other sign),
/// by 60 bisections.
fn sign_change(f: &dyn Fn(f64) -> f64, mut a: f64, mut b: f64, fa: f64) -> f64 {
    for _ in 0..60 {
        let m = 0.5 * (a + b);
        if f(m) * fa > 0.0 {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

/// The sampled search on one line: a sign change of the controllability determinant
/// between two samples is refined by bisection, a local minimum of its magnitude or of |b|
/// by golden section.
fn sampled_on_line(pair: &Pair<'_>, base: &[f64], axis: usize, keep: &mut dyn FnMut(Vec<f64>)) {
    let n = pair.n;
    let (lo, hi) = (pair.lo[axis].to_f64(), pair.hi[axis].to_f64());
    let width = hi - lo;
    if width.is_nan() || width <= 0.0 {
        return;
    }
    let at = |t: f64| {
        let mut q = base.to_vec();
        q[axis] = lo + t * width;
        q
    };
    let measures = |t: f64| {
        let (a, b) = (pair.at)(&at(t));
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
            keep(at(sign_change(&|t| measures(t).0, ts[i], ts[i + 1], g)));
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

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The augmented pair of x1' = x2, x2' = -x1 - x2 + u with output c1(q) x1 + x2 and one
    /// integrator: it loses controllability exactly where c1(q) = 0 (a plant zero at s = 0).
    fn pair_with(c1: Poly) -> (Matrix<Poly>, Vec<Poly>) {
        let (z, one) = (Poly::zero(), Poly::one());
        let a = Matrix::from_rows(vec![
            vec![z.clone(), one.clone(), z.clone()],
            vec![one.neg(), one.neg(), z.clone()],
            vec![c1.neg(), one.neg(), z.clone()],
        ]);
        (a, vec![z.clone(), one, z])
    }

    /// `scale * (q^2 - k)^mult` over the symbol `q`.
    fn c1_poly(q: Var, k: i64, scale: i64, mult: u32) -> Poly {
        Poly::var(q)
            .pow(2)
            .sub(&Poly::int(k))
            .pow(mult)
            .scale(&Rational::int(scale))
    }

    fn search(
        c1: &Poly,
        params: &[Var],
        lo: f64,
        hi: f64,
        f: &dyn Fn(f64) -> f64,
    ) -> (Vec<Vec<f64>>, Method) {
        let (found, how) = search_losses(c1, params, lo, hi, f, false);
        (found.into_iter().map(|l| l.q).collect(), how)
    }

    fn search_losses(
        c1: &Poly,
        params: &[Var],
        lo: f64,
        hi: f64,
        f: &dyn Fn(f64) -> f64,
        hopeless: bool,
    ) -> (Vec<Loss>, Method) {
        let (a, b) = pair_with(c1.clone());
        let numeric = |c: f64| {
            let a = vec![0.0, 1.0, 0.0, -1.0, -1.0, 0.0, -c, -1.0, 0.0];
            (a, vec![0.0, 1.0, 0.0])
        };
        let at = |q: &[f64]| numeric(f(q[0]));
        // An enclosure of c1 over a box by its monotone pieces is not available here; the
        // natural one of the expanded square (the dependency problem included) is what the
        // compiled form gives too.
        let over = |q: &[Interval]| -> Option<Vec<Interval>> {
            let x = q[0];
            let c = if hopeless {
                Interval::ENTIRE
            } else {
                c1.eval_interval(&[x]).ok()?
            };
            let (z, one) = (Interval::ZERO, Interval::ONE);
            Some(vec![z, one, z, -one, -one, z, -c, -one, z, z, one, z])
        };
        let (lo, hi) = (
            Rational::parse(&format!("{lo}")).unwrap(),
            Rational::parse(&format!("{hi}")).unwrap(),
        );
        let pair = Pair {
            a: &a,
            b: &b,
            params,
            at: &at,
            over: &over,
            n: 3,
            lo: std::slice::from_ref(&lo),
            hi: std::slice::from_ref(&hi),
        };
        let line = Line {
            base: vec![lo.clone()],
            axis: 0,
        };
        controllability_losses(&pair, &[line])
    }

    proptest! {
        /// A simple or double root at sqrt(k), however steep: found exactly when the pair is
        /// polynomial in q, by interval exclusion when it is not (the parameter list does not
        /// name q, as for an atom), to the last bits or close to them.
        #[test]
        fn finds_roots_between_samples(k in 2i64..40, mult in 1u32..3, scale_exp in 0u32..10) {
            let root = (k as f64).sqrt();
            prop_assume!(root.fract() != 0.0);
            let q = Var(0);
            let scale = 10i64.pow(scale_exp);
            let c1 = c1_poly(q, k, scale, mult);
            let f = |x: f64| scale as f64 * (x * x - k as f64).powi(mult as i32);
            let (lo, hi) = ((root - 0.7).floor(), (root + 0.9).ceil());
            let (exact, how) = search(&c1, &[q], lo, hi, &f);
            prop_assert_eq!(how, Method::Exact);
            prop_assert_eq!(exact.len(), 1);
            prop_assert!((exact[0][0] - root).abs() <= 4.0 * f64::EPSILON * root);
            let (enclosed, how) = search(&c1, &[Var(1)], lo, hi, &f);
            prop_assert_eq!(how, Method::Interval);
            prop_assert!(
                enclosed.iter().any(|p| (p[0] - root).abs() <= 1e-6 * root),
                "{:?} misses {}", enclosed, root
            );
            // Every point found is where the pair is (numerically) uncontrollable.
            for p in &enclosed {
                prop_assert!(f(p[0]).abs() <= 1e-3 * scale as f64, "{:?}", p);
            }
        }
    }

    /// Enclosures that never exclude anything (as the wrapping effect gives for a large N)
    /// are given up after the pieces of 1/128 of the line, and the line is sampled instead.
    #[test]
    fn hopeless_enclosures_fall_back_to_sampling() {
        let c1 = c1_poly(Var(0), 2, 1, 1);
        let f = |x: f64| x * x - 2.0;
        let (found, how) = search_losses(&c1, &[Var(1)], 1.0, 2.0, &f, true);
        assert_eq!(how, Method::Sampled);
        assert!(
            found
                .iter()
                .any(|l| (l.q[0] - std::f64::consts::SQRT_2).abs() < 1e-12),
            "{found:?}"
        );
    }

    #[test]
    fn no_loss_is_no_point() {
        // c1 = q^2 + 1 never vanishes: nothing on either path.
        let q = Var(0);
        let c1 = Poly::var(q).pow(2).add(&Poly::one());
        let f = |x: f64| x * x + 1.0;
        assert_eq!(search(&c1, &[q], -3.0, 3.0, &f), (vec![], Method::Exact));
        assert_eq!(
            search(&c1, &[Var(1)], -3.0, 3.0, &f),
            (vec![], Method::Interval)
        );
    }
}
