//! CSV log directories (SPEC section 2): one file per stream, and the
//! reference (`--truth`) CSV.
//!
//! Reading ([`read_log_dir`], [`read_truth_csv`]) is used by every command
//! that takes a log or a reference; writing ([`write_log_dir`]) by `simulate`.
//!
//! Reading is header-driven: column order is free, unknown columns are
//! ignored, headers and cells are trimmed, header names match
//! case-insensitively, lines starting with `#` are comments. A column is
//! found, in this order, (1) under the header the mapping file gives it
//! (with its scale and offset), (2) under its SPEC name, (3) for a radian
//! column under `NAME_deg` (degrees, or deg/s for a rate), for a column the
//! SPEC keeps in degrees (lat, lon, course, yaw) under `NAME_rad`.
//!
//! Files of a log directory (names can be changed by the mapping):
//! `imu.csv`, `wheels.csv` and `steering.csv` are required (the estimator
//! needs all three); `gps.csv` may be absent (dead reckoning only; a warning
//! says so); `road.csv` and `truth.csv` are optional. A file that exists
//! must have data rows.
//!
//! Cells are parsed from bytes without allocating (`csv::ByteRecord`): a
//! 360 000-row IMU file parses in well under a second in release. Every
//! problem is an [`Error`] naming the file, the line and the column: a
//! missing file or column, a cell that is empty (required column), not a
//! number, NaN or infinite, or out of range (latitude, longitude,
//! accuracy), a row with the wrong number of fields, a file without data
//! rows, time going backwards. With `skip_bad_rows` a bad row (including
//! one whose time goes backwards) is skipped and counted in
//! [`Log::bad_rows`] and [`Log::warnings`]. Exact repeats of a timestamp and
//! the overlap of the streams are handled by [`crate::io::checks::finish_log`].
use std::fmt::Write as _;
use std::fs::File;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::io::mapping::{canonical, Mapping, Quantity};
use crate::io::output::write_atomic;
use crate::io::ReadOptions;
use crate::log::{
    stream, GpsFix, ImuSample, Log, RefSample, RoadSample, SteerAngle, SteeringSample, WheelSample,
    WheelUnit,
};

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
    reader: ::csv::Reader<Box<dyn Read>>,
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

impl CsvInput {
    /// Opens `path` and reads its header.
    fn open(path: &Path, stream: &'static str) -> Result<Self> {
        let file = File::open(path).map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                Error::MissingFile { path: path.into() }
            } else {
                Error::io(path, e)
            }
        })?;
        let size = file.metadata().map(|m| m.len()).unwrap_or(0);
        Self::from_reader(Box::new(file), size, path, stream)
    }

    /// Reads the header of CSV text coming from `input`; `path` names it in errors.
    fn from_reader(
        input: Box<dyn Read>,
        size: u64,
        path: &Path,
        stream: &'static str,
    ) -> Result<Self> {
        let mut reader = ::csv::ReaderBuilder::new()
            .has_headers(true)
            .flexible(true)
            // Cells are trimmed in `Row::cell`: `Trim::All` builds a new
            // record per row (an allocation and a copy per IMU sample).
            .trim(::csv::Trim::Headers)
            .comment(Some(b'#'))
            .buffer_capacity(1 << 16)
            .from_reader(input);
        let raw = reader
            .byte_headers()
            .map_err(|e| csv_error(path, e))?
            .clone();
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
        Ok(CsvInput {
            info: Info {
                path: path.into(),
                stream,
                headers,
            },
            reader,
            size,
        })
    }

    /// Finds canonical column `column`; Ok(None) when it is absent and not mapped.
    fn find(&self, mapping: &Mapping, column: &str) -> Result<Option<Col>> {
        let info = &self.info;
        if let Some(spec) = mapping.mapped_column(info.stream, column) {
            return match info.index(&spec.name) {
                Some(idx) => Ok(Some(Col {
                    idx,
                    scale: spec.scale,
                    offset: spec.offset,
                })),
                None => Err(Error::MissingColumn {
                    path: info.path.clone(),
                    column: format!("{}` (the mapping's name for `{column}", spec.name),
                }),
            };
        }
        let plain = |idx| Col {
            idx,
            scale: 1.0,
            offset: 0.0,
        };
        if let Some(idx) = info.index(column) {
            return Ok(Some(plain(idx)));
        }
        let Some(canon) = canonical(info.stream, column) else {
            return Ok(None);
        };
        let alt = match canon.quantity {
            Quantity::Angle | Quantity::AngularRate if canon.factor == 1.0 => {
                [format!("{column}_deg"), format!("{column}_deg_s")]
                    .into_iter()
                    .find_map(|n| info.index(&n))
                    .map(|idx| Col {
                        idx,
                        scale: DEG,
                        offset: 0.0,
                    })
            }
            Quantity::Angle => info.index(&format!("{column}_rad")).map(|idx| Col {
                idx,
                scale: 1.0 / DEG,
                offset: 0.0,
            }),
            _ => None,
        };
        Ok(alt)
    }

    /// Finds a column the stream cannot do without.
    fn require(&self, mapping: &Mapping, column: &str) -> Result<Col> {
        self.find(mapping, column)?
            .ok_or_else(|| Error::MissingColumn {
                path: self.info.path.clone(),
                column: column.to_string(),
            })
    }

    /// Reads the next data row that parses (skipping bad ones with
    /// `skip_bad_rows`, counted in `bad`), checking the field count and that
    /// time (`time_of` of a parsed row) does not go below `previous`; None
    /// at the end of the file. The one row step of [`CsvInput::rows`] and
    /// [`CsvStream`].
    #[allow(clippy::too_many_arguments)]
    fn next_item<T>(
        &mut self,
        rec: &mut ::csv::ByteRecord,
        skip_bad_rows: bool,
        parse: &mut impl FnMut(&Row) -> Result<T>,
        time_of: &impl Fn(&T) -> f64,
        previous: &mut f64,
        bad: &mut u64,
        first_bad: &mut Option<String>,
    ) -> Result<Option<T>> {
        let info = &self.info;
        let n = info.headers.len();
        while self
            .reader
            .read_byte_record(rec)
            .map_err(|e| csv_error(&info.path, e))?
        {
            let line = rec.position().map(|p| p.line()).unwrap_or(0);
            let result = if rec.len() != n {
                Err(Error::BadRow {
                    path: info.path.clone(),
                    line,
                    message: format!("{} fields, but the header has {n}", rec.len()),
                })
            } else {
                parse(&Row { rec, line, info }).and_then(|v| {
                    let t = time_of(&v);
                    if t < *previous {
                        Err(Error::TimeBackwards {
                            path: info.path.clone(),
                            line,
                            previous: *previous,
                            t,
                        })
                    } else {
                        Ok(v)
                    }
                })
            };
            match result {
                Ok(v) => {
                    *previous = time_of(&v);
                    return Ok(Some(v));
                }
                Err(e) if skip_bad_rows => {
                    *bad += 1;
                    if first_bad.is_none() {
                        *first_bad = Some(e.to_string());
                    }
                }
                Err(e) => return Err(e),
            }
        }
        Ok(None)
    }

    /// Reads every data row with `parse`, checking the field count and that
    /// time (`time_of` of a parsed row) does not go backwards.
    fn rows<T>(
        mut self,
        skip_bad_rows: bool,
        mut parse: impl FnMut(&Row) -> Result<T>,
        time_of: impl Fn(&T) -> f64,
    ) -> Result<Rows<T>> {
        let size = self.size;
        let mut out = Rows {
            items: Vec::with_capacity((size / 48).min(1 << 24) as usize),
            bad: 0,
            first_bad: None,
        };
        let mut rec = ::csv::ByteRecord::new();
        let mut previous = f64::NEG_INFINITY;
        while let Some(v) = self.next_item(
            &mut rec,
            skip_bad_rows,
            &mut parse,
            &time_of,
            &mut previous,
            &mut out.bad,
            &mut out.first_bad,
        )? {
            out.items.push(v);
        }
        if out.items.is_empty() {
            return Err(no_rows(&self.info.path, out.first_bad));
        }
        Ok(out)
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

/// A row parser of one stream.
type Parser<T> = Box<dyn FnMut(&Row) -> Result<T>>;

/// One CSV stream read a row at a time (for the streaming `fuse` path):
/// the same header-driven parsing, units, mapping, `skip_bad_rows` and
/// errors as [`read_log_dir`], and of [`crate::io::checks::finish_log`] the
/// local checks: exact repeats of the previous kept stamp are dropped and
/// counted ([`CsvStream::duplicates`]). A file without good rows is the
/// same error as in [`read_log_dir`], raised at its end.
pub struct CsvStream<T> {
    input: CsvInput,
    parse: Parser<T>,
    time_of: fn(&T) -> f64,
    skip: bool,
    rec: ::csv::ByteRecord,
    previous: f64,
    /// Rows skipped (with `skip_bad_rows`).
    pub bad: u64,
    first_bad: Option<String>,
    /// Exact repeats of the previous stamp dropped.
    pub duplicates: u64,
    /// Samples given out.
    pub count: u64,
    peeked: Option<T>,
    done: bool,
}

impl<T: Copy> CsvStream<T> {
    fn new(input: CsvInput, parse: Parser<T>, time_of: fn(&T) -> f64, skip: bool) -> Self {
        CsvStream {
            input,
            parse,
            time_of,
            skip,
            rec: ::csv::ByteRecord::new(),
            previous: f64::NEG_INFINITY,
            bad: 0,
            first_bad: None,
            duplicates: 0,
            count: 0,
            peeked: None,
            done: false,
        }
    }

    fn read(&mut self) -> Result<Option<T>> {
        if self.done {
            return Ok(None);
        }
        loop {
            let last = self.previous;
            let had = self.count > 0 || self.peeked.is_some();
            let item = self.input.next_item(
                &mut self.rec,
                self.skip,
                &mut self.parse,
                &self.time_of,
                &mut self.previous,
                &mut self.bad,
                &mut self.first_bad,
            )?;
            match item {
                Some(v) if had && (self.time_of)(&v) == last => self.duplicates += 1,
                Some(v) => return Ok(Some(v)),
                None => {
                    self.done = true;
                    if !had {
                        return Err(no_rows(&self.input.info.path, self.first_bad.take()));
                    }
                    return Ok(None);
                }
            }
        }
    }

    /// The next sample without taking it.
    pub fn peek(&mut self) -> Result<Option<&T>> {
        if self.peeked.is_none() {
            self.peeked = self.read()?;
        }
        Ok(self.peeked.as_ref())
    }

    /// Takes the next sample.
    #[allow(clippy::should_implement_trait)]
    pub fn next(&mut self) -> Result<Option<T>> {
        let v = match self.peeked.take() {
            Some(v) => Some(v),
            None => self.read()?,
        };
        if v.is_some() {
            self.count += 1;
        }
        Ok(v)
    }

    /// The skipped-row warning of this stream (as [`read_log_dir`] gives it), if any.
    pub fn bad_row_warning(&self, file: &str) -> Option<String> {
        (self.bad > 0).then(|| {
            format!(
                "{file}: skipped {} bad row(s) (first: {})",
                self.bad,
                self.first_bad.as_deref().unwrap_or("?")
            )
        })
    }
}

/// The streams of a CSV log directory, opened for reading a row at a time.
pub struct LogStreams {
    pub imu: CsvStream<ImuSample>,
    pub wheel_unit: WheelUnit,
    pub wheels: CsvStream<WheelSample>,
    pub steering: CsvStream<SteeringSample>,
    pub gps: Option<CsvStream<GpsFix>>,
    pub road: Option<CsvStream<RoadSample>>,
    pub truth: Option<CsvStream<RefSample>>,
    /// Warnings of the headers (both unit columns, ...), in [`read_log_dir`]'s order.
    pub header_warnings: Vec<String>,
}

/// Opens the streams of a CSV log directory (headers read and checked, no
/// data row yet), as [`read_log_dir`] would read them.
pub fn open_log_streams(dir: &Path, opts: &ReadOptions) -> Result<LogStreams> {
    if !dir.is_dir() {
        return Err(Error::MissingFile { path: dir.into() });
    }
    let m = &opts.mapping;
    let skip = opts.skip_bad_rows;
    let open = |name: &'static str, required: bool| -> Result<Option<CsvInput>> {
        let path = dir.join(m.file(name));
        if required || path.exists() {
            CsvInput::open(&path, name).map(Some)
        } else {
            Ok(None)
        }
    };
    let need = |name: &'static str| -> Result<CsvInput> {
        open(name, true)?.ok_or_else(|| Error::MissingFile {
            path: dir.join(m.file(name)),
        })
    };
    let input = need(stream::IMU)?;
    let p = imu_parser(&input, m)?;
    let imu = CsvStream::new(input, Box::new(p), |s: &ImuSample| s.t, skip);
    let mut header_warnings = Vec::new();
    let input = need(stream::WHEELS)?;
    let (wheel_unit, p) = wheels_parser(&input, m, &mut header_warnings)?;
    let wheels = CsvStream::new(input, Box::new(p), |s: &WheelSample| s.t, skip);
    let input = need(stream::STEERING)?;
    let p = steering_parser(&input, m, &mut header_warnings)?;
    let steering = CsvStream::new(input, p, |s: &SteeringSample| s.t, skip);
    let gps = match open(stream::GPS, false)? {
        Some(input) => {
            let p = gps_parser(&input, m)?;
            Some(CsvStream::new(input, Box::new(p), |s: &GpsFix| s.t, skip))
        }
        None => None,
    };
    let road = match open(stream::ROAD, false)? {
        Some(input) => {
            let p = road_parser(&input, m)?;
            Some(CsvStream::new(
                input,
                Box::new(p),
                |s: &RoadSample| s.t,
                skip,
            ))
        }
        None => None,
    };
    let truth = match open(stream::TRUTH, false)? {
        Some(input) => {
            let p = truth_parser(&input, m)?;
            Some(CsvStream::new(
                input,
                Box::new(p),
                |s: &RefSample| s.t,
                skip,
            ))
        }
        None => None,
    };
    Ok(LogStreams {
        imu,
        wheel_unit,
        wheels,
        steering,
        gps,
        road,
        truth,
        header_warnings,
    })
}

/// Opens only the GPS stream of a CSV log directory (None when absent).
pub fn open_gps_stream(dir: &Path, opts: &ReadOptions) -> Result<Option<CsvStream<GpsFix>>> {
    let m = &opts.mapping;
    let path = dir.join(m.file(stream::GPS));
    if !path.exists() {
        return Ok(None);
    }
    let input = CsvInput::open(&path, stream::GPS)?;
    let p = gps_parser(&input, m)?;
    Ok(Some(CsvStream::new(
        input,
        Box::new(p),
        |s: &GpsFix| s.t,
        opts.skip_bad_rows,
    )))
}

impl Info {
    fn index(&self, name: &str) -> Option<usize> {
        self.headers
            .iter()
            .position(|h| h.eq_ignore_ascii_case(name))
    }
}

/// Powers of ten that are exact in an f64 (10²² < 2⁵³·2²²).
const EXACT_POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// The common case of a cell, `[+-]digits[.digits]` with at most 15
/// significant digits, parsed without going through `str` (Clinger's fast
/// path: the digits m < 10¹⁵ < 2⁵³ and 10^k, k ≤ 22, are exact doubles, so
/// the one IEEE division m / 10^k is the correctly rounded value, the same
/// as `str::parse` gives). None for anything else (exponents, more digits,
/// `inf`, bad text): the caller then takes the standard parser, which also
/// words the error. A third of the forward run's CSV time went to UTF-8
/// checks and the general parser before.
fn parse_decimal(b: &[u8]) -> Option<f64> {
    let (neg, digits) = match b.first()? {
        b'-' => (true, &b[1..]),
        b'+' => (false, &b[1..]),
        _ => (false, b),
    };
    let mut m: u64 = 0;
    let mut significant = 0usize;
    let mut any_digit = false;
    let mut frac: Option<usize> = None;
    for &c in digits {
        match c {
            b'0'..=b'9' => {
                any_digit = true;
                if m != 0 || c != b'0' {
                    significant += 1;
                    if significant > 15 {
                        return None;
                    }
                }
                m = m * 10 + u64::from(c - b'0');
                if let Some(f) = frac.as_mut() {
                    *f += 1;
                }
            }
            b'.' if frac.is_none() => frac = Some(0),
            _ => return None,
        }
    }
    let k = frac.unwrap_or(0);
    if !any_digit || k >= EXACT_POW10.len() {
        return None;
    }
    let v = m as f64 / EXACT_POW10[k];
    Some(if neg { -v } else { v })
}

/// One data row being parsed.
struct Row<'a> {
    rec: &'a ::csv::ByteRecord,
    line: u64,
    info: &'a Info,
}

impl Row<'_> {
    fn bad(&self, col: Col, message: String) -> Error {
        Error::BadCell {
            path: self.info.path.clone(),
            line: self.line,
            column: self.info.headers[col.idx].clone(),
            message,
        }
    }

    /// The cell of `col`, converted; None when the cell is empty.
    fn cell(&self, col: Col) -> Result<Option<f64>> {
        let raw = self.rec.get(col.idx).unwrap_or(b"").trim_ascii();
        if raw.is_empty() {
            return Ok(None);
        }
        let v = match parse_decimal(raw) {
            Some(v) => v,
            None => {
                let text = std::str::from_utf8(raw)
                    .map_err(|_| self.bad(col, "not valid UTF-8".into()))?;
                let v: f64 = text
                    .parse()
                    .map_err(|_| self.bad(col, format!("`{text}` is not a number")))?;
                if !v.is_finite() {
                    return Err(self.bad(col, format!("`{text}` is not a finite number")));
                }
                v
            }
        };
        Ok(Some(v * col.scale + col.offset))
    }

    /// A required cell.
    fn get(&self, col: Col) -> Result<f64> {
        self.cell(col)?
            .ok_or_else(|| self.bad(col, "empty cell".into()))
    }

    /// An optional cell: None when the column is absent or the cell empty.
    fn opt(&self, col: Option<Col>) -> Result<Option<f64>> {
        col.map_or(Ok(None), |c| self.cell(c))
    }

    /// A required cell whose value must lie in `[lo, hi]`.
    fn get_in(&self, col: Col, lo: f64, hi: f64, what: &str) -> Result<f64> {
        let v = self.get(col)?;
        if !(lo..=hi).contains(&v) {
            return Err(self.bad(col, format!("{what} {v} outside [{lo}, {hi}]")));
        }
        Ok(v)
    }
}

/// Adds the skipped-row count of a stream to the log.
fn note_bad<T>(log: &mut Log, name: &str, file: &str, rows: &Rows<T>) {
    if rows.bad > 0 {
        log.bad_rows.insert(name.to_string(), rows.bad);
        log.warnings.push(format!(
            "{file}: skipped {} bad row(s) (first: {})",
            rows.bad,
            rows.first_bad.as_deref().unwrap_or("?")
        ));
    }
}

fn read_imu(input: CsvInput, m: &Mapping, skip: bool) -> Result<Rows<ImuSample>> {
    let p = imu_parser(&input, m)?;
    input.rows(skip, p, |s| s.t)
}

fn imu_parser(
    input: &CsvInput,
    m: &Mapping,
) -> Result<impl FnMut(&Row) -> Result<ImuSample> + 'static> {
    let t = input.require(m, "t")?;
    let ay = input.require(m, "ay")?;
    let gz = input.require(m, "gz")?;
    let ax = input.find(m, "ax")?;
    let az = input.find(m, "az")?;
    let gx = input.find(m, "gx")?;
    let gy = input.find(m, "gy")?;
    Ok(move |r: &Row| {
        Ok(ImuSample {
            t: r.get(t)?,
            ax: r.opt(ax)?,
            ay: r.get(ay)?,
            az: r.opt(az)?,
            gx: r.opt(gx)?,
            gy: r.opt(gy)?,
            gz: r.get(gz)?,
        })
    })
}

const WHEEL_W: [&str; 4] = ["w_fl", "w_fr", "w_rl", "w_rr"];
const WHEEL_V: [&str; 4] = ["v_fl", "v_fr", "v_rl", "v_rr"];

fn all4(c: &[Option<Col>; 4]) -> Option<[Col; 4]> {
    Some([c[0]?, c[1]?, c[2]?, c[3]?])
}

fn find4(input: &CsvInput, m: &Mapping, names: [&str; 4]) -> Result<[Option<Col>; 4]> {
    Ok([
        input.find(m, names[0])?,
        input.find(m, names[1])?,
        input.find(m, names[2])?,
        input.find(m, names[3])?,
    ])
}

fn read_wheels(
    input: CsvInput,
    m: &Mapping,
    skip: bool,
    warnings: &mut Vec<String>,
) -> Result<(WheelUnit, Rows<WheelSample>)> {
    let (unit, p) = wheels_parser(&input, m, warnings)?;
    let rows = input.rows(skip, p, |s| s.t)?;
    Ok((unit, rows))
}

type WheelsParser = (WheelUnit, Box<dyn FnMut(&Row) -> Result<WheelSample>>);

fn wheels_parser(
    input: &CsvInput,
    m: &Mapping,
    warnings: &mut Vec<String>,
) -> Result<WheelsParser> {
    let t = input.require(m, "t")?;
    let w = find4(input, m, WHEEL_W)?;
    let v = find4(input, m, WHEEL_V)?;
    let (unit, cols) = match (all4(&w), all4(&v)) {
        (Some(w), v) => {
            if v.is_some() {
                warnings.push(format!(
                    "{}: both w_* and v_* columns; using w_* (rad/s)",
                    input.info.path.display()
                ));
            }
            (WheelUnit::AngularRadPerS, w)
        }
        (None, Some(v)) => (WheelUnit::LinearMPerS, v),
        (None, None) => {
            let nw = w.iter().flatten().count();
            let nv = v.iter().flatten().count();
            let column = if nw == 0 && nv == 0 {
                "w_fl, w_fr, w_rl, w_rr` (or `v_fl, v_fr, v_rl, v_rr".to_string()
            } else {
                let (set, names) = if nw >= nv {
                    (&w, WHEEL_W)
                } else {
                    (&v, WHEEL_V)
                };
                let i = set.iter().position(Option::is_none).unwrap_or(0);
                names[i].to_string()
            };
            return Err(Error::MissingColumn {
                path: input.info.path.clone(),
                column,
            });
        }
    };
    Ok((
        unit,
        Box::new(move |r: &Row| {
            Ok(WheelSample {
                t: r.get(t)?,
                speed: [
                    r.get(cols[0])?,
                    r.get(cols[1])?,
                    r.get(cols[2])?,
                    r.get(cols[3])?,
                ],
            })
        }),
    ))
}

fn read_steering(
    input: CsvInput,
    m: &Mapping,
    skip: bool,
    warnings: &mut Vec<String>,
) -> Result<Rows<SteeringSample>> {
    let p = steering_parser(&input, m, warnings)?;
    input.rows(skip, p, |s| s.t)
}

fn steering_parser(
    input: &CsvInput,
    m: &Mapping,
    warnings: &mut Vec<String>,
) -> Result<Parser<SteeringSample>> {
    let t = input.require(m, "t")?;
    let d = find4(input, m, ["d_fl", "d_fr", "d_rl", "d_rr"])?;
    let sw = input.find(m, "sw")?;
    match (d[0], d[1], sw) {
        (Some(fl), Some(fr), sw) => {
            if sw.is_some() {
                warnings.push(format!(
                    "{}: both d_* and sw columns; using the road-wheel angles d_*",
                    input.info.path.display()
                ));
            }
            let (rl, rr) = (d[2], d[3]);
            Ok(Box::new(move |r: &Row| {
                let rear = |c: Option<Col>| c.map_or(Ok(0.0), |c| r.get(c));
                Ok(SteeringSample {
                    t: r.get(t)?,
                    angle: SteerAngle::RoadWheels([r.get(fl)?, r.get(fr)?, rear(rl)?, rear(rr)?]),
                })
            }))
        }
        (_, _, Some(sw)) => Ok(Box::new(move |r: &Row| {
            Ok(SteeringSample {
                t: r.get(t)?,
                angle: SteerAngle::SteeringWheel(r.get(sw)?),
            })
        })),
        (fl, _, None) => Err(Error::MissingColumn {
            path: input.info.path.clone(),
            column: if fl.is_some() {
                "d_fr".into()
            } else if d[1].is_some() {
                "d_fl".into()
            } else {
                "d_fl, d_fr, d_rl, d_rr` (or `sw".into()
            },
        }),
    }
}

fn read_gps(input: CsvInput, m: &Mapping, skip: bool) -> Result<Rows<GpsFix>> {
    let p = gps_parser(&input, m)?;
    input.rows(skip, p, |s| s.t)
}

fn gps_parser(
    input: &CsvInput,
    m: &Mapping,
) -> Result<impl FnMut(&Row) -> Result<GpsFix> + 'static> {
    let t = input.require(m, "t")?;
    let lat = input.require(m, "lat")?;
    let lon = input.require(m, "lon")?;
    let alt = input.find(m, "alt")?;
    let course = input.find(m, "course")?;
    let speed = input.find(m, "speed")?;
    let hacc = input.find(m, "hacc")?;
    Ok(move |r: &Row| {
        let hacc = match (hacc, r.opt(hacc)?) {
            (Some(c), Some(h)) if h < 0.0 => {
                return Err(r.bad(c, format!("accuracy {h} is negative")))
            }
            (_, h) => h,
        };
        Ok(GpsFix {
            t: r.get(t)?,
            lat: r.get_in(lat, -90.0, 90.0, "latitude")?,
            lon: r.get_in(lon, -180.0, 180.0, "longitude")?,
            alt: r.opt(alt)?,
            course: r.opt(course)?,
            speed: r.opt(speed)?,
            hacc,
        })
    })
}

fn read_road(input: CsvInput, m: &Mapping, skip: bool) -> Result<Rows<RoadSample>> {
    let p = road_parser(&input, m)?;
    input.rows(skip, p, |s| s.t)
}

fn road_parser(
    input: &CsvInput,
    m: &Mapping,
) -> Result<impl FnMut(&Row) -> Result<RoadSample> + 'static> {
    let t = input.require(m, "t")?;
    let bank = input.require(m, "bank")?;
    let slope = input.require(m, "slope")?;
    Ok(move |r: &Row| {
        Ok(RoadSample {
            t: r.get(t)?,
            bank: r.get(bank)?,
            slope: r.get(slope)?,
        })
    })
}

fn read_truth(input: CsvInput, m: &Mapping, skip: bool) -> Result<Rows<RefSample>> {
    let p = truth_parser(&input, m)?;
    input.rows(skip, p, |s| s.t)
}

fn truth_parser(
    input: &CsvInput,
    m: &Mapping,
) -> Result<impl FnMut(&Row) -> Result<RefSample> + 'static> {
    let t = input.require(m, "t")?;
    let lat = input.require(m, "lat")?;
    let lon = input.require(m, "lon")?;
    let alt = input.find(m, "alt")?;
    let vx = input.find(m, "vx")?;
    let vy = input.find(m, "vy")?;
    let yaw = input.find(m, "yaw")?;
    let yaw_rate = input.find(m, "yaw_rate")?;
    Ok(move |r: &Row| {
        Ok(RefSample {
            t: r.get(t)?,
            lat: r.get_in(lat, -90.0, 90.0, "latitude")?,
            lon: r.get_in(lon, -180.0, 180.0, "longitude")?,
            alt: r.opt(alt)?,
            vx: r.opt(vx)?,
            vy: r.opt(vy)?,
            yaw: r.opt(yaw)?,
            yaw_rate: r.opt(yaw_rate)?,
        })
    })
}

/// Reads a directory of per-stream CSV files into a [`Log`] (SPEC section
/// 2), then applies [`crate::io::checks::finish_log`].
pub fn read_log_dir(dir: &Path, opts: &ReadOptions) -> Result<Log> {
    if !dir.is_dir() {
        return Err(Error::MissingFile { path: dir.into() });
    }
    let m = &opts.mapping;
    read_log_with(dir, opts, |name, required| {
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
    let m = &opts.mapping;
    read_log_with(dir, opts, |name, required| {
        let file = m.file(name);
        let path = dir.join(&file);
        match files.iter().find(|(n, _)| *n == file) {
            Some((_, bytes)) => {
                let owned: Box<dyn Read> = Box::new(std::io::Cursor::new(bytes.to_vec()));
                CsvInput::from_reader(owned, bytes.len() as u64, &path, name).map(Some)
            }
            None if required => Err(Error::MissingFile { path }),
            None => Ok(None),
        }
    })
}

/// The body of [`read_log_dir`]: `open(stream, required)` gives the
/// stream's input, None for an optional stream that is absent.
fn read_log_with(
    dir: &Path,
    opts: &ReadOptions,
    open_input: impl Fn(&'static str, bool) -> Result<Option<CsvInput>>,
) -> Result<Log> {
    let m = &opts.mapping;
    let skip = opts.skip_bad_rows;
    let mut log = Log {
        source: dir.display().to_string(),
        ..Log::default()
    };
    let open = |name: &'static str| -> Result<CsvInput> {
        open_input(name, true)?.ok_or_else(|| Error::MissingFile {
            path: dir.join(m.file(name)),
        })
    };
    let open_optional = |name: &'static str| open_input(name, false);

    let rows = read_imu(open(stream::IMU)?, m, skip)?;
    note_bad(&mut log, stream::IMU, &m.file(stream::IMU), &rows);
    log.imu = rows.items;

    let mut warnings = Vec::new();
    let (unit, rows) = read_wheels(open(stream::WHEELS)?, m, skip, &mut warnings)?;
    note_bad(&mut log, stream::WHEELS, &m.file(stream::WHEELS), &rows);
    log.wheel_unit = unit;
    log.wheels = rows.items;

    let rows = read_steering(open(stream::STEERING)?, m, skip, &mut warnings)?;
    note_bad(&mut log, stream::STEERING, &m.file(stream::STEERING), &rows);
    log.steering = rows.items;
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
    if let Some(input) = open_optional(stream::TRUTH)? {
        let rows = read_truth(input, m, skip)?;
        note_bad(&mut log, stream::TRUTH, &m.file(stream::TRUTH), &rows);
        log.truth = rows.items;
    }
    crate::io::checks::finish_log(&mut log, dir)?;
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

/// A table to write: header and rows of already-formatted cells.
struct Table {
    header: Vec<&'static str>,
    rows: Vec<String>,
}

fn opt_cols<T>(samples: &[T], get: impl Fn(&T) -> Option<f64>) -> bool {
    !samples.is_empty() && samples.iter().all(|s| get(s).is_some())
}

fn push(line: &mut String, v: f64, decimals: usize) {
    let _ = write!(line, ",{v:.decimals$}");
}

fn write_table(path: &Path, table: &Table, force: bool) -> Result<()> {
    write_atomic(path, force, |w| {
        let e = |err: std::io::Error| Error::io(path, err);
        writeln!(w, "{}", table.header.join(",")).map_err(e)?;
        for r in &table.rows {
            writeln!(w, "{r}").map_err(e)?;
        }
        Ok(())
    })
}

/// Writes `log` as a CSV log directory: `imu.csv`, `wheels.csv`,
/// `steering.csv`, `gps.csv` and, when not empty, `road.csv` and `truth.csv`.
/// Optional columns are written when every sample has them.
pub fn write_log_dir(log: &Log, dir: &Path, force: bool) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let mut tables: Vec<(&str, Table)> = Vec::new();

    // IMU
    {
        let ax = opt_cols(&log.imu, |s| s.ax);
        let az = opt_cols(&log.imu, |s| s.az);
        let gx = opt_cols(&log.imu, |s| s.gx);
        let gy = opt_cols(&log.imu, |s| s.gy);
        let mut header = vec!["t"];
        for (on, name) in [
            (ax, "ax"),
            (true, "ay"),
            (az, "az"),
            (gx, "gx"),
            (gy, "gy"),
            (true, "gz"),
        ] {
            if on {
                header.push(name);
            }
        }
        let rows = log
            .imu
            .iter()
            .map(|s| {
                let mut l = format!("{:.6}", s.t);
                for (on, v) in [
                    (ax, s.ax),
                    (true, Some(s.ay)),
                    (az, s.az),
                    (gx, s.gx),
                    (gy, s.gy),
                    (true, Some(s.gz)),
                ] {
                    if on {
                        push(&mut l, v.unwrap_or(f64::NAN), 6);
                    }
                }
                l
            })
            .collect();
        tables.push(("imu.csv", Table { header, rows }));
    }
    // Wheels
    {
        let header = match log.wheel_unit {
            WheelUnit::AngularRadPerS => vec!["t", "w_fl", "w_fr", "w_rl", "w_rr"],
            WheelUnit::LinearMPerS => vec!["t", "v_fl", "v_fr", "v_rl", "v_rr"],
        };
        let rows = log
            .wheels
            .iter()
            .map(|s| {
                let mut l = format!("{:.6}", s.t);
                for v in s.speed {
                    push(&mut l, v, 5);
                }
                l
            })
            .collect();
        tables.push(("wheels.csv", Table { header, rows }));
    }
    // Steering: road-wheel angles if any sample has them, else sw.
    {
        let road = log
            .steering
            .iter()
            .any(|s| matches!(s.angle, SteerAngle::RoadWheels(_)));
        let header = if road {
            vec!["t", "d_fl", "d_fr", "d_rl", "d_rr"]
        } else {
            vec!["t", "sw"]
        };
        let rows = log
            .steering
            .iter()
            .map(|s| {
                let mut l = format!("{:.6}", s.t);
                match s.angle {
                    SteerAngle::RoadWheels(d) => d.iter().for_each(|v| push(&mut l, *v, 6)),
                    SteerAngle::SteeringWheel(sw) if road => {
                        [sw, sw, 0.0, 0.0].iter().for_each(|v| push(&mut l, *v, 6))
                    }
                    SteerAngle::SteeringWheel(sw) => push(&mut l, sw, 6),
                }
                l
            })
            .collect();
        tables.push(("steering.csv", Table { header, rows }));
    }
    // GPS
    {
        let g = &log.gps;
        let alt = opt_cols(g, |s| s.alt);
        let course = opt_cols(g, |s| s.course);
        let speed = opt_cols(g, |s| s.speed);
        let hacc = opt_cols(g, |s| s.hacc);
        let mut header = vec!["t", "lat", "lon"];
        for (on, n) in [
            (alt, "alt"),
            (course, "course"),
            (speed, "speed"),
            (hacc, "hacc"),
        ] {
            if on {
                header.push(n);
            }
        }
        let rows = g
            .iter()
            .map(|s| {
                let mut l = format!("{:.6},{:.9},{:.9}", s.t, s.lat, s.lon);
                for (on, v, d) in [
                    (alt, s.alt, 3),
                    (course, s.course, 3),
                    (speed, s.speed, 3),
                    (hacc, s.hacc, 3),
                ] {
                    if on {
                        push(&mut l, v.unwrap_or(f64::NAN), d);
                    }
                }
                l
            })
            .collect();
        tables.push(("gps.csv", Table { header, rows }));
    }
    if !log.road.is_empty() {
        let rows = log
            .road
            .iter()
            .map(|s| format!("{:.6},{:.6},{:.6}", s.t, s.bank, s.slope))
            .collect();
        tables.push((
            "road.csv",
            Table {
                header: vec!["t", "bank", "slope"],
                rows,
            },
        ));
    }
    if !log.truth.is_empty() {
        let r = &log.truth;
        let alt = opt_cols(r, |s| s.alt);
        let vx = opt_cols(r, |s| s.vx);
        let vy = opt_cols(r, |s| s.vy);
        let yaw = opt_cols(r, |s| s.yaw);
        let yr = opt_cols(r, |s| s.yaw_rate);
        let mut header = vec!["t", "lat", "lon"];
        for (on, n) in [
            (alt, "alt"),
            (vx, "vx"),
            (vy, "vy"),
            (yaw, "yaw"),
            (yr, "yaw_rate"),
        ] {
            if on {
                header.push(n);
            }
        }
        let rows = r
            .iter()
            .map(|s| {
                let mut l = format!("{:.6},{:.10},{:.10}", s.t, s.lat, s.lon);
                for (on, v, d) in [
                    (alt, s.alt, 4),
                    (vx, s.vx, 4),
                    (vy, s.vy, 4),
                    (yaw, s.yaw, 4),
                    (yr, s.yaw_rate, 5),
                ] {
                    if on {
                        push(&mut l, v.unwrap_or(f64::NAN), d);
                    }
                }
                l
            })
            .collect();
        tables.push(("truth.csv", Table { header, rows }));
    }
    for (name, _) in &tables {
        crate::io::output::check_writable(&dir.join(name), force)?;
    }
    for (name, table) in &tables {
        write_table(&dir.join(name), table, force)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::parse_decimal;
    use proptest::prelude::*;

    /// The reference is the standard library's correctly rounded parser.
    fn std_parse(s: &str) -> Option<f64> {
        s.parse().ok()
    }

    #[test]
    fn fast_path_cases_by_hand() {
        for s in [
            "0",
            "-0",
            "+0",
            "0.0",
            "-0.0",
            "1",
            "1.",
            ".5",
            "-.5",
            "46408.580034",
            "0.1",
            "0.000123",
            "123456789012345",
            "-12345.6789012345",
            "9.99999999999999",
            "0.0000000000000000000001",
        ] {
            let fast = parse_decimal(s.as_bytes()).unwrap_or_else(|| panic!("{s} not taken"));
            let std = std_parse(s).unwrap();
            assert_eq!(fast.to_bits(), std.to_bits(), "{s}");
        }
        // Outside the fast path: left to the standard parser.
        for s in [
            "",
            "-",
            "+",
            ".",
            "1e3",
            "1.5E-3",
            "inf",
            "NaN",
            "1..2",
            "1,5",
            "0x10",
            " 1",
            "1234567890123456",
            "0.00000000000000000000001",
            "1.0000000000000000",
        ] {
            assert!(parse_decimal(s.as_bytes()).is_none(), "{s}");
        }
    }

    proptest! {
        /// Any `[+-]digits[.digits]` string: the fast path either declines
        /// or gives the standard parser's value bit for bit.
        #[test]
        fn fast_path_equals_std_parse(
            sign in prop::sample::select(vec!["", "-", "+"]),
            int in "[0-9]{0,18}",
            frac in prop::option::of("[0-9]{0,24}"),
        ) {
            let s = match &frac {
                Some(f) => format!("{sign}{int}.{f}"),
                None => format!("{sign}{int}"),
            };
            match (parse_decimal(s.as_bytes()), std_parse(&s)) {
                (Some(a), Some(b)) => prop_assert_eq!(a.to_bits(), b.to_bits(), "{}", s),
                (Some(a), None) => prop_assert!(false, "{} gave {} but std rejects it", s, a),
                (None, _) => {}
            }
        }
    }
}
