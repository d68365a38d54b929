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
    /// Road bank at each IMU stamp, rad, + = left side up (`road.csv`, else
    /// the configured bank): gravity's −g sin(bank) along body y, which the
    /// tyres hold on top of the turn's r·vx (eq. 2.32).
    pub bank: Vec<f64>,
    /// True when the steering is a steering-wheel angle.
    pub steering_wheel: bool,
    /// GPS fixes with a course and a speed: [t (s), course (rad, ENU:
    /// counter-clockwise from east), speed over ground (m/s)].
    pub fixes: Vec<[f64; 3]>,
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
    let road_at = |x: f64| {
        if rt.is_empty() {
            [bank_rad, 0.0]
        } else {
            [interp(&rt, &rb, x), interp(&rt, &rs, x)]
        }
    };
    let still_road = still.iter().map(|&i| road_at(t[i])).collect();
    let bank = t.iter().map(|&x| road_at(x)[0]).collect();
    let fixes = log
        .gps
        .iter()
        .filter_map(|f| match (f.course, f.speed) {
            (Some(c), Some(v)) if c.is_finite() && v.is_finite() => {
                Some([f.t, std::f64::consts::FRAC_PI_2 - c.to_radians(), v])
            }
            _ => None,
        })
        .collect();
    Series {
        source: log.source.clone(),
        fixes,
        t,
        vx,
        steer,
        acc,
        gz,
        segments,
        still,
        still_road,
        bank,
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

/// Largest kinematic lateral acceleration |r vx| of a sample used for the
/// IMU's yaw from the accelerations' directions, m/s² (about 0.2 g: the
/// tyres' linear range, where the rear axle's slip is proportional to it).
pub const YAW_MAX_AY_M_S2: f64 = 2.0;
/// Slowest wheel speed of a sample used for the IMU's yaw, m/s.
const YAW_MIN_SPEED_M_S: f64 = 0.5;
/// Fewest samples for the IMU's yaw from the accelerations' directions.
const YAW_MIN_SAMPLES: usize = 100;

/// The IMU's yaw from the directions of the accelerations, degrees, with
/// its standard error (degrees) and the samples used: tyre-independent,
/// so it is fitted before the lateral dynamics.
///
/// An IMU yawed by ψ reads the body's specific force f turned by −ψ:
/// f_y,meas = f_y cos ψ − f_x sin ψ, so wherever the car speeds up or brakes
/// its y axis picks up −ψ f_x. f_x is taken as the accelerometer's own x
/// (f_x,meas ≈ f_x to first order in ψ), f_y from kinematics only: the
/// gyro's r, the wheels' vx, the steering's kinematic side-slip
/// vy_k = vx (l_r tan δ_f + l_f tan δ_r) / L (both axles rolling without
/// slip) and the lever arm's ṙ p_x − r² p_y:
/// f_y = dvy_k/dt + r vx + ṙ p_x − r² p_y. What the tyres add to vy at the
/// CoG is, in their linear range, the rear axle's slip times vx, the slip
/// being a compliance c times the lateral acceleration: vy = vy_k − c vx a_y,
/// with a_y = r vx. So per sample (|r vx| ≤ [`YAW_MAX_AY_M_S2`], speed at
/// least 0.5 m/s, accelerometer x logged):
///
///   f_y,meas − f_y = −ψ f_x,meas − c d(vx a_y)/dt + b_y,log
///
/// linear least squares in ψ, the compliance c (one for the car: it is
/// fitted, not taken from the base's stiffness) and an offset b_y per log
/// (the sensor's bias and the road's bank, g sin φ). The standard error is
/// σ² (AᵀA)⁻¹ inflated by (1 + ρ)/(1 − ρ) for the residuals' lag-one
/// correlation ρ. A speed-up and a braking on a one-way circle tell ψ as
/// well as a straight does: the compliance term grows with vx a_y, ψ's
/// does not. None with fewer than 100 such samples or a singular AᵀA.
pub fn imu_yaw_from_accelerations(
    series: &[Series],
    vehicle: &Vehicle,
) -> Option<(f64, f64, usize)> {
    use nalgebra::{DMatrix, DVector, Vector3};
    let l = vehicle.wheelbase_m;
    let (lf, lr) = (vehicle.cog_to_front_m, l - vehicle.cog_to_front_m);
    let p = vehicle.mounting.imu_position_m;
    let k = 2 + series.len();
    let mut rows: Vec<(Vec<f64>, f64)> = Vec::new();
    for (li, s) in series.iter().enumerate() {
        let n = s.t.len();
        if n < 3 {
            continue;
        }
        let vy_k: Vec<f64> = (0..n)
            .map(|i| {
                let d = vehicle.road_wheel_angles(&match s.steer[i] {
                    Steer::RoadWheels(d) => SteerAngle::RoadWheels(d),
                    Steer::SteeringWheel(x) => SteerAngle::SteeringWheel(x),
                });
                let tf = 0.5 * (d[0].tan() + d[1].tan());
                let tr = 0.5 * (d[2].tan() + d[3].tan());
                s.vx[i] * (lr * tf + lf * tr) / l
            })
            .collect();
        let q: Vec<f64> = (0..n).map(|i| s.vx[i] * s.vx[i] * s.gz[i]).collect();
        for i in 1..n - 1 {
            let a = s.acc[i];
            let h = s.t[i + 1] - s.t[i - 1];
            let moving = [s.vx[i - 1], s.vx[i], s.vx[i + 1]]
                .iter()
                .all(|&v| v >= YAW_MIN_SPEED_M_S);
            if !(moving && a[0].is_finite() && a[1].is_finite())
                || h <= 0.0
                || h > 2.0 * MAX_GAP_S
                || (s.gz[i] * s.vx[i]).abs() > YAW_MAX_AY_M_S2
            {
                continue;
            }
            let d = |x: &[f64]| (x[i + 1] - x[i - 1]) / h;
            let r = s.gz[i];
            let lever = crate::mounting::lever_acceleration(
                Vector3::new(0.0, 0.0, r),
                Vector3::new(0.0, 0.0, d(&s.gz)),
                p,
            );
            let fy = d(&vy_k) + r * s.vx[i] + lever.y;
            let mut row = vec![0.0; k];
            row[0] = -a[0];
            row[1] = -d(&q);
            row[2 + li] = 1.0;
            rows.push((row, a[1] - fy));
        }
    }
    if rows.len() < YAW_MIN_SAMPLES {
        return None;
    }
    let nr = rows.len();
    let a = DMatrix::from_fn(nr, k, |i, j| rows[i].0[j]);
    let b = DVector::from_fn(nr, |i, _| rows[i].1);
    // A log without a usable sample leaves its offset's column empty.
    // So does a log without turns the compliance's; without a change of
    // speed nothing tells the yaw.
    let used: Vec<usize> = (0..k).filter(|&j| a.column(j).amax() > 0.0).collect();
    if used.first() != Some(&0) {
        return None;
    }
    let (x, cov, _) = least_squares(&a.select_columns(&used), &b)?;
    let psi = x[0].asin().to_degrees();
    let se = cov[(0, 0)].sqrt().to_degrees();
    se.is_finite().then_some((psi, se, nr))
}

/// Linear least squares A x ≈ b: x, its covariance σ² (AᵀA)⁻¹ (σ² the
/// residual variance per degree of freedom, inflated by (1 + ρ)/(1 − ρ)
/// for the residuals' lag-one correlation ρ, in row order) and the
/// residuals. None when AᵀA is singular.
pub fn least_squares(
    a: &nalgebra::DMatrix<f64>,
    b: &nalgebra::DVector<f64>,
) -> Option<(
    nalgebra::DVector<f64>,
    nalgebra::DMatrix<f64>,
    nalgebra::DVector<f64>,
)> {
    let inv = (a.transpose() * a).try_inverse()?;
    let x = &inv * (a.transpose() * b);
    let e = b - a * &x;
    let dof = (a.nrows().saturating_sub(a.ncols())).max(1) as f64;
    let (mut num, mut den) = (0.0, 0.0);
    for w in e.as_slice().windows(2) {
        num += w[0] * w[1];
        den += w[0] * w[0];
    }
    let rho = if den > 0.0 { num / den } else { 0.0 }.clamp(0.0, 0.99);
    let s2 = e.norm_squared() / dof * (1.0 + rho) / (1.0 - rho);
    Some((x, inv * s2, e))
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

    /// A straight speed-up and braking with the IMU yawed 1.5° and a
    /// lateral offset (bias, bank) of 0.3 m/s²: the accelerations'
    /// directions give the yaw back (exact data, so to rounding), and a log
    /// that never changes speed cannot tell it.
    #[test]
    fn yaw_from_the_accelerations_directions() {
        let psi = 1.5_f64.to_radians();
        let n = 2000;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.01).collect();
        // 2 m/s² for 5 s, cruise 5 s, −2.5 m/s² for 4 s, then cruise.
        let ax = |x: f64| match x {
            x if x < 5.0 => 2.0,
            x if x < 10.0 => 0.0,
            x if x < 14.0 => -2.5,
            _ => 0.0,
        };
        let mut vx = vec![1.0];
        for i in 1..n {
            vx.push(vx[i - 1] + ax(t[i - 1]) * 0.01);
        }
        let s = Series {
            source: "synthetic".into(),
            acc: t
                .iter()
                .enumerate()
                .map(|(i, &x)| {
                    // The central difference the estimate takes of vx.
                    let a = if i == 0 { ax(x) } else { ax(t[i - 1]) };
                    let a = 0.5 * (a + ax(x));
                    [a * psi.cos(), -a * psi.sin() + 0.3, G]
                })
                .collect(),
            gz: vec![0.0; n],
            steer: vec![Steer::RoadWheels([0.0; 4]); n],
            segments: vec![(0, n)],
            still: Vec::new(),
            still_road: Vec::new(),
            bank: vec![0.0; n],
            steering_wheel: false,
            fixes: Vec::new(),
            t,
            vx,
        };
        let (yaw, se, used) =
            imu_yaw_from_accelerations(std::slice::from_ref(&s), &Vehicle::rcv()).unwrap();
        assert!((yaw - 1.5).abs() < 1e-3 && se < 1e-3, "{yaw} ± {se}");
        assert!(used > 1900, "{used}");
        let mut flat = s;
        flat.vx = vec![10.0; n];
        flat.acc = vec![[0.0, 0.3, G]; n];
        assert!(imu_yaw_from_accelerations(&[flat], &Vehicle::rcv()).is_none());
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
