//! Estimator configuration: every tuning knob, with its unit, and defaults
//! that work on both bundled vehicles.
//!
//! Read from a TOML file (`fuse --config FILE`; `rcv-est fuse --print-config`
//! prints the defaults as a file to start from). Fields left out keep their
//! defaults. The command line overrides a few fields (`--gps-latency`,
//! `--smooth`, `--method`).
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::filter::ukf::SigmaParams;
use crate::model::TyreModel;

/// Which estimation pipeline to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// rcv-est's own pipeline: vx as a UKF state measured by each wheel's hub
    /// speed, sensor errors as states, GPS course and speed as measurements.
    #[default]
    RcvEst,
    /// The thesis as written: vx from the wheel speeds by eq. 3.4–3.5 as an
    /// input, UKF states vy, r, ψ; GPS course taken as the heading.
    Thesis,
}

/// Which body model the dynamics UKF uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BodyModel {
    /// Four wheels, eq. 2.25–2.26.
    #[default]
    DoubleTrack,
    /// The bicycle model, eq. 2.24.
    SingleTrack,
}

/// How the longitudinal velocity enters the thesis pipeline (section 3.3.2.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum VxMethod {
    /// Eq. 3.5 (mean of the wheel speeds) corrected by the regression of eq. 3.4.
    #[default]
    Regression,
    /// Eq. 3.5 alone.
    WheelMean,
}

/// The whole configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Pipeline: "rcv-est" (default) or "thesis".
    pub method: Method,
    /// Run the RTS smoothers after the forward pass.
    pub smooth: bool,
    pub dynamics: DynamicsConfig,
    pub ukf: SigmaParams,
    pub process: ProcessNoise,
    pub measurement: MeasurementNoise,
    pub initial: InitialSd,
    pub states: StateSelection,
    pub nav: NavConfig,
    pub gps: GpsConfig,
    pub road: RoadConfig,
    pub thesis: ThesisConfig,
    /// When the smoothers keep their forward steps in a temporary file
    /// instead of memory ([`crate::spill`]). Not a file setting: it does not
    /// change the estimates (the same numbers either way), so it is neither
    /// read from the TOML nor written to it or to `summary.json`.
    #[serde(skip)]
    pub spill: crate::spill::SpillPolicy,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            method: Method::RcvEst,
            smooth: true,
            dynamics: DynamicsConfig::default(),
            ukf: SigmaParams::default(),
            process: ProcessNoise::default(),
            measurement: MeasurementNoise::default(),
            initial: InitialSd::default(),
            states: StateSelection::default(),
            nav: NavConfig::default(),
            gps: GpsConfig::default(),
            road: RoadConfig::default(),
            thesis: ThesisConfig::default(),
            spill: crate::spill::SpillPolicy::default(),
        }
    }
}

/// The vehicle model inside the dynamics UKF.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DynamicsConfig {
    /// "double-track" or "single-track".
    pub model: BodyModel,
    /// "linear" (eq. 2.18) or "magic-formula" (eq. 2.20).
    pub tyre: TyreModel,
    /// Below this speed the model is purely kinematic, m/s.
    pub v_kinematic_m_s: f64,
    /// Above this speed the model is purely dynamic, m/s (linear blend between).
    pub v_dynamic_m_s: f64,
    /// Time constant with which vy and r relax to their kinematic values, s.
    pub kinematic_tau_s: f64,
    /// Integration sub-step limit as a fraction of the lateral time constant m·vx/ΣCα.
    pub substep_fraction: f64,
}

impl Default for DynamicsConfig {
    fn default() -> Self {
        DynamicsConfig {
            model: BodyModel::DoubleTrack,
            tyre: TyreModel::Linear,
            v_kinematic_m_s: 1.0,
            v_dynamic_m_s: 4.0,
            kinematic_tau_s: 0.05,
            substep_fraction: 0.5,
        }
    }
}

/// Continuous-time process noise, as the standard deviation of white noise
/// driving each state (Q = σ²·Δt).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ProcessNoise {
    /// Longitudinal acceleration noise, m/s² /√Hz.
    pub vx: f64,
    /// Lateral acceleration model error, m/s² /√Hz.
    pub vy: f64,
    /// Yaw acceleration model error, rad/s² /√Hz.
    pub yaw_rate: f64,
    /// Yaw error, rad /√s.
    pub yaw: f64,
    /// Gyro bias random walk, rad/s /√s.
    pub gyro_bias: f64,
    /// Lateral accelerometer bias random walk, m/s² /√s.
    pub ay_bias: f64,
    /// Wheel scale random walk, 1/√s.
    pub wheel_scale: f64,
}

impl Default for ProcessNoise {
    fn default() -> Self {
        ProcessNoise {
            vx: 1.0,
            vy: 0.3,
            yaw_rate: 0.3,
            yaw: 1e-4,
            gyro_bias: 2e-5,
            ay_bias: 2e-3,
            wheel_scale: 1e-5,
        }
    }
}

/// Measurement noise (1-σ).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MeasurementNoise {
    /// Gyro z, rad/s.
    pub gyro_rad_s: f64,
    /// Lateral accelerometer (after the bank correction), m/s².
    pub ay_m_s2: f64,
    /// One wheel's speed, m/s.
    pub wheel_m_s: f64,
    /// GPS course over ground at high speed, degrees.
    pub course_deg: f64,
    /// GPS velocity noise that sets the course noise at low speed (σ_v / v), m/s.
    pub course_speed_m_s: f64,
    /// GPS speed over ground, m/s.
    pub speed_m_s: f64,
    /// Below this GPS speed, course and speed are not used, m/s.
    pub min_speed_m_s: f64,
}

impl Default for MeasurementNoise {
    fn default() -> Self {
        MeasurementNoise {
            gyro_rad_s: 0.005,
            ay_m_s2: 0.3,
            wheel_m_s: 0.1,
            course_deg: 1.0,
            course_speed_m_s: 0.3,
            speed_m_s: 0.15,
            min_speed_m_s: 3.0,
        }
    }
}

/// Initial 1-σ of the dynamics states.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitialSd {
    /// m/s.
    pub vx: f64,
    /// m/s.
    pub vy: f64,
    /// rad/s.
    pub yaw_rate: f64,
    /// rad.
    pub yaw: f64,
    /// rad/s.
    pub gyro_bias: f64,
    /// m/s².
    pub ay_bias: f64,
    /// Dimensionless.
    pub wheel_scale: f64,
}

impl Default for InitialSd {
    fn default() -> Self {
        InitialSd {
            vx: 1.0,
            vy: 0.3,
            yaw_rate: 0.05,
            yaw: 0.2,
            gyro_bias: 0.01,
            ay_bias: 0.5,
            wheel_scale: 0.03,
        }
    }
}

/// Which sensor errors are estimated as states (eq. 2.31, 2.32, 2.35).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StateSelection {
    /// Gyro z bias.
    pub gyro_bias: bool,
    /// Lateral accelerometer bias (mounting tilt, eq. 2.32).
    pub ay_bias: bool,
    /// Wheel scale: effective rolling radius over the nominal (eq. 2.31).
    pub wheel_scale: bool,
}

impl Default for StateSelection {
    fn default() -> Self {
        StateSelection {
            gyro_bias: true,
            ay_bias: true,
            wheel_scale: true,
        }
    }
}

/// The navigation KF (section 3.3.3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NavConfig {
    /// GPS bias states of eq. 2.35 (Gauss–Markov).
    pub gps_bias: bool,
    /// Correlation time of the GPS bias, s.
    pub gps_bias_tau_s: f64,
    /// Stationary 1-σ of the GPS bias per axis, m.
    pub gps_bias_sd_m: f64,
    /// Position random walk added to the dead reckoning, m /√s.
    pub position_noise: f64,
    /// Initial position 1-σ, m.
    pub initial_sd_m: f64,
}

impl Default for NavConfig {
    fn default() -> Self {
        NavConfig {
            gps_bias: true,
            gps_bias_tau_s: 60.0,
            gps_bias_sd_m: 1.0,
            position_noise: 0.05,
            initial_sd_m: 5.0,
        }
    }
}

/// GPS handling.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GpsConfig {
    /// The fixes' delay, s: a fix stamped t is the position at t − latency.
    /// Absent: estimated from the log.
    pub latency_s: Option<f64>,
    /// Range searched when the latency is estimated, s.
    pub latency_max_s: f64,
    /// The delay of the fixes' course and speed over ground, s, when it
    /// differs from the positions' (a receiver's Doppler velocity can lag
    /// more: phones by a second). Absent: the speed's own fitted delay when
    /// the log determines it (σ ≤ 0.05 s) and the latency is estimated,
    /// else `latency_s`'s.
    pub velocity_latency_s: Option<f64>,
    /// Fit the latency to the fixes' speed over ground as well as to their
    /// positions. Only for receivers that stamp speed and position at the
    /// same epoch (a simulator, some RTK units): a u-blox's Doppler speed
    /// can lag more than its position (the bundled RAV4 log: 0.17 s against
    /// 0.08 s), and a joint fit would then take the speed's delay for the
    /// fixes'. When it holds, a change of speed dates the fixes far more
    /// sharply than their positions do.
    pub latency_from_speed: bool,
    /// 1-σ horizontal error per axis when a fix has no `hacc`, m.
    pub sigma_m: f64,
    /// Factor on each fix's `hacc` to make it a 1-σ per axis,
    /// dimensionless: a receiver's accuracy figure is often not one (a
    /// phone's is a radius at a higher confidence).
    pub hacc_scale: f64,
    /// Gate on the GPS position innovation: NIS per degree of freedom above
    /// which a fix is rejected (χ²/dof, dimensionless; 6.9 ≈ 99.9 % for 2 dof).
    pub gate_nis_per_dof: f64,
    /// After this many rejected fixes in a row the filter re-acquires (accepts
    /// the next fix with an inflated covariance).
    pub max_consecutive_rejects: usize,
    /// Use the fixes' course over ground in the dynamics UKF.
    pub use_course: bool,
    /// Use the fixes' speed over ground in the dynamics UKF.
    pub use_speed: bool,
    /// When a run disagrees with its own fixes (position NIS per dof outside
    /// [0.3, 3], or more than 10 % of them rejected), re-run with the GPS
    /// course and speed off and the fixes' σ scaled, and keep the variant
    /// that predicts the fixes best (said in a warning).
    pub auto_repair: bool,
}

impl Default for GpsConfig {
    fn default() -> Self {
        GpsConfig {
            latency_s: None,
            latency_max_s: 0.5,
            velocity_latency_s: None,
            latency_from_speed: false,
            sigma_m: 2.0,
            hacc_scale: 1.0,
            gate_nis_per_dof: 6.9,
            max_consecutive_rejects: 8,
            use_course: true,
            use_speed: true,
            auto_repair: true,
        }
    }
}

/// Road geometry when the log has no `road.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct RoadConfig {
    /// Bank angle, rad (+ = left side up), eq. 3.1.
    pub bank_rad: f64,
}

/// Parameters of the thesis's eq. 3.4.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ThesisConfig {
    /// "regression" (eq. 3.4 on eq. 3.5) or "wheel-mean" (eq. 3.5 alone).
    pub vx: VxMethod,
    /// Slope k of eq. 3.4, vx = v̄ / (1 + k |r|), s/rad: 1/6 makes the divisor
    /// 1.10 at |r| = 0.6 rad/s, the RCV's fit.
    pub regression_k_s: f64,
    /// Relative 1-σ of the wheel-derived vx given to the navigation KF
    /// (rolling-radius uncertainty), dimensionless: σ_vx = √(σ_wheel² + (f·vx)²).
    pub vx_sd_fraction: f64,
    /// Position random walk of the navigation KF in the thesis pipeline,
    /// m /√s (replaces `nav.position_noise`: dead reckoning without an
    /// estimated wheel scale drifts more).
    pub position_noise: f64,
}

impl Default for ThesisConfig {
    fn default() -> Self {
        ThesisConfig {
            vx: VxMethod::Regression,
            regression_k_s: 1.0 / 6.0,
            vx_sd_fraction: 0.02,
            position_noise: 1.0,
        }
    }
}

impl Config {
    /// Reads a config TOML file; missing fields keep their defaults.
    pub fn from_file(path: &Path) -> Result<Self> {
        Self::from_toml_str(&crate::io::read_text(path)?, path)
    }

    /// Parses and validates TOML text; `path` is for messages.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self> {
        crate::io::parse_toml(text, path, |x: &Config| x.validate())
    }

    /// The configuration as TOML text.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).unwrap_or_default()
    }

    /// Checks ranges; the message names the field.
    pub fn validate(&self) -> std::result::Result<(), String> {
        let pos = [
            ("ukf.alpha", self.ukf.alpha),
            ("dynamics.kinematic_tau_s", self.dynamics.kinematic_tau_s),
            ("dynamics.substep_fraction", self.dynamics.substep_fraction),
            ("measurement.gyro_rad_s", self.measurement.gyro_rad_s),
            ("measurement.ay_m_s2", self.measurement.ay_m_s2),
            ("measurement.wheel_m_s", self.measurement.wheel_m_s),
            ("measurement.course_deg", self.measurement.course_deg),
            ("measurement.speed_m_s", self.measurement.speed_m_s),
            ("gps.sigma_m", self.gps.sigma_m),
            ("gps.hacc_scale", self.gps.hacc_scale),
            ("gps.gate_nis_per_dof", self.gps.gate_nis_per_dof),
            ("nav.gps_bias_tau_s", self.nav.gps_bias_tau_s),
            ("nav.initial_sd_m", self.nav.initial_sd_m),
        ];
        for (name, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!(
                    "field `{name}`: must be a positive number, got {v}"
                ));
            }
        }
        let nonneg = [
            ("process.vx", self.process.vx),
            ("process.vy", self.process.vy),
            ("process.yaw_rate", self.process.yaw_rate),
            ("process.yaw", self.process.yaw),
            ("process.gyro_bias", self.process.gyro_bias),
            ("process.ay_bias", self.process.ay_bias),
            ("process.wheel_scale", self.process.wheel_scale),
            ("nav.position_noise", self.nav.position_noise),
            ("nav.gps_bias_sd_m", self.nav.gps_bias_sd_m),
            ("gps.latency_max_s", self.gps.latency_max_s),
            ("dynamics.v_kinematic_m_s", self.dynamics.v_kinematic_m_s),
        ];
        for (name, v) in nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("field `{name}`: must be ≥ 0, got {v}"));
            }
        }
        if self.dynamics.v_dynamic_m_s <= self.dynamics.v_kinematic_m_s {
            return Err("field `dynamics.v_dynamic_m_s`: must exceed v_kinematic_m_s".into());
        }
        if let Some(l) = self.gps.latency_s {
            if !(l.is_finite() && (-1.0..=5.0).contains(&l)) {
                return Err(format!(
                    "field `gps.latency_s`: must lie in [-1, 5] s, got {l}"
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_round_trip_through_toml() {
        let c = Config::default();
        let back = Config::from_toml_str(&c.to_toml(), Path::new("x.toml")).unwrap();
        assert_eq!(c, back);
    }

    #[test]
    fn unknown_and_bad_fields_are_named() {
        let e = Config::from_toml_str("[ukf]\nalfa = 1.0\n", Path::new("c.toml")).unwrap_err();
        assert!(e.to_string().contains("alfa"), "{e}");
        let e = Config::from_toml_str("[gps]\nsigma_m = -1.0\n", Path::new("c.toml")).unwrap_err();
        assert!(e.to_string().contains("gps.sigma_m"), "{e}");
    }
}
