//! Integration tests: `rcv-est plot` and `rcv-est report` on a synthetic run
//! folder (estimates.csv, truth.csv, innovations.csv, summary.json written here).
use std::fmt::Write as _;
use std::path::Path;

use crate::common::rcv_est;

const LAT0: f64 = 59.65;
const LON0: f64 = 17.93;
/// Earth radius used to place the synthetic points (only needs to be consistent here), m.
const R: f64 = 6_378_137.0;

fn ll(e: f64, n: f64) -> (f64, f64) {
    (
        LAT0 + (n / R).to_degrees(),
        LON0 + (e / (R * LAT0.to_radians().cos())).to_degrees(),
    )
}

/// A 60 s drive east at 10 m/s; the estimate is 0.5 m north of the
/// reference; GPS innovations at 4 Hz with a 10 s outage (t 20–30 s).
fn write_run(dir: &Path) {
    let mut est = String::from(
        "t,x,y,lat,lon,yaw,vx,vy,yaw_rate,beta,sd_x,sd_y,sd_yaw,sd_vx,sd_vy,sd_yaw_rate\n",
    );
    let mut truth = String::from("t,lat,lon,vx,vy,yaw,yaw_rate\n");
    let mut inn = String::from("t,sensor,nis,dof,accepted\n");
    for i in 0..=600 {
        let t = i as f64 * 0.1;
        let e = 10.0 * t;
        let wiggle = 0.2 * (t * 0.7).sin();
        let (lat, lon) = ll(e, 0.5 + wiggle);
        writeln!(
            est,
            "{t:.2},{e:.3},{:.3},{lat:.9},{lon:.9},0,10,0.01,0.001,0.001,0.3,0.3,0.5,0.05,0.02,0.002",
            0.5 + wiggle
        )
        .unwrap();
        if i % 2 == 0 {
            let (lat, lon) = ll(e, 0.0);
            writeln!(truth, "{t:.2},{lat:.10},{lon:.10},10,0,0,0").unwrap();
        }
        if i % 25 == 0 && !(20.0..30.0).contains(&t) {
            let nis = 0.5 + (i % 7) as f64;
            let acc = u8::from(nis < 6.0);
            writeln!(inn, "{t:.2},gps,{nis:.3},2,{acc}").unwrap();
        }
    }
    std::fs::write(dir.join("estimates.csv"), est).unwrap();
    std::fs::write(dir.join("truth.csv"), truth).unwrap();
    std::fs::write(dir.join("innovations.csv"), inn).unwrap();
    std::fs::write(
        dir.join("summary.json"),
        r#"{"log": "/nonexistent/log", "duration_s": 60.0, "samples": {"imu": 6000, "gps": 240},
            "rates_hz": {"imu": 100.0, "gps": 4.0}, "filter": "ukf+kf", "vehicle": "rcv",
            "runtime_s": 0.1, "warnings": ["a <warning> & more"], "rejected_fixes": 3,
            "estimated": {"gps_latency_s": null, "wheel_scale": null, "gyro_bias_rad_s": null, "ay_bias_m_s2": null},
            "version": "0.1.0"}"#,
    )
    .unwrap();
}

/// (width, height) from a PNG's IHDR; panics if the file is not a PNG.
fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    assert_eq!(
        &b[..8],
        b"\x89PNG\r\n\x1a\n",
        "{}: not a PNG",
        path.display()
    );
    assert_eq!(
        &b[12..16],
        b"IHDR",
        "{}: IHDR is not the first chunk",
        path.display()
    );
    let w = u32::from_be_bytes([b[16], b[17], b[18], b[19]]);
    let h = u32::from_be_bytes([b[20], b[21], b[22], b[23]]);
    (w, h)
}

/// Pixels per metre of a PNG's pHYs chunk.
fn png_ppm(path: &Path) -> Option<u32> {
    let b = std::fs::read(path).unwrap();
    let mut i = 8;
    while i + 8 <= b.len() {
        let len = u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]) as usize;
        if &b[i + 4..i + 8] == b"pHYs" {
            return Some(u32::from_be_bytes([
                b[i + 8],
                b[i + 9],
                b[i + 10],
                b[i + 11],
            ]));
        }
        i += 12 + len;
    }
    None
}

const ALL: [&str; 6] = [
    "trajectory.png",
    "error_time.png",
    "error_scatter.png",
    "error_cdf.png",
    "states.png",
    "nis.png",
];

#[test]
fn plot_writes_all_figures_at_the_requested_size_and_dpi() {
    let d = tempfile::tempdir().unwrap();
    write_run(d.path());
    let out = d.path().join("fig");
    rcv_est()
        .arg("plot")
        .arg(d.path().join("estimates.csv"))
        .arg("--truth")
        .arg(d.path().join("truth.csv"))
        .args([
            "--size",
            "900x640",
            "--dpi",
            "120",
            "--error-range",
            "0:2",
            "-o",
        ])
        .arg(&out)
        .assert()
        .success();
    for f in ALL {
        let p = out.join(f);
        assert_eq!(png_size(&p), (900, 640), "{f}");
        // 120 dpi = 120 / 0.0254 = 4724.4 px/m.
        assert_eq!(png_ppm(&p), Some(4724), "{f}");
    }
    // No temporary files left behind.
    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".part-"))
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn plot_without_truth_draws_only_what_needs_none() {
    let d = tempfile::tempdir().unwrap();
    write_run(d.path());
    let out = d.path().join("fig");
    rcv_est()
        .arg("plot")
        .arg(d.path().join("estimates.csv"))
        .arg("-o")
        .arg(&out)
        .assert()
        .success();
    for f in ["trajectory.png", "states.png", "nis.png"] {
        assert_eq!(png_size(&out.join(f)), (1280, 800), "{f}");
    }
    for f in ["error_time.png", "error_scatter.png", "error_cdf.png"] {
        assert!(!out.join(f).exists(), "{f} drawn without a reference");
    }
}

#[test]
fn plot_refuses_to_overwrite_without_force() {
    let d = tempfile::tempdir().unwrap();
    write_run(d.path());
    let out = d.path().join("fig");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("states.png"), b"keep me").unwrap();
    rcv_est()
        .arg("plot")
        .arg(d.path().join("estimates.csv"))
        .arg("-o")
        .arg(&out)
        .assert()
        .code(1)
        .stderr(predicates::str::contains("states.png").and(predicates::str::contains("--force")));
    // Nothing was drawn: the check comes before any figure.
    assert_eq!(std::fs::read(out.join("states.png")).unwrap(), b"keep me");
    assert!(!out.join("trajectory.png").exists());
    rcv_est()
        .arg("plot")
        .arg(d.path().join("estimates.csv"))
        .arg("-o")
        .arg(&out)
        .arg("--force")
        .assert()
        .success();
    assert_eq!(png_size(&out.join("states.png")), (1280, 800));
}

#[test]
fn plot_bad_options_are_usage_errors() {
    let d = tempfile::tempdir().unwrap();
    write_run(d.path());
    for bad in [
        ["--size", "12x"],
        ["--size", "100x100"],
        ["--error-range", "3:1"],
        ["--error-range", "abc"],
    ] {
        rcv_est()
            .arg("plot")
            .arg(d.path().join("estimates.csv"))
            .args(bad)
            .arg("-o")
            .arg(d.path().join("fig"))
            .assert()
            .code(2);
    }
    // A dpi too high for the figure size is refused with a message (exit 1).
    rcv_est()
        .arg("plot")
        .arg(d.path().join("estimates.csv"))
        .args(["--size", "400x300", "--dpi", "300", "-o"])
        .arg(d.path().join("fig"))
        .assert()
        .code(1)
        .stderr(predicates::str::contains("too small"));
}

#[test]
fn plot_names_the_bad_cell_of_innovations() {
    let d = tempfile::tempdir().unwrap();
    write_run(d.path());
    std::fs::write(
        d.path().join("innovations.csv"),
        "t,sensor,nis,dof,accepted\n1.0,gps,2.0,2,1\n1.25,gps,2.0,2,maybe\n",
    )
    .unwrap();
    rcv_est()
        .arg("plot")
        .arg(d.path().join("estimates.csv"))
        .arg("-o")
        .arg(d.path().join("fig"))
        .assert()
        .code(1)
        .stderr(
            predicates::str::contains("innovations.csv:3")
                .and(predicates::str::contains("accepted")),
        );
}

use predicates::prelude::PredicateBooleanExt;

#[test]
fn report_is_self_contained_and_machine_readable() {
    let d = tempfile::tempdir().unwrap();
    write_run(d.path());
    rcv_est().arg("report").arg(d.path()).assert().success();
    let html = std::fs::read_to_string(d.path().join("report.html")).unwrap();
    // No external references: every src/href is a data URI or an anchor.
    for attr in ["src=\"", "href=\""] {
        for (i, _) in html.match_indices(attr) {
            let rest = &html[i + attr.len()..];
            assert!(
                rest.starts_with("data:") || rest.starts_with('#'),
                "external {attr}: {}",
                &rest[..rest.len().min(60)]
            );
        }
    }
    assert!(!html.contains("http://") && !html.contains("https://"));
    assert!(!html.contains("<link") && !html.contains("<script"));
    // All six figures embedded (truth.csv in the folder is used as the reference).
    assert_eq!(html.matches("src=\"data:image/png;base64,").count(), 6);
    // Text from the summary is escaped.
    assert!(html.contains("a &lt;warning&gt; &amp; more"));

    let md = std::fs::read_to_string(d.path().join("report.md")).unwrap();
    for f in ALL {
        assert!(md.contains(&format!("(figures/{f})")), "{f} not referenced");
        assert_eq!(png_size(&d.path().join("figures").join(f)), (1280, 800));
    }

    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("report.json")).unwrap())
            .unwrap();
    for k in [
        "report_version",
        "run",
        "accuracy",
        "warnings",
        "rejected_fixes",
        "nis",
        "figures",
        "notes",
    ] {
        assert!(j.get(k).is_some(), "report.json lacks {k}");
    }
    for k in ["log", "vehicle", "config", "version", "filter"] {
        assert!(j["run"].get(k).is_some(), "report.json run lacks {k}");
    }
    assert_eq!(j["run"]["vehicle"], "rcv");
    assert_eq!(j["rejected_fixes"], 3);
    assert_eq!(j["warnings"][0], "a <warning> & more");
    // The estimate is 0.5 m + 0.2 sin(0.7 t) m north of the reference: its
    // horizontal error lies between 0.3 and 0.7 m at every epoch.
    let est = &j["accuracy"]["estimate"];
    let cep50 = est["cep50_m"].as_f64().unwrap();
    let max = est["max_m"].as_f64().unwrap();
    assert!((0.3..=0.7).contains(&cep50), "{cep50}");
    assert!((0.69..=0.701).contains(&max), "{max}");
    // NIS: 3 of every 7 updates have NIS ≥ 6 and are rejected; dof 2.
    assert_eq!(j["nis"]["gps"]["dof"], 2.0);
    assert!(j["nis"]["gps"]["rejected"].as_u64().unwrap() > 0);
    assert_eq!(j["figures"].as_array().unwrap().len(), 6);

    // A second report keeps the figures and refuses to overwrite the report.
    rcv_est()
        .arg("report")
        .arg(d.path())
        .assert()
        .code(1)
        .stderr(predicates::str::contains("report.html").and(predicates::str::contains("--force")));
    rcv_est()
        .arg("report")
        .arg(d.path())
        .arg("--force")
        .assert()
        .success();
}

#[test]
fn report_of_a_folder_that_is_neither_says_to_fuse_first() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("notes.txt"), "not a log\n").unwrap();
    rcv_est()
        .arg("report")
        .arg(d.path())
        .assert()
        .code(1)
        .stderr(predicates::str::contains("rcv-est fuse"));
}

/// `report LOG` runs `fuse` first, then writes the report into `-o DIR`.
#[test]
fn report_of_a_log_fuses_first() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("run");
    let log = crate::common::sample("circle");
    rcv_est()
        .arg("report")
        .arg(&log)
        .arg("--truth")
        .arg(log.join("truth.csv"))
        .arg("-o")
        .arg(&out)
        .assert()
        .success();
    for f in [
        "estimates.csv",
        "summary.json",
        "report.html",
        "report.md",
        "report.json",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    // A log that cannot be fused is exit 1 naming the missing file.
    std::fs::write(d.path().join("imu.csv"), "t,ay,gz\n0,0,0\n").unwrap();
    rcv_est()
        .arg("report")
        .arg(d.path())
        .arg("-o")
        .arg(d.path().join("run2"))
        .assert()
        .code(1)
        .stderr(predicates::str::contains("wheels.csv"));
}

#[test]
fn chi2_quantiles_against_tables() {
    use rcv_est::stats::chi2_quantile;
    // NIST/SEMATECH e-Handbook 1.3.6.7.4: χ²₄(0.99) = 13.277, χ²₆(0.95) = 12.592;
    // χ²₂(0.95) = −2 ln 0.05 = 5.99146.
    assert!((chi2_quantile(0.99, 4.0) - 13.277).abs() < 6e-4);
    assert!((chi2_quantile(0.95, 6.0) - 12.592).abs() < 6e-4);
    assert!((chi2_quantile(0.95, 2.0) + 2.0 * 0.05f64.ln()).abs() < 1e-9);
}

#[test]
fn report_takes_the_accuracy_table_from_summary_json() {
    let d = tempfile::tempdir().unwrap();
    write_run(d.path());
    // No truth in the folder: the numbers can only come from the summary.
    std::fs::remove_file(d.path().join("truth.csv")).unwrap();
    std::fs::write(
        d.path().join("summary.json"),
        r#"{"log": "x", "vehicle": "rav4", "warnings": [], "rejected_fixes": 0,
            "cep": {"n": 10, "cep50_m": 1.25, "cep95_m": 2.5},
            "cep_raw_gps": {"n": 9, "cep50_m": 3.75, "cep95_m": 7.5}}"#,
    )
    .unwrap();
    rcv_est().arg("report").arg(d.path()).assert().success();
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("report.json")).unwrap())
            .unwrap();
    assert_eq!(j["accuracy"]["estimate"]["cep50_m"], 1.25);
    assert_eq!(j["accuracy"]["raw_gps"]["cep95_m"], 7.5);
    // Without a reference only the figures that need none are made.
    assert_eq!(j["figures"].as_array().unwrap().len(), 3);
    let md = std::fs::read_to_string(d.path().join("report.md")).unwrap();
    assert!(md.contains("| CEP50 (m) | 3.750 | 1.250 |"), "{md}");
    let html = std::fs::read_to_string(d.path().join("report.html")).unwrap();
    assert!(html.contains("<td>3.750</td><td>1.250</td>"));
}
