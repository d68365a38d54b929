//! Checks every reader applies to a finished [`Log`], whatever the format
//! (CSV directory, MCAP file), so that the rest of the program can rely on
//! the invariants of [`Log`]: each stream sorted by time, no exact repeats,
//! finite times, and sensor streams that share some stretch of time.
use std::path::Path;

use crate::error::{Error, Result};
use crate::log::{stream, Log};

/// Sorts (stably, if needed) and removes exact repeats of `t`, keeping the
/// first. Returns (was out of order, repeats dropped), or the first
/// non-finite time.
fn tidy<T>(v: &mut Vec<T>, t: impl Fn(&T) -> f64) -> std::result::Result<(bool, u64), f64> {
    if let Some(bad) = v.iter().map(&t).find(|x| !x.is_finite()) {
        return Err(bad);
    }
    let sorted = v.windows(2).all(|w| t(&w[0]) <= t(&w[1]));
    if !sorted {
        v.sort_by(|a, b| t(a).total_cmp(&t(b)));
    }
    let n = v.len();
    v.dedup_by(|b, a| t(a) == t(b));
    Ok((!sorted, (n - v.len()) as u64))
}

/// Drops exact repeats of a timestamp (keeping the first, counting the rest
/// in `log.duplicates` and `log.warnings`) and checks that the sensor streams
/// overlap in time. `path` names the log in errors.
///
/// Also: a stream out of time order (possible in MCAP files, whose message
/// order need not be the stamps' order) is sorted with a warning; a
/// non-finite time is an error. Overlap: the latest start of the non-empty
/// sensor streams (imu, wheels, steering, gps, road) must not be after
/// their earliest end, else [`Error::BadLog`]; an overlap shorter than half
/// the log's span is a warning, as is a truth stream that does not overlap
/// the sensors.
pub fn finish_log(log: &mut Log, path: &Path) -> Result<()> {
    let results = [
        (stream::IMU, tidy(&mut log.imu, |s| s.t)),
        (stream::WHEELS, tidy(&mut log.wheels, |s| s.t)),
        (stream::STEERING, tidy(&mut log.steering, |s| s.t)),
        (stream::GPS, tidy(&mut log.gps, |s| s.t)),
        (stream::ROAD, tidy(&mut log.road, |s| s.t)),
        (stream::TRUTH, tidy(&mut log.truth, |s| s.t)),
    ];
    for (name, r) in results {
        match r {
            Err(t) => {
                return Err(Error::BadLog {
                    path: path.into(),
                    message: format!("stream `{name}`: time {t} is not a finite number"),
                })
            }
            Ok((unsorted, dups)) => {
                if unsorted {
                    log.warnings.push(format!(
                        "{name}: samples were not in time order; sorted by time"
                    ));
                }
                if dups > 0 {
                    *log.duplicates.entry(name.to_string()).or_insert(0) += dups;
                    log.warnings.push(format!(
                        "{name}: dropped {dups} sample(s) repeating the previous timestamp exactly (kept the first)"
                    ));
                }
            }
        }
    }

    // Overlap of the sensor streams.
    let spans: Vec<(&str, f64, f64)> = [
        stream::IMU,
        stream::WHEELS,
        stream::STEERING,
        stream::GPS,
        stream::ROAD,
    ]
    .iter()
    .filter_map(|s| {
        let t = log.times(s);
        Some((*s, *t.first()?, *t.last()?))
    })
    .collect();
    let late_start = spans.iter().copied().max_by(|a, b| a.1.total_cmp(&b.1));
    let early_end = spans.iter().copied().min_by(|a, b| a.2.total_cmp(&b.2));
    if let (Some(ls), Some(ee)) = (late_start, early_end) {
        if ls.1 > ee.2 {
            return Err(Error::BadLog {
                path: path.into(),
                message: format!(
                    "streams do not overlap in time: `{}` starts at {:.3} s, after `{}` ends at {:.3} s",
                    ls.0, ls.1, ee.0, ee.2
                ),
            });
        }
        if let Some((lo, hi)) = log.span() {
            let overlap = ee.2 - ls.1;
            if hi > lo && overlap < 0.5 * (hi - lo) {
                log.warnings.push(format!(
                    "the streams overlap for only {overlap:.3} s of the log's {:.3} s",
                    hi - lo
                ));
            }
            if let (Some(a), Some(b)) = (log.truth.first(), log.truth.last()) {
                if b.t < lo || a.t > hi {
                    log.warnings.push(format!(
                        "truth ({:.3}–{:.3} s) does not overlap the sensor streams ({lo:.3}–{hi:.3} s)",
                        a.t, b.t
                    ));
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::log::{GpsFix, ImuSample};

    fn imu(t: f64) -> ImuSample {
        ImuSample {
            t,
            ax: None,
            ay: 0.0,
            az: None,
            gx: None,
            gy: None,
            gz: 0.0,
        }
    }
    fn fix(t: f64) -> GpsFix {
        GpsFix {
            t,
            lat: 59.0,
            lon: 18.0,
            alt: None,
            course: None,
            speed: None,
            hacc: None,
        }
    }

    #[test]
    fn drops_repeats_and_sorts() {
        let mut log = Log {
            imu: [0.0, 0.01, 0.01, 0.01, 0.03, 0.02].map(imu).to_vec(),
            ..Log::default()
        };
        finish_log(&mut log, Path::new("x")).unwrap();
        let t: Vec<f64> = log.imu.iter().map(|s| s.t).collect();
        assert_eq!(t, vec![0.0, 0.01, 0.02, 0.03]);
        assert_eq!(log.duplicates.get("imu"), Some(&2));
        assert_eq!(log.warnings.len(), 2);
    }

    #[test]
    fn disjoint_streams_fail() {
        let mut log = Log {
            imu: [0.0, 1.0].map(imu).to_vec(),
            gps: [2.0, 3.0].map(fix).to_vec(),
            ..Log::default()
        };
        let e = finish_log(&mut log, Path::new("x"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("do not overlap") && e.contains("`gps` starts at 2.000"),
            "{e}"
        );
        // Touching at one instant is an overlap.
        let mut log = Log {
            imu: [0.0, 2.0].map(imu).to_vec(),
            gps: [2.0, 3.0].map(fix).to_vec(),
            ..Log::default()
        };
        finish_log(&mut log, Path::new("x")).unwrap();
        assert!(log.warnings.iter().any(|w| w.contains("overlap for only")));
    }

    #[test]
    fn non_finite_time_fails() {
        let mut log = Log {
            imu: [0.0, f64::NAN].map(imu).to_vec(),
            ..Log::default()
        };
        assert!(finish_log(&mut log, Path::new("x")).is_err());
    }
}
