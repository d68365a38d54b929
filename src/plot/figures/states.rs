//! The states figure (each state with its ±3σ band) and the NIS figure
//! (with the GPS residuals in metres under the NIS panels).
use std::path::Path;

use plotters::element::DashedPathElement;
use plotters::prelude::*;

use crate::error::Result;
use crate::plot::draw::{legend, palette, render, tick_label, title, DrawResult, Mark, Style};
use crate::plot::layout::{clip_marks, gps_residuals, Residual};
use crate::plot::scale::{percentile_sorted, sorted_finite};
use crate::plot::Innovation;
use crate::stats::chi2_band95;

use super::panels::{
    band_range, panel_chart, sigma_band, time_desc, time_line, time_panels, TimePanel,
};
use super::{edge_markers, rgba, sci_label, Prepared};

/// One panel of the states figure.
pub(crate) struct Panel {
    pub(crate) name: &'static str,
    /// (t, value, 1-σ)
    pub(crate) est: Vec<(f64, f64, f64)>,
    /// (t, value)
    pub(crate) reference: Vec<(f64, f64)>,
}

/// vx, vy, yaw rate, side-slip over time with ±3σ and the reference (4 panels).
pub(crate) fn states(p: &Prepared, st: &Style, path: &Path, force: bool) -> Result<()> {
    let deg = 180.0 / std::f64::consts::PI;
    let tt = |t: f64| p.time.at(t);
    let est = &p.d.est;
    let truth = &p.d.truth;
    let beta_sd = |r: &crate::trajectory::StateRow| {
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
    render!(path, force, st, st.format, |root| {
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
        for (pn, tp) in panels.iter().zip(time_panels(&rest, st, panels.len())) {
            let (pw, _) = tp.frame.dims(&tp.cell);
            let yr = band_range(&pn.est, 3.0, pn.reference.iter().map(|q| q.1), 0.05);
            let mut chart = panel_chart(&tp, st, p, yr, pn.name)?;
            sigma_band(&mut chart, &pn.est, 3.0, pw)?;
            let est_pts = pn.est.iter().map(|q| (q.0, q.1));
            time_line(
                &mut chart,
                est_pts,
                palette::ESTIMATE.stroke_width(st.px(1.8)),
                pw,
            )?;
            let ref_pts = pn.reference.iter().copied();
            time_line(&mut chart, ref_pts, BLACK.stroke_width(st.px(1.5)), pw)?;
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
    let residuals = gps_residuals(p.d);
    let has_res = !residuals.is_empty();
    render!(path, force, st, st.format, |root| {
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
        let mut tps = time_panels(&rest, st, sensors.len() + usize::from(has_res)).into_iter();
        for ((name, inn), tp) in sensors.iter().zip(tps.by_ref()) {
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
            let fr = &tp.frame;
            let mut chart = fr
                .builder(&tp.cell)
                .caption(
                    format!(
                        "{name}: n = {}, mean {mean:.2}, {frac:.1} % inside the 95 % band",
                        inn.len()
                    ),
                    st.legend_font(),
                )
                .build_cartesian_2d(xr.clone(), (ymin..ymax).log_scale())?;
            mesh!(
                chart,
                st,
                time_desc(p, tp.last),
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
        if let Some(tp) = tps.next().filter(|_| has_res) {
            residual_panel(&tp, p, st, &residuals)?;
        }
        Ok(())
    })
}

/// The GPS residuals in metres (fix − estimate, along and across the
/// estimate's heading) over time; rejected fixes crossed, beyond the axis
/// on its edges.
fn residual_panel<DB: DrawingBackend>(
    tp: &TimePanel<DB>,
    p: &Prepared,
    st: &Style,
    res: &[Residual],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let xr = p.t_range();
    let xs = xr.end - xr.start;
    let along: Vec<(f64, f64)> = res.iter().map(|r| (p.time.at(r.t), r.along)).collect();
    let cross: Vec<(f64, f64)> = res.iter().map(|r| (p.time.at(r.t), r.cross)).collect();
    let abs = sorted_finite(
        res.iter()
            .filter(|r| !r.rejected)
            .flat_map(|r| [r.along.abs(), r.cross.abs()]),
    );
    let lim = (percentile_sorted(&abs, 0.99).unwrap_or(1.0) * 1.2).max(0.05);
    let yr = -lim..lim;
    let rms = |v: &[(f64, f64)]| {
        let ok: Vec<f64> = v
            .iter()
            .zip(res)
            .filter(|(_, r)| !r.rejected)
            .map(|(q, _)| q.1)
            .collect();
        (ok.iter().map(|x| x * x).sum::<f64>() / ok.len().max(1) as f64).sqrt()
    };
    let fr = &tp.frame;
    let mut chart = fr
        .builder(&tp.cell)
        .caption(
            format!(
                "gps residual, fix − estimate: along-track (RMS {:.2} m), cross-track (RMS {:.2} m, + left)",
                rms(&along),
                rms(&cross)
            ),
            st.legend_font(),
        )
        .build_cartesian_2d(xr.clone(), yr.clone())?;
    mesh!(
        chart,
        st,
        p.time.label.clone(),
        "residual (m)",
        &|v: &f64| tick_label(*v, xs),
        &|v: &f64| tick_label(*v, 2.0 * lim)
    );
    for (pts, c) in [(&along, palette::ESTIMATE), (&cross, palette::CEP50)] {
        chart.draw_series(pts.iter().zip(res).filter(|(q, _)| yr.contains(&q.1)).map(
            |(q, r)| -> DynElement<DB, (f64, f64)> {
                if r.rejected {
                    Cross::new(*q, st.px(5.0), BLACK.stroke_width(st.px(2.0))).into_dyn()
                } else {
                    Circle::new(*q, st.px(2.5), c.mix(0.7).filled()).into_dyn()
                }
            },
        ))?;
        edge_markers(&mut chart, st, &clip_marks(pts, &yr), c)?;
    }
    Ok(())
}
