//! Running the estimator on a log file and writing its outputs: the work
//! behind `rcv-est fuse` (and `report LOG`), as plain library calls.
//!
//! [`FuseSettings`] is the documented, clap-free form of the `fuse` options.
//! [`fuse_log`] reads one log, runs [`crate::estimator::estimate`], and writes
//! `estimates.csv` (+ `.mcap`, `.tum`), `innovations.csv` and `summary.json`
//! into one folder, every file atomically.
//!
//! With smoothing off, a CSV log directory or an MCAP file, and only
//! `estimates.csv` asked for ([`can_stream`]), [`fuse_log`] streams instead
//! ([`fuse_stream`]): the CSV files are read a row at a time, an MCAP file
//! a message at a time ([`crate::io::mcap::read::McapStreams`]), the online filters
//! ([`crate::estimator::dynamics::DynFilter`],
//! [`crate::estimator::nav::NavFilter`]) run sample by sample and each row is
//! written as it is produced, so memory does not grow with the log.
//! [`fuse_log_in_memory`] is the in-memory path (smoothing, MCAP/TUM
//! outputs, and the fallback of a streamed run that cannot give its result:
//! an IMU gap, an MCAP file too far out of time order).
mod apart;
mod checks;
mod in_memory;
mod score;
mod streamed;
mod summary;

pub use checks::*;
pub use in_memory::*;
pub use score::*;
pub use streamed::fuse_stream;
pub use summary::*;

use std::path::{Path, PathBuf};

use crate::config::Config;
use crate::error::Result;
use crate::io::ReadOptions;
use crate::vehicle::Vehicle;

/// Output formats of `fuse --format`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Formats {
    /// `estimates.csv` (always on: the other outputs read from it).
    pub csv: bool,
    /// `estimates.mcap` (Foxglove).
    pub mcap: bool,
    /// `estimates.tum` (evo), and `reference.tum` with a reference.
    pub tum: bool,
    /// `estimates.geojson` (a map).
    pub geojson: bool,
    /// `estimates.kml` (Google Earth).
    pub kml: bool,
}

impl Default for Formats {
    fn default() -> Self {
        Formats {
            csv: true,
            mcap: false,
            tum: false,
            geojson: false,
            kml: false,
        }
    }
}

/// Everything `fuse` needs, without clap.
#[derive(Debug, Clone)]
pub struct FuseSettings {
    /// Estimator configuration (file + command-line overrides).
    pub config: Config,
    /// The vehicle.
    pub vehicle: Vehicle,
    /// How to read logs.
    pub read: ReadOptions,
    /// Reference trajectory for the accuracy block of the summary.
    pub truth: Option<PathBuf>,
    /// Score each log against its own reference (`truth.csv` in its
    /// directory, or its `/truth` topic) instead of `truth` (`--truth auto`).
    pub truth_auto: bool,
    /// Added to the reference's time stamps before scoring, s
    /// (`--truth-time-offset`: a reference on another clock).
    pub truth_time_offset_s: f64,
    /// Fuse only the samples stamped at or after this time, s, on the log's
    /// own clock (`--start`).
    pub start_s: Option<f64>,
    /// Fuse only the samples stamped at or before this time, s (`--end`).
    pub end_s: Option<f64>,
    /// Output formats.
    pub formats: Formats,
    /// Overwrite existing outputs.
    pub force: bool,
    /// The body point `estimates.csv` describes (the vehicle's `[mounting]`).
    pub output_point: crate::mounting::OutputPoint,
    /// The command line that asked for the run, for `summary.json`'s
    /// `command` (`None` outside the command line).
    pub command: Option<String>,
}

impl FuseSettings {
    /// A run of `vehicle` with `config` and everything else as `fuse`
    /// without options has it: logs read as they are, no reference, the
    /// whole log, `estimates.csv` alone at the CoG, no overwriting.
    pub fn new(config: Config, vehicle: Vehicle) -> Self {
        FuseSettings {
            config,
            vehicle,
            read: ReadOptions::default(),
            truth: None,
            truth_auto: false,
            truth_time_offset_s: 0.0,
            start_s: None,
            end_s: None,
            formats: Formats::default(),
            force: false,
            output_point: Default::default(),
            command: None,
        }
    }
}

/// Reads one log, estimates, writes the outputs into `out_dir`; returns the
/// summary. Streams ([`fuse_stream`]) when [`can_stream`], else reads the
/// whole log into memory ([`fuse_log_in_memory`]).
pub fn fuse_log(log_path: &Path, out_dir: &Path, s: &FuseSettings) -> Result<Summary> {
    fuse_log_with(log_path, out_dir, s, Pipeline::Auto)
}

/// Which pipeline [`fuse_log_with`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pipeline {
    /// Stream when possible ([`can_stream`]), else in memory.
    Auto,
    /// Always read the whole log into memory (the batch path).
    InMemory,
}

/// Length of the log prefix, s (from the first IMU sample), on which the
/// streaming path estimates the GPS latency when it is not configured.
pub const LATENCY_PREFIX_S: f64 = 300.0;

/// Whether `fuse` streams this run: smoothing off, a CSV directory or an
/// `.mcap` file, and only `estimates.csv` asked for (MCAP/TUM/GeoJSON/KML outputs and
/// the RTS smoothers need every row in memory), and neither `--truth auto`
/// (the log's own reference is read with the whole log) nor `--start` /
/// `--end` (the log is cut in memory). A streamed pass that finds
/// a gap in the IMU stream publishes nothing and falls back to the
/// in-memory path, which can undo an IMU clock jump; so does one on an
/// MCAP file that the bounded reordering cannot put in time order
/// ([`crate::io::mcap::read::McapStreams`]), and, before its pass, a log
/// whose course and speed have a delay of their own
/// ([`crate::estimator::velocity_latency`]).
pub fn can_stream(log_path: &Path, s: &FuseSettings) -> bool {
    // The streamed path has no [mounting] (IMU, antenna and output at the CoG).
    s.vehicle.mounting.is_zero()
        && s.output_point == crate::mounting::OutputPoint::Cog
        && !s.config.smooth
        && !s.formats.mcap
        && !s.formats.tum
        && !s.formats.geojson
        && !s.formats.kml
        && !s.truth_auto
        && s.start_s.is_none()
        && s.end_s.is_none()
        && (log_path.is_dir() || is_mcap(log_path))
}

/// An existing `.mcap` file (the in-memory reader's test).
fn is_mcap(path: &Path) -> bool {
    path.is_file()
        && path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
}

/// [`fuse_log`] with the pipeline chosen by the caller.
pub fn fuse_log_with(
    log_path: &Path,
    out_dir: &Path,
    s: &FuseSettings,
    pipeline: Pipeline,
) -> Result<Summary> {
    if s.force {
        // No report of earlier estimates is left beside the new ones.
        crate::provenance::remove_stale_report(out_dir)?;
    }
    if pipeline == Pipeline::Auto && can_stream(log_path, s) {
        fuse_stream(log_path, out_dir, s)
    } else {
        fuse_log_in_memory(log_path, out_dir, s)
    }
}
