//! `robc simulate`: files written, CSV shape, exit codes, and that the CLI prints what the
//! library computes for the parsed example.

use std::process::{Command, Output};

fn robc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_robc"))
        .args(args)
        .output()
        .expect("run robc")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

const GAINS: &str = "4450,2250,0,-300";

#[test]
fn simulate_writes_csv_and_both_plots() {
    let dir = std::env::temp_dir().join(format!("robc-sim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("f16.csv");
    let svg = dir.join("f16.svg");
    let out = robc(&[
        "simulate",
        "examples/f16.rt",
        "--scenario",
        "paper",
        "--gains",
        GAINS,
        "--csv",
        csv.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let err = text(&out.stderr);
    assert!(err.contains("run CLa=1.5: e(10 s) = "), "{err}");
    let table = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = table.lines().collect();
    assert_eq!(lines[0], "run,t,alpha,q,de,ue,alpha_ref,e,wg,qg");
    assert_eq!(lines.len(), 1 + 3 * 10_001);
    assert!(std::fs::read_to_string(&svg).unwrap().starts_with("<svg"));
    assert!(
        std::fs::read_to_string(dir.join("f16-inputs.svg"))
            .unwrap()
            .starts_with("<svg")
    );

    // The CLI prints exactly what the library computes for the parsed spec.
    let src = std::fs::read_to_string("examples/f16.rt").unwrap();
    let spec = robc::check(&src).unwrap();
    let gains = robc::sim::parse_gains(GAINS).unwrap();
    let trace = robc::sim::simulate(
        &spec,
        &gains,
        &spec.scenarios[0],
        &robc::sim::SimOptions::default(),
        &mut |_| {},
    )
    .unwrap();
    assert_eq!(robc::sim::csv::to_csv(&trace), table);
    // The response plot has the paper's elevator-rate panel.
    assert!(
        std::fs::read_to_string(&svg)
            .unwrap()
            .contains("rate of de")
    );

    // `--no-dense` stops at every sample: the same rows, alpha within the accuracy target.
    let out = robc(&[
        "simulate",
        "examples/f16.rt",
        "--scenario",
        "paper",
        "--gains",
        GAINS,
        "--no-dense",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let exact = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<&str> = exact.lines().collect();
    assert_eq!(rows.len(), lines.len());
    for (a, b) in rows.iter().zip(&lines).skip(1) {
        let (fa, fb): (Vec<&str>, Vec<&str>) = (a.split(',').collect(), b.split(',').collect());
        assert_eq!(fa[..2], fb[..2], "run and t");
        let (xa, xb): (f64, f64) = (fa[2].parse().unwrap(), fb[2].parse().unwrap());
        assert!((xa - xb).abs() < 1e-8, "alpha {xa} vs {xb} at {}", fa[1]);
    }
    assert_ne!(exact, table, "--no-dense takes a different path");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn simulate_reports_errors_with_codes() {
    // A wrong number of gains is a usage error like a malformed one (issue 18 item 11).
    let out = robc(&["simulate", "examples/f16.rt", "--gains", "1,2"]);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(
        err.contains("error[E0503]: 2 gains given, but model `f16` needs n + r = 4")
            && err.contains("f_1 integral gain, then f_2..f_4 state gains"),
        "{err}"
    );
    let out = robc(&[
        "simulate",
        "examples/f16.rt",
        "--gains",
        GAINS,
        "--scenario",
        "x",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("no scenario `x`"),
        "{}",
        text(&out.stderr)
    );
    // Without --gains, a misspelt scenario is reported before any design work.
    let out = robc(&["simulate", "examples/f16.rt", "--scenario", "x"]);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(
        err.contains("no scenario `x`") && !err.contains("designed gains"),
        "{err}"
    );
    let out = robc(&["simulate", "examples/f16.rt", "--gains", "1,a"]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn simulate_without_gains_uses_the_designed_controller() {
    let dir = std::env::temp_dir().join(format!("robc-sim-designed-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("lin.csv");
    let out = robc(&[
        "simulate",
        "examples/f16_linear.rt",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("designed gains f = ["));
    // It says how it integrates (issue 5: the integrator says what it used).
    assert!(
        text(&out.stderr).contains(
            "integrator: Rodas5P (stiff, L-stable Rosenbrock of order 5), rtol 1e-8, atol 1e-11, \
             exact Jacobian, outputs from the continuous extension"
        ),
        "{}",
        text(&out.stderr)
    );
    // The same as simulating the pipeline's gains in the library.
    let src = std::fs::read_to_string("examples/f16_linear.rt").unwrap();
    let c = robc::compile("examples/f16_linear.rt", &src).unwrap();
    let trace = robc::sim::simulate(
        &c.spec,
        &c.design.gains,
        &c.spec.scenarios[0],
        &robc::sim::SimOptions::default(),
        &mut |_| {},
    )
    .unwrap();
    assert_eq!(
        robc::sim::csv::to_csv(&trace),
        std::fs::read_to_string(&csv).unwrap()
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn compile_emit_plots_writes_csv_and_both_svgs_per_scenario() {
    let dir = std::env::temp_dir().join(format!("robc-plots-{}", std::process::id()));
    let out = robc(&[
        "compile",
        "examples/f16_linear.rt",
        "--emit",
        "plots",
        "-o",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let csv = std::fs::read_to_string(dir.join("f16_linear-nominal_step.csv")).unwrap();
    assert!(csv.starts_with("run,t,"));
    for svg in [
        "f16_linear-nominal_step.svg",
        "f16_linear-nominal_step-inputs.svg",
    ] {
        assert!(
            std::fs::read_to_string(dir.join(svg))
                .unwrap()
                .starts_with("<svg"),
            "{svg}"
        );
    }
    assert!(!text(&out.stderr).contains("not implemented"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn compile_emit_plots_without_a_scenario_is_a_clear_error() {
    let dir = std::env::temp_dir().join(format!("robc-noscen-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let spec = dir.join("m.rt");
    std::fs::write(
        &spec,
        "model m {\n  uncertain a in [1, 2]\n  state x\n  input u\n  output x\n  der x = a * x + u\n  operating point { x = 0, u = 0 }\n}\ndesign { track x order 1 }\n",
    )
    .unwrap();
    let out = robc(&[
        "compile",
        spec.to_str().unwrap(),
        "--emit",
        "plots",
        "-o",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("has no scenario to simulate"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn compile_warns_when_the_design_exceeds_a_limit() {
    // A rate limit no design meets: compile succeeds, warns, and the report says so.
    let dir = std::env::temp_dir().join(format!("robc-tight-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let spec = dir.join("tight.rt");
    let src = std::fs::read_to_string("examples/f16_auto.rt")
        .unwrap()
        .replace("rate 60 deg/s", "rate 5 deg/s");
    std::fs::write(&spec, src).unwrap();
    let out = robc(&["compile", spec.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    // The limit-aware search takes a while, and says so first.
    assert!(
        text(&out.stderr).contains("designing within the scenarios' actuator limits"),
        "{}",
        text(&out.stderr)
    );
    assert!(
        text(&out.stderr).contains("warning: scenario `paper`: the designed controller exceeds"),
        "{}",
        text(&out.stderr)
    );
    assert!(text(&out.stdout).contains("scenario paper: LIMITS VIOLATED"));
    std::fs::remove_dir_all(&dir).ok();
}

/// Issue 18 item 11: a scenario with more runs than the simulator accepts is refused by the
/// check (E0505), before any design work, by every command.
#[test]
fn too_many_runs_are_refused_before_the_design() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli-many-runs");
    std::fs::create_dir_all(&dir).unwrap();
    let spec = dir.join("m.rt");
    std::fs::write(
        &spec,
        "model m {\n  uncertain a in [1, 2]\n  uncertain b in [1, 2]\n  uncertain c in [1, 2]\n  \
         state x\n  input u\n  output x\n  der x = a * b * c * x + u\n  \
         operating point { x = 0, u = 0 }\n}\ndesign { track x order 1 }\n\
         scenario s {\n  duration 1 s  step 1 ms\n  reference x = step(1)\n  run grid 50\n}\n",
    )
    .unwrap();
    let path = spec.to_str().unwrap();
    for args in [
        &["check", path][..],
        &["compile", path],
        &["simulate", path],
    ] {
        let start = std::time::Instant::now();
        let out = robc(args);
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        let err = text(&out.stderr);
        // 125,000 runs: more runs than the simulator takes (E0505) and, at 1001 samples
        // each, more samples in all runs than the limit (E0006); check says the latter.
        assert!(
            err.contains("error[E0006]") && err.contains("125000 runs of 1001 samples"),
            "{err}"
        );
        assert!(!err.contains("designed gains"), "{err}");
        assert!(start.elapsed().as_secs() < 10, "{args:?}");
    }
}

/// Issue 18 item 11: `--emit plots` writes files only into a directory it is given.
#[test]
fn compile_emit_plots_needs_an_output_directory() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli-plots-no-dir");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let spec = std::fs::canonicalize("examples/f16.rt").unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_robc"))
        .args(["compile", spec.to_str().unwrap(), "--emit", "plots"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("give an output directory with -o"));
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        0,
        "nothing written"
    );
}

/// Issue 18 item 4: a constant whose exact value f64 cannot hold (1e300 * 1e300) designs
/// exactly, but the simulator and the generated code refuse it with E0306 naming it, and
/// nothing is written (it was emitted as `f64::INFINITY` before).
#[test]
fn a_constant_outside_f64_is_refused_before_anything_is_written() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli-big-constant");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let spec = dir.join("m.rt");
    std::fs::write(
        &spec,
        "model m {\n  const big = 1e300 * 1e300\n  uncertain q in [1, 2]\n  state x\n  state v\n  \
         input u\n  output x\n  der x = v\n  der v = -q * x - v + u + 0 * big * x\n  \
         operating point { x = 0, v = 0, u = 0 }\n}\ndesign { track x order 1 }\n\
         scenario s { duration 1 s  reference x = step(1) }\n",
    )
    .unwrap();
    let path = spec.to_str().unwrap();
    let out_dir = dir.join("out");
    let csv = dir.join("m.csv");
    for args in [
        &[
            "compile",
            path,
            "--emit",
            "rust",
            "-o",
            out_dir.to_str().unwrap(),
        ][..],
        &["simulate", path, "--csv", csv.to_str().unwrap()],
    ] {
        let out = robc(args);
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        let err = text(&out.stderr);
        assert!(err.contains("error[E0306]: constant `big`"), "{err}");
    }
    assert!(!out_dir.exists() && !csv.exists());
}

/// The CSV streams into a temporary next to `--csv` while the runs are computed (issue 14
/// item 3): when a run fails, the old file stays as it was and no temporary is left; on
/// stdout the rows of the runs before the failure have already gone out.
#[test]
fn a_failed_run_leaves_the_previous_csv_and_no_temporary() {
    let dir = std::env::temp_dir().join(format!("robc-sim-stream-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let spec = dir.join("unstable.rt");
    // k = 3 makes the loop with these gains unstable: the second run diverges (E0501).
    std::fs::write(
        &spec,
        "model unstable {\n  uncertain k in [1, 3]\n  state x\n  input u\n  output x\n  \
         A = [[k]]\n  b = [1]\n}\ndesign { track x order 1 }\n\
         scenario s { duration 10 s  step 1 ms  reference x = step(1)  run k at min, max }\n",
    )
    .unwrap();
    let csv = dir.join("out.csv");
    std::fs::write(&csv, "the previous, good file\n").unwrap();
    let spec_arg = spec.to_str().unwrap();
    let out = robc(&[
        "simulate",
        spec_arg,
        "--gains=1,1",
        "--csv",
        csv.to_str().unwrap(),
        "--plot",
        dir.join("out.svg").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("E0501"), "{}", text(&out.stderr));
    assert_eq!(
        std::fs::read_to_string(&csv).unwrap(),
        "the previous, good file\n"
    );
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["out.csv", "unstable.rt"]);
    // On stdout: the header and the first run's 10,001 rows, then part of the second's.
    let out = robc(&["simulate", spec_arg, "--gains=1,1"]);
    assert_eq!(out.status.code(), Some(1));
    let rows = text(&out.stdout).lines().count();
    assert!(rows > 1 + 10_001 && rows < 1 + 2 * 10_001, "{rows}");
    std::fs::remove_dir_all(&dir).ok();
}

/// `--csv` may name a device: /dev/null stays /dev/null (robc writes through it rather than
/// renaming a plain file over it), and a device that refuses the bytes (/dev/full) is a
/// usage error naming it, not "wrote /dev/full".
#[cfg(target_os = "linux")]
#[test]
fn a_device_as_csv_is_written_to_not_replaced() {
    use std::os::unix::fs::FileTypeExt;
    let to = |device: &str| {
        let out = robc(&[
            "simulate",
            "examples/f16.rt",
            "--gains",
            GAINS,
            "--csv",
            device,
        ]);
        let kind = std::fs::metadata(device).unwrap().file_type();
        assert!(kind.is_char_device(), "{device} was replaced");
        (out.status.code(), text(&out.stderr))
    };
    let (code, err) = to("/dev/null");
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("wrote /dev/null"), "{err}");
    if std::path::Path::new("/dev/full").exists() {
        let (code, err) = to("/dev/full");
        assert_eq!(code, Some(2), "{err}");
        assert!(
            err.contains("cannot write `/dev/full`: No space left"),
            "{err}"
        );
        assert!(!err.contains("wrote"), "{err}");
    }
}
