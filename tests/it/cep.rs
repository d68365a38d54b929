//! Integration tests: accuracy metrics and `rcv-est cep` (SPEC section 5).
//!
//! Expected numbers come from closed forms (circle, Rayleigh quantiles),
//! hand-decoded sentences, or measurements made outside this program (the
//! comma2k19 README and an independent numpy computation).
use std::path::{Path, PathBuf};

use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use rcv_est::geo::LocalFrame;
use rcv_est::io::ReadOptions;
use rcv_est::log::RefSample;
use rcv_est::metrics::cep::{evaluate, CepOptions, TrackPoint};
use rcv_est::trajectory::StateRow;

use crate::common::{close, rcv_est, sample};

const LAT0: f64 = 59.65;
const LON0: f64 = 17.93;

fn fixture(name: &str) -> PathBuf {
    crate::common::root().join("tests/fixtures/cep").join(name)
}

fn rav4(file: &str) -> PathBuf {
    sample("comma2k19-rav4").join(file)
}

/// A reference driving along the frame's x at 1 m/s, one sample a second.
fn straight_reference(f: &LocalFrame, n: usize) -> Vec<RefSample> {
    (0..n)
        .map(|i| {
            let (lat, lon) = f.to_geodetic(i as f64, 0.0);
            RefSample::at(i as f64, lat, lon)
        })
        .collect()
}

/// Writes a truth CSV (SPEC section 2) with 10-decimal lat/lon (0.01 mm).
fn write_truth(path: &Path, refs: &[RefSample]) {
    let mut s = String::from("t,lat,lon,vx,vy,yaw,yaw_rate\n");
    for r in refs {
        s.push_str(&format!(
            "{:.6},{:.10},{:.10},{},{},{},{}\n",
            r.t,
            r.lat,
            r.lon,
            r.vx.unwrap_or(1.0),
            r.vy.unwrap_or(0.0),
            r.yaw.unwrap_or(0.0),
            r.yaw_rate.unwrap_or(0.0)
        ));
    }
    std::fs::write(path, s).unwrap();
}

#[test]
fn errors_on_a_circle() {
    // Errors of length r at 360 equally spaced angles: every |e| = r, so
    // CEP50 = CEP95 = RMS = max = r; mean cos² = mean sin² = 1/2, so
    // σx = σy = r/√2 and eq. 2.37 = (0.62 + 0.56)·r/√2.
    let f = LocalFrame::new(LAT0, LON0, 0.0, 0.0);
    let r = 1.7;
    let refs = straight_reference(&f, 360);
    let traj: Vec<TrackPoint> = (0..360)
        .map(|i| {
            let a = (i as f64).to_radians();
            let (lat, lon) = f.to_geodetic(i as f64 + r * a.cos(), r * a.sin());
            TrackPoint::at(i as f64, lat, lon)
        })
        .collect();
    let a = evaluate(&traj, &refs, &CepOptions::default())
        .unwrap()
        .accuracy;
    let s = r / 2f64.sqrt();
    assert_eq!(a.n, 360);
    for (got, want) in [
        (a.cep50_m, r),
        (a.cep95_m, r),
        (a.rms_m, r),
        (a.max_m, r),
        (a.drms2_m, 2.0 * r),
        (a.sigma_x_m, s),
        (a.sigma_y_m, s),
        (a.cep_m, 1.18 * s),
        (a.along_rms_m, s),
        (a.cross_rms_m, s),
        (a.mean_x_m, 0.0),
        (a.mean_y_m, 0.0),
    ] {
        assert!((got - want).abs() < 1e-6, "{got} vs {want}: {a:?}");
    }
    assert_eq!(a.time_offset_s, 0.0);
    assert!(a.nees_mean.is_none());
}

#[test]
fn normal_errors_of_known_sigma() {
    // Circular normal errors, σ = 1.5 m per axis: |e| is Rayleigh, median
    // σ√(2 ln 2), 95th percentile σ√(2 ln 20), DRMS σ√2. With N = 20 000 the
    // standard errors are 0.85σ/√N, 1.8σ/√N and 0.71σ/√N; allow 4 of them.
    let f = LocalFrame::new(LAT0, LON0, 0.0, 0.0);
    let n = 20_000;
    let sigma = 1.5;
    let refs = straight_reference(&f, n);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let d = Normal::new(0.0, sigma).unwrap();
    let traj: Vec<TrackPoint> = (0..n)
        .map(|i| {
            let (lat, lon) = f.to_geodetic(i as f64 + d.sample(&mut rng), d.sample(&mut rng));
            TrackPoint::at(i as f64, lat, lon)
        })
        .collect();
    let a = evaluate(&traj, &refs, &CepOptions::default())
        .unwrap()
        .accuracy;
    let se = sigma / (n as f64).sqrt();
    let med = sigma * (2.0 * 2f64.ln()).sqrt();
    let p95 = sigma * (2.0 * 20f64.ln()).sqrt();
    assert!((a.cep50_m - med).abs() < 4.0 * 0.85 * se, "{a:?}");
    assert!((a.cep95_m - p95).abs() < 4.0 * 1.8 * se, "{a:?}");
    assert!(
        (a.rms_m - sigma * 2f64.sqrt()).abs() < 4.0 * 0.71 * se,
        "{a:?}"
    );
    // σ per axis: standard error σ/√(2N).
    assert!(
        (a.sigma_x_m - sigma).abs() < 4.0 * se / 2f64.sqrt(),
        "{a:?}"
    );
    assert!(
        (a.sigma_y_m - sigma).abs() < 4.0 * se / 2f64.sqrt(),
        "{a:?}"
    );
    // Bias: standard error σ/√N.
    assert!(a.mean_x_m.abs() < 4.0 * se && a.mean_y_m.abs() < 4.0 * se);
    // Eq. 2.37 for a circular error is 1.18σ, 0.2 % above the exact 1.1774σ.
    assert!((a.cep_m - 1.18 * sigma).abs() < 0.02 * sigma, "{a:?}");
}

#[test]
fn elliptical_errors_cep_matches_rand234() {
    // σx = 2, σy = 1 (ratio 0.5, where eq. 2.37 is good to 0.5 %):
    // eq. 2.37 = 0.62·1 + 0.56·2 = 1.74 m, and the empirical median must be
    // close to it (sampling error ~0.5 % at N = 20 000; allow 2 %).
    let f = LocalFrame::new(LAT0, LON0, 0.0, 0.0);
    let n = 20_000;
    let refs = straight_reference(&f, n);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let (dx, dy) = (
        Normal::new(0.0, 2.0).unwrap(),
        Normal::new(0.0, 1.0).unwrap(),
    );
    let traj: Vec<TrackPoint> = (0..n)
        .map(|i| {
            let (lat, lon) = f.to_geodetic(i as f64 + dx.sample(&mut rng), dy.sample(&mut rng));
            TrackPoint::at(i as f64, lat, lon)
        })
        .collect();
    let a = evaluate(&traj, &refs, &CepOptions::default())
        .unwrap()
        .accuracy;
    assert!(close(a.cep_m, 1.74, 0.02, 0.0), "{a:?}");
    assert!(close(a.cep50_m, 1.74, 0.02, 0.0), "{a:?}");
    assert!(close(a.sigma_x_m, 2.0, 0.02, 0.0) && close(a.sigma_y_m, 1.0, 0.02, 0.0));
}

#[test]
fn interpolation_between_hand_computed_points() {
    // Trajectory samples at t = 0 s (0, 0) and t = 10 s (10, 4) m; reference
    // epochs at t = 2.5 s and 7.5 s at x = 2.5 and 7.5, y = 0: interpolated
    // trajectory (2.5, 1.0) and (7.5, 3.0) → errors (0, 1) and (0, 3).
    // Epochs at t = −1 s and 11 s are outside the trajectory: dropped.
    let f = LocalFrame::new(LAT0, LON0, 0.0, 0.0);
    let refs: Vec<RefSample> = [-1.0, 2.5, 7.5, 11.0]
        .iter()
        .map(|&t| {
            let (lat, lon) = f.to_geodetic(t * 1.0, 0.0);
            RefSample::at(t, lat, lon)
        })
        .collect();
    let p = |t: f64, x: f64, y: f64| {
        let (lat, lon) = f.to_geodetic(x, y);
        TrackPoint::at(t, lat, lon)
    };
    let traj = [p(0.0, 0.0, 0.0), p(10.0, 10.0, 4.0)];
    let ev = evaluate(&traj, &refs, &CepOptions::default()).unwrap();
    assert_eq!(ev.accuracy.n, 2);
    assert_eq!(ev.errors[0].t, 2.5);
    assert!(ev.errors[0].ex.abs() < 1e-6 && (ev.errors[0].ey - 1.0).abs() < 1e-6);
    assert!(ev.errors[1].ex.abs() < 1e-6 && (ev.errors[1].ey - 3.0).abs() < 1e-6);
    // RMS = √((1 + 9)/2) = √5; median of {1, 3} = 2.
    assert!((ev.accuracy.rms_m - 5f64.sqrt()).abs() < 1e-6);
    assert!((ev.accuracy.cep50_m - 2.0).abs() < 1e-6);
}

#[test]
fn nmea_fixture_decodes_by_hand() {
    let r = rcv_est::io::reference::read_reference(&fixture("drive.nmea"), &ReadOptions::default())
        .unwrap()
        .samples;
    assert_eq!(r.len(), 3);
    // 4807.038' N = 48° + 7.038/60 = 48.1173°; 01131.000' E = 11.516 667°.
    assert!((r[0].lat - 48.1173).abs() < 1e-9);
    assert!((r[0].lon - 11.516_666_667).abs() < 1e-8);
    // 4807.050' → 48.1175°.
    assert!((r[2].lat - 48.1175).abs() < 1e-9);
    // 12:35:19 = 45 319 s of the day; 1 s steps.
    assert!((r[0].t - 45_319.0).abs() < 1e-9 && (r[2].t - 45_321.0).abs() < 1e-9);
    // RMC: 22.4 kn = 11.523 6 m/s; course 84.4° → ENU yaw 5.6°.
    assert!((r[0].vx.unwrap() - 22.4 * 0.514_444_444).abs() < 1e-6);
    assert!((r[0].yaw.unwrap() - 5.6).abs() < 1e-9);
    // GGA height 545.4 m MSL + 46.9 m geoid = 592.3 m ellipsoidal.
    assert!((r[0].alt.unwrap() - 592.3).abs() < 1e-9);
}

#[test]
fn vbo_fixture_west_positive_longitude() {
    let r = rcv_est::io::reference::read_reference(&fixture("run.vbo"), &ReadOptions::default())
        .unwrap()
        .samples;
    assert_eq!(r.len(), 3);
    // 3579.000' = 59.65° N; −1075.8' west-positive = 17.93° E.
    assert!((r[0].lat - 59.65).abs() < 1e-12);
    assert!((r[0].lon - 17.93).abs() < 1e-12);
    assert!((r[1].lat - (3579.0006 / 60.0)).abs() < 1e-12);
    assert!((r[0].t - 32_400.0).abs() < 1e-6); // 09:00:00
    assert!((r[0].vx.unwrap() - 40.0 / 3.6).abs() < 1e-12);
    assert!((r[0].yaw.unwrap() - 90.0).abs() < 1e-9); // heading north
}

#[test]
fn vbo_scored_against_itself_via_cli() {
    // The VBO against itself: all errors zero, exit 0, even with --max-cep 0.
    let v = fixture("run.vbo");
    let out = rcv_est()
        .args(["cep", "--json", "--max-cep", "0", "--truth"])
        .arg(&v)
        .arg(&v)
        .assert()
        .success();
    let j: serde_json::Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    assert_eq!(j["n"], 3);
    assert!(j["rms_m"].as_f64().unwrap() < 1e-9);
}

/// Reads the RAV4 sample's raw u-blox fixes and reference.
fn rav4_eval(opts: &CepOptions) -> rcv_est::metrics::cep::Evaluation {
    let m = ReadOptions::default();
    let truth = rcv_est::io::reference::read_reference(&rav4("truth.csv"), &m)
        .unwrap()
        .samples;
    let track = rcv_est::io::track::read_track(&rav4("gps.csv"), &m).unwrap();
    assert_eq!(track.kind, rcv_est::io::track::TrackKind::Gps);
    evaluate(&track.points, &truth, opts).unwrap()
}

#[test]
fn rav4_raw_gps_scores() {
    // The sample's README measured RMS 1.47 m and median 1.43 m (at the
    // fixes' own times; here at the reference's 20 Hz epochs). An
    // independent numpy computation at the reference epochs gives RMS
    // 1.483 m, median 1.449 m, σ (along, across) = (1.43, 0.40) m and
    // eq. 2.37 = 0.62·σmin + 0.56·σmax = 1.05 m. The README's 1.12 m is
    // 0.62·σmax + 0.56·σmin of the same σ's: checked too, to tie them.
    let a = rav4_eval(&CepOptions::default()).accuracy;
    assert!(close(a.rms_m, 1.47, 0.03, 0.0), "{a:?}");
    assert!(close(a.cep50_m, 1.43, 0.03, 0.0), "{a:?}");
    assert!(close(a.cep_m, 1.05, 0.03, 0.0), "{a:?}");
    let swapped = 0.62 * a.sigma_x_m.max(a.sigma_y_m) + 0.56 * a.sigma_x_m.min(a.sigma_y_m);
    assert!(close(swapped, 1.12, 0.03, 0.0), "{swapped}");
    // Mostly along-track (the 0.1 s latency at 15 m/s): x is along.
    assert!(a.sigma_x_m > 3.0 * a.sigma_y_m, "{a:?}");
    assert!(a.along_rms_m > 3.0 * a.cross_rms_m, "{a:?}");
    assert!(a.mean_x_m < -1.0, "fixes lag behind the reference: {a:?}");
    assert!(a.n > 1100 && a.n <= 1200, "{a:?}");
}

#[test]
fn rav4_estimated_offset_finds_the_latency() {
    // README: the fixes lag the reference by about 0.1 s; shifting them
    // 0.1 s earlier brings the median to 0.54 m. A brute-force numpy scan
    // (1 ms steps) puts the RMS minimum at −0.083 s (RMS 0.454 m).
    let opts = CepOptions {
        estimate_offset: true,
        ..CepOptions::default()
    };
    let a = rav4_eval(&opts).accuracy;
    assert!((a.time_offset_s + 0.083).abs() < 0.005, "{a:?}");
    assert!(close(a.rms_m, 0.454, 0.03, 0.0), "{a:?}");
    assert!(a.cep50_m < 0.6, "{a:?}");
}

#[test]
fn rav4_cli_json_and_thresholds() {
    let out = rcv_est()
        .args(["cep", "--json", "--truth"])
        .arg(rav4("truth.csv"))
        .arg(rav4("gps.csv"))
        .assert()
        .success();
    let j: serde_json::Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    for k in [
        "n",
        "cep_m",
        "cep50_m",
        "cep95_m",
        "rms_m",
        "drms2_m",
        "max_m",
        "sigma_x_m",
        "sigma_y_m",
        "mean_x_m",
        "mean_y_m",
        "along_rms_m",
        "cross_rms_m",
        "nees_mean",
        "time_offset_s",
    ] {
        assert!(j.get(k).is_some(), "missing {k}: {j}");
    }
    assert!(j["nees_mean"].is_null());
    assert!(close(j["rms_m"].as_f64().unwrap(), 1.47, 0.03, 0.0));
    // CEP ≈ 1.05 m: --max-cep 1.0 fails (exit 3), 1.2 passes.
    rcv_est()
        .args(["cep", "--max-cep", "1.0", "--truth"])
        .arg(rav4("truth.csv"))
        .arg(rav4("gps.csv"))
        .assert()
        .code(3)
        .stderr(predicates::str::contains("exceeds"));
    rcv_est()
        .args([
            "cep",
            "-q",
            "--max-cep",
            "1.2",
            "--max-rms",
            "1.6",
            "--truth",
        ])
        .arg(rav4("truth.csv"))
        .arg(rav4("gps.csv"))
        .assert()
        .success();
    rcv_est()
        .args(["cep", "--max-rms", "1.4", "--truth"])
        .arg(rav4("truth.csv"))
        .arg(rav4("gps.csv"))
        .assert()
        .code(3);
    // The human table names the EST and shows the headline numbers.
    rcv_est()
        .args(["cep", "--truth"])
        .arg(rav4("truth.csv"))
        .arg(rav4("gps.csv"))
        .assert()
        .success()
        .stdout(predicates::str::contains("CEP50"))
        .stdout(predicates::str::contains("gps.csv"));
}

#[test]
fn rav4_cli_estimate_offset() {
    let out = rcv_est()
        .args(["cep", "--json", "--estimate-offset", "--truth"])
        .arg(rav4("truth.csv"))
        .arg(rav4("gps.csv"))
        .assert()
        .success();
    let j: serde_json::Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    let dt = j["time_offset_s"].as_f64().unwrap();
    assert!((dt + 0.083).abs() < 0.005, "{j}");
}

/// A truth CSV and an estimates.csv offset by (0, 2) m with sd (1, 2) m.
fn estimate_files(dir: &Path) -> (PathBuf, PathBuf) {
    let f = LocalFrame::new(LAT0, LON0, 0.0, 0.0);
    let refs: Vec<RefSample> = (0..50)
        .map(|i| {
            let (lat, lon) = f.to_geodetic(i as f64, 0.0);
            RefSample {
                vx: Some(1.0),
                yaw_rate: Some(0.0),
                ..RefSample::at(i as f64, lat, lon)
            }
        })
        .collect();
    let rows: Vec<StateRow> = (0..99)
        .map(|i| {
            let t = i as f64 * 0.5;
            let (lat, lon) = f.to_geodetic(t, 2.0);
            StateRow {
                t,
                x: t,
                y: 2.0,
                lat,
                lon,
                vx: 1.5,
                yaw_rate: 0.1,
                sd_x: 1.0,
                sd_y: 2.0,
                ..StateRow::default()
            }
        })
        .collect();
    let truth = dir.join("truth.csv");
    let est = dir.join("estimates.csv");
    write_truth(&truth, &refs);
    rcv_est::io::estimates::write_estimates_csv(&est, &rows, false).unwrap();
    (truth, est)
}

#[test]
fn estimates_nees_and_velocities_via_cli() {
    // Error (0, 2) m everywhere with P = diag(1, 4): eᵀP⁻¹e = 4/4 = 1.
    // vx 1.5 vs 1.0 → 0.5 m/s; yaw rate 0.1 vs 0 → 0.1 rad/s.
    // Epochs t = 0..49 s, all inside the estimate's 0..49 s.
    let d = tempfile::tempdir().unwrap();
    let (truth, est) = estimate_files(d.path());
    let out = rcv_est()
        .args(["cep", "--json", "--vx", "--yaw-rate", "--truth"])
        .arg(&truth)
        .arg(&est)
        .assert()
        .success();
    let j: serde_json::Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    let g = |k: &str| j[k].as_f64().unwrap_or(f64::NAN);
    assert_eq!(j["n"], 50);
    assert!((g("nees_mean") - 1.0).abs() < 1e-3, "{j}");
    assert!((g("mean_y_m") - 2.0).abs() < 1e-3, "{j}");
    assert!((g("cross_rms_m") - 2.0).abs() < 1e-3, "{j}");
    assert!((g("rms_vx") - 0.5).abs() < 1e-9, "{j}");
    assert!((g("rms_yaw_rate") - 0.1).abs() < 1e-9, "{j}");
    assert!(j.get("rms_vy").is_none(), "not asked: {j}");
}

#[test]
fn several_ests_give_an_array_and_a_failure_exits_1() {
    let d = tempfile::tempdir().unwrap();
    let (truth, est) = estimate_files(d.path());
    let bad = d.path().join("gps.csv");
    std::fs::write(&bad, "t,lat,lon\n0,59.65,17.93\n1,59.65x,17.93\n").unwrap();
    let out = rcv_est()
        .args(["cep", "--json", "--truth"])
        .arg(&truth)
        .arg(&est)
        .arg(&bad)
        .assert()
        .code(1)
        .stderr(predicates::str::contains("gps.csv:3"))
        .stderr(predicates::str::contains("`lat`"));
    let j: serde_json::Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    let a = j.as_array().unwrap();
    assert_eq!(a.len(), 2);
    assert!(a[0]["file"].as_str().unwrap().ends_with("estimates.csv"));
    assert_eq!(a[0]["n"], 50);
    assert!(a[1]["error"].as_str().unwrap().contains("gps.csv:3"));
}

#[test]
fn bad_reference_names_file_line_field() {
    let d = tempfile::tempdir().unwrap();
    let body = "GPGGA,123520,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,";
    let nmea = d.path().join("ref.nmea");
    // A wrong checksum on line 2.
    std::fs::write(
        &nmea,
        format!("$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47\n${body}*00\n"),
    )
    .unwrap();
    rcv_est()
        .args(["cep", "--strict-nmea", "--truth"])
        .arg(&nmea)
        .arg(fixture("run.vbo"))
        .assert()
        .code(1)
        .stderr(predicates::str::contains("ref.nmea:2"))
        .stderr(predicates::str::contains("checksum"));
    // Without --strict-nmea the sentence is skipped, named in a warning.
    rcv_est()
        .args(["cep", "--truth"])
        .arg(&nmea)
        .arg(&nmea)
        .assert()
        .success()
        .stderr(predicates::str::contains("warning: "))
        .stderr(predicates::str::contains("line 2: GGA: wrong checksum"));
    // No overlap in time: a clear message, exit 1.
    rcv_est()
        .args(["cep", "--truth"])
        .arg(fixture("drive.nmea"))
        .arg(fixture("run.vbo"))
        .assert()
        .code(1)
        .stderr(predicates::str::contains("time span"));
}

#[test]
fn truncated_mcap_est_is_refused_with_its_offset() {
    let d = tempfile::tempdir().unwrap();
    let m = d.path().join("est.mcap");
    std::fs::write(&m, b"\x89MCAP0\r\n").unwrap();
    rcv_est()
        .args(["cep", "--truth"])
        .arg(fixture("run.vbo"))
        .arg(&m)
        .assert()
        .code(1)
        .stderr(predicates::str::contains("est.mcap"))
        .stderr(predicates::str::contains("byte offset 8"));
}

/// Runs `evo_ape`, if installed; `None` when it is not (and CI is not set).
fn evo_ape_rmse(reference: &Path, estimate: &Path) -> Option<f64> {
    let probe = std::process::Command::new("evo_ape").arg("--help").output();
    if !probe.as_ref().is_ok_and(|o| o.status.success()) {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI is set but evo_ape is not on PATH (pip install evo)"
        );
        eprintln!("skipping the evo cross-check: evo_ape not on PATH (pip install evo)");
        return None;
    }
    let out = std::process::Command::new("evo_ape")
        .args(["tum"])
        .arg(reference)
        .arg(estimate)
        .args(["--t_max_diff", "0.001", "--no_warnings"])
        .output()
        .expect("run evo_ape");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "evo_ape failed: {text}");
    text.lines()
        .find_map(|l| {
            let l = l.trim();
            l.strip_prefix("rmse")
                .and_then(|v| v.trim().parse::<f64>().ok())
        })
        .or_else(|| panic!("no rmse in evo_ape output: {text}"))
}

#[test]
fn evo_ape_agrees_with_rms() {
    // A curved drive (reference) and an estimate with random errors at the
    // same stamps, both exported as TUM in the estimate frame's ENU plane;
    // evo's APE RMSE (translation, no alignment) must equal rms_m.
    let frame = LocalFrame::new(LAT0, LON0, 0.0, 0.4);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let noise = Normal::new(0.0, 0.8).unwrap();
    let mut refs = Vec::new();
    let mut rows = Vec::new();
    for i in 0..400 {
        let t = 100.0 + i as f64 * 0.1;
        let s = i as f64 * 0.1;
        let (x, y) = (8.0 * s, 30.0 * (0.05 * s).sin() * (0.02 * s).cos());
        let (lat, lon) = frame.to_geodetic(x, y);
        refs.push(RefSample {
            yaw: Some(20.0),
            ..RefSample::at(t, lat, lon)
        });
        let (ex, ey) = (x + noise.sample(&mut rng), y + noise.sample(&mut rng));
        let (elat, elon) = frame.to_geodetic(ex, ey);
        rows.push(StateRow {
            t,
            x: ex,
            y: ey,
            lat: elat,
            lon: elon,
            yaw: 23.0 + 0.4f64.to_degrees(),
            ..StateRow::default()
        });
    }
    let a = evaluate(
        &TrackPoint::from_estimates(&rows, Some(0.4)),
        &refs,
        &CepOptions::default(),
    )
    .unwrap()
    .accuracy;
    assert_eq!(a.n, 400);
    let d = tempfile::tempdir().unwrap();
    let (rt, et) = (d.path().join("ref.tum"), d.path().join("est.tum"));
    rcv_est::io::tum::write_tum_reference(&rt, &refs, &frame.enu, false).unwrap();
    rcv_est::io::tum::write_tum(&et, &rows, &frame, false).unwrap();
    // The TUM files themselves: same stamps, positions consistent with x, y.
    let back = rcv_est::io::tum::read_tum(&et).unwrap();
    assert_eq!(back.len(), 400);
    let (e0, n0) = frame.local_to_enu(rows[7].x, rows[7].y);
    assert!((back[7].p[0] - e0).abs() < 1e-5 && (back[7].p[1] - n0).abs() < 1e-5);
    if let Some(rmse) = evo_ape_rmse(&rt, &et) {
        assert!(
            (rmse - a.rms_m).abs() < 1e-3,
            "evo {rmse} vs rcv-est {}",
            a.rms_m
        );
    }
}

/// A track 5.6 km north of its reference (the slalom's fixes with 0.05° of
/// latitude added, 0.05 × 111.1 km) is not scored: exit 1 with a message
/// that names the distance and the likely causes.
#[test]
fn a_track_kilometres_from_its_reference_is_refused() {
    let text = std::fs::read_to_string(sample("slalom").join("gps.csv")).unwrap();
    let mut lines = text.lines();
    let mut out = format!("{}\n", lines.next().unwrap());
    for l in lines {
        let mut c: Vec<String> = l.split(',').map(str::to_string).collect();
        c[1] = format!("{:.9}", c[1].parse::<f64>().unwrap() + 0.05);
        out.push_str(&c.join(","));
        out.push('\n');
    }
    let d = crate::common::dir_with(&[("gps.csv", &out)]);
    let o = rcv_est()
        .arg("cep")
        .arg("--truth")
        .arg(sample("slalom").join("truth.csv"))
        .arg(d.path().join("gps.csv"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("5.6 km from its reference"), "{err}");
}

/// `--yaw --beta` on hand-made files: the reference drives east at 5 m/s
/// with yaw 0° and β 0; the estimate is 3° off in heading and carries
/// vy = 0.0873 m/s (exact in estimates.csv's 4 decimals; β = atan(0.0873/5)
/// = 1.00028°): RMS 3° and that β, in the JSON and the table.
#[test]
fn heading_and_side_slip_errors_via_cli() {
    let d = tempfile::tempdir().unwrap();
    let f = LocalFrame::new(LAT0, LON0, 0.0, 0.0);
    let refs: Vec<RefSample> = (0..20)
        .map(|i| {
            let t = i as f64;
            let (lat, lon) = f.to_geodetic(5.0 * t, 0.0);
            RefSample {
                vx: Some(5.0),
                vy: Some(0.0),
                yaw: Some(0.0),
                ..RefSample::at(t, lat, lon)
            }
        })
        .collect();
    let vy = 0.0873;
    let beta_deg = (vy / 5.0f64).atan().to_degrees();
    let rows: Vec<StateRow> = (0..39)
        .map(|i| {
            let t = i as f64 * 0.5;
            let (lat, lon) = f.to_geodetic(5.0 * t, 0.0);
            StateRow {
                t,
                x: 5.0 * t,
                lat,
                lon,
                yaw: 3.0,
                vx: 5.0,
                vy,
                beta: (vy / 5.0).atan(),
                ..StateRow::default()
            }
        })
        .collect();
    let truth = d.path().join("truth.csv");
    let est = d.path().join("estimates.csv");
    write_truth(&truth, &refs);
    rcv_est::io::estimates::write_estimates_csv(&est, &rows, false).unwrap();
    let out = rcv_est()
        .args(["cep", "--json", "--yaw", "--beta", "--truth"])
        .arg(&truth)
        .arg(&est)
        .assert()
        .success();
    let j: serde_json::Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    assert!(
        (j["rms_yaw_deg"].as_f64().unwrap() - 3.0).abs() < 1e-6,
        "{j}"
    );
    assert!(
        (j["rms_beta_deg"].as_f64().unwrap() - beta_deg).abs() < 1e-6,
        "{j}"
    );
    assert!(j.get("rms_vy").is_none(), "not asked: {j}");
    rcv_est()
        .args(["cep", "--yaw", "--beta", "--truth"])
        .arg(&truth)
        .arg(&est)
        .assert()
        .success()
        .stdout(predicates::str::contains("yaw RMS °"))
        .stdout(predicates::str::contains("β RMS °"))
        .stdout(predicates::str::contains("3.000"))
        .stdout(predicates::str::contains(format!("{beta_deg:.3}")));
}

/// `fuse --truth` scores heading and side-slip too (`run::score`). The
/// side-slip error is bounded by the velocity errors: for v > 3 m/s,
/// |δβ| ≤ (|δvy| + |β|·|δvx|)/v + O(δ²), and |β| < 0.1 rad on the slalom,
/// so RMS δβ ≤ (RMS δvy + 0.1·RMS δvx)/3 m/s, with 10 % for the O(δ²).
#[test]
fn fuse_scores_heading_and_side_slip() {
    use rcv_est::config::Config;
    let log = rcv_est::io::read_log(&sample("slalom"), &Default::default()).unwrap();
    let est =
        rcv_est::estimator::estimate(&log, &rcv_est::vehicle::Vehicle::rcv(), &Config::default())
            .unwrap();
    let (acc, _) =
        rcv_est::pipeline::score(&log.truth, &est.rows, est.frame.heading0(), &log).unwrap();
    let beta = acc.rms_beta_deg.flatten().unwrap();
    let yaw = acc.rms_yaw_deg.flatten().unwrap();
    let (vx, vy) = (acc.rms_vx.flatten().unwrap(), acc.rms_vy.flatten().unwrap());
    let bound = 1.1 * ((vy + 0.1 * vx) / 3.0).to_degrees();
    assert!(beta > 0.0 && beta <= bound, "β {beta}° vs bound {bound}°");
    assert!(yaw.is_finite() && yaw > 0.0, "{yaw}");
}

/// A copy of the circle sample log with its `gps.csv` rewritten by `edit`
/// (the original text in, the new text out).
fn circle_with_gps(edit: impl Fn(&str) -> String) -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    let src = sample("circle");
    for e in std::fs::read_dir(&src).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, d.path().join(p.file_name().unwrap())).unwrap();
    }
    let gps = std::fs::read_to_string(src.join("gps.csv")).unwrap();
    std::fs::write(d.path().join("gps.csv"), edit(&gps)).unwrap();
    d
}

#[test]
fn cep_reads_the_gps_csv_that_fuse_reads() {
    // Other-case headers and longitude in radians under `lon_rad` (SPEC
    // section 2): `fuse`'s reader takes them; `cep` must read the same fixes.
    let original = crate::common::read_numeric_csv(&sample("circle").join("gps.csv")).1;
    let d = circle_with_gps(|text| {
        let mut out = String::from("T,LAT,lon_rad,alt,Course,speed,HACC\n");
        for line in text.lines().skip(1) {
            let mut cells: Vec<String> = line.split(',').map(str::to_string).collect();
            let lon: f64 = cells[2].parse().unwrap();
            cells[2] = format!("{:.15}", lon.to_radians());
            out.push_str(&cells.join(","));
            out.push('\n');
        }
        out
    });
    let gps = d.path().join("gps.csv");
    let log = rcv_est::io::read_log(d.path(), &ReadOptions::default()).unwrap();
    let (fixes, warnings) =
        rcv_est::io::track::read_gps_file(&gps, &ReadOptions::default()).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    assert_eq!(fixes, log.gps);
    assert_eq!(fixes.len(), original.len());
    // The degrees come back from radians to within float rounding (1e-9° ≈ 0.1 mm).
    for (f, row) in fixes.iter().zip(&original) {
        assert!((f.lon - row[2]).abs() < 1e-9, "{} vs {}", f.lon, row[2]);
        assert_eq!((f.t, f.lat, f.hacc), (row[0], row[1], Some(row[6])));
    }
    let track = rcv_est::io::track::read_track(&gps, &ReadOptions::default()).unwrap();
    assert_eq!(track.kind, rcv_est::io::track::TrackKind::Gps);
    assert_eq!(track.points.len(), original.len());
    rcv_est()
        .args(["cep", "--json"])
        .arg(&gps)
        .arg("--truth")
        .arg(d.path().join("truth.csv"))
        .assert()
        .success();
}

#[test]
fn a_negative_hacc_is_the_same_error_in_fuse_and_cep() {
    // Line 5 of the file (the 4th fix) gets hacc = -1.
    let d = circle_with_gps(|text| {
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        let row = &mut lines[4];
        let cut = row.rfind(',').unwrap();
        row.replace_range(cut + 1.., "-1");
        lines.join("\n") + "\n"
    });
    let gps = d.path().join("gps.csv");
    let fuse_err = rcv_est::io::read_log(d.path(), &ReadOptions::default())
        .unwrap_err()
        .to_string();
    let cep_err = rcv_est::io::track::read_track(&gps, &ReadOptions::default())
        .unwrap_err()
        .to_string();
    assert_eq!(cep_err, fuse_err);
    assert!(
        cep_err.contains(":5:") && cep_err.contains("accuracy -1 is negative"),
        "{cep_err}"
    );
    let out = rcv_est()
        .args(["cep", "--json"])
        .arg(&gps)
        .arg("--truth")
        .arg(d.path().join("truth.csv"))
        .assert()
        .failure();
    let stderr = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert!(stderr.contains("accuracy -1 is negative"), "{stderr}");
    let out = rcv_est()
        .arg("fuse")
        .arg(d.path())
        .arg("-o")
        .arg(d.path().join("out"))
        .assert()
        .failure();
    let stderr = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert!(stderr.contains("accuracy -1 is negative"), "{stderr}");
}
