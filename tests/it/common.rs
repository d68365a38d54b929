//! Helpers shared by the integration tests.
#![allow(dead_code)]
use std::path::{Path, PathBuf};

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A path under `sample-logs/`.
pub fn sample(name: &str) -> PathBuf {
    root().join("sample-logs").join(name)
}

/// The `rcv-est` binary as an assert_cmd command.
pub fn rcv_est() -> assert_cmd::Command {
    assert_cmd::Command::cargo_bin("rcv-est").expect("binary built")
}

/// Runs `rcv-est fuse LOG -o LOG/out`, which must refuse the log (exit 1),
/// and returns its stderr.
pub fn fuse_refusal(log: &Path) -> String {
    let out = rcv_est()
        .arg("fuse")
        .arg(log)
        .arg("-o")
        .arg(log.join("out"))
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Writes `files` (name, contents) into a fresh temp directory.
pub fn dir_with(files: &[(&str, &str)]) -> tempfile::TempDir {
    let d = tempfile::tempdir().expect("tempdir");
    for (name, text) in files {
        std::fs::write(d.path().join(name), text).expect("write");
    }
    d
}

/// |a − b| ≤ rel · max(|a|, |b|) + abs.
pub fn close(a: f64, b: f64, rel: f64, abs: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) + abs
}

/// Reads a CSV file into its header and rows of numbers.
pub fn read_numeric_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).expect("read csv");
    let mut lines = text.lines();
    let header = lines
        .next()
        .expect("header")
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .filter(|l| !l.is_empty())
        .map(|l| {
            l.split(',')
                .map(|c| c.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    (header, rows)
}
