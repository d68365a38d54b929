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
/// Standard deviation of the Gaussian kernel that smooths the steering,
/// the gyro and the accelerometer before the fit, s (a zero-phase low-pass
/// with its half-power point at 0.8326 / (2π σ) ≈ 1.3 Hz).
///
/// Why: the fit simulates the lateral dynamics driven by the *logged*
/// steering, so the steering sensor's white noise (and a driver's chatter
/// the 50 Hz log only half resolves) passes straight into the simulated
/// lateral force (2 Cα δ / m per axle). A least-squares fit with noise on
/// its input is biased towards a smaller gain (errors in variables): it
/// lowers the cornering stiffness to shrink that noise. Where the log has
/// little else to tell the stiffness (a steady circle) that bias took the
/// stiffness and inertia to about half (docs/calibrate.md). The same
/// kernel on the outputs keeps input and outputs in one band (for linear
/// dynamics filtering commutes), so it costs no bias of its own.
pub const SMOOTH_S: f64 = 0.1;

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
    /// Longitudinal speed from the wheels (eq. 3.5), m/s, smoothed by [`SMOOTH_S`].
    pub vx: Vec<f64>,
    /// Steering as logged, smoothed by [`SMOOTH_S`].
    pub steer: Vec<Steer>,
    /// Accelerometer [x, y, z] in the IMU's axes, m/s² (x: NaN when not
    /// logged, then dvx/dt stands in; z: NaN when not logged, then g); x and
    /// y smoothed by [`SMOOTH_S`] while driving, raw at standstill.
    pub acc: Vec<[f64; 3]>,
    /// Gyro z, rad/s, smoothed by [`SMOOTH_S`].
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
    let chans: Vec<Vec<f64>> = (0..4).map(|k| smooth(&st, &chan(k), SMOOTH_S)).collect();
    let t: Vec<f64> = log.imu.iter().map(|s| s.t).collect();
    // Smoothed like the IMU (its derivative is the body's longitudinal
    // acceleration of the fit's accelerometer-x channel).
    let vx_raw: Vec<f64> = t.iter().map(|&x| interp(&wt, &wv, x)).collect();
    let vx = smooth(&t, &vx_raw, SMOOTH_S);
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
    let raw_acc: Vec<[f64; 3]> = log
        .imu
        .iter()
        .map(|s| [s.ax.unwrap_or(f64::NAN), s.ay, s.az.unwrap_or(f64::NAN)])
        .collect();
    let gz: Vec<f64> = log.imu.iter().map(|s| s.gz).collect();
    let gz_smooth = smooth(&t, &gz, SMOOTH_S);
    let ax_smooth = smooth(
        &t,
        &raw_acc.iter().map(|a| a[0]).collect::<Vec<_>>(),
        SMOOTH_S,
    );
    let ay_smooth = smooth(
        &t,
        &raw_acc.iter().map(|a| a[1]).collect::<Vec<_>>(),
        SMOOTH_S,
    );
    let mut acc: Vec<[f64; 3]> = raw_acc
        .iter()
        .enumerate()
        .map(|(i, a)| [ax_smooth[i], ay_smooth[i], a[2]])
        .collect();
    let mut segments = Vec::new();
    let mut start: Option<usize> = None;
    for i in 0..=t.len() {
        let moving = i < t.len() && vx_raw[i] >= v_min && (i == 0 || t[i] - t[i - 1] <= MAX_GAP_S);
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
        .filter(|&i| vx_raw[i].abs() < STILL_SPEED_M_S && gz[i].abs() < STILL_YAW_RATE_RAD_S)
        .collect();
    // Standstill samples keep the raw readings: gravity's standard error
    // comes from their scatter.
    for &i in &still {
        acc[i] = raw_acc[i];
    }
    let gz = gz_smooth;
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

/// `x` sampled at stamps `t` (s, ascending) smoothed by a Gaussian kernel
/// of standard deviation `sigma_s` (s), cut at ±3σ and renormalised (so the
/// ends and gaps are averaged over what there is; NaN samples are skipped;
/// a sample with no finite neighbour stays NaN).
pub fn smooth(t: &[f64], x: &[f64], sigma_s: f64) -> Vec<f64> {
    // A sample at exactly ±3σ is in on both sides (a hair of slack for the
    // rounding of stamps such as i × 0.01 s), so a line stays a line.
    let half = 3.0 * sigma_s + 1e-9;
    let mut lo = 0;
    let mut out = Vec::with_capacity(x.len());
    for i in 0..t.len() {
        while t[lo] < t[i] - half {
            lo += 1;
        }
        let (mut num, mut den) = (0.0, 0.0);
        for j in lo..t.len() {
            let d = t[j] - t[i];
            if d > half {
                break;
            }
            if x[j].is_finite() {
                let w = (-0.5 * (d / sigma_s).powi(2)).exp();
                num += w * x[j];
                den += w;
            }
        }
        out.push(if den > 0.0 { num / den } else { f64::NAN });
    }
    out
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

    /// The kernel keeps a straight line (symmetric weights), shrinks white
    /// noise by about √(2√π σ f_s) (the kernel's effective sample count) and
    /// keeps a NaN sample out of its neighbours.
    #[test]
    fn smoothing_keeps_lines_and_shrinks_noise() {
        let t: Vec<f64> = (0..1000).map(|i| i as f64 * 0.01).collect();
        let line: Vec<f64> = t.iter().map(|x| 2.0 * x - 1.0).collect();
        let s = smooth(&t, &line, 0.1);
        for i in 30..970 {
            assert!((s[i] - line[i]).abs() < 1e-9, "{i}");
        }
        // Alternating ±1 (the Nyquist frequency) all but vanishes.
        let alt: Vec<f64> = (0..1000)
            .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let s = smooth(&t, &alt, 0.1);
        assert!(s[30..970].iter().all(|x| x.abs() < 1e-3));
        let mut gap = line.clone();
        gap[500] = f64::NAN;
        let s = smooth(&t, &gap, 0.1);
        assert!((s[500] - line[500]).abs() < 1e-9 && s.iter().all(|x| x.is_finite()));
    }
}
