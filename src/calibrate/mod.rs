//! Self-calibration of the vehicle file from logs (`rcv-est calibrate`,
//! issue 15): the cornering stiffness of each axle, the yaw inertia, the
//! steering zero offset (and ratio, for steering-wheel logs), the IMU's
//! rotation and lever arm, each with a standard error.
//!
//! Pure: logs, a base [`Vehicle`] and a [`Config`] in; the calibrated
//! vehicle and a [`CalibReport`] out. No I/O.
//!
//! # Method
//!
//! - **Roll and pitch of the IMU from gravity**: at standstill the
//!   accelerometer reads Rᵀ (0, 0, g) ([`signals::roll_pitch_from_gravity`]).
//!   The road is taken as level there; a slope at the stop shows up as pitch.
//! - **Everything else by one output-error fit** ([`fit`]): over every
//!   driving segment (speed above the config's `dynamics.v_dynamic_m_s`) of
//!   every log, the lateral dynamics of the same double-track (or
//!   single-track) model and tyre model that `fuse` uses are simulated
//!   (state vy, r; Heun's method), driven by the logged steering and the
//!   wheels' speed, plus the drive and brake forces on the steered wheels
//!   ([`fit::drive_force_terms`]: on a constant-radius turn their yaw
//!   moment is in proportion to ṙ, and without it the yaw inertia came out
//!   a quarter low), gravity's −g sin(bank) along body y (the bank of the
//!   log's road stream, else the config's `road.bank_rad`), and, with the
//!   Magic Formula, the lateral and longitudinal load transfer
//!   (`cog_height_m`; the simulator's), and compared with the logged yaw rate and lateral
//!   specific force as the IMU sees them: at its lever arm
//!   (a + ω̇ × p + ω × (ω × p)) and in its turned axes. The fitted knobs are
//!   the front and rear cornering stiffness, the yaw inertia (all three as
//!   logarithms), the steering offset (only when the logs turn both ways,
//!   each for at least a tenth of the other's time: turning one way only,
//!   an offset and a front/rear stiffness imbalance look the same), the
//!   steering ratio (steering-wheel
//!   logs), the IMU's yaw, the IMU's x and y (only when the base file does
//!   not give the IMU's position: a tape measure beats the fit), the Magic
//!   Formula friction µ (with `tyre = "magic-formula"`, when the log reaches
//!   0.3 g; why the bank and the load transfer are in the model: without
//!   them the tyres' extra force on a banked turn and the inner wheels'
//!   earlier saturation looked like a low peak, and µ came out 0.67 ± 0.09
//!   on the simulated car's 1.0), and a gyro, a lateral- and (with the accelerometer's x) a
//!   longitudinal-accelerometer bias per log. The IMU's yaw is seen in
//!   straight-line driving and braking, where the IMU's y axis picks up
//!   −sin ψ of the longitudinal acceleration, and in turns, where its x
//!   axis picks up sin ψ of the lateral one: the accelerometer's x is a
//!   third residual, against the wheels' dvx/dt − r vy
//!   (a_x,meas = a_x cos ψ + a_y sin ψ). On logs that turn one way only and
//!   have no accelerometer x the yaw is kept.
//! - **The IMU's yaw first, from the accelerations' directions**
//!   ([`signals::imu_yaw_from_accelerations`]), when the base file gives the
//!   IMU's position: tyre-independent (kinematics, a fitted rear-axle
//!   compliance and the speed-ups and brakings), so where it is told the
//!   lateral fit keeps it. Why: on a one-way turn the fit's own yaw trades
//!   against the stiffness balance and the accelerometer-x bias, and the
//!   stiffness and inertia absorbed a yaw it could not tell.
//! - **Smoothing first** ([`signals::SMOOTH_S`]): steering, wheel speed,
//!   gyro and accelerometer are smoothed by one zero-phase Gaussian kernel
//!   before the fit. The steering sensor's noise is on the fit's *input*;
//!   unsmoothed, it biased the stiffness low (errors in variables: a
//!   smaller stiffness passes less of that noise into the simulated lateral
//!   force), to about half on a steady circle where little else tells the
//!   stiffness (verified on simulated logs with the steering noise off).
//! - **Never worse than the base**: the calibrated file must lower the
//!   weighted squared residuals by [`MIN_GAIN`] below the base file's (the
//!   base with only the sensor biases refitted, at the same weights), else
//!   the base's vehicle and IMU parameters are kept, with a warning.
//!   Levenberg–Marquardt minimises the weighted squared residuals; the
//!   fit is run twice, the second time with each channel weighted by its
//!   own residual RMS from the first.
//! - **Standard errors**: the Gauss–Newton covariance s² (JᵀJ)⁻¹ at the
//!   minimum (J by forward differences), inflated by (1 + ρ)/(1 − ρ) for the
//!   residuals' lag-one autocorrelation ρ (model error is not white).
//! - **What the logs cannot tell** (a standard error beyond the knob's
//!   limit, or a value outside the plausible range) is kept from the base
//!   file, named in the report, and the rest refitted without it.
//!
//! Why output-error rather than filtering with augmented states: the whole
//! log is available offline, the lateral dynamics are stable (so a
//! simulation driven by the measured inputs does not drift), and the fit
//! then has one plain cost whose curvature gives the standard errors. The
//! mass is never fitted: the lateral dynamics see only Cα/m and Jz/m, so
//! with a wrong mass in the base file the fitted stiffness and inertia are
//! the ones that give the right dynamics *at that mass*, which is what
//! `fuse` needs.
//!
//! - **The GPS antenna's x** ([`antenna::antenna_x`]) after the fit, from
//!   the GPS course against the gyro's heading and the fitted vy (the
//!   antenna's course is off the CoG's by p_x r / vx); written when the
//!   base file does not give it and it is told, else kept.
//!
//! Not fitted (kept from the base, named in the report): the CoG position
//! along the wheelbase (its reason gives its standard error and its
//! correlation with the stiffness balance, from the covariance with it
//! added), the antenna's y and z, the mass. The Magic Formula's friction
//! µ, shape C and curvature E are fitted on logs that reach 0.3 g with
//! `tyre = "magic-formula"`; below that, or with the linear tyre, they are
//! kept and named.
pub mod antenna;
pub mod fit;
pub mod signals;

use serde::Serialize;

use crate::config::Config;
use crate::error::{Error, Result};
use crate::log::Log;
use crate::model::tyre::TyreModel;
use crate::vehicle::{Vehicle, G};

use fit::{Knob, ModelSettings, Trial};
use signals::Series;

/// Fewest fitted samples over all logs (100 Hz: 5 s of driving).
const MIN_SAMPLES: usize = 500;
/// Peak lateral acceleration from which µ is fitted, in g.
const NONLINEAR_G: f64 = 0.3;
/// Lateral acceleration that counts as a turn for the offset rule, m/s².
const TURN_M_S2: f64 = 1.0;
/// Largest standard error of the GPS antenna's x from the course fitted, m.
const MAX_SIGMA_ANTENNA_M: f64 = 0.2;
/// Largest standard error of roll or pitch from gravity kept, degrees.
const MAX_SIGMA_ROLL_PITCH_DEG: f64 = 0.5;
/// Least share by which the calibrated file must lower the fit's weighted
/// squared residuals below the base file's (the base with its nuisances,
/// the sensor biases, refitted), else the base is kept: a calibration that
/// explains the log hardly better than the base is moving along what the
/// log cannot tell, and may make the estimate worse.
pub const MIN_GAIN: f64 = 0.1;

/// One parameter of the vehicle file, before and after.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParamResult {
    /// Dotted TOML name.
    pub name: String,
    /// Unit of the values.
    pub unit: &'static str,
    /// The base file's value.
    pub before: f64,
    /// The written value.
    pub after: f64,
    /// 1-σ standard error of `after` (None when kept).
    pub sigma: Option<f64>,
    /// True when fitted, false when kept from the base.
    pub fitted: bool,
    /// Why it was kept (None when fitted).
    pub kept_reason: Option<String>,
}

/// What `calibrate` did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CalibReport {
    /// The logs, as their sources.
    pub logs: Vec<String>,
    /// The base vehicle's name.
    pub base: String,
    /// The method, one line.
    pub method: String,
    /// Tyre model of the fit (the config's).
    pub tyre: TyreModel,
    /// Samples (IMU stamps) fitted over all logs.
    pub samples: usize,
    /// Yaw-rate residual RMS with the base file and after, rad/s.
    pub rms_yaw_rate_before: f64,
    pub rms_yaw_rate_after: f64,
    /// Lateral-acceleration residual RMS with the base file and after, m/s².
    pub rms_ay_before: f64,
    pub rms_ay_after: f64,
    /// Levenberg–Marquardt iterations (last pass).
    pub iterations: usize,
    /// Every parameter of the vehicle file that calibrate is about.
    pub params: Vec<ParamResult>,
    /// Plausible-but-suspect findings.
    pub warnings: Vec<String>,
}

/// The one-line method of the report and the TOML header.
pub const METHOD: &str = "output-error fit (Levenberg–Marquardt) of the lateral dynamics to the \
     yaw rate and lateral acceleration over the driving segments; IMU roll/pitch from gravity at \
     standstill, yaw from the accelerations' directions; σ from the Gauss–Newton covariance";

/// The limit of a knob's standard error (in the fitted coordinate: relative
/// for the logarithmic ones) beyond which the logs are said not to tell it.
fn sigma_limit(k: Knob, v: &Vehicle, steering_wheel: bool) -> f64 {
    match k {
        Knob::StiffnessFront
        | Knob::StiffnessRear
        | Knob::YawInertia
        | Knob::Friction
        | Knob::MfShape => 0.25,
        Knob::MfCurvature => 0.5,
        Knob::SteeringRatio => 0.1,
        // 0.6° at the road wheels.
        Knob::SteeringOffset if steering_wheel => 0.01 * v.steering_ratio,
        Knob::SteeringOffset => 0.01,
        Knob::ImuYaw => 0.5,
        Knob::ImuX | Knob::ImuY => 0.25,
        // A tenth of the wheelbase.
        Knob::CogToFront => 0.1 * v.wheelbase_m,
        Knob::GyroBias(_) | Knob::AyBias(_) | Knob::AxBias(_) => f64::INFINITY,
    }
}

/// The plausible range of a knob's value given the base's, in its unit.
fn plausible(k: Knob, base: f64, x: f64) -> bool {
    match k {
        Knob::StiffnessFront | Knob::StiffnessRear | Knob::YawInertia | Knob::SteeringRatio => {
            (0.2 * base..=5.0 * base).contains(&x)
        }
        Knob::Friction => (0.1..=2.0).contains(&x),
        // Pacejka's lateral shape C is near 1.3; C ≥ 2 has no peak.
        Knob::MfShape => (1.0..2.0).contains(&x),
        // E ≤ 1 keeps the curve monotonic up to its peak.
        Knob::MfCurvature => (-10.0..=1.0).contains(&x),
        Knob::ImuYaw => x.abs() <= 20.0,
        Knob::ImuX | Knob::ImuY => x.abs() <= 5.0,
        Knob::CogToFront => (0.25 * base..=4.0 * base).contains(&x),
        Knob::SteeringOffset => x.abs() < 0.5,
        Knob::GyroBias(_) | Knob::AyBias(_) | Knob::AxBias(_) => true,
    }
}

fn knob_name(k: Knob) -> (&'static str, &'static str) {
    match k {
        Knob::StiffnessFront => ("cornering_stiffness_front_n_per_rad", "N/rad"),
        Knob::StiffnessRear => ("cornering_stiffness_rear_n_per_rad", "N/rad"),
        Knob::YawInertia => ("yaw_inertia_kg_m2", "kg m²"),
        Knob::SteeringRatio => ("steering_ratio", "-"),
        Knob::SteeringOffset => ("steering_offset_rad", "rad"),
        Knob::Friction => ("magic_formula.mu", "-"),
        Knob::MfShape => ("magic_formula.c", "-"),
        Knob::MfCurvature => ("magic_formula.e", "-"),
        Knob::ImuYaw => ("mounting.imu_rotation_deg[2] (yaw)", "deg"),
        Knob::ImuX => ("mounting.imu_position_m[0] (x)", "m"),
        Knob::ImuY => ("mounting.imu_position_m[1] (y)", "m"),
        Knob::CogToFront => ("cog_to_front_m", "m"),
        Knob::GyroBias(_) => ("gyro z bias", "rad/s"),
        Knob::AyBias(_) => ("lateral accelerometer bias", "m/s²"),
        Knob::AxBias(_) => ("longitudinal accelerometer bias", "m/s²"),
    }
}

/// Calibrates `base` from `logs` (one car, pooled); `progress` is told each
/// fit iteration (of up to [`fit::MAX_ITERATIONS`] per pass).
pub fn calibrate(
    logs: &[Log],
    base: &Vehicle,
    cfg: &Config,
    progress: &mut dyn FnMut(usize),
) -> Result<(Vehicle, CalibReport)> {
    let v_min = cfg.dynamics.v_dynamic_m_s.max(1.0);
    let series: Vec<Series> = logs
        .iter()
        .map(|l| signals::series(l, base, v_min, cfg.road.bank_rad))
        .collect();
    let samples: usize = series.iter().map(Series::driving_samples).sum();
    if samples < MIN_SAMPLES {
        return Err(Error::Other(format!(
            "calibrate: the logs have {samples} IMU samples of driving above {v_min} m/s \
             in segments of 2 s or more; at least {MIN_SAMPLES} are needed"
        )));
    }
    let steering_wheel = series.iter().any(|s| s.steering_wheel);
    let mut warnings = Vec::new();
    let mut params = Vec::new();
    let mut vehicle = base.clone();

    // Roll and pitch from gravity.
    match signals::roll_pitch_from_gravity(&series) {
        Some((rp, se)) if se.iter().all(|s| *s <= MAX_SIGMA_ROLL_PITCH_DEG) => {
            for (k, name) in [
                (0, "mounting.imu_rotation_deg[0] (roll)"),
                (1, "mounting.imu_rotation_deg[1] (pitch)"),
            ] {
                vehicle.mounting.imu_rotation_deg[k] = rp[k];
                params.push(ParamResult {
                    name: name.into(),
                    unit: "deg",
                    before: base.mounting.imu_rotation_deg[k],
                    after: rp[k],
                    sigma: Some(se[k]),
                    fitted: true,
                    kept_reason: None,
                });
            }
        }
        other => {
            let why = if other.is_some() {
                "the standstill accelerations scatter too much"
            } else {
                "no standstill with the accelerometer's x and z in the logs"
            };
            for (k, name) in [
                (0, "mounting.imu_rotation_deg[0] (roll)"),
                (1, "mounting.imu_rotation_deg[1] (pitch)"),
            ] {
                params.push(kept(name, "deg", base.mounting.imu_rotation_deg[k], why));
            }
        }
    }

    // The knobs of the output-error fit.
    let peak_ay = series
        .iter()
        .flat_map(|s| {
            s.segments
                .iter()
                .flat_map(|&(a, b)| s.acc[a..b].iter().map(|x| x[1].abs()))
        })
        .fold(0.0, f64::max);
    let mut knobs = vec![
        Knob::StiffnessFront,
        Knob::StiffnessRear,
        Knob::YawInertia,
        Knob::ImuYaw,
    ];
    let mut given = Vec::new();
    // A steering offset looks like a front/rear stiffness imbalance when
    // the car only ever turns one way; both ways tell them apart.
    let turns = |sign: f64| -> usize {
        series
            .iter()
            .flat_map(|s| s.segments.iter().flat_map(|&(a, b)| s.acc[a..b].iter()))
            .filter(|x| sign * x[1] > TURN_M_S2)
            .count()
    };
    let (left, right) = (turns(1.0), turns(-1.0));
    if left.min(right) * 10 >= left.max(right) && left.max(right) > 0 {
        knobs.push(Knob::SteeringOffset);
    } else {
        warnings.push(
            "calibrate: the logs turn one way only; on such logs (a steady circle) the fitted \
             stiffness and inertia can be far off (docs/calibrate.md): pool a log that turns \
             both ways (a slalom)"
                .into(),
        );
        given.push((
            Knob::SteeringOffset,
            "the logs turn one way only: an offset cannot be told from the front/rear stiffness balance",
        ));
        // Without the accelerometer's x the IMU's yaw is seen only in a_y,
        // where a one-way turn confounds it with the stiffness balance.
        if !series.iter().any(has_ax) {
            knobs.retain(|&k| k != Knob::ImuYaw);
            given.push((
                Knob::ImuYaw,
                "the logs turn one way only and have no accelerometer x",
            ));
        }
    }
    // The IMU's yaw from the accelerations' directions, tyre-independent,
    // before the lateral fit: where it is told, the fit keeps it (on a
    // one-way turn the fit's own yaw trades against the stiffness balance).
    // It needs the IMU's lever arm, so only when the base file gives it;
    // else the yaw is fitted with the lever arm.
    let mut yaw_from_acc = None;
    let p = base.mounting.imu_position_m;
    let imu_told = p[0] != 0.0 || p[1] != 0.0;
    if let Some((psi, se, n)) =
        signals::imu_yaw_from_accelerations(&series, &vehicle).filter(|_| imu_told)
    {
        if se <= sigma_limit(Knob::ImuYaw, base, steering_wheel)
            && plausible(Knob::ImuYaw, 0.0, psi)
        {
            knobs.retain(|&k| k != Knob::ImuYaw);
            given.retain(|&(k, _)| k != Knob::ImuYaw);
            vehicle.mounting.imu_rotation_deg[2] = psi;
            yaw_from_acc = Some((psi, se, n));
        }
    }
    if steering_wheel {
        knobs.push(Knob::SteeringRatio);
    } else {
        given.push((Knob::SteeringRatio, "the logs give road-wheel angles"));
    }
    if !imu_told {
        knobs.extend([Knob::ImuX, Knob::ImuY]);
    } else {
        given.push((Knob::ImuX, "given in the base file's [mounting]"));
        given.push((Knob::ImuY, "given in the base file's [mounting]"));
    }
    // The Magic Formula's friction and shape where the logs reach the
    // nonlinear range (an untold one is dropped below like any knob).
    let mf = [Knob::Friction, Knob::MfShape, Knob::MfCurvature];
    match cfg.dynamics.tyre {
        TyreModel::MagicFormula if peak_ay >= NONLINEAR_G * G => knobs.extend(mf),
        TyreModel::MagicFormula => {
            given.extend(mf.map(|k| (k, "the logs stay below 0.3 g (the tyres' linear range)")))
        }
        TyreModel::Linear => {
            given.extend(mf.map(|k| (k, "the linear tyre model has no friction or shape")))
        }
    }
    let mut nuisances: Vec<Knob> = (0..series.len())
        .flat_map(|i| [Knob::GyroBias(i), Knob::AyBias(i)])
        .collect();
    nuisances.extend(
        (0..series.len())
            .filter(|&i| has_ax(&series[i]))
            .map(Knob::AxBias),
    );
    let mut start = Trial {
        vehicle,
        gyro_bias: vec![0.0; series.len()],
        ay_bias: vec![0.0; series.len()],
        ax_bias: vec![0.0; series.len()],
    };
    let settings = ModelSettings {
        tyre: cfg.dynamics.tyre,
        body: cfg.dynamics.model,
        sigma_gyro: cfg.measurement.gyro_rad_s,
        sigma_ay: cfg.measurement.ay_m_s2,
        sigma_ax: cfg.measurement.ay_m_s2,
    };
    let mut dropped: Vec<(Knob, String)> = Vec::new();
    let (mut fitted, first_rms, weights) = loop {
        let all: Vec<Knob> = knobs.iter().chain(&nuisances).copied().collect();
        let first = fit::fit(&start, &all, &series, &settings, progress);
        // Reweight each channel by its own residual RMS, then refit.
        let mut s2 = settings;
        s2.sigma_gyro = first.rms_after[0].max(1e-6);
        s2.sigma_ay = first.rms_after[1].max(1e-6);
        if first.rms_after[2] > 0.0 {
            s2.sigma_ax = first.rms_after[2].max(1e-6);
        }
        let second = fit::fit(&first.trial, &all, &series, &s2, progress);
        let mut untold: Vec<(Knob, String)> = Vec::new();
        for (i, &k) in knobs.iter().enumerate() {
            let sd = second.covariance[(i, i)].sqrt();
            let x = second.trial.get(k);
            let limit = sigma_limit(k, &start.vehicle, steering_wheel);
            // A NaN standard error (a singular JᵀJ) counts as untold.
            let reason = if sd.is_nan() || sd > limit {
                Some(format!(
                    "the logs cannot tell it (standard error {} of the limit {})",
                    crate::tune::fmt_value(sd),
                    crate::tune::fmt_value(sigma_limit(k, &start.vehicle, steering_wheel))
                ))
            } else if !plausible(k, base_value(k, base), x) {
                Some(format!(
                    "the fit left the plausible range ({})",
                    crate::tune::fmt_value(x)
                ))
            } else {
                None
            };
            untold.extend(reason.map(|r| (k, r)));
        }
        // The Magic Formula's shape goes first: at one steady operating
        // point (a constant circle) µ, C and E trade against each other and
        // all look untold, while µ alone is told once C and E are held.
        if untold.iter().any(|(k, _)| k.is_tyre_shape()) {
            untold.retain(|(k, _)| k.is_tyre_shape());
        }
        let again = !untold.is_empty();
        for (k, r) in untold {
            knobs.retain(|&q| q != k);
            start.set(k, base_value(k, base));
            dropped.push((k, r));
        }
        // A knob dropped is refitted at its base value (the biases alone when
        // none is left), so the file written holds no value reported as kept.
        if !again {
            break (second, first.rms_before, s2);
        }
    };
    // Never worse: the calibrated file must explain the logs better than the
    // base by a margin (both at the final fit's weights, the base with its
    // sensor biases refitted), else the base is kept.
    if !knobs.is_empty() || yaw_from_acc.is_some() {
        let mut base_start = start.clone();
        base_start.set(Knob::ImuYaw, base_value(Knob::ImuYaw, base));
        let base_fit = fit::fit(&base_start, &nuisances, &series, &weights, progress);
        let gain = 1.0 - fitted.cost_after / base_fit.cost_after.max(f64::MIN_POSITIVE);
        if gain < MIN_GAIN {
            let why = format!(
                "the fitted file explains the logs only {:.1} % better than the base \
                 (weighted squared residuals {} against {}; {:.0} % needed)",
                100.0 * gain,
                crate::tune::fmt_value(fitted.cost_after),
                crate::tune::fmt_value(base_fit.cost_after),
                100.0 * MIN_GAIN
            );
            warnings.push(format!(
                "calibrate: kept the base file's vehicle and IMU yaw/position: {why}"
            ));
            for k in knobs.drain(..) {
                dropped.push((k, why.clone()));
            }
            if yaw_from_acc.take().is_some() {
                dropped.push((Knob::ImuYaw, why.clone()));
            }
            fitted = base_fit;
        }
    }
    if !fitted.converged {
        warnings.push(format!(
            "calibrate: the fit stopped at {} iterations before converging",
            fit::MAX_ITERATIONS
        ));
    }
    for (i, &k) in knobs.iter().enumerate() {
        let (name, unit) = knob_name(k);
        let x = fitted.trial.get(k);
        let sd = fitted.covariance[(i, i)].sqrt();
        params.push(ParamResult {
            name: name.into(),
            unit,
            before: base_value(k, base),
            after: x,
            sigma: Some(if k.logarithmic() { x * sd } else { sd }),
            fitted: true,
            kept_reason: None,
        });
    }
    if let Some((psi, se, _)) = yaw_from_acc {
        params.push(ParamResult {
            name: knob_name(Knob::ImuYaw).0.into(),
            unit: "deg",
            before: base_value(Knob::ImuYaw, base),
            after: psi,
            sigma: Some(se),
            fitted: true,
            kept_reason: None,
        });
    }
    for (k, why) in dropped
        .iter()
        .map(|(k, r)| (*k, r.as_str()))
        .chain(given.iter().copied())
    {
        let (name, unit) = knob_name(k);
        params.push(kept(name, unit, base_value(k, base), why));
    }
    params.push(kept(
        "cog_to_front_m",
        "m",
        base.cog_to_front_m,
        &cog_reason(&fitted, &knobs, &nuisances, &series, &weights),
    ));
    params.push(kept(
        "mass_kg",
        "kg",
        base.mass_kg,
        "the lateral dynamics see only stiffness and inertia over the mass",
    ));
    let antenna_told = base.mounting.gps_antenna_position_m[0];
    let vy = fit::lateral_velocity(&fitted.trial, &series, &weights);
    let mut vehicle = fitted.trial.vehicle.clone();
    let name = "mounting.gps_antenna_position_m[0] (x)";
    match antenna::antenna_x(&series, &vy, &fitted.trial.gyro_bias) {
        Some((x, se, _)) if antenna_told != 0.0 => {
            let says = format!(
                "given in the base file's [mounting]; the GPS course says {} ± {} m",
                crate::tune::fmt_value(x),
                crate::tune::fmt_value(se)
            );
            if se <= MAX_SIGMA_ANTENNA_M && (x - antenna_told).abs() > 3.0 * se {
                warnings.push(format!(
                    "calibrate: the GPS antenna's x is given as {antenna_told} m but the GPS \
                     course says {x:.2} ± {se:.2} m: check [mounting] gps_antenna_position_m"
                ));
            }
            params.push(kept(name, "m", antenna_told, &says));
        }
        Some((x, se, _)) if se <= MAX_SIGMA_ANTENNA_M && x.abs() <= 5.0 => {
            vehicle.mounting.gps_antenna_position_m[0] = x;
            params.push(ParamResult {
                name: name.into(),
                unit: "m",
                before: antenna_told,
                after: x,
                sigma: Some(se),
                fitted: true,
                kept_reason: None,
            });
        }
        other => {
            let why = match other {
                Some((x, se, _)) => format!(
                    "the GPS course cannot tell it ({} ± {} m; r/vx hardly changes, as on a \
                     constant circle, where it looks like the initial heading)",
                    crate::tune::fmt_value(x),
                    crate::tune::fmt_value(se)
                ),
                None => "too few GPS fixes with a course above 3 m/s".into(),
            };
            params.push(kept(name, "m", antenna_told, &why));
        }
    }
    for (k, name, why) in [
        (
            1,
            "[1] (y)",
            "not fitted: in the GPS speed (vx − r p_y) it trades against the wheels' rolling radius",
        ),
        (
            2,
            "[2] (z)",
            "not fitted: planar motion has no lever arm along z",
        ),
    ] {
        params.push(kept(
            &format!("mounting.gps_antenna_position_m{name}"),
            "m",
            base.mounting.gps_antenna_position_m[k],
            why,
        ));
    }
    if (fitted.trial.vehicle.mounting.imu_rotation_deg[2]).abs() > 5.0 {
        warnings.push(format!(
            "calibrate: the IMU is yawed {:.1}° from the body axes: check how it is mounted",
            fitted.trial.vehicle.mounting.imu_rotation_deg[2]
        ));
    }
    let report = CalibReport {
        logs: logs.iter().map(|l| l.source.clone()).collect(),
        base: base.name.clone(),
        method: METHOD.into(),
        tyre: cfg.dynamics.tyre,
        samples,
        rms_yaw_rate_before: first_rms[0],
        rms_yaw_rate_after: fitted.rms_after[0],
        rms_ay_before: first_rms[1],
        rms_ay_after: fitted.rms_after[1],
        iterations: fitted.iterations,
        params,
        warnings,
    };
    Ok((vehicle, report))
}

/// Why the CoG's position along the wheelbase is kept, with the numbers:
/// its standard error, its correlation with the front/rear stiffness
/// balance ln(Cf/Cr) and how much freeing it would widen the stiffness's
/// and the inertia's standard errors, from the covariance of the final
/// fit's knobs with the CoG's position added (at the fitted point, same
/// weights). Why kept: the logs see the axles' lateral forces and their
/// moment about the CoG; a CoG moved forward and a stiffer rear axle give
/// nearly the same moments, so the balance the fit gets right today would
/// be traded for a CoG position it gets poorly.
fn cog_reason(
    fitted: &fit::Fitted,
    knobs: &[Knob],
    nuisances: &[Knob],
    series: &[Series],
    weights: &ModelSettings,
) -> String {
    let all: Vec<Knob> = knobs
        .iter()
        .chain(&[Knob::CogToFront])
        .chain(nuisances)
        .copied()
        .collect();
    let trial = &fitted.trial;
    let r = fit::residuals(trial, series, weights);
    let Some(cov) = fit::covariance_at(trial, &all, series, weights, &r) else {
        return "no residuals to tell it".into();
    };
    let c = knobs.len();
    let at = |k: Knob| all.iter().position(|&q| q == k);
    let sd = cov[(c, c)].sqrt();
    let balance = match (at(Knob::StiffnessFront), at(Knob::StiffnessRear)) {
        (Some(f), Some(b)) => {
            let var = cov[(f, f)] + cov[(b, b)] - 2.0 * cov[(f, b)];
            let corr = (cov[(c, f)] - cov[(c, b)]) / (cov[(c, c)] * var).sqrt();
            format!(", correlation {corr:+.3} with ln(Cf/Cr)")
        }
        _ => String::new(),
    };
    // The widest growth of a stiffness's or the inertia's standard error.
    let growth = [Knob::StiffnessFront, Knob::StiffnessRear, Knob::YawInertia]
        .into_iter()
        .filter_map(|k| {
            let i = knobs.iter().position(|&q| q == k)?;
            let g = (cov[(i, i)] / fitted.covariance[(i, i)]).sqrt();
            g.is_finite().then(|| (g, knob_name(k).0))
        })
        .fold(None, |m: Option<(f64, &str)>, x| match m {
            Some(m) if m.0 >= x.0 => Some(m),
            _ => Some(x),
        })
        .map(|(g, name)| format!("; freed, the standard error of {name} grows {g:.1}×"))
        .unwrap_or_default();
    format!(
        "not fitted: it trades against the front/rear stiffness balance \
         (standard error {} m{balance}{growth})",
        crate::tune::fmt_value(sd)
    )
}

/// True when the log has the accelerometer's x while driving.
fn has_ax(s: &Series) -> bool {
    s.segments
        .iter()
        .any(|&(a, b)| s.acc[a..b].iter().any(|x| x[0].is_finite()))
}

fn kept(name: &str, unit: &'static str, x: f64, why: &str) -> ParamResult {
    ParamResult {
        name: name.into(),
        unit,
        before: x,
        after: x,
        sigma: None,
        fitted: false,
        kept_reason: Some(why.into()),
    }
}

/// The base file's value of a knob.
fn base_value(k: Knob, base: &Vehicle) -> f64 {
    let t = Trial {
        vehicle: base.clone(),
        gyro_bias: Vec::new(),
        ay_bias: Vec::new(),
        ax_bias: Vec::new(),
    };
    match k {
        Knob::GyroBias(_) | Knob::AyBias(_) | Knob::AxBias(_) => 0.0,
        _ => t.get(k),
    }
}

/// The calibrated vehicle as TOML with a `#` header: how it was made and
/// every parameter before → after ± σ (or why it was kept).
pub fn to_toml_with_header(v: &Vehicle, r: &CalibReport, made_from: &[String]) -> Result<String> {
    use crate::tune::fmt_value;
    let mut h = format!(
        "# rcv-est {} calibrate: the vehicle and the sensor mounting fitted to logs.\n",
        env!("CARGO_PKG_VERSION")
    );
    for line in made_from {
        h.push_str(&format!("# {line}\n"));
    }
    h.push_str(&format!(
        "# method: {} (tyre model {:?})\n",
        r.method, r.tyre
    ));
    h.push_str(&format!(
        "# residual RMS over {} samples: yaw rate {:.5} → {:.5} rad/s, lateral acceleration {:.4} → {:.4} m/s²\n",
        r.samples, r.rms_yaw_rate_before, r.rms_yaw_rate_after, r.rms_ay_before, r.rms_ay_after
    ));
    for p in &r.params {
        match (&p.kept_reason, p.sigma) {
            (None, Some(s)) => h.push_str(&format!(
                "# {}: {} → {} ± {} {}\n",
                p.name,
                fmt_value(p.before),
                fmt_value(p.after),
                fmt_value(s),
                p.unit
            )),
            (reason, _) => h.push_str(&format!(
                "# {}: {} {} kept ({})\n",
                p.name,
                fmt_value(p.before),
                p.unit,
                reason.as_deref().unwrap_or("")
            )),
        }
    }
    for w in &r.warnings {
        h.push_str(&format!("# warning: {w}\n"));
    }
    let body = toml::to_string(v).map_err(|e| Error::Serialize(format!("calibrate: TOML: {e}")))?;
    Ok(format!("{h}\n{body}"))
}
