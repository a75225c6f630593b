//! The checked model (`robc::ir::Spec`) summarised for the page's model view, and the
//! derivation (`robc::derive::Derivation`) as printed matrices for the derivation view, the
//! design (`robc::synth::Design`) and certificate (`robc::verify::Certificate`) for the
//! design view.

use crate::schema::{
    Derivation, EpsRegion, Gains, Interval, MatrixView, ModelSummary, NamedValue, Param, Quantity,
    ScenarioInfo, SignalInfo, Verification,
};
use robc::cas::{Matrix, Poly, Rational, Style};
use robc::ir::{EpsChoice, Scenario, Spec, Variable};
use robc::synth::Design;
use robc::verify::{Certificate, Proof};

fn f64_of(r: &robc::cas::Rational) -> f64 {
    // Exact rationals from decimal literals always have an f64 approximation; an absurdly
    // large one becomes infinity, which JSON shows as null.
    r.to_f64()
}

fn signal(s: &Variable) -> SignalInfo {
    SignalInfo {
        name: s.name.clone(),
        unit: s.unit.clone(),
        description: s.description.clone(),
    }
}

pub fn scenario_info(s: &Scenario) -> ScenarioInfo {
    ScenarioInfo {
        name: s.name.clone(),
        title: s.title.clone(),
        duration: s.duration,
        step: s.step,
    }
}

/// Summarises names, intervals, the order and the design options.
pub fn model_summary(spec: &Spec) -> ModelSummary {
    let m = &spec.model;
    let form = match (&m.nonlinear, &m.linear) {
        (Some(_), Some(_)) => "nonlinear+linear",
        (None, Some(_)) => "linear",
        _ => "nonlinear",
    };
    let epsilon = match &spec.design.epsilon {
        EpsChoice::Optimise => "optimised: maximise the worst-case decay rate over Q".to_string(),
        EpsChoice::Explicit(values) => {
            let v: Vec<String> = values.iter().map(|(e, _)| f64_of(e).to_string()).collect();
            format!("explicit [{}]", v.join(", "))
        }
        EpsChoice::Fraction(theta, _) => {
            format!("fraction {theta} of each admissible upper bound")
        }
    };
    ModelSummary {
        name: m.name.clone(),
        title: m.title.clone(),
        form,
        consts: m
            .consts
            .iter()
            .map(|c| Quantity {
                name: c.name.clone(),
                value: f64_of(&c.value),
                unit: c.unit.clone(),
                description: c.description.clone(),
            })
            .collect(),
        params: m
            .params
            .iter()
            .map(|p| Param {
                name: p.name.clone(),
                min: f64_of(&p.min),
                max: f64_of(&p.max),
                nominal: f64_of(&p.nominal),
                unit: p.unit.clone(),
                description: p.description.clone(),
            })
            .collect(),
        states: m.states.iter().map(signal).collect(),
        input: signal(&m.input),
        disturbances: m.disturbances.iter().map(signal).collect(),
        output: m.output.name.clone(),
        order: spec.design.order,
        augmented_order: m.states.len() + spec.design.order as usize,
        t_given: spec.design.t.is_some(),
        epsilon,
        scenarios: spec.scenarios.iter().map(scenario_info).collect(),
    }
}

/// A** (method.md section 3) with rows s^N .. s^0 and columns 1, f_1 .. f_N, symbolic (the
/// constants as names) and numeric (the constants substituted, the parameters kept).
pub fn derivation_view(d: &robc::derive::Derivation) -> Derivation {
    let big_n = d.big_n();
    let print = |m: &Matrix<Poly>, entry: &dyn Fn(&Poly) -> String| -> Vec<Vec<String>> {
        (0..m.rows)
            .map(|i| m.row(i).iter().map(entry).collect())
            .collect()
    };
    let exact = |p: &Poly| d.print(p, Style::Plain);
    let decimal = |p: &Poly| decimal(d, p);
    let mut col_labels = vec!["1".to_string()];
    col_labels.extend((1..=d.r).map(|i| {
        let k = d.r - i + 1;
        let integral = if k == 1 {
            "int e".to_string()
        } else {
            format!("int^{k} e")
        };
        format!("f{i} ({integral})")
    }));
    col_labels.extend(
        d.states
            .iter()
            .enumerate()
            .map(|(k, s)| format!("f{} ({s})", d.r + k + 1)),
    );
    Derivation {
        a_star_star: MatrixView {
            row_labels: (0..=big_n).rev().map(|p| format!("s^{p}")).collect(),
            col_labels,
            entries: print(&d.symbolic.a_star_star, &exact),
            numeric: Some(print(&d.numeric.a_star_star, &decimal)),
        },
        t: None,
        a_star: None,
        notes: vec![format!(
            "N = n + r = {} + {} = {big_n}; every entry of A** is continuous on Q (condition (i) of Theorem 1).",
            d.n, d.r
        )],
    }
}

/// A polynomial with its coefficients to 6 significant digits, as method.md section 7
/// prints A** (`0.27197*CLa + 20.5031`): highest degree first, then by the factors' names.
fn decimal(d: &robc::derive::Derivation, p: &Poly) -> String {
    if p.is_zero() {
        return "0".to_string();
    }
    let mut terms: Vec<(i64, String, f64)> = p
        .terms()
        .iter()
        .map(|(m, c)| {
            let degree = m.iter().map(|&(_, e)| i64::from(e)).sum::<i64>();
            let factors = if m.is_empty() {
                String::new()
            } else {
                d.print(&Poly::term(m.clone(), Rational::from(1)), Style::Plain)
            };
            (-degree, factors, c.to_f64())
        })
        .collect();
    terms.sort_by(|a, b| (a.0, &a.1).cmp(&(b.0, &b.1)));
    let mut out = String::new();
    for (i, (_, factors, c)) in terms.iter().enumerate() {
        let magnitude = robc::numfmt::shortest6(c.abs());
        let term = match (factors.is_empty(), magnitude.as_str()) {
            (true, _) => magnitude,
            (false, "1") => factors.clone(),
            (false, _) => format!("{magnitude}*{factors}"),
        };
        let sign = match (i, *c < 0.0) {
            (0, true) => "-",
            (0, false) => "",
            (_, true) => " - ",
            (_, false) => " + ",
        };
        out.push_str(sign);
        out.push_str(&term);
    }
    out
}

fn named(names: &[String], values: &[f64]) -> Vec<NamedValue> {
    names
        .iter()
        .zip(values)
        .map(|(name, &value)| NamedValue {
            name: name.clone(),
            value,
        })
        .collect()
}

fn at(names: &[String], values: &[f64]) -> String {
    let parts: Vec<String> = named(names, values)
        .iter()
        .map(|v| format!("{} = {}", v.name, robc::numfmt::shortest6(v.value)))
        .collect();
    parts.join(", ")
}

/// Adds T (method.md section 4) and where A* sits in A**T to the derivation view.
pub fn add_staircase(view: &mut Derivation, design: &Design) {
    let st = &design.staircase;
    let cols = st.t.first().map_or(0, Vec::len);
    view.t = Some(MatrixView {
        row_labels: view.a_star_star.col_labels.clone(),
        col_labels: (1..=cols).map(|j| format!("t{j}")).collect(),
        entries: st
            .t
            .iter()
            .map(|row| row.iter().map(|x| x.to_string()).collect())
            .collect(),
        numeric: None,
    });
    let used: Vec<String> = st
        .staircase_columns()
        .iter()
        .map(|c| format!("t{}", c + 1))
        .collect();
    view.notes.push(format!(
        "T {}: A* is the columns {} of A**T (staircase order, core of degree {} last).",
        if st.given {
            "given in the spec and checked"
        } else {
            "found by the search"
        },
        used.join(", "),
        st.core_degree
    ));
}

/// The admissible region of every eps step and the value chosen (method.md section 5).
pub fn eps_regions(design: &Design) -> Vec<EpsRegion> {
    design
        .steps
        .iter()
        .enumerate()
        .map(|(k, step)| {
            let binding = step
                .region
                .intervals
                .iter()
                .find(|(lo, hi)| lo.value < step.eps && step.eps < hi.value)
                .and_then(|(_, hi)| hi.at.as_deref());
            EpsRegion {
                step: k as u32 + 1,
                intervals: step
                    .region
                    .intervals
                    .iter()
                    .map(|(lo, hi)| Interval {
                        lo: lo.value,
                        hi: hi.value.is_finite().then_some(hi.value),
                    })
                    .collect(),
                text: step.region.display(),
                chosen: Some(step.eps),
                worst_case: binding.map(|q| at(&design.param_names, q)),
            }
        })
        .collect()
}

/// The gains f and the control law (method.md sections 2 and 5).
pub fn gains(design: &Design) -> Gains {
    let r = design.order;
    let labels = (0..design.gains.len())
        .map(|i| {
            if i < r {
                match r - i {
                    1 => "int e".to_string(),
                    k => format!("int^{k} e"),
                }
            } else {
                design.states.get(i - r).cloned().unwrap_or_default()
            }
        })
        .collect();
    Gains {
        labels,
        values: design.gains.clone(),
        law: robc::synth::control_law(design),
    }
}

/// The certificate of the independent verification (method.md section 6).
pub fn verification(c: &Certificate) -> Verification {
    let status = match c.proof {
        Proof::Proven { .. } => "certified",
        Proof::Counterexample { .. } => "counterexample",
        Proof::Undecided { .. } => "undecided",
    };
    let report = robc::verify::report(c);
    let mut lines = report.lines().map(str::to_string);
    let summary = lines.next().unwrap_or_default();
    let worst_q = match &c.proof {
        Proof::Counterexample { q, .. } | Proof::Undecided { q, .. } => q.clone(),
        Proof::Proven { .. } => c.worst_at.clone(),
    };
    Verification {
        status,
        summary,
        spectral_abscissa: Some(c.worst_spectral_abscissa),
        damping: Some(c.min_damping_ratio),
        worst_q: Some(named(&c.param_names, &worst_q)),
        details: lines.collect(),
    }
}
