//! The sampled-data certificate through the pipeline (issue 13 items 1-3): the report and the
//! JSON `sampled` object with and without a declared rate, E0420 for the paper's design at
//! 1 kHz, and a design chosen for the rate when the eps are left to robc.

use robc::verify::sampled::{
    DerivedSampledPlant, Options, SampledProof, Timing, closed_loop_at, max_certified_period,
    spectral_radius,
};

fn source(path: &str) -> String {
    std::fs::read_to_string(path).unwrap()
}

/// examples/f16.rt with `line` added after its epsilons.
fn f16_with(line: &str) -> String {
    let src = source("examples/f16.rt");
    let anchor = "    epsilon = [0.9, 0.12, 0.0004]\n";
    assert!(src.contains(anchor));
    src.replace(anchor, &format!("{anchor}    {line}\n"))
}

#[test]
fn without_a_rate_the_report_says_continuous_time_and_gives_the_largest_period() {
    let c = robc::compile("examples/f16.rt", &source("examples/f16.rt")).unwrap();
    let text = robc::report::text(&c);
    assert!(
        text.contains("certificate above is for continuous time only"),
        "{text}"
    );
    assert!(
        text.contains("largest certified period with no delay: 0.3"),
        "{text}"
    );
    let j = robc::report::json(&c)["sampled"].clone();
    assert_eq!(j["period"], serde_json::Value::Null);
    assert_eq!(j["certified"], serde_json::Value::Null);
    assert_eq!(j["delay"], 0);
    // The independent dense-grid bisection gives 0.33334 ms (method.md section 6a).
    let h = j["max_certified_period"].as_f64().unwrap();
    assert!(h < 3.3334e-4 && h > 0.95 * 3.3334e-4, "{h}");
}

#[test]
fn the_papers_design_at_1_khz_is_e0420_with_the_period_it_needs() {
    let src = f16_with("controller { rate 1 kHz  delay 1 sample }");
    let diags = robc::compile("f16_1khz.rt", &src).unwrap_err();
    let e = diags.iter().find(|d| d.code == "E0420").expect("E0420");
    let text = robc::diag::render::plain("f16_1khz.rt", &src, &diags);
    assert!(
        text.contains("the design is not certified at the controller's sample rate"),
        "{text}"
    );
    assert!(
        text.contains("NOT certified: the sampled-data loop diverges"),
        "{text}"
    );
    assert!(
        text.contains("largest certified period with a one-sample delay: 0.165"),
        "{text}"
    );
    assert!(
        e.help
            .as_deref()
            .is_some_and(|h| h.contains("`rate 10 kHz`")),
        "{text}"
    );
}

#[test]
fn the_papers_design_at_10_khz_is_certified_and_reported() {
    let src = f16_with("controller { period 0.1 ms  delay 1 sample }");
    let c = robc::compile("f16_10khz.rt", &src).unwrap();
    assert!(c.sampled.certified);
    let text = robc::report::text(&c);
    assert!(
        text.contains("sampled at 0.1 ms (10 kHz), a one-sample delay:"),
        "{text}"
    );
    assert!(text.contains("certified: the sampled-data loop"), "{text}");
    let j = robc::report::json(&c)["sampled"].clone();
    assert_eq!(j["period"].as_f64(), Some(1e-4));
    assert_eq!(j["delay"], 1);
    assert_eq!(j["certified"], true);
    let rho = j["worst_spectral_radius"].as_f64().unwrap();
    assert!(rho < 1.0 && rho > 0.999, "{rho}");
    assert!(j["worst_at"]["CLa"].is_number(), "{j}");
    let h = j["max_certified_period"].as_f64().unwrap();
    assert!(h < 1.6693e-4 && h > 0.95 * 1.6693e-4, "{h}");
    // The generated code carries the timing and the sampled certificate's words.
    let g = robc::generate("f16_10khz.rt", &src).unwrap();
    let module = &g.files[0].contents;
    assert!(
        module.contains("pub const SAMPLE_PERIOD: f64 = 0.0001;"),
        "{module}"
    );
    assert!(module.contains("pub const DELAY_SAMPLES: usize = 1;"));
    assert!(module.contains("Sampled operation: sampled at 0.1 ms"));
}

#[test]
fn the_default_eps_choice_keeps_the_loop_certified_at_the_declared_rate() {
    // tests/codegen_specs/limited_command.rt at 5 Hz with a one-sample delay: the design robc
    // picks without a rate is certified only up to about 176 ms, so the rate must change it.
    let path = "tests/codegen_specs/limited_command.rt";
    let src = source(path);
    let at_100_hz = "rate 100 Hz";
    assert!(src.contains(at_100_hz));
    let free = src.replace(
        src.get(src.find("    controller {").unwrap()..src.find("scenario").unwrap())
            .unwrap(),
        "}
",
    );
    assert!(!free.contains("controller {"), "{free}");
    let unconstrained = robc::compile("free.rt", &free).unwrap();
    // Without a rate the search is for no delay; at 5 Hz with the delay those gains fail.
    let at_5_hz = robc::verify::sampled::Timing {
        period: 0.2,
        delay: 1,
    };
    let free_at_5_hz = robc::verify::sampled::certify(
        &unconstrained.derivation,
        &unconstrained.design.gains,
        Some(at_5_hz),
    );
    assert!(!free_at_5_hz.certified, "{free_at_5_hz:?}");
    assert!(free_at_5_hz.max_certified_period().unwrap() < 0.2);
    let slow = src.replace(at_100_hz, "rate 5 Hz");
    let c = robc::compile("slow.rt", &slow).unwrap();
    assert!(
        c.sampled.certified,
        "{}",
        robc::verify::sampled::report(&c.sampled)
    );
    assert!(c.sampled.max_certified_period().unwrap() >= 0.2);
    assert_ne!(c.design.gains, unconstrained.design.gains);
    // The continuous certificate still holds for the constrained design.
    assert!(c.certificate.certified);
    let text = robc::synth::report(&c.design);
    assert!(
        text.contains("stable at the controller's sample rate"),
        "{text}"
    );
}

/// When the proof just below the screened edge fails (the enclosures of e^(A h) widen with
/// h), the search still reports the longest shorter period it proves, and that period is
/// one where the discrete loop is stable on an independent dense grid of Q. Two-parameter
/// plants, whose proofs near the edge stayed undecided, each with its own scales.
#[test]
fn a_failed_proof_at_the_edge_still_reports_a_shorter_proven_period() {
    for path in ["examples/motor_two_params.rt", "examples/maglev.rt"] {
        let c = robc::compile(path, &source(path)).unwrap();
        let search = &c.sampled.search;
        let h = search.certified.expect("a proven period");
        let edge = search
            .unstable
            .expect("the screen finds an unstable period");
        assert!(h < 0.99 * edge, "{path}: {h} against {edge}");
        let plant = DerivedSampledPlant::new(&c.derivation);
        let q = c.derivation.q_box();
        assert_eq!(q.0.len(), 2, "{path}: two uncertain parameters");
        let timing = Timing {
            period: h,
            delay: 0,
        };
        let steps = 24;
        let mut worst: f64 = 0.0;
        for i in 0..=steps {
            for j in 0..=steps {
                let at: Vec<f64> =
                    q.0.iter()
                        .zip([i, j])
                        .map(|(side, k)| side.lo + (side.hi - side.lo) * k as f64 / steps as f64)
                        .collect();
                let m = closed_loop_at(&plant, c.derivation.r, &c.design.gains, timing, &at);
                worst = worst.max(spectral_radius(&m));
            }
        }
        assert!(worst < 1.0, "{path}: radius {worst} at the proven {h} s");
        // And the report says it is proven rather than "no period is certified".
        let text = robc::report::text(&c);
        assert!(
            text.contains("largest certified period with no delay"),
            "{text}"
        );
    }
}

/// When no period is proven, the report says where the search stopped and why: the
/// shortest period it tried (a hundredth of the screened edge), whose proof stayed
/// undecided within its box budget. The failing proofs of the search are the ones it
/// reports: they are recorded, not re-run. two_mass's three parameters with a budget of 20
/// boxes (at the default budgets its proof at 1 % of the edge holds: see
/// `the_proof_for_short_periods_certifies_two_mass`).
#[test]
fn a_search_that_proves_no_period_says_where_it_stopped() {
    let path = "examples/two_mass.rt";
    let mut c = robc::compile(path, &source(path)).unwrap();
    let plant = DerivedSampledPlant::new(&c.derivation);
    let opts = Options {
        max_boxes: 20,
        ..Options::default()
    };
    let q = c.derivation.q_box();
    c.sampled.search =
        max_certified_period(&plant, c.derivation.r, &c.design.gains, 0, &q, None, &opts);
    let search = &c.sampled.search;
    assert_eq!(search.certified, None, "{path}");
    let edge = search
        .unstable
        .expect("the screen finds an unstable period");
    let Some((h, proof)) = &search.stopped_at else {
        panic!("{path}: the search records where it stopped");
    };
    assert!(
        matches!(proof, SampledProof::Undecided { .. }),
        "{path}: {proof:?}"
    );
    // The last attempt is the first of the fallback's, at 1 % of the stable end, which is
    // below the unstable edge by the bisection's 1e-4.
    assert!((h / edge - 0.01).abs() < 1e-5, "{path}: {h} against {edge}");
    let text = robc::report::text(&c);
    // The report names that period in ms, to 6 significant digits.
    let lead = "no period is certified with no delay: even the proof at ";
    let period: f64 = text
        .split_once(lead)
        .and_then(|(_, rest)| rest.split_once(" ms"))
        .and_then(|(number, _)| number.parse().ok())
        .unwrap_or_else(|| panic!("no period in the report:\n{text}"));
    assert!(
        ((period - h * 1e3) / (h * 1e3)).abs() < 1e-5
            && text.contains("stayed undecided within its budget of boxes"),
        "{period} ms against {h} s:\n{text}"
    );
}

/// Three parameters: the Schur conditions' interval forms at short periods are far wider
/// than the continuous loop's exact coefficients, so two_mass had no certified period at
/// all. The proof for short periods (the continuous coefficients plus h times the enclosed
/// h-derivative) proves one; and the loop is stable there on an independent dense grid.
#[test]
fn the_proof_for_short_periods_certifies_two_mass() {
    let path = "examples/two_mass.rt";
    let c = robc::compile(path, &source(path)).unwrap();
    let search = &c.sampled.search;
    let h = search.certified.expect("a proven period");
    let edge = search.unstable.expect("an unstable period");
    assert!(h >= 0.009 * edge && h < edge, "{h} against {edge}");
    let plant = DerivedSampledPlant::new(&c.derivation);
    let q = c.derivation.q_box();
    let timing = Timing {
        period: h,
        delay: 0,
    };
    let steps = 8;
    for i in 0..=steps {
        for j in 0..=steps {
            for k in 0..=steps {
                let at: Vec<f64> =
                    q.0.iter()
                        .zip([i, j, k])
                        .map(|(side, t)| side.lo + (side.hi - side.lo) * t as f64 / steps as f64)
                        .collect();
                let m = closed_loop_at(&plant, c.derivation.r, &c.design.gains, timing, &at);
                let rho = spectral_radius(&m);
                assert!(rho < 1.0, "{path}: radius {rho} at {at:?}");
            }
        }
    }
}
