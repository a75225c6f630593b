//! The commands around the compiler (issue 16): `robc fmt [--check]`, `robc lsp
//! --stage-worker` (what the server runs its heavy stages in), `robc --version`, shell
//! completions and the man page.

use std::io::Write;
use std::process::{Command, Output, Stdio};

fn robc(args: &[&str]) -> Output {
    robc_with_stdin(args, "")
}

fn robc_with_stdin(args: &[&str], stdin: &str) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_robc"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run robc");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(stdin.as_bytes())
        .unwrap();
    child.wait_with_output().unwrap()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn temp(name: &str, contents: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("robc-cli-tools-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, contents).unwrap();
    path
}

const MESSY: &str = "model m { state x  input u  output x\n der x=-x+u  operating point {x=0} }\n\
                     design{track x order 1}\n";

#[test]
fn every_example_is_formatted() {
    // The CI check of the examples' layout, as a user runs it.
    let mut args = vec!["fmt", "--check"];
    let mut paths: Vec<String> = std::fs::read_dir("examples")
        .unwrap()
        .map(|e| e.unwrap().path().display().to_string())
        .filter(|p| p.ends_with(".rt"))
        .collect();
    paths.sort();
    args.extend(paths.iter().map(String::as_str));
    let out = robc(&args);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stdout));
    assert!(out.stdout.is_empty());
}

#[test]
fn fmt_check_prints_a_diff_and_fmt_rewrites() {
    let path = temp("messy.rt", MESSY);
    let p = path.to_str().unwrap();
    let out = robc(&["fmt", "--check", p]);
    assert_eq!(out.status.code(), Some(1));
    let diff = text(&out.stdout);
    assert!(
        diff.starts_with(&format!("--- {p}\n+++ {p} (formatted)\n@@")),
        "{diff}"
    );
    assert!(
        diff.contains("\n-model m { state x  input u  output x\n"),
        "{diff}"
    );
    assert!(diff.contains("\n+    der x = -x + u\n"), "{diff}");
    assert!(text(&out.stderr).contains("1 file is not formatted"));
    // --check changed nothing.
    assert_eq!(std::fs::read_to_string(&path).unwrap(), MESSY);

    let out = robc(&["fmt", p]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let formatted = std::fs::read_to_string(&path).unwrap();
    assert_eq!(formatted, robc::fmt::format(MESSY).unwrap());
    let out = robc(&["fmt", "--check", p]);
    assert_eq!(out.status.code(), Some(0));
    assert!(out.stdout.is_empty());
}

#[test]
fn fmt_reads_stdin_and_reports_syntax_errors() {
    let out = robc_with_stdin(&["fmt", "-"], MESSY);
    assert_eq!(out.status.code(), Some(0));
    assert_eq!(text(&out.stdout), robc::fmt::format(MESSY).unwrap());
    let bad = temp("bad.rt", "model m { state }");
    let out = robc(&["--color", "never", "fmt", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("error[E0001]"),
        "{}",
        text(&out.stderr)
    );
    assert_eq!(std::fs::read_to_string(&bad).unwrap(), "model m { state }");
    let out = robc(&["fmt", "no/such/file.rt"]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn the_stage_worker_reports_the_derivation_then_the_design() {
    let src = std::fs::read_to_string("examples/f16.rt").unwrap();
    let out = robc_with_stdin(&["lsp", "--stage-worker"], &src);
    assert_eq!(out.status.code(), Some(0));
    let lines: Vec<serde_json::Value> = text(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 2, "{lines:#?}");
    let rows = lines[0]["Derived"].as_array().unwrap();
    assert_eq!(rows.len(), 3);
    assert!(rows[2].as_str().unwrap().contains("de' = (-20) de"));
    let design = lines[1]["Designed"].as_str().unwrap();
    assert!(
        design.contains("gains f = [4450, 2250, 0, -300]"),
        "{design}"
    );
    // A design that fails reports its diagnostics, located.
    let bad = src.replace("0.0004]", "0.9]");
    let out = robc_with_stdin(&["lsp", "--stage-worker"], &bad);
    let last: serde_json::Value =
        serde_json::from_str(text(&out.stdout).lines().last().unwrap()).unwrap();
    let failed = &last["Failed"];
    assert_eq!(failed["stage"], "design", "{last:#}");
    let d = &failed["diagnostics"][0];
    assert!(d["code"].as_str().unwrap().starts_with("E04"), "{d:#}");
    let start = d["labels"][0]["span"]["start"].as_u64().unwrap() as usize;
    assert!(
        bad[start..].starts_with("0.9]") || bad[start..].starts_with("epsilon"),
        "{d:#}"
    );
}

#[test]
fn version_completions_and_man_page_come_from_the_clap_definitions() {
    let out = robc(&["--version"]);
    assert_eq!(text(&out.stdout), format!("robc {}\n", robc::VERSION));
    for shell in ["bash", "zsh", "fish"] {
        let out = robc(&["completions", shell]);
        assert_eq!(out.status.code(), Some(0), "{shell}");
        let script = text(&out.stdout);
        for cmd in [
            "check",
            "compile",
            "simulate",
            "explain",
            "fmt",
            "lsp",
            "completions",
            "man",
        ] {
            assert!(script.contains(cmd), "{shell} completion lacks `{cmd}`");
        }
        // The hidden stage worker is not offered.
        assert!(!script.contains("stage-worker"), "{shell}");
    }
    let out = robc(&["man"]);
    let page = text(&out.stdout);
    assert!(
        page.starts_with(".ie \\n(.g .ds Aq") || page.contains(".TH robc 1"),
        "{page}"
    );
    assert!(page.contains(".TH robc 1"), "{page}");
    for cmd in ["robc\\-fmt", "robc\\-lsp", "robc\\-compile"] {
        assert!(page.contains(cmd), "man page lacks {cmd}:\n{page}");
    }
    let out = robc(&["completions", "tcsh"]);
    assert_eq!(out.status.code(), Some(2));
}
