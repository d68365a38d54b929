//! Fixed-size records of `f64` spilled to a temporary file and read back
//! from the last to the first: the storage of the RTS smoothers' forward
//! steps on long logs (issue 16 item 2), so that their memory does not grow
//! with the log.
//!
//! The file is anonymous (`tempfile::tempfile_in` under
//! [`std::env::temp_dir`], which honours `TMPDIR`): on Linux it is opened
//! with `O_TMPFILE`, elsewhere it is unlinked as soon as it is created, so
//! it has no name that could be left behind. The operating system frees it
//! when the file is closed (the [`SpillWriter`] or [`SpillReader`] dropped,
//! on success and on error) or when the process ends for any reason
//! (SIGINT, SIGTERM, a crash).
//!
//! Records are written as little-endian `f64` bit patterns
//! (`f64::to_le_bytes`), so what is read back is bit for bit what was
//! written, and a smoother that reads its steps from the file computes the
//! same numbers as one that keeps them in memory.
//!
//! A write that fails (a full disk: `ENOSPC`, or a file size limit) is kept
//! and returned by [`SpillWriter::finish`] as [`Error::Spill`], naming the
//! directory and the size the file was expected to reach; later records are
//! dropped. The forward pass therefore needs no error path of its own.
use std::fs::File;
use std::io::{BufWriter, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// Bytes buffered before a write to the file.
const WRITE_BUFFER_BYTES: usize = 1 << 20;

/// Records read per block by [`SpillReader`].
pub const READ_BLOCK_RECORDS: usize = 4096;

/// When the smoothers spill their forward steps to a temporary file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SpillPolicy {
    /// A pass spills when it expects more steps than this (IMU samples and
    /// fixes for the dynamics UKF, dynamics states for the navigation KF);
    /// `None` never spills. 0 spills every pass (tests).
    pub above_steps: Option<usize>,
}

/// Steps above which a smoother spills by default: 2¹⁸ IMU samples, 44 min
/// at 100 Hz. Below it the steps take at most a few hundred MB of memory
/// and stay there; above it they go to the disk.
pub const DEFAULT_SPILL_ABOVE_STEPS: usize = 1 << 18;

impl Default for SpillPolicy {
    fn default() -> Self {
        SpillPolicy {
            above_steps: Some(DEFAULT_SPILL_ABOVE_STEPS),
        }
    }
}

impl SpillPolicy {
    /// Whether a pass of `steps` expected steps spills.
    pub fn spills(&self, steps: usize) -> bool {
        self.above_steps.is_some_and(|n| steps > n)
    }
}

/// A value stored as a fixed number of `f64` ([`SpillRecord::LEN`]).
pub trait SpillRecord: Sized {
    /// Number of `f64` in one record.
    const LEN: usize;
    /// Writes the record into `out` (`out.len() == LEN`).
    fn store(&self, out: &mut [f64]);
    /// Reads a record back from `src` (`src.len() == LEN`).
    fn load(src: &[f64]) -> Self;
}

/// The writing side: records appended in order to an anonymous temporary
/// file.
pub struct SpillWriter<W: Write = File> {
    out: BufWriter<W>,
    /// The directory the file is in (for the error message).
    dir: PathBuf,
    /// Record length, f64.
    len: usize,
    records: usize,
    /// Records expected in all, for the error message.
    expected: usize,
    /// Scratch for one record.
    scratch: Vec<f64>,
    /// The first write error; later records are dropped.
    failed: Option<std::io::Error>,
}

impl SpillWriter<File> {
    /// A writer of records of `len` f64, expecting about `expected` of
    /// them, to a new anonymous file under the temporary directory.
    pub fn new(len: usize, expected: usize) -> Result<Self> {
        let dir = std::env::temp_dir();
        match tempfile::tempfile_in(&dir) {
            Ok(f) => Ok(SpillWriter::on(f, dir, len, expected)),
            Err(e) => Err(spill_error(&dir, e, expected, len)),
        }
    }

    /// Flushes the file and returns its reader; the first write error, if
    /// any, as [`Error::Spill`].
    pub fn finish(self) -> Result<SpillReader> {
        let SpillWriter {
            out,
            dir,
            len,
            records,
            expected,
            failed,
            ..
        } = self;
        let need = expected.max(records);
        if let Some(e) = failed {
            return Err(spill_error(&dir, e, need, len));
        }
        let file = out
            .into_inner()
            .map_err(|e| spill_error(&dir, e.into_error(), need, len))?;
        Ok(SpillReader {
            file,
            dir,
            len,
            records,
            block: Vec::new(),
            in_block: 0,
        })
    }
}

impl<W: Write> SpillWriter<W> {
    /// A writer on `out` (any sink: tests give one that fails), in `dir`.
    pub fn on(out: W, dir: PathBuf, len: usize, expected: usize) -> Self {
        SpillWriter {
            out: BufWriter::with_capacity(WRITE_BUFFER_BYTES, out),
            dir,
            len,
            records: 0,
            expected,
            scratch: vec![0.0; len],
            failed: None,
        }
    }

    /// Appends one record (dropped once a write has failed).
    pub fn push<R: SpillRecord>(&mut self, r: &R) {
        debug_assert_eq!(R::LEN, self.len);
        if self.failed.is_some() {
            return;
        }
        r.store(&mut self.scratch);
        let mut bytes = [0u8; 8];
        for v in &self.scratch {
            bytes.copy_from_slice(&v.to_le_bytes());
            if let Err(e) = self.out.write_all(&bytes) {
                self.failed = Some(e);
                return;
            }
        }
        self.records += 1;
    }

    /// Records appended so far.
    pub fn records(&self) -> usize {
        self.records
    }

    /// The first write error as [`Error::Spill`], after flushing; for a
    /// writer on another sink than a file (tests).
    pub fn check(mut self) -> Result<()> {
        let need = self.expected.max(self.records);
        if let Some(e) = self.failed.take() {
            return Err(spill_error(&self.dir, e, need, self.len));
        }
        self.out
            .flush()
            .map_err(|e| spill_error(&self.dir, e, need, self.len))
    }
}

/// The reading side: records from the last to the first, a block of
/// [`READ_BLOCK_RECORDS`] at a time.
pub struct SpillReader {
    file: File,
    dir: PathBuf,
    len: usize,
    /// Records not yet read.
    records: usize,
    /// The current block as f64.
    block: Vec<f64>,
    /// Records of `block` not yet returned.
    in_block: usize,
}

impl SpillReader {
    /// Records not yet read.
    pub fn remaining(&self) -> usize {
        self.records + self.in_block
    }

    /// The next record from the end (None when all are read).
    pub fn next_back<R: SpillRecord>(&mut self) -> Result<Option<R>> {
        if self.in_block == 0 {
            if self.records == 0 {
                return Ok(None);
            }
            self.read_block()?;
        }
        self.in_block -= 1;
        let i = self.in_block * self.len;
        Ok(Some(R::load(&self.block[i..i + self.len])))
    }

    /// Reads the block of records before the ones read so far.
    fn read_block(&mut self) -> Result<()> {
        let n = self.records.min(READ_BLOCK_RECORDS);
        let first = self.records - n;
        let rec_bytes = (self.len * 8) as u64;
        let mut bytes = vec![0u8; n * self.len * 8];
        let read = self
            .file
            .seek(SeekFrom::Start(first as u64 * rec_bytes))
            .and_then(|_| self.file.read_exact(&mut bytes));
        if let Err(e) = read {
            return Err(Error::io(self.dir.join("(rcv-est smoother spill)"), e));
        }
        self.block.clear();
        self.block.extend(
            bytes
                .chunks_exact(8)
                .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8]))),
        );
        self.records = first;
        self.in_block = n;
        Ok(())
    }
}

/// A finished file read many times, a block at a time in any order, by
/// positional reads: its clones share it (the output rows of a long log,
/// written once and read by each writer and by the scoring,
/// [`Spilled`]). The file is freed when the last
/// clone is dropped.
#[derive(Debug, Clone)]
pub struct SpillFile {
    file: std::sync::Arc<File>,
    dir: PathBuf,
    len: usize,
    records: usize,
}

impl SpillReader {
    /// The whole file as a [`SpillFile`] (whatever this reader has read).
    pub fn into_file(self) -> SpillFile {
        SpillFile {
            records: self.records + self.in_block,
            file: std::sync::Arc::new(self.file),
            dir: self.dir,
            len: self.len,
        }
    }
}

impl SpillFile {
    /// Records in the file.
    pub fn records(&self) -> usize {
        self.records
    }

    /// Records `first .. first + n` (within the file), first to last,
    /// appended to `out`.
    pub fn read_block<R: SpillRecord>(
        &self,
        first: usize,
        n: usize,
        out: &mut Vec<R>,
    ) -> Result<()> {
        debug_assert!(first + n <= self.records);
        let rec_bytes = self.len * 8;
        let mut bytes = vec![0u8; n * rec_bytes];
        read_at(&self.file, &mut bytes, (first * rec_bytes) as u64)
            .map_err(|e| Error::io(self.dir.join("(rcv-est rows spill)"), e))?;
        let mut vals = vec![0.0; self.len];
        out.reserve(n);
        for rec in bytes.chunks_exact(rec_bytes) {
            for (v, c) in vals.iter_mut().zip(rec.chunks_exact(8)) {
                *v = f64::from_le_bytes(c.try_into().unwrap_or([0; 8]));
            }
            out.push(R::load(&vals));
        }
        Ok(())
    }
}

/// Records of a pass spilled in the order it made them: in time order (a
/// forward pass's states), or the last first (a backward pass's smoothed
/// states and output rows). Read back in time order
/// ([`Spilled::in_time_order`]) or as written ([`Spilled::as_written`]),
/// a block of [`READ_BLOCK_RECORDS`] at a time, as often as needed.
/// Clones share the file.
#[derive(Debug)]
pub struct Spilled<R> {
    file: SpillFile,
    /// Written from the last in time to the first.
    last_first: bool,
    record: std::marker::PhantomData<fn() -> R>,
}

impl<R> Clone for Spilled<R> {
    fn clone(&self) -> Self {
        Spilled {
            file: self.file.clone(),
            last_first: self.last_first,
            record: std::marker::PhantomData,
        }
    }
}

impl<R: SpillRecord> Spilled<R> {
    /// The records of `file`, written in time order.
    pub fn in_order(file: SpillFile) -> Self {
        Spilled {
            file,
            last_first: false,
            record: std::marker::PhantomData,
        }
    }

    /// The records of `file`, written from the last in time to the first.
    pub fn last_first(file: SpillFile) -> Self {
        Spilled {
            last_first: true,
            ..Self::in_order(file)
        }
    }

    /// Number of records.
    pub fn len(&self) -> usize {
        self.file.records()
    }

    /// Whether there is no record.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The records first to last in time.
    pub fn in_time_order(&self) -> ReadBlocks<'_, R> {
        self.read(self.last_first)
    }

    /// The records in the order written.
    pub fn as_written(&self) -> ReadBlocks<'_, R> {
        self.read(false)
    }

    /// The records last to first in time.
    pub fn in_reverse_time_order(&self) -> ReadBlocks<'_, R> {
        self.read(!self.last_first)
    }

    fn read(&self, from_end: bool) -> ReadBlocks<'_, R> {
        ReadBlocks {
            file: &self.file,
            block: Vec::new(),
            left: self.len(),
            from_end,
        }
    }

    /// `f` over the records in time order, as an iterator that ends at the
    /// first read error, which is then returned instead of `f`'s result:
    /// for callers that take an iterator of records, not of results.
    pub fn read_in_time_order<T>(
        &self,
        f: impl FnOnce(&mut dyn Iterator<Item = R>) -> T,
    ) -> Result<T> {
        let mut failed = None;
        let mut each = self
            .in_time_order()
            .map_while(|r| r.map_err(|e| failed = Some(e)).ok());
        let out = f(&mut each);
        drop(each);
        match failed {
            Some(e) => Err(e),
            None => Ok(out),
        }
    }

    /// Records `first .. first + n` in time order (within the file),
    /// appended to `out` in that order: random access by time index.
    pub fn block_in_time_order(&self, first: usize, n: usize, out: &mut Vec<R>) -> Result<()> {
        if !self.last_first {
            return self.file.read_block(first, n, out);
        }
        let start = out.len();
        self.file.read_block(self.len() - first - n, n, out)?;
        out[start..].reverse();
        Ok(())
    }

    /// Calls `f` on every record in time order; stops at its first error
    /// (or a read error of the file).
    pub fn for_each(&self, mut f: impl FnMut(&R) -> Result<()>) -> Result<()> {
        for r in self.in_time_order() {
            f(&r?)?;
        }
        Ok(())
    }

    /// The records in time order, held.
    pub fn load(&self) -> Result<Vec<R>> {
        let mut out = Vec::with_capacity(self.len());
        for r in self.in_time_order() {
            out.push(r?);
        }
        Ok(out)
    }
}

/// The records of a [`Spilled`] one at a time (a read error ends it).
pub struct ReadBlocks<'a, R> {
    file: &'a SpillFile,
    /// The current block, in the order its records are handed out from
    /// its end.
    block: Vec<R>,
    /// Records of the file not yet read into a block.
    left: usize,
    /// From the file's end (time order) or from its start (as written).
    from_end: bool,
}

impl<R: SpillRecord> Iterator for ReadBlocks<'_, R> {
    type Item = Result<R>;

    fn next(&mut self) -> Option<Result<R>> {
        if self.block.is_empty() {
            if self.left == 0 {
                return None;
            }
            let n = self.left.min(READ_BLOCK_RECORDS);
            let total = self.file.records();
            let first = if self.from_end {
                self.left - n
            } else {
                total - self.left
            };
            if let Err(e) = self.file.read_block(first, n, &mut self.block) {
                self.left = 0;
                self.block.clear();
                return Some(Err(e));
            }
            if !self.from_end {
                self.block.reverse();
            }
            self.left -= n;
        }
        self.block.pop().map(Ok)
    }
}

/// Records of unknown number made in time order: held in memory while
/// `policy` would not spill that many, moved to a temporary file once it
/// would ([`SpillPolicy::spills`]), so that a long stream is never held
/// whole.
pub enum Store<R> {
    Held(Vec<R>, SpillPolicy),
    Spilled(SpillWriter),
}

impl<R: SpillRecord> Store<R> {
    /// An empty store.
    pub fn new(policy: SpillPolicy) -> Self {
        Store::Held(Vec::new(), policy)
    }

    /// An empty store for about `expected` records: in a temporary file
    /// from the start when `policy` spills that many, else with room for
    /// them reserved (the error: a file that could not be made).
    pub fn expecting(policy: SpillPolicy, expected: usize) -> Result<Self> {
        if policy.spills(expected) {
            Ok(Store::Spilled(SpillWriter::new(R::LEN, expected)?))
        } else {
            Ok(Store::Held(Vec::with_capacity(expected), policy))
        }
    }

    /// Appends a record (the error: a temporary file that could not be made).
    pub fn push(&mut self, r: R) -> Result<()> {
        match self {
            Store::Held(v, policy) => {
                v.push(r);
                if policy.spills(v.len()) {
                    let mut w = SpillWriter::new(R::LEN, 2 * v.len())?;
                    for r in v.iter() {
                        w.push(r);
                    }
                    *self = Store::Spilled(w);
                }
            }
            Store::Spilled(w) => w.push(&r),
        }
        Ok(())
    }

    /// Records stored.
    pub fn len(&self) -> usize {
        match self {
            Store::Held(v, _) => v.len(),
            Store::Spilled(w) => w.records(),
        }
    }

    /// Whether none is stored.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The records made (the error: a spill write that failed).
    pub fn finish(self) -> Result<Stored<R>> {
        Ok(match self {
            Store::Held(v, _) => Stored::Held(v),
            Store::Spilled(w) => Stored::Spilled(Spilled::in_order(w.finish()?.into_file())),
        })
    }
}

/// A finished [`Store`]: its records held or in their file.
pub enum Stored<R> {
    Held(Vec<R>),
    Spilled(Spilled<R>),
}

impl<R: SpillRecord + Copy> Stored<R> {
    /// Number of records.
    pub fn len(&self) -> usize {
        match self {
            Stored::Held(v) => v.len(),
            Stored::Spilled(s) => s.len(),
        }
    }

    /// Whether there is no record.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The records first to last.
    pub fn cursor(&self) -> Cursor<'_, R> {
        match self {
            Stored::Held(v) => Cursor::held(v),
            Stored::Spilled(s) => Cursor::in_time_order(s),
        }
    }

    /// The records last to first.
    pub fn last_first(&self) -> Cursor<'_, R> {
        match self {
            Stored::Held(v) => Cursor::held_last_first(v),
            Stored::Spilled(s) => Cursor::last_first(s),
        }
    }
}

/// Records read one at a time, the next looked at before it is taken:
/// from memory or from a [`Spilled`] file, first to last or last to first
/// in time. A read error of the file ends the records and is kept for
/// [`Cursor::failed`].
pub struct Cursor<'a, R> {
    next: Option<R>,
    rest: Rest<'a, R>,
    failed: Option<Error>,
}

enum Rest<'a, R> {
    Held(std::slice::Iter<'a, R>),
    HeldBack(std::iter::Rev<std::slice::Iter<'a, R>>),
    Spilled(ReadBlocks<'a, R>),
}

impl<'a, R: SpillRecord + Copy> Cursor<'a, R> {
    /// Records held in memory, first to last.
    pub fn held(v: &'a [R]) -> Self {
        Self::on(Rest::Held(v.iter()))
    }

    /// Records held in memory, last to first.
    pub fn held_last_first(v: &'a [R]) -> Self {
        Self::on(Rest::HeldBack(v.iter().rev()))
    }

    /// A file's records in time order.
    pub fn in_time_order(s: &'a Spilled<R>) -> Self {
        Self::on(Rest::Spilled(s.in_time_order()))
    }

    /// A file's records, the last in time first.
    pub fn last_first(s: &'a Spilled<R>) -> Self {
        Self::on(Rest::Spilled(s.in_reverse_time_order()))
    }

    fn on(rest: Rest<'a, R>) -> Self {
        let mut c = Cursor {
            next: None,
            rest,
            failed: None,
        };
        c.next = c.read();
        c
    }

    fn read(&mut self) -> Option<R> {
        match &mut self.rest {
            Rest::Held(it) => it.next().copied(),
            Rest::HeldBack(it) => it.next().copied(),
            Rest::Spilled(it) => match it.next()? {
                Ok(r) => Some(r),
                Err(e) => {
                    self.failed = Some(e);
                    None
                }
            },
        }
    }

    /// The next record, not taken.
    #[inline]
    pub fn peek(&self) -> Option<&R> {
        self.next.as_ref()
    }

    /// The next record, taken.
    #[inline]
    pub fn take(&mut self) -> Option<R> {
        let r = self.next.take()?;
        self.next = self.read();
        Some(r)
    }

    /// The next record, taken if `keep` says so.
    #[inline]
    pub fn take_if(&mut self, keep: impl FnOnce(&R) -> bool) -> Option<R> {
        if keep(self.next.as_ref()?) {
            self.take()
        } else {
            None
        }
    }

    /// The read error that ended the records early, if one did.
    pub fn failed(&mut self) -> Option<Error> {
        self.failed.take()
    }
}

/// Fills `buf` from `file` at byte `offset`, without moving a shared file
/// position (so that clones of a [`SpillFile`] may read at once).
#[cfg(unix)]
fn read_at(file: &File, buf: &mut [u8], offset: u64) -> std::io::Result<()> {
    std::os::unix::fs::FileExt::read_exact_at(file, buf, offset)
}

/// [`read_at`] where positional reads take a loop.
#[cfg(windows)]
fn read_at(file: &File, mut buf: &mut [u8], mut offset: u64) -> std::io::Result<()> {
    while !buf.is_empty() {
        match std::os::windows::fs::FileExt::seek_read(file, buf, offset)? {
            0 => return Err(std::io::ErrorKind::UnexpectedEof.into()),
            n => {
                buf = &mut buf[n..];
                offset += n as u64;
            }
        }
    }
    Ok(())
}

/// [`Error::Spill`] of a failed write of records of `len` f64, about
/// `records` expected.
fn spill_error(dir: &Path, source: std::io::Error, records: usize, len: usize) -> Error {
    Error::Spill {
        dir: dir.to_path_buf(),
        needed_mb: (records as f64 * len as f64 * 8.0 / 1e6).ceil() as u64,
        full: source.kind() == std::io::ErrorKind::StorageFull,
        source,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A record of three numbers.
    #[derive(Debug, Clone, Copy, PartialEq)]
    struct Three([f64; 3]);
    impl SpillRecord for Three {
        const LEN: usize = 3;
        fn store(&self, out: &mut [f64]) {
            out.copy_from_slice(&self.0);
        }
        fn load(src: &[f64]) -> Self {
            Three([src[0], src[1], src[2]])
        }
    }

    /// Records come back last first, bit for bit (NaN payloads, −0, the
    /// subnormals), across block boundaries.
    #[test]
    fn records_come_back_in_reverse_bit_for_bit() {
        let n = 2 * READ_BLOCK_RECORDS + 17;
        let rec = |i: usize| {
            Three([
                f64::from_bits(0x7ff8_0000_0000_0001 + i as u64),
                -0.0,
                f64::from_bits(i as u64 + 1) * if i % 2 == 0 { 1.0 } else { -1e300 },
            ])
        };
        let mut w = SpillWriter::new(3, n).expect("a temporary file");
        for i in 0..n {
            w.push(&rec(i));
        }
        assert_eq!(w.records(), n);
        let mut r = w.finish().expect("written");
        for i in (0..n).rev() {
            assert_eq!(r.remaining(), i + 1);
            let got: Three = r.next_back().expect("read").expect("a record");
            let want = rec(i);
            for k in 0..3 {
                assert_eq!(got.0[k].to_bits(), want.0[k].to_bits(), "record {i}");
            }
        }
        assert!(r.next_back::<Three>().expect("read").is_none());
    }

    /// A [`Store`] holds its records until the policy would spill that
    /// many, then moves them to a file and goes on there: either way they
    /// read back first to last and last to first, bit for bit; one that
    /// expects more than the bound starts in a file.
    #[test]
    fn a_store_moves_to_a_file_past_its_bound_and_reads_back_both_ways() {
        let rec = |i: usize| {
            Three([
                i as f64,
                -0.0,
                f64::from_bits(0x7ff8_0000_0000_0001 + i as u64),
            ])
        };
        let bits = |r: &Three| r.0.map(f64::to_bits);
        let n = READ_BLOCK_RECORDS + 11;
        for (policy, spilled) in [(None, false), (Some(100), true), (Some(n), false)] {
            let mut store = Store::new(SpillPolicy {
                above_steps: policy,
            });
            for i in 0..n {
                store.push(rec(i)).expect("pushed");
            }
            assert_eq!(store.len(), n);
            let stored = store.finish().expect("finished");
            assert_eq!(matches!(stored, Stored::Spilled(_)), spilled, "{policy:?}");
            assert_eq!(stored.len(), n);
            let mut c = stored.cursor();
            let forward: Vec<Three> = std::iter::from_fn(|| c.take()).collect();
            assert!(c.failed().is_none());
            let mut c = stored.last_first();
            let backward: Vec<Three> = std::iter::from_fn(|| c.take()).collect();
            assert_eq!(forward.len(), n);
            for (i, (a, b)) in forward.iter().zip(backward.iter().rev()).enumerate() {
                assert_eq!(bits(a), bits(&rec(i)), "{policy:?} record {i}");
                assert_eq!(bits(b), bits(&rec(i)), "{policy:?} record {i}");
            }
        }
        let ahead = Store::<Three>::expecting(
            SpillPolicy {
                above_steps: Some(10),
            },
            11,
        );
        assert!(matches!(ahead.expect("a file"), Store::Spilled(_)));
    }

    /// A [`SpillFile`] gives any block back bit for bit, from any clone,
    /// as often as it is read.
    #[test]
    fn a_spill_file_reads_any_block_from_any_clone() {
        let n = READ_BLOCK_RECORDS + 9;
        let mut w = SpillWriter::new(3, n).expect("a temporary file");
        for i in 0..n {
            w.push(&Three([i as f64, -(i as f64), f64::from_bits(i as u64)]));
        }
        let file = w.finish().expect("written").into_file();
        assert_eq!(file.records(), n);
        let other = file.clone();
        for (f, first, k) in [(&file, n - 5, 5), (&other, 0, n), (&file, 7, 1)] {
            let mut got: Vec<Three> = Vec::new();
            f.read_block(first, k, &mut got).expect("read");
            assert_eq!(got.len(), k);
            for (j, g) in got.iter().enumerate() {
                let i = first + j;
                assert_eq!(g.0[0], i as f64);
                assert_eq!(g.0[2].to_bits(), i as u64);
            }
        }
    }

    /// Records written in time order or the last first come back in time
    /// order, as written, and by block of time indices, over several
    /// blocks.
    #[test]
    fn spilled_records_come_back_in_time_order_either_way() {
        let n = 2 * READ_BLOCK_RECORDS + 5;
        let time = |r: &Three| r.0[0] as usize;
        for last_first in [false, true] {
            let mut w = SpillWriter::new(3, n).expect("a temporary file");
            for k in 0..n {
                let i = if last_first { n - 1 - k } else { k };
                w.push(&Three([i as f64, 0.5, -(i as f64)]));
            }
            let file = w.finish().expect("written").into_file();
            let s: Spilled<Three> = if last_first {
                Spilled::last_first(file)
            } else {
                Spilled::in_order(file)
            };
            let order: Vec<usize> = s.in_time_order().map(|r| time(&r.unwrap())).collect();
            assert_eq!(order, (0..n).collect::<Vec<_>>());
            let written: Vec<usize> = s.as_written().map(|r| time(&r.unwrap())).collect();
            let mut want: Vec<usize> = (0..n).collect();
            if last_first {
                want.reverse();
            }
            assert_eq!(written, want);
            let mut block = Vec::new();
            s.block_in_time_order(READ_BLOCK_RECORDS - 2, 9, &mut block)
                .unwrap();
            let got: Vec<usize> = block.iter().map(time).collect();
            assert_eq!(
                got,
                (READ_BLOCK_RECORDS - 2..READ_BLOCK_RECORDS + 7).collect::<Vec<_>>()
            );
            assert_eq!(s.load().unwrap().len(), n);
        }
    }

    /// A sink that accepts `room` bytes, then fails as a full disk does.
    struct Full {
        room: usize,
    }
    impl Write for Full {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            if self.room == 0 {
                return Err(std::io::Error::from(std::io::ErrorKind::StorageFull));
            }
            let n = buf.len().min(self.room);
            self.room -= n;
            Ok(n)
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    /// A full disk is [`Error::Spill`] naming the directory, saying the
    /// disk is full and how much the file needs: 300 000 records of 3 f64
    /// are 7.2 MB.
    #[test]
    fn a_full_disk_is_a_spill_error_naming_the_directory_and_size() {
        let mut w = SpillWriter::on(Full { room: 1000 }, PathBuf::from("/some/tmp"), 3, 300_000);
        for i in 0..300_000 {
            w.push(&Three([i as f64; 3]));
        }
        let e = w.check().expect_err("the disk is full");
        let text = e.to_string();
        assert!(
            matches!(
                e,
                Error::Spill {
                    full: true,
                    needed_mb: 8,
                    ..
                }
            ),
            "{e:?}"
        );
        assert!(text.contains("/some/tmp"), "{text}");
        assert!(text.contains("disk full"), "{text}");
        assert!(text.contains("TMPDIR"), "{text}");
        assert!(text.contains("8 MB"), "{text}");
    }

    /// The policy: `above_steps` is exclusive; None never spills.
    #[test]
    fn policy_spills_above_its_threshold() {
        let p = SpillPolicy {
            above_steps: Some(10),
        };
        assert!(!p.spills(10) && p.spills(11));
        assert!(!SpillPolicy { above_steps: None }.spills(0));
        assert!(SpillPolicy {
            above_steps: Some(0)
        }
        .spills(1));
    }
}
