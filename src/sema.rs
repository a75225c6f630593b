//! Semantic checks: [`ast::File`] -> [`ir::Spec`], the checked
//! model. Resolves names and roles, orders lets, checks intervals, shapes, the reference
//! order, design options and scenarios, and collects every error it finds in one run
//! (language.md, "Errors the front end must report").

mod constants;
mod controller;
mod design;
mod exact;
mod model;
mod names;
mod scenario;

// For `robc explain`'s suggestion of a code.
#[cfg(feature = "cli")]
pub use names::did_you_mean;

use crate::cas::Rational;
use crate::diag::{Diagnostic, Diagnostics, Span};
use crate::ir;
use crate::numeric::sort::CompactSort;
use crate::syntax::ast::{self, MatrixLit, ModelItem};
use crate::syntax::input_limits::{MAX_DECLS, MAX_STATES};
use num_traits::{One, ToPrimitive, Zero};
use std::collections::BTreeMap;

/// Checks a parsed file and produces the checked model, or every error found.
pub fn check(file: &ast::File) -> Result<ir::Spec, Diagnostics> {
    let mut cx = Checker::default();
    let spec = cx.file(file);
    match spec {
        Some(spec) if !cx.diags.iter().any(Diagnostic::is_error) => Ok(spec),
        _ => {
            cx.diags
                .compact_sort_by_key(|d| d.primary_span().unwrap_or_default());
            Err(cx.diags)
        }
    }
}

/// What a name denotes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Role {
    Const,
    Param,
    State,
    Input,
    Disturbance,
    Let,
    /// `output y = expr`: the output's own name (not usable in expressions).
    Output,
}

impl Role {
    fn noun(self) -> &'static str {
        match self {
            Role::Const => "constant",
            Role::Param => "uncertain parameter",
            Role::State => "state",
            Role::Input => "input",
            Role::Disturbance => "disturbance",
            Role::Let => "let binding",
            Role::Output => "output",
        }
    }
    /// The noun with its indefinite article.
    fn a_noun(self) -> String {
        let n = self.noun();
        let article = if n.starts_with(['a', 'e', 'i', 'o', 'u']) {
            "an"
        } else {
            "a"
        };
        format!("{article} {n}")
    }
}

#[derive(Clone, Copy, Debug)]
struct Sym {
    role: Role,
    index: usize,
    span: Span,
}

/// Where an expression appears: decides which roles it may use.
#[derive(Clone, Copy, Debug)]
enum Ctx {
    /// A constant's value: numbers and constants declared before it (index bound).
    Const(usize),
    /// An interval bound, nominal value or design number: numbers and constants.
    Exact(&'static str),
    /// A matrix entry of the linear form, an operating-point value: + uncertain parameters.
    Coefficient(&'static str),
    /// The output map: + states.
    Output,
    /// `let` and `der`: everything but the output's own name.
    Dynamics,
}

impl Ctx {
    fn allows(self, role: Role) -> bool {
        match self {
            Ctx::Const(_) | Ctx::Exact(_) => role == Role::Const,
            Ctx::Coefficient(_) => matches!(role, Role::Const | Role::Param),
            Ctx::Output => matches!(role, Role::Const | Role::Param | Role::State),
            Ctx::Dynamics => role != Role::Output,
        }
    }
    fn place(self) -> &'static str {
        match self {
            Ctx::Const(_) => "a constant",
            Ctx::Exact(w) | Ctx::Coefficient(w) => w,
            Ctx::Output => "the output map",
            Ctx::Dynamics => "the dynamics",
        }
    }
    fn allowed(self) -> &'static str {
        match self {
            Ctx::Const(_) => "numbers and constants declared earlier",
            Ctx::Exact(_) => "numbers and constants",
            Ctx::Coefficient(_) => "numbers, constants and uncertain parameters",
            Ctx::Output => "numbers, constants, uncertain parameters and states",
            Ctx::Dynamics => "constants, parameters, states, the input, disturbances and lets",
        }
    }
}

#[derive(Default)]
struct Checker {
    diags: Diagnostics,
    syms: BTreeMap<String, Sym>,
    const_values: Vec<Rational>,
    /// The output's name and declaration, once known (even if its expression has errors).
    output: Option<(String, Span)>,
    /// Interval of each declared uncertain parameter (by declaration index), if it checked.
    param_ranges: Vec<Option<ParamRange>>,
}

/// What scenarios need to know about an uncertain parameter.
#[derive(Clone, Debug)]
struct ParamRange {
    name: String,
    min: Rational,
    max: Rational,
    span: Span,
}

fn err(diags: &mut Diagnostics, d: Diagnostic) {
    diags.push(d);
}

impl Checker {
    fn error(&mut self, d: Diagnostic) {
        err(&mut self.diags, d);
    }

    fn file(&mut self, file: &ast::File) -> Option<ir::Spec> {
        let mut models = Vec::new();
        let mut designs = Vec::new();
        let mut scenarios = Vec::new();
        for item in &file.items {
            match item {
                ast::Item::Model(m) => models.push(m),
                ast::Item::Design(d) => designs.push(d),
                ast::Item::Scenario(s) => scenarios.push(s),
            }
        }
        for extra in models.iter().skip(1) {
            self.error(
                Diagnostic::error("E0111", "a file holds exactly one model")
                    .with_primary(extra.name.span, "second model")
                    .with_secondary(models[0].name.span, "first model")
                    .with_help("put each model in its own .rt file"),
            );
        }
        for extra in designs.iter().skip(1) {
            self.error(
                Diagnostic::error("E0111", "a file holds at most one design block")
                    .with_primary(extra.span, "second design block")
                    .with_secondary(designs[0].span, "first design block")
                    .with_help("merge the design options into one block"),
            );
        }
        let Some(model_ast) = models.first() else {
            self.error(
                Diagnostic::error("E0110", "the file has no model")
                    .with_primary(Span::new(0, 0), "expected `model NAME { ... }`")
                    .with_help("start with `model NAME { state x  input u  output x ... }`"),
            );
            return None;
        };
        let model = self.model(model_ast);
        let design = match (designs.first(), &model) {
            (Some(d), _) => self.design(d, model.as_ref()),
            (None, _) => {
                self.error(
                    Diagnostic::error("E0110", "the file has no design block")
                        .with_primary(model_ast.name.span, "this model has no design block")
                        .with_help("add `design { track OUTPUT order 1 }` after the model"),
                );
                None
            }
        };
        if scenarios.len() > MAX_DECLS {
            self.error(too_many("scenarios", scenarios[MAX_DECLS].span, MAX_DECLS));
        }
        let mut seen: BTreeMap<&str, Span> = BTreeMap::new();
        let mut checked = Vec::new();
        for s in &scenarios {
            if let Some(first) = seen.get(s.name.name.as_str()) {
                self.error(duplicate(&s.name, *first, "scenario"));
            } else {
                seen.insert(&s.name.name, s.name.span);
            }
            // Scenarios are checked even when the model or the design block has errors, so
            // that one run reports everything.
            if let Some(sc) = scenario::check(self, s) {
                checked.push(sc);
            }
        }
        Some(ir::Spec {
            model: model?,
            design: design?,
            scenarios: checked,
        })
    }

    // ---- names ------------------------------------------------------------------------------

    /// Declares a name; reports a duplicate (with the first declaration) and returns false.
    fn declare(&mut self, name: &ast::Ident, role: Role, index: usize) -> bool {
        if RESERVED.contains(&name.name.as_str()) {
            self.error(
                Diagnostic::error("E0117", format!("`{}` is a reserved name", name.name))
                    .with_primary(name.span, "cannot be declared")
                    .with_help(format!(
                        "`{}` is the number pi; choose another name",
                        name.name
                    )),
            );
            return false;
        }
        if let Some(first) = self.syms.get(&name.name) {
            let d = duplicate(name, first.span, first.role.noun());
            self.error(d);
            return false;
        }
        self.syms.insert(
            name.name.clone(),
            Sym {
                role,
                index,
                span: name.span,
            },
        );
        true
    }

    fn unknown_name(&self, name: &str, span: Span, what: &str) -> Diagnostic {
        let mut d = Diagnostic::error("E0101", format!("unknown name `{name}`"))
            .with_primary(span, format!("no {what} is called `{name}`"));
        if let Some(s) = names::suggestion(name, self.syms.keys().map(String::as_str)) {
            d = d.with_help(s);
        } else {
            d = d.with_help(
                "declare it with `const`, `uncertain`, `state`, `input`, `disturbance` or `let`",
            );
        }
        d
    }

    fn wrong_role(
        &self,
        name: &str,
        span: Span,
        sym: Sym,
        place: &str,
        allowed: &str,
    ) -> Diagnostic {
        Diagnostic::error(
            "E0103",
            format!("{} `{name}` cannot be used in {place}", sym.role.noun()),
        )
        .with_primary(span, format!("`{name}` is {}", sym.role.a_noun()))
        .with_secondary(sym.span, "declared here")
        .with_help(format!("{place} may use only {allowed}"))
    }

    // ---- expressions ------------------------------------------------------------------------

    /// Resolves names in an expression; reports every error in it and returns None if any.
    fn expr(&mut self, e: &ast::Expr, ctx: Ctx) -> Option<ir::Expr> {
        use ast::ExprKind as A;
        use ir::ExprKind as K;
        let kind = match &e.kind {
            A::Num(v) => K::Num(v.clone()),
            A::Name(n) => self.name_ref(n, e.span, ctx)?,
            A::Neg(a) => K::Neg(Box::new(self.expr(a, ctx)?)),
            A::Deg(a) => K::Deg(Box::new(self.expr(a, ctx)?)),
            A::Binary(op, a, b) => {
                let a = self.expr(a, ctx);
                let b = self.expr(b, ctx);
                let (a, b) = (a?, b?);
                if *op == ir::BinOp::Pow
                    && let Err(d) = exact::check_power(&a, &b, &self.const_values)
                {
                    self.error(d);
                    return None;
                }
                K::Binary(*op, Box::new(a), Box::new(b))
            }
            A::Call(f, args) => {
                let resolved: Vec<Option<ir::Expr>> =
                    args.iter().map(|a| self.expr(a, ctx)).collect();
                let func = self.function(f, args.len(), e.span)?;
                K::Call(func, resolved.into_iter().collect::<Option<Vec<_>>>()?)
            }
        };
        Some(ir::Expr { kind, span: e.span })
    }

    /// A name used in an expression in context `ctx`: what it refers to, if it is declared,
    /// allowed there and (for a constant in a constant's value) defined before.
    fn name_ref(&mut self, n: &str, span: Span, ctx: Ctx) -> Option<ir::ExprKind> {
        use ir::ExprKind as K;
        let Some(sym) = self.syms.get(n).copied() else {
            let d = self.unknown_name(n, span, "declaration");
            self.error(d);
            return None;
        };
        if !ctx.allows(sym.role) {
            let d = self.wrong_role(n, span, sym, ctx.place(), ctx.allowed());
            self.error(d);
            return None;
        }
        if let (Ctx::Const(before), Role::Const) = (ctx, sym.role)
            && sym.index >= before
        {
            self.error(
                Diagnostic::error(
                    "E0109",
                    format!("constant `{n}` is used before it is defined"),
                )
                .with_primary(span, "used here")
                .with_secondary(sym.span, "defined later here")
                .with_help("move this constant below the one it uses"),
            );
            return None;
        }
        Some(match sym.role {
            Role::Const => K::Const(sym.index),
            Role::Param => K::Param(sym.index),
            Role::State => K::State(sym.index),
            Role::Input => K::Input,
            Role::Disturbance => K::Disturbance(sym.index),
            Role::Let => K::Let(sym.index),
            // Ctx::allows rejects Output in every context.
            Role::Output => return None,
        })
    }

    /// The built-in function a call names, if it is one (E0106) and the call (at `span`)
    /// gives it `arity` arguments (E0107).
    fn function(&mut self, f: &ast::Ident, arity: usize, span: Span) -> Option<ir::Func> {
        let Some(func) = ir::Func::ALL.iter().copied().find(|g| g.name() == f.name) else {
            let mut d = Diagnostic::error("E0106", format!("unknown function `{}`", f.name))
                .with_primary(f.span, "not a built-in function");
            d = d.with_help(
                names::suggestion(&f.name, ir::Func::ALL.iter().map(|g| g.name())).unwrap_or_else(
                    || "the functions are sin cos tan exp log sqrt abs atan atan2 tanh".into(),
                ),
            );
            self.error(d);
            return None;
        };
        if arity != func.arity() {
            self.error(
                Diagnostic::error(
                    "E0107",
                    format!(
                        "`{}` takes {} argument{}, not {}",
                        func.name(),
                        func.arity(),
                        if func.arity() == 1 { "" } else { "s" },
                        arity
                    ),
                )
                .with_primary(span, "wrong number of arguments"),
            );
            return None;
        }
        Some(func)
    }

    /// Resolves and evaluates an exact expression.
    fn exact(&mut self, e: &ast::Expr, ctx: Ctx, what: &str) -> Option<(Rational, ir::Expr)> {
        let r = self.expr(e, ctx)?;
        match exact::eval(&r, &self.const_values) {
            Ok(v) => Some((v, r)),
            Err(x) => {
                self.error(x.diagnostic(what));
                None
            }
        }
    }

    // ---- model ------------------------------------------------------------------------------

    /// Sorts lets so that each refers only to earlier ones (declaration order among
    /// independent lets); reports cycles.
    fn order_lets(
        &mut self,
        lets: &[&ModelItem],
        exprs: &[Option<ir::Expr>],
    ) -> Option<Vec<usize>> {
        let deps: Vec<Vec<usize>> = exprs
            .iter()
            .map(|e| {
                let mut d = Vec::new();
                if let Some(e) = e {
                    collect_lets(e, &mut d);
                }
                d.compact_sort();
                d.dedup();
                d
            })
            .collect();
        let n = lets.len();
        let mut placed = vec![false; n];
        let mut order = Vec::with_capacity(n);
        loop {
            let next = (0..n).find(|&i| !placed[i] && deps[i].iter().all(|&j| placed[j]));
            match next {
                Some(i) => {
                    placed[i] = true;
                    order.push(i);
                }
                None => break,
            }
        }
        if order.len() == n {
            return Some(order);
        }
        // Report one cycle: walk unplaced dependencies from the first unplaced let.
        let start = (0..n).find(|&i| !placed[i])?;
        let mut path = vec![start];
        let mut cur = start;
        let cycle = loop {
            // Every unplaced let has an unplaced dependency (else it would be placed).
            let Some(&next) = deps[cur].iter().find(|&&j| !placed[j]) else {
                break vec![cur];
            };
            if let Some(pos) = path.iter().position(|&p| p == next) {
                break path[pos..].to_vec();
            }
            path.push(next);
            cur = next;
        };
        let name = |i: usize| match lets[i] {
            ModelItem::Let { name, .. } => name,
            _ => unreachable!("only lets are ordered"),
        };
        let chain: Vec<&str> = cycle
            .iter()
            .chain(cycle.first())
            .map(|&i| name(i).name.as_str())
            .collect();
        let mut d = Diagnostic::error(
            "E0108",
            format!("`let {}` depends on itself", name(cycle[0]).name),
        )
        .with_primary(item_span(lets[cycle[0]]), "this let is part of a cycle");
        for &i in &cycle[1..] {
            d = d.with_secondary(
                item_span(lets[i]),
                format!("`{}` is in the cycle too", name(i).name),
            );
        }
        d = d
            .with_note(format!("cycle: {}", chain.join(" -> ")))
            .with_help("a let may use other lets only if they do not use it in turn");
        self.error(d);
        None
    }

    /// The operating point: every state's value (E0208 names those missing), the input's
    /// and the disturbances' (0 when not given), each binding checked by
    /// [`Checker::operating_value`].
    fn operating_point(
        &mut self,
        op: &ModelItem,
        states: &[&ModelItem],
        disturbances: &[&ModelItem],
    ) -> Option<ir::OperatingPoint> {
        let ModelItem::OperatingPoint { bindings, span } = op else {
            return None;
        };
        let mut point = PointValues {
            states: vec![None; states.len()],
            input: None,
            disturbances: vec![None; disturbances.len()],
        };
        let mut seen: BTreeMap<&str, Span> = BTreeMap::new();
        let mut ok = true;
        for b in bindings {
            if let Some(first) = seen.get(b.name.name.as_str()) {
                self.error(given_twice(
                    b.span,
                    *first,
                    &format!("`{}` in the operating point", b.name.name),
                ));
                ok = false;
                continue;
            }
            seen.insert(&b.name.name, b.span);
            ok &= self.operating_value(b, &mut point);
        }
        let missing: Vec<usize> = (0..states.len())
            .filter(|&i| point.states[i].is_none() && !seen.contains_key(item_name(states[i])))
            .collect();
        if !missing.is_empty() {
            self.error(missing_states(*span, states, &missing));
            ok = false;
        }
        if !ok {
            return None;
        }
        let zero = |s: Span| ir::Expr {
            kind: ir::ExprKind::Num(Rational::zero()),
            span: s,
        };
        Some(ir::OperatingPoint {
            states: point.states.into_iter().flatten().collect(),
            input: point.input.unwrap_or_else(|| zero(*span)),
            disturbances: point
                .disturbances
                .into_iter()
                .map(|d| d.unwrap_or_else(|| zero(*span)))
                .collect(),
            span: *span,
        })
    }

    /// One `name = value` of the operating point, into the slot of the state, input or
    /// disturbance it names; false (reported) when the value or the name is wrong.
    fn operating_value(&mut self, b: &ast::Binding, point: &mut PointValues) -> bool {
        let value = self.expr(&b.expr, Ctx::Coefficient("an operating-point value"));
        let ok = value.is_some();
        match self.syms.get(&b.name.name).copied() {
            Some(sym) if sym.role == Role::State => point.states[sym.index] = value,
            Some(sym) if sym.role == Role::Input => point.input = value,
            Some(sym) if sym.role == Role::Disturbance => point.disturbances[sym.index] = value,
            Some(sym) => {
                let d = self.wrong_role(
                    &b.name.name,
                    b.name.span,
                    sym,
                    "an operating point",
                    "states, the input and disturbances",
                );
                self.error(d);
                return false;
            }
            None => {
                let d = self.unknown_name(&b.name.name, b.name.span, "state, input or disturbance");
                self.error(d);
                return false;
            }
        }
        ok
    }

    fn linear(
        &mut self,
        matrices: &BTreeMap<&str, &ast::MatrixAssign>,
        states: &[ir::Variable],
        output: Option<&ir::Output>,
        m: &ast::Model,
    ) -> Option<ir::Linear> {
        if matrices.is_empty() {
            return None;
        }
        let n = states.len();
        let ctx = Ctx::Coefficient("a matrix entry");
        let mut ok = true;
        let a = matrices
            .get("A")
            .map(|a| self.matrix_2d(a, n, n, ctx, "n x n, one row and column per state", "E0211"));
        let b = matrices.get("b").map(|b| self.vector(b, n, ctx));
        let c = matrices.get("c").map(|c| self.vector(c, n, ctx));
        for (name, present) in [("A", a.is_some()), ("b", b.is_some())] {
            if !present {
                let other = matrices
                    .values()
                    .next()
                    .map_or(m.name.span, |x| x.name.span);
                self.error(
                    Diagnostic::error("E0210", format!("the linear form has no `{name}`"))
                        .with_primary(other, "the linear form starts here")
                        .with_help(format!(
                            "give `{name} = [...]` as well, or remove the matrices"
                        )),
                );
                ok = false;
            }
        }
        let c = match c {
            Some(c) => c,
            None => match output.map(|o| &o.expr.kind) {
                Some(ir::ExprKind::State(i)) => Some(
                    (0..n)
                        .map(|j| ir::Expr {
                            kind: ir::ExprKind::Num(if j == *i {
                                Rational::one()
                            } else {
                                Rational::zero()
                            }),
                            span: output.map_or_else(Span::default, |o| o.span),
                        })
                        .collect(),
                ),
                Some(_) => {
                    let span = matrices
                        .values()
                        .next()
                        .map_or(m.name.span, |x| x.name.span);
                    self.error(
                        Diagnostic::error("E0210", "the linear form has no `c`")
                            .with_primary(span, "the linear form starts here")
                            .with_help("give `c = [...]`: it can be left out only when the output is a state"),
                    );
                    None
                }
                None => None,
            },
        };
        let (Some(Some(a)), Some(Some(b)), Some(c)) = (a, b, c) else {
            return None;
        };
        if !ok {
            return None;
        }
        let span = matrices
            .values()
            .map(|x| x.span)
            .reduce(Span::to)
            .unwrap_or_default();
        Some(ir::Linear { a, b, c, span })
    }

    fn shape_error(&mut self, code: &'static str, span: Span, what: String, expected: String) {
        self.error(
            Diagnostic::error(code, format!("{what} has the wrong shape"))
                .with_primary(span, format!("expected {expected}"))
                .with_help("the model's states fix the shapes: A is n x n, b and c have n entries, T is (n + r + 1) x (n + r + 1)"),
        );
    }

    fn matrix_2d(
        &mut self,
        a: &ast::MatrixAssign,
        rows: usize,
        cols: usize,
        ctx: Ctx,
        shape: &str,
        code: &'static str,
    ) -> Option<Vec<Vec<ir::Expr>>> {
        let MatrixLit::List(rs, span) = &a.value else {
            return None;
        };
        let what = format!("`{}`", a.name.name);
        if rs.len() > MAX_STATES + 1 {
            self.error(too_many(
                "matrix rows",
                rs[MAX_STATES + 1].span(),
                MAX_STATES + 1,
            ));
            return None;
        }
        if rs.len() != rows {
            self.shape_error(
                code,
                *span,
                what,
                format!("{rows} rows ({shape}), found {}", rs.len()),
            );
            return None;
        }
        let mut out = Vec::new();
        let mut ok = true;
        for r in rs {
            match r {
                MatrixLit::List(es, rspan) => {
                    if es.len() != cols {
                        self.shape_error(
                            code,
                            *rspan,
                            format!("a row of {what}"),
                            format!("{cols} entries, found {}", es.len()),
                        );
                        ok = false;
                        continue;
                    }
                    let mut row = Vec::new();
                    for e in es {
                        match e {
                            MatrixLit::Scalar(e) => match self.expr(e, ctx) {
                                Some(e) => row.push(e),
                                None => ok = false,
                            },
                            MatrixLit::List(_, s) => {
                                self.shape_error(
                                    code,
                                    *s,
                                    format!("an entry of {what}"),
                                    "a number or expression, not a list".into(),
                                );
                                ok = false;
                            }
                        }
                    }
                    out.push(row);
                }
                MatrixLit::Scalar(e) => {
                    self.shape_error(
                        code,
                        e.span,
                        format!("a row of {what}"),
                        format!("a row `[...]` of {cols} entries"),
                    );
                    ok = false;
                }
            }
        }
        ok.then_some(out)
    }

    fn vector(&mut self, v: &ast::MatrixAssign, n: usize, ctx: Ctx) -> Option<Vec<ir::Expr>> {
        let code = "E0211";
        let MatrixLit::List(es, span) = &v.value else {
            return None;
        };
        let what = format!("`{}`", v.name.name);
        if es.len() != n {
            self.shape_error(
                code,
                *span,
                what,
                format!("{n} entries, one per state, found {}", es.len()),
            );
            return None;
        }
        let mut out = Vec::new();
        let mut ok = true;
        for e in es {
            match e {
                MatrixLit::Scalar(e) => match self.expr(e, ctx) {
                    Some(e) => out.push(e),
                    None => ok = false,
                },
                MatrixLit::List(_, s) => {
                    self.shape_error(
                        code,
                        *s,
                        format!("an entry of {what}"),
                        "a number or expression, not a list".into(),
                    );
                    ok = false;
                }
            }
        }
        ok.then_some(out)
    }

    // ---- design -----------------------------------------------------------------------------

    /// The values of `epsilon = [e1, e2, ...]` whose entries are constant expressions
    /// rather than plain numbers: each must be an exact positive rational (E0204, E0205,
    /// E0215 otherwise).
    fn epsilon_exprs(&mut self, m: &ast::MatrixAssign) -> Option<Vec<(Rational, Span)>> {
        let MatrixLit::List(es, span) = &m.value else {
            return None;
        };
        if es.is_empty() {
            self.error(epsilon_list_empty(*span));
            return None;
        }
        let mut vals = Vec::new();
        let mut ok = true;
        for e in es {
            let MatrixLit::Scalar(e) = e else {
                self.error(
                    Diagnostic::error("E0215", "every epsilon must be a positive number")
                        .with_primary(e.span(), "a list, not a number")
                        .with_help(
                            "epsilon is a flat list `[e1, e2, ...]`, one value per staircase step",
                        ),
                );
                ok = false;
                continue;
            };
            let Some(ir_expr) = self.expr(e, Ctx::Exact("an epsilon")) else {
                ok = false;
                continue;
            };
            match exact::eval(&ir_expr, &self.const_values) {
                Ok(v) if v.is_positive() => vals.push((v, e.span)),
                Ok(v) => {
                    self.error(epsilon_not_positive(e.span, format!("its value is {v}")));
                    ok = false;
                }
                Err(x) => {
                    self.error(x.diagnostic("an epsilon"));
                    ok = false;
                }
            }
        }
        ok.then_some(vals)
    }

    /// `track NAME` / `reference NAME`: NAME must be the model's output.
    fn check_tracked(&mut self, name: &ast::Ident, keyword: &str) -> bool {
        let Some((output, output_span)) = self.output.clone() else {
            return true;
        };
        if name.name == output {
            return true;
        }
        let mut d = Diagnostic::error(
            "E0104",
            format!(
                "`{keyword} {}` does not name the model's output `{}`",
                name.name, output
            ),
        )
        .with_primary(name.span, "not the output")
        .with_secondary(output_span, "the output is declared here");
        d = match self.syms.get(&name.name) {
            Some(sym) => d.with_note(format!("`{}` is {}", name.name, sym.role.a_noun())),
            None => d.with_note(format!("`{}` is not declared", name.name)),
        };
        self.error(d.with_help(format!("write `{keyword} {output}`")));
        false
    }
}

/// E0215 for an epsilon that is not a positive number (`label`: what it is).
fn epsilon_not_positive(span: Span, label: String) -> Diagnostic {
    Diagnostic::error("E0215", "every epsilon must be a positive number")
        .with_primary(span, label)
        .with_help("the epsilons scale the staircase steps and must be > 0 (method.md section 5)")
}

/// E0215 for `epsilon = []`.
fn epsilon_list_empty(span: Span) -> Diagnostic {
    Diagnostic::error("E0215", "the epsilon list is empty")
        .with_primary(span, "no values")
        .with_help("give one value per staircase step, or `epsilon = optimise`")
}

fn positive_integer(q: &ast::Qty) -> Option<u64> {
    if q.value.is_integer() && q.value.is_positive() {
        q.value.trunc().to_u64()
    } else {
        None
    }
}

fn remap_lets(e: &mut ir::Expr, new_index: &[usize]) {
    use ir::ExprKind as K;
    match &mut e.kind {
        K::Let(i) => *i = new_index[*i],
        K::Neg(a) | K::Deg(a) => remap_lets(a, new_index),
        K::Binary(_, a, b) => {
            remap_lets(a, new_index);
            remap_lets(b, new_index);
        }
        K::Call(_, args) => args.iter_mut().for_each(|a| remap_lets(a, new_index)),
        _ => {}
    }
}

fn collect_lets(e: &ir::Expr, out: &mut Vec<usize>) {
    use ir::ExprKind as K;
    match &e.kind {
        K::Let(i) => out.push(*i),
        K::Neg(a) | K::Deg(a) => collect_lets(a, out),
        K::Binary(_, a, b) => {
            collect_lets(a, out);
            collect_lets(b, out);
        }
        K::Call(_, args) => args.iter().for_each(|a| collect_lets(a, out)),
        _ => {}
    }
}

fn item_span(item: &ModelItem) -> Span {
    match item {
        ModelItem::Const { span, .. }
        | ModelItem::Uncertain { span, .. }
        | ModelItem::Signal { span, .. }
        | ModelItem::Output { span, .. }
        | ModelItem::Let { span, .. }
        | ModelItem::Der { span, .. }
        | ModelItem::OperatingPoint { span, .. } => *span,
        ModelItem::Matrix(m) => m.span,
    }
}

fn item_ident(item: &ModelItem) -> Option<&ast::Ident> {
    match item {
        ModelItem::Const { name, .. }
        | ModelItem::Uncertain { name, .. }
        | ModelItem::Signal { name, .. }
        | ModelItem::Output { name, .. }
        | ModelItem::Let { name, .. }
        | ModelItem::Der { name, .. } => Some(name),
        ModelItem::Matrix(m) => Some(&m.name),
        ModelItem::OperatingPoint { .. } => None,
    }
}

fn item_name(item: &ModelItem) -> &str {
    item_ident(item).map_or("", |i| i.name.as_str())
}

/// E0110: the model declares no `kind` (state, input or output).
fn missing_declaration(m: &ast::Model, kind: &str, help: &str) -> Diagnostic {
    Diagnostic::error(
        "E0110",
        format!("model `{}` declares no {kind}", m.name.name),
    )
    .with_primary(m.name.span, format!("no `{kind}` in this model"))
    .with_help(help)
}

/// E0111: a second `kind` (input or output) where a model has exactly one.
fn declared_twice(kind: &str, first: &ModelItem, extra: &ModelItem, help: &str) -> Diagnostic {
    Diagnostic::error("E0111", format!("a model has exactly one {kind}"))
        .with_primary(item_name_span(extra), format!("second {kind}"))
        .with_secondary(item_name_span(first), format!("first {kind}"))
        .with_help(help)
}

fn item_name_span(item: &ModelItem) -> Span {
    item_ident(item).map_or_else(|| item_span(item), |i| i.span)
}

/// Names a spec cannot declare: the CAS gives them a meaning of its own.
const RESERVED: &[&str] = &[crate::cas::from_ir::PI];

fn duplicate(name: &ast::Ident, first: Span, first_what: &str) -> Diagnostic {
    Diagnostic::error("E0102", format!("`{}` is declared twice", name.name))
        .with_primary(name.span, "declared again here")
        .with_secondary(first, format!("first declared here ({first_what})"))
        .with_help("every name in a model is unique across constants, parameters, signals and lets")
}

fn given_twice(span: Span, first: Span, what: &str) -> Diagnostic {
    Diagnostic::error("E0111", format!("{what} is given more than once"))
        .with_primary(span, "given again here")
        .with_secondary(first, "first given here")
        .with_help("keep one of them")
}

fn too_many(what: &str, span: Span, limit: usize) -> Diagnostic {
    Diagnostic::error("E0006", format!("too many {what}: the limit is {limit}"))
        .with_primary(span, "over the limit from here on")
        .with_help("robc's exact algebra grows quickly with size; split or simplify the model")
}

fn out_of_range(span: Span, what: &str, expected: &str) -> Diagnostic {
    Diagnostic::error("E0217", format!("{what} is out of range"))
        .with_primary(span, format!("expected {expected}"))
}

/// An exact number as a short decimal for messages.
fn show(v: &Rational) -> String {
    if v.is_integer() {
        v.trunc().to_string()
    } else {
        let f = v.to_f64();
        format!("{f}")
    }
}

fn show_qty(q: &ast::Qty) -> String {
    match q.unit {
        Some((u, _)) => format!("{} {}", show(&q.value), u.text()),
        None => show(&q.value),
    }
}

/// The values an operating point gives, by slot (None: not given, or not valid).
struct PointValues {
    states: Vec<Option<ir::Expr>>,
    input: Option<ir::Expr>,
    disturbances: Vec<Option<ir::Expr>>,
}

/// E0208: the operating point (at `span`) gives no value for the states `missing`.
fn missing_states(span: Span, states: &[&ModelItem], missing: &[usize]) -> Diagnostic {
    let list: Vec<String> = missing
        .iter()
        .map(|&i| format!("`{}`", item_name(states[i])))
        .collect();
    let mut d = Diagnostic::error(
        "E0208",
        format!("the operating point gives no value for {}", list.join(", ")),
    )
    .with_primary(span, "incomplete operating point");
    for &i in missing {
        d = d.with_secondary(item_name_span(states[i]), "state declared here");
    }
    d.with_help(format!(
        "add {} to the operating point",
        missing
            .iter()
            .map(|&i| format!("`{} = 0`", item_name(states[i])))
            .collect::<Vec<_>>()
            .join(", ")
    ))
}
