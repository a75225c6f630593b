//! Simulation tests (issue 5): closed-form linear solutions, a stiff loop, the F-16 paper
//! figures of method.md section 9, tracking against an independent linear solution, CSV
//! and SVG output.

#[path = "support/mini.rs"]
mod mini;

use mini::*;
use nalgebra::{DMatrix, DVector};
use robc::ir::{Integrator, Run, RunValue, Scenario, Spec};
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
