//! The self-checks (`rcv_est::sanity`): inputs a user gets wrong (gyro in
//! deg/s or with its sign flipped, lat/lon in radians or swapped, times in
//! ms, the wrong vehicle) are refused or warned about, never a silent exit
//! 0; the clean sample logs raise none of the input checks.
//!
//! The bad logs are the sample logs with one column transformed, as a user
//! would get it wrong.
use std::path::Path;

use rcv_est::config::Config;
use rcv_est::sanity::{check_inputs, INPUT_PREFIX};
use rcv_est::vehicle::Vehicle;

use crate::common::{rcv_est, sample};

/// A copy of sample log `name` in a temp dir, every CSV file's columns
/// passed through `edit(file, header, rows)`.
fn edited(name: &str, edit: impl Fn(&str, &[String], &mut Vec<Vec<String>>)) -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    for e in std::fs::read_dir(sample(name)).unwrap() {
        let p = e.unwrap().path();
        let file = p.file_name().unwrap().to_string_lossy().into_owned();
        if !file.ends_with(".csv") {
            continue;
        }
        let text = std::fs::read_to_string(&p).unwrap();
        let mut lines = text.lines();
        let header: Vec<String> = lines
            .next()
            .unwrap()
            .split(',')
            .map(str::to_string)
            .collect();
        let mut rows: Vec<Vec<String>> = lines
            .filter(|l| !l.is_empty())
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect();
        edit(&file, &header, &mut rows);
        let mut out = header.join(",") + "\n";
        for r in rows {
            out += &(r.join(",") + "\n");
        }
        std::fs::write(d.path().join(&file), out).unwrap();
    }
    d
}

/// Multiplies column `col` of file `file` by `k`.
fn scale(name: &str, file: &'static str, col: &'static str, k: f64) -> tempfile::TempDir {
    edited(name, move |f, h, rows| {
        if f != file {
            return;
        }
        let c = h.iter().position(|x| x == col).unwrap();
        for r in rows.iter_mut() {
            let v: f64 = r[c].parse().unwrap();
            r[c] = format!("{}", v * k);
        }
    })
}

/// Runs `fuse` on `log` into a temp dir; (exit code, stderr).
fn fuse(log: &Path, extra: &[&str]) -> (Option<i32>, String) {
    let out = tempfile::tempdir().unwrap();
    let o = rcv_est()
        .arg("fuse")
        .arg(log)
        .arg("-o")
        .arg(out.path())
        .args(["--no-smooth"])
        .args(extra)
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn read(dir: &Path) -> rcv_est::Log {
    rcv_est::io::read_log(dir, &Default::default()).unwrap()
}

/// No input check fires on the clean sample logs; prints what they measured
/// (the ratios quoted in the module docs).
#[test]
fn clean_sample_logs_raise_no_input_check() {
    for (name, v) in [
        ("slalom", Vehicle::rcv()),
        ("circle", Vehicle::rcv()),
        ("straight-uturn", Vehicle::rcv()),
        ("comma2k19-rav4", Vehicle::rav4()),
    ] {
        let f = check_inputs(&read(&sample(name)), &v, &Config::default());
        println!("{name}: {:?}", f.measured);
        assert!(
            f.errors.is_empty() && f.warnings.is_empty(),
            "{name}: {f:?}"
        );
        // Every motion check had something to fit on the simulated logs;
        // the RAV4 drive is straight (|r| < 0.03 rad/s): the track only.
        assert!(f.measured.track_vs_wheels.is_some(), "{name}: {f:?}");
        if name != "comma2k19-rav4" {
            assert!(f.measured.gyro_vs_wheels.is_some(), "{name}: {f:?}");
            assert!(f.measured.steering_gain.is_some(), "{name}: {f:?}");
        }
    }
}

/// The CLI on the clean logs: exit 0 and no `input check` line on stderr.
#[test]
fn fuse_on_clean_logs_prints_no_input_check() {
    for (name, v) in [
        ("slalom", "rcv"),
        ("circle", "rcv"),
        ("straight-uturn", "rcv"),
        ("comma2k19-rav4", "rav4"),
    ] {
        let (code, err) = fuse(&sample(name), &["--vehicle", v]);
        assert_eq!(code, Some(0), "{name}: {err}");
        assert!(!err.contains(INPUT_PREFIX), "{name}: {err}");
    }
}

#[test]
fn gyro_in_deg_per_s_is_refused() {
    let log = scale("slalom", "imu.csv", "gz", 57.29578);
    let (code, err) = fuse(log.path(), &[]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("deg/s"), "{err}");
    // The library names it too, with the ratio near 57.3.
    let f = check_inputs(&read(log.path()), &Vehicle::rcv(), &Config::default());
    let k = f.measured.gyro_vs_wheels.unwrap();
    assert!((50.0..65.0).contains(&k), "{k}");
}

#[test]
fn a_flipped_gyro_sign_is_refused() {
    let log = scale("circle", "imu.csv", "gz", -1.0);
    let (code, err) = fuse(log.path(), &[]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("sign looks flipped"), "{err}");
}

#[test]
fn lat_lon_in_radians_are_refused() {
    let log = edited("slalom", |f, h, rows| {
        if f != "gps.csv" {
            return;
        }
        for col in ["lat", "lon"] {
            let c = h.iter().position(|x| x == col).unwrap();
            for r in rows.iter_mut() {
                let v: f64 = r[c].parse().unwrap();
                r[c] = format!("{}", v.to_radians());
            }
        }
    });
    let (code, err) = fuse(log.path(), &[]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("radians"), "{err}");
}

#[test]
fn swapped_lat_lon_are_refused() {
    for name in ["slalom", "circle"] {
        let log = edited(name, |f, h, rows| {
            if f != "gps.csv" {
                return;
            }
            let a = h.iter().position(|x| x == "lat").unwrap();
            let b = h.iter().position(|x| x == "lon").unwrap();
            for r in rows.iter_mut() {
                r.swap(a, b);
            }
        });
        let (code, err) = fuse(log.path(), &[]);
        assert_eq!(code, Some(1), "{name}: {err}");
        assert!(err.contains("swapped"), "{name}: {err}");
    }
}

#[test]
fn times_in_ms_are_refused() {
    let log = edited("comma2k19-rav4", |_, h, rows| {
        let c = h.iter().position(|x| x == "t").unwrap();
        for r in rows.iter_mut() {
            let v: f64 = r[c].parse().unwrap();
            r[c] = format!("{:.3}", v * 1000.0);
        }
    });
    let (code, err) = fuse(log.path(), &["--vehicle", "rav4"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("milliseconds"), "{err}");
}

/// The RAV4 log with the RCV's vehicle file (steering ratio 1 instead of
/// 16.88): a warning on stderr without `-v`; `-q` hides it; `--strict`
/// makes it exit 3; a batch with `--jobs` fuses every log and exits 3.
/// Stream rates (SPEC section 1): GPS at 0.5 Hz is a receiver that exists
/// and raises no rate warning; GPS at 0.2 Hz (a fix every 5 s) and wheels at
/// below 1 Hz (every 200th row) are warned about, on every
/// scenario and seed; the warning names the stream and its rate.
#[test]
fn slow_streams_warn() {
    let rate_warning = |f: &rcv_est::sanity::InputFindings, what: &str| {
        f.warnings
            .iter()
            .any(|w| w.contains(what) && w.contains(" Hz"))
    };
    for (scenario, seed) in [("slalom", "1"), ("circle", "2"), ("straight-uturn", "3")] {
        for (gps_hz, warns) in [("0.5", false), ("0.2", true)] {
            let d = tempfile::tempdir().unwrap();
            rcv_est()
                .args(["-q", "simulate", "--scenario", scenario, "--seed", seed])
                .args(["--duration", "120", "--gps-rate", gps_hz, "-o"])
                .arg(d.path())
                .assert()
                .success();
            let mut log = read(d.path());
            let f = check_inputs(&log, &Vehicle::rcv(), &Config::default());
            assert!(f.errors.is_empty(), "{scenario} {gps_hz} Hz: {f:?}");
            assert_eq!(
                rate_warning(&f, "GPS at"),
                warns,
                "{scenario} GPS {gps_hz} Hz: {:?}",
                f.warnings
            );
            if warns {
                continue;
            }
            log.wheels = log.wheels.into_iter().step_by(200).collect();
            let f = check_inputs(&log, &Vehicle::rcv(), &Config::default());
            assert!(
                rate_warning(&f, "wheels at"),
                "{scenario}: {:?}",
                f.warnings
            );
        }
    }
}

#[test]
fn the_wrong_vehicle_warns_and_strict_exits_3() {
    let rav4 = sample("comma2k19-rav4");
    let (code, err) = fuse(&rav4, &["--vehicle", "rcv"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.lines()
            .any(|l| l.starts_with("warning: ") && l.contains("steering ratio")),
        "{err}"
    );
    let (code, err) = fuse(&rav4, &["--vehicle", "rcv", "-q"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(!err.contains("warning"), "{err}");
    let (code, err) = fuse(&rav4, &["--vehicle", "rcv", "--strict"]);
    assert_eq!(code, Some(3), "{err}");
    // A batch: the clean slalom and the warning RAV4; both are written.
    let out = tempfile::tempdir().unwrap();
    let o = rcv_est()
        .arg("fuse")
        .arg(sample("slalom"))
        .arg(&rav4)
        .arg("-o")
        .arg(out.path())
        .args(["--no-smooth", "--strict", "--jobs", "2"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    for d in ["slalom", "comma2k19-rav4"] {
        assert!(out.path().join(d).join("summary.json").is_file(), "{d}");
    }
    assert!(
        err.contains("comma2k19-rav4") && err.contains("steering ratio"),
        "{err}"
    );
}

/// The warnings are in summary.json as well.
#[test]
fn input_check_warnings_go_into_the_summary() {
    let out = tempfile::tempdir().unwrap();
    rcv_est()
        .arg("fuse")
        .arg(sample("comma2k19-rav4"))
        .args(["--vehicle", "rcv", "--no-smooth", "-q", "-o"])
        .arg(out.path())
        .assert()
        .success();
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.path().join("summary.json")).unwrap()).unwrap();
    let w = s["warnings"].as_array().unwrap();
    assert!(
        w.iter()
            .any(|x| x.as_str().unwrap().contains("steering ratio")),
        "{w:?}"
    );
    assert!(s["input_checks"]["steering_gain"].as_f64().unwrap() < 0.7);
}

/// Simulated cars unlike the vehicle file warn on every seed and
/// manoeuvre; the same logs checked against the car they were simulated
/// with do not. The simulator writes road-wheel angles, so the steering
/// ratio does not enter: what differs is the wheelbase (RAV4 2.70 m, RCV
/// 2 m: the RAV4 turns 2/2.7 ≈ 0.74 × as fast as the RCV's file predicts at
/// low speed) and the understeer; the gain band is 0.85…1.18.
#[test]
fn a_simulated_car_unlike_its_vehicle_file_warns_on_every_seed() {
    use rcv_est::sim::{simulate, Scenario, SimConfig};
    for (car, file) in [
        (Vehicle::rav4(), Vehicle::rcv()),
        (Vehicle::rcv(), Vehicle::rav4()),
    ] {
        for scenario in [Scenario::Slalom, Scenario::Circle] {
            for seed in 1..=3 {
                let mut c = SimConfig::new(scenario);
                c.seed = seed;
                c.duration_s = Some(40.0);
                let log = simulate(&c, &car);
                let wrong = check_inputs(&log, &file, &Config::default());
                assert!(
                    wrong.warnings.iter().any(|w| w.contains("steering ratio")),
                    "{scenario:?} seed {seed}: {:?}",
                    wrong.warnings
                );
                let g = wrong.measured.steering_gain.expect("a fitted gain");
                assert!(
                    !(0.85..=1.18).contains(&g),
                    "{scenario:?} seed {seed}: gain {g}"
                );
                let right = check_inputs(&log, &car, &Config::default());
                assert!(
                    right.warnings.iter().all(|w| !w.starts_with(INPUT_PREFIX)),
                    "{scenario:?} seed {seed}: {:?}",
                    right.warnings
                );
            }
        }
    }
}

/// `rcv-est simulate --scenario slalom EXTRA... -o DIR`, then `fuse` it
/// twice, in memory (smoothed) and streamed (`--no-smooth`), with `--json`:
/// each run's exit code and warnings.
fn simulated_runs(extra: &[&str], fuse_extra: &[&str]) -> Vec<(Option<i32>, Vec<String>)> {
    let d = tempfile::tempdir().unwrap();
    let log = d.path().join("log");
    rcv_est()
        .args(["-q", "simulate", "--scenario", "slalom", "-o"])
        .arg(&log)
        .args(extra)
        .assert()
        .success();
    let mut runs = Vec::new();
    for (k, path) in [&[][..], &["--no-smooth"][..]].iter().enumerate() {
        let o = rcv_est()
            .arg("fuse")
            .arg(&log)
            .arg("-o")
            .arg(d.path().join(format!("out{k}")))
            .args(["--json", "-q"])
            .args(*path)
            .args(fuse_extra)
            .output()
            .unwrap();
        let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap_or_default();
        let w = s["warnings"]
            .as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|x| x.as_str().map(String::from))
                    .collect()
            })
            .unwrap_or_default();
        runs.push((o.status.code(), w));
    }
    runs
}

/// The estimate checks on simulated faults, in memory and streamed alike
/// (both paths run the same checks): wheels 15 % too large, a GPS latency
/// of 1 s (beyond the fit's 0.5 s bound), 40 % of the fixes jumping
/// 20–50 m with the self-repair off; `--strict` exits 3 on each; the clean
/// simulated log raises no estimate check.
#[test]
fn estimate_checks_fire_on_both_fuse_paths() {
    let dir = tempfile::tempdir().unwrap();
    let no_repair = dir.path().join("no-repair.toml");
    std::fs::write(&no_repair, "[gps]\nauto_repair = false\n").unwrap();
    let no_repair = no_repair.to_str().unwrap();
    let cases: [(&[&str], &[&str], &[&str]); 3] = [
        (
            &["--wheel-radius-error", "0.15"],
            &[],
            &["fitted wheel scale is 1.1"],
        ),
        (&["--gps-latency", "1.0"], &[], &["is on its bound"]),
        (
            &["--gps-outliers", "0.4"],
            &["--config", no_repair],
            &["GPS fixes (", "RMS from its fixes"],
        ),
    ];
    for (sim, fuse_extra, want) in cases {
        for (k, (code, w)) in simulated_runs(sim, fuse_extra).iter().enumerate() {
            assert_eq!(*code, Some(0), "{sim:?} path {k}: {w:?}");
            for needle in want {
                assert!(
                    w.iter()
                        .any(|x| x.starts_with(rcv_est::sanity::ESTIMATE_PREFIX)
                            && x.contains(needle)),
                    "{sim:?} path {k}: no `{needle}` in {w:?}"
                );
            }
        }
        let strict: Vec<&str> = fuse_extra.iter().copied().chain(["--strict"]).collect();
        for (k, (code, w)) in simulated_runs(sim, &strict).iter().enumerate() {
            assert_eq!(*code, Some(3), "{sim:?} --strict path {k}: {w:?}");
        }
    }
    for (k, (code, w)) in simulated_runs(&[], &[]).iter().enumerate() {
        assert_eq!(*code, Some(0), "clean path {k}: {w:?}");
        assert!(
            w.iter()
                .all(|x| !x.starts_with(rcv_est::sanity::ESTIMATE_PREFIX)),
            "clean path {k}: {w:?}"
        );
    }
}
