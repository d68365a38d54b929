//! Integration tests: `rcv-est cep --by N` and `--by outage` (SPEC section 5).
//!
//! The tracks are built with a known error in each part (a constant
//! cross-track offset of the reference, sampled at the reference's own
//! epochs, so no interpolation enters): each part's CEP50, RMS and max are
//! that offset, its along-track RMS 0, and its epoch count the number of
//! reference epochs in it by construction.
use std::path::Path;

use rcv_est::geo::LocalFrame;
use serde_json::Value;

use crate::common::{close, rcv_est};

const LAT0: f64 = 59.65;
const LON0: f64 = 17.93;

/// A reference driving along the frame's x at 10 m/s, one sample a second
/// from t = 0 to 180 s, as a truth CSV.
fn write_reference(f: &LocalFrame, path: &Path) {
    let mut s = String::from("t,lat,lon\n");
    for i in 0..=180 {
        let (lat, lon) = f.to_geodetic(10.0 * i as f64, 0.0);
        s.push_str(&format!("{i},{lat:.10},{lon:.10}\n"));
    }
    std::fs::write(path, s).unwrap();
}

/// A gps.csv of the reference's epochs `t` in 0..=180 kept by `keep`, each
/// `offset(t)` m to the left of the reference.
fn write_track(
    f: &LocalFrame,
    path: &Path,
    keep: impl Fn(i32) -> bool,
    offset: impl Fn(i32) -> f64,
) {
    let mut s = String::from("t,lat,lon\n");
    for i in (0..=180).filter(|i| keep(*i)) {
        let (lat, lon) = f.to_geodetic(10.0 * i as f64, offset(i));
        s.push_str(&format!("{i},{lat:.10},{lon:.10}\n"));
    }
    std::fs::write(path, s).unwrap();
}

fn segments(json: &[u8]) -> Vec<Value> {
    let v: Value = serde_json::from_slice(json).expect("json");
    v["segments"].as_array().expect("segments").clone()
}

fn num(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("{key} in {v}"))
}

#[test]
fn by_60_gives_each_minute_its_own_error() {
    // 1 m left during the first minute, 2 m during the second, 3 m in the
    // third (t = 120..=180: the last window holds 61 epochs).
    let d = tempfile::tempdir().unwrap();
    let f = LocalFrame::new(LAT0, LON0, 0.0, 0.0);
    let (truth, est) = (d.path().join("truth.csv"), d.path().join("gps.csv"));
    write_reference(&f, &truth);
    write_track(&f, &est, |_| true, |t| 1.0 + (t / 60).min(2) as f64);
    let out = rcv_est()
        .args(["cep", "--json", "--by", "60", "--truth"])
        .arg(&truth)
        .arg(&est)
        .assert()
        .success();
    let s = segments(&out.get_output().stdout);
    assert_eq!(s.len(), 3, "{s:?}");
    for (k, g) in s.iter().enumerate() {
        let want = 1.0 + k as f64;
        assert_eq!(g["kind"], "window");
        assert_eq!(g["n"], if k == 2 { 61 } else { 60 });
        assert!(close(num(g, "t0_s"), 60.0 * k as f64, 0.0, 1e-9));
        for key in ["cep50_m", "cep95_m", "rms_m", "max_m", "cross_rms_m"] {
            assert!(close(num(g, key), want, 0.0, 1e-4), "{key} {g}");
        }
        assert!(num(g, "along_rms_m") < 1e-4, "{g}");
    }
    // The whole: the RMS over the three minutes, √((60·1 + 60·4 + 61·9)/181).
    let v: Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    let whole = ((60.0 + 240.0 + 61.0 * 9.0) / 181.0f64).sqrt();
    assert!(close(num(&v, "rms_m"), whole, 0.0, 1e-4), "{v}");

    // The text table names the parts.
    let text = rcv_est()
        .args(["cep", "--by", "60", "--truth"])
        .arg(&truth)
        .arg(&est)
        .assert()
        .success();
    let text = String::from_utf8_lossy(&text.get_output().stdout).to_string();
    assert!(text.contains("by 60 s:"), "{text}");
    assert_eq!(text.lines().filter(|l| l.starts_with("window")).count(), 3);
}

#[test]
fn by_outage_scores_the_outage_of_the_fixes_apart() {
    // Fixes missing for t in (80, 100): a 20-s outage. The track scored is
    // a complete one (as an estimate is), 1 m left while the fixes come in
    // and 4 m left during the outage.
    let d = tempfile::tempdir().unwrap();
    let f = LocalFrame::new(LAT0, LON0, 0.0, 0.0);
    let truth = d.path().join("truth.csv");
    let (fixes, est) = (d.path().join("gps.csv"), d.path().join("track.csv"));
    write_reference(&f, &truth);
    let outage = |t: i32| t > 80 && t < 100;
    write_track(&f, &fixes, |t| !outage(t), |_| 1.0);
    write_track(&f, &est, |_| true, |t| if outage(t) { 4.0 } else { 1.0 });
    let out = rcv_est()
        .args(["cep", "--json", "--by", "outage", "--truth"])
        .arg(&truth)
        .arg(&est)
        .arg("--gps")
        .arg(&fixes)
        .assert()
        .success();
    let s = segments(&out.get_output().stdout);
    let kinds: Vec<&str> = s.iter().map(|g| g["kind"].as_str().unwrap()).collect();
    assert_eq!(kinds, ["fixes", "outage", "fixes"]);
    let n: Vec<u64> = s.iter().map(|g| g["n"].as_u64().unwrap()).collect();
    assert_eq!(n, [81, 19, 81]);
    for (g, want) in s.iter().zip([1.0, 4.0, 1.0]) {
        assert!(close(num(g, "rms_m"), want, 0.0, 1e-4), "{g}");
        assert!(close(num(g, "max_m"), want, 0.0, 1e-4), "{g}");
    }
    assert!(close(num(&s[1], "t0_s"), 80.0, 0.0, 1e-9));
    assert!(close(num(&s[1], "t1_s"), 100.0, 0.0, 1e-9));

    // The raw fixes themselves: their outage is not scored (never
    // interpolated across a gap), so it has no epochs and no statistics.
    let out = rcv_est()
        .args(["cep", "--json", "--by", "outage", "--truth"])
        .arg(&truth)
        .arg(&fixes)
        .assert()
        .success();
    let s = segments(&out.get_output().stdout);
    assert_eq!(s.len(), 3, "{s:?}");
    assert_eq!(s[1]["n"], 0);
    assert!(s[1]["rms_m"].is_null());
}

#[test]
fn by_refuses_a_value_neither_seconds_nor_outage() {
    let d = tempfile::tempdir().unwrap();
    let f = LocalFrame::new(LAT0, LON0, 0.0, 0.0);
    let truth = d.path().join("truth.csv");
    write_reference(&f, &truth);
    rcv_est()
        .args(["cep", "--by", "minute", "--truth"])
        .arg(&truth)
        .arg(&truth)
        .assert()
        .code(2)
        .stderr(predicates::str::contains("or `outage`"));
}
