//! Horizontal errors of raw GPS fixes for the figures, and the summary
//! numbers the figures annotate (CEP50, CEP95, bias).
//!
//! The estimate's errors come from [`crate::metrics::cep::evaluate`] (SPEC
//! section 5: at the reference's times, trajectory interpolated). Raw GPS
//! fixes are compared the other way round here, the reference interpolated
//! at each fix's time, so that each dot of the figures is one real fix; the
//! frame is the same reference Local frame.
use crate::geo::LocalFrame;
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
        RefSample::at(t, lat, lon)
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
    fn fix_errors_against_interpolated_reference() {
        // Reference going east 1 m/s from t = 0 to 10; fixes at t = 2.5 and
        // 7.5 placed 1 m north of where the reference is then → error (0, +1)
        // in a frame whose x is east; a fix at t = 11 is outside → dropped.
        let f = LocalFrame::new(59.65, 17.93, 0.0, 0.0);
        let truth: Vec<RefSample> = (0..=10)
            .map(|i| {
                let (lat, lon) = f.to_geodetic(i as f64, 0.0);
                r(i as f64, lat, lon)
            })
            .collect();
        let fix = |t: f64, x: f64, y: f64| {
            let (lat, lon) = f.to_geodetic(x, y);
            GpsFix {
                t,
                lat,
                lon,
                alt: None,
                course: None,
                speed: None,
                hacc: None,
            }
        };
        let gps = vec![fix(2.5, 2.5, 1.0), fix(7.5, 7.5, 1.0), fix(11.0, 11.0, 0.0)];
        let e = fix_errors(&gps, &truth, &f);
        assert_eq!(e.len(), 2);
        for s in &e {
            assert!(s.ex.abs() < 1e-6 && (s.ey - 1.0).abs() < 1e-6, "{s:?}");
        }
    }
}
