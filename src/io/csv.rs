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
//! Reading gives exactly what the csv crate's reader gives, for about half
//! its instructions (a forward run spent ~13 % of all in it). The
//! header is read by the csv crate; the data records by `Records`: a
//! plain line (no `"`) is split at its commas, tested eight bytes at a
//! time, and its cells are parsed in place without allocating
//! (`parse_decimal`, Clinger's fast path, else `str::parse`); a record
//! holding a `"` goes to `csv_core`, the csv crate's own parser, so quoted
//! commas, line ends and doubled quotes read as csv reads them. Comment
//! and empty lines, `\r\n` and lone `\r` are dropped as csv-core drops
//! them, and line numbers are csv's (1 plus the `\n`s up to the end of the
//! previous record: comment and empty lines before a row, and the `\n` of
//! a `\r\n`, do not count in its line). A proptest in this file compares
//! both readers on generated texts, whole-file and streamed. Every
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
    records: Engine,
    /// Size of the input in bytes (0 if unknown): a capacity hint only.
    size: u64,
}

/// Where the data records of a [`CsvInput`] come from: the fast line
/// reader, or (tests only) the csv crate's reader it must agree with.
// Outside the tests `Fast` is the only variant: boxing it would only add
// an indirection.
#[allow(clippy::large_enum_variant)]
enum Engine {
    Fast(Records),
    #[cfg(test)]
    Csv(Box<CsvRecords>),
}

impl Engine {
    /// The next data record: `Some(line)` (the line csv reports for it),
    /// None at the end of the input.
    fn next(&mut self, path: &Path) -> Result<Option<u64>> {
        match self {
            Engine::Fast(r) => r.next().map_err(|e| Error::io(path, e)),
            #[cfg(test)]
            Engine::Csv(r) => r.next(path),
        }
    }

    /// The bytes and cell ranges of the record [`Engine::next`] gave.
    fn record(&self) -> (&[u8], &[(usize, usize)]) {
        match self {
            Engine::Fast(r) => r.record(),
            #[cfg(test)]
            Engine::Csv(r) => (r.rec.as_slice(), &r.cells),
        }
    }
}

/// The csv crate's reader of data records, as the reading was done before
/// [`Records`]: the reference the tests compare the fast path against.
#[cfg(test)]
struct CsvRecords {
    reader: ::csv::Reader<Box<dyn Read>>,
    rec: ::csv::ByteRecord,
    cells: Vec<(usize, usize)>,
}

#[cfg(test)]
impl CsvRecords {
    fn next(&mut self, path: &Path) -> Result<Option<u64>> {
        if !self
            .reader
            .read_byte_record(&mut self.rec)
            .map_err(|e| csv_error(path, e))?
        {
            return Ok(None);
        }
        self.cells.clear();
        for i in 0..self.rec.len() {
            let r = self.rec.range(i).unwrap_or(0..0);
            self.cells.push((r.start, r.end));
        }
        Ok(Some(self.rec.position().map(|p| p.line()).unwrap_or(0)))
    }
}

/// Passes the bytes of a reader through and keeps a copy of them: the csv
/// crate reads the header through it, and [`Records`] takes over the bytes
/// after the header from the copy.
struct Recorder {
    src: Box<dyn Read>,
    seen: Vec<u8>,
}

impl Read for Recorder {
    fn read(&mut self, out: &mut [u8]) -> std::io::Result<usize> {
        let n = self.src.read(out)?;
        self.seen.extend_from_slice(&out[..n]);
        Ok(n)
    }
}

/// Buffer size of [`Records`] (and of the csv reader of the header).
const BUFFER: usize = 1 << 16;

/// The data records of a CSV file after its header, read the way the csv
/// crate (`csv-core`, configured as in [`csv_builder`]) reads them, with
/// a fast path for plain lines.
///
/// Between records csv-core is in its start-of-record state, where it
/// drops `\n` and `\r` bytes (empty lines, and the `\n` of a `\r\n`: its
/// `CRLF` state treats the next byte exactly as the start state does) and
/// a line starting with `#` up to and including the next `\n`. A record
/// then runs to the first `\r` or `\n` (consumed) or the end of the input,
/// and as long as it holds no `"`, its fields are exactly the bytes between
/// the commas (no other byte is special inside an unquoted field). That is
/// the fast path. A record holding a `"` (which may quote commas, line
/// ends and doubled quotes) is handed whole to a `csv_core::Reader` with
/// the same configuration, started at the same line count, from its first
/// byte; after it the reader is again at the start of a record. A record
/// longer than the buffer grows the buffer (csv also holds a whole record
/// in memory), so memory stays bounded by the longest record.
///
/// One quirk is kept too: a comment line that the end of the input cuts
/// off before its `\n` is, for csv, a record of one empty field.
///
/// Line numbers are csv's `Position::line` of a record: 1 plus the number
/// of `\n` bytes consumed before the call that read the record started,
/// i.e. up to the end of the previous record; comment and empty lines
/// before a record are thus not counted in its line, and neither is the
/// `\n` of a `\r\n` ending the previous record. Kept exactly as csv gives
/// them, since error messages and tests name them.
struct Records {
    src: Box<dyn Read>,
    buf: Vec<u8>,
    /// Next unread byte of `buf`.
    pos: usize,
    /// End of the bytes read into `buf`.
    end: usize,
    /// The source has reported its end.
    eof: bool,
    /// Every record has been given out.
    done: bool,
    /// 1 plus the number of `\n` bytes consumed (csv-core's `line()`).
    line: u64,
    /// The parser of quoted records, made at the first one (building its
    /// tables costs as much as reading a few thousand plain lines).
    core: Option<::csv_core::Reader>,
    /// Field bytes of a record `core` parsed, and their end offsets.
    out: Vec<u8>,
    ends: Vec<usize>,
    /// Cell ranges of the current record, into `buf[rec_start..]` or
    /// (`in_out`) into `out`.
    cells: Vec<(usize, usize)>,
    rec_start: usize,
    in_out: bool,
}

impl Records {
    /// Takes over after the header: `rec` holds every byte read so far, of
    /// which the first `byte` were the header; `line` is csv's line count
    /// after it.
    fn new(rec: Recorder, byte: u64, line: u64) -> Records {
        let end = rec.seen.len();
        Records {
            src: rec.src,
            buf: rec.seen,
            pos: (byte as usize).min(end),
            end,
            eof: false,
            done: false,
            line,
            core: None,
            out: vec![0; 1024],
            ends: vec![0; 32],
            cells: Vec::with_capacity(16),
            rec_start: 0,
            in_out: false,
        }
    }

    /// Reads more of the source into the buffer, keeping `buf[pos..end]`
    /// (moved to the front); false at the end of the source.
    fn fill(&mut self) -> std::io::Result<bool> {
        if self.eof {
            return Ok(false);
        }
        if self.pos > 0 {
            self.buf.copy_within(self.pos..self.end, 0);
            self.end -= self.pos;
            self.pos = 0;
        }
        if self.end == self.buf.len() {
            let len = (2 * self.buf.len()).max(BUFFER);
            self.buf.resize(len, 0);
        }
        loop {
            match self.src.read(&mut self.buf[self.end..]) {
                Ok(0) => {
                    self.eof = true;
                    return Ok(false);
                }
                Ok(n) => {
                    self.end += n;
                    return Ok(true);
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
    }

    /// The next record (cells in [`Records::record`]): `Some(line)`, None
    /// at the end.
    fn next(&mut self) -> std::io::Result<Option<u64>> {
        if self.done {
            return Ok(None);
        }
        let line = self.line;
        // What csv-core drops at the start of a record.
        loop {
            if self.pos == self.end && !self.fill()? {
                self.done = true;
                return Ok(None);
            }
            match self.buf[self.pos] {
                b'\n' => {
                    self.line += 1;
                    self.pos += 1;
                }
                b'\r' => self.pos += 1,
                b'#' => {
                    self.pos += 1;
                    loop {
                        let rest = &self.buf[self.pos..self.end];
                        if let Some(i) = rest.iter().position(|&c| c == b'\n') {
                            self.pos += i + 1;
                            self.line += 1;
                            break;
                        }
                        self.pos = self.end;
                        if !self.fill()? {
                            // csv-core's DFA ends a comment cut off by the
                            // end of the input as a record of one empty field.
                            self.done = true;
                            self.cells.clear();
                            self.cells.push((0, 0));
                            self.rec_start = self.pos;
                            self.in_out = false;
                            return Ok(Some(line));
                        }
                    }
                }
                _ => break,
            }
        }
        // The record: to the first line end, unless a quote comes first.
        // One pass finds the commas and the end; every byte that matters
        // (`,` `\n` `\r` `"`) is below 45 (`-`), which digits, `.`, `-`
        // and letters are not, so eight bytes at a time are tested for
        // such a byte and only those are looked at.
        self.cells.clear();
        let (mut s, mut i) = (0, 0); // cell start and scan offset, from `pos`
        loop {
            let bytes = &self.buf[self.pos..self.end];
            while i < bytes.len() {
                let w = match bytes[i..].first_chunk::<8>() {
                    Some(w) => *w,
                    None => {
                        // The end of the buffer: padded with bytes ≥ 45.
                        let mut w = [0xff; 8];
                        w[..bytes.len() - i].copy_from_slice(&bytes[i..]);
                        w
                    }
                };
                let mut low = below_45(u64::from_le_bytes(w));
                while low != 0 {
                    let j = i + (low.trailing_zeros() / 8) as usize;
                    low &= low - 1;
                    let c = bytes[j];
                    match c {
                        b',' => {
                            self.cells.push((s, j));
                            s = j + 1;
                        }
                        b'\n' | b'\r' => {
                            self.cells.push((s, j));
                            self.rec_start = self.pos;
                            self.in_out = false;
                            self.pos += j + 1;
                            self.line += u64::from(c == b'\n');
                            return Ok(Some(line));
                        }
                        b'"' => return Ok(self.quoted()?.then_some(line)),
                        _ => {}
                    }
                }
                i += 8;
            }
            i = bytes.len();
            if !self.fill()? {
                // The last record, without a line end.
                self.cells.push((s, i));
                self.rec_start = self.pos;
                self.in_out = false;
                self.pos = self.end;
                return Ok(Some(line));
            }
        }
    }

    /// Reads the record starting at `pos` with csv-core (it holds a `"`);
    /// false if csv-core found no record (not reached: the record has a byte).
    fn quoted(&mut self) -> std::io::Result<bool> {
        use ::csv_core::ReadRecordResult as R;
        let mut core = self.core.take().unwrap_or_else(|| {
            let mut core = ::csv_core::ReaderBuilder::new().comment(Some(b'#')).build();
            // A csv-core reader strips a UTF-8 BOM at the start of the
            // first input it sees; csv did that on the header. An empty
            // input only marks it as having read (it stays at the start
            // of a record).
            let _ = core.read_record(&[], &mut [], &mut []);
            core
        });
        core.set_line(self.line);
        let (mut nout, mut nend) = (0, 0);
        loop {
            if self.pos == self.end {
                // Nothing more to read: csv-core takes the empty input as the end.
                self.fill()?;
            }
            let (res, nin, o, e) = core.read_record(
                &self.buf[self.pos..self.end],
                &mut self.out[nout..],
                &mut self.ends[nend..],
            );
            self.pos += nin;
            nout += o;
            nend += e;
            match res {
                R::InputEmpty => {}
                R::OutputFull => {
                    let len = 2 * self.out.len();
                    self.out.resize(len, 0);
                }
                R::OutputEndsFull => {
                    let len = 2 * self.ends.len();
                    self.ends.resize(len, 0);
                }
                R::Record => break,
                R::End => {
                    self.done = true;
                    return Ok(false);
                }
            }
        }
        self.line = core.line();
        self.core = Some(core);
        self.cells.clear();
        let mut s = 0;
        for &e in &self.ends[..nend] {
            self.cells.push((s, e));
            s = e;
        }
        self.in_out = true;
        Ok(true)
    }

    /// The bytes and cell ranges of the current record.
    fn record(&self) -> (&[u8], &[(usize, usize)]) {
        let data = if self.in_out {
            &self.out[..]
        } else {
            &self.buf[self.rec_start..]
        };
        (data, &self.cells)
    }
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
    ///
    /// The csv crate reads the header (BOM, quoting, trimming as it does
    /// them); [`Records`] reads the data records from the byte after it.
    fn from_reader(
        input: Box<dyn Read>,
        size: u64,
        path: &Path,
        stream: &'static str,
    ) -> Result<Self> {
        let mut rec = Recorder {
            src: input,
            seen: Vec::new(),
        };
        let (raw, pos) = {
            let mut reader = csv_builder().from_reader(&mut rec);
            let raw = reader
                .byte_headers()
                .map_err(|e| csv_error(path, e))?
                .clone();
            (raw, reader.position().clone())
        };
        Ok(CsvInput {
            info: Info::of_header(&raw, path, stream)?,
            records: Engine::Fast(Records::new(rec, pos.byte(), pos.line())),
            size,
        })
    }

    /// [`CsvInput::from_reader`] reading the data records with the csv
    /// crate, as before the fast path: the tests' reference.
    #[cfg(test)]
    fn from_reader_csv_crate(
        input: Box<dyn Read>,
        size: u64,
        path: &Path,
        stream: &'static str,
    ) -> Result<Self> {
        let mut reader = csv_builder().from_reader(input);
        let raw = reader
            .byte_headers()
            .map_err(|e| csv_error(path, e))?
            .clone();
        Ok(CsvInput {
            info: Info::of_header(&raw, path, stream)?,
            records: Engine::Csv(Box::new(CsvRecords {
                reader,
                rec: ::csv::ByteRecord::new(),
                cells: Vec::new(),
            })),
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
    fn next_item<T>(
        &mut self,
        skip_bad_rows: bool,
        parse: &mut impl FnMut(&Row) -> Result<T>,
        time_of: &impl Fn(&T) -> f64,
        previous: &mut f64,
        bad: &mut u64,
        first_bad: &mut Option<String>,
    ) -> Result<Option<T>> {
        let info = &self.info;
        let n = info.headers.len();
        while let Some(line) = self.records.next(&info.path)? {
            let (data, cells) = self.records.record();
            let result = if cells.len() != n {
                Err(Error::BadRow {
                    path: info.path.clone(),
                    line,
                    message: format!("{} fields, but the header has {n}", cells.len()),
                })
            } else {
                parse(&Row {
                    data,
                    cells,
                    line,
                    info,
                })
                .and_then(|v| {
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
        let mut previous = f64::NEG_INFINITY;
        while let Some(v) = self.next_item(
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
    rows: StreamRows<T>,
    ahead: crate::io::Lookahead<T>,
}

/// The rows of a [`CsvStream`], pulled one at a time.
struct StreamRows<T> {
    input: CsvInput,
    parse: Parser<T>,
    time_of: fn(&T) -> f64,
    skip: bool,
    previous: f64,
    /// Rows skipped (with `skip_bad_rows`).
    bad: u64,
    first_bad: Option<String>,
    /// Exact repeats of the previous stamp dropped.
    duplicates: u64,
    done: bool,
}

impl<T> StreamRows<T> {
    /// The next sample; `had`: whether one was given out or held before.
    fn read(&mut self, had: bool) -> Result<Option<T>> {
        if self.done {
            return Ok(None);
        }
        loop {
            let last = self.previous;
            let item = self.input.next_item(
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
}

impl<T: Copy> CsvStream<T> {
    fn new(input: CsvInput, parse: Parser<T>, time_of: fn(&T) -> f64, skip: bool) -> Self {
        CsvStream {
            rows: StreamRows {
                input,
                parse,
                time_of,
                skip,
                previous: f64::NEG_INFINITY,
                bad: 0,
                first_bad: None,
                duplicates: 0,
                done: false,
            },
            ahead: Default::default(),
        }
    }

    /// The next sample without taking it.
    pub fn peek(&mut self) -> Result<Option<&T>> {
        self.ahead.peek(|had| self.rows.read(had))
    }

    /// Takes the next sample.
    #[allow(clippy::should_implement_trait)]
    pub fn next(&mut self) -> Result<Option<T>> {
        self.ahead.next(|had| self.rows.read(had))
    }

    /// Rows skipped so far (with `skip_bad_rows`).
    pub fn bad(&self) -> u64 {
        self.rows.bad
    }

    /// Exact repeats of the previous stamp dropped so far.
    pub fn duplicates(&self) -> u64 {
        self.rows.duplicates
    }

    /// Samples given out.
    pub fn count(&self) -> u64 {
        self.ahead.count()
    }

    /// The skipped-row warning of this stream (as [`read_log_dir`] gives it), if any.
    pub fn bad_row_warning(&self, file: &str) -> Option<String> {
        let r = &self.rows;
        (r.bad > 0).then(|| {
            format!(
                "{file}: skipped {} bad row(s) (first: {})",
                r.bad,
                r.first_bad.as_deref().unwrap_or("?")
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

/// The bytes of `w` (eight bytes, the first in the low bits) below 45:
/// their high bits set, every other bit clear. Exact per byte: `(b & 0x7f)
/// + 83` never carries into the next byte and reaches 128 exactly when
/// `b & 0x7f` ≥ 45; or-ing `w` excludes the bytes ≥ 128.
fn below_45(w: u64) -> u64 {
    const LOW7: u64 = 0x7f7f_7f7f_7f7f_7f7f;
    const HIGH: u64 = 0x8080_8080_8080_8080;
    !(((w & LOW7) + 0x5353_5353_5353_5353) | w) & HIGH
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
#[inline(always)]
fn parse_decimal(b: &[u8]) -> Option<f64> {
    let (neg, digits) = match b.first()? {
        b'-' => (true, &b[1..]),
        b'+' => (false, &b[1..]),
        _ => (false, b),
    };
    // No overflow check per digit: up to 19 digits cannot overflow (10¹⁹
    // < 2⁶⁴); longer ones (leading zeros can make them valid) take the
    // careful loop below.
    let mut m: u64 = 0;
    let mut i = 0;
    digit_run(digits, &mut i, &mut m);
    let int_digits = i;
    let mut k = 0;
    if digits.get(i) == Some(&b'.') {
        i += 1;
        let frac = i;
        digit_run(digits, &mut i, &mut m);
        k = i - frac;
    }
    if i != digits.len() || int_digits + k == 0 {
        return None;
    }
    if int_digits + k > 19 {
        return parse_decimal_long(neg, digits);
    }
    // m ≥ 10¹⁵ exactly when there are more than 15 significant digits.
    if m >= 1_000_000_000_000_000 {
        return None;
    }
    let v = m as f64 / *EXACT_POW10.get(k)?;
    Some(if neg { -v } else { v })
}

/// Appends the decimal digits of `b` from `*i` on to `m` (m ← 10 m + d,
/// wrapping), stopping at the first non-digit; `*i` ends there.
#[inline(always)]
fn digit_run(b: &[u8], i: &mut usize, m: &mut u64) {
    while let Some(&c) = b.get(*i) {
        let d = c.wrapping_sub(b'0');
        if d > 9 {
            break;
        }
        *m = m.wrapping_mul(10).wrapping_add(u64::from(d));
        *i += 1;
    }
}

/// [`parse_decimal`] of well-formed `digits[.digits]` with more than 19
/// digits: counts significant digits as it goes, so m cannot overflow.
#[cold]
#[inline(never)]
fn parse_decimal_long(neg: bool, digits: &[u8]) -> Option<f64> {
    let mut m: u64 = 0;
    let mut significant = 0usize;
    let mut frac: Option<usize> = None;
    for &c in digits {
        if c == b'.' {
            frac = Some(0);
            continue;
        }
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
    let v = m as f64 / *EXACT_POW10.get(frac.unwrap_or(0))?;
    Some(if neg { -v } else { v })
}

/// One data row being parsed: cell `i` is `data[cells[i].0..cells[i].1]`.
struct Row<'a> {
    data: &'a [u8],
    cells: &'a [(usize, usize)],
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

    /// The cell of `col` converted, if it is a plain decimal that
    /// [`parse_decimal`] takes (so it has no spaces to trim); None sends
    /// it to [`Row::cell_slow`]. Inlined into every parser: the
    /// `Result`s of the other paths cost more than the parsing.
    #[inline(always)]
    fn fast(&self, col: Col) -> Option<f64> {
        let &(a, b) = self.cells.get(col.idx)?;
        let v = parse_decimal(self.data.get(a..b)?)?;
        Some(v * col.scale + col.offset)
    }

    /// The cell of `col` when [`Row::fast`] declines it (spaces, empty,
    /// not a plain decimal), converted; None when the cell is empty.
    #[cold]
    #[inline(never)]
    fn cell_slow(&self, col: Col) -> Result<Option<f64>> {
        let raw = match self.cells.get(col.idx) {
            Some(&(a, b)) => self.data.get(a..b).unwrap_or(b""),
            None => b"",
        };
        let raw = raw.trim_ascii();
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
    #[inline(always)]
    fn get(&self, col: Col) -> Result<f64> {
        match self.fast(col) {
            Some(v) => Ok(v),
            None => self.get_slow(col),
        }
    }

    /// [`Row::get`] off the fast path.
    #[cold]
    #[inline(never)]
    fn get_slow(&self, col: Col) -> Result<f64> {
        self.cell_slow(col)?
            .ok_or_else(|| self.bad(col, "empty cell".into()))
    }

    /// An optional cell: None when the column is absent or the cell empty.
    #[inline(always)]
    fn opt(&self, col: Option<Col>) -> Result<Option<f64>> {
        match col {
            None => Ok(None),
            Some(c) => match self.fast(c) {
                Some(v) => Ok(Some(v)),
                None => self.cell_slow(c),
            },
        }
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
    read_log_with(dir, opts, |name, required| {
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

        /// Leading zeros (more than 19 digits in all take the careful
        /// loop): the same as the standard parser, and taken up to 15
        /// significant digits and 22 decimals.
        #[test]
        fn fast_path_with_leading_zeros(
            sign in prop::sample::select(vec!["", "-"]),
            lead in "0{0,22}",
            int in "[1-9]?[0-9]{0,3}",
            frac_lead in "0{0,22}",
            frac in "[1-9]?[0-9]{0,4}",
        ) {
            let s = format!("{sign}{lead}{int}.{frac_lead}{frac}");
            let k = frac_lead.len() + frac.len();
            let significant = format!("{int}{frac_lead}{frac}").trim_start_matches('0').len();
            match (parse_decimal(s.as_bytes()), std_parse(&s)) {
                (Some(a), Some(b)) => prop_assert_eq!(a.to_bits(), b.to_bits(), "{}", s),
                (Some(a), None) => prop_assert!(false, "{} gave {} but std rejects it", s, a),
                (None, _) => prop_assert!(k > 22 || significant > 15, "{} not taken", s),
            }
        }
    }
}

/// The fast record path ([`Records`]) against the csv crate's reader it
/// replaced ([`CsvRecords`]): same samples, same skipped rows, same error
/// texts, whole-file and streamed, on generated CSV texts.
#[cfg(test)]
mod fast_path_tests {
    use super::*;
    use proptest::prelude::*;

    /// A reader giving at most `first` bytes on the first read and `k`
    /// afterwards, so that records and the header straddle buffer refills.
    /// `first` must exceed 3: csv-core strips a BOM only when its first
    /// input holds more than the BOM (a file's first read does).
    struct Chunked {
        data: Vec<u8>,
        at: usize,
        first: usize,
        k: usize,
    }

    impl Read for Chunked {
        fn read(&mut self, out: &mut [u8]) -> std::io::Result<usize> {
            let max = if self.at == 0 { self.first } else { self.k };
            let n = max.min(out.len()).min(self.data.len() - self.at);
            out[..n].copy_from_slice(&self.data[self.at..self.at + n]);
            self.at += n;
            Ok(n)
        }
    }

    /// How a test opens a CSV text.
    #[derive(Debug, Clone, Copy)]
    enum Open {
        /// The csv crate reads the records (the reference).
        Reference,
        /// The fast path, the text given in reads of (first, k) bytes.
        Fast(usize, usize),
    }

    fn input(text: &[u8], how: Open, stream: &'static str) -> Result<CsvInput> {
        let path = Path::new("log/x.csv");
        let size = text.len() as u64;
        match how {
            Open::Reference => CsvInput::from_reader_csv_crate(
                Box::new(std::io::Cursor::new(text.to_vec())),
                size,
                path,
                stream,
            ),
            Open::Fast(first, k) => CsvInput::from_reader(
                Box::new(Chunked {
                    data: text.to_vec(),
                    at: 0,
                    first,
                    k,
                }),
                size,
                path,
                stream,
            ),
        }
    }

    fn show<T: std::fmt::Debug>(r: Result<Rows<T>>) -> String {
        match r {
            Ok(r) => format!("ok {:?} bad {} first {:?}", r.items, r.bad, r.first_bad),
            Err(e) => format!("error {e}"),
        }
    }

    /// Everything the whole-file reader of `stream` gives for `text`.
    fn whole(stream: &'static str, text: &[u8], how: Open, skip: bool) -> String {
        let m = Mapping::default();
        let mut w = Vec::new();
        let r = (|| -> Result<String> {
            let inp = input(text, how, stream)?;
            Ok(match stream {
                stream::IMU => show(read_imu(inp, &m, skip)),
                stream::WHEELS => match read_wheels(inp, &m, skip, &mut w) {
                    Ok((u, r)) => format!("{u:?} {}", show(Ok(r))),
                    Err(e) => show::<()>(Err(e)),
                },
                stream::STEERING => show(read_steering(inp, &m, skip, &mut w)),
                stream::GPS => show(read_gps(inp, &m, skip)),
                stream::ROAD => show(read_road(inp, &m, skip)),
                _ => show(read_truth(inp, &m, skip)),
            })
        })();
        match r {
            Ok(s) => format!("{s} warnings {w:?}"),
            Err(e) => format!("error {e}"),
        }
    }

    fn drain<T: Copy + std::fmt::Debug>(mut s: CsvStream<T>) -> String {
        let mut out = String::new();
        loop {
            match s.next() {
                Ok(Some(v)) => {
                    let _ = write!(out, "{v:?};");
                }
                Ok(None) => break,
                Err(e) => {
                    let _ = write!(out, "error {e}");
                    break;
                }
            }
        }
        let _ = write!(
            out,
            " bad {} dup {} count {} {:?}",
            s.bad(),
            s.duplicates(),
            s.count(),
            s.bad_row_warning("x.csv")
        );
        out
    }

    /// Everything the streaming reader of `stream` gives for `text`.
    fn streamed(stream: &'static str, text: &[u8], how: Open, skip: bool) -> String {
        let m = Mapping::default();
        let mut w = Vec::new();
        let r = (|| -> Result<String> {
            let inp = input(text, how, stream)?;
            Ok(match stream {
                stream::IMU => {
                    let p = imu_parser(&inp, &m)?;
                    drain(CsvStream::new(inp, Box::new(p), |s| s.t, skip))
                }
                stream::WHEELS => {
                    let (u, p) = wheels_parser(&inp, &m, &mut w)?;
                    format!("{u:?} {}", drain(CsvStream::new(inp, p, |s| s.t, skip)))
                }
                stream::STEERING => {
                    let p = steering_parser(&inp, &m, &mut w)?;
                    drain(CsvStream::new(inp, p, |s| s.t, skip))
                }
                stream::GPS => {
                    let p = gps_parser(&inp, &m)?;
                    drain(CsvStream::new(inp, Box::new(p), |s| s.t, skip))
                }
                stream::ROAD => {
                    let p = road_parser(&inp, &m)?;
                    drain(CsvStream::new(inp, Box::new(p), |s| s.t, skip))
                }
                _ => {
                    let p = truth_parser(&inp, &m)?;
                    drain(CsvStream::new(inp, Box::new(p), |s| s.t, skip))
                }
            })
        })();
        match r {
            Ok(s) => format!("{s} warnings {w:?}"),
            Err(e) => format!("error {e}"),
        }
    }

    /// (stream, required columns, optional and unknown columns).
    const STREAMS: [(&str, &[&str], &[&str]); 6] = [
        (
            stream::IMU,
            &["t", "ay", "gz"],
            &["ax", "az", "gx", "gy", "AX", "gz_deg", "extra"],
        ),
        (
            stream::WHEELS,
            &["t", "w_fl", "w_fr", "w_rl", "w_rr"],
            &["v_fl", "v_fr", "v_rl", "v_rr", "x"],
        ),
        (
            stream::STEERING,
            &["t"],
            &["d_fl", "d_fr", "d_rl", "d_rr", "sw", "sw_deg", "note"],
        ),
        (
            stream::GPS,
            &["t", "lat", "lon"],
            &["alt", "course", "speed", "hacc", "lat_rad", "sats"],
        ),
        (stream::ROAD, &["t", "bank", "slope"], &["q"]),
        (
            stream::TRUTH,
            &["t", "lat", "lon"],
            &["alt", "vx", "vy", "yaw", "yaw_rate", "z"],
        ),
    ];

    /// A cell: numbers in many spellings, and (weight `odd` against 70)
    /// what csv and the parser treat specially.
    fn cell(odd: u32) -> impl Strategy<Value = String> {
        prop_oneof![
            60 => (-99_999i64..99_999, 0usize..7).prop_map(|(v, d)| {
                let s = format!("{:.*}", d, v as f64 / 10f64.powi(d as i32));
                s
            }),
            10 => (0u64..u64::MAX, 0usize..25).prop_map(|(v, d)| format!("{v}.{:0>d$}", 7)),
            odd => prop::sample::select(vec![
                "", " ", "  1.5 ", "\t2", "1e3", "-2.5E-2", ".5", "5.", "-.25", "+7", "-0",
                "0.1000000000000000055511151231257827", "abc", "NaN", "inf", "-inf", "1.2.3",
                "0x10", "\"1.5\"", "\"1,5\"", "\"2\n\"", "\"\"", "\" 4 \"", "\"3\"\"\"",
                "1\"2", "\"a\"b", "\u{feff}1", "#5", "1#", "95", "-200", "200", "-1", "\u{e9}",
                "\"\r\n7\"", "\"#\"", "1,",
            ])
            .prop_map(String::from),
        ]
    }

    /// What may come before a line: nothing, comments, empty lines.
    fn before() -> impl Strategy<Value = &'static str> {
        prop::sample::select(vec![
            "",
            "",
            "",
            "",
            "",
            "# c\n",
            "#\"x,\"y\r\n",
            "\n",
            "\r\n",
            "\r",
            "#\n",
            "  \n",
            "#",
        ])
    }

    fn eol() -> impl Strategy<Value = &'static str> {
        prop::sample::select(vec!["\n", "\n", "\n", "\n", "\r\n", "\r", "\n\r"])
    }

    /// A CSV text for stream `STREAMS[which]`; `odd` weighs odd cells (see [`cell`]).
    fn text(which: usize, odd: u32) -> impl Strategy<Value = String> {
        let (_, req, opt) = STREAMS[which];
        let header = (
            prop::sample::subsequence(opt.to_vec(), 0..=opt.len()),
            0u8..10,
        )
            .prop_flat_map(move |(extra, drop)| {
                let mut names: Vec<&str> = req.to_vec();
                if drop == 0 {
                    names.remove(names.len() - 1);
                }
                names.extend(extra);
                Just(names).prop_shuffle()
            });
        (
            header,
            prop::collection::vec(any::<u8>(), 16),
            prop::collection::vec(
                (
                    prop::collection::vec(cell(odd), 12),
                    0u8..40,
                    before(),
                    eol(),
                    0usize..4,
                ),
                0..14,
            ),
            before(),
            eol(),
            any::<bool>(),
            any::<bool>(),
        )
            .prop_map(move |(names, pads, rows, pre, heol, bom, last_eol)| {
                let mut s = String::new();
                if bom {
                    s.push('\u{feff}');
                }
                s.push_str(pre);
                let cells: Vec<String> = names
                    .iter()
                    .zip(&pads)
                    .map(|(n, p)| match p % 8 {
                        0 => format!(" {n} "),
                        1 => n.to_uppercase(),
                        2 => format!("\"{n}\""),
                        _ => n.to_string(),
                    })
                    .collect();
                s.push_str(&cells.join(","));
                s.push_str(heol);
                let ti = names.iter().position(|n| *n == "t");
                let nrows = rows.len();
                for (i, (mut cells, fault, pre, eol, tsp)) in rows.into_iter().enumerate() {
                    cells.truncate(names.len());
                    if let Some(ti) = ti {
                        let t = if fault == 2 { i as f64 - 3.0 } else { i as f64 };
                        cells[ti] = match (fault, tsp) {
                            (3, _) => cells[ti].clone(),
                            (4, _) if i > 0 => format!("{}", i - 1),
                            (_, 0) => format!("{t}"),
                            (_, 1) => format!("{:.6}", t / 100.0),
                            (_, 2) => format!(" {:.3} ", t * 0.01),
                            _ => format!("{:e}", t * 0.01),
                        };
                    }
                    match fault {
                        0 => {
                            cells.pop();
                        }
                        1 => cells.push("1".into()),
                        _ => {}
                    }
                    s.push_str(pre);
                    s.push_str(&cells.join(","));
                    if i + 1 < nrows || last_eol {
                        s.push_str(eol);
                    }
                }
                s
            })
    }

    /// A stream, its text, and the read sizes of [`Open::Fast`].
    fn case() -> impl Strategy<Value = (usize, String, usize, usize)> {
        (0..STREAMS.len(), prop::sample::select(vec![1u32, 30]))
            .prop_flat_map(|(w, odd)| (Just(w), text(w, odd), 1usize..80, 1usize..12))
    }

    /// The texts of a log directory (imu, wheels, steering, maybe gps).
    fn log_texts() -> impl Strategy<Value = Vec<(&'static str, String)>> {
        let odd = prop::sample::select(vec![1u32, 30]);
        (odd, any::<bool>()).prop_flat_map(|(odd, gps)| {
            let mut v = vec![
                text(0, odd).prop_map(|t| ("imu.csv", t)).boxed(),
                text(1, odd).prop_map(|t| ("wheels.csv", t)).boxed(),
                text(2, odd).prop_map(|t| ("steering.csv", t)).boxed(),
            ];
            if gps {
                v.push(text(3, odd).prop_map(|t| ("gps.csv", t)).boxed());
            }
            v
        })
    }

    fn read_log_text(
        files: &[(&'static str, String)],
        skip: bool,
        from_reader: FromReader,
    ) -> String {
        let files: Vec<(&str, &[u8])> = files.iter().map(|(n, t)| (*n, t.as_bytes())).collect();
        let opts = ReadOptions {
            skip_bad_rows: skip,
            ..ReadOptions::default()
        };
        match read_log_from_bytes_with(Path::new("log"), &files, &opts, from_reader) {
            Ok(log) => format!("{log:?}"),
            Err(e) => format!("error {e}"),
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]

        /// One stream's file: the same result (or error text), strict and
        /// skipping bad rows, whole-file and streamed, read in small chunks.
        #[test]
        fn fast_path_reads_as_the_csv_crate((which, text, first, k) in case()) {
            let stream = STREAMS[which].0;
            let bytes = text.as_bytes();
            for skip in [false, true] {
                let want = whole(stream, bytes, Open::Reference, skip);
                let want_streamed = streamed(stream, bytes, Open::Reference, skip);
                for fast in [Open::Fast(first.max(4), k), Open::Fast(1 << 20, 1 << 20)] {
                    prop_assert_eq!(
                        &whole(stream, bytes, fast, skip), &want,
                        "whole, skip {}, {:?}", skip, fast
                    );
                    prop_assert_eq!(
                        &streamed(stream, bytes, fast, skip), &want_streamed,
                        "streamed, skip {}, {:?}", skip, fast
                    );
                }
            }
        }

        /// A whole log directory read from memory: the same [`Log`] (or
        /// error text), strict and skipping bad rows.
        #[test]
        fn fast_path_reads_logs_as_the_csv_crate(files in log_texts()) {
            for skip in [false, true] {
                prop_assert_eq!(
                    read_log_text(&files, skip, CsvInput::from_reader),
                    read_log_text(&files, skip, CsvInput::from_reader_csv_crate),
                    "skip {}", skip
                );
            }
        }
    }
}
