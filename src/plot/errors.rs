//! Horizontal errors of raw GPS fixes for the figures, and the summary
//! numbers the figures annotate (CEP50, CEP95, bias).
//!
//! The errors of the estimate and of the raw GPS fixes both come from
//! [`crate::metrics::cep`] (SPEC section 5: at the reference's epochs, the
//! track interpolated but never across its gaps), so that every figure's
//! number is the accuracy table's.
use crate::metrics::cep::Accuracy;
use crate::plot::scale::{percentile_sorted, sorted_finite};

/// One horizontal error, reference Local frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorSample {
    /// Time, s.
    pub t: f64,
    /// x error (trajectory − reference), m.
    pub ex: f64,
    /// y error, m.
    pub ey: f64,
    /// Along the reference's direction of travel, m (NaN where it has none).
    pub along: f64,
    /// Across it (left positive), m.
    pub cross: f64,
}

impl From<&crate::metrics::cep::EpochError> for ErrorSample {
    fn from(e: &crate::metrics::cep::EpochError) -> Self {
        ErrorSample {
            t: e.t,
            ex: e.ex,
            ey: e.ey,
            along: e.along,
            cross: e.cross,
        }
    }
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

impl From<&Accuracy> for ErrorStats {
    /// The numbers of a [`crate::metrics::cep`] accuracy.
    fn from(a: &Accuracy) -> Self {
        ErrorStats {
            n: a.n,
            cep50: a.cep50_m,
            cep95: a.cep95_m,
            mean_x: a.mean_x_m,
            mean_y: a.mean_y_m,
            max: a.max_m,
        }
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_by_hand() {
        let e: Vec<ErrorSample> = [(3.0, 4.0), (0.0, 1.0), (-1.0, 0.0)]
            .iter()
            .enumerate()
            .map(|(i, (x, y))| ErrorSample {
                t: i as f64,
                ex: *x,
                ey: *y,
                along: f64::NAN,
                cross: f64::NAN,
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
}
