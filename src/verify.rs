//! Verification (method.md section 6): consumes the augmented plant A~(q), b~(q) (in f64 and
//! as interval enclosures), the box Q and a gain f, and produces a [`Certificate`]. It shares
//! no code path with `synth`: it never looks at A**, T or the eps steps.
//!
//! - a dense grid sweep of the closed-loop eigenvalues of A~(q) + b~(q) f ([`crate::numeric`]):
//!   worst spectral abscissa and minimum damping ratio, with the q of each (sampled);
//! - an interval proof that det(sI - A~(q) - b~(q) f) is Hurwitz on all of Q: on each box
//!   A~ and b~ are enclosed, the closed-loop characteristic coefficients are enclosed by
//!   Faddeev–LeVerrier and the determinant lemma in interval arithmetic, and the coefficient box is shown Hurwitz by
//!   Kharitonov's theorem with an exact rational Routh test of the four Kharitonov
//!   polynomials; boxes that fail are bisected (proven, or a counterexample, or undecided).
#![warn(missing_docs)]

pub mod from_derive;
pub mod pointwise;
pub mod sampled;
pub mod symbolic;

use crate::cas::Rational;
use crate::cas::interval::{Interval, IntervalBox};
use crate::numeric::math;
use crate::numfmt::estimate;
use num_traits::Zero;

/// The augmented plant of method.md section 2, as the verifier sees it.
pub trait ClosedLoopPlant {
    /// N = n + r.
    fn dim(&self) -> usize;
    /// (A~(q), b~(q)) at a point.
    fn eval(&self, q: &[f64]) -> (Vec<Vec<f64>>, Vec<f64>);
    /// Enclosures of A~ and b~ over a box; None when an entry cannot be enclosed (a domain
    /// error on the box).
    fn enclose(&self, q: &IntervalBox) -> Option<(Vec<Vec<Interval>>, Vec<Interval>)>;
    /// A~(q) and b~(q) exactly, when they are rational at the (exact, dyadic) point q.
    fn exact(
        &self,
        q: &[f64],
    ) -> Option<(Vec<Vec<crate::cas::Rational>>, Vec<crate::cas::Rational>)> {
        let _ = q;
        None
    }
}

/// Limits of the verification.
#[derive(Clone, Copy, Debug)]
pub struct Options {
    /// About how many grid points the eigenvalue sweep uses (vertices always included).
    pub grid_budget: usize,
    /// Largest bisection depth of the interval proof.
    pub max_depth: u32,
    /// Largest number of boxes the proof examines.
    pub max_boxes: usize,
}

impl Default for Options {
    fn default() -> Options {
        Options {
            grid_budget: 1025,
            max_depth: 48,
            max_boxes: 200_000,
        }
    }
}

/// The outcome of the interval proof.
#[derive(Clone, Debug, PartialEq)]
pub enum Proof {
    /// Every box of a subdivision of Q has a Hurwitz coefficient enclosure.
    Proven {
        /// How many boxes the subdivision has.
        boxes: usize,
    },
    /// The closed loop is not Hurwitz at `q`, proven by a Routh test on its exact (or
    /// interval-enclosed, `exact == false`) characteristic polynomial there; `abscissa` is
    /// its spectral abscissa (>= 0; proven to about 1e-7 relative when it could be).
    Counterexample {
        /// The point of Q.
        q: Vec<f64>,
        /// The spectral abscissa there.
        abscissa: f64,
        /// Whether the Routh test ran on the exact polynomial.
        exact: bool,
    },
    /// Not decided within the limits near `q`.
    Undecided {
        /// Where the proof stopped.
        q: Vec<f64>,
        /// Why.
        reason: String,
    },
}

/// The verification result.
#[derive(Clone, Debug)]
pub struct Certificate {
    /// True exactly when the interval proof succeeded.
    pub certified: bool,
    /// How the proof was (or was last) attempted.
    pub method: Method,
    /// What the proof found.
    pub proof: Proof,
    /// Largest real part of a closed-loop eigenvalue over the grid, and where. The grid is
    /// swept with f64 eigenvalues; the worst point's value is then checked by Routh tests
    /// on shifted exact (or enclosed) polynomials, and replaced when the f64 value is wrong.
    pub worst_spectral_abscissa: f64,
    /// Where, a point of Q.
    pub worst_at: Vec<f64>,
    /// Whether `worst_spectral_abscissa` was proven (to about 1e-7 relative) at `worst_at`;
    /// false leaves it an f64 estimate.
    pub worst_checked: bool,
    /// How many grid points the check found with a wrong f64 abscissa (of `checked`
    /// points checked). When some were wrong, the worst value reported is the worst
    /// proven one and the damping ratio is only an f64 estimate.
    pub sweep_misses: usize,
    /// How many grid points were checked that way.
    pub sweep_checked: usize,
    /// Smallest damping ratio -Re(l)/|l| over the grid, and where.
    pub min_damping_ratio: f64,
    /// Where, a point of Q.
    pub damping_at: Vec<f64>,
    /// The size of the grid swept.
    pub grid_points: usize,
    /// The uncertain parameters' names (the coordinates of the points above).
    pub param_names: Vec<String>,
    /// The gains verified.
    pub gains: Vec<f64>,
}

/// A tensor grid of the box with its vertices, about `budget` points, lexicographic.
/// A side that is one point (a parameter held at its nominal value) has one level.
pub(crate) fn grid(q: &IntervalBox, budget: usize) -> Vec<Vec<f64>> {
    let active = q.0.iter().filter(|s| s.lo != s.hi).count();
    let per = (math::powf(budget as f64, 1.0 / active.max(1) as f64).floor() as usize).max(2);
    let levels: Vec<usize> =
        q.0.iter()
            .map(|s| if s.lo == s.hi { 1 } else { per })
            .collect();
    let total: usize = levels.iter().product();
    (0..total)
        .map(|mut idx| {
            q.0.iter()
                .zip(&levels)
                .map(|(side, &per)| {
                    let i = idx % per;
                    idx /= per;
                    if per == 1 {
                        side.lo
                    } else if i == per - 1 {
                        side.hi
                    } else {
                        side.lo + (side.hi - side.lo) * (i as f64 / (per - 1) as f64)
                    }
                })
                .collect()
        })
        .collect()
}

fn closed_loop(a: &[Vec<f64>], b: &[f64], f: &[f64]) -> Vec<Vec<f64>> {
    a.iter()
        .zip(b)
        .map(|(row, bi)| row.iter().zip(f).map(|(aij, fj)| aij + bi * fj).collect())
        .collect()
}

/// Eigenvalues (re, im) of A~(q) + b~(q) f; NaN when they cannot be computed (an entry is
/// not finite), so that the sweep learns nothing from that point and the proof decides.
/// An estimate: every claim about a point is checked by [`pointwise`].
pub fn eigenvalues(plant: &dyn ClosedLoopPlant, f: &[f64], q: &[f64]) -> Vec<(f64, f64)> {
    let (a, b) = plant.eval(q);
    match crate::numeric::eigenvalues(&closed_loop(&a, &b, f)) {
        Some(e) => e.to_vec(),
        None => vec![(f64::NAN, f64::NAN); a.len()],
    }
}

fn abscissa(eigs: &[(f64, f64)]) -> f64 {
    eigs.iter().map(|e| e.0).fold(f64::NEG_INFINITY, f64::max)
}

fn damping(eigs: &[(f64, f64)]) -> f64 {
    eigs.iter()
        .map(|&(re, im)| {
            let m = math::hypot(re, im);
            if m == 0.0 { 0.0 } else { -re / m }
        })
        .fold(f64::INFINITY, f64::min)
}

/// Encloses the coefficients [1, a_1, ..., a_N] (highest power first) of det(sI - M) for an
/// interval matrix M by Faddeev–LeVerrier: M_1 = I, a_k = -tr(M M_k)/k,
/// M_(k+1) = M M_k + a_k I.
pub fn charpoly_interval(m: &[Vec<Interval>]) -> Vec<Interval> {
    let n = m.len();
    let mut mk: Vec<Vec<Interval>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    if i == j {
                        Interval::ONE
                    } else {
                        Interval::ZERO
                    }
                })
                .collect()
        })
        .collect();
    let mut coeffs = vec![Interval::ONE];
    for k in 1..=n {
        let prod: Vec<Vec<Interval>> = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| (0..n).fold(Interval::ZERO, |acc, l| acc + m[i][l] * mk[l][j]))
                    .collect()
            })
            .collect();
        let tr = (0..n).fold(Interval::ZERO, |acc, i| acc + prod[i][i]);
        let ck = -(tr / Interval::point(k as f64));
        coeffs.push(ck);
        mk = prod;
        for (i, row) in mk.iter_mut().enumerate() {
            row[i] = row[i] + ck;
        }
    }
    coeffs
}

/// Encloses the coefficients of det(sI - A~ - b~ f) (highest power first) by the matrix
/// determinant lemma det(sI - A~) - f adj(sI - A~) b~, with det(sI - A~) from
/// Faddeev–LeVerrier and adj(sI - A~) b~ = sum_k s^(N-1-k) v_k, v_0 = b~,
/// v_k = A~ v_(k-1) + a_k b~ (method.md section 3). The large gains enter only in the last,
/// linear step, which keeps rounding from swamping the enclosure.
pub fn closed_loop_charpoly_interval(
    a: &[Vec<Interval>],
    b: &[Interval],
    f: &[Interval],
) -> Vec<Interval> {
    let n = a.len();
    let open = charpoly_interval(a);
    let mut out = vec![Interval::ONE];
    let mut v = b.to_vec();
    for k in 0..n {
        if k > 0 {
            v = (0..n)
                .map(|i| (0..n).fold(open[k] * b[i], |acc, l| acc + a[i][l] * v[l]))
                .collect();
        }
        let fv = f
            .iter()
            .zip(&v)
            .fold(Interval::ZERO, |acc, (x, y)| acc + *x * *y);
        out.push(open[k + 1] - fv);
    }
    out
}

/// Exact Routh test of a real polynomial (highest power first, exact f64 coefficients):
/// true iff every entry of the first column of the Routh array is positive, i.e. the
/// polynomial is Hurwitz (a zero entry counts as failure).
pub fn routh_hurwitz_exact(coeffs: &[f64]) -> bool {
    let Some(c) = coeffs
        .iter()
        .map(|&x| Rational::from_f64(x))
        .collect::<Option<Vec<Rational>>>()
    else {
        return false;
    };
    if c.is_empty() || !c[0].is_positive() {
        return false;
    }
    let mut r0: Vec<Rational> = c.iter().step_by(2).cloned().collect();
    let mut r1: Vec<Rational> = c.iter().skip(1).step_by(2).cloned().collect();
    for _ in 1..c.len() {
        let Some(lead) = r1.first().cloned() else {
            return false;
        };
        if !lead.is_positive() {
            return false;
        }
        let next: Vec<Rational> = (0..r0.len().saturating_sub(1))
            .map(|i| {
                let a = r0.get(i + 1).cloned().unwrap_or_else(Rational::zero);
                let b = r1.get(i + 1).cloned().unwrap_or_else(Rational::zero);
                a - &r0[0] * b / &lead
            })
            .collect();
        r0 = r1;
        r1 = next;
        while r1.last().is_some_and(|x| x.is_zero()) && r1.len() > 1 {
            r1.pop();
        }
    }
    true
}

/// Kharitonov's theorem: every polynomial with coefficients in the boxes (highest power
/// first, leading interval positive) is Hurwitz iff the four Kharitonov polynomials are.
pub fn kharitonov_hurwitz(coeffs: &[Interval]) -> bool {
    kharitonov_polynomials(coeffs).is_some_and(|ps| ps.iter().all(|p| routh_hurwitz_exact(p)))
}

/// The four Kharitonov polynomials of interval coefficients (highest power first): per
/// power i of s (0 the constant), the lower or upper ends in the patterns lo lo hi hi,
/// hi hi lo lo, lo hi hi lo, hi lo lo hi, repeating with period 4. None when the theorem
/// does not apply: no coefficients, a leading interval not positive, or a NaN.
pub(crate) fn kharitonov_polynomials(coeffs: &[Interval]) -> Option<[Vec<f64>; 4]> {
    if coeffs.is_empty() || coeffs[0].lo <= 0.0 || coeffs.iter().any(|c| c.is_nan()) {
        return None;
    }
    const PATTERNS: [[bool; 4]; 4] = [
        [false, false, true, true],
        [true, true, false, false],
        [false, true, true, false],
        [true, false, false, true],
    ];
    let n = coeffs.len() - 1;
    Some(PATTERNS.map(|pat| {
        coeffs
            .iter()
            .enumerate()
            .map(|(k, c)| if pat[(n - k) % 4] { c.hi } else { c.lo })
            .collect()
    }))
}

/// Proves det(sI - A~(q) - b~(q) f) Hurwitz on the box `q` by subdivision, with
/// Kharitonov's theorem on the interval coefficient enclosure of each box.
pub fn prove_hurwitz(
    plant: &dyn ClosedLoopPlant,
    f: &[f64],
    q: &IntervalBox,
    opts: &Options,
) -> Proof {
    let f_iv: Vec<Interval> = f.iter().map(|&x| Interval::point(x)).collect();
    subdivide(
        plant,
        f,
        q,
        opts,
        "the coefficient enclosure stayed non-Hurwitz",
        &|b| {
            Some(plant.enclose(b).is_some_and(|(a, bt)| {
                kharitonov_hurwitz(&closed_loop_charpoly_interval(&a, &bt, &f_iv))
            }))
        },
    )
}

/// The branch and bound shared by both proofs: a box is done when `box_ok` proves it
/// (`Some(true)`); otherwise its centre is checked for a counterexample (an eigenvalue of
/// A~ + b~ f with positive real part) and it is bisected, up to the depth and box limits.
/// `box_ok` gives None when the proof's work budget is spent: the proof is then undecided.
pub(crate) fn subdivide(
    plant: &dyn ClosedLoopPlant,
    f: &[f64],
    q: &IntervalBox,
    opts: &Options,
    failure: &str,
    box_ok: &dyn Fn(&IntervalBox) -> Option<bool>,
) -> Proof {
    let mut stack = vec![(q.clone(), 0u32)];
    let mut boxes = 0usize;
    while let Some((b, depth)) = stack.pop() {
        boxes += 1;
        match box_ok(&b) {
            Some(true) => continue,
            Some(false) => {}
            None => {
                return Proof::Undecided {
                    q: b.midpoint(),
                    reason: format!(
                        "{failure}: the proof's work budget ran out after {boxes} boxes"
                    ),
                };
            }
        }
        let mid = b.midpoint();
        let sa = abscissa(&eigenvalues(plant, f, &mid));
        // The f64 eigenvalues only say where to look: a counterexample is claimed once a
        // Routh test on the closed-loop polynomial at that point confirms it.
        if sa >= 0.0
            && let Some(cx) = confirmed_counterexample(plant, f, &mid, sa)
        {
            return cx;
        }
        if depth >= opts.max_depth || boxes >= opts.max_boxes || b.max_width() == 0.0 {
            return Proof::Undecided {
                q: mid,
                reason: format!(
                    "{failure} after {depth} bisections ({boxes} boxes); f64 estimate of the \
                     spectral abscissa there {sa:.3e}"
                ),
            };
        }
        let (l, r) = b.bisect_widest();
        stack.push((r, depth + 1));
        stack.push((l, depth + 1));
    }
    Proof::Proven { boxes }
}

/// `Proof::Counterexample` at `q` when a Routh test proves the closed loop not Hurwitz
/// there (the f64 `estimate` of its abscissa only seeds the bisection).
fn confirmed_counterexample(
    plant: &dyn ClosedLoopPlant,
    f: &[f64],
    q: &[f64],
    estimate: f64,
) -> Option<Proof> {
    let check = pointwise::check_point(plant, f, q, estimate);
    (check.verdict == pointwise::Verdict::NotHurwitz).then(|| Proof::Counterexample {
        q: q.to_vec(),
        abscissa: check.abscissa.map_or(estimate, |a| a.value).max(0.0),
        exact: check.exact,
    })
}

/// `1 point`, `2 points`; `1 box`, `2 boxes`.
pub(crate) fn plural(count: usize, noun: &str) -> String {
    if count == 1 {
        format!("1 {noun}")
    } else if noun.ends_with('x') || noun.ends_with('s') {
        format!("{count} {noun}es")
    } else {
        format!("{count} {noun}s")
    }
}

/// Verifies the gain f on Q: the eigenvalue sweep and the interval proof (Kharitonov).
pub fn verify(
    plant: &dyn ClosedLoopPlant,
    f: &[f64],
    q: &IntervalBox,
    param_names: &[String],
    opts: &Options,
) -> Certificate {
    let mut cert = sweep(plant, f, q, param_names, opts);
    if !matches!(cert.proof, Proof::Counterexample { .. }) {
        cert.proof = prove_hurwitz(plant, f, q, opts);
        cert.certified = matches!(cert.proof, Proof::Proven { .. });
    }
    cert
}

/// The eigenvalue sweep alone, with its worst point checked ([`check_worst`]); the proof
/// field is a counterexample when a Routh test confirmed one, else `Undecided` (not yet
/// proven).
fn sweep(
    plant: &dyn ClosedLoopPlant,
    f: &[f64],
    q: &IntervalBox,
    param_names: &[String],
    opts: &Options,
) -> Certificate {
    let pts = grid(q, opts.grid_budget);
    let mut least = (f64::INFINITY, Vec::new());
    let mut estimates = Vec::with_capacity(pts.len());
    for p in &pts {
        let e = eigenvalues(plant, f, p);
        estimates.push(abscissa(&e));
        let z = damping(&e);
        if z < least.0 || least.1.is_empty() {
            least = (z, p.clone());
        }
    }
    let worst = check_worst(plant, f, &pts, &estimates);
    let proof = match worst.counterexample {
        Some(cx) => cx,
        None => Proof::Undecided {
            q: pts.get(worst.index).cloned().unwrap_or_default(),
            reason: "no proof attempted".into(),
        },
    };
    Certificate {
        certified: false,
        method: Method::Kharitonov,
        proof,
        worst_spectral_abscissa: worst.value,
        worst_at: pts.get(worst.index).cloned().unwrap_or_default(),
        worst_checked: worst.checked,
        sweep_misses: worst.misses,
        sweep_checked: worst.checks,
        min_damping_ratio: least.0,
        damping_at: least.1,
        grid_points: pts.len(),
        param_names: param_names.to_vec(),
        gains: f.to_vec(),
    }
}

/// How many grid points [`check_worst`] checks at most while the f64 ranking holds, and
/// how many spread-out points it checks once an f64 estimate proved wrong.
const WORST_CHECKS: usize = 16;
const SPREAD_CHECKS: usize = 32;

/// The worst grid point after checking.
struct Worst {
    index: usize,
    value: f64,
    checked: bool,
    counterexample: Option<Proof>,
    /// Points checked, and how many of them had a wrong f64 estimate.
    checks: usize,
    misses: usize,
}

/// Checks the f64 estimates from the top: the point with the largest estimate gets its
/// abscissa proven (an estimate that is right is kept bit for bit); this repeats until the
/// largest value is a proven one, an unprovable point is met, or [`WORST_CHECKS`] points
/// were checked. Once an estimate proved wrong, the f64 ranking is not trusted: the
/// corners of the grid and points spread evenly over it are checked too
/// ([`SPREAD_CHECKS`]) and the worst point is the worst proven one. A point proven not
/// Hurwitz is a counterexample.
fn check_worst(
    plant: &dyn ClosedLoopPlant,
    f: &[f64],
    pts: &[Vec<f64>],
    estimates: &[f64],
) -> Worst {
    // (value, checked) per point; NaN estimates sort first (they must be looked at).
    let mut values: Vec<(f64, bool)> = estimates.iter().map(|&e| (e, false)).collect();
    let key = |v: f64| if v.is_nan() { f64::INFINITY } else { v };
    let top = |values: &[(f64, bool)]| {
        (0..values.len()).fold(None, |best: Option<usize>, i| match best {
            Some(b) if key(values[b].0) >= key(values[i].0) => Some(b),
            _ => Some(i),
        })
    };
    let mut counterexample: Option<(f64, Proof)> = None;
    let (mut checks, mut misses) = (0, 0);
    let mut check = |i: usize, values: &mut [(f64, bool)]| -> bool {
        let c = pointwise::check_point(plant, f, &pts[i], values[i].0);
        let Some(a) = c.abscissa else {
            return false;
        };
        checks += 1;
        misses += usize::from(a.value.to_bits() != values[i].0.to_bits());
        values[i] = (a.value, true);
        if c.verdict == pointwise::Verdict::NotHurwitz
            && counterexample.as_ref().is_none_or(|(v, _)| a.value > *v)
        {
            counterexample = Some((
                a.value,
                Proof::Counterexample {
                    q: pts[i].clone(),
                    abscissa: a.value.max(0.0),
                    exact: c.exact,
                },
            ));
        }
        true
    };
    for _ in 0..WORST_CHECKS {
        let Some(i) = top(&values) else { break };
        if values[i].1 || !check(i, &mut values) {
            break;
        }
    }
    let any_miss = values
        .iter()
        .zip(estimates)
        .any(|(v, e)| v.1 && v.0.to_bits() != e.to_bits());
    if any_miss {
        for i in spread(pts, SPREAD_CHECKS) {
            if !values[i].1 {
                check(i, &mut values);
            }
        }
        for v in values.iter_mut().filter(|v| !v.1) {
            v.0 = f64::NEG_INFINITY;
        }
    }
    let index = top(&values).unwrap_or(0);
    let (value, checked) = values.get(index).copied().unwrap_or((f64::NAN, false));
    Worst {
        index,
        value,
        checked,
        counterexample: counterexample.map(|c| c.1),
        checks,
        misses,
    }
}

/// Up to `budget` grid indices spread over the grid: its corners (every coordinate at an
/// end of its side) first, then evenly strided points.
fn spread(pts: &[Vec<f64>], budget: usize) -> Vec<usize> {
    let Some(first) = pts.first() else {
        return Vec::new();
    };
    let d = first.len();
    let (lo, hi): (Vec<f64>, Vec<f64>) = (0..d)
        .map(|k| {
            pts.iter()
                .map(|p| p[k])
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                    (a.min(x), b.max(x))
                })
        })
        .unzip();
    let mut out: Vec<usize> = (0..pts.len())
        .filter(|&i| (0..d).all(|k| pts[i][k] == lo[k] || pts[i][k] == hi[k]))
        .take(budget)
        .collect();
    let rest = budget.saturating_sub(out.len()).max(1);
    let stride = (pts.len() / rest).max(1);
    for i in (0..pts.len()).step_by(stride) {
        if out.len() >= budget {
            break;
        }
        if !out.contains(&i) {
            out.push(i);
        }
    }
    out
}

fn at(names: &[String], q: &[f64]) -> String {
    names
        .iter()
        .zip(q)
        .map(|(n, v)| format!("{n} = {}", estimate(*v)))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The human report section of the verification.
pub fn report(c: &Certificate) -> String {
    let mut out = String::new();
    out.push_str(&match &c.proof {
        Proof::Proven { boxes } => format!(
            "certified: det(sI - A~(q) - b~(q) f) is Hurwitz for every q in Q \
             (interval proof, {} on {})\n",
            match c.method {
                Method::Symbolic => "symbolic Lienard-Chipart conditions",
                Method::Kharitonov => "Kharitonov",
            },
            plural(*boxes, "box")
        ),
        Proof::Counterexample { q, abscissa, exact } => format!(
            "NOT certified: counterexample at {}: the closed loop is not Hurwitz there \
             ({} Routh test; closed-loop eigenvalue with real part {})\n",
            at(&c.param_names, q),
            if *exact { "exact" } else { "interval" },
            estimate(*abscissa)
        ),
        Proof::Undecided { q, reason } => format!(
            "NOT certified: undecided within the proof's budget near {}: {reason}\n",
            at(&c.param_names, q)
        ),
    });
    let (points, worst, damping) = if c.sweep_misses > 0 {
        (
            format!(
                "{} points; its f64 eigenvalues were wrong at {} of the {} points checked",
                c.grid_points, c.sweep_misses, c.sweep_checked
            ),
            "worst proven spectral abscissa",
            " (f64 estimate)",
        )
    } else if c.worst_checked {
        (
            plural(c.grid_points, "point"),
            "worst spectral abscissa",
            "",
        )
    } else {
        (
            plural(c.grid_points, "point"),
            "worst spectral abscissa (f64 estimate, unconfirmed)",
            "",
        )
    };
    out.push_str(&format!(
        "eigenvalue sweep ({points}): {worst} {} at {}; min damping ratio{damping} {} at {}\n",
        estimate(c.worst_spectral_abscissa),
        at(&c.param_names, &c.worst_at),
        estimate(c.min_damping_ratio),
        at(&c.param_names, &c.damping_at)
    ));
    out
}

/// The "verification" object of `--emit json` (issue 4 item 6).
pub fn to_json(c: &Certificate) -> serde_json::Value {
    crate::view::to_value(&view(c))
}

/// The certificate as the view of its JSON section ([`to_json`]).
pub fn view(c: &Certificate) -> crate::view::Verification {
    use crate::view::{self, VerificationProof as P};
    let at = |q: &[f64]| view::point(&c.param_names, q);
    view::Verification {
        certified: c.certified,
        worst_spectral_abscissa: c.worst_spectral_abscissa,
        worst_at: at(&c.worst_at),
        min_damping_ratio: c.min_damping_ratio,
        damping_at: at(&c.damping_at),
        grid_points: c.grid_points,
        proof: match &c.proof {
            Proof::Proven { boxes } => P::Proven {
                method: match c.method {
                    Method::Symbolic => "lienard-chipart-symbolic",
                    Method::Kharitonov => "kharitonov",
                },
                boxes: *boxes,
            },
            Proof::Counterexample { q, abscissa, exact } => P::Counterexample {
                at: at(q),
                abscissa: *abscissa,
                confirmed_by: if *exact {
                    "exact Routh test"
                } else {
                    "interval Routh test"
                },
            },
            Proof::Undecided { q, reason } => P::Undecided {
                at: at(q),
                reason: reason.clone(),
            },
        },
    }
}

/// A diagnostic for a design that is not certified (E0408), or None when it is.
pub fn to_diagnostic(c: &Certificate, span: crate::diag::Span) -> Option<crate::diag::Diagnostic> {
    if c.certified {
        return None;
    }
    let msg = report(c);
    let first = msg.lines().next().unwrap_or("not certified").to_string();
    Some(
        crate::diag::Diagnostic::error("E0408", first)
            .with_primary(span, "this design")
            .with_note(msg.lines().nth(1).unwrap_or("").to_string()),
    )
}

/// How the interval proof was done.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Symbolic Lienard–Chipart conditions of the closed-loop polynomial, bounded below
    /// by interval arithmetic (mean-value form) with subdivision.
    Symbolic,
    /// Interval Faddeev–LeVerrier and Kharitonov's theorem with subdivision.
    Kharitonov,
}

/// The boxes the Kharitonov proof may examine after an undecided symbolic one, for a
/// closed loop of order N: each box costs four exact rational Routh tests, whose work grows
/// about as N^3, so at most [`KHARITONOV_FALLBACK_BOXES`] and 2e6 / N^3 (5,830 at N = 7,
/// 910 at N = 13): some seconds.
pub fn kharitonov_fallback_boxes(big_n: usize) -> usize {
    let cube = (big_n.max(1) as u64).saturating_pow(3);
    usize::try_from(2_000_000 / cube)
        .unwrap_or(usize::MAX)
        .clamp(1, KHARITONOV_FALLBACK_BOXES)
}

/// The most boxes of the Kharitonov proof after an undecided symbolic one.
pub const KHARITONOV_FALLBACK_BOXES: usize = 20_000;

/// The verification stage of the pipeline: certifies gains f for a derivation's A~, b~ on
/// its box Q (outward rounded), with the default limits. The symbolic proof runs first; the
/// Kharitonov proof is tried when it is undecided.
pub fn certify(d: &crate::derive::Derivation, gains: &[f64]) -> Certificate {
    let plant = from_derive::DerivedPlant { derivation: d };
    let names: Vec<String> = d.uncertain.iter().map(|p| p.name.clone()).collect();
    let opts = Options::default();
    let q = d.q_box();
    let mut cert = sweep(&plant, gains, &q, &names, &opts);
    if matches!(cert.proof, Proof::Counterexample { .. }) {
        clamp_points(d, &mut cert);
        return cert;
    }
    let mut proof = symbolic::prove(d, gains, &q, &opts);
    cert.method = Method::Symbolic;
    if matches!(proof, Proof::Undecided { .. }) {
        let fallback = Options {
            max_boxes: kharitonov_fallback_boxes(d.big_n()).min(opts.max_boxes),
            ..opts
        };
        let k = prove_hurwitz(&plant, gains, &q, &fallback);
        if !matches!(k, Proof::Undecided { .. }) {
            proof = k;
            cert.method = Method::Kharitonov;
        }
    }
    cert.certified = matches!(proof, Proof::Proven { .. });
    cert.proof = proof;
    clamp_points(d, &mut cert);
    cert
}

/// Every point a certificate reports, clamped into Q ([`crate::derive::Derivation::clamp_into_q`]).
fn clamp_points(d: &crate::derive::Derivation, c: &mut Certificate) {
    d.clamp_into_q(&mut c.worst_at);
    d.clamp_into_q(&mut c.damping_at);
    match &mut c.proof {
        Proof::Counterexample { q, .. } | Proof::Undecided { q, .. } => d.clamp_into_q(q),
        Proof::Proven { .. } => {}
    }
}

#[cfg(test)]
mod tests;
