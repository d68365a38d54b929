//! `rcv-est summarize`: fleet tables merged from fuse output folders, and the
//! determinism that makes fleet reruns idempotent.
use std::path::Path;

use predicates::prelude::PredicateBooleanExt;
use serde_json::Value;

use crate::common::{rcv_est, sample};

/// Fuses one sample log with its reference into `out`.
fn fuse(name: &str, out: &Path) {
    let log = sample(name);
    rcv_est()
        .arg("-q")
        .arg("fuse")
        .arg(&log)
        .arg("--truth")
        .arg(log.join("truth.csv"))
        .arg("-o")
        .arg(out)
        .assert()
        .success();
}

fn summary(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// Data lines of a CSV file (its own line count, independent of the program).
fn data_lines(path: &Path) -> u64 {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .filter(|l| !l.is_empty())
        .count() as u64
}

/// The fleet table of the two fused sample logs, as CSV records.
fn table(out: &Path, extra: &[&str]) -> Vec<csv::StringRecord> {
    let a = rcv_est()
        .arg("summarize")
        .arg(out)
        .args(extra)
        .assert()
        .success();
    let text = String::from_utf8(a.get_output().stdout.clone()).unwrap();
    let mut r = csv::Reader::from_reader(text.as_bytes());
    let header: Vec<String> = r.headers().unwrap().iter().map(str::to_string).collect();
    assert_eq!(header[0], "log");
    assert_eq!(header.len(), rcv_est::fleet::COLUMNS.len());
    r.records().map(|x| x.unwrap()).collect()
}

fn col(name: &str) -> usize {
    rcv_est::fleet::COLUMNS
        .iter()
        .position(|c| *c == name)
        .unwrap()
}

#[test]
fn two_fused_logs_give_two_sorted_rows_with_their_summary_values() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    // Fused in the reverse of the table's order: the table must sort them.
    fuse("slalom", &out.join("slalom"));
    fuse("circle", &out.join("circle"));
    let rows = table(&out, &[]);
    assert_eq!(rows.len(), 2);
    for (row, name) in rows.iter().zip(["circle", "slalom"]) {
        let dir = out.join(name);
        let s = summary(&dir);
        assert_eq!(&row[col("log")], s["log"].as_str().unwrap());
        assert!(row[col("log")].ends_with(name));
        assert_eq!(Path::new(&row[col("dir")]), dir);
        // Steps = IMU rows of the log, counted from the file itself.
        let imu_rows = data_lines(&sample(name).join("imu.csv"));
        assert_eq!(row[col("steps")].parse::<u64>().unwrap(), imu_rows);
        // Numbers parse back to exactly the summary's values.
        let num = |c: &str| row[col(c)].parse::<f64>().unwrap();
        assert_eq!(num("duration_s"), s["duration_s"].as_f64().unwrap());
        assert_eq!(num("runtime_s"), s["runtime_s"].as_f64().unwrap());
        assert_eq!(
            num("wheel_scale"),
            s["estimated"]["wheel_scale"].as_f64().unwrap()
        );
        assert_eq!(
            num("gyro_bias_rad_s"),
            s["estimated"]["gyro_bias_rad_s"].as_f64().unwrap()
        );
        assert_eq!(
            num("gps_latency_s"),
            s["gps_latency_applied_s"].as_f64().unwrap()
        );
        assert_eq!(num("cep50_m"), s["cep"]["cep50_m"].as_f64().unwrap());
        assert_eq!(num("cep95_m"), s["cep"]["cep95_m"].as_f64().unwrap());
        assert_eq!(num("rms_m"), s["cep"]["rms_m"].as_f64().unwrap());
        assert_eq!(
            row[col("rejected_fixes")].parse::<u64>().unwrap(),
            s["rejected_fixes"].as_u64().unwrap()
        );
        assert_eq!(
            row[col("warnings")].parse::<usize>().unwrap(),
            s["warnings"].as_array().unwrap().len()
        );
        // The simulated logs carry no latency: the estimate must be small.
        assert!(num("gps_latency_s").abs() < 0.25);
    }

    // The same rows from the folders named one by one, in another order.
    let one_by_one = table(&out.join("slalom"), &[out.join("circle").to_str().unwrap()]);
    assert_eq!(one_by_one, rows);

    // JSON: the same rows plus totals that add them up.
    let a = rcv_est()
        .args(["summarize", "--format", "json"])
        .arg(&out)
        .assert()
        .success();
    let j: Value = serde_json::from_slice(&a.get_output().stdout).unwrap();
    let jrows = j["rows"].as_array().unwrap();
    assert_eq!(jrows.len(), 2);
    assert!(jrows[0]["log"].as_str().unwrap().ends_with("circle"));
    let steps: u64 = ["circle", "slalom"]
        .iter()
        .map(|n| data_lines(&sample(n).join("imu.csv")))
        .sum();
    assert_eq!(j["totals"]["steps"].as_u64().unwrap(), steps);
    assert_eq!(j["totals"]["logs"].as_u64().unwrap(), 2);

    // Files: CSV to -o, HTML with a line per log; no overwrite without --force.
    let csv_path = tmp.path().join("fleet.csv");
    let html_path = tmp.path().join("fleet.html");
    rcv_est()
        .args(["-q", "summarize"])
        .arg(&out)
        .arg("-o")
        .arg(&csv_path)
        .arg("--html")
        .arg(&html_path)
        .assert()
        .success();
    let html = std::fs::read_to_string(&html_path).unwrap();
    assert_eq!(html.matches("<tr><td title=").count(), 2);
    assert!(html.starts_with("<!DOCTYPE html>") && !html.contains("<script"));
    let first = std::fs::read(&csv_path).unwrap();
    rcv_est()
        .arg("summarize")
        .arg(&out)
        .arg("-o")
        .arg(&csv_path)
        .assert()
        .code(1);
    rcv_est()
        .args(["-q", "summarize", "--force"])
        .arg(&out)
        .arg("-o")
        .arg(&csv_path)
        .assert()
        .success();
    assert_eq!(std::fs::read(&csv_path).unwrap(), first);
}

#[test]
fn a_folder_without_summaries_is_an_error_naming_it() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::create_dir(tmp.path().join("empty")).unwrap();
    rcv_est()
        .arg("summarize")
        .arg(tmp.path().join("empty"))
        .assert()
        .code(1)
        .stderr(predicates::str::contains("empty").and(predicates::str::contains("summary.json")));
    // A broken summary names its file and line.
    let bad = tmp.path().join("bad");
    std::fs::create_dir(&bad).unwrap();
    std::fs::write(bad.join("summary.json"), "{\n  \"log\": oops\n}\n").unwrap();
    rcv_est()
        .arg("summarize")
        .arg(&bad)
        .assert()
        .code(1)
        .stderr(predicates::str::contains("summary.json:2"));
}

#[test]
fn two_fuse_runs_of_a_log_write_byte_identical_estimates() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    fuse("slalom", &a);
    fuse("slalom", &b);
    for f in ["estimates.csv", "innovations.csv"] {
        let (x, y) = (
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
        );
        assert!(!x.is_empty());
        assert!(x == y, "{f} differs between two runs");
    }
    // The summaries differ only in the measured run time, the date and the
    // output folder (named by `out_dir` and the command line).
    let (mut sa, mut sb) = (summary(&a), summary(&b));
    for k in ["runtime_s", "date_utc", "out_dir", "command"] {
        sa[k] = Value::Null;
        sb[k] = Value::Null;
    }
    assert_eq!(sa, sb);
}
