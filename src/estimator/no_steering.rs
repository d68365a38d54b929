//! A log without steering angles (a skid-steered robot, a bag without a
//! steering topic): the dynamics UKF runs without the tyre model.
//!
//! Why this way: the tyre model needs the road-wheel angles; fed with zeros
//! it would pull the yaw rate towards 0 and invent a side slip. The least
//! invasive change is a configuration, not a new state layout: the model's
//! existing kinematic branch at every speed ([`without_tyre_model`]: the
//! blend speeds moved out of reach), with its relaxation time so long that
//! vy and r are plain random walks (dvy/dt = dr/dt ≈ 0, a_y = r·vx); vy held
//! at 0 (process noise and initial σ of 1e-6 m/s) and a large process noise
//! on r (2 rad/s² /√Hz), so the yaw rate follows the gyro; the lateral
//! accelerometer is taken out (see [`without_tyre_model`]). The side slip is
//! then not estimated: [`blank_side_slip`] writes vy, its σ and β as NaN
//! (null/empty in the outputs). Logs with steering are not touched.
use crate::config::Config;
use crate::trajectory::StateRow;

/// The warning of a log without steering.
pub const NO_STEERING_WARNING: &str = "no steering angles: the tyre model is off (yaw rate \
     from the gyro, vx from the wheels; side slip not estimated: vy and beta are empty)";

/// `cfg` with the tyre model switched off (see the module documentation).
pub fn without_tyre_model(cfg: &Config) -> Config {
    let mut c = cfg.clone();
    // Blend weight ((|vx| − a)/(b − a)).clamp(0, 1) = 0 at every real speed.
    c.dynamics.v_kinematic_m_s = 1e300;
    c.dynamics.v_dynamic_m_s = 2e300;
    // 1e9 s: no relaxation of vy and r towards the (zero-steering) bicycle.
    c.dynamics.kinematic_tau_s = 1e9;
    c.process.vy = 1e-6;
    c.initial.vy = 1e-6;
    c.process.yaw_rate = c.process.yaw_rate.max(2.0);
    // Without the tyre model the lateral accelerometer measures only r·vx
    // plus its bias and the IMU's tilt (0.2 m/s² on the Husky bag, which at
    // 1 m/s reads as 0.2 rad/s of yaw rate against the gyro's): it carries
    // no side slip and would bias r. It is taken out (σ 10³ m/s²) and its
    // bias state with it.
    c.measurement.ay_m_s2 = 1e3;
    c.states.ay_bias = false;
    c
}

/// Writes the side slip (vy, sd_vy, beta) of every row as NaN.
pub fn blank_side_slip(rows: &mut [StateRow]) {
    for r in rows {
        r.vy = f64::NAN;
        r.sd_vy = f64::NAN;
        r.beta = f64::NAN;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::vehicle_model::{Steer, VehicleModel};
    use crate::vehicle::Vehicle;

    #[test]
    fn without_steering_vy_and_r_are_held_and_ay_is_centripetal() {
        let c = without_tyre_model(&Config::default());
        let m = VehicleModel::new(&Vehicle::rcv(), &c.dynamics);
        assert_eq!(m.blend(30.0), 0.0);
        // vx = 10 m/s, r = 0.2 rad/s held over 0.1 s: r and vy change by
        // O(dt/τ) = 1e-10 relative; ψ advances by r·dt; a_y = r·vx = 2 m/s².
        let st = Steer::new(&[0.0; 4]);
        let (vy, r, psi) = m.integrate(10.0, 0.0, 0.2, 0.0, &st, 0.1);
        assert!(vy.abs() < 1e-9 && (r - 0.2).abs() < 1e-9, "{vy} {r}");
        assert!((psi - 0.02).abs() < 1e-9, "{psi}");
        assert!((m.lateral_accel(10.0, 0.0, 0.2, &st) - 2.0).abs() < 1e-9);
    }
}
