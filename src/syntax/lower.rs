//! Lowers pest pairs into the owned AST (`syntax::ast`) in one pass; expressions go through
//! pest's Pratt parser. Consumes the pest parse tree of a `file`, produces `ast::File` or
//! the first diagnostic (number literal and expression size limits are checked here).

use super::ast::*;
use super::input_limits::{MAX_EXPR_NODES, MAX_NUMBER_EXPONENT, MAX_NUMBER_LEN};
use super::{Rule, span_of};
use crate::cas::Rational;
use crate::diag::{Diagnostic, Span};
use num_bigint::BigInt;
use num_traits::Zero;
use pest::iterators::{Pair, Pairs};
use pest::pratt_parser::{Assoc, Op, PrattParser};
use std::sync::OnceLock;

type Res<T> = Result<T, Diagnostic>;

fn is_keyword(rule: Rule) -> bool {
    matches!(
        rule,
        Rule::kw_model
            | Rule::kw_const
            | Rule::kw_uncertain
            | Rule::kw_in
            | Rule::kw_nominal
            | Rule::kw_state
            | Rule::kw_input
            | Rule::kw_disturbance
            | Rule::kw_output
            | Rule::kw_let
            | Rule::kw_der
            | Rule::kw_operating
            | Rule::kw_point
            | Rule::kw_design
            | Rule::kw_track
            | Rule::kw_order
            | Rule::kw_epsilon
            | Rule::kw_fraction
            | Rule::kw_optimise
            | Rule::kw_core
            | Rule::kw_degree
            | Rule::kw_gain
            | Rule::kw_bound
            | Rule::kw_scenario
            | Rule::kw_duration
            | Rule::kw_step
            | Rule::kw_reference
            | Rule::kw_fault
            | Rule::kw_efficiency
            | Rule::kw_during
            | Rule::kw_limit
            | Rule::kw_rate
            | Rule::kw_run
            | Rule::kw_at
            | Rule::kw_grid
            | Rule::kw_integrator
            | Rule::kw_controller
            | Rule::kw_period
            | Rule::kw_delay
            | Rule::kw_antiwindup
    )
    // `kw_sample` stays: whether `delay D sample` wrote the word is checked by sema.
}

/// The children of a pair without keyword tokens.
struct Kids<'i> {
    inner: Vec<Pair<'i, Rule>>,
    pos: usize,
}

impl<'i> Kids<'i> {
    fn of(pair: Pair<'i, Rule>) -> Kids<'i> {
        Kids {
            inner: pair
                .into_inner()
                .filter(|p| !is_keyword(p.as_rule()))
                .collect(),
            pos: 0,
        }
    }
    /// The next child; the grammar guarantees it exists wherever this is called.
    fn next(&mut self) -> Pair<'i, Rule> {
        let p = self.inner[self.pos].clone();
        self.pos += 1;
        p
    }
    fn next_if(&mut self, rule: Rule) -> Option<Pair<'i, Rule>> {
        match self.inner.get(self.pos) {
            Some(p) if p.as_rule() == rule => {
                self.pos += 1;
                Some(p.clone())
            }
            _ => None,
        }
    }
    fn rest(&mut self) -> Vec<Pair<'i, Rule>> {
        let r = self.inner[self.pos..].to_vec();
        self.pos = self.inner.len();
        r
    }
}

fn ident(p: Pair<Rule>) -> Ident {
    Ident {
        name: p.as_str().to_string(),
        span: span_of(&p),
    }
}

/// A `string` or `unit` pair: the inner text without delimiters.
fn text(p: Pair<Rule>) -> Str {
    let span = span_of(&p);
    let value = p
        .into_inner()
        .next()
        .map(|i| i.as_str().to_string())
        .unwrap_or_default();
    Str { value, span }
}

fn doc(k: &mut Kids) -> Doc {
    Doc {
        unit: k.next_if(Rule::unit).map(text),
        description: k.next_if(Rule::string).map(text),
    }
}

pub fn file(pair: Pair<Rule>) -> Res<File> {
    let mut items = Vec::new();
    for p in pair.into_inner() {
        match p.as_rule() {
            Rule::model => items.push(Item::Model(model(p)?)),
            Rule::design => items.push(Item::Design(design(p)?)),
            Rule::scenario => items.push(Item::Scenario(scenario(p)?)),
            _ => {} // EOI
        }
    }
    Ok(File { items })
}

/// The shape `model` and `scenario` blocks share: a name, an optional title, then items.
struct NamedBlock<T> {
    name: Ident,
    title: Option<Str>,
    items: Vec<T>,
    span: Span,
}

fn named_block<T>(pair: Pair<Rule>, item: fn(Pair<Rule>) -> Res<T>) -> Res<NamedBlock<T>> {
    let span = span_of(&pair);
    let mut k = Kids::of(pair);
    let name = ident(k.next());
    let title = k.next_if(Rule::string).map(text);
    let items = k.rest().into_iter().map(item).collect::<Res<Vec<T>>>()?;
    Ok(NamedBlock {
        name,
        title,
        items,
        span,
    })
}

fn model(pair: Pair<Rule>) -> Res<Model> {
    let b = named_block(pair, model_item)?;
    Ok(Model {
        name: b.name,
        title: b.title,
        items: b.items,
        span: b.span,
    })
}

fn model_item(pair: Pair<Rule>) -> Res<ModelItem> {
    let span = span_of(&pair);
    let rule = pair.as_rule();
    if rule == Rule::matrix_assign {
        return Ok(ModelItem::Matrix(matrix_assign(pair)?));
    }
    let mut k = Kids::of(pair);
    Ok(match rule {
        Rule::const_decl => {
            let name = ident(k.next());
            let expr = expr_top(k.next())?;
            ModelItem::Const {
                name,
                expr,
                doc: doc(&mut k),
                span,
            }
        }
        Rule::uncertain_decl => {
            let name = ident(k.next());
            let interval = k.next();
            let interval_span = span_of(&interval);
            let mut ik = Kids::of(interval);
            let min = expr_top(ik.next())?;
            let max = expr_top(ik.next())?;
            let nominal = match k.next_if(Rule::nominal) {
                Some(n) => Some(expr_top(Kids::of(n).next())?),
                None => None,
            };
            ModelItem::Uncertain {
                name,
                min,
                max,
                interval_span,
                nominal,
                doc: doc(&mut k),
                span,
            }
        }
        Rule::state_decl | Rule::input_decl | Rule::disturbance_decl => {
            let kind = match rule {
                Rule::state_decl => SignalKind::State,
                Rule::input_decl => SignalKind::Input,
                _ => SignalKind::Disturbance,
            };
            let name = ident(k.next());
            ModelItem::Signal {
                kind,
                name,
                doc: doc(&mut k),
                span,
            }
        }
        Rule::output_decl => {
            let name = ident(k.next());
            let expr = match k.next_if(Rule::expr) {
                Some(e) => Some(expr_top(e)?),
                None => None,
            };
            ModelItem::Output {
                name,
                expr,
                doc: doc(&mut k),
                span,
            }
        }
        Rule::let_decl | Rule::der_decl => {
            let name = ident(k.next());
            let expr = expr_top(k.next())?;
            if rule == Rule::let_decl {
                ModelItem::Let { name, expr, span }
            } else {
                ModelItem::Der { name, expr, span }
            }
        }
        Rule::operating_point => {
            let mut bindings = Vec::new();
            for b in k.rest() {
                let bspan = span_of(&b);
                let mut bk = Kids::of(b);
                let name = ident(bk.next());
                let expr = expr_top(bk.next())?;
                bindings.push(Binding {
                    name,
                    expr,
                    span: bspan,
                });
            }
            ModelItem::OperatingPoint { bindings, span }
        }
        _ => unreachable!("model_item alternatives are listed above: {rule:?}"),
    })
}

fn matrix_assign(pair: Pair<Rule>) -> Res<MatrixAssign> {
    let span = span_of(&pair);
    let mut k = Kids::of(pair);
    let name = ident(k.next());
    let value = matrix(k.next())?;
    Ok(MatrixAssign { name, value, span })
}

fn matrix(pair: Pair<Rule>) -> Res<MatrixLit> {
    let span = span_of(&pair);
    let mut elems = Vec::new();
    for p in pair.into_inner() {
        match p.as_rule() {
            Rule::matrix => elems.push(matrix(p)?),
            _ => elems.push(MatrixLit::Scalar(expr_top(p)?)),
        }
    }
    Ok(MatrixLit::List(elems, span))
}

fn design(pair: Pair<Rule>) -> Res<DesignBlock> {
    let span = span_of(&pair);
    let mut items = Vec::new();
    for p in Kids::of(pair).rest() {
        let ispan = span_of(&p);
        let rule = p.as_rule();
        if rule == Rule::matrix_assign {
            items.push(DesignItem::Matrix(matrix_assign(p)?));
            continue;
        }
        let mut k = Kids::of(p);
        items.push(match rule {
            Rule::track => {
                let name = ident(k.next());
                DesignItem::Track {
                    name,
                    order: qty(k.next())?,
                    span: ispan,
                }
            }
            Rule::epsilon => {
                let c = k.next();
                let choice = match c.as_rule() {
                    Rule::eps_optimise => EpsAst::Optimise,
                    Rule::eps_fraction => EpsAst::Fraction(qty(Kids::of(c).next())?),
                    _ => EpsAst::List(
                        Kids::of(c)
                            .rest()
                            .into_iter()
                            .map(qty)
                            .collect::<Res<_>>()?,
                    ),
                };
                DesignItem::Epsilon {
                    choice,
                    span: ispan,
                }
            }
            Rule::core_degree => DesignItem::CoreDegree {
                value: qty(k.next())?,
                span: ispan,
            },
            Rule::gain_bound => DesignItem::GainBound {
                value: qty(k.next())?,
                span: ispan,
            },
            Rule::controller => DesignItem::Controller {
                items: k
                    .rest()
                    .into_iter()
                    .map(controller_item)
                    .collect::<Res<_>>()?,
                span: ispan,
            },
            _ => unreachable!("design_item alternatives are listed above: {rule:?}"),
        });
    }
    Ok(DesignBlock { items, span })
}

/// A limit's range and rate, when written.
type LimitParts = (Option<(Qty, Qty)>, Option<Qty>);

/// The `in [lo, hi]` and `rate R` parts of a `limit`. `in [lo, hi]` gives two quantities
/// before the keyword `rate`; the keyword tokens are filtered, so count: 3 = range + rate,
/// 2 = range, 1 = rate.
fn limit_parts(rest: Vec<Pair<Rule>>) -> Res<LimitParts> {
    let mut q = rest
        .into_iter()
        .map(qty)
        .collect::<Res<Vec<_>>>()?
        .into_iter();
    let n = q.len();
    let mut range = None;
    if n >= 2 {
        range = q.next().zip(q.next());
    }
    let rate = if n % 2 == 1 { q.next() } else { None };
    Ok((range, rate))
}

fn controller_item(pair: Pair<Rule>) -> Res<ControllerItem> {
    let span = span_of(&pair);
    let rule = pair.as_rule();
    let mut k = Kids::of(pair);
    Ok(match rule {
        Rule::ctl_rate => ControllerItem::Rate {
            value: qty(k.next())?,
            span,
        },
        Rule::ctl_period => ControllerItem::Period {
            value: qty(k.next())?,
            span,
        },
        Rule::ctl_delay => {
            let value = qty(k.next())?;
            ControllerItem::Delay {
                value,
                sample: !k.rest().is_empty(),
                span,
            }
        }
        Rule::ctl_limit => {
            let input = ident(k.next());
            let (range, rate) = limit_parts(k.rest())?;
            ControllerItem::Limit {
                input,
                range,
                rate,
                span,
            }
        }
        _ => ControllerItem::AntiWindup {
            mode: ident(k.next()),
            span,
        },
    })
}

fn scenario(pair: Pair<Rule>) -> Res<Scenario> {
    let b = named_block(pair, scenario_item)?;
    Ok(Scenario {
        name: b.name,
        title: b.title,
        items: b.items,
        span: b.span,
    })
}

fn scenario_item(pair: Pair<Rule>) -> Res<ScenarioItem> {
    let span = span_of(&pair);
    let rule = pair.as_rule();
    let mut k = Kids::of(pair);
    Ok(match rule {
        Rule::duration => ScenarioItem::Duration {
            value: qty(k.next())?,
            span,
        },
        Rule::sample_step => ScenarioItem::Step {
            value: qty(k.next())?,
            span,
        },
        Rule::reference | Rule::disturbance_signal => {
            let name = ident(k.next());
            let signal = signal(k.next())?;
            if rule == Rule::reference {
                ScenarioItem::Reference { name, signal, span }
            } else {
                ScenarioItem::Disturbance { name, signal, span }
            }
        }
        Rule::fault => ScenarioItem::Fault {
            input: ident(k.next()),
            efficiency: qty(k.next())?,
            start: qty(k.next())?,
            end: qty(k.next())?,
            span,
        },
        Rule::limit => {
            let state = ident(k.next());
            let (range, rate) = limit_parts(k.rest())?;
            ScenarioItem::Limit {
                state,
                range,
                rate,
                span,
            }
        }
        Rule::run => {
            let p = k.next();
            if p.as_rule() == Rule::run_grid {
                ScenarioItem::RunGrid {
                    count: qty(Kids::of(p).next())?,
                    span,
                }
            } else {
                let mut rk = Kids::of(p);
                let param = ident(rk.next());
                let mut values = Vec::new();
                for v in rk.rest() {
                    let inner = Kids::of(v).next();
                    values.push(if inner.as_rule() == Rule::qty {
                        RunValueAst::Qty(qty(inner)?)
                    } else {
                        RunValueAst::Name(ident(inner))
                    });
                }
                ScenarioItem::RunValues {
                    param,
                    values,
                    span,
                }
            }
        }
        Rule::integrator => ScenarioItem::Integrator {
            name: ident(k.next()),
            span,
        },
        _ => unreachable!("scenario_item alternatives are listed above: {rule:?}"),
    })
}

fn signal(pair: Pair<Rule>) -> Res<SignalCall> {
    let span = span_of(&pair);
    let mut k = Kids::of(pair);
    let name = ident(k.next());
    let mut args = Vec::new();
    for a in k.rest() {
        let aspan = span_of(&a);
        let mut ak = Kids::of(a);
        let name = ak
            .next_if(Rule::arg_name)
            .map(|n| ident(Kids::of(n).next()));
        let v = ak.next();
        let value = if v.as_rule() == Rule::point {
            let pspan = span_of(&v);
            let mut pk = Kids::of(v);
            let t = qty(pk.next())?;
            let y = qty(pk.next())?;
            ArgValue::Point(t, y, pspan)
        } else {
            ArgValue::Qty(qty(v)?)
        };
        args.push(Arg {
            name,
            value,
            span: aspan,
        });
    }
    Ok(SignalCall { name, args, span })
}

fn qty(pair: Pair<Rule>) -> Res<Qty> {
    // The span of the parts: the pair's own span would include trailing whitespace that
    // the parser skipped while looking for an optional unit.
    let span = pair
        .clone()
        .into_inner()
        .map(|p| span_of(&p))
        .reduce(Span::to)
        .unwrap_or_else(|| span_of(&pair));
    let mut negative = false;
    let mut value = Rational::zero();
    let mut over = None;
    let mut unit = None;
    for p in pair.into_inner() {
        match p.as_rule() {
            Rule::minus => negative = true,
            Rule::qty_over => over = Some(span_of(&p)),
            Rule::number if over.is_some() => {
                let denominator = number(&p)?;
                if denominator.is_zero() {
                    return Err(Diagnostic::error("E0205", "this number divides by zero")
                        .with_primary(span, "a fraction with denominator 0")
                        .with_help(
                            "write the value as a fraction `p/q` with q not 0, or as a decimal",
                        ));
                }
                value /= denominator;
            }
            Rule::number => value = number(&p)?,
            _ => {
                let u = match p.as_str() {
                    "s" => Unit::Second,
                    "ms" => Unit::Millisecond,
                    "Hz" => Unit::Hertz,
                    "deg" => Unit::Degree,
                    "rad" => Unit::Radian,
                    "deg/s" => Unit::DegreePerSecond,
                    "us" => Unit::Microsecond,
                    "kHz" => Unit::Kilohertz,
                    _ => Unit::RadianPerSecond,
                };
                unit = Some((u, span_of(&p)));
            }
        }
    }
    if negative {
        value = -value;
    }
    Ok(Qty { value, unit, span })
}

/// An exact decimal literal: `0.65381` is 65381/100000, `1.5e-3` is 3/2000.
pub fn number(p: &Pair<Rule>) -> Res<Rational> {
    let s = p.as_str();
    let span = span_of(p);
    let too_big = |why: String| {
        Diagnostic::error("E0005", format!("number literal out of range: {why}"))
            .with_primary(span, "this number")
            .with_help(format!(
                "numbers may have at most {MAX_NUMBER_LEN} characters and a decimal exponent of \
                 at most {MAX_NUMBER_EXPONENT} in size"
            ))
    };
    if s.len() > MAX_NUMBER_LEN {
        return Err(too_big(format!("{} characters", s.len())));
    }
    let (mantissa, exp) = match s.find(['e', 'E']) {
        Some(i) => (&s[..i], &s[i + 1..]),
        None => (s, "0"),
    };
    // The grammar allows only digits and a sign here, and the length is bounded above.
    let exp: i64 = exp.parse().map_err(|_| too_big("exponent".into()))?;
    let (int_part, frac_part) = match mantissa.find('.') {
        Some(i) => (&mantissa[..i], &mantissa[i + 1..]),
        None => (mantissa, ""),
    };
    let digits = format!("{int_part}{frac_part}");
    let scale = exp - frac_part.len() as i64;
    if scale.abs() > MAX_NUMBER_EXPONENT {
        return Err(too_big(format!("decimal exponent {scale}")));
    }
    // Non-empty: the grammar requires at least one digit.
    let n: BigInt = digits.parse().map_err(|_| too_big("digits".into()))?;
    let ten_pow = num_traits::pow(BigInt::from(10), scale.unsigned_abs() as usize);
    Ok(if scale >= 0 {
        Rational::from_integer(n * ten_pow)
    } else {
        Rational::ratio(n, ten_pow)
    })
}

fn pratt() -> &'static PrattParser<Rule> {
    static P: OnceLock<PrattParser<Rule>> = OnceLock::new();
    P.get_or_init(|| {
        PrattParser::new()
            .op(Op::infix(Rule::add, Assoc::Left) | Op::infix(Rule::sub, Assoc::Left))
            .op(Op::infix(Rule::mul, Assoc::Left) | Op::infix(Rule::div, Assoc::Left))
            .op(Op::prefix(Rule::neg))
            .op(Op::infix(Rule::pow, Assoc::Right))
            .op(Op::postfix(Rule::deg))
    })
}

/// An expression as a statement operand: checks the size limit first, so that the
/// recursion of the Pratt parser and of later stages is bounded.
fn expr_top(pair: Pair<Rule>) -> Res<Expr> {
    let nodes = pair.clone().into_inner().flatten().count();
    if nodes > MAX_EXPR_NODES {
        return Err(Diagnostic::error(
            "E0008",
            format!("this expression has {nodes} parts, more than the limit of {MAX_EXPR_NODES}"),
        )
        .with_primary(span_of(&pair), "expression too large")
        .with_help("split it into several `let` bindings"));
    }
    expr(pair)
}

fn expr(pair: Pair<Rule>) -> Res<Expr> {
    expr_pairs(pair.into_inner())
}

fn expr_pairs(pairs: Pairs<Rule>) -> Res<Expr> {
    pratt()
        .map_primary(|p| {
            let span = span_of(&p);
            match p.as_rule() {
                Rule::number => Ok(Expr {
                    kind: ExprKind::Num(number(&p)?),
                    span,
                }),
                Rule::ident => Ok(Expr {
                    kind: ExprKind::Name(p.as_str().to_string()),
                    span,
                }),
                Rule::call => {
                    let mut k = Kids::of(p);
                    let name = ident(k.next());
                    let args = k.rest().into_iter().map(expr).collect::<Res<Vec<_>>>()?;
                    Ok(Expr {
                        kind: ExprKind::Call(name, args),
                        span,
                    })
                }
                // A parenthesised expression: keep the span of the parentheses' content.
                _ => expr(p),
            }
        })
        .map_prefix(|op, rhs| {
            let rhs = rhs?;
            let span = span_of(&op).to(rhs.span);
            Ok(Expr {
                kind: ExprKind::Neg(Box::new(rhs)),
                span,
            })
        })
        .map_postfix(|lhs, op| {
            let lhs = lhs?;
            let span = lhs.span.to(span_of(&op));
            Ok(Expr {
                kind: ExprKind::Deg(Box::new(lhs)),
                span,
            })
        })
        .map_infix(|lhs, op, rhs| {
            let (lhs, rhs) = (lhs?, rhs?);
            let op = match op.as_rule() {
                Rule::add => BinOp::Add,
                Rule::sub => BinOp::Sub,
                Rule::mul => BinOp::Mul,
                Rule::div => BinOp::Div,
                _ => BinOp::Pow,
            };
            let span = lhs.span.to(rhs.span);
            Ok(Expr {
                kind: ExprKind::Binary(op, Box::new(lhs), Box::new(rhs)),
                span,
            })
        })
        .parse(pairs)
}
