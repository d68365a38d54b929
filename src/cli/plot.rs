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
    /// estimates.csv to plot (an innovations.csv beside it is plotted too),
    /// or a fuse output folder (its reference and log from its summary.json).
    #[arg(value_name = "EST|RUN_DIR")]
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
            format: if self.figure.svg {
                ImageFormat::Svg
            } else {
                ImageFormat::Png
            },
        };
        cfg.validate()?;
        Ok((cfg, self.inputs()?))
    }

    /// The inputs: EST as given, or a fuse output folder as `report` reads
    /// one (its estimates.csv; the reference and the log named by its
    /// summary.json when they are there, else its truth.csv).
    fn inputs(&self) -> anyhow::Result<PlotInputs> {
        let est = &self.est;
        if est
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
        {
            anyhow::bail!(
                "{}: plot reads an estimates.csv (or the fuse output folder holding it), \
                 not MCAP; estimates.mcap is for Foxglove (fuse --format csv,mcap writes both)",
                est.display()
            );
        }
        if !est.is_dir() {
            return Ok(PlotInputs {
                est: est.clone(),
                truth: self.truth.clone(),
                log: self.log.clone(),
            });
        }
        let csv = est.join("estimates.csv");
        if !csv.is_file() {
            anyhow::bail!(
                "{}: a folder without estimates.csv: give a fuse output folder or an estimates.csv",
                est.display()
            );
        }
        let summary: serde_json::Value = std::fs::read_to_string(est.join("summary.json"))
            .ok()
            .and_then(|s| serde_json::from_str(&s).ok())
            .unwrap_or_default();
        let named = |key: &str| {
            summary
                .get(key)
                .and_then(|v| v.as_str())
                .map(PathBuf::from)
                .filter(|p| p.exists())
        };
        // A reference fuse shifted in time would be misaligned here (plot has
        // no --truth-time-offset): leave it to `report`, which shifts it.
        let shifted = summary
            .get("truth_time_offset_s")
            .and_then(|v| v.as_f64())
            .is_some_and(|o| o != 0.0);
        let truth = self.truth.clone().or_else(|| {
            (!shifted)
                .then(|| {
                    named("truth").or_else(|| Some(est.join("truth.csv")).filter(|t| t.is_file()))
                })
                .flatten()
        });
        if shifted && self.truth.is_none() {
            eprintln!(
                "warning: {}: its reference was shifted in time by fuse (--truth-time-offset); \
                 plot draws without it (`rcv-est report {}` shifts it)",
                est.display(),
                est.display()
            );
        }
        Ok(PlotInputs {
            est: csv,
            truth,
            log: self.log.clone().or_else(|| named("log")),
        })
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
            super::print_stdout(&format!("{}\n", f.path.display()))?;
        }
    }
    Ok(Outcome::Success)
}
