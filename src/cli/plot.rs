//! `rcv-est plot`: PNG figures of an estimate (SPEC section 6).
//!
//! Checks the arguments, turns them into a [`PlotConfig`] and
//! [`PlotInputs`], and runs [`crate::plot::plot_all`].
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use crate::cli::{GlobalArgs, Outcome};
use crate::plot::load::{load, PlotInputs};
use crate::plot::{plot_all, Existing, PlotConfig};

/// Options of `rcv-est plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// estimates.csv to plot (an innovations.csv beside it is plotted too).
    pub est: PathBuf,
    /// Reference trajectory CSV (t, lat, lon [, alt, vx, vy, yaw, yaw_rate]);
    /// without it, only the figures that need no reference are drawn.
    #[arg(long, value_name = "T")]
    pub truth: Option<PathBuf>,
    /// The log the estimate came from, for its raw GPS fixes (and its own
    /// reference when --truth is not given); or just a gps.csv file.
    #[arg(long, value_name = "LOG")]
    pub log: Option<PathBuf>,
    /// Output directory.
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
    /// Overwrite existing figures.
    #[arg(long)]
    pub force: bool,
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

impl PlotArgs {
    /// The library's config and inputs.
    pub fn to_config(&self) -> anyhow::Result<(PlotConfig, PlotInputs)> {
        let cfg = PlotConfig {
            out_dir: self.output.clone(),
            existing: if self.force {
                Existing::Overwrite
            } else {
                Existing::Fail
            },
            width: self.size.0,
            height: self.size.1,
            dpi: self.dpi,
            error_range: self.error_range,
        };
        cfg.validate()?;
        let inputs = PlotInputs {
            est: self.est.clone(),
            truth: self.truth.clone(),
            log: self.log.clone(),
        };
        Ok((cfg, inputs))
    }
}

pub fn run(args: PlotArgs, g: &GlobalArgs) -> anyhow::Result<Outcome> {
    let (cfg, inputs) = args.to_config()?;
    let data =
        load(&inputs).with_context(|| format!("reading the inputs of {}", inputs.est.display()))?;
    if inputs.truth.is_none() && data.truth.is_empty() && !g.quiet {
        eprintln!("no reference (--truth): drawing only the figures that need none");
    }
    let spin = crate::cli::progress::spinner("drawing the figures", g.quiet);
    let figures = plot_all(&data, &cfg)
        .with_context(|| format!("plotting into {}", cfg.out_dir.display()))?;
    spin.finish_and_clear();
    if !g.quiet {
        for f in &figures {
            println!("{}", f.path.display());
        }
    }
    Ok(Outcome::Success)
}
