//! The public API for builds (architecture.md, "Public API for builds"; modelled on
//! prost-build): consumes `.rt` specs (paths for [`Config::compile`], source text for the
//! pure [`generate`]) and produces the generated Rust modules of [`crate::codegen`],
//! written to the output directory only when their contents change.
//!
//! In a build script:
//!
//! ```no_run
//! // build.rs
//! fn main() -> std::io::Result<()> {
//!     robc::Config::new().compile(&["../f16.rt"])
//! }
//! // src/lib.rs: pub mod f16 { include!(concat!(env!("OUT_DIR"), "/robc/f16.rs")); }
//! ```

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
/// ([`crate::output::write_atomic`]): an interrupted build never leaves a truncated module.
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

/// Builder for build scripts: `Config::new().out_dir(..).compile(&[..])`.
#[derive(Clone, Debug, Default)]
pub struct Config {
    out_dir: Option<PathBuf>,
    options: codegen::Options,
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

    /// Whether to emit `pub mod sim` (the scenario simulator, needs `std`; default on).
    /// Turning it on also turns on the plant.
    pub fn emit_simulator(&mut self, on: bool) -> &mut Config {
        self.options.simulator = on;
        if on {
            self.options.plant = true;
        }
        self
    }

    /// Whether to emit `pub mod plant` (needs `std`; default on). With the plant and the
    /// simulator off the module uses `core` only and fits a `no_std` crate.
    pub fn emit_plant(&mut self, on: bool) -> &mut Config {
        self.options.plant = on;
        if !on {
            self.options.simulator = false;
        }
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

    /// The generation options this configuration stands for.
    pub fn options(&self) -> &codegen::Options {
        &self.options
    }

    /// Pure generation with this configuration's options (no files touched).
    pub fn generate(&self, name: &str, source: &str) -> Result<Generated, Diagnostics> {
        generate_with(name, source, &self.options)
    }

    /// Compiles every spec and writes `<model>.rs` for each into the output directory,
    /// only when its content changed. A spec with errors prints the same rendered
    /// diagnostics as `robc check` to stderr (cargo shows them when the build fails) and
    /// makes the call return an error after all specs were tried.
    pub fn compile(&self, specs: &[impl AsRef<Path>]) -> io::Result<()> {
        let dir = match &self.out_dir {
            Some(d) => d.clone(),
            None => match std::env::var_os("OUT_DIR") {
                Some(d) => PathBuf::from(d).join("robc"),
                None => {
                    return Err(io::Error::other(
                        "robc::Config: OUT_DIR is not set (not in a build script); call out_dir()",
                    ));
                }
            },
        };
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
            let bytes = std::fs::read(path)
                .map_err(|e| io::Error::new(e.kind(), format!("cannot read `{name}`: {e}")))?;
            let mut outcome =
                crate::pipeline::run_bytes(&name, &bytes, &generate_options(&name, &self.options));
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
                eprintln!(
                    "error[E0603]: `{name}` and `{first}` both generate `{file}` (their models have one \
                     name); rename one of the models"
                );
                failed.push(name);
                continue;
            }
            match result {
                Ok((compilation, generated)) => {
                    for f in &generated.files {
                        written.insert(f.path.clone(), name.clone());
                    }
                    write_generated(&dir, &generated)?;
                    if self.design_snapshot {
                        crate::report::snapshot::write(&dir, &compilation)?;
                    }
                }
                Err(diags) => {
                    eprint!(
                        "{}",
                        diag::render::for_terminal(&name, &source, &diags, false)
                    );
                    failed.push(name);
                }
            }
        }
        if failed.is_empty() {
            Ok(())
        } else {
            Err(io::Error::other(format!(
                "robc: {} has errors (diagnostics above)",
                failed.join(", ")
            )))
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
        assert!(config.compile(&[&bad]).is_err());
        let _ = std::fs::remove_dir_all(&dir);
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
