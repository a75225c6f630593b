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
use std::collections::HashMap;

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
                    root_interval(self.poly_interval(*a, scratch)?, *kk).map_err(|d| (k, d))?
                }
                SlotOp::Func(f, args) => {
                    let mut a = [Interval::ZERO; 2];
                    for (j, &ai) in args.iter().enumerate().take(2) {
                        a[j] = self.poly_interval(ai, scratch)?;
                    }
                    apply_interval(*f, &a[..args.len().min(2)]).map_err(|d| (k, d))?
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
