//! Error cases: every `tests/cases/**.rt` states its expected outcome in its first line
//! (`// expect: ok` or `// expect: error E0103 [E0201 ...]`); the rendered diagnostics are
//! insta snapshots. Also checks that every front-end code (E00xx-E02xx) has a case.

use std::collections::BTreeSet;
use std::path::Path;

/// The expected codes of a case (empty for `ok`), from its header line.
fn expectation(source: &[u8], path: &Path) -> Vec<String> {
    let first = source.split(|&b| b == b'\n').next().unwrap_or_default();
    let first = String::from_utf8_lossy(first);
    let rest = first
        .strip_prefix("// expect:")
        .unwrap_or_else(|| panic!("{}: first line must be `// expect: ...`", path.display()))
        .trim();
    if rest == "ok" {
        return Vec::new();
    }
    let codes: Vec<String> = rest
        .strip_prefix("error")
        .unwrap_or_else(|| panic!("{}: expected `ok` or `error CODE...`", path.display()))
        .split_whitespace()
        .map(str::to_string)
        .collect();
    assert!(
        !codes.is_empty(),
        "{}: no code after `error`",
        path.display()
    );
    codes
}

fn case_name(path: &Path) -> String {
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/cases");
    path.strip_prefix(&base)
        .unwrap_or(path)
        .to_string_lossy()
        .replace('\\', "/")
}

#[test]
fn cases() {
    insta::glob!("cases/**/*.rt", |path| {
        let bytes = std::fs::read(path).unwrap();
        let expected = expectation(&bytes, path);
        let name = case_name(path);
        let (source, result) = robc::check_bytes(&name, &bytes);
        let rendered = match &result {
            Ok(_) => {
                assert!(
                    expected.is_empty(),
                    "{name}: expected {expected:?}, but it checks"
                );
                "ok\n".to_string()
            }
            Err(diags) => {
                let text = robc::diag::render::plain(&name, &source, diags);
                assert!(!expected.is_empty(), "{name}: expected ok, got\n{text}");
                let found: BTreeSet<&str> = diags.iter().map(|d| d.code).collect();
                for code in &expected {
                    assert!(
                        found.contains(code.as_str()),
                        "{name}: expected {code}, got\n{text}"
                    );
                }
                // A case names every code it produces, so that it tests exactly one thing
                // (or says that it tests several).
                for code in &found {
                    assert!(
                        expected.iter().any(|c| c == code),
                        "{name}: unexpected {code} in\n{text}"
                    );
                }
                for d in diags {
                    assert!(
                        d.primary_span().is_some(),
                        "{name}: {} has no primary label",
                        d.code
                    );
                    assert!(robc::diag::codes::lookup(d.code).is_some());
                }
                text
            }
        };
        insta::assert_snapshot!(rendered);
    });
}

/// Codes covered elsewhere rather than by a case file, with the test that covers them.
const COVERED_ELSEWHERE: &[(&str, &str)] = &[("E0002", "tests/limits.rs: file_too_large")];

#[test]
fn every_front_end_code_has_a_case() {
    let mut covered: BTreeSet<String> = COVERED_ELSEWHERE
        .iter()
        .map(|(c, _)| c.to_string())
        .collect();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/cases");
    let mut stack = vec![dir];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rt") {
                covered.extend(expectation(&std::fs::read(&p).unwrap(), &p));
            }
        }
    }
    let missing: Vec<&str> = robc::diag::codes::REGISTRY
        .iter()
        .map(|c| c.code)
        .filter(|c| c.starts_with("E00") || c.starts_with("E01") || c.starts_with("E02"))
        .filter(|c| !covered.contains(*c))
        .collect();
    assert!(missing.is_empty(), "codes without a case: {missing:?}");
}
