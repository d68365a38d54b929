//! Integration tests: errors that say how to fix them (issue 18 item 8),
//! and the partial logs that run or are described instead of refused.
use std::path::{Path, PathBuf};

use predicates::prelude::*;

use crate::common::{fuse_refusal, rcv_est, sample};

/// A copy of the slalom sample log in a fresh directory, `edit`ed.
fn slalom_copy(edit: impl Fn(&Path)) -> (tempfile::TempDir, PathBuf) {
    let d = tempfile::tempdir().unwrap();
    let log = d.path().join("log");
    std::fs::create_dir(&log).unwrap();
    for f in std::fs::read_dir(sample("slalom")).unwrap() {
        let f = f.unwrap().path();
        std::fs::copy(&f, log.join(f.file_name().unwrap())).unwrap();
    }
    edit(&log);
    (d, log)
}

#[test]
fn a_missing_column_lists_the_header_and_points_to_the_mapping() {
    let (_d, log) = slalom_copy(|log| {
        let p = log.join("imu.csv");
        let text = std::fs::read_to_string(&p).unwrap();
        let text = text.replacen("t,ax,ay,az,gx,gy,gz", "t,ax,ay,az,gx,gy,yawrate", 1);
        std::fs::write(&p, text).unwrap();
    });
    let e = fuse_refusal(&log);
    assert!(e.contains("missing column `gz`"), "{e}");
    assert!(
        e.contains("the header has: t, ax, ay, az, gx, gy, yawrate"),
        "{e}"
    );
    assert!(
        e.contains("--mapping") && e.contains("docs/mapping.md"),
        "{e}"
    );
}

#[test]
fn a_missing_wheels_csv_is_said_to_be_required() {
    let (_d, log) = slalom_copy(|log| std::fs::remove_file(log.join("wheels.csv")).unwrap());
    let e = fuse_refusal(&log);
    assert!(e.contains("no wheels.csv: it is required"), "{e}");
    assert!(
        e.contains("steering.csv, gps.csv, road.csv and truth.csv may be absent"),
        "{e}"
    );
}

#[test]
fn a_log_without_steering_csv_runs_without_the_tyre_model_and_says_so() {
    let (_d, log) = slalom_copy(|log| std::fs::remove_file(log.join("steering.csv")).unwrap());
    let out = log.join("out");
    rcv_est()
        .arg("fuse")
        .arg(&log)
        .arg("-o")
        .arg(&out)
        .assert()
        .success()
        .stderr(predicate::str::contains(
            "no steering angles: the tyre model is off",
        ));
    assert!(out.join("estimates.csv").is_file());
}

/// Without steering, vx still comes from the wheels (a straight-ahead
/// input, not a zero one, once made every hub speed 0 and left vx at 0: a
/// track 90 m RMS off its 3.2 m fixes), the track beats its own raw fixes
/// against the reference, and the side slip is empty in `estimates.csv`,
/// which `cep` reads back.
#[test]
fn without_steering_the_track_beats_its_fixes_and_its_empty_side_slip_reads_back() {
    let (_d, log) = slalom_copy(|log| std::fs::remove_file(log.join("steering.csv")).unwrap());
    let out = log.join("out");
    let truth = log.join("truth.csv");
    rcv_est()
        .arg("fuse")
        .arg(&log)
        .arg("--truth")
        .arg(&truth)
        .arg("-o")
        .arg(&out)
        .arg("-q")
        .assert()
        .success();
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let rms = s["cep"]["rms_m"].as_f64().unwrap();
    let raw = s["cep_raw_gps"]["rms_m"].as_f64().unwrap();
    assert!(rms < raw, "fused {rms} m vs raw fixes {raw} m");
    let text = std::fs::read_to_string(out.join("estimates.csv")).unwrap();
    let row: Vec<&str> = text.lines().nth(200).unwrap().split(',').collect();
    // vy, beta and sd_vy (columns 7, 9, 14) empty; vx (6) a moving speed.
    assert_eq!((row[7], row[9], row[14]), ("", "", ""), "{row:?}");
    let vx_max = text
        .lines()
        .skip(1)
        .filter_map(|l| l.split(',').nth(6)?.parse::<f64>().ok())
        .fold(0.0_f64, f64::max);
    assert!(vx_max > 5.0, "vx never above {vx_max} m/s");
    rcv_est()
        .arg("cep")
        .arg("--truth")
        .arg(&truth)
        .arg(out.join("estimates.csv"))
        .assert()
        .success();
}

#[test]
fn a_vehicle_name_in_capitals_is_neither_a_name_nor_a_file() {
    rcv_est()
        .arg("fuse")
        .arg(sample("slalom"))
        .args(["--vehicle", "RAV4", "-o"])
        .arg(tempfile::tempdir().unwrap().path().join("out"))
        .assert()
        .code(1)
        .stderr(
            predicate::str::contains("neither a built-in vehicle nor a file")
                .and(predicate::str::contains("`rcv`, `rav4`"))
                .and(predicate::str::contains("names are lower case: `rav4`")),
        );
}

#[test]
fn an_output_that_is_a_file_is_said_once() {
    let d = tempfile::tempdir().unwrap();
    let file = d.path().join("afile");
    std::fs::write(&file, "x").unwrap();
    let out = rcv_est()
        .arg("fuse")
        .arg(sample("slalom"))
        .arg("-o")
        .arg(&file)
        .assert()
        .code(1);
    let err = String::from_utf8_lossy(&out.get_output().stderr).to_string();
    assert!(err.contains("is a file, not a directory"), "{err}");
    assert_eq!(err.matches("afile").count(), 1, "{err}");
    assert!(!err.contains("File exists"), "{err}");
}

#[test]
fn plot_takes_a_run_folder_as_report_does_and_refuses_mcap_with_a_hint() {
    let d = tempfile::tempdir().unwrap();
    let run = d.path().join("run");
    rcv_est()
        .arg("fuse")
        .arg(sample("slalom"))
        .arg("--truth")
        .arg(sample("slalom").join("truth.csv"))
        .args(["--format", "csv,mcap", "-q", "-o"])
        .arg(&run)
        .assert()
        .success();
    let figs = d.path().join("figs");
    rcv_est()
        .arg("plot")
        .arg(&run)
        .arg("-o")
        .arg(&figs)
        .assert()
        .success()
        .stderr(predicate::str::contains("no reference").not());
    // The reference and the log came from summary.json: the error figures
    // are there.
    for f in ["trajectory.png", "error_time.png", "error_cdf.png"] {
        assert!(figs.join(f).is_file(), "{f}");
    }
    rcv_est()
        .arg("plot")
        .arg(run.join("estimates.mcap"))
        .arg("-o")
        .arg(d.path().join("figs2"))
        .assert()
        .code(1)
        .stderr(predicate::str::contains("plot reads an estimates.csv"));
}

#[test]
fn inspect_describes_a_partial_log_instead_of_refusing_it() {
    // No wheels.csv: fuse refuses it, inspect lists the rest.
    let (_d, log) = slalom_copy(|log| std::fs::remove_file(log.join("wheels.csv")).unwrap());
    let out = rcv_est()
        .args(["inspect", "--json"])
        .arg(&log)
        .assert()
        .success();
    let v: serde_json::Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    let text = v.to_string();
    assert!(text.contains("no wheels.csv: fuse needs it"), "{text}");
    assert!(text.contains("\"imu\""), "{text}");

    // GPS on another clock (1000 s later): the streams do not overlap.
    let (_d, log) = slalom_copy(|log| {
        let p = log.join("gps.csv");
        let text = std::fs::read_to_string(&p).unwrap();
        let mut lines = text.lines();
        let mut out = format!("{}\n", lines.next().unwrap());
        for l in lines {
            let (t, rest) = l.split_once(',').unwrap();
            out.push_str(&format!("{},{rest}\n", t.parse::<f64>().unwrap() + 1000.0));
        }
        std::fs::write(&p, out).unwrap();
    });
    rcv_est()
        .arg("inspect")
        .arg(&log)
        .assert()
        .success()
        .stdout(predicate::str::contains("streams do not overlap in time"));
}
