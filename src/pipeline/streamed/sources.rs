//! The streamed pass's inputs: one source per stream (CSV rows or MCAP
//! messages), their time-stamp statistics, the GPS prefix scan and the
//! time-ordered merge of the streams.
use std::path::Path;

use std::cell::RefCell;
use std::rc::Rc;

use crate::error::Result;
use crate::io::mcap::read::{McapStream, McapStreams, MessageCounts, StreamSample};
use crate::log::{
    GpsFix, ImuSample, Log, PerStream, RefSample, RoadSample, SteeringSample, StreamId,
    WheelSample, WheelUnit,
};

use super::super::*;

pub(super) use crate::stats::StampStats;

/// One stream of a log read a sample at a time: a CSV file
/// ([`crate::io::csv::CsvStream`]) or one topic of an MCAP file
/// ([`McapStream`]).
pub(super) trait Source<T> {
    /// The next sample without taking it.
    fn peek(&mut self) -> Result<Option<&T>>;
    /// Takes the next sample.
    fn next(&mut self) -> Result<Option<T>>;
    /// Rows skipped as bad (CSV; MCAP counts them for the whole file).
    fn bad(&self) -> u64 {
        0
    }
    /// The skipped-row warning (CSV).
    fn bad_row_warning(&self, _file: &str) -> Option<String> {
        None
    }
    /// Exact repeats of the previous stamp dropped.
    fn duplicates(&self) -> u64;
}

impl<T: Copy> Source<T> for crate::io::csv::CsvStream<T> {
    fn peek(&mut self) -> Result<Option<&T>> {
        crate::io::csv::CsvStream::peek(self)
    }
    fn next(&mut self) -> Result<Option<T>> {
        crate::io::csv::CsvStream::next(self)
    }
    fn bad(&self) -> u64 {
        crate::io::csv::CsvStream::bad(self)
    }
    fn bad_row_warning(&self, file: &str) -> Option<String> {
        crate::io::csv::CsvStream::bad_row_warning(self, file)
    }
    fn duplicates(&self) -> u64 {
        crate::io::csv::CsvStream::duplicates(self)
    }
}

impl<T: StreamSample> Source<T> for McapStream<'_, T> {
    fn peek(&mut self) -> Result<Option<&T>> {
        McapStream::peek(self)
    }
    fn next(&mut self) -> Result<Option<T>> {
        McapStream::next(self)
    }
    fn duplicates(&self) -> u64 {
        self.duplicates()
    }
}

/// A stream of the streamed pass.
pub(super) type Src<'a, T> = Box<dyn Source<T> + 'a>;

/// The streams of a log (CSV directory or MCAP file), opened for the
/// streamed pass: the common form of [`crate::io::csv::LogStreams`] and of
/// the topics of a [`McapStreams`].
pub(super) struct Streams<'a> {
    pub(super) imu: Src<'a, ImuSample>,
    pub(super) wheel_unit: WheelUnit,
    pub(super) wheels: Src<'a, WheelSample>,
    pub(super) steering: Src<'a, SteeringSample>,
    pub(super) gps: Option<Src<'a, GpsFix>>,
    pub(super) road: Option<Src<'a, RoadSample>>,
    pub(super) truth: Option<Src<'a, RefSample>>,
    /// CSV: the header warnings ([`crate::io::csv::LogStreams::header_warnings`]).
    pub(super) header_warnings: Vec<String>,
    /// MCAP: the shared reader.
    pub(super) mcap: Option<Rc<RefCell<McapStreams<'a>>>>,
}

impl<'a> Streams<'a> {
    /// Opens the streams of `log_path`: a CSV directory, or an MCAP file
    /// with its message counts from a first pass ([`mcap_first_pass`]).
    pub(super) fn open(
        log_path: &'a Path,
        s: &'a FuseSettings,
        counts: Option<MessageCounts>,
    ) -> Result<Self> {
        if log_path.is_dir() {
            let st = crate::io::csv::open_log_streams(log_path, &s.read)?;
            return Ok(Streams {
                imu: Box::new(st.imu),
                wheel_unit: st.wheel_unit,
                wheels: Box::new(st.wheels),
                steering: Box::new(st.steering),
                gps: st.gps.map(|x| Box::new(x) as Src<'a, GpsFix>),
                road: st.road.map(|x| Box::new(x) as Src<'a, RoadSample>),
                truth: st.truth.map(|x| Box::new(x) as Src<'a, RefSample>),
                header_warnings: st.header_warnings,
                mcap: None,
            });
        }
        let m = Rc::new(RefCell::new(McapStreams::open(
            log_path,
            &s.read,
            PerStream::splat(true),
            counts,
        )?));
        // Without counts, every stream is taken to be there.
        let n = |k: StreamId| counts.map_or(1, |c| c[k]);
        let mut wheels = McapStream::<WheelSample>::new(m.clone());
        // The unit is fixed by the first wheels message decoded.
        wheels.peek()?;
        let wheel_unit = m.borrow().wheel_unit();
        fn opt<'a, T: StreamSample + 'a>(
            m: &Rc<RefCell<McapStreams<'a>>>,
            n: u64,
        ) -> Option<Src<'a, T>>
        where
            McapStream<'a, T>: Source<T>,
        {
            (n > 0).then(|| Box::new(McapStream::<T>::new(m.clone())) as Src<'a, T>)
        }
        Ok(Streams {
            imu: Box::new(McapStream::<ImuSample>::new(m.clone())),
            wheel_unit,
            wheels: Box::new(wheels),
            steering: Box::new(McapStream::<SteeringSample>::new(m.clone())),
            gps: opt(&m, n(StreamId::Gps)),
            road: opt(&m, n(StreamId::Road)),
            truth: opt(&m, n(StreamId::Truth)),
            header_warnings: Vec::new(),
            mcap: Some(m),
        })
    }

    /// Whether the MCAP reader gave up on streaming (the log must be read in memory).
    pub(super) fn fell_back(&self) -> bool {
        self.mcap
            .as_ref()
            .is_some_and(|m| m.borrow().fallback.is_some())
    }

    /// MCAP: reads the file to its end (its trailing records: a truncation,
    /// the summary), with the in-memory reader's end-of-file checks.
    pub(super) fn finish_reading(&mut self) -> Result<()> {
        if let Some(m) = &self.mcap {
            m.borrow_mut().drain()?;
        }
        Ok(())
    }
}

/// The first pass over an MCAP log for the streamed run: the GPS frame and
/// initial heading ([`scan_gps`]) from the GPS topic alone, and the message
/// counts per stream: from the file's summary when it has one (then the
/// pass stops at the GPS scan's end), else by reading the rest of the file
/// (nothing decoded).
pub(super) fn mcap_first_pass(
    path: &Path,
    s: &FuseSettings,
) -> Result<(Option<GpsScan>, MessageCounts)> {
    let decode = PerStream::from_fn(|k| k == StreamId::Gps);
    let stated = crate::io::mcap::read::summary_counts(path, &s.read);
    let m = Rc::new(RefCell::new(McapStreams::open(
        path, &s.read, decode, stated,
    )?));
    let mut g = McapStream::<GpsFix>::new(m.clone());
    let found = scan_gps_in(&mut g, s)?;
    let counts = match stated {
        // As the summary states them (checked while the log is read).
        Some(c) => c,
        None => m.borrow_mut().drain()?,
    };
    Ok((found, counts))
}

/// What [`scan_gps`] finds: the first fix (lat, lon, h), the initial
/// heading with its σ per unit of `hacc`
/// (`preprocess::initial_heading`), the first fix in the ENU plane,
/// whether a fix has a course.
pub(super) type GpsScan = (
    (f64, f64, f64),
    Option<(f64, Option<f64>)>,
    crate::estimator::preprocess::GpsIn,
    bool,
);

/// Reads the first `LATENCY_PREFIX_S` of a log (from its first IMU sample)
/// into an ordinary [`Log`] (then `finish_log`).
pub(super) fn read_prefix(
    dir: &Path,
    s: &FuseSettings,
    counts: Option<MessageCounts>,
) -> Result<Log> {
    let mut st = Streams::open(dir, s, counts)?;
    let t0 = st.imu.peek()?.map(|x| x.t).unwrap_or(0.0);
    let end = t0 + LATENCY_PREFIX_S;
    let mut log = Log {
        source: dir.display().to_string(),
        wheel_unit: st.wheel_unit,
        ..Log::default()
    };
    macro_rules! take {
        ($stream:expr, $into:expr) => {
            while let Some(x) = $stream.peek()? {
                if x.t > end {
                    break;
                }
                if let Some(x) = $stream.next()? {
                    $into.push(x);
                }
            }
        };
    }
    take!(st.imu, log.imu);
    take!(st.wheels, log.wheels);
    take!(st.steering, log.steering);
    if let Some(g) = st.gps.as_mut() {
        take!(g, log.gps);
    }
    if let Some(r) = st.road.as_mut() {
        take!(r, log.road);
    }
    crate::io::checks::finish_log(&mut log, dir)?;
    Ok(log)
}

/// A fix in the ENU plane at the first fix (as `preprocess::prepare`).
pub(super) fn gps_in(
    enu: &crate::geo::Enu,
    h0: f64,
    index: usize,
    g: &crate::log::GpsFix,
) -> crate::estimator::preprocess::GpsIn {
    let [e, n, _] = enu.to_enu(g.lat, g.lon, h0);
    crate::estimator::preprocess::GpsIn {
        t: g.t,
        index,
        e,
        n,
        course: g.course.map(crate::geo::course_deg_to_enu_yaw),
        speed: g.speed,
        hacc: g.hacc,
    }
}

/// The frame of the log: the first fix (ENU origin: lat, lon, h) and the
/// initial heading, found by reading `gps.csv` once ahead (as
/// `preprocess::initial_heading`: the first course at speed ≥ `min_speed`,
/// else the first displacement long enough to tell a direction); stops at
/// the first course.
pub(super) fn scan_gps(dir: &Path, s: &FuseSettings) -> Result<Option<GpsScan>> {
    let Some(mut g) = crate::io::csv::open_gps_stream(dir, &s.read)? else {
        return Ok(None);
    };
    scan_gps_in(&mut g, s)
}

/// [`scan_gps`] on an open GPS stream.
pub(super) fn scan_gps_in(g: &mut dyn Source<GpsFix>, s: &FuseSettings) -> Result<Option<GpsScan>> {
    let min_speed = s.config.measurement.min_speed_m_s;
    let Some(first) = g.next()? else {
        return Ok(None);
    };
    let (lat0, lon0, h0) = (first.lat, first.lon, first.alt.unwrap_or(0.0));
    let enu = crate::geo::Enu::new(lat0, lon0, h0);
    let f0 = gps_in(&enu, h0, 0, &first);
    let mut disp = None;
    let mut heading_scan = crate::estimator::preprocess::HeadingScan::default();
    let mut fix = Some(first);
    let mut i = 0;
    let mut has_course = false;
    while let Some(x) = fix {
        let gi = gps_in(&enu, h0, i, &x);
        if gi.speed.is_some_and(|v| v >= min_speed) && gi.course.is_some() {
            return Ok(Some((
                (lat0, lon0, h0),
                gi.course.map(|c| (c, None)),
                f0,
                true,
            )));
        }
        has_course |= gi.course.is_some();
        if disp.is_none() {
            disp = heading_scan.push(&gi);
        }
        i += 1;
        fix = g.next()?;
    }
    Ok(Some(((lat0, lon0, h0), disp, f0, has_course)))
}

/// The streams the streamed pass merges (road and truth are taken along).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Merged {
    Steering,
    Wheels,
    Imu,
    Gps,
}

/// The next stamp of each stream the streamed pass merges, s (∞ at its
/// end; the GPS fix's shifted by the latency).
#[derive(Debug, Clone, Copy)]
pub(super) struct NextStamps {
    pub(super) steering: f64,
    pub(super) wheels: f64,
    pub(super) imu: f64,
    pub(super) gps: f64,
}

impl NextStamps {
    /// The stream to take next and its stamp: the earliest, equal stamps
    /// taken in the order steering, wheels, IMU, GPS (the in-memory merge's
    /// order); None when every stream has ended.
    pub(super) fn earliest(&self) -> Option<(Merged, f64)> {
        let mut best = None;
        let mut te = f64::INFINITY;
        for (k, t) in [
            (Merged::Steering, self.steering),
            (Merged::Wheels, self.wheels),
            (Merged::Imu, self.imu),
            (Merged::Gps, self.gps),
        ] {
            if t < te {
                te = t;
                best = Some((k, t));
            }
        }
        best
    }

    /// The stamp of the next prediction (the next IMU sample or fix), s.
    pub(super) fn prediction(&self) -> f64 {
        self.imu.min(self.gps)
    }
}
