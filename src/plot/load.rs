//! Loading what the figures need from files: a run's `estimates.csv`, the
//! `innovations.csv` the estimator writes beside it, a reference and a log.
//!
//! This is the I/O edge of plotting; the figure code only sees [`PlotData`].
use std::path::{Path, PathBuf};

use crate::error::Result;
use crate::io::cells::Rows;
use crate::io::estimates::read_estimates_csv;
use crate::io::mapping::Mapping;
use crate::io::ReadOptions;
use crate::plot::{Innovation, PlotData};

/// Name of the innovations file beside `estimates.csv`.
pub const INNOVATIONS_FILE: &str = "innovations.csv";

/// Where the inputs of the figures are.
#[derive(Debug, Clone, Default)]
pub struct PlotInputs {
    /// `estimates.csv`.
    pub est: PathBuf,
    /// Reference file (`--truth`).
    pub truth: Option<PathBuf>,
    /// Log (directory or `.mcap`) for its raw GPS fixes and, when no
    /// `truth` is given, its own reference; or a lone `gps.csv`.
    pub log: Option<PathBuf>,
}

/// Reads the inputs into a [`PlotData`]. `innovations.csv` and
/// `sensor_errors.csv` beside the estimate are read when present.
pub fn load(inputs: &PlotInputs) -> Result<PlotData> {
    let est = read_estimates_csv(&inputs.est)?;
    let name = inputs
        .est
        .parent()
        .and_then(|d| d.file_name())
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let inn_path = inputs
        .est
        .parent()
        .map(|d| d.join(INNOVATIONS_FILE))
        .unwrap_or_else(|| PathBuf::from(INNOVATIONS_FILE));
    let innovations = if inn_path.is_file() {
        read_innovations_csv(&inn_path)?
    } else {
        Vec::new()
    };
    let se_path = inn_path.with_file_name(crate::io::sensor_errors::SENSOR_ERRORS_CSV);
    let sensor_errors = if se_path.is_file() {
        crate::io::sensor_errors::read_sensor_errors_csv(&se_path)?
    } else {
        Vec::new()
    };
    let mut data = PlotData {
        name,
        est,
        innovations,
        sensor_errors,
        ..PlotData::default()
    };
    if let Some(dir) = inputs.est.parent() {
        read_run_facts(&dir.join("summary.json"), &mut data);
    }
    if let Some(log_path) = &inputs.log {
        if log_path.is_file()
            && log_path
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("csv"))
        {
            // A lone gps.csv: just the raw fixes.
            data.gps = crate::io::track::read_gps_csv(log_path, &Mapping::default())?;
        } else {
            let log = crate::io::read_log(log_path, &ReadOptions::default())?;
            data.gps = log.gps;
            data.truth = log.truth;
        }
    }
    if let Some(t) = &inputs.truth {
        data.truth = crate::io::reference::read_reference(t, &ReadOptions::default())?.samples;
    }
    Ok(data)
}

/// Takes what the figures use from a run's `summary.json`, when there is
/// one: the rejected fixes' stamps, the applied GPS latency and the log's
/// start. A missing or unreadable summary leaves the defaults (the
/// figures then fall back to the innovations and the data's own start).
fn read_run_facts(path: &Path, data: &mut PlotData) {
    let Some(v) = std::fs::read_to_string(path)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
    else {
        return;
    };
    if let Some(ts) = v.get("rejected_fix_times_s").and_then(|a| a.as_array()) {
        data.rejected_fix_times = ts.iter().filter_map(|t| t.as_f64()).collect();
    }
    if let Some(l) = v.get("gps_latency_applied_s").and_then(|l| l.as_f64()) {
        data.gps_latency_s = l;
    }
    data.log_start = v
        .get("log_span_s")
        .or_else(|| v.get("run").and_then(|r| r.get("log_span_s")))
        .and_then(|s| s.get(0))
        .and_then(|t| t.as_f64());
}

/// One row of `innovations.csv` as serde reads it (columns by name).
#[derive(serde::Deserialize)]
struct Row {
    t: f64,
    sensor: String,
    /// Empty, NaN or not a number for an update that could not be formed.
    #[serde(deserialize_with = "::csv::invalid_option")]
    nis: Option<f64>,
    dof: f64,
    accepted: String,
}

/// Reads `innovations.csv`: columns `t, sensor, nis, dof, accepted` (any
/// order, others ignored); `accepted` is 0/1 (or true/false).
pub fn read_innovations_csv(path: &Path) -> Result<Vec<Innovation>> {
    let required = ["t", "sensor", "nis", "dof", "accepted"];
    Rows::open(path, &required)?.read(|r: Row, rec| {
        let accepted = match r.accepted.as_str() {
            "1" | "true" | "True" | "TRUE" => true,
            "0" | "false" | "False" | "FALSE" => false,
            _ => return Err(rec.bad_cell("accepted", "expected 0 or 1, got")),
        };
        Ok(Innovation {
            t: rec.finite("t", r.t)?,
            sensor: r.sensor,
            nis: r.nis.unwrap_or(f64::NAN),
            dof: rec.finite("dof", r.dof)?,
            accepted,
        })
    })
}
