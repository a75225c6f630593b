//! Exact evaluation of constant expressions (numbers and constants only) for `sema`:
//! constant values, interval bounds, nominal values, T entries and exponent checks.

use crate::cas::Rational;
use crate::diag::{Diagnostic, Span};
use crate::ir::{BinOp, Expr, ExprKind};
use crate::syntax::input_limits::{MAX_EXACT_BITS, MAX_POWER};
use num_bigint::BigInt;
use num_traits::{Signed, ToPrimitive};

/// Why a constant expression has no exact rational value.
#[derive(Debug)]
pub enum NotExact {
    /// It uses a function, `deg`, a non-integer power, or a non-constant name.
    NotRational(Span, &'static str),
    DivisionByZero(Span),
    TooLarge(Span),
    PowerTooLarge(Span),
}

impl NotExact {
    pub fn diagnostic(&self, what: &str) -> Diagnostic {
        match *self {
            NotExact::NotRational(span, why) => Diagnostic::error(
                "E0204",
                format!("{what} must be an exact rational number"),
            )
            .with_primary(span, why)
            .with_help(
                "use numbers, constants, + - * / and integer powers; functions and `deg` are \
                 allowed in the model's expressions, not in exact values",
            ),
            NotExact::DivisionByZero(span) => {
                Diagnostic::error("E0205", format!("{what} divides by zero"))
                    .with_primary(span, "this divisor is zero")
            }
            NotExact::TooLarge(span) => Diagnostic::error(
                "E0005",
                format!("{what} is too large to compute exactly"),
            )
            .with_primary(
                span,
                "this value has more than the allowed number of digits",
            )
            .with_help(format!(
                "exact values are limited to {MAX_EXACT_BITS} bits of numerator and denominator"
            )),
            NotExact::PowerTooLarge(span) => power_too_large(span),
        }
    }
}

pub fn power_too_large(span: Span) -> Diagnostic {
    Diagnostic::error("E0007", "exponent too large")
        .with_primary(span, "this exponent")
        .with_help(format!(
            "constant exponents p/q must have |p| <= {MAX_POWER} and q <= {MAX_POWER}"
        ))
}

fn bits(v: &Rational) -> u64 {
    v.numer().bits() + v.denom().bits()
}

/// True if `e` uses only numbers and constants (so it has a value without a model).
pub fn is_constant(e: &Expr) -> bool {
    match &e.kind {
        ExprKind::Num(_) | ExprKind::Const(_) => true,
        ExprKind::Deg(a) | ExprKind::Neg(a) => is_constant(a),
        ExprKind::Binary(_, a, b) => is_constant(a) && is_constant(b),
        ExprKind::Call(_, args) => args.iter().all(is_constant),
        _ => false,
    }
}

/// The exact value of `e`, given the values of the constants it may refer to.
pub fn eval(e: &Expr, consts: &[Rational]) -> Result<Rational, NotExact> {
    let v = match &e.kind {
        ExprKind::Num(v) => v.clone(),
        // Only constants checked so far are referenced (sema resolves in order).
        ExprKind::Const(i) => consts.get(*i).cloned().ok_or(NotExact::NotRational(
            e.span,
            "refers to a constant without a value",
        ))?,
        ExprKind::Neg(a) => -eval(a, consts)?,
        ExprKind::Deg(_) => return Err(NotExact::NotRational(e.span, "`deg` involves pi")),
        ExprKind::Call(f, _) => {
            return Err(NotExact::NotRational(
                e.span,
                match f {
                    crate::ir::Func::Abs => "`abs` is not allowed in exact values",
                    _ => "a function value is not rational in general",
                },
            ));
        }
        ExprKind::Binary(op, a, b) => {
            let x = eval(a, consts)?;
            let y = eval(b, consts)?;
            match op {
                BinOp::Add => x + y,
                BinOp::Sub => x - y,
                BinOp::Mul => x * y,
                BinOp::Div => {
                    if y.is_zero() {
                        return Err(NotExact::DivisionByZero(b.span));
                    }
                    x / y
                }
                BinOp::Pow => {
                    if !y.is_integer() {
                        return Err(NotExact::NotRational(
                            b.span,
                            "a non-integer power is not rational in general",
                        ));
                    }
                    let n = y
                        .trunc()
                        .to_i64()
                        .filter(|n| n.abs() <= MAX_POWER)
                        .ok_or(NotExact::PowerTooLarge(b.span))?;
                    if x.is_zero() && n < 0 {
                        return Err(NotExact::DivisionByZero(e.span));
                    }
                    // |n| <= MAX_POWER fits in i32, and 0 to a negative power is ruled out.
                    i32::try_from(n)
                        .ok()
                        .and_then(|n| x.pow(n))
                        .ok_or(NotExact::DivisionByZero(e.span))?
                }
            }
        }
        _ => return Err(NotExact::NotRational(e.span, "this is not a constant")),
    };
    if bits(&v) > MAX_EXACT_BITS {
        return Err(NotExact::TooLarge(e.span));
    }
    Ok(v)
}

/// Checks `base ^ exp`: a constant exponent against the power limit (`x ^ 100000` is
/// refused), and a constant power against the size of exact values (`(10^60)^60` would be
/// expanded exactly by the computer algebra).
pub fn check_power(base: &Expr, exp: &Expr, consts: &[Rational]) -> Result<(), Diagnostic> {
    check_exponent(exp, consts)?;
    if is_constant(base) && is_constant(exp) {
        let whole = Expr {
            kind: ExprKind::Binary(BinOp::Pow, Box::new(base.clone()), Box::new(exp.clone())),
            span: base.span.to(exp.span),
        };
        if let Err(e @ NotExact::TooLarge(_)) = eval(&whole, consts) {
            return Err(e.diagnostic("this power"));
        }
    }
    Ok(())
}

/// Checks a constant exponent against the power limit.
fn check_exponent(exp: &Expr, consts: &[Rational]) -> Result<(), Diagnostic> {
    if !is_constant(exp) {
        return Ok(());
    }
    match eval(exp, consts) {
        Ok(v) => {
            let limit = BigInt::from(MAX_POWER);
            if v.numer().abs() > limit || v.denom() > limit {
                Err(power_too_large(exp.span))
            } else {
                Ok(())
            }
        }
        // Non-rational constant exponents (e.g. `x ^ sqrt(2)`) are the CAS's business;
        // an over-large or zero-dividing one is reported here.
        Err(
            e @ (NotExact::TooLarge(_) | NotExact::PowerTooLarge(_) | NotExact::DivisionByZero(_)),
        ) => Err(e.diagnostic("this exponent")),
        Err(NotExact::NotRational(..)) => Ok(()),
    }
}
