//! Simulation tests (issue 5): closed-form linear solutions, a stiff loop, the F-16 paper
//! figures of method.md section 9, tracking against an independent linear solution, CSV
//! and SVG output.

// `robc simulate` calls std's maths functions (as generated code does), and so do the
// closed-form solutions it is compared with here.
#![allow(clippy::disallowed_methods)]

#[path = "support/mini.rs"]
mod mini;

use mini::*;
use nalgebra::{DMatrix, DVector};
use robc::ir::{Integrator, Run, RunValue, Scenario, Spec};
use robc::sim::core::Math;
use robc::sim::{self, SimOptions, Trace};

/// x' = u, y = x (linear form): with u = f1 int(e) + f2 x and a unit step reference the
/// closed loop is z'' + (-f2) z' + (-f1) z = -1 ... solved in closed form per case below.
fn integrator_plant() -> robc::ir::Model {
    model(&ModelSrc {
        name: "integrator",
        consts: &[],
        params: &[("k", "0.5", "2", "1")],
        states: &[("x", "m")],
        input: ("u", "m/s"),
        disturbances: &[],
        output: "x",
        lets: &[],
        ders: &[],
        linear: Some((&[&["0"]], &["k"], &["1"])),
    })
}

fn run(spec: &Spec, gains: &[f64], sc: &Scenario, opts: &SimOptions) -> Trace {
    sim::simulate(spec, gains, sc, opts, &mut |_| {}).expect("simulation succeeds")
}

/// Closed loop of x' = u with u = f1 z + f2 x, z' = x - 1: poles p1, p2 roots of
/// s^2 - f2 s - f1. x(t) = 1 + c1 e^(p1 t) + c2 e^(p2 t), x(0) = 0, x'(0) = 0.
/// The default options, but stopping exactly at every output sample.
fn exact_stops() -> SimOptions {
    SimOptions {
        dense_output: false,
        ..SimOptions::default()
    }
}

fn closed_form(p1: f64, p2: f64, t: f64) -> f64 {
    let c1 = p2 / (p1 - p2);
    let c2 = -p1 / (p1 - p2);
    1.0 + c1 * (p1 * t).exp() + c2 * (p2 * t).exp()
}

fn assert_matches_closed_form(tr: &Trace, p1: f64, p2: f64, rel: f64) {
    let r = &tr.runs[0];
    let mut worst = 0.0f64;
    for (k, &t) in r.t.iter().enumerate() {
        let exact = closed_form(p1, p2, t);
        let err = (r.states[0][k] - exact).abs() / exact.abs().max(1e-3);
        worst = worst.max(err);
    }
    assert!(worst <= rel, "worst relative error {worst:e} > {rel:e}");
}

#[test]
fn linear_closed_form_all_integrators() {
    let spec = spec(integrator_plant(), 1, vec![]);
    let sc = step_scenario("s", 5.0, 0.01, 1.0);
    // poles -1, -2: s^2 + 3 s + 2 -> f2 = -3, f1 = -2.
    for integrator in [Integrator::Stiff, Integrator::DormandPrince] {
        let opts = SimOptions {
            integrator: Some(integrator),
            ..SimOptions::default()
        };
        let tr = run(&spec, &[-2.0, -3.0], &sc, &opts);
        assert_eq!(tr.runs[0].t.len(), 501);
        assert_matches_closed_form(&tr, -1.0, -2.0, 1e-8);
    }
    let opts = SimOptions {
        integrator: Some(Integrator::Rk4),
        rk4_step: Some(1e-3),
        ..SimOptions::default()
    };
    let tr = run(&spec, &[-2.0, -3.0], &sc, &opts);
    assert_matches_closed_form(&tr, -1.0, -2.0, 1e-10);
}

#[test]
fn stiff_loop_does_not_diverge_with_default_integrator() {
    let spec = spec(integrator_plant(), 1, vec![]);
    let sc = step_scenario("stiff", 3.0, 1e-3, 1.0);
    // poles -1 and -6000: s^2 + 6001 s + 6000.
    let tr = run(&spec, &[-6000.0, -6001.0], &sc, &SimOptions::default());
    assert_matches_closed_form(&tr, -1.0, -6000.0, 1e-8);
    let st = tr.runs[0].stats;
    assert!(st.rejected * 10 < st.steps, "{st:?}");
}

#[test]
fn stiff_loop_diverges_with_rk4_at_the_output_step() {
    let spec = spec(integrator_plant(), 1, vec![]);
    let mut sc = step_scenario("stiff", 3.0, 1e-3, 1.0);
    sc.integrator = Some(Integrator::Rk4);
    let err = sim::simulate(
        &spec,
        &[-6000.0, -6001.0],
        &sc,
        &SimOptions::default(),
        &mut |_| {},
    )
    .unwrap_err();
    assert_eq!(err.len(), 1);
    assert_eq!(err[0].code, "E0501");
    assert!(err[0].message.contains("run `k=1`"), "{}", err[0].message);
    assert!(
        err[0].message.contains("scenario `stiff`"),
        "{}",
        err[0].message
    );
}

#[test]
fn wrong_gain_count_is_an_error() {
    let spec = spec(integrator_plant(), 1, vec![]);
    let sc = step_scenario("s", 1.0, 0.1, 1.0);
    let err = sim::simulate(&spec, &[1.0], &sc, &SimOptions::default(), &mut |_| {}).unwrap_err();
    assert_eq!(err[0].code, "E0503");
}

/// Peak of |v|.
fn peak(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

#[test]
fn f16_reference_figures_of_method_section_9() {
    let spec = spec(f16_model(), 1, vec![]);
    let sc = f16_fault_scenario(&[1.5, 3.0]);
    let tr = run(&spec, &F16_GAINS, &sc, &SimOptions::default());
    let lo = &tr.runs[0];
    let hi = &tr.runs[1];
    assert_eq!(lo.label, "CLa=1.5");
    let a10 = |r: &robc::sim::RunTrace| *r.states[0].last().unwrap();
    assert_eq!(*lo.t.last().unwrap(), 10.0);
    assert!((a10(lo) - 0.0425088).abs() < 6e-8, "{}", a10(lo));
    assert!((a10(hi) - 0.0490585).abs() < 6e-8, "{}", a10(hi));
    assert!(
        (peak(&lo.states[0]) - 0.05773).abs() < 6e-6,
        "{}",
        peak(&lo.states[0])
    );
    let de_deg = peak(&lo.states[2]).to_degrees();
    assert!((de_deg - 3.81).abs() < 6e-3, "{de_deg}");
}

/// The paper's linear model (19) in closed loop with u = f1 z + f2 x, z' = alpha - y_r,
/// solved independently of robc: the exact transition matrix exp(M dt) of the augmented
/// system [x; z; y_r] (nalgebra's matrix exponential), propagated sample by sample.
/// Returns alpha at every sample.
fn linear_closed_loop_alpha(
    cla: f64,
    gains: &[f64; 4],
    yr: f64,
    dt: f64,
    steps: usize,
) -> Vec<f64> {
    let (rho, s, cbar, m, u, iyy) = (0.65381, 27.87899, 3.450336, 9530.302, 284.4, 73046.53);
    let (clq, clde, cma, cmq, cmde) = (3.162, 0.55, 0.1146, -2.382, -0.6933);
    let a = [
        [
            -cla * rho * s * u / (2.0 * m),
            1.0 - cbar * clq * rho * s / (2.0 * m),
            -clde * rho * s * u / (2.0 * m),
        ],
        [
            cbar * cma * rho * s * u * u / (2.0 * iyy),
            cbar * cbar * cmq * rho * s * u / (4.0 * iyy),
            cbar * cmde * rho * s * u * u / (2.0 * iyy),
        ],
        [0.0, 0.0, -20.0],
    ];
    let b = [0.0, 0.0, 20.0];
    let mut mat = DMatrix::<f64>::zeros(5, 5);
    for i in 0..3 {
        for j in 0..3 {
            mat[(i, j)] = a[i][j] + b[i] * gains[1 + j];
        }
        mat[(i, 3)] = b[i] * gains[0];
    }
    mat[(3, 0)] = 1.0;
    mat[(3, 4)] = -1.0;
    let phi = (mat * dt).exp();
    let mut x = DVector::from_vec(vec![0.0, 0.0, 0.0, 0.0, yr]);
    let mut out = vec![0.0];
    for _ in 0..steps {
        x = &phi * x;
        out.push(x[0]);
    }
    out
}

fn overshoot(alpha: &[f64], yr: f64) -> f64 {
    alpha.iter().fold(f64::NEG_INFINITY, |m, a| m.max(*a)) - yr
}

#[test]
fn f16_tracks_the_step_like_the_independent_linear_solution() {
    let mut sc = step_scenario("track", 10.0, 1e-3, 0.05);
    sc.runs.push(Run::Values {
        param: 0,
        values: vec![RunValue::Min, RunValue::Nominal, RunValue::Max],
    });
    let linear = run(
        &spec(f16_linear_model(), 1, vec![]),
        &F16_GAINS,
        &sc,
        &SimOptions::default(),
    );
    let nonlinear = run(
        &spec(f16_model(), 1, vec![]),
        &F16_GAINS,
        &sc,
        &SimOptions::default(),
    );
    for (k, cla) in [1.5, 3.5, 6.0].into_iter().enumerate() {
        let exact = linear_closed_loop_alpha(cla, &F16_GAINS, 0.05, 1e-3, 10_000);
        let lin = &linear.runs[k];
        let non = &nonlinear.runs[k];
        assert_eq!(lin.label, format!("CLa={cla}"));
        let (os, fe) = (overshoot(&exact, 0.05), exact[10_000] - 0.05);
        let (os_l, fe_l) = (overshoot(&lin.states[0], 0.05), *lin.error.last().unwrap());
        let (os_n, fe_n) = (overshoot(&non.states[0], 0.05), *non.error.last().unwrap());
        println!(
            "CLa={cla}: exact os {os:.9} fe {fe:.9} | lin {os_l:.9} {fe_l:.9} | nonlin {os_n:.9} {fe_n:.9}"
        );
        // The simulator on the linear form reproduces the exact solution.
        assert!((os_l - os).abs() <= 1e-9, "overshoot {os_l} vs {os}");
        assert!((fe_l - fe).abs() <= 1e-9, "final error {fe_l} vs {fe}");
        let worst = exact
            .iter()
            .zip(&lin.states[0])
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        // Issue 5's accuracy target; the default (dense output, rtol 1e-8) gives ~1.3e-9.
        assert!(worst <= 1e-8, "worst |alpha - exact| = {worst:e}");
        // The nonlinear model at alpha = 0.05 stays close to its linearisation.
        assert!(
            (os_n - os).abs() <= 0.05 * os.abs() + 2e-5,
            "nonlinear overshoot {os_n} vs {os}"
        );
        assert!(
            (fe_n - fe).abs() <= 0.05 * fe.abs() + 2e-5,
            "nonlinear final error {fe_n} vs {fe}"
        );
    }
}

#[test]
fn f16_paper_scenario_respects_the_actuator_limits() {
    let sc = f16_paper_scenario();
    let tr = run(
        &spec(f16_model(), 1, vec![]),
        &F16_GAINS,
        &sc,
        &SimOptions::default(),
    );
    assert_eq!(tr.runs.len(), 3);
    let labels: Vec<&str> = tr.runs.iter().map(|r| r.label.as_str()).collect();
    assert_eq!(labels, ["CLa=1.5", "CLa=3.5", "CLa=6"]);
    let (pos, rate) = (25f64.to_radians(), 60f64.to_radians());
    for r in &tr.runs {
        let de = &r.states[2];
        assert!(
            peak(de) <= pos * (1.0 + 1e-12),
            "{} |de| {}",
            r.label,
            peak(de)
        );
        for k in 1..de.len() {
            let slope = (de[k] - de[k - 1]) / (r.t[k] - r.t[k - 1]);
            assert!(
                slope.abs() <= rate * (1.0 + 1e-9),
                "{} rate {slope} at {}",
                r.label,
                r.t[k]
            );
        }
        // The gusts are there: 1-cosine peak 10 m/s at t = 5 s, sine on [6, 9).
        let k5 = 5000;
        assert!((r.t[k5] - 5.0).abs() < 1e-12);
        assert!((r.disturbances[0][k5] - 10.0).abs() < 1e-9);
        assert_eq!(r.disturbances[1][9500], 0.0);
        // Efficiency 0.2 on [2, 3).
        assert_eq!(r.efficiency[2500], 0.2);
        assert_eq!(r.efficiency[3000], 1.0);
        // Tracking survives the fault and the gusts: back near the command at the end.
        assert!(
            r.error.last().unwrap().abs() < 0.02,
            "{}",
            r.error.last().unwrap()
        );
    }
}

fn small_trace() -> Trace {
    let mut sc = f16_paper_scenario();
    sc.duration = 0.5;
    sc.step = 0.05;
    sc.faults[0].start = 0.1;
    sc.faults[0].end = 0.2;
    sc.disturbances[0].1 = robc::ir::SignalShape::OneMinusCosine {
        amplitude: 10.0,
        start: 0.2,
        length: 0.2,
    };
    run(
        &spec(f16_model(), 1, vec![]),
        &F16_GAINS,
        &sc,
        &SimOptions::default(),
    )
}

#[test]
fn csv_has_the_header_and_one_row_per_run_and_step() {
    let tr = small_trace();
    let csv = sim::csv::to_csv(&tr);
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "run,t,alpha,q,de,ue,alpha_ref,e,wg,qg");
    assert_eq!(lines.len(), 1 + 3 * 11);
    assert!(
        lines[1].starts_with("CLa=1.5,0.00000000000e0,"),
        "{}",
        lines[1]
    );
    assert!(lines[12].starts_with("CLa=3.5,"));
    for l in &lines[1..] {
        let f: Vec<&str> = l.split(',').collect();
        assert_eq!(f.len(), 10);
        for v in &f[1..] {
            v.parse::<f64>().expect("a number");
        }
        // e = alpha - alpha_ref, both printed with 12 digits.
        let (a, r, e): (f64, f64, f64) = (
            f[2].parse().unwrap(),
            f[6].parse().unwrap(),
            f[7].parse().unwrap(),
        );
        assert!((a - r - e).abs() < 1e-12);
    }
    // Deterministic: a second simulation prints the same bytes.
    assert_eq!(csv, sim::csv::to_csv(&small_trace()));
}

/// A minimal well-formedness check of XML: every opened element is closed in order.
fn check_xml(svg: &str) {
    let mut stack: Vec<String> = Vec::new();
    let mut rest = svg;
    while let Some(i) = rest.find('<') {
        rest = &rest[i + 1..];
        let j = rest.find('>').expect("tag closes");
        let tag = &rest[..j];
        rest = &rest[j + 1..];
        if tag.starts_with('?') || tag.starts_with('!') {
            continue;
        }
        if let Some(name) = tag.strip_prefix('/') {
            assert_eq!(
                stack.pop().as_deref(),
                Some(name.trim()),
                "mismatched </{name}>"
            );
        } else if !tag.ends_with('/') {
            let name = tag.split_whitespace().next().unwrap().to_string();
            stack.push(name);
        }
    }
    assert!(stack.is_empty(), "unclosed {stack:?}");
}

fn count(hay: &str, needle: &str) -> usize {
    hay.matches(needle).count()
}

/// The trimmed contents of every <text> element.
fn texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .map(|t| {
            let start = t.find('>').unwrap() + 1;
            let end = t.find("</text>").unwrap();
            t[start..end].trim().to_string()
        })
        .collect()
}

/// Number of data series (2 px polylines; axes and legend samples are 1 px).
fn series_count(svg: &str) -> usize {
    svg.split("<polyline")
        .skip(1)
        .filter(|p| p.split('>').next().unwrap().contains("stroke-width=\"2\""))
        .count()
}

#[test]
fn response_plot_has_a_panel_per_signal_and_a_line_per_run() {
    let tr = small_trace();
    let svg = sim::plot::response_svg(&tr).unwrap();
    check_xml(&svg);
    assert!(svg.starts_with("<svg"));
    let texts = texts(&svg);
    let n = |s: &str| texts.iter().filter(|t| *t == s).count();
    // Panels (the paper's Fig. 4): alpha with its command, q, de, the rate of the
    // rate-limited de, the input, the error.
    assert_eq!(tr.rate_limited, vec![2]);
    for caption in [
        "alpha and its command",
        "state q",
        "state de",
        "rate of de",
        "input ue",
        "tracking error",
    ] {
        assert_eq!(n(caption), 1, "{caption}");
    }
    for label in [
        "alpha [rad]",
        "q [rad/s]",
        "de [rad]",
        "de rate [rad/s]",
        "ue [rad]",
    ] {
        assert_eq!(n(label), 1, "{label}");
    }
    assert_eq!(n("t [s]"), 6);
    // Each run is a legend entry in each of the 6 panels; alpha_ref once.
    assert_eq!(n("CLa=1.5"), 6);
    assert_eq!(n("CLa=6"), 6);
    assert_eq!(n("alpha_ref"), 1);
    // Series: (1 + 3) + 3 * 5 = 19 lines.
    assert_eq!(series_count(&svg), 19);
    // Without limits there is no rate panel.
    let mut free = tr.clone();
    free.rate_limited.clear();
    let svg = sim::plot::response_svg(&free).unwrap();
    assert_eq!(series_count(&svg), 16);
    assert!(!svg.contains("rate of de"));
    assert_eq!(count(&svg, "<svg"), 1);
}

#[test]
fn inputs_plot_shows_efficiency_and_disturbances() {
    let tr = small_trace();
    let svg = sim::plot::inputs_svg(&tr).unwrap();
    check_xml(&svg);
    let texts = texts(&svg);
    for caption in [
        "ue efficiency",
        "disturbance wg",
        "disturbance qg",
        "wg [m/s]",
        "efficiency [-]",
    ] {
        assert!(texts.iter().any(|t| t == caption), "{caption}");
    }
    assert_eq!(series_count(&svg), 3);
    insta::assert_snapshot!("inputs_plot", svg);
}

#[test]
fn dense_output_matches_closed_form_and_reference_figures() {
    // Dense output is the default.
    let dense = SimOptions::default();
    assert!(dense.dense_output);
    let lin = spec(integrator_plant(), 1, vec![]);
    let sc = step_scenario("s", 5.0, 0.01, 1.0);
    let tr = run(&lin, &[-2.0, -3.0], &sc, &dense);
    assert_eq!(tr.runs[0].t.len(), 501);
    // Fewer steps than samples, and the continuous extension is accurate at the samples.
    assert!(tr.runs[0].stats.steps < 500, "{:?}", tr.runs[0].stats);
    assert_matches_closed_form(&tr, -1.0, -2.0, 1e-7);
    let sc = step_scenario("stiff", 3.0, 1e-3, 1.0);
    let tr = run(&lin, &[-6000.0, -6001.0], &sc, &dense);
    assert_matches_closed_form(&tr, -1.0, -6000.0, 1e-7);
    let f16 = spec(f16_model(), 1, vec![]);
    let sc = f16_fault_scenario(&[1.5, 3.0]);
    let exact = run(&f16, &F16_GAINS, &sc, &exact_stops());
    // With dense output, rtol 1e-7 already meets 1e-8 on alpha(10 s).
    let loose = SimOptions {
        rtol: 1e-7,
        atol: 1e-10,
        ..dense
    };
    let tr = run(&f16, &F16_GAINS, &sc, &loose);
    for (a, b) in tr.runs.iter().zip(&exact.runs) {
        assert_eq!(a.t, b.t);
        assert!(a.stats.steps < b.stats.steps / 2, "{:?}", a.stats);
        let end = (a.states[0].last().unwrap() - b.states[0].last().unwrap()).abs();
        assert!(end < 1e-8, "alpha(10 s) differs by {end:e}");
        let worst = a.states[0]
            .iter()
            .zip(&b.states[0])
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        println!("{}: {:?} end {end:e} worst {worst:e}", a.label, a.stats);
        assert!(worst < 1e-7, "worst sample difference {worst:e}");
    }
}

/// x' = -a x + b u with two uncertain parameters.
fn two_param_plant() -> robc::ir::Model {
    model(&ModelSrc {
        name: "lag",
        consts: &[],
        params: &[("a", "1", "3", "2"), ("b", "0.5", "1.5", "1")],
        states: &[("x", "m")],
        input: ("u", "-"),
        disturbances: &[("w", "m/s")],
        output: "x",
        lets: &[],
        ders: &["-a * x + b * u + w"],
        linear: None,
    })
}

#[test]
fn order_two_tracks_a_ramp_like_the_exact_solution() {
    // x' = u, r = 2: u = f1 I^2[e] + f2 I[e] + f3 x, closed loop (s+1)(s+2)(s+3).
    let spec = spec(integrator_plant(), 2, vec![]);
    let mut sc = step_scenario("ramp", 15.0, 0.01, 0.0);
    sc.reference = robc::ir::Reference::Ramp {
        slope: 1.0,
        start: 0.0,
    };
    let gains = [-6.0, -11.0, -6.0];
    let tr = run(&spec, &gains, &sc, &SimOptions::default());
    // Independent solution: state [I^2 e, I e, x, y_r, 1].
    let mut m = DMatrix::<f64>::zeros(5, 5);
    m[(0, 1)] = 1.0;
    m[(1, 2)] = 1.0;
    m[(1, 3)] = -1.0;
    m[(2, 0)] = gains[0];
    m[(2, 1)] = gains[1];
    m[(2, 2)] = gains[2];
    m[(3, 4)] = 1.0;
    let phi = (m * 0.01).exp();
    let mut s = DVector::from_vec(vec![0.0, 0.0, 0.0, 0.0, 1.0]);
    let r = &tr.runs[0];
    for k in 0..r.t.len() {
        assert!(
            (r.states[0][k] - s[2]).abs() < 1e-8 * (1.0 + s[2].abs()),
            "t={}",
            r.t[k]
        );
        assert!((r.reference[k] - s[3]).abs() < 1e-12);
        s = &phi * s;
    }
    // Lemma 1: a ramp is tracked with zero steady-state error for r = 2.
    assert!(
        r.error.last().unwrap().abs() < 1e-5,
        "{}",
        r.error.last().unwrap()
    );
}

#[test]
fn grid_runs_cover_every_combination_in_order() {
    let model = two_param_plant();
    let mut sc = step_scenario("grid", 1.0, 0.1, 1.0);
    sc.runs = vec![Run::Grid(2)];
    let points = sim::run_points(&model, &sc);
    let labels: Vec<&str> = points.iter().map(|p| p.0.as_str()).collect();
    assert_eq!(labels, ["a=1 b=0.5", "a=1 b=1.5", "a=3 b=0.5", "a=3 b=1.5"]);
    sc.runs = vec![Run::Values {
        param: 1,
        values: vec![RunValue::Min, RunValue::Value(1.25)],
    }];
    let points = sim::run_points(&model, &sc);
    assert_eq!(points[0], ("b=0.5".to_string(), vec![2.0, 0.5]));
    assert_eq!(points[1], ("b=1.25".to_string(), vec![2.0, 1.25]));
    // The parameters reach the plant: with u = 0 (zero gains) x' = -a x + w, w = 1 step.
    sc.runs = vec![Run::Grid(2)];
    sc.disturbances = vec![(
        0,
        robc::ir::SignalShape::Step {
            amplitude: 1.0,
            start: 0.0,
        },
    )];
    let tr = run(
        &spec(model, 1, vec![]),
        &[0.0, 0.0],
        &sc,
        &SimOptions::default(),
    );
    for r in &tr.runs {
        let a = r.params[0];
        let exact = (1.0 - (-a * 1.0f64).exp()) / a;
        assert!(
            (r.states[0].last().unwrap() - exact).abs() < 1e-9,
            "{}",
            r.label
        );
    }
}

#[test]
fn dryden_gusts_are_deterministic_per_seed() {
    let model = two_param_plant();
    let mut sc = step_scenario("turb", 5.0, 0.01, 1.0);
    let dryden = |seed| robc::ir::SignalShape::Dryden {
        sigma: 2.0,
        length_scale: 100.0,
        airspeed: 200.0,
        seed,
    };
    sc.disturbances = vec![(0, dryden(1))];
    let spec = spec(model, 1, vec![]);
    let gains = [-4.0, -3.0];
    let a = sim::csv::to_csv(&run(&spec, &gains, &sc, &SimOptions::default()));
    let b = sim::csv::to_csv(&run(&spec, &gains, &sc, &SimOptions::default()));
    assert_eq!(a, b);
    sc.disturbances = vec![(0, dryden(2))];
    let tr = run(&spec, &gains, &sc, &SimOptions::default());
    assert_ne!(a, sim::csv::to_csv(&tr));
    // A gust is really there and of the right size (sigma 2).
    let w = &tr.runs[0].disturbances[0];
    let rms = (w.iter().map(|v| v * v).sum::<f64>() / w.len() as f64).sqrt();
    assert!(rms > 0.5 && rms < 5.0, "{rms}");
}

#[test]
fn parsed_example_matches_the_hand_built_paper_scenario() {
    // examples/f16.rt through the front end gives the same simulation as the hand-built
    // spec: units (deg, Hz), gusts, fault, limits and runs are read the same way.
    let src = std::fs::read_to_string("examples/f16.rt").unwrap();
    let parsed = robc::check(&src).unwrap();
    let mut short = parsed.scenarios[0].clone();
    short.duration = 1.0;
    let mut hand = f16_paper_scenario();
    hand.duration = 1.0;
    let a = run(&parsed, &F16_GAINS, &short, &SimOptions::default());
    let b = run(
        &spec(f16_model(), 1, vec![]),
        &F16_GAINS,
        &hand,
        &SimOptions::default(),
    );
    assert_eq!(sim::csv::to_csv(&a), sim::csv::to_csv(&b));
}

/// The first diagnostic of a simulation that must fail.
fn sim_error(spec: &Spec, gains: &[f64], sc: &Scenario) -> robc::diag::Diagnostic {
    let mut e = sim::simulate(spec, gains, sc, &SimOptions::default(), &mut |_| {}).unwrap_err();
    e.remove(0)
}

#[test]
fn impossible_scenarios_are_errors_not_panics() {
    let spec = spec(two_param_plant(), 1, vec![]);
    let gains = [-1.0, -1.0];
    let mut sc = step_scenario("bad", 1.0, 0.0, 1.0);
    assert_eq!(sim_error(&spec, &gains, &sc).code, "E0505");
    sc.step = 0.1;
    sc.runs = vec![Run::Grid(1000)];
    let e = sim_error(&spec, &gains, &sc);
    assert_eq!(e.code, "E0505");
    assert!(e.message.contains("runs"), "{}", e.message);
    sc.runs = vec![];
    sc.disturbances = vec![(
        0,
        robc::ir::SignalShape::Dryden {
            sigma: 1.0,
            length_scale: 100.0,
            airspeed: 0.0,
            seed: 1,
        },
    )];
    assert_eq!(sim_error(&spec, &gains, &sc).code, "E0505");
}

#[test]
fn limit_check_reports_the_unlimited_peaks() {
    let spec = spec(f16_model(), 1, vec![]);
    let sc = f16_paper_scenario();
    let checks = sim::limits::check(&spec, &F16_GAINS, &sc, &SimOptions::default()).unwrap();
    assert_eq!(checks.len(), 3);
    // Independently: simulate without limits and take the peaks from the trace; the rate
    // from central differences of the 1 ms samples.
    let mut free = sc.clone();
    free.limits = Default::default();
    let tr = run(&spec, &F16_GAINS, &free, &SimOptions::default());
    for (c, r) in checks.iter().zip(&tr.runs) {
        assert_eq!(c.run, r.label);
        assert_eq!(c.state, 2);
        assert_eq!(c.peak, peak(&r.states[2]));
        assert!((c.bound - 25f64.to_radians()).abs() < 1e-15);
        let de = &r.states[2];
        let fd = (1..de.len() - 1)
            .map(|k| ((de[k + 1] - de[k - 1]) / 2e-3).abs())
            .fold(0.0f64, f64::max);
        assert!(
            (c.peak_rate - fd).abs() <= 0.02 * fd,
            "{} vs {fd}",
            c.peak_rate
        );
        println!(
            "{}: |de| {:.3} deg, |de'| {:.3} deg/s, within {}",
            c.run,
            c.peak.to_degrees(),
            c.peak_rate.to_degrees(),
            c.within()
        );
    }
}

/// A plant using every function and operator the compiler knows, for the exact Jacobian
/// (tests/data/every_function.rt).
fn every_function_plant() -> robc::ir::Model {
    let text = include_str!("data/every_function.rt");
    robc::check(text)
        .unwrap_or_else(|d| {
            panic!(
                "{}",
                robc::diag::render::plain("every_function.rt", text, &d)
            )
        })
        .model
}

#[test]
fn exact_jacobian_matches_central_differences() {
    use robc::sim::core::{ClosedLoop, LoopConfig, Plant, Reference, Rhs, StateLimit};
    use robc::sim::plant::NonlinearPlant;
    let m = every_function_plant();
    let mut plant = NonlinearPlant::new(&Math::STD, &m, &[2.5]).unwrap();
    let mut rng = robc::sim::core::SplitMix64::new(7);
    let n = 3;
    for _ in 0..50 {
        let mut x: Vec<f64> = (0..n).map(|_| 2.0 * rng.next_open01() - 1.0).collect();
        x[0] += 1.0; // keep a^(-2) away from 0
        let u = 2.0 * rng.next_open01() - 1.0;
        let w = [rng.next_open01()];
        let (mut f, mut jx, mut ju) = (vec![0.0; n], vec![0.0; n * n], vec![0.0; n]);
        assert!(plant.jacobian(&x, u, &w, &mut f, &mut jx, &mut ju));
        let mut f_ref = vec![0.0; n];
        plant.derivatives(&x, u, &w, &mut f_ref);
        assert_eq!(f, f_ref, "values of the Jacobian program");
        let h = 1e-6;
        let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
        for j in 0..=n {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            let (mut up, mut um) = (u, u);
            if j < n {
                xp[j] += h;
                xm[j] -= h;
            } else {
                up += h;
                um -= h;
            }
            plant.derivatives(&xp, up, &w, &mut fp);
            plant.derivatives(&xm, um, &w, &mut fm);
            for i in 0..n {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                let exact = if j < n { jx[i * n + j] } else { ju[i] };
                assert!(
                    (fd - exact).abs() <= 1e-6 * (1.0 + exact.abs()),
                    "d f{i} / d in{j}: exact {exact}, differences {fd}"
                );
            }
        }
    }
    // The closed loop (r = 2, a fault, an active rate limit on d) against differences of
    // its right-hand side.
    let config = LoopConfig {
        order: 2,
        gains: vec![-1.0, -2.0, -3.0, 0.5, -0.25],
        x0: vec![1.0, 0.0, 0.0],
        u0: 0.1,
        reference: Reference::Ramp {
            slope: 0.5,
            start: 0.0,
        },
        disturbances: vec![robc::sim::core::Signal::Zero],
        faults: vec![robc::sim::core::Fault {
            efficiency: 0.5,
            start: 0.0,
            end: 10.0,
        }],
        limits: vec![StateLimit {
            state: 2,
            min: -10.0,
            max: 10.0,
            rate: 1e-3,
        }],
        sampling: None,
    };
    let mut sys = ClosedLoop::new(&mut plant, &config);
    sys.set_interval(0.0, 1.0);
    let y = [1.2, 0.3, -0.4, 0.2, -0.1];
    let dim = 5;
    let (mut f, mut jac) = (vec![0.0; dim], vec![0.0; dim * dim]);
    assert!(sys.jacobian(0.5, &y, &mut f, &mut jac));
    let mut f_ref = vec![0.0; dim];
    sys.eval(0.5, &y, &mut f_ref);
    assert_eq!(f, f_ref);
    assert_eq!(f[2].abs(), 1e-3, "the rate limit is active");
    let h = 1e-6;
    let (mut fp, mut fm) = (vec![0.0; dim], vec![0.0; dim]);
    for j in 0..dim {
        let (mut yp, mut ym) = (y, y);
        yp[j] += h;
        ym[j] -= h;
        sys.eval(0.5, &yp, &mut fp);
        sys.eval(0.5, &ym, &mut fm);
        for i in 0..dim {
            let fd = (fp[i] - fm[i]) / (2.0 * h);
            let exact = jac[i * dim + j];
            assert!(
                (fd - exact).abs() <= 1e-6 * (1.0 + exact.abs()),
                "closed loop d F{i} / d y{j}: exact {exact}, differences {fd}"
            );
        }
    }
}

/// A parameter as an exponent: the Jacobian program keeps parameters as inputs, so its
/// power must make the folding compiler's choice at run time (x^2 = x * x, x^3 = powi, else
/// powf). Values equal the folded derivative program bit for bit, and the derivative of
/// x^p at negative x (integer p) and at x = 0 (p = 2) is finite and right.
#[test]
fn exact_jacobian_of_a_parameter_exponent() {
    use robc::sim::core::Plant;
    use robc::sim::plant::NonlinearPlant;
    let m = model(&ModelSrc {
        name: "pow",
        consts: &[],
        params: &[("p", "1", "4", "2")],
        states: &[("x", "-"), ("y", "-")],
        input: ("u", "-"),
        disturbances: &[],
        output: "x",
        lets: &[],
        ders: &["-x^p + u", "x^(p + 0.5) * y"],
        linear: None,
    });
    for (p, xs) in [
        (2.0, [-1.5, 0.0, 0.7]),
        (3.0, [-1.5, -0.2, 0.7]),
        (2.5, [0.3, 1.0, 2.0]),
        (1.0, [-1.0, 0.0, 1.0]),
    ] {
        let mut plant = NonlinearPlant::new(&Math::STD, &m, &[p]).unwrap();
        for x in xs {
            let st = [x, 0.4];
            let (mut f, mut jx, mut ju) = ([0.0; 2], [0.0; 4], [0.0; 2]);
            assert!(plant.jacobian(&st, 0.1, &[], &mut f, &mut jx, &mut ju));
            let mut f_ref = [0.0; 2];
            plant.derivatives(&st, 0.1, &[], &mut f_ref);
            assert_eq!(f[0].to_bits(), f_ref[0].to_bits(), "p = {p}, x = {x}");
            let want = -p * x.powf(p - 1.0);
            assert!(
                (jx[0] - want).abs() <= 1e-12 * (1.0 + want.abs()),
                "p = {p}, x = {x}: d(-x^p)/dx = {} (want {want})",
                jx[0]
            );
            assert_eq!(ju, [1.0, 0.0]);
        }
    }
}

/// Both Rosenbrock tableaus on a damped oscillator with a closed-form solution: accurate to
/// their tolerance, with step counts that scale like their orders (tol^(-1/5) for Rodas5P,
/// tol^(-1/4) for Rodas4), and Rodas5P needing fewer steps at tight tolerances.
#[test]
fn rosenbrock_methods_converge_with_their_order() {
    use robc::sim::core::{Method, Rhs, Settings, Stepper};
    struct Osc;
    impl Rhs for Osc {
        fn dim(&self) -> usize {
            2
        }
        fn set_interval(&mut self, _: f64, _: f64) {}
        fn eval(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = y[1];
            dy[1] = -y[0] - 0.1 * y[1];
        }
        fn autonomous(&self) -> bool {
            true
        }
        fn project(&mut self, _: &mut [f64]) {}
    }
    let w = (1.0f64 - 0.0025).sqrt();
    let exact = |t: f64| (-0.05 * t).exp() * ((w * t).cos() + 0.05 / w * (w * t).sin());
    let solve = |method: Method, rtol: f64| {
        let settings = Settings {
            method,
            rtol,
            atol: rtol * 1e-3,
            h_max: f64::INFINITY,
            blow_up: 1e10,
            max_steps: 1_000_000,
            dense: false,
        };
        let mut st = Stepper::new(settings, 2);
        let mut y = [1.0, 0.0];
        st.advance(&mut Osc, 0.0, &mut y, 10.0).unwrap();
        ((y[0] - exact(10.0)).abs(), st.stats.steps as f64)
    };
    for (method, order) in [(Method::Rodas4, 4.0), (Method::Rodas5P, 5.0)] {
        let (e_loose, n_loose) = solve(method, 1e-6);
        let (e_tight, n_tight) = solve(method, 1e-10);
        assert!(
            e_loose < 1e-5 && e_tight < 1e-9,
            "{method:?}: {e_loose:e} {e_tight:e}"
        );
        // 1e4 in tolerance: 10^(4/order) in steps, within 30%.
        let ratio = n_tight / n_loose;
        let want = 10f64.powf(4.0 / order);
        assert!(
            (ratio / want - 1.0).abs() < 0.3,
            "{method:?}: steps {n_loose} -> {n_tight}, ratio {ratio:.2}, expected {want:.2}"
        );
    }
    assert!(solve(Method::Rodas5P, 1e-10).1 < solve(Method::Rodas4, 1e-10).1);
}

/// Counts the rows a simulation hands on, without keeping them.
struct Count<'a>(&'a std::cell::Cell<usize>);

impl sim::Sink for Count<'_> {
    fn begin_run(&mut self, _run: &sim::RunStart<'_>) -> std::io::Result<()> {
        Ok(())
    }
    fn row(&mut self, _row: &sim::Row<'_>) -> std::io::Result<()> {
        self.0.set(self.0.get() + 1);
        Ok(())
    }
}

/// An `io::Write` that counts bytes and keeps none.
#[derive(Default)]
struct Bytes(usize);

impl std::io::Write for Bytes {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0 += buf.len();
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// Issue 14 item 3: `robc simulate`'s memory does not grow with the samples. The rows reach
/// the sink while a run is still being integrated (not after it), the CSV writer keeps
/// nothing, and what the plots keep per line is bounded whatever the duration; streamed
/// and in-memory outputs are the same bytes.
#[test]
fn simulation_streams_its_rows_and_keeps_a_bounded_plot_trace() {
    let spec = spec(integrator_plant(), 1, vec![]);
    let opts = SimOptions::default();
    let mut kept = Vec::new();
    for duration in [10.0, 100.0] {
        let mut sc = step_scenario("s", duration, 1e-3, 1.0);
        sc.runs = vec![Run::Values {
            param: 0,
            values: vec![RunValue::Min, RunValue::Max],
        }];
        let samples = robc::sim::core::sample_times(duration, 1e-3).len();
        let outline = sim::outline(&spec, &sc, &opts);
        let rows = std::cell::Cell::new(0);
        let mut keeper = sim::plot::Keeper::new(&outline);
        let mut csv = sim::csv::Writer::new(Bytes::default(), &outline).unwrap();
        // (fraction, rows received) at every progress report.
        let mut reports = Vec::new();
        let summaries = {
            // (The sink borrows the keeper and the writer until the simulation is over.)
            let mut sink = sim::Tee(Count(&rows), sim::Tee(&mut keeper, &mut csv));
            sim::simulate_into(
                &spec,
                &[-2.0, -3.0],
                &sc,
                &opts,
                &mut |f| reports.push((f, rows.get())),
                &mut sink,
            )
            .unwrap()
        };
        assert_eq!(summaries.len(), 2);
        assert_eq!(rows.get(), 2 * samples);
        // Halfway through the first run, part of it (not none, not all) is already out.
        assert!(
            reports
                .iter()
                .any(|&(f, r)| f > 0.1 && f < 0.4 && r > 0 && r < samples),
            "{reports:?}"
        );
        // Every line the plots keep is decimated to at most MAX_POINTS + 1 points (the first,
        // lowest and highest point of each of 1000 buckets, and the end).
        let most = keeper.max_line_points();
        assert!(most <= sim::plot::MAX_POINTS + 1, "{most}");
        kept.push(most);
        if duration == 10.0 {
            // The in-memory path gives the same bytes as the streamed one.
            let trace = run(&spec, &[-2.0, -3.0], &sc, &opts);
            let text = sim::csv::to_csv(&trace);
            assert_eq!(csv.into_inner().0, text.len());
            assert_eq!(
                keeper.response_svg().unwrap(),
                sim::plot::response_svg(&trace).unwrap()
            );
            assert_eq!(
                keeper.inputs_svg().unwrap(),
                sim::plot::inputs_svg(&trace).unwrap()
            );
        }
    }
    // Ten times the samples (100,001 per run), still at most MAX_POINTS + 1 per line.
    assert!(kept.iter().all(|&k| k > 1000), "{kept:?}");
}

/// A sink that fails stops the simulation with its error, at the first failing row.
#[test]
fn a_failing_sink_stops_the_simulation() {
    struct Full(usize);
    impl sim::Sink for Full {
        fn begin_run(&mut self, _run: &sim::RunStart<'_>) -> std::io::Result<()> {
            Ok(())
        }
        fn row(&mut self, _row: &sim::Row<'_>) -> std::io::Result<()> {
            self.0 += 1;
            if self.0 > 100 {
                return Err(std::io::Error::other("disk full"));
            }
            Ok(())
        }
    }
    let spec = spec(integrator_plant(), 1, vec![]);
    let sc = step_scenario("s", 10.0, 1e-3, 1.0);
    let mut full = Full(0);
    let result = sim::simulate_into(
        &spec,
        &[-2.0, -3.0],
        &sc,
        &SimOptions::default(),
        &mut |_| {},
        &mut full,
    );
    assert!(matches!(result, Err(sim::SimError::Io(e)) if e.to_string() == "disk full"));
    assert_eq!(full.0, 101);
}
