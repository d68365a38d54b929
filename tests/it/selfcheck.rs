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
