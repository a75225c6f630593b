//! The adapter from the derivation: consumes a [`Derivation`]'s compiled A~(q), b~(q) and
//! produces a [`ClosedLoopPlant`] for the verifier (A** is never touched).

use super::ClosedLoopPlant;
use crate::cas::{Interval, IntervalBox};
use crate::derive::Derivation;

/// A~ and b~ of a derivation, evaluated by its compiled evaluator.
pub struct DerivedPlant<'a> {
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
    fn enclose(&self, q: &IntervalBox) -> Option<(Vec<Vec<Interval>>, Vec<Interval>)> {
        let n = self.dim();
        let mut v = self.derivation.a_tilde_eval.eval_interval(&q.0).ok()?;
        let b = v.split_off(n * n);
        Some((v.chunks(n).map(<[Interval]>::to_vec).collect(), b))
    }
}
