//! Racelogic VBOX `.vbo` reader → reference samples.
//!
//! Why: the thesis's reference is a VBOX; its native text format is read
//! directly by `cep --truth` (and as a trajectory to score).
//!
//! Layout: sections headed `[header]`, `[channel units]`, `[comments]`,
//! `[column names]`, `[data]`, ... `[header]` lists the channels, one per
//! line; the `[column names]` section holds one line of space-separated
//! names, split against the header's channels (a name may hold a space:
//! [`split_column_names`]); `[data]` holds one space-separated row per
//! sample. Columns used (names matched case-insensitively):
//!
//! | column | unit in the file | becomes |
//! |---|---|---|
//! | `time` | UTC hhmmss.ss | `t`, seconds of the day, exact from the digits (+86 400 s per midnight passed) |
//! | `lat` | minutes, north positive | degrees |
//! | `long` / `lon` | minutes, **west positive** | degrees **east** (sign flipped) |
//! | `height` (optional) | m | `alt` |
//! | `velocity` (optional) | km/h | `vx`, m/s (speed over ground taken as body vx) |
//! | `heading` (optional) | degrees clockwise from north | `yaw`, degrees ENU counter-clockwise from east |
//!
//! A `[data]` row that fails (a field count other than the column names',
//! a cell that does not parse, a position out of range) is skipped and
//! counted in one warning naming the first lines and what failed; strict
//! reading (`--strict-nmea`, the one policy of the reference text readers)
//! refuses the file at that row instead, naming the file, the line and the
//! column. Rows in ascending time; an exact repeat of a time is dropped, a
//! time that goes back is an error ([`keep_in_order`]).
use std::path::Path;

use crate::error::{Error, Result};
use crate::io::timeofday::{hhmmss_ns, keep_in_order, ns_to_s, DayCounter};
use crate::log::RefSample;

/// At most this many skipped rows are named in the warning.
const LINES_NAMED: usize = 5;

/// A `.vbo` file read: its samples and the reader's warnings.
#[derive(Debug, Clone, PartialEq)]
pub struct VboRead {
    /// In ascending time.
    pub samples: Vec<RefSample>,
    /// The skipped rows (lenient reading), in one warning naming the file.
    pub warnings: Vec<String>,
}

/// Reads a `.vbo` file; `strict`: refuse it at its first bad `[data]` row
/// (else the row is skipped and counted in one warning, as the NMEA reader
/// does with `--strict-nmea` off).
pub fn read_vbo(path: &Path, strict: bool) -> Result<VboRead> {
    let bytes = std::fs::read(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => Error::MissingFile { path: path.into() },
        _ => Error::io(path, e),
    })?;
    parse_vbo_with(&String::from_utf8_lossy(&bytes), path, strict)
}

/// Parses `.vbo` text strictly (`path` names it in errors): the first bad
/// row is an error.
pub fn parse_vbo(text: &str, path: &Path) -> Result<Vec<RefSample>> {
    parse_vbo_with(text, path, true).map(|r| r.samples)
}

/// Splits the `[column names]` line into one name per `[header]` channel:
/// a name may hold spaces (a VBOX Sport writes `battery vo` for the channel
/// `battery voltage`), so whitespace-separated words are joined where the
/// joined words begin the header's channel name at that place
/// (case-insensitive). Without a header, or when no such split gives one
/// name per channel, the words are the names.
fn split_column_names(line: &str, header: &[String]) -> Vec<String> {
    let words: Vec<String> = line
        .split_whitespace()
        .map(|s| s.to_ascii_lowercase())
        .collect();
    if header.is_empty() || words.len() <= header.len() {
        return words;
    }
    // groups[i][k]: the split of words[i..] over header[k..], if any.
    fn split(
        words: &[String],
        header: &[String],
        i: usize,
        k: usize,
        memo: &mut std::collections::HashMap<(usize, usize), Option<Vec<String>>>,
    ) -> Option<Vec<String>> {
        if i == words.len() || k == header.len() {
            return (i == words.len() && k == header.len()).then(Vec::new);
        }
        if let Some(v) = memo.get(&(i, k)) {
            return v.clone();
        }
        let mut found = None;
        // Longest join first, then the single word.
        for j in (i + 1..=words.len()).rev() {
            let name = words[i..j].join(" ");
            if j > i + 1 && !header[k].to_ascii_lowercase().starts_with(&name) {
                continue;
            }
            if let Some(mut rest) = split(words, header, j, k + 1, memo) {
                rest.insert(0, name);
                found = Some(rest);
                break;
            }
        }
        memo.insert((i, k), found.clone());
        found
    }
    split(&words, header, 0, 0, &mut Default::default()).unwrap_or(words)
}

/// Parses `.vbo` text (`path` names it in errors); `strict` as in [`read_vbo`].
pub fn parse_vbo_with(text: &str, path: &Path, strict: bool) -> Result<VboRead> {
    let mut skipped: Vec<(u64, String)> = Vec::new();
    let mut section = String::new();
    let mut header: Vec<String> = Vec::new();
    let mut names: Option<Vec<String>> = None;
    let mut cols: Option<[Option<usize>; 6]> = None;
    let mut out: Vec<RefSample> = Vec::new();
    let mut days = DayCounter::default();
    for (i, raw) in text.lines().enumerate() {
        let line = i as u64 + 1;
        let l = raw.trim();
        if l.is_empty() {
            continue;
        }
        if l.starts_with('[') && l.ends_with(']') {
            section = l[1..l.len() - 1].trim().to_ascii_lowercase();
            if section == "data" {
                let n = names.as_ref().ok_or_else(|| Error::BadRow {
                    path: path.into(),
                    line,
                    message: "[data] before any [column names] section".into(),
                })?;
                let find = |alts: &[&str]| n.iter().position(|c| alts.contains(&c.as_str()));
                let c = [
                    find(&["time"]),
                    find(&["lat", "latitude"]),
                    find(&["long", "lon", "longitude"]),
                    find(&["height", "alt", "altitude"]),
                    find(&["velocity", "velocity_kmh", "speed"]),
                    find(&["heading"]),
                ];
                for (k, name) in [(0, "time"), (1, "lat"), (2, "long")] {
                    if c[k].is_none() {
                        return Err(Error::MissingColumn {
                            path: path.into(),
                            column: name.into(),
                            found: Vec::new(),
                        });
                    }
                }
                cols = Some(c);
            }
            continue;
        }
        match section.as_str() {
            "header" => header.push(l.to_string()),
            "column names" => names = Some(split_column_names(l, &header)),
            "data" => {
                let (Some(c), Some(n)) = (cols, names.as_ref()) else {
                    continue;
                };
                let (tod, mut sample) = match parse_row(l, c, n, &header, path, line) {
                    Ok(row) => row,
                    Err(e) if !strict => {
                        skipped.push((line, reason(&e)));
                        continue;
                    }
                    Err(e) => return Err(e),
                };
                sample.t = ns_to_s(days.time_ns(tod));
                if !keep_in_order(path, line, out.last().map(|p| p.t), sample.t)? {
                    continue;
                }
                out.push(sample);
            }
            _ => {}
        }
    }
    if cols.is_none() {
        return Err(Error::BadLog {
            path: path.into(),
            message: "not a VBO file: no [data] section".into(),
        });
    }
    if out.is_empty() {
        return Err(match skipped.first() {
            Some((line, why)) => Error::BadLog {
                path: path.into(),
                message: format!("every data row is bad (first: line {line}: {why})"),
            },
            None => Error::Empty { path: path.into() },
        });
    }
    Ok(VboRead {
        samples: out,
        warnings: skipped_warning(path, &skipped).into_iter().collect(),
    })
}

/// The one warning of the skipped rows: (line, why) of each.
fn skipped_warning(path: &Path, skipped: &[(u64, String)]) -> Option<String> {
    if skipped.is_empty() {
        return None;
    }
    let first: Vec<String> = skipped
        .iter()
        .take(LINES_NAMED)
        .map(|(l, r)| format!("line {l}: {r}"))
        .collect();
    let more = skipped.len().saturating_sub(LINES_NAMED);
    Some(format!(
        "{}: skipped {} bad row(s) ({}{}); --strict-nmea refuses them",
        path.display(),
        skipped.len(),
        first.join("; "),
        if more > 0 {
            format!("; and {more} more")
        } else {
            String::new()
        }
    ))
}

/// One `[data]` row `l` (line `line`) against the column names `n`, the
/// header channels `header` and the used columns `c` (time, lat, long,
/// height, velocity, heading): the time of day (ns) and the sample (its `t`
/// is set by the caller).
fn parse_row(
    l: &str,
    c: [Option<usize>; 6],
    n: &[String],
    header: &[String],
    path: &Path,
    line: u64,
) -> Result<(i64, RefSample)> {
    let f: Vec<&str> = l.split_whitespace().collect();
    if f.len() != n.len() {
        let list = |v: &[String]| v.join(", ");
        return Err(Error::BadRow {
            path: path.into(),
            line,
            message: format!(
                "{} fields, the [column names] section has {} ({}){}",
                f.len(),
                n.len(),
                list(n),
                if header.is_empty() {
                    String::new()
                } else {
                    format!(
                        " and the [header] {} channels ({})",
                        header.len(),
                        list(header)
                    )
                }
            ),
        });
    }
    let bad = |k: usize, msg: &str| Error::BadCell {
        path: path.into(),
        line,
        column: n[c[k].unwrap_or(0)].clone(),
        message: format!("{msg}: {:?}", f[c[k].unwrap_or(0)]),
    };
    let num = |k: usize| -> Result<Option<f64>> {
        match c[k] {
            None => Ok(None),
            Some(j) => f[j]
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .map(Some)
                .ok_or_else(|| bad(k, "not a number")),
        }
    };
    let tod = c[0]
        .and_then(|j| hhmmss_ns(f[j]))
        .ok_or_else(|| bad(0, "not a time hhmmss.ss"))?;
    let lat_min = num(1)?.unwrap_or(f64::NAN);
    let lon_min_west = num(2)?.unwrap_or(f64::NAN);
    let (lat, lon) = (lat_min / 60.0, -lon_min_west / 60.0);
    if lat.abs() > 90.0 {
        return Err(bad(1, "latitude beyond ±90° (expected minutes)"));
    }
    if lon.abs() > 180.0 {
        return Err(bad(2, "longitude beyond ±180° (expected minutes)"));
    }
    Ok((
        tod,
        RefSample {
            t: 0.0,
            lat,
            lon,
            alt: num(3)?,
            vx: num(4)?.map(|v| v / 3.6),
            vy: None,
            yaw: num(5)?.map(|h| crate::geo::course_deg_to_enu_yaw(h).to_degrees()),
            yaw_rate: None,
        },
    ))
}

/// What a skipped row's error says, without the file name (the warning names it once).
fn reason(e: &Error) -> String {
    match e {
        Error::BadCell {
            column, message, ..
        } => format!("column `{column}`: {message}"),
        Error::BadRow { message, .. } => message.clone(),
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const VBO: &str = "File created on 31/07/2006 @ 11:56:41

[header]
satellites
time
latitude
longitude
velocity kmh
heading
height

[comments]
test file

[column names]
sats time lat long velocity heading height

[data]
009 115641.20 +03574.81200 +00060.00000 036.000 090.00 +00012.50
009 115641.30 +03574.81260 -00030.00000 036.000 000.00 +00012.60
";

    #[test]
    fn west_positive_minutes_become_degrees_east() {
        let r = parse_vbo(VBO, Path::new("a.vbo")).unwrap();
        assert_eq!(r.len(), 2);
        // 3574.812' / 60 = 59.5802°; +60' west = 1° W = −1°; −30' west = +0.5° E.
        assert!((r[0].lat - 59.5802).abs() < 1e-12);
        assert!((r[0].lon + 1.0).abs() < 1e-12);
        assert!((r[1].lon - 0.5).abs() < 1e-12);
        assert!((r[0].t - (11.0 * 3600.0 + 56.0 * 60.0 + 41.2)).abs() < 1e-6);
        assert!((r[1].t - r[0].t - 0.1).abs() < 1e-6);
        assert!((r[0].vx.unwrap() - 10.0).abs() < 1e-12); // 36 km/h
        assert!(r[0].yaw.unwrap().abs() < 1e-9); // heading 90° (east) → yaw 0
        assert!((r[1].yaw.unwrap() - 90.0).abs() < 1e-9); // north → 90° ENU
        assert_eq!(r[0].alt, Some(12.5));
    }

    #[test]
    fn bad_cell_names_line_and_column() {
        let text = VBO.replace("+00012.60", "+0001x.60");
        let err = parse_vbo(&text, Path::new("a.vbo"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("a.vbo:20"), "{err}");
        assert!(err.contains("`height`"), "{err}");
        let text = VBO.replace("009 115641.30 ", "009 ");
        let err = parse_vbo(&text, Path::new("a.vbo"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("a.vbo:20"), "{err}");
    }

    proptest::proptest! {
        #[test]
        fn never_panics(body in "[\\[\\] a-z0-9.+\\-é\\n]{0,200}") {
            let _ = parse_vbo(&body, Path::new("p"));
            let _ = parse_vbo(&format!("[column names]\ntime lat long\n[data]\n{body}"), Path::new("p"));
        }
    }

    #[test]
    fn missing_lat_column() {
        let text = VBO.replace("sats time lat long", "sats time latx long");
        let err = parse_vbo(&text, Path::new("a.vbo"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("`lat`"), "{err}");
    }
}
