//! The reference side of a run: reading it, cropping and shifting it, and
//! scoring the estimate and the raw fixes against it (SPEC section 5).
use crate::pipeline::FuseSettings;
use std::path::Path;

use crate::error::{Error, Result};
use crate::log::{Log, RefSample};
use crate::metrics::cep::Accuracy;

/// Accuracy of the estimate and of the raw GPS fixes against a reference
/// (SPEC section 5), with the velocity errors where the reference has them.
pub fn score(
    reference: &[crate::log::RefSample],
    rows: &[crate::trajectory::StateRow],
    heading0: f64,
    log: &Log,
) -> Result<(Accuracy, Option<Accuracy>)> {
    use crate::metrics::cep::{evaluate_track, CepOptions, RowTrack};
    let opts = CepOptions {
        vx: reference.iter().any(|r| r.vx.is_some()),
        vy: reference.iter().any(|r| r.vy.is_some()),
        yaw_rate: reference.iter().any(|r| r.yaw_rate.is_some()),
        yaw: reference.iter().any(|r| r.yaw.is_some()),
        beta: reference.iter().any(|r| r.vx.is_some() && r.vy.is_some()),
        ..Default::default()
    };
    // The rows read as points where they are scored: no copy of them.
    let est = evaluate_track(&RowTrack::new(rows, Some(heading0)), reference, &opts)?;
    let raw = if log.gps.len() >= 2 {
        crate::metrics::cep::evaluate_raw_gps(&log.gps, reference)
            .ok()
            .map(|e| e.accuracy)
    } else {
        None
    };
    Ok((est.accuracy, raw))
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
pub fn crop_log(log: &mut Log, start: Option<f64>, end: Option<f64>) -> Result<()> {
    if start.is_none() && end.is_none() {
        return Ok(());
    }
    let span = log.span();
    let (a, b) = (
        start.unwrap_or(f64::NEG_INFINITY),
        end.unwrap_or(f64::INFINITY),
    );
    let inside = |t: f64| t >= a && t <= b;
    log.imu.retain(|x| inside(x.t));
    log.wheels.retain(|x| inside(x.t));
    log.steering.retain(|x| inside(x.t));
    log.gps.retain(|x| inside(x.t));
    log.road.retain(|x| inside(x.t));
    log.truth.retain(|x| inside(x.t));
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
