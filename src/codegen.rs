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
//!   exactly what the in-process simulator computes (see [`expr`]);
//! - `pub mod sim` (needs `std`): the simulator's numerical core (`src/sim/core.rs`
//!   verbatim, in a second file `robc_sim_core.rs` that the module `include!`s, shared by
//!   every model), every scenario of the spec, and a CSV writer that prints what
//!   `robc simulate` prints.
//!
//! The controller implements method.md section 2's law
//! `u = u_op + sum_i f_i I^(r-i+1)[e] + sum_j f_(r+j) (x_j - x_op,j)`.
#![warn(missing_docs)]

pub mod expr;
pub mod rust;

use crate::diag::Diagnostic;
use crate::ir::{Model, Spec};
use crate::sim;
use rust::{Scope, array, comment, f64_lit, str_lit};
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
    let mut out = String::new();
    header(&mut out, spec, file_name);
    controller(&mut out, spec, design);
    if options.plant || options.simulator {
        plant(&mut out, model);
    }
    if options.simulator {
        simulator(&mut out, spec, design)?;
    }
    let stem = rust::module_file_stem(&model.name, &[scenarios::CORE_FILE]);
    let mut files = vec![GeneratedFile {
        path: format!("{stem}.rs"),
        contents: out,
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

fn header(out: &mut String, spec: &Spec, file_name: &str) {
    let m = &spec.model;
    let _ = writeln!(
        out,
        "// @generated by robc {} from {file_name}",
        crate::VERSION
    );
    out.push_str(&comment(
        "//",
        &format!(
            "Do not edit: robc rewrites this file from the spec. Include it with \
             `include!(concat!(env!(\"OUT_DIR\"), \"/robc/{}.rs\"))`.",
            rust::module_file_stem(&m.name, &[scenarios::CORE_FILE])
        ),
        0,
    ));
    out.push_str("//\n");
    let title = m
        .title
        .as_deref()
        .map(|t| format!(" ({t})"))
        .unwrap_or_default();
    out.push_str(&comment(
        "//",
        &format!(
            "Model `{}`{title}: n = {} states, reference order r = {}, {} uncertain parameter(s).",
            m.name,
            m.states.len(),
            spec.design.order,
            m.params.len()
        ),
        0,
    ));
    out.push('\n');
}

/// `pub const NAME: TYPE = VALUE;` with docs, at top level or in a module (`indent`).
fn constant(out: &mut String, indent: usize, doc: &str, name: &str, ty: &str, value: &str) {
    out.push_str(&comment("///", doc, indent));
    let _ = writeln!(
        out,
        "{}pub const {name}: {ty} = {value};",
        " ".repeat(indent)
    );
}

fn array_const(
    out: &mut String,
    indent: usize,
    doc: &str,
    name: &str,
    elem: &str,
    items: &[String],
) {
    out.push_str(&comment("///", doc, indent));
    let head = format!(
        "{}pub const {name}: [{elem}; {}] = ",
        " ".repeat(indent),
        items.len()
    );
    let _ = writeln!(out, "{head}{}", array(items, head.len(), indent, ";"));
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

/// The controller's items: the model's sizes and names, the gains with their provenance and
/// certificate ([`gains_doc`]), the operating point, how the controller runs ([`sampling`])
/// and the `Controller` itself.
fn controller(out: &mut String, spec: &Spec, design: &DesignSummary) {
    let m = &spec.model;
    let n = m.states.len();
    let r = spec.design.order as usize;
    let doc = "Number of plant states n (the length of x).";
    constant(out, 0, doc, "N_STATES", "usize", &n.to_string());
    let doc = "Reference order r: the controller integrates the tracking error r times, so it \
               tracks every polynomial reference of degree below r with zero steady-state \
               error (method.md section 2).";
    constant(out, 0, doc, "ORDER", "usize", &r.to_string());
    let names = strs(m.states.iter().map(|s| s.name.as_str()));
    let doc = "The states, in the order of the state vector x.";
    array_const(out, 0, doc, "STATE_NAMES", "&str", &names);
    let doc = "The control input u.";
    constant(out, 0, doc, "INPUT_NAME", "&str", &str_lit(&m.input.name));
    let doc = "The tracked output y.";
    constant(out, 0, doc, "OUTPUT_NAME", "&str", &str_lit(&m.output.name));
    out.push('\n');

    array_const(
        out,
        0,
        &gains_doc(design),
        "GAINS",
        "f64",
        &lits(&design.gains),
    );
    out.push('\n');

    // The operating point at the nominal parameters.
    let q = nominal(m);
    let (x_op, u_op) = sim::operating_point(&sim::core::Math::STD, m, &q);
    let doc = "The operating point x_op at the nominal uncertain parameters: the law feeds \
               back x - x_op.";
    array_const(out, 0, doc, "OPERATING_STATE", "f64", &lits(&x_op));
    let doc = "The input u_op at the operating point.";
    constant(out, 0, doc, "OPERATING_INPUT", "f64", &f64_lit(u_op));
    out.push('\n');
    sampling(out, spec);
    out.push_str(CONTROLLER);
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
fn sampling(out: &mut String, spec: &Spec) {
    let c = spec.design.controller.as_ref();
    let (period, delay) = match c {
        Some(c) => (f64_lit(c.period), c.delay.to_string()),
        None => ("f64::NAN".to_string(), "0".to_string()),
    };
    constant(
        out,
        0,
        "The sample period h in seconds the sampled-data certificate covers (the spec's \
         `controller { rate ... }`): call [`Controller::step`] every h seconds with dt = h. \
         NaN when the spec declares no rate (the certificate is then for continuous time \
         only; the design's docs give the largest certified period).",
        "SAMPLE_PERIOD",
        "f64",
        &period,
    );
    constant(
        out,
        0,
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
    constant(
        out,
        0,
        "The smallest command [`Controller::step`] returns (`limit` in the spec's controller \
         block; infinite when not declared).",
        "COMMAND_MIN",
        "f64",
        &f64_lit(lo),
    );
    constant(
        out,
        0,
        "The largest command [`Controller::step`] returns.",
        "COMMAND_MAX",
        "f64",
        &f64_lit(hi),
    );
    constant(
        out,
        0,
        "The largest |du/dt| of the command, per second: one step of dt seconds moves the \
         command by at most COMMAND_RATE dt.",
        "COMMAND_RATE",
        "f64",
        &f64_lit(rate),
    );
    let stop = c.is_none_or(|c| c.anti_windup == crate::ir::AntiWindup::Stop);
    constant(
        out,
        0,
        "Anti-windup by conditional integration (`antiwindup stop`, the default): while the \
         command is limited, an integrator step that would push the law further past the limit \
         is not taken. False for `antiwindup none`.",
        "ANTI_WINDUP",
        "bool",
        &stop.to_string(),
    );
    out.push('\n');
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

/// `pub mod plant`: the spec's constants and parameter box ([`plant_constants`]), `Model`
/// with its bodies ([`plant_bodies`]) and methods ([`plant_model`]), and the helpers they
/// call.
fn plant(out: &mut String, model: &Model) {
    out.push('\n');
    out.push_str(&comment(
        "///",
        "The plant: the model's constants, its uncertain parameters and its dynamics x' = f(x, u, \
         w, q), y = h(x, w, q), computed with exactly the operations of robc's in-process \
         simulator. Needs `std` (for the `f64` functions).",
        0,
    ));
    out.push_str("pub mod plant {\n");
    let const_names = plant_constants(out, model);
    let bodies = plant_bodies(model, &const_names);
    let helpers = plant_model(out, model, &bodies);
    if bodies.uses_powv || helpers.powv {
        out.push_str(POWV);
    }
    if helpers.sign {
        out.push_str(jacobian::SIGN);
    }
    out.push_str("}\n");
}

/// The spec's constants (named within the module beside robc's own items, issue 14 item 8),
/// the sizes and the box Q; returns the constants' Rust names.
fn plant_constants(out: &mut String, model: &Model) -> Vec<String> {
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
        let value = f64_lit(c.value.to_f64());
        constant(out, 4, &doc, name, "f64", &value);
    }
    if !model.consts.is_empty() {
        out.push('\n');
    }
    let (l, md) = (model.params.len(), model.disturbances.len());
    let doc = "Number of uncertain parameters l.";
    constant(out, 4, doc, "N_PARAMS", "usize", &l.to_string());
    let doc = "Number of disturbance inputs.";
    constant(out, 4, doc, "N_DISTURBANCES", "usize", &md.to_string());
    let f = |q: &crate::cas::Rational| f64_lit(q.to_f64());
    let names = strs(model.params.iter().map(|p| p.name.as_str()));
    let doc = "The uncertain parameters q, in declaration order.";
    array_const(out, 4, doc, "PARAM_NAMES", "&str", &names);
    let column = |end: fn(&crate::ir::Param) -> &crate::cas::Rational| -> Vec<String> {
        model.params.iter().map(|p| f(end(p))).collect()
    };
    let doc = "Lower ends of the box Q.";
    array_const(out, 4, doc, "PARAM_MIN", "f64", &column(|p| &p.min));
    let doc = "Nominal values.";
    array_const(out, 4, doc, "PARAM_NOMINAL", "f64", &column(|p| &p.nominal));
    let doc = "Upper ends of the box Q.";
    array_const(out, 4, doc, "PARAM_MAX", "f64", &column(|p| &p.max));
    let names = strs(model.disturbances.iter().map(|s| s.name.as_str()));
    let doc = "The disturbance inputs (used in simulation only).";
    array_const(out, 4, doc, "DISTURBANCE_NAMES", "&str", &names);
    out.push('\n');
    const_names
}

/// The pieces of `Model` that depend on the form of the model.
struct PlantBodies {
    /// The struct's fields.
    fields: String,
    /// The body of `Model::new`.
    new_body: String,
    /// The bodies of `derivatives` and `output`.
    der_body: String,
    out_body: String,
    /// Whether a body calls the `powv` helper.
    uses_powv: bool,
}

/// The functions' parameters and the helpers the bodies call (`powv`, `sign`): a local
/// named like one of them would shadow it.
const PLANT_RESERVED: [&str; 13] = [
    "x", "u", "w", "dx", "self", "params", "a", "b", "c", "y", "s", "powv", "sign",
];

/// [`PlantBodies`] of the model: its expressions lowered with the same folding as robc's
/// simulator (the nonlinear form on every call, the linear form's entries once per
/// parameter set).
fn plant_bodies(model: &Model, const_names: &[String]) -> PlantBodies {
    let (n, md, l) = (
        model.states.len(),
        model.disturbances.len(),
        model.params.len(),
    );
    let bindings = |param_src: &str, states: bool, input: bool| expr::Bindings {
        consts: const_names.to_vec(),
        params: (0..l).map(|i| format!("{param_src}[{i}]")).collect(),
        states: states.then(|| (0..n).map(|i| format!("x[{i}]")).collect()),
        input: input.then(|| "u".to_string()),
        disturbances: states.then(|| (0..md).map(|j| format!("w[{j}]")).collect()),
    };
    let lowering = |b| expr::Lowering::new(model, b, &PLANT_RESERVED);
    match (&model.nonlinear, &model.linear) {
        (Some(nl), _) => {
            let mut low = lowering(bindings("self.params", true, true));
            let outs: Vec<(String, expr::P)> = nl
                .der
                .iter()
                .enumerate()
                .map(|(i, e)| (format!("dx[{i}]"), low.lower(e).0))
                .collect();
            let mut uses_powv = low.uses_powv;
            let der_body = low.finish(outs, 12);
            let mut low = lowering(bindings("self.params", true, false));
            let y = low.lower(&model.output.expr).0;
            uses_powv |= low.uses_powv;
            PlantBodies {
                fields: format!("        params: [f64; {l}],\n"),
                new_body: "            Model { params }\n".to_string(),
                der_body,
                out_body: low.finish(vec![(String::new(), y)], 12),
                uses_powv,
            }
        }
        (None, Some(lin)) => {
            let mut low = lowering(bindings("params", false, false));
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
            let uses_powv = low.uses_powv;
            let body = low.finish(outs, 12);
            PlantBodies {
                fields: format!(
                    "        a: [[f64; {n}]; {n}],\n        b: [f64; {n}],\n        c: [f64; {n}],\n"
                ),
                new_body: format!(
                    "            let mut a = [[0.0; {n}]; {n}];\n            let mut b = [0.0; {n}];\n            let mut c = [0.0; {n}];\n{body}            Model {{ a, b, c }}\n"
                ),
                der_body: LINEAR_DER.to_string(),
                out_body: LINEAR_OUT.to_string(),
                uses_powv,
            }
        }
        (None, None) => PlantBodies {
            fields: String::new(),
            new_body: "            Model {}\n".into(),
            der_body: String::new(),
            out_body: "            0.0\n".into(),
            uses_powv: false,
        },
    }
}

/// `struct Model` and its methods (`new`, `nominal`, `derivatives`, `output` and the
/// Jacobian's); returns the helpers the Jacobian calls.
fn plant_model(out: &mut String, model: &Model, b: &PlantBodies) -> jacobian::Helpers {
    let (n, md, l) = (
        model.states.len(),
        model.disturbances.len(),
        model.params.len(),
    );
    // An argument the body does not read is named `_x`.
    let p = |body: &str, v: &str| {
        if has_token(body, v) {
            v.to_string()
        } else {
            format!("_{v}")
        }
    };
    out.push_str(&comment(
        "///",
        "The plant with the uncertain parameters fixed (one run).",
        4,
    ));
    out.push_str("    #[derive(Clone, Debug, PartialEq)]\n    pub struct Model {\n");
    out.push_str(&b.fields);
    out.push_str("    }\n\n    impl Model {\n");
    out.push_str(&comment(
        "///",
        "The plant at parameter values `params` (in the order of [`PARAM_NAMES`]).",
        8,
    ));
    let _ = writeln!(
        out,
        "        pub fn new({}: [f64; {l}]) -> Model {{",
        p(&b.new_body, "params")
    );
    out.push_str(&b.new_body);
    out.push_str("        }\n\n");
    out.push_str(&comment("///", "The plant at the nominal parameters.", 8));
    out.push_str(
        "        pub fn nominal() -> Model {\n            Model::new(PARAM_NOMINAL)\n        }\n\n",
    );
    out.push_str(&comment(
        "///",
        "Writes x' = f(x, u, w) into `dx`; `u` is the input actually applied.",
        8,
    ));
    let sig = format!(
        "        pub fn derivatives(&self, {}: &[f64; {n}], {}: f64, {}: &[f64; {md}], dx: &mut [f64; {n}]) {{",
        p(&b.der_body, "x"),
        p(&b.der_body, "u"),
        p(&b.der_body, "w")
    );
    out.push_str(&fn_signature(&sig, 8));
    out.push_str(&b.der_body);
    out.push_str("        }\n\n");
    out.push_str(&comment("///", "The tracked output y = h(x, w).", 8));
    let sig = format!(
        "        pub fn output(&self, {}: &[f64; {n}], {}: &[f64; {md}]) -> f64 {{",
        p(&b.out_body, "x"),
        p(&b.out_body, "w")
    );
    out.push_str(&fn_signature(&sig, 8));
    out.push_str(&b.out_body);
    out.push_str("        }\n\n");
    let (jac, helpers) = match (&model.nonlinear, &model.linear) {
        (Some(_), _) => jacobian::nonlinear(model),
        (None, Some(_)) => (jacobian::linear(model), Default::default()),
        (None, None) => (jacobian::none(model), Default::default()),
    };
    out.push_str(&jac);
    out.push_str("    }\n");
    helpers
}

/// The linear form's derivative loop, in the in-process simulator's order.
const LINEAR_DER: &str =
    "            for ((d, row), bi) in dx.iter_mut().zip(&self.a).zip(&self.b) {
                let mut s = bi * u;
                for (aij, xj) in row.iter().zip(x) {
                    s += aij * xj;
                }
                *d = s;
            }
";
const LINEAR_OUT: &str = "            self.c.iter().zip(x).map(|(c, x)| c * x).sum()\n";

/// Whether identifier `v` occurs in `body` as a whole token.
fn has_token(body: &str, v: &str) -> bool {
    body.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .any(|t| t == v)
}

/// A `fn` signature line, broken one parameter per line when it is too long (rustfmt's
/// layout).
fn fn_signature(line: &str, indent: usize) -> String {
    if line.len() <= rust::MAX_WIDTH {
        return format!("{line}\n");
    }
    let (head, rest) = line.split_once('(').unwrap_or((line, ""));
    let (params, tail) = rest.rsplit_once(')').unwrap_or((rest, ""));
    let pad = " ".repeat(indent + 4);
    let mut s = format!("{head}(\n");
    for p in params.split(", ") {
        let _ = writeln!(s, "{pad}{p},");
    }
    let _ = writeln!(s, "{}){tail}", " ".repeat(indent));
    s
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
pub mod scenarios;
use scenarios::simulator;

#[cfg(test)]
mod tests;
