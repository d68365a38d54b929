//! Tuning the noise parameters of a [`Config`] from the data (`rcv-est tune`).
//!
//! Pure: a [`Log`], a [`Vehicle`], a base [`Config`] and optionally a
//! reference trajectory in; a tuned `Config` and a [`TuneReport`] of the fit
//! out. No I/O (the command line reads the files and writes the TOML).
//!
//! # Objectives
//!
//! - [`Objective::Innovations`] (no reference needed): maximise the Gaussian
//!   log-likelihood of the GPS-based innovations of the *forward* filters
//!   (the prediction-error decomposition of the likelihood, lecture notes on
//!   the Kalman filter; innovations are forward quantities, so the RTS
//!   smoothers are switched off for this objective). Each innovation ν with
//!   covariance S (dof m) adds
//!   `½ (ρ(νᵀS⁻¹ν) + ln det S + m ln 2π)` to the score that is minimised.
//!   Because S = H P Hᵀ + R carries both the process noise (through P) and
//!   the measurement noise R, the one number fits Q and R together. The
//!   innovations used are those the estimator records: the navigation KF's
//!   GPS positions (2 dof) and the dynamics UKF's GPS course and speed
//!   (1 dof each). The IMU and wheel updates are not recorded, so their
//!   noises are fitted only through their effect on the GPS predictions.
//!   ρ is a Huber-type loss on the Mahalanobis distance: ρ(q) = q for
//!   q ≤ c and 2√(c q) − c beyond, with c = `gate_nis_per_dof` × m (the
//!   filter's own gate). A few GPS outliers then cannot dominate the fit,
//!   yet, unlike a hard cap, a too-small R is still penalised (ρ grows like
//!   1/σ while ln det S only falls like ln σ). A consistent result has a
//!   mean NIS per degree of freedom near 1, which the report shows per
//!   sensor.
//! - [`Objective::Truth`]: minimise the horizontal position RMS (DRMS,
//!   `rms_m` of [`crate::metrics::cep::evaluate`], SPEC section 5) of the
//!   estimate against the reference, with the configured method (smoothing
//!   on or off as the base config says). The report adds the NEES (about 2
//!   for a consistent 2-D position covariance).
//!
//! # Search
//!
//! A deterministic compass (pattern) search on u = log₁₀ θ of each chosen
//! parameter, within its bounds ([`PARAMS`]): starting with a step of
//! `initial_step_decades`, each parameter in turn is moved up, then down, by
//! the step, and a move is kept when it lowers the score (and then repeated
//! in the same direction while it keeps lowering it); after a sweep with
//! no improvement the step is halved, down to `min_step_decades`. The search
//! stops there or after `max_evals` evaluations of the estimator, whichever
//! comes first. The same inputs always give the same result.
//!
//! When the base config leaves the GPS latency to be estimated, it is
//! estimated once with the base config and held at that value during the
//! search (the latency search costs an extra filter pass per evaluation).
//! The tuned config fixes `gps.latency_s` at that value: the fitted noises
//! belong to it, and re-estimating the latency with them can move it (on
//! the RAV4 sample from 0.103 s to 0.040 s, which took the position RMS of
//! the tuned config from 0.49 m to 0.89 m). `fuse --config` with the tuned
//! file then reproduces the scores of the report exactly.
use std::collections::BTreeMap;

use serde::Serialize;

use crate::config::{Config, Method};
use crate::error::{Error, Result};
use crate::estimator::repair::robust;
use crate::estimator::{estimate_as_configured, Innovation};
use crate::log::{Log, RefSample};
use crate::metrics::cep::{evaluate, CepOptions, TrackPoint};
use crate::vehicle::Vehicle;

/// What the search minimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Objective {
    /// Negative log-likelihood of the forward filters' GPS innovations.
    Innovations,
    /// Horizontal position RMS against the reference, m.
    Truth,
}

impl Objective {
    /// Name used in the report and the TOML header.
    pub fn name(self) -> &'static str {
        match self {
            Objective::Innovations => "innovations",
            Objective::Truth => "truth",
        }
    }

    /// What the score is, with its unit.
    pub fn score_name(self) -> &'static str {
        match self {
            Objective::Innovations => {
                "negative log-likelihood of the GPS innovations per innovation (nats)"
            }
            Objective::Truth => "position RMS against the reference (m)",
        }
    }
}

/// One tunable parameter of the [`Config`].
#[derive(Debug, Clone, Copy)]
pub struct Param {
    /// Dotted TOML name, e.g. `gps.sigma_m`.
    pub name: &'static str,
    /// Unit of the value.
    pub unit: &'static str,
    /// Lower bound of the search, in the unit.
    pub lo: f64,
    /// Upper bound of the search, in the unit.
    pub hi: f64,
    get: fn(&Config) -> f64,
    set: fn(&mut Config, f64),
}

impl Param {
    /// The parameter's value in a config.
    pub fn get(&self, c: &Config) -> f64 {
        (self.get)(c)
    }

    /// Sets the parameter's value in a config.
    pub fn set(&self, c: &mut Config, v: f64) {
        (self.set)(c, v)
    }
}

macro_rules! param {
    ($name:literal, $unit:literal, $lo:expr, $hi:expr, $($field:ident).+) => {
        Param {
            name: $name,
            unit: $unit,
            lo: $lo,
            hi: $hi,
            get: |c| c.$($field).+,
            set: |c, v| c.$($field).+ = v,
        }
    };
}

/// Every parameter `tune` can fit, with its search bounds.
pub const PARAMS: &[Param] = &[
    param!("gps.sigma_m", "m", 0.05, 50.0, gps.sigma_m),
    param!("nav.position_noise", "m/√s", 1e-4, 10.0, nav.position_noise),
    param!("nav.gps_bias_sd_m", "m", 0.01, 20.0, nav.gps_bias_sd_m),
    param!("nav.gps_bias_tau_s", "s", 1.0, 3600.0, nav.gps_bias_tau_s),
    param!(
        "thesis.position_noise",
        "m/√s",
        1e-4,
        10.0,
        thesis.position_noise
    ),
    param!(
        "measurement.course_deg",
        "deg",
        0.05,
        30.0,
        measurement.course_deg
    ),
    param!(
        "measurement.course_speed_m_s",
        "m/s",
        0.01,
        5.0,
        measurement.course_speed_m_s
    ),
    param!(
        "measurement.speed_m_s",
        "m/s",
        0.005,
        5.0,
        measurement.speed_m_s
    ),
    param!(
        "measurement.wheel_m_s",
        "m/s",
        0.005,
        2.0,
        measurement.wheel_m_s
    ),
    param!(
        "measurement.gyro_rad_s",
        "rad/s",
        1e-4,
        0.1,
        measurement.gyro_rad_s
    ),
    param!(
        "measurement.ay_m_s2",
        "m/s²",
        0.01,
        3.0,
        measurement.ay_m_s2
    ),
    param!("process.vx", "m/s²/√Hz", 0.01, 20.0, process.vx),
    param!("process.vy", "m/s²/√Hz", 0.01, 10.0, process.vy),
    param!(
        "process.yaw_rate",
        "rad/s²/√Hz",
        0.01,
        10.0,
        process.yaw_rate
    ),
    param!("process.yaw", "rad/√s", 1e-6, 0.1, process.yaw),
    param!(
        "process.gyro_bias",
        "rad/s/√s",
        1e-8,
        1e-2,
        process.gyro_bias
    ),
    param!("process.ay_bias", "m/s²/√s", 1e-6, 0.1, process.ay_bias),
    param!(
        "process.wheel_scale",
        "1/√s",
        1e-8,
        1e-2,
        process.wheel_scale
    ),
];

/// The parameters tuned when none are named: the GPS and navigation noises
/// and the main dynamics noises (eleven at most; those the configured method
/// does not use are left out, see [`applicable`]).
pub const DEFAULT_PARAMS: &[&str] = &[
    "gps.sigma_m",
    "nav.position_noise",
    "thesis.position_noise",
    "nav.gps_bias_sd_m",
    "nav.gps_bias_tau_s",
    "measurement.course_deg",
    "measurement.course_speed_m_s",
    "measurement.speed_m_s",
    "measurement.wheel_m_s",
    "process.vx",
    "process.vy",
    "process.yaw",
];

/// Looks a parameter up by its dotted name.
pub fn param(name: &str) -> Option<&'static Param> {
    PARAMS.iter().find(|p| p.name == name)
}

/// Why a parameter has no effect on this log with this config (None: it
/// has one and can be tuned).
pub fn applicable(p: &Param, log: &Log, cfg: &Config) -> Option<&'static str> {
    let rcv = cfg.method == Method::RcvEst;
    let any_course = log.gps.iter().any(|g| g.course.is_some());
    let any_speed = log.gps.iter().any(|g| g.speed.is_some());
    match p.name {
        _ if log.gps.is_empty() => Some("the log has no GPS"),
        "gps.sigma_m" if log.gps.iter().all(|g| g.hacc.is_some()) => {
            Some("every fix has its own hacc")
        }
        "nav.position_noise" if !rcv => Some("the thesis method uses thesis.position_noise"),
        "thesis.position_noise" if rcv => Some("only the thesis method uses it"),
        "nav.gps_bias_sd_m" | "nav.gps_bias_tau_s" if !cfg.nav.gps_bias => {
            Some("nav.gps_bias is off")
        }
        "measurement.course_deg" | "measurement.course_speed_m_s"
            if !cfg.gps.use_course || !any_course =>
        {
            Some("no GPS course is used")
        }
        "measurement.speed_m_s" if !rcv || !cfg.gps.use_speed || !any_speed => {
            Some("no GPS speed is used")
        }
        "measurement.wheel_m_s" if log.wheels.is_empty() => Some("the log has no wheel speeds"),
        "process.vx" | "process.gyro_bias" | "process.ay_bias" | "process.wheel_scale" if !rcv => {
            Some("not a state of the thesis method")
        }
        "process.gyro_bias" if !cfg.states.gyro_bias => Some("states.gyro_bias is off"),
        "process.ay_bias" if !cfg.states.ay_bias => Some("states.ay_bias is off"),
        "process.wheel_scale" if !cfg.states.wheel_scale => Some("states.wheel_scale is off"),
        _ if !(p.get(cfg).is_finite() && p.get(cfg) > 0.0) => {
            Some("its value is 0 (off); a log-scale search cannot start there")
        }
        _ => None,
    }
}

/// Default bound on the estimator runs of the search: the eleven default
/// parameters converge on the 60 s RAV4 sample in about 300 (≈ 0.1 s each
/// in a release build).
pub const DEFAULT_MAX_EVALS: usize = 300;

/// How to search (the clap-free form of the `tune` options).
#[derive(Debug, Clone, PartialEq)]
pub struct TuneSettings {
    /// What to minimise.
    pub objective: Objective,
    /// Dotted names of the parameters to fit (see [`PARAMS`]); empty =
    /// [`DEFAULT_PARAMS`]. Named parameters that have no effect are skipped
    /// with a note.
    pub params: Vec<String>,
    /// Most estimator runs of the search (the before/after scoring runs are
    /// not counted).
    pub max_evals: usize,
    /// First step of the search, decades of the parameter (0.5 = ×3.16).
    pub initial_step_decades: f64,
    /// The search ends when the step falls below this, decades (0.04 = ×1.1).
    pub min_step_decades: f64,
}

impl Default for TuneSettings {
    fn default() -> Self {
        TuneSettings {
            objective: Objective::Innovations,
            params: Vec::new(),
            max_evals: DEFAULT_MAX_EVALS,
            initial_step_decades: 0.5,
            min_step_decades: 0.04,
        }
    }
}

/// One fitted parameter.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParamFit {
    pub name: String,
    pub unit: String,
    /// Value in the base config.
    pub before: f64,
    /// Value in the tuned config.
    pub after: f64,
    /// True when the fitted value sits on a search bound.
    pub at_bound: bool,
}

/// Scores of one config (the objective's and the others that could be computed).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Scores {
    /// Negative log-likelihood per GPS innovation of the forward filters, nats.
    pub innovation_nll: f64,
    /// Number of innovations in it.
    pub innovations: usize,
    /// Mean NIS per degree of freedom per sensor (forward filters, all
    /// innovations, accepted or not); about 1 when consistent.
    pub nis_per_dof: BTreeMap<String, f64>,
    /// Position RMS against the reference, configured method, m.
    pub rms_m: Option<f64>,
    /// CEP50 against the reference, m.
    pub cep50_m: Option<f64>,
    /// Mean NEES of the position (about 2 when consistent).
    pub nees_mean: Option<f64>,
}

/// A named parameter that was not fitted.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Skipped {
    pub name: String,
    /// Why it has no effect here.
    pub reason: String,
}

/// What the fit did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TuneReport {
    pub objective: Objective,
    /// What `score_before` / `score_after` are.
    pub score_name: String,
    pub score_before: f64,
    pub score_after: f64,
    pub before: Scores,
    pub after: Scores,
    /// The fitted parameters, in search order.
    pub params: Vec<ParamFit>,
    /// Named parameters not fitted, with the reason.
    pub skipped: Vec<Skipped>,
    /// Estimator runs of the search.
    pub evaluations: usize,
    /// True when the search ended because the step became small, false when
    /// `max_evals` ran out.
    pub converged: bool,
    /// GPS latency held during the search and written into the tuned config, s.
    pub gps_latency_s: f64,
}

/// Negative log-likelihood of innovations (sum, count) and the mean NIS per
/// dof per sensor; innovations without a finite NIS or ln det S are left out.
pub fn innovation_score(
    innovations: &[Innovation],
    gate_per_dof: f64,
) -> (f64, usize, BTreeMap<String, f64>) {
    let ln2pi = (2.0 * std::f64::consts::PI).ln();
    let mut sum = 0.0;
    let mut n = 0;
    let mut nis: BTreeMap<String, (f64, usize)> = BTreeMap::new();
    for i in innovations {
        if !(i.nis.is_finite() && i.ln_det_s.is_finite()) || i.dof == 0 {
            continue;
        }
        let m = i.dof as f64;
        sum += 0.5 * (robust(i.nis, gate_per_dof * m) + i.ln_det_s + m * ln2pi);
        n += 1;
        let e = nis.entry(i.sensor.to_string()).or_default();
        e.0 += i.nis / m;
        e.1 += 1;
    }
    let means = nis
        .into_iter()
        .map(|(k, (s, c))| (k, s / c.max(1) as f64))
        .collect();
    (sum, n, means)
}

/// The evaluation context shared by every run of the search.
struct Ctx<'a> {
    log: &'a Log,
    vehicle: &'a Vehicle,
    reference: Option<&'a [RefSample]>,
}

impl Ctx<'_> {
    /// Accuracy (rms, cep50, nees) of a config against the reference.
    fn accuracy(&self, cfg: &Config) -> Result<Option<(f64, f64, Option<f64>)>> {
        let Some(reference) = self.reference else {
            return Ok(None);
        };
        let est = estimate_as_configured(self.log, self.vehicle, cfg)?;
        let ev = evaluate(
            &TrackPoint::from_estimates(&est.rows, Some(est.frame.heading0())),
            reference,
            &CepOptions::default(),
        )?;
        let a = ev.accuracy;
        Ok(Some((a.rms_m, a.cep50_m, a.nees_mean)))
    }

    /// The forward-filter innovation score of a config.
    fn innovations(&self, cfg: &Config) -> Result<(f64, usize, BTreeMap<String, f64>)> {
        let mut fwd = cfg.clone();
        fwd.smooth = false;
        let est = estimate_as_configured(self.log, self.vehicle, &fwd)?;
        Ok(innovation_score(&est.innovations, cfg.gps.gate_nis_per_dof))
    }

    /// The objective's value (lower is better); +∞ when the run fails.
    fn objective(&self, o: Objective, cfg: &Config) -> f64 {
        let v = match o {
            Objective::Innovations => self.innovations(cfg).ok().map(|(s, _, _)| s),
            Objective::Truth => self.accuracy(cfg).ok().flatten().map(|a| a.0),
        };
        v.filter(|v| v.is_finite()).unwrap_or(f64::INFINITY)
    }

    fn scores(&self, cfg: &Config) -> Result<Scores> {
        let (sum, n, nis) = self.innovations(cfg)?;
        let acc = self.accuracy(cfg)?;
        Ok(Scores {
            innovation_nll: sum / n.max(1) as f64,
            innovations: n,
            nis_per_dof: nis,
            rms_m: acc.map(|a| a.0),
            cep50_m: acc.map(|a| a.1),
            nees_mean: acc.and_then(|a| a.2),
        })
    }
}

/// Fits the noise parameters of `base` to the log; returns the tuned config
/// (the base with the fitted values and `gps.latency_s` fixed at the
/// latency of the fit) and the report. `reference` is needed
/// for [`Objective::Truth`] and, when given, adds the accuracy to the
/// report's scores for either objective.
pub fn tune(
    log: &Log,
    vehicle: &Vehicle,
    base: &Config,
    reference: Option<&[RefSample]>,
    s: &TuneSettings,
) -> Result<(Config, TuneReport)> {
    tune_with_progress(log, vehicle, base, reference, s, &mut |_| {})
}

/// [`tune`], telling `progress` the fraction of the search done after each
/// estimator run: the scoring run before the search, each evaluation, and
/// the scoring run after it, out of `s.max_evals` + 2 runs. The fractions
/// never decrease and the last call is 1 (a search that converges before
/// `max_evals` jumps to 1 when it ends). No call when the settings are
/// refused.
pub fn tune_with_progress(
    log: &Log,
    vehicle: &Vehicle,
    base: &Config,
    reference: Option<&[RefSample]>,
    s: &TuneSettings,
    progress: &mut dyn FnMut(f64),
) -> Result<(Config, TuneReport)> {
    base.validate()
        .map_err(|m| Error::Settings(format!("invalid base configuration: {m}")))?;
    if s.objective == Objective::Truth && reference.is_none_or(|r| r.len() < 2) {
        return Err(Error::Settings(
            "the truth objective needs a reference with at least two samples".into(),
        ));
    }
    if log.gps.is_empty() {
        return Err(Error::BadLog {
            path: log.source.clone().into(),
            message: "tuning needs GPS fixes (the innovations and the fit are GPS-based)".into(),
        });
    }
    if !(s.initial_step_decades > 0.0
        && s.min_step_decades > 0.0
        && s.min_step_decades <= s.initial_step_decades)
    {
        return Err(Error::Settings(
            "the search steps must be positive, the minimum not above the first".into(),
        ));
    }
    let names: Vec<String> = if s.params.is_empty() {
        DEFAULT_PARAMS.iter().map(|n| n.to_string()).collect()
    } else {
        s.params.clone()
    };
    let mut chosen: Vec<&'static Param> = Vec::new();
    let mut skipped = Vec::new();
    for n in &names {
        let p = param(n).ok_or_else(|| {
            let known: Vec<&str> = PARAMS.iter().map(|p| p.name).collect();
            Error::Settings(format!(
                "unknown parameter `{n}` (known: {})",
                known.join(", ")
            ))
        })?;
        if chosen.iter().any(|c| c.name == p.name) {
            continue;
        }
        match applicable(p, log, base) {
            Some(why) => skipped.push(Skipped {
                name: n.clone(),
                reason: why.to_string(),
            }),
            None => chosen.push(p),
        }
    }

    let ctx = Ctx {
        log,
        vehicle,
        reference,
    };
    // Hold the latency: estimate it once with the base config.
    let mut work = base.clone();
    let latency = match base.gps.latency_s {
        Some(l) => l,
        None => estimate_as_configured(log, vehicle, base)?.gps_latency_s,
    };
    work.gps.latency_s = Some(latency);

    let before = ctx.scores(&work)?;
    // Runs out of: before, at most `max_evals` evaluations, after.
    let total = (s.max_evals + 2) as f64;
    progress(1.0 / total);
    // Search on u = log10 θ, clamped into the bounds.
    let bounds: Vec<(f64, f64)> = chosen
        .iter()
        .map(|p| (p.lo.log10(), p.hi.log10()))
        .collect();
    let mut u: Vec<f64> = chosen
        .iter()
        .zip(&bounds)
        .map(|(p, (lo, hi))| p.get(&work).log10().clamp(*lo, *hi))
        .collect();
    let config_at = |u: &[f64]| {
        let mut c = work.clone();
        for (p, ui) in chosen.iter().zip(u) {
            p.set(&mut c, 10f64.powf(*ui));
        }
        c
    };
    let mut evals = 0usize;
    let mut best = ctx.objective(s.objective, &config_at(&u));
    evals += 1;
    progress((1 + evals) as f64 / total);
    let mut step = s.initial_step_decades;
    let mut converged = chosen.is_empty();
    'search: while !chosen.is_empty() {
        let mut improved = false;
        for i in 0..chosen.len() {
            // A step along ±u[i]; once one pays, keep going that way while
            // it pays, and leave the other direction untried.
            for dir in [1.0, -1.0] {
                let mut moved = false;
                loop {
                    let cand = (u[i] + dir * step).clamp(bounds[i].0, bounds[i].1);
                    if (cand - u[i]).abs() < 1e-12 {
                        break;
                    }
                    if evals >= s.max_evals {
                        break 'search;
                    }
                    let mut trial = u.clone();
                    trial[i] = cand;
                    let f = ctx.objective(s.objective, &config_at(&trial));
                    evals += 1;
                    progress((1 + evals) as f64 / total);
                    if f < best - 1e-9 * best.abs().max(1.0) {
                        best = f;
                        u = trial;
                        moved = true;
                    } else {
                        break;
                    }
                }
                if moved {
                    improved = true;
                    break;
                }
            }
        }
        if !improved {
            step *= 0.5;
            if step < s.min_step_decades {
                converged = true;
                break;
            }
        }
    }

    let tuned_work = config_at(&u);
    let after = ctx.scores(&tuned_work)?;
    progress(1.0);
    let mut tuned = base.clone();
    tuned.gps.latency_s = Some(latency);
    let mut params = Vec::new();
    for ((p, ui), (lo, hi)) in chosen.iter().zip(&u).zip(&bounds) {
        let v = p.get(&tuned_work);
        params.push(ParamFit {
            name: p.name.to_string(),
            unit: p.unit.to_string(),
            before: p.get(base),
            after: v,
            at_bound: (ui - lo).abs() < 1e-9 || (ui - hi).abs() < 1e-9,
        });
        p.set(&mut tuned, v);
    }
    // The fitted values are the run: `fuse --config` takes them as they are.
    tuned.gps.auto_repair = false;
    tuned
        .validate()
        .map_err(|m| Error::Settings(format!("the tuned configuration is invalid: {m}")))?;
    let pick = |sc: &Scores| match s.objective {
        Objective::Innovations => sc.innovation_nll,
        Objective::Truth => sc.rms_m.unwrap_or(f64::NAN),
    };
    let report = TuneReport {
        objective: s.objective,
        score_name: s.objective.score_name().to_string(),
        score_before: pick(&before),
        score_after: pick(&after),
        before,
        after,
        params,
        skipped,
        evaluations: evals,
        converged,
        gps_latency_s: latency,
    };
    Ok((tuned, report))
}

/// The tuned config as a TOML file: a `#` comment header saying how it was
/// made (`made_from`: the log and options, one line each), then the whole
/// config, which `fuse --config` reads back as it is.
pub fn to_toml_with_header(cfg: &Config, report: &TuneReport, made_from: &[String]) -> String {
    let mut h = String::new();
    h.push_str(&format!(
        "# rcv-est {} tune: noise parameters fitted to a log.\n",
        env!("CARGO_PKG_VERSION")
    ));
    for line in made_from {
        h.push_str(&format!("# {line}\n"));
    }
    h.push_str(&format!(
        "# objective: {}, {}: {:.6} before → {:.6} after, {} evaluations{}\n",
        report.objective.name(),
        report.score_name,
        report.score_before,
        report.score_after,
        report.evaluations,
        if report.converged {
            ""
        } else {
            " (stopped at --max-evals)"
        }
    ));
    if let (Some(a), Some(b)) = (report.before.rms_m, report.after.rms_m) {
        h.push_str(&format!(
            "# position RMS against the reference: {a:.4} m before → {b:.4} m after\n"
        ));
    }
    for p in &report.params {
        h.push_str(&format!(
            "# {}: {} → {} {}{}\n",
            p.name,
            fmt_value(p.before),
            fmt_value(p.after),
            p.unit,
            if p.at_bound {
                " (at a search bound)"
            } else {
                ""
            }
        ));
    }
    h.push_str(&format!(
        "# gps.latency_s fixed at the {:.4} s the noises were fitted with\n\n",
        report.gps_latency_s
    ));
    h + &cfg.to_toml()
}

/// A parameter value with four significant digits.
pub fn fmt_value(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let mag = v.abs().log10().floor() as i32;
    if (-3..5).contains(&mag) {
        format!("{:.*}", (3 - mag).max(0) as usize, v)
    } else {
        format!("{v:.3e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn robust_loss_is_continuous_and_grows() {
        let c = 13.8;
        assert!((robust(c, c) - c).abs() < 1e-12);
        assert!((robust(c + 1e-9, c) - c).abs() < 1e-6);
        // Beyond c it grows like 2√(c q): at q = 4c, 4c − c = 3c.
        assert!((robust(4.0 * c, c) - 3.0 * c).abs() < 1e-9);
        assert_eq!(robust(2.0, c), 2.0);
    }

    #[test]
    fn every_param_reads_and_writes_its_field() {
        for p in PARAMS {
            let mut c = Config::default();
            p.set(&mut c, 0.123);
            assert_eq!(p.get(&c), 0.123, "{}", p.name);
            assert!(p.lo > 0.0 && p.lo < p.hi, "{}", p.name);
            // The TOML name is the field: the value appears under its table.
            let (table, field) = p.name.split_once('.').unwrap();
            let text = c.to_toml();
            let section = text.split(&format!("[{table}]")).nth(1).unwrap();
            assert!(section.contains(&format!("{field} = 0.123")), "{}", p.name);
        }
        for n in DEFAULT_PARAMS {
            assert!(param(n).is_some(), "{n}");
        }
    }

    #[test]
    fn innovation_score_by_hand() {
        let inn = |sensor, nis, dof, ln_det_s| Innovation {
            t: 0.0,
            sensor,
            nis,
            dof,
            accepted: true,
            ln_det_s,
        };
        let l2p = (2.0 * std::f64::consts::PI).ln();
        // 1 dof, ν = 1, S = 1: ½(1 + 0 + ln 2π). 2 dof, NIS 4 (≤ c = 6.9·2),
        // S = 2·I: ½(4 + 2 ln 2 + 2 ln 2π). 2 dof, NIS 4c: ρ = 3c.
        // NaN NIS: left out.
        let c = 13.8;
        let v = [
            inn("gps_speed", 1.0, 1, 0.0),
            inn("gps", 4.0, 2, 2.0 * 2f64.ln()),
            inn("gps", 4.0 * c, 2, 0.0),
            inn("gps", f64::NAN, 2, 0.0),
        ];
        let (sum, n, nis) = innovation_score(&v, 6.9);
        let want = 0.5 * (1.0 + l2p)
            + 0.5 * (4.0 + 2.0 * 2f64.ln() + 2.0 * l2p)
            + 0.5 * (3.0 * c + 2.0 * l2p);
        assert_eq!(n, 3);
        assert!((sum - want).abs() < 1e-9, "{sum} vs {want}");
        assert!((nis["gps"] - 0.5 * (4.0 + 4.0 * c) / 2.0).abs() < 1e-9);
        assert!((nis["gps_speed"] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn values_print_with_four_digits() {
        assert_eq!(fmt_value(2.0), "2.000");
        assert_eq!(fmt_value(0.05), "0.05000");
        assert_eq!(fmt_value(60.0), "60.00");
        assert_eq!(fmt_value(1e-5), "1.000e-5");
    }
}
