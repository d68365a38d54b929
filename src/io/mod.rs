//! Everything that touches files: readers that produce a [`crate::Log`]
//! (CSV directories, MCAP files), reference readers (truth CSV, NMEA, VBO),
//! the column/topic mapping file, and atomic output writing.
pub mod cells;
pub mod checks;
pub mod csv;
pub mod estimates;
pub mod geojson;
pub mod kml;
pub mod mapping;
pub mod mcap;
pub mod nmea;
pub mod output;
pub mod reference;
pub mod sensor_errors;
pub mod timeofday;
pub mod track;
pub mod tum;
pub mod vbo;

use std::path::Path;

use crate::error::{Error, Result};
use crate::log::Log;

/// One sample of look-ahead over a stream read a sample at a time: the
/// `peek` / `next` that [`csv::CsvStream`] and [`mcap::read::McapStream`]
/// share. The stream itself is the `pull` closure each call is given; it is
/// told whether any sample was given out or held before (`had`), which the
/// CSV stream needs to drop repeated stamps and to word an empty file.
#[derive(Debug)]
pub struct Lookahead<T> {
    peeked: Option<T>,
    count: u64,
}

impl<T> Default for Lookahead<T> {
    fn default() -> Self {
        Lookahead {
            peeked: None,
            count: 0,
        }
    }
}

impl<T> Lookahead<T> {
    /// Samples given out by [`Lookahead::next`].
    pub fn count(&self) -> u64 {
        self.count
    }

    fn had(&self) -> bool {
        self.count > 0 || self.peeked.is_some()
    }

    /// The next sample without taking it.
    pub fn peek(&mut self, pull: impl FnOnce(bool) -> Result<Option<T>>) -> Result<Option<&T>> {
        if self.peeked.is_none() {
            self.peeked = pull(self.had())?;
        }
        Ok(self.peeked.as_ref())
    }

    /// Takes the next sample.
    pub fn next(&mut self, pull: impl FnOnce(bool) -> Result<Option<T>>) -> Result<Option<T>> {
        let v = match self.peeked.take() {
            Some(v) => Some(v),
            None => pull(self.had())?,
        };
        if v.is_some() {
            self.count += 1;
        }
        Ok(v)
    }
}

/// What the map exports (GeoJSON, KML) draw: the estimate's track and the
/// GPS fixes, the rejected ones marked.
#[derive(Debug, Clone, Copy)]
pub struct MapExport<'a> {
    /// The estimate's rows, in time order.
    pub rows: &'a [crate::trajectory::StateRow],
    /// The log's GPS fixes.
    pub gps: &'a [crate::log::GpsFix],
    /// Indices into `gps` of the fixes the filter rejected.
    pub rejected: &'a std::collections::BTreeSet<usize>,
    /// The document's name (the log's path).
    pub name: &'a str,
}

/// Reads a whole text file; a missing file is [`Error::MissingFile`].
pub fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            Error::MissingFile { path: path.into() }
        } else {
            Error::io(path, e)
        }
    })
}

/// Parses TOML text into `T` and validates it; errors are
/// [`Error::BadConfig`] naming `path` (and the key or field).
pub fn parse_toml<T: serde::de::DeserializeOwned>(
    text: &str,
    path: &Path,
    validate: impl FnOnce(&T) -> std::result::Result<(), String>,
) -> Result<T> {
    let v: T = toml::from_str(text).map_err(|e| Error::BadConfig {
        path: path.into(),
        message: e.to_string(),
    })?;
    validate(&v).map_err(|message| Error::BadConfig {
        path: path.into(),
        message,
    })?;
    Ok(v)
}

/// Opens a CSV file with a header row, cells trimmed; a missing file is
/// [`Error::MissingFile`].
pub fn open_csv(path: &Path) -> Result<::csv::Reader<std::fs::File>> {
    ::csv::ReaderBuilder::new()
        .trim(::csv::Trim::All)
        .from_path(path)
        .map_err(|e| csv_open_error(path, e))
}

/// The error of opening CSV file `path` with the csv crate: a missing file
/// is [`Error::MissingFile`], another I/O failure [`Error::Io`], anything
/// else (the crate reads no data on open) [`Error::BadLog`].
pub fn csv_open_error(path: &Path, e: ::csv::Error) -> Error {
    match e.into_kind() {
        ::csv::ErrorKind::Io(io) if io.kind() == std::io::ErrorKind::NotFound => {
            Error::MissingFile { path: path.into() }
        }
        ::csv::ErrorKind::Io(io) => Error::io(path, io),
        other => Error::BadLog {
            path: path.into(),
            message: format!("{other:?}"),
        },
    }
}

/// The header row of a CSV opened with [`open_csv`]; an unreadable header is
/// a [`Error::BadRow`] at line 1.
pub fn csv_header(
    rdr: &mut ::csv::Reader<std::fs::File>,
    path: &Path,
) -> Result<::csv::StringRecord> {
    rdr.headers().cloned().map_err(|e| Error::BadRow {
        path: path.into(),
        line: 1,
        message: e.to_string(),
    })
}

/// Options that govern how strictly a log is read.
#[derive(Debug, Clone, Default)]
pub struct ReadOptions {
    /// Skip (and count) rows or messages that do not parse instead of failing.
    pub skip_bad_rows: bool,
    /// Column and topic mapping (`--mapping FILE`).
    pub mapping: mapping::Mapping,
    /// Refuse an NMEA file at its first failed or checksum-less GGA/RMC
    /// sentence, and a VBO file at its first bad row, instead of skipping
    /// it with a warning (`--strict-nmea`).
    pub strict_nmea: bool,
}

/// Reads a log: a directory of CSV files (SPEC section 2) or one `.mcap`
/// file (SPEC section 3).
pub fn read_log(path: &Path, opts: &ReadOptions) -> Result<Log> {
    read_log_as(path, opts)
}

/// [`read_log`] with the IMU samples kept as `I`s: the fuse path reads a
/// log whose IMU needs no turning or moving as [`crate::log::ImuLean`]s,
/// under half the memory of [`crate::log::ImuSample`]s.
pub fn read_log_as<I: crate::log::ImuReading>(path: &Path, opts: &ReadOptions) -> Result<Log<I>> {
    if path.is_dir() {
        csv::read_log_dir_as(path, opts)
    } else if path.is_file() {
        if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
        {
            mcap::read_log_as(path, opts)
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
