//! Synthesis (method.md sections 4, 5 and 8): consumes A** over a function basis with the
//! box Q and the spec's design options, produces a [`Design`]: an invertible T whose A** T
//! contains a positive antisymmetric staircase A* (proven on Q), the admissible region of
//! every eps step, the chosen epsilons with the rule that chose each, and the gains
//! [1, f] = T f~ / (T f~)_0 with the control law in original coordinates.
//!
//! The maths is reached through small interfaces ([`basis::FunctionBasis`],
//! [`basis::CoefficientMatrix`]) so that the derivation adapter is thin. Verification lives
//! in `verify` and shares no code path with this module.
#![warn(missing_docs)]

pub mod basis;
pub mod eps;
pub mod from_derive;
pub mod hurwitz;
pub mod linalg;
pub mod optimise;
pub mod positivity;
pub mod stabilisable;
pub mod staircase;
pub mod work;

use crate::cas::{Interval, Rational};
use crate::diag::{Diagnostic, Span};
use crate::ir;
use crate::numeric::math;
use crate::numeric::sort::CompactSort;
use crate::numfmt::significant;
use basis::{CoefficientMatrix, FunctionBasis, ParamBox};
use eps::Region;
use num_traits::Zero;
use staircase::{SearchOptions, Staircase, StaircaseError};
use work::Stage;

/// What synthesis needs besides the design options: A** over its basis, Q, and names.
pub struct Problem<'a> {
    /// A** as weights over the basis functions (method.md section 4).
    pub a_star_star: &'a CoefficientMatrix,
    /// The basis functions phi_m(q).
    pub basis: &'a dyn FunctionBasis,
    /// The box Q.
    pub params: &'a ParamBox,
    /// Reference order r.
    pub order: usize,
    /// Names of the n plant states (gain coordinates after the r integral gains).
    pub states: Vec<String>,
    /// Name of the tracked output (for printing the control law).
    pub output: String,
    /// Where to point "no T found" errors (the design block or the model).
    pub span: Span,
    /// The synthesis's work budget ([`work`]); `Work::default()` for the default one.
    pub work: work::Work,
}

/// A test of candidate gain vectors (x~ coordinates, as [`Design::gains`]) against limits
/// that synthesis cannot see, e.g. a scenario's actuator position and rate limits checked by
/// simulation (method.md section 8). The pipeline builds it (from `sim`); synthesis only
/// calls it. Any `Fn(&[f64]) -> bool` is one (`true`: the gains respect every limit).
pub type Feasibility<'a> = &'a dyn optimise::DesignTest;

/// Which rule chose an eps (method.md section 8).
#[derive(Clone, Debug, PartialEq)]
pub enum Rule {
    /// Given in the spec.
    Explicit,
    /// theta times the upper end of the interval that starts at 0 (1 when it is unbounded).
    Fraction(f64),
    /// Jointly optimised: the smallest worst-case spectral abscissa over a grid of Q with
    /// every |gain| <= `gain_bound`; `limits` when the design was also required to pass a
    /// [`Feasibility`] test (the scenarios' actuator limits).
    Optimised {
        /// The bound on every |gain|.
        gain_bound: f64,
        /// Whether the scenarios' actuator limits were part of the search.
        limits: bool,
    },
    /// [`Rule::Optimised`] under a [`Feasibility`] test the caller names: `constraint` says
    /// what the test required (the pipeline relabels the steps when its test is more than
    /// the scenarios' actuator limits, e.g. the sampled loop stable at the controller's rate).
    Constrained {
        /// The bound on every |gain|.
        gain_bound: f64,
        /// What the caller's test required, in words.
        constraint: String,
    },
}

impl Rule {
    /// The rule in words, as the report prints it.
    pub fn describe(&self) -> String {
        match self {
            Rule::Explicit => "explicit (spec)".into(),
            Rule::Fraction(t) => format!("fraction rule, theta = {}", significant(*t, 6)),
            Rule::Optimised { gain_bound, limits } => format!(
                "optimised: max worst-case decay rate, |gain| <= {}{}",
                significant(*gain_bound, 6),
                if *limits {
                    ", within the scenarios' actuator limits"
                } else {
                    ""
                }
            ),
            Rule::Constrained {
                gain_bound,
                constraint,
            } => format!(
                "optimised: max worst-case decay rate, |gain| <= {}, {constraint}",
                significant(*gain_bound, 6)
            ),
        }
    }
}

/// One eps step: its admissible region over Q, the value chosen, and why.
#[derive(Clone, Debug)]
pub struct Step {
    /// The admissible eps over Q (method.md section 5).
    pub region: Region,
    /// The eps chosen.
    pub eps: f64,
    /// How it was chosen.
    pub rule: Rule,
}

/// A finished synthesis.
#[derive(Clone, Debug)]
pub struct Design {
    /// T and the staircase of A* = A** T (method.md section 4).
    pub staircase: Staircase,
    /// Steps 1..K-1, step 1 first.
    pub steps: Vec<Step>,
    /// The gains f_1..f_N in x~ coordinates (the r integral gains first).
    pub gains: Vec<f64>,
    /// The gains exactly, when every eps was given exactly.
    pub gains_exact: Option<Vec<Rational>>,
    /// Worst spectral abscissa of A** [1, f] over a grid of Q (an estimate; `verify`
    /// proves) and where.
    pub margin: f64,
    /// Where, a point of Q.
    pub margin_at: Vec<f64>,
    /// The reference order r.
    pub order: usize,
    /// The states' names, in declaration order.
    pub states: Vec<String>,
    /// The tracked output's name.
    pub output: String,
    /// The uncertain parameters' names (the coordinates of `margin_at`).
    pub param_names: Vec<String>,
    /// What the limit-aware eps search did (the [`Feasibility`] test's account), when the
    /// optimised rule ran under one.
    pub limit_search: Option<String>,
}

impl Design {
    /// The eps of every step, step 1 first.
    pub fn eps(&self) -> Vec<f64> {
        self.steps.iter().map(|s| s.eps).collect()
    }
}

/// Everything that can stop synthesis, before it becomes a located [`Diagnostic`].
#[derive(Clone, Debug)]
pub enum SynthError {
    /// No staircase (or the given T gives none).
    Staircase(StaircaseError),
    /// The spec gives a different number of eps values than the staircase has steps.
    EpsCount {
        /// The number of steps.
        expected: usize,
        /// The number of eps given.
        given: usize,
    },
    /// A given eps is outside its admissible region (step is 1-based).
    EpsOutside {
        /// The step.
        step: usize,
        /// The eps given.
        value: f64,
        /// Where it had to be.
        region: Region,
    },
    /// A step has no admissible eps at all on Q (step is 1-based).
    EmptyRegion {
        /// The step.
        step: usize,
    },
    /// The spec's `gain bound` cannot be met; `needed` is the largest |gain| of the best
    /// design robc found.
    GainBound {
        /// The spec's bound.
        bound: f64,
        /// The best design's largest |gain|.
        needed: f64,
    },
    /// The synthesis's work budget ran out ([`work`]).
    TooLarge(work::Exceeded),
}

/// The fraction rule on a region ([`fraction_pick_spans`]).
fn fraction_pick(region: &Region, theta: f64) -> Option<f64> {
    let spans: Vec<eps::EpsInterval> = region
        .intervals
        .iter()
        .map(|(lo, hi)| (lo.value, hi.value))
        .collect();
    fraction_pick_spans(&spans, theta)
}

/// tau over the columns of A* (staircase order): column k carries eps_(K-1-k), the core 1.
fn tau(eps: &[f64]) -> Vec<f64> {
    let k = eps.len() + 1;
    (0..k)
        .map(|c| {
            let idx = k - 1 - c;
            if idx == 0 { 1.0 } else { eps[idx - 1] }
        })
        .collect()
}

/// [1, f] = T f~ / (T f~)_0 (method.md section 5) in f64.
pub fn gains(st: &Staircase, eps: &[f64]) -> Vec<f64> {
    gains_with(st, &t_f64(st), eps)
}

/// T of `st` in f64 (NaN where an entry does not convert), for [`gains_with`].
fn t_f64(st: &Staircase) -> Vec<Vec<f64>> {
    st.t.iter()
        .map(|row| row.iter().map(|a| a.to_f64()).collect())
        .collect()
}

/// [`gains`] with T in f64 given (`t_f64(st)`), for loops over many eps.
fn gains_with(st: &Staircase, t: &[Vec<f64>], eps: &[f64]) -> Vec<f64> {
    let size = st.size();
    let mut f_tilde = vec![0.0; size];
    for (c, t) in st.columns.iter().zip(tau(eps)) {
        f_tilde[c.t_column] = t;
    }
    let v: Vec<f64> = t
        .iter()
        .map(|row| row.iter().zip(&f_tilde).map(|(a, b)| a * b).sum())
        .collect();
    v[1..].iter().map(|x| x / v[0]).collect()
}

/// The same gains exactly for exact epsilons.
pub fn gains_exact(st: &Staircase, eps: &[Rational]) -> Option<Vec<Rational>> {
    let size = st.size();
    let k = eps.len() + 1;
    let mut f_tilde = vec![Rational::zero(); size];
    for (c, col) in st.columns.iter().enumerate() {
        let idx = k - 1 - c;
        f_tilde[col.t_column] = if idx == 0 {
            Rational::from_integer(1.into())
        } else {
            eps[idx - 1].clone()
        };
    }
    let v: Vec<Rational> =
        st.t.iter()
            .map(|row| {
                row.iter()
                    .zip(&f_tilde)
                    .fold(Rational::zero(), |acc, (a, b)| acc + a * b)
            })
            .collect();
    if v[0].is_zero() {
        return None;
    }
    Some(v[1..].iter().map(|x| x / &v[0]).collect())
}

/// Closed-loop coefficient vector A*(q) tau (highest power first) at one q.
fn closed_loop_at(st: &Staircase, basis: &dyn FunctionBasis, q: &[f64], eps: &[f64]) -> Vec<f64> {
    let a = eps::a_star_at(st, basis, q);
    let t = tau(eps);
    let rows = a.cols[0].len();
    (0..rows)
        .map(|r| a.cols.iter().zip(&t).map(|(c, w)| c[r] * w).sum())
        .collect()
}

/// Worst spectral abscissa of the closed loop over `grid`, and where.
fn worst_abscissa(
    st: &Staircase,
    basis: &dyn FunctionBasis,
    grid: &[Vec<f64>],
    eps: &[f64],
) -> (f64, Vec<f64>) {
    // The first grid point attaining the largest abscissa. A sparse first pass finds a high
    // one; then a point whose loop has its roots clearly left of the worst so far
    // (hurwitz::clearly_left_of) cannot attain it, and its roots are not computed.
    let loops: Vec<Vec<f64>> = grid
        .iter()
        .map(|q| closed_loop_at(st, basis, q, eps))
        .collect();
    let mut worst: Option<(f64, usize)> = None;
    let consider = |i: usize, worst: &mut Option<(f64, usize)>| {
        let sa = hurwitz::spectral_abscissa(&loops[i]);
        if worst.is_none_or(|(w, at)| sa > w || (sa == w && i < at)) {
            *worst = Some((sa, i));
        }
    };
    let stride = (loops.len() / 64).max(1);
    for i in (0..loops.len()).step_by(stride) {
        consider(i, &mut worst);
    }
    for (i, l) in loops.iter().enumerate() {
        if i % stride == 0 || worst.is_some_and(|(w, _)| hurwitz::clearly_left_of(l, w)) {
            continue;
        }
        consider(i, &mut worst);
    }
    worst.map_or((f64::NEG_INFINITY, Vec::new()), |(w, i)| {
        (w, grid[i].clone())
    })
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// Chooses eps by the fraction rule, step by step; returns the steps.
fn by_fraction(
    st: &Staircase,
    p: &Problem,
    theta: f64,
    rule: Rule,
) -> Result<Vec<Step>, SynthError> {
    let mut steps: Vec<Step> = Vec::new();
    for j in 1..st.columns.len() {
        let earlier: Vec<f64> = steps.iter().map(|s| s.eps).collect();
        let region = eps::region(st, p.basis, p.params, j, &earlier, &p.work);
        let eps = fraction_pick(&region, theta).ok_or(SynthError::EmptyRegion { step: j })?;
        steps.push(Step {
            region,
            eps,
            rule: rule.clone(),
        });
    }
    Ok(steps)
}

/// The fraction-rule start of the optimiser (theta = 1/4) for one staircase, from regions
/// intersected over a coarse grid of Q without refinement: the start only seeds the search,
/// which keeps every step inside its region on its own grid, and the chosen design's regions
/// are then computed in full.
fn quick_start(st: &Staircase, p: &Problem) -> Option<Vec<f64>> {
    let grid = p.params.grid(p.params.per_dim_for(27).min(5));
    let per_point = eps::a_star_cost(p.basis, st.size())
        + (1..st.columns.len())
            .map(|j| hurwitz::admissible_cost(eps::step_len(st, j)))
            .sum::<u64>();
    if !p.work.charge(
        Stage::EpsChoice,
        per_point.saturating_mul(grid.len() as u64),
    ) {
        return None;
    }
    let a_grid: Vec<eps::AStarAt> = grid
        .iter()
        .map(|q| eps::a_star_at(st, p.basis, q))
        .collect();
    let mut e: Vec<f64> = Vec::new();
    for j in 1..st.columns.len() {
        let mut acc: Vec<eps::EpsInterval> = vec![(0.0, f64::INFINITY)];
        for a in &a_grid {
            let (lead, rest) = eps::step_polynomial(a, j, &e);
            acc = eps::intersect(&acc, &eps::admissible_at(&lead, &rest));
            if acc.is_empty() {
                return None;
            }
        }
        e.push(fraction_pick_spans(&acc, START_THETA)?);
    }
    Some(e)
}

/// The fraction rule (method.md section 8) on a union of open intervals: theta times the
/// upper end of the interval that starts at 0 (1 when it is unbounded), else theta of the way
/// into the first interval (past its lower end when it is unbounded).
fn fraction_pick_spans(spans: &[eps::EpsInterval], theta: f64) -> Option<f64> {
    if let Some(&(_, hi)) = spans.iter().find(|(lo, _)| *lo == 0.0) {
        return Some(if hi.is_finite() { theta * hi } else { 1.0 });
    }
    let &(lo, hi) = spans.first()?;
    Some(if hi.is_finite() {
        lo + theta * (hi - lo)
    } else {
        lo * (1.0 + theta) + theta
    })
}

/// One candidate of the optimised rule: a staircase, its start and the search over it.
struct Candidate<'a> {
    search: optimise::Search<'a>,
    st: &'a Staircase,
    /// The eps the unconstrained search found and their value over the grid.
    free: (Vec<f64>, f64),
}

/// The steps of an eps vector with every region computed in full (method.md section 5), or
/// None when some eps lies outside its region.
fn steps_for(st: &Staircase, p: &Problem, e: &[f64], rule: &Rule) -> Option<Vec<Step>> {
    let mut steps = Vec::new();
    for j in 1..st.columns.len() {
        let region = eps::region(st, p.basis, p.params, j, &e[..j - 1], &p.work);
        if !region.contains(e[j - 1]) {
            return None;
        }
        steps.push(Step {
            region,
            eps: e[j - 1],
            rule: rule.clone(),
        });
    }
    Some(steps)
}

/// The optimised default (method.md section 8) over candidate staircases: for each, from the
/// fraction rule (theta = 1/4), the eps vector minimising the worst spectral abscissa over a
/// grid of Q with every intermediate step Hurwitz on the grid and every |gain| within the
/// bound ([`optimise::Search`]); the best candidate wins. With a `test` (the scenarios'
/// actuator limits), the unconstrained winner is kept when it passes; otherwise the
/// candidates are searched again, best first, with the test required of every candidate
/// that would improve on the best passing design so far; a candidate whose unconstrained
/// optimum cannot beat that design is not searched at all. When nothing passes, the
/// unconstrained winner stays, labelled as not limited, so that the report shows the
/// violation. Returns the staircase and the steps, or the gain-bound error.
fn optimised_design(
    p: &Problem,
    staircases: &[Staircase],
    gain_bound: Option<f64>,
    test: Option<Feasibility<'_>>,
) -> Result<(Staircase, Vec<Step>), SynthError> {
    let starts: Vec<(&Staircase, Vec<f64>)> = staircases
        .iter()
        .filter_map(|st| quick_start(st, p).map(|e| (st, e)))
        .collect();
    // Default bound: DEFAULT_BOUND_FACTOR times the smallest largest-|gain| among the
    // fraction-rule designs of the candidate staircases.
    let bound = gain_bound.unwrap_or_else(|| {
        DEFAULT_BOUND_FACTOR
            * starts
                .iter()
                .map(|(st, e)| max_abs(&gains(st, e)))
                .fold(f64::INFINITY, f64::min)
    });
    let points = coarse_grid(p.params);
    let unlimited = std::cell::Cell::new(f64::NEG_INFINITY);
    let mut candidates: Vec<Candidate> = starts
        .into_iter()
        .map(|(st, start)| {
            let grid = points
                .iter()
                .map(|q| eps::a_star_at(st, p.basis, q))
                .collect();
            let mut search =
                optimise::Search::new(st, grid, &points, p.params, &start, bound, &p.work);
            let at_start = search.value(&start);
            // A start outside the regions or the gain bound (by the penalty) is not
            // searched: the fraction rule is the search's only way in.
            let free = if at_start >= 1e6 {
                (start, at_start)
            } else {
                search.iterations = SCOUT_ITERATIONS;
                search.rounds = SCOUT_ROUNDS;
                search
                    .minimise(None, &unlimited)
                    .unwrap_or((start, at_start))
            };
            Candidate { search, st, free }
        })
        .collect();
    // Best first; ties keep the search's order (sparsest staircases first).
    candidates.compact_sort_by(|a, b| a.free.1.total_cmp(&b.free.1));
    // The scouting ranked the candidates; the best few are searched to the end.
    for c in candidates.iter_mut().take(FINALISTS) {
        if c.free.1 >= 1e6 {
            continue;
        }
        let x: Vec<f64> = c.free.0.iter().map(|&v| math::ln(v)).collect();
        if let Some((x, v)) = c.search.minimise_within(&x, 0.3, &|_| true)
            && v < c.free.1
        {
            c.free = (x.iter().map(|&v| math::exp(v)).collect(), v);
        }
    }
    candidates.compact_sort_by(|a, b| a.free.1.total_cmp(&b.free.1));
    let rule = |limits: bool| Rule::Optimised {
        gain_bound: bound,
        limits,
    };
    // The winner among the candidates, in order, whose eps lie inside their full regions.
    let settle = |list: Vec<(&Staircase, Vec<f64>)>, rule: &Rule| {
        list.into_iter()
            .find_map(|(st, e)| steps_for(st, p, &e, rule).map(|steps| (st.clone(), steps)))
    };
    let within = |st: &Staircase, e: &[f64]| max_abs(&gains(st, e)) <= bound * (1.0 + 1e-9);
    if let Some(test) = test {
        let best_feasible = std::cell::Cell::new(f64::INFINITY);
        if let Some(c) = candidates.first()
            && c.free.1 < 1e6
            && within(c.st, &c.free.0)
            && test.confirm(&gains(c.st, &c.free.0))
        {
            best_feasible.set(c.free.1);
            if let Some(found) = settle(vec![(c.st, c.free.0.clone())], &rule(true)) {
                return Ok(found);
            }
        }
        let mut passing: Vec<(f64, &Staircase, Vec<f64>)> = Vec::new();
        let mut measurable: Option<bool> = None;
        let mut lines: Vec<Option<(usize, Passing)>> = Vec::new();
        for (index, c) in candidates.iter_mut().enumerate() {
            if c.free.1 >= best_feasible.get() || c.free.1 >= 1e6 {
                // Its unconstrained optimum cannot beat the best design that passes.
                continue;
            }
            if measurable
                .get_or_insert_with(|| test.measure(&gains(c.st, &c.free.0), true).is_some())
                == &true
            {
                // A measurable test: the model-based search ([`Passing`]); the
                // line searches of the first MAX_LIMITED staircases, then the trust
                // region from the best of them.
                if lines.len() == MAX_LIMITED {
                    break;
                }
                lines.push(limited_line(c, test).map(|l| (index, l)));
                continue;
            }
            for _attempt in 0..LIMIT_ATTEMPTS {
                let Some((e, v)) = c.search.minimise(Some(test), &best_feasible) else {
                    break;
                };
                if v < 1e6 && within(c.st, &e) && test.confirm(&gains(c.st, &e)) {
                    best_feasible.set(best_feasible.get().min(v));
                    passing.push((v, c.st, e));
                    break;
                }
                // The whole test failed where the screening passed: the test has learnt
                // from it, so search this staircase once more.
                best_feasible.set(passing.iter().map(|x| x.0).fold(f64::INFINITY, f64::min));
            }
        }
        // The best line-search point goes on to the trust region.
        let best_line = lines
            .into_iter()
            .flatten()
            .min_by(|a, b| a.1.f.total_cmp(&b.1.f));
        if let Some((i, from)) = best_line {
            let c = &mut candidates[i];
            let mut from = Some(from);
            for _attempt in 0..2 {
                let start = match from.take() {
                    Some(p) => p,
                    None => match limited_line(c, test) {
                        Some(p) => p,
                        None => break,
                    },
                };
                let Some((e, v)) = limited_trust(c, test, start) else {
                    break;
                };
                if within(c.st, &e) && test.confirm(&gains(c.st, &e)) {
                    passing.push((v, c.st, e));
                    break;
                }
                // Another run limits this design: the test has learnt it; once more.
            }
        }
        passing.compact_sort_by(|a, b| a.0.total_cmp(&b.0));
        if let Some(found) = settle(
            passing.into_iter().map(|(_, st, e)| (st, e)).collect(),
            &rule(true),
        ) {
            return Ok(found);
        }
    }
    let ranked: Vec<(&Staircase, Vec<f64>)> = candidates
        .iter()
        .filter(|c| c.free.1 < 1e6 && within(c.st, &c.free.0))
        .map(|c| (c.st, c.free.0.clone()))
        .collect();
    if let Some(found) = settle(ranked, &rule(false)) {
        return Ok(found);
    }
    // No optimised design settles: the fraction-rule start of the first staircase, with its
    // regions computed in full.
    let st = staircases
        .first()
        .ok_or(SynthError::EmptyRegion { step: 1 })?;
    let steps = by_fraction(st, p, START_THETA, rule(false))?;
    let needed = largest_gain(st, &steps);
    if needed > bound * (1.0 + 1e-9) {
        return Err(SynthError::GainBound { bound, needed });
    }
    Ok((st.clone(), steps))
}

/// The limit-aware search of a candidate under a measurable test (method.md section 8):
/// h(x) = ln of the test's ratio at log eps x (at most 0 passes). From the fraction-rule
/// start (which must pass) towards the unconstrained optimum, the furthest point that
/// passes (safeguarded regula falsi on h along the segment, h being close to linear in log
/// eps); from there, trust-region steps: h is modelled linearly around the best point
/// (forward differences), the objective is minimised exactly (it is cheap) where the model
/// passes within the trust region, and the step is kept when the measured h passes. Each
/// measurement is a few simulations, so the whole search costs tens of them where a direct
/// search would cost hundreds. The line search runs on a few candidates, the trust region
/// on the best of them.
///
/// A point of that search: log eps, ln ratio (at most 0) and value.
struct Passing {
    x: Vec<f64>,
    h: f64,
    f: f64,
}

fn exp_all(x: &[f64]) -> Vec<f64> {
    x.iter().map(|&v| math::exp(v)).collect()
}

/// ln of the test's ratio at log eps `x` of staircase `st`.
fn ln_ratio(st: &Staircase, test: &dyn optimise::DesignTest, x: &[f64]) -> Option<f64> {
    let r = test.measure(&gains(st, &exp_all(x)), false)?;
    // A run that cannot be simulated or diverges counts as far outside.
    Some(if r.is_finite() {
        math::ln(r.max(1e-12)).min(LN_FAR)
    } else {
        LN_FAR
    })
}

/// The first half of the limit-aware search ([`Passing`]): the furthest point towards the free optimum
/// that passes.
fn limited_line(c: &Candidate, test: &dyn optimise::DesignTest) -> Option<Passing> {
    let st = c.st;
    let exp = exp_all;
    let h = |x: &[f64]| ln_ratio(st, test, x);
    let xs: Vec<f64> = c.search.start().iter().map(|&v| math::ln(v)).collect();
    let xf: Vec<f64> = c.free.0.iter().map(|&v| math::ln(v)).collect();
    let along = |t: f64| -> Vec<f64> { xs.iter().zip(&xf).map(|(a, b)| a + t * (b - a)).collect() };
    let hs = h(&xs)?;
    if hs > 0.0 {
        return None;
    }
    let (mut lo, mut h_lo, mut hi) = (0.0, hs, 1.0);
    let mut h_hi = h(&xf)?;
    if h_hi <= 0.0 {
        lo = 1.0;
    } else {
        for _ in 0..LINE_STEPS {
            // Aim a little inside (LN_AIM) so that the point found passes with room.
            let guess = lo + (LN_AIM - h_lo) * (hi - lo) / (h_hi - h_lo);
            let t = guess.clamp(lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo));
            let x = along(t);
            let ht = if c.search.value(&exp(&x)) < 1e6 {
                h(&x)?
            } else {
                LN_FAR
            };
            if ht <= 0.0 {
                (lo, h_lo) = (t, ht);
                if ht > 2.0 * LN_AIM {
                    break;
                }
            } else {
                (hi, h_hi) = (t, ht);
            }
        }
    }
    let x = along(lo);
    let f = c.search.value(&exp(&x));
    (f < 1e6).then_some(Passing { x, h: h_lo, f })
}

/// The second half of the limit-aware search ([`Passing`]): trust-region steps from a passing point.
fn limited_trust(
    c: &mut Candidate,
    test: &dyn optimise::DesignTest,
    from: Passing,
) -> Option<(Vec<f64>, f64)> {
    let st = c.st;
    let exp = exp_all;
    let h = |x: &[f64]| ln_ratio(st, test, x);
    let Passing {
        x: mut xb,
        h: mut hb,
        f: mut fb,
    } = from;
    let mut delta = TRUST_START;
    let mut grad: Option<Vec<f64>> = None;
    for _ in 0..TRUST_STEPS {
        let g = match &grad {
            Some(g) => g.clone(),
            None => {
                let mut g = Vec::with_capacity(xb.len());
                for i in 0..xb.len() {
                    let mut y = xb.clone();
                    y[i] += DIFF_STEP;
                    g.push((h(&y)? - hb) / DIFF_STEP);
                }
                grad = Some(g.clone());
                g
            }
        };
        let (x0, h0) = (xb.clone(), hb);
        let inside = |x: &[f64]| {
            let model: f64 = h0
                + x.iter()
                    .zip(&x0)
                    .zip(&g)
                    .map(|((a, b), d)| (a - b) * d)
                    .sum::<f64>();
            model <= LN_AIM && x.iter().zip(&x0).all(|(a, b)| (a - b).abs() <= delta)
        };
        let (xn, fnew) = c.search.minimise_within(&xb, delta / 2.0, &inside)?;
        if fnew >= fb - 1e-9 * fb.abs().max(1e-9) {
            // The model sees no progress within the region: a smaller one.
            delta /= 4.0;
        } else {
            let hn = h(&xn)?;
            if hn <= 0.0 {
                (xb, hb, fb) = (xn, hn, fnew);
                grad = None;
                delta *= 1.5;
                continue;
            }
            // The model was too hopeful: shrink to a part of the step just taken.
            let taken = xn
                .iter()
                .zip(&xb)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            delta = 0.5 * taken;
        }
        if delta < TRUST_END {
            break;
        }
    }
    Some((exp(&xb), fb))
}

/// h at or above this (ln of the test's ratio) counts as far outside.
const LN_FAR: f64 = 6.9;
/// The ln ratio the model-based limit search aims at: 2 % inside.
const LN_AIM: f64 = -0.02;
/// Regula falsi steps along the segment from the start to the free optimum.
const LINE_STEPS: usize = 6;
/// Trust-region steps, the first region's half-width (in ln eps) and the smallest one.
const TRUST_STEPS: usize = 6;
const TRUST_START: f64 = 0.5;
const TRUST_END: f64 = 0.02;
/// The forward-difference step (in ln eps) of the model of h.
const DIFF_STEP: f64 = 0.05;
/// Nelder–Mead iterations per round when every candidate staircase is scouted, and how
/// many of the best scouted candidates are then searched to the end.
const SCOUT_ITERATIONS: usize = 40;
const SCOUT_ROUNDS: usize = 2;
const FINALISTS: usize = 3;
/// How many staircases the model-based limit search tries.
const MAX_LIMITED: usize = 3;

fn largest_gain(st: &Staircase, steps: &[Step]) -> f64 {
    let e: Vec<f64> = steps.iter().map(|s| s.eps).collect();
    max_abs(&gains(st, &e))
}

/// The fraction rule's theta for the optimiser's start.
const START_THETA: f64 = 0.25;

/// The default gain bound is this many times the smallest largest-|gain| among the
/// fraction-rule designs (method.md section 8: no gain larger than needed, one decade of
/// headroom for the optimiser to trade gain for decay rate).
const DEFAULT_BOUND_FACTOR: f64 = 10.0;

/// How often one staircase is searched under a limit test whose whole test rejected the
/// screened design.
const LIMIT_ATTEMPTS: usize = 1;

/// How many admissible staircases the optimised rule ranks.
const MAX_RANKED: usize = 27;

fn coarse_grid(params: &ParamBox) -> Vec<Vec<f64>> {
    params.grid(params.per_dim_for(64).min(17))
}

/// The staircase of a given T (checked), or the first one the search finds.
fn single_staircase(
    p: &Problem,
    t: Option<&ir::Matrix>,
    opts: &SearchOptions,
) -> Result<Staircase, SynthError> {
    match t {
        Some(t) => staircase::check_given(p.a_star_star, p.basis, p.params, &t.rows, opts, &p.work),
        None => staircase::search(p.a_star_star, p.basis, p.params, opts, &p.work),
    }
    .map_err(SynthError::Staircase)
}

/// Runs the synthesis: T (checked when given, else searched), eps regions and choice, gains.
pub fn synthesise(p: &Problem, options: &ir::DesignOptions) -> Result<Design, SynthError> {
    synthesise_with(p, options, None)
}

/// [`synthesise`] with a [`Feasibility`] test for the optimised eps choice (method.md
/// section 8): the default rule then only accepts designs that pass it. When no candidate
/// passes, the best design without the test is returned and labelled as not limited (the
/// caller reports the violation). Explicit and fraction-rule eps are never altered.
///
/// Every stage charges [`Problem::work`]; when the budget runs out, the result is
/// [`SynthError::TooLarge`] whatever the stages returned.
pub fn synthesise_with(
    p: &Problem,
    options: &ir::DesignOptions,
    feasible: Option<Feasibility<'_>>,
) -> Result<Design, SynthError> {
    let result = synthesise_within(p, options, feasible);
    match p.work.exceeded() {
        Some(e) => Err(SynthError::TooLarge(e)),
        None => result,
    }
}

/// [`synthesise_with`] before the budget's verdict.
fn synthesise_within(
    p: &Problem,
    options: &ir::DesignOptions,
    feasible: Option<Feasibility<'_>>,
) -> Result<Design, SynthError> {
    let opts = SearchOptions {
        max_core_degree: options.core_degree.map(|d| d as usize),
        ..SearchOptions::default()
    };
    let (st, steps, exact) = match (&options.t, &options.epsilon) {
        (t, ir::EpsChoice::Optimise) => {
            // Rank the admissible staircases by the closed loop they allow: T fixes the
            // family of gains (unused columns get zero gain), so the search keeps a few
            // columns per row and the optimiser picks the best family.
            let candidates = match t {
                Some(t) => vec![
                    staircase::check_given(
                        p.a_star_star,
                        p.basis,
                        p.params,
                        &t.rows,
                        &opts,
                        &p.work,
                    )
                    .map_err(SynthError::Staircase)?,
                ],
                None => staircase::search_all(
                    p.a_star_star,
                    p.basis,
                    p.params,
                    &opts,
                    3,
                    MAX_RANKED,
                    &p.work,
                )
                .map_err(SynthError::Staircase)?,
            };
            let (st, steps) = optimised_design(p, &candidates, options.gain_bound, feasible)?;
            (st, steps, None)
        }
        (t, ir::EpsChoice::Explicit(values)) => {
            let st = single_staircase(p, t.as_ref(), &opts)?;
            let n_steps = st.columns.len() - 1;
            if values.len() != n_steps {
                return Err(SynthError::EpsCount {
                    expected: n_steps,
                    given: values.len(),
                });
            }
            let mut steps: Vec<Step> = Vec::new();
            for (j, (v, _)) in values.iter().enumerate() {
                let earlier: Vec<f64> = steps.iter().map(|s| s.eps).collect();
                let region = eps::region(&st, p.basis, p.params, j + 1, &earlier, &p.work);
                let e = v.to_f64();
                if !region.contains(e) {
                    return Err(SynthError::EpsOutside {
                        step: j + 1,
                        value: e,
                        region,
                    });
                }
                steps.push(Step {
                    region,
                    eps: e,
                    rule: Rule::Explicit,
                });
            }
            let ev: Vec<Rational> = values.iter().map(|(v, _)| v.clone()).collect();
            let exact = gains_exact(&st, &ev);
            (st, steps, exact)
        }
        (t, ir::EpsChoice::Fraction(theta, _)) => {
            let st = single_staircase(p, t.as_ref(), &opts)?;
            let steps = by_fraction(&st, p, *theta, Rule::Fraction(*theta))?;
            (st, steps, None)
        }
    };
    let e: Vec<f64> = steps.iter().map(|s| s.eps).collect();
    let f = match &exact {
        Some(x) => x.iter().map(|v| v.to_f64()).collect(),
        None => gains(&st, &e),
    };
    let grid = p.params.grid(p.params.per_dim_for(4096).min(257));
    let rows = st.size();
    let per_point = eps::a_star_cost(p.basis, rows) + hurwitz::abscissa_cost(rows);
    if !p.work.charge(
        Stage::EpsChoice,
        per_point.saturating_mul(grid.len() as u64),
    ) {
        // Replaced by the budget's error in `synthesise_with`.
        return Err(SynthError::EmptyRegion { step: 1 });
    }
    let (margin, margin_at) = worst_abscissa(&st, p.basis, &grid, &e);
    Ok(Design {
        staircase: st,
        steps,
        gains: f,
        gains_exact: exact,
        margin,
        margin_at,
        order: p.order,
        states: p.states.clone(),
        output: p.output.clone(),
        param_names: p.params.names.clone(),
        limit_search: if matches!(options.epsilon, ir::EpsChoice::Optimise) {
            feasible.and_then(|t| t.account())
        } else {
            None
        },
    })
}

/// Turns a synthesis error into a located diagnostic (codes E0401-E0406).
pub fn to_diagnostic(err: &SynthError, p: &Problem, options: &ir::DesignOptions) -> Diagnostic {
    let t_span = options.t.as_ref().map_or(options.span, |t| t.span);
    match err {
        SynthError::Staircase(StaircaseError::NoColumn { row, reasons }) => {
            let mut d = Diagnostic::error(
                "E0401",
                format!("no positive antisymmetric submatrix: row {row} of A** T has no admissible column"),
            )
            .with_primary(p.span, "robust tracking could not be established for this model");
            for r in reasons {
                d = d.with_note(r.clone());
            }
            // Suggest only what the search has not tried (issue 14 item 10): every core
            // degree up to N - 1 is tried unless `core degree` keeps it lower.
            let highest = p.a_star_star.size.saturating_sub(2) as u32;
            d.with_help(match options.core_degree {
                Some(k) if k < highest => format!(
                    "check the interval of each uncertain parameter, allow a higher `core degree` \
                     (this spec keeps it at most {k}; up to {highest} is possible), or give a T \
                     in the design block"
                ),
                _ => "check the interval of each uncertain parameter, or give a T in the design \
                      block (the search tried every core degree, with columns of small integers)"
                    .to_string(),
            })
        }
        SynthError::Staircase(StaircaseError::GivenShape {
            expected,
            rows,
            cols,
        }) => Diagnostic::error(
            "E0402",
            format!("T must be {expected} x {expected} (N + 1 with N = n + r), this one is {rows} x {cols}"),
        )
        .with_primary(t_span, "wrong shape"),
        SynthError::Staircase(StaircaseError::GivenSingular) => {
            Diagnostic::error("E0403", "the given T is singular").with_primary(t_span, "not invertible")
        }
        SynthError::Staircase(StaircaseError::GivenNoColumn { row, reasons }) => {
            let mut d = Diagnostic::error(
                "E0404",
                format!("the given T gives no staircase: row {row} of A** T has no admissible column"),
            )
            .with_primary(t_span, "this T");
            for r in reasons {
                d = d.with_note(r.clone());
            }
            d.with_help("remove T to let robc search for one")
        }
        SynthError::EpsCount { expected, given } => {
            let span = match &options.epsilon {
                ir::EpsChoice::Explicit(v) if !v.is_empty() => v[0].1.to(v[v.len() - 1].1),
                _ => options.span,
            };
            Diagnostic::error(
                "E0405",
                format!("the staircase has {expected} eps steps but {given} values are given"),
            )
            .with_primary(span, format!("expected {expected} values"))
        }
        SynthError::EpsOutside {
            step,
            value,
            region,
        } => {
            let span = match &options.epsilon {
                ir::EpsChoice::Explicit(v) => v.get(step - 1).map_or(options.span, |x| x.1),
                _ => options.span,
            };
            Diagnostic::error(
                "E0406",
                format!(
                    "eps_{step} = {} is outside its admissible region {}",
                    significant(*value, 8),
                    region.display()
                ),
            )
            .with_primary(span, format!("admissible: {}", region.display()))
            .with_help("choose a value inside the region, or leave epsilon out to let robc choose")
        }
        SynthError::GainBound { bound, needed } => Diagnostic::error(
            "E0409",
            format!(
                "no admissible design found keeps every |gain| <= {}: the best one needs {}",
                significant(*bound, 6),
                significant(*needed, 6)
            ),
        )
        .with_primary(options.span, "in this design")
        .with_help("raise `gain bound`, or give the epsilons explicitly"),
        SynthError::EmptyRegion { step } => Diagnostic::error(
            "E0407",
            format!("eps step {step} has no admissible value on Q"),
        )
        .with_primary(options.span, "no eps found"),
        SynthError::TooLarge(e) => {
            let varying = (0..p.params.dim())
                .filter(|&i| p.params.lo[i] != p.params.hi[i])
                .count();
            Diagnostic::error("E0410", "the design search grows too large for this model")
                .with_primary(options.span, "no design within the budget")
                .with_note(format!(
                    "{} asked for more work than the synthesis may spend: it would have \
                     reached {:.2e} operations (robc's estimate), and the limit is {:.2e}",
                    work::Stage::describe(e.stage),
                    e.reached as f64,
                    e.limit as f64
                ))
                .with_note(format!(
                    "the closed loop has order N = {}, A** is written over {} functions of \
                     the parameters, and {varying} of the {} uncertain parameters vary",
                    p.a_star_star.size.saturating_sub(1),
                    p.basis.len(),
                    p.params.dim()
                ))
                .with_help(
                    "give T and the epsilons (`epsilon = fraction` or a list) to skip the \
                     searches, declare fewer varying parameters (a parameter whose interval \
                     is one point costs nothing), or use a lower reference order",
                )
        }
    }
}

fn integral_term(k: usize, e: &str) -> String {
    match k {
        1 => format!("int_0^t ({e}) dt"),
        _ => format!("int^{k} ({e})"),
    }
}

/// The control law in original coordinates, like the paper's (27):
/// `u = sum_i f_1,i I^(r-i+1)[e] + f_2 x` (method.md section 2).
pub fn control_law(d: &Design) -> String {
    let e = format!("{} - {}_ref", d.output, d.output);
    let mut terms = Vec::new();
    for (i, g) in d.gains.iter().enumerate() {
        let what = if i < d.order {
            integral_term(d.order - i, &e)
        } else {
            d.states[i - d.order].clone()
        };
        terms.push((significant(*g, 6), what));
    }
    let mut s = String::from("u =");
    for (i, (g, w)) in terms.iter().enumerate() {
        let (sign, mag) = match g.strip_prefix('-') {
            Some(m) => ("-", m.to_string()),
            None => ("+", g.clone()),
        };
        if i == 0 {
            s.push_str(&format!(
                " {}{mag} * {w}",
                if sign == "-" { "-" } else { "" }
            ));
        } else {
            s.push_str(&format!(" {sign} {mag} * {w}"));
        }
    }
    s
}

/// The human report section of the synthesis.
pub fn report(d: &Design) -> String {
    let st = &d.staircase;
    let mut out = String::new();
    out.push_str(&format!(
        "T ({}):\n",
        if st.given {
            "given, checked"
        } else {
            "found by search"
        }
    ));
    for row in &st.t {
        let r: Vec<String> = row.iter().map(|x| format!("{x:>3}")).collect();
        out.push_str(&format!("  [{}]\n", r.join(", ")));
    }
    out.push_str(&format!(
        "staircase columns of A** T: {:?} (core of degree {})\n",
        st.staircase_columns(),
        st.core_degree
    ));
    for (k, c) in st.columns.iter().enumerate() {
        let proofs: Vec<String> = c
            .conditions
            .iter()
            .map(|x| match &x.outcome {
                positivity::Positivity::Proven { boxes } => {
                    format!(
                        "{} > 0 proven ({})",
                        x.what,
                        crate::verify::plural(*boxes, "box")
                    )
                }
                other => format!("{}: {other:?}", x.what),
            })
            .collect();
        out.push_str(&format!(
            "  A* column {k} = column {} of A** T: {}\n",
            c.t_column,
            proofs.join("; ")
        ));
    }
    for (j, s) in d.steps.iter().enumerate() {
        out.push_str(&format!(
            "step {}: eps_{} in {}; chosen {} ({})\n",
            j + 1,
            j + 1,
            s.region.display(),
            significant(s.eps, 6),
            s.rule.describe()
        ));
    }
    if let Some(account) = &d.limit_search {
        out.push_str(&format!("{account}\n"));
    }
    let g: Vec<String> = d.gains.iter().map(|x| significant(*x, 6)).collect();
    out.push_str(&format!("gains f = [{}]\n", g.join(", ")));
    out.push_str(&format!("{}\n", control_law(d)));
    let at: Vec<String> = d
        .param_names
        .iter()
        .zip(&d.margin_at)
        .map(|(n, v)| format!("{n} = {}", significant(*v, 6)))
        .collect();
    out.push_str(&format!(
        "margin (grid estimate): worst spectral abscissa {} at {}\n",
        significant(d.margin, 4),
        at.join(", ")
    ));
    out
}

/// The synthesis fields of `--emit json` (issue 4 item 6): "t", "staircase_columns",
/// "eps_regions", "eps", "gains", plus "core_degree", "eps_rules" and "margin".
pub fn to_json(d: &Design) -> serde_json::Value {
    crate::view::to_value(&view(d))
}

/// The design as the view of its JSON fields ([`to_json`]).
pub fn view(d: &Design) -> crate::view::Synthesis {
    crate::view::Synthesis {
        t: d.staircase
            .t
            .iter()
            .map(|r| r.iter().map(|x| x.to_f64()).collect())
            .collect(),
        staircase_columns: d.staircase.staircase_columns(),
        core_degree: d.staircase.core_degree,
        eps_regions: d
            .steps
            .iter()
            .map(|s| {
                s.region
                    .intervals
                    .iter()
                    .map(|(lo, hi)| (lo.value, hi.value.is_finite().then_some(hi.value)))
                    .collect()
            })
            .collect(),
        eps: d.steps.iter().map(|s| s.eps).collect(),
        eps_rules: d.steps.iter().map(|s| s.rule.describe()).collect(),
        gains: d.gains.clone(),
        gains_exact: d
            .gains_exact
            .as_ref()
            .map(|g| g.iter().map(|x| x.to_string()).collect()),
        control_law: control_law(d),
        margin: crate::view::Margin {
            worst_spectral_abscissa: d.margin,
            at: crate::view::point(&d.param_names, &d.margin_at),
        },
        limit_search: d.limit_search.clone(),
    }
}

/// The synthesis stage of the pipeline: designs a gain for a checked spec from its
/// derivation (method.md sections 4, 5 and 8); errors are located diagnostics (E04xx).
pub fn design(spec: &ir::Spec, d: &crate::derive::Derivation) -> Result<Design, Vec<Diagnostic>> {
    design_with(spec, d, None)
}

/// [`design`] with a [`Feasibility`] test for the optimised eps choice (see
/// [`synthesise_with`]).
pub fn design_with(
    spec: &ir::Spec,
    d: &crate::derive::Derivation,
    feasible: Option<Feasibility<'_>>,
) -> Result<Design, Vec<Diagnostic>> {
    let Some(basis) = from_derive::DerivedBasis::new(d) else {
        return Err(vec![
            Diagnostic::error(
                "E0401",
                "the basis functions of A** could not be compiled for the staircase search",
            )
            .with_primary(spec.design.span, "no design"),
        ]);
    };
    let a = from_derive::coefficient_matrix(d);
    let params = d.param_box();
    let p = Problem {
        a_star_star: &a,
        basis: &basis,
        params: &params,
        order: d.r,
        states: d.states.clone(),
        output: spec.model.output.name.clone(),
        span: spec.design.span,
        work: Default::default(),
    };
    synthesise_with(&p, &spec.design, feasible)
        .map(|mut design| {
            // The margin's worst point lies in Q as the spec states it.
            d.clamp_into_q(&mut design.margin_at);
            design
        })
        .map_err(|e| {
            let mut diag = to_diagnostic(&e, &p, &spec.design);
            if matches!(
                e,
                SynthError::Staircase(
                    StaircaseError::NoColumn { .. } | StaircaseError::GivenNoColumn { .. }
                ) | SynthError::EmptyRegion { .. }
            ) {
                // The structural reason first: it explains the notes of the search below it.
                if let Some(note) = unstabilisable_note(d) {
                    diag.notes.insert(0, note);
                    diag.help = Some(
                    "no T or eps can help while such a mode exists: change the model (its input \
                     or its output) or narrow the interval of the uncertain parameters"
                        .into(),
                );
                }
            }
            vec![diag]
        })
}

/// A note for a failed design: the points of Q (the nominal point and a grid: 5 values
/// per parameter up to three parameters, the corners up to six; when none of them shows
/// one, the points between them where the pair loses controllability, see
/// [`stabilisable::controllability_losses`]) where (A~(q), b~(q)) has a mode that no gain
/// can move and that is not stable, so that no fixed gain can stabilise the loop.
fn unstabilisable_note(d: &crate::derive::Derivation) -> Option<String> {
    let n = d.big_n();
    let levels: usize = match d.uncertain.len() {
        0..=3 => 5,
        4..=6 => 2,
        _ => 0,
    };
    // The grid exactly: the lines of the search below pass through its points.
    let mut exact_points: Vec<Vec<Rational>> =
        vec![d.uncertain.iter().map(|p| p.nominal.clone()).collect()];
    if levels > 0 {
        let count = levels.pow(d.uncertain.len() as u32);
        for index in 0..count {
            let mut rest = index;
            let q: Vec<Rational> = d
                .uncertain
                .iter()
                .map(|p| {
                    let level = rest % levels;
                    rest /= levels;
                    let step = Rational::new(level as i64, (levels - 1) as i64);
                    &p.min + &(&(&p.max - &p.min) * &step)
                })
                .collect();
            exact_points.push(q);
        }
    }
    let test = |points: &[stabilisable::Loss]| {
        let mut bad = Vec::new();
        for stabilisable::Loss { q, pair } in points {
            let (a, b) = pair.clone().unwrap_or_else(|| d.a_tilde_at(q));
            let modes = stabilisable::unstabilisable_modes(&a, &b, n);
            if !modes.is_empty() {
                bad.push((q.clone(), modes, stabilisable::input_vanishes(&a, &b)));
            }
        }
        bad
    };
    let grid: Vec<stabilisable::Loss> = exact_points
        .iter()
        .map(|q| stabilisable::Loss {
            q: q.iter().map(Rational::to_f64).collect(),
            pair: None,
        })
        .collect();
    let mut bad = test(&grid);
    let between = bad.is_empty();
    let mut method = stabilisable::Method::Exact;
    if between {
        // Where the pair loses controllability between the grid's points (issue 14 item
        // 10): along the axis lines through the nominal point (and, up to three parameters,
        // through every grid point), exactly where the dependence is polynomial.
        let (lo, hi): (Vec<Rational>, Vec<Rational>) = d
            .uncertain
            .iter()
            .map(|p| (p.min.clone(), p.max.clone()))
            .unzip();
        let bases = if d.uncertain.len() <= 3 {
            &exact_points[..]
        } else {
            &exact_points[..1]
        };
        // One line per axis and position of the other coordinates.
        let mut lines: Vec<stabilisable::Line> = Vec::new();
        for base in bases {
            for axis in 0..base.len() {
                let line = stabilisable::Line {
                    base: base.clone(),
                    axis,
                };
                let same = |l: &stabilisable::Line| {
                    l.axis == axis
                        && l.base
                            .iter()
                            .enumerate()
                            .all(|(k, v)| k == axis || *v == base[k])
                };
                if !lines.iter().any(same) {
                    lines.push(line);
                }
            }
        }
        let at = |q: &[f64]| d.a_tilde_at(q);
        let over = |q: &[Interval]| d.a_tilde_eval.eval_interval(q).ok();
        let pair = stabilisable::Pair {
            a: &d.numeric.a_tilde,
            b: &d.numeric.b_tilde,
            params: &d.params,
            at: &at,
            over: &over,
            n,
            lo: &lo,
            hi: &hi,
        };
        let (losses, how) = stabilisable::controllability_losses(&pair, &lines);
        method = how;
        bad = test(&losses);
    }
    let (q, modes_at, no_input) = bad.first()?;
    let at: Vec<String> = d
        .uncertain
        .iter()
        .zip(q)
        .map(|(p, v)| format!("{} = {}", p.name, significant(*v, 6)))
        .collect();
    let count = modes_at.len();
    // Repeated modes once, with their multiplicity ("s = 0 (twice)").
    let mut modes: Vec<(String, usize)> = Vec::new();
    for m in modes_at.iter().map(|s| stabilisable::describe_mode(*s)) {
        match modes.last_mut() {
            Some((last, k)) if *last == m => *k += 1,
            _ => modes.push((m, 1)),
        }
    }
    let modes: Vec<String> = modes
        .into_iter()
        .map(|(m, k)| match k {
            1 => m,
            2 => format!("{m} (twice)"),
            k => format!("{m} ({k} times)"),
        })
        .collect();
    let mut note = format!(
        "at {}, the input cannot move the mode{} {} of the plant with its {}: {} uncontrollable \
         and not stable, so no fixed gain stabilises the loop there",
        at.join(", "),
        if count > 1 { "s" } else { "" },
        modes.join(", "),
        if d.r > 1 {
            format!("{} integrators", d.r)
        } else {
            "integrator".to_string()
        },
        if count > 1 { "they are" } else { "it is" },
    );
    if between {
        note.push_str(match method {
            stabilisable::Method::Exact => {
                " (found between the points of the sample grid, as an exact root of the \
                 controllability determinant of (A~, b~)"
            }
            stabilisable::Method::Interval | stabilisable::Method::Sampled => {
                " (found between the points of the sample grid, where the controllability \
                 determinant of (A~, b~) vanishes"
            }
        });
        if bad.len() > 1 {
            note.push_str(&format!("; and at {} more such points", bad.len() - 1));
        }
        note.push(')');
    } else if bad.len() > 1 {
        note.push_str(&format!(
            " (the same at {} more of the {} points tested: the nominal point and a grid of Q)",
            bad.len() - 1,
            grid.len()
        ));
    }
    if *no_input {
        note.push_str("; the input has no effect there at all: its gain b(q) vanishes");
    } else if modes_at.iter().any(|s| stabilisable::at_origin(*s)) {
        note.push_str(
            "; an uncontrollable mode at s = 0 usually means a plant zero at s = 0, which \
             cancels the integral action",
        );
    }
    Some(note)
}

#[cfg(test)]
pub(crate) mod tests;
