//! Reads a trajectory to score (`rcv-est cep EST`): an `estimates.csv`, a
//! log's `gps.csv` (raw GPS is scored the same way), or any reference format.
//!
//! Why: `cep` compares "whatever the user has" against a reference; this
//! module turns each kind of file into the [`TrackPoint`]s of
//! [`crate::metrics::cep`].
//!
//! Dispatch ([`crate::io::reference::sniff`]): NMEA and VBO files are read
//! as references; a CSV with every `estimates.csv` column is an estimate
//! (its `sd_x, sd_y` give the NEES covariance, rotated from the estimate's
//! own Local frame, whose heading is fitted from `x, y` against `lat, lon`);
//! a CSV with `vx`, `vy`, `yaw` or `yaw_rate` is a truth CSV; any other CSV
//! with `t, lat, lon` is a GPS file (`hacc`, 1-σ m, when present, gives the
//! covariance hacc²·I). MCAP and TUM are refused with a clear message.
use std::path::Path;

use crate::error::{Error, Result};
use crate::io::mapping::Mapping;
use crate::io::reference::{self, Format};
use crate::io::timeofday::keep_in_order;
use crate::io::ReadOptions;
use crate::log::{stream, GpsFix};
use crate::metrics::cep::TrackPoint;
use crate::trajectory::EstimateRow;

/// What kind of file a track came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrackKind {
    /// An `estimates.csv`.
    Estimates,
    /// A GPS file (`gps.csv` layout).
    Gps,
    /// A reference-format file (truth CSV, NMEA, VBO).
    Reference,
}

/// A trajectory read from a file.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    pub kind: TrackKind,
    /// In ascending time.
    pub points: Vec<TrackPoint>,
    /// The rows themselves when the file was an `estimates.csv`.
    pub estimates: Option<Vec<EstimateRow>>,
    /// The reader's warnings (NMEA: what it skipped or chose).
    pub warnings: Vec<String>,
}

/// Reads a trajectory file of any supported kind (see the module doc;
/// `opts`: the mapping, and `strict_nmea` for an NMEA file).
pub fn read_track(path: &Path, opts: &ReadOptions) -> Result<Track> {
    let mapping = &opts.mapping;
    match reference::sniff(path)? {
        Format::Nmea | Format::Vbo => {
            let refs = reference::read_reference(path, opts)?;
            Ok(Track {
                kind: TrackKind::Reference,
                points: TrackPoint::from_reference(&refs.samples),
                estimates: None,
                warnings: refs.warnings,
            })
        }
        Format::Csv => {
            let headers = reference::csv_headers(path)?;
            if reference::is_estimates_header(&headers) {
                let rows = crate::io::estimates::read_estimates_csv(path)?;
                return Ok(Track {
                    kind: TrackKind::Estimates,
                    points: TrackPoint::from_estimates(&rows, None),
                    estimates: Some(rows),
                    warnings: Vec::new(),
                });
            }
            let has = |c: &str| {
                let name = mapping.column(stream::TRUTH, c).name;
                headers.contains(&name)
            };
            if ["vx", "vy", "yaw", "yaw_rate"].iter().any(|c| has(c)) {
                let refs = crate::io::csv::read_truth_csv(path, mapping)?;
                return Ok(Track {
                    kind: TrackKind::Reference,
                    points: TrackPoint::from_reference(&refs),
                    estimates: None,
                    warnings: Vec::new(),
                });
            }
            let fixes = read_gps_csv(path, mapping)?;
            Ok(Track {
                kind: TrackKind::Gps,
                points: TrackPoint::from_gps(&fixes),
                estimates: None,
                warnings: Vec::new(),
            })
        }
        Format::Mcap => {
            // An estimates.mcap (its /estimate rows), else a log's raw fixes.
            match crate::io::mcap::read_estimates_mcap(path) {
                Ok(rows) if !rows.is_empty() => Ok(Track {
                    kind: TrackKind::Estimates,
                    points: TrackPoint::from_estimates(&rows, None),
                    estimates: Some(rows),
                    warnings: Vec::new(),
                }),
                first => {
                    let opts = ReadOptions {
                        mapping: mapping.clone(),
                        ..Default::default()
                    };
                    match crate::io::mcap::read_log(path, &opts) {
                        Ok(log) if !log.gps.is_empty() => Ok(Track {
                            kind: TrackKind::Gps,
                            points: TrackPoint::from_gps(&log.gps),
                            estimates: None,
                            warnings: Vec::new(),
                        }),
                        Ok(_) => Err(Error::BadLog {
                            path: path.into(),
                            message: "neither /estimate rows nor GPS fixes to score".into(),
                        }),
                        Err(e) => Err(match first {
                            Err(first) => Error::BadLog {
                                path: path.into(),
                                message: format!(
                                    "not an estimates.mcap ({first}) nor a log with GPS ({e})"
                                ),
                            },
                            Ok(_) => e,
                        }),
                    }
                }
            }
        }
        Format::Tum => Err(Error::BadLog {
            path: path.into(),
            message: "a TUM file has no geodetic origin; score the estimates.csv it was \
                      exported from"
                .into(),
        }),
    }
}

/// Reads a `gps.csv`-layout file (SPEC section 2: `t, lat, lon` and optional
/// `alt, course, speed, hacc`), through the mapping's `gps` columns
/// (value = raw · scale + offset). Empty optional cells are absent values;
/// an exact repeat of a timestamp is dropped.
pub fn read_gps_csv(path: &Path, mapping: &Mapping) -> Result<Vec<GpsFix>> {
    let mut rdr = crate::io::open_csv(path)?;
    let headers = crate::io::csv_header(&mut rdr, path)?;
    const COLS: [&str; 7] = ["t", "lat", "lon", "alt", "course", "speed", "hacc"];
    let specs: Vec<_> = COLS
        .iter()
        .map(|c| mapping.column(stream::GPS, c))
        .collect();
    let idx: Vec<Option<usize>> = specs
        .iter()
        .map(|s| headers.iter().position(|h| h == s.name))
        .collect();
    for k in 0..3 {
        if idx[k].is_none() {
            return Err(Error::MissingColumn {
                path: path.into(),
                column: specs[k].name.clone(),
            });
        }
    }
    let mut out: Vec<GpsFix> = Vec::new();
    for (i, rec) in rdr.records().enumerate() {
        let line = rec
            .as_ref()
            .ok()
            .and_then(|r| r.position())
            .map_or(i as u64 + 2, |p| p.line());
        let rec = rec.map_err(|e| Error::BadRow {
            path: path.into(),
            line,
            message: e.to_string(),
        })?;
        let mut v = [None; 7];
        for k in 0..7 {
            let Some(j) = idx[k] else { continue };
            let cell = rec.get(j).unwrap_or("");
            if cell.is_empty() && k >= 3 {
                continue;
            }
            let x = cell
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| Error::BadCell {
                    path: path.into(),
                    line,
                    column: specs[k].name.clone(),
                    message: format!("not a finite number: {cell:?}"),
                })?;
            v[k] = Some(x * specs[k].scale + specs[k].offset);
        }
        let (t, lat, lon) = (
            v[0].unwrap_or_default(),
            v[1].unwrap_or_default(),
            v[2].unwrap_or_default(),
        );
        for (k, val, lim) in [(1, lat, 90.0), (2, lon, 180.0)] {
            if val.abs() > lim {
                return Err(Error::BadCell {
                    path: path.into(),
                    line,
                    column: specs[k].name.clone(),
                    message: format!("{val}° is out of range (±{lim}°)"),
                });
            }
        }
        if !keep_in_order(path, line, out.last().map(|p| p.t), t)? {
            continue;
        }
        out.push(GpsFix {
            t,
            lat,
            lon,
            alt: v[3],
            course: v[4],
            speed: v[5],
            hacc: v[6],
        });
    }
    if out.is_empty() {
        return Err(Error::Empty { path: path.into() });
    }
    Ok(out)
}
