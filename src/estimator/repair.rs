//! A run that disagrees with its own fixes, and a better one chosen by the
//! fixes' own likelihood.
//!
//! The cascade trusts the GPS course and speed in the dynamics block at
//! their configured σ (1°, 0.15 m/s), and the fixes' positions at `hacc` or
//! `gps.sigma_m`. Real receivers break both: a phone's course and speed lag
//! the car by a second, a chipset's course is degrees off, a phone's `hacc`
//! is not a 1-σ and a receiver without `hacc` gets the default σ. The
//! dead reckoning between fixes is then wrong by metres, the χ² gate
//! rejects good fixes and the track ends up worse than the fixes it was
//! given, while the course's own innovations look fine (the filter follows
//! the course it is told to trust).
//!
//! The arbiter is the fixes' positions: the one-step-ahead prediction of
//! every fix by the forward navigation KF, rejected ones included, scored
//! as a negative Gaussian log-likelihood (a Huber-type loss beyond the gate,
//! as `tune` scores; ln det S penalises an inflated σ, so a wider σ does not
//! win by itself). When the configured run fails a self-check
//! ([`Symptoms`]), the variants are scored: the GPS course off, course and
//! speed off (the speed scale then comes from the positions, see
//! [`super::nav`]), each with the fixes' σ scaled by a factor searched on a
//! ×2 grid. The best variant is run as the estimate when it beats the
//! configured run, and a warning says what was changed and how to make it
//! the configured run.
//!
//! The innovations cannot judge the GPS bias's σ_b: the bias states absorb
//! a slow error of the dead reckoning between fixes, and a wider σ_b then
//! predicts the fixes better. The fixes' stated σ bounds it instead
//! ([`bias_within_scatter`]): a track further from its fixes than their
//! scatter allows is re-run with a smaller σ_b.
use crate::config::Config;
use crate::error::Result;
use crate::estimator::Streams;
use crate::estimator::{
    estimate_as_configured_on, estimate_innovations, estimate_prefitted, nav_forward_innovations,
    prefit_on, EstimatorOutput, Innovation,
};
use crate::log::Log;
use crate::sanity::TrackFitWalk;
use crate::vehicle::Vehicle;

/// Mean position NIS per degree of freedom outside [`NIS_LOW`, `NIS_HIGH`]
/// is a self-check failure (a 2-dof χ² mean of 1; the band of issue-level
/// checks, wide enough for a short log's scatter).
pub const NIS_LOW: f64 = 0.3;
/// See [`NIS_LOW`].
pub const NIS_HIGH: f64 = 3.0;
/// Share of fixes rejected above which a run fails its self-check.
pub const REJECTED_SHARE_MAX: f64 = 0.10;

/// How much better (mean negative log-likelihood per fix) the course-blind
/// probe of a run that passes its self-check must predict the fixes for the
/// variants to be searched: a tenth of a nat per fix, far above the
/// scatter between two runs that differ in nothing that matters.
const PROBE_MARGIN: f64 = 0.1;

/// The σ factors searched, on a ×2 grid around 1.
const SIGMA_FACTORS: [f64; 7] = [0.125, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0];

/// How a run disagrees with its fixes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Symptoms {
    /// Mean NIS per dof of the position fixes the gate accepted: a
    /// rejected fix is its own symptom (`rejected_share`), and a few
    /// outliers of tens of metres would otherwise dominate the mean of a
    /// run that fits every other fix (NaN when the gate took none).
    pub position_nis_per_dof: f64,
    /// Share of fixes the gate rejected.
    pub rejected_share: f64,
    /// Fixes scored.
    pub fixes: usize,
}

impl Symptoms {
    /// The symptoms of an estimate; None without fixes.
    pub fn of(est: &EstimatorOutput) -> Option<Self> {
        Self::of_innovations(&est.innovations, est.rejected_fixes.len())
    }

    /// The symptoms of innovations `inn` with `rejected` fixes rejected by
    /// the gate; None without fixes.
    fn of_innovations(inn: &[Innovation], rejected: usize) -> Option<Self> {
        let mut tally = SymptomTally::default();
        inn.iter().for_each(|i| tally.add(i));
        tally.symptoms(rejected)
    }

    /// True when the run fails a self-check.
    pub fn failing(&self) -> bool {
        !(NIS_LOW..=NIS_HIGH).contains(&self.position_nis_per_dof)
            || self.rejected_share > REJECTED_SHARE_MAX
    }
}

/// What [`Symptoms`] reads of a run's position fixes, gathered one
/// innovation at a time: over a run's list ([`Symptoms::of`]) or as the
/// streamed pass makes them, so that both paths apply one rule.
#[derive(Debug, Default, Clone, Copy, PartialEq)]
pub struct SymptomTally {
    /// Σ NIS / dof over the accepted position fixes.
    accepted_nis_per_dof: f64,
    /// Position fixes the gate accepted.
    accepted: usize,
    /// Position fixes scored (accepted or not).
    scored: usize,
}

impl SymptomTally {
    /// Counts innovation `i` when it is a scored position fix.
    pub fn add(&mut self, i: &Innovation) {
        if is_scored_position(i) {
            self.scored += 1;
            if i.accepted {
                self.accepted_nis_per_dof += i.nis / i.dof as f64;
                self.accepted += 1;
            }
        }
    }

    /// The symptoms, `rejected` fixes having been rejected by the gate;
    /// None without fixes.
    pub fn symptoms(&self, rejected: usize) -> Option<Symptoms> {
        (self.scored > 0).then(|| Symptoms {
            position_nis_per_dof: self.accepted_nis_per_dof / self.accepted as f64,
            rejected_share: rejected as f64 / self.scored as f64,
            fixes: self.scored,
        })
    }
}

/// A GPS position innovation that can be scored (finite NIS and ln det S).
fn is_scored_position(i: &Innovation) -> bool {
    i.sensor == "gps" && i.nis.is_finite() && i.ln_det_s.is_finite()
}

fn position_innovations(inn: &[Innovation]) -> impl Iterator<Item = &Innovation> {
    inn.iter().filter(|i| is_scored_position(i))
}

/// Huber-type loss on a Mahalanobis distance q with knee c: q for q ≤ c,
/// 2√(c q) − c beyond (continuous with a continuous slope); `tune` scores
/// its innovations with it too.
pub fn robust(q: f64, c: f64) -> f64 {
    if q <= c {
        q
    } else {
        2.0 * (c * q).sqrt() - c
    }
}

/// Mean negative log-likelihood of the forward position innovations (lower
/// is better), with the gate as the loss's knee.
pub fn position_score(inn: &[Innovation], gate_per_dof: f64) -> Option<f64> {
    let (mut sum, mut n) = (0.0, 0usize);
    for i in position_innovations(inn) {
        let m = i.dof as f64;
        sum += 0.5 * (robust(i.nis, gate_per_dof * m) + i.ln_det_s);
        n += 1;
    }
    (n > 0).then(|| sum / n as f64)
}

/// One variant of the configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Variant {
    course: bool,
    speed: bool,
    sigma_factor: f64,
}

impl Variant {
    fn apply(&self, base: &Config) -> Config {
        let mut c = base.clone();
        c.gps.use_course = self.course;
        c.gps.use_speed = self.speed;
        c.gps.sigma_m *= self.sigma_factor;
        c.gps.hacc_scale *= self.sigma_factor;
        c
    }

    /// What the variant changes from `base`: (in words, as config keys).
    fn changes(&self, base: &Config) -> Vec<(String, String)> {
        let mut parts = Vec::new();
        if base.gps.use_course && !self.course {
            parts.push(("the GPS course off".into(), "gps.use_course = false".into()));
        }
        if base.gps.use_speed && !self.speed {
            parts.push(("the GPS speed off".into(), "gps.use_speed = false".into()));
        }
        if self.sigma_factor != 1.0 {
            parts.push((
                format!("the fixes' σ × {}", self.sigma_factor),
                format!(
                    "gps.sigma_m = {}, gps.hacc_scale = {}",
                    base.gps.sigma_m * self.sigma_factor,
                    base.gps.hacc_scale * self.sigma_factor
                ),
            ));
        }
        parts
    }

    fn describe(&self, base: &Config) -> String {
        let parts: Vec<String> = self.changes(base).into_iter().map(|c| c.0).collect();
        parts.join(", ")
    }

    fn config_hint(&self, base: &Config) -> String {
        let parts: Vec<String> = self.changes(base).into_iter().map(|c| c.1).collect();
        parts.join(", ")
    }
}

/// The estimate of `cfg` on the log; when it fails its self-check and
/// `gps.auto_repair` is on, the best variant by [`position_score`]
/// instead, with a warning that says so.
///
/// The course-blind probe that a run passing its self-check is held to is
/// needed on every log with courses. When the latency is fitted, the fit's
/// own course-blind pass already has the probe's dynamics, but for the
/// GPS speed, which it applies at latency 0 rather than at the fitted
/// one: the probe is then only the forward navigation KF over that pass's
/// filtered states, at the fitted latency. Those states are held from the
/// fit until the probe ends, so a log long enough for the smoothers to
/// spill (`cfg.spill`: bounded memory) runs the whole probe instead, as
/// does a log whose latency is configured. It runs on a second thread
/// beside the configured run (its result is the same as run after it; on
/// one core the two take turns), except on a log long enough to spill:
/// there it runs first and alone, so that the two runs' memory does not
/// add up. Every run reads the log's one copy of pre-processed streams
/// `prep` ([`crate::estimator::prepare_for`]): on a log long enough to
/// spill, from temporary files ([`Streams::spilled`]) that each pass's
/// forward filter reads a block at a time, so that the streams are never
/// held whole.
pub fn estimate_repaired(
    log: &Log,
    prep: Streams,
    vehicle: &Vehicle,
    cfg: &Config,
) -> Result<EstimatorOutput> {
    let (est, ran, note) = estimate_variant(log, &prep, vehicle, cfg)?;
    let (mut est, ran, bias) = bias_within_scatter(log, &prep, vehicle, ran, est)?;
    // The run's own warnings, then what each repair step did.
    est.warnings.extend(note);
    est.warnings.extend(bias);
    if ran != *cfg {
        est.ran_config = Some(Box::new(ran));
    }
    Ok(est)
}

/// The run [`estimate_repaired`] stands by before [`bias_within_scatter`]:
/// the configured run or the best variant, the configuration it ran with,
/// and the warning saying what the variant search found (None when the
/// configured run passed its self-check).
fn estimate_variant(
    log: &Log,
    prep: &Streams,
    vehicle: &Vehicle,
    cfg: &Config,
) -> Result<(EstimatorOutput, Config, Option<String>)> {
    let probe_needed =
        cfg.gps.auto_repair && cfg.gps.use_course && log.gps.iter().any(|g| g.course.is_some());
    // Long enough for the dynamics smoother to spill its steps (its IMU
    // samples and fixes): memory must stay bounded.
    let spills = prep.is_spilled();
    let keep_blind = probe_needed && !spills;
    let mut pre = prefit_on(log, prep, vehicle, cfg, keep_blind)?;
    let blind = std::mem::take(&mut pre.blind_forward);
    let has_course = log.gps.iter().any(|g| g.course.is_some());
    let has_speed = log.gps.iter().any(|g| g.speed.is_some());
    // The variants are scored forward only, at the configured run's
    // latency (the latency fit does not use the course); the configured
    // run's own forward innovations score it.
    let mut probe = cfg.clone();
    probe.smooth = false;
    probe.gps.latency_s = Some(pre.latency_s());
    probe.gps.velocity_latency_s = Some(pre.velocity_latency_s());
    let gate = cfg.gps.gate_nis_per_dof;
    let score = |v: &Variant| -> f64 {
        estimate_innovations(log, prep, vehicle, &v.apply(&probe))
            .ok()
            .and_then(|inn| position_score(&inn, gate))
            .filter(|s| s.is_finite())
            .unwrap_or(f64::INFINITY)
    };
    let configured = Variant {
        course: cfg.gps.use_course,
        speed: cfg.gps.use_speed,
        sigma_factor: 1.0,
    };
    // A course that lags (phones: a second) steers the dead reckoning off
    // between fixes while the run still looks consistent when the fixes'
    // σ is generous: one probe without it decides.
    let course_off = Variant {
        course: false,
        ..configured
    };
    let fixes = if blind.is_empty() {
        Vec::new()
    } else {
        pre.prep.head().gps.clone()
    };
    // It owns the fit's states, so they are freed when it ends.
    let probe_score = {
        let (score, probe) = (&score, &probe);
        move || -> f64 {
            if blind.is_empty() {
                return score(&course_off);
            }
            nav_forward_innovations(vehicle, &blind, &fixes, &course_off.apply(probe))
                .ok()
                .and_then(|inn| position_score(&inn, gate))
                .filter(|s| s.is_finite())
                .unwrap_or(f64::INFINITY)
        }
    };
    // Side by side the two runs' memory adds up: a log long enough for the
    // smoothers to spill ([`crate::spill`]) runs the probe first, alone.
    let (first, course_off_score) = if spills {
        let probed = probe_needed.then(probe_score);
        (estimate_prefitted(log, vehicle, pre), probed)
    } else {
        std::thread::scope(|scope| {
            let probe = probe_needed.then(|| scope.spawn(probe_score));
            let first = estimate_prefitted(log, vehicle, pre);
            let probed = probe.map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)));
            (first, probed)
        })
    };
    let first = first?;
    let Some(sym) = Symptoms::of(&first) else {
        return Ok((first, cfg.clone(), None));
    };
    if !cfg.gps.auto_repair {
        return Ok((first, cfg.clone(), None));
    }
    // The probe's score stands for the course-off variant at σ × 1.
    let score = |v: &Variant| -> f64 {
        match course_off_score {
            Some(s) if *v == course_off => s,
            _ => score(v),
        }
    };
    let base_score = position_score(&first.innovations, gate).unwrap_or(f64::INFINITY);
    if !sym.failing() {
        match course_off_score {
            Some(s) if s < base_score - PROBE_MARGIN => {}
            _ => return Ok((first, cfg.clone(), None)),
        }
    }
    let mut structures = vec![(cfg.gps.use_course, cfg.gps.use_speed)];
    if cfg.gps.use_course && has_course {
        structures.push((false, cfg.gps.use_speed));
    }
    if cfg.gps.use_speed && has_speed {
        structures.push((false, false));
    }
    structures.dedup();
    let mut best = (configured, base_score);
    for (course, speed) in structures {
        let (v, s) = best_sigma(course, speed, &score);
        if s < best.1 {
            best = (v, s);
        }
    }
    let what = format!(
        "position NIS per dof {:.2}, {} of {} fixes rejected",
        sym.position_nis_per_dof,
        first.rejected_fixes.len(),
        sym.fixes
    );
    if best.0 == configured {
        let note = format!(
            "the estimate disagrees with its fixes ({what}) and no variant (GPS course or \
             speed off, the fixes' σ scaled) predicts them better: check the inputs' units, \
             the GPS latency and the vehicle file"
        );
        return Ok((first, cfg.clone(), Some(note)));
    }
    let chosen = best.0.apply(cfg);
    drop(first);
    let mut est = estimate_as_configured_on(log, prep, vehicle, &chosen)?;
    let note = format!(
        "the configured run disagreed with its fixes ({what}); re-ran with {} \
         (mean position-innovation log-likelihood {:.2} → {:.2}, forward): to make this \
         the configured run, set {}",
        best.0.describe(cfg),
        -base_score,
        -best.1,
        best.0.config_hint(cfg)
    );
    est.repair = Some(best.0.describe(cfg));
    Ok((est, chosen, Some(note)))
}

/// The best σ factor for one structure: from 1 along the grid in the
/// direction that improves, while it improves.
fn best_sigma(course: bool, speed: bool, score: &dyn Fn(&Variant) -> f64) -> (Variant, f64) {
    let at = |k: usize| Variant {
        course,
        speed,
        sigma_factor: SIGMA_FACTORS[k],
    };
    let one = SIGMA_FACTORS.iter().position(|&f| f == 1.0).unwrap_or(0);
    let mut best = (one, score(&at(one)));
    for dir in [1isize, -1] {
        let mut k = one as isize + dir;
        let mut moved = false;
        while (0..SIGMA_FACTORS.len() as isize).contains(&k) {
            let s = score(&at(k as usize));
            if s < best.1 {
                best = (k as usize, s);
                moved = true;
                k += dir;
            } else {
                break;
            }
        }
        if moved {
            break;
        }
    }
    (at(best.0), best.1)
}

/// Factors on `nav.gps_bias_sd_m` [`bias_within_scatter`] tries, largest
/// first (the ×2 grid of [`SIGMA_FACTORS`] below 1).
const BIAS_FACTORS: [f64; 3] = [0.5, 0.25, 0.125];

/// The run `est` of `ran`, or one with a smaller GPS bias σ when its track
/// is further from its fixes than their stated scatter; with the
/// configuration the returned run was made with and, when it re-ran, the
/// warning saying so.
///
/// A fix's stated σ (hacc × `gps.hacc_scale`, or `gps.sigma_m`, as `ran`
/// scales them) is its whole error, bias and white part. For a consistent
/// fit the residual d = fix − track has covariance R − H P Hᵀ, no more than
/// R, so its RMS is at most the scatter √(mean 2 σ²)
/// ([`crate::sanity::TrackFit`]). A track further than chance allows
/// ([`TrackFit::allowance`], the estimate check's bound) has been moved off
/// its fixes by the bias states (σ_b = `nav.gps_bias_sd_m`), which then
/// carry an error larger than the receiver states, the dead reckoning's and
/// not the fixes': the innovations cannot tell, since the bias absorbs it
/// between fixes. The largest σ_b on [`BIAS_FACTORS`] whose track is within
/// the scatter itself (the bound of a consistent fit) is run instead, with
/// a warning; when none is, `est` stands (and the estimate check says so).
fn bias_within_scatter(
    log: &Log,
    prep: &Streams,
    vehicle: &Vehicle,
    ran: Config,
    est: EstimatorOutput,
) -> Result<(EstimatorOutput, Config, Option<String>)> {
    let fit = |e: &EstimatorOutput| -> Result<Option<(f64, f64, f64)>> {
        let mut w = TrackFitWalk::new(&log.gps, e.gps_latency_s, &ran.gps);
        e.for_each_row(|r| {
            w.row(r);
            Ok(())
        })?;
        let f = w.fit;
        let allow = f.allowance(&ran.nav);
        Ok(f.rms()
            .filter(|_| f.n >= MIN_FIXES_SCORED)
            .map(|(rms, scatter)| (rms, scatter, allow)))
    };
    if !(ran.gps.auto_repair && ran.nav.gps_bias) {
        return Ok((est, ran, None));
    }
    let far = |(rms, scatter, allow): &(f64, f64, f64)| *rms > allow * scatter;
    let Some((rms, scatter, allow)) = fit(&est)?.filter(far) else {
        return Ok((est, ran, None));
    };
    for k in BIAS_FACTORS {
        let mut c = ran.clone();
        c.nav.gps_bias_sd_m *= k;
        let mut e = estimate_as_configured_on(log, prep, vehicle, &c)?;
        let Some((now, _, _)) = fit(&e)?.filter(|(now, _, _)| *now <= scatter) else {
            continue;
        };
        let note = format!(
            "the fused track was {rms:.2} m RMS from its fixes, more than their stated scatter \
             ({scatter:.2} m) allows ({allow:.2} × by chance): the GPS bias states carried \
             more than the fixes' own error; re-ran with the GPS bias σ × {k} ({now:.2} m \
             from them): to make this the configured run, set nav.gps_bias_sd_m = {}",
            c.nav.gps_bias_sd_m
        );
        let what = format!("the GPS bias σ × {k}");
        e.repair = Some(match est.repair {
            Some(r) => format!("{r}, {what}"),
            None => what,
        });
        return Ok((e, c, Some(note)));
    }
    Ok((est, ran, None))
}

/// Fixes a track must be scored against for [`bias_within_scatter`] to
/// act, as for the estimate check's track test.
const MIN_FIXES_SCORED: usize = 10;

#[cfg(test)]
mod tests {
    use super::*;

    fn inn(nis: f64, ln_det_s: f64) -> Innovation {
        Innovation {
            t: 0.0,
            sensor: "gps",
            nis,
            dof: 2,
            accepted: true,
            ln_det_s,
        }
    }

    /// By hand: 20 fixes of NIS 2 (1 per dof) and one gated jump of NIS
    /// 1000: the mean NIS per dof is 1 (the accepted fixes'), not
    /// (20 + 500) / 21 = 24.8, and the run passes on it; 3 jumps of 20
    /// fixes (15 % rejected) fail on the rejected share instead; with every
    /// fix rejected the mean is undefined and the run fails.
    #[test]
    fn symptoms_read_the_accepted_fixes_nis_and_the_rejected_share() {
        let jump = Innovation {
            accepted: false,
            ..inn(1000.0, 0.0)
        };
        let mut v = vec![inn(2.0, 0.0); 20];
        v.push(jump);
        let s = Symptoms::of_innovations(&v, 1).unwrap();
        assert_eq!(s.position_nis_per_dof, 1.0);
        assert!(!s.failing(), "{s:?}");
        let mut w = vec![inn(2.0, 0.0); 17];
        w.extend([jump, jump, jump]);
        let s = Symptoms::of_innovations(&w, 3).unwrap();
        assert!(s.failing() && s.position_nis_per_dof == 1.0, "{s:?}");
        let s = Symptoms::of_innovations(&[jump], 1).unwrap();
        assert!(s.failing() && s.position_nis_per_dof.is_nan(), "{s:?}");
    }

    /// By hand: two fixes, NIS 1 and 4 (below the knee 13.8), ln det S 0
    /// and 2: (0.5 (1 + 0) + 0.5 (4 + 2)) / 2 = 1.75; one beyond the knee
    /// (NIS 55.2 = 4 × 13.8) counts 2√(13.8 · 55.2) − 13.8 = 41.4, halved.
    #[test]
    fn position_score_by_hand() {
        let s = position_score(&[inn(1.0, 0.0), inn(4.0, 2.0)], 6.9).unwrap();
        assert!((s - 1.75).abs() < 1e-12, "{s}");
        let s = position_score(&[inn(55.2, 0.0)], 6.9).unwrap();
        assert!((s - 0.5 * 41.4).abs() < 1e-9, "{s}");
        let mut other = inn(1.0, 0.0);
        other.sensor = "gps_course";
        assert_eq!(position_score(&[other], 6.9), None);
    }

    /// A wider σ is not free: for a residual of fixed size the score
    /// ½(ν²/σ² + ln σ⁴) per 2-dof fix is least at σ² = ν²/2, the
    /// maximum-likelihood σ.
    #[test]
    fn the_score_is_least_at_the_likelihood_sigma() {
        let nu2 = 8.0;
        let sc = |s2: f64| position_score(&[inn(nu2 / s2, 2.0 * s2.ln())], 1e9).unwrap();
        let best = [1.0, 2.0, 4.0, 8.0, 16.0]
            .into_iter()
            .min_by(|a, b| sc(*a).total_cmp(&sc(*b)))
            .unwrap();
        assert_eq!(best, 4.0);
    }
}
