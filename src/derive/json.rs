//! Output of the derivation: consumes a [`Derivation`], produces the JSON fields of
//! `robc compile --emit json` ("model", "n", "r", "states", "uncertain", "open_loop",
//! "a_star_star") and the human-readable report section (method.md sections 3 and 7).

use super::Derivation;
use crate::cas::Style;
use serde_json::{Value, json};

/// Round-trips an f64 into JSON (non-finite values become null).
fn num(x: f64) -> Value {
    serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
}

/// The derivation's JSON fields. "symbolic" strings keep the constants as named symbols;
/// "numeric" strings have them substituted; "nominal" numbers are at the nominal q.
pub fn to_json(d: &Derivation) -> Value {
    let nominal = d.nominal();
    let nn = d.big_n() + 1;
    let ass = d.a_star_star_at(&nominal);
    let ol = d.open_loop_eval.eval_f64(&nominal);
    let sym = |p: &crate::cas::Poly| d.ctx.print(p, Style::Plain);
    let rows = |m: &crate::cas::Matrix<crate::cas::Poly>| -> Vec<Vec<String>> {
        (0..m.rows)
            .map(|i| m.row(i).iter().map(sym).collect())
            .collect()
    };
    json!({
        "model": d.model,
        "n": d.n,
        "r": d.r,
        "states": d.states,
        "uncertain": d.uncertain.iter().map(|p| json!({
            "name": p.name,
            "min": num(p.min.to_f64()),
            "max": num(p.max.to_f64()),
            "nominal": num(p.nominal.to_f64()),
        })).collect::<Vec<_>>(),
        "open_loop": {
            "symbolic": d.symbolic.open_loop.iter().map(sym).collect::<Vec<_>>(),
            "numeric": d.numeric.open_loop.iter().map(sym).collect::<Vec<_>>(),
            "nominal": ol.iter().map(|&x| num(x)).collect::<Vec<_>>(),
        },
        "a_star_star": {
            "symbolic": rows(&d.symbolic.a_star_star),
            "numeric": rows(&d.numeric.a_star_star),
            "nominal": (0..nn).map(|i| (0..nn).map(|j| num(ass[i * nn + j])).collect::<Vec<_>>()).collect::<Vec<_>>(),
        },
        "linear_model": {
            "A": rows(&d.numeric.a),
            "b": d.numeric.b.iter().map(sym).collect::<Vec<_>>(),
            "c": d.numeric.c.iter().map(sym).collect::<Vec<_>>(),
        },
    })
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
            .a
            .row(i)
            .iter()
            .map(|p| d.ctx.print_brief(p, Style::Decimal))
            .collect();
        let _ = writeln!(s, "  A[{}] = [{}]", i + 1, row.join(", "));
    }
    let b: Vec<String> = d
        .numeric
        .b
        .iter()
        .map(|p| d.ctx.print_brief(p, Style::Decimal))
        .collect();
    let c: Vec<String> = d
        .numeric
        .c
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
