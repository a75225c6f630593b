//! What the editor says about the language's built-in words: the functions of expressions,
//! the signals of scenarios with their arguments, the matrix names and the keywords
//! (docs/language.md is the reference these one-liners summarise). Tests check the tables
//! against what `sema` accepts, so that the editor never offers a word the checker refuses.

use crate::ir::Func;

/// A function of expressions (`ir::Func`) with its one-line description.
pub fn function_doc(f: Func) -> &'static str {
    match f {
        Func::Sin => "sine (radians)",
        Func::Cos => "cosine (radians)",
        Func::Tan => "tangent (radians)",
        Func::Exp => "exponential e^x",
        Func::Log => "natural logarithm",
        Func::Sqrt => "square root",
        Func::Abs => "absolute value",
        Func::Atan => "arc tangent (radians)",
        Func::Atan2 => "atan2(y, x): the angle of the point (x, y), in (-pi, pi]",
        Func::Tanh => "hyperbolic tangent",
    }
}

/// Where a signal may be used in a scenario.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SignalUse {
    /// Only as `reference y = ...`.
    Reference,
    /// Only as `disturbance w = ...`.
    Disturbance,
    /// As either.
    Both,
}

/// A signal of scenarios: `reference y = NAME(...)` or `disturbance w = NAME(...)`.
#[derive(Debug, PartialEq)]
pub struct SignalDoc {
    /// The signal's name as written (`one_minus_cosine`).
    pub name: &'static str,
    /// Where `sema` accepts it.
    pub usable: SignalUse,
    /// The signature as docs/language.md writes it.
    pub signature: &'static str,
    /// What the signal is, in one line.
    pub doc: &'static str,
    /// Named arguments: (name, description).
    pub args: &'static [(&'static str, &'static str)],
}

const AMPLITUDE: (&str, &str) = ("amplitude", "the size of the signal (a number, or `deg`)");
const START: (&str, &str) = ("start", "when the signal starts, in seconds (default 0)");

/// Every signal of scenarios, with its arguments (`Target::Signal` indexes this table).
pub static SIGNALS: &[SignalDoc] = &[
    SignalDoc {
        name: "step",
        usable: SignalUse::Both,
        signature: "step(amplitude, start = 0)",
        doc: "a step of the given size at `start`",
        args: &[AMPLITUDE, START],
    },
    SignalDoc {
        name: "ramp",
        usable: SignalUse::Reference,
        signature: "ramp(slope, start = 0)",
        doc: "a ramp from `start` (tracked exactly when the order r is at least 2)",
        args: &[
            ("slope", "the rate of the ramp (per second, or `deg/s`)"),
            START,
        ],
    },
    SignalDoc {
        name: "poly",
        usable: SignalUse::Reference,
        signature: "poly(c0, c1, c2, ...)",
        doc: "the polynomial c0 + c1 t + c2 t^2 + ... (coefficients by position)",
        args: &[],
    },
    SignalDoc {
        name: "one_minus_cosine",
        usable: SignalUse::Disturbance,
        signature: "one_minus_cosine(amplitude, start = 0, length)",
        doc: "(amplitude/2)(1 - cos(2 pi (t - start)/length)) on [start, start + length]",
        args: &[
            AMPLITUDE,
            START,
            ("length", "how long the gust lasts, in seconds"),
        ],
    },
    SignalDoc {
        name: "sine",
        usable: SignalUse::Disturbance,
        signature: "sine(amplitude, frequency, phase = 0, start = 0, stop = duration)",
        doc: "amplitude sin(2 pi f (t - start) + phase) on [start, stop]",
        args: &[
            AMPLITUDE,
            ("frequency", "the frequency (Hz)"),
            (
                "phase",
                "the phase at `start` (radians, or `deg`; default 0)",
            ),
            START,
            (
                "stop",
                "when the signal stops, in seconds (default: the duration)",
            ),
        ],
    },
    SignalDoc {
        name: "table",
        usable: SignalUse::Disturbance,
        signature: "table((t, v), ...)",
        doc: "piecewise linear through the points (times increasing), constant outside",
        args: &[],
    },
    SignalDoc {
        name: "dryden",
        usable: SignalUse::Disturbance,
        signature: "dryden(sigma, length, airspeed, seed = 0)",
        doc: "Dryden turbulence of intensity sigma",
        args: &[
            ("sigma", "the turbulence intensity"),
            ("length", "the length scale [m]"),
            ("airspeed", "the airspeed [m/s]"),
            ("seed", "the seed of the noise, a whole number (default 0)"),
        ],
    },
];

/// The index into [`SIGNALS`] of the signal called `name`.
pub fn signal(name: &str) -> Option<usize> {
    SIGNALS.iter().position(|s| s.name == name)
}

/// The matrices of the linear form and the design.
pub fn matrix_doc(name: &str) -> Option<&'static str> {
    Some(match name {
        "A" => "the state matrix A(q) of the linear form: n x n, rows in state order",
        "b" => "the input vector b(q) of the linear form: n entries",
        "c" => "the output vector c(q): y = c(q) x (may be left out when the output is a state)",
        "T" => {
            "a fixed transformation T of the design (rows as printed in the paper), \
                (n + r + 1) x (n + r + 1); checked by synthesis, not trusted"
        }
        _ => return None,
    })
}

/// Words that stand for a value in one place: `run P at min, nominal, max` and the
/// integrators.
pub fn value_word_doc(word: &str) -> Option<&'static str> {
    Some(match word {
        "min" => "the lower end of the parameter's interval",
        "nominal" => "the parameter's nominal value",
        "max" => "the upper end of the parameter's interval",
        "stiff" => "Rodas5P, L-stable Rosenbrock of order 5 with step-size control (the default)",
        "rk4" => "fixed-step Runge-Kutta of order 4 at the output step",
        "dopri" => "adaptive Dormand-Prince 5(4)",
        _ => return None,
    })
}

/// The values `run P at ...` takes by name.
pub const RUN_VALUES: &[&str] = &["min", "nominal", "max"];
/// The integrators of `integrator NAME`.
pub const INTEGRATORS: &[&str] = &["stiff", "rk4", "dopri"];
/// Both lists (the TextMate grammar's constants).
pub const VALUE_WORDS: &[&str] = &["min", "nominal", "max", "stiff", "rk4", "dopri"];

/// Where a keyword begins a statement, and what it does.
pub struct KeywordDoc {
    /// The keyword, with the words that follow it when they are fixed (`core degree`).
    pub word: &'static str,
    /// The block the statement belongs in.
    pub block: Block,
    /// What the statement does, in one line.
    pub doc: &'static str,
}

/// The block a statement belongs in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Block {
    /// The top level, outside every block.
    File,
    /// `model { ... }`.
    Model,
    /// `design { ... }`.
    Design,
    /// `scenario { ... }`.
    Scenario,
}

/// The words that begin a statement, per block.
pub static KEYWORDS: &[KeywordDoc] = &[
    kw(
        "model",
        Block::File,
        "`model NAME [\"title\"] { ... }`: the plant, one per file",
    ),
    kw(
        "design",
        Block::File,
        "`design { track OUTPUT order R ... }`: how to choose the controller",
    ),
    kw(
        "scenario",
        Block::File,
        "`scenario NAME [\"title\"] { ... }`: a closed-loop simulation",
    ),
    kw(
        "const",
        Block::Model,
        "`const NAME = expr [unit] [\"description\"]`: an exact constant",
    ),
    kw(
        "uncertain",
        Block::Model,
        "`uncertain NAME in [min, max] [nominal v]`: an uncertain parameter; the intervals form the box Q",
    ),
    kw(
        "state",
        Block::Model,
        "`state NAME`: a state; the states in order form x",
    ),
    kw(
        "input",
        Block::Model,
        "`input NAME`: the one control input u",
    ),
    kw(
        "disturbance",
        Block::Model,
        "`disturbance NAME`: an input used only in simulation (zero in the design)",
    ),
    kw(
        "output",
        Block::Model,
        "`output NAME` (a state) or `output NAME = expr`: the tracked output y",
    ),
    kw(
        "let",
        Block::Model,
        "`let NAME = expr`: an intermediate quantity",
    ),
    kw(
        "der",
        Block::Model,
        "`der STATE = expr`: the state's time derivative",
    ),
    kw(
        "operating point",
        Block::Model,
        "`operating point { NAME = value, ... }`: where robc linearises the model",
    ),
    kw(
        "track",
        Block::Design,
        "`track OUTPUT order R`: R = 1 steps, 2 ramps, 3 parabolas",
    ),
    kw(
        "epsilon",
        Block::Design,
        "`epsilon = [e1, ...] | fraction F | optimise`: how the eps of the steps are chosen",
    ),
    kw(
        "core degree",
        Block::Design,
        "`core degree D`: the highest core degree the T search may use",
    ),
    kw(
        "gain bound",
        Block::Design,
        "`gain bound G`: the bound on the gains for the optimised choice",
    ),
    kw(
        "controller",
        Block::Design,
        "`controller { rate F  delay D sample }`: how the controller runs (sample rate or \
         period, computation delay, command limits, anti-windup); robc certifies the sampled loop",
    ),
    kw(
        "duration",
        Block::Scenario,
        "`duration T`: the simulated time (required)",
    ),
    kw(
        "step",
        Block::Scenario,
        "`step H`: the output sample interval",
    ),
    kw(
        "reference",
        Block::Scenario,
        "`reference OUTPUT = SIGNAL`: the command y_r(t) (required)",
    ),
    kw(
        "disturbance",
        Block::Scenario,
        "`disturbance NAME = SIGNAL`: a disturbance signal",
    ),
    kw(
        "fault",
        Block::Scenario,
        "`fault INPUT efficiency E during [t0, t1]`: the applied input is E u on [t0, t1)",
    ),
    kw(
        "limit",
        Block::Scenario,
        "`limit STATE in [lo, hi] rate R`: position and rate limits of an actuator",
    ),
    kw(
        "run",
        Block::Scenario,
        "`run PARAM at v, ...` or `run grid N`: the parameter values simulated",
    ),
    kw(
        "integrator",
        Block::Scenario,
        "`integrator stiff | rk4 | dopri`",
    ),
];

const fn kw(word: &'static str, block: Block, doc: &'static str) -> KeywordDoc {
    KeywordDoc { word, block, doc }
}

/// The words that continue a statement (never first): offered in completion, explained on
/// hover.
pub static OTHER_KEYWORDS: &[(&str, &str)] = &[
    ("in", "`in [min, max]`: an interval"),
    (
        "nominal",
        "`nominal v`: the parameter's nominal value (default: the midpoint)",
    ),
    ("order", "`order R`: the reference order r"),
    (
        "fraction",
        "`epsilon = fraction F`: eps_k = F times the upper end of its admissible interval",
    ),
    (
        "optimise",
        "`epsilon = optimise`: maximise the worst-case decay rate over Q (the default)",
    ),
    (
        "optimize",
        "`epsilon = optimize`: maximise the worst-case decay rate over Q (the default)",
    ),
    (
        "efficiency",
        "`efficiency E`: the fraction of the input that acts, 0 <= E <= 1",
    ),
    ("during", "`during [t0, t1]`: the fault's time window"),
    (
        "rate",
        "`rate R`: a bound on the state's rate of change, or the controller's sample rate",
    ),
    (
        "period",
        "`period H`: the controller's sample period (instead of `rate`)",
    ),
    (
        "delay",
        "`delay D sample`: the computation delay in samples, 0 or 1 (default 0)",
    ),
    ("sample", "`delay D sample`: the delay's unit, samples"),
    ("samples", "`delay D samples`: the delay's unit, samples"),
    (
        "antiwindup",
        "`antiwindup stop | none`: whether the integrators stop while the command saturates",
    ),
    ("at", "`at v, ...`: the parameter values of the runs"),
    ("grid", "`grid N`: N evenly spaced values per parameter"),
    ("deg", "`x deg`: degrees, x pi / 180"),
    ("point", "`operating point { ... }`"),
    ("degree", "`core degree D`"),
    ("bound", "`gain bound G`"),
];

/// The one-line description of a keyword, in any block.
pub fn keyword_doc(word: &str, block: Block) -> Option<&'static str> {
    let first = |w: &str| w.split(' ').next() == Some(word) || w == word;
    KEYWORDS
        .iter()
        .find(|k| first(k.word) && k.block == block)
        .or_else(|| KEYWORDS.iter().find(|k| first(k.word)))
        .map(|k| k.doc)
        .or_else(|| {
            OTHER_KEYWORDS
                .iter()
                .find(|(w, _)| *w == word)
                .map(|(_, d)| *d)
        })
}
