//! The streaming `fuse` ([`fuse_stream`]): the forward path in memory that
//! does not grow with the log, with its checks and the fall back to the
//! in-memory path.
use crate::pipeline::{
    add_checks, files, fuse_log_in_memory, input_checks, reference_file, score, shift_reference,
    stamp_provenance, track_fit_of_file, write_json, FuseSettings, Summary, INNOVATIONS_HEADER,
    LATENCY_PREFIX_S,
};
use std::io::Write;
use std::path::Path;
use std::time::Instant;

use std::cell::RefCell;
use std::rc::Rc;

use crate::error::{Error, Result};
use crate::estimator::SensorErrors;
use crate::io::mcap::read::{McapStream, McapStreams};
use crate::io::output::{check_writable, write_atomic_or_discard, Outcome};
use crate::log::{stream, GpsFix, Log, PerStream, StreamId};

mod pass;
mod sources;

use pass::*;
use sources::*;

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
    /// The run disagrees with its fixes (`repair::Symptoms::failing`) and
    /// `gps.auto_repair` is on: the self-repair scores its variants on the
    /// log in memory.
    SelfRepair,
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
        files::SENSOR_ERRORS_CSV,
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
    // No steering messages (or no steering.csv): the in-memory path runs
    // without the tyre model (estimator::no_steering).
    let no_steering_csv = !is_mcap
        && !log_path
            .join(s.read.mapping.file(crate::log::stream::STEERING))
            .is_file();
    if no_steering_csv || counts.is_some_and(|c| c[StreamId::Steering] == 0) {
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
            let (fits, warnings) = crate::estimator::estimate_latency(prefix, &s.vehicle, cfg)?;
            est_warnings.extend(warnings);
            pipeline.push_str(&format!(
                "; GPS latency estimated on the first {LATENCY_PREFIX_S} s of the log"
            ));
            (fits.fixes.map_or(0.0, |f| f.latency_s), fits)
        }
    };
    // A course and speed later than the positions (a phone's, by a second)
    // are measurements of another time than their fix's: the streamed pass
    // applies a fix's course, speed and position together, so such a log
    // is fused in memory, where the dynamics UKF reads them at their own
    // delay.
    if crate::estimator::velocity_latency(cfg, &fits, latency) != latency {
        return fuse_log_in_memory(log_path, out_dir, s);
    }
    let scan = match first_scan {
        Some(g) => g,
        None => scan_gps(log_path, s)?,
    };
    let ((lat0, lon0, h0), heading0, first_fix, has_course) = match scan {
        Some((o, h, f, c)) => (o, h, Some(f), c),
        None => (crate::estimator::preprocess::UNANCHORED, None, None, false),
    };
    let (heading0, heading0_sd) = (heading0.map(|h| h.0), heading0.and_then(|h| h.1));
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
            let mut plan = crate::estimator::speed_scale_plan(
                cfg,
                first_fix.is_some_and(|g| g.speed.is_some()),
            );
            crate::estimator::widen_heading_prior(&mut plan.dynamics, heading0_sd);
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
            // The self-repair re-runs the log: the in-memory path does it,
            // so that a streamed run is the in-memory run whenever it fires.
            let rejected = r.rejected.len();
            if cfg.gps.auto_repair && r.symptoms.symptoms(rejected).is_some_and(|x| x.failing()) {
                return Ok(Outcome::Discard(Err(InMemory::SelfRepair)));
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
        Err(InMemory::TooFewImuSamples | InMemory::ImuGap | InMemory::SelfRepair) => {
            return fuse_log_in_memory(log_path, out_dir, s)
        }
    };
    let (mut warnings, lo, hi) = checked;
    if r.stats[StreamId::Gps].n == 0 {
        est_warnings.insert(0, crate::estimator::NO_GPS_WARNING.to_string());
    }
    warnings.extend(est_warnings);
    crate::estimator::push_dynamics_warnings(&mut warnings, r.repairs, r.rejected_steps);
    let estimated = SensorErrors::of_run(&fits, r.sensor_errors.last());
    crate::io::sensor_errors::write_sensor_errors_csv(
        &out(files::SENSOR_ERRORS_CSV),
        &r.sensor_errors,
        s.force,
    )?;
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
    // Its symptoms passed (or the self-repair is off): it ran as configured.
    add_checks(&mut summary, input, &track, None, cfg);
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
