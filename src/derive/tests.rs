#![allow(clippy::needless_range_loop)]

use super::*;
use crate::cas::matrix::charpoly;

fn read(path: &str) -> String {
    std::fs::read_to_string(format!("{}/{path}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

fn load(path: &str) -> ir::Spec {
    crate::check(&read(path)).unwrap_or_else(|d| panic!("{d:?}"))
}

fn derive_src(src: &str) -> Result<Derivation, Diagnostics> {
    derive(&crate::check(src).unwrap_or_else(|d| panic!("{d:?}")))
}

/// A tiny parser for transcribed formulas: numbers, names, + - * / ^ and parentheses.
/// Names become symbols of `ctx` (so they are the derivation's constants).
struct Formula<'a> {
    toks: Vec<String>,
    pos: usize,
    ctx: &'a mut Context,
}

impl Formula<'_> {
    fn parse(ctx: &mut Context, s: &str) -> Poly {
        let mut toks = Vec::new();
        let cs: Vec<char> = s.chars().collect();
        let mut i = 0;
        while i < cs.len() {
            let c = cs[i];
            if c.is_whitespace() {
                i += 1;
            } else if c.is_ascii_alphanumeric() || c == '_' || c == '.' {
                let st = i;
                while i < cs.len()
                    && (cs[i].is_ascii_alphanumeric() || cs[i] == '_' || cs[i] == '.')
                {
                    i += 1;
                }
                toks.push(cs[st..i].iter().collect());
            } else {
                toks.push(c.to_string());
                i += 1;
            }
        }
        let mut f = Formula { toks, pos: 0, ctx };
        let p = f.sum();
        assert_eq!(f.pos, f.toks.len(), "trailing tokens in {s}");
        p
    }
    fn peek(&self) -> Option<&str> {
        self.toks.get(self.pos).map(|s| s.as_str())
    }
    fn sum(&mut self) -> Poly {
        let mut p = self.product();
        while let Some(op) = self.peek().map(str::to_string) {
            if op == "+" || op == "-" {
                self.pos += 1;
                let q = self.product();
                p = if op == "+" { p.add(&q) } else { p.sub(&q) };
            } else {
                break;
            }
        }
        p
    }
    fn product(&mut self) -> Poly {
        let mut p = self.power();
        while let Some(op) = self.peek().map(str::to_string) {
            if op == "*" || op == "/" {
                self.pos += 1;
                let q = self.power();
                p = if op == "*" {
                    p.mul(&q)
                } else {
                    self.ctx.div(&p, &q).unwrap()
                };
            } else {
                break;
            }
        }
        p
    }
    fn power(&mut self) -> Poly {
        if self.peek() == Some("-") {
            self.pos += 1;
            return self.power().neg();
        }
        let base = self.atom();
        if self.peek() == Some("^") {
            self.pos += 1;
            let e: u32 = self.toks[self.pos].parse().unwrap();
            self.pos += 1;
            return base.pow(e);
        }
        base
    }
    fn atom(&mut self) -> Poly {
        let t = self.toks[self.pos].clone();
        self.pos += 1;
        if t == "(" {
            let p = self.sum();
            assert_eq!(self.peek(), Some(")"));
            self.pos += 1;
            return p;
        }
        if let Some(r) = Rational::parse(&t) {
            return Poly::constant(r);
        }
        Poly::var(self.ctx.symbol(&t))
    }
}

/// The paper's names (c = cbar, p = rho, C_{L delta e} = CLde, ...) map to the spec's.
fn paper(ctx: &mut Context, s: &str) -> Poly {
    Formula::parse(ctx, s)
}

fn assert_identical(ctx: &mut Context, got: &Poly, want: &Poly, what: &str) {
    let d = got.sub(want);
    assert!(
        d.is_zero(),
        "{what}: difference {}",
        ctx.print(&d, Style::Plain)
    );
}

#[test]
fn linearised_f16_is_the_papers_model_19() {
    let mut d = derive(&load("examples/f16.rt")).unwrap();
    let a19 = [
        [
            "-0.5*CLa*rho*S*U/m",
            "1 - 0.5*cbar*CLq*rho*S/m",
            "-0.5*CLde*rho*S*U/m",
        ],
        [
            "0.5*cbar*Cma*rho*S*U^2/Iyy",
            "0.25*cbar^2*Cmq*rho*S*U/Iyy",
            "0.5*cbar*Cmde*rho*S*U^2/Iyy",
        ],
        ["0", "0", "-20"],
    ];
    for (i, row) in a19.iter().enumerate() {
        for (j, f) in row.iter().enumerate() {
            let want = paper(&mut d.ctx, f);
            let got = d.symbolic.a_row(i)[j].clone();
            assert_identical(&mut d.ctx, &got, &want, &format!("A[{i},{j}]"));
        }
    }
    assert_eq!(d.symbolic.b(), [Poly::zero(), Poly::zero(), Poly::int(20)]);
    assert_eq!(d.symbolic.c(), [Poly::one(), Poly::zero(), Poly::zero()]);
    // The linear spec of the same plant derives the identical A** (printing is canonical
    // across contexts).
    let lin = derive(&load("examples/f16_linear.rt")).unwrap();
    for (x, y) in d
        .symbolic
        .a_star_star
        .data
        .iter()
        .zip(&lin.symbolic.a_star_star.data)
    {
        assert_eq!(d.ctx.print(x, Style::Plain), lin.ctx.print(y, Style::Plain));
    }
}

#[test]
fn papers_gammas_23_open_loop_24_and_omega_25() {
    let mut d = derive(&load("examples/f16.rt")).unwrap();
    let f: Vec<Poly> = (1..=4)
        .map(|i| Poly::var(d.ctx.symbol(&format!("f{i}"))))
        .collect();
    // (23): p_cl = A** [1, f1..f4]^T.
    let gamma = [
        "(20*Iyy*m - 20*f4*Iyy*m + 0.5*CLa*Iyy*rho*S*U - 0.25*cbar^2*Cmq*m*rho*S*U)/(m*Iyy)",
        "rho*S*U/(m*Iyy)*((10*CLde*f2*Iyy + CLa*(10*(1-f4)*Iyy - 0.125*cbar^2*Cmq*rho*S*U))
           + cbar*(5*(-0.1*Cma - 2*Cmde*f3)*m*U + cbar*(5*Cmq*(-1+f4)*m + 0.25*CLq*Cma*rho*S*U)))",
        "rho*S*U/(m*Iyy)*(CLde*(10*f1*Iyy + cbar*rho*S*U*(-2.5*cbar*Cmq*f2 + 5*Cma*f3*U))
           + cbar*U*((2.5*cbar*CLa*Cmq*(-1+f4)*rho*S + Cma*(10*(-1+f4)*m + 5*cbar*CLq*(1-f4)*rho*S))
                    + 5*Cmde*(-2*f2*m + cbar*CLq*f2*rho*S - CLa*f3*rho*S*U)))",
        "5*cbar*f1*rho*S*(-2*Cmde*m + cbar*CLq*Cmde*rho*S - 0.5*cbar*CLde*Cmq*rho*S)*U^2/(m*Iyy)",
    ];
    let ass = d.symbolic.a_star_star.clone();
    assert_eq!(*ass.get(0, 0), Poly::one());
    for (k, g) in gamma.iter().enumerate() {
        let row = k + 1;
        let mut got = ass.get(row, 0).clone();
        for (j, fj) in f.iter().enumerate() {
            got = got.add(&ass.get(row, j + 1).mul(fj));
        }
        let want = paper(&mut d.ctx, g);
        assert_identical(&mut d.ctx, &got, &want, &format!("gamma_{k}"));
    }
    // (24): column 0 is [1, a0, a1, a2, 0].
    let a_tilde = [
        "1",
        "20 + (-0.25*cbar^2*Cmq/Iyy + 0.5*CLa/m)*rho*S*U",
        "rho*S*U/(m*Iyy)*(cbar*(-5*cbar*Cmq*m - 0.5*Cma*m*U + 0.25*cbar*CLq*Cma*rho*S*U) + CLa*(10*Iyy - 0.125*cbar^2*Cmq*rho*S*U))",
        "cbar*rho*S/(m*Iyy)*(-10*Cma*m + 5*cbar*CLq*Cma*rho*S - 2.5*cbar*CLa*Cmq*rho*S)*U^2",
        "0",
    ];
    for (i, a) in a_tilde.iter().enumerate() {
        let want = paper(&mut d.ctx, a);
        assert_identical(
            &mut d.ctx,
            &ass.get(i, 0).clone(),
            &want,
            &format!("a~ entry {i}"),
        );
    }
    // (25): [-Omega~]^T is columns 1..4 of A**.
    let w12 = "10*CLde*rho*S*U/m";
    let w13 = "-10*cbar*Cmde*rho*S*U^2/Iyy";
    let w14 = "5*(cbar^2*Cmq*m - 2*CLa*Iyy)*rho*S*U/(m*Iyy)";
    let w21 = "10*CLde*rho*S*U/m";
    let w22 =
        "cbar*rho*S*(-10*Cmde*m + 5*cbar*CLq*Cmde*rho*S - 2.5*cbar*CLde*Cmq*rho*S)*U^2/(m*Iyy)";
    let w23 = "5*cbar*(CLde*Cma - CLa*Cmde)*rho^2*S^2*U^3/(m*Iyy)";
    let w24 = "cbar*rho*S*(10*Cma*m - 5*cbar*CLq*Cma*rho*S + 2.5*cbar*CLa*Cmq*rho*S)*U^2/(m*Iyy)";
    let w31 =
        "cbar*rho*S*(-10*Cmde*m + 5*cbar*CLq*Cmde*rho*S - 2.5*cbar*CLde*Cmq*rho*S)*U^2/(m*Iyy)";
    let omega = [
        ["0", "0", "0", "0"],
        ["0", "0", "0", "-20"],
        ["0", w12, w13, w14],
        [w21, w22, w23, w24],
        [w31, "0", "0", "0"],
    ];
    for (i, row) in omega.iter().enumerate() {
        for (j, w) in row.iter().enumerate() {
            let want = paper(&mut d.ctx, w);
            assert_identical(
                &mut d.ctx,
                &ass.get(i, j + 1).clone(),
                &want,
                &format!("-Omega~^T[{i},{j}]"),
            );
        }
    }
}

#[test]
fn numeric_a_star_star_is_method_section_7() {
    let d = derive(&load("examples/f16.rt")).unwrap();
    // (constant part, C_La coefficient), as printed in method.md section 7.
    let want: [[(f64, f64); 5]; 5] = [
        [(1.0, 0.0), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0)],
        [
            (20.5031, 0.27197),
            (0.0, 0.0),
            (0.0, 0.0),
            (0.0, 0.0),
            (-20.0, 0.0),
        ],
        [
            (6.11355, 5.57624),
            (0.0, 0.0),
            (2.99167, 0.0),
            (482.804, 0.0),
            (-10.0622, -5.43941),
        ],
        [
            (-78.9731, 2.73662),
            (2.99167, 0.0),
            (479.272, 0.0),
            (11.9376, 131.308),
            (78.9731, -2.73662),
        ],
        [
            (0.0, 0.0),
            (479.272, 0.0),
            (0.0, 0.0),
            (0.0, 0.0),
            (0.0, 0.0),
        ],
    ];
    let cla = d.params[0];
    for i in 0..5 {
        for j in 0..5 {
            let p = d.numeric.a_star_star.get(i, j);
            let c = p.coeffs_in(cla).unwrap();
            assert!(c.len() <= 2, "A**[{i},{j}] is affine in C_La");
            let c0 = c
                .first()
                .and_then(|p| p.as_constant())
                .unwrap_or(Rational::ZERO)
                .to_f64();
            let c1 = c
                .get(1)
                .and_then(|p| p.as_constant())
                .unwrap_or(Rational::ZERO)
                .to_f64();
            let (w0, w1) = want[i][j];
            let close = |a: f64, b: f64| (a - b).abs() <= 6e-6 * b.abs().max(1e-300) || a == b;
            assert!(
                close(c0, w0) && close(c1, w1),
                "A**[{i},{j}] = {c0} + {c1} C_La, want {w0} + {w1} C_La"
            );
        }
    }
    // The compiled evaluators agree with the exact entries.
    let q = [2.25];
    let vals = d.a_star_star_at(&q);
    let iv = d.a_star_star_over(&[Interval::new(2.0, 2.5)]).unwrap();
    for (k, p) in d.numeric.a_star_star.data.iter().enumerate() {
        let exact = d.ctx.eval_f64(p, &|v| (v == cla).then_some(2.25));
        assert!((vals[k] - exact).abs() <= 1e-12 * exact.abs().max(1.0));
        assert!(iv[k].contains(exact));
    }
    // Basis expansion: every entry is rebuilt exactly from (coefficient, basis function).
    for i in 0..5 {
        for j in 0..5 {
            let e = &d.a_star_star_basis[i][j];
            let rebuilt = Poly::from_terms(
                e.iter()
                    .map(|(k, c)| (d.basis[*k].clone(), c.clone()))
                    .collect(),
            );
            assert_eq!(&rebuilt, d.numeric.a_star_star.get(i, j));
        }
    }
    assert_eq!(d.basis.len(), 2, "basis of the F-16 A** is {{1, C_La}}");
}

/// Builds a spec for the tests below from a linear model with the given entries.
fn linear_spec(param: &str, a: &str, b: &str, c: &str, order: u32) -> String {
    format!(
        "model t {{\n  const k = 2\n  uncertain {param}\n  state x1  state x2\n  input u\n  output x1\n  \
         A = {a}\n  b = {b}\n  c = {c}\n}}\ndesign {{\n  track x1 order {order}\n}}\n"
    )
}

#[test]
fn closed_loop_coefficients_match_numeric_charpoly_for_any_r() {
    for r in 1..=3u32 {
        let src = linear_spec(
            "p in [0.5, 2]",
            "[[-p, 1/(1 + p^2)], [sin(p)*k, -3 + sqrt(p)]]",
            "[1, p]",
            "[1, exp(-p)]",
            r,
        );
        let d = derive_src(&src).unwrap();
        let nn = 2 + r as usize;
        assert_eq!(d.big_n(), nn);
        // det(sI - A~) taken as s^r det(sI - A) and adj b~ from it equal the direct
        // Berkowitz and Krylov on A~, exactly, in both forms.
        for forms in [&d.numeric, &d.symbolic] {
            let (cp, adj) = crate::cas::charpoly_and_adj_b(&forms.a_tilde, &forms.b_tilde);
            assert_eq!(forms.det_tilde(), cp, "r={r} det(sI - A~)");
            assert_eq!(forms.adj_b_tilde(), adj, "r={r} adj(sI - A~) b~");
        }
        // Structural facts of method.md section 3.
        for k in 0..r as usize {
            assert!(
                d.numeric.a_star_star.get(nn - k, 0).is_zero(),
                "last r rows of column 0 vanish"
            );
        }
        for q in [0.5, 0.9, 1.7, 2.0] {
            let (at, bt) = d.a_tilde_at(&[q]);
            let ass = d.a_star_star_at(&[q]);
            let f: Vec<f64> = (0..nn).map(|i| 0.3 * i as f64 - 0.7 + q).collect();
            // A~ + b~ f
            let mut m = Matrix::<f64>::zeros(nn, nn);
            for i in 0..nn {
                for j in 0..nn {
                    m.set(i, j, at[i * nn + j] + bt[i] * f[j]);
                }
            }
            let cp = charpoly(&m);
            for (i, cpi) in cp.iter().enumerate() {
                let mut v = ass[i * (nn + 1)];
                for j in 0..nn {
                    v += ass[i * (nn + 1) + j + 1] * f[j];
                }
                assert!(
                    (v - cpi).abs() <= 1e-9 * cpi.abs().max(1.0),
                    "r={r} q={q} row {i}: {v} vs {cpi}"
                );
            }
        }
    }
}

#[test]
fn continuity_errors_are_located() {
    let src = linear_spec(
        "p in [1, 3]",
        "[[1/(p - 2), 0], [0, -1]]",
        "[0, 1]",
        "[1, 0]",
        1,
    );
    let e = derive_src(&src).unwrap_err();
    assert_eq!(e[0].code, "E0301");
    let at = e[0].primary_span().unwrap();
    // (The front end's span of a binary expression ends with its right operand, inside
    // the closing parenthesis.)
    assert!(
        src[at.range()].starts_with("1/(p - 2"),
        "{}",
        &src[at.range()]
    );

    let src = linear_spec(
        "p in [1, 3]",
        "[[sqrt(p - 2), 0], [0, -1]]",
        "[0, 1]",
        "[1, 0]",
        1,
    );
    let e = derive_src(&src).unwrap_err();
    assert_eq!(e[0].code, "E0302");
    assert!(src[e[0].primary_span().unwrap().range()].starts_with("sqrt(p - 2"));

    let src = linear_spec(
        "p in [1, 2]",
        "[[tan(p), 0], [0, -1]]",
        "[0, 1]",
        "[1, 0]",
        1,
    );
    assert_eq!(derive_src(&src).unwrap_err()[0].code, "E0302");

    // (p - 1)^2 > 0 on [2, 3]: naive interval evaluation of p^2 - 2p + 1 contains 0, but
    // subdivision proves the denominator never vanishes.
    let src = linear_spec(
        "p in [2, 3]",
        "[[1/(p^2 - 2*p + 1), 0], [0, -1]]",
        "[0, 1]",
        "[1, 0]",
        1,
    );
    assert!(derive_src(&src).is_ok());
    // A denominator that vanishes only at an end point is still an error.
    let src = linear_spec(
        "p in [1, 3]",
        "[[1/(p^2 - 2*p + 1), 0], [0, -1]]",
        "[0, 1]",
        "[1, 0]",
        1,
    );
    assert_eq!(derive_src(&src).unwrap_err()[0].code, "E0301");
}

#[test]
fn linear_and_nonlinear_forms_are_checked_for_agreement() {
    let f16 = read("examples/f16.rt");
    let lin = read("examples/f16_linear.rt");
    let start = lin.find("    A = [[").unwrap();
    let end = lin.find("    c = [1, 0, 0]").unwrap() + "    c = [1, 0, 0]\n".len();
    let block = &lin[start..end];
    let both = f16.replace(
        "    operating point",
        &format!("{block}\n    operating point"),
    );
    assert!(derive_src(&both).is_ok(), "the two F-16 forms agree");
    let wrong = both.replace("[0, 0, -20]]", "[0, 0, -21]]");
    let e = derive_src(&wrong).unwrap_err();
    assert_eq!(e.len(), 1);
    assert_eq!(e[0].code, "E0303");
    assert!(e[0].message.contains("A[3, 3]"), "{}", e[0].message);
    assert_eq!(&wrong[e[0].primary_span().unwrap().range()], "-21");
}

/// Issue 18 item 8: a continuity failure says what is known: a denominator proved zero at a
/// point, a value outside f64 (exp(q) down to q = -800), or only that interval bounds did
/// not decide ((sin(q) - q)^2 + 1e-30, which never vanishes).
#[test]
fn continuity_diagnoses_say_what_is_known() {
    let one = |a: &str, q: &str| {
        let src = linear_spec(q, &format!("[[{a}, 1], [0, -1]]"), "[0, 1]", "[1, 0]", 1);
        derive_src(&src).unwrap_err().remove(0)
    };
    let e = one("1 / (p - 1)", "p in [0, 2]");
    assert_eq!(e.code, "E0301");
    assert!(
        e.message.contains("a denominator vanishes at p = 1"),
        "{}",
        e.message
    );
    // (sin(p) - p)^2 + 1e-30 never vanishes, but no interval bound shows it near p = 0
    // (sin is a symbol of its own, so the centred form of polynomials does not apply).
    let e = one("1 / ((sin(p) - p)^2 + 1e-30)", "p in [-1, 1]");
    assert_eq!(e.code, "E0301");
    assert!(e.message.starts_with("robc cannot show"), "{}", e.message);
    assert!(!e.message.contains("can vanish") && !e.message.contains("vanishes"));
    // (p - 1)^2 + 1e-12, a polynomial, is enclosed away from 0 by its centred form.
    let src = linear_spec(
        "p in [0, 2]",
        "[[1 / ((p - 1)^2 + 1e-12), 1], [0, -1]]",
        "[0, 1]",
        "[1, 0]",
        1,
    );
    assert!(derive_src(&src).is_ok());
    let e = one("1 / exp(p)", "p in [-800, 800]");
    assert_eq!(e.code, "E0306", "{e:?}");
    assert!(
        e.labels[0].message.contains("overflows, or underflows"),
        "{e:?}"
    );
}

/// Issue 14 item 1: an entry that is defined on Q but overflows f64 somewhere in it (-p^64
/// up to p = 1e5, -exp(p) up to p = 800) is E0306 naming the entry and a point, before any
/// numeric kernel meets an infinite value; so is an A** entry that overflows although every
/// entry of A, b, c is finite (products of p^40 up to p = 1e5). Entries that stay finite,
/// however large, pass.
#[test]
fn entries_that_overflow_on_q_are_refused_with_the_entry_and_a_point() {
    let one = |a: &str, q: &str| {
        let src = linear_spec(q, &format!("[[-1, 1], [{a}, -1]]"), "[0, 1]", "[1, 0]", 1);
        derive_src(&src).map(|_| ()).map_err(|mut e| e.remove(0))
    };
    for (a, q, at) in [
        ("-p^64", "p in [1, 1e5]", "p = 100000"),
        ("-exp(p)", "p in [700, 800]", "p = 800"),
        ("p^3 * exp(p)", "p in [-1, 800]", "p = 800"),
    ] {
        let e = one(a, q).unwrap_err();
        assert_eq!(e.code, "E0306", "{a}: {e:?}");
        assert!(e.message.contains("A[2, 1]"), "{a}: {}", e.message);
        assert!(e.labels[0].message.contains(at), "{a}: {e:?}");
    }
    assert!(one("-exp(p)", "p in [700, 709]").is_ok());
    assert!(one("-p^61", "p in [1, 1e5]").is_ok());
    let src = linear_spec(
        "p in [1, 1e5]",
        "[[-p^40, p^40], [0, -p^40]]",
        "[0, 1]",
        "[1, 0]",
        1,
    );
    let e = derive_src(&src).map(|_| ()).unwrap_err().remove(0);
    assert_eq!(e.code, "E0306", "{e:?}");
    assert!(e.message.starts_with("A**["), "{}", e.message);
}

/// A model with both forms: `der x1 = {f1}`, `der x2 = -x2 + u` and `A = {a}`.
fn both_forms(f1: &str, a: &str) -> String {
    format!(
        "model t {{\n  uncertain q in [1, 2] nominal 1\n  state x1  state x2\n  input u\n  \
         output x1\n  der x1 = {f1}\n  der x2 = -x2 + u\n  \
         operating point {{ x1 = 0, x2 = 0, u = 0 }}\n  A = {a}\n  b = [0, 1]\n  c = [1, 0]\n}}\n\
         design {{\n  track x1 order 1\n}}\n"
    )
}

/// Issue 18 item 3: forms that agree at the corners and the nominal point of Q but differ
/// inside are rejected, with the difference and a point where it is non-zero; forms equal
/// as functions but not as expressions are accepted.
#[test]
fn forms_that_differ_inside_q_are_rejected() {
    let src = both_forms("q * x1 + x2", "[[q + 40*(q - 1)*(q - 2), 1], [0, -1]]");
    let e = derive_src(&src).unwrap_err();
    assert_eq!(e.len(), 1, "{e:?}");
    assert_eq!(e[0].code, "E0303");
    assert!(e[0].message.contains("disagrees") && e[0].message.contains("A[1, 1]"));
    let notes = e[0].notes.join("\n");
    assert!(notes.contains("difference (linearised - given)"), "{notes}");
    // The point named is strictly inside Q, where 40 (q - 1)(q - 2) is not zero.
    let label = &e[0].labels[0].message;
    let q: f64 = label.rsplit("q = ").next().unwrap().parse().unwrap();
    assert!(q > 1.0 && q < 2.0, "{label}");
    // The same with a transcendental difference: non-zero at an interior point.
    let src = both_forms(
        "sin(q)^2 * x1 + x2",
        "[[1 - cos(q)^2 + sin(q - 1) * sin(q - 2) / 1000, 1], [0, -1]]",
    );
    let e = derive_src(&src).unwrap_err();
    assert!(e[0].message.contains("disagrees"), "{e:?}");
    // sin^2 + cos^2 = 1 is not an identity of the algebra, but interval bounds show the
    // difference is rounding on all of Q.
    let src = both_forms("sin(q)^2 * x1 + x2", "[[1 - cos(q)^2, 1], [0, -1]]");
    assert!(derive_src(&src).is_ok(), "{:?}", derive_src(&src).err());
}

/// Issue 18 item 11: an operating point that is not an equilibrium is derived, with W0001
/// naming the `der` equation and its value there; equilibria give no warning.
#[test]
fn an_operating_point_off_equilibrium_is_warned_about() {
    let spec = |f1: &str| {
        format!(
            "model t {{\n  uncertain q in [1, 2] nominal 1\n  state x1  state x2\n  input u\n  \
             output x1\n  der x1 = {f1}\n  der x2 = -x2 + u\n  \
             operating point {{ x1 = 1, x2 = 0, u = 0 }}\n}}\ndesign {{\n  track x1 order 1\n}}\n"
        )
    };
    let d = derive_src(&spec("q * x1 - q + x2 + (q - 1) * (q - 2)")).unwrap();
    assert_eq!(d.warnings.len(), 1, "{:?}", d.warnings);
    let w = &d.warnings[0];
    assert_eq!(w.code, "W0001");
    assert!(!w.is_error());
    assert!(w.message.contains("der x1"), "{}", w.message);
    // Zero at both ends of Q: the point named is inside.
    assert!(!w.labels[0].message.contains("q = 1,") && !w.labels[0].message.ends_with("q = 2"));
    for f1 in [
        "q * x1 - q + x2",
        "sin(x1 - 1) * q + x2",
        "(sin(q)^2 + cos(q)^2 - 1) + x2",
    ] {
        let d = derive_src(&spec(f1)).unwrap();
        assert!(d.warnings.is_empty(), "{f1}: {:?}", d.warnings);
    }
    assert!(
        derive_src(&read("examples/f16.rt"))
            .unwrap()
            .warnings
            .is_empty()
    );
}

#[test]
fn derivation_snapshots_of_every_example() {
    let dir = format!("{}/examples", env!("CARGO_MANIFEST_DIR"));
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "rt"))
        .collect();
    files.sort();
    assert!(!files.is_empty());
    for path in files {
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        let spec = crate::check(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let d = derive(&spec).unwrap();
        insta::assert_json_snapshot!(format!("derive_{name}"), to_json(&d));
        insta::assert_snapshot!(format!("report_{name}"), report(&d));
    }
}

#[test]
fn several_parameters_degrees_and_order_two() {
    let src = "model pend {\n  const g = 9.81\n  uncertain L in [0.5, 1.5]\n  uncertain d in [0.1, 0.3] nominal 0.2\n  \
               state th  state w\n  input u\n  output th\n  der th = w\n  der w = -g/L*sin(th) - d*w + u/L\n  \
               operating point { th = 10 deg, w = 0, u = g*sin(10 deg) }\n}\ndesign {\n  track th order 2\n}\n";
    let d = derive_src(src).unwrap();
    assert_eq!((d.n, d.r, d.params.len()), (2, 2, 2));
    // A = [[0, 1], [-g cos(th0)/L, -d]], b = [0, 1/L] at th0 = 10 deg.
    let (at, bt) = d.a_tilde_at(&[1.25, 0.15]);
    let nn = 4;
    let want_a10 = -9.81 * (10f64.to_radians()).cos() / 1.25;
    assert!(
        (at[3 * nn + 2] - want_a10).abs() < 1e-12,
        "{}",
        at[3 * nn + 2]
    );
    assert_eq!(at[3 * nn + 3], -0.15);
    assert_eq!(at[2 * nn + 3], 1.0);
    assert!((bt[3] - 0.8).abs() < 1e-15);
    // Row chain of A~ for r = 2: e' = e', e'' = c z.
    assert_eq!(at[1], 1.0);
    assert_eq!(at[nn + 2], 1.0);
    // The basis contains the parameters' monomials and the constant atom cos(pi/18).
    let printed: Vec<String> = d
        .basis
        .iter()
        .map(|m| {
            d.ctx
                .print(&Poly::term(m.clone(), Rational::ONE), Style::Plain)
        })
        .collect();
    assert!(
        printed.iter().any(|s| s.contains("cos(pi/18)")),
        "{printed:?}"
    );
    assert!(printed.iter().any(|s| s.contains('d')), "{printed:?}");
    // Every A** entry is enclosed over Q and contains its value at the nominal point.
    let q = d.q_box();
    let iv = d.a_star_star_over(&q.0).unwrap();
    let v = d.a_star_star_at(&d.nominal());
    for (i, x) in iv.iter().zip(&v) {
        assert!(i.contains(*x), "{i} does not contain {x}");
    }
}
