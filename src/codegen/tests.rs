//! Unit tests of code generation on the F-16 (method.md section 7): the generated gains
//! and docs come from the real design, and generation is deterministic.

use super::*;

fn spec(path: &str) -> Spec {
    let src = std::fs::read_to_string(path).unwrap();
    crate::check(&src).unwrap_or_else(|d| panic!("{path}: {d:?}"))
}

#[test]
fn f16_module_carries_the_papers_gains_and_certificate() {
    let s = spec("examples/f16.rt");
    let d = crate::build::design_summary(&s).unwrap();
    let want = [4450.0, 2250.0, 0.0, -300.0];
    for (g, w) in d.gains.iter().zip(want) {
        assert!((g - w).abs() < 1e-9 * w.abs().max(1.0), "{:?}", d.gains);
    }
    assert!(d.certified, "{}", d.certificate);
    assert_eq!(d.eps.len(), 3);
    let g = generate(&s, &d, &Options::default(), "examples/f16.rt").unwrap();
    let text = &g.files[0].contents;
    assert!(text.contains("pub const GAINS: [f64; 4] = [4450.0, 2250.0, 0.0, -300.0];"));
    assert!(text.contains("Certificate (method.md section 6): certified:"));
    // eps_2's region (0, 0.1246398) U (1.1560112, 1.9) is cited.
    assert!(
        text.contains("eps_2: admissible over Q: (0, 0.12463"),
        "{text}"
    );
    assert_eq!(
        g,
        generate(&s, &d, &Options::default(), "examples/f16.rt").unwrap()
    );
}

#[test]
fn wrong_gain_count_is_an_error() {
    let s = spec("examples/f16.rt");
    let mut d = crate::build::design_summary(&s).unwrap();
    d.gains.pop();
    let e = generate(&s, &d, &Options::default(), "f16.rt").unwrap_err();
    assert_eq!(e.code, "E0601");
}
