//! The public API for builds (architecture.md, "Public API for builds"; modelled on
//! prost-build): consumes `.rt` specs (paths for [`Config::compile`], source text for the
//! pure [`generate`]) and produces the generated Rust modules of [`crate::codegen`],
//! written to the output directory only when their contents change.
//!
//! In a build script:
//!
//! ```no_run
//! // build.rs
//! fn main() -> Result<(), robc::Error> {
//!     robc::compile_specs(&["../f16.rt"])
//! }
//! // src/lib.rs: pub mod f16 { include!(concat!(env!("OUT_DIR"), "/robc/f16.rs")); }
//! ```
//!
//! A failure is a value, [`Error`]: its `Display` (and `Debug`, which a `main` returning it
//! prints) is the rendered diagnostics of every spec that failed, the same text as
//! `robc check`; [`Error::specs`] gives the diagnostics themselves.
#![warn(missing_docs)]

use crate::codegen::{self, DesignSummary, Generated};
use crate::diag::{self, Diagnostics};
use crate::ir::Spec;
use crate::pipeline::{Outcome, Stage};
use std::io;
use std::path::{Path, PathBuf};

/// The design that code generation uses for `spec`, summarised for the generated docs: the
/// [`pipeline`](crate::pipeline) through the actuator-limit check.
pub fn design_summary(spec: &Spec) -> Result<DesignSummary, Diagnostics> {
    let c = crate::compile_spec(spec.clone())?;
    Ok(DesignSummary::new(&c.design, &c.certificate).with_sampled(&c.sampled))
}

/// Checks `source` (named `name` in diagnostics and in the generated header), designs the
/// controller and generates its Rust module with the default options (controller, plant
/// and simulator). Pure: touches no files; the CLI and the playground use it.
pub fn generate(name: &str, source: &str) -> Result<Generated, Diagnostics> {
    generate_with(name, source, &codegen::Options::default())
}

/// [`generate`] with explicit options: the whole [`pipeline`](crate::pipeline), through
/// code generation.
pub fn generate_with(
    name: &str,
    source: &str,
    options: &codegen::Options,
) -> Result<Generated, Diagnostics> {
    generated(crate::pipeline::run(
        name,
        source,
        &generate_options(name, options),
    ))
}

/// Generation for an already checked spec.
pub fn generate_spec(
    spec: &Spec,
    name: &str,
    options: &codegen::Options,
) -> Result<Generated, Diagnostics> {
    generated(crate::pipeline::run_spec(
        spec.clone(),
        &generate_options(name, options),
    ))
}

/// Pipeline options that run every stage through code generation.
fn generate_options<'a>(name: &str, options: &codegen::Options) -> crate::pipeline::Options<'a> {
    crate::pipeline::Options {
        codegen: options.clone(),
        file_name: name.to_string(),
        ..crate::pipeline::Options::until(Stage::Generate)
    }
}

/// The generated files of a finished pipeline run, or its diagnostics.
fn generated(outcome: Outcome) -> Result<Generated, Diagnostics> {
    match outcome.generated {
        Some(g) if outcome.diagnostics.iter().all(|d| !d.is_error()) => Ok(g),
        _ => Err(outcome.diagnostics),
    }
}

/// Writes `contents` to `path` unless the file already holds exactly these bytes (so that
/// cargo and editors see no change). Returns whether it wrote. The write is atomic
/// (`output::write_atomic`): an interrupted build never leaves a truncated module.
pub fn write_if_changed(path: &Path, contents: &str) -> io::Result<bool> {
    if std::fs::read(path).is_ok_and(|old| old == contents.as_bytes()) {
        return Ok(false);
    }
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    crate::output::write_atomic(path, contents.as_bytes())?;
    Ok(true)
}

/// Writes every file of `generated` under `dir`; returns the paths written (unchanged files
/// are not rewritten and not listed).
pub fn write_generated(dir: &Path, generated: &Generated) -> io::Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    for f in &generated.files {
        let path = dir.join(&f.path);
        if write_if_changed(&path, &f.contents)? {
            written.push(path);
        }
    }
    Ok(written)
}

/// The specs of a [`Config::compile`] that failed, with their diagnostics as values.
#[derive(Clone, PartialEq)]
pub struct SpecErrors {
    /// The spec's path as given.
    pub file: String,
    /// Its text, which the diagnostics' spans point into (empty if it could not be decoded).
    pub source: String,
    /// What is wrong with it, as values.
    pub diagnostics: Diagnostics,
}

impl SpecErrors {
    /// The diagnostics rendered as `robc check` prints them (no colour), with the count.
    pub fn render(&self) -> String {
        diag::render::for_terminal(&self.file, &self.source, &self.diagnostics, false)
    }
}

/// Why [`Config::compile`] (or [`compile_specs`]) failed.
pub enum Error {
    /// Not in a build script (`OUT_DIR` unset) and no [`Config::out_dir`] given.
    NoOutDir,
    /// A spec could not be read, or an output not written.
    Io {
        /// The spec read or the directory written.
        path: PathBuf,
        /// The error of the operating system.
        source: io::Error,
    },
    /// Specs with errors (every spec is tried before this is returned). Specs whose models
    /// share a name, so that they would write one module, are one of them (E0603).
    Specs(Vec<SpecErrors>),
}

impl Error {
    /// The specs that failed with diagnostics (empty for the other kinds).
    pub fn specs(&self) -> &[SpecErrors] {
        match self {
            Error::Specs(s) => s,
            _ => &[],
        }
    }
}

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Error::NoOutDir => write!(
                f,
                "robc::Config: OUT_DIR is not set (not in a build script); call out_dir()"
            ),
            Error::Io { path, source } => write!(f, "robc: `{}`: {source}", path.display()),
            Error::Specs(specs) => {
                for s in specs {
                    write!(f, "{}", s.render())?;
                }
                let names: Vec<&str> = specs.iter().map(|s| s.file.as_str()).collect();
                write!(f, "robc: {} has errors", names.join(", "))
            }
        }
    }
}

/// The rendered text, as `Display`: a build script's `main` that returns the error prints
/// it with `Debug`, and the user should see the diagnostics, not a struct dump.
impl std::fmt::Debug for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        std::fmt::Display::fmt(self, f)
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Error::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}

/// `Config::new().compile(specs)`: every spec with the defaults, into `$OUT_DIR/robc` (the
/// one-call form for a build script, like `prost_build::compile_protos`).
pub fn compile_specs(specs: &[impl AsRef<Path>]) -> Result<(), Error> {
    Config::new().compile(specs)
}

/// Builder for build scripts: `Config::new().out_dir(..).compile(&[..])`. The setters
/// compose: their order does not matter.
#[derive(Clone, Debug, Default)]
pub struct Config {
    out_dir: Option<PathBuf>,
    /// What was asked for; `None` is the default.
    plant: Option<bool>,
    simulator: Option<bool>,
    no_rerun: bool,
    design_snapshot: bool,
}

impl Config {
    /// Defaults: output in `$OUT_DIR/robc`, controller, plant and simulator emitted,
    /// `cargo:rerun-if-changed` printed for every spec.
    pub fn new() -> Config {
        Config::default()
    }

    /// The directory for the generated files (default `$OUT_DIR/robc`).
    pub fn out_dir(&mut self, dir: impl Into<PathBuf>) -> &mut Config {
        self.out_dir = Some(dir.into());
        self
    }

    /// Whether to emit `pub mod sim` (the scenario simulator, needs `std`): default on
    /// unless `emit_plant(false)`. The simulator runs the plant, so `emit_simulator(true)`
    /// keeps the plant whatever `emit_plant` says, before or after.
    pub fn emit_simulator(&mut self, on: bool) -> &mut Config {
        self.simulator = Some(on);
        self
    }

    /// Whether to emit `pub mod plant` (needs `std`; default on). With the plant off (and
    /// the simulator not asked for) the module uses `core` only and fits a `no_std` crate.
    pub fn emit_plant(&mut self, on: bool) -> &mut Config {
        self.plant = Some(on);
        self
    }

    /// Whether to print `cargo:rerun-if-changed=<spec>` for every spec (default on).
    pub fn emit_rerun_directives(&mut self, on: bool) -> &mut Config {
        self.no_rerun = !on;
        self
    }

    /// Whether to write `<model>.design.txt` next to each generated module (default off):
    /// the design snapshot of [`crate::report::snapshot`] (docs/snapshot.md), for a
    /// snapshot test in the crate so that a change of the design shows up in review.
    pub fn design_snapshot(&mut self, on: bool) -> &mut Config {
        self.design_snapshot = on;
        self
    }

    /// The generation options this configuration stands for (the same whatever order the
    /// setters were called in).
    pub fn options(&self) -> codegen::Options {
        let simulator = self.simulator.unwrap_or(self.plant != Some(false));
        codegen::Options {
            simulator,
            plant: simulator || self.plant.unwrap_or(true),
        }
    }

    /// Pure generation with this configuration's options (no files touched).
    pub fn generate(&self, name: &str, source: &str) -> Result<Generated, Diagnostics> {
        generate_with(name, source, &self.options())
    }

    /// Compiles every spec and writes `<model>.rs` for each into the output directory,
    /// only when its content changed. Every spec is tried; the ones with errors are
    /// returned together in [`Error::Specs`] (nothing is printed: the error's `Display` is
    /// the rendered diagnostics). A spec that cannot be read, or an output that cannot be
    /// written, stops at once with [`Error::Io`].
    pub fn compile(&self, specs: &[impl AsRef<Path>]) -> Result<(), Error> {
        let dir = match &self.out_dir {
            Some(d) => d.clone(),
            None => match std::env::var_os("OUT_DIR") {
                Some(d) => PathBuf::from(d).join("robc"),
                None => return Err(Error::NoOutDir),
            },
        };
        let options = self.options();
        let mut failed = Vec::new();
        // Which spec wrote each generated file: two models of one name would otherwise
        // write one path, the second silently replacing the first (issue 14 item 8). The
        // simulator core is the same file for every spec.
        let mut written: std::collections::BTreeMap<String, String> = Default::default();
        for spec in specs {
            let path = spec.as_ref();
            if !self.no_rerun {
                println!("cargo:rerun-if-changed={}", path.display());
            }
            let name = path.display().to_string();
            let bytes = std::fs::read(path).map_err(|source| Error::Io {
                path: path.to_path_buf(),
                source,
            })?;
            let mut outcome =
                crate::pipeline::run_bytes(&name, &bytes, &generate_options(&name, &options));
            let source = outcome.source.clone();
            // The snapshot is written from this run's design: the spec is designed once.
            let files = outcome.generated.take();
            let result = outcome
                .compilation()
                .and_then(|c| files.map(|g| (c, g)).ok_or_else(Vec::new));
            let clash = result.as_ref().ok().and_then(|(_, generated)| {
                generated
                    .files
                    .iter()
                    .filter(|f| f.path != crate::codegen::scenarios::CORE_FILE)
                    .find_map(|f| {
                        written
                            .get(&f.path)
                            .map(|first| (f.path.clone(), first.clone()))
                    })
            });
            if let Some((file, first)) = clash {
                let d = diag::Diagnostic::error(
                    "E0603",
                    format!(
                        "`{name}` and `{first}` both generate `{file}` (their models have one name)"
                    ),
                )
                .with_help("rename one of the models");
                failed.push(SpecErrors {
                    file: name,
                    source,
                    diagnostics: vec![d],
                });
                continue;
            }
            let io = |source: io::Error| Error::Io {
                path: dir.clone(),
                source,
            };
            match result {
                Ok((compilation, generated)) => {
                    for f in &generated.files {
                        written.insert(f.path.clone(), name.clone());
                    }
                    write_generated(&dir, &generated).map_err(io)?;
                    if self.design_snapshot {
                        crate::report::snapshot::write(&dir, &compilation).map_err(io)?;
                    }
                }
                Err(diagnostics) => failed.push(SpecErrors {
                    file: name,
                    source,
                    diagnostics,
                }),
            }
        }
        if failed.is_empty() {
            Ok(())
        } else {
            Err(Error::Specs(failed))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn files_are_written_only_when_they_change() {
        let dir = std::env::temp_dir().join(format!("robc-build-test-{}", std::process::id()));
        let path = dir.join("robc").join("m.rs");
        assert!(write_if_changed(&path, "a").unwrap());
        assert!(!write_if_changed(&path, "a").unwrap());
        assert!(write_if_changed(&path, "b").unwrap());
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "b");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn compile_writes_the_generated_files_and_reports_spec_errors() {
        let dir = std::env::temp_dir().join(format!("robc-compile-test-{}", std::process::id()));
        let mut config = Config::new();
        config.out_dir(&dir).emit_rerun_directives(false);
        config.compile(&["examples/f16.rt"]).unwrap();
        let written = std::fs::read_to_string(dir.join("f16.rs")).unwrap();
        let pure = generate(
            "examples/f16.rt",
            &std::fs::read_to_string("examples/f16.rt").unwrap(),
        )
        .unwrap();
        assert_eq!(written, pure.files[0].contents);
        assert!(dir.join("robc_sim_core.rs").exists());
        let bad = dir.join("bad.rt");
        std::fs::write(&bad, "model m {").unwrap();
        // The diagnostics are values; Display and Debug are their rendering, as robc check
        // prints it.
        let e = config
            .compile(&[&bad, Path::new("examples/f16.rt")])
            .unwrap_err();
        let specs = e.specs();
        assert_eq!(specs.len(), 1);
        assert_eq!(specs[0].file, bad.display().to_string());
        assert_eq!(specs[0].diagnostics[0].code, "E0001");
        assert!(e.to_string().starts_with("error[E0001]"), "{e}");
        assert!(e.to_string().ends_with("bad.rt has errors"), "{e}");
        assert_eq!(format!("{e:?}"), e.to_string());
        let missing = config.compile(&[dir.join("absent.rt")]).unwrap_err();
        assert!(matches!(&missing, Error::Io { path, .. } if path.ends_with("absent.rt")));
        assert!(std::error::Error::source(&missing).is_some());
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// The setters compose: every order of the same calls gives the same options, and the
    /// simulator, which runs the plant, keeps it.
    #[test]
    fn setters_give_the_same_options_in_any_order() {
        let choices = [None, Some(false), Some(true)];
        for plant in choices {
            for simulator in choices {
                let (mut a, mut b) = (Config::new(), Config::new());
                if let Some(p) = plant {
                    a.emit_plant(p);
                }
                if let Some(s) = simulator {
                    a.emit_simulator(s);
                    b.emit_simulator(s);
                }
                if let Some(p) = plant {
                    b.emit_plant(p);
                }
                let (oa, ob) = (a.options(), b.options());
                assert_eq!((oa.plant, oa.simulator), (ob.plant, ob.simulator));
                let expect_sim = simulator.unwrap_or(plant != Some(false));
                assert_eq!(oa.simulator, expect_sim, "{plant:?} {simulator:?}");
                assert_eq!(
                    oa.plant,
                    expect_sim || plant.unwrap_or(true),
                    "{plant:?} {simulator:?}"
                );
            }
        }
        // The defaults, and no_std: the plant off alone turns the simulator off too.
        let d = Config::new().options();
        assert!(d.plant && d.simulator);
        let core_only = Config::new().emit_plant(false).options();
        assert!(!core_only.plant && !core_only.simulator);
    }

    /// Issue 14 item 8: two specs whose models share a name are refused rather than one
    /// module silently replacing the other, and a model named like the simulator core's
    /// file gets a module file of its own.
    #[test]
    fn two_specs_never_write_one_file() {
        let dir = std::env::temp_dir().join(format!("robc-clash-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let spec = |model: &str, k: u32| {
            format!(
                "model {model} {{\n  uncertain q in [1, 2]\n  state x\n  state v\n  input u\n  \
                 output x\n  A = [[0, 1], [-{k}, -q]]\n  b = [0, 1]\n}}\ndesign {{ track x order 1 }}\n"
            )
        };
        let (a, b) = (dir.join("a.rt"), dir.join("b.rt"));
        std::fs::write(&a, spec("m", 1)).unwrap();
        std::fs::write(&b, spec("m", 2)).unwrap();
        let out = dir.join("out");
        let mut config = Config::new();
        config.out_dir(&out).emit_rerun_directives(false);
        let e = config.compile(&[&a, &b]).unwrap_err();
        assert!(e.to_string().contains("b.rt"), "{e}");
        assert_eq!(e.specs().len(), 1);
        assert_eq!(e.specs()[0].diagnostics[0].code, "E0603");
        // The first spec's module stands.
        let first = generate(&a.display().to_string(), &spec("m", 1)).unwrap();
        assert_eq!(
            std::fs::read_to_string(out.join("m.rs")).unwrap(),
            first.files[0].contents
        );
        let core = dir.join("core.rt");
        std::fs::write(&core, spec("robc_sim_core", 1)).unwrap();
        config.compile(&[&core]).unwrap();
        let module = std::fs::read_to_string(out.join("robc_sim_core_model.rs")).unwrap();
        assert!(module.contains("include!(\"robc_sim_core.rs\")"));
        assert!(module.contains("/robc/robc_sim_core_model.rs"));
        let core_file = std::fs::read_to_string(out.join("robc_sim_core.rs")).unwrap();
        assert_eq!(core_file, crate::codegen::scenarios::core_file());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
