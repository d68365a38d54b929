//! Integration tests: `fuse --start S --end S` (a time range of the log).
//!
//! Expected values come from the log's own files: the rows of the cut
//! estimate are the IMU samples of `imu.csv` stamped inside the range.
use crate::common::{rcv_est, read_numeric_csv, sample};

#[test]
fn start_and_end_cut_the_log() {
    let out = tempfile::tempdir().unwrap();
    let dir = out.path().join("cut");
    let log = sample("slalom");
    rcv_est()
        .arg("fuse")
        .arg(&log)
        .arg("-o")
        .arg(&dir)
        .args(["--start", "10", "--end", "30.5", "-q"])
        .assert()
        .success();
    let (_, imu) = read_numeric_csv(&log.join("imu.csv"));
    let want: Vec<f64> = imu
        .iter()
        .map(|r| r[0])
        .filter(|t| (10.0..=30.5).contains(t))
        .collect();
    let (_, rows) = read_numeric_csv(&dir.join("estimates.csv"));
    assert_eq!(rows.len(), want.len());
    assert!((rows[0][0] - want[0]).abs() < 1e-6);
    assert!((rows[rows.len() - 1][0] - want[want.len() - 1]).abs() < 1e-6);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["samples"]["imu"].as_u64().unwrap() as usize, want.len());

    // A range outside the log names the log's span; an empty range is refused.
    rcv_est()
        .arg("fuse")
        .arg(&log)
        .arg("-o")
        .arg(out.path().join("none"))
        .args(["--start", "5000"])
        .assert()
        .code(1)
        .stderr(predicates::str::contains("the log spans 0."));
    rcv_est()
        .arg("fuse")
        .arg(&log)
        .arg("-o")
        .arg(out.path().join("none"))
        .args(["--start", "20", "--end", "10"])
        .assert()
        .code(1)
        .stderr(predicates::str::contains("not after --start"));
}
