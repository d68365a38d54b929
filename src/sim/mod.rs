//! Simulated logs with their reference (SPEC section 7).
//!
//! [`simulate`] drives a vehicle (double-track model, Magic Formula tyres,
//! load transfer; see [`dynamics`]) from standstill through one of the
//! thesis's manoeuvres ([`Scenario`], geometry in [`path`]) and back to
//! standstill, and samples its sensors the way section 2.4 of the thesis
//! describes them ([`sensors`]): IMU, wheel speeds, steering angles, GPS, the
//! road angles, and an RTK/VBOX-grade reference in [`Log::truth`]. It is a
//! pure function of a [`SimConfig`] and a [`Vehicle`]: the same inputs give
//! the same log, bit for bit.
//!
//! Assumptions (Table 3.2 of the thesis, the Arlanda track, is not at hand):
//! - The origin is the Arlanda test track near Stockholm at
//!   [`ARLANDA_LAT_DEG`], [`ARLANDA_LON_DEG`], ellipsoidal height
//!   [`ARLANDA_HEIGHT_M`]; the manoeuvres start there heading
//!   [`DEFAULT_HEADING_RAD`] (ENU, 30° north of east). The track is flat in
//!   position (constant height); the road angles are constants as the
//!   vehicle sees them (bank [`DEFAULT_BANK_RAD`] = 2°, slope
//!   [`DEFAULT_SLOPE_RAD`] = 0.5°, like the constants of eq. 3.1) and go to
//!   `road.csv` at 1 Hz.
//! - GPS antenna, IMU and reference are where the vehicle's `[mounting]`
//!   says (default: at the centre of gravity), or where
//!   [`SimConfig::car`] puts them; the car may also differ from the file in
//!   its tyres and mass ([`car`]).
//! - Times start at t = 0 (the reference); each stream has its own small
//!   start offset, as real loggers do.
//!
//! Sensors (defaults in [`SimConfig::new`]):
//! - IMU 100 Hz: ax, ay the body's specific forces (ay includes g sin(bank),
//!   eq. 2.32; ax includes g sin(slope)), az = g cos(bank) cos(slope); gx, gy
//!   noise only (no roll or pitch motion); gz = r + gyro bias; white noise.
//! - Wheels 33 Hz: angular speeds ω = hub speed along the wheel / effective
//!   rolling radius (eq. 2.31), effective radius = (1 + `radius_error`) ×
//!   `tyre_radius_m`, so an estimator's `wheel_scale` should come out as
//!   1 + `radius_error`. White noise, then quantised; exactly 0 at standstill.
//!   `single_speed`: one speed (the rear wheels' mean) in all four columns.
//! - Steering 50 Hz: the four road-wheel angles + white noise (rear angles
//!   exactly 0 on a two-wheel-steered vehicle).
//! - GPS 4 Hz: position error = Gauss–Markov bias (eq. 2.35) + white, scaled
//!   to the configured horizontal CEP50; course and speed from the true
//!   velocity plus white noise on each velocity axis; `hacc` = the per-axis
//!   1 σ (× `hacc_scale`, or none). Latency: a fix stamped t reports the
//!   state at t − latency; course and speed lag a further `course_lag_s`.
//!   `start_offset_s`: the GPS stream starts that long before IMU, wheels
//!   and steering (their earlier samples are dropped).
//!   Outliers jump 20–50 m in a random direction. Outages drop every fix
//!   stamped inside them (the error process still runs through them).
//! - Reference 20 Hz: RTK position with white error (σ 2 cm horizontal,
//!   3 cm vertical), VBOX-grade body velocities (σ 0.01 m/s), yaw (σ 0.05°,
//!   degrees ENU counter-clockwise from east, wrapped to (−180, 180]) and yaw
//!   rate (σ 0.002 rad/s).
pub mod car;
pub mod dynamics;
pub mod path;
pub mod sensors;

use std::collections::VecDeque;

use crate::geo::Enu;
use crate::log::{
    GpsFix, ImuSample, Log, RefSample, RoadSample, SteerAngle, SteeringSample, WheelSample,
    WheelUnit,
};
use crate::vehicle::{Vehicle, G};
pub use car::CarDiff;
use dynamics::{Phase, Road, Sim, Snapshot};
use path::{Path, Piece, SpeedLimits};
use sensors::{normal, rng, streams, GpsError};

/// Origin latitude: the Arlanda test track (assumed), degrees.
pub const ARLANDA_LAT_DEG: f64 = 59.65;
/// Origin longitude: the Arlanda test track (assumed), degrees.
pub const ARLANDA_LON_DEG: f64 = 17.93;
/// Origin height above the WGS-84 ellipsoid (≈ 40 m above sea level plus a
/// geoid height of ≈ 24 m; assumed), m.
pub const ARLANDA_HEIGHT_M: f64 = 64.0;
/// Initial heading of the manoeuvres, rad, ENU counter-clockwise from east (30°).
pub const DEFAULT_HEADING_RAD: f64 = std::f64::consts::FRAC_PI_6;
/// Road bank angle, rad (2°).
pub const DEFAULT_BANK_RAD: f64 = 2.0 * std::f64::consts::PI / 180.0;
/// Road slope angle, rad (0.5°).
pub const DEFAULT_SLOPE_RAD: f64 = 0.5 * std::f64::consts::PI / 180.0;
/// Default seed.
pub const DEFAULT_SEED: u64 = 2016;
/// Default IMU sample rate, Hz.
pub const DEFAULT_IMU_RATE_HZ: f64 = 100.0;
/// Default GPS fix rate, Hz.
pub const DEFAULT_GPS_RATE_HZ: f64 = 4.0;

/// The thesis's test manoeuvres.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scenario {
    /// Straight, a U-turn to the left, straight back; repeats are further
    /// U-turns (an oval).
    StraightUturn,
    /// Run-up, slalom through cones, run-out; repeats add a U-turn and the
    /// same slalom back.
    Slalom,
    /// Constant radius to the left, several laps.
    Circle,
}

impl Scenario {
    /// All scenarios, in the order of the thesis.
    pub const ALL: [Scenario; 3] = [Scenario::StraightUturn, Scenario::Slalom, Scenario::Circle];

    /// The scenario of a command-line name (`straight-uturn`, `slalom`, `circle`).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.name() == name)
    }

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Scenario::StraightUturn => "straight-uturn",
            Scenario::Slalom => "slalom",
            Scenario::Circle => "circle",
        }
    }
}

/// Geometry and speeds of a manoeuvre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Manoeuvre {
    /// Cruise speed, m/s.
    pub cruise_m_s: f64,
    /// Largest lateral acceleration the speed profile allows, m/s².
    pub max_lat_acc_m_s2: f64,
    /// Driving acceleration of the profile, m/s².
    pub accel_m_s2: f64,
    /// Braking deceleration of the profile (positive), m/s².
    pub decel_m_s2: f64,
    /// Straight legs (straight-uturn) or run-up/run-out (slalom), m.
    pub straight_m: f64,
    /// U-turn radius, m.
    pub turn_radius_m: f64,
    /// Clothoid length into and out of a U-turn, m.
    pub transition_m: f64,
    /// Circle radius, m.
    pub circle_radius_m: f64,
    /// Laps of the circle (without `duration_s`).
    pub laps: u32,
    /// Cone spacing D, m.
    pub cone_spacing_m: f64,
    /// Lateral distance at which the line passes each cone, m.
    pub cone_offset_m: f64,
    /// Number of cones (rounded up to odd, so the line ends on its entry line).
    pub cones: u32,
}

impl Manoeuvre {
    /// The default geometry of a scenario.
    pub fn for_scenario(s: Scenario) -> Self {
        let base = Manoeuvre {
            cruise_m_s: 10.0,
            max_lat_acc_m_s2: 3.5,
            accel_m_s2: 2.0,
            decel_m_s2: 2.5,
            straight_m: 120.0,
            turn_radius_m: 12.0,
            transition_m: 6.0,
            circle_radius_m: 20.0,
            laps: 3,
            cone_spacing_m: 24.0,
            cone_offset_m: 1.5,
            cones: 7,
        };
        match s {
            Scenario::StraightUturn => base,
            Scenario::Slalom => Manoeuvre {
                straight_m: 40.0,
                turn_radius_m: 15.0,
                ..base
            },
            Scenario::Circle => Manoeuvre {
                cruise_m_s: 8.0,
                ..base
            },
        }
    }
}

/// IMU options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuConfig {
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// White noise of each accelerometer, m/s² (1 σ).
    pub accel_noise_m_s2: f64,
    /// White noise of each gyro, rad/s (1 σ).
    pub gyro_noise_rad_s: f64,
    /// Constant bias of the yaw-rate gyro gz, rad/s.
    pub gyro_bias_rad_s: f64,
}

/// Wheel-speed options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelConfig {
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Effective rolling radius over the vehicle's `tyre_radius_m`, minus 1
    /// (0.01 = the real radius is 1 % larger), dimensionless.
    pub radius_error: f64,
    /// White noise, rad/s (1 σ).
    pub noise_rad_s: f64,
    /// Quantisation step, rad/s (0 = none).
    pub quantum_rad_s: f64,
    /// One vehicle speed in all four columns instead of four wheel speeds,
    /// as phones and OBD loggers record it: the mean of the rear wheels'
    /// true angular speeds, plus one noise draw, quantised (rad/s, like the
    /// four-wheel columns).
    pub single_speed: bool,
}

/// Steering-angle options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteeringConfig {
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// White noise on each road-wheel angle, rad (1 σ).
    pub noise_rad: f64,
}

/// GPS options.
#[derive(Debug, Clone, PartialEq)]
pub struct GpsConfig {
    /// Fix rate, Hz.
    pub rate_hz: f64,
    /// Horizontal CEP50 of the position error, m.
    pub cep50_m: f64,
    /// Share of the error variance in the Gauss–Markov bias, 0–1.
    pub bias_share: f64,
    /// Correlation time of the bias (eq. 2.35), s.
    pub bias_tau_s: f64,
    /// White noise on each velocity axis (course and speed), m/s (1 σ).
    pub velocity_noise_m_s: f64,
    /// Latency: a fix stamped t reports the position at t − latency, s.
    pub latency_s: f64,
    /// Fraction of fixes that jump 20–50 m, 0–1.
    pub outlier_rate: f64,
    /// Outages (from, to), s since the log's start: no fix stamped in [from, to).
    pub outages: Vec<(f64, f64)>,
    /// Extra lag of course and speed over ground behind the position, s: a
    /// fix stamped t reports the position at t − latency and the velocity at
    /// t − latency − this (receivers that filter their velocity, phones).
    pub course_lag_s: f64,
    /// The `hacc` written: this factor × the true per-axis 1 σ of the
    /// position error (phones report ~2–3× a 1 σ); `None` = no `hacc` at all.
    pub hacc_scale: Option<f64>,
    /// The GPS stream starts this long before the others, s: IMU, wheel and
    /// steering samples stamped before the first fix's stamp + this are
    /// dropped (fixes, road and reference are kept). 0 = all start together.
    pub start_offset_s: f64,
}

/// Reference (RTK/VBOX) options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthConfig {
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// White horizontal position error per axis, m (1 σ).
    pub position_noise_m: f64,
    /// White noise on vx and vy, m/s (1 σ).
    pub velocity_noise_m_s: f64,
    /// White noise on yaw, degrees (1 σ).
    pub yaw_noise_deg: f64,
    /// White noise on yaw rate, rad/s (1 σ).
    pub yaw_rate_noise_rad_s: f64,
}

/// Everything [`simulate`] needs besides the vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// Which manoeuvre.
    pub scenario: Scenario,
    /// Its geometry and speeds.
    pub manoeuvre: Manoeuvre,
    /// Seed of every random stream.
    pub seed: u64,
    /// Repeat the manoeuvre (laps, legs, passes) until the log lasts at least
    /// about this long, s; `None` = the manoeuvre once (the circle: `laps`).
    pub duration_s: Option<f64>,
    /// Time parked at each end, s.
    pub park_s: f64,
    /// Integration step, s.
    pub step_s: f64,
    /// Origin latitude, degrees.
    pub origin_lat_deg: f64,
    /// Origin longitude, degrees.
    pub origin_lon_deg: f64,
    /// Origin ellipsoidal height, m.
    pub origin_height_m: f64,
    /// Initial heading, rad, ENU counter-clockwise from east.
    pub heading0_rad: f64,
    /// Road bank angle, rad, + = left side up.
    pub bank_rad: f64,
    /// Road slope angle, rad, + = uphill.
    pub slope_rad: f64,
    pub imu: ImuConfig,
    pub wheels: WheelConfig,
    pub steering: SteeringConfig,
    pub gps: GpsConfig,
    pub truth: TruthConfig,
    /// How the simulated car differs from the vehicle file.
    pub car: CarDiff,
}

impl SimConfig {
    /// The defaults for a scenario.
    pub fn new(scenario: Scenario) -> Self {
        SimConfig {
            scenario,
            manoeuvre: Manoeuvre::for_scenario(scenario),
            seed: DEFAULT_SEED,
            duration_s: None,
            park_s: 5.0,
            step_s: 1e-3,
            origin_lat_deg: ARLANDA_LAT_DEG,
            origin_lon_deg: ARLANDA_LON_DEG,
            origin_height_m: ARLANDA_HEIGHT_M,
            heading0_rad: DEFAULT_HEADING_RAD,
            bank_rad: DEFAULT_BANK_RAD,
            slope_rad: DEFAULT_SLOPE_RAD,
            imu: ImuConfig {
                rate_hz: DEFAULT_IMU_RATE_HZ,
                accel_noise_m_s2: 0.05,
                gyro_noise_rad_s: 0.002,
                gyro_bias_rad_s: 0.0,
            },
            wheels: WheelConfig {
                rate_hz: 33.0,
                radius_error: 0.0,
                noise_rad_s: 0.03,
                quantum_rad_s: 0.01,
                single_speed: false,
            },
            steering: SteeringConfig {
                rate_hz: 50.0,
                noise_rad: 0.001,
            },
            gps: GpsConfig {
                rate_hz: DEFAULT_GPS_RATE_HZ,
                cep50_m: 2.5,
                bias_share: 0.3,
                bias_tau_s: 30.0,
                velocity_noise_m_s: 0.05,
                latency_s: 0.0,
                outlier_rate: 0.0,
                outages: Vec::new(),
                course_lag_s: 0.0,
                hacc_scale: Some(1.0),
                start_offset_s: 0.0,
            },
            truth: TruthConfig {
                rate_hz: 20.0,
                position_noise_m: 0.02,
                velocity_noise_m_s: 0.01,
                yaw_noise_deg: 0.05,
                yaw_rate_noise_rad_s: 0.002,
            },
            car: CarDiff::default(),
        }
    }

    /// Checks the values; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        let pos = [
            ("imu.rate_hz", self.imu.rate_hz),
            ("wheels.rate_hz", self.wheels.rate_hz),
            ("steering.rate_hz", self.steering.rate_hz),
            ("gps.rate_hz", self.gps.rate_hz),
            ("truth.rate_hz", self.truth.rate_hz),
            ("step_s", self.step_s),
            ("manoeuvre.cruise_m_s", self.manoeuvre.cruise_m_s),
            (
                "manoeuvre.max_lat_acc_m_s2",
                self.manoeuvre.max_lat_acc_m_s2,
            ),
            ("manoeuvre.accel_m_s2", self.manoeuvre.accel_m_s2),
            ("manoeuvre.decel_m_s2", self.manoeuvre.decel_m_s2),
            ("manoeuvre.turn_radius_m", self.manoeuvre.turn_radius_m),
            ("manoeuvre.circle_radius_m", self.manoeuvre.circle_radius_m),
            ("manoeuvre.cone_spacing_m", self.manoeuvre.cone_spacing_m),
        ];
        for (name, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name}: must be a positive number, got {v}"));
            }
        }
        if self.step_s > 0.01 {
            return Err(format!("step_s: at most 0.01 s, got {}", self.step_s));
        }
        if let Some(d) = self.duration_s {
            if !(d.is_finite() && d > 0.0 && d <= 86400.0) {
                return Err(format!("duration_s: must be in (0, 86400] s, got {d}"));
            }
        }
        if !(0.0..=5.0).contains(&self.gps.latency_s) {
            return Err(format!(
                "gps.latency_s: must be in [0, 5] s, got {}",
                self.gps.latency_s
            ));
        }
        if !(0.0..=5.0).contains(&self.gps.course_lag_s) {
            return Err(format!(
                "gps.course_lag_s: must be in [0, 5] s, got {}",
                self.gps.course_lag_s
            ));
        }
        if let Some(f) = self.gps.hacc_scale {
            if !(0.1..=10.0).contains(&f) {
                return Err(format!("gps.hacc_scale: must be in [0.1, 10], got {f}"));
            }
        }
        if !(0.0..=10.0).contains(&self.gps.start_offset_s) {
            return Err(format!(
                "gps.start_offset_s: must be in [0, 10] s, got {}",
                self.gps.start_offset_s
            ));
        }
        if !(0.0..=1.0).contains(&self.gps.outlier_rate) {
            return Err(format!(
                "gps.outlier_rate: must be in [0, 1], got {}",
                self.gps.outlier_rate
            ));
        }
        if !(-0.5..=0.5).contains(&self.wheels.radius_error) {
            return Err(format!(
                "wheels.radius_error: must be in [−0.5, 0.5], got {}",
                self.wheels.radius_error
            ));
        }
        for &(a, b) in &self.gps.outages {
            if !(a.is_finite() && b.is_finite() && a >= 0.0 && a < b) {
                return Err(format!("gps.outages: need 0 ≤ FROM < TO, got {a}:{b}"));
            }
        }
        let nonneg = [
            ("park_s", self.park_s),
            ("imu.accel_noise_m_s2", self.imu.accel_noise_m_s2),
            ("imu.gyro_noise_rad_s", self.imu.gyro_noise_rad_s),
            ("wheels.noise_rad_s", self.wheels.noise_rad_s),
            ("wheels.quantum_rad_s", self.wheels.quantum_rad_s),
            ("steering.noise_rad", self.steering.noise_rad),
            ("gps.cep50_m", self.gps.cep50_m),
            ("gps.bias_tau_s", self.gps.bias_tau_s),
            ("gps.velocity_noise_m_s", self.gps.velocity_noise_m_s),
            ("truth.position_noise_m", self.truth.position_noise_m),
            ("truth.velocity_noise_m_s", self.truth.velocity_noise_m_s),
            ("truth.yaw_noise_deg", self.truth.yaw_noise_deg),
            (
                "truth.yaw_rate_noise_rad_s",
                self.truth.yaw_rate_noise_rad_s,
            ),
        ];
        for (name, v) in nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name}: must be ≥ 0, got {v}"));
            }
        }
        self.car.validate()?;
        if !(0.0..=1.0).contains(&self.gps.bias_share) {
            return Err(format!(
                "gps.bias_share: must be in [0, 1], got {}",
                self.gps.bias_share
            ));
        }
        Ok(())
    }
}

/// The path pieces of `units` repeats of a scenario.
fn pieces(s: Scenario, m: &Manoeuvre, units: u32) -> Vec<Piece> {
    let units = units.max(1);
    let pi = std::f64::consts::PI;
    let mut out = Vec::new();
    match s {
        Scenario::StraightUturn => {
            out.push(Piece::straight(m.straight_m));
            for _ in 0..units {
                out.extend(path::turn(pi, m.turn_radius_m, m.transition_m));
                out.push(Piece::straight(m.straight_m));
            }
        }
        Scenario::Slalom => {
            let half_periods = (m.cones + 1).div_ceil(2) * 2;
            let pass = [
                Piece::straight(m.straight_m),
                Piece::Slalom {
                    spacing_m: m.cone_spacing_m,
                    offset_m: m.cone_offset_m,
                    half_periods,
                },
                Piece::straight(m.straight_m),
            ];
            out.extend(pass);
            for _ in 1..units {
                out.extend(path::turn(pi, m.turn_radius_m, m.transition_m));
                out.extend(pass);
            }
        }
        Scenario::Circle => {
            let k = 1.0 / m.circle_radius_m;
            out.push(Piece::Clothoid {
                len_m: 2.0 * pi * m.circle_radius_m * units as f64,
                k0: k,
                k1: k,
            });
        }
    }
    out
}

/// The path of a configuration: enough repeats for `duration_s`.
pub fn build_path(cfg: &SimConfig) -> Path {
    let m = &cfg.manoeuvre;
    let lim = SpeedLimits {
        cruise_m_s: m.cruise_m_s,
        max_lat_acc_m_s2: m.max_lat_acc_m_s2,
        accel_m_s2: m.accel_m_s2,
        decel_m_s2: m.decel_m_s2,
    };
    let base = match cfg.scenario {
        Scenario::Circle => m.laps.max(1),
        _ => 1,
    };
    let make = |n: u32| Path::new(&pieces(cfg.scenario, m, n), cfg.heading0_rad, &lim);
    let p = make(base);
    let Some(d) = cfg.duration_s else {
        return p;
    };
    // Parked time at both ends and ~2 s of final creeping on top of the profile.
    let t0 = p.profile_time() + 2.0 * cfg.park_s + 2.0;
    if t0 >= d {
        return p;
    }
    let per_unit = (make(base + 1).profile_time() - p.profile_time()).max(1.0);
    let extra = ((d - t0) / per_unit).ceil().min(1e6) as u32;
    make(base + extra)
}

/// Linear interpolation between two snapshots at time t.
fn interp(a: &Snapshot, b: &Snapshot, t: f64) -> Snapshot {
    let dt = b.t - a.t;
    let w = if dt > 0.0 {
        ((t - a.t) / dt).clamp(0.0, 1.0)
    } else {
        1.0
    };
    let l = |x: f64, y: f64| x + w * (y - x);
    let (sa, sb) = (&a.state, &b.state);
    let mut delta = [0.0; 4];
    for i in 0..4 {
        delta[i] = l(a.delta[i], b.delta[i]);
    }
    Snapshot {
        t,
        state: dynamics::State {
            x: l(sa.x, sb.x),
            y: l(sa.y, sb.y),
            psi: l(sa.psi, sb.psi),
            vx: l(sa.vx, sb.vx),
            vy: l(sa.vy, sb.vy),
            r: l(sa.r, sb.r),
        },
        fx: l(a.fx, b.fx),
        fy: l(a.fy, b.fy),
        delta,
        r_dot: l(a.r_dot, b.r_dot),
    }
}

/// A stream's sample clock: t_i = start + i / rate.
struct Clock {
    start: f64,
    period: f64,
    i: u64,
}

impl Clock {
    fn new(start: f64, rate_hz: f64) -> Self {
        Clock {
            start,
            period: 1.0 / rate_hz,
            i: 0,
        }
    }
    fn next_t(&self) -> f64 {
        self.start + self.i as f64 * self.period
    }
    /// The sample times in (.., t], advancing the clock.
    fn due(&mut self, t: f64, mut f: impl FnMut(f64)) {
        while self.next_t() <= t {
            f(self.next_t());
            self.i += 1;
        }
    }
}

/// Wraps degrees to (−180, 180].
fn wrap_deg(d: f64) -> f64 {
    let w = d.rem_euclid(360.0);
    if w > 180.0 {
        w - 360.0
    } else {
        w
    }
}

/// Simulates one log. Pure: the same config and vehicle give the same log.
/// Expects a config that passes [`SimConfig::validate`]; out-of-range values
/// are clamped rather than trusted (no panic).
pub fn simulate(cfg: &SimConfig, veh: &Vehicle) -> Log {
    let car = cfg.car.apply(veh);
    let veh = &car;
    let mount = car.mounting;
    let path = build_path(cfg);
    let road = Road {
        bank: cfg.bank_rad,
        slope: cfg.slope_rad,
    };
    let mut sim = Sim::new(veh, &path, road);
    let h = cfg.step_s.clamp(1e-5, 0.01);
    let ctrl_every = ((1.0 / (dynamics::CONTROL_HZ * h)).round() as u64).max(1);
    let park = cfg.park_s.max(0.0);
    // A cap, should the driver never come to rest.
    let t_cap = 2.0 * park + 2.0 * path.profile_time() + 120.0;
    let enu = Enu::new(cfg.origin_lat_deg, cfg.origin_lon_deg, cfg.origin_height_m);
    let positions = veh.wheel_positions();
    let r_eff = veh.tyre_radius_m * (1.0 + cfg.wheels.radius_error.clamp(-0.9, 10.0));
    let rate = |r: f64| if r.is_finite() && r > 0.0 { r } else { 1.0 };

    let mut rng_imu = rng(cfg.seed, streams::IMU);
    let mut rng_wh = rng(cfg.seed, streams::WHEELS);
    let mut rng_st = rng(cfg.seed, streams::STEERING);
    let mut rng_gps = rng(cfg.seed, streams::GPS);
    let mut rng_out = rng(cfg.seed, streams::GPS_OUTLIERS);
    let mut rng_tr = rng(cfg.seed, streams::TRUTH);
    let g = &cfg.gps;
    let gps_period = 1.0 / rate(g.rate_hz);
    let mut gps_err = GpsError::new(g.cep50_m, g.bias_share, g.bias_tau_s, &mut rng_gps);

    let mut c_imu = Clock::new(0.003, rate(cfg.imu.rate_hz));
    let mut c_wh = Clock::new(0.011, rate(cfg.wheels.rate_hz));
    let mut c_st = Clock::new(0.007, rate(cfg.steering.rate_hz));
    let mut c_tr = Clock::new(0.0, rate(cfg.truth.rate_hz));
    let mut c_road = Clock::new(0.0, 1.0);
    // GPS: clock on measurement time; the stamp is measurement time + latency.
    let latency = g.latency_s.max(0.0);
    let gps_start = 0.12;
    let mut c_gps = Clock::new(gps_start - latency, rate(g.rate_hz));
    while c_gps.next_t() < 0.0 {
        c_gps.i += 1;
    }
    let first_fix_t = c_gps.next_t() + latency;
    // Snapshots of the last `course_lag` s (+ margin), only with a course lag.
    let course_lag = g.course_lag_s.max(0.0);
    let mut history: VecDeque<Snapshot> = VecDeque::new();

    let mut log = Log {
        source: format!("simulated {} (seed {})", cfg.scenario.name(), cfg.seed),
        wheel_unit: WheelUnit::AngularRadPerS,
        ..Default::default()
    };
    let (cb, cs) = (cfg.bank_rad.cos(), cfg.slope_rad.cos());
    let mut t_stop: Option<f64> = None;
    let mut k: u64 = 0;
    let mut prev: Option<Snapshot> = None;
    loop {
        let t = k as f64 * h;
        if k % ctrl_every == 0 {
            sim.control(t, park);
        }
        let now = sim.snapshot(t);
        let a = prev.unwrap_or(now);
        let at = |ts: f64| interp(&a, &now, ts);
        if course_lag > 0.0 {
            history.push_back(now);
            while history.len() > 2 && history[1].t < t - course_lag - 0.1 {
                history.pop_front();
            }
        }

        c_imu.due(t, |ts| {
            let s = at(ts);
            let an = cfg.imu.accel_noise_m_s2;
            let gn = cfg.imu.gyro_noise_rad_s;
            let (f, w) = car::imu_reading(&mount, &s, G * cb * cs);
            log.imu.push(ImuSample {
                t: ts,
                ax: Some(f[0] + an * normal(&mut rng_imu)),
                ay: f[1] + an * normal(&mut rng_imu),
                az: Some(f[2] + an * normal(&mut rng_imu)),
                gx: Some(w[0] + gn * normal(&mut rng_imu)),
                gy: Some(w[1] + gn * normal(&mut rng_imu)),
                gz: w[2] + cfg.imu.gyro_bias_rad_s + gn * normal(&mut rng_imu),
            });
        });
        c_wh.due(t, |ts| {
            let s = at(ts);
            let st = &s.state;
            let hub: [f64; 4] = std::array::from_fn(|i| {
                let (xi, yi) = positions[i];
                let (sd, cd) = s.delta[i].sin_cos();
                cd * (st.vx - st.r * yi) + sd * (st.vy + st.r * xi)
            });
            let n: [f64; 4] = std::array::from_fn(|_| normal(&mut rng_wh));
            // Hub speed (m/s) and noise draw → measured ω, rad/s; 0 at rest.
            let omega = |hub: f64, n: f64| {
                let w = hub / r_eff + cfg.wheels.noise_rad_s * n;
                let q = cfg.wheels.quantum_rad_s;
                match (hub.abs() > 1e-9, q > 0.0) {
                    (false, _) => 0.0,
                    (true, true) => (w / q).round() * q,
                    (true, false) => w,
                }
            };
            let speed = if cfg.wheels.single_speed {
                [omega(0.5 * (hub[2] + hub[3]), n[2]); 4]
            } else {
                std::array::from_fn(|i| omega(hub[i], n[i]))
            };
            log.wheels.push(WheelSample { t: ts, speed });
        });
        c_st.due(t, |ts| {
            let s = at(ts);
            let mut d = s.delta;
            for (i, di) in d.iter_mut().enumerate() {
                let n = normal(&mut rng_st);
                if i < 2 || veh.four_wheel_steering {
                    *di += cfg.steering.noise_rad * n;
                }
            }
            log.steering.push(SteeringSample {
                t: ts,
                angle: SteerAngle::RoadWheels(d),
            });
        });
        c_tr.due(t, |ts| {
            let s = at(ts);
            let st = &s.state;
            let tc = &cfg.truth;
            // The reference measures at its own point of the body.
            let (off, (vx_ref, vy_ref)) = car::antenna(st, mount.reference_position_m);
            let e = st.x + off[0] + tc.position_noise_m * normal(&mut rng_tr);
            let n = st.y + off[1] + tc.position_noise_m * normal(&mut rng_tr);
            let u = off[2] + 1.5 * tc.position_noise_m * normal(&mut rng_tr);
            let (lat, lon, alt) = enu.to_geodetic([e, n, u]);
            log.truth.push(RefSample {
                t: ts,
                lat,
                lon,
                alt: Some(alt),
                vx: Some(vx_ref + tc.velocity_noise_m_s * normal(&mut rng_tr)),
                vy: Some(vy_ref + tc.velocity_noise_m_s * normal(&mut rng_tr)),
                yaw: Some(wrap_deg(
                    st.psi.to_degrees() + tc.yaw_noise_deg * normal(&mut rng_tr),
                )),
                yaw_rate: Some(st.r + tc.yaw_rate_noise_rad_s * normal(&mut rng_tr)),
            });
        });
        c_road.due(t, |ts| {
            log.road.push(RoadSample {
                t: ts,
                bank: cfg.bank_rad,
                slope: cfg.slope_rad,
            });
        });
        c_gps.due(t, |tm| {
            let s = at(tm);
            let st = &s.state;
            let err = gps_err.next(gps_period, &mut rng_gps);
            // Course and speed: the state course_lag earlier (before the
            // start: the first snapshot, parked).
            let sv = if course_lag > 0.0 {
                let (tv, n) = (tm - course_lag, history.len());
                let i = history
                    .partition_point(|h| h.t <= tv)
                    .clamp(1, n.max(2) - 1);
                interp(&history[i - 1], &history[i.min(n - 1)], tv)
            } else {
                s
            };
            // The antenna's velocity at its lever arm.
            let (sp, cp) = sv.state.psi.sin_cos();
            let (_, (vx, vy)) = car::antenna(&sv.state, mount.gps_antenna_position_m);
            let ve = vx * cp - vy * sp + g.velocity_noise_m_s * normal(&mut rng_gps);
            let vn = vx * sp + vy * cp + g.velocity_noise_m_s * normal(&mut rng_gps);
            // Outlier draws from their own stream, one set per fix.
            let (u, ang, mag) = (
                rand::Rng::random::<f64>(&mut rng_out),
                rand::Rng::random::<f64>(&mut rng_out),
                rand::Rng::random::<f64>(&mut rng_out),
            );
            let (mut de, mut dn) = (err[0], err[1]);
            if u < g.outlier_rate {
                let jump = 20.0 + 30.0 * mag;
                let a = std::f64::consts::TAU * ang;
                de += jump * a.cos();
                dn += jump * a.sin();
            }
            let stamp = tm + latency;
            if g.outages.iter().any(|&(a, b)| stamp >= a && stamp < b) {
                return;
            }
            let (off, _) = car::antenna(st, mount.gps_antenna_position_m);
            let (lat, lon, alt) =
                enu.to_geodetic([st.x + off[0] + de, st.y + off[1] + dn, off[2] + err[2]]);
            log.gps.push(GpsFix {
                t: stamp,
                lat,
                lon,
                alt: Some(alt),
                course: Some(ve.atan2(vn).to_degrees().rem_euclid(360.0)),
                speed: Some(ve.hypot(vn)),
                hacc: g.hacc_scale.map(|f| f * gps_err.sigma_m()),
            });
        });

        if sim.phase == Phase::ParkedEnd && t_stop.is_none() {
            t_stop = Some(t);
        }
        let done = t_stop.is_some_and(|ts| t >= ts + park) || t >= t_cap;
        if done {
            break;
        }
        prev = Some(now);
        sim.step(h);
        k += 1;
    }
    // Fixes stamped after the last simulated instant (latency) are dropped.
    let t_end = k as f64 * h;
    log.gps.retain(|f| f.t <= t_end);
    if g.start_offset_s > 0.0 {
        let t0 = first_fix_t + g.start_offset_s;
        log.imu.retain(|s| s.t >= t0);
        log.wheels.retain(|s| s.t >= t0);
        log.steering.retain(|s| s.t >= t0);
    }
    log
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate() {
        for s in [Scenario::StraightUturn, Scenario::Slalom, Scenario::Circle] {
            assert_eq!(SimConfig::new(s).validate(), Ok(()));
        }
        let mut c = SimConfig::new(Scenario::Circle);
        c.gps.outages.push((10.0, 5.0));
        assert!(c.validate().unwrap_err().contains("outages"));
        let c = SimConfig::new(Scenario::Circle);
        let mut bad = [c.clone(), c.clone(), c.clone()];
        bad[0].gps.course_lag_s = 5.5;
        bad[1].gps.hacc_scale = Some(0.0);
        bad[2].gps.start_offset_s = -1.0;
        for (b, field) in bad
            .iter()
            .zip(["course_lag_s", "hacc_scale", "start_offset_s"])
        {
            assert!(b.validate().unwrap_err().contains(field), "{field}");
        }
        let mut ok = c;
        ok.gps.hacc_scale = None;
        assert_eq!(ok.validate(), Ok(()));
    }

    #[test]
    fn duration_adds_repeats() {
        let mut c = SimConfig::new(Scenario::StraightUturn);
        let one = build_path(&c).length();
        c.duration_s = Some(600.0);
        let long = build_path(&c);
        assert!(long.length() > 4.0 * one);
        assert!(long.profile_time() + 2.0 * c.park_s >= 600.0 - 30.0);
    }

    #[test]
    fn scenario_names_round_trip() {
        for s in Scenario::ALL {
            assert_eq!(Scenario::from_name(s.name()), Some(s));
        }
        assert_eq!(Scenario::from_name("figure-eight"), None);
    }

    #[test]
    fn wrap_deg_range() {
        assert_eq!(wrap_deg(190.0), -170.0);
        assert_eq!(wrap_deg(-180.0), 180.0);
        assert_eq!(wrap_deg(45.0), 45.0);
    }
}
