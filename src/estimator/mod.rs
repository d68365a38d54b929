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
mod rows;
pub mod streams;
pub mod vehicle_model;

use std::sync::Arc;

use crate::config::{Config, Method};
use crate::error::{Error, Result};
use crate::log::Log;
use crate::trajectory::StateRow;
use crate::vehicle::Vehicle;

pub use dynamics::Innovation;
pub use rows::estimate_row;
pub use rows::SpilledRows;
use rows::{smoothed_rows, NavIn, PerState, Rows};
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
    /// One row per IMU sample; empty when they are spilled
    /// ([`EstimatorOutput::spilled_rows`]): read them with
    /// [`EstimatorOutput::for_each_row`].
    pub rows: Vec<StateRow>,
    /// The rows of a long log's smoothed run (one whose pre-processed
    /// streams spill), in a temporary file instead of `rows`; None when they
    /// are held. [`estimate`] loads them ([`EstimatorOutput::hold_rows`]);
    /// the in-memory `fuse` reads them block by block.
    pub spilled_rows: Option<SpilledRows>,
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
    let mut out = estimate_prepared(log, prepare_for(log, vehicle, cfg), vehicle, cfg)?;
    out.hold_rows()?;
    Ok(out)
}

impl EstimatorOutput {
    /// Number of rows, held or spilled.
    pub fn row_count(&self) -> usize {
        self.spilled_rows
            .as_ref()
            .map_or(self.rows.len(), SpilledRows::len)
    }

    /// Calls `f` on every row in time order, held or spilled; stops at its
    /// first error (or a read error of the spilled rows).
    pub fn for_each_row(&self, mut f: impl FnMut(&StateRow) -> Result<()>) -> Result<()> {
        match &self.spilled_rows {
            Some(s) => s.for_each(f),
            None => self.rows.iter().try_for_each(&mut f),
        }
    }

    /// Reads spilled rows into `rows` (nothing when they are held).
    pub fn hold_rows(&mut self) -> Result<()> {
        if let Some(s) = self.spilled_rows.take() {
            self.rows = s.load()?;
        }
        Ok(())
    }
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
    estimate_streams(log, Streams::for_log(prep, &cfg.spill)?, vehicle, cfg)
}

/// [`estimate_prepared`] of streams made ready beforehand ([`Streams`]:
/// held, or in temporary files).
pub fn estimate_streams(
    log: &Log,
    prep: Streams,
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
pub fn prepare_releasing<I: crate::log::ImuReading>(
    log: &mut Log<I>,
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
    // A long log's rows go to a temporary file, as its streams did.
    let spill_rows = prep.is_spilled();
    let streams = prep;
    let prep = streams.head();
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
    let no_steering = streams.steer_len() == 0;
    let mut dynrun = dynamics::run_method_on(
        vehicle,
        dynamics::PassStreams::Shared(streams.clone()),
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
    let spilled_states = dynrun.spilled_states.take();
    let states = std::mem::take(&mut dynrun.states);
    let nav_in = NavIn {
        vehicle,
        gps: &gps,
        cfg,
        scale_sd: plan.nav_scale_sd,
        spill_rows,
        blank_side_slip: no_steering,
    };
    let (rows, sensor_errors, nav_innovations, rejected) = if with_rows && cfg.smooth {
        let states = match spilled_states {
            Some(s) => nav::StatesIn::Spilled(s),
            None => nav::StatesIn::Held(states),
        };
        smoothed_rows(states, &nav_in, &frame, out_scale, &which)?
    } else if let Some(s) = spilled_states
        .as_ref()
        .filter(|_| !cfg.smooth && (spill_rows || !with_rows))
    {
        // A long forward pass: its states read from their file in time
        // order, never held; its rows (none for the self-repair's probe and
        // variants, scored by their innovations) written to one as they are
        // made.
        rows::forward_rows_spilled(s, &nav_in, &frame, out_scale, &which, with_rows)?
    } else {
        let states = match spilled_states {
            Some(s) => s.load()?,
            None => states,
        };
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
        let mut rows = if with_rows {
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
        if no_steering {
            no_steering::blank_side_slip(&mut rows);
        }
        (Rows::Held(rows), sensor_errors, innovations, rejected)
    };
    let (rows, spilled_rows) = match rows {
        Rows::Held(rows) => (rows, None),
        Rows::Spilled(s) => (Vec::new(), Some(s)),
    };
    let estimated = SensorErrors::of_run(&fits, sensor_errors.last());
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
        spilled_rows,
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
    // The fits read the fixes of the streams' head.
    let prep = streams.head();
    let mut blind = speed_scale_plan(cfg, has_gps_speed(&prep.gps)).dynamics;
    blind.gps.use_course = false;
    widen_heading_prior(&mut blind, prep.heading0_sd);
    let mut pass = dynamics::run_method_on(
        vehicle,
        dynamics::PassStreams::Shared(streams.clone()),
        &prep.gps,
        &blind,
        dynamics::Smoothing::Means,
        keep_forward,
    )?;
    // The fits read the smoothed states' dead reckoning alone: the states
    // are freed as it is made.
    let track = match pass.spilled_states.take() {
        Some(states) => latency::DeadReckoning::of_spilled(&states)?,
        None => latency::DeadReckoning::of_owned(std::mem::take(&mut pass.states)),
    };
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
    })?;
    let speed = if prep.gps.iter().any(|g| g.speed.is_some()) {
        fit(latency::Evidence::Speed)?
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
