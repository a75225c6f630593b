//! The JSON contract between robc-wasm and the playground page, checked natively (the same
//! Rust runs in the browser): every embedded example compiles, errors carry editor
//! positions, every slot the page reads is present, simulation requests are answered.

use robc::diag::Severity;
use robc_wasm::{compile, compile_result, examples_list, simulate_result};
use std::path::Path;

/// The paper's F-16 example (examples/f16.rt) as embedded.
fn f16_source() -> &'static str {
    examples_list()
        .iter()
        .find(|(n, _, _)| *n == "f16")
        .map(|(_, _, s)| *s)
        .expect("the f16 example is embedded")
}

fn examples_dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("examples")
}

#[test]
fn every_examples_file_is_embedded_in_file_name_order() {
    let mut on_disk: Vec<String> = std::fs::read_dir(examples_dir())
        .expect("examples/ exists")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|f| f.ends_with(".rt"))
        .collect();
    on_disk.sort();
    let embedded: Vec<&str> = examples_list().iter().map(|(_, file, _)| *file).collect();
    assert_eq!(embedded, on_disk);
    for (name, file, source) in examples_list() {
        assert_eq!(format!("{name}.rt"), *file);
        let disk =
            std::fs::read_to_string(examples_dir().join(file)).expect("listed file is readable");
        assert_eq!(*source, disk, "{file} is embedded verbatim");
    }
}

#[test]
fn every_example_compiles_without_errors_and_is_summarised() {
    assert!(!examples_list().is_empty());
    for (name, file, source) in examples_list() {
        let r = compile_result(source);
        assert!(r.ok, "{file}:\n{}", r.rendered);
        assert!(
            r.diagnostics.iter().all(|d| d.severity != Severity::Error),
            "{file}"
        );
        assert_eq!(r.stages.first(), Some(&"check"), "{file}");
        let model = r
            .model
            .unwrap_or_else(|| panic!("{file}: a checked spec has a model summary"));
        assert!(!model.states.is_empty(), "{name}");
        assert_eq!(
            model.augmented_order,
            model.states.len() + model.order as usize
        );
        for p in &model.params {
            assert!(
                p.min < p.max && p.min <= p.nominal && p.nominal <= p.max,
                "{name}: {}",
                p.name
            );
        }
    }
}

#[test]
fn the_f16_summary_has_the_paper_s_box_and_order() {
    let f16 = f16_source();
    let m = compile_result(f16).model.expect("f16 checks");
    let names: Vec<&str> = m.states.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["alpha", "q", "de"]);
    assert_eq!(m.params.len(), 1);
    assert_eq!((m.params[0].min, m.params[0].max), (1.5, 6.0));
    assert_eq!((m.order, m.augmented_order), (1, 4));
    assert!(m.t_given);
}

#[test]
fn an_introduced_error_is_located_at_its_line_in_every_unit() {
    let f16 = f16_source();
    let lines: Vec<&str> = f16.lines().collect();
    let at = lines
        .iter()
        .position(|l| l.trim_start().starts_with("model"))
        .expect("a model line");
    // Non-ASCII before the error checks that the editor offset counts UTF-16 units.
    let mut broken: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    broken.insert(at + 1, "    // δ𝛼 comment before the error".into());
    broken.insert(at + 2, "    const @@ = 1".into());
    let source = broken.join("\n");
    let r = compile_result(&source);
    assert!(!r.ok);
    let d = r
        .diagnostics
        .iter()
        .find(|d| d.severity == Severity::Error)
        .expect("an error");
    let label = d
        .labels
        .iter()
        .find(|l| l.primary)
        .expect("a primary label");
    assert_eq!(label.start_pos.line, at + 3, "{}", r.rendered);
    let byte = label.start as usize;
    assert_eq!(label.start_pos.offset, byte);
    assert_eq!(label.start_pos.utf16, source[..byte].encode_utf16().count());
    assert!(
        r.rendered.contains(d.code),
        "the rendered text names the code"
    );
    assert!(!d.title.is_empty(), "the code is registered");
    assert_eq!(d.file, robc_wasm::FILE_NAME);
}

#[test]
fn the_json_has_every_slot_the_page_reads() {
    let json: serde_json::Value = serde_json::from_str(&compile("garbage")).expect("valid JSON");
    for key in [
        "robc_version",
        "ok",
        "stages",
        "pending_stages",
        "diagnostics",
        "rendered",
        "model",
        "derivation",
        "eps_regions",
        "gains",
        "verification",
        "generated",
    ] {
        assert!(json.get(key).is_some(), "missing {key}");
    }
    assert_eq!(json["ok"], false);
    assert!(
        json["diagnostics"]
            .as_array()
            .is_some_and(|d| !d.is_empty())
    );
}

#[test]
fn simulate_names_the_scenarios_when_asked_for_an_unknown_one() {
    let f16 = f16_source();
    let r = simulate_result(f16, "no_such_scenario");
    assert!(!r.ok);
    let error = r.error.expect("an error");
    assert!(error.contains("no_such_scenario"), "{error}");
    let first = simulate_result(f16, "");
    assert!(
        first.scenario.is_some(),
        "the first scenario is used by default"
    );
}

#[test]
fn simulate_reports_source_errors_as_diagnostics() {
    let r = simulate_result("model {", "");
    assert!(!r.ok && !r.diagnostics.is_empty() && r.runs.is_empty());
}

/// The paper's gains for the F-16 (method.md section 7): the conversion is checked on a
/// real simulation, independently of whether the synthesis is wired in.
const F16_PAPER_GAINS: [f64; 4] = [4450.0, 2250.0, 0.0, -300.0];

#[test]
fn f16_traces_become_panels_with_the_output_its_reference_and_the_fault() {
    let f16 = f16_source();
    let spec = robc::check(f16).expect("f16 checks");
    let scenario = spec.scenarios.first().expect("f16 has a scenario");
    let runs = robc_wasm::simulate_spec(&spec, scenario, &F16_PAPER_GAINS)
        .expect("the paper's loop simulates");
    let direct = robc::sim::simulate(
        &spec,
        &F16_PAPER_GAINS,
        scenario,
        &Default::default(),
        &mut |_| {},
    )
    .expect("the paper's loop simulates");
    assert_eq!(runs.len(), direct.runs.len());
    let out_state = direct
        .output_state
        .expect("f16's output is the state alpha");
    for (run, raw) in runs.iter().zip(&direct.runs) {
        assert!(run.t.len() <= robc_wasm::schema::MAX_SAMPLES && run.samples == raw.t.len());
        assert_eq!(run.t.first(), raw.t.first());
        assert_eq!(run.t.last(), raw.t.last(), "the last sample is kept");
        assert_eq!(run.params.len(), spec.model.params.len());
        let panel = |p: &str| {
            run.signals
                .iter()
                .filter(|s| s.panel == p)
                .collect::<Vec<_>>()
        };
        let out = panel(&spec.model.output.name);
        assert_eq!(out.len(), 2, "the output and its reference share a panel");
        assert_eq!(out[1].style, Some("reference"));
        // The output series (e + y_r) is the state alpha wherever a sample was kept.
        let stride_ok = run.t.iter().zip(&out[0].values).all(|(t, y)| {
            let k = raw
                .t
                .iter()
                .position(|x| x == t)
                .expect("kept samples are samples");
            (y - raw.states[out_state][k]).abs() <= 1e-12
        });
        assert!(stride_ok, "{}", run.label);
        assert!(
            !panel("efficiency").is_empty(),
            "the elevator fault is plotted"
        );
        for d in &spec.model.disturbances {
            assert_eq!(panel(&d.name).len(), 1, "{} acts in the scenario", d.name);
        }
        for s in &run.signals {
            assert_eq!(s.values.len(), run.t.len(), "{}", s.name);
            assert!(s.values.iter().all(|v| v.is_finite()), "{}", s.name);
        }
    }
}

#[test]
fn every_example_shows_a_star_star_with_its_structural_zeros() {
    for (name, _, source) in examples_list() {
        let r = compile_result(source);
        let model = r.model.as_ref().expect("checks");
        let d = r
            .derivation
            .as_ref()
            .unwrap_or_else(|| panic!("{name}: {}", r.rendered));
        let a = &d.a_star_star;
        let nn = model.augmented_order + 1;
        assert_eq!((a.row_labels.len(), a.col_labels.len()), (nn, nn), "{name}");
        for m in [Some(&a.entries), a.numeric.as_ref()].into_iter().flatten() {
            assert_eq!(m.len(), nn);
            // det(sI - A~) is monic and adj(sI - A~) b~ has degree <= N - 1 (method.md 3).
            assert_eq!(m[0][0], "1", "{name}");
            assert!(m[0][1..].iter().all(|x| x == "0"), "{name}: {:?}", m[0]);
            // det(sI - A~) = s^r det(sI - A): its last r coefficients vanish.
            for row in &m[nn - model.order as usize..] {
                assert_eq!(row[0], "0", "{name}");
            }
        }
    }
}

#[test]
fn f16_numeric_a_star_star_prints_the_figures_of_method_md() {
    let f16 = f16_source();
    let d = compile_result(f16).derivation.expect("f16 derives");
    let m = d.a_star_star.numeric.expect("numeric form");
    // method.md section 7: rows s^4 .. s^0, columns 1, f_1 .. f_4.
    assert_eq!(m[1][0], "0.27197*CLa + 20.5031");
    assert_eq!(m[1][4], "-20");
    assert_eq!(m[2][2], "2.99167");
    assert_eq!(m[2][3], "482.804");
    assert_eq!(m[3][1], "2.99167");
    assert_eq!(m[3][2], "479.272");
    assert_eq!(m[4][1], "479.272");
    assert_eq!(d.a_star_star.col_labels[1], "f1 (int e)");
    assert_eq!(d.a_star_star.col_labels[2], "f2 (alpha)");
}

#[test]
fn f16_design_view_has_the_papers_gains_regions_and_a_certificate() {
    let r = compile_result(f16_source());
    assert!(r.ok, "{}", r.rendered);
    assert_eq!(
        r.stages,
        [
            "check", "derive", "synth", "verify", "sampled", "limits", "codegen"
        ]
    );
    let generated = r.generated.expect("generated code");
    assert!(generated.iter().any(|f| f.code.contains("pub const GAINS")));
    let g = r.gains.expect("gains");
    // method.md section 7: f = [4450, 2250, 0, -300].
    for (got, want) in g.values.iter().zip([4450.0, 2250.0, 0.0, -300.0]) {
        assert!(
            (got - want).abs() <= 1e-9 * want.abs().max(1.0),
            "{:?}",
            g.values
        );
    }
    assert_eq!(g.labels, ["int e", "alpha", "q", "de"]);
    let eps = r.eps_regions.expect("eps regions");
    assert_eq!(eps.len(), 3);
    assert_eq!(eps[0].intervals.len(), 1);
    assert_eq!(eps[0].intervals[0].hi, None, "step 1 is (0, inf)");
    assert!(
        eps[1].text.contains("0.124639") && eps[1].text.contains("1.15601"),
        "{}",
        eps[1].text
    );
    assert!(eps[2].text.contains("0.0004464"), "{}", eps[2].text);
    assert_eq!(
        eps.iter().map(|e| e.chosen).collect::<Vec<_>>(),
        [Some(0.9), Some(0.12), Some(0.0004)]
    );
    let v = r.verification.expect("verification");
    assert_eq!(v.status, "certified", "{}", v.summary);
    let t = r.derivation.expect("derivation").t.expect("T");
    assert_eq!(
        t.entries[1],
        ["0", "-1", "1", "1", "1"],
        "the paper's T, rows as printed"
    );
}

#[test]
fn every_example_is_designed_and_verified_or_says_why() {
    for (name, _, source) in examples_list() {
        let r = compile_result(source);
        assert!(r.ok, "{name}: {}", r.rendered);
        let v = r
            .verification
            .unwrap_or_else(|| panic!("{name}: no verification"));
        let g = r.gains.expect("gains");
        assert_eq!(
            g.values.len(),
            r.model.as_ref().expect("model").augmented_order,
            "{name}"
        );
        assert_eq!(v.status, "certified", "{name}: {}", v.summary);
    }
}

#[test]
fn simulate_uses_the_design_s_gains() {
    let r = simulate_result(f16_source(), "");
    assert!(r.ok, "{:?} {}", r.error, r.rendered);
    assert_eq!(r.runs.len(), 3, "run CLa at min, nominal, max");
}

/// Issue 12 item 1: the playground designs exactly what `robc compile` designs, actuator
/// limits included (same pipeline, same options): the same bits for every example.
#[test]
fn every_example_gets_the_gains_robc_compile_gives() {
    for (name, file, source) in examples_list() {
        let r = compile_result(source);
        let playground: Vec<u64> = r
            .gains
            .unwrap_or_else(|| panic!("{name}: no gains"))
            .values
            .iter()
            .map(|g| g.to_bits())
            .collect();
        let cli = robc::compile(file, source).unwrap_or_else(|d| panic!("{name}: {d:?}"));
        let cli: Vec<u64> = cli.design.gains.iter().map(|g| g.to_bits()).collect();
        assert_eq!(playground, cli, "{name}");
    }
}
