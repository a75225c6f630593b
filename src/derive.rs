//! The derivation stage: consumes the checked model (`ir::Spec`), produces a [`Derivation`]:
//! the linearised plant A(q), b(q), c(q), the augmented A~, b~ for the reference order r,
//! det(sI - A~), adj(sI - A~) b~ and the closed-loop coefficient matrix A** (method.md
//! sections 2, 3 and 7), each with the constants as named symbols and with their exact
//! values, plus the continuity check of condition (i) and flat evaluators for later stages.

// Index loops mirror the matrix formulas of method.md; iterators would hide them.
#![allow(clippy::needless_range_loop)]

use crate::cas::from_ir::{ConstMode, IrEnv};
use crate::cas::{
    CasError, Compiled, Context, DomainError, Interval, IntervalBox, Matrix, Mono, Poly, Rational,
    Style, Var, adj_b_with_charpoly, charpoly,
};
use crate::diag::{Diagnostic, Diagnostics, Span};
use crate::ir;
use std::collections::BTreeMap;

mod json;
pub use json::{report, to_json};

/// An uncertain parameter q_i with its interval and nominal value.
#[derive(Clone, Debug)]
pub struct ParamInfo {
    pub name: String,
    pub min: Rational,
    pub max: Rational,
    pub nominal: Rational,
    pub span: Span,
}

/// One complete set of derived matrices (method.md sections 2-3), in one constant mode.
#[derive(Clone, Debug)]
pub struct Forms {
    /// A(q), n x n.
    pub a: Matrix<Poly>,
    pub b: Vec<Poly>,
    pub c: Vec<Poly>,
    /// A~(q), N x N with N = n + r.
    pub a_tilde: Matrix<Poly>,
    pub b_tilde: Vec<Poly>,
    /// Coefficients of det(sI - A), s^n first (monic).
    pub open_loop: Vec<Poly>,
    /// Coefficients of det(sI - A~) = s^r det(sI - A), s^N first.
    pub det_tilde: Vec<Poly>,
    /// `adj_b_tilde[j]`: the N coefficients of entry j of adj(sI - A~) b~, s^(N-1) first.
    pub adj_b_tilde: Vec<Vec<Poly>>,
    /// A**, (N+1) x (N+1): rows s^N .. s^0; column 0 = det(sI - A~), column j = minus
    /// entry j-1 of adj(sI - A~) b~.
    pub a_star_star: Matrix<Poly>,
}

/// One entry of a numeric A** written over the basis: `sum (coef * basis[index])`.
pub type BasisExpansion = Vec<(usize, Rational)>;

/// Everything derived from a spec (see the module docs).
#[derive(Clone, Debug)]
pub struct Derivation {
    pub model: String,
    /// Plant order n.
    pub n: usize,
    /// Reference order r.
    pub r: usize,
    pub states: Vec<String>,
    pub uncertain: Vec<ParamInfo>,
    /// The algebra context holding every symbol and atom of both forms.
    pub ctx: Context,
    /// The symbols of the uncertain parameters, in declaration order (the inputs of every
    /// evaluator below).
    pub params: Vec<Var>,
    /// The constants' symbols, in declaration order, with their exact values.
    pub consts: Vec<(Var, Rational)>,
    /// Constants kept as named symbols (the paper's formulas).
    pub symbolic: Forms,
    /// Constants replaced by their exact values; functions of q only.
    pub numeric: Forms,
    /// The basis functions phi_m(q) of the numeric A** (monomials in the uncertain
    /// parameters and atoms), in a stable order: by degree, then printed form.
    pub basis: Vec<Mono>,
    /// `a_star_star_basis[i][j]`: numeric A**[i, j] over `basis` (method.md section 4).
    pub a_star_star_basis: Vec<Vec<BasisExpansion>>,
    /// Numeric A** compiled: outputs row-major, (N+1)^2 of them, inputs `params`.
    pub a_star_star_eval: Compiled,
    /// Numeric A~ (row-major, N^2 outputs) then b~ (N outputs), inputs `params`.
    pub a_tilde_eval: Compiled,
    /// Numeric open-loop coefficients (n + 1 outputs, s^n first), inputs `params`.
    pub open_loop_eval: Compiled,
}

impl Derivation {
    /// N = n + r.
    pub fn big_n(&self) -> usize {
        self.n + self.r
    }

    /// The box Q with outward-rounded ends.
    pub fn q_box(&self) -> IntervalBox {
        IntervalBox::new(
            self.uncertain
                .iter()
                .map(|p| p.min.to_interval().hull(p.max.to_interval()))
                .collect(),
        )
    }

    /// Moves a point of [`Self::q_box`] into Q as reported: each coordinate clamped to the
    /// nearest floats of the exact bounds. The outward-rounded box reaches one rounding step
    /// past a bound that is not a float (0.012000000000000002 for 0.012), and a reported
    /// worst point or counterexample must lie in Q as the spec states it.
    pub fn clamp_into_q(&self, q: &mut [f64]) {
        for (x, p) in q.iter_mut().zip(&self.uncertain) {
            let (lo, hi) = (p.min.to_f64(), p.max.to_f64());
            if lo <= hi && !x.is_nan() {
                *x = x.clamp(lo, hi);
            }
        }
    }

    /// The nominal point of Q (f64).
    pub fn nominal(&self) -> Vec<f64> {
        self.uncertain.iter().map(|p| p.nominal.to_f64()).collect()
    }

    /// Numeric A**(q) as a dense (N+1) x (N+1) row-major array.
    pub fn a_star_star_at(&self, q: &[f64]) -> Vec<f64> {
        self.a_star_star_eval.eval_f64(q)
    }

    /// Encloses numeric A** over a box of Q (row-major).
    pub fn a_star_star_over(&self, q: &[Interval]) -> Result<Vec<Interval>, DomainError> {
        self.a_star_star_eval.eval_interval(q).map_err(|e| e.1)
    }

    /// (A~(q) row-major, b~(q)) in f64.
    pub fn a_tilde_at(&self, q: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let mut v = self.a_tilde_eval.eval_f64(q);
        let b = v.split_off(self.big_n() * self.big_n());
        (v, b)
    }

    /// Compiles further polynomials over this derivation's context (for example A** t for a
    /// column t of T) into a flat evaluator with the uncertain parameters as inputs.
    pub fn compile(&self, polys: &[Poly]) -> Result<Compiled, crate::cas::UnboundSymbol> {
        Compiled::new(&self.ctx, polys, &self.params)
    }

    /// Prints a polynomial of this derivation.
    pub fn print(&self, p: &Poly, style: Style) -> String {
        self.ctx.print(p, style)
    }
}

fn cas_error(err: CasError, span: Span) -> Diagnostic {
    match err {
        CasError::Domain(f, d) => Diagnostic::error(
            "E0302",
            format!("{} is evaluated outside its domain: {d}", f.name()),
        )
        .with_primary(span, "here, at the operating point or for every value"),
        CasError::DivisionByZero => Diagnostic::error(
            "E0301",
            "division by an expression that is identically zero",
        )
        .with_primary(span, "this divisor is zero"),
        other => Diagnostic::error(
            "E0305",
            format!("the algebra cannot handle this expression: {other}"),
        )
        .with_primary(span, "here"),
    }
}

/// Derives A** and everything around it from a checked spec (method.md sections 2, 3, 7).
/// Errors: E0301/E0302 (condition (i): a coefficient is not continuous on Q), E0303 (the
/// linear and nonlinear forms disagree), E0304 (the output depends on the input), E0305
/// (an expression the algebra cannot represent).
pub fn derive(spec: &ir::Spec) -> Result<Derivation, Diagnostics> {
    let model = &spec.model;
    let mut ctx = Context::new();
    let env =
        IrEnv::new(&mut ctx, model, ConstMode::Symbolic).map_err(|(e, s)| vec![cas_error(e, s)])?;
    let n = model.states.len();
    let r = spec.design.order.max(1) as usize;
    let consts: Vec<(Var, Rational)> = env
        .const_vars
        .iter()
        .zip(&model.consts)
        .map(|(&v, c)| (v, Rational::from(&c.value)))
        .collect();
    let const_map: BTreeMap<Var, Poly> = consts
        .iter()
        .map(|(v, c)| (*v, Poly::constant(c.clone())))
        .collect();

    // Located origin of each entry of (A, b, c), for continuity errors.
    let mut spans = EntrySpans::default();
    let lin_nl = match &model.nonlinear {
        Some(nl) => Some(linearise(&mut ctx, &env, model, nl, &mut spans)?),
        None => None,
    };
    let lin_given = match &model.linear {
        Some(l) => {
            let conv = |ctx: &mut Context, e: &ir::Expr| {
                env.convert(ctx, e)
                    .map_err(|(er, s)| vec![cas_error(er, s)])
            };
            let mut a = Vec::with_capacity(n);
            for row in &l.a {
                let mut rr = Vec::with_capacity(n);
                for e in row {
                    rr.push(conv(&mut ctx, e)?);
                }
                a.push(rr);
            }
            let mut b = Vec::with_capacity(n);
            for e in &l.b {
                b.push(conv(&mut ctx, e)?);
            }
            let mut c = Vec::with_capacity(n);
            for e in &l.c {
                c.push(conv(&mut ctx, e)?);
            }
            if lin_nl.is_none() {
                spans.a =
                    l.a.iter()
                        .map(|row| row.iter().map(|e| e.span).collect())
                        .collect();
                spans.b = l.b.iter().map(|e| e.span).collect();
                spans.c = l.c.iter().map(|e| e.span).collect();
            }
            Some((Matrix::from_rows(a), b, c))
        }
        None => None,
    };
    let (a_sym, b_sym, c_sym) = match (lin_nl, lin_given) {
        (Some(nl), Some(given)) => {
            check_agreement(&mut ctx, model, &nl, &given, &const_map, &env.params)?;
            nl
        }
        (Some(x), None) | (None, Some(x)) => x,
        (None, None) => {
            return Err(vec![
                Diagnostic::error(
                    "E0305",
                    "the model has neither a nonlinear nor a linear form",
                )
                .with_primary(model.span, "this model"),
            ]);
        }
    };
    let subs_consts = |ctx: &mut Context, p: &Poly| {
        ctx.subs(p, &const_map)
            .map_err(|e| vec![cas_error(e, model.span)])
    };
    let mut a_num = Matrix::zeros(n, n);
    for i in 0..n {
        for j in 0..n {
            a_num.set(i, j, subs_consts(&mut ctx, a_sym.get(i, j))?);
        }
    }
    let b_num: Vec<Poly> = b_sym
        .iter()
        .map(|p| subs_consts(&mut ctx, p))
        .collect::<Result<_, _>>()?;
    let c_num: Vec<Poly> = c_sym
        .iter()
        .map(|p| subs_consts(&mut ctx, p))
        .collect::<Result<_, _>>()?;

    let uncertain: Vec<ParamInfo> = model
        .params
        .iter()
        .map(|p| ParamInfo {
            name: p.name.clone(),
            min: Rational::from(&p.min),
            max: Rational::from(&p.max),
            nominal: Rational::from(&p.nominal),
            span: p.span,
        })
        .collect();
    let params = env.params.clone();

    // Condition (i): A, b, c continuous on Q implies A** (polynomial in them) is too.
    check_continuity(
        &ctx, &env, &a_num, &b_num, &c_num, &params, &uncertain, &spans,
    )?;

    let symbolic = build_forms(a_sym, b_sym, c_sym, r);
    let numeric = build_forms(a_num, b_num, c_num, r);

    let internal = |e: crate::cas::UnboundSymbol| {
        vec![
            Diagnostic::error("E0305", format!("the derived model still depends on `{}`", e.0))
                .with_primary(model.span, "in this model")
                .with_note("after the operating point is substituted, A, b and c may depend only on constants and uncertain parameters"),
        ]
    };
    let a_star_star_eval =
        Compiled::new(&ctx, &numeric.a_star_star.data, &params).map_err(internal)?;
    let mut tilde = numeric.a_tilde.data.clone();
    tilde.extend(numeric.b_tilde.iter().cloned());
    let a_tilde_eval = Compiled::new(&ctx, &tilde, &params).map_err(internal)?;
    let open_loop_eval = Compiled::new(&ctx, &numeric.open_loop, &params).map_err(internal)?;
    let (basis, a_star_star_basis) = basis_expansion(&ctx, &numeric.a_star_star);

    Ok(Derivation {
        model: model.name.clone(),
        n,
        r,
        states: model.states.iter().map(|s| s.name.clone()).collect(),
        uncertain,
        ctx,
        params,
        consts,
        symbolic,
        numeric,
        basis,
        a_star_star_basis,
        a_star_star_eval,
        a_tilde_eval,
        open_loop_eval,
    })
}

/// Where each entry of A, b, c comes from in the source.
#[derive(Default)]
struct EntrySpans {
    a: Vec<Vec<Span>>,
    b: Vec<Span>,
    c: Vec<Span>,
}

type Plant = (Matrix<Poly>, Vec<Poly>, Vec<Poly>);

/// Exact Jacobians of the nonlinear model at its operating point (method.md section 7).
fn linearise(
    ctx: &mut Context,
    env: &IrEnv,
    model: &ir::Model,
    nl: &ir::Nonlinear,
    spans: &mut EntrySpans,
) -> Result<Plant, Diagnostics> {
    let n = model.states.len();
    let conv = |ctx: &mut Context, e: &ir::Expr| {
        env.convert(ctx, e)
            .map_err(|(er, s)| vec![cas_error(er, s)])
    };
    let mut f = Vec::with_capacity(n);
    for e in &nl.der {
        f.push(conv(ctx, e)?);
    }
    let h = conv(ctx, &model.output.expr)?;
    let op = &nl.operating_point;
    let mut point: BTreeMap<Var, Poly> = BTreeMap::new();
    for (i, e) in op.states.iter().enumerate() {
        let p = conv(ctx, e)?;
        point.insert(env.states[i], p);
    }
    point.insert(env.input, conv(ctx, &op.input)?);
    for (i, e) in op.disturbances.iter().enumerate() {
        let p = conv(ctx, e)?;
        point.insert(env.disturbances[i], p);
    }
    let at_point = |ctx: &mut Context, p: &Poly, span: Span| {
        ctx.subs(p, &point).map_err(|e| {
            let mut d = cas_error(e, span);
            d = d.with_secondary(op.span, "at this operating point");
            vec![d]
        })
    };
    let mut a = Matrix::zeros(n, n);
    let mut b = Vec::with_capacity(n);
    for i in 0..n {
        let span = nl.der_spans.get(i).copied().unwrap_or(model.span);
        for j in 0..n {
            let d = ctx.diff(&f[i], env.states[j]);
            a.set(i, j, at_point(ctx, &d, span)?);
        }
        let d = ctx.diff(&f[i], env.input);
        b.push(at_point(ctx, &d, span)?);
    }
    let mut c = Vec::with_capacity(n);
    for j in 0..n {
        let d = ctx.diff(&h, env.states[j]);
        c.push(at_point(ctx, &d, model.output.span)?);
    }
    let d = ctx.diff(&h, env.input);
    let d = at_point(ctx, &d, model.output.span)?;
    if !d.is_zero() {
        return Err(vec![
            Diagnostic::error("E0304", "the output depends directly on the input")
                .with_primary(model.output.span, format!("d y / d {} is not zero at the operating point", model.input.name))
                .with_help("robc designs for strictly proper plants y = c(q) x; track a state or a function of the states"),
        ]);
    }
    spans.a = (0..n)
        .map(|i| vec![nl.der_spans.get(i).copied().unwrap_or(model.span); n])
        .collect();
    spans.b = (0..n)
        .map(|i| nl.der_spans.get(i).copied().unwrap_or(model.span))
        .collect();
    spans.c = vec![model.output.span; n];
    Ok((a, b, c))
}

/// Checks that the linearised nonlinear model equals the given linear form: exactly when
/// the difference simplifies to zero, otherwise numerically at the vertices and the nominal
/// point of Q (relative tolerance 1e-9).
fn check_agreement(
    ctx: &mut Context,
    model: &ir::Model,
    nl: &Plant,
    given: &Plant,
    const_map: &BTreeMap<Var, Poly>,
    params: &[Var],
) -> Result<(), Diagnostics> {
    let Some(lin) = &model.linear else {
        return Ok(());
    };
    let n = model.states.len();
    let mut entries: Vec<(String, &Poly, &Poly, Span)> = Vec::new();
    for i in 0..n {
        for j in 0..n {
            entries.push((
                format!("A[{}, {}]", i + 1, j + 1),
                nl.0.get(i, j),
                given.0.get(i, j),
                lin.a[i][j].span,
            ));
        }
    }
    for i in 0..n {
        entries.push((
            format!("b[{}]", i + 1),
            &nl.1[i],
            &given.1[i],
            lin.b[i].span,
        ));
        entries.push((
            format!("c[{}]", i + 1),
            &nl.2[i],
            &given.2[i],
            lin.c[i].span,
        ));
    }
    let mut points: Vec<Vec<f64>> = IntervalBox::new(
        model
            .params
            .iter()
            .map(|p| {
                Interval::new(
                    Rational::from(&p.min).to_f64(),
                    Rational::from(&p.max).to_f64(),
                )
            })
            .collect(),
    )
    .vertices();
    points.push(
        model
            .params
            .iter()
            .map(|p| Rational::from(&p.nominal).to_f64())
            .collect(),
    );
    let mut errors = Vec::new();
    for (name, x, y, span) in entries {
        let diff = x.sub(y);
        let Ok(diff) = ctx.subs(&diff, const_map) else {
            continue;
        };
        if diff.is_zero() {
            continue;
        }
        let xv = ctx.subs(x, const_map).unwrap_or_else(|_| x.clone());
        let mut worst: Option<(Vec<f64>, f64, f64)> = None;
        for pt in &points {
            let val =
                |p: &Poly| ctx.eval_f64(p, &|v| params.iter().position(|&w| w == v).map(|k| pt[k]));
            let (d, s) = (val(&diff), val(&xv));
            // NaN counts as a disagreement.
            let agrees = d.abs() <= 1e-9 * s.abs().max(1e-12);
            if !agrees {
                worst = Some((pt.clone(), s, s - d));
                break;
            }
        }
        if let Some((pt, lin_val, given_val)) = worst {
            let at: Vec<String> = model
                .params
                .iter()
                .zip(&pt)
                .map(|(p, v)| format!("{} = {v}", p.name))
                .collect();
            errors.push(
                Diagnostic::error("E0303", format!("the linear form disagrees with the linearised nonlinear model in {name}"))
                    .with_primary(span, format!("this entry is {given_val:.6e}"))
                    .with_note(format!(
                        "the Jacobian of the nonlinear model at the operating point gives {lin_val:.6e}{}{}",
                        if at.is_empty() { "" } else { " at " },
                        at.join(", ")
                    ))
                    .with_note(format!("linearised: {}", ctx.print(&xv, Style::Plain)))
                    .with_help("fix the entry or the nonlinear model, or give only one of the two forms"),
            );
        }
    }
    if errors.is_empty() {
        Ok(())
    } else {
        Err(errors)
    }
}

/// Maximum bisection depth and number of boxes in the continuity proof.
const CONTINUITY_DEPTH: u32 = 24;
const CONTINUITY_BOXES: usize = 20_000;

/// Condition (i) of Theorem 1: every entry of A, b, c has an interval enclosure over every
/// piece of Q after subdivision (no denominator can vanish, no function leaves its domain).
#[allow(clippy::too_many_arguments)]
fn check_continuity(
    ctx: &Context,
    env: &IrEnv,
    a: &Matrix<Poly>,
    b: &[Poly],
    c: &[Poly],
    params: &[Var],
    uncertain: &[ParamInfo],
    spans: &EntrySpans,
) -> Result<(), Diagnostics> {
    let n = b.len();
    let q = IntervalBox::new(
        uncertain
            .iter()
            .map(|p| p.min.to_interval().hull(p.max.to_interval()))
            .collect(),
    );
    let mut entries: Vec<(String, &Poly, Span)> = Vec::new();
    for i in 0..n {
        for j in 0..n {
            entries.push((
                format!("A[{}, {}]", i + 1, j + 1),
                a.get(i, j),
                spans.a[i][j],
            ));
        }
        entries.push((format!("b[{}]", i + 1), &b[i], spans.b[i]));
    }
    for (j, cj) in c.iter().enumerate() {
        entries.push((format!("c[{}]", j + 1), cj, spans.c[j]));
    }
    let mut errors = Vec::new();
    for (name, p, span) in entries {
        let Ok(comp) = Compiled::new(ctx, std::slice::from_ref(p), params) else {
            // Unbound symbols are reported when A** is compiled.
            continue;
        };
        if let Some((slot, d, at)) = find_discontinuity(&comp, &q) {
            let var = comp.slot_var(slot);
            let origins = env.origins.borrow();
            let origin = ctx
                .origin_chain(var)
                .into_iter()
                .find_map(|v| origins.get(&v).copied());
            let what = match ctx.atom(var) {
                Some(_) => ctx.print_var(var, Style::Plain, &|s| s.to_string()),
                None => ctx.symbol_name(var).unwrap_or("?").to_string(),
            };
            let code = if d == DomainError::DivisionByZero {
                "E0301"
            } else {
                "E0302"
            };
            let title = if d == DomainError::DivisionByZero {
                format!("{name} is not continuous on Q: a denominator can vanish")
            } else {
                format!("{name} is not continuous on Q: a function leaves its domain")
            };
            let at_s: Vec<String> = uncertain
                .iter()
                .zip(&at)
                .map(|(p, v)| format!("{} = {v}", p.name))
                .collect();
            let mut diag = Diagnostic::error(code, title)
                .with_primary(origin.unwrap_or(span), format!("{d} ({what})"))
                .with_note(format!(
                    "condition (i) of Theorem 1 needs every entry of A** continuous on Q; {}",
                    if at_s.is_empty() { "this holds for no value".to_string() } else { format!("near {}", at_s.join(", ")) }
                ))
                .with_help("narrow the interval of the uncertain parameter, or rewrite the model so the expression stays defined");
            if origin.is_some() && origin != Some(span) {
                diag = diag.with_secondary(span, format!("{name} comes from here"));
            }
            for p in uncertain {
                diag = diag.with_secondary(
                    p.span,
                    format!(
                        "{} ranges over [{}, {}]",
                        p.name,
                        p.min.to_f64(),
                        p.max.to_f64()
                    ),
                );
            }
            errors.push(diag);
        }
    }
    if errors.is_empty() {
        Ok(())
    } else {
        Err(errors)
    }
}

/// Branch and bound over `q`: `None` when every piece has an enclosure; otherwise the failing
/// slot, the reason and a point of the smallest failing box.
fn find_discontinuity(comp: &Compiled, q: &IntervalBox) -> Option<(usize, DomainError, Vec<f64>)> {
    let mut stack = vec![(q.clone(), 0u32)];
    let mut boxes = 0usize;
    let mut scratch = Vec::new();
    let mut out = vec![Interval::ZERO; comp.n_outputs()];
    while let Some((bx, depth)) = stack.pop() {
        boxes += 1;
        match comp.eval_interval_into(&bx.0, &mut scratch, &mut out) {
            Ok(()) => continue,
            Err((slot, d)) => {
                if depth >= CONTINUITY_DEPTH || boxes >= CONTINUITY_BOXES || bx.dim() == 0 {
                    return Some((slot, d, bx.midpoint()));
                }
                let (l, r) = bx.bisect_widest();
                stack.push((r, depth + 1));
                stack.push((l, depth + 1));
            }
        }
    }
    None
}

/// A~, b~, the determinants, adj(sI - A~) b~ and A** from A, b, c (method.md sections 2-3).
pub fn build_forms(a: Matrix<Poly>, b: Vec<Poly>, c: Vec<Poly>, r: usize) -> Forms {
    let n = b.len();
    let nn = n + r;
    let mut at = Matrix::zeros(nn, nn);
    for i in 0..r.saturating_sub(1) {
        at.set(i, i + 1, Poly::one());
    }
    for (j, cj) in c.iter().enumerate() {
        at.set(r - 1, r + j, cj.clone());
    }
    for i in 0..n {
        for j in 0..n {
            at.set(r + i, r + j, a.get(i, j).clone());
        }
    }
    let mut bt = vec![Poly::zero(); nn];
    for (i, bi) in b.iter().enumerate() {
        bt[r + i] = bi.clone();
    }
    // A~ = [[N, C], [0, A]] with N the nilpotent r x r shift, so det(sI - A~) =
    // s^r det(sI - A): one Berkowitz on A serves both, and A~ needs only the Krylov part.
    let open_loop = charpoly(&a);
    let mut det_tilde = open_loop.clone();
    det_tilde.resize(nn + 1, Poly::zero());
    let adj_b_tilde = adj_b_with_charpoly(&at, &bt, &det_tilde);
    let mut ass = Matrix::zeros(nn + 1, nn + 1);
    for (i, d) in det_tilde.iter().enumerate() {
        ass.set(i, 0, d.clone());
    }
    for (j, entry) in adj_b_tilde.iter().enumerate() {
        for (k, coef) in entry.iter().enumerate() {
            ass.set(k + 1, j + 1, coef.neg());
        }
    }
    Forms {
        a,
        b,
        c,
        a_tilde: at,
        b_tilde: bt,
        open_loop,
        det_tilde,
        adj_b_tilde,
        a_star_star: ass,
    }
}

/// The distinct monomials of `m`'s entries in a stable order (degree, then printed form)
/// and every entry written over them.
fn basis_expansion(ctx: &Context, m: &Matrix<Poly>) -> (Vec<Mono>, Vec<Vec<BasisExpansion>>) {
    let mut monos: Vec<Mono> = m
        .data
        .iter()
        .flat_map(|p| p.terms().iter().map(|t| t.0.clone()))
        .collect();
    monos.sort();
    monos.dedup();
    let key = |mono: &Mono| {
        let deg: i64 = mono.iter().map(|&(_, e)| e as i64).sum();
        (
            deg,
            ctx.print(&Poly::term(mono.clone(), Rational::ONE), Style::Plain),
        )
    };
    let mut keyed: Vec<_> = monos.into_iter().map(|mo| (key(&mo), mo)).collect();
    keyed.sort_by(|a, b| a.0.cmp(&b.0));
    let basis: Vec<Mono> = keyed.into_iter().map(|(_, mo)| mo).collect();
    let index: BTreeMap<&Mono, usize> = basis.iter().enumerate().map(|(i, mo)| (mo, i)).collect();
    let rows = (0..m.rows)
        .map(|i| {
            (0..m.cols)
                .map(|j| {
                    let mut e: BasisExpansion = m
                        .get(i, j)
                        .terms()
                        .iter()
                        .map(|(mo, c)| (index[mo], c.clone()))
                        .collect();
                    e.sort_by_key(|t| t.0);
                    e
                })
                .collect()
        })
        .collect();
    (basis, rows)
}

#[cfg(test)]
mod tests;
