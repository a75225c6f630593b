//! Checks a design against a scenario's actuator limits (issue 5, item 3): consumes a spec,
//! gains and a scenario, simulates every run with the limits removed, and produces, per run
//! and limited state, the peak |state| and the peak |d state/dt| of the unlimited response
//! next to the bounds. If every peak is inside its bound, the limits never act, so the
//! simulated (and certified) linear behaviour is what the saturating plant does. The synthesis
//! stage can use this to keep its eps choice inside the limits (method.md section 8).

use crate::diag::Diagnostics;
use crate::ir::{Limits, Scenario, Spec};
use crate::sim::core::{self, Plant};
use crate::sim::{SimOptions, WithJacobian, eval, loop_config, run_points, settings, validate};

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
    let jacobians = eval::Jacobians::new(&spec.model);
    check_until(
        spec,
        gains,
        scenario,
        options,
        jacobians.as_ref(),
        &mut |_| true,
    )
}

/// [`check`] with the model's Jacobian programs compiled beforehand (`None` for a model
/// without a nonlinear form), calling `go_on` with each run's checks as soon as the run is
/// done and stopping (with the checks so far) when it returns false.
fn check_until(
    spec: &Spec,
    gains: &[f64],
    scenario: &Scenario,
    options: &SimOptions,
    jacobians: Option<&eval::Jacobians>,
    go_on: &mut dyn FnMut(&[LimitCheck]) -> bool,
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
        let exact = options.exact_jacobian;
        let mut peaks = vec![(0.0f64, 0.0f64, 0.0f64); limited.len()];
        let result = match (
            jacobians.and_then(|j| eval::NonlinearPlant::with_jacobians(model, &params, j)),
            eval::LinearPlant::new(model, &params),
        ) {
            (Some(plant), _) => {
                // The rates of the limited states only: a program with just their
                // derivatives (an actuator's is usually a few instructions), evaluated at
                // every sample. Same operations as in the full program, so the same values.
                let ders: Vec<&crate::ir::Expr> = model
                    .nonlinear
                    .iter()
                    .flat_map(|nl| limited.iter().filter_map(|l| nl.der.get(l.state)))
                    .collect();
                let mut prog = eval::compile(model, &params, &ders);
                let mut rates = |x: &[f64], u: f64, w: &[f64], out: &mut [f64]| {
                    prog.run(x, u, w);
                    for (k, o) in out.iter_mut().enumerate() {
                        *o = prog.out(k);
                    }
                };
                let plant = WithJacobian { plant, exact };
                run_peaks(plant, &config, set, &free, &limited, &mut rates, &mut peaks)
            }
            (None, Some(plant)) => {
                let mut rate_plant = plant.clone();
                let mut dx = vec![0.0; n];
                let mut rates = |x: &[f64], u: f64, w: &[f64], out: &mut [f64]| {
                    rate_plant.derivatives(x, u, w, &mut dx);
                    for (o, l) in out.iter_mut().zip(&limited) {
                        *o = dx[l.state];
                    }
                };
                let plant = WithJacobian { plant, exact };
                run_peaks(plant, &config, set, &free, &limited, &mut rates, &mut peaks)
            }
            (None, None) => Ok(core::Stats::default()),
        };
        if let Err(f) = result {
            return Err(vec![super::failure_diagnostic(f, &free, &label, set)]);
        }
        let first = out.len();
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
        if !go_on(&out[first..]) {
            break;
        }
    }
    Ok(out)
}

/// Runs one configuration, tracking the peaks of the limited states and their rates.
/// `rates(x, u, w, out)` writes the derivative of each limited state (in `limited`'s
/// order) into `out`.
type Rates<'a> = dyn FnMut(&[f64], f64, &[f64], &mut [f64]) + 'a;

fn run_peaks<P: Plant>(
    mut plant: P,
    config: &core::LoopConfig,
    set: core::Settings,
    scenario: &Scenario,
    limited: &[&crate::ir::Limit],
    rates: &mut Rates<'_>,
    peaks: &mut [(f64, f64, f64)],
) -> Result<core::Stats, core::Failure> {
    let mut dx = vec![0.0; limited.len()];
    let mut on = |b: &core::Samples<'_>| {
        for k in 0..b.len() {
            let s = b.get(k);
            rates(s.x, s.u * b.efficiency[k], s.w, &mut dx);
            record(peaks, limited, s.x, &dx);
        }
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

/// Tracks (lowest x, highest x, peak |dx|) per limited state; `dx` holds the limited
/// states' rates in `limited`'s order.
fn record(peaks: &mut [(f64, f64, f64)], limited: &[&crate::ir::Limit], x: &[f64], dx: &[f64]) {
    for ((p, l), d) in peaks.iter_mut().zip(limited).zip(dx) {
        p.0 = p.0.min(x[l.state]);
        p.1 = p.1.max(x[l.state]);
        p.2 = p.2.max(d.abs());
    }
}

/// The limit checks of one scenario (issue 5 item 3): every run and limited state.
#[derive(Clone, Debug, PartialEq)]
pub struct ScenarioLimits {
    pub scenario: String,
    pub checks: Vec<LimitCheck>,
}

impl ScenarioLimits {
    /// Whether every run keeps every limited state strictly inside its bounds.
    pub fn within(&self) -> bool {
        self.checks.iter().all(LimitCheck::within)
    }
}

/// Whether any scenario of `spec` limits a state's position or rate.
pub fn has_limits(spec: &Spec) -> bool {
    spec.scenarios.iter().any(|s| !s.limits.entries.is_empty())
}

/// The full-accuracy check of `gains` against every scenario that has limits (default
/// [`SimOptions`]: the scenario's integrator at its default tolerances).
pub fn check_all(spec: &Spec, gains: &[f64]) -> Result<Vec<ScenarioLimits>, Diagnostics> {
    let options = SimOptions::default();
    let mut out = Vec::new();
    for scenario in spec
        .scenarios
        .iter()
        .filter(|s| !s.limits.entries.is_empty())
    {
        out.push(ScenarioLimits {
            scenario: scenario.name.clone(),
            checks: check(spec, gains, scenario, &options)?,
        });
    }
    Ok(out)
}

/// During the eps search, a candidate must keep its peaks below this fraction of each bound:
/// the search simulates at [`SEARCH_RTOL`], so the margin covers its error and the final
/// full-accuracy check ([`check_all`]) confirms.
pub const SEARCH_MARGIN: f64 = 0.98;
/// The relative tolerance of the simulations inside the eps search.
pub const SEARCH_RTOL: f64 = 1e-5;

/// The feasibility test the pipeline hands to synthesis (method.md section 8): for given
/// gains, every run of every limited scenario, simulated cheaply (the stiff default,
/// Rodas5P, with dense output at [`SEARCH_RTOL`]), keeps each limited state and its rate
/// below [`SEARCH_MARGIN`] times the bound. A run that diverges or cannot be simulated is
/// infeasible. The model's Jacobian programs are compiled once, here, for every candidate
/// the search tests.
pub fn feasibility(spec: &Spec) -> impl Fn(&[f64]) -> bool + '_ {
    let options = SimOptions {
        integrator: Some(crate::ir::Integrator::Stiff),
        rtol: SEARCH_RTOL,
        atol: SEARCH_RTOL * 1e-3,
        dense_output: true,
        ..SimOptions::default()
    };
    let jacobians = eval::Jacobians::new(&spec.model);
    let inside = |c: &LimitCheck| {
        c.peak < SEARCH_MARGIN * c.bound && c.peak_rate < SEARCH_MARGIN * c.rate_bound
    };
    move |gains: &[f64]| {
        // One run outside the limits decides: the remaining runs are not simulated.
        let mut ok = true;
        spec.scenarios
            .iter()
            .filter(|s| !s.limits.entries.is_empty())
            .all(|scenario| {
                let mut go_on = |run: &[LimitCheck]| {
                    ok = run.iter().all(inside);
                    ok
                };
                check_until(
                    spec,
                    gains,
                    scenario,
                    &options,
                    jacobians.as_ref(),
                    &mut go_on,
                )
                .is_ok()
                    && ok
            })
    }
}

/// A value in the state's unit, with degrees added for radians.
fn show(v: f64, unit: &str) -> String {
    let base = format!("{} {unit}", crate::synth::sig(v, 4));
    match unit {
        "rad" => format!("{base} = {} deg", crate::synth::sig(v.to_degrees(), 4)),
        "rad/s" => format!("{base} = {} deg/s", crate::synth::sig(v.to_degrees(), 4)),
        _ => base,
    }
}

fn bound_text(v: f64, unit: &str) -> String {
    if v.is_finite() {
        show(v, unit)
    } else {
        "none".into()
    }
}

/// The human report section: per scenario, whether every run stays within its limits, then
/// one line per run and limited state with the peaks against the bounds.
pub fn report(spec: &Spec, limits: &[ScenarioLimits]) -> String {
    let mut s = String::new();
    if limits.is_empty() {
        return s;
    }
    s.push_str("Actuator limits (simulated with the designed gains, limits removed):\n");
    for sl in limits {
        s.push_str(&format!(
            "  scenario {}: {}\n",
            sl.scenario,
            if sl.within() {
                "every run stays within its limits"
            } else {
                "LIMITS VIOLATED: the unlimited response exceeds a bound (the limits act and the certified linear behaviour does not apply)"
            }
        ));
        for c in &sl.checks {
            let st = &spec.model.states[c.state];
            let unit = st.unit.as_deref().unwrap_or("");
            let rate_unit = if unit.is_empty() {
                "1/s".to_string()
            } else {
                format!("{unit}/s")
            };
            s.push_str(&format!(
                "    run {}: |{}| <= {} (limit {}), |{}'| <= {} (limit {}){}\n",
                c.run,
                st.name,
                show(c.peak, unit),
                bound_text(c.bound, unit),
                st.name,
                show(c.peak_rate, &rate_unit),
                bound_text(c.rate_bound, &rate_unit),
                if c.within() { "" } else { "  VIOLATED" }
            ));
        }
    }
    s
}

fn num(x: f64) -> serde_json::Value {
    serde_json::Number::from_f64(x)
        .map(serde_json::Value::Number)
        .unwrap_or(serde_json::Value::Null)
}

/// The JSON field "limits": one object per limited scenario, {"scenario", "within",
/// "runs": [{"run", "state", "peak", "bound", "peak_rate", "rate_bound", "within"}]} in SI
/// units of the state; an absent bound is null.
pub fn to_json(spec: &Spec, limits: &[ScenarioLimits]) -> serde_json::Value {
    serde_json::Value::Array(
        limits
            .iter()
            .map(|sl| {
                serde_json::json!({
                    "scenario": sl.scenario,
                    "within": sl.within(),
                    "runs": sl.checks.iter().map(|c| serde_json::json!({
                        "run": c.run,
                        "state": spec.model.states[c.state].name,
                        "peak": num(c.peak),
                        "bound": num(c.bound),
                        "peak_rate": num(c.peak_rate),
                        "rate_bound": num(c.rate_bound),
                        "within": c.within(),
                    })).collect::<Vec<_>>(),
                })
            })
            .collect(),
    )
}
