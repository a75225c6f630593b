use super::*;

fn setup() -> (Context, Poly, Poly) {
    let mut ctx = Context::new();
    let x = Poly::var(ctx.symbol("x"));
    let y = Poly::var(ctx.symbol("y"));
    (ctx, x, y)
}

#[test]
fn chain_rule_through_atoms() {
    let (mut ctx, x, y) = setup();
    let xv = ctx.lookup("x").unwrap();
    // d/dx sin(x^2 y) = 2 x y cos(x^2 y)
    let arg = x.pow(2).mul(&y);
    let s = ctx.func(Func::Sin, vec![arg.clone()]).unwrap();
    let d = ctx.diff(&s, xv);
    let c = ctx.func(Func::Cos, vec![arg]).unwrap();
    assert_eq!(d, c.mul(&x).mul(&y).scale(&Rational::int(2)));
    // d/dx sqrt(x^2 + y^2) = x / sqrt(x^2 + y^2)
    let r = ctx.root(&x.pow(2).add(&y.pow(2)), 2).unwrap();
    let dr = ctx.diff(&r, xv);
    let want = ctx.div(&x, &r).unwrap();
    assert_eq!(dr, want);
    // d/dx 1/(1 + x) = -1/(1 + x)^2
    let inv = ctx.recip(&Poly::one().add(&x)).unwrap();
    let di = ctx.diff(&inv, xv);
    assert_eq!(di, inv.pow(2).neg());
}

#[test]
fn derivatives_match_finite_differences() {
    let (mut ctx, x, y) = setup();
    let xv = ctx.lookup("x").unwrap();
    let yv = ctx.lookup("y").unwrap();
    let t = ctx.func(Func::Tan, vec![x.clone()]).unwrap();
    let e = ctx.func(Func::Exp, vec![x.mul(&y)]).unwrap();
    let a = ctx.func(Func::Atan2, vec![y.clone(), x.clone()]).unwrap();
    let l = ctx
        .func(Func::Log, vec![x.pow(2).add(&Poly::one())])
        .unwrap();
    let th = ctx.func(Func::Tanh, vec![y.clone()]).unwrap();
    let at = ctx.func(Func::Atan, vec![x.mul(&y)]).unwrap();
    let cr = ctx
        .pow_rational(&x.add(&Poly::int(3)), &Rational::new(2, 3))
        .unwrap();
    let p = t.mul(&e).add(&a).add(&l.mul(&th)).add(&at).add(&cr);
    let d = ctx.diff(&p, xv);
    let val = |px: f64| {
        ctx.eval_f64(&p, &|v| {
            Some(if v == xv {
                px
            } else if v == yv {
                0.7
            } else {
                f64::NAN
            })
        })
    };
    let h = 1e-6;
    let fd = (val(0.4 + h) - val(0.4 - h)) / (2.0 * h);
    let an = ctx.eval_f64(&d, &|v| Some(if v == xv { 0.4 } else { 0.7 }));
    assert!((fd - an).abs() < 1e-6 * an.abs().max(1.0), "{fd} vs {an}");
}

#[test]
fn substitution_folds_constants() {
    let mut ctx = Context::new();
    let u = ctx.symbol("U");
    ctx.set_positive(u, true);
    let a = ctx.symbol("alpha");
    let (up, ap) = (Poly::var(u), Poly::var(a));
    // V = sqrt((U tan(alpha))^2 + U^2) at alpha = 0 is U.
    let w = up.mul(&ctx.func(Func::Tan, vec![ap.clone()]).unwrap());
    let v = ctx.root(&w.pow(2).add(&up.pow(2)), 2).unwrap();
    let map = BTreeMap::from([(a, Poly::zero())]);
    assert_eq!(ctx.subs(&v, &map).unwrap(), up);
    let c = ctx.func(Func::Cos, vec![ap.clone()]).unwrap();
    assert_eq!(ctx.subs(&c.pow(2), &map).unwrap(), Poly::one());
    // Substituting U = 284.4 gives the exact rational.
    let map = BTreeMap::from([(u, Poly::constant(Rational::parse("284.4").unwrap()))]);
    let v2 = ctx.subs(&v, &BTreeMap::from([(a, Poly::zero())])).unwrap();
    assert_eq!(
        ctx.subs(&v2, &map).unwrap(),
        Poly::constant(Rational::parse("284.4").unwrap())
    );
}

#[test]
fn constant_domain_errors() {
    let mut ctx = Context::new();
    assert!(matches!(
        ctx.root(&Poly::int(-4), 2),
        Err(CasError::Domain(..))
    ));
    assert!(matches!(
        ctx.func(Func::Log, vec![Poly::zero()]),
        Err(CasError::Domain(..))
    ));
    assert_eq!(ctx.recip(&Poly::zero()), Err(CasError::DivisionByZero));
    assert_eq!(ctx.root(&Poly::int(9), 2).unwrap(), Poly::int(3));
}

#[test]
fn interval_evaluation_locates_domain_errors() {
    let (mut ctx, x, _y) = setup();
    let xv = ctx.lookup("x").unwrap();
    let inv = ctx.recip(&Poly::one().add(&x)).unwrap();
    let s = ctx.root(&x, 2).unwrap();
    let box1 = |v: Var| (v == xv).then_some(Interval::new(-2.0, 0.0));
    let r = ctx.eval_interval(&inv, &box1);
    assert_eq!(r.unwrap_err().1, DomainError::DivisionByZero);
    assert_eq!(
        ctx.eval_interval(&s, &box1).unwrap_err().1,
        DomainError::SqrtOfNegative
    );
    let box2 = |v: Var| (v == xv).then_some(Interval::new(1.0, 3.0));
    let r = ctx.eval_interval(&inv, &box2).unwrap();
    assert!(r.contains(0.5) && r.contains(0.25));
}

#[test]
fn printers() {
    let mut ctx = Context::new();
    let m = Poly::var(ctx.symbol("m"));
    let c = Poly::var(ctx.symbol("C_La"));
    let rho = Poly::var(ctx.symbol("rho"));
    let p = ctx
        .div(&c.mul(&rho), &m.scale(&Rational::int(2)))
        .unwrap()
        .neg()
        .add(&Poly::one());
    assert_eq!(ctx.print(&p, Style::Plain), "-C_La*rho/(2*m) + 1");
    assert_eq!(ctx.print(&p, Style::Rust), "-C_La * rho / (2.0 * m) + 1.0");
    assert_eq!(
        ctx.print(&p, Style::Latex),
        "-\\frac{C_{La} \\rho}{2 m} + 1"
    );
    let s = ctx.func(Func::Sin, vec![c.clone()]).unwrap();
    assert_eq!(
        ctx.print(&s.pow(2).scale(&Rational::new(3, 2)), Style::Plain),
        "3*sin(C_La)^2/2"
    );
    assert_eq!(ctx.print(&s, Style::Rust), "(C_La).sin()");
}

#[test]
fn printing_does_not_depend_on_interning_order() {
    let mut c1 = Context::new();
    let (a1, b1) = (Poly::var(c1.symbol("a")), Poly::var(c1.symbol("b")));
    let mut c2 = Context::new();
    let (b2, a2) = (Poly::var(c2.symbol("b")), Poly::var(c2.symbol("a")));
    let p1 = a1.add(&b1).pow(3).sub(&a1);
    let p2 = a2.add(&b2).pow(3).sub(&a2);
    assert_eq!(c1.print(&p1, Style::Plain), c2.print(&p2, Style::Plain));
}

#[test]
fn decimal_style_rounds_coefficients() {
    let mut ctx = Context::new();
    let q = Poly::var(ctx.symbol("q"));
    let p = q
        .scale(&Rational::new(27197, 100000))
        .add(&Poly::constant(Rational::new(205031, 10000)));
    assert_eq!(ctx.print(&p, Style::Decimal), "0.27197*q + 20.5031");
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]

    /// The derivative of a sum of many terms (with atoms in them) is the sum of the terms'
    /// derivatives: collecting every chain-rule term and combining them once gives exactly
    /// what adding them one by one gives.
    #[test]
    fn derivative_of_a_sum_is_the_sum_of_derivatives(
        terms in proptest::collection::vec((0u32..4, 0u32..4, 0u32..3, -20i64..20), 1..40)
    ) {
        let (mut ctx, x, y) = setup();
        let xv = ctx.lookup("x").unwrap();
        let s = ctx.func(Func::Sin, vec![x.mul(&y)]).unwrap();
        let parts: Vec<Poly> = terms
            .iter()
            .map(|&(i, j, k, c)| x.pow(i).mul(&y.pow(j)).mul(&s.pow(k)).scale(&Rational::int(c)))
            .collect();
        let whole = parts.iter().fold(Poly::zero(), |acc, p| acc.add(p));
        let by_parts = parts
            .iter()
            .map(|p| ctx.diff(p, xv))
            .collect::<Vec<_>>()
            .iter()
            .fold(Poly::zero(), |acc, p| acc.add(p));
        proptest::prop_assert_eq!(ctx.diff(&whole, xv), by_parts);
    }
}

/// The chain `a' = (a + q)^2 x + sin(a) a` of `levels` levels from `a = x`, its d/dx, and
/// the sizes: atoms after building it, atoms after differentiating, printed length of d/dx.
fn shared_chain(levels: usize) -> (Context, Poly, Poly, [usize; 3]) {
    let (mut ctx, x, _) = setup();
    let xv = ctx.lookup("x").unwrap();
    let q = Poly::var(ctx.symbol("q"));
    let mut a = x.clone();
    for _ in 0..levels {
        let s = ctx.func(Func::Sin, vec![a.clone()]).unwrap();
        let square = ctx.powi(&a.add(&q), 2).unwrap();
        let t1 = ctx.mul(&square, &x);
        let t2 = ctx.mul(&s, &a);
        a = ctx.share(t1.add(&t2));
    }
    assert!(a.len() <= SHARE_TERMS, "{} terms", a.len());
    let built = ctx.len();
    let d = ctx.diff(&a, xv);
    let differentiated = ctx.len();
    let printed = ctx.print(&d, Style::Plain).len();
    (ctx, a, d, [built, differentiated, printed])
}

/// Issue 18 item 5: a chain of subexpressions, each level using the previous one three
/// times, grows linearly with its length through construction, differentiation and
/// printing (doubling the chain at most about doubles every size; expanded, each level
/// would multiply them), and keeps its value and derivative: both are checked against
/// the same recursion run in f64 with forward-mode derivatives.
#[test]
fn nested_shared_subexpressions_grow_linearly_and_keep_their_values() {
    use crate::numeric::math;
    const LEVELS: usize = 40;
    let (_, _, _, half) = shared_chain(LEVELS / 2);
    let (ctx, a, d, whole) = shared_chain(LEVELS);
    for k in 0..3 {
        assert!(
            whole[k] <= 3 * half[k],
            "size {k}: {} at {LEVELS} levels, {} at half",
            whole[k],
            half[k]
        );
    }
    assert!(whole[1] < 20 * LEVELS, "{} atoms", whole[1]);

    let (xv, qv) = (ctx.lookup("x").unwrap(), ctx.lookup("q").unwrap());
    let (px, pq) = (0.3, 0.2);
    let (mut v, mut dv) = (px, 1.0);
    for _ in 0..LEVELS {
        let (s, c) = (math::sin(v), math::cos(v));
        let w = v + pq;
        let next = w * w * px + s * v;
        dv = 2.0 * w * dv * px + w * w + c * dv * v + s * dv;
        v = next;
    }
    let at = |w: Var| {
        if w == xv {
            Some(px)
        } else if w == qv {
            Some(pq)
        } else {
            None
        }
    };
    let (got, dgot) = (ctx.eval_f64(&a, &at), ctx.eval_f64(&d, &at));
    assert!((got - v).abs() <= 1e-12 * v.abs().max(1.0), "{got} vs {v}");
    assert!(
        (dgot - dv).abs() <= 1e-9 * dv.abs().max(1.0),
        "{dgot} vs {dv}"
    );
}

/// A doubly exponential exact value is refused, not computed: ((q + 1)^2)^2... thirty
/// levels deep at q = 1 has 2^30 bits.
#[test]
fn exact_evaluation_gives_up_on_huge_values() {
    let mut ctx = Context::new();
    let qv = ctx.symbol("q");
    let mut a = Poly::var(qv);
    for _ in 0..30 {
        let sq = ctx.powi(&a.add(&Poly::one()), 2).unwrap();
        a = ctx.share(sq);
    }
    assert_eq!(ctx.eval_exact(&a, &|_| Some(Rational::ONE)), None);
    // A few levels are still exact: ((1 + 1)^2 + 1)^2 = 25.
    let two = ctx.powi(&Poly::var(qv).add(&Poly::one()), 2).unwrap();
    let b = ctx.powi(&two.add(&Poly::one()), 2).unwrap();
    assert_eq!(
        ctx.eval_exact(&b, &|_| Some(Rational::ONE)),
        Some(Rational::int(25))
    );
}

/// Random polynomials in three symbols, as (exponents, coefficient) lists.
fn random_poly(ctx: &mut Context, terms: &[(u32, u32, u32, i64)]) -> Poly {
    let v: Vec<Poly> = ["x", "y", "z"]
        .iter()
        .map(|n| Poly::var(ctx.symbol(n)))
        .collect();
    terms.iter().fold(Poly::zero(), |acc, &(i, j, k, c)| {
        acc.add(
            &v[0]
                .pow(i)
                .mul(&v[1].pow(j))
                .mul(&v[2].pow(k))
                .scale(&Rational::int(c)),
        )
    })
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(24))]

    /// Sharing is exact: a product whose operands [`Context::mul`] keeps opaque, and a
    /// shared power, have the values of the expanded product and power at every rational
    /// point; and substituting into a shared polynomial gives exactly (as a polynomial)
    /// what substituting into the expanded one gives, so results that end small are in
    /// the same canonical form as without sharing.
    #[test]
    fn shared_products_and_powers_are_exact(
        ta in proptest::collection::vec((0u32..9, 0u32..9, 0u32..3, -9i64..10), 70..90),
        tb in proptest::collection::vec((0u32..9, 0u32..9, 0u32..3, -9i64..10), 70..90),
        pt in proptest::collection::vec((-5i64..6, 1i64..4), 3),
    ) {
        let mut ctx = Context::new();
        let a = random_poly(&mut ctx, &ta);
        let b = random_poly(&mut ctx, &tb);
        proptest::prop_assume!(a.len() * b.len() > SHARE_PRODUCT);
        let shared = ctx.mul(&a, &b);
        proptest::prop_assert!(shared.len() < a.len() * b.len());
        let power = ctx.powi(&a, 3).unwrap();
        let vars: Vec<Var> = ["x", "y", "z"].iter().map(|n| ctx.lookup(n).unwrap()).collect();
        let value = |w: Var| vars.iter().position(|&v| v == w).map(|k| Rational::new(pt[k].0, pt[k].1));
        proptest::prop_assert_eq!(ctx.eval_exact(&shared, &value), ctx.eval_exact(&a.mul(&b), &value));
        proptest::prop_assert_eq!(ctx.eval_exact(&power, &value), ctx.eval_exact(&a.pow(3), &value));
        // x = 0 and y = 0 leave a polynomial in z of degree < 3 times ...: small.
        let map: BTreeMap<Var, Poly> = [(vars[0], Poly::zero()), (vars[1], Poly::zero())].into();
        let by_share = ctx.subs(&shared, &map).unwrap();
        let expanded = ctx.subs(&a.mul(&b), &map).unwrap();
        proptest::prop_assert_eq!(by_share, expanded);
    }
}

/// Messages and the report show a long form's beginning and its length; `print` keeps it
/// whole (the JSON's form), and a short form is the same either way.
#[test]
fn brief_forms_keep_the_beginning_and_say_the_length() {
    let (ctx, x, y) = setup();
    let short = x.add(&y);
    assert_eq!(
        ctx.print_brief(&short, Style::Plain),
        ctx.print(&short, Style::Plain)
    );
    let long = (0..400).fold(Poly::zero(), |acc, k| acc.add(&x.pow(k).mul(&y)));
    let whole = ctx.print(&long, Style::Plain);
    assert!(whole.len() > PRINT_BRIEF, "{}", whole.len());
    let brief = ctx.print_brief(&long, Style::Plain);
    let head = &whole[..PRINT_BRIEF / 2];
    assert_eq!(
        brief,
        format!("{head} ... ({} characters in all)", whole.len())
    );
}
