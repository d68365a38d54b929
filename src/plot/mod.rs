//! PNG or SVG figures of an estimate against a reference (SPEC section 6).
//!
//! [`plot_all`] takes plain data ([`PlotData`]: the estimate rows, an
//! optional reference, raw GPS fixes, the filter's innovations) and a plain
//! [`PlotConfig`] and writes one PNG per figure ([`FigureKind`]). Each figure
//! function is pure apart from writing its own file atomically; loading a
//! run directory into a [`PlotData`] is in [`load`]. Fonts are embedded
//! (DejaVu Sans, drawn with ab_glyph), so the figures look the same on every
//! machine and never need a system font.
mod draw;
pub mod errors;
mod figures;
pub mod layout;
pub mod load;
pub mod scale;

pub use draw::ImageFormat;

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::io::output::check_writable;
use crate::log::{GpsFix, RefSample};
use crate::trajectory::StateRow;

/// One row of `innovations.csv` (`t,sensor,nis,dof,accepted`), written by the
/// estimator beside `estimates.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct Innovation {
    /// Time of the update, s.
    pub t: f64,
    /// Sensor name, e.g. `gps`.
    pub sensor: String,
    /// Normalised innovation squared νᵀS⁻¹ν (dimensionless).
    pub nis: f64,
    /// Degrees of freedom (the measurement's dimension).
    pub dof: f64,
    /// Whether the update was applied (false: rejected by the gate).
    pub accepted: bool,
}

/// Everything the figures are drawn from.
#[derive(Debug, Clone, Default)]
pub struct PlotData {
    /// Name of the run, shown in titles (may be empty).
    pub name: String,
    /// The estimate (`estimates.csv`), ascending time.
    pub est: Vec<StateRow>,
    /// The reference (empty: figures that need one are not drawn).
    pub truth: Vec<RefSample>,
    /// Raw GPS fixes of the log (may be empty).
    pub gps: Vec<GpsFix>,
    /// The filter's innovations (may be empty).
    pub innovations: Vec<Innovation>,
    /// Stamps of the fixes the filter rejected (`summary.json`'s
    /// `rejected_fix_times_s`), s; empty: taken from the rejected GPS innovations.
    pub rejected_fix_times: Vec<f64>,
    /// The latency applied to the fixes (`summary.json`'s
    /// `gps_latency_applied_s`), s: a fix stamped t was taken at t − this.
    pub gps_latency_s: f64,
    /// The log's start on its clock (`summary.json`'s `log_span_s`), s; None:
    /// the earliest estimate row or fix ([`layout::time_origin`]).
    pub log_start: Option<f64>,
    /// The sensor errors over time (`sensor_errors.csv` beside the
    /// estimate; may be empty).
    pub sensor_errors: Vec<crate::estimator::history::SensorErrorSample>,
}

/// What to do when a figure's file exists already.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Existing {
    /// Fail with [`Error::OutputExists`] before drawing anything.
    #[default]
    Fail,
    /// Overwrite (`--force`).
    Overwrite,
    /// Keep the existing file and do not draw that figure (`report` uses this).
    Keep,
}

/// Options of the figures (`rcv-est plot`).
#[derive(Debug, Clone, PartialEq)]
pub struct PlotConfig {
    /// Directory the PNG files go to (created if missing).
    pub out_dir: PathBuf,
    /// What to do with existing files.
    pub existing: Existing,
    /// Figure width, px.
    pub width: u32,
    /// Figure height, px.
    pub height: u32,
    /// Resolution, dots per inch: written into the PNG and scaling text and
    /// lines (96 dpi = the nominal sizes).
    pub dpi: u32,
    /// Fixed colour range of the horizontal error on the trajectory, m
    /// (`--error-range MIN:MAX`); None: 0 to the 99th percentile.
    pub error_range: Option<(f64, f64)>,
    /// File format of the figures (`--svg`: SVG instead of PNG).
    pub format: ImageFormat,
}

impl PlotConfig {
    /// Defaults: 1280 × 800 px at 96 dpi, fail on existing files.
    pub fn new(out_dir: impl Into<PathBuf>) -> Self {
        PlotConfig {
            out_dir: out_dir.into(),
            existing: Existing::Fail,
            width: 1280,
            height: 800,
            dpi: 96,
            error_range: None,
            format: ImageFormat::Png,
        }
    }

    /// Checks the numbers (sizes 200–10000 px, dpi 24–1200, error range MIN < MAX, MIN ≥ 0).
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(Error::Other(m));
        if !(200..=10_000).contains(&self.width) || !(200..=10_000).contains(&self.height) {
            return bad(format!(
                "figure size {}x{} px: each side must be 200 to 10000 px",
                self.width, self.height
            ));
        }
        if !(24..=1200).contains(&self.dpi) {
            return bad(format!("dpi {}: must be 24 to 1200", self.dpi));
        }
        if let Some((a, b)) = self.error_range {
            if !(a.is_finite() && b.is_finite() && a >= 0.0 && a < b) {
                return bad(format!("error range {a}:{b}: need 0 <= MIN < MAX (metres)"));
            }
        }
        // Text must fit: at high dpi on small figures the layout breaks down.
        let s = self.dpi as f64 / 96.0;
        if (self.width as f64) < 500.0 * s || (self.height as f64) < 400.0 * s {
            return bad(format!(
                "figure size {}x{} px is too small for {} dpi (need at least {}x{} px)",
                self.width,
                self.height,
                self.dpi,
                (500.0 * s).ceil(),
                (400.0 * s).ceil()
            ));
        }
        Ok(())
    }
}

/// The figures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum FigureKind {
    /// XY trajectory, equal axes: reference, raw GPS, estimate coloured by its error.
    Trajectory,
    /// Horizontal error over time with CEP50/CEP95 and GPS outages.
    ErrorTime,
    /// Error scatter about the reference with the CEP circles and the bias.
    ErrorScatter,
    /// Empirical CDF of the horizontal error.
    ErrorCdf,
    /// vx, vy, yaw rate and side-slip over time with ±3σ and the reference.
    States,
    /// Heading of the estimate and the reference, and the heading error with ±3σ.
    Heading,
    /// NIS of the updates per sensor (GPS first) with the χ² 95 % band.
    Nis,
    /// The wheel scale and the biases over time with ±1σ
    /// (`sensor_errors.csv`).
    SensorErrors,
}

impl FigureKind {
    /// All figures, in report order.
    pub const ALL: [FigureKind; 8] = [
        FigureKind::Trajectory,
        FigureKind::ErrorTime,
        FigureKind::ErrorScatter,
        FigureKind::ErrorCdf,
        FigureKind::States,
        FigureKind::Heading,
        FigureKind::Nis,
        FigureKind::SensorErrors,
    ];

    /// File name of the figure without its extension.
    pub fn stem(self) -> &'static str {
        match self {
            FigureKind::Trajectory => "trajectory",
            FigureKind::ErrorTime => "error_time",
            FigureKind::ErrorScatter => "error_scatter",
            FigureKind::ErrorCdf => "error_cdf",
            FigureKind::States => "states",
            FigureKind::Heading => "heading",
            FigureKind::Nis => "nis",
            FigureKind::SensorErrors => "sensor_errors",
        }
    }

    /// File name of the figure as a PNG (e.g. `trajectory.png`).
    pub fn file_name(self) -> String {
        self.file_name_as(ImageFormat::Png)
    }

    /// File name of the figure in `format` (e.g. `trajectory.svg`).
    pub fn file_name_as(self, format: ImageFormat) -> String {
        format!("{}.{}", self.stem(), format.extension())
    }

    /// A one-line caption (report figure captions).
    pub fn caption(self) -> &'static str {
        match self {
            FigureKind::Trajectory => "Trajectory: reference, raw GPS and the estimate coloured by its horizontal error (equal axes)",
            FigureKind::ErrorTime => "Horizontal error over time, with CEP50/CEP95 and GPS outages shaded",
            FigureKind::ErrorScatter => "Error scatter about the reference with the CEP50 and CEP95 circles and the bias",
            FigureKind::ErrorCdf => "Cumulative distribution of the horizontal error",
            FigureKind::States => "Velocities, yaw rate and side-slip against the reference, with the filter's ±3σ band",
            FigureKind::Heading => "Heading against the reference, and the heading error with the filter's ±3σ band",
            FigureKind::Nis => "NIS of the filter's updates per sensor (GPS first) with the χ² 95 % band of their degrees of freedom",
            FigureKind::SensorErrors => "The wheel scale and the biases the filter estimates, converging over time, with their ±1σ band",
        }
    }

    /// Whether the figure needs a reference.
    pub fn needs_truth(self) -> bool {
        matches!(
            self,
            FigureKind::ErrorTime | FigureKind::ErrorScatter | FigureKind::ErrorCdf
        )
    }
}

/// One figure of [`plot_all`].
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    pub kind: FigureKind,
    /// Where it is.
    pub path: PathBuf,
    /// False when an existing file was kept ([`Existing::Keep`]).
    pub written: bool,
}

/// The figures `data` can give: the error figures need a reference that
/// overlaps the estimate, the NIS figure GPS innovations.
pub fn available(data: &PlotData) -> Vec<FigureKind> {
    let prepared = figures::Prepared::new(data);
    FigureKind::ALL
        .into_iter()
        .filter(|k| prepared.can_draw(*k))
        .collect()
}

/// Draws every figure `data` can give into `cfg.out_dir` and returns them
/// in [`FigureKind::ALL`] order. With [`Existing::Fail`], all target files
/// are checked before anything is drawn.
pub fn plot_all(data: &PlotData, cfg: &PlotConfig) -> Result<Vec<Figure>> {
    cfg.validate()?;
    if data.est.is_empty() {
        return Err(Error::Other("no estimate rows to plot".into()));
    }
    let prepared = figures::Prepared::new(data);
    let kinds: Vec<FigureKind> = FigureKind::ALL
        .into_iter()
        .filter(|k| prepared.can_draw(*k))
        .collect();
    let path_of = |k: FigureKind| cfg.out_dir.join(k.file_name_as(cfg.format));
    if cfg.existing == Existing::Fail {
        for k in &kinds {
            check_writable(&path_of(*k), false)?;
        }
    }
    std::fs::create_dir_all(&cfg.out_dir).map_err(|e| Error::io(&cfg.out_dir, e))?;
    let mut out = Vec::new();
    for k in kinds {
        let path = path_of(k);
        if cfg.existing == Existing::Keep && path.exists() {
            out.push(Figure {
                kind: k,
                path,
                written: false,
            });
            continue;
        }
        plot_one(&prepared, k, &path, cfg)?;
        out.push(Figure {
            kind: k,
            path,
            written: true,
        });
    }
    Ok(out)
}

/// Reads a run's inputs ([`load::load`]) and draws every figure it can
/// give ([`plot_all`]): the one call behind `rcv-est plot`.
pub fn plot_run(inputs: &load::PlotInputs, cfg: &PlotConfig) -> Result<Vec<Figure>> {
    cfg.validate()?;
    let data = load::load(inputs)?;
    plot_all(&data, cfg)
}

/// Draws one figure to `path` (it must be one [`available`] gives).
pub fn plot_figure(data: &PlotData, kind: FigureKind, path: &Path, cfg: &PlotConfig) -> Result<()> {
    cfg.validate()?;
    let prepared = figures::Prepared::new(data);
    if !prepared.can_draw(kind) {
        return Err(Error::Other(format!(
            "{}: this figure needs data the run does not have ({})",
            path.display(),
            if kind.needs_truth() {
                "a reference overlapping the estimate"
            } else if kind == FigureKind::SensorErrors {
                "a sensor_errors.csv with an estimated sensor error"
            } else {
                "GPS innovations"
            }
        )));
    }
    plot_one(&prepared, kind, path, cfg)
}

fn plot_one(p: &figures::Prepared, kind: FigureKind, path: &Path, cfg: &PlotConfig) -> Result<()> {
    let st = draw::Style {
        format: cfg.format,
        ..draw::Style::new(cfg.width, cfg.height, cfg.dpi)
    };
    let force = cfg.existing != Existing::Fail;
    match kind {
        FigureKind::Trajectory => figures::trajectory(p, &st, cfg.error_range, path, force),
        FigureKind::ErrorTime => figures::error_time(p, &st, path, force),
        FigureKind::ErrorScatter => figures::error_scatter(p, &st, path, force),
        FigureKind::ErrorCdf => figures::error_cdf(p, &st, path, force),
        FigureKind::States => figures::states(p, &st, path, force),
        FigureKind::Heading => figures::heading(p, &st, path, force),
        FigureKind::Nis => figures::nis(p, &st, path, force),
        FigureKind::SensorErrors => figures::sensor_errors(p, &st, path, force),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(t: f64) -> StateRow {
        StateRow {
            t,
            lat: 59.65,
            lon: 17.93 + t * 1e-5,
            vx: 10.0,
            ..StateRow::default()
        }
    }

    #[test]
    fn validate_rejects_bad_numbers() {
        let ok = PlotConfig::new("x");
        assert!(ok.validate().is_ok());
        let bad_range = PlotConfig {
            error_range: Some((2.0, 1.0)),
            ..ok.clone()
        };
        assert!(bad_range.validate().is_err());
        let too_small_for_dpi = PlotConfig {
            width: 600,
            height: 400,
            dpi: 192,
            ..ok.clone()
        };
        assert!(too_small_for_dpi.validate().is_err());
        let bad_dpi = PlotConfig { dpi: 5, ..ok };
        assert!(bad_dpi.validate().is_err());
    }

    #[test]
    fn figures_without_reference_or_innovations() {
        let data = PlotData {
            est: (0..10).map(|i| row(i as f64)).collect(),
            ..PlotData::default()
        };
        assert_eq!(
            available(&data),
            vec![
                FigureKind::Trajectory,
                FigureKind::States,
                FigureKind::Heading
            ]
        );
        let with_nis = PlotData {
            innovations: vec![Innovation {
                t: 1.0,
                sensor: "gps".into(),
                nis: 1.0,
                dof: 2.0,
                accepted: true,
            }],
            ..data
        };
        assert!(available(&with_nis).contains(&FigureKind::Nis));
    }
}
