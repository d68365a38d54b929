//! Statistics shared by the figures and the report: χ² quantiles for the
//! NIS consistency bands.
//!
//! A consistent Kalman filter's normalised innovation squared (NIS,
//! νᵀS⁻¹ν) of a k-dimensional measurement is χ²-distributed with k degrees
//! of freedom; the NIS figure and the report's table use the two-sided 95 %
//! interval [χ²ₖ(0.025), χ²ₖ(0.975)]. The quantiles come from `statrs`.
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// Quantile of the χ² distribution: the x with CDF(x) = `p`, for 0 < p < 1
/// and dof > 0 (NaN outside that domain).
pub fn chi2_quantile(p: f64, dof: f64) -> f64 {
    if !(p > 0.0 && p < 1.0 && dof > 0.0 && dof.is_finite()) {
        return f64::NAN;
    }
    match ChiSquared::new(dof) {
        Ok(d) => d.inverse_cdf(p),
        Err(_) => f64::NAN,
    }
}

/// The two-sided 95 % interval of a single χ²ₖ draw: (χ²ₖ(0.025), χ²ₖ(0.975)).
pub fn chi2_band95(dof: f64) -> (f64, f64) {
    (chi2_quantile(0.025, dof), chi2_quantile(0.975, dof))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    /// Values from the NIST/SEMATECH e-Handbook table 1.3.6.7.4 (upper and
    /// lower critical values of the χ² distribution), given to 3–4 decimals.
    #[test]
    fn quantiles_match_published_table() {
        // (dof, p, value)
        let table = [
            (1.0, 0.95, 3.841),
            (2.0, 0.95, 5.991),
            (3.0, 0.95, 7.815),
            (4.0, 0.95, 9.488),
            (10.0, 0.95, 18.307),
            (1.0, 0.975, 5.024),
            (2.0, 0.975, 7.378),
            (3.0, 0.975, 9.348),
            (2.0, 0.025, 0.051),
            (3.0, 0.025, 0.216),
            (10.0, 0.025, 3.247),
            (1.0, 0.05, 0.004),
            (5.0, 0.99, 15.086),
        ];
        for (k, p, v) in table {
            let q = chi2_quantile(p, k);
            // The table rounds to 3 decimals.
            assert!((q - v).abs() <= 5.1e-4, "dof {k} p {p}: {q} vs {v}");
        }
    }

    #[test]
    fn dof2_equals_closed_form() {
        for p in [0.01, 0.025, 0.5, 0.95, 0.975, 0.999] {
            let closed = -2.0 * (1.0_f64 - p).ln();
            assert!(rel(chi2_quantile(p, 2.0), closed) < 1e-10, "p {p}");
        }
    }

    #[test]
    fn dof1_matches_normal_quantile() {
        // χ²₁(0.95) = z(0.975)² with z(0.975) = 1.959963985 (normal table).
        let z = 1.959_963_985_f64;
        assert!(rel(chi2_quantile(0.95, 1.0), z * z) < 1e-8);
    }

    #[test]
    fn bad_domain_is_nan() {
        assert!(chi2_quantile(0.0, 2.0).is_nan());
        assert!(chi2_quantile(1.0, 2.0).is_nan());
        assert!(chi2_quantile(0.5, 0.0).is_nan());
    }
}
