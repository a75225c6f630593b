//! The numeric expression compiler, shared by the simulator and code generation: consumes
//! the checked model's expressions (`ir::Expr`, with lets), produces a flat register
//! [`Program`] for fast f64 evaluation. Constants (and, for [`compile`], the uncertain
//! parameters) are folded, common subexpressions are shared, integer powers become
//! multiplications, and [`compile_with_gradient`] adds the exact derivatives by forward-mode
//! differentiation of the same straight-line program.
//!
//! It is stage-neutral (issue 15 item 1): `sim` runs programs in its plants, `codegen`
//! prints the gradient programs as Rust (`codegen::jacobian`) and lowers the plant's
//! expressions with the same folding rules ([`fold`]), so the generated simulator computes
//! the in-process simulator's bits by construction, not by two implementations kept in step.
//!
//! Every function here takes the maths table ([`Math`]) that folding and evaluation call:
//! [`Math::STD`] for `robc simulate` and code generation (generated code calls the standard
//! library, and both must agree bit for bit), `sim::PORTABLE` for the simulations that decide
//! a design or a verdict (the same bits on every platform).
#![warn(missing_docs)]

mod compile;
pub mod fold;

pub use compile::{compile, compile_with_gradient, eval_const};

use crate::ir::Func;
use crate::sim::core::Math;
use fold::powv;

/// One instruction: destination register first. Code generation prints these one by one
/// (`codegen::jacobian`), so the generated Jacobian computes the same bits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Op {
    Add(u32, u32, u32),
    Sub(u32, u32, u32),
    Mul(u32, u32, u32),
    Div(u32, u32, u32),
    Pow(u32, u32, u32),
    /// a^b for an exponent that depends on the parameters only, with the choice the
    /// folding compiler makes for a known exponent (1: a, 2: a * a, small integers:
    /// `powi`, else `powf`), decided at run time.
    Powv(u32, u32, u32),
    Powi(u32, u32, i32),
    Neg(u32, u32),
    Sin(u32, u32),
    Cos(u32, u32),
    Tan(u32, u32),
    Exp(u32, u32),
    Log(u32, u32),
    Sqrt(u32, u32),
    Abs(u32, u32),
    Atan(u32, u32),
    Tanh(u32, u32),
    Atan2(u32, u32, u32),
    /// signum with sign(0) = 0 (the derivative of abs).
    Sign(u32, u32),
    /// Fused by [`Program::fused`] (never emitted by the compiler, so never printed by code
    /// generation): `MulAdd(d, a, b, c)` is d = a * b + c, `MulSub` a * b - c, `SubMul`
    /// c - a * b and `MulMul` (a * b) * c, each rounding twice like the pair it replaces;
    /// `Dot(d, a, b, c, e)` is a * b + c * e and `DotSub` a * b - c * e.
    MulAdd(u32, u32, u32, u32),
    MulSub(u32, u32, u32, u32),
    SubMul(u32, u32, u32, u32),
    MulMul(u32, u32, u32, u32),
    Dot(u32, u32, u32, u32, u32),
    DotSub(u32, u32, u32, u32, u32),
}

impl Op {
    /// The instruction computing `f(a)` into `d`.
    fn unary(f: Func, d: u32, a: u32) -> Op {
        match f {
            Func::Sin => Op::Sin(d, a),
            Func::Cos => Op::Cos(d, a),
            Func::Tan => Op::Tan(d, a),
            Func::Exp => Op::Exp(d, a),
            Func::Log => Op::Log(d, a),
            Func::Sqrt => Op::Sqrt(d, a),
            Func::Abs => Op::Abs(d, a),
            Func::Atan => Op::Atan(d, a),
            Func::Tanh => Op::Tanh(d, a),
            // Binary; compiled to Op::Atan2 before this is reached. Keep a defined value.
            Func::Atan2 => Op::Atan2(d, a, a),
        }
    }
}

/// A compiled straight-line program. Registers `0..inputs` are the inputs (states, then
/// the input u, then the disturbances, then, for [`compile_with_gradient`], the uncertain
/// parameters); constants and temporaries follow.
#[derive(Clone, Debug)]
pub struct Program {
    ops: Vec<Op>,
    /// `ops[..prelude]` depend on the parameters and constants only: run once by
    /// [`Program::set_params`], skipped by [`Program::run`].
    prelude: usize,
    /// Number of input registers (states, u, disturbances, parameters).
    inputs: usize,
    /// Padded to a power of two, so that `index & mask` is always in bounds.
    regs: Vec<f64>,
    /// `regs.len() - 1`.
    mask: usize,
    outputs: Vec<u32>,
    /// The functions the transcendental instructions call.
    math: &'static Math,
}

impl Program {
    /// Evaluates the program for the given inputs; results are read with [`Program::out`].
    #[inline]
    pub fn run(&mut self, x: &[f64], u: f64, w: &[f64]) {
        let n = x.len();
        self.regs[..n].copy_from_slice(x);
        self.regs[n] = u;
        self.regs[n + 1..n + 1 + w.len()].copy_from_slice(w);
        // Register indices are masked: the slice has exactly mask + 1 entries, so the
        // optimiser drops every bounds check (the compiler only emits indices below the
        // register count, so the mask never changes an index).
        let m = self.mask;
        let r = &mut self.regs[..=m];
        Self::exec(self.math, &self.ops[self.prelude..], r, m);
    }

    /// Sets the parameter inputs (registers after the disturbances) of a program from
    /// [`compile_with_gradient`] and runs its parameter-only prelude.
    pub fn set_params(&mut self, params: &[f64]) {
        let start = self.inputs - params.len();
        self.regs[start..self.inputs].copy_from_slice(params);
        let m = self.mask;
        let r = &mut self.regs[..=m];
        Self::exec(self.math, &self.ops[..self.prelude], r, m);
    }

    #[inline]
    fn exec(math: &Math, ops: &[Op], r: &mut [f64], m: usize) {
        // Re-slice here, where the indexing happens: with the length known to be m + 1,
        // `index & m` is provably in bounds and the optimiser drops every check.
        let Some(r) = r.get_mut(..=m) else {
            return;
        };
        for op in ops {
            match *op {
                Op::Add(d, a, b) => r[d as usize & m] = r[a as usize & m] + r[b as usize & m],
                Op::Sub(d, a, b) => r[d as usize & m] = r[a as usize & m] - r[b as usize & m],
                Op::Mul(d, a, b) => r[d as usize & m] = r[a as usize & m] * r[b as usize & m],
                Op::Div(d, a, b) => r[d as usize & m] = r[a as usize & m] / r[b as usize & m],
                Op::Pow(d, a, b) => {
                    r[d as usize & m] = (math.powf)(r[a as usize & m], r[b as usize & m])
                }
                Op::Powv(d, a, b) => {
                    r[d as usize & m] = powv(math, r[a as usize & m], r[b as usize & m])
                }
                Op::Powi(d, a, k) => r[d as usize & m] = (math.powi)(r[a as usize & m], k),
                Op::Neg(d, a) => r[d as usize & m] = -r[a as usize & m],
                Op::Sin(d, a) => r[d as usize & m] = (math.sin)(r[a as usize & m]),
                Op::Cos(d, a) => r[d as usize & m] = (math.cos)(r[a as usize & m]),
                Op::Tan(d, a) => r[d as usize & m] = (math.tan)(r[a as usize & m]),
                Op::Exp(d, a) => r[d as usize & m] = (math.exp)(r[a as usize & m]),
                Op::Log(d, a) => r[d as usize & m] = (math.ln)(r[a as usize & m]),
                Op::Sqrt(d, a) => r[d as usize & m] = r[a as usize & m].sqrt(),
                Op::Abs(d, a) => r[d as usize & m] = r[a as usize & m].abs(),
                Op::Atan(d, a) => r[d as usize & m] = (math.atan)(r[a as usize & m]),
                Op::Tanh(d, a) => r[d as usize & m] = (math.tanh)(r[a as usize & m]),
                Op::Atan2(d, a, b) => {
                    r[d as usize & m] = (math.atan2)(r[a as usize & m], r[b as usize & m])
                }
                Op::Sign(d, a) => {
                    let v = r[a as usize & m];
                    r[d as usize & m] = if v > 0.0 {
                        1.0
                    } else if v < 0.0 {
                        -1.0
                    } else {
                        v
                    }
                }
                Op::MulAdd(d, a, b, c) => {
                    r[d as usize & m] = r[a as usize & m] * r[b as usize & m] + r[c as usize & m]
                }
                Op::MulSub(d, a, b, c) => {
                    r[d as usize & m] = r[a as usize & m] * r[b as usize & m] - r[c as usize & m]
                }
                Op::SubMul(d, a, b, c) => {
                    r[d as usize & m] = r[c as usize & m] - r[a as usize & m] * r[b as usize & m]
                }
                Op::MulMul(d, a, b, c) => {
                    r[d as usize & m] = r[a as usize & m] * r[b as usize & m] * r[c as usize & m]
                }
                Op::Dot(d, a, b, c, e) => {
                    r[d as usize & m] = r[a as usize & m] * r[b as usize & m]
                        + r[c as usize & m] * r[e as usize & m]
                }
                Op::DotSub(d, a, b, c, e) => {
                    r[d as usize & m] = r[a as usize & m] * r[b as usize & m]
                        - r[c as usize & m] * r[e as usize & m]
                }
            }
        }
    }
    /// The same program with every product whose only reader is an addition, subtraction
    /// or product fused into that reader (one dispatch instead of two). Same bits: Rust
    /// never contracts `a * b + c` into a fused multiply-add, and + and * commute exactly.
    /// Valid because every register is written once and read only after it is written, so
    /// the product's operands still hold their values where the reader runs.
    pub fn fused(mut self) -> Program {
        let mut reads = vec![0u32; self.regs.len()];
        for op in &self.ops {
            for r in op.regs().1.into_iter().flatten() {
                reads[r as usize] += 1;
            }
        }
        for &r in &self.outputs {
            reads[r as usize] += 1;
        }
        // The product writing each register that is read exactly once: (its index, a, b).
        let mut product: Vec<Option<(usize, u32, u32)>> = vec![None; self.regs.len()];
        let mut dead = vec![false; self.ops.len()];
        for i in 0..self.ops.len() {
            let part = i < self.prelude;
            let mut take = |r: u32| -> Option<(u32, u32)> {
                let (k, a, b) = product[r as usize]?;
                // Fuse within the prelude or within the main part only.
                if (k < self.prelude) != part {
                    return None;
                }
                product[r as usize] = None;
                dead[k] = true;
                Some((a, b))
            };
            let fused = match self.ops[i] {
                Op::Add(d, x, y) => match (take(x), take(y)) {
                    (Some((a, b)), Some((c, e))) => Some(Op::Dot(d, a, b, c, e)),
                    (Some((a, b)), None) => Some(Op::MulAdd(d, a, b, y)),
                    (None, Some((a, b))) => Some(Op::MulAdd(d, a, b, x)),
                    (None, None) => None,
                },
                Op::Sub(d, x, y) => match (take(x), take(y)) {
                    (Some((a, b)), Some((c, e))) => Some(Op::DotSub(d, a, b, c, e)),
                    (Some((a, b)), None) => Some(Op::MulSub(d, a, b, y)),
                    (None, Some((a, b))) => Some(Op::SubMul(d, a, b, x)),
                    (None, None) => None,
                },
                Op::Mul(d, x, y) => match take(x) {
                    Some((a, b)) => Some(Op::MulMul(d, a, b, y)),
                    None => take(y).map(|(a, b)| Op::MulMul(d, a, b, x)),
                },
                _ => None,
            };
            if let Some(op) = fused {
                self.ops[i] = op;
            }
            if let Op::Mul(d, a, b) = self.ops[i]
                && reads[d as usize] == 1
            {
                product[d as usize] = Some((i, a, b));
            }
        }
        let mut kept = Vec::with_capacity(self.ops.len());
        let mut prelude = 0;
        for (i, op) in self.ops.iter().enumerate() {
            if !dead[i] {
                kept.push(*op);
                prelude += usize::from(i < self.prelude);
            }
        }
        self.ops = kept;
        self.prelude = prelude;
        self
    }

    /// The k-th result of the last run.
    #[inline]
    pub fn out(&self, k: usize) -> f64 {
        self.regs[self.outputs[k] as usize]
    }
    /// The instructions, in execution order (the prelude first).
    pub(crate) fn ops(&self) -> &[Op] {
        &self.ops
    }
    /// The registers holding the results.
    pub(crate) fn outputs(&self) -> &[u32] {
        &self.outputs
    }
    /// Number of input registers.
    pub(crate) fn inputs(&self) -> usize {
        self.inputs
    }
    /// The value a register holds before any run: the constant it stands for, if it is
    /// neither an input nor written by an instruction.
    pub(crate) fn initial(&self, r: u32) -> f64 {
        self.regs.get(r as usize).copied().unwrap_or(f64::NAN)
    }
    /// Number of instructions (for tests).
    pub fn len(&self) -> usize {
        self.ops.len()
    }
}

impl Op {
    /// (destination, operands).
    pub(crate) fn regs(&self) -> (u32, [Option<u32>; 4]) {
        match *self {
            Op::Dot(d, a, b, c, e) | Op::DotSub(d, a, b, c, e) => {
                (d, [Some(a), Some(b), Some(c), Some(e)])
            }
            Op::MulAdd(d, a, b, c)
            | Op::MulSub(d, a, b, c)
            | Op::SubMul(d, a, b, c)
            | Op::MulMul(d, a, b, c) => (d, [Some(a), Some(b), Some(c), None]),
            Op::Add(d, a, b)
            | Op::Sub(d, a, b)
            | Op::Mul(d, a, b)
            | Op::Div(d, a, b)
            | Op::Pow(d, a, b)
            | Op::Powv(d, a, b)
            | Op::Atan2(d, a, b) => (d, [Some(a), Some(b), None, None]),
            Op::Powi(d, a, _)
            | Op::Neg(d, a)
            | Op::Sin(d, a)
            | Op::Cos(d, a)
            | Op::Tan(d, a)
            | Op::Exp(d, a)
            | Op::Log(d, a)
            | Op::Sqrt(d, a)
            | Op::Abs(d, a)
            | Op::Atan(d, a)
            | Op::Tanh(d, a)
            | Op::Sign(d, a) => (d, [Some(a), None, None, None]),
        }
    }
}

#[cfg(test)]
mod tests;
