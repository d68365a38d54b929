//! Reference (`--truth`) readers: one entry point over every format.
//!
//! Why: a reference comes as the SPEC truth CSV, as NMEA from an RTK rover or
//! as a VBOX `.vbo` file; `cep`, `fuse --truth`, `plot` and `report` call
//! [`read_reference`] and need not care which.
//!
//! Format detection ([`sniff`]): by extension first (`.vbo`; `.nmea`,
//! `.nma`, `.gga`; `.mcap`; `.tum`), else by content: a first non-empty line
//! that holds a `$` sentence is NMEA, a `File created` line or a `[header]` /
//! `[column names]` / `[data]` section is VBO, anything else is CSV. A CSV
//! with every `estimates.csv` column is read as an estimate (its lat, lon,
//! yaw, vx, vy, yaw rate), any other CSV as the SPEC truth CSV
//! ([`crate::io::csv::read_truth_csv`], with the mapping).
use std::io::Read;
use std::path::Path;

use crate::error::{Error, Result};
use crate::io::ReadOptions;
use crate::log::RefSample;
use crate::trajectory::{StateRow, ESTIMATE_COLUMNS};

/// A file format `cep` can be handed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Comma-separated values with a header row.
    Csv,
    /// NMEA 0183 sentences.
    Nmea,
    /// Racelogic VBOX text.
    Vbo,
    /// An MCAP file.
    Mcap,
    /// TUM trajectory text (`t x y z qx qy qz qw`).
    Tum,
}

/// Guesses the format of a file (see the module doc).
pub fn sniff(path: &Path) -> Result<Format> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "vbo" => return Ok(Format::Vbo),
        "nmea" | "nma" | "gga" => return Ok(Format::Nmea),
        "mcap" => return Ok(Format::Mcap),
        "tum" => return Ok(Format::Tum),
        _ => {}
    }
    let file = std::fs::File::open(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => Error::MissingFile { path: path.into() },
        _ => Error::io(path, e),
    })?;
    let mut head = Vec::with_capacity(8192);
    file.take(8192)
        .read_to_end(&mut head)
        .map_err(|e| Error::io(path, e))?;
    if head.starts_with(b"\x89MCAP") {
        return Ok(Format::Mcap);
    }
    let text = String::from_utf8_lossy(&head);
    let mut lines = text.lines().map(str::trim).filter(|l| !l.is_empty());
    if let Some(first) = lines.clone().next() {
        if first.contains("$GP") || first.contains("$GN") || first.starts_with('$') {
            return Ok(Format::Nmea);
        }
        if first.starts_with("File created") {
            return Ok(Format::Vbo);
        }
    }
    if lines.any(|l| {
        let l = l.to_ascii_lowercase();
        l == "[header]" || l == "[column names]" || l == "[data]"
    }) {
        return Ok(Format::Vbo);
    }
    Ok(Format::Csv)
}

/// The header row of a CSV file (trimmed).
pub fn csv_headers(path: &Path) -> Result<Vec<String>> {
    let mut rdr = ::csv::ReaderBuilder::new()
        .trim(::csv::Trim::All)
        .flexible(true)
        .from_path(path)
        .map_err(|e| crate::io::csv_open_error(path, e))?;
    let h = rdr.headers().map_err(|e| Error::BadRow {
        path: path.into(),
        line: 1,
        message: e.to_string(),
    })?;
    Ok(h.iter().map(str::to_string).collect())
}

/// True when a header has every `estimates.csv` column.
pub fn is_estimates_header(headers: &[String]) -> bool {
    ESTIMATE_COLUMNS
        .iter()
        .all(|c| headers.iter().any(|h| h == c))
}

/// State rows as reference samples.
pub fn estimates_to_reference(rows: &[StateRow]) -> Vec<RefSample> {
    rows.iter()
        .map(|r| RefSample {
            t: r.t,
            lat: r.lat,
            lon: r.lon,
            alt: None,
            vx: Some(r.vx),
            vy: Some(r.vy),
            yaw: Some(r.yaw),
            yaw_rate: Some(r.yaw_rate),
        })
        .collect()
}

/// A reference read from a file: its samples (ascending time) and the
/// warnings of the reader (what it skipped or chose; each names the file).
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    pub samples: Vec<RefSample>,
    pub warnings: Vec<String>,
}

impl From<Vec<RefSample>> for Reference {
    fn from(samples: Vec<RefSample>) -> Self {
        Reference {
            samples,
            warnings: Vec::new(),
        }
    }
}

/// Reads a reference in any supported format (`opts`: the mapping, and
/// `strict_nmea` for an NMEA or VBO file).
pub fn read_reference(path: &Path, opts: &ReadOptions) -> Result<Reference> {
    let mapping = &opts.mapping;
    match sniff(path)? {
        Format::Nmea => {
            let r = crate::io::nmea::read_nmea(path, opts.strict_nmea)?;
            Ok(Reference {
                samples: r.epochs.iter().map(|e| e.to_reference()).collect(),
                warnings: r.warnings,
            })
        }
        Format::Vbo => {
            let r = crate::io::vbo::read_vbo(path, opts.strict_nmea)?;
            Ok(Reference {
                samples: r.samples,
                warnings: r.warnings,
            })
        }
        Format::Csv => {
            if is_estimates_header(&csv_headers(path)?) {
                let rows = crate::io::estimates::read_estimates_csv(path)?;
                Ok(estimates_to_reference(&rows).into())
            } else {
                crate::io::csv::read_truth_csv(path, mapping).map(Reference::from)
            }
        }
        Format::Mcap => {
            // The /truth topic of an MCAP log.
            let opts = ReadOptions {
                mapping: mapping.clone(),
                ..Default::default()
            };
            let log = crate::io::mcap::read_log(path, &opts)?;
            if log.truth.is_empty() {
                return Err(Error::BadLog {
                    path: path.into(),
                    message: format!(
                        "no reference samples on the {} topic",
                        mapping.topic("truth")
                    ),
                });
            }
            Ok(log.truth.into())
        }
        Format::Tum => Err(Error::BadLog {
            path: path.into(),
            message: "a TUM file has no geodetic origin and cannot be a reference; use a \
                      truth CSV (t, lat, lon)"
                .into(),
        }),
    }
}
