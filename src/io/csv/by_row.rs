//! One CSV stream read a row at a time, for the streaming forward pass.

use super::*;

/// A row parser of one stream.
pub(super) type Parser<T> = Box<dyn FnMut(&Row) -> Result<T>>;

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
pub(super) struct StreamRows<T> {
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
    pub(super) fn read(&mut self, had: bool) -> Result<Option<T>> {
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
    pub(super) fn new(
        input: CsvInput,
        parse: Parser<T>,
        time_of: fn(&T) -> f64,
        skip: bool,
    ) -> Self {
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

    /// The error of the first row skipped (with `skip_bad_rows`), if any.
    pub fn first_bad(&self) -> Option<&str> {
        self.rows.first_bad.as_deref()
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
        let missing = || super::required_file(dir, &dir.join(m.file(name)), name);
        open(name, true)
            .map_err(|e| match e {
                Error::MissingFile { .. } => missing(),
                e => e,
            })?
            .ok_or_else(missing)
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

/// Opens only the IMU stream of a CSV log directory (the error: none, or a
/// header it cannot read), as [`read_log_dir`] would read it.
pub fn open_imu_stream(dir: &Path, opts: &ReadOptions) -> Result<CsvStream<ImuSample>> {
    let m = &opts.mapping;
    let path = dir.join(m.file(stream::IMU));
    let input = CsvInput::open(&path, stream::IMU)?;
    let p = imu_parser(&input, m)?;
    Ok(CsvStream::new(
        input,
        Box::new(p),
        |s: &ImuSample| s.t,
        opts.skip_bad_rows,
    ))
}

/// Opens only the reference stream of a CSV log directory (None when it
/// has no `truth.csv`; the error: a header it cannot read), as
/// [`read_log_dir`] would read it.
pub fn open_truth_stream(dir: &Path, opts: &ReadOptions) -> Result<Option<CsvStream<RefSample>>> {
    open_optional(
        dir,
        opts,
        stream::TRUTH,
        |input, m| Ok(Box::new(truth_parser(input, m)?)),
        |s: &RefSample| s.t,
    )
}

/// Opens only the GPS stream of a CSV log directory (None when absent).
pub fn open_gps_stream(dir: &Path, opts: &ReadOptions) -> Result<Option<CsvStream<GpsFix>>> {
    open_optional(
        dir,
        opts,
        stream::GPS,
        |input, m| Ok(Box::new(gps_parser(input, m)?)),
        |s: &GpsFix| s.t,
    )
}

/// Opens one optional stream of a CSV log directory with its row parser
/// (None when its file is absent).
fn open_optional<T: Copy>(
    dir: &Path,
    opts: &ReadOptions,
    name: &'static str,
    parser: impl FnOnce(&CsvInput, &Mapping) -> Result<Parser<T>>,
    time_of: fn(&T) -> f64,
) -> Result<Option<CsvStream<T>>> {
    let m = &opts.mapping;
    let path = dir.join(m.file(name));
    if !path.exists() {
        return Ok(None);
    }
    let input = CsvInput::open(&path, name)?;
    let p = parser(&input, m)?;
    Ok(Some(CsvStream::new(input, p, time_of, opts.skip_bad_rows)))
}
