//! `rcv-est plot`: PNG or SVG figures of an estimate (SPEC section 6).
//!
//! Checks the arguments, turns them into a [`PlotConfig`] and
//! [`PlotInputs`], and runs [`rcv_est::plot::plot_all`].
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use crate::cli::common_args::FigureArgs;
use crate::cli::{GlobalArgs, Outcome};
use rcv_est::plot::load::{load, PlotInputs};
use rcv_est::plot::{plot_all, Existing, ImageFormat, PlotConfig};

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
    #[command(flatten)]
    pub figure: FigureArgs,
    /// Write the figures as SVG (vector, for papers) instead of PNG.
    #[arg(long)]
    pub svg: bool,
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
            width: self.figure.size.0,
            height: self.figure.size.1,
            dpi: self.figure.dpi,
            error_range: self.figure.error_range,
            format: if self.svg {
                ImageFormat::Svg
            } else {
                ImageFormat::Png
            },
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
