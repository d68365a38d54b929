//! The self-checks a run adds to its summary: the input checks of a log and
//! the track's fit to all its fixes (SPEC section 4, `warnings`).
use crate::pipeline::{FuseSettings, Summary};
use std::path::Path;

use crate::config::Config;
use crate::error::{Error, Result};
use crate::log::{GpsFix, Log};

/// The input self-checks of a log ([`crate::sanity::check_inputs`]): an
/// error (the log is refused) when one finds the data unusable.
pub fn input_checks<I: crate::log::ImuReading>(
    log: &Log<I>,
    log_path: &Path,
    s: &FuseSettings,
) -> Result<crate::sanity::InputFindings> {
    input_checks_with(log, &crate::sanity::ImuSummary::of(log), log_path, s)
}

/// [`input_checks`] of a log whose IMU stream was read apart: `imu` is its
/// summary ([`crate::sanity::check_inputs_with`]).
pub fn input_checks_with<I: crate::log::ImuReading>(
    log: &Log<I>,
    imu: &crate::sanity::ImuSummary,
    log_path: &Path,
    s: &FuseSettings,
) -> Result<crate::sanity::InputFindings> {
    let f = crate::sanity::check_inputs_with(log, imu, &s.vehicle, &s.config);
    if !f.errors.is_empty() {
        return Err(Error::BadLog {
            path: log_path.into(),
            message: f.errors.join("; "),
        });
    }
    Ok(f)
}

/// The one place the self-checks join a summary: the input checks'
/// warnings and measurements, then the estimate checks
/// ([`crate::sanity::check_estimate`]) on the finished summary. `cfg` is
/// the configuration the estimate was made with, `track` its fit to the
/// fixes at `cfg`'s σ, `configured` the same at the configured σ when the
/// self-repair changed them.
pub fn add_checks(
    summary: &mut Summary,
    input: crate::sanity::InputFindings,
    track: &crate::sanity::TrackFit,
    configured: Option<&crate::sanity::TrackFit>,
    cfg: &Config,
) {
    summary.warnings.extend(input.warnings);
    summary.input_checks = Some(input.measured);
    let w = crate::sanity::check_estimate(summary, cfg, Some(track), configured);
    summary.warnings.extend(w);
}

/// [`crate::sanity::TrackFit`] of a written `estimates.csv`, read back a
/// row at a time (the streamed path keeps no rows).
pub(super) fn track_fit_of_file(
    path: &Path,
    gps: &[GpsFix],
    latency: f64,
    noise: &crate::config::GpsConfig,
) -> Result<crate::sanity::TrackFit> {
    use std::io::BufRead;
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut walk = crate::sanity::TrackFitWalk::new(gps, latency, noise);
    let parse = |line: &str| {
        let mut v = [f64::NAN; 16];
        for (slot, cell) in v.iter_mut().zip(line.split(',')) {
            *slot = cell.trim().parse().unwrap_or(f64::NAN);
        }
        crate::trajectory::StateRow::from_values(v)
    };
    let stamp = |line: &str| {
        line.split(',')
            .next()
            .and_then(|c| c.trim().parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    // Only the rows around a fix are parsed whole (the walk interpolates
    // between the two rows that bracket it); the rest are skipped on their
    // stamp. (The previous line, whether the walk has seen it.)
    let mut prev: Option<(String, bool)> = None;
    for line in std::io::BufReader::new(file).lines().skip(1) {
        let line = line.map_err(|e| Error::io(path, e))?;
        let due = walk.next_fix_t().is_some_and(|tf| tf <= stamp(&line));
        match &prev {
            None => walk.row(&parse(&line)),
            Some(_) if !due => {
                prev = Some((line, false));
                continue;
            }
            Some((p, seen)) => {
                if !seen {
                    walk.row(&parse(p));
                }
                walk.row(&parse(&line));
            }
        }
        prev = Some((line, true));
    }
    Ok(walk.fit)
}
