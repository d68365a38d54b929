//! `summary.json` (SPEC section 4): its type, the one function that builds
//! it from a run, and the writers of `innovations.csv` and JSON files.
use crate::pipeline::FuseSettings;
use serde::Serialize;
use std::io::Write;
use std::path::Path;

use crate::config::Config;
use crate::error::{Error, Result};
use crate::estimator::{EstimatorOutput, SensorErrors};
use crate::io::output::write_atomic;
use crate::log::{stream, Log};
use crate::metrics::cep::Accuracy;
use crate::vehicle::Vehicle;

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
    pub estimated: SensorErrors,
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
    /// How the run was made, when not the in-memory path: the streaming
    /// forward path and what it does differently.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pipeline: Option<String>,
    /// What the input self-checks measured ([`crate::sanity::Measured`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub input_checks: Option<crate::sanity::Measured>,
    /// What the self-repair changed from the configuration (the run's
    /// warning says why); absent when the configured run stood.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub repair: Option<String>,
    /// The point `estimates.csv` describes and the one the accuracy compares at.
    pub output_point: crate::mounting::PointsUsed,
    pub version: String,
    /// What was compared with what, and when ([`crate::provenance`]).
    #[serde(flatten)]
    pub run: crate::provenance::RunInfo,
}

/// Fills the provenance keys of `summary` (absolute log and output paths,
/// the reference, the command line, the date, the fused span `span`, s).
pub(super) fn stamp_provenance(
    summary: &mut Summary,
    log_path: &Path,
    out_dir: &Path,
    s: &FuseSettings,
    span: Option<(f64, f64)>,
) {
    use crate::provenance as p;
    let scored = summary.cep.is_some();
    summary.log = p::absolute(log_path);
    summary.run = p::RunInfo {
        out_dir: p::absolute(out_dir),
        truth: p::reference_name(log_path, s.truth.as_deref(), s.truth_auto, scored),
        truth_time_offset_s: (scored && s.truth_time_offset_s != 0.0)
            .then_some(s.truth_time_offset_s),
        command: s.command.clone(),
        date_utc: p::now_rfc3339(),
        log_span_s: span.map(|(a, b)| [a, b]),
    };
}

/// Names of the files a fuse run writes into its folder.
pub mod files {
    pub const ESTIMATES_CSV: &str = "estimates.csv";
    pub const ESTIMATES_MCAP: &str = "estimates.mcap";
    pub const ESTIMATES_TUM: &str = "estimates.tum";
    pub const REFERENCE_TUM: &str = "reference.tum";
    pub const ESTIMATES_GEOJSON: &str = "estimates.geojson";
    pub const ESTIMATES_KML: &str = "estimates.kml";
    pub const INNOVATIONS_CSV: &str = "innovations.csv";
    pub const SENSOR_ERRORS_CSV: &str = crate::io::sensor_errors::SENSOR_ERRORS_CSV;
    pub const SUMMARY_JSON: &str = "summary.json";
}

/// What `summary.json` says of a log's streams: taken before the streams
/// are freed for the estimator ([`crate::log::Log::release_sensor_streams`]).
#[derive(Debug, Clone, PartialEq)]
pub struct LogFacts {
    /// Samples per non-empty stream.
    pub samples: std::collections::BTreeMap<String, usize>,
    /// Median rate per stream, Hz, to 3 decimals.
    pub rates_hz: std::collections::BTreeMap<String, f64>,
    /// Time span (first, last) of the sensor streams, s ([`Log::span`]).
    pub span: Option<(f64, f64)>,
}

impl LogFacts {
    /// The facts of `log` with all its streams.
    pub fn of<I: crate::log::ImuReading>(log: &Log<I>) -> Self {
        LogFacts {
            samples: log.sample_counts(),
            rates_hz: stream::ALL
                .iter()
                .filter_map(|s| {
                    log.rate_hz(s)
                        .map(|r| (s.to_string(), (r * 1000.0).round() / 1000.0))
                })
                .collect(),
            span: log.span(),
        }
    }
}

/// The summary of an estimate on a log, with the facts of its streams
/// `facts` ([`LogFacts::of`] the log before any stream was freed).
pub fn summarize(
    log: &Log,
    facts: &LogFacts,
    est: &EstimatorOutput,
    runtime_s: f64,
    vehicle: &Vehicle,
    cfg: &Config,
) -> Summary {
    let samples = facts.samples.clone();
    let rates_hz = facts.rates_hz.clone();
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
        duration_s: facts.span.map(|(a, b)| b - a).unwrap_or(0.0),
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
        pipeline: None,
        input_checks: None,
        repair: est.repair.clone(),
        output_point: crate::mounting::PointsUsed::new(Default::default(), &vehicle.mounting),
        version: env!("CARGO_PKG_VERSION").to_string(),
        run: Default::default(),
    }
}

/// The header of `innovations.csv`.
pub(super) const INNOVATIONS_HEADER: &str = "t,sensor,nis,dof,accepted";

/// One row of `innovations.csv`; nothing for an update whose NIS is not
/// finite (a numerically failed one). Returns whether it wrote the row.
pub(super) fn write_innovation(
    w: &mut (impl Write + ?Sized),
    i: &crate::estimator::Innovation,
) -> std::io::Result<bool> {
    if !i.nis.is_finite() {
        return Ok(false);
    }
    writeln!(
        w,
        "{:.6},{},{:.6},{},{}",
        i.t,
        i.sensor,
        i.nis,
        i.dof,
        u8::from(i.accepted)
    )?;
    Ok(true)
}

/// Writes `innovations.csv`: `t,sensor,nis,dof,accepted`.
pub fn write_innovations(path: &Path, est: &EstimatorOutput, force: bool) -> Result<()> {
    write_atomic(path, force, |w| {
        let e = |err: std::io::Error| Error::io(path, err);
        writeln!(w, "{INNOVATIONS_HEADER}").map_err(e)?;
        for i in &est.innovations {
            write_innovation(w, i).map_err(e)?;
        }
        Ok(())
    })
}

/// Writes a JSON value atomically, pretty-printed.
pub fn write_json<T: Serialize>(path: &Path, value: &T, force: bool) -> Result<()> {
    let text = serde_json::to_string_pretty(value).map_err(|e| Error::Serialize(e.to_string()))?;
    crate::io::output::write_bytes_atomic(path, force, format!("{text}\n").as_bytes())
}
