//! Vehicle parameters: the default RCV (Table 3.1), the RAV4, or a TOML file.
//!
//! Every quantity carries its unit in its name. The built-in vehicles are the
//! files under `vehicles/`, compiled in so that `--vehicle rcv` needs no file.
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::log::SteerAngle;
use crate::mounting::Mounting;

/// Standard gravity, m/s².
pub const G: f64 = 9.80665;

/// Magic Formula shape parameters (eq. 2.20): `F = D sin(C atan(B α − E (B α − atan(B α))))`
/// with `D = mu · Fz` and `B = Cα / (C · D)` so that the slope at the origin
/// equals the cornering stiffness.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MagicFormula {
    /// Shape factor C, dimensionless.
    pub c: f64,
    /// Peak friction coefficient µ, dimensionless (D = µ Fz).
    pub mu: f64,
    /// Curvature factor E, dimensionless.
    pub e: f64,
}

/// A vehicle as the models need it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Vehicle {
    /// Name used in reports.
    pub name: String,
    /// Total mass m, kg.
    pub mass_kg: f64,
    /// Mass of the rotating parts, kg (adds to the longitudinal inertia).
    pub rotating_mass_kg: f64,
    /// Yaw moment of inertia Jz, kg m².
    pub yaw_inertia_kg_m2: f64,
    /// Wheelbase L = lf + lr, m.
    pub wheelbase_m: f64,
    /// Distance from the front axle back to the centre of gravity lf, m.
    pub cog_to_front_m: f64,
    /// Front track width, m.
    pub track_front_m: f64,
    /// Rear track width, m.
    pub track_rear_m: f64,
    /// Height of the centre of gravity, m (load transfer).
    pub cog_height_m: f64,
    /// Nominal tyre rolling radius, m (eq. 3.5).
    pub tyre_radius_m: f64,
    /// Cornering stiffness of one front tyre Cα,f, N/rad (eq. 2.18).
    pub cornering_stiffness_front_n_per_rad: f64,
    /// Cornering stiffness of one rear tyre Cα,r, N/rad (eq. 2.18).
    pub cornering_stiffness_rear_n_per_rad: f64,
    /// Largest road-wheel angle, rad.
    pub max_steer_rad: f64,
    /// True when the rear wheels steer too (the RCV).
    pub four_wheel_steering: bool,
    /// Steering-wheel angle over road-wheel angle, dimensionless (`sw` logs).
    pub steering_ratio: f64,
    /// Steering zero offset, rad (optional, default 0): what the steering
    /// sensor reads when the car runs straight, subtracted before the
    /// ratio; on the steering wheel for `sw` logs, on the front road wheels
    /// for `d_*` logs (`rcv-est calibrate` fits it).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub steering_offset_rad: f64,
    /// Magic Formula tyre shape.
    pub magic_formula: MagicFormula,
    /// Where the IMU, the GPS antenna and the reference sit (optional
    /// `[mounting]` section; default: all at the CoG, IMU axes = body axes).
    #[serde(default, skip_serializing_if = "Mounting::is_zero")]
    pub mounting: Mounting,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

const RCV_TOML: &str = include_str!("../vehicles/rcv.toml");
const RAV4_TOML: &str = include_str!("../vehicles/rav4.toml");

impl Default for Vehicle {
    fn default() -> Self {
        Vehicle::rcv()
    }
}

impl Vehicle {
    /// The KTH Research Concept Vehicle of Table 3.1.
    pub fn rcv() -> Self {
        Self::from_toml_str(RCV_TOML, Path::new("vehicles/rcv.toml"))
            .unwrap_or_else(|e| unreachable!("built-in vehicle file: {e}"))
    }

    /// The Toyota RAV4 of the comma2k19 sample log.
    pub fn rav4() -> Self {
        Self::from_toml_str(RAV4_TOML, Path::new("vehicles/rav4.toml"))
            .unwrap_or_else(|e| unreachable!("built-in vehicle file: {e}"))
    }

    /// The built-in vehicle names.
    pub const BUILT_IN: [&'static str; 2] = ["rcv", "rav4"];

    /// A built-in name ([`Vehicle::BUILT_IN`]) or a path to a TOML file. A
    /// spec that is neither (no such file) is an error that lists the
    /// built-in names, and says when it is one of them in other letter case.
    pub fn by_name_or_file(spec: &str) -> Result<Self> {
        match spec {
            "rcv" => Ok(Self::rcv()),
            "rav4" => Ok(Self::rav4()),
            path if !Path::new(path).exists() => {
                let lower = path.to_ascii_lowercase();
                let case = if Self::BUILT_IN.contains(&lower.as_str()) {
                    format!(" (names are lower case: `{lower}`)")
                } else {
                    String::new()
                };
                Err(Error::BadConfig {
                    path: path.into(),
                    message: format!(
                        "neither a built-in vehicle nor a file: the built-in names are {}{case}; \
                         else give the path of a vehicle TOML file (vehicles/*.toml)",
                        Self::BUILT_IN.map(|n| format!("`{n}`")).join(", ")
                    ),
                })
            }
            path => Self::from_file(Path::new(path)),
        }
    }

    /// Reads a vehicle TOML file.
    pub fn from_file(path: &Path) -> Result<Self> {
        Self::from_toml_str(&crate::io::read_text(path)?, path)
    }

    /// Parses and validates a vehicle from TOML text; `path` is for messages.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self> {
        crate::io::parse_toml(text, path, |x: &Vehicle| x.validate())
    }

    fn validate(&self) -> std::result::Result<(), String> {
        let positive = [
            ("mass_kg", self.mass_kg),
            ("yaw_inertia_kg_m2", self.yaw_inertia_kg_m2),
            ("wheelbase_m", self.wheelbase_m),
            ("track_front_m", self.track_front_m),
            ("track_rear_m", self.track_rear_m),
            ("tyre_radius_m", self.tyre_radius_m),
            (
                "cornering_stiffness_front_n_per_rad",
                self.cornering_stiffness_front_n_per_rad,
            ),
            (
                "cornering_stiffness_rear_n_per_rad",
                self.cornering_stiffness_rear_n_per_rad,
            ),
            ("max_steer_rad", self.max_steer_rad),
            ("steering_ratio", self.steering_ratio),
            ("magic_formula.c", self.magic_formula.c),
            ("magic_formula.mu", self.magic_formula.mu),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!(
                    "field `{name}`: must be a positive number, got {v}"
                ));
            }
        }
        for (name, v) in [
            ("rotating_mass_kg", self.rotating_mass_kg),
            ("cog_height_m", self.cog_height_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("field `{name}`: must be ≥ 0, got {v}"));
            }
        }
        if !(self.cog_to_front_m > 0.0 && self.cog_to_front_m < self.wheelbase_m) {
            return Err(format!(
                "field `cog_to_front_m`: must lie inside the wheelbase (0, {}), got {}",
                self.wheelbase_m, self.cog_to_front_m
            ));
        }
        if !(self.steering_offset_rad.is_finite() && self.steering_offset_rad.abs() < 1.0) {
            return Err(format!(
                "field `steering_offset_rad`: must be a number in (−1, 1) rad, got {}",
                self.steering_offset_rad
            ));
        }
        if !self.magic_formula.e.is_finite() || self.magic_formula.e >= 1.0 {
            return Err("field `magic_formula.e`: must be < 1".into());
        }
        self.mounting.validate()
    }

    /// lf: CoG to front axle, m.
    pub fn lf(&self) -> f64 {
        self.cog_to_front_m
    }

    /// lr: CoG to rear axle, m.
    pub fn lr(&self) -> f64 {
        self.wheelbase_m - self.cog_to_front_m
    }

    /// Static vertical load on one front tyre, N.
    pub fn static_load_front_n(&self) -> f64 {
        0.5 * self.mass_kg * G * self.lr() / self.wheelbase_m
    }

    /// Static vertical load on one rear tyre, N.
    pub fn static_load_rear_n(&self) -> f64 {
        0.5 * self.mass_kg * G * self.lf() / self.wheelbase_m
    }

    /// Wheel positions (x forward, y left) relative to the CoG, m: fl, fr, rl, rr.
    pub fn wheel_positions(&self) -> [(f64, f64); 4] {
        let (wf, wr) = (0.5 * self.track_front_m, 0.5 * self.track_rear_m);
        [
            (self.lf(), wf),
            (self.lf(), -wf),
            (-self.lr(), wr),
            (-self.lr(), -wr),
        ]
    }

    /// Road-wheel angles fl, fr, rl, rr (rad) of a steering measurement,
    /// clamped to ±`max_steer_rad`. A steering-wheel angle is divided by the
    /// steering ratio and applied to the front axle only. The steering zero
    /// offset is subtracted first (from the steering wheel, or from the
    /// front road wheels).
    pub fn road_wheel_angles(&self, angle: &SteerAngle) -> [f64; 4] {
        let lim = self.max_steer_rad;
        let c = |d: f64| d.clamp(-lim, lim);
        match *angle {
            SteerAngle::RoadWheels(d) => {
                let rear = |d: f64| if self.four_wheel_steering { c(d) } else { 0.0 };
                let o = self.steering_offset_rad;
                [c(d[0] - o), c(d[1] - o), rear(d[2]), rear(d[3])]
            }
            SteerAngle::SteeringWheel(sw) => {
                let d = c((sw - self.steering_offset_rad) / self.steering_ratio);
                [d, d, 0.0, 0.0]
            }
        }
    }
}
