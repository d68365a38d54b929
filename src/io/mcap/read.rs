//! Reading an MCAP file into a [`Log`] (SPEC section 3), streaming.
//!
//! The file is read once, front to back, with the `mcap` crate's sans-io
//! [`LinearReader`]: it decompresses zstd and lz4 chunks as a stream and
//! checks chunk, data-section and summary CRCs, so memory is bounded by the
//! reader's buffers (one record, a bounded slice of one chunk), not by the
//! file. A summary or index is neither needed nor used, which makes files
//! written without one (or cut before it) read the same way. Messages come in
//! file order; streams out of time order are sorted (with a warning) by
//! [`crate::io::checks::finish_log`].
//!
//! Schema, Channel and Message records are parsed here with bounds-checked
//! slices (never trusting a length field); every other record is skipped
//! unparsed. Only channels whose topic is one of the six streams' topics
//! (`opts.mapping.topic(..)`) are decoded.
//!
//! Policies (all errors are [`Error::Mcap`] with the byte offset, or
//! [`Error::BadLog`] for the log as a whole):
//! - *Truncated file* (`UnexpectedEof`): the whole messages before the cut are
//!   kept, and a warning in `log.warnings` names the byte offset of the cut.
//! - *CRC mismatch* of a chunk or of the data section: an error (the data
//!   cannot be trusted). A bad *summary* CRC is only a warning, since the
//!   summary is not used.
//! - *Record length beyond the limit* (e.g. a corrupt 2⁶⁰-byte length): an
//!   error, never an allocation of that size. The limit is 4 × the file size,
//!   clamped to 16 MiB … 256 MiB.
//! - *Unknown encoding or schema on a wanted topic*: an error naming topic and
//!   encoding, at the channel's first message.
//! - *A message that does not decode*: an error naming topic, log time and
//!   field; with `skip_bad_rows` it is skipped and counted in `log.bad_rows`.
//! - *A required stream* (imu, wheels, steering) *without messages*: an
//!   error; no GPS messages is a warning (dead reckoning only), as for CSV.
//!
//! Streamed reading for the forward `fuse` ([`McapStreams`], one
//! [`McapStream`] per topic) uses the same `Scanner` and per-message
//! decoder, so the two readers give the same samples, warnings and errors;
//! it restores each stream's time order within a bounded window and gives
//! up (the caller then reads in memory) rather than guess beyond it.
//!
//! The offset in an error is how far the file had been read when the problem
//! was found: the end of the faulty record for records outside chunks; for a
//! message inside a compressed chunk, a position inside or at the end of that
//! chunk (the chunk's compressed bytes read so far).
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
    stream, GpsFix, ImuSample, Log, RefSample, RoadSample, SteerAngle, SteeringSample, WheelSample,
    WheelUnit,
};
use crate::trajectory::{EstimateRow, ESTIMATE_COLUMNS};

/// The streams a log has, in [`stream::ALL`] order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stream {
    Imu,
    Wheels,
    Steering,
    Gps,
    Road,
    Truth,
}

const STREAMS: [Stream; 6] = [
    Stream::Imu,
    Stream::Wheels,
    Stream::Steering,
    Stream::Gps,
    Stream::Road,
    Stream::Truth,
];

/// Streams without which a log is not a log (without GPS the estimator can
/// still dead-reckon, without steering it runs without the tyre model, each
/// with a warning).
const REQUIRED: [Stream; 2] = [Stream::Imu, Stream::Wheels];

impl Stream {
    fn name(self) -> &'static str {
        match self {
            Stream::Imu => stream::IMU,
            Stream::Wheels => stream::WHEELS,
            Stream::Steering => stream::STEERING,
            Stream::Gps => stream::GPS,
            Stream::Road => stream::ROAD,
            Stream::Truth => stream::TRUTH,
        }
    }

    /// The SPEC's CSV columns of the stream, which are the JSON fields.
    fn columns(self) -> &'static [&'static str] {
        match self {
            Stream::Imu => &IMU_COLS,
            Stream::Wheels => &WHEEL_COLS,
            Stream::Steering => &STEER_COLS,
            Stream::Gps => &GPS_COLS,
            Stream::Road => &ROAD_COLS,
            Stream::Truth => &TRUTH_COLS,
        }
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

/// JSON field names and unit conversions of one stream, from the mapping.
///
/// As in the CSV reader, a canonical column is found (1) under the name the
/// mapping gives it (with its scale and offset), else (2) under its SPEC
/// name, else (3) for a radian angle or rate under `NAME_deg` / `NAME_deg_s`
/// (degrees, deg/s), for a column kept in degrees (lat, lon, course, yaw)
/// under `NAME_rad`. JSON keys match exactly (case-sensitive).
struct JsonCols {
    /// Accepted field names, primaries (one per canonical column, in
    /// canonical order) first, then the alternates.
    names: Vec<String>,
    /// Per name: (canonical column index, scale, offset); SPEC value =
    /// raw · scale + offset.
    convert: Vec<(usize, f64, f64)>,
}

impl JsonCols {
    fn new(opts: &ReadOptions, s: Stream) -> Self {
        let mut names = Vec::new();
        let mut convert = Vec::new();
        let mut alternates = Vec::new();
        for (i, col) in s.columns().iter().enumerate() {
            if let Some(spec) = opts.mapping.mapped_column(s.name(), col) {
                names.push(spec.name.clone());
                convert.push((i, spec.scale, spec.offset));
                continue;
            }
            names.push(col.to_string());
            convert.push((i, 1.0, 0.0));
            let Some(canon) = crate::io::mapping::canonical(s.name(), col) else {
                continue;
            };
            match canon.quantity {
                Quantity::Angle | Quantity::AngularRate if canon.factor == 1.0 => {
                    alternates.push((format!("{col}_deg"), (i, DEG, 0.0)));
                    alternates.push((format!("{col}_deg_s"), (i, DEG, 0.0)));
                }
                Quantity::Angle => alternates.push((format!("{col}_rad"), (i, 1.0 / DEG, 0.0))),
                _ => {}
            }
        }
        for (n, c) in alternates {
            names.push(n);
            convert.push(c);
        }
        JsonCols { names, convert }
    }
}

const DEG: f64 = std::f64::consts::PI / 180.0;
/// Room for the accepted field names of any stream.
const MAX_KEYS: usize = 32;

/// How the messages of one channel are decoded.
enum Decoder {
    Json,
    CdrImu,
    CdrNavSatFix,
    /// Any ROS 2 type, by the channel's schema text and the mapping's
    /// `field` paths ([`super::ros2dyn`]).
    CdrDynamic(Box<super::dynamic::DynChannel>),
}

/// A channel on one of the log's topics.
struct ChannelState {
    stream: Stream,
    topic: String,
    /// The decoder, or why there is none.
    decoder: std::result::Result<Decoder, String>,
}

/// A message that did not decode: the field and why.
struct BadMessage {
    field: String,
    message: String,
}

fn bad(field: impl Into<String>, message: impl Into<String>) -> BadMessage {
    BadMessage {
        field: field.into(),
        message: message.into(),
    }
}

/// Everything gathered while streaming through the file.
struct State<'a> {
    path: &'a Path,
    opts: &'a ReadOptions,
    json: Vec<JsonCols>,
    log: Log,
    wheel_unit: Option<WheelUnit>,
    /// Every channel's topic and message encoding (for the "missing topic" message).
    all_topics: BTreeMap<String, String>,
    no_fix: u64,
    /// Wheels messages read from a single vehicle speed `v`.
    single_speed: u64,
    first_bad: BTreeMap<&'static str, String>,
    messages: u64,
}

/// One channel as declared in the file.
pub(crate) struct ChannelInfo {
    pub topic: String,
    pub message_encoding: String,
    /// Schema (name, encoding), `None` for schema id 0; `Err(id)` for an id
    /// that has no schema record.
    pub schema: std::result::Result<Option<(String, String)>, u16>,
    /// The schema's data when it is UTF-8 text (a `ros2msg` definition).
    pub schema_text: Option<String>,
}

/// How a scan of the file ended.
pub(crate) struct ScanEnd {
    /// Byte offset where a truncated file ends.
    pub truncated_at: Option<u64>,
    /// Whether the data end record was read (so a cut is in the summary).
    pub seen_data_end: bool,
    /// Problems that did not stop the scan (a bad summary CRC).
    pub warnings: Vec<String>,
}

fn mcap_err(path: &Path, offset: u64, message: impl Into<String>) -> Error {
    Error::Mcap {
        path: path.into(),
        offset,
        message: message.into(),
    }
}

/// Streams through an MCAP file front to back. `select` is asked once per
/// channel and returns a handle for the channels to decode; `on_message`
/// gets (handle, log_time ns, data, byte offset) for each of their messages.
pub(crate) fn scan<H: Copy>(
    path: &Path,
    select: impl FnMut(&ChannelInfo) -> Option<H>,
    on_message: impl FnMut(H, u64, &[u8], u64) -> Result<()>,
) -> Result<ScanEnd> {
    scan_source(path, None, select, on_message)
}

/// [`scan`] over `bytes` when given (then `path` only names them in
/// errors), else over the file at `path`.
fn scan_source<H: Copy>(
    path: &Path,
    bytes: Option<&[u8]>,
    mut select: impl FnMut(&ChannelInfo) -> Option<H>,
    mut on_message: impl FnMut(H, u64, &[u8], u64) -> Result<()>,
) -> Result<ScanEnd> {
    let mut scanner = Scanner::open(path, bytes)?;
    while scanner.pump(&mut select, &mut on_message)? {}
    Ok(scanner.end)
}

fn malformed(path: &Path, what: &str, offset: u64) -> Error {
    mcap_err(path, offset, format!("malformed {what} record"))
}

/// Callback of [`scan`] for one message: (handle, log_time ns, data, byte offset).
type OnMessage<'a, H> = dyn FnMut(H, u64, &[u8], u64) -> Result<()> + 'a;

/// The front-to-back scan of one MCAP file, pulled a message at a time
/// ([`Scanner::pump`]): the one reading loop of [`scan`] (the in-memory
/// reader) and of [`McapStreams`] (the streamed one), so both see the same
/// records, errors and byte offsets.
pub(crate) struct Scanner<'a, H> {
    path: std::path::PathBuf,
    src: Box<dyn Read + 'a>,
    reader: LinearReader,
    schemas: HashMap<u16, (String, String, Option<String>)>,
    channels: HashMap<u16, Option<H>>,
    /// How the scan ended (filled as it goes).
    pub end: ScanEnd,
    /// Bytes handed to the reader so far.
    fed: u64,
    done: bool,
}

impl<'a, H: Copy> Scanner<'a, H> {
    /// Opens `bytes` when given (then `path` only names them in errors),
    /// else the file at `path` (read through a 64 KiB buffer).
    pub(crate) fn open(path: &Path, bytes: Option<&'a [u8]>) -> Result<Self> {
        let (src, file_len): (Box<dyn Read + 'a>, u64) = match bytes {
            Some(b) => (Box::new(b), b.len() as u64),
            None => {
                let file = File::open(path).map_err(|e| Error::io(path, e))?;
                let len = file.metadata().map_err(|e| Error::io(path, e))?.len();
                (Box::new(BufReader::with_capacity(1 << 16, file)), len)
            }
        };
        let limit = file_len
            .saturating_mul(4)
            .clamp(16 << 20, 256 << 20)
            .try_into()
            .unwrap_or(usize::MAX);
        let reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_validate_chunk_crcs(true)
                .with_validate_data_section_crc(true)
                .with_validate_summary_section_crc(true)
                .with_record_length_limit(limit),
        );
        Ok(Scanner {
            path: path.into(),
            src,
            reader,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            end: ScanEnd {
                truncated_at: None,
                seen_data_end: false,
                warnings: Vec::new(),
            },
            fed: 0,
            done: false,
        })
    }

    /// Reads records until one message of a selected channel has been
    /// handed to `on_message` (true) or the scan has ended (false; then
    /// [`Scanner::end`] says how). `select` is asked once per channel.
    pub(crate) fn pump(
        &mut self,
        select: &mut dyn FnMut(&ChannelInfo) -> Option<H>,
        on_message: &mut OnMessage<'_, H>,
    ) -> Result<bool> {
        if self.done {
            return Ok(false);
        }
        // A panic on a hostile file must end as an error, not an abort of a
        // batch. Known case: mcap 0.26's LinearReader subtracts an inner
        // record's length from an uncompressed chunk's remaining size unchecked
        // (a panic with overflow checks, a wrap without; see the test
        // `inner_record_longer_than_its_uncompressed_chunk_is_an_error_not_a_crash`).
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            self.pump_inner(select, on_message)
        }));
        match r {
            Ok(Ok(true)) => Ok(true),
            Ok(other) => {
                self.done = true;
                other
            }
            Err(_) => {
                self.done = true;
                Err(mcap_err(
                    &self.path,
                    self.fed,
                    "the MCAP decoder failed on malformed data",
                ))
            }
        }
    }

    fn pump_inner(
        &mut self,
        select: &mut dyn FnMut(&ChannelInfo) -> Option<H>,
        on_message: &mut OnMessage<'_, H>,
    ) -> Result<bool> {
        let path = self.path.as_path();
        let reader = &mut self.reader;
        let src = &mut self.src;
        let fed = &mut self.fed;
        let schemas = &mut self.schemas;
        let channels = &mut self.channels;
        let end = &mut self.end;
        while let Some(event) = reader.next_event() {
            match event {
                Ok(LinearReadEvent::ReadRequest(need)) => {
                    let buf = reader.insert(need);
                    let n = loop {
                        match src.read(buf) {
                            Ok(n) => break n,
                            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                            Err(e) => return Err(Error::io(path, e)),
                        }
                    };
                    reader.notify_read(n);
                    *fed += n as u64;
                }
                Ok(LinearReadEvent::Record { opcode, data }) => {
                    let offset = *fed;
                    let mut c = Bytes(data);
                    match opcode {
                        op::DATA_END => end.seen_data_end = true,
                        op::SCHEMA => {
                            let (Some(id), Some(name), Some(encoding), Some(data)) =
                                (c.u16(), c.string(), c.string(), c.bytes())
                            else {
                                return Err(malformed(path, "schema", offset));
                            };
                            let text = std::str::from_utf8(data).ok().map(str::to_string);
                            schemas.entry(id).or_insert((name, encoding, text));
                        }
                        op::CHANNEL => {
                            let (Some(id), Some(schema_id), Some(topic), Some(message_encoding)) =
                                (c.u16(), c.u16(), c.string(), c.string())
                            else {
                                return Err(malformed(path, "channel", offset));
                            };
                            if let std::collections::hash_map::Entry::Vacant(slot) =
                                channels.entry(id)
                            {
                                let found = schemas.get(&schema_id);
                                let schema = match schema_id {
                                    0 => Ok(None),
                                    id => found
                                        .map(|(n, e, _)| Some((n.clone(), e.clone())))
                                        .ok_or(id),
                                };
                                let schema_text = found.and_then(|s| s.2.clone());
                                slot.insert(select(&ChannelInfo {
                                    topic,
                                    message_encoding,
                                    schema,
                                    schema_text,
                                }));
                            }
                        }
                        op::MESSAGE => {
                            let (Some(channel), Some(_sequence), Some(log_time), Some(_publish)) =
                                (c.u16(), c.u32(), c.u64(), c.u64())
                            else {
                                return Err(malformed(path, "message", offset));
                            };
                            match channels.get(&channel) {
                                Some(Some(h)) => {
                                    on_message(*h, log_time, c.0, offset)?;
                                    return Ok(true);
                                }
                                Some(None) => {}
                                None => {
                                    return Err(mcap_err(
                                        path,
                                        offset,
                                        format!(
                                            "message on channel id {channel}, which has no channel \
                                             record before it"
                                        ),
                                    ))
                                }
                            }
                        }
                        _ => {}
                    }
                }
                Err(McapError::UnexpectedEof) => {
                    if *fed < 8 {
                        return Err(mcap_err(
                            path,
                            0,
                            format!("not an MCAP file: {} bytes long", *fed),
                        ));
                    }
                    end.truncated_at = Some(*fed);
                    return Ok(false);
                }
                Err(McapError::BadMagic) if *fed <= 8 => {
                    return Err(mcap_err(path, 0, "not an MCAP file (bad magic)"));
                }
                Err(e @ McapError::BadSummaryCrc { .. }) => {
                    end.warnings.push(format!(
                        "{}: summary section: {e} (ignored)",
                        path.display()
                    ));
                    return Ok(false);
                }
                Err(McapError::Io(e)) => return Err(Error::io(path, e)),
                Err(e) => return Err(mcap_err(path, *fed, e.to_string())),
            }
        }
        Ok(false)
    }
}

/// Reads the `/estimate` rows of an `estimates.mcap` (JSON, the
/// `estimates.csv` columns; null or absent = NaN, `t` required), in time
/// order. A truncated file is an error.
pub(super) fn read_estimates(path: &Path) -> Result<Vec<EstimateRow>> {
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
            rows.push(EstimateRow::from_values(x));
            Ok(())
        },
    )?;
    if let Some(at) = end.truncated_at {
        return Err(mcap_err(path, at, "truncated MCAP file"));
    }
    rows.sort_by(|a: &EstimateRow, b| a.t.total_cmp(&b.t));
    Ok(rows)
}

/// Topic of the estimate rows in `estimates.mcap`.
pub(crate) const ESTIMATE_TOPIC: &str = "/estimate";

/// Reads an MCAP file into a [`Log`] (see the module documentation).
pub(super) fn read_log(path: &Path, opts: &ReadOptions) -> Result<Log> {
    read_log_source(path, None, opts)
}

/// [`read_log`] over the bytes of an MCAP file held in memory; `name` only
/// names them in errors and warnings.
pub(super) fn read_log_from_bytes(name: &Path, bytes: &[u8], opts: &ReadOptions) -> Result<Log> {
    read_log_source(name, Some(bytes), opts)
}

fn read_log_source(path: &Path, bytes: Option<&[u8]>, opts: &ReadOptions) -> Result<Log> {
    let mut state = State::new(path, opts);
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

/// The state of a channel on one of the log's topics, `None` for others.
fn channel_state(
    topics: &[(String, Stream)],
    info: &ChannelInfo,
    opts: &ReadOptions,
) -> Option<ChannelState> {
    let topic = &info.topic;
    let stream = topics.iter().find(|(t, _)| t == topic).map(|(_, s)| *s)?;
    let schema = match &info.schema {
        Ok(s) => s.as_ref(),
        Err(id) => {
            return Some(ChannelState {
                stream,
                decoder: Err(format!(
                    "channel on topic `{topic}` refers to schema id {id}, \
                     which is not in the file"
                )),
                topic: topic.clone(),
            })
        }
    };
    let decoder = match (info.message_encoding.as_str(), schema) {
        ("json", None) => Ok(Decoder::Json),
        ("json", Some((_, enc))) if enc == "jsonschema" => Ok(Decoder::Json),
        ("cdr", Some((name, enc))) if enc == "ros2msg" => {
            let by_field = super::dynamic::has_field_mapping(&opts.mapping, stream.name());
            match (stream, name.as_str()) {
                (Stream::Imu, ros2::IMU_NAME) if !by_field => Ok(Decoder::CdrImu),
                (Stream::Gps, ros2::NAVSATFIX_NAME) if !by_field => Ok(Decoder::CdrNavSatFix),
                _ => super::dynamic::DynChannel::new(
                    stream.name(),
                    stream.columns(),
                    topic,
                    name,
                    info.schema_text.as_deref(),
                    &opts.mapping,
                )
                .map(|d| Decoder::CdrDynamic(Box::new(d))),
            }
        }
        (enc, schema) => Err(format!(
            "topic `{topic}`: message encoding `{enc}`{} is not supported \
             (supported: `json` with schema encoding `jsonschema` or none, \
             `cdr` with `ros2msg` schemas)",
            match schema {
                Some((name, senc)) => format!(" with schema `{name}` (schema encoding `{senc}`)"),
                None => " without a schema".into(),
            }
        )),
    };
    Some(ChannelState {
        stream,
        topic: topic.clone(),
        decoder,
    })
}

impl<'a> State<'a> {
    fn new(path: &'a Path, opts: &'a ReadOptions) -> Self {
        let json = STREAMS.iter().map(|s| JsonCols::new(opts, *s)).collect();
        State {
            path,
            opts,
            json,
            log: Log {
                source: path.display().to_string(),
                ..Log::default()
            },
            wheel_unit: None,
            all_topics: BTreeMap::new(),
            no_fix: 0,
            single_speed: 0,
            first_bad: BTreeMap::new(),
            messages: 0,
        }
    }

    /// Decodes one message of a wanted channel: its sample, None when it
    /// gives none (a no-fix GPS message, or a bad message skipped with
    /// `skip_bad_rows`, counted in `log.bad_rows`).
    fn on_message(
        &mut self,
        channel: &ChannelState,
        log_time: u64,
        data: &[u8],
        offset: u64,
    ) -> Result<Option<Sample>> {
        let (stream, topic) = (channel.stream, &channel.topic);
        let decoder = match &channel.decoder {
            Ok(d) => d,
            Err(message) => return Err(mcap_err(self.path, offset, message.clone())),
        };
        self.messages += 1;
        let t_log = log_time as f64 / 1e9;
        let result = match decoder {
            Decoder::Json => self.json_message(stream, data, t_log),
            Decoder::CdrImu => self.cdr_imu(data, t_log),
            Decoder::CdrNavSatFix => self.cdr_fix(data, t_log),
            Decoder::CdrDynamic(d) => {
                let mut v = [None; MAX_COLS];
                d.decode(data, t_log, &mut v)
                    .map_err(|e| bad(e.field, e.message))
                    .and_then(|t| self.sample(stream, v, t, &d.names))
            }
        };
        let b = match result {
            Ok(sample) => return Ok(sample),
            Err(b) => b,
        };
        let what = format!(
            "topic `{topic}`, message at log time {t_log:.9} s: field `{}`: {}",
            b.field, b.message
        );
        if !self.opts.skip_bad_rows {
            return Err(mcap_err(self.path, offset, what));
        }
        *self
            .log
            .bad_rows
            .entry(stream.name().to_string())
            .or_insert(0) += 1;
        self.first_bad.entry(stream.name()).or_insert(what);
        Ok(None)
    }

    fn json_message(
        &mut self,
        stream: Stream,
        data: &[u8],
        t_log: f64,
    ) -> std::result::Result<Option<Sample>, BadMessage> {
        let cols = &self.json[stream as usize];
        let mut raw = [None; MAX_KEYS];
        let mut failed = None;
        {
            let seed = JsonFields {
                names: &cols.names,
                out: &mut raw,
                failed: &mut failed,
            };
            let mut de = serde_json::Deserializer::from_slice(data);
            if let Err(e) = seed.deserialize(&mut de).and_then(|_| de.end()) {
                let field = failed.map_or("(message)".to_string(), |i| cols.names[i].clone());
                return Err(bad(field, e.to_string()));
            }
        }
        // Canonical values: the first accepted name present wins.
        let mut v = [None; MAX_COLS];
        for (k, x) in raw.iter().enumerate().take(cols.names.len()) {
            let (i, scale, offset) = cols.convert[k];
            if let (Some(x), None) = (x, v[i]) {
                v[i] = Some(if scale != 1.0 || offset != 0.0 {
                    x * scale + offset
                } else {
                    *x
                });
            }
        }
        let t = v[0].unwrap_or(t_log);
        let names = std::mem::take(&mut self.json[stream as usize].names);
        let r = self.sample(stream, v, t, &names);
        self.json[stream as usize].names = names;
        r
    }

    /// The sample of `stream` at time `t` from its canonical column values
    /// `v` (in the stream's column order); `names` are the source names of
    /// the columns, for errors.
    fn sample(
        &mut self,
        stream: Stream,
        v: [Option<f64>; MAX_COLS],
        t: f64,
        names: &[String],
    ) -> std::result::Result<Option<Sample>, BadMessage> {
        let need = |i: usize| v[i].ok_or_else(|| bad(names[i].clone(), "missing"));
        Ok(Some(match stream {
            Stream::Imu => {
                let s = ImuSample {
                    t,
                    ax: v[1],
                    ay: need(2)?,
                    az: v[3],
                    gx: v[4],
                    gy: v[5],
                    gz: need(6)?,
                };
                Sample::Imu(s)
            }
            Stream::Wheels => {
                let has = |r: std::ops::Range<usize>| r.clone().all(|i| v[i].is_some());
                let unit = match self.wheel_unit {
                    Some(u) => u,
                    None if has(1..5) => WheelUnit::AngularRadPerS,
                    None if has(5..9) || v[9].is_some() => WheelUnit::LinearMPerS,
                    None => {
                        let i = (1..5).find(|i| v[*i].is_none()).unwrap_or(1);
                        return Err(bad(
                            names[i].clone(),
                            "missing (a wheels message has all of w_*, all of v_*, or v)",
                        ));
                    }
                };
                if unit == WheelUnit::LinearMPerS && !has(5..9) {
                    if let Some(speed) = v[9] {
                        // One vehicle speed: the speed of every wheel (the
                        // estimator reads four equal speeds as one).
                        self.single_speed += 1;
                        self.wheel_unit = Some(unit);
                        return Ok(Some(Sample::Wheels(WheelSample {
                            t,
                            speed: [speed; 4],
                        })));
                    }
                }
                let base = match unit {
                    WheelUnit::AngularRadPerS => 1,
                    WheelUnit::LinearMPerS => 5,
                };
                let speed = [
                    need(base)?,
                    need(base + 1)?,
                    need(base + 2)?,
                    need(base + 3)?,
                ];
                self.wheel_unit = Some(unit);
                Sample::Wheels(WheelSample { t, speed })
            }
            Stream::Steering => {
                // As the CSV reader: d_fl and d_fr (rear 0 when absent, a
                // front-steered car) before sw.
                let angle = match (v[1], v[2], v[5]) {
                    (Some(fl), Some(fr), _) => {
                        SteerAngle::RoadWheels([fl, fr, v[3].unwrap_or(0.0), v[4].unwrap_or(0.0)])
                    }
                    (_, _, Some(sw)) => SteerAngle::SteeringWheel(sw),
                    (fl, fr, None) => {
                        let i = match (fl, fr) {
                            (Some(_), _) => 2,
                            (_, Some(_)) => 1,
                            _ => 5,
                        };
                        return Err(bad(
                            names[i].clone(),
                            "missing (a steering message has d_fl and d_fr, or sw)",
                        ));
                    }
                };
                Sample::Steering(SteeringSample { t, angle })
            }
            Stream::Gps => {
                let (lat, lon) = (need(1)?, need(2)?);
                check_lat_lon(lat, lon, &names[1], &names[2])?;
                Sample::Gps(GpsFix {
                    t,
                    lat,
                    lon,
                    alt: v[3],
                    course: v[4],
                    speed: v[5],
                    hacc: v[6],
                })
            }
            Stream::Road => Sample::Road(RoadSample {
                t,
                bank: need(1)?,
                slope: need(2)?,
            }),
            Stream::Truth => {
                let (lat, lon) = (need(1)?, need(2)?);
                check_lat_lon(lat, lon, &names[1], &names[2])?;
                Sample::Truth(RefSample {
                    t,
                    lat,
                    lon,
                    alt: v[3],
                    vx: v[4],
                    vy: v[5],
                    yaw: v[6],
                    yaw_rate: v[7],
                })
            }
        }))
    }

    fn cdr_imu(
        &mut self,
        data: &[u8],
        t_log: f64,
    ) -> std::result::Result<Option<Sample>, BadMessage> {
        let m = ros2::decode_imu(data).map_err(|e| bad(e.field, e.message))?;
        let finite = |x: f64| x.is_finite().then_some(x);
        let a = m.linear_acceleration;
        let g = m.angular_velocity;
        let ay = finite(a.y).ok_or_else(|| bad("linear_acceleration.y", "not a number"))?;
        let gz = finite(g.z).ok_or_else(|| bad("angular_velocity.z", "not a number"))?;
        Ok(Some(Sample::Imu(ImuSample {
            t: m.header.stamp.seconds().unwrap_or(t_log),
            ax: finite(a.x),
            ay,
            az: finite(a.z),
            gx: finite(g.x),
            gy: finite(g.y),
            gz,
        })))
    }

    fn cdr_fix(
        &mut self,
        data: &[u8],
        t_log: f64,
    ) -> std::result::Result<Option<Sample>, BadMessage> {
        let m = ros2::decode_navsatfix(data).map_err(|e| bad(e.field, e.message))?;
        if m.status.status < 0 {
            self.no_fix += 1;
            return Ok(None);
        }
        check_lat_lon(m.latitude, m.longitude, "latitude", "longitude")?;
        let hacc = if m.position_covariance_type > 0 {
            let c = m.position_covariance;
            let h = (0.5 * (c[0] + c[4])).sqrt();
            if !h.is_finite() {
                return Err(bad(
                    "position_covariance",
                    format!("east/north variances {} and {} are not usable", c[0], c[4]),
                ));
            }
            Some(h)
        } else {
            None
        };
        Ok(Some(Sample::Gps(GpsFix {
            t: m.header.stamp.seconds().unwrap_or(t_log),
            lat: m.latitude,
            lon: m.longitude,
            alt: m.altitude.is_finite().then_some(m.altitude),
            course: None,
            speed: None,
            hacc,
        })))
    }

    fn finish(mut self, truncated: Option<u64>) -> Result<Log> {
        let path = self.path;
        let mut w = self.decode_warnings();
        self.log.warnings.append(&mut w);
        self.log.wheel_unit = self.wheel_unit.unwrap_or_default();
        let counts = STREAMS.map(|s| self.log.times(s.name()).len() as u64);
        self.check_required(&counts, truncated)?;
        if let Some(w) = self.no_gps_warning(counts[3]) {
            self.log.warnings.push(w);
        }
        // Sorts streams that are not in time order (MCAP file order need not
        // be the stamps' order), with a warning; drops exact repeats.
        crate::io::checks::finish_log(&mut self.log, path)?;
        Ok(self.log)
    }

    /// The warnings of the decoding, in order: the skipped bad messages
    /// per stream, the skipped no-fix GPS messages.
    fn decode_warnings(&self) -> Vec<String> {
        let path = self.path;
        let mut out = Vec::new();
        for (stream, what) in &self.first_bad {
            let n = self.log.bad_rows.get(*stream).copied().unwrap_or(0);
            out.push(format!(
                "{}: {n} {stream} message(s) skipped that did not decode; first: {what}",
                path.display()
            ));
        }
        if self.no_fix > 0 {
            out.push(format!(
                "{}: {} NavSatFix message(s) with status -1 (no fix) skipped",
                path.display(),
                self.no_fix
            ));
        }
        if self.single_speed > 0 {
            out.push(format!(
                "{}: topic `{}`: one vehicle speed `v` per message ({} messages) read as the \
                 speed of all four wheels",
                path.display(),
                self.opts.mapping.topic(stream::WHEELS),
                self.single_speed
            ));
        }
        out
    }

    /// The warning of a log without GPS fixes (`gps`: fixes decoded).
    fn no_gps_warning(&self, gps: u64) -> Option<String> {
        (gps == 0).then(|| {
            format!(
                "{}: no messages on topic `{}`: no GPS fixes, dead reckoning only",
                self.path.display(),
                self.opts.mapping.topic(stream::GPS)
            )
        })
    }

    /// The error of a required stream without samples (`counts`: samples
    /// decoded per stream, in [`STREAMS`] order).
    fn check_required(&self, counts: &[u64; 6], truncated: Option<u64>) -> Result<()> {
        let log = &self.log;
        let mut missing = Vec::new();
        for s in REQUIRED {
            if counts[s as usize] == 0 {
                let topic = self.opts.mapping.topic(s.name());
                let skipped = log.bad_rows.get(s.name()).copied().unwrap_or(0);
                missing.push(if skipped > 0 {
                    format!(
                        "all {skipped} messages on topic `{topic}` (the required {} stream) \
                         were skipped as bad",
                        s.name()
                    )
                } else {
                    format!(
                        "no messages on topic `{topic}` (the {} stream, required; set {})",
                        s.name(),
                        super::dynamic::mapping_hint(s.name())
                    )
                });
            }
        }
        if missing.is_empty() {
            return Ok(());
        }
        let seen = if self.all_topics.is_empty() {
            "none".to_string()
        } else {
            self.all_topics
                .iter()
                .map(|(t, e)| format!("`{t}` ({e})"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let mut message = format!(
            "{}; channels in the file: {seen} (a mapping file can name other topics; \
             `rcv-est inspect` lists them)",
            missing.join("; ")
        );
        if let Some(at) = truncated {
            message.push_str(&format!(" (the file is truncated at byte offset {at})"));
        }
        Err(Error::BadLog {
            path: self.path.into(),
            message,
        })
    }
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

fn check_lat_lon(
    lat: f64,
    lon: f64,
    lat_name: &str,
    lon_name: &str,
) -> std::result::Result<(), BadMessage> {
    if !(-90.0..=90.0).contains(&lat) {
        return Err(bad(lat_name, format!("{lat} is not a latitude in degrees")));
    }
    if !(-180.0..=360.0).contains(&lon) {
        return Err(bad(
            lon_name,
            format!("{lon} is not a longitude in degrees"),
        ));
    }
    Ok(())
}

/// One decoded sample of any stream.
#[derive(Debug, Clone, Copy)]
pub enum Sample {
    Imu(ImuSample),
    Wheels(WheelSample),
    Steering(SteeringSample),
    Gps(GpsFix),
    Road(RoadSample),
    Truth(RefSample),
}

impl Sample {
    /// Its time, s.
    pub fn t(&self) -> f64 {
        match self {
            Sample::Imu(x) => x.t,
            Sample::Wheels(x) => x.t,
            Sample::Steering(x) => x.t,
            Sample::Gps(x) => x.t,
            Sample::Road(x) => x.t,
            Sample::Truth(x) => x.t,
        }
    }

    /// Its stream's index in [`stream::ALL`].
    fn index(&self) -> usize {
        match self {
            Sample::Imu(_) => 0,
            Sample::Wheels(_) => 1,
            Sample::Steering(_) => 2,
            Sample::Gps(_) => 3,
            Sample::Road(_) => 4,
            Sample::Truth(_) => 5,
        }
    }

    fn push_to(self, log: &mut Log) {
        match self {
            Sample::Imu(x) => log.imu.push(x),
            Sample::Wheels(x) => log.wheels.push(x),
            Sample::Steering(x) => log.steering.push(x),
            Sample::Gps(x) => log.gps.push(x),
            Sample::Road(x) => log.road.push(x),
            Sample::Truth(x) => log.truth.push(x),
        }
    }
}

/// A sample type of one stream, taken out of a [`Sample`].
pub trait StreamSample: Copy {
    /// The stream's index in [`stream::ALL`].
    const INDEX: usize;
    /// The sample, if `s` is one of this stream.
    fn from_sample(s: Sample) -> Option<Self>;
}

macro_rules! stream_sample {
    ($t:ty, $v:ident, $i:expr) => {
        impl StreamSample for $t {
            const INDEX: usize = $i;
            fn from_sample(s: Sample) -> Option<Self> {
                match s {
                    Sample::$v(x) => Some(x),
                    _ => None,
                }
            }
        }
    };
}
stream_sample!(ImuSample, Imu, 0);
stream_sample!(WheelSample, Wheels, 1);
stream_sample!(SteeringSample, Steering, 2);
stream_sample!(GpsFix, Gps, 3);
stream_sample!(RoadSample, Road, 4);
stream_sample!(RefSample, Truth, 5);

// ---------------------------------------------------------------------------
// Streamed reading.

/// How many samples of one stream are held back to restore their time
/// order: a message may come up to this many places late among its own
/// stream's messages (in file order) and still be put in its place.
pub const REORDER_WINDOW: usize = 32;
/// The most samples held across all streams (≈ 100 bytes each) while one
/// stream is waited for (a stream that pauses, or a file not written in
/// time order across channels); beyond it, [`McapStreams`] gives up
/// ([`McapStreams::fallback`]).
pub const MAX_BUFFERED: usize = 300_000;

/// A sample held for reordering, with its time (finite), s.
struct Held {
    t: f64,
    sample: Sample,
}

/// Per stream counts of a whole file: messages on the stream's topic
/// (decoded or not), from a first pass ([`McapStreams::drain`]).
pub type MessageCounts = [u64; 6];

/// An MCAP log read a sample at a time, for the streaming `fuse` path,
/// with the same decoding (the shared `Scanner` and per-message decoder
/// of `read_log`), `skip_bad_rows`, warnings and errors (byte offsets
/// included) as the in-memory reader, and of
/// [`crate::io::checks::finish_log`] the per-stream tidying: each stream
/// comes out in time order (a stable sort by time, as in memory) and
/// exact repeats of the previous stamp are dropped and counted.
///
/// Memory is bounded: the file is read once front to back; per stream at
/// most [`REORDER_WINDOW`] samples are held to sort them, and the other
/// streams' samples are queued while one stream is waited for. When that
/// cannot give the in-memory result, the reader stops with
/// [`McapStreams::fallback`] set (and an error) instead of guessing: a
/// sample later than [`REORDER_WINDOW`] places in its stream, more than
/// [`MAX_BUFFERED`] samples queued, a time that is not finite, or a count
/// of messages that differs from the first pass. The caller then reads
/// the log in memory.
///
/// With `counts` (from a first pass), a stream whose messages have all
/// been read is known to be finished without reading to the end of the
/// file (a stream that stops early, or one that is absent, costs no
/// queueing of the others).
pub struct McapStreams<'a> {
    scanner: Scanner<'static, usize>,
    state: State<'a>,
    topics: Vec<(String, Stream)>,
    chans: RefCell<Vec<ChannelState>>,
    /// Every channel's topic and message encoding.
    all_topics: RefCell<BTreeMap<String, String>>,
    /// Streams whose messages are decoded and given out (the others are only counted).
    decode: [bool; 6],
    /// Whether every stream was asked for (then the end-of-file checks of
    /// the in-memory reader apply).
    full: bool,
    /// Per stream, the samples held, sorted by (time, file order): a
    /// sample in order is pushed at the back, a late one inserted after
    /// those not later than it (the order of a stable sort by time).
    held: [std::collections::VecDeque<Held>; 6],
    /// Samples held in all streams.
    queued: usize,
    /// Messages read per stream.
    read: [u64; 6],
    /// Samples decoded per stream.
    decoded: [u64; 6],
    /// Last decoded time per stream (for the "not in time order" warning).
    last_in: [f64; 6],
    /// Whether a stream's samples came out of time order.
    pub unsorted: [bool; 6],
    /// Last time given out per stream.
    last_out: [Option<f64>; 6],
    /// Exact repeats of the previous stamp dropped, per stream.
    pub duplicates: [u64; 6],
    counts: Option<MessageCounts>,
    eof: bool,
    /// Why the streamed reading gave up (the log must be read in memory).
    pub fallback: Option<String>,
    /// The first error, repeated to later calls.
    failed: Option<String>,
}

impl<'a> McapStreams<'a> {
    /// Opens `path`; `decode` says which streams (in [`stream::ALL`]
    /// order) are decoded and given out; `counts`, the whole file's message
    /// counts from a first pass, if known.
    pub fn open(
        path: &'a Path,
        opts: &'a ReadOptions,
        decode: [bool; 6],
        counts: Option<MessageCounts>,
    ) -> Result<Self> {
        let topics = STREAMS
            .iter()
            .map(|s| (opts.mapping.topic(s.name()), *s))
            .collect();
        Ok(McapStreams {
            scanner: Scanner::open(path, None)?,
            state: State::new(path, opts),
            topics,
            chans: RefCell::new(Vec::new()),
            all_topics: RefCell::new(BTreeMap::new()),
            decode,
            full: decode.iter().all(|d| *d),
            held: Default::default(),
            queued: 0,
            read: [0; 6],
            decoded: [0; 6],
            last_in: [f64::NEG_INFINITY; 6],
            unsorted: [false; 6],
            last_out: [None; 6],
            duplicates: [0; 6],
            counts,
            eof: false,
            fallback: None,
            failed: None,
        })
    }

    fn give_up(&mut self, why: String) -> Error {
        let e = Error::Other(format!(
            "{}: streamed reading stopped: {why}",
            self.state.path.display()
        ));
        self.fallback = Some(why);
        e
    }

    /// Reads one more message of the log's topics (false at the end).
    fn fill(&mut self) -> Result<bool> {
        let McapStreams {
            scanner,
            state,
            topics,
            chans,
            all_topics,
            decode,
            read,
            ..
        } = self;
        let mut got: Option<Sample> = None;
        let opts = state.opts;
        let more = scanner.pump(
            &mut |info| {
                all_topics
                    .borrow_mut()
                    .insert(info.topic.clone(), info.message_encoding.clone());
                let c = channel_state(topics, info, opts)?;
                let mut w = chans.borrow_mut();
                w.push(c);
                Some(w.len() - 1)
            },
            &mut |h, log_time, data, offset| {
                let w = chans.borrow();
                let c = &w[h];
                let k = c.stream as usize;
                read[k] += 1;
                if decode[k] {
                    got = state.on_message(c, log_time, data, offset)?;
                }
                Ok(())
            },
        )?;
        if let Some(x) = got {
            let k = x.index();
            let t = x.t();
            if !t.is_finite() {
                return Err(self.give_up(format!(
                    "a time that is not finite ({t}) in `{}`",
                    stream::ALL[k]
                )));
            }
            if t < self.last_in[k] {
                self.unsorted[k] = true;
            }
            self.last_in[k] = t;
            if self.last_out[k].is_some_and(|o| t < o) {
                return Err(self.give_up(format!(
                    "a `{}` sample at {t:.6} s came more than {REORDER_WINDOW} samples late \
                     (byte offset {})",
                    stream::ALL[k],
                    self.scanner.fed
                )));
            }
            self.decoded[k] += 1;
            let q = &mut self.held[k];
            let h = Held { t, sample: x };
            if q.back().is_none_or(|b| b.t <= t) {
                q.push_back(h);
            } else {
                let at = q.partition_point(|b| b.t <= t);
                q.insert(at, h);
            }
            self.queued += 1;
        }
        if let Some(c) = self.counts {
            if let Some(k) = (0..6).find(|&k| self.read[k] > c[k]) {
                return Err(self.give_up(format!(
                    "more `{}` messages than the first pass counted",
                    stream::ALL[k]
                )));
            }
        }
        if !more {
            self.eof = true;
            if let Some(c) = self.counts {
                if c != self.read {
                    return Err(self.give_up("fewer messages than the first pass counted".into()));
                }
            }
            if self.full {
                self.state.all_topics = self.all_topics.borrow().clone();
                self.state
                    .check_required(&self.decoded, self.scanner.end.truncated_at)?;
            }
        }
        Ok(more)
    }

    /// The next sample of stream `k` in time order (None at its end).
    fn pop(&mut self, k: usize) -> Result<Option<Sample>> {
        if let Some(e) = &self.failed {
            return Err(Error::Other(e.clone()));
        }
        let r = self.pop_inner(k);
        if let Err(e) = &r {
            self.failed = Some(e.to_string());
        }
        r
    }

    fn pop_inner(&mut self, k: usize) -> Result<Option<Sample>> {
        loop {
            let done = self.eof || self.counts.is_some_and(|c| self.read[k] >= c[k]);
            let n = self.held[k].len();
            if n > REORDER_WINDOW || (done && n > 0) {
                let Some(h) = self.held[k].pop_front() else {
                    continue;
                };
                self.queued -= 1;
                if self.last_out[k] == Some(h.t) {
                    self.duplicates[k] += 1;
                    continue;
                }
                self.last_out[k] = Some(h.t);
                return Ok(Some(h.sample));
            }
            if done {
                return Ok(None);
            }
            if self.queued > MAX_BUFFERED {
                return Err(self.give_up(format!(
                    "more than {MAX_BUFFERED} samples queued while waiting for `{}` \
                     (the file is not in time order across topics)",
                    stream::ALL[k]
                )));
            }
            self.fill()?;
        }
    }

    /// Reads the rest of the file (decoding nothing more); the message
    /// counts per stream of the whole file.
    pub fn drain(&mut self) -> Result<MessageCounts> {
        self.decode = [false; 6];
        while !self.eof {
            self.fill()?;
        }
        Ok(self.read)
    }

    /// The wheel speeds' unit (known once a wheels sample has been decoded).
    pub fn wheel_unit(&self) -> WheelUnit {
        self.state.wheel_unit.unwrap_or_default()
    }

    /// The reading warnings, in `read_log`'s order (before
    /// [`crate::io::checks::finish_log`]'s): a bad summary CRC, the
    /// truncation, skipped bad and no-fix messages, no GPS fixes. Complete
    /// once every stream has been read to its end.
    pub fn warnings(&self) -> Vec<String> {
        let end = &self.scanner.end;
        let mut w = end.warnings.clone();
        w.extend(truncation_warning(
            self.state.path,
            end,
            self.state.messages,
        ));
        w.extend(self.state.decode_warnings());
        w.extend(self.state.no_gps_warning(self.decoded[3]));
        w
    }
}

/// The message counts per stream of an MCAP file as its summary section
/// states them (the Statistics record's per-channel counts, channels
/// mapped to the streams' topics), read from the end of the file without
/// reading its data; None when the file has no summary or statistics, or
/// any problem reading them. Only a hint: [`McapStreams`] checks the counts
/// against the messages it reads and gives up on a mismatch.
pub fn summary_counts(path: &Path, opts: &ReadOptions) -> Option<MessageCounts> {
    use mcap::sans_io::summary_reader::{SummaryReadEvent, SummaryReader, SummaryReaderOptions};
    use std::io::Seek;
    let mut file = File::open(path).ok()?;
    let len = file.metadata().ok()?.len();
    let mut reader = SummaryReader::new_with_options(
        SummaryReaderOptions::default()
            .with_file_size(len)
            .with_record_length_limit(64 << 20),
    );
    while let Some(event) = reader.next_event() {
        match event.ok()? {
            SummaryReadEvent::ReadRequest(need) => {
                let n = file.read(reader.insert(need)).ok()?;
                reader.notify_read(n);
            }
            SummaryReadEvent::SeekRequest(to) => {
                reader.notify_seeked(file.seek(to).ok()?);
            }
        }
    }
    let summary = reader.finish()?;
    let stats = summary.stats.as_ref()?;
    let mut counts = [0u64; 6];
    for (id, ch) in &summary.channels {
        if let Some(k) = STREAMS
            .iter()
            .position(|s| opts.mapping.topic(s.name()) == ch.topic)
        {
            counts[k] += stats.channel_message_counts.get(id).copied().unwrap_or(0);
        }
    }
    Some(counts)
}

/// One stream of a shared [`McapStreams`], with the `peek` / `next` of
/// [`crate::io::csv::CsvStream`].
pub struct McapStream<'a, T> {
    shared: std::rc::Rc<RefCell<McapStreams<'a>>>,
    ahead: crate::io::Lookahead<T>,
}

impl<'a, T: StreamSample> McapStream<'a, T> {
    /// The stream `T` of `shared`.
    pub fn new(shared: std::rc::Rc<RefCell<McapStreams<'a>>>) -> Self {
        McapStream {
            shared,
            ahead: Default::default(),
        }
    }

    /// The next sample of stream `T` from the shared reader.
    fn read(shared: &RefCell<McapStreams<'a>>) -> Result<Option<T>> {
        let s = shared.borrow_mut().pop(T::INDEX)?;
        Ok(s.and_then(T::from_sample))
    }

    /// Exact repeats of the previous stamp dropped so far.
    pub fn duplicates(&self) -> u64 {
        self.shared.borrow().duplicates[T::INDEX]
    }

    /// The next sample without taking it.
    pub fn peek(&mut self) -> Result<Option<&T>> {
        self.ahead.peek(|_| Self::read(&self.shared))
    }

    /// Takes the next sample.
    #[allow(clippy::should_implement_trait)]
    pub fn next(&mut self) -> Result<Option<T>> {
        self.ahead.next(|_| Self::read(&self.shared))
    }
}

/// A bounds-checked little-endian cursor over a record body.
struct Bytes<'a>(&'a [u8]);

impl<'a> Bytes<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        if self.0.len() < n {
            return None;
        }
        let (a, b) = self.0.split_at(n);
        self.0 = b;
        Some(a)
    }
    fn u16(&mut self) -> Option<u16> {
        self.take(2).map(|b| u16::from_le_bytes([b[0], b[1]]))
    }
    fn u32(&mut self) -> Option<u32> {
        self.take(4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    fn u64(&mut self) -> Option<u64> {
        let b = self.take(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Some(u64::from_le_bytes(a))
    }
    fn string(&mut self) -> Option<String> {
        String::from_utf8(self.bytes()?.to_vec()).ok()
    }
    fn bytes(&mut self) -> Option<&'a [u8]> {
        let n = self.u32()? as usize;
        self.take(n)
    }
}

/// Decodes a JSON object's wanted fields into `out` without building a
/// map: each key is looked up among `names`; other keys are skipped. Values
/// must be numbers or null (null = absent). `failed` names the field whose
/// value was being read if decoding fails.
struct JsonFields<'a> {
    names: &'a [String],
    out: &'a mut [Option<f64>],
    failed: &'a mut Option<usize>,
}

impl<'de> DeserializeSeed<'de> for JsonFields<'_> {
    type Value = ();
    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> std::result::Result<(), D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for JsonFields<'_> {
    type Value = ();
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a JSON object")
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> std::result::Result<(), A::Error> {
        while let Some(key) = map.next_key_seed(KeyIndex(self.names))? {
            match key {
                Some(i) => {
                    *self.failed = Some(i);
                    self.out[i] = map.next_value::<Option<f64>>()?;
                    *self.failed = None;
                }
                None => {
                    map.next_value::<IgnoredAny>()?;
                }
            }
        }
        Ok(())
    }
}

/// A JSON key as its index among the wanted names.
struct KeyIndex<'a>(&'a [String]);

impl<'de> DeserializeSeed<'de> for KeyIndex<'_> {
    type Value = Option<usize>;
    fn deserialize<D: serde::Deserializer<'de>>(
        self,
        d: D,
    ) -> std::result::Result<Option<usize>, D::Error> {
        d.deserialize_str(self)
    }
}

impl<'de> Visitor<'de> for KeyIndex<'_> {
    type Value = Option<usize>;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a field name")
    }
    fn visit_str<E: serde::de::Error>(self, v: &str) -> std::result::Result<Option<usize>, E> {
        Ok(self.0.iter().position(|n| n == v))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The slalom sample log written as MCAP (zstd, with a summary).
    fn slalom_mcap(dir: &Path) -> std::path::PathBuf {
        let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("sample-logs/slalom");
        let log = crate::io::csv::read_log_dir(&src, &ReadOptions::default()).unwrap();
        let p = dir.join("slalom.mcap");
        super::super::write::write_log(&log, &p, false, false).unwrap();
        p
    }

    /// Every sample of stream `T`, streamed.
    fn all<T: StreamSample>(m: &std::rc::Rc<RefCell<McapStreams<'_>>>) -> Result<Vec<T>> {
        let mut s = McapStream::<T>::new(m.clone());
        let mut out = Vec::new();
        while let Some(x) = s.next()? {
            out.push(x);
        }
        Ok(out)
    }

    #[test]
    fn streamed_samples_equal_the_in_memory_log_and_the_summary_counts_the_messages() {
        let d = tempfile::tempdir().unwrap();
        let p = slalom_mcap(d.path());
        let opts = ReadOptions::default();
        let log = read_log(&p, &opts).unwrap();
        // Counts by reading the file, and as the summary states them: the
        // sample counts of the log (no repeats, no bad messages).
        let m = McapStreams::open(&p, &opts, [false; 6], None).unwrap();
        let counted = std::cell::RefCell::new(m).borrow_mut().drain().unwrap();
        let n = |v: usize| v as u64;
        let expect = [
            n(log.imu.len()),
            n(log.wheels.len()),
            n(log.steering.len()),
            n(log.gps.len()),
            n(log.road.len()),
            n(log.truth.len()),
        ];
        assert_eq!(counted, expect);
        assert_eq!(summary_counts(&p, &opts), Some(expect));
        let m = std::rc::Rc::new(RefCell::new(
            McapStreams::open(&p, &opts, [true; 6], Some(expect)).unwrap(),
        ));
        // Read one stream after the other: the others are queued meanwhile.
        assert_eq!(all::<ImuSample>(&m).unwrap(), log.imu);
        assert_eq!(all::<WheelSample>(&m).unwrap(), log.wheels);
        assert_eq!(all::<SteeringSample>(&m).unwrap(), log.steering);
        assert_eq!(all::<GpsFix>(&m).unwrap(), log.gps);
        assert_eq!(all::<RefSample>(&m).unwrap(), log.truth);
        m.borrow_mut().drain().unwrap();
        assert_eq!(m.borrow().fallback, None);
        assert_eq!(m.borrow().warnings(), log.warnings);
    }

    #[test]
    fn counts_that_do_not_match_the_file_stop_the_stream() {
        let d = tempfile::tempdir().unwrap();
        let p = slalom_mcap(d.path());
        let opts = ReadOptions::default();
        let c = summary_counts(&p, &opts).unwrap();
        // One IMU message fewer stated than there are: found on the extra one.
        let mut fewer = c;
        fewer[0] -= 1;
        let m = std::rc::Rc::new(RefCell::new(
            McapStreams::open(&p, &opts, [true; 6], Some(fewer)).unwrap(),
        ));
        // The IMU stream ends one short; reading on finds the extra one.
        assert_eq!(all::<ImuSample>(&m).unwrap().len() as u64, fewer[0]);
        assert!(m.borrow_mut().drain().is_err());
        let why = m.borrow().fallback.clone().unwrap();
        assert!(why.contains("more `imu` messages"), "{why}");
        // One more stated than there are: found at the end of the file.
        let mut more = c;
        more[0] += 1;
        let m = std::rc::Rc::new(RefCell::new(
            McapStreams::open(&p, &opts, [true; 6], Some(more)).unwrap(),
        ));
        assert!(all::<ImuSample>(&m).is_err());
        let why = m.borrow().fallback.clone().unwrap();
        assert!(why.contains("fewer messages"), "{why}");
    }

    #[test]
    fn a_sample_later_than_the_window_stops_the_stream() {
        // One JSON IMU topic, 100 messages 10 ms apart, written in this
        // order: the 10th after the 80th (70 places late), or after the
        // 30th (20 places late, within the window).
        let dir = tempfile::tempdir().unwrap();
        let write = |name: &str, to: usize| {
            let mut order: Vec<usize> = (0..100).collect();
            let x = order.remove(10);
            order.insert(to, x);
            let p = dir.path().join(name);
            let f = std::io::BufWriter::new(File::create(&p).unwrap());
            let mut w = mcap::WriteOptions::new().create(f).unwrap();
            let ch = w.add_channel(0, "/imu", "json", &BTreeMap::new()).unwrap();
            for i in order {
                let t = 1_000_000_000 + i as u64 * 10_000_000;
                let header = mcap::records::MessageHeader {
                    channel_id: ch,
                    sequence: 0,
                    log_time: t,
                    publish_time: t,
                };
                let data = format!(r#"{{"ay":{i},"gz":0}}"#);
                w.write_to_known_channel(&header, data.as_bytes()).unwrap();
            }
            w.finish().unwrap();
            p
        };
        let opts = ReadOptions::default();
        let p = write("within.mcap", 30);
        let m = std::rc::Rc::new(RefCell::new(
            McapStreams::open(&p, &opts, [true; 6], summary_counts(&p, &opts)).unwrap(),
        ));
        let v = all::<ImuSample>(&m).unwrap();
        assert!(v.iter().enumerate().all(|(i, s)| s.ay == i as f64));
        assert!(m.borrow().unsorted[0]);
        let p = write("late.mcap", 80);
        let m = std::rc::Rc::new(RefCell::new(
            McapStreams::open(&p, &opts, [true; 6], summary_counts(&p, &opts)).unwrap(),
        ));
        let e = all::<ImuSample>(&m).unwrap_err().to_string();
        assert!(e.contains("more than 32 samples late"), "{e}");
        assert!(m.borrow().fallback.is_some());
    }
}
