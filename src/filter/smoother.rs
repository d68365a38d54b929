//! Rauch–Tung–Striebel backward passes.
//!
//! One routine serves both the linear KF and the UKF: the unscented RTS
//! smoother (Särkkä 2008) has the same form as the linear one once the
//! forward pass stores, per step k, the filtered (x_k, P_k), the predicted
//! (x_{k+1|k}, P_{k+1|k}) and the cross-covariance C_{k+1} = Cov(x_k, x_{k+1}|k)
//! (for the linear KF, C = P_k Fᵀ):
//!   G_k = C_{k+1} P_{k+1|k}⁻¹,
//!   x_k^s = x_k + G_k (x_{k+1}^s ⊖ x_{k+1|k}),
//!   P_k^s = P_k + G_k (P_{k+1}^s − P_{k+1|k}) G_kᵀ.
use nalgebra::{SMatrix, SVector};

use crate::filter::linalg::{repair, spd_inverse};

/// One forward step as the smoother needs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmootherStep<const N: usize> {
    /// Filtered x_k (after the updates at step k).
    pub x: SVector<f64, N>,
    /// Filtered P_k.
    pub p: SMatrix<f64, N, N>,
    /// Predicted x_{k+1|k} (the prediction from step k to k+1).
    pub x_pred: SVector<f64, N>,
    /// Predicted P_{k+1|k}.
    pub p_pred: SMatrix<f64, N, N>,
    /// Cross-covariance C_{k+1}.
    pub cross: SMatrix<f64, N, N>,
}

/// Runs the backward pass in place: on return `steps[k].x`, `steps[k].p`
/// hold the smoothed estimates. `residual(a, b)` is the state difference a ⊖ b,
/// `add(x, d)` is x ⊕ d. The last step's prediction fields are unused.
pub fn rts_smooth<const N: usize>(
    steps: &mut [SmootherStep<N>],
    residual: impl Fn(&SVector<f64, N>, &SVector<f64, N>) -> SVector<f64, N>,
    add: impl Fn(&SVector<f64, N>, &SVector<f64, N>) -> SVector<f64, N>,
) {
    if steps.len() < 2 {
        return;
    }
    for k in (0..steps.len() - 1).rev() {
        let next_x = steps[k + 1].x;
        let next_p = steps[k + 1].p;
        let s = &mut steps[k];
        let Some(pinv) = spd_inverse(&s.p_pred) else {
            continue; // keep the filtered estimate at a degenerate step
        };
        let g = s.cross * pinv;
        let x = add(&s.x, &(g * residual(&next_x, &s.x_pred)));
        let mut p = s.p + g * (next_p - s.p_pred) * g.transpose();
        repair(&mut p);
        if x.iter().all(|v| v.is_finite()) && p.iter().all(|v| v.is_finite()) {
            s.x = x;
            s.p = p;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix1, Vector1};

    /// A random walk observed twice: the smoothed estimate at the first epoch
    /// uses both measurements. Closed form: x₀ ~ N(0, 1), x₁ = x₀ + w, w ~ N(0, q);
    /// z₀ = x₀ + v, z₁ = x₁ + v, v ~ N(0, r). With q = 1, r = 1, z₀ = 1, z₁ = 3:
    /// filtered x₀ = 0.5, P₀ = 0.5; predicted x₁ = 0.5, P = 1.5; filtered
    /// x₁ = 0.5 + 0.6·2.5 = 2.0, P₁ = 0.6; G = 0.5/1.5 = 1/3;
    /// smoothed x₀ = 0.5 + (2.0 − 0.5)/3 = 1.0, P₀ˢ = 0.5 + (0.6 − 1.5)/9 = 0.4.
    #[test]
    fn two_step_random_walk_by_hand() {
        let mut steps = vec![
            SmootherStep {
                x: Vector1::new(0.5),
                p: Matrix1::new(0.5),
                x_pred: Vector1::new(0.5),
                p_pred: Matrix1::new(1.5),
                cross: Matrix1::new(0.5),
            },
            SmootherStep {
                x: Vector1::new(2.0),
                p: Matrix1::new(0.6),
                x_pred: Vector1::zeros(),
                p_pred: Matrix1::identity(),
                cross: Matrix1::zeros(),
            },
        ];
        rts_smooth(&mut steps, |a, b| a - b, |a, b| a + b);
        assert!((steps[0].x[0] - 1.0).abs() < 1e-12);
        assert!((steps[0].p[(0, 0)] - 0.4).abs() < 1e-12);
    }
}
