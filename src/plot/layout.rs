//! What the figures show, computed without drawing: the time origin, the
//! trajectory's axes, the rejected and the out-of-view fixes, heading
//! errors and the GPS residuals in metres.
//!
//! The figure code draws exactly these, so that tests can check the
//! properties of a figure (every fix inside the axes, equal metres per
//! pixel, rejected fixes marked) on numbers rather than on pixels.
use std::ops::Range;

use crate::geo::Enu;
use crate::plot::scale::{equal_axes, finite_bounds, interp};
use crate::plot::PlotData;
use crate::trajectory::StateRow;

/// Fixes farther than this outside the box of the estimate and the
/// reference, m (or half that box's larger side, if more), are out of view:
/// drawn as a marker on the frame, not allowed to zoom the axes out.
pub const FIX_VIEW_MARGIN_M: f64 = 50.0;

/// The ENU origin of the figures: the reference's first point, else the
/// estimate's first with lat/lon.
pub fn origin(d: &PlotData) -> Enu {
    if let Some(r) = d.truth.first() {
        Enu::new(r.lat, r.lon, r.alt.unwrap_or(0.0))
    } else if let Some(e) = d
        .est
        .iter()
        .find(|e| e.lat.is_finite() && e.lon.is_finite())
    {
        Enu::new(e.lat, e.lon, 0.0)
    } else {
        Enu::new(0.0, 0.0, 0.0)
    }
}

/// East and north of `lat, lon` about `o`, m.
pub fn en(o: &Enu, lat: f64, lon: f64) -> (f64, f64) {
    let p = o.to_enu(lat, lon, o.h0);
    (p[0], p[1])
}

/// East and north of an estimate row about `o`, m; a row without lat/lon
/// (no GPS, no reference: dead reckoning only) is drawn at its Local `x, y`.
pub fn est_en(o: &Enu, r: &StateRow) -> (f64, f64) {
    if r.lat.is_finite() && r.lon.is_finite() {
        en(o, r.lat, r.lon)
    } else {
        (r.x, r.y)
    }
}

/// The start of the time axes on the log's clock, s: the log's start from
/// `summary.json` when known, else the earliest estimate row or fix. Time
/// axes show t − this, so they start at 0 whatever the device clock is.
pub fn time_origin(d: &PlotData) -> f64 {
    let first = [d.est.first().map(|r| r.t), d.gps.first().map(|g| g.t)]
        .into_iter()
        .flatten()
        .filter(|t| t.is_finite())
        .fold(f64::INFINITY, f64::min);
    match d.log_start {
        Some(t) if t.is_finite() => t,
        _ if first.is_finite() => first,
        _ => 0.0,
    }
}

/// Indices into `d.gps` of the fixes the filter rejected: those whose stamp
/// is in `d.rejected_fix_times` (from `summary.json`), else those at the
/// times of rejected GPS innovations (the filter's clock: the log's minus
/// the applied latency), each matched to the nearest fix within half the
/// median fix interval.
pub fn rejected_fixes(d: &PlotData) -> Vec<usize> {
    let ts: Vec<f64> = d.gps.iter().map(|g| g.t).collect();
    if ts.is_empty() {
        return Vec::new();
    }
    let (times, shift): (Vec<f64>, f64) = if !d.rejected_fix_times.is_empty() {
        (d.rejected_fix_times.clone(), 0.0)
    } else {
        (
            d.innovations
                .iter()
                .filter(|i| !i.accepted && i.sensor.eq_ignore_ascii_case("gps"))
                .map(|i| i.t)
                .collect(),
            d.gps_latency_s,
        )
    };
    let mut dts: Vec<f64> = ts.windows(2).map(|w| w[1] - w[0]).collect();
    dts.sort_by(f64::total_cmp);
    let tol = dts.get(dts.len() / 2).map_or(0.5, |m| 0.5 * m).max(1e-6);
    let mut out: Vec<usize> = times
        .iter()
        .filter_map(|t| {
            let t = t + shift;
            let i = ts.partition_point(|x| *x < t);
            [i.checked_sub(1), Some(i)]
                .into_iter()
                .flatten()
                .filter(|k| *k < ts.len())
                .min_by(|a, b| (ts[*a] - t).abs().total_cmp(&(ts[*b] - t).abs()))
                .filter(|k| (ts[*k] - t).abs() <= tol)
        })
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

/// Horizontal errors of the fixes `idx` (indices into `d.gps`): each fix
/// against the reference interpolated at its stamp (East–North, no
/// extrapolation), as (stamp, error in m). Fixes outside the reference's
/// span are left out.
pub fn fix_errors(d: &PlotData, idx: &[usize]) -> Vec<(f64, f64)> {
    let o = origin(d);
    let t: Vec<f64> = d.truth.iter().map(|r| r.t).collect();
    let (e, n): (Vec<f64>, Vec<f64>) = d.truth.iter().map(|r| en(&o, r.lat, r.lon)).unzip();
    idx.iter()
        .filter_map(|i| {
            let g = d.gps.get(*i)?;
            let (re, rn) = (interp(&t, &e, g.t)?, interp(&t, &n, g.t)?);
            let (ge, gn) = en(&o, g.lat, g.lon);
            Some((g.t, (ge - re).hypot(gn - rn)))
        })
        .collect()
}

/// The axes of the trajectory figure.
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectoryAxes {
    /// East range, m.
    pub x: Range<f64>,
    /// North range, m.
    pub y: Range<f64>,
    /// Indices into `gps` of the fixes outside the axes (drawn as markers on the frame).
    pub out_of_view: Vec<usize>,
}

/// Axes of the trajectory in a plotting area of `w_px` × `h_px`: equal
/// metres per pixel on both, zoomed to the estimate, the reference and
/// every fix within [`FIX_VIEW_MARGIN_M`] (or half the track's larger
/// side) of their box; fixes farther out are listed as out of view.
/// `est`, `reference` and `gps` are East–North points, m.
pub fn trajectory_axes(
    est: &[(f64, f64)],
    reference: &[(f64, f64)],
    gps: &[(f64, f64)],
    w_px: u32,
    h_px: u32,
) -> TrajectoryAxes {
    let track = || est.iter().chain(reference);
    let bx = finite_bounds(track().map(|q| q.0));
    let by = finite_bounds(track().map(|q| q.1));
    let (inside, out_of_view): (Vec<usize>, Vec<usize>) = match (bx, by) {
        (Some(bx), Some(by)) => {
            let m = FIX_VIEW_MARGIN_M.max(0.5 * (bx.1 - bx.0).max(by.1 - by.0));
            (0..gps.len())
                .filter(|i| gps[*i].0.is_finite() && gps[*i].1.is_finite())
                .partition(|i| {
                    let (e, n) = gps[*i];
                    e >= bx.0 - m && e <= bx.1 + m && n >= by.0 - m && n <= by.1 + m
                })
        }
        // No track: every finite fix is the data.
        _ => (
            (0..gps.len())
                .filter(|i| gps[*i].0.is_finite() && gps[*i].1.is_finite())
                .collect(),
            Vec::new(),
        ),
    };
    let pts = || track().chain(inside.iter().map(|i| &gps[*i]));
    let bx = finite_bounds(pts().map(|q| q.0)).unwrap_or((-1.0, 1.0));
    let by = finite_bounds(pts().map(|q| q.1)).unwrap_or((-1.0, 1.0));
    let (x, y) = equal_axes(bx, by, w_px, h_px, 0.03, 10.0);
    TrajectoryAxes { x, y, out_of_view }
}

/// Angles in degrees made continuous (no ±360° jumps between neighbours).
pub fn unwrap_deg(a: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(a.len());
    let mut prev: Option<(f64, f64)> = None; // (raw, unwrapped)
    for &v in a {
        let u = match prev {
            Some((r, u)) if v.is_finite() => u + wrap_deg(v - r),
            _ => v,
        };
        if v.is_finite() {
            prev = Some((v, u));
        }
        out.push(u);
    }
    out
}

/// An angle wrapped to (−180°, 180°], degrees.
pub fn wrap_deg(a: f64) -> f64 {
    crate::geo::wrap_pi(a.to_radians()).to_degrees()
}

/// One heading error at a reference epoch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeadingError {
    /// Time (the log's clock), s.
    pub t: f64,
    /// Estimate − reference, wrapped to (−180°, 180°], degrees.
    pub err_deg: f64,
    /// The estimate's 1-σ of yaw there, degrees.
    pub sd_deg: f64,
}

/// Heading errors at the reference's epochs that carry a yaw and lie inside
/// the estimate's span (the estimate's yaw interpolated along the shorter
/// arc, as `cep --yaw` does; no extrapolation).
pub fn heading_errors(est: &[StateRow], truth: &[crate::log::RefSample]) -> Vec<HeadingError> {
    let t: Vec<f64> = est.iter().map(|r| r.t).collect();
    let yaw = unwrap_deg(&est.iter().map(|r| r.yaw).collect::<Vec<_>>());
    let sd: Vec<f64> = est.iter().map(|r| r.sd_yaw).collect();
    truth
        .iter()
        .filter_map(|r| {
            let ry = r.yaw.filter(|y| y.is_finite())?;
            let e = interp(&t, &yaw, r.t)?;
            Some(HeadingError {
                t: r.t,
                err_deg: wrap_deg(e - ry),
                sd_deg: interp(&t, &sd, r.t).unwrap_or(f64::NAN),
            })
        })
        .collect()
}

/// One GPS residual: the fix minus the estimate at the fix's time (its
/// stamp minus the applied latency), split along and across the
/// estimate's heading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Residual {
    /// The fix's stamp (the log's clock), s.
    pub t: f64,
    /// Along the estimate's heading (ahead positive), m.
    pub along: f64,
    /// Across it (left positive), m.
    pub cross: f64,
    /// Whether the filter rejected the fix.
    pub rejected: bool,
}

/// The GPS residuals in metres of every fix inside the estimate's span.
pub fn gps_residuals(d: &PlotData) -> Vec<Residual> {
    let o = origin(d);
    let t: Vec<f64> = d.est.iter().map(|r| r.t).collect();
    let (e, n): (Vec<f64>, Vec<f64>) = d.est.iter().map(|r| est_en(&o, r)).unzip();
    let yaw = unwrap_deg(&d.est.iter().map(|r| r.yaw).collect::<Vec<_>>());
    let rejected = rejected_fixes(d);
    d.gps
        .iter()
        .enumerate()
        .filter_map(|(i, g)| {
            let tf = g.t - d.gps_latency_s;
            let (ee, ne, psi) = (
                interp(&t, &e, tf)?,
                interp(&t, &n, tf)?,
                interp(&t, &yaw, tf)?,
            );
            let (ge, gn) = en(&o, g.lat, g.lon);
            let (de, dn) = (ge - ee, gn - ne);
            let (s, c) = psi.to_radians().sin_cos();
            Some(Residual {
                t: g.t,
                along: de * c + dn * s,
                cross: -de * s + dn * c,
                rejected: rejected.binary_search(&i).is_ok(),
            })
        })
        .collect()
}

/// The points of `pts` above or below the y range `yr`: (x, true when above).
pub fn clip_marks(pts: &[(f64, f64)], yr: &Range<f64>) -> Vec<(f64, bool)> {
    pts.iter()
        .filter(|q| q.1.is_finite() && (q.1 > yr.end || q.1 < yr.start))
        .map(|q| (q.0, q.1 > yr.end))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unwrap_removes_jumps() {
        let u = unwrap_deg(&[170.0, 179.0, -179.0, -170.0]);
        for (a, b) in u.iter().zip([170.0, 179.0, 181.0, 190.0]) {
            assert!((a - b).abs() < 1e-9, "{u:?}");
        }
        assert!((wrap_deg(190.0) + 170.0).abs() < 1e-9);
        assert!((wrap_deg(-180.0) - 180.0).abs() < 1e-9);
    }

    #[test]
    fn far_fix_is_out_of_view_near_fix_is_covered() {
        // Track 0–100 m north; a fix 30 m east (inside the 50 m margin) and
        // one 5 km east.
        let track: Vec<(f64, f64)> = (0..=10).map(|i| (0.0, 10.0 * i as f64)).collect();
        let gps = [(30.0, 50.0), (5000.0, 50.0)];
        let a = trajectory_axes(&track, &[], &gps, 400, 800);
        assert_eq!(a.out_of_view, vec![1]);
        assert!(a.x.start <= 0.0 && a.x.end >= 30.0);
        assert!(a.x.end < 5000.0);
        let (mx, my) = ((a.x.end - a.x.start) / 400.0, (a.y.end - a.y.start) / 800.0);
        assert!((mx - my).abs() < 1e-12 * mx);
    }

    #[test]
    fn clip_marks_both_sides() {
        let m = clip_marks(&[(0.0, 5.0), (1.0, -5.0), (2.0, 0.0)], &(-1.0..1.0));
        assert_eq!(m, vec![(0.0, true), (1.0, false)]);
    }
}
