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
use crate::io::ReadOptions;
use crate::log::{stream, GpsFix};
use crate::metrics::cep::TrackPoint;
use crate::trajectory::StateRow;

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
    pub estimates: Option<Vec<StateRow>>,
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
            let (fixes, warnings) = read_gps_file(path, opts)?;
            Ok(Track {
                kind: TrackKind::Gps,
                points: TrackPoint::from_gps(&fixes),
                estimates: None,
                warnings,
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
/// `alt, course, speed, hacc`) with the reader `fuse` uses
/// ([`crate::io::csv::open_gps_stream`]): the same header rules (any case,
/// `_deg`/`_rad` suffixes, the mapping's `gps` columns), checks (range,
/// negative `hacc`, time order), error texts and `skip_bad_rows`. An exact
/// repeat of a timestamp is dropped. Returns the fixes and the reader's
/// warnings (the skipped-row one).
pub fn read_gps_file(path: &Path, opts: &ReadOptions) -> Result<(Vec<GpsFix>, Vec<String>)> {
    // The stream opens `dir.join(mapping.file("gps"))`; naming the file
    // itself (joining an absolute path replaces `dir`) reads any file name.
    let mut opts = opts.clone();
    let full = std::path::absolute(path).map_err(|e| Error::io(path, e))?;
    opts.mapping
        .streams
        .entry(stream::GPS.to_string())
        .or_default()
        .file = Some(full.to_string_lossy().into_owned());
    let dir = full.parent().unwrap_or(Path::new("."));
    let mut gps = crate::io::csv::open_gps_stream(dir, &opts)?
        .ok_or_else(|| Error::MissingFile { path: path.into() })?;
    let mut fixes = Vec::new();
    while let Some(f) = gps.next()? {
        fixes.push(f);
    }
    let name = path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    Ok((fixes, gps.bad_row_warning(&name).into_iter().collect()))
}

/// [`read_gps_file`] with `mapping` and no skipping of bad rows: the fixes only.
pub fn read_gps_csv(path: &Path, mapping: &Mapping) -> Result<Vec<GpsFix>> {
    let opts = ReadOptions {
        mapping: mapping.clone(),
        ..Default::default()
    };
    read_gps_file(path, &opts).map(|(fixes, _)| fixes)
}
