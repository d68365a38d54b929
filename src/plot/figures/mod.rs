//! The figure functions: each takes the prepared data and a style, draws one
//! figure and writes it (SPEC section 6).
//!
//! Legends are drawn in a strip above the plotting area (never over data),
//! lengths carry their units in the axis labels, yaw rate and side-slip are
//! shown in degrees (the files keep radians).
use std::ops::Range;

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use crate::metrics::cep;
use crate::plot::draw::{Area, DrawResult, Style};
use crate::plot::errors::{ErrorSample, ErrorStats};
use crate::plot::scale::{interp, TimeAxis};
use crate::plot::{layout, FigureKind, Innovation, PlotData};

/// At most this many sensors get a NIS panel.
pub(crate) const MAX_NIS_PANELS: usize = 4;

/// Data derived once for all figures.
pub(crate) struct Prepared<'a> {
    pub d: &'a PlotData,
    pub time: TimeAxis,
    /// Estimate, ENU about the origin (reference's first point, else the estimate's), m.
    pub est_en: Vec<(f64, f64)>,
    /// Reference, ENU, m.
    pub ref_en: Vec<(f64, f64)>,
    /// Raw GPS, ENU, m.
    pub gps_en: Vec<(f64, f64)>,
    /// Estimate errors at the reference's times, reference Local frame.
    pub errors: Vec<ErrorSample>,
    /// Raw GPS errors at the fixes' times.
    pub gps_errors: Vec<ErrorSample>,
    pub stats: Option<ErrorStats>,
    pub gps_stats: Option<ErrorStats>,
    /// Horizontal error interpolated at each estimate row, m (NaN outside the reference).
    pub row_err: Vec<f64>,
    /// Times of the GPS fixes (from the log, else from the GPS innovations).
    pub fix_times: Vec<f64>,
    /// The innovations per sensor (at most [`MAX_NIS_PANELS`]), `gps` first.
    pub nis_by_sensor: Vec<(String, Vec<&'a Innovation>)>,
    /// Indices into `d.gps` of the fixes the filter rejected.
    pub rejected: Vec<usize>,
}

impl<'a> Prepared<'a> {
    pub fn new(d: &'a PlotData) -> Self {
        let origin = layout::origin(d);
        let en = |lat: f64, lon: f64| layout::en(&origin, lat, lon);
        let est_en = d.est.iter().map(|r| layout::est_en(&origin, r)).collect();
        let ref_en = d.truth.iter().map(|r| en(r.lat, r.lon)).collect();
        let gps_en = d.gps.iter().map(|g| en(g.lat, g.lon)).collect();
        // The estimate is scored exactly as `rcv-est cep` scores it.
        let evaluation = (!d.truth.is_empty() && !d.est.is_empty())
            .then(|| {
                cep::evaluate(
                    &cep::TrackPoint::from_estimates(&d.est, None),
                    &d.truth,
                    &cep::CepOptions::default(),
                )
                .ok()
            })
            .flatten();
        let (errors, stats) = match &evaluation {
            Some(ev) => {
                let errors: Vec<ErrorSample> = ev.errors.iter().map(ErrorSample::from).collect();
                (errors, Some(ErrorStats::from(&ev.accuracy)))
            }
            None => (Vec::new(), None),
        };
        // The raw fixes scored by the one function that scores them for
        // summary.json and the report's table, so that the figures' CEP50
        // is the table's.
        let gps_eval = (!d.truth.is_empty() && !d.gps.is_empty())
            .then(|| cep::evaluate_raw_gps(&d.gps, &d.truth).ok())
            .flatten();
        let gps_errors: Vec<ErrorSample> = gps_eval
            .iter()
            .flat_map(|ev| &ev.errors)
            .map(ErrorSample::from)
            .collect();
        let gps_stats = gps_eval.as_ref().map(|ev| ErrorStats::from(&ev.accuracy));
        let et: Vec<f64> = errors.iter().map(|e| e.t).collect();
        let en_: Vec<f64> = errors.iter().map(ErrorSample::norm).collect();
        let row_err = d
            .est
            .iter()
            .map(|r| interp(&et, &en_, r.t).unwrap_or(f64::NAN))
            .collect();
        let gps_nis: Vec<&Innovation> = d
            .innovations
            .iter()
            .filter(|i| i.sensor.eq_ignore_ascii_case("gps") && i.nis.is_finite() && i.dof > 0.0)
            .collect();
        let mut by: std::collections::BTreeMap<String, Vec<&Innovation>> = Default::default();
        for i in d
            .innovations
            .iter()
            .filter(|i| i.nis.is_finite() && i.dof > 0.0)
        {
            by.entry(i.sensor.clone()).or_default().push(i);
        }
        let mut nis_by_sensor: Vec<(String, Vec<&Innovation>)> = by.into_iter().collect();
        // GPS position first, then the others by name.
        nis_by_sensor.sort_by_key(|(name, _)| (!name.eq_ignore_ascii_case("gps"), name.clone()));
        nis_by_sensor.truncate(MAX_NIS_PANELS);
        let fix_times = if d.gps.is_empty() {
            gps_nis.iter().map(|i| i.t).collect()
        } else {
            d.gps.iter().map(|g| g.t).collect()
        };
        Prepared {
            d,
            time: TimeAxis::new(layout::time_origin(d)),
            rejected: layout::rejected_fixes(d),
            est_en,
            ref_en,
            gps_en,
            stats,
            gps_stats,
            errors,
            gps_errors,
            row_err,
            fix_times,
            nis_by_sensor,
        }
    }

    /// Whether the data allows figure `k`.
    pub fn can_draw(&self, k: FigureKind) -> bool {
        match k {
            FigureKind::Trajectory | FigureKind::States | FigureKind::Heading => {
                !self.d.est.is_empty()
            }
            FigureKind::ErrorTime | FigureKind::ErrorScatter | FigureKind::ErrorCdf => {
                self.errors.len() >= 2
            }
            FigureKind::Nis => !self.nis_by_sensor.is_empty(),
            FigureKind::SensorErrors => can_draw_sensor_errors(self),
        }
    }

    fn title(&self, what: &str) -> String {
        if self.d.name.is_empty() {
            what.to_string()
        } else {
            format!("{what} — {}", self.d.name)
        }
    }

    /// Time span shown on the time axes: the estimate's.
    fn t_range(&self) -> Range<f64> {
        let a = self.d.est.first().map(|r| r.t).unwrap_or(0.0);
        let b = self.d.est.last().map(|r| r.t).unwrap_or(1.0);
        let (a, b) = (self.time.at(a), self.time.at(b));
        if b > a {
            a..b
        } else {
            a - 0.5..a + 0.5
        }
    }
}

fn rgba(c: RGBColor) -> RGBAColor {
    c.to_rgba()
}

/// The plotting-area size of a chart built with these margins, px.
fn plot_dims<DB: DrawingBackend>(
    area: &Area<DB>,
    margin: u32,
    xl: u32,
    yl: u32,
    right: u32,
) -> (u32, u32) {
    let (w, h) = area.dim_in_pixel();
    (
        w.saturating_sub(2 * margin + yl + right).max(10),
        h.saturating_sub(2 * margin + xl).max(10),
    )
}

/// The layout of one chart: outer margin, label areas and an optional extra
/// right margin (room for the last x tick label), all in px.
#[derive(Debug, Clone, Copy)]
struct Frame {
    margin: u32,
    /// Height of the x label area.
    xl: u32,
    /// Width of the y label area.
    yl: u32,
    right: Option<u32>,
}

impl Frame {
    /// The layout of a whole-figure chart.
    fn full(st: &Style, right: bool) -> Frame {
        Frame {
            margin: st.px(14.0),
            xl: st.px(60.0),
            yl: st.px(90.0),
            right: right.then(|| st.px(30.0)),
        }
    }

    /// Width and height of the plotting area inside `area`, px.
    fn dims<DB: DrawingBackend>(&self, area: &Area<DB>) -> (u32, u32) {
        plot_dims(area, self.margin, self.xl, self.yl, 0)
    }

    /// A chart builder on `area` with this frame's margins and label areas
    /// (for a caption or a log scale before it is built).
    fn builder<'a, 'b, DB: DrawingBackend>(&self, area: &'a Area<DB>) -> ChartBuilder<'a, 'b, DB> {
        let mut b = ChartBuilder::on(area);
        b.margin(self.margin);
        if let Some(r) = self.right {
            b.margin_right(r);
        }
        b.x_label_area_size(self.xl).y_label_area_size(self.yl);
        b
    }

    /// A linear chart over `xr` × `yr` on `area`.
    fn chart<'a, DB: DrawingBackend>(
        &self,
        area: &'a Area<DB>,
        xr: Range<f64>,
        yr: Range<f64>,
    ) -> DrawResult<ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>>
    where
        DB::ErrorType: 'static,
    {
        Ok(self.builder(area).build_cartesian_2d(xr, yr)?)
    }
}

/// Styles a mesh: light grid, embedded fonts, units in the descriptions.
macro_rules! mesh {
    ($chart:expr, $st:expr, $xdesc:expr, $ydesc:expr, $xfmt:expr, $yfmt:expr) => {
        $chart
            .configure_mesh()
            .x_desc($xdesc)
            .y_desc($ydesc)
            .label_style($st.tick_font())
            .axis_desc_style($st.label_font())
            .bold_line_style(palette::GRID_BOLD.stroke_width(1))
            .light_line_style(palette::GRID_LIGHT.stroke_width(1))
            .max_light_lines(2)
            .x_labels(9)
            .y_labels(8)
            .x_label_formatter($xfmt)
            .y_label_formatter($yfmt)
            .draw()?
    };
}

/// A "nice" step (1, 2, 2.5 or 5 × 10^k) at least `raw`.
pub(crate) fn nice_step(raw: f64) -> f64 {
    if !(raw > 0.0 && raw.is_finite()) {
        return 1.0;
    }
    let e = 10f64.powf(raw.log10().floor());
    for m in [1.0, 2.0, 2.5, 5.0, 10.0] {
        if m * e >= raw * (1.0 - 1e-12) {
            return m * e;
        }
    }
    10.0 * e
}

/// Rounds up to a "nice" 1, 2, 2.5, 5 × 10^k.
pub(crate) fn nice_ceil(v: f64) -> f64 {
    if !(v > 0.0 && v.is_finite()) {
        return 1.0;
    }
    let e = 10f64.powf(v.log10().floor());
    for m in [1.0, 1.2, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0] {
        if m * e >= v * (1.0 - 1e-12) {
            return m * e;
        }
    }
    10.0 * e
}

/// Indices of the points kept when dropping points closer than `min_dist`
/// to the last kept one (the last point is always kept).
fn decimate_idx(pts: &[(f64, f64)], min_dist: f64) -> Vec<usize> {
    let mut out = Vec::with_capacity(pts.len().min(20_000));
    let mut last: Option<(f64, f64)> = None;
    for (i, q) in pts.iter().enumerate() {
        let keep = match last {
            None => true,
            Some(l) => (q.0 - l.0).hypot(q.1 - l.1) >= min_dist || i + 1 == pts.len(),
        };
        if keep && q.0.is_finite() && q.1.is_finite() {
            out.push(i);
            last = Some(*q);
        }
    }
    out
}

fn decimate(pts: &[(f64, f64)], min_dist: f64) -> Vec<(f64, f64)> {
    decimate_idx(pts, min_dist)
        .into_iter()
        .map(|i| pts[i])
        .collect()
}

/// Min/max envelope of a time series per pixel column: keeps the look of
/// dense lines while drawing at most ~2 points per column.
fn envelope(pts: &[(f64, f64)], x: &Range<f64>, columns: u32) -> Vec<(f64, f64)> {
    let cols = columns.max(1) as usize;
    if pts.len() <= 4 * cols {
        return pts.to_vec();
    }
    let w = (x.end - x.start) / cols as f64;
    let mut out = Vec::with_capacity(4 * cols);
    let mut i = 0;
    while i < pts.len() {
        let c = ((pts[i].0 - x.start) / w).floor();
        let mut j = i;
        let (mut imin, mut imax) = (i, i);
        while j < pts.len() && ((pts[j].0 - x.start) / w).floor() == c {
            if pts[j].1 < pts[imin].1 {
                imin = j;
            }
            if pts[j].1 > pts[imax].1 {
                imax = j;
            }
            j += 1;
        }
        let mut ks = [i, imin, imax, j - 1];
        ks.sort_unstable();
        let mut prev = usize::MAX;
        for k in ks {
            if k != prev {
                out.push(pts[k]);
                prev = k;
            }
        }
        i = j;
    }
    out
}

/// Markers on the top (▲) or bottom (▼) edge of a chart for points beyond
/// its y range (`marks` from [`layout::clip_marks`]): an outlier is shown,
/// not silently clipped.
fn edge_markers<DB: DrawingBackend>(
    chart: &mut ChartContext<DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    st: &Style,
    marks: &[(f64, bool)],
    colour: RGBColor,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let yr = chart.y_range();
    let r = st.ipx(6.0);
    chart.draw_series(marks.iter().map(|(x, above)| {
        let (y, tri) = if *above {
            (yr.end, vec![(0, 0), (-r, r + r / 2), (r, r + r / 2)])
        } else {
            (yr.start, vec![(0, 0), (-r, -r - r / 2), (r, -r - r / 2)])
        };
        EmptyElement::at((*x, y)) + Polygon::new(tri, colour.filled())
    }))?;
    Ok(())
}

/// Log-axis labels: 0.01, 0.1, 1, 10, 100, 1e+03 ...
fn sci_label(v: f64) -> String {
    if (1e-3..1e4).contains(&v.abs()) {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.0e}")
    }
}

// After `mesh!`, so the figure modules can use it.
mod accuracy;
mod heading;
mod panels;
mod sensor_errors;
mod states;
mod trajectory;

pub(crate) use accuracy::*;
pub(crate) use heading::*;
pub(crate) use sensor_errors::*;
pub(crate) use states::*;
pub(crate) use trajectory::*;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_step_values() {
        assert_eq!(nice_step(0.17), 0.2);
        assert_eq!(nice_step(2.1), 2.5);
        assert_eq!(nice_step(30.0), 50.0);
    }

    #[test]
    fn nice_ceil_values() {
        assert_eq!(nice_ceil(0.87), 1.0);
        assert_eq!(nice_ceil(2.3), 2.5);
        assert_eq!(nice_ceil(13.0), 15.0);
        assert_eq!(nice_ceil(100.0), 100.0);
    }

    #[test]
    fn cdf_steps_reach_100() {
        let pts = cdf_points(&[1.0, 2.0, 3.0, 4.0], 10.0);
        assert_eq!(pts.first(), Some(&(0.0, 0.0)));
        assert!(pts.contains(&(2.0, 50.0)));
        assert_eq!(pts.last(), Some(&(10.0, 100.0)));
    }

    #[test]
    fn decimation_keeps_ends() {
        let pts: Vec<(f64, f64)> = (0..100).map(|i| (i as f64 * 0.01, 0.0)).collect();
        let idx = decimate_idx(&pts, 0.1);
        assert_eq!(idx.first(), Some(&0));
        assert_eq!(idx.last(), Some(&99));
        assert!(idx.len() < 15);
    }

    #[test]
    fn envelope_keeps_extremes() {
        let pts: Vec<(f64, f64)> = (0..10_000)
            .map(|i| (i as f64, if i == 5003 { 9.0 } else { 0.0 }))
            .collect();
        let e = envelope(&pts, &(0.0..10_000.0), 100);
        assert!(e.len() < 500);
        assert!(e.contains(&(5003.0, 9.0)));
    }
}
