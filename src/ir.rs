//! The checked model (`Spec`): what `sema` produces from the AST and every later stage
//! consumes. Names are resolved to indices, roles are known, shapes match the states,
//! intervals are non-empty, and lets are in dependency order. Exact numbers are
//! `Rational` (decimal literals are exact: 0.65381 is 65381/100000).
//!
//! Spans point back into the source so that later stages can locate their diagnostics at
//! the declaration an error comes from.
#![warn(missing_docs)]

use crate::cas::Rational;
use crate::diag::Span;

/// A whole checked `.rt` file: one model, its design options and its scenarios.
#[derive(Clone, Debug)]
pub struct Spec {
    /// The plant: its constants, uncertain parameters, signals and equations.
    pub model: Model,
    /// What to track and how to choose the controller (the `design { ... }` block).
    pub design: DesignOptions,
    /// The simulations, in source order (possibly none).
    pub scenarios: Vec<Scenario>,
}

/// A plant declaration (`model NAME "title" { ... }`).
#[derive(Clone, Debug)]
pub struct Model {
    /// The model's name as written after `model`.
    pub name: String,
    /// The quoted title, without quotes; None when not given.
    pub title: Option<String>,
    /// The whole `model ... { ... }` block.
    pub span: Span,
    /// The constants in declaration order (`ExprKind::Const` indexes this list).
    pub consts: Vec<Const>,
    /// The uncertain parameters q_1..q_l; together their intervals form the box Q.
    pub params: Vec<Param>,
    /// The states in declaration order: this order is the state vector x.
    pub states: Vec<Variable>,
    /// The single control input u.
    pub input: Variable,
    /// Disturbance inputs (gusts): used only in simulation, zero in the design.
    pub disturbances: Vec<Variable>,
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
        self.consts.iter().find(|c| !c.value.to_f64().is_finite())
    }
}

/// `const NAME = expr [unit] ["description"]`. The expression uses only numbers and
/// earlier constants; `value` is its exact value.
#[derive(Clone, Debug)]
pub struct Const {
    /// The constant's name.
    pub name: String,
    /// The exact value of `expr`.
    pub value: Rational,
    /// The expression as written, resolved.
    pub expr: Expr,
    /// The bracketed unit, without brackets (documentation only, never converted).
    pub unit: Option<String>,
    /// The quoted description, without quotes.
    pub description: Option<String>,
    /// The whole declaration.
    pub span: Span,
}

/// `uncertain NAME in [min, max] [nominal v] ["description"]`, min < max,
/// min <= nominal <= max (default nominal: the midpoint).
#[derive(Clone, Debug)]
pub struct Param {
    /// The parameter's name (method.md's q_i is the i-th of `Model::params`, from 1).
    pub name: String,
    /// The lower end of its interval, exact.
    pub min: Rational,
    /// The upper end of its interval, exact.
    pub max: Rational,
    /// The nominal value, exact: as given, else the interval's midpoint.
    pub nominal: Rational,
    /// The bracketed unit, without brackets (documentation only).
    pub unit: Option<String>,
    /// The quoted description, without quotes.
    pub description: Option<String>,
    /// The whole declaration.
    pub span: Span,
}

/// A declared state, input or disturbance (`state NAME [unit] ["description"]`, ...).
#[derive(Clone, Debug)]
pub struct Variable {
    /// The variable's name.
    pub name: String,
    /// The bracketed unit, without brackets (documentation only).
    pub unit: Option<String>,
    /// The quoted description, without quotes.
    pub description: Option<String>,
    /// The whole declaration.
    pub span: Span,
}

/// `output NAME` (a state) or `output NAME = expr`. `expr` is the output map y = h(x, q)
/// (for `output alpha` it is simply the state alpha).
#[derive(Clone, Debug)]
pub struct Output {
    /// The output's name: the state's for `output NAME`, else its own.
    pub name: String,
    /// y = h(x, q), over numbers, constants, uncertain parameters and states.
    pub expr: Expr,
    /// The whole declaration.
    pub span: Span,
}

/// `let NAME = expr`: an intermediate quantity of the nonlinear form.
#[derive(Clone, Debug)]
pub struct Let {
    /// The let's name.
    pub name: String,
    /// Its expression; refers only to lets earlier in `Model::lets`.
    pub expr: Expr,
    /// The whole `let` statement.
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
    /// Where the model is linearised to obtain A(q), b(q), c(q).
    pub operating_point: OperatingPoint,
}

/// Values of every state, the input and every disturbance at the operating point.
/// Each is a constant expression of numbers, constants and (possibly) uncertain parameters.
#[derive(Clone, Debug)]
pub struct OperatingPoint {
    /// One value per state, in state order (every state must be given).
    pub states: Vec<Expr>,
    /// The input's value (0 when not given).
    pub input: Expr,
    /// One value per disturbance, in declaration order (0 when not given).
    pub disturbances: Vec<Expr>,
    /// The `operating point { ... }` statement; defaulted zeros carry it too.
    pub span: Span,
}

/// The linear plant x' = A(q) x + b(q) u, y = c(q) x; entries use numbers, constants and
/// uncertain parameters only. Shapes are checked: A is n x n, b and c have n entries.
#[derive(Clone, Debug)]
pub struct Linear {
    /// A(q) by rows: `a[i][j]` is row i, column j, in state order.
    pub a: Vec<Vec<Expr>>,
    /// b(q), one entry per state.
    pub b: Vec<Expr>,
    /// c(q), one entry per state; when `c` was left out (the output is a state), the unit
    /// vector of that state.
    pub c: Vec<Expr>,
    /// From the first to the last of the `A`, `b`, `c` statements.
    pub span: Span,
}

/// A resolved expression.
#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    /// What the node is.
    pub kind: ExprKind,
    /// The source text of this node (for a default, the statement it stands in).
    pub span: Span,
}

/// The node of a resolved expression: names are indices into the model's lists.
#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    /// An exact number.
    Num(Rational),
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
    /// `-a`.
    Neg(Box<Expr>),
    /// `a op b`.
    Binary(BinOp, Box<Expr>, Box<Expr>),
    /// A call of a built-in function; the argument count matches `Func::arity`.
    Call(Func, Vec<Expr>),
}

/// A binary operator of expressions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BinOp {
    /// `a + b`.
    Add,
    /// `a - b`.
    Sub,
    /// `a * b`.
    Mul,
    /// `a / b`.
    Div,
    /// `a ^ b` (right-associative).
    Pow,
}

/// A built-in function of expressions; angles are in radians.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Func {
    /// `sin(x)`.
    Sin,
    /// `cos(x)`.
    Cos,
    /// `tan(x)`.
    Tan,
    /// `exp(x)`.
    Exp,
    /// `log(x)`, the natural logarithm.
    Log,
    /// `sqrt(x)`.
    Sqrt,
    /// `abs(x)`.
    Abs,
    /// `atan(x)`.
    Atan,
    /// `atan2(y, x)`: the angle of the point (x, y).
    Atan2,
    /// `tanh(x)`.
    Tanh,
}

impl Func {
    /// The name as written in a spec (`atan2`).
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
    /// The number of arguments: 2 for `atan2`, else 1.
    pub fn arity(self) -> usize {
        match self {
            Func::Atan2 => 2,
            _ => 1,
        }
    }
    /// Every function, in declaration order.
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
pub struct DesignOptions {
    /// Reference order r >= 1 (1 step, 2 ramp, 3 parabola, ...).
    pub order: u32,
    /// The R of `track OUTPUT order R`.
    pub order_span: Span,
    /// A fixed T (rows as printed in the paper), (n+r+1) x (n+r+1) like A** (method.md
    /// section 7: the F-16's T is 5 x 5), to reproduce a design.
    /// Checked by synthesis, not trusted.
    pub t: Option<Matrix>,
    /// How the eps values are chosen (default: optimised).
    pub epsilon: EpsChoice,
    /// Highest core degree the T search may use (default: as needed).
    pub core_degree: Option<u32>,
    /// Bound on |gain| for the optimised eps choice.
    pub gain_bound: Option<f64>,
    /// How the generated controller runs (`controller { rate 1 kHz ... }`, issue 13);
    /// None: continuous time, the certificate covers no sampling.
    pub controller: Option<Controller>,
    /// The whole `design { ... }` block.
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
    /// What the integrators do while the command is limited (default: `Stop`).
    pub anti_windup: AntiWindup,
    /// The whole `controller { ... }` block.
    pub span: Span,
}

/// `limit INPUT in [lo, hi] rate R` inside `controller`: the range of the command u and the
/// bound on |du/dt| (radians where `deg` was written); infinite where not given.
#[derive(Clone, Debug, PartialEq)]
pub struct CommandLimit {
    /// The lowest command (negative infinity when no range was given).
    pub min: f64,
    /// The highest command (infinity when no range was given).
    pub max: f64,
    /// The bound on |du/dt|, per second (infinity when no `rate` was given).
    pub rate: f64,
    /// The `limit` statement.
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
    /// The exact entries, row by row.
    pub rows: Vec<Vec<Rational>>,
    /// The whole `NAME = [...]` statement.
    pub span: Span,
}

/// How the epsilons are chosen (method.md section 8).
#[derive(Clone, Debug)]
pub enum EpsChoice {
    /// The default: maximise the worst-case decay rate over Q within the stated limits.
    Optimise,
    /// `epsilon = [e1, e2, ...]`, step 1 first. Spans are per value.
    Explicit(Vec<(Rational, Span)>),
    /// `epsilon = fraction 0.25`: eps_k = theta * upper end of the region starting at 0.
    Fraction(f64, Span),
}

/// `scenario NAME "title" { ... }`.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// The scenario's name.
    pub name: String,
    /// The quoted title, without quotes; None when not given.
    pub title: Option<String>,
    /// The whole `scenario ... { ... }` block.
    pub span: Span,
    /// Simulated time, seconds.
    pub duration: f64,
    /// Output sample interval, seconds (the default filled in when `step` is absent).
    pub step: f64,
    /// The reference y_r(t) the output tracks.
    pub reference: Reference,
    /// (index into `Model::disturbances`, signal). Disturbances not listed are zero.
    pub disturbances: Vec<(usize, SignalShape)>,
    /// Actuator efficiency faults on the input, in source order.
    pub faults: Vec<Fault>,
    /// Position and rate limits on states.
    pub limits: ActuatorLimits,
    /// The `run` lines in source order; none: one run at the nominal point.
    pub runs: Vec<Run>,
    /// The `integrator` chosen; None: the stiff default.
    pub integrator: Option<Integrator>,
}

/// The reference y_r(t), a polynomial of degree < r for exact tracking
/// (other shapes are allowed in simulation).
#[derive(Clone, Debug)]
pub enum Reference {
    /// `step(a)` or `step(a, start)`.
    Step {
        /// The step's size (radians where `deg` was written).
        amplitude: f64,
        /// When it steps, seconds (default 0).
        start: f64,
    },
    /// `ramp(slope)` or `ramp(slope, start)`.
    Ramp {
        /// The slope, per second (radians per second where `deg/s` was written).
        slope: f64,
        /// When it starts, seconds (default 0).
        start: f64,
    },
    /// `poly(c0, c1, c2, ...)`: c0 + c1 t + c2 t^2 + ...
    Poly(Vec<f64>),
}

/// A disturbance signal `disturbance NAME = SHAPE(...)`; amplitudes are in radians where
/// `deg` was written, times in seconds.
#[derive(Clone, Debug, PartialEq)]
pub enum SignalShape {
    /// `step(amplitude, start = 0)`: 0 before `start`, `amplitude` from it.
    Step {
        /// The step's size.
        amplitude: f64,
        /// When it steps.
        start: f64,
    },
    /// `one_minus_cosine(amplitude, start = 0, length)`: a 1-cosine gust,
    /// (amplitude/2)(1 - cos(2 pi (t - start)/length)) on [start, start + length].
    OneMinusCosine {
        /// The peak value.
        amplitude: f64,
        /// When the gust begins.
        start: f64,
        /// How long it lasts, seconds.
        length: f64,
    },
    /// `sine(amplitude, frequency, phase = 0, start = 0, stop = duration)`:
    /// amplitude sin(2 pi f (t - start) + phase) on [start, stop].
    Sine {
        /// The peak value.
        amplitude: f64,
        /// Hz.
        frequency: f64,
        /// Radians.
        phase: f64,
        /// When it begins.
        start: f64,
        /// When it ends (default: the scenario's duration).
        stop: f64,
    },
    /// Piecewise linear through (t, value) points, constant outside.
    Table(Vec<(f64, f64)>),
    /// Dryden turbulence: intensity sigma, length scale L (m), airspeed V (m/s), seed.
    Dryden {
        /// The turbulence intensity sigma.
        sigma: f64,
        /// The length scale L, metres (positive).
        length_scale: f64,
        /// The airspeed V, m/s (positive).
        airspeed: f64,
        /// The seed of the noise (default 0): the same seed gives the same gusts.
        seed: u64,
    },
}

/// `fault INPUT efficiency eta during [t0, t1]`: the applied input is eta * u on [t0, t1).
#[derive(Clone, Debug)]
pub struct Fault {
    /// eta, from 0 (the input has no effect) to 1 (healthy).
    pub efficiency: f64,
    /// t0, seconds: the fault acts from here.
    pub start: f64,
    /// t1, seconds: the fault ends here (excluded).
    pub end: f64,
    /// The `fault` statement.
    pub span: Span,
}

/// Position and rate limits on a state (an actuator); radians where `deg` was written.
#[derive(Clone, Debug, Default)]
pub struct ActuatorLimits {
    /// One entry per limited state, in source order (each state at most once).
    pub entries: Vec<Limit>,
}

/// `limit STATE in [lo, hi] rate R` in a scenario, either part optional.
#[derive(Clone, Debug)]
pub struct Limit {
    /// Index into `Model::states`.
    pub state: usize,
    /// The lowest value; None: unbounded below.
    pub min: Option<f64>,
    /// The highest value; None: unbounded above.
    pub max: Option<f64>,
    /// Bound on |d state/dt|.
    pub rate: Option<f64>,
    /// The `limit` statement.
    pub span: Span,
}

/// Which values of the uncertain parameters a scenario runs.
#[derive(Clone, Debug)]
pub enum Run {
    /// `run P at min, nominal, max, 2.5`: one run per value, other parameters nominal.
    Values {
        /// Index into `Model::params`.
        param: usize,
        /// The values, in the order written.
        values: Vec<RunValue>,
    },
    /// `run grid 3`: every combination of `n` evenly spaced values per parameter.
    Grid(u32),
}

/// One value of `run P at ...`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RunValue {
    /// `min`: the lower end of the parameter's interval.
    Min,
    /// `nominal`: the parameter's nominal value.
    Nominal,
    /// `max`: the upper end of the parameter's interval.
    Max,
    /// A number within the interval.
    Value(f64),
}

/// The simulation's integrator, `integrator stiff | rk4 | dopri`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Integrator {
    /// The stiff-capable default.
    Stiff,
    /// `rk4`: fixed-step Runge-Kutta of order 4 at the output step.
    Rk4,
    /// `dopri`: adaptive Dormand-Prince 5(4).
    DormandPrince,
}
