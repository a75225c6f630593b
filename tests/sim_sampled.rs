//! Simulation of what flies (issue 13 item 5): with a `controller { rate ... }` the scenarios
//! run the sampled-data loop (the controller stepping every period, its command held and
//! perhaps delayed, the plant integrated continuously in between). The tests compute every
//! figure from the simulated traces: the overshoot and settling time of a saturating step
//! with and without anti-windup, and a design that stays bounded below its largest
//! certified period and diverges just past the first period at which its discrete loop has
//! an eigenvalue outside the unit circle.

use robc::ir::{AntiWindup, Controller, Spec};
use robc::sim::{RunTrace, SimOptions};
use robc::verify::sampled::{DerivedSampledPlant, Timing, closed_loop_at, spectral_radius};

/// A first-order lag whose command saturates on a unit step: the steady state needs
/// u = a = 1 (the run is nominal), the command may reach 1.2, and the integral action asks
/// for far more while the output rises.
const SATURATING: &str = "model lag \"first-order lag with a limited command\" {
    uncertain a in [0.8, 1.2] nominal 1
    state x [m]
    input u
    output x
    A = [[-a]]
    b = [1]
}
design {
    track x order 1
    controller {
        rate 100 Hz
        limit u in [-1.2, 1.2]
        antiwindup stop
    }
}
scenario step \"a unit step the command cannot follow\" {
    duration 10 s  step 5 ms
    reference x = step(1)
    run a at nominal
}
";

/// A lightly damped mass-spring-damper, compiled without a rate: its largest certified
/// period (no delay) comes from the report.
const SPRING: &str = "model spring \"mass-spring-damper\" {
    const k = 4
    uncertain p in [0.5, 1] nominal 0.75 \"damping\"
    state x [m]
    state v [m/s]
    input u [N]
    output x
    A = [[0, 1], [-k, -p]]
    b = [0, 1]
}
design {
    track x order 1
}
scenario s \"step\" {
    duration 20 s  step 10 ms
    reference x = step(0.1)
    run p at min
}
";

fn simulate(spec: &Spec, gains: &[f64]) -> Result<RunTrace, robc::diag::Diagnostics> {
    let sc = &spec.scenarios[0];
    let trace = robc::sim::simulate(spec, gains, sc, &SimOptions::default(), &mut |_| {})?;
    Ok(trace.runs[0].clone())
}

/// (overshoot in per cent of the step, settling time to within 2% of it), from the trace.
fn overshoot_and_settling(run: &RunTrace, target: f64) -> (f64, f64) {
    let x = &run.states[0];
    let peak = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let overshoot = 100.0 * (peak - target).max(0.0) / target;
    let last_out = x
        .iter()
        .rposition(|v| (v - target).abs() > 0.02 * target)
        .expect("the output starts outside the band");
    let settling = run.t[(last_out + 1).min(run.t.len() - 1)];
    (overshoot, settling)
}

#[test]
fn anti_windup_improves_overshoot_and_settling_of_a_saturating_step() {
    let c = robc::compile("lag.rt", SATURATING).unwrap();
    let gains = c.design.gains.clone();
    let with = simulate(&c.spec, &gains).unwrap();
    let mut spec = c.spec.clone();
    spec.design
        .controller
        .as_mut()
        .expect("the spec declares a controller")
        .anti_windup = AntiWindup::None;
    let without = simulate(&spec, &gains).unwrap();

    // The command does saturate, and stays within its range at every sample.
    for run in [&with, &without] {
        assert!(run.input.iter().all(|u| (-1.2..=1.2).contains(u)));
        let limited = run.input.iter().filter(|u| **u == 1.2).count();
        assert!(limited > 20, "{limited} samples at the limit");
        // Zero-order hold: the command changes only at the 10 ms sample instants, so the
        // two output samples (5 ms apart) from each instant on see one value.
        for k in (0..run.t.len() - 1).step_by(2) {
            assert_eq!(
                run.input[k].to_bits(),
                run.input[k + 1].to_bits(),
                "t = {}",
                run.t[k]
            );
        }
    }
    let (os_with, ts_with) = overshoot_and_settling(&with, 1.0);
    let (os_without, ts_without) = overshoot_and_settling(&without, 1.0);
    eprintln!(
        "anti-windup stop: overshoot {os_with:.2}%, settling {ts_with:.3} s; none: \
         {os_without:.2}%, {ts_without:.3} s"
    );
    assert!(os_without > 5.0, "windup should overshoot: {os_without}%");
    assert!(
        os_with < 0.5 * os_without,
        "{os_with}% vs {os_without}% without anti-windup"
    );
    assert!(
        ts_with < 0.8 * ts_without,
        "{ts_with} s vs {ts_without} s without anti-windup"
    );
}

/// The largest tracking error |e| over the samples with t in [t0, t1).
fn peak_error(run: &RunTrace, t0: f64, t1: f64) -> f64 {
    run.t
        .iter()
        .zip(&run.error)
        .filter(|(t, _)| **t >= t0 && **t < t1)
        .map(|(_, e)| e.abs())
        .fold(0.0, f64::max)
}

#[test]
fn a_design_is_bounded_below_its_certified_period_and_diverges_past_the_boundary() {
    let c = robc::compile("spring.rt", SPRING).unwrap();
    let gains = c.design.gains.clone();
    let h_cert = robc::report::json(&c)["sampled"]["max_certified_period"]
        .as_f64()
        .expect("a largest certified period");
    assert_eq!(c.sampled.max_certified_period(), Some(h_cert));
    // The run's parameter value, where the discrete loop is examined.
    let q = robc::sim::run_points(&c.spec.model, &c.spec.scenarios[0])[0]
        .1
        .clone();
    let plant = DerivedSampledPlant::new(&c.derivation);
    let r = c.derivation.r;
    let radius = |h: f64| {
        let timing = Timing {
            period: h,
            delay: 0,
        };
        spectral_radius(&closed_loop_at(&plant, r, &gains, timing, &q))
    };
    assert!(radius(h_cert) < 1.0);
    // The first period (1% grid upwards from the certified one) with an eigenvalue outside
    // the unit circle at q, then one a little further, where the radius is clearly past 1.
    let mut h_unstable = h_cert;
    while radius(h_unstable) <= 1.0 {
        h_unstable *= 1.01;
        assert!(h_unstable < 100.0 * h_cert, "no unstable period found");
    }
    let mut h_past = h_unstable;
    while radius(h_past) < 1.02 {
        h_past *= 1.01;
        assert!(h_past < 2.0 * h_unstable, "the radius stays near 1");
    }
    assert!(h_past < 1.5 * h_unstable, "{h_past} vs {h_unstable}");
    eprintln!(
        "certified up to {h_cert} s; unstable from {h_unstable} s; radius {} at {h_past} s",
        radius(h_past)
    );

    // Long enough for the slow growth (radius near 1) to show: 600 periods past the edge.
    let duration = 600.0 * h_past;
    let at = |h: f64| {
        let mut spec = c.spec.clone();
        spec.scenarios[0].duration = duration;
        spec.scenarios[0].step = duration / 4000.0;
        spec.design.controller = Some(Controller {
            period: h,
            delay: 0,
            command: None,
            anti_windup: AntiWindup::Stop,
            span: spec.design.span,
        });
        simulate(&spec, &gains)
    };
    // Comfortably below the certified period: the error dies out.
    let stable = at(0.5 * h_cert).unwrap();
    let early = peak_error(&stable, 0.0, 0.25 * duration);
    let late = peak_error(&stable, 0.75 * duration, duration + 1.0);
    eprintln!("at half the certified period: |e| {early} early, {late} late");
    assert!(
        late < 1e-3 * early,
        "bounded run: {late} late vs {early} early"
    );
    // Just past the boundary: the error grows (or the run diverges outright, E0501).
    match at(h_past) {
        Ok(run) => {
            let early = peak_error(&run, 0.0, 0.25 * duration);
            let late = peak_error(&run, 0.75 * duration, duration + 1.0);
            eprintln!("past the boundary: |e| {early} early, {late} late");
            assert!(
                late > 10.0 * early,
                "unstable run: {late} late vs {early} early"
            );
        }
        Err(d) => assert!(d.iter().any(|d| d.code == "E0501"), "{d:?}"),
    }
}

/// The compile's verdict on the actuator limits is on the loop that flies (issue 13 item
/// 5): with a declared rate and delay, the peaks it reports are those of the sampled loop
/// that `robc simulate` runs (the same portable maths, so the same numbers), not those of
/// the continuous-time law the design was tuned with, which for this design under-states
/// the elevator's travel.
#[test]
fn the_limit_check_simulates_the_sampled_loop_that_flies() {
    let src = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/f16-controller/f16.rt"
    ))
    .unwrap();
    let c = robc::compile("f16.rt", &src).unwrap();
    assert!(
        c.spec.design.controller.is_some(),
        "the example declares its rate"
    );
    let gains = c.design.gains.clone();
    let checks = robc::sim::limits::check_all(&c.spec, &gains).unwrap();
    let scenario = &c.spec.scenarios[0];
    let portable = SimOptions {
        math: robc::sim::MathLib::Portable,
        ..SimOptions::default()
    };
    let trace = robc::sim::simulate(&c.spec, &gains, scenario, &portable, &mut |_| {}).unwrap();
    let mut continuous = c.spec.clone();
    continuous.design.controller = None;
    let continuous_checks = robc::sim::limits::check_all(&continuous, &gains).unwrap();
    assert_eq!(checks[0].checks.len(), trace.runs.len());
    for ((check, run), cont) in checks[0]
        .checks
        .iter()
        .zip(&trace.runs)
        .zip(&continuous_checks[0].checks)
    {
        assert!(check.within(), "{}: {check:?}", run.label);
        // The limits do not act on a run that stays within them, so the limited run
        // `robc simulate` records and the check's unlimited one are the same trajectory.
        let peak = run.states[check.state]
            .iter()
            .fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(
            (peak - check.peak).abs() <= 1e-12 * peak,
            "{}: simulated peak {peak}, checked {}",
            run.label,
            check.peak
        );
        // ... and the continuous-time law's differs by far more than the integration error.
        assert!(
            (cont.peak - check.peak).abs() > 0.01 * check.peak,
            "{}: sampled {} vs continuous {}",
            run.label,
            check.peak,
            cont.peak
        );
    }
}
