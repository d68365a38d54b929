//! Options shared by several commands, flattened into each command's clap
//! `Args`: the figure options (`plot`, `report`) and the vehicle and method
//! of a run (`fuse`, `tune`, `report LOG`).
use anyhow::Context;
use clap::Args;

use crate::cli::fuse::MethodArg;
use rcv_est::config::Config;
use rcv_est::vehicle::Vehicle;

/// How figures are drawn.
#[derive(Debug, Clone, Args)]
pub struct FigureArgs {
    /// Resolution in dots per inch; text and lines scale with it (96 = nominal).
    #[arg(long, default_value_t = 96, value_name = "N")]
    pub dpi: u32,
    /// Figure size in pixels, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x800", value_name = "WxH", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Fixed colour range of the horizontal error on the trajectory, metres
    /// (default: 0 to the 99th percentile).
    #[arg(long, value_name = "MIN:MAX", value_parser = parse_range)]
    pub error_range: Option<(f64, f64)>,
    /// Draw the figures as SVG (vector, for papers) instead of PNG
    /// (`report`: the HTML embeds them, the Markdown links figures/*.svg).
    #[arg(long)]
    pub svg: bool,
}

/// The vehicle and the estimation method of a run.
#[derive(Debug, Clone, Args)]
pub struct VehicleArgs {
    /// Vehicle: `rcv` (default, Table 3.1), `rav4`, or a TOML file.
    #[arg(long, value_name = "NAME|FILE", default_value = "rcv")]
    pub vehicle: String,
    /// Estimation method (overrides the config's `method`).
    #[arg(long, value_enum)]
    pub method: Option<MethodArg>,
}

impl VehicleArgs {
    /// The vehicle and the estimator configuration: `config` (a TOML file,
    /// else the defaults) with this `--method` and the run's `gps_latency`
    /// (s) and smoothing flags applied, checked.
    pub fn load(
        &self,
        config: Option<&std::path::Path>,
        gps_latency: Option<f64>,
        smooth: bool,
        no_smooth: bool,
    ) -> anyhow::Result<(Vehicle, Config)> {
        let config = crate::cli::fuse::estimator_config(
            config,
            self.method,
            gps_latency,
            smooth,
            no_smooth,
        )?;
        let vehicle = Vehicle::by_name_or_file(&self.vehicle).context("reading --vehicle")?;
        Ok((vehicle, config))
    }
}

/// Parses `WxH` (pixels).
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("{s:?}: expected WIDTHxHEIGHT in pixels, e.g. 1280x800"))?;
    let w: u32 = w
        .trim()
        .parse()
        .map_err(|_| format!("{s:?}: width is not a whole number"))?;
    let h: u32 = h
        .trim()
        .parse()
        .map_err(|_| format!("{s:?}: height is not a whole number"))?;
    if !(200..=10_000).contains(&w) || !(200..=10_000).contains(&h) {
        return Err(format!("{s:?}: each side must be 200 to 10000 px"));
    }
    Ok((w, h))
}

/// Parses `MIN:MAX` (metres, 0 ≤ MIN < MAX).
pub fn parse_range(s: &str) -> Result<(f64, f64), String> {
    let (a, b) = s
        .split_once(':')
        .ok_or_else(|| format!("{s:?}: expected MIN:MAX in metres, e.g. 0:5"))?;
    let a: f64 = a
        .trim()
        .parse()
        .map_err(|_| format!("{s:?}: MIN is not a number"))?;
    let b: f64 = b
        .trim()
        .parse()
        .map_err(|_| format!("{s:?}: MAX is not a number"))?;
    if !(a.is_finite() && b.is_finite() && a >= 0.0 && a < b) {
        return Err(format!("{s:?}: need 0 <= MIN < MAX"));
    }
    Ok((a, b))
}
