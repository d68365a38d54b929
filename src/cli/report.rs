//! `rcv-est report`: HTML/Markdown/JSON report of a `fuse` output folder.
//!
//! Checks the arguments, turns them into a [`ReportConfig`] and runs
//! [`crate::report::write_report`].
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use crate::cli::plot::{parse_range, parse_size};
use crate::cli::{GlobalArgs, Outcome};
use crate::report::{write_report, ReportConfig};

/// Options of `rcv-est report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// A fuse output folder (estimates.csv, summary.json, innovations.csv).
    pub input: PathBuf,
    /// Reference trajectory for the accuracy table and the error figures
    /// (default: truth.csv in the folder, else the log's own reference).
    #[arg(long, value_name = "T")]
    pub truth: Option<PathBuf>,
    /// The log, for the raw GPS fixes (default: summary.json's `log`).
    #[arg(long, value_name = "LOG")]
    pub log: Option<PathBuf>,
    /// Overwrite an existing report and redraw the figures.
    #[arg(long)]
    pub force: bool,
    /// Figure resolution in dots per inch.
    #[arg(long, default_value_t = 96, value_name = "N")]
    pub dpi: u32,
    /// Figure size in pixels, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x800", value_name = "WxH", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Fixed colour range of the horizontal error on the trajectory, metres.
    #[arg(long, value_name = "MIN:MAX", value_parser = parse_range)]
    pub error_range: Option<(f64, f64)>,
}

impl ReportArgs {
    /// The library's config.
    pub fn to_config(&self) -> ReportConfig {
        ReportConfig {
            truth: self.truth.clone(),
            log: self.log.clone(),
            force: self.force,
            width: self.size.0,
            height: self.size.1,
            dpi: self.dpi,
            error_range: self.error_range,
        }
    }
}

pub fn run(args: ReportArgs, g: &GlobalArgs) -> anyhow::Result<Outcome> {
    let cfg = args.to_config();
    let out = write_report(&args.input, &cfg)
        .with_context(|| format!("writing the report of {}", args.input.display()))?;
    if !g.quiet {
        for n in &out.notes {
            eprintln!("note: {n}");
        }
        println!("{}", out.html.display());
        println!("{}", out.markdown.display());
        println!("{}", out.json.display());
    }
    Ok(Outcome::Success)
}
