//! MCAP logs (SPEC section 3). Filled by the MCAP issue.
use std::path::Path;

use crate::error::{Error, Result};
use crate::io::ReadOptions;
use crate::log::Log;

/// Reads an MCAP file into a [`Log`].
pub fn read_log(path: &Path, _opts: &ReadOptions) -> Result<Log> {
    Err(Error::Other(format!(
        "{}: MCAP reader not built yet",
        path.display()
    )))
}

/// Writes a log as MCAP (JSON channels; ROS 2 CDR for IMU and GPS with `ros2`).
pub fn write_log(_log: &Log, path: &Path, _force: bool, _ros2: bool) -> Result<()> {
    Err(Error::Other(format!(
        "{}: MCAP writer not built yet",
        path.display()
    )))
}

/// Writes `estimates.mcap`: rows on `/estimate`, `foxglove.LocationFix` on
/// `/estimate/fix` and the raw fixes on `/gps/raw`.
pub fn write_estimates_mcap(
    path: &Path,
    _rows: &[crate::trajectory::EstimateRow],
    _gps: &[crate::log::GpsFix],
    _force: bool,
) -> Result<()> {
    Err(Error::Other(format!(
        "{}: MCAP writer not built yet",
        path.display()
    )))
}
