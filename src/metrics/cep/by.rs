//! Accuracy per part of a track: per window of N seconds from the track's
//! start (`cep --by N`) or per GPS outage and the stretches of fixes between
//! (`cep --by outage`), SPEC section 5.
//!
//! Why: one CEP over a drive hides where it was made; the error during a
//! 20-s outage of the fixes (dead reckoning, eq. 3.5–3.7) and the error
//! while the fixes come in are different figures of merit.
//!
//! The per-epoch errors are [`super::evaluate`]'s, unchanged (same frame,
//! same gap rule, same time shift); this module only groups them by the
//! reference time of their epoch and summarises each group as the module
//! doc of [`super`] defines the whole: CEP50/CEP95 percentiles of |e|,
//! DRMS, eq. 2.37, max, along/cross-track RMS.
use serde::Serialize;

use super::{cep_eq237, percentile_sorted, EpochError};

/// What a segment is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SegmentKind {
    /// A window of `--by N` seconds.
    Window,
    /// A stretch where the GPS fixes come at their usual rate.
    Fixes,
    /// A gap of the fixes (SPEC section 1's gap rule), its ends excluded.
    Outage,
}

/// The statistics of one segment (SPEC section 5, `segments`); lengths in
/// metres, times in seconds on the reference's clock. The statistics are
/// null when no epoch falls in the segment (`n` = 0).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Segment {
    pub kind: SegmentKind,
    /// Start of the segment, s.
    pub t0_s: f64,
    /// End of the segment, s.
    pub t1_s: f64,
    /// Epochs scored in the segment.
    pub n: usize,
    /// Median horizontal error, m.
    pub cep50_m: Option<f64>,
    /// 95th percentile of the horizontal error, m.
    pub cep95_m: Option<f64>,
    /// DRMS, m.
    pub rms_m: Option<f64>,
    /// Eq. 2.37 over the segment's epochs, m.
    pub cep_m: Option<f64>,
    /// Largest horizontal error, m.
    pub max_m: Option<f64>,
    /// RMS of the along-track error, m.
    pub along_rms_m: Option<f64>,
    /// RMS of the cross-track error, m.
    pub cross_rms_m: Option<f64>,
}

impl Segment {
    fn of(kind: SegmentKind, t0_s: f64, t1_s: f64, e: &[&EpochError]) -> Segment {
        let n = e.len();
        let nf = n as f64;
        let ms = |f: fn(&EpochError) -> f64| e.iter().map(|x| f(x).powi(2)).sum::<f64>() / nf;
        let mut h: Vec<f64> = e.iter().map(|x| x.h).collect();
        h.sort_by(f64::total_cmp);
        let some = |v: f64| (n > 0).then_some(v);
        let (sx, sy) = (ms(|x| x.ex).sqrt(), ms(|x| x.ey).sqrt());
        Segment {
            kind,
            t0_s,
            t1_s,
            n,
            cep50_m: some(percentile_sorted(&h, 0.50)),
            cep95_m: some(percentile_sorted(&h, 0.95)),
            rms_m: some(sx.hypot(sy)),
            cep_m: some(cep_eq237(sx, sy)),
            max_m: h.last().copied(),
            along_rms_m: some(ms(|x| x.along).sqrt()),
            cross_rms_m: some(ms(|x| x.cross).sqrt()),
        }
    }
}

/// Windows of `width` seconds from `start`, the track's first time on the
/// reference's clock, to `end`, its last: window k is [start + k·width,
/// start + (k + 1)·width), the last one closed and cut at `end`. An epoch
/// belongs to the window its reference time falls in. Every window is
/// listed, also one without epochs (e.g. inside an outage of raw fixes).
///
/// `width` must be positive and finite (the command line checks it).
pub fn by_window(errors: &[EpochError], start: f64, end: f64, width: f64) -> Vec<Segment> {
    let count = (((end - start) / width).ceil().max(1.0)) as usize;
    let mut groups: Vec<Vec<&EpochError>> = vec![Vec::new(); count];
    for e in errors {
        let k = ((e.t - start) / width).floor();
        if k >= 0.0 && e.t <= end {
            groups[(k as usize).min(count - 1)].push(e);
        }
    }
    groups
        .iter()
        .enumerate()
        .map(|(k, g)| {
            let t0 = start + k as f64 * width;
            let t1 = (start + (k + 1) as f64 * width).min(end);
            Segment::of(SegmentKind::Window, t0, t1, g)
        })
        .collect()
}

/// The outages `outages` ((start, length) of each gap of the fixes, s, on
/// the reference's clock, in time order, as [`crate::stats::gaps`] gives
/// them) and the stretches of fixes around them, over the track's span
/// [`start`, `end`]: stretches of fixes and outages alternate, first and
/// last a stretch of fixes (of zero length when an outage touches an end or
/// another outage: it holds the one fix there). An outage (a, a + length)
/// is open: the fixes at its two ends belong to the stretches of fixes,
/// which are closed. Outages outside the span are left out; one across an
/// end is cut there.
pub fn by_outage(
    errors: &[EpochError],
    start: f64,
    end: f64,
    outages: &[(f64, f64)],
) -> Vec<Segment> {
    let mut bounds: Vec<(SegmentKind, f64, f64)> = Vec::new();
    let mut cursor = start;
    for &(a, len) in outages {
        let (a, b) = (a.max(start), (a + len).min(end));
        if b <= a || b <= cursor {
            continue;
        }
        bounds.push((SegmentKind::Fixes, cursor, a));
        bounds.push((SegmentKind::Outage, a, b));
        cursor = b;
    }
    bounds.push((SegmentKind::Fixes, cursor, end));
    let inside = |kind: SegmentKind, t0: f64, t1: f64, t: f64| match kind {
        SegmentKind::Outage => t > t0 && t < t1,
        _ => t >= t0 && t <= t1,
    };
    bounds
        .iter()
        .map(|&(kind, t0, t1)| {
            let g: Vec<&EpochError> = errors
                .iter()
                .filter(|e| inside(kind, t0, t1, e.t))
                .collect();
            Segment::of(kind, t0, t1, &g)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An error of `h` m along x at time `t`.
    fn err(t: f64, h: f64) -> EpochError {
        EpochError {
            t,
            ex: h,
            ey: 0.0,
            h,
            along: h,
            cross: 0.0,
            ref_x: 0.0,
            ref_y: 0.0,
            nees: None,
        }
    }

    #[test]
    fn windows_split_at_multiples_of_the_width() {
        // 1 m before t = 10, 2 m from 10 to 20, 3 m from 20 to the end 25.
        let e: Vec<EpochError> = (0..=25)
            .map(|i| err(i as f64, 1.0 + (i / 10) as f64))
            .collect();
        let s = by_window(&e, 0.0, 25.0, 10.0);
        assert_eq!(s.len(), 3);
        assert_eq!(s.iter().map(|x| x.n).collect::<Vec<_>>(), vec![10, 10, 6]);
        for (k, x) in s.iter().enumerate() {
            assert_eq!(x.cep50_m, Some(1.0 + k as f64));
            assert_eq!(x.max_m, Some(1.0 + k as f64));
        }
        assert_eq!((s[2].t0_s, s[2].t1_s), (20.0, 25.0));
    }

    #[test]
    fn outage_is_open_and_the_fixes_around_it_closed() {
        // Fixes to t = 10, an outage (10, 20), fixes again to 30.
        let e: Vec<EpochError> = (0..=30)
            .map(|i| err(i as f64, if i > 10 && i < 20 { 5.0 } else { 1.0 }))
            .collect();
        let s = by_outage(&e, 0.0, 30.0, &[(10.0, 10.0)]);
        let kinds: Vec<SegmentKind> = s.iter().map(|x| x.kind).collect();
        assert_eq!(
            kinds,
            vec![SegmentKind::Fixes, SegmentKind::Outage, SegmentKind::Fixes]
        );
        assert_eq!(s.iter().map(|x| x.n).collect::<Vec<_>>(), vec![11, 9, 11]);
        assert_eq!(s[1].rms_m, Some(5.0));
        assert_eq!(s[0].rms_m, Some(1.0));
    }

    #[test]
    fn no_outage_is_one_stretch_of_fixes_and_an_empty_window_has_no_statistics() {
        let e = vec![err(0.0, 1.0), err(1.0, 1.0)];
        let s = by_outage(&e, 0.0, 1.0, &[]);
        assert_eq!(s.len(), 1);
        assert_eq!(s[0].n, 2);
        let w = by_window(&e, 0.0, 30.0, 10.0);
        assert_eq!(w[1].n, 0);
        assert_eq!(w[1].cep50_m, None);
    }
}
