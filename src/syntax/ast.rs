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
