//! Integration tests: `summary.json` says what was compared with what
//! (absolute paths, reference, command, date, span), `report RUN_DIR` works
//! from another directory, falls back to the stored accuracy when the
//! reference has moved, and `fuse --force` removes a stale report.
use std::path::Path;

use crate::common::{rcv_est, sample};

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn summary_names_its_inputs_and_report_finds_them_from_elsewhere() {
    let d = tempfile::tempdir().unwrap();
    let log = d.path().join("circle");
    std::fs::create_dir(&log).unwrap();
    for f in std::fs::read_dir(sample("circle")).unwrap() {
        let f = f.unwrap().path();
        if f.is_file() {
            std::fs::copy(&f, log.join(f.file_name().unwrap())).unwrap();
        }
    }
    // The reference away from the log, so that only `truth` can find it.
    let truth = d.path().join("ref.csv");
    std::fs::rename(log.join("truth.csv"), &truth).unwrap();
    // Relative paths, from the temporary folder.
    rcv_est()
        .current_dir(d.path())
        .args(["fuse", "circle", "--truth", "ref.csv", "-o", "run", "-q"])
        .assert()
        .success();
    let run = d.path().join("run");
    let s = json(&run.join("summary.json"));
    let abs = |k: &str| {
        let p = s[k].as_str().unwrap_or_else(|| panic!("no {k}: {s}"));
        assert!(Path::new(p).is_absolute(), "{k} = {p}");
        std::fs::canonicalize(p).unwrap()
    };
    assert_eq!(abs("log"), std::fs::canonicalize(&log).unwrap());
    assert_eq!(abs("truth"), std::fs::canonicalize(&truth).unwrap());
    assert_eq!(abs("out_dir"), std::fs::canonicalize(&run).unwrap());
    let cmd = s["command"].as_str().unwrap();
    assert!(cmd.contains("fuse circle --truth ref.csv -o run"), "{cmd}");
    let date = s["date_utc"].as_str().unwrap();
    assert!(
        date.len() == 20 && date.ends_with('Z') && &date[10..11] == "T",
        "{date}"
    );
    let span = s["log_span_s"].as_array().unwrap();
    let (a, b) = (span[0].as_f64().unwrap(), span[1].as_f64().unwrap());
    assert!(
        (b - a - s["duration_s"].as_f64().unwrap()).abs() < 1e-9,
        "{s}"
    );
    let cep = s["cep"]["cep50_m"].as_f64().unwrap();

    // From another directory: the log and the reference are found.
    let elsewhere = tempfile::tempdir().unwrap();
    rcv_est()
        .current_dir(elsewhere.path())
        .arg("report")
        .arg(&run)
        .arg("-q")
        .assert()
        .success();
    let r = json(&run.join("report.json"));
    assert_eq!(r["accuracy"]["estimate"]["cep50_m"].as_f64(), Some(cep));
    // The raw GPS column is summary.json's (one definition).
    assert_eq!(r["accuracy"]["raw_gps"], s["cep_raw_gps"]);
    assert!(r["notes"].as_array().unwrap().is_empty(), "{r}");
    let html = std::fs::read_to_string(run.join("report.html")).unwrap();
    for text in ["ref.csv", "Configuration", "log span", "Filter consistency"] {
        assert!(html.contains(text), "report.html lacks {text}");
    }
    assert!(
        ["consistent", "overconfident", "underconfident"]
            .iter()
            .any(|v| html.contains(v)),
        "no verdict"
    );
    // Eight figures: trajectory, error over time, scatter, CDF, states,
    // heading, NIS, sensor errors (SPEC section 6).
    assert_eq!(html.matches("src=\"data:image/png;base64,").count(), 8);

    // The reference has moved: the table is summary.json's, a note says so.
    std::fs::remove_file(&truth).unwrap();
    rcv_est()
        .current_dir(elsewhere.path())
        .arg("report")
        .arg(&run)
        .args(["--force", "-q"])
        .assert()
        .success();
    let r = json(&run.join("report.json"));
    assert_eq!(r["accuracy"]["estimate"]["cep50_m"].as_f64(), Some(cep));
    let notes = r["notes"].to_string();
    assert!(notes.contains("not found"), "{notes}");

    // A re-run with --force leaves no report of the earlier estimates.
    assert!(run.join("report.html").is_file());
    rcv_est()
        .current_dir(d.path())
        .args(["fuse", "circle", "-o", "run", "--force", "-q"])
        .assert()
        .success();
    for f in [
        "report.html",
        "report.md",
        "report.json",
        "figures/trajectory.png",
        "figures/sensor_errors.png",
    ] {
        assert!(!run.join(f).exists(), "{f} left from the earlier run");
    }
    assert!(run.join("estimates.csv").is_file());
    // No reference this time: no `truth` key.
    assert!(json(&run.join("summary.json")).get("truth").is_none());
}
