//! Issue 12 item 4: the same spec gives the same gains natively and in the playground,
//! because every transcendental function the design, the certificates and the verdicts call
//! is `robc::numeric::math`'s (the libm crate, the same bits on every platform) and not
//! std's (the platform's C maths library). `cargo clippy` enforces it (clippy.toml,
//! `disallowed-methods`); these tests keep that guard from eroding without the browser: the
//! list covers std's functions, the only allowances are the known ones, and std's table for
//! the simulator (`sim::core::Math::STD`) is used only by the simulation that generated code
//! must reproduce and by code generation. The browser test (wasm/test.sh) compares the
//! playground's gains with the CLI's bit for bit.

use std::path::{Path, PathBuf};

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// (path relative to the crate, 1-based line, trimmed text) of every line of src/ that
/// contains `needle`.
fn lines_with(needle: &str) -> Vec<(String, usize, String)> {
    let mut files = Vec::new();
    rust_files(Path::new("src"), &mut files);
    let mut out = Vec::new();
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        for (i, line) in text.lines().enumerate() {
            if line.contains(needle) {
                let path = f.to_string_lossy().replace('\\', "/");
                out.push((path, i + 1, line.trim().to_string()));
            }
        }
    }
    out
}

#[test]
fn clippy_forbids_std_transcendental_functions() {
    let config = std::fs::read_to_string("clippy.toml").expect("clippy.toml");
    for f in [
        "exp", "exp2", "exp_m1", "ln", "ln_1p", "log", "log10", "log2", "sin", "cos", "tan",
        "sin_cos", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "asinh", "acosh",
        "atanh", "powf", "powi", "hypot", "cbrt",
    ] {
        assert!(
            config.contains(&format!("path = \"f64::{f}\"")),
            "clippy.toml does not forbid f64::{f}"
        );
    }
}

#[test]
fn the_lint_is_allowed_only_where_std_maths_is_meant() {
    let found: Vec<(String, String)> = lines_with("disallowed_methods")
        .into_iter()
        .map(|(p, _, l)| (p, l))
        .collect();
    let want = [
        // Unit tests may compare with std's functions.
        (
            "src/lib.rs",
            "#![cfg_attr(test, allow(clippy::disallowed_methods))]",
        ),
        // numeric::math's own test that its powi is std's.
        (
            "src/numeric/math.rs",
            "#[allow(clippy::disallowed_methods)]",
        ),
        // Math::STD: what generated code calls.
        ("src/sim/core.rs", "#[allow(clippy::disallowed_methods)]"),
    ];
    let want: Vec<(String, String)> = want
        .iter()
        .map(|(p, l)| (p.to_string(), l.to_string()))
        .collect();
    assert_eq!(found, want);
}

#[test]
fn std_maths_tables_are_used_only_by_simulate_and_code_generation() {
    let allowed = |p: &str| {
        p == "src/sim.rs"
            || p == "src/sim/core.rs"
            || p == "src/program.rs"
            || p.starts_with("src/program/")
            || p == "src/sim/tests.rs"
            || p == "src/numeric/math.rs"
            || p == "src/codegen.rs"
            || p.starts_with("src/codegen/")
    };
    for needle in ["Math::STD", "MathLib::Std"] {
        for (p, line, text) in lines_with(needle) {
            assert!(allowed(&p), "{p}:{line}: {text}");
        }
    }
    // The design's limit search and the compile's limit check run with the portable table.
    let limits = std::fs::read_to_string("src/sim/limits.rs").unwrap();
    assert_eq!(limits.matches("math: MathLib::Portable").count(), 2);
}
