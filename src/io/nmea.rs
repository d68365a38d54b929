//! NMEA 0183 reader: GGA and RMC sentences → reference samples or GPS fixes.
//!
//! Why: many receivers (and RTK rovers) log plain NMEA; `cep --truth` and
//! `cep EST` read such a file directly. Parsed by hand, not with the `nmea`
//! crate (0.8.0): it needs Rust 1.87 (this crate's MSRV is 1.85), its
//! sentence grammar requires the `*hh` checksum (the HP 58534A's
//! checksum-less GGA does not parse) and it reads the seconds as a float.
//!
//! - Any talker (`$GP`, `$GN`, `$GL`, `$BD`, ...). Only GGA and RMC are used;
//!   other sentences and lines without a `$` are skipped. Text before the
//!   `$` (a logger's own time stamp) is ignored; each `$` starts a sentence.
//! - A GGA or RMC sentence that fails (a wrong checksum, one cut short by
//!   the next `$` on its line or by the end of the line, a field that does
//!   not parse) is skipped and counted in one warning naming the first lines
//!   and what failed; sentences without a checksum (optional in older NMEA)
//!   are read and counted in another. With `strict` the first failure, or a
//!   sentence without a checksum, is an error naming the line and field.
//! - `t` = the UTC time of day, exact from its digits, in seconds, plus
//!   86 400 s per midnight passed ([`crate::io::timeofday`]). It is *not* on
//!   a log's boot clock.
//! - Position from GGA (fix quality 0 skipped) or, for a time without GGA,
//!   from RMC (status `V` skipped). Height = GGA altitude (MSL) + geoid
//!   separation, i.e. above the WGS-84 ellipsoid. A file with no fix at all
//!   is an error that counts the no-fix and void sentences.
//! - Sentences of one time of day in a row form an epoch: RMC gives the
//!   speed (knots → m/s) and course over ground (degrees clockwise from
//!   north). As a reference the speed is taken as body `vx` and the course
//!   as `yaw` (degrees ENU, counter-clockwise from east).
//! - A time of day at or before the previous epoch's (a receiver clock that
//!   steps back) keeps the later reading: the epochs stamped at or after it
//!   are dropped, with a warning. A second GGA (or RMC) of the same epoch
//!   replaces the first, with a warning.
use std::path::Path;

use crate::error::{Error, Result};
use crate::io::timeofday::{hhmmss_ns, ns_to_s, DayCounter};
use crate::log::{GpsFix, RefSample};

/// Knots → m/s.
const KNOT_M_S: f64 = 1852.0 / 3600.0;

/// Lines named in a warning before "and N more".
const LINES_NAMED: usize = 5;

/// Fields of a whole GGA sentence without checksum, talker included
/// (`$--GGA` + 14 fields): a shorter one was cut short.
const GGA_FIELDS: usize = 15;
/// Fields of the shortest whole RMC sentence (NMEA 2.0: up to the magnetic
/// variation's direction).
const RMC_FIELDS: usize = 12;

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

/// What [`parse_nmea`] read: the epochs (ascending time) and the warnings
/// about what it skipped or chose (each names the file).
#[derive(Debug, Clone, PartialEq)]
pub struct NmeaRead {
    pub epochs: Vec<NmeaEpoch>,
    pub warnings: Vec<String>,
}

/// Reads an NMEA file into epochs (see the module doc; `strict` refuses
/// any failed or checksum-less GGA/RMC sentence).
pub fn read_nmea(path: &Path, strict: bool) -> Result<NmeaRead> {
    let bytes = std::fs::read(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => Error::MissingFile { path: path.into() },
        _ => Error::io(path, e),
    })?;
    let text = String::from_utf8_lossy(&bytes);
    parse_nmea(&text, path, strict)
}

/// Verifies the `*hh` checksum of a sentence starting at `$`.
pub fn checksum_ok(sentence: &str) -> bool {
    matches!(checksum(sentence), Checksum::Good)
}

/// The state of a sentence's `*hh` checksum.
#[derive(Debug, PartialEq)]
enum Checksum {
    Good,
    /// No `*` at all.
    Absent,
    /// `*` followed by something that is not two hex digits.
    Malformed,
    /// Two hex digits that are not the XOR of the bytes.
    Wrong {
        given: u8,
        computed: u8,
    },
}

fn checksum(sentence: &str) -> Checksum {
    let body = sentence
        .strip_prefix('$')
        .or(sentence.strip_prefix('!'))
        .unwrap_or(sentence);
    let Some((data, sum)) = body.rsplit_once('*') else {
        return Checksum::Absent;
    };
    let sum = sum.trim();
    if sum.len() != 2 || !sum.bytes().all(|b| b.is_ascii_hexdigit()) {
        return Checksum::Malformed;
    }
    let Ok(given) = u8::from_str_radix(sum, 16) else {
        return Checksum::Malformed;
    };
    let computed = data.bytes().fold(0u8, |a, b| a ^ b);
    if computed == given {
        Checksum::Good
    } else {
        Checksum::Wrong { given, computed }
    }
}

/// One parsed sentence, before pairing.
#[derive(Debug, Default, Clone, Copy)]
struct Partial {
    lat: Option<f64>,
    lon: Option<f64>,
    alt: Option<f64>,
    speed: Option<f64>,
    course: Option<f64>,
    quality: Option<u8>,
    hdop: Option<f64>,
    from_gga: bool,
    from_rmc: bool,
}

/// What one GGA/RMC sentence holds.
enum Sentence {
    /// A position at a time of day (ns).
    Fix(i64, Partial),
    /// GGA of fix quality 0 (or none).
    NoFix,
    /// RMC of status `V` (or not `A`).
    Void,
    /// No time or no position: nothing to use.
    Empty,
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

    fn row(&self, message: String) -> Error {
        Error::BadRow {
            path: self.path.into(),
            line: self.line,
            message: format!("{}: {message}", self.kind),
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

    /// hhmmss.ss → nanoseconds of the day, exact.
    fn time(&self, f: &[&str]) -> Result<Option<i64>> {
        let s = f.get(1).map(|s| s.trim()).unwrap_or("");
        if s.is_empty() {
            return Ok(None);
        }
        let six = s.split('.').next().is_some_and(|i| i.len() == 6);
        match hhmmss_ns(s).filter(|_| six) {
            Some(ns) => Ok(Some(ns)),
            None => Err(self.bad("time", format!("not hhmmss.ss: {s:?}"))),
        }
    }

    /// The fields of a GGA or RMC sentence (`$` to before `*`).
    fn sentence(&self, f: &[&str]) -> Result<Sentence> {
        let Some(tod) = self.time(f)? else {
            return Ok(Sentence::Empty);
        };
        let mut p = Partial::default();
        if self.kind == "GGA" {
            // $--GGA,time,lat,N,lon,E,quality,sats,hdop,alt,M,sep,M,...
            let q = self.num(f, 6, "fix quality")?.unwrap_or(0.0);
            if q <= 0.0 {
                return Ok(Sentence::NoFix);
            }
            p.quality = Some(q.min(255.0) as u8);
            p.lat = self.coord(f, 2, "latitude", 'N', 'S')?;
            p.lon = self.coord(f, 4, "longitude", 'E', 'W')?;
            p.hdop = self.num(f, 8, "hdop")?;
            let alt = self.num(f, 9, "altitude")?;
            let sep = self.num(f, 11, "geoid separation")?;
            p.alt = alt.map(|a| a + sep.unwrap_or(0.0));
            p.from_gga = true;
        } else {
            // $--RMC,time,status,lat,N,lon,E,speed kn,course,date,...
            if f.get(2).map(|s| s.trim()) != Some("A") {
                return Ok(Sentence::Void);
            }
            p.lat = self.coord(f, 3, "latitude", 'N', 'S')?;
            p.lon = self.coord(f, 5, "longitude", 'E', 'W')?;
            p.speed = self.num(f, 7, "speed")?.map(|v| v * KNOT_M_S);
            p.course = self.num(f, 8, "course")?;
            p.from_rmc = true;
        }
        if p.lat.is_none() || p.lon.is_none() {
            return Ok(Sentence::Empty);
        }
        Ok(Sentence::Fix(tod, p))
    }
}

/// Line numbers for a warning: the first few, then how many more.
fn lines_named(lines: &[u64]) -> String {
    let mut s = lines
        .iter()
        .take(LINES_NAMED)
        .map(u64::to_string)
        .collect::<Vec<_>>()
        .join(", ");
    if lines.len() > LINES_NAMED {
        s.push_str(&format!(" and {} more", lines.len() - LINES_NAMED));
    }
    s
}

/// What a failed sentence's error says, without the file name.
fn reason(e: &Error) -> String {
    match e {
        Error::BadCell {
            column, message, ..
        } => format!("{column}: {message}"),
        Error::BadRow { message, .. } => message.clone(),
        other => other.to_string(),
    }
}

/// An epoch being assembled: continuous time (ns) and what it holds.
struct Slot {
    t_ns: i64,
    p: Partial,
}

/// The counts behind the warnings and the no-fix error.
#[derive(Default)]
struct Tally {
    /// (line, what failed) of the skipped sentences.
    bad: Vec<(u64, String)>,
    /// Lines of the sentences read without a checksum.
    unchecked: Vec<u64>,
    no_fix_gga: usize,
    void_rmc: usize,
    /// Lines where the time stepped back, and the epochs that dropped.
    steps_back: Vec<u64>,
    dropped: usize,
    /// Lines of a second GGA or RMC in one epoch.
    repeats: Vec<u64>,
}

impl Tally {
    fn warnings(&self, path: &Path) -> Vec<String> {
        let file = path.display();
        let mut w = Vec::new();
        if !self.bad.is_empty() {
            let first: Vec<String> = self
                .bad
                .iter()
                .take(LINES_NAMED)
                .map(|(l, r)| format!("line {l}: {r}"))
                .collect();
            let more = self.bad.len().saturating_sub(LINES_NAMED);
            w.push(format!(
                "{file}: skipped {} bad GGA/RMC sentence(s) ({}{}); --strict-nmea refuses them",
                self.bad.len(),
                first.join("; "),
                if more > 0 {
                    format!("; and {more} more")
                } else {
                    String::new()
                }
            ));
        }
        if !self.unchecked.is_empty() {
            w.push(format!(
                "{file}: {} GGA/RMC sentence(s) without a checksum read unchecked (line {})",
                self.unchecked.len(),
                lines_named(&self.unchecked)
            ));
        }
        if !self.steps_back.is_empty() {
            w.push(format!(
                "{file}: the time of day steps back {} time(s) (line {}); the later reading \
                 is kept: {} earlier epoch(s) stamped at or after the new time dropped",
                self.steps_back.len(),
                lines_named(&self.steps_back),
                self.dropped
            ));
        }
        if !self.repeats.is_empty() {
            w.push(format!(
                "{file}: {} GGA/RMC sentence(s) repeat an epoch's time (line {}); the later \
                 one is kept",
                self.repeats.len(),
                lines_named(&self.repeats)
            ));
        }
        w
    }

    /// The error for a file without a single usable epoch.
    fn nothing_left(&self, path: &Path) -> Error {
        if self.no_fix_gga + self.void_rmc + self.bad.len() == 0 {
            return Error::Empty { path: path.into() };
        }
        let mut message = format!(
            "no fix to read: skipped {} GGA of fix quality 0 (no fix) and {} RMC of status V \
             (void)",
            self.no_fix_gga, self.void_rmc
        );
        if !self.bad.is_empty() {
            message.push_str(&format!(
                ", and {} bad sentence(s) (line {}: {})",
                self.bad.len(),
                self.bad[0].0,
                self.bad[0].1
            ));
        }
        Error::BadLog {
            path: path.into(),
            message,
        }
    }
}

/// Parses NMEA text (`path` names it in errors and warnings; see the module
/// doc for `strict`).
pub fn parse_nmea(text: &str, path: &Path, strict: bool) -> Result<NmeaRead> {
    let mut slots: Vec<Slot> = Vec::new();
    let mut days = DayCounter::default();
    let mut tally = Tally::default();
    for (i, raw) in text.lines().enumerate() {
        let line = i as u64 + 1;
        let starts: Vec<usize> = raw.match_indices('$').map(|(k, _)| k).collect();
        for (n, &start) in starts.iter().enumerate() {
            let end = starts.get(n + 1).copied().unwrap_or(raw.len());
            let sentence = raw[start..end].trim_end();
            let kind = match sentence.get(3..6) {
                Some("GGA") => "GGA",
                Some("RMC") => "RMC",
                _ => continue,
            };
            let ctx = Ctx { path, line, kind };
            let fused = n + 1 < starts.len();
            match read_one(&ctx, sentence, fused, strict, &mut tally) {
                Ok(Sentence::Fix(tod, p)) => {
                    place(&mut slots, days.time_ns(tod), p, line, &mut tally)
                }
                Ok(Sentence::NoFix) => tally.no_fix_gga += 1,
                Ok(Sentence::Void) => tally.void_rmc += 1,
                Ok(Sentence::Empty) => {}
                Err(e) if strict => return Err(e),
                Err(e) => tally.bad.push((line, reason(&e))),
            }
        }
    }
    let epochs: Vec<NmeaEpoch> = slots
        .into_iter()
        .filter_map(|s| {
            Some(NmeaEpoch {
                t: ns_to_s(s.t_ns),
                lat: s.p.lat?,
                lon: s.p.lon?,
                alt: s.p.alt,
                speed: s.p.speed,
                course: s.p.course,
                quality: s.p.quality,
                hdop: s.p.hdop,
            })
        })
        .collect();
    if epochs.is_empty() {
        return Err(tally.nothing_left(path));
    }
    Ok(NmeaRead {
        epochs,
        warnings: tally.warnings(path),
    })
}

/// Checks one GGA/RMC sentence (`fused`: another `$` follows it on its line)
/// and reads its fields.
fn read_one(
    ctx: &Ctx,
    sentence: &str,
    fused: bool,
    strict: bool,
    tally: &mut Tally,
) -> Result<Sentence> {
    let data = match checksum(sentence) {
        Checksum::Good => sentence.rsplit_once('*').map_or(sentence, |(d, _)| d),
        Checksum::Wrong { given, computed } => {
            return Err(ctx.row(format!(
                "wrong checksum (*{given:02X} in the file, *{computed:02X} computed)"
            )))
        }
        Checksum::Malformed => return Err(ctx.row("malformed checksum (not *hh)".into())),
        Checksum::Absent if fused => {
            return Err(ctx.row(
                "cut short: another sentence ($) follows on the same line before its end".into(),
            ))
        }
        Checksum::Absent if strict => {
            return Err(ctx.row(format!("no checksum in {sentence:?}")));
        }
        Checksum::Absent => {
            let n = sentence.split(',').count();
            let whole = if ctx.kind == "GGA" {
                GGA_FIELDS
            } else {
                RMC_FIELDS
            };
            if n < whole {
                return Err(ctx.row(format!(
                    "cut short: {n} fields and no checksum, a whole {} has {whole}",
                    ctx.kind
                )));
            }
            tally.unchecked.push(ctx.line);
            sentence
        }
    };
    let f: Vec<&str> = data.split(',').collect();
    ctx.sentence(&f)
}

/// Puts a fix at continuous time `t_ns` into the epochs (see the module doc
/// for a time that steps back or repeats).
fn place(slots: &mut Vec<Slot>, t_ns: i64, p: Partial, line: u64, tally: &mut Tally) {
    if slots.last().is_some_and(|s| s.t_ns > t_ns) {
        tally.steps_back.push(line);
        while slots.last().is_some_and(|s| s.t_ns >= t_ns) {
            slots.pop();
            tally.dropped += 1;
        }
    }
    if slots.last().is_none_or(|s| s.t_ns != t_ns) {
        slots.push(Slot {
            t_ns,
            p: Partial::default(),
        });
    }
    let Some(Slot { p: e, .. }) = slots.last_mut() else {
        return;
    };
    if (p.from_gga && e.from_gga) || (p.from_rmc && e.from_rmc) {
        tally.repeats.push(line);
    }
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
        e.from_rmc = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Appends the checksum to a sentence body (between `$` and `*`).
    fn with_sum(body: &str) -> String {
        let x = body.bytes().fold(0u8, |a, b| a ^ b);
        format!("${body}*{x:02X}")
    }

    fn lenient(text: &str) -> NmeaRead {
        parse_nmea(text, Path::new("f.nmea"), false).unwrap()
    }

    const GGA: &str = "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47";

    #[test]
    fn classic_gga_decodes_by_hand() {
        // The textbook sentence; its checksum *47 is the published one.
        assert!(checksum_ok(GGA));
        let r = lenient(GGA);
        let e = r.epochs;
        assert_eq!(e.len(), 1);
        assert!(r.warnings.is_empty(), "{:?}", r.warnings);
        // 48° + 7.038'/60 = 48.1173°; 11° + 31'/60 = 11.516667°.
        assert!((e[0].lat - 48.1173).abs() < 1e-9);
        assert!((e[0].lon - (11.0 + 31.0 / 60.0)).abs() < 1e-9);
        assert_eq!(e[0].t, 12.0 * 3600.0 + 35.0 * 60.0 + 19.0);
        assert!((e[0].alt.unwrap() - (545.4 + 46.9)).abs() < 1e-9);
        assert_eq!(e[0].quality, Some(1));
    }

    #[test]
    fn classic_rmc_pairs_with_gga() {
        // Textbook RMC (checksum *6A published): 022.4 kn, course 084.4°.
        let rmc = "$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A";
        let e = lenient(&format!("{GGA}\n{rmc}\n")).epochs;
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
        let e = lenient(&format!("{a}\n{b}\n")).epochs;
        assert!((e[0].lat + (33.0 + 45.5 / 60.0)).abs() < 1e-9);
        assert!((e[0].lon + 70.5).abs() < 1e-9);
        assert_eq!(e[1].t - e[0].t, 1.0);
        assert_eq!(e[0].quality, Some(4));
    }

    #[test]
    fn times_are_exact_from_the_digits() {
        // 00:02:31.42 is 151.42 s, not 120 + 31.42 = 151.42000000000002.
        let s = with_sum("GPGGA,000231.42,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,");
        assert_eq!(lenient(&s).epochs[0].t, 151.42);
    }

    #[test]
    fn strict_refuses_a_bad_checksum_naming_the_line() {
        let bad = GGA.replace("123519", "123520");
        let text = format!("{GGA}\n$GPGSV,junk\n{bad}\n");
        let err = parse_nmea(&text, Path::new("f.nmea"), true)
            .unwrap_err()
            .to_string();
        assert!(err.contains("f.nmea:3"), "{err}");
        assert!(err.contains("checksum"), "{err}");
        // Lenient: skipped, named, the good one read.
        let r = lenient(&text);
        assert_eq!(r.epochs.len(), 1);
        assert_eq!(r.warnings.len(), 1, "{:?}", r.warnings);
        let w = &r.warnings[0];
        // "123519" → "123520" changes the XOR by ('1' ^ '2') ^ ('9' ^ '0')
        // = 0x03 ^ 0x09 = 0x0A: *47 given, 0x47 ^ 0x0A = *4D computed.
        assert!(
            w.contains("skipped 1 bad")
                && w.contains("line 3: GGA: wrong checksum (*47 in the file, *4D computed)"),
            "{w}"
        );
    }

    #[test]
    fn bad_field_names_line_and_field() {
        let s = with_sum("GPGGA,123519,4807.038,N,01131.000,X,1,08,0.9,545.4,M,46.9,M,,");
        let err = parse_nmea(&format!("\n{s}"), Path::new("f.nmea"), true)
            .unwrap_err()
            .to_string();
        assert!(err.contains("f.nmea:2"), "{err}");
        assert!(err.contains("longitude hemisphere"), "{err}");
        let r = lenient(&format!("{s}\n{GGA}\n"));
        assert_eq!(r.epochs.len(), 1);
        assert!(
            r.warnings[0].contains("line 1: GGA longitude hemisphere"),
            "{:?}",
            r.warnings
        );
    }

    #[test]
    fn fused_and_truncated_sentences_are_skipped() {
        // A GGA cut off by the next sentence, and an RMC cut off by the line end.
        let text = format!(
            "$GPGGA,030130$GPGLL,4807.038,N,01131.000,E,123519,A*2C\n{GGA}\n$GPRMC,123520,A,4807.0\n"
        );
        let r = lenient(&text);
        assert_eq!(r.epochs.len(), 1);
        let w = &r.warnings[0];
        assert!(w.contains("skipped 2 bad"), "{w}");
        assert!(
            w.contains("line 1: GGA: cut short: another sentence"),
            "{w}"
        );
        assert!(w.contains("line 3: RMC: cut short: 4 fields"), "{w}");
        assert!(parse_nmea(&text, Path::new("f"), true).is_err());
    }

    #[test]
    fn checksum_less_sentences_are_read_and_counted() {
        let text = "$GPGGA,222449,3349.0337,S,01843.9282,E,1,07,02.31,000115.4,M,0033.3,M,,\n\
                    $GPGGA,222450,3349.0337,S,01843.9282,E,1,07,02.31,000115.4,M,0033.3,M,,\n";
        let r = lenient(text);
        assert_eq!(r.epochs.len(), 2);
        assert_eq!(r.warnings.len(), 1);
        assert!(
            r.warnings[0]
                .contains("2 GGA/RMC sentence(s) without a checksum read unchecked (line 1, 2)"),
            "{:?}",
            r.warnings
        );
        // 33° 49.0337' S; 115.4 m MSL + 33.3 m geoid separation.
        assert!((r.epochs[0].lat + (33.0 + 49.0337 / 60.0)).abs() < 1e-12);
        assert!((r.epochs[0].alt.unwrap() - 148.7).abs() < 1e-9);
        let err = parse_nmea(text, Path::new("f"), true)
            .unwrap_err()
            .to_string();
        assert!(err.contains("f:1") && err.contains("no checksum"), "{err}");
    }

    #[test]
    fn a_time_that_steps_back_keeps_the_later_reading() {
        let at = |t: &str, lat: &str| {
            with_sum(&format!(
                "GPGGA,{t},{lat},N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,"
            ))
        };
        // 10, 11, 12 s, then the clock steps back to 11 s: 11 and 12 of the
        // first run are dropped, the later 11 and 12 kept.
        let text = [
            at("000010", "4807.000"),
            at("000011", "4807.001"),
            at("000012", "4807.002"),
            at("000011", "4807.011"),
            at("000012", "4807.012"),
        ]
        .join("\n");
        let r = lenient(&text);
        let t: Vec<f64> = r.epochs.iter().map(|e| e.t).collect();
        assert_eq!(t, [10.0, 11.0, 12.0]);
        assert!((r.epochs[1].lat - (48.0 + 7.011 / 60.0)).abs() < 1e-12);
        assert!(
            r.warnings[0].contains("steps back 1 time(s) (line 4)"),
            "{:?}",
            r.warnings
        );
        assert!(
            r.warnings[0].contains("2 earlier epoch(s)"),
            "{:?}",
            r.warnings
        );
        // A second GGA of one time: the later kept, said.
        let r = lenient(&[at("000010", "4807.000"), at("000010", "4807.005")].join("\n"));
        assert_eq!(r.epochs.len(), 1);
        assert!((r.epochs[0].lat - (48.0 + 7.005 / 60.0)).abs() < 1e-12);
        assert!(
            r.warnings[0].contains("repeat an epoch's time (line 2)"),
            "{:?}",
            r.warnings
        );
    }

    proptest::proptest! {
        #[test]
        fn never_panics(body in "[$GPNAMC,0-9.A-Z*é\\n-]{0,120}") {
            for strict in [false, true] {
                let _ = parse_nmea(&body, Path::new("p"), strict);
                let _ = parse_nmea(&format!("$GPGGA,{body}"), Path::new("p"), strict);
                let _ = parse_nmea(&with_sum(&format!("GPRMC,{body}")), Path::new("p"), strict);
            }
        }
    }

    #[test]
    fn no_fix_counts_what_was_skipped() {
        let no_fix = with_sum("GPGGA,123519,,,,,0,00,,,M,,M,,");
        let void = with_sum("GPRMC,123520,V,,,,,,,230394,,");
        let text = format!("{no_fix}\n{void}\n{void}\n");
        let err = parse_nmea(&text, Path::new("f"), false).unwrap_err();
        assert!(matches!(err, Error::BadLog { .. }));
        let err = err.to_string();
        assert!(
            err.contains("1 GGA of fix quality 0") && err.contains("2 RMC of status V"),
            "{err}"
        );
        let err = parse_nmea("$GPGSV,1,1\n", Path::new("f"), false).unwrap_err();
        assert!(matches!(err, Error::Empty { .. }));
    }
}
