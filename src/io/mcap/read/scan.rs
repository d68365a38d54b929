//! The record scanner: the `mcap` crate's [`LinearReader`] over the file,
//! Schema, Channel and Message records parsed by the crate
//! ([`mcap::parse_record`]), every other record skipped unparsed.

use mcap::records::Record;

use super::*;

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

pub(super) fn mcap_err(path: &Path, offset: u64, message: impl Into<String>) -> Error {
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
pub(super) fn scan_source<H: Copy>(
    path: &Path,
    bytes: Option<&[u8]>,
    mut select: impl FnMut(&ChannelInfo) -> Option<H>,
    mut on_message: impl FnMut(H, u64, &[u8], u64) -> Result<()>,
) -> Result<ScanEnd> {
    let mut scanner = Scanner::open(path, bytes)?;
    while scanner.pump(&mut select, &mut on_message)? {}
    Ok(scanner.end)
}

pub(super) fn malformed(path: &Path, what: &str, offset: u64, e: &McapError) -> Error {
    mcap_err(path, offset, format!("malformed {what} record ({e})"))
}

/// Callback of [`scan`] for one message: (handle, log_time ns, data, byte offset).
pub(super) type OnMessage<'a, H> = dyn FnMut(H, u64, &[u8], u64) -> Result<()> + 'a;

/// The front-to-back scan of one MCAP file, pulled a message at a time
/// ([`Scanner::pump`]): the one reading loop of [`scan`] (the in-memory
/// reader) and of [`McapStreams`] (the streamed one), so both see the same
/// records, errors and byte offsets.
pub(crate) struct Scanner<'a, H> {
    pub(super) path: std::path::PathBuf,
    pub(super) src: Box<dyn Read + 'a>,
    pub(super) reader: LinearReader,
    pub(super) schemas: HashMap<u16, (String, String, Option<String>)>,
    pub(super) channels: HashMap<u16, Option<H>>,
    /// How the scan ended (filled as it goes).
    pub end: ScanEnd,
    /// Bytes handed to the reader so far.
    pub(super) fed: u64,
    pub(super) done: bool,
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
        // `inner_record_longer_than_its_uncompressed_chunk_is_an_error_not_a_crash`
        // and docs/upstream/mcap-unchecked-subtraction.md).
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

    pub(super) fn pump_inner(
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
                    let what = match opcode {
                        op::DATA_END => {
                            end.seen_data_end = true;
                            continue;
                        }
                        op::SCHEMA => "schema",
                        op::CHANNEL => "channel",
                        op::MESSAGE => "message",
                        _ => continue,
                    };
                    let record = mcap::parse_record(opcode, data)
                        .map_err(|e| malformed(path, what, offset, &e))?;
                    match record {
                        Record::Schema { header, data } => {
                            let text = std::str::from_utf8(&data).ok().map(str::to_string);
                            schemas.entry(header.id).or_insert((
                                header.name,
                                header.encoding,
                                text,
                            ));
                        }
                        Record::Channel(ch) => {
                            if let std::collections::hash_map::Entry::Vacant(slot) =
                                channels.entry(ch.id)
                            {
                                let found = schemas.get(&ch.schema_id);
                                let schema = match ch.schema_id {
                                    0 => Ok(None),
                                    id => found
                                        .map(|(n, e, _)| Some((n.clone(), e.clone())))
                                        .ok_or(id),
                                };
                                let schema_text = found.and_then(|s| s.2.clone());
                                slot.insert(select(&ChannelInfo {
                                    topic: ch.topic,
                                    message_encoding: ch.message_encoding,
                                    schema,
                                    schema_text,
                                }));
                            }
                        }
                        Record::Message { header, data } => {
                            let channel = header.channel_id;
                            match channels.get(&channel) {
                                Some(Some(h)) => {
                                    on_message(*h, header.log_time, &data, offset)?;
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
