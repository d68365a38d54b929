//! The Rauch–Tung–Striebel backward pass.
//!
//! One routine serves both the linear KF and the UKF: the unscented RTS
//! smoother (Särkkä 2008) has the same form as the linear one once the
//! forward pass has, per step k, the filtered (x_k, P_k), the predicted
//! (x_{k+1|k}, P_{k+1|k}) and the cross-covariance C_{k+1} = Cov(x_k, x_{k+1}|k)
//! (for the linear KF, C = P_k Fᵀ):
//!   G_k = C_{k+1} P_{k+1|k}⁻¹,
//!   x_k^s = x_k + G_k (x_{k+1}^s ⊖ x_{k+1|k}),
//!   P_k^s = P_k + G_k (P_{k+1}^s − P_{k+1|k}) G_kᵀ.
//!
//! [`GainStep`] forms G_k and A_k = P_k − G_k P_{k+1|k} G_kᵀ in the forward
//! pass, so that a step stores x_k, x_{k+1|k}, G_k and A_k (2N + 2N²
//! numbers) instead of the five blocks (2N + 3N²), and [`rts_smooth_gain`]
//! runs P_k^s = A_k + G_k P_{k+1}^s G_kᵀ. For the 7-state dynamics UKF that
//! is 896 instead of 1 288 bytes a step; the navigation KF uses it too.
use nalgebra::{SMatrix, SVector};

use crate::filter::linalg::{repair, spd_inverse, spd_inverse_from_factor};

/// One forward step in gain form (see the module header).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainStep<const N: usize> {
    /// Filtered x_k; smoothed x_k^s after [`rts_smooth_gain`].
    pub x: SVector<f64, N>,
    /// Predicted x_{k+1|k}.
    pub x_pred: SVector<f64, N>,
    /// Smoother gain G_k = C_{k+1} P_{k+1|k}⁻¹.
    pub g: SMatrix<f64, N, N>,
    /// A_k = P_k − G_k P_{k+1|k} G_kᵀ; smoothed P_k^s after [`rts_smooth_gain`].
    pub a: SMatrix<f64, N, N>,
}

impl<const N: usize> GainStep<N> {
    /// The step from filtered (x, P), predicted (x_pred, P_pred) and the
    /// cross-covariance C. A degenerate P_pred (no inverse) gives G = 0, so
    /// the smoother keeps the filtered estimate there.
    pub fn new(
        x: &SVector<f64, N>,
        p: &SMatrix<f64, N, N>,
        x_pred: &SVector<f64, N>,
        p_pred: &SMatrix<f64, N, N>,
        cross: &SMatrix<f64, N, N>,
    ) -> Self {
        Self::with_factor(x, p, x_pred, p_pred, None, cross)
    }

    /// [`GainStep::new`] given the Cholesky factor of P_{k+1|k} when the
    /// filter has it (its covariance check computed it): the same numbers
    /// (P⁻¹ from that factor is what [`spd_inverse`] computes), one 7 × 7
    /// factorisation fewer per prediction.
    pub fn with_factor(
        x: &SVector<f64, N>,
        p: &SMatrix<f64, N, N>,
        x_pred: &SVector<f64, N>,
        p_pred: &SMatrix<f64, N, N>,
        p_pred_factor: Option<&SMatrix<f64, N, N>>,
        cross: &SMatrix<f64, N, N>,
    ) -> Self {
        let pinv = match p_pred_factor {
            Some(l) => Some(spd_inverse_from_factor(l)),
            None => spd_inverse(p_pred),
        };
        match pinv {
            Some(pinv) => {
                let g = cross * pinv;
                GainStep {
                    x: *x,
                    x_pred: *x_pred,
                    g,
                    a: p - g * p_pred * g.transpose(),
                }
            }
            None => Self::last(x, p),
        }
    }

    /// A step without a successor (the last one) or where the smoother must
    /// keep the filtered estimate: G = 0, A = P.
    pub fn last(x: &SVector<f64, N>, p: &SMatrix<f64, N, N>) -> Self {
        GainStep {
            x: *x,
            x_pred: *x,
            g: SMatrix::zeros(),
            a: *p,
        }
    }

    /// A step whose prediction was rejected (the state carried over
    /// unchanged: x_{k+1|k} = x_k, P_{k+1|k} = C = P_k): G = I, A = 0.
    pub fn carried(x: &SVector<f64, N>) -> Self {
        GainStep {
            x: *x,
            x_pred: *x,
            g: SMatrix::identity(),
            a: SMatrix::zeros(),
        }
    }
}

/// The backward pass over gain-form steps, in place: on return `steps[k].x`
/// and `steps[k].a` hold the smoothed x_k^s and P_k^s.
pub fn rts_smooth_gain<const N: usize>(
    steps: &mut [GainStep<N>],
    residual: impl Fn(&SVector<f64, N>, &SVector<f64, N>) -> SVector<f64, N>,
    add: impl Fn(&SVector<f64, N>, &SVector<f64, N>) -> SVector<f64, N>,
) {
    if steps.len() < 2 {
        return;
    }
    for k in (0..steps.len() - 1).rev() {
        let next_x = steps[k + 1].x;
        let next_p = steps[k + 1].a;
        let s = &mut steps[k];
        let x = add(&s.x, &(s.g * residual(&next_x, &s.x_pred)));
        let mut p = s.a + s.g * next_p * s.g.transpose();
        repair(&mut p);
        if x.iter().all(|v| v.is_finite()) && p.iter().all(|v| v.is_finite()) {
            s.x = x;
            s.a = p;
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
        let mut gain: Vec<GainStep<1>> = vec![
            GainStep::new(
                &Vector1::new(0.5),
                &Matrix1::new(0.5),
                &Vector1::new(0.5),
                &Matrix1::new(1.5),
                &Matrix1::new(0.5),
            ),
            GainStep::last(&Vector1::new(2.0), &Matrix1::new(0.6)),
        ];
        rts_smooth_gain(&mut gain, |a, b| a - b, |a, b| a + b);
        assert!((gain[0].x[0] - 1.0).abs() < 1e-12);
        assert!((gain[0].a[(0, 0)] - 0.4).abs() < 1e-12);
        assert!((gain[1].x[0] - 2.0).abs() < 1e-12);
    }
}
