//! Lateral tyre force models: linear (eq. 2.18) and Magic Formula (eq. 2.20).
//!
//! Sign convention: the slip angle α is the angle from the wheel's velocity
//! to the wheel's heading (α = δ − atan(v_y,wheel / v_x,wheel)), so a
//! positive α gives a positive (leftward) force.
use serde::{Deserialize, Serialize};

use crate::vehicle::MagicFormula;

/// Which lateral tyre model to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TyreModel {
    /// Fy = Cα α (eq. 2.18).
    #[default]
    Linear,
    /// Fy = D sin(C atan(Bα − E(Bα − atan Bα))), D = µ Fz, B = Cα / (C D) (eq. 2.20).
    MagicFormula,
}

impl TyreModel {
    /// Lateral force, N, for slip angle `alpha` (rad) on a tyre with cornering
    /// stiffness `c_alpha` (N/rad) under vertical load `fz` (N).
    #[inline]
    pub fn lateral_force(self, alpha: f64, c_alpha: f64, fz: f64, mf: &MagicFormula) -> f64 {
        match self {
            TyreModel::Linear => c_alpha * alpha,
            TyreModel::MagicFormula => magic_formula(alpha, c_alpha, fz, mf),
        }
    }

    /// ∂Fy/∂α at α = 0, N/rad: the cornering stiffness for both models.
    pub fn stiffness_at_zero(self, c_alpha: f64) -> f64 {
        c_alpha
    }
}

/// The Magic Formula of eq. 2.20, with B chosen so that dFy/dα(0) = Cα.
#[inline]
pub fn magic_formula(alpha: f64, c_alpha: f64, fz: f64, mf: &MagicFormula) -> f64 {
    let d = mf.mu * fz.max(0.0);
    if d <= 0.0 {
        return 0.0;
    }
    let b = c_alpha / (mf.c * d);
    let ba = b * alpha;
    d * (mf.c * (ba - mf.e * (ba - ba.atan())).atan()).sin()
}

#[cfg(test)]
mod tests {
    use super::*;

    const MF: MagicFormula = MagicFormula {
        c: 1.3,
        mu: 1.0,
        e: -0.5,
    };

    #[test]
    fn magic_formula_slope_at_zero_is_the_cornering_stiffness() {
        let h = 1e-7;
        let s = (magic_formula(h, 23_000.0, 1500.0, &MF)
            - magic_formula(-h, 23_000.0, 1500.0, &MF))
            / (2.0 * h);
        assert!((s - 23_000.0).abs() < 1e-3 * 23_000.0, "{s}");
    }

    #[test]
    fn magic_formula_peak_is_mu_fz() {
        // The peak of D sin(C atan(..)) is D when C > 1: scan for it.
        let peak = (0..2000)
            .map(|i| magic_formula(i as f64 * 1e-3, 23_000.0, 1500.0, &MF))
            .fold(0.0, f64::max);
        assert!((peak - 1500.0).abs() < 1.0, "{peak}");
    }

    #[test]
    fn linear_is_proportional() {
        assert_eq!(
            TyreModel::Linear.lateral_force(0.01, 23_000.0, 1.0, &MF),
            230.0
        );
    }
}
