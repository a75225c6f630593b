//! The compiler proper: expressions to instructions, with folding ([`super::fold`]),
//! sharing of common subexpressions, and forward-mode differentiation.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use super::fold::{self, Operand, Rule, call1};
use super::{Op, Program};
use crate::ir::{BinOp, Expr, ExprKind, Func, Model};
use crate::sim::core::Math;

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
            ExprKind::Num(q) => Val::Const(q.to_f64()),
            ExprKind::Deg(inner) => match self.compile(inner) {
                Val::Const(c) => Val::Const(fold::degrees(c)),
                v => self.bin(BinOp::Mul, v, Val::Const(fold::PER_DEGREE)),
            },
            ExprKind::Const(i) => Val::Const(
                self.model
                    .consts
                    .get(*i)
                    .map_or(f64::NAN, |c| c.value.to_f64()),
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
                let known: Option<Vec<f64>> = vals
                    .iter()
                    .map(|v| match v {
                        Val::Const(c) => Some(*c),
                        Val::Reg(_) => None,
                    })
                    .collect();
                if let Some(known) = known {
                    return Val::Const(fold::call(self.math, *f, &known));
                }
                match (f, vals.as_slice()) {
                    (Func::Atan2, [a, b]) => self.emit(2, *a, *b, Op::Atan2),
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

    /// What [`fold::binary`] needs to know of an operand: a register of a program whose
    /// parameters are inputs is `Fixed` when no state, input or disturbance reaches it.
    fn operand(&self, v: Val) -> Operand {
        match v {
            Val::Const(c) => Operand::Const(c),
            Val::Reg(r) if self.varies_reg(r) => Operand::Varying,
            Val::Reg(_) => Operand::Fixed,
        }
    }

    fn bin(&mut self, op: BinOp, a: Val, b: Val) -> Val {
        match fold::binary(self.math, op, self.operand(a), self.operand(b)) {
            Rule::Fold(v) => Val::Const(v),
            Rule::Left => a,
            Rule::Right => b,
            // x^2 is x * x, shared with every other x * x.
            Rule::Square => self.bin(BinOp::Mul, a, a),
            Rule::Powi(k) => self.emit(4, a, b, move |d, a, _| Op::Powi(d, a, k)),
            Rule::Powv => self.emit(31, a, b, Op::Powv),
            Rule::Powf => self.emit(5, a, b, Op::Pow),
            Rule::Apply => match op {
                // Addition and multiplication commute: order operands for sharing.
                BinOp::Add => {
                    let (x, y) = ordered(a, b);
                    self.emit(6, x, y, Op::Add)
                }
                BinOp::Mul => {
                    let (x, y) = ordered(a, b);
                    self.emit(7, x, y, Op::Mul)
                }
                BinOp::Sub => self.emit(8, a, b, Op::Sub),
                BinOp::Div => self.emit(9, a, b, Op::Div),
                // Invariant: fold::binary decides every power (Fold, Left, Square, Powi,
                // Powv or Powf); this arm keeps the match total with the general power.
                BinOp::Pow => self.emit(5, a, b, Op::Pow),
            },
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

/// Evaluates a constant expression (operating point entries) for fixed parameters.
pub fn eval_const(math: &'static Math, model: &Model, params: &[f64], e: &Expr) -> f64 {
    let mut p = compile(math, model, params, &[e]);
    let n = model.states.len();
    let x = vec![0.0; n];
    let w = vec![0.0; model.disturbances.len()];
    p.run(&x, 0.0, &w);
    p.out(0)
}
