//! How the simulated car differs from the vehicle file (issue 15): softer or
//! stiffer tyres, a heavier car, and sensors off the centre of gravity.
//!
//! [`CarDiff::apply`] gives the vehicle the simulator drives (cornering
//! stiffness × `cornering_scale`, mass and yaw inertia × `mass_scale`);
//! [`imu_reading`] is what an IMU at `imu_position_m`, turned by
//! `imu_rotation_deg`, measures; [`antenna`] is the GPS antenna's position
//! and velocity at its lever arm. The reference stays where the vehicle
//! file's `[mounting] reference_position_m` says (default: the CoG).
use nalgebra::Vector3;

use crate::mounting::{enu_offset, lever_acceleration, point_velocity, Mounting};
use crate::vehicle::Vehicle;

use super::dynamics::{Snapshot, State};

/// The simulated car's differences from the vehicle file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CarDiff {
    /// Where the simulated sensors sit (`None`: the vehicle file's `[mounting]`).
    pub mounting: Option<Mounting>,
    /// Factor on both axles' cornering stiffness, dimensionless (1 = the file's).
    pub cornering_scale: f64,
    /// Factor on the mass and the yaw inertia, dimensionless (1 = the file's).
    pub mass_scale: f64,
}

impl Default for CarDiff {
    fn default() -> Self {
        CarDiff {
            mounting: None,
            cornering_scale: 1.0,
            mass_scale: 1.0,
        }
    }
}

impl CarDiff {
    /// The vehicle the simulator drives: `veh` with the scales and the
    /// mounting applied.
    pub fn apply(&self, veh: &Vehicle) -> Vehicle {
        let mut v = veh.clone();
        v.cornering_stiffness_front_n_per_rad *= self.cornering_scale;
        v.cornering_stiffness_rear_n_per_rad *= self.cornering_scale;
        v.mass_kg *= self.mass_scale;
        v.yaw_inertia_kg_m2 *= self.mass_scale;
        if let Some(m) = self.mounting {
            v.mounting = m;
        }
        v
    }

    /// Checks the values; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            ("car.cornering_scale", self.cornering_scale),
            ("car.mass_scale", self.mass_scale),
        ] {
            if !(v.is_finite() && (0.2..=5.0).contains(&v)) {
                return Err(format!("{name}: must be in [0.2, 5], got {v}"));
            }
        }
        self.mounting.map_or(Ok(()), |m| m.validate())
    }
}

/// Noise-free IMU reading (accelerometer [x, y, z] m/s², gyro [x, y, z]
/// rad/s, in the IMU's axes) of an IMU mounted as `m`, given the CoG's
/// snapshot and the CoG's vertical specific force `fz` (m/s²). The car has
/// no roll or pitch motion: ω = (0, 0, r), ω̇ = (0, 0, ṙ).
pub fn imu_reading(m: &Mounting, s: &Snapshot, fz: f64) -> ([f64; 3], [f64; 3]) {
    let w = Vector3::new(0.0, 0.0, s.state.r);
    let wd = Vector3::new(0.0, 0.0, s.r_dot);
    let f_body = Vector3::new(s.fx, s.fy, fz) + lever_acceleration(w, wd, m.imu_position_m);
    let rt = m.imu_rotation().transpose();
    let (f, g) = (rt * f_body, rt * w);
    ([f.x, f.y, f.z], [g.x, g.y, g.z])
}

/// A body point p's ENU position offset (east, north, up) from the CoG and
/// its body-frame velocity (vx, vy), m and m/s.
pub fn antenna(st: &State, p: [f64; 3]) -> ([f64; 3], (f64, f64)) {
    let (de, dn) = enu_offset(st.psi, p);
    ([de, dn, p[2]], point_velocity(st.vx, st.vy, st.r, p))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn snap(r: f64, r_dot: f64, fx: f64, fy: f64) -> Snapshot {
        Snapshot {
            state: State {
                r,
                vx: 10.0,
                ..Default::default()
            },
            fx,
            fy,
            r_dot,
            ..Default::default()
        }
    }

    #[test]
    fn imu_at_the_cog_reads_the_cog() {
        let s = snap(0.3, 0.1, 0.5, 3.0);
        let (a, g) = imu_reading(&Mounting::default(), &s, 9.8);
        assert_eq!(a, [0.5, 3.0, 9.8]);
        assert_eq!(g, [0.0, 0.0, 0.3]);
    }

    #[test]
    fn imu_ahead_and_left_adds_the_lever_terms() {
        // p = (1.2, 0.3, 0): ax += −r² px − ṙ py, ay += −r² py + ṙ px.
        let m = Mounting {
            imu_position_m: [1.2, 0.3, 0.0],
            ..Default::default()
        };
        let (r, rd) = (0.5, 0.2);
        let (a, _) = imu_reading(&m, &snap(r, rd, 0.0, 5.0), 9.8);
        assert!((a[0] - (-r * r * 1.2 - rd * 0.3)).abs() < 1e-12);
        assert!((a[1] - (5.0 - r * r * 0.3 + rd * 1.2)).abs() < 1e-12);
        assert!((a[2] - 9.8).abs() < 1e-12);
    }

    #[test]
    fn yawed_imu_sees_the_lateral_force_on_its_x_axis() {
        // IMU yawed +2°: body y has a component sin 2° along IMU x.
        let m = Mounting {
            imu_rotation_deg: [0.0, 0.0, 2.0],
            ..Default::default()
        };
        let (a, g) = imu_reading(&m, &snap(0.4, 0.0, 0.0, 4.0), 9.8);
        let d = 2f64.to_radians();
        assert!((a[0] - 4.0 * d.sin()).abs() < 1e-12);
        assert!((a[1] - 4.0 * d.cos()).abs() < 1e-12);
        assert!((g[2] - 0.4).abs() < 1e-12);
    }

    #[test]
    fn scales_apply_to_the_right_fields() {
        let v = Vehicle::rcv();
        let c = CarDiff {
            cornering_scale: 0.75,
            mass_scale: 1.2,
            ..Default::default()
        }
        .apply(&v);
        assert_eq!(c.mass_kg, v.mass_kg * 1.2);
        assert_eq!(c.yaw_inertia_kg_m2, v.yaw_inertia_kg_m2 * 1.2);
        assert_eq!(
            c.cornering_stiffness_rear_n_per_rad,
            v.cornering_stiffness_rear_n_per_rad * 0.75
        );
        assert_eq!(c.rotating_mass_kg, v.rotating_mass_kg);
    }
}
