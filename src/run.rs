//! Running the estimator on a log file and writing its outputs: the work
//! behind `rcv-est fuse` (and `report LOG`), as plain library calls.
//!
//! [`FuseSettings`] is the documented, clap-free form of the `fuse` options.
//! [`fuse_log`] reads one log, runs [`crate::estimator::estimate`], and writes
//! `estimates.csv` (+ `.mcap`, `.tum`), `innovations.csv` and `summary.json`
//! into one folder, every file atomically.
//!
//! With smoothing off, a CSV log directory or an MCAP file, and only
//! `estimates.csv` asked for ([`can_stream`]), [`fuse_log`] streams instead
//! ([`fuse_stream`]): the CSV files are read a row at a time, an MCAP file
//! a message at a time ([`crate::io::mcap::read::McapStreams`]), the online filters
//! ([`crate::estimator::dynamics::DynFilter`],
//! [`crate::estimator::nav::NavFilter`]) run sample by sample and each row is
//! written as it is produced, so memory does not grow with the log.
//! [`fuse_log_in_memory`] is the in-memory path (smoothing, MCAP/TUM
//! outputs, and the fallback of a streamed run that cannot give its result:
//! an IMU gap, an MCAP file too far out of time order).
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use std::cell::RefCell;
use std::rc::Rc;

use crate::config::Config;
use crate::error::{Error, Result};
use crate::estimator::{Estimate, Estimated};
use crate::io::mcap::read::{McapStream, McapStreams, MessageCounts, StreamSample};
use crate::io::output::{check_writable, write_atomic, write_atomic_or_discard, Outcome};
use crate::io::ReadOptions;
use crate::log::{
    stream, GpsFix, ImuSample, Log, PerStream, RefSample, RoadSample, SteeringSample, StreamId,
    WheelSample, WheelUnit,
};
use crate::metrics::cep::Accuracy;
use crate::vehicle::Vehicle;

/// Output formats of `fuse --format`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Formats {
    /// `estimates.csv` (always on: the other outputs read from it).
    pub csv: bool,
    /// `estimates.mcap` (Foxglove).
    pub mcap: bool,
    /// `estimates.tum` (evo), and `reference.tum` with a reference.
    pub tum: bool,
    /// `estimates.geojson` (a map).
    pub geojson: bool,
    /// `estimates.kml` (Google Earth).
    pub kml: bool,
}

impl Default for Formats {
    fn default() -> Self {
        Formats {
            csv: true,
            mcap: false,
            tum: false,
            geojson: false,
            kml: false,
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
    /// Score each log against its own reference (`truth.csv` in its
    /// directory, or its `/truth` topic) instead of `truth` (`--truth auto`).
    pub truth_auto: bool,
    /// Added to the reference's time stamps before scoring, s
    /// (`--truth-time-offset`: a reference on another clock).
    pub truth_time_offset_s: f64,
    /// Fuse only the samples stamped at or after this time, s, on the log's
    /// own clock (`--start`).
    pub start_s: Option<f64>,
    /// Fuse only the samples stamped at or before this time, s (`--end`).
    pub end_s: Option<f64>,
    /// Output formats.
    pub formats: Formats,
    /// Overwrite existing outputs.
    pub force: bool,
    /// The body point `estimates.csv` describes (the vehicle's `[mounting]`).
    pub output_point: crate::mounting::OutputPoint,
    /// The command line that asked for the run, for `summary.json`'s
    /// `command` (`None` outside the command line).
    pub command: Option<String>,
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
fn stamp_provenance(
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
        pipeline: None,
        input_checks: None,
        repair: est.repair.clone(),
        output_point: crate::mounting::PointsUsed::new(Default::default(), &vehicle.mounting),
        version: env!("CARGO_PKG_VERSION").to_string(),
        run: Default::default(),
    }
}

/// The header of `innovations.csv`.
const INNOVATIONS_HEADER: &str = "t,sensor,nis,dof,accepted";

/// One row of `innovations.csv`; nothing for an update whose NIS is not
/// finite (a numerically failed one). Returns whether it wrote the row.
fn write_innovation(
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
pub fn write_innovations(path: &Path, est: &Estimate, force: bool) -> Result<()> {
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
        yaw: reference.iter().any(|r| r.yaw.is_some()),
        beta: reference.iter().any(|r| r.vx.is_some() && r.vy.is_some()),
        ..Default::default()
    };
    let est = evaluate(
        &TrackPoint::from_estimates(rows, Some(heading0)),
        reference,
        &opts,
    )?;
    let raw = if log.gps.len() >= 2 {
        crate::metrics::cep::evaluate_raw_gps(&log.gps, reference)
            .ok()
            .map(|e| e.accuracy)
    } else {
        None
    };
    Ok((est.accuracy, raw))
}

/// The reference a run of `log_path` scores against: the `--truth` file
/// (`file`, already read), or with [`FuseSettings::truth_auto`] the log's
/// own (`own`: its `truth.csv` or `/truth` topic; a warning when it has
/// none), its stamps shifted by [`FuseSettings::truth_time_offset_s`].
pub fn run_reference(
    s: &FuseSettings,
    log_path: &Path,
    file: Option<crate::io::reference::Reference>,
    own: &[RefSample],
    warnings: &mut Vec<String>,
) -> Option<crate::io::reference::Reference> {
    let mut reference = if s.truth_auto {
        if own.is_empty() {
            warnings.push(format!(
                "--truth auto: {} has no reference (no truth.csv in its directory, no /truth                  topic): no accuracy for this log",
                log_path.display()
            ));
            None
        } else {
            Some(own.to_vec().into())
        }
    } else {
        file
    };
    if let Some(r) = reference.as_mut() {
        shift_reference(&mut r.samples, s.truth_time_offset_s);
    }
    reference
}

/// Keeps the samples of every stream of `log` stamped in [`start`, `end`]
/// (s, the log's clock; `None`: open). Fails, naming the log's span, when
/// no IMU sample is left.
pub fn crop_log(log: &mut Log, start: Option<f64>, end: Option<f64>) -> Result<()> {
    if start.is_none() && end.is_none() {
        return Ok(());
    }
    let span = log.span();
    let (a, b) = (
        start.unwrap_or(f64::NEG_INFINITY),
        end.unwrap_or(f64::INFINITY),
    );
    let inside = |t: f64| t >= a && t <= b;
    log.imu.retain(|x| inside(x.t));
    log.wheels.retain(|x| inside(x.t));
    log.steering.retain(|x| inside(x.t));
    log.gps.retain(|x| inside(x.t));
    log.road.retain(|x| inside(x.t));
    log.truth.retain(|x| inside(x.t));
    if log.imu.len() < 2 {
        let (lo, hi) = span.unwrap_or((f64::NAN, f64::NAN));
        return Err(Error::BadLog {
            path: log.source.clone().into(),
            message: format!(
                "fewer than two IMU samples between --start {} and --end {}; the log spans \
                 {lo:.3} s to {hi:.3} s (both on the log's own clock)",
                start.map_or("-".into(), |v| format!("{v} s")),
                end.map_or("-".into(), |v| format!("{v} s")),
            ),
        });
    }
    Ok(())
}

/// Adds `offset_s` to every reference stamp (`--truth-time-offset`), s.
pub fn shift_reference(reference: &mut [RefSample], offset_s: f64) {
    if offset_s != 0.0 {
        for r in reference {
            r.t += offset_s;
        }
    }
}

/// The `--truth` file of a run, read, unless the run takes each log's own.
fn reference_file(s: &FuseSettings) -> Result<Option<crate::io::reference::Reference>> {
    match &s.truth {
        Some(p) if !s.truth_auto => Ok(Some(crate::io::reference::read_reference(p, &s.read)?)),
        _ => Ok(None),
    }
}

/// Reads one log, estimates, writes the outputs into `out_dir`; returns the
/// summary. Streams ([`fuse_stream`]) when [`can_stream`], else reads the
/// whole log into memory ([`fuse_log_in_memory`]).
pub fn fuse_log(log_path: &Path, out_dir: &Path, s: &FuseSettings) -> Result<Summary> {
    fuse_log_with(log_path, out_dir, s, Pipeline::Auto)
}

/// The in-memory `fuse`: reads the whole log, estimates, writes the outputs.
/// `score` adds the accuracy blocks when a reference is given.
pub fn fuse_log_in_memory(log_path: &Path, out_dir: &Path, s: &FuseSettings) -> Result<Summary> {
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
        if s.truth.is_some() || s.truth_auto {
            planned.push(files::REFERENCE_TUM);
        }
    }
    if s.formats.geojson {
        planned.push(files::ESTIMATES_GEOJSON);
    }
    if s.formats.kml {
        planned.push(files::ESTIMATES_KML);
    }
    for name in &planned {
        check_writable(&out(name), s.force)?;
    }
    let file_reference = reference_file(s)?;
    let mut log = crate::io::read_log(log_path, &s.read)?;
    crop_log(&mut log, s.start_s, s.end_s)?;
    let mut ref_warnings = Vec::new();
    let reference = run_reference(s, log_path, file_reference, &log.truth, &mut ref_warnings);
    if log.gps.is_empty() && log.truth.is_empty() {
        // Without fixes, dead reckoning starts at the reference's point.
        if let Some(r) = &reference {
            log.truth.clone_from(&r.samples);
        }
    }
    let input = input_checks(&log, log_path, s)?;
    let mut est = crate::estimator::estimate(&log, &s.vehicle, &s.config)?;
    // The rows at the CoG, for the accuracy at the reference's point.
    let points = crate::mounting::PointsUsed::new(s.output_point, &s.vehicle.mounting);
    let at = |rows: &[crate::trajectory::EstimateRow], p: [f64; 3]| -> Vec<_> {
        rows.iter()
            .map(|r| crate::estimator::mounting::row_at(r, &est.frame, p))
            .collect()
    };
    let at_reference =
        (points.accuracy_position_m != [0.0; 3]).then(|| at(&est.rows, points.accuracy_position_m));
    if points.estimates_position_m != [0.0; 3] {
        est.rows = at(&est.rows, points.estimates_position_m);
    }
    std::fs::create_dir_all(out_dir).map_err(|e| Error::io(out_dir, e))?;
    crate::io::estimates::write_estimates_csv(&out(files::ESTIMATES_CSV), &est.rows, s.force)?;
    write_innovations(&out(files::INNOVATIONS_CSV), &est, s.force)?;
    if s.formats.tum {
        crate::io::tum::write_tum(&out(files::ESTIMATES_TUM), &est.rows, &est.frame, s.force)?;
        if let Some(reference) = &reference {
            // In the estimate's ENU plane, so that evo compares the two as they are.
            crate::io::tum::write_tum_reference(
                &out(files::REFERENCE_TUM),
                &reference.samples,
                &est.frame.enu,
                s.force,
            )?;
        }
    }
    if s.formats.geojson || s.formats.kml {
        let rejected: std::collections::BTreeSet<usize> =
            est.rejected_fixes.iter().map(|f| f.0).collect();
        let name = log_path.display().to_string();
        let map = crate::io::MapExport {
            rows: &est.rows,
            gps: &log.gps,
            rejected: &rejected,
            name: &name,
        };
        type MapWriter = fn(&Path, &crate::io::MapExport, bool) -> Result<()>;
        let writers: [(bool, &str, MapWriter); 2] = [
            (
                s.formats.geojson,
                files::ESTIMATES_GEOJSON,
                crate::io::geojson::write_geojson,
            ),
            (
                s.formats.kml,
                files::ESTIMATES_KML,
                crate::io::kml::write_kml,
            ),
        ];
        for (on, file, write) in writers {
            if on {
                write(&out(file), &map, s.force)?;
            }
        }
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
    summary.output_point = points;
    summary.warnings.extend(ref_warnings);
    if let Some(reference) = &reference {
        let rows = at_reference.as_deref().unwrap_or(&est.rows);
        let (c, raw) = score(&reference.samples, rows, est.frame.heading0(), &log)?;
        summary.warnings.extend(reference.warnings.iter().cloned());
        summary.cep = Some(c);
        summary.cep_raw_gps = raw;
    }
    let track =
        crate::sanity::TrackFit::of_rows(&est.rows, &log.gps, est.gps_latency_s, &s.config.gps);
    add_checks(&mut summary, input, &track, &s.config);
    stamp_provenance(&mut summary, log_path, out_dir, s, log.span());
    summary.runtime_s = start.elapsed().as_secs_f64();
    write_json(&out(files::SUMMARY_JSON), &summary, s.force)?;
    Ok(summary)
}

/// The input self-checks of a log ([`crate::sanity::check_inputs`]): an
/// error (the log is refused) when one finds the data unusable.
pub fn input_checks(
    log: &Log,
    log_path: &Path,
    s: &FuseSettings,
) -> Result<crate::sanity::InputFindings> {
    let f = crate::sanity::check_inputs(log, &s.vehicle, &s.config);
    if !f.errors.is_empty() {
        return Err(Error::BadLog {
            path: log_path.into(),
            message: f.errors.join("; "),
        });
    }
    Ok(f)
}

/// The one place the self-checks join a summary: the input checks'
/// warnings and measurements, then the estimate checks
/// ([`crate::sanity::check_estimate`]) on the finished summary.
pub fn add_checks(
    summary: &mut Summary,
    input: crate::sanity::InputFindings,
    track: &crate::sanity::TrackFit,
    cfg: &Config,
) {
    summary.warnings.extend(input.warnings);
    summary.input_checks = Some(input.measured);
    let w = crate::sanity::check_estimate(summary, cfg, Some(track));
    summary.warnings.extend(w);
}

/// [`crate::sanity::TrackFit`] of a written `estimates.csv`, read back a
/// row at a time (the streamed path keeps no rows).
fn track_fit_of_file(
    path: &Path,
    gps: &[GpsFix],
    latency: f64,
    noise: &crate::config::GpsConfig,
) -> Result<crate::sanity::TrackFit> {
    use std::io::BufRead;
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut walk = crate::sanity::TrackFitWalk::new(gps, latency, noise);
    let parse = |line: &str| {
        let mut v = [f64::NAN; 16];
        for (slot, cell) in v.iter_mut().zip(line.split(',')) {
            *slot = cell.trim().parse().unwrap_or(f64::NAN);
        }
        crate::trajectory::EstimateRow::from_values(v)
    };
    let stamp = |line: &str| {
        line.split(',')
            .next()
            .and_then(|c| c.trim().parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    // Only the rows around a fix are parsed whole (the walk interpolates
    // between the two rows that bracket it); the rest are skipped on their
    // stamp. (The previous line, whether the walk has seen it.)
    let mut prev: Option<(String, bool)> = None;
    for line in std::io::BufReader::new(file).lines().skip(1) {
        let line = line.map_err(|e| Error::io(path, e))?;
        let due = walk.next_fix_t().is_some_and(|tf| tf <= stamp(&line));
        match &prev {
            None => walk.row(&parse(&line)),
            Some(_) if !due => {
                prev = Some((line, false));
                continue;
            }
            Some((p, seen)) => {
                if !seen {
                    walk.row(&parse(p));
                }
                walk.row(&parse(&line));
            }
        }
        prev = Some((line, true));
    }
    Ok(walk.fit)
}

// ---------------------------------------------------------------------------
// The streaming forward path.

/// Which pipeline [`fuse_log_with`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pipeline {
    /// Stream when possible ([`can_stream`]), else in memory.
    Auto,
    /// Always read the whole log into memory (the batch path).
    InMemory,
}

/// Length of the log prefix, s (from the first IMU sample), on which the
/// streaming path estimates the GPS latency when it is not configured.
pub const LATENCY_PREFIX_S: f64 = 300.0;

/// Whether `fuse` streams this run: smoothing off, a CSV directory or an
/// `.mcap` file, and only `estimates.csv` asked for (MCAP/TUM/GeoJSON/KML outputs and
/// the RTS smoothers need every row in memory), and neither `--truth auto`
/// (the log's own reference is read with the whole log) nor `--start` /
/// `--end` (the log is cut in memory). A streamed pass that finds
/// a gap in the IMU stream publishes nothing and falls back to the
/// in-memory path, which can undo an IMU clock jump; so does one on an
/// MCAP file that the bounded reordering cannot put in time order
/// ([`crate::io::mcap::read::McapStreams`]).
pub fn can_stream(log_path: &Path, s: &FuseSettings) -> bool {
    // The streamed path has no [mounting] (IMU, antenna and output at the CoG).
    s.vehicle.mounting.is_zero()
        && s.output_point == crate::mounting::OutputPoint::Cog
        && !s.config.smooth
        && !s.formats.mcap
        && !s.formats.tum
        && !s.formats.geojson
        && !s.formats.kml
        && !s.truth_auto
        && s.start_s.is_none()
        && s.end_s.is_none()
        && (log_path.is_dir() || is_mcap(log_path))
}

/// An existing `.mcap` file (the in-memory reader's test).
fn is_mcap(path: &Path) -> bool {
    path.is_file()
        && path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
}

/// [`fuse_log`] with the pipeline chosen by the caller.
pub fn fuse_log_with(
    log_path: &Path,
    out_dir: &Path,
    s: &FuseSettings,
    pipeline: Pipeline,
) -> Result<Summary> {
    if s.force {
        // No report of earlier estimates is left beside the new ones.
        crate::provenance::remove_stale_report(out_dir)?;
    }
    if pipeline == Pipeline::Auto && can_stream(log_path, s) {
        fuse_stream(log_path, out_dir, s)
    } else {
        fuse_log_in_memory(log_path, out_dir, s)
    }
}

/// Time stamps of one stream seen one at a time: count, span, the exact
/// median step (a count per distinct step, so the same value as sorting
/// them all) and the steps longer than [`crate::stats::GAP_MIN_S`]
/// (candidate gaps).
#[derive(Default)]
struct StampStats {
    n: usize,
    first: Option<f64>,
    last: f64,
    /// Step (its f64 bits: steps are ≥ 0, so the bits sort as the values) → count.
    steps: std::collections::BTreeMap<u64, u64>,
    /// (start, length) of the steps longer than GAP_MIN_S, s.
    long: Vec<(f64, f64)>,
}

impl StampStats {
    fn push(&mut self, t: f64) {
        if self.first.is_some() {
            let d = t - self.last;
            *self.steps.entry(d.to_bits()).or_insert(0) += 1;
            if d > crate::stats::GAP_MIN_S {
                self.long.push((self.last, d));
            }
        } else {
            self.first = Some(t);
        }
        self.last = t;
        self.n += 1;
    }

    /// The k-th smallest step (0-based).
    fn nth(&self, k: u64) -> f64 {
        let mut seen = 0;
        for (&bits, &c) in &self.steps {
            seen += c;
            if seen > k {
                return f64::from_bits(bits);
            }
        }
        0.0
    }

    /// As [`crate::stats::median_period`]: the median step (the mean of the
    /// middle two for an even count of steps).
    fn median_period(&self) -> Option<f64> {
        let m = self.n.checked_sub(1).filter(|&m| m > 0)? as u64;
        Some(if m % 2 == 1 {
            self.nth(m / 2)
        } else {
            0.5 * (self.nth(m / 2 - 1) + self.nth(m / 2))
        })
    }

    /// As [`Log::rate_hz`].
    fn rate_hz(&self) -> Option<f64> {
        self.median_period().filter(|m| *m > 0.0).map(|m| 1.0 / m)
    }

    /// The gap warning of `finish_log` for this stream (same text).
    fn gap_warning(&self, name: &str) -> Option<String> {
        let period = self.median_period()?;
        let limit = crate::stats::gap_limit(period);
        let g: Vec<(f64, f64)> = self
            .long
            .iter()
            .copied()
            .filter(|(_, d)| *d > limit)
            .collect();
        crate::io::checks::gap_message(name, &g, period)
    }
}

/// One stream of a log read a sample at a time: a CSV file
/// ([`crate::io::csv::CsvStream`]) or one topic of an MCAP file
/// ([`McapStream`]).
trait Source<T> {
    /// The next sample without taking it.
    fn peek(&mut self) -> Result<Option<&T>>;
    /// Takes the next sample.
    fn next(&mut self) -> Result<Option<T>>;
    /// Rows skipped as bad (CSV; MCAP counts them for the whole file).
    fn bad(&self) -> u64 {
        0
    }
    /// The skipped-row warning (CSV).
    fn bad_row_warning(&self, _file: &str) -> Option<String> {
        None
    }
    /// Exact repeats of the previous stamp dropped.
    fn duplicates(&self) -> u64;
}

impl<T: Copy> Source<T> for crate::io::csv::CsvStream<T> {
    fn peek(&mut self) -> Result<Option<&T>> {
        crate::io::csv::CsvStream::peek(self)
    }
    fn next(&mut self) -> Result<Option<T>> {
        crate::io::csv::CsvStream::next(self)
    }
    fn bad(&self) -> u64 {
        crate::io::csv::CsvStream::bad(self)
    }
    fn bad_row_warning(&self, file: &str) -> Option<String> {
        crate::io::csv::CsvStream::bad_row_warning(self, file)
    }
    fn duplicates(&self) -> u64 {
        crate::io::csv::CsvStream::duplicates(self)
    }
}

impl<T: StreamSample> Source<T> for McapStream<'_, T> {
    fn peek(&mut self) -> Result<Option<&T>> {
        McapStream::peek(self)
    }
    fn next(&mut self) -> Result<Option<T>> {
        McapStream::next(self)
    }
    fn duplicates(&self) -> u64 {
        self.duplicates()
    }
}

/// A stream of the streamed pass.
type Src<'a, T> = Box<dyn Source<T> + 'a>;

/// The streams of a log (CSV directory or MCAP file), opened for the
/// streamed pass: the common form of [`crate::io::csv::LogStreams`] and of
/// the topics of a [`McapStreams`].
struct Streams<'a> {
    imu: Src<'a, ImuSample>,
    wheel_unit: WheelUnit,
    wheels: Src<'a, WheelSample>,
    steering: Src<'a, SteeringSample>,
    gps: Option<Src<'a, GpsFix>>,
    road: Option<Src<'a, RoadSample>>,
    truth: Option<Src<'a, RefSample>>,
    /// CSV: the header warnings ([`crate::io::csv::LogStreams::header_warnings`]).
    header_warnings: Vec<String>,
    /// MCAP: the shared reader.
    mcap: Option<Rc<RefCell<McapStreams<'a>>>>,
}

impl<'a> Streams<'a> {
    /// Opens the streams of `log_path`: a CSV directory, or an MCAP file
    /// with its message counts from a first pass ([`mcap_first_pass`]).
    fn open(
        log_path: &'a Path,
        s: &'a FuseSettings,
        counts: Option<MessageCounts>,
    ) -> Result<Self> {
        if log_path.is_dir() {
            let st = crate::io::csv::open_log_streams(log_path, &s.read)?;
            return Ok(Streams {
                imu: Box::new(st.imu),
                wheel_unit: st.wheel_unit,
                wheels: Box::new(st.wheels),
                steering: Box::new(st.steering),
                gps: st.gps.map(|x| Box::new(x) as Src<'a, GpsFix>),
                road: st.road.map(|x| Box::new(x) as Src<'a, RoadSample>),
                truth: st.truth.map(|x| Box::new(x) as Src<'a, RefSample>),
                header_warnings: st.header_warnings,
                mcap: None,
            });
        }
        let m = Rc::new(RefCell::new(McapStreams::open(
            log_path,
            &s.read,
            PerStream::splat(true),
            counts,
        )?));
        // Without counts, every stream is taken to be there.
        let n = |k: StreamId| counts.map_or(1, |c| c[k]);
        let mut wheels = McapStream::<WheelSample>::new(m.clone());
        // The unit is fixed by the first wheels message decoded.
        wheels.peek()?;
        let wheel_unit = m.borrow().wheel_unit();
        fn opt<'a, T: StreamSample + 'a>(
            m: &Rc<RefCell<McapStreams<'a>>>,
            n: u64,
        ) -> Option<Src<'a, T>>
        where
            McapStream<'a, T>: Source<T>,
        {
            (n > 0).then(|| Box::new(McapStream::<T>::new(m.clone())) as Src<'a, T>)
        }
        Ok(Streams {
            imu: Box::new(McapStream::<ImuSample>::new(m.clone())),
            wheel_unit,
            wheels: Box::new(wheels),
            steering: Box::new(McapStream::<SteeringSample>::new(m.clone())),
            gps: opt(&m, n(StreamId::Gps)),
            road: opt(&m, n(StreamId::Road)),
            truth: opt(&m, n(StreamId::Truth)),
            header_warnings: Vec::new(),
            mcap: Some(m),
        })
    }

    /// Whether the MCAP reader gave up on streaming (the log must be read in memory).
    fn fell_back(&self) -> bool {
        self.mcap
            .as_ref()
            .is_some_and(|m| m.borrow().fallback.is_some())
    }

    /// MCAP: reads the file to its end (its trailing records: a truncation,
    /// the summary), with the in-memory reader's end-of-file checks.
    fn finish_reading(&mut self) -> Result<()> {
        if let Some(m) = &self.mcap {
            m.borrow_mut().drain()?;
        }
        Ok(())
    }
}

/// The first pass over an MCAP log for the streamed run: the GPS frame and
/// initial heading ([`scan_gps`]) from the GPS topic alone, and the message
/// counts per stream: from the file's summary when it has one (then the
/// pass stops at the GPS scan's end), else by reading the rest of the file
/// (nothing decoded).
fn mcap_first_pass(path: &Path, s: &FuseSettings) -> Result<(Option<GpsScan>, MessageCounts)> {
    let decode = PerStream::from_fn(|k| k == StreamId::Gps);
    let stated = crate::io::mcap::read::summary_counts(path, &s.read);
    let m = Rc::new(RefCell::new(McapStreams::open(
        path, &s.read, decode, stated,
    )?));
    let mut g = McapStream::<GpsFix>::new(m.clone());
    let found = scan_gps_in(&mut g, s)?;
    let counts = match stated {
        // As the summary states them (checked while the log is read).
        Some(c) => c,
        None => m.borrow_mut().drain()?,
    };
    Ok((found, counts))
}

/// What [`scan_gps`] finds: the first fix (lat, lon, h), the initial
/// heading, the first fix in the ENU plane, whether a fix has a course.
type GpsScan = (
    (f64, f64, f64),
    Option<f64>,
    crate::estimator::preprocess::GpsIn,
    bool,
);

/// Reads the first `LATENCY_PREFIX_S` of a log (from its first IMU sample)
/// into an ordinary [`Log`] (then `finish_log`).
fn read_prefix(dir: &Path, s: &FuseSettings, counts: Option<MessageCounts>) -> Result<Log> {
    let mut st = Streams::open(dir, s, counts)?;
    let t0 = st.imu.peek()?.map(|x| x.t).unwrap_or(0.0);
    let end = t0 + LATENCY_PREFIX_S;
    let mut log = Log {
        source: dir.display().to_string(),
        wheel_unit: st.wheel_unit,
        ..Log::default()
    };
    macro_rules! take {
        ($stream:expr, $into:expr) => {
            while let Some(x) = $stream.peek()? {
                if x.t > end {
                    break;
                }
                if let Some(x) = $stream.next()? {
                    $into.push(x);
                }
            }
        };
    }
    take!(st.imu, log.imu);
    take!(st.wheels, log.wheels);
    take!(st.steering, log.steering);
    if let Some(g) = st.gps.as_mut() {
        take!(g, log.gps);
    }
    if let Some(r) = st.road.as_mut() {
        take!(r, log.road);
    }
    crate::io::checks::finish_log(&mut log, dir)?;
    Ok(log)
}

/// A fix in the ENU plane at the first fix (as `preprocess::prepare`).
fn gps_in(
    enu: &crate::geo::Enu,
    h0: f64,
    index: usize,
    g: &crate::log::GpsFix,
) -> crate::estimator::preprocess::GpsIn {
    let [e, n, _] = enu.to_enu(g.lat, g.lon, h0);
    crate::estimator::preprocess::GpsIn {
        t: g.t,
        index,
        e,
        n,
        course: g.course.map(crate::geo::course_deg_to_enu_yaw),
        speed: g.speed,
        hacc: g.hacc,
    }
}

/// The frame of the log: the first fix (ENU origin: lat, lon, h) and the
/// initial heading, found by reading `gps.csv` once ahead (as
/// `preprocess::initial_heading`: the first course at speed ≥ `min_speed`,
/// else the first displacement beyond 5 m); stops at the first course.
fn scan_gps(dir: &Path, s: &FuseSettings) -> Result<Option<GpsScan>> {
    let Some(mut g) = crate::io::csv::open_gps_stream(dir, &s.read)? else {
        return Ok(None);
    };
    scan_gps_in(&mut g, s)
}

/// [`scan_gps`] on an open GPS stream.
fn scan_gps_in(g: &mut dyn Source<GpsFix>, s: &FuseSettings) -> Result<Option<GpsScan>> {
    let min_speed = s.config.measurement.min_speed_m_s;
    let Some(first) = g.next()? else {
        return Ok(None);
    };
    let (lat0, lon0, h0) = (first.lat, first.lon, first.alt.unwrap_or(0.0));
    let enu = crate::geo::Enu::new(lat0, lon0, h0);
    let f0 = gps_in(&enu, h0, 0, &first);
    let mut disp = None;
    let mut fix = Some(first);
    let mut i = 0;
    let mut has_course = false;
    while let Some(x) = fix {
        let gi = gps_in(&enu, h0, i, &x);
        if gi.speed.is_some_and(|v| v >= min_speed) && gi.course.is_some() {
            return Ok(Some(((lat0, lon0, h0), gi.course, f0, true)));
        }
        has_course |= gi.course.is_some();
        if disp.is_none() && (gi.e - f0.e).hypot(gi.n - f0.n) > 5.0 {
            disp = Some(crate::geo::wrap_pi((gi.n - f0.n).atan2(gi.e - f0.e)));
        }
        i += 1;
        fix = g.next()?;
    }
    Ok(Some(((lat0, lon0, h0), disp, f0, has_course)))
}

/// The streams the streamed pass merges (road and truth are taken along).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Merged {
    Steering,
    Wheels,
    Imu,
    Gps,
}

/// The next stamp of each stream the streamed pass merges, s (∞ at its
/// end; the GPS fix's shifted by the latency).
#[derive(Debug, Clone, Copy)]
struct NextStamps {
    steering: f64,
    wheels: f64,
    imu: f64,
    gps: f64,
}

impl NextStamps {
    /// The stream to take next and its stamp: the earliest, equal stamps
    /// taken in the order steering, wheels, IMU, GPS (the in-memory merge's
    /// order); None when every stream has ended.
    fn earliest(&self) -> Option<(Merged, f64)> {
        let mut best = None;
        let mut te = f64::INFINITY;
        for (k, t) in [
            (Merged::Steering, self.steering),
            (Merged::Wheels, self.wheels),
            (Merged::Imu, self.imu),
            (Merged::Gps, self.gps),
        ] {
            if t < te {
                te = t;
                best = Some((k, t));
            }
        }
        best
    }

    /// The stamp of the next prediction (the next IMU sample or fix), s.
    fn prediction(&self) -> f64 {
        self.imu.min(self.gps)
    }
}

/// Everything the streamed pass hands back for the summary.
struct StreamOut {
    last: crate::estimator::dynamics::DynState,
    /// The navigation KF's last speed-scale error δs.
    nav_scale: f64,
    /// The navigation KF's last yaw-rate error δr, rad/s.
    nav_rate: f64,
    repairs: u64,
    rejected_steps: u64,
    rejected: Vec<(usize, f64)>,
    nis: std::collections::BTreeMap<String, (f64, usize)>,
    stats: PerStream<StampStats>,
    bad: PerStream<(u64, Option<String>)>,
    dups: PerStream<u64>,
}

/// The streamed forward pass: reads the streams, runs [`DynFilter`] and
/// [`NavFilter`] sample by sample, writes each row and innovation as it is
/// produced.
///
/// [`DynFilter`]: crate::estimator::dynamics::DynFilter
/// [`NavFilter`]: crate::estimator::nav::NavFilter
#[allow(clippy::too_many_arguments)]
fn stream_pass<M: crate::estimator::dynamics::DynModel<N>, const N: usize>(
    model: &M,
    init: (nalgebra::SVector<f64, N>, nalgebra::SMatrix<f64, N, N>),
    st: &mut Streams,
    s: &FuseSettings,
    frame: &crate::geo::LocalFrame,
    origin: (
        crate::geo::Enu,
        f64,
        Option<crate::estimator::preprocess::GpsIn>,
        bool,
    ),
    (latency, (scale_sd, scale_out)): (f64, (f64, bool)),
    est_w: &mut dyn Write,
    inn_w: &mut dyn Write,
    paths: (&Path, &Path),
) -> Result<StreamOut> {
    use crate::estimator::dynamics::{first_stamp, DynFilter, DynState, Innovation};
    use crate::estimator::nav::NavFilter;
    use crate::estimator::preprocess::{ImuIn, SteerIn, WheelsIn};
    use crate::log::WheelUnit;
    let cfg = &s.config;
    let vehicle = &s.vehicle;
    let (enu, h0, first_fix, has_course) = origin;
    let anchored = crate::estimator::nav::heading_anchored(cfg, has_course);
    let scale = match st.wheel_unit {
        WheelUnit::AngularRadPerS => vehicle.tyre_radius_m,
        WheelUnit::LinearMPerS => 1.0,
    };
    let mut stats: PerStream<StampStats> = Default::default();
    // Road bank window: the last sample at or before t and the next after.
    let mut road_prev: Option<crate::log::RoadSample> = None;
    let bank_at = |st: &mut Streams,
                   prev: &mut Option<crate::log::RoadSample>,
                   stats: &mut StampStats,
                   t: f64|
     -> Result<f64> {
        let Some(road) = st.road.as_mut() else {
            return Ok(cfg.road.bank_rad);
        };
        while let Some(r) = road.peek()? {
            if r.t > t {
                break;
            }
            if let Some(r) = road.next()? {
                stats.push(r.t);
                *prev = Some(r);
            }
        }
        let next = road.peek()?.copied();
        Ok(match (*prev, next) {
            (Some(a), Some(b)) => {
                let w = if b.t > a.t {
                    (t - a.t) / (b.t - a.t)
                } else {
                    0.0
                };
                a.bank + w * (b.bank - a.bank)
            }
            (Some(a), None) => a.bank,
            (None, Some(b)) => b.bank,
            (None, None) => cfg.road.bank_rad,
        })
    };
    let gps_t = |st: &mut Streams| -> Result<f64> {
        Ok(match st.gps.as_mut() {
            Some(g) => g.peek()?.map(|x| x.t - latency).unwrap_or(f64::INFINITY),
            None => f64::INFINITY,
        })
    };
    let peek_t = |st: &mut Streams| -> Result<NextStamps> {
        let inf = f64::INFINITY;
        Ok(NextStamps {
            steering: st.steering.peek()?.map(|x| x.t).unwrap_or(inf),
            wheels: st.wheels.peek()?.map(|x| x.t).unwrap_or(inf),
            imu: st.imu.peek()?.map(|x| x.t).unwrap_or(inf),
            gps: gps_t(st)?,
        })
    };
    let first_w = st.wheels.peek()?.map(|w| w.speed.map(|x| x * scale));
    let first_s = st
        .steering
        .peek()?
        .map(|x| vehicle.road_wheel_angles(&x.angle));
    let p0 = peek_t(st)?;
    let fin = |x: f64| x.is_finite().then_some(x);
    let t0 = first_stamp([p0.steering, p0.wheels, p0.imu, p0.gps].map(fin));
    let mut dynf = DynFilter::new(model, init, cfg, false, (first_w, first_s), t0, (0, 0));
    let nav_cfg = crate::estimator::nav_config(cfg);
    let mut nav: Option<NavFilter> = None;
    let mut pending: Option<DynState> = None;
    let mut last = DynState::default();
    let mut fixes: std::collections::VecDeque<crate::estimator::preprocess::GpsIn> =
        Default::default();
    let mut dyn_q: std::collections::VecDeque<Innovation> = Default::default();
    let mut fix_t: Vec<f64> = Vec::new();
    let mut rejected: Vec<(usize, f64)> = Vec::new();
    let mut nis: std::collections::BTreeMap<String, (f64, usize)> = Default::default();
    let mut line: Vec<u8> = Vec::with_capacity(256);
    let (est_path, inn_path) = paths;
    let mut emit = |i: &Innovation,
                    nis: &mut std::collections::BTreeMap<String, (f64, usize)>|
     -> Result<()> {
        // The row is written first; a written, accepted update joins the NIS mean.
        if write_innovation(inn_w, i).map_err(|e| Error::io(inn_path, e))? && i.accepted {
            let e = nis.entry(i.sensor.to_string()).or_default();
            e.0 += i.nis;
            e.1 += 1;
        }
        Ok(())
    };
    let first_en = first_fix.map(|g| (g.e, g.n));
    let mut nav_scale = 0.0;
    let mut nav_rate = 0.0;
    // The navigation step of a dynamics state, once every fix up to its
    // stamp is known; the row is written and the innovations up to its stamp.
    let mut flush =
        |b: DynState,
         fixes: &mut std::collections::VecDeque<crate::estimator::preprocess::GpsIn>,
         dyn_q: &mut std::collections::VecDeque<Innovation>,
         nis: &mut std::collections::BTreeMap<String, (f64, usize)>,
         rejected: &mut Vec<(usize, f64)>,
         fix_t: &[f64]|
         -> Result<()> {
            let p = match &mut nav {
                None => {
                    let mut f =
                        NavFilter::new(&nav_cfg, false, first_en, b.sd_psi, scale_sd, anchored, 0);
                    let p = f.step(&b, std::iter::empty());
                    nav = Some(f);
                    p
                }
                Some(f) => {
                    let used: Vec<_> = fixes.drain(..).collect();
                    f.step(&b, &used)
                }
            };
            let Some(f) = nav.as_mut() else {
                return Ok(());
            };
            for &i in &f.out.rejected {
                rejected.push((i, fix_t.get(i).copied().unwrap_or(f64::NAN)));
            }
            f.out.rejected.clear();
            let navi = std::mem::take(&mut f.out.innovations);
            // Merge by time, the dynamics' first on ties (the batch path's stable sort).
            let mut j = 0;
            while let Some(d) = dyn_q.front() {
                if d.t > b.t {
                    break;
                }
                while j < navi.len() && navi[j].t < d.t {
                    emit(&navi[j], nis)?;
                    j += 1;
                }
                if let Some(d) = dyn_q.pop_front() {
                    emit(&d, nis)?;
                }
            }
            for n in &navi[j..] {
                emit(n, nis)?;
            }
            if let Some(p) = p {
                // The output velocities take the positions' scale only when
                // the dynamics block has no speed evidence of its own.
                nav_scale = if scale_out { p.scale } else { 0.0 };
                nav_rate = p.heading.dr;
                let row =
                    crate::estimator::estimate_row(frame, &b, &p.en, &p.cov, nav_scale, &p.heading);
                line.clear();
                crate::io::estimates::push_row(&mut line, &row);
                est_w.write_all(&line).map_err(|e| Error::io(est_path, e))?;
            }
            Ok(())
        };
    let mut gi = 0usize;
    let mut seen_state = false;
    while let Some((k, te)) = peek_t(st)?.earliest() {
        if let Some(b) = pending {
            if te > b.t {
                pending = None;
                flush(b, &mut fixes, &mut dyn_q, &mut nis, &mut rejected, &fix_t)?;
            }
        }
        match k {
            Merged::Steering => {
                let Some(x) = st.steering.next()? else { break };
                stats[StreamId::Steering].push(x.t);
                let sx = SteerIn {
                    t: x.t,
                    delta: vehicle.road_wheel_angles(&x.angle),
                };
                let n = peek_t(st)?;
                dynf.steer(sx.t, &sx.delta, n.prediction());
            }
            Merged::Wheels => {
                let Some(x) = st.wheels.next()? else { break };
                stats[StreamId::Wheels].push(x.t);
                let w = WheelsIn {
                    t: x.t,
                    v: x.speed.map(|v| v * scale),
                };
                let n = peek_t(st)?;
                dynf.wheels(w.t, &w.v, n.prediction());
            }
            Merged::Imu => {
                let Some(x) = st.imu.next()? else { break };
                stats[StreamId::Imu].push(x.t);
                let bank = bank_at(st, &mut road_prev, &mut stats[StreamId::Road], x.t)?;
                let imu = ImuIn {
                    t: x.t,
                    ay: x.ay - crate::vehicle::G * bank.sin(),
                    gz: x.gz,
                };
                if let Some(b) = dynf.imu(&imu) {
                    seen_state = true;
                    last = b;
                    pending = Some(b);
                }
                // The truth stream is only counted: taken along with the
                // IMU from an MCAP file, which interleaves it with the
                // others (a CSV file is read at the end).
                if let (Some(tr), true) = (st.truth.as_mut(), st.mcap.is_some()) {
                    while let Some(r) = tr.peek()? {
                        if r.t > x.t {
                            break;
                        }
                        if let Some(r) = tr.next()? {
                            stats[StreamId::Truth].push(r.t);
                        }
                    }
                }
            }
            Merged::Gps => {
                let Some(g) = st.gps.as_mut() else { break };
                let Some(x) = g.next()? else { break };
                stats[StreamId::Gps].push(x.t);
                fix_t.push(x.t);
                let mut gin = gps_in(&enu, h0, gi, &x);
                gi += 1;
                gin.t -= latency;
                dynf.gps(&gin);
                dyn_q.extend(dynf.innovations.drain(..));
                // The batch navigation KF skips fixes before the first state.
                if seen_state {
                    fixes.push_back(gin);
                }
            }
        }
    }
    if let Some(b) = pending.take() {
        flush(b, &mut fixes, &mut dyn_q, &mut nis, &mut rejected, &fix_t)?;
    }
    while let Some(d) = dyn_q.pop_front() {
        emit(&d, &mut nis)?;
    }
    // Road samples after the last IMU sample.
    if let Some(road) = st.road.as_mut() {
        while let Some(r) = road.next()? {
            stats[StreamId::Road].push(r.t);
        }
    }
    if let Some(tr) = st.truth.as_mut() {
        while let Some(r) = tr.next()? {
            stats[StreamId::Truth].push(r.t);
        }
    }
    let run = dynf.finish(std::iter::empty());
    let bad = |b: u64, w: Option<String>| (b, w);
    let file = |n: &str| s.read.mapping.file(n);
    let mut badv: PerStream<(u64, Option<String>)> = Default::default();
    let mut dups: PerStream<u64> = Default::default();
    badv[StreamId::Imu] = bad(st.imu.bad(), st.imu.bad_row_warning(&file(stream::IMU)));
    dups[StreamId::Imu] = st.imu.duplicates();
    badv[StreamId::Wheels] = bad(
        st.wheels.bad(),
        st.wheels.bad_row_warning(&file(stream::WHEELS)),
    );
    dups[StreamId::Wheels] = st.wheels.duplicates();
    badv[StreamId::Steering] = bad(
        st.steering.bad(),
        st.steering.bad_row_warning(&file(stream::STEERING)),
    );
    dups[StreamId::Steering] = st.steering.duplicates();
    if let Some(g) = &st.gps {
        badv[StreamId::Gps] = bad(g.bad(), g.bad_row_warning(&file(stream::GPS)));
        dups[StreamId::Gps] = g.duplicates();
    }
    if let Some(r) = &st.road {
        badv[StreamId::Road] = bad(r.bad(), r.bad_row_warning(&file(stream::ROAD)));
        dups[StreamId::Road] = r.duplicates();
    }
    if let Some(r) = &st.truth {
        badv[StreamId::Truth] = bad(r.bad(), r.bad_row_warning(&file(stream::TRUTH)));
        dups[StreamId::Truth] = r.duplicates();
    }
    Ok(StreamOut {
        last,
        nav_scale,
        nav_rate,
        repairs: run.repairs,
        rejected_steps: run.rejected_steps,
        rejected,
        nis,
        stats,
        bad: badv,
        dups,
    })
}

/// The log's warnings in the in-memory path's order (reading, then
/// `finish_log`'s checks) and its span (lo, hi), s; the overlap check of
/// `finish_log` (an error when the sensor streams do not overlap).
fn stream_checks(
    r: &StreamOut,
    st: &Streams,
    s: &FuseSettings,
    log_path: &Path,
) -> Result<(Vec<String>, f64, f64)> {
    // Warnings in the in-memory path's order: reading, finish_log, estimator.
    use StreamId::{Gps, Imu, Road, Steering, Truth, Wheels};
    let mut warnings = Vec::new();
    let mut unsorted: PerStream<bool> = Default::default();
    if let Some(m) = &st.mcap {
        let m = m.borrow();
        warnings = m.warnings();
        unsorted = m.unsorted;
    } else {
        for k in [Imu, Wheels, Steering] {
            if let Some(w) = &r.bad[k].1 {
                warnings.push(w.clone());
            }
        }
        warnings.extend(st.header_warnings.iter().cloned());
        if st.gps.is_none() {
            warnings.push(format!(
                "no {}: no GPS fixes, dead reckoning only",
                s.read.mapping.file(stream::GPS)
            ));
        }
        for k in [Gps, Road, Truth] {
            if let Some(w) = &r.bad[k].1 {
                warnings.push(w.clone());
            }
        }
    }
    for k in StreamId::ALL {
        warnings.extend(crate::io::checks::order_warnings(
            k.name(),
            unsorted[k],
            r.dups[k],
        ));
    }
    let sensors = [Imu, Wheels, Steering, Gps, Road];
    for k in sensors {
        if let Some(w) = r.stats[k].gap_warning(k.name()) {
            warnings.push(w);
        }
    }
    // Overlap of the sensor streams (finish_log's check, at the end here).
    let spans: Vec<(&str, f64, f64)> = sensors
        .into_iter()
        .filter_map(|k| Some((k.name(), r.stats[k].first?, r.stats[k].last)))
        .collect();
    let truth = r.stats[Truth].first.map(|a| (a, r.stats[Truth].last));
    let (lo, hi) = crate::io::checks::check_overlap(log_path, &spans, truth, &mut warnings)?;
    Ok((warnings, lo, hi))
}

/// Why a streamed pass hands the log to the in-memory path, having
/// published nothing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum InMemory {
    /// An MCAP log with fewer than two IMU samples: the in-memory path's
    /// checks word the error.
    TooFewImuSamples,
    /// A gap in the IMU stream, perhaps a clock jump, whose repair needs the
    /// samples after it.
    ImuGap,
}

/// The streaming `fuse` (smoothing off, CSV directory or MCAP file,
/// `estimates.csv` only): rows and innovations are written as they are
/// produced, so the memory does not grow with the log.
///
/// An MCAP file is read twice: a first pass over the GPS topic (frame,
/// initial heading; and the message counts per stream, from the summary
/// when the file has one, else from reading the file through), then the
/// streamed pass. Whatever goes wrong in the first pass (or in reading the
/// latency prefix) is left to the in-memory path, so that a bad file fails
/// with the in-memory reader's error; a streamed pass whose reader gives up
/// ([`crate::io::mcap::read::McapStreams::fallback`]) publishes nothing and
/// the log is fused in memory. Differences from the in-memory path,
/// stated in `summary.json`'s `pipeline`: an unset GPS latency is estimated
/// on the first [`LATENCY_PREFIX_S`] of the log; a log with a gap in its IMU
/// stream (perhaps a clock jump, whose repair needs look-ahead) is handed to
/// the in-memory path, nothing published; the overlap of the streams is
/// checked at the end. With `--truth`, the accuracy is computed afterwards from
/// `estimates.csv` read back (and `gps.csv` for the raw GPS): not streamed.
pub fn fuse_stream(log_path: &Path, out_dir: &Path, s: &FuseSettings) -> Result<Summary> {
    use crate::config::Method;
    use crate::estimator::dynamics::{FullModel, ThesisModel};
    if !s.vehicle.mounting.is_zero() || s.output_point != crate::mounting::OutputPoint::Cog {
        // The streamed passes carry nothing of [mounting]: the in-memory path does.
        return fuse_log_in_memory(log_path, out_dir, s);
    }
    let start = Instant::now();
    let out = |name: &str| out_dir.join(name);
    for name in [
        files::ESTIMATES_CSV,
        files::INNOVATIONS_CSV,
        files::SUMMARY_JSON,
    ] {
        check_writable(&out(name), s.force)?;
    }
    // (`--truth auto` is not streamed: see [`can_stream`].)
    let reference = reference_file(s)?.map(|mut r| {
        shift_reference(&mut r.samples, s.truth_time_offset_s);
        r
    });
    let cfg = &s.config;
    let mut est_warnings: Vec<String> = Vec::new();
    // MCAP: a first pass (GPS frame, message counts). A problem in it or in
    // the latency prefix is left to the in-memory path, which reports it
    // as a whole-file read does.
    let is_mcap = !log_path.is_dir();
    let (first_scan, counts) = if is_mcap {
        match mcap_first_pass(log_path, s) {
            Ok((g, c)) => (Some(g), Some(c)),
            Err(_) => return fuse_log_in_memory(log_path, out_dir, s),
        }
    } else {
        (None, None)
    };
    // No steering messages: the in-memory path runs without the tyre model
    // (estimator::no_steering).
    if counts.is_some_and(|c| c[StreamId::Steering] == 0) {
        return fuse_log_in_memory(log_path, out_dir, s);
    }
    let mut pipeline = String::from(if is_mcap {
        "streaming forward filter (MCAP read message by message; no IMU gap)"
    } else {
        "streaming forward filter (CSV read row by row; no IMU gap)"
    });
    // The prefix serves the latency fit (when the latency is not set) and
    // the input self-checks. With a set latency a prefix that cannot be
    // read is left to the streamed pass, which reports the problem as before.
    let prefix = match read_prefix(log_path, s, counts) {
        Ok(p) => Some(p),
        Err(_) if is_mcap => return fuse_log_in_memory(log_path, out_dir, s),
        Err(_) if cfg.gps.latency_s.is_some() => None,
        Err(e) => return Err(e),
    };
    let input = match &prefix {
        Some(p) => input_checks(p, log_path, s)?,
        None => crate::sanity::InputFindings::default(),
    };
    let (latency, fits) = match (cfg.gps.latency_s, &prefix) {
        (Some(l), _) => (l, crate::estimator::LatencyFits::default()),
        (None, None) => (0.0, crate::estimator::LatencyFits::default()),
        (None, Some(prefix)) => {
            let (fits, warnings) = crate::estimator::estimate_latency(prefix, &s.vehicle, cfg);
            est_warnings.extend(warnings);
            pipeline.push_str(&format!(
                "; GPS latency estimated on the first {LATENCY_PREFIX_S} s of the log"
            ));
            (fits.fixes.map_or(0.0, |f| f.latency_s), fits)
        }
    };
    let scan = match first_scan {
        Some(g) => g,
        None => scan_gps(log_path, s)?,
    };
    let ((lat0, lon0, h0), heading0, first_fix, has_course) = match scan {
        Some((o, h, f, c)) => (o, h, Some(f), c),
        None => ((0.0, 0.0, 0.0), None, None, false),
    };
    let frame = crate::geo::LocalFrame::new(lat0, lon0, h0, heading0.unwrap_or(0.0));
    let enu = crate::geo::Enu::new(lat0, lon0, h0);
    let mut st = match Streams::open(log_path, s, counts) {
        Ok(st) => st,
        Err(_) if is_mcap => return fuse_log_in_memory(log_path, out_dir, s),
        Err(e) => return Err(e),
    };
    let scale = match st.wheel_unit {
        crate::log::WheelUnit::AngularRadPerS => s.vehicle.tyre_radius_m,
        crate::log::WheelUnit::LinearMPerS => 1.0,
    };
    let first = |st: &mut Streams| -> Result<(f64, f64)> {
        let vx0 = st
            .wheels
            .peek()?
            .map(|w| crate::estimator::preprocess::wheel_mean(&w.speed.map(|x| x * scale)))
            .unwrap_or(0.0);
        let r0 = st.imu.peek()?.map(|x| x.gz).unwrap_or(0.0);
        Ok((vx0, r0))
    };
    let (vx0, r0) = match first(&mut st) {
        Ok(x) => x,
        Err(_) if st.fell_back() => return fuse_log_in_memory(log_path, out_dir, s),
        Err(e) => return Err(e),
    };
    let psi0 = heading0.unwrap_or(0.0);
    std::fs::create_dir_all(out_dir).map_err(|e| Error::io(out_dir, e))?;
    let (est_path, inn_path) = (out(files::ESTIMATES_CSV), out(files::INNOVATIONS_CSV));
    let written = write_atomic_or_discard(&est_path, s.force, |ew| {
        writeln!(ew, "{}", crate::trajectory::ESTIMATE_COLUMNS.join(","))
            .map_err(|e| Error::io(&est_path, e))?;
        write_atomic_or_discard(&inn_path, s.force, |iw| {
            writeln!(iw, "{INNOVATIONS_HEADER}").map_err(|e| Error::io(&inn_path, e))?;
            let origin = (enu, h0, first_fix, has_course);
            let paths = (est_path.as_path(), inn_path.as_path());
            // Whether the fixes carry a speed: a column is there or not, so
            // the first fix tells.
            let plan = crate::estimator::speed_scale_plan(
                cfg,
                first_fix.is_some_and(|g| g.speed.is_some()),
            );
            let dyn_cfg = &plan.dynamics;
            let scale_sd = (plan.nav_scale_sd, plan.from_positions);
            let r = match cfg.method {
                Method::RcvEst => {
                    let m = FullModel::new(&s.vehicle, dyn_cfg);
                    let init = FullModel::init(dyn_cfg, vx0, r0, psi0);
                    let sc = (latency, scale_sd);
                    stream_pass(&m, init, &mut st, s, &frame, origin, sc, ew, iw, paths)?
                }
                Method::Thesis => {
                    let m = ThesisModel::new(&s.vehicle, dyn_cfg);
                    let init = ThesisModel::init(dyn_cfg, r0, psi0);
                    let sc = (latency, scale_sd);
                    stream_pass(&m, init, &mut st, s, &frame, origin, sc, ew, iw, paths)?
                }
            };
            // MCAP: the rest of the file (its end-of-file checks).
            st.finish_reading()?;
            if r.stats[StreamId::Imu].n < 2 {
                if st.mcap.is_some() {
                    // Left to the in-memory path's checks and message.
                    return Ok(Outcome::Discard(Err(InMemory::TooFewImuSamples)));
                }
                return Err(Error::BadLog {
                    path: log_path.into(),
                    message: "the estimator needs an IMU stream (imu.csv or /imu) with at least two samples".into(),
                });
            }
            // Checked before the files are published: a log that fails
            // them leaves no output.
            let checked = stream_checks(&r, &st, s, log_path)?;
            // A gap in the IMU stream may be a clock jump, which only the
            // in-memory path can find and undo (it needs the samples after
            // the gap): nothing is published, and the log is read whole.
            if r.stats[StreamId::Imu].gap_warning(stream::IMU).is_some() {
                return Ok(Outcome::Discard(Err(InMemory::ImuGap)));
            }
            Ok(Outcome::Publish(Ok((r, checked))))
        })
    });
    if st.fell_back() {
        return fuse_log_in_memory(log_path, out_dir, s);
    }
    let (r, checked) = match written?.into_inner() {
        Ok(pass) => pass,
        // Nothing was published.
        Err(InMemory::TooFewImuSamples | InMemory::ImuGap) => {
            return fuse_log_in_memory(log_path, out_dir, s)
        }
    };
    let (mut warnings, lo, hi) = checked;
    if r.stats[StreamId::Gps].n == 0 {
        est_warnings.insert(0, crate::estimator::NO_GPS_WARNING.to_string());
    }
    warnings.extend(est_warnings);
    crate::estimator::push_dynamics_warnings(&mut warnings, r.repairs, r.rejected_steps);
    let mut estimated = Estimated::of_run(cfg, &fits, &r.last, r.nav_scale, r.nav_rate);
    if r.stats[StreamId::Gps].n == 0 {
        estimated.wheel_scale = None;
    }
    let mut summary = Summary {
        log: log_path.display().to_string(),
        duration_s: if lo <= hi { hi - lo } else { 0.0 },
        samples: r
            .stats
            .iter()
            .filter(|(_, st)| st.n > 0)
            .map(|(k, st)| (k.name().to_string(), st.n))
            .collect(),
        rates_hz: r
            .stats
            .iter()
            .filter_map(|(k, st)| {
                st.rate_hz()
                    .map(|x| (k.name().to_string(), (x * 1000.0).round() / 1000.0))
            })
            .collect(),
        filter: crate::estimator::filter_name(cfg),
        vehicle: s.vehicle.name.clone(),
        config: cfg.clone(),
        runtime_s: 0.0,
        warnings,
        rejected_fixes: r.rejected.len(),
        rejected_fix_times_s: r.rejected.iter().map(|f| f.1).collect(),
        estimated,
        gps_latency_applied_s: latency,
        nis_mean: r
            .nis
            .into_iter()
            .map(|(k, (s, n))| (k, s / n.max(1) as f64))
            .collect(),
        cep: None,
        cep_raw_gps: None,
        pipeline: Some(pipeline),
        input_checks: None,
        repair: None,
        output_point: crate::mounting::PointsUsed::new(s.output_point, &s.vehicle.mounting),
        version: env!("CARGO_PKG_VERSION").to_string(),
        run: Default::default(),
    };
    // The raw fixes (for the accuracy of the raw GPS and the track check).
    let mut log = Log::default();
    {
        if is_mcap {
            let decode = PerStream::from_fn(|k| k == StreamId::Gps);
            let m = Rc::new(RefCell::new(McapStreams::open(
                log_path, &s.read, decode, counts,
            )?));
            let mut g = McapStream::<GpsFix>::new(m);
            while let Some(x) = g.next()? {
                log.gps.push(x);
            }
        } else if let Some(mut g) = crate::io::csv::open_gps_stream(log_path, &s.read)? {
            let mut prev = f64::NEG_INFINITY;
            while let Some(x) = g.next()? {
                if x.t != prev {
                    log.gps.push(x);
                }
                prev = x.t;
            }
        }
    }
    if let Some(reference) = &reference {
        // Not streamed: the rows are read back.
        let rows = crate::io::estimates::read_estimates_csv(&est_path)?;
        let (c, raw) = score(&reference.samples, &rows, frame.heading0(), &log)?;
        summary.warnings.extend(reference.warnings.iter().cloned());
        summary.cep = Some(c);
        summary.cep_raw_gps = raw;
    }
    let track = track_fit_of_file(&est_path, &log.gps, latency, &cfg.gps)?;
    add_checks(&mut summary, input, &track, cfg);
    stamp_provenance(
        &mut summary,
        log_path,
        out_dir,
        s,
        (lo <= hi).then_some((lo, hi)),
    );
    summary.runtime_s = start.elapsed().as_secs_f64();
    write_json(&out(files::SUMMARY_JSON), &summary, s.force)?;
    Ok(summary)
}
