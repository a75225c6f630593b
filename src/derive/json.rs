//! Output of the derivation: consumes a [`Derivation`], produces the JSON fields of
//! `robc compile --emit json` ("model", "n", "r", "states", "uncertain", "open_loop",
//! "a_star_star") and the human-readable report section (method.md sections 3 and 7).

use super::Derivation;
use crate::cas::Style;

/// The derivation's JSON fields, as [`view`] has them.
pub fn to_json(d: &Derivation) -> serde_json::Value {
    crate::view::to_value(&view(d))
}

/// The derivation as the view of its JSON fields ([`to_json`]).
pub fn view(d: &Derivation) -> crate::view::Derivation {
    use crate::view::{Forms, LinearModel, Uncertain};
    let nominal = d.nominal();
    let nn = d.big_n() + 1;
    let ass = d.a_star_star_at(&nominal);
    let sym = |p: &crate::cas::Poly| d.ctx.print(p, Style::Plain);
    let all = |ps: &[crate::cas::Poly]| -> Vec<String> { ps.iter().map(sym).collect() };
    let rows = |m: &crate::cas::Matrix<crate::cas::Poly>| -> Vec<Vec<String>> {
        (0..m.rows).map(|i| all(m.row(i))).collect()
    };
    crate::view::Derivation {
        model: d.model.clone(),
        n: d.n,
        r: d.r,
        states: d.states.clone(),
        uncertain: d
            .uncertain
            .iter()
            .map(|p| Uncertain {
                name: p.name.clone(),
                min: p.min.to_f64(),
                max: p.max.to_f64(),
                nominal: p.nominal.to_f64(),
            })
            .collect(),
        open_loop: Forms {
            symbolic: all(&d.symbolic.open_loop),
            numeric: all(&d.numeric.open_loop),
            nominal: d.open_loop_eval.eval_f64(&nominal),
        },
        a_star_star: Forms {
            symbolic: rows(&d.symbolic.a_star_star),
            numeric: rows(&d.numeric.a_star_star),
            nominal: ass.chunks(nn).map(<[f64]>::to_vec).collect(),
        },
        linear_model: LinearModel {
            a: rows(&d.numeric.a()),
            b: all(d.numeric.b()),
            c: all(d.numeric.c()),
        },
    }
}

/// The human-readable derivation section of the report.
pub fn report(d: &Derivation) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let nn = d.big_n();
    let _ = writeln!(
        s,
        "Derivation of A** for model `{}` (n = {}, r = {}, N = {})",
        d.model, d.n, d.r, nn
    );
    let _ = writeln!(s, "  states: {}", d.states.join(", "));
    for (p, used) in d.uncertain.iter().zip(&d.used) {
        let _ = writeln!(
            s,
            "  uncertain {} in [{}, {}], nominal {}{}",
            p.name,
            p.min.to_f64(),
            p.max.to_f64(),
            p.nominal.to_f64(),
            if *used {
                ""
            } else {
                " (does not enter A**: the search, sweep and proofs hold it at its nominal value)"
            }
        );
    }
    let _ = writeln!(
        s,
        "\nLinearised plant (constants substituted; decimals rounded to 6 digits):"
    );
    for i in 0..d.n {
        let row: Vec<String> = d
            .numeric
            .a_row(i)
            .iter()
            .map(|p| d.ctx.print_brief(p, Style::Decimal))
            .collect();
        let _ = writeln!(s, "  A[{}] = [{}]", i + 1, row.join(", "));
    }
    let b: Vec<String> = d
        .numeric
        .b()
        .iter()
        .map(|p| d.ctx.print_brief(p, Style::Decimal))
        .collect();
    let c: Vec<String> = d
        .numeric
        .c()
        .iter()
        .map(|p| d.ctx.print_brief(p, Style::Decimal))
        .collect();
    let _ = writeln!(s, "  b = [{}]\n  c = [{}]", b.join(", "), c.join(", "));
    let _ = writeln!(s, "\nOpen loop det(sI - A), s^{} first:", d.n);
    for (k, p) in d.symbolic.open_loop.iter().enumerate() {
        let _ = writeln!(
            s,
            "  s^{}: {}    = {}",
            d.n - k,
            d.ctx.print_brief(p, Style::Plain),
            d.ctx.print_brief(&d.numeric.open_loop[k], Style::Decimal)
        );
    }
    let _ = writeln!(s, "\nA** (rows s^{nn} .. s^0; columns 1, f_1 .. f_{nn}):");
    let nominal = d.nominal();
    let vals = d.a_star_star_at(&nominal);
    for i in 0..=nn {
        let _ = writeln!(s, "  row s^{}:", nn - i);
        for j in 0..=nn {
            let p = d.numeric.a_star_star.get(i, j);
            if p.is_zero() {
                continue;
            }
            let _ = writeln!(
                s,
                "    [{i},{j}] {}\n          = {}  (nominal {:.6})",
                d.ctx
                    .print_brief(d.symbolic.a_star_star.get(i, j), Style::Plain),
                d.ctx.print_brief(p, Style::Decimal),
                vals[i * (nn + 1) + j]
            );
        }
    }
    s
}
