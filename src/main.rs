//! The `robc` command-line tool: argv -> exit code (see `src/cli.rs`; `robc lsp` is
//! `src/lsp.rs`; both live in the library so that what only they use stays crate-private).

use robc::{cli, lsp};

use clap::Parser;

fn main() {
    // `robc lsp --stage-worker`, the process the server runs its heavy stages in, is read
    // before clap: it is internal, and clap_complete offers even hidden flags.
    let args: Vec<_> = std::env::args_os().skip(1).collect();
    if args == lsp::STAGE_WORKER_ARGS {
        std::process::exit(lsp::stage_worker());
    }
    let cli = match cli::Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => std::process::exit(cli::argument_error(e, &args)),
    };
    std::process::exit(cli::run(cli));
}
