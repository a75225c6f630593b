//! The derivation stage: consumes the checked model (`ir::Spec`), produces a [`Derivation`]:
//! the linearised plant A(q), b(q), c(q), the augmented A~, b~ for the reference order r,
//! det(sI - A~), adj(sI - A~) b~ and the closed-loop coefficient matrix A** (method.md
//! sections 2, 3 and 7), each with the constants as named symbols and with their exact
//! values, plus the continuity check of condition (i) and flat evaluators for later stages.
#![warn(missing_docs)]
// Index loops mirror the matrix formulas of method.md; iterators would hide them.
#![allow(clippy::needless_range_loop)]

use crate::cas::from_ir::{ConstMode, IrEnv};
use crate::cas::{
    Atom, Budget, CasError, Compiled, Context, DomainError, Interval, IntervalBox, Matrix, Measure,
    Mono, Poly, Rational, Style, TooLarge, Var, charpoly_and_adj_b_of_block_within,
};
use crate::diag::{Diagnostic, Diagnostics, Span};
use crate::ir;
use crate::numeric::sort::CompactSort;
use std::collections::BTreeMap;

mod json;
pub use json::{report, to_json, view};

/// One complete set of derived matrices (method.md sections 2-3), in one constant mode.
#[derive(Clone, Debug)]
pub struct Forms {
    /// A~(q) = [[N, C], [0, A]], N x N with N = n + r: it holds A(q) and c(q) (see
    /// [`Forms::a`], [`Forms::c`]).
    pub a_tilde: Matrix<Poly>,
    /// b~(q) = [0; b] (N entries): it holds b(q) ([`Forms::b`]).
    pub b_tilde: Vec<Poly>,
    /// The reference order r.
    pub r: usize,
    /// Coefficients of det(sI - A), s^n first (monic).
    pub open_loop: Vec<Poly>,
    /// A**, (N+1) x (N+1): rows s^N .. s^0; column 0 = det(sI - A~), column j = minus
    /// entry j-1 of adj(sI - A~) b~ (so A** holds both, once).
    pub a_star_star: Matrix<Poly>,
}

impl Forms {
    /// A(q), n x n (a copy of A~'s trailing block).
    pub fn a(&self) -> Matrix<Poly> {
        let n = self.b().len();
        let mut a = Matrix::zeros(n, n);
        for i in 0..n {
            for (j, p) in self.a_row(i).iter().enumerate() {
                a.set(i, j, p.clone());
            }
        }
        a
    }

    /// Row i of A(q).
    pub fn a_row(&self, i: usize) -> &[Poly] {
        &self.a_tilde.row(self.r + i)[self.r..]
    }

    /// b(q), the input gains (n entries).
    pub fn b(&self) -> &[Poly] {
        &self.b_tilde[self.r..]
    }

    /// c(q), the tracked output's row (n entries): row r - 1 of A~ after its first r.
    pub fn c(&self) -> &[Poly] {
        &self.a_tilde.row(self.r - 1)[self.r..]
    }

    /// Coefficients of det(sI - A~) = s^r det(sI - A), s^N first: column 0 of A**.
    pub fn det_tilde(&self) -> Vec<Poly> {
        let m = &self.a_star_star;
        (0..m.rows).map(|i| m.get(i, 0).clone()).collect()
    }

    /// Entry j of the result: the N coefficients of entry j of adj(sI - A~) b~, s^(N-1)
    /// first (minus column j + 1 of A**, rows 1..).
    pub fn adj_b_tilde(&self) -> Vec<Vec<Poly>> {
        let m = &self.a_star_star;
        (1..m.cols)
            .map(|j| (1..m.rows).map(|k| m.get(k, j).neg()).collect())
            .collect()
    }
}

/// One entry of a numeric A** written over the basis: `sum (coef * basis[index])`.
pub type BasisExpansion = Vec<(usize, Rational)>;

/// Everything derived from a spec (see the module docs).
#[derive(Clone, Debug)]
pub struct Derivation {
    /// The model's name.
    pub model: String,
    /// Plant order n.
    pub n: usize,
    /// Reference order r.
    pub r: usize,
    /// The states' names, in declaration order.
    pub states: Vec<String>,
    /// The uncertain parameters, in declaration order.
    pub uncertain: Vec<ir::Param>,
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
    /// Warnings found on the way (W0001: the operating point is not an equilibrium).
    pub warnings: Diagnostics,
    /// Whether each uncertain parameter enters A** (and so the closed loop) at all. The
    /// grids and boxes of the later stages hold an unused one at its nominal value, so that
    /// their cost grows with the parameters that matter (issue 18 item 7).
    pub used: Vec<bool>,
}

impl Derivation {
    /// N = n + r.
    pub fn big_n(&self) -> usize {
        self.n + self.r
    }

    /// The box Q (method.md section 2) in its exact, f64 and interval views, with a
    /// parameter that does not enter A** held at its nominal value (see
    /// [`Derivation::used`]): the one box synthesis and both certificates work on.
    pub fn param_box(&self) -> crate::param_box::ParamBox {
        crate::param_box::ParamBox::new(
            self.uncertain.iter().map(|p| p.name.clone()).collect(),
            self.uncertain
                .iter()
                .zip(&self.used)
                .map(|(p, &used)| match used {
                    true => (p.min.clone(), p.max.clone()),
                    false => (p.nominal.clone(), p.nominal.clone()),
                })
                .collect(),
        )
    }

    /// The box Q as intervals (outward-rounded): the interval view of
    /// [`Derivation::param_box`].
    pub fn q_box(&self) -> IntervalBox {
        self.param_box().interval()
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
        .map(|(&v, c)| (v, c.value.clone()))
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
    let (lin_nl, residuals) = match lin_nl {
        Some((plant, residuals)) => (Some(plant), residuals),
        None => (None, Vec::new()),
    };
    let warnings = match &model.nonlinear {
        Some(nl) => equilibrium_warnings(&mut ctx, model, nl, &residuals, &const_map, &env.params),
        None => Vec::new(),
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

    let uncertain = model.params.clone();
    let params = env.params.clone();

    // Condition (i): A, b, c continuous on Q implies A** (polynomial in them) is too.
    check_continuity(
        &ctx, &env, &a_num, &b_num, &c_num, &params, &uncertain, &spans,
    )?;

    // Both forms share one budget (issue 18 item 6): A** of a model with many distinct
    // nonlinear entries has up to (n + r)! terms.
    let mut budget = Budget::new(DERIVATION_WORK, DERIVATION_WORDS);
    let too_large = |e: TooLarge| vec![derivation_too_large(e, model.span)];
    let symbolic = build_forms_within(a_sym, b_sym, c_sym, r, &mut budget).map_err(too_large)?;
    let numeric = build_forms_within(a_num, b_num, c_num, r, &mut budget).map_err(too_large)?;

    let internal = |e: crate::cas::UnboundSymbol| {
        vec![
            Diagnostic::error("E0305", format!("the derived model still depends on `{}`", e.0))
                .with_primary(model.span, "in this model")
                .with_note("after the operating point is substituted, A, b and c may depend only on constants and uncertain parameters"),
        ]
    };
    let a_star_star_eval =
        Compiled::new(&ctx, &numeric.a_star_star.data, &params).map_err(internal)?;
    a_star_star_in_range(&a_star_star_eval, &uncertain, n + r + 1, model.span)?;
    let mut tilde = numeric.a_tilde.data.clone();
    tilde.extend(numeric.b_tilde.iter().cloned());
    let a_tilde_eval = Compiled::new(&ctx, &tilde, &params).map_err(internal)?;
    let open_loop_eval = Compiled::new(&ctx, &numeric.open_loop, &params).map_err(internal)?;
    let (basis, a_star_star_basis) = basis_expansion(&ctx, &numeric.a_star_star);
    let used = params
        .iter()
        .map(|&v| {
            numeric
                .a_star_star
                .data
                .iter()
                .any(|p| ctx.poly_depends_on(p, v))
        })
        .collect();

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
        warnings,
        used,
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
) -> Result<(Plant, Vec<Poly>), Diagnostics> {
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
    // f at the operating point: zero when it is an equilibrium (checked by the caller).
    let mut residuals = Vec::with_capacity(n);
    for (i, fi) in f.iter().enumerate() {
        let span = nl.der_spans.get(i).copied().unwrap_or(model.span);
        residuals.push(at_point(ctx, fi, span)?);
    }
    Ok(((a, b, c), residuals))
}

/// W0001 for every `der` equation that is provably not zero at the operating point for
/// some q in Q (issue 18 item 11): the design linearises there, so a point that is not an
/// equilibrium makes the linear model describe deviations the plant does not hold.
fn equilibrium_warnings(
    ctx: &mut Context,
    model: &ir::Model,
    nl: &ir::Nonlinear,
    residuals: &[Poly],
    const_map: &BTreeMap<Var, Poly>,
    params: &[Var],
) -> Diagnostics {
    let (points, q_box) = witness_points(model);
    let mut out = Vec::new();
    for (i, r) in residuals.iter().enumerate() {
        let Ok(r) = ctx.subs(r, const_map) else {
            continue;
        };
        if r.is_zero() {
            continue;
        }
        // Only a proved non-zero value is reported: a residual of rounding size is not.
        let Agreement::DiffersAt(pt) = compare(ctx, &r, &Poly::one(), params, &points, &q_box)
        else {
            continue;
        };
        let at_f64: Vec<f64> = pt.iter().map(Rational::to_f64).collect();
        let value = ctx.eval_f64(&r, &|v| {
            params.iter().position(|&w| w == v).map(|k| at_f64[k])
        });
        let at: Vec<String> = model
            .params
            .iter()
            .zip(&at_f64)
            .map(|(p, v)| format!("{} = {v}", p.name))
            .collect();
        let state = &model.states[i].name;
        out.push(
            Diagnostic::warning(
                "W0001",
                format!("the operating point is not an equilibrium: der {state} is not zero there"),
            )
            .with_primary(
                nl.der_spans.get(i).copied().unwrap_or(model.span),
                format!(
                    "this is {value:.6e} at the operating point{}{}",
                    if at.is_empty() { "" } else { ", " },
                    at.join(", ")
                ),
            )
            .with_secondary(nl.operating_point.span, "the operating point")
            .with_note(format!(
                "der {state} there: {}",
                ctx.print_brief(&r, Style::Plain)
            ))
            .with_help(
                "choose states, input and disturbances at which every `der` is zero; robc \
                 linearises at this point",
            ),
        );
    }
    out
}

/// How many interior points of Q the agreement check tries for a witness.
const AGREEMENT_POINTS: usize = 32;
/// Boxes of the interval bound on a difference with atoms.
const AGREEMENT_BOXES: usize = 4096;
/// Relative size below which an enclosed difference counts as rounding.
const AGREEMENT_TOLERANCE: f64 = 1e-9;
const PRIMES: [i64; 10] = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29];

/// The radical inverse of `j` in `base` (a Halton coordinate in (0, 1)), exactly.
fn halton(mut j: i64, base: i64) -> Rational {
    let (mut num, mut den) = (0i64, 1i64);
    while j > 0 && den < i64::MAX / base / base {
        num = num * base + j % base;
        den *= base;
        j /= base;
    }
    Rational::new(num, den)
}

/// What is known about a difference of the two forms on Q.
enum Agreement {
    /// Zero on Q (to within rounding, proved by interval bounds, where atoms are involved).
    Equal,
    /// Non-zero at this point: exactly, or by an enclosure that excludes 0.
    DiffersAt(Vec<Rational>),
    /// Neither: the largest bound found, and where.
    Undecided(Vec<Rational>, f64),
}

/// Decides whether `diff` (the linearised entry `x` minus the given one, both after the
/// constants) vanishes on Q (issue 18 item 3). A difference without atoms is a non-zero
/// polynomial, so it differs somewhere: at one of `points`, found by exact evaluation. With
/// atoms (sin, sqrt, ...) a point whose exact value or interval enclosure is non-zero is a
/// witness; otherwise interval bounds over a subdivision of Q decide whether the
/// difference is within rounding of zero everywhere.
fn compare(
    ctx: &mut Context,
    diff: &Poly,
    x: &Poly,
    params: &[Var],
    points: &[Vec<Rational>],
    q_box: &[Interval],
) -> Agreement {
    let atom_free = diff.vars().iter().all(|&v| ctx.atom(v).is_none());
    // The difference, the entry, and the gradient of the difference (for the mean-value
    // form, which is exact where the derivative cancels: d/dq (sin^2 + cos^2 - 1) = 0).
    let mut outputs = vec![diff.clone(), x.clone()];
    outputs.extend(params.iter().map(|&v| ctx.diff(diff, v)));
    let Ok(comp) = Compiled::new(ctx, &outputs, params) else {
        return Agreement::DiffersAt(points[0].clone());
    };
    for pt in points {
        let exact = ctx.eval_exact(diff, &|v: Var| {
            params.iter().position(|&w| w == v).map(|k| pt[k].clone())
        });
        match exact {
            Some(d) if !d.is_zero() => return Agreement::DiffersAt(pt.clone()),
            Some(_) => continue,
            None => {}
        }
        let at: Vec<Interval> = pt.iter().map(Rational::to_interval).collect();
        if let Ok(v) = comp.eval_interval(&at)
            && !v[0].contains(0.0)
        {
            return Agreement::DiffersAt(pt.clone());
        }
    }
    if atom_free {
        // A non-zero polynomial vanishing at every point tried: Q is degenerate in the
        // variables it has (a fixed parameter), so it is zero on Q.
        return Agreement::Equal;
    }
    // Interval bounds of |diff| against |x| over a subdivision of Q.
    let mut stack = vec![IntervalBox::new(q_box.to_vec())];
    let mut boxes = 0usize;
    let mut worst = (0.0f64, points[0].clone());
    while let Some(bx) = stack.pop() {
        boxes += 1;
        let mid = bx.midpoint();
        let at_mid = point_box(&mid);
        let within = match (comp.eval_interval(&bx.0), comp.eval_interval(&at_mid)) {
            (Ok(v), Ok(vm)) => {
                // diff(X) lies in diff(m) + sum_k d diff / d q_k (X) (X_k - m_k).
                let mut mv = vm[0];
                for (k, &m) in mid.iter().enumerate() {
                    mv = mv + v[2 + k] * (bx.0[k] - Interval::point(m));
                }
                let (d, scale) = (v[0].mag().min(mv.mag()), v[1].mag().max(1e-12));
                if d > worst.0 {
                    worst = (
                        d,
                        mid.iter()
                            .map(|&m| crate::cas::Rational::from_f64(m).unwrap_or(Rational::ZERO))
                            .collect(),
                    );
                }
                d <= AGREEMENT_TOLERANCE * scale
            }
            _ => false,
        };
        if within {
            continue;
        }
        if boxes + stack.len() >= AGREEMENT_BOXES || bx.dim() == 0 {
            return Agreement::Undecided(worst.1, worst.0);
        }
        let (l, r) = bx.bisect_widest();
        stack.push(r);
        stack.push(l);
    }
    Agreement::Equal
}

/// The candidate witness points of Q and Q as a box (see [`compare`]).
fn witness_points(model: &ir::Model) -> (Vec<Vec<Rational>>, Vec<Interval>) {
    // Exact candidate points: the vertices, the nominal point, then a Halton sequence
    // inside Q. A non-zero polynomial difference is non-zero at almost every point, so one
    // of them is a witness; where atoms make exact evaluation impossible, a point
    // interval enclosure that excludes 0 is one.
    let lo: Vec<Rational> = model.params.iter().map(|p| p.min.clone()).collect();
    let hi: Vec<Rational> = model.params.iter().map(|p| p.max.clone()).collect();
    let nominal: Vec<Rational> = model.params.iter().map(|p| p.nominal.clone()).collect();
    let mut points: Vec<Vec<Rational>> = Vec::new();
    for corner in 0..1usize << lo.len().min(10) {
        points.push(
            (0..lo.len())
                .map(|k| {
                    if corner >> k & 1 == 1 {
                        hi[k].clone()
                    } else {
                        lo[k].clone()
                    }
                })
                .collect(),
        );
    }
    points.push(nominal);
    for j in 1..=AGREEMENT_POINTS as i64 {
        points.push(
            (0..lo.len())
                .map(|k| {
                    let t = halton(j, PRIMES[k % PRIMES.len()]);
                    &lo[k] + &(&(&hi[k] - &lo[k]) * &t)
                })
                .collect(),
        );
    }
    let q_box = lo
        .iter()
        .zip(&hi)
        .map(|(a, b)| a.to_interval().hull(b.to_interval()))
        .collect();
    (points, q_box)
}

/// Checks that the linearised nonlinear model equals the given linear form on all of Q
/// (issue 18 item 3): exactly when the difference simplifies to zero; a difference that does
/// not is rejected with a point where it is non-zero, unless it has atoms and interval
/// bounds show it is rounding everywhere on Q. See [`compare`].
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
    let (points, q_box) = witness_points(model);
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
        let verdict = compare(ctx, &diff, &xv, params, &points, &q_box);
        let (pt, how) = match verdict {
            Agreement::Equal => continue,
            Agreement::DiffersAt(pt) => (pt, None),
            Agreement::Undecided(pt, bound) => (pt, Some(bound)),
        };
        let at_f64: Vec<f64> = pt.iter().map(Rational::to_f64).collect();
        let val = |p: &Poly| {
            ctx.eval_f64(p, &|v| {
                params.iter().position(|&w| w == v).map(|k| at_f64[k])
            })
        };
        let (lin_val, d) = (val(&xv), val(&diff));
        let given_val = lin_val - d;
        let at: Vec<String> = model
            .params
            .iter()
            .zip(&pt)
            .map(|(p, v)| format!("{} = {}", p.name, v.to_f64()))
            .collect();
        let at_s = if at.is_empty() {
            String::new()
        } else {
            format!(" at {}", at.join(", "))
        };
        let title = match how {
            None => {
                format!("the linear form disagrees with the linearised nonlinear model in {name}")
            }
            Some(_) => format!(
                "robc cannot show that the linear form equals the linearised nonlinear model in {name}"
            ),
        };
        let mut diag = Diagnostic::error("E0303", title)
            .with_primary(span, format!("this entry is {given_val:.6e}{at_s}"))
            .with_note(format!(
                "the Jacobian of the nonlinear model at the operating point gives {lin_val:.6e}{at_s}"
            ))
            .with_note(format!("linearised: {}", ctx.print_brief(&xv, Style::Plain)))
            .with_note(format!(
                "difference (linearised - given): {}",
                ctx.print_brief(&diff, Style::Plain)
            ));
        if let Some(bound) = how {
            diag = diag.with_note(format!(
                "the difference is not identically zero as an expression, and interval \
                 arithmetic bounds it only by {bound:.3e} on Q, more than rounding explains"
            ));
        }
        errors.push(
            diag.with_help(
                "fix the entry or the nonlinear model, or give only one of the two forms",
            ),
        );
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
    uncertain: &[ir::Param],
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
        if let Some((slot, d, bx)) = find_discontinuity(&comp, &q) {
            let (found, at) = classify(ctx, &comp, params, &bx);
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
            let at_s: Vec<String> = uncertain
                .iter()
                .zip(&at)
                .map(|(p, v)| format!("{} = {v}", p.name))
                .collect();
            let near = if at_s.is_empty() {
                String::new()
            } else {
                format!(" {}", at_s.join(", "))
            };
            let division = d == DomainError::DivisionByZero;
            // What is known, said as such (issue 18 item 8): a proved failure at a point, a
            // value f64 cannot hold there, or only that interval bounds did not decide.
            let (code, title, label) = match found {
                Found::Proved => (
                    if division { "E0301" } else { "E0302" },
                    format!(
                        "{name} is not continuous on Q: {} at{near}",
                        if division {
                            "a denominator vanishes"
                        } else {
                            "a function leaves its domain"
                        }
                    ),
                    format!("{d} ({what})"),
                ),
                Found::OutOfRange => (
                    "E0306",
                    format!("{name} leaves the range of floating-point numbers on Q"),
                    format!("{what} overflows, or underflows to 0, near{near}"),
                ),
                Found::Undecided => (
                    if division { "E0301" } else { "E0302" },
                    format!(
                        "robc cannot show that {name} is continuous on Q: interval bounds do \
                         not exclude {}",
                        if division {
                            "a zero denominator"
                        } else {
                            "a value outside a function's domain"
                        }
                    ),
                    format!(
                        "not decided near{near} within {CONTINUITY_DEPTH} bisections and \
                         {CONTINUITY_BOXES} boxes ({what})"
                    ),
                ),
            };
            let mut diag = Diagnostic::error(code, title)
                .with_primary(origin.unwrap_or(span), label)
                .with_note("condition (i) of Theorem 1 needs every entry of A** continuous on Q")
                .with_help("narrow the interval of the uncertain parameter, or rewrite the model so the expression stays defined");
            if origin.is_some() && origin != Some(span) {
                diag = diag.with_secondary(span, format!("{name} comes from here"));
            }
            errors.push(with_ranges(diag, uncertain));
        } else if let Some((at, proved)) = find_overflow(&comp, &q) {
            // Defined everywhere but not representable: an entry that overflows f64
            // somewhere in Q (issue 14 item 1) would turn every later numeric kernel's
            // input infinite; it is refused here with the entry and the point.
            let near = point_text(uncertain, &at);
            let (title, label) = if proved {
                (
                    format!("{name} leaves the range of floating-point numbers on Q"),
                    format!("this value is not finite in f64 at {near}"),
                )
            } else {
                (
                    format!(
                        "robc cannot show that {name} stays within the range of floating-point \
                         numbers on Q"
                    ),
                    format!(
                        "no finite bound near {near} within {CONTINUITY_DEPTH} bisections and \
                         {CONTINUITY_BOXES} boxes"
                    ),
                )
            };
            let diag = Diagnostic::error("E0306", title)
                .with_primary(span, label)
                .with_note("the design, the certificate and the generated code compute in f64")
                .with_help("narrow the interval of the uncertain parameter, or rescale the model (other units) so its entries stay below about 1e308");
            errors.push(with_ranges(diag, uncertain));
        }
    }
    if errors.is_empty() {
        Ok(())
    } else {
        Err(errors)
    }
}

/// E0306 for A** itself: its entries are products of entries of A, b and c that are each
/// finite on Q, and may still overflow f64 (issue 14 item 1). Names the first entry that is
/// not finite at the point found.
fn a_star_star_in_range(
    comp: &Compiled,
    uncertain: &[ir::Param],
    size: usize,
    model_span: Span,
) -> Result<(), Diagnostics> {
    let q = IntervalBox::new(
        uncertain
            .iter()
            .map(|p| p.min.to_interval().hull(p.max.to_interval()))
            .collect(),
    );
    let Some((at, proved)) = find_overflow(comp, &q) else {
        return Ok(());
    };
    let mut out = vec![Interval::ZERO; comp.n_outputs()];
    let entry = comp
        .eval_interval_into(&point_box(&at), &mut Vec::new(), &mut out)
        .ok()
        .and_then(|()| {
            out.iter()
                .position(|v| !(v.lo.is_finite() && v.hi.is_finite()))
        })
        .map(|k| format!("A**[{}, {}]", k / size + 1, k % size + 1));
    let near = point_text(uncertain, &at);
    let what = entry.unwrap_or_else(|| "an entry of A**".into());
    let title = if proved {
        format!("{what} leaves the range of floating-point numbers on Q")
    } else {
        format!(
            "robc cannot show that {what} stays within the range of floating-point numbers on Q"
        )
    };
    let diag = Diagnostic::error("E0306", title)
        .with_primary(
            model_span,
            if proved {
                format!("A** of this model is not finite in f64 at {near}")
            } else {
                format!("no finite bound on A** near {near}")
            },
        )
        .with_note("A** (method.md section 3) multiplies entries of A, b and c; each is finite on Q, their products are not")
        .with_help("narrow the interval of the uncertain parameter, or rescale the model (other units) so its entries stay smaller");
    Err(vec![with_ranges(diag, uncertain)])
}

/// `q1 = 1.5, q2 = 3`: a point of Q in the parameters' names.
fn point_text(uncertain: &[ir::Param], at: &[f64]) -> String {
    let parts: Vec<String> = uncertain
        .iter()
        .zip(at)
        .map(|(p, v)| format!("{} = {v}", p.name))
        .collect();
    parts.join(", ")
}

/// A secondary label on each uncertain parameter's declaration giving its interval.
fn with_ranges(mut diag: Diagnostic, uncertain: &[ir::Param]) -> Diagnostic {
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
    diag
}

/// Branch and bound over `q` for an entry that is defined on all of Q: `None` when every
/// piece has a finite enclosure; otherwise a point where the entry is not finite in f64
/// (`true`: evaluated there as a point), or the midpoint of the last piece the search could
/// not bound (`false`).
fn find_overflow(comp: &Compiled, q: &IntervalBox) -> Option<(Vec<f64>, bool)> {
    let mut scratch = Vec::new();
    let mut out = vec![Interval::ZERO; comp.n_outputs()];
    let finite = |out: &[Interval]| out.iter().all(|v| v.lo.is_finite() && v.hi.is_finite());
    bisect_until(q, |bx, last| {
        if comp
            .eval_interval_into(&bx.0, &mut scratch, &mut out)
            .is_ok()
            && finite(&out)
        {
            return Piece::Holds;
        }
        for at in probe_points(bx) {
            if comp
                .eval_interval_into(&point_box(&at), &mut scratch, &mut out)
                .is_ok()
                && !finite(&out)
            {
                return Piece::Fails((at, true));
            }
        }
        if last {
            Piece::Fails((bx.midpoint(), false))
        } else {
            Piece::Split
        }
    })
}

/// What [`bisect_until`] learns from one piece of Q.
enum Piece<T> {
    /// The property holds on the whole piece.
    Holds,
    /// It fails, with what the caller reports.
    Fails(T),
    /// Undecided: bisect the piece.
    Split,
}

/// Depth-first bisection of `q` (widest side first) for the continuity and range checks:
/// `test(piece, last)` decides each piece; `last` is true when the piece may not be split
/// again ([`CONTINUITY_DEPTH`] bisections, [`CONTINUITY_BOXES`] boxes, or a point), and
/// then `test` must not answer `Split`. The first failure ends the search.
fn bisect_until<T>(
    q: &IntervalBox,
    mut test: impl FnMut(&IntervalBox, bool) -> Piece<T>,
) -> Option<T> {
    let mut stack = vec![(q.clone(), 0u32)];
    let mut boxes = 0usize;
    while let Some((bx, depth)) = stack.pop() {
        boxes += 1;
        let last = depth >= CONTINUITY_DEPTH || boxes >= CONTINUITY_BOXES || bx.dim() == 0;
        match test(&bx, last) {
            Piece::Holds => {}
            Piece::Fails(found) => return Some(found),
            Piece::Split => {
                let (l, r) = bx.bisect_widest();
                stack.push((r, depth + 1));
                stack.push((l, depth + 1));
            }
        }
    }
    None
}

/// The points of a box the diagnoses evaluate at: its vertices (up to ten sides) and its
/// midpoint.
fn probe_points(bx: &IntervalBox) -> Vec<Vec<f64>> {
    let mut points = if bx.dim() <= 10 {
        bx.vertices()
    } else {
        Vec::new()
    };
    points.push(bx.midpoint());
    points
}

/// A point as a box of point intervals.
fn point_box(at: &[f64]) -> Vec<Interval> {
    at.iter().map(|&m| Interval::point(m)).collect()
}

/// What a failed continuity search knows at the point it stopped.
enum Found {
    /// The failing atom's argument is exactly zero there (a denominator) or exactly
    /// outside the domain (an even root of a negative number).
    Proved,
    /// The evaluation at the point itself meets a value f64 cannot represent.
    OutOfRange,
    /// Neither: interval bounds could not decide.
    Undecided,
}

/// Classifies a discontinuity found on the box `bx` (the last one the search looked at) by
/// evaluating at its vertices and midpoint exactly (where the failing atom's argument is
/// rational) and as point enclosures. Returns what is known and the point it concerns.
fn classify(ctx: &Context, comp: &Compiled, params: &[Var], bx: &IntervalBox) -> (Found, Vec<f64>) {
    let candidates = probe_points(bx);
    let mut out_of_range = None;
    for at in &candidates {
        match at_point(ctx, comp, params, at) {
            Found::Proved => return (Found::Proved, at.clone()),
            Found::OutOfRange => {
                out_of_range.get_or_insert_with(|| at.clone());
            }
            Found::Undecided => {}
        }
    }
    match out_of_range {
        Some(at) => (Found::OutOfRange, at),
        None => (Found::Undecided, bx.midpoint()),
    }
}

/// What evaluation at the single point `at` shows (see [`classify`]).
fn at_point(ctx: &Context, comp: &Compiled, params: &[Var], at: &[f64]) -> Found {
    let mut scratch = Vec::new();
    let mut out = vec![Interval::ZERO; comp.n_outputs()];
    let Err((slot, _)) = comp.eval_interval_into(&point_box(at), &mut scratch, &mut out) else {
        return Found::Undecided;
    };
    let exact: Vec<Option<Rational>> = at.iter().map(|&m| Rational::from_f64(m)).collect();
    let value = |p: &Poly| {
        ctx.eval_exact(p, &|v: Var| {
            params
                .iter()
                .position(|&w| w == v)
                .and_then(|k| exact[k].clone())
        })
    };
    let proved = match ctx.atom(comp.slot_var(slot)) {
        Some(Atom::Root(p, 1)) => value(p).is_some_and(|v| v.is_zero()),
        Some(Atom::Root(p, k)) if k % 2 == 0 => value(p).is_some_and(|v| v.is_negative()),
        _ => false,
    };
    let out_of_range = scratch.iter().any(|v| {
        !v.lo.is_finite() || !v.hi.is_finite() || (v.mag() > 0.0 && v.mag() < f64::MIN_POSITIVE)
    });
    if proved {
        Found::Proved
    } else if out_of_range {
        Found::OutOfRange
    } else {
        Found::Undecided
    }
}

/// Branch and bound over `q`: `None` when every piece has an enclosure; otherwise the failing
/// slot, the reason and a point of the smallest failing box.
fn find_discontinuity(
    comp: &Compiled,
    q: &IntervalBox,
) -> Option<(usize, DomainError, IntervalBox)> {
    let mut scratch = Vec::new();
    let mut out = vec![Interval::ZERO; comp.n_outputs()];
    bisect_until(q, |bx, last| {
        match comp.eval_interval_into(&bx.0, &mut scratch, &mut out) {
            Ok(()) => Piece::Holds,
            Err((slot, d)) if last => Piece::Fails((slot, d, bx.clone())),
            Err(_) => Piece::Split,
        }
    })
}

/// The derivation's budget in term products ([`Budget`]): a dense 24 x 24 matrix in two
/// parameters (beyond the 20-state limit) takes 4.4e7 in about half a second.
pub const DERIVATION_WORK: u64 = 400_000_000;

/// The derivation's budget in words of results, 128 MiB: a dense 24 x 24 matrix in two
/// parameters takes 3.2e6.
pub const DERIVATION_WORDS: u64 = 16 << 20;

/// E0307 for a derivation stopped by its budget.
fn derivation_too_large(e: TooLarge, span: Span) -> Diagnostic {
    let (what, reached, limit) = match e.measure {
        Measure::Work => (
            "products of terms",
            e.reached.to_string(),
            e.limit.to_string(),
        ),
        Measure::Size => (
            "MiB of terms",
            format!("{:.0}", e.reached as f64 * 8.0 / (1u64 << 20) as f64),
            format!("{}", e.limit.saturating_mul(8) >> 20),
        ),
    };
    Diagnostic::error(
        "E0307",
        "the derivation of A** grows too large for this model",
    )
    .with_primary(span, "in this model")
    .with_note(format!(
        "the characteristic polynomial and adj(sI - A~) b~ needed {reached} {what} when robc stopped; the limit is {limit} {what}"
    ))
    .with_help(
        "every distinct nonlinear entry (sin(q1 + q2), sqrt(q3), ...) is a separate symbol to the exact algebra, and det(sI - A) of n states in many symbols has up to n! terms: use fewer distinct functions of the parameters (a parameter that enters through one function can be declared as that function's value), or fewer states",
    )
}

/// A~, b~, the determinants, adj(sI - A~) b~ and A** from A, b, c (method.md sections 2-3).
pub fn build_forms(a: Matrix<Poly>, b: Vec<Poly>, c: Vec<Poly>, r: usize) -> Forms {
    crate::cas::unlimited(build_forms_within(a, b, c, r, &mut Budget::unlimited()))
}

/// [`build_forms`] within `budget` (term products of the characteristic polynomial and
/// the Krylov recurrence, [`Budget`]).
pub fn build_forms_within(
    a: Matrix<Poly>,
    b: Vec<Poly>,
    c: Vec<Poly>,
    r: usize,
    budget: &mut Budget,
) -> Result<Forms, TooLarge> {
    let n = b.len();
    let nn = n + r;
    // A, b and c move into A~ and b~ (Forms reads them back from there).
    let mut at = Matrix::zeros(nn, nn);
    for i in 0..r.saturating_sub(1) {
        at.set(i, i + 1, Poly::one());
    }
    for (j, cj) in c.into_iter().enumerate() {
        at.set(r - 1, r + j, cj);
    }
    let mut a = a;
    for i in 0..n {
        for j in 0..n {
            at.set(r + i, r + j, std::mem::take(&mut a.data[i * a.cols + j]));
        }
    }
    let mut bt: Vec<Poly> = std::iter::repeat_with(Poly::zero).take(r).collect();
    bt.extend(b);
    // A~ = [[N, C], [0, A]] with N the nilpotent r x r shift, so det(sI - A~) =
    // s^r det(sI - A): one Berkowitz on A serves both, over the packing of A~ that the
    // Krylov part uses.
    let (det_tilde, adj_b_tilde) = charpoly_and_adj_b_of_block_within(&at, &bt, r, budget)?;
    let open_loop = det_tilde[..=n].to_vec();
    // Moved into A**, negated in place: no coefficient is copied.
    let mut ass = Matrix::zeros(nn + 1, nn + 1);
    for (i, d) in det_tilde.into_iter().enumerate() {
        ass.set(i, 0, d);
    }
    for (j, entry) in adj_b_tilde.into_iter().enumerate() {
        for (k, coef) in entry.into_iter().enumerate() {
            ass.set(k + 1, j + 1, coef.negated());
        }
    }
    Ok(Forms {
        a_tilde: at,
        b_tilde: bt,
        r,
        open_loop,
        a_star_star: ass,
    })
}

/// The distinct monomials of `m`'s entries in a stable order (degree, then printed form)
/// and every entry written over them.
fn basis_expansion(ctx: &Context, m: &Matrix<Poly>) -> (Vec<Mono>, Vec<Vec<BasisExpansion>>) {
    let mut monos: Vec<Mono> = m
        .data
        .iter()
        .flat_map(|p| p.terms().iter().map(|t| t.0.clone()))
        .collect();
    monos.compact_sort();
    monos.dedup();
    let key = |mono: &Mono| {
        let deg: i64 = mono.iter().map(|&(_, e)| e as i64).sum();
        (
            deg,
            ctx.print(&Poly::term(mono.clone(), Rational::ONE), Style::Plain),
        )
    };
    let mut keyed: Vec<_> = monos.into_iter().map(|mo| (key(&mo), mo)).collect();
    keyed.compact_sort_by(|a, b| a.0.cmp(&b.0));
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
                    e.compact_sort_by_key(|t| t.0);
                    e
                })
                .collect()
        })
        .collect();
    (basis, rows)
}

#[cfg(test)]
mod tests;
