//! The in-memory `fuse`: the whole log read, estimated (smoothed by
//! default) and written.
use crate::pipeline::{
    add_checks, crop_log, files, input_checks, reference_file, run_reference, score, score_track,
    stamp_provenance, summarize, write_innovations, write_json, FuseSettings, LogFacts, Summary,
};
use std::path::Path;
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
    let mut est = crate::estimator::estimate_streams(&log, prep, &s.vehicle, &s.config)?;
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
    /// The pre-processed streams, held or in temporary files.
    prep: crate::estimator::Streams,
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
    read_prepared_as::<I>(log_path, s, file_reference, true)
}

/// [`read_prepared`]; `apart`: whether a CSV log's IMU at the CoG may be
/// read apart ([`super::apart`]), else the log is read whole.
fn read_prepared_as<I: ImuReading>(
    log_path: &Path,
    s: &FuseSettings,
    file_reference: Option<crate::io::reference::Reference>,
    apart: bool,
) -> Result<ReadLog> {
    // A CSV log's IMU at the CoG is read apart, a row at a time (never held
    // whole); else, or when that reading leaves it to this one, the log is
    // read whole.
    let apart = if apart && !I::ROLL_PITCH_RATES && log_path.is_dir() {
        super::apart::read(log_path, s)?
    } else {
        None
    };
    let imu_len = apart.as_ref().map(|p| p.len());
    // On a long log (one whose pre-processed streams spill) the log's own
    // reference waits in a temporary file from its reading to its scoring,
    // so that it is held neither beside the raw streams nor beside the
    // passes (read apart with the IMU; else moved there once read).
    let reference_waits =
        |imu_len: usize| s.truth_auto && !s.formats.tum && s.config.spill.spills(imu_len);
    let truth_apart = match imu_len {
        Some(n) if reference_waits(n) => super::apart::read_truth(log_path, s)?,
        _ => None,
    };
    let mut log = match &apart {
        Some(imu) => {
            let streams = crate::io::csv::Apart {
                imu: imu.read.clone(),
                truth: truth_apart.as_ref().map(|t| t.read.clone()),
            };
            crate::io::csv::read_log_dir_apart::<I>(log_path, &s.read, &streams)?
        }
        None => crate::io::read_log_as::<I>(log_path, &s.read)?,
    };
    match &apart {
        Some(_) => super::crop_streams(&mut log, s.start_s, s.end_s),
        None => crop_log(&mut log, s.start_s, s.end_s)?,
    }
    let imu_len = imu_len.unwrap_or(log.imu.len());
    // Without fixes the reference is read (dead reckoning may start at
    // it), as in the whole reading.
    let truth_apart = match truth_apart {
        Some(t) if log.gps.is_empty() => {
            log.truth = t.spilled.load()?;
            None
        }
        t => t,
    };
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
    let mut facts = LogFacts::of(&log);
    if let Some(imu) = &apart {
        imu.add_facts(&mut facts);
    }
    if let Some(t) = &truth_apart {
        t.add_facts(&mut facts);
    }
    let waiting = reference_waits(imu_len) && !log.gps.is_empty() && !log.truth.is_empty();
    let spilled_truth = match truth_apart {
        Some(t) => Some(t.spilled),
        None if waiting => Some(score::SpilledReference::new(std::mem::take(
            &mut log.truth,
        ))?),
        None => None,
    };
    if !s.truth_auto && !log.gps.is_empty() {
        // Nothing reads the log's own reference past its counts (taken
        // above) when the run does not score against it and has fixes to
        // start from: it is freed before the raw streams are checked and
        // pre-processed.
        log.truth = Vec::new();
    }
    // Past pre-processing the estimator and the writers read only the
    // log's fixes: its other streams are freed before the passes, the IMU,
    // wheel and steering streams each as soon as it is pre-processed.
    let (input, prep) = match apart {
        Some(imu) => {
            let cfg = &s.config;
            let (summary, imu) = imu.prepare(&log, cfg.road.bank_rad, cfg.spill)?;
            let input = super::input_checks_with(&log, &summary, log_path, s)?;
            let rest = crate::estimator::prepare_releasing(&mut log, &s.vehicle, cfg);
            let streams = crate::estimator::Streams::of_parts(rest, imu, &cfg.spill)?;
            (input, streams)
        }
        None => {
            let input = input_checks(&log, log_path, s)?;
            let prep = crate::estimator::prepare_releasing(&mut log, &s.vehicle, &s.config);
            (
                input,
                crate::estimator::Streams::for_log(prep, &s.config.spill)?,
            )
        }
    };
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

    fn fuse_settings(spill: crate::spill::SpillPolicy) -> FuseSettings {
        let config = crate::config::Config {
            spill,
            ..Default::default()
        };
        FuseSettings {
            truth_auto: true,
            force: true,
            ..FuseSettings::new(config, crate::vehicle::Vehicle::rav4())
        }
    }

    /// Everything a [`ReadLog`] holds, its streams read back (held or
    /// spilled) as bit patterns.
    fn contents(r: ReadLog) -> String {
        let s = &r.prep;
        let mut c = s.cursors();
        let imu: Vec<[u64; 3]> = std::iter::from_fn(|| c.imu.take())
            .map(|x| [x.t, x.ay, x.gz].map(f64::to_bits))
            .collect();
        let wheels: Vec<u64> = std::iter::from_fn(|| c.wheels.take())
            .flat_map(|w| [w.t, w.v[0], w.v[1], w.v[2], w.v[3]].map(f64::to_bits))
            .collect();
        let steer: Vec<u64> = std::iter::from_fn(|| c.steer.take())
            .flat_map(|w| [w.t, w.delta[0], w.delta[3]].map(f64::to_bits))
            .collect();
        assert!(c.failed().is_none());
        let truth: Option<Vec<String>> = r.spilled_truth.map(|t| {
            let samples = t.load().expect("reference read back");
            samples.iter().map(|x| format!("{x:?}")).collect()
        });
        format!(
            "{:?}\n{:?}\n{:?}\n{:?}\n{:?} {:?}\n{imu:?}\n{wheels:?}\n{steer:?}\n{:?} {truth:?}\n{:?}",
            r.log,
            r.facts,
            r.input,
            s.head(),
            s.firsts(),
            (s.imu_len(), s.wheels_len(), s.steer_len()),
            r.reference.as_ref().map(|x| x.samples.len()),
            r.ref_warnings,
        )
    }

    /// A CSV log's IMU read apart, a row at a time, gives the run what the
    /// whole reading gives it, bit for bit: the log's other streams,
    /// notes and warnings, its facts, the input checks, the pre-processed
    /// streams (held, and spilled) and the reference (on a log that spills
    /// read apart too, into the file it waits in); with a crop, bad rows
    /// skipped and a repeated stamp. A log with a gap in its IMU, or an
    /// error in it, is left to the whole reading.
    #[test]
    fn an_imu_read_apart_reads_as_the_whole_log() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let edited = tempfile::tempdir().expect("tempdir");
        for f in std::fs::read_dir(root.join("sample-logs/slalom")).expect("slalom") {
            let f = f.expect("entry").path();
            std::fs::copy(&f, edited.path().join(f.file_name().expect("name"))).expect("copy");
        }
        // A repeated stamp and a bad row in imu.csv.
        let imu_path = edited.path().join("imu.csv");
        let text = std::fs::read_to_string(&imu_path).expect("imu.csv");
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        let repeat = lines[500].clone();
        lines.insert(501, repeat);
        lines.insert(800, "12.5,not-a-number,0,9.8,0,0,0".into());
        std::fs::write(&imu_path, lines.join("\n") + "\n").expect("write");
        let never = crate::spill::SpillPolicy { above_steps: None };
        let always = crate::spill::SpillPolicy {
            above_steps: Some(0),
        };
        let mut cases = Vec::new();
        for log in ["slalom", "straight-uturn", "comma2k19-rav4"] {
            let path = root.join("sample-logs").join(log);
            cases.push((path.clone(), fuse_settings(never)));
            cases.push((path, fuse_settings(always)));
        }
        for policy in [never, always] {
            let mut cropped = fuse_settings(policy);
            (cropped.start_s, cropped.end_s) = (Some(5.0), Some(20.0));
            cases.push((root.join("sample-logs/slalom"), cropped));
        }
        let mut skipping = fuse_settings(always);
        skipping.read.skip_bad_rows = true;
        cases.push((edited.path().to_path_buf(), skipping));
        for (path, s) in &cases {
            let pass = crate::pipeline::apart::read(path, s).expect("read");
            assert!(pass.is_some(), "{} is read apart", path.display());
            let apart = read_prepared_as::<ImuLean>(path, s, None, true).expect("apart");
            let whole = read_prepared_as::<ImuLean>(path, s, None, false).expect("whole");
            assert_eq!(apart.prep.is_spilled(), whole.prep.is_spilled());
            assert_eq!(contents(apart), contents(whole), "{}", path.display());
        }
        // Left to the whole reading: a gap of 2 s in the IMU, and the bad row
        // without skip_bad_rows (the whole reading's error; a stamp that is
        // not a number is such a row).
        let gap: Vec<String> = lines
            .iter()
            .enumerate()
            .filter(|(i, _)| !(1000..1200).contains(i))
            .map(|(_, l)| l.clone())
            .collect();
        std::fs::write(&imu_path, gap.join("\n") + "\n").expect("write");
        let mut s = fuse_settings(never);
        s.read.skip_bad_rows = true;
        assert!(crate::pipeline::apart::read(edited.path(), &s)
            .expect("read")
            .is_none());
        s.read.skip_bad_rows = false;
        std::fs::write(&imu_path, lines.join("\n") + "\n").expect("write");
        assert!(crate::pipeline::apart::read(edited.path(), &s)
            .expect("read")
            .is_none());
    }
}
