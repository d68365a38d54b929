//! Fleet tables: many `summary.json` files (one per fused log) merged into
//! one table, the work behind `rcv-est summarize`.
//!
//! Why: past one log the unit of work is one log per process (a `--jobs`
//! batch, a Slurm array task, a GNU parallel job), each writing its own
//! output folder. This module turns the summaries those runs left behind
//! into one row per log, in a deterministic order (sorted by the log's path,
//! then by the output folder), and renders the rows as CSV, JSON or a small
//! self-contained HTML page.
//!
//! Pure: the caller (`rcv-est summarize`) finds and reads the files and
//! hands their text in; nothing here touches the file system. A summary
//! written by an older or newer rcv-est still loads: every field but `log`
//! is optional and missing ones become empty cells.
use std::path::Path;

use serde::Serialize;
use serde_json::Value;

use crate::error::{Error, Result};

/// One fused log: the fields of its `summary.json` (SPEC section 4) that a
/// fleet table shows.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FleetRow {
    /// The log the summary describes (its `log` field, as `fuse` was given it).
    pub log: String,
    /// The output folder the summary was found in.
    pub dir: String,
    /// Vehicle name.
    pub vehicle: Option<String>,
    /// Time span of the log, s.
    pub duration_s: Option<f64>,
    /// Estimator steps = IMU samples.
    pub steps: Option<u64>,
    /// Wall time of the fuse run (read, estimate, write), s.
    pub runtime_s: Option<f64>,
    /// GPS latency applied to the fixes, s (estimated or configured).
    pub gps_latency_s: Option<f64>,
    /// Whether that latency was estimated from the log (false: configured).
    pub latency_estimated: Option<bool>,
    /// Effective rolling radius over the nominal tyre radius (dimensionless).
    pub wheel_scale: Option<f64>,
    /// Gyro bias, rad/s.
    pub gyro_bias_rad_s: Option<f64>,
    /// Lateral accelerometer bias, m/s².
    pub ay_bias_m_s2: Option<f64>,
    /// GPS fixes the navigation filter rejected.
    pub rejected_fixes: Option<u64>,
    /// Median horizontal error against the reference, m (with `--truth`).
    pub cep50_m: Option<f64>,
    /// 95th percentile of the horizontal error, m.
    pub cep95_m: Option<f64>,
    /// DRMS of the horizontal error, m.
    pub rms_m: Option<f64>,
    /// Number of warnings the run recorded.
    pub warnings: usize,
}

/// Column names of the CSV table, in order (the fields of [`FleetRow`]).
pub const COLUMNS: [&str; 16] = [
    "log",
    "dir",
    "vehicle",
    "duration_s",
    "steps",
    "runtime_s",
    "gps_latency_s",
    "latency_estimated",
    "wheel_scale",
    "gyro_bias_rad_s",
    "ay_bias_m_s2",
    "rejected_fixes",
    "cep50_m",
    "cep95_m",
    "rms_m",
    "warnings",
];

/// Reads one row from the text of a `summary.json` found in folder `dir`
/// (`path` is that file, for error messages).
pub fn row_from_json(path: &Path, dir: &Path, text: &str) -> Result<FleetRow> {
    let v: Value = serde_json::from_str(text).map_err(|e| Error::BadRow {
        path: path.into(),
        line: e.line() as u64,
        message: format!("not a summary.json: {e}"),
    })?;
    if !v.is_object() {
        return Err(Error::BadRow {
            path: path.into(),
            line: 1,
            message: "not a summary.json: expected a JSON object".into(),
        });
    }
    let log = v
        .get("log")
        .and_then(Value::as_str)
        .ok_or_else(|| Error::MissingColumn {
            path: path.into(),
            column: "log".into(),
            found: Vec::new(),
        })?
        .to_string();
    let num = |keys: &[&str]| -> Option<f64> {
        let mut cur = &v;
        for k in keys {
            cur = cur.get(k)?;
        }
        cur.as_f64()
    };
    let int = |keys: &[&str]| -> Option<u64> {
        let mut cur = &v;
        for k in keys {
            cur = cur.get(k)?;
        }
        cur.as_u64()
    };
    let latency_estimated = v
        .get("estimated")
        .and_then(|e| e.get("gps_latency_s"))
        .map(|l| !l.is_null());
    Ok(FleetRow {
        log,
        dir: dir.display().to_string(),
        vehicle: v.get("vehicle").and_then(Value::as_str).map(str::to_string),
        duration_s: num(&["duration_s"]),
        steps: int(&["samples", "imu"]),
        runtime_s: num(&["runtime_s"]),
        gps_latency_s: num(&["gps_latency_applied_s"]).or(num(&["estimated", "gps_latency_s"])),
        latency_estimated,
        wheel_scale: num(&["estimated", "wheel_scale"]),
        gyro_bias_rad_s: num(&["estimated", "gyro_bias_rad_s"]),
        ay_bias_m_s2: num(&["estimated", "ay_bias_m_s2"]),
        rejected_fixes: int(&["rejected_fixes"]),
        cep50_m: num(&["cep", "cep50_m"]),
        cep95_m: num(&["cep", "cep95_m"]),
        rms_m: num(&["cep", "rms_m"]),
        warnings: v
            .get("warnings")
            .and_then(Value::as_array)
            .map_or(0, Vec::len),
    })
}

/// Sorts rows into the table's order: by log path, then by output folder.
pub fn sort_rows(rows: &mut [FleetRow]) {
    rows.sort_by(|a, b| a.log.cmp(&b.log).then_with(|| a.dir.cmp(&b.dir)));
}

/// Totals over a fleet table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FleetTotals {
    /// Number of logs (rows).
    pub logs: usize,
    /// Σ duration, s.
    pub duration_s: f64,
    /// Σ steps.
    pub steps: u64,
    /// Σ runtime, s (CPU-side work; a parallel batch takes less wall time).
    pub runtime_s: f64,
    /// Σ rejected fixes.
    pub rejected_fixes: u64,
    /// Σ warnings.
    pub warnings: usize,
    /// Median of the rows' CEP50, m (rows with a reference only; None without any).
    pub median_cep50_m: Option<f64>,
}

/// Sums the rows.
pub fn totals(rows: &[FleetRow]) -> FleetTotals {
    let mut ceps: Vec<f64> = rows.iter().filter_map(|r| r.cep50_m).collect();
    ceps.sort_by(f64::total_cmp);
    let median = match ceps.len() {
        0 => None,
        n if n % 2 == 1 => Some(ceps[n / 2]),
        n => Some(0.5 * (ceps[n / 2 - 1] + ceps[n / 2])),
    };
    FleetTotals {
        logs: rows.len(),
        duration_s: rows.iter().filter_map(|r| r.duration_s).sum(),
        steps: rows.iter().filter_map(|r| r.steps).sum(),
        runtime_s: rows.iter().filter_map(|r| r.runtime_s).sum(),
        rejected_fixes: rows.iter().filter_map(|r| r.rejected_fixes).sum(),
        warnings: rows.iter().map(|r| r.warnings).sum(),
        median_cep50_m: median,
    }
}

/// The cells of a row as text, in [`COLUMNS`] order (empty where absent).
/// Numbers are printed with Rust's shortest round-trip form, so a CSV cell
/// parses back to exactly the value of the summary.
pub fn cells(r: &FleetRow) -> [String; 16] {
    fn f(v: Option<f64>) -> String {
        v.map(|x| x.to_string()).unwrap_or_default()
    }
    fn u(v: Option<u64>) -> String {
        v.map(|x| x.to_string()).unwrap_or_default()
    }
    [
        r.log.clone(),
        r.dir.clone(),
        r.vehicle.clone().unwrap_or_default(),
        f(r.duration_s),
        u(r.steps),
        f(r.runtime_s),
        f(r.gps_latency_s),
        r.latency_estimated
            .map(|b| b.to_string())
            .unwrap_or_default(),
        f(r.wheel_scale),
        f(r.gyro_bias_rad_s),
        f(r.ay_bias_m_s2),
        u(r.rejected_fixes),
        f(r.cep50_m),
        f(r.cep95_m),
        f(r.rms_m),
        r.warnings.to_string(),
    ]
}

/// The table as CSV (header + one line per row; RFC 4180 quoting).
pub fn to_csv(rows: &[FleetRow]) -> Result<String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let err = |e: csv::Error| Error::Serialize(format!("writing the fleet CSV: {e}"));
    w.write_record(COLUMNS).map_err(err)?;
    for r in rows {
        w.write_record(cells(r)).map_err(err)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| Error::Serialize(format!("writing the fleet CSV: {e}")))?;
    String::from_utf8(bytes).map_err(|e| Error::Serialize(e.to_string()))
}

/// The table as JSON: `{"totals": {..}, "rows": [{..}, ..]}` (absent values null).
pub fn to_json(rows: &[FleetRow]) -> Result<String> {
    #[derive(Serialize)]
    struct Doc<'a> {
        totals: FleetTotals,
        rows: &'a [FleetRow],
    }
    let doc = Doc {
        totals: totals(rows),
        rows,
    };
    serde_json::to_string_pretty(&doc)
        .map(|s| s + "\n")
        .map_err(|e| Error::Serialize(e.to_string()))
}

/// A number for the HTML table, rounded for reading (the CSV/JSON keep full precision).
fn short(v: Option<f64>, digits: usize) -> String {
    v.map(|x| format!("{x:.digits$}")).unwrap_or_default()
}

/// The table as one self-contained HTML page (inline CSS, no scripts), a
/// line per log and a totals line; every text is HTML-escaped by the
/// template ([`crate::report::render`]).
pub fn to_html(rows: &[FleetRow], title: &str) -> Result<String> {
    let t = totals(rows);
    let rows: Vec<serde_json::Value> = rows
        .iter()
        .map(|r| {
            let latency = match (r.gps_latency_s, r.latency_estimated) {
                (Some(l), Some(true)) => format!("{l:.3} (est.)"),
                (l, _) => short(l, 3),
            };
            let cells = [
                r.log.clone(),
                r.vehicle.clone().unwrap_or_default(),
                short(r.duration_s, 1),
                r.steps.map(|s| s.to_string()).unwrap_or_default(),
                short(r.runtime_s, 3),
                latency,
                short(r.wheel_scale, 4),
                short(r.gyro_bias_rad_s, 5),
                short(r.ay_bias_m_s2, 4),
                r.rejected_fixes.map(|s| s.to_string()).unwrap_or_default(),
                short(r.cep50_m, 3),
                short(r.cep95_m, 3),
                short(r.rms_m, 3),
                r.warnings.to_string(),
            ];
            serde_json::json!({"dir": r.dir, "cells": cells})
        })
        .collect();
    let ctx = serde_json::json!({
        "title": title,
        "rows": rows,
        "totals": {
            "logs": t.logs,
            "hours": format!("{:.1}", t.duration_s / 3600.0),
            "duration": format!("{:.1}", t.duration_s),
            "steps": t.steps,
            "runtime": format!("{:.3}", t.runtime_s),
            "rejected_fixes": t.rejected_fixes,
            "median_cep50": short(t.median_cep50_m, 3),
            "warnings": t.warnings,
        },
    });
    crate::report::render::render(crate::report::render::FLEET_HTML, &ctx)
}

#[cfg(test)]
mod tests {
    use super::*;

    const FULL: &str = r#"{"log": "logs/a", "duration_s": 60.5, "samples": {"imu": 6050},
        "runtime_s": 0.25, "vehicle": "rcv", "warnings": ["w1", "w2"], "rejected_fixes": 3,
        "estimated": {"gps_latency_s": 0.1, "wheel_scale": 1.01, "gyro_bias_rad_s": -0.002,
        "ay_bias_m_s2": null}, "gps_latency_applied_s": 0.1,
        "cep": {"cep50_m": 1.5, "cep95_m": 3.25, "rms_m": 2.0}}"#;

    #[test]
    fn a_full_summary_fills_every_cell() {
        let r = row_from_json(Path::new("x/summary.json"), Path::new("x"), FULL).unwrap();
        assert_eq!(r.log, "logs/a");
        assert_eq!(r.steps, Some(6050));
        assert_eq!(r.latency_estimated, Some(true));
        assert_eq!(r.ay_bias_m_s2, None);
        assert_eq!(r.cep95_m, Some(3.25));
        assert_eq!(r.warnings, 2);
        let c = cells(&r);
        assert_eq!(c[10], "");
        assert_eq!(c[13], "3.25");
    }

    #[test]
    fn a_configured_latency_is_not_marked_estimated() {
        let text =
            r#"{"log": "b", "estimated": {"gps_latency_s": null}, "gps_latency_applied_s": 0.2}"#;
        let r = row_from_json(Path::new("s.json"), Path::new("."), text).unwrap();
        assert_eq!(r.latency_estimated, Some(false));
        assert_eq!(r.gps_latency_s, Some(0.2));
        assert_eq!(r.cep50_m, None);
    }

    #[test]
    fn bad_json_names_the_file_and_line() {
        let e = row_from_json(
            Path::new("d/summary.json"),
            Path::new("d"),
            "{\n\"log\": ,}",
        )
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("d/summary.json:2:"), "{e}");
        let e = row_from_json(Path::new("d/summary.json"), Path::new("d"), "{}")
            .unwrap_err()
            .to_string();
        assert!(e.contains("`log`"), "{e}");
    }

    #[test]
    fn rows_sort_by_log_then_folder_and_totals_add_up() {
        let mk = |log: &str, dir: &str, cep: Option<f64>| FleetRow {
            log: log.into(),
            dir: dir.into(),
            vehicle: None,
            duration_s: Some(10.0),
            steps: Some(1000),
            runtime_s: Some(0.5),
            gps_latency_s: None,
            latency_estimated: None,
            wheel_scale: None,
            gyro_bias_rad_s: None,
            ay_bias_m_s2: None,
            rejected_fixes: Some(1),
            cep50_m: cep,
            cep95_m: None,
            rms_m: None,
            warnings: 1,
        };
        let mut rows = vec![
            mk("b", "o/1", Some(3.0)),
            mk("a", "o/2", Some(1.0)),
            mk("a", "o/1", None),
            mk("c", "o/3", Some(2.0)),
            mk("d", "o/4", Some(10.0)),
        ];
        sort_rows(&mut rows);
        let order: Vec<_> = rows
            .iter()
            .map(|r| (r.log.as_str(), r.dir.as_str()))
            .collect();
        assert_eq!(
            order,
            [
                ("a", "o/1"),
                ("a", "o/2"),
                ("b", "o/1"),
                ("c", "o/3"),
                ("d", "o/4")
            ]
        );
        let t = totals(&rows);
        assert_eq!(
            (t.logs, t.steps, t.rejected_fixes, t.warnings),
            (5, 5000, 5, 5)
        );
        assert_eq!(t.duration_s, 50.0);
        // Median of {1, 2, 3, 10} = 2.5.
        assert_eq!(t.median_cep50_m, Some(2.5));
    }

    #[test]
    fn csv_quotes_and_html_escapes() {
        let mut r = row_from_json(Path::new("s"), Path::new("out/a,b"), FULL).unwrap();
        r.log = "<x&y>".into();
        let csv = to_csv(std::slice::from_ref(&r)).unwrap();
        assert!(csv.starts_with("log,dir,vehicle,"));
        assert!(csv.contains("\"out/a,b\""));
        let html = to_html(&[r], "fleet").unwrap();
        assert!(html.contains("&lt;x&amp;y&gt;"));
        assert!(!html.contains("<x&y>"));
    }
}
