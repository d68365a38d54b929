//! The heading figure: the estimate's heading against the reference's, and
//! the heading error with the filter's ±3σ band.
use std::path::Path;

use plotters::prelude::*;

use crate::error::Result;
use crate::plot::draw::{finite_runs, legend, palette, render, tick_label, title, Mark, Style};
use crate::plot::layout::{clip_marks, heading_errors, unwrap_deg};
use crate::plot::scale::{finite_bounds, padded, percentile_sorted, sorted_finite};

use super::{envelope, rgba, Frame, Prepared};

/// Heading (°, unwrapped) of the estimate and the reference; below, the
/// heading error (estimate − reference, wrapped to (−180°, 180°]) with ±3σ.
pub(crate) fn heading(p: &Prepared, st: &Style, path: &Path, force: bool) -> Result<()> {
    let est = &p.d.est;
    let est_t: Vec<f64> = est.iter().map(|r| r.t).collect();
    let est_h = unwrap_deg(&est.iter().map(|r| r.yaw).collect::<Vec<_>>());
    let errs = heading_errors(est, &p.d.truth);
    // The reference unwrapped on the estimate's branch: its first value
    // moved by whole turns next to the estimate's heading at that time.
    let ref_pts: Vec<(f64, f64)> = {
        let with: Vec<(f64, f64)> =
            p.d.truth
                .iter()
                .filter_map(|r| Some((r.t, r.yaw?)))
                .filter(|q| q.1.is_finite())
                .collect();
        let un = unwrap_deg(&with.iter().map(|q| q.1).collect::<Vec<_>>());
        let shift = with
            .iter()
            .zip(&un)
            .find_map(|(q, u)| {
                let e = crate::plot::scale::interp(&est_t, &est_h, q.0)?;
                Some(360.0 * ((e - u) / 360.0).round())
            })
            .unwrap_or(0.0);
        with.iter()
            .zip(&un)
            .map(|(q, u)| (p.time.at(q.0), u + shift))
            .collect()
    };
    let est_pts: Vec<(f64, f64)> = est_t
        .iter()
        .zip(&est_h)
        .map(|(t, h)| (p.time.at(*t), *h))
        .collect();
    let has_err = errs.len() >= 2;
    render!(path, force, st, st.format, |root| {
        let rest = title(
            root,
            st,
            &p.title("Heading (yaw, ENU, counter-clockwise from east)"),
        )?;
        let mut items = vec![(Mark::Line(rgba(palette::ESTIMATE)), "estimate".to_string())];
        if !ref_pts.is_empty() {
            items.push((Mark::Line(rgba(BLACK)), "reference".to_string()));
        }
        if has_err {
            items.push((
                Mark::Patch(palette::ESTIMATE.mix(0.25)),
                "estimate ± 3σ about the error".to_string(),
            ));
        }
        let rest = legend(&rest, st, &items)?;
        let xr = p.t_range();
        let xs = xr.end - xr.start;
        let (_, h) = rest.dim_in_pixel();
        let bottom_extra = st.px(34.0);
        let (top, bottom) = if has_err {
            let (a, b) = rest.split_vertically((h.saturating_sub(bottom_extra)) / 2);
            (a, Some(b))
        } else {
            (rest.clone(), None)
        };
        let frame = |last: bool| Frame {
            margin: st.px(6.0),
            xl: if last {
                st.px(30.0) + bottom_extra
            } else {
                st.px(30.0)
            },
            yl: st.px(90.0),
            right: Some(st.px(30.0)),
        };
        // Heading panel.
        let fr = frame(bottom.is_none());
        let (pw, _) = fr.dims(&top);
        let b = finite_bounds(est_pts.iter().chain(&ref_pts).map(|q| q.1)).unwrap_or((-1.0, 1.0));
        let yr = padded(b, 0.06, 1.0);
        let ys = yr.end - yr.start;
        let mut chart = fr.chart(&top, xr.clone(), yr)?;
        let xdesc = if bottom.is_none() {
            p.time.label.clone()
        } else {
            String::new()
        };
        mesh!(
            chart,
            st,
            xdesc,
            "heading (°)",
            &|v: &f64| tick_label(*v, xs),
            &|v: &f64| tick_label(*v, ys)
        );
        for run in finite_runs(ref_pts.iter().copied()) {
            chart.draw_series(LineSeries::new(
                envelope(&run, &xr, pw),
                BLACK.stroke_width(st.px(1.5)),
            ))?;
        }
        for run in finite_runs(est_pts.iter().copied()) {
            chart.draw_series(LineSeries::new(
                envelope(&run, &xr, pw),
                palette::ESTIMATE.stroke_width(st.px(1.8)),
            ))?;
        }
        // Heading-error panel.
        if let Some(cell) = bottom {
            let fr = frame(true);
            let (pw, _) = fr.dims(&cell);
            // y range: the errors' and the band's 99th percentiles (one
            // wild epoch must not squash the panel; it gets an edge marker).
            let abs = sorted_finite(errs.iter().map(|e| e.err_deg.abs()));
            let band = sorted_finite(errs.iter().map(|e| e.err_deg.abs() + 3.0 * e.sd_deg));
            let lim = percentile_sorted(&abs, 0.99)
                .unwrap_or(1.0)
                .max(percentile_sorted(&band, 0.99).unwrap_or(0.0))
                .max(0.05)
                * 1.1;
            let yr = -lim..lim;
            let mut chart = fr.chart(&cell, xr.clone(), yr.clone())?;
            mesh!(
                chart,
                st,
                p.time.label.clone(),
                "heading error (°)",
                &|v: &f64| tick_label(*v, xs),
                &|v: &f64| tick_label(*v, 2.0 * lim)
            );
            let band_pts: Vec<(f64, f64, f64)> = errs
                .iter()
                .filter(|e| e.sd_deg.is_finite())
                .map(|e| (p.time.at(e.t), e.err_deg, 3.0 * e.sd_deg))
                .collect();
            for run in band_pts.chunk_by(|a, b| b.0 - a.0 < 5.0) {
                let mut poly: Vec<(f64, f64)> =
                    run.iter().map(|q| (q.0, (q.1 + q.2).min(lim))).collect();
                poly.extend(run.iter().rev().map(|q| (q.0, (q.1 - q.2).max(-lim))));
                chart.draw_series(std::iter::once(Polygon::new(
                    decimated(&poly, pw),
                    palette::ESTIMATE.mix(0.22).filled(),
                )))?;
            }
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(xr.start, 0.0), (xr.end, 0.0)],
                RGBColor(150, 150, 150).stroke_width(1),
            )))?;
            let pts: Vec<(f64, f64)> = errs.iter().map(|e| (p.time.at(e.t), e.err_deg)).collect();
            for run in finite_runs(pts.iter().copied()) {
                chart.draw_series(LineSeries::new(
                    envelope(&run, &xr, pw),
                    palette::ESTIMATE.stroke_width(st.px(1.8)),
                ))?;
            }
            super::edge_markers(&mut chart, st, &clip_marks(&pts, &yr), palette::ESTIMATE)?;
        }
        Ok(())
    })
}

/// At most ~4 points per pixel column of a polygon's outline (`pw` columns).
fn decimated(poly: &[(f64, f64)], pw: u32) -> Vec<(f64, f64)> {
    let keep = (poly.len() / (8 * pw.max(1) as usize)).max(1);
    poly.iter()
        .enumerate()
        .filter(|(i, _)| i % keep == 0 || *i + 1 == poly.len())
        .map(|(_, q)| *q)
        .collect()
}
