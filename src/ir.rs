//! The checked model (`Spec`): what `sema` produces from the AST and every later stage
//! consumes. Names are resolved to indices, roles are known, shapes match the states,
//! intervals are non-empty, and lets are in dependency order. Exact numbers are
//! `BigRational` (decimal literals are exact: 0.65381 is 65381/100000).
//!
//! Spans point back into the source so that later stages can locate their diagnostics at
//! the declaration an error comes from.

use crate::diag::Span;
use num_rational::BigRational;

/// A whole checked `.rt` file: one model, its design options and its scenarios.
#[derive(Clone, Debug)]
pub struct Spec {
    pub model: Model,
    pub design: Design,
    pub scenarios: Vec<Scenario>,
}

/// A plant declaration (`model NAME "title" { ... }`).
#[derive(Clone, Debug)]
pub struct Model {
    pub name: String,
    pub title: Option<String>,
    pub span: Span,
    pub consts: Vec<Const>,
    /// The uncertain parameters q_1..q_l; together their intervals form the box Q.
    pub params: Vec<Param>,
    /// The states in declaration order: this order is the state vector x.
    pub states: Vec<Signal>,
    /// The single control input u.
    pub input: Signal,
    /// Disturbance inputs (gusts): used only in simulation, zero in the design.
    pub disturbances: Vec<Signal>,
    /// The tracked output y.
    pub output: Output,
    /// `let` bindings in dependency order: a let's expression refers only to earlier lets.
    pub lets: Vec<Let>,
    /// The nonlinear form, if given.
    pub nonlinear: Option<Nonlinear>,
    /// The linear form, if given. At least one of `nonlinear` and `linear` is present.
    pub linear: Option<Linear>,
}

impl Model {
    /// The first constant whose exact value has no finite f64 (beyond about 1.8e308): the
    /// exact stages use it as it is, but the simulator and the generated code compute in
    /// f64, so they refuse it (issue 18 item 4) rather than compute with an infinity.
    pub fn constant_outside_f64(&self) -> Option<&Const> {
        use num_traits::ToPrimitive;
        self.consts
            .iter()
            .find(|c| !c.value.to_f64().is_some_and(f64::is_finite))
    }
}

/// `const NAME = expr [unit] ["description"]`. The expression uses only numbers and
/// earlier constants; `value` is its exact value.
#[derive(Clone, Debug)]
pub struct Const {
    pub name: String,
    pub value: BigRational,
    pub expr: Expr,
    pub unit: Option<String>,
    pub description: Option<String>,
    pub span: Span,
}

/// `uncertain NAME in [min, max] [nominal v] ["description"]`, min < max,
/// min <= nominal <= max (default nominal: the midpoint).
#[derive(Clone, Debug)]
pub struct Param {
    pub name: String,
    pub min: BigRational,
    pub max: BigRational,
    pub nominal: BigRational,
    pub unit: Option<String>,
    pub description: Option<String>,
    pub span: Span,
}

/// A declared state, input or disturbance.
#[derive(Clone, Debug)]
pub struct Signal {
    pub name: String,
    pub unit: Option<String>,
    pub description: Option<String>,
    pub span: Span,
}

/// `output NAME` (a state) or `output NAME = expr`. `expr` is the output map y = h(x, q)
/// (for `output alpha` it is simply the state alpha).
#[derive(Clone, Debug)]
pub struct Output {
    pub name: String,
    pub expr: Expr,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct Let {
    pub name: String,
    pub expr: Expr,
    pub span: Span,
}

/// The nonlinear plant: `der x_i = f_i(x, u, w, q)` for every state, and the operating
/// point where it is linearised.
#[derive(Clone, Debug)]
pub struct Nonlinear {
    /// `der[i]` is the right-hand side for `states[i]`.
    pub der: Vec<Expr>,
    /// Span of each `der` statement, for locating errors.
    pub der_spans: Vec<Span>,
    pub operating_point: OperatingPoint,
}

/// Values of every state, the input and every disturbance at the operating point.
/// Each is a constant expression of numbers, constants and (possibly) uncertain parameters.
#[derive(Clone, Debug)]
pub struct OperatingPoint {
    pub states: Vec<Expr>,
    pub input: Expr,
    pub disturbances: Vec<Expr>,
    pub span: Span,
}

/// The linear plant x' = A(q) x + b(q) u, y = c(q) x; entries use numbers, constants and
/// uncertain parameters only. Shapes are checked: A is n x n, b and c have n entries.
#[derive(Clone, Debug)]
pub struct Linear {
    pub a: Vec<Vec<Expr>>,
    pub b: Vec<Expr>,
    pub c: Vec<Expr>,
    pub span: Span,
}

/// A resolved expression.
#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    pub kind: ExprKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    /// An exact number.
    Num(BigRational),
    /// `x deg`: x * pi / 180. Kept apart so that the exact part stays exact.
    Deg(Box<Expr>),
    /// Index into `Model::consts`.
    Const(usize),
    /// Index into `Model::params`.
    Param(usize),
    /// Index into `Model::states`.
    State(usize),
    /// The input u.
    Input,
    /// Index into `Model::disturbances`.
    Disturbance(usize),
    /// Index into `Model::lets`.
    Let(usize),
    Neg(Box<Expr>),
    Binary(BinOp, Box<Expr>, Box<Expr>),
    Call(Func, Vec<Expr>),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    Pow,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Func {
    Sin,
    Cos,
    Tan,
    Exp,
    Log,
    Sqrt,
    Abs,
    Atan,
    Atan2,
    Tanh,
}

impl Func {
    pub fn name(self) -> &'static str {
        match self {
            Func::Sin => "sin",
            Func::Cos => "cos",
            Func::Tan => "tan",
            Func::Exp => "exp",
            Func::Log => "log",
            Func::Sqrt => "sqrt",
            Func::Abs => "abs",
            Func::Atan => "atan",
            Func::Atan2 => "atan2",
            Func::Tanh => "tanh",
        }
    }
    pub fn arity(self) -> usize {
        match self {
            Func::Atan2 => 2,
            _ => 1,
        }
    }
    pub const ALL: [Func; 10] = [
        Func::Sin,
        Func::Cos,
        Func::Tan,
        Func::Exp,
        Func::Log,
        Func::Sqrt,
        Func::Abs,
        Func::Atan,
        Func::Atan2,
        Func::Tanh,
    ];
}

/// The `design { ... }` block. Everything but `track` is optional.
#[derive(Clone, Debug)]
pub struct Design {
    /// Reference order r >= 1 (1 step, 2 ramp, 3 parabola, ...).
    pub order: u32,
    pub order_span: Span,
    /// A fixed T (rows as printed in the paper), (n+r+1) x (n+r+1) like A** (method.md
    /// section 7: the F-16's T is 5 x 5), to reproduce a design.
    /// Checked by synthesis, not trusted.
    pub t: Option<Matrix>,
    pub epsilon: EpsChoice,
    /// Highest core degree the T search may use (default: as needed).
    pub core_degree: Option<u32>,
    /// Bound on |gain| for the optimised eps choice.
    pub gain_bound: Option<f64>,
    /// How the generated controller runs (`controller { rate 1 kHz ... }`, issue 13);
    /// None: continuous time, the certificate covers no sampling.
    pub controller: Option<Controller>,
    pub span: Span,
}

/// `controller { rate F | period H  delay D sample  limit INPUT in [lo, hi] rate R
/// antiwindup MODE }`: the sample rate the generated controller runs at, its computation
/// delay, and the actuator command's limits, which the controller enforces itself.
#[derive(Clone, Debug, PartialEq)]
pub struct Controller {
    /// The sample period h, seconds (`rate F` gives 1 / F).
    pub period: f64,
    /// The computation delay in samples: 0 (the command computed from the samples at t_k
    /// acts from t_k) or 1 (from t_(k+1)).
    pub delay: u32,
    /// The command's range and slew rate, when declared.
    pub command: Option<CommandLimit>,
    pub anti_windup: AntiWindup,
    pub span: Span,
}

/// `limit INPUT in [lo, hi] rate R` inside `controller`: the range of the command u and the
/// bound on |du/dt| (radians where `deg` was written); infinite where not given.
#[derive(Clone, Debug, PartialEq)]
pub struct CommandLimit {
    pub min: f64,
    pub max: f64,
    pub rate: f64,
    pub span: Span,
}

/// What the controller does with its integrators while the command saturates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AntiWindup {
    /// The default (`antiwindup stop`, conditional integration): an integrator step that
    /// would push a saturated command further into saturation is skipped.
    Stop,
    /// `antiwindup none`: the integrators always integrate (for comparison).
    None,
}

/// An exact matrix literal with its span.
#[derive(Clone, Debug)]
pub struct Matrix {
    pub rows: Vec<Vec<BigRational>>,
    pub span: Span,
}

/// How the epsilons are chosen (method.md section 8).
#[derive(Clone, Debug)]
pub enum EpsChoice {
    /// The default: maximise the worst-case decay rate over Q within the stated limits.
    Optimise,
    /// `epsilon = [e1, e2, ...]`, step 1 first. Spans are per value.
    Explicit(Vec<(BigRational, Span)>),
    /// `epsilon = fraction 0.25`: eps_k = theta * upper end of the region starting at 0.
    Fraction(f64, Span),
}

/// `scenario NAME "title" { ... }`.
#[derive(Clone, Debug)]
pub struct Scenario {
    pub name: String,
    pub title: Option<String>,
    pub span: Span,
    /// Seconds.
    pub duration: f64,
    /// Output sample interval, seconds.
    pub step: f64,
    pub reference: Reference,
    /// (index into `Model::disturbances`, signal). Disturbances not listed are zero.
    pub disturbances: Vec<(usize, SignalShape)>,
    pub faults: Vec<Fault>,
    pub limits: Limits,
    pub runs: Vec<Run>,
    pub integrator: Option<Integrator>,
}

/// The reference y_r(t), a polynomial of degree < r for exact tracking
/// (other shapes are allowed in simulation).
#[derive(Clone, Debug)]
pub enum Reference {
    /// `step(a)` or `step(a, start)`.
    Step { amplitude: f64, start: f64 },
    /// `ramp(slope)` or `ramp(slope, start)`.
    Ramp { slope: f64, start: f64 },
    /// `poly(c0, c1, c2, ...)`: c0 + c1 t + c2 t^2 + ...
    Poly(Vec<f64>),
}

#[derive(Clone, Debug, PartialEq)]
pub enum SignalShape {
    Step {
        amplitude: f64,
        start: f64,
    },
    OneMinusCosine {
        amplitude: f64,
        start: f64,
        length: f64,
    },
    Sine {
        amplitude: f64,
        /// Hz.
        frequency: f64,
        phase: f64,
        start: f64,
        stop: f64,
    },
    /// Piecewise linear through (t, value) points, constant outside.
    Table(Vec<(f64, f64)>),
    /// Dryden turbulence: intensity sigma, length scale L (m), airspeed V (m/s), seed.
    Dryden {
        sigma: f64,
        length_scale: f64,
        airspeed: f64,
        seed: u64,
    },
}

/// `fault INPUT efficiency eta during [t0, t1]`: the applied input is eta * u on [t0, t1).
#[derive(Clone, Debug)]
pub struct Fault {
    pub efficiency: f64,
    pub start: f64,
    pub end: f64,
    pub span: Span,
}

/// Position and rate limits on a state (an actuator); radians where `deg` was written.
#[derive(Clone, Debug, Default)]
pub struct Limits {
    pub entries: Vec<Limit>,
}

#[derive(Clone, Debug)]
pub struct Limit {
    /// Index into `Model::states`.
    pub state: usize,
    pub min: Option<f64>,
    pub max: Option<f64>,
    /// Bound on |d state/dt|.
    pub rate: Option<f64>,
    pub span: Span,
}

/// Which values of the uncertain parameters a scenario runs.
#[derive(Clone, Debug)]
pub enum Run {
    /// `run P at min, nominal, max, 2.5`: one run per value, other parameters nominal.
    Values { param: usize, values: Vec<RunValue> },
    /// `run grid 3`: every combination of `n` evenly spaced values per parameter.
    Grid(u32),
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RunValue {
    Min,
    Nominal,
    Max,
    Value(f64),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Integrator {
    /// The stiff-capable default.
    Stiff,
    Rk4,
    DormandPrince,
}
