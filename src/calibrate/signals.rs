//! The calibration's inputs: each log's streams resampled at the IMU's
//! stamps, and the IMU's roll and pitch from gravity at standstill.
use crate::estimator::preprocess::{interp, wheel_mean};
use crate::log::{Log, SteerAngle, WheelUnit};
use crate::vehicle::Vehicle;

/// Below this mean wheel speed (m/s) and yaw rate (rad/s) the car stands still.
const STILL_SPEED_M_S: f64 = 0.05;
const STILL_YAW_RATE_RAD_S: f64 = 0.01;
/// Fewest standstill samples for roll and pitch from gravity.
const MIN_STILL_SAMPLES: usize = 50;
/// A gap between IMU samples longer than this ends a segment, s.
const MAX_GAP_S: f64 = 0.1;
/// Shortest segment fitted, s.
const MIN_SEGMENT_S: f64 = 2.0;

/// The steering as logged, at one IMU stamp (before the offset and the ratio).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Steer {
    /// Road-wheel angles fl, fr, rl, rr, rad.
    RoadWheels([f64; 4]),
    /// Steering-wheel angle, rad.
    SteeringWheel(f64),
}

/// One log's signals at the IMU's stamps.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Where the log came from.
    pub source: String,
    /// IMU stamps, s.
    pub t: Vec<f64>,
    /// Longitudinal speed from the wheels (eq. 3.5), m/s.
    pub vx: Vec<f64>,
    /// Steering as logged.
    pub steer: Vec<Steer>,
    /// Accelerometer [x, y, z] in the IMU's axes, m/s² (x: NaN when not
    /// logged, then dvx/dt stands in; z: NaN when not logged, then g).
    pub acc: Vec<[f64; 3]>,
    /// Gyro z, rad/s.
    pub gz: Vec<f64>,
    /// Index ranges [start, end) of the driving segments (speed above the
    /// dynamic-model threshold, no gaps).
    pub segments: Vec<(usize, usize)>,
    /// Indices of the standstill samples.
    pub still: Vec<usize>,
    /// Road [bank, slope] at each standstill sample, rad (`road.csv`, else
    /// the configured bank and no slope).
    pub still_road: Vec<[f64; 2]>,
    /// True when the steering is a steering-wheel angle.
    pub steering_wheel: bool,
}

/// Resamples a log at its IMU stamps; `v_min` (m/s): the slowest speed
/// fitted; `bank_rad`: the road's bank when the log has no road stream.
pub fn series(log: &Log, vehicle: &Vehicle, v_min: f64, bank_rad: f64) -> Series {
    let scale = match log.wheel_unit {
        WheelUnit::AngularRadPerS => vehicle.tyre_radius_m,
        WheelUnit::LinearMPerS => 1.0,
    };
    let wt: Vec<f64> = log.wheels.iter().map(|w| w.t).collect();
    let wv: Vec<f64> = log
        .wheels
        .iter()
        .map(|w| wheel_mean(&w.speed.map(|x| x * scale)))
        .collect();
    let st: Vec<f64> = log.steering.iter().map(|s| s.t).collect();
    let steering_wheel = matches!(
        log.steering.first().map(|s| s.angle),
        Some(SteerAngle::SteeringWheel(_))
    );
    let chan = |k: usize| -> Vec<f64> {
        log.steering
            .iter()
            .map(|s| match s.angle {
                SteerAngle::RoadWheels(d) => d[k],
                SteerAngle::SteeringWheel(sw) => sw,
            })
            .collect()
    };
    let chans: Vec<Vec<f64>> = (0..4).map(chan).collect();
    let t: Vec<f64> = log.imu.iter().map(|s| s.t).collect();
    let vx: Vec<f64> = t.iter().map(|&x| interp(&wt, &wv, x)).collect();
    let steer = t
        .iter()
        .map(|&x| {
            if steering_wheel {
                Steer::SteeringWheel(interp(&st, &chans[0], x))
            } else {
                Steer::RoadWheels([0, 1, 2, 3].map(|k| interp(&st, &chans[k], x)))
            }
        })
        .collect();
    let acc = log
        .imu
        .iter()
        .map(|s| [s.ax.unwrap_or(f64::NAN), s.ay, s.az.unwrap_or(f64::NAN)])
        .collect();
    let gz: Vec<f64> = log.imu.iter().map(|s| s.gz).collect();
    let mut segments = Vec::new();
    let mut start: Option<usize> = None;
    for i in 0..=t.len() {
        let moving = i < t.len() && vx[i] >= v_min && (i == 0 || t[i] - t[i - 1] <= MAX_GAP_S);
        let cont = moving && start.is_some();
        if moving && start.is_none() {
            start = Some(i);
        } else if !cont {
            if let Some(s) = start.take() {
                if t[i - 1] - t[s] >= MIN_SEGMENT_S {
                    segments.push((s, i));
                }
            }
            if moving {
                start = Some(i);
            }
        }
    }
    let still: Vec<usize> = (0..t.len())
        .filter(|&i| vx[i].abs() < STILL_SPEED_M_S && gz[i].abs() < STILL_YAW_RATE_RAD_S)
        .collect();
    let rt: Vec<f64> = log.road.iter().map(|r| r.t).collect();
    let rb: Vec<f64> = log.road.iter().map(|r| r.bank).collect();
    let rs: Vec<f64> = log.road.iter().map(|r| r.slope).collect();
    let still_road = still
        .iter()
        .map(|&i| {
            if rt.is_empty() {
                [bank_rad, 0.0]
            } else {
                [interp(&rt, &rb, t[i]), interp(&rt, &rs, t[i])]
            }
        })
        .collect();
    Series {
        source: log.source.clone(),
        t,
        vx,
        steer,
        acc,
        gz,
        segments,
        still,
        still_road,
        steering_wheel,
    }
}

impl Series {
    /// Number of samples inside the driving segments.
    pub fn driving_samples(&self) -> usize {
        self.segments.iter().map(|(a, b)| b - a).sum()
    }
}

/// The IMU's roll and pitch from gravity, degrees, with their standard
/// errors, degrees: the mean specific force f over the standstill samples
/// of all logs is Rᵀ (0, 0, g) on a level road (see `crate::mounting`), so
/// roll = atan2(f_y, f_z), pitch = atan2(−f_x, √(f_y² + f_z²)); a road
/// banked by φ_r and sloped by θ_r turns gravity itself (f_y gains g sin φ_r,
/// f_x g sin θ_r), so the mean road bank is taken off the roll and the
/// mean slope added to the pitch. None when
/// the logs have too few standstill samples or no accelerometer x and z.
pub fn roll_pitch_from_gravity(series: &[Series]) -> Option<([f64; 2], [f64; 2])> {
    let mut sum = [0.0; 3];
    let mut sum2 = [0.0; 3];
    let mut n = 0usize;
    let mut road = [0.0; 2];
    for s in series {
        for (&i, r) in s.still.iter().zip(&s.still_road) {
            let a = s.acc[i];
            if !(a[0].is_finite() && a[2].is_finite()) {
                continue;
            }
            for k in 0..3 {
                sum[k] += a[k];
                sum2[k] += a[k] * a[k];
            }
            road[0] += r[0];
            road[1] += r[1];
            n += 1;
        }
    }
    if n < MIN_STILL_SAMPLES {
        return None;
    }
    let nf = n as f64;
    let mean = sum.map(|x| x / nf);
    let se = [0, 1, 2].map(|k| ((sum2[k] / nf - mean[k] * mean[k]).max(0.0) / nf).sqrt());
    let g = mean[1].hypot(mean[2]);
    let roll = (mean[1].atan2(mean[2]) - road[0] / nf).to_degrees();
    let pitch = ((-mean[0]).atan2(g) + road[1] / nf).to_degrees();
    // First-order: a change δf_y in f_y turns the roll by δf_y / |f|.
    let norm = (mean[0] * mean[0] + g * g).sqrt();
    Some((
        [roll, pitch],
        [(se[1] / norm).to_degrees(), (se[0] / norm).to_degrees()],
    ))
}

/// The reference's own heading offset from its track, degrees, with its
/// standard error and the samples used: the mean of atan2(vy, vx) over the
/// reference's straight driving (|yaw rate| < 0.02 rad/s, vx > 5 m/s), where
/// a car's true side-slip is near zero, so a mean away from zero is a
/// reference mounted turned (it reports vy ≈ −vx sin ψ of its yaw ψ).
/// None with fewer than 50 such samples or without vx and vy.
pub fn reference_yaw_offset(r: &[crate::log::RefSample]) -> Option<(f64, f64, usize)> {
    let b: Vec<f64> = r
        .iter()
        .filter_map(|s| match (s.vx, s.vy, s.yaw_rate) {
            (Some(vx), Some(vy), yr) if vx > 5.0 && yr.is_none_or(|y| y.abs() < 0.02) => {
                Some(vy.atan2(vx).to_degrees())
            }
            _ => None,
        })
        .collect();
    if b.len() < 50 {
        return None;
    }
    let n = b.len() as f64;
    let mean = b.iter().sum::<f64>() / n;
    let var = b.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    Some((mean, (var / n).sqrt(), b.len()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::log::ImuSample;
    use crate::mounting::rotation_deg;
    use crate::vehicle::G;
    use nalgebra::Vector3;

    #[test]
    fn gravity_gives_back_the_rotation() {
        // An IMU turned by roll 3°, pitch −2° reads Rᵀ (0, 0, g) at rest.
        let r = rotation_deg([3.0, -2.0, 1.0]);
        let f = r.transpose() * Vector3::new(0.0, 0.0, G);
        let log = Log {
            imu: (0..100)
                .map(|i| ImuSample {
                    t: i as f64 * 0.01,
                    ax: Some(f.x),
                    ay: f.y,
                    az: Some(f.z),
                    gx: None,
                    gy: None,
                    gz: 0.0,
                })
                .collect(),
            ..Log::default()
        };
        let s = series(&log, &Vehicle::rcv(), 4.0, 0.0);
        assert_eq!(s.still.len(), 100);
        assert!(s.segments.is_empty());
        let ([roll, pitch], _) = roll_pitch_from_gravity(&[s]).unwrap();
        assert!((roll - 3.0).abs() < 1e-9 && (pitch + 2.0).abs() < 1e-9);
    }
}
