//! The data records of a CSV file: the fast line reader ([`Records`]),
//! csv-core for quoted records, and [`CsvInput`] turning records into rows.

use super::*;

/// Where the data records of a [`CsvInput`] come from: the fast line
/// reader, or (tests only) the csv crate's reader it must agree with.
// Outside the tests `Fast` is the only variant: boxing it would only add
// an indirection.
#[allow(clippy::large_enum_variant)]
pub(super) enum Engine {
    Fast(Records),
    #[cfg(test)]
    Csv(Box<CsvRecords>),
}

impl Engine {
    /// The next data record: `Some(line)` (the line csv reports for it),
    /// None at the end of the input.
    pub(super) fn next(&mut self, path: &Path) -> Result<Option<u64>> {
        match self {
            Engine::Fast(r) => r.next().map_err(|e| Error::io(path, e)),
            #[cfg(test)]
            Engine::Csv(r) => r.next(path),
        }
    }

    /// The bytes and cell ranges of the record [`Engine::next`] gave.
    pub(super) fn record(&self) -> (&[u8], &[(usize, usize)]) {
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
pub(super) struct CsvRecords {
    reader: ::csv::Reader<Box<dyn Read>>,
    rec: ::csv::ByteRecord,
    cells: Vec<(usize, usize)>,
    /// The whole input, for the line of a record's first byte.
    text: Vec<u8>,
}

#[cfg(test)]
impl CsvRecords {
    pub(super) fn next(&mut self, path: &Path) -> Result<Option<u64>> {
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
        // csv's position is where its read started: before the empty and
        // comment lines and the `\n` of a `\r\n` it dropped. The line is
        // that of the record's first byte.
        let mut at = self.rec.position().map_or(0, |p| p.byte() as usize);
        while let Some(&c) = self.text.get(at) {
            match c {
                b'\r' | b'\n' => at += 1,
                b'#' => {
                    at += self.text[at..]
                        .iter()
                        .position(|&c| c == b'\n')
                        .map_or(self.text.len() - at, |i| i + 1)
                }
                _ => break,
            }
        }
        let at = at.min(self.text.len());
        Ok(Some(
            1 + self.text[..at].iter().filter(|&&c| c == b'\n').count() as u64,
        ))
    }
}

/// Passes the bytes of a reader through and keeps a copy of them: the csv
/// crate reads the header through it, and [`Records`] takes over the bytes
/// after the header from the copy.
pub(super) struct Recorder {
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
pub(super) const BUFFER: usize = 1 << 16;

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
/// Line numbers are those of a record's first byte: 1 plus the number of
/// `\n` bytes before it, comment and empty lines and the `\n` of a `\r\n`
/// ending the previous record included (csv's `Position::line` counts only
/// up to the end of the previous record, one too low in every record after
/// a `\r\n`, which error messages named).
pub(super) struct Records {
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
    pub(super) fn new(rec: Recorder, byte: u64, line: u64) -> Records {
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
    pub(super) fn fill(&mut self) -> std::io::Result<bool> {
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
    pub(super) fn next(&mut self) -> std::io::Result<Option<u64>> {
        if self.done {
            return Ok(None);
        }
        // What csv-core drops at the start of a record; the record's line
        // is the one its first byte is on, counted after what was dropped.
        let mut line;
        loop {
            line = self.line;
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
    pub(super) fn quoted(&mut self) -> std::io::Result<bool> {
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
    pub(super) fn record(&self) -> (&[u8], &[(usize, usize)]) {
        let data = if self.in_out {
            &self.out[..]
        } else {
            &self.buf[self.rec_start..]
        };
        (data, &self.cells)
    }
}

impl CsvInput {
    /// Opens `path` and reads its header.
    pub(super) fn open(path: &Path, stream: &'static str) -> Result<Self> {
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
    pub(super) fn from_reader(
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
    pub(super) fn from_reader_csv_crate(
        input: Box<dyn Read>,
        size: u64,
        path: &Path,
        stream: &'static str,
    ) -> Result<Self> {
        let mut input = input;
        let mut text = Vec::new();
        input
            .read_to_end(&mut text)
            .map_err(|e| Error::io(path, e))?;
        let mut reader = csv_builder()
            .from_reader(Box::new(std::io::Cursor::new(text.clone())) as Box<dyn Read>);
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
                text,
            })),
            size,
        })
    }

    /// Finds canonical column `column`; Ok(None) when it is absent and not mapped.
    pub(super) fn find(&self, mapping: &Mapping, column: &str) -> Result<Option<Col>> {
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
                    found: info.headers.clone(),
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
    pub(super) fn require(&self, mapping: &Mapping, column: &str) -> Result<Col> {
        self.find(mapping, column)?
            .ok_or_else(|| Error::MissingColumn {
                path: self.info.path.clone(),
                column: column.to_string(),
                found: self.info.headers.clone(),
            })
    }

    /// Reads the next data row that parses (skipping bad ones with
    /// `skip_bad_rows`, counted in `bad`), checking the field count and that
    /// time (`time_of` of a parsed row) does not go below `previous`; None
    /// at the end of the file. The one row step of [`CsvInput::rows`] and
    /// [`CsvStream`].
    pub(super) fn next_item<T>(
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
    pub(super) fn rows<T>(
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
