//! The expression compiler's rewrites against its plain programs, bit for bit.

use super::compile;
use crate::sim::core::Math;

/// The model of `.rt` text with `states`, input u, disturbance w, output a, the
/// declarations `decls` (constants, parameters), an optional let `s` and the right-hand
/// sides `ders`, read by the front end.
fn plant(
    name: &str,
    decls: &str,
    states: &[&str],
    let_s: Option<&str>,
    ders: &[&str],
) -> crate::ir::Model {
    let mut text = format!("model {name} {{\n{decls}");
    for s in states {
        text.push_str(&format!("    state {s}\n"));
    }
    text.push_str("    input u\n    disturbance w\n    output a\n");
    if let Some(e) = let_s {
        text.push_str(&format!("    let s = {e}\n"));
    }
    for (s, d) in states.iter().zip(ders) {
        text.push_str(&format!("    der {s} = {d}\n"));
    }
    let zeros: Vec<String> = states
        .iter()
        .chain(&["u", "w"])
        .map(|n| format!("{n} = 0"))
        .collect();
    text.push_str(&format!(
        "    operating point {{ {} }}\n}}\ndesign {{ track a order 1 }}\n",
        zeros.join(", ")
    ));
    match crate::check(&text) {
        Ok(spec) => spec.model,
        Err(d) => panic!("{text}\n{}", crate::diag::render::plain(name, &text, &d)),
    }
}

/// States a, b, d, input u, disturbance w, parameter p in [1, 3], constant c = 0.7 and the
/// let `s`: the right-hand sides `ders`.
fn abd_plant(name: &str, let_s: &str, ders: &[&str]) -> crate::ir::Model {
    plant(
        name,
        "    const c = 0.7\n    uncertain p in [1, 3] nominal 2\n",
        &["a", "b", "d"],
        Some(let_s),
        ders,
    )
}

/// Every function and operator the compiler knows (tests/data/every_function.rt).
fn every_function_plant() -> crate::ir::Model {
    let text = include_str!("../../tests/data/every_function.rt");
    match crate::check(text) {
        Ok(spec) => spec.model,
        Err(d) => panic!(
            "{}",
            crate::diag::render::plain("every_function.rt", text, &d)
        ),
    }
}

/// A random expression over a, b, d, u, w, p heavy in sums, differences and products (what
/// `Program::fused` rewrites), with some functions and divisions between them.
fn random_expression(rng: &mut crate::sim::core::SplitMix64, depth: u32) -> String {
    let pick = |rng: &mut crate::sim::core::SplitMix64, k: usize| {
        ((rng.next_open01() * k as f64) as usize).min(k - 1)
    };
    if depth == 0 || pick(rng, 5) == 0 {
        let leaves = ["a", "b", "d", "u", "w", "p", "0.5", "3", "c"];
        return leaves[pick(rng, leaves.len())].to_string();
    }
    let x = random_expression(rng, depth - 1);
    let y = random_expression(rng, depth - 1);
    match pick(rng, 8) {
        0 | 1 => format!("({x} * {y})"),
        2 => format!("({x} + {y})"),
        3 => format!("({x} - {y})"),
        4 => format!("({x} * {y} + {x})"),
        5 => format!("sin({x}) * {y}"),
        6 => format!("({x} / (2 + {y}^2))"),
        _ => format!("(-{x} * {y})"),
    }
}

/// Fusing products into their single reader (`Program::fused`) removes instructions and
/// leaves every value bit for bit as it was, for random programs (with shared
/// subexpressions, outputs read by other outputs) and for the derivative program of the
/// every-function plant.
#[test]
fn fused_programs_compute_the_same_bits() {
    let mut rng = crate::sim::core::SplitMix64::new(23);
    let mut removed = 0;
    for case in 0..60 {
        let mut ders: Vec<String> = (0..3).map(|_| random_expression(&mut rng, 4)).collect();
        ders[0] = format!("{} * s - s", ders[0]);
        let let_s = random_expression(&mut rng, 2);
        let der_refs: Vec<&str> = ders.iter().map(|s| s.as_str()).collect();
        let m = abd_plant("fuse", &let_s, &der_refs);
        let nl = m.nonlinear.as_ref().unwrap();
        let exprs: Vec<&crate::ir::Expr> = nl.der.iter().collect();
        let plain = compile(&Math::STD, &m, &[1.7], &exprs);
        let mut fused = plain.clone().fused();
        assert!(fused.len() <= plain.len());
        removed += plain.len() - fused.len();
        let mut plain = plain;
        for _ in 0..20 {
            let x: Vec<f64> = (0..3).map(|_| 4.0 * rng.next_open01() - 2.0).collect();
            let (u, w) = (rng.next_open01() - 0.5, [rng.next_open01()]);
            plain.run(&x, u, &w);
            fused.run(&x, u, &w);
            for (i, der) in ders.iter().enumerate() {
                assert_eq!(
                    plain.out(i).to_bits(),
                    fused.out(i).to_bits(),
                    "case {case}, der {i} = {der}"
                );
            }
        }
    }
    assert!(
        removed > 100,
        "products were fused: {removed} instructions removed"
    );
    // Each right-hand side below becomes one fused instruction.
    let m = plant(
        "shapes",
        "",
        &["a", "b", "d", "e"],
        None,
        &["a * b + d * u", "a * d - b * u", "a - b * b", "u * e * w"],
    );
    let exprs: Vec<&crate::ir::Expr> = m.nonlinear.as_ref().unwrap().der.iter().collect();
    let plain = compile(&Math::STD, &m, &[], &exprs);
    let mut fused = plain.clone().fused();
    assert_eq!((plain.len(), fused.len()), (10, 4), "{fused:?}");
    let (x, u, w) = ([0.3, -1.7, 2.9, 0.45], 1.1, [-0.6]);
    fused.run(&x, u, &w);
    let want = [
        x[0] * x[1] + x[2] * u,
        x[0] * x[2] - x[1] * u,
        x[0] - x[1] * x[1],
        u * x[3] * w[0],
    ];
    for (i, v) in want.iter().enumerate() {
        assert_eq!(fused.out(i).to_bits(), v.to_bits(), "der {i}");
    }
    let m = every_function_plant();
    let exprs: Vec<&crate::ir::Expr> = m.nonlinear.as_ref().unwrap().der.iter().collect();
    let plain = compile(&Math::STD, &m, &[2.5], &exprs);
    let fused = plain.clone().fused();
    assert!(
        fused.len() < plain.len(),
        "{} -> {}",
        plain.len(),
        fused.len()
    );
}
