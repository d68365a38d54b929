//! The layout and series of the time-panel figures (states, heading,
//! sensor errors): panels stacked under the title and legend, the time
//! axis labelled on the last only; a value as a line with its k-σ band.
use std::ops::Range;

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use crate::plot::draw::{finite_runs, palette, tick_label, Area, DrawResult, Style};
use crate::plot::scale::{finite_bounds, padded, percentile_sorted, sorted_finite};

use super::{envelope, Frame, Prepared};

/// One panel of a time-panel figure: its cell, its chart layout, and
/// whether it is the last (the one with the time axis' label).
pub(super) struct TimePanel<DB: DrawingBackend> {
    pub(super) cell: Area<DB>,
    pub(super) frame: Frame,
    pub(super) last: bool,
}

/// `n` (≥ 1) panels stacked in `rest`, of equal plotting height: the last
/// also holds the room for the time axis' label.
pub(super) fn time_panels<DB: DrawingBackend>(
    rest: &Area<DB>,
    st: &Style,
    n: usize,
) -> Vec<TimePanel<DB>> {
    let n = n.max(1);
    let (_, h) = rest.dim_in_pixel();
    let bottom_extra = st.px(34.0);
    let ph = h.saturating_sub(bottom_extra) / n as u32;
    let mut area = rest.clone();
    (0..n)
        .map(|k| {
            let last = k + 1 == n;
            let cell = if last {
                area.clone()
            } else {
                let (a, b) = area.split_vertically(ph);
                area = b;
                a
            };
            TimePanel {
                cell,
                frame: Frame {
                    margin: st.px(6.0),
                    xl: st.px(30.0) + if last { bottom_extra } else { 0 },
                    yl: st.px(90.0),
                    right: Some(st.px(30.0)),
                },
                last,
            }
        })
        .collect()
}

/// The time axis' label of a panel: on the last only.
pub(super) fn time_desc(p: &Prepared, last: bool) -> String {
    if last {
        p.time.label.clone()
    } else {
        String::new()
    }
}

/// The y range of a panel: the values (and `extra`, e.g. a reference) and
/// the k-σ band within its 1–99 % quantiles (a large initial σ must not
/// squash the panel), padded; at least 2 × `min_half` tall.
pub(super) fn band_range(
    pts: &[(f64, f64, f64)],
    k: f64,
    extra: impl IntoIterator<Item = f64>,
    min_half: f64,
) -> Range<f64> {
    let mut vals: Vec<f64> = pts.iter().map(|q| q.1).chain(extra).collect();
    let lo = sorted_finite(pts.iter().map(|q| q.1 - k * q.2));
    let hi = sorted_finite(pts.iter().map(|q| q.1 + k * q.2));
    vals.extend(percentile_sorted(&lo, 0.01));
    vals.extend(percentile_sorted(&hi, 0.99));
    padded(
        finite_bounds(vals).unwrap_or((-min_half, min_half)),
        0.06,
        min_half,
    )
}

/// A gap in a sparse series' band, s (on the figures' time axes).
pub(super) const BAND_GAP_S: f64 = 5.0;

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The chart of panel `tp` over the figure's time span × `yr`, its mesh
/// drawn with `yname` (the time axis labelled on the last panel only).
pub(super) fn panel_chart<'a, DB: DrawingBackend>(
    tp: &'a TimePanel<DB>,
    st: &Style,
    p: &Prepared,
    yr: Range<f64>,
    yname: &str,
) -> DrawResult<Chart<'a, DB>>
where
    DB::ErrorType: 'static,
{
    let xr = p.t_range();
    let (xs, ys) = (xr.end - xr.start, yr.end - yr.start);
    let mut chart = tp.frame.chart(&tp.cell, xr, yr)?;
    mesh!(
        chart,
        st,
        time_desc(p, tp.last),
        yname,
        &|v: &f64| tick_label(*v, xs),
        &|v: &f64| tick_label(*v, ys)
    );
    Ok(chart)
}

/// The band value ± k σ of `pts` (t, value, σ), clipped to the chart's y
/// range: for a dense series, one polygon per run of filled pixel columns
/// (`pw` of them; min lower, max upper); for one of at most a few points
/// per column (the sensor errors' one a second, a reference's epochs), one
/// through the finite points per run without a gap of [`BAND_GAP_S`].
pub(super) fn sigma_band<DB: DrawingBackend>(
    chart: &mut Chart<DB>,
    pts: &[(f64, f64, f64)],
    k: f64,
    pw: u32,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (xr, yr) = (chart.x_range(), chart.y_range());
    let cols = pw.max(1) as usize;
    let w = (xr.end - xr.start) / cols as f64;
    let clip = |y: f64| y.clamp(yr.start, yr.end);
    if pts.len() <= 4 * cols {
        let ok: Vec<(f64, f64, f64)> = pts
            .iter()
            .copied()
            .filter(|q| q.1.is_finite() && q.2.is_finite())
            .collect();
        for run in ok.chunk_by(|a, b| b.0 - a.0 < BAND_GAP_S) {
            if run.len() < 2 {
                continue;
            }
            let mut poly: Vec<(f64, f64)> =
                run.iter().map(|q| (q.0, clip(q.1 + k * q.2))).collect();
            poly.extend(run.iter().rev().map(|q| (q.0, clip(q.1 - k * q.2))));
            chart.draw_series(std::iter::once(Polygon::new(
                poly,
                palette::ESTIMATE.mix(0.22).filled(),
            )))?;
        }
        return Ok(());
    }
    let mut lo = vec![f64::INFINITY; cols];
    let mut hi = vec![f64::NEG_INFINITY; cols];
    for q in pts {
        if !(q.1.is_finite() && q.2.is_finite()) {
            continue;
        }
        let c = (((q.0 - xr.start) / w).floor().max(0.0) as usize).min(cols - 1);
        lo[c] = lo[c].min(q.1 - k * q.2);
        hi[c] = hi[c].max(q.1 + k * q.2);
    }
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
        let mut poly: Vec<(f64, f64)> = (start..c).map(|i| (xc(i), hi[i].min(yr.end))).collect();
        poly.extend((start..c).rev().map(|i| (xc(i), lo[i].max(yr.start))));
        chart.draw_series(std::iter::once(Polygon::new(
            poly,
            palette::ESTIMATE.mix(0.22).filled(),
        )))?;
    }
    Ok(())
}

/// A time series as lines (broken where it is not finite), at most a few
/// points per pixel column (`pw`).
pub(super) fn time_line<DB: DrawingBackend>(
    chart: &mut Chart<DB>,
    pts: impl IntoIterator<Item = (f64, f64)>,
    style: ShapeStyle,
    pw: u32,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let xr = chart.x_range();
    for run in finite_runs(pts) {
        chart.draw_series(LineSeries::new(envelope(&run, &xr, pw), style))?;
    }
    Ok(())
}
