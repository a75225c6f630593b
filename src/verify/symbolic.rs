//! The symbolic Hurwitz proof: consumes a [`Derivation`]'s A~(q), b~(q) (exact polynomials in
//! q and atoms) and the gains f, and proves det(sI - A~(q) - b~(q) f) Hurwitz on Q. The
//! closed-loop coefficients and the Lienard–Chipart determinants are computed exactly as
//! functions of q first (Berkowitz), so interval evaluation meets no cancellation between
//! intermediate products; each condition is then bounded below on sub-boxes of Q by the
//! intersection of its natural interval extension and its mean-value form.

use super::{Options, Proof, from_derive::DerivedPlant, subdivide};
use crate::cas::{
    Budget, Compiled, Interval, IntervalBox, Matrix, Measure, Poly, Rational, TooLarge,
    charpoly_within,
};
use crate::derive::Derivation;

/// det(sI - A~(q) - b~(q) f) as exact polynomials in q, s^N first (the coefficients 1, c_1,
/// ..., c_N). None when a gain is not finite; `TooLarge` past `budget`.
fn closed_loop_charpoly(
    d: &Derivation,
    f: &[f64],
    budget: &mut Budget,
) -> Option<Result<Vec<Poly>, TooLarge>> {
    let n = d.big_n();
    let fr: Vec<Rational> = f
        .iter()
        .map(|&x| Rational::from_f64(x))
        .collect::<Option<_>>()?;
    let at = &d.numeric.a_tilde;
    let bt = &d.numeric.b_tilde;
    let mut m: Matrix<Poly> = Matrix::zeros(n, n);
    for (i, bi) in bt.iter().enumerate() {
        for (j, fj) in fr.iter().enumerate() {
            m.set(i, j, at.get(i, j).add(&bi.scale(fj)));
        }
    }
    Some(charpoly_within(&m, budget))
}

/// The closed-loop Lienard–Chipart conditions as exact polynomials: the coefficients
/// c_1..c_N of det(sI - A~ - b~ f) = s^N + c_1 s^(N-1) + ..., then Delta_(N-1),
/// Delta_(N-3), ... of its Hurwitz matrix. None when a gain is not finite; `TooLarge` when
/// the expansion would pass `budget` (a closed loop of order N in many symbols has
/// determinants of millions of terms).
pub fn conditions(
    d: &Derivation,
    f: &[f64],
    budget: &mut Budget,
) -> Option<Result<Vec<Poly>, TooLarge>> {
    let n = d.big_n();
    let cp = match closed_loop_charpoly(d, f, budget)? {
        Ok(cp) => cp,
        Err(e) => return Some(Err(e)),
    };
    let mut out: Vec<Poly> = cp[1..].to_vec();
    let entry = |i: usize, j: usize| -> Poly {
        // Hurwitz matrix entry (0-based): c_(2j - i + 1), zero outside 0..=N.
        let k = 2 * j + 1;
        if k < i || k - i > n {
            Poly::zero()
        } else {
            cp[k - i].clone()
        }
    };
    let mut k = n.saturating_sub(1);
    while k >= 2 {
        let mut h: Matrix<Poly> = Matrix::zeros(k, k);
        for i in 0..k {
            for j in 0..k {
                h.set(i, j, entry(i, j));
            }
        }
        // det(H) = (-1)^k times the constant coefficient of det(sI - H).
        let cp_h = match charpoly_within(&h, budget) {
            Ok(c) => c,
            Err(e) => return Some(Err(e)),
        };
        let c = cp_h[k].clone();
        out.push(if k % 2 == 1 { c.neg() } else { c });
        k = k.saturating_sub(2);
    }
    Some(Ok(out))
}

/// The budget of [`conditions`] in the symbolic proof: the derivation's
/// ([`crate::derive::DERIVATION_WORK`] term products, [`crate::derive::DERIVATION_WORDS`]
/// words), which the examples' closed loops use a small part of.
fn conditions_budget() -> Budget {
    Budget::new(
        crate::derive::DERIVATION_WORK,
        crate::derive::DERIVATION_WORDS,
    )
}

/// Polynomials in q compiled for bounds on boxes: the first `n_coefficients` are the
/// closed-loop coefficients c_1..c_N (Kharitonov's theorem applies to them).
struct CompiledConditions<'a> {
    d: &'a Derivation,
    conds: Vec<Poly>,
    values: Compiled,
    /// Compiled on first need (most proofs finish with the natural extension).
    gradient: std::cell::OnceCell<Option<Compiled>>,
    n_params: usize,
    /// N: the conditions begin with the coefficients c_1..c_N ([`conditions`]).
    n_coefficients: usize,
}

impl<'a> CompiledConditions<'a> {
    fn new(d: &'a Derivation, conds: Vec<Poly>) -> Option<CompiledConditions<'a>> {
        let values = d.compile(&conds).ok()?;
        Some(CompiledConditions {
            d,
            conds,
            values,
            gradient: std::cell::OnceCell::new(),
            n_params: d.params.len(),
            n_coefficients: d.big_n(),
        })
    }

    fn gradient(&self) -> Option<&Compiled> {
        self.gradient
            .get_or_init(|| {
                let mut ctx = self.d.ctx.clone();
                let grads: Vec<Poly> = self
                    .conds
                    .iter()
                    .flat_map(|c| {
                        self.d
                            .params
                            .iter()
                            .map(|&v| ctx.diff(c, v))
                            .collect::<Vec<_>>()
                    })
                    .collect();
                Compiled::new(&ctx, &grads, &self.d.params).ok()
            })
            .as_ref()
    }

    /// The natural interval extension of every condition on the box.
    fn natural(&self, q: &IntervalBox, spent: &std::cell::Cell<u64>) -> Option<Vec<Interval>> {
        charge(spent, &self.values);
        self.values.eval_interval(&q.0).ok()
    }

    /// The mean-value form g(q0) + sum_p dg/dq_p(B) (B_p - q0_p) of every condition on the
    /// box B with centre q0: Ok(None) when the gradient is not available (not compiled, or
    /// not finite on the box), Err(()) on a domain error at the centre.
    fn mean_value(
        &self,
        q: &IntervalBox,
        spent: &std::cell::Cell<u64>,
    ) -> Result<Option<Vec<Interval>>, ()> {
        let Some(g) = self.gradient() else {
            return Ok(None);
        };
        charge(spent, g);
        charge(spent, &self.values);
        let Ok(grad) = g.eval_interval(&q.0) else {
            return Ok(None);
        };
        let mid = q.midpoint();
        let mid_iv: Vec<Interval> = mid.iter().map(|&x| Interval::point(x)).collect();
        let at_mid = self.values.eval_interval(&mid_iv).map_err(|_| ())?;
        Ok(Some(
            (0..at_mid.len())
                .map(|c| {
                    let mut mv = at_mid[c];
                    for p in 0..self.n_params {
                        mv = mv + grad[c * self.n_params + p] * (q.0[p] - Interval::point(mid[p]));
                    }
                    mv
                })
                .collect(),
        ))
    }

    /// Whether the box is proven: every condition bounded below by a positive number (its
    /// natural extension, else that intersected with its mean-value form), else Kharitonov's
    /// theorem on the closed-loop coefficients c_1..c_N (the first N conditions) enclosed the
    /// same two ways. Lightly damped loops make the Hurwitz determinants small differences of
    /// large terms, far harder to bound than the coefficients they come from. None on a
    /// domain error. Adds the operations spent to `spent` (the compiled programs'
    /// [`Compiled::cost`]): the gradient of conditions over deeply nested functions of q can
    /// be far larger than the conditions themselves.
    fn box_proven(&self, q: &IntervalBox, spent: &std::cell::Cell<u64>) -> Option<bool> {
        let natural = self.natural(q, spent)?;
        if natural.iter().all(|i| i.lo > 0.0) {
            return Some(true);
        }
        let coefficients_proven = |enclosed: &[Interval]| {
            let coefs: Vec<Interval> = std::iter::once(Interval::ONE)
                .chain(enclosed.iter().take(self.n_coefficients).copied())
                .collect();
            coefs.len() == self.n_coefficients + 1 && super::sampled::kharitonov(&coefs)
        };
        let mean_value = match self.mean_value(q, spent) {
            Ok(Some(mv)) => mv,
            Ok(None) => return Some(coefficients_proven(&natural)),
            Err(()) => return None,
        };
        if natural
            .iter()
            .zip(&mean_value)
            .all(|(nat, mv)| nat.lo.max(mv.lo) > 0.0)
        {
            return Some(true);
        }
        // Both enclose every coefficient on the box, so their intersection does (an empty
        // one means neither is trustworthy here: nothing is claimed).
        let coefs: Option<Vec<Interval>> = natural
            .iter()
            .zip(&mean_value)
            .take(self.n_coefficients)
            .map(|(nat, mv)| nat.intersect(*mv))
            .collect();
        Some(coefs.is_some_and(|c| coefficients_proven(&c)))
    }
}

/// Adds a compiled program's [`Compiled::cost`] to `spent`.
fn charge(spent: &std::cell::Cell<u64>, c: &Compiled) {
    spent.set(spent.get().saturating_add(c.cost()));
}

/// The continuous closed loop's coefficients c_1..c_N of det(sI - A~(q) - b~(q) f) as exact
/// polynomials in q, compiled, for enclosures on boxes (the sampled-data proof's limit as
/// the period goes to 0, method.md section 6a).
pub struct ClosedLoopCoefficients<'a> {
    compiled: CompiledConditions<'a>,
}

impl<'a> ClosedLoopCoefficients<'a> {
    /// The coefficients for gains f, within the symbolic proof's budget; None when a gain is
    /// not finite, the expansion is too large or cannot be compiled.
    pub fn new(d: &'a Derivation, f: &[f64]) -> Option<ClosedLoopCoefficients<'a>> {
        let cp = closed_loop_charpoly(d, f, &mut conditions_budget())?.ok()?;
        let compiled = CompiledConditions::new(d, cp[1..].to_vec())?;
        Some(ClosedLoopCoefficients { compiled })
    }

    /// The operations of one [`ClosedLoopCoefficients::enclose`] (values, gradient and
    /// values at the centre).
    pub fn cost(&self) -> u64 {
        let gradient = self.compiled.gradient().map_or(0, Compiled::cost);
        2 * self.compiled.values.cost() + gradient
    }

    /// c_1..c_N enclosed on the box: the natural extension intersected with the mean-value
    /// form (when the gradient is finite there). None on a domain error or when the two do
    /// not meet.
    pub fn enclose(&self, q: &IntervalBox) -> Option<Vec<Interval>> {
        let spent = std::cell::Cell::new(0);
        let natural = self.compiled.natural(q, &spent)?;
        match self.compiled.mean_value(q, &spent).ok()? {
            None => Some(natural),
            Some(mv) => natural
                .iter()
                .zip(&mv)
                .map(|(a, b)| a.intersect(*b))
                .collect(),
        }
    }
}

/// The term evaluations the symbolic proof may spend in all: a box costs about the
/// conditions' terms times (2 + the parameters that vary), its natural extension, its
/// midpoint and its gradient. Large loops in many parameters have conditions of tens of
/// thousands of terms, where this bounds the proof to some tens of seconds and leaves the
/// rest to the Kharitonov proof ([`super::certify`]); a 13th-order loop in three parameters
/// (6,501 terms) needs about 3,000 boxes, within it.
pub const SYMBOLIC_WORK: u64 = 200_000_000;

/// How many boxes the symbolic proof of conditions with `terms` terms in all may examine
/// on `q` within [`SYMBOLIC_WORK`] (at least one, at most `max_boxes`).
pub fn box_budget(terms: usize, q: &IntervalBox, max_boxes: usize) -> usize {
    let varying = q.0.iter().filter(|s| s.lo != s.hi).count() as u64;
    let per_box = (terms as u64).max(1).saturating_mul(2 + varying);
    usize::try_from(SYMBOLIC_WORK / per_box)
        .unwrap_or(usize::MAX)
        .clamp(1, max_boxes.max(1))
}

/// Proves the closed loop Hurwitz on `q` by bounding every symbolic condition below on a
/// subdivision of Q, within [`SYMBOLIC_WORK`].
pub fn prove(d: &Derivation, f: &[f64], q: &IntervalBox, opts: &Options) -> Proof {
    let conds = match conditions(d, f, &mut conditions_budget()) {
        None => {
            return Proof::Undecided {
                q: q.midpoint(),
                reason: "a gain is not a finite number".into(),
            };
        }
        Some(Err(e)) => {
            let (what, reached, limit) = match e.measure {
                Measure::Work => ("term products", e.reached, e.limit),
                Measure::Size => ("words of terms", e.reached, e.limit),
            };
            return Proof::Undecided {
                q: q.midpoint(),
                reason: format!(
                    "the closed loop's Lienard-Chipart conditions grow too large to expand \
                     exactly (they would have reached {reached:.2e} {what}; the limit is {limit:.2e})",
                    reached = reached as f64,
                    limit = limit as f64
                ),
            };
        }
        Some(Ok(c)) => c,
    };
    let terms = conds.iter().map(Poly::len).sum();
    let Some(cc) = CompiledConditions::new(d, conds) else {
        return Proof::Undecided {
            q: q.midpoint(),
            reason: "the closed-loop conditions could not be compiled".into(),
        };
    };
    let plant = DerivedPlant { derivation: d };
    let opts = Options {
        max_boxes: box_budget(terms, q, opts.max_boxes),
        ..*opts
    };
    let spent = std::cell::Cell::new(0u64);
    subdivide(
        &plant,
        f,
        q,
        &opts,
        "a Lienard-Chipart condition stayed unproven",
        &|b| {
            if spent.get() > SYMBOLIC_WORK {
                return None;
            }
            Some(cc.box_proven(b, &spent).unwrap_or(false))
        },
    )
}
