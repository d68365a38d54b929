//! Fault injection, end to end (issue 8): simulated logs broken the way
//! logs from test vehicles break, run through the built `rcv-est` binary.
//!
//! Each test makes a log with `rcv-est simulate` (optionally with
//! `--gps-outage` / `--gps-outliers`), corrupts its CSV files where the
//! simulator has no option for the fault, runs `rcv-est fuse --json`, and
//! checks the exit code, what the summary says, that `estimates.csv` has no
//! NaN or infinite cell, and, where the estimate goes on, a bound on its
//! error against the simulator's reference (`truth.csv`), computed with the
//! library (`read_estimates_csv`, `read_truth_csv`, `metrics::cep::evaluate`).
//!
//! The bounds come from the sensor specifications of the simulator (SPEC
//! section 7: GPS 2.5 m CEP50, wheel speeds, a yaw-rate gyro) and from what
//! dead reckoning can do, never from the program's own output; each is
//! explained where it is used. The measured values are printed
//! (`cargo test faults -- --nocapture`) for docs/reliability.md.
//!
//! Also here: "nothing lost" — SIGINT/SIGTERM during a long fuse, no
//! overwrite without `--force`, inputs left untouched.
use std::path::{Path, PathBuf};
use std::process::Stdio;

use rcv_est::io::csv::read_truth_csv;
use rcv_est::io::estimates::read_estimates_csv;
use rcv_est::io::mapping::Mapping;
use rcv_est::metrics::cep::{evaluate, reference_frame, CepOptions, EpochError, TrackPoint};
use rcv_est::trajectory::StateRow;

use crate::common::{rcv_est, read_numeric_csv};

/// Raw GPS horizontal CEP50 of the simulator, m (SPEC section 7).
const GPS_CEP50_M: f64 = 2.5;

/// Where the estimate has GPS, its error should stay within the raw GPS
/// error's own spread: CEP50 2.5 m means a per-axis σ of 2.5/1.1774 =
/// 2.12 m; 4 × CEP50 = 10 m is beyond the 99.9 % point of the raw fixes
/// (Rayleigh: 3.72 σ = 7.9 m). A fused estimate worse than the raw fixes'
/// tail is a failure.
const WITH_GPS_MAX_M: f64 = 4.0 * GPS_CEP50_M;

/// `rcv-est simulate --scenario SCENARIO -o DIR EXTRA...` into `dir`.
fn simulate(dir: &Path, scenario: &str, extra: &[&str]) {
    rcv_est()
        .args(["-q", "simulate", "--scenario", scenario, "-o"])
        .arg(dir)
        .args(extra)
        .assert()
        .success();
}

/// What one `rcv-est fuse --json` run gave.
struct Run {
    code: i32,
    /// The summary (`--json` on stdout) when the run succeeded.
    summary: Option<serde_json::Value>,
    stderr: String,
    out: PathBuf,
}

impl Run {
    fn warnings(&self) -> Vec<String> {
        self.summary
            .as_ref()
            .and_then(|s| s["warnings"].as_array())
            .map(|a| {
                a.iter()
                    .filter_map(|w| w.as_str().map(str::to_string))
                    .collect()
            })
            .unwrap_or_default()
    }

    fn rows(&self) -> Vec<StateRow> {
        read_estimates_csv(&self.out.join("estimates.csv")).expect("estimates.csv reads back")
    }
}

/// `rcv-est fuse LOG -o OUT --json EXTRA...`.
fn fuse(log: &Path, out: &Path, extra: &[&str]) -> Run {
    let o = rcv_est()
        .args(["-q", "fuse"])
        .arg(log)
        .arg("-o")
        .arg(out)
        .arg("--json")
        .args(extra)
        .output()
        .expect("run rcv-est fuse");
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    let summary = serde_json::from_slice(&o.stdout).ok();
    Run {
        code: o.status.code().unwrap_or(-1),
        summary,
        stderr,
        out: out.to_path_buf(),
    }
}

/// Every cell of `estimates.csv` is a finite number, and it has rows.
fn assert_all_finite(out: &Path) {
    let (header, rows) = read_numeric_csv(&out.join("estimates.csv"));
    assert!(!rows.is_empty(), "estimates.csv has no rows");
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r.len(), header.len(), "row {} has {} cells", i + 2, r.len());
        for (c, v) in r.iter().enumerate() {
            assert!(
                v.is_finite(),
                "estimates.csv line {}: `{}` = {v}",
                i + 2,
                header[c]
            );
        }
    }
}

/// The horizontal error of the estimate at each reference epoch.
fn errors(rows: &[StateRow], truth: &Path) -> Vec<EpochError> {
    let reference = read_truth_csv(truth, &Mapping::default()).expect("truth.csv");
    evaluate(
        &TrackPoint::from_estimates(rows, None),
        &reference,
        &CepOptions::default(),
    )
    .expect("evaluate")
    .errors
}

/// Largest error over the epochs with `t` in `[from, to]`.
fn max_error(errs: &[EpochError], from: f64, to: f64) -> f64 {
    errs.iter()
        .filter(|e| (from..=to).contains(&e.t))
        .map(|e| e.h)
        .fold(0.0, f64::max)
}

/// Distance travelled by the reference between two times, m.
fn distance(truth: &Path, from: f64, to: f64) -> f64 {
    let r = read_truth_csv(truth, &Mapping::default()).expect("truth.csv");
    let f = reference_frame(&r).expect("frame");
    let pts: Vec<(f64, f64)> = r
        .iter()
        .filter(|s| (from..=to).contains(&s.t))
        .map(|s| f.to_local(s.lat, s.lon))
        .collect();
    pts.windows(2)
        .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
        .sum()
}

/// Rewrites a CSV file of a log: `edit(header, rows)` on its lines.
fn edit_csv(path: &Path, edit: impl FnOnce(&str, &mut Vec<String>)) {
    let text = std::fs::read_to_string(path).expect("read");
    let mut lines = text.lines();
    let header = lines.next().expect("header").to_string();
    let mut rows: Vec<String> = lines.map(str::to_string).collect();
    edit(&header, &mut rows);
    let mut out = header;
    out.push('\n');
    for r in rows {
        out.push_str(&r);
        out.push('\n');
    }
    std::fs::write(path, out).expect("write");
}

/// The time (first cell) of a CSV row.
fn t_of(row: &str) -> f64 {
    row.split(',')
        .next()
        .and_then(|c| c.parse().ok())
        .expect("t")
}

/// A fresh simulated log and an output folder beside it.
/// `fuse` of `log` (defaults), which must succeed with only finite cells;
/// returns the run and the largest horizontal error over the whole log
/// against `truth.csv`, m (printed with the warnings, labelled).
fn fuse_max_error(log: &Path, out: &Path, label: &str) -> (Run, f64) {
    let run = fuse(log, out, &[]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_all_finite(out);
    let errs = errors(&run.rows(), &log.join("truth.csv"));
    let max = max_error(&errs, f64::NEG_INFINITY, f64::INFINITY);
    println!(
        "{label}: max error {max:.2} m; warnings {:?}",
        run.warnings()
    );
    (run, max)
}

fn setup(scenario: &str, extra: &[&str]) -> (tempfile::TempDir, PathBuf, PathBuf) {
    let d = tempfile::tempdir().expect("tempdir");
    let log = d.path().join("log");
    simulate(&log, scenario, extra);
    let out = d.path().join("out");
    (d, log, out)
}

/// The GPS outage of the outage tests, s.
const OUTAGE: (f64, f64) = (40.0, 70.0);

/// A 120 s oval (straight legs and U-turns at ≤ 10 m/s) without fixes
/// during [`OUTAGE`], fused with the forward filter (`--no-smooth`, so that
/// the covariance is the filter's own); must succeed with finite cells.
/// Returns the temporary directory, the log and the estimate rows.
fn outage_run() -> (tempfile::TempDir, PathBuf, Vec<StateRow>) {
    let outage = format!("{}:{}", OUTAGE.0, OUTAGE.1);
    let (d, log, out) = setup(
        "straight-uturn",
        &["--duration", "120", "--gps-outage", &outage],
    );
    let run = fuse(&log, &out, &["--no-smooth"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_all_finite(&out);
    (d, log, run.rows())
}

#[test]
fn gps_outage_of_30_s_dead_reckons_and_recovers() {
    let (from, to) = OUTAGE;
    let (_d, log, rows) = outage_run();
    let truth = log.join("truth.csv");

    // 1. The estimate goes on through the outage at the IMU rate (100 Hz):
    //    no gap longer than two IMU periods.
    let inside: Vec<&StateRow> = rows.iter().filter(|r| r.t >= from && r.t <= to).collect();
    assert!(inside.len() as f64 >= 0.99 * 100.0 * (to - from));
    assert!(inside.windows(2).all(|w| w[1].t - w[0].t < 0.021));

    // 2. Its covariance grows: without fixes the navigation KF only
    //    predicts, so the position σ (hypot of sd_x, sd_y) ends above its
    //    value at the start of the outage. (It need not grow monotonically:
    //    the heading error is a state correlated over time, and driving
    //    back along the same road after the U-turn undoes part of the
    //    cross-track error a constant heading error made on the way out.)
    let sd = |r: &StateRow| r.sd_x.hypot(r.sd_y);
    let (sd0, sd1) = (sd(inside[0]), sd(inside[inside.len() - 1]));
    assert!(sd1 > sd0, "σ did not grow: {sd0} → {sd1}");
    let sd_after = rows
        .iter()
        .find(|r| r.t >= to + 5.0)
        .map(sd)
        .expect("row 5 s after");
    // 2b. ... and converges back once the fixes return: 5 s after the
    //     outage σ is no more than 10 % above its value before it.
    assert!(
        sd_after <= 1.1 * sd0,
        "σ 5 s after the outage {sd_after} m, before it {sd0} m"
    );

    // 3. Error during the outage: dead reckoning from wheel speeds and the
    //    yaw-rate gyro drifts by a fraction of the distance driven; 5 % of
    //    distance is the usual grade of odometry + gyro dead reckoning
    //    (a 1 % rolling-radius error and a 1° heading error alone give
    //    1 % + 1.7 %), on top of the position error when the fixes stop,
    //    itself within WITH_GPS_MAX_M.
    let errs = errors(&rows, &truth);
    let travelled = distance(&truth, from, to);
    let before = max_error(&errs, 10.0, from);
    let during = max_error(&errs, from, to);
    let bound = WITH_GPS_MAX_M + 0.05 * travelled;
    // 4. After the outage the fixes pull it back within 5 s: from TO + 5 s
    //    on, the bound with GPS holds again.
    let after = max_error(&errs, to + 5.0, 115.0);
    println!(
        "gps outage 30 s: {travelled:.0} m driven; σ {sd0:.3} → {sd1:.3} m (+5 s: {sd_after:.3} m); max error before {before:.2} m, during {during:.2} m (bound {bound:.1}), after +5 s {after:.2} m (bound {WITH_GPS_MAX_M})"
    );
    assert!(before <= WITH_GPS_MAX_M, "before the outage: {before} m");
    assert!(during <= bound, "during the outage: {during} m > {bound} m");
    assert!(after <= WITH_GPS_MAX_M, "5 s after the outage: {after} m");
}

#[test]
fn gps_outage_covariance_reflects_dead_reckoning_drift() {
    // Consistency of the covariance through a 30 s outage, forward filter.
    // (a) The true error stays inside the 3-σ circle of the reported
    //     position uncertainty (hypot of sd_x, sd_y) at every epoch of the
    //     outage and in the 5 s after it.
    // (b) The σ grows at least as much as the dynamics block's own heading
    //     uncertainty implies: a heading error δψ, constant over the first
    //     straight leg (≈ 46–57 s, out of the U-turn at 40 s), displaces
    //     the position across track by δψ · d, d the straight-line distance
    //     from the outage's start; with δψ of 1-σ sd_yaw (at the outage's
    //     start, the smallest it is through the outage) the 1-σ position
    //     variance must grow by at least (sd_yaw · d)² / 2 (a factor 2 for
    //     what the fixes before the outage may have told about δψ). A
    //     white heading error (Q ∝ dt² σ_ψ²) gives a growth of ~0.04 m here.
    // (c) After the outage it converges back within 5 s: σ at +5 s within
    //     10 % of σ before the outage, and the error within WITH_GPS_MAX_M.
    let (from, to) = OUTAGE;
    let (_d, log, rows) = outage_run();
    let truth = log.join("truth.csv");
    let errs = errors(&rows, &truth);
    let row_at = |t: f64| *rows.iter().find(|r| r.t >= t).expect("row");
    let sd = |r: &StateRow| r.sd_x.hypot(r.sd_y);
    // (a)
    let mut worst: f64 = 0.0;
    for e in errs.iter().filter(|e| e.t >= from && e.t <= to + 5.0) {
        let r = row_at(e.t);
        worst = worst.max(e.h / sd(&r));
        assert!(
            e.h <= 3.0 * sd(&r),
            "t = {} s: error {} m outside 3 σ = {} m",
            e.t,
            e.h,
            3.0 * sd(&r)
        );
    }
    // (b) on the first straight leg out of the outage.
    let start = row_at(from);
    let end_leg = row_at(56.0);
    let d = (end_leg.x - start.x).hypot(end_leg.y - start.y);
    let sd_psi = start.sd_yaw.to_radians();
    let need = (sd_psi * d).powi(2) / 2.0;
    let grown =
        end_leg.sd_x.powi(2) + end_leg.sd_y.powi(2) - start.sd_x.powi(2) - start.sd_y.powi(2);
    // (c)
    let after = row_at(to + 5.0);
    let late = max_error(&errs, to + 5.0, 115.0);
    let travelled = distance(&truth, from, to);
    println!(
        "outage covariance: {travelled:.0} m driven; σ {:.3} → {:.3} m at 56 s (d = {d:.0} m, sd_yaw {:.3}°: variance growth {grown:.3} m² ≥ {need:.3}), {:.3} m at 70 s, {:.3} m at 75 s; worst error / σ {worst:.2}; max error from 75 s {late:.2} m",
        sd(&start),
        sd(&end_leg),
        start.sd_yaw,
        sd(&row_at(to)),
        sd(&after)
    );
    assert!(grown >= need, "σ² grows by {grown} m² < {need} m²");
    assert!(sd(&after) <= 1.1 * sd(&start), "σ does not converge back");
    assert!(late <= WITH_GPS_MAX_M, "error {late} m after the outage");
}

#[test]
fn gps_jumps_are_rejected() {
    // 5 % of the fixes jump 20–50 m. A normal fix is off by more than
    // 15 m (7 σ of 2.12 m) with probability ~1e-11, so the fixes off by
    // more than 15 m from the reference are the jumps.
    let (_d, log, out) = setup("straight-uturn", &["--gps-outliers", "0.05"]);
    let truth = log.join("truth.csv");
    let reference = read_truth_csv(&truth, &Mapping::default()).expect("truth");
    let gps = rcv_est::io::track::read_gps_csv(&log.join("gps.csv"), &Mapping::default())
        .expect("gps.csv");
    let fix_errs = evaluate(
        &TrackPoint::from_gps(&gps),
        &reference,
        &CepOptions::default(),
    )
    .expect("evaluate gps")
    .errors;
    // Errors at the reference's epochs interpolate between fixes; count the
    // fixes instead: a fix is a jump if the interpolated error at its own
    // time is above 15 m.
    let jumps = gps
        .iter()
        .filter(|f| {
            fix_errs
                .iter()
                .min_by(|a, b| (a.t - f.t).abs().total_cmp(&(b.t - f.t).abs()))
                .is_some_and(|e| (e.t - f.t).abs() < 0.026 && e.h > 15.0)
        })
        .count();
    assert!(jumps > 0, "the simulated log has no jumps");

    let run = fuse(&log, &out, &["--truth", truth.to_str().expect("utf-8")]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_all_finite(&out);
    let s = run.summary.as_ref().expect("summary");
    let rejected = s["rejected_fixes"].as_u64().expect("rejected_fixes") as usize;
    // Error bound: a jump of ≥ 20 m let through fully would move the
    // estimate by more than WITH_GPS_MAX_M; rejected, the error stays in
    // the GPS-grade bound, and CEP50 no worse than the raw fixes' 2.5 m.
    let errs = errors(&run.rows(), &truth);
    let max = max_error(&errs, f64::NEG_INFINITY, f64::INFINITY);
    let cep50 = s["cep"]["cep50_m"].as_f64().expect("cep50");
    println!(
        "gps jumps: {jumps} jumps (of {} fixes), {rejected} fixes rejected, max error {max:.2} m, CEP50 {cep50:.2} m",
        gps.len()
    );
    // At least 80 % of the jumps caught (a jump just after a turn can fall
    // inside a wide gate).
    assert!(
        rejected as f64 >= 0.8 * jumps as f64,
        "{rejected} rejected of {jumps} jumps"
    );
    assert!(max <= WITH_GPS_MAX_M, "max error {max} m");
    assert!(cep50 <= GPS_CEP50_M, "CEP50 {cep50} m");
}

#[test]
fn frozen_wheel_speeds_for_10_s() {
    // wheels.csv repeats one value from 15 s to 25 s (the slalom at
    // 10 m/s): the wheel speeds say "constant" while the car weaves. GPS
    // is there throughout, so the position bound with GPS holds.
    let (_d, log, out) = setup("slalom", &[]);
    let mut frozen = 0;
    edit_csv(&log.join("wheels.csv"), |_, rows| {
        let start = rows.iter().position(|r| t_of(r) >= 15.0).expect("15 s");
        let cells: Vec<String> = rows[start].split(',').skip(1).map(str::to_string).collect();
        for r in rows.iter_mut().skip(start) {
            let t = t_of(r);
            if t > 25.0 {
                break;
            }
            *r = format!("{t:.6},{}", cells.join(","));
            frozen += 1;
        }
    });
    assert!(frozen > 300, "froze {frozen} rows"); // 33 Hz × 10 s
    let (_run, max) = fuse_max_error(&log, &out, "frozen wheels");
    assert!(max <= WITH_GPS_MAX_M, "max error {max} m");
}

#[test]
fn steering_drops_out_for_10_s() {
    // steering.csv loses every row from 15 s to 25 s.
    let (_d, log, out) = setup("slalom", &[]);
    edit_csv(&log.join("steering.csv"), |_, rows| {
        rows.retain(|r| !(15.0..=25.0).contains(&t_of(r)));
    });
    let (_run, max) = fuse_max_error(&log, &out, "steering dropout");
    // Steering only feeds the dynamics model; the position rests on wheel
    // speeds, gyro and GPS, which are all there: the GPS bound holds.
    assert!(max <= WITH_GPS_MAX_M, "max error {max} m");
}

#[test]
fn imu_clock_jump_of_2_s() {
    // Every imu.csv time from 20 s on is 2 s late: a 2 s hole in the IMU
    // stream and, after it, IMU samples stamped 2 s after the motion they
    // measured.
    let (_d, log, out) = setup("straight-uturn", &[]);
    edit_csv(&log.join("imu.csv"), |_, rows| {
        for r in rows.iter_mut() {
            let t = t_of(r);
            if t >= 20.0 {
                let rest = r
                    .split_once(',')
                    .map(|(_, b)| b.to_string())
                    .expect("cells");
                *r = format!("{:.6},{rest}", t + 2.0);
            }
        }
    });
    let run = fuse(&log, &out, &[]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_all_finite(&out);
    let errs = errors(&run.rows(), &log.join("truth.csv"));
    let max = max_error(&errs, f64::NEG_INFINITY, f64::INFINITY);
    let worst = errs
        .iter()
        .max_by(|a, b| a.h.total_cmp(&b.h))
        .map_or(0.0, |e| e.t);
    let late = max_error(&errs, 30.0, f64::INFINITY);
    println!(
        "imu clock jump: max error {max:.2} m at t = {worst:.2} s (after 30 s: {late:.2} m); warnings {:?}",
        run.warnings()
    );
    // The summary names the gap (time and length) and the jump undone:
    // the gyro's yaw rate lines up with the wheel speeds' 2 s earlier
    // (found on a 10 ms grid, so 1.99–2.00 s).
    let w = run.warnings();
    assert!(
        w.iter()
            .any(|w| w.starts_with("imu: 1 gap(s)") && w.contains("2.010 s from 19.99")),
        "{w:?}"
    );
    assert!(
        w.iter()
            .any(|w| w.contains("imu: clock jump of +1.99")
                || w.contains("imu: clock jump of +2.00")),
        "{w:?}"
    );
    // With the IMU times put back, the only loss is the 10 ms left of the
    // jump: the bound with GPS holds (without the correction, yaw rates
    // 2 s late through the U-turns gave 92 m).
    assert!(max <= WITH_GPS_MAX_M, "max error {max} m");
    // The forward filter alone would stream; the IMU gap sends it to the
    // in-memory path, which undoes the jump too.
    let run = fuse(&log, &out, &["--no-smooth", "--force"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(
        run.warnings()
            .iter()
            .any(|w| w.contains("imu: clock jump of +")),
        "{:?}",
        run.warnings()
    );
    let errs = errors(&run.rows(), &log.join("truth.csv"));
    let max = max_error(&errs, f64::NEG_INFINITY, f64::INFINITY);
    assert!(max <= WITH_GPS_MAX_M, "forward: max error {max} m");
}

#[test]
fn imu_drops_out_for_2_s() {
    // imu.csv loses every row from 20 s to 22 s (a real drop-out, stamps
    // right): the gap is named, no clock jump is "undone" (the gyro lines
    // up with the wheel speeds as stamped), and the estimate goes through
    // the 2 s on the wheel speeds and the fixes: the bound with GPS holds.
    let (_d, log, out) = setup("straight-uturn", &[]);
    edit_csv(&log.join("imu.csv"), |_, rows| {
        rows.retain(|r| !(20.0..22.0).contains(&t_of(r)));
    });
    let run = fuse(&log, &out, &[]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_all_finite(&out);
    let w = run.warnings();
    assert!(w.iter().any(|w| w.starts_with("imu: 1 gap(s)")), "{w:?}");
    assert!(!w.iter().any(|w| w.contains("clock jump")), "{w:?}");
    let errs = errors(&run.rows(), &log.join("truth.csv"));
    let max = max_error(&errs, f64::NEG_INFINITY, f64::INFINITY);
    println!("imu drop-out 2 s: max error {max:.2} m; warnings {w:?}");
    assert!(max <= WITH_GPS_MAX_M, "max error {max} m");
}

#[test]
fn duplicated_timestamps_are_dropped_with_a_warning() {
    let (_d, log, out) = setup("straight-uturn", &[]);
    // Repeat 7 IMU rows (same time, other values) at 10 s.
    edit_csv(&log.join("imu.csv"), |_, rows| {
        let i = rows.iter().position(|r| t_of(r) >= 10.0).expect("10 s");
        for k in 0..7 {
            let t = t_of(&rows[i + 2 * k]);
            rows.insert(i + 2 * k + 1, format!("{t:.6},0,0,9.8,0,0,{}", k));
        }
    });
    let run = fuse(&log, &out, &[]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_all_finite(&out);
    let w = run.warnings();
    println!("duplicates: warnings {w:?}");
    assert!(
        w.iter()
            .any(|w| w.contains("imu") && w.contains("dropped 7")),
        "{w:?}"
    );
    let errs = errors(&run.rows(), &log.join("truth.csv"));
    let max = max_error(&errs, f64::NEG_INFINITY, f64::INFINITY);
    assert!(max <= WITH_GPS_MAX_M, "max error {max} m");
}

#[test]
fn out_of_order_timestamps_fail_or_are_skipped() {
    let (_d, log, out) = setup("straight-uturn", &[]);
    // Swap two wheel rows at 10 s: the second of them goes back in time.
    let mut line = 0;
    edit_csv(&log.join("wheels.csv"), |_, rows| {
        let i = rows.iter().position(|r| t_of(r) >= 10.0).expect("10 s");
        rows.swap(i, i + 1);
        line = i + 3; // header is line 1, rows[i] line i + 2, the late one i + 3
    });
    let run = strict_fails_skipping_bounds(
        &log,
        &out,
        "out of order",
        "wheels.csv",
        line,
        "backwards",
        1,
    );
    let s = run.summary.as_ref().expect("summary");
    assert!(s["samples"]["wheels"].as_u64().is_some());
}

/// A log with bad rows in `file` from line `line` on (`count` of them):
/// strict, `fuse` exits 1 naming `file:line` and `what`, and writes no
/// estimate; with `--skip-bad-rows` it exits 0, warns that it skipped the
/// `count` rows of `file`, writes only finite cells, and the error stays
/// within the bound with GPS (the rows lost are bridged by the model).
fn strict_fails_skipping_bounds(
    log: &Path,
    out: &Path,
    label: &str,
    file: &str,
    line: usize,
    what: &str,
    count: usize,
) -> Run {
    let run = fuse(log, out, &[]);
    println!("{label}, strict: {}", run.stderr.trim());
    assert_eq!(run.code, 1);
    assert!(
        run.stderr.contains(&format!("{file}:{line}")) && run.stderr.contains(what),
        "{}",
        run.stderr
    );
    assert!(!out.join("estimates.csv").exists());

    let run = fuse(log, out, &["--skip-bad-rows"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_all_finite(out);
    let w = run.warnings();
    println!("{label}, --skip-bad-rows: {w:?}");
    assert!(
        w.iter()
            .any(|w| w.contains(file) && w.contains(&format!("skipped {count} bad row"))),
        "{w:?}"
    );
    let errs = errors(&run.rows(), &log.join("truth.csv"));
    let max = max_error(&errs, f64::NEG_INFINITY, f64::INFINITY);
    assert!(max <= WITH_GPS_MAX_M, "{label}: max error {max} m");
    run
}

#[test]
fn parked_start_and_end() {
    // Every simulated log starts and ends at standstill (wheel speeds
    // exactly 0): vx must be ≈ 0 there. Wheel-speed noise is ~0.01 rad/s ×
    // 0.31 m ≈ 3 mm/s and the IMU cannot move a parked car: |vx| < 0.1 m/s
    // over the first and the last second.
    for scenario in ["straight-uturn", "slalom", "circle"] {
        let (_d, log, out) = setup(scenario, &[]);
        let run = fuse(&log, &out, &[]);
        assert_eq!(run.code, 0, "{scenario}: {}", run.stderr);
        assert_all_finite(&out);
        let rows = run.rows();
        let (t0, t1) = (rows[0].t, rows[rows.len() - 1].t);
        let ends: Vec<&StateRow> = rows
            .iter()
            .filter(|r| r.t <= t0 + 1.0 || r.t >= t1 - 1.0)
            .collect();
        let vmax = ends.iter().map(|r| r.vx.abs()).fold(0.0, f64::max);
        println!("{scenario} parked ends: max |vx| {vmax:.4} m/s");
        assert!(vmax < 0.1, "{scenario}: |vx| = {vmax} m/s while parked");
    }
}

#[test]
fn no_gps_at_all_is_dead_reckoning() {
    let (_d, log, out) = setup("straight-uturn", &[]);
    std::fs::remove_file(log.join("gps.csv")).expect("rm gps.csv");
    let run = fuse(&log, &out, &[]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_all_finite(&out);
    let w = run.warnings();
    assert!(w.iter().any(|w| w.contains("dead reckoning")), "{w:?}");
    // The log has a reference: the start is taken from it, and said so.
    assert!(
        w.iter().any(|w| w.contains("anchored to the reference")),
        "{w:?}"
    );
    let s = run.summary.as_ref().expect("summary");
    assert_eq!(s["rejected_fixes"].as_u64(), Some(0));
    // Without fixes the start point and the initial heading are unknown,
    // so x, y are in a frame at the start, x along the initial heading;
    // the reference's Local frame is the same (origin at its first point,
    // x along its initial direction of travel), as the car starts driving
    // straight ahead. Odometry + gyro dead reckoning: within 5 % of the
    // distance driven, plus 1 m (start position: the car is parked there).
    let rows = run.rows();
    let truth = log.join("truth.csv");
    let reference = read_truth_csv(&truth, &Mapping::default()).expect("truth");
    let frame = reference_frame(&reference).expect("frame");
    let mut worst: f64 = 0.0;
    let mut k = 0;
    for r in &reference {
        while k + 1 < rows.len() && rows[k + 1].t <= r.t {
            k += 1;
        }
        if rows[k].t > r.t || k + 1 >= rows.len() {
            continue;
        }
        let (rx, ry) = frame.to_local(r.lat, r.lon);
        let travelled = distance(&truth, reference[0].t, r.t);
        let e = (rows[k].x - rx).hypot(rows[k].y - ry);
        worst = worst.max(e - 0.05 * travelled);
        // lat/lon are georeferenced at the reference's first point.
        let (gx, gy) = frame.to_local(rows[k].lat, rows[k].lon);
        let eg = (gx - rx).hypot(gy - ry);
        assert!(
            eg <= 1.0 + 0.05 * travelled,
            "lat/lon at t = {} s: {eg} m after {travelled} m",
            r.t
        );
        assert!(
            e <= 1.0 + 0.05 * travelled,
            "dead reckoning at t = {} s: {e} m after {travelled} m",
            r.t
        );
    }
    println!("no GPS: worst excess over 5 % of distance {worst:.2} m; warnings {w:?}");
}

/// No GPS and no reference (issue 14 item 5): the dead reckoning is in the
/// Local frame only, so `lat, lon` are empty cells (not a made-up frame at
/// 0°N 0°E), in every export too; the wheel scale, which no fix observes,
/// is `null` in `estimated`; `plot` and `report` read the file back and
/// `cep` refuses it with a message saying to fuse it with `--truth`.
#[test]
fn no_gps_and_no_reference_leaves_lat_lon_empty() {
    let (d, log, out) = setup("slalom", &["--wheel-radius-error", "0.03"]);
    std::fs::remove_file(log.join("gps.csv")).expect("rm gps.csv");
    let truth = d.path().join("truth.csv");
    std::fs::rename(log.join("truth.csv"), &truth).expect("mv truth.csv");
    let run = fuse(&log, &out, &["--format", "csv,geojson,kml,tum,mcap"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let w = run.warnings();
    assert!(
        w.iter().any(|w| w.contains("lat/lon are left empty")),
        "{w:?}"
    );
    let s = run.summary.as_ref().expect("summary");
    assert!(
        s["estimated"]["wheel_scale"].is_null(),
        "{}",
        s["estimated"]
    );
    // Every lat, lon cell is empty, every other cell a number.
    let (header, cells) = read_numeric_csv(&out.join("estimates.csv"));
    for row in &cells {
        for (name, v) in header.iter().zip(row) {
            let latlon = name == "lat" || name == "lon";
            assert_eq!(v.is_nan(), latlon, "{name} = {v}");
        }
    }
    // The dead reckoning itself moves (the slalom is ~400 m long).
    let rows = run.rows();
    let last = rows.last().expect("rows");
    assert!(last.x.hypot(last.y) > 100.0, "x {} y {}", last.x, last.y);
    let geo: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("estimates.geojson")).expect("geojson"))
            .expect("geojson parses");
    let est = &geo["features"][0];
    assert_eq!(est["properties"]["name"], "estimate");
    assert!(est["geometry"].is_null(), "{}", est["geometry"]);
    let kml = std::fs::read_to_string(out.join("estimates.kml")).expect("kml");
    assert!(kml.contains("<coordinates>\n</coordinates>"), "{kml}");
    assert!(!kml.contains("NaN"));
    assert!(out.join("estimates.tum").is_file());
    let o = rcv_est()
        .arg("cep")
        .arg(out.join("estimates.csv"))
        .arg("--truth")
        .arg(&truth)
        .output()
        .expect("cep");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("no lat/lon") && err.contains("--truth"),
        "{err}"
    );
    rcv_est()
        .arg("plot")
        .arg(out.join("estimates.csv"))
        .arg("-o")
        .arg(out.join("fig"))
        .assert()
        .success();
    rcv_est().arg("report").arg(&out).assert().success();
}

#[test]
fn nan_bursts_fail_or_are_skipped() {
    let (_d, log, out) = setup("straight-uturn", &[]);
    // 10 IMU rows from 12 s on get NaN in `gz`.
    let mut first_line = 0;
    edit_csv(&log.join("imu.csv"), |header, rows| {
        let gz = header.split(',').position(|h| h == "gz").expect("gz");
        let i = rows.iter().position(|r| t_of(r) >= 12.0).expect("12 s");
        first_line = i + 2;
        for r in rows.iter_mut().skip(i).take(10) {
            let mut cells: Vec<String> = r.split(',').map(str::to_string).collect();
            cells[gz] = "NaN".into();
            *r = cells.join(",");
        }
    });
    // 0.1 s of missing IMU is bridged by the model; the GPS bound holds.
    strict_fails_skipping_bounds(&log, &out, "NaN burst", "imu.csv", first_line, "`gz`", 10);
}

// ---------------------------------------------------------------- nothing lost

/// The bytes of every file of a directory, by name.
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>, std::time::SystemTime)> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .expect("read_dir")
        .map(|e| {
            let e = e.expect("entry");
            let m = e.metadata().expect("metadata");
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).expect("read"),
                m.modified().expect("mtime"),
            )
        })
        .collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

#[test]
fn inputs_are_never_modified() {
    let (_d, log, out) = setup("circle", &[]);
    let truth = log.join("truth.csv");
    let before = snapshot(&log);
    let run = fuse(&log, &out, &["--truth", truth.to_str().expect("utf-8")]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let after = snapshot(&log);
    assert_eq!(before.len(), after.len());
    for (a, b) in before.iter().zip(&after) {
        assert_eq!(a.0, b.0);
        assert!(a.1 == b.1, "{} changed", a.0);
        assert_eq!(a.2, b.2, "{} touched", a.0);
    }
}

#[test]
fn existing_outputs_are_not_overwritten_without_force() {
    let (_d, log, out) = setup("circle", &[]);
    assert_eq!(fuse(&log, &out, &[]).code, 0);
    // Mark the outputs so that a rewrite would show.
    let est = out.join("estimates.csv");
    std::fs::write(&est, b"mine\n").expect("write");
    let run = fuse(&log, &out, &[]);
    assert_eq!(run.code, 1);
    assert!(
        run.stderr.contains("estimates.csv") && run.stderr.contains("--force"),
        "{}",
        run.stderr
    );
    assert_eq!(std::fs::read(&est).expect("read"), b"mine\n");
    let run = fuse(&log, &out, &["--force"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_all_finite(&out);
}

/// Files of `dir` whose names mark a temporary (`.NAME.part-PID`).
fn part_files(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.contains(".part-"))
                .collect()
        })
        .unwrap_or_default()
}

/// Every output present under its final name is whole: estimates.csv has
/// one row per IMU sample, summary.json parses.
fn assert_outputs_whole(log: &Path, out: &Path) {
    let est = out.join("estimates.csv");
    if est.exists() {
        let imu_rows = std::fs::read_to_string(log.join("imu.csv"))
            .expect("imu")
            .lines()
            .count()
            - 1;
        let rows = read_estimates_csv(&est).expect("a whole estimates.csv");
        assert_eq!(rows.len(), imu_rows, "estimates.csv is partial");
    }
    let summary = out.join("summary.json");
    if summary.exists() {
        let text = std::fs::read_to_string(&summary).expect("summary");
        serde_json::from_str::<serde_json::Value>(&text).expect("a whole summary.json");
    }
    let inn = out.join("innovations.csv");
    if inn.exists() {
        let text = std::fs::read_to_string(&inn).expect("innovations");
        assert!(text.ends_with('\n'), "innovations.csv ends mid-line");
    }
}

/// Starts `rcv-est fuse LOG -o OUT` on a long log, waits for `ready(out)`,
/// sends `signal` (`INT`, `TERM`) and returns the exit code.
fn interrupt_fuse(log: &Path, out: &Path, signal: &str, ready: impl Fn(&Path) -> bool) -> i32 {
    let mut child = std::process::Command::new(assert_cmd::cargo::cargo_bin("rcv-est"))
        .args(["-q", "fuse"])
        .arg(log)
        .arg("-o")
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn rcv-est");
    loop {
        if ready(out) {
            break;
        }
        if let Some(status) = child.try_wait().expect("try_wait") {
            panic!("fuse ended ({status}) before the signal could be sent");
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    let kill = std::process::Command::new("kill")
        .arg(format!("-{signal}"))
        .arg(child.id().to_string())
        .status()
        .expect("kill");
    assert!(kill.success());
    let o = child.wait_with_output().expect("wait");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("interrupted"), "{stderr}");
    o.status.code().unwrap_or(-1)
}

#[test]
fn sigint_and_sigterm_lose_nothing() {
    // A 30-minute log (180 000 IMU rows) takes seconds to fuse and its
    // estimates.csv (~25 MB) long enough to write that a signal lands
    // during the write.
    let d = tempfile::tempdir().expect("tempdir");
    let log = d.path().join("long");
    simulate(&log, "straight-uturn", &["--duration", "1800"]);

    // SIGINT while estimating (right after start): exit 130, nothing written.
    let out = d.path().join("a");
    let started = std::time::Instant::now();
    let code = interrupt_fuse(&log, &out, "INT", |_| {
        started.elapsed() > std::time::Duration::from_millis(300)
    });
    assert_eq!(code, 130);
    assert!(part_files(&out).is_empty(), "{:?}", part_files(&out));
    assert!(!out.join("estimates.csv").exists());
    assert_outputs_whole(&log, &out);

    // SIGTERM once a temporary file is being written: exit 143, the
    // temporary removed, no partial file under a final name.
    let out = d.path().join("b");
    let code = interrupt_fuse(&log, &out, "TERM", |o| !part_files(o).is_empty());
    assert_eq!(code, 143);
    assert!(part_files(&out).is_empty(), "{:?}", part_files(&out));
    assert_outputs_whole(&log, &out);
    assert!(
        !out.join("summary.json").exists(),
        "the run finished before the signal"
    );
}

/// Gated jumps are not a disagreement with the fixes: on logs with 2 % GPS
/// jumps of 20–50 m (seeds 1–5 × three manoeuvres, `eval --gps-outliers`)
/// the smoothed track within 0.5 s of each jump stays within 0.5 m of the
/// same log's track without jumps (`outlier_shift_m`; the gating issue's
/// bound). Before, the self-repair's mean NIS counted the rejected jumps
/// (NIS in the hundreds): 5.6 per dof on straight-uturn seed 2, whose
/// re-run with the course and speed off moved the track 0.98 m.
#[test]
fn gated_jumps_do_not_set_off_the_self_repair() {
    let out = rcv_est()
        .args(["-q", "eval", "--no-real", "--variants", "default"])
        .args(["--gps-outliers", "0.02", "--seeds", "1-5", "--json"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let rows: serde_json::Value = serde_json::from_slice(&out).expect("eval --json");
    let rows = rows.as_array().expect("rows");
    assert_eq!(rows.len(), 15);
    for r in rows {
        let shift = r["outlier_shift_m"].as_f64().expect("outlier_shift_m");
        assert!(
            shift <= 0.5,
            "{} seed {}: shift {shift} m",
            r["case"],
            r["seed"]
        );
    }
}
