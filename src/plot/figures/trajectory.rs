//! The trajectory figure: the estimate coloured by its error, with a colour
//! bar.
use std::path::Path;

use plotters::prelude::*;

use crate::error::Result;
use crate::plot::draw::{
    legend, palette, render, tick_label, title, Area, DrawResult, Mark, Style,
};
use crate::plot::scale::{equal_axes, finite_bounds, percentile_sorted, sorted_finite};

use super::{decimate, decimate_idx, nice_ceil, nice_step, rgba, Frame, Prepared};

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
pub(crate) fn colour_bar(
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
