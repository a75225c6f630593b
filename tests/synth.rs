//! Synthesis and verification on the shipped examples (issue 4): every example gets a
//! certified design (its report snapshot-tested); the F-16 reproduces method.md section 7;
//! examples/f16_auto.rt, designed by robc alone, beats the paper. The synthesis error
//! cases are in tests/cases/synthesis/, run by tests/cases.rs.

use robc::{derive, ir, synth, verify};
use std::path::{Path, PathBuf};

fn pipeline(path: &Path) -> (String, Result<(ir::Spec, derive::Derivation), String>) {
    let src = std::fs::read_to_string(path).unwrap();
    let name = path.display().to_string();
    let spec = match robc::check(&src) {
        Ok(s) => s,
        Err(d) => return (src.clone(), Err(robc::diag::render::plain(&name, &src, &d))),
    };
    match derive::derive(&spec) {
        Ok(d) => (src, Ok((spec, d))),
        Err(d) => (src.clone(), Err(robc::diag::render::plain(&name, &src, &d))),
    }
}

fn designed(path: &str) -> (synth::Design, verify::Certificate) {
    let (src, r) = pipeline(Path::new(path));
    let (spec, d) = r.unwrap_or_else(|e| panic!("{path}:\n{e}"));
    let design = synth::design(&spec, &d)
        .unwrap_or_else(|e| panic!("{path}:\n{}", robc::diag::render::plain(path, &src, &e)));
    let cert = verify::certify(&d, &design.gains);
    (design, cert)
}

fn examples() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir("examples")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "rt"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_example_gets_a_certified_design() {
    let paths = examples();
    assert!(paths.len() >= 6, "{paths:?}");
    for path in paths {
        let p = path.display().to_string();
        let (design, cert) = designed(&p);
        assert!(cert.certified, "{p}: {}", verify::report(&cert));
        // The synthesis estimate and the independent sweep agree on the margin.
        assert!(
            (cert.worst_spectral_abscissa - design.margin).abs()
                <= 0.02 * design.margin.abs() + 1e-6,
            "{p}: {} vs {}",
            cert.worst_spectral_abscissa,
            design.margin
        );
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        insta::assert_snapshot!(
            format!("design_{name}"),
            format!("{}{}", synth::report(&design), verify::report(&cert))
        );
    }
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs()
}

#[test]
fn f16_with_the_papers_t_and_eps_reproduces_section_7() {
    let (d, c) = designed("examples/f16.rt");
    let json = synth::to_json(&d);
    assert_eq!(json["t"][1], serde_json::json!([0.0, -1.0, 1.0, 1.0, 1.0]));
    assert_eq!(json["staircase_columns"], serde_json::json!([0, 1, 2, 3]));
    let r = &json["eps_regions"];
    assert_eq!(r[0], serde_json::json!([[0.0, null]]));
    assert!(close(r[1][0][1].as_f64().unwrap(), 0.1246398, 1e-6));
    assert!(close(r[1][1][0].as_f64().unwrap(), 1.1560112, 1e-6));
    assert!(close(r[1][1][1].as_f64().unwrap(), 1.9, 1e-9));
    // robc's 0.00044649855; the paper prints 0.000446414 (method.md section 7).
    assert!(close(r[2][0][1].as_f64().unwrap(), 0.00044649855, 1e-7));
    assert_eq!(json["eps"], serde_json::json!([0.9, 0.12, 0.0004]));
    assert_eq!(
        json["gains"],
        serde_json::json!([4450.0, 2250.0, 0.0, -300.0])
    );
    assert!(c.certified);
    assert!((c.worst_spectral_abscissa + 0.0019).abs() < 1e-4);
    assert_eq!(c.worst_at, vec![1.5]);
    let v = verify::to_json(&c);
    assert_eq!(v["certified"], serde_json::json!(true));
    assert_eq!(v["worst_at"]["CLa"], serde_json::json!(1.5));
    assert!(v["min_damping_ratio"].as_f64().unwrap() < 2e-4);
}

#[test]
fn f16_auto_finds_t_and_beats_the_paper() {
    let (d, c) = designed("examples/f16_auto.rt");
    assert!(!d.staircase.given);
    assert!(c.certified, "{}", verify::report(&c));
    assert!(c.worst_spectral_abscissa <= -1.0, "{}", verify::report(&c));
    assert!(d.gains.iter().all(|g| g.abs() <= 4450.0), "{:?}", d.gains);
}

/// Issue 14 item 12: the box the verifier works on is rounded outward, one rounding step
/// past a bound that is not a float (6.1 here); every reported point is clamped back into
/// Q as the spec states it, and the certificate of the F-16 design reports its points there.
#[test]
fn reported_points_lie_in_q_as_stated() {
    let src = std::fs::read_to_string("examples/f16.rt")
        .unwrap()
        .replace("CLa in [1.5, 6.0]", "CLa in [1.5, 6.1]");
    let spec = robc::check(&src).unwrap();
    let d = robc::derive::derive(&spec).unwrap();
    let hi = d.q_box().0[0].hi;
    assert!(hi > 6.1, "the enclosure reaches past 6.1: {hi}");
    let mut p = vec![hi];
    d.clamp_into_q(&mut p);
    assert_eq!(p, vec![6.1]);
    let c = robc::verify::certify(&d, &[4450.0, 2250.0, 0.0, -300.0]);
    for q in [&c.worst_at, &c.damping_at] {
        assert!((1.5..=6.1).contains(&q[0]), "{q:?}");
    }
    // The exact gains are in the JSON next to the floats.
    let f16 = robc::compile(
        "examples/f16.rt",
        &std::fs::read_to_string("examples/f16.rt").unwrap(),
    )
    .unwrap();
    let doc = robc::report::json(&f16);
    let exact = doc["gains_exact"].as_array().expect("gains_exact");
    assert_eq!(exact.len(), doc["gains"].as_array().unwrap().len());
    for (e, g) in exact.iter().zip(doc["gains"].as_array().unwrap()) {
        let r = robc::cas::Rational::parse(e.as_str().unwrap()).unwrap();
        let f = r.to_f64();
        assert_eq!(f, g.as_f64().unwrap(), "{e} is the exact value of {g}");
    }
}

/// Issue 14 item 11: an epsilon written as a decimal, as an exact fraction or as a constant
/// expression is the same exact number, so the three specs design the same exact gains.
#[test]
fn epsilon_as_decimal_fraction_or_expression_designs_the_same_gains() {
    let spec = |eps: &str| {
        format!(
            "model m {{\n  const k = 2\n  uncertain p in [1, 2] nominal 3/2\n  state x\n  \
             state v\n  input u\n  output x\n  A = [[0, 1], [-k, -p]]\n  b = [0, 1]\n}}\n\
             design {{\n  track x order 1\n  epsilon = {eps}\n}}\n"
        )
    };
    let gains = |eps: &str| {
        let src = spec(eps);
        let c = robc::compile("eps.rt", &src).unwrap_or_else(|d| {
            panic!("{eps}:\n{}", robc::diag::render::plain("eps.rt", &src, &d))
        });
        (
            c.design.gains,
            c.design.gains_exact.expect("exact eps gives exact gains"),
        )
    };
    let decimal = gains("[0.5, 0.093]");
    assert_eq!(gains("[1/2, 93/1000]"), decimal);
    assert_eq!(gains("[1/k, 93/(500*k)]"), decimal);
    // A different eps gives different gains: the values are really read.
    assert_ne!(gains("[1/3, 93/1000]").1, decimal.1);
}

/// Issue 14 item 9: a row that cannot be an up-augmentation row no longer ends the search;
/// the core that starts at it is tried. This plant (found by a random search over small
/// plants) is blocked at row 2 with a core of degree 1 and designs, certified, with the
/// core of degree 3 that starts at row 1 (before, E0401 with the advice to allow a higher
/// core degree, which was the default already).
#[test]
fn a_row_that_blocks_the_staircase_moves_the_search_to_the_core_that_starts_there() {
    let src = "model m {\n  uncertain q in [1, 2] nominal 3/2\n  state x0\n  state x1\n  input u\n  \
               output x0\n  A = [[2, 2], [2, -1]]\n  b = [1, q]\n  c = [1, -1]\n}\n\
               design { track x0 order 2 }\n";
    let c = robc::compile("jump.rt", src)
        .unwrap_or_else(|d| panic!("{}", robc::diag::render::plain("jump.rt", src, &d)));
    assert_eq!(c.design.staircase.core_degree, 3);
    assert!(c.certificate.certified);
    assert!(
        c.certificate.worst_spectral_abscissa < -0.5,
        "{}",
        c.certificate.worst_spectral_abscissa
    );
    // Asked to keep the core at degree 1, the same plant has no staircase.
    let one = src.replace("order 2 }", "order 2  core degree 1 }");
    let e = robc::compile("jump.rt", &one).map(|_| ()).unwrap_err();
    assert_eq!(e[0].code, "E0401");
    assert!(e[0].message.contains("row 2"), "{}", e[0].message);
    // The spec kept the degree low, so a higher one is worth suggesting.
    let help = e[0].help.as_deref().unwrap_or_default();
    assert!(
        help.contains("allow a higher `core degree` (this spec keeps it at most 1; up to 3"),
        "{help}"
    );
}

/// Issue 18 item 7: parameters that do not enter A** do not enter the search. The same
/// plant with seven unused parameters declared designs the same gains, bit for bit, and its
/// certificate's sweep has as many points as without them.
#[test]
fn unused_parameters_do_not_enter_the_search() {
    let used = "  uncertain a in [1, 2]\n  uncertain b in [1, 2]\n  uncertain c in [1, 2]\n";
    let unused: String = (1..=7)
        .map(|k| format!("  uncertain d{k} in [1, 2]\n"))
        .collect();
    let spec = |params: &str| {
        format!(
            "model m {{\n{params}  state x1\n  state x2\n  state x3\n  input u\n  output x1\n  \
             A = [[0, 1, 0], [0, 0, 1], [-a, -b, -c]]\n  b = [0, 0, 1]\n}}\n\
             design {{ track x1 order 1 }}\n"
        )
    };
    let compile = |src: String| {
        robc::compile("m.rt", &src)
            .unwrap_or_else(|d| panic!("{}", robc::diag::render::plain("m.rt", &src, &d)))
    };
    let three = compile(spec(used));
    let ten = compile(spec(&format!("{used}{unused}")));
    assert_eq!(
        ten.derivation.used,
        [vec![true; 3], vec![false; 7]].concat()
    );
    assert_eq!(bits(&ten.design.gains), bits(&three.design.gains));
    assert_eq!(ten.certificate.grid_points, three.certificate.grid_points);
    assert!(ten.certificate.certified);
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}
