//! The simulator's plants compiled from the checked model: [`NonlinearPlant`] (the
//! nonlinear form with its exact Jacobian) and [`LinearPlant`] (A, b, c evaluated), both
//! running programs of the expression compiler (`crate::program`).

use crate::ir::{Expr, ExprKind, Model};
use crate::program::{Program, compile, compile_with_gradient, eval_const};
use crate::sim::core::{Math, Plant};

fn with_params(mut p: Program, params: &[f64]) -> Program {
    p.set_params(params);
    p
}

/// The parameter-independent part of a compiled nonlinear plant: the programs of its exact
/// Jacobian and output gradient (`crate::program::compile_with_gradient`), compiled once per
/// model and shared by every run.
#[derive(Clone, Debug)]
pub struct Jacobians {
    der_jac: Program,
    output_grad: Option<Program>,
    math: &'static Math,
}

impl Jacobians {
    /// `None` if the model has no nonlinear form. Plants made from these
    /// ([`NonlinearPlant::with_jacobians`]) run with `math`.
    pub fn new(math: &'static Math, model: &Model) -> Option<Jacobians> {
        let nl = model.nonlinear.as_ref()?;
        let ders: Vec<&Expr> = nl.der.iter().collect();
        let n = model.states.len();
        let output_is_state = matches!(model.output.expr.kind, ExprKind::State(_));
        Some(Jacobians {
            der_jac: compile_with_gradient(math, model, &ders, n + 1).fused(),
            output_grad: (!output_is_state)
                .then(|| compile_with_gradient(math, model, &[&model.output.expr], n).fused()),
            math,
        })
    }
}

/// The nonlinear model `der x = f(x, u, w, q)` with y = h(x, w, q), compiled.
#[derive(Clone, Debug)]
pub struct NonlinearPlant {
    der: Program,
    /// f and its derivatives with respect to the states and u (see
    /// [`compile_with_gradient`]).
    der_jac: Program,
    /// The output program, or `None` when the output is simply a state.
    output: Option<Program>,
    /// The output and its gradient with respect to the states.
    output_grad: Option<Program>,
    output_state: usize,
    n: usize,
    m: usize,
    math: &'static Math,
}

impl NonlinearPlant {
    /// Compiles the model's nonlinear form for parameter values `params`, to run with
    /// `math`; `None` if the model has no nonlinear form.
    pub fn new(math: &'static Math, model: &Model, params: &[f64]) -> Option<NonlinearPlant> {
        Self::with_jacobians(model, params, &Jacobians::new(math, model)?)
    }

    /// Like [`NonlinearPlant::new`], with the Jacobian programs compiled beforehand (whose
    /// maths the plant uses).
    pub fn with_jacobians(
        model: &Model,
        params: &[f64],
        jacobians: &Jacobians,
    ) -> Option<NonlinearPlant> {
        let nl = model.nonlinear.as_ref()?;
        let ders: Vec<&Expr> = nl.der.iter().collect();
        let output_is_state = matches!(model.output.expr.kind, ExprKind::State(_));
        let math = jacobians.math;
        Some(NonlinearPlant {
            der: compile(math, model, params, &ders).fused(),
            der_jac: with_params(jacobians.der_jac.clone(), params),
            output: (!output_is_state)
                .then(|| compile(math, model, params, &[&model.output.expr]).fused()),
            output_grad: jacobians
                .output_grad
                .clone()
                .map(|p| with_params(p, params)),
            output_state: match model.output.expr.kind {
                ExprKind::State(i) => i,
                _ => 0,
            },
            n: model.states.len(),
            m: model.disturbances.len(),
            math,
        })
    }
    /// Instructions in the derivative program.
    pub fn instructions(&self) -> usize {
        self.der.len()
    }
}

impl Plant for NonlinearPlant {
    fn math(&self) -> Math {
        *self.math
    }
    fn n_states(&self) -> usize {
        self.n
    }
    fn n_disturbances(&self) -> usize {
        self.m
    }
    fn derivatives(&mut self, x: &[f64], u: f64, w: &[f64], dx: &mut [f64]) {
        self.der.run(x, u, w);
        for (i, d) in dx.iter_mut().enumerate() {
            *d = self.der.out(i);
        }
    }
    fn output(&mut self, x: &[f64], w: &[f64]) -> f64 {
        match &mut self.output {
            Some(p) => {
                p.run(x, 0.0, w);
                p.out(0)
            }
            None => x.get(self.output_state).copied().unwrap_or(f64::NAN),
        }
    }
    fn jacobian(
        &mut self,
        x: &[f64],
        u: f64,
        w: &[f64],
        dx: &mut [f64],
        jx: &mut [f64],
        ju: &mut [f64],
    ) -> bool {
        let n = self.n;
        let p = &mut self.der_jac;
        p.run(x, u, w);
        for i in 0..n {
            dx[i] = p.out(i);
            let base = n + i * (n + 1);
            for j in 0..n {
                jx[i * n + j] = p.out(base + j);
            }
            ju[i] = p.out(base + n);
        }
        true
    }
    fn output_gradient(&mut self, x: &[f64], w: &[f64], g: &mut [f64]) -> bool {
        match &mut self.output_grad {
            Some(p) => {
                p.run(x, 0.0, w);
                for (j, gj) in g.iter_mut().enumerate() {
                    *gj = p.out(1 + j);
                }
            }
            None => {
                for (j, gj) in g.iter_mut().enumerate() {
                    *gj = if j == self.output_state { 1.0 } else { 0.0 };
                }
            }
        }
        true
    }
}

/// The linear model x' = A x + b u, y = c x, evaluated for fixed parameters.
/// Disturbances do not enter the linear form.
#[derive(Clone, Debug)]
pub struct LinearPlant {
    /// A, row by row (n x n).
    pub a: Vec<Vec<f64>>,
    /// The input column b (n entries).
    pub b: Vec<f64>,
    /// The output row c (n entries).
    pub c: Vec<f64>,
    m: usize,
    /// The functions the matrices are evaluated with and the loop around the plant uses.
    math: &'static Math,
}

impl LinearPlant {
    /// The model's linear form for parameter values `params`, evaluated with `math`; `None`
    /// if the model has no linear form.
    pub fn new(math: &'static Math, model: &Model, params: &[f64]) -> Option<LinearPlant> {
        let lin = model.linear.as_ref()?;
        let ev = |e: &Expr| eval_const(math, model, params, e);
        Some(LinearPlant {
            a: lin
                .a
                .iter()
                .map(|row| row.iter().map(ev).collect())
                .collect(),
            b: lin.b.iter().map(ev).collect(),
            c: lin.c.iter().map(ev).collect(),
            m: model.disturbances.len(),
            math,
        })
    }
}

impl Plant for LinearPlant {
    fn math(&self) -> Math {
        *self.math
    }
    fn n_states(&self) -> usize {
        self.b.len()
    }
    fn n_disturbances(&self) -> usize {
        self.m
    }
    fn derivatives(&mut self, x: &[f64], u: f64, _w: &[f64], dx: &mut [f64]) {
        for (i, d) in dx.iter_mut().enumerate() {
            let row = &self.a[i];
            let mut s = self.b[i] * u;
            for (aij, xj) in row.iter().zip(x) {
                s += aij * xj;
            }
            *d = s;
        }
    }
    fn output(&mut self, x: &[f64], _w: &[f64]) -> f64 {
        self.c.iter().zip(x).map(|(c, x)| c * x).sum()
    }
    fn jacobian(
        &mut self,
        x: &[f64],
        u: f64,
        w: &[f64],
        dx: &mut [f64],
        jx: &mut [f64],
        ju: &mut [f64],
    ) -> bool {
        self.derivatives(x, u, w, dx);
        let n = self.b.len();
        for (i, row) in self.a.iter().enumerate() {
            jx[i * n..(i + 1) * n].copy_from_slice(row);
        }
        ju.copy_from_slice(&self.b);
        true
    }
    fn output_gradient(&mut self, _x: &[f64], _w: &[f64], g: &mut [f64]) -> bool {
        g.copy_from_slice(&self.c);
        true
    }
}
