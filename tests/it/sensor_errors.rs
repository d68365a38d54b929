//! The sensor errors over time: `sensor_errors.csv` beside `estimates.csv`
//! (both pipelines; the streamed one is compared byte for byte in
//! `stream.rs`), its last row as summary.json's `estimated` with the σ, the
//! `sensor_errors` figure of `plot` and `report`, and the report's "± σ",
//! on simulated logs whose wheel-radius error and gyro bias are known.
use std::path::{Path, PathBuf};

use crate::common::{rcv_est, read_numeric_csv};

/// The simulated errors: effective rolling radius 3 % over the tyre
/// radius (wheel scale 1.03) and a gyro bias of 0.004 rad/s (gz = r + b).
const WHEEL_SCALE: f64 = 1.03;
const GYRO_BIAS: f64 = 0.004;

/// Simulates `scenario` with `seed` and the errors above into `d/log`.
fn simulated(d: &Path, scenario: &str, seed: &str) -> PathBuf {
    let log = d.join("log");
    rcv_est()
        .args(["-q", "simulate", "--scenario", scenario, "--seed", seed])
        .args(["--wheel-radius-error", "0.03", "--gyro-bias", "0.004"])
        .arg("-o")
        .arg(&log)
        .assert()
        .success();
    log
}

/// Fuses `log` into `d/name` with `args`; returns the run directory.
fn fused(log: &Path, d: &Path, name: &str, args: &[&str]) -> PathBuf {
    let out = d.join(name);
    rcv_est()
        .arg("-q")
        .arg("fuse")
        .arg(log)
        .arg("-o")
        .arg(&out)
        .args(args)
        .assert()
        .success();
    out
}

/// The columns of `sensor_errors.csv` by name.
fn column(h: &[String], rows: &[Vec<f64>], name: &str) -> Vec<f64> {
    let k = h.iter().position(|c| c == name).expect(name);
    rows.iter().map(|r| r[k]).collect()
}

fn summary(run: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn the_wheel_scale_and_gyro_bias_converge_to_the_simulated_ones() {
    for (scenario, seed) in [("slalom", "11"), ("circle", "12"), ("straight-uturn", "13")] {
        let d = tempfile::tempdir().unwrap();
        let log = simulated(d.path(), scenario, seed);
        for (name, args) in [("forward", &["--no-smooth"][..]), ("smoothed", &[][..])] {
            let run = fused(&log, d.path(), name, args);
            let what = format!("{scenario} seed {seed} {name}");
            let (h, rows) = read_numeric_csv(&run.join("sensor_errors.csv"));
            assert_eq!(
                h.join(","),
                "t,wheel_scale,sd_wheel_scale,gyro_bias_rad_s,sd_gyro_bias_rad_s,\
                 ay_bias_m_s2,sd_ay_bias_m_s2,gps_bias_e_m,gps_bias_n_m,\
                 sd_gps_bias_e_m,sd_gps_bias_n_m"
            );
            // One row a second from the first estimator step, and the last
            // step: the first and last stamps are estimates.csv's.
            let t = column(&h, &rows, "t");
            let (_, est) = read_numeric_csv(&run.join("estimates.csv"));
            assert_eq!(t[0], est[0][0], "{what}");
            assert!(
                (t[t.len() - 1] - est[est.len() - 1][0]).abs() < 1e-6,
                "{what}"
            );
            let span = t[t.len() - 1] - t[0];
            assert!(
                (rows.len() as f64 - span).abs() <= 2.0,
                "{what}: {} rows",
                rows.len()
            );
            for w in t[..t.len() - 1].windows(2) {
                assert!((w[1] - w[0] - 1.0).abs() < 0.02, "{what}: {w:?}");
            }
            let (ws, sd_ws) = (
                column(&h, &rows, "wheel_scale"),
                column(&h, &rows, "sd_wheel_scale"),
            );
            let (gb, sd_gb) = (
                column(&h, &rows, "gyro_bias_rad_s"),
                column(&h, &rows, "sd_gyro_bias_rad_s"),
            );
            let n = rows.len() - 1;
            // Within 3σ of the simulated values at the end.
            assert!(
                (ws[n] - WHEEL_SCALE).abs() <= 3.0 * sd_ws[n],
                "{what}: wheel scale {} ± {}",
                ws[n],
                sd_ws[n]
            );
            assert!(
                (gb[n] - GYRO_BIAS).abs() <= 3.0 * sd_gb[n],
                "{what}: gyro bias {} ± {}",
                gb[n],
                sd_gb[n]
            );
            if name == "forward" {
                // Converging: the filter's σ shrinks from its prior.
                assert!(
                    sd_ws[n] < 0.5 * sd_ws[0],
                    "{what}: {} → {}",
                    sd_ws[0],
                    sd_ws[n]
                );
                assert!(
                    sd_gb[n] < 0.5 * sd_gb[0],
                    "{what}: {} → {}",
                    sd_gb[0],
                    sd_gb[n]
                );
            }
            // The last row is summary.json's `estimated`, σ included.
            let e = &summary(&run)["estimated"];
            for (key, v) in [
                ("wheel_scale", ws[n]),
                ("wheel_scale_sd", sd_ws[n]),
                ("gyro_bias_rad_s", gb[n]),
                ("gyro_bias_sd_rad_s", sd_gb[n]),
                ("ay_bias_m_s2", column(&h, &rows, "ay_bias_m_s2")[n]),
                ("ay_bias_sd_m_s2", column(&h, &rows, "sd_ay_bias_m_s2")[n]),
            ] {
                let s = e[key].as_f64().unwrap_or(f64::NAN);
                assert!(
                    (s - v).abs() <= 1e-12 * v.abs(),
                    "{what}: {key} {s} against {v}"
                );
            }
            // The GPS bias (nav.gps_bias, on by default) in every row, its σ
            // under its stationary 1 m (the default `nav.gps_bias_sd_m`).
            for c in ["gps_bias_e_m", "gps_bias_n_m"] {
                assert!(
                    column(&h, &rows, c).iter().all(|v| v.is_finite()),
                    "{what}: {c}"
                );
            }
            let sd_e = column(&h, &rows, "sd_gps_bias_e_m");
            assert!(
                sd_e.iter().all(|s| *s > 0.0 && *s <= 1.0 + 1e-9),
                "{what}: {sd_e:?}"
            );
        }
    }
}

#[test]
fn plot_and_report_draw_the_sensor_errors_and_the_table_gives_their_sigma() {
    let d = tempfile::tempdir().unwrap();
    let log = simulated(d.path(), "slalom", "21");
    let run = fused(&log, d.path(), "run", &[]);
    rcv_est()
        .arg("plot")
        .arg(&run)
        .arg("-o")
        .arg(d.path().join("fig"))
        .assert()
        .success();
    assert!(
        std::fs::metadata(d.path().join("fig/sensor_errors.png"))
            .unwrap()
            .len()
            > 1000
    );
    rcv_est().arg("report").arg(&run).assert().success();
    let md = std::fs::read_to_string(run.join("report.md")).unwrap();
    assert!(md.contains("(figures/sensor_errors.png)"), "{md}");
    let line = |name: &str| {
        md.lines()
            .find(|l| l.starts_with(&format!("| {name}")))
            .unwrap_or_else(|| panic!("no {name} row: {md}"))
            .to_string()
    };
    assert!(
        line("wheel scale").contains(" ± "),
        "{}",
        line("wheel scale")
    );
    assert!(line("gyro bias").contains(" ± ") && line("gyro bias").ends_with(" rad/s |"));
    // The thesis method estimates no sensor error of its own: only the
    // navigation KF's GPS bias fills its columns.
    let thesis = fused(&log, d.path(), "thesis", &["--method", "thesis"]);
    let (_, rows) = read_numeric_csv(&thesis.join("sensor_errors.csv"));
    assert!(rows.len() > 10);
    assert!(rows.iter().all(|r| r[1..7].iter().all(|v| v.is_nan())));
    assert!(rows.iter().all(|r| r[7..].iter().all(|v| v.is_finite())));
    // Without the file (a run of an older rcv-est) the figure is left out.
    std::fs::remove_file(thesis.join("sensor_errors.csv")).unwrap();
    rcv_est()
        .arg("plot")
        .arg(&thesis)
        .arg("-o")
        .arg(d.path().join("fig2"))
        .assert()
        .success();
    assert!(d.path().join("fig2/states.png").exists());
    assert!(!d.path().join("fig2/sensor_errors.png").exists());
}
