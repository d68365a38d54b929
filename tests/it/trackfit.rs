//! The track-against-its-fixes check at the σ the run was made with (issue
//! 14): slow simulated logs without steering whose `hacc` understates the
//! fixes' error (× 0.4), on which the self-repair widens the fixes' σ. A
//! track worse than its raw fixes must warn without a reference, and the
//! warning must name the σ it used; the scatter it quotes is recomputed
//! here from the fixes' own `hacc`.
use std::path::Path;

use crate::common::{close, rcv_est, read_numeric_csv};

/// Metres per radian of latitude (the WGS-84 equatorial radius; the logs
/// span less than a kilometre, so a flat plane at the first fix suffices).
const R_EARTH: f64 = 6_378_137.0;

/// Columns `names` of a CSV file, by header.
fn columns(path: &Path, names: &[&str]) -> Vec<Vec<f64>> {
    let (h, rows) = read_numeric_csv(path);
    let idx: Vec<usize> = names
        .iter()
        .map(|n| h.iter().position(|c| c == n).expect(n))
        .collect();
    idx.iter()
        .map(|&i| rows.iter().map(|r| r[i]).collect())
        .collect()
}

/// Linear interpolation of y(x) at t (x increasing); None outside.
fn interp(x: &[f64], y: &[f64], t: f64) -> Option<f64> {
    let k = x.partition_point(|&v| v < t);
    if k == 0 || k == x.len() {
        return (x.first() == Some(&t)).then(|| y[0]);
    }
    let a = (t - x[k - 1]) / (x[k] - x[k - 1]);
    Some(y[k - 1] + a * (y[k] - y[k - 1]))
}

/// RMS horizontal distance, m, of track `a` (t, lat, lon) sampled at the
/// stamps of `b` (t, lat, lon), on the plane through `b`'s first latitude.
fn rms_between(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    let k = b[1][0].to_radians().cos();
    let (mut sum, mut n) = (0.0, 0usize);
    for ((&t, &lat), &lon) in b[0].iter().zip(&b[1]).zip(&b[2]) {
        let (Some(la), Some(lo)) = (interp(&a[0], &a[1], t), interp(&a[0], &a[2], t)) else {
            continue;
        };
        let dn = (la - lat).to_radians() * R_EARTH;
        let de = (lo - lon).to_radians() * R_EARTH * k;
        sum += dn * dn + de * de;
        n += 1;
    }
    (sum / n as f64).sqrt()
}

/// The slow no-steering log of `scenario` and `seed` in `dir/log`: 300 s
/// at 2 m/s (below `min_speed_m_s`, so no course is used), one vehicle
/// speed, fixes at 2.5 Hz whose `hacc` understates their error (× 0.4),
/// `steering.csv` removed.
fn slow_log(dir: &Path, scenario: &str, seed: &str) -> std::path::PathBuf {
    let log = dir.join("log");
    rcv_est()
        .args(["-q", "simulate", "--scenario", scenario, "--seed", seed])
        .args(["--duration", "300", "--cruise-speed", "2", "--single-speed"])
        .args(["--gps-rate", "2.5", "--hacc-scale", "0.4", "-o"])
        .arg(&log)
        .assert()
        .success();
    std::fs::remove_file(log.join("steering.csv")).unwrap();
    log
}

/// The number after the first `key` in `s`.
fn number_after(s: &str, key: &str) -> Option<f64> {
    let rest = &s[s.find(key)? + key.len()..];
    let end = rest
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(rest.len());
    rest[..end].parse().ok()
}

/// Seeds 1–3 of the slow no-steering straight-and-U-turn log, fused without
/// a reference: when the track is further from the truth than the raw
/// fixes are (measured here from the files), a track warning is there;
/// every track warning quotes the scatter √(mean 2 (hacc f)²) of the fixes
/// at the σ factor f the self-repair ran with (and the configured one,
/// f = 1, when it widened them). The configured σ (the stated `hacc`)
/// understates the fixes' scatter, so at least one seed warns and is
/// checked.
#[test]
fn a_track_worse_than_its_fixes_warns_at_the_sigma_it_ran_with() {
    let mut checked = 0;
    for seed in ["1", "2", "3"] {
        let d = tempfile::tempdir().unwrap();
        let log = slow_log(d.path(), "straight-uturn", seed);
        let o = rcv_est()
            .arg("fuse")
            .arg(&log)
            .arg("-o")
            .arg(d.path().join("out"))
            .args(["--json", "-q"])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(0), "seed {seed}");
        let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let warnings: Vec<String> = s["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|w| w.as_str().map(String::from))
            .collect();
        let track_warnings: Vec<&String> = warnings
            .iter()
            .filter(|w| {
                w.starts_with(rcv_est::sanity::ESTIMATE_PREFIX)
                    && w.contains("m RMS from its fixes")
            })
            .collect();
        let truth = columns(&log.join("truth.csv"), &["t", "lat", "lon"]);
        let gps = columns(&log.join("gps.csv"), &["t", "lat", "lon", "hacc"]);
        let est = columns(&d.path().join("out/estimates.csv"), &["t", "lat", "lon"]);
        // The simulated fixes have no latency: they sample the truth at
        // their stamps.
        let raw = rms_between(&truth, &gps);
        let track = rms_between(&est, &truth);
        if track > raw {
            assert!(
                !track_warnings.is_empty(),
                "seed {seed}: track {track:.2} m vs raw fixes {raw:.2} m and no track warning: \
                 {warnings:?}"
            );
        }
        // The σ factor the self-repair ran with (1 when it did not scale).
        let f = s["repair"]
            .as_str()
            .and_then(|r| number_after(r, "the fixes' σ × "))
            .unwrap_or(1.0);
        let latency = s["gps_latency_applied_s"].as_f64().unwrap();
        let (t0, t1) = (est[0][0], *est[0].last().unwrap());
        let scatter = |f: f64| {
            let h: Vec<f64> = (0..gps[0].len())
                .filter(|&i| (t0..=t1).contains(&(gps[0][i] - latency)))
                .map(|i| gps[3][i] * f)
                .collect();
            (h.iter().map(|x| 2.0 * x * x).sum::<f64>() / h.len() as f64).sqrt()
        };
        for w in track_warnings {
            assert!(w.contains(&format!("hacc × {f}")), "seed {seed}: {w}");
            let quoted = number_after(w, "stated scatter (")
                .or_else(|| number_after(w, "as the self-repair ran them: "))
                .unwrap_or_else(|| panic!("seed {seed}: no scatter in {w}"));
            assert!(
                close(quoted, scatter(f), 0.02, 0.01),
                "seed {seed}: {quoted} vs {:.3} (hacc × {f}): {w}",
                scatter(f)
            );
            if f > 1.0 && !w.contains("stated scatter (") {
                let configured = number_after(w, "the configured σ's (").unwrap();
                assert!(
                    close(configured, scatter(1.0), 0.02, 0.01),
                    "seed {seed}: {configured} vs {:.3}: {w}",
                    scatter(1.0)
                );
            }
            checked += 1;
        }
    }
    assert!(checked > 0, "no track warning on any seed");
}

/// The initial heading of a log whose car stands at the start, without
/// steering and with a speed below `min_speed_m_s` (no course is used),
/// whose `hacc` understates the fixes' error (× 0.4): the heading comes
/// from the fixes' displacement, and standing fixes, scattered beyond
/// twice their stated `hacc`, must not give it. A heading from the noise
/// (seed 2: a fix 2.5 s in, while the car stood, gave −166° against a true
/// 30°) left the track several times the raw fixes' error. Over seeds 1–3
/// of two manoeuvres the fused track must be closer to the truth than the
/// raw fixes are (both measured here from the files).
#[test]
fn a_slow_log_starting_at_standstill_takes_its_heading_once_the_car_moves() {
    for scenario in ["straight-uturn", "slalom"] {
        for seed in ["1", "2", "3"] {
            let d = tempfile::tempdir().unwrap();
            let log = slow_log(d.path(), scenario, seed);
            rcv_est()
                .arg("fuse")
                .arg(&log)
                .arg("-o")
                .arg(d.path().join("out"))
                .arg("-q")
                .assert()
                .success();
            let truth = columns(&log.join("truth.csv"), &["t", "lat", "lon"]);
            let gps = columns(&log.join("gps.csv"), &["t", "lat", "lon"]);
            let est = columns(&d.path().join("out/estimates.csv"), &["t", "lat", "lon"]);
            // The simulated fixes have no latency: they sample the truth at
            // their stamps.
            let raw = rms_between(&truth, &gps);
            let track = rms_between(&est, &truth);
            assert!(
                track < raw,
                "{scenario} seed {seed}: track {track:.2} m vs raw fixes {raw:.2} m"
            );
        }
    }
}
