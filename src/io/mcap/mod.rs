//! MCAP logs and outputs (SPEC sections 3 and 4).
//!
//! Why: MCAP is what ROS 2 (rosbag2) and Foxglove record and view, so a log
//! can come straight from a robot and the estimates can be looked at next to
//! it. Built on the `mcap` crate (0.26, zstd and lz4); ROS 2 CDR messages are
//! decoded with the `cdr` crate into serde structs ([`ros2`]).
//!
//! - [`read_log`]: one channel per stream, topics from the mapping (default
//!   `/imu`, `/wheels`, `/steering`, `/gps`, `/road`, `/truth`); `json`
//!   messages whose fields are the SPEC's CSV columns, or ROS 2 `cdr`
//!   `sensor_msgs/msg/Imu` and `NavSatFix`. Streaming, memory bounded; see
//!   [`read`] for the policies on truncated and corrupt files.
//! - [`read::McapStreams`]: the same log a sample at a time, for the
//!   streamed forward `fuse` (`run::fuse_stream`).
//! - [`write_log`]: a [`Log`] as MCAP (JSON channels; IMU and GPS as ROS 2 CDR
//!   with `ros2`), so that `read_log` gives the same log back.
//! - [`write_estimates_mcap`]: `estimates.mcap` for Foxglove.
use std::path::Path;

use crate::error::Result;
use crate::io::ReadOptions;
use crate::log::Log;

pub mod channels;
pub mod dynamic;
pub mod read;
pub mod ros2;
pub mod ros2dyn;
pub mod write;

/// Reads an MCAP file into a [`Log`] (SPEC section 3; details in [`read`]).
///
/// Time of a sample is the message's own stamp where it has one (the JSON
/// `t` field, the ROS header stamp when not all zero), else its `log_time`.
/// Warnings (truncation, skipped no-fix GPS messages, skipped bad messages)
/// are in `log.warnings`. Ends with [`crate::io::checks::finish_log`].
pub fn read_log(path: &Path, opts: &ReadOptions) -> Result<Log> {
    read::read_log(path, opts)
}

/// [`read_log`] with the IMU samples kept as `I`s (the fuse path's
/// [`crate::log::ImuLean`]).
pub fn read_log_as<I: crate::log::ImuReading>(path: &Path, opts: &ReadOptions) -> Result<Log<I>> {
    read::read_log(path, opts)
}

/// [`read_log`] over an MCAP file's bytes held in memory (the same code,
/// without the disk; used by the fuzz target `fuzz/fuzz_targets/mcap.rs`).
/// `name` stands for the file in errors and warnings.
pub fn read_log_from_bytes(name: &Path, bytes: &[u8], opts: &ReadOptions) -> Result<Log> {
    read::read_log_from_bytes(name, bytes, opts)
}

/// Writes a log as MCAP, atomically (never over an existing file unless
/// `force`): zstd chunks with message indexes and a summary; one channel per
/// non-empty stream on the default topics. Messages are JSON objects with the
/// CSV columns (`jsonschema` schemas named `rcv_est.<Stream>`), with a
/// `log_time` equal to `t` in nanoseconds. With `ros2`, IMU and GPS are
/// ROS 2 CDR `sensor_msgs/msg/Imu` and `sensor_msgs/msg/NavSatFix` instead;
/// NavSatFix has no course or speed, so those GPS columns are not written in
/// that mode (details in [`write`]).
pub fn write_log(log: &Log, path: &Path, force: bool, ros2: bool) -> Result<()> {
    write::write_log(log, path, force, ros2)
}

/// Writes `estimates.mcap`: rows on `/estimate`, `foxglove.LocationFix` on
/// `/estimate/fix` and the raw fixes on `/gps/raw` (details in [`write`]);
/// `log_time` and the fixes' stamps are t + `unix_offset_ns` (the log's
/// [`crate::log::Log::unix_offset_ns`]), or t itself without it.
pub fn write_estimates_mcap(
    path: &Path,
    rows: &[crate::trajectory::StateRow],
    gps: &[crate::log::GpsFix],
    unix_offset_ns: Option<i64>,
    force: bool,
) -> Result<()> {
    write::write_estimates_mcap(path, rows, gps, unix_offset_ns, force)
}

/// Reads the estimate rows (`/estimate`) of an `estimates.mcap` written by
/// [`write_estimates_mcap`], in time order.
pub fn read_estimates_mcap(path: &Path) -> Result<Vec<crate::trajectory::StateRow>> {
    read::read_estimates(path)
}
