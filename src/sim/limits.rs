//! Checks a design against a scenario's actuator limits (issue 5, item 3): consumes a spec,
//! gains and a scenario, simulates every run with the limits removed, and produces, per run
//! and limited state, the peak |state| and the peak |d state/dt| of the unlimited response
//! next to the bounds. If every peak is inside its bound, the limits never act, so the
//! simulated (and certified) linear behaviour is what the saturating plant does. The synthesis
//! stage can use this to keep its eps choice inside the limits (method.md section 8).

use crate::diag::Diagnostics;
use crate::ir::{ActuatorLimits, Scenario, Spec};
use crate::numeric::sort::CompactSort;
use crate::sim::core::{self, Plant};
use crate::sim::{
    MathLib, SimOptions, WithJacobian, loop_config, plant, run_points, settings, validate,
};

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
    /// The position bound the peak is compared with.
    pub bound: f64,
    /// Peak |dx/dt| of the unlimited response and the rate bound (infinite if none).
    pub peak_rate: f64,
    /// The rate bound the peak rate is compared with.
    pub rate_bound: f64,
}

impl LimitCheck {
    /// Whether the unlimited response stays strictly inside both bounds.
    pub fn within(&self) -> bool {
        self.peak < self.bound && self.peak_rate < self.rate_bound
    }
}

/// Simulates every run of `scenario` without its limits, in the loop the design declares
/// (the sampled controller when it states a rate), and compares the peaks of each
/// limited state and of its rate with the bounds. The rate is the model's exact derivative
/// at every output sample (with the fault's efficiency applied), not a difference quotient.
pub fn check(
    spec: &Spec,
    gains: &[f64],
    scenario: &Scenario,
    options: &SimOptions,
) -> Result<Vec<LimitCheck>, Diagnostics> {
    let threads = crate::numeric::parallel::threads(run_points(&spec.model, scenario).len());
    check_on(spec, gains, scenario, options, threads)
}

/// [`check`] on up to `threads` threads.
fn check_on(
    spec: &Spec,
    gains: &[f64],
    scenario: &Scenario,
    options: &SimOptions,
    threads: usize,
) -> Result<Vec<LimitCheck>, Diagnostics> {
    // The runs are independent: simulated on several cores, each as it would be alone, and
    // collected in run order (the first failing run's diagnostics, as sequentially).
    validate(spec, scenario).map_err(|d| vec![d])?;
    let jacobians = plant::Jacobians::new(options.math.table(), &spec.model);
    let points = run_points(&spec.model, scenario);
    let free = unlimited(scenario);
    let runs = crate::numeric::parallel::map(&points, threads, |(label, params)| {
        run_peaks_of(
            spec,
            gains,
            scenario,
            &free,
            label,
            params,
            options,
            jacobians.as_ref(),
            None,
            Law::AsDeclared,
        )
    });
    let mut out = Vec::new();
    for run in runs {
        out.extend(run?.checks);
    }
    Ok(out)
}

/// The scenario without its limits (what the checks simulate).
fn unlimited(scenario: &Scenario) -> Scenario {
    let mut free = scenario.clone();
    free.limits = ActuatorLimits::default();
    free
}

/// The peaks of one run.
struct RunPeaks {
    checks: Vec<LimitCheck>,
    /// Whether the run was stopped at a violation of `stop_above` before its end.
    stopped: bool,
}

/// Which control law a limit simulation runs when the design declares a controller rate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Law {
    /// The loop that flies: the sampled controller, its command held between samples and
    /// delayed as declared (what `robc simulate` and the generated simulators run). The
    /// compile's verdict on the limits ([`check_all`]) is on this loop.
    AsDeclared,
    /// The continuous-time law the eps search tunes (the sampled loop is certified
    /// separately, method.md section 6a): cheaper, since the sampled loop restarts the
    /// integrator at every sample; the final check confirms on the declared loop.
    Continuous,
}

/// Simulates one run (`label`, `params`) of `scenario` without its limits (`free`) and
/// returns the peak of each limited state and of its rate. With `stop_above = Some(m)` the
/// run stops as soon as a peak reaches m times its bound (the checks then hold the peaks so
/// far, which already violate).
#[allow(clippy::too_many_arguments)]
fn run_peaks_of(
    spec: &Spec,
    gains: &[f64],
    scenario: &Scenario,
    free: &Scenario,
    label: &str,
    params: &[f64],
    options: &SimOptions,
    jacobians: Option<&plant::Jacobians>,
    stop_above: Option<f64>,
    law: Law,
) -> Result<RunPeaks, Diagnostics> {
    let model = &spec.model;
    let n = model.states.len();
    let limited: Vec<_> = scenario
        .limits
        .entries
        .iter()
        .filter(|l| l.state < n)
        .collect();
    let math = options.math.table();
    let mut config = loop_config(math, spec, gains, free, params).map_err(|d| vec![d])?;
    if law == Law::Continuous {
        config.sampling = None;
    }
    let set = settings(free, options);
    let exact = options.exact_jacobian;
    let mut peaks = vec![(0.0f64, 0.0f64, 0.0f64); limited.len()];
    // The bounds a stopping run compares with: (low, high, rate), scaled.
    let stop: Option<Vec<(f64, f64, f64)>> = stop_above.map(|m| {
        limited
            .iter()
            .map(|l| {
                let scaled = |b: Option<f64>| b.map_or(f64::INFINITY, |b| m * b.abs());
                (scaled(l.min), scaled(l.max), scaled(l.rate))
            })
            .collect()
    });
    let result = match (
        jacobians.and_then(|j| plant::NonlinearPlant::with_jacobians(model, params, j)),
        plant::LinearPlant::new(math, model, params),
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
            let mut prog = crate::program::compile(math, model, params, &ders);
            let mut rates = |x: &[f64], u: f64, w: &[f64], out: &mut [f64]| {
                prog.run(x, u, w);
                for (k, o) in out.iter_mut().enumerate() {
                    *o = prog.out(k);
                }
            };
            let plant = WithJacobian { plant, exact };
            run_peaks(
                plant,
                &config,
                set,
                free,
                &limited,
                &mut rates,
                &mut peaks,
                stop.as_deref(),
            )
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
            run_peaks(
                plant,
                &config,
                set,
                free,
                &limited,
                &mut rates,
                &mut peaks,
                stop.as_deref(),
            )
        }
        (None, None) => Ok(core::Stats::default()),
    };
    let stopped = match result {
        Ok(_) => false,
        Err(core::Failure::Stopped { .. }) => true,
        Err(f) => return Err(vec![super::failure_diagnostic(f, free, label, set)]),
    };
    let checks = limited
        .iter()
        .zip(peaks)
        .map(|(l, (lo, hi, rate))| {
            let (peak, bound) = if -lo > hi {
                (-lo, l.min.map(f64::abs).unwrap_or(f64::INFINITY))
            } else {
                (hi, l.max.map(f64::abs).unwrap_or(f64::INFINITY))
            };
            LimitCheck {
                run: label.to_string(),
                state: l.state,
                peak,
                bound,
                peak_rate: rate,
                rate_bound: l.rate.map(f64::abs).unwrap_or(f64::INFINITY),
            }
        })
        .collect();
    Ok(RunPeaks { checks, stopped })
}

/// Runs one configuration, tracking the peaks of the limited states and their rates.
/// `rates(x, u, w, out)` writes the derivative of each limited state (in `limited`'s
/// order) into `out`.
type Rates<'a> = dyn FnMut(&[f64], f64, &[f64], &mut [f64]) + 'a;

/// With `stop` (per limited state: the low and high position bounds and the rate bound at
/// which to stop), the run ends with [`core::Failure::Stopped`] at the first block that
/// reaches one.
#[allow(clippy::too_many_arguments)]
fn run_peaks<P: Plant>(
    mut plant: P,
    config: &core::LoopConfig,
    set: core::Settings,
    scenario: &Scenario,
    limited: &[&crate::ir::Limit],
    rates: &mut Rates<'_>,
    peaks: &mut [(f64, f64, f64)],
    stop: Option<&[(f64, f64, f64)]>,
) -> Result<core::Stats, core::Failure> {
    let mut dx = vec![0.0; limited.len()];
    let mut on = |b: &core::Samples<'_>| {
        for k in 0..b.len() {
            let s = b.get(k);
            rates(s.x, s.u * b.efficiency[k], s.w, &mut dx);
            record(peaks, limited, s.x, &dx);
        }
        stop.is_none_or(|bounds| {
            peaks
                .iter()
                .zip(bounds)
                .all(|(p, b)| -p.0 < b.0 && p.1 < b.1 && p.2 < b.2)
        })
    };
    core::run_while(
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
    /// The scenario's name.
    pub scenario: String,
    /// One check per run and limited state, runs in the scenario's order.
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
/// [`SimOptions`]: the scenario's integrator at its default tolerances), a verdict of the
/// compile: with the portable functions ([`MathLib::Portable`]), the same on every platform.
pub fn check_all(spec: &Spec, gains: &[f64]) -> Result<Vec<ScenarioLimits>, Diagnostics> {
    let options = check_options();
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

/// The simulation options of the compile's limit check ([`check_all`]): the defaults (the
/// spec's integrator and tolerances) with the portable maths, the same bits everywhere.
fn check_options() -> SimOptions {
    SimOptions {
        math: MathLib::Portable,
        ..SimOptions::default()
    }
}

/// During the eps search, a candidate must keep its peaks below this fraction of each bound:
/// the search simulates at [`SEARCH_RTOL`], so the margin covers its error and the final
/// full-accuracy check ([`check_all`]) confirms.
pub const SEARCH_MARGIN: f64 = 0.98;
/// The relative tolerance of the simulations inside the eps search.
pub const SEARCH_RTOL: f64 = 1e-4;
/// How many runs the search screens every candidate on at first (the runs at the extremes
/// of the parameters); a run that rejects the chosen design joins them.
pub const SCREEN_RUNS: usize = 4;
/// The search's total budget of simulated runs, whatever the number of runs the scenarios
/// declare: once spent, further candidates count as outside the limits.
pub const SEARCH_BUDGET: usize = 400;

/// How many runs (the worst ones seen) a measurement of the search simulates.
pub const MEASURE_RUNS: usize = 2;
/// A measured run stops once a peak reaches this many times its bound: beyond, the ratio
/// only says "far outside".
const MEASURE_STOP: f64 = 4.0;

/// One run of a limited scenario, as the search simulates it.
struct SearchRun {
    scenario: usize,
    free: Scenario,
    label: String,
    params: Vec<f64>,
}

/// The actuator-limit test the pipeline hands to synthesis (method.md section 8): whether
/// given gains keep every limited state and its rate below [`SEARCH_MARGIN`] times its
/// bound in the scenario runs, simulated cheaply (Rodas5P with dense output at
/// [`SEARCH_RTOL`], the model's Jacobian programs compiled once). Screening simulates a few
/// runs ([`SCREEN_RUNS`], most recently failed first) and stops a run at its first
/// violation; confirming simulates every run and teaches the screening the run that fails.
/// A run that diverges or cannot be simulated counts as a violation. The total work is
/// bounded by [`SEARCH_BUDGET`] simulated runs (issue 14 item 4).
pub struct LimitSearch<'a> {
    spec: &'a Spec,
    options: SimOptions,
    jacobians: Option<plant::Jacobians>,
    runs: Vec<SearchRun>,
    /// Indices into `runs` screened, most recently failed first.
    screen: std::cell::RefCell<Vec<usize>>,
    /// Gains that passed the whole test.
    confirmed: std::cell::RefCell<Vec<Vec<f64>>>,
    simulated: std::cell::Cell<usize>,
    stopped_early: std::cell::Cell<usize>,
    screened: std::cell::Cell<usize>,
    confirms: std::cell::Cell<usize>,
    measured: std::cell::Cell<usize>,
    exhausted: std::cell::Cell<bool>,
}

impl<'a> LimitSearch<'a> {
    /// The test for every limited scenario of `spec` that can be simulated.
    pub fn new(spec: &'a Spec) -> LimitSearch<'a> {
        let options = SimOptions {
            integrator: Some(crate::ir::Integrator::Stiff),
            rtol: SEARCH_RTOL,
            atol: SEARCH_RTOL * 1e-3,
            dense_output: true,
            math: MathLib::Portable,
            ..SimOptions::default()
        };
        let mut runs = Vec::new();
        for (i, scenario) in spec.scenarios.iter().enumerate() {
            if scenario.limits.entries.is_empty() || validate(spec, scenario).is_err() {
                continue;
            }
            let free = unlimited(scenario);
            for (label, params) in run_points(&spec.model, scenario) {
                runs.push(SearchRun {
                    scenario: i,
                    free: free.clone(),
                    label,
                    params,
                });
            }
        }
        let screen = extreme_runs(&runs, SCREEN_RUNS);
        LimitSearch {
            spec,
            options,
            jacobians: plant::Jacobians::new(options.math.table(), &spec.model),
            runs,
            screen: std::cell::RefCell::new(screen),
            confirmed: std::cell::RefCell::new(Vec::new()),
            simulated: std::cell::Cell::new(0),
            stopped_early: std::cell::Cell::new(0),
            screened: std::cell::Cell::new(0),
            confirms: std::cell::Cell::new(0),
            measured: std::cell::Cell::new(0),
            exhausted: std::cell::Cell::new(false),
        }
    }

    /// Simulates run `i` with the given gains, stopped once a peak reaches `stop` times its
    /// bound; None when the budget is spent.
    fn simulate(
        &self,
        gains: &[f64],
        i: usize,
        stop: f64,
    ) -> Option<Result<RunPeaks, Diagnostics>> {
        if self.simulated.get() >= SEARCH_BUDGET {
            self.exhausted.set(true);
            return None;
        }
        self.simulated.set(self.simulated.get() + 1);
        let r = &self.runs[i];
        Some(run_peaks_of(
            self.spec,
            gains,
            &self.spec.scenarios[r.scenario],
            &r.free,
            &r.label,
            &r.params,
            &self.options,
            self.jacobians.as_ref(),
            Some(stop),
            Law::Continuous,
        ))
    }

    /// Whether run `i` keeps every peak below the margin (simulated, stopped at the first
    /// violation); false when the budget is spent.
    fn passes(&self, gains: &[f64], i: usize) -> bool {
        match self.simulate(gains, i, SEARCH_MARGIN) {
            Some(Ok(run)) => {
                if run.stopped {
                    self.stopped_early.set(self.stopped_early.get() + 1);
                }
                !run.stopped
                    && run.checks.iter().all(|c| {
                        c.peak < SEARCH_MARGIN * c.bound
                            && c.peak_rate < SEARCH_MARGIN * c.rate_bound
                    })
            }
            _ => false,
        }
    }

    /// The worst ratio of a peak (or a rate) to [`SEARCH_MARGIN`] times its bound in run
    /// `i` (at most 1 passes); infinite when the run cannot be simulated, None when the
    /// budget is spent.
    fn ratio(&self, gains: &[f64], i: usize) -> Option<f64> {
        Some(match self.simulate(gains, i, MEASURE_STOP)? {
            Ok(run) => {
                run.checks
                    .iter()
                    .flat_map(|c| [c.peak / c.bound, c.peak_rate / c.rate_bound])
                    .filter(|v| !v.is_nan())
                    .fold(0.0, f64::max)
                    / SEARCH_MARGIN
            }
            Err(_) => f64::INFINITY,
        })
    }

    /// Every run, the screened ones first (in the screening's order).
    fn screened_first(&self) -> Vec<usize> {
        let order = self.screen.borrow().clone();
        let rest: Vec<usize> = (0..self.runs.len())
            .filter(|i| !order.contains(i))
            .collect();
        order.into_iter().chain(rest).collect()
    }

    /// Whether every run of `order` passes; the first that fails moves to the front of the
    /// screening.
    fn all_pass(&self, gains: &[f64], order: Vec<usize>) -> bool {
        for i in order {
            if !self.passes(gains, i) {
                self.learn(i);
                return false;
            }
        }
        true
    }

    fn was_confirmed(&self, gains: &[f64]) -> bool {
        self.confirmed
            .borrow()
            .iter()
            .any(|g| g.as_slice() == gains)
    }

    /// The test as a number: the worst `LimitSearch::ratio` over the runs that were worst
    /// so far ([`MEASURE_RUNS`] of them), or (`all`) over every run, which then orders the
    /// screening list worst first. None when the budget is spent.
    pub fn measure(&self, gains: &[f64], all: bool) -> Option<f64> {
        self.measured.set(self.measured.get() + 1);
        let order = self.screen.borrow().clone();
        let list: Vec<usize> = if all {
            self.screened_first()
        } else {
            order.iter().copied().take(MEASURE_RUNS).collect()
        };
        let mut ratios = Vec::with_capacity(list.len());
        for i in list {
            ratios.push((i, self.ratio(gains, i)?));
        }
        if all {
            // Worst first; equal ratios keep the earlier order (stable sort).
            ratios.compact_sort_by(|a, b| b.1.total_cmp(&a.1));
            // The screening keeps its length: its worst runs, worst first.
            let keep = order.len();
            *self.screen.borrow_mut() = ratios.iter().map(|r| r.0).take(keep).collect();
        }
        Some(ratios.iter().map(|r| r.1).fold(0.0, f64::max))
    }

    /// Moves run `i` to the front of the screening list.
    fn learn(&self, i: usize) {
        let mut screen = self.screen.borrow_mut();
        screen.retain(|&k| k != i);
        screen.insert(0, i);
    }

    /// The screening: the screened runs, most recently failed first.
    pub fn screen(&self, gains: &[f64]) -> bool {
        if self.was_confirmed(gains) {
            return true;
        }
        self.screened.set(self.screened.get() + 1);
        let order = self.screen.borrow().clone();
        self.all_pass(gains, order)
    }

    /// The whole test: every run (the screened ones first); a failing run joins the
    /// screening.
    pub fn confirm(&self, gains: &[f64]) -> bool {
        if self.was_confirmed(gains) {
            return true;
        }
        self.confirms.set(self.confirms.get() + 1);
        if !self.all_pass(gains, self.screened_first()) {
            return false;
        }
        self.confirmed.borrow_mut().push(gains.to_vec());
        true
    }

    /// What the search did, in one line for the report.
    pub fn account(&self) -> String {
        format!(
            "limit-aware search: {} candidate designs measured, {} screened on {} of {} runs, \
             {} confirmed on every run; {} runs simulated ({} stopped at their first \
             violation){}",
            self.measured.get(),
            self.screened.get(),
            self.screen.borrow().len().min(self.runs.len()),
            self.runs.len(),
            self.confirms.get(),
            self.simulated.get(),
            self.stopped_early.get(),
            if self.exhausted.get() {
                format!("; the budget of {SEARCH_BUDGET} simulated runs was spent")
            } else {
                String::new()
            }
        )
    }
}

/// Up to `count` runs at the extremes of the parameters: for each parameter in turn the run
/// with its smallest and then its largest value, without repeats.
fn extreme_runs(runs: &[SearchRun], count: usize) -> Vec<usize> {
    let dims = runs.first().map_or(0, |r| r.params.len());
    let mut out: Vec<usize> = Vec::new();
    let push = |i: usize, out: &mut Vec<usize>| {
        if out.len() < count && !out.contains(&i) {
            out.push(i);
        }
    };
    for p in 0..dims {
        let by = |a: &&SearchRun, b: &&SearchRun| a.params[p].total_cmp(&b.params[p]);
        let indexed: Vec<(usize, &SearchRun)> = runs.iter().enumerate().collect();
        if let Some((i, _)) = indexed.iter().min_by(|a, b| by(&a.1, &b.1)) {
            push(*i, &mut out);
        }
        if let Some((i, _)) = indexed.iter().max_by(|a, b| by(&a.1, &b.1)) {
            push(*i, &mut out);
        }
    }
    for i in 0..runs.len() {
        push(i, &mut out);
    }
    out
}

/// A value in the state's unit, with degrees added for radians.
fn show(v: f64, unit: &str) -> String {
    let base = format!("{} {unit}", crate::numfmt::significant(v, 4));
    match unit {
        "rad" => format!(
            "{base} = {} deg",
            crate::numfmt::significant(v.to_degrees(), 4)
        ),
        "rad/s" => format!(
            "{base} = {} deg/s",
            crate::numfmt::significant(v.to_degrees(), 4)
        ),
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
    match super::sampling(spec) {
        Some(sampled) => s.push_str(&format!(
            "Actuator limits (simulated with the designed gains, limits removed, in the loop \
             that flies: the sampled controller every {} s, its command held{}):\n",
            sampled.period,
            if sampled.delay == 1 {
                " and applied one sample late"
            } else {
                ""
            }
        )),
        None => {
            s.push_str("Actuator limits (simulated with the designed gains, limits removed):\n")
        }
    }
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

/// The JSON field "limits": one object per limited scenario, {"scenario", "within",
/// "runs": [{"run", "state", "peak", "bound", "peak_rate", "rate_bound", "within"}]} in SI
/// units of the state; an absent bound is null.
pub fn to_json(spec: &Spec, limits: &[ScenarioLimits]) -> serde_json::Value {
    crate::view::to_value(&view(spec, limits))
}

/// The checks as the view of their JSON section ([`to_json`]).
pub fn view(spec: &Spec, limits: &[ScenarioLimits]) -> Vec<crate::view::ScenarioLimits> {
    limits
        .iter()
        .map(|sl| crate::view::ScenarioLimits {
            scenario: sl.scenario.clone(),
            within: sl.within(),
            runs: sl
                .checks
                .iter()
                .map(|c| crate::view::LimitRun {
                    run: c.run.clone(),
                    state: spec.model.states[c.state].name.clone(),
                    peak: c.peak,
                    bound: c.bound,
                    peak_rate: c.peak_rate,
                    rate_bound: c.rate_bound,
                    within: c.within(),
                })
                .collect(),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The runs simulated on several threads give the checks of one thread, bit for bit and
    /// in run order (examples/f16.rt: three runs of the paper's scenario).
    #[test]
    fn threads_do_not_change_the_checks() {
        let source = std::fs::read_to_string("examples/f16.rt").expect("the F-16 example");
        let spec = crate::check(&source).expect("it checks");
        let gains = [4450.0, 2250.0, 0.0, -300.0];
        let options = check_options();
        let scenario = &spec.scenarios[0];
        let one = check_on(&spec, &gains, scenario, &options, 1).expect("simulates");
        assert_eq!(one.len(), 3, "{one:?}");
        for threads in [2, 3] {
            let many = check_on(&spec, &gains, scenario, &options, threads).expect("simulates");
            assert_eq!(format!("{many:?}"), format!("{one:?}"), "{threads} threads");
        }
    }
}
