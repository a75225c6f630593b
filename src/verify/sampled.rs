//! The sampled-data certificate (issue 13): consumes the augmented plant A~(q), b~(q) of
//! method.md section 2 (through [`ClosedLoopPlant`]: the plant's A(q), b(q), c(q) are its
//! bottom-right block, its bottom rows and its row r - 1), the gains f and how the controller
//! runs ([`Timing`]: the sample period h and a computation delay of 0 or 1 sample), and
//! produces a [`SampledCertificate`].
//!
//! The loop it certifies is the one that flies: the continuous plant with a zero-order hold on
//! u, samples of x and y at t_k = k h, and the discrete controller exactly as the generated
//! `Controller::update` implements it. Between samples
//!
//! ```text
//! x_(k+1) = Phi x_k + Gamma v_k,   Phi = e^(A h),   Gamma = int_0^h e^(A s) ds b,
//! ```
//!
//! and at t_k the controller advances its integrator chain by its exact solution with e held,
//! z_k = E z_(k-1) + g e_k (E = e^(N h) of the chain z_1' = e, z_j' = z_(j-1),
//! g = [h, h^2/2, ..., h^r/r!]), then returns u_k = F_z z_k + f_x x_k (F_z = [f_r, ..., f_1]).
//! Without delay v_k = u_k; with a one-sample delay v_k = u_(k-1). In deviations from the
//! operating point with the reference at zero this is xi_(k+1) = M(q) xi_k with
//! xi = [x_k, z_(k-1)] (and v_k with the delay), and the loop is stable iff M(q) is Schur.
//!
//! The proof works on Delta = M - I, whose entries are O(h) and are formed without adding
//! 1 to a small number: Phi - I and Gamma are the blocks of e^X - I for the augmented
//! X = [[A, b], [0, 0]] h (Taylor series of X / 2^s without its constant term, a bounded
//! remainder, and the doublings e^(2Y) - I = (e^Y - I)(e^Y + I)). M is Schur iff the
//! eigenvalues mu of Delta lie in the disc |mu + 1| < 1, iff the polynomial whose roots are
//! w = 2 mu / (mu + 2) is Hurwitz: its coefficients come from det(mu I - Delta) (Berkowitz,
//! division-free) by a fixed linear map, and the Routh array's first column must be
//! positive. For small h that polynomial is close to h^m times the continuous loop's
//! characteristic polynomial, so the test keeps the precision of the continuous one. On a
//! box B of Q each condition is bounded below by its natural interval extension (A~ and b~
//! enclosed by the derivation's interval evaluator, everything after it in outward-rounded
//! interval arithmetic) and by the mean-value form g(q0) + sum_p dg/dq_p(B) (B_p - q0_p),
//! the derivatives enclosed by forward-mode differentiation in interval arithmetic (dual
//! numbers) through the same computation; failing that, the coefficients of q(w), enclosed
//! the same two ways and a third, in affine arithmetic (`AffineForm`: first-order Taylor
//! models in q through the whole computation, which keep the correlation between the
//! entries of A~ that interval products lose), and intersected, are tested by Kharitonov's
//! theorem (the Routh array's divisions widen interval conditions far more than they widen
//! the coefficients). For short
//! periods without delay (the proof for short periods), those coefficients, scaled by h^-j, are
//! also enclosed as the continuous loop's exact coefficients plus h times an enclosure of their
//! h-derivative over [0, h], computed through (M - I) / h without dividing by h: the cancellation a
//! small coefficient suffers in the interval computation is then multiplied by h. Boxes that none
//! of these settles are bisected; a box centre with spectral radius at least 1 is a counterexample.
//! (A single quadratic Lyapunov function per box, Stein's test, was tried first: it tolerates only
//! perturbations of M as small as its stability margin, and the paper's lightly damped design
//! needed thousands of boxes.)
//!
//! The worst spectral radius over Q is an estimate (a grid with the vertices, refined around
//! its worst point); the largest certified period is found by bisection on a screening grid
//! and then proven, so the reported value is always one the proof covered.

use super::ClosedLoopPlant;
use super::from_derive::DerivedPlant;
use super::symbolic::ClosedLoopCoefficients;
use crate::cas::interval::{Interval, IntervalBox};
use crate::cas::{Compiled, Poly};
use crate::derive::Derivation;
use crate::numeric::math;
use std::cell::RefCell;
use std::ops::{Add, Mul, Sub};

/// How the controller runs: its sample period and its computation delay.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    /// The sample period h, seconds.
    pub period: f64,
    /// 0: the command computed from the samples at t_k acts from t_k on; 1: from t_(k+1) on.
    pub delay: usize,
}

/// Limits of the sampled-data verification.
#[derive(Clone, Copy, Debug)]
pub struct Options {
    /// About how many grid points the spectral-radius sweep uses (vertices always included).
    pub grid_budget: usize,
    /// About how many grid points screen a period in the search for the largest one.
    pub screen_budget: usize,
    /// Largest bisection depth of the proof.
    pub max_depth: u32,
    /// Largest number of boxes one proof examines.
    pub max_boxes: usize,
}

impl Default for Options {
    fn default() -> Options {
        Options {
            grid_budget: 65,
            screen_budget: 33,
            max_depth: 40,
            max_boxes: 20_000,
        }
    }
}

/// The outcome of the interval proof at one period.
#[derive(Clone, Debug, PartialEq)]
pub enum SampledProof {
    /// Every box of a subdivision of Q has a Stein certificate.
    Proven {
        /// How many boxes the subdivision has.
        boxes: usize,
    },
    /// The discrete closed loop has an eigenvalue of modulus `radius` >= 1 at `q`.
    Counterexample {
        /// The point of Q.
        q: Vec<f64>,
        /// The spectral radius there.
        radius: f64,
    },
    /// Not decided within the limits near `q`.
    Undecided {
        /// Where the proof stopped.
        q: Vec<f64>,
        /// Why.
        reason: String,
    },
}

/// The largest period found by [`max_certified_period`].
#[derive(Clone, Debug, PartialEq)]
pub struct PeriodSearch {
    /// The largest period at which the proof succeeded (None: none was found).
    pub certified: Option<f64>,
    /// The smallest period at which the screening grid found the loop unstable, if any
    /// below the search's ceiling.
    pub unstable: Option<f64>,
    /// The ceiling of the search: the loop screened stable up to it.
    pub ceiling: f64,
    /// The period whose failed proof ended the search, with how it ended (undecided within
    /// its box budget, or a counterexample): the first shorter period the fallback could
    /// not prove, else the one just below the screened edge. None when that first proof
    /// held or no proof ran.
    pub stopped_at: Option<(f64, SampledProof)>,
}

/// The sampled-data result for one design.
#[derive(Clone, Debug, PartialEq)]
pub struct SampledCertificate {
    /// How the spec says the controller runs; None: the spec declares no rate (the design is
    /// certified for continuous time only).
    pub timing: Option<Timing>,
    /// The delay the period search used (the declared one, else 0).
    pub delay: usize,
    /// The proof at the declared period (None without a declared rate).
    pub proof: Option<SampledProof>,
    /// True exactly when a rate is declared and the proof at it succeeded.
    pub certified: bool,
    /// The largest spectral radius of the discrete closed loop over Q at the declared
    /// period, or without one at the largest certified period (grid with vertices, refined;
    /// an estimate); None when there is no such period.
    pub worst_spectral_radius: Option<f64>,
    /// Where, a point of Q.
    pub worst_at: Vec<f64>,
    /// The size of the grid screened.
    pub grid_points: usize,
    /// The largest period at which the loop is proven Schur stable, at `delay`.
    pub search: PeriodSearch,
    /// The uncertain parameters' names (the coordinates of the points above).
    pub param_names: Vec<String>,
}

impl SampledCertificate {
    /// The largest certified period in seconds, if one was found.
    pub fn max_certified_period(&self) -> Option<f64> {
        self.search.certified
    }
}

// ---------------------------------------------------------------------------------------
// The arithmetic: f64 for screens, intervals for enclosures, interval dual numbers for the
// mean-value form
// ---------------------------------------------------------------------------------------

/// What the discretisation, the closed loop and the Routh test need of their numbers. The
/// same code runs in f64 (screens), in [`Interval`] (enclosures over a box) and in [`Dual`]
/// (enclosures of a value and its derivative along one parameter over a box).
trait Scalar: Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> {
    /// An exact constant.
    fn constant(x: f64) -> Self;
    /// Division by a positive integer (exact in real arithmetic, enclosed in intervals).
    fn div_int(self, k: u32) -> Self;
    fn div(self, o: Self) -> Self;
    /// How many derivatives the number carries (0 in f64 and intervals).
    const DERIVS: usize = 0;
    /// An upper bound of |value|.
    fn mag(self) -> f64;
    /// An upper bound of |derivative p| (p < DERIVS).
    fn deriv_mag(self, _p: usize) -> f64 {
        0.0
    }
    /// Adds the enclosure of a truncated series tail: [-value, value] to the value and
    /// [-deriv[p], deriv[p]] to derivative p (nothing in f64, which only screens).
    fn with_tail(self, value: f64, deriv: &[f64]) -> Self;
    /// A lower bound of the value (the value itself in f64).
    fn lower(self) -> f64;
    /// Whether the number is an exact 0 whose products and sums are exact (x * 0 = 0 and
    /// x + 0 = x bit for bit), so that a matrix product may skip it. Never in f64, where
    /// 0 * inf is NaN and -0 + 0 is +0.
    fn is_exact_zero(self) -> bool {
        false
    }
}

impl Scalar for f64 {
    fn constant(x: f64) -> f64 {
        x
    }
    fn div_int(self, k: u32) -> f64 {
        self / f64::from(k)
    }
    fn div(self, o: f64) -> f64 {
        self / o
    }
    fn mag(self) -> f64 {
        self.abs()
    }
    fn with_tail(self, _: f64, _: &[f64]) -> f64 {
        self
    }
    fn lower(self) -> f64 {
        self
    }
}

impl Scalar for Interval {
    fn constant(x: f64) -> Interval {
        Interval::point(x)
    }
    fn div_int(self, k: u32) -> Interval {
        // Division by k > 0 is monotone: the same bits as the general quotient
        // self / [k, k], from two divisions instead of four.
        let (lo, hi) = (self.lo, self.hi);
        if k > 0 && lo <= hi && self != Interval::ZERO {
            let k = f64::from(k);
            Interval {
                lo: (lo / k).next_down(),
                hi: (hi / k).next_up(),
            }
        } else {
            self / Interval::point(f64::from(k))
        }
    }
    fn div(self, o: Interval) -> Interval {
        self / o
    }
    fn mag(self) -> f64 {
        Interval::mag(self)
    }
    fn with_tail(self, value: f64, _: &[f64]) -> Interval {
        self + Interval::new(-value, value)
    }
    fn lower(self) -> f64 {
        if self.is_nan() {
            f64::NEG_INFINITY
        } else {
            self.lo
        }
    }
    fn is_exact_zero(self) -> bool {
        // Interval's Mul returns ZERO for a ZERO factor and its Add returns the other
        // operand for a ZERO term.
        self == Interval::ZERO
    }
}

/// A value and its derivatives along P parameters, all enclosed (forward-mode
/// differentiation in interval arithmetic). The value is computed once for all P: its
/// operations are those of the plain interval computation, and each derivative's are those
/// of a single-parameter dual number, so P = 1 and any P give the same bits per parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Dual<const P: usize = 1> {
    v: Interval,
    d: [Interval; P],
}

impl<const P: usize> Add for Dual<P> {
    type Output = Dual<P>;
    fn add(self, o: Dual<P>) -> Dual<P> {
        Dual {
            v: self.v + o.v,
            d: std::array::from_fn(|p| self.d[p] + o.d[p]),
        }
    }
}

impl<const P: usize> Sub for Dual<P> {
    type Output = Dual<P>;
    fn sub(self, o: Dual<P>) -> Dual<P> {
        Dual {
            v: self.v - o.v,
            d: std::array::from_fn(|p| self.d[p] - o.d[p]),
        }
    }
}

impl<const P: usize> Mul for Dual<P> {
    type Output = Dual<P>;
    // The product rule: d(u v) = du v + u dv.
    #[allow(clippy::suspicious_arithmetic_impl)]
    fn mul(self, o: Dual<P>) -> Dual<P> {
        Dual {
            v: self.v * o.v,
            d: std::array::from_fn(|p| self.d[p] * o.v + self.v * o.d[p]),
        }
    }
}

impl<const P: usize> Scalar for Dual<P> {
    const DERIVS: usize = P;
    fn constant(x: f64) -> Dual<P> {
        Dual {
            v: Interval::point(x),
            d: [Interval::ZERO; P],
        }
    }
    fn div_int(self, k: u32) -> Dual<P> {
        Dual {
            v: self.v.div_int(k),
            d: self.d.map(|d| d.div_int(k)),
        }
    }
    fn div(self, o: Dual<P>) -> Dual<P> {
        let square = o.v.sqr();
        Dual {
            v: self.v / o.v,
            d: std::array::from_fn(|p| (self.d[p] * o.v - self.v * o.d[p]) / square),
        }
    }
    fn mag(self) -> f64 {
        self.v.mag()
    }
    fn deriv_mag(self, p: usize) -> f64 {
        self.d.get(p).map_or(0.0, |d| d.mag())
    }
    fn with_tail(self, value: f64, deriv: &[f64]) -> Dual<P> {
        Dual {
            v: self.v + Interval::new(-value, value),
            d: std::array::from_fn(|p| {
                let t = deriv.get(p).copied().unwrap_or(f64::INFINITY);
                self.d[p] + Interval::new(-t, t)
            }),
        }
    }
    fn lower(self) -> f64 {
        self.v.lower()
    }
    fn is_exact_zero(self) -> bool {
        self.v.is_exact_zero() && self.d.iter().all(|d| d.is_exact_zero())
    }
}

/// How many parameters an [`AffineForm`] keeps as symbols at most; the first-order terms of
/// any further ones join its error radius (still an enclosure, only wider).
const AFFINE_PARAMS: usize = 4;

/// The unit roundoff of f64, 2^-53.
const UNIT_ROUNDOFF: f64 = f64::EPSILON / 2.0;

/// A bound computed in f64 from a few non-negative terms, made an upper bound of the exact
/// one: the relative error of such a sum or product is a few units of roundoff, far below
/// 2^-40, and MIN_POSITIVE covers an underflow.
fn bound_up(x: f64) -> f64 {
    x * (1.0 + 1.0 / (1u64 << 40) as f64) + f64::MIN_POSITIVE
}

/// start + sum_p |l_p|, summed in that order.
fn abs_sum(start: f64, l: &[f64]) -> f64 {
    l.iter().fold(start, |acc, l| acc + l.abs())
}

/// A first-order Taylor model over a box (affine arithmetic): the set
/// c + sum_p l_p eps_p + [-e, e], where the box's parameters are q_p = q0_p + rho_p eps_p with
/// eps_p in [-1, 1], shared by every number of one computation. Sums and products carry the
/// linear terms and move only the second-order terms and the rounding errors into e. So the
/// correlation between the entries of A~(q) survives the Taylor series, the doublings of
/// e^X - I and Berkowitz's products, where the natural interval extension loses it at every
/// product and the mean-value form loses it in its derivatives, enclosed over the whole box
/// the same way (issue 13). c and l are f64; the rounding of each operation (at most
/// 2^-53 of each rounded result, as round-to-nearest guarantees) is bounded and added to e.
/// Parameters beyond P have zero linear terms and a form with more P has the same bits for
/// finite values (x 0 and + 0 are exact, and the error terms do not depend on P), so the
/// WebAssembly build keeps one copy.
#[derive(Clone, Copy, Debug, PartialEq)]
struct AffineForm<const P: usize> {
    c: f64,
    l: [f64; P],
    e: f64,
    /// An upper bound of sum_p |l_p| + e, kept so that a product reads it once.
    r: f64,
}

impl<const P: usize> AffineForm<P> {
    fn new(c: f64, l: [f64; P], e: f64) -> AffineForm<P> {
        let r = bound_up(abs_sum(e, &l));
        AffineForm { c, l, e, r }
    }

    /// The interval the form ranges over, rounded outwards.
    fn range(self) -> Interval {
        if self.c.is_nan() || self.r.is_nan() {
            return Interval::new(f64::NAN, f64::NAN);
        }
        Interval::new((self.c - self.r).next_down(), (self.c + self.r).next_up())
    }

    /// The form at one point eps of the parameters (|eps_p| <= 1), enclosed: what the form
    /// claims of the number there.
    #[cfg(test)]
    fn at(self, eps: &[f64; P]) -> Interval {
        let lin = self
            .l
            .iter()
            .zip(eps)
            .fold(Interval::point(self.c), |acc, (&l, &x)| {
                acc + Interval::point(l) * Interval::point(x)
            });
        lin + Interval::new(-self.e, self.e)
    }

    /// An interval as a form without linear terms (its midpoint and radius).
    fn from_range(x: Interval) -> AffineForm<P> {
        let mid = x.midpoint();
        let e = if x.is_nan() {
            f64::NAN
        } else {
            bound_up((mid - x.lo).max(x.hi - mid))
        };
        AffineForm::new(mid, [0.0; P], e)
    }

    /// A value enclosed in `value`, plus linear terms `l` (each one f64 product, rounded) and
    /// an error `e`: as a form, with the width of `value` and the rounding of `l` moved into
    /// e.
    fn enclosing(value: Interval, l: [f64; P], e: f64) -> AffineForm<P> {
        let c = value.midpoint();
        let width = (c - value.lo).max(value.hi - c);
        let rounding = abs_sum(0.0, &l) * (2.0 * UNIT_ROUNDOFF);
        AffineForm::new(c, l, bound_up(e + width + rounding))
    }
}

impl<const P: usize> Add for AffineForm<P> {
    type Output = AffineForm<P>;
    fn add(self, o: AffineForm<P>) -> AffineForm<P> {
        let c = self.c + o.c;
        let l: [f64; P] = std::array::from_fn(|p| self.l[p] + o.l[p]);
        let rounded = abs_sum(c.abs(), &l);
        AffineForm::new(
            c,
            l,
            bound_up(self.e + o.e + rounded * (2.0 * UNIT_ROUNDOFF)),
        )
    }
}

impl<const P: usize> Sub for AffineForm<P> {
    type Output = AffineForm<P>;
    // a - b is a + (-b) bit for bit, and negation is exact.
    fn sub(self, o: AffineForm<P>) -> AffineForm<P> {
        self + AffineForm {
            c: -o.c,
            l: o.l.map(|l| -l),
            ..o
        }
    }
}

impl<const P: usize> Mul for AffineForm<P> {
    type Output = AffineForm<P>;
    // (c + l.eps + [e]) (c' + l'.eps + [e']) = c c' + (c l' + c' l).eps + the rest, whose
    // magnitude is at most |c| e' + |c'| e + (|l| + e)(|l'| + e'). The rounding: of c c', at
    // most 2u |c c'|; of each l_p = c l'_p + c' l_p, at most 2u (|c l'_p| + |c' l_p| + |l_p|)
    // <= 5u (|c l'_p| + |c' l_p|).
    fn mul(self, o: AffineForm<P>) -> AffineForm<P> {
        let c = self.c * o.c;
        let mut products = 0.0;
        let l: [f64; P] = std::array::from_fn(|p| {
            let (t1, t2) = (self.c * o.l[p], o.c * self.l[p]);
            products += t1.abs() + t2.abs();
            t1 + t2
        });
        let rest = self.c.abs() * o.e + o.c.abs() * self.e + self.r * o.r;
        let rounding = c.abs() * (2.0 * UNIT_ROUNDOFF) + products * (5.0 * UNIT_ROUNDOFF);
        AffineForm::new(c, l, bound_up(rest + rounding))
    }
}

impl<const P: usize> Scalar for AffineForm<P> {
    fn constant(x: f64) -> AffineForm<P> {
        AffineForm {
            c: x,
            l: [0.0; P],
            e: 0.0,
            r: 0.0,
        }
    }
    fn div_int(self, k: u32) -> AffineForm<P> {
        let k = f64::from(k);
        let c = self.c / k;
        let l = self.l.map(|l| l / k);
        let rounded = abs_sum(c.abs(), &l);
        AffineForm::new(c, l, bound_up(self.e / k + rounded * (2.0 * UNIT_ROUNDOFF)))
    }
    fn div(self, o: AffineForm<P>) -> AffineForm<P> {
        AffineForm::from_range(self.range() / o.range())
    }
    fn mag(self) -> f64 {
        self.range().mag()
    }
    fn with_tail(self, value: f64, _: &[f64]) -> AffineForm<P> {
        AffineForm::new(self.c, self.l, bound_up(self.e + value))
    }
    fn lower(self) -> f64 {
        self.range().lower()
    }
    fn is_exact_zero(self) -> bool {
        // A zero constant: its products are exact zeros (x 0 = 0, no rounding to bound) and
        // adding it changes no bit of c or l; only e would gain MIN_POSITIVE.
        self.r == 0.0 && self.c == 0.0
    }
}

/// [`affine_coefficients`] with one symbol per parameter (up to [`AFFINE_PARAMS`]); in
/// WebAssembly always that many, one copy of the code (the same bits: module docs of
/// [`AffineForm`]).
#[allow(clippy::too_many_arguments)]
fn affine_w_polynomial(
    centre_a: &[Vec<Interval>],
    centre_b: &[Interval],
    derivs: &[Derivative],
    b: &IntervalBox,
    r: usize,
    gains: &[f64],
    timing: Timing,
    m: usize,
) -> Option<Vec<Interval>> {
    let args = (centre_a, centre_b, derivs, b, r, gains, timing, m);
    #[cfg(target_arch = "wasm32")]
    return affine_coefficients::<AFFINE_PARAMS>(args);
    #[cfg(not(target_arch = "wasm32"))]
    match derivs.len() {
        0 | 1 => affine_coefficients::<1>(args),
        2 => affine_coefficients::<2>(args),
        3 => affine_coefficients::<3>(args),
        _ => affine_coefficients::<AFFINE_PARAMS>(args),
    }
}

/// The arguments of [`affine_coefficients`]: A~ and b~ at the box's centre, their derivatives
/// over the box, the box, r, the gains, the timing and m.
type AffineArgs<'a> = (
    &'a [Vec<Interval>],
    &'a [Interval],
    &'a [Derivative],
    &'a IntervalBox,
    usize,
    &'a [f64],
    Timing,
    usize,
);

/// The coefficients of q(w) ([`w_polynomial`]) enclosed over the box `b` in [`AffineForm`]
/// arithmetic: each entry of A~ and b~ as its value at the box's centre (`centre_a`,
/// `centre_b`, enclosed) plus the mean-value terms of `derivs` (their midpoints times the
/// parameter's offset linear, their radii in the error). None when an enclosure is not
/// finite or the shapes disagree.
fn affine_coefficients<const P: usize>(
    (centre_a, centre_b, derivs, b, r, gains, timing, m): AffineArgs,
) -> Option<Vec<Interval>> {
    let centre = b.midpoint();
    // |q_p - q0_p| <= rho_p on the box.
    let rho: Vec<f64> =
        b.0.iter()
            .zip(&centre)
            .map(|(side, &q0)| (*side - Interval::point(q0)).mag())
            .collect();
    if derivs.len() != rho.len() {
        return None;
    }
    // A~_ij(q) = A~_ij(q0) + sum_p dA~_ij/dq_p(xi) (q_p - q0_p) for some xi in the box: the
    // derivative's midpoint times rho_p is the linear term, its radius times rho_p joins e.
    let form =
        |value: Interval, slope: &dyn Fn(usize) -> Option<Interval>| -> Option<AffineForm<P>> {
            let mut l = [0.0; P];
            let mut e = 0.0;
            for (p, &rho_p) in rho.iter().enumerate() {
                let d = slope(p)?;
                if p < P {
                    let mid = d.midpoint();
                    l[p] = mid * rho_p;
                    e += (mid - d.lo).max(d.hi - mid) * rho_p;
                } else {
                    e += d.mag() * rho_p;
                }
            }
            Some(AffineForm::enclosing(value, l, e))
        };
    let mut aa = Vec::with_capacity(centre_a.len());
    for (i, row) in centre_a.iter().enumerate() {
        let mut out = Vec::with_capacity(row.len());
        for (j, &v) in row.iter().enumerate() {
            out.push(form(v, &|p| derivs[p].0.get(i)?.get(j).copied())?);
        }
        aa.push(out);
    }
    let ab = centre_b
        .iter()
        .enumerate()
        .map(|(i, &v)| form(v, &|p| derivs[p].1.get(i).copied()))
        .collect::<Option<Vec<AffineForm<P>>>>()?;
    let d = delta(&aa, &ab, r, gains, timing)?;
    let w: Vec<Interval> = w_polynomial(&d, m).iter().map(|v| v.range()).collect();
    w.iter().all(|v| !v.is_nan()).then_some(w)
}

// ---------------------------------------------------------------------------------------
// Small dense matrices, row-major
// ---------------------------------------------------------------------------------------

/// out = a b for n x n matrices. Exact zeros ([`Scalar::is_exact_zero`]) of a are skipped
/// (a row at a time) and so are those of b: the result is the same bits as the full sum.
fn mat_mul_into<T: Scalar>(a: &[T], b: &[T], n: usize, out: &mut [T]) {
    out.fill(T::constant(0.0));
    for i in 0..n {
        let row = &mut out[i * n..(i + 1) * n];
        for k in 0..n {
            let aik = a[i * n + k];
            if aik.is_exact_zero() {
                continue;
            }
            for (o, &bkj) in row.iter_mut().zip(&b[k * n..(k + 1) * n]) {
                if !bkj.is_exact_zero() {
                    *o = *o + aik * bkj;
                }
            }
        }
    }
}

/// Coefficients of det(x I - A), x^m first, by Berkowitz's division-free algorithm. It
/// keeps the precision of the small coefficients of a matrix whose eigenvalues have very
/// different sizes, which the trace formulas of Faddeev–LeVerrier lose (a one-sample
/// delay puts an eigenvalue near -1 of M - I next to a cluster of size h).
fn charpoly<T: Scalar>(a: &[T], m: usize) -> Vec<T> {
    let zero = T::constant(0.0);
    let one = T::constant(1.0);
    let mut poly = vec![one, zero - a[0]];
    for r in 1..m {
        // A = [[A_r, C], [R, a]]: multiply the Toeplitz matrix of
        // [1, -a, -R C, -R A_r C, ..., -R A_r^(r-1) C] by the charpoly of A_r.
        let mut col = vec![one, zero - a[r * m + r]];
        let mut v: Vec<T> = (0..r).map(|i| a[i * m + r]).collect();
        for _ in 0..r {
            let rc = (0..r).fold(zero, |acc, i| acc + a[r * m + i] * v[i]);
            col.push(zero - rc);
            v = (0..r)
                .map(|i| (0..r).fold(zero, |acc, j| acc + a[i * m + j] * v[j]))
                .collect();
        }
        poly = (0..r + 2)
            .map(|i| {
                (0..poly.len())
                    .filter(|&j| j <= i && i - j < col.len())
                    .fold(zero, |acc, j| acc + col[i - j] * poly[j])
            })
            .collect();
    }
    poly
}

// ---------------------------------------------------------------------------------------
// The plant, the discretisation and the closed loop
// ---------------------------------------------------------------------------------------

/// A(q) (n x n, row-major), b(q) and c(q) from A~(q), b~(q) of order r (method.md section 2:
/// A~ = [[N, C], [0, A]], C = [0; c] in row r - 1, b~ = [0; b]).
fn split<T: Copy>(a_tilde: &[Vec<T>], b_tilde: &[T], r: usize) -> (Vec<T>, Vec<T>, Vec<T>) {
    let n = b_tilde.len() - r;
    let a = (0..n * n).map(|k| a_tilde[r + k / n][r + k % n]).collect();
    let b = b_tilde[r..].to_vec();
    let c = a_tilde[r - 1][r..].to_vec();
    (a, b, c)
}

/// The scaling 2^-s and Taylor degree k for e^X with ||X||_inf <= `norm`: X / 2^s has norm at
/// most 1/2, and the series' tail after degree k ([`taylor_tail`]) is below 2^-64.
fn expm_plan(norm: f64) -> (u32, u32) {
    let mut s = 0u32;
    let mut theta = norm;
    while theta > 0.5 && s < 1000 {
        theta *= 0.5;
        s += 1;
    }
    // taylor_tail(theta, k) for k = 1, 2, ...: the product theta^(k+1) / (k+1)! grows by
    // one factor per step (the same products, in the same order, as taylor_tail's).
    let theta = Interval::point(theta);
    let mut power = theta.div_int(1) * theta.div_int(2);
    let mut k = 1u32;
    while k < 40 && (power / (Interval::ONE - theta.div_int(k + 2))).hi > 5.4e-20 {
        k += 1;
        power = power * theta.div_int(k + 1);
    }
    (s, k)
}

/// An upper bound of sum_(j > k) theta^j / j! for 0 <= theta < k + 2:
/// theta^(k+1) / (k+1)! / (1 - theta / (k+2)), in outward-rounded arithmetic.
fn taylor_tail(theta: Interval, k: u32) -> Interval {
    let mut t = Interval::ONE;
    for j in 1..=k + 1 {
        t = t * theta.div_int(j);
    }
    t / (Interval::ONE - theta.div_int(k + 2))
}

/// e^X - I for the (n+1) x (n+1) matrix X = [[A h, b h], [0, 0]], computed without forming
/// I + (small) so that the O(h) entries keep their precision: Horner's form of the Taylor
/// polynomial of degree k of Y = X / 2^s without its constant term, the enclosure of the
/// series' tail added to each entry of the first n rows (the last row of every power of X
/// is zero: exact there), then s doublings e^(2Y) - I = (e^Y - I)(e^Y - I + 2I). In dual
/// numbers the tail of the derivative is bounded too: d(Y^j) has norm at most
/// j theta^(j-1) ||dY||, so the derivative's tail is at most ||dY|| times the tail of
/// degree k - 1. None when a bound is not finite.
fn expm1_augmented<T: Scalar>(x: &[T], dim: usize) -> Option<Vec<T>> {
    let plan = series_plan(x, dim)?;
    let y: Vec<T> = x.iter().map(|&v| v * T::constant(plan.scale)).collect();
    let zero = T::constant(0.0);
    let h = psi_polynomial(&y, dim, plan.k);
    let mut tmp = vec![zero; dim * dim];
    let mut e1 = vec![zero; dim * dim];
    mat_mul_into(&y, &h, dim, &mut e1);
    plan.add_tails(&mut e1, dim, plan.k);
    // h is free now: it holds e^Y - I + 2I.
    let mut plus = h;
    for _ in 0..plan.s {
        double_expm1(&mut e1, &mut plus, &mut tmp, dim);
    }
    Some(e1)
}

/// One doubling e^(2Y) - I = (e^Y - I)(e^Y - I + 2I) of `e1` = e^Y - I, in place (`plus`
/// and `tmp` are scratch of the same size).
fn double_expm1<T: Scalar>(e1: &mut Vec<T>, plus: &mut [T], tmp: &mut Vec<T>, dim: usize) {
    let two = T::constant(2.0);
    plus.copy_from_slice(e1);
    for i in 0..dim {
        plus[i * dim + i] = plus[i * dim + i] + two;
    }
    mat_mul_into(e1, plus, dim, tmp);
    std::mem::swap(e1, tmp);
}

/// The scaling and Taylor degree of a series in the augmented X ([`expm_plan`] on its
/// infinity norm), with the norms of its derivatives.
struct SeriesPlan {
    s: u32,
    k: u32,
    /// 2^-s.
    scale: f64,
    /// The norm of X / 2^s, enclosed.
    theta: Interval,
    /// Per derivative part, the norm of dX.
    dnorms: Vec<f64>,
}

impl SeriesPlan {
    /// Adds the enclosure of a truncated series' tail to every entry of the first dim - 1
    /// rows of `m` (the last row of every power of X is zero: exact there): [-R, R] with R
    /// the exponential's tail after degree `after`, and for derivative p ||dY|| times the
    /// tail after `after - 1` (d(Y^j) has norm at most j theta^(j-1) ||dY||).
    fn add_tails<T: Scalar>(&self, m: &mut [T], dim: usize, after: u32) {
        let tail = taylor_tail(self.theta, after).hi;
        let below = taylor_tail(self.theta, after - 1);
        let dtails: Vec<f64> = self
            .dnorms
            .iter()
            .map(|&dnorm| (Interval::point(dnorm) * Interval::point(self.scale) * below).hi)
            .collect();
        for v in &mut m[..(dim - 1) * dim] {
            *v = v.with_tail(tail, &dtails);
        }
    }
}

/// [`SeriesPlan`] for X (dim x dim); None when a norm is not finite.
fn series_plan<T: Scalar>(x: &[T], dim: usize) -> Option<SeriesPlan> {
    // part None: the value's row sums; Some(p): those of derivative p.
    let row_sum = |i: usize, part: Option<usize>| {
        x[i * dim..(i + 1) * dim]
            .iter()
            .fold(Interval::ZERO, |acc, v| {
                acc + Interval::point(part.map_or_else(|| v.mag(), |p| v.deriv_mag(p)))
            })
            .hi
    };
    let inf_norm = |part: Option<usize>| (0..dim).map(|i| row_sum(i, part)).fold(0.0, f64::max);
    let norm = inf_norm(None);
    let dnorms: Vec<f64> = (0..T::DERIVS).map(|p| inf_norm(Some(p))).collect();
    if !(norm.is_finite() && dnorms.iter().all(|d| d.is_finite())) {
        return None;
    }
    let (s, k) = expm_plan(norm);
    let scale = math::powi(0.5f64, s as i32);
    let theta = Interval::point(norm) * Interval::point(scale);
    Some(SeriesPlan {
        s,
        k,
        scale,
        theta,
        dnorms,
    })
}

/// Horner's form of psi(Y) = I + Y/2! + ... + Y^(k-1)/k! (so that e^Y - I = Y psi(Y) up to
/// the series' tail): H = I + Y/2 (I + Y/3 (... (I + Y/k))).
fn psi_polynomial<T: Scalar>(y: &[T], dim: usize, k: u32) -> Vec<T> {
    let zero = T::constant(0.0);
    let one = T::constant(1.0);
    let mut h: Vec<T> = (0..dim * dim)
        .map(|i| if i % (dim + 1) == 0 { one } else { zero })
        .collect();
    let mut tmp = vec![zero; dim * dim];
    for j in (2..=k).rev() {
        mat_mul_into(y, &h, dim, &mut tmp);
        for (i, (hv, &v)) in h.iter_mut().zip(&tmp).enumerate() {
            let e = if i % (dim + 1) == 0 { one } else { zero };
            *hv = e + v.div_int(j);
        }
    }
    h
}

/// (e^(Z h) - I) / h for the augmented Z = [[A, b], [0, 0]] (dim x dim) and a period h that
/// may be an interval containing 0: Z psi(Z h) with psi(X) = sum_j X^j / (j+1)!, computed
/// without dividing by h. psi(Y) of Y = Z h / 2^s by its Taylor polynomial and a bounded
/// tail (sum_(j >= k) theta^j / (j+1)! is at most the exponential's tail after degree k - 1;
/// a derivative's, ||dY|| times the tail after k - 2), then s doublings
/// psi(2Y) = psi(Y) (I + (e^Y - I) / 2), e^(2Y) - I = (e^Y - I)(e^Y - I + 2I). The blocks
/// are (Phi - I) / h and Gamma / h: the loop's Delta / h, whose limit as h goes to 0 is the
/// continuous closed loop. None when a bound is not finite.
fn expm1_over_h_augmented<T: Scalar>(z: &[T], h: T, dim: usize) -> Option<Vec<T>> {
    let x: Vec<T> = z.iter().map(|&v| v * h).collect();
    let plan = series_plan(&x, dim)?;
    let k = plan.k.max(2);
    let y: Vec<T> = x.iter().map(|&v| v * T::constant(plan.scale)).collect();
    let zero = T::constant(0.0);
    let mut psi = psi_polynomial(&y, dim, k);
    plan.add_tails(&mut psi, dim, k - 1);
    let mut e1 = vec![zero; dim * dim];
    mat_mul_into(&y, &psi, dim, &mut e1);
    let (half, one) = (T::constant(0.5), T::constant(1.0));
    let mut factor = vec![zero; dim * dim];
    let mut tmp = vec![zero; dim * dim];
    for _ in 0..plan.s {
        for (f, &e) in factor.iter_mut().zip(&e1) {
            *f = e * half;
        }
        for i in 0..dim {
            factor[i * dim + i] = factor[i * dim + i] + one;
        }
        mat_mul_into(&psi, &factor, dim, &mut tmp);
        std::mem::swap(&mut psi, &mut tmp);
        double_expm1(&mut e1, &mut factor, &mut tmp, dim);
    }
    let mut out = vec![zero; dim * dim];
    mat_mul_into(z, &psi, dim, &mut out);
    Some(out)
}

/// The augmented X = [[A h, b h], [0, 0]].
fn augmented<T: Scalar>(a: &[T], b: &[T], h: T, n: usize) -> Vec<T> {
    let d = n + 1;
    let mut x = vec![T::constant(0.0); d * d];
    for i in 0..n {
        for j in 0..n {
            x[i * d + j] = a[i * n + j] * h;
        }
        x[i * d + n] = b[i] * h;
    }
    x
}

/// (Phi - I, Gamma) from e^X - I of the augmented X.
fn blocks<T: Copy>(t: &[T], n: usize) -> (Vec<T>, Vec<T>) {
    let d = n + 1;
    let phi = (0..n * n).map(|k| t[(k / n) * d + k % n]).collect();
    let gamma = (0..n).map(|i| t[i * d + n]).collect();
    (phi, gamma)
}

/// (Phi, Gamma) = (e^(A h), int_0^h e^(A s) ds b) in f64 (A row-major).
pub fn discretise(a: &[f64], b: &[f64], h: f64) -> (Vec<f64>, Vec<f64>) {
    let n = b.len();
    let x = augmented(a, b, h, n);
    let e1 = expm1_augmented(&x, n + 1).unwrap_or_else(|| vec![f64::NAN; (n + 1) * (n + 1)]);
    let (mut phi, gamma) = blocks(&e1, n);
    for i in 0..n {
        phi[i * n + i] += 1.0;
    }
    (phi, gamma)
}

/// Encloses (Phi, Gamma) for every A in `a` and b in `b` (intervals, A row-major): the
/// Taylor polynomial in interval arithmetic, the enclosure [-R, R] of its tail on every entry,
/// then the doublings. None when an enclosure is not finite.
pub fn discretise_interval(
    a: &[Interval],
    b: &[Interval],
    h: f64,
) -> Option<(Vec<Interval>, Vec<Interval>)> {
    let n = b.len();
    let x = augmented(a, b, Interval::point(h), n);
    let e1 = expm1_augmented(&x, n + 1)?;
    let (mut phi, gamma) = blocks(&e1, n);
    for i in 0..n {
        phi[i * n + i] = phi[i * n + i] + Interval::ONE;
    }
    Some((phi, gamma))
}

/// Delta = M - I for the sampled-data loop (module docs), from Phi - I, Gamma, c, the
/// integrator step and the gains, for delay 0 or 1; n + r + delay rows. Every entry is
/// formed without adding 1 to a small number, so that the char polynomial of Delta keeps
/// the precision the Schur test needs.
#[allow(clippy::too_many_arguments)]
fn loop_minus_identity<T: Scalar>(
    phi1: &[T],
    gamma: &[T],
    c: &[T],
    h: T,
    gains: &[f64],
    n: usize,
    r: usize,
    delay: usize,
    over_h: bool,
) -> Vec<T> {
    let zero = T::constant(0.0);
    let m = n + r + delay;
    // The generated controller's integrator step: z <- E z + g e with E = e^(N h) the exact
    // chain, E[k][k-j] = h^j / j!, and g[k] = h^(k+1) / (k+1)! (0-based).
    let mut e1 = vec![zero; r * r];
    let mut g = vec![zero; r];
    // Their rows of Delta / h (`over_h`): E[k][k-j] / h = h^(j-1) / j!, g[k] / h = h^k / (k+1)!.
    let mut e1_row = vec![zero; r * r];
    let mut g_row = vec![zero; r];
    for k in 0..r {
        let mut term = T::constant(1.0);
        let mut scaled = T::constant(1.0);
        for j in 0..=k {
            if j > 0 {
                e1[k * r + (k - j)] = term;
                e1_row[k * r + (k - j)] = scaled;
                scaled = scaled * h;
            }
            term = (term * h).div_int(j as u32 + 1);
            scaled = scaled.div_int(j as u32 + 1);
        }
        g[k] = term;
        g_row[k] = scaled;
    }
    if !over_h {
        e1_row.copy_from_slice(&e1);
        g_row.copy_from_slice(&g);
    }
    // F_z[j] multiplies z_j (0-based): the generated law sums GAINS[i] z[r-1-i].
    let fz: Vec<T> = (0..r).map(|j| T::constant(gains[r - 1 - j])).collect();
    // u_k = K_x x_k + K_z z_(k-1): K_x = F_z g c + f_x, K_z = F_z E = F_z + F_z (E - I).
    let fzg = (0..r).fold(zero, |acc, k| acc + fz[k] * g[k]);
    let kx: Vec<T> = (0..n)
        .map(|j| fzg * c[j] + T::constant(gains[r + j]))
        .collect();
    let kz: Vec<T> = (0..r)
        .map(|j| (0..r).fold(fz[j], |acc, k| acc + fz[k] * e1[k * r + j]))
        .collect();
    let mut out = vec![zero; m * m];
    for i in 0..n {
        for j in 0..n {
            out[i * m + j] = if delay == 0 {
                phi1[i * n + j] + gamma[i] * kx[j]
            } else {
                phi1[i * n + j]
            };
        }
        if delay == 0 {
            for j in 0..r {
                out[i * m + n + j] = gamma[i] * kz[j];
            }
        } else {
            out[i * m + n + r] = gamma[i];
        }
    }
    for k in 0..r {
        for j in 0..n {
            out[(n + k) * m + j] = g_row[k] * c[j];
        }
        for j in 0..r {
            out[(n + k) * m + n + j] = e1_row[k * r + j];
        }
    }
    if delay == 1 {
        let row = (n + r) * m;
        out[row..row + n].copy_from_slice(&kx);
        out[row + n..row + n + r].copy_from_slice(&kz);
        out[row + n + r] = T::constant(-1.0);
    }
    out
}

/// Delta = M - I of the loop at A, b, c (from A~, b~) for the timing; None when the
/// discretisation has no finite enclosure.
fn delta<T: Scalar>(
    a_tilde: &[Vec<T>],
    b_tilde: &[T],
    r: usize,
    gains: &[f64],
    timing: Timing,
) -> Option<Vec<T>> {
    let (a, b, c) = split(a_tilde, b_tilde, r);
    let n = b.len();
    let h = T::constant(timing.period);
    let x = augmented(&a, &b, h, n);
    let e1 = expm1_augmented(&x, n + 1)?;
    let (phi1, gamma) = blocks(&e1, n);
    Some(loop_minus_identity(
        &phi1,
        &gamma,
        &c,
        h,
        gains,
        n,
        r,
        timing.delay,
        false,
    ))
}

/// Delta / h for the loop without delay at A, b, c (from A~, b~), for a period h that may
/// be an interval containing 0 (module docs: the proof for short periods). None with a
/// delay (the delayed command's row of Delta is not O(h)) or when the discretisation has no
/// finite enclosure.
fn delta_over_h<T: Scalar>(
    a_tilde: &[Vec<T>],
    b_tilde: &[T],
    r: usize,
    gains: &[f64],
    h: T,
    delay: usize,
) -> Option<Vec<T>> {
    if delay != 0 {
        return None;
    }
    let (a, b, c) = split(a_tilde, b_tilde, r);
    let n = b.len();
    let z = augmented(&a, &b, T::constant(1.0), n);
    let e1 = expm1_over_h_augmented(&z, h, n + 1)?;
    let (phi1, gamma) = blocks(&e1, n);
    Some(loop_minus_identity(
        &phi1, &gamma, &c, h, gains, n, r, 0, true,
    ))
}

/// The Schur test of M = I + Delta as m + 1 numbers that are all positive exactly when M is
/// Schur: the first column of the Routh array of the polynomial whose roots are the images
/// of the eigenvalues mu of Delta under w = 2 mu / (mu + 2) (the unit disc |mu + 1| < 1, that
/// is |z| < 1 for z = 1 + mu, maps onto Re w < 0):
/// q(w) = sum_k c_k w^(m-k) (1 - w/2)^k for det(mu I - Delta) = sum_k c_k mu^(m-k). Its
/// leading coefficient is det(M + I) / 2^m. For small h, q is close to h^m times the
/// continuous loop's characteristic polynomial, so this is the continuous Routh test seen
/// through the sampling.
fn schur_conditions<T: Scalar>(delta: &[T], m: usize) -> Vec<T> {
    routh_column(&w_polynomial(delta, m))
}

/// The polynomial q(w) of [`schur_conditions`] (highest power first): Hurwitz exactly when
/// M = I + Delta is Schur.
fn w_polynomial<T: Scalar>(delta: &[T], m: usize) -> Vec<T> {
    let zero = T::constant(0.0);
    let c = charpoly(delta, m);
    // (1 - w/2)^k: binomial(k, i) (-1/2)^i, exact in f64 for the sizes robc allows.
    let mut q = vec![zero; m + 1];
    let mut binom = vec![1.0f64];
    for (k, ck) in c.iter().enumerate() {
        if k > 0 {
            let mut next = vec![1.0; k + 1];
            for i in 1..k {
                next[i] = binom[i - 1] + binom[i];
            }
            binom = next;
        }
        // c_k w^(m-k) (1 - w/2)^k: the w^(m-k+i) term has index k - i (highest power first).
        for (i, bi) in binom.iter().enumerate() {
            let coef = bi * math::powi(-0.5f64, i as i32);
            q[k - i] = q[k - i] + *ck * T::constant(coef);
        }
    }
    q
}

/// The first column of the Routh array of a polynomial (highest power first): all positive
/// exactly when it has a positive leading coefficient and is Hurwitz.
fn routh_column<T: Scalar>(q: &[T]) -> Vec<T> {
    let zero = T::constant(0.0);
    let mut r0: Vec<T> = q.iter().step_by(2).copied().collect();
    let mut r1: Vec<T> = q.iter().skip(1).step_by(2).copied().collect();
    let mut col = vec![q[0]];
    while let Some(&lead) = r1.first() {
        col.push(lead);
        let next: Vec<T> = (0..r0.len() - 1)
            .map(|i| {
                let a = r0.get(i + 1).copied().unwrap_or(zero);
                let b = r1.get(i + 1).copied().unwrap_or(zero);
                (lead * a - r0[0] * b).div(lead)
            })
            .collect();
        r0 = r1;
        r1 = next;
    }
    col
}

/// The closed-loop matrix M(q) at a point, in f64 (m x m, m = n + r + delay, row-major).
pub fn closed_loop_at(
    plant: &dyn ClosedLoopPlant,
    r: usize,
    gains: &[f64],
    timing: Timing,
    q: &[f64],
) -> Vec<f64> {
    let (at, bt) = plant.eval(q);
    let m = at.len() + timing.delay;
    let mut out = delta(&at, &bt, r, gains, timing).unwrap_or_else(|| vec![f64::NAN; m * m]);
    for i in 0..m {
        out[i * m + i] += 1.0;
    }
    out
}

/// Whether the loop is stable at the point q (the Routh screen in f64; not a proof).
pub fn stable_at(
    plant: &dyn ClosedLoopPlant,
    r: usize,
    gains: &[f64],
    timing: Timing,
    q: &[f64],
) -> bool {
    let (at, bt) = plant.eval(q);
    let m = at.len() + timing.delay;
    delta(&at, &bt, r, gains, timing)
        .is_some_and(|d| schur_conditions(&d, m).iter().all(|&v| v > 0.0))
}

/// The spectral radius of a square row-major matrix (infinite when an entry is not finite
/// or the bounded eigenvalue iteration fails, so that nothing is certified from it).
pub fn spectral_radius(m: &[f64]) -> f64 {
    let n = (m.len() as f64).sqrt().round() as usize;
    let rows: Vec<Vec<f64>> = m.chunks(n.max(1)).map(<[f64]>::to_vec).collect();
    match crate::numeric::eigenvalues(&rows) {
        Some(eigs) => eigs
            .iter()
            .map(|&(re, im)| math::hypot(re, im))
            .fold(0.0, f64::max),
        None => f64::INFINITY,
    }
}

// ---------------------------------------------------------------------------------------
// The proof
// ---------------------------------------------------------------------------------------

/// The plant as the sampled-data proof sees it: [`ClosedLoopPlant`] plus enclosures of the
/// derivatives of A~ and b~ along each uncertain parameter, for the mean-value form.
pub trait SampledPlant: ClosedLoopPlant {
    /// (d A~ / d q_p, d b~ / d q_p) enclosed over the box; None when unavailable (the proof
    /// then uses the natural enclosures alone).
    fn enclose_derivative(
        &self,
        q: &IntervalBox,
        p: usize,
    ) -> Option<(Vec<Vec<Interval>>, Vec<Interval>)>;

    /// [`SampledPlant::enclose_derivative`] for every parameter, in order. A plant whose
    /// derivatives come from one evaluation gives them all from it.
    fn enclose_derivatives(&self, q: &IntervalBox) -> Option<Vec<Derivative>> {
        (0..q.dim())
            .map(|p| self.enclose_derivative(q, p))
            .collect()
    }

    /// The operations of one box's enclosures (A~ and b~ on the box and at its centre, and
    /// their derivatives), for the proof's work budget ([`SAMPLED_WORK`]).
    fn box_cost(&self) -> u64 {
        1
    }

    /// The continuous closed loop's coefficients c_1..c_N of det(sI - A~(q) - b~(q) f) for
    /// gains f, enclosed on the box (tightly: the proof for short periods rests on them).
    /// None when unavailable (the proof then does without).
    fn continuous_coefficients(&self, _gains: &[f64], _q: &IntervalBox) -> Option<Vec<Interval>> {
        None
    }
}

/// The enclosure operations one sampled-data proof may spend (the proof at the declared
/// rate, and each of the period search's; [`certify`] caps `max_boxes` at this over
/// [`SampledPlant::box_cost`]), so that a plant whose A~ is a polynomial of tens of
/// thousands of terms (deeply nested lets in several parameters) costs seconds, not minutes
/// (issue 18 items 5 and 6). Every example's proofs stay far within it (their boxes are
/// bounded by [`PERIOD_PROOF_BOXES`] and `max_boxes` first).
pub const SAMPLED_WORK: u64 = 100_000_000;

/// Whether the Schur conditions are proven positive on the box: by their natural interval
/// extension; else by Kharitonov's theorem on the coefficients of q(w) enclosed naturally
/// and in affine arithmetic ([`affine_w_polynomial`]) and intersected; else by the
/// mean-value form g(q0) + sum_p dg/dq_p(B) (B_p - q0_p) of each condition, the derivatives
/// enclosed in dual numbers; else by Kharitonov's theorem on the coefficients enclosed all
/// three ways (the Routh array's divisions widen interval conditions far more than they
/// widen the coefficients), or those of the proof for short periods.
fn box_proven(
    plant: &dyn SampledPlant,
    r: usize,
    gains: &[f64],
    timing: Timing,
    b: &IntervalBox,
) -> BoxVerdict {
    let unproven = BoxVerdict::Unproven { split: None };
    let m = plant.dim() + timing.delay;
    let Some((at, bt)) = plant.enclose(b) else {
        return unproven;
    };
    let Some(natural_delta) = delta(&at, &bt, r, gains, timing) else {
        return unproven;
    };
    let natural_w = w_polynomial(&natural_delta, m);
    let natural = routh_column(&natural_w);
    let mut lower: Vec<f64> = natural.iter().map(|v| v.lower()).collect();
    if lower.iter().all(|&v| v > 0.0) {
        return BoxVerdict::Proven;
    }
    let centre = IntervalBox::new(b.midpoint().into_iter().map(Interval::point).collect());
    let Some((ac, bc)) = plant.enclose(&centre) else {
        return unproven;
    };
    let Some(derivs) = plant.enclose_derivatives(b) else {
        return unproven;
    };
    // The affine enclosure of q(w), intersected with the natural one (both hold every q(w)
    // of the box; an empty intersection means neither is trustworthy and nothing is
    // claimed), tested by Kharitonov's theorem before the costlier mean-value forms.
    let affine = affine_w_polynomial(&ac, &bc, &derivs, b, r, gains, timing, m);
    let natural_w = match &affine {
        Some(aw) => intersection(&natural_w, aw),
        None => Some(natural_w),
    };
    if natural_w.as_deref().is_some_and(kharitonov) {
        return BoxVerdict::Proven;
    }
    let Some(centre_delta) = delta(&ac, &bc, r, gains, timing) else {
        return unproven;
    };
    let mut coef_mv = w_polynomial(&centre_delta, m);
    let mut mv: Vec<Interval> = routh_column(&coef_mv);
    // Per parameter, how much its slope terms widen the coefficients of q(w) relative to
    // their values at the centre: the side whose halving narrows the enclosure most. The
    // coefficients, not the Routh conditions, because the coefficient test is what proves
    // the boxes of every multi-parameter example (the Routh conditions' interval forms
    // almost never do there).
    let centre_coefs = coef_mv.clone();
    let mut spread = vec![0.0f64; b.0.len()];
    // Up to four parameters' derivatives in one pass of dual numbers, in parameter order.
    // In WebAssembly one pass per parameter, so that the dual-number code has one copy
    // (35 KB for four): the components of a dual number never mix, so the bits are the
    // same (every example's report is identical either way).
    let per_pass = if cfg!(target_arch = "wasm32") { 1 } else { 4 };
    for (chunk, first) in derivs.chunks(per_pass).zip((0..).step_by(per_pass)) {
        #[cfg(target_arch = "wasm32")]
        let slopes = slopes::<1>(&at, &bt, chunk, r, gains, timing, m);
        #[cfg(not(target_arch = "wasm32"))]
        let slopes = match chunk.len() {
            1 => slopes::<1>(&at, &bt, chunk, r, gains, timing, m),
            2 => slopes::<2>(&at, &bt, chunk, r, gains, timing, m),
            3 => slopes::<3>(&at, &bt, chunk, r, gains, timing, m),
            _ => slopes::<4>(&at, &bt, chunk, r, gains, timing, m),
        };
        let Some((routh_slopes, coef_slopes)) = slopes else {
            return unproven;
        };
        for (k, side) in b.0[first..first + chunk.len()].iter().enumerate() {
            let offset = *side - Interval::point(side.midpoint());
            for (acc, g) in mv.iter_mut().zip(&routh_slopes) {
                *acc = *acc + g[k] * offset;
            }
            for ((acc, g), c) in coef_mv.iter_mut().zip(&coef_slopes).zip(&centre_coefs) {
                let term = g[k] * offset;
                spread[first + k] += term.mag() / c.mag().max(f64::MIN_POSITIVE);
                *acc = *acc + term;
            }
        }
    }
    for (l, v) in lower.iter_mut().zip(&mv) {
        *l = l.max(v.lower());
    }
    if lower.iter().all(|&v| v > 0.0) {
        return BoxVerdict::Proven;
    }
    // Both coefficient enclosures hold every q(w) of the box: their intersection does too.
    let Some(natural_w) = natural_w else {
        return unproven_with(&spread);
    };
    let proven = intersection(&coef_mv, &natural_w).is_some_and(|coefs| kharitonov(&coefs));
    let short_period = || {
        short_period_coefficients(plant, r, gains, timing, &at, &bt, b, &natural_w, &coef_mv)
            .is_some_and(|coefs| kharitonov(&coefs))
    };
    if proven || short_period() {
        return BoxVerdict::Proven;
    }
    unproven_with(&spread)
}

/// Two enclosures of the same numbers intersected entry by entry; None when one of the
/// intersections is empty (then neither enclosure is trustworthy).
fn intersection(a: &[Interval], b: &[Interval]) -> Option<Vec<Interval>> {
    a.iter().zip(b).map(|(x, y)| x.intersect(*y)).collect()
}

/// Unproven, to be split along the parameter whose slope terms widen the coefficients most
/// (`spread`, per parameter; none when no spread is positive and finite).
fn unproven_with(spread: &[f64]) -> BoxVerdict {
    let split = spread
        .iter()
        .enumerate()
        .filter(|&(_, w)| w.is_finite() && *w > 0.0)
        .fold(None, |best: Option<(usize, f64)>, (p, &w)| match best {
            Some((_, bw)) if bw >= w => best,
            _ => Some((p, w)),
        })
        .map(|(p, _)| p);
    BoxVerdict::Unproven { split }
}

/// The coefficients of the proof for short periods (module docs): with v = w / h, q(w) = h^m Q(v)
/// where Q(v) = sum_k p_k v^(m-k) (1 - h v / 2)^k and p_k are the coefficients of det(lambda I -
/// Delta / h), so Q is Hurwitz exactly when q is, and Q tends to the continuous loop's
/// characteristic polynomial as h goes to 0. Each coefficient is enclosed by the mean-value theorem
/// in the period, Q_j(h) = Q_j(0) + h dQ_j/dh(theta) for some theta in (0, h): Q_j(0) is the
/// continuous coefficient c_j, exact in q ([`SampledPlant::continuous_coefficients`]), and dQ_j/dh
/// is enclosed over [0, h] and the box by dual numbers in h through Delta / h ([`delta_over_h`]),
/// so the interval computation's overestimate is multiplied by h. Intersected with the enclosures
/// of q(w) / h^j already computed, the coefficients are tested by Kharitonov's theorem. Without
/// delay only. Highest power first; None with a delay, without the continuous coefficients or a
/// finite enclosure, or when the enclosures do not meet.
#[allow(clippy::too_many_arguments)]
fn short_period_coefficients(
    plant: &dyn SampledPlant,
    r: usize,
    gains: &[f64],
    timing: Timing,
    at: &[Vec<Interval>],
    bt: &[Interval],
    b: &IntervalBox,
    natural_w: &[Interval],
    coef_mv: &[Interval],
) -> Option<Vec<Interval>> {
    if timing.delay != 0 {
        return None;
    }
    let continuous = plant.continuous_coefficients(gains, b)?;
    let m = bt.len();
    if continuous.len() != m || natural_w.len() != m + 1 || coef_mv.len() != m + 1 {
        return None;
    }
    let h = Interval::point(timing.period);
    // The enclosure is c_j plus h times a slope, never narrower than c_j: where no c_j is
    // much narrower than what the box already has, the slopes (the costly part) are not
    // computed (a skipped test claims nothing; no example's box count changes).
    let mut h_pow = h;
    let promising = continuous.iter().enumerate().any(|(i, c)| {
        let j = i + 1;
        let known = natural_w[j].intersect(coef_mv[j]).map(|k| k / h_pow);
        h_pow = h_pow * h;
        known.is_none_or(|k| c.hi - c.lo < 0.5 * (k.hi - k.lo))
    });
    if !promising {
        return None;
    }
    let slope = short_period_slopes(at, bt, r, gains, timing)?;
    let mut h_pow = Interval::ONE;
    let mut coefs = Vec::with_capacity(m + 1);
    for j in 0..=m {
        let at_zero = if j == 0 {
            Interval::ONE
        } else {
            continuous[j - 1]
        };
        let by_slope = at_zero + h * slope[j];
        // q_j = h^j Q_j (h > 0).
        let c = by_slope
            .intersect(natural_w[j] / h_pow)?
            .intersect(coef_mv[j] / h_pow)?;
        coefs.push(c);
        h_pow = h_pow * h;
    }
    Some(coefs)
}

/// dQ_j / dh enclosed over h in [0, timing.period] and A~, b~ in `at`, `bt`, for
/// j = 0..m ([`short_period_coefficients`]). None with a delay or without a finite enclosure.
fn short_period_slopes(
    at: &[Vec<Interval>],
    bt: &[Interval],
    r: usize,
    gains: &[f64],
    timing: Timing,
) -> Option<Vec<Interval>> {
    let lift = |v: Interval| Dual::<1> {
        v,
        d: [Interval::ZERO],
    };
    let dual_a: Vec<Vec<Dual>> = at
        .iter()
        .map(|row| row.iter().map(|&v| lift(v)).collect())
        .collect();
    let dual_b: Vec<Dual> = bt.iter().map(|&v| lift(v)).collect();
    let h = Dual::<1> {
        v: Interval::new(0.0, timing.period),
        d: [Interval::ONE],
    };
    let m = bt.len();
    let d = delta_over_h(&dual_a, &dual_b, r, gains, h, timing.delay)?;
    let p = charpoly(&d, m);
    // (-h/2)^i for i = 0..m.
    let minus_half = h * Dual::constant(-0.5);
    let mut powers = vec![Dual::constant(1.0)];
    for i in 1..=m {
        powers.push(powers[i - 1] * minus_half);
    }
    // Q_j = sum_(k >= j) p_k binomial(k, k - j) (-h/2)^(k - j); binomials exact in f64.
    let binomial = |k: usize, i: usize| -> f64 {
        (0..i).fold(1.0f64, |acc, t| acc * (k - t) as f64 / (t + 1) as f64)
    };
    Some(
        (0..=m)
            .map(|j| {
                (j..=m)
                    .fold(Dual::constant(0.0), |acc, k| {
                        acc + p[k] * Dual::constant(binomial(k, k - j)) * powers[k - j]
                    })
                    .d[0]
            })
            .collect(),
    )
}

/// What [`box_proven`] concluded on a box.
#[derive(Clone, Copy, Debug, PartialEq)]
enum BoxVerdict {
    /// Every Schur condition is positive on the box.
    Proven,
    /// Not proven; `split` is the parameter whose slope terms widen the coefficients of
    /// q(w) most (None when the mean-value form did not run), the side a bisection should
    /// halve.
    Unproven { split: Option<usize> },
}

/// Kharitonov's theorem on interval coefficients (highest power first): every polynomial
/// with coefficients in them is Hurwitz when the four Kharitonov polynomials are, each
/// tested by the Routh array in outward-rounded interval arithmetic on its exact f64
/// coefficients (tight, and far cheaper than the exact rational test). It proves Hurwitz
/// or nothing: an entry whose enclosure is not positive leaves the question open. Also the
/// continuous symbolic proof's coefficient test.
pub(super) fn kharitonov(coefs: &[Interval]) -> bool {
    super::kharitonov_polynomials(coefs).is_some_and(|ps| {
        ps.iter().all(|p| {
            let p: Vec<Interval> = p.iter().map(|&c| Interval::point(c)).collect();
            routh_column(&p).iter().all(|v| v.lower() > 0.0)
        })
    })
}

/// A derivative of A~ and one of b~ along one parameter, over a box.
/// (d A~ / d q_p, d b~ / d q_p) enclosed over a box, for one parameter p.
pub type Derivative = (Vec<Vec<Interval>>, Vec<Interval>);

/// Per quantity (a Schur condition, or a coefficient of q(w)), one enclosure of its
/// derivative per parameter.
type Slopes = Vec<Vec<Interval>>;

/// Enclosures over the box of the derivatives of the Schur conditions and of the
/// coefficients of q(w) along the P parameters whose derivatives of A~ and b~ are `derivs`,
/// by one computation in dual numbers. None when the discretisation has
/// no finite enclosure or a derivative's shape is not A~'s and b~'s.
#[allow(clippy::too_many_arguments)]
fn slopes<const P: usize>(
    at: &[Vec<Interval>],
    bt: &[Interval],
    derivs: &[Derivative],
    r: usize,
    gains: &[f64],
    timing: Timing,
    m: usize,
) -> Option<(Slopes, Slopes)> {
    let shaped = derivs.len() == P
        && derivs.iter().all(|(da, db)| {
            da.len() == at.len()
                && db.len() == bt.len()
                && da.iter().zip(at).all(|(d, a)| d.len() == a.len())
        });
    if !shaped {
        return None;
    }
    let dual_a: Vec<Vec<Dual<P>>> = at
        .iter()
        .enumerate()
        .map(|(i, row)| {
            row.iter()
                .enumerate()
                .map(|(j, &v)| Dual {
                    v,
                    d: std::array::from_fn(|p| derivs[p].0[i][j]),
                })
                .collect()
        })
        .collect();
    let dual_b: Vec<Dual<P>> = bt
        .iter()
        .enumerate()
        .map(|(i, &v)| Dual {
            v,
            d: std::array::from_fn(|p| derivs[p].1[i]),
        })
        .collect();
    let dd = delta(&dual_a, &dual_b, r, gains, timing)?;
    let w = w_polynomial(&dd, m);
    let derivatives = |v: &[Dual<P>]| v.iter().map(|g| g.d.to_vec()).collect();
    Some((derivatives(&routh_column(&w)), derivatives(&w)))
}

/// Proves M(q) Schur on the box `q` (module docs): every Schur condition bounded below by
/// a positive number on every box of a subdivision of Q.
pub fn prove(
    plant: &dyn SampledPlant,
    r: usize,
    gains: &[f64],
    timing: Timing,
    q: &IntervalBox,
    opts: &Options,
) -> SampledProof {
    prove_counted(plant, r, gains, timing, q, opts, false).0
}

/// How many boxes a paced proof (the period search's) examines before it judges its pace.
pub const PACE_AFTER: usize = 200;

/// A paced proof gives up once the share of Q proven so far, extrapolated, would need more
/// than this many times its box budget.
pub const PACE_MARGIN: f64 = 4.0;

/// [`prove`], with the number of boxes it examined. With `paced`, the proof also gives up
/// (undecided) when, after [`PACE_AFTER`] boxes, the share of Q it has proven is so small
/// that at that pace it would need more than [`PACE_MARGIN`] times `opts.max_boxes`: the
/// period search then moves on to cheaper periods instead of spending its whole budget on
/// one it cannot settle.
fn prove_counted(
    plant: &dyn SampledPlant,
    r: usize,
    gains: &[f64],
    timing: Timing,
    q: &IntervalBox,
    opts: &Options,
    paced: bool,
) -> (SampledProof, usize) {
    let mut stack = vec![(q.clone(), 0u32)];
    let mut boxes = 0usize;
    // The share of Q's volume proven: every bisection halves a box, so a box at depth d
    // is 2^-d of Q.
    let mut proven = 0.0f64;
    while let Some((b, depth)) = stack.pop() {
        boxes += 1;
        let split = match box_proven(plant, r, gains, timing, &b) {
            BoxVerdict::Proven => {
                proven += math::powi(0.5, depth as i32);
                continue;
            }
            BoxVerdict::Unproven { split } => split,
        };
        if paced
            && boxes >= PACE_AFTER
            && proven * PACE_MARGIN * (opts.max_boxes as f64) < boxes as f64
        {
            let undecided = SampledProof::Undecided {
                q: b.midpoint(),
                reason: format!(
                    "after {boxes} boxes only {:.3} % of the box was proven; at that pace \
                     the proof would need more than {PACE_MARGIN} times its {} boxes",
                    100.0 * proven,
                    opts.max_boxes
                ),
            };
            return (undecided, boxes);
        }
        let centre = b.midpoint();
        let radius = spectral_radius(&closed_loop_at(plant, r, gains, timing, &centre));
        if radius >= 1.0 {
            return (SampledProof::Counterexample { q: centre, radius }, boxes);
        }
        if depth >= opts.max_depth || boxes >= opts.max_boxes || b.max_width() == 0.0 {
            let undecided = SampledProof::Undecided {
                q: centre,
                reason: format!(
                    "a Schur condition stayed unproven after {depth} bisections ({boxes} \
                     boxes); spectral radius there {radius:.9}"
                ),
            };
            return (undecided, boxes);
        }
        let (lo, hi) = match split {
            Some(p) => b.bisect_side(p),
            None => b.bisect_relative(q),
        };
        stack.push((hi, depth + 1));
        stack.push((lo, depth + 1));
    }
    (SampledProof::Proven { boxes }, boxes)
}

// ---------------------------------------------------------------------------------------
// Sweep, period search and the stage entry point
// ---------------------------------------------------------------------------------------

/// The largest spectral radius on a grid of `q` with its vertices, refined around the worst
/// grid point by golden-section searches along each parameter within the neighbouring grid
/// cells. Returns (radius, where, grid points).
pub fn worst_radius(
    plant: &dyn ClosedLoopPlant,
    r: usize,
    gains: &[f64],
    timing: Timing,
    q: &IntervalBox,
    budget: usize,
) -> (f64, Vec<f64>, usize) {
    let radius = |p: &[f64]| spectral_radius(&closed_loop_at(plant, r, gains, timing, p));
    let pts = super::grid(q, budget);
    let mut worst = (f64::NEG_INFINITY, q.midpoint());
    for p in &pts {
        let v = radius(p);
        if v > worst.0 || !v.is_finite() {
            worst = (v, p.clone());
            if !v.is_finite() {
                return (v, p.clone(), pts.len());
            }
        }
    }
    let per = (math::powf(budget as f64, 1.0 / q.dim().max(1) as f64).floor() as usize).max(2);
    let (mut best, mut at) = worst;
    for (i, side) in q.0.iter().enumerate() {
        let cell = (side.hi - side.lo) / (per - 1) as f64;
        let (mut lo, mut hi) = ((at[i] - cell).max(side.lo), (at[i] + cell).min(side.hi));
        let phi = 0.5 * (5f64.sqrt() - 1.0);
        let mut probe = at.clone();
        let eval = |x: f64, probe: &mut Vec<f64>| {
            probe[i] = x;
            radius(probe)
        };
        let (mut x1, mut x2) = (hi - phi * (hi - lo), lo + phi * (hi - lo));
        let (mut f1, mut f2) = (eval(x1, &mut probe), eval(x2, &mut probe));
        for _ in 0..30 {
            if f1 > f2 {
                hi = x2;
                (x2, f2) = (x1, f1);
                x1 = hi - phi * (hi - lo);
                f1 = eval(x1, &mut probe);
            } else {
                lo = x1;
                (x1, f1) = (x2, f2);
                x2 = lo + phi * (hi - lo);
                f2 = eval(x2, &mut probe);
            }
        }
        let (x, f) = if f1 > f2 { (x1, f1) } else { (x2, f2) };
        // Only a clear improvement moves the point (rounding noise near a maximum at a
        // vertex must not move it inside).
        if f > best + 1e-12 * best.abs() {
            best = f;
            at[i] = x;
        }
    }
    (best, at, pts.len())
}

/// The boxes all the proofs of one [`max_certified_period`] search may examine together.
pub const PERIOD_PROOF_BOXES: usize = 2500;

/// The boxes the proofs at shorter periods may examine together when the one just below
/// the screened end fails, besides what that one left of [`PERIOD_PROOF_BOXES`]
/// ([`max_certified_period`]).
pub const PERIOD_FALLBACK_BOXES: usize = 500;

/// The largest period at which the sampled loop is proven Schur stable on Q, for a delay of
/// `delay` samples, searched from `start` (a period to begin the bracket with; the declared
/// one when there is one). The screen (spectral radius below 1 on a grid of Q) brackets the
/// first unstable period and bisects it to 1e-4 relative; then the proof runs at 99% of the
/// stable end; if that fails, upwards from a hundredth of it until a proof fails or fewer
/// boxes are left than twice what the last proof took, reporting the last proven period
/// ([`PERIOD_PROOF_BOXES`] boxes for the first proof, [`PERIOD_FALLBACK_BOXES`] and what
/// the first left for the others together; every proof paced: see [`PACE_AFTER`]). A point
/// of the grid found unstable joins the small set that screens first, so most screens stop
/// after one point.
pub fn max_certified_period(
    plant: &dyn SampledPlant,
    r: usize,
    gains: &[f64],
    delay: usize,
    q: &IntervalBox,
    start: Option<f64>,
    opts: &Options,
) -> PeriodSearch {
    let grid = super::grid(q, opts.screen_budget);
    let mut first: Vec<Vec<f64>> = q.vertices();
    first.push(q.midpoint());
    // The continuous loop's fastest mode sets the scale of the periods that matter.
    let fastest = first
        .iter()
        .flat_map(|p| super::eigenvalues(plant as &dyn ClosedLoopPlant, gains, p))
        .map(|(re, im)| math::hypot(re, im))
        .fold(0.0, f64::max)
        .max(1e-9);
    let ceiling = 100.0 / fastest;
    let floor = 1e-6 / fastest;
    let timing = |h: f64| Timing { period: h, delay };
    let stable = |h: f64, p: &[f64]| stable_at(plant, r, gains, timing(h), p);
    // The screen: the small set first, then the grid; an unstable grid point joins the set.
    let screen = |h: f64, first: &mut Vec<Vec<f64>>| -> bool {
        if let Some(k) = first.iter().position(|p| !stable(h, p)) {
            // Most recently unstable first.
            let p = first.remove(k);
            first.insert(0, p);
            return false;
        }
        match grid.iter().find(|p| !stable(h, p)) {
            Some(p) => {
                first.insert(0, p.clone());
                false
            }
            None => true,
        }
    };
    let mut h = start.unwrap_or(0.5 / fastest).clamp(floor, ceiling);
    let (mut lo, mut hi);
    if screen(h, &mut first) {
        lo = h;
        loop {
            h = (2.0 * h).min(ceiling);
            if !screen(h, &mut first) {
                hi = Some(h);
                break;
            }
            lo = h;
            if h >= ceiling {
                hi = None;
                break;
            }
        }
    } else {
        hi = Some(h);
        loop {
            h *= 0.5;
            if h < floor {
                return PeriodSearch {
                    certified: None,
                    unstable: Some(2.0 * h),
                    ceiling,
                    stopped_at: None,
                };
            }
            if screen(h, &mut first) {
                lo = h;
                break;
            }
            hi = Some(h);
        }
    }
    if let Some(mut top) = hi {
        while top - lo > 1e-4 * lo {
            let mid = 0.5 * (lo + top);
            if screen(mid, &mut first) {
                lo = mid;
            } else {
                top = mid;
            }
        }
        hi = Some(top);
    }
    // Bounded budgets of boxes, so that a loop the proof cannot settle costs a bounded time
    // whatever the number of attempts. A proof at `factor` times the stable end with at most
    // `max_boxes` boxes: the period if proven, and the boxes it examined.
    let attempt = |factor: f64, max_boxes: usize| -> (Result<f64, (f64, SampledProof)>, usize) {
        let h = lo * factor;
        let proof_opts = Options {
            max_boxes: max_boxes.max(1),
            ..*opts
        };
        let (proof, boxes) = prove_counted(plant, r, gains, timing(h), q, &proof_opts, true);
        match proof {
            SampledProof::Proven { .. } => (Ok(h), boxes),
            failed => (Err((h, failed)), boxes),
        }
    };
    // First just below the screened end, where the proof usually holds when the loop keeps
    // some margin there: a small step back gives it room to work with.
    let first_try = if hi.is_some() { 0.99 } else { 1.0 };
    let first_budget = opts.max_boxes.min(PERIOD_PROOF_BOXES);
    let (mut stopped_at, first_used) = match attempt(first_try, first_budget) {
        (Ok(h), _) => {
            return PeriodSearch {
                certified: Some(h),
                unstable: hi,
                ceiling,
                stopped_at: None,
            };
        }
        (Err(failed), used) => (Some(failed), used),
    };
    // Otherwise upwards from a hundredth of it: the interval enclosures widen with h, so the
    // short periods are the cheap ones, and the last proven one is reported. This phase has
    // its own, smaller budget plus what the first proof left (a paced proof that gave up
    // early leaves most of its budget), so that all the proofs of a search never examine
    // more than PERIOD_PROOF_BOXES + PERIOD_FALLBACK_BOXES boxes. Each attempt may use all
    // that is left: the first one to fail ends the search, and what it spent is lost either
    // way.
    let mut budget =
        opts.max_boxes.min(PERIOD_FALLBACK_BOXES) + first_budget.saturating_sub(first_used);
    let mut certified = None;
    for factor in [0.01, 0.03, 0.1, 0.2, 0.4, 0.6, 0.8, 0.9, 0.95, 0.97] {
        if budget == 0 {
            break;
        }
        let (proven, boxes) = attempt(factor, budget);
        budget = budget.saturating_sub(boxes);
        match proven {
            Ok(h) => {
                certified = Some(h);
                // A longer period needs more boxes than this one took (the enclosures widen
                // with h): with less than twice as many left, the next proof would most
                // likely spend them all and fail.
                if budget < 2 * boxes {
                    break;
                }
            }
            Err(failed) => {
                stopped_at = Some(failed);
                break;
            }
        }
    }
    PeriodSearch {
        certified,
        unstable: hi,
        ceiling,
        stopped_at,
    }
}

/// Verifies gains f for sampled operation (module docs): at the declared timing, if any, the
/// sweep and the proof; always the largest certified period (at the declared delay, else 0).
pub fn verify(
    plant: &dyn SampledPlant,
    r: usize,
    gains: &[f64],
    timing: Option<Timing>,
    q: &IntervalBox,
    param_names: &[String],
    opts: &Options,
) -> SampledCertificate {
    let delay = timing.map_or(0, |t| t.delay);
    let (mut proof, mut worst, mut worst_at, mut grid_points) = (None, None, Vec::new(), 0);
    if let Some(t) = timing {
        let (rho, at, pts) = worst_radius(plant, r, gains, t, q, opts.grid_budget);
        proof = Some(if rho >= 1.0 {
            SampledProof::Counterexample {
                q: at.clone(),
                radius: rho,
            }
        } else {
            prove(plant, r, gains, t, q, opts)
        });
        (worst, worst_at, grid_points) = (Some(rho), at, pts);
    }
    let certified = matches!(proof, Some(SampledProof::Proven { .. }));
    let mut search =
        max_certified_period(plant, r, gains, delay, q, timing.map(|t| t.period), opts);
    // The declared period is proven: the largest certified period is at least that.
    if let Some(t) = timing.filter(|_| certified)
        && search.certified.is_none_or(|h| h < t.period)
    {
        search.certified = Some(t.period);
    }
    // Without a declared rate, the worst radius is the one at the largest certified period
    // (issue 13 item 2: every compile reports both): how close to the unit circle the loop
    // run at that rate comes, and where.
    if timing.is_none()
        && let Some(h) = search.certified
    {
        let t = Timing { period: h, delay };
        let (rho, at, pts) = worst_radius(plant, r, gains, t, q, opts.grid_budget);
        (worst, worst_at, grid_points) = (Some(rho), at, pts);
    }
    SampledCertificate {
        timing,
        delay,
        proof,
        certified,
        worst_spectral_radius: worst,
        worst_at,
        grid_points,
        search,
        param_names: param_names.to_vec(),
    }
}

// ---------------------------------------------------------------------------------------
// The pipeline's stage
// ---------------------------------------------------------------------------------------

/// A derivation's A~(q), b~(q) with their derivatives along each uncertain parameter
/// (differentiated symbolically and compiled once, here), for the proof's mean-value form.
pub struct DerivedSampledPlant<'a> {
    plant: DerivedPlant<'a>,
    /// Per parameter p: d A~ / d q_p (row-major, N^2 outputs) then d b~ / d q_p (N), one
    /// after the other.
    derivatives: Option<Compiled>,
    /// The continuous loop's coefficients for the gains (their bits) last asked for: built
    /// on first need, None when too large to expand or to evaluate per box.
    coefficients: CoefficientCache<'a>,
}

/// [`DerivedSampledPlant`]'s coefficients of the continuous loop, keyed by the gains' bits.
type CoefficientCache<'a> = RefCell<Option<(Vec<u64>, Option<ClosedLoopCoefficients<'a>>)>>;

/// The continuous loop's coefficients serve the proof for short periods only while one
/// enclosure of them costs at most this many times a box's other enclosures, so that the
/// proof's work stays bounded by [`SAMPLED_WORK`] up to that factor.
const COEFFICIENT_COST_FACTOR: u64 = 4;

impl<'a> DerivedSampledPlant<'a> {
    /// The sampled plant of a derivation (its evaluators, with the derivatives the
    /// discretisation needs).
    pub fn new(d: &'a Derivation) -> DerivedSampledPlant<'a> {
        let mut ctx = d.ctx.clone();
        let entries: Vec<&Poly> = d
            .numeric
            .a_tilde
            .data
            .iter()
            .chain(&d.numeric.b_tilde)
            .collect();
        let polys: Vec<Poly> = d
            .params
            .iter()
            .flat_map(|&v| entries.iter().map(|e| ctx.diff(e, v)).collect::<Vec<_>>())
            .collect();
        DerivedSampledPlant {
            plant: DerivedPlant { derivation: d },
            derivatives: Compiled::new(&ctx, &polys, &d.params).ok(),
            coefficients: RefCell::new(None),
        }
    }
}

impl ClosedLoopPlant for DerivedSampledPlant<'_> {
    fn dim(&self) -> usize {
        self.plant.dim()
    }
    fn eval(&self, q: &[f64]) -> (Vec<Vec<f64>>, Vec<f64>) {
        self.plant.eval(q)
    }
    fn enclose(&self, q: &IntervalBox) -> Option<(Vec<Vec<Interval>>, Vec<Interval>)> {
        self.plant.enclose(q)
    }
}

impl SampledPlant for DerivedSampledPlant<'_> {
    fn enclose_derivative(
        &self,
        q: &IntervalBox,
        p: usize,
    ) -> Option<(Vec<Vec<Interval>>, Vec<Interval>)> {
        self.enclose_derivatives(q)?.into_iter().nth(p)
    }

    fn enclose_derivatives(&self, q: &IntervalBox) -> Option<Vec<Derivative>> {
        let n = self.dim();
        let all = self.derivatives.as_ref()?.eval_interval(&q.0).ok()?;
        let per = n * n + n;
        (0..q.dim())
            .map(|p| {
                let mut part = all.get(p * per..(p + 1) * per)?.to_vec();
                let b = part.split_off(n * n);
                Some((part.chunks(n).map(<[Interval]>::to_vec).collect(), b))
            })
            .collect()
    }

    fn box_cost(&self) -> u64 {
        let tilde = self.plant.derivation.a_tilde_eval.cost();
        let derivatives = self.derivatives.as_ref().map_or(0, Compiled::cost);
        2 * tilde + derivatives
    }

    fn continuous_coefficients(&self, gains: &[f64], q: &IntervalBox) -> Option<Vec<Interval>> {
        let key: Vec<u64> = gains.iter().map(|g| g.to_bits()).collect();
        let mut cache = self.coefficients.borrow_mut();
        if cache.as_ref().is_none_or(|(k, _)| *k != key) {
            let within = COEFFICIENT_COST_FACTOR.saturating_mul(self.box_cost().max(1));
            let built = ClosedLoopCoefficients::new(self.plant.derivation, gains)
                .filter(|c| c.cost() <= within);
            *cache = Some((key, built));
        }
        cache.as_ref()?.1.as_ref()?.enclose(q)
    }
}

/// The sampled-data stage of the pipeline: certifies gains f of a derivation for the
/// timing the spec declares (if any) and finds the largest certified period, with the
/// default limits.
pub fn certify(d: &Derivation, gains: &[f64], timing: Option<Timing>) -> SampledCertificate {
    let plant = DerivedSampledPlant::new(d);
    let names: Vec<String> = d.uncertain.iter().map(|p| p.name.clone()).collect();
    let defaults = Options::default();
    let within_work = usize::try_from(SAMPLED_WORK / plant.box_cost().max(1)).unwrap_or(usize::MAX);
    let opts = Options {
        max_boxes: defaults.max_boxes.min(within_work.max(1)),
        ..defaults
    };
    let mut c = verify(&plant, d.r, gains, timing, &d.q_box(), &names, &opts);
    // Reported points lie in Q as the spec states it (Derivation::clamp_into_q).
    d.clamp_into_q(&mut c.worst_at);
    if let Some(SampledProof::Counterexample { q, .. } | SampledProof::Undecided { q, .. }) =
        &mut c.proof
    {
        d.clamp_into_q(q);
    }
    c
}

/// A cheap screen for synthesis (issue 13 item 3): whether the loop with gains f is stable
/// at `timing` on every point of `grid` (the f64 Routh test of the Schur conditions, no
/// proof).
pub fn screen(d: &Derivation, gains: &[f64], timing: Timing, grid: &[Vec<f64>]) -> bool {
    let plant = DerivedPlant { derivation: d };
    grid.iter()
        .all(|q| stable_at(&plant, d.r, gains, timing, q))
}

/// How much longer than the declared period a design must screen stable at for synthesis:
/// a design at the very edge of stability at its rate has no margin left for the proof.
pub const PERIOD_HEADROOM: f64 = 1.25;

/// The synthesis constraint of issue 13 item 3, for the optimised eps choice
/// ([`crate::synth::Feasibility`]): the sampled loop screens stable on a grid of Q at the
/// declared timing and at [`PERIOD_HEADROOM`] times its period. The proof runs after
/// synthesis, on the design chosen.
pub fn feasibility(d: &Derivation, timing: Timing) -> impl Fn(&[f64]) -> bool + '_ {
    let grid = super::grid(&d.q_box(), Options::default().screen_budget);
    let wider = Timing {
        period: timing.period * PERIOD_HEADROOM,
        ..timing
    };
    move |g: &[f64]| screen(d, g, timing, &grid) && screen(d, g, wider, &grid)
}

// ---------------------------------------------------------------------------------------
// Report, JSON, diagnostic
// ---------------------------------------------------------------------------------------

/// A period for people: milliseconds (microseconds below 0.1 ms) to 6 significant digits,
/// with the rate.
pub fn period_text(h: f64) -> String {
    let (v, unit) = if h < 1e-4 {
        (h * 1e6, "us")
    } else {
        (h * 1e3, "ms")
    };
    let rate = 1.0 / h;
    let (r, runit) = if rate >= 1e3 {
        (rate * 1e-3, "kHz")
    } else {
        (rate, "Hz")
    };
    format!(
        "{} {unit} ({} {runit})",
        crate::numfmt::estimate(v),
        crate::numfmt::estimate(r)
    )
}

/// A spectral radius for people: 6 significant digits, and the distance to 1 when those
/// would round to 1 (a radius of 0.9999981 is stable and must not print as 1).
pub fn radius_text(rho: f64) -> String {
    let shown = crate::numfmt::estimate(rho);
    if shown.parse::<f64>().is_ok_and(|v| v == 1.0) && rho != 1.0 {
        let sign = if rho < 1.0 { '-' } else { '+' };
        format!("1 {sign} {}", crate::numfmt::estimate((rho - 1.0).abs()))
    } else {
        shown
    }
}

fn delay_text(d: usize) -> &'static str {
    if d == 1 {
        "a one-sample delay"
    } else {
        "no delay"
    }
}

/// The largest certified period in words, with the period where the screen found the loop
/// unstable.
fn search_text(c: &SampledCertificate) -> String {
    let s = &c.search;
    let unstable = match s.unstable {
        Some(u) => format!("; the grid finds the loop unstable at {}", period_text(u)),
        None => format!(
            "; the grid found it stable up to {} (the search stops there)",
            period_text(s.ceiling)
        ),
    };
    match s.certified {
        Some(h) => format!(
            "largest certified period with {}: {} (proven){unstable}",
            delay_text(c.delay),
            period_text(h)
        ),
        None => format!(
            "no period is certified with {}{}{unstable}",
            delay_text(c.delay),
            stopped_text(s)
        ),
    }
}

/// Why the search certified no period: the shortest period it tried and how that proof
/// ended.
fn stopped_text(s: &PeriodSearch) -> String {
    match &s.stopped_at {
        Some((h, SampledProof::Undecided { .. })) => format!(
            ": even the proof at {} stayed undecided within its budget of boxes",
            period_text(*h)
        ),
        Some((h, SampledProof::Counterexample { radius, .. })) => format!(
            ": at {} a box centre has spectral radius {}",
            period_text(*h),
            radius_text(*radius)
        ),
        _ => String::new(),
    }
}

/// The human report section of the sampled-data certificate.
pub fn report(c: &SampledCertificate) -> String {
    let mut out = String::new();
    match (&c.timing, &c.proof) {
        (Some(t), Some(proof)) => {
            out.push_str(&format!(
                "sampled at {}, {}:\n",
                period_text(t.period),
                delay_text(t.delay)
            ));
            out.push_str(&match proof {
                SampledProof::Proven { boxes } => format!(
                    "  certified: the sampled-data loop (zero-order hold, {}, the generated \
                     controller's integrator update) is Schur stable for every q in Q \
                     (interval proof on {})\n",
                    delay_text(t.delay),
                    super::plural(*boxes, "box")
                ),
                SampledProof::Counterexample { q, radius } => format!(
                    "  NOT certified: the sampled-data loop diverges at {} (discrete spectral \
                     radius {})\n",
                    super::at(&c.param_names, q),
                    radius_text(*radius)
                ),
                SampledProof::Undecided { q, reason } => format!(
                    "  NOT certified: the interval proof is undecided near {}: {reason}\n",
                    super::at(&c.param_names, q)
                ),
            });
            if let Some(rho) = c.worst_spectral_radius {
                out.push_str(&format!(
                    "  worst discrete spectral radius {} at {} ({} grid points, refined)\n",
                    radius_text(rho),
                    super::at(&c.param_names, &c.worst_at),
                    c.grid_points
                ));
            }
        }
        _ => out.push_str(
            "no controller rate declared: the certificate above is for continuous time only \
             (add `controller { rate ... }` to the design block to certify the sampled loop)\n",
        ),
    }
    out.push_str(&format!("  {}\n", search_text(c)));
    if let (None, Some(rho), Some(h)) = (c.timing, c.worst_spectral_radius, c.search.certified) {
        out.push_str(&format!(
            "  at {}: worst discrete spectral radius {} at {} ({}, refined)\n",
            period_text(h),
            radius_text(rho),
            super::at(&c.param_names, &c.worst_at),
            super::plural(c.grid_points, "grid point")
        ));
    }
    out
}

/// The "sampled" object of `--emit json` (issue 13 item 1): `period`, `delay`, `certified`,
/// `worst_spectral_radius`, `worst_at`, `max_certified_period` (seconds; null where the spec
/// declares no rate or nothing was found), plus `unstable_period` and `proof`. Without a
/// declared rate, `worst_spectral_radius` and `worst_at` are those at `max_certified_period`.
pub fn to_json(c: &SampledCertificate) -> serde_json::Value {
    crate::view::to_value(&view(c))
}

/// The certificate as the view of its JSON section ([`to_json`]).
pub fn view(c: &SampledCertificate) -> crate::view::Sampled {
    use crate::view::{self, SampledProof as Proof};
    let at = |q: &[f64]| view::point(&c.param_names, q);
    crate::view::Sampled {
        period: c.timing.map(|t| t.period),
        delay: c.delay,
        certified: c.timing.map(|_| c.certified),
        worst_spectral_radius: c.worst_spectral_radius,
        worst_at: c.worst_spectral_radius.map(|_| at(&c.worst_at)),
        max_certified_period: c.search.certified,
        unstable_period: c.search.unstable,
        proof: c.proof.as_ref().map(|p| match p {
            SampledProof::Proven { boxes } => Proof::Proven { boxes: *boxes },
            SampledProof::Counterexample { q, radius } => Proof::Counterexample {
                at: at(q),
                radius: *radius,
            },
            SampledProof::Undecided { q, reason } => Proof::Undecided {
                at: at(q),
                reason: reason.clone(),
            },
        }),
    }
}

/// E0420 for a declared rate the design is not certified at, or None. `optimised`: the eps
/// were robc's default choice (then the message says no design found meets the rate).
pub fn to_diagnostic(
    c: &SampledCertificate,
    span: crate::diag::Span,
    optimised: bool,
) -> Option<crate::diag::Diagnostic> {
    let t = c.timing?;
    if c.certified {
        return None;
    }
    let what = if optimised {
        "no design robc found is certified"
    } else {
        "the design is not certified"
    };
    let mut d = crate::diag::Diagnostic::error(
        "E0420",
        format!(
            "{what} at the controller's sample rate: {}",
            period_text(t.period)
        ),
    )
    .with_primary(span, "this design");
    for line in report(c).lines().skip(1) {
        d = d.with_note(line.trim().to_string());
    }
    let help = match c.search.certified {
        Some(h) => format!(
            "run the controller with a period of at most {} (e.g. `rate {}`), or choose \
             smaller gains",
            period_text(h),
            rate_suggestion(h)
        ),
        None => "choose smaller gains, or let robc choose the epsilons".into(),
    };
    Some(d.with_help(help))
}

/// A round sample rate at or above 1 / h: 1, 2 or 5 times a power of ten (Hz or kHz).
fn rate_suggestion(h: f64) -> String {
    let need = 1.0 / h;
    let mut base = math::powf(10f64, math::log10(need).floor());
    let rate = loop {
        if let Some(r) = [1.0, 2.0, 5.0, 10.0]
            .iter()
            .map(|m| m * base)
            .find(|r| *r >= need)
        {
            break r;
        }
        base *= 10.0;
    };
    if rate >= 1e3 {
        format!("{} kHz", crate::numfmt::estimate(rate / 1e3))
    } else {
        format!("{} Hz", crate::numfmt::estimate(rate))
    }
}

#[cfg(test)]
mod tests;
