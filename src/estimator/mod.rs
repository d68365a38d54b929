//! The estimation pipeline (thesis section 3.3), pure: a [`Log`], a
//! [`Vehicle`] and a [`Config`] in, estimates out.
//!
//! 1. pre-processing (bank correction, frames, units) — [`preprocess`];
//! 2. the dynamics UKF over the vehicle model — [`dynamics`];
//! 3. the GPS latency, when not configured: the fixes aligned with the dead
//!    reckoning of a course-blind smoothed pass — [`latency`] (then step 2
//!    again with it);
//! 4. the navigation KF: dead reckoning corrected by GPS — [`nav`];
//! 5. with smoothing, RTS backward passes in steps 2 and 4.
pub mod dynamics;
pub mod history;
pub mod latency;
pub mod mounting;
pub mod nav;
pub mod no_steering;
pub mod preprocess;
pub mod repair;
pub mod streams;
pub mod vehicle_model;

use std::sync::Arc;

use crate::config::{Config, Method};
use crate::error::{Error, Result};
use crate::log::Log;
use crate::trajectory::StateRow;
use crate::vehicle::Vehicle;

pub use dynamics::Innovation;
pub use streams::Streams;

/// The warning of a log without fixes (both fuse paths).
pub const NO_GPS_WARNING: &str = "no GPS: dead reckoning only, position from the start point; \
     x, y are metres from it in the Local frame and lat/lon are left empty (not georeferenced; \
     --truth anchors the start to the reference); the \
     wheel scale is not observable and stays at its prior (reported as null)";

/// [`NO_GPS_WARNING`] when the log has a reference: dead reckoning starts
/// at the reference's point and heading nearest the log's first stamp.
pub const NO_GPS_ANCHORED_WARNING: &str = "no GPS: dead reckoning only, started at the \
     reference's first point and heading (lat/lon anchored to the reference, not measured); the \
     wheel scale is not observable and stays at its prior (reported as null)";

/// Longest delay of the fixes' course and speed searched, s (phones: 1–1.5 s).
pub const VELOCITY_LATENCY_MAX_S: f64 = 2.0;

/// Standard error up to which the speed's own fitted delay is applied to
/// the course and speed, s.
pub const VELOCITY_LATENCY_SD_MAX_S: f64 = 0.05;

/// The speed's own delay is applied to the course and speed only when it
/// differs from the positions' by more than this, s: a phone's second, not
/// a u-blox's 0.09 s (measured on the bundled RAV4 log: applying its 0.17 s
/// against the positions' 0.08 s made the track 0.493 m RMS instead of
/// 0.481 m; on simulated phone logs with a 1 s lag it took the mean RMS over
/// the raw fixes from 0.67 to 0.60).
pub const VELOCITY_LATENCY_MIN_EXTRA_S: f64 = 0.25;

/// Standard error above which an estimated GPS latency is reported as
/// poorly determined, s (a 0.1 s error is 2 m along track at 20 m/s).
pub const LATENCY_SD_WARN_S: f64 = 0.1;

/// Sensor errors and latency found in the log (SPEC section 4, `estimated`).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct SensorErrors {
    /// s; None when configured rather than estimated.
    pub gps_latency_s: Option<f64>,
    /// Standard error of `gps_latency_s` under the GPS error model, s.
    pub gps_latency_sd_s: Option<f64>,
    /// The delay of the fixes' speed over ground alone, s, with its
    /// standard error: a diagnostic for `gps.latency_from_speed` (which
    /// assumes it equals the positions' delay). None when the latency is
    /// configured or the fixes carry no speed.
    pub gps_speed_latency_s: Option<f64>,
    pub gps_speed_latency_sd_s: Option<f64>,
    /// Effective rolling radius over the nominal tyre radius, with its 1-σ.
    pub wheel_scale: Option<f64>,
    pub wheel_scale_sd: Option<f64>,
    /// rad/s, with its 1-σ.
    pub gyro_bias_rad_s: Option<f64>,
    pub gyro_bias_sd_rad_s: Option<f64>,
    /// m/s², with its 1-σ.
    pub ay_bias_m_s2: Option<f64>,
    pub ay_bias_sd_m_s2: Option<f64>,
}

impl SensorErrors {
    /// The `estimated` entries of a run: the latency fits, and the sensor
    /// errors of the run's last state `last` (the last sample of its
    /// [`history`], which combines the two blocks' estimates), None where
    /// the run does not estimate them.
    pub fn of_run(fits: &LatencyFits, last: Option<&history::SensorErrorSample>) -> Self {
        let at = |f: fn(&history::SensorErrorSample) -> f64| last.map(f).filter(|v| v.is_finite());
        SensorErrors {
            gps_latency_s: fits.fixes.map(|f| f.latency_s),
            gps_latency_sd_s: fits.fixes.map(|f| f.sd_s),
            gps_speed_latency_s: fits.speed.map(|f| f.latency_s),
            gps_speed_latency_sd_s: fits.speed.map(|f| f.sd_s),
            wheel_scale: at(|x| x.wheel_scale),
            wheel_scale_sd: at(|x| x.sd_wheel_scale),
            gyro_bias_rad_s: at(|x| x.gyro_bias_rad_s),
            gyro_bias_sd_rad_s: at(|x| x.sd_gyro_bias_rad_s),
            ay_bias_m_s2: at(|x| x.ay_bias_m_s2),
            ay_bias_sd_m_s2: at(|x| x.sd_ay_bias_m_s2),
        }
    }
}

/// The configuration the navigation KF runs with: `cfg`, with the thesis
/// pipeline's own position noise for `--method thesis`.
pub fn nav_config(cfg: &Config) -> Config {
    let mut c = cfg.clone();
    if cfg.method == Method::Thesis {
        c.nav.position_noise = cfg.thesis.position_noise;
    }
    c
}

/// Prior σ of the navigation KF's speed-scale error δs when the dynamics
/// block has speed evidence of its own (the GPS speed over ground): what
/// is left is that speed's own scale error and lag, dimensionless. (Over
/// `rcv-est eval --no-real` and `docs/real_logs.sh`: 0.01 cost the
/// simulated manoeuvres up to 2.6 % in position; 0.003 cost the RAV4 u-blox
/// log 2.7 %; 0.006 neither more than 2.2 %.)
pub const NAV_SCALE_SD_WITH_SPEED: f64 = 0.006;

/// Where the speed scale is estimated (see [`speed_scale_plan`]).
#[derive(Debug, Clone)]
pub struct SpeedScalePlan {
    /// The configuration the dynamics block runs with.
    pub dynamics: Config,
    /// Prior σ of the navigation KF's speed-scale error δs, dimensionless.
    pub nav_scale_sd: f64,
    /// The scale comes from the fixes' positions (no speed evidence in the
    /// dynamics block): the output velocities are (1 + δs) × the dynamics
    /// block's. Otherwise the dynamics block's own are better and δs only
    /// corrects the dead reckoning.
    pub from_positions: bool,
}

/// Where the speed scale is estimated, given whether the fixes carry a
/// speed over ground (`has_speed`).
///
/// With a GPS speed (and `gps.use_speed`) the dynamics UKF estimates the
/// wheel scale from it, and δs only takes up what is left. Without one,
/// the UKF's wheel scale is observable only through the lateral
/// accelerometer (a_y ≈ v_x r), which a mounting offset, a roll or a
/// vehicle file that does not fit the car pull by tens of percent (the
/// RAV4 log without its speed column drifted to 0.83): it is held at its
/// prior, and the fixes' positions estimate the scale through δs, with the
/// wheel scale's prior σ.
pub fn speed_scale_plan(cfg: &Config, has_speed: bool) -> SpeedScalePlan {
    let mut dyn_cfg = cfg.clone();
    if has_speed && cfg.gps.use_speed {
        return SpeedScalePlan {
            dynamics: dyn_cfg,
            nav_scale_sd: NAV_SCALE_SD_WITH_SPEED,
            from_positions: false,
        };
    }
    let sd = if cfg.method == Method::RcvEst && !cfg.states.wheel_scale {
        // Told the wheel scale is known: δs keeps only the small remainder.
        NAV_SCALE_SD_WITH_SPEED
    } else {
        cfg.initial.wheel_scale
    };
    dyn_cfg.states.wheel_scale = false;
    SpeedScalePlan {
        dynamics: dyn_cfg,
        nav_scale_sd: sd,
        from_positions: true,
    }
}

/// Largest initial heading 1-σ taken from the fixes, rad: beyond it the
/// direction says next to nothing.
const HEADING0_SD_MAX_RAD: f64 = 1.0;

/// The dynamics' initial heading σ `initial.yaw`, widened to the σ of an
/// initial heading taken from two fixes ([`preprocess::Prepared::heading0_sd`]
/// × `gps.hacc_scale`). Without courses nothing in the dynamics block
/// corrects ψ, and its σ_ψ is the navigation KF's prior on the heading error
/// δψ: a prior narrower than the real error made the positions explain the
/// rest as a yaw-rate error (a phone-grade log: 53° off, a gyro bias of
/// −0.0078 rad/s fitted against a true −0.0003).
pub fn widen_heading_prior(dyn_cfg: &mut Config, heading0_sd: Option<f64>) {
    if let Some(sd) = heading0_sd {
        let sd = (sd * dyn_cfg.gps.hacc_scale).min(HEADING0_SD_MAX_RAD);
        dyn_cfg.initial.yaw = dyn_cfg.initial.yaw.max(sd);
    }
}

/// Whether any fix carries a speed over ground.
fn has_gps_speed(gps: &[preprocess::GpsIn]) -> bool {
    gps.iter().any(|g| g.speed.is_some())
}

/// The warnings for the dynamics UKF's covariance repairs and numerically
/// rejected steps, when there were any.
pub fn push_dynamics_warnings(warnings: &mut Vec<String>, repairs: u64, rejected_steps: u64) {
    if repairs > 0 {
        warnings.push(format!(
            "{} in the dynamics UKF",
            crate::log::count_text(repairs, "covariance repair", "covariance repairs")
        ));
    }
    if rejected_steps > 0 {
        warnings.push(format!(
            "{} rejected for numerical reasons",
            crate::log::count_text(rejected_steps, "dynamics step", "dynamics steps")
        ));
    }
}

/// What the estimator produced.
#[derive(Debug, Clone)]
pub struct EstimatorOutput {
    /// One row per IMU sample.
    pub rows: Vec<StateRow>,
    /// GPS innovations of both blocks.
    pub innovations: Vec<Innovation>,
    pub estimated: SensorErrors,
    /// Latency applied to the fixes, s (configured or estimated).
    pub gps_latency_s: f64,
    /// Latency applied to the fixes' course and speed, s.
    pub gps_velocity_latency_s: f64,
    /// Rejected GPS fixes: (index in the log's GPS stream, its time stamp).
    pub rejected_fixes: Vec<(usize, f64)>,
    /// Human-readable notes (no GPS, repairs, ...).
    pub warnings: Vec<String>,
    /// Covariance repairs and numerically rejected steps of the dynamics UKF.
    pub repairs: u64,
    pub rejected_steps: u64,
    /// Name of the filter, for the summary.
    pub filter: String,
    /// The Local frame of the rows (eq. 3.3).
    pub frame: crate::geo::LocalFrame,
    /// The sensor errors over time ([`history`]).
    pub sensor_errors: Vec<history::SensorErrorSample>,
    /// What the self-repair changed from the configuration
    /// ([`repair::estimate_repaired`]); None when the configured run stood.
    pub repair: Option<String>,
    /// The configuration the output was made with when the self-repair
    /// changed it (the fixes' σ, the GPS course and speed, the GPS bias σ):
    /// the self-checks read the fixes' σ from it. None when the configured
    /// run stood.
    pub ran_config: Option<Box<Config>>,
}

/// Runs the whole pipeline on one log: [`estimate_as_configured`], and,
/// when that run disagrees with its own fixes, the self-repair of
/// [`repair`] (unless `gps.auto_repair` is off).
pub fn estimate(log: &Log, vehicle: &Vehicle, cfg: &Config) -> Result<EstimatorOutput> {
    estimate_prepared(log, prepare_for(log, vehicle, cfg), vehicle, cfg)
}

/// [`estimate`] on streams already pre-processed: `prep` is
/// [`prepare_for`]`(log, vehicle, cfg)` of the whole log, and past it the
/// estimator reads only the log's fixes and its source, so that a caller
/// may free the log's other streams first
/// ([`crate::log::Log::release_sensor_streams`]): on a long log they are
/// the larger part of the memory.
pub fn estimate_prepared(
    log: &Log,
    prep: Arc<preprocess::Prepared>,
    vehicle: &Vehicle,
    cfg: &Config,
) -> Result<EstimatorOutput> {
    let out = repair::estimate_repaired(log, prep, vehicle, cfg);
    // The smoothed passes hand a store's memory on to the next one; the
    // run's last leaves it behind.
    crate::filter::smoother::release_spare();
    out
}

/// The pre-processed streams of `log` for `vehicle`, with `cfg`'s road
/// bank and minimum speed (the only parts of the configuration that
/// pre-processing reads, and ones no variant of the self-repair changes):
/// made once per log and shared by every pass over it.
pub fn prepare_for(log: &Log, vehicle: &Vehicle, cfg: &Config) -> Arc<preprocess::Prepared> {
    Arc::new(preprocess::prepare(
        log,
        vehicle,
        cfg.road.bank_rad,
        cfg.measurement.min_speed_m_s,
    ))
}

/// [`prepare_for`], freeing each of the log's IMU, wheel and steering
/// streams once pre-processed ([`preprocess::prepare_releasing`]).
pub fn prepare_releasing(
    log: &mut Log,
    vehicle: &Vehicle,
    cfg: &Config,
) -> Arc<preprocess::Prepared> {
    let (bank, vmin) = (cfg.road.bank_rad, cfg.measurement.min_speed_m_s);
    Arc::new(preprocess::prepare_releasing(log, vehicle, bank, vmin))
}

/// Runs the whole pipeline on one log with `cfg` as it is.
pub fn estimate_as_configured(
    log: &Log,
    vehicle: &Vehicle,
    cfg: &Config,
) -> Result<EstimatorOutput> {
    let streams = Streams::held(prepare_for(log, vehicle, cfg));
    estimate_as_configured_on(log, &streams, vehicle, cfg)
}

/// [`estimate_as_configured`] on the log's shared pre-processed streams
/// `prep` ([`prepare_for`], held or spilled: [`Streams`]).
pub fn estimate_as_configured_on(
    log: &Log,
    prep: &Streams,
    vehicle: &Vehicle,
    cfg: &Config,
) -> Result<EstimatorOutput> {
    estimate_prefitted(log, vehicle, prefit_on(log, prep, vehicle, cfg, false)?)
}

/// Steps 1 and 3 of the pipeline for one log: the configuration it runs
/// with, its pre-processed streams, the latency fits and the warnings so
/// far. [`estimate_prefitted`] runs the rest; the self-repair starts its
/// probe from the latency known here, beside the configured run.
#[derive(Debug, Clone)]
pub struct Prefit {
    /// `cfg`, without the tyre model for a log without steering.
    pub cfg: Config,
    /// The pre-processed streams, shared by every pass over the log.
    pub prep: Streams,
    /// The latency fits (empty when `gps.latency_s` is configured).
    pub fits: LatencyFits,
    /// Notes so far (no wheels, no steering, no GPS, the latency fit).
    pub warnings: Vec<String>,
    /// The filtered states of the latency fit's course-blind pass, when
    /// [`prefit_on`] was asked for them (`keep_blind`) and the latency was fitted
    /// (else empty): the self-repair's probe runs its navigation KF on them.
    pub blind_forward: Vec<dynamics::DynState>,
}

impl Prefit {
    /// The latency applied to the fixes, s: configured, else estimated,
    /// else 0.
    pub fn latency_s(&self) -> f64 {
        self.cfg
            .gps
            .latency_s
            .unwrap_or(self.fits.fixes.map_or(0.0, |f| f.latency_s))
    }

    /// The latency applied to the fixes' course and speed, s.
    pub fn velocity_latency_s(&self) -> f64 {
        velocity_latency(&self.cfg, &self.fits, self.latency_s())
    }
}

/// [`Prefit`] of one log with `cfg`; an error for a log without two IMU
/// samples.
pub fn prefit(log: &Log, vehicle: &Vehicle, cfg: &Config) -> Result<Prefit> {
    let streams = Streams::held(prepare_for(log, vehicle, cfg));
    prefit_on(log, &streams, vehicle, cfg, false)
}

/// [`prefit`] on the log's shared pre-processed streams `prep`
/// ([`prepare_for`]; its streams stand for the log's, which may have been
/// freed), keeping the filtered states of the latency fit's course-blind
/// pass ([`Prefit::blind_forward`]) when `keep_blind`.
pub fn prefit_on(
    log: &Log,
    streams: &Streams,
    vehicle: &Vehicle,
    cfg: &Config,
    keep_blind: bool,
) -> Result<Prefit> {
    // Pre-processing keeps one entry per IMU, wheel, steering sample and fix.
    let prep = streams.head();
    if streams.imu_len() < 2 {
        return Err(Error::BadLog {
            path: log.source.clone().into(),
            message:
                "the estimator needs an IMU stream (imu.csv or /imu) with at least two samples"
                    .into(),
        });
    }
    let mut warnings = Vec::new();
    if streams.wheels_len() == 0 {
        warnings.push("no wheel speeds: vx is propagated from the initial guess only".to_string());
    }
    let cfg = if streams.steer_len() == 0 {
        warnings.push(no_steering::NO_STEERING_WARNING.to_string());
        no_steering::without_tyre_model(cfg)
    } else {
        cfg.clone()
    };
    if prep.gps.is_empty() {
        warnings.push(match prep.anchor {
            Some(a) => format!("{NO_GPS_ANCHORED_WARNING} (t = {:.3} s)", a.t),
            None => NO_GPS_WARNING.to_string(),
        });
    }
    let (fits, blind_forward) = match cfg.gps.latency_s {
        Some(_) => (LatencyFits::default(), Vec::new()),
        None => fit_latency(vehicle, streams, &cfg, &mut warnings, keep_blind)?,
    };
    Ok(Prefit {
        cfg,
        prep: streams.clone(),
        fits,
        warnings,
        blind_forward,
    })
}

/// Steps 2, 4 and 5 of the pipeline on a [`Prefit`] of `log` (of which
/// only the fixes are read).
pub fn estimate_prefitted(log: &Log, vehicle: &Vehicle, pre: Prefit) -> Result<EstimatorOutput> {
    estimate_prefitted_with(log, vehicle, pre, true)
}

/// The GPS innovations of both blocks of a run of `log` with `cfg` as it
/// is, on its shared pre-processed streams `prep` ([`prepare_for`]),
/// without its rows (what the self-repair's variants are scored on).
pub fn estimate_innovations(
    log: &Log,
    prep: &Streams,
    vehicle: &Vehicle,
    cfg: &Config,
) -> Result<Vec<Innovation>> {
    let pre = prefit_on(log, prep, vehicle, cfg, false)?;
    Ok(estimate_prefitted_with(log, vehicle, pre, false)?.innovations)
}

/// [`estimate_prefitted`]; with `with_rows` false the output has no rows
/// (and the navigation KF keeps no per-state outputs to make them of).
fn estimate_prefitted_with(
    log: &Log,
    vehicle: &Vehicle,
    pre: Prefit,
    with_rows: bool,
) -> Result<EstimatorOutput> {
    let latency = pre.latency_s();
    let velocity_latency = pre.velocity_latency_s();
    let Prefit {
        cfg,
        prep,
        fits,
        mut warnings,
        ..
    } = pre;
    let cfg = &cfg;
    // This pass's own copy when the streams are spilled; dropped by the
    // dynamics pass once its forward filter has read it.
    let prep = prep.load()?;
    let gps = latency::shift(&prep.gps, latency);
    // The dynamics block reads only the course and speed of a fix: the
    // fixes as shifted, unless the course and speed have a latency of
    // their own (not a copy: on a long log it is held through the pass).
    let gps_velocity = if velocity_latency == latency {
        std::borrow::Cow::Borrowed(gps.as_slice())
    } else {
        std::borrow::Cow::Owned(latency::shift(&prep.gps, velocity_latency))
    };
    let mut plan = speed_scale_plan(cfg, has_gps_speed(&prep.gps));
    widen_heading_prior(&mut plan.dynamics, prep.heading0_sd);
    let frame = prep.frame;
    let no_steering = prep.steer.is_empty();
    let mut dynrun = dynamics::run_method_on(
        vehicle,
        dynamics::PassStreams::Owned(prep),
        &gps_velocity,
        &plan.dynamics,
        if cfg.smooth {
            dynamics::Smoothing::Full
        } else {
            dynamics::Smoothing::Off
        },
        false,
    )?;
    drop(gps_velocity);
    let out_scale = if plan.from_positions { 1.0 } else { 0.0 };
    // Without fixes the wheel scale is held at its prior: nothing in the
    // log estimates it.
    let which = history::Estimates::of(cfg, !log.gps.is_empty(), plan.from_positions);
    let states = std::mem::take(&mut dynrun.states);
    let (mut rows, sensor_errors, nav_innovations, rejected) = if with_rows && cfg.smooth {
        let nav_in = NavIn {
            vehicle,
            gps: &gps,
            cfg,
            scale_sd: plan.nav_scale_sd,
        };
        smoothed_rows(states, &nav_in, &frame, out_scale, &which)?
    } else {
        let navrun = nav_pass(
            vehicle,
            &states,
            &gps,
            cfg,
            plan.nav_scale_sd,
            cfg.smooth,
            with_rows,
        )?;
        let sensor_errors = history::of_run(&which, &states, &navrun.history);
        let nav::NavRun {
            en,
            cov,
            scale,
            heading,
            innovations,
            rejected,
            ..
        } = navrun;
        let rows = if with_rows {
            let per_state = PerState {
                states,
                en,
                cov,
                scale,
                heading,
            };
            per_state.into_rows(&frame, out_scale)
        } else {
            Vec::new()
        };
        (rows, sensor_errors, innovations, rejected)
    };
    let estimated = SensorErrors::of_run(&fits, sensor_errors.last());
    if no_steering {
        no_steering::blank_side_slip(&mut rows);
    }
    let mut innovations = dynrun.innovations;
    innovations.extend(nav_innovations);
    innovations.sort_by(|a, b| a.t.total_cmp(&b.t));
    push_dynamics_warnings(&mut warnings, dynrun.repairs, dynrun.rejected_steps);
    let rejected_fixes = rejected
        .iter()
        .map(|&i| (i, log.gps.get(i).map(|g| g.t).unwrap_or(f64::NAN)))
        .collect();
    Ok(EstimatorOutput {
        rows,
        innovations,
        estimated,
        gps_latency_s: latency,
        gps_velocity_latency_s: velocity_latency,
        rejected_fixes,
        warnings,
        repairs: dynrun.repairs,
        rejected_steps: dynrun.rejected_steps,
        filter: filter_name(cfg),
        frame,
        sensor_errors,
        repair: None,
        ran_config: None,
    })
}

/// The navigation KF's pass (step 4) over the dynamics states `states` with
/// the fixes `gps` (already shifted by the latency), moved from the antenna
/// to the CoG first ([mounting]); `nav_scale_sd` is the speed-scale plan's
/// prior σ of δs ([`speed_scale_plan`]). Without `points` a forward pass
/// keeps no per-state outputs (its innovations and history only).
fn nav_pass(
    vehicle: &Vehicle,
    states: &[dynamics::DynState],
    gps: &[preprocess::GpsIn],
    cfg: &Config,
    nav_scale_sd: f64,
    smooth: bool,
    points: bool,
) -> Result<nav::NavRun> {
    let gps = mounting::fixes_to_cog(gps, states, vehicle.mounting.gps_antenna_position_m);
    let nav_cfg = nav_config(cfg);
    nav::filter_pass_keeping(states, &gps, &nav_cfg, nav_scale_sd, smooth, points)
}

/// The navigation KF's inputs besides the dynamics states: the fixes
/// (shifted by the latency, at the antenna), the configuration and the
/// prior σ of δs.
struct NavIn<'a> {
    vehicle: &'a Vehicle,
    gps: &'a [preprocess::GpsIn],
    cfg: &'a Config,
    scale_sd: f64,
}

/// The output rows and sensor-error history of a smoothed run, made in the
/// navigation KF's backward pass from its smoothed points and the smoothed
/// dynamics `states` (the rows of [`PerState::into_rows`], bit for bit),
/// with the pass's innovations and rejected fixes. The navigation outputs
/// are never all held, and the states are freed behind the rows
/// ([`RELEASE_BLOCK`]): a long log's peak memory is the states or the rows,
/// not both with the outputs.
#[allow(clippy::type_complexity)]
fn smoothed_rows(
    states: Vec<dynamics::DynState>,
    nav_in: &NavIn,
    frame: &crate::geo::LocalFrame,
    out_scale: f64,
    which: &history::Estimates,
) -> Result<(
    Vec<StateRow>,
    Vec<history::SensorErrorSample>,
    Vec<Innovation>,
    Vec<usize>,
)> {
    let antenna = nav_in.vehicle.mounting.gps_antenna_position_m;
    let fixes = mounting::fixes_to_cog(nav_in.gps, &states, antenna);
    let nav_cfg = nav_config(nav_in.cfg);
    let mut rows = Vec::with_capacity(states.len());
    let mut sensor_errors = Vec::new();
    let run = nav::smoothed_pass_emitting(
        states,
        &fixes,
        &nav_cfg,
        nav_in.scale_sd,
        RELEASE_BLOCK,
        |s, p, kept| {
            let scale = out_scale * p.scale;
            rows.push(estimate_row(frame, s, &p.en, &p.cov, scale, &p.heading));
            if kept {
                sensor_errors.push(history::SensorErrorSample::of(which, s, p));
            }
        },
    )?;
    rows.reverse();
    sensor_errors.reverse();
    Ok((rows, sensor_errors, run.innovations, run.rejected))
}

/// The forward navigation KF's innovations over the dynamics states
/// `states` of a pass with `cfg`, with the pre-processed fixes `gps`
/// shifted by `cfg.gps.latency_s` (0 when unset): what the self-repair
/// scores a variant by ([`repair::position_score`]) when its dynamics
/// states are at hand.
pub fn nav_forward_innovations(
    vehicle: &Vehicle,
    states: &[dynamics::DynState],
    gps: &[preprocess::GpsIn],
    cfg: &Config,
) -> Result<Vec<Innovation>> {
    let shifted = latency::shift(gps, cfg.gps.latency_s.unwrap_or(0.0));
    let plan = speed_scale_plan(cfg, has_gps_speed(gps));
    let sd = plan.nav_scale_sd;
    Ok(nav_pass(vehicle, states, &shifted, cfg, sd, false, false)?.innovations)
}

/// The delay applied to the fixes' course and speed, s: configured, else
/// the speed's own fit when the positions' latency is estimated and the log
/// determines it, else the positions' `latency`.
pub fn velocity_latency(cfg: &Config, fits: &LatencyFits, latency: f64) -> f64 {
    if let Some(l) = cfg.gps.velocity_latency_s {
        return l;
    }
    match (cfg.gps.latency_s, fits.speed) {
        (None, Some(f))
            if f.sd_s <= VELOCITY_LATENCY_SD_MAX_S
                && (f.latency_s - latency).abs() > VELOCITY_LATENCY_MIN_EXTRA_S =>
        {
            f.latency_s
        }
        _ => latency,
    }
}

/// The latency fits of a log (step 3).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LatencyFits {
    /// The fixes' delay, applied to them (positions, or positions and speed
    /// with `gps.latency_from_speed`); None when the log cannot tell (0 s is
    /// then used).
    pub fixes: Option<latency::LatencyFit>,
    /// The speed over ground's delay alone (diagnostic).
    pub speed: Option<latency::LatencyFit>,
}

/// The GPS latency of a log, estimated as [`estimate`] does when
/// `gps.latency_s` is not configured (`cfg.gps.latency_s` is ignored), with
/// the warnings that go with it: for callers that need the latency alone
/// (the streaming forward pass fits it on a prefix of the log). The error:
/// a spilled smoother's temporary file ([`crate::spill`]).
pub fn estimate_latency(
    log: &Log,
    vehicle: &Vehicle,
    cfg: &Config,
) -> Result<(LatencyFits, Vec<String>)> {
    let mut warnings = Vec::new();
    if log.imu.len() < 2 {
        return Ok((LatencyFits::default(), warnings));
    }
    let prep = Streams::held(prepare_for(log, vehicle, cfg));
    let (found, _) = fit_latency(vehicle, &prep, cfg, &mut warnings, false)?;
    Ok((found, warnings))
}

/// Step 3 of the pipeline on pre-processed streams; pushes the warnings of
/// a log that cannot tell or tells poorly (the error: a spilled
/// smoother's temporary file). With `keep_forward`, also the filtered
/// states of its course-blind pass (else an empty vector).
fn fit_latency(
    vehicle: &Vehicle,
    streams: &Streams,
    cfg: &Config,
    warnings: &mut Vec<String>,
    keep_forward: bool,
) -> Result<(LatencyFits, Vec<dynamics::DynState>)> {
    // The latency is estimated on smoothed dynamics that do not use the
    // GPS course: a course taken at the wrong time would lag the heading by
    // r·L and make dead reckoning agree with the lagged fixes. The forward
    // filter's start-up transient would bias it too. The fit reads the
    // smoothed means alone, so their σ are not smoothed.
    // The pass drops its copy of the streams after its forward filter; the
    // fits read the fixes of the streams' head.
    let prep = streams.head();
    let mut blind = speed_scale_plan(cfg, has_gps_speed(&prep.gps)).dynamics;
    blind.gps.use_course = false;
    widen_heading_prior(&mut blind, prep.heading0_sd);
    let mut pass = dynamics::run_method_on(
        vehicle,
        dynamics::PassStreams::Owned(streams.load()?),
        &prep.gps,
        &blind,
        dynamics::Smoothing::Means,
        keep_forward,
    )?;
    // The fits read the smoothed states' dead reckoning alone: the states
    // are freed as it is made.
    let track = latency::DeadReckoning::of_owned(std::mem::take(&mut pass.states));
    let fit = |evidence| {
        latency::estimate_on(
            &track,
            &prep.gps,
            match evidence {
                latency::Evidence::Speed => VELOCITY_LATENCY_MAX_S,
                _ => cfg.gps.latency_max_s,
            },
            &latency::GpsNoise::from_config(cfg),
            evidence,
        )
    };
    let found = fit(if cfg.gps.latency_from_speed {
        latency::Evidence::Both
    } else {
        latency::Evidence::Positions
    });
    let speed = if prep.gps.iter().any(|g| g.speed.is_some()) {
        fit(latency::Evidence::Speed)
    } else {
        None
    };
    if found.is_none() && !prep.gps.is_empty() {
        warnings.push("the log has too little motion to estimate the GPS latency: 0 s used".into());
    }
    if let Some(f) = found.filter(|f| f.sd_s > LATENCY_SD_WARN_S) {
        // Positions too weak to date the fixes are too weak to check that
        // their speed is as late as they are: the user's to say.
        let by_speed = match speed.filter(|_| !cfg.gps.latency_from_speed) {
            Some(s) => format!(
                "; their speed alone dates them to {:.3} s ± {:.3} s: if the receiver \
                 stamps its speed with its positions, set gps.latency_from_speed = true",
                s.latency_s, s.sd_s
            ),
            None => String::new(),
        };
        warnings.push(format!(
            "the GPS latency is poorly determined by this log: {:.3} s ± {:.3} s (1σ); \
             set gps.latency_s (--gps-latency) if it is known{by_speed}",
            f.latency_s, f.sd_s
        ));
    }
    Ok((
        LatencyFits {
            fixes: found,
            speed,
        },
        std::mem::take(&mut pass.forward),
    ))
}

/// What the rows are made of, one entry per dynamics state: the smoothed
/// (or forward) dynamics states and the navigation KF's outputs for them.
struct PerState {
    states: Vec<dynamics::DynState>,
    en: Vec<[f64; 2]>,
    cov: Vec<[f64; 3]>,
    scale: Vec<f64>,
    heading: Vec<nav::HeadingFix>,
}

/// Entries [`PerState::into_rows`] converts between two releases of the
/// inputs' memory.
const RELEASE_BLOCK: usize = 1 << 14;

impl PerState {
    /// The output rows ([`estimate_row`]), in time order. Built from the
    /// last entry to the first while the inputs are cut and their memory
    /// handed back every [`RELEASE_BLOCK`] entries, so that the inputs and
    /// the rows are not all held at once (a long log's peak memory).
    fn into_rows(mut self, frame: &crate::geo::LocalFrame, out_scale: f64) -> Vec<StateRow> {
        let n = self.states.len().min(self.en.len()).min(self.cov.len());
        let n = n.min(self.scale.len()).min(self.heading.len());
        let mut rows = Vec::with_capacity(n);
        for i in (0..n).rev() {
            rows.push(estimate_row(
                frame,
                &self.states[i],
                &self.en[i],
                &self.cov[i],
                out_scale * self.scale[i],
                &self.heading[i],
            ));
            if i % RELEASE_BLOCK == 0 {
                release(&mut self.states, i);
                release(&mut self.en, i);
                release(&mut self.cov, i);
                release(&mut self.scale, i);
                release(&mut self.heading, i);
            }
        }
        rows.reverse();
        rows
    }
}

/// Cuts `v` to `len` entries and returns the memory past them.
fn release<T>(v: &mut Vec<T>, len: usize) {
    v.truncate(len);
    v.shrink_to_fit();
}

/// The output row of one dynamics state `s` with its navigation position
/// `en` (ENU, m), covariance `cov` ([ee, en, nn], m²) and speed-scale error
/// `scale` (the velocities are (1 + scale) × the dynamics block's) and
/// heading correction `heading` (zero when the dynamics' heading is
/// anchored by GPS courses; see `nav`), in the Local frame.
pub fn estimate_row(
    frame: &crate::geo::LocalFrame,
    s: &dynamics::DynState,
    en: &[f64; 2],
    cov: &[f64; 3],
    scale: f64,
    heading: &nav::HeadingFix,
) -> StateRow {
    let k = 1.0 + scale;
    let (sh, ch) = frame.heading0_sin_cos();
    let (x, y) = frame.enu_to_local(en[0], en[1]);
    let (lat, lon) = frame.to_geodetic(x, y);
    // Rotate the ENU covariance into the Local frame: R = [[c, s], [−s, c]].
    let (cee, cen, cnn) = (cov[0], cov[1], cov[2]);
    let vxx = ch * ch * cee + 2.0 * ch * sh * cen + sh * sh * cnn;
    let vyy = sh * sh * cee - 2.0 * ch * sh * cen + ch * ch * cnn;
    let speed = s.vx.hypot(s.vy);
    StateRow {
        t: s.t,
        x,
        y,
        lat,
        lon,
        yaw: crate::geo::wrap_pi(s.psi + heading.dpsi).to_degrees(),
        vx: k * s.vx,
        vy: k * s.vy,
        yaw_rate: s.r + heading.dr,
        beta: if speed > 0.5 { s.vy.atan2(s.vx) } else { 0.0 },
        sd_x: vxx.max(0.0).sqrt(),
        sd_y: vyy.max(0.0).sqrt(),
        sd_yaw: if heading.var > 0.0 {
            heading.var.sqrt()
        } else {
            s.sd_psi
        }
        .to_degrees(),
        sd_vx: k * s.sd_vx,
        sd_vy: k * s.sd_vy,
        sd_yaw_rate: s.sd_r,
    }
}

/// A short description of the filter configuration, for the summary.
pub fn filter_name(cfg: &Config) -> String {
    let method = match cfg.method {
        Method::RcvEst => "rcv-est",
        Method::Thesis => "thesis",
    };
    let model = match cfg.dynamics.model {
        crate::config::BodyModel::DoubleTrack => "double-track",
        crate::config::BodyModel::SingleTrack => "single-track",
    };
    let tyre = match cfg.dynamics.tyre {
        crate::model::TyreModel::Linear => "linear",
        crate::model::TyreModel::MagicFormula => "magic-formula",
    };
    format!(
        "{method}: UKF ({model}, {tyre} tyres) + navigation KF{}{}",
        if cfg.nav.gps_bias {
            " with GPS bias"
        } else {
            ""
        },
        if cfg.smooth { ", RTS-smoothed" } else { "" }
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` dynamics states 10 ms apart whose every output moves.
    fn wavy_states(n: usize) -> Vec<dynamics::DynState> {
        let x = |i: usize, k: f64| (i as f64 * k).sin();
        (0..n)
            .map(|i| dynamics::DynState {
                t: i as f64 * 0.01,
                vx: 8.0 + x(i, 0.001),
                vy: 0.3 * x(i, 0.002),
                r: 0.4 * x(i, 0.003),
                psi: x(i, 0.0005) * 3.0,
                sd_vx: 0.1,
                sd_vy: 0.05 + 0.01 * x(i, 0.1),
                sd_r: 0.01,
                sd_psi: 0.02,
                wheel_scale: 1.0,
                ..Default::default()
            })
            .collect()
    }

    /// The rows built from the last entry to the first, with the inputs
    /// released block by block, are the rows of the plain forward map, in
    /// the same order (over more than two release blocks and a partial one).
    #[test]
    fn rows_built_backwards_with_releases_are_the_forward_rows() {
        let n = 2 * RELEASE_BLOCK + 37;
        let frame = crate::geo::LocalFrame::new(59.65, 17.93, 30.0, 0.4);
        let x = |i: usize, k: f64| (i as f64 * k).sin();
        let per_state = PerState {
            states: wavy_states(n),
            en: (0..n)
                .map(|i| [x(i, 0.01) * 20.0, x(i, 0.011) * 20.0])
                .collect(),
            cov: (0..n).map(|i| [0.5, 0.01 * x(i, 0.2), 0.4]).collect(),
            scale: (0..n).map(|i| 0.01 * x(i, 0.05)).collect(),
            heading: (0..n)
                .map(|i| nav::HeadingFix {
                    dpsi: 0.01 * x(i, 0.07),
                    var: if i % 3 == 0 { 0.0 } else { 1e-4 },
                    dr: 1e-3 * x(i, 0.09),
                })
                .collect(),
        };
        let p = &per_state;
        let forward: Vec<StateRow> = (0..n)
            .map(|i| {
                let k = 0.5 * p.scale[i];
                estimate_row(&frame, &p.states[i], &p.en[i], &p.cov[i], k, &p.heading[i])
            })
            .collect();
        let rows = per_state.into_rows(&frame, 0.5);
        assert_eq!(rows.len(), n);
        assert!(rows == forward, "the same rows, bit for bit, in time order");
    }

    /// The rows and history [`smoothed_rows`] makes in the navigation KF's
    /// backward pass are those of the smoothed [`nav::filter_pass`]'s
    /// columns through [`PerState::into_rows`] and [`history::of_run`],
    /// bit for bit (over more than one release block of states).
    #[test]
    fn rows_made_in_the_backward_pass_are_the_rows_of_the_columns() {
        let n = RELEASE_BLOCK + 501;
        let frame = crate::geo::LocalFrame::new(59.65, 17.93, 30.0, 0.4);
        let x = |i: usize, k: f64| (i as f64 * k).sin();
        let states = wavy_states(n);
        let gps: Vec<preprocess::GpsIn> = (0..n / 10)
            .map(|i| preprocess::GpsIn {
                t: i as f64 * 0.1,
                index: i,
                e: 0.8 * i as f64 + x(i, 0.3),
                n: 5.0 * x(i, 0.01),
                course: None,
                speed: None,
                hacc: Some(0.7),
            })
            .collect();
        let cfg = Config::default();
        let vehicle = Vehicle::rcv();
        let which = history::Estimates::of(&cfg, true, true);
        let nav_in = NavIn {
            vehicle: &vehicle,
            gps: &gps,
            cfg: &cfg,
            scale_sd: 0.01,
        };
        let (rows, hist, inn, rejected) =
            smoothed_rows(states.clone(), &nav_in, &frame, 1.0, &which).expect("a pass");
        let run = nav_pass(&vehicle, &states, &gps, &cfg, 0.01, true, true).expect("a pass");
        let want_hist = history::of_run(&which, &states, &run.history);
        let per_state = PerState {
            states,
            en: run.en,
            cov: run.cov,
            scale: run.scale,
            heading: run.heading,
        };
        let want = per_state.into_rows(&frame, 1.0);
        assert_eq!(rows.len(), n);
        assert!(rows == want, "the same rows, bit for bit, in time order");
        assert!(hist == want_hist, "the same history");
        assert!(inn == run.innovations && rejected == run.rejected);
    }
}
