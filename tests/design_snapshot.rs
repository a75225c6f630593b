//! The design snapshot (issue 16 item 5, docs/snapshot.md): stable, and changed by exactly
//! what changes the design. examples/f16-controller keeps the F-16's under review with
//! insta; here the properties that make that review meaningful.

fn snapshot(src: &str) -> String {
    let c = robc::compile("spec.rt", src).unwrap_or_else(|d| panic!("{d:?}"));
    robc::report::snapshot::text(&c)
}

fn f16() -> String {
    std::fs::read_to_string("examples/f16.rt").unwrap()
}

/// The lines of `b` that are not in `a`.
fn added(a: &str, b: &str) -> Vec<String> {
    let old: Vec<&str> = a.lines().collect();
    b.lines()
        .filter(|l| !old.contains(l))
        .map(str::to_string)
        .collect()
}

#[test]
fn the_snapshot_has_the_papers_figures_and_no_version() {
    let s = snapshot(&f16());
    assert!(
        s.starts_with("robc design snapshot, format 1\nmodel f16"),
        "{s}"
    );
    assert!(!s.contains(robc::VERSION), "{s}");
    for line in [
        "uncertain CLa in [3/2, 6], nominal 7/2",
        "A[3] = [0, 0, -20]",
        "[1,0] -Cmq*S*U*cbar^2*rho/(4*Iyy) + CLa*S*U*rho/(2*m) + 20",
        "row s^3: [21.455, 0, 0, 0, -20]",
        "  [0, -1, 1, 1, 1]",
        "eps_2 in (0, 0.12464) U (1.15601, 1.9); chosen 0.12 (explicit (spec))",
        "gains f = [4450, 2250, 0, -300]",
        "gains exactly = [4450, 2250, 0, -300]",
        "certified for every q in Q: symbolic Lienard-Chipart conditions on 1 box",
        "worst spectral abscissa -0.00193634 at CLa = 1.5 (1025 points)",
    ] {
        assert!(s.lines().any(|l| l == line), "missing `{line}` in\n{s}");
    }
    // Deterministic: the same spec gives the same bytes; the layout of the spec does not
    // matter (formatting it changes nothing).
    assert_eq!(s, snapshot(&f16()));
    let messy = f16().replace("    ", "  ").replace(" = ", "=");
    assert_eq!(s, snapshot(&messy));
}

#[test]
fn a_change_of_the_spec_shows_exactly_where_the_design_moved() {
    let base = snapshot(&f16());
    // Another eps_3: the derivation is untouched, the gains and the certificate move.
    let eps = snapshot(&f16().replace("0.0004]", "0.0003]"));
    let changed = added(&base, &eps);
    assert!(
        changed
            .iter()
            .all(|l| !l.starts_with('[') && !l.starts_with("A[")),
        "{changed:#?}"
    );
    assert!(
        changed.iter().any(|l| l.starts_with("eps_3 in")),
        "{changed:#?}"
    );
    assert!(
        changed.iter().any(|l| l.starts_with("gains f = [")),
        "{changed:#?}"
    );
    // Another constant: the derived coefficients move too.
    let mass = snapshot(&f16().replace("9530.302", "9531"));
    let changed = added(&base, &mass);
    assert!(
        changed.iter().any(|l| l.starts_with("A[1] = ")),
        "{changed:#?}"
    );
    assert!(
        changed.iter().any(|l| l.starts_with("row s^")),
        "{changed:#?}"
    );
    // A comment or a scenario does not move the design.
    let comment = f16().replace("design {", "// reviewed\ndesign {");
    assert_eq!(snapshot(&comment), base);
}

#[test]
fn the_build_api_writes_the_snapshot_next_to_the_generated_code() {
    let dir = std::env::temp_dir().join(format!("robc-snapshot-{}", std::process::id()));
    let mut config = robc::Config::new();
    config.out_dir(&dir).emit_rerun_directives(false);
    config.compile(&["examples/f16.rt"]).unwrap();
    assert!(dir.join("f16.rs").exists());
    assert!(!dir.join("f16.design.txt").exists(), "off by default");
    config
        .design_snapshot(true)
        .compile(&["examples/f16.rt"])
        .unwrap();
    let written = std::fs::read_to_string(dir.join("f16.design.txt")).unwrap();
    assert_eq!(written, snapshot(&f16()));
    let _ = std::fs::remove_dir_all(&dir);
}
