//! Sensor error models of the simulator (thesis section 2.4).
//!
//! All randomness comes from seeded ChaCha8 generators, one independent
//! stream per sensor ([`rng`]), so that changing one sensor's options leaves
//! the other sensors' noise unchanged and a seed reproduces a log bit for bit.
//!
//! - [`GaussMarkov`]: first-order Gauss–Markov process, the slowly varying
//!   GPS position bias of eq. 2.35 (ḃ = −b/τ + w), sampled exactly:
//!   b(k+1) = φ b(k) + σ √(1 − φ²) n, φ = e^(−Δt/τ), started in its
//!   stationary distribution N(0, σ²).
//! - [`GpsError`]: the horizontal GPS position error, per axis a
//!   Gauss–Markov part plus a white part. For a circular Gaussian error of
//!   per-axis σ the horizontal error is Rayleigh distributed with median
//!   σ √(2 ln 2) ≈ 1.1774 σ, so a CEP50 of c metres needs σ = c / 1.1774;
//!   `bias_share` of σ² goes to the Gauss–Markov part.
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// √(2 ln 2): median of a Rayleigh variable over its σ.
pub const RAYLEIGH_MEDIAN: f64 = 1.177_410_022_515_474_6;

/// Stream numbers of the generators.
pub mod streams {
    pub const IMU: u64 = 1;
    pub const WHEELS: u64 = 2;
    pub const STEERING: u64 = 3;
    pub const GPS: u64 = 4;
    pub const GPS_OUTLIERS: u64 = 5;
    pub const TRUTH: u64 = 6;
}

/// The generator of one stream under one seed.
pub fn rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream);
    r
}

/// One standard normal draw.
pub fn normal(r: &mut ChaCha8Rng) -> f64 {
    r.sample(StandardNormal)
}

/// A first-order Gauss–Markov process (eq. 2.35).
#[derive(Debug, Clone, PartialEq)]
pub struct GaussMarkov {
    /// Current value (unit of σ).
    pub value: f64,
    /// Stationary standard deviation σ.
    pub sigma: f64,
    /// Correlation time τ, s.
    pub tau_s: f64,
}

impl GaussMarkov {
    /// A process started in its stationary distribution.
    pub fn new(sigma: f64, tau_s: f64, r: &mut ChaCha8Rng) -> Self {
        GaussMarkov {
            value: sigma * normal(r),
            sigma,
            tau_s,
        }
    }

    /// Advances by `dt` seconds and returns the new value.
    pub fn step(&mut self, dt: f64, r: &mut ChaCha8Rng) -> f64 {
        let phi = if self.tau_s > 0.0 {
            (-dt / self.tau_s).exp()
        } else {
            0.0
        };
        self.value = phi * self.value + self.sigma * (1.0 - phi * phi).sqrt() * normal(r);
        self.value
    }
}

/// Horizontal (east, north) and vertical GPS position error.
#[derive(Debug, Clone, PartialEq)]
pub struct GpsError {
    bias: [GaussMarkov; 3],
    /// White part per horizontal axis, m (1 σ); vertical is 1.5×.
    white_m: f64,
}

impl GpsError {
    /// Error with horizontal CEP50 `cep50_m`, `bias_share` ∈ [0, 1] of the
    /// variance in a Gauss–Markov bias of correlation time `tau_s`.
    pub fn new(cep50_m: f64, bias_share: f64, tau_s: f64, r: &mut ChaCha8Rng) -> Self {
        let sigma = cep50_m.max(0.0) / RAYLEIGH_MEDIAN;
        let share = bias_share.clamp(0.0, 1.0);
        let sb = sigma * share.sqrt();
        let sw = sigma * (1.0 - share).sqrt();
        GpsError {
            bias: [
                GaussMarkov::new(sb, tau_s, r),
                GaussMarkov::new(sb, tau_s, r),
                GaussMarkov::new(1.5 * sb, tau_s, r),
            ],
            white_m: sw,
        }
    }

    /// Per-axis horizontal 1 σ, m.
    pub fn sigma_m(&self) -> f64 {
        (self.bias[0].sigma.powi(2) + self.white_m.powi(2)).sqrt()
    }

    /// Advances the bias by `dt` s and returns the error (east, north, up), m.
    pub fn next(&mut self, dt: f64, r: &mut ChaCha8Rng) -> [f64; 3] {
        let w = self.white_m;
        [
            self.bias[0].step(dt, r) + w * normal(r),
            self.bias[1].step(dt, r) + w * normal(r),
            self.bias[2].step(dt, r) + 1.5 * w * normal(r),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_markov_has_its_variance_and_correlation() {
        // Stationary variance σ², lag-one correlation e^(−Δt/τ).
        let mut r = rng(7, 99);
        let mut gm = GaussMarkov::new(2.0, 5.0, &mut r);
        let n = 400_000;
        let xs: Vec<f64> = (0..n).map(|_| gm.step(0.25, &mut r)).collect();
        let var = xs.iter().map(|x| x * x).sum::<f64>() / n as f64;
        let lag: f64 = xs.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / (n - 1) as f64;
        // Effective sample size ≈ n (1 − φ)/(1 + φ) ≈ 10 000 → 4 σ ≈ 6 %.
        assert!((var - 4.0).abs() < 0.06 * 4.0, "{var}");
        let phi = (-0.25f64 / 5.0).exp();
        assert!((lag / var - phi).abs() < 0.01, "{}", lag / var);
    }

    #[test]
    fn streams_differ_and_repeat() {
        let a: Vec<f64> = (0..5).map(|_| normal(&mut rng(1, 1))).collect();
        let mut r1 = rng(1, 1);
        let b: Vec<f64> = (0..5).map(|_| normal(&mut r1)).collect();
        let mut r2 = rng(1, 2);
        let c: Vec<f64> = (0..5).map(|_| normal(&mut r2)).collect();
        assert_eq!(a[0], b[0]);
        assert_ne!(b, c);
    }
}
