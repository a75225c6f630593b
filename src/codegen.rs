//! Rust code generation (issue 6): consumes the checked model ([`crate::ir::Spec`]) and a finished
//! design ([`DesignSummary`]: gains, eps regions, certificate) and produces one Rust module
//! per model ([`Generated`]), as source text that touches no files.
//!
//! Layout of the generated module (`<model>.rs`, meant for
//! `include!(concat!(env!("OUT_DIR"), "/robc/<model>.rs"))`):
//! - top level, `core` only (`no_std`): names and sizes, the gains as documented constants,
//!   the operating point and the [`Controller`](#controller) with its r integrator states;
//! - `pub mod plant` (needs `std` for the `f64` functions): the model's constants with their
//!   descriptions, the uncertain parameters, and `Model` with the plant's derivatives
//!   (nonlinear form when the spec has one, else the linear form) and its output, computing
//!   exactly what the in-process simulator computes (see `codegen/expr.rs`);
//! - `pub mod sim` (needs `std`): the simulator's numerical core (`src/sim/core.rs`
//!   verbatim, in a second file `robc_sim_core.rs` that the module `include!`s, shared by
//!   every model), every scenario of the spec, and a CSV writer that prints what
//!   `robc simulate` prints.
//!
//! How the text is written: every generated item (the header, each documented constant
//! group, the controller, the plant's constants, `Model` and each of its methods, the
//! Jacobian, and in `sim` the head, the scenario index, each scenario and the CSV header) has
//! its own emitter, a function `emit_*(w, ...)` that [`generate`] calls in order. Emitters
//! write through one `rust::Writer`, which owns the indentation (lines, blocks, documented
//! constants, arrays and signatures laid out like rustfmt); no emitter spells a column.
//! Fixed blocks (the controller, the helpers, the simulator's API) are templates the writer
//! indents.
//!
//! The controller implements method.md section 2's law
//! `u = u_op + sum_i f_i I^(r-i+1)[e] + sum_j f_(r+j) (x_j - x_op,j)`.
#![warn(missing_docs)]

pub(crate) mod expr;
pub(crate) mod rust;

use crate::diag::Diagnostic;
use crate::ir::{Model, Spec};
use crate::sim;
use rust::{Scope, Writer, f64_lit, str_lit};
use std::fmt::Write;

/// The simulator core, emitted verbatim into generated simulators.
const SIM_CORE: &str = include_str!("sim/core.rs");

/// What code generation needs from synthesis and verification (method.md sections 5, 6).
/// Built from `synth::Design` and `verify::Certificate` by [`DesignSummary::new`].
#[derive(Clone, Debug, PartialEq)]
pub struct DesignSummary {
    /// f = [f_1..f_r, f_(r+1)..f_(r+n)] in x~ coordinates: the r integral gains first (f_i
    /// multiplies `I^(r-i+1)[e]`), then one gain per state in declaration order.
    pub gains: Vec<f64>,
    /// The eps steps, step 1 first.
    pub eps: Vec<EpsStep>,
    /// How the gains were obtained and checked, in one line (e.g. the T used).
    pub provenance: String,
    /// True when the interval proof certified p(s, q, f) Hurwitz on all of Q.
    pub certified: bool,
    /// The certificate in words, starting with "certified" or "NOT certified" (printed into
    /// the docs).
    pub certificate: String,
    /// Worst closed-loop spectral abscissa over the verification grid, if computed.
    pub worst_spectral_abscissa: Option<f64>,
    /// The sampled-data certificate in words (issue 13), one line per statement; empty when
    /// not computed.
    pub sampled: String,
}

/// One eps step (method.md section 5): its admissible region over Q as open intervals
/// `(lo, hi)` (`None` for +inf) and the value chosen.
#[derive(Clone, Debug, PartialEq)]
pub struct EpsStep {
    /// The admissible open intervals.
    pub region: Vec<(f64, Option<f64>)>,
    /// The eps chosen.
    pub value: f64,
    /// Why this value (explicit, fraction rule, optimised).
    pub rule: String,
}

/// Generation options (the `robc::Config` setters map onto these).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Options {
    /// Emit `pub mod plant` (needs `std`).
    pub plant: bool,
    /// Emit `pub mod sim` (needs `std`; implies `plant`).
    pub simulator: bool,
}

impl Default for Options {
    fn default() -> Options {
        Options {
            plant: true,
            simulator: true,
        }
    }
}

/// One generated file: a path relative to the output directory and its contents.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GeneratedFile {
    /// Relative to the output directory.
    pub path: String,
    /// The Rust source.
    pub contents: String,
}

/// Everything generated for one spec.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Generated {
    /// The model's name (the module's file stem).
    pub model: String,
    /// The files: the model's module first, then the simulator core when it is emitted.
    pub files: Vec<GeneratedFile>,
}

impl DesignSummary {
    /// The summary of a synthesis result and its independent certificate.
    pub fn new(design: &crate::synth::Design, cert: &crate::verify::Certificate) -> DesignSummary {
        let st = &design.staircase;
        let provenance = format!(
            "{} T, staircase on its columns {:?}, core degree {}",
            if st.given {
                "the spec's fixed"
            } else {
                "robc's searched"
            },
            st.staircase_columns(),
            st.core_degree
        );
        DesignSummary {
            gains: design.gains.clone(),
            eps: design
                .steps
                .iter()
                .map(|s| EpsStep {
                    region: s
                        .region
                        .intervals
                        .iter()
                        .map(|(lo, hi)| (lo.value, hi.value.is_finite().then_some(hi.value)))
                        .collect(),
                    value: s.eps,
                    rule: s.rule.describe(),
                })
                .collect(),
            provenance,
            certified: cert.certified,
            certificate: crate::verify::report(cert).trim_end().replace('\n', "; "),
            worst_spectral_abscissa: Some(cert.worst_spectral_abscissa),
            sampled: String::new(),
        }
    }

    /// The summary with the sampled-data certificate's words (issue 13).
    pub fn with_sampled(self, c: &crate::verify::sampled::SampledCertificate) -> DesignSummary {
        // The report's lines as one sentence: a heading ending in ':' runs on, the
        // statements are separated by "; ".
        let mut sampled = String::new();
        for line in crate::verify::sampled::report(c).lines().map(str::trim) {
            if !sampled.is_empty() {
                sampled.push_str(if sampled.ends_with(':') { " " } else { "; " });
            }
            sampled.push_str(line);
        }
        DesignSummary { sampled, ..self }
    }
}

/// Generates the module for `spec` with `design`. `file_name` is the spec's path as the
/// header should show it. Pure: no file system, deterministic (same input, same bytes).
pub fn generate(
    spec: &Spec,
    design: &DesignSummary,
    options: &Options,
    file_name: &str,
) -> Result<Generated, Diagnostic> {
    let model = &spec.model;
    let n = model.states.len();
    let r = spec.design.order as usize;
    if design.gains.len() != n + r || design.gains.iter().any(|g| !g.is_finite()) {
        return Err(Diagnostic::error(
            "E0601",
            format!(
                "the design has {} gains, but code generation needs {} finite gains (r = {r} integral gains, then {n} state gains)",
                design.gains.len(),
                n + r
            ),
        )
        .with_primary(model.span, "this model"));
    }
    if let Some(c) = model.constant_outside_f64() {
        return Err(sim::constant_outside_f64(c, "generated as code"));
    }
    // The generated plant evaluates the model as written, like the simulator.
    if let Some(d) = sim::overflow_as_written(spec, &sim::nominal_and_corners(model)) {
        return Err(d);
    }
    let mut w = Writer::new();
    emit_header(&mut w, spec, file_name);
    emit_names(&mut w, spec);
    emit_gains(&mut w, design);
    emit_operating_point(&mut w, model);
    emit_sampling(&mut w, spec);
    emit_controller(&mut w);
    if options.plant || options.simulator {
        emit_plant(&mut w, model);
    }
    if options.simulator {
        scenarios::emit_simulator(&mut w, spec, design)?;
    }
    let stem = rust::module_file_stem(&model.name, &[scenarios::CORE_FILE]);
    let mut files = vec![GeneratedFile {
        path: format!("{stem}.rs"),
        contents: w.finish(),
    }];
    if options.simulator {
        files.push(GeneratedFile {
            path: scenarios::CORE_FILE.to_string(),
            contents: scenarios::core_file(),
        });
    }
    Ok(Generated {
        model: model.name.clone(),
        files,
    })
}

fn nominal(model: &Model) -> Vec<f64> {
    model.params.iter().map(|p| p.nominal.to_f64()).collect()
}

/// The file's header comment: where it comes from, how to include it, what model it is.
fn emit_header(w: &mut Writer, spec: &Spec, file_name: &str) {
    let m = &spec.model;
    w.line(&format!(
        "// @generated by robc {} from {file_name}",
        crate::VERSION
    ));
    w.doc(
        "//",
        &format!(
            "Do not edit: robc rewrites this file from the spec. Include it with \
             `include!(concat!(env!(\"OUT_DIR\"), \"/robc/{}.rs\"))`.",
            rust::module_file_stem(&m.name, &[scenarios::CORE_FILE])
        ),
    );
    w.line("//");
    let title = m
        .title
        .as_deref()
        .map(|t| format!(" ({t})"))
        .unwrap_or_default();
    w.doc(
        "//",
        &format!(
            "Model `{}`{title}: n = {} states, reference order r = {}, {} uncertain parameter(s).",
            m.name,
            m.states.len(),
            spec.design.order,
            m.params.len()
        ),
    );
    w.blank();
}

fn lits(v: &[f64]) -> Vec<String> {
    v.iter().map(|x| f64_lit(*x)).collect()
}

fn strs<'a>(v: impl IntoIterator<Item = &'a str>) -> Vec<String> {
    v.into_iter().map(str_lit).collect()
}

fn region_text(region: &[(f64, Option<f64>)]) -> String {
    if region.is_empty() {
        return "not computed".into();
    }
    region
        .iter()
        .map(|(lo, hi)| match hi {
            Some(h) => format!(
                "({}, {})",
                crate::numfmt::doc_number(*lo),
                crate::numfmt::doc_number(*h)
            ),
            None => format!("({}, inf)", crate::numfmt::doc_number(*lo)),
        })
        .collect::<Vec<_>>()
        .join(" U ")
}

/// The model's sizes and names.
fn emit_names(w: &mut Writer, spec: &Spec) {
    let m = &spec.model;
    let n = m.states.len();
    let r = spec.design.order as usize;
    let doc = "Number of plant states n (the length of x).";
    w.constant(doc, "N_STATES", "usize", &n.to_string());
    let doc = "Reference order r: the controller integrates the tracking error r times, so it \
               tracks every polynomial reference of degree below r with zero steady-state \
               error (method.md section 2).";
    w.constant(doc, "ORDER", "usize", &r.to_string());
    let names = strs(m.states.iter().map(|s| s.name.as_str()));
    let doc = "The states, in the order of the state vector x.";
    w.array_const(doc, "STATE_NAMES", "&str", &names);
    let doc = "The control input u.";
    w.constant(doc, "INPUT_NAME", "&str", &str_lit(&m.input.name));
    let doc = "The tracked output y.";
    w.constant(doc, "OUTPUT_NAME", "&str", &str_lit(&m.output.name));
    w.blank();
}

/// `GAINS`, with their provenance and certificate ([`gains_doc`]).
fn emit_gains(w: &mut Writer, design: &DesignSummary) {
    w.array_const(&gains_doc(design), "GAINS", "f64", &lits(&design.gains));
    w.blank();
}

/// The operating point at the nominal parameters, around which the controller works.
fn emit_operating_point(w: &mut Writer, m: &Model) {
    let q = nominal(m);
    let (x_op, u_op) = sim::operating_point(&sim::core::Math::STD, m, &q);
    let doc = "The operating point x_op at the nominal uncertain parameters: the law feeds \
               back x - x_op.";
    w.array_const(doc, "OPERATING_STATE", "f64", &lits(&x_op));
    let doc = "The input u_op at the operating point.";
    w.constant(doc, "OPERATING_INPUT", "f64", &f64_lit(u_op));
    w.blank();
}

/// The docs of `GAINS`: what each gain multiplies, then the design's provenance, its eps
/// steps, the certificate and the sampled operation.
fn gains_doc(design: &DesignSummary) -> String {
    let mut doc = format!(
        "The robust tracking gains f = [f_1..f_r | f_(r+1)..f_(r+n)] (method.md sections 2 \
         and 5): f_i multiplies `I^(r-i+1)[e]`, the (r-i+1)-fold integral of e = y - y_ref, then \
         one gain per state in the order of [`STATE_NAMES`].\n\nDesign: {}.\n",
        design.provenance
    );
    for (k, step) in design.eps.iter().enumerate() {
        let _ = write!(
            doc,
            "\neps_{}: admissible over Q: {}; chosen {} ({}).",
            k + 1,
            region_text(&step.region),
            crate::numfmt::doc_number(step.value),
            step.rule
        );
    }
    // The certificate's own words start with "certified" or "NOT certified".
    let _ = write!(
        doc,
        "\n\nCertificate (method.md section 6): {}.",
        design.certificate
    );
    if let Some(a) = design.worst_spectral_abscissa {
        let _ = write!(
            doc,
            " Worst closed-loop spectral abscissa over Q: {}.",
            crate::numfmt::doc_number(a)
        );
    }
    if !design.sampled.is_empty() {
        let _ = write!(doc, "\n\nSampled operation: {}.", design.sampled);
    }
    doc
}

/// How the controller runs (the spec's `controller { ... }`, issue 13): the sample period and
/// delay the sampled-data certificate covers, the command's limits and the anti-windup
/// choice that [`Controller::step`] applies.
fn emit_sampling(w: &mut Writer, spec: &Spec) {
    let c = spec.design.controller.as_ref();
    let (period, delay) = match c {
        Some(c) => (f64_lit(c.period), c.delay.to_string()),
        None => ("f64::NAN".to_string(), "0".to_string()),
    };
    w.constant(
        "The sample period h in seconds the sampled-data certificate covers (the spec's \
         `controller { rate ... }`): call [`Controller::step`] every h seconds with dt = h. \
         NaN when the spec declares no rate (the certificate is then for continuous time \
         only; the design's docs give the largest certified period).",
        "SAMPLE_PERIOD",
        "f64",
        &period,
    );
    w.constant(
        "The computation delay in samples the certificate covers: 0, the command computed \
         from the samples at t_k is applied at t_k; 1, it is applied at t_(k+1) (the caller \
         writes it at the next tick; the controller itself does not delay).",
        "DELAY_SAMPLES",
        "usize",
        &delay,
    );
    let limit = c.and_then(|c| c.command.as_ref());
    let (lo, hi, rate) = limit.map_or((f64::NEG_INFINITY, f64::INFINITY, f64::INFINITY), |l| {
        (l.min, l.max, l.rate)
    });
    w.constant(
        "The smallest command [`Controller::step`] returns (`limit` in the spec's controller \
         block; infinite when not declared).",
        "COMMAND_MIN",
        "f64",
        &f64_lit(lo),
    );
    w.constant(
        "The largest command [`Controller::step`] returns.",
        "COMMAND_MAX",
        "f64",
        &f64_lit(hi),
    );
    w.constant(
        "The largest |du/dt| of the command, per second: one step of dt seconds moves the \
         command by at most COMMAND_RATE dt.",
        "COMMAND_RATE",
        "f64",
        &f64_lit(rate),
    );
    let stop = c.is_none_or(|c| c.anti_windup == crate::ir::AntiWindup::Stop);
    w.constant(
        "Anti-windup by conditional integration (`antiwindup stop`, the default): while the \
         command is limited, an integrator step that would push the law further past the limit \
         is not taken. False for `antiwindup none`.",
        "ANTI_WINDUP",
        "bool",
        &stop.to_string(),
    );
    w.blank();
}

/// The `Controller` and its `Command` ([`CONTROLLER`]).
fn emit_controller(w: &mut Writer) {
    w.verbatim(CONTROLLER);
}

/// The controller: fixed text over the constants above (rustfmt-formatted by hand; a test
/// runs rustfmt on every generated module).
const CONTROLLER: &str = r#"/// The robust tracking controller in original coordinates (method.md section 2):
/// `u = u_op + sum_i GAINS[i] z_(r-i) + sum_j GAINS[r+j] (x_j - x_op,j)` with `z_k = I^k[e]`
/// the k-fold integral of e = y - y_ref (`z` below holds z_1..z_r, all zero at start).
///
/// Discretisation: [`Controller::step`] holds e at its newest sample over the elapsed
/// interval dt and advances the integrator chain by its exact solution,
/// `z_k <- sum_(j<k) z_(k-j) dt^j / j! + e dt^k / k!` (for r = 1 the backward-rectangle rule
/// `z_1 <- z_1 + e dt`), then returns the law at the new integrator states and the measured
/// x. As dt -> 0 this is the continuous-time law the continuous certificate covers; run at
/// dt = [`SAMPLE_PERIOD`] with [`DELAY_SAMPLES`] it is the discrete controller of the
/// sampled-data certificate (see [`GAINS`]), as long as the command is not limited.
///
/// Limits: the command is kept in [[`COMMAND_MIN`], [`COMMAND_MAX`]] and moves by at most
/// [`COMMAND_RATE`] dt per step; while it is limited the integrators are held if
/// [`ANTI_WINDUP`] (conditional integration). A measurement, reference or dt that is not
/// finite (or a law that overflows) holds the last command, leaves the integrators alone and
/// is reported in [`Command::fault`]. Uses `core` only (`no_std`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Controller {
    z: [f64; ORDER],
    x_op: [f64; N_STATES],
    u_op: f64,
    last: f64,
}

/// One step of the controller: the command and what happened to it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// The command u to apply, within the limits.
    pub u: f64,
    /// The law asked for more than the limits allow (u is the limited value).
    pub saturated: bool,
    /// The inputs were not finite, or the law overflowed: u is the previous command.
    pub fault: bool,
}

impl Controller {
    /// A controller at rest (integrators zero) around [`OPERATING_STATE`].
    pub const fn new() -> Controller {
        Controller::with_operating_point(OPERATING_STATE, OPERATING_INPUT)
    }

    /// A controller around another operating point (e.g. one that depends on the actual
    /// uncertain parameters).
    pub const fn with_operating_point(x_op: [f64; N_STATES], u_op: f64) -> Controller {
        Controller {
            z: [0.0; ORDER],
            x_op,
            u_op,
            last: u_op,
        }
    }

    /// Sets the integrators back to zero (and the last command to the operating input).
    pub fn reset(&mut self) {
        self.z = [0.0; ORDER];
        self.last = self.u_op;
    }

    /// The integrator states z_1..z_r (`z_k = I^k[e]`).
    pub fn integrators(&self) -> &[f64; ORDER] {
        &self.z
    }

    /// Advances the integrators by `dt` seconds with the new measurements (the reference
    /// y_ref, the output y and the state x) and returns the command u ([`Controller::step`]
    /// without its flags).
    pub fn update(&mut self, reference: f64, y: f64, x: &[f64; N_STATES], dt: f64) -> f64 {
        self.step(reference, y, x, dt).u
    }

    /// One controller step: advances the integrators by `dt` seconds with the new
    /// measurements, then limits the command (see [`Controller`]).
    pub fn step(&mut self, reference: f64, y: f64, x: &[f64; N_STATES], dt: f64) -> Command {
        let e = y - reference;
        let held = Command {
            u: self.last,
            saturated: false,
            fault: true,
        };
        if !(e.is_finite() && dt.is_finite() && dt >= 0.0 && x.iter().all(|v| v.is_finite())) {
            return held;
        }
        let old = self.z;
        for (k, zk) in self.z.iter_mut().enumerate() {
            // term = dt^j / j! while summing z_(k+1-j), then dt^(k+1) / (k+1)!.
            let mut term = 1.0;
            let mut acc = 0.0;
            for j in 0..=k {
                acc += old[k - j] * term;
                term *= dt / (j + 1) as f64;
            }
            *zk = acc + e * term;
        }
        let law = self.command(x);
        if !law.is_finite() || self.z.iter().any(|z| !z.is_finite()) {
            self.z = old;
            return held;
        }
        let (mut lo, mut hi) = (COMMAND_MIN, COMMAND_MAX);
        if COMMAND_RATE.is_finite() {
            lo = lo.max(self.last - COMMAND_RATE * dt);
            hi = hi.min(self.last + COMMAND_RATE * dt);
        }
        let u = if law < lo {
            lo
        } else if law > hi {
            hi
        } else {
            law
        };
        let saturated = u != law;
        if saturated && ANTI_WINDUP {
            // Keep the step only if it moves the law back towards the limit.
            let before = law_at(&old, x, &self.x_op, self.u_op);
            if (law - before) * (law - u) > 0.0 {
                self.z = old;
            }
        }
        self.last = u;
        Command {
            u,
            saturated,
            fault: false,
        }
    }

    /// The law for the current integrator states and the state x (no time step, no limits).
    pub fn command(&self, x: &[f64; N_STATES]) -> f64 {
        law_at(&self.z, x, &self.x_op, self.u_op)
    }
}

/// The law at integrator states z and state x around (x_op, u_op), without limits.
fn law_at(z: &[f64; ORDER], x: &[f64; N_STATES], x_op: &[f64; N_STATES], u_op: f64) -> f64 {
    let mut u = u_op;
    for (i, g) in GAINS[..ORDER].iter().enumerate() {
        u += g * z[ORDER - 1 - i];
    }
    for ((g, xj), x_op) in GAINS[ORDER..].iter().zip(x).zip(x_op) {
        u += g * (xj - x_op);
    }
    u
}

impl Default for Controller {
    fn default() -> Controller {
        Controller::new()
    }
}
"#;

/// The items robc itself defines in the `plant` module, which the spec's constants must not
/// take: the constants below, and the helper functions the dynamics may call.
const PLANT_ITEMS: [&str; 9] = [
    "N_PARAMS",
    "N_DISTURBANCES",
    "PARAM_NAMES",
    "PARAM_MIN",
    "PARAM_NOMINAL",
    "PARAM_MAX",
    "DISTURBANCE_NAMES",
    "POWV",
    "SIGN",
];

/// `pub mod plant`: the spec's constants and parameter box ([`emit_plant_constants`]),
/// `Model` ([`emit_model_struct`]) with its methods ([`emit_model_impl`]), and the helpers
/// they call.
fn emit_plant(w: &mut Writer, model: &Model) {
    w.blank();
    w.doc(
        "///",
        "The plant: the model's constants, its uncertain parameters and its dynamics x' = f(x, u, \
         w, q), y = h(x, w, q), computed with exactly the operations of robc's in-process \
         simulator. Needs `std` (for the `f64` functions).",
    );
    w.open("pub mod plant");
    let const_names = emit_plant_constants(w, model);
    emit_model_struct(w, model);
    let helpers = emit_model_impl(w, model, &const_names);
    if helpers.powv {
        w.verbatim(POWV);
    }
    if helpers.sign {
        w.verbatim(jacobian::SIGN);
    }
    w.close("");
}

/// The spec's constants (named within the module beside robc's own items, issue 14 item 8),
/// the sizes and the box Q; returns the constants' Rust names.
fn emit_plant_constants(w: &mut Writer, model: &Model) -> Vec<String> {
    let mut consts = Scope::new(&PLANT_ITEMS);
    let const_names: Vec<String> = model
        .consts
        .iter()
        .map(|c| consts.constant(&c.name))
        .collect();
    for (c, name) in model.consts.iter().zip(&const_names) {
        let mut doc = match &c.description {
            Some(d) => format!("{d} (spec: `{}`", c.name),
            None => format!("Constant `{}` of the spec", c.name),
        };
        if let Some(u) = &c.unit {
            let _ = write!(doc, ", unit {u}");
        }
        doc.push_str(if c.description.is_some() { ")." } else { "." });
        w.constant(&doc, name, "f64", &f64_lit(c.value.to_f64()));
    }
    if !model.consts.is_empty() {
        w.blank();
    }
    let (l, md) = (model.params.len(), model.disturbances.len());
    let doc = "Number of uncertain parameters l.";
    w.constant(doc, "N_PARAMS", "usize", &l.to_string());
    let doc = "Number of disturbance inputs.";
    w.constant(doc, "N_DISTURBANCES", "usize", &md.to_string());
    let f = |q: &crate::cas::Rational| f64_lit(q.to_f64());
    let names = strs(model.params.iter().map(|p| p.name.as_str()));
    let doc = "The uncertain parameters q, in declaration order.";
    w.array_const(doc, "PARAM_NAMES", "&str", &names);
    let column = |end: fn(&crate::ir::Param) -> &crate::cas::Rational| -> Vec<String> {
        model.params.iter().map(|p| f(end(p))).collect()
    };
    let doc = "Lower ends of the box Q.";
    w.array_const(doc, "PARAM_MIN", "f64", &column(|p| &p.min));
    let doc = "Nominal values.";
    w.array_const(doc, "PARAM_NOMINAL", "f64", &column(|p| &p.nominal));
    let doc = "Upper ends of the box Q.";
    w.array_const(doc, "PARAM_MAX", "f64", &column(|p| &p.max));
    let names = strs(model.disturbances.iter().map(|s| s.name.as_str()));
    let doc = "The disturbance inputs (used in simulation only).";
    w.array_const(doc, "DISTURBANCE_NAMES", "&str", &names);
    w.blank();
    const_names
}

/// The functions' parameters and the helpers the bodies call (`powv`, `sign`): a local
/// named like one of them would shadow it.
const PLANT_RESERVED: [&str; 13] = [
    "x", "u", "w", "dx", "self", "params", "a", "b", "c", "y", "s", "powv", "sign",
];

/// The lowering of the model's expressions for one method of `Model`, with the same folding
/// as robc's simulator: parameters read from `param_src`, states and disturbances in scope
/// when `states`, the input when `input`.
fn lowering<'m>(
    model: &'m Model,
    const_names: &[String],
    param_src: &str,
    states: bool,
    input: bool,
) -> expr::Lowering<'m> {
    let (n, md, l) = (
        model.states.len(),
        model.disturbances.len(),
        model.params.len(),
    );
    let bindings = expr::Bindings {
        consts: const_names.to_vec(),
        params: (0..l).map(|i| format!("{param_src}[{i}]")).collect(),
        states: states.then(|| (0..n).map(|i| format!("x[{i}]")).collect()),
        input: input.then(|| "u".to_string()),
        disturbances: states.then(|| (0..md).map(|j| format!("w[{j}]")).collect()),
    };
    expr::Lowering::new(model, bindings, &PLANT_RESERVED)
}

/// `struct Model`: the parameters (nonlinear form, whose expressions are evaluated on every
/// call) or the linear form's entries (computed once per parameter set).
fn emit_model_struct(w: &mut Writer, model: &Model) {
    let (n, l) = (model.states.len(), model.params.len());
    w.doc(
        "///",
        "The plant with the uncertain parameters fixed (one run).",
    );
    w.line("#[derive(Clone, Debug, PartialEq)]");
    w.open("pub struct Model");
    match (&model.nonlinear, &model.linear) {
        (Some(_), _) => w.line(&format!("params: [f64; {l}],")),
        (None, Some(_)) => {
            w.line(&format!("a: [[f64; {n}]; {n}],"));
            w.line(&format!("b: [f64; {n}],"));
            w.line(&format!("c: [f64; {n}],"));
        }
        (None, None) => {}
    }
    w.close("");
    w.blank();
}

/// `impl Model`: `new`, `nominal`, `derivatives`, `output` and the Jacobian's methods;
/// returns the helpers they call.
fn emit_model_impl(w: &mut Writer, model: &Model, const_names: &[String]) -> jacobian::Helpers {
    w.open("impl Model");
    let mut powv = emit_new(w, model, const_names);
    w.blank();
    emit_nominal(w);
    w.blank();
    powv |= emit_derivatives(w, model, const_names);
    w.blank();
    powv |= emit_output(w, model, const_names);
    w.blank();
    let mut helpers = match (&model.nonlinear, &model.linear) {
        (Some(_), _) => jacobian::emit_nonlinear(w, model),
        (None, Some(_)) => {
            jacobian::emit_linear(w, model);
            jacobian::Helpers::default()
        }
        (None, None) => {
            jacobian::emit_none(w, model);
            jacobian::Helpers::default()
        }
    };
    w.close("");
    helpers.powv |= powv;
    helpers
}

/// `Model::new`: keeps the parameters, or computes the linear form's entries from them;
/// returns whether it calls `powv`.
fn emit_new(w: &mut Writer, model: &Model, const_names: &[String]) -> bool {
    let (n, l) = (model.states.len(), model.params.len());
    w.doc(
        "///",
        "The plant at parameter values `params` (in the order of [`PARAM_NAMES`]).",
    );
    let mut body = w.nested();
    let mut uses_powv = false;
    match (&model.nonlinear, &model.linear) {
        (Some(_), _) => body.line("Model { params }"),
        (None, Some(lin)) => {
            let mut low = lowering(model, const_names, "params", false, false);
            let mut outs = Vec::new();
            for (i, row) in lin.a.iter().enumerate() {
                for (j, e) in row.iter().enumerate() {
                    outs.push((format!("a[{i}][{j}]"), low.lower(e).0));
                }
            }
            for (i, e) in lin.b.iter().enumerate() {
                outs.push((format!("b[{i}]"), low.lower(e).0));
            }
            for (i, e) in lin.c.iter().enumerate() {
                outs.push((format!("c[{i}]"), low.lower(e).0));
            }
            uses_powv = low.uses_powv;
            body.line(&format!("let mut a = [[0.0; {n}]; {n}];"));
            body.line(&format!("let mut b = [0.0; {n}];"));
            body.line(&format!("let mut c = [0.0; {n}];"));
            low.finish(outs, &mut body);
            body.line("Model { a, b, c }");
        }
        (None, None) => body.line("Model {}"),
    }
    let params = arg_name(body.text(), "params");
    w.function(&format!("pub fn new({params}: [f64; {l}]) -> Model"), body);
    uses_powv
}

/// `Model::nominal`.
fn emit_nominal(w: &mut Writer) {
    w.doc("///", "The plant at the nominal parameters.");
    w.open_fn("pub fn nominal() -> Model");
    w.line("Model::new(PARAM_NOMINAL)");
    w.close("");
}

/// `Model::derivatives`, x' = f(x, u, w); returns whether it calls `powv`.
fn emit_derivatives(w: &mut Writer, model: &Model, const_names: &[String]) -> bool {
    let (n, md) = (model.states.len(), model.disturbances.len());
    w.doc(
        "///",
        "Writes x' = f(x, u, w) into `dx`; `u` is the input actually applied.",
    );
    let mut body = w.nested();
    let mut uses_powv = false;
    match (&model.nonlinear, &model.linear) {
        (Some(nl), _) => {
            let mut low = lowering(model, const_names, "self.params", true, true);
            let outs: Vec<(String, expr::P)> = nl
                .der
                .iter()
                .enumerate()
                .map(|(i, e)| (format!("dx[{i}]"), low.lower(e).0))
                .collect();
            uses_powv = low.uses_powv;
            low.finish(outs, &mut body);
        }
        (None, Some(_)) => body.verbatim(LINEAR_DER),
        (None, None) => {}
    }
    let arg = |v| arg_name(body.text(), v);
    let sig = format!(
        "pub fn derivatives(&self, {}: &[f64; {n}], {}: f64, {}: &[f64; {md}], dx: &mut [f64; {n}])",
        arg("x"),
        arg("u"),
        arg("w")
    );
    w.function(&sig, body);
    uses_powv
}

/// `Model::output`, y = h(x, w); returns whether it calls `powv`.
fn emit_output(w: &mut Writer, model: &Model, const_names: &[String]) -> bool {
    let (n, md) = (model.states.len(), model.disturbances.len());
    w.doc("///", "The tracked output y = h(x, w).");
    let mut body = w.nested();
    let mut uses_powv = false;
    match (&model.nonlinear, &model.linear) {
        (Some(_), _) => {
            let mut low = lowering(model, const_names, "self.params", true, false);
            let y = low.lower(&model.output.expr).0;
            uses_powv = low.uses_powv;
            low.finish(vec![(String::new(), y)], &mut body);
        }
        (None, Some(_)) => body.line(LINEAR_OUT),
        (None, None) => body.line("0.0"),
    }
    let arg = |v| arg_name(body.text(), v);
    let sig = format!(
        "pub fn output(&self, {}: &[f64; {n}], {}: &[f64; {md}]) -> f64",
        arg("x"),
        arg("w")
    );
    w.function(&sig, body);
    uses_powv
}

/// The linear form's derivative loop, in the in-process simulator's order.
const LINEAR_DER: &str = "for ((d, row), bi) in dx.iter_mut().zip(&self.a).zip(&self.b) {
    let mut s = bi * u;
    for (aij, xj) in row.iter().zip(x) {
        s += aij * xj;
    }
    *d = s;
}
";
/// The linear form's output.
const LINEAR_OUT: &str = "self.c.iter().zip(x).map(|(c, x)| c * x).sum()";

/// The name of argument `v` of a generated function with body `body`: `v`, or `_v` when
/// the body does not read it (as a whole token).
fn arg_name(body: &str, v: &str) -> String {
    let used = body
        .split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .any(|t| t == v);
    if used { v.to_string() } else { format!("_{v}") }
}

const POWV: &str = r#"
/// a^b as robc's simulator computes it for a parameter-dependent exponent.
fn powv(a: f64, b: f64) -> f64 {
    if b == 1.0 {
        a
    } else if b == 2.0 {
        a * a
    } else if b == b.trunc() && b.abs() <= 64.0 {
        a.powi(b as i32)
    } else {
        a.powf(b)
    }
}
"#;

mod jacobian;
pub(crate) mod scenarios;

#[cfg(test)]
mod tests;
