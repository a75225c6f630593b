//! Conversion of checked-model expressions to CAS form: consumes `ir::Expr` (with the
//! model's lets), produces `Poly` over a [`Context`] in which constants are either named
//! symbols or their exact values (method.md section 7: both forms of A** are printed).

use super::context::{CasError, Context};
use super::poly::{Poly, Var};
use super::rational::Rational;
use crate::diag::Span;
use crate::ir::{self, BinOp, ExprKind};
use std::cell::RefCell;
use std::collections::BTreeMap;

/// How constants enter the algebra.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConstMode {
    /// Every `const` is a named symbol (the paper's formulas).
    Symbolic,
    /// Every `const` is its exact rational value.
    Values,
}

/// The name of the symbol for pi (from `deg`); it is a symbol in both modes because it is
/// not rational.
pub const PI: &str = "pi";

/// What every name of a model stands for in the CAS.
#[derive(Clone, Debug)]
pub struct IrEnv {
    /// The constants' values (or their symbols, in `Symbols` mode), in declaration order.
    pub consts: Vec<Poly>,
    /// The constants' symbols (also in `Values` mode, for printing and substitution).
    pub const_vars: Vec<Var>,
    /// The uncertain parameters' symbols.
    pub params: Vec<Var>,
    /// The states' symbols.
    pub states: Vec<Var>,
    /// The input's symbol.
    pub input: Var,
    /// The disturbances' symbols.
    pub disturbances: Vec<Var>,
    /// The lets' values, in declaration order.
    pub lets: Vec<Poly>,
    /// The symbol of the constant pi.
    pub pi: Var,
    /// The source span of the expression that created each atom (the first time).
    pub origins: RefCell<BTreeMap<Var, Span>>,
}

impl IrEnv {
    /// Interns every name of `model` and converts its lets in order. Symbols are marked
    /// positive when their value (constants) or whole interval (parameters) is positive.
    pub fn new(
        ctx: &mut Context,
        model: &ir::Model,
        mode: ConstMode,
    ) -> Result<IrEnv, (CasError, Span)> {
        let pi = ctx.symbol(PI);
        ctx.set_positive(pi, true);
        let mut consts = Vec::with_capacity(model.consts.len());
        let mut const_vars = Vec::with_capacity(model.consts.len());
        for c in &model.consts {
            let v = ctx.symbol(&c.name);
            let value = c.value.clone();
            ctx.set_positive(v, !value.is_negative() && !value.is_zero());
            const_vars.push(v);
            consts.push(match mode {
                ConstMode::Symbolic => Poly::var(v),
                ConstMode::Values => Poly::constant(value),
            });
        }
        let params = model
            .params
            .iter()
            .map(|p| {
                let v = ctx.symbol(&p.name);
                let lo = p.min.clone();
                ctx.set_positive(v, !lo.is_negative() && !lo.is_zero());
                v
            })
            .collect();
        let states = model.states.iter().map(|s| ctx.symbol(&s.name)).collect();
        let input = ctx.symbol(&model.input.name);
        let disturbances = model
            .disturbances
            .iter()
            .map(|s| ctx.symbol(&s.name))
            .collect();
        let mut env = IrEnv {
            consts,
            const_vars,
            params,
            states,
            input,
            disturbances,
            lets: Vec::new(),
            pi,
            origins: RefCell::new(BTreeMap::new()),
        };
        // A let is a shared subexpression: a large value is kept as one atom, so that a
        // chain of lets each using the previous one grows with the chain, not exponentially
        // (issue 18 item 5).
        for l in &model.lets {
            let p = env.convert(ctx, &l.expr)?;
            let p = ctx.share(p);
            env.lets.push(p);
        }
        Ok(env)
    }

    /// Converts one expression; errors carry the span of the offending subexpression.
    /// Atoms created on the way are recorded in `origins` with their expression's span.
    pub fn convert(&self, ctx: &mut Context, e: &ir::Expr) -> Result<Poly, (CasError, Span)> {
        let since = ctx.len();
        let p = self.convert_inner(ctx, e)?;
        let mut origins = self.origins.borrow_mut();
        for i in since..ctx.len() {
            origins.entry(Var(i as u32)).or_insert(e.span);
        }
        Ok(p)
    }

    fn convert_inner(&self, ctx: &mut Context, e: &ir::Expr) -> Result<Poly, (CasError, Span)> {
        let at = |err: CasError| (err, e.span);
        Ok(match &e.kind {
            ExprKind::Num(r) => Poly::constant(r.clone()),
            ExprKind::Deg(x) => {
                let x = self.convert(ctx, x)?;
                x.mul(&Poly::var(self.pi)).scale(&Rational::new(1, 180))
            }
            ExprKind::Const(i) => self.consts[*i].clone(),
            ExprKind::Param(i) => Poly::var(self.params[*i]),
            ExprKind::State(i) => Poly::var(self.states[*i]),
            ExprKind::Input => Poly::var(self.input),
            ExprKind::Disturbance(i) => Poly::var(self.disturbances[*i]),
            ExprKind::Let(i) => self.lets[*i].clone(),
            ExprKind::Neg(x) => self.convert(ctx, x)?.neg(),
            ExprKind::Binary(op, a, b) => {
                let pa = self.convert(ctx, a)?;
                let pb = self.convert(ctx, b)?;
                match op {
                    BinOp::Add => pa.add(&pb),
                    BinOp::Sub => pa.sub(&pb),
                    BinOp::Mul => ctx.mul(&pa, &pb),
                    BinOp::Div => ctx.div(&pa, &pb).map_err(|err| (err, b.span))?,
                    BinOp::Pow => {
                        let r = pb
                            .as_constant()
                            .ok_or((CasError::NonConstantExponent, b.span))?;
                        ctx.pow_rational(&pa, &r).map_err(at)?
                    }
                }
            }
            ExprKind::Call(f, args) => {
                let mut pa = Vec::with_capacity(args.len());
                for a in args {
                    pa.push(self.convert(ctx, a)?);
                }
                ctx.func(*f, pa).map_err(at)?
            }
        })
    }
}
