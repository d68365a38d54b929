//! χ² distribution: CDF and quantiles, for the NIS consistency bands.
//!
//! A consistent Kalman filter's normalised innovation squared (NIS,
//! νᵀS⁻¹ν) of a k-dimensional measurement is χ²-distributed with k degrees
//! of freedom; the NIS figure draws the two-sided 95 % interval
//! [χ²ₖ(0.025), χ²ₖ(0.975)]. No statistics crate is needed for that: the CDF
//! is the regularised lower incomplete gamma function P(k/2, x/2), evaluated
//! here by its series and continued fraction (Numerical Recipes §6.2), and
//! the quantile is found by bisection on it.

/// ln Γ(x) for x > 0 (Lanczos approximation, g = 7, 9 terms; relative error < 1e-14).
pub fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Γ(x) Γ(1 − x) = π / sin(πx).
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + G + 0.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Regularised lower incomplete gamma function P(a, x) = γ(a, x) / Γ(a),
/// for a > 0, x ≥ 0.
pub fn gamma_p(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let ln_pre = a * x.ln() - x - ln_gamma(a);
    if x < a + 1.0 {
        // Series: P = e^{-x} x^a / Γ(a+1) · Σ x^n / ((a+1)…(a+n)).
        let mut ap = a;
        let mut sum = 1.0 / a;
        let mut del = sum;
        for _ in 0..1000 {
            ap += 1.0;
            del *= x / ap;
            sum += del;
            if del.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        (sum * ln_pre.exp()).clamp(0.0, 1.0)
    } else {
        // Continued fraction for Q = 1 − P (modified Lentz).
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..1000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-16 {
                break;
            }
        }
        (1.0 - ln_pre.exp() * h).clamp(0.0, 1.0)
    }
}

/// CDF of the χ² distribution with `dof` degrees of freedom at `x`.
pub fn chi2_cdf(x: f64, dof: f64) -> f64 {
    gamma_p(0.5 * dof, 0.5 * x)
}

/// Quantile of the χ² distribution: the x with CDF(x) = `p`, for 0 < p < 1
/// and dof > 0 (NaN outside that domain). Bisection to 1e-13 relative;
/// for dof = 2 it equals the closed form −2 ln(1 − p).
pub fn chi2_quantile(p: f64, dof: f64) -> f64 {
    if !(p > 0.0 && p < 1.0 && dof > 0.0 && dof.is_finite()) {
        return f64::NAN;
    }
    let mut lo = 0.0;
    let mut hi = dof.max(1.0);
    while chi2_cdf(hi, dof) < p {
        lo = hi;
        hi *= 2.0;
        if hi > 1e12 {
            return f64::NAN;
        }
    }
    for _ in 0..400 {
        let mid = 0.5 * (lo + hi);
        if chi2_cdf(mid, dof) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-13 * hi.max(1e-300) {
            break;
        }
    }
    0.5 * (lo + hi)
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
    fn ln_gamma_known_values() {
        // Γ(5) = 24, Γ(1/2) = √π, Γ(1) = 1.
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-12);
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-12);
        assert!(ln_gamma(1.0).abs() < 1e-12);
    }

    #[test]
    fn bad_domain_is_nan() {
        assert!(chi2_quantile(0.0, 2.0).is_nan());
        assert!(chi2_quantile(1.0, 2.0).is_nan());
        assert!(chi2_quantile(0.5, 0.0).is_nan());
    }
}
