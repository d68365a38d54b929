//! `rcv-est fuse LOG... -o DIR`: run the estimator on one or more logs.
//!
//! Checks the options, builds a [`FuseSettings`], and runs
//! [`rcv_est::pipeline::fuse_log`] on each log (in parallel with `--jobs`). One log
//! writes into DIR; several write into DIR/<log name>/. A log that fails is
//! reported and the others go on; the exit code is then 1. With
//! `--no-smooth` on a CSV directory or an MCAP file (and `--format csv`),
//! the log is streamed ([`rcv_est::pipeline::fuse_stream`]; [`rcv_est::pipeline::can_stream`]
//! says when).
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::{Args, ValueEnum};
use rayon::prelude::*;

use crate::cli::log_args::LogReadArgs;
use crate::cli::{GlobalArgs, Outcome};
use rcv_est::config::{Config, Method};
use rcv_est::pipeline::{FuseSettings, Summary};

/// Output formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// estimates.csv (always written).
    Csv,
    /// estimates.mcap for Foxglove.
    Mcap,
    /// estimates.tum for evo (and reference.tum with --truth).
    Tum,
    /// estimates.geojson for a map: the estimate as a LineString, the fixes as points.
    Geojson,
    /// estimates.kml for Google Earth: the estimate as a LineString, the fixes as points.
    Kml,
}

/// Estimation method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// rcv-est's pipeline (vx as a state, sensor errors estimated).
    RcvEst,
    /// The thesis as written (eq. 3.4–3.5 vx, course as heading).
    Thesis,
}

/// Options of `rcv-est fuse`.
#[derive(Debug, Args)]
pub struct FuseArgs {
    /// Logs: directories of CSV files or .mcap files.
    #[arg(required_unless_present = "print_config")]
    pub logs: Vec<PathBuf>,
    /// Output directory (one log: the files go here; several: one sub-folder per log).
    #[arg(short, long, value_name = "DIR", default_value = "rcv-est-out")]
    pub output: PathBuf,
    #[command(flatten)]
    pub run: crate::cli::common_args::VehicleArgs,
    /// Estimator configuration (TOML); see `--print-config`.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Print the effective configuration as TOML and exit.
    #[arg(long)]
    pub print_config: bool,
    /// GPS latency, s: a fix stamped t is the position at t − S. Default: estimated from the log.
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub gps_latency: Option<f64>,
    /// Reference trajectory (truth CSV, NMEA, VBO): adds the accuracy to summary.json.
    /// `auto`: each LOG's own reference (its directory's truth.csv, or its /truth topic);
    /// a file named auto is `./auto`.
    #[arg(long, value_name = "FILE|auto")]
    pub truth: Option<PathBuf>,
    /// The body point estimates.csv describes: the CoG, the GPS antenna or the reference ([mounting] of the vehicle file).
    #[arg(long, value_enum, default_value_t = OutputPointArg::Cog)]
    pub output_point: OutputPointArg,
    /// Seconds added to the reference's time stamps (a reference on another clock,
    /// e.g. an NMEA or VBOX file in time of day).
    #[arg(long, value_name = "S", default_value_t = 0.0, allow_negative_numbers = true,
          value_parser = finite)]
    pub truth_time_offset: f64,
    /// Fuse only from this time on, s, on the log's own clock (its `t`; see `inspect`).
    #[arg(long, value_name = "S", allow_negative_numbers = true, value_parser = finite)]
    pub start: Option<f64>,
    /// Fuse only up to this time, s, on the log's own clock.
    #[arg(long, value_name = "S", allow_negative_numbers = true, value_parser = finite)]
    pub end: Option<f64>,
    /// Run the RTS smoothers (the default).
    #[arg(long, overrides_with = "no_smooth")]
    pub smooth: bool,
    /// Forward filters only.
    #[arg(long, overrides_with = "smooth")]
    pub no_smooth: bool,
    /// Output formats, comma-separated.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "csv")]
    pub format: Vec<Format>,
    /// Logs processed in parallel.
    #[arg(short, long, value_name = "N", default_value_t = 1)]
    pub jobs: usize,
    /// Overwrite existing outputs.
    #[arg(long)]
    pub force: bool,
    /// Print the summaries as JSON on stdout (one object, or an array for several logs).
    #[arg(long)]
    pub json: bool,
    /// Also write the report (report.html, report.md, report.json) into each output folder.
    #[arg(long)]
    pub report: bool,
    /// Exit 3 when any log's summary has a warning (input or estimate self-checks,
    /// gaps, ...): a gate for CI. A batch still fuses every log.
    #[arg(long)]
    pub strict: bool,
    #[command(flatten)]
    pub read: LogReadArgs,
}

/// A finite number of seconds (`--truth-time-offset`).
pub(crate) fn finite(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(format!("expected a finite number of seconds, got {s:?}")),
    }
}

/// Whether a `--truth` value asks for each log's own reference.
pub(crate) fn is_truth_auto(truth: Option<&Path>) -> bool {
    truth.is_some_and(|p| p.as_os_str() == "auto")
}

/// The estimator configuration of `fuse` and `tune`: the `--config` file (or
/// the defaults) with `--method`, `--gps-latency` and `--[no-]smooth` on top,
/// validated.
pub(crate) fn estimator_config(
    file: Option<&std::path::Path>,
    method: Option<MethodArg>,
    gps_latency: Option<f64>,
    smooth: bool,
    no_smooth: bool,
) -> anyhow::Result<Config> {
    let mut config = match file {
        Some(p) => Config::from_file(p).context("reading --config")?,
        None => Config::default(),
    };
    if let Some(m) = method {
        config.method = match m {
            MethodArg::RcvEst => Method::RcvEst,
            MethodArg::Thesis => Method::Thesis,
        };
    }
    if let Some(l) = gps_latency {
        config.gps.latency_s = Some(l);
    }
    if no_smooth {
        config.smooth = false;
    } else if smooth {
        config.smooth = true;
    }
    if let Some(p) = spill_policy_from_env()? {
        config.spill = p;
    }
    config
        .validate()
        .map_err(|m| anyhow::anyhow!("invalid configuration: {m}"))?;
    Ok(config)
}

/// The environment variable that sets when the smoothers spill their steps
/// to a temporary file (SPEC section 1): a number of steps, or `never`.
pub(crate) const SPILL_ENV: &str = "RCV_EST_SPILL_ABOVE_STEPS";

/// [`SPILL_ENV`] as a policy (None: unset, the default policy).
fn spill_policy_from_env() -> anyhow::Result<Option<rcv_est::spill::SpillPolicy>> {
    let Some(v) = std::env::var_os(SPILL_ENV) else {
        return Ok(None);
    };
    let v = v.to_string_lossy();
    let above_steps = match v.trim() {
        "never" => None,
        n => Some(n.parse::<usize>().map_err(|_| {
            anyhow::anyhow!("{SPILL_ENV}={v}: expected a number of steps or `never`")
        })?),
    };
    Ok(Some(rcv_est::spill::SpillPolicy { above_steps }))
}

/// Checks the options and builds the library's settings.
pub fn settings(args: &FuseArgs) -> anyhow::Result<FuseSettings> {
    let (vehicle, config) = args.run.load(
        args.config.as_deref(),
        args.gps_latency,
        args.smooth,
        args.no_smooth,
    )?;
    let formats = rcv_est::pipeline::Formats {
        csv: true,
        mcap: args.format.contains(&Format::Mcap),
        tum: args.format.contains(&Format::Tum),
        geojson: args.format.contains(&Format::Geojson),
        kml: args.format.contains(&Format::Kml),
    };
    if let (Some(a), Some(b)) = (args.start, args.end) {
        if b <= a {
            anyhow::bail!("--end {b} s is not after --start {a} s");
        }
    }
    if args.jobs == 0 {
        anyhow::bail!("--jobs must be at least 1");
    }
    Ok(FuseSettings {
        config,
        vehicle,
        read: args.read.to_read_options()?,
        truth: args.truth.clone().filter(|p| !is_truth_auto(Some(p))),
        truth_auto: is_truth_auto(args.truth.as_deref()),
        truth_time_offset_s: args.truth_time_offset,
        start_s: args.start,
        end_s: args.end,
        formats,
        force: args.force,
        output_point: args.output_point.into(),
        command: Some(rcv_est::provenance::command_line()),
    })
}

/// `--output-point`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum OutputPointArg {
    /// The centre of gravity.
    Cog,
    /// The GPS antenna (`gps_antenna_position_m`).
    Gps,
    /// The reference's point (`reference_position_m`).
    Reference,
}

impl From<OutputPointArg> for rcv_est::mounting::OutputPoint {
    fn from(p: OutputPointArg) -> Self {
        match p {
            OutputPointArg::Cog => Self::Cog,
            OutputPointArg::Gps => Self::Gps,
            OutputPointArg::Reference => Self::Reference,
        }
    }
}

/// A folder name for a log: its file stem or directory name.
fn log_name(p: &Path) -> String {
    let canonical = p.canonicalize().unwrap_or_else(|_| p.to_path_buf());
    canonical
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "log".into())
}

/// Output folders for the logs (unique names; `-2`, `-3`... on a clash).
pub fn output_dirs(logs: &[PathBuf], out: &Path) -> Vec<PathBuf> {
    if logs.len() == 1 {
        return vec![out.to_path_buf()];
    }
    let mut seen = std::collections::HashMap::<String, usize>::new();
    logs.iter()
        .map(|l| {
            let base = log_name(l);
            let n = seen.entry(base.clone()).or_insert(0);
            *n += 1;
            if *n == 1 {
                out.join(base)
            } else {
                out.join(format!("{base}-{n}"))
            }
        })
        .collect()
}

pub fn run(args: FuseArgs, g: &GlobalArgs) -> anyhow::Result<Outcome> {
    let s = settings(&args)?;
    if args.print_config {
        super::print_stdout(&s.config.to_toml())?;
        return Ok(Outcome::Success);
    }
    if let (Some(t), false, true) = (&s.truth, g.quiet, args.logs.len() > 1) {
        eprintln!(
            "warning: every one of the {} logs is scored against the one reference {}; \
             `--truth auto` takes each log's own (truth.csv or /truth)",
            args.logs.len(),
            t.display()
        );
    }
    if args.output.is_file() {
        anyhow::bail!(
            "-o {}: is a file, not a directory: give a directory for the outputs \
             (it is created when absent)",
            args.output.display()
        );
    }
    let dirs = output_dirs(&args.logs, &args.output);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs)
        .build()
        .context("starting the worker threads")?;
    let bar = crate::cli::progress::bar(
        args.logs.len() as u64,
        "fusing",
        g.quiet || args.logs.len() < 2,
    );
    // One log: a spinner once it has run for two seconds.
    let spin = crate::cli::progress::DelayedSpinner::new(
        &format!(
            "fusing {}",
            args.logs
                .first()
                .map(|l| l.display().to_string())
                .unwrap_or_default()
        ),
        g.quiet || args.logs.len() != 1,
    );
    let results: Vec<(PathBuf, PathBuf, anyhow::Result<Summary>)> = pool.install(|| {
        args.logs
            .par_iter()
            .zip(dirs.par_iter())
            .map(|(log, dir)| {
                let r = rcv_est::pipeline::fuse_log(log, dir, &s)
                    .with_context(|| format!("fusing {}", log.display()))
                    .and_then(|summary| {
                        if args.report {
                            let rc = rcv_est::report::ReportConfig {
                                // `auto`: the report takes the log's own.
                                truth: s.truth.clone(),
                                log: Some(log.clone()),
                                force: args.force,
                                ..Default::default()
                            };
                            rcv_est::report::write_report(dir, &rc).with_context(|| {
                                format!("writing the report of {}", dir.display())
                            })?;
                        }
                        Ok(summary)
                    });
                bar.inc(1);
                (log.clone(), dir.clone(), r)
            })
            .collect()
    });
    bar.finish_and_clear();
    spin.finish();
    let mut failed = 0;
    let mut warned = 0;
    let mut json = Vec::new();
    let several = args.logs.len() > 1;
    for (log, dir, r) in results {
        match r {
            Ok(summary) => {
                if !summary.warnings.is_empty() {
                    warned += 1;
                }
                if args.json {
                    json.push(serde_json::to_value(&summary)?);
                } else if !g.quiet {
                    super::print_stdout(&format!("{}\n", one_line(&log, &dir, &summary)))?;
                }
                if !g.quiet {
                    print_warnings(&summary.warnings, several.then_some(log.as_path()));
                }
            }
            Err(e) => {
                failed += 1;
                eprintln!("rcv-est: error: {e}");
                crate::cli::print_causes(&e);
            }
        }
    }
    if args.json {
        let v = if json.len() == 1 && args.logs.len() == 1 {
            json.remove(0)
        } else {
            serde_json::Value::Array(json)
        };
        super::print_stdout(&format!("{}\n", serde_json::to_string_pretty(&v)?))?;
    }
    Ok(if failed > 0 {
        Outcome::SomeFailed
    } else if args.strict && warned > 0 {
        if !g.quiet {
            eprintln!(
                "rcv-est: --strict: {warned} of {} log(s) warned",
                args.logs.len()
            );
        }
        Outcome::ThresholdFailed
    } else {
        Outcome::Success
    })
}

/// Prints a run's warnings on stderr, one `warning: ...` line each (the
/// log named first when a batch has several).
pub(crate) fn print_warnings(warnings: &[String], log: Option<&Path>) {
    for w in warnings {
        match log {
            Some(l) => eprintln!("warning: {}: {w}", l.display()),
            None => eprintln!("warning: {w}"),
        }
    }
}

/// One human-readable line per fused log.
fn one_line(log: &Path, dir: &Path, s: &Summary) -> String {
    let mut line = format!(
        "{}: {} steps, {:.1} s of log in {:.2} s, GPS latency {:.3} s{}, {} rejected → {}",
        log.display(),
        s.samples.get("imu").copied().unwrap_or(0),
        s.duration_s,
        s.runtime_s,
        s.gps_latency_applied_s,
        match s.estimated.gps_latency_sd_s {
            Some(sd) => format!(" (estimated, ± {sd:.3} s)"),
            None if s.estimated.gps_latency_s.is_some() => " (estimated)".to_string(),
            None => String::new(),
        },
        rcv_est::log::fixes_text(s.rejected_fixes),
        dir.display()
    );
    if let Some(c) = &s.cep {
        line += &format!(
            "\n  vs reference: CEP50 {:.3} m, CEP95 {:.3} m, RMS {:.3} m",
            c.cep50_m, c.cep95_m, c.rms_m
        );
        if let Some(r) = &s.cep_raw_gps {
            line += &format!(" (raw GPS: CEP50 {:.3} m, RMS {:.3} m)", r.cep50_m, r.rms_m);
        }
    }
    line
}
