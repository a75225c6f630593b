//! The JSON the playground receives: what `compile` and `simulate` return. Every field after
//! the diagnostics is a slot that is `null` until the stage that fills it has run; the page
//! renders whatever slots are present. Documented field by field in `wasm/README.md`.

use crate::position::Position;
use serde::Serialize;

/// The result of `compile(source)`.
#[derive(Debug, Default, Serialize)]
pub struct CompileResult {
    pub robc_version: &'static str,
    /// True when no diagnostic is an error.
    pub ok: bool,
    /// The stages that ran to completion, in pipeline order (`"check"`, `"derive"`,
    /// `"synth"`, `"verify"`, `"codegen"`).
    pub stages: Vec<&'static str>,
    /// Stages this build does not run yet (the page says so instead of an empty view).
    pub pending_stages: Vec<&'static str>,
    pub diagnostics: Vec<Diag>,
    /// The diagnostics as the command line prints them (plain text, no colour).
    pub rendered: String,
    /// The checked model: names, intervals, order, scenarios (from `robc::check`).
    pub model: Option<ModelSummary>,
    /// A**, T and A* (method.md sections 3 and 4).
    pub derivation: Option<Derivation>,
    /// The admissible eps region of each step and the value chosen (method.md section 5).
    pub eps_regions: Option<Vec<EpsRegion>>,
    /// The gain vector f and the control law (method.md section 5).
    pub gains: Option<Gains>,
    /// The independent check of the closed loop (method.md section 6).
    pub verification: Option<Verification>,
    /// Generated Rust sources.
    pub generated: Option<Vec<GeneratedFile>>,
}

/// One diagnostic: the command line's `--message-format json` diagnostic
/// (`robc::view::Diagnostic`), whose positions also carry the editor's UTF-16 offsets.
pub type Diag = robc::view::Diagnostic<Position>;

/// One bundled example of the playground's menu (fields in the order they print).
#[derive(Debug, Serialize)]
pub struct Example {
    /// Its file name under examples/.
    pub file: &'static str,
    /// The name the menu shows.
    pub name: &'static str,
    /// The spec's text.
    pub source: &'static str,
}

/// What the front end established about the spec.
#[derive(Debug, Serialize)]
pub struct ModelSummary {
    pub name: String,
    pub title: Option<String>,
    /// `"nonlinear"`, `"linear"` or `"nonlinear+linear"`.
    pub form: &'static str,
    pub consts: Vec<Quantity>,
    /// The uncertain parameters; their intervals form the box Q.
    pub params: Vec<Param>,
    pub states: Vec<SignalInfo>,
    pub input: SignalInfo,
    pub disturbances: Vec<SignalInfo>,
    pub output: String,
    /// The reference order r.
    pub order: u32,
    /// N = n + r, the augmented order.
    pub augmented_order: usize,
    /// True when the design fixes T.
    pub t_given: bool,
    /// How the epsilons are chosen, in words.
    pub epsilon: String,
    pub scenarios: Vec<ScenarioInfo>,
}

#[derive(Debug, Serialize)]
pub struct Quantity {
    pub name: String,
    pub value: f64,
    pub unit: Option<String>,
    pub description: Option<String>,
}

#[derive(Debug, Serialize)]
pub struct Param {
    pub name: String,
    pub min: f64,
    pub max: f64,
    pub nominal: f64,
    pub unit: Option<String>,
    pub description: Option<String>,
}

#[derive(Debug, Serialize)]
pub struct SignalInfo {
    pub name: String,
    pub unit: Option<String>,
    pub description: Option<String>,
}

#[derive(Debug, Serialize)]
pub struct ScenarioInfo {
    pub name: String,
    pub title: Option<String>,
    /// Seconds.
    pub duration: f64,
    /// Output sample interval, seconds.
    pub step: f64,
}

/// A matrix for display: entries as printed text, rows and columns labelled.
#[derive(Debug, Serialize)]
pub struct MatrixView {
    pub row_labels: Vec<String>,
    pub col_labels: Vec<String>,
    /// Symbolic (or exact) entries, `rows x cols`.
    pub entries: Vec<Vec<String>>,
    /// The same entries evaluated numerically with the constants (parameters kept), if
    /// different from `entries`.
    pub numeric: Option<Vec<Vec<String>>>,
}

#[derive(Debug, Serialize)]
pub struct Derivation {
    pub a_star_star: MatrixView,
    pub t: Option<MatrixView>,
    pub a_star: Option<MatrixView>,
    /// Continuity on Q and other remarks, one sentence each.
    pub notes: Vec<String>,
}

/// The admissible set E_k of one step: a union of open intervals.
#[derive(Debug, Serialize)]
pub struct EpsRegion {
    pub step: u32,
    pub intervals: Vec<Interval>,
    /// The region as robc prints it, e.g. `(0, 0.1246398) U (1.1560112, 1.9)`.
    pub text: String,
    pub chosen: Option<f64>,
    /// Where over Q the binding end is attained, e.g. `CLa = 1.5`.
    pub worst_case: Option<String>,
}

/// An open interval; `hi: null` is +infinity.
#[derive(Debug, Serialize)]
pub struct Interval {
    pub lo: f64,
    pub hi: Option<f64>,
}

#[derive(Debug, Serialize)]
pub struct Gains {
    /// What each gain multiplies: the r integrals of e first, then the states.
    pub labels: Vec<String>,
    pub values: Vec<f64>,
    /// The control law in words, e.g. `u = 4450 * int e dt + 2250 alpha + 0 q - 300 de`.
    pub law: String,
}

#[derive(Debug, Serialize)]
pub struct Verification {
    /// `"certified"`, `"counterexample"` or `"undecided"`.
    pub status: &'static str,
    pub summary: String,
    /// Worst-case spectral abscissa over the grid of Q.
    pub spectral_abscissa: Option<f64>,
    /// Worst-case damping ratio over the grid of Q.
    pub damping: Option<f64>,
    /// The q attaining the worst case (or the counterexample).
    pub worst_q: Option<Vec<NamedValue>>,
    pub details: Vec<String>,
}

#[derive(Debug, Serialize)]
pub struct NamedValue {
    pub name: String,
    pub value: f64,
}

#[derive(Debug, Serialize)]
pub struct GeneratedFile {
    pub file_name: String,
    pub code: String,
}

/// The result of `simulate(source, scenario)`.
#[derive(Debug, Default, Serialize)]
pub struct SimulateResult {
    pub robc_version: &'static str,
    pub ok: bool,
    pub diagnostics: Vec<Diag>,
    pub rendered: String,
    /// A problem that is not in the source: unknown scenario, simulation not available.
    pub error: Option<String>,
    /// The scenario that ran.
    pub scenario: Option<ScenarioInfo>,
    /// One run per uncertain value of the scenario (`run CLa at min, nominal, max`).
    pub runs: Vec<SimRun>,
}

#[derive(Debug, Serialize)]
pub struct SimRun {
    /// E.g. `CLa = 1.5 (min)`.
    pub label: String,
    pub params: Vec<NamedValue>,
    /// Sample times, seconds.
    pub t: Vec<f64>,
    pub signals: Vec<Trace>,
    /// The number of samples before decimation for display (equal to `t.len()` when none).
    pub samples: usize,
}

#[derive(Debug, Serialize)]
pub struct Trace {
    pub name: String,
    pub unit: Option<String>,
    /// Signals with the same panel share one plot (e.g. `alpha` and its reference).
    pub panel: String,
    /// `"reference"` draws dashed.
    pub style: Option<&'static str>,
    pub values: Vec<f64>,
}
