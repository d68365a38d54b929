//! The error figures: error over time, the scatter with its CEP circles, and
//! the CDF.
use std::path::Path;

use plotters::element::DashedPathElement;
use plotters::prelude::*;

use crate::error::Result;
use crate::plot::draw::{finite_runs, legend, palette, render, tick_label, title, Mark, Style};
use crate::plot::errors::ErrorSample;
use crate::plot::layout::{self, clip_marks};
use crate::plot::scale::{equal_axes, outages, percentile_sorted, sorted_finite};

use super::{along_cross, edge_markers, envelope, rgba, Frame, Prepared};

/// Horizontal error over time: estimate line, raw GPS dots (beyond the axis:
/// markers on its top edge), rejected fixes crossed, CEP lines, outages
/// shaded; below, the along- and cross-track errors.
pub(crate) fn error_time(p: &Prepared, st: &Style, path: &Path, force: bool) -> Result<()> {
    let stats = p.stats;
    let rejected = layout::fix_errors(p.d, &p.rejected);
    render!(path, force, st, st.format, |root| {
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
        if !rejected.is_empty() {
            items.push((
                Mark::Cross(rgba(BLACK)),
                format!("fix rejected by the filter ({})", rejected.len()),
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
        let (_, h) = rest.dim_in_pixel();
        let (rest, lower) = if p.errors.iter().any(|e| e.along.is_finite()) {
            let (a, b) = rest.split_vertically(h * 3 / 5);
            (a, Some(b))
        } else {
            (rest, None)
        };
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
        edge_markers(
            &mut chart,
            st,
            &clip_marks(&gps_pts, &(0.0..ymax)),
            palette::GPS,
        )?;
        let rej: Vec<(f64, f64)> = rejected.iter().map(|q| (p.time.at(q.0), q.1)).collect();
        chart.draw_series(
            rej.iter()
                .filter(|q| q.1 <= ymax)
                .map(|q| Cross::new(*q, st.px(6.0), BLACK.stroke_width(st.px(2.0)))),
        )?;
        edge_markers(&mut chart, st, &clip_marks(&rej, &(0.0..ymax)), BLACK)?;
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
        if let Some(lower) = lower {
            along_cross(&lower, p, st)?;
        }
        Ok(())
    })
}

/// Error scatter about the reference (the origin), CEP50/CEP95 circles, bias, equal axes.
pub(crate) fn error_scatter(p: &Prepared, st: &Style, path: &Path, force: bool) -> Result<()> {
    let Some(s) = p.stats else {
        return Ok(());
    };
    render!(path, force, st, st.format, |root| {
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
    render!(path, force, st, st.format, |root| {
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
pub(crate) fn cdf_points(sorted: &[f64], xmax: f64) -> Vec<(f64, f64)> {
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
