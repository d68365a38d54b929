//! The figure functions: each takes the prepared data and a style, draws one
//! figure and writes it (SPEC section 6).
//!
//! Legends are drawn in a strip above the plotting area (never over data),
//! lengths carry their units in the axis labels, yaw rate and side-slip are
//! shown in degrees (the files keep radians).
use std::ops::Range;
use std::path::Path;

use plotters::coord::types::RangedCoordf64;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use crate::error::Result;
use crate::geo::Enu;
use crate::metrics::cep;
use crate::plot::draw::{
    finite_runs, legend, palette, render, tick_label, title, Area, DrawResult, Mark, Style,
};
use crate::plot::errors::{ErrorSample, ErrorStats};
use crate::plot::scale::{
    equal_axes, finite_bounds, interp, outages, padded, percentile_sorted, sorted_finite, TimeAxis,
};
use crate::plot::{FigureKind, Innovation, PlotData};
use crate::stats::chi2_band95;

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
}

impl<'a> Prepared<'a> {
    pub fn new(d: &'a PlotData) -> Self {
        let origin = if let Some(r) = d.truth.first() {
            Enu::new(r.lat, r.lon, r.alt.unwrap_or(0.0))
        } else if let Some(e) = d.est.first() {
            Enu::new(e.lat, e.lon, 0.0)
        } else {
            Enu::new(0.0, 0.0, 0.0)
        };
        let en = |lat: f64, lon: f64| {
            let p = origin.to_enu(lat, lon, origin.h0);
            (p[0], p[1])
        };
        let est_en = d.est.iter().map(|r| en(r.lat, r.lon)).collect();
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
                let errors: Vec<ErrorSample> = ev
                    .errors
                    .iter()
                    .map(|e| ErrorSample {
                        t: e.t,
                        ex: e.ex,
                        ey: e.ey,
                    })
                    .collect();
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
            .map(|e| ErrorSample {
                t: e.t,
                ex: e.ex,
                ey: e.ey,
            })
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
        let t0 = d.est.first().map(|r| r.t).unwrap_or(0.0);
        Prepared {
            d,
            time: TimeAxis::new(t0),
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
            FigureKind::Trajectory | FigureKind::States => !self.d.est.is_empty(),
            FigureKind::ErrorTime | FigureKind::ErrorScatter | FigureKind::ErrorCdf => {
                self.errors.len() >= 2
            }
            FigureKind::Nis => !self.nis_by_sensor.is_empty(),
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
fn plot_dims(area: &Area, margin: u32, xl: u32, yl: u32, right: u32) -> (u32, u32) {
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
    fn dims(&self, area: &Area) -> (u32, u32) {
        plot_dims(area, self.margin, self.xl, self.yl, 0)
    }

    /// A linear chart over `xr` × `yr` on `area`.
    fn chart<'a, 'b>(
        &self,
        area: &'a Area<'b>,
        xr: Range<f64>,
        yr: Range<f64>,
    ) -> DrawResult<ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>>
    {
        let mut b = ChartBuilder::on(area);
        b.margin(self.margin);
        if let Some(r) = self.right {
            b.margin_right(r);
        }
        Ok(b.x_label_area_size(self.xl)
            .y_label_area_size(self.yl)
            .build_cartesian_2d(xr, yr)?)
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

/// XY trajectory, equal axes; estimate coloured by horizontal error (viridis) with a colour bar.
pub(crate) fn trajectory(
    p: &Prepared,
    st: &Style,
    range: Option<(f64, f64)>,
    path: &Path,
    force: bool,
) -> Result<()> {
    let has_err = p.row_err.iter().any(|v| v.is_finite());
    let (lo, hi) = range.unwrap_or_else(|| {
        let s = sorted_finite(p.row_err.iter().copied());
        let top = percentile_sorted(&s, 0.99).unwrap_or(1.0);
        (0.0, nice_ceil(top.max(1e-3)))
    });
    render(path, force, st, |root| {
        let rest = title(
            root,
            st,
            &p.title("Trajectory (East–North about the reference's first point)"),
        )?;
        let mut items = Vec::new();
        if !p.ref_en.is_empty() {
            items.push((
                Mark::Line(rgba(palette::REFERENCE)),
                "reference".to_string(),
            ));
        }
        if !p.gps_en.is_empty() {
            items.push((
                Mark::Ring(rgba(palette::GPS)),
                format!("raw GPS ({})", crate::log::fixes_text(p.gps_en.len())),
            ));
        }
        if has_err {
            items.push((
                Mark::Viridis,
                "estimate, coloured by its horizontal error".to_string(),
            ));
        } else {
            items.push((Mark::Line(rgba(palette::ESTIMATE)), "estimate".to_string()));
        }
        let rest = legend(&rest, st, &items)?;
        let (rw, _) = rest.dim_in_pixel();
        let cbw = st.px(130.0);
        let (main, bar) = if has_err {
            let (a, b) = rest.split_horizontally(rw.saturating_sub(cbw));
            (a, Some(b))
        } else {
            (rest, None)
        };
        let fr = Frame::full(st, false);
        let (pw, ph) = fr.dims(&main);
        let bx =
            finite_bounds(p.est_en.iter().chain(&p.ref_en).map(|q| q.0)).unwrap_or((-1.0, 1.0));
        let by =
            finite_bounds(p.est_en.iter().chain(&p.ref_en).map(|q| q.1)).unwrap_or((-1.0, 1.0));
        let (xr, yr) = equal_axes(bx, by, pw, ph, 0.03, 10.0);
        let (xs, ys) = (xr.end - xr.start, yr.end - yr.start);
        let m_per_px = xs / pw as f64;
        let mut chart = fr.chart(&main, xr, yr)?;
        mesh!(
            chart,
            st,
            "East (m)",
            "North (m)",
            &|v: &f64| tick_label(*v, xs),
            &|v: &f64| tick_label(*v, ys)
        );
        if !p.ref_en.is_empty() {
            chart.draw_series(LineSeries::new(
                decimate(&p.ref_en, m_per_px),
                palette::REFERENCE.mix(0.7).stroke_width(st.px(6.0)),
            ))?;
        }
        // Raw GPS under the estimate: the estimate stays visible where fixes are dense.
        chart.draw_series(p.gps_en.iter().map(|q| {
            Circle::new(
                *q,
                st.px(3.0),
                palette::GPS.mix(0.8).stroke_width(st.px(1.2)),
            )
        }))?;
        if has_err {
            let idx = decimate_idx(&p.est_en, m_per_px);
            chart.draw_series(idx.windows(2).map(|w| {
                let v = 0.5 * (p.row_err[w[0]] + p.row_err[w[1]]);
                let c = if v.is_finite() {
                    ViridisRGB::get_color_normalized(v.clamp(lo, hi), lo, hi)
                } else {
                    RGBColor(160, 160, 160)
                };
                PathElement::new(
                    vec![p.est_en[w[0]], p.est_en[w[1]]],
                    c.stroke_width(st.px(2.5)),
                )
            }))?;
        } else {
            chart.draw_series(LineSeries::new(
                decimate(&p.est_en, m_per_px),
                palette::ESTIMATE.stroke_width(st.px(2.5)),
            ))?;
        }
        if let Some(bar) = bar {
            colour_bar(&bar, st, fr.margin, fr.xl, lo, hi, "Horizontal error (m)")?;
        }
        Ok(())
    })
}

/// A vertical viridis colour bar from `lo` to `hi` aligned with a chart of the same margins.
fn colour_bar(
    area: &Area,
    st: &Style,
    margin: u32,
    xl: u32,
    lo: f64,
    hi: f64,
    desc: &str,
) -> DrawResult {
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    let span = hi - lo;
    let mut cb = ChartBuilder::on(area)
        .margin_top(margin)
        .margin_bottom(margin + xl)
        .margin_left(st.px(8.0))
        .margin_right(st.px(96.0))
        .build_cartesian_2d(0.0..1.0, lo..hi)?;
    let n = 200;
    cb.draw_series((0..n).map(|k| {
        let a = lo + span * k as f64 / n as f64;
        let b = lo + span * (k + 1) as f64 / n as f64;
        Rectangle::new(
            [(0.0, a), (1.0, b)],
            ViridisRGB::get_color_normalized(0.5 * (a + b), lo, hi).filled(),
        )
    }))?;
    cb.plotting_area().draw(&Rectangle::new(
        [(0.0, lo), (1.0, hi)],
        BLACK.stroke_width(1),
    ))?;
    // Ticks and labels drawn here (beside the bar, never on it).
    let (bx, by) = area.get_base_pixel();
    let step = nice_step(span / 6.0);
    let font = st.tick_font().pos(Pos::new(HPos::Left, VPos::Center));
    let mut k = (lo / step).ceil() as i64;
    while (k as f64) * step <= hi + 1e-9 * span {
        let v = k as f64 * step;
        let (px, py) = cb.backend_coord(&(1.0, v));
        let (x, y) = (px - bx, py - by);
        area.draw(&PathElement::new(
            vec![(x, y), (x + st.ipx(6.0), y)],
            BLACK.stroke_width(1),
        ))?;
        area.draw(&Text::new(
            tick_label(v, span),
            (x + st.ipx(10.0), y),
            font.clone(),
        ))?;
        k += 1;
    }
    let (w, h) = area.dim_in_pixel();
    let top = margin as i32;
    let bottom = h as i32 - (margin + xl) as i32;
    let desc_style = st
        .label_font()
        .transform(FontTransform::Rotate90)
        .pos(Pos::new(HPos::Center, VPos::Top));
    area.draw(&Text::new(
        desc.to_string(),
        (w as i32 - st.ipx(4.0), (top + bottom) / 2),
        desc_style,
    ))?;
    Ok(())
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

/// Horizontal error over time: estimate line, raw GPS dots, CEP lines, outages shaded.
pub(crate) fn error_time(p: &Prepared, st: &Style, path: &Path, force: bool) -> Result<()> {
    let stats = p.stats;
    render(path, force, st, |root| {
        let rest = title(root, st, &p.title("Horizontal error of the estimate"))?;
        let outs = outages(&p.fix_times);
        let mut items = vec![(Mark::Line(rgba(palette::ESTIMATE)), "estimate".to_string())];
        if !p.gps_errors.is_empty() {
            items.push((Mark::Dot(rgba(palette::GPS)), "raw GPS".to_string()));
        }
        if let Some(s) = stats {
            items.push((
                Mark::Dashed(rgba(palette::CEP50)),
                format!("CEP50 = {:.2} m", s.cep50),
            ));
            items.push((
                Mark::Dashed(rgba(palette::CEP95)),
                format!("CEP95 = {:.2} m", s.cep95),
            ));
        }
        if !outs.is_empty() {
            items.push((
                Mark::Patch(palette::OUTAGE.mix(0.5)),
                format!(
                    "GPS outage (gap > {:.0}× median interval)",
                    crate::stats::GAP_PERIODS
                ),
            ));
        }
        let rest = legend(&rest, st, &items)?;
        let est_pts: Vec<(f64, f64)> = p
            .errors
            .iter()
            .map(|e| (p.time.at(e.t), e.norm()))
            .collect();
        let gps_pts: Vec<(f64, f64)> = p
            .gps_errors
            .iter()
            .map(|e| (p.time.at(e.t), e.norm()))
            .collect();
        let xr = p.t_range();
        let emax = est_pts.iter().map(|q| q.1).fold(0.0, f64::max);
        let gsorted = sorted_finite(gps_pts.iter().map(|q| q.1));
        let g99 = percentile_sorted(&gsorted, 0.99).unwrap_or(0.0);
        let ymax = (emax.max(g99) * 1.08)
            .max(stats.map(|s| s.cep95 * 1.2).unwrap_or(0.0))
            .max(1e-3);
        let (xs, ys) = (xr.end - xr.start, ymax);
        let fr = Frame::full(st, true);
        let (pw, _) = fr.dims(&rest);
        let mut chart = fr.chart(&rest, xr.clone(), 0.0..ymax)?;
        let tl = p.time.label.clone();
        mesh!(
            chart,
            st,
            tl,
            "Horizontal error (m)",
            &|v: &f64| tick_label(*v, xs),
            &|v: &f64| tick_label(*v, ys)
        );
        chart.draw_series(outs.iter().map(|(a, b)| {
            Rectangle::new(
                [(p.time.at(*a), 0.0), (p.time.at(*b), ymax)],
                palette::OUTAGE.mix(0.35).filled(),
            )
        }))?;
        chart.draw_series(
            gps_pts
                .iter()
                .filter(|q| q.1 <= ymax)
                .map(|q| Circle::new(*q, st.px(2.5), palette::GPS.mix(0.55).filled())),
        )?;
        for run in finite_runs(envelope(&est_pts, &xr, pw)) {
            chart.draw_series(LineSeries::new(
                run,
                palette::ESTIMATE.stroke_width(st.px(2.0)),
            ))?;
        }
        if let Some(s) = stats {
            for (v, c) in [(s.cep50, palette::CEP50), (s.cep95, palette::CEP95)] {
                chart.draw_series(std::iter::once(DashedPathElement::new(
                    vec![(xr.start, v), (xr.end, v)],
                    st.px(10.0),
                    st.px(6.0),
                    c.stroke_width(st.px(2.0)),
                )))?;
            }
        }
        Ok(())
    })
}

/// Error scatter about the reference (the origin), CEP50/CEP95 circles, bias, equal axes.
pub(crate) fn error_scatter(p: &Prepared, st: &Style, path: &Path, force: bool) -> Result<()> {
    let Some(s) = p.stats else {
        return Ok(());
    };
    render(path, force, st, |root| {
        let rest = title(
            root,
            st,
            &p.title("Horizontal error, reference Local frame (x along the initial heading)"),
        )?;
        let items = vec![
            (
                Mark::Dot(palette::ESTIMATE.mix(0.6)),
                format!("estimate errors (n = {})", s.n),
            ),
            (
                Mark::Line(rgba(palette::CEP50)),
                format!("CEP50 = {:.2} m", s.cep50),
            ),
            (
                Mark::Line(rgba(palette::CEP95)),
                format!("CEP95 = {:.2} m", s.cep95),
            ),
            (
                Mark::Cross(rgba(BLACK)),
                format!("bias = ({:.2}, {:.2}) m", s.mean_x, s.mean_y),
            ),
        ];
        let rest = legend(&rest, st, &items)?;
        let sorted = sorted_finite(p.errors.iter().map(|e| e.ex.abs().max(e.ey.abs())));
        let r = (percentile_sorted(&sorted, 0.995).unwrap_or(1.0))
            .max(s.cep95 * 1.15)
            .max(s.mean_x.hypot(s.mean_y) * 1.2)
            .max(1e-3);
        let fr = Frame::full(st, false);
        let (pw, ph) = fr.dims(&rest);
        let (xr, yr) = equal_axes((-r, r), (-r, r), pw, ph, 0.03, 1e-3);
        let (xs, ys) = (xr.end - xr.start, yr.end - yr.start);
        let mut chart = fr.chart(&rest, xr.clone(), yr.clone())?;
        mesh!(
            chart,
            st,
            "x error (m)",
            "y error (m)",
            &|v: &f64| tick_label(*v, xs),
            &|v: &f64| tick_label(*v, ys)
        );
        for seg in [
            vec![(xr.start, 0.0), (xr.end, 0.0)],
            vec![(0.0, yr.start), (0.0, yr.end)],
        ] {
            chart.draw_series(std::iter::once(PathElement::new(
                seg,
                RGBColor(150, 150, 150).stroke_width(1),
            )))?;
        }
        let alpha = if p.errors.len() > 5000 { 0.15 } else { 0.35 };
        chart.draw_series(p.errors.iter().map(|e| {
            Circle::new(
                (e.ex, e.ey),
                st.px(2.0),
                palette::ESTIMATE.mix(alpha).filled(),
            )
        }))?;
        for (rad, c) in [(s.cep50, palette::CEP50), (s.cep95, palette::CEP95)] {
            let pts: Vec<(f64, f64)> = (0..=240)
                .map(|k| {
                    let a = k as f64 / 240.0 * std::f64::consts::TAU;
                    (rad * a.cos(), rad * a.sin())
                })
                .collect();
            chart.draw_series(std::iter::once(PathElement::new(
                pts,
                c.stroke_width(st.px(2.5)),
            )))?;
        }
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(0.0, 0.0), (s.mean_x, s.mean_y)],
            BLACK.stroke_width(st.px(1.5)),
        )))?;
        chart.draw_series(std::iter::once(Cross::new(
            (s.mean_x, s.mean_y),
            st.px(8.0),
            BLACK.stroke_width(st.px(2.5)),
        )))?;
        Ok(())
    })
}

/// Empirical CDF of the horizontal error (estimate and raw GPS).
pub(crate) fn error_cdf(p: &Prepared, st: &Style, path: &Path, force: bool) -> Result<()> {
    let Some(s) = p.stats else {
        return Ok(());
    };
    let est = sorted_finite(p.errors.iter().map(ErrorSample::norm));
    let gps = sorted_finite(p.gps_errors.iter().map(ErrorSample::norm));
    render(path, force, st, |root| {
        let rest = title(
            root,
            st,
            &p.title("Cumulative distribution of the horizontal error"),
        )?;
        let mut items = vec![(
            Mark::Line(rgba(palette::ESTIMATE)),
            format!("estimate (CEP50 {:.2} m, CEP95 {:.2} m)", s.cep50, s.cep95),
        )];
        if let Some(g) = p.gps_stats {
            items.push((
                Mark::Line(rgba(palette::GPS)),
                format!("raw GPS (CEP50 {:.2} m, CEP95 {:.2} m)", g.cep50, g.cep95),
            ));
        }
        items.push((
            Mark::Dashed(RGBColor(120, 120, 120).to_rgba()),
            "50 % and 95 %".to_string(),
        ));
        let rest = legend(&rest, st, &items)?;
        let e99 = percentile_sorted(&est, 0.995).unwrap_or(1.0);
        let g99 = percentile_sorted(&gps, 0.995).unwrap_or(0.0);
        let xmax = (e99.max(g99) * 1.1).max(1e-3);
        let mut chart = Frame::full(st, true).chart(&rest, 0.0..xmax, 0.0..100.0)?;
        mesh!(
            chart,
            st,
            "Horizontal error (m)",
            "Fraction of epochs (%)",
            &|v: &f64| tick_label(*v, xmax),
            &|v: &f64| format!("{v:.0}")
        );
        for (lvl, _) in [(50.0, ()), (95.0, ())] {
            chart.draw_series(std::iter::once(DashedPathElement::new(
                vec![(0.0, lvl), (xmax, lvl)],
                st.px(8.0),
                st.px(6.0),
                RGBColor(120, 120, 120).stroke_width(st.px(1.5)),
            )))?;
        }
        for (v, c) in [(&gps, palette::GPS), (&est, palette::ESTIMATE)] {
            if v.is_empty() {
                continue;
            }
            chart.draw_series(LineSeries::new(
                cdf_points(v, xmax),
                c.stroke_width(st.px(2.5)),
            ))?;
        }
        for (x, y) in [(s.cep50, 50.0), (s.cep95, 95.0)] {
            chart.draw_series(std::iter::once(Circle::new(
                (x, y),
                st.px(5.0),
                palette::ESTIMATE.filled(),
            )))?;
        }
        Ok(())
    })
}

/// Step points of an empirical CDF in percent, at most ~4000 points, clipped at `xmax`.
fn cdf_points(sorted: &[f64], xmax: f64) -> Vec<(f64, f64)> {
    let n = sorted.len();
    let stride = (n / 2000).max(1);
    let mut out = vec![(0.0, 0.0)];
    let mut prev = 0.0;
    for (i, v) in sorted.iter().enumerate() {
        if i % stride != 0 && i + 1 != n {
            continue;
        }
        let f = 100.0 * (i + 1) as f64 / n as f64;
        let x = v.min(xmax);
        out.push((x, prev));
        out.push((x, f));
        prev = f;
    }
    if let Some(last) = sorted.last() {
        if *last < xmax {
            out.push((xmax, 100.0));
        }
    }
    out
}

/// One panel of the states figure.
struct Panel {
    name: &'static str,
    /// (t, value, 1-σ)
    est: Vec<(f64, f64, f64)>,
    /// (t, value)
    reference: Vec<(f64, f64)>,
}

/// vx, vy, yaw rate, side-slip over time with ±3σ and the reference (4 panels).
pub(crate) fn states(p: &Prepared, st: &Style, path: &Path, force: bool) -> Result<()> {
    let deg = 180.0 / std::f64::consts::PI;
    let tt = |t: f64| p.time.at(t);
    let est = &p.d.est;
    let truth = &p.d.truth;
    let beta_sd = |r: &crate::trajectory::EstimateRow| {
        // σβ of β = atan(vy / vx) by first-order propagation, rad.
        // Not drawn below 1 m/s, where β is ill-defined and σβ explodes.
        let v2 = r.vx * r.vx + r.vy * r.vy;
        if v2 > 1.0 {
            ((r.vx * r.sd_vy).powi(2) + (r.vy * r.sd_vx).powi(2)).sqrt() / v2
        } else {
            f64::NAN
        }
    };
    let panels = [
        Panel {
            name: "vx (m/s)",
            est: est.iter().map(|r| (tt(r.t), r.vx, r.sd_vx)).collect(),
            reference: truth
                .iter()
                .filter_map(|r| Some((tt(r.t), r.vx?)))
                .collect(),
        },
        Panel {
            name: "vy (m/s)",
            est: est.iter().map(|r| (tt(r.t), r.vy, r.sd_vy)).collect(),
            reference: truth
                .iter()
                .filter_map(|r| Some((tt(r.t), r.vy?)))
                .collect(),
        },
        Panel {
            name: "yaw rate (°/s)",
            est: est
                .iter()
                .map(|r| (tt(r.t), r.yaw_rate * deg, r.sd_yaw_rate * deg))
                .collect(),
            reference: truth
                .iter()
                .filter_map(|r| Some((tt(r.t), r.yaw_rate? * deg)))
                .collect(),
        },
        Panel {
            name: "side-slip β (°)",
            est: est
                .iter()
                .map(|r| (tt(r.t), r.beta * deg, beta_sd(r) * deg))
                .collect(),
            reference: truth
                .iter()
                .map(|r| match (r.vx, r.vy) {
                    (Some(vx), Some(vy)) if vx.abs() > 1.0 => (tt(r.t), vy.atan2(vx) * deg),
                    _ => (tt(r.t), f64::NAN),
                })
                .filter(|_| truth.iter().any(|r| r.vx.is_some() && r.vy.is_some()))
                .collect(),
        },
    ];
    let has_ref = panels
        .iter()
        .any(|pn| pn.reference.iter().any(|q| q.1.is_finite()));
    render(path, force, st, |root| {
        let rest = title(
            root,
            st,
            &p.title("Vehicle states: estimate with its ±3σ band"),
        )?;
        let mut items = vec![
            (Mark::Line(rgba(palette::ESTIMATE)), "estimate".to_string()),
            (
                Mark::Patch(palette::ESTIMATE.mix(0.25)),
                "estimate ± 3σ".to_string(),
            ),
        ];
        if has_ref {
            items.push((
                Mark::Line(RGBColor(0, 0, 0).to_rgba()),
                "reference".to_string(),
            ));
        }
        let rest = legend(&rest, st, &items)?;
        let xr = p.t_range();
        let xs = xr.end - xr.start;
        let (_, h) = rest.dim_in_pixel();
        let bottom_extra = st.px(34.0);
        let ph = (h.saturating_sub(bottom_extra)) / 4;
        let mut area = rest;
        for (k, pn) in panels.iter().enumerate() {
            let last = k == panels.len() - 1;
            let (cell, below) = if last {
                (area.clone(), area.clone())
            } else {
                area.split_vertically(ph)
            };
            area = below;
            let xl = if last {
                st.px(30.0) + bottom_extra
            } else {
                st.px(30.0)
            };
            let fr = Frame {
                margin: st.px(6.0),
                xl,
                yl: st.px(90.0),
                right: Some(st.px(30.0)),
            };
            let (pw, _) = fr.dims(&cell);
            // y range from the estimate and the reference; the band only
            // within its 1–99 % quantiles (a large initial σ must not squash the plot).
            let mut vals: Vec<f64> = pn
                .est
                .iter()
                .map(|q| q.1)
                .chain(pn.reference.iter().map(|q| q.1))
                .collect();
            let lo_band = sorted_finite(pn.est.iter().map(|q| q.1 - 3.0 * q.2));
            let hi_band = sorted_finite(pn.est.iter().map(|q| q.1 + 3.0 * q.2));
            vals.extend(percentile_sorted(&lo_band, 0.01));
            vals.extend(percentile_sorted(&hi_band, 0.99));
            let b = finite_bounds(vals).unwrap_or((-1.0, 1.0));
            let yr = padded(b, 0.06, 0.05);
            let ys = yr.end - yr.start;
            let mut chart = fr.chart(&cell, xr.clone(), yr.clone())?;
            let xdesc = if last {
                p.time.label.clone()
            } else {
                String::new()
            };
            mesh!(
                chart,
                st,
                xdesc,
                pn.name,
                &|v: &f64| tick_label(*v, xs),
                &|v: &f64| tick_label(*v, ys)
            );
            // ±3σ band as one rectangle per pixel column (min lower, max upper).
            let cols = pw.max(1) as usize;
            let w = xs / cols as f64;
            let mut lo = vec![f64::INFINITY; cols];
            let mut hi = vec![f64::NEG_INFINITY; cols];
            for q in &pn.est {
                if !(q.1.is_finite() && q.2.is_finite()) {
                    continue;
                }
                let c = (((q.0 - xr.start) / w).floor().max(0.0) as usize).min(cols - 1);
                lo[c] = lo[c].min(q.1 - 3.0 * q.2);
                hi[c] = hi[c].max(q.1 + 3.0 * q.2);
            }
            // Runs of consecutive filled columns, each one polygon.
            let mut c = 0;
            while c < cols {
                if lo[c] > hi[c] {
                    c += 1;
                    continue;
                }
                let start = c;
                while c < cols && lo[c] <= hi[c] {
                    c += 1;
                }
                let xc = |i: usize| xr.start + (i as f64 + 0.5) * w;
                let mut poly: Vec<(f64, f64)> =
                    (start..c).map(|i| (xc(i), hi[i].min(yr.end))).collect();
                poly.extend((start..c).rev().map(|i| (xc(i), lo[i].max(yr.start))));
                chart.draw_series(std::iter::once(Polygon::new(
                    poly,
                    palette::ESTIMATE.mix(0.22).filled(),
                )))?;
            }
            let est_pts: Vec<(f64, f64)> = pn.est.iter().map(|q| (q.0, q.1)).collect();
            for run in finite_runs(est_pts) {
                chart.draw_series(LineSeries::new(
                    envelope(&run, &xr, pw),
                    palette::ESTIMATE.stroke_width(st.px(1.8)),
                ))?;
            }
            for run in finite_runs(pn.reference.iter().copied()) {
                chart.draw_series(LineSeries::new(
                    envelope(&run, &xr, pw),
                    BLACK.stroke_width(st.px(1.5)),
                ))?;
            }
        }
        Ok(())
    })
}

/// NIS of the GPS updates (log scale) with the χ² 95 % band of each dof.
pub(crate) fn nis(p: &Prepared, st: &Style, path: &Path, force: bool) -> Result<()> {
    let sensors = &p.nis_by_sensor;
    let all: Vec<&Innovation> = sensors
        .iter()
        .flat_map(|(_, v)| v.iter().copied())
        .collect();
    let mut dofs: Vec<f64> = all.iter().map(|i| i.dof).collect();
    dofs.sort_by(f64::total_cmp);
    dofs.dedup();
    let band_colour = |d: f64| {
        let k = dofs.iter().position(|x| *x == d).unwrap_or(0);
        if k % 2 == 0 {
            palette::BAND
        } else {
            palette::BAND2
        }
    };
    let rejected = all.iter().filter(|i| !i.accepted).count();
    render(path, force, st, |root| {
        let rest = title(
            root,
            st,
            &p.title("NIS of the filter's updates with the χ² 95 % band"),
        )?;
        let mut items = vec![(
            Mark::Dot(rgba(palette::ESTIMATE)),
            "accepted update".to_string(),
        )];
        if rejected > 0 {
            items.push((
                Mark::Cross(rgba(palette::GPS)),
                format!("rejected ({rejected})"),
            ));
        }
        for d in &dofs {
            let (a, b) = chi2_band95(*d);
            let c = band_colour(*d);
            items.push((
                Mark::Patch(c.mix(0.3)),
                format!("χ²({d}) 95 % band [{a:.3}, {b:.2}]"),
            ));
            items.push((Mark::Dashed(rgba(c)), format!("E[NIS] = {d}")));
        }
        let rest = legend(&rest, st, &items)?;
        let xr = p.t_range();
        let xs = xr.end - xr.start;
        let (_, h) = rest.dim_in_pixel();
        let n = sensors.len().max(1) as u32;
        let bottom_extra = st.px(34.0);
        let ph = h.saturating_sub(bottom_extra) / n;
        let mut area = rest;
        for (k, (name, inn)) in sensors.iter().enumerate() {
            let last = k + 1 == sensors.len();
            let (cell, below) = if last {
                (area.clone(), area.clone())
            } else {
                area.split_vertically(ph)
            };
            area = below;
            let inside = inn
                .iter()
                .filter(|i| {
                    let (a, b) = chi2_band95(i.dof);
                    i.nis >= a && i.nis <= b
                })
                .count();
            let frac = 100.0 * inside as f64 / inn.len().max(1) as f64;
            let mean = inn.iter().map(|i| i.nis).sum::<f64>() / inn.len().max(1) as f64;
            let mut pd: Vec<f64> = inn.iter().map(|i| i.dof).collect();
            pd.sort_by(f64::total_cmp);
            pd.dedup();
            let bands: Vec<(f64, (f64, f64))> = pd.iter().map(|d| (*d, chi2_band95(*d))).collect();
            let vals = sorted_finite(inn.iter().map(|i| i.nis.max(1e-6)));
            let blo = bands.iter().map(|b| b.1 .0).fold(f64::INFINITY, f64::min);
            let bhi = bands.iter().map(|b| b.1 .1).fold(0.0, f64::max);
            // Below the 1st percentile, points sit on the bottom edge (a NIS of
            // ~0 must not stretch the axis over decades).
            let ymin = (percentile_sorted(&vals, 0.01).unwrap_or(blo).min(blo) / 3.0).max(1e-4);
            let ymax = (vals.last().copied().unwrap_or(bhi).max(bhi) * 2.0).max(ymin * 10.0);
            let xl = if last {
                st.px(30.0) + bottom_extra
            } else {
                st.px(30.0)
            };
            let mut chart = ChartBuilder::on(&cell)
                .margin(st.px(6.0))
                .margin_right(st.px(30.0))
                .caption(
                    format!(
                        "{name}: n = {}, mean {mean:.2}, {frac:.1} % inside the 95 % band",
                        inn.len()
                    ),
                    st.legend_font(),
                )
                .x_label_area_size(xl)
                .y_label_area_size(st.px(90.0))
                .build_cartesian_2d(xr.clone(), (ymin..ymax).log_scale())?;
            let xdesc = if last {
                p.time.label.clone()
            } else {
                String::new()
            };
            mesh!(
                chart,
                st,
                xdesc,
                "NIS (log scale)",
                &|v: &f64| tick_label(*v, xs),
                &|v: &f64| sci_label(*v)
            );
            for (d, (a, b)) in &bands {
                let c = band_colour(*d);
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(xr.start, *a), (xr.end, *b)],
                    c.mix(0.18).filled(),
                )))?;
                chart.draw_series(std::iter::once(DashedPathElement::new(
                    vec![(xr.start, *d), (xr.end, *d)],
                    st.px(10.0),
                    st.px(6.0),
                    c.stroke_width(st.px(2.0)),
                )))?;
            }
            chart.draw_series(inn.iter().filter(|i| i.accepted).map(|i| {
                Circle::new(
                    (p.time.at(i.t), i.nis.clamp(ymin, ymax)),
                    st.px(2.5),
                    palette::ESTIMATE.mix(0.7).filled(),
                )
            }))?;
            chart.draw_series(inn.iter().filter(|i| !i.accepted).map(|i| {
                Cross::new(
                    (p.time.at(i.t), i.nis.clamp(ymin, ymax)),
                    st.px(5.0),
                    palette::GPS.stroke_width(st.px(2.0)),
                )
            }))?;
        }
        Ok(())
    })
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
