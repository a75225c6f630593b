//! The `robc` binary: exit codes (0 ok, 1 spec errors, 2 usage/I-O), output formats, explain.

use std::process::{Command, Output};

fn robc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_robc"))
        .args(args)
        .env_remove("NO_COLOR")
        .output()
        .expect("run robc")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

const BAD: &str = "tests/cases/names/unknown_name_suggest.rt";

#[test]
fn check_ok_and_errors() {
    let ok = robc(&["check", "examples/f16.rt"]);
    assert_eq!(ok.status.code(), Some(0), "{}", text(&ok.stderr));
    assert!(text(&ok.stderr).contains("ok: `examples/f16.rt`: model f16, 3 states"));

    let bad = robc(&["check", BAD]);
    assert_eq!(bad.status.code(), Some(1));
    let err = text(&bad.stderr);
    assert!(err.contains("error[E0101]: unknown name `omega`"), "{err}");
    assert!(err.contains("did you mean `omga`?"), "{err}");
    assert!(err.contains("has 1 error"), "{err}");
    assert!(!err.contains('\u{1b}'), "no colour when not a terminal");
}

#[test]
fn io_and_usage_errors_exit_2() {
    assert_eq!(robc(&["check", "no/such/file.rt"]).status.code(), Some(2));
    assert_eq!(robc(&["frobnicate"]).status.code(), Some(2));
    assert_eq!(robc(&["check"]).status.code(), Some(2));
    assert_eq!(
        robc(&["--color", "sometimes", "check", BAD]).status.code(),
        Some(2)
    );
    assert_eq!(
        robc(&["compile", "examples/f16.rt", "--emit", "pdf"])
            .status
            .code(),
        Some(2)
    );
}

#[test]
fn json_messages() {
    let out = robc(&["--message-format", "json", "check", BAD]);
    assert_eq!(out.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    let d = &v["diagnostics"];
    assert_eq!(d[0]["code"], "E0101");
    assert_eq!(d[0]["labels"][0]["start_pos"]["line"], 9);
    assert_eq!(v["exit_code"], 1);
    let ok = robc(&["check", "--message-format", "json", "examples/f16.rt"]);
    assert_eq!(ok.status.code(), Some(0));
    assert_eq!(
        serde_json::from_slice::<serde_json::Value>(&ok.stdout).unwrap(),
        serde_json::json!({
            "exit_code": 0, "diagnostics": [], "errors": [], "files": [], "outputs": {}
        })
    );
}

/// The JSON values on stdout, however many there are.
fn json_values(stdout: &[u8]) -> Vec<serde_json::Value> {
    serde_json::Deserializer::from_slice(stdout)
        .into_iter::<serde_json::Value>()
        .collect::<Result<_, _>>()
        .unwrap_or_else(|e| panic!("not JSON ({e}): {}", text(stdout)))
}

/// Issue 14 item 7: `--message-format json` prints exactly one JSON document on stdout,
/// whichever stage stops the run (README.md, "Machine-readable output").
#[test]
fn json_mode_prints_exactly_one_document() {
    let run = |file: &str, emit: &str| {
        let out = robc(&["--message-format", "json", "compile", file, "--emit", emit]);
        let mut docs = json_values(&out.stdout);
        assert_eq!(docs.len(), 1, "{file}: {}", text(&out.stdout));
        let doc = docs.remove(0);
        assert_eq!(doc["exit_code"], out.status.code().unwrap(), "{file}");
        doc
    };
    // Fails at check.
    let check = run(BAD, "json");
    assert_eq!(check["exit_code"], 1);
    assert_eq!(check["diagnostics"][0]["code"], "E0101");
    assert_eq!(check["outputs"], serde_json::json!({}));
    // Checks, fails at design.
    let design = run(
        "tests/cases/synthesis/f16_gain_bound_too_small.rt",
        "json,report",
    );
    assert_eq!(design["exit_code"], 1);
    assert!(
        design["diagnostics"][0]["code"]
            .as_str()
            .unwrap()
            .starts_with("E04")
    );
    assert_eq!(design["outputs"], serde_json::json!({}));
    // Succeeds: the report as text and the JSON report as a value, in one document.
    let ok = run("examples/f16.rt", "json,report");
    assert_eq!(ok["exit_code"], 0);
    assert_eq!(ok["diagnostics"], serde_json::json!([]));
    assert_eq!(ok["outputs"]["json"]["n"], 3);
    assert!(
        ok["outputs"]["report"]
            .as_str()
            .unwrap()
            .contains("A** (rows")
    );
    // An I/O error is in the document too.
    let missing = robc(&["--message-format", "json", "compile", "no/such.rt"]);
    let docs = json_values(&missing.stdout);
    assert_eq!(docs.len(), 1);
    assert_eq!(docs[0]["exit_code"], 2);
    assert!(
        docs[0]["errors"][0]
            .as_str()
            .unwrap()
            .contains("no/such.rt")
    );
    // So are the argument parser's errors, whichever way the flag is written.
    for args in [
        &["--message-format", "json", "frobnicate"][..],
        &["compile", "--message-format=json"],
        &[
            "--message-format",
            "json",
            "compile",
            "examples/f16.rt",
            "--emit",
            "pdf",
        ],
    ] {
        let out = robc(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let docs = json_values(&out.stdout);
        assert_eq!(docs.len(), 1, "{args:?}: {}", text(&out.stdout));
        assert_eq!(docs[0]["exit_code"], 2);
        assert!(!docs[0]["errors"][0].as_str().unwrap().is_empty());
        assert!(text(&out.stderr).contains("error:"), "{args:?}");
    }
    let usage = robc(&["compile"]);
    assert!(usage.stdout.is_empty(), "no document without json mode");
}

#[test]
fn colour_choice() {
    let always = robc(&["--color", "always", "check", BAD]);
    assert!(text(&always.stderr).contains('\u{1b}'));
    let never = robc(&["--color", "never", "check", BAD]);
    assert!(!text(&never.stderr).contains('\u{1b}'));
}

#[test]
fn explain() {
    let out = robc(&["explain", "E0203"]);
    assert_eq!(out.status.code(), Some(0));
    let s = text(&out.stdout);
    assert!(
        s.starts_with("E0203: nominal value outside its interval"),
        "{s}"
    );
    let unknown = robc(&["explain", "E0999"]);
    assert_eq!(unknown.status.code(), Some(2));
}

#[test]
fn compile_emits_the_report_and_json() {
    let out = robc(&["compile", "examples/f16.rt", "--emit", "report"]);
    assert_eq!(out.status.code(), Some(0));
    let err = text(&out.stderr);
    assert!(err.contains("checked `examples/f16.rt`"), "{err}");
    let report = text(&out.stdout);
    assert!(report.contains("A** (rows s^4 .. s^0"), "{report}");
    let json = robc(&["compile", "examples/f16.rt", "--emit", "json"]);
    assert_eq!(json.status.code(), Some(0));
    let doc: serde_json::Value = serde_json::from_slice(&json.stdout).expect("one JSON object");
    assert_eq!(doc["n"], 3);
    assert_eq!(doc["r"], 1);
    assert_eq!(doc["states"], serde_json::json!(["alpha", "q", "de"]));
    // A**[s^0, f_1] at the nominal point: 479.272 (method.md section 7).
    let v = doc["a_star_star"]["nominal"][4][1].as_f64().unwrap();
    assert!((v - 479.272).abs() < 1e-3, "{v}");
    let bad = robc(&["compile", BAD]);
    assert_eq!(bad.status.code(), Some(1));
}

#[test]
fn invalid_utf8_is_a_spec_error() {
    let out = robc(&["check", "tests/cases/limits/not_utf8.rt"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("error[E0009]"));
}

#[test]
fn oversized_file_is_refused_without_echoing_it() {
    let path = std::env::temp_dir().join(format!("robc-big-{}.rt", std::process::id()));
    std::fs::write(&path, " ".repeat(3 << 20)).unwrap();
    let out = robc(&["check", path.to_str().unwrap()]);
    std::fs::remove_file(&path).ok();
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(err.contains("error[E0002]"), "{err}");
    assert!(
        err.len() < 1000,
        "the diagnostic must not print the file ({} bytes)",
        err.len()
    );
}

#[test]
fn compile_emit_rust_writes_the_files_of_the_build_api() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli-emit-rust");
    let _ = std::fs::remove_dir_all(&dir);
    let d = dir.to_str().unwrap();
    let out = robc(&["compile", "examples/f16.rt", "-o", d, "--emit", "rust"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let source = std::fs::read_to_string("examples/f16.rt").unwrap();
    let generated = robc::generate("examples/f16.rt", &source).unwrap();
    for f in &generated.files {
        let written = std::fs::read_to_string(dir.join(&f.path)).unwrap();
        assert_eq!(written, f.contents, "{}", f.path);
    }
    // A spec whose design fails prints diagnostics and exits 1, writing nothing.
    let bad = robc(&["compile", BAD, "-o", d, "--emit", "rust"]);
    assert_eq!(bad.status.code(), Some(1));
}

/// Issue 18 item 9: a failed write on stdout is an I/O error (exit 2), whatever was written.
#[test]
#[cfg(target_os = "linux")]
fn a_failed_write_on_stdout_exits_2() {
    let run = |args: &[&str]| {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .expect("/dev/full");
        Command::new(env!("CARGO_BIN_EXE_robc"))
            .args(args)
            .stdout(full)
            .output()
            .expect("run robc")
    };
    for args in [
        &["compile", "examples/f16.rt", "--emit", "json"][..],
        &["explain", "E0203"],
        &["--message-format", "json", "check", "examples/f16.rt"],
        &["--message-format", "json", "check", BAD],
    ] {
        let out = run(args);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            text(&out.stderr)
        );
        let err = text(&out.stderr);
        assert!(
            err.contains("error: cannot write to stdout"),
            "{args:?}: {err}"
        );
    }
}

/// Issue 18 item 10: a spec saved with a UTF-8 byte-order mark checks like the same spec
/// without one, and its diagnostics point at the same lines and columns.
#[test]
fn a_byte_order_mark_is_accepted() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli-bom");
    std::fs::create_dir_all(&dir).unwrap();
    for (name, source) in [("ok.rt", "examples/f16.rt"), ("bad.rt", BAD)] {
        let path = dir.join(name);
        let text = std::fs::read_to_string(source).unwrap();
        std::fs::write(&path, format!("\u{feff}{text}")).unwrap();
        let with = robc(&["--message-format", "json", "check", path.to_str().unwrap()]);
        let without = robc(&["--message-format", "json", "check", source]);
        assert_eq!(with.status.code(), without.status.code(), "{name}");
        let (a, b): (serde_json::Value, serde_json::Value) = (
            serde_json::from_slice(&with.stdout).unwrap(),
            serde_json::from_slice(&without.stdout).unwrap(),
        );
        let (a, b) = (
            a["diagnostics"].as_array().unwrap(),
            b["diagnostics"].as_array().unwrap(),
        );
        for (da, db) in a.iter().zip(b) {
            assert_eq!(da["message"], db["message"]);
            assert_eq!(da["labels"][0]["start_pos"], db["labels"][0]["start_pos"]);
        }
        assert_eq!(a.len(), b.len());
    }
}

/// Issue 18 item 11: compile warns (W0001) about an operating point that is not an
/// equilibrium, and still succeeds.
#[test]
fn compile_warns_about_an_operating_point_off_equilibrium() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli-off-equilibrium");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("w.rt");
    std::fs::write(
        &path,
        "model t {\n  uncertain q in [1, 2] nominal 1\n  state x1  state x2\n  input u\n  \
         output x1\n  der x1 = q * x1 + x2 + 0.5\n  der x2 = -x2 + u\n  \
         operating point { x1 = 0, x2 = 0, u = 0 }\n}\ndesign {\n  track x1 order 1\n}\n",
    )
    .unwrap();
    let out = robc(&["compile", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let err = text(&out.stderr);
    assert!(err.contains("warning[W0001]"), "{err}");
    assert!(
        err.contains("this is 5.000000e-1 at the operating point"),
        "{err}"
    );
}

/// A fresh directory under the target's temporary directory.
fn fresh_dir(name: &str) -> std::path::PathBuf {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Issue 14 item 5: robc never writes over a file it read, nor two outputs to one path; a
/// refused run writes nothing at all.
#[test]
fn outputs_never_replace_an_input_or_each_other() {
    let spec = std::fs::read_to_string("examples/f16.rt").unwrap();
    for name in ["x.txt", "x.json"] {
        let dir = fresh_dir(&format!("cli-collide-{name}"));
        let input = dir.join(name);
        std::fs::write(&input, &spec).unwrap();
        // `DIR/./` is another spelling of DIR: the comparison is of resolved paths.
        let out_dir = dir.join(".");
        let out = robc(&[
            "compile",
            input.to_str().unwrap(),
            "-o",
            out_dir.to_str().unwrap(),
            "--emit",
            "report,json",
        ]);
        assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
        assert!(
            text(&out.stderr).contains("error[E0603]"),
            "{}",
            text(&out.stderr)
        );
        assert_eq!(std::fs::read_to_string(&input).unwrap(), spec, "{name}");
        let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
        assert_eq!(left.len(), 1, "{name}: the refused run wrote nothing");
    }

    let dir = fresh_dir("cli-collide-simulate");
    let input = dir.join("f16.rt");
    std::fs::write(&input, &spec).unwrap();
    let gains = "4450,2250,0,-300";
    let sim = |csv: &std::path::Path, plot: &std::path::Path| {
        robc(&[
            "simulate",
            input.to_str().unwrap(),
            "--gains",
            gains,
            "--csv",
            csv.to_str().unwrap(),
            "--plot",
            plot.to_str().unwrap(),
        ])
    };
    // The CSV over the spec; the CSV over the second plot (`NAME-inputs.svg`).
    for (csv, plot) in [
        (input.clone(), dir.join("a.svg")),
        (dir.join("a-inputs.svg"), dir.join("a.svg")),
    ] {
        let out = sim(&csv, &plot);
        assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
        assert!(text(&out.stderr).contains("error[E0603]"));
        assert_eq!(std::fs::read_to_string(&input).unwrap(), spec);
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
    }
    let explain = robc(&["explain", "E0603"]);
    assert_eq!(explain.status.code(), Some(0));
}

/// Issue 14 item 6: outputs are written to a temporary file and renamed into place, so an
/// interrupted run leaves the old file or the new one, never a truncated one. Visible from
/// outside as a new inode for a rewritten report, and no temporary file left behind.
#[cfg(unix)]
#[test]
fn outputs_are_replaced_atomically() {
    use std::os::unix::fs::MetadataExt;
    let dir = fresh_dir("cli-atomic");
    let d = dir.to_str().unwrap();
    let report = dir.join("f16.txt");
    std::fs::write(&report, "an old, stale report").unwrap();
    let before = std::fs::metadata(&report).unwrap().ino();
    let out = robc(&[
        "compile",
        "examples/f16.rt",
        "-o",
        d,
        "--emit",
        "report,json",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert_ne!(
        std::fs::metadata(&report).unwrap().ino(),
        before,
        "renamed, not rewritten"
    );
    assert!(
        std::fs::read_to_string(&report)
            .unwrap()
            .contains("A** (rows")
    );
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["f16.json", "f16.txt"]);
}

/// `-o` names a directory: a file there is a usage error that says so (it was "cannot
/// create: File exists"), and the file is left alone.
#[test]
fn an_output_directory_that_is_a_file_is_a_usage_error() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli-o-is-a-file");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("out");
    std::fs::write(&file, "mine").unwrap();
    let out = robc(&["compile", "examples/f16.rt", "-o", file.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(err.contains("is a file, not a directory"), "{err}");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "mine");
}

/// `-` reads the spec from stdin: diagnostics name it `<stdin>`, and outputs are named after
/// the model (there is no file name to take them from).
#[test]
fn a_spec_from_stdin() {
    use std::io::Write;
    let with_stdin = |args: &[&str], input: &[u8]| {
        let mut child = Command::new(env!("CARGO_BIN_EXE_robc"))
            .args(args)
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        child.stdin.take().unwrap().write_all(input).unwrap();
        child.wait_with_output().unwrap()
    };
    let spec = std::fs::read("examples/f16_linear.rt").unwrap();
    let out = with_stdin(&["check", "-"], &spec);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("ok: `<stdin>`"));
    let out = with_stdin(&["check", "-"], b"model m {\n  stat x\n}\n");
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(
        err.contains("<stdin>:2:3") && err.contains("E0001"),
        "{err}"
    );
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli-stdin");
    let _ = std::fs::remove_dir_all(&dir);
    let out = with_stdin(
        &[
            "compile",
            "-",
            "-o",
            dir.to_str().unwrap(),
            "--emit",
            "json",
        ],
        &spec,
    );
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    let model = robc::check(&String::from_utf8(spec).unwrap())
        .unwrap()
        .model
        .name;
    assert_eq!(names, vec![format!("{model}.json")]);
}
