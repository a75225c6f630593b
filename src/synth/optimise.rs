//! The optimised eps choice (method.md section 8): consumes candidate staircases with their
//! fraction-rule starts, the gain bound and optionally a [`DesignTest`] (the scenarios'
//! actuator limits), produces for each staircase the eps vector that minimises the
//! worst-case spectral abscissa of the closed loop over a grid of Q, with every
//! intermediate step Hurwitz on the grid and every |gain| within the bound.
//!
//! The worst case over the grid is a maximum of many functions; most of them never matter.
//! The search therefore works on an active set of grid points (the vertices of Q and the
//! start's worst point), minimises over it by Nelder–Mead in log eps, and then checks the
//! whole grid: a point that is worse than the active set joins it and the search resumes
//! from where it stopped. The result is the minimiser over the whole grid, found with a
//! fraction of the evaluations (a cutting-plane scheme for minimax problems).

use super::eps::{self, AStarAt};
use super::hurwitz;
use super::staircase::Staircase;
use super::work::{Stage, Work};
use super::{ParamBox, gains_with, max_abs, t_f64};
use crate::numeric::math;

/// How far (in decades) the optimiser may move each eps from the fraction-rule start.
const EPS_DECADES: f64 = 3.0;

/// Rounds of "minimise on the active set, check the whole grid".
const MAX_ROUNDS: usize = 6;

/// Nelder–Mead iterations per round.
const NM_ITERATIONS: usize = 300;

/// A test of candidate gains that synthesis cannot compute itself, such as a scenario's
/// actuator limits checked by simulation (method.md section 8). The pipeline builds it;
/// synthesis only calls it. Gains are in x~ coordinates, as [`super::Design::gains`].
pub trait DesignTest {
    /// A quick test, used on every promising candidate of the search.
    fn screen(&self, gains: &[f64]) -> bool;
    /// The whole test, used on the design the search settles on; when it fails, the test
    /// should learn from it so that the next screening rejects such designs.
    fn confirm(&self, gains: &[f64]) -> bool {
        self.screen(gains)
    }
    /// What the test did so far, in one line for the report (None: nothing to say).
    fn account(&self) -> Option<String> {
        None
    }
    /// The test as a number, when it has one: the worst ratio of what is tested to what
    /// is allowed (at most 1 passes), over the cases that matter most (`all`: over every
    /// case, which also teaches the test which cases matter most). None when the test is
    /// only pass or fail, or cannot say any more (a budget is spent); the search then
    /// uses [`DesignTest::screen`].
    fn measure(&self, _gains: &[f64], _all: bool) -> Option<f64> {
        None
    }
}

impl<F: Fn(&[f64]) -> bool> DesignTest for F {
    fn screen(&self, gains: &[f64]) -> bool {
        self(gains)
    }
}

/// The closed loop A*(q) tau of an eps vector at one point of Q, or `None` when an
/// intermediate step polynomial is not Hurwitz there.
fn stable_steps(a: &AStarAt, e: &[f64]) -> Option<eps::Coeffs> {
    let k = a.cols.len();
    for j in 1..k {
        if !hurwitz::is_hurwitz(&eps::step_at(a, j, e)) {
            return None;
        }
    }
    Some(closed_loop(a, e))
}

/// A*(q) tau for A* evaluated at one point (highest power first).
pub fn closed_loop(a: &AStarAt, e: &[f64]) -> eps::Coeffs {
    let k = e.len() + 1;
    // tau without allocating it: column c carries eps_(K-1-c), the core 1.
    let w = |c: usize| if c + 1 == k { 1.0 } else { e[k - 2 - c] };
    let rows = a.cols[0].len();
    (0..rows)
        .map(|r| {
            a.cols
                .iter()
                .take(k)
                .enumerate()
                .map(|(c, col)| col[r] * w(c))
                .sum()
        })
        .collect()
}

/// The operations of assessing one point for a staircase: the Hurwitz test of every
/// intermediate step and the spectral abscissa of the closed loop.
fn point_cost(st: &Staircase) -> u64 {
    (1..st.columns.len())
        .map(|j| hurwitz::hurwitz_test_cost(eps::step_len(st, j)))
        .sum::<u64>()
        + hurwitz::abscissa_cost(st.size())
}

/// The penalised objective's pieces at one eps vector over a set of points.
struct Assessed {
    /// Points where an intermediate step is not Hurwitz (or the abscissa is not finite).
    violations: usize,
    /// The worst spectral abscissa over the other points, and the index (into the point
    /// list given) where it is attained.
    worst: f64,
    worst_at: Option<usize>,
}

/// The search for one staircase.
pub struct Search<'a> {
    st: &'a Staircase,
    /// A* at every point of the grid of Q.
    grid: Vec<AStarAt>,
    /// log of the fraction-rule start.
    x0: Vec<f64>,
    bound: f64,
    /// T in f64, for the gains of every evaluation.
    t: Vec<Vec<f64>>,
    /// Indices into `grid` that the objective uses.
    active: Vec<usize>,
    /// The grid point that was worst in the last assessment (it is assessed first).
    hint: std::cell::Cell<usize>,
    /// Nelder–Mead iterations per round of [`Search::minimise`], and its rounds.
    pub iterations: usize,
    /// Rounds of restarts.
    pub rounds: usize,
    /// The synthesis's work budget, and the operations of assessing one point of the grid
    /// (every step's Hurwitz test and the closed loop's abscissa).
    work: &'a Work,
    point_cost: u64,
}

impl<'a> Search<'a> {
    /// A search for `st` from the start `start` (eps, step 1 first) over `grid` (points of
    /// Q with A* evaluated there).
    pub fn new(
        st: &'a Staircase,
        grid: Vec<AStarAt>,
        points: &[Vec<f64>],
        params: &ParamBox,
        start: &[f64],
        bound: f64,
        work: &'a Work,
    ) -> Search<'a> {
        // The vertices of Q (the grid's corner points) always take part: the worst case of
        // a closed loop over a box is often at a corner.
        let active = points
            .iter()
            .enumerate()
            .filter(|(_, q)| {
                q.iter().enumerate().all(|(p, &v)| {
                    params.lo[p] == params.hi[p] || v == params.lo[p] || v == params.hi[p]
                })
            })
            .map(|(i, _)| i)
            .collect();
        let mut s = Search {
            st,
            grid,
            x0: start.iter().map(|&v| math::ln(v)).collect(),
            bound,
            t: t_f64(st),
            active,
            hint: std::cell::Cell::new(0),
            iterations: NM_ITERATIONS,
            rounds: MAX_ROUNDS,
            work,
            point_cost: point_cost(st),
        };
        let all: Vec<usize> = (0..s.grid.len()).collect();
        if let Some(i) = s.assess(start, &all).worst_at {
            s.activate(i);
        }
        s
    }

    /// Charges the assessment of `points` grid points to the work budget.
    fn charge(&self, points: usize) -> bool {
        self.work.charge(
            Stage::EpsChoice,
            self.point_cost.saturating_mul(points as u64),
        )
    }

    fn activate(&mut self, i: usize) {
        if !self.active.contains(&i) {
            self.active.push(i);
        }
    }

    /// The worst abscissa over `on` (the first of `on` attaining it) and the violations.
    /// The point that was worst last time goes first; every other point whose closed loop
    /// has its roots clearly left of the worst so far ([`hurwitz::clearly_left_of`]) can
    /// neither be worse nor violate, so its roots are not computed. The result is that of
    /// computing every abscissa.
    fn assess(&self, e: &[f64], on: &[usize]) -> Assessed {
        let mut out = Assessed {
            violations: 0,
            worst: f64::NEG_INFINITY,
            worst_at: None,
        };
        if !self.charge(on.len()) {
            // Every point counts as a violation: the search stops improving, and the
            // synthesis reports the budget.
            out.violations = on.len().max(1);
            return out;
        }
        let mut worst_pos = usize::MAX;
        let first = on.iter().position(|&i| i == self.hint.get());
        let rest = (0..on.len()).filter(|&p| Some(p) != first);
        for pos in first.into_iter().chain(rest) {
            let Some(c) = stable_steps(&self.grid[on[pos]], e) else {
                out.violations += 1;
                continue;
            };
            if out.worst_at.is_some() && hurwitz::clearly_left_of(&c, out.worst) {
                continue;
            }
            let sa = hurwitz::spectral_abscissa(&c);
            if !sa.is_finite() {
                out.violations += 1;
            } else if out.worst_at.is_none()
                || sa > out.worst
                || (sa == out.worst && pos < worst_pos)
            {
                out.worst = sa;
                out.worst_at = Some(on[pos]);
                worst_pos = pos;
            }
        }
        if let Some(i) = out.worst_at {
            self.hint.set(i);
        }
        out
    }

    /// The penalised objective of log eps `x` over the points `on`: the worst spectral
    /// abscissa, or a penalty above 1e6 when a step leaves its region or a gain exceeds the
    /// bound, above 1e9 when x leaves the EPS_DECADES window around the start.
    fn objective(&self, x: &[f64], on: &[usize]) -> (f64, Vec<f64>) {
        // Stay within EPS_DECADES decades of the start: far smaller epsilons make
        // degenerate, numerically marginal designs that no proof can certify.
        let far = x
            .iter()
            .zip(&self.x0)
            .map(|(a, b)| ((a - b).abs() - EPS_DECADES * std::f64::consts::LN_10).max(0.0))
            .sum::<f64>();
        let e: Vec<f64> = x.iter().map(|&v| math::exp(v)).collect();
        if far > 0.0 {
            return (1e9 + far, e);
        }
        if e.iter().any(|v| !v.is_finite() || *v <= 0.0) {
            return (1e12, e);
        }
        let g = max_abs(&gains_with(self.st, &self.t, &e));
        let over = (g / self.bound - 1.0).max(0.0);
        let a = self.assess(&e, on);
        if a.violations > 0 || over > 0.0 || !over.is_finite() {
            let over = if over.is_finite() { over } else { 1e3 };
            return (1e6 + a.violations as f64 + 1e3 * over, e);
        }
        (a.worst, e)
    }

    /// After a round at eps `e` (value `full` over the whole grid, `on_active` over the
    /// active set): every grid point that is worse than the active set (or violates) joins
    /// it. Returns whether one did.
    fn join_worse(&mut self, e: &[f64], full: f64, on_active: f64) -> bool {
        let mut added = false;
        if (full > on_active * (1.0 + 1e-12) + 1e-12 || full >= 1e6) && self.charge(self.grid.len())
        {
            for (i, a) in self.grid.iter().enumerate() {
                if self.active.contains(&i) {
                    continue;
                }
                let bad = match stable_steps(a, e) {
                    Some(c) if on_active < 1e5 && hurwitz::clearly_left_of(&c, on_active) => false,
                    Some(c) => {
                        let sa = hurwitz::spectral_abscissa(&c);
                        !sa.is_finite() || sa > on_active
                    }
                    None => true,
                };
                if bad {
                    self.active.push(i);
                    added = true;
                }
            }
        }
        added
    }

    /// The fraction-rule start (eps, step 1 first).
    pub fn start(&self) -> Vec<f64> {
        self.x0.iter().map(|&v| math::exp(v)).collect()
    }

    /// The minimiser over the whole grid of the penalised objective among the log eps
    /// where `inside` holds, from `x` (log eps, inside) with the initial simplex size
    /// `step`. Returns the log eps and their value over the whole grid; the value is never
    /// worse than that of `x`.
    pub fn minimise_within(
        &mut self,
        x: &[f64],
        step: f64,
        inside: &dyn Fn(&[f64]) -> bool,
    ) -> Option<(Vec<f64>, f64)> {
        let all: Vec<usize> = (0..self.grid.len()).collect();
        let mut x = x.to_vec();
        let mut best = (x.clone(), self.objective(&x, &all).0);
        let mut step = step;
        for _round in 0..MAX_ROUNDS {
            let on = self.active.clone();
            let objective = |y: &[f64]| -> f64 {
                let (v, _) = self.objective(y, &on);
                if v < 1e5 && !inside(y) { 1e5 + v } else { v }
            };
            let (xn, _) = eps::nelder_mead(&x, &vec![step; x.len()], NM_ITERATIONS, &objective)?;
            if !inside(&xn) {
                break;
            }
            let full = self.objective(&xn, &all).0;
            let on_active = self.objective(&xn, &on).0;
            if full < best.1 {
                best = (xn.clone(), full);
            }
            let e: Vec<f64> = xn.iter().map(|&v| math::exp(v)).collect();
            if !self.join_worse(&e, full, on_active) {
                break;
            }
            x = xn;
            step *= 0.5;
        }
        Some(best)
    }

    /// The objective over the whole grid.
    pub fn value(&self, e: &[f64]) -> f64 {
        let x: Vec<f64> = e.iter().map(|&v| math::ln(v)).collect();
        let all: Vec<usize> = (0..self.grid.len()).collect();
        self.objective(&x, &all).0
    }

    /// The minimiser over the whole grid of the penalised objective, with `test` (if any)
    /// required of every candidate that would improve on `best_feasible` (shared between
    /// the staircases of one design, so that a staircase that cannot beat the best design
    /// found so far costs no test). Returns the eps and their value over the whole grid, or
    /// None when nothing better than the start was found.
    pub fn minimise(
        &mut self,
        test: Option<&dyn DesignTest>,
        best_feasible: &std::cell::Cell<f64>,
    ) -> Option<(Vec<f64>, f64)> {
        if self.x0.is_empty() {
            return None;
        }
        let all: Vec<usize> = (0..self.grid.len()).collect();
        let f0 = self.objective(&self.x0, &all).0;
        let mut x = self.x0.clone();
        let mut step = 0.7;
        let mut result = None;
        // Under a test, the best point that passed it (the simplex may end on points whose
        // value did not call for a test).
        let passed: std::cell::RefCell<Option<(Vec<f64>, f64)>> = std::cell::RefCell::new(None);
        for _round in 0..self.rounds {
            let on = self.active.clone();
            let objective = |x: &[f64]| -> f64 {
                let (v, e) = self.objective(x, &on);
                if v >= 1e5 {
                    return v;
                }
                match test {
                    Some(t) if v < best_feasible.get() => {
                        if t.screen(&gains_with(self.st, &self.t, &e)) {
                            best_feasible.set(v);
                            *passed.borrow_mut() = Some((x.to_vec(), v));
                            v
                        } else {
                            // Infeasible, but ranked by its decay rate so the simplex moves.
                            1e5 + v
                        }
                    }
                    _ => v,
                }
            };
            let start = vec![step; x.len()];
            let (xn, _) = eps::nelder_mead(&x, &start, self.iterations, &objective)?;
            x = match (test, passed.borrow().as_ref()) {
                (Some(_), Some((xp, _))) => xp.clone(),
                (Some(_), None) => return None,
                (None, _) => xn,
            };
            let e: Vec<f64> = x.iter().map(|&v| math::exp(v)).collect();
            let (full, _) = self.objective(&x, &all);
            let on_active = self.objective(&x, &on).0;
            let added = self.join_worse(&e, full, on_active);
            result = Some((e, full));
            if !added {
                break;
            }
            step = 0.3;
        }
        result.filter(|(_, v)| *v < f0.min(1e6))
    }
}
