//! The design block's passes of the front end: `design { ... }` -> [`ir::DesignOptions`].
//! [`Checker::design`] checks each item once (E0111 for a repeated one, E0112 for an
//! unknown matrix) with one method per kind of item, then T against the model's size.

use super::{
    Checker, Ctx, controller, epsilon_list_empty, epsilon_not_positive, exact, given_twice, names,
    out_of_range, positive_integer, show_qty,
};
use crate::diag::{Diagnostic, Span};
use crate::ir;
use crate::syntax::ast::{self, DesignItem};
use crate::syntax::input_limits::{MAX_ORDER, MAX_STATES};
use std::collections::BTreeMap;

/// What the design block's items gave so far.
struct DesignParts<'d> {
    order: Option<(u32, Span)>,
    t: Option<&'d ast::MatrixAssign>,
    epsilon: ir::EpsChoice,
    core_degree: Option<u32>,
    gain_bound: Option<f64>,
    controller: Option<ir::Controller>,
    /// False once an item had an error (the options are then not returned).
    ok: bool,
}

impl Checker {
    /// The checked design options, or None after an error (every error found is in
    /// `self.diags`). `model` is None when the model has errors; then T is not checked.
    pub(super) fn design(
        &mut self,
        d: &ast::DesignBlock,
        model: Option<&ir::Model>,
    ) -> Option<ir::DesignOptions> {
        let mut seen: BTreeMap<&str, Span> = BTreeMap::new();
        let mut parts = DesignParts {
            order: None,
            t: None,
            epsilon: ir::EpsChoice::Optimise,
            core_degree: None,
            gain_bound: None,
            controller: None,
            ok: true,
        };
        for item in &d.items {
            if self.design_item_is_new(item, &mut seen) {
                self.design_item(item, &mut parts);
            } else {
                parts.ok = false;
            }
        }
        let Some((order, order_span)) = parts.order else {
            if !seen.contains_key("`track`") {
                self.error(
                    Diagnostic::error("E0110", "the design block does not say what to track")
                        .with_primary(d.span, "no `track` here")
                        .with_help("add `track OUTPUT order 1` (r = 1 for steps, 2 for ramps)"),
                );
            }
            return None;
        };
        let t = match (parts.t, model) {
            (Some(m), Some(model)) => Some(self.design_t(m, model.states.len() + order as usize)?),
            (Some(_), None) => return None,
            (None, _) => None,
        };
        if !parts.ok {
            return None;
        }
        Some(ir::DesignOptions {
            order,
            order_span,
            t,
            epsilon: parts.epsilon,
            core_degree: parts.core_degree,
            gain_bound: parts.gain_bound,
            controller: parts.controller,
            span: d.span,
        })
    }

    /// Whether `item` is a known design option not given before (E0112 for a matrix other
    /// than `T` and `epsilon`, E0111 for a repeated option); records it in `seen`.
    fn design_item_is_new<'d>(
        &mut self,
        item: &'d DesignItem,
        seen: &mut BTreeMap<&'d str, Span>,
    ) -> bool {
        let (key, span) = match item {
            DesignItem::Track { span, .. } => ("`track`", *span),
            DesignItem::Matrix(m) if m.name.name == "epsilon" => ("`epsilon`", m.span),
            DesignItem::Matrix(m) => ("`T`", m.span),
            DesignItem::Epsilon { span, .. } => ("`epsilon`", *span),
            DesignItem::CoreDegree { span, .. } => ("`core degree`", *span),
            DesignItem::GainBound { span, .. } => ("`gain bound`", *span),
            DesignItem::Controller { span, .. } => ("`controller`", *span),
        };
        if let DesignItem::Matrix(m) = item
            && m.name.name != "T"
            && m.name.name != "epsilon"
        {
            self.error(
                Diagnostic::error("E0112", format!("unknown design matrix `{}`", m.name.name))
                    .with_primary(m.name.span, "not a design option")
                    .with_help(
                        names::suggestion(&m.name.name, ["T"])
                            .unwrap_or_else(|| "the design block assigns only `T`".into()),
                    ),
            );
            return false;
        }
        if let Some(first) = seen.get(key) {
            self.error(given_twice(span, *first, key));
            return false;
        }
        seen.insert(key, span);
        true
    }

    /// One design option, checked into `parts`.
    fn design_item<'d>(&mut self, item: &'d DesignItem, parts: &mut DesignParts<'d>) {
        match item {
            DesignItem::Track { name, order, .. } => {
                parts.ok &= self.check_tracked(name, "track");
                match self.reference_order(order) {
                    Some(r) => parts.order = Some(r),
                    None => parts.ok = false,
                }
            }
            // `epsilon = [...]` with expressions in it (`k/2` with a constant k): the
            // same exact values as T's entries, and the same reasons when refused.
            DesignItem::Matrix(m) if m.name.name == "epsilon" => match self.epsilon_exprs(m) {
                Some(vals) => parts.epsilon = ir::EpsChoice::Explicit(vals),
                None => parts.ok = false,
            },
            DesignItem::Matrix(m) => parts.t = Some(m),
            DesignItem::Epsilon { choice, span } => {
                let (epsilon, ok) = self.epsilon_choice(choice, *span);
                if let Some(e) = epsilon {
                    parts.epsilon = e;
                }
                parts.ok &= ok;
            }
            DesignItem::CoreDegree { value, .. } => match positive_integer(value) {
                Some(v) if value.unit.is_none() && v <= MAX_STATES as u64 => {
                    parts.core_degree = Some(v as u32)
                }
                _ => {
                    self.error(out_of_range(
                        value.span,
                        "the core degree",
                        &format!("a whole number from 1 to {MAX_STATES}"),
                    ));
                    parts.ok = false;
                }
            },
            DesignItem::Controller { items, span } => {
                parts.controller = controller::check(self, items, *span);
                parts.ok &= parts.controller.is_some();
            }
            DesignItem::GainBound { value, .. } => {
                let v = value.value.to_f64();
                if value.unit.is_some() || !(v > 0.0 && v.is_finite()) {
                    self.error(out_of_range(
                        value.span,
                        "the gain bound",
                        "a positive number",
                    ));
                    parts.ok = false;
                } else {
                    parts.gain_bound = Some(v);
                }
            }
        }
    }

    /// The reference order of `track y order r`: a whole number from 1 to `MAX_ORDER`
    /// (E0006 above it, E0213 otherwise).
    fn reference_order(&mut self, r: &ast::Qty) -> Option<(u32, Span)> {
        match positive_integer(r) {
            Some(v) if v > MAX_ORDER as u64 => {
                self.error(
                    Diagnostic::error(
                        "E0006",
                        format!("reference order {v} is above the limit of {MAX_ORDER}"),
                    )
                    .with_primary(r.span, "order too high")
                    .with_help("the augmented system has n + r states; robc's exact algebra grows quickly with it"),
                );
                None
            }
            Some(v) if r.unit.is_none() => Some((v as u32, r.span)),
            _ => {
                self.error(
                    Diagnostic::error("E0213", "the reference order must be a whole number r >= 1")
                        .with_primary(r.span, format!("found {}", show_qty(r)))
                        .with_note("r = 1 tracks steps, r = 2 ramps, r = 3 parabolas")
                        .with_help("write e.g. `track y order 1`"),
                );
                None
            }
        }
    }

    /// `epsilon = optimise`, `epsilon = fraction θ` (0 < θ < 1, E0216) or `epsilon = [..]`
    /// of positive numbers (E0204, and E0215 for an empty list): the choice it states (also
    /// after some refused entries, as before) and whether it checked.
    fn epsilon_choice(
        &mut self,
        choice: &ast::EpsAst,
        span: Span,
    ) -> (Option<ir::EpsChoice>, bool) {
        match choice {
            ast::EpsAst::Optimise => (Some(ir::EpsChoice::Optimise), true),
            ast::EpsAst::Fraction(q) => {
                let v = q.value.to_f64();
                if q.unit.is_some() || !(v > 0.0 && v < 1.0) {
                    self.error(
                        Diagnostic::error("E0216", "the epsilon fraction must lie strictly between 0 and 1")
                            .with_primary(q.span, format!("found {}", show_qty(q)))
                            .with_help("e.g. `epsilon = fraction 0.25` takes a quarter of each admissible bound"),
                    );
                    (None, false)
                } else {
                    (Some(ir::EpsChoice::Fraction(v, q.span)), true)
                }
            }
            ast::EpsAst::List(qs) => {
                let mut ok = true;
                let mut vals = Vec::new();
                for q in qs {
                    if q.unit.is_some() || !q.value.is_positive() {
                        self.error(epsilon_not_positive(
                            q.span,
                            format!("found {}", show_qty(q)),
                        ));
                        ok = false;
                    } else {
                        vals.push((q.value.clone(), q.span));
                    }
                }
                if qs.is_empty() {
                    self.error(epsilon_list_empty(span));
                    ok = false;
                }
                (Some(ir::EpsChoice::Explicit(vals)), ok)
            }
        }
    }

    /// A T given in the spec: (N + 1) x (N + 1) for N = n + r (E0214), every entry an exact
    /// constant.
    fn design_t(&mut self, m: &ast::MatrixAssign, big_n: usize) -> Option<ir::Matrix> {
        let ctx = Ctx::Exact("an entry of T");
        let shape = format!("(n + r + 1) x (n + r + 1) = {0} x {0}", big_n + 1);
        let rows = self.matrix_2d(m, big_n + 1, big_n + 1, ctx, &shape, "E0214");
        let mut exact_rows = Vec::new();
        let mut t_ok = rows.is_some();
        for row in rows.unwrap_or_default() {
            let mut out = Vec::new();
            for e in row {
                match exact::eval(&e, &self.const_values) {
                    Ok(v) => out.push(v),
                    Err(x) => {
                        self.error(x.diagnostic("an entry of T"));
                        t_ok = false;
                    }
                }
            }
            exact_rows.push(out);
        }
        if !t_ok {
            return None;
        }
        Some(ir::Matrix {
            rows: exact_rows,
            span: m.span,
        })
    }
}
