//! Constant factors combined exactly where f64 cannot hold them as written (issue 18 item 4).
//!
//! The derivation computes exactly, so `1e200 * q * 1e200 / 1e200 / 1e200` is q to it; the
//! simulator and the generated plant compute in f64 as written, where the second product is
//! already infinite. [`combine_constant_factors`], sema's last model pass, rewrites such a
//! product once, in the checked model, so that every numeric consumer (the expression compiler, code
//! generation, the finite-value check) computes from the same exactly simplified form: the
//! product of its constant factors, taken exactly and rounded once, times the product's
//! other factors as written. A product whose constants stay within f64 as written is left
//! alone, so that its bits (and the generated code's text) do not change.

use super::exact;
use crate::cas::Rational;
use crate::ir::{BinOp, Expr, ExprKind, Model};
use crate::syntax::input_limits::MAX_POWER;
use num_traits::{One, ToPrimitive};

/// Largest numerator or denominator, in bits, of a constant or of a partial product of
/// constants robc forms exactly here (f64 spans 2^-1074 to 2^1024; the margin lets a product
/// pass through 1e-1400 on its way back into range). Beyond it the product is left as
/// written, so the cost stays bounded.
const MAX_BITS: u64 = 1 << 16;

/// Largest |exponent| a factor can reach through nested integer powers (`((c x)^64)^64`).
const MAX_EXPONENT: i64 = 4096;

/// Rewrites every product (`*`, `/`, unary minus and integer powers over them) of the
/// model's lets, `der` equations, linear form, operating point and output whose constant
/// factors, multiplied as written in f64, overflow or underflow, when their exact product
/// is a normal f64: the product becomes that constant, rounded once, times the product
/// of its other factors in their written order. The exact value of every expression is
/// unchanged.
pub(super) fn combine_constant_factors(model: &mut Model) {
    let consts: Vec<Rational> = model.consts.iter().map(|c| c.value.clone()).collect();
    let cx = Combiner { consts: &consts };
    let mut exprs: Vec<&mut Expr> = Vec::new();
    exprs.extend(model.lets.iter_mut().map(|l| &mut l.expr));
    if let Some(nl) = &mut model.nonlinear {
        exprs.extend(nl.der.iter_mut());
        let op = &mut nl.operating_point;
        exprs.extend(op.states.iter_mut());
        exprs.push(&mut op.input);
        exprs.extend(op.disturbances.iter_mut());
    }
    if let Some(lin) = &mut model.linear {
        exprs.extend(lin.a.iter_mut().flatten());
        exprs.extend(lin.b.iter_mut());
        exprs.extend(lin.c.iter_mut());
    }
    exprs.push(&mut model.output.expr);
    for e in exprs {
        cx.rewrite(e);
    }
}

struct Combiner<'a> {
    consts: &'a [Rational],
}

impl Combiner<'_> {
    /// Rewrites `e` in place: the product at its top if it needs it, else its children.
    fn rewrite(&self, e: &mut Expr) {
        if !self.is_product(e) {
            return self.rewrite_children(e);
        }
        let Some(c) = self.needed_constant(e) else {
            return self.rewrite_factors(e);
        };
        let span = e.span;
        let constant = Expr {
            kind: ExprKind::Num(c),
            span,
        };
        *e = match self.ones_for_constants(e) {
            None => constant,
            Some(rest) => Expr {
                kind: ExprKind::Binary(BinOp::Mul, Box::new(constant), Box::new(rest)),
                span,
            },
        };
    }

    /// Recurses into the factors of a product that is left as written.
    fn rewrite_factors(&self, e: &mut Expr) {
        match &mut e.kind {
            ExprKind::Binary(BinOp::Mul | BinOp::Div, a, b) => {
                self.rewrite_factors(a);
                self.rewrite_factors(b);
            }
            ExprKind::Neg(a) => self.rewrite_factors(a),
            ExprKind::Binary(BinOp::Pow, a, k) if self.integer_exponent(k).is_some() => {
                self.rewrite_factors(a)
            }
            _ => self.rewrite_children(e),
        }
    }

    fn rewrite_children(&self, e: &mut Expr) {
        match &mut e.kind {
            ExprKind::Deg(a) | ExprKind::Neg(a) => self.rewrite(a),
            ExprKind::Binary(_, a, b) => {
                self.rewrite(a);
                self.rewrite(b);
            }
            ExprKind::Call(_, args) => args.iter_mut().for_each(|a| self.rewrite(a)),
            _ => {}
        }
    }

    /// The exact product of the constant factors of the product `e`, when multiplying them
    /// as written leaves the range of normal f64 numbers and the exact product is inside it.
    fn needed_constant(&self, e: &Expr) -> Option<Rational> {
        if self.partial_products_stay_normal(e) {
            return None;
        }
        let mut factors = Vec::new();
        self.factors(e, 1, &mut factors)?;
        let mut product = Rational::one();
        for (v, power) in &factors {
            if v.is_zero() {
                return None;
            }
            product *= pow_within(v, *power)?;
            if bits(&product) > MAX_BITS {
                return None;
            }
        }
        is_normal(product.to_f64()).then_some(product)
    }

    /// Collects the constant factors of the product `e` with their exponents; None when an
    /// exponent is out of bounds.
    fn factors(&self, e: &Expr, power: i64, out: &mut Vec<(Rational, i64)>) -> Option<()> {
        if power.abs() > MAX_EXPONENT {
            return None;
        }
        match &e.kind {
            ExprKind::Binary(BinOp::Mul, a, b) => {
                self.factors(a, power, out)?;
                self.factors(b, power, out)
            }
            ExprKind::Binary(BinOp::Div, a, b) => {
                self.factors(a, power, out)?;
                self.factors(b, -power, out)
            }
            ExprKind::Neg(a) => {
                out.push((-Rational::one(), power));
                self.factors(a, power, out)
            }
            ExprKind::Binary(BinOp::Pow, a, k) if self.integer_exponent(k).is_some() => {
                let k = self.integer_exponent(k)?;
                self.factors(a, power.checked_mul(k)?, out)
            }
            _ => {
                if let Some(v) = self.exact(e) {
                    out.push((v, power));
                }
                Some(())
            }
        }
    }

    /// Whether every intermediate product of `e`, computed as written with every factor
    /// that is not constant taken as 1, stays a normal f64 (exactly what the compiled
    /// program computes when those factors are 1, up to the rounding of each step, which
    /// does not move a value across the range's ends by more than an ulp).
    fn partial_products_stay_normal(&self, e: &Expr) -> bool {
        fn walk(cx: &Combiner, e: &Expr) -> Option<Rational> {
            let v = match &e.kind {
                ExprKind::Binary(BinOp::Mul, a, b) => walk(cx, a)? * walk(cx, b)?,
                ExprKind::Binary(BinOp::Div, a, b) => walk(cx, a)? / walk(cx, b)?,
                ExprKind::Neg(a) => -walk(cx, a)?,
                ExprKind::Binary(BinOp::Pow, a, k) if cx.integer_exponent(k).is_some() => {
                    pow_within(&walk(cx, a)?, cx.integer_exponent(k)?)?
                }
                _ => match cx.exact(e) {
                    Some(v) if v.is_zero() => return None,
                    Some(v) => v,
                    None => Rational::one(),
                },
            };
            (bits(&v) <= MAX_BITS && is_normal(v.to_f64())).then_some(v)
        }
        walk(self, e).is_some()
    }

    /// `e` without the constant factors of its product and its signs (both are in the
    /// combined constant): a constant divisor disappears, a constant dividend becomes 1;
    /// None when every factor is constant.
    fn ones_for_constants(&self, e: &Expr) -> Option<Expr> {
        let one = || Expr {
            kind: ExprKind::Num(Rational::one()),
            span: e.span,
        };
        let kind = match &e.kind {
            ExprKind::Binary(op @ (BinOp::Mul | BinOp::Div), a, b) => {
                match (self.ones_for_constants(a), self.ones_for_constants(b), op) {
                    (None, None, _) => return None,
                    (Some(a), None, _) => return Some(a),
                    (None, Some(b), BinOp::Mul) => return Some(b),
                    (a, b, _) => ExprKind::Binary(
                        *op,
                        Box::new(a.unwrap_or_else(one)),
                        Box::new(b.unwrap_or_else(one)),
                    ),
                }
            }
            ExprKind::Neg(a) => return self.ones_for_constants(a),
            ExprKind::Binary(BinOp::Pow, a, k) if self.integer_exponent(k).is_some() => {
                ExprKind::Binary(BinOp::Pow, Box::new(self.ones_for_constants(a)?), k.clone())
            }
            _ if self.exact(e).is_some() => return None,
            _ => {
                let mut other = e.clone();
                self.rewrite_children(&mut other);
                return Some(other);
            }
        };
        Some(Expr { kind, span: e.span })
    }

    /// Whether `e` is a product: `*`, `/`, unary minus or an integer power.
    fn is_product(&self, e: &Expr) -> bool {
        match &e.kind {
            ExprKind::Binary(BinOp::Mul | BinOp::Div, ..) | ExprKind::Neg(_) => true,
            ExprKind::Binary(BinOp::Pow, _, k) => self.integer_exponent(k).is_some(),
            _ => false,
        }
    }

    /// The exact value of a constant expression (numbers, constants, + - * / and integer
    /// powers: [`exact::eval`]); None for anything else.
    fn exact(&self, e: &Expr) -> Option<Rational> {
        exact::eval(e, self.consts).ok()
    }

    /// The exponent of `x ^ k` when k is a constant integer of at most [`MAX_POWER`] in
    /// magnitude (the powers the expression compiler computes with `powi`).
    fn integer_exponent(&self, k: &Expr) -> Option<i64> {
        let v = self.exact(k)?;
        v.is_integer()
            .then(|| v.trunc().to_i64())
            .flatten()
            .filter(|k| k.abs() <= MAX_POWER)
    }
}

/// v^k exactly; None for 0 to a negative power or a result beyond [`MAX_BITS`].
fn pow_within(v: &Rational, k: i64) -> Option<Rational> {
    let k32 = i32::try_from(k).ok()?;
    if (v.is_zero() && k < 0) || bits(v).saturating_mul(k.unsigned_abs()) > MAX_BITS {
        return None;
    }
    v.pow(k32)
}

fn bits(v: &Rational) -> u64 {
    v.numer().bits().max(v.denom().bits())
}

fn is_normal(v: f64) -> bool {
    v.is_finite() && v.abs() >= f64::MIN_POSITIVE
}

#[cfg(test)]
mod tests;
