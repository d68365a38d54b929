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

const ALL: [&str; 7] = [
    "trajectory.png",
    "error_time.png",
    "error_scatter.png",
    "error_cdf.png",
    "states.png",
    "heading.png",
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
    for f in ["trajectory.png", "states.png", "heading.png", "nis.png"] {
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
    // All seven figures embedded (truth.csv in the folder is used as the reference).
    assert_eq!(html.matches("src=\"data:image/png;base64,").count(), 7);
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
    assert_eq!(j["figures"].as_array().unwrap().len(), 7);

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
    // Without a reference only the figures that need none are made
    // (trajectory, states, heading, NIS).
    assert_eq!(j["figures"].as_array().unwrap().len(), 4);
    let md = std::fs::read_to_string(d.path().join("report.md")).unwrap();
    assert!(md.contains("| CEP50 (m) | 3.750 | 1.250 |"), "{md}");
    let html = std::fs::read_to_string(d.path().join("report.html")).unwrap();
    assert!(html.contains("<td>3.750</td><td>1.250</td>"));
}

/// Checks that `text` is well-formed XML as plotters writes it (elements,
/// attributes in quotes, no comments or CDATA): every tag closed in order.
/// Returns the element names in document order.
fn xml_elements(text: &str) -> Vec<String> {
    let mut stack: Vec<String> = Vec::new();
    let mut names = Vec::new();
    let mut rest = text.trim_start();
    if rest.starts_with("<?xml") {
        rest = &rest[rest.find("?>").expect("unterminated XML declaration") + 2..];
    }
    while let Some(i) = rest.find('<') {
        let after = &rest[i + 1..];
        // The tag ends at the first '>' outside quotes.
        let (mut q, mut end) = (None, None);
        for (k, c) in after.char_indices() {
            match (q, c) {
                (None, '"') | (None, '\'') => q = Some(c),
                (Some(o), c) if c == o => q = None,
                (None, '>') => {
                    end = Some(k);
                    break;
                }
                _ => {}
            }
        }
        let end = end.expect("unterminated tag");
        let tag = &after[..end];
        if let Some(name) = tag.strip_prefix('/') {
            assert_eq!(
                stack.pop().as_deref(),
                Some(name.trim()),
                "mismatched </{name}>"
            );
        } else {
            let name: String = tag
                .chars()
                .take_while(|c| !c.is_whitespace() && *c != '/')
                .collect();
            assert!(!name.is_empty(), "empty tag");
            names.push(name.clone());
            if !tag.ends_with('/') {
                stack.push(name);
            }
        }
        rest = &after[end + 1..];
    }
    assert!(stack.is_empty(), "unclosed elements: {stack:?}");
    names
}

#[test]
fn plot_svg_writes_valid_svg_documents() {
    let d = tempfile::tempdir().unwrap();
    write_run(d.path());
    let out = d.path().join("fig");
    rcv_est()
        .arg("plot")
        .arg(d.path().join("estimates.csv"))
        .arg("--truth")
        .arg(d.path().join("truth.csv"))
        .args(["--svg", "--size", "900x640", "-o"])
        .arg(&out)
        .assert()
        .success();
    for f in ALL {
        let svg = out.join(f.replace(".png", ".svg"));
        assert!(!out.join(f).exists(), "{f}: --svg wrote a PNG too");
        let text = std::fs::read_to_string(&svg).unwrap();
        let names = xml_elements(&text);
        assert_eq!(names.first().map(String::as_str), Some("svg"), "{f}");
        assert!(
            text.contains("width=\"900\"") && text.contains("height=\"640\""),
            "{f}"
        );
        // Text stays text (searchable, editable in a paper).
        assert!(names.iter().filter(|n| *n == "text").count() >= 5, "{f}");
        assert!(
            names
                .iter()
                .any(|n| n == "polyline" || n == "path" || n == "rect"),
            "{f}"
        );
    }
    // The time axes start at the log's start: the label says so.
    let et = std::fs::read_to_string(out.join("error_time.svg")).unwrap();
    assert!(
        et.contains("Time since the log&apos;s start (s)")
            || et.contains("Time since the log's start (s)")
    );
}

#[test]
fn report_svg_embeds_the_svg_figures() {
    let d = tempfile::tempdir().unwrap();
    write_run(d.path());
    rcv_est()
        .arg("report")
        .arg(d.path())
        .arg("--svg")
        .assert()
        .success();
    let html = std::fs::read_to_string(d.path().join("report.html")).unwrap();
    assert_eq!(html.matches("src=\"data:image/svg+xml;base64,").count(), 7);
    assert!(!html.contains("data:image/png"));
    let md = std::fs::read_to_string(d.path().join("report.md")).unwrap();
    for f in ALL {
        let svg = f.replace(".png", ".svg");
        assert!(md.contains(&format!("(figures/{svg})")), "{svg} not linked");
        xml_elements(&std::fs::read_to_string(d.path().join("figures").join(&svg)).unwrap());
    }
}

mod layout {
    use rcv_est::log::{GpsFix, RefSample};
    use rcv_est::plot::layout::*;
    use rcv_est::plot::{Innovation, PlotData};
    use rcv_est::trajectory::StateRow;

    use super::ll;

    fn fix(t: f64, e: f64, n: f64) -> GpsFix {
        let (lat, lon) = ll(e, n);
        GpsFix {
            t,
            lat,
            lon,
            alt: None,
            course: None,
            speed: None,
            hacc: None,
        }
    }

    /// A drive north at 10 m/s for 100 s on a device clock starting at
    /// 46408.5 s (yaw 90° = north in ENU).
    fn north_drive() -> Vec<StateRow> {
        (0..=1000)
            .map(|i| {
                let t = 46408.5 + i as f64 * 0.1;
                let (lat, lon) = ll(0.0, i as f64);
                StateRow {
                    t,
                    lat,
                    lon,
                    yaw: 90.0,
                    vx: 10.0,
                    sd_yaw: 0.5,
                    ..StateRow::default()
                }
            })
            .collect()
    }

    #[test]
    fn trajectory_axes_cover_every_fix_at_equal_scale() {
        // A 1 km drive north with fixes up to 25 m east and west of it, and
        // one wild fix 10 km east (out of view, on the frame).
        let track: Vec<(f64, f64)> = (0..=100).map(|i| (0.0, 10.0 * i as f64)).collect();
        let mut gps: Vec<(f64, f64)> = (0..=40)
            .map(|i| (if i % 2 == 0 { 25.0 } else { -25.0 }, 25.0 * i as f64))
            .collect();
        gps.push((10_000.0, 500.0));
        let (w, h) = (500, 700);
        let a = trajectory_axes(&track, &[], &gps, w, h);
        for (i, q) in gps.iter().enumerate().take(41) {
            assert!(
                a.x.contains(&q.0) && a.y.contains(&q.1),
                "fix {i} {q:?} outside"
            );
        }
        assert_eq!(a.out_of_view, vec![41]);
        // Equal metres per pixel.
        let (mx, my) = (
            (a.x.end - a.x.start) / w as f64,
            (a.y.end - a.y.start) / h as f64,
        );
        assert!((mx - my).abs() <= 1e-9 * mx, "{mx} vs {my} m/px");
        // Zoomed to the data: 1 km north plus a 3 % pad needs 1060 m over
        // 700 px = 1.514 m/px; the east axis is then 757 m wide, not the
        // ±5 km the wild fix would ask for.
        assert!((my - 1060.0 / 700.0).abs() < 1e-9, "{my}");
    }

    #[test]
    fn time_axes_start_at_the_log_start() {
        let est = north_drive();
        let mut d = PlotData {
            gps: vec![fix(46408.2, 0.0, 0.0), fix(46408.45, 0.0, 2.5)],
            est,
            ..PlotData::default()
        };
        // The earliest sample (a fix before the first estimate row).
        assert_eq!(time_origin(&d), 46408.2);
        // summary.json's log start wins.
        d.log_start = Some(46400.0);
        assert_eq!(time_origin(&d), 46400.0);
    }

    #[test]
    fn rejected_fixes_are_found_from_the_summary_or_the_innovations() {
        let gps: Vec<GpsFix> = (0..40)
            .map(|i| fix(i as f64 * 0.25, 0.0, 2.5 * i as f64))
            .collect();
        let mut d = PlotData {
            est: north_drive(),
            gps,
            rejected_fix_times: vec![0.75, 5.0],
            ..PlotData::default()
        };
        assert_eq!(rejected_fixes(&d), vec![3, 20]);
        // Without the summary: rejected innovations on the filter's clock
        // (the stamp minus a 0.1 s latency) give the same fixes.
        d.rejected_fix_times.clear();
        d.gps_latency_s = 0.1;
        d.innovations = [(0.65, false), (1.9, true), (4.9, false)]
            .iter()
            .map(|(t, ok)| Innovation {
                t: *t,
                sensor: "gps".into(),
                nis: 30.0,
                dof: 2.0,
                accepted: *ok,
            })
            .collect();
        assert_eq!(rejected_fixes(&d), vec![3, 20]);
    }

    #[test]
    fn heading_errors_wrap_across_the_seam() {
        let est: Vec<StateRow> = [(0.0, 179.0), (1.0, -179.0), (2.0, -177.0)]
            .iter()
            .map(|(t, y)| StateRow {
                t: *t,
                yaw: *y,
                sd_yaw: 1.0,
                ..StateRow::default()
            })
            .collect();
        let r = |t: f64, yaw: f64| RefSample {
            t,
            lat: 0.0,
            lon: 0.0,
            alt: None,
            vx: None,
            vy: None,
            yaw: Some(yaw),
            yaw_rate: None,
        };
        // At t = 0.5 the estimate is 180° (midway along the shorter arc)
        // against −178°: 358° wrapped to −2°. At t = 1.5 it is −178° (182°)
        // against 178°: +4°. t = 3 is outside the estimate.
        let e = heading_errors(&est, &[r(0.5, -178.0), r(1.5, 178.0), r(3.0, 0.0)]);
        assert_eq!(e.len(), 2);
        assert!(
            (e[0].err_deg - (180.0 - -178.0 - 360.0)).abs() < 1e-9,
            "{:?}",
            e[0]
        );
        assert!(
            (e[1].err_deg - (-178.0 - 178.0 + 360.0)).abs() < 1e-9,
            "{:?}",
            e[1]
        );
    }

    #[test]
    fn gps_residuals_split_along_and_across_the_heading() {
        // Heading north; the fix at t is 1 m east (right: cross −1 m) and
        // 2 m ahead (along +2 m) of the estimate at t − latency.
        let est = north_drive();
        let t = 46408.5 + 50.0;
        let latency = 0.2;
        // The estimate is at north = 10 m/s × (t − latency − start) = 498 m.
        let g = fix(t, 1.0, 498.0 + 2.0);
        let d = PlotData {
            est,
            gps: vec![g],
            gps_latency_s: latency,
            ..PlotData::default()
        };
        let r = gps_residuals(&d);
        assert_eq!(r.len(), 1);
        assert!((r[0].along - 2.0).abs() < 0.01, "{:?}", r[0]);
        assert!((r[0].cross + 1.0).abs() < 0.01, "{:?}", r[0]);
        assert!(!r[0].rejected);
    }
}
