//! Integration tests: CSV logs, reference CSVs, mapping files, and how bad
//! input is reported (library errors and `rcv-est inspect` exit codes).
use std::path::Path;

use rcv_est::io::csv::{read_log_dir, read_truth_csv};
use rcv_est::io::mapping::Mapping;
use rcv_est::io::ReadOptions;
use rcv_est::log::{SteerAngle, WheelUnit};

use crate::common::{close, dir_with, fuse_refusal, rcv_est, sample};

const IMU: &str = "t,ax,ay,az,gx,gy,gz\n0.00,0,0.1,9.8,0,0,0.01\n0.01,0,0.1,9.8,0,0,0.01\n0.02,0,0.1,9.8,0,0,0.01\n";
const WHEELS: &str = "t,w_fl,w_fr,w_rl,w_rr\n0.00,10,10,10,10\n0.02,10,10,10,10\n";
const STEER: &str = "t,sw\n0.00,0.1\n0.02,0.1\n";
const GPS: &str = "t,lat,lon\n0.0,59.0,18.0\n0.02,59.0,18.0\n";

fn opts() -> ReadOptions {
    ReadOptions::default()
}

/// A log dir of the four good files with one replaced or removed.
fn log_with(replace: &str, text: Option<&str>) -> tempfile::TempDir {
    let mut files: Vec<(&str, &str)> = vec![
        ("imu.csv", IMU),
        ("wheels.csv", WHEELS),
        ("steering.csv", STEER),
        ("gps.csv", GPS),
    ];
    files.retain(|(n, _)| *n != replace);
    if let Some(t) = text {
        files.push((replace, t));
    }
    dir_with(&files)
}

fn mapping(text: &str) -> Mapping {
    Mapping::from_toml(text, Path::new("map.toml")).expect("mapping parses")
}

#[test]
fn truth_csv_reads_spec_columns() {
    let d = dir_with(&[(
        "ref.csv",
        "yaw, t ,lat,lon,vx,extra\n90.0,1.0,59.5,17.9,3.5,x\n91.0,1.1,59.50001,17.9,3.6,y\n",
    )]);
    let r = read_truth_csv(&d.path().join("ref.csv"), &Mapping::default()).unwrap();
    assert_eq!(r.len(), 2);
    assert_eq!(r[0].t, 1.0);
    assert_eq!(r[1].lat, 59.50001);
    assert_eq!(r[0].yaw, Some(90.0));
    assert_eq!(r[1].vx, Some(3.6));
    assert_eq!(r[0].vy, None);
    assert_eq!(r[0].alt, None);
}

#[test]
fn truth_csv_with_mapping_units() {
    let d = dir_with(&[(
        "vbox.csv",
        "time_ms,Lat,Long,heading_rad,speed_kmh,yr\n1000,59.5,17.9,1.5707963267948966,36,5.0\n1100,59.5,17.9,0,72,-5\n1100,59.5,17.9,0,72,-5\n",
    )]);
    let m = mapping(
        r#"
[truth.columns]
t = { name = "time_ms", unit = "ms" }
lon = "Long"
yaw = { name = "heading_rad", unit = "rad" }
vx = { name = "speed_kmh", unit = "km/h" }
yaw_rate = { name = "yr", unit = "deg/s" }
"#,
    );
    let r = read_truth_csv(&d.path().join("vbox.csv"), &m).unwrap();
    // The exact repeat at 1100 ms is dropped.
    assert_eq!(r.len(), 2);
    assert!(close(r[0].t, 1.0, 1e-12, 0.0) && close(r[1].t, 1.1, 1e-12, 0.0));
    assert!(close(r[0].yaw.unwrap(), 90.0, 1e-12, 0.0));
    assert!(close(r[0].vx.unwrap(), 10.0, 1e-12, 0.0)); // 36 km/h = 10 m/s
    assert!(close(r[1].vx.unwrap(), 20.0, 1e-12, 0.0));
    assert!(close(
        r[0].yaw_rate.unwrap(),
        5.0_f64.to_radians(),
        1e-12,
        0.0
    ));
}

#[test]
fn truth_csv_errors_name_line_and_column() {
    let d = dir_with(&[("ref.csv", "t,lat,lon\n0,59,18\n1,abc,18\n")]);
    let e = read_truth_csv(&d.path().join("ref.csv"), &Mapping::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("ref.csv:3: column `lat`"), "{e}");
    let d = dir_with(&[("ref.csv", "t,lat\n0,59\n")]);
    let e = read_truth_csv(&d.path().join("ref.csv"), &Mapping::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing column `lon`"), "{e}");
}

#[test]
fn crlf_errors_name_the_line_as_an_editor_shows_it() {
    // Lines counted by hand: 1 header, 2–3 good rows, 4 the bad cell.
    let d = dir_with(&[("ref.csv", "t,lat,lon\r\n0,59,18\r\n1,59,18\r\n2,abc,18\r\n")]);
    let e = read_truth_csv(&d.path().join("ref.csv"), &Mapping::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("ref.csv:4: column `lat`"), "{e}");
    // 1 header, 2 a comment, 3 empty, 4 a good row, 5 the bad cell (the
    // comment and the empty line count too, as in an editor).
    let text = "t,lat,lon\r\n# from the logger\r\n\r\n0,59,18\r\n1,59,x\r\n2,59,18\r\n";
    let d = dir_with(&[("ref.csv", text)]);
    let e = read_truth_csv(&d.path().join("ref.csv"), &Mapping::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("ref.csv:5: column `lon`"), "{e}");
    // The same with LF line ends.
    let d = dir_with(&[("ref.csv", &text.replace("\r\n", "\n"))]);
    let e = read_truth_csv(&d.path().join("ref.csv"), &Mapping::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("ref.csv:5: column `lon`"), "{e}");
}

#[test]
fn sample_log_reads() {
    // Row counts from `wc -l` on the files minus the header; values copied by
    // hand from the first and last lines.
    let log = read_log_dir(&sample("comma2k19-rav4"), &opts()).unwrap();
    assert_eq!(log.imu.len(), 6256);
    assert_eq!(log.wheels.len(), 4974);
    assert_eq!(log.steering.len(), 4974);
    assert_eq!(log.gps.len(), 579);
    assert_eq!(log.truth.len(), 1200);
    assert!(log.road.is_empty());
    assert_eq!(log.wheel_unit, WheelUnit::LinearMPerS);
    let i = log.imu[0];
    assert_eq!(
        (i.t, i.ax, i.ay, i.gz),
        (46408.580034, Some(1.074371), 0.129211, -0.003723)
    );
    assert_eq!(log.wheels[0].speed, [8.01667, 8.01667, 7.90556, 7.95833]);
    assert_eq!(
        log.steering.last().unwrap().angle,
        SteerAngle::SteeringWheel(-0.019199)
    );
    let g = log.gps[0];
    assert_eq!(
        (g.lat, g.lon, g.alt, g.speed, g.course),
        (
            37.7209977,
            -122.4723053,
            Some(33.37),
            Some(7.823),
            Some(2.136)
        )
    );
    assert_eq!(g.hacc, None);
    assert_eq!(log.truth.last().unwrap().yaw, Some(88.1529));
    assert!(log.bad_rows.is_empty() && log.duplicates.is_empty());
    assert!(log.warnings.is_empty(), "{:?}", log.warnings);
}

/// The error message of reading a log dir.
fn err(d: &tempfile::TempDir, o: &ReadOptions) -> String {
    read_log_dir(d.path(), o).unwrap_err().to_string()
}

#[test]
fn good_minimal_log_and_optional_gps() {
    let log = read_log_dir(log_with("gps.csv", Some(GPS)).path(), &opts()).unwrap();
    assert_eq!((log.imu.len(), log.wheels.len(), log.gps.len()), (3, 2, 2));
    assert_eq!(log.wheel_unit, WheelUnit::AngularRadPerS);
    let log = read_log_dir(log_with("gps.csv", None).path(), &opts()).unwrap();
    assert!(log.gps.is_empty());
    assert!(log.warnings.iter().any(|w| w.contains("dead reckoning")));
}

#[test]
fn missing_required_file() {
    for f in ["imu.csv", "wheels.csv"] {
        let e = err(&log_with(f, None), &opts());
        assert!(e.contains(&format!("no {f}: it is required")), "{e}");
    }
    // steering.csv is optional: the estimator runs without the tyre model.
    let log = read_log_dir(log_with("steering.csv", None).path(), &opts()).unwrap();
    assert!(log.steering.is_empty());
}

#[test]
fn missing_column() {
    let e = err(&log_with("imu.csv", Some("t,ax,ay\n0,0,0\n")), &opts());
    assert!(e.contains("imu.csv: missing column `gz`"), "{e}");
    let e = err(
        &log_with("wheels.csv", Some("t,w_fl,w_fr,w_rl\n0,1,1,1\n")),
        &opts(),
    );
    assert!(e.contains("wheels.csv: missing column `w_rr`"), "{e}");
    let e = err(&log_with("steering.csv", Some("t,angle\n0,1\n")), &opts());
    assert!(
        e.contains("steering.csv: missing column") && e.contains("sw"),
        "{e}"
    );
}

#[test]
fn non_numeric_cell() {
    let e = err(
        &log_with(
            "wheels.csv",
            Some("t,w_fl,w_fr,w_rl,w_rr\n0,1,1,1,1\n0.1,1,x1,1,1\n"),
        ),
        &opts(),
    );
    assert!(
        e.contains("wheels.csv:3: column `w_fr`: `x1` is not a number"),
        "{e}"
    );
}

#[test]
fn nan_and_inf_cells() {
    for bad in ["NaN", "inf", "-Infinity"] {
        let text = format!("t,lat,lon\n0,59,18\n0.01,59,{bad}\n");
        let e = err(&log_with("gps.csv", Some(&text)), &opts());
        assert!(
            e.contains("gps.csv:3: column `lon`") && e.contains("not a finite number"),
            "{e}"
        );
    }
}

#[test]
fn out_of_range_latitude() {
    let e = err(&log_with("gps.csv", Some("t,lat,lon\n0,91,18\n")), &opts());
    assert!(e.contains("gps.csv:2: column `lat`: latitude 91"), "{e}");
}

#[test]
fn truncated_row() {
    let e = err(
        &log_with("imu.csv", Some("t,ay,gz\n0,0,0\n0.01,0\n")),
        &opts(),
    );
    assert!(
        e.contains("imu.csv:3: 2 fields, but the header has 3"),
        "{e}"
    );
}

#[test]
fn empty_files() {
    for text in ["", "t,ay,gz\n", "t,ay,gz\n\n"] {
        let e = err(&log_with("imu.csv", Some(text)), &opts());
        assert!(e.contains("imu.csv: no data rows"), "{text:?}: {e}");
    }
}

#[test]
fn time_backwards() {
    let e = err(
        &log_with("imu.csv", Some("t,ay,gz\n0,0,0\n0.02,0,0\n0.01,0,0\n")),
        &opts(),
    );
    assert!(
        e.contains("imu.csv:4: column `t`: time goes backwards (0.01 s after 0.02 s)"),
        "{e}"
    );
}

#[test]
fn repeated_timestamps_are_dropped_and_counted() {
    let d = log_with(
        "imu.csv",
        Some("t,ay,gz\n0,1,0\n0.01,2,0\n0.01,3,0\n0.02,4,0\n"),
    );
    let log = read_log_dir(d.path(), &opts()).unwrap();
    let ay: Vec<f64> = log.imu.iter().map(|s| s.ay).collect();
    assert_eq!(ay, vec![1.0, 2.0, 4.0]); // first kept
    assert_eq!(log.duplicates.get("imu"), Some(&1));
    assert!(log
        .warnings
        .iter()
        .any(|w| w.contains("imu") && w.contains("repeating")));
}

#[test]
fn streams_that_do_not_overlap() {
    let e = err(
        &log_with("gps.csv", Some("t,lat,lon\n10,59,18\n11,59,18\n")),
        &opts(),
    );
    assert!(
        e.contains("do not overlap in time") && e.contains("`gps` starts at 10.000"),
        "{e}"
    );
}

#[test]
fn skip_bad_rows_counts_them() {
    let text = "t,ay,gz\n0,0,0\n0.005,x,0\n0.01,0\n0.02,0,0\n0.015,0,0\n0.03,0,0\n";
    let d = log_with("imu.csv", Some(text));
    let e = err(&d, &opts());
    assert!(e.contains("imu.csv:3: column `ay`"), "{e}");
    let o = ReadOptions {
        skip_bad_rows: true,
        ..opts()
    };
    let log = read_log_dir(d.path(), &o).unwrap();
    let t: Vec<f64> = log.imu.iter().map(|s| s.t).collect();
    assert_eq!(t, vec![0.0, 0.02, 0.03]);
    assert_eq!(log.bad_rows.get("imu"), Some(&3));
    assert!(
        log.warnings.iter().any(|w| w.contains("skipped 3 bad row")),
        "{:?}",
        log.warnings
    );
}

#[test]
fn header_driven_order_whitespace_deg_columns() {
    let d = log_with(
        "steering.csv",
        Some(" d_fr_deg , note, t ,d_fl_deg\n 1.0 , a, 0.0, 2.0\n 1.0 , b, 0.02, 2.0\n"),
    );
    let log = read_log_dir(d.path(), &opts()).unwrap();
    match log.steering[0].angle {
        SteerAngle::RoadWheels([fl, fr, rl, rr]) => {
            assert!(close(fl, 2.0_f64.to_radians(), 1e-12, 0.0));
            assert!(close(fr, 1.0_f64.to_radians(), 1e-12, 0.0));
            assert_eq!((rl, rr), (0.0, 0.0)); // front steering only
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn mapping_renames_files_columns_and_units() {
    let d = dir_with(&[
        (
            "inertial.csv",
            "time,acc_y,yaw_rate_dps\n0,0.5,90\n0.02,0.5,90\n",
        ),
        ("wheels.csv", WHEELS),
        ("steering.csv", STEER),
        ("gps.csv", "t,lat,lon,spd\n0,59,18,36\n"),
    ]);
    let o = ReadOptions {
        mapping: mapping(
            r#"
[imu]
file = "inertial.csv"
[imu.columns]
t = "time"
ay = { name = "acc_y", unit = "g" }
gz = { name = "yaw_rate_dps", unit = "deg/s" }
[gps.columns]
speed = { name = "spd", unit = "km/h" }
"#,
        ),
        ..opts()
    };
    let log = read_log_dir(d.path(), &o).unwrap();
    assert!(close(log.imu[0].ay, 0.5 * 9.80665, 1e-12, 0.0));
    assert!(close(
        log.imu[0].gz,
        std::f64::consts::FRAC_PI_2,
        1e-12,
        0.0
    ));
    assert!(close(log.gps[0].speed.unwrap(), 10.0, 1e-12, 0.0));
    // A mapped column that is not in the file is an error naming it.
    let o2 = ReadOptions {
        mapping: mapping("[imu]\nfile = \"inertial.csv\"\n[imu.columns]\nt = \"stamp\"\n"),
        ..opts()
    };
    let e = read_log_dir(d.path(), &o2).unwrap_err().to_string();
    assert!(e.contains("inertial.csv: missing column `stamp`"), "{e}");
}

#[test]
fn test_mapping_file_parses() {
    let m =
        Mapping::from_file(&crate::common::root().join("tests/data/mapping-example.toml")).unwrap();
    assert_eq!(m.file("imu"), "inertial.csv");
    assert_eq!(m.topic("gps"), "/sensors/fix");
}

// ---- The same bad inputs through `rcv-est inspect`: exit 1, and stderr
// names the file, the line and the column.

/// Runs `rcv-est inspect DIR ARGS...`, expects exit 1; returns stderr.
fn inspect_fails(d: &tempfile::TempDir, args: &[&str]) -> String {
    let out = rcv_est()
        .arg("inspect")
        .arg(d.path())
        .args(args)
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!err.contains("panicked"), "{err}");
    err
}

#[test]
fn cli_missing_file() {
    // inspect describes the log (tests/it/hints.rs); fuse refuses it.
    let d = log_with("wheels.csv", None);
    let e = fuse_refusal(d.path());
    assert!(e.contains("no wheels.csv: it is required"), "{e}");
}

#[test]
fn cli_missing_column() {
    let e = inspect_fails(&log_with("gps.csv", Some("t,lat\n0,59\n")), &[]);
    assert!(e.contains("gps.csv: missing column `lon`"), "{e}");
}

#[test]
fn cli_non_numeric_cell() {
    let e = inspect_fails(
        &log_with("imu.csv", Some("t,ay,gz\n0,0,0\n0.01,0,fast\n")),
        &[],
    );
    assert!(
        e.contains("imu.csv:3: column `gz`: `fast` is not a number"),
        "{e}"
    );
}

#[test]
fn cli_nan_cell() {
    let e = inspect_fails(
        &log_with("imu.csv", Some("t,ay,gz\n0,0,0\n0.01,nan,0\n")),
        &[],
    );
    assert!(
        e.contains("imu.csv:3: column `ay`: `nan` is not a finite number"),
        "{e}"
    );
    let e = inspect_fails(
        &log_with("imu.csv", Some("t,ay,gz\n0,0,0\n0.01,0,inf\n")),
        &[],
    );
    assert!(
        e.contains("imu.csv:3: column `gz`: `inf` is not a finite number"),
        "{e}"
    );
}

#[test]
fn cli_truncated_row() {
    let e = inspect_fails(&log_with("steering.csv", Some("t,sw\n0,0\n0.02\n")), &[]);
    assert!(
        e.contains("steering.csv:3: 1 fields, but the header has 2"),
        "{e}"
    );
}

#[test]
fn cli_empty_files() {
    let e = inspect_fails(&log_with("gps.csv", Some("t,lat,lon\n")), &[]);
    assert!(e.contains("gps.csv: no data rows"), "{e}");
    let e = inspect_fails(&log_with("gps.csv", Some("")), &[]);
    assert!(e.contains("gps.csv: no data rows"), "{e}");
}

#[test]
fn cli_time_backwards() {
    let e = inspect_fails(
        &log_with(
            "wheels.csv",
            Some("t,v_fl,v_fr,v_rl,v_rr\n0.02,1,1,1,1\n0.0,1,1,1,1\n"),
        ),
        &[],
    );
    assert!(
        e.contains("wheels.csv:3: column `t`: time goes backwards"),
        "{e}"
    );
}

#[test]
fn cli_streams_do_not_overlap() {
    // fuse refuses the log; inspect describes it with the same words as a
    // warning (tests/it/hints.rs).
    let d = log_with("steering.csv", Some("t,sw\n5,0\n6,0\n"));
    let e = fuse_refusal(d.path());
    assert!(
        e.contains("do not overlap in time") && e.contains("`steering` starts at 5.000"),
        "{e}"
    );
}

#[test]
fn cli_bad_mapping_file() {
    let d = log_with("gps.csv", Some(GPS));
    std::fs::write(
        d.path().join("map.toml"),
        "[imu.columns]\ngz = { name = \"r\", unit = \"deg/s\"\n",
    )
    .unwrap();
    let m = d.path().join("map.toml");
    let e = inspect_fails(&d, &["--mapping", m.to_str().unwrap()]);
    assert!(e.contains("map.toml: not valid TOML at line 2"), "{e}");
    std::fs::write(&m, "[imu]\nfle = \"a.csv\"\n").unwrap();
    let e = inspect_fails(&d, &["--mapping", m.to_str().unwrap()]);
    assert!(
        e.contains("map.toml: `imu.fle`: unknown field `fle`") && e.contains("at line 2, column 1"),
        "{e}"
    );
}

#[test]
fn cli_skip_bad_rows() {
    let d = log_with("imu.csv", Some("t,ay,gz\n0,0,0\n0.01,x,0\n0.02,0,0\n"));
    inspect_fails(&d, &[]);
    let out = rcv_est()
        .args(["inspect", "--json", "--skip-bad-rows"])
        .arg(d.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let imu = &v["streams"][0];
    assert_eq!(imu["stream"], "imu");
    assert_eq!(imu["samples"], 2);
    assert_eq!(imu["bad_rows"], 1);
    assert!(v["warnings"][0]
        .as_str()
        .unwrap()
        .contains("imu.csv:3: column `ay`"));
}

#[test]
fn cli_inspect_sample_rates() {
    // Rates from the data's README (an independent source): IMU 104 Hz,
    // wheels 89 Hz, GPS 10 Hz, truth 20 Hz.
    let out = rcv_est()
        .args(["inspect", "--json"])
        .arg(sample("comma2k19-rav4"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rate = |name: &str| {
        v["streams"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["stream"] == name)
            .unwrap()["rate_hz"]
            .as_f64()
            .unwrap()
    };
    assert!(close(rate("imu"), 104.0, 0.01, 0.0), "{}", rate("imu"));
    assert!(close(rate("wheels"), 89.0, 0.01, 0.0), "{}", rate("wheels"));
    assert!(close(rate("gps"), 10.0, 0.01, 0.0), "{}", rate("gps"));
    assert!(close(rate("truth"), 20.0, 0.01, 0.0), "{}", rate("truth"));
    // About one minute (README: "one minute of highway").
    assert!(close(v["duration_s"].as_f64().unwrap(), 60.0, 0.02, 0.0));
    assert_eq!(v["wheel_unit"], "m/s");
    // The table names the streams with the same rates.
    let out = rcv_est()
        .arg("inspect")
        .arg(sample("comma2k19-rav4"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let imu_line = text.lines().find(|l| l.starts_with("imu ")).unwrap();
    assert!(imu_line.contains(" 104."), "{imu_line}");
}

#[test]
fn cli_inspect_lists_gaps() {
    // 100 Hz IMU with a 0.5 s hole: one gap, 0.10 → 0.60 s.
    let mut imu = String::from("t,ay,gz\n");
    for i in (0..=100).filter(|i| !(11..60).contains(i)) {
        imu.push_str(&format!("{:.2},0,0\n", i as f64 * 0.01));
    }
    let d = dir_with(&[
        ("imu.csv", &imu),
        ("wheels.csv", WHEELS),
        ("steering.csv", STEER),
        ("gps.csv", GPS),
    ]);
    let out = rcv_est()
        .args(["inspect", "--json"])
        .arg(d.path())
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let gaps = v["streams"][0]["gaps"].as_array().unwrap();
    assert_eq!(gaps.len(), 1);
    assert!(close(gaps[0]["start_s"].as_f64().unwrap(), 0.10, 0.0, 1e-9));
    assert!(close(gaps[0]["end_s"].as_f64().unwrap(), 0.60, 0.0, 1e-9));
    let out = rcv_est().arg("inspect").arg(d.path()).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("imu       0.100 .. 0.600 s (0.500 s)"),
        "{text}"
    );
}

#[test]
fn bom_comments_and_empty_cells() {
    // A UTF-8 byte-order mark before the header and `#` comment lines are fine.
    let d = log_with(
        "imu.csv",
        Some("\u{feff}t,ay,gz,ax\n# a comment\n0,1,2,\n0.01,1,2,3\n"),
    );
    let log = read_log_dir(d.path(), &opts()).unwrap();
    assert_eq!(log.imu.len(), 2);
    // An empty optional cell is "not measured"; an empty required cell is an error.
    assert_eq!((log.imu[0].ax, log.imu[1].ax), (None, Some(3.0)));
    let e = err(&log_with("imu.csv", Some("t,ay,gz\n0,,2\n")), &opts());
    assert!(e.contains("imu.csv:2: column `ay`: empty cell"), "{e}");
}

#[test]
fn duplicate_header_is_an_error() {
    let e = err(&log_with("imu.csv", Some("t,ay,gz,ay\n0,1,2,3\n")), &opts());
    assert!(e.contains("imu.csv:1: column `ay` appears twice"), "{e}");
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
    /// Whatever bytes the IMU file holds, reading returns (never panics).
    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(
        proptest::sample::select(b"t,ay,gz,ax\n\r 0123456789.-eE+naNif#\"\xff".to_vec()), 0..300)) {
        let d = log_with("imu.csv", None);
        std::fs::write(d.path().join("imu.csv"), &bytes).unwrap();
        for skip in [false, true] {
            let o = ReadOptions { skip_bad_rows: skip, ..opts() };
            let _ = read_log_dir(d.path(), &o);
        }
    }
}

#[test]
fn deg_and_rad_suffixes() {
    let d = dir_with(&[
        ("imu.csv", "t,ay,gz_deg\n0,0,180\n0.02,0,-90\n"),
        ("wheels.csv", WHEELS),
        ("steering.csv", "t,sw_deg\n0,45\n0.02,45\n"),
        (
            "gps.csv",
            "t,lat,lon,course_rad\n0,59,18,3.141592653589793\n",
        ),
    ]);
    let log = read_log_dir(d.path(), &opts()).unwrap();
    assert!(close(log.imu[0].gz, std::f64::consts::PI, 1e-12, 0.0)); // 180 deg/s
    assert!(close(
        log.imu[1].gz,
        -std::f64::consts::FRAC_PI_2,
        1e-12,
        0.0
    ));
    assert_eq!(
        log.steering[0].angle,
        SteerAngle::SteeringWheel(45f64.to_radians())
    );
    assert!(close(log.gps[0].course.unwrap(), 180.0, 1e-12, 0.0)); // course is kept in degrees
}
