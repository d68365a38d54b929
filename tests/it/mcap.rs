//! Integration tests: MCAP logs (SPEC section 3) and `estimates.mcap`.
//!
//! The interoperability fixtures in tests/fixtures/mcap/ were written by the
//! PyPI `mcap` and `mcap-ros2-support` packages (make_fixtures.py) from the
//! CSV files in tests/fixtures/mcap/rav4-10s/; here they are compared with
//! those CSV files, parsed directly. Corrupt files are made by hand (bytes)
//! or with the `mcap` crate's writer.
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rcv_est::error::Error;
use rcv_est::io::mcap::{read_estimates_mcap, read_log, write_estimates_mcap, write_log};
use rcv_est::io::ReadOptions;
use rcv_est::log::{
    GpsFix, ImuSample, Log, RefSample, RoadSample, SteerAngle, SteeringSample, WheelSample,
    WheelUnit,
};
use rcv_est::trajectory::StateRow;

use crate::common::{read_numeric_csv, root};
use crate::mcap_bad::{json_log, make_mcap, write_tmp};

pub(crate) fn fixture(name: &str) -> PathBuf {
    root().join("tests/fixtures/mcap").join(name)
}

pub(crate) fn opts() -> ReadOptions {
    ReadOptions::default()
}

/// A CSV file of the 10 s fixture as {column: values}.
fn csv_columns(stream: &str) -> BTreeMap<String, Vec<f64>> {
    let (header, rows) = read_numeric_csv(&fixture(&format!("rav4-10s/{stream}.csv")));
    header
        .iter()
        .enumerate()
        .map(|(i, h)| (h.clone(), rows.iter().map(|r| r[i]).collect()))
        .collect()
}

/// Checks one fixture against the CSV files. `t_tol`: 0 where the time is
/// the JSON `t`, 1e-9 s where it comes from integer nanoseconds; `ros2`:
/// IMU and GPS came as CDR (no course/speed; exact values otherwise).
fn check_fixture(log: &Log, t_tol: f64, ros2: bool) {
    let close_t = |a: f64, b: f64| (a - b).abs() <= t_tol;
    let imu = csv_columns("imu");
    assert_eq!(log.imu.len(), imu["t"].len());
    for (i, s) in log.imu.iter().enumerate() {
        assert!(
            close_t(s.t, imu["t"][i]),
            "imu t {} vs {}",
            s.t,
            imu["t"][i]
        );
        assert_eq!(s.ax, Some(imu["ax"][i]));
        assert_eq!(s.ay, imu["ay"][i]);
        assert_eq!(s.az, Some(imu["az"][i]));
        assert_eq!(s.gx, Some(imu["gx"][i]));
        assert_eq!(s.gy, Some(imu["gy"][i]));
        assert_eq!(s.gz, imu["gz"][i]);
    }
    let wh = csv_columns("wheels");
    assert_eq!(log.wheel_unit, WheelUnit::LinearMPerS);
    assert_eq!(log.wheels.len(), wh["t"].len());
    for (i, s) in log.wheels.iter().enumerate() {
        assert!(close_t(s.t, wh["t"][i]));
        let want = [wh["v_fl"][i], wh["v_fr"][i], wh["v_rl"][i], wh["v_rr"][i]];
        assert_eq!(s.speed, want);
    }
    let st = csv_columns("steering");
    assert_eq!(log.steering.len(), st["t"].len());
    for (i, s) in log.steering.iter().enumerate() {
        assert!(close_t(s.t, st["t"][i]));
        assert_eq!(s.angle, SteerAngle::SteeringWheel(st["sw"][i]));
    }
    let gps = csv_columns("gps");
    assert_eq!(log.gps.len(), gps["t"].len());
    for (i, s) in log.gps.iter().enumerate() {
        assert!(close_t(s.t, gps["t"][i]));
        assert_eq!(
            (s.lat, s.lon, s.alt),
            (gps["lat"][i], gps["lon"][i], Some(gps["alt"][i]))
        );
        if ros2 {
            assert_eq!((s.speed, s.course, s.hacc), (None, None, None));
        } else {
            assert_eq!(s.speed, Some(gps["speed"][i]));
            assert_eq!(s.course, Some(gps["course"][i]));
            assert_eq!(s.hacc, None);
        }
    }
    let tr = csv_columns("truth");
    assert_eq!(log.truth.len(), tr["t"].len());
    for (i, s) in log.truth.iter().enumerate() {
        assert!(close_t(s.t, tr["t"][i]));
        assert_eq!((s.lat, s.lon), (tr["lat"][i], tr["lon"][i]));
        assert_eq!(s.yaw, Some(tr["yaw"][i]));
        assert_eq!(s.yaw_rate, Some(tr["yaw_rate"][i]));
    }
    assert!(log.road.is_empty());
}

#[test]
fn python_json_zstd_fixture_equals_csv() {
    let log = read_log(&fixture("rav4-10s-json-zstd.mcap"), &opts()).unwrap();
    check_fixture(&log, 0.0, false);
    assert!(log.warnings.is_empty(), "{:?}", log.warnings);
}

#[test]
fn python_json_lz4_without_summary_fixture_equals_csv() {
    // No `t` fields: times are the log times (integer ns from the CSV text).
    let log = read_log(&fixture("rav4-10s-json-lz4-noindex.mcap"), &opts()).unwrap();
    check_fixture(&log, 1e-9, false);
    assert!(log.warnings.is_empty(), "{:?}", log.warnings);
}

#[test]
fn python_ros2_cdr_fixture_equals_csv_and_skips_no_fix() {
    let log = read_log(&fixture("rav4-10s-ros2.mcap"), &opts()).unwrap();
    check_fixture(&log, 1e-9, true);
    assert_eq!(log.warnings.len(), 1, "{:?}", log.warnings);
    assert!(
        log.warnings[0].contains("1 NavSatFix"),
        "{:?}",
        log.warnings
    );
    assert!(log.warnings[0].contains("no fix"), "{:?}", log.warnings);
}

// ---------------------------------------------------------------- writing

/// A log with awkward numbers (random mantissas over 16 decades) in every
/// stream and optional column, times increasing with random steps.
fn random_log(seed: u64, n: usize, unit: WheelUnit) -> Log {
    let rng = std::cell::RefCell::new(rand_chacha::ChaCha8Rng::seed_from_u64(seed));
    let x = |scale: f64| -> f64 {
        let mut r = rng.borrow_mut();
        let m: f64 = r.random_range(-1.0..1.0);
        let e: i32 = r.random_range(-12..4);
        scale * m * 10f64.powi(e)
    };
    let jitter = || -> f64 { rng.borrow_mut().random_range(0.0..0.004) };
    let mut log = Log {
        wheel_unit: unit,
        ..Log::default()
    };
    for i in 0..n {
        let t = 1000.0 + i as f64 * 0.01 + jitter();
        log.imu.push(ImuSample {
            t,
            ax: (i % 3 != 0).then(|| x(10.0)),
            ay: x(10.0),
            az: (i % 5 != 0).then(|| x(10.0)),
            gx: Some(x(1.0)),
            gy: (i % 7 != 0).then(|| x(1.0)),
            gz: x(1.0),
        });
        if i % 3 == 0 {
            log.wheels.push(WheelSample {
                t: t + 0.001,
                speed: [x(30.0), x(30.0), x(30.0), x(30.0)],
            });
            let angle = if i % 2 == 0 {
                SteerAngle::RoadWheels([x(0.3), x(0.3), x(0.3), x(0.3)])
            } else {
                SteerAngle::SteeringWheel(x(5.0))
            };
            log.steering.push(SteeringSample {
                t: t + 0.002,
                angle,
            });
        }
        if i % 25 == 0 {
            log.gps.push(GpsFix {
                t: t + 0.003,
                lat: 59.65 + x(1e-3),
                lon: 17.94 + x(1e-3),
                alt: (i % 2 == 0).then(|| 40.0 + x(1.0)),
                course: Some(x(180.0).abs()),
                speed: (i % 3 != 0).then(|| x(30.0).abs()),
                hacc: Some(x(3.0).abs() + 0.1),
            });
            log.road.push(RoadSample {
                t: t + 0.004,
                bank: x(0.1),
                slope: x(0.1),
            });
        }
        if i % 10 == 0 {
            log.truth.push(RefSample {
                t: t + 0.005,
                lat: 59.65 + x(1e-3),
                lon: 17.94 + x(1e-3),
                alt: Some(x(50.0)),
                vx: Some(x(30.0)),
                vy: (i % 20 == 0).then(|| x(1.0)),
                yaw: Some(x(180.0)),
                yaw_rate: Some(x(1.0)),
            });
        }
    }
    log
}

#[test]
fn write_log_json_round_trips_exactly() {
    let dir = tempfile::tempdir().unwrap();
    for (k, unit) in [WheelUnit::AngularRadPerS, WheelUnit::LinearMPerS]
        .into_iter()
        .enumerate()
    {
        let log = random_log(7 + k as u64, 600, unit);
        let p = dir.path().join(format!("log{k}.mcap"));
        write_log(&log, &p, false, false).unwrap();
        let back = read_log(&p, &opts()).unwrap();
        assert_eq!(back.imu, log.imu);
        assert_eq!(back.wheel_unit, log.wheel_unit);
        assert_eq!(back.wheels, log.wheels);
        assert_eq!(back.steering, log.steering);
        assert_eq!(back.gps, log.gps);
        assert_eq!(back.road, log.road);
        assert_eq!(back.truth, log.truth);
        assert!(back.warnings.is_empty() && back.bad_rows.is_empty());
    }
}

#[test]
fn write_log_ros2_round_trips_imu_and_gps_through_cdr() {
    let dir = tempfile::tempdir().unwrap();
    let log = random_log(11, 400, WheelUnit::AngularRadPerS);
    let p = dir.path().join("ros2.mcap");
    write_log(&log, &p, false, true).unwrap();
    let back = read_log(&p, &opts()).unwrap();
    // Stamps are whole nanoseconds: |Δt| ≤ 0.5 ns + rounding of t ≈ 1000 s.
    let tol = 0.6e-9;
    assert_eq!(back.imu.len(), log.imu.len());
    for (a, b) in back.imu.iter().zip(&log.imu) {
        assert!((a.t - b.t).abs() <= tol, "{} {}", a.t, b.t);
        assert_eq!(ImuSample { t: b.t, ..*a }, *b);
    }
    assert_eq!(back.gps.len(), log.gps.len());
    for (a, b) in back.gps.iter().zip(&log.gps) {
        assert!((a.t - b.t).abs() <= tol);
        assert_eq!((a.lat, a.lon, a.alt), (b.lat, b.lon, b.alt));
        // hacc → covariance hacc² → sqrt((hacc² + hacc²)/2): exact in IEEE arithmetic.
        assert_eq!(a.hacc, b.hacc);
        assert_eq!((a.course, a.speed), (None, None));
    }
    assert_eq!(back.wheels, log.wheels);
    assert_eq!(back.steering, log.steering);
    assert_eq!(back.road, log.road);
    assert_eq!(back.truth, log.truth);
    // The channels are what ROS 2 tools expect.
    let bytes = std::fs::read(&p).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let enc: BTreeMap<String, (String, String, String)> = summary
        .channels
        .values()
        .map(|c| {
            let s = c.schema.as_ref().unwrap();
            (
                c.topic.clone(),
                (
                    c.message_encoding.clone(),
                    s.name.clone(),
                    s.encoding.clone(),
                ),
            )
        })
        .collect();
    assert_eq!(
        enc["/imu"],
        ("cdr".into(), "sensor_msgs/msg/Imu".into(), "ros2msg".into())
    );
    assert_eq!(
        enc["/gps"],
        (
            "cdr".into(),
            "sensor_msgs/msg/NavSatFix".into(),
            "ros2msg".into()
        )
    );
    assert_eq!(enc["/wheels"].0, "json");
}

#[test]
fn write_log_never_overwrites_without_force() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("x.mcap");
    std::fs::write(&p, b"keep").unwrap();
    let log = random_log(1, 30, WheelUnit::AngularRadPerS);
    let e = write_log(&log, &p, false, false).unwrap_err();
    assert!(matches!(e, Error::OutputExists { .. }), "{e}");
    assert_eq!(std::fs::read(&p).unwrap(), b"keep");
    write_log(&log, &p, true, false).unwrap();
    assert!(read_log(&p, &opts()).is_ok());
}

// ---------------------------------------------------------- estimates.mcap

fn some_rows() -> (Vec<StateRow>, Vec<GpsFix>) {
    let rows: Vec<StateRow> = (0..50)
        .map(|i| {
            let mut v = [0.0; 16];
            for (k, x) in v.iter_mut().enumerate() {
                *x = (i * 16 + k) as f64 * 0.37 + 0.1;
            }
            v[0] = 100.0 + i as f64 * 0.01;
            v[3] = 59.65 + i as f64 * 1e-6;
            v[4] = 17.94;
            StateRow::from_values(v)
        })
        .collect();
    let gps = (0..5)
        .map(|i| GpsFix {
            t: 100.0 + i as f64 * 0.1,
            lat: 59.65,
            lon: 17.94,
            alt: Some(40.0),
            course: None,
            speed: None,
            hacc: (i % 2 == 0).then_some(2.0),
        })
        .collect();
    (rows, gps)
}

#[test]
fn estimates_mcap_reads_back_with_our_reader() {
    let (mut rows, gps) = some_rows();
    rows[3].sd_yaw = f64::NAN;
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("estimates.mcap");
    write_estimates_mcap(&p, &rows, &gps, None, false).unwrap();
    let mut back = read_estimates_mcap(&p).unwrap();
    assert!(back[3].sd_yaw.is_nan());
    (back[3].sd_yaw, rows[3].sd_yaw) = (0.0, 0.0);
    assert_eq!(back, rows);
    assert!(write_estimates_mcap(&p, &rows, &gps, None, false).is_err());
}

const PY_READER: &str = r#"
import json, sys
from mcap.reader import make_reader
out = {}
with open(sys.argv[1], "rb") as f:
    r = make_reader(f)
    for schema, channel, message in r.iter_messages():
        d = out.setdefault(channel.topic, {"n": 0, "schema": schema.name, "enc": schema.encoding, "msgs": []})
        d["n"] += 1
        if len(d["msgs"]) < 3:
            d["msgs"].append({"log_time": message.log_time, "data": json.loads(message.data)})
print(json.dumps(out))
"#;

#[test]
fn estimates_mcap_reads_back_with_the_python_mcap_reader() {
    if !python_has("mcap.reader") {
        return;
    }
    let (rows, gps) = some_rows();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("estimates.mcap");
    write_estimates_mcap(&p, &rows, &gps, None, false).unwrap();
    let v = python_json(PY_READER, &p);
    assert_eq!(v["/estimate"]["n"], 50);
    assert_eq!(v["/estimate"]["schema"], "rcv_est.Estimate");
    assert_eq!(v["/estimate"]["enc"], "jsonschema");
    let first = &v["/estimate"]["msgs"][0];
    assert_eq!(first["log_time"], 100_000_000_000u64);
    assert_eq!(first["data"]["x"].as_f64(), Some(rows[0].x));
    assert_eq!(
        first["data"]["sd_yaw_rate"].as_f64(),
        Some(rows[0].sd_yaw_rate)
    );
    assert_eq!(v["/estimate/fix"]["n"], 50);
    assert_eq!(v["/estimate/fix"]["schema"], "foxglove.LocationFix");
    let fix = &v["/estimate/fix"]["msgs"][1]["data"];
    assert_eq!(fix["timestamp"]["sec"], 100);
    assert_eq!(fix["timestamp"]["nsec"], 10_000_000);
    assert_eq!(fix["latitude"].as_f64(), Some(rows[1].lat));
    assert_eq!(fix["position_covariance_type"], 2);
    let var = 0.5 * (rows[1].sd_x.powi(2) + rows[1].sd_y.powi(2));
    assert_eq!(fix["position_covariance"][0].as_f64(), Some(var));
    assert_eq!(fix["position_covariance"][4].as_f64(), Some(var));
    assert_eq!(fix["position_covariance"].as_array().unwrap().len(), 9);
    assert_eq!(v["/gps/raw"]["n"], 5);
    let raw = &v["/gps/raw"]["msgs"];
    assert_eq!(raw[0]["data"]["position_covariance"][0].as_f64(), Some(4.0));
    assert_eq!(raw[0]["data"]["position_covariance_type"], 2);
    assert_eq!(raw[1]["data"]["position_covariance_type"], 0);
}

// ------------------------------------------------------------ sample log

/// The comma2k19 RAV4 CSV log as a [`Log`], parsed here directly.
fn rav4_from_csv(dir: &Path) -> Log {
    let cols = |s: &str| -> BTreeMap<String, Vec<f64>> {
        let (header, rows) = read_numeric_csv(&dir.join(format!("{s}.csv")));
        header
            .iter()
            .enumerate()
            .map(|(i, h)| (h.clone(), rows.iter().map(|r| r[i]).collect()))
            .collect()
    };
    let (imu, wh, st, gps, tr) = (
        cols("imu"),
        cols("wheels"),
        cols("steering"),
        cols("gps"),
        cols("truth"),
    );
    Log {
        imu: (0..imu["t"].len())
            .map(|i| ImuSample {
                t: imu["t"][i],
                ax: Some(imu["ax"][i]),
                ay: imu["ay"][i],
                az: Some(imu["az"][i]),
                gx: Some(imu["gx"][i]),
                gy: Some(imu["gy"][i]),
                gz: imu["gz"][i],
            })
            .collect(),
        wheel_unit: WheelUnit::LinearMPerS,
        wheels: (0..wh["t"].len())
            .map(|i| WheelSample {
                t: wh["t"][i],
                speed: [wh["v_fl"][i], wh["v_fr"][i], wh["v_rl"][i], wh["v_rr"][i]],
            })
            .collect(),
        steering: (0..st["t"].len())
            .map(|i| SteeringSample {
                t: st["t"][i],
                angle: SteerAngle::SteeringWheel(st["sw"][i]),
            })
            .collect(),
        gps: (0..gps["t"].len())
            .map(|i| GpsFix {
                t: gps["t"][i],
                lat: gps["lat"][i],
                lon: gps["lon"][i],
                alt: Some(gps["alt"][i]),
                course: Some(gps["course"][i]),
                speed: Some(gps["speed"][i]),
                hacc: None,
            })
            .collect(),
        truth: (0..tr["t"].len())
            .map(|i| RefSample {
                t: tr["t"][i],
                lat: tr["lat"][i],
                lon: tr["lon"][i],
                alt: Some(tr["alt"][i]),
                vx: Some(tr["vx"][i]),
                vy: Some(tr["vy"][i]),
                yaw: Some(tr["yaw"][i]),
                yaw_rate: Some(tr["yaw_rate"][i]),
            })
            .collect(),
        ..Log::default()
    }
}

/// The tracked sample-logs/*.mcap files are what
/// `cargo run --example make_sample_mcaps` makes from the CSV logs beside
/// them (the RAV4 log parsed directly, the slalom by the CSV log reader,
/// then `write_log`): written again here into a temporary folder, byte for
/// byte the same.
#[test]
fn sample_mcaps_are_remade_byte_for_byte() {
    let tmp = tempfile::tempdir().unwrap();
    let rav4 = rav4_from_csv(&root().join("sample-logs/comma2k19-rav4"));
    let slalom = rcv_est::io::read_log(&root().join("sample-logs/slalom"), &opts()).unwrap();
    for (log, mcap) in [(rav4, "comma2k19-rav4.mcap"), (slalom, "slalom.mcap")] {
        let out = tmp.path().join(mcap);
        write_log(&log, &out, false, false).unwrap();
        let tracked = std::fs::read(root().join("sample-logs").join(mcap)).unwrap();
        assert!(
            std::fs::read(&out).unwrap() == tracked,
            "sample-logs/{mcap} differs from what the example writes"
        );
    }
}

#[test]
fn sample_log_mcap_has_the_rav4_log() {
    let log = read_log(&root().join("sample-logs/comma2k19-rav4.mcap"), &opts()).unwrap();
    // Row counts of the CSV files (wc -l minus the header).
    assert_eq!(log.imu.len(), 6256);
    assert_eq!(log.wheels.len(), 4974);
    assert_eq!(log.steering.len(), 4974);
    assert_eq!(log.gps.len(), 579);
    assert_eq!(log.truth.len(), 1200);
    // First rows of imu.csv and gps.csv, as text in the files.
    assert_eq!(
        log.imu[0],
        ImuSample {
            t: 46408.580034,
            ax: Some(1.074371),
            ay: 0.129211,
            az: Some(9.544968),
            gx: Some(-0.018326),
            gy: Some(-0.005814),
            gz: -0.003723,
        }
    );
    let g = log.gps[0];
    assert_eq!(
        (g.t, g.lat, g.lon),
        (46408.654976, 37.7209977, -122.4723053)
    );
    assert_eq!(
        (g.alt, g.speed, g.course),
        (Some(33.37), Some(7.823), Some(2.136))
    );
    assert_eq!(log.wheel_unit, WheelUnit::LinearMPerS);
    // Every sample equals the CSV files' numbers, parsed here directly.
    let csv = rav4_from_csv(&root().join("sample-logs/comma2k19-rav4"));
    assert_eq!(log.imu, csv.imu);
    assert_eq!(log.wheels, csv.wheels);
    assert_eq!(log.steering, csv.steering);
    assert_eq!(log.gps, csv.gps);
    assert_eq!(log.truth, csv.truth);
}

/// Each Python-made fixture read by the MCAP reader equals the same data
/// read from CSV by the CSV reader (times within 1 ns where they come from
/// integer nanoseconds; course/speed absent where GPS came as NavSatFix).
#[test]
fn python_fixtures_equal_the_csv_reader() {
    let csv = rcv_est::io::csv::read_log_dir(&fixture("rav4-10s"), &opts()).unwrap();
    for (name, exact_t, ros2) in [
        ("rav4-10s-json-zstd.mcap", true, false),
        ("rav4-10s-json-lz4-noindex.mcap", false, false),
        ("rav4-10s-ros2.mcap", false, true),
    ] {
        let mut m = read_log(&fixture(name), &opts()).unwrap();
        let snap = |t: &mut f64, want: f64| {
            assert!((*t - want).abs() <= 1e-9, "{name}: t {t} vs {want}");
            if !exact_t {
                *t = want;
            }
        };
        for (a, b) in m.imu.iter_mut().zip(&csv.imu) {
            snap(&mut a.t, b.t);
        }
        for (a, b) in m.wheels.iter_mut().zip(&csv.wheels) {
            snap(&mut a.t, b.t);
        }
        for (a, b) in m.steering.iter_mut().zip(&csv.steering) {
            snap(&mut a.t, b.t);
        }
        for (a, b) in m.gps.iter_mut().zip(&csv.gps) {
            snap(&mut a.t, b.t);
            if ros2 {
                (a.course, a.speed) = (b.course, b.speed);
            }
        }
        for (a, b) in m.truth.iter_mut().zip(&csv.truth) {
            snap(&mut a.t, b.t);
        }
        assert_eq!(m.imu, csv.imu, "{name}");
        assert_eq!(m.wheel_unit, csv.wheel_unit, "{name}");
        assert_eq!(m.wheels, csv.wheels, "{name}");
        assert_eq!(m.steering, csv.steering, "{name}");
        assert_eq!(m.gps, csv.gps, "{name}");
        assert_eq!(m.road, csv.road, "{name}");
        assert_eq!(m.truth, csv.truth, "{name}");
    }
}

/// True if python3 can import `module`; with env CI set, a missing module
/// fails the test instead of skipping it.
/// Runs `python3 -c SCRIPT FILE`, which must succeed, and parses what it
/// prints as JSON.
pub(crate) fn python_json(script: &str, file: &Path) -> serde_json::Value {
    let out = std::process::Command::new("python3")
        .args(["-c", script])
        .arg(file)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

pub(crate) fn python_has(module: &str) -> bool {
    let ok = std::process::Command::new("python3")
        .args(["-c", &format!("import {module}")])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !ok {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI is set but python3 cannot import `{module}` (pip install mcap mcap-ros2-support)"
        );
        eprintln!("skipped: python3 cannot import `{module}` (pip install mcap mcap-ros2-support)");
    }
    ok
}

const PY_ROS2_DECODE: &str = r#"
import json, sys
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
out = {"imu": [], "gps": []}
with open(sys.argv[1], "rb") as f:
    r = make_reader(f, decoder_factories=[DecoderFactory()])
    for schema, channel, message, m in r.iter_decoded_messages(topics=["/imu", "/gps"]):
        st = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        if channel.topic == "/imu":
            out["imu"].append([st, m.linear_acceleration.y, m.angular_velocity.z, m.orientation.w])
        else:
            out["gps"].append([st, m.latitude, m.longitude, m.status.status,
                               m.position_covariance[0], m.position_covariance_type])
print(json.dumps(out))
"#;

/// `write_log --ros2` output decoded by the independent Python ROS 2
/// decoder (mcap-ros2-support parses our .msg schema text itself).
#[test]
fn ros2_output_decodes_with_python_mcap_ros2() {
    if !python_has("mcap_ros2.decoder") {
        return;
    }
    let log = random_log(5, 200, WheelUnit::AngularRadPerS);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("ros2.mcap");
    write_log(&log, &p, false, true).unwrap();
    let v = python_json(PY_ROS2_DECODE, &p);
    let imu = v["imu"].as_array().unwrap();
    assert_eq!(imu.len(), log.imu.len());
    for (row, s) in imu.iter().zip(&log.imu) {
        let r: Vec<f64> = row
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert!((r[0] - s.t).abs() < 1e-6);
        assert_eq!((r[1], r[2], r[3]), (s.ay, s.gz, 1.0));
    }
    let gps = v["gps"].as_array().unwrap();
    assert_eq!(gps.len(), log.gps.len());
    for (row, g) in gps.iter().zip(&log.gps) {
        let r: Vec<f64> = row
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert_eq!((r[1], r[2], r[3]), (g.lat, g.lon, 0.0));
        assert_eq!(r[4], g.hacc.unwrap().powi(2));
        assert_eq!(r[5], 1.0);
    }
}

#[test]
fn mapping_renames_topics_and_fields_with_units() {
    let toml = r#"
[imu]
topic = "/sensors/imu"
[imu.columns]
gz = { name = "yaw_rate", unit = "deg/s" }
ay = "acc_y"
"#;
    let mapping =
        rcv_est::io::mapping::Mapping::from_toml(toml, Path::new("mapping.toml")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut chans = json_log(|_| r#"{"acc_y":2.5,"yaw_rate":180,"gz":7}"#.to_string());
    chans[0].0 = "/sensors/imu";
    let p = write_tmp(dir.path(), "mapped.mcap", &make_mcap(&chans, None));
    let o = ReadOptions {
        mapping,
        ..ReadOptions::default()
    };
    let log = read_log(&p, &o).unwrap();
    assert_eq!(log.imu.len(), 10);
    assert_eq!(log.imu[0].ay, 2.5);
    // 180 deg/s = π rad/s; the mapped name wins over a field named `gz`.
    assert!((log.imu[0].gz - std::f64::consts::PI).abs() < 1e-15);
    // Without the mapping, /sensors/imu is not the IMU topic.
    assert!(read_log(&p, &opts()).is_err());
}

/// `fuse` on an MCAP log gives the same estimates (within 1e-9) as on the
/// same log in CSV: the bundled RAV4 log and simulated slalom, and the
/// fixtures written by the independent Python tools.
#[test]
fn fuse_on_mcap_equals_fuse_on_csv() {
    use crate::common::sample;
    use rcv_est::config::Config;
    use rcv_est::vehicle::Vehicle;
    let cases = [
        (
            sample("comma2k19-rav4.mcap"),
            sample("comma2k19-rav4"),
            Vehicle::rav4(),
        ),
        (sample("slalom.mcap"), sample("slalom"), Vehicle::rcv()),
        (
            fixture("rav4-10s-json-zstd.mcap"),
            fixture("rav4-10s"),
            Vehicle::rav4(),
        ),
        (
            fixture("rav4-10s-ros2.mcap"),
            fixture("rav4-10s"),
            Vehicle::rav4(),
        ),
        (
            fixture("rav4-10s-json-lz4-noindex.mcap"),
            fixture("rav4-10s"),
            Vehicle::rav4(),
        ),
    ];
    for (mcap, csv, vehicle) in cases {
        let a = rcv_est::io::read_log(&mcap, &Default::default()).unwrap();
        let mut b = rcv_est::io::read_log(&csv, &Default::default()).unwrap();
        if mcap.to_string_lossy().contains("ros2") {
            // sensor_msgs/NavSatFix carries no course or speed over ground.
            for g in &mut b.gps {
                g.course = None;
                g.speed = None;
            }
        }
        let cfg = Config::default();
        let ea = rcv_est::estimator::estimate(&a, &vehicle, &cfg).unwrap();
        let eb = rcv_est::estimator::estimate(&b, &vehicle, &cfg).unwrap();
        assert_eq!(ea.rows.len(), eb.rows.len(), "{}", mcap.display());
        for (ra, rb) in ea.rows.iter().zip(&eb.rows) {
            for (x, y) in ra.values().iter().zip(rb.values()) {
                assert!(
                    (x - y).abs() <= 1e-9 * x.abs().max(1.0),
                    "{}: {x} vs {y}",
                    mcap.display()
                );
            }
        }
    }
}

#[test]
fn reading_from_bytes_is_reading_the_file() {
    // `read_log_from_bytes` (the fuzz target's entry point) is the code of
    // `read_log` without the disk: the same Log for every fixture (JSON zstd,
    // JSON lz4 without index, ROS 2 CDR), and for a file cut short the same
    // truncation warning, naming the given name and the cut's offset.
    for name in [
        "rav4-10s-json-zstd.mcap",
        "rav4-10s-json-lz4-noindex.mcap",
        "rav4-10s-ros2.mcap",
    ] {
        let p = fixture(name);
        let bytes = std::fs::read(&p).unwrap();
        let from_file = read_log(&p, &opts()).unwrap();
        let from_bytes = rcv_est::io::mcap::read_log_from_bytes(&p, &bytes, &opts()).unwrap();
        assert_eq!(from_file, from_bytes, "{name}");
        assert!(!from_bytes.imu.is_empty() && !from_bytes.gps.is_empty());
        let cut = bytes.len() / 2;
        let half =
            rcv_est::io::mcap::read_log_from_bytes(Path::new("half.mcap"), &bytes[..cut], &opts())
                .unwrap();
        assert!(
            half.warnings
                .iter()
                .any(|w| w.contains("half.mcap") && w.contains(&format!("byte offset {cut}"))),
            "{name}: {:?}",
            half.warnings
        );
    }
}
