//! The streaming forward path of `fuse` (`run::fuse_stream`, used for
//! `--no-smooth` on a CSV directory or an MCAP file) against the in-memory
//! path: the same rows, innovations and summary on the sample logs (CSV,
//! and MCAP: JSON and ROS 2 CDR, zstd, lz4 and uncompressed, out of order
//! within and beyond the reorder window), the same errors for a bad row or
//! message, and no `estimates.csv` left by a run that fails mid-stream.
use std::path::{Path, PathBuf};

use rcv_est::config::Config;
use rcv_est::io::ReadOptions;
use rcv_est::pipeline::{fuse_log_with, FuseSettings, Pipeline, Summary};
use rcv_est::vehicle::Vehicle;

use crate::common::sample;

fn settings(vehicle: &str, latency: Option<f64>, skip: bool) -> FuseSettings {
    let mut config = Config {
        smooth: false,
        ..Default::default()
    };
    config.gps.latency_s = latency;
    // Compared as configured: a streamed run that needs the self-repair
    // goes to the in-memory path (tested on its own below).
    config.gps.auto_repair = false;
    FuseSettings {
        read: ReadOptions {
            skip_bad_rows: skip,
            ..Default::default()
        },
        force: true,
        ..FuseSettings::new(config, Vehicle::by_name_or_file(vehicle).unwrap())
    }
}

/// Runs both pipelines on `log`; returns (in-memory, streamed) summaries
/// and checks that the two output folders hold the same bytes.
fn both(log: &Path, s: &FuseSettings) -> (Summary, Summary) {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let sa = fuse_log_with(log, a.path(), s, Pipeline::InMemory).unwrap();
    let sb = fuse_log_with(log, b.path(), s, Pipeline::Auto).unwrap();
    for f in ["estimates.csv", "innovations.csv", "sensor_errors.csv"] {
        let x = std::fs::read(a.path().join(f)).unwrap();
        let y = std::fs::read(b.path().join(f)).unwrap();
        assert!(x.len() > 100, "{f} is almost empty");
        assert!(
            x == y,
            "{}: {f} differs between the pipelines",
            log.display()
        );
    }
    assert!(sa.pipeline.is_none());
    assert!(sb.pipeline.as_deref().unwrap().contains("streaming"));
    assert_eq!(sa.warnings, sb.warnings);
    assert_eq!(sa.samples, sb.samples);
    assert_eq!(sa.rates_hz, sb.rates_hz);
    assert_eq!(sa.rejected_fix_times_s, sb.rejected_fix_times_s);
    assert_eq!(sa.nis_mean, sb.nis_mean);
    assert_eq!(sa.duration_s, sb.duration_s);
    assert_eq!(sa.estimated, sb.estimated);
    assert_eq!(sa.gps_latency_applied_s, sb.gps_latency_applied_s);
    // Both pipelines name the same log and the same fused span.
    assert_eq!(sa.log, sb.log);
    assert!(std::path::Path::new(&sa.log).is_absolute());
    assert_eq!(sa.run.log_span_s, sb.run.log_span_s);
    assert!(sa.run.log_span_s.is_some());
    (sa, sb)
}

#[test]
fn streamed_forward_output_is_byte_identical_on_the_simulated_samples() {
    for log in ["straight-uturn", "slalom", "circle"] {
        both(&sample(log), &settings("rcv", Some(0.1), false));
    }
}

/// A slow log (below `min_speed_m_s`, so no course is used) starting at
/// standstill, whose `hacc` understates the fixes' error: the initial
/// heading from the fixes' displacement (standing fixes skipped, their
/// scatter measured) is found by both pipelines alike. (Without
/// `steering.csv` the log would not stream.)
#[test]
fn streamed_forward_output_is_byte_identical_with_a_heading_from_displacement() {
    let d = tempfile::tempdir().unwrap();
    let log = d.path().join("log");
    crate::common::rcv_est()
        .args(["-q", "simulate", "--scenario", "slalom", "--seed", "2"])
        .args(["--duration", "300", "--cruise-speed", "2", "--single-speed"])
        .args(["--gps-rate", "2.5", "--hacc-scale", "0.4", "-o"])
        .arg(&log)
        .assert()
        .success();
    both(&log, &settings("rcv", Some(0.0), false));
}

#[test]
fn streamed_forward_output_is_byte_identical_on_the_rav4_log() {
    let log = sample("comma2k19-rav4");
    both(&log, &settings("rav4", Some(0.05), false));
    // The 60 s log lies inside the latency prefix: the same estimate.
    let (_, sb) = both(&log, &settings("rav4", None, false));
    assert!(sb.pipeline.unwrap().contains("first 300 s"));
}

#[test]
fn the_thesis_method_streams_identically() {
    let mut s = settings("rcv", Some(0.0), false);
    s.config.method = rcv_est::config::Method::Thesis;
    both(&sample("slalom"), &s);
}

/// A copy of a sample log with `edit` applied to the lines of one file.
fn edited(log: &str, file: &str, edit: impl Fn(Vec<String>) -> Vec<String>) -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    for e in std::fs::read_dir(sample(log)).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "csv") {
            std::fs::copy(&p, d.path().join(p.file_name().unwrap())).unwrap();
        }
    }
    let p = d.path().join(file);
    let text = std::fs::read_to_string(&p).unwrap();
    let lines = edit(text.lines().map(String::from).collect());
    std::fs::write(&p, lines.join("\n") + "\n").unwrap();
    d
}

/// Fuses `log` (forward, latency 0) both ways, expecting both to fail with
/// the same message; returns it and the streamed run's output folder.
fn both_fail(log: &Path) -> (String, tempfile::TempDir) {
    let s = settings("rcv", Some(0.0), false);
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let ea = fuse_log_with(log, a.path(), &s, Pipeline::InMemory).unwrap_err();
    let eb = fuse_log_with(log, b.path(), &s, Pipeline::Auto).unwrap_err();
    assert_eq!(ea.to_string(), eb.to_string());
    (eb.to_string(), b)
}

#[test]
fn a_bad_row_is_the_same_error_and_leaves_no_estimates() {
    // Line 3001 of imu.csv (30 s into the log, after rows were written).
    let log = edited("straight-uturn", "imu.csv", |mut l| {
        l[3000] = l[3000].replacen(',', ",x", 1);
        l
    });
    let (eb, b) = both_fail(log.path());
    assert!(eb.contains("imu.csv") && eb.contains("3001"), "{eb}");
    // Nothing left behind: no final file, no temporary one.
    let left: Vec<_> = std::fs::read_dir(b.path()).unwrap().collect();
    assert!(left.is_empty(), "{left:?}");
    // With --skip-bad-rows both skip it, with the same warning and output.
    let (_, sb) = both(log.path(), &settings("rcv", Some(0.0), true));
    assert!(sb.warnings.iter().any(|w| w.contains("skipped 1 bad row")));
}

#[test]
fn time_going_backwards_is_the_same_error() {
    let log = edited("slalom", "wheels.csv", |mut l| {
        l.swap(500, 501);
        l
    });
    let (_, b) = both_fail(log.path());
    assert!(!b.path().join("estimates.csv").exists());
}

#[test]
fn repeated_stamps_and_gaps_are_handled_as_in_memory() {
    // Two exact repeats in the wheels, and 200 wheel rows (6 s) removed (a gap).
    let log = edited("circle", "wheels.csv", |mut l| {
        let r = l[200].clone();
        l.insert(200, r);
        let r = l[900].clone();
        l.insert(900, r);
        l.drain(1000..1200);
        l
    });
    let (_, sb) = both(log.path(), &settings("rcv", Some(0.0), false));
    assert!(sb
        .warnings
        .iter()
        .any(|w| w.contains("dropped 2 sample(s)")));
    assert!(sb
        .warnings
        .iter()
        .any(|w| w.starts_with("wheels: 1 gap(s)")));
}

/// A gap in the IMU stream may hide a clock jump, whose repair needs the
/// samples after it: the streamed pass publishes nothing and the log is
/// fused in memory (same files, no `pipeline` field).
#[test]
fn an_imu_gap_sends_the_log_to_the_in_memory_path() {
    let log = edited("circle", "imu.csv", |l| {
        l.into_iter()
            .enumerate()
            .filter(|(i, _)| !(2000..2500).contains(i))
            .map(|(_, r)| r)
            .collect()
    });
    let s = settings("rcv", Some(0.0), false);
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let sa = fuse_log_with(log.path(), a.path(), &s, Pipeline::InMemory).unwrap();
    let sb = fuse_log_with(log.path(), b.path(), &s, Pipeline::Auto).unwrap();
    assert!(sb.pipeline.is_none(), "{:?}", sb.pipeline);
    assert_eq!(sa.warnings, sb.warnings);
    assert!(sb.warnings.iter().any(|w| w.starts_with("imu: 1 gap(s)")));
    same_outputs(a.path(), b.path());
}

/// With a reference, the accuracy is computed from `estimates.csv` read
/// back (6 decimals): the in-memory value within that rounding.
#[test]
fn the_accuracy_after_the_stream_matches_the_in_memory_one() {
    let log = sample("straight-uturn");
    let mut s = settings("rcv", Some(0.0), false);
    s.truth = Some(log.join("truth.csv"));
    let (sa, sb) = both(&log, &s);
    same_accuracy(&sa, &sb);
    assert_eq!(
        sa.cep_raw_gps.map(|c| c.cep_m),
        sb.cep_raw_gps.map(|c| c.cep_m)
    );
}

/// The files of `dir` (none when it does not exist).
/// The streamed accuracy (from `estimates.csv` read back, 6 decimals) is
/// the in-memory one within 1e-4 m in CEP and RMS.
fn same_accuracy(sa: &rcv_est::pipeline::Summary, sb: &rcv_est::pipeline::Summary) {
    let (ca, cb) = (sa.cep.as_ref().unwrap(), sb.cep.as_ref().unwrap());
    assert!(
        (ca.cep_m - cb.cep_m).abs() < 1e-4,
        "{} {}",
        ca.cep_m,
        cb.cep_m
    );
    assert!((ca.rms_m - cb.rms_m).abs() < 1e-4);
}

/// The two output folders hold the same estimates and innovations, byte
/// for byte, and the same files (no temporary file left in either).
fn same_outputs(a: &Path, b: &Path) {
    for f in ["estimates.csv", "innovations.csv"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f}"
        );
    }
    let (mut la, mut lb) = (listing(a), listing(b));
    la.sort();
    lb.sort();
    assert_eq!(la, lb, "no left-over temporary file");
}

fn listing(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default()
}

/// SIGTERM while the streamed rows are being written: exit 143, the
/// temporary files removed, nothing under a final name.
#[test]
fn an_interrupted_stream_leaves_no_estimates() {
    let d = tempfile::tempdir().unwrap();
    let log = d.path().join("long");
    crate::common::rcv_est()
        .args([
            "-q",
            "simulate",
            "--scenario",
            "circle",
            "--duration",
            "1800",
            "-o",
        ])
        .arg(&log)
        .assert()
        .success();
    let out = d.path().join("out");
    let mut child = std::process::Command::new(assert_cmd::cargo::cargo_bin("rcv-est"))
        .args(["-q", "fuse", "--no-smooth", "--gps-latency", "0"])
        .arg(&log)
        .arg("-o")
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until both temporary files exist (rows are being streamed).
    while listing(&out)
        .iter()
        .filter(|n| n.contains(".part-"))
        .count()
        < 2
    {
        if let Some(status) = child.try_wait().unwrap() {
            panic!("fuse ended ({status}) before the signal could be sent");
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    let kill = std::process::Command::new("kill")
        .arg("-TERM")
        .arg(child.id().to_string())
        .status()
        .unwrap();
    assert!(kill.success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(143));
    assert!(listing(&out).is_empty(), "{:?}", listing(&out));
}

/// Streams that do not overlap are found at the end of the pass: the same
/// error as in memory, and nothing published.
#[test]
fn streams_that_do_not_overlap_fail_without_output() {
    let log = edited("slalom", "gps.csv", |l| {
        // Shift every fix 10 000 s later.
        let mut out = vec![l[0].clone()];
        for line in &l[1..] {
            let (t, rest) = line.split_once(',').unwrap();
            let t: f64 = t.parse().unwrap();
            out.push(format!("{:.6},{rest}", t + 10_000.0));
        }
        out
    });
    let (eb, b) = both_fail(log.path());
    assert!(eb.contains("do not overlap"), "{eb}");
    assert!(listing(b.path()).is_empty(), "{:?}", listing(b.path()));
}

// ------------------------------------------------------------------ MCAP

/// A sample log (CSV) written as MCAP with `rcv_est::io::mcap::write_log`
/// (zstd chunks; IMU and GPS as ROS 2 CDR with `ros2`).
fn mcap_of(log: &str, ros2: bool) -> (tempfile::TempDir, PathBuf) {
    let d = tempfile::tempdir().unwrap();
    let l = rcv_est::io::csv::read_log_dir(&sample(log), &ReadOptions::default()).unwrap();
    let p = d.path().join(format!("{log}.mcap"));
    rcv_est::io::mcap::write_log(&l, &p, false, ros2).unwrap();
    (d, p)
}

/// The messages of an MCAP file, in file order.
fn messages(path: &Path) -> Vec<mcap::Message<'static>> {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            mcap::Message {
                channel: m.channel.clone(),
                sequence: m.sequence,
                log_time: m.log_time,
                publish_time: m.publish_time,
                data: std::borrow::Cow::Owned(m.data.into_owned()),
            }
        })
        .collect()
}

/// Writes `msgs` in this order to `path` (chunk compression `c`, small
/// chunks so that a log spans many).
fn write_messages(path: &Path, msgs: &[mcap::Message<'static>], c: Option<mcap::Compression>) {
    let f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = mcap::WriteOptions::new()
        .compression(c)
        .chunk_size(Some(64 * 1024))
        .create(f)
        .unwrap();
    for m in msgs {
        w.write(m).unwrap();
    }
    w.finish().unwrap();
}

/// Index of the `n`-th message (0-based) on `topic`.
fn nth_on(msgs: &[mcap::Message<'static>], topic: &str, n: usize) -> usize {
    msgs.iter()
        .enumerate()
        .filter(|(_, m)| m.channel.topic == topic)
        .nth(n)
        .unwrap()
        .0
}

#[test]
fn streamed_mcap_output_is_byte_identical_json_and_ros2() {
    for (log, ros2) in [
        ("straight-uturn", false),
        ("slalom", true),
        ("circle", false),
        ("circle", true),
    ] {
        let (_d, p) = mcap_of(log, ros2);
        let (_, sb) = both(&p, &settings("rcv", Some(0.1), false));
        assert!(sb.pipeline.unwrap().contains("MCAP"));
    }
}

#[test]
fn streamed_mcap_rav4_and_python_fixtures_are_byte_identical() {
    let rav4 = crate::common::root().join("sample-logs/comma2k19-rav4.mcap");
    both(&rav4, &settings("rav4", Some(0.05), false));
    // The latency estimated on the prefix (the whole 60 s log).
    let (_, sb) = both(&rav4, &settings("rav4", None, false));
    assert!(sb.pipeline.unwrap().contains("first 300 s"));
    // Written by the Python `mcap` packages: zstd; lz4 without summary or
    // index; ROS 2 CDR with no-fix messages skipped (a warning).
    let fx = crate::common::root().join("tests/fixtures/mcap");
    for f in [
        "rav4-10s-json-zstd.mcap",
        "rav4-10s-json-lz4-noindex.mcap",
        "rav4-10s-ros2.mcap",
    ] {
        both(&fx.join(f), &settings("rav4", Some(0.05), false));
    }
}

#[test]
fn streamed_mcap_uncompressed_and_lz4_are_byte_identical() {
    let (d, p) = mcap_of("slalom", false);
    let msgs = messages(&p);
    for (name, c) in [
        ("none.mcap", None),
        ("lz4.mcap", Some(mcap::Compression::Lz4)),
    ] {
        let q = d.path().join(name);
        write_messages(&q, &msgs, c);
        both(&q, &settings("rcv", Some(0.0), false));
    }
}

/// IMU messages a few places out of order (within the reorder window):
/// sorted as in memory, with the same warning, still streamed. Moved
/// beyond the window: the stream gives up and the log is fused in memory
/// (same files, no `pipeline`).
#[test]
fn out_of_order_mcap_messages_are_sorted_or_sent_to_memory() {
    let (d, p) = mcap_of("circle", false);
    let msgs = messages(&p);
    // Within the window: swap IMU messages 1000 and 1003.
    let mut m = msgs.clone();
    let (a, b) = (nth_on(&m, "/imu", 1000), nth_on(&m, "/imu", 1003));
    m.swap(a, b);
    let q = d.path().join("swapped.mcap");
    write_messages(&q, &m, Some(mcap::Compression::Zstd));
    let (_, sb) = both(&q, &settings("rcv", Some(0.0), false));
    assert!(
        sb.warnings
            .iter()
            .any(|w| w == "imu: samples were not in time order; sorted by time"),
        "{:?}",
        sb.warnings
    );
    // Beyond it (the window is 32 samples, more while another stream is
    // waited for: the 4 Hz GPS holds back ≈ 8 s of IMU samples): IMU
    // message 1000 moved 40 s later, after IMU message 5000.
    let mut m = msgs.clone();
    let a = nth_on(&m, "/imu", 1000);
    let x = m.remove(a);
    let b = nth_on(&m, "/imu", 5000);
    m.insert(b, x);
    let q = d.path().join("late.mcap");
    write_messages(&q, &m, Some(mcap::Compression::Zstd));
    let s = settings("rcv", Some(0.0), false);
    let (oa, ob) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let sa = fuse_log_with(&q, oa.path(), &s, Pipeline::InMemory).unwrap();
    let sb = fuse_log_with(&q, ob.path(), &s, Pipeline::Auto).unwrap();
    assert!(sb.pipeline.is_none(), "{:?}", sb.pipeline);
    assert_eq!(sa.warnings, sb.warnings);
    assert!(sb
        .warnings
        .iter()
        .any(|w| w.starts_with("imu: samples were not")));
    same_outputs(oa.path(), ob.path());
}

/// A file written topic by topic (not interleaved in time): every other
/// stream is queued while the first is read; within the bound it still
/// streams, with the same output.
#[test]
fn an_mcap_file_written_topic_by_topic_streams_identically() {
    let (d, p) = mcap_of("slalom", true);
    let mut m = messages(&p);
    m.sort_by_key(|x| x.channel.topic != "/imu");
    let q = d.path().join("by-topic.mcap");
    write_messages(&q, &m, None);
    let (_, sb) = both(&q, &settings("rcv", Some(0.0), false));
    assert!(sb.pipeline.is_some());
}

/// A message that does not decode, 30 s into the log (after rows were
/// written): the same error (file, byte offset, topic, field) as in memory,
/// nothing left; with `--skip-bad-rows` the same output and warning.
#[test]
fn a_bad_mcap_message_is_the_same_error_and_leaves_no_estimates() {
    let (d, p) = mcap_of("straight-uturn", false);
    let mut m = messages(&p);
    let i = nth_on(&m, "/imu", 3000);
    let text = String::from_utf8(m[i].data.to_vec()).unwrap();
    let bad = text.replacen("\"ay\":", "\"ay\":\"x\",\"_\":", 1);
    assert_ne!(bad, text);
    m[i].data = std::borrow::Cow::Owned(bad.into_bytes());
    let q = d.path().join("bad.mcap");
    write_messages(&q, &m, Some(mcap::Compression::Zstd));
    let (eb, b) = both_fail(&q);
    assert!(
        eb.contains("bad.mcap") && eb.contains("byte offset") && eb.contains("field `ay`"),
        "{eb}"
    );
    assert!(listing(b.path()).is_empty(), "{:?}", listing(b.path()));
    let (_, sb) = both(&q, &settings("rcv", Some(0.0), true));
    assert!(
        sb.warnings
            .iter()
            .any(|w| w.contains("1 imu message(s) skipped")),
        "{:?}",
        sb.warnings
    );
}

/// A required topic missing, and a file cut short: as in memory.
#[test]
fn a_missing_topic_and_a_truncated_mcap_are_handled_as_in_memory() {
    let (d, p) = mcap_of("slalom", false);
    let m: Vec<_> = messages(&p)
        .into_iter()
        .filter(|x| x.channel.topic != "/wheels")
        .collect();
    let q = d.path().join("nowheels.mcap");
    write_messages(&q, &m, Some(mcap::Compression::Zstd));
    let (eb, _) = both_fail(&q);
    assert!(eb.contains("/wheels"), "{eb}");
    // Cut at 70 %: the whole messages before the cut, a warning.
    let bytes = std::fs::read(&p).unwrap();
    let q = d.path().join("cut.mcap");
    std::fs::write(&q, &bytes[..bytes.len() * 7 / 10]).unwrap();
    let (_, sb) = both(&q, &settings("rcv", Some(0.0), false));
    assert!(
        sb.warnings
            .iter()
            .any(|w| w.contains("truncated MCAP file")),
        "{:?}",
        sb.warnings
    );
}

/// With a reference, the streamed MCAP run reads the raw fixes back from
/// the file (GPS topic only): the accuracy as in memory, within the 6
/// decimals of `estimates.csv`, and the same raw-GPS accuracy.
#[test]
fn the_accuracy_after_an_mcap_stream_matches_the_in_memory_one() {
    let rav4 = crate::common::root().join("sample-logs/comma2k19-rav4.mcap");
    let mut s = settings("rav4", Some(0.05), false);
    s.truth = Some(rav4.clone());
    let (sa, sb) = both(&rav4, &s);
    same_accuracy(&sa, &sb);
    let raw = sa.cep_raw_gps.map(|c| c.cep_m);
    assert!(raw.is_some());
    assert_eq!(raw, sb.cep_raw_gps.map(|c| c.cep_m));
}

/// `log` fused with `s` twice, everything in memory and everything spilled
/// (`RCV_EST_SPILL_ABOVE_STEPS=0`'s policy), into two folders; their
/// `summary.json`s without the provenance keys that differ (run time, out
/// folder, date).
fn fused_held_and_spilled(
    log: &Path,
    s: &mut FuseSettings,
) -> ([tempfile::TempDir; 2], Vec<serde_json::Value>) {
    use rcv_est::spill::SpillPolicy;
    let dirs = [tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap()];
    let mut summaries = Vec::new();
    for (dir, above) in dirs.iter().zip([None, Some(0)]) {
        s.config.spill = SpillPolicy { above_steps: above };
        fuse_log_with(log, dir.path(), s, Pipeline::Auto).unwrap();
        let text = std::fs::read_to_string(dir.path().join("summary.json")).unwrap();
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let o = v.as_object_mut().unwrap();
        // The provenance keys (flattened into the summary) that differ.
        for k in ["runtime_s", "out_dir", "date_utc"] {
            assert!(o.remove(k).is_some(), "{k}");
        }
        summaries.push(v);
    }
    (dirs, summaries)
}

/// The default (smoothed) run with the smoothers' steps kept in memory and
/// spilled to temporary files (`RCV_EST_SPILL_ABOVE_STEPS=0` forces the
/// spill on a small log): the same bytes in `estimates.csv` and
/// `innovations.csv`, and the same `summary.json` but for its run time and
/// provenance (out folder, date). The bundled logs: simulated, with a
/// reference, and the real RAV4 drive (latency fit and self-repair probe;
/// spilled, the probe runs first, alone; in memory, beside the configured
/// run). The same for a forward run in memory (`--no-smooth` with the
/// log's own reference): spilled, its rows are made as its states are read
/// from their file, and written to one.
#[test]
fn spilled_smoothing_gives_the_in_memory_outputs_byte_for_byte() {
    for (log, vehicle, smooth) in [
        ("slalom", "rcv", true),
        ("circle", "rcv", true),
        ("comma2k19-rav4", "rav4", true),
        ("slalom", "rcv", false),
        ("comma2k19-rav4", "rav4", false),
    ] {
        let log = sample(log);
        let mut s = settings(vehicle, None, false);
        s.config = Config::default();
        s.config.smooth = smooth;
        s.truth_auto = true;
        let (dirs, summaries) = fused_held_and_spilled(&log, &mut s);
        let [a, b] = &dirs;
        same_outputs(a.path(), b.path());
        assert!(
            std::fs::read(a.path().join("estimates.csv")).unwrap().len() > 100_000,
            "{}: a whole log of rows",
            log.display()
        );
        assert_eq!(summaries[0], summaries[1], "{}", log.display());
        assert!(
            summaries[0]["cep"].is_object(),
            "scored against the reference"
        );
    }
}

/// The same with the rows at two other points than the CoG (the output at
/// the GPS antenna, the reference elsewhere) and every output format: the
/// spilled rows are moved, written and scored as the held ones are, every
/// file the same bytes.
#[test]
fn spilled_rows_at_other_points_give_every_output_byte_for_byte() {
    use rcv_est::pipeline::Formats;
    let log = sample("slalom");
    let mut s = settings("rcv", None, false);
    s.config = Config::default();
    s.truth_auto = true;
    s.vehicle.mounting.gps_antenna_position_m = [0.9, -0.3, 1.3];
    s.vehicle.mounting.reference_position_m = [-0.6, 0.2, 0.5];
    s.output_point = rcv_est::mounting::OutputPoint::Gps;
    s.formats = Formats {
        csv: true,
        mcap: true,
        tum: true,
        geojson: true,
        kml: true,
    };
    let (dirs, summaries) = fused_held_and_spilled(&log, &mut s);
    let [a, b] = &dirs;
    let mut files = listing(a.path());
    files.sort();
    assert!(files.len() >= 9, "every format written: {files:?}");
    for f in files.iter().filter(|f| *f != "summary.json") {
        let (x, y) = (a.path().join(f), b.path().join(f));
        assert!(
            std::fs::read(&x).unwrap() == std::fs::read(&y).unwrap(),
            "{f}: the same bytes"
        );
    }
    assert_eq!(summaries[0], summaries[1]);
    assert!(summaries[0]["cep"].is_object(), "scored");
}

/// The accuracy is the estimate's at the reference's point whatever point
/// `estimates.csv` describes: with the reference at the CoG, a run that
/// writes its rows at the GPS antenna scores as one that writes them at
/// the CoG (the same numbers), and its rows are not the CoG's.
#[test]
fn the_accuracy_does_not_depend_on_the_output_point() {
    let log = sample("slalom");
    let mut s = settings("rcv", Some(0.0), false);
    s.config = Config::default();
    s.config.gps.latency_s = Some(0.0);
    s.truth_auto = true;
    s.vehicle.mounting.gps_antenna_position_m = [0.9, -0.3, 1.3];
    let mut cep = Vec::new();
    let mut rows = Vec::new();
    for point in [
        rcv_est::mounting::OutputPoint::Cog,
        rcv_est::mounting::OutputPoint::Gps,
    ] {
        s.output_point = point;
        let dir = tempfile::tempdir().unwrap();
        let summary = fuse_log_with(&log, dir.path(), &s, Pipeline::Auto).unwrap();
        cep.push(serde_json::to_value(summary.cep).unwrap());
        rows.push(std::fs::read(dir.path().join("estimates.csv")).unwrap());
    }
    assert!(cep[0].is_object());
    assert_eq!(cep[0], cep[1], "the same accuracy at either output point");
    assert!(rows[0] != rows[1], "the rows themselves moved");
}

/// The spill goes where `TMPDIR` says and leaves nothing there; a `TMPDIR`
/// that cannot hold it fails the run with the temporary file and the
/// directory named, and publishes no `estimates.csv`.
#[test]
fn the_spill_goes_to_tmpdir_and_a_bad_tmpdir_is_a_clear_error() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tempfile::tempdir().unwrap();
    crate::common::rcv_est()
        .env("RCV_EST_SPILL_ABOVE_STEPS", "0")
        .env("TMPDIR", tmp.path())
        .arg("fuse")
        .arg(sample("slalom"))
        .arg("-o")
        .arg(out.path().join("a"))
        .assert()
        .success();
    assert!(out.path().join("a/estimates.csv").is_file());
    assert_eq!(
        listing(tmp.path()),
        Vec::<String>::new(),
        "nothing left in TMPDIR"
    );
    let missing = tmp.path().join("not-there");
    let run = crate::common::rcv_est()
        .env("RCV_EST_SPILL_ABOVE_STEPS", "0")
        .env("TMPDIR", &missing)
        .arg("fuse")
        .arg(sample("slalom"))
        .arg("-o")
        .arg(out.path().join("b"))
        .assert()
        .code(1);
    let err = String::from_utf8_lossy(&run.get_output().stderr).into_owned();
    assert!(err.contains("a temporary file of the run in"), "{err}");
    assert!(err.contains(&missing.display().to_string()), "{err}");
    assert!(err.contains("TMPDIR"), "{err}");
    assert!(!out.path().join("b/estimates.csv").exists());
    // A value that is not a number of steps is refused.
    crate::common::rcv_est()
        .env("RCV_EST_SPILL_ABOVE_STEPS", "lots")
        .arg("fuse")
        .arg(sample("slalom"))
        .arg("-o")
        .arg(out.path().join("c"))
        .assert()
        .code(1)
        .stderr(predicates::str::contains("RCV_EST_SPILL_ABOVE_STEPS=lots"));
}

/// With the self-repair on (the default), a streamed run whose fixes
/// disagree with it (the RAV4's u-blox `hacc` overstates its scatter: the
/// mean position NIS per dof is 0.01, far below 0.3) is handed to the
/// in-memory path, which re-runs it: the same files and summary as a run
/// in memory, the repair named. A run whose symptoms pass streams, with
/// the same bytes as in memory.
#[test]
fn a_streamed_run_that_needs_the_self_repair_is_run_in_memory() {
    let mut s = settings("rav4", None, false);
    s.config.gps.auto_repair = true;
    let log = sample("comma2k19-rav4");
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let sa = fuse_log_with(&log, a.path(), &s, Pipeline::InMemory).unwrap();
    let sb = fuse_log_with(&log, b.path(), &s, Pipeline::Auto).unwrap();
    assert!(sb.pipeline.is_none(), "{:?}", sb.pipeline);
    assert!(sb.repair.is_some());
    assert_eq!(sa.repair, sb.repair);
    assert_eq!(sa.warnings, sb.warnings);
    same_outputs(a.path(), b.path());

    let mut s = settings("rcv", Some(0.1), false);
    s.config.gps.auto_repair = true;
    let (sa, sb) = both(&sample("slalom"), &s);
    assert!(sa.repair.is_none() && sb.repair.is_none());
}

/// A phone-grade log, whose course and speed lag its positions by a second
/// (`simulate --gps-course-lag 1`, 10 Hz IMU, 1 Hz fixes, one speed), is
/// fused in memory by a `--no-smooth` run: the streamed pass applies a
/// fix's course, speed and position at one time, where the dynamics UKF
/// must read the course and speed at their own delay. The run gives the
/// in-memory files byte for byte and a track closer to the reference than
/// its fixes (the streamed pass gave 5–8 m against raw fixes of 2.7–3.0 m
/// on these logs before).
#[test]
fn a_log_whose_course_lags_its_positions_is_fused_in_memory_without_smoothing() {
    for scenario in ["slalom", "circle"] {
        let dir = tempfile::tempdir().unwrap();
        let log = dir.path().join("log");
        crate::common::rcv_est()
            .args([
                "simulate",
                "--scenario",
                scenario,
                "--seed",
                "1",
                "-q",
                "-o",
            ])
            .arg(&log)
            .args([
                "--imu-rate",
                "10",
                "--gps-rate",
                "1",
                "--gps-course-lag",
                "1",
            ])
            .args(["--single-speed", "--hacc-scale", "2.5"])
            .assert()
            .success();
        let mut s = settings("rcv", None, false);
        s.config.gps.auto_repair = true;
        s.truth = Some(log.join("truth.csv"));
        let a = tempfile::tempdir().unwrap();
        let b = tempfile::tempdir().unwrap();
        let sa = fuse_log_with(&log, a.path(), &s, Pipeline::InMemory).unwrap();
        let sb = fuse_log_with(&log, b.path(), &s, Pipeline::Auto).unwrap();
        for f in ["estimates.csv", "innovations.csv"] {
            let x = std::fs::read(a.path().join(f)).unwrap();
            let y = std::fs::read(b.path().join(f)).unwrap();
            assert!(x == y, "{scenario}: {f} differs between the pipelines");
        }
        assert!(sb.pipeline.is_none(), "{scenario}: {:?}", sb.pipeline);
        assert_eq!(sa.warnings, sb.warnings);
        let (fused, raw) = (sb.cep.unwrap().rms_m, sb.cep_raw_gps.unwrap().rms_m);
        assert!(fused < raw, "{scenario}: RMS {fused} m, raw fixes {raw} m");
    }
}
