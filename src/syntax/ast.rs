//! The owned syntax tree: what `syntax::parse` produces from source text and `sema`
//! consumes. Every node carries its byte span; no pest types appear here.

use crate::diag::Span;
pub use crate::ir::BinOp;
use num_rational::BigRational;

/// A name as written, with its span.
#[derive(Clone, Debug, PartialEq)]
pub struct Ident {
    pub name: String,
    pub span: Span,
}

/// A string literal (descriptions, titles) or a bracketed unit (`[m/s]`), without delimiters.
#[derive(Clone, Debug, PartialEq)]
pub struct Str {
    pub value: String,
    pub span: Span,
}

/// A whole `.rt` file: models, design blocks and scenarios in source order.
#[derive(Clone, Debug, PartialEq)]
pub struct File {
    pub items: Vec<Item>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Item {
    Model(Model),
    Design(Design),
    Scenario(Scenario),
}

/// `model NAME ["title"] { ... }`.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    pub name: Ident,
    pub title: Option<Str>,
    pub items: Vec<ModelItem>,
    pub span: Span,
}

/// Unit and description that may follow a declaration: `state alpha [rad] "angle"`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Doc {
    pub unit: Option<Str>,
    pub description: Option<Str>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ModelItem {
    /// `const NAME = expr [unit] ["description"]`
    Const {
        name: Ident,
        expr: Expr,
        doc: Doc,
        span: Span,
    },
    /// `uncertain NAME in [min, max] [nominal v] [unit] ["description"]`
    Uncertain {
        name: Ident,
        min: Expr,
        max: Expr,
        interval_span: Span,
        nominal: Option<Expr>,
        doc: Doc,
        span: Span,
    },
    /// `state NAME`, `input NAME`, `disturbance NAME` (with optional unit and description).
    Signal {
        kind: SignalKind,
        name: Ident,
        doc: Doc,
        span: Span,
    },
    /// `output NAME` or `output NAME = expr`.
    Output {
        name: Ident,
        expr: Option<Expr>,
        doc: Doc,
        span: Span,
    },
    /// `let NAME = expr`
    Let { name: Ident, expr: Expr, span: Span },
    /// `der STATE = expr`
    Der { name: Ident, expr: Expr, span: Span },
    /// `operating point { NAME = expr, ... }`
    OperatingPoint { bindings: Vec<Binding>, span: Span },
    /// `A = [[...]]`, `b = [...]`, `c = [...]`.
    Matrix(MatrixAssign),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SignalKind {
    State,
    Input,
    Disturbance,
}

/// `NAME = expr` inside an operating point.
#[derive(Clone, Debug, PartialEq)]
pub struct Binding {
    pub name: Ident,
    pub expr: Expr,
    pub span: Span,
}

/// `NAME = [ ... ]`.
#[derive(Clone, Debug, PartialEq)]
pub struct MatrixAssign {
    pub name: Ident,
    pub value: MatrixLit,
    pub span: Span,
}

/// A bracketed literal: a list of scalars (vector) or of lists (matrix rows).
#[derive(Clone, Debug, PartialEq)]
pub enum MatrixLit {
    Scalar(Expr),
    List(Vec<MatrixLit>, Span),
}

impl MatrixLit {
    pub fn span(&self) -> Span {
        match self {
            MatrixLit::Scalar(e) => e.span,
            MatrixLit::List(_, s) => *s,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    pub kind: ExprKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    /// A decimal literal, exact.
    Num(BigRational),
    Name(String),
    Neg(Box<Expr>),
    /// `x deg`
    Deg(Box<Expr>),
    Binary(BinOp, Box<Expr>, Box<Expr>),
    Call(Ident, Vec<Expr>),
}

/// `design { ... }`.
#[derive(Clone, Debug, PartialEq)]
pub struct Design {
    pub items: Vec<DesignItem>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum DesignItem {
    /// `track NAME order R`
    Track { name: Ident, order: Qty, span: Span },
    /// `T = [[...]]` (any other name is reported by sema).
    Matrix(MatrixAssign),
    /// `epsilon = [..] | fraction F | optimise`
    Epsilon { choice: EpsAst, span: Span },
    /// `core degree D`
    CoreDegree { value: Qty, span: Span },
    /// `gain bound G`
    GainBound { value: Qty, span: Span },
    /// `controller { ... }`: how the generated controller runs (issue 13).
    Controller {
        items: Vec<ControllerItem>,
        span: Span,
    },
}

/// A statement of a `controller { ... }` block. (A block holds a handful of them, so the
/// size of the `limit` variant costs nothing worth a box.)
#[derive(Clone, Debug, PartialEq)]
#[allow(clippy::large_enum_variant)]
pub enum ControllerItem {
    /// `rate F` (Hz, kHz)
    Rate { value: Qty, span: Span },
    /// `period H` (s, ms, us)
    Period { value: Qty, span: Span },
    /// `delay D sample`; `sample` is whether the word was written.
    Delay {
        value: Qty,
        sample: bool,
        span: Span,
    },
    /// `limit INPUT [in [lo, hi]] [rate R]`: the command's range and slew rate.
    Limit {
        input: Ident,
        range: Option<(Qty, Qty)>,
        rate: Option<Qty>,
        span: Span,
    },
    /// `antiwindup MODE`
    AntiWindup { mode: Ident, span: Span },
}

#[derive(Clone, Debug, PartialEq)]
pub enum EpsAst {
    List(Vec<Qty>),
    Fraction(Qty),
    Optimise,
}

/// A signed number with an optional unit (`10 s`, `-25 deg`, `60 deg/s`).
#[derive(Clone, Debug, PartialEq)]
pub struct Qty {
    pub value: BigRational,
    pub unit: Option<(Unit, Span)>,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unit {
    Second,
    Millisecond,
    Hertz,
    Degree,
    Radian,
    DegreePerSecond,
    RadianPerSecond,
    Microsecond,
    Kilohertz,
}

impl Unit {
    pub fn text(self) -> &'static str {
        match self {
            Unit::Second => "s",
            Unit::Millisecond => "ms",
            Unit::Hertz => "Hz",
            Unit::Degree => "deg",
            Unit::Radian => "rad",
            Unit::DegreePerSecond => "deg/s",
            Unit::RadianPerSecond => "rad/s",
            Unit::Microsecond => "us",
            Unit::Kilohertz => "kHz",
        }
    }
}

/// `scenario NAME ["title"] { ... }`.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    pub name: Ident,
    pub title: Option<Str>,
    pub items: Vec<ScenarioItem>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ScenarioItem {
    Duration {
        value: Qty,
        span: Span,
    },
    Step {
        value: Qty,
        span: Span,
    },
    Reference {
        name: Ident,
        signal: SignalCall,
        span: Span,
    },
    Disturbance {
        name: Ident,
        signal: SignalCall,
        span: Span,
    },
    /// `fault INPUT efficiency E during [a, b]`
    Fault {
        input: Ident,
        efficiency: Qty,
        start: Qty,
        end: Qty,
        span: Span,
    },
    /// `limit STATE [in [lo, hi]] [rate R]`
    Limit {
        state: Ident,
        range: Option<(Qty, Qty)>,
        rate: Option<Qty>,
        span: Span,
    },
    /// `run P at v, v, ...`
    RunValues {
        param: Ident,
        values: Vec<RunValueAst>,
        span: Span,
    },
    /// `run grid N`
    RunGrid {
        count: Qty,
        span: Span,
    },
    Integrator {
        name: Ident,
        span: Span,
    },
}

#[derive(Clone, Debug, PartialEq)]
pub enum RunValueAst {
    Qty(Qty),
    /// `min`, `nominal`, `max` (checked by sema).
    Name(Ident),
}

/// `name(arg, name = arg, ...)` in a scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct SignalCall {
    pub name: Ident,
    pub args: Vec<Arg>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Arg {
    pub name: Option<Ident>,
    pub value: ArgValue,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ArgValue {
    Qty(Qty),
    /// `(t, v)` in `table(...)`.
    Point(Qty, Qty, Span),
}

/// A read-only walk over the leaves of a file that the formatter and the editor analysis
/// need: every expression node (outermost first), every quantity and every string or unit.
/// The default methods do nothing, so a visitor implements only what it needs.
pub trait Visit {
    fn expr(&mut self, _e: &Expr) {}
    fn qty(&mut self, _q: &Qty) {}
    fn text(&mut self, _s: &Str) {}
}

impl File {
    /// Visits every expression, quantity and string of the file in source order.
    pub fn visit(&self, v: &mut impl Visit) {
        for item in &self.items {
            match item {
                Item::Model(m) => {
                    visit_opt_text(v, &m.title);
                    for it in &m.items {
                        visit_model_item(v, it);
                    }
                }
                Item::Design(d) => {
                    for it in &d.items {
                        match it {
                            DesignItem::Track { order, .. } => v.qty(order),
                            DesignItem::Matrix(m) => visit_matrix(v, &m.value),
                            DesignItem::Epsilon { choice, .. } => match choice {
                                EpsAst::List(qs) => qs.iter().for_each(|q| v.qty(q)),
                                EpsAst::Fraction(q) => v.qty(q),
                                EpsAst::Optimise => {}
                            },
                            DesignItem::CoreDegree { value, .. }
                            | DesignItem::GainBound { value, .. } => v.qty(value),
                            DesignItem::Controller { items, .. } => {
                                for c in items {
                                    match c {
                                        ControllerItem::Rate { value, .. }
                                        | ControllerItem::Period { value, .. }
                                        | ControllerItem::Delay { value, .. } => v.qty(value),
                                        ControllerItem::Limit { range, rate, .. } => {
                                            if let Some((lo, hi)) = range {
                                                v.qty(lo);
                                                v.qty(hi);
                                            }
                                            if let Some(r) = rate {
                                                v.qty(r);
                                            }
                                        }
                                        ControllerItem::AntiWindup { .. } => {}
                                    }
                                }
                            }
                        }
                    }
                }
                Item::Scenario(s) => {
                    visit_opt_text(v, &s.title);
                    for it in &s.items {
                        visit_scenario_item(v, it);
                    }
                }
            }
        }
    }
}

fn visit_opt_text(v: &mut impl Visit, s: &Option<Str>) {
    if let Some(s) = s {
        v.text(s);
    }
}

fn visit_doc(v: &mut impl Visit, d: &Doc) {
    visit_opt_text(v, &d.unit);
    visit_opt_text(v, &d.description);
}

/// Visits an expression and its parts (outermost first, left to right).
pub fn visit_expr(v: &mut impl Visit, e: &Expr) {
    // An explicit stack: expressions nest at most 64 deep, but a visitor should not rely on it.
    let mut stack = vec![e];
    while let Some(e) = stack.pop() {
        v.expr(e);
        match &e.kind {
            ExprKind::Num(_) | ExprKind::Name(_) => {}
            ExprKind::Neg(a) | ExprKind::Deg(a) => stack.push(a),
            ExprKind::Binary(_, a, b) => stack.extend([&**b, &**a]),
            ExprKind::Call(_, args) => stack.extend(args.iter().rev()),
        }
    }
}

fn visit_matrix(v: &mut impl Visit, m: &MatrixLit) {
    match m {
        MatrixLit::Scalar(e) => visit_expr(v, e),
        MatrixLit::List(elems, _) => elems.iter().for_each(|e| visit_matrix(v, e)),
    }
}

fn visit_model_item(v: &mut impl Visit, it: &ModelItem) {
    match it {
        ModelItem::Const { expr, doc, .. } => {
            visit_expr(v, expr);
            visit_doc(v, doc);
        }
        ModelItem::Uncertain {
            min,
            max,
            nominal,
            doc,
            ..
        } => {
            visit_expr(v, min);
            visit_expr(v, max);
            if let Some(n) = nominal {
                visit_expr(v, n);
            }
            visit_doc(v, doc);
        }
        ModelItem::Signal { doc, .. } => visit_doc(v, doc),
        ModelItem::Output { expr, doc, .. } => {
            if let Some(e) = expr {
                visit_expr(v, e);
            }
            visit_doc(v, doc);
        }
        ModelItem::Let { expr, .. } | ModelItem::Der { expr, .. } => visit_expr(v, expr),
        ModelItem::OperatingPoint { bindings, .. } => {
            bindings.iter().for_each(|b| visit_expr(v, &b.expr))
        }
        ModelItem::Matrix(m) => visit_matrix(v, &m.value),
    }
}

fn visit_signal(v: &mut impl Visit, s: &SignalCall) {
    for a in &s.args {
        match &a.value {
            ArgValue::Qty(q) => v.qty(q),
            ArgValue::Point(t, y, _) => {
                v.qty(t);
                v.qty(y);
            }
        }
    }
}

fn visit_scenario_item(v: &mut impl Visit, it: &ScenarioItem) {
    match it {
        ScenarioItem::Duration { value, .. } | ScenarioItem::Step { value, .. } => v.qty(value),
        ScenarioItem::Reference { signal, .. } | ScenarioItem::Disturbance { signal, .. } => {
            visit_signal(v, signal)
        }
        ScenarioItem::Fault {
            efficiency,
            start,
            end,
            ..
        } => {
            v.qty(efficiency);
            v.qty(start);
            v.qty(end);
        }
        ScenarioItem::Limit { range, rate, .. } => {
            if let Some((lo, hi)) = range {
                v.qty(lo);
                v.qty(hi);
            }
            if let Some(r) = rate {
                v.qty(r);
            }
        }
        ScenarioItem::RunValues { values, .. } => {
            for x in values {
                if let RunValueAst::Qty(q) = x {
                    v.qty(q);
                }
            }
        }
        ScenarioItem::RunGrid { count, .. } => v.qty(count),
        ScenarioItem::Integrator { .. } => {}
    }
}
