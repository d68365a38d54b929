//! The estimate checks ([`check_estimate`]): fitted values on their bounds,
//! rejected fixes, NIS/NEES and the track against its fixes.
use super::ESTIMATE_PREFIX;

use crate::config::Config;
use crate::geo::Enu;
use crate::log::{stream, GpsFix};

/// The fused track against the fixes, accumulated one fix at a time:
/// Σ d² (distance of each fix, rejected included, to the track at its
/// latency-corrected time), Σ 2 σ² of the fixes' own stated σ per axis (as
/// the navigation KF takes it, [`crate::estimator::nav::fix_sd`]) and the
/// time span of the fixes scored.
///
/// Why the fixes' σ alone: the track is estimated from these fixes, so for a
/// consistent filter the residual d = fix − track has covariance R − H P Hᵀ
/// (the fix's less the track's), never more than the fix's own R. A track
/// further from its fixes than their stated scatter is a disagreement of the
/// estimate with its own measurements, whatever the track's σ.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TrackFit {
    pub n: usize,
    pub sum_d2: f64,
    /// Σ 2 σ_fix², m² (the 2-D variance each fix states).
    pub sum_fix_d2: f64,
    /// Stamps of the first and last fix scored, s.
    pub span: Option<(f64, f64)>,
    /// Fixes scored whose σ came from their `hacc` (the rest from
    /// `gps.sigma_m`), for the warning to say which σ it used.
    pub n_hacc: usize,
}

impl TrackFit {
    /// One fix at time `t` (s) at distance² `d2` (m²) from the track, its
    /// stated 1-σ `sd_fix` per axis (m).
    pub fn push(&mut self, t: f64, d2: f64, sd_fix: f64) {
        if d2.is_finite() && sd_fix.is_finite() {
            self.n += 1;
            self.sum_d2 += d2;
            self.sum_fix_d2 += 2.0 * sd_fix * sd_fix;
            self.span = Some(self.span.map_or((t, t), |(a, _)| (a, t)));
        }
    }

    /// RMS distance, m, and the fixes' stated scatter √(mean 2 σ²), m.
    pub fn rms(&self) -> Option<(f64, f64)> {
        (self.n > 0).then(|| {
            let n = self.n as f64;
            ((self.sum_d2 / n).sqrt(), (self.sum_fix_d2 / n).sqrt())
        })
    }

    /// The factor on the stated scatter that a consistent track's RMS
    /// distance exceeds with probability 1 %: √(χ²ₖ(0.99) / k) with k = 2
    /// n_eff (two axes). The fixes' errors are correlated over the GPS bias's
    /// correlation time τ (`nav.gps_bias_tau_s`, when the bias is modelled),
    /// so a span T holds about n_eff = T / (2 τ) independent samples of it
    /// (at least 1, at most the number of fixes); white errors give n_eff = n.
    pub fn allowance(&self, nav: &crate::config::NavConfig) -> f64 {
        let n = self.n as f64;
        let n_eff = match (nav.gps_bias, self.span) {
            (true, Some((a, b))) if nav.gps_bias_tau_s > 0.0 => {
                ((b - a) / (2.0 * nav.gps_bias_tau_s)).clamp(1.0, n.max(1.0))
            }
            _ => n.max(1.0),
        };
        let k = 2.0 * n_eff;
        (crate::stats::chi2_quantile(0.99, k) / k).sqrt()
    }
}

/// [`TrackFit`] over a stream of rows (in time order): each fix, shifted by
/// `latency` s, is scored against the two rows around its time, linearly
/// interpolated; fixes outside the rows' time are not extrapolated.
pub struct TrackFitWalk<'a> {
    gps: &'a [GpsFix],
    latency: f64,
    /// The fixes' σ as the navigation KF takes it (hacc × `hacc_scale`,
    /// else `sigma_m`).
    noise: crate::config::GpsConfig,
    next: usize,
    prev: Option<crate::trajectory::StateRow>,
    enu: Option<Enu>,
    pub fit: TrackFit,
}

impl<'a> TrackFitWalk<'a> {
    pub fn new(gps: &'a [GpsFix], latency: f64, noise: &crate::config::GpsConfig) -> Self {
        TrackFitWalk {
            gps,
            latency,
            noise: *noise,
            next: 0,
            prev: None,
            enu: gps.first().map(|g| Enu::new(g.lat, g.lon, 0.0)),
            fit: TrackFit::default(),
        }
    }

    /// The stamp (less the latency) of the next fix not yet scored, s.
    pub fn next_fix_t(&self) -> Option<f64> {
        self.gps.get(self.next).map(|g| g.t - self.latency)
    }

    /// The next row.
    pub fn row(&mut self, r: &crate::trajectory::StateRow) {
        let Some(enu) = &self.enu else { return };
        let Some(p) = self.prev.replace(*r) else {
            // Fixes before the first row are not scored.
            while self.next < self.gps.len() && self.gps[self.next].t - self.latency < r.t {
                self.next += 1;
            }
            return;
        };
        while self.next < self.gps.len() {
            let g = &self.gps[self.next];
            let t = g.t - self.latency;
            if t > r.t {
                break;
            }
            self.next += 1;
            let a = if r.t > p.t {
                (t - p.t) / (r.t - p.t)
            } else {
                0.0
            };
            let lerp = |x: f64, y: f64| x + a * (y - x);
            let [e, n, _] = enu.to_enu(lerp(p.lat, r.lat), lerp(p.lon, r.lon), 0.0);
            let [ge, gn, _] = enu.to_enu(g.lat, g.lon, 0.0);
            let d2 = (e - ge).powi(2) + (n - gn).powi(2);
            let before = self.fit.n;
            self.fit
                .push(g.t, d2, crate::estimator::nav::fix_sd(g.hacc, &self.noise));
            if self.fit.n > before && g.hacc.is_some() {
                self.fit.n_hacc += 1;
            }
        }
    }
}

/// Degrees of freedom of a sensor's innovation in `nis_mean`.
pub fn sensor_dof(sensor: &str) -> f64 {
    match sensor {
        "gps" => 2.0,
        _ => 1.0,
    }
}

/// The consistency band of a mean NIS or NEES per degree of freedom.
pub const PER_DOF_OK: (f64, f64) = (0.3, 3.0);
/// Mean NEES per dof above which the stated position σ are too small (see
/// [`check_estimate`]).
pub const NEES_HIGH: f64 = 5.0;
/// Correlation times of the GPS bias (`nav.gps_bias_tau_s`) a log must span
/// before a mean NEES per dof below [`PER_DOF_OK`]'s lower end is warned
/// about. The track's error follows the bias, so a log of n correlation
/// times holds about n independent samples of each axis: the mean NEES/dof
/// of a consistent filter is then about χ²(2n)/2n, whose 1 % quantile is
/// 0.30 at 2n = 12 (0.26 at 10, 0.05 at 2: a one-minute log).
pub const NEES_LOW_MIN_TAUS: f64 = 6.0;

/// Whether a sensor's mean NIS per dof `per` is outside [`PER_DOF_OK`].
/// Both sides for the GPS positions; only the high side for the courses
/// and speeds, whose default noises (`measurement.course_deg`,
/// `measurement.speed_m_s`) are wide by design, for receivers whose course
/// is degrees off and whose speed lags (NIS/dof 0.02–0.3 on every clean
/// log, simulated or real, whose receiver is better than that): a low
/// NIS there is the margin, not an error, and a warning on every clean run
/// would make `--strict` useless. An innovation larger than the filter
/// expects is what hurts.
pub fn nis_out_of_band(sensor: &str, per: f64) -> bool {
    per > PER_DOF_OK.1 || (sensor == "gps" && per < PER_DOF_OK.0)
}

/// A latency this close to a bound is on it, s.
const ON_BOUND_S: f64 = 1e-3;

/// The fixes' σ a [`TrackFit`] scored with, in words: `hacc` ×
/// `gps.hacc_scale` and/or `gps.sigma_m` of `gps`, as many fixes took each.
pub fn sigma_words(t: &TrackFit, gps: &crate::config::GpsConfig) -> String {
    let hacc = format!("hacc × {}", gps.hacc_scale);
    let sigma = format!("gps.sigma_m = {} m", gps.sigma_m);
    match t.n_hacc {
        0 => sigma,
        k if k == t.n => hacc,
        k => format!("{hacc} on {k}, {sigma} on {} fixes", t.n - k),
    }
}

/// Whether two GPS configurations give every fix the same σ.
pub fn same_sigma(a: &crate::config::GpsConfig, b: &crate::config::GpsConfig) -> bool {
    a.sigma_m == b.sigma_m && a.hacc_scale == b.hacc_scale
}

/// Checks an estimate (module docs). `cfg` is the configuration the
/// estimate was made with (the self-repair's, when it re-ran; the
/// summary's `config` is the configured one); `track` is the fused track
/// against the fixes at `cfg`'s σ when the log has any, and `configured`
/// the same at the configured σ when the self-repair changed them.
pub fn check_estimate(
    s: &crate::pipeline::Summary,
    cfg: &Config,
    track: Option<&TrackFit>,
    configured: Option<&TrackFit>,
) -> Vec<String> {
    let mut w = Vec::new();
    let p = ESTIMATE_PREFIX;
    if let Some(l) = s.estimated.gps_latency_s {
        let max = cfg.gps.latency_max_s;
        if (l - -0.2).abs() < ON_BOUND_S || (l - max).abs() < ON_BOUND_S {
            w.push(format!(
                "{p} the fitted GPS latency {l:.3} s is on its bound [−0.2, {max}] s: the fit did \
                 not find a minimum; the time stamps of the GPS and the other streams may not \
                 share a clock; set --gps-latency if you know it, or raise gps.latency_max_s"
            ));
        }
    }
    if let Some(k) = s.estimated.wheel_scale {
        if !(0.9..=1.1).contains(&k) {
            w.push(format!(
                "{p} the fitted wheel scale is {k:.3} (the effective rolling radius over the \
                 vehicle's tyre radius, normally within ±10 %): check tyre_radius_m of the \
                 vehicle file and the wheel-speed units (w_* rad/s, v_* m/s)"
            ));
        }
    }
    let fixes = s.samples.get(stream::GPS).copied().unwrap_or(0);
    if fixes > 0 && s.rejected_fixes * 10 > fixes {
        w.push(format!(
            "{p} {} of {fixes} GPS fixes ({:.0} %) were rejected: the fixes and the dead \
             reckoning disagree; check the GPS latency (--gps-latency), gps.sigma_m / hacc, \
             and the input units",
            s.rejected_fixes,
            100.0 * s.rejected_fixes as f64 / fixes as f64
        ));
    }
    for (sensor, &nis) in &s.nis_mean {
        let per = nis / sensor_dof(sensor);
        if per.is_finite() && nis_out_of_band(sensor, per) {
            let advice = match sensor.as_str() {
                "gps" => "gps.sigma_m (or the receiver's hacc) and nav.position_noise",
                "gps_course" => {
                    "measurement.course_deg, or try --config with gps.use_course = false"
                }
                "gps_speed" => "measurement.speed_m_s, or gps.use_speed = false",
                _ => "its measurement noise in the config",
            };
            let how = if per > PER_DOF_OK.1 {
                "larger than the filter expects"
            } else {
                "smaller than the filter expects (its stated σ is too large)"
            };
            w.push(format!(
                "{p} the mean NIS per degree of freedom of {sensor} is {per:.2} (consistent: \
                 about 1): its innovations are {how}; check {advice} (`rcv-est tune` fits them)"
            ));
        }
    }
    if let Some(c) = &s.cep {
        if let Some(nees) = c.nees_mean.filter(|n| {
            let per = n / 2.0;
            per < PER_DOF_OK.0 && s.duration_s >= NEES_LOW_MIN_TAUS * cfg.nav.gps_bias_tau_s
        }) {
            w.push(format!(
                "{p} the mean NEES per degree of freedom against the reference is {:.2} \
                 (consistent: about 1, band [{}, {}]) over {:.0} s, {:.0} correlation times of \
                 the GPS bias: the stated sd_x, sd_y are too large for the actual error; check \
                 gps.sigma_m / hacc and nav.gps_bias_sd_m (`rcv-est tune` fits them)",
                nees / 2.0,
                PER_DOF_OK.0,
                PER_DOF_OK.1,
                s.duration_s,
                s.duration_s / cfg.nav.gps_bias_tau_s
            ));
        }
        if let Some(nees) = c.nees_mean {
            let per = nees / 2.0;
            // Above NEES_HIGH only: the track's error follows the fixes'
            // Gauss–Markov bias (τ ≈ 30 s), so a one-minute log holds ~2
            // independent samples of it, and the mean NEES/dof of a
            // consistent filter then ranges ~0.1…3.7 (99 %, Gamma(2, ½));
            // the clean sample logs give 0.15 (RAV4) to 3.02 (slalom).
            if per > NEES_HIGH {
                w.push(format!(
                    "{p} the mean NEES per degree of freedom against the reference is {per:.2} \
                     (consistent: about 1): the stated sd_x, sd_y are {} for the actual error",
                    if per > 1.0 { "too small" } else { "too large" }
                ));
            }
        }
        if let Some(raw) = &s.cep_raw_gps {
            if c.rms_m > raw.rms_m {
                w.push(format!(
                    "{p} the fused track is worse than its raw fixes against the reference (RMS \
                     {:.2} m vs {:.2} m): check the GPS latency (--gps-latency), the vehicle \
                     file and the input units, or try --config with gps.use_course = false",
                    c.rms_m, raw.rms_m
                ));
            }
        }
    }
    if let Some(t) = track.filter(|t| t.n >= 10) {
        if let Some((rms, scatter)) = t.rms() {
            let allow = t.allowance(&cfg.nav);
            let widened = configured
                .and_then(TrackFit::rms)
                .filter(|&(_, c)| c < scatter && rms > allow * c);
            let used = sigma_words(t, &cfg.gps);
            let ran = if !same_sigma(&cfg.gps, &s.config.gps) {
                format!("{used}, as the self-repair ran them")
            } else {
                used
            };
            if rms > allow * scatter {
                w.push(format!(
                    "{p} the fused track is {rms:.2} m RMS from its fixes (rejected included), \
                     {:.2} × their stated scatter ({scatter:.2} m, from the fixes' σ {ran}; a \
                     consistent track is at most that, {allow:.2} × by chance): the fixes' σ \
                     are too small for their real error, or the dead reckoning is wrong; check \
                     the GPS latency (--gps-latency), nav.gps_bias_sd_m and the input units",
                    rms / scatter
                ));
            } else if let Some((_, c)) = widened {
                // Within the σ the self-repair widened, beyond the
                // configured ones: the repair may have widened them to
                // cover a dead reckoning that is off, which the fixes'
                // positions alone cannot tell from fixes noisier than
                // stated. Said, not passed over.
                w.push(format!(
                    "{p} the fused track is {rms:.2} m RMS from its fixes (rejected included): \
                     within the scatter of the fixes' σ the self-repair ran with ({ran}: \
                     {scatter:.2} m, {allow:.2} × by chance), but {:.2} × the configured σ's \
                     ({c:.2} m, from {}): either the configured σ are too small for the fixes' \
                     real error, or the wider σ covers a dead reckoning that is off; with a \
                     reference (--truth), compare the track with the raw fixes",
                    rms / c,
                    sigma_words(t, &s.config.gps)
                ));
            }
        }
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn track_fit_rms() {
        let mut t = TrackFit::default();
        t.push(0.0, 8.0, 2.0);
        t.push(1.0, 8.0, 2.0);
        let (rms, exp) = t.rms().unwrap();
        assert!((rms - 8f64.sqrt()).abs() < 1e-12 && (exp - 8f64.sqrt()).abs() < 1e-12);
        assert_eq!(t.span, Some((0.0, 1.0)));
    }

    /// The allowance against χ² tables: k = 2 (one independent sample of a
    /// correlated error): χ²₂(0.99) = −2 ln 0.01 = 9.2103, √(9.2103 / 2) =
    /// 2.146; white errors over 50 fixes, k = 100: χ²₁₀₀(0.99) = 135.807,
    /// √1.35807 = 1.1654.
    #[test]
    fn track_fit_allowance_from_the_chi2_quantile() {
        let mut t = TrackFit::default();
        for i in 0..50 {
            t.push(i as f64, 1.0, 1.0);
        }
        let mut nav = crate::config::NavConfig {
            gps_bias: true,
            gps_bias_tau_s: 60.0,
            ..Default::default()
        };
        assert!(
            (t.allowance(&nav) - 2.146).abs() < 1e-3,
            "{}",
            t.allowance(&nav)
        );
        nav.gps_bias = false;
        assert!(
            (t.allowance(&nav) - 1.1654).abs() < 1e-3,
            "{}",
            t.allowance(&nav)
        );
    }

    /// The σ named in the track warning: by hand from the counts.
    #[test]
    fn sigma_words_name_each_source() {
        let gps = crate::config::GpsConfig {
            sigma_m: 4.0,
            hacc_scale: 2.0,
            ..Default::default()
        };
        let t = |n, n_hacc| TrackFit {
            n,
            n_hacc,
            ..Default::default()
        };
        assert_eq!(sigma_words(&t(3, 0), &gps), "gps.sigma_m = 4 m");
        assert_eq!(sigma_words(&t(3, 3), &gps), "hacc × 2");
        assert_eq!(
            sigma_words(&t(3, 2), &gps),
            "hacc × 2 on 2, gps.sigma_m = 4 m on 1 fixes"
        );
    }

    /// The band [0.3, 3] on both sides for the GPS positions, the high side
    /// only for the courses and speeds.
    #[test]
    fn nis_band() {
        assert!(nis_out_of_band("gps", 0.29) && nis_out_of_band("gps", 3.01));
        assert!(!nis_out_of_band("gps", 0.31) && !nis_out_of_band("gps", 2.99));
        assert!(!nis_out_of_band("gps_course", 0.02) && nis_out_of_band("gps_course", 3.5));
        assert!(!nis_out_of_band("gps_speed", 0.1) && nis_out_of_band("gps_speed", 3.5));
    }

    /// The 1 % quantile of χ²(12) is 3.571 (tables), so χ²(12)/12 = 0.298:
    /// NEES_LOW_MIN_TAUS correlation times make the band's 0.3 a 1 % event
    /// for a consistent filter. Checked here by the Wilson–Hilferty
    /// approximation, independent of the constant's derivation.
    #[test]
    fn nees_low_side_needs_enough_independent_samples() {
        let k = 2.0 * NEES_LOW_MIN_TAUS;
        let z01 = -2.326_347_874; // standard normal 1 % quantile
        let h = 2.0 / (9.0 * k);
        let q = (1.0 - h + z01 * h.sqrt()).powi(3); // χ²(k)/k at 1 %
        assert!((q - PER_DOF_OK.0).abs() < 0.01, "{q}");
    }
}
