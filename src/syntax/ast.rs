//! The owned syntax tree: what `syntax::parse` produces from source text and `sema`
//! consumes. Every node carries its byte span; no pest types appear here.

use crate::cas::Rational;
use crate::diag::Span;
pub use crate::ir::BinOp;

/// A name as written, with its span.
#[derive(Clone, Debug, PartialEq)]
pub struct Ident {
    /// The name's text.
    pub name: String,
    /// Where it is written.
    pub span: Span,
}

/// A string literal (descriptions, titles) or a bracketed unit (`[m/s]`), without delimiters.
#[derive(Clone, Debug, PartialEq)]
pub struct Str {
    /// The text between the quotes or brackets.
    pub value: String,
    /// The literal including its delimiters.
    pub span: Span,
}

/// A whole `.rt` file: models, design blocks and scenarios in source order.
#[derive(Clone, Debug, PartialEq)]
pub struct File {
    /// The top-level blocks in source order (how many of each is checked by `sema`).
    pub items: Vec<Item>,
}

/// A top-level block of a file.
#[derive(Clone, Debug, PartialEq)]
pub enum Item {
    /// `model NAME ["title"] { ... }`.
    Model(Model),
    /// `design { ... }`.
    Design(DesignBlock),
    /// `scenario NAME ["title"] { ... }`.
    Scenario(Scenario),
}

/// `model NAME ["title"] { ... }`.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    /// The name after `model`.
    pub name: Ident,
    /// The quoted title, if written.
    pub title: Option<Str>,
    /// The statements inside the braces, in source order.
    pub items: Vec<ModelItem>,
    /// The whole block, from `model` to its `}`.
    pub span: Span,
}

/// Unit and description that may follow a declaration: `state alpha [rad] "angle"`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Doc {
    /// The bracketed unit `[...]`, free text.
    pub unit: Option<Str>,
    /// The quoted description.
    pub description: Option<Str>,
}

/// A statement inside `model { ... }`. Each `span` covers the whole statement.
#[derive(Clone, Debug, PartialEq)]
pub enum ModelItem {
    /// `const NAME = expr [unit] ["description"]`
    Const {
        /// The constant's name.
        name: Ident,
        /// Its value as written.
        expr: Expr,
        /// Its unit and description.
        doc: Doc,
        /// The whole statement.
        span: Span,
    },
    /// `uncertain NAME in [min, max] [nominal v] [unit] ["description"]`
    Uncertain {
        /// The parameter's name.
        name: Ident,
        /// The lower end of the interval as written.
        min: Expr,
        /// The upper end of the interval as written.
        max: Expr,
        /// The bracketed interval `[min, max]`.
        interval_span: Span,
        /// The expression after `nominal`; None: the midpoint.
        nominal: Option<Expr>,
        /// Its unit and description.
        doc: Doc,
        /// The whole statement.
        span: Span,
    },
    /// `state NAME`, `input NAME`, `disturbance NAME` (with optional unit and description).
    Signal {
        /// Which of the three keywords.
        kind: SignalKind,
        /// The signal's name.
        name: Ident,
        /// Its unit and description.
        doc: Doc,
        /// The whole statement.
        span: Span,
    },
    /// `output NAME` or `output NAME = expr`.
    Output {
        /// The output's name (a state's when there is no `= expr`).
        name: Ident,
        /// The expression after `=`; None: the output is the state `name`.
        expr: Option<Expr>,
        /// Its unit and description.
        doc: Doc,
        /// The whole statement.
        span: Span,
    },
    /// `let NAME = expr`
    Let {
        /// The let's name.
        name: Ident,
        /// Its expression.
        expr: Expr,
        /// The whole statement.
        span: Span,
    },
    /// `der STATE = expr`
    Der {
        /// The state whose derivative this is.
        name: Ident,
        /// The right-hand side f_i(x, u, w, q).
        expr: Expr,
        /// The whole statement.
        span: Span,
    },
    /// `operating point { NAME = expr, ... }`
    OperatingPoint {
        /// The bindings in source order.
        bindings: Vec<Binding>,
        /// The whole statement.
        span: Span,
    },
    /// `A = [[...]]`, `b = [...]`, `c = [...]`.
    Matrix(MatrixAssign),
}

/// Which keyword declared a signal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SignalKind {
    /// `state NAME`: a component of the state vector x.
    State,
    /// `input NAME`: the control input u.
    Input,
    /// `disturbance NAME`: an input used only in simulation.
    Disturbance,
}

/// `NAME = expr` inside an operating point.
#[derive(Clone, Debug, PartialEq)]
pub struct Binding {
    /// The state, input or disturbance given a value.
    pub name: Ident,
    /// Its value at the operating point.
    pub expr: Expr,
    /// `NAME = expr`.
    pub span: Span,
}

/// `NAME = [ ... ]`.
#[derive(Clone, Debug, PartialEq)]
pub struct MatrixAssign {
    /// The matrix's name (`A`, `b`, `c` or `T`; others are reported by `sema`).
    pub name: Ident,
    /// The bracketed literal.
    pub value: MatrixLit,
    /// The whole statement.
    pub span: Span,
}

/// A bracketed literal: a list of scalars (vector) or of lists (matrix rows).
#[derive(Clone, Debug, PartialEq)]
pub enum MatrixLit {
    /// An entry.
    Scalar(Expr),
    /// `[a, b, ...]`: its elements, and the span including the brackets.
    List(Vec<MatrixLit>, Span),
}

impl MatrixLit {
    /// The entry's span, or the list's including its brackets.
    pub fn span(&self) -> Span {
        match self {
            MatrixLit::Scalar(e) => e.span,
            MatrixLit::List(_, s) => *s,
        }
    }
}

/// An expression as written (names not yet resolved).
#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    /// What the node is.
    pub kind: ExprKind,
    /// The node's source text.
    pub span: Span,
}

/// The node of an expression.
#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    /// A decimal literal, exact.
    Num(Rational),
    /// A name: a constant, parameter, signal or let (`sema` resolves it).
    Name(String),
    /// `-a`.
    Neg(Box<Expr>),
    /// `x deg`
    Deg(Box<Expr>),
    /// `a op b`.
    Binary(BinOp, Box<Expr>, Box<Expr>),
    /// `f(a, ...)`: the function's name as written and the arguments.
    Call(Ident, Vec<Expr>),
}

/// `design { ... }`.
#[derive(Clone, Debug, PartialEq)]
pub struct DesignBlock {
    /// The statements inside the braces, in source order.
    pub items: Vec<DesignItem>,
    /// The whole block, from `design` to its `}`.
    pub span: Span,
}

/// A statement inside `design { ... }`. Each `span` covers the whole statement.
#[derive(Clone, Debug, PartialEq)]
pub enum DesignItem {
    /// `track NAME order R`
    Track {
        /// The tracked output.
        name: Ident,
        /// The reference order r.
        order: Qty,
        /// The whole statement.
        span: Span,
    },
    /// `T = [[...]]` (any other name is reported by sema).
    Matrix(MatrixAssign),
    /// `epsilon = [..] | fraction F | optimise`
    Epsilon {
        /// Which of the three forms.
        choice: EpsAst,
        /// The whole statement.
        span: Span,
    },
    /// `core degree D`
    CoreDegree {
        /// D.
        value: Qty,
        /// The whole statement.
        span: Span,
    },
    /// `gain bound G`
    GainBound {
        /// G.
        value: Qty,
        /// The whole statement.
        span: Span,
    },
    /// `controller { ... }`: how the generated controller runs (issue 13).
    Controller {
        /// The statements inside the braces, in source order.
        items: Vec<ControllerItem>,
        /// The whole block.
        span: Span,
    },
}

/// A statement of a `controller { ... }` block. (A block holds a handful of them, so the
/// size of the `limit` variant costs nothing worth a box.)
#[derive(Clone, Debug, PartialEq)]
#[allow(clippy::large_enum_variant)]
pub enum ControllerItem {
    /// `rate F` (Hz, kHz)
    Rate {
        /// F.
        value: Qty,
        /// The whole statement.
        span: Span,
    },
    /// `period H` (s, ms, us)
    Period {
        /// H.
        value: Qty,
        /// The whole statement.
        span: Span,
    },
    /// `delay D sample`; `sample` is whether the word was written.
    Delay {
        /// D.
        value: Qty,
        /// Whether `sample` (or `samples`) follows D.
        sample: bool,
        /// The whole statement.
        span: Span,
    },
    /// `limit INPUT [in [lo, hi]] [rate R]`: the command's range and slew rate.
    Limit {
        /// The limited input.
        input: Ident,
        /// `in [lo, hi]`, if written.
        range: Option<(Qty, Qty)>,
        /// `rate R`, if written.
        rate: Option<Qty>,
        /// The whole statement.
        span: Span,
    },
    /// `antiwindup MODE`
    AntiWindup {
        /// MODE as written (`sema` accepts `stop` and `none`).
        mode: Ident,
        /// The whole statement.
        span: Span,
    },
}

/// The right-hand side of `epsilon = ...` in a design block.
#[derive(Clone, Debug, PartialEq)]
pub enum EpsAst {
    /// `[e1, e2, ...]`: explicit values, step 1 first.
    List(Vec<Qty>),
    /// `fraction F`: each eps the fraction F of its admissible interval's upper end.
    Fraction(Qty),
    /// `optimise` (or `optimize`).
    Optimise,
}

/// A signed number with an optional unit (`10 s`, `-25 deg`, `60 deg/s`).
#[derive(Clone, Debug, PartialEq)]
pub struct Qty {
    /// The number with its sign, exact (a fraction `p/q` already divided), in the unit as
    /// written (not converted).
    pub value: Rational,
    /// The unit and where it is written; None: a plain number.
    pub unit: Option<(Unit, Span)>,
    /// From the sign (or number) to the unit's end.
    pub span: Span,
}

/// A unit written after a scenario or design quantity; `sema` converts to SI.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unit {
    /// `s`.
    Second,
    /// `ms`.
    Millisecond,
    /// `Hz`.
    Hertz,
    /// `deg`.
    Degree,
    /// `rad`.
    Radian,
    /// `deg/s`.
    DegreePerSecond,
    /// `rad/s`.
    RadianPerSecond,
    /// `us`.
    Microsecond,
    /// `kHz`.
    Kilohertz,
}

impl Unit {
    /// The unit as written in a spec (`deg/s`).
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
    /// The name after `scenario`.
    pub name: Ident,
    /// The quoted title, if written.
    pub title: Option<Str>,
    /// The statements inside the braces, in source order.
    pub items: Vec<ScenarioItem>,
    /// The whole block, from `scenario` to its `}`.
    pub span: Span,
}

/// A statement inside `scenario { ... }`. Each `span` covers the whole statement.
#[derive(Clone, Debug, PartialEq)]
pub enum ScenarioItem {
    /// `duration T`
    Duration {
        /// T.
        value: Qty,
        /// The whole statement.
        span: Span,
    },
    /// `step H`: the output sample interval.
    Step {
        /// H.
        value: Qty,
        /// The whole statement.
        span: Span,
    },
    /// `reference OUTPUT = SIGNAL`
    Reference {
        /// The output named.
        name: Ident,
        /// The reference signal.
        signal: SignalCall,
        /// The whole statement.
        span: Span,
    },
    /// `disturbance NAME = SIGNAL`
    Disturbance {
        /// The disturbance named.
        name: Ident,
        /// Its signal.
        signal: SignalCall,
        /// The whole statement.
        span: Span,
    },
    /// `fault INPUT efficiency E during [a, b]`
    Fault {
        /// The input named.
        input: Ident,
        /// E.
        efficiency: Qty,
        /// a, when the fault begins.
        start: Qty,
        /// b, when it ends.
        end: Qty,
        /// The whole statement.
        span: Span,
    },
    /// `limit STATE [in [lo, hi]] [rate R]`
    Limit {
        /// The limited state.
        state: Ident,
        /// `in [lo, hi]`, if written.
        range: Option<(Qty, Qty)>,
        /// `rate R`, if written.
        rate: Option<Qty>,
        /// The whole statement.
        span: Span,
    },
    /// `run P at v, v, ...`
    RunValues {
        /// The uncertain parameter P.
        param: Ident,
        /// The values in the order written.
        values: Vec<RunValueAst>,
        /// The whole statement.
        span: Span,
    },
    /// `run grid N`
    RunGrid {
        /// N.
        count: Qty,
        /// The whole statement.
        span: Span,
    },
    /// `integrator NAME`
    Integrator {
        /// NAME as written (`sema` accepts `stiff`, `rk4` and `dopri`).
        name: Ident,
        /// The whole statement.
        span: Span,
    },
}

/// One value of `run P at ...`.
#[derive(Clone, Debug, PartialEq)]
pub enum RunValueAst {
    /// A number.
    Qty(Qty),
    /// `min`, `nominal`, `max` (checked by sema).
    Name(Ident),
}

/// `name(arg, name = arg, ...)` in a scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct SignalCall {
    /// The signal's name (`step`, `sine`, ...; checked by `sema`).
    pub name: Ident,
    /// The arguments in source order.
    pub args: Vec<Arg>,
    /// From the name to the closing `)`.
    pub span: Span,
}

/// One argument of a signal: `value` or `name = value`.
#[derive(Clone, Debug, PartialEq)]
pub struct Arg {
    /// The argument's name; None: positional.
    pub name: Option<Ident>,
    /// The value.
    pub value: ArgValue,
    /// The whole argument, name included.
    pub span: Span,
}

/// The value of a signal argument.
#[derive(Clone, Debug, PartialEq)]
pub enum ArgValue {
    /// A number with an optional unit.
    Qty(Qty),
    /// `(t, v)` in `table(...)`.
    Point(Qty, Qty, Span),
}

/// A read-only walk over the leaves of a file that the formatter and the editor analysis
/// need: every expression node (outermost first), every quantity and every string or unit.
/// The default methods do nothing, so a visitor implements only what it needs.
pub trait Visit {
    /// Called on every expression node.
    fn expr(&mut self, _e: &Expr) {}
    /// Called on every quantity (design and scenario numbers).
    fn qty(&mut self, _q: &Qty) {}
    /// Called on every title, description and unit.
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
