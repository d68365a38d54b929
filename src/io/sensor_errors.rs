//! `sensor_errors.csv` (SPEC section 4): the sensor errors over time that
//! `fuse` writes beside `estimates.csv`, and `plot`/`report` read back.
use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};
use crate::estimator::history::{SensorErrorSample, SENSOR_ERROR_COLUMNS};
use crate::io::cells::Rows;
use crate::io::output::write_atomic;

/// Name of the file beside `estimates.csv`.
pub const SENSOR_ERRORS_CSV: &str = "sensor_errors.csv";

/// Writes `sensor_errors.csv` atomically (an existing file only with
/// `force`): the columns of [`SENSOR_ERROR_COLUMNS`], a state not estimated
/// as an empty cell, the numbers in full (shortest round-trip form).
pub fn write_sensor_errors_csv(
    path: &Path,
    samples: &[SensorErrorSample],
    force: bool,
) -> Result<()> {
    write_atomic(path, force, |w| {
        let e = |err: std::io::Error| Error::io(path, err);
        writeln!(w, "{}", SENSOR_ERROR_COLUMNS.join(",")).map_err(e)?;
        let mut line = String::with_capacity(160);
        for s in samples {
            line.clear();
            for (k, v) in s.values().iter().enumerate() {
                if k > 0 {
                    line.push(',');
                }
                if v.is_finite() {
                    line.push_str(&v.to_string());
                }
            }
            writeln!(w, "{line}").map_err(e)?;
        }
        Ok(())
    })
}

/// Reads a `sensor_errors.csv`: column `t` required (finite), the others
/// by name, each a number or empty (a column that is absent or a cell that
/// is empty reads as NaN: not estimated).
pub fn read_sensor_errors_csv(path: &Path) -> Result<Vec<SensorErrorSample>> {
    Rows::open(path, &["t"])?.read(|row: std::collections::HashMap<String, String>, rec| {
        let mut v = [f64::NAN; 11];
        for (x, name) in v.iter_mut().zip(SENSOR_ERROR_COLUMNS) {
            let cell = row.get(name).map_or("", |c| c.trim());
            if !cell.is_empty() {
                *x = cell
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| rec.bad_cell(name, "not a finite number:"))?;
            } else if name == "t" {
                return Err(rec.bad_cell(name, "empty cell:"));
            }
        }
        Ok(SensorErrorSample::from_values(v))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn written_and_read_back_with_the_empty_cells() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join(SENSOR_ERRORS_CSV);
        let mut v = [f64::NAN; 11];
        v[0] = 12.5;
        v[1] = 1.0123456789;
        v[2] = 0.00049999;
        let s = SensorErrorSample::from_values(v);
        write_sensor_errors_csv(&p, &[s, s], false).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(
            text.lines()
                .nth(1)
                .is_some_and(|l| l == "12.5,1.0123456789,0.00049999,,,,,,,,"),
            "{text}"
        );
        let back = read_sensor_errors_csv(&p).unwrap();
        assert_eq!(back.len(), 2);
        assert_eq!(back[0].values()[..3], v[..3]);
        assert!(back[0].values()[3..].iter().all(|x| x.is_nan()));
        std::fs::write(&p, "t,wheel_scale\n1,x\n").unwrap();
        let e = read_sensor_errors_csv(&p).unwrap_err().to_string();
        assert!(
            e.contains(":2: column `wheel_scale`: not a finite number"),
            "{e}"
        );
    }
}
