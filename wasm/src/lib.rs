//! robc-wasm: the robc compiler for the browser playground. Consumes spec source text (and a
//! scenario name), produces the JSON documents of [`schema`] (robc's view layer,
//! `robc::view::playground`): structured diagnostics with editor positions, the rendered
//! text, and one slot per pipeline stage. This crate holds only the bindings: the
//! documents and their construction from the pipeline's results are robc's.
//!
//! The wasm-bindgen exports are thin wrappers over plain Rust functions ([`compile_result`],
//! [`simulate_result`]) that the native tests call directly. A panic in wasm32 traps (the
//! crate is built with `panic = "abort"`); the panic hook hands the message to JavaScript
//! first, and the playground's worker reports it and starts a fresh instance.

/// The documents the page receives (robc's `view::playground`).
pub use robc::view::playground as schema;

use robc::diag::{Diagnostic, Diagnostics};
use robc::ir::{Scenario, Spec};
use robc::pipeline::Stage;
use robc::sim::SimOptions;
use schema::{CompileResult, SimRun, SimulateResult};
use wasm_bindgen::prelude::*;

pub use robc::VERSION;

/// The file name diagnostics are rendered with.
pub const FILE_NAME: &str = "playground.rt";

mod embedded {
    include!(concat!(env!("OUT_DIR"), "/examples.rs"));
}

/// Every `examples/*.rt` of the repository, embedded at build time: (name, file, source).
pub fn examples_list() -> &'static [(&'static str, &'static str, &'static str)] {
    embedded::EXAMPLES
}

/// Stages whose results are not produced by this build yet; the page says so instead of
/// showing an empty view. Entries are removed as the stages are wired into
/// [`compile_result`] and [`simulate_result`].
pub const PENDING_STAGES: &[&str] = &[];

/// Compiles one spec as far as the pipeline goes (every stage, the actuator-limit checks of
/// the design included, as `robc compile` runs them) and collects everything the page shows.
pub fn compile_result(source: &str) -> CompileResult {
    let options = robc::pipeline::Options {
        file_name: FILE_NAME.to_string(),
        ..robc::pipeline::Options::until(Stage::Generate)
    };
    schema::compile_result(
        robc::pipeline::run(FILE_NAME, source, &options),
        VERSION,
        PENDING_STAGES,
    )
}

/// Runs one scenario of a spec (the first when `scenario` is empty) with the gains of its
/// design.
pub fn simulate_result(source: &str, scenario: &str) -> SimulateResult {
    simulate_source(source, scenario, None)
}

/// Runs one scenario with gains the caller gives (integral gains first, then the states), to
/// try gains other than the design's: the same result as [`simulate_result`] otherwise.
pub fn simulate_with_gains_result(source: &str, scenario: &str, gains: &[f64]) -> SimulateResult {
    simulate_source(source, scenario, Some(gains))
}

/// Checks the source and simulates: the design's gains unless `given`.
fn simulate_source(source: &str, scenario: &str, given: Option<&[f64]>) -> SimulateResult {
    let mut result = SimulateResult {
        robc_version: VERSION,
        ..SimulateResult::default()
    };
    let diagnostics = match robc::check(source) {
        Ok(spec) => simulate_checked(&spec, scenario, given, &mut result),
        Err(errors) => errors,
    };
    result.ok = result.error.is_none() && !diagnostics.iter().any(Diagnostic::is_error);
    (result.diagnostics, result.rendered) = schema::diagnostics(FILE_NAME, source, &diagnostics);
    result
}

fn simulate_checked(
    spec: &Spec,
    scenario: &str,
    given: Option<&[f64]>,
    result: &mut SimulateResult,
) -> Diagnostics {
    let found = if scenario.is_empty() {
        spec.scenarios.first()
    } else {
        spec.scenarios.iter().find(|s| s.name == scenario)
    };
    let Some(s) = found else {
        let names: Vec<&str> = spec.scenarios.iter().map(|s| s.name.as_str()).collect();
        result.error = Some(if names.is_empty() {
            "the spec declares no scenario".to_string()
        } else {
            format!(
                "no scenario named `{scenario}`; the spec declares {}",
                names.join(", ")
            )
        });
        return Vec::new();
    };
    result.scenario = Some(schema::scenario_info(s));
    let Some(gains) = given.map(<[f64]>::to_vec).or_else(|| design_gains(spec)) else {
        result.error = Some(
            "the spec has no design to simulate (see the Problems view); type gains to try some"
                .to_string(),
        );
        return Vec::new();
    };
    match simulate_spec(spec, s, &gains) {
        Ok(runs) => {
            result.runs = runs;
            Vec::new()
        }
        Err(errors) => errors,
    }
}

/// The gain vector f of the spec's design (method.md section 5): the gains that
/// [`compile_result`] reports (the pipeline through the design stage), or `None` when the
/// spec has no design.
fn design_gains(spec: &Spec) -> Option<Vec<f64>> {
    robc::pipeline::run_spec(spec.clone(), &robc::pipeline::Options::until(Stage::Design))
        .design
        .map(|d| d.gains)
}

/// Simulates every run of `scenario` with the gains `f` (integral gains first, then the
/// states, as in [`schema::Gains`]) and converts the traces for the page.
pub fn simulate_spec(
    spec: &Spec,
    scenario: &Scenario,
    gains: &[f64],
) -> Result<Vec<SimRun>, Diagnostics> {
    let trace = robc::sim::simulate(spec, gains, scenario, &SimOptions::default(), &mut |_| {})?;
    let names: Vec<String> = spec.model.params.iter().map(|p| p.name.clone()).collect();
    Ok(schema::sim_runs(&trace, &names))
}

fn to_json<T: serde::Serialize>(value: &T) -> String {
    // The schema types hold only strings, numbers, options and vectors, and non-finite
    // floats serialise as null: serialisation cannot fail.
    serde_json::to_string(value).expect("schema types always serialise")
}

/// `compile(source)`: the JSON of [`CompileResult`].
#[wasm_bindgen]
pub fn compile(source: &str) -> String {
    to_json(&compile_result(source))
}

/// `simulate(source, scenario)`: the JSON of [`SimulateResult`].
#[wasm_bindgen]
pub fn simulate(source: &str, scenario: &str) -> String {
    to_json(&simulate_result(source, scenario))
}

/// `simulate_with_gains(source, scenario, gains)`: the JSON of [`SimulateResult`] for the
/// given gain vector instead of the design's.
#[wasm_bindgen]
pub fn simulate_with_gains(source: &str, scenario: &str, gains: Vec<f64>) -> String {
    to_json(&simulate_with_gains_result(source, scenario, &gains))
}

/// `examples()`: JSON array of `{name, file, source}`, sorted by file name.
#[wasm_bindgen]
pub fn examples() -> String {
    let list: Vec<schema::Example> = examples_list()
        .iter()
        .map(|&(name, file, source)| schema::Example { file, name, source })
        .collect();
    to_json(&list)
}

/// `explain(code)`: the registry's long explanation of a diagnostic code, or "".
#[wasm_bindgen]
pub fn explain(code: &str) -> String {
    robc::diag::codes::lookup(code).map_or_else(String::new, |c| {
        format!("{}: {}\n\n{}", c.code, c.title, c.explanation)
    })
}

/// `version()`: the robc version.
#[wasm_bindgen]
pub fn version() -> String {
    VERSION.to_string()
}

#[wasm_bindgen(
    inline_js = "export function robc_report_panic(m) { globalThis.__robcLastPanic = m; }"
)]
extern "C" {
    fn robc_report_panic(message: &str);
}

/// Installs the panic hook that hands the panic message to JavaScript before the trap.
#[wasm_bindgen(start)]
pub fn start() {
    #[cfg(target_arch = "wasm32")]
    std::panic::set_hook(Box::new(|info| robc_report_panic(&info.to_string())));
}

/// Panics on purpose. Used only by the browser test to check that the worker survives a
/// panic (reports it and re-instantiates the module).
#[wasm_bindgen]
pub fn debug_panic() {
    panic!("debug_panic called: checking that the playground survives a panic");
}
