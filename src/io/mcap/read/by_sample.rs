//! The log a sample at a time, for the streamed forward pass: one
//! [`McapStream`] per topic over a shared [`McapStreams`], each stream's
//! time order restored within a bounded window.

use super::*;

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

    /// Its stream.
    pub(super) fn stream(&self) -> Stream {
        match self {
            Sample::Imu(_) => Stream::Imu,
            Sample::Wheels(_) => Stream::Wheels,
            Sample::Steering(_) => Stream::Steering,
            Sample::Gps(_) => Stream::Gps,
            Sample::Road(_) => Stream::Road,
            Sample::Truth(_) => Stream::Truth,
        }
    }

    pub(super) fn push_to<I: ImuReading>(self, log: &mut Log<I>) {
        match self {
            Sample::Imu(x) => log.imu.push(I::from(x)),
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
    /// The stream.
    const STREAM: StreamId;
    /// The sample, if `s` is one of this stream.
    fn from_sample(s: Sample) -> Option<Self>;
}

macro_rules! stream_sample {
    ($t:ty, $v:ident) => {
        impl StreamSample for $t {
            const STREAM: StreamId = StreamId::$v;
            fn from_sample(s: Sample) -> Option<Self> {
                match s {
                    Sample::$v(x) => Some(x),
                    _ => None,
                }
            }
        }
    };
}
stream_sample!(ImuSample, Imu);
stream_sample!(WheelSample, Wheels);
stream_sample!(SteeringSample, Steering);
stream_sample!(GpsFix, Gps);
stream_sample!(RoadSample, Road);
stream_sample!(RefSample, Truth);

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
pub(super) struct Held {
    t: f64,
    sample: Sample,
}

/// Per stream counts of a whole file: messages on the stream's topic
/// (decoded or not), from a first pass ([`McapStreams::drain`]).
pub type MessageCounts = PerStream<u64>;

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
    decode: PerStream<bool>,
    /// Whether every stream was asked for (then the end-of-file checks of
    /// the in-memory reader apply).
    full: bool,
    /// Per stream, the samples held, sorted by (time, file order): a
    /// sample in order is pushed at the back, a late one inserted after
    /// those not later than it (the order of a stable sort by time).
    held: PerStream<std::collections::VecDeque<Held>>,
    /// Samples held in all streams.
    queued: usize,
    /// Messages read per stream.
    read: PerStream<u64>,
    /// Samples decoded per stream.
    decoded: PerStream<u64>,
    /// Last decoded time per stream (for the "not in time order" warning).
    last_in: PerStream<f64>,
    /// Whether a stream's samples came out of time order.
    pub unsorted: PerStream<bool>,
    /// Last time given out per stream.
    last_out: PerStream<Option<f64>>,
    /// Exact repeats of the previous stamp dropped, per stream.
    pub duplicates: PerStream<u64>,
    counts: Option<MessageCounts>,
    eof: bool,
    /// Why the streamed reading gave up (the log must be read in memory).
    pub fallback: Option<String>,
    /// The first error, repeated to later calls.
    failed: Option<String>,
}

impl<'a> McapStreams<'a> {
    /// Opens `path`; `decode` says which streams are decoded and given out; `counts`, the whole file's message
    /// counts from a first pass, if known.
    pub fn open(
        path: &'a Path,
        opts: &'a ReadOptions,
        decode: PerStream<bool>,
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
            full: decode.iter().all(|(_, d)| *d),
            held: Default::default(),
            queued: 0,
            read: Default::default(),
            decoded: Default::default(),
            last_in: PerStream::splat(f64::NEG_INFINITY),
            unsorted: Default::default(),
            last_out: Default::default(),
            duplicates: Default::default(),
            counts,
            eof: false,
            fallback: None,
            failed: None,
        })
    }

    pub(super) fn give_up(&mut self, why: String) -> Error {
        self.fallback = Some(why.clone());
        Error::StreamingStopped {
            path: self.state.path.to_path_buf(),
            why,
        }
    }

    /// Reads one more message of the log's topics (false at the end).
    pub(super) fn fill(&mut self) -> Result<bool> {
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
                let k = c.stream;
                read[k] += 1;
                if decode[k] {
                    got = state.on_message(c, log_time, data, offset)?;
                }
                Ok(())
            },
        )?;
        if let Some(x) = got {
            let k = x.stream();
            let t = x.t();
            if !t.is_finite() {
                return Err(
                    self.give_up(format!("a time that is not finite ({t}) in `{}`", k.name()))
                );
            }
            if t < self.last_in[k] {
                self.unsorted[k] = true;
            }
            self.last_in[k] = t;
            if self.last_out[k].is_some_and(|o| t < o) {
                return Err(self.give_up(format!(
                    "a `{}` sample at {t:.6} s came more than {REORDER_WINDOW} samples late \
                     (byte offset {})",
                    k.name(),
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
            if let Some(k) = Stream::ALL.into_iter().find(|&k| self.read[k] > c[k]) {
                return Err(self.give_up(format!(
                    "more `{}` messages than the first pass counted",
                    k.name()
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
    pub(super) fn pop(&mut self, k: Stream) -> Result<Option<Sample>> {
        if let Some(e) = &self.failed {
            return Err(Error::Other(e.clone()));
        }
        let r = self.pop_inner(k);
        if let Err(e) = &r {
            self.failed = Some(e.to_string());
        }
        r
    }

    pub(super) fn pop_inner(&mut self, k: Stream) -> Result<Option<Sample>> {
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
                    k.name()
                )));
            }
            self.fill()?;
        }
    }

    /// Reads the rest of the file (decoding nothing more); the message
    /// counts per stream of the whole file.
    pub fn drain(&mut self) -> Result<MessageCounts> {
        self.decode = PerStream::splat(false);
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
        w.extend(self.state.no_gps_warning(self.decoded[Stream::Gps]));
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
    let mut counts = MessageCounts::default();
    for (id, ch) in &summary.channels {
        if let Some(k) = STREAMS
            .into_iter()
            .find(|s| opts.mapping.topic(s.name()) == ch.topic)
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
    pub(super) fn read(shared: &RefCell<McapStreams<'a>>) -> Result<Option<T>> {
        let s = shared.borrow_mut().pop(T::STREAM)?;
        Ok(s.and_then(T::from_sample))
    }

    /// Exact repeats of the previous stamp dropped so far.
    pub fn duplicates(&self) -> u64 {
        self.shared.borrow().duplicates[T::STREAM]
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The slalom sample log written as MCAP (zstd, with a summary).
    fn slalom_mcap(dir: &Path) -> std::path::PathBuf {
        let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("sample-logs/slalom");
        let log = crate::io::csv::read_log_dir(&src, &ReadOptions::default()).unwrap();
        let p = dir.join("slalom.mcap");
        crate::io::mcap::write::write_log(&log, &p, false, false).unwrap();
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
        let m = McapStreams::open(&p, &opts, PerStream::splat(false), None).unwrap();
        let counted = std::cell::RefCell::new(m).borrow_mut().drain().unwrap();
        let expect = PerStream::from_fn(|k| log.times(k.name()).len() as u64);
        assert_eq!(counted, expect);
        assert_eq!(summary_counts(&p, &opts), Some(expect));
        let m = std::rc::Rc::new(RefCell::new(
            McapStreams::open(&p, &opts, PerStream::splat(true), Some(expect)).unwrap(),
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
        fewer[Stream::Imu] -= 1;
        let m = std::rc::Rc::new(RefCell::new(
            McapStreams::open(&p, &opts, PerStream::splat(true), Some(fewer)).unwrap(),
        ));
        // The IMU stream ends one short; reading on finds the extra one.
        assert_eq!(
            all::<ImuSample>(&m).unwrap().len() as u64,
            fewer[Stream::Imu]
        );
        assert!(m.borrow_mut().drain().is_err());
        let why = m.borrow().fallback.clone().unwrap();
        assert!(why.contains("more `imu` messages"), "{why}");
        // One more stated than there are: found at the end of the file.
        let mut more = c;
        more[Stream::Imu] += 1;
        let m = std::rc::Rc::new(RefCell::new(
            McapStreams::open(&p, &opts, PerStream::splat(true), Some(more)).unwrap(),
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
            McapStreams::open(&p, &opts, PerStream::splat(true), summary_counts(&p, &opts))
                .unwrap(),
        ));
        let v = all::<ImuSample>(&m).unwrap();
        assert!(v.iter().enumerate().all(|(i, s)| s.ay == i as f64));
        assert!(m.borrow().unsorted[Stream::Imu]);
        let p = write("late.mcap", 80);
        let m = std::rc::Rc::new(RefCell::new(
            McapStreams::open(&p, &opts, PerStream::splat(true), summary_counts(&p, &opts))
                .unwrap(),
        ));
        let e = all::<ImuSample>(&m).unwrap_err().to_string();
        assert!(e.contains("more than 32 samples late"), "{e}");
        assert!(m.borrow().fallback.is_some());
    }
}
