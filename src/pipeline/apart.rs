//! Streams of a CSV log read apart from the rest, a row at a time, for the
//! in-memory `fuse` (issue 16): the IMU, on a long log the largest stream,
//! and on a long log scored against its own reference, that reference;
//! neither is ever held whole.
//!
//! [`read`] reads `imu.csv` once into a [`Store`] (held, or past the spill
//! threshold in a temporary file), with the stamps' statistics that
//! `finish_log` and the summary take of it; [`read_truth`] reads
//! `truth.csv` into the temporary file it waits in until the score; the
//! log's other streams are then read as usual
//! ([`crate::io::csv::read_log_dir_apart`]).
//! [`prepare`] reads the store back once, the other streams checked and
//! cropped, for the input checks' [`ImuSummary`] and the pre-processed
//! IMU stream. The numbers are those of the whole reading, bit for bit:
//! the same parser and rows, the same repeats dropped, the same
//! arithmetic in the same order. A log this reading cannot take as the
//! whole reading would (an error in `imu.csv`, a stamp that is not a
//! number, a gap in the IMU stream, which may be a clock jump that the
//! whole reading undoes against the wheels, fewer than two samples left
//! by `--start`/`--end`) is left to the whole reading ([`read`] gives
//! None).
use std::path::Path;

use crate::error::Result;
use crate::estimator::preprocess::{Bank, ImuIn};
use crate::io::csv::{CsvStream, ReadApart};
use crate::log::{stream, ImuLean, ImuReading, ImuSample, Log, RefSample};
use crate::pipeline::{crop_window, FuseSettings, LogFacts, SpilledReference};
use crate::sanity::{ImuSummary, ImuSummaryMaker};
use crate::spill::{SpillPolicy, SpillRecord, Store, Stored};
use crate::stats::StampStats;

/// An IMU stream read apart: its samples inside `--start`/`--end`, how
/// its reading went, and the statistics of its stamps there.
pub(super) struct ImuPass {
    raw: Stored<ImuLean>,
    pub(super) read: ReadApart,
    inside: StampStats,
}

impl SpillRecord for ImuLean {
    const LEN: usize = 5;
    fn store(&self, out: &mut [f64]) {
        out.copy_from_slice(&[self.t, self.ax, self.ay, self.az, self.gz]);
    }
    fn load(v: &[f64]) -> Self {
        ImuLean {
            t: v[0],
            ax: v[1],
            ay: v[2],
            az: v[3],
            gz: v[4],
        }
    }
}

/// Reads the IMU stream of the CSV log directory `dir` apart; None leaves
/// the log to the whole reading (module docs). The error: a temporary
/// file that could not be made or written.
pub(super) fn read(dir: &Path, s: &FuseSettings) -> Result<Option<ImuPass>> {
    let Ok(rows) = crate::io::csv::open_imu_stream(dir, &s.read) else {
        return Ok(None);
    };
    let mut raw = Store::new(s.config.spill);
    let keep = |x| raw.push(ImuLean::from(x));
    let Some((read, all, inside)) = read_rows(rows, s, keep, |x: &ImuSample| x.t)? else {
        return Ok(None);
    };
    if all.gap_warning(stream::IMU).is_some() || inside.n < 2 {
        return Ok(None);
    }
    Ok(Some(ImuPass {
        raw: raw.finish()?,
        read,
        inside,
    }))
}

/// Reads `rows` to their end, handing each sample inside `--start`/`--end`
/// to `keep`: how the reading went and the statistics of all the stamps
/// and of those inside; None on an error of the file or a stamp that is
/// not a number (the whole reading's to report). The error: `keep`'s.
fn read_rows<T: Copy>(
    mut rows: CsvStream<T>,
    s: &FuseSettings,
    mut keep: impl FnMut(T) -> Result<()>,
    t_of: impl Fn(&T) -> f64,
) -> Result<Option<(ReadApart, StampStats, StampStats)>> {
    let window = crop_window(s.start_s, s.end_s);
    let (mut all, mut inside) = (StampStats::default(), StampStats::default());
    loop {
        let sample = match rows.next() {
            Ok(Some(x)) => x,
            Ok(None) => break,
            Err(_) => return Ok(None),
        };
        let t = t_of(&sample);
        if !t.is_finite() {
            return Ok(None);
        }
        all.push(t);
        if window(t) {
            inside.push(t);
            keep(sample)?;
        }
    }
    let read = ReadApart::of(&rows, all.first.map(|t0| (t0, all.last)));
    Ok(Some((read, all, inside)))
}

/// A log's own reference read apart into the temporary file it waits in
/// until the score, with how its reading went and the statistics of its
/// stamps inside `--start`/`--end`.
pub(super) struct TruthPass {
    pub(super) read: ReadApart,
    pub(super) spilled: SpilledReference,
    inside: StampStats,
}

/// Reads the reference stream (`truth.csv`) of the CSV log directory
/// `dir` apart; None leaves it to the whole reading (it has none, an
/// error, a stamp that is not a number, no sample inside the run's span).
/// The error: a temporary file that could not be made or written.
pub(super) fn read_truth(dir: &Path, s: &FuseSettings) -> Result<Option<TruthPass>> {
    let Ok(Some(rows)) = crate::io::csv::open_truth_stream(dir, &s.read) else {
        return Ok(None);
    };
    let mut w = crate::spill::SpillWriter::new(RefSample::LEN, 0)?;
    let keep = |x: RefSample| {
        w.push(&x);
        Ok(())
    };
    let Some((read, _, inside)) = read_rows(rows, s, keep, |x| x.t)? else {
        return Ok(None);
    };
    if inside.n == 0 {
        return Ok(None);
    }
    Ok(Some(TruthPass {
        read,
        spilled: SpilledReference::written(w)?,
        inside,
    }))
}

impl TruthPass {
    /// The reference's samples and rate in `facts`.
    pub(super) fn add_facts(&self, facts: &mut LogFacts) {
        add_stream_facts(facts, stream::TRUTH, &self.inside, false);
    }
}

/// A stream's samples and rate (and, for a sensor stream, its span) in
/// `facts`, as [`LogFacts::of`] takes them of a stream held.
fn add_stream_facts(facts: &mut LogFacts, name: &str, s: &StampStats, sensor: bool) {
    facts.samples.insert(name.to_string(), s.n);
    if let Some(r) = s.rate_hz() {
        let rounded = (r * 1000.0).round() / 1000.0;
        facts.rates_hz.insert(name.to_string(), rounded);
    }
    if let (Some(t0), true) = (s.first, sensor) {
        let (lo, hi) = facts.span.unwrap_or((t0, s.last));
        facts.span = Some((lo.min(t0), hi.max(s.last)));
    }
}

impl ImuPass {
    /// The IMU stream's samples, rate and span in `facts` (those of the
    /// log's other streams).
    pub(super) fn add_facts(&self, facts: &mut LogFacts) {
        add_stream_facts(facts, stream::IMU, &self.inside, true);
    }

    /// IMU samples inside the run's span.
    pub(super) fn len(&self) -> usize {
        self.inside.n
    }

    /// The input checks' summary of the stream and its pre-processed
    /// samples ([`Bank::imu_in`]: at the CoG, bank-corrected with `log`'s
    /// road stream or `bank_rad`), the course pairs from `log`'s fixes;
    /// the samples held, or in a temporary file past `policy`'s bound. The
    /// error: a temporary file that could not be read or written.
    pub(super) fn prepare<I: ImuReading>(
        self,
        log: &Log<I>,
        bank_rad: f64,
        policy: SpillPolicy,
    ) -> Result<(ImuSummary, Stored<ImuIn>)> {
        let span = self.inside.first.map(|t0| (t0, self.inside.last));
        let mut summary = ImuSummaryMaker::new(span, &log.gps);
        let bank = Bank::of(log, bank_rad);
        let mut out = Store::new(policy);
        let mut samples = self.raw.cursor();
        while let Some(x) = samples.take() {
            summary.push(x.t, x.ax(), x.ay, x.az(), x.gz);
            out.push(bank.imu_in(x.t, x.ay, x.gz))?;
        }
        if let Some(e) = samples.failed() {
            return Err(e);
        }
        Ok((summary.finish(self.inside.rate_hz()), out.finish()?))
    }
}
