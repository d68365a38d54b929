//! The sensor-error figure: the wheel scale and the biases the filter
//! estimates, converging over time, with their ±1σ band (the ± σ of the
//! report's table), from the run's `sensor_errors.csv`.
use std::path::Path;

use plotters::prelude::*;

use crate::error::Result;
use crate::estimator::history::SensorErrorSample;
use crate::plot::draw::{legend, palette, render, title, Mark, Style};

use super::panels::{band_range, panel_chart, sigma_band, time_line, time_panels};
use super::{rgba, Prepared};

/// One panel: its axis name (a bias but for the wheel scale), the value and
/// 1-σ of a sample (in the axis' unit), and the smallest half-height of its
/// y axis.
struct Quantity {
    name: &'static str,
    of: fn(&SensorErrorSample) -> (f64, f64),
    min_half: f64,
}

/// What the figure can show, in panel order (gyro bias in mrad/s: its
/// values are 10⁻⁴–10⁻² rad/s).
static QUANTITIES: [Quantity; 5] = [
    Quantity {
        name: "wheel scale",
        of: |s| (s.wheel_scale, s.sd_wheel_scale),
        min_half: 0.001,
    },
    Quantity {
        name: "gyro (mrad/s)",
        of: |s| (1e3 * s.gyro_bias_rad_s, 1e3 * s.sd_gyro_bias_rad_s),
        min_half: 0.05,
    },
    Quantity {
        name: "accel. y (m/s²)",
        of: |s| (s.ay_bias_m_s2, s.sd_ay_bias_m_s2),
        min_half: 0.005,
    },
    Quantity {
        name: "GPS east (m)",
        of: |s| (s.gps_bias_m[0], s.sd_gps_bias_m[0]),
        min_half: 0.05,
    },
    Quantity {
        name: "GPS north (m)",
        of: |s| (s.gps_bias_m[1], s.sd_gps_bias_m[1]),
        min_half: 0.05,
    },
];

/// A panel's points: (t from the log's start, value, σ).
type Points = Vec<(f64, f64, f64)>;

/// The panels `samples` fill, with their points.
fn panels(p: &Prepared, samples: &[SensorErrorSample]) -> Vec<(&'static Quantity, Points)> {
    QUANTITIES
        .iter()
        .filter_map(|q| {
            let pts: Points = samples
                .iter()
                .map(|s| {
                    let (v, sd) = (q.of)(s);
                    (p.time.at(s.t), v, sd)
                })
                .collect();
            (pts.iter().filter(|x| x.1.is_finite()).count() >= 2).then_some((q, pts))
        })
        .collect()
}

/// Whether the run's sensor errors give at least one panel.
pub(crate) fn can_draw_sensor_errors(p: &Prepared) -> bool {
    !panels(p, &p.d.sensor_errors).is_empty()
}

/// Each estimated sensor error over time with its ±1σ band, one panel each.
pub(crate) fn sensor_errors(p: &Prepared, st: &Style, path: &Path, force: bool) -> Result<()> {
    let panels = panels(p, &p.d.sensor_errors);
    render!(path, force, st, st.format, |root| {
        let rest = title(
            root,
            st,
            &p.title("Wheel scale and sensor biases as estimated, with their ±1σ band"),
        )?;
        let items = vec![
            (Mark::Line(rgba(palette::ESTIMATE)), "estimate".to_string()),
            (
                Mark::Patch(palette::ESTIMATE.mix(0.25)),
                "estimate ± 1σ".to_string(),
            ),
        ];
        let rest = legend(&rest, st, &items)?;
        for ((q, pts), tp) in panels.iter().zip(time_panels(&rest, st, panels.len())) {
            let (pw, _) = tp.frame.dims(&tp.cell);
            let yr = band_range(pts, 1.0, std::iter::empty(), q.min_half);
            let mut chart = panel_chart(&tp, st, p, yr, q.name)?;
            sigma_band(&mut chart, pts, 1.0, pw)?;
            let line = palette::ESTIMATE.stroke_width(st.px(1.8));
            time_line(&mut chart, pts.iter().map(|x| (x.0, x.1)), line, pw)?;
        }
        Ok(())
    })
}
