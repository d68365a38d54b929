//! What is in a log: per-stream sample counts, rates, time spans, gaps,
//! bad rows and repeats, computed from a [`Log`] without any I/O. Used by
//! `rcv-est inspect`, which prints it as a table or as JSON.
//!
//! JSON (`rcv-est inspect --json`), the serialisation of [`LogStats`]:
//!
//! ```text
//! {"log": "path", "start_s": t0, "end_s": t1, "duration_s": t1 - t0,
//!  "wheel_unit": "rad/s" | "m/s" | null, "steering": "road_wheels" | "steering_wheel" | null,
//!  "streams": [{"stream": "imu", "samples": n, "fields": ["t", "ax", ...],
//!               "start_s": .., "end_s": .., "span_s": .., "rate_hz": ..,
//!               "median_dt_s": .., "min_dt_s": .., "max_dt_s": ..,
//!               "gaps": [{"start_s": .., "end_s": .., "length_s": ..}],
//!               "bad_rows": n, "duplicates": n}, ...],
//!  "warnings": ["..."]}
//! ```
//!
//! Times in seconds on the log's clock; `start_s`/`end_s`/`duration_s` of
//! the log cover the sensor streams (not the truth); `rate_hz` = 1 / the
//! median interval; a gap is an interval longer than the gap rule's limit
//! ([`crate::stats::gaps`]: 10 median intervals and 0.1 s); `fields` lists the columns every sample has; values that do
//! not exist (a stream with one sample has no interval) are null.
use serde::Serialize;

use crate::log::{stream, Log, SteerAngle, WheelUnit};

/// A stretch without samples in one stream.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Gap {
    /// Time of the sample before the gap, s.
    pub start_s: f64,
    /// Time of the sample after the gap, s.
    pub end_s: f64,
    /// `end_s - start_s`, s.
    pub length_s: f64,
}

/// Statistics of one stream.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StreamStats {
    /// Stream name (`imu`, `wheels`, ...).
    pub stream: String,
    /// Number of samples kept.
    pub samples: usize,
    /// Columns every sample has (canonical names).
    pub fields: Vec<String>,
    /// First sample time, s.
    pub start_s: Option<f64>,
    /// Last sample time, s.
    pub end_s: Option<f64>,
    /// `end_s - start_s`, s (0 for fewer than two samples).
    pub span_s: f64,
    /// 1 / median interval, Hz.
    pub rate_hz: Option<f64>,
    /// Median interval between samples, s.
    pub median_dt_s: Option<f64>,
    /// Shortest interval, s.
    pub min_dt_s: Option<f64>,
    /// Longest interval, s.
    pub max_dt_s: Option<f64>,
    /// The gaps ([`crate::stats::gaps`]), in time order.
    pub gaps: Vec<Gap>,
    /// Rows skipped as bad (with `--skip-bad-rows`).
    pub bad_rows: u64,
    /// Exact repeats of a timestamp dropped.
    pub duplicates: u64,
}

/// Statistics of a whole log.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LogStats {
    /// Where the log came from.
    pub log: String,
    /// Earliest sensor sample, s.
    pub start_s: Option<f64>,
    /// Latest sensor sample, s.
    pub end_s: Option<f64>,
    /// `end_s - start_s`, s.
    pub duration_s: Option<f64>,
    /// Unit of the wheel speeds (null without wheel samples).
    pub wheel_unit: Option<&'static str>,
    /// Kind of steering measurement (null without steering samples).
    pub steering: Option<&'static str>,
    /// One entry per stream that has samples, bad rows or repeats, in the
    /// order imu, wheels, steering, gps, road, truth.
    pub streams: Vec<StreamStats>,
    /// The reader's warnings.
    pub warnings: Vec<String>,
    /// MCAP only: every channel of the file (topic, schema, encodings,
    /// messages, span, rate), whatever its topic.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub channels: Vec<crate::io::mcap::channels::ChannelStats>,
    /// MCAP only: per stream, the topic `fuse` would read and whether it can
    /// (what is missing, and the mapping keys that would provide it).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub sources: Vec<crate::io::mcap::channels::StreamSource>,
    /// Why `fuse` cannot read the log (then the streams are empty).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// Statistics of one stream from its sorted sample times.
pub fn stream_stats(name: &str, times: &[f64], fields: Vec<String>) -> StreamStats {
    let mut sorted: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    let median = crate::stats::median(&mut sorted);
    sorted.sort_by(f64::total_cmp);
    let gaps = crate::stats::gaps(times)
        .into_iter()
        .map(|(start_s, length_s)| Gap {
            start_s,
            end_s: start_s + length_s,
            length_s,
        })
        .collect();
    StreamStats {
        stream: name.to_string(),
        samples: times.len(),
        fields,
        start_s: times.first().copied(),
        end_s: times.last().copied(),
        span_s: match (times.first(), times.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        },
        rate_hz: median.filter(|m| *m > 0.0).map(|m| 1.0 / m),
        median_dt_s: median,
        min_dt_s: sorted.first().copied(),
        max_dt_s: sorted.last().copied(),
        gaps,
        bad_rows: 0,
        duplicates: 0,
    }
}

fn names(all: bool, n: &[&str]) -> Vec<String> {
    if all {
        n.iter().map(|s| s.to_string()).collect()
    } else {
        Vec::new()
    }
}

/// True when `v` is not empty and `f` holds for every element.
fn every<T>(v: &[T], f: impl Fn(&T) -> bool) -> bool {
    !v.is_empty() && v.iter().all(f)
}

/// The columns every sample of a stream has.
fn fields(log: &Log, name: &str) -> Vec<String> {
    let mut f = vec!["t".to_string()];
    match name {
        stream::IMU => {
            let i = &log.imu;
            for (n, has) in [
                ("ax", every(i, |s| s.ax.is_some())),
                ("ay", true),
                ("az", every(i, |s| s.az.is_some())),
                ("gx", every(i, |s| s.gx.is_some())),
                ("gy", every(i, |s| s.gy.is_some())),
                ("gz", true),
            ] {
                f.extend(names(has, &[n]));
            }
        }
        stream::WHEELS => f.extend(match log.wheel_unit {
            WheelUnit::AngularRadPerS => names(true, &["w_fl", "w_fr", "w_rl", "w_rr"]),
            WheelUnit::LinearMPerS => names(true, &["v_fl", "v_fr", "v_rl", "v_rr"]),
        }),
        stream::STEERING => {
            let road =
                |s: &crate::log::SteeringSample| matches!(s.angle, SteerAngle::RoadWheels(_));
            if every(&log.steering, road) {
                f.extend(names(true, &["d_fl", "d_fr", "d_rl", "d_rr"]));
            } else if every(&log.steering, |s| !road(s)) {
                f.extend(names(true, &["sw"]));
            }
        }
        stream::GPS => {
            let g = &log.gps;
            f.extend(names(true, &["lat", "lon"]));
            for (n, has) in [
                ("alt", every(g, |s| s.alt.is_some())),
                ("course", every(g, |s| s.course.is_some())),
                ("speed", every(g, |s| s.speed.is_some())),
                ("hacc", every(g, |s| s.hacc.is_some())),
            ] {
                f.extend(names(has, &[n]));
            }
        }
        stream::ROAD => f.extend(names(true, &["bank", "slope"])),
        stream::TRUTH => {
            let r = &log.truth;
            f.extend(names(true, &["lat", "lon"]));
            for (n, has) in [
                ("alt", every(r, |s| s.alt.is_some())),
                ("vx", every(r, |s| s.vx.is_some())),
                ("vy", every(r, |s| s.vy.is_some())),
                ("yaw", every(r, |s| s.yaw.is_some())),
                ("yaw_rate", every(r, |s| s.yaw_rate.is_some())),
            ] {
                f.extend(names(has, &[n]));
            }
        }
        _ => {}
    }
    f
}

/// Everything `inspect` reports about `log`.
pub fn inspect(log: &Log) -> LogStats {
    let mut streams = Vec::new();
    for name in stream::ALL {
        let times = log.times(name);
        let bad = log.bad_rows.get(name).copied().unwrap_or(0);
        let dups = log.duplicates.get(name).copied().unwrap_or(0);
        if times.is_empty() && bad == 0 && dups == 0 {
            continue;
        }
        let f = if times.is_empty() {
            Vec::new()
        } else {
            fields(log, name)
        };
        let mut s = stream_stats(name, &times, f);
        s.bad_rows = bad;
        s.duplicates = dups;
        streams.push(s);
    }
    let span = log.span();
    LogStats {
        log: log.source.clone(),
        start_s: span.map(|s| s.0),
        end_s: span.map(|s| s.1),
        duration_s: span.map(|s| s.1 - s.0),
        wheel_unit: (!log.wheels.is_empty()).then_some(match log.wheel_unit {
            WheelUnit::AngularRadPerS => "rad/s",
            WheelUnit::LinearMPerS => "m/s",
        }),
        steering: log.steering.first().map(|s| match s.angle {
            SteerAngle::RoadWheels(_) => "road_wheels",
            SteerAngle::SteeringWheel(_) => "steering_wheel",
        }),
        streams,
        warnings: log.warnings.clone(),
        channels: Vec::new(),
        sources: Vec::new(),
        error: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_and_gaps_by_hand() {
        // 8 Hz (0.125 s, exact in binary) with one missing stretch
        // 0.375 → 2.0 s (13 intervals).
        let t = [0.0, 0.125, 0.25, 0.375, 2.0, 2.125, 2.25];
        let s = stream_stats("gps", &t, vec![]);
        // Intervals: 0.125 ×5 and 1.625; median 0.125 s.
        assert_eq!(s.median_dt_s, Some(0.125));
        assert!((s.rate_hz.unwrap() - 8.0).abs() < 1e-9);
        assert_eq!(s.max_dt_s, Some(1.625));
        assert_eq!(s.gaps.len(), 1);
        assert_eq!((s.gaps[0].start_s, s.gaps[0].end_s), (0.375, 2.0));
        assert_eq!(s.span_s, 2.25);
        // Exactly 10 median intervals is not a gap (steps 1, 1, 10).
        let s = stream_stats("x", &[0.0, 1.0, 2.0, 12.0], vec![]);
        assert!(s.gaps.is_empty());
    }

    #[test]
    fn single_sample_has_no_rate() {
        let s = stream_stats("gps", &[5.0], vec![]);
        assert_eq!(
            (s.samples, s.rate_hz, s.min_dt_s, s.span_s),
            (1, None, None, 0.0)
        );
    }
}
