//! Scenario checks for `sema`: `ast::Scenario` -> `ir::Scenario`, with units converted to
//! SI f64 (seconds, hertz, radians, radians per second). Implements the scenario part of
//! language.md and method.md section 9.

use super::names::suggestion;
use super::{Checker, Role, given_twice, out_of_range, show_qty};
use crate::diag::{Diagnostic, Span};
use crate::ir;
use crate::numeric::math;
use crate::syntax::ast::{self, ArgValue, Qty, RunValueAst, ScenarioItem, SignalCall, Unit};
use crate::syntax::input_limits::{MAX_DECLS, MAX_SAMPLES};
use std::collections::BTreeMap;

/// What a quantity measures; decides which units it accepts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Dim {
    /// A plain number (no unit).
    Plain,
    Time,
    Frequency,
    /// An amplitude or position: plain, or an angle (deg, rad).
    Angle,
    /// A rate: plain, or deg/s, rad/s.
    Rate,
    /// A controller's sample period: plain (s), or s, ms, us.
    SamplePeriod,
    /// A controller's sample rate: plain (Hz), or Hz, kHz.
    SampleRate,
}

impl Dim {
    fn units(self) -> &'static str {
        match self {
            Dim::Plain => "no unit",
            Dim::Time => "s or ms",
            Dim::Frequency => "Hz",
            Dim::Angle => "deg or rad",
            Dim::Rate => "deg/s or rad/s",
            Dim::SamplePeriod => "s, ms or us",
            Dim::SampleRate => "Hz or kHz",
        }
    }
}

/// The SI value of a quantity, or E0218 if its unit does not fit.
pub(super) fn si(cx: &mut Checker, q: &Qty, dim: Dim) -> Option<f64> {
    let v = q.value.to_f64();
    let Some((unit, uspan)) = q.unit else {
        return Some(v);
    };
    let deg = std::f64::consts::PI / 180.0;
    let value = match (dim, unit) {
        (Dim::Time, Unit::Second) => Some(v),
        (Dim::Time, Unit::Millisecond) => Some(v / 1000.0),
        (Dim::Frequency, Unit::Hertz) => Some(v),
        (Dim::Angle, Unit::Degree) => Some(v * deg),
        (Dim::Angle, Unit::Radian) => Some(v),
        (Dim::Rate, Unit::DegreePerSecond) => Some(v * deg),
        (Dim::Rate, Unit::RadianPerSecond) => Some(v),
        (Dim::SamplePeriod, Unit::Second) => Some(v),
        (Dim::SamplePeriod, Unit::Millisecond) => Some(v / 1e3),
        (Dim::SamplePeriod, Unit::Microsecond) => Some(v / 1e6),
        (Dim::SampleRate, Unit::Hertz) => Some(v),
        (Dim::SampleRate, Unit::Kilohertz) => Some(v * 1e3),
        _ => None,
    };
    if value.is_none() {
        cx.error(
            Diagnostic::error(
                "E0218",
                format!("the unit `{}` does not fit here", unit.text()),
            )
            .with_primary(uspan, format!("expected {}", dim.units()))
            .with_help("write a plain number (SI units) or a unit of the right kind"),
        );
    }
    value
}

/// One formal parameter of a signal shape.
struct Formal {
    name: &'static str,
    dim: Dim,
    default: Option<f64>,
}

const fn req(name: &'static str, dim: Dim) -> Formal {
    Formal {
        name,
        dim,
        default: None,
    }
}
const fn opt(name: &'static str, dim: Dim, default: f64) -> Formal {
    Formal {
        name,
        dim,
        default: Some(default),
    }
}

const REFERENCE_SHAPES: &[&str] = &["step", "ramp", "poly"];
const DISTURBANCE_SHAPES: &[&str] = &["step", "one_minus_cosine", "sine", "table", "dryden"];

/// Binds positional and named arguments to formals; reports E0114 (unknown name), E0115
/// (missing), E0116 (given twice or of the wrong form) and E0107 (too many).
fn bind(cx: &mut Checker, call: &SignalCall, formals: &[Formal]) -> Option<Vec<f64>> {
    let mut slots: Vec<Option<(f64, Span)>> = vec![None; formals.len()];
    let mut ok = true;
    let mut positional = 0usize;
    for a in &call.args {
        let ArgValue::Qty(q) = &a.value else {
            cx.error(
                Diagnostic::error("E0116", "a point `(t, v)` is allowed only in `table(...)`")
                    .with_primary(a.span, "unexpected point")
                    .with_help("give a number here"),
            );
            ok = false;
            continue;
        };
        let Some(index) = formal_index(cx, call, formals, a, &mut positional) else {
            ok = false;
            continue;
        };
        if let Some((_, first)) = slots[index] {
            cx.error(
                Diagnostic::error(
                    "E0116",
                    format!("argument `{}` is given twice", formals[index].name),
                )
                .with_primary(a.span, "given again here")
                .with_secondary(first, "first given here"),
            );
            ok = false;
            continue;
        }
        match si(cx, q, formals[index].dim) {
            Some(v) => slots[index] = Some((v, a.span)),
            None => ok = false,
        }
    }
    let mut out = Vec::new();
    for (f, s) in formals.iter().zip(&slots) {
        match (s, f.default) {
            (Some((v, _)), _) => out.push(*v),
            (None, Some(d)) => out.push(d),
            (None, None) => {
                if ok {
                    cx.error(
                        Diagnostic::error(
                            "E0115",
                            format!("`{}` needs the argument `{}`", call.name.name, f.name),
                        )
                        .with_primary(call.span, format!("`{}` is missing", f.name))
                        .with_help(format!("add `{} = ...`", f.name)),
                    );
                }
                ok = false;
            }
        }
    }
    ok.then_some(out)
}

/// The formal argument that argument `a` of `call` binds: the one it names (E0114 for a
/// name `call` does not take), else the next positional one (E0107 past the last).
/// `positional` counts the positional arguments so far.
fn formal_index(
    cx: &mut Checker,
    call: &SignalCall,
    formals: &[Formal],
    a: &ast::Arg,
    positional: &mut usize,
) -> Option<usize> {
    let Some(n) = &a.name else {
        *positional += 1;
        if *positional > formals.len() {
            cx.error(
                Diagnostic::error(
                    "E0107",
                    format!(
                        "`{}` takes at most {} arguments",
                        call.name.name,
                        formals.len()
                    ),
                )
                .with_primary(a.span, "one argument too many"),
            );
            return None;
        }
        return Some(*positional - 1);
    };
    if let Some(i) = formals.iter().position(|f| f.name == n.name) {
        return Some(i);
    }
    let help = suggestion(&n.name, formals.iter().map(|f| f.name)).unwrap_or_else(|| {
        format!(
            "`{}` takes {}",
            call.name.name,
            formals
                .iter()
                .map(|f| format!("`{}`", f.name))
                .collect::<Vec<_>>()
                .join(", ")
        )
    });
    cx.error(
        Diagnostic::error(
            "E0114",
            format!("`{}` has no argument `{}`", call.name.name, n.name),
        )
        .with_primary(n.span, "unknown argument")
        .with_help(help),
    );
    None
}

fn unknown_shape(cx: &mut Checker, call: &SignalCall, shapes: &[&str], what: &str) {
    let help = suggestion(&call.name.name, shapes.iter().copied())
        .unwrap_or_else(|| format!("{what} is one of {}", shapes.join(", ")));
    cx.error(
        Diagnostic::error("E0113", format!("unknown signal `{}`", call.name.name))
            .with_primary(call.name.span, format!("not a {what}"))
            .with_help(help),
    );
}

fn reference(cx: &mut Checker, call: &SignalCall) -> Option<ir::Reference> {
    match call.name.name.as_str() {
        "step" => bind(
            cx,
            call,
            &[req("amplitude", Dim::Angle), opt("start", Dim::Time, 0.0)],
        )
        .map(|v| ir::Reference::Step {
            amplitude: v[0],
            start: v[1],
        }),
        "ramp" => bind(
            cx,
            call,
            &[req("slope", Dim::Rate), opt("start", Dim::Time, 0.0)],
        )
        .map(|v| ir::Reference::Ramp {
            slope: v[0],
            start: v[1],
        }),
        "poly" => {
            let mut coeffs = Vec::new();
            let mut ok = true;
            for a in &call.args {
                match (&a.name, &a.value) {
                    (None, ArgValue::Qty(q)) => match si(cx, q, Dim::Plain) {
                        Some(v) => coeffs.push(v),
                        None => ok = false,
                    },
                    _ => {
                        cx.error(
                            Diagnostic::error(
                                "E0116",
                                "`poly` takes plain coefficients c0, c1, ...",
                            )
                            .with_primary(a.span, "expected a number")
                            .with_help("write e.g. `poly(0, 0.1, 0.01)` for 0 + 0.1 t + 0.01 t^2"),
                        );
                        ok = false;
                    }
                }
            }
            if coeffs.is_empty() && ok {
                cx.error(
                    Diagnostic::error("E0115", "`poly` needs at least one coefficient")
                        .with_primary(call.span, "no coefficients"),
                );
                ok = false;
            }
            ok.then_some(ir::Reference::Poly(coeffs))
        }
        _ => {
            unknown_shape(cx, call, REFERENCE_SHAPES, "reference shape");
            None
        }
    }
}

fn disturbance(cx: &mut Checker, call: &SignalCall, duration: f64) -> Option<ir::SignalShape> {
    use ir::SignalShape as S;
    match call.name.name.as_str() {
        "step" => bind(
            cx,
            call,
            &[req("amplitude", Dim::Angle), opt("start", Dim::Time, 0.0)],
        )
        .map(|v| S::Step {
            amplitude: v[0],
            start: v[1],
        }),
        "one_minus_cosine" => bind(
            cx,
            call,
            &[
                req("amplitude", Dim::Angle),
                opt("start", Dim::Time, 0.0),
                req("length", Dim::Time),
            ],
        )
        .map(|v| S::OneMinusCosine {
            amplitude: v[0],
            start: v[1],
            length: v[2],
        }),
        "sine" => bind(
            cx,
            call,
            &[
                req("amplitude", Dim::Angle),
                req("frequency", Dim::Frequency),
                opt("phase", Dim::Angle, 0.0),
                opt("start", Dim::Time, 0.0),
                opt("stop", Dim::Time, duration),
            ],
        )
        .map(|v| S::Sine {
            amplitude: v[0],
            frequency: v[1],
            phase: v[2],
            start: v[3],
            stop: v[4],
        }),
        "dryden" => dryden(cx, call),
        "table" => table(cx, call),
        _ => {
            unknown_shape(cx, call, DISTURBANCE_SHAPES, "disturbance shape");
            None
        }
    }
}

/// `dryden(sigma, length, airspeed, seed)`: positive length scale and airspeed, a whole
/// seed (E0217 otherwise).
fn dryden(cx: &mut Checker, call: &SignalCall) -> Option<ir::SignalShape> {
    use ir::SignalShape as S;
    let v = bind(
        cx,
        call,
        &[
            req("sigma", Dim::Plain),
            req("length", Dim::Plain),
            req("airspeed", Dim::Plain),
            opt("seed", Dim::Plain, 0.0),
        ],
    )?;
    let seed = v[3];
    if !(seed >= 0.0 && seed.fract() == 0.0 && seed < 1.8e19) {
        cx.error(out_of_range(
            call.span,
            "the Dryden seed",
            "a whole number >= 0",
        ));
        return None;
    }
    if v[1] <= 0.0 || v[2] <= 0.0 {
        cx.error(out_of_range(
            call.span,
            "the Dryden length scale and airspeed",
            "positive numbers",
        ));
        return None;
    }
    Some(S::Dryden {
        sigma: v[0],
        length_scale: v[1],
        airspeed: v[2],
        seed: seed as u64,
    })
}

/// `table((t, v), ...)`: at least one point (E0115), points only (E0116), times increasing
/// (E0217).
fn table(cx: &mut Checker, call: &SignalCall) -> Option<ir::SignalShape> {
    use ir::SignalShape as S;
    let mut points = Vec::new();
    let mut ok = true;
    for a in &call.args {
        match (&a.name, &a.value) {
            (None, ArgValue::Point(t, y, _)) => {
                let t = si(cx, t, Dim::Time);
                let y = si(cx, y, Dim::Angle);
                match (t, y) {
                    (Some(t), Some(y)) => {
                        if let Some(&(prev, _)) = points.last()
                            && t <= prev
                        {
                            cx.error(out_of_range(
                                a.span,
                                "a table time",
                                "times in increasing order",
                            ));
                            ok = false;
                        }
                        points.push((t, y));
                    }
                    _ => ok = false,
                }
            }
            _ => {
                cx.error(
                    Diagnostic::error("E0116", "`table` takes points `(t, v)`")
                        .with_primary(a.span, "expected `(t, v)`")
                        .with_help("write e.g. `table((0, 0), (1, 2.5), (3, 0))`"),
                );
                ok = false;
            }
        }
    }
    if points.is_empty() && ok {
        cx.error(
            Diagnostic::error("E0115", "`table` needs at least one point")
                .with_primary(call.span, "no points"),
        );
        ok = false;
    }
    ok.then_some(S::Table(points))
}

/// Looks a scenario name up: E0105 if it does not exist, E0103 if it has another role.
fn lookup(cx: &mut Checker, name: &ast::Ident, role: Role, what: &str) -> Option<usize> {
    match cx.syms.get(&name.name).copied() {
        Some(sym) if sym.role == role => Some(sym.index),
        Some(sym) => {
            let d = cx.wrong_role(&name.name, name.span, sym, what, &role.a_noun());
            cx.error(d);
            None
        }
        None => {
            let candidates: Vec<&str> = cx
                .syms
                .iter()
                .filter(|(_, s)| s.role == role)
                .map(|(n, _)| n.as_str())
                .collect();
            let help = suggestion(&name.name, candidates.iter().copied()).unwrap_or_else(|| {
                if candidates.is_empty() {
                    format!("the model declares no {}", role.noun())
                } else {
                    format!("the model's {}s: {}", role.noun(), candidates.join(", "))
                }
            });
            cx.error(
                Diagnostic::error(
                    "E0105",
                    format!(
                        "the scenario names `{}`, which the model does not declare",
                        name.name
                    ),
                )
                .with_primary(
                    name.span,
                    format!("no {} is called `{}`", role.noun(), name.name),
                )
                .with_help(help),
            );
            None
        }
    }
}

pub(super) fn interval(
    cx: &mut Checker,
    lo: &Qty,
    hi: &Qty,
    dim: Dim,
    what: &str,
) -> Option<(f64, f64)> {
    let a = si(cx, lo, dim);
    let b = si(cx, hi, dim);
    let (a, b) = (a?, b?);
    let span = lo.span.to(hi.span);
    if a > b {
        cx.error(
            Diagnostic::error("E0201", format!("{what} is empty"))
                .with_primary(span, format!("{} > {}", show_qty(lo), show_qty(hi)))
                .with_help("write the smaller bound first"),
        );
        return None;
    }
    if a == b {
        cx.error(
            Diagnostic::error("E0202", format!("{what} has no width"))
                .with_primary(span, "both bounds are equal"),
        );
        return None;
    }
    Some((a, b))
}

/// The position range and rate bound of `limit NAME in [lo, hi] rate R` (scenario state
/// limits and the controller's command limit): angles for the range, a positive rate, and
/// at least one of the two. None when something was reported.
pub(super) fn limit_bounds(
    cx: &mut Checker,
    name: &str,
    range: Option<&(Qty, Qty)>,
    rate: Option<&Qty>,
    span: Span,
) -> Option<(Option<f64>, Option<f64>, Option<f64>)> {
    let mut ok = true;
    let (mut min, mut max, mut r) = (None, None, None);
    if let Some((lo, hi)) = range {
        match interval(cx, lo, hi, Dim::Angle, "the limit interval") {
            Some((a, b)) => (min, max) = (Some(a), Some(b)),
            None => ok = false,
        }
    }
    if let Some(q) = rate {
        match si(cx, q, Dim::Rate) {
            Some(v) if v > 0.0 => r = Some(v),
            Some(_) => {
                cx.error(out_of_range(q.span, "the rate limit", "a positive rate"));
                ok = false;
            }
            None => ok = false,
        }
    }
    if range.is_none() && rate.is_none() {
        cx.error(
            Diagnostic::error("E0115", "a limit needs `in [lo, hi]`, `rate R` or both")
                .with_primary(span, "nothing is limited")
                .with_help(format!(
                    "e.g. `limit {name} in [-25 deg, 25 deg] rate 60 deg/s`"
                )),
        );
        ok = false;
    }
    ok.then_some((min, max, r))
}

/// Records a once-only item; reports E0111 if it was given before.
pub(super) fn once(
    cx: &mut Checker,
    seen: &mut BTreeMap<String, Span>,
    key: String,
    span: Span,
    what: &str,
) -> bool {
    if let Some(first) = seen.get(&key) {
        cx.error(given_twice(span, *first, what));
        false
    } else {
        seen.insert(key, span);
        true
    }
}

/// A round step (1, 2 or 5 times a power of ten, in s or ms) that keeps a run of `duration`
/// seconds within the sample limit, for the help of E0006.
fn suggested_step(duration: f64) -> String {
    for e in -3i32..=30 {
        for m in [1u64, 2, 5] {
            let v = m as f64 * math::powi(10f64, e);
            if duration / v <= MAX_SAMPLES {
                return match e {
                    ..0 => format!("{} ms", m * 10u64.pow((e + 3) as u32)),
                    _ => format!("{} s", m as f64 * math::powi(10f64, e)),
                };
            }
        }
    }
    "1e30 s".into()
}

/// Checks one scenario against the checked model and design.
/// What a scenario's items gave so far (after its timing).
struct Parts {
    reference: Option<ir::Reference>,
    disturbances: Vec<(usize, ir::SignalShape)>,
    faults: Vec<ir::Fault>,
    limits: ir::ActuatorLimits,
    runs: Vec<ir::Run>,
    integrator: Option<ir::Integrator>,
    /// False once an item had an error (the scenario is then not returned).
    ok: bool,
}

/// The checked scenario, or None after an error (every error found is in `cx.diags`).
/// Passes, in the order that fixes the order of the diagnostics: the timing (duration
/// first: other items, such as a sine's `stop`, default to it; then the output step), every
/// other item with one function per kind, the total work of its runs, and its reference.
pub(super) fn check(cx: &mut Checker, s: &ast::Scenario) -> Option<ir::Scenario> {
    let mut seen: BTreeMap<String, Span> = BTreeMap::new();
    let Timing {
        duration,
        duration_span,
        step,
        mut ok,
    } = timing_items(cx, s, &mut seen);
    if duration.is_none() && !seen.contains_key("duration") {
        cx.error(
            Diagnostic::error(
                "E0110",
                format!("scenario `{}` has no duration", s.name.name),
            )
            .with_primary(s.name.span, "no `duration` in this scenario")
            .with_help("add e.g. `duration 10 s`"),
        );
        ok = false;
    }
    let dur = duration.unwrap_or(1.0);
    let (step_value, step_ok) = output_step(cx, step, dur, duration_span);
    let mut parts = Parts {
        reference: None,
        disturbances: Vec::new(),
        faults: Vec::new(),
        limits: ir::ActuatorLimits::default(),
        runs: Vec::new(),
        integrator: None,
        ok: ok && step_ok,
    };
    for item in &s.items {
        scenario_item(cx, item, dur, &mut seen, &mut parts);
    }
    if parts.runs.len() > MAX_DECLS {
        parts.ok = false;
    }
    if parts.ok && !runs_within_budget(cx, s, &parts.runs, dur, step_value) {
        parts.ok = false;
    }
    if parts.reference.is_none() && !seen.contains_key("reference") {
        let output = cx.output.as_ref().map(|(n, _)| n.clone());
        cx.error(
            Diagnostic::error(
                "E0110",
                format!("scenario `{}` has no reference", s.name.name),
            )
            .with_primary(s.name.span, "no `reference` in this scenario")
            .with_help(format!(
                "add e.g. `reference {} = step(1)`",
                output.as_deref().unwrap_or("OUTPUT")
            )),
        );
        parts.ok = false;
    }
    if !parts.ok {
        return None;
    }
    Some(ir::Scenario {
        name: s.name.name.clone(),
        title: s.title.as_ref().map(|t| t.value.clone()),
        span: s.span,
        duration: duration?,
        step: step_value,
        reference: parts.reference?,
        disturbances: parts.disturbances,
        faults: parts.faults,
        limits: parts.limits,
        runs: parts.runs,
        integrator: parts.integrator,
    })
}

/// A scenario's `duration` and `step` as given.
struct Timing {
    duration: Option<f64>,
    duration_span: Option<Span>,
    /// The output step with its span.
    step: Option<(f64, Span)>,
    /// Whether both checked.
    ok: bool,
}

/// `duration T` and `step h`, each once and a positive time.
fn timing_items(cx: &mut Checker, s: &ast::Scenario, seen: &mut BTreeMap<String, Span>) -> Timing {
    let mut ok = true;
    let mut duration = None;
    let mut duration_span = None;
    let mut step = None;
    for item in &s.items {
        match item {
            ScenarioItem::Duration { value, span } => {
                if once(cx, seen, "duration".into(), *span, "`duration`") {
                    match si(cx, value, Dim::Time) {
                        Some(v) if v > 0.0 && v.is_finite() => {
                            duration = Some(v);
                            duration_span = Some(value.span);
                        }
                        Some(_) => {
                            cx.error(out_of_range(value.span, "the duration", "a positive time"));
                            ok = false;
                        }
                        None => ok = false,
                    }
                } else {
                    ok = false;
                }
            }
            ScenarioItem::Step { value, span } => {
                if once(cx, seen, "step".into(), *span, "`step`") {
                    match si(cx, value, Dim::Time) {
                        Some(v) if v > 0.0 && v.is_finite() => step = Some((v, value.span)),
                        Some(_) => {
                            cx.error(out_of_range(value.span, "the step", "a positive time"));
                            ok = false;
                        }
                        None => ok = false,
                    }
                } else {
                    ok = false;
                }
            }
            _ => {}
        }
    }
    Timing {
        duration,
        duration_span,
        step,
        ok,
    }
}

/// The output sample interval: the given step (no longer than the duration, at most
/// `MAX_SAMPLES` samples: E0006) or the default, min(duration / 1000, 1 ms), under the same
/// limit (issue 14 item 2). The value, and whether it checked.
fn output_step(
    cx: &mut Checker,
    step: Option<(f64, Span)>,
    dur: f64,
    duration_span: Option<Span>,
) -> (f64, bool) {
    let mut ok = true;
    let v = match step {
        Some((v, span)) => {
            if v > dur {
                cx.error(out_of_range(
                    span,
                    "the step",
                    "a time no longer than the duration",
                ));
                ok = false;
            } else if dur / v > MAX_SAMPLES {
                cx.error(
                    Diagnostic::error("E0006", "too many output samples")
                        .with_primary(span, format!("duration / step is more than {MAX_SAMPLES:e}"))
                        .with_help("use a larger step: it is the output sample interval, not the integrator's step"),
                );
                ok = false;
            }
            v
        }
        None => {
            let v = (dur / 1000.0).min(0.001);
            // The limit holds for the default step too (issue 14 item 2): a long duration
            // with the default 1 ms step would otherwise pass here and exhaust memory later.
            if let Some(span) = duration_span
                && dur / v > MAX_SAMPLES
            {
                cx.error(
                    Diagnostic::error("E0006", "too many output samples")
                        .with_primary(
                            span,
                            format!(
                                "with the default step of 1 ms this is {:.3e} samples, more than {MAX_SAMPLES:e}",
                                dur / v
                            ),
                        )
                        .with_help(format!(
                            "give a larger output sample interval, e.g. `step {}`, or a shorter duration",
                            suggested_step(dur)
                        )),
                );
                ok = false;
            }
            v
        }
    };
    (v, ok)
}

/// One item of a scenario other than its timing, checked into `parts`.
fn scenario_item(
    cx: &mut Checker,
    item: &ScenarioItem,
    dur: f64,
    seen: &mut BTreeMap<String, Span>,
    parts: &mut Parts,
) {
    match item {
        ScenarioItem::Duration { .. } | ScenarioItem::Step { .. } => {}
        ScenarioItem::Reference { name, signal, span } => {
            if !once(cx, seen, "reference".into(), *span, "`reference`") {
                parts.ok = false;
                return;
            }
            let output = cx.output.as_ref().map(|(n, _)| n.clone());
            if cx.syms.contains_key(&name.name) || Some(&name.name) == output.as_ref() {
                parts.ok &= cx.check_tracked(name, "reference");
            } else {
                lookup(cx, name, Role::State, "a reference");
                parts.ok = false;
            }
            match reference(cx, signal) {
                Some(r) => parts.reference = Some(r),
                None => parts.ok = false,
            }
        }
        ScenarioItem::Disturbance { name, signal, span } => {
            disturbance_item(cx, name, signal, *span, dur, seen, parts)
        }
        ScenarioItem::Fault {
            input,
            efficiency,
            start,
            end,
            span,
        } => match fault(cx, input, efficiency, start, end, *span) {
            Some(f) => parts.faults.push(f),
            None => parts.ok = false,
        },
        ScenarioItem::Limit {
            state,
            range,
            rate,
            span,
        } => limit_item(cx, state, range.as_ref(), rate.as_ref(), *span, seen, parts),
        ScenarioItem::RunValues { param, values, .. } => run_values(cx, param, values, parts),
        ScenarioItem::RunGrid { count, .. } => {
            let n = count.value.to_f64();
            if count.unit.is_some() || !((1.0..=50.0).contains(&n) && n.fract() == 0.0) {
                cx.error(out_of_range(
                    count.span,
                    "the grid size",
                    "a whole number from 1 to 50",
                ));
                parts.ok = false;
            } else {
                parts.runs.push(ir::Run::Grid(n as u32));
            }
        }
        ScenarioItem::Integrator { name, span } => {
            if !once(cx, seen, "integrator".into(), *span, "`integrator`") {
                parts.ok = false;
                return;
            }
            parts.integrator = integrator(cx, name);
            parts.ok &= parts.integrator.is_some();
        }
    }
}

/// `disturbance NAME = signal(...)`: a declared disturbance, one signal each.
fn disturbance_item(
    cx: &mut Checker,
    name: &ast::Ident,
    signal: &SignalCall,
    span: Span,
    dur: f64,
    seen: &mut BTreeMap<String, Span>,
    parts: &mut Parts,
) {
    let index = lookup(cx, name, Role::Disturbance, "`disturbance NAME = ...`");
    let shape = disturbance(cx, signal, dur);
    match (index, shape) {
        (Some(i), Some(sh)) => {
            if once(
                cx,
                seen,
                format!("disturbance {i}"),
                span,
                &format!("a signal for `{}`", name.name),
            ) {
                parts.disturbances.push((i, sh));
            } else {
                parts.ok = false;
            }
        }
        _ => parts.ok = false,
    }
}

/// `limit STATE in [lo, hi] rate R`: a declared state, one limit each.
fn limit_item(
    cx: &mut Checker,
    state: &ast::Ident,
    range: Option<&(Qty, Qty)>,
    rate: Option<&Qty>,
    span: Span,
    seen: &mut BTreeMap<String, Span>,
    parts: &mut Parts,
) {
    let index = lookup(cx, state, Role::State, "`limit`");
    let bounds = limit_bounds(cx, &state.name, range, rate, span);
    match (bounds, index) {
        (Some((min, max, r)), Some(i)) => {
            if once(
                cx,
                seen,
                format!("limit {i}"),
                span,
                &format!("a limit on `{}`", state.name),
            ) {
                parts.limits.entries.push(ir::Limit {
                    state: i,
                    min,
                    max,
                    rate: r,
                    span,
                });
            } else {
                parts.ok = false;
            }
        }
        _ => parts.ok = false,
    }
}

/// `fault INPUT efficiency e during [start, end]`: the model's input, 0 <= e <= 1 (E0217
/// otherwise) and a time window.
fn fault(
    cx: &mut Checker,
    input: &ast::Ident,
    efficiency: &Qty,
    start: &Qty,
    end: &Qty,
    span: Span,
) -> Option<ir::Fault> {
    let is_input = lookup(cx, input, Role::Input, "`fault`").is_some();
    let eta = si(cx, efficiency, Dim::Plain);
    let window = interval(cx, start, end, Dim::Time, "the fault window");
    if let Some(e) = eta
        && !(0.0..=1.0).contains(&e)
    {
        cx.error(out_of_range(
            efficiency.span,
            "the efficiency",
            "a number from 0 to 1 (1 = healthy)",
        ));
        return None;
    }
    match (is_input, eta, window) {
        (true, Some(efficiency), Some((start, end))) => Some(ir::Fault {
            efficiency,
            start,
            end,
            span,
        }),
        _ => None,
    }
}

/// `run PARAM at v1, v2, ...`: `min`, `nominal`, `max` or numbers inside the parameter's
/// interval (E0113, E0219). The values that checked are kept (as before) with `parts.ok`
/// false after an error.
fn run_values(cx: &mut Checker, param: &ast::Ident, values: &[RunValueAst], parts: &mut Parts) {
    let Some(p) = lookup(cx, param, Role::Param, "`run`") else {
        parts.ok = false;
        return;
    };
    // A parameter whose interval has errors (already reported): skip its values.
    let Some(info) = cx.param_ranges.get(p).cloned().flatten() else {
        parts.ok = false;
        return;
    };
    let (lo, hi) = (info.min.to_f64(), info.max.to_f64());
    let mut vals = Vec::new();
    for v in values {
        let value = match v {
            RunValueAst::Name(n) => run_value_name(cx, n),
            RunValueAst::Qty(q) => match si(cx, q, Dim::Plain) {
                Some(x) if x >= lo && x <= hi => Some(ir::RunValue::Value(x)),
                Some(_) => {
                    cx.error(
                        Diagnostic::error(
                            "E0219",
                            format!(
                                "run value {} is outside the interval of `{}`",
                                show_qty(q),
                                info.name
                            ),
                        )
                        .with_primary(q.span, format!("not in [{lo}, {hi}]"))
                        .with_secondary(info.span, "the interval is declared here")
                        .with_help("robc certifies the design only on the declared box Q"),
                    );
                    None
                }
                None => None,
            },
        };
        match value {
            Some(v) => vals.push(v),
            None => parts.ok = false,
        }
    }
    parts.runs.push(ir::Run::Values {
        param: p,
        values: vals,
    });
}

/// The value a keyword names in `table`, or a coded error (`code`, "unknown NOUN `x`",
/// labelled `label`) with a did-you-mean among the table's keywords, else `fallback`.
pub(super) fn keyword<T: Copy>(
    cx: &mut Checker,
    name: &ast::Ident,
    table: &[(&str, T)],
    (code, noun, label, fallback): (&'static str, &str, &str, &str),
) -> Option<T> {
    if let Some((_, v)) = table.iter().find(|(k, _)| *k == name.name) {
        return Some(*v);
    }
    let help = suggestion(&name.name, table.iter().map(|(k, _)| *k))
        .unwrap_or_else(|| fallback.to_string());
    cx.error(
        Diagnostic::error(code, format!("unknown {noun} `{}`", name.name))
            .with_primary(name.span, label.to_string())
            .with_help(help),
    );
    None
}

/// `min`, `nominal` or `max` in a `run` line (E0113 for another name).
fn run_value_name(cx: &mut Checker, n: &ast::Ident) -> Option<ir::RunValue> {
    let table = [
        ("min", ir::RunValue::Min),
        ("nominal", ir::RunValue::Nominal),
        ("max", ir::RunValue::Max),
    ];
    let error = (
        "E0113",
        "run value",
        "not min, nominal, max or a number",
        "write `min`, `nominal`, `max` or a number",
    );
    keyword(cx, n, &table, error)
}

/// `integrator stiff | rk4 | dopri` (E0113 for another name).
fn integrator(cx: &mut Checker, name: &ast::Ident) -> Option<ir::Integrator> {
    let table = [
        ("stiff", ir::Integrator::Stiff),
        ("rk4", ir::Integrator::Rk4),
        ("dopri", ir::Integrator::DormandPrince),
    ];
    let error = (
        "E0113",
        "integrator",
        "not an integrator",
        "the integrators are stiff, rk4 and dopri",
    );
    keyword(cx, name, &table, error)
}

/// The total work of the scenario (issue 14 item 3): every run's samples are kept for the
/// CSV and the plots, so runs x samples is bounded (E0006), not only the samples of one run.
fn runs_within_budget(
    cx: &mut Checker,
    s: &ast::Scenario,
    runs: &[ir::Run],
    dur: f64,
    step_value: f64,
) -> bool {
    let n_params = cx.param_ranges.len() as i32;
    let run_count: f64 = runs
        .iter()
        .map(|r| match r {
            ir::Run::Values { values, .. } => values.len() as f64,
            ir::Run::Grid(k) => math::powi(f64::from(*k), n_params),
        })
        .sum::<f64>()
        .max(1.0);
    let samples = (dur / step_value).floor() + 1.0;
    if run_count <= 1.0 || run_count * samples <= MAX_SAMPLES {
        return true;
    }
    let span = s
        .items
        .iter()
        .find_map(|i| match i {
            ScenarioItem::RunGrid { span, .. } | ScenarioItem::RunValues { span, .. } => {
                Some(*span)
            }
            _ => None,
        })
        .unwrap_or(s.name.span);
    cx.error(
        Diagnostic::error("E0006", "too many output samples in all runs together")
            .with_primary(
                span,
                format!(
                    "{run_count} runs of {samples} samples each are {:.3e} samples, more than {MAX_SAMPLES:e}",
                    run_count * samples
                ),
            )
            .with_note("every run's samples are kept for the CSV and the plots, so the limit is on the total")
            .with_help("use fewer runs (a smaller `run grid`), a larger `step` or a shorter duration"),
    );
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The step E0006 suggests keeps the run within the limit, and is the smallest round
    /// one that does.
    #[test]
    fn the_suggested_step_keeps_the_run_within_the_sample_limit() {
        for (duration, want) in [
            (1e5, "10 ms"),
            (1.5e4, "2 ms"),
            (3e7, "5 s"),
            (1e9, "100 s"),
        ] {
            assert_eq!(suggested_step(duration), want, "{duration}");
        }
        for k in 0..200 {
            let duration = 1e4 * 1.1f64.powi(k);
            let text = suggested_step(duration);
            let (v, unit) = text.split_once(' ').unwrap();
            let v: f64 = v.parse().unwrap();
            let step = if unit == "ms" { v / 1000.0 } else { v };
            assert!(duration / step <= MAX_SAMPLES, "{duration}: {text}");
            // The round value below 1, 2 or 5 (times a power of ten) is 0.5, 1 or 2.
            let below = if text.starts_with('5') {
                step * 0.4
            } else {
                step * 0.5
            };
            assert!(
                duration / below > MAX_SAMPLES,
                "{duration}: {text} is not the smallest"
            );
        }
    }
}
