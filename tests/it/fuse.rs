//! Integration tests: the estimator (`rcv_est::estimator`) and `rcv-est fuse`.
//!
//! Expected values come from outside the program: the accuracy targets of
//! the estimator issue (SPEC section 5 metrics against the log's reference),
//! the raw GPS error of the same log (an estimator that fuses dead reckoning
//! must beat it), published WGS-84 coordinates and closed forms of geodesy.
use std::path::Path;

use rcv_est::config::{Config, Method};
use rcv_est::estimator::estimate;
use rcv_est::geo::{ecef_to_geodetic, geodetic_to_ecef, Enu, WGS84_A, WGS84_E2};
use rcv_est::log::Log;
use rcv_est::pipeline::score;
use rcv_est::sim::{simulate, Scenario, SimConfig};
use rcv_est::trajectory::ESTIMATE_COLUMNS;
use rcv_est::vehicle::Vehicle;

use crate::common::{rcv_est, read_numeric_csv, sample};

fn read(dir: &Path) -> Log {
    rcv_est::io::read_log(dir, &Default::default()).expect("sample log reads")
}

fn all_finite(rows: &[rcv_est::trajectory::StateRow]) -> bool {
    rows.iter()
        .all(|r| r.values().iter().all(|v| v.is_finite()))
}

/// Published ECEF coordinates of (45° N, 45° E, 0 m) on WGS-84:
/// X = Y = 3 194 419.145 m, Z = 4 487 348.409 m; and the poles/equator in closed form.
#[test]
fn geodetic_to_ecef_against_published_points() {
    let [x, y, z] = geodetic_to_ecef(45.0, 45.0, 0.0);
    assert!((x - 3_194_419.145).abs() < 1e-3, "{x}");
    assert!((y - 3_194_419.145).abs() < 1e-3, "{y}");
    assert!((z - 4_487_348.409).abs() < 1e-3, "{z}");
    let [x, y, z] = geodetic_to_ecef(0.0, 0.0, 0.0);
    assert!((x - WGS84_A).abs() < 1e-6 && y.abs() < 1e-6 && z.abs() < 1e-6);
    let b = WGS84_A * (1.0 - rcv_est::geo::WGS84_F); // 6 356 752.314 245 m
    let [_, _, z] = geodetic_to_ecef(90.0, 0.0, 0.0);
    assert!((z - b).abs() < 1e-6 && (b - 6_356_752.314_245).abs() < 1e-6);
    // Round trip to well under a micrometre, at heights from below sea level to orbit.
    for &(lat, lon, h) in &[
        (59.65, 17.93, 64.0),
        (-33.9, 151.2, -30.0),
        (37.72, -122.47, 33.0),
        (89.9, 10.0, 400e3),
    ] {
        let (la, lo, hh) = ecef_to_geodetic(geodetic_to_ecef(lat, lon, h));
        assert!((la - lat).abs() < 1e-11 && (lo - lon).abs() < 1e-11 && (hh - h).abs() < 1e-6);
    }
}

/// A small step north along a meridian is M·Δφ, M = a(1−e²)/(1−e² sin²φ)^{3/2};
/// a step east is N cos φ Δλ, N = a/√(1−e² sin²φ).
#[test]
fn enu_against_the_radii_of_curvature() {
    let (lat, lon) = (59.65_f64, 17.93_f64);
    let enu = Enu::new(lat, lon, 0.0);
    let s2 = lat.to_radians().sin().powi(2);
    let m = WGS84_A * (1.0 - WGS84_E2) / (1.0 - WGS84_E2 * s2).powf(1.5);
    let n = WGS84_A / (1.0 - WGS84_E2 * s2).sqrt();
    let d = 1e-5; // degrees: about 1.1 m
    let [e1, n1, _] = enu.to_enu(lat + d, lon, 0.0);
    assert!((n1 - m * d.to_radians()).abs() < 1e-6 && e1.abs() < 1e-9);
    let [e2, _, _] = enu.to_enu(lat, lon + d, 0.0);
    assert!((e2 - n * lat.to_radians().cos() * d.to_radians()).abs() < 1e-6);
}

/// The RAV4 log with the known latency: the targets against the
/// log's reference (raw fixes: RMS 1.47 m per the data README).
#[test]
fn rav4_meets_the_accuracy_targets_with_the_known_latency() {
    let log = read(&sample("comma2k19-rav4"));
    let mut cfg = Config::default();
    cfg.gps.latency_s = Some(0.1);
    let est = estimate(&log, &Vehicle::rav4(), &cfg).unwrap();
    assert!(all_finite(&est.rows));
    let (acc, raw) = score(&log.truth, &est.rows, est.frame.heading0(), &log).unwrap();
    let raw = raw.unwrap();
    assert!((raw.rms_m - 1.47).abs() < 0.05, "raw {}", raw.rms_m);
    assert!(acc.rms_m <= 0.6, "position RMS {}", acc.rms_m);
    assert!(
        acc.rms_yaw_rate.flatten().unwrap() <= 0.003,
        "{:?}",
        acc.rms_yaw_rate
    );
    assert!(acc.rms_vx.flatten().unwrap() <= 0.1, "{:?}", acc.rms_vx);
}

/// The RAV4 log with the latency left to the estimator: the data README
/// puts the u-blox lag at about 0.1 s; issue 6 asks for 0.10 ± 0.03 s and a
/// position RMS of at most 0.5 m. The fit's standard error must cover its
/// distance from 0.1 s (within 3σ) and mark the latency as determined.
#[test]
fn rav4_estimated_latency_meets_the_offline_targets() {
    let log = read(&sample("comma2k19-rav4"));
    let est = estimate(&log, &Vehicle::rav4(), &Config::default()).unwrap();
    let l = est.estimated.gps_latency_s.unwrap();
    let sd = est.estimated.gps_latency_sd_s.unwrap();
    assert!((l - 0.10).abs() <= 0.03, "latency {l}");
    assert!(
        sd > 0.0 && sd < rcv_est::estimator::LATENCY_SD_WARN_S,
        "sd {sd}"
    );
    assert!((l - 0.10).abs() < 3.0 * sd, "latency {l} ± {sd}");
    let (acc, _) = score(&log.truth, &est.rows, est.frame.heading0(), &log).unwrap();
    assert!(acc.rms_m <= 0.5, "position RMS {}", acc.rms_m);
}

/// On every bundled manoeuvre the fused track beats the raw fixes and the
/// velocities are within the bounds (vy 0.05 m/s, r 0.005 rad/s, vx 0.10 m/s).
#[test]
fn simulated_manoeuvres_beat_raw_gps() {
    for name in ["straight-uturn", "slalom", "circle"] {
        let log = read(&sample(name));
        let est = estimate(&log, &Vehicle::rcv(), &Config::default()).unwrap();
        assert!(all_finite(&est.rows), "{name}");
        let (acc, raw) = score(&log.truth, &est.rows, est.frame.heading0(), &log).unwrap();
        let raw = raw.unwrap();
        assert!(
            acc.rms_m < 0.8 * raw.rms_m,
            "{name}: {} vs raw {}",
            acc.rms_m,
            raw.rms_m
        );
        assert!(acc.rms_vy.flatten().unwrap() <= 0.05, "{name}");
        assert!(acc.rms_yaw_rate.flatten().unwrap() <= 0.005, "{name}");
        assert!(acc.rms_vx.flatten().unwrap() <= 0.10, "{name}");
    }
}

/// The thesis's α = 0.001 (weights near ±10⁶), a wide α, both tyre models,
/// the single-track body, the thesis layout, forward and smoothed: all stay
/// finite with positive variances on a slalom that starts and ends parked.
#[test]
fn numerically_sound_across_configurations() {
    let log = read(&sample("slalom"));
    let mut variants = Vec::new();
    for alpha in [1e-3, 0.5] {
        for tyre in [
            rcv_est::model::TyreModel::Linear,
            rcv_est::model::TyreModel::MagicFormula,
        ] {
            for smooth in [false, true] {
                let mut c = Config::default();
                c.ukf.alpha = alpha;
                c.dynamics.tyre = tyre;
                c.smooth = smooth;
                variants.push(c);
            }
        }
    }
    let mut c = Config::default();
    c.dynamics.model = rcv_est::config::BodyModel::SingleTrack;
    variants.push(c);
    variants.push(Config {
        method: Method::Thesis,
        ..Default::default()
    });
    for c in variants {
        let est = estimate(&log, &Vehicle::rcv(), &c).unwrap();
        assert!(all_finite(&est.rows), "{c:?}");
        assert!(est
            .rows
            .iter()
            .all(|r| r.sd_vy > 0.0 && r.sd_yaw_rate > 0.0 && r.sd_x > 0.0));
        assert_eq!(est.rejected_steps, 0, "{c:?}");
    }
}

/// Parked for the whole log: every velocity stays at zero (kinematic model
/// at standstill), nothing diverges.
#[test]
fn standstill_log_stays_at_rest() {
    let mut log = read(&sample("circle"));
    let t_end = log.imu[0].t + 4.0; // the simulated logs are parked for 5 s at the start
    log.imu.retain(|s| s.t < t_end);
    log.wheels.retain(|s| s.t < t_end);
    log.steering.retain(|s| s.t < t_end);
    log.gps.retain(|s| s.t < t_end);
    let est = estimate(&log, &Vehicle::rcv(), &Config::default()).unwrap();
    assert!(all_finite(&est.rows));
    for r in &est.rows {
        assert!(
            r.vx.abs() < 0.05 && r.vy.abs() < 0.05 && r.yaw_rate.abs() < 0.01,
            "{r:?}"
        );
    }
}

/// The same drive recorded heading east and heading north gives the same
/// body-frame estimates (course conventions, frames).
#[test]
fn heading_east_and_north_give_the_same_body_frame_results() {
    let run = |heading: f64| {
        let mut c = SimConfig::new(Scenario::Slalom);
        c.heading0_rad = heading;
        let log = simulate(&c, &Vehicle::rcv());
        let mut cfg = Config::default();
        cfg.gps.latency_s = Some(0.0);
        // The configured pipeline: the self-repair's choice depends on the
        // fixes' errors, which the two runs draw differently.
        cfg.gps.auto_repair = false;
        estimate(&log, &Vehicle::rcv(), &cfg).unwrap()
    };
    let (east, north) = (run(0.0), run(std::f64::consts::FRAC_PI_2));
    assert_eq!(east.rows.len(), north.rows.len());
    let n = east.rows.len() as f64;
    let rms = |f: &dyn Fn(&rcv_est::trajectory::StateRow) -> f64| {
        (east
            .rows
            .iter()
            .zip(&north.rows)
            .map(|(a, b)| (f(a) - f(b)).powi(2))
            .sum::<f64>()
            / n)
            .sqrt()
    };
    // The GPS errors are drawn in East-North, so the two runs see them rotated:
    // body-frame velocities may differ by the filter's own noise, not more.
    assert!(rms(&|r| r.vx) < 0.02, "vx {}", rms(&|r| r.vx));
    assert!(rms(&|r| r.vy) < 0.01, "vy {}", rms(&|r| r.vy));
    assert!(rms(&|r| r.yaw_rate) < 0.002, "r {}", rms(&|r| r.yaw_rate));
    // And the yaw differs by the 90° of the rotation.
    let dyaw = east
        .rows
        .iter()
        .zip(&north.rows)
        .map(|(a, b)| ((b.yaw - a.yaw + 540.0) % 360.0) - 180.0);
    assert!(dyaw.map(|d| (d - 90.0).abs()).fold(0.0, f64::max) < 2.0);
}

/// `rcv-est fuse` writes what SPEC section 4 promises.
#[test]
fn fuse_writes_estimates_and_summary() {
    let out = tempfile::tempdir().unwrap();
    let dir = out.path().join("run");
    let log = sample("straight-uturn");
    rcv_est()
        .args([
            "fuse",
            log.to_str().unwrap(),
            "-o",
            dir.to_str().unwrap(),
            "--format",
            "csv,tum",
        ])
        .args(["--truth", log.join("truth.csv").to_str().unwrap()])
        .assert()
        .success();
    let (header, rows) = read_numeric_csv(&dir.join("estimates.csv"));
    assert_eq!(header, ESTIMATE_COLUMNS.to_vec());
    assert_eq!(
        rows.len(),
        std::fs::read_to_string(log.join("imu.csv"))
            .unwrap()
            .lines()
            .count()
            - 1
    );
    assert!(rows.iter().flatten().all(|v| v.is_finite()));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    for k in [
        "log",
        "duration_s",
        "samples",
        "rates_hz",
        "filter",
        "runtime_s",
        "warnings",
        "rejected_fixes",
        "estimated",
        "cep",
    ] {
        assert!(s.get(k).is_some(), "summary.json lacks {k}");
    }
    for k in [
        "gps_latency_s",
        "gps_latency_sd_s",
        "wheel_scale",
        "wheel_scale_sd",
        "gyro_bias_rad_s",
        "gyro_bias_sd_rad_s",
        "ay_bias_m_s2",
        "ay_bias_sd_m_s2",
    ] {
        assert!(s["estimated"].get(k).is_some(), "estimated lacks {k}");
    }
    assert!(s["cep"]["rms_m"].as_f64().unwrap() > 0.0);
    assert!(dir.join("estimates.tum").exists());
    assert!(dir.join("innovations.csv").exists());
    assert!(dir.join("sensor_errors.csv").exists());
    // A second run refuses to overwrite; --force does.
    rcv_est()
        .args(["fuse", log.to_str().unwrap(), "-o", dir.to_str().unwrap()])
        .assert()
        .code(1)
        .stderr(predicates::str::contains("--force"));
    rcv_est()
        .args([
            "fuse",
            log.to_str().unwrap(),
            "-o",
            dir.to_str().unwrap(),
            "--force",
            "--no-smooth",
            "--method",
            "thesis",
        ])
        .assert()
        .success();
}

/// A batch goes on past a log that fails, and the exit code says so.
#[test]
fn a_failing_log_does_not_stop_the_batch() {
    let out = tempfile::tempdir().unwrap();
    let good = sample("circle");
    rcv_est()
        .args([
            "fuse",
            good.to_str().unwrap(),
            "no/such/log",
            "-o",
            out.path().to_str().unwrap(),
            "--jobs",
            "2",
        ])
        .assert()
        .code(1)
        .stderr(predicates::str::contains("no/such/log"));
    assert!(out.path().join("circle").join("estimates.csv").exists());
}

#[test]
fn print_config_round_trips() {
    let o = rcv_est()
        .args(["fuse", "--print-config"])
        .assert()
        .success();
    let text = String::from_utf8(o.get_output().stdout.clone()).unwrap();
    let c = Config::from_toml_str(&text, Path::new("printed.toml")).unwrap();
    assert_eq!(c, Config::default());
}

/// The latency issue's simulated target: on each manoeuvre with 0.2 s of
/// GPS latency injected, the estimate is within 0.02 s of it when the fit
/// may use the fixes' speed (the simulator stamps speed and position at the
/// same epoch), and within its own 3σ either way; the speed's own delay,
/// a diagnostic in `estimated`, is 0.2 s too.
#[test]
fn simulated_latency_is_found_within_0_02_s_from_the_fixes_speed() {
    for scenario in [Scenario::StraightUturn, Scenario::Slalom, Scenario::Circle] {
        let mut sim = SimConfig::new(scenario);
        sim.seed = 2;
        sim.gps.latency_s = 0.2;
        let log = simulate(&sim, &Vehicle::rcv());
        for from_speed in [false, true] {
            let mut cfg = Config::default();
            cfg.gps.latency_from_speed = from_speed;
            let est = estimate(&log, &Vehicle::rcv(), &cfg).unwrap();
            let l = est.estimated.gps_latency_s.unwrap();
            let sd = est.estimated.gps_latency_sd_s.unwrap();
            assert!(
                (l - 0.2).abs() < 3.0 * sd,
                "{scenario:?} {from_speed}: {l} ± {sd}"
            );
            if from_speed {
                assert!((l - 0.2).abs() <= 0.02, "{scenario:?}: {l} ± {sd}");
            }
            // The speed's own delay, reported either way, is the same 0.2 s.
            let ls = est.estimated.gps_speed_latency_s.unwrap();
            assert!((ls - 0.2).abs() <= 0.02, "{scenario:?}: speed {ls}");
        }
    }
}

/// The position latency fit has no systematic bias and its σ covers its
/// error: over seeds 1–6 of each manoeuvre, with 0 and 0.2 s injected
/// (default config, no speed in the fit), every estimate is within 3σ of
/// the truth allowing for the 0.2 s prior's pull towards 0 (a posterior
/// mean is L·(1 − σ²/σ_p²) on average, at most L·σ²/σ_p² short of L with the
/// reported σ), and the mean of (L̂ − L)/σ over the seeds is within 3/√6 of
/// that pull (the mean of six unit normals has a σ of 1/√6). The seeds
/// share their GPS error draws across manoeuvres, so only seeds are
/// counted as independent.
#[test]
fn the_latency_fit_is_unbiased_and_its_sigma_covers_it_over_seeds() {
    use rcv_est::estimator::{estimate_latency, latency::LATENCY_PRIOR_SD_S};
    let veh = Vehicle::rcv();
    let seeds = 1..=6u64;
    let n = seeds.clone().count() as f64;
    for scenario in [Scenario::StraightUturn, Scenario::Slalom, Scenario::Circle] {
        for truth in [0.0, 0.2] {
            let (mut z_sum, mut pull_sum) = (0.0, 0.0);
            for seed in seeds.clone() {
                let mut sim = SimConfig::new(scenario);
                sim.seed = seed;
                sim.gps.latency_s = truth;
                let log = simulate(&sim, &veh);
                let (fits, _) = estimate_latency(&log, &veh, &Config::default()).unwrap();
                let f = fits.fixes.unwrap();
                let pull = truth * (f.sd_s / LATENCY_PRIOR_SD_S).powi(2);
                let err = f.latency_s - truth;
                assert!(
                    err >= -pull - 3.0 * f.sd_s && err <= 3.0 * f.sd_s,
                    "{scenario:?} seed {seed}, {truth} s: {} ± {}",
                    f.latency_s,
                    f.sd_s
                );
                z_sum += err / f.sd_s;
                pull_sum += pull / f.sd_s;
            }
            let (z, pull) = (z_sum / n, pull_sum / n);
            let lim = 3.0 / n.sqrt();
            assert!(
                z >= -pull - lim && z <= lim,
                "{scenario:?}, {truth} s: mean (L̂ − L)/σ {z:.2}, pull {pull:.2}"
            );
        }
    }
}

/// Issue 14's long constant circles: a time shift of a circle is a
/// rotation, so only the start and the stop tell the latency, and laps
/// added between them add nothing. Over seeds 1–3 with no latency, a
/// 5-minute circle's position fit is no surer than the 1-minute circle's
/// (σ at least 0.9 × its σ), its error is within 2σ; the fixes' speed
/// (stamped with the positions by the simulator) dates the fixes to
/// 0.02 s; and where σ is above the warning's threshold, the warning
/// gives that speed's delay and names the setting that would use it.
#[test]
fn long_constant_circles_are_dated_by_their_start_and_stop_alone() {
    use rcv_est::estimator::{estimate_latency, LATENCY_SD_WARN_S};
    let veh = Vehicle::rcv();
    for seed in 1..=3u64 {
        let fit_of = |duration_s: Option<f64>| {
            let mut sim = SimConfig::new(Scenario::Circle);
            sim.seed = seed;
            sim.duration_s = duration_s;
            let log = simulate(&sim, &veh);
            estimate_latency(&log, &veh, &Config::default()).unwrap()
        };
        let (short, _) = fit_of(None);
        let (long, warnings) = fit_of(Some(300.0));
        let (s, l) = (short.fixes.unwrap(), long.fixes.unwrap());
        assert!(l.sd_s >= 0.9 * s.sd_s, "seed {seed}: {l:?} vs {s:?}");
        assert!(l.latency_s.abs() <= 2.0 * l.sd_s, "seed {seed}: {l:?}");
        let speed = long.speed.unwrap();
        assert!(speed.latency_s.abs() <= 0.02, "seed {seed}: {speed:?}");
        let names = warnings
            .iter()
            .any(|w| w.contains("poorly determined") && w.contains("gps.latency_from_speed"));
        assert_eq!(
            names,
            l.sd_s > LATENCY_SD_WARN_S,
            "seed {seed}: {warnings:?}"
        );
    }
}

/// The filtered states a smoothed dynamics pass keeps (`keep_forward`) are
/// bit for bit those of a pass without smoothing, and the self-repair's
/// probe over them (`nav_forward_innovations`) scores the fixes exactly as
/// a whole forward run with the course off does: the probe that reuses the
/// latency fit's pass is that run but for the GPS speed's latency (here 0
/// for both). The pass that smooths the means alone (the latency fit's)
/// gives the full smoother's means bit for bit. Over two manoeuvres and two
/// seeds.
#[test]
fn the_fit_pass_forward_states_are_a_forward_pass() {
    use rcv_est::estimator::dynamics::Smoothing;
    use rcv_est::estimator::{
        dynamics, estimate_as_configured, nav_forward_innovations, preprocess, speed_scale_plan,
        widen_heading_prior,
    };
    let veh = Vehicle::rcv();
    for (scenario, seed) in [(Scenario::Slalom, 1), (Scenario::Circle, 2)] {
        let mut c = SimConfig::new(scenario);
        c.seed = seed;
        let log = simulate(&c, &veh);
        let mut cfg = Config::default();
        cfg.gps.latency_s = Some(0.0);
        cfg.gps.use_course = false;
        cfg.smooth = false;
        let prep =
            preprocess::prepare(&log, &veh, cfg.road.bank_rad, cfg.measurement.min_speed_m_s);
        // The dynamics block's configuration, as the pipeline forms it.
        let mut dcfg = speed_scale_plan(&cfg, true).dynamics;
        widen_heading_prior(&mut dcfg, prep.heading0_sd);
        let pass = |smoothing| {
            dynamics::run_method(&veh, &prep, &prep.gps, &dcfg, smoothing, true).unwrap()
        };
        let smoothed = pass(Smoothing::Full);
        let forward = pass(Smoothing::Off);
        // The latency fit's pass smooths the means alone: the same means.
        let means = pass(Smoothing::Means);
        assert_eq!(means.forward, smoothed.forward);
        assert_eq!(means.states.len(), smoothed.states.len());
        for (m, s) in means.states.iter().zip(&smoothed.states) {
            let mean = |d: &dynamics::DynState| {
                [
                    d.t,
                    d.vx,
                    d.vy,
                    d.r,
                    d.psi,
                    d.gyro_bias,
                    d.ay_bias,
                    d.wheel_scale,
                ]
            };
            assert_eq!(mean(m), mean(s), "{scenario:?} seed {seed}");
            assert!(m.sd_vx.is_nan() && m.sd_psi.is_nan() && m.sd_wheel_scale.is_nan());
        }
        assert!(forward.forward.is_empty(), "a forward pass keeps no copy");
        assert_eq!(smoothed.forward.len(), prep.imu.len());
        assert!(
            smoothed.forward == forward.states,
            "{scenario:?} seed {seed}"
        );
        assert!(
            smoothed.states != forward.states,
            "the smoother moved the states"
        );
        let probe = nav_forward_innovations(&veh, &smoothed.forward, &prep.gps, &cfg).unwrap();
        let whole = estimate_as_configured(&log, &veh, &cfg).unwrap();
        let gps = |inn: &[rcv_est::estimator::Innovation]| -> Vec<_> {
            inn.iter().filter(|i| i.sensor == "gps").copied().collect()
        };
        assert!(!gps(&probe).is_empty());
        assert_eq!(
            gps(&probe),
            gps(&whole.innovations),
            "{scenario:?} seed {seed}"
        );
    }
}
