//! The plant's exact Jacobian as generated Rust: consumes the model, compiles its
//! derivatives with forward-mode differentiation (`program::compile_with_gradient`, the
//! program robc's in-process simulator runs for its stiff integrator) and prints that
//! program instruction by instruction, so that generated simulators compute the same bits.

use super::arg_name;
use super::rust::{Writer, f64_lit};
use crate::ir::{ExprKind, Model};
use crate::program::{Op, Program, compile_with_gradient};
use crate::sim::core::Math;

/// Lints that straight-line generated arithmetic can trip without being wrong: a folded
/// literal equal to a `consts` value, `r * -1.0` from a power rule, `a - a` from a model.
const ALLOW: &str = "#[allow(clippy::approx_constant, clippy::eq_op, clippy::neg_multiply)]";

/// Which helper functions the printed code calls.
#[derive(Clone, Copy, Debug, Default)]
pub struct Helpers {
    pub sign: bool,
    pub powv: bool,
}

/// The generated `jacobian` and `output_gradient` methods of the nonlinear plant's `Model`
/// (inside its `impl` block); returns the helpers they use.
pub(crate) fn emit_nonlinear(w: &mut Writer, model: &Model) -> Helpers {
    let Some(nl) = model.nonlinear.as_ref() else {
        return Helpers::default();
    };
    let n = model.states.len();
    let md = model.disturbances.len();
    let ders: Vec<_> = nl.der.iter().collect();
    let der = compile_with_gradient(&Math::STD, model, &ders, n + 1);
    // The program's outputs: the n values, then per derivative i its n + 1 directions
    // (the states, then u).
    let mut targets: Vec<String> = (0..n).map(|i| format!("dx[{i}]")).collect();
    for i in 0..n {
        targets.extend((0..n).map(|j| format!("jx[{}]", i * n + j)));
        targets.push(format!("ju[{i}]"));
    }
    let mut helpers = Helpers::default();
    let mut body = w.nested();
    straight_line(&der, model, &targets, &mut helpers, &mut body);
    // Wrapped by hand: `Writer::doc` would move "runs" up a line and change the output.
    w.line("/// Writes f(x, u, w) into `dx`, df/dx (row-major) into `jx` and df/du into `ju`:");
    w.line("/// forward-mode derivatives of the model, printed from the program robc's simulator");
    w.line("/// runs for its stiff integrator, so both compute the same bits.");
    w.line(ALLOW);
    let arg = |v| arg_name(body.text(), v);
    w.function(
        &jacobian_sig(n, md, [&arg("x"), &arg("u"), &arg("w"), "dx", "jx", "ju"]),
        body,
    );
    w.blank();

    w.doc(
        "///",
        "Writes the gradient dh/dx of the tracked output into `g`.",
    );
    let mut body = w.nested();
    if let ExprKind::State(k) = model.output.expr.kind {
        body.line(&format!("*g = [0.0; {n}];"));
        body.line(&format!("g[{k}] = 1.0;"));
    } else {
        let p = compile_with_gradient(&Math::STD, model, &[&model.output.expr], n);
        let mut targets = vec![String::new()];
        targets.extend((0..n).map(|j| format!("g[{j}]")));
        straight_line(&p, model, &targets, &mut helpers, &mut body);
        w.line(ALLOW);
    }
    let arg = |v| arg_name(body.text(), v);
    w.function(&gradient_sig(n, md, [&arg("x"), &arg("w"), "g"]), body);
    helpers
}

/// The same two methods for the linear form x' = A x + b u, y = c x (as the in-process
/// `LinearPlant` computes them).
pub(crate) fn emit_linear(w: &mut Writer, model: &Model) {
    let n = model.states.len();
    let md = model.disturbances.len();
    w.doc(
        "///",
        "Writes f(x, u, w) into `dx`, df/dx = A (row-major) into `jx` and df/du = b into `ju`.",
    );
    w.open_fn(&jacobian_sig(n, md, ["x", "u", "w", "dx", "jx", "ju"]));
    w.line("self.derivatives(x, u, w, dx);");
    w.open(&format!(
        "for (chunk, row) in jx.chunks_exact_mut({n}).zip(&self.a)"
    ));
    w.line("chunk.copy_from_slice(row);");
    w.close("");
    w.line("ju.copy_from_slice(&self.b);");
    w.close("");
    w.blank();
    w.doc(
        "///",
        "Writes the gradient dh/dx = c of the tracked output into `g`.",
    );
    w.open_fn(&gradient_sig(n, md, ["_x", "_w", "g"]));
    w.line("g.copy_from_slice(&self.c);");
    w.close("");
}

/// The two methods for a model without dynamics (which has nothing to simulate).
pub(crate) fn emit_none(w: &mut Writer, model: &Model) {
    let n = model.states.len();
    let md = model.disturbances.len();
    w.doc("///", "No dynamics: nothing to write.");
    let names = ["_x", "_u", "_w", "_dx", "_jx", "_ju"];
    w.signature(&format!("{} {{}}", jacobian_sig(n, md, names)));
    w.blank();
    w.doc("///", "No output gradient.");
    w.signature(&format!("{} {{}}", gradient_sig(n, md, ["_x", "_w", "_g"])));
}

/// The signature of `jacobian` (without its body), its arguments named `names`: x, u, w,
/// dx, jx, ju.
fn jacobian_sig(n: usize, md: usize, names: [&str; 6]) -> String {
    let [x, u, w, dx, jx, ju] = names;
    format!(
        "pub fn jacobian(&self, {x}: &[f64; {n}], {u}: f64, {w}: &[f64; {md}], {dx}: &mut [f64; {n}], {jx}: &mut [f64; {}], {ju}: &mut [f64; {n}])",
        n * n
    )
}

/// The signature of `output_gradient` (without its body), its arguments named `names`: x,
/// w, g.
fn gradient_sig(n: usize, md: usize, names: [&str; 3]) -> String {
    let [x, w, g] = names;
    format!(
        "pub fn output_gradient(&self, {x}: &[f64; {n}], {w}: &[f64; {md}], {g}: &mut [f64; {n}])"
    )
}

/// The program as `let` statements (only the instructions some result needs) followed by
/// `target = register;` for every non-empty target, noting the helpers it calls.
fn straight_line(
    p: &Program,
    model: &Model,
    targets: &[String],
    helpers: &mut Helpers,
    w: &mut Writer,
) {
    let ops = p.ops();
    let outputs = p.outputs();
    let (writer, live) = live_instructions(ops, outputs, targets);
    let n = model.states.len();
    let md = model.disturbances.len();
    let operand = |r: u32| -> String {
        let i = r as usize;
        if writer.contains_key(&r) {
            format!("r{r}")
        } else if i < n {
            format!("x[{i}]")
        } else if i == n {
            "u".to_string()
        } else if i < n + 1 + md {
            format!("w[{}]", i - n - 1)
        } else if i < p.inputs() {
            format!("self.params[{}]", i - n - 1 - md)
        } else {
            literal(p.initial(r))
        }
    };
    for (op, _) in ops.iter().zip(&live).filter(|(_, live)| **live) {
        let (d, rhs) = rust_rhs(op, &operand, helpers);
        w.line(&format!("let r{d} = {rhs};"));
    }
    for (r, t) in outputs.iter().zip(targets) {
        if !t.is_empty() {
            let v = operand(*r);
            // A bare negative literal needs no parentheses on the right of `=`.
            let v = match v.strip_prefix("(-") {
                Some(rest) => format!("-{}", rest.trim_end_matches(')')),
                None => v,
            };
            w.line(&format!("{t} = {v};"));
        }
    }
}

/// Which instruction writes each register, and which instructions some output with a
/// non-empty target needs (transitively).
fn live_instructions(
    ops: &[Op],
    outputs: &[u32],
    targets: &[String],
) -> (std::collections::HashMap<u32, usize>, Vec<bool>) {
    let mut writer = std::collections::HashMap::new();
    for (k, op) in ops.iter().enumerate() {
        writer.insert(op.regs().0, k);
    }
    let mut live = vec![false; ops.len()];
    let mut stack: Vec<u32> = outputs
        .iter()
        .zip(targets)
        .filter(|(_, t)| !t.is_empty())
        .map(|(r, _)| *r)
        .collect();
    while let Some(r) = stack.pop() {
        if let Some(&k) = writer.get(&r)
            && !live[k]
        {
            live[k] = true;
            stack.extend(ops[k].regs().1.iter().flatten());
        }
    }
    (writer, live)
}

/// One instruction as its destination register and the Rust expression of its value, the
/// operands named by `o`; notes the helpers it calls.
fn rust_rhs(op: &Op, o: &dyn Fn(u32) -> String, helpers: &mut Helpers) -> (u32, String) {
    match *op {
        Op::Add(d, a, b) => (d, format!("{} + {}", o(a), o(b))),
        Op::Sub(d, a, b) => (d, format!("{} - {}", o(a), o(b))),
        Op::Mul(d, a, b) => (d, format!("{} * {}", o(a), o(b))),
        Op::Div(d, a, b) => (d, format!("{} / {}", o(a), o(b))),
        Op::Pow(d, a, b) => (d, format!("f64::powf({}, {})", o(a), o(b))),
        Op::Powv(d, a, b) => {
            helpers.powv = true;
            (d, format!("powv({}, {})", o(a), o(b)))
        }
        Op::Powi(d, a, e) => (d, format!("f64::powi({}, {e})", o(a))),
        Op::Neg(d, a) => (d, format!("-{}", o(a))),
        Op::Sin(d, a) => (d, format!("f64::sin({})", o(a))),
        Op::Cos(d, a) => (d, format!("f64::cos({})", o(a))),
        Op::Tan(d, a) => (d, format!("f64::tan({})", o(a))),
        Op::Exp(d, a) => (d, format!("f64::exp({})", o(a))),
        Op::Log(d, a) => (d, format!("f64::ln({})", o(a))),
        Op::Sqrt(d, a) => (d, format!("f64::sqrt({})", o(a))),
        Op::Abs(d, a) => (d, format!("f64::abs({})", o(a))),
        Op::Atan(d, a) => (d, format!("f64::atan({})", o(a))),
        Op::Tanh(d, a) => (d, format!("f64::tanh({})", o(a))),
        Op::Atan2(d, a, b) => (d, format!("f64::atan2({}, {})", o(a), o(b))),
        Op::MulAdd(d, a, b, c) => (d, format!("{} * {} + {}", o(a), o(b), o(c))),
        Op::MulSub(d, a, b, c) => (d, format!("{} * {} - {}", o(a), o(b), o(c))),
        Op::SubMul(d, a, b, c) => (d, format!("{} - {} * {}", o(c), o(a), o(b))),
        Op::MulMul(d, a, b, c) => (d, format!("{} * {} * {}", o(a), o(b), o(c))),
        Op::Dot(d, a, b, c, e) => (d, format!("{} * {} + {} * {}", o(a), o(b), o(c), o(e))),
        Op::DotSub(d, a, b, c, e) => (d, format!("{} * {} - {} * {}", o(a), o(b), o(c), o(e))),
        Op::Sign(d, a) => {
            helpers.sign = true;
            (d, format!("sign({})", o(a)))
        }
    }
}

/// A literal for a folded constant; negative ones in parentheses so that they can follow
/// any operator.
fn literal(v: f64) -> String {
    let s = f64_lit(v);
    if s.starts_with('-') {
        format!("({s})")
    } else {
        s
    }
}

/// The simulator's `Op::Sign`: the derivative of `abs`, with sign(0) = 0.
pub const SIGN: &str = r#"
/// The derivative of `abs` as robc's simulator computes it: -1, 0 or 1 (and NaN stays NaN).
fn sign(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        v
    }
}
"#;
