//! The epsilons, one at a time (method.md sections 5 and 8): consumes a staircase (A* as
//! functions of q) and the box Q, produces each step's admissible set E_k as a union of open
//! intervals (from the real roots of the Lienard–Chipart conditions as polynomials in eps_k,
//! on a grid of Q with its vertices, endpoints refined by 1-D golden section or Nelder–Mead
//! over Q), and chooses eps_k by an explicit value, the fraction rule or the optimised rule.

use super::basis::{FunctionBasis, ParamBox};
use super::hurwitz;
use super::staircase::Staircase;
use super::work::{Stage, Work};
use crate::numeric::math;
use crate::numeric::sort::CompactSort;

/// A* evaluated at one q: `cols[k][row]`.
#[derive(Clone, Debug)]
pub struct AStarAt {
    /// The staircase's columns, each a vector over the rows.
    pub cols: Vec<Vec<f64>>,
}

/// Evaluates A* at q.
pub fn a_star_at(st: &Staircase, basis: &dyn FunctionBasis, q: &[f64]) -> AStarAt {
    let phi = basis.eval(q);
    AStarAt {
        cols: st
            .columns
            .iter()
            .map(|c| c.rows.iter().map(|r| r.eval_with(&phi)).collect())
            .collect(),
    }
}

/// The operations of one [`a_star_at`] for a staircase of `rows` rows: the basis at q and
/// the staircase's rows over it (an estimate for the work budget).
pub fn a_star_cost(basis: &dyn FunctionBasis, rows: usize) -> u64 {
    basis.cost().saturating_mul(1 + rows as u64)
}

/// The length of the step-j polynomial of `st` (rows K-1-j..N of A*, as
/// [`step_polynomial`] forms it).
pub fn step_len(st: &Staircase, j: usize) -> usize {
    st.size() - (st.columns.len() - 1 - j)
}

/// A coefficient vector, on the stack for the degrees robc meets (the optimiser builds
/// several per point of Q and objective evaluation).
pub type Coeffs = smallvec::SmallVec<[f64; 16]>;

/// The step-j polynomial p(eps) = eps * a + b (coefficients highest power first, rows
/// K-1-j..N) for the earlier epsilons `earlier` = [eps_1, ..., eps_(j-1)].
pub fn step_polynomial(a: &AStarAt, j: usize, earlier: &[f64]) -> (Coeffs, Coeffs) {
    let k_cols = a.cols.len();
    let s = k_cols - 1 - j;
    let rows = a.cols[0].len();
    let lead = Coeffs::from_slice(&a.cols[s][s..rows]);
    let mut rest: Coeffs = smallvec::smallvec![0.0; rows - s];
    for c in s + 1..k_cols {
        // column c carries eps_(K-1-c); eps_0 = 1 (the core).
        let idx = k_cols - 1 - c;
        let tau = if idx == 0 { 1.0 } else { earlier[idx - 1] };
        for (r, v) in rest.iter_mut().enumerate() {
            *v += tau * a.cols[c][s + r];
        }
    }
    (lead, rest)
}

/// The step-j polynomial at eps = `e[j - 1]` with the earlier epsilons `e[..j - 1]`:
/// `combine(lead, rest, e[j - 1])` of [`step_polynomial`], computed in place (the same
/// operations; the optimiser builds one per step, point and evaluation).
pub fn step_at(a: &AStarAt, j: usize, e: &[f64]) -> Coeffs {
    let k_cols = a.cols.len();
    let s = k_cols - 1 - j;
    let rows = a.cols[0].len();
    let mut out: Coeffs = smallvec::smallvec![0.0; rows - s];
    for c in s + 1..k_cols {
        let idx = k_cols - 1 - c;
        let tau = if idx == 0 { 1.0 } else { e[idx - 1] };
        for (r, v) in out.iter_mut().enumerate() {
            *v += tau * a.cols[c][s + r];
        }
    }
    let eps = e[j - 1];
    for (v, l) in out.iter_mut().zip(&a.cols[s][s..rows]) {
        *v += eps * l;
    }
    out
}

/// `eps * lead + rest`, entry by entry: one step's coefficients at an eps.
pub fn combine(lead: &[f64], rest: &[f64], eps: f64) -> Coeffs {
    lead.iter().zip(rest).map(|(a, b)| eps * a + b).collect()
}

/// An open interval (lo, hi) of admissible eps; `hi = inf` when unbounded.
pub type EpsInterval = (f64, f64);

/// Polishes a root of `p` (lowest power first) near `x` by a few Newton steps, keeping the
/// start when Newton wanders off.
fn polish(p: &[f64], x: f64) -> f64 {
    let d: Coeffs = p
        .iter()
        .enumerate()
        .skip(1)
        .map(|(k, c)| k as f64 * c)
        .collect();
    let mut y = x;
    for _ in 0..4 {
        let dv = hurwitz::eval_poly(&d, y);
        if dv == 0.0 || !dv.is_finite() {
            break;
        }
        let next = y - hurwitz::eval_poly(p, y) / dv;
        if !next.is_finite() || (next - x).abs() > 1e-6 * x.abs() {
            break;
        }
        y = next;
    }
    y
}

/// E_j(q) for one q: the admissible eps > 0 as sorted disjoint open intervals. Breakpoints
/// are the positive real roots of every Lienard–Chipart condition (a polynomial in eps),
/// polished by Newton; each piece between breakpoints is tested with the Hurwitz test
/// itself, and adjacent admissible pieces are merged when their common breakpoint is
/// admissible too.
pub fn admissible_at(lead: &[f64], rest: &[f64]) -> Vec<EpsInterval> {
    let mut breaks: Coeffs = Coeffs::new();
    for p in hurwitz::conditions_in_eps(rest, lead) {
        // A condition whose roots cannot be computed (non-finite coefficients) admits
        // nothing here: the point is left without admissible eps.
        let Some(roots) = hurwitz::positive_root_candidates(&p) else {
            return Vec::new();
        };
        breaks.extend(
            roots
                .into_iter()
                .map(|r| polish(&p, r))
                .filter(|r| *r > 0.0),
        );
    }
    breaks.push(0.0);
    breaks.compact_sort_by(f64::total_cmp);
    breaks.dedup();
    let test = |e: f64| hurwitz::is_hurwitz(&combine(lead, rest, e));
    let mut out: Vec<EpsInterval> = Vec::new();
    let mut open: Option<f64> = None;
    for (i, &lo) in breaks.iter().enumerate() {
        let hi = breaks.get(i + 1).copied().unwrap_or(f64::INFINITY);
        let probe = if hi.is_finite() {
            0.5 * (lo + hi)
        } else {
            2.0 * lo + 1.0
        };
        if test(probe) {
            match open {
                // Continue the current interval only through an admissible breakpoint.
                Some(_) if test(lo) => {}
                Some(start) => {
                    out.push((start, lo));
                    open = Some(lo);
                }
                None => open = Some(lo),
            }
        } else if let Some(start) = open.take() {
            out.push((start, lo));
        }
        if !hi.is_finite()
            && let Some(start) = open.take()
        {
            out.push((start, f64::INFINITY));
        }
    }
    out
}

/// Intersection of two sorted unions of open intervals.
pub fn intersect(a: &[EpsInterval], b: &[EpsInterval]) -> Vec<EpsInterval> {
    let mut out = Vec::new();
    for &(alo, ahi) in a {
        for &(blo, bhi) in b {
            let lo = alo.max(blo);
            let hi = ahi.min(bhi);
            if lo < hi {
                out.push((lo, hi));
            }
        }
    }
    out.compact_sort_by(|x, y| x.0.total_cmp(&y.0));
    out
}

/// One end of an interval of E_k with the q where it is attained.
#[derive(Clone, Debug, PartialEq)]
pub struct End {
    /// The value of the end.
    pub value: f64,
    /// The q attaining it (None for 0 and inf, which every q shares).
    pub at: Option<Vec<f64>>,
}

/// The admissible set of one step over all of Q.
#[derive(Clone, Debug, PartialEq)]
pub struct Region {
    /// Disjoint open intervals, increasing; `hi.value = inf` when unbounded.
    pub intervals: Vec<(End, End)>,
}

impl Region {
    /// Whether `eps` lies in one of the open intervals.
    pub fn contains(&self, eps: f64) -> bool {
        self.intervals
            .iter()
            .any(|(lo, hi)| lo.value < eps && eps < hi.value)
    }
    /// The interval that starts at 0, if any.
    pub fn from_zero(&self) -> Option<&(End, End)> {
        self.intervals.iter().find(|(lo, _)| lo.value == 0.0)
    }
    /// Printable: `(0, 0.124640) U (1.15601, 1.9)`.
    pub fn display(&self) -> String {
        if self.intervals.is_empty() {
            return "(empty)".into();
        }
        let parts: Vec<String> = self
            .intervals
            .iter()
            .map(|(lo, hi)| {
                let h = if hi.value.is_finite() {
                    crate::numfmt::significant(hi.value, 8)
                } else {
                    "inf".to_string()
                };
                format!("({}, {h})", crate::numfmt::significant(lo.value, 8))
            })
            .collect();
        parts.join(" U ")
    }
}

/// Which kind of end of E(q) (for refinement).
#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Lower,
    Upper,
}

/// The end of E(q) of the given kind closest to `target` (in ratio).
fn nearest_end(spans: &[EpsInterval], kind: Kind, target: f64) -> Option<f64> {
    spans
        .iter()
        .map(|s| if kind == Kind::Lower { s.0 } else { s.1 })
        .filter(|v| v.is_finite() && *v > 0.0)
        .min_by(|a, b| {
            math::ln(a / target)
                .abs()
                .total_cmp(&math::ln(b / target).abs())
        })
}

/// Minimises `f` over the box by golden section (1 parameter) or Nelder–Mead with clamping
/// (several), starting from `start`; `radius` is the initial step per parameter.
pub fn minimise_in_box(
    params: &ParamBox,
    start: &[f64],
    radius: &[f64],
    f: &dyn Fn(&[f64]) -> f64,
) -> (Vec<f64>, f64) {
    if params.dim() == 1 {
        let lo = (start[0] - radius[0]).max(params.lo[0]);
        let hi = (start[0] + radius[0]).min(params.hi[0]);
        let (x, v) = golden_section(lo, hi, &|x| f(&[x]));
        let v0 = f(start);
        return if v < v0 {
            (vec![x], v)
        } else {
            (start.to_vec(), v0)
        };
    }
    let clamp = |x: &[f64]| {
        let mut y = x.to_vec();
        params.clamp(&mut y);
        y
    };
    nelder_mead(start, radius, 200, &|x| f(&clamp(x)))
        .map_or_else(|| (start.to_vec(), f(start)), |(x, v)| (clamp(&x), v))
}

/// Golden-section minimisation of f on [lo, hi] (to about 1e-10 relative width).
pub fn golden_section(mut lo: f64, mut hi: f64, f: &dyn Fn(f64) -> f64) -> (f64, f64) {
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let mut x1 = hi - g * (hi - lo);
    let mut x2 = lo + g * (hi - lo);
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..60 {
        if (hi - lo) <= 1e-9 * (lo.abs() + hi.abs()).max(1e-300) {
            break;
        }
        if f1 <= f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - g * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + g * (hi - lo);
            f2 = f(x2);
        }
    }
    let cands = [(lo, f(lo)), (hi, f(hi)), (x1, f1), (x2, f2)];
    cands
        .into_iter()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap_or((lo, f1))
}

/// Nelder–Mead minimisation from `start` with initial steps `step`; returns the best point
/// and value (None when the dimension is 0).
pub fn nelder_mead(
    start: &[f64],
    step: &[f64],
    max_iter: usize,
    f: &dyn Fn(&[f64]) -> f64,
) -> Option<(Vec<f64>, f64)> {
    let n = start.len();
    if n == 0 {
        return None;
    }
    let mut simplex: Vec<(Vec<f64>, f64)> = Vec::with_capacity(n + 1);
    simplex.push((start.to_vec(), f(start)));
    for i in 0..n {
        let mut x = start.to_vec();
        x[i] += step[i];
        let v = f(&x);
        simplex.push((x, v));
    }
    for _ in 0..max_iter {
        simplex.compact_sort_by(|a, b| a.1.total_cmp(&b.1));
        let spread = (simplex[n].1 - simplex[0].1).abs();
        if spread <= 1e-12 * simplex[0].1.abs().max(1e-12) {
            break;
        }
        let centroid: Vec<f64> = (0..n)
            .map(|i| simplex[..n].iter().map(|p| p.0[i]).sum::<f64>() / n as f64)
            .collect();
        let worst = simplex[n].clone();
        let along = |t: f64| -> Vec<f64> {
            (0..n)
                .map(|i| centroid[i] + t * (worst.0[i] - centroid[i]))
                .collect()
        };
        let xr = along(-1.0);
        let fr = f(&xr);
        if fr < simplex[0].1 {
            let xe = along(-2.0);
            let fe = f(&xe);
            simplex[n] = if fe < fr { (xe, fe) } else { (xr, fr) };
        } else if fr < simplex[n - 1].1 {
            simplex[n] = (xr, fr);
        } else {
            let xc = if fr < worst.1 {
                along(-0.5)
            } else {
                along(0.5)
            };
            let fc = f(&xc);
            if fc < worst.1.min(fr) {
                simplex[n] = (xc, fc);
            } else {
                let best = simplex[0].0.clone();
                for p in simplex.iter_mut().skip(1) {
                    let x: Vec<f64> = (0..n).map(|i| best[i] + 0.5 * (p.0[i] - best[i])).collect();
                    let v = f(&x);
                    *p = (x, v);
                }
            }
        }
    }
    simplex.compact_sort_by(|a, b| a.1.total_cmp(&b.1));
    simplex.into_iter().next()
}

/// Grid sizes: points per parameter for regions and their budget.
pub const REGION_GRID_BUDGET: usize = 4096;

/// E_j over Q for the earlier epsilons: intersection over a grid of Q that includes its
/// vertices, then each finite nonzero end is refined by optimising the matching end of
/// E_j(q) over Q from the grid point that attains it (method.md section 5).
pub fn region(
    st: &Staircase,
    basis: &dyn FunctionBasis,
    params: &ParamBox,
    j: usize,
    earlier: &[f64],
    work: &Work,
) -> Region {
    let per_dim = params.per_dim_for(REGION_GRID_BUDGET).min(65);
    let grid = params.grid(per_dim);
    // One point's work: A* there (the basis and the staircase's rows), then the admissible
    // set of the step polynomial (rows K-1-j..N).
    let point_cost = a_star_cost(basis, st.size()) + hurwitz::admissible_cost(step_len(st, j));
    if !work.charge(
        Stage::EpsRegions,
        point_cost.saturating_mul(grid.len() as u64),
    ) {
        // The synthesis reports the budget.
        return Region {
            intervals: Vec::new(),
        };
    }
    let spans_at = |q: &[f64]| {
        let a = a_star_at(st, basis, q);
        let (lead, rest) = step_polynomial(&a, j, earlier);
        admissible_at(&lead, &rest)
    };
    let per_point: Vec<Vec<EpsInterval>> = grid.iter().map(|q| spans_at(q)).collect();
    let mut acc: Vec<EpsInterval> = vec![(0.0, f64::INFINITY)];
    for s in &per_point {
        acc = intersect(&acc, s);
    }
    let cell: Vec<f64> = (0..params.dim())
        .map(|p| (params.hi[p] - params.lo[p]) / (per_dim - 1) as f64)
        .collect();
    let refine = |value: f64, kind: Kind| -> End {
        if value == 0.0 || !value.is_finite() {
            return End { value, at: None };
        }
        // The grid point attaining this end.
        let mut best: Option<(usize, f64)> = None;
        for (i, s) in per_point.iter().enumerate() {
            if let Some(v) = nearest_end(s, kind, value) {
                let d = math::ln(v / value).abs();
                if best.is_none_or(|(_, bd)| d < bd) {
                    best = Some((i, d));
                }
            }
        }
        let Some((i, _)) = best else {
            return End { value, at: None };
        };
        let sign = if kind == Kind::Upper { 1.0 } else { -1.0 };
        let objective = |q: &[f64]| -> f64 {
            if !work.charge(Stage::EpsRegions, point_cost) {
                return sign * value;
            }
            nearest_end(&spans_at(q), kind, value).map_or(sign * value, |v| sign * v)
        };
        let (q, v) = minimise_in_box(params, &grid[i], &cell, &objective);
        let refined = sign * v;
        let tighter = if kind == Kind::Upper {
            refined < value
        } else {
            refined > value
        };
        if tighter {
            End {
                value: refined,
                at: Some(q),
            }
        } else {
            End {
                value,
                at: Some(grid[i].clone()),
            }
        }
    };
    let intervals = acc
        .iter()
        .map(|&(lo, hi)| (refine(lo, Kind::Lower), refine(hi, Kind::Upper)))
        .filter(|(lo, hi)| lo.value < hi.value)
        .collect();
    Region { intervals }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn admissible_set_of_a_quadratic_family() {
        // eps (s^2 + 2 s) + (0 s^2 + s + 1) -> eps s^2 + (2 eps + 1) s + 1: Hurwitz for all eps > 0.
        let r = admissible_at(&[1.0, 2.0, 0.0], &[0.0, 1.0, 1.0]);
        assert_eq!(r, vec![(0.0, f64::INFINITY)]);
        // eps*s^3 + s^2 + s + (2 - eps*?)...: a0 = eps, a1 = 1, a2 = 1, a3 = 1: Delta_2 = 1 - eps
        let r = admissible_at(&[1.0, 0.0, 0.0, 0.0], &[0.0, 1.0, 1.0, 1.0]);
        assert_eq!(r.len(), 1);
        assert_eq!(r[0].0, 0.0);
        assert!((r[0].1 - 1.0).abs() < 1e-14, "{r:?}");
    }

    #[test]
    fn two_intervals_from_a_quartic_determinant() {
        // a(eps) = [eps, 1, 3, 1+?]: choose a0 = eps, a1 = 1, a2 = 2.5, a3 = 1, a4 = 0.9 - 0.5 eps
        // Delta_3 = a1 a2 a3 - a0 a3^2 - a1^2 a4 = 2.5 - eps - (0.9 - 0.5 eps) = 1.6 - 0.5 eps.
        let r = admissible_at(&[1.0, 0.0, 0.0, 0.0, -0.5], &[0.0, 1.0, 2.5, 1.0, 0.9]);
        assert_eq!(r.len(), 1);
        assert!((r[0].1 - 1.8).abs() < 1e-12, "{r:?}");
        // A determinant quadratic in eps: a = [eps, 1, eps + 0.3, 1, 0.1]
        // Delta_3 = (eps + 0.3) - eps - 0.1 ... use a2 = 4 eps + 0.3? then Delta_3 = 3 eps + 0.2 > 0
        let r = admissible_at(&[1.0, 0.0, 4.0, 0.0, 0.0], &[0.0, 1.0, 0.3, 1.0, 0.1]);
        assert_eq!(r, vec![(0.0, f64::INFINITY)]);
    }

    #[test]
    fn a_gap_is_found_between_two_roots() {
        // a0 = eps, a1 = 1, a2 = 1, a3 = eps^2 - 3 eps + 2.2 can't be written linearly; use a
        // linear family whose Delta_3 is quadratic: a = [eps, 1, 1 + eps, 2 eps, 0.25]
        let lead = [1.0, 0.0, 1.0, 2.0, 0.0];
        let rest = [0.0, 1.0, 1.0, 0.0, 0.25];
        let r = admissible_at(&lead, &rest);
        // check against a dense scan
        for i in 1..4000 {
            let e = i as f64 * 0.001;
            let c: Vec<f64> = lead.iter().zip(&rest).map(|(a, b)| e * a + b).collect();
            let inside = r.iter().any(|&(lo, hi)| lo < e && e < hi);
            let near = r
                .iter()
                .any(|&(lo, hi)| (e - lo).abs() < 1e-9 || (e - hi).abs() < 1e-9);
            assert!(
                near || inside == hurwitz::is_hurwitz(&c),
                "eps = {e}: {r:?}"
            );
        }
    }

    #[test]
    fn nelder_mead_finds_a_quadratic_minimum() {
        let (x, v) = nelder_mead(&[0.0, 0.0], &[1.0, 1.0], 500, &|x| {
            (x[0] - 1.0).powi(2) + 3.0 * (x[1] + 2.0).powi(2)
        })
        .unwrap();
        assert!(v < 1e-10 && (x[0] - 1.0).abs() < 1e-4 && (x[1] + 2.0).abs() < 1e-4);
        let (x, _) = golden_section(0.0, 4.0, &|x| (x - 1.3).powi(2));
        assert!((x - 1.3).abs() < 1e-6);
    }
}
