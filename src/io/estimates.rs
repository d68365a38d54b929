//! `estimates.csv` (SPEC section 4): writing, and reading back for `cep`,
//! `plot` and `report`.
use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};
use crate::io::output::write_atomic;
use crate::trajectory::{EstimateRow, ESTIMATE_COLUMNS};

/// Writes `estimates.csv` atomically. Latitude and longitude get 9 decimals
/// (0.1 mm), the rest 6 significant decimals.
pub fn write_estimates_csv(path: &Path, rows: &[EstimateRow], force: bool) -> Result<()> {
    write_atomic(path, force, |w| {
        let e = |err: std::io::Error| Error::io(path, err);
        writeln!(w, "{}", ESTIMATE_COLUMNS.join(",")).map_err(e)?;
        for r in rows {
            writeln!(
                w,
                "{:.6},{:.4},{:.4},{:.9},{:.9},{:.4},{:.4},{:.4},{:.6},{:.6},{:.4},{:.4},{:.4},{:.4},{:.4},{:.6}",
                r.t, r.x, r.y, r.lat, r.lon, r.yaw, r.vx, r.vy, r.yaw_rate, r.beta, r.sd_x,
                r.sd_y, r.sd_yaw, r.sd_vx, r.sd_vy, r.sd_yaw_rate
            )
            .map_err(e)?;
        }
        Ok(())
    })
}

/// Reads an `estimates.csv` written by [`write_estimates_csv`] (column order
/// free; every column of [`ESTIMATE_COLUMNS`] required).
pub fn read_estimates_csv(path: &Path) -> Result<Vec<EstimateRow>> {
    let mut rdr = crate::io::open_csv(path)?;
    let headers = crate::io::csv_header(&mut rdr, path)?;
    let mut idx = [0usize; 16];
    for (k, name) in ESTIMATE_COLUMNS.iter().enumerate() {
        idx[k] = headers
            .iter()
            .position(|h| h == *name)
            .ok_or_else(|| Error::MissingColumn {
                path: path.into(),
                column: name.to_string(),
            })?;
    }
    let mut rows = Vec::new();
    let mut prev_t = f64::NEG_INFINITY;
    for (i, rec) in rdr.records().enumerate() {
        let line = i as u64 + 2;
        let rec = rec.map_err(|e| Error::BadRow {
            path: path.into(),
            line,
            message: e.to_string(),
        })?;
        let mut v = [0.0; 16];
        for (k, name) in ESTIMATE_COLUMNS.iter().enumerate() {
            let cell = rec.get(idx[k]).unwrap_or("");
            v[k] = cell
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| Error::BadCell {
                    path: path.into(),
                    line,
                    column: name.to_string(),
                    message: format!("not a finite number: {cell:?}"),
                })?;
        }
        if v[0] < prev_t {
            return Err(Error::TimeBackwards {
                path: path.into(),
                line,
                previous: prev_t,
                t: v[0],
            });
        }
        prev_t = v[0];
        rows.push(EstimateRow::from_values(v));
    }
    if rows.is_empty() {
        return Err(Error::Empty { path: path.into() });
    }
    Ok(rows)
}
