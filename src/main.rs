//! The `robc` command-line tool.

fn main() {
    eprintln!("robc {}: the command line is being built", robc::VERSION);
    std::process::exit(2);
}
