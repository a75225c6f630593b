//! The design block's `controller { ... }` for `sema` (issue 13): consumes the block's
//! statements, produces [`ir::Controller`] with SI values (the sample period in seconds, the
//! command's range in radians where `deg` was written). Implements the controller part of
//! docs/language.md.

use super::scenario::{Dim, limit_bounds, once, si};
use super::{Checker, Role, show_qty};
use crate::diag::{Diagnostic, Span};
use crate::ir;
use crate::syntax::ast::{ControllerItem, Ident, Qty};
use std::collections::BTreeMap;

/// The longest and shortest sample periods robc accepts, seconds. The shortest keeps the
/// largest-period search and the discretisation meaningful in double precision.
const MAX_PERIOD: f64 = 3600.0;
const MIN_PERIOD: f64 = 1e-9;

const ANTI_WINDUP: [(&str, ir::AntiWindup); 2] = [
    ("stop", ir::AntiWindup::Stop),
    ("none", ir::AntiWindup::None),
];

/// What a `controller` block's items set, as they are checked.
struct Parts<'a> {
    seen: BTreeMap<String, Span>,
    ok: bool,
    period: Option<f64>,
    /// The first of `rate` and `period`, with its span.
    timing_item: Option<(&'a str, Span)>,
    delay: u32,
    command: Option<ir::CommandLimit>,
    anti_windup: ir::AntiWindup,
}

/// Checks a `controller` block; None when it has errors (all reported).
pub(super) fn check(
    cx: &mut Checker,
    items: &[ControllerItem],
    span: Span,
) -> Option<ir::Controller> {
    let mut parts = Parts {
        seen: BTreeMap::new(),
        ok: true,
        period: None,
        timing_item: None,
        delay: 0,
        command: None,
        anti_windup: ir::AntiWindup::Stop,
    };
    for item in items {
        let ok = match item {
            ControllerItem::Rate { value, span } => timing(cx, &mut parts, "rate", value, *span),
            ControllerItem::Period { value, span } => {
                timing(cx, &mut parts, "period", value, *span)
            }
            ControllerItem::Delay {
                value,
                sample,
                span,
            } => {
                once(cx, &mut parts.seen, "delay".into(), *span, "`delay`")
                    && match delay(cx, value, *sample) {
                        Some(d) => {
                            parts.delay = d;
                            true
                        }
                        None => false,
                    }
            }
            ControllerItem::Limit {
                input,
                range,
                rate,
                span,
            } => command_limit(cx, &mut parts, input, range.as_ref(), rate.as_ref(), *span),
            ControllerItem::AntiWindup { mode, span } => {
                once(
                    cx,
                    &mut parts.seen,
                    "antiwindup".into(),
                    *span,
                    "`antiwindup`",
                ) && match anti_windup(cx, mode) {
                    Some(mode) => {
                        parts.anti_windup = mode;
                        true
                    }
                    None => false,
                }
            }
        };
        parts.ok &= ok;
    }
    if parts.timing_item.is_none() {
        no_rate(cx, span);
        return None;
    }
    let period = parts.period?;
    parts.ok.then_some(ir::Controller {
        period,
        delay: parts.delay,
        command: parts.command,
        anti_windup: parts.anti_windup,
        span,
    })
}

/// E0232: a `controller` block without `rate` or `period`.
fn no_rate(cx: &mut Checker, span: Span) {
    cx.error(
        Diagnostic::error(
            "E0232",
            "the controller block does not say how fast the controller runs",
        )
        .with_primary(span, "no `rate` or `period` here")
        .with_note(
            "the delay, the command limits and the anti-windup act on the sampled \
             controller; without a rate the design is certified for continuous time only",
        )
        .with_help("add e.g. `rate 1 kHz` or `period 1 ms`"),
    );
}

/// `rate F` or `period H` (`word`): given once, not both (E0120), a period in range.
/// False when reported.
fn timing<'a>(
    cx: &mut Checker,
    parts: &mut Parts<'a>,
    word: &'a str,
    value: &Qty,
    span: Span,
) -> bool {
    if !once(cx, &mut parts.seen, word.into(), span, &format!("`{word}`")) {
        return false;
    }
    if let Some((other, first)) = parts.timing_item
        && other != word
    {
        cx.error(
            Diagnostic::error("E0120", "the controller gives both a `rate` and a `period`")
                .with_primary(span, format!("`{word}` here"))
                .with_secondary(first, format!("`{other}` here"))
                .with_help("keep one of them: `rate 1 kHz` is `period 1 ms`"),
        );
        return false;
    }
    parts.timing_item = Some((word, span));
    match sample_period(cx, value, word == "rate") {
        Some(h) => {
            parts.period = Some(h);
            true
        }
        None => false,
    }
}

/// `delay N sample`: 0 or 1 (E0231 otherwise).
fn delay(cx: &mut Checker, value: &Qty, sample: bool) -> Option<u32> {
    let whole = value.value.is_integer().then(|| value.value.trunc());
    match (value.unit, sample, whole) {
        (None, true, Some(v)) if v == 0.into() => Some(0),
        (None, true, Some(v)) if v == 1.into() => Some(1),
        _ => {
            cx.error(
                Diagnostic::error("E0231", "the computation delay is 0 or 1 sample")
                    .with_primary(
                        value.span,
                        format!("found {}", describe_delay(value, sample)),
                    )
                    .with_note(
                        "`delay 1 sample`: the command computed from the samples at t_k \
                         is applied at t_(k+1); `delay 0 sample`: at t_k",
                    )
                    .with_help("write `delay 0 sample` or `delay 1 sample`"),
            );
            None
        }
    }
}

/// `limit INPUT in [lo, hi] rate R`: given once, on the input, with valid bounds. False
/// when reported.
fn command_limit(
    cx: &mut Checker,
    parts: &mut Parts,
    input: &Ident,
    range: Option<&(Qty, Qty)>,
    rate: Option<&Qty>,
    span: Span,
) -> bool {
    if !once(cx, &mut parts.seen, "limit".into(), span, "a command limit") {
        return false;
    }
    let is_input = limits_the_input(cx, input);
    match limit_bounds(cx, &input.name, range, rate, span) {
        Some((min, max, r)) => {
            parts.command = Some(ir::CommandLimit {
                min: min.unwrap_or(f64::NEG_INFINITY),
                max: max.unwrap_or(f64::INFINITY),
                rate: r.unwrap_or(f64::INFINITY),
                span,
            });
            is_input
        }
        None => false,
    }
}

/// `antiwindup MODE`: one of [`ANTI_WINDUP`] (E0121 otherwise).
fn anti_windup(cx: &mut Checker, mode: &Ident) -> Option<ir::AntiWindup> {
    let error = (
        "E0121",
        "anti-windup mode",
        "not an anti-windup mode",
        "the modes are `stop` (the default) and `none`",
    );
    super::scenario::keyword(cx, mode, &ANTI_WINDUP, error)
}

/// Whether the controller's `limit NAME` names the model's input (E0122 otherwise: the
/// controller can only limit the command it computes).
fn limits_the_input(cx: &mut Checker, input: &Ident) -> bool {
    if cx
        .syms
        .get(&input.name)
        .is_some_and(|sym| sym.role == Role::Input)
    {
        return true;
    }
    let the_input = cx
        .syms
        .iter()
        .find(|(_, s)| s.role == Role::Input)
        .map(|(n, _)| n.clone());
    let mut d = Diagnostic::error(
        "E0122",
        format!(
            "the controller limits `{}`, which is not the model's input",
            input.name
        ),
    )
    .with_primary(input.span, "not the input");
    d = match cx.syms.get(&input.name) {
        Some(sym) => d.with_note(format!(
            "`{}` is {}; the controller can only limit the command it \
             computes (limit states in a scenario)",
            input.name,
            sym.role.a_noun()
        )),
        None => d.with_note(format!("`{}` is not declared", input.name)),
    };
    d = match the_input {
        Some(u) => d.with_help(format!("write `limit {u} in [lo, hi] rate R`")),
        None => d,
    };
    cx.error(d);
    false
}

/// The period in seconds of `rate F` (`is_rate`) or `period H`, or None when reported.
fn sample_period(cx: &mut Checker, value: &Qty, is_rate: bool) -> Option<f64> {
    let dim = if is_rate {
        Dim::SampleRate
    } else {
        Dim::SamplePeriod
    };
    let v = si(cx, value, dim)?;
    let h = if is_rate { 1.0 / v } else { v };
    if v > 0.0 && h.is_finite() && (MIN_PERIOD..=MAX_PERIOD).contains(&h) {
        return Some(h);
    }
    let (what, expected) = if is_rate {
        (
            "the sample rate",
            format!(
                "a rate from {} Hz to {} GHz",
                crate::numfmt::message(1.0 / MAX_PERIOD),
                crate::numfmt::message(1e-9 / MIN_PERIOD)
            ),
        )
    } else {
        (
            "the sample period",
            format!("a time from {MIN_PERIOD} s to {MAX_PERIOD} s"),
        )
    };
    cx.error(
        Diagnostic::error("E0230", format!("{what} is out of range"))
            .with_primary(
                value.span,
                format!("expected {expected}, found {}", show_qty(value)),
            )
            .with_help("e.g. `rate 1 kHz` or `period 1 ms`"),
    );
    None
}

fn describe_delay(value: &Qty, sample: bool) -> String {
    let mut s = show_qty(value);
    if sample {
        s.push_str(" sample");
    } else if value.unit.is_none() {
        s.push_str(" (without `sample`)");
    }
    s
}
