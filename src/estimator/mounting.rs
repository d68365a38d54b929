//! The vehicle's `[mounting]` in the estimator (issue 15): measurements
//! taken away from the centre of gravity are carried to it, and estimates
//! are carried from it to the point a user asks for.
//!
//! - IMU ([`imu_at_cog`]): the reading is turned from the IMU's axes into
//!   the body's (f_b = R f_imu, ω_b = R ω_imu, R of `imu_rotation_deg`), and
//!   the lever-arm terms of rigid-body motion at `imu_position_m` are
//!   removed: f_cog = f_b − (ω̇ × p + ω × (ω × p)) with ω = (0, 0, r) and ω̇ =
//!   (0, 0, ṙ); r is the turned gyro, ṙ its local linear-regression slope
//!   over ±[`YAW_ACC_HALF_WINDOW_S`]. Roll and pitch rates are left out (the
//!   vehicle model has none; they are noise on a car). This is the
//!   measurement model a + ω̇ × p + ω × (ω × p) applied to the measurement
//!   instead of to the prediction: with r and ṙ from the gyro both are the
//!   same equation, and this way every layout and the latency fits see it.
//! - GPS course and speed: the dynamics UKF's [`FullModel`] predicts them at
//!   the antenna, v + ω × p (its `h_course`, `h_speed`).
//! - GPS position ([`fixes_to_cog`]): each fix is moved by −R(ψ̂) p to the
//!   CoG, ψ̂ the dynamics block's yaw at the fix's time, before the
//!   navigation KF.
//! - Output ([`row_at`]): a row of the CoG carried to a body point p:
//!   position + R(ψ) p, velocity + ω × p (β of that velocity).
//!
//! With every key 0 each function returns its input unchanged, so a vehicle
//! without `[mounting]` gives bit-identical results.
//!
//! [`FullModel`]: crate::estimator::dynamics::FullModel
use nalgebra::Vector3;

use crate::estimator::dynamics::DynState;
use crate::estimator::preprocess::GpsIn;
use crate::geo::LocalFrame;
use crate::log::ImuReading;
use crate::mounting::{enu_offset, lever_acceleration, point_velocity, Mounting};
use crate::trajectory::StateRow;
use crate::vehicle::G;

/// Half the window of the yaw acceleration's regression, s (±0.1 s: at
/// 100 Hz and a gyro σ of 0.002 rad/s the slope's σ is ≈ 0.007 rad/s²,
/// 0.009 m/s² at a 1.2 m lever arm; a slalom's 5 s period passes).
pub const YAW_ACC_HALF_WINDOW_S: f64 = 0.1;

/// (lateral specific force at the CoG in body axes, m/s²; yaw rate about
/// body z, rad/s) of each IMU sample. A missing ax is taken as 0 and a
/// missing az as g (level), which matters only for a turned IMU.
///
/// A turned or moved IMU reads the roll and pitch rates: its samples must
/// keep them ([`ImuReading::ROLL_PITCH_RATES`]; the fuse path reads such a
/// log whole).
pub fn imu_at_cog<I: ImuReading>(imu: &[I], m: &Mounting) -> Vec<(f64, f64)> {
    if m.imu_at_cog() {
        return imu.iter().map(|s| (s.ay(), s.gz())).collect();
    }
    assert!(
        I::ROLL_PITCH_RATES,
        "an IMU turned or moved by [mounting] is read with its roll and pitch rates"
    );
    let rot = m.imu_rotation();
    let body: Vec<(Vector3<f64>, f64)> = imu
        .iter()
        .map(|s| {
            let [gx, gy] = s.gx_gy();
            let f = rot * Vector3::new(s.ax().unwrap_or(0.0), s.ay(), s.az().unwrap_or(G));
            let w = rot * Vector3::new(gx.unwrap_or(0.0), gy.unwrap_or(0.0), s.gz());
            (f, w.z)
        })
        .collect();
    let t: Vec<f64> = imu.iter().map(|s| s.t()).collect();
    let r: Vec<f64> = body.iter().map(|b| b.1).collect();
    let r_dot = regression_slope(&t, &r, YAW_ACC_HALF_WINDOW_S);
    body.iter()
        .zip(&r_dot)
        .map(|(&(f, r), &rd)| {
            let lever = lever_acceleration(
                Vector3::new(0.0, 0.0, r),
                Vector3::new(0.0, 0.0, rd),
                m.imu_position_m,
            );
            (f.y - lever.y, r)
        })
        .collect()
}

/// The least-squares slope of v against t over the samples within ±`half`
/// seconds of each sample (0 where fewer than two distinct times), units of
/// v per second.
pub fn regression_slope(t: &[f64], v: &[f64], half: f64) -> Vec<f64> {
    let (mut lo, mut hi) = (0usize, 0usize);
    (0..t.len())
        .map(|i| {
            while t[lo] < t[i] - half {
                lo += 1;
            }
            while hi < t.len() && t[hi] <= t[i] + half {
                hi += 1;
            }
            let n = (hi - lo) as f64;
            let tm = t[lo..hi].iter().sum::<f64>() / n;
            let vm = v[lo..hi].iter().sum::<f64>() / n;
            let (mut sxy, mut sxx) = (0.0, 0.0);
            for k in lo..hi {
                sxy += (t[k] - tm) * (v[k] - vm);
                sxx += (t[k] - tm).powi(2);
            }
            if sxx > 0.0 {
                sxy / sxx
            } else {
                0.0
            }
        })
        .collect()
}

/// Yaw (rad, ENU) of the dynamics states at time t, linearly interpolated
/// along the shorter arc, held at the ends.
fn yaw_at(states: &[DynState], t: f64) -> f64 {
    let i = states.partition_point(|s| s.t <= t);
    if i == 0 {
        return states[0].psi;
    }
    if i >= states.len() {
        return states[states.len() - 1].psi;
    }
    let (a, b) = (&states[i - 1], &states[i]);
    let w = if b.t > a.t {
        (t - a.t) / (b.t - a.t)
    } else {
        0.0
    };
    a.psi + w * crate::geo::wrap_pi(b.psi - a.psi)
}

/// The fixes moved from the antenna at `p` (body, m) to the CoG by −R(ψ̂) p,
/// ψ̂ the dynamics block's yaw at each fix's time. Unchanged, and not
/// copied (on a long log the fixes are megabytes held through the pass),
/// when p = 0 or there are no states.
pub fn fixes_to_cog<'a>(
    gps: &'a [GpsIn],
    states: &[DynState],
    p: [f64; 3],
) -> std::borrow::Cow<'a, [GpsIn]> {
    if p[..2] == [0.0, 0.0] || states.is_empty() {
        return std::borrow::Cow::Borrowed(gps);
    }
    gps.iter()
        .map(|g| {
            let (de, dn) = enu_offset(yaw_at(states, g.t), p);
            GpsIn {
                e: g.e - de,
                n: g.n - dn,
                ..*g
            }
        })
        .collect()
}

/// [`fixes_to_cog`] over states read once in time order (`n` of them, a
/// long log's, spilled): each fix's yaw found by a walk instead of a
/// search, the same states around it and the same arithmetic.
pub fn fixes_to_cog_in_order<'a>(
    gps: &'a [GpsIn],
    states: impl Iterator<Item = DynState>,
    n: usize,
    p: [f64; 3],
) -> std::borrow::Cow<'a, [GpsIn]> {
    if p[..2] == [0.0, 0.0] || n == 0 {
        return std::borrow::Cow::Borrowed(gps);
    }
    let mut order: Vec<usize> = (0..gps.len()).collect();
    order.sort_by(|&a, &b| gps[a].t.total_cmp(&gps[b].t));
    let mut yaw = vec![0.0; gps.len()];
    let mut states = states.peekable();
    // The states up to the current fix: the last one at or before it.
    let mut before: Option<DynState> = None;
    for &k in &order {
        let t = gps[k].t;
        while let Some(s) = states.next_if(|s| s.t <= t) {
            before = Some(s);
        }
        let after = states.peek().copied();
        yaw[k] = match (before, after) {
            (None, Some(b)) => b.psi,
            (Some(a), None) => a.psi,
            (Some(a), Some(b)) => {
                let w = if b.t > a.t {
                    (t - a.t) / (b.t - a.t)
                } else {
                    0.0
                };
                a.psi + w * crate::geo::wrap_pi(b.psi - a.psi)
            }
            (None, None) => 0.0,
        };
    }
    gps.iter()
        .zip(yaw)
        .map(|(g, psi)| {
            let (de, dn) = enu_offset(psi, p);
            GpsIn {
                e: g.e - de,
                n: g.n - dn,
                ..*g
            }
        })
        .collect()
}

/// A row of the CoG carried to the body point `p` (m): position + R(ψ) p in
/// the Local frame (and its latitude, longitude), body velocity + ω × p,
/// β of that velocity. The standard deviations are kept (the lever arm is
/// known). Unchanged when p = 0.
pub fn row_at(row: &StateRow, frame: &LocalFrame, p: [f64; 3]) -> StateRow {
    if p[..2] == [0.0, 0.0] {
        return *row;
    }
    let psi_local = row.yaw.to_radians() - frame.heading0();
    let (dx, dy) = enu_offset(psi_local, p);
    let (x, y) = (row.x + dx, row.y + dy);
    let (lat, lon) = frame.to_geodetic(x, y);
    let (vx, vy) = point_velocity(row.vx, row.vy, row.yaw_rate, p);
    let speed = vx.hypot(vy);
    StateRow {
        x,
        y,
        lat,
        lon,
        vx,
        vy,
        beta: if speed > 0.5 { vy.atan2(vx) } else { 0.0 },
        ..*row
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::log::ImuSample;

    #[test]
    fn regression_slope_of_a_line_is_its_slope() {
        let t: Vec<f64> = (0..200).map(|i| i as f64 * 0.01).collect();
        let v: Vec<f64> = t.iter().map(|t| 0.3 * t + 1.0).collect();
        for s in regression_slope(&t, &v, 0.1) {
            assert!((s - 0.3).abs() < 1e-9, "{s}");
        }
    }

    fn sample(t: f64, ax: f64, ay: f64, gz: f64) -> ImuSample {
        ImuSample {
            t,
            ax: Some(ax),
            ay,
            az: Some(G),
            gx: Some(0.0),
            gy: Some(0.0),
            gz,
        }
    }

    #[test]
    fn zero_mounting_is_the_identity() {
        let imu = [sample(0.0, 0.1, 0.2, 0.3), sample(0.01, 0.4, 0.5, 0.6)];
        assert_eq!(
            imu_at_cog(&imu, &Mounting::default()),
            vec![(0.2, 0.3), (0.5, 0.6)]
        );
    }

    #[test]
    fn imu_ahead_in_a_yaw_acceleration_reads_more_lateral_force() {
        // r = 0.2 t (ṙ = 0.2 rad/s²), IMU 1.5 m ahead, 0.5 m left: the IMU
        // reads ay_cog + ṙ px − r² py; undoing it gives ay_cog back.
        let p = [1.5, 0.5, 0.0];
        let m = Mounting {
            imu_position_m: p,
            ..Default::default()
        };
        let imu: Vec<ImuSample> = (0..100)
            .map(|i| {
                let t = i as f64 * 0.01;
                let r = 0.2 * t;
                sample(
                    t,
                    -r * r * p[0] - 0.2 * p[1],
                    2.0 + 0.2 * p[0] - r * r * p[1],
                    r,
                )
            })
            .collect();
        for (ay, _) in imu_at_cog(&imu, &m) {
            assert!((ay - 2.0).abs() < 1e-9, "{ay}");
        }
    }

    #[test]
    fn yawed_imu_is_turned_back() {
        // Body force (0, 3, g) seen by an IMU yawed 2°: (3 sin 2°, 3 cos 2°, g).
        let d = 2f64.to_radians();
        let m = Mounting {
            imu_rotation_deg: [0.0, 0.0, 2.0],
            ..Default::default()
        };
        let imu = [sample(0.0, 3.0 * d.sin(), 3.0 * d.cos(), 0.1)];
        let (ay, gz) = imu_at_cog(&imu, &m)[0];
        assert!((ay - 3.0).abs() < 1e-12 && (gz - 0.1).abs() < 1e-12);
    }

    #[test]
    fn row_at_a_point_ahead_moves_along_the_heading() {
        let frame = LocalFrame::new(59.0, 18.0, 0.0, 0.0);
        let row = StateRow {
            yaw: 90.0,
            vx: 10.0,
            yaw_rate: 0.5,
            ..Default::default()
        };
        let r = row_at(&row, &frame, [2.0, 0.0, 0.0]);
        assert!(r.x.abs() < 1e-12 && (r.y - 2.0).abs() < 1e-12);
        assert_eq!((r.vx, r.vy), (10.0, 1.0));
        assert!((r.beta - 0.1f64.atan()).abs() < 1e-12);
    }

    /// Fixes moved to the CoG over states read once in time order are the
    /// fixes moved over the held states, bit for bit: fixes out of order,
    /// before the first state, after the last, on a state's time, and
    /// between two states of one time.
    #[test]
    fn fixes_moved_over_states_in_order_are_the_fixes_moved_over_held_states() {
        let states: Vec<DynState> = (0..500)
            .map(|i| DynState {
                t: 0.01 * (i - i % 50 / 49) as f64,
                psi: 3.0 * (0.013 * i as f64).sin(),
                ..DynState::default()
            })
            .collect();
        let gps: Vec<GpsIn> = [2.0, -1.0, 0.25, 0.49, 4.99, 9.0, 0.255, 1.0, 3.333]
            .iter()
            .enumerate()
            .map(|(k, &t)| GpsIn {
                t,
                index: k,
                e: k as f64,
                n: -(k as f64),
                course: None,
                speed: None,
                hacc: None,
            })
            .collect();
        let p = [1.1, -0.4, 1.5];
        let held = fixes_to_cog(&gps, &states, p);
        let walked = fixes_to_cog_in_order(&gps, states.iter().copied(), states.len(), p);
        assert_eq!(held.len(), gps.len());
        for (a, b) in held.iter().zip(walked.iter()) {
            assert_eq!(
                (a.e.to_bits(), a.n.to_bits()),
                (b.e.to_bits(), b.n.to_bits())
            );
        }
        assert!(held.iter().zip(&gps).all(|(a, g)| a.e != g.e), "moved");
    }
}
