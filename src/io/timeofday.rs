//! Times of day in reference files (NMEA, VBO) and the time-order rule of
//! the file readers that take rows in ascending time.
//!
//! Why: `hhmmss.ss` read as a float sum (120 + 31.42 = 151.42000000000002)
//! puts the last epoch of a track a hair past the end of another reader's
//! track of the same file. Here the digits become integer nanoseconds, and
//! the one conversion to seconds, `ns / 1e9`, is correctly rounded: the
//! double nearest the decimal time, whatever the file.
use std::path::Path;

use crate::error::{Error, Result};

/// Nanoseconds in a second.
pub const NS_PER_S: i64 = 1_000_000_000;
/// Nanoseconds in a day.
pub const DAY_NS: i64 = 86_400 * NS_PER_S;

/// `hhmmss[.f…]` (an optional leading `+`, 1 to 6 integer digits, any number
/// of fraction digits, of which the first 9 are used) → nanoseconds since
/// midnight, exact. `None` when it is not a time of day (hh > 23, mm > 59,
/// ss ≥ 61; 60.x is a leap second).
pub fn hhmmss_ns(s: &str) -> Option<i64> {
    let s = s.trim();
    let s = s.strip_prefix('+').unwrap_or(s);
    let (int, frac) = s.split_once('.').unwrap_or((s, ""));
    if int.is_empty()
        || int.len() > 6
        || !int.bytes().all(|b| b.is_ascii_digit())
        || !frac.bytes().all(|b| b.is_ascii_digit())
    {
        return None;
    }
    let n: i64 = int.parse().ok()?;
    let (hh, mm, ss) = (n / 10_000, n / 100 % 100, n % 100);
    if hh > 23 || mm > 59 || ss > 60 {
        return None;
    }
    let mut sub = 0i64;
    for k in 0..9 {
        let d = frac.as_bytes().get(k).map_or(0, |b| i64::from(b - b'0'));
        sub = sub * 10 + d;
    }
    Some((hh * 3600 + mm * 60 + ss) * NS_PER_S + sub)
}

/// Nanoseconds → seconds, the double nearest the exact value.
pub fn ns_to_s(ns: i64) -> f64 {
    ns as f64 / NS_PER_S as f64
}

/// Times of day → a continuous time: 24 h are added for each midnight
/// passed, a midnight being a time of day more than 12 h before the
/// previous one.
#[derive(Debug, Default, Clone, Copy)]
pub struct DayCounter {
    prev_tod_ns: Option<i64>,
    day: i64,
}

impl DayCounter {
    /// The continuous time (ns) of the next time of day in file order.
    pub fn time_ns(&mut self, tod_ns: i64) -> i64 {
        if self.prev_tod_ns.is_some_and(|p| tod_ns < p - DAY_NS / 2) {
            self.day += 1;
        }
        self.prev_tod_ns = Some(tod_ns);
        tod_ns + self.day * DAY_NS
    }
}

/// The order rule of the row readers (`gps.csv` as a track, VBO): a time
/// before the previous row's is [`Error::TimeBackwards`] (naming the line);
/// an exact repeat is dropped (`Ok(false)`); a later time is kept
/// (`Ok(true)`). Times in s.
pub fn keep_in_order(path: &Path, line: u64, previous: Option<f64>, t: f64) -> Result<bool> {
    match previous {
        Some(previous) if t < previous => Err(Error::TimeBackwards {
            path: path.into(),
            line,
            previous,
            t,
        }),
        Some(previous) if t == previous => Ok(false),
        _ => Ok(true),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn digits_become_exact_nanoseconds() {
        // 00:02:31.42 = 151.42 s = 151 420 000 000 ns.
        assert_eq!(hhmmss_ns("000231.42"), Some(151_420_000_000));
        // The float sum is one ulp off; the exact path is not.
        assert_ne!(120.0 + 31.42, 151.42);
        assert_eq!(ns_to_s(hhmmss_ns("000231.42").unwrap()), 151.42);
        assert_eq!(hhmmss_ns("235959"), Some(86_399 * NS_PER_S));
        assert_eq!(hhmmss_ns("+115641.20"), Some(43_001_200_000_000));
        assert_eq!(hhmmss_ns("5.5"), Some(5_500_000_000));
        assert_eq!(hhmmss_ns("000000.1234567891"), Some(123_456_789));
        assert_eq!(
            hhmmss_ns("123560"),
            Some((12 * 3600 + 35 * 60 + 60) * NS_PER_S)
        );
        for bad in [
            "", ".5", "240000", "126000", "123561", "12a519", "1235190", "-12", "1.2.3",
        ] {
            assert_eq!(hhmmss_ns(bad), None, "{bad}");
        }
    }

    #[test]
    fn midnight_adds_a_day() {
        let mut d = DayCounter::default();
        assert_eq!(d.time_ns(DAY_NS - NS_PER_S), DAY_NS - NS_PER_S);
        assert_eq!(d.time_ns(0), DAY_NS);
        assert_eq!(d.time_ns(13 * NS_PER_S), DAY_NS + 13 * NS_PER_S);
        // A step back of 13 s is not a midnight.
        assert_eq!(d.time_ns(0), DAY_NS);
    }

    #[test]
    fn order_rule() {
        let p = Path::new("f");
        assert!(keep_in_order(p, 2, None, 1.0).unwrap());
        assert!(keep_in_order(p, 3, Some(1.0), 2.0).unwrap());
        assert!(!keep_in_order(p, 4, Some(2.0), 2.0).unwrap());
        let e = keep_in_order(p, 5, Some(2.0), 1.5).unwrap_err().to_string();
        assert!(e.contains("f:5") && e.contains("backwards"), "{e}");
    }
}
