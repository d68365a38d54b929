//! Integration tests: logs of other receivers and cars (issue 14).
//!
//! The accuracy bounds are the targets against each log's reference;
//! the raw fixes' error is measured against the same reference by the same
//! metric (SPEC section 5). A fused track worse than its own fixes is the
//! failure these tests guard against.
use std::path::Path;

use rcv_est::config::Config;
use rcv_est::estimator::estimate;
use rcv_est::log::Log;
use rcv_est::pipeline::score;
use rcv_est::sim::{simulate, Scenario, SimConfig};
use rcv_est::vehicle::Vehicle;

use crate::common::sample;

fn read(dir: &Path) -> Log {
    rcv_est::io::read_log(dir, &Default::default()).expect("log reads")
}

/// The bundled RAV4 log with its `gps.csv` columns `drop`ped (as GGA-only
/// receivers and many exports write it), or with another receiver's
/// `gps.csv` in its place.
fn rav4_with_gps(drop: &[&str], gps_from: Option<&Path>) -> tempfile::TempDir {
    let d = tempfile::tempdir().expect("tempdir");
    let src = sample("comma2k19-rav4");
    for f in ["imu.csv", "wheels.csv", "steering.csv", "truth.csv"] {
        std::fs::copy(src.join(f), d.path().join(f)).expect("copy");
    }
    let text = std::fs::read_to_string(gps_from.unwrap_or(&src).join("gps.csv")).expect("gps");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let keep: Vec<usize> = (0..header.len())
        .filter(|&i| !drop.contains(&header[i]))
        .collect();
    let mut out = String::new();
    for line in std::iter::once(header.join(",")).chain(lines.map(str::to_string)) {
        let cells: Vec<&str> = line.split(',').collect();
        let row: Vec<&str> = keep.iter().map(|&i| cells[i]).collect();
        out.push_str(&row.join(","));
        out.push('\n');
    }
    std::fs::write(d.path().join("gps.csv"), out).expect("write gps");
    d
}

/// (fused RMS, raw RMS, rejected fixes, fixes) of a log with the default
/// configuration.
fn fused_vs_raw(log: &Log, vehicle: &Vehicle) -> (f64, f64, usize, usize) {
    let est = estimate(log, vehicle, &Config::default()).unwrap();
    let (acc, raw) = score(&log.truth, &est.rows, est.frame.heading0(), log).unwrap();
    (
        acc.rms_m,
        raw.unwrap().rms_m,
        est.rejected_fixes.len(),
        log.gps.len(),
    )
}

/// Without the fixes' speed the wheel scale must come from their positions
/// (the UKF's is held at its prior): the target is 0.6 m, the
/// u-blox fixes are 1.47 m RMS. Before the navigation KF's scale state the
/// track was 75.8 m RMS.
#[test]
fn rav4_without_gps_speed_beats_its_fixes() {
    let d = rav4_with_gps(&["speed"], None);
    let (rms, raw, rejected, n) = fused_vs_raw(&read(d.path()), &Vehicle::rav4());
    assert!(rms <= 0.6, "RMS {rms} (raw {raw})");
    assert!(rejected * 10 <= n, "{rejected} of {n} fixes rejected");
}

/// Without the course (and without both), heading comes from the gyro and
/// the fixes' positions: the target is 0.6 m (the u-blox fixes are
/// 1.47 m RMS). Before the navigation KF's dead reckoning was linearised at
/// its heading estimate (an extended KF) the track was 0.81 m RMS: the
/// along-track shortfall of a degrees-off heading went into the GPS bias.
#[test]
fn rav4_without_gps_course_beats_its_fixes() {
    for drop in [&["course"][..], &["course", "speed"][..]] {
        let d = rav4_with_gps(drop, None);
        let (rms, raw, rejected, n) = fused_vs_raw(&read(d.path()), &Vehicle::rav4());
        assert!(rms <= 0.6, "{drop:?}: RMS {rms} (raw {raw})");
        assert!(
            rejected * 10 <= n,
            "{drop:?}: {rejected} of {n} fixes rejected"
        );
    }
}

/// RMS difference (degrees) of the rows' heading from the reference's yaw,
/// at the reference's stamps inside the track (nearest row).
fn heading_rms_deg(log: &Log, rows: &[rcv_est::trajectory::StateRow]) -> f64 {
    let mut sum = 0.0;
    let mut n = 0;
    for r in &log.truth {
        let (Some(yaw), Some(first), Some(last)) = (r.yaw, rows.first(), rows.last()) else {
            continue;
        };
        if r.t < first.t || r.t > last.t {
            continue;
        }
        let k = rows.partition_point(|e| e.t < r.t).min(rows.len() - 1);
        let d = (rows[k].yaw - yaw + 540.0).rem_euclid(360.0) - 180.0;
        sum += d * d;
        n += 1;
    }
    (sum / n as f64).sqrt()
}

/// Without GPS courses the dynamics block's heading is held only by the
/// gyro and a gyro bias the wheel-speed yaw rate biases: on this log it
/// drifted 8.4° in 55 s (RMS 4.8°). The navigation KF estimates the heading
/// error from the positions (nav.rs, "unanchored"). The reference is the
/// camera's pose, yawed about 0.8° against the car (data README), so the
/// bound is 2°: that offset and the ~1° the run with courses also shows.
#[test]
fn rav4_without_gps_course_keeps_its_heading() {
    let d = rav4_with_gps(&["course"], None);
    let log = read(d.path());
    let mut cfg = Config::default();
    cfg.gps.auto_repair = false;
    let est = rcv_est::estimator::estimate(&log, &Vehicle::rav4(), &cfg).unwrap();
    let rms = heading_rms_deg(&log, &est.rows);
    assert!(rms <= 2.0, "heading RMS {rms}°");
}

/// The car's Qualcomm receiver: 0.5 Hz, no hacc, a course degrees off and a
/// speed that lags. The targets: RMS ≤ 0.8 × raw (raw 3.59 m per
/// the data README) and at most 3 of 30 fixes rejected.
#[test]
fn rav4_with_its_half_hertz_receiver_beats_its_fixes() {
    let d = rav4_with_gps(&[], Some(&sample("comma2k19-rav4-qcom")));
    let log = read(d.path());
    let (rms, raw, rejected, n) = fused_vs_raw(&log, &Vehicle::rav4());
    assert_eq!(n, 30);
    assert!((raw - 3.59).abs() < 0.05, "raw {raw}");
    assert!(rms <= 0.8 * raw, "RMS {rms} (raw {raw})");
    assert!(rejected <= 3, "{rejected} of {n} fixes rejected");
    let est = estimate(&log, &Vehicle::rav4(), &Config::default()).unwrap();
    assert!(
        est.warnings.iter().any(|w| w.contains("re-ran with")),
        "the self-repair is said: {:?}",
        est.warnings
    );
}

/// Fused-to-raw RMS ratios of phone-grade logs over the three manoeuvres
/// and seeds 1–2: 10 Hz IMU, 1 Hz fixes whose course and speed lag by 1 s,
/// an hacc 2.5 × the true 1-σ, one vehicle speed in all four wheel columns,
/// the GPS starting 1.1 s before the IMU; without `course`, the fixes'
/// course removed. Asserts the per-log target, RMS ≤ raw.
fn phone_grade_ratios(course: bool) -> Vec<f64> {
    let mut ratios = Vec::new();
    for scenario in [Scenario::StraightUturn, Scenario::Slalom, Scenario::Circle] {
        for seed in [1, 2] {
            let mut c = SimConfig::new(scenario);
            c.seed = seed;
            c.imu.rate_hz = 10.0;
            c.gps.rate_hz = 1.0;
            c.gps.course_lag_s = 1.0;
            c.gps.hacc_scale = Some(2.5);
            c.gps.start_offset_s = 1.1;
            c.wheels.single_speed = true;
            let mut log = simulate(&c, &Vehicle::rcv());
            if !course {
                log.gps.iter_mut().for_each(|g| g.course = None);
            }
            let (rms, raw, _, _) = fused_vs_raw(&log, &Vehicle::rcv());
            assert!(
                rms <= raw,
                "{scenario:?} seed {seed}, course {course}: RMS {rms} vs raw {raw}"
            );
            ratios.push(rms / raw);
        }
    }
    ratios
}

/// Phone-grade logs ([`phone_grade_ratios`]): the targets, RMS ≤
/// raw on every seed and manoeuvre, ≤ 0.8 × raw on average.
#[test]
fn phone_grade_logs_beat_their_fixes() {
    let ratios = phone_grade_ratios(true);
    let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
    assert!(mean <= 0.8, "mean RMS / raw {mean} ({ratios:?})");
}

/// The same without the fixes' course: the initial heading then comes from
/// two fixes, which a phone's noise (hacc 5 m) put 53° off on seed 2 when
/// they were taken 5 m apart (3.4–3.7 m RMS against 2.9–3.0 m raw).
#[test]
fn phone_grade_logs_without_course_beat_their_fixes() {
    let ratios = phone_grade_ratios(false);
    let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
    assert!(mean <= 0.8, "mean RMS / raw {mean} ({ratios:?})");
}

/// One vehicle speed in all four columns on a 20 m circle: read as four
/// wheel speeds it contradicts the yaw rate (61 m RMS before); read as the
/// rear pair's mean it fuses like four wheels.
#[test]
fn one_vehicle_speed_on_a_circle_fuses_like_four_wheels() {
    let mut c = SimConfig::new(Scenario::Circle);
    c.wheels.single_speed = true;
    let log = simulate(&c, &Vehicle::rcv());
    let (rms, raw, _, _) = fused_vs_raw(&log, &Vehicle::rcv());
    assert!(rms <= 0.8 * raw, "RMS {rms} vs raw {raw}");
}
