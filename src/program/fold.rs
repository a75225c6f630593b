//! The folding rules of the expression compiler, in one place for both of its consumers:
//! the compiler ([`super::compile`]) and code generation's lowering of the plant
//! (`codegen::expr`), which prints what the compiled program computes, operation for
//! operation. [`binary`] decides what a binary operation becomes from what is known about
//! its operands; [`binop`] and [`call1`] compute a folded value.

use crate::ir::{BinOp, Func};
use crate::sim::core::Math;

/// A unary function as the simulator evaluates (and folds) it with `math`; code generation
/// folds with the same function ([`Math::STD`]) so that generated plants compute the same
/// bits.
pub fn call1(math: &Math, f: Func, a: f64) -> f64 {
    match f {
        Func::Sin => (math.sin)(a),
        Func::Cos => (math.cos)(a),
        Func::Tan => (math.tan)(a),
        Func::Exp => (math.exp)(a),
        Func::Log => (math.ln)(a),
        Func::Sqrt => a.sqrt(),
        Func::Abs => a.abs(),
        Func::Atan => (math.atan)(a),
        Func::Tanh => (math.tanh)(a),
        // Atan2 is binary and compiled to Op::Atan2; never reaches here.
        Func::Atan2 => f64::NAN,
    }
}

/// A call with every argument known, folded with `math`: [`call1`] for the unary
/// functions, `math.atan2` for `atan2(y, x)`; a wrong number of arguments (which sema
/// rejects) gives NaN.
pub fn call(math: &Math, f: Func, args: &[f64]) -> f64 {
    match (f, args) {
        (Func::Atan2, [y, x]) => (math.atan2)(*y, *x),
        (Func::Atan2, _) => f64::NAN,
        (_, [a]) => call1(math, f, *a),
        _ => f64::NAN,
    }
}

/// `deg(c)` of a known `c`, folded as `c * PI / 180` (left to right).
pub fn degrees(c: f64) -> f64 {
    c * std::f64::consts::PI / 180.0
}

/// The factor `deg(x)` multiplies a value that is not known by: the folded `PI / 180`.
pub const PER_DEGREE: f64 = std::f64::consts::PI / 180.0;

/// A binary operation as the simulator folds it with `math` (shared with code generation).
pub fn binop(math: &Math, op: BinOp, a: f64, b: f64) -> f64 {
    match op {
        BinOp::Add => a + b,
        BinOp::Sub => a - b,
        BinOp::Mul => a * b,
        BinOp::Div => a / b,
        BinOp::Pow => pow_value(math, a, b),
    }
}

/// `Op::Powv`: a^b exactly as the folding compiler computes it for a known exponent b.
#[inline]
pub fn powv(math: &Math, a: f64, b: f64) -> f64 {
    if b == 1.0 {
        a
    } else if b == 2.0 {
        a * a
    } else {
        pow_value(math, a, b)
    }
}

/// a^b with integer exponents done exactly as the compiled program does them.
pub fn pow_value(math: &Math, a: f64, b: f64) -> f64 {
    if b == b.trunc() && b.abs() <= 64.0 {
        (math.powi)(a, b as i32)
    } else {
        (math.powf)(a, b)
    }
}

/// What is known about an operand when a binary operation is compiled or lowered.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Operand {
    /// A value known when robc runs (a number, a constant, a folded subexpression).
    Const(f64),
    /// Constant in time but not folded: depends on uncertain parameters that stay inputs
    /// (the gradient programs of [`super::compile_with_gradient`], the generated plant's
    /// `self.params`).
    Fixed,
    /// Depends on the states, the input or the disturbances.
    Varying,
}

/// What a binary operation `a op b` becomes ([`binary`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rule {
    /// Both operands known: the folded value ([`binop`]).
    Fold(f64),
    /// The operation is the identity on its left operand (`x + 0`, `x - 0`, `x * 1`,
    /// `x / 1`, `x ^ 1`).
    Left,
    /// The identity on its right operand (`0 + x`, `1 * x`).
    Right,
    /// `x ^ 2`, computed as `x * x`.
    Square,
    /// `x ^ k` for an integer k with |k| <= 64, computed with `powi`.
    Powi(i32),
    /// `x ^ e` for an exponent constant in time but not known: decided at run time by the
    /// rule [`powv`] repeats.
    Powv,
    /// `x ^ e` otherwise, computed with `powf`.
    Powf,
    /// The operation itself.
    Apply,
}

/// The folding rule for `a op b` (the one both the compiler and code generation follow):
/// known operands fold with [`binop`]; the identities `x + 0`, `0 + x`, `x - 0`, `x * 1`,
/// `1 * x`, `x / 1` and `x ^ 1` vanish (each exact in IEEE arithmetic, up to the sign of a
/// zero sum); a power becomes `x * x`, `powi`, `powv` or `powf` by what is known of its
/// exponent.
pub fn binary(math: &Math, op: BinOp, a: Operand, b: Operand) -> Rule {
    use Operand::{Const, Fixed, Varying};
    match (op, a, b) {
        (_, Const(x), Const(y)) => Rule::Fold(binop(math, op, x, y)),
        (BinOp::Add, _, Const(0.0)) => Rule::Left,
        (BinOp::Add, Const(0.0), _) => Rule::Right,
        (BinOp::Sub, _, Const(0.0)) => Rule::Left,
        (BinOp::Mul, _, Const(1.0)) => Rule::Left,
        (BinOp::Mul, Const(1.0), _) => Rule::Right,
        (BinOp::Div, _, Const(1.0)) => Rule::Left,
        (BinOp::Pow, _, Const(1.0)) => Rule::Left,
        (BinOp::Pow, _, Const(2.0)) => Rule::Square,
        (BinOp::Pow, _, Const(c)) if c == c.trunc() && c.abs() <= 64.0 => Rule::Powi(c as i32),
        (BinOp::Pow, _, Fixed) => Rule::Powv,
        (BinOp::Pow, _, Const(_) | Varying) => Rule::Powf,
        _ => Rule::Apply,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// What a rule computes for `a op b` with `a` not folded, as the compiler emits it.
    fn by_rule(math: &Math, op: BinOp, rule: Rule, a: f64, b: f64) -> f64 {
        match rule {
            Rule::Fold(v) => v,
            Rule::Left => a,
            Rule::Right => b,
            Rule::Square => a * a,
            Rule::Powi(k) => (math.powi)(a, k),
            Rule::Powv => powv(math, a, b),
            Rule::Powf => (math.powf)(a, b),
            Rule::Apply => binop(math, op, a, b),
        }
    }

    const OPS: [BinOp; 5] = [BinOp::Add, BinOp::Sub, BinOp::Mul, BinOp::Div, BinOp::Pow];

    proptest! {
        /// Whatever the rule, the operation it leaves computes the value the folded
        /// operation would (`binop`), so a program with the parameters folded and the
        /// generated code with them at run time agree (issue 15 item 1). Signed zeros aside:
        /// `-0 + 0` folds to `+0` while `x + 0` keeps `x`.
        #[test]
        fn every_rule_computes_the_folded_value(
            a in prop::num::f64::NORMAL | prop::num::f64::ZERO,
            special in prop::sample::select(vec![0.0, 1.0, -1.0, 2.0, 3.0, -2.0, 64.0, 65.0, 0.5, -7.25]),
            random in -100.0f64..100.0,
            use_special in any::<bool>(),
            op in prop::sample::select(OPS.to_vec()),
            fixed in any::<bool>(),
        ) {
            let math = &Math::STD;
            let b = if use_special { special } else { random };
            let unknown = if fixed { Operand::Fixed } else { Operand::Varying };
            let folded = binop(math, op, a, b);
            for (x, y, lhs) in [(unknown, Operand::Const(b), true), (Operand::Const(b), unknown, false)] {
                let (va, vb) = if lhs { (a, b) } else { (b, a) };
                let want = binop(math, op, va, vb);
                let got = by_rule(math, op, binary(math, op, x, y), va, vb);
                let same = got.to_bits() == want.to_bits()
                    || (got.is_nan() && want.is_nan())
                    || (got == 0.0 && want == 0.0);
                prop_assert!(same, "{op:?} {x:?} {y:?} at ({va}, {vb}): rule {got}, folded {want}");
            }
            let Rule::Fold(v) = binary(math, op, Operand::Const(a), Operand::Const(b)) else {
                return Err(TestCaseError::fail("two known operands must fold"));
            };
            prop_assert!(v.to_bits() == folded.to_bits() || (v.is_nan() && folded.is_nan()));
        }
    }

    #[test]
    fn powers_by_what_is_known_of_the_exponent() {
        let m = &Math::STD;
        let p = |b| binary(m, BinOp::Pow, Operand::Varying, b);
        assert_eq!(p(Operand::Const(1.0)), Rule::Left);
        assert_eq!(p(Operand::Const(2.0)), Rule::Square);
        assert_eq!(p(Operand::Const(-3.0)), Rule::Powi(-3));
        assert_eq!(p(Operand::Const(64.0)), Rule::Powi(64));
        assert_eq!(p(Operand::Const(65.0)), Rule::Powf);
        assert_eq!(p(Operand::Const(0.5)), Rule::Powf);
        assert_eq!(p(Operand::Const(f64::NAN)), Rule::Powf);
        assert_eq!(p(Operand::Fixed), Rule::Powv);
        assert_eq!(p(Operand::Varying), Rule::Powf);
        // A known base does not fold against an unknown exponent.
        assert_eq!(
            binary(m, BinOp::Pow, Operand::Const(2.0), Operand::Fixed),
            Rule::Powv
        );
        assert_eq!(
            binary(m, BinOp::Add, Operand::Fixed, Operand::Varying),
            Rule::Apply
        );
    }
}
