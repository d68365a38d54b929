//! Reading an MCAP file into a [`Log`] (SPEC section 3), streaming.
//!
//! The file is read once, front to back, with the `mcap` crate's sans-io
//! [`LinearReader`] (zstd and lz4 chunks decompressed as a stream, CRCs
//! checked), so memory is bounded by one record and a slice of one chunk,
//! not by the file. No summary or index is needed, so files written without
//! one (or cut before it) read the same way. Streams out of time order are
//! sorted (with a warning) by [`crate::io::checks::finish_log`]. Only
//! channels whose topic is one of the six streams' topics are decoded.
//!
//! Policies (all errors are [`Error::Mcap`] with the byte offset, or
//! [`Error::BadLog`] for the log as a whole):
//! - *Truncated file*: the whole messages before the cut are kept, and a
//!   warning names the byte offset of the cut.
//! - *CRC mismatch* of a chunk or of the data section: an error (the data
//!   cannot be trusted); a bad *summary* CRC is only a warning, since the
//!   summary is not used.
//! - *Record length beyond the limit* (a corrupt 2⁶⁰-byte length): an error,
//!   never an allocation of that size. The limit is 4 × the file size,
//!   clamped to 16 MiB … 256 MiB.
//! - *Unknown encoding or schema on a wanted topic*: an error naming topic and
//!   encoding, at the channel's first message.
//! - *A message that does not decode*: an error naming topic, log time and
//!   field; with `skip_bad_rows` it is skipped and counted in `log.bad_rows`.
//! - *A required stream* (imu, wheels, steering) *without messages*: an
//!   error; no GPS messages is a warning (dead reckoning only), as for CSV.
//!
//! The offset in an error is how far the file had been read when the problem
//! was found: the end of the faulty record for records outside chunks; for a
//! message inside a compressed chunk, a position inside or at the end of that
//! chunk.
//!
//! Modules by job: [`scan`] (records), [`decode`] (messages to samples),
//! [`by_sample`] (a sample at a time, for the streamed `fuse`; the same scanner
//! and decoder, so both readers give the same samples, warnings and errors).
use crate::log::ImuReading;
use std::cell::RefCell;
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufReader, Read};
use std::path::Path;

use mcap::records::op;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::McapError;
use serde::de::{DeserializeSeed, IgnoredAny, MapAccess, Visitor};

use super::ros2;
use crate::error::{Error, Result};
use crate::io::mapping::Quantity;
use crate::io::ReadOptions;
use crate::log::{
    stream, GpsFix, ImuSample, Log, PerStream, RefSample, RoadSample, SteerAngle, SteeringSample,
    StreamId, WheelSample, WheelUnit,
};
use crate::trajectory::{StateRow, ESTIMATE_COLUMNS};

mod by_sample;
mod decode;
mod scan;

pub use by_sample::{
    summary_counts, McapStream, McapStreams, MessageCounts, Sample, StreamSample, MAX_BUFFERED,
    REORDER_WINDOW,
};
use decode::*;
use scan::*;
pub(crate) use scan::{scan, ChannelInfo, ScanEnd, Scanner};

/// The streams a log has ([`StreamId`], named `Stream` in this module).
use crate::log::StreamId as Stream;

const STREAMS: [Stream; 6] = Stream::ALL;

/// Streams without which a log is not a log (without GPS the estimator can
/// still dead-reckon, without steering it runs without the tyre model, each
/// with a warning).
const REQUIRED: [Stream; 2] = [Stream::Imu, Stream::Wheels];

/// The SPEC's CSV columns of stream `s`, which are the JSON fields.
fn columns(s: Stream) -> &'static [&'static str] {
    match s {
        Stream::Imu => &IMU_COLS,
        Stream::Wheels => &WHEEL_COLS,
        Stream::Steering => &STEER_COLS,
        Stream::Gps => &GPS_COLS,
        Stream::Road => &ROAD_COLS,
        Stream::Truth => &TRUTH_COLS,
    }
}

pub(super) const IMU_COLS: [&str; 7] = ["t", "ax", "ay", "az", "gx", "gy", "gz"];
pub(super) const WHEEL_COLS: [&str; 10] = [
    "t", "w_fl", "w_fr", "w_rl", "w_rr", "v_fl", "v_fr", "v_rl", "v_rr", "v",
];
pub(super) const STEER_COLS: [&str; 6] = ["t", "d_fl", "d_fr", "d_rl", "d_rr", "sw"];
pub(super) const GPS_COLS: [&str; 7] = ["t", "lat", "lon", "alt", "course", "speed", "hacc"];
pub(super) const ROAD_COLS: [&str; 3] = ["t", "bank", "slope"];
pub(super) const TRUTH_COLS: [&str; 8] = ["t", "lat", "lon", "alt", "vx", "vy", "yaw", "yaw_rate"];
/// The most columns of any stream.
const MAX_COLS: usize = 10;

/// Reads the `/estimate` rows of an `estimates.mcap` (JSON, the
/// `estimates.csv` columns; null or absent = NaN, `t` required), in time
/// order. A truncated file is an error.
pub(super) fn read_estimates(path: &Path) -> Result<Vec<StateRow>> {
    let names: Vec<String> = ESTIMATE_COLUMNS.iter().map(|c| c.to_string()).collect();
    let mut rows = Vec::new();
    let end = scan(
        path,
        |info| (info.topic == ESTIMATE_TOPIC && info.message_encoding == "json").then_some(()),
        |(), log_time, data, offset| {
            let mut v = [None; 16];
            let mut failed = None;
            let fields = JsonFields {
                names: &names,
                out: &mut v,
                failed: &mut failed,
            };
            let mut de = serde_json::Deserializer::from_slice(data);
            let res = fields.deserialize(&mut de).and_then(|_| de.end());
            let t = log_time as f64 / 1e9;
            let fail = |field: &str, m: String| {
                mcap_err(
                    path,
                    offset,
                    format!("topic `{ESTIMATE_TOPIC}`, message at log time {t:.9} s: field `{field}`: {m}"),
                )
            };
            if let Err(e) = res {
                let field = failed.map_or("(message)", |i| ESTIMATE_COLUMNS[i]);
                return Err(fail(field, e.to_string()));
            }
            // serde_json writes a NaN as null: read null (or absent) as NaN,
            // except the time.
            let mut x = v.map(|c| c.unwrap_or(f64::NAN));
            x[0] = v[0].ok_or_else(|| fail("t", "missing".into()))?;
            rows.push(StateRow::from_values(x));
            Ok(())
        },
    )?;
    if let Some(at) = end.truncated_at {
        return Err(mcap_err(path, at, "truncated MCAP file"));
    }
    rows.sort_by(|a: &StateRow, b| a.t.total_cmp(&b.t));
    Ok(rows)
}

/// Topic of the estimate rows in `estimates.mcap`.
pub(crate) const ESTIMATE_TOPIC: &str = "/estimate";

/// Reads an MCAP file into a [`Log`] (see the module documentation).
pub(super) fn read_log<I: ImuReading>(path: &Path, opts: &ReadOptions) -> Result<Log<I>> {
    read_log_source(path, None, opts)
}

/// [`read_log`] over the bytes of an MCAP file held in memory; `name` only
/// names them in errors and warnings.
pub(super) fn read_log_from_bytes(name: &Path, bytes: &[u8], opts: &ReadOptions) -> Result<Log> {
    read_log_source(name, Some(bytes), opts)
}

fn read_log_source<I: ImuReading>(
    path: &Path,
    bytes: Option<&[u8]>,
    opts: &ReadOptions,
) -> Result<Log<I>> {
    let mut state = State::<I>::new(path, opts);
    let topics: Vec<(String, Stream)> = STREAMS
        .iter()
        .map(|s| (opts.mapping.topic(s.name()), *s))
        .collect();
    let wanted: RefCell<Vec<ChannelState>> = RefCell::new(Vec::new());
    let all_topics = RefCell::new(BTreeMap::new());
    let end = scan_source(
        path,
        bytes,
        |info| {
            all_topics
                .borrow_mut()
                .insert(info.topic.clone(), info.message_encoding.clone());
            let c = channel_state(&topics, info, opts)?;
            let mut w = wanted.borrow_mut();
            w.push(c);
            Some(w.len() - 1)
        },
        |h, log_time, data, offset| {
            let w = wanted.borrow();
            if let Some(x) = state.on_message(&w[h], log_time, data, offset)? {
                x.push_to(&mut state.log);
            }
            Ok(())
        },
    )?;
    state.all_topics = all_topics.into_inner();
    state.log.warnings.extend(end.warnings.iter().cloned());
    if let Some(w) = truncation_warning(path, &end, state.messages) {
        state.log.warnings.push(w);
    }
    state.finish(end.truncated_at)
}

/// The stream a channel would be read as (None: its topic is none of the
/// log's), and why it could not be decoded as that stream (None: it can).
pub(super) fn channel_problem(
    info: &ChannelInfo,
    opts: &ReadOptions,
) -> Option<(&'static str, Option<String>)> {
    let topics: Vec<(String, Stream)> = STREAMS
        .iter()
        .map(|s| (opts.mapping.topic(s.name()), *s))
        .collect();
    let c = channel_state(&topics, info, opts)?;
    Some((c.stream.name(), c.decoder.err()))
}

/// The warning of a truncated file (`messages`: messages on the log's
/// topics read before the cut).
fn truncation_warning(path: &Path, end: &ScanEnd, messages: u64) -> Option<String> {
    let at = end.truncated_at?;
    let place = if end.seen_data_end {
        "in the summary section, after all messages"
    } else {
        "inside a record"
    };
    Some(format!(
        "{}: truncated MCAP file: it ends at byte offset {at} {place}; \
         kept the {messages} whole messages on the log's topics before the cut",
        path.display()
    ))
}
