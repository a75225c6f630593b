//! The view layer (issue 15 item 4): sections of the JSON documents robc writes, as typed
//! `Serialize` structs built from the stages' results, instead of `serde_json::Value`s
//! assembled by hand in each stage. A view holds exactly the fields of its section, with
//! the same names and values: objects serialise through `serde_json::Value`, whose maps
//! keep their keys sorted, so the document is the same byte for byte whatever the field
//! order here (tests/json_documents.rs holds it as reviewed snapshots).
//!
//! Numbers are plain `f64`: a non-finite one serialises as `null`, as the hand-built
//! documents had it. A point of Q is an object from parameter name to value ([`Point`]).
//!
//! The documents: `robc compile --emit json` is a [`Compile`], made of the derivation
//! ([`Derivation`]) and the design ([`Synthesis`]), whose fields are top-level fields of
//! the document, the certificate ([`Verification`]), the sampled-data certificate
//! ([`Sampled`]) and the actuator-limit checks ([`ScenarioLimits`]). Diagnostics are
//! [`Diagnostic`]s, alone (`robc::diag::render::json`) or in the one document a
//! `--message-format json` run prints ([`Run`]). The playground's documents, built from the
//! same stage results for reading rather than for machines, are in [`playground`]; the wasm
//! crate only binds them.
#![warn(missing_docs)]

pub mod playground;

use serde::Serialize;
use std::collections::BTreeMap;

/// A point of the box Q: each uncertain parameter's name with its value.
pub type Point = BTreeMap<String, f64>;

/// The point `q` of Q under the parameters' `names`.
pub fn point(names: &[String], q: &[f64]) -> Point {
    names.iter().cloned().zip(q.iter().copied()).collect()
}

/// The whole document of `robc compile --emit json` (README.md, "Machine-readable output").
#[derive(Clone, Debug, Serialize)]
pub struct Compile {
    /// The robc version that wrote it.
    pub robc: &'static str,
    /// The derivation's fields, at the top level.
    #[serde(flatten)]
    pub derivation: Derivation,
    /// The design's fields, at the top level.
    #[serde(flatten)]
    pub synthesis: Synthesis,
    /// The continuous-time certificate.
    pub verification: Verification,
    /// The sampled-data certificate.
    pub sampled: Sampled,
    /// One entry per scenario that declares actuator limits.
    pub limits: Vec<ScenarioLimits>,
}

/// The derivation's fields of `robc compile --emit json` (method.md sections 3 and 7),
/// merged into the top level of the document. "symbolic" strings keep the constants as
/// named symbols; "numeric" strings have them substituted; "nominal" numbers are at the
/// nominal q.
#[derive(Clone, Debug, Serialize)]
pub struct Derivation {
    /// The model's name.
    pub model: String,
    /// The plant order.
    pub n: usize,
    /// The reference order.
    pub r: usize,
    /// The states' names, in declaration order.
    pub states: Vec<String>,
    /// The uncertain parameters, in declaration order.
    pub uncertain: Vec<Uncertain>,
    /// The open loop det(sI - A), s^n first.
    pub open_loop: Forms<Vec<String>, Vec<f64>>,
    /// A**, row by row (rows s^N .. s^0; columns 1, f_1 .. f_N).
    pub a_star_star: Forms<Vec<Vec<String>>, Vec<Vec<f64>>>,
    /// The linearised plant, constants substituted.
    pub linear_model: LinearModel,
}

/// One uncertain parameter's interval and nominal value (nearest f64s of the exact ones).
#[derive(Clone, Debug, Serialize)]
pub struct Uncertain {
    /// The name in the spec.
    pub name: String,
    /// The lower end.
    pub min: f64,
    /// The upper end.
    pub max: f64,
    /// The nominal value.
    pub nominal: f64,
}

/// One derived quantity in its three forms.
#[derive(Clone, Debug, Serialize)]
pub struct Forms<S, N> {
    /// Printed with the constants as named symbols.
    pub symbolic: S,
    /// Printed with the constants substituted.
    pub numeric: S,
    /// Evaluated at the nominal q.
    pub nominal: N,
}

/// The linearised plant x' = A x + b u, y = c x, printed with the constants substituted.
#[derive(Clone, Debug, Serialize)]
pub struct LinearModel {
    /// A, row by row.
    #[serde(rename = "A")]
    pub a: Vec<Vec<String>>,
    /// b.
    pub b: Vec<String>,
    /// c.
    pub c: Vec<String>,
}

/// The design's fields of `robc compile --emit json` (method.md sections 4, 5 and 8), merged
/// into the top level of the document.
#[derive(Clone, Debug, Serialize)]
pub struct Synthesis {
    /// T, row by row, as f64.
    pub t: Vec<Vec<f64>>,
    /// The columns of A** T that form the staircase.
    pub staircase_columns: Vec<usize>,
    /// The degree of the staircase's core.
    pub core_degree: usize,
    /// Per step, the admissible eps intervals (lo, hi); hi is null when unbounded.
    pub eps_regions: Vec<Vec<(f64, Option<f64>)>>,
    /// The chosen eps of each step.
    pub eps: Vec<f64>,
    /// How each eps was chosen.
    pub eps_rules: Vec<String>,
    /// The gains f: integral gains first, then state gains.
    pub gains: Vec<f64>,
    /// The exact rationals of the gains when the design knows them (null otherwise): the
    /// floats in `gains` are their nearest f64s.
    pub gains_exact: Option<Vec<String>>,
    /// The control law u = ... in the spec's names.
    pub control_law: String,
    /// The grid estimate of the worst spectral abscissa and where.
    pub margin: Margin,
    /// What the limit-aware eps search did; absent when it did not run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub limit_search: Option<String>,
}

/// The design's margin: the worst spectral abscissa over the grid, and where.
#[derive(Clone, Debug, Serialize)]
pub struct Margin {
    /// The largest real part of a closed-loop eigenvalue on the grid.
    pub worst_spectral_abscissa: f64,
    /// Where.
    pub at: Point,
}

/// The "verification" object of `robc compile --emit json` (method.md section 6): the
/// eigenvalue sweep's worst points and the interval proof.
#[derive(Clone, Debug, Serialize)]
pub struct Verification {
    /// Whether the interval proof succeeded: the closed loop is Hurwitz for every q in Q.
    pub certified: bool,
    /// The largest real part of a closed-loop eigenvalue over the grid.
    pub worst_spectral_abscissa: f64,
    /// Where it is attained.
    pub worst_at: Point,
    /// The smallest damping ratio over the grid.
    pub min_damping_ratio: f64,
    /// Where it is attained.
    pub damping_at: Point,
    /// The size of the grid swept.
    pub grid_points: usize,
    /// What the interval proof found.
    pub proof: VerificationProof,
}

/// The outcome of the interval proof over Q, tagged by `result`.
#[derive(Clone, Debug, Serialize)]
#[serde(tag = "result", rename_all = "lowercase")]
pub enum VerificationProof {
    /// Hurwitz on every box of a subdivision of Q.
    Proven {
        /// `lienard-chipart-symbolic` or `kharitonov`.
        method: &'static str,
        /// How many boxes the subdivision has.
        boxes: usize,
    },
    /// A closed-loop eigenvalue in the closed right half plane at `at`.
    Counterexample {
        /// The point of Q.
        at: Point,
        /// The spectral abscissa there.
        abscissa: f64,
        /// `exact Routh test` or `interval Routh test`.
        confirmed_by: &'static str,
    },
    /// Not decided within the limits.
    Undecided {
        /// Where the proof stopped.
        at: Point,
        /// Why.
        reason: String,
    },
}

/// The "sampled" object of `robc compile --emit json` (method.md section 6a): the
/// sampled-data certificate at the declared rate and the largest certified period (every
/// time in seconds; null where the spec declares no rate or nothing was found).
#[derive(Clone, Debug, Serialize)]
pub struct Sampled {
    /// The declared sample period.
    pub period: Option<f64>,
    /// The declared delay in samples (0 without a rate).
    pub delay: usize,
    /// Whether the sampled loop is proven Schur stable on Q at the declared rate.
    pub certified: Option<bool>,
    /// The worst discrete spectral radius over Q, at the declared period or, without a
    /// rate, at the largest certified period.
    pub worst_spectral_radius: Option<f64>,
    /// Where that radius is attained.
    pub worst_at: Option<Point>,
    /// The largest period at which the proof holds, at `delay`.
    pub max_certified_period: Option<f64>,
    /// The first period the screening grid finds unstable.
    pub unstable_period: Option<f64>,
    /// The proof at the declared period.
    pub proof: Option<SampledProof>,
}

/// The outcome of the sampled-data proof at the declared period, tagged by `result`.
#[derive(Clone, Debug, Serialize)]
#[serde(tag = "result", rename_all = "lowercase")]
pub enum SampledProof {
    /// Proven on a subdivision of Q.
    Proven {
        /// How many boxes the subdivision has.
        boxes: usize,
    },
    /// The loop diverges at `at`.
    Counterexample {
        /// The point of Q.
        at: Point,
        /// The discrete spectral radius there (>= 1).
        radius: f64,
    },
    /// Not decided within the limits.
    Undecided {
        /// Where the proof stopped.
        at: Point,
        /// Why.
        reason: String,
    },
}

/// One limited scenario in the "limits" array of `robc compile --emit json`.
#[derive(Clone, Debug, Serialize)]
pub struct ScenarioLimits {
    /// The scenario's name.
    pub scenario: String,
    /// Whether every run keeps every limited state strictly inside its bounds.
    pub within: bool,
    /// One entry per run and limited state.
    pub runs: Vec<LimitRun>,
}

/// One run's peaks against one limited state's bounds, in SI units of the state (an
/// absent bound is null).
#[derive(Clone, Debug, Serialize)]
pub struct LimitRun {
    /// The run's label (`CLa=1.5`).
    pub run: String,
    /// The limited state's name.
    pub state: String,
    /// Peak |x| of the unlimited response.
    pub peak: f64,
    /// The position bound on the side of the peak.
    pub bound: f64,
    /// Peak |dx/dt|.
    pub peak_rate: f64,
    /// The rate bound.
    pub rate_bound: f64,
    /// Whether both peaks stay strictly inside their bounds.
    pub within: bool,
}

/// The one document a `--message-format json` run of the command line prints on stdout
/// (README.md, "Machine-readable output"), whichever stage stopped it.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Run {
    /// The process's exit code.
    pub exit_code: i32,
    /// Every diagnostic of the run, in order.
    pub diagnostics: Vec<Diagnostic>,
    /// Problems without a code (I/O, usage).
    pub errors: Vec<String>,
    /// The files written.
    pub files: Vec<String>,
    /// What the command produced, by kind: text (a report, a CSV) or a JSON document.
    pub outputs: BTreeMap<String, serde_json::Value>,
}

/// One diagnostic of `--message-format json` and of the playground: code, message,
/// labels (byte spans plus their positions), notes and help. Its text is escaped as the
/// terminal rendering is (`robc::diag::escape`). A position is a 1-based line and column
/// ([`crate::diag::render::LineCol`]) on the command line; the playground's also carry the
/// UTF-16 offset its editor needs (`robc::diag::render::view_with`).
#[derive(Clone, Debug, Serialize)]
pub struct Diagnostic<P = crate::diag::render::LineCol> {
    /// The file's name as the run was given it ("" for a problem with no source).
    pub file: String,
    /// Error, warning or note.
    pub severity: crate::diag::Severity,
    /// The registered code (E0001...).
    pub code: &'static str,
    /// The registry's one-line title of the code ("" when unregistered).
    pub title: &'static str,
    /// The message.
    pub message: String,
    /// The places in the source, in the order the stage attached them.
    pub labels: Vec<Label<P>>,
    /// Notes.
    pub notes: Vec<String>,
    /// How to fix it.
    pub help: Option<String>,
}

/// A place in the source a [`Diagnostic`] points at.
#[derive(Clone, Debug, Serialize)]
pub struct Label<P = crate::diag::render::LineCol> {
    /// Whether it is the diagnostic's primary place.
    pub primary: bool,
    /// What is there.
    pub message: String,
    /// The byte offset where it starts.
    pub start: u32,
    /// The byte offset where it ends (exclusive).
    pub end: u32,
    /// The position of `start`.
    pub start_pos: P,
    /// The position of `end`.
    pub end_pos: P,
}

/// A view as the JSON value the documents embed. Views hold strings, numbers, options,
/// vectors and string-keyed maps, which always serialise.
pub fn to_value<T: Serialize>(view: &T) -> serde_json::Value {
    serde_json::to_value(view).unwrap_or(serde_json::Value::Null)
}
