//! robc compiles uncertain-system specs (`.rt` files) into certified robust tracking
//! controllers, following Skarpetis, Koumboulis and Roussos (see `docs/method.md`).
//!
//! The pipeline runs one way, one module per stage:
//!
//! 1. `syntax`: source -> AST with byte spans (pest grammar in `grammar/robc.pest`);
//! 2. `sema`: AST -> [`ir::Spec`], the checked model;
//! 3. `cas`: robc's own computer algebra (exact rationals, polynomials, matrices, intervals);
//! 4. `derive`: checked model -> A**, the closed-loop coefficient matrix;
//! 5. `synth`: A** -> T, eps regions and gains;
//! 6. `verify`: gains -> certificate, independent of the synthesis;
//! 7. `sim`, `codegen`, `report`: simulation traces, Rust code, reports and plots.
//!
//! Beside the pipeline, for editors: `fmt` (the canonical layout of `.rt` files) and `ide`
//! (the analysis behind `robc lsp`).
//!
//! Errors at every stage are [`diag::Diagnostic`] values.
//!
//! For build scripts, [`Config`] compiles specs into `$OUT_DIR/robc/<model>.rs` and the pure
//! [`generate`] returns the same files as text ([`build`], [`codegen`]).
//!
//! Where to start: [`check`] and [`compile`] for one spec, [`pipeline`] to stop after any
//! stage, [`view`] for the JSON documents, [`Config`] in a `build.rs`. The stage modules
//! stay public because their results are the pipeline's (A** in [`derive::Derivation`],
//! the gains in [`synth::Design`], the certificate in [`verify::Certificate`]); what only
//! robc itself uses (the semantic passes, the output writer, the parameter box, the
//! expression compiler, the number styles, code generation's writers) is crate-private, and
//! the `robc` binary's own modules are hidden.

// Unit tests may compare with std's maths functions; the library itself is linted without
// this (clippy.toml: robc computes with `numeric::math`, the same bits on every platform).
#![cfg_attr(test, allow(clippy::disallowed_methods))]
// Every public item is documented (issue 15 item 5).
#![warn(missing_docs)]

pub mod build;
pub mod cas;
// The `robc` binary's command line and language server: in the library so that the
// modules only they use can stay crate-private; not an API (src/main.rs is their caller).
#[cfg(feature = "cli")]
#[doc(hidden)]
pub mod cli;
pub mod codegen;
pub mod derive;
pub mod diag;
pub mod fmt;
pub mod ide;
pub mod ir;
#[cfg(feature = "cli")]
#[doc(hidden)]
pub mod lsp;
pub mod numeric;
pub(crate) mod numfmt;
// Atomic, collision-checked output files: the build API's writer; the collision check is
// the command line's.
#[cfg_attr(not(feature = "cli"), allow(dead_code))]
pub(crate) mod output;
pub(crate) mod param_box;
pub mod pipeline;
pub(crate) mod program;
pub mod report;
pub(crate) mod sema;
pub mod sim;
pub mod syntax;
pub mod synth;
pub mod verify;
pub mod view;

pub use build::{Config, Error, compile_specs, generate};

/// The version written into reports and generated files.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The front end: parses and checks one `.rt` source into the checked model
/// ([`ir::Spec`]). Stops after parsing at the first syntax error; otherwise returns every
/// error `sema` finds, then every scenario the simulator would refuse (E0505: too many runs
/// or samples), so that no design work is spent on a spec whose scenarios cannot run.
pub fn check(source: &str) -> Result<ir::Spec, diag::Diagnostics> {
    let file = syntax::parse(source).map_err(|d| vec![d])?;
    let spec = sema::check(&file)?;
    let refused: diag::Diagnostics = spec
        .scenarios
        .iter()
        .filter_map(|s| sim::validate(&spec, s).err())
        .collect();
    if refused.is_empty() {
        Ok(spec)
    } else {
        Err(refused)
    }
}

/// Like [`check`] for raw file contents: decodes UTF-8 first (E0009 on invalid bytes) and
/// returns the text used for rendering diagnostics (lossy when it was not UTF-8) with the
/// result.
pub fn check_bytes(bytes: &[u8]) -> (String, Result<ir::Spec, diag::Diagnostics>) {
    if bytes.len() > syntax::input_limits::MAX_FILE_BYTES {
        // Refuse before decoding, and render without the (huge) source text.
        return (
            String::new(),
            Err(vec![syntax::input_limits::file_too_large()]),
        );
    }
    match std::str::from_utf8(bytes) {
        Ok(source) => (source.to_string(), check(source)),
        Err(e) => {
            let at = e.valid_up_to();
            let d = diag::Diagnostic::error("E0009", "the file is not valid UTF-8")
                .with_primary(diag::Span::new(at, at + 1), "invalid byte here")
                .with_help("save the spec as UTF-8 text");
            (String::from_utf8_lossy(bytes).into_owned(), Err(vec![d]))
        }
    }
}

/// Everything `robc compile` produces for one spec, stage by stage (method.md sections 2-6).
#[derive(Clone, Debug)]
pub struct Compilation {
    /// The checked model the later stages worked from.
    pub spec: ir::Spec,
    /// A~, b~, det(sI - A~), adj(sI - A~) b~ and A** (method.md sections 2-3).
    pub derivation: derive::Derivation,
    /// T, the staircase, eps regions and choices, gains (method.md sections 4, 5, 8).
    pub design: synth::Design,
    /// The independent check of the gains over Q (method.md section 6); `certified` is
    /// always true in a returned `Compilation`: an uncertified design is an error (E0408).
    pub certificate: verify::Certificate,
    /// The sampled-data certificate (issue 13): at the controller's declared rate, when the
    /// spec declares one (then `certified` is always true in a returned `Compilation`: an
    /// uncertified rate is E0420), and the largest certified period.
    pub sampled: verify::sampled::SampledCertificate,
    /// The designed gains against every scenario's actuator limits (issue 5 item 3): one
    /// entry per scenario with limits, checked by a full-accuracy simulation.
    pub limits: Vec<sim::limits::ScenarioLimits>,
}

/// The whole chain on a checked spec through [`pipeline`]: derive, design, verify, limits.
/// Stops at the first stage that reports errors.
pub fn compile_spec(spec: ir::Spec) -> Result<Compilation, diag::Diagnostics> {
    pipeline::run_spec(spec, &pipeline::Options::default()).compilation()
}

/// The whole chain on source text through [`pipeline`]: [`check`], then [`compile_spec`].
pub fn compile(file_name: &str, source: &str) -> Result<Compilation, diag::Diagnostics> {
    pipeline::run(file_name, source, &pipeline::Options::default()).compilation()
}
