//! Runs the paper scenario (method.md section 9) with the generated code and prints the CSV
//! that `robc simulate examples/f16-controller/f16.rt --scenario paper` prints.

use std::io::Write;
use std::process::ExitCode;

fn main() -> ExitCode {
    match f16_controller::f16::sim::csv("paper") {
        Some(Ok(csv)) => {
            // A closed pipe (e.g. `| head`) is not an error worth a panic.
            let _ = std::io::stdout().lock().write_all(csv.as_bytes());
            ExitCode::SUCCESS
        }
        Some(Err(f)) => {
            eprintln!("error: run `{}` failed: {:?}", f.label, f.failure);
            ExitCode::FAILURE
        }
        None => {
            eprintln!("error: the spec has no scenario `paper`");
            ExitCode::FAILURE
        }
    }
}
