//! The in-memory `fuse`: the whole log read, estimated (smoothed by
//! default) and written.
use crate::pipeline::{
    add_checks, crop_log, files, input_checks, reference_file, run_reference, score, score_track,
    stamp_provenance, summarize, write_innovations, write_json, FuseSettings, LogFacts, Summary,
};
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use crate::error::{Error, Result};
use crate::io::output::check_writable;
use crate::log::{ImuLean, ImuReading, ImuSample, Log};
use crate::metrics::cep::{ScoredRow, SpilledTrack};
use crate::sanity::TrackFitWalk;
use crate::trajectory::StateRow;

/// Rows handed back at a time when they are cut to their scored fields.
const ROWS_BLOCK: usize = 1 << 16;

/// The in-memory `fuse`: reads the whole log, estimates, writes the outputs.
/// `score` adds the accuracy blocks when a reference is given.
pub fn fuse_log_in_memory(log_path: &Path, out_dir: &Path, s: &FuseSettings) -> Result<Summary> {
    let start = Instant::now();
    let out = |name: &str| out_dir.join(name);
    // Refuse early, before any work, if an output exists.
    let mut planned = vec![
        files::ESTIMATES_CSV,
        files::INNOVATIONS_CSV,
        files::SENSOR_ERRORS_CSV,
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
    // An IMU at the CoG in body axes is read lean: nothing past the checks
    // reads its roll and pitch rates.
    let read = if s.vehicle.mounting.imu_at_cog() {
        read_prepared::<ImuLean>(log_path, s, file_reference)?
    } else {
        read_prepared::<ImuSample>(log_path, s, file_reference)?
    };
    let ReadLog {
        log,
        facts,
        input,
        prep,
        spilled_truth,
        mut reference,
        mut ref_warnings,
    } = read;
    let mut est = crate::estimator::estimate_prepared(&log, prep, &s.vehicle, &s.config)?;
    // The rows are at the CoG; each reader moves them to its point: the
    // output point for the outputs and the checks, the reference's for the
    // accuracy.
    let points = crate::mounting::PointsUsed::new(s.output_point, &s.vehicle.mounting);
    let (at_output, at_reference) = (points.estimates_position_m, points.accuracy_position_m);
    let frame = est.frame;
    let at = move |r: &StateRow, p| crate::estimator::mounting::row_at(r, &frame, p);
    std::fs::create_dir_all(out_dir).map_err(|e| Error::io(out_dir, e))?;
    crate::io::estimates::write_estimates_csv_from(&out(files::ESTIMATES_CSV), s.force, |emit| {
        est.for_each_row(|r| emit(&at(r, at_output)))
    })?;
    write_innovations(&out(files::INNOVATIONS_CSV), &est, s.force)?;
    crate::io::sensor_errors::write_sensor_errors_csv(
        &out(files::SENSOR_ERRORS_CSV),
        &est.sensor_errors,
        s.force,
    )?;
    // The other formats take the rows whole: held ones as they are, at the
    // CoG; else a copy at the output point (a long log's, read back).
    let f = &s.formats;
    let output_rows: std::borrow::Cow<[StateRow]> = if !(f.tum || f.geojson || f.kml || f.mcap) {
        std::borrow::Cow::Borrowed(&[])
    } else if est.spilled_rows.is_none() && at_output == [0.0; 3] {
        std::borrow::Cow::Borrowed(&est.rows)
    } else {
        let mut rows = Vec::with_capacity(est.row_count());
        est.for_each_row(|r| {
            rows.push(at(r, at_output));
            Ok(())
        })?;
        std::borrow::Cow::Owned(rows)
    };
    write_other_formats(&output_rows, &est, &log, &reference, log_path, out_dir, s)?;
    drop(output_rows);
    // The checks read the track at the output point with the fixes' σ the
    // estimate was made with (the self-repair's, when it re-ran), and the
    // configured ones beside: one walk over the rows for both.
    let ran = est.ran_config.as_deref().unwrap_or(&s.config).clone();
    let configured_differs = !crate::sanity::same_sigma(&ran.gps, &s.config.gps);
    let mut fit = TrackFitWalk::new(&log.gps, est.gps_latency_s, &ran.gps);
    let mut fit_configured =
        configured_differs.then(|| TrackFitWalk::new(&log.gps, est.gps_latency_s, &s.config.gps));
    est.for_each_row(|r| {
        let r = at(r, at_output);
        fit.row(&r);
        if let Some(w) = &mut fit_configured {
            w.row(&r);
        }
        Ok(())
    })?;
    let (track, configured) = (fit.fit, fit_configured.map(|w| w.fit));
    // Past the writers and the checks the rows are read only to be scored:
    // of held rows only their scored fields are kept (9 of 16 numbers), the
    // rows handed back block by block as they are taken, before the
    // reference is read back and scored; spilled rows are scored from their
    // file.
    let scores = reference.is_some() || spilled_truth.is_some();
    let scored = if !scores || est.spilled_rows.is_some() {
        Vec::new()
    } else if at_reference == [0.0; 3] {
        ScoredRow::of_rows(std::mem::take(&mut est.rows), ROWS_BLOCK)
    } else {
        let rows = std::mem::take(&mut est.rows);
        rows.iter()
            .map(|r| ScoredRow::of(&at(r, at_reference)))
            .collect()
    };
    est.rows = Vec::new();
    if let Some(own) = spilled_truth {
        reference = run_reference(s, log_path, None, own.load()?, &mut ref_warnings);
    }
    let mut summary = summarize(&log, &facts, &est, 0.0, &s.vehicle, &s.config);
    summary.output_point = points;
    summary.warnings.extend(ref_warnings);
    if let Some(reference) = &reference {
        let h0 = est.frame.heading0();
        let (c, raw) = match &est.spilled_rows {
            Some(rows) => {
                let track = SpilledTrack::new(rows, h0, |r| at(r, at_reference))?;
                let scores = score_track(&reference.samples, &track, &log);
                track.finish()?;
                scores?
            }
            None => score(&reference.samples, &scored, h0, &log)?,
        };
        summary.warnings.extend(reference.warnings.iter().cloned());
        summary.cep = Some(c);
        summary.cep_raw_gps = raw;
    }
    add_checks(&mut summary, input, &track, configured.as_ref(), &ran);
    stamp_provenance(&mut summary, log_path, out_dir, s, facts.span);
    summary.runtime_s = start.elapsed().as_secs_f64();
    write_json(&out(files::SUMMARY_JSON), &summary, s.force)?;
    Ok(summary)
}

/// A log read, checked and pre-processed for the in-memory `fuse`: what
/// the passes, the writers and the score read of it.
struct ReadLog {
    /// The log's fixes and the notes of its reading; its sensor streams freed.
    log: Log,
    /// Its streams' counts, rates and span, taken before they were freed.
    facts: LogFacts,
    /// The input checks' findings.
    input: crate::sanity::InputFindings,
    /// The pre-processed streams.
    prep: Arc<crate::estimator::preprocess::Prepared>,
    /// A long log's own reference, waiting in a temporary file to be scored.
    spilled_truth: Option<score::SpilledReference>,
    /// The run's reference (`--truth`, or the log's own when not spilled).
    reference: Option<crate::io::reference::Reference>,
    /// The reference's reading warnings.
    ref_warnings: Vec<String>,
}

/// Reads `log_path` with its IMU samples as `I`s, crops it (`--start`,
/// `--end`), checks it and pre-processes it, each sensor stream freed
/// once pre-processed; places the run's reference (`file_reference`, or
/// the log's own).
fn read_prepared<I: ImuReading>(
    log_path: &Path,
    s: &FuseSettings,
    file_reference: Option<crate::io::reference::Reference>,
) -> Result<ReadLog> {
    let mut log = crate::io::read_log_as::<I>(log_path, &s.read)?;
    crop_log(&mut log, s.start_s, s.end_s)?;
    let mut ref_warnings = Vec::new();
    // With `--truth auto` the reference is the log's own, moved out of the
    // log once the log is pre-processed (below) rather than copied beside it
    // while every raw stream is held.
    let mut reference = if s.truth_auto {
        None
    } else {
        run_reference(s, log_path, file_reference, Vec::new(), &mut ref_warnings)
    };
    if log.gps.is_empty() && log.truth.is_empty() {
        // Without fixes, dead reckoning starts at the reference's point.
        if let Some(r) = &reference {
            log.truth.clone_from(&r.samples);
        }
    }
    let facts = LogFacts::of(&log);
    // On a long log (one whose pre-processed streams spill) the log's own
    // reference waits in a temporary file from here to its scoring, so that
    // it is held neither beside the raw streams nor beside the passes.
    let waiting = s.truth_auto
        && !s.formats.tum
        && !log.gps.is_empty()
        && !log.truth.is_empty()
        && s.config.spill.spills(log.imu.len());
    let spilled_truth = if waiting {
        Some(score::SpilledReference::new(std::mem::take(
            &mut log.truth,
        ))?)
    } else {
        None
    };
    if !s.truth_auto && !log.gps.is_empty() {
        // Nothing reads the log's own reference past its counts (taken
        // above) when the run does not score against it and has fixes to
        // start from: it is freed before the raw streams are checked and
        // pre-processed.
        log.truth = Vec::new();
    }
    let input = input_checks(&log, log_path, s)?;
    // Past pre-processing the estimator and the writers read only the
    // log's fixes: its other streams are freed before the passes, the IMU,
    // wheel and steering streams each as soon as it is pre-processed.
    let prep = crate::estimator::prepare_releasing(&mut log, &s.vehicle, &s.config);
    if s.truth_auto && spilled_truth.is_none() {
        let own = std::mem::take(&mut log.truth);
        reference = run_reference(s, log_path, None, own, &mut ref_warnings);
    }
    log.release_sensor_streams();
    Ok(ReadLog {
        log: log.without_imu(),
        facts,
        input,
        prep,
        spilled_truth,
        reference,
        ref_warnings,
    })
}

/// `estimates.tum` (and the reference's), `.geojson`, `.kml` and `.mcap`,
/// those `s.formats` asks for, of the rows at the output point.
fn write_other_formats(
    rows: &[StateRow],
    est: &crate::estimator::EstimatorOutput,
    log: &crate::log::Log,
    reference: &Option<crate::io::reference::Reference>,
    log_path: &Path,
    out_dir: &Path,
    s: &FuseSettings,
) -> Result<()> {
    let out = |name: &str| out_dir.join(name);
    if s.formats.tum {
        crate::io::tum::write_tum(&out(files::ESTIMATES_TUM), rows, &est.frame, s.force)?;
        if let Some(reference) = reference {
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
            rows,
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
            rows,
            &log.gps,
            log.unix_offset_ns,
            s.force,
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::ReadOptions;

    /// A log read lean is the log read whole but for the IMU's roll and
    /// pitch rates: the same other streams and notes, the same IMU samples
    /// otherwise, the same input checks and the same pre-processed
    /// streams, on CSV directories and MCAP files (JSON and ROS 2 CDR).
    #[test]
    fn a_log_read_lean_checks_and_prepares_as_read_whole() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let vehicle = crate::vehicle::Vehicle::rav4();
        let cfg = crate::config::Config::default();
        for log in [
            "sample-logs/slalom",
            "sample-logs/comma2k19-rav4",
            "sample-logs/comma2k19-rav4.mcap",
            "tests/fixtures/mcap/rav4-10s-ros2.mcap",
        ] {
            let path = root.join(log);
            let opts = ReadOptions::default();
            let mut whole = crate::io::read_log(&path, &opts).expect(log);
            let mut lean = crate::io::read_log_as::<ImuLean>(&path, &opts).expect(log);
            assert!(whole.imu.len() > 100, "{log}");
            let as_lean: Vec<ImuLean> = whole.imu.iter().map(|&s| ImuLean::from(s)).collect();
            let bits = |v: &[ImuLean]| -> Vec<[u64; 5]> {
                v.iter()
                    .map(|s| [s.t, s.ax, s.ay, s.az, s.gz].map(f64::to_bits))
                    .collect()
            };
            assert_eq!(bits(&lean.imu), bits(&as_lean), "{log}");
            let check = |l: &crate::sanity::InputFindings| format!("{l:?}");
            assert_eq!(
                check(&crate::sanity::check_inputs(&lean, &vehicle, &cfg)),
                check(&crate::sanity::check_inputs(&whole, &vehicle, &cfg)),
                "{log}"
            );
            assert_eq!(LogFacts::of(&lean), LogFacts::of(&whole), "{log}");
            let p_lean = crate::estimator::prepare_releasing(&mut lean, &vehicle, &cfg);
            let p_whole = crate::estimator::prepare_releasing(&mut whole, &vehicle, &cfg);
            assert_eq!(format!("{p_lean:?}"), format!("{p_whole:?}"), "{log}");
            assert_eq!(
                lean.without_imu::<ImuSample>(),
                whole.without_imu(),
                "{log}"
            );
        }
    }
}
