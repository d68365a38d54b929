//! Horizontal errors for the figures: a trajectory against a reference, in
//! the reference's Local frame (SPEC section 5), and the summary numbers the
//! figures annotate (CEP50, CEP95, bias).
//!
//! Errors are taken at the reference's timestamps with the trajectory
//! linearly interpolated (no extrapolation past its ends), measured from the
//! reference without alignment. Raw GPS fixes are compared the other way
//! round (the reference interpolated at each fix's time), so that each dot
//! of the figures is one real fix.
use crate::geo::{Enu, LocalFrame};
use crate::log::{GpsFix, RefSample};
use crate::plot::scale::{interp, percentile_sorted, sorted_finite};

/// One horizontal error, reference Local frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorSample {
    /// Time, s.
    pub t: f64,
    /// x error (trajectory − reference), m.
    pub ex: f64,
    /// y error, m.
    pub ey: f64,
}

impl ErrorSample {
    /// Horizontal error √(ex² + ey²), m.
    pub fn norm(&self) -> f64 {
        self.ex.hypot(self.ey)
    }
}

/// Summary of a set of horizontal errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorStats {
    /// Number of errors.
    pub n: usize,
    /// 50th percentile of the horizontal error, m.
    pub cep50: f64,
    /// 95th percentile, m.
    pub cep95: f64,
    /// Mean x error (bias), m.
    pub mean_x: f64,
    /// Mean y error (bias), m.
    pub mean_y: f64,
    /// Largest horizontal error, m.
    pub max: f64,
}

impl ErrorStats {
    /// Statistics of `errors`; None when empty.
    pub fn of(errors: &[ErrorSample]) -> Option<Self> {
        if errors.is_empty() {
            return None;
        }
        let sorted = sorted_finite(errors.iter().map(ErrorSample::norm));
        let n = errors.len();
        Some(ErrorStats {
            n,
            cep50: percentile_sorted(&sorted, 0.5)?,
            cep95: percentile_sorted(&sorted, 0.95)?,
            mean_x: errors.iter().map(|e| e.ex).sum::<f64>() / n as f64,
            mean_y: errors.iter().map(|e| e.ey).sum::<f64>() / n as f64,
            max: sorted.last().copied()?,
        })
    }
}

/// The reference's Local frame: origin at its first point, x along its
/// initial direction of travel (eq. 3.3 with the initial heading): the first
/// sample's `yaw` when it has one, else the direction to the first later
/// point at least 1 m away. None for an empty reference.
pub fn reference_frame(truth: &[RefSample]) -> Option<LocalFrame> {
    let first = truth.first()?;
    let enu = Enu::new(first.lat, first.lon, first.alt.unwrap_or(0.0));
    let heading = match first.yaw {
        Some(yaw_deg) => yaw_deg.to_radians(),
        None => truth
            .iter()
            .map(|r| enu.to_enu(r.lat, r.lon, enu.h0))
            .find(|p| p[0].hypot(p[1]) >= 1.0)
            .map(|p| p[1].atan2(p[0]))
            .unwrap_or(0.0),
    };
    Some(LocalFrame::new(
        first.lat,
        first.lon,
        first.alt.unwrap_or(0.0),
        heading,
    ))
}

/// Errors of a trajectory given as `(t, lat, lon)` (ascending t) at the
/// reference's times within the trajectory's span.
pub fn trajectory_errors(
    traj: &[(f64, f64, f64)],
    truth: &[RefSample],
    frame: &LocalFrame,
) -> Vec<ErrorSample> {
    let ts: Vec<f64> = traj.iter().map(|p| p.0).collect();
    let (xs, ys): (Vec<f64>, Vec<f64>) = traj.iter().map(|p| frame.to_local(p.1, p.2)).unzip();
    truth
        .iter()
        .filter_map(|r| {
            let x = interp(&ts, &xs, r.t)?;
            let y = interp(&ts, &ys, r.t)?;
            let (rx, ry) = frame.to_local(r.lat, r.lon);
            Some(ErrorSample {
                t: r.t,
                ex: x - rx,
                ey: y - ry,
            })
        })
        .collect()
}

/// Errors of raw GPS fixes, the reference interpolated at each fix's time
/// (fixes outside the reference's span are left out).
pub fn fix_errors(gps: &[GpsFix], truth: &[RefSample], frame: &LocalFrame) -> Vec<ErrorSample> {
    let ts: Vec<f64> = truth.iter().map(|r| r.t).collect();
    let (xs, ys): (Vec<f64>, Vec<f64>) = truth.iter().map(|r| frame.to_local(r.lat, r.lon)).unzip();
    gps.iter()
        .filter_map(|g| {
            let rx = interp(&ts, &xs, g.t)?;
            let ry = interp(&ts, &ys, g.t)?;
            let (x, y) = frame.to_local(g.lat, g.lon);
            Some(ErrorSample {
                t: g.t,
                ex: x - rx,
                ey: y - ry,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(t: f64, lat: f64, lon: f64) -> RefSample {
        RefSample {
            t,
            lat,
            lon,
            alt: None,
            vx: None,
            vy: None,
            yaw: None,
            yaw_rate: None,
        }
    }

    #[test]
    fn stats_by_hand() {
        let e: Vec<ErrorSample> = [(3.0, 4.0), (0.0, 1.0), (-1.0, 0.0)]
            .iter()
            .enumerate()
            .map(|(i, (x, y))| ErrorSample {
                t: i as f64,
                ex: *x,
                ey: *y,
            })
            .collect();
        let s = ErrorStats::of(&e).unwrap();
        // norms 5, 1, 1 → sorted 1, 1, 5; median 1; p95 at h = 1.9 → 1 + 0.9·4
        assert_eq!(s.cep50, 1.0);
        assert!((s.cep95 - 4.6).abs() < 1e-12);
        assert!((s.mean_x - 2.0 / 3.0).abs() < 1e-12);
        assert!((s.mean_y - 5.0 / 3.0).abs() < 1e-12);
        assert_eq!(s.max, 5.0);
    }

    #[test]
    fn offset_trajectory_has_constant_error() {
        // Reference going north along a meridian; trajectory 1e-5° of
        // longitude east of it (≈ 0.56 m at 59.65°N, computed below from the
        // ellipsoid's prime-vertical radius).
        let lat0: f64 = 59.65;
        let truth: Vec<RefSample> = (0..20)
            .map(|i| r(i as f64, lat0 + i as f64 * 1e-5, 17.9))
            .collect();
        let traj: Vec<(f64, f64, f64)> = (0..20)
            .map(|i| (i as f64, lat0 + i as f64 * 1e-5, 17.9 + 1e-5))
            .collect();
        let f = reference_frame(&truth).unwrap();
        // Heading: north = +90° ENU; so the eastward offset is −y (to the right).
        assert!((f.heading0 - std::f64::consts::FRAC_PI_2).abs() < 1e-3);
        let e = trajectory_errors(&traj, &truth, &f);
        assert_eq!(e.len(), 20);
        // Prime-vertical radius N = a / √(1 − e² sin² φ); east metres = N cos φ Δλ.
        let a = 6_378_137.0;
        let e2 = crate::geo::WGS84_E2;
        let phi = lat0.to_radians();
        let n = a / (1.0 - e2 * phi.sin().powi(2)).sqrt();
        let east = n * phi.cos() * 1e-5_f64.to_radians();
        for s in &e {
            assert!((s.ey + east).abs() < 1e-3, "{s:?} vs {east}");
            assert!(s.ex.abs() < 1e-3);
        }
    }

    #[test]
    fn no_extrapolation_past_trajectory_ends() {
        let truth: Vec<RefSample> = (0..10)
            .map(|i| r(i as f64, 59.0 + i as f64 * 1e-5, 18.0))
            .collect();
        let traj = vec![(2.5, 59.0, 18.0), (5.5, 59.0001, 18.0)];
        let f = reference_frame(&truth).unwrap();
        let e = trajectory_errors(&traj, &truth, &f);
        let ts: Vec<f64> = e.iter().map(|s| s.t).collect();
        assert_eq!(ts, vec![3.0, 4.0, 5.0]);
    }
}
