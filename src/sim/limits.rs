//! Checks a design against a scenario's actuator limits (issue 5, item 3): consumes a spec,
//! gains and a scenario, simulates every run with the limits removed, and produces, per run
//! and limited state, the peak |state| and the peak |d state/dt| of the unlimited response
//! next to the bounds. If every peak is inside its bound, the limits never act, so the
//! simulated (and certified) linear behaviour is what the saturating plant does. The synthesis
//! stage can use this to keep its eps choice inside the limits (method.md section 8).

use crate::diag::Diagnostics;
use crate::ir::{Limits, Scenario, Spec};
use crate::sim::core::{self, Plant};
use crate::sim::{SimOptions, eval, loop_config, run_points, settings, validate};

/// One limited state in one run.
#[derive(Clone, Debug, PartialEq)]
pub struct LimitCheck {
    /// The run label (`CLa=1.5`).
    pub run: String,
    /// Index of the state.
    pub state: usize,
    /// Peak |x| of the unlimited response, and the position bound max(|min|, |max|)
    /// that applies on the side where the peak is (infinite when there is none).
    pub peak: f64,
    pub bound: f64,
    /// Peak |dx/dt| of the unlimited response and the rate bound (infinite if none).
    pub peak_rate: f64,
    pub rate_bound: f64,
}

impl LimitCheck {
    /// Whether the unlimited response stays strictly inside both bounds.
    pub fn within(&self) -> bool {
        self.peak < self.bound && self.peak_rate < self.rate_bound
    }
}

/// Simulates every run of `scenario` without its limits and compares the peaks of each
/// limited state and of its rate with the bounds. The rate is the model's exact derivative
/// at every output sample (with the fault's efficiency applied), not a difference quotient.
pub fn check(
    spec: &Spec,
    gains: &[f64],
    scenario: &Scenario,
    options: &SimOptions,
) -> Result<Vec<LimitCheck>, Diagnostics> {
    validate(spec, scenario).map_err(|d| vec![d])?;
    let model = &spec.model;
    let n = model.states.len();
    let mut free = scenario.clone();
    free.limits = Limits::default();
    let limited: Vec<_> = scenario
        .limits
        .entries
        .iter()
        .filter(|l| l.state < n)
        .collect();
    let mut out = Vec::new();
    for (label, params) in run_points(model, scenario) {
        let config = loop_config(spec, gains, &free, &params).map_err(|d| vec![d])?;
        let set = settings(&free, options);
        let mut peaks = vec![(0.0f64, 0.0f64, 0.0f64); limited.len()];
        let result = match (
            eval::NonlinearPlant::new(model, &params),
            eval::LinearPlant::new(model, &params),
        ) {
            (Some(plant), _) => run_peaks(plant, &config, set, &free, &limited, &mut peaks),
            (None, Some(plant)) => run_peaks(plant, &config, set, &free, &limited, &mut peaks),
            (None, None) => Ok(core::Stats::default()),
        };
        if let Err(f) = result {
            return Err(vec![super::failure_diagnostic(f, &free, &label, set)]);
        }
        for (l, (lo, hi, rate)) in limited.iter().zip(peaks) {
            let (peak, bound) = if -lo > hi {
                (-lo, l.min.map(f64::abs).unwrap_or(f64::INFINITY))
            } else {
                (hi, l.max.map(f64::abs).unwrap_or(f64::INFINITY))
            };
            out.push(LimitCheck {
                run: label.clone(),
                state: l.state,
                peak,
                bound,
                peak_rate: rate,
                rate_bound: l.rate.map(f64::abs).unwrap_or(f64::INFINITY),
            });
        }
    }
    Ok(out)
}

/// Runs one configuration, tracking the peaks of the limited states and their rates.
fn run_peaks<P: Plant + Clone>(
    mut plant: P,
    config: &core::LoopConfig,
    set: core::Settings,
    scenario: &Scenario,
    limited: &[&crate::ir::Limit],
    peaks: &mut [(f64, f64, f64)],
) -> Result<core::Stats, core::Failure> {
    let mut rate_plant = plant.clone();
    let mut dx = vec![0.0; plant.n_states()];
    let mut on = |s: &core::Sample<'_>| {
        let ua = s.u * config.efficiency(s.t);
        rate_plant.derivatives(s.x, ua, s.w, &mut dx);
        record(peaks, limited, s.x, &dx);
    };
    core::run(
        &mut plant,
        config,
        set,
        scenario.duration,
        scenario.step,
        &mut on,
    )
}

/// Tracks (lowest x, highest x, peak |dx|) per limited state.
fn record(peaks: &mut [(f64, f64, f64)], limited: &[&crate::ir::Limit], x: &[f64], dx: &[f64]) {
    for (p, l) in peaks.iter_mut().zip(limited) {
        p.0 = p.0.min(x[l.state]);
        p.1 = p.1.max(x[l.state]);
        p.2 = p.2.max(dx[l.state].abs());
    }
}
