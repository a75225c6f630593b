//! A** written over a basis of functions of q (method.md section 4, "Searching for T"):
//! consumes exact coefficients C_i[m, j] and a [`FunctionBasis`] (phi_m in f64 and in
//! intervals), produces linear combinations g(q) = sum_m w_m phi_m(q) that the staircase
//! search proves positive on Q.

use crate::cas::Rational;
use crate::cas::interval::{Interval, IntervalBox};
use num_traits::Zero;

/// The functions phi_0..phi_(M-1) of q over which A** is written. Implemented by the
/// derivation adapter; tests implement it by hand.
pub trait FunctionBasis {
    /// M, the number of basis functions.
    fn len(&self) -> usize;
    /// Whether the basis is empty.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// phi_m(q) for every m.
    fn eval(&self, q: &[f64]) -> Vec<f64>;
    /// Enclosures of phi_m over the box for every m (outward rounded).
    fn eval_interval(&self, q: &IntervalBox) -> Vec<Interval>;
    /// Enclosures of d phi_m / d q_p over the box, `[m][p]`, when the basis can give them;
    /// they enable the mean-value form.
    fn gradient_interval(&self, _q: &IntervalBox) -> Option<Vec<Vec<Interval>>> {
        None
    }
    /// A printable name of phi_m (e.g. `1`, `CLa`, `sin(q1)`).
    fn name(&self, m: usize) -> String;
    /// The operations of one [`FunctionBasis::eval_interval`], an estimate for the
    /// synthesis's work budget ([`super::work`]).
    fn cost(&self) -> u64 {
        self.len() as u64
    }
    /// The operations of one [`FunctionBasis::gradient_interval`] (0 when there is none).
    fn gradient_cost(&self) -> u64 {
        0
    }
}

/// The box Q: the crate's one parameter-box type.
pub use crate::param_box::ParamBox;

/// A** as exact coefficients: `entry(i, j)` is the weight vector over the basis of
/// `A**[i, j](q) = sum_m C_i[m, j] phi_m(q)`.
#[derive(Clone, Debug)]
pub struct CoefficientMatrix {
    /// N + 1 (rows and columns).
    pub size: usize,
    /// M.
    pub basis_len: usize,
    /// `coeffs[(i * size + j) * basis_len + m]` = C_i[m, j].
    pub coeffs: Vec<Rational>,
}

impl CoefficientMatrix {
    /// A zero matrix of the given size over a basis of `basis_len` functions.
    pub fn zeros(size: usize, basis_len: usize) -> CoefficientMatrix {
        CoefficientMatrix {
            size,
            basis_len,
            coeffs: vec![Rational::zero(); size * size * basis_len],
        }
    }
    /// The weight of basis function `m` in entry (i, j).
    pub fn get(&self, i: usize, j: usize, m: usize) -> &Rational {
        &self.coeffs[(i * self.size + j) * self.basis_len + m]
    }
    /// Sets the weight of basis function `m` in entry (i, j).
    pub fn set(&mut self, i: usize, j: usize, m: usize, v: Rational) {
        self.coeffs[(i * self.size + j) * self.basis_len + m] = v;
    }
    /// The weights of row `i` of A** t (a function of q) for a q-independent column t.
    pub fn row_times(&self, i: usize, t: &[Rational]) -> Combination {
        let mut w = vec![Rational::zero(); self.basis_len];
        for (j, tj) in t.iter().enumerate() {
            if tj.is_zero() {
                continue;
            }
            for (m, wm) in w.iter_mut().enumerate() {
                let c = self.get(i, j, m);
                if !c.is_zero() {
                    *wm += c * tj;
                }
            }
        }
        Combination::new(w)
    }
    /// Every row of A** t.
    pub fn times(&self, t: &[Rational]) -> Vec<Combination> {
        (0..self.size).map(|i| self.row_times(i, t)).collect()
    }
    /// The linear conditions "row i of A** t vanishes identically" as rows over t, one per
    /// basis function.
    pub fn vanishing_conditions(&self, i: usize) -> Vec<Vec<Rational>> {
        (0..self.basis_len)
            .map(|m| (0..self.size).map(|j| self.get(i, j, m).clone()).collect())
            .filter(|r: &Vec<Rational>| r.iter().any(|x| !x.is_zero()))
            .collect()
    }
}

/// The cost of one outward-rounded interval operation in the work budget's operations
/// (measured: the staircase proofs' interval evaluations run at about an eighth of the
/// rate of the eps stages' floating-point operations).
pub const INTERVAL_OP: u64 = 8;

/// Encloses an exact rational in an f64 interval.
pub fn rational_interval(x: &Rational) -> Interval {
    if x.is_zero() {
        return Interval::ZERO;
    }
    match x.to_f64() {
        v if v.is_finite() && x.is_integer() && v.abs() < 9.0e15 => Interval::point(v),
        v if v.is_finite() => Interval::around(v),
        _ => Interval::ENTIRE,
    }
}

/// A function g(q) = sum_m w_m phi_m(q) with exact weights (a row of A** t).
#[derive(Clone, Debug, PartialEq)]
pub struct Combination {
    /// w_m, one per basis function.
    pub weights: Vec<Rational>,
    weights_f64: Vec<f64>,
    weights_iv: Vec<Interval>,
}

impl Combination {
    /// The combination with these weights (their f64 and interval forms are kept too).
    pub fn new(weights: Vec<Rational>) -> Combination {
        let weights_f64 = weights.iter().map(|w| w.to_f64()).collect();
        let weights_iv = weights.iter().map(rational_interval).collect();
        Combination {
            weights,
            weights_f64,
            weights_iv,
        }
    }
    /// Whether g vanishes identically (all weights zero; the basis is linearly independent).
    pub fn is_zero(&self) -> bool {
        self.weights.iter().all(Zero::is_zero)
    }
    /// g(q) from basis values.
    pub fn eval_with(&self, phi: &[f64]) -> f64 {
        self.weights_f64.iter().zip(phi).map(|(w, p)| w * p).sum()
    }
    /// Natural interval extension from basis enclosures.
    pub fn enclose_with(&self, phi: &[Interval]) -> Interval {
        let mut acc = Interval::ZERO;
        for (w, p) in self.weights_iv.iter().zip(phi) {
            if *w != Interval::ZERO {
                acc = acc + *w * *p;
            }
        }
        acc
    }
    /// The operations of one [`Combination::enclose`] over a box (`point`: over a box of
    /// one point, which needs no mean-value form), for the work budget.
    pub fn enclosure_cost(&self, basis: &dyn FunctionBasis, point: bool) -> u64 {
        let terms = self.weights.iter().filter(|w| !w.is_zero()).count() as u64;
        let natural = basis.cost() + terms;
        let ops = if point || basis.gradient_cost() == 0 {
            natural
        } else {
            let per_function = basis.gradient_cost() / basis.len().max(1) as u64 + 1;
            2 * natural + basis.gradient_cost() + terms * per_function
        };
        ops.saturating_mul(INTERVAL_OP)
    }
    /// The tightest enclosure robc has of g over the box: the natural extension intersected
    /// with the mean-value form g(mid) + sum_p g_p(box) (q_p - mid_p) when the basis gives
    /// gradients. Over a box of one point the mean-value form is the natural extension at
    /// that point plus a sum of terms times [0, 0], which the intersection discards, so it
    /// is not formed.
    pub fn enclose(&self, basis: &dyn FunctionBasis, q: &IntervalBox) -> Interval {
        let natural = self.enclose_with(&basis.eval_interval(q));
        if q.max_width() == 0.0 {
            return natural;
        }
        let Some(grad) = basis.gradient_interval(q) else {
            return natural;
        };
        let mid = q.midpoint();
        let mid_box = IntervalBox::new(mid.iter().map(|&x| Interval::point(x)).collect());
        let mut mv = self.enclose_with(&basis.eval_interval(&mid_box));
        for (p, side) in q.0.iter().enumerate() {
            let mut gp = Interval::ZERO;
            for (m, w) in self.weights_iv.iter().enumerate() {
                if *w != Interval::ZERO {
                    gp = gp + *w * grad[m][p];
                }
            }
            mv = mv + gp * (*side - Interval::point(mid[p]));
        }
        natural.intersect(mv).unwrap_or(natural)
    }
    /// A printable form `w_0 phi_0 + ...` with f64 weights (6 significant digits).
    pub fn display(&self, basis: &dyn FunctionBasis) -> String {
        let mut parts = Vec::new();
        for (m, w) in self.weights_f64.iter().enumerate() {
            if self.weights[m].is_zero() {
                continue;
            }
            let name = basis.name(m);
            parts.push(if name == "1" {
                crate::numfmt::significant(*w, 6)
            } else {
                format!("{} {}", crate::numfmt::significant(*w, 6), name)
            });
        }
        if parts.is_empty() {
            "0".to_string()
        } else {
            parts.join(" + ").replace("+ -", "- ")
        }
    }
}
