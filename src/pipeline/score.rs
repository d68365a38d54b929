//! The reference side of a run: reading it, cropping and shifting it, and
//! scoring the estimate and the raw fixes against it (SPEC section 5).
use crate::pipeline::FuseSettings;
use std::path::Path;

use crate::error::{Error, Result};
use crate::log::{Log, RefSample};
use crate::metrics::cep::Accuracy;

/// Accuracy of the estimate and of the raw GPS fixes against a reference
/// (SPEC section 5), with the velocity errors where the reference has them.
/// `rows`: the estimator's rows or their scored fields alone
/// ([`crate::metrics::cep::ScoredRow`]), the same numbers either way.
pub fn score<R: crate::metrics::cep::RowFields>(
    reference: &[crate::log::RefSample],
    rows: &[R],
    heading0: f64,
    log: &Log,
) -> Result<(Accuracy, Option<Accuracy>)> {
    // The rows read as points where they are scored (no copy of them).
    let track = crate::metrics::cep::RowTrack::with_heading(rows, heading0);
    score_track(reference, &track, log)
}

/// [`score`] of any [`crate::metrics::cep::Track`] (a long log's rows read
/// from their temporary file).
pub fn score_track<T: crate::metrics::cep::Track + ?Sized>(
    reference: &[crate::log::RefSample],
    track: &T,
    log: &Log,
) -> Result<(Accuracy, Option<Accuracy>)> {
    use crate::metrics::cep::{accuracy_of_track, CepOptions};
    let opts = CepOptions {
        vx: reference.iter().any(|r| r.vx.is_some()),
        vy: reference.iter().any(|r| r.vy.is_some()),
        yaw_rate: reference.iter().any(|r| r.yaw_rate.is_some()),
        yaw: reference.iter().any(|r| r.yaw.is_some()),
        beta: reference.iter().any(|r| r.vx.is_some() && r.vy.is_some()),
        ..Default::default()
    };
    // The accuracy alone kept (no list of per-epoch errors).
    let est = accuracy_of_track(track, reference, &opts)?;
    let raw = if log.gps.len() >= 2 {
        crate::metrics::cep::accuracy_of_raw_gps(&log.gps, reference).ok()
    } else {
        None
    };
    Ok((est, raw))
}

/// The reference a run of `log_path` scores against: the `--truth` file
/// (`file`, already read), or with [`FuseSettings::truth_auto`] the log's
/// own (`own`, moved in: its `truth.csv` or `/truth` topic; a warning when it has
/// none), its stamps shifted by [`FuseSettings::truth_time_offset_s`].
pub fn run_reference(
    s: &FuseSettings,
    log_path: &Path,
    file: Option<crate::io::reference::Reference>,
    own: Vec<RefSample>,
    warnings: &mut Vec<String>,
) -> Option<crate::io::reference::Reference> {
    let mut reference = if s.truth_auto {
        if own.is_empty() {
            warnings.push(format!(
                "--truth auto: {} has no reference (no truth.csv in its directory, no /truth                  topic): no accuracy for this log",
                log_path.display()
            ));
            None
        } else {
            Some(own.into())
        }
    } else {
        file
    };
    if let Some(r) = reference.as_mut() {
        shift_reference(&mut r.samples, s.truth_time_offset_s);
    }
    reference
}

/// Keeps the samples of every stream of `log` stamped in [`start`, `end`]
/// (s, the log's clock; `None`: open). Fails, naming the log's span, when
/// no IMU sample is left.
pub fn crop_log<I: crate::log::ImuReading>(
    log: &mut Log<I>,
    start: Option<f64>,
    end: Option<f64>,
) -> Result<()> {
    if start.is_none() && end.is_none() {
        return Ok(());
    }
    let span = log.span();
    let inside = crop_window(start, end);
    log.imu.retain(|x| inside(x.t()));
    crop_streams(log, start, end);
    if log.imu.len() < 2 {
        let (lo, hi) = span.unwrap_or((f64::NAN, f64::NAN));
        return Err(Error::BadLog {
            path: log.source.clone().into(),
            message: format!(
                "fewer than two IMU samples between --start {} and --end {}; the log spans \
                 {lo:.3} s to {hi:.3} s (both on the log's own clock)",
                start.map_or("-".into(), |v| format!("{v} s")),
                end.map_or("-".into(), |v| format!("{v} s")),
            ),
        });
    }
    Ok(())
}

/// Whether a stamp, s, is inside [`start`, `end`] (`None`: open).
pub fn crop_window(start: Option<f64>, end: Option<f64>) -> impl Fn(f64) -> bool {
    let (a, b) = (
        start.unwrap_or(f64::NEG_INFINITY),
        end.unwrap_or(f64::INFINITY),
    );
    move |t: f64| t >= a && t <= b
}

/// [`crop_log`] of every stream but the IMU's.
pub fn crop_streams<I>(log: &mut Log<I>, start: Option<f64>, end: Option<f64>) {
    if start.is_none() && end.is_none() {
        return;
    }
    let inside = crop_window(start, end);
    log.wheels.retain(|x| inside(x.t));
    log.steering.retain(|x| inside(x.t));
    log.gps.retain(|x| inside(x.t));
    log.road.retain(|x| inside(x.t));
    log.truth.retain(|x| inside(x.t));
}

/// Adds `offset_s` to every reference stamp (`--truth-time-offset`), s.
pub fn shift_reference(reference: &mut [RefSample], offset_s: f64) {
    if offset_s != 0.0 {
        for r in reference {
            r.t += offset_s;
        }
    }
}

/// The `--truth` file of a run, read, unless the run takes each log's own.
pub(super) fn reference_file(s: &FuseSettings) -> Result<Option<crate::io::reference::Reference>> {
    match &s.truth {
        Some(p) if !s.truth_auto => Ok(Some(crate::io::reference::read_reference(p, &s.read)?)),
        _ => Ok(None),
    }
}

/// A log's own reference kept in a temporary file ([`crate::spill`]) from
/// the end of reading to its scoring: on a long log it is not held beside
/// the raw streams while they are pre-processed, nor beside the passes'
/// states and rows. The records are the samples' `f64` bit patterns, so
/// the samples read back are the ones written.
pub(super) struct SpilledReference(crate::spill::Spilled<RefSample>);

impl SpilledReference {
    /// `samples` written to a temporary file and freed; the error: a file
    /// that could not be made or written (a full disk).
    pub(super) fn new(samples: Vec<RefSample>) -> Result<Self> {
        let mut w = crate::spill::SpillWriter::new(
            <RefSample as crate::spill::SpillRecord>::LEN,
            samples.len(),
        )?;
        for r in &samples {
            w.push(r);
        }
        drop(samples);
        Self::written(w)
    }

    /// The samples written to `w`, finished; the error: a write that failed.
    pub(super) fn written(w: crate::spill::SpillWriter) -> Result<Self> {
        let file = w.finish()?.into_file();
        Ok(SpilledReference(crate::spill::Spilled::in_order(file)))
    }

    /// The samples, read back in their order; the error: a file that could
    /// not be read.
    pub(super) fn load(self) -> Result<Vec<RefSample>> {
        self.0.load()
    }
}

/// An optional value as two numbers: whether it is there, and it (0 when not).
fn store_opt(v: Option<f64>, out: &mut [f64]) {
    out[0] = if v.is_some() { 1.0 } else { 0.0 };
    out[1] = v.unwrap_or(0.0);
}

/// [`store_opt`] read back.
fn load_opt(src: &[f64]) -> Option<f64> {
    (src[0] != 0.0).then_some(src[1])
}

impl crate::spill::SpillRecord for RefSample {
    const LEN: usize = 13;
    fn store(&self, out: &mut [f64]) {
        out[0] = self.t;
        out[1] = self.lat;
        out[2] = self.lon;
        let opts = [self.alt, self.vx, self.vy, self.yaw, self.yaw_rate];
        for (k, v) in opts.into_iter().enumerate() {
            store_opt(v, &mut out[3 + 2 * k..5 + 2 * k]);
        }
    }
    fn load(src: &[f64]) -> Self {
        let o = |k: usize| load_opt(&src[3 + 2 * k..5 + 2 * k]);
        RefSample {
            t: src[0],
            lat: src[1],
            lon: src[2],
            alt: o(0),
            vx: o(1),
            vy: o(2),
            yaw: o(3),
            yaw_rate: o(4),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_spilled_reference_reads_back_bit_for_bit() {
        let samples: Vec<RefSample> = (0..5000)
            .map(|i| {
                let x = i as f64;
                RefSample {
                    alt: (i % 3 != 0).then_some(-0.0 + 0.1 * x),
                    vx: (i % 2 == 0).then_some(x.sin()),
                    vy: Some(-0.0),
                    yaw: (i % 5 != 0).then_some(1e-300 * x),
                    yaw_rate: None,
                    ..RefSample::at(0.05 * x, 59.0 + 1e-7 * x, 17.0 - 1e-7 * x)
                }
            })
            .collect();
        let back = SpilledReference::new(samples.clone())
            .unwrap()
            .load()
            .unwrap();
        assert_eq!(back.len(), samples.len());
        for (a, b) in samples.iter().zip(&back) {
            assert_eq!(format!("{a:?}"), format!("{b:?}"));
        }
    }
}
