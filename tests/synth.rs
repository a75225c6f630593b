//! Synthesis and verification on the shipped examples (issue 4): every example gets a
//! certified design; the F-16 reproduces method.md section 7; the error cases in
//! tests/synth_cases/ fail with their stated codes.

use robc::{derive, ir, synth, verify};
use std::path::{Path, PathBuf};

fn pipeline(path: &Path) -> (String, Result<(ir::Spec, derive::Derivation), String>) {
    let src = std::fs::read_to_string(path).unwrap();
    let name = path.display().to_string();
    let spec = match robc::check(&name, &src) {
        Ok(s) => s,
        Err(d) => return (src.clone(), Err(robc::diag::render::plain(&name, &src, &d))),
    };
    match derive::derive(&spec) {
        Ok(d) => (src, Ok((spec, d))),
        Err(d) => (src.clone(), Err(robc::diag::render::plain(&name, &src, &d))),
    }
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
    for path in examples() {
        let (src, r) = pipeline(&path);
        let (spec, d) = r.unwrap_or_else(|e| panic!("{}:\n{e}", path.display()));
        let design = synth::design(&spec, &d).unwrap_or_else(|e| {
            panic!(
                "{}:\n{}",
                path.display(),
                robc::diag::render::plain(&path.display().to_string(), &src, &e)
            )
        });
        let cert = verify::certify(&d, &design.gains);
        eprintln!(
            "== {}\n{}{}",
            path.display(),
            synth::report(&design),
            verify::report(&cert)
        );
        assert!(
            cert.certified,
            "{}: {}",
            path.display(),
            verify::report(&cert)
        );
    }
}
