//! Simulation of scenarios: consumes an [`ir::Spec`], the designed gains and one
//! [`ir::Scenario`]; produces a [`Trace`] (one sampled trajectory per run of the uncertain
//! parameters), which [`csv`] writes as CSV and [`plot`] draws as SVG (method.md sections 2,
//! 7 and 9; issue 5).
//!
//! The closed loop is simulated in original coordinates: the plant (its nonlinear form if
//! the spec has one, else the linear form) with r integrators of e = y - y_r and the static
//! law `u = sum f_i I^(r-i+1)[e] + f_state (x - x_op)` (method.md section 2). The numerical
//! work is in [`core`], a self-contained file that code generation emits verbatim; this
//! module only translates the IR into it (`crate::program` compiles the model's expressions).
//!
//! Default integrator: Rodas5P, an L-stable Rosenbrock method of order 5 with step-size
//! control and the exact Jacobian of the compiled model ([`core::Method`] documents all
//! four methods and their error control). It stops exactly
//! at every breakpoint (fault edges, signal starts and stops) and samples the output times
//! in between from its continuous extension ([`SimOptions::dense_output`]).
//!
//! Output is streamed: [`simulate_into`] hands every sample to a [`Sink`] as the integrator
//! produces it, run by run, so `robc simulate` writes the CSV row by row ([`csv::Writer`])
//! and keeps only the decimated lines its plots draw ([`plot::Keeper`]); memory does not
//! grow with the number of samples (docs/language.md, "Limits"). [`simulate`] is the same
//! path with a sink that keeps everything, for callers that want the whole [`Trace`].
//!
//! With a `controller { rate ... }` in the design ([`sampling`]) the loop is the one that
//! flies: the discrete controller of the generated `Controller::step` at every sample
//! instant, its command held (and with a delay applied one sample late) in between, the
//! plant integrated continuously ([`core::run_while`]).
#![warn(missing_docs)]

pub mod core;
pub mod csv;
pub mod limits;
pub mod plant;
pub mod plot;
// The terminal bar reads the clock, which wasm32-unknown-unknown does not have.
#[cfg(not(target_arch = "wasm32"))]
pub mod progress;

use crate::diag::{Diagnostic, Diagnostics, Span};
use crate::ir::{self, Integrator, Model, Run, RunValue, Scenario, SignalShape, Spec};
use crate::numeric::sort::CompactSort;
use std::io;

use self::core::{Failure, LoopConfig, Math, Method, Plant, Settings, Signal, StateLimit, Stats};
use crate::numeric::math;
use crate::program;

/// Default relative tolerance of the adaptive methods. With dense output it keeps the
/// paper scenario's alpha within about 1e-10 of a tight reference at every sample and
/// 1e-11 at 10 s (Rodas5P; docs/performance.md), and the closed-form tests within 1e-8
/// relative.
pub const DEFAULT_RTOL: f64 = 1e-8;
/// Default absolute tolerance of the adaptive methods.
pub const DEFAULT_ATOL: f64 = 1e-11;
/// |state| above this is reported as divergence.
pub const BLOW_UP: f64 = 1e10;

/// [`core::Math`] with robc's portable functions ([`crate::numeric::math`]): the same bits
/// on every platform, natively and in WebAssembly.
pub const PORTABLE: Math = Math {
    exp: math::exp,
    ln: math::ln,
    sin: math::sin,
    cos: math::cos,
    tan: math::tan,
    atan: math::atan,
    tanh: math::tanh,
    atan2: math::atan2,
    powf: math::powf,
    powi: math::powi,
};

/// Which transcendental functions a simulation calls ([`SimOptions::math`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MathLib {
    /// The standard library's ([`Math::STD`]): what the generated plants and simulators
    /// call, so `robc simulate` reproduces them bit for bit, and what a user's program
    /// computes on its platform.
    #[default]
    Std,
    /// robc's portable functions ([`PORTABLE`]): the simulations that decide a design or a
    /// verdict (the actuator-limit search and check), so that the CLI, a build script and the
    /// playground find the same gains bit for bit.
    Portable,
}

impl MathLib {
    /// The table of functions.
    pub fn table(self) -> &'static Math {
        match self {
            MathLib::Std => &Math::STD,
            MathLib::Portable => &PORTABLE,
        }
    }
}

/// Options that are not part of the scenario.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimOptions {
    /// Overrides the scenario's `integrator` (default: the scenario's, else Rodas5P).
    pub integrator: Option<Integrator>,
    /// Relative tolerance of the adaptive methods (default [`DEFAULT_RTOL`]); RK4 ignores it.
    pub rtol: f64,
    /// Absolute tolerance of the adaptive methods, the same for every component of the
    /// closed-loop state (default [`DEFAULT_ATOL`]); RK4 ignores it.
    pub atol: f64,
    /// RK4's fixed step; default the scenario's output step.
    pub rk4_step: Option<f64>,
    /// Most integrator steps per run (accepted ones; every step for RK4) before the run
    /// fails with E0502 (default 50 million).
    pub max_steps: u64,
    /// Rosenbrock methods only: sample output times from the continuous extension instead
    /// of stopping at each (see [`core::Settings::dense`]). On by default; `false` stops
    /// the integrator exactly at every output sample (`robc simulate --no-dense`).
    pub dense_output: bool,
    /// Rosenbrock methods only: use the plant's exact Jacobian (forward-mode differentiation
    /// of the compiled model, `crate::program::compile_with_gradient`) instead of finite
    /// differences. On by default; the simulators robc generates print the same program, so
    /// `robc simulate` and generated code agree bit for bit. Off, each step needs n + r + 1
    /// more evaluations of the model.
    pub exact_jacobian: bool,
    /// The transcendental functions: the standard library's by default (see [`MathLib`]).
    pub math: MathLib,
}

impl Default for SimOptions {
    fn default() -> SimOptions {
        SimOptions {
            integrator: None,
            rtol: DEFAULT_RTOL,
            atol: DEFAULT_ATOL,
            rk4_step: None,
            max_steps: 50_000_000,
            dense_output: true,
            exact_jacobian: true,
            math: MathLib::Std,
        }
    }
}

/// A compiled plant with its exact Jacobian switched on or off
/// ([`SimOptions::exact_jacobian`]); without it the core differentiates numerically.
#[derive(Clone)]
pub(crate) struct WithJacobian<P> {
    pub(crate) plant: P,
    pub(crate) exact: bool,
}

impl<P: Plant> Plant for WithJacobian<P> {
    fn n_states(&self) -> usize {
        self.plant.n_states()
    }
    fn n_disturbances(&self) -> usize {
        self.plant.n_disturbances()
    }
    fn derivatives(&mut self, x: &[f64], u: f64, w: &[f64], dx: &mut [f64]) {
        self.plant.derivatives(x, u, w, dx)
    }
    fn output(&mut self, x: &[f64], w: &[f64]) -> f64 {
        self.plant.output(x, w)
    }
    fn jacobian(
        &mut self,
        x: &[f64],
        u: f64,
        w: &[f64],
        dx: &mut [f64],
        jx: &mut [f64],
        ju: &mut [f64],
    ) -> bool {
        self.exact && self.plant.jacobian(x, u, w, dx, jx, ju)
    }
    fn output_gradient(&mut self, x: &[f64], w: &[f64], g: &mut [f64]) -> bool {
        self.exact && self.plant.output_gradient(x, w, g)
    }
    fn math(&self) -> Math {
        self.plant.math()
    }
}

/// One run of a scenario: sampled signals, one entry per output time.
#[derive(Clone, Debug, PartialEq)]
pub struct RunTrace {
    /// `CLa=1.5`, or `q1=1 q2=3` for several parameters: the uncertain values of this run.
    pub label: String,
    /// The values of all uncertain parameters in this run, in declaration order.
    pub params: Vec<f64>,
    /// The output times in seconds: 0, step, 2 step, ..., the last clipped to the duration.
    pub t: Vec<f64>,
    /// `states[i][k]`: state i at sample k.
    pub states: Vec<Vec<f64>>,
    /// The controller's command (before efficiency faults).
    pub input: Vec<f64>,
    /// The reference y_r at each sample, in absolute output units.
    pub reference: Vec<f64>,
    /// e = y - y_r.
    pub error: Vec<f64>,
    /// `disturbances[j][k]`: disturbance j at sample k.
    pub disturbances: Vec<Vec<f64>>,
    /// The product of the active faults' efficiencies (1 without a fault).
    pub efficiency: Vec<f64>,
    /// The integrator's counters for the run.
    pub stats: Stats,
}

/// A name with its unit, for headers and axis labels.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Channel {
    /// The name in the spec.
    pub name: String,
    /// The bracketed unit of the spec, without brackets; None when not given.
    pub unit: Option<String>,
}

/// All runs of one scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Trace {
    /// The model's name.
    pub model: String,
    /// The scenario's name.
    pub scenario: String,
    /// The scenario's quoted title, without quotes; None when not given.
    pub title: Option<String>,
    /// The plant states, in declaration order.
    pub states: Vec<Channel>,
    /// The control input u.
    pub input: Channel,
    /// The tracked output y: its unit is the state's when `output NAME` names a state, else
    /// None.
    pub output: Channel,
    /// Index of the output among the states when `output NAME` names a state.
    pub output_state: Option<usize>,
    /// The disturbance inputs, in declaration order.
    pub disturbances: Vec<Channel>,
    /// The states the scenario gives a rate limit, in state order (their rates get a panel
    /// of the response plot, like the elevator rate of the paper's Fig. 4).
    pub rate_limited: Vec<usize>,
    /// The integration method (the scenario's, or [`SimOptions::integrator`]).
    pub method: Method,
    /// The runs, in the order of [`run_points`]; none in an [`outline`].
    pub runs: Vec<RunTrace>,
}

/// A run about to start, as a [`Sink`] is told of it.
#[derive(Clone, Copy, Debug)]
pub struct RunStart<'a> {
    /// The run's place among the scenario's runs (0 first).
    pub index: usize,
    /// How many runs the scenario has.
    pub runs: usize,
    /// The run's label, as [`RunTrace::label`].
    pub label: &'a str,
    /// The values of all uncertain parameters in the run, in declaration order.
    pub params: &'a [f64],
    /// How many rows the run has when it succeeds (a failed run stops early).
    pub samples: usize,
}

/// One output sample of a run: the columns of a CSV row.
#[derive(Clone, Copy, Debug)]
pub struct Row<'a> {
    /// The sample's time, seconds.
    pub t: f64,
    /// The plant states.
    pub x: &'a [f64],
    /// The controller's command (before efficiency faults).
    pub u: f64,
    /// The reference y_r, in absolute output units.
    pub reference: f64,
    /// e = y - y_r.
    pub error: f64,
    /// The product of the active faults' efficiencies.
    pub efficiency: f64,
    /// The disturbances.
    pub w: &'a [f64],
}

/// Where a simulation's samples go, as they are computed: one `begin_run`, its rows in
/// time order, then `end_run` if the run succeeded. After a run fails the remaining runs
/// are still simulated (to report every failure) but their rows go nowhere, since the
/// output is not used. An error stops the simulation ([`SimError::Io`]).
pub trait Sink {
    /// A run starts; its rows follow.
    fn begin_run(&mut self, run: &RunStart<'_>) -> io::Result<()>;
    /// The next output sample of the current run.
    fn row(&mut self, row: &Row<'_>) -> io::Result<()>;
    /// The current run succeeded, with these integrator counters; the default does nothing.
    fn end_run(&mut self, _stats: &Stats) -> io::Result<()> {
        Ok(())
    }
}

/// Both sinks get every call, `.0` first (the CSV writer and the plot keeper of
/// `robc simulate`).
pub struct Tee<A, B>(pub A, pub B);

impl<A: Sink, B: Sink> Sink for Tee<A, B> {
    fn begin_run(&mut self, run: &RunStart<'_>) -> io::Result<()> {
        self.0.begin_run(run)?;
        self.1.begin_run(run)
    }
    fn row(&mut self, row: &Row<'_>) -> io::Result<()> {
        self.0.row(row)?;
        self.1.row(row)
    }
    fn end_run(&mut self, stats: &Stats) -> io::Result<()> {
        self.0.end_run(stats)?;
        self.1.end_run(stats)
    }
}

impl<S: Sink + ?Sized> Sink for &mut S {
    fn begin_run(&mut self, run: &RunStart<'_>) -> io::Result<()> {
        (**self).begin_run(run)
    }
    fn row(&mut self, row: &Row<'_>) -> io::Result<()> {
        (**self).row(row)
    }
    fn end_run(&mut self, stats: &Stats) -> io::Result<()> {
        (**self).end_run(stats)
    }
}

/// A sink that is not there (`robc simulate` without `--plot`) takes everything and keeps
/// nothing.
impl<S: Sink> Sink for Option<S> {
    fn begin_run(&mut self, run: &RunStart<'_>) -> io::Result<()> {
        self.as_mut().map_or(Ok(()), |s| s.begin_run(run))
    }
    fn row(&mut self, row: &Row<'_>) -> io::Result<()> {
        self.as_mut().map_or(Ok(()), |s| s.row(row))
    }
    fn end_run(&mut self, stats: &Stats) -> io::Result<()> {
        self.as_mut().map_or(Ok(()), |s| s.end_run(stats))
    }
}

/// Drops everything (the runs after a failed one).
struct Discard;

impl Sink for Discard {
    fn begin_run(&mut self, _run: &RunStart<'_>) -> io::Result<()> {
        Ok(())
    }
    fn row(&mut self, _row: &Row<'_>) -> io::Result<()> {
        Ok(())
    }
}

/// Keeps every sample: the in-memory [`RunTrace`]s of [`simulate`] and [`simulate_run`].
#[derive(Default)]
struct Collect {
    runs: Vec<RunTrace>,
}

impl Sink for Collect {
    fn begin_run(&mut self, run: &RunStart<'_>) -> io::Result<()> {
        let count = run.samples;
        let column = || Vec::with_capacity(count);
        self.runs.push(RunTrace {
            label: run.label.to_string(),
            params: run.params.to_vec(),
            t: column(),
            states: Vec::new(),
            input: column(),
            reference: column(),
            error: column(),
            disturbances: Vec::new(),
            efficiency: column(),
            stats: Stats::default(),
        });
        Ok(())
    }
    fn row(&mut self, row: &Row<'_>) -> io::Result<()> {
        let Some(tr) = self.runs.last_mut() else {
            return Ok(());
        };
        if tr.t.is_empty() {
            // The widths are known with the first row. (`vec![v; n]` would clone the
            // capacity away.)
            let count = tr.input.capacity();
            tr.states = (0..row.x.len())
                .map(|_| Vec::with_capacity(count))
                .collect();
            tr.disturbances = (0..row.w.len())
                .map(|_| Vec::with_capacity(count))
                .collect();
        }
        tr.t.push(row.t);
        for (column, &v) in tr.states.iter_mut().zip(row.x) {
            column.push(v);
        }
        tr.input.push(row.u);
        tr.reference.push(row.reference);
        tr.error.push(row.error);
        for (column, &v) in tr.disturbances.iter_mut().zip(row.w) {
            column.push(v);
        }
        tr.efficiency.push(row.efficiency);
        Ok(())
    }
    fn end_run(&mut self, stats: &Stats) -> io::Result<()> {
        if let Some(tr) = self.runs.last_mut() {
            tr.stats = *stats;
        }
        Ok(())
    }
}

/// Feeds a trace that is already in memory to a sink, as [`simulate_into`] would have: the
/// CSV and the plots of a [`Trace`] are the streamed ones, by the same code.
pub fn replay(trace: &Trace, sink: &mut dyn Sink) -> io::Result<()> {
    let mut x = Vec::new();
    let mut w = Vec::new();
    for (index, run) in trace.runs.iter().enumerate() {
        sink.begin_run(&RunStart {
            index,
            runs: trace.runs.len(),
            label: &run.label,
            params: &run.params,
            samples: run.t.len(),
        })?;
        // A hand-built trace may have short columns: a missing value is NaN, not a panic.
        let at = |v: &[f64], k: usize| v.get(k).copied().unwrap_or(f64::NAN);
        for (k, &t) in run.t.iter().enumerate() {
            x.clear();
            x.extend(run.states.iter().map(|s| at(s, k)));
            w.clear();
            w.extend(run.disturbances.iter().map(|d| at(d, k)));
            sink.row(&Row {
                t,
                x: &x,
                u: at(&run.input, k),
                reference: at(&run.reference, k),
                error: at(&run.error, k),
                efficiency: at(&run.efficiency, k),
                w: &w,
            })?;
        }
        sink.end_run(&run.stats)?;
    }
    Ok(())
}

/// Why a streamed simulation stopped: the spec's runs failed (coded diagnostics), or the
/// sink could not take the output (writing the CSV failed).
#[derive(Debug)]
pub enum SimError {
    /// The coded diagnostics: the scenario cannot be simulated (E0306, E0503, E0505), or
    /// one per failed run (E0501, E0502).
    Diagnostics(Diagnostics),
    /// The sink's error; the simulation stopped there.
    Io(io::Error),
}

/// What `robc simulate` says about a finished run.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSummary {
    /// The run's label, as [`RunTrace::label`].
    pub label: String,
    /// The last sample's time, seconds.
    pub t_end: f64,
    /// The tracking error e = y - y_r at the last sample.
    pub error_end: f64,
    /// The integrator's counters for the run.
    pub stats: Stats,
}

/// The uncertain-parameter values of every run of `scenario`, with their labels, in the
/// order written (grid: first parameter varies slowest). No `run` line: one nominal run.
pub fn run_points(model: &Model, scenario: &Scenario) -> Vec<(String, Vec<f64>)> {
    let nominal: Vec<f64> = model.params.iter().map(|p| p.nominal.to_f64()).collect();
    let mut out = Vec::new();
    for run in &scenario.runs {
        match run {
            Run::Values { param, values } => {
                let Some(p) = model.params.get(*param) else {
                    continue;
                };
                for v in values {
                    let value = match v {
                        RunValue::Min => p.min.to_f64(),
                        RunValue::Nominal => p.nominal.to_f64(),
                        RunValue::Max => p.max.to_f64(),
                        RunValue::Value(x) => *x,
                    };
                    let mut q = nominal.clone();
                    q[*param] = value;
                    out.push((format!("{}={}", p.name, value), q));
                }
            }
            Run::Grid(k) => {
                let k = (*k).max(1) as usize;
                let l = model.params.len();
                let total = k.pow(l as u32);
                for idx in 0..total {
                    let mut q = nominal.clone();
                    let mut rest = idx;
                    let mut label = Vec::new();
                    for (j, p) in model.params.iter().enumerate().rev() {
                        let i = rest % k;
                        rest /= k;
                        if k > 1 {
                            let (lo, hi) = (p.min.to_f64(), p.max.to_f64());
                            q[j] = lo + (hi - lo) * i as f64 / (k - 1) as f64;
                        }
                        label.push(format!("{}={}", p.name, q[j]));
                    }
                    label.reverse();
                    out.push((label.join(" "), q));
                }
            }
        }
    }
    if out.is_empty() {
        let label = model
            .params
            .iter()
            .zip(&nominal)
            .map(|(p, v)| format!("{}={}", p.name, v))
            .collect::<Vec<_>>()
            .join(" ");
        out.push((label, nominal));
    }
    out
}

/// The integrator method the scenario (or the options) ask for.
pub fn method_of(scenario: &Scenario, options: &SimOptions) -> Method {
    match options.integrator.or(scenario.integrator) {
        None | Some(Integrator::Stiff) => Method::Rodas5P,
        Some(Integrator::Rk4) => Method::Rk4,
        Some(Integrator::DormandPrince) => Method::DormandPrince,
    }
}

fn integrator_name(m: Method) -> &'static str {
    match m {
        Method::Rodas4 => "Rodas4 (stiff, L-stable Rosenbrock)",
        Method::Rodas5P => "Rodas5P (stiff, L-stable Rosenbrock of order 5)",
        Method::Rk4 => "fixed-step RK4",
        Method::DormandPrince => "Dormand-Prince 5(4)",
    }
}

/// One line saying how a scenario is integrated, for `robc simulate`: the method, its
/// tolerances or step, the Jacobian and the sampling.
pub fn describe_integration(scenario: &Scenario, options: &SimOptions) -> String {
    let s = settings(scenario, options);
    let name = integrator_name(s.method);
    match s.method {
        Method::Rk4 => format!("integrator: {name}, step {} s", s.h_max),
        Method::DormandPrince => format!(
            "integrator: {name}, rtol {:e}, atol {:e}, stopping at every output step",
            s.rtol, s.atol
        ),
        Method::Rodas4 | Method::Rodas5P => format!(
            "integrator: {name}, rtol {:e}, atol {:e}, {} Jacobian, {}",
            s.rtol,
            s.atol,
            if options.exact_jacobian {
                "exact"
            } else {
                "finite-difference"
            },
            if s.dense {
                "outputs from the continuous extension"
            } else {
                "stopping at every output step"
            }
        ),
    }
}

/// The scenario's disturbances as core signals, one per model disturbance (Dryden
/// turbulence pre-sampled with `math`).
fn signals(math: &Math, model: &Model, scenario: &Scenario) -> Vec<Signal> {
    let mut out = vec![Signal::Zero; model.disturbances.len()];
    for (j, shape) in &scenario.disturbances {
        let Some(slot) = out.get_mut(*j) else {
            continue;
        };
        *slot = match shape {
            SignalShape::Step { amplitude, start } => Signal::Step {
                amplitude: *amplitude,
                start: *start,
            },
            SignalShape::OneMinusCosine {
                amplitude,
                start,
                length,
            } => Signal::OneMinusCosine {
                amplitude: *amplitude,
                start: *start,
                length: *length,
            },
            SignalShape::Sine {
                amplitude,
                frequency,
                phase,
                start,
                stop,
            } => Signal::Sine {
                amplitude: *amplitude,
                frequency: *frequency,
                phase: *phase,
                start: *start,
                stop: *stop,
            },
            SignalShape::Table(points) => {
                let mut p = points.clone();
                p.compact_sort_by(|a, b| a.0.total_cmp(&b.0));
                Signal::Table(p)
            }
            SignalShape::Dryden {
                sigma,
                length_scale,
                airspeed,
                seed,
            } => Signal::dryden_with(
                math,
                *sigma,
                *length_scale,
                *airspeed,
                *seed,
                dryden_sample_period(*length_scale, *airspeed, scenario.step),
                scenario.duration,
            ),
        };
    }
    out
}

/// The sample period of a Dryden gust of length scale L at airspeed V in a scenario whose
/// output step is `step`: the multiple of the step nearest below tau / 8 (tau = L / V), at
/// least one step, so that the sample points (the signal's breakpoints) are output times.
pub fn dryden_sample_period(length_scale: f64, airspeed: f64, step: f64) -> f64 {
    let tau = length_scale / airspeed;
    (tau / (8.0 * step)).floor().max(1.0) * step
}

/// E0503 unless `gains` fit the model: n + r finite numbers, the r integral gains f_1..f_r
/// first, then one gain per state (method.md section 2). `robc simulate --gains` and every
/// simulation check it.
pub fn check_gains(spec: &Spec, gains: &[f64]) -> Result<(), Diagnostic> {
    let model = &spec.model;
    let n = model.states.len();
    let r = spec.design.order as usize;
    if gains.len() != n + r || r == 0 {
        let kinds = |lo: usize, hi: usize, kind: &str| match hi - lo {
            0 => format!("f_{lo} {kind} gain"),
            _ => format!("f_{lo}..f_{hi} {kind} gains"),
        };
        return Err(Diagnostic::error(
            "E0503",
            format!(
                "{} gains given, but model `{}` needs n + r = {}",
                gains.len(),
                model.name,
                n + r
            ),
        )
        .with_primary(model.span, "this model needs n + r gains")
        .with_note(format!(
            "{n} states and reference order {r}: {}, then {}",
            kinds(1, r.max(1), "integral"),
            kinds(r + 1, n + r, "state")
        )));
    }
    if let Some(g) = gains.iter().find(|g| !g.is_finite()) {
        return Err(
            Diagnostic::error("E0503", format!("gain {g} is not a finite number"))
                .with_primary(model.span, "gains for this model"),
        );
    }
    Ok(())
}

/// Translates the scenario and one run's parameter values into the core's loop
/// configuration, its operating point and pre-sampled signals computed with `math`. Errors
/// if the gains do not match the model.
pub fn loop_config(
    math: &'static Math,
    spec: &Spec,
    gains: &[f64],
    scenario: &Scenario,
    params: &[f64],
) -> Result<LoopConfig, Diagnostic> {
    check_gains(spec, gains)?;
    let model = &spec.model;
    let (n, r) = (model.states.len(), spec.design.order as usize);
    let (x0, u0) = operating_point(math, model, params);
    let reference = match &scenario.reference {
        ir::Reference::Step { amplitude, start } => core::Reference::Step {
            amplitude: *amplitude,
            start: *start,
        },
        ir::Reference::Ramp { slope, start } => core::Reference::Ramp {
            slope: *slope,
            start: *start,
        },
        ir::Reference::Poly(c) => core::Reference::Poly(c.clone()),
    };
    Ok(LoopConfig {
        order: r,
        gains: gains.to_vec(),
        x0,
        u0,
        reference,
        disturbances: signals(math, model, scenario),
        faults: scenario
            .faults
            .iter()
            .map(|f| core::Fault {
                efficiency: f.efficiency,
                start: f.start,
                end: f.end,
            })
            .collect(),
        limits: scenario
            .limits
            .entries
            .iter()
            .filter(|l| l.state < n)
            .map(|l| StateLimit {
                state: l.state,
                min: l.min.unwrap_or(f64::NEG_INFINITY),
                max: l.max.unwrap_or(f64::INFINITY),
                rate: l.rate.map(f64::abs).unwrap_or(f64::INFINITY),
            })
            .collect(),
        sampling: sampling(spec),
    })
}

/// The sampled-data loop of the design's `controller` block (issue 13 item 5): the
/// scenarios run the controller that flies when a rate is declared.
pub fn sampling(spec: &Spec) -> Option<core::Sampling> {
    let c = spec.design.controller.as_ref()?;
    let (command_min, command_max, command_rate) = c
        .command
        .as_ref()
        .map_or((f64::NEG_INFINITY, f64::INFINITY, f64::INFINITY), |l| {
            (l.min, l.max, l.rate)
        });
    Some(core::Sampling {
        period: c.period,
        delay: c.delay as usize,
        command_min,
        command_max,
        command_rate,
        anti_windup: c.anti_windup == ir::AntiWindup::Stop,
    })
}

/// One line saying how the controller runs in the simulation, for `robc simulate`, when
/// the design declares a rate (the sampled-data loop); None for the continuous-time law,
/// whose output is unchanged from before the sampled loop existed.
pub fn describe_loop(spec: &Spec) -> Option<String> {
    let s = sampling(spec)?;
    Some(format!(
        "loop: the sampled controller every {} s, its command held between samples{}; the \
         plant integrated continuously, stopping at every sample instant",
        s.period,
        if s.delay == 1 {
            " and applied one sample late"
        } else {
            ""
        }
    ))
}

/// The integrator settings for a scenario.
pub fn settings(scenario: &Scenario, options: &SimOptions) -> Settings {
    let method = method_of(scenario, options);
    Settings {
        method,
        rtol: options.rtol,
        atol: options.atol,
        h_max: match method {
            Method::Rk4 => options.rk4_step.unwrap_or(scenario.step),
            _ => scenario.duration.max(scenario.step),
        },
        blow_up: BLOW_UP,
        max_steps: options.max_steps,
        dense: options.dense_output,
    }
}

/// Most output samples per run (duration / step) the simulator accepts; more is E0505.
pub const MAX_SAMPLES_PER_RUN: f64 = 1e8;
/// Most runs per scenario the simulator accepts; more is E0505.
pub const MAX_RUNS: usize = 100_000;
/// Most sample instants of the sampled controller per run: each one stops and restarts the
/// integrator, so a period far below the output step costs at least a step per instant.
pub const MAX_CONTROLLER_SAMPLES: f64 = 1e7;

/// E0306 for a constant that f64 cannot hold, for the numeric stages that need it (`what`:
/// "simulated", "generated as code").
pub fn constant_outside_f64(c: &crate::ir::Const, what: &str) -> Diagnostic {
    Diagnostic::error(
        "E0306",
        format!(
            "constant `{}` is outside the range of floating-point numbers",
            c.name
        ),
    )
    .with_primary(c.span, "its exact value exceeds about 1.8e308")
    .with_note(format!(
        "the design uses the exact value, but the model cannot be {what} with it in f64"
    ))
    .with_help("rescale the model (other units) so the constant stays below about 1e308")
}

/// Checks what the simulator relies on and a hand-built `Spec` might violate (the front end
/// already guarantees most of it): timing, sizes, shapes and signal parameters.
pub fn validate(spec: &Spec, scenario: &Scenario) -> Result<(), Diagnostic> {
    let model = &spec.model;
    let n = model.states.len();
    let bad = |what: String| {
        Err(Diagnostic::error(
            "E0505",
            format!("scenario `{}` cannot be simulated: {what}", scenario.name),
        )
        .with_primary(scenario.span, "this scenario"))
    };
    if let Some(c) = model.constant_outside_f64() {
        return Err(constant_outside_f64(c, "simulated"));
    }
    let (d, h) = (scenario.duration, scenario.step);
    if !(d.is_finite() && d > 0.0 && h.is_finite() && h > 0.0) {
        return bad(format!("duration {d} s and step {h} s must be positive"));
    }
    if d / h > MAX_SAMPLES_PER_RUN {
        return bad(format!("{:.3e} output samples per run", d / h));
    }
    if let Some(s) = sampling(spec) {
        let p = s.period;
        if !(p.is_finite() && p > 0.0 && s.delay <= 1) {
            return bad(format!(
                "the controller's period {p} s and delay {} must be positive and 0 or 1",
                s.delay
            ));
        }
        // Every sample instant restarts the integrator: bound them like output samples.
        if d / p > MAX_CONTROLLER_SAMPLES {
            return bad(format!(
                "{:.3e} controller samples per run (at most {MAX_CONTROLLER_SAMPLES:e}: a \
                 period of {} s over {} s)",
                d / p,
                crate::numfmt::estimate(p),
                crate::numfmt::estimate(d)
            ))
            .map_err(|e: Diagnostic| {
                e.with_help(
                    "each controller sample restarts the integrator: declare a lower rate \
                     or a shorter scenario",
                )
            });
        }
    }
    let runs: f64 = scenario
        .runs
        .iter()
        .map(|r| match r {
            Run::Values { values, .. } => values.len() as f64,
            Run::Grid(k) => math::powi(f64::from(*k), model.params.len() as i32),
        })
        .sum();
    if runs > MAX_RUNS as f64 {
        return bad(format!("{runs:.3e} runs (at most {MAX_RUNS})"));
    }
    if let Some(nl) = &model.nonlinear
        && (nl.der.len() != n || nl.operating_point.states.len() != n)
    {
        return bad(format!("{} states but {} `der` equations", n, nl.der.len()));
    }
    if model.nonlinear.is_none()
        && let Some(lin) = &model.linear
        && (lin.a.len() != n
            || lin.a.iter().any(|row| row.len() != n)
            || lin.b.len() != n
            || lin.c.len() != n)
    {
        return bad(format!(
            "the linear form does not have the shape of {n} states"
        ));
    }
    for (_, shape) in &scenario.disturbances {
        if let SignalShape::Dryden {
            sigma,
            length_scale,
            airspeed,
            ..
        } = shape
            && !(sigma.is_finite()
                && *length_scale > 0.0
                && length_scale.is_finite()
                && *airspeed > 0.0
                && airspeed.is_finite())
        {
            return bad(
                "Dryden turbulence needs a finite sigma and positive length and airspeed".into(),
            );
        }
    }
    let points: Vec<Vec<f64>> = run_points(model, scenario)
        .into_iter()
        .map(|(_, q)| q)
        .collect();
    match overflow_as_written(spec, &points) {
        Some(d) => Err(d),
        None => Ok(()),
    }
}

/// The states and the input at the model's operating point for parameter values `params`
/// (the origin for a linear model): where the simulator's deviations start, and where
/// [`overflow_as_written`] and the generated code evaluate the model; evaluated with `math`.
pub fn operating_point(math: &'static Math, model: &Model, params: &[f64]) -> (Vec<f64>, f64) {
    match &model.nonlinear {
        Some(nl) => (
            nl.operating_point
                .states
                .iter()
                .map(|e| program::eval_const(math, model, params, e))
                .collect(),
            program::eval_const(math, model, params, &nl.operating_point.input),
        ),
        None => (vec![0.0; model.states.len()], 0.0),
    }
}

/// The nominal parameter vector and the corners of Q (for more than nine parameters, each
/// parameter at its bounds with the others nominal): where [`overflow_as_written`] looks
/// when no scenario says which runs will be made (code generation).
pub fn nominal_and_corners(model: &Model) -> Vec<Vec<f64>> {
    let nominal: Vec<f64> = model.params.iter().map(|p| p.nominal.to_f64()).collect();
    let bounds: Vec<(f64, f64)> = model
        .params
        .iter()
        .map(|p| (p.min.to_f64(), p.max.to_f64()))
        .collect();
    let mut out = vec![nominal.clone()];
    if bounds.len() <= 9 {
        for k in 0..1usize << bounds.len() {
            out.push(
                bounds
                    .iter()
                    .enumerate()
                    .map(|(j, &(lo, hi))| if k >> j & 1 == 1 { hi } else { lo })
                    .collect(),
            );
        }
    } else {
        for (j, &(lo, hi)) in bounds.iter().enumerate() {
            for v in [lo, hi] {
                let mut q = nominal.clone();
                q[j] = v;
                out.push(q);
            }
        }
    }
    out
}

/// Most parameter points [`overflow_as_written`] evaluates (an even subset of more,
/// the first and the last included).
const MAX_FINITE_CHECK_POINTS: usize = 512;

/// E0306 when the model, evaluated in f64 exactly as the simulator and the generated plant
/// evaluate it (as written: no reassociation, no cancellation), is not finite at the
/// operating point for one of the parameter vectors `points` (issue 18 item 4): the value
/// of a `der` equation, its derivative with respect to a state or the input, or the output.
/// Such a spec can be exact to the derivation, which cancels `exp(800 * q) / exp(800 * q)`,
/// and still overflow in floating point; without this the simulator would fail later with a
/// misleading message, and the generated plant would compute inf or NaN. (Constant factors
/// that overflow as written, `1e200 * q * 1e200 / 1e200`, never get here: the checked model
/// holds them combined exactly, sema's last model pass.)
/// Evaluated with the standard library's functions ([`Math::STD`]), as `robc simulate` and
/// the generated plant are.
pub fn overflow_as_written(spec: &Spec, points: &[Vec<f64>]) -> Option<Diagnostic> {
    let math = &Math::STD;
    let model = &spec.model;
    let n = model.states.len();
    let step = points.len().div_ceil(MAX_FINITE_CHECK_POINTS).max(1);
    let picked = points.iter().step_by(step).chain(
        points
            .last()
            .filter(|_| !(points.len() - 1).is_multiple_of(step)),
    );
    let jacobians = plant::Jacobians::new(math, model);
    for params in picked {
        let (x0, u0) = operating_point(math, model, params);
        let w0: Vec<f64> = match &model.nonlinear {
            Some(nl) => nl
                .operating_point
                .disturbances
                .iter()
                .map(|e| program::eval_const(math, model, params, e))
                .collect(),
            None => vec![0.0; model.disturbances.len()],
        };
        let mut plant: Box<dyn Plant> = match (&model.nonlinear, &jacobians) {
            (Some(_), Some(j)) => {
                Box::new(plant::NonlinearPlant::with_jacobians(model, params, j)?)
            }
            _ => Box::new(plant::LinearPlant::new(math, model, params)?),
        };
        let (mut dx, mut jx, mut ju) = (vec![0.0; n], vec![0.0; n * n], vec![0.0; n]);
        plant.derivatives(&x0, u0, &w0, &mut dx);
        let exact_jacobian = plant.jacobian(&x0, u0, &w0, &mut vec![0.0; n], &mut jx, &mut ju);
        let bad_row = (0..n).find(|&i| {
            !dx[i].is_finite()
                || (exact_jacobian
                    && (!ju[i].is_finite()
                        || jx[i * n..(i + 1) * n].iter().any(|v| !v.is_finite())))
        });
        let output = plant.output(&x0, &w0);
        let (what, span) = match (bad_row, &model.nonlinear) {
            (Some(i), Some(nl)) => (
                format!("`der {}`", model.states[i].name),
                nl.der_spans.get(i).copied().unwrap_or(model.span),
            ),
            (Some(i), None) => (format!("row {} of the linear form", i + 1), model.span),
            (None, _) if !output.is_finite() => ("the output".to_string(), model.output.span),
            (None, _) => continue,
        };
        let point = model
            .params
            .iter()
            .zip(params)
            .map(|(p, v)| format!("{} = {v}", p.name))
            .collect::<Vec<_>>()
            .join(", ");
        let at = if point.is_empty() {
            "at the operating point".to_string()
        } else {
            format!("at the operating point with {point}")
        };
        return Some(
            Diagnostic::error(
                "E0306",
                format!("{what} is not a finite number in floating point {at}"),
            )
            .with_primary(
                span,
                "evaluated as written, an intermediate value overflows",
            )
            .with_note(
                "robc's derivation computes exactly and may simplify the expression, but the \
                 simulator and the generated plant evaluate it in f64 as written",
            )
            .with_help(
                "rewrite the expression so that no intermediate value exceeds about 1e308, or \
                 rescale the model (robc combines constant factors exactly by itself, but not \
                 functions such as exp(800 * q))",
            ),
        );
    }
    None
}

/// Simulates one run (parameter values `params`) of `scenario`.
pub fn simulate_run(
    spec: &Spec,
    gains: &[f64],
    scenario: &Scenario,
    label: &str,
    params: &[f64],
    options: &SimOptions,
    progress: &mut dyn FnMut(f64),
) -> Result<RunTrace, Diagnostic> {
    let jacobians = plant::Jacobians::new(options.math.table(), &spec.model);
    let mut collect = Collect::default();
    let run = RunStart {
        index: 0,
        runs: 1,
        label,
        params,
        samples: 0,
    };
    match run_with(
        spec,
        gains,
        scenario,
        run,
        jacobians.as_ref(),
        options,
        progress,
        &mut collect,
    ) {
        Ok(_) => collect.runs.pop().ok_or_else(|| {
            Diagnostic::error("E0505", "the run produced no trace")
                .with_primary(scenario.span, "this scenario")
        }),
        Err(RunError::Diagnostic(d)) => Err(d),
        // Collecting into memory does not fail.
        Err(RunError::Io(e)) => Err(Diagnostic::error(
            "E0505",
            format!("the run could not be recorded: {e}"),
        )
        .with_primary(scenario.span, "this scenario")),
    }
}

/// Why one run stopped.
enum RunError {
    Diagnostic(Diagnostic),
    Io(io::Error),
}

impl From<Diagnostic> for RunError {
    fn from(d: Diagnostic) -> RunError {
        RunError::Diagnostic(d)
    }
}

/// [`simulate_run`] with the model's Jacobian programs compiled beforehand (they do not
/// depend on the parameters, so [`simulate_into`] compiles them once for all runs; `None`
/// for a model without a nonlinear form), streaming the samples into `sink` as the core
/// produces them (`run.samples` is filled in here). Returns the run's last sample and its
/// counters.
#[allow(clippy::too_many_arguments)]
fn run_with(
    spec: &Spec,
    gains: &[f64],
    scenario: &Scenario,
    run: RunStart<'_>,
    jacobians: Option<&plant::Jacobians>,
    options: &SimOptions,
    progress: &mut dyn FnMut(f64),
    sink: &mut dyn Sink,
) -> Result<RunSummary, RunError> {
    let model = &spec.model;
    validate(spec, scenario)?;
    let (label, params) = (run.label, run.params);
    let math = options.math.table();
    let config = loop_config(math, spec, gains, scenario, params)?;
    let settings = settings(scenario, options);
    let count = core::sample_times(scenario.duration, scenario.step).len();
    sink.begin_run(&RunStart {
        samples: count,
        ..run
    })
    .map_err(RunError::Io)?;
    let every = (count / 100).max(1);
    // Samples arrive in order: report progress whenever another `every` of them are in.
    let mut next_report = 0;
    let mut last = (0.0, 0.0);
    // The sink's first error; the run is stopped there.
    let mut failed: Option<io::Error> = None;
    let mut record = |b: &core::Samples<'_>| {
        for k in 0..b.len() {
            let s = b.get(k);
            let row = Row {
                t: s.t,
                x: s.x,
                u: s.u,
                reference: s.reference,
                error: s.error,
                efficiency: b.efficiency.get(k).copied().unwrap_or(1.0),
                w: s.w,
            };
            if let Err(e) = sink.row(&row) {
                failed = Some(e);
                return false;
            }
            last = (s.t, s.error);
        }
        if b.first + b.len() > next_report {
            if let Some(&t) = b.t.last() {
                progress(t / scenario.duration.max(f64::MIN_POSITIVE));
            }
            next_report = b.first + b.len() + every - 1;
        }
        true
    };
    let exact = options.exact_jacobian;
    let (duration, step) = (scenario.duration, scenario.step);
    let compiled = jacobians.and_then(|j| plant::NonlinearPlant::with_jacobians(model, params, j));
    let result = if let Some(plant) = compiled {
        let mut plant = WithJacobian { plant, exact };
        core::run_while(&mut plant, &config, settings, duration, step, &mut record)
    } else if let Some(plant) = plant::LinearPlant::new(math, model, params) {
        let mut plant = WithJacobian { plant, exact };
        core::run_while(&mut plant, &config, settings, duration, step, &mut record)
    } else {
        return Err(
            Diagnostic::error("E0503", "the model has no plant to simulate")
                .with_primary(model.span, "neither a nonlinear nor a linear form")
                .into(),
        );
    };
    if let Some(e) = failed {
        return Err(RunError::Io(e));
    }
    match result {
        Ok(stats) => {
            sink.end_run(&stats).map_err(RunError::Io)?;
            Ok(RunSummary {
                label: label.to_string(),
                t_end: last.0,
                error_end: last.1,
                stats,
            })
        }
        Err(f) => Err(failure_diagnostic(f, scenario, label, settings).into()),
    }
}

fn failure_diagnostic(f: Failure, scenario: &Scenario, label: &str, s: Settings) -> Diagnostic {
    let (code, what, t) = match f {
        Failure::Diverged { t } => ("E0501", "diverged", t),
        Failure::StepTooSmall { t } => ("E0502", "stalled: step size fell below round-off", t),
        Failure::NotFinite { t } => (
            "E0306",
            "stopped: the model is not a finite number in floating point",
            t,
        ),
        Failure::Singular { t } => ("E0502", "stalled: singular iteration matrix", t),
        Failure::TooManySteps { t } => ("E0502", "stalled: too many steps", t),
        Failure::Stopped { t } => ("E0502", "stopped", t),
    };
    let span: Span = scenario.span;
    let mut d = Diagnostic::error(
        code,
        format!(
            "run `{label}` of scenario `{}` {what} at t = {t} s",
            scenario.name
        ),
    )
    .with_primary(span, format!("run `{label}` of this scenario"))
    .with_note(format!(
        "integrator: {}, output step {} s",
        integrator_name(s.method),
        scenario.step
    ));
    d = match (code, s.method) {
        ("E0501", Method::Rk4) | ("E0501", Method::DormandPrince) => d.with_help(
            "an explicit method is unstable on a stiff loop; use the default stiff integrator \
             (remove `integrator`) or a smaller step",
        ),
        ("E0501", _) => d.with_help(
            "the closed loop itself is unstable for these parameter values, or the limits or \
             the fault make it so; check the design's certificate and the scenario",
        ),
        ("E0306", _) => d
            .with_note(
                "the state is finite there, but a `der` equation or its derivative evaluates \
                 to inf or NaN in f64 as written (an intermediate value overflows)",
            )
            .with_help(
                "rewrite the expression so that no intermediate value exceeds about 1e308, or \
                 rescale the model (robc combines constant factors exactly by itself, but not \
                 functions such as exp(800 * x))",
            ),
        _ => d.with_help("loosen the tolerances or check the model for a singularity"),
    };
    d
}

/// The trace of `scenario` before any run: its channels, no runs yet. A [`Sink`] that
/// writes or draws needs it first ([`csv::Writer::new`], [`plot::Keeper::new`]).
pub fn outline(spec: &Spec, scenario: &Scenario, options: &SimOptions) -> Trace {
    let model = &spec.model;
    let channel = |s: &ir::Variable| Channel {
        name: s.name.clone(),
        unit: s.unit.clone(),
    };
    let output_state = match model.output.expr.kind {
        ir::ExprKind::State(i) => Some(i),
        _ => None,
    };
    Trace {
        model: model.name.clone(),
        scenario: scenario.name.clone(),
        title: scenario.title.clone(),
        states: model.states.iter().map(channel).collect(),
        input: channel(&model.input),
        output: Channel {
            name: model.output.name.clone(),
            unit: output_state.and_then(|i| model.states.get(i).and_then(|s| s.unit.clone())),
        },
        output_state,
        disturbances: model.disturbances.iter().map(channel).collect(),
        rate_limited: {
            let mut v: Vec<usize> = scenario
                .limits
                .entries
                .iter()
                .filter(|l| l.rate.is_some() && l.state < model.states.len())
                .map(|l| l.state)
                .collect();
            v.compact_sort();
            v.dedup();
            v
        },
        method: method_of(scenario, options),
        runs: Vec::new(),
    }
}

/// Simulates every run of `scenario` and streams the samples into `sink` as they are
/// computed, run after run: nothing of a run is kept here once the sink has it.
/// `progress(fraction)` is called now and then with the fraction of the work done, for a
/// progress bar. Every run is simulated even after one fails, so that all failures are
/// reported; from the first failure on the sink gets no more rows.
pub fn simulate_into(
    spec: &Spec,
    gains: &[f64],
    scenario: &Scenario,
    options: &SimOptions,
    progress: &mut dyn FnMut(f64),
    sink: &mut dyn Sink,
) -> Result<Vec<RunSummary>, SimError> {
    let model = &spec.model;
    validate(spec, scenario).map_err(|d| SimError::Diagnostics(vec![d]))?;
    let points = run_points(model, scenario);
    let total = points.len() as f64;
    let mut summaries = Vec::with_capacity(points.len());
    let mut errors = Vec::new();
    let jacobians = plant::Jacobians::new(options.math.table(), model);
    let mut discard = Discard;
    for (i, (label, params)) in points.iter().enumerate() {
        let mut p = |f: f64| progress((i as f64 + f) / total);
        let run = RunStart {
            index: i,
            runs: points.len(),
            label,
            params,
            samples: 0,
        };
        let target: &mut dyn Sink = if errors.is_empty() {
            &mut *sink
        } else {
            &mut discard
        };
        let result = run_with(
            spec,
            gains,
            scenario,
            run,
            jacobians.as_ref(),
            options,
            &mut p,
            target,
        );
        match result {
            Ok(summary) => summaries.push(summary),
            Err(RunError::Io(e)) => return Err(SimError::Io(e)),
            Err(RunError::Diagnostic(d)) => {
                let stop = d.code == "E0503" || d.code == "E0505";
                errors.push(d);
                if stop {
                    break;
                }
            }
        }
    }
    progress(1.0);
    if !errors.is_empty() {
        return Err(SimError::Diagnostics(errors));
    }
    Ok(summaries)
}

/// Simulates every run of `scenario` and keeps every sample: the whole [`Trace`] in
/// memory, for callers that need it (tests, the playground, the generated simulators'
/// comparisons). [`simulate_into`] with a sink that collects.
pub fn simulate(
    spec: &Spec,
    gains: &[f64],
    scenario: &Scenario,
    options: &SimOptions,
    progress: &mut dyn FnMut(f64),
) -> Result<Trace, Diagnostics> {
    let mut collect = Collect::default();
    match simulate_into(spec, gains, scenario, options, progress, &mut collect) {
        Ok(_) => Ok(Trace {
            runs: collect.runs,
            ..outline(spec, scenario, options)
        }),
        Err(SimError::Diagnostics(d)) => Err(d),
        // Collecting into memory does not fail.
        Err(SimError::Io(e)) => Err(vec![
            Diagnostic::error("E0505", format!("the runs could not be recorded: {e}"))
                .with_primary(scenario.span, "this scenario"),
        ]),
    }
}

/// The text outputs of `robc simulate`: the CSV, the Fig. 4 style response plot and the
/// Fig. 3 style plot of efficiency and disturbances.
#[derive(Clone, Debug, PartialEq)]
pub struct Rendered {
    /// Every run's samples as CSV ([`csv::to_csv`]).
    pub csv: String,
    /// The response of every run, paper Fig. 4 style ([`plot::response_svg`]).
    pub response_svg: String,
    /// The efficiency and the disturbances, paper Fig. 3 style ([`plot::inputs_svg`]).
    pub inputs_svg: String,
}

/// Renders a trace into the outputs of `robc simulate`.
pub fn render(trace: &Trace) -> Result<Rendered, Diagnostic> {
    Ok(Rendered {
        csv: csv::to_csv(trace),
        response_svg: plot::response_svg(trace)?,
        inputs_svg: plot::inputs_svg(trace)?,
    })
}

/// Parses a `--gains f1,f2,...` list (integral gains first, then state gains).
pub fn parse_gains(list: &str) -> Result<Vec<f64>, String> {
    list.split(',')
        .map(|g| {
            let g = g.trim();
            g.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| format!("`{g}` is not a number"))
        })
        .collect()
}

/// Finds a scenario by name; `None` picks the first.
pub fn find_scenario<'s>(spec: &'s Spec, name: Option<&str>) -> Option<&'s Scenario> {
    match name {
        Some(n) => spec.scenarios.iter().find(|s| s.name == n),
        None => spec.scenarios.first(),
    }
}

#[cfg(test)]
mod tests;
