//! NMEA 0183 reader: GGA and RMC sentences → reference samples or GPS fixes.
//!
//! Why: many receivers (and RTK rovers) log plain NMEA; `cep --truth` and
//! `cep EST` read such a file directly.
//!
//! - Any talker (`$GP`, `$GN`, `$GL`, ...). Only GGA and RMC are used; other
//!   sentences and lines without a `$` are skipped. Text before the `$` (a
//!   logger's own time stamp) is ignored.
//! - The checksum (`*hh`, XOR of the bytes between `$` and `*`) of every GGA
//!   and RMC sentence is verified; a missing or wrong one is an error naming
//!   the line.
//! - `t` = the sentence's UTC time of day in seconds (hhmmss.ss → s), plus
//!   86 400 s for each midnight passed (a time of day more than 12 h before
//!   the previous one). It is *not* on a log's boot clock.
//! - Position from GGA (fix quality 0 skipped) or, for a time without GGA,
//!   from RMC (status `V` skipped). Height = GGA altitude (MSL) + geoid
//!   separation, i.e. above the WGS-84 ellipsoid.
//! - GGA and RMC of the same time of day are paired: RMC gives the speed
//!   (knots → m/s) and course over ground (degrees clockwise from north).
//!   As a reference the speed is taken as body `vx` and the course as `yaw`
//!   (converted to degrees ENU, counter-clockwise from east); `vy` and the
//!   yaw rate are absent.
use std::collections::BTreeMap;
use std::path::Path;

use crate::error::{Error, Result};
use crate::log::{GpsFix, RefSample};

/// Knots → m/s.
const KNOT_M_S: f64 = 1852.0 / 3600.0;

/// One epoch of an NMEA file: GGA and RMC of the same time merged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NmeaEpoch {
    /// UTC time of day (with day roll-overs added), s.
    pub t: f64,
    /// WGS-84 latitude, degrees.
    pub lat: f64,
    /// WGS-84 longitude, degrees (east positive).
    pub lon: f64,
    /// Height above the ellipsoid, m (GGA only).
    pub alt: Option<f64>,
    /// Speed over ground, m/s (RMC).
    pub speed: Option<f64>,
    /// Course over ground, degrees clockwise from true north (RMC).
    pub course: Option<f64>,
    /// GGA fix quality (1 GPS, 2 DGPS, 4 RTK fixed, 5 RTK float, ...).
    pub quality: Option<u8>,
    /// Horizontal dilution of precision (GGA).
    pub hdop: Option<f64>,
}

impl NmeaEpoch {
    /// As a reference sample (speed → `vx`, course → `yaw` ENU degrees).
    pub fn to_reference(&self) -> RefSample {
        RefSample {
            t: self.t,
            lat: self.lat,
            lon: self.lon,
            alt: self.alt,
            vx: self.speed,
            vy: None,
            yaw: self
                .course
                .map(|c| crate::geo::course_deg_to_enu_yaw(c).to_degrees()),
            yaw_rate: None,
        }
    }

    /// As a GPS fix.
    pub fn to_fix(&self) -> GpsFix {
        GpsFix {
            t: self.t,
            lat: self.lat,
            lon: self.lon,
            alt: self.alt,
            course: self.course,
            speed: self.speed,
            hacc: None,
        }
    }
}

/// Reads an NMEA file into epochs (ascending time).
pub fn read_nmea(path: &Path) -> Result<Vec<NmeaEpoch>> {
    let bytes = std::fs::read(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => Error::MissingFile { path: path.into() },
        _ => Error::io(path, e),
    })?;
    let text = String::from_utf8_lossy(&bytes);
    parse_nmea(&text, path)
}

/// Reads an NMEA file as a reference.
pub fn read_nmea_reference(path: &Path) -> Result<Vec<RefSample>> {
    Ok(read_nmea(path)?
        .iter()
        .map(NmeaEpoch::to_reference)
        .collect())
}

/// Verifies the `*hh` checksum of a sentence starting at `$`.
pub fn checksum_ok(sentence: &str) -> bool {
    let Some(body) = sentence.strip_prefix('$').or(sentence.strip_prefix('!')) else {
        return false;
    };
    let Some((data, sum)) = body.rsplit_once('*') else {
        return false;
    };
    let sum = sum.trim();
    if sum.len() != 2 || !sum.bytes().all(|b| b.is_ascii_hexdigit()) {
        return false;
    }
    let Ok(want) = u8::from_str_radix(sum, 16) else {
        return false;
    };
    data.bytes().fold(0u8, |a, b| a ^ b) == want
}

/// One parsed sentence, before pairing.
#[derive(Default)]
struct Partial {
    lat: Option<f64>,
    lon: Option<f64>,
    alt: Option<f64>,
    speed: Option<f64>,
    course: Option<f64>,
    quality: Option<u8>,
    hdop: Option<f64>,
    from_gga: bool,
}

struct Ctx<'a> {
    path: &'a Path,
    line: u64,
    kind: &'a str,
}

impl Ctx<'_> {
    fn bad(&self, field: &str, message: String) -> Error {
        Error::BadCell {
            path: self.path.into(),
            line: self.line,
            column: format!("{} {field}", self.kind),
            message,
        }
    }

    fn num(&self, f: &[&str], i: usize, name: &str) -> Result<Option<f64>> {
        match f.get(i).map(|s| s.trim()) {
            None | Some("") => Ok(None),
            Some(s) => s
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .map(Some)
                .ok_or_else(|| self.bad(name, format!("not a number: {s:?}"))),
        }
    }

    /// ddmm.mmmm / dddmm.mmmm with a hemisphere letter → signed degrees.
    fn coord(&self, f: &[&str], i: usize, name: &str, pos: char, neg: char) -> Result<Option<f64>> {
        let Some(v) = self.num(f, i, name)? else {
            return Ok(None);
        };
        let deg = (v / 100.0).trunc();
        let min = v - 100.0 * deg;
        if !(0.0..60.0).contains(&min) || v < 0.0 {
            return Err(self.bad(name, format!("minutes out of range in {v}")));
        }
        let d = deg + min / 60.0;
        let limit = if pos == 'N' { 90.0 } else { 180.0 };
        if d > limit {
            return Err(self.bad(name, format!("{d}° is out of range")));
        }
        let hemi = f.get(i + 1).map(|s| s.trim()).unwrap_or("");
        match hemi.chars().next() {
            Some(c) if c == pos => Ok(Some(d)),
            Some(c) if c == neg => Ok(Some(-d)),
            _ => Err(self.bad(
                &format!("{name} hemisphere"),
                format!("expected {pos} or {neg}, found {hemi:?}"),
            )),
        }
    }

    /// hhmmss.ss → seconds of the day.
    fn time(&self, f: &[&str]) -> Result<Option<f64>> {
        let s = f.get(1).map(|s| s.trim()).unwrap_or("");
        if s.is_empty() {
            return Ok(None);
        }
        let bad = || self.bad("time", format!("not hhmmss.ss: {s:?}"));
        // ASCII digits in the first six bytes, so that the slices below fall
        // on char boundaries (fuzzing found `123é...`: a panic at byte 4).
        if s.len() < 6 || !s.as_bytes()[..6].iter().all(u8::is_ascii_digit) {
            return Err(bad());
        }
        let hh: u32 = s[0..2].parse().map_err(|_| bad())?;
        let mm: u32 = s[2..4].parse().map_err(|_| bad())?;
        let ss: f64 = s[4..].parse().map_err(|_| bad())?;
        if hh > 23 || mm > 59 || !(0.0..61.0).contains(&ss) {
            return Err(bad());
        }
        Ok(Some(f64::from(hh * 3600 + mm * 60) + ss))
    }
}

/// Parses NMEA text (`path` names it in errors).
pub fn parse_nmea(text: &str, path: &Path) -> Result<Vec<NmeaEpoch>> {
    // Key: time of day in ms plus the day count, so GGA/RMC of one second pair up.
    let mut epochs: BTreeMap<i64, (f64, Partial)> = BTreeMap::new();
    let mut day = 0i64;
    let mut prev_tod: Option<f64> = None;
    for (i, raw) in text.lines().enumerate() {
        let line = i as u64 + 1;
        let Some(start) = raw.find('$') else {
            continue;
        };
        let sentence = raw[start..].trim_end();
        let head = sentence.get(1..6).unwrap_or("");
        let kind = match head.get(2..) {
            Some("GGA") => "GGA",
            Some("RMC") => "RMC",
            _ => continue,
        };
        if !checksum_ok(sentence) {
            return Err(Error::BadRow {
                path: path.into(),
                line,
                message: format!("{kind}: missing or wrong checksum in {sentence:?}"),
            });
        }
        let data = sentence.rsplit_once('*').map_or(sentence, |(d, _)| d);
        let f: Vec<&str> = data.split(',').collect();
        let ctx = Ctx { path, line, kind };
        let Some(tod) = ctx.time(&f)? else {
            continue;
        };
        let mut p = Partial::default();
        if kind == "GGA" {
            // $--GGA,time,lat,N,lon,E,quality,sats,hdop,alt,M,sep,M,...
            let q = ctx.num(&f, 6, "fix quality")?.unwrap_or(0.0);
            if q <= 0.0 {
                continue;
            }
            p.quality = Some(q as u8);
            p.lat = ctx.coord(&f, 2, "latitude", 'N', 'S')?;
            p.lon = ctx.coord(&f, 4, "longitude", 'E', 'W')?;
            p.hdop = ctx.num(&f, 8, "hdop")?;
            let alt = ctx.num(&f, 9, "altitude")?;
            let sep = ctx.num(&f, 11, "geoid separation")?;
            p.alt = alt.map(|a| a + sep.unwrap_or(0.0));
            p.from_gga = true;
        } else {
            // $--RMC,time,status,lat,N,lon,E,speed kn,course,date,...
            if f.get(2).map(|s| s.trim()) != Some("A") {
                continue;
            }
            p.lat = ctx.coord(&f, 3, "latitude", 'N', 'S')?;
            p.lon = ctx.coord(&f, 5, "longitude", 'E', 'W')?;
            p.speed = ctx.num(&f, 7, "speed")?.map(|v| v * KNOT_M_S);
            p.course = ctx.num(&f, 8, "course")?;
        }
        if p.lat.is_none() || p.lon.is_none() {
            continue;
        }
        if let Some(prev) = prev_tod {
            if tod < prev - 43_200.0 {
                day += 1;
            }
        }
        prev_tod = Some(tod);
        let t = tod + 86_400.0 * day as f64;
        let key = (t * 1000.0).round() as i64;
        let slot = epochs.entry(key).or_insert_with(|| (t, Partial::default()));
        let e = &mut slot.1;
        if p.from_gga || e.lat.is_none() {
            e.lat = p.lat;
            e.lon = p.lon;
        }
        if p.from_gga {
            e.alt = p.alt;
            e.quality = p.quality;
            e.hdop = p.hdop;
            e.from_gga = true;
        } else {
            e.speed = p.speed;
            e.course = p.course;
        }
    }
    let out: Vec<NmeaEpoch> = epochs
        .into_values()
        .filter_map(|(t, p)| {
            Some(NmeaEpoch {
                t,
                lat: p.lat?,
                lon: p.lon?,
                alt: p.alt,
                speed: p.speed,
                course: p.course,
                quality: p.quality,
                hdop: p.hdop,
            })
        })
        .collect();
    if out.is_empty() {
        return Err(Error::Empty { path: path.into() });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Appends the checksum to a sentence body (between `$` and `*`).
    fn with_sum(body: &str) -> String {
        let x = body.bytes().fold(0u8, |a, b| a ^ b);
        format!("${body}*{x:02X}")
    }

    #[test]
    fn classic_gga_decodes_by_hand() {
        // The textbook sentence; its checksum *47 is the published one.
        let s = "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47";
        assert!(checksum_ok(s));
        let e = parse_nmea(s, Path::new("x.nmea")).unwrap();
        assert_eq!(e.len(), 1);
        // 48° + 7.038'/60 = 48.1173°; 11° + 31'/60 = 11.516667°.
        assert!((e[0].lat - 48.1173).abs() < 1e-9);
        assert!((e[0].lon - (11.0 + 31.0 / 60.0)).abs() < 1e-9);
        assert!((e[0].t - (12.0 * 3600.0 + 35.0 * 60.0 + 19.0)).abs() < 1e-9);
        assert!((e[0].alt.unwrap() - (545.4 + 46.9)).abs() < 1e-9);
        assert_eq!(e[0].quality, Some(1));
    }

    #[test]
    fn classic_rmc_pairs_with_gga() {
        // Textbook RMC (checksum *6A published): 022.4 kn, course 084.4°.
        let rmc = "$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A";
        let gga = "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47";
        let text = format!("{gga}\n{rmc}\n");
        let e = parse_nmea(&text, Path::new("x.nmea")).unwrap();
        assert_eq!(e.len(), 1);
        assert!((e[0].speed.unwrap() - 22.4 * 1852.0 / 3600.0).abs() < 1e-9);
        assert!((e[0].course.unwrap() - 84.4).abs() < 1e-12);
        let r = e[0].to_reference();
        assert!((r.yaw.unwrap() - 5.6).abs() < 1e-9); // 90 − 84.4
    }

    #[test]
    fn south_west_and_midnight() {
        let a = with_sum("GNGGA,235959.50,3345.5000,S,07030.0000,W,4,12,0.6,10.0,M,,M,,");
        let b = with_sum("GNGGA,000000.50,3345.5000,S,07030.0000,W,4,12,0.6,10.0,M,,M,,");
        let e = parse_nmea(&format!("{a}\n{b}\n"), Path::new("x")).unwrap();
        assert!((e[0].lat + (33.0 + 45.5 / 60.0)).abs() < 1e-9);
        assert!((e[0].lon + 70.5).abs() < 1e-9);
        assert!((e[1].t - e[0].t - 1.0).abs() < 1e-9);
        assert_eq!(e[0].quality, Some(4));
    }

    #[test]
    fn bad_checksum_names_the_line() {
        let good = "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47";
        let bad = "$GPGGA,123520,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47";
        let err = parse_nmea(
            &format!("{good}\n$GPGSV,junk\n{bad}\n"),
            Path::new("f.nmea"),
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("f.nmea:3"), "{err}");
        assert!(err.contains("checksum"), "{err}");
    }

    #[test]
    fn bad_field_names_line_and_field() {
        let s = with_sum("GPGGA,123519,4807.038,N,01131.000,X,1,08,0.9,545.4,M,46.9,M,,");
        let err = parse_nmea(&format!("\n{s}"), Path::new("f.nmea"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("f.nmea:2"), "{err}");
        assert!(err.contains("longitude hemisphere"), "{err}");
    }

    proptest::proptest! {
        #[test]
        fn never_panics(body in "[$GPNAMC,0-9.A-Z*é\\n-]{0,120}") {
            let _ = parse_nmea(&body, Path::new("p"));
            let _ = parse_nmea(&format!("$GPGGA,{body}"), Path::new("p"));
            let _ = parse_nmea(&with_sum(&format!("GPRMC,{body}")), Path::new("p"));
        }
    }

    #[test]
    fn invalid_fixes_are_skipped() {
        let no_fix = with_sum("GPGGA,123519,,,,,0,00,,,M,,M,,");
        let void = with_sum("GPRMC,123520,V,,,,,,,230394,,");
        let err = parse_nmea(&format!("{no_fix}\n{void}\n"), Path::new("f")).unwrap_err();
        assert!(matches!(err, Error::Empty { .. }));
    }
}
