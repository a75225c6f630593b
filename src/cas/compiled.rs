//! A flat evaluation form of a set of polynomials: consumes `Poly`s over a [`Context`] whose
//! only free symbols are given inputs (the uncertain parameters), produces a [`Compiled`]
//! program that evaluates all of them in f64 or in intervals without touching the context
//! (method.md sections 4-6 evaluate A** millions of times over boxes of Q).

use super::context::{Atom, Context, VarKind, apply_f64, apply_interval, root_interval};
use super::from_ir::PI;
use super::interval::{DomainError, Interval};
use super::poly::{Poly, Var};
use crate::ir::Func;
use crate::numeric::math;
use std::collections::{BTreeMap, HashMap};

/// How one slot (a variable's value) is computed.
#[derive(Clone, Debug)]
enum SlotOp {
    /// Input number `i`.
    Input(usize),
    /// A fixed value (pi) with its enclosure.
    Const(f64, Interval),
    /// `f(polys[args])`.
    Func(Func, Vec<usize>),
    /// `polys[arg]^(1/k)`.
    Root(usize, u32),
}

#[derive(Clone, Debug)]
struct Term {
    coef: f64,
    coef_iv: Interval,
    /// (slot, exponent).
    factors: Vec<(usize, i32)>,
    /// Per factor, its entry in [`Compiled::powers`] (`NO_POWER` for an exponent of 1).
    powers: Vec<u32>,
}

/// The largest expansion [`Compiled::tighter`] forms (terms of the centred form).
const CENTRED_TERMS: usize = 4096;

/// [`Term::powers`] of a factor with exponent 1 (the slot's value itself).
const NO_POWER: u32 = u32::MAX;

/// Polynomials compiled to slots and term lists (see the module docs).
#[derive(Clone, Debug)]
pub struct Compiled {
    n_inputs: usize,
    /// Slot programs in dependency order; slot `k` may use polys that use slots `< k`.
    slots: Vec<SlotOp>,
    /// Every compiled polynomial: the outputs first, then atom arguments.
    polys: Vec<Vec<Term>>,
    n_outputs: usize,
    /// The context variable behind each slot.
    slot_vars: Vec<Var>,
    /// Every distinct (slot, exponent != 1) of the terms: an interval evaluation computes
    /// each power once per box instead of once per term that has it.
    powers: Vec<(usize, i32)>,
}

/// A symbol that is neither an input nor a known constant.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnboundSymbol(pub String);

impl Compiled {
    /// Compiles `polys`; `inputs[i]` is the symbol bound to input `i` at evaluation.
    pub fn new(ctx: &Context, polys: &[Poly], inputs: &[Var]) -> Result<Compiled, UnboundSymbol> {
        let mut c = Compiled {
            n_inputs: inputs.len(),
            slots: Vec::new(),
            polys: Vec::new(),
            n_outputs: polys.len(),
            slot_vars: Vec::new(),
            powers: Vec::new(),
        };
        let mut power_of: HashMap<(usize, i32), u32> = HashMap::new();
        let mut slot_of: HashMap<Var, usize> = HashMap::new();
        for (i, &v) in inputs.iter().enumerate() {
            slot_of.insert(v, c.slots.len());
            c.slots.push(SlotOp::Input(i));
            c.slot_vars.push(v);
        }
        // Reserve the output polys, then fill them (atom arguments are appended after).
        c.polys = vec![Vec::new(); polys.len()];
        for (i, p) in polys.iter().enumerate() {
            let t = c.compile_poly(ctx, p, &mut slot_of, &mut power_of)?;
            c.polys[i] = t;
        }
        Ok(c)
    }

    fn compile_poly(
        &mut self,
        ctx: &Context,
        p: &Poly,
        slot_of: &mut HashMap<Var, usize>,
        power_of: &mut HashMap<(usize, i32), u32>,
    ) -> Result<Vec<Term>, UnboundSymbol> {
        let mut terms = Vec::with_capacity(p.len());
        for (m, coef) in p.terms() {
            let mut factors = Vec::with_capacity(m.len());
            let mut powers = Vec::with_capacity(m.len());
            for &(v, e) in m.iter() {
                let slot = self.slot(ctx, v, slot_of, power_of)?;
                factors.push((slot, e));
                powers.push(if e == 1 {
                    NO_POWER
                } else {
                    *power_of.entry((slot, e)).or_insert_with(|| {
                        self.powers.push((slot, e));
                        (self.powers.len() - 1) as u32
                    })
                });
            }
            terms.push(Term {
                coef: coef.to_f64(),
                coef_iv: coef.to_interval(),
                factors,
                powers,
            });
        }
        Ok(terms)
    }

    fn slot(
        &mut self,
        ctx: &Context,
        v: Var,
        slot_of: &mut HashMap<Var, usize>,
        power_of: &mut HashMap<(usize, i32), u32>,
    ) -> Result<usize, UnboundSymbol> {
        if let Some(&s) = slot_of.get(&v) {
            return Ok(s);
        }
        let op = match ctx.kind(v) {
            VarKind::Symbol(name) if name == PI => {
                SlotOp::Const(std::f64::consts::PI, Interval::around(std::f64::consts::PI))
            }
            VarKind::Symbol(name) => return Err(UnboundSymbol(name.clone())),
            VarKind::Atom(Atom::Root(p, k)) => {
                let t = self.compile_poly(ctx, p, slot_of, power_of)?;
                self.polys.push(t);
                SlotOp::Root(self.polys.len() - 1, *k)
            }
            VarKind::Atom(Atom::Func(f, args)) => {
                let mut idx = Vec::with_capacity(args.len());
                for a in args {
                    let t = self.compile_poly(ctx, a, slot_of, power_of)?;
                    self.polys.push(t);
                    idx.push(self.polys.len() - 1);
                }
                SlotOp::Func(*f, idx)
            }
        };
        let s = self.slots.len();
        self.slots.push(op);
        self.slot_vars.push(v);
        slot_of.insert(v, s);
        Ok(s)
    }

    /// The number of inputs (one per parameter, in order).
    pub fn n_inputs(&self) -> usize {
        self.n_inputs
    }

    /// The operations of one evaluation (slots, powers, and every term's factors and
    /// coefficient), an estimate for the work budgets of the stages that evaluate it.
    pub fn cost(&self) -> u64 {
        let terms: usize = self
            .polys
            .iter()
            .flat_map(|p| p.iter().map(|t| t.factors.len() + 1))
            .sum();
        (self.slots.len() + self.powers.len() + terms) as u64
    }

    /// The number of outputs (one per compiled polynomial).
    pub fn n_outputs(&self) -> usize {
        self.n_outputs
    }

    /// The context variable of slot `k` (to name the atom of a domain error).
    pub fn slot_var(&self, k: usize) -> Var {
        self.slot_vars[k]
    }

    fn poly_f64(&self, i: usize, slots: &[f64]) -> f64 {
        let mut sum = 0.0;
        for t in &self.polys[i] {
            let mut x = t.coef;
            for &(s, e) in &t.factors {
                x *= if e == 1 {
                    slots[s]
                } else {
                    math::powi(slots[s], e)
                };
            }
            sum += x;
        }
        sum
    }

    /// Evaluates every output at `q` into `out` (length `n_outputs`), using `scratch` for the
    /// slot values (no allocation after the first call).
    pub fn eval_f64_into(&self, q: &[f64], scratch: &mut Vec<f64>, out: &mut [f64]) {
        scratch.clear();
        for op in &self.slots {
            let v = match op {
                SlotOp::Input(i) => q[*i],
                SlotOp::Const(x, _) => *x,
                SlotOp::Root(a, k) => {
                    let x = self.poly_f64(*a, scratch);
                    match k {
                        1 => x,
                        2 => x.sqrt(),
                        _ => x.signum() * math::powf(x.abs(), 1.0 / *k as f64),
                    }
                }
                SlotOp::Func(f, args) => {
                    let mut a = [0.0; 2];
                    for (j, &ai) in args.iter().enumerate().take(2) {
                        a[j] = self.poly_f64(ai, scratch);
                    }
                    apply_f64(*f, &a[..args.len().min(2)])
                }
            };
            scratch.push(v);
        }
        for (i, o) in out.iter_mut().enumerate().take(self.n_outputs) {
            *o = self.poly_f64(i, scratch);
        }
    }

    /// Evaluates every output at `q`.
    pub fn eval_f64(&self, q: &[f64]) -> Vec<f64> {
        let mut scratch = Vec::with_capacity(self.slots.len());
        let mut out = vec![0.0; self.n_outputs];
        self.eval_f64_into(q, &mut scratch, &mut out);
        out
    }

    /// Encloses polynomial `i`; `scratch` holds the slots' values, then one entry per
    /// [`Compiled::powers`] (NaN until computed; a NaN power is merely computed again).
    fn poly_interval(
        &self,
        i: usize,
        scratch: &mut [Interval],
    ) -> Result<Interval, (usize, DomainError)> {
        let n_slots = self.slots.len();
        let mut sum = Interval::ZERO;
        for t in &self.polys[i] {
            let mut x = t.coef_iv;
            for (&(s, e), &k) in t.factors.iter().zip(&t.powers) {
                x = x * if k == NO_POWER {
                    scratch[s]
                } else {
                    let cached = scratch[n_slots + k as usize];
                    if cached.is_nan() {
                        let v = scratch[s].powi(e).map_err(|d| (s, d))?;
                        scratch[n_slots + k as usize] = v;
                        v
                    } else {
                        cached
                    }
                };
            }
            sum = sum + x;
        }
        Ok(sum)
    }

    /// The natural enclosure `natural` of `polys[i]` over the box `q` intersected with its
    /// centred form, when the poly is a polynomial in the inputs alone: expanded exactly
    /// in intervals about the box's midpoint m (q = m + t), sum_a c_a t^a with t in q - m
    /// and even powers of t nonnegative. The expansion meets no cancellation between
    /// large terms: (q - 1)^2 + 1e-12 expanded about q = 1 is t^2 + 1e-12, which the
    /// natural extension of q^2 - 2q + 1 + 1e-12 does not show positive on any box of
    /// width above 1e-12. None when the poly has other factors, an exponent outside 0..=64, or
    /// more than [`CENTRED_TERMS`] terms in the expansion.
    fn tighter(&self, i: usize, natural: Interval, q: &[Interval]) -> Option<Interval> {
        let mid: Vec<f64> = q.iter().map(|x| x.midpoint()).collect();
        let offset: Vec<Interval> = q
            .iter()
            .zip(&mid)
            .map(|(x, &m)| *x - Interval::point(m))
            .collect();
        let mut expanded: BTreeMap<Vec<i32>, Interval> = BTreeMap::new();
        for t in &self.polys[i] {
            let mut partial: Vec<(Vec<i32>, Interval)> = vec![(vec![0; q.len()], t.coef_iv)];
            for &(s, e) in &t.factors {
                let SlotOp::Input(j) = self.slots[s] else {
                    return None;
                };
                if !(0..=64).contains(&e) || partial.len() * (e as usize + 1) > CENTRED_TERMS {
                    return None;
                }
                let m = Interval::point(mid[j]);
                let mut next = Vec::with_capacity(partial.len() * (e as usize + 1));
                for (alpha, c) in &partial {
                    // (m + t)^e = sum_k binom(e, k) m^(e - k) t^k.
                    let mut binom: u128 = 1;
                    for k in 0..=e {
                        let b = binom as f64;
                        let b = if binom < (1u128 << 53) {
                            Interval::point(b)
                        } else {
                            Interval::around(b)
                        };
                        let mut a = alpha.clone();
                        a[j] += k;
                        next.push((a, *c * b * m.powi(e - k).ok()?));
                        binom = binom * (e - k) as u128 / (k + 1) as u128;
                    }
                }
                partial = next;
            }
            for (alpha, c) in partial {
                let slot = expanded.entry(alpha).or_insert(Interval::ZERO);
                *slot = *slot + c;
            }
            if expanded.len() > CENTRED_TERMS {
                return None;
            }
        }
        let mut sum = Interval::ZERO;
        for (alpha, c) in &expanded {
            let mut x = *c;
            for (j, &k) in alpha.iter().enumerate() {
                if k > 0 {
                    x = x * offset[j].powi(k).ok()?;
                }
            }
            sum = sum + x;
        }
        natural.intersect(sum)
    }

    /// Encloses every output over the box `q` into `out`. On a domain error (a denominator
    /// that can vanish, sqrt of something that can be negative, ...) returns the slot whose
    /// evaluation failed (see [`Compiled::slot_var`]) and the reason.
    pub fn eval_interval_into(
        &self,
        q: &[Interval],
        scratch: &mut Vec<Interval>,
        out: &mut [Interval],
    ) -> Result<(), (usize, DomainError)> {
        let unknown = Interval {
            lo: f64::NAN,
            hi: f64::NAN,
        };
        scratch.clear();
        scratch.resize(self.slots.len() + self.powers.len(), unknown);
        for (k, op) in self.slots.iter().enumerate() {
            let v = match op {
                SlotOp::Input(i) => q[*i],
                SlotOp::Const(_, iv) => *iv,
                SlotOp::Root(a, kk) => {
                    let mut arg = self.poly_interval(*a, scratch)?;
                    // A denominator (`Root(p, 1)`, inverted where it is used) whose natural
                    // extension contains 0, or an even root's argument that reaches below
                    // 0: the natural extension may not exclude a value the argument cannot
                    // take (issue 18 item 8), and its centred form is tighter on small
                    // boxes. Elsewhere the natural extension is kept as it is.
                    let doubt = (arg.lo <= 0.0 && arg.hi >= 0.0) || (*kk % 2 == 0 && arg.lo < 0.0);
                    if doubt && let Some(t) = self.tighter(*a, arg, q) {
                        arg = t;
                    }
                    root_interval(arg, *kk).map_err(|d| (k, d))?
                }
                SlotOp::Func(f, args) => {
                    let mut a = [Interval::ZERO; 2];
                    let n = args.len().min(2);
                    for (j, &ai) in args.iter().enumerate().take(2) {
                        a[j] = self.poly_interval(ai, scratch)?;
                    }
                    match apply_interval(*f, &a[..n]) {
                        Ok(v) => v,
                        Err(d) => {
                            for (j, &ai) in args.iter().enumerate().take(2) {
                                a[j] = self.tighter(ai, a[j], q).unwrap_or(a[j]);
                            }
                            apply_interval(*f, &a[..n]).map_err(|_| (k, d))?
                        }
                    }
                }
            };
            scratch[k] = v;
        }
        for (i, o) in out.iter_mut().enumerate().take(self.n_outputs) {
            *o = self.poly_interval(i, scratch)?;
        }
        Ok(())
    }

    /// Encloses every output over the box `q`.
    pub fn eval_interval(&self, q: &[Interval]) -> Result<Vec<Interval>, (usize, DomainError)> {
        let mut scratch = Vec::with_capacity(self.slots.len() + self.powers.len());
        let mut out = vec![Interval::ZERO; self.n_outputs];
        self.eval_interval_into(q, &mut scratch, &mut out)?;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cas::Rational;

    /// Issue 18 item 8: 1 / ((q - 1)^2 + 1e-12) is continuous on [0, 2]; the natural
    /// extension of the expanded denominator cannot show it on any box around 1 wider than
    /// about 1e-12, the centred form can on these.
    #[test]
    fn a_denominator_that_cannot_vanish_is_enclosed_near_its_minimum() {
        let mut ctx = Context::new();
        let q = ctx.symbol("q");
        let qp = Poly::var(q);
        let tiny = Rational::new(1, 1_000_000_000_000);
        let den = qp
            .sub(&Poly::one())
            .pow(2)
            .add(&Poly::constant(tiny.clone()));
        let f = ctx.recip(&den).unwrap();
        let c = Compiled::new(&ctx, std::slice::from_ref(&f), &[q]).unwrap();
        // Boxes around 1 and a small one with 1 at its edge (on a wide box with the minimum
        // at its edge the centred form is not enough; the derivation bisects to small ones).
        for (lo, hi) in [
            (0.0, 2.0),
            (0.9, 1.1),
            (1.0 - 1e-7, 1.0 + 1e-7),
            (1.0, 1.0 + 1e-7),
        ] {
            let v = c
                .eval_interval(&[Interval::new(lo, hi)])
                .expect("continuous");
            // Within 1 % of the true range: the constant term about q = 1 is 1e-12 to the
            // rounding of terms of size 1.
            assert!(v[0].lo > 0.0 && v[0].hi <= 1.01e12, "{v:?}");
            // The value at the minimum lies inside.
            if lo <= 1.0 && 1.0 <= hi {
                assert!(v[0].hi >= 1.0e12 * (1.0 - 1e-9), "{v:?}");
            }
        }
        // A denominator that does vanish on the box still fails there.
        let vanishing = ctx.recip(&qp.sub(&Poly::one()).pow(2)).unwrap();
        let c = Compiled::new(&ctx, std::slice::from_ref(&vanishing), &[q]).unwrap();
        assert!(c.eval_interval(&[Interval::new(0.5, 1.5)]).is_err());
    }

    proptest::proptest! {
        /// The centred form is an enclosure: on random boxes of random polynomials in two
        /// inputs (degree up to 6), every value at random points of the box lies in the
        /// enclosure of 1 / p or sqrt(p) wherever the evaluation succeeds.
        #[test]
        fn centred_enclosures_contain_the_values(
            coefs in proptest::collection::vec(-3i64..=3, 1..8),
            exps in proptest::collection::vec((0i32..=3, 0i32..=3), 8),
            shift in -2.0f64..2.0,
            (lo0, w0, lo1, w1) in (-2.0f64..2.0, 0.0f64..1.0, -2.0f64..2.0, 0.0f64..1.0),
            ts in proptest::collection::vec((0.0f64..=1.0, 0.0f64..=1.0), 6),
        ) {
            let mut ctx = Context::new();
            let (x, y) = (ctx.symbol("x"), ctx.symbol("y"));
            let shift = num_rational::BigRational::from_float(shift).unwrap();
            let mut p = Poly::constant(Rational::from_big(shift));
            for (c, (ex, ey)) in coefs.iter().zip(&exps) {
                let term = Poly::var(x).pow(*ex as u32).mul(&Poly::var(y).pow(*ey as u32));
                p = p.add(&term.scale(&Rational::new(*c, 1)));
            }
            if p.is_zero() {
                return Ok(());
            }
            let (Ok(f), Ok(g)) = (ctx.recip(&p), ctx.root(&p, 2)) else {
                // A negative constant has no square root: nothing to enclose.
                return Ok(());
            };
            let c = Compiled::new(&ctx, &[f.clone(), g.clone()], &[x, y]).unwrap();
            let bx = [Interval::new(lo0, lo0 + w0), Interval::new(lo1, lo1 + w1)];
            let Ok(v) = c.eval_interval(&bx) else {
                return Ok(());
            };
            for (tx, ty) in ts {
                let at = [lo0 + tx * w0, lo1 + ty * w1];
                let want = [&f, &g].map(|e| {
                    ctx.eval_f64(e, &|s| Some(if s == x { at[0] } else { at[1] }))
                });
                for (iv, w) in v.iter().zip(want) {
                    if w.is_finite() {
                        let slack = 1e-9 * w.abs().max(1.0);
                        proptest::prop_assert!(
                            iv.lo - slack <= w && w <= iv.hi + slack,
                            "{w} outside {iv:?} at {at:?}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn compiled_agrees_with_context_evaluation() {
        let mut ctx = Context::new();
        let q = ctx.symbol("q");
        let r = ctx.symbol("r");
        let (qp, rp) = (Poly::var(q), Poly::var(r));
        let s = ctx.func(Func::Sin, vec![qp.mul(&rp)]).unwrap();
        let inv = ctx.recip(&Poly::one().add(&qp.pow(2))).unwrap();
        let sq = ctx.root(&rp.add(&Poly::int(2)), 2).unwrap();
        let p1 = s.mul(&inv).add(&sq.scale(&Rational::new(1, 3)));
        let p2 = qp.pow(3).sub(&rp);
        let c = Compiled::new(&ctx, &[p1.clone(), p2.clone()], &[q, r]).unwrap();
        let at = [0.3, -0.7];
        let want: Vec<f64> = [&p1, &p2]
            .iter()
            .map(|p| ctx.eval_f64(p, &|v| Some(if v == q { at[0] } else { at[1] })))
            .collect();
        let got = c.eval_f64(&at);
        for (a, b) in got.iter().zip(&want) {
            assert!((a - b).abs() < 1e-14, "{a} vs {b}");
        }
        let iv = c
            .eval_interval(&[Interval::new(0.2, 0.4), Interval::new(-0.8, -0.6)])
            .unwrap();
        assert!(iv[0].contains(want[0]) && iv[1].contains(want[1]));
        // sqrt(r + 2) over r in [-3, 0] fails, naming the sqrt atom.
        let err = c
            .eval_interval(&[Interval::new(0.0, 1.0), Interval::new(-3.0, 0.0)])
            .unwrap_err();
        assert_eq!(err.1, DomainError::SqrtOfNegative);
        assert!(matches!(
            ctx.atom(c.slot_var(err.0)),
            Some(Atom::Root(_, 2))
        ));
        // An unbound symbol is reported.
        let z = Poly::var(ctx.symbol("z"));
        assert_eq!(
            Compiled::new(&ctx, &[z], &[q]).unwrap_err(),
            UnboundSymbol("z".into())
        );
    }
}
