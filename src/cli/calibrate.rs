//! `rcv-est calibrate LOG... [--vehicle FILE] [--config FILE] [--truth T]
//! -o vehicle.toml`: fit the vehicle file (tyres, inertia, steering, IMU
//! mounting) to logs of one car and write the calibrated vehicle TOML.
//!
//! Refuses an existing output without `--force` before any work; reads the
//! logs (and the reference); runs the library's
//! [`rcv_est::calibrate::calibrate`]; writes the vehicle atomically as TOML
//! with a comment header (how it was made, each parameter before → after ±
//! σ or why it was kept), which `fuse --vehicle` reads as it is; prints a
//! table (or `--json`).
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use crate::cli::log_args::LogReadArgs;
use crate::cli::tune::{command_line, name_width};
use crate::cli::{GlobalArgs, Outcome};
use rcv_est::calibrate::{CalibReport, ParamResult};
use rcv_est::tune::fmt_value;
use rcv_est::vehicle::Vehicle;

/// Options of `rcv-est calibrate`.
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// The logs of one car (directories of CSV files or .mcap files), pooled.
    #[arg(required = true)]
    pub logs: Vec<PathBuf>,
    /// The calibrated vehicle file (TOML), for `fuse --vehicle`.
    #[arg(short, long, value_name = "FILE", default_value = "vehicle.toml")]
    pub output: PathBuf,
    /// Base vehicle: `rcv` (default, Table 3.1), `rav4`, or a TOML file; what the logs cannot tell is kept from it.
    #[arg(long, value_name = "NAME|FILE", default_value = "rcv")]
    pub vehicle: String,
    /// Configuration (TOML) that `fuse` will use: its tyre and body model are the fit's.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Reference trajectory (truth CSV, NMEA, VBO) of the first log: reports the reference's own yaw offset from its vy.
    #[arg(long, value_name = "FILE")]
    pub truth: Option<PathBuf>,
    /// Overwrite an existing output file.
    #[arg(long)]
    pub force: bool,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub read: LogReadArgs,
}

pub fn run(args: CalibrateArgs, g: &GlobalArgs) -> anyhow::Result<Outcome> {
    let cfg = crate::cli::fuse::estimator_config(args.config.as_deref(), None, None, false, false)?;
    let base = Vehicle::by_name_or_file(&args.vehicle).context("reading --vehicle")?;
    let read = args.read.to_read_options()?;
    rcv_est::io::output::check_writable(&args.output, args.force)
        .with_context(|| format!("writing {}", args.output.display()))?;
    let reference = match &args.truth {
        Some(t) => Some(
            rcv_est::io::reference::read_reference(t, &read)
                .with_context(|| format!("reading the reference {}", t.display()))?,
        ),
        None => None,
    };
    let mut logs = Vec::new();
    let mut warnings = Vec::new();
    for p in &args.logs {
        let log = rcv_est::io::read_log(p, &read)
            .with_context(|| format!("reading the log {}", p.display()))?;
        let checks = rcv_est::sanity::check_inputs(&log, &base, &cfg);
        if !checks.errors.is_empty() {
            anyhow::bail!("{}: {}", p.display(), checks.errors.join("; "));
        }
        warnings.extend(log.warnings.iter().cloned());
        warnings.extend(checks.warnings);
        logs.push(log);
    }
    if let Some(r) = &reference {
        warnings.extend(r.warnings.iter().cloned());
    }
    let hidden = g.quiet || args.json;
    let bar = crate::cli::progress::bar(
        2 * rcv_est::calibrate::fit::MAX_ITERATIONS as u64,
        "calibrate",
        hidden,
    );
    let mut pos = 0u64;
    let start = std::time::Instant::now();
    let (vehicle, mut report) = rcv_est::calibrate::calibrate(&logs, &base, &cfg, &mut |_| {
        pos += 1;
        bar.set_position(pos.min(bar.length().unwrap_or(pos)));
    })
    .context("calibrating")?;
    bar.finish_and_clear();
    let runtime_s = start.elapsed().as_secs_f64();
    let reference_yaw = reference
        .as_ref()
        .and_then(|r| rcv_est::calibrate::signals::reference_yaw_offset(&r.samples));
    if let Some((y, s, _)) = reference_yaw {
        if y.abs() > 3.0 * s && y.abs() > 0.3 {
            report.warnings.push(format!(
                "the reference's heading is {y:.3}° ± {s:.3}° off its track in straight driving \
                 (a yawed reference: its vy is off by about vx·sin of that)"
            ));
        }
    }
    warnings.extend(report.warnings.iter().cloned());
    if !g.quiet {
        crate::cli::fuse::print_warnings(&warnings, None);
    }
    let mut made_from: Vec<String> = args
        .logs
        .iter()
        .map(|p| format!("log: {}", p.display()))
        .collect();
    made_from.push(format!("base vehicle: {}", args.vehicle));
    made_from.push(format!(
        "config: {}",
        args.config
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_else(|| "the defaults".into())
    ));
    if let Some(t) = &args.truth {
        made_from.push(format!("reference: {}", t.display()));
    }
    made_from.push(format!("command: {}", command_line()));
    let text = rcv_est::calibrate::to_toml_with_header(&vehicle, &report, &made_from)?;
    rcv_est::io::output::write_bytes_atomic(&args.output, args.force, text.as_bytes())
        .with_context(|| format!("writing {}", args.output.display()))?;
    if args.json {
        let v = serde_json::json!({
            "logs": args.logs.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
            "output": args.output.display().to_string(),
            "runtime_s": runtime_s,
            "reference_yaw_offset_deg": reference_yaw.map(|(y, s, n)| serde_json::json!({
                "value": y, "sigma": s, "samples": n
            })),
            "report": report,
        });
        super::print_stdout(&format!("{}\n", serde_json::to_string_pretty(&v)?))?;
    } else if !g.quiet {
        super::print_stdout(&table(&report, &args.output, runtime_s))?;
        if let Some((y, s, n)) = reference_yaw {
            super::print_stdout(&format!("  reference heading off its track (straight driving, {n} samples): {y:.3}° ± {s:.3}°\n"
            ))?;
        }
    }
    Ok(Outcome::Success)
}

/// The human-readable table: each parameter before → after ± σ, or kept.
fn table(r: &CalibReport, output: &std::path::Path, runtime_s: f64) -> String {
    let mut s = format!(
        "{}, {} samples, {} in {:.1} s → {}\n",
        rcv_est::log::count_text(r.logs.len() as u64, "log", "logs"),
        r.samples,
        rcv_est::log::count_text(r.iterations as u64, "iteration", "iterations"),
        runtime_s,
        output.display()
    );
    let w = name_width(r.params.iter().map(|x| x.name.as_str()));
    s += &format!(
        "  {:w$}  {:>10}    {:>10}   {:>9}  unit\n",
        "parameter", "before", "after", "σ"
    );
    for p in &r.params {
        s += &row(p, w);
    }
    s += &format!(
        "  residual RMS: yaw rate {:.5} → {:.5} rad/s, lateral acceleration {:.4} → {:.4} m/s²\n",
        r.rms_yaw_rate_before, r.rms_yaw_rate_after, r.rms_ay_before, r.rms_ay_after
    );
    s
}

fn row(p: &ParamResult, w: usize) -> String {
    match (&p.kept_reason, p.sigma) {
        (None, Some(sd)) => format!(
            "  {:w$}  {:>10} → {:>10} ± {:>9}  {}\n",
            p.name,
            fmt_value(p.before),
            fmt_value(p.after),
            fmt_value(sd),
            p.unit
        ),
        (reason, _) => format!(
            "  {:w$}  {:>10}   kept: {}\n",
            p.name,
            fmt_value(p.before),
            reason.as_deref().unwrap_or("")
        ),
    }
}
