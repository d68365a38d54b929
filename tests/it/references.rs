//! Integration tests: references in batches and on other clocks
//! (`fuse --truth auto`, `--truth-time-offset`, the no-overlap error).
//!
//! Expected values: a log scored against its own reference is within the
//! simulated GPS's error (SPEC section 7: 2.5 m CEP; the fused track beats
//! its raw fixes), where another log's reference is a hundred metres off;
//! a reference shifted by S and read back with `--truth-time-offset −S`
//! scores as the original (1000 s moves a stamp by at most 1e-13 s).
use std::path::Path;

use crate::common::{rcv_est, sample};

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// `truth.csv` with `dt` added to every stamp.
fn shifted_truth(src: &Path, dst: &Path, dt: f64) {
    let text = std::fs::read_to_string(src).unwrap();
    let mut out = String::new();
    for (i, l) in text.lines().enumerate() {
        if i == 0 {
            out.push_str(l);
        } else {
            let (t, rest) = l.split_once(',').unwrap();
            out.push_str(&format!("{:.6},{rest}", t.parse::<f64>().unwrap() + dt));
        }
        out.push('\n');
    }
    std::fs::write(dst, out).unwrap();
}

#[test]
fn truth_auto_scores_each_log_against_its_own_reference() {
    let out = tempfile::tempdir().unwrap();
    // A copy of the circle without its truth.csv: a warning, no accuracy.
    let bare = out.path().join("bare");
    std::fs::create_dir(&bare).unwrap();
    for f in [
        "imu.csv",
        "wheels.csv",
        "steering.csv",
        "gps.csv",
        "road.csv",
    ] {
        std::fs::copy(sample("circle").join(f), bare.join(f)).unwrap();
    }
    let runs = out.path().join("runs");
    rcv_est()
        .arg("fuse")
        .arg(sample("slalom"))
        .arg(sample("circle"))
        .arg(&bare)
        .arg("-o")
        .arg(&runs)
        .args(["--truth", "auto", "--no-smooth"])
        .assert()
        .success()
        .stderr(predicates::str::contains("--truth auto"))
        .stderr(predicates::str::contains("has no reference"));
    for name in ["slalom", "circle"] {
        let s = summary(&runs.join(name));
        let (c, raw) = (&s["cep"], &s["cep_raw_gps"]);
        let cep50 = c["cep50_m"].as_f64().unwrap();
        assert!(cep50 < 2.5, "{name}: CEP50 {cep50} m");
        assert!(c["rms_m"].as_f64().unwrap() < raw["rms_m"].as_f64().unwrap());
    }
    let s = summary(&runs.join("bare"));
    assert!(s.get("cep").is_none());
    assert!(s["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .any(|w| w.as_str().unwrap().contains("has no reference")));

    // The slalom's reference 1000 s late, put back by --truth-time-offset.
    let late = out.path().join("late.csv");
    shifted_truth(&sample("slalom").join("truth.csv"), &late, 1000.0);
    let one = out.path().join("one");
    rcv_est()
        .arg("fuse")
        .arg(sample("slalom"))
        .arg("-o")
        .arg(&one)
        .arg("--truth")
        .arg(&late)
        .args(["--truth-time-offset", "-1000", "--no-smooth", "-q"])
        .assert()
        .success();
    let (a, b) = (summary(&runs.join("slalom")), summary(&one));
    assert_eq!(a["cep"]["n"], b["cep"]["n"]);
    let d = a["cep"]["rms_m"].as_f64().unwrap() - b["cep"]["rms_m"].as_f64().unwrap();
    assert!(d.abs() < 1e-6, "{d}");
}

#[test]
fn no_overlap_names_both_spans_and_the_offset_fixes_it() {
    let d = tempfile::tempdir().unwrap();
    let late = d.path().join("late.csv");
    shifted_truth(&sample("slalom").join("truth.csv"), &late, 40000.0);
    let gps = sample("slalom").join("gps.csv");
    rcv_est()
        .arg("cep")
        .arg("--truth")
        .arg(&late)
        .arg(&gps)
        .assert()
        .code(1)
        .stderr(predicates::str::contains("the trajectory spans 0."))
        .stderr(predicates::str::contains("the reference 40000.000 s"))
        .stderr(predicates::str::contains("--truth-time-offset"));
    let json = |extra: &[&str], truth: &Path| -> serde_json::Value {
        let out = rcv_est()
            .args(["cep", "--json"])
            .args(extra)
            .arg("--truth")
            .arg(truth)
            .arg(&gps)
            .assert()
            .success();
        serde_json::from_slice(&out.get_output().stdout).unwrap()
    };
    let a = json(&[], &sample("slalom").join("truth.csv"));
    let b = json(&["--truth-time-offset", "-40000"], &late);
    assert_eq!(a["n"], b["n"]);
    let dr = a["rms_m"].as_f64().unwrap() - b["rms_m"].as_f64().unwrap();
    assert!(dr.abs() < 1e-6, "{a} vs {b}");
}
