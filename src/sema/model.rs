//! The model's passes of the front end: `model NAME { ... }` -> [`ir::Model`]. Each pass
//! is one method of the [`Checker`], run in this order by [`Checker::model`] (the order
//! fixes the order of the diagnostics): declare every name, check the declarations'
//! counts, the constants, the uncertain parameters, the states, input and disturbances,
//! the output, the lets, the `der` equations, the nonlinear form, the linear form, and
//! assemble the model with the lets in dependency order.

use super::{
    Checker, Ctx, ParamRange, Role, declared_twice, given_twice, item_name_span, item_span,
    missing_declaration, names, remap_lets, show, too_many,
};
use crate::cas::Rational;
use crate::diag::{Diagnostic, Span};
use crate::ir;
use crate::syntax::ast::{self, ModelItem, SignalKind};
use crate::syntax::input_limits::{MAX_DECLS, MAX_PARAMS, MAX_STATES};
use num_traits::Zero;
use std::collections::BTreeMap;

/// The model's items by kind, in source order, once their names are declared.
#[derive(Default)]
pub(super) struct Declared<'m> {
    consts: Vec<&'m ModelItem>,
    params: Vec<&'m ModelItem>,
    states: Vec<&'m ModelItem>,
    inputs: Vec<&'m ModelItem>,
    disturbances: Vec<&'m ModelItem>,
    outputs: Vec<&'m ModelItem>,
    lets: Vec<&'m ModelItem>,
    ders: Vec<&'m ModelItem>,
    ops: Vec<&'m ModelItem>,
    matrices: BTreeMap<&'m str, &'m ast::MatrixAssign>,
}

/// The `der` equations by state (with the equation's span), and whether all checked.
type DerEquations = (Vec<Option<(ir::Expr, Span)>>, bool);

impl Checker {
    /// The checked model, or None when any pass reported an error that leaves it
    /// incomplete (every error found is in `self.diags`).
    pub(super) fn model(&mut self, m: &ast::Model) -> Option<ir::Model> {
        let d = self.declare_items(m);
        self.declaration_counts(&d);
        let consts = self.constants(&d);
        let params = self.parameters(&d);
        let (states, input, disturbances) = self.variables(m, &d);
        let output = self.output(m, &d);
        let (let_exprs, order) = self.let_exprs(&d);
        let (der, der_ok) = self.der_equations(&d, &states);
        let mut nonlinear = self.nonlinear(&d, &states, der, der_ok);
        let linear = self.linear_form(m, &d, &states, output.as_ref());
        // Remap let indices to dependency order everywhere they occur.
        let order = order?;
        let mut new_index = vec![0; d.lets.len()];
        for (new, &old) in order.iter().enumerate() {
            new_index[old] = new;
        }
        let mut lets = Vec::new();
        for &old in &order {
            let ModelItem::Let { name, span, .. } = d.lets[old] else {
                continue;
            };
            let mut e = let_exprs[old].clone()?;
            remap_lets(&mut e, &new_index);
            lets.push(ir::Let {
                name: name.name.clone(),
                expr: e,
                span: *span,
            });
        }
        if let Some(nl) = &mut nonlinear {
            for e in &mut nl.der {
                remap_lets(e, &new_index);
            }
        }
        let mut output = output?;
        remap_lets(&mut output.expr, &new_index);
        if params.len() != d.params.len() || consts.len() != d.consts.len() {
            return None;
        }
        if nonlinear.is_none() && linear.is_none() {
            return None;
        }
        let mut model = ir::Model {
            name: m.name.name.clone(),
            title: m.title.as_ref().map(|t| t.value.clone()),
            span: m.span,
            consts,
            params,
            states,
            input: input?,
            disturbances,
            output,
            lets,
            nonlinear,
            linear,
        };
        // The numeric stages compute in f64 as written; where that overflows in the
        // constants alone, they compute from the exactly combined constant instead.
        super::constants::combine_constant_factors(&mut model);
        Some(model)
    }

    /// Declares every name first, so that lets, `der` equations and the output may refer
    /// forwards; sorts the items by kind. An unknown matrix is E0112, one given twice E0111.
    fn declare_items<'m>(&mut self, m: &'m ast::Model) -> Declared<'m> {
        let mut d = Declared::default();
        for item in &m.items {
            match item {
                ModelItem::Const { name, .. } => {
                    if self.declare(name, Role::Const, d.consts.len()) {
                        d.consts.push(item);
                    }
                }
                ModelItem::Uncertain { name, .. } => {
                    if self.declare(name, Role::Param, d.params.len()) {
                        d.params.push(item);
                    }
                }
                ModelItem::Signal { kind, name, .. } => {
                    let (role, list) = match kind {
                        SignalKind::State => (Role::State, &mut d.states),
                        SignalKind::Input => (Role::Input, &mut d.inputs),
                        SignalKind::Disturbance => (Role::Disturbance, &mut d.disturbances),
                    };
                    let index = list.len();
                    if self.declare(name, role, index) {
                        list.push(item);
                    }
                }
                ModelItem::Output { name, expr, .. } => {
                    if expr.is_some() {
                        if self.declare(name, Role::Output, 0) {
                            d.outputs.push(item);
                        }
                    } else {
                        d.outputs.push(item);
                    }
                }
                ModelItem::Let { name, .. } => {
                    if self.declare(name, Role::Let, d.lets.len()) {
                        d.lets.push(item);
                    }
                }
                ModelItem::Der { .. } => d.ders.push(item),
                ModelItem::OperatingPoint { .. } => d.ops.push(item),
                ModelItem::Matrix(a) => {
                    let known = ["A", "b", "c"];
                    if !known.contains(&a.name.name.as_str()) {
                        let help = names::suggestion(&a.name.name, known)
                            .unwrap_or_else(|| "a model assigns only `A`, `b` and `c`".into());
                        self.error(
                            Diagnostic::error("E0112", format!("unknown matrix `{}`", a.name.name))
                                .with_primary(a.name.span, "not a model matrix")
                                .with_help(help),
                        );
                    } else if let Some(first) = d.matrices.get(a.name.name.as_str()) {
                        self.error(given_twice(
                            a.name.span,
                            first.name.span,
                            &format!("`{}`", a.name.name),
                        ));
                    } else {
                        d.matrices.insert(&a.name.name, a);
                    }
                }
            }
        }
        d
    }

    /// The limits on the number of declarations (E0004 beyond them).
    fn declaration_counts(&mut self, d: &Declared<'_>) {
        if d.states.len() > MAX_STATES {
            self.error(too_many(
                "states",
                item_span(d.states[MAX_STATES]),
                MAX_STATES,
            ));
        }
        if d.params.len() > MAX_PARAMS {
            self.error(too_many(
                "uncertain parameters",
                item_span(d.params[MAX_PARAMS]),
                MAX_PARAMS,
            ));
        }
        for (what, list) in [
            ("constants", &d.consts),
            ("lets", &d.lets),
            ("disturbances", &d.disturbances),
        ] {
            if list.len() > MAX_DECLS {
                self.error(too_many(what, item_span(list[MAX_DECLS]), MAX_DECLS));
            }
        }
    }

    /// The constants, in order: each may use the earlier ones (their exact values are kept
    /// for the later constant expressions).
    fn constants(&mut self, d: &Declared<'_>) -> Vec<ir::Const> {
        let mut ir_consts = Vec::new();
        for (i, item) in d.consts.iter().enumerate() {
            let ModelItem::Const {
                name,
                expr,
                doc,
                span,
            } = item
            else {
                continue;
            };
            let what = format!("constant `{}`", name.name);
            let (value, expr) = match self.exact(expr, Ctx::Const(i), &what) {
                Some(x) => x,
                // Keep indices aligned; the error is already reported.
                None => (
                    Rational::zero(),
                    ir::Expr {
                        kind: ir::ExprKind::Num(Rational::zero()),
                        span: expr.span,
                    },
                ),
            };
            self.const_values.push(value.clone());
            ir_consts.push(ir::Const {
                name: name.name.clone(),
                value,
                expr,
                unit: doc.unit.as_ref().map(|s| s.value.clone()),
                description: doc.description.as_ref().map(|s| s.value.clone()),
                span: *span,
            });
        }
        ir_consts
    }

    /// The uncertain parameters: intervals and nominal values, one [`Checker::parameter`]
    /// each; records each checked interval for the scenarios (`param_ranges`).
    fn parameters(&mut self, d: &Declared<'_>) -> Vec<ir::Param> {
        let mut params = Vec::new();
        self.param_ranges = vec![None; d.params.len()];
        for (declared, item) in d.params.iter().enumerate() {
            let Some(param) = self.parameter(item) else {
                continue;
            };
            self.param_ranges[declared] = Some(ParamRange {
                name: param.name.clone(),
                min: param.min.clone(),
                max: param.max.clone(),
                span: param.span,
            });
            params.push(param);
        }
        params
    }

    /// One `uncertain NAME in [min, max] nominal v`: exact bounds, a non-empty interval
    /// with width (E0201, E0202), a nominal value inside it (E0203; the midpoint when
    /// omitted).
    fn parameter(&mut self, item: &ModelItem) -> Option<ir::Param> {
        let ModelItem::Uncertain {
            name,
            min,
            max,
            interval_span,
            nominal,
            doc,
            span,
        } = item
        else {
            return None;
        };
        let ctx = Ctx::Exact("an interval bound");
        let lo = self.exact(min, ctx, "an interval bound");
        let hi = self.exact(max, ctx, "an interval bound");
        let nom = nominal.as_ref().map(|n| {
            (
                n.span,
                self.exact(n, Ctx::Exact("a nominal value"), "a nominal value"),
            )
        });
        let (Some((lo, _)), Some((hi, _))) = (lo, hi) else {
            return None;
        };
        if !self.interval_has_width(name, *interval_span, &lo, &hi) {
            return None;
        }
        let nominal = match nom {
            None => (&lo + &hi) / Rational::from_integer(2.into()),
            Some((_, None)) => return None,
            Some((nspan, Some((v, _)))) => {
                if v < lo || v > hi {
                    self.error(
                        Diagnostic::error(
                            "E0203",
                            format!("the nominal value of `{}` is outside its interval", name.name),
                        )
                        .with_primary(nspan, format!("{} is not in [{}, {}]", show(&v), show(&lo), show(&hi)))
                        .with_secondary(*interval_span, "the interval")
                        .with_help("choose a nominal value inside the interval, or omit it for the midpoint"),
                    );
                    return None;
                }
                v
            }
        };
        Some(ir::Param {
            name: name.name.clone(),
            min: lo,
            max: hi,
            nominal,
            unit: doc.unit.as_ref().map(|s| s.value.clone()),
            description: doc.description.as_ref().map(|s| s.value.clone()),
            span: *span,
        })
    }

    /// Whether `[lo, hi]` is an interval with width: E0201 when it is empty, E0202 when
    /// both bounds are equal (then the parameter is a constant).
    fn interval_has_width(
        &mut self,
        name: &ast::Ident,
        interval_span: Span,
        lo: &Rational,
        hi: &Rational,
    ) -> bool {
        if lo > hi {
            self.error(
                Diagnostic::error("E0201", format!("the interval of `{}` is empty", name.name))
                    .with_primary(interval_span, format!("{} > {}", show(lo), show(hi)))
                    .with_help(format!(
                        "write the smaller bound first: [{}, {}]",
                        show(hi),
                        show(lo)
                    )),
            );
            return false;
        }
        if lo == hi {
            self.error(
                Diagnostic::error(
                    "E0202",
                    format!("the interval of `{}` has no width", name.name),
                )
                .with_primary(interval_span, "both bounds are equal")
                .with_help(format!(
                    "a parameter with one value is a constant: `const {} = {}`",
                    name.name,
                    show(lo)
                )),
            );
            return false;
        }
        true
    }

    /// The states, the one input and the disturbances (E0205 when states or the input are
    /// missing, E0208 for a second input).
    fn variables(
        &mut self,
        m: &ast::Model,
        d: &Declared<'_>,
    ) -> (Vec<ir::Variable>, Option<ir::Variable>, Vec<ir::Variable>) {
        let signal = |item: &ModelItem| match item {
            ModelItem::Signal {
                name, doc, span, ..
            } => ir::Variable {
                name: name.name.clone(),
                unit: doc.unit.as_ref().map(|s| s.value.clone()),
                description: doc.description.as_ref().map(|s| s.value.clone()),
                span: *span,
            },
            _ => unreachable!("only signal items are collected as signals"),
        };
        let states: Vec<ir::Variable> = d.states.iter().map(|s| signal(s)).collect();
        let disturbances: Vec<ir::Variable> = d.disturbances.iter().map(|s| signal(s)).collect();
        if states.is_empty() {
            self.error(missing_declaration(
                m,
                "state",
                "declare the states in order: `state x1  state x2`",
            ));
        }
        for extra in d.inputs.iter().skip(1) {
            self.error(declared_twice(
                "input",
                d.inputs[0],
                extra,
                "robc designs single-input controllers; model other inputs as disturbances",
            ));
        }
        let input = d.inputs.first().map(|s| signal(s));
        if input.is_none() {
            self.error(missing_declaration(
                m,
                "input",
                "declare the control input: `input u`",
            ));
        }
        (states, input, disturbances)
    }

    /// The tracked output: a state (`output x`) or an expression (`output y = expr`); one
    /// only. Remembers it for the design's `track` and the scenarios' `reference`.
    fn output(&mut self, m: &ast::Model, d: &Declared<'_>) -> Option<ir::Output> {
        for extra in d.outputs.iter().skip(1) {
            self.error(declared_twice(
                "output",
                d.outputs[0],
                extra,
                "robc tracks one output",
            ));
        }
        let output = match d.outputs.first() {
            None => {
                self.error(missing_declaration(
                    m,
                    "output",
                    "name the tracked output: `output x1` (a state) or `output y = expr`",
                ));
                None
            }
            Some(ModelItem::Output {
                name,
                expr: Some(e),
                span,
                ..
            }) => self.expr(e, Ctx::Output).map(|expr| ir::Output {
                name: name.name.clone(),
                expr,
                span: *span,
            }),
            Some(ModelItem::Output { name, span, .. }) => {
                match self.syms.get(&name.name).copied() {
                    Some(sym) if sym.role == Role::State => Some(ir::Output {
                        name: name.name.clone(),
                        expr: ir::Expr {
                            kind: ir::ExprKind::State(sym.index),
                            span: name.span,
                        },
                        span: *span,
                    }),
                    Some(sym) => {
                        let d = self
                            .wrong_role(&name.name, name.span, sym, "`output NAME`", "a state")
                            .with_note("for an output that is not a state write `output y = expr`");
                        self.error(d);
                        None
                    }
                    None => {
                        let d = self.unknown_name(&name.name, name.span, "state");
                        self.error(d);
                        None
                    }
                }
            }
            Some(_) => None,
        };

        // Remember the output for `track` and `reference` checks, unless its name is itself
        // wrong (then those checks would only repeat the error).
        if let Some(ModelItem::Output {
            name, span, expr, ..
        }) = d.outputs.first()
            && (output.is_some() || expr.is_some())
        {
            self.output = Some((name.name.clone(), *span));
        }
        output
    }

    /// The lets' expressions (any order in the source) and their dependency order (None
    /// after a cycle, which is reported).
    fn let_exprs(&mut self, d: &Declared<'_>) -> (Vec<Option<ir::Expr>>, Option<Vec<usize>>) {
        let mut let_exprs: Vec<Option<ir::Expr>> = Vec::new();
        for item in &d.lets {
            let ModelItem::Let { expr, .. } = item else {
                continue;
            };
            let r = self.expr(expr, Ctx::Dynamics);
            let_exprs.push(r);
        }
        let order = self.order_lets(&d.lets, &let_exprs);
        (let_exprs, order)
    }

    /// The `der` equations, one per state (E0207 for a second one).
    fn der_equations(&mut self, d: &Declared<'_>, states: &[ir::Variable]) -> DerEquations {
        let mut der: Vec<Option<(ir::Expr, Span)>> = vec![None; states.len()];
        let mut der_ok = true;
        for item in &d.ders {
            let ModelItem::Der { name, expr, span } = item else {
                continue;
            };
            let rhs = self.expr(expr, Ctx::Dynamics);
            match self.syms.get(&name.name).copied() {
                Some(sym) if sym.role == Role::State => {
                    if let Some((_, first)) = &der[sym.index] {
                        self.error(
                            Diagnostic::error(
                                "E0207",
                                format!("`der {}` is given twice", name.name),
                            )
                            .with_primary(*span, "second equation")
                            .with_secondary(*first, "first equation")
                            .with_help("each state has exactly one `der` equation"),
                        );
                        der_ok = false;
                    } else if let Some(rhs) = rhs {
                        der[sym.index] = Some((rhs, *span));
                    } else {
                        der_ok = false;
                        // Mark as given so that it is not also reported missing.
                        der[sym.index] = Some((
                            ir::Expr {
                                kind: ir::ExprKind::Num(Rational::zero()),
                                span: *span,
                            },
                            *span,
                        ));
                    }
                }
                Some(sym) => {
                    let d = self.wrong_role(&name.name, name.span, sym, "`der NAME`", "a state");
                    self.error(d);
                    der_ok = false;
                }
                None => {
                    let d = self.unknown_name(&name.name, name.span, "state");
                    self.error(d);
                    der_ok = false;
                }
            }
        }
        (der, der_ok)
    }

    /// The nonlinear form: a `der` equation for every state (E0206) and one operating
    /// point (E0209 without one, E0111 for a second).
    fn nonlinear(
        &mut self,
        d: &Declared<'_>,
        states: &[ir::Variable],
        der: Vec<Option<(ir::Expr, Span)>>,
        mut der_ok: bool,
    ) -> Option<ir::Nonlinear> {
        for extra in d.ops.iter().skip(1) {
            self.error(given_twice(
                item_span(extra),
                item_span(d.ops[0]),
                "the operating point",
            ));
        }
        let mut nonlinear = None;
        if !d.ders.is_empty() {
            for (i, eq) in der.iter().enumerate() {
                if eq.is_none() {
                    self.error(
                        Diagnostic::error(
                            "E0206",
                            format!("state `{}` has no `der` equation", states[i].name),
                        )
                        .with_primary(item_name_span(d.states[i]), "declared here")
                        .with_help(format!("add `der {} = ...`", states[i].name)),
                    );
                    der_ok = false;
                }
            }
            let op = match d.ops.first() {
                Some(op) => self.operating_point(op, &d.states, &d.disturbances),
                None => {
                    self.error(
                        Diagnostic::error("E0209", "the nonlinear model has no operating point")
                            .with_primary(
                                item_span(d.ders[0]),
                                "`der` equations need an operating point",
                            )
                            .with_help("add `operating point { x1 = 0, ..., u = 0 }`"),
                    );
                    None
                }
            };
            if let (true, Some(op)) = (der_ok, op) {
                let (exprs, spans) = der.into_iter().flatten().unzip();
                nonlinear = Some(ir::Nonlinear {
                    der: exprs,
                    der_spans: spans,
                    operating_point: op,
                });
            }
        } else if let Some(op) = d.ops.first() {
            self.error(
                Diagnostic::error("E0209", "an operating point without `der` equations")
                    .with_primary(item_span(op), "nothing to linearise here")
                    .with_help(
                        "add `der` equations for every state, or remove the operating point",
                    ),
            );
        }
        nonlinear
    }

    /// The linear form from `A`, `b` (and `c`); E0212 when the model has no dynamics at all.
    fn linear_form(
        &mut self,
        m: &ast::Model,
        d: &Declared<'_>,
        states: &[ir::Variable],
        output: Option<&ir::Output>,
    ) -> Option<ir::Linear> {
        let linear = self.linear(&d.matrices, states, output, m);
        if d.ders.is_empty() && d.matrices.is_empty() {
            self.error(
                Diagnostic::error("E0212", format!("model `{}` has no dynamics", m.name.name))
                    .with_primary(m.name.span, "neither `der` equations nor `A`, `b`")
                    .with_help("give `der x = ...` for every state with an operating point, or matrices `A`, `b` (and `c`)"),
            );
        }
        linear
    }
}
