//! Loading what the figures need from files: a run's `estimates.csv`, the
//! `innovations.csv` the estimator writes beside it, a reference and a log.
//!
//! This is the I/O edge of plotting; the figure code only sees [`PlotData`].
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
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

/// Reads the inputs into a [`PlotData`]. `innovations.csv` beside the
/// estimate is read when present.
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
    let mut data = PlotData {
        name,
        est,
        innovations,
        ..PlotData::default()
    };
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

/// Reads `innovations.csv`: columns `t, sensor, nis, dof, accepted` (any
/// order, others ignored); `accepted` is 0/1 (or true/false).
pub fn read_innovations_csv(path: &Path) -> Result<Vec<Innovation>> {
    let mut rdr = crate::io::open_csv(path)?;
    let headers = headers(&mut rdr, path)?;
    let col = |name: &str| {
        headers
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| Error::MissingColumn {
                path: path.into(),
                column: name.to_string(),
            })
    };
    let (it, is, inis, idof, iacc) = (
        col("t")?,
        col("sensor")?,
        col("nis")?,
        col("dof")?,
        col("accepted")?,
    );
    let mut out = Vec::new();
    for (i, rec) in rdr.records().enumerate() {
        let line = i as u64 + 2;
        let rec = rec.map_err(|e| Error::BadRow {
            path: path.into(),
            line,
            message: e.to_string(),
        })?;
        let num = |k: usize, name: &str| number(path, line, name, rec.get(k).unwrap_or(""));
        let acc = rec.get(iacc).unwrap_or("");
        let accepted = match acc {
            "1" | "true" | "True" | "TRUE" => true,
            "0" | "false" | "False" | "FALSE" => false,
            other => {
                return Err(Error::BadCell {
                    path: path.into(),
                    line,
                    column: "accepted".into(),
                    message: format!("expected 0 or 1, got {other:?}"),
                })
            }
        };
        let nis_cell = rec.get(inis).unwrap_or("");
        // A NIS may be empty or NaN for an update that could not be formed.
        let nis = nis_cell.parse::<f64>().unwrap_or(f64::NAN);
        out.push(Innovation {
            t: num(it, "t")?,
            sensor: rec.get(is).unwrap_or("").to_string(),
            nis,
            dof: num(idof, "dof")?,
            accepted,
        });
    }
    Ok(out)
}

fn headers(rdr: &mut ::csv::Reader<std::fs::File>, path: &Path) -> Result<Vec<String>> {
    Ok(crate::io::csv_header(rdr, path)?
        .iter()
        .map(str::to_string)
        .collect())
}

fn number(path: &Path, line: u64, column: &str, cell: &str) -> Result<f64> {
    cell.parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| Error::BadCell {
            path: path.into(),
            line,
            column: column.to_string(),
            message: format!("not a finite number: {cell:?}"),
        })
}
