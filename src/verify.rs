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

pub mod from_derive;
pub mod sampled;
pub mod symbolic;

use crate::cas::interval::{Interval, IntervalBox};
use num_rational::BigRational;
use num_traits::{Signed, Zero};

/// The augmented plant of method.md section 2, as the verifier sees it.
pub trait ClosedLoopPlant {
    /// N = n + r.
    fn dim(&self) -> usize;
    /// (A~(q), b~(q)) at a point.
    fn eval(&self, q: &[f64]) -> (Vec<Vec<f64>>, Vec<f64>);
    /// Enclosures of A~ and b~ over a box; None when an entry cannot be enclosed (a domain
    /// error on the box).
    fn enclose(&self, q: &IntervalBox) -> Option<(Vec<Vec<Interval>>, Vec<Interval>)>;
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
    Proven { boxes: usize },
    /// The closed loop has an eigenvalue with positive real part `abscissa` at `q`.
    Counterexample { q: Vec<f64>, abscissa: f64 },
    /// Not decided within the limits near `q`.
    Undecided { q: Vec<f64>, reason: String },
}

/// The verification result.
#[derive(Clone, Debug)]
pub struct Certificate {
    /// True exactly when the interval proof succeeded.
    pub certified: bool,
    /// How the proof was (or was last) attempted.
    pub method: Method,
    pub proof: Proof,
    /// Largest real part of a closed-loop eigenvalue over the grid, and where.
    pub worst_spectral_abscissa: f64,
    pub worst_at: Vec<f64>,
    /// Smallest damping ratio -Re(l)/|l| over the grid, and where.
    pub min_damping_ratio: f64,
    pub damping_at: Vec<f64>,
    pub grid_points: usize,
    pub param_names: Vec<String>,
    pub gains: Vec<f64>,
}

/// A tensor grid of the box with its vertices, about `budget` points, lexicographic.
pub(crate) fn grid(q: &IntervalBox, budget: usize) -> Vec<Vec<f64>> {
    let d = q.dim();
    let per = ((budget as f64).powf(1.0 / d.max(1) as f64).floor() as usize).max(2);
    let total = per.pow(d as u32);
    (0..total)
        .map(|mut idx| {
            q.0.iter()
                .map(|side| {
                    let i = idx % per;
                    idx /= per;
                    if i == per - 1 {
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
            let m = re.hypot(im);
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
        .map(|&x| BigRational::from_float(x))
        .collect::<Option<Vec<BigRational>>>()
    else {
        return false;
    };
    if c.is_empty() || !c[0].is_positive() {
        return false;
    }
    let mut r0: Vec<BigRational> = c.iter().step_by(2).cloned().collect();
    let mut r1: Vec<BigRational> = c.iter().skip(1).step_by(2).cloned().collect();
    for _ in 1..c.len() {
        let Some(lead) = r1.first().cloned() else {
            return false;
        };
        if !lead.is_positive() {
            return false;
        }
        let next: Vec<BigRational> = (0..r0.len().saturating_sub(1))
            .map(|i| {
                let a = r0.get(i + 1).cloned().unwrap_or_else(BigRational::zero);
                let b = r1.get(i + 1).cloned().unwrap_or_else(BigRational::zero);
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
    if coeffs.is_empty() || coeffs[0].lo <= 0.0 || coeffs.iter().any(|c| c.is_nan()) {
        return false;
    }
    let n = coeffs.len() - 1;
    // Patterns over the power i of s (i = 0 the constant): lo/hi in cycles of 4.
    const PATTERNS: [[bool; 4]; 4] = [
        [false, false, true, true],
        [true, true, false, false],
        [false, true, true, false],
        [true, false, false, true],
    ];
    PATTERNS.iter().all(|pat| {
        let p: Vec<f64> = (0..=n)
            .map(|k| {
                let power = n - k;
                let c = coeffs[k];
                if pat[power % 4] { c.hi } else { c.lo }
            })
            .collect();
        routh_hurwitz_exact(&p)
    })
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
            plant.enclose(b).is_some_and(|(a, bt)| {
                kharitonov_hurwitz(&closed_loop_charpoly_interval(&a, &bt, &f_iv))
            })
        },
    )
}

/// The branch and bound shared by both proofs: a box is done when `box_ok` proves it;
/// otherwise its centre is checked for a counterexample (an eigenvalue of A~ + b~ f with
/// positive real part) and it is bisected, up to the depth and box limits.
pub(crate) fn subdivide(
    plant: &dyn ClosedLoopPlant,
    f: &[f64],
    q: &IntervalBox,
    opts: &Options,
    failure: &str,
    box_ok: &dyn Fn(&IntervalBox) -> bool,
) -> Proof {
    let mut stack = vec![(q.clone(), 0u32)];
    let mut boxes = 0usize;
    while let Some((b, depth)) = stack.pop() {
        boxes += 1;
        if box_ok(&b) {
            continue;
        }
        let mid = b.midpoint();
        let sa = abscissa(&eigenvalues(plant, f, &mid));
        if sa > 0.0 {
            return Proof::Counterexample {
                q: mid,
                abscissa: sa,
            };
        }
        if depth >= opts.max_depth || boxes >= opts.max_boxes || b.max_width() == 0.0 {
            return Proof::Undecided {
                q: mid,
                reason: format!(
                    "{failure} after {depth} bisections ({boxes} boxes); worst eigenvalue \
                     real part there {sa:.3e}"
                ),
            };
        }
        let (l, r) = b.bisect_widest();
        stack.push((r, depth + 1));
        stack.push((l, depth + 1));
    }
    Proof::Proven { boxes }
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

/// The eigenvalue sweep alone; the proof field is a counterexample when the sweep found
/// one, else `Undecided` (not yet proven).
fn sweep(
    plant: &dyn ClosedLoopPlant,
    f: &[f64],
    q: &IntervalBox,
    param_names: &[String],
    opts: &Options,
) -> Certificate {
    let pts = grid(q, opts.grid_budget);
    let mut worst = (f64::NEG_INFINITY, Vec::new());
    let mut least = (f64::INFINITY, Vec::new());
    for p in &pts {
        let e = eigenvalues(plant, f, p);
        let sa = abscissa(&e);
        if sa > worst.0 || worst.1.is_empty() {
            worst = (sa, p.clone());
        }
        let z = damping(&e);
        if z < least.0 || least.1.is_empty() {
            least = (z, p.clone());
        }
    }
    let proof = if worst.0 >= 0.0 {
        Proof::Counterexample {
            q: worst.1.clone(),
            abscissa: worst.0,
        }
    } else {
        Proof::Undecided {
            q: worst.1.clone(),
            reason: "no proof attempted".into(),
        }
    };
    Certificate {
        certified: false,
        method: Method::Kharitonov,
        proof,
        worst_spectral_abscissa: worst.0,
        worst_at: worst.1,
        min_damping_ratio: least.0,
        damping_at: least.1,
        grid_points: pts.len(),
        param_names: param_names.to_vec(),
        gains: f.to_vec(),
    }
}

fn sig(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let mag = x.abs().log10().floor() as i32;
    if !(-4..=6).contains(&mag) {
        return format!("{x:.3e}");
    }
    let s = format!("{:.*}", (5 - mag).max(0) as usize, x);
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

fn at(names: &[String], q: &[f64]) -> String {
    names
        .iter()
        .zip(q)
        .map(|(n, v)| format!("{n} = {}", sig(*v)))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The human report section of the verification.
pub fn report(c: &Certificate) -> String {
    let mut out = String::new();
    out.push_str(&match &c.proof {
        Proof::Proven { boxes } => format!(
            "certified: det(sI - A~(q) - b~(q) f) is Hurwitz for every q in Q \
             (interval proof, {} on {boxes} boxes)\n",
            match c.method {
                Method::Symbolic => "symbolic Lienard-Chipart conditions",
                Method::Kharitonov => "Kharitonov",
            }
        ),
        Proof::Counterexample { q, abscissa } => format!(
            "NOT certified: counterexample at {} (closed-loop eigenvalue with real part {})\n",
            at(&c.param_names, q),
            sig(*abscissa)
        ),
        Proof::Undecided { q, reason } => format!(
            "NOT certified: the interval proof is undecided near {}: {reason}\n",
            at(&c.param_names, q)
        ),
    });
    out.push_str(&format!(
        "eigenvalue sweep ({} points): worst spectral abscissa {} at {}; min damping ratio {} at {}\n",
        c.grid_points,
        sig(c.worst_spectral_abscissa),
        at(&c.param_names, &c.worst_at),
        sig(c.min_damping_ratio),
        at(&c.param_names, &c.damping_at)
    ));
    out
}

fn num(x: f64) -> serde_json::Value {
    serde_json::Number::from_f64(x).map_or(serde_json::Value::Null, serde_json::Value::Number)
}

fn point_json(names: &[String], q: &[f64]) -> serde_json::Value {
    serde_json::Value::Object(
        names
            .iter()
            .zip(q)
            .map(|(n, v)| (n.clone(), num(*v)))
            .collect(),
    )
}

/// The "verification" object of `--emit json` (issue 4 item 6).
pub fn to_json(c: &Certificate) -> serde_json::Value {
    let proof = match &c.proof {
        Proof::Proven { boxes } => serde_json::json!({
            "result": "proven",
            "method": match c.method {
                Method::Symbolic => "lienard-chipart-symbolic",
                Method::Kharitonov => "kharitonov",
            },
            "boxes": boxes
        }),
        Proof::Counterexample { q, abscissa } => serde_json::json!({
            "result": "counterexample", "at": point_json(&c.param_names, q), "abscissa": num(*abscissa)
        }),
        Proof::Undecided { q, reason } => serde_json::json!({
            "result": "undecided", "at": point_json(&c.param_names, q), "reason": reason
        }),
    };
    serde_json::json!({
        "certified": c.certified,
        "worst_spectral_abscissa": num(c.worst_spectral_abscissa),
        "worst_at": point_json(&c.param_names, &c.worst_at),
        "min_damping_ratio": num(c.min_damping_ratio),
        "damping_at": point_json(&c.param_names, &c.damping_at),
        "grid_points": c.grid_points,
        "proof": proof,
    })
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
        let k = prove_hurwitz(&plant, gains, &q, &opts);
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
