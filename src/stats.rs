//! Statistics shared across the crate: the median, the one gap rule of a
//! stream's sample times, and χ² quantiles for the NIS consistency bands.
//!
//! The gap rule: a step between two consecutive samples is a gap when it is
//! longer than [`GAP_PERIODS`] median periods and than [`GAP_MIN_S`]. A
//! dropped sample or two is not a gap; a sensor that stops or a clock that
//! jumps is. `inspect`, the log checks' warning and the streamed `fuse`
//! pass use it (SPEC section "Gaps").
//!
//! A consistent Kalman filter's normalised innovation squared (NIS,
//! νᵀS⁻¹ν) of a k-dimensional measurement is χ²-distributed with k degrees
//! of freedom; the NIS figure and the report's table use the two-sided 95 %
//! interval [χ²ₖ(0.025), χ²ₖ(0.975)]. The quantiles come from `statrs`.
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// A step longer than this many median periods (and [`GAP_MIN_S`]) is a gap.
pub const GAP_PERIODS: f64 = 10.0;
/// The shortest step that is a gap, s.
pub const GAP_MIN_S: f64 = 0.1;

/// Median of `v` (the mean of the middle two for an even count; NaNs sort
/// last); None when empty. Reorders `v`.
pub fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let (n, mid) = (v.len(), v.len() / 2);
    let (below, m, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
    let upper = *m;
    if n % 2 == 1 {
        return Some(upper);
    }
    let lower = below.iter().copied().max_by(f64::total_cmp)?;
    Some(0.5 * (lower + upper))
}

/// The median step between consecutive sample times `t` (sorted, s); None
/// for fewer than two samples.
pub fn median_period(t: &[f64]) -> Option<f64> {
    median_step(t.iter().copied())
}

/// [`median_period`] of sample times given one at a time (a stream's
/// stamps read in place: only the steps are copied).
pub fn median_step(t: impl Iterator<Item = f64>) -> Option<f64> {
    let mut d = Vec::with_capacity(t.size_hint().0.saturating_sub(1));
    let mut previous = None;
    for x in t {
        if let Some(p) = previous {
            d.push(x - p);
        }
        previous = Some(x);
    }
    median(&mut d)
}

/// The shortest step that is a gap for a stream of median period `period`, s.
pub fn gap_limit(period: f64) -> f64 {
    (GAP_PERIODS * period).max(GAP_MIN_S)
}

/// The gaps of a stream of sorted sample times `t` (s): (start time, length),
/// both s, in time order.
pub fn gaps(t: &[f64]) -> Vec<(f64, f64)> {
    gaps_of(t.iter().copied())
}

/// [`gaps`] of sample times given one at a time (read twice: for the
/// median step, then for the gaps).
pub fn gaps_of(t: impl Iterator<Item = f64> + Clone) -> Vec<(f64, f64)> {
    match median_step(t.clone()) {
        Some(period) => gaps_at(t, period),
        None => Vec::new(),
    }
}

/// [`gaps_of`] of a stream whose median period, `period` (s), is known.
pub fn gaps_at(t: impl Iterator<Item = f64>, period: f64) -> Vec<(f64, f64)> {
    let limit = gap_limit(period);
    let mut out = Vec::new();
    let mut previous: Option<f64> = None;
    for x in t {
        if let Some(p) = previous {
            if x - p > limit {
                out.push((p, x - p));
            }
        }
        previous = Some(x);
    }
    out
}

/// Quantile of the χ² distribution: the x with CDF(x) = `p`, for 0 < p < 1
/// and dof > 0 (NaN outside that domain).
pub fn chi2_quantile(p: f64, dof: f64) -> f64 {
    if !(p > 0.0 && p < 1.0 && dof > 0.0 && dof.is_finite()) {
        return f64::NAN;
    }
    let Ok(d) = ChiSquared::new(dof) else {
        return f64::NAN;
    };
    let x = d.inverse_cdf(p);
    if x.is_finite() {
        return x;
    }
    // statrs' inverse gives NaN in the lower tail at small dof (χ²₁ at
    // p = 0.025); its CDF is fine there, so bisect on it.
    let (mut lo, mut hi) = (0.0_f64, dof + 40.0 * (2.0 * dof).sqrt() + 40.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if d.cdf(mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The two-sided 95 % interval of a single χ²ₖ draw: (χ²ₖ(0.025), χ²ₖ(0.975)).
pub fn chi2_band95(dof: f64) -> (f64, f64) {
    (chi2_quantile(0.025, dof), chi2_quantile(0.975, dof))
}

/// Time stamps of one stream seen one at a time: count, span, the exact
/// median step (a count per distinct step, so the same value as sorting
/// them all) and the steps longer than [`GAP_MIN_S`]
/// (candidate gaps).
#[derive(Default)]
pub struct StampStats {
    pub n: usize,
    pub first: Option<f64>,
    pub last: f64,
    /// Step (its f64 bits: steps are ≥ 0, so the bits sort as the values) → count.
    pub steps: std::collections::BTreeMap<u64, u64>,
    /// (start, length) of the steps longer than GAP_MIN_S, s.
    pub long: Vec<(f64, f64)>,
}

impl StampStats {
    pub fn push(&mut self, t: f64) {
        if self.first.is_some() {
            let d = t - self.last;
            *self.steps.entry(d.to_bits()).or_insert(0) += 1;
            if d > GAP_MIN_S {
                self.long.push((self.last, d));
            }
        } else {
            self.first = Some(t);
        }
        self.last = t;
        self.n += 1;
    }

    /// The k-th smallest step (0-based).
    pub fn nth(&self, k: u64) -> f64 {
        let mut seen = 0;
        for (&bits, &c) in &self.steps {
            seen += c;
            if seen > k {
                return f64::from_bits(bits);
            }
        }
        0.0
    }

    /// As [`crate::stats::median_period`]: the median step (the mean of the
    /// middle two for an even count of steps).
    pub fn median_period(&self) -> Option<f64> {
        let m = self.n.checked_sub(1).filter(|&m| m > 0)? as u64;
        Some(if m % 2 == 1 {
            self.nth(m / 2)
        } else {
            0.5 * (self.nth(m / 2 - 1) + self.nth(m / 2))
        })
    }

    /// As [`crate::log::Log::rate_hz`].
    pub fn rate_hz(&self) -> Option<f64> {
        self.median_period().filter(|m| *m > 0.0).map(|m| 1.0 / m)
    }

    /// The gap warning of `finish_log` for this stream (same text).
    pub fn gap_warning(&self, name: &str) -> Option<String> {
        let period = self.median_period()?;
        let limit = gap_limit(period);
        let g: Vec<(f64, f64)> = self
            .long
            .iter()
            .copied()
            .filter(|(_, d)| *d > limit)
            .collect();
        crate::io::checks::gap_message(name, &g, period)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chi2_lower_tail_at_one_degree_of_freedom() {
        // χ²₁ quantile p = (Φ⁻¹((1 + p) / 2))²: Φ⁻¹(0.5125) = 0.031337982,
        // squared 0.000982069 (tables: χ²₁,0.025 = 0.000982).
        let (lo, hi) = chi2_band95(1.0);
        assert!((lo - 0.000_982_069).abs() < 1e-8, "{lo}");
        assert!((hi - 5.023_886).abs() < 1e-5, "{hi}");
        // And for 2 dof the closed form −2 ln(1 − p).
        let (lo, hi) = chi2_band95(2.0);
        assert!((lo - (-2.0 * 0.975_f64.ln())).abs() < 1e-9, "{lo}");
        assert!((hi - (-2.0 * 0.025_f64.ln())).abs() < 1e-8, "{hi}");
    }

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(&mut []), None);
        assert_eq!(median(&mut [3.0]), Some(3.0));
        assert_eq!(median(&mut [5.0, 1.0, 3.0]), Some(3.0));
        // Middle two of 1, 2, 4, 10 are 2 and 4.
        assert_eq!(median(&mut [10.0, 4.0, 1.0, 2.0]), Some(3.0));
    }

    #[test]
    fn gap_rule() {
        // Steps of 0.125 s (exact in binary) ×10, then 1.25 s (= 10 periods:
        // not a gap), then 1.375 s (a gap), then 0.125 s ×5.
        let mut steps = vec![0.125; 10];
        steps.extend([1.25, 1.375]);
        steps.extend([0.125; 5]);
        let mut t = vec![0.0];
        for d in steps {
            t.push(t.last().unwrap() + d);
        }
        assert_eq!(gaps(&t), vec![(2.5, 1.375)]);
        // A fast stream: 10 periods of 1 ms is below the 0.1 s floor.
        assert_eq!(gap_limit(0.001), GAP_MIN_S);
        let fast: Vec<f64> = [0.0, 0.001, 0.002, 0.05, 0.051, 0.052].into();
        assert!(gaps(&fast).is_empty());
    }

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
