//! `rcv-est report RUN_DIR` or `rcv-est report LOG`: HTML/Markdown/JSON
//! report of a `fuse` output folder; given a log, `fuse` runs first.
//!
//! Checks the arguments, turns them into a [`ReportConfig`] and runs
//! [`rcv_est::report::write_report`].
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use crate::cli::common_args::{FigureArgs, VehicleArgs};
use crate::cli::{GlobalArgs, Outcome};
use rcv_est::report::{write_report, ReportConfig};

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
    #[command(flatten)]
    pub figure: FigureArgs,
    /// With a LOG: where `fuse` writes its outputs and the report.
    #[arg(short, long, value_name = "DIR", default_value = "rcv-est-out")]
    pub output: PathBuf,
    /// With a LOG: the vehicle and the estimation method.
    #[command(flatten)]
    pub run: VehicleArgs,
    /// With a LOG: the estimator configuration (TOML).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// With a LOG: the GPS latency, s (default: estimated).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub gps_latency: Option<f64>,
    /// With a LOG: forward filters only.
    #[arg(long)]
    pub no_smooth: bool,
    #[command(flatten)]
    pub read: crate::cli::log_args::LogReadArgs,
}

impl ReportArgs {
    /// The library's config.
    pub fn to_config(&self) -> ReportConfig {
        ReportConfig {
            truth: self.truth.clone(),
            log: self.log.clone(),
            force: self.force,
            width: self.figure.size.0,
            height: self.figure.size.1,
            dpi: self.figure.dpi,
            error_range: self.figure.error_range,
            svg: self.figure.svg,
        }
    }
}

/// True when `p` is a log (a directory of CSV streams or an .mcap file)
/// rather than a `fuse` output folder.
fn is_log(p: &std::path::Path) -> bool {
    if p.join(rcv_est::pipeline::files::SUMMARY_JSON).exists() {
        return false;
    }
    p.join("imu.csv").exists()
        || p.extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
}

pub fn run(args: ReportArgs, g: &GlobalArgs) -> anyhow::Result<Outcome> {
    let mut cfg = args.to_config();
    let run_dir = if is_log(&args.input) {
        // `report LOG`: fuse first, with the fuse options given here.
        let fuse = crate::cli::fuse::FuseArgs {
            logs: vec![args.input.clone()],
            output: args.output.clone(),
            run: args.run.clone(),
            config: args.config.clone(),
            print_config: false,
            gps_latency: args.gps_latency,
            truth: args.truth.clone(),
            output_point: crate::cli::fuse::OutputPointArg::Cog,
            truth_time_offset: 0.0,
            start: None,
            end: None,
            smooth: false,
            no_smooth: args.no_smooth,
            format: vec![crate::cli::fuse::Format::Csv],
            jobs: 1,
            force: args.force,
            json: false,
            report: false,
            strict: false,
            read: args.read.clone(),
        };
        let s = crate::cli::fuse::settings(&fuse)?;
        let spin =
            crate::cli::progress::spinner(&format!("fusing {}", args.input.display()), g.quiet);
        let summary = rcv_est::pipeline::fuse_log(&args.input, &args.output, &s)
            .with_context(|| format!("fusing {}", args.input.display()))?;
        spin.finish_and_clear();
        if !g.quiet {
            crate::cli::fuse::print_warnings(&summary.warnings, None);
        }
        cfg.log = Some(args.input.clone());
        args.output.clone()
    } else {
        args.input.clone()
    };
    let spin = crate::cli::progress::spinner("writing the report", g.quiet);
    let out = write_report(&run_dir, &cfg)
        .with_context(|| format!("writing the report of {}", args.input.display()))?;
    spin.finish_and_clear();
    if !g.quiet {
        for n in &out.notes {
            eprintln!("note: {n}");
        }
        super::print_stdout(&format!("{}\n", out.html.display()))?;
        super::print_stdout(&format!("{}\n", out.markdown.display()))?;
        super::print_stdout(&format!("{}\n", out.json.display()))?;
    }
    Ok(Outcome::Success)
}
