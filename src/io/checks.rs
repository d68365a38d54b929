//! Checks every reader applies to a finished [`Log`], whatever the format
//! (CSV directory, MCAP file), so that the rest of the program can rely on
//! the invariants of [`Log`]: each stream sorted by time, no exact repeats,
//! finite times, and sensor streams that share some stretch of time; gaps
//! in a stream far longer than its period are named in a warning, and an
//! IMU clock jump (stamps late after a gap) is found against the wheel
//! speeds and undone ([`undo_imu_clock_jumps`]).
use std::path::Path;

use crate::error::{Error, Result};
use crate::log::{stream, ImuReading, Log};
/// The gap rule is [`crate::stats`]'s; `median_period` is re-exported for
/// the readers that name it here.
pub use crate::stats::median_period;
use crate::stats::{gaps_at, median_step, GAP_PERIODS};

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
pub fn finish_log<I: ImuReading>(log: &mut Log<I>, path: &Path) -> Result<()> {
    finish_log_with(log, path, true)
}

/// [`finish_log`]; with `overlap_is_error` false, streams that do not
/// overlap in time are a warning instead of an error (`inspect` describes
/// such a log, `fuse` refuses it).
pub fn finish_log_with<I: ImuReading>(
    log: &mut Log<I>,
    path: &Path,
    overlap_is_error: bool,
) -> Result<()> {
    finish_log_apart(log, path, overlap_is_error, None, None)
}

/// What [`finish_log`] takes of a stream read apart from its log (a row at
/// a time, not held: `pipeline`'s reading of a CSV log's IMU and, on a
/// long log, its reference). The reader saw it in time order, finite,
/// without a gap (else it leaves the log to the whole reading), and
/// dropped its exact repeats.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StreamApart {
    /// Exact repeats of a stamp dropped.
    pub duplicates: u64,
    /// First and last stamp, s.
    pub span: Option<(f64, f64)>,
}

/// [`finish_log_with`]; with `imu` (`truth`) the IMU (reference) stream
/// is not in `log` but read apart, and checked as it says.
pub fn finish_log_apart<I: ImuReading>(
    log: &mut Log<I>,
    path: &Path,
    overlap_is_error: bool,
    imu: Option<&StreamApart>,
    truth: Option<&StreamApart>,
) -> Result<()> {
    let imu_tidy = match imu {
        Some(a) => Ok((false, a.duplicates)),
        None => tidy(&mut log.imu, |s| s.t()),
    };
    let truth_tidy = match truth {
        Some(a) => Ok((false, a.duplicates)),
        None => tidy(&mut log.truth, |s| s.t),
    };
    let results = [
        (stream::IMU, imu_tidy),
        (stream::WHEELS, tidy(&mut log.wheels, |s| s.t)),
        (stream::STEERING, tidy(&mut log.steering, |s| s.t)),
        (stream::GPS, tidy(&mut log.gps, |s| s.t)),
        (stream::ROAD, tidy(&mut log.road, |s| s.t)),
        (stream::TRUTH, truth_tidy),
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
                if dups > 0 {
                    *log.duplicates.entry(name.to_string()).or_insert(0) += dups;
                }
                log.warnings.extend(order_warnings(name, unsorted, dups));
            }
        }
    }

    for name in [
        stream::IMU,
        stream::WHEELS,
        stream::STEERING,
        stream::GPS,
        stream::ROAD,
    ] {
        if let Some(w) = gap_warning(name, log.stamps(name)) {
            log.warnings.push(w);
        }
    }
    undo_imu_clock_jumps(log);

    // Overlap of the sensor streams.
    let spans: Vec<(&str, f64, f64)> = [
        stream::IMU,
        stream::WHEELS,
        stream::STEERING,
        stream::GPS,
        stream::ROAD,
    ]
    .iter()
    .filter_map(|s| match imu {
        Some(a) if *s == stream::IMU => a.span.map(|(t0, t1)| (*s, t0, t1)),
        _ => log.ends_of(s).map(|(a, b)| (*s, a, b)),
    })
    .collect();
    let truth = match truth {
        Some(a) => a.span,
        None => log
            .truth
            .first()
            .zip(log.truth.last())
            .map(|(a, b)| (a.t, b.t)),
    };
    match check_overlap(path, &spans, truth, &mut log.warnings) {
        Err(Error::BadLog { message, .. }) if !overlap_is_error => {
            log.warnings
                .push(format!("{message}: fuse refuses this log"));
        }
        r => {
            r?;
        }
    }
    Ok(())
}

/// The warnings of a stream that had to be sorted (`unsorted`) or had `dups`
/// exact repeats of a stamp dropped.
pub fn order_warnings(name: &str, unsorted: bool, dups: u64) -> Vec<String> {
    let mut w = Vec::new();
    if unsorted {
        w.push(format!(
            "{name}: samples were not in time order; sorted by time"
        ));
    }
    if dups > 0 {
        w.push(format!(
            "{name}: dropped {dups} sample(s) repeating the previous timestamp exactly (kept the first)"
        ));
    }
    w
}

/// The overlap check of the sensor streams, given as (name, first, last
/// time) of each non-empty one, and of the reference's (first, last) time:
/// an error naming the streams when one starts after another ends; a
/// warning when they overlap for less than half the log, or when the
/// reference misses the sensor streams. Returns the log's span (lo, hi),
/// s (lo > hi without streams).
pub fn check_overlap(
    path: &Path,
    spans: &[(&str, f64, f64)],
    truth: Option<(f64, f64)>,
    warnings: &mut Vec<String>,
) -> Result<(f64, f64)> {
    let lo = spans.iter().map(|x| x.1).fold(f64::INFINITY, f64::min);
    let hi = spans.iter().map(|x| x.2).fold(f64::NEG_INFINITY, f64::max);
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
        let overlap = ee.2 - ls.1;
        if hi > lo && overlap < 0.5 * (hi - lo) {
            warnings.push(format!(
                "the streams overlap for only {overlap:.3} s of the log's {:.3} s",
                hi - lo
            ));
        }
        if let Some((a, b)) = truth {
            if b < lo || a > hi {
                warnings.push(format!(
                    "truth ({a:.3}–{b:.3} s) does not overlap the sensor streams ({lo:.3}–{hi:.3} s)"
                ));
            }
        }
    }
    Ok((lo, hi))
}

/// At most this many gaps are listed per stream in the warning.
const GAPS_LISTED: usize = 3;

/// The warning for the gaps of one stream, if it has any.
fn gap_warning(name: &str, t: impl Iterator<Item = f64> + Clone) -> Option<String> {
    let period = median_step(t.clone())?;
    gap_message(name, &gaps_at(t, period), period)
}

/// The text of the gap warning: `gaps` as (start, length) in s, `period` the
/// stream's median period, s; None without gaps. The streamed pass words its
/// warning with it too.
pub fn gap_message(name: &str, gaps: &[(f64, f64)], period: f64) -> Option<String> {
    if gaps.is_empty() {
        return None;
    }
    let listed: Vec<String> = gaps
        .iter()
        .take(GAPS_LISTED)
        .map(|(at, len)| format!("{len:.3} s from {at:.3} s"))
        .collect();
    let more = if gaps.len() > GAPS_LISTED {
        format!(", and {} more", gaps.len() - GAPS_LISTED)
    } else {
        String::new()
    };
    Some(format!(
        "{name}: {} gap(s) longer than {GAP_PERIODS} × the median period of {period:.4} s: {}{more}",
        gaps.len(),
        listed.join(", ")
    ))
}

/// Longest stretch after an IMU gap compared with the wheel speeds, s.
pub const JUMP_WINDOW_S: f64 = 30.0;
/// Correlation the shifted gyro must reach.
pub const JUMP_MIN_CORR: f64 = 0.7;
/// How many times less of the gyro's variance the shift must leave
/// unexplained (1 − c²) than the times as stamped.
pub const JUMP_MIN_GAIN: f64 = 4.0;
/// Least spread of the gyro's yaw rate in the window, rad/s: without turns
/// there is nothing to align.
pub const JUMP_MIN_GZ_SD: f64 = 0.02;

/// An IMU clock jump: after a gap of length L at t_g the IMU stamps may be
/// late by up to L (the clock jumped forward) rather than the samples missing.
/// The wheel speeds measure the yaw rate too: (v_fr + v_rr − v_fl − v_rl) is
/// proportional to r whatever the unit, tyre radius or track width. For
/// each IMU gap, the Pearson correlation of the gyro's `gz` with that signal
/// is computed over up to [`JUMP_WINDOW_S`] after the gap, for the IMU
/// times taken back by lags 0 … L − one period; if the best lag is more
/// than 5 periods, reaches [`JUMP_MIN_CORR`] and leaves [`JUMP_MIN_GAIN`] times
/// less of the gyro's variance unexplained than lag 0, the IMU times from the gap on are shifted back by it
/// (a warning says so). A real drop-out keeps lag 0. Returns the jumps
/// undone: (gap start, lag), s.
pub fn undo_imu_clock_jumps<I: ImuReading>(log: &mut Log<I>) -> Vec<(f64, f64)> {
    let mut done = Vec::new();
    if log.wheels.len() < 10 {
        return done;
    }
    let t = log.imu.iter().map(|s| s.t());
    let Some(period) = median_step(t.clone()) else {
        return done;
    };
    let gaps = gaps_at(t, period);
    if gaps.is_empty() {
        return done;
    }
    let wt: Vec<f64> = log.wheels.iter().map(|w| w.t).collect();
    let wr: Vec<f64> = log
        .wheels
        .iter()
        .map(|w| w.speed[1] + w.speed[3] - w.speed[0] - w.speed[2])
        .collect();
    let interp = |x: f64| -> Option<f64> {
        let i = wt.partition_point(|&a| a <= x);
        if i == 0 || i >= wt.len() {
            return None;
        }
        let (t0, t1) = (wt[i - 1], wt[i]);
        let f = if t1 > t0 { (x - t0) / (t1 - t0) } else { 0.0 };
        let v = wr[i - 1] + f * (wr[i] - wr[i - 1]);
        v.is_finite().then_some(v)
    };
    // Times after an undone jump are shifted: a later gap starts `shift`
    // earlier than in `t`.
    let mut shift = 0.0;
    for (at, len) in gaps {
        let at = at - shift;
        let first = log.imu.partition_point(|s| s.t() <= at);
        if first >= log.imu.len() {
            break;
        }
        let window: Vec<(f64, f64)> = log.imu[first..]
            .iter()
            .take_while(|s| s.t() <= log.imu[first].t() + JUMP_WINDOW_S)
            .step_by(5)
            .map(|s| (s.t(), s.gz()))
            .filter(|(_, g)| g.is_finite())
            .collect();
        if window.len() < 20 || sd(window.iter().map(|w| w.1)) < JUMP_MIN_GZ_SD {
            continue;
        }
        let corr = |lag: f64| -> f64 {
            let pairs: Vec<(f64, f64)> = window
                .iter()
                .filter_map(|&(ti, g)| interp(ti - lag).map(|w| (g, w)))
                .collect();
            if pairs.len() < window.len() / 2 {
                return f64::NAN;
            }
            pearson(&pairs)
        };
        let steps = ((len - period) / period).floor().clamp(0.0, 400.0) as usize;
        let step = if steps > 0 {
            (len - period) / steps as f64
        } else {
            0.0
        };
        let c0 = corr(0.0);
        let (best, cb) = (1..=steps)
            .map(|k| (k as f64 * step, corr(k as f64 * step)))
            .filter(|(_, c)| c.is_finite())
            .fold((0.0, c0), |a, b| if b.1 > a.1 { b } else { a });
        // The lag must explain most of what lag 0 leaves unexplained.
        let c0v = if c0.is_finite() { c0 } else { 0.0 };
        let clear = 1.0 - c0v * c0v >= JUMP_MIN_GAIN * (1.0 - cb * cb);
        if best > 5.0 * period && cb >= JUMP_MIN_CORR && clear {
            for smp in &mut log.imu[first..] {
                smp.set_t(smp.t() - best);
            }
            log.warnings.push(format!(
                "imu: clock jump of +{best:.3} s at {at:.3} s: the gyro's yaw rate matches the \
                 wheel speeds' {best:.3} s earlier (correlation {cb:.2}, against {:.2} as \
                 stamped); IMU times from there on shifted by −{best:.3} s",
                if c0.is_finite() { c0 } else { 0.0 }
            ));
            done.push((at, best));
            shift += best;
        }
    }
    done
}

fn sd(v: impl Iterator<Item = f64>) -> f64 {
    let v: Vec<f64> = v.collect();
    let n = v.len() as f64;
    if n < 2.0 {
        return 0.0;
    }
    let m = v.iter().sum::<f64>() / n;
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
}

/// Pearson correlation of pairs (NaN when either side is constant).
fn pearson(p: &[(f64, f64)]) -> f64 {
    let n = p.len() as f64;
    let (ma, mb) = (
        p.iter().map(|x| x.0).sum::<f64>() / n,
        p.iter().map(|x| x.1).sum::<f64>() / n,
    );
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (a, b) in p {
        sab += (a - ma) * (b - mb);
        saa += (a - ma).powi(2);
        sbb += (b - mb).powi(2);
    }
    sab / (saa * sbb).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::log::{GpsFix, ImuSample};
    use crate::stats::gaps;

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
        GpsFix::at(t, 59.0, 18.0)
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
    fn gaps_are_named_with_time_and_length() {
        // 100 Hz with one 2.01 s hole after 1.00 s.
        let mut t: Vec<f64> = (0..=100).map(|i| i as f64 * 0.01).collect();
        t.extend((0..100).map(|i| 3.01 + i as f64 * 0.01));
        let g = gaps(&t);
        assert_eq!(g.len(), 1);
        assert!((g[0].0 - 1.0).abs() < 1e-12 && (g[0].1 - 2.01).abs() < 1e-9);
        let mut log = Log {
            imu: t.iter().map(|&t| imu(t)).collect(),
            ..Log::default()
        };
        finish_log(&mut log, Path::new("x")).unwrap();
        assert!(
            log.warnings
                .iter()
                .any(|w| w.starts_with("imu: 1 gap(s)") && w.contains("2.010 s from 1.000 s")),
            "{:?}",
            log.warnings
        );
        // Two dropped samples (a 0.03 s step) are not a gap.
        assert!(gaps(&[0.0, 0.01, 0.04, 0.05]).is_empty());
    }

    /// 100 Hz IMU and 50 Hz wheels over 0–`end` s, yaw rate r(t) for the
    /// true time; IMU stamps after each (time, jump) late by the jumps so far.
    fn jumped_log(end: f64, jumps: &[(f64, f64)]) -> Log {
        let r = |t: f64| (0.7 * t).sin() + 0.5 * (1.9 * t).sin();
        let late = |t: f64| -> f64 { jumps.iter().filter(|j| t >= j.0).map(|j| j.1).sum() };
        let n = (end * 100.0) as usize;
        let imu_s = (0..n)
            .map(|i| {
                let t = i as f64 * 0.01;
                ImuSample {
                    gz: r(t),
                    ..imu(t + late(t))
                }
            })
            .collect();
        let wheels = (0..(end * 50.0) as usize)
            .map(|i| {
                let t = i as f64 * 0.02 + 0.005;
                let d = 0.8 * r(t);
                crate::log::WheelSample {
                    t,
                    speed: [10.0 - d, 10.0 + d, 10.0 - d, 10.0 + d],
                }
            })
            .collect();
        Log {
            imu: imu_s,
            wheels,
            ..Log::default()
        }
    }

    #[test]
    fn imu_clock_jumps_are_undone_and_drop_outs_kept() {
        // Two jumps, +2 s at 20 s and +1 s at 50 s: both found (10 ms grid)
        // and undone, times still increasing, with a warning each.
        let mut log = jumped_log(80.0, &[(20.0, 2.0), (50.0, 1.0)]);
        finish_log(&mut log, Path::new("x")).unwrap();
        let found = log
            .warnings
            .iter()
            .filter(|w| w.contains("clock jump"))
            .count();
        assert_eq!(found, 2, "{:?}", log.warnings);
        assert!(log.imu.windows(2).all(|w| w[1].t > w[0].t));
        // After the correction, every IMU sample is within 10 ms of its
        // true time (i × 10 ms).
        for (i, s) in log.imu.iter().enumerate() {
            assert!((s.t - i as f64 * 0.01).abs() <= 0.0100001, "{i}: {}", s.t);
        }
        // A drop-out (samples missing, stamps right) is left alone.
        let mut log = jumped_log(40.0, &[]);
        log.imu.retain(|s| !(20.0..22.0).contains(&s.t));
        let before: Vec<f64> = log.imu.iter().map(|s| s.t).collect();
        finish_log(&mut log, Path::new("x")).unwrap();
        assert!(!log.warnings.iter().any(|w| w.contains("clock jump")));
        assert!(log.imu.iter().map(|s| s.t).eq(before));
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
