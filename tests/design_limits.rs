//! Issue 5 item 3: the default (optimised) eps choice respects the scenarios' actuator
//! limits, explicit eps are kept and checked, and a spec whose limits no design meets gets a
//! clearly reported violation (compile succeeds: the stability certificate still holds).

fn compile(src: &str) -> robc::Compilation {
    robc::compile("limits.rt", src).expect("compiles")
}

/// Peaks of every run, simulated here at the default (full) accuracy with the limits
/// removed, independently of the Compilation's own check.
fn peaks(c: &robc::Compilation) -> Vec<robc::sim::limits::LimitCheck> {
    let scenario = &c.spec.scenarios[0];
    robc::sim::limits::check(
        &c.spec,
        &c.design.gains,
        scenario,
        &robc::sim::SimOptions::default(),
    )
    .expect("simulates")
}

#[test]
fn f16_auto_design_stays_within_the_paper_limits() {
    let src = std::fs::read_to_string("examples/f16_auto.rt").unwrap();
    let c = compile(&src);
    let checks = peaks(&c);
    let runs: Vec<&str> = checks.iter().map(|k| k.run.as_str()).collect();
    assert_eq!(runs, ["CLa=1.5", "CLa=3.5", "CLa=6"]);
    for k in &checks {
        assert!(k.peak.to_degrees() < 25.0, "{k:?}");
        assert!(k.peak_rate.to_degrees() < 60.0, "{k:?}");
    }
    // Still the issue 4 targets: decay rate at least 1 and no gain above the paper's 4450.
    assert!(c.certificate.certified);
    assert!(c.design.margin <= -1.0, "{}", c.design.margin);
    assert!(c.design.gains.iter().all(|g| g.abs() <= 4450.0));
    // The rule says it used the limits, and the report and JSON say the runs are within.
    assert!(
        c.design
            .steps
            .iter()
            .all(|s| s.rule.describe().contains("actuator limits"))
    );
    let text = robc::report::text(&c);
    assert!(
        text.contains("scenario paper: every run stays within its limits"),
        "{text}"
    );
    assert_eq!(text.matches("(limit 0.4363 rad = 25 deg)").count(), 3);
    let json = robc::report::json(&c);
    assert_eq!(json["limits"][0]["scenario"], "paper");
    assert_eq!(json["limits"][0]["within"], true);
    assert_eq!(json["limits"][0]["runs"].as_array().unwrap().len(), 3);
}

#[test]
fn without_the_limits_the_optimiser_would_exceed_the_rate_limit() {
    // The same spec with the rate limit removed: the unconstrained optimum moves the
    // elevator faster than 60 deg/s at some run, so the limit above really shaped the design.
    let src = std::fs::read_to_string("examples/f16_auto.rt")
        .unwrap()
        .replace(" rate 60 deg/s", "");
    let c = compile(&src);
    let fastest = peaks(&c)
        .iter()
        .map(|k| k.peak_rate.to_degrees())
        .fold(0.0, f64::max);
    assert!(fastest > 60.0, "{fastest}");
}

#[test]
fn explicit_eps_are_kept_and_reported_against_the_limits() {
    let src = std::fs::read_to_string("examples/f16.rt").unwrap();
    let c = compile(&src);
    assert_eq!(c.design.gains, [4450.0, 2250.0, 0.0, -300.0]);
    let checks = peaks(&c);
    let within = checks.iter().all(|k| k.within());
    let json = robc::report::json(&c);
    assert_eq!(json["limits"][0]["within"], within);
    let text = robc::report::text(&c);
    assert_eq!(
        text.contains("scenario paper: every run stays within its limits"),
        within
    );
    assert_eq!(text.contains("LIMITS VIOLATED"), !within);
}

#[test]
fn limits_no_design_meets_are_a_reported_violation() {
    // 5 deg/s is far below what tracking the 0.05 rad step through the fault needs.
    let src = std::fs::read_to_string("examples/f16_auto.rt")
        .unwrap()
        .replace("rate 60 deg/s", "rate 5 deg/s");
    let c = compile(&src);
    assert!(c.certificate.certified);
    let checks = peaks(&c);
    assert!(checks.iter().all(|k| k.peak_rate.to_degrees() > 5.0));
    assert!(
        c.design
            .steps
            .iter()
            .all(|s| !s.rule.describe().contains("actuator limits"))
    );
    let text = robc::report::text(&c);
    assert!(text.contains("scenario paper: LIMITS VIOLATED"), "{text}");
    assert_eq!(text.matches("  VIOLATED\n").count(), 3);
    let json = robc::report::json(&c);
    assert_eq!(json["limits"][0]["within"], false);
    assert_eq!(json["limits"][0]["runs"][0]["within"], false);
}
