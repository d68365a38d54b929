//! The trajectory figure: the estimate coloured by its error, with a colour
//! bar, and the along/cross-track error panel it shares with the error
//! figure.
use std::path::Path;

use plotters::prelude::*;

use crate::error::Result;
use std::ops::Range;

use crate::plot::draw::{
    finite_runs, legend, palette, render, tick_label, title, Area, DrawResult, Mark, Style,
};
use crate::plot::layout::{clip_marks, trajectory_axes};
use crate::plot::scale::{finite_bounds, percentile_sorted, sorted_finite};

use super::{
    decimate, decimate_idx, edge_markers, envelope, nice_ceil, nice_step, rgba, Frame, Prepared,
};

/// XY trajectory, equal axes, zoomed to the data ([`trajectory_axes`]);
/// estimate coloured by horizontal error (viridis) with a colour bar;
/// rejected fixes crossed, fixes beyond the axes as markers on the frame.
/// When the track's shape leaves a third of the figure empty (a drive
/// north in a landscape figure), that space shows the along- and
/// cross-track errors over time.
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
    let rejected: Vec<(f64, f64)> = p.rejected.iter().map(|i| p.gps_en[*i]).collect();
    let has_along = p.errors.iter().any(|e| e.along.is_finite());
    render!(path, force, st, st.format, |root| {
        let rest = title(
            root,
            st,
            &p.title("Trajectory (East–North about the reference's first point)"),
        )?;
        let fr = Frame::full(st, false);
        let cbw = if has_err { st.px(130.0) } else { 0 };
        // The axes over the whole area first: how much of it the track fills.
        let (rw, rh) = rest.dim_in_pixel();
        let (pw0, ph0) = fr.dims(&rest);
        let pw0 = pw0.saturating_sub(cbw).max(10);
        let full = trajectory_axes(&p.est_en, &p.ref_en, &p.gps_en, pw0, ph0);
        let items = legend_items(p, has_err, rejected.len(), full.out_of_view.len());
        let rest = legend(&rest, st, &items)?;
        let (_, rh2) = rest.dim_in_pixel();
        let ph0 = ph0.saturating_sub(rh - rh2).max(10);
        let data = trajectory_axes(&p.est_en, &p.ref_en, &p.gps_en, pw0, ph0);
        let tight = data_extent(&p.est_en, &p.ref_en, &p.gps_en, &data.out_of_view);
        // The fraction of each side the data needs at equal metres per pixel.
        let m_px = (data.x.end - data.x.start) / pw0 as f64;
        let need_w = (tight.0 * 1.06 / m_px) / pw0 as f64;
        let need_h = (tight.1 * 1.06 / m_px) / ph0 as f64;
        let side = has_along && need_w < 0.62;
        let below = has_along && !side && need_h < 0.62;
        let (map_area, panel) = if side {
            let keep = ((need_w.max(0.38) * pw0 as f64) as u32) + fr.yl + 2 * fr.margin + cbw;
            let (a, b) = rest.split_horizontally(keep.min(rw));
            (a, Some(b))
        } else if below {
            let (_, h) = rest.dim_in_pixel();
            let keep = ((need_h.max(0.4) * ph0 as f64) as u32) + fr.xl + 2 * fr.margin;
            let (a, b) = rest.split_vertically(keep.min(h));
            (a, Some(b))
        } else {
            (rest, None)
        };
        let (mw, _) = map_area.dim_in_pixel();
        let (main, bar) = if has_err {
            let (a, b) = map_area.split_horizontally(mw.saturating_sub(cbw));
            (a, Some(b))
        } else {
            (map_area, None)
        };
        let (pw, ph) = fr.dims(&main);
        let axes = trajectory_axes(&p.est_en, &p.ref_en, &p.gps_en, pw, ph);
        let (xr, yr) = (axes.x.clone(), axes.y.clone());
        let (xs, ys) = (xr.end - xr.start, yr.end - yr.start);
        let m_per_px = xs / pw as f64;
        let mut chart = fr.chart(&main, xr.clone(), yr.clone())?;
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
        // Rejected fixes on top, crossed.
        chart.draw_series(
            rejected
                .iter()
                .map(|q| Cross::new(*q, st.px(6.0), BLACK.stroke_width(st.px(2.0)))),
        )?;
        // Fixes beyond the axes: a diamond on the frame, in their direction.
        chart.draw_series(axes.out_of_view.iter().map(|i| {
            let q = edge_point(p.gps_en[*i], &xr, &yr);
            EmptyElement::at(q)
                + Polygon::new(
                    vec![
                        (0, -st.ipx(7.0)),
                        (st.ipx(7.0), 0),
                        (0, st.ipx(7.0)),
                        (-st.ipx(7.0), 0),
                    ],
                    palette::GPS.filled(),
                )
        }))?;
        if let Some(bar) = bar {
            colour_bar(&bar, st, fr.margin, fr.xl, lo, hi, "Horizontal error (m)")?;
        }
        if let Some(panel) = panel {
            along_cross(&panel, p, st)?;
        }
        Ok(())
    })
}

/// The legend of the trajectory figure.
fn legend_items(
    p: &Prepared,
    has_err: bool,
    rejected: usize,
    beyond: usize,
) -> Vec<(Mark, String)> {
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
    if rejected > 0 {
        items.push((
            Mark::Cross(rgba(BLACK)),
            format!("rejected by the filter ({rejected})"),
        ));
    }
    if beyond > 0 {
        items.push((
            Mark::Dot(rgba(palette::GPS)),
            format!("beyond the axes, on the frame in their direction ({beyond})"),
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
    items
}

/// East and north extent of the track and the fixes in view, m.
fn data_extent(
    est: &[(f64, f64)],
    reference: &[(f64, f64)],
    gps: &[(f64, f64)],
    out_of_view: &[usize],
) -> (f64, f64) {
    let pts = || {
        est.iter().chain(reference).chain(
            gps.iter()
                .enumerate()
                .filter(|(i, _)| out_of_view.binary_search(i).is_err())
                .map(|(_, q)| q),
        )
    };
    let bx = finite_bounds(pts().map(|q| q.0)).unwrap_or((0.0, 1.0));
    let by = finite_bounds(pts().map(|q| q.1)).unwrap_or((0.0, 1.0));
    ((bx.1 - bx.0).max(10.0), (by.1 - by.0).max(10.0))
}

/// Where the ray from the centre of `xr` × `yr` to `q` leaves the box
/// (slightly inside it).
fn edge_point(q: (f64, f64), xr: &Range<f64>, yr: &Range<f64>) -> (f64, f64) {
    let (cx, cy) = (0.5 * (xr.start + xr.end), 0.5 * (yr.start + yr.end));
    let (hx, hy) = (0.49 * (xr.end - xr.start), 0.49 * (yr.end - yr.start));
    let (dx, dy) = (q.0 - cx, q.1 - cy);
    let k = (dx.abs() / hx).max(dy.abs() / hy).max(1.0);
    (cx + dx / k, cy + dy / k)
}

/// Along- and cross-track error of the estimate over time (one panel, two
/// lines), about the reference's direction of travel.
pub(crate) fn along_cross<DB: DrawingBackend>(
    area: &Area<DB>,
    p: &Prepared,
    st: &Style,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let along: Vec<(f64, f64)> = p.errors.iter().map(|e| (p.time.at(e.t), e.along)).collect();
    let cross: Vec<(f64, f64)> = p.errors.iter().map(|e| (p.time.at(e.t), e.cross)).collect();
    let area = legend(
        area,
        st,
        &[
            (
                Mark::Line(rgba(palette::ESTIMATE)),
                "along-track error".to_string(),
            ),
            (
                Mark::Line(rgba(palette::CEP50)),
                "cross-track error (+ left)".to_string(),
            ),
        ],
    )?;
    let xr = p.t_range();
    let xs = xr.end - xr.start;
    let abs = sorted_finite(along.iter().chain(&cross).map(|q| q.1.abs()));
    let lim = (percentile_sorted(&abs, 0.995).unwrap_or(1.0) * 1.15).max(1e-3);
    let yr = -lim..lim;
    let fr = Frame {
        right: Some(st.px(30.0)),
        ..Frame::full(st, true)
    };
    let (pw, _) = fr.dims(&area);
    let mut chart = fr.chart(&area, xr.clone(), yr.clone())?;
    mesh!(
        chart,
        st,
        p.time.label.clone(),
        "error (m)",
        &|v: &f64| tick_label(*v, xs),
        &|v: &f64| tick_label(*v, 2.0 * lim)
    );
    chart.draw_series(std::iter::once(PathElement::new(
        vec![(xr.start, 0.0), (xr.end, 0.0)],
        RGBColor(150, 150, 150).stroke_width(1),
    )))?;
    for (pts, c) in [(&along, palette::ESTIMATE), (&cross, palette::CEP50)] {
        for run in finite_runs(pts.iter().copied()) {
            chart.draw_series(LineSeries::new(
                envelope(&run, &xr, pw),
                c.stroke_width(st.px(1.8)),
            ))?;
        }
        edge_markers(&mut chart, st, &clip_marks(pts, &yr), c)?;
    }
    Ok(())
}

/// A vertical viridis colour bar from `lo` to `hi` aligned with a chart of the same margins.
pub(crate) fn colour_bar<DB: DrawingBackend>(
    area: &Area<DB>,
    st: &Style,
    margin: u32,
    xl: u32,
    lo: f64,
    hi: f64,
    desc: &str,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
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
