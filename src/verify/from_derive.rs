//! The adapter from the derivation: consumes a [`Derivation`]'s compiled A~(q), b~(q) and
//! produces a [`ClosedLoopPlant`] for the verifier (A** is never touched).

use super::ClosedLoopPlant;
use crate::cas::{Interval, IntervalBox, Poly, Rational, Var};
use crate::derive::Derivation;

/// A~ and b~ of a derivation, evaluated by its compiled evaluator.
pub struct DerivedPlant<'a> {
    /// The derivation whose evaluators give the plant.
    pub derivation: &'a Derivation,
}

impl ClosedLoopPlant for DerivedPlant<'_> {
    fn dim(&self) -> usize {
        self.derivation.big_n()
    }
    fn eval(&self, q: &[f64]) -> (Vec<Vec<f64>>, Vec<f64>) {
        let n = self.dim();
        let (a, b) = self.derivation.a_tilde_at(q);
        (a.chunks(n).map(<[f64]>::to_vec).collect(), b)
    }
    fn exact(&self, q: &[f64]) -> Option<(Vec<Vec<Rational>>, Vec<Rational>)> {
        let d = self.derivation;
        let n = self.dim();
        let qr: Vec<Rational> = q
            .iter()
            .map(|&x| Rational::from_f64(x))
            .collect::<Option<_>>()?;
        let symbol = |v: Var| d.params.iter().position(|&w| w == v).map(|k| qr[k].clone());
        let eval = |p: &Poly| d.ctx.eval_exact(p, &symbol);
        let a: Vec<Rational> = d
            .numeric
            .a_tilde
            .data
            .iter()
            .map(eval)
            .collect::<Option<_>>()?;
        let b: Vec<Rational> = d.numeric.b_tilde.iter().map(eval).collect::<Option<_>>()?;
        Some((a.chunks(n).map(<[Rational]>::to_vec).collect(), b))
    }
    fn enclose(&self, q: &IntervalBox) -> Option<(Vec<Vec<Interval>>, Vec<Interval>)> {
        let n = self.dim();
        let mut v = self.derivation.a_tilde_eval.eval_interval(&q.0).ok()?;
        let b = v.split_off(n * n);
        Some((v.chunks(n).map(<[Interval]>::to_vec).collect(), b))
    }
}
