//! The staircase search (method.md section 4): consumes A** over a function basis and the
//! box Q, produces an invertible T whose columns t_0..t_(K-1) make A** T contain a positive
//! antisymmetric submatrix A* (column k zero above row k, row k positive on Q, the last
//! column a robustly Hurwitz core), or says which row has no admissible column and why.
//! A T given in the spec goes through the same proofs (`check_given`).

use super::basis::{CoefficientMatrix, Combination, FunctionBasis, ParamBox};
use super::hurwitz::hurwitz_matrix;
use super::linalg;
use super::positivity::{Positivity, SearchBudget, prove_positive};
use super::work::{Stage, Work};
use crate::cas::Rational;
use crate::cas::interval::{Interval, IntervalBox};
use crate::numeric::sort::CompactSort;
use num_traits::{One, Zero};
use std::cell::RefCell;
use std::sync::Arc;

/// How a positivity condition on a column of A* was decided.
#[derive(Clone, Debug)]
pub struct Condition {
    /// What is positive, e.g. `row 2` or `Delta_2 of the core`.
    pub what: String,
    /// How the proof ended.
    pub outcome: Positivity,
}

/// One chosen column of A* = A** T.
#[derive(Clone, Debug)]
pub struct Column {
    /// Index of the column of T.
    pub t_column: usize,
    /// Its first row that is not identically zero (k for the k-th staircase column).
    pub leading_row: usize,
    /// Rows of A** t as functions of q (shared between the staircases a search combines:
    /// over a large basis they are most of a staircase's memory).
    pub rows: Arc<Vec<Combination>>,
    /// The proofs of its positivity conditions.
    pub conditions: Vec<Condition>,
}

/// A staircase: T (rows as printed in the paper) and the columns of A** T that form A*.
#[derive(Clone, Debug)]
pub struct Staircase {
    /// T, (N+1) x (N+1), rows as printed in the paper.
    pub t: Vec<Vec<Rational>>,
    /// Whether T came from the spec (checked) or from the search.
    pub given: bool,
    /// Staircase order: `columns[k]` has leading row k; the last one is the core.
    pub columns: Vec<Column>,
    /// Degree d of the Hurwitz-invariant core (1: two positive entries).
    pub core_degree: usize,
}

impl Staircase {
    /// The indices of T's columns used by A*, staircase order (JSON `staircase_columns`).
    pub fn staircase_columns(&self) -> Vec<usize> {
        self.columns.iter().map(|c| c.t_column).collect()
    }
    /// N + 1.
    pub fn size(&self) -> usize {
        self.t.len()
    }
}

/// Why no staircase was found (or a given T was rejected).
#[derive(Clone, Debug, PartialEq)]
pub enum StaircaseError {
    /// The search found no admissible column for staircase row `row`.
    NoColumn {
        /// The staircase row.
        row: usize,
        /// Why the candidates failed, one line each.
        reasons: Vec<String>,
    },
    /// The given T is not (N+1) x (N+1).
    GivenShape {
        /// N + 1.
        expected: usize,
        /// The rows given.
        rows: usize,
        /// The columns given (of the widest row).
        cols: usize,
    },
    /// The given T is singular.
    GivenSingular,
    /// The given T has no admissible column for staircase row `row`.
    GivenNoColumn {
        /// The staircase row.
        row: usize,
        /// Why its columns failed, one line each.
        reasons: Vec<String>,
    },
}

/// Options of the search.
#[derive(Clone, Copy, Debug)]
pub struct SearchOptions {
    /// Highest core degree tried (`None`: up to N - 1).
    pub max_core_degree: Option<usize>,
    /// The positivity proofs' limits.
    pub limits: SearchBudget,
    /// Largest number of candidate columns proved per staircase row.
    pub max_candidates: usize,
}

impl Default for SearchOptions {
    fn default() -> SearchOptions {
        SearchOptions {
            max_core_degree: None,
            limits: SearchBudget::default(),
            max_candidates: 400,
        }
    }
}

fn int(n: i64) -> Rational {
    Rational::from_integer(n.into())
}

fn unit(size: usize, i: usize) -> Vec<Rational> {
    let mut v = vec![Rational::zero(); size];
    v[i] = Rational::one();
    v
}

/// Formats an exact integer vector like `[0, -1, 0, 0, -1]`.
pub fn fmt_vec(v: &[Rational]) -> String {
    let parts: Vec<String> = v.iter().map(|x| x.to_string()).collect();
    format!("[{}]", parts.join(", "))
}

fn fmt_point(p: &[f64], params: &ParamBox) -> String {
    let parts: Vec<String> = params
        .names
        .iter()
        .zip(p)
        .map(|(n, x)| format!("{n} = {}", crate::numfmt::significant(*x, 6)))
        .collect();
    parts.join(", ")
}

/// Explains a failed positivity outcome in words.
fn explain(what: &str, outcome: &Positivity, params: &ParamBox) -> String {
    match outcome {
        Positivity::Proven { .. } => format!("{what} is positive on Q"),
        Positivity::Refuted { point, value } => format!(
            "{what} is not positive on Q: it is {} at {}",
            crate::numfmt::significant(*value, 6),
            fmt_point(point, params)
        ),
        Positivity::Undecided { point } => format!(
            "{what} could not be proven positive (undecided near {})",
            fmt_point(point, params)
        ),
    }
}

/// Decides whether the combination is positive on Q, each enclosure charged to `work`.
fn prove_combination(
    g: &Combination,
    basis: &dyn FunctionBasis,
    q: &IntervalBox,
    limits: SearchBudget,
    work: &Work,
) -> Positivity {
    if g.is_zero() {
        return Positivity::Refuted {
            point: q.midpoint(),
            value: 0.0,
        };
    }
    let costs = (
        g.enclosure_cost(basis, true),
        g.enclosure_cost(basis, false),
    );
    prove_positive(q, limits, &|b| {
        charge_enclosure(work, b, costs, 0).then(|| g.enclose(basis, b))
    })
}

/// Charges one enclosure over `b` to the T search: `costs.0` over a box of one point,
/// `costs.1` over a wider one, and `extra` either way.
fn charge_enclosure(work: &Work, b: &IntervalBox, costs: (u64, u64), extra: u64) -> bool {
    let cost = if b.max_width() == 0.0 {
        costs.0
    } else {
        costs.1
    };
    work.charge(Stage::TSearch, cost.saturating_add(extra))
}

/// The operations of one [`interval_det`] of a k x k matrix (Laplace over its 2^k column
/// subsets up to [`LAPLACE_MAX`], Berkowitz's O(k^4) above).
fn interval_det_cost(k: usize) -> u64 {
    let ops = if k > LAPLACE_MAX {
        (k as u64).pow(4)
    } else {
        (1u64 << k) * k as u64
    };
    ops * super::basis::INTERVAL_OP
}

/// The largest interval matrix whose determinant is expanded by Laplace (2^k stored
/// minors: 16 MiB at 20); a core of degree up to N - 1 = 29 would need 8 GiB (issue 18
/// item 6).
const LAPLACE_MAX: usize = 20;

/// Interval determinant: Laplace expansion over column subsets up to [`LAPLACE_MAX`],
/// Berkowitz above (O(k^4)). Both are division-free, so every operation is an enclosure;
/// Berkowitz's are wider (it cancels more), which can only make a proof fail.
fn interval_det(m: &[Vec<Interval>]) -> Interval {
    let k = m.len();
    if k > LAPLACE_MAX {
        return crate::cas::det(&crate::cas::Matrix::from_rows(m.to_vec()));
    }
    let mut minors = vec![Interval::ZERO; 1 << k];
    minors[0] = Interval::ONE;
    for mask in 1usize..(1 << k) {
        let row = k - mask.count_ones() as usize;
        let mut acc = Interval::ZERO;
        let mut sign = true;
        for c in 0..k {
            if mask & (1 << c) == 0 {
                continue;
            }
            let term = m[row][c] * minors[mask & !(1 << c)];
            acc = if sign { acc + term } else { acc - term };
            sign = !sign;
        }
        minors[mask] = acc;
    }
    minors[(1 << k) - 1]
}

/// The Lienard–Chipart conditions of a core polynomial whose coefficients (highest power
/// first) are `coeffs`, each proven positive on Q: the coefficients, then
/// Delta_(d-1), Delta_(d-3), ... enclosed from coefficient enclosures.
fn prove_core(
    coeffs: &[Combination],
    basis: &dyn FunctionBasis,
    q: &IntervalBox,
    limits: SearchBudget,
    work: &Work,
) -> Vec<Condition> {
    let mut out = Vec::new();
    let d = coeffs.len() - 1;
    for (i, c) in coeffs.iter().enumerate() {
        let outcome = prove_combination(c, basis, q, limits, work);
        let failed = !outcome.is_proven();
        out.push(Condition {
            what: format!("core coefficient of s^{}", d - i),
            outcome,
        });
        if failed {
            return out;
        }
    }
    let coeffs_cost =
        |point: bool| -> u64 { coeffs.iter().map(|c| c.enclosure_cost(basis, point)).sum() };
    let costs = (coeffs_cost(true), coeffs_cost(false));
    let mut k = d.saturating_sub(1);
    while k >= 2 {
        let delta = |b: &IntervalBox| {
            if !charge_enclosure(work, b, costs, interval_det_cost(k)) {
                return None;
            }
            let a: Vec<Interval> = coeffs.iter().map(|c| c.enclose(basis, b)).collect();
            Some(interval_det(&hurwitz_matrix(&a, &Interval::ZERO, k)))
        };
        let outcome = prove_positive(q, limits, &delta);
        let failed = !outcome.is_proven();
        out.push(Condition {
            what: format!("Hurwitz determinant Delta_{k} of the core"),
            outcome,
        });
        if failed {
            return out;
        }
        k = k.saturating_sub(2);
    }
    out
}

/// The conditions a column with leading row `k` must satisfy: row k positive, or, for the
/// core of degree d (k = N - d), the core polynomial rows k..=N robustly Hurwitz. `tail`
/// holds rows k.. of A** t (only row k when not `core`).
fn column_conditions(
    tail: &[Combination],
    k: usize,
    core: bool,
    basis: &dyn FunctionBasis,
    q: &IntervalBox,
    limits: SearchBudget,
    work: &Work,
) -> Vec<Condition> {
    if core {
        prove_core(tail, basis, q, limits, work)
    } else {
        vec![Condition {
            what: format!("row {k} of A** t"),
            outcome: prove_combination(&tail[0], basis, q, limits, work),
        }]
    }
}

/// The estimated cost of one exact rational operation, in the work budget's operations
/// (a rational of small integers takes some tens of nanoseconds, an interval operation a
/// few).
const RATIONAL_OP: u64 = 20;

/// The nullspaces of the conditions "t_0 = 0 and rows 0..k-1 of A** t vanish
/// identically", for growing k. The row space for k + 1 is that for k plus row k's
/// conditions, so each is reduced from the previous one's reduced rows instead of from all
/// of its conditions: the same space, hence the same reduced echelon form and the same
/// nullspace basis ([`linalg::nullspace`] depends only on the row space), at a fraction of
/// the work (A** over a basis of M functions has M conditions per row).
///
/// It also carries the search's work budget, which its reductions are charged to.
struct VanishingSpaces<'a> {
    a: &'a CoefficientMatrix,
    work: &'a Work,
    /// `reduced[k]`: the nonzero rows of the reduced echelon form for k.
    reduced: RefCell<Vec<Vec<Vec<Rational>>>>,
}

impl<'a> VanishingSpaces<'a> {
    fn new(a: &'a CoefficientMatrix, work: &'a Work) -> VanishingSpaces<'a> {
        VanishingSpaces {
            a,
            work,
            reduced: RefCell::new(vec![vec![unit(a.size, 0)]]),
        }
    }

    /// The nullspace basis for `k`, or None when the work budget does not allow it.
    fn nullspace(&self, k: usize) -> Option<Vec<Vec<Rational>>> {
        let work = self.work;
        let size = self.a.size;
        let mut reduced = self.reduced.borrow_mut();
        while reduced.len() <= k {
            let i = reduced.len() - 1;
            let mut m = reduced[i].clone();
            m.extend(self.a.vanishing_conditions(i));
            let ops = (m.len() * size * size) as u64;
            if !work.charge(Stage::TSearch, ops.saturating_mul(RATIONAL_OP)) {
                return None;
            }
            let pivots = linalg::rref(&mut m);
            m.truncate(pivots.len());
            reduced.push(m);
        }
        Some(linalg::nullspace(&reduced[k], size))
    }
}

fn all_proven(c: &[Condition]) -> bool {
    c.iter().all(|c| c.outcome.is_proven())
}

/// Candidate integer columns in the nullspace spanned by `basis_vecs`: combinations of up to
/// three basis vectors with coefficients in -2..=2, made primitive, sign-normalised
/// (first nonzero entry positive), deduplicated, sparsest and smallest first.
fn candidates(basis_vecs: &[Vec<Rational>], limit: usize) -> Vec<Vec<Rational>> {
    let p = basis_vecs.len();
    let size = basis_vecs.first().map_or(0, Vec::len);
    let coeffs = [1i64, 2, -1, -2];
    let mut out: Vec<Vec<Rational>> = Vec::new();
    let push = |v: Vec<Rational>, out: &mut Vec<Vec<Rational>>| {
        if v.iter().all(Zero::is_zero) {
            return;
        }
        let mut v = linalg::primitive(&v);
        if v.iter()
            .find(|x| !x.is_zero())
            .is_some_and(|x| x.is_negative())
        {
            v = v.into_iter().map(|x| -x).collect();
        }
        if !out.contains(&v) {
            out.push(v);
        }
    };
    for v in basis_vecs {
        push(v.clone(), &mut out);
    }
    'outer: for i in 0..p {
        for j in i + 1..p {
            for &a in &coeffs[..2] {
                for &b in &coeffs {
                    let v: Vec<Rational> = (0..size)
                        .map(|x| &basis_vecs[i][x] * int(a) + &basis_vecs[j][x] * int(b))
                        .collect();
                    push(v, &mut out);
                }
            }
            if out.len() > 4 * limit {
                break 'outer;
            }
        }
    }
    if p >= 3 && out.len() < 4 * limit {
        'outer3: for i in 0..p {
            for j in i + 1..p {
                for l in j + 1..p {
                    for &a in &coeffs[..2] {
                        for &b in &coeffs {
                            for &c in &coeffs {
                                let v: Vec<Rational> = (0..size)
                                    .map(|x| {
                                        &basis_vecs[i][x] * int(a)
                                            + &basis_vecs[j][x] * int(b)
                                            + &basis_vecs[l][x] * int(c)
                                    })
                                    .collect();
                                push(v, &mut out);
                            }
                        }
                    }
                    if out.len() > 4 * limit {
                        break 'outer3;
                    }
                }
            }
        }
    }
    out.compact_sort_by(|a, b| {
        let key = |v: &Vec<Rational>| {
            let nnz = v.iter().filter(|x| !x.is_zero()).count();
            let max = v
                .iter()
                .map(|x| x.abs())
                .max()
                .unwrap_or_else(Rational::zero);
            (nnz, max, linalg::l1(v))
        };
        key(a).cmp(&key(b)).then_with(|| a.cmp(b))
    });
    out.truncate(limit);
    out
}

/// Searches for the staircase column with leading row `k` (core of degree `d` when
/// `core`). Returns the column or the reasons for failure.
fn search_column(
    spaces: &VanishingSpaces,
    basis: &dyn FunctionBasis,
    params: &ParamBox,
    k: usize,
    core: bool,
    opts: &SearchOptions,
    want: usize,
) -> Result<Vec<(Vec<Rational>, Column)>, Vec<String>> {
    let (a, work) = (spaces.a, spaces.work);
    let size = a.size;
    let q = params.interval();
    let Some(ns) = spaces.nullspace(k) else {
        // The synthesis reports the budget.
        return Err(Vec::new());
    };
    if ns.is_empty() {
        return Err(vec![format!(
            "no column t with t_0 = 0 makes rows 0..{} of A** t vanish identically",
            k.saturating_sub(1)
        )]);
    }
    let mid = params
        .lo
        .iter()
        .zip(&params.hi)
        .map(|(a, b)| 0.5 * (a + b))
        .collect::<Vec<_>>();
    let phi_mid = basis.eval(&mid);
    let mut reasons = Vec::new();
    let mut all_zero = true;
    let mut found = Vec::new();
    // Only the rows the conditions need are formed for a candidate (row k, or the core's
    // rows k..); all of them only for an admissible one.
    let row_cost = |v: &[Rational]| {
        let nonzero = v.iter().filter(|x| !x.is_zero()).count();
        ((nonzero + 1) * a.basis_len) as u64 * RATIONAL_OP
    };
    for v in candidates(&ns, opts.max_candidates) {
        let needed = if core { size - k } else { 1 };
        if !work.charge(Stage::TSearch, row_cost(&v).saturating_mul(needed as u64)) {
            // The synthesis reports the budget; the proofs left would all be undecided.
            break;
        }
        let lead = a.row_times(k, &v);
        if lead.is_zero() {
            continue;
        }
        all_zero = false;
        // Flip the sign so that the leading entry is positive at the centre of Q (the
        // rows of A** (-t) are exactly the negated rows of A** t).
        let (v, lead) = if lead.eval_with(&phi_mid) < 0.0 {
            let negated = lead.weights.iter().map(|w| -w).collect();
            (v.iter().map(|x| -x).collect(), Combination::new(negated))
        } else {
            (v, lead)
        };
        let mut tail = vec![lead];
        if core {
            tail.extend((k + 1..size).map(|i| a.row_times(i, &v)));
        }
        let conditions = column_conditions(&tail, k, core, basis, &q, opts.limits, work);
        if all_proven(&conditions) {
            if !work.charge(Stage::TSearch, row_cost(&v).saturating_mul(size as u64)) {
                break;
            }
            found.push((
                v.clone(),
                Column {
                    t_column: 0,
                    leading_row: k,
                    rows: Arc::new(a.times(&v)),
                    conditions,
                },
            ));
            if found.len() >= want {
                break;
            }
            continue;
        }
        if reasons.len() < 3
            && let Some(c) = conditions.iter().find(|c| !c.outcome.is_proven())
        {
            reasons.push(format!(
                "t = {}: {}",
                fmt_vec(&v),
                explain(&c.what, &c.outcome, params)
            ));
        }
    }
    if !found.is_empty() {
        return Ok(found);
    }
    if all_zero {
        reasons.insert(
            0,
            format!(
                "every column t with t_0 = 0 that makes rows 0..{} of A** t vanish also makes \
                 row {k} vanish (nullspace of dimension {})",
                k.saturating_sub(1),
                ns.len()
            ),
        );
    }
    Err(reasons)
}

/// Completes independent columns to an invertible T with unit vectors; returns T's rows.
fn complete(columns: &[Vec<Rational>]) -> Vec<Vec<Rational>> {
    let size = columns[0].len();
    let mut cols = columns.to_vec();
    for i in 0..size {
        if cols.len() == size {
            break;
        }
        let e = unit(size, i);
        if !linalg::in_span(&cols, &e) {
            cols.push(e);
        }
    }
    (0..size)
        .map(|r| cols.iter().map(|c| c[r].clone()).collect())
        .collect()
}

/// Finds T (method.md section 4, "Searching for T"): column 0 is e_0; for k = 1.. the
/// sparsest small-integer column with rows 0..k-1 of A** t identically zero and row k proven
/// positive on Q; cores of degree 1 first, then higher degrees.
pub fn search(
    a: &CoefficientMatrix,
    basis: &dyn FunctionBasis,
    params: &ParamBox,
    opts: &SearchOptions,
    work: &Work,
) -> Result<Staircase, StaircaseError> {
    search_all(a, basis, params, opts, 1, 1, work).map(|mut v| v.remove(0))
}

/// Like [`search`], but keeps up to `per_row` admissible columns for every staircase row
/// and returns the first `max` staircases they combine into (of at most `per_row`^(K-1),
/// first choices first), so that a caller can rank them by closed-loop performance. Never
/// empty on success (`max` is at least 1).
pub fn search_all(
    a: &CoefficientMatrix,
    basis: &dyn FunctionBasis,
    params: &ParamBox,
    opts: &SearchOptions,
    per_row: usize,
    max: usize,
    work: &Work,
) -> Result<Vec<Staircase>, StaircaseError> {
    let size = a.size;
    let n_big = size - 1;
    let q = params.interval();
    let e0 = unit(size, 0);
    let rows0 = a.times(&e0);
    let cond0 = column_conditions(&rows0, 0, false, basis, &q, opts.limits, work);
    let spaces = VanishingSpaces::new(a, work);
    if !all_proven(&cond0) {
        return Err(StaircaseError::NoColumn {
            row: 0,
            reasons: vec![explain("row 0 of A** e_0", &cond0[0].outcome, params)],
        });
    }
    let col0 = (
        e0,
        Column {
            t_column: 0,
            leading_row: 0,
            rows: Arc::new(rows0),
            conditions: cond0,
        },
    );
    let mut options: Vec<Vec<(Vec<Rational>, Column)>> = vec![vec![col0]];
    let max_d = opts
        .max_core_degree
        .unwrap_or(n_big - 1)
        .clamp(1, n_big - 1);
    // One failure per core degree tried: (degree, blocked row, reasons).
    let mut failures: Vec<(usize, usize, Vec<String>)> = Vec::new();
    let mut d = 1;
    while d <= max_d {
        let core_row = n_big - d;
        // Rows 1..core_row-1 (reused across degrees: they do not depend on d).
        let mut blocked = None;
        while options.len() < core_row {
            let k = options.len();
            match search_column(&spaces, basis, params, k, false, opts, per_row) {
                Ok(c) => options.push(c),
                Err(reasons) => {
                    blocked = Some((k, reasons));
                    break;
                }
            }
        }
        if let Some((k, reasons)) = blocked {
            failures.push((d, k, reasons));
            // Row k cannot be an up-augmentation row, so every degree whose core starts
            // below it fails the same way; the core of degree N - k starts at row k.
            d = (n_big - k).max(d + 1);
            continue;
        }
        options.truncate(core_row);
        match search_column(&spaces, basis, params, core_row, true, opts, per_row) {
            Ok(cores) => {
                let mut all_rows = options.clone();
                all_rows.push(cores);
                return Ok(combine(&all_rows, d, max.max(1)));
            }
            Err(mut reasons) => {
                reasons.insert(0, format!("no robustly Hurwitz core of degree {d}"));
                failures.push((d, core_row, reasons));
            }
        }
        d += 1;
    }
    let (row, reasons) = deepest_failure(failures, n_big);
    Err(StaircaseError::NoColumn { row, reasons })
}

/// The failure that blocks the deepest row of the staircase, with its reasons, and one note
/// for each other core degree tried saying where that degree was blocked (E0401, E0404).
fn deepest_failure(
    failures: Vec<(usize, usize, Vec<String>)>,
    n_big: usize,
) -> (usize, Vec<String>) {
    // The last of the deepest: a higher degree that reaches the same row got further.
    let Some(best) = failures
        .iter()
        .enumerate()
        .max_by_key(|(i, (_, row, _))| (*row, *i))
        .map(|(i, _)| i)
    else {
        return (n_big - 1, vec!["no core degree allowed".into()]);
    };
    let (degree, row, mut reasons) = failures[best].clone();
    if !reasons
        .first()
        .is_some_and(|r| r.starts_with("no robustly Hurwitz core"))
    {
        reasons.insert(
            0,
            format!(
                "with a core of degree {degree}, row {row} must be an up-augmentation row, and no column makes it one"
            ),
        );
    }
    for (i, (d, k, _)) in failures.iter().enumerate() {
        if i != best {
            reasons.push(format!(
                "with a core of degree {d} the staircase is blocked at row {k}"
            ));
        }
    }
    (row, reasons)
}

/// The first `max` combinations of one admissible column per row, completed: first
/// choices first ([`first_picks`]).
fn combine(rows: &[Vec<(Vec<Rational>, Column)>], d: usize, max: usize) -> Vec<Staircase> {
    let lens: Vec<usize> = rows.iter().map(Vec::len).collect();
    first_picks(&lens, max)
        .into_iter()
        .map(|p| {
            let cols: Vec<&(Vec<Rational>, Column)> =
                p.iter().zip(rows).map(|(&i, r)| &r[i]).collect();
            let vecs: Vec<Vec<Rational>> = cols.iter().map(|c| c.0.clone()).collect();
            // Distinct leading rows make the columns of A** T, hence of T, independent.
            debug_assert_eq!(linalg::rank(&vecs), vecs.len());
            let t = complete(&vecs);
            let columns = cols
                .into_iter()
                .enumerate()
                .map(|(i, (_, c))| Column {
                    t_column: i,
                    ..c.clone()
                })
                .collect();
            Staircase {
                t,
                given: false,
                columns,
                core_degree: d,
            }
        })
        .collect()
}

/// The first `max` picks of one index per row (row i has `lens[i]` choices) in the order
/// of their index sum, then lexicographically, generated in that order: the number of all
/// picks grows exponentially with the rows (3^11 for N = 12 and three choices per row,
/// issue 18 item 6), the caller ranks only a few.
fn first_picks(lens: &[usize], max: usize) -> Vec<Vec<usize>> {
    /// Appends, in lexicographic order, the picks of `lens` with index sum `sum` that
    /// extend `prefix`, until `out` holds `max`.
    fn extend(
        lens: &[usize],
        sum: usize,
        prefix: &mut Vec<usize>,
        out: &mut Vec<Vec<usize>>,
        max: usize,
    ) {
        let Some((&len, rest)) = lens.split_first() else {
            if sum == 0 {
                out.push(prefix.clone());
            }
            return;
        };
        let rest_max: usize = rest.iter().map(|l| l.saturating_sub(1)).sum();
        for i in 0..len.min(sum + 1) {
            if out.len() >= max {
                return;
            }
            if sum - i > rest_max {
                continue;
            }
            prefix.push(i);
            extend(rest, sum - i, prefix, out, max);
            prefix.pop();
        }
    }
    let mut out = Vec::new();
    if lens.contains(&0) {
        return out;
    }
    let top: usize = lens.iter().map(|l| l - 1).sum();
    for sum in 0..=top {
        if out.len() >= max {
            break;
        }
        extend(
            lens,
            sum,
            &mut Vec::with_capacity(lens.len()),
            &mut out,
            max,
        );
    }
    out
}

/// Checks a T given in the spec (rows as printed): shape, invertibility, and a staircase
/// among the columns of A** T with every positivity condition proven (lowest core degree
/// first, the first admissible column of T for each row).
pub fn check_given(
    a: &CoefficientMatrix,
    basis: &dyn FunctionBasis,
    params: &ParamBox,
    t: &[Vec<Rational>],
    opts: &SearchOptions,
    work: &Work,
) -> Result<Staircase, StaircaseError> {
    let size = a.size;
    let n_big = size - 1;
    if t.len() != size || t.iter().any(|r| r.len() != size) {
        return Err(StaircaseError::GivenShape {
            expected: size,
            rows: t.len(),
            cols: t.iter().map(Vec::len).max().unwrap_or(0),
        });
    }
    if !linalg::is_invertible(t) {
        return Err(StaircaseError::GivenSingular);
    }
    let q = params.interval();
    let cols: Vec<Vec<Combination>> = (0..size)
        .map(|j| {
            let tj: Vec<Rational> = t.iter().map(|r| r[j].clone()).collect();
            a.times(&tj)
        })
        .collect();
    let leading: Vec<Option<usize>> = cols
        .iter()
        .map(|rows| rows.iter().position(|r| !r.is_zero()))
        .collect();
    let max_d = opts
        .max_core_degree
        .unwrap_or(n_big - 1)
        .clamp(1, n_big - 1);
    let mut failures: Vec<(usize, usize, Vec<String>)> = Vec::new();
    // The lowest row found not to be an up-augmentation row: degrees whose core starts
    // below it cannot succeed.
    let mut blocked: Option<usize> = None;
    'degree: for d in 1..=max_d {
        let core_row = n_big - d;
        if blocked.is_some_and(|k| core_row > k) {
            continue;
        }
        let mut picked = Vec::new();
        for k in 0..=core_row {
            let core = k == core_row;
            let mut reasons = Vec::new();
            let mut found = None;
            for j in (0..size).filter(|&j| leading[j] == Some(k)) {
                let tail = if core { &cols[j][k..] } else { &cols[j][k..=k] };
                let conditions = column_conditions(tail, k, core, basis, &q, opts.limits, work);
                if all_proven(&conditions) {
                    found = Some(Column {
                        t_column: j,
                        leading_row: k,
                        rows: Arc::new(cols[j].clone()),
                        conditions,
                    });
                    break;
                }
                if let Some(c) = conditions.iter().find(|c| !c.outcome.is_proven()) {
                    reasons.push(format!(
                        "column {j} of T: {}",
                        explain(&c.what, &c.outcome, params)
                    ));
                }
            }
            match found {
                Some(c) => picked.push(c),
                None => {
                    if reasons.is_empty() {
                        reasons.push(format!(
                            "no column of A** T has row {k} as its first nonzero row"
                        ));
                    }
                    if core {
                        reasons.insert(0, format!("no robustly Hurwitz core of degree {d}"));
                    }
                    if !core {
                        blocked = Some(k);
                    }
                    failures.push((d, k, reasons));
                    continue 'degree;
                }
            }
        }
        return Ok(Staircase {
            t: t.to_vec(),
            given: true,
            columns: picked,
            core_degree: d,
        });
    }
    let (row, reasons) = deepest_failure(failures, n_big);
    Err(StaircaseError::GivenNoColumn { row, reasons })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Basis {1, q} on one parameter.
    struct Affine1;
    impl FunctionBasis for Affine1 {
        fn len(&self) -> usize {
            2
        }
        fn eval(&self, q: &[f64]) -> Vec<f64> {
            vec![1.0, q[0]]
        }
        fn eval_interval(&self, q: &IntervalBox) -> Vec<Interval> {
            vec![Interval::ONE, q.0[0]]
        }
        fn name(&self, m: usize) -> String {
            ["1", "q"][m].into()
        }
    }

    fn comb(c0: i64, c1: i64) -> Combination {
        Combination::new(vec![int(c0), int(c1)])
    }

    #[test]
    fn incremental_nullspaces_are_those_of_all_the_conditions() {
        // A random sparse integer A** over a basis of 3 functions: the nullspace for every
        // k, reduced incrementally, is exactly the one of all of its conditions at once.
        let mut rng = crate::sim::core::SplitMix64::new(18);
        for _ in 0..20 {
            let size = 6;
            let mut a = CoefficientMatrix::zeros(size, 3);
            for i in 0..size {
                for j in 0..size {
                    for m in 0..3 {
                        if rng.next_open01() < 0.3 {
                            let v = (rng.next_open01() * 7.0).floor() as i64 - 3;
                            a.set(i, j, m, int(v));
                        }
                    }
                }
            }
            let work = Work::default();
            let spaces = VanishingSpaces::new(&a, &work);
            for k in 0..size {
                let mut conds = vec![unit(size, 0)];
                for i in 0..k {
                    conds.extend(a.vanishing_conditions(i));
                }
                assert_eq!(
                    spaces.nullspace(k),
                    Some(linalg::nullspace(&conds, size)),
                    "k = {k}"
                );
            }
            assert!(work.spent() > 0);
        }
    }

    #[test]
    fn higher_degree_cores_are_proven_by_lienard_chipart() {
        let q = IntervalBox::new(vec![Interval::new(0.0, 1.0)]);
        // s^2 + (2 + q) s + 1: robustly Hurwitz.
        let c = prove_core(
            &[comb(1, 0), comb(2, 1), comb(1, 0)],
            &Affine1,
            &q,
            SearchBudget::default(),
            &Work::default(),
        );
        assert!(all_proven(&c) && c.len() == 3, "{c:?}");
        // s^3 + (1 + q) s^2 + s + 1.5: Delta_2 = 1 + q - 1.5 < 0 at q = 0.
        let half = Combination::new(vec![Rational::new(3.into(), 2.into()), int(0)]);
        let c = prove_core(
            &[comb(1, 0), comb(1, 1), comb(1, 0), half.clone()],
            &Affine1,
            &q,
            SearchBudget::default(),
            &Work::default(),
        );
        assert!(!all_proven(&c));
        assert!(c.last().unwrap().what.contains("Delta_2"), "{c:?}");
        // s^3 + (2 + q) s^2 + s + 1.5: Delta_2 = 2 + q - 1.5 > 0 on Q.
        let c = prove_core(
            &[comb(1, 0), comb(2, 1), comb(1, 0), half],
            &Affine1,
            &q,
            SearchBudget::default(),
            &Work::default(),
        );
        assert!(all_proven(&c), "{c:?}");
    }

    #[test]
    fn interval_determinants_enclose_past_the_laplace_limit() {
        // A 22 x 22 Hurwitz band matrix of intervals of width 2e-12: the Berkowitz
        // enclosure contains Gaussian elimination's value of the midpoints.
        let k = LAPLACE_MAX + 2;
        let a: Vec<f64> = (0..=k).map(|i| 1.0 + 0.01 * i as f64).collect();
        let mid = hurwitz_matrix(&a, &0.0, k);
        let m: Vec<Vec<Interval>> = mid
            .iter()
            .map(|r| {
                r.iter()
                    .map(|&x| {
                        if x == 0.0 {
                            Interval::ZERO
                        } else {
                            Interval::new(x - 1e-12, x + 1e-12)
                        }
                    })
                    .collect()
            })
            .collect();
        let want = super::super::hurwitz::det(mid);
        let got = interval_det(&m);
        assert!(got.lo.is_finite() && got.hi.is_finite(), "{got:?}");
        // Gaussian elimination's value is itself rounded: allow its own error.
        let tol = 1e-9 * want.abs();
        assert!(
            got.lo <= want + tol && want - tol <= got.hi,
            "{want} not in {got:?}"
        );
    }

    #[test]
    fn first_picks_are_the_sorted_head_of_all_picks() {
        // Against the definition: every pick, sorted by (index sum, lexicographic).
        for lens in [
            vec![1],
            vec![3],
            vec![2, 3],
            vec![3, 1, 3],
            vec![1, 1, 1],
            vec![3, 3, 3, 2],
            vec![2, 2, 2, 2, 2],
        ] {
            let mut all: Vec<Vec<usize>> = vec![Vec::new()];
            for &l in &lens {
                all = all
                    .into_iter()
                    .flat_map(|p| {
                        (0..l).map(move |i| {
                            let mut q = p.clone();
                            q.push(i);
                            q
                        })
                    })
                    .collect();
            }
            all.sort_by_key(|p| (p.iter().sum::<usize>(), p.clone()));
            for max in [1, 2, 5, 27, 1000] {
                let want: Vec<_> = all.iter().take(max).cloned().collect();
                assert_eq!(super::first_picks(&lens, max), want, "{lens:?}, {max}");
            }
        }
        assert!(super::first_picks(&[2, 0, 3], 5).is_empty());
        // Eleven rows of three choices: 3^11 picks in all, only the first few are formed.
        let head = super::first_picks(&[3; 11], 4);
        assert_eq!(head.len(), 4);
        assert_eq!(head[0], vec![0; 11]);
        assert_eq!(head[1], [vec![0; 10], vec![1]].concat());
    }

    #[test]
    fn candidates_are_sparse_first_and_primitive() {
        let basis = vec![vec![int(0), int(2), int(0)], vec![int(0), int(1), int(3)]];
        let c = candidates(&basis, 50);
        // [0, 2, 0] / 2 and ([0, 2, 0] - 2 [0, 1, 3]) / -6 are the two unit columns.
        assert!(c[..2].contains(&vec![int(0), int(1), int(0)]));
        assert!(c[..2].contains(&vec![int(0), int(0), int(1)]));
        assert!(c.iter().all(|v| {
            v.iter()
                .find(|x| !x.is_zero())
                .is_some_and(|x| x.is_positive())
        }));
        let nnz: Vec<usize> = c
            .iter()
            .map(|v| v.iter().filter(|x| !x.is_zero()).count())
            .collect();
        assert!(nnz.windows(2).all(|w| w[0] <= w[1]));
    }
}
