//! The checked model (`robc::ir::Spec`) summarised for the page's model view.

use crate::schema::{ModelSummary, Param, Quantity, ScenarioInfo, SignalInfo};
use num_traits::ToPrimitive;
use robc::ir::{EpsChoice, Scenario, Signal, Spec};

fn f64_of(r: &num_rational::BigRational) -> f64 {
    // Exact rationals from decimal literals always have an f64 approximation; an absurdly
    // large one becomes infinity, which JSON shows as null.
    r.to_f64().unwrap_or(f64::NAN)
}

fn signal(s: &Signal) -> SignalInfo {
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
