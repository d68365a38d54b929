//! The linear Kalman filter (lecture notes; thesis section 2.3).
//!
//! x ← F x + B u, P ← F P Fᵀ + Q; update with z = H x + v, v ~ N(0, R),
//! in Joseph form so that P stays symmetric positive-definite.
use nalgebra::{SMatrix, SVector};

use crate::filter::linalg::{repair, spd_inverse};
use crate::filter::ukf::UpdateOutcome;

/// A linear Kalman filter with state x and covariance P.
#[derive(Debug, Clone, PartialEq)]
pub struct Kf<const N: usize> {
    /// State estimate x.
    pub x: SVector<f64, N>,
    /// State covariance P.
    pub p: SMatrix<f64, N, N>,
    /// Covariance repairs so far.
    pub repairs: u64,
}

impl<const N: usize> Kf<N> {
    pub fn new(x: SVector<f64, N>, p: SMatrix<f64, N, N>) -> Self {
        Kf { x, p, repairs: 0 }
    }

    /// x ← F x + u, P ← F P Fᵀ + Q (`u` is the already-multiplied input B u).
    pub fn predict(&mut self, f: &SMatrix<f64, N, N>, u: &SVector<f64, N>, q: &SMatrix<f64, N, N>) {
        self.x = f * self.x + u;
        self.p = f * self.p * f.transpose() + q;
        if repair(&mut self.p) {
            self.repairs += 1;
        }
    }

    /// Update with z = H x + v; skipped when NIS > `gate` (χ² units, M dof).
    pub fn update<const M: usize>(
        &mut self,
        z: &SVector<f64, M>,
        h: &SMatrix<f64, M, N>,
        r: &SMatrix<f64, M, M>,
        gate: Option<f64>,
    ) -> UpdateOutcome {
        let s = h * self.p * h.transpose() + r;
        let Some(s_inv) = spd_inverse(&s) else {
            return UpdateOutcome::FAILED;
        };
        let nu = z - h * self.x;
        let nis = (nu.transpose() * s_inv * nu)[0];
        let ln_det_s = crate::filter::ukf::ln_det_spd(&s);
        if !nis.is_finite() || gate.is_some_and(|g| nis > g) {
            return UpdateOutcome {
                nis,
                accepted: false,
                numerical_failure: !nis.is_finite(),
                ln_det_s,
            };
        }
        let k = self.p * h.transpose() * s_inv;
        self.x += k * nu;
        let i_kh = SMatrix::<f64, N, N>::identity() - k * h;
        self.p = i_kh * self.p * i_kh.transpose() + k * r * k.transpose();
        if repair(&mut self.p) {
            self.repairs += 1;
        }
        UpdateOutcome {
            nis,
            accepted: true,
            numerical_failure: false,
            ln_det_s,
        }
    }
}
