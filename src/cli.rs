//! The `robc` command line: parses arguments (clap), reads spec files, runs the pipeline and
//! prints diagnostics. Consumes argv, produces output files, stdout/stderr and an exit code
//! (0 success, 1 the spec has errors, 2 usage or I/O problems).
//!
//! Later stages plug in here: each `--emit` kind dispatches to one function in
//! `emit_one`; a new subcommand is one more [`Command`] variant and one `run_*` function.

use crate::diag::{self, Diagnostic, Diagnostics, codes};
use clap::{Parser, Subcommand, ValueEnum};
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
        /// The .rt file; `-` reads the spec from stdin.
        file: PathBuf,
    },
    /// Check a spec and produce the requested outputs.
    Compile {
        /// The .rt file; `-` reads the spec from stdin.
        file: PathBuf,
        /// Directory for output files (default: the report goes to stdout).
        #[arg(short = 'o', long = "out-dir")]
        out_dir: Option<PathBuf>,
        /// What to produce (repeat or separate with commas).
        #[arg(long, value_enum, value_delimiter = ',', default_values_t = [Emit::Report])]
        emit: Vec<Emit>,
    },
    /// Simulate a scenario of a spec in closed loop; write CSV and SVG plots.
    Simulate {
        /// The .rt file; `-` reads the spec from stdin.
        file: PathBuf,
        /// The scenario to run (default: the first).
        #[arg(long)]
        scenario: Option<String>,
        /// Write the trace as CSV here (default: stdout when no --plot is given).
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Write the response plot (paper Fig. 4 style) here; the efficiency and
        /// disturbance plot (Fig. 3 style) goes next to it as NAME-inputs.svg.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Override the designed gains with f1,f2,... (integral gains first, then state
        /// gains). Default: run the whole pipeline and simulate the designed, certified gains.
        #[arg(long, allow_hyphen_values = true)]
        gains: Option<String>,
        /// Override the scenario's integrator.
        #[arg(long, value_enum)]
        integrator: Option<IntegratorChoice>,
        /// Stop the integrator exactly at every output step instead of sampling the output
        /// from Rodas5P's continuous extension (slower; see docs/performance.md).
        #[arg(long)]
        no_dense: bool,
    },
    /// Print the long explanation of a diagnostic code, e.g. `robc explain E0101`.
    Explain {
        /// The code, e.g. E0101.
        code: String,
    },
    /// Lay out specs in the canonical layout (docs/language.md, "Layout"), in place.
    Fmt {
        /// Change nothing: print a diff for every file that is not laid out canonically and
        /// exit with 1 if there is one.
        #[arg(long)]
        check: bool,
        /// The .rt files; `-` reads stdin and writes stdout.
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
    /// Run the language server on stdin and stdout, for editors (editors/README.md).
    Lsp,
    /// Print a shell completion script, e.g. `robc completions bash > ~/.local/share/bash-completion/completions/robc`.
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
    /// Print the man page (roff) generated from these definitions, e.g. `robc man > robc.1`.
    Man,
}

/// The integrators `robc simulate` offers.
#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum IntegratorChoice {
    /// Rodas5P, L-stable Rosenbrock of order 5 with step-size control (the default).
    Stiff,
    /// Fixed-step RK4 at the output step.
    Rk4,
    /// Adaptive Dormand-Prince 5(4).
    Dopri,
}

/// The outputs of `robc compile`. Each dispatches to one function in `emit_one`.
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

/// What one emit function produced. Files are written only after every kind has been
/// computed and every path checked (see `write_planned`).
pub enum Emitted {
    /// Output for stdout (when no output directory was given).
    Stdout(Stdout),
    /// Files to write.
    Files(Vec<Planned>),
    /// The stage that produces it is not built yet: the reason, said plainly.
    NotImplemented(&'static str),
}

/// Output for stdout: text, or the JSON report (a value inside the JSON-mode document).
pub enum Stdout {
    Text(String),
    Json(serde_json::Value),
}

/// One output file, not written yet.
pub struct Planned {
    path: PathBuf,
    contents: Contents,
    /// Leave the file alone when it already holds `contents` (generated Rust: cargo and
    /// editors then see no change).
    if_changed: bool,
}

/// What a planned file will hold.
enum Contents {
    Text(String),
    /// Already written to its temporary (a CSV streamed while simulating); only the
    /// rename is left.
    Staged(crate::output::AtomicFile),
}

impl Planned {
    fn new(path: PathBuf, contents: String) -> Planned {
        Planned {
            path,
            contents: Contents::Text(contents),
            if_changed: false,
        }
    }

    fn staged(path: PathBuf, file: crate::output::AtomicFile) -> Planned {
        Planned {
            path,
            contents: Contents::Staged(file),
            if_changed: false,
        }
    }
}

/// Refuses (E0603) when one of `paths` is an input or comes twice.
fn check_outputs<'a>(
    out: &Output,
    inputs: &[&Path],
    paths: impl IntoIterator<Item = &'a Path>,
) -> Result<(), i32> {
    let mut outputs = crate::output::Outputs::new();
    for input in inputs {
        outputs.input(input);
    }
    for path in paths {
        if let Err(d) = outputs.plan(path) {
            out.coded_error(&d);
            return Err(EXIT_USAGE);
        }
    }
    Ok(())
}

/// Checks every planned file against the inputs and against each other (E0603: robc never
/// writes over a file it read, nor two outputs to one path), then writes them all. Checking
/// first means a refused run writes nothing. Returns the paths written.
fn write_planned(out: &Output, inputs: &[&Path], files: Vec<Planned>) -> Result<Vec<PathBuf>, i32> {
    check_outputs(out, inputs, files.iter().map(|f| f.path.as_path()))?;
    let mut written = Vec::with_capacity(files.len());
    for f in files {
        let result = match f.contents {
            Contents::Text(text) if f.if_changed => {
                crate::build::write_if_changed(&f.path, &text).map(|_| ())
            }
            Contents::Text(text) => crate::output::write_atomic(&f.path, text.as_bytes()),
            Contents::Staged(file) => file.commit(),
        };
        if let Err(e) = result {
            out.error(&format!("cannot write `{}`: {e}", f.path.display()));
            return Err(EXIT_USAGE);
        }
        written.push(f.path);
    }
    Ok(written)
}

/// Simulates `scenario` and streams its CSV into `csv` row by row as the runs are computed
/// (buffered), keeping for the plots only what they draw when `plots` is set: the memory
/// bound of docs/language.md, "Limits". Returns the plots' keeper and the runs' summaries;
/// `csv` has been flushed.
fn stream_simulation(
    spec: &crate::ir::Spec,
    gains: &[f64],
    scenario: &crate::ir::Scenario,
    options: &crate::sim::SimOptions,
    csv: Option<&mut dyn Write>,
    plots: bool,
    progress: &mut dyn FnMut(f64),
) -> Result<
    (
        Option<crate::sim::plot::Keeper>,
        Vec<crate::sim::RunSummary>,
    ),
    crate::sim::SimError,
> {
    use crate::sim::SimError;
    let outline = crate::sim::outline(spec, scenario, options);
    let mut writer = match csv {
        Some(w) => Some(
            crate::sim::csv::Writer::new(std::io::BufWriter::with_capacity(1 << 16, w), &outline)
                .map_err(SimError::Io)?,
        ),
        None => None,
    };
    let mut keeper = plots.then(|| crate::sim::plot::Keeper::new(&outline));
    let sink = &mut crate::sim::Tee(&mut writer, &mut keeper);
    let summaries = crate::sim::simulate_into(spec, gains, scenario, options, progress, sink)?;
    if let Some(w) = writer {
        // `into_inner` flushes the buffer and reports what a drop would swallow.
        let inner = w
            .into_inner()
            .into_inner()
            .map_err(|e| SimError::Io(e.into_error()))?;
        inner.flush().map_err(SimError::Io)?;
    }
    Ok((keeper, summaries))
}

/// Stdout for a streamed CSV: the first failed write is kept for [`finish_stdout`] (exit 2)
/// like [`say_out`]'s, and stops the simulation instead of computing rows nobody reads.
struct StdoutWriter;

impl Write for StdoutWriter {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let mut failed = STDOUT_ERROR.lock().unwrap_or_else(|p| p.into_inner());
        if failed.is_some() {
            return Err(std::io::Error::other("stdout failed before"));
        }
        match std::io::stdout().write_all(buf) {
            Ok(()) => Ok(buf.len()),
            Err(e) => {
                let again = std::io::Error::new(e.kind(), e.to_string());
                *failed = Some(e);
                Err(again)
            }
        }
    }
    fn flush(&mut self) -> std::io::Result<()> {
        std::io::stdout().flush()
    }
}

/// Runs the CLI; returns the process exit code. Never panics on user input.
pub fn run(cli: Cli) -> i32 {
    let out = Output::new(cli.color, cli.message_format);
    let code = match &cli.command {
        Command::Check { file } => run_check(&out, file),
        Command::Compile {
            file,
            out_dir,
            emit,
        } => run_compile(&out, file, out_dir.as_deref(), emit),
        Command::Simulate {
            file,
            scenario,
            csv,
            plot,
            gains,
            integrator,
            no_dense,
        } => run_simulate(
            &out,
            &SimulateArgs {
                file,
                scenario: scenario.as_deref(),
                csv: csv.as_deref(),
                plot: plot.as_deref(),
                gains: gains.as_deref(),
                integrator: *integrator,
                dense: !*no_dense,
            },
        ),
        Command::Explain { code } => run_explain(&out, code),
        Command::Fmt { check, files } => run_fmt(&out, files, *check),
        // The language server, completions and the man page own stdout: no JSON document.
        Command::Lsp => return crate::lsp::run(),
        Command::Completions { shell } => {
            use clap::CommandFactory;
            let mut script = Vec::new();
            clap_complete::generate(*shell, &mut Cli::command(), "robc", &mut script);
            say_out(&String::from_utf8_lossy(&script));
            return finish_stdout(EXIT_OK);
        }
        Command::Man => {
            use clap::CommandFactory;
            let mut page = Vec::new();
            return finish_stdout(
                match clap_mangen::Man::new(Cli::command()).render(&mut page) {
                    Ok(()) => {
                        say_out(&String::from_utf8_lossy(&page));
                        EXIT_OK
                    }
                    Err(e) => {
                        say_err(&format!("error: cannot render the man page: {e}\n"));
                        EXIT_USAGE
                    }
                },
            );
        }
    };
    finish_stdout(out.finish(code))
}

/// `robc fmt [--check] FILES`: formats each file in place (`-`: stdin to stdout); with
/// `--check`, prints a unified diff of each file that would change instead and exits 1.
/// A file with a syntax error gets its diagnostic and exit code 1; unreadable files 2.
fn run_fmt(out: &Output, files: &[PathBuf], check: bool) -> i32 {
    let mut code = EXIT_OK;
    let mut unformatted = 0;
    for file in files {
        let stdin = file.as_os_str() == "-";
        let name = if stdin {
            "<stdin>".to_string()
        } else {
            file.display().to_string()
        };
        let mut bytes = Vec::new();
        let read = if stdin {
            std::io::stdin().read_to_end(&mut bytes)
        } else {
            std::fs::File::open(file).and_then(|mut f| f.read_to_end(&mut bytes))
        };
        if let Err(e) = read {
            out.error(&format!("cannot read `{name}`: {e}"));
            code = code.max(EXIT_USAGE);
            continue;
        }
        let Ok(source) = std::str::from_utf8(&bytes) else {
            // The checker's diagnostic for the bytes (E0009, or E0002 when too large).
            let (text, result) = crate::check_bytes(&bytes);
            out.diagnostics(&name, &text, result.err().as_deref().unwrap_or_default());
            code = code.max(EXIT_SPEC_ERRORS);
            continue;
        };
        let formatted = match crate::fmt::format(source) {
            Ok(f) => f,
            Err(d) => {
                out.diagnostics(&name, source, &[d]);
                code = code.max(EXIT_SPEC_ERRORS);
                continue;
            }
        };
        if check {
            if formatted != source {
                let diff = similar::TextDiff::from_lines(source, &formatted);
                out.text(
                    "diff",
                    &diff
                        .unified_diff()
                        .header(&name, &format!("{name} (formatted)"))
                        .to_string(),
                );
                code = code.max(EXIT_SPEC_ERRORS);
                unformatted += 1;
            }
        } else if stdin {
            out.text("formatted", &formatted);
        } else if formatted != source {
            // Formatting rewrites its input on purpose.
            if let Err(e) = crate::output::write_atomic(file, formatted.as_bytes()) {
                out.error(&format!("cannot write `{name}`: {e}"));
                code = code.max(EXIT_USAGE);
                continue;
            }
            out.status(&format!("formatted {name}"));
            if out.json() {
                out.doc.borrow_mut().files.push(name);
            }
        }
    }
    if unformatted > 0 {
        out.status(&format!(
            "{unformatted} file{} not formatted: run `robc fmt` on {}",
            if unformatted == 1 { " is" } else { "s are" },
            if unformatted == 1 { "it" } else { "them" }
        ));
    }
    code
}

/// Where `robc simulate --plot NAME.svg` puts its second plot: `NAME-inputs.svg`.
fn inputs_plot_path(plot: &Path) -> PathBuf {
    PathBuf::from(format!("{}-inputs.svg", plot.with_extension("").display()))
}

/// The arguments of `robc simulate`.
struct SimulateArgs<'a> {
    file: &'a Path,
    scenario: Option<&'a str>,
    csv: Option<&'a Path>,
    plot: Option<&'a Path>,
    gains: Option<&'a str>,
    integrator: Option<IntegratorChoice>,
    dense: bool,
}

/// The checked spec of a loaded file, or its diagnostics printed and the exit code.
fn checked<'a>(out: &Output, loaded: &'a Loaded) -> Result<&'a crate::ir::Spec, i32> {
    match &loaded.result {
        Ok(spec) => Ok(spec),
        Err(diags) => {
            out.diagnostics(&loaded.name, &loaded.source, diags);
            Err(EXIT_SPEC_ERRORS)
        }
    }
}

fn run_simulate(out: &Output, args: &SimulateArgs<'_>) -> i32 {
    let loaded = match load(out, args.file) {
        Ok(l) => l,
        Err(code) => return code,
    };
    let spec = match checked(out, &loaded) {
        Ok(spec) => spec,
        Err(code) => return code,
    };
    // The output paths are known now: refuse a collision before a design and a simulation.
    let inputs_plot = args.plot.map(inputs_plot_path);
    let paths = args
        .csv
        .into_iter()
        .chain(args.plot)
        .chain(inputs_plot.as_deref());
    if let Err(code) = check_outputs(out, &[args.file], paths) {
        return code;
    }
    // The scenario first: a misspelt name should not wait for a whole design.
    let Some(scenario) = crate::sim::find_scenario(spec, args.scenario) else {
        let names: Vec<&str> = spec.scenarios.iter().map(|s| s.name.as_str()).collect();
        out.error(&match args.scenario {
            Some(n) => format!(
                "no scenario `{n}` in `{}` (it has: {})",
                loaded.name,
                if names.is_empty() {
                    "none".to_string()
                } else {
                    names.join(", ")
                }
            ),
            None => format!("`{}` has no scenario to simulate", loaded.name),
        });
        return EXIT_USAGE;
    };
    let gains = match args.gains {
        Some(list) => match crate::sim::parse_gains(list) {
            // A wrong count is as much a usage error as a malformed number (exit code 2),
            // reported with its code.
            Ok(g) => match crate::sim::check_gains(spec, &g) {
                Ok(()) => g,
                Err(mut d) => {
                    // About the command line, not a place in the spec: no excerpt.
                    d.labels.clear();
                    out.coded_error(&d);
                    return EXIT_USAGE;
                }
            },
            Err(e) => {
                out.error(&format!("--gains: {e}"));
                return EXIT_USAGE;
            }
        },
        // No override: the designed gains of the whole pipeline.
        None => match with_ticker(|| crate::compile_spec(spec.clone())) {
            Ok(c) => {
                out.status(&format!(
                    "designed gains f = [{}]",
                    c.design
                        .gains
                        .iter()
                        .map(|g| crate::numfmt::significant(*g, 6))
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
                c.design.gains
            }
            Err(diags) => {
                out.diagnostics(&loaded.name, &loaded.source, &diags);
                return EXIT_SPEC_ERRORS;
            }
        },
    };
    let options = crate::sim::SimOptions {
        integrator: args.integrator.map(|i| match i {
            IntegratorChoice::Stiff => crate::ir::Integrator::Stiff,
            IntegratorChoice::Rk4 => crate::ir::Integrator::Rk4,
            IntegratorChoice::Dopri => crate::ir::Integrator::DormandPrince,
        }),
        dense_output: args.dense,
        ..crate::sim::SimOptions::default()
    };
    // The CSV streams into its destination as the runs are computed: a temporary that is
    // renamed over --csv only when everything succeeded, stdout row by row, or (JSON mode)
    // memory for the document's `outputs.csv`.
    let mut staged = match args.csv {
        Some(path) => match crate::output::AtomicFile::create(path) {
            Ok(f) => Some(f),
            Err(e) => {
                out.error(&format!("cannot write `{}`: {e}", path.display()));
                return EXIT_USAGE;
            }
        },
        None => None,
    };
    let to_stdout = args.csv.is_none() && args.plot.is_none();
    let mut json_csv = Vec::new();
    let mut stdout = StdoutWriter;
    let csv: Option<&mut dyn Write> = match &mut staged {
        Some(f) => Some(f),
        None if to_stdout && out.json() => Some(&mut json_csv),
        None if to_stdout => Some(&mut stdout),
        None => None,
    };
    let mut bar = crate::sim::progress::ProgressBar::new();
    out.status(&crate::sim::describe_integration(scenario, &options));
    if let Some(line) = crate::sim::describe_loop(spec) {
        out.status(&line);
    }
    let result = stream_simulation(
        spec,
        &gains,
        scenario,
        &options,
        csv,
        args.plot.is_some(),
        &mut |f| bar.update(f),
    );
    bar.finish();
    let (keeper, summaries) = match result {
        Ok(r) => r,
        Err(crate::sim::SimError::Diagnostics(diags)) => {
            out.diagnostics(&loaded.name, &loaded.source, &diags);
            return EXIT_SPEC_ERRORS;
        }
        Err(crate::sim::SimError::Io(e)) => {
            // A failed stdout is reported once, by `finish_stdout`.
            if let Some(path) = args.csv {
                out.error(&format!("cannot write `{}`: {e}", path.display()));
            }
            return EXIT_USAGE;
        }
    };
    for run in &summaries {
        out.status(&format!(
            "run {}: e({} s) = {:.6e}, {} steps",
            run.label, run.t_end, run.error_end, run.stats.steps
        ));
    }
    if to_stdout && out.json() {
        out.text("csv", &String::from_utf8_lossy(&json_csv));
    }
    let mut files = Vec::new();
    if let (Some(path), Some(file)) = (args.csv, staged) {
        files.push(Planned::staged(path.to_path_buf(), file));
    }
    if let (Some(path), Some(inputs), Some(keeper)) = (args.plot, &inputs_plot, &keeper) {
        let svgs = keeper
            .response_svg()
            .and_then(|r| Ok((r, keeper.inputs_svg()?)));
        let (response, inputs_svg) = match svgs {
            Ok(s) => s,
            Err(d) => {
                out.diagnostics(&loaded.name, &loaded.source, &[d]);
                return EXIT_SPEC_ERRORS;
            }
        };
        files.push(Planned::new(path.to_path_buf(), response));
        files.push(Planned::new(inputs.clone(), inputs_svg));
    }
    match write_planned(out, &[args.file], files) {
        Ok(written) => {
            for p in written {
                out.wrote(&p);
            }
            EXIT_OK
        }
        Err(code) => code,
    }
}

/// Where and how diagnostics and messages go. With `--message-format json`, nothing is
/// printed on stdout until [`Output::finish`] prints the one JSON document of the run
/// (README.md, "Machine-readable output"), whichever stage stopped it.
struct Output {
    colour: bool,
    format: MessageFormat,
    doc: std::cell::RefCell<JsonDoc>,
}

/// What a JSON-mode run collects for its one document (its exit code is set at the end).
type JsonDoc = crate::view::Run;

impl Output {
    fn new(color: ColorChoice, format: MessageFormat) -> Output {
        let colour = match color {
            ColorChoice::Always => true,
            ColorChoice::Never => false,
            ColorChoice::Auto => {
                std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none()
            }
        };
        Output {
            colour,
            format,
            doc: Default::default(),
        }
    }

    fn json(&self) -> bool {
        self.format == MessageFormat::Json
    }

    /// Reports diagnostics (human: stderr; JSON: the document's `diagnostics`).
    fn diagnostics(&self, name: &str, source: &str, diags: &[Diagnostic]) {
        if self.json() {
            let items = diag::render::view(name, source, diags);
            self.doc.borrow_mut().diagnostics.extend(items);
        } else {
            // The same text a build script prints through robc::Config.
            say_err(&diag::render::for_terminal(
                name,
                source,
                diags,
                self.colour,
            ));
        }
    }

    /// A coded error that is not about a place in the spec (E0603): no source excerpt and
    /// no "the spec has errors" summary.
    fn coded_error(&self, d: &Diagnostic) {
        let one = std::slice::from_ref(d);
        if self.json() {
            self.diagnostics("", "", one);
        } else if self.colour {
            say_err(&diag::render::colored("", "", one));
        } else {
            say_err(&diag::render::plain("", "", one));
        }
    }

    /// A problem without a code (I/O, usage): always on stderr; in JSON mode also in the
    /// document's `errors`.
    fn error(&self, message: &str) {
        say_err(&format!("error: {message}\n"));
        if self.json() {
            self.doc.borrow_mut().errors.push(message.to_string());
        }
    }

    /// Text a command produces (a report, a CSV, ...): stdout, or in JSON mode the
    /// document's `outputs.KIND` (appended to when a command produces several).
    fn text(&self, kind: &str, text: &str) {
        if !self.json() {
            say_out(text);
            return;
        }
        let mut doc = self.doc.borrow_mut();
        match doc.outputs.get_mut(kind) {
            Some(serde_json::Value::String(s)) => s.push_str(text),
            _ => {
                doc.outputs.insert(
                    kind.to_string(),
                    serde_json::Value::String(text.to_string()),
                );
            }
        }
    }

    /// A JSON value a command produces (the JSON report): pretty-printed on stdout, or in
    /// JSON mode the document's `outputs.KIND` as a value, not as a string.
    fn value(&self, kind: &str, value: serde_json::Value) {
        if self.json() {
            self.doc
                .borrow_mut()
                .outputs
                .insert(kind.to_string(), value);
        } else {
            let mut text = serde_json::to_string_pretty(&value)
                .expect("a serde_json::Value always serialises");
            text.push('\n');
            say_out(&text);
        }
    }

    /// A file written: a status line, and in JSON mode the document's `files`.
    fn wrote(&self, path: &Path) {
        self.status(&format!("wrote {}", path.display()));
        if self.json() {
            self.doc.borrow_mut().files.push(path.display().to_string());
        }
    }

    /// Ends the run with exit code `code`; in JSON mode prints its one document.
    fn finish(&self, code: i32) -> i32 {
        if self.json() {
            let doc = crate::view::Run {
                exit_code: code,
                ..std::mem::take(&mut *self.doc.borrow_mut())
            };
            let mut text = serde_json::to_string_pretty(&crate::view::to_value(&doc))
                .expect("a serde_json::Value always serialises");
            text.push('\n');
            say_out(&text);
        }
        code
    }

    /// A progress or status line (human mode only; JSON mode keeps stdout machine-readable).
    fn status(&self, line: &str) {
        if self.format == MessageFormat::Human {
            say_err(&format!("{line}\n"));
        }
    }
}

/// Runs the compile pipeline `work`; if it takes longer than half a second and stderr is a
/// terminal, shows `  deriving, designing, certifying ... 2.5 s` there, redrawn every tenth
/// of a second until the work returns, then erased, so a long search is never silent.
fn with_ticker<T>(work: impl FnOnce() -> T) -> T {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::time::{Duration, Instant};
    if !std::io::stderr().is_terminal() {
        return work();
    }
    let done = AtomicBool::new(false);
    std::thread::scope(|scope| {
        let ticker = scope.spawn(|| {
            let start = Instant::now();
            let mut drawn = String::new();
            while !done.load(Ordering::Relaxed) {
                std::thread::sleep(Duration::from_millis(20));
                let t = start.elapsed();
                if t < Duration::from_millis(500) || done.load(Ordering::Relaxed) {
                    continue;
                }
                let line = format!(
                    "  deriving, designing, certifying ... {:.1} s",
                    t.as_secs_f64()
                );
                if line != drawn {
                    say_err(&format!("\r{line}"));
                    drawn = line;
                }
            }
            if !drawn.is_empty() {
                say_err(&format!("\r{}\r", " ".repeat(drawn.len())));
            }
        });
        let out = work();
        done.store(true, Ordering::Relaxed);
        // The ticker only writes to the terminal; if it panicked there is nothing to undo.
        let _ = ticker.join();
        out
    })
}

/// The first failed write to stdout, if any: [`run`] turns it into an I/O error (exit 2).
static STDOUT_ERROR: std::sync::Mutex<Option<std::io::Error>> = std::sync::Mutex::new(None);

/// Writes to stdout. A failure (a full disk, a closed pipe) must not panic: it is kept and
/// reported once by [`finish_stdout`], and later writes are skipped.
fn say_out(s: &str) {
    let mut failed = STDOUT_ERROR.lock().unwrap_or_else(|p| p.into_inner());
    if failed.is_none()
        && let Err(e) = std::io::stdout().write_all(s.as_bytes())
    {
        *failed = Some(e);
    }
}

/// An argument error found by the argument parser. With `--message-format json` among the
/// arguments stdout still gets its one document (exit code 2, the message in `errors`) and
/// stderr clap's message; otherwise clap prints and exits as usual. `--help` and
/// `--version` print their text either way.
pub fn argument_error(e: clap::Error, args: &[std::ffi::OsString]) -> i32 {
    use clap::error::ErrorKind;
    let json = args
        .windows(2)
        .any(|w| w[0] == "--message-format" && w[1] == "json")
        || args.iter().any(|a| a == "--message-format=json");
    let display = matches!(
        e.kind(),
        ErrorKind::DisplayHelp
            | ErrorKind::DisplayVersion
            | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
    );
    if !json || display {
        e.exit();
    }
    let _ = e.print();
    let out = Output::new(ColorChoice::Never, MessageFormat::Json);
    // clap's message up to its usage lines, on one line, without the `error: ` prefix.
    let rendered = e.render().to_string();
    let message: Vec<&str> = rendered
        .lines()
        .take_while(|l| !l.trim().is_empty())
        .map(str::trim)
        .collect();
    let message = message.join(" ");
    out.doc.borrow_mut().errors.push(
        message
            .strip_prefix("error: ")
            .unwrap_or(&message)
            .to_string(),
    );
    finish_stdout(out.finish(EXIT_USAGE))
}

/// Flushes stdout and gives the exit code: `code`, or [`EXIT_USAGE`] after a message on
/// stderr when any write to stdout failed (`robc compile --emit json > /dev/full`).
fn finish_stdout(code: i32) -> i32 {
    let mut failed = STDOUT_ERROR.lock().unwrap_or_else(|p| p.into_inner());
    if failed.is_none()
        && let Err(e) = std::io::stdout().flush()
    {
        *failed = Some(e);
    }
    match failed.take() {
        None => code,
        Some(e) => {
            say_err(&format!("error: cannot write to stdout: {e}\n"));
            EXIT_USAGE
        }
    }
}

// Stderr is where failures are reported; a failure to write there has nowhere to go.
fn say_err(s: &str) {
    let _ = std::io::stderr().write_all(s.as_bytes());
}

/// A spec file read from disk: its text (lossy if it was not UTF-8) and the check result.
struct Loaded {
    name: String,
    source: String,
    result: Result<crate::ir::Spec, Diagnostics>,
}

/// The name diagnostics give a spec read from stdin (`robc check -`).
const STDIN_NAME: &str = "<stdin>";

/// Reads and checks a file (`-`: stdin). I/O problems are reported here and give
/// `Err(EXIT_USAGE)`.
fn load(out: &Output, file: &Path) -> Result<Loaded, i32> {
    let from_stdin = file == Path::new("-");
    let name = if from_stdin {
        STDIN_NAME.to_string()
    } else {
        file.display().to_string()
    };
    let mut bytes = Vec::new();
    // Read one byte past the limit so that an over-large file is detected without reading
    // all of it.
    let limit = crate::syntax::input_limits::MAX_FILE_BYTES as u64 + 1;
    let read = if from_stdin {
        std::io::stdin().lock().take(limit).read_to_end(&mut bytes)
    } else {
        std::fs::File::open(file).and_then(|f| f.take(limit).read_to_end(&mut bytes))
    };
    if let Err(e) = read {
        out.error(&format!("cannot read `{name}`: {e}"));
        return Err(EXIT_USAGE);
    }
    let (source, result) = crate::check_bytes(&bytes);
    Ok(Loaded {
        name,
        source,
        result,
    })
}

fn run_check(out: &Output, file: &Path) -> i32 {
    let loaded = match load(out, file) {
        Ok(l) => l,
        Err(code) => return code,
    };
    match &loaded.result {
        Ok(spec) => {
            out.status(&format!("ok: {}", summary(&loaded.name, spec)));
            EXIT_OK
        }
        Err(diags) => {
            out.diagnostics(&loaded.name, &loaded.source, diags);
            EXIT_SPEC_ERRORS
        }
    }
}

fn summary(name: &str, spec: &crate::ir::Spec) -> String {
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
    if out_dir.is_none() && emit.contains(&Emit::Plots) {
        // Plots are files: robc writes them only where it is told to.
        out.error(
            "--emit plots writes files (CSV and SVG per scenario): give an output directory \
             with -o DIR",
        );
        return EXIT_USAGE;
    }
    let loaded = match load(out, file) {
        Ok(l) => l,
        Err(code) => return code,
    };
    let spec = match checked(out, &loaded) {
        Ok(spec) => spec,
        Err(code) => return code,
    };
    out.status(&format!("checked {}", summary(&loaded.name, spec)));
    if let Some(dir) = out_dir {
        // -o names the directory the outputs go to, not a file.
        if dir.exists() && !dir.is_dir() {
            out.error(&format!(
                "-o `{}` is a file, not a directory: give the directory the outputs go to",
                dir.display()
            ));
            return EXIT_USAGE;
        }
        if let Err(e) = std::fs::create_dir_all(dir) {
            out.error(&format!("cannot create `{}`: {e}", dir.display()));
            return EXIT_USAGE;
        }
    }
    if crate::sim::limits::has_limits(spec)
        && matches!(spec.design.epsilon, crate::ir::EpsChoice::Optimise)
    {
        // The limit-aware eps search simulates candidate designs: say why this takes a while.
        out.status(
            "designing within the scenarios' actuator limits (simulates candidate designs; \
             this can take a few seconds)",
        );
    }
    // Code generation is the pipeline's last stage: run it only when Rust is asked for.
    let wants_code = emit
        .iter()
        .any(|k| matches!(k, Emit::Rust | Emit::Simulator));
    let options = crate::pipeline::Options {
        file_name: loaded.name.clone(),
        ..crate::pipeline::Options::until(if wants_code {
            crate::pipeline::Stage::Generate
        } else {
            crate::pipeline::Stage::Limits
        })
    };
    let mut outcome = with_ticker(|| crate::pipeline::run_spec(spec.clone(), &options));
    let generated = outcome.generated.take();
    let compilation = match outcome.compilation() {
        Ok(c) => c,
        Err(diags) => {
            out.diagnostics(&loaded.name, &loaded.source, &diags);
            return EXIT_SPEC_ERRORS;
        }
    };
    if out.format == MessageFormat::Human && !compilation.derivation.warnings.is_empty() {
        out.diagnostics(
            &loaded.name,
            &loaded.source,
            &compilation.derivation.warnings,
        );
    }
    for sl in compilation.limits.iter().filter(|sl| !sl.within()) {
        out.status(&format!(
            "warning: scenario `{}`: the designed controller exceeds an actuator limit in \
             simulation (see the report's limits section)",
            sl.scenario
        ));
    }
    let mut kinds = emit.to_vec();
    kinds.sort();
    kinds.dedup();
    // `rust` and `simulator` write the same module (controller, plant and simulator).
    if kinds.contains(&Emit::Rust) {
        kinds.retain(|k| *k != Emit::Simulator);
    }
    let mut missing = Vec::new();
    let mut stdout = Vec::new();
    let mut files = Vec::new();
    for kind in kinds {
        match emit_one(
            kind,
            &compilation,
            generated.as_ref(),
            &loaded,
            out_dir,
            out,
        ) {
            Ok(Emitted::Stdout(text)) => stdout.push((kind, text)),
            Ok(Emitted::Files(planned)) => files.extend(planned),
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
    match write_planned(out, &[file], files) {
        Ok(written) => {
            for f in written {
                out.wrote(&f);
            }
        }
        Err(code) => return code,
    }
    for (kind, text) in stdout {
        match text {
            Stdout::Text(t) => out.text(kind.name(), &t),
            Stdout::Json(v) => out.value(kind.name(), v),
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
    compilation: &crate::Compilation,
    generated: Option<&crate::codegen::Generated>,
    loaded: &Loaded,
    out_dir: Option<&Path>,
    out: &Output,
) -> Result<Emitted, i32> {
    // Outputs are named after the spec's file, or after its model when it came from stdin.
    let stem = Some(loaded.name.as_str())
        .filter(|&n| n != STDIN_NAME)
        .and_then(|n| Path::new(n).file_stem())
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| compilation.spec.model.name.clone());
    Ok(match kind {
        Emit::Report => text_output(crate::report::text(compilation), out_dir, &stem, "txt")?,
        Emit::Json => {
            let value = crate::report::json(compilation);
            match out_dir {
                None => Emitted::Stdout(Stdout::Json(value)),
                Some(_) => {
                    let mut text = serde_json::to_string_pretty(&value)
                        .expect("a serde_json::Value always serialises");
                    text.push('\n');
                    text_output(text, out_dir, &stem, "json")?
                }
            }
        }
        // One module holds controller, plant and simulator: both kinds write the files
        // `robc::Config::new().compile(..)` writes.
        Emit::Rust | Emit::Simulator => emit_rust(generated, out_dir)?,
        Emit::Plots => plots(out, compilation, loaded, out_dir, &stem)?,
    })
}

/// `--emit rust`: the generated module (the same files as `robc::Config` with its defaults,
/// produced by the pipeline's last stage), written into the output directory, or printed to
/// stdout without one.
fn emit_rust(
    generated: Option<&crate::codegen::Generated>,
    out_dir: Option<&Path>,
) -> Result<Emitted, i32> {
    let Some(generated) = generated else {
        return Ok(Emitted::NotImplemented(
            "the pipeline did not run code generation",
        ));
    };
    let Some(dir) = out_dir else {
        return Ok(Emitted::Stdout(Stdout::Text(
            generated
                .files
                .iter()
                .map(|f| f.contents.as_str())
                .collect(),
        )));
    };
    Ok(Emitted::Files(
        generated
            .files
            .iter()
            .map(|f| Planned {
                path: dir.join(&f.path),
                contents: Contents::Text(f.contents.clone()),
                if_changed: true,
            })
            .collect(),
    ))
}

/// `--emit plots`: every scenario simulated with the designed gains; its CSV and both SVGs
/// (`STEM-SCENARIO.csv`, `STEM-SCENARIO.svg`, `STEM-SCENARIO-inputs.svg`) written to the
/// output directory ([`run_compile`] refuses `--emit plots` without one).
fn plots(
    out: &Output,
    compilation: &crate::Compilation,
    loaded: &Loaded,
    out_dir: Option<&Path>,
    stem: &str,
) -> Result<Emitted, i32> {
    let spec = &compilation.spec;
    if spec.scenarios.is_empty() {
        out.error(&format!(
            "--emit plots: `{}` has no scenario to simulate",
            loaded.name
        ));
        return Err(EXIT_USAGE);
    }
    let Some(dir) = out_dir else {
        return Err(EXIT_USAGE);
    };
    let mut files = Vec::new();
    for scenario in &spec.scenarios {
        let base = format!("{stem}-{}", scenario.name);
        let csv_path = dir.join(format!("{base}.csv"));
        // Streamed into its temporary while simulating; renamed with the other outputs.
        let mut staged = match crate::output::AtomicFile::create(&csv_path) {
            Ok(f) => f,
            Err(e) => {
                out.error(&format!("cannot write `{}`: {e}", csv_path.display()));
                return Err(EXIT_USAGE);
            }
        };
        let streamed = stream_simulation(
            spec,
            &compilation.design.gains,
            scenario,
            &crate::sim::SimOptions::default(),
            Some(&mut staged),
            true,
            &mut |_| {},
        );
        let rendered = match streamed {
            Ok((Some(keeper), _)) => keeper
                .response_svg()
                .and_then(|r| Ok((r, keeper.inputs_svg()?)))
                .map_err(|d| vec![d]),
            Ok((None, _)) => Ok((String::new(), String::new())),
            Err(crate::sim::SimError::Diagnostics(diags)) => Err(diags),
            Err(crate::sim::SimError::Io(e)) => {
                out.error(&format!("cannot write `{}`: {e}", csv_path.display()));
                return Err(EXIT_USAGE);
            }
        };
        let (response, inputs) = match rendered {
            Ok(r) => r,
            Err(diags) => {
                out.diagnostics(&loaded.name, &loaded.source, &diags);
                return Err(EXIT_SPEC_ERRORS);
            }
        };
        // Closed now, renamed later: a spec with many scenarios holds no descriptor each.
        if let Err(e) = staged.close() {
            out.error(&format!("cannot write `{}`: {e}", csv_path.display()));
            return Err(EXIT_USAGE);
        }
        files.push(Planned::staged(csv_path, staged));
        files.push(Planned::new(dir.join(format!("{base}.svg")), response));
        files.push(Planned::new(dir.join(format!("{base}-inputs.svg")), inputs));
    }
    Ok(Emitted::Files(files))
}

/// Text goes to stdout, or to `DIR/STEM.EXT` when an output directory was given.
fn text_output(
    text: String,
    out_dir: Option<&Path>,
    stem: &str,
    ext: &str,
) -> Result<Emitted, i32> {
    match out_dir {
        None => Ok(Emitted::Stdout(Stdout::Text(text))),
        Some(dir) => Ok(Emitted::Files(vec![Planned::new(
            dir.join(format!("{stem}.{ext}")),
            text,
        )])),
    }
}

fn run_explain(out: &Output, code: &str) -> i32 {
    match codes::lookup(code) {
        Some(info) => {
            out.text(
                "explanation",
                &format!(
                    "{}: {}\n\n{}\n",
                    info.code,
                    info.title,
                    wrap(info.explanation, 80)
                ),
            );
            EXIT_OK
        }
        None => {
            let suggestion =
                crate::sema::did_you_mean(code, codes::REGISTRY.iter().map(|c| c.code))
                    .map(|c| format!(" (did you mean {c}?)"))
                    .unwrap_or_default();
            out.error(&format!("unknown diagnostic code `{code}`{suggestion}"));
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
