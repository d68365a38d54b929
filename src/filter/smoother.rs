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
//! [`GainStep`] forms G_k (from two triangular solves with the Cholesky
//! factor of P_{k+1|k}) and A_k = P_k − G_k P_{k+1|k} G_kᵀ = P_k − G_k C_{k+1}ᵀ
//! (computed in the second form) in the forward pass, so that a step stores x_k, x_{k+1|k}, G_k and A_k (2N + 2N²
//! numbers) instead of the five blocks (2N + 3N²), and [`rts_smooth_gain`]
//! runs P_k^s = A_k + G_k P_{k+1}^s G_kᵀ. For the 7-state dynamics UKF that
//! is 896 instead of 1 288 bytes a step; the navigation KF uses it too.
use nalgebra::{SMatrix, SVector};

use crate::filter::linalg::{cholesky, finite, repair};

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
    /// (it is the factor [`GainStep::new`] would compute), one 7 × 7
    /// factorisation fewer per prediction.
    pub fn with_factor(
        x: &SVector<f64, N>,
        p: &SMatrix<f64, N, N>,
        x_pred: &SVector<f64, N>,
        p_pred: &SMatrix<f64, N, N>,
        p_pred_factor: Option<&SMatrix<f64, N, N>>,
        cross: &SMatrix<f64, N, N>,
    ) -> Self {
        match p_pred_factor.copied().or_else(|| cholesky(p_pred)) {
            Some(l) => {
                // G = C P⁻¹, as Gᵀ = P⁻¹ Cᵀ (P symmetric): two triangular
                // solves with the factor instead of forming P⁻¹ and a
                // product; and A = P − G P_{k+1|k} Gᵀ = P − G Cᵀ
                // (G P_{k+1|k} = C), one product instead of two.
                let g = nalgebra::linalg::Cholesky::pack_dirty(l)
                    .solve(&cross.transpose())
                    .transpose();
                GainStep {
                    x: *x,
                    x_pred: *x_pred,
                    g,
                    a: p - g * cross.transpose(),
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
        if finite(x.as_slice()) && finite(p.as_slice()) {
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

    /// The gain step of a linear model x_{k+1} = F x_k + w against the
    /// textbook formulas with an explicit inverse: C = P Fᵀ,
    /// P_{k+1|k} = F P Fᵀ + Q, G = C P_{k+1|k}⁻¹, A = P − G P_{k+1|k} Gᵀ.
    #[test]
    fn gain_step_equals_the_explicit_inverse_formulas() {
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut rnd = || crate::filter::linalg::test_uniform(&mut seed);
        for _ in 0..50 {
            let b = SMatrix::<f64, 7, 7>::from_fn(|_, _| rnd());
            let p = b * b.transpose() + SMatrix::identity() * 0.1;
            let f = SMatrix::<f64, 7, 7>::identity() + SMatrix::from_fn(|_, _| 0.1 * rnd());
            let q = SMatrix::<f64, 7, 7>::identity() * 0.01;
            let (c, pp) = (p * f.transpose(), f * p * f.transpose() + q);
            let x = SVector::<f64, 7>::from_fn(|_, _| rnd());
            let step = GainStep::new(&x, &p, &(f * x), &pp, &c);
            let g = c * pp.try_inverse().unwrap_or_default();
            let a = p - g * pp * g.transpose();
            assert!(
                (step.g - g).norm() < 1e-12 * g.norm().max(1.0),
                "{}",
                step.g - g
            );
            assert!((step.a - a).norm() < 1e-12 * p.norm(), "{}", step.a - a);
        }
    }
}
