//! Running the estimator on a log file and writing its outputs: the work
//! behind `rcv-est fuse` (and `report LOG`), as plain library calls.
//!
//! [`FuseSettings`] is the documented, clap-free form of the `fuse` options.
//! [`fuse_log`] reads one log, runs [`crate::estimator::estimate`], and writes
//! `estimates.csv` (+ `.mcap`, `.tum`), `innovations.csv` and `summary.json`
//! into one folder, every file atomically.
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use crate::config::Config;
use crate::error::{Error, Result};
use crate::estimator::{Estimate, Estimated};
use crate::io::output::{check_writable, write_atomic};
use crate::io::ReadOptions;
use crate::log::{stream, Log};
use crate::metrics::cep::Accuracy;
use crate::vehicle::Vehicle;

/// Output formats of `fuse --format`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Formats {
    /// `estimates.csv` (always on: the other outputs read from it).
    pub csv: bool,
    /// `estimates.mcap` (Foxglove).
    pub mcap: bool,
    /// `estimates.tum` (evo).
    pub tum: bool,
}

impl Default for Formats {
    fn default() -> Self {
        Formats {
            csv: true,
            mcap: false,
            tum: false,
        }
    }
}

/// Everything `fuse` needs, without clap.
#[derive(Debug, Clone)]
pub struct FuseSettings {
    /// Estimator configuration (file + command-line overrides).
    pub config: Config,
    /// The vehicle.
    pub vehicle: Vehicle,
    /// How to read logs.
    pub read: ReadOptions,
    /// Reference trajectory for the accuracy block of the summary.
    pub truth: Option<PathBuf>,
    /// Output formats.
    pub formats: Formats,
    /// Overwrite existing outputs.
    pub force: bool,
}

/// `summary.json` (SPEC section 4).
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub log: String,
    pub duration_s: f64,
    pub samples: std::collections::BTreeMap<String, usize>,
    pub rates_hz: std::collections::BTreeMap<String, f64>,
    pub filter: String,
    pub vehicle: String,
    /// The full estimator configuration used.
    pub config: Config,
    pub runtime_s: f64,
    pub warnings: Vec<String>,
    pub rejected_fixes: usize,
    /// Time stamps of the rejected fixes, s.
    pub rejected_fix_times_s: Vec<f64>,
    pub estimated: Estimated,
    /// Latency applied to the fixes, s (configured or estimated).
    pub gps_latency_applied_s: f64,
    /// Mean NIS per sensor (χ² mean = degrees of freedom when consistent).
    pub nis_mean: std::collections::BTreeMap<String, f64>,
    /// Accuracy against the reference (SPEC section 5), when one was given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cep: Option<Accuracy>,
    /// Accuracy of the raw GPS fixes against the same reference.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cep_raw_gps: Option<Accuracy>,
    pub version: String,
}

/// Names of the files a fuse run writes into its folder.
pub mod files {
    pub const ESTIMATES_CSV: &str = "estimates.csv";
    pub const ESTIMATES_MCAP: &str = "estimates.mcap";
    pub const ESTIMATES_TUM: &str = "estimates.tum";
    pub const INNOVATIONS_CSV: &str = "innovations.csv";
    pub const SUMMARY_JSON: &str = "summary.json";
}

/// The summary of an estimate on a log.
pub fn summarize(
    log: &Log,
    est: &Estimate,
    runtime_s: f64,
    vehicle: &Vehicle,
    cfg: &Config,
) -> Summary {
    let samples = log.sample_counts();
    let rates_hz = stream::ALL
        .iter()
        .filter_map(|s| {
            log.rate_hz(s)
                .map(|r| (s.to_string(), (r * 1000.0).round() / 1000.0))
        })
        .collect();
    let mut warnings = log.warnings.clone();
    warnings.extend(est.warnings.iter().cloned());
    let mut nis: std::collections::BTreeMap<String, (f64, usize)> = Default::default();
    for i in &est.innovations {
        if i.nis.is_finite() && i.accepted {
            let e = nis.entry(i.sensor.to_string()).or_default();
            e.0 += i.nis;
            e.1 += 1;
        }
    }
    Summary {
        log: log.source.clone(),
        duration_s: log.span().map(|(a, b)| b - a).unwrap_or(0.0),
        samples,
        rates_hz,
        filter: est.filter.clone(),
        vehicle: vehicle.name.clone(),
        config: cfg.clone(),
        runtime_s,
        warnings,
        rejected_fixes: est.rejected_fixes.len(),
        rejected_fix_times_s: est.rejected_fixes.iter().map(|f| f.1).collect(),
        estimated: est.estimated,
        gps_latency_applied_s: est.gps_latency_s,
        nis_mean: nis
            .into_iter()
            .map(|(k, (s, n))| (k, s / n.max(1) as f64))
            .collect(),
        cep: None,
        cep_raw_gps: None,
        version: env!("CARGO_PKG_VERSION").to_string(),
    }
}

/// Writes `innovations.csv`: `t,sensor,nis,dof,accepted`.
pub fn write_innovations(path: &Path, est: &Estimate, force: bool) -> Result<()> {
    write_atomic(path, force, |w| {
        let e = |err: std::io::Error| Error::io(path, err);
        writeln!(w, "t,sensor,nis,dof,accepted").map_err(e)?;
        for i in &est.innovations {
            if i.nis.is_finite() {
                writeln!(
                    w,
                    "{:.6},{},{:.6},{},{}",
                    i.t,
                    i.sensor,
                    i.nis,
                    i.dof,
                    u8::from(i.accepted)
                )
                .map_err(e)?;
            }
        }
        Ok(())
    })
}

/// Writes a JSON value atomically, pretty-printed.
pub fn write_json<T: Serialize>(path: &Path, value: &T, force: bool) -> Result<()> {
    let text = serde_json::to_string_pretty(value).map_err(|e| Error::Other(e.to_string()))?;
    crate::io::output::write_bytes_atomic(path, force, format!("{text}\n").as_bytes())
}

/// Accuracy of the estimate and of the raw GPS fixes against a reference
/// (SPEC section 5), with the velocity errors where the reference has them.
pub fn score(
    reference: &[crate::log::RefSample],
    rows: &[crate::trajectory::EstimateRow],
    heading0: f64,
    log: &Log,
) -> Result<(Accuracy, Option<Accuracy>)> {
    use crate::metrics::cep::{evaluate, CepOptions, TrackPoint};
    let opts = CepOptions {
        vx: reference.iter().any(|r| r.vx.is_some()),
        vy: reference.iter().any(|r| r.vy.is_some()),
        yaw_rate: reference.iter().any(|r| r.yaw_rate.is_some()),
        ..Default::default()
    };
    let est = evaluate(
        &TrackPoint::from_estimates(rows, Some(heading0)),
        reference,
        &opts,
    )?;
    let raw = if log.gps.len() >= 2 {
        let gps_opts = CepOptions::default();
        evaluate(&TrackPoint::from_gps(&log.gps), reference, &gps_opts)
            .ok()
            .map(|e| e.accuracy)
    } else {
        None
    };
    Ok((est.accuracy, raw))
}

/// Reads one log, estimates, writes the outputs into `out_dir`; returns the summary.
/// `score` adds the accuracy blocks when a reference is given (a hook for
/// the metrics module: reference path, estimates, log → (estimate, raw GPS)).
pub fn fuse_log(log_path: &Path, out_dir: &Path, s: &FuseSettings) -> Result<Summary> {
    let start = Instant::now();
    let out = |name: &str| out_dir.join(name);
    // Refuse early, before any work, if an output exists.
    let mut planned = vec![
        files::ESTIMATES_CSV,
        files::INNOVATIONS_CSV,
        files::SUMMARY_JSON,
    ];
    if s.formats.mcap {
        planned.push(files::ESTIMATES_MCAP);
    }
    if s.formats.tum {
        planned.push(files::ESTIMATES_TUM);
    }
    for name in &planned {
        check_writable(&out(name), s.force)?;
    }
    let reference = match &s.truth {
        Some(p) => Some(crate::io::reference::read_reference(p, &s.read.mapping)?),
        None => None,
    };
    let log = crate::io::read_log(log_path, &s.read)?;
    let est = crate::estimator::estimate(&log, &s.vehicle, &s.config)?;
    std::fs::create_dir_all(out_dir).map_err(|e| Error::io(out_dir, e))?;
    crate::io::estimates::write_estimates_csv(&out(files::ESTIMATES_CSV), &est.rows, s.force)?;
    write_innovations(&out(files::INNOVATIONS_CSV), &est, s.force)?;
    if s.formats.tum {
        crate::io::tum::write_tum(&out(files::ESTIMATES_TUM), &est.rows, &est.frame, s.force)?;
    }
    if s.formats.mcap {
        crate::io::mcap::write_estimates_mcap(
            &out(files::ESTIMATES_MCAP),
            &est.rows,
            &log.gps,
            s.force,
        )?;
    }
    let mut summary = summarize(&log, &est, 0.0, &s.vehicle, &s.config);
    if let Some(reference) = &reference {
        let (c, raw) = score(reference, &est.rows, est.frame.heading0, &log)?;
        summary.cep = Some(c);
        summary.cep_raw_gps = raw;
    }
    summary.runtime_s = start.elapsed().as_secs_f64();
    write_json(&out(files::SUMMARY_JSON), &summary, s.force)?;
    Ok(summary)
}
