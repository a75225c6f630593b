//! The adapter from the derivation: consumes a [`Derivation`] (A** over its basis of
//! monomials in q and atoms, with compiled evaluators) and produces the synthesis inputs
//! ([`FunctionBasis`], [`CoefficientMatrix`]; the box Q comes from
//! [`Derivation::param_box`]).

use super::basis::{CoefficientMatrix, FunctionBasis};
use crate::cas::{Compiled, Interval, IntervalBox, Poly, Rational, Style};
use crate::derive::Derivation;

/// The basis phi_m of a derivation's numeric A**, compiled with its gradient.
pub struct DerivedBasis {
    values: Compiled,
    /// Outputs `m * n_params + p`: d phi_m / d q_p.
    gradient: Option<Compiled>,
    n_params: usize,
    names: Vec<String>,
}

impl DerivedBasis {
    /// The basis functions of a derivation's A**, compiled; `None` if they cannot be.
    pub fn new(d: &Derivation) -> Option<DerivedBasis> {
        let polys: Vec<Poly> = d
            .basis
            .iter()
            .map(|m| Poly::term(m.clone(), Rational::ONE))
            .collect();
        let values = d.compile(&polys).ok()?;
        let mut ctx = d.ctx.clone();
        let grads: Vec<Poly> = polys
            .iter()
            .flat_map(|p| d.params.iter().map(|&v| ctx.diff(p, v)).collect::<Vec<_>>())
            .collect();
        let gradient = Compiled::new(&ctx, &grads, &d.params).ok();
        let names = polys.iter().map(|p| d.print(p, Style::Plain)).collect();
        Some(DerivedBasis {
            values,
            gradient,
            n_params: d.params.len(),
            names,
        })
    }
}

impl FunctionBasis for DerivedBasis {
    fn len(&self) -> usize {
        self.names.len()
    }
    fn eval(&self, q: &[f64]) -> Vec<f64> {
        self.values.eval_f64(q)
    }
    fn eval_interval(&self, q: &IntervalBox) -> Vec<Interval> {
        // A domain error on the box gives no information: the whole line is a valid (useless)
        // enclosure, so proofs on that box fail rather than lie.
        self.values
            .eval_interval(&q.0)
            .unwrap_or_else(|_| vec![Interval::ENTIRE; self.names.len()])
    }
    fn gradient_interval(&self, q: &IntervalBox) -> Option<Vec<Vec<Interval>>> {
        let flat = self.gradient.as_ref()?.eval_interval(&q.0).ok()?;
        Some(
            flat.chunks(self.n_params)
                .map(<[Interval]>::to_vec)
                .collect(),
        )
    }
    fn name(&self, m: usize) -> String {
        self.names[m].clone()
    }
    fn cost(&self) -> u64 {
        self.values.cost()
    }
    fn gradient_cost(&self) -> u64 {
        self.gradient.as_ref().map_or(0, Compiled::cost)
    }
}

/// A** of a derivation over its basis, exactly.
pub fn coefficient_matrix(d: &Derivation) -> CoefficientMatrix {
    let size = d.big_n() + 1;
    let mut cm = CoefficientMatrix::zeros(size, d.basis.len());
    for (i, row) in d.a_star_star_basis.iter().enumerate() {
        for (j, entry) in row.iter().enumerate() {
            for (m, c) in entry {
                cm.set(i, j, *m, c.clone());
            }
        }
    }
    cm
}
