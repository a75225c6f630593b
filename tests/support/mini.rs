//! Test support: models written as `.rt` text, read by the front end, and scenarios built
//! by hand so that tests can vary them field by field. Shared by tests/sim.rs and
//! benches/sim.rs.
#![allow(dead_code)]

use robc::diag::Span;
use robc::ir::*;

/// A linear form in strings: (A rows, b, c).
pub type LinearSrc<'a> = (&'a [&'a [&'a str]], &'a [&'a str], &'a [&'a str]);

/// A model description in strings, written out as `.rt` text by [`model_text`].
pub struct ModelSrc<'a> {
    pub name: &'a str,
    pub consts: &'a [(&'a str, &'a str)],
    /// (name, min, max, nominal)
    pub params: &'a [(&'a str, &'a str, &'a str, &'a str)],
    /// (name, unit)
    pub states: &'a [(&'a str, &'a str)],
    pub input: (&'a str, &'a str),
    pub disturbances: &'a [(&'a str, &'a str)],
    pub output: &'a str,
    pub lets: &'a [(&'a str, &'a str)],
    /// Nonlinear `der` right-hand sides (empty: no nonlinear form).
    pub ders: &'a [&'a str],
    /// Linear form (A rows, b, c), if any.
    pub linear: Option<LinearSrc<'a>>,
}

/// The `.rt` text of a model description, with a design block tracking its output.
pub fn model_text(src: &ModelSrc<'_>) -> String {
    use std::fmt::Write;
    let mut t = format!("model {} {{\n", src.name);
    for (n, v) in src.consts {
        let _ = writeln!(t, "    const {n} = {v}");
    }
    for (n, lo, hi, nom) in src.params {
        let _ = writeln!(t, "    uncertain {n} in [{lo}, {hi}] nominal {nom}");
    }
    for (n, _) in src.states {
        let _ = writeln!(t, "    state {n}");
    }
    let _ = writeln!(t, "    input {}", src.input.0);
    for (n, _) in src.disturbances {
        let _ = writeln!(t, "    disturbance {n}");
    }
    let _ = writeln!(t, "    output {}", src.output);
    for (n, e) in src.lets {
        let _ = writeln!(t, "    let {n} = {e}");
    }
    if !src.ders.is_empty() {
        for ((n, _), d) in src.states.iter().zip(src.ders) {
            let _ = writeln!(t, "    der {n} = {d}");
        }
        let zeros: Vec<String> = src
            .states
            .iter()
            .map(|s| s.0)
            .chain([src.input.0])
            .chain(src.disturbances.iter().map(|d| d.0))
            .map(|n| format!("{n} = 0"))
            .collect();
        let _ = writeln!(t, "    operating point {{ {} }}", zeros.join(", "));
    }
    if let Some((a, b, c)) = src.linear {
        let rows: Vec<String> = a.iter().map(|r| format!("[{}]", r.join(", "))).collect();
        let _ = writeln!(t, "    A = [{}]", rows.join(", "));
        let _ = writeln!(t, "    b = [{}]", b.join(", "));
        let _ = writeln!(t, "    c = [{}]", c.join(", "));
    }
    let _ = writeln!(t, "}}\ndesign {{ track {} order 1 }}", src.output);
    t
}

/// The model of a description, read from its `.rt` text by the front end (the units, which
/// the text leaves out so that the unit check does not ask for the constants' units, are
/// set on the signals afterwards: the simulator only prints them).
pub fn model(src: &ModelSrc<'_>) -> Model {
    let text = model_text(src);
    let name = format!("{}.rt", src.name);
    let spec = robc::check(&text)
        .unwrap_or_else(|d| panic!("{text}\n{}", robc::diag::render::plain(&name, &text, &d)));
    let mut m = spec.model;
    let unit = |u: &str| Some(u.to_string());
    for (s, (_, u)) in m.states.iter_mut().zip(src.states) {
        s.unit = unit(u);
    }
    m.input.unit = unit(src.input.1);
    for (s, (_, u)) in m.disturbances.iter_mut().zip(src.disturbances) {
        s.unit = unit(u);
    }
    m
}

pub fn spec(model: Model, order: u32, scenarios: Vec<Scenario>) -> Spec {
    Spec {
        model,
        design: DesignOptions {
            order,
            order_span: Span::default(),
            t: None,
            epsilon: EpsChoice::Optimise,
            core_degree: None,
            gain_bound: None,
            controller: None,
            span: Span::default(),
        },
        scenarios,
    }
}

/// A scenario with a step reference and nothing else.
pub fn step_scenario(name: &str, duration: f64, step: f64, amplitude: f64) -> Scenario {
    Scenario {
        name: name.into(),
        title: None,
        span: Span::default(),
        duration,
        step,
        reference: Reference::Step {
            amplitude,
            start: 0.0,
        },
        disturbances: vec![],
        faults: vec![],
        limits: ActuatorLimits::default(),
        runs: vec![],
        integrator: None,
    }
}

pub const F16_CONSTS: &[(&str, &str)] = &[
    ("rho", "0.65381"),
    ("S", "27.87899"),
    ("cbar", "3.450336"),
    ("m", "9530.302"),
    ("U", "284.4"),
    ("Iyy", "73046.53"),
    ("CLq", "3.162"),
    ("CLde", "0.55"),
    ("Cma", "0.1146"),
    ("Cmq", "-2.382"),
    ("Cmde", "-0.6933"),
    ("CDa", "0.151261"),
    ("CDde", "0.009912"),
];

/// The paper's gains [4450, 2250, 0, -300] (method.md section 7).
pub const F16_GAINS: [f64; 4] = [4450.0, 2250.0, 0.0, -300.0];

/// The AFTI/F-16 short-period model of method.md section 7 with the gust inputs of
/// language.md, nonlinear form.
pub fn f16_model() -> Model {
    model(&ModelSrc {
        name: "f16",
        consts: F16_CONSTS,
        params: &[("CLa", "1.5", "6.0", "3.5")],
        states: &[("alpha", "rad"), ("q", "rad/s"), ("de", "rad")],
        input: ("ue", "rad"),
        disturbances: &[("wg", "m/s"), ("qg", "rad/s")],
        output: "alpha",
        lets: &[
            ("aw", "alpha + wg / U"),
            ("Vt", "sqrt((U * tan(aw))^2 + U^2)"),
            ("qbar", "0.5 * rho * Vt^2"),
            ("D", "qbar * S * (CDa * aw + CDde * de)"),
            (
                "L",
                "qbar * S * (CLa * aw + CLq * cbar / Vt * (q - qg) + CLde * de)",
            ),
            (
                "M",
                "qbar * S * cbar * (Cma * aw + Cmq * cbar / (2 * Vt) * (q - qg) + Cmde * de)",
            ),
        ],
        ders: &[
            "-(L * cos(alpha) + D * sin(alpha)) / (m * U) * cos(alpha)^2 + q * cos(alpha)^2",
            "M / Iyy",
            "-20 * de + 20 * ue",
        ],
        linear: None,
    })
}

/// The paper's linear model (19), linear form only.
pub fn f16_linear_model() -> Model {
    model(&ModelSrc {
        name: "f16_linear",
        consts: F16_CONSTS,
        params: &[("CLa", "1.5", "6.0", "3.5")],
        states: &[("alpha", "rad"), ("q", "rad/s"), ("de", "rad")],
        input: ("ue", "rad"),
        disturbances: &[],
        output: "alpha",
        lets: &[],
        ders: &[],
        linear: Some((
            &[
                &[
                    "-0.5*CLa*rho*S*U/m",
                    "1 - 0.5*cbar*CLq*rho*S/m",
                    "-0.5*CLde*rho*S*U/m",
                ],
                &[
                    "0.5*cbar*Cma*rho*S*U^2/Iyy",
                    "0.25*cbar^2*Cmq*rho*S*U/Iyy",
                    "0.5*cbar*Cmde*rho*S*U^2/Iyy",
                ],
                &["0", "0", "-20"],
            ],
            &["0", "0", "20"],
            &["1", "0", "0"],
        )),
    })
}

/// method.md section 9's reference case: step 0.05, efficiency 0.2 on [2, 3], no gusts,
/// no limits, 10 s at 1 ms, runs at the given C_La values.
pub fn f16_fault_scenario(cla: &[f64]) -> Scenario {
    let mut s = step_scenario("fault", 10.0, 1e-3, 0.05);
    s.faults.push(Fault {
        efficiency: 0.2,
        start: 2.0,
        end: 3.0,
        span: Span::default(),
    });
    s.runs.push(Run::Values {
        param: 0,
        values: cla.iter().map(|v| RunValue::Value(*v)).collect(),
    });
    s
}

/// The paper scenario of language.md: gusts, fault, limits, runs at min, nominal, max.
pub fn f16_paper_scenario() -> Scenario {
    let mut s = f16_fault_scenario(&[]);
    s.name = "paper".into();
    s.title = Some("loop at alpha = 0.05 rad through gusts with an elevator fault".into());
    s.runs = vec![Run::Values {
        param: 0,
        values: vec![RunValue::Min, RunValue::Nominal, RunValue::Max],
    }];
    s.disturbances = vec![
        (
            0,
            SignalShape::OneMinusCosine {
                amplitude: 10.0,
                start: 4.0,
                length: 2.0,
            },
        ),
        (
            1,
            SignalShape::Sine {
                amplitude: 0.02,
                frequency: 0.5,
                phase: 0.0,
                start: 6.0,
                stop: 9.0,
            },
        ),
    ];
    s.limits.entries.push(Limit {
        state: 2,
        min: Some(-25f64.to_radians()),
        max: Some(25f64.to_radians()),
        rate: Some(60f64.to_radians()),
        span: Span::default(),
    });
    s
}
