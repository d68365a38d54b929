//! The command line: clap definitions and one module per subcommand.
//!
//! Each subcommand module holds its clap `Args`, checks them, turns them into
//! a plain config of the library, runs the library and prints. Nothing below
//! `cli/` is used by the core.
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};

pub mod calibrate;
pub mod cep;
pub mod common_args;
pub mod completions;
pub mod eval;
pub mod fuse;
pub mod inspect;
pub mod log_args;
pub mod man;
pub mod plot;
pub mod progress;
pub mod report;
pub mod signals;
pub mod simulate;
pub mod summarize;
pub mod tune;

/// Offline vehicle state estimation from IMU, wheel speeds, steering and GPS.
#[derive(Debug, Parser)]
#[command(name = "rcv-est", version, about, long_about = None, propagate_version = true)]
pub struct Cli {
    #[command(flatten)]
    pub global: GlobalArgs,
    #[command(subcommand)]
    pub command: Command,
}

/// Options every subcommand takes.
#[derive(Debug, Clone, Args)]
pub struct GlobalArgs {
    /// Print nothing but errors; no progress bars.
    #[arg(short, long, global = true)]
    pub quiet: bool,
    /// More detail on stderr (repeat for more).
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the estimator on one or more logs.
    Fuse(fuse::FuseArgs),
    /// Accuracy of trajectories against a reference (CEP, RMS, ...).
    Cep(cep::CepArgs),
    /// PNG figures of an estimate against a reference.
    Plot(plot::PlotArgs),
    /// Self-contained HTML/Markdown/JSON report of a run.
    Report(report::ReportArgs),
    /// Write a simulated log with its reference.
    Simulate(simulate::SimulateArgs),
    /// What is in a log: streams, rates, time span, gaps, bad rows.
    Inspect(inspect::InspectArgs),
    /// Accuracy evaluation: simulate → fuse → cep over manoeuvres and seeds.
    Eval(eval::EvalArgs),
    /// Fit the noise parameters of the config from a log.
    Tune(tune::TuneArgs),
    /// Fit the vehicle file (tyres, inertia, steering, IMU mounting) to logs.
    Calibrate(calibrate::CalibrateArgs),
    /// Merge the summary.json files of fuse output folders into one table.
    Summarize(summarize::SummarizeArgs),
    /// Print a shell completion script.
    Completions(completions::CompletionsArgs),
    /// Write the man pages (for packaging; committed under man/).
    #[command(hide = true)]
    Man(man::ManArgs),
}

/// How a command ended, mapped to the exit codes of SPEC section 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Exit 0.
    Success,
    /// Exit 1: at least one input of a batch failed (each was reported).
    SomeFailed,
    /// Exit 3: a threshold (`--max-cep`, ...) was exceeded.
    ThresholdFailed,
}

impl Outcome {
    pub fn exit_code(self) -> ExitCode {
        match self {
            Outcome::Success => ExitCode::SUCCESS,
            Outcome::SomeFailed => ExitCode::from(1),
            Outcome::ThresholdFailed => ExitCode::from(3),
        }
    }
}

/// Runs one parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<Outcome> {
    let g = &cli.global;
    match cli.command {
        Command::Fuse(a) => fuse::run(a, g),
        Command::Cep(a) => cep::run(a, g),
        Command::Plot(a) => plot::run(a, g),
        Command::Report(a) => report::run(a, g),
        Command::Simulate(a) => simulate::run(a, g),
        Command::Inspect(a) => inspect::run(a, g),
        Command::Eval(a) => eval::run(a, g),
        Command::Tune(a) => tune::run(a, g),
        Command::Calibrate(a) => calibrate::run(a, g),
        Command::Summarize(a) => summarize::run(a, g),
        Command::Completions(a) => completions::run(a, g),
        Command::Man(a) => man::run(a, g),
    }
}

/// Writes a subcommand's result `text` to stdout. A reader that closed the
/// pipe (`rcv-est cep … --json | head`) is not an error: the rest is not
/// wanted, as for any Unix filter; another write error is.
pub fn print_stdout(text: &str) -> anyhow::Result<()> {
    use anyhow::Context;
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e).context("writing to stdout"),
        _ => Ok(()),
    }
}

/// Prints an error's causes on stderr, one `caused by:` line each, leaving
/// out a cause whose text the line before already ends with (an I/O
/// error's message carries its source's: "afile: File exists" would
/// otherwise be followed by "File exists").
pub fn print_causes(err: &anyhow::Error) {
    let mut prev = err.to_string();
    for cause in err.chain().skip(1) {
        let text = cause.to_string();
        if !prev.ends_with(&text) {
            eprintln!("  caused by: {text}");
        }
        prev = text;
    }
}

#[cfg(test)]
mod tests {
    use clap::CommandFactory;

    use super::Cli;

    #[test]
    fn clap_definition_is_consistent() {
        Cli::command().debug_assert();
    }

    /// Every subcommand of SPEC section 1 exists and prints its help.
    #[test]
    fn every_subcommand_has_help() {
        let cmd = Cli::command();
        let subs: Vec<String> = cmd
            .get_subcommands()
            .map(|s| s.get_name().to_string())
            .collect();
        for sub in ["fuse", "cep", "plot", "report", "simulate", "inspect"] {
            assert!(
                subs.iter().any(|s| s == sub),
                "SPEC command `{sub}` missing"
            );
        }
        for sub in &subs {
            let err = Cli::command()
                .try_get_matches_from(["rcv-est", sub.as_str(), "--help"])
                .expect_err("--help ends parsing");
            assert_eq!(
                err.kind(),
                clap::error::ErrorKind::DisplayHelp,
                "`{sub} --help`"
            );
            assert!(err.to_string().contains("Usage: rcv-est"), "`{sub} --help`");
        }
    }
}
