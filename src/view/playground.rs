//! The playground's documents (issue 15 item 4): what the wasm crate's `compile` and
//! `simulate` return to the page, as typed `Serialize` structs, and their construction from
//! the pipeline's results, so that the wasm crate holds only its bindings. Every field after
//! the diagnostics is a slot that is `null` until the stage that fills it has run; the page
//! renders whatever slots are present. Documented field by field in `wasm/README.md`.
//!
//! The page's sections differ in shape from `robc compile --emit json` ([`super::Compile`]):
//! they are for reading (matrices as printed text with row and column labels, the eps
//! regions with their binding point in words), not for machines.

use super::Diagnostic;
use crate::cas::{Matrix, Poly, Rational, Style};
use crate::derive;
use crate::diag::render::line_col;
use crate::ir::{EpsChoice, Scenario, Spec, Variable};
use crate::pipeline::Outcome;
use crate::sim::{Channel, Trace as SimTrace};
use crate::synth::Design;
use crate::verify::{Certificate, Proof};
use serde::Serialize;

/// One point in the source, in every unit the page uses: the 1-based line and column of
/// [`line_col`] for people, plus the UTF-16 offset for the editor, whose documents are
/// JavaScript strings.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Position {
    /// Byte offset into the UTF-8 source.
    pub offset: usize,
    /// Offset in UTF-16 code units (CodeMirror's document positions).
    pub utf16: usize,
    /// 1-based line.
    pub line: usize,
    /// 1-based column, counted in Unicode scalar values.
    pub column: usize,
}

/// The position of a byte offset. Offsets past the end are clamped to the end, and offsets
/// inside a multi-byte character to its start, so a slightly wrong span from a stage can
/// never make the page fail.
pub fn position(source: &str, offset: usize) -> Position {
    let mut offset = offset.min(source.len());
    while !source.is_char_boundary(offset) {
        offset -= 1;
    }
    let lc = line_col(source, offset);
    Position {
        offset,
        utf16: source[..offset].encode_utf16().count(),
        line: lc.line,
        column: lc.column,
    }
}

/// One diagnostic: the command line's `--message-format json` diagnostic
/// ([`super::Diagnostic`]), whose positions also carry the editor's UTF-16 offsets.
pub type Diag = Diagnostic<Position>;

/// The diagnostics for the page, and as the command line renders them (plain text).
pub fn diagnostics(
    file_name: &str,
    source: &str,
    diagnostics: &[crate::diag::Diagnostic],
) -> (Vec<Diag>, String) {
    (
        crate::diag::render::view_with(file_name, source, diagnostics, position),
        crate::diag::render::plain(file_name, source, diagnostics),
    )
}

/// The result of `compile(source)`.
#[derive(Debug, Default, Serialize)]
pub struct CompileResult {
    /// The robc version that produced it.
    pub robc_version: &'static str,
    /// True when no diagnostic is an error.
    pub ok: bool,
    /// The stages that ran to completion, in pipeline order (`"check"`, `"derive"`,
    /// `"synth"`, `"verify"`, `"codegen"`).
    pub stages: Vec<&'static str>,
    /// Stages this build does not run yet (the page says so instead of an empty view).
    pub pending_stages: Vec<&'static str>,
    /// Every diagnostic of the stages that ran.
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
    /// The model's name.
    pub name: String,
    /// Its title, if the spec gives one.
    pub title: Option<String>,
    /// `"nonlinear"`, `"linear"` or `"nonlinear+linear"`.
    pub form: &'static str,
    /// The named constants.
    pub consts: Vec<Quantity>,
    /// The uncertain parameters; their intervals form the box Q.
    pub params: Vec<Param>,
    /// The states, in declaration order.
    pub states: Vec<SignalInfo>,
    /// The control input.
    pub input: SignalInfo,
    /// The disturbances.
    pub disturbances: Vec<SignalInfo>,
    /// The tracked output's name.
    pub output: String,
    /// The reference order r.
    pub order: u32,
    /// N = n + r, the augmented order.
    pub augmented_order: usize,
    /// True when the design fixes T.
    pub t_given: bool,
    /// How the epsilons are chosen, in words.
    pub epsilon: String,
    /// The scenarios, in declaration order.
    pub scenarios: Vec<ScenarioInfo>,
}

/// A named constant with its value (nearest f64 of the exact one).
#[derive(Debug, Serialize)]
pub struct Quantity {
    /// The name in the spec.
    pub name: String,
    /// The value.
    pub value: f64,
    /// Its unit, if declared.
    pub unit: Option<String>,
    /// Its description, if declared.
    pub description: Option<String>,
}

/// An uncertain parameter's interval and nominal value (nearest f64s of the exact ones).
#[derive(Debug, Serialize)]
pub struct Param {
    /// The name in the spec.
    pub name: String,
    /// The lower end.
    pub min: f64,
    /// The upper end.
    pub max: f64,
    /// The nominal value.
    pub nominal: f64,
    /// Its unit, if declared.
    pub unit: Option<String>,
    /// Its description, if declared.
    pub description: Option<String>,
}

/// A declared state, input or disturbance.
#[derive(Debug, Serialize)]
pub struct SignalInfo {
    /// The name in the spec.
    pub name: String,
    /// Its unit, if declared.
    pub unit: Option<String>,
    /// Its description, if declared.
    pub description: Option<String>,
}

/// A scenario's name and timing.
#[derive(Debug, Serialize)]
pub struct ScenarioInfo {
    /// The name in the spec.
    pub name: String,
    /// Its title, if declared.
    pub title: Option<String>,
    /// Seconds.
    pub duration: f64,
    /// Output sample interval, seconds.
    pub step: f64,
}

/// A matrix for display: entries as printed text, rows and columns labelled.
#[derive(Debug, Serialize)]
pub struct MatrixView {
    /// One label per row.
    pub row_labels: Vec<String>,
    /// One label per column.
    pub col_labels: Vec<String>,
    /// Symbolic (or exact) entries, `rows x cols`.
    pub entries: Vec<Vec<String>>,
    /// The same entries evaluated numerically with the constants (parameters kept), if
    /// different from `entries`.
    pub numeric: Option<Vec<Vec<String>>>,
}

/// The derivation view: A** (method.md section 3), then T and where A* sits in A** T
/// (section 4) once the design has run.
#[derive(Debug, Serialize)]
pub struct Derivation {
    /// A**, rows s^N .. s^0, columns 1, f_1 .. f_N.
    pub a_star_star: MatrixView,
    /// T, once the design has run.
    pub t: Option<MatrixView>,
    /// A*, when shown.
    pub a_star: Option<MatrixView>,
    /// Continuity on Q and other remarks, one sentence each.
    pub notes: Vec<String>,
}

/// The admissible set E_k of one step: a union of open intervals.
#[derive(Debug, Serialize)]
pub struct EpsRegion {
    /// The step, 1-based.
    pub step: u32,
    /// The open intervals.
    pub intervals: Vec<Interval>,
    /// The region as robc prints it, e.g. `(0, 0.1246398) U (1.1560112, 1.9)`.
    pub text: String,
    /// The eps chosen.
    pub chosen: Option<f64>,
    /// Where over Q the binding end is attained, e.g. `CLa = 1.5`.
    pub worst_case: Option<String>,
}

/// An open interval; `hi: null` is +infinity.
#[derive(Debug, Serialize)]
pub struct Interval {
    /// The lower end.
    pub lo: f64,
    /// The upper end; `None` for +infinity.
    pub hi: Option<f64>,
}

/// The gains f and the control law.
#[derive(Debug, Serialize)]
pub struct Gains {
    /// What each gain multiplies: the r integrals of e first, then the states.
    pub labels: Vec<String>,
    /// The gains, in the order of `labels`.
    pub values: Vec<f64>,
    /// The control law in words, e.g. `u = 4450 * int e dt + 2250 alpha + 0 q - 300 de`.
    pub law: String,
}

/// The certificate of the independent verification.
#[derive(Debug, Serialize)]
pub struct Verification {
    /// `"certified"`, `"counterexample"` or `"undecided"`.
    pub status: &'static str,
    /// The certificate's first line.
    pub summary: String,
    /// Worst-case spectral abscissa over the grid of Q.
    pub spectral_abscissa: Option<f64>,
    /// Worst-case damping ratio over the grid of Q.
    pub damping: Option<f64>,
    /// The q attaining the worst case (or the counterexample).
    pub worst_q: Option<Vec<NamedValue>>,
    /// The certificate's other lines.
    pub details: Vec<String>,
}

/// A parameter's name with a value.
#[derive(Debug, Serialize)]
pub struct NamedValue {
    /// The parameter's name.
    pub name: String,
    /// Its value.
    pub value: f64,
}

/// One generated Rust file.
#[derive(Debug, Serialize)]
pub struct GeneratedFile {
    /// Its name, relative to the output directory.
    pub file_name: String,
    /// The Rust source.
    pub code: String,
}

/// The result of `simulate(source, scenario)`.
#[derive(Debug, Default, Serialize)]
pub struct SimulateResult {
    /// The robc version that produced it.
    pub robc_version: &'static str,
    /// True when the simulation ran and no diagnostic is an error.
    pub ok: bool,
    /// Every diagnostic of the check and the simulation.
    pub diagnostics: Vec<Diag>,
    /// The diagnostics as the command line prints them.
    pub rendered: String,
    /// A problem that is not in the source: unknown scenario, simulation not available.
    pub error: Option<String>,
    /// The scenario that ran.
    pub scenario: Option<ScenarioInfo>,
    /// One run per uncertain value of the scenario (`run CLa at min, nominal, max`).
    pub runs: Vec<SimRun>,
}

/// One run of a scenario, thinned for the page.
#[derive(Debug, Serialize)]
pub struct SimRun {
    /// E.g. `CLa = 1.5 (min)`.
    pub label: String,
    /// The parameters of the run.
    pub params: Vec<NamedValue>,
    /// Sample times, seconds.
    pub t: Vec<f64>,
    /// One trace per plotted signal.
    pub signals: Vec<Trace>,
    /// The number of samples before decimation for display (equal to `t.len()` when none).
    pub samples: usize,
}

/// One plotted signal.
#[derive(Debug, Serialize)]
pub struct Trace {
    /// The signal's name.
    pub name: String,
    /// Its unit, if declared.
    pub unit: Option<String>,
    /// Signals with the same panel share one plot (e.g. `alpha` and its reference).
    pub panel: String,
    /// `"reference"` draws dashed.
    pub style: Option<&'static str>,
    /// The samples, at the run's `t`.
    pub values: Vec<f64>,
}

/// The page's compile document from a pipeline run: one slot per stage that completed, the
/// diagnostics with editor positions and as rendered text. `pending_stages` are the stages
/// this build does not run.
pub fn compile_result(
    outcome: Outcome,
    version: &'static str,
    pending_stages: &[&'static str],
) -> CompileResult {
    let mut result = CompileResult {
        robc_version: version,
        pending_stages: pending_stages.to_vec(),
        stages: outcome.completed.iter().map(|s| s.name()).collect(),
        ok: outcome.is_ok(),
        ..CompileResult::default()
    };
    if let Some(spec) = &outcome.spec {
        result.model = Some(model_summary(spec));
    }
    if let Some(derivation) = &outcome.derivation {
        let mut view = derivation_view(derivation);
        if let Some(design) = &outcome.design {
            add_staircase(&mut view, design);
            result.eps_regions = Some(eps_regions(design));
            result.gains = Some(gains(design));
        }
        result.derivation = Some(view);
    }
    if let Some(certificate) = &outcome.certificate {
        result.verification = Some(verification(certificate));
    }
    (result.diagnostics, result.rendered) =
        diagnostics(&outcome.file_name, &outcome.source, &outcome.diagnostics);
    if let Some(generated) = outcome.generated {
        result.generated = Some(
            generated
                .files
                .into_iter()
                .map(|f| GeneratedFile {
                    file_name: f.path,
                    code: f.contents,
                })
                .collect(),
        );
    }
    result
}

fn signal(s: &Variable) -> SignalInfo {
    SignalInfo {
        name: s.name.clone(),
        unit: s.unit.clone(),
        description: s.description.clone(),
    }
}

/// A scenario's name and timing for the page.
pub fn scenario_info(s: &Scenario) -> ScenarioInfo {
    ScenarioInfo {
        name: s.name.clone(),
        title: s.title.clone(),
        duration: s.duration,
        step: s.step,
    }
}

/// Summarises names, intervals, the order and the design options. Exact rationals become
/// their nearest f64 (an absurdly large one infinity, which JSON shows as null).
pub fn model_summary(spec: &Spec) -> ModelSummary {
    let m = &spec.model;
    let form = match (&m.nonlinear, &m.linear) {
        (Some(_), Some(_)) => "nonlinear+linear",
        (None, Some(_)) => "linear",
        _ => "nonlinear",
    };
    let epsilon = match &spec.design.epsilon {
        EpsChoice::Optimise => "optimised: maximise the worst-case decay rate over Q".to_string(),
        EpsChoice::Explicit(values) => {
            let v: Vec<String> = values.iter().map(|(e, _)| e.to_f64().to_string()).collect();
            format!("explicit [{}]", v.join(", "))
        }
        EpsChoice::Fraction(theta, _) => {
            format!("fraction {theta} of each admissible upper bound")
        }
    };
    ModelSummary {
        name: m.name.clone(),
        title: m.title.clone(),
        form,
        consts: m
            .consts
            .iter()
            .map(|c| Quantity {
                name: c.name.clone(),
                value: c.value.to_f64(),
                unit: c.unit.clone(),
                description: c.description.clone(),
            })
            .collect(),
        params: m
            .params
            .iter()
            .map(|p| Param {
                name: p.name.clone(),
                min: p.min.to_f64(),
                max: p.max.to_f64(),
                nominal: p.nominal.to_f64(),
                unit: p.unit.clone(),
                description: p.description.clone(),
            })
            .collect(),
        states: m.states.iter().map(signal).collect(),
        input: signal(&m.input),
        disturbances: m.disturbances.iter().map(signal).collect(),
        output: m.output.name.clone(),
        order: spec.design.order,
        augmented_order: m.states.len() + spec.design.order as usize,
        t_given: spec.design.t.is_some(),
        epsilon,
        scenarios: spec.scenarios.iter().map(scenario_info).collect(),
    }
}
/// A** (method.md section 3) with rows s^N .. s^0 and columns 1, f_1 .. f_N, symbolic (the
/// constants as names) and numeric (the constants substituted, the parameters kept).
pub fn derivation_view(d: &derive::Derivation) -> Derivation {
    let big_n = d.big_n();
    let print = |m: &Matrix<Poly>, entry: &dyn Fn(&Poly) -> String| -> Vec<Vec<String>> {
        (0..m.rows)
            .map(|i| m.row(i).iter().map(entry).collect())
            .collect()
    };
    let exact = |p: &Poly| d.print(p, Style::Plain);
    let decimal = |p: &Poly| decimal(d, p);
    let mut col_labels = vec!["1".to_string()];
    col_labels.extend((1..=d.r).map(|i| {
        let k = d.r - i + 1;
        let integral = if k == 1 {
            "int e".to_string()
        } else {
            format!("int^{k} e")
        };
        format!("f{i} ({integral})")
    }));
    col_labels.extend(
        d.states
            .iter()
            .enumerate()
            .map(|(k, s)| format!("f{} ({s})", d.r + k + 1)),
    );
    Derivation {
        a_star_star: MatrixView {
            row_labels: (0..=big_n).rev().map(|p| format!("s^{p}")).collect(),
            col_labels,
            entries: print(&d.symbolic.a_star_star, &exact),
            numeric: Some(print(&d.numeric.a_star_star, &decimal)),
        },
        t: None,
        a_star: None,
        notes: vec![format!(
            "N = n + r = {} + {} = {big_n}; every entry of A** is continuous on Q (condition (i) of Theorem 1).",
            d.n, d.r
        )],
    }
}

/// A polynomial with its coefficients to 6 significant digits, as method.md section 7
/// prints A** (`0.27197*CLa + 20.5031`): highest degree first, then by the factors' names.
fn decimal(d: &derive::Derivation, p: &Poly) -> String {
    if p.is_zero() {
        return "0".to_string();
    }
    let mut terms: Vec<(i64, String, f64)> = p
        .terms()
        .iter()
        .map(|(m, c)| {
            let degree = m.iter().map(|&(_, e)| i64::from(e)).sum::<i64>();
            let factors = if m.is_empty() {
                String::new()
            } else {
                d.print(&Poly::term(m.clone(), Rational::from(1)), Style::Plain)
            };
            (-degree, factors, c.to_f64())
        })
        .collect();
    terms.sort_by(|a, b| (a.0, &a.1).cmp(&(b.0, &b.1)));
    let mut out = String::new();
    for (i, (_, factors, c)) in terms.iter().enumerate() {
        let magnitude = crate::numfmt::shortest6(c.abs());
        let term = match (factors.is_empty(), magnitude.as_str()) {
            (true, _) => magnitude,
            (false, "1") => factors.clone(),
            (false, _) => format!("{magnitude}*{factors}"),
        };
        let sign = match (i, *c < 0.0) {
            (0, true) => "-",
            (0, false) => "",
            (_, true) => " - ",
            (_, false) => " + ",
        };
        out.push_str(sign);
        out.push_str(&term);
    }
    out
}

fn named(names: &[String], values: &[f64]) -> Vec<NamedValue> {
    names
        .iter()
        .zip(values)
        .map(|(name, &value)| NamedValue {
            name: name.clone(),
            value,
        })
        .collect()
}

fn at(names: &[String], values: &[f64]) -> String {
    let parts: Vec<String> = named(names, values)
        .iter()
        .map(|v| format!("{} = {}", v.name, crate::numfmt::shortest6(v.value)))
        .collect();
    parts.join(", ")
}

/// Adds T (method.md section 4) and where A* sits in A**T to the derivation view.
pub fn add_staircase(view: &mut Derivation, design: &Design) {
    let st = &design.staircase;
    let cols = st.t.first().map_or(0, Vec::len);
    view.t = Some(MatrixView {
        row_labels: view.a_star_star.col_labels.clone(),
        col_labels: (1..=cols).map(|j| format!("t{j}")).collect(),
        entries: st
            .t
            .iter()
            .map(|row| row.iter().map(|x| x.to_string()).collect())
            .collect(),
        numeric: None,
    });
    let used: Vec<String> = st
        .staircase_columns()
        .iter()
        .map(|c| format!("t{}", c + 1))
        .collect();
    view.notes.push(format!(
        "T {}: A* is the columns {} of A**T (staircase order, core of degree {} last).",
        if st.given {
            "given in the spec and checked"
        } else {
            "found by the search"
        },
        used.join(", "),
        st.core_degree
    ));
}

/// The admissible region of every eps step and the value chosen (method.md section 5).
pub fn eps_regions(design: &Design) -> Vec<EpsRegion> {
    design
        .steps
        .iter()
        .enumerate()
        .map(|(k, step)| {
            let binding = step
                .region
                .intervals
                .iter()
                .find(|(lo, hi)| lo.value < step.eps && step.eps < hi.value)
                .and_then(|(_, hi)| hi.at.as_deref());
            EpsRegion {
                step: k as u32 + 1,
                intervals: step
                    .region
                    .intervals
                    .iter()
                    .map(|(lo, hi)| Interval {
                        lo: lo.value,
                        hi: hi.value.is_finite().then_some(hi.value),
                    })
                    .collect(),
                text: step.region.display(),
                chosen: Some(step.eps),
                worst_case: binding.map(|q| at(&design.param_names, q)),
            }
        })
        .collect()
}

/// The gains f and the control law (method.md sections 2 and 5).
pub fn gains(design: &Design) -> Gains {
    let r = design.order;
    let labels = (0..design.gains.len())
        .map(|i| {
            if i < r {
                match r - i {
                    1 => "int e".to_string(),
                    k => format!("int^{k} e"),
                }
            } else {
                design.states.get(i - r).cloned().unwrap_or_default()
            }
        })
        .collect();
    Gains {
        labels,
        values: design.gains.clone(),
        law: crate::synth::control_law(design),
    }
}

/// The certificate of the independent verification (method.md section 6).
pub fn verification(c: &Certificate) -> Verification {
    let status = match c.proof {
        Proof::Proven { .. } => "certified",
        Proof::Counterexample { .. } => "counterexample",
        Proof::Undecided { .. } => "undecided",
    };
    let report = crate::verify::report(c);
    let mut lines = report.lines().map(str::to_string);
    let summary = lines.next().unwrap_or_default();
    let worst_q = match &c.proof {
        Proof::Counterexample { q, .. } | Proof::Undecided { q, .. } => q.clone(),
        Proof::Proven { .. } => c.worst_at.clone(),
    };
    Verification {
        status,
        summary,
        spectral_abscissa: Some(c.worst_spectral_abscissa),
        damping: Some(c.min_damping_ratio),
        worst_q: Some(named(&c.param_names, &worst_q)),
        details: lines.collect(),
    }
}

/// Samples per run sent to the page (plots reduce further per pixel column).
pub const MAX_SAMPLES: usize = 4000;

/// Indices of the samples kept: every k-th, and always the last.
fn kept(len: usize) -> Vec<usize> {
    if len <= MAX_SAMPLES {
        return (0..len).collect();
    }
    let stride = len.div_ceil(MAX_SAMPLES - 1);
    let mut idx: Vec<usize> = (0..len).step_by(stride).collect();
    if idx.last() != Some(&(len - 1)) {
        idx.push(len - 1);
    }
    idx
}

fn page_trace(
    c: &Channel,
    panel: &str,
    style: Option<&'static str>,
    values: &[f64],
    idx: &[usize],
) -> Trace {
    Trace {
        name: c.name.clone(),
        unit: c.unit.clone(),
        panel: panel.to_string(),
        style,
        values: idx
            .iter()
            .map(|&k| values.get(k).copied().unwrap_or(f64::NAN))
            .collect(),
    }
}

/// Converts every run of a trace; `param_names` are the model's uncertain parameters in
/// declaration order (the order of `RunTrace::params`).
pub fn sim_runs(trace: &SimTrace, param_names: &[String]) -> Vec<SimRun> {
    trace
        .runs
        .iter()
        .map(|run| {
            let idx = kept(run.t.len());
            let out = &trace.output;
            // y = e + y_r holds whatever the output map is.
            let y: Vec<f64> = run
                .error
                .iter()
                .zip(&run.reference)
                .map(|(e, r)| e + r)
                .collect();
            let reference = Channel {
                name: format!("{}_ref", out.name),
                unit: out.unit.clone(),
            };
            let mut signals = vec![
                page_trace(out, &out.name, None, &y, &idx),
                page_trace(
                    &reference,
                    &out.name,
                    Some("reference"),
                    &run.reference,
                    &idx,
                ),
            ];
            for (i, c) in trace.states.iter().enumerate() {
                if Some(i) != trace.output_state {
                    signals.push(page_trace(c, &c.name, None, &run.states[i], &idx));
                }
            }
            let error = Channel {
                name: format!("e = {} - {}_ref", out.name, out.name),
                unit: out.unit.clone(),
            };
            signals.push(page_trace(
                &error,
                "tracking error e",
                None,
                &run.error,
                &idx,
            ));
            signals.push(page_trace(
                &trace.input,
                &trace.input.name,
                None,
                &run.input,
                &idx,
            ));
            if run.efficiency.iter().any(|&e| e != 1.0) {
                let eta = Channel {
                    name: format!("efficiency of {}", trace.input.name),
                    unit: None,
                };
                signals.push(page_trace(&eta, "efficiency", None, &run.efficiency, &idx));
            }
            for (j, c) in trace.disturbances.iter().enumerate() {
                if run.disturbances[j].iter().any(|&w| w != 0.0) {
                    signals.push(page_trace(c, &c.name, None, &run.disturbances[j], &idx));
                }
            }
            SimRun {
                label: run.label.clone(),
                params: param_names
                    .iter()
                    .zip(&run.params)
                    .map(|(name, &value)| NamedValue {
                        name: name.clone(),
                        value,
                    })
                    .collect(),
                t: idx.iter().map(|&k| run.t[k]).collect(),
                signals,
                samples: run.t.len(),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thinning_keeps_both_ends_and_the_bound() {
        for len in [0, 1, 2, MAX_SAMPLES, MAX_SAMPLES + 1, 10_001, 123_457] {
            let idx = kept(len);
            assert!(idx.len() <= MAX_SAMPLES, "{len}: {}", idx.len());
            if len > 0 {
                assert_eq!((idx[0], *idx.last().unwrap()), (0, len - 1));
            }
            assert!(idx.windows(2).all(|w| w[0] < w[1]));
        }
        assert_eq!(kept(MAX_SAMPLES).len(), MAX_SAMPLES);
    }

    #[test]
    fn lines_and_columns_are_one_based() {
        let src = "ab\ncd\n\nef";
        let lc = |k| (position(src, k).line, position(src, k).column);
        assert_eq!(lc(0), (1, 1));
        assert_eq!(lc(2), (1, 3));
        assert_eq!(lc(3), (2, 1));
        assert_eq!(lc(6), (3, 1));
        assert_eq!(lc(8), (4, 2));
    }

    #[test]
    fn utf16_counts_code_units_not_bytes() {
        // 'δ' is 2 bytes and 1 UTF-16 unit; '𝛼' is 4 bytes and 2 units.
        let p = position("δ𝛼x", 6);
        assert_eq!((p.utf16, p.column), (3, 3));
    }

    #[test]
    fn out_of_range_and_mid_char_offsets_are_clamped() {
        assert_eq!(position("δx", 1).offset, 0);
        assert_eq!(position("δx", 99).offset, 3);
    }

    proptest::proptest! {
        #[test]
        fn position_agrees_with_a_naive_scan(s in "[a-zδ𝛼\n ]{0,40}", k in 0usize..200) {
            let p = position(&s, k);
            let before = &s[..p.offset];
            proptest::prop_assert_eq!(p.line, before.matches('\n').count() + 1);
            let last_line = before.rsplit('\n').next().unwrap_or("");
            proptest::prop_assert_eq!(p.column, last_line.chars().count() + 1);
            proptest::prop_assert_eq!(p.utf16, before.encode_utf16().count());
        }
    }
}
