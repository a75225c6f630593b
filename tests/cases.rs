//! Error cases: every `tests/cases/**.rt` states its expected outcome in its first line
//! (`// expect: ok` or `// expect: error E0103 [E0201 ...]`) and may name the command it
//! runs in its second (`// run: check`, the default; `// run: compile`, every stage through
//! code generation; `// run: simulate`, the designed gains on the first scenario, streamed);
//! the rendered diagnostics (or what an `ok` run produced) are insta snapshots. A case can
//! also run the `robc` binary itself (`// run: robc ARGS`, `{spec}` standing for the case's
//! file): the case is copied into a fresh directory (under the name of an optional third
//! line `// as: NAME`) and robc runs there; the snapshot holds its exit code, stdout, stderr
//! and the directory's files afterwards, for what only the command line does (which files it
//! writes and refuses to write, one JSON document on stdout). Every case
//! runs in-process under a watchdog, so a case that would hang fails instead (issue 14:
//! "a test that would hang runs under a watchdog"). Also checks that every code from E0001
//! to E0599 has a case, or an exemption that says why none can trigger it.

#[path = "support/watchdog.rs"]
mod watchdog;
use watchdog::within;

use robc::diag::Diagnostics;
use std::collections::BTreeSet;
use std::path::Path;

/// How long one case may take. Generous for a debug build on a loaded machine: every case
/// finishes in a few seconds; a regression that hangs (issue 14 items 1 and 4) fails here.
const WATCHDOG_SECS: u64 = 120;

/// The command a case runs.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Command {
    Check,
    Compile,
    Simulate,
    /// The binary with these arguments.
    Robc(Vec<String>),
}

/// The command of a case, from its optional second line `// run: COMMAND`.
fn command(source: &[u8], path: &Path) -> Command {
    let second = source.split(|&b| b == b'\n').nth(1).unwrap_or_default();
    let second = String::from_utf8_lossy(second);
    let Some(rest) = second.strip_prefix("// run:") else {
        return Command::Check;
    };
    match rest.trim() {
        "check" => Command::Check,
        "compile" => Command::Compile,
        "simulate" => Command::Simulate,
        other => match other.strip_prefix("robc ") {
            Some(args) => Command::Robc(args.split_whitespace().map(str::to_string).collect()),
            None => panic!(
                "{}: `// run: {other}`: expected check, compile, simulate or robc ARGS",
                path.display()
            ),
        },
    }
}

/// The watchdog turns a hang into a failure rather than waiting for it.
#[test]
#[should_panic(expected = "no answer within 1 s")]
fn the_watchdog_fails_a_case_that_hangs() {
    within("hang.rt", 1, || {
        std::thread::sleep(std::time::Duration::from_secs(30))
    });
}

/// What a case produced: the source its diagnostics are rendered against, and the text of
/// an `ok` run or the diagnostics.
type Ran = (String, Result<String, Diagnostics>);

/// `robc check`: the front end only.
fn run_check(bytes: &[u8]) -> Ran {
    let (source, result) = robc::check_bytes(bytes);
    (source, result.map(|_| "ok\n".to_string()))
}

/// The designed, certified spec through every stage up to `until`, or its diagnostics.
fn pipeline(name: &str, bytes: &[u8], until: robc::pipeline::Stage) -> robc::pipeline::Outcome {
    robc::pipeline::run_bytes(name, bytes, &robc::pipeline::Options::until(until))
}

/// `robc compile --emit rust`: every stage through code generation. An `ok` run shows what
/// the reported points and outputs are: the worst-case point of the certificate (which must
/// lie in Q as the spec states it, issue 14 item 12), each limited scenario's verdict and
/// the generated files (whose paths must differ, item 8).
fn run_compile(name: &str, bytes: &[u8]) -> Ran {
    use std::fmt::Write;
    let outcome = pipeline(name, bytes, robc::pipeline::Stage::Generate);
    let source = outcome.source.clone();
    if !outcome.is_ok() || !outcome.diagnostics.is_empty() {
        return (source, Err(outcome.diagnostics));
    }
    let mut text = "ok\n".to_string();
    if let (Some(spec), Some(c)) = (&outcome.spec, &outcome.certificate) {
        for (p, q) in spec.model.params.iter().zip(&c.worst_at) {
            let f = |v: &robc::cas::Rational| v.to_f64();
            let (lo, hi) = (f(&p.min), f(&p.max));
            assert!(
                (lo..=hi).contains(q),
                "{name}: worst_at {q} outside [{lo}, {hi}]"
            );
        }
        let _ = writeln!(text, "worst case at {:?}", c.worst_at);
    }
    for sl in outcome.limits.iter().flatten() {
        let verdict = if sl.within() { "within" } else { "violated" };
        let _ = writeln!(
            text,
            "scenario {}: {} runs against its limits, {verdict}",
            sl.scenario,
            sl.checks.len()
        );
    }
    if let Some(g) = &outcome.generated {
        let paths: Vec<&str> = g.files.iter().map(|f| f.path.as_str()).collect();
        let distinct: BTreeSet<&str> = paths.iter().copied().collect();
        assert_eq!(
            distinct.len(),
            paths.len(),
            "{name}: one path twice: {paths:?}"
        );
        let _ = writeln!(text, "generated: {}", paths.join(", "));
    }
    (source, Ok(text))
}

/// Counts the rows streamed and keeps none.
struct Count(usize);

impl robc::sim::Sink for Count {
    fn begin_run(&mut self, _run: &robc::sim::RunStart<'_>) -> std::io::Result<()> {
        Ok(())
    }
    fn row(&mut self, _row: &robc::sim::Row<'_>) -> std::io::Result<()> {
        self.0 += 1;
        Ok(())
    }
}

/// `robc simulate`: the designed gains on the first scenario, streamed into a row counter
/// and the plots' keeper as `robc simulate --plot` does; an `ok` run shows the rows and the
/// most points the plots kept for one line (bounded whatever the duration, issue 14 item 3).
fn run_simulate(name: &str, bytes: &[u8]) -> Ran {
    let outcome = pipeline(name, bytes, robc::pipeline::Stage::Limits);
    let source = outcome.source.clone();
    if !outcome.diagnostics.is_empty() {
        return (source, Err(outcome.diagnostics));
    }
    let c = match outcome.compilation() {
        Ok(c) => c,
        Err(d) => return (source, Err(d)),
    };
    let Some(scenario) = c.spec.scenarios.first() else {
        panic!("{name}: `// run: simulate` needs a scenario");
    };
    let options = robc::sim::SimOptions::default();
    let mut keeper = robc::sim::plot::Keeper::new(&robc::sim::outline(&c.spec, scenario, &options));
    let mut count = Count(0);
    let result = robc::sim::simulate_into(
        &c.spec,
        &c.design.gains,
        scenario,
        &options,
        &mut |_| {},
        &mut robc::sim::Tee(&mut count, &mut keeper),
    );
    match result {
        Ok(runs) => {
            let most = keeper.max_line_points();
            assert!(most <= robc::sim::plot::MAX_POINTS + 1, "{name}: {most}");
            let text = format!(
                "ok\nscenario {}: {} runs, {} rows streamed, at most {most} points kept per plotted line\n",
                scenario.name,
                runs.len(),
                count.0
            );
            (source, Ok(text))
        }
        Err(robc::sim::SimError::Diagnostics(d)) => (source, Err(d)),
        Err(robc::sim::SimError::Io(e)) => panic!("{name}: counting cannot fail: {e}"),
    }
}

/// `robc ARGS` in a fresh directory holding the case as `file`: the exit code, stdout,
/// stderr and the files left in the directory (the spec marked as changed or not), and
/// whether it succeeded. With `--message-format json`, stdout must be exactly one JSON
/// document (issue 14 item 7); no temporary file may be left behind (item 6).
fn run_robc(name: &str, bytes: &[u8], file: &str, args: &[String]) -> (String, bool) {
    use std::fmt::Write;
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("cases")
        .join(name.replace(['/', '.'], "_"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(file), bytes).unwrap();
    let args: Vec<String> = args.iter().map(|a| a.replace("{spec}", file)).collect();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_robc"))
        .args(&args)
        .current_dir(&dir)
        .env_remove("NO_COLOR")
        .output()
        .expect("run robc");
    // The directory differs between machines: `$DIR` in the snapshot.
    let here = |b: &[u8]| {
        let mut t = String::from_utf8_lossy(b).into_owned();
        for d in [dir.canonicalize().unwrap(), dir.clone()] {
            t = t.replace(d.to_str().unwrap(), "$DIR");
        }
        t
    };
    let (stdout, stderr) = (here(&out.stdout), here(&out.stderr));
    if args
        .windows(2)
        .any(|w| w[0] == "--message-format" && w[1] == "json")
    {
        let documents = serde_json::Deserializer::from_str(&stdout)
            .into_iter::<serde_json::Value>()
            .collect::<Result<Vec<_>, _>>()
            .unwrap_or_else(|e| panic!("{name}: stdout is not JSON ({e}):\n{stdout}"));
        assert_eq!(
            documents.len(),
            1,
            "{name}: stdout holds {} JSON documents",
            documents.len()
        );
    }
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    for f in &files {
        assert!(
            !f.ends_with(".tmp"),
            "{name}: a temporary file is left: {f}"
        );
    }
    let listed: Vec<String> = files
        .iter()
        .map(|f| {
            if f == file {
                let same = std::fs::read(dir.join(f)).unwrap() == bytes;
                format!(
                    "{f} (the spec, {})",
                    if same { "unchanged" } else { "CHANGED" }
                )
            } else {
                f.clone()
            }
        })
        .collect();
    let mut text = format!(
        "$ robc {}\nexit: {}\n",
        args.join(" "),
        out.status.code().unwrap_or(-1)
    );
    let _ = write!(text, "--- stdout\n{stdout}--- stderr\n{stderr}--- files\n");
    for f in listed {
        let _ = writeln!(text, "{f}");
    }
    (text, out.status.success())
}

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
        let run = command(&bytes, path);
        if let Command::Robc(args) = &run {
            let file = bytes
                .split(|&b| b == b'\n')
                .nth(2)
                .and_then(|l| {
                    String::from_utf8_lossy(l)
                        .strip_prefix("// as:")
                        .map(|n| n.trim().to_string())
                })
                .unwrap_or_else(|| path.file_name().unwrap().to_string_lossy().into_owned());
            let (text, success) = within(&name, WATCHDOG_SECS, {
                let (name, args) = (name.clone(), args.clone());
                move || run_robc(&name, &bytes, &file, &args)
            });
            if expected.is_empty() {
                assert!(success, "{name}: expected ok, got\n{text}");
            } else {
                assert!(
                    !success,
                    "{name}: expected {expected:?}, but it passes\n{text}"
                );
                for code in &expected {
                    let plain = format!("[{code}]");
                    let json = format!("\"code\": \"{code}\"");
                    assert!(
                        text.contains(&plain) || text.contains(&json),
                        "{name}: expected {code}, got\n{text}"
                    );
                }
            }
            insta::assert_snapshot!(text);
            return;
        }
        let (source, result) = within(&name, WATCHDOG_SECS, {
            let name = name.clone();
            move || match run {
                Command::Check => run_check(&bytes),
                Command::Compile => run_compile(&name, &bytes),
                Command::Simulate => run_simulate(&name, &bytes),
                Command::Robc(_) => unreachable!("run above"),
            }
        });
        let rendered = match &result {
            Ok(text) => {
                assert!(
                    expected.is_empty(),
                    "{name}: expected {expected:?}, but it passes"
                );
                text.clone()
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

/// Codes from E0001 to E0599 that no case can trigger, each with why and the test elsewhere
/// that covers it (or "no test" where none does). Every other registered code in that range
/// must appear in some case's `// expect:` line.
const EXEMPT: &[(&str, &str, &str)] = &[
    (
        "E0002",
        "a file over the size limit: a case that large is not kept in the repository",
        "tests/limits.rs: file_too_large",
    ),
    (
        "E0304",
        "the front end refuses an input (or a let binding) in the output map first (E0103), \
         so derivation never sees an output that depends on the input",
        "no test; the front end's refusal: tests/cases/names/output_not_state.rt",
    ),
    (
        "E0402",
        "the front end checks the shape of a T given in the spec first (E0214); E0402 guards \
         synthesis called on a hand-built spec",
        "no test; the front end's refusal: tests/cases/model/t_shape.rt",
    ),
    (
        "E0407",
        "an empty eps region needs an earlier eps at the very edge of its region, closer than \
         the decimal eps a spec can state resolves (the F-16's eps_2 at 0.124639780005 still \
         leaves eps_3 the region (0, 1.3e-10), an E0406)",
        "no test",
    ),
    (
        "E0410",
        "the synthesis's work budget is about 20 s of a release build; a spec that spends it \
         takes minutes in the debug build the cases run in",
        "src/synth/tests.rs: a_spent_work_budget_is_a_coded_error_naming_the_stage, and \
         scripts/resource-test.sh (tests/data/every_limit.rt, release build)",
    ),
    (
        "E0504",
        "a failure of the SVG plot backend (an I/O error or a backend bug), not of a spec",
        "no test",
    ),
];

/// The codes named in the `// expect:` lines of every case.
fn codes_with_a_case() -> BTreeSet<String> {
    let mut covered = BTreeSet::new();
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
    covered
}

/// Issue 15 item 6: every code from E0001 to E0599 (front end, derivation, synthesis,
/// verification, simulation) has a case, or is exempt with its reason; an exempt code
/// must be registered and must not have a case (then the exemption is stale).
#[test]
fn every_code_from_e00xx_to_e05xx_has_a_case() {
    let in_range = |c: &str| c.starts_with("E0") && c[2..3] <= *"5";
    let covered = codes_with_a_case();
    let registered: BTreeSet<&str> = robc::diag::codes::REGISTRY
        .iter()
        .map(|c| c.code)
        .filter(|c| in_range(c))
        .collect();
    assert!(registered.contains("E0001") && registered.contains("E0501"));
    for (code, why, covered_by) in EXEMPT {
        assert!(
            registered.contains(code),
            "{code} is exempt but not registered"
        );
        assert!(!why.is_empty() && !covered_by.is_empty(), "{code}");
        assert!(
            !covered.contains(*code),
            "{code} is exempt but has a case: remove it from EXEMPT"
        );
    }
    for code in &covered {
        assert!(
            robc::diag::codes::lookup(code).is_some(),
            "a case expects {code}, which is not registered"
        );
    }
    let missing: Vec<&str> = registered
        .iter()
        .copied()
        .filter(|c| !covered.contains(*c) && !EXEMPT.iter().any(|(e, _, _)| e == c))
        .collect();
    assert!(missing.is_empty(), "codes without a case: {missing:?}");
}
