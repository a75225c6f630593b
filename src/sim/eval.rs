//! Compiles the checked model's expressions (`ir::Expr`, with lets) into a flat register
//! program for fast f64 evaluation, once per run: constants and uncertain parameters are
//! folded, common subexpressions are shared, integer powers become multiplications.
//! Produces [`Program`] and the plants [`NonlinearPlant`] and [`LinearPlant`].
//!
//! Every function here takes the maths table ([`Math`]) that folding and evaluation call:
//! [`Math::STD`] for `robc simulate` and code generation (generated code calls the standard
//! library, and both must agree bit for bit), `sim::PORTABLE` for the simulations that decide
//! a design or a verdict (the same bits on every platform).

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use num_traits::ToPrimitive;

use crate::ir::{BinOp, Expr, ExprKind, Func, Model};
use crate::sim::core::{Math, Plant};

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

/// An operand during compilation: a folded constant or a register.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Val {
    Const(f64),
    Reg(u32),
}

/// Hash key of an operand (constants by their bits).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Key {
    Const(u64),
    Reg(u32),
}

impl Val {
    fn key(self) -> Key {
        match self {
            Val::Const(c) => Key::Const(c.to_bits()),
            Val::Reg(r) => Key::Reg(r),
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
    /// Number of instructions (for tests and benchmarks).
    pub fn len(&self) -> usize {
        self.ops.len()
    }
    pub fn is_empty(&self) -> bool {
        self.ops.is_empty()
    }
}

/// A unary function as the simulator evaluates (and folds) it with `math`; code generation
/// folds with the same function ([`Math::STD`]) so that generated plants compute the same
/// bits.
pub(crate) fn call1(math: &Math, f: Func, a: f64) -> f64 {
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

/// A binary operation as the simulator folds it with `math` (shared with code generation).
pub(crate) fn binop(math: &Math, op: BinOp, a: f64, b: f64) -> f64 {
    match op {
        BinOp::Add => a + b,
        BinOp::Sub => a - b,
        BinOp::Mul => a * b,
        BinOp::Div => a / b,
        BinOp::Pow => pow_value(math, a, b),
    }
}

/// [`Op::Powv`]: a^b exactly as the folding compiler computes it for a known exponent b.
#[inline]
fn powv(math: &Math, a: f64, b: f64) -> f64 {
    if b == 1.0 {
        a
    } else if b == 2.0 {
        a * a
    } else {
        pow_value(math, a, b)
    }
}

/// a^b with integer exponents done exactly as the compiled program does them.
fn pow_value(math: &Math, a: f64, b: f64) -> f64 {
    if b == b.trunc() && b.abs() <= 64.0 {
        (math.powi)(a, b as i32)
    } else {
        (math.powf)(a, b)
    }
}

/// A small multiplicative hasher (the rustc "Fx" scheme) for the compiler's tables, whose
/// keys are a few integers: SipHash's flood resistance buys nothing here and costs a
/// sizeable share of a short simulation's time, which compiles its programs once per run.
#[derive(Clone, Copy, Default)]
struct FxHasher(u64);

impl FxHasher {
    #[inline]
    fn add(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x517c_c1b7_2722_0a95);
    }
}

impl Hasher for FxHasher {
    fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.add(u64::from(*b));
        }
    }
    fn write_u8(&mut self, v: u8) {
        self.add(u64::from(v));
    }
    fn write_u32(&mut self, v: u32) {
        self.add(u64::from(v));
    }
    fn write_u64(&mut self, v: u64) {
        self.add(v);
    }
    fn write_usize(&mut self, v: usize) {
        self.add(v as u64);
    }
    fn write_isize(&mut self, v: isize) {
        self.add(v as u64);
    }
    fn finish(&self) -> u64 {
        self.0
    }
}

type FxMap<K, V> = HashMap<K, V, BuildHasherDefault<FxHasher>>;

/// Compiles expressions of one model with fixed parameter values.
struct Compiler<'m> {
    model: &'m Model,
    /// The functions constants are folded with (and the program will call).
    math: &'static Math,
    params: &'m [f64],
    /// Parameters are input registers (after the disturbances), not folded constants.
    generic: bool,
    regs: Vec<f64>,
    ops: Vec<Op>,
    consts: FxMap<u64, u32>,
    cse: FxMap<(u8, u32, Key, Key), u32>,
    /// Per register: whether it depends on the states, u or the disturbances (and not only
    /// on parameters and constants).
    varies: Vec<bool>,
    lets: Vec<Option<Val>>,
    inputs: usize,
}

impl<'m> Compiler<'m> {
    fn new(math: &'static Math, model: &'m Model, params: &'m [f64]) -> Compiler<'m> {
        Self::with_inputs(math, model, params, false)
    }

    fn with_inputs(
        math: &'static Math,
        model: &'m Model,
        params: &'m [f64],
        generic: bool,
    ) -> Compiler<'m> {
        let mut inputs = model.states.len() + 1 + model.disturbances.len();
        if generic {
            inputs += model.params.len();
        }
        Compiler {
            model,
            math,
            params,
            generic,
            regs: vec![0.0; inputs],
            ops: Vec::new(),
            consts: FxMap::default(),
            cse: FxMap::default(),
            varies: (0..inputs)
                .map(|i| i < model.states.len() + 1 + model.disturbances.len())
                .collect(),
            lets: vec![None; model.lets.len()],
            inputs,
        }
    }

    fn reg_of(&mut self, v: Val) -> u32 {
        match v {
            Val::Reg(r) => r,
            Val::Const(c) => {
                if let Some(&r) = self.consts.get(&c.to_bits()) {
                    return r;
                }
                let r = self.regs.len() as u32;
                self.regs.push(c);
                self.consts.insert(c.to_bits(), r);
                r
            }
        }
    }

    /// Emits an instruction (or reuses an identical earlier one) and returns its register.
    fn emit(&mut self, tag: u8, a: Val, b: Val, make: impl FnOnce(u32, u32, u32) -> Op) -> Val {
        let key = (tag, 0, a.key(), b.key());
        if let Some(&r) = self.cse.get(&key) {
            return Val::Reg(r);
        }
        let ra = self.reg_of(a);
        let rb = self.reg_of(b);
        let d = self.regs.len() as u32;
        self.regs.push(0.0);
        self.ops.push(make(d, ra, rb));
        self.cse.insert(key, d);
        let v = self.varies_reg(ra) || self.varies_reg(rb);
        self.varies.resize(d as usize, false);
        self.varies.push(v);
        Val::Reg(d)
    }

    fn varies_reg(&self, r: u32) -> bool {
        self.varies.get(r as usize).copied().unwrap_or(false)
    }

    fn compile(&mut self, e: &Expr) -> Val {
        let n = self.model.states.len();
        match &e.kind {
            ExprKind::Num(q) => Val::Const(q.to_f64().unwrap_or(f64::NAN)),
            ExprKind::Deg(inner) => match self.compile(inner) {
                Val::Const(c) => Val::Const(c * std::f64::consts::PI / 180.0),
                v => self.bin(BinOp::Mul, v, Val::Const(std::f64::consts::PI / 180.0)),
            },
            ExprKind::Const(i) => Val::Const(
                self.model
                    .consts
                    .get(*i)
                    .and_then(|c| c.value.to_f64())
                    .unwrap_or(f64::NAN),
            ),
            ExprKind::Param(i) if self.generic => {
                Val::Reg((n + 1 + self.model.disturbances.len() + i) as u32)
            }
            ExprKind::Param(i) => Val::Const(self.params.get(*i).copied().unwrap_or(f64::NAN)),
            ExprKind::State(i) => Val::Reg(*i as u32),
            ExprKind::Input => Val::Reg(n as u32),
            ExprKind::Disturbance(i) => Val::Reg((n + 1 + i) as u32),
            ExprKind::Let(i) => {
                if let Some(Some(v)) = self.lets.get(*i) {
                    return *v;
                }
                let model = self.model;
                let v = match model.lets.get(*i) {
                    Some(l) => self.compile(&l.expr),
                    None => Val::Const(f64::NAN),
                };
                if let Some(slot) = self.lets.get_mut(*i) {
                    *slot = Some(v);
                }
                v
            }
            ExprKind::Neg(a) => match self.compile(a) {
                Val::Const(c) => Val::Const(-c),
                v => self.emit(1, v, v, |d, a, _| Op::Neg(d, a)),
            },
            ExprKind::Binary(op, a, b) => {
                let a = self.compile(a);
                let b = self.compile(b);
                self.bin(*op, a, b)
            }
            ExprKind::Call(f, args) => {
                let vals: Vec<Val> = args.iter().map(|a| self.compile(a)).collect();
                match (f, vals.as_slice()) {
                    (Func::Atan2, [Val::Const(a), Val::Const(b)]) => {
                        Val::Const((self.math.atan2)(*a, *b))
                    }
                    (Func::Atan2, [a, b]) => self.emit(2, *a, *b, Op::Atan2),
                    (_, [Val::Const(a)]) => Val::Const(call1(self.math, *f, *a)),
                    (_, [a]) => {
                        let func = *f;
                        self.emit(10 + func as u8, *a, *a, move |d, a, _| {
                            Op::unary(func, d, a)
                        })
                    }
                    // sema checks arities; a wrong one evaluates to NaN and is reported as
                    // a divergence at t = 0.
                    _ => Val::Const(f64::NAN),
                }
            }
        }
    }

    fn bin(&mut self, op: BinOp, a: Val, b: Val) -> Val {
        if let (Val::Const(x), Val::Const(y)) = (a, b) {
            return Val::Const(binop(self.math, op, x, y));
        }
        match (op, a, b) {
            (BinOp::Add, v, Val::Const(c)) | (BinOp::Add, Val::Const(c), v) if c == 0.0 => v,
            (BinOp::Sub, v, Val::Const(0.0)) => v,
            (BinOp::Mul, v, Val::Const(c)) | (BinOp::Mul, Val::Const(c), v) if c == 1.0 => v,
            (BinOp::Div, v, Val::Const(1.0)) => v,
            (BinOp::Pow, v, Val::Const(1.0)) => v,
            // x^2 is x * x, shared with every other x * x.
            (BinOp::Pow, v, Val::Const(2.0)) => self.bin(BinOp::Mul, v, v),
            (BinOp::Pow, v, Val::Const(c)) if c == c.trunc() && c.abs() <= 64.0 => {
                let k = c as i32;
                self.emit(4, v, Val::Const(c), move |d, a, _| Op::Powi(d, a, k))
            }
            (BinOp::Pow, v, Val::Reg(w)) if !self.varies_reg(w) => {
                self.emit(31, v, Val::Reg(w), Op::Powv)
            }
            (BinOp::Pow, v, w) => self.emit(5, v, w, Op::Pow),
            (BinOp::Add, x, y) => {
                // Addition and multiplication commute: order operands for sharing.
                let (x, y) = ordered(x, y);
                self.emit(6, x, y, Op::Add)
            }
            (BinOp::Mul, x, y) => {
                let (x, y) = ordered(x, y);
                self.emit(7, x, y, Op::Mul)
            }
            (BinOp::Sub, x, y) => self.emit(8, x, y, Op::Sub),
            (BinOp::Div, x, y) => self.emit(9, x, y, Op::Div),
        }
    }

    fn unary(&mut self, f: Func, a: Val) -> Val {
        match a {
            Val::Const(c) => Val::Const(call1(self.math, f, c)),
            v => self.emit(10 + f as u8, v, v, move |d, a, _| Op::unary(f, d, a)),
        }
    }

    // Gradient arithmetic: like `bin`, but exact zeros are dropped (a derivative that is
    // structurally zero stays a constant 0 and costs nothing).
    fn gadd(&mut self, a: Val, b: Val) -> Val {
        match (a, b) {
            (Val::Const(0.0), v) | (v, Val::Const(0.0)) => v,
            _ => self.bin(BinOp::Add, a, b),
        }
    }
    fn gsub(&mut self, a: Val, b: Val) -> Val {
        match (a, b) {
            (v, Val::Const(0.0)) => v,
            (Val::Const(0.0), v) => self.gneg(v),
            _ => self.bin(BinOp::Sub, a, b),
        }
    }
    fn gmul(&mut self, a: Val, b: Val) -> Val {
        match (a, b) {
            (Val::Const(0.0), _) | (_, Val::Const(0.0)) => Val::Const(0.0),
            // x * -1 is -x exactly.
            (Val::Const(-1.0), v) | (v, Val::Const(-1.0)) => self.gneg(v),
            _ => self.bin(BinOp::Mul, a, b),
        }
    }
    fn gneg(&mut self, a: Val) -> Val {
        match a {
            Val::Const(c) => Val::Const(-c),
            v => self.emit(1, v, v, |d, a, _| Op::Neg(d, a)),
        }
    }

    /// `f(compiler, d a / d in_k, d b / d in_k)` for every direction k.
    fn map2(
        &mut self,
        grad: &[Vec<Val>],
        a: u32,
        b: u32,
        dirs: usize,
        f: impl Fn(&mut Self, Val, Val) -> Val,
    ) -> Vec<Val> {
        (0..dirs)
            .map(|k| f(self, grad_of(grad, a, k), grad_of(grad, b, k)))
            .collect()
    }

    /// `f(compiler, d a / d in_k)` for every direction k.
    fn map1(
        &mut self,
        grad: &[Vec<Val>],
        a: u32,
        dirs: usize,
        f: impl Fn(&mut Self, Val) -> Val,
    ) -> Vec<Val> {
        (0..dirs).map(|k| f(self, grad_of(grad, a, k))).collect()
    }

    /// Forward-mode differentiation of the compiled program with respect to the first
    /// `dirs` inputs: emits the derivative instructions after the value instructions and
    /// returns d(output)/d(input j) for every output and j < dirs.
    fn gradient(&mut self, outputs: &[Val], dirs: usize) -> Vec<Vec<Val>> {
        let zero = Val::Const(0.0);
        let mut grad: Vec<Vec<Val>> = vec![Vec::new(); self.regs.len()];
        for (j, g) in grad.iter_mut().enumerate().take(self.inputs) {
            *g = (0..dirs)
                .map(|k| Val::Const(if k == j { 1.0 } else { 0.0 }))
                .collect();
        }
        let ops = self.ops.clone();
        // A register no instruction writes (above the inputs) holds a folded constant: use
        // it as one, so that derivative rules fold it (3 * 1 -> 3) instead of emitting code.
        let mut written = vec![false; self.regs.len()];
        written[..self.inputs].fill(true);
        for op in &ops {
            written[op.regs().0 as usize] = true;
        }
        let regs = self.regs.clone();
        let rv = |r: u32| -> Val {
            if written.get(r as usize).copied().unwrap_or(true) {
                Val::Reg(r)
            } else {
                Val::Const(regs[r as usize])
            }
        };
        for op in ops {
            let (d, out): (u32, Vec<Val>) = match op {
                // Invariant: the compiler emits none of these; only `Program::fused` makes
                // them, from a finished program, which never comes back here.
                Op::MulAdd(..)
                | Op::MulSub(..)
                | Op::SubMul(..)
                | Op::MulMul(..)
                | Op::Dot(..)
                | Op::DotSub(..) => {
                    unreachable!("fused instructions are made after differentiation")
                }
                Op::Add(d, a, b) => (d, self.map2(&grad, a, b, dirs, |c, ga, gb| c.gadd(ga, gb))),
                Op::Sub(d, a, b) => (d, self.map2(&grad, a, b, dirs, |c, ga, gb| c.gsub(ga, gb))),
                Op::Mul(d, a, b) => (
                    d,
                    self.map2(&grad, a, b, dirs, |c, ga, gb| {
                        let x = c.gmul(rv(b), ga);
                        let y = c.gmul(rv(a), gb);
                        c.gadd(x, y)
                    }),
                ),
                Op::Div(d, a, b) => (
                    d,
                    // (ga - (a/b) gb) / b
                    self.map2(&grad, a, b, dirs, |c, ga, gb| {
                        let y = c.gmul(Val::Reg(d), gb);
                        match c.gsub(ga, y) {
                            Val::Const(0.0) => zero,
                            v => c.bin(BinOp::Div, v, rv(b)),
                        }
                    }),
                ),
                Op::Pow(d, a, b) => {
                    // d (b ga / a + ln(a) gb)
                    let ln_a = self.unary(Func::Log, rv(a));
                    (
                        d,
                        self.map2(&grad, a, b, dirs, |c, ga, gb| {
                            let x = c.gmul(rv(b), ga);
                            let x = match x {
                                Val::Const(0.0) => zero,
                                v => c.bin(BinOp::Div, v, rv(a)),
                            };
                            let y = c.gmul(ln_a, gb);
                            let s = c.gadd(x, y);
                            c.gmul(Val::Reg(d), s)
                        }),
                    )
                }
                Op::Powv(d, a, b) => {
                    // b a^(b-1) ga, the exponent being constant in every direction.
                    let bm1 = self.bin(BinOp::Sub, rv(b), Val::Const(1.0));
                    let base = self.bin(BinOp::Pow, rv(a), bm1);
                    let coef = self.gmul(base, rv(b));
                    (d, self.map1(&grad, a, dirs, |c, ga| c.gmul(coef, ga)))
                }
                Op::Powi(d, a, p) => {
                    // p a^(p-1) ga
                    let base = match p - 1 {
                        0 => Val::Const(1.0),
                        1 => rv(a),
                        q => self.emit(4, rv(a), Val::Const(f64::from(q)), move |d, a, _| {
                            Op::Powi(d, a, q)
                        }),
                    };
                    let coef = self.gmul(base, Val::Const(f64::from(p)));
                    (d, self.map1(&grad, a, dirs, |c, ga| c.gmul(coef, ga)))
                }
                Op::Neg(d, a) => (d, self.map1(&grad, a, dirs, |c, ga| c.gneg(ga))),
                Op::Sin(d, a)
                | Op::Cos(d, a)
                | Op::Tan(d, a)
                | Op::Exp(d, a)
                | Op::Log(d, a)
                | Op::Sqrt(d, a)
                | Op::Abs(d, a)
                | Op::Atan(d, a)
                | Op::Tanh(d, a) => {
                    if (0..dirs).all(|k| grad_of(&grad, a, k) == zero) {
                        (d, vec![zero; dirs])
                    } else {
                        let (x, y) = (rv(a), Val::Reg(d));
                        let one = Val::Const(1.0);
                        // The derivative f'(a) as a value.
                        let fp = match op {
                            Op::Sin(..) => self.unary(Func::Cos, x),
                            Op::Cos(..) => {
                                let s = self.unary(Func::Sin, x);
                                self.gneg(s)
                            }
                            Op::Tan(..) => {
                                let y2 = self.bin(BinOp::Mul, y, y);
                                self.bin(BinOp::Add, one, y2)
                            }
                            Op::Exp(..) => y,
                            Op::Log(..) => self.bin(BinOp::Div, one, x),
                            Op::Sqrt(..) => {
                                let two_y = self.bin(BinOp::Mul, Val::Const(2.0), y);
                                self.bin(BinOp::Div, one, two_y)
                            }
                            Op::Abs(..) => self.emit(30, x, x, |d, a, _| Op::Sign(d, a)),
                            Op::Atan(..) => {
                                let x2 = self.bin(BinOp::Mul, x, x);
                                let den = self.bin(BinOp::Add, one, x2);
                                self.bin(BinOp::Div, one, den)
                            }
                            _ => {
                                let y2 = self.bin(BinOp::Mul, y, y);
                                self.bin(BinOp::Sub, one, y2)
                            }
                        };
                        (d, self.map1(&grad, a, dirs, |c, ga| c.gmul(fp, ga)))
                    }
                }
                Op::Atan2(d, a, b) => {
                    // (b ga - a gb) / (a^2 + b^2)
                    let a2 = self.bin(BinOp::Mul, rv(a), rv(a));
                    let b2 = self.bin(BinOp::Mul, rv(b), rv(b));
                    let den = self.bin(BinOp::Add, a2, b2);
                    (
                        d,
                        self.map2(&grad, a, b, dirs, |c, ga, gb| {
                            let x = c.gmul(rv(b), ga);
                            let y = c.gmul(rv(a), gb);
                            match c.gsub(x, y) {
                                Val::Const(0.0) => zero,
                                v => c.bin(BinOp::Div, v, den),
                            }
                        }),
                    )
                }
                // Only emitted by this function, after the value instructions.
                Op::Sign(d, _) => (d, vec![zero; dirs]),
            };
            if grad.len() <= d as usize {
                grad.resize(d as usize + 1, Vec::new());
            }
            grad[d as usize] = out;
        }
        outputs
            .iter()
            .map(|v| match v {
                Val::Const(_) => vec![zero; dirs],
                Val::Reg(r) => (0..dirs).map(|k| grad_of(&grad, *r, k)).collect(),
            })
            .collect()
    }

    fn finish(mut self, outputs: Vec<Val>) -> Program {
        let outputs = outputs.into_iter().map(|v| self.reg_of(v)).collect();
        debug_assert!(self.regs.len() >= self.inputs);
        // With the parameters as inputs, move the instructions that depend on parameters and
        // constants only to the front (the prelude, run once per parameter set), keeping the
        // order within both parts: valid because every instruction writes a fresh register
        // and reads only registers written before it. (With folded parameters every
        // instruction depends on a state, u or a disturbance, so there is no prelude.)
        let mut prelude = 0;
        if self.generic {
            let (fixed, rest): (Vec<Op>, Vec<Op>) = self
                .ops
                .iter()
                .copied()
                .partition(|op| !self.varies_reg(op.regs().0));
            prelude = fixed.len();
            self.ops = fixed.into_iter().chain(rest).collect();
        }
        let size = self.regs.len().next_power_of_two();
        self.regs.resize(size, 0.0);
        Program {
            ops: self.ops,
            prelude,
            inputs: self.inputs,
            mask: size - 1,
            regs: self.regs,
            outputs,
            math: self.math,
        }
    }
}

/// d register / d input k, zero where nothing was recorded (constants, disturbances).
fn grad_of(grad: &[Vec<Val>], r: u32, k: usize) -> Val {
    grad.get(r as usize)
        .and_then(|g| g.get(k))
        .copied()
        .unwrap_or(Val::Const(0.0))
}

fn ordered(x: Val, y: Val) -> (Val, Val) {
    let kx = match x.key() {
        Key::Reg(r) => (1, r as u64),
        Key::Const(b) => (0, b),
    };
    let ky = match y.key() {
        Key::Reg(r) => (1, r as u64),
        Key::Const(b) => (0, b),
    };
    if kx <= ky { (x, y) } else { (y, x) }
}

/// Compiles `exprs` of `model` (with its lets) for fixed parameter values `params`, to be
/// folded and run with `math`.
pub fn compile(math: &'static Math, model: &Model, params: &[f64], exprs: &[&Expr]) -> Program {
    let mut c = Compiler::new(math, model, params);
    let outs: Vec<Val> = exprs.iter().map(|e| c.compile(e)).collect();
    c.finish(outs)
}

/// Compiles `exprs` together with their derivatives with respect to the first `dirs`
/// inputs (states, then u): outputs `0..m` are the values, then `m + i * dirs + j` is
/// d expr_i / d input_j (forward-mode differentiation of the straight-line program, so
/// value and derivatives share every subexpression).
///
/// Unlike [`compile`], the uncertain parameters stay inputs (registers after the
/// disturbances; set them with [`Program::set_params`]), so that one program serves every
/// run and code generation can print it: generated simulators then evaluate the same
/// Jacobian, bit for bit. Instructions that depend on the parameters only are moved to the
/// front (the prelude), run once per parameter set.
pub fn compile_with_gradient(
    math: &'static Math,
    model: &Model,
    exprs: &[&Expr],
    dirs: usize,
) -> Program {
    let mut c = Compiler::with_inputs(math, model, &[], true);
    let mut outs: Vec<Val> = exprs.iter().map(|e| c.compile(e)).collect();
    let grads = c.gradient(&outs, dirs);
    outs.extend(grads.into_iter().flatten());
    c.finish(outs)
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

/// Evaluates a constant expression (operating point entries) for fixed parameters.
pub fn eval_const(math: &'static Math, model: &Model, params: &[f64], e: &Expr) -> f64 {
    let mut p = compile(math, model, params, &[e]);
    let n = model.states.len();
    let x = vec![0.0; n];
    let w = vec![0.0; model.disturbances.len()];
    p.run(&x, 0.0, &w);
    p.out(0)
}

fn with_params(mut p: Program, params: &[f64]) -> Program {
    p.set_params(params);
    p
}

/// The parameter-independent part of a compiled nonlinear plant: the programs of its exact
/// Jacobian and output gradient ([`compile_with_gradient`]), compiled once per model and
/// shared by every run.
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
    pub a: Vec<Vec<f64>>,
    pub b: Vec<f64>,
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
