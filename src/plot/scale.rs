//! Pure helpers of the figures: axis ranges (equal-aspect XY plots),
//! percentiles, GPS outage detection, time-axis offsets.
//!
//! Kept apart from the drawing code so that the arithmetic can be tested by
//! hand numbers without rendering anything.
use std::ops::Range;

/// Axis ranges that show the box `x` × `y` (metres) in a plotting area of
/// `w_px` × `h_px` pixels with the same metres-per-pixel on both axes (an
/// equal-aspect plot: a circle stays a circle).
///
/// Both spans are first padded by `pad` (a fraction, e.g. 0.05) of the
/// larger span on each side, a degenerate span is widened to `min_span`
/// metres; then the axis with fewer metres per pixel is widened about its
/// centre until both axes have max(span_x / w_px, span_y / h_px).
pub fn equal_axes(
    x: (f64, f64),
    y: (f64, f64),
    w_px: u32,
    h_px: u32,
    pad: f64,
    min_span: f64,
) -> (Range<f64>, Range<f64>) {
    let (w, h) = (w_px.max(1) as f64, h_px.max(1) as f64);
    let span = (x.1 - x.0).max(y.1 - y.0).max(min_span);
    let p = pad * span;
    let sx = (x.1 - x.0 + 2.0 * p).max(min_span);
    let sy = (y.1 - y.0 + 2.0 * p).max(min_span);
    let m_per_px = (sx / w).max(sy / h);
    let (cx, cy) = (0.5 * (x.0 + x.1), 0.5 * (y.0 + y.1));
    let (hx, hy) = (0.5 * m_per_px * w, 0.5 * m_per_px * h);
    (cx - hx..cx + hx, cy - hy..cy + hy)
}

/// `(min, max)` of the finite values, or None if there are none.
pub fn finite_bounds(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for v in values.into_iter().filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    (lo <= hi).then_some((lo, hi))
}

/// A value range padded by `pad` × span on both sides; a degenerate range
/// becomes ± `min_half` about its value.
pub fn padded(b: (f64, f64), pad: f64, min_half: f64) -> Range<f64> {
    let span = b.1 - b.0;
    if span < 2.0 * min_half {
        let c = 0.5 * (b.0 + b.1);
        let half = (0.5 * span).max(min_half) * (1.0 + pad);
        return c - half..c + half;
    }
    b.0 - pad * span..b.1 + pad * span
}

/// The `p`-quantile (0 ≤ p ≤ 1) of ascending `sorted` values, linearly
/// interpolated between order statistics at rank h = (n − 1)·p (the
/// definition SPEC section 5 uses for CEP50/CEP95). None when empty.
pub fn percentile_sorted(sorted: &[f64], p: f64) -> Option<f64> {
    let n = sorted.len();
    if n == 0 {
        return None;
    }
    let h = (n - 1) as f64 * p.clamp(0.0, 1.0);
    let i = h.floor() as usize;
    let f = h - i as f64;
    let a = sorted[i];
    let b = sorted[(i + 1).min(n - 1)];
    Some(a + f * (b - a))
}

/// Sorted copy of the finite values.
pub fn sorted_finite(values: impl IntoIterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    v
}

/// GPS outages: the gaps `(t_start, t_end)` between consecutive fixes, by
/// the one gap rule of every stream ([`crate::stats::gaps`]).
pub fn outages(times: &[f64]) -> Vec<(f64, f64)> {
    crate::stats::gaps(times)
        .into_iter()
        .map(|(t0, len)| (t0, t0 + len))
        .collect()
}

/// How times are shown on an axis: relative to the log's start, so that
/// the axes start at 0 whatever the device clock reads (a comma2k19 log
/// starts at 46408 s of its boot clock).
#[derive(Debug, Clone, PartialEq)]
pub struct TimeAxis {
    /// Subtracted from every time: the log's start, s.
    pub offset: f64,
    /// Axis label, with the unit (and the start on the log's clock).
    pub label: String,
}

impl TimeAxis {
    /// Times shown as t − `t0` (`t0` the log's start on its clock, s).
    pub fn new(t0: f64) -> Self {
        let label = if t0 == 0.0 {
            "Time since the log's start (s)".into()
        } else {
            format!("Time since the log's start (s; start = {t0:.3} s on the log's clock)")
        };
        TimeAxis { offset: t0, label }
    }

    /// The shown value of time `t`.
    pub fn at(&self, t: f64) -> f64 {
        t - self.offset
    }
}

/// Linear interpolation of `(t, v)` samples (ascending t) at time `t`; None
/// outside their span (no extrapolation).
pub fn interp(ts: &[f64], vs: &[f64], t: f64) -> Option<f64> {
    let n = ts.len();
    if n == 0 || t < ts[0] || t > ts[n - 1] {
        return None;
    }
    let i = ts.partition_point(|x| *x <= t);
    if i == 0 {
        return Some(vs[0]);
    }
    if i >= n {
        return Some(vs[n - 1]);
    }
    let (t0, t1) = (ts[i - 1], ts[i]);
    if t1 <= t0 {
        return Some(vs[i - 1]);
    }
    let f = (t - t0) / (t1 - t0);
    Some(vs[i - 1] + f * (vs[i] - vs[i - 1]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_axes_widens_the_narrow_axis() {
        // 100 m × 10 m in 200 × 100 px: x needs 0.5 m/px, y 0.1 m/px → 0.5
        // m/px on both; y becomes 50 m wide about its centre 5 m.
        let (x, y) = equal_axes((0.0, 100.0), (0.0, 10.0), 200, 100, 0.0, 1.0);
        assert!((x.start - 0.0).abs() < 1e-12 && (x.end - 100.0).abs() < 1e-12);
        assert!((y.start + 20.0).abs() < 1e-12 && (y.end - 30.0).abs() < 1e-12);
    }

    #[test]
    fn equal_axes_with_padding_and_tall_data() {
        // x [0, 10], y [0, 100], pad 10 % of 100 = 10 m per side → x span
        // 30, y span 120; in 300 × 300 px: 0.4 m/px → both 120 m wide.
        let (x, y) = equal_axes((0.0, 10.0), (0.0, 100.0), 300, 300, 0.1, 1.0);
        assert!((x.start + 55.0).abs() < 1e-12 && (x.end - 65.0).abs() < 1e-12);
        assert!((y.start + 10.0).abs() < 1e-12 && (y.end - 110.0).abs() < 1e-12);
        let mx = (x.end - x.start) / 300.0;
        let my = (y.end - y.start) / 300.0;
        assert!((mx - my).abs() < 1e-12);
    }

    #[test]
    fn equal_axes_degenerate_point() {
        let (x, y) = equal_axes((5.0, 5.0), (2.0, 2.0), 100, 50, 0.0, 4.0);
        // 4 m / 100 px vs 4 m / 50 px → 0.08 m/px: x 8 m, y 4 m wide.
        assert!((x.end - x.start - 8.0).abs() < 1e-12);
        assert!((y.end - y.start - 4.0).abs() < 1e-12);
        assert!((x.start + x.end - 10.0).abs() < 1e-12);
    }

    #[test]
    fn percentile_interpolates_order_statistics() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(percentile_sorted(&v, 0.5), Some(3.0));
        // h = 4 · 0.95 = 3.8 → 4 + 0.8 · 1 = 4.8
        assert!((percentile_sorted(&v, 0.95).unwrap() - 4.8).abs() < 1e-12);
        assert_eq!(percentile_sorted(&[], 0.5), None);
        assert_eq!(percentile_sorted(&[7.0], 0.95), Some(7.0));
    }

    #[test]
    fn outages_follow_the_gap_rule() {
        // 4 Hz fixes (median 0.25 s: gaps are over 2.5 s) with one 3 s gap
        // and one 2 s gap (not an outage).
        let mut t: Vec<f64> = (0..8).map(|i| i as f64 * 0.25).collect();
        t.push(4.75); // gap 3.0 s after 1.75
        t.push(5.0);
        t.push(7.0); // gap 2.0 s: not an outage
        t.extend((1..8).map(|i| 7.0 + i as f64 * 0.25));
        assert_eq!(outages(&t), vec![(1.75, 4.75)]);
        assert!(outages(&[0.0, 1.0]).is_empty());
    }

    #[test]
    fn interp_no_extrapolation() {
        let t = [0.0, 1.0, 2.0];
        let v = [0.0, 10.0, 30.0];
        assert_eq!(interp(&t, &v, 0.5), Some(5.0));
        assert_eq!(interp(&t, &v, 1.5), Some(20.0));
        assert_eq!(interp(&t, &v, 2.0), Some(30.0));
        assert_eq!(interp(&t, &v, 2.1), None);
        assert_eq!(interp(&t, &v, -0.1), None);
    }

    #[test]
    fn time_axis_starts_at_the_log_start() {
        let a = TimeAxis::new(46408.5);
        assert_eq!(a.at(46408.5), 0.0);
        assert_eq!(a.at(46410.5), 2.0);
        assert!(a.label.contains("46408.500"));
        assert_eq!(TimeAxis::new(1.5e9).at(1.5e9 + 3.0), 3.0);
    }
}
