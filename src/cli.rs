//! The `robc` command line: parses arguments (clap), reads spec files, runs the pipeline and
//! prints diagnostics. Consumes argv, produces output files, stdout/stderr and an exit code
//! (0 success, 1 the spec has errors, 2 usage or I/O problems).
//!
//! Later stages plug in here: each `--emit` kind dispatches to one function in
//! [`emit_one`]; a new subcommand is one more [`Command`] variant and one `run_*` function.

use clap::{Parser, Subcommand, ValueEnum};
use robc::diag::{self, Diagnostic, Diagnostics, codes};
use std::io::{IsTerminal, Read, Write};
use std::path::{Path, PathBuf};

/// Exit codes.
pub const EXIT_OK: i32 = 0;
pub const EXIT_SPEC_ERRORS: i32 = 1;
pub const EXIT_USAGE: i32 = 2;

#[derive(Parser, Debug)]
#[command(
    name = "robc",
    version,
    about = "Compiler for uncertain-system specs (.rt): derives A**, \
    synthesises a certified robust tracking gain, generates Rust"
)]
pub struct Cli {
    /// When to colour diagnostics.
    #[arg(long, value_enum, default_value_t = ColorChoice::Auto, global = true)]
    pub color: ColorChoice,
    /// How to print diagnostics: for people, or as JSON on stdout.
    #[arg(long, value_enum, default_value_t = MessageFormat::Human, global = true)]
    pub message_format: MessageFormat,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum ColorChoice {
    Auto,
    Always,
    Never,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum MessageFormat {
    Human,
    Json,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Parse and check a spec; print its diagnostics.
    Check {
        /// The .rt file.
        file: PathBuf,
    },
    /// Check a spec and produce the requested outputs.
    Compile {
        /// The .rt file.
        file: PathBuf,
        /// Directory for output files (default: the report goes to stdout).
        #[arg(short = 'o', long = "out-dir")]
        out_dir: Option<PathBuf>,
        /// What to produce (repeat or separate with commas).
        #[arg(long, value_enum, value_delimiter = ',', default_values_t = [Emit::Report])]
        emit: Vec<Emit>,
    },
    /// Print the long explanation of a diagnostic code, e.g. `robc explain E0101`.
    Explain {
        /// The code, e.g. E0101.
        code: String,
    },
}

/// The outputs of `robc compile`. Each dispatches to one function in [`emit_one`].
#[derive(Copy, Clone, Debug, PartialEq, Eq, PartialOrd, Ord, ValueEnum)]
pub enum Emit {
    /// Human-readable design report (A**, T, eps regions, gains, certificate).
    Report,
    /// The same content as machine-readable JSON.
    Json,
    /// Rust source: one module per model with the controller, the plant and the scenario
    /// simulator (the files `robc::Config` writes in a build script).
    Rust,
    /// The same module as `rust` (its `sim` submodule is the simulator).
    Simulator,
    /// Simulation plots (SVG) for each scenario.
    Plots,
}

impl Emit {
    fn name(self) -> &'static str {
        match self {
            Emit::Report => "report",
            Emit::Json => "json",
            Emit::Rust => "rust",
            Emit::Simulator => "simulator",
            Emit::Plots => "plots",
        }
    }
}

/// What one emit function did. (`Stdout` and `Files` are produced once later stages fill in
/// [`emit_one`].)
#[allow(
    dead_code,
    reason = "variants are produced by the stages still being built"
)]
pub enum Emitted {
    /// Text for stdout (when no output directory was given).
    Stdout(String),
    /// Files written.
    Files(Vec<PathBuf>),
    /// The stage that produces it is not built yet: the reason, said plainly.
    NotImplemented(&'static str),
}

/// Runs the CLI; returns the process exit code. Never panics on user input.
pub fn run(cli: Cli) -> i32 {
    let out = Output::new(cli.color, cli.message_format);
    match &cli.command {
        Command::Check { file } => run_check(&out, file),
        Command::Compile {
            file,
            out_dir,
            emit,
        } => run_compile(&out, file, out_dir.as_deref(), emit),
        Command::Explain { code } => run_explain(code),
    }
}

/// Where and how diagnostics and messages go.
struct Output {
    colour: bool,
    format: MessageFormat,
}

impl Output {
    fn new(color: ColorChoice, format: MessageFormat) -> Output {
        let colour = match color {
            ColorChoice::Always => true,
            ColorChoice::Never => false,
            ColorChoice::Auto => {
                std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none()
            }
        };
        Output { colour, format }
    }

    /// Prints diagnostics (human: stderr; JSON: stdout).
    fn diagnostics(&self, name: &str, source: &str, diags: &[Diagnostic]) {
        match self.format {
            MessageFormat::Json => {
                say_out(&format!("{}\n", diag::render::json(name, source, diags)))
            }
            MessageFormat::Human => {
                // The same text a build script prints through robc::Config.
                say_err(&diag::render::for_terminal(
                    name,
                    source,
                    diags,
                    self.colour,
                ));
            }
        }
    }

    /// A progress or status line (human mode only; JSON mode keeps stdout machine-readable).
    fn status(&self, line: &str) {
        if self.format == MessageFormat::Human {
            say_err(&format!("{line}\n"));
        }
    }
}

// Writing to a closed pipe must not panic: errors are ignored.
fn say_out(s: &str) {
    let _ = std::io::stdout().write_all(s.as_bytes());
}
fn say_err(s: &str) {
    let _ = std::io::stderr().write_all(s.as_bytes());
}

/// A spec file read from disk: its text (lossy if it was not UTF-8) and the check result.
struct Loaded {
    name: String,
    source: String,
    result: Result<robc::ir::Spec, Diagnostics>,
}

/// Reads and checks a file. I/O problems are reported here and give `Err(EXIT_USAGE)`.
fn load(file: &Path) -> Result<Loaded, i32> {
    let name = file.display().to_string();
    let mut bytes = Vec::new();
    let read = std::fs::File::open(file).and_then(|f| {
        // Read one byte past the limit so that an over-large file is detected without
        // reading all of it.
        f.take(robc::syntax::limits::MAX_FILE_BYTES as u64 + 1)
            .read_to_end(&mut bytes)
    });
    if let Err(e) = read {
        say_err(&format!("error: cannot read `{name}`: {e}\n"));
        return Err(EXIT_USAGE);
    }
    let (source, result) = robc::check_bytes(&name, &bytes);
    Ok(Loaded {
        name,
        source,
        result,
    })
}

fn run_check(out: &Output, file: &Path) -> i32 {
    let loaded = match load(file) {
        Ok(l) => l,
        Err(code) => return code,
    };
    match &loaded.result {
        Ok(spec) => {
            if out.format == MessageFormat::Json {
                say_out("[]\n");
            }
            out.status(&format!("ok: {}", summary(&loaded.name, spec)));
            EXIT_OK
        }
        Err(diags) => {
            out.diagnostics(&loaded.name, &loaded.source, diags);
            EXIT_SPEC_ERRORS
        }
    }
}

fn summary(name: &str, spec: &robc::ir::Spec) -> String {
    let m = &spec.model;
    let plural = |n: usize, w: &str| format!("{n} {w}{}", if n == 1 { "" } else { "s" });
    format!(
        "`{name}`: model {}, {}, {}, r = {}, {}",
        m.name,
        plural(m.states.len(), "state"),
        plural(m.params.len(), "uncertain parameter"),
        spec.design.order,
        plural(spec.scenarios.len(), "scenario"),
    )
}

fn run_compile(out: &Output, file: &Path, out_dir: Option<&Path>, emit: &[Emit]) -> i32 {
    let loaded = match load(file) {
        Ok(l) => l,
        Err(code) => return code,
    };
    let spec = match &loaded.result {
        Ok(spec) => spec,
        Err(diags) => {
            out.diagnostics(&loaded.name, &loaded.source, diags);
            return EXIT_SPEC_ERRORS;
        }
    };
    if out.format == MessageFormat::Json {
        say_out("[]\n");
    }
    out.status(&format!("checked {}", summary(&loaded.name, spec)));
    if let Some(dir) = out_dir
        && let Err(e) = std::fs::create_dir_all(dir)
    {
        say_err(&format!("error: cannot create `{}`: {e}\n", dir.display()));
        return EXIT_USAGE;
    }
    let mut kinds = emit.to_vec();
    kinds.sort();
    kinds.dedup();
    // `rust` and `simulator` write the same module (controller, plant and simulator).
    if kinds.contains(&Emit::Rust) {
        kinds.retain(|k| *k != Emit::Simulator);
    }
    let mut missing = Vec::new();
    for kind in kinds {
        match emit_one(kind, spec, &loaded, out_dir, out) {
            Ok(Emitted::Stdout(text)) => say_out(&text),
            Ok(Emitted::Files(files)) => {
                for f in files {
                    out.status(&format!("wrote {}", f.display()));
                }
            }
            Ok(Emitted::NotImplemented(why)) => {
                out.status(&format!(
                    "not implemented yet: --emit {} ({why})",
                    kind.name()
                ));
                missing.push(kind.name());
            }
            Err(code) => return code,
        }
    }
    if !missing.is_empty() {
        out.status(&format!(
            "note: the spec checks; robc produced no {} output because those stages are not built yet",
            missing.join(", ")
        ));
    }
    EXIT_OK
}

/// One output kind. Each later stage fills in its arm; errors are exit codes after the
/// function has printed its diagnostics.
fn emit_one(
    kind: Emit,
    spec: &robc::ir::Spec,
    loaded: &Loaded,
    out_dir: Option<&Path>,
    out: &Output,
) -> Result<Emitted, i32> {
    Ok(match kind {
        Emit::Report => Emitted::NotImplemented("needs derive, synth and verify"),
        Emit::Json => Emitted::NotImplemented("needs derive, synth and verify"),
        // One module holds controller, plant and simulator: both kinds write the files
        // `robc::Config::new().compile(..)` writes.
        Emit::Rust | Emit::Simulator => emit_rust(spec, loaded, out_dir, out)?,
        Emit::Plots => Emitted::NotImplemented("needs synth and sim"),
    })
}

/// `--emit rust`: the generated module (the same files as `robc::Config` with its defaults),
/// written into the output directory, or printed to stdout without one.
fn emit_rust(
    spec: &robc::ir::Spec,
    loaded: &Loaded,
    out_dir: Option<&Path>,
    out: &Output,
) -> Result<Emitted, i32> {
    let options = robc::codegen::Options::default();
    let generated = match robc::build::generate_spec(spec, &loaded.name, &options) {
        Ok(g) => g,
        Err(diags) => {
            out.diagnostics(&loaded.name, &loaded.source, &diags);
            return Err(EXIT_SPEC_ERRORS);
        }
    };
    let Some(dir) = out_dir else {
        return Ok(Emitted::Stdout(
            generated
                .files
                .iter()
                .map(|f| f.contents.as_str())
                .collect(),
        ));
    };
    let mut files = Vec::new();
    for f in &generated.files {
        let path = dir.join(&f.path);
        if let Err(e) = robc::build::write_if_changed(&path, &f.contents) {
            say_err(&format!("error: cannot write `{}`: {e}\n", path.display()));
            return Err(EXIT_USAGE);
        }
        files.push(path);
    }
    Ok(Emitted::Files(files))
}

fn run_explain(code: &str) -> i32 {
    match codes::lookup(code) {
        Some(info) => {
            say_out(&format!(
                "{}: {}\n\n{}\n",
                info.code,
                info.title,
                wrap(info.explanation, 80)
            ));
            EXIT_OK
        }
        None => {
            let suggestion = robc::sema::did_you_mean(code, codes::REGISTRY.iter().map(|c| c.code))
                .map(|c| format!(" (did you mean {c}?)"))
                .unwrap_or_default();
            say_err(&format!(
                "error: unknown diagnostic code `{code}`{suggestion}\n"
            ));
            EXIT_USAGE
        }
    }
}

/// Greedy word wrap for explanations.
fn wrap(text: &str, width: usize) -> String {
    let mut out = String::new();
    let mut line = 0usize;
    for word in text.split_whitespace() {
        if line > 0 && line + 1 + word.len() > width {
            out.push('\n');
            line = 0;
        } else if line > 0 {
            out.push(' ');
            line += 1;
        }
        out.push_str(word);
        line += word.len();
    }
    out
}
