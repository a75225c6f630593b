//! The one driver of robc's stages (architecture.md, "One-way pipeline"): consumes spec
//! source text (or bytes, or an already checked [`ir::Spec`]) and [`Options`], runs the
//! stages in their fixed order — check, derive, design, verify, sampled, limits, generate —
//! and keeps
//! every stage's result together with the diagnostics in an [`Outcome`]. It stops at the
//! first stage that reports an error, after the stage named by [`Options::until`], or when
//! the caller cancels. Natively, with a second core, the limit check (which needs only the
//! spec and the gains) is computed beside the two certificates; it is still reported, and
//! announced to [`Options::on_stage`], after them, and not at all when one of them fails.
//!
//! Every entry point runs the stages through here: `robc compile` and `robc simulate`, the
//! build-script API ([`crate::build`]), the wasm playground and the tests, so that the same
//! spec gives the same design everywhere (issue 12).
#![warn(missing_docs)]

use crate::codegen::{self, DesignSummary, Generated};
use crate::diag::{self, Diagnostic, Diagnostics};
use crate::{derive, ir, sim, synth, verify};
use std::sync::atomic::{AtomicBool, Ordering};

/// The stages, in the order the pipeline runs them.
#[derive(Copy, Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Stage {
    /// Parse and check: source -> [`ir::Spec`] (`syntax`, `sema`).
    Check,
    /// The derivation of A~, b~ and A** (method.md sections 2-3).
    Derive,
    /// Synthesis: T, eps regions and gains (method.md sections 4, 5, 8), the default eps
    /// choice kept within the scenarios' actuator limits.
    Design,
    /// The independent certificate of the gains over Q (method.md section 6).
    Verify,
    /// The sampled-data certificate at the controller's declared rate, and the largest
    /// certified period (issue 13, [`verify::sampled`]).
    Sampled,
    /// The designed gains against every scenario's actuator limits, by full-accuracy
    /// simulation.
    Limits,
    /// Rust code generation ([`crate::codegen`]).
    Generate,
}

impl Stage {
    /// Every stage, in order.
    pub const ALL: [Stage; 7] = [
        Stage::Check,
        Stage::Derive,
        Stage::Design,
        Stage::Verify,
        Stage::Sampled,
        Stage::Limits,
        Stage::Generate,
    ];

    /// The stage's name as the playground and the progress line show it.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Check => "check",
            Stage::Derive => "derive",
            Stage::Design => "synth",
            Stage::Verify => "verify",
            Stage::Sampled => "sampled",
            Stage::Limits => "limits",
            Stage::Generate => "codegen",
        }
    }

    /// What the stage does, as a progress line says it ("designing").
    pub fn doing(self) -> &'static str {
        match self {
            Stage::Check => "checking",
            Stage::Derive => "deriving",
            Stage::Design => "designing",
            Stage::Verify => "certifying",
            Stage::Sampled => "certifying the sampled loop",
            Stage::Limits => "checking the actuator limits",
            Stage::Generate => "generating code",
        }
    }
}

/// How far to run and what to produce.
pub struct Options<'a> {
    /// The last stage to run (inclusive). Default: [`Stage::Limits`], everything
    /// `robc compile` reports.
    pub until: Stage,
    /// Options of the generated code, used when `until` is [`Stage::Generate`].
    pub codegen: codegen::Options,
    /// The name the generated files' header gives the spec (`@generated ... from NAME`).
    pub file_name: String,
    /// Checked before every stage: when it is set the pipeline stops and the outcome says
    /// it was cancelled (the language server cancels a run whose document changed).
    pub cancel: Option<&'a AtomicBool>,
    /// Called with each stage just before it runs (progress display).
    pub on_stage: Option<&'a dyn Fn(Stage)>,
}

impl Default for Options<'_> {
    fn default() -> Self {
        Options {
            until: Stage::Limits,
            codegen: codegen::Options::default(),
            file_name: String::new(),
            cancel: None,
            on_stage: None,
        }
    }
}

impl<'a> Options<'a> {
    /// Runs every stage up to and including `until`.
    pub fn until(until: Stage) -> Options<'a> {
        Options {
            until,
            ..Options::default()
        }
    }
}

/// What the pipeline produced: the result of every stage that ran, and the diagnostics.
#[derive(Clone, Debug, Default)]
pub struct Outcome {
    /// The name the source goes by in rendered diagnostics: the `file_name` given to
    /// [`run`] or [`run_bytes`] (empty after [`run_spec`], which has no source).
    pub file_name: String,
    /// The source text diagnostics are rendered against (lossy when the bytes were not
    /// UTF-8).
    pub source: String,
    /// The checked model (stage check).
    pub spec: Option<ir::Spec>,
    /// A~, A** and their evaluators (stage derive).
    pub derivation: Option<derive::Derivation>,
    /// T, eps and the gains (stage synth).
    pub design: Option<synth::Design>,
    /// The continuous-time certificate over Q (stage verify).
    pub certificate: Option<verify::Certificate>,
    /// The sampled-data certificate (stage sampled).
    pub sampled: Option<verify::sampled::SampledCertificate>,
    /// Each limited scenario's check against its actuator limits (stage limits).
    pub limits: Option<Vec<sim::limits::ScenarioLimits>>,
    /// The generated Rust files (stage generate).
    pub generated: Option<Generated>,
    /// Every diagnostic of the stages that ran (errors stop the pipeline).
    pub diagnostics: Diagnostics,
    /// The stages that completed, in order.
    pub completed: Vec<Stage>,
    /// True when [`Options::cancel`] stopped the run.
    pub cancelled: bool,
}

impl Outcome {
    /// Whether no stage reported an error (and the run was not cancelled).
    pub fn is_ok(&self) -> bool {
        !self.cancelled && !self.diagnostics.iter().any(Diagnostic::is_error)
    }

    /// Whether `stage` completed.
    pub fn reached(&self, stage: Stage) -> bool {
        self.completed.contains(&stage)
    }

    /// The complete compilation (every stage through [`Stage::Limits`]), or the diagnostics
    /// that stopped it.
    pub fn compilation(self) -> Result<crate::Compilation, Diagnostics> {
        match (
            self.spec,
            self.derivation,
            self.design,
            self.certificate,
            self.sampled,
            self.limits,
        ) {
            (
                Some(spec),
                Some(derivation),
                Some(design),
                Some(certificate),
                Some(sampled),
                Some(limits),
            ) if !self.diagnostics.iter().any(Diagnostic::is_error) => Ok(crate::Compilation {
                spec,
                derivation,
                design,
                certificate,
                sampled,
                limits,
            }),
            _ => Err(self.diagnostics),
        }
    }
}

/// Runs the pipeline on source text named `file_name` in diagnostics.
pub fn run(file_name: &str, source: &str, options: &Options) -> Outcome {
    let mut out = Outcome {
        file_name: file_name.to_string(),
        source: source.to_string(),
        ..Outcome::default()
    };
    if stop_before(&mut out.cancelled, Stage::Check, options) {
        return out;
    }
    match crate::check(source) {
        Ok(spec) => {
            out.completed.push(Stage::Check);
            continue_with(out, spec, options)
        }
        Err(diags) => {
            out.diagnostics = diags;
            out
        }
    }
}

/// Runs the pipeline on raw file contents: decodes UTF-8 first (E0009 on invalid bytes).
pub fn run_bytes(file_name: &str, bytes: &[u8], options: &Options) -> Outcome {
    let mut out = Outcome {
        file_name: file_name.to_string(),
        ..Outcome::default()
    };
    if stop_before(&mut out.cancelled, Stage::Check, options) {
        return out;
    }
    let (source, checked) = crate::check_bytes(bytes);
    out.source = source;
    match checked {
        Ok(spec) => {
            out.completed.push(Stage::Check);
            continue_with(out, spec, options)
        }
        Err(diags) => {
            out.diagnostics = diags;
            out
        }
    }
}

/// Runs the stages after [`Stage::Check`] on an already checked spec.
pub fn run_spec(spec: ir::Spec, options: &Options) -> Outcome {
    let out = Outcome {
        completed: vec![Stage::Check],
        ..Outcome::default()
    };
    continue_with(out, spec, options)
}

/// Whether the run must stop instead of starting `stage` (past `until`, or cancelled, which
/// sets `cancelled`); announces the stage otherwise.
fn stop_before(cancelled: &mut bool, stage: Stage, options: &Options) -> bool {
    if stage > options.until {
        return true;
    }
    if options.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
        *cancelled = true;
        return true;
    }
    if let Some(f) = options.on_stage {
        f(stage);
    }
    false
}

/// The stages from derive on; `out` holds the check.
fn continue_with(mut out: Outcome, spec: ir::Spec, options: &Options) -> Outcome {
    let Outcome {
        spec: spec_slot,
        derivation: derivation_slot,
        design: design_slot,
        certificate,
        sampled,
        limits,
        generated,
        diagnostics,
        completed,
        cancelled,
        ..
    } = &mut out;
    let spec = &*spec_slot.insert(spec);
    let mut step = |stage: Stage| !stop_before(cancelled, stage, options);

    if !step(Stage::Derive) {
        return out;
    }
    let derivation = match derive::derive(spec) {
        Ok(d) => {
            diagnostics.extend(d.warnings.iter().cloned());
            &*derivation_slot.insert(d)
        }
        Err(diags) => {
            diagnostics.extend(diags);
            return out;
        }
    };
    completed.push(Stage::Derive);

    if !step(Stage::Design) {
        return out;
    }
    let design = match design(spec, derivation) {
        Ok(d) => &*design_slot.insert(d),
        Err(diags) => {
            diagnostics.extend(diags);
            return out;
        }
    };
    completed.push(Stage::Design);

    let gains = &design.gains;
    let slots = Slots {
        certificate,
        sampled,
        limits,
        generated,
        diagnostics,
        completed,
    };
    let rest = (
        spec,
        derivation,
        design,
        &mut step as &mut dyn FnMut(Stage) -> bool,
    );
    // The limit check needs only the spec and the gains: natively, when it will run and a
    // second core is there, it runs beside the two certificates (their results and its own
    // are the same bits as one after the other; a failing certificate still stops the
    // pipeline before the limits are reported). WebAssembly has one thread: no thread code.
    #[cfg(not(target_arch = "wasm32"))]
    if options.until >= Stage::Limits
        && sim::limits::has_limits(spec)
        && crate::numeric::parallel::threads(2) > 1
    {
        std::thread::scope(|s| {
            let pending = s.spawn(|| sim::limits::check_all(spec, gains));
            let joined = || {
                pending
                    .join()
                    .unwrap_or_else(|e| std::panic::resume_unwind(e))
            };
            certify_onwards(slots, rest, options, joined);
        });
        return out;
    }
    certify_onwards(slots, rest, options, || sim::limits::check_all(spec, gains));
    out
}

/// Where [`certify_onwards`] puts what it produces (fields of the [`Outcome`]).
struct Slots<'o> {
    certificate: &'o mut Option<verify::Certificate>,
    sampled: &'o mut Option<verify::sampled::SampledCertificate>,
    limits: &'o mut Option<Vec<sim::limits::ScenarioLimits>>,
    generated: &'o mut Option<Generated>,
    diagnostics: &'o mut Diagnostics,
    completed: &'o mut Vec<Stage>,
}

/// The checked spec, its derivation and design, and the stage gate of [`continue_with`].
type Designed<'a> = (
    &'a ir::Spec,
    &'a derive::Derivation,
    &'a synth::Design,
    &'a mut dyn FnMut(Stage) -> bool,
);

/// The stages from verify on, for a derivation and its design; `limits` yields the limit
/// check's result when that stage comes (computed beside, or then).
fn certify_onwards(
    slots: Slots<'_>,
    (spec, derivation, design, step): Designed<'_>,
    options: &Options,
    limits: impl FnOnce() -> Result<Vec<sim::limits::ScenarioLimits>, Diagnostics>,
) {
    if !step(Stage::Verify) {
        return;
    }
    let certificate = &*slots
        .certificate
        .insert(verify::certify(derivation, &design.gains));
    if let Some(d) = verify::to_diagnostic(certificate, spec.design.span) {
        slots.diagnostics.push(d);
        return;
    }
    slots.completed.push(Stage::Verify);

    if !step(Stage::Sampled) {
        return;
    }
    let sampled = &*slots.sampled.insert(verify::sampled::certify(
        derivation,
        &design.gains,
        timing(spec),
    ));
    let optimised = matches!(spec.design.epsilon, ir::EpsChoice::Optimise);
    if let Some(d) = verify::sampled::to_diagnostic(sampled, spec.design.span, optimised) {
        slots.diagnostics.push(d);
        return;
    }
    slots.completed.push(Stage::Sampled);

    if !step(Stage::Limits) {
        return;
    }
    match limits() {
        Ok(checks) => *slots.limits = Some(checks),
        Err(diags) => {
            slots.diagnostics.extend(diags);
            return;
        }
    }
    slots.completed.push(Stage::Limits);

    if !step(Stage::Generate) {
        return;
    }
    let summary = DesignSummary::new(design, certificate).with_sampled(sampled);
    match codegen::generate(spec, &summary, &options.codegen, &options.file_name) {
        Ok(g) => {
            *slots.generated = Some(g);
            slots.completed.push(Stage::Generate);
        }
        Err(d) => slots.diagnostics.push(d),
    }
}

/// How the spec says the controller runs (`controller { rate ... }`), if it says.
pub fn timing(spec: &ir::Spec) -> Option<verify::sampled::Timing> {
    spec.design
        .controller
        .as_ref()
        .map(|c| verify::sampled::Timing {
            period: c.period,
            delay: c.delay as usize,
        })
}

/// The design stage as the pipeline runs it: the optimised eps choice must keep every
/// scenario run within its actuator limits (method.md section 8) and, when the spec declares
/// a rate, the sampled loop stable at it (issue 13 item 3), so synthesis gets a feasibility
/// test built here from the simulator and the sampled-data screen.
fn design(spec: &ir::Spec, derivation: &derive::Derivation) -> Result<synth::Design, Diagnostics> {
    // Built only for specs with limits (it compiles the model's Jacobian programs).
    let limits = sim::limits::has_limits(spec).then(|| Limits(sim::limits::LimitSearch::new(spec)));
    let sampled = timing(spec).map(|t| verify::sampled::feasibility(derivation, t));
    let tests = DesignTests {
        limits: limits.as_ref(),
        sampled: sampled.as_ref().map(|f| f as &GainTest<'_>),
    };
    let feasible =
        (limits.is_some() || sampled.is_some()).then_some(&tests as synth::Feasibility<'_>);
    let mut design = synth::design_with(spec, derivation, feasible)?;
    if sampled.is_some() {
        // Synthesis labels a design that passed the test as within the actuator limits; say
        // what the test was.
        let constraint = if limits.is_some() {
            "within the scenarios' actuator limits, stable at the controller's sample rate"
        } else {
            "stable at the controller's sample rate"
        };
        for step in &mut design.steps {
            if let synth::Rule::Optimised {
                gain_bound,
                limits: true,
            } = step.rule
            {
                step.rule = synth::Rule::Constrained {
                    gain_bound,
                    constraint: constraint.into(),
                };
            }
        }
    }
    Ok(design)
}

/// The simulator's actuator-limit search as the test synthesis calls.
struct Limits<'a>(sim::limits::LimitSearch<'a>);

/// The tests a design must pass: the sampled loop stable at the declared rate (a cheap grid
/// screen, checked first) and the actuator limits.
struct DesignTests<'a, 'b> {
    limits: Option<&'b Limits<'a>>,
    sampled: Option<&'b GainTest<'a>>,
}

/// A yes-or-no test of gains.
type GainTest<'a> = dyn Fn(&[f64]) -> bool + 'a;

impl synth::optimise::DesignTest for DesignTests<'_, '_> {
    fn screen(&self, gains: &[f64]) -> bool {
        self.sampled.is_none_or(|f| f(gains)) && self.limits.is_none_or(|l| l.screen(gains))
    }
    fn confirm(&self, gains: &[f64]) -> bool {
        self.sampled.is_none_or(|f| f(gains)) && self.limits.is_none_or(|l| l.confirm(gains))
    }
    fn account(&self) -> Option<String> {
        self.limits.and_then(|l| l.account())
    }
    fn measure(&self, gains: &[f64], all: bool) -> Option<f64> {
        // A design unstable at the sample rate is far outside whatever its peaks are.
        let limits = self.limits?;
        if self.sampled.is_some_and(|f| !f(gains)) {
            return Some(f64::INFINITY);
        }
        limits.measure(gains, all)
    }
}

impl synth::optimise::DesignTest for Limits<'_> {
    fn screen(&self, gains: &[f64]) -> bool {
        self.0.screen(gains)
    }
    fn confirm(&self, gains: &[f64]) -> bool {
        self.0.confirm(gains)
    }
    fn account(&self) -> Option<String> {
        Some(self.0.account())
    }
    fn measure(&self, gains: &[f64], all: bool) -> Option<f64> {
        self.0.measure(gains, all)
    }
}

/// Renders the outcome's diagnostics for a terminal (the text `robc check` prints).
pub fn render(file_name: &str, outcome: &Outcome, colour: bool) -> String {
    diag::render::for_terminal(file_name, &outcome.source, &outcome.diagnostics, colour)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The limit check that runs beside the certificates gives what the stages give one
    /// after the other, and the pipeline reports it after them, in stage order.
    #[test]
    fn the_limit_check_beside_the_certificates_is_the_sequential_one() {
        for path in ["examples/f16.rt", "examples/ramp_satellite.rt"] {
            let src = std::fs::read_to_string(path).expect("example");
            let announced = std::cell::RefCell::new(Vec::new());
            let on_stage = |s: Stage| announced.borrow_mut().push(s);
            let outcome = run(
                path,
                &src,
                &Options {
                    on_stage: Some(&on_stage),
                    ..Options::default()
                },
            );
            assert!(outcome.is_ok(), "{path}: {:?}", outcome.diagnostics);
            assert_eq!(outcome.completed, Stage::ALL[..6], "{path}");
            assert_eq!(*announced.borrow(), Stage::ALL[..6], "{path}");
            let spec = outcome.spec.as_ref().expect("checked");
            let d = outcome.derivation.as_ref().expect("derived");
            let gains = &outcome.design.as_ref().expect("designed").gains;
            assert!(sim::limits::has_limits(spec), "{path} has limits");
            assert_eq!(
                format!("{:?}", outcome.certificate),
                format!("{:?}", Some(verify::certify(d, gains))),
                "{path}"
            );
            assert_eq!(
                outcome.sampled.as_ref(),
                Some(&verify::sampled::certify(d, gains, timing(spec))),
                "{path}"
            );
            assert_eq!(
                outcome.limits,
                Some(sim::limits::check_all(spec, gains).expect("simulates")),
                "{path}"
            );
        }
    }

    /// A certificate that fails stops the pipeline before the limits, even when their
    /// check already ran beside it.
    #[test]
    fn a_failed_certificate_reports_no_limits() {
        let src = std::fs::read_to_string("examples/f16.rt").expect("example");
        // The paper's design diverges at 1 kHz (method.md section 6a): E0420 at stage
        // sampled, after the design.
        let src = src.replace(
            "epsilon = [0.9, 0.12, 0.0004]",
            "epsilon = [0.9, 0.12, 0.0004]\n    controller { rate 1 kHz }",
        );
        let outcome = run("f16.rt", &src, &Options::default());
        let codes: Vec<&str> = outcome.diagnostics.iter().map(|d| d.code).collect();
        assert_eq!(codes, ["E0420"]);
        assert!(outcome.design.is_some() && outcome.sampled.is_some());
        assert!(outcome.limits.is_none());
        assert_eq!(outcome.completed, Stage::ALL[..4]);
    }
}
