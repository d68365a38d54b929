//! CSV log directories (SPEC section 2): one file per stream, and the
//! reference (`--truth`) CSV.
//!
//! Reading ([`read_log_dir`], [`read_truth_csv`]) is used by every command
//! that takes a log or a reference; writing ([`write_log_dir`]) by `simulate`.
//! Reading is header-driven (SPEC section 2 gives the column rules and the
//! mapping): every problem is an [`Error`] naming the file, the line and the
//! column; with `skip_bad_rows` a bad row is skipped and counted in
//! [`Log::bad_rows`] and [`Log::warnings`]. Exact repeats of a timestamp and
//! the overlap of the streams are handled by [`crate::io::checks::finish_log`].
//!
//! The header is read by the csv crate, the data records by [`records`]: a
//! fast path for plain lines that gives exactly what the csv crate gives
//! (same cells, same line numbers, same errors; `fast_path_tests` compares
//! both), csv-core for a record holding a `"`.
//!
//! Modules by job: [`records`] (record reader, rows), [`decimal`] (cell
//! parser), [`parse`] (per-stream row parsers), [`by_row`] (a row at a
//! time, for the streaming pass), [`write`] (writing a log directory).
use std::fmt::Write as _;
use std::fs::File;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::io::mapping::{canonical, Mapping, Quantity};
use crate::io::output::write_atomic;
use crate::io::ReadOptions;
use crate::log::{
    stream, GpsFix, ImuReading, ImuSample, Log, RefSample, RoadSample, SteerAngle, SteeringSample,
    WheelSample, WheelUnit,
};

mod by_row;
mod decimal;
#[cfg(test)]
mod fast_path_tests;
mod parse;
mod records;
mod write;

use by_row::*;
pub use by_row::{
    open_gps_stream, open_imu_stream, open_log_streams, open_truth_stream, CsvStream, LogStreams,
};
use decimal::*;
use parse::*;
use records::*;
pub use write::write_log_dir;

const DEG: f64 = std::f64::consts::PI / 180.0;

/// A canonical column resolved against a file's header: value = raw · scale + offset.
#[derive(Debug, Clone, Copy)]
struct Col {
    idx: usize,
    scale: f64,
    offset: f64,
}

/// What is known about an open CSV file: its path, stream and header.
struct Info {
    path: PathBuf,
    stream: &'static str,
    /// Trimmed header names.
    headers: Vec<String>,
}

/// An open CSV file (or in-memory bytes) whose header has been read.
struct CsvInput {
    info: Info,
    records: Engine,
    /// Size of the input in bytes (0 if unknown): a capacity hint only.
    size: u64,
}

/// The rows a file gave, and the rows it skipped.
struct Rows<T> {
    items: Vec<T>,
    /// Rows skipped (only with `skip_bad_rows`).
    bad: u64,
    /// The first skipped row's error, for the warning.
    first_bad: Option<String>,
}

fn csv_error(path: &Path, e: ::csv::Error) -> Error {
    let line = e.position().map(|p| p.line()).unwrap_or(0);
    let message = e.to_string();
    match e.into_kind() {
        ::csv::ErrorKind::Io(io) => Error::io(path, io),
        _ => Error::BadRow {
            path: path.into(),
            line,
            message,
        },
    }
}

/// The error of a file without (good) data rows.
fn no_rows(path: &Path, first_bad: Option<String>) -> Error {
    match first_bad {
        Some(first) => Error::BadLog {
            path: path.into(),
            message: format!("every data row is bad (first: {first})"),
        },
        None => Error::Empty { path: path.into() },
    }
}

/// The csv reader configuration of every CSV file read.
fn csv_builder() -> ::csv::ReaderBuilder {
    let mut b = ::csv::ReaderBuilder::new();
    b.has_headers(true)
        .flexible(true)
        // Cells are trimmed in `Row::cell`: `Trim::All` builds a new
        // record per row (an allocation and a copy per IMU sample).
        .trim(::csv::Trim::Headers)
        .comment(Some(b'#'))
        .buffer_capacity(BUFFER);
    b
}

impl Info {
    /// The header `raw` (as csv read and trimmed it) of file `path`;
    /// an empty header or a name given twice is an error.
    fn of_header(raw: &::csv::ByteRecord, path: &Path, stream: &'static str) -> Result<Info> {
        if raw.is_empty() || raw.iter().all(|h| h.is_empty()) {
            return Err(Error::Empty { path: path.into() });
        }
        let mut headers: Vec<String> = Vec::with_capacity(raw.len());
        for h in raw.iter() {
            let h = String::from_utf8_lossy(h).into_owned();
            if !h.is_empty() && headers.iter().any(|o| o.eq_ignore_ascii_case(&h)) {
                return Err(Error::BadRow {
                    path: path.into(),
                    line: 1,
                    message: format!("column `{h}` appears twice in the header"),
                });
            }
            headers.push(h);
        }
        Ok(Info {
            path: path.into(),
            stream,
            headers,
        })
    }

    fn index(&self, name: &str) -> Option<usize> {
        self.headers
            .iter()
            .position(|h| h.eq_ignore_ascii_case(name))
    }
}

/// One data row being parsed: cell `i` is `data[cells[i].0..cells[i].1]`.
struct Row<'a> {
    data: &'a [u8],
    cells: &'a [(usize, usize)],
    line: u64,
    info: &'a Info,
}

/// 2), then applies [`crate::io::checks::finish_log`].
pub fn read_log_dir(dir: &Path, opts: &ReadOptions) -> Result<Log> {
    read_log_dir_with(dir, opts, false)
}

/// [`read_log_dir`] with the IMU samples kept as `I`s (the fuse path's
/// [`crate::log::ImuLean`]): the same rows, checks, warnings and errors.
pub fn read_log_dir_as<I: ImuReading>(dir: &Path, opts: &ReadOptions) -> Result<Log<I>> {
    read_log_dir_with(dir, opts, false)
}

/// [`read_log_dir`] of a log `fuse` may refuse, for `inspect`: a required
/// file that is absent, or streams that do not overlap in time, are a
/// warning saying so instead of an error; what is there is read as
/// [`read_log_dir`] reads it.
pub fn read_log_dir_partial(dir: &Path, opts: &ReadOptions) -> Result<Log> {
    read_log_dir_with(dir, opts, true)
}

fn read_log_dir_with<I: ImuReading>(
    dir: &Path,
    opts: &ReadOptions,
    partial: bool,
) -> Result<Log<I>> {
    if !dir.is_dir() {
        return Err(Error::MissingFile { path: dir.into() });
    }
    let m = &opts.mapping;
    read_log_with(dir, opts, partial, None, |name, required| {
        let path = dir.join(m.file(name));
        if required || path.exists() {
            CsvInput::open(&path, name).map(Some)
        } else {
            Ok(None)
        }
    })
}

/// How a stream read apart from its log went: its checks as
/// [`crate::io::checks::finish_log_apart`] takes them, and the rows
/// skipped (with `skip_bad_rows`) with the first one's error.
#[derive(Debug, Clone)]
pub struct ReadApart {
    pub checks: crate::io::checks::StreamApart,
    pub bad: u64,
    pub first_bad: Option<String>,
}

impl ReadApart {
    /// How the reading of `rows` went, its stamps spanning `span`.
    pub fn of<T: Copy>(rows: &CsvStream<T>, span: Option<(f64, f64)>) -> Self {
        ReadApart {
            checks: crate::io::checks::StreamApart {
                duplicates: rows.duplicates(),
                span,
            },
            bad: rows.bad(),
            first_bad: rows.first_bad().map(str::to_string),
        }
    }
}

/// The streams of a log read apart from it: its IMU's ([`open_imu_stream`])
/// and perhaps its reference's ([`open_truth_stream`]).
#[derive(Debug, Clone)]
pub struct Apart {
    pub imu: ReadApart,
    pub truth: Option<ReadApart>,
}

/// [`read_log_dir_as`] of a log whose IMU stream (and perhaps its
/// reference) was read apart, a row at a time: its other streams read,
/// and the log's warnings, repeats and checks as [`read_log_dir_as`] gives
/// them, those of the streams apart taken from `apart`; `log.imu` (and
/// `log.truth`) stays empty.
pub fn read_log_dir_apart<I: ImuReading>(
    dir: &Path,
    opts: &ReadOptions,
    apart: &Apart,
) -> Result<Log<I>> {
    let m = &opts.mapping;
    read_log_with(dir, opts, false, Some(apart), |name, required| {
        let path = dir.join(m.file(name));
        if required || path.exists() {
            CsvInput::open(&path, name).map(Some)
        } else {
            Ok(None)
        }
    })
}

/// Reads a log from in-memory CSV files, exactly as [`read_log_dir`] reads
/// a directory holding them: `files` are (file name, contents) pairs, the
/// names as the mapping gives them (`imu.csv`, ...); `dir` only names the
/// log in messages. For fuzzing and tests; nothing touches the disk.
pub fn read_log_from_bytes(dir: &Path, files: &[(&str, &[u8])], opts: &ReadOptions) -> Result<Log> {
    read_log_from_bytes_with(dir, files, opts, CsvInput::from_reader)
}

/// A reader of CSV text: [`CsvInput::from_reader`] (or, in tests, its reference).
type FromReader = fn(Box<dyn Read>, u64, &Path, &'static str) -> Result<CsvInput>;

/// [`read_log_from_bytes`] opening the files with `from_reader`.
fn read_log_from_bytes_with(
    dir: &Path,
    files: &[(&str, &[u8])],
    opts: &ReadOptions,
    from_reader: FromReader,
) -> Result<Log> {
    let m = &opts.mapping;
    read_log_with(dir, opts, false, None, |name, required| {
        let file = m.file(name);
        let path = dir.join(&file);
        match files.iter().find(|(n, _)| *n == file) {
            Some((_, bytes)) => {
                let owned: Box<dyn Read> = Box::new(std::io::Cursor::new(bytes.to_vec()));
                from_reader(owned, bytes.len() as u64, &path, name).map(Some)
            }
            None if required => Err(Error::MissingFile { path }),
            None => Ok(None),
        }
    })
}

/// The error of a log directory without the file of a required stream
/// (`path`: where it was looked for): what the stream is for and which
/// files may be absent.
pub(super) fn required_file(dir: &Path, path: &Path, stream: &str) -> Error {
    let why = match stream {
        stream::IMU => "the IMU's yaw rate and lateral acceleration drive both filters",
        stream::WHEELS => "the wheel speeds give the dynamics UKF its vx (eq. 3.5)",
        _ => "this reading of the log needs it",
    };
    let file = path.file_name().map_or(path.display().to_string(), |f| {
        f.to_string_lossy().into_owned()
    });
    Error::BadLog {
        path: dir.into(),
        message: format!(
            "no {file}: it is required ({why}); steering.csv, gps.csv, road.csv and \
             truth.csv may be absent. A file under another name: `file = \"…\"` in its \
             stream's table of a --mapping file (docs/mapping.md)"
        ),
    }
}

/// The body of [`read_log_dir`]: `open(stream, required)` gives the
/// stream's input, None for an optional stream that is absent.
fn read_log_with<I: ImuReading>(
    dir: &Path,
    opts: &ReadOptions,
    partial: bool,
    apart: Option<&Apart>,
    open_input: impl Fn(&'static str, bool) -> Result<Option<CsvInput>>,
) -> Result<Log<I>> {
    let m = &opts.mapping;
    let skip = opts.skip_bad_rows;
    let mut log = Log {
        source: dir.display().to_string(),
        ..Log::default()
    };
    let open = |name: &'static str| -> Result<CsvInput> {
        open_input(name, true)
            .map_err(|e| match e {
                Error::MissingFile { path } => required_file(dir, &path, name),
                e => e,
            })?
            .ok_or_else(|| required_file(dir, &dir.join(m.file(name)), name))
    };
    let open_optional = |name: &'static str| open_input(name, false);
    // A required file: an error, or (partial) absent with a warning.
    let mut missing = Vec::new();
    let mut open_required = |name: &'static str| -> Result<Option<CsvInput>> {
        if !partial {
            return open(name).map(Some);
        }
        let input = open_input(name, false)?;
        if input.is_none() {
            missing.push(format!(
                "no {}: fuse needs it (a required stream)",
                m.file(name)
            ));
        }
        Ok(input)
    };

    let imu = match apart {
        Some(_) => None,
        None => open_required(stream::IMU)?,
    };
    let wheels = open_required(stream::WHEELS)?;
    log.warnings.append(&mut missing);
    if let Some(input) = imu {
        let rows = read_imu(input, m, skip)?;
        note_bad(&mut log, stream::IMU, &m.file(stream::IMU), &rows);
        log.imu = rows.items;
    }
    if let Some(a) = apart.map(|a| &a.imu) {
        let file = m.file(stream::IMU);
        note_bad_count(&mut log, stream::IMU, &file, a.bad, a.first_bad.as_deref());
    }

    let mut warnings = Vec::new();
    if let Some(input) = wheels {
        let (unit, rows) = read_wheels(input, m, skip, &mut warnings)?;
        note_bad(&mut log, stream::WHEELS, &m.file(stream::WHEELS), &rows);
        log.wheel_unit = unit;
        log.wheels = rows.items;
    }

    // Without steering the estimator runs without the tyre model and says
    // so (estimator::no_steering).
    if let Some(input) = open_optional(stream::STEERING)? {
        let rows = read_steering(input, m, skip, &mut warnings)?;
        note_bad(&mut log, stream::STEERING, &m.file(stream::STEERING), &rows);
        log.steering = rows.items;
    }
    log.warnings.append(&mut warnings);

    match open_optional(stream::GPS)? {
        Some(input) => {
            let rows = read_gps(input, m, skip)?;
            note_bad(&mut log, stream::GPS, &m.file(stream::GPS), &rows);
            log.gps = rows.items;
        }
        None => log.warnings.push(format!(
            "no {}: no GPS fixes, dead reckoning only",
            m.file(stream::GPS)
        )),
    }
    if let Some(input) = open_optional(stream::ROAD)? {
        let rows = read_road(input, m, skip)?;
        note_bad(&mut log, stream::ROAD, &m.file(stream::ROAD), &rows);
        log.road = rows.items;
    }
    let truth_apart = apart.and_then(|a| a.truth.as_ref());
    if let Some(a) = truth_apart {
        let file = m.file(stream::TRUTH);
        note_bad_count(
            &mut log,
            stream::TRUTH,
            &file,
            a.bad,
            a.first_bad.as_deref(),
        );
    } else if let Some(input) = open_optional(stream::TRUTH)? {
        let rows = read_truth(input, m, skip)?;
        note_bad(&mut log, stream::TRUTH, &m.file(stream::TRUTH), &rows);
        log.truth = rows.items;
    }
    let imu_checks = apart.map(|a| &a.imu.checks);
    let truth_checks = truth_apart.map(|a| &a.checks);
    crate::io::checks::finish_log_apart(&mut log, dir, !partial, imu_checks, truth_checks)?;
    Ok(log)
}

/// Reads a reference CSV (SPEC section 2: `t, lat, lon` and optional `alt,
/// vx, vy, yaw, yaw_rate`; `yaw` degrees ENU counter-clockwise from east,
/// `vx, vy` body m/s, `yaw_rate` rad/s), with the mapping's `truth` stream
/// for other headers and units.
///
/// Strict: any bad row is an error (file, line, column). Exact repeats of a
/// timestamp are dropped, keeping the first.
pub fn read_truth_csv(path: &Path, mapping: &Mapping) -> Result<Vec<RefSample>> {
    let mut items = read_truth(CsvInput::open(path, stream::TRUTH)?, mapping, false)?.items;
    items.dedup_by(|b, a| a.t == b.t);
    Ok(items)
}

/// [`read_truth_csv`] on in-memory CSV text; `path` only names it in
/// messages. For fuzzing and tests.
pub fn read_truth_csv_from_bytes(
    bytes: &[u8],
    path: &Path,
    mapping: &Mapping,
) -> Result<Vec<RefSample>> {
    let owned: Box<dyn Read> = Box::new(std::io::Cursor::new(bytes.to_vec()));
    let input = CsvInput::from_reader(owned, bytes.len() as u64, path, stream::TRUTH)?;
    let mut items = read_truth(input, mapping, false)?.items;
    items.dedup_by(|b, a| a.t == b.t);
    Ok(items)
}
