//! Sensor mounting: where the IMU, the GPS antenna and the reference sit on
//! the car, and how the IMU is turned (the `[mounting]` section of a vehicle
//! TOML, issue 15).
//!
//! Body frame: origin at the centre of gravity, x forward, y left, z up, m.
//! The IMU's axes are the body axes turned by roll φ about x, then pitch θ
//! about y, then yaw ψ about z (intrinsic z-y-x, the aerospace order):
//! R = Rz(ψ) Ry(θ) Rx(φ) maps a vector from IMU axes into body axes, and an
//! IMU measures Rᵀ v of a body vector v.
//!
//! A rigid body turning at ω with angular acceleration ω̇ has, at a point p
//! from the CoG, the acceleration a_p = a + ω̇ × p + ω × (ω × p) and the
//! velocity v_p = v + ω × p. Gravity is the same everywhere, so the same
//! terms carry the specific force (what an accelerometer reads) from the CoG
//! to p.
use nalgebra::{Matrix3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};

/// The `[mounting]` section: every key optional, default 0 (everything at
/// the CoG, IMU axes = body axes).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Mounting {
    /// IMU position from the CoG, body frame [x, y, z], m.
    pub imu_position_m: [f64; 3],
    /// IMU axes relative to the body axes [roll, pitch, yaw], degrees.
    pub imu_rotation_deg: [f64; 3],
    /// GPS antenna position from the CoG, body frame [x, y, z], m.
    pub gps_antenna_position_m: [f64; 3],
    /// Where the reference (RTK/VBOX) measures, from the CoG [x, y, z], m.
    pub reference_position_m: [f64; 3],
}

impl Mounting {
    /// True when every key is 0 (the default: nothing to correct).
    pub fn is_zero(&self) -> bool {
        *self == Mounting::default()
    }

    /// True when the IMU sits at the CoG in the body axes (its position and
    /// rotation 0): its reading is used as it is, and the fuse path reads
    /// it lean ([`crate::log::ImuLean`]).
    pub fn imu_at_cog(&self) -> bool {
        self.imu_position_m == [0.0; 3] && self.imu_rotation_deg == [0.0; 3]
    }

    /// Checks that every value is finite and within reason (positions within
    /// 20 m of the CoG, angles within ±180°); the message names the key.
    pub fn validate(&self) -> Result<(), String> {
        let arrays = [
            ("imu_position_m", self.imu_position_m, 20.0),
            ("imu_rotation_deg", self.imu_rotation_deg, 180.0),
            ("gps_antenna_position_m", self.gps_antenna_position_m, 20.0),
            ("reference_position_m", self.reference_position_m, 20.0),
        ];
        for (name, v, lim) in arrays {
            if let Some(x) = v.iter().find(|x| !(x.is_finite() && x.abs() <= lim)) {
                return Err(format!(
                    "field `mounting.{name}`: each value must be a number in [−{lim}, {lim}], got {x}"
                ));
            }
        }
        Ok(())
    }

    /// R: IMU axes → body axes (see the module doc).
    pub fn imu_rotation(&self) -> Matrix3<f64> {
        rotation_deg(self.imu_rotation_deg)
    }
}

/// The body point that `estimates.csv` describes (`fuse --output-point`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum OutputPoint {
    /// The centre of gravity (the estimator's own point).
    #[default]
    Cog,
    /// The GPS antenna (`gps_antenna_position_m`).
    Gps,
    /// Where the reference measures (`reference_position_m`).
    Reference,
}

impl OutputPoint {
    /// The point's position from the CoG, body frame, m.
    pub fn position_m(self, m: &Mounting) -> [f64; 3] {
        match self {
            OutputPoint::Cog => [0.0; 3],
            OutputPoint::Gps => m.gps_antenna_position_m,
            OutputPoint::Reference => m.reference_position_m,
        }
    }
}

/// The points a `fuse` run used, for `summary.json` (`output_point`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PointsUsed {
    /// The point `estimates.csv` describes.
    pub estimates: OutputPoint,
    /// Its position from the CoG, body frame, m.
    pub estimates_position_m: [f64; 3],
    /// The point the accuracy (`cep`) compares at: the reference's, m.
    pub accuracy_position_m: [f64; 3],
}

impl PointsUsed {
    /// The points of output `p` on a car mounted as `m`.
    pub fn new(p: OutputPoint, m: &Mounting) -> Self {
        PointsUsed {
            estimates: p,
            estimates_position_m: p.position_m(m),
            accuracy_position_m: m.reference_position_m,
        }
    }
}

/// Rz(yaw) Ry(pitch) Rx(roll) of [roll, pitch, yaw] in degrees.
pub fn rotation_deg(rpy_deg: [f64; 3]) -> Matrix3<f64> {
    let [r, p, y] = rpy_deg.map(f64::to_radians);
    Rotation3::from_euler_angles(r, p, y).into_inner()
}

/// ω̇ × p + ω × (ω × p): what a point p (m) adds to the CoG's acceleration
/// on a body turning at ω (rad/s) with angular acceleration ω̇ (rad/s²), m/s².
pub fn lever_acceleration(
    omega: Vector3<f64>,
    omega_dot: Vector3<f64>,
    p: [f64; 3],
) -> Vector3<f64> {
    let p = Vector3::from(p);
    omega_dot.cross(&p) + omega.cross(&omega.cross(&p))
}

/// The planar velocity of a point p (body frame, m) of a car with CoG
/// velocity (vx, vy) (m/s, body) turning at yaw rate r (rad/s): v + ω × p.
pub fn point_velocity(vx: f64, vy: f64, r: f64, p: [f64; 3]) -> (f64, f64) {
    (vx - r * p[1], vy + r * p[0])
}

/// The ENU offset (east, north) of a body point p at heading ψ (rad, ENU
/// counter-clockwise from east), m.
pub fn enu_offset(psi: f64, p: [f64; 3]) -> (f64, f64) {
    let (s, c) = psi.sin_cos();
    (c * p[0] - s * p[1], s * p[0] + c * p[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_turns_axes_the_stated_way() {
        // Yaw +90°: the IMU's x axis points along body y (left).
        let r = rotation_deg([0.0, 0.0, 90.0]);
        let x_imu_in_body = r * Vector3::x();
        assert!((x_imu_in_body - Vector3::y()).norm() < 1e-12);
        // Roll +90°: the IMU's y axis points along body z (up).
        let r = rotation_deg([90.0, 0.0, 0.0]);
        assert!((r * Vector3::y() - Vector3::z()).norm() < 1e-12);
        // Pitch +90°: the IMU's z axis points along body x.
        let r = rotation_deg([0.0, 90.0, 0.0]);
        assert!((r * Vector3::z() - Vector3::x()).norm() < 1e-12);
        // Order z-y-x: Rz Ry Rx.
        let (a, b, c) = (10.0f64, -20.0f64, 30.0f64);
        let rx = Rotation3::from_axis_angle(&Vector3::x_axis(), a.to_radians());
        let ry = Rotation3::from_axis_angle(&Vector3::y_axis(), b.to_radians());
        let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), c.to_radians());
        let want = (rz * ry * rx).into_inner();
        assert!((rotation_deg([a, b, c]) - want).norm() < 1e-12);
    }

    #[test]
    fn lever_terms_of_a_steady_turn_point_to_the_centre() {
        // Steady yaw rate r, point 1 m ahead: centripetal −r² along x.
        let w = Vector3::new(0.0, 0.0, 0.5);
        let a = lever_acceleration(w, Vector3::zeros(), [1.0, 0.0, 0.0]);
        assert!((a - Vector3::new(-0.25, 0.0, 0.0)).norm() < 1e-12);
        // Yaw acceleration ṙ, point 2 m ahead: tangential +2 ṙ along y.
        let a = lever_acceleration(
            Vector3::zeros(),
            Vector3::new(0.0, 0.0, 0.3),
            [2.0, 0.0, 0.0],
        );
        assert!((a - Vector3::new(0.0, 0.6, 0.0)).norm() < 1e-12);
        assert_eq!(point_velocity(10.0, 0.0, 0.5, [0.0, 1.0, 0.0]), (9.5, 0.0));
        let (e, n) = enu_offset(std::f64::consts::FRAC_PI_2, [1.0, 0.0, 0.0]);
        assert!(e.abs() < 1e-12 && (n - 1.0).abs() < 1e-12);
    }

    #[test]
    fn validate_names_the_key() {
        let mut m = Mounting::default();
        assert!(m.is_zero() && m.validate().is_ok());
        m.imu_rotation_deg[2] = f64::NAN;
        assert!(m
            .validate()
            .unwrap_err()
            .contains("mounting.imu_rotation_deg"));
    }
}
