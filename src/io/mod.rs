//! Everything that touches files: readers that produce a [`crate::Log`]
//! (CSV directories, MCAP files), reference readers (truth CSV, NMEA, VBO),
//! the column/topic mapping file, and atomic output writing.
pub mod checks;
pub mod csv;
pub mod estimates;
pub mod mapping;
pub mod mcap;
pub mod nmea;
pub mod output;
pub mod reference;
pub mod track;
pub mod tum;
pub mod vbo;

use std::path::Path;

use crate::error::{Error, Result};
use crate::log::Log;

/// Options that govern how strictly a log is read.
#[derive(Debug, Clone, Default)]
pub struct ReadOptions {
    /// Skip (and count) rows or messages that do not parse instead of failing.
    pub skip_bad_rows: bool,
    /// Column and topic mapping (`--mapping FILE`).
    pub mapping: mapping::Mapping,
}

/// Reads a log: a directory of CSV files (SPEC section 2) or one `.mcap`
/// file (SPEC section 3).
pub fn read_log(path: &Path, opts: &ReadOptions) -> Result<Log> {
    if path.is_dir() {
        csv::read_log_dir(path, opts)
    } else if path.is_file() {
        if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
        {
            mcap::read_log(path, opts)
        } else {
            Err(Error::BadLog {
                path: path.into(),
                message: "not a log: expected a directory of CSV files or an .mcap file".into(),
            })
        }
    } else {
        Err(Error::MissingFile { path: path.into() })
    }
}
