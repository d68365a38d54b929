//! The `rcv-est` binary: parse, run, map to an exit code.
#![forbid(unsafe_code)]
use std::process::ExitCode;

use clap::Parser;
mod cli;

use cli::Cli;

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Err(err) = cli::signals::install() {
        eprintln!("rcv-est: warning: {err:#}");
    }
    match cli::run(cli) {
        Ok(outcome) => outcome.exit_code(),
        Err(err) => {
            eprintln!("rcv-est: error: {err}");
            cli::print_causes(&err);
            ExitCode::from(1)
        }
    }
}
