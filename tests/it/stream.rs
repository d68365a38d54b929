//! The streaming forward path of `fuse` (`run::fuse_stream`, used for
//! `--no-smooth` on a CSV directory) against the in-memory path: the same
//! rows, innovations and summary on the sample logs, the same errors for a
//! bad row, and no `estimates.csv` left by a run that fails mid-stream.
use std::path::Path;

use rcv_est::config::Config;
use rcv_est::io::ReadOptions;
use rcv_est::run::{fuse_log_with, FuseSettings, Pipeline, Summary};
use rcv_est::vehicle::Vehicle;

use crate::common::sample;

fn settings(vehicle: &str, latency: Option<f64>, skip: bool) -> FuseSettings {
    let mut config = Config {
        smooth: false,
        ..Default::default()
    };
    config.gps.latency_s = latency;
    FuseSettings {
        config,
        vehicle: Vehicle::by_name_or_file(vehicle).unwrap(),
        read: ReadOptions {
            skip_bad_rows: skip,
            ..Default::default()
        },
        truth: None,
        formats: Default::default(),
        force: true,
    }
}

/// Runs both pipelines on `log`; returns (in-memory, streamed) summaries
/// and checks that the two output folders hold the same bytes.
fn both(log: &Path, s: &FuseSettings) -> (Summary, Summary) {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let sa = fuse_log_with(log, a.path(), s, Pipeline::InMemory).unwrap();
    let sb = fuse_log_with(log, b.path(), s, Pipeline::Auto).unwrap();
    for f in ["estimates.csv", "innovations.csv"] {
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
    (sa, sb)
}

#[test]
fn streamed_forward_output_is_byte_identical_on_the_simulated_samples() {
    for log in ["straight-uturn", "slalom", "circle"] {
        both(&sample(log), &settings("rcv", Some(0.1), false));
    }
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
    for f in ["estimates.csv", "innovations.csv"] {
        assert_eq!(
            std::fs::read(a.path().join(f)).unwrap(),
            std::fs::read(b.path().join(f)).unwrap(),
            "{f}"
        );
    }
    let (mut la, mut lb) = (listing(a.path()), listing(b.path()));
    la.sort();
    lb.sort();
    assert_eq!(la, lb, "no left-over temporary file");
}

/// With a reference, the accuracy is computed from `estimates.csv` read
/// back (6 decimals): the in-memory value within that rounding.
#[test]
fn the_accuracy_after_the_stream_matches_the_in_memory_one() {
    let log = sample("straight-uturn");
    let mut s = settings("rcv", Some(0.0), false);
    s.truth = Some(log.join("truth.csv"));
    let (sa, sb) = both(&log, &s);
    let (ca, cb) = (sa.cep.unwrap(), sb.cep.unwrap());
    assert!(
        (ca.cep_m - cb.cep_m).abs() < 1e-4,
        "{} {}",
        ca.cep_m,
        cb.cep_m
    );
    assert!((ca.rms_m - cb.rms_m).abs() < 1e-4);
    assert_eq!(
        sa.cep_raw_gps.map(|c| c.cep_m),
        sb.cep_raw_gps.map(|c| c.cep_m)
    );
}

/// The files of `dir` (none when it does not exist).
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
