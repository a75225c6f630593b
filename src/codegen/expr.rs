//! Lowers the checked model's expressions (`ir::Expr`, with lets) to Rust statements:
//! consumes an expression tree, produces straight-line `let` statements that compute exactly
//! what the in-process simulator's compiled program computes (same operations in the same
//! order, so the same bits), laid out within rustfmt's widths.
//!
//! The folding decisions are not repeated here: every binary operation asks
//! [`fold::binary`], the rule the expression compiler (`crate::program`) follows, and known
//! calls and `deg` fold with [`fold::call`] and [`fold::degrees`]. A value known when robc
//! runs (numbers and constants) is printed as the constant expression or, for calls and
//! powers, as its folded literal; a value that depends on the uncertain parameters is
//! computed at run time with the operation the simulator folds it with (`powv` repeats the
//! power rule for a parameter exponent); a value that depends on the signals is computed at
//! run time as the rule says.

use super::rust::{self, Scope, Writer, f64_lit};
use crate::ir::{BinOp, Expr, ExprKind, Func, Model};
use crate::program::fold::{self, Operand, Rule};
use crate::sim::core::Math;

/// Longest method call or helper call kept on one line (rustfmt's `fn_call_width` and
/// `chain_width` defaults are 60).
const CALL_WIDTH: usize = 60;

/// A Rust expression under construction.
#[derive(Clone, Debug)]
pub enum P {
    /// An identifier, a path or a non-negative literal.
    Atom(String),
    /// A number literal (negative ones print with a unary minus).
    Lit(f64),
    /// A reference to statement `id` (a let, a binding or a temporary).
    Var(usize),
    /// Unary minus.
    Neg(Box<P>),
    /// `+ - * /`.
    Bin(char, Box<P>, Box<P>),
    /// `recv.name(args)`.
    Method(Box<P>, &'static str, Vec<P>),
    /// `name(args)` (the `powv` helper).
    Call(&'static str, Vec<P>),
}

/// What is known about a lowered value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    /// Known when robc runs (numbers and constants), with its value.
    Known(f64),
    /// Constant in time, depends on the uncertain parameters.
    Param,
    /// Depends on states, the input or disturbances.
    Signal,
}

impl Kind {
    fn join(self, other: Kind) -> Kind {
        match (self, other) {
            (Kind::Signal, _) | (_, Kind::Signal) => Kind::Signal,
            (Kind::Param, _) | (_, Kind::Param) => Kind::Param,
            (Kind::Known(_), Kind::Known(_)) => Kind::Known(f64::NAN),
        }
    }
    fn known(self) -> Option<f64> {
        match self {
            Kind::Known(v) => Some(v),
            _ => None,
        }
    }
}

/// Where a model name comes from when it is used in the generated function.
#[derive(Clone, Debug)]
pub struct Bindings {
    /// Rust names of the model's constants (top-level `const`s).
    pub consts: Vec<String>,
    /// Expression giving uncertain parameter i (e.g. `self.params[0]`).
    pub params: Vec<String>,
    /// Expression giving state i (e.g. `x[0]`); `None` when states are not in scope.
    pub states: Option<Vec<String>>,
    /// Expression giving the input; `None` means the input reads as 0 (the output map).
    pub input: Option<String>,
    /// Expression giving disturbance j.
    pub disturbances: Option<Vec<String>>,
}

/// One statement: `let name = value;`.
#[derive(Clone, Debug)]
struct Stmt {
    name: String,
    value: P,
}

/// Builds the statements of one generated function.
pub struct Lowering<'m> {
    model: &'m Model,
    bind: Bindings,
    scope: Scope,
    stmts: Vec<Stmt>,
    /// Statement id of each let, state, parameter, disturbance and the input once bound.
    lets: Vec<Option<(P, Kind)>>,
    states: Vec<Option<usize>>,
    params: Vec<Option<usize>>,
    disturbances: Vec<Option<usize>>,
    input: Option<usize>,
    /// Whether the generated function needs the `powv` helper.
    pub uses_powv: bool,
}

impl<'m> Lowering<'m> {
    /// `reserved` are names the function already uses (its parameters).
    pub fn new(model: &'m Model, bind: Bindings, reserved: &[&str]) -> Lowering<'m> {
        Lowering {
            model,
            bind,
            scope: Scope::new(reserved),
            stmts: Vec::new(),
            lets: vec![None; model.lets.len()],
            states: vec![None; model.states.len()],
            params: vec![None; model.params.len()],
            disturbances: vec![None; model.disturbances.len()],
            input: None,
            uses_powv: false,
        }
    }

    fn bind(&mut self, name: &str, value: P) -> usize {
        let name = self.scope.local(name);
        self.stmts.push(Stmt { name, value });
        self.stmts.len() - 1
    }

    fn signal(slot: Option<usize>) -> (P, Kind) {
        match slot {
            Some(id) => (P::Var(id), Kind::Signal),
            None => (P::Lit(0.0), Kind::Known(0.0)),
        }
    }

    /// Lowers `e`, binding the lets, states and parameters it uses on first use.
    pub fn lower(&mut self, e: &Expr) -> (P, Kind) {
        let model = self.model;
        match &e.kind {
            ExprKind::Num(q) => {
                let v = q.to_f64();
                (P::Lit(v), Kind::Known(v))
            }
            ExprKind::Deg(inner) => {
                let (p, k) = self.lower(inner);
                let pi = || P::Atom("core::f64::consts::PI".into());
                match k {
                    // Folded as the simulator folds it, c * PI / 180 (left to right).
                    Kind::Known(c) => (
                        bin('/', bin('*', p, pi()), P::Lit(180.0)),
                        Kind::Known(fold::degrees(c)),
                    ),
                    // Signal or parameter times the folded constant PI / 180.
                    _ => (bin('*', p, bin('/', pi(), P::Lit(180.0))), k),
                }
            }
            ExprKind::Const(i) => {
                let v = model.consts.get(*i).map_or(f64::NAN, |c| c.value.to_f64());
                match self.bind.consts.get(*i) {
                    Some(name) => (P::Atom(name.clone()), Kind::Known(v)),
                    None => (P::Lit(v), Kind::Known(v)),
                }
            }
            ExprKind::Param(i) => (P::Var(self.param(*i)), Kind::Param),
            ExprKind::State(i) => Self::signal(self.indexed_signal(false, *i)),
            ExprKind::Input => {
                if self.input.is_none()
                    && let Some(src) = self.bind.input.clone()
                {
                    self.input = Some(self.bind(&model.input.name, P::Atom(src)));
                }
                Self::signal(self.input)
            }
            ExprKind::Disturbance(j) => Self::signal(self.indexed_signal(true, *j)),
            ExprKind::Let(i) => self.lower_let(*i),
            ExprKind::Neg(a) => {
                let (p, k) = self.lower(a);
                let k = match k {
                    Kind::Known(c) => Kind::Known(-c),
                    k => k,
                };
                (neg(p), k)
            }
            ExprKind::Binary(op, a, b) => {
                let a = self.lower(a);
                let b = self.lower(b);
                self.binary(*op, a, b)
            }
            ExprKind::Call(f, args) => {
                let vals: Vec<(P, Kind)> = args.iter().map(|a| self.lower(a)).collect();
                self.call(*f, vals)
            }
        }
    }

    /// The variable of parameter `i`, bound on first use.
    fn param(&mut self, i: usize) -> usize {
        if let Some(id) = self.params.get(i).copied().flatten() {
            return id;
        }
        let model = self.model;
        let src = self.bind.params.get(i).cloned().unwrap_or_default();
        let name = model.params.get(i).map_or("param", |p| p.name.as_str());
        let id = self.bind(name, P::Atom(src));
        if let Some(slot) = self.params.get_mut(i) {
            *slot = Some(id);
        }
        id
    }

    /// The variable of state `i` (of disturbance `i` when `disturbance`), bound to its
    /// source on first use; None when this lowering has no source for it (its value is
    /// then 0).
    fn indexed_signal(&mut self, disturbance: bool, i: usize) -> Option<usize> {
        let model = self.model;
        let (cache, sources, decls) = if disturbance {
            (
                &self.disturbances,
                &self.bind.disturbances,
                &model.disturbances,
            )
        } else {
            (&self.states, &self.bind.states, &model.states)
        };
        if let Some(id) = cache.get(i).copied().flatten() {
            return Some(id);
        }
        let src = sources.as_ref()?.get(i).cloned().unwrap_or_default();
        let id = self.bind(&decls[i].name, P::Atom(src));
        let cache = if disturbance {
            &mut self.disturbances
        } else {
            &mut self.states
        };
        if let Some(slot) = cache.get_mut(i) {
            *slot = Some(id);
        }
        Some(id)
    }

    /// Let `i`, lowered once: a known let stays an expression of constants (so that folding
    /// decisions downstream see its value); others get a named statement.
    fn lower_let(&mut self, i: usize) -> (P, Kind) {
        if let Some(Some(done)) = self.lets.get(i) {
            return done.clone();
        }
        let model = self.model;
        let Some(l) = model.lets.get(i) else {
            return (P::Lit(f64::NAN), Kind::Known(f64::NAN));
        };
        let (p, k) = self.lower(&l.expr);
        let done = match (k, &p) {
            (Kind::Known(_), _) | (_, P::Var(_)) => (p, k),
            _ => (P::Var(self.bind(&l.name, p)), k),
        };
        self.lets[i] = Some(done.clone());
        done
    }

    fn call(&mut self, f: Func, vals: Vec<(P, Kind)>) -> (P, Kind) {
        let known: Option<Vec<f64>> = vals.iter().map(|(_, k)| k.known()).collect();
        if let Some(v) = known {
            // Folded when robc runs, as the simulator folds it.
            let value = fold::call(&Math::STD, f, &v);
            return (P::Lit(value), Kind::Known(value));
        }
        let kind = vals
            .iter()
            .fold(Kind::Known(0.0), |acc, (_, k)| acc.join(*k));
        let mut it = vals.into_iter().map(|(p, _)| p);
        let Some(first) = it.next() else {
            return (P::Lit(f64::NAN), Kind::Known(f64::NAN));
        };
        let args: Vec<P> = it.collect();
        (P::Method(Box::new(first), method_name(f), args), kind)
    }

    fn binary(&mut self, op: BinOp, (a, ka): (P, Kind), (b, kb): (P, Kind)) -> (P, Kind) {
        let kind = ka.join(kb);
        if kind == Kind::Param {
            // Constant in time, depends on the parameters: the simulator's program has the
            // parameters folded in, so it folds this too, with `binop`; the generated code
            // computes the same operation at run time (`powv` repeats the power rule).
            return match op {
                BinOp::Pow => {
                    self.uses_powv = true;
                    (P::Call("powv", vec![a, b]), kind)
                }
                _ => (bin(op_char(op), a, b), kind),
            };
        }
        let operand = |k: Kind| match k {
            Kind::Known(v) => Operand::Const(v),
            Kind::Param => Operand::Fixed,
            Kind::Signal => Operand::Varying,
        };
        match fold::binary(&Math::STD, op, operand(ka), operand(kb)) {
            // Known when robc runs: a power prints as its folded literal, the rest as the
            // constant expression (rustc folds it to the same bits).
            Rule::Fold(v) => match op {
                BinOp::Pow => (P::Lit(v), Kind::Known(v)),
                _ => (bin(op_char(op), a, b), Kind::Known(v)),
            },
            Rule::Left => (a, ka),
            Rule::Right => (b, kb),
            Rule::Square => {
                let a = self.atom(a);
                (bin('*', a.clone(), a), kind)
            }
            Rule::Powi(k) => (
                P::Method(Box::new(a), "powi", vec![P::Atom(format!("{k}"))]),
                kind,
            ),
            Rule::Powv => {
                self.uses_powv = true;
                (P::Call("powv", vec![a, b]), kind)
            }
            Rule::Powf => (P::Method(Box::new(a), "powf", vec![b]), kind),
            // x * -1 prints as -x: the same bits (multiplying by -1 is exact).
            Rule::Apply if op == BinOp::Mul && kb.known() == Some(-1.0) => (neg(a), ka),
            Rule::Apply if op == BinOp::Mul && ka.known() == Some(-1.0) => (neg(b), kb),
            Rule::Apply => (bin(op_char(op), a, b), kind),
        }
    }

    /// Makes `p` cheap to repeat: an atom stays, anything else is bound to a temporary.
    fn atom(&mut self, p: P) -> P {
        match p {
            P::Atom(_) | P::Var(_) | P::Lit(_) => p,
            other => P::Var(self.bind("t", other)),
        }
    }

    /// Writes the statements that `outputs` need (in dependency order) followed by one line
    /// per output, `target = expr;` (`targets[k]` names output k), into `w` (whose
    /// indentation counts in the widths). Statements nothing uses are left out, so the
    /// function has no unused variables.
    pub(crate) fn finish(mut self, outputs: Vec<(String, P)>, w: &mut Writer) {
        // A tail expression that is just a bound name is inlined (no `let x = ..; x`).
        let outputs: Vec<(String, P)> = outputs
            .into_iter()
            .map(|(target, p)| match p {
                P::Var(id) if target.is_empty() => {
                    let value = self.stmts.get(id).map_or(P::Var(id), |s| s.value.clone());
                    (target, value)
                }
                p => (target, p),
            })
            .collect();
        let mut used = vec![false; self.stmts.len()];
        let mut stack: Vec<usize> = Vec::new();
        for (_, p) in &outputs {
            vars(p, &mut stack);
        }
        while let Some(id) = stack.pop() {
            if id < used.len() && !used[id] {
                used[id] = true;
                vars(&self.stmts[id].value, &mut stack);
            }
        }
        let indent = w.indent();
        let mut lines = Vec::new();
        let stmts = std::mem::take(&mut self.stmts);
        for (id, s) in stmts.iter().enumerate() {
            if used[id] {
                let head = format!("let {} = ", s.name);
                let stem = s.name.clone();
                self.line(&head, &stem, s.value.clone(), &stmts, indent, &mut lines);
            }
        }
        for (target, p) in outputs {
            // An empty target is the function's tail expression.
            let head = if target.is_empty() {
                String::new()
            } else {
                format!("{target} = ")
            };
            self.line(&head, "t", p, &stmts, indent, &mut lines);
        }
        if let Some(last) = lines.last_mut()
            && is_tail(last)
        {
            last.pop();
        }
        for line in &lines {
            w.line(line);
        }
    }

    /// Prints `head expr;` as a line to be written at `indent`, first moving subexpressions
    /// into temporaries until the line and every call on it are within rustfmt's widths.
    fn line(
        &mut self,
        head: &str,
        stem: &str,
        p: P,
        stmts: &[Stmt],
        indent: usize,
        out: &mut Vec<String>,
    ) {
        let mut p = p;
        loop {
            let text = print(&p, stmts);
            // The statement and its `;` within the width.
            let fits = indent + head.len() + text.len() < rust::MAX_WIDTH;
            if fits && calls_fit(&p, stmts) {
                out.push(format!("{head}{text};"));
                return;
            }
            // Hoist the largest compound subexpression (a call that is too wide first).
            let Some(path) = hoist_target(&p, stmts, !fits) else {
                out.push(format!("{head}{text};"));
                return;
            };
            let sub = take_at(&mut p, &path, P::Atom(String::new()));
            let name = self.scope.local(&format!("{stem}_part"));
            let sub_head = format!("let {name} = ");
            self.line(&sub_head, stem, sub, stmts, indent, out);
            let _ = take_at(&mut p, &path, P::Atom(name));
        }
    }
}

/// Whether a printed statement is the function's tail expression (no `let`, no
/// assignment), which takes no `;`.
fn is_tail(line: &str) -> bool {
    line.ends_with(';') && !line.starts_with("let ") && !line.contains(" = ")
}

fn method_name(f: Func) -> &'static str {
    match f {
        Func::Sin => "sin",
        Func::Cos => "cos",
        Func::Tan => "tan",
        Func::Exp => "exp",
        Func::Log => "ln",
        Func::Sqrt => "sqrt",
        Func::Abs => "abs",
        Func::Atan => "atan",
        Func::Atan2 => "atan2",
        Func::Tanh => "tanh",
    }
}

fn op_char(op: BinOp) -> char {
    match op {
        BinOp::Add => '+',
        BinOp::Sub => '-',
        BinOp::Mul => '*',
        BinOp::Div => '/',
        // Powers never print as an operator (they become method calls); unreachable in
        // practice, and `^` would not compile, which a test would notice.
        BinOp::Pow => '^',
    }
}

fn bin(op: char, a: P, b: P) -> P {
    P::Bin(op, Box::new(a), Box::new(b))
}

fn neg(p: P) -> P {
    P::Neg(Box::new(p))
}

/// Statement ids referenced by `p`.
fn vars(p: &P, out: &mut Vec<usize>) {
    match p {
        P::Var(id) => out.push(*id),
        P::Atom(_) | P::Lit(_) => {}
        P::Neg(a) => vars(a, out),
        P::Bin(_, a, b) => {
            vars(a, out);
            vars(b, out);
        }
        P::Method(r, _, args) => {
            vars(r, out);
            args.iter().for_each(|a| vars(a, out));
        }
        P::Call(_, args) => args.iter().for_each(|a| vars(a, out)),
    }
}

/// Binding strength: 4 postfix and atoms, 3 unary minus, 2 `* /`, 1 `+ -`.
fn prec(p: &P) -> u8 {
    match p {
        P::Lit(v) if v.is_sign_negative() && !v.is_nan() => 3,
        P::Atom(_) | P::Lit(_) | P::Var(_) | P::Method(..) | P::Call(..) => 4,
        P::Neg(_) => 3,
        P::Bin('+' | '-', ..) => 1,
        P::Bin(..) => 2,
    }
}

fn wrap(p: &P, need: u8, stmts: &[Stmt]) -> String {
    let s = print(p, stmts);
    if prec(p) < need { format!("({s})") } else { s }
}

/// Prints `p` as Rust source.
fn print(p: &P, stmts: &[Stmt]) -> String {
    match p {
        P::Atom(s) => s.clone(),
        P::Lit(v) => f64_lit(*v),
        P::Var(id) => stmts.get(*id).map_or_else(String::new, |s| s.name.clone()),
        P::Neg(a) => {
            let inner = wrap(a, 3, stmts);
            if inner.starts_with('-') {
                format!("-({inner})")
            } else {
                format!("-{inner}")
            }
        }
        P::Bin(op, a, b) => {
            let level = if matches!(op, '+' | '-') { 1 } else { 2 };
            format!(
                "{} {op} {}",
                wrap(a, level, stmts),
                wrap(b, level + 1, stmts)
            )
        }
        P::Method(r, name, args) => {
            let recv = match r.as_ref() {
                // A bare float literal has no type yet; say it.
                P::Lit(v) if v.is_finite() && !v.is_sign_negative() => {
                    format!("{}_f64", f64_lit(*v))
                }
                other => wrap(other, 4, stmts),
            };
            let args: Vec<String> = args.iter().map(|a| print(a, stmts)).collect();
            format!("{recv}.{name}({})", args.join(", "))
        }
        P::Call(name, args) => {
            let args: Vec<String> = args.iter().map(|a| print(a, stmts)).collect();
            format!("{name}({})", args.join(", "))
        }
    }
}

/// Whether every method or helper call in `p` prints within [`CALL_WIDTH`].
fn calls_fit(p: &P, stmts: &[Stmt]) -> bool {
    match p {
        P::Atom(_) | P::Lit(_) | P::Var(_) => true,
        P::Neg(a) => calls_fit(a, stmts),
        P::Bin(_, a, b) => calls_fit(a, stmts) && calls_fit(b, stmts),
        P::Method(r, _, args) => {
            print(p, stmts).len() <= CALL_WIDTH
                && calls_fit(r, stmts)
                && args.iter().all(|a| calls_fit(a, stmts))
        }
        P::Call(_, args) => {
            print(p, stmts).len() <= CALL_WIDTH && args.iter().all(|a| calls_fit(a, stmts))
        }
    }
}

fn children(p: &P) -> Vec<&P> {
    match p {
        P::Atom(_) | P::Lit(_) | P::Var(_) => vec![],
        P::Neg(a) => vec![a],
        P::Bin(_, a, b) => vec![a, b],
        P::Method(r, _, args) => std::iter::once(r.as_ref()).chain(args.iter()).collect(),
        P::Call(_, args) => args.iter().collect(),
    }
}

fn child_mut(p: &mut P, i: usize) -> Option<&mut P> {
    match p {
        P::Atom(_) | P::Lit(_) | P::Var(_) => None,
        P::Neg(a) => (i == 0).then_some(a.as_mut()),
        P::Bin(_, a, b) => match i {
            0 => Some(a.as_mut()),
            1 => Some(b.as_mut()),
            _ => None,
        },
        P::Method(r, _, args) => {
            if i == 0 {
                Some(r.as_mut())
            } else {
                args.get_mut(i - 1)
            }
        }
        P::Call(_, args) => args.get_mut(i),
    }
}

fn compound(p: &P) -> bool {
    !matches!(p, P::Atom(_) | P::Lit(_) | P::Var(_))
}

/// The path to the subexpression to move into a temporary: inside a call that is too wide,
/// its largest compound argument (or receiver); otherwise (the line is too long) the
/// largest compound proper subexpression.
fn hoist_target(p: &P, stmts: &[Stmt], too_long: bool) -> Option<Vec<usize>> {
    // A too-wide call anywhere: hoist inside it.
    fn wide_call(p: &P, stmts: &[Stmt], path: &mut Vec<usize>) -> Option<Vec<usize>> {
        for (i, c) in children(p).into_iter().enumerate() {
            path.push(i);
            if let Some(found) = wide_call(c, stmts, path) {
                return Some(found);
            }
            path.pop();
        }
        let is_call = matches!(p, P::Method(..) | P::Call(..));
        if is_call && print(p, stmts).len() > CALL_WIDTH {
            let best = children(p)
                .into_iter()
                .enumerate()
                .filter(|(_, c)| compound(c))
                .max_by_key(|(_, c)| print(c, stmts).len())?;
            let mut out = path.clone();
            out.push(best.0);
            return Some(out);
        }
        None
    }
    if let Some(found) = wide_call(p, stmts, &mut Vec::new()) {
        return Some(found);
    }
    if !too_long {
        return None;
    }
    // The largest compound proper subexpression.
    fn largest(
        p: &P,
        stmts: &[Stmt],
        path: &mut Vec<usize>,
        best: &mut Option<(usize, Vec<usize>)>,
    ) {
        for (i, c) in children(p).into_iter().enumerate() {
            path.push(i);
            if compound(c) {
                let len = print(c, stmts).len();
                if best.as_ref().is_none_or(|(l, _)| len > *l) {
                    *best = Some((len, path.clone()));
                }
            }
            largest(c, stmts, path, best);
            path.pop();
        }
    }
    // Prefer a direct child (keeps temporaries meaningful), then anything.
    let direct = children(p)
        .into_iter()
        .enumerate()
        .filter(|(_, c)| compound(c))
        .max_by_key(|(_, c)| print(c, stmts).len())
        .map(|(i, _)| vec![i]);
    if direct.is_some() {
        return direct;
    }
    let mut best = None;
    largest(p, stmts, &mut Vec::new(), &mut best);
    best.map(|(_, path)| path)
}

/// Replaces the subexpression at `path` with `with` and returns what was there.
fn take_at(p: &mut P, path: &[usize], with: P) -> P {
    match path.split_first() {
        None => std::mem::replace(p, with),
        Some((i, rest)) => match child_mut(p, *i) {
            Some(c) => take_at(c, rest, with),
            None => with,
        },
    }
}
