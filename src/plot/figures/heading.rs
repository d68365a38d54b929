//! The heading figure: the estimate's heading against the reference's, and
//! the heading error with the filter's ±3σ band.
use std::path::Path;

use plotters::prelude::*;

use crate::error::Result;
use crate::plot::draw::{legend, palette, render, title, Mark, Style};
use crate::plot::layout::{clip_marks, heading_errors, unwrap_deg};
use crate::plot::scale::{finite_bounds, padded, percentile_sorted, sorted_finite};

use super::panels::{panel_chart, sigma_band, time_line, time_panels};
use super::{rgba, Prepared};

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
        let mut tps = time_panels(&rest, st, if has_err { 2 } else { 1 }).into_iter();
        // Heading panel.
        let Some(tp) = tps.next() else {
            return Ok(());
        };
        let (pw, _) = tp.frame.dims(&tp.cell);
        let b = finite_bounds(est_pts.iter().chain(&ref_pts).map(|q| q.1)).unwrap_or((-1.0, 1.0));
        let mut chart = panel_chart(&tp, st, p, padded(b, 0.06, 1.0), "heading (°)")?;
        time_line(
            &mut chart,
            ref_pts.iter().copied(),
            BLACK.stroke_width(st.px(1.5)),
            pw,
        )?;
        let line = palette::ESTIMATE.stroke_width(st.px(1.8));
        time_line(&mut chart, est_pts.iter().copied(), line, pw)?;
        // Heading-error panel.
        if let Some(tp) = tps.next() {
            let (pw, _) = tp.frame.dims(&tp.cell);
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
            let mut chart = panel_chart(&tp, st, p, yr.clone(), "heading error (°)")?;
            let band_pts: Vec<(f64, f64, f64)> = errs
                .iter()
                .map(|e| (p.time.at(e.t), e.err_deg, e.sd_deg))
                .collect();
            sigma_band(&mut chart, &band_pts, 3.0, pw)?;
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(xr.start, 0.0), (xr.end, 0.0)],
                RGBColor(150, 150, 150).stroke_width(1),
            )))?;
            let pts: Vec<(f64, f64)> = band_pts.iter().map(|q| (q.0, q.1)).collect();
            time_line(&mut chart, pts.iter().copied(), line, pw)?;
            super::edge_markers(&mut chart, st, &clip_marks(&pts, &yr), palette::ESTIMATE)?;
        }
        Ok(())
    })
}
