//! Synthesis (method.md sections 4, 5 and 8): consumes A** over a function basis with the
//! box Q and the spec's design options, produces a [`Design`]: an invertible T whose A** T
//! contains a positive antisymmetric staircase A* (proven on Q), the admissible region of
//! every eps step, the chosen epsilons with the rule that chose each, and the gains
//! [1, f] = T f~ / (T f~)_0 with the control law in original coordinates.
//!
//! The maths is reached through small interfaces ([`basis::FunctionBasis`],
//! [`basis::CoefficientMatrix`]) so that the derivation adapter is thin. Verification lives
//! in `verify` and shares no code path with this module.

pub mod basis;
pub mod eps;
pub mod from_derive;
pub mod hurwitz;
pub mod linalg;
pub mod positivity;
pub mod stabilisable;
pub mod staircase;

use crate::diag::{Diagnostic, Span};
use crate::ir;
use basis::{CoefficientMatrix, FunctionBasis, ParamBox};
use eps::Region;
use num_rational::BigRational;
use num_traits::{ToPrimitive, Zero};
use staircase::{SearchOptions, Staircase, StaircaseError};

/// Formats `x` with `digits` significant digits, without trailing zeros.
pub fn sig(x: f64, digits: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return if x == 0.0 { "0".into() } else { format!("{x}") };
    }
    let mag = x.abs().log10().floor() as i32;
    let decimals = (digits as i32 - 1 - mag).max(0) as usize;
    if !(-5..=15).contains(&mag) {
        return format!("{:.*e}", digits.saturating_sub(1), x);
    }
    let s = format!("{:.*}", decimals, x);
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" { "0".into() } else { s }
}

/// What synthesis needs besides the design options: A** over its basis, Q, and names.
pub struct Problem<'a> {
    pub a_star_star: &'a CoefficientMatrix,
    pub basis: &'a dyn FunctionBasis,
    pub params: &'a ParamBox,
    /// Reference order r.
    pub order: usize,
    /// Names of the n plant states (gain coordinates after the r integral gains).
    pub states: Vec<String>,
    /// Name of the tracked output (for printing the control law).
    pub output: String,
    /// Where to point "no T found" errors (the design block or the model).
    pub span: Span,
}

/// A test of a candidate gain vector (x~ coordinates, as [`Design::gains`]) against limits
/// that synthesis cannot see, e.g. a scenario's actuator position and rate limits checked by
/// simulation (method.md section 8). The pipeline builds it (from `sim`); synthesis only
/// calls it. `true` means the gains respect every limit.
pub type Feasibility<'a> = &'a dyn Fn(&[f64]) -> bool;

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
    Optimised { gain_bound: f64, limits: bool },
    /// [`Rule::Optimised`] under a [`Feasibility`] test the caller names: `constraint` says
    /// what the test required (the pipeline relabels the steps when its test is more than
    /// the scenarios' actuator limits, e.g. the sampled loop stable at the controller's rate).
    Constrained { gain_bound: f64, constraint: String },
}

impl Rule {
    pub fn describe(&self) -> String {
        match self {
            Rule::Explicit => "explicit (spec)".into(),
            Rule::Fraction(t) => format!("fraction rule, theta = {}", sig(*t, 6)),
            Rule::Optimised { gain_bound, limits } => format!(
                "optimised: max worst-case decay rate, |gain| <= {}{}",
                sig(*gain_bound, 6),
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
                sig(*gain_bound, 6)
            ),
        }
    }
}

/// One eps step: its admissible region over Q, the value chosen, and why.
#[derive(Clone, Debug)]
pub struct Step {
    pub region: Region,
    pub eps: f64,
    pub rule: Rule,
}

/// A finished synthesis.
#[derive(Clone, Debug)]
pub struct Design {
    pub staircase: Staircase,
    /// Steps 1..K-1, step 1 first.
    pub steps: Vec<Step>,
    /// The gains f_1..f_N in x~ coordinates (the r integral gains first).
    pub gains: Vec<f64>,
    /// The gains exactly, when every eps was given exactly.
    pub gains_exact: Option<Vec<BigRational>>,
    /// Worst spectral abscissa of A** [1, f] over a grid of Q (an estimate; `verify`
    /// proves) and where.
    pub margin: f64,
    pub margin_at: Vec<f64>,
    pub order: usize,
    pub states: Vec<String>,
    pub output: String,
    pub param_names: Vec<String>,
}

impl Design {
    pub fn eps(&self) -> Vec<f64> {
        self.steps.iter().map(|s| s.eps).collect()
    }
}

/// Everything that can stop synthesis, before it becomes a located [`Diagnostic`].
#[derive(Clone, Debug)]
pub enum SynthError {
    Staircase(StaircaseError),
    /// The spec gives a different number of eps values than the staircase has steps.
    EpsCount {
        expected: usize,
        given: usize,
    },
    /// A given eps is outside its admissible region (step is 1-based).
    EpsOutside {
        step: usize,
        value: f64,
        region: Region,
    },
    /// A step has no admissible eps at all on Q (step is 1-based).
    EmptyRegion {
        step: usize,
    },
    /// The spec's `gain bound` cannot be met; `needed` is the largest |gain| of the best
    /// design robc found.
    GainBound {
        bound: f64,
        needed: f64,
    },
}

fn fraction_pick(region: &Region, theta: f64) -> Option<f64> {
    if let Some((_, hi)) = region.from_zero() {
        return Some(if hi.value.is_finite() {
            theta * hi.value
        } else {
            1.0
        });
    }
    let (lo, hi) = region.intervals.first()?;
    Some(if hi.value.is_finite() {
        lo.value + theta * (hi.value - lo.value)
    } else {
        lo.value * (1.0 + theta) + theta
    })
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
    let size = st.size();
    let mut f_tilde = vec![0.0; size];
    for (c, t) in st.columns.iter().zip(tau(eps)) {
        f_tilde[c.t_column] = t;
    }
    let v: Vec<f64> =
        st.t.iter()
            .map(|row| {
                row.iter()
                    .zip(&f_tilde)
                    .map(|(a, b)| a.to_f64().unwrap_or(f64::NAN) * b)
                    .sum()
            })
            .collect();
    v[1..].iter().map(|x| x / v[0]).collect()
}

/// The same gains exactly for exact epsilons.
pub fn gains_exact(st: &Staircase, eps: &[BigRational]) -> Option<Vec<BigRational>> {
    let size = st.size();
    let k = eps.len() + 1;
    let mut f_tilde = vec![BigRational::zero(); size];
    for (c, col) in st.columns.iter().enumerate() {
        let idx = k - 1 - c;
        f_tilde[col.t_column] = if idx == 0 {
            BigRational::from_integer(1.into())
        } else {
            eps[idx - 1].clone()
        };
    }
    let v: Vec<BigRational> =
        st.t.iter()
            .map(|row| {
                row.iter()
                    .zip(&f_tilde)
                    .fold(BigRational::zero(), |acc, (a, b)| acc + a * b)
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
    let mut worst = (f64::NEG_INFINITY, Vec::new());
    for q in grid {
        let sa = hurwitz::spectral_abscissa(&closed_loop_at(st, basis, q, eps));
        if sa > worst.0 || worst.1.is_empty() {
            worst = (sa, q.clone());
        }
    }
    worst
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
        let region = eps::region(st, p.basis, p.params, j, &earlier);
        let eps = fraction_pick(&region, theta).ok_or(SynthError::EmptyRegion { step: j })?;
        steps.push(Step {
            region,
            eps,
            rule: rule.clone(),
        });
    }
    Ok(steps)
}

/// The optimised default (method.md section 8): from the fraction rule (theta = 1/4),
/// Nelder–Mead over log eps minimising the worst spectral abscissa over a grid of Q, with
/// every intermediate step Hurwitz on the grid and every |gain| within `bound`. With a
/// `feasible` test, a candidate that fails it is infeasible too; the test (a simulation) is
/// only run for a candidate that would improve on the best feasible value found so far, so
/// most iterations cost no simulation. Returns the steps and whether they respect the bound
/// (and pass the test).
fn optimised(
    st: &Staircase,
    p: &Problem,
    start: Vec<Step>,
    bound: f64,
    feasible: Option<Feasibility<'_>>,
) -> (Vec<Step>, bool) {
    let rule = Rule::Optimised {
        gain_bound: bound,
        limits: feasible.is_some(),
    };
    let relabel = |steps: Vec<Step>| -> Vec<Step> {
        steps
            .into_iter()
            .map(|s| Step {
                rule: rule.clone(),
                ..s
            })
            .collect()
    };
    let e0: Vec<f64> = start.iter().map(|s| s.eps).collect();
    let passes = |g: &[f64]| feasible.is_none_or(|f| f(g));
    let start_ok = max_abs(&gains(st, &e0)) <= bound * (1.0 + 1e-9) && passes(&gains(st, &e0));
    if start.is_empty() {
        return (start, start_ok);
    }
    // The best objective value of a candidate that passed `feasible`.
    let best_feasible = std::cell::Cell::new(f64::INFINITY);
    let grid = coarse_grid(p.params);
    let a_grid: Vec<eps::AStarAt> = grid
        .iter()
        .map(|q| eps::a_star_at(st, p.basis, q))
        .collect();
    let k = st.columns.len();
    let x0: Vec<f64> = e0.iter().map(|v| v.ln()).collect();
    let objective = |x: &[f64]| -> f64 {
        // Stay within EPS_DECADES decades of the start: far smaller epsilons make
        // degenerate, numerically marginal designs that no proof can certify.
        let far = x
            .iter()
            .zip(&x0)
            .map(|(a, b)| ((a - b).abs() - EPS_DECADES * std::f64::consts::LN_10).max(0.0))
            .sum::<f64>();
        if far > 0.0 {
            return 1e9 + far;
        }
        let e: Vec<f64> = x.iter().map(|v| v.exp()).collect();
        if e.iter().any(|v| !v.is_finite() || *v <= 0.0) {
            return 1e12;
        }
        let g = max_abs(&gains(st, &e));
        let over = (g / bound - 1.0).max(0.0);
        let mut worst = f64::NEG_INFINITY;
        let mut violations = 0usize;
        for a in &a_grid {
            for j in 1..k {
                let (lead, rest) = eps::step_polynomial(a, j, &e[..j - 1]);
                let c: Vec<f64> = lead
                    .iter()
                    .zip(&rest)
                    .map(|(l, r)| e[j - 1] * l + r)
                    .collect();
                if !hurwitz::is_hurwitz(&c) {
                    violations += 1;
                }
            }
            let t = tau(&e);
            let rows = a.cols[0].len();
            let c: Vec<f64> = (0..rows)
                .map(|r| a.cols.iter().zip(&t).map(|(col, w)| col[r] * w).sum())
                .collect();
            worst = worst.max(hurwitz::spectral_abscissa(&c));
        }
        if violations > 0 || over > 0.0 {
            return 1e6 + violations as f64 + 1e3 * over;
        }
        if let Some(f) = feasible
            && worst < best_feasible.get()
        {
            if !f(&gains(st, &e)) {
                // Infeasible, but ranked by its decay rate so the simplex still moves.
                return 1e5 + worst;
            }
            best_feasible.set(worst);
        }
        worst
    };
    let f0 = objective(&x0);
    let step = vec![0.7; x0.len()];
    let best = eps::nelder_mead(&x0, &step, 300, &objective)
        .filter(|(_, v)| *v < f0.min(1e6))
        .map(|(x, _)| x.iter().map(|v| v.exp()).collect::<Vec<f64>>());
    if let Some(e) = best {
        // Recompute every region for the optimised sequence and keep it only if each eps
        // lies inside its own region.
        let mut steps = Vec::new();
        for j in 1..k {
            let region = eps::region(st, p.basis, p.params, j, &e[..j - 1]);
            if !region.contains(e[j - 1]) {
                break;
            }
            steps.push(Step {
                region,
                eps: e[j - 1],
                rule: rule.clone(),
            });
        }
        if steps.len() == k - 1 && passes(&gains(st, &e)) {
            return (steps, true);
        }
    }
    // The starting design is kept (its eps are inside their regions by construction).
    (relabel(start), start_ok)
}

/// The optimised design of every candidate staircase (with the `feasible` test, if any), and
/// the one with the smallest worst-case spectral abscissa on the coarse grid.
fn best_optimised(
    p: &Problem,
    starts: &[(Staircase, Vec<Step>)],
    bound: f64,
    feasible: Option<Feasibility<'_>>,
) -> Option<(f64, Staircase, Vec<Step>)> {
    let mut best: Option<(f64, Staircase, Vec<Step>)> = None;
    for (st, start) in starts {
        let (steps, ok) = optimised(st, p, start.clone(), bound, feasible);
        if !ok {
            continue;
        }
        let e: Vec<f64> = steps.iter().map(|s| s.eps).collect();
        let (m, _) = worst_abscissa(st, p.basis, &coarse_grid(p.params), &e);
        if best.as_ref().is_none_or(|(bm, _, _)| m < *bm) {
            best = Some((m, st.clone(), steps));
        }
    }
    best
}

/// The optimised choice under a [`Feasibility`] test. The unconstrained optimum is kept
/// (relabelled) when it already passes; otherwise the staircases are optimised again with
/// the test inside the objective. When nothing passes, the unconstrained optimum stays,
/// labelled as not limited, so the report shows the violation.
fn limited_optimum(
    p: &Problem,
    starts: &[(Staircase, Vec<Step>)],
    bound: f64,
    feasible: Feasibility<'_>,
    free: Option<(f64, Staircase, Vec<Step>)>,
) -> Option<(f64, Staircase, Vec<Step>)> {
    let label = |steps: Vec<Step>| -> Vec<Step> {
        steps
            .into_iter()
            .map(|s| Step {
                rule: Rule::Optimised {
                    gain_bound: bound,
                    limits: true,
                },
                ..s
            })
            .collect()
    };
    if let Some((m, st, steps)) = &free {
        let e: Vec<f64> = steps.iter().map(|s| s.eps).collect();
        if feasible(&gains(st, &e)) {
            return Some((*m, st.clone(), label(steps.clone())));
        }
    }
    // Each test is a simulation: remember the gains that passed (the optimiser re-checks
    // its result) and stop testing after MAX_LIMIT_TESTS, counting as infeasible, so a
    // spec whose limits no design meets costs a bounded time.
    let passed = std::cell::RefCell::new(Vec::<Vec<f64>>::new());
    let tests = std::cell::Cell::new(0usize);
    let budgeted = |g: &[f64]| -> bool {
        if passed.borrow().iter().any(|p| p.as_slice() == g) {
            return true;
        }
        if tests.get() >= MAX_LIMIT_TESTS {
            return false;
        }
        tests.set(tests.get() + 1);
        let ok = feasible(g);
        if ok {
            passed.borrow_mut().push(g.to_vec());
        }
        ok
    };
    best_optimised(p, starts, bound, Some(&budgeted)).or(free)
}

/// The fraction-rule design that starts the optimiser (theta = 1/4).
fn start_design(st: &Staircase, p: &Problem) -> Result<Vec<Step>, SynthError> {
    by_fraction(st, p, 0.25, Rule::Fraction(0.25))
}

fn largest_gain(st: &Staircase, steps: &[Step]) -> f64 {
    let e: Vec<f64> = steps.iter().map(|s| s.eps).collect();
    max_abs(&gains(st, &e))
}

/// How far (in decades) the optimiser may move each eps from the fraction-rule start.
const EPS_DECADES: f64 = 3.0;

/// The default gain bound is this many times the smallest largest-|gain| among the
/// fraction-rule designs (method.md section 8: no gain larger than needed, one decade of
/// headroom for the optimiser to trade gain for decay rate).
const DEFAULT_BOUND_FACTOR: f64 = 10.0;

/// How many limit tests (simulations) the optimised rule may run under a [`Feasibility`]
/// test; the F-16 of examples/f16_auto.rt needs about 400.
const MAX_LIMIT_TESTS: usize = 1500;

/// How many admissible staircases the optimised rule ranks.
const MAX_RANKED: usize = 27;

fn coarse_grid(params: &ParamBox) -> Vec<Vec<f64>> {
    params.grid(params.per_dim_for(64).min(17))
}

/// Runs the synthesis: T (checked when given, else searched), eps regions and choice, gains.
pub fn synthesise(p: &Problem, options: &ir::Design) -> Result<Design, SynthError> {
    synthesise_with(p, options, None)
}

/// [`synthesise`] with a [`Feasibility`] test for the optimised eps choice (method.md
/// section 8): the default rule then only accepts designs that pass it. When no candidate
/// passes, the best design without the test is returned and labelled as not limited (the
/// caller reports the violation). Explicit and fraction-rule eps are never altered.
pub fn synthesise_with(
    p: &Problem,
    options: &ir::Design,
    feasible: Option<Feasibility<'_>>,
) -> Result<Design, SynthError> {
    let opts = SearchOptions {
        max_core_degree: options.core_degree.map(|d| d as usize),
        ..SearchOptions::default()
    };
    let mut chosen_steps: Option<Vec<Step>> = None;
    let st = match (&options.t, &options.epsilon) {
        (Some(t), _) => staircase::check_given(p.a_star_star, p.basis, p.params, &t.rows, &opts)
            .map_err(SynthError::Staircase)?,
        (None, ir::EpsChoice::Optimise) => {
            // Rank the admissible staircases by the closed loop they allow: T fixes the
            // family of gains (unused columns get zero gain), so the search keeps a few
            // columns per row and the optimiser picks the best family.
            let all = staircase::search_all(p.a_star_star, p.basis, p.params, &opts, 3)
                .map_err(SynthError::Staircase)?;
            let starts: Vec<(Staircase, Vec<Step>)> = all
                .into_iter()
                .take(MAX_RANKED)
                .filter_map(|st| start_design(&st, p).ok().map(|s| (st, s)))
                .collect();
            // Default bound: DEFAULT_BOUND_FACTOR times the smallest largest-|gain| among
            // the fraction-rule designs of the candidate staircases.
            let bound = options.gain_bound.unwrap_or_else(|| {
                DEFAULT_BOUND_FACTOR
                    * starts
                        .iter()
                        .map(|(st, s)| largest_gain(st, s))
                        .fold(f64::INFINITY, f64::min)
            });
            let mut best = best_optimised(p, &starts, bound, None);
            if let Some(f) = feasible {
                best = limited_optimum(p, &starts, bound, f, best);
            }
            match best {
                Some((_, st, steps)) => {
                    chosen_steps = Some(steps);
                    st
                }
                None => staircase::search(p.a_star_star, p.basis, p.params, &opts)
                    .map_err(SynthError::Staircase)?,
            }
        }
        (None, _) => staircase::search(p.a_star_star, p.basis, p.params, &opts)
            .map_err(SynthError::Staircase)?,
    };
    let n_steps = st.columns.len() - 1;
    let mut exact = None;
    let steps = match &options.epsilon {
        ir::EpsChoice::Explicit(values) => {
            if values.len() != n_steps {
                return Err(SynthError::EpsCount {
                    expected: n_steps,
                    given: values.len(),
                });
            }
            let mut steps: Vec<Step> = Vec::new();
            for (j, (v, _)) in values.iter().enumerate() {
                let earlier: Vec<f64> = steps.iter().map(|s| s.eps).collect();
                let region = eps::region(&st, p.basis, p.params, j + 1, &earlier);
                let e = v.to_f64().unwrap_or(f64::NAN);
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
            let ev: Vec<BigRational> = values.iter().map(|(v, _)| v.clone()).collect();
            exact = gains_exact(&st, &ev);
            steps
        }
        ir::EpsChoice::Fraction(theta, _) => by_fraction(&st, p, *theta, Rule::Fraction(*theta))?,
        ir::EpsChoice::Optimise => match chosen_steps {
            Some(steps) => steps,
            None => {
                let start = start_design(&st, p)?;
                let bound = options
                    .gain_bound
                    .unwrap_or_else(|| DEFAULT_BOUND_FACTOR * largest_gain(&st, &start));
                let (mut steps, mut ok) = (Vec::new(), false);
                if let Some(f) = feasible {
                    (steps, ok) = optimised(&st, p, start.clone(), bound, Some(f));
                }
                if !ok {
                    (steps, ok) = optimised(&st, p, start, bound, None);
                }
                if !ok {
                    return Err(SynthError::GainBound {
                        bound,
                        needed: largest_gain(&st, &steps),
                    });
                }
                steps
            }
        },
    };
    let e: Vec<f64> = steps.iter().map(|s| s.eps).collect();
    let f = match &exact {
        Some(x) => x.iter().map(|v| v.to_f64().unwrap_or(f64::NAN)).collect(),
        None => gains(&st, &e),
    };
    let grid = p.params.grid(p.params.per_dim_for(4096).min(257));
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
    })
}

/// Turns a synthesis error into a located diagnostic (codes E0401-E0406).
pub fn to_diagnostic(err: &SynthError, p: &Problem, options: &ir::Design) -> Diagnostic {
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
            d.with_help(
                "check the interval of each uncertain parameter, allow a higher `core degree`, \
                 or give a T in the design block",
            )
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
                    sig(*value, 8),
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
                sig(*bound, 6),
                sig(*needed, 6)
            ),
        )
        .with_primary(options.span, "in this design")
        .with_help("raise `gain bound`, or give the epsilons explicitly"),
        SynthError::EmptyRegion { step } => Diagnostic::error(
            "E0407",
            format!("eps step {step} has no admissible value on Q"),
        )
        .with_primary(options.span, "no eps found"),
    }
}

fn integral_term(k: usize, e: &str) -> String {
    match k {
        1 => format!("int_0^t ({e}) dt"),
        _ => format!("int^{k} ({e})"),
    }
}

/// The control law in original coordinates, like the paper's (27):
/// u = sum_i f_1,i I^(r-i+1)[e] + f_2 x (method.md section 2).
pub fn control_law(d: &Design) -> String {
    let e = format!("{} - {}_ref", d.output, d.output);
    let mut terms = Vec::new();
    for (i, g) in d.gains.iter().enumerate() {
        let what = if i < d.order {
            integral_term(d.order - i, &e)
        } else {
            d.states[i - d.order].clone()
        };
        terms.push((sig(*g, 6), what));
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
                    format!("{} > 0 proven ({boxes} boxes)", x.what)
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
            sig(s.eps, 6),
            s.rule.describe()
        ));
    }
    let g: Vec<String> = d.gains.iter().map(|x| sig(*x, 6)).collect();
    out.push_str(&format!("gains f = [{}]\n", g.join(", ")));
    out.push_str(&format!("{}\n", control_law(d)));
    let at: Vec<String> = d
        .param_names
        .iter()
        .zip(&d.margin_at)
        .map(|(n, v)| format!("{n} = {}", sig(*v, 6)))
        .collect();
    out.push_str(&format!(
        "margin (grid estimate): worst spectral abscissa {} at {}\n",
        sig(d.margin, 4),
        at.join(", ")
    ));
    out
}

fn num(x: f64) -> serde_json::Value {
    serde_json::Number::from_f64(x).map_or(serde_json::Value::Null, serde_json::Value::Number)
}

/// The synthesis fields of `--emit json` (issue 4 item 6): "t", "staircase_columns",
/// "eps_regions", "eps", "gains", plus "core_degree", "eps_rules" and "margin".
pub fn to_json(d: &Design) -> serde_json::Value {
    use serde_json::{Value, json};
    let t: Vec<Value> = d
        .staircase
        .t
        .iter()
        .map(|r| {
            Value::Array(
                r.iter()
                    .map(|x| num(x.to_f64().unwrap_or(f64::NAN)))
                    .collect(),
            )
        })
        .collect();
    let regions: Vec<Value> = d
        .steps
        .iter()
        .map(|s| {
            Value::Array(
                s.region
                    .intervals
                    .iter()
                    .map(|(lo, hi)| {
                        json!([
                            num(lo.value),
                            if hi.value.is_finite() {
                                num(hi.value)
                            } else {
                                Value::Null
                            }
                        ])
                    })
                    .collect(),
            )
        })
        .collect();
    json!({
        "t": t,
        "staircase_columns": d.staircase.staircase_columns(),
        "core_degree": d.staircase.core_degree,
        "eps_regions": regions,
        "eps": d.steps.iter().map(|s| num(s.eps)).collect::<Vec<_>>(),
        "eps_rules": d.steps.iter().map(|s| s.rule.describe()).collect::<Vec<_>>(),
        "gains": d.gains.iter().map(|g| num(*g)).collect::<Vec<_>>(),
        "control_law": control_law(d),
        "margin": {"worst_spectral_abscissa": num(d.margin),
                   "at": d.param_names.iter().zip(&d.margin_at).map(|(n, v)| (n.clone(), num(*v))).collect::<serde_json::Map<_, _>>()},
    })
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
    let params = from_derive::param_box(d);
    let p = Problem {
        a_star_star: &a,
        basis: &basis,
        params: &params,
        order: d.r,
        states: d.states.clone(),
        output: spec.model.output.name.clone(),
        span: spec.design.span,
    };
    synthesise_with(&p, &spec.design, feasible).map_err(|e| {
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
/// per parameter up to three parameters, the corners up to six) where (A~(q), b~(q)) has a
/// mode that no gain can move and that is not stable, so that no fixed gain can stabilise
/// the loop (see [`stabilisable`]).
fn unstabilisable_note(d: &crate::derive::Derivation) -> Option<String> {
    let n = d.big_n();
    let levels: usize = match d.uncertain.len() {
        0..=3 => 5,
        4..=6 => 2,
        _ => 0,
    };
    let mut points = vec![d.nominal()];
    if levels > 0 {
        let count = levels.pow(d.uncertain.len() as u32);
        for index in 0..count {
            let mut rest = index;
            let q: Vec<f64> = d
                .uncertain
                .iter()
                .map(|p| {
                    let (lo, hi) = (p.min.to_f64(), p.max.to_f64());
                    let level = rest % levels;
                    rest /= levels;
                    lo + (hi - lo) * level as f64 / (levels - 1) as f64
                })
                .collect();
            points.push(q);
        }
    }
    let mut bad = Vec::new();
    for q in &points {
        let (a, b) = d.a_tilde_at(q);
        let modes = stabilisable::unstabilisable_modes(&a, &b, n);
        if !modes.is_empty() {
            bad.push((q.clone(), modes, stabilisable::input_vanishes(&a, &b)));
        }
    }
    let (q, modes_at, no_input) = bad.first()?;
    let at: Vec<String> = d
        .uncertain
        .iter()
        .zip(q)
        .map(|(p, v)| format!("{} = {}", p.name, sig(*v, 6)))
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
    if bad.len() > 1 {
        note.push_str(&format!(
            " (the same at {} more of the {} points tested: the nominal point and a grid of Q)",
            bad.len() - 1,
            points.len()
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
