//! Self-checks of a run: does the input look like what the SPEC asks for,
//! and does the estimate look consistent with it?
//!
//! Both halves are pure functions: [`check_inputs`] takes a [`Log`], the
//! [`Vehicle`] and the [`Config`] and returns [`InputFindings`] (hard
//! errors, warnings, and the ratios it fitted); [`check_estimate`] takes the
//! fields of a finished [`Summary`] and a [`TrackFit`] (the fused track
//! against its fixes) and returns warnings. `run` calls them on every `fuse`,
//! in-memory or streamed; the warnings go into `summary.json` and on stderr.
//!
//! Every message starts with `input check:` or `estimate check:`, says what
//! is likely wrong and what to do.
//!
//! # The input checks
//!
//! - **Stream rates.** The IMU drives the dynamics filter: below 1 Hz it is
//!   unusable (a refusal); when its rate × 1000 (× 10⁶) is a normal IMU
//!   rate the time column is named as milliseconds (microseconds). Wheels
//!   and steering below 1 Hz: a warning. GPS below 0.2 Hz: a warning (0.5 Hz
//!   receivers exist).
//! - **Gyro units and sign.** The gyro z against two independent yaw rates:
//!   the rear wheels', r = (v_rr − v_rl) / track_rear, and the GPS course
//!   rate (over ≈ 1 s baselines). Both are averaged over the same 0.25 s
//!   bins (or fix intervals) as the gyro and a slope through the origin is
//!   fitted by least squares where the car moves (> 3 m/s:
//!   below, wheel-speed quantisation and the receiver's course noise
//!   dominate). A slope of 40…80 is the gyro in deg/s (57.3); −1.33…−0.75 is
//!   a sign flip; outside 0.75…1.33 otherwise the gyro and that yaw rate
//!   disagree. The band ±25 % is far outside what a correct gyro can show:
//!   the wheel yaw rate is off by the effective track width and differential
//!   tyre radius (a few %), the course rate by the side-slip rate, which
//!   averages out.
//! - **The GPS track.** Windows between fixes ≥ 20 m apart by the wheels
//!   (long enough that the fixes' own noise, ~2 m, adds < 2 % to the chord,
//!   short enough that the chord of a 20 m-radius circle is still 96 % of
//!   the arc): the ratio q of Σ fix-to-fix chords to Σ wheel distance, the
//!   median difference between the chord's bearing and the GPS course, and
//!   the sign of the turning of the chords against the wheels' yaw. A
//!   wheel-scale error (±10 %) and the chord shortening in turns (≤ 5 %)
//!   keep q within 0.75…1.33 on a correct log; the course and the chord
//!   agree within a few degrees. Lat/lon in radians give q ≈ 1/57; swapping
//!   lat and lon scales the distances by between cos(lon) and 1/cos(lat)
//!   and mirrors the track (the course no longer matches, the turns reverse).
//!   When the track as read is bad and reading it in radians, or swapped,
//!   makes it good, the log is refused naming that; else a warning.
//! - **Gravity direction.** The SPEC's IMU frame is x forward, y left, z
//!   up: at rest the specific force is (0, 0, +g). The mean of each
//!   accelerometer axis over the whole log: a mean |ax| or |ay| above
//!   [`GRAVITY_AXIS_M_S2`] (no car holds 0.7 g of mean acceleration over a
//!   log; a circle at 0.3 g gives 2.8) is gravity on that axis, and a mean az
//!   below −[`GRAVITY_AXIS_M_S2`] is a z-down frame (FRD/NED): a refusal
//!   naming the axis and the fix (a mapping of the columns, or the vehicle's
//!   `[mounting] imu_rotation_deg`).
//! - **The vehicle.** The steady-state yaw rate of the single-track model
//!   with the vehicle file's steering ratio, wheelbase and understeer
//!   gradient, r = vx (δf − δr) / (L + K vx²), against the gyro: a gain
//!   outside 0.7…1.4 means the steering ratio or the vehicle file does not
//!   fit the car (transients and tyre non-linearity move a fitting file's
//!   gain by ~10–20 %; a wrong steering ratio is usually off by a factor).
//!
//! # The estimate checks
//!
//! A fitted GPS latency on its bound (−0.2 s or `gps.latency_max_s`); a
//! wheel scale outside 0.9…1.1; more than 10 % of the fixes rejected; the
//! mean NIS per degree of freedom of a sensor above 3 (χ²/dof has mean 1
//! for a consistent filter; a factor 3 is a wrong noise level, not chance,
//! over tens of updates; below 0.3 is not warned about: the default course
//! and speed noises are conservative by design); NEES per dof above 5 with a
//! reference (short logs with a correlated GPS error scatter widely below); the track farther from its fixes (RMS, rejected included)
//! than 3 × the RMS distance their stated σ and the track's σ predict; and
//! the track worse than its raw fixes against the reference.
use std::f64::consts::PI;

use serde::Serialize;

use crate::config::Config;
use crate::geo::{wrap_pi, Enu};
use crate::log::{stream, GpsFix, Log, SteerAngle, WheelUnit};
use crate::vehicle::Vehicle;

/// Prefix of every input-check message.
pub const INPUT_PREFIX: &str = "input check:";
/// Prefix of every estimate-check message.
pub const ESTIMATE_PREFIX: &str = "estimate check:";

/// Speed above which the motion checks use a sample, m/s: below it wheel
/// speeds are quantised and the GPS course is noise.
pub const MOVING_M_S: f64 = 3.0;
/// Width of the time bins that the gyro, wheel and steering yaw rates are
/// averaged over, s: removes sample noise and the streams' small time offsets.
pub const BIN_S: f64 = 0.25;
/// A bin counts as turning above this yaw rate, rad/s (≈ 3 °/s; the wheel
/// yaw-rate noise of a bin is ~0.005 rad/s).
pub const TURNING_RAD_S: f64 = 0.05;
/// Turning bins (or fix intervals) a fit needs before it says anything.
pub const MIN_TURNING: usize = 8;
/// The correct-gyro band of a fitted gyro / yaw-rate slope.
pub const GYRO_RATIO_OK: (f64, f64) = (0.75, 1.33);
/// Slopes that mean deg/s (57.3 with up to ±30 % of other error).
pub const DEG_PER_S_BAND: (f64, f64) = (40.0, 80.0);
/// Wheel distance of one track window, m.
pub const TRACK_WINDOW_M: f64 = 20.0;
/// Band of the chord/wheel distance ratio of a correct log.
pub const TRACK_RATIO_OK: (f64, f64) = (0.75, 1.33);
/// Stricter band that an alternative reading (radians, swapped) must meet.
pub const TRACK_RATIO_GOOD: (f64, f64) = (0.8, 1.25);
/// Median |chord bearing − course| above which the track is mirrored or wrong, degrees.
pub const COURSE_BAD_DEG: f64 = 30.0;
/// ... and below which an alternative reading is accepted, degrees.
pub const COURSE_GOOD_DEG: f64 = 15.0;
/// A mean specific force along an axis above this is gravity on it, m/s²
/// (0.7 g: more than any car's mean acceleration over a log).
pub const GRAVITY_AXIS_M_S2: f64 = 7.0;
/// Band of the steering gain (gyro over the single-track model's yaw rate).
pub const STEER_GAIN_OK: (f64, f64) = (0.7, 1.4);

/// What the input checks measured (in `summary.json` as `input_checks`).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Measured {
    /// Gyro z / rear-wheel yaw rate (least-squares slope).
    pub gyro_vs_wheels: Option<f64>,
    /// Gyro z / GPS course rate.
    pub gyro_vs_course: Option<f64>,
    /// Σ fix-to-fix chord / Σ wheel distance.
    pub track_vs_wheels: Option<f64>,
    /// Median |chord bearing − GPS course|, degrees.
    pub course_vs_track_deg: Option<f64>,
    /// Turning of the fix-to-fix chords / the wheels' yaw (slope).
    pub track_turn_vs_wheels: Option<f64>,
    /// Gyro z / the vehicle model's steady-state yaw rate from the steering.
    pub steering_gain: Option<f64>,
}

/// The input checks' verdict.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct InputFindings {
    /// Reasons to refuse the log (exit 1).
    pub errors: Vec<String>,
    pub warnings: Vec<String>,
    pub measured: Measured,
}

/// Least-squares slope of y on x through the origin, the (uncentred)
/// correlation, and the number of points with |x| > `turning`; None with
/// x all zero. Through the origin, not with an intercept: on a log that
/// turns at one rate (a circle) x has no spread about its mean, and an
/// intercept would take the whole signal. A gyro bias b moves the slope by
/// b·Σx/Σx²: 0.1 for b = 0.005 rad/s in the worst case (every turning
/// bin at 0.05 rad/s), far inside the bands used here.
fn fit(xy: &[(f64, f64)], turning: f64) -> Option<(f64, f64, usize)> {
    if xy.len() < 3 {
        return None;
    }
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for &(x, y) in xy {
        sxx += x * x;
        sxy += x * y;
        syy += y * y;
    }
    if sxx <= 0.0 || !sxx.is_finite() || !sxy.is_finite() {
        return None;
    }
    let rho = if syy > 0.0 {
        sxy / (sxx * syy).sqrt()
    } else {
        0.0
    };
    let turns = xy.iter().filter(|p| p.0.abs() > turning).count();
    Some((sxy / sxx, rho, turns))
}

/// Mean of (t, v) samples over equal bins from `t0`; NaN where a bin is empty.
fn bin_means(samples: impl Iterator<Item = (f64, f64)>, t0: f64, n: usize) -> Vec<f64> {
    let mut sum = vec![0.0; n];
    let mut cnt = vec![0u32; n];
    for (t, v) in samples {
        let k = ((t - t0) / BIN_S).floor();
        if k >= 0.0 && (k as usize) < n && v.is_finite() {
            sum[k as usize] += v;
            cnt[k as usize] += 1;
        }
    }
    sum.iter()
        .zip(&cnt)
        .map(|(s, &c)| if c > 0 { s / c as f64 } else { f64::NAN })
        .collect()
}

/// The rate checks: a refusal when the IMU is below 1 Hz (naming ms or µs
/// when × 1000 or × 10⁶ gives an IMU rate), warnings for the other streams.
fn rate_checks(log: &Log, f: &mut InputFindings) {
    // A plausible IMU rate, Hz: anything from a slow logger to a fast MEMS part.
    let imu_like = |hz: f64| (5.0..=5000.0).contains(&hz);
    if let Some(hz) = log.rate_hz(stream::IMU) {
        if hz < 1.0 {
            let span = log.imu.last().map_or(0.0, |s| s.t) - log.imu.first().map_or(0.0, |s| s.t);
            let unit = if imu_like(hz * 1e3) {
                Some(("milliseconds", "divide it by 1000", hz * 1e3))
            } else if imu_like(hz * 1e6) {
                Some(("microseconds", "divide it by 10⁶", hz * 1e6))
            } else {
                None
            };
            f.errors.push(match unit {
                Some((u, fix, real)) => format!(
                    "{INPUT_PREFIX} the IMU runs at {hz:.3} Hz over {span:.0} \"seconds\": \
                     the time column `t` looks like {u} (that would be {real:.0} Hz); \
                     `t` must be seconds: {fix}"
                ),
                None => format!(
                    "{INPUT_PREFIX} the IMU runs at {hz:.3} Hz: rates below 1 Hz are unusable \
                     for the dynamics filter; check the time column `t` (seconds) and the export"
                ),
            });
        }
    }
    for name in [stream::WHEELS, stream::STEERING] {
        if let Some(hz) = log.rate_hz(name) {
            if hz < 1.0 {
                f.warnings.push(format!(
                    "{INPUT_PREFIX} {name} at {hz:.3} Hz: rates below 1 Hz are unusable for \
                     the dynamics filter; check the time column `t` (seconds, as the IMU's)"
                ));
            }
        }
    }
    if let Some(hz) = log.rate_hz(stream::GPS) {
        // 0.5 Hz receivers exist; below 0.2 Hz (5 s between fixes) the
        // latency fit and the heading have too little to work with.
        if hz < 0.2 {
            f.warnings.push(format!(
                "{INPUT_PREFIX} GPS at {hz:.3} Hz (a fix every {:.0} s): check the time column \
                 `t` of the GPS (seconds, as the IMU's)",
                1.0 / hz
            ));
        }
    }
}

/// The gravity check (module docs): the mean specific force per axis over
/// the whole log against +z.
fn gravity_check(log: &Log, f: &mut InputFindings) {
    let mean = |v: &mut dyn Iterator<Item = f64>| {
        let (mut sum, mut n) = (0.0, 0usize);
        for x in v.filter(|x| x.is_finite()) {
            sum += x;
            n += 1;
        }
        (n > 0).then(|| sum / n as f64)
    };
    let ax = mean(&mut log.imu.iter().filter_map(|s| s.ax));
    let ay = mean(&mut log.imu.iter().map(|s| s.ay));
    let az = mean(&mut log.imu.iter().filter_map(|s| s.az));
    let show = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.2}"));
    let means = format!(
        "mean specific force (ax, ay, az) = ({}, {}, {}) m/s² over the log",
        show(ax),
        show(ay),
        show(az)
    );
    // The axis that holds gravity: the largest mean beyond the threshold.
    let along = [("x", ax), ("y", ay), ("z", az)]
        .into_iter()
        .filter_map(|(n, v)| Some((n, v?)))
        .filter(|(_, v)| v.abs() > GRAVITY_AXIS_M_S2)
        .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()));
    let Some((axis, v)) = along else {
        return;
    };
    if axis == "z" && v > 0.0 {
        return;
    }
    let sign = if v > 0.0 { "+" } else { "−" };
    let fix = if axis == "z" {
        "the IMU is z-down (an FRD/NED frame): negate ay and az (mapping `scale = -1`, \
         docs/mapping.md), or set `[mounting] imu_rotation_deg` in the vehicle TOML to a \
         180° roll"
            .to_string()
    } else {
        format!(
            "the IMU is mounted with gravity on {sign}{axis}: map the columns so that the \
             up axis is az (a --mapping that swaps a{axis} and az, with `scale = -1` where \
             the sign is reversed; docs/mapping.md), or set `[mounting] imu_rotation_deg` in \
             the vehicle TOML to the rotation that brings {sign}{axis} to +z"
        )
    };
    f.errors.push(format!(
        "{INPUT_PREFIX} gravity is on {sign}{axis} of the IMU, not on +z ({means}); the SPEC's \
         IMU frame is x forward, y left, z up (at rest (0, 0, +9.81) m/s²): {fix}"
    ));
}

/// The binned motion signals: speed (wheel mean), rear-wheel yaw rate, gyro,
/// and the single-track yaw rate from the steering.
struct Bins {
    speed: Vec<f64>,
    wheel_r: Vec<f64>,
    gyro: Vec<f64>,
    steer_r: Vec<f64>,
}

fn bins(log: &Log, vehicle: &Vehicle) -> Option<Bins> {
    let t0 = log.imu.first()?.t;
    let t1 = log.imu.last()?.t;
    let n = ((t1 - t0) / BIN_S).ceil() as usize + 1;
    // Bounded: a log of a day at 0.25 s is 350 000 bins.
    if !(1..=5_000_000).contains(&n) {
        return None;
    }
    let scale = match log.wheel_unit {
        WheelUnit::AngularRadPerS => vehicle.tyre_radius_m,
        WheelUnit::LinearMPerS => 1.0,
    };
    let speed = bin_means(
        log.wheels
            .iter()
            .map(|w| (w.t, 0.25 * scale * w.speed.iter().sum::<f64>())),
        t0,
        n,
    );
    let track = vehicle.track_rear_m.max(0.1);
    let wheel_r = bin_means(
        log.wheels
            .iter()
            .map(|w| (w.t, scale * (w.speed[3] - w.speed[2]) / track)),
        t0,
        n,
    );
    let gyro = bin_means(log.imu.iter().map(|s| (s.t, s.gz)), t0, n);
    // δf − δr per bin, then × v / (L + K v²) with the bin's speed.
    let delta = bin_means(
        log.steering.iter().map(|s| {
            let d = vehicle.road_wheel_angles(&s.angle);
            let rear = match s.angle {
                SteerAngle::RoadWheels(_) => 0.5 * (d[2] + d[3]),
                SteerAngle::SteeringWheel(_) => 0.0,
            };
            (s.t, 0.5 * (d[0] + d[1]) - rear)
        }),
        t0,
        n,
    );
    let l = vehicle.wheelbase_m.max(0.1);
    // Understeer gradient of the linear single-track model, s²/m (axle
    // stiffness = 2 × the per-tyre value).
    let cf = 2.0 * vehicle.cornering_stiffness_front_n_per_rad;
    let cr = 2.0 * vehicle.cornering_stiffness_rear_n_per_rad;
    let k = if cf > 0.0 && cr > 0.0 {
        vehicle.mass_kg * (vehicle.lr() / cf - vehicle.lf() / cr) / l
    } else {
        0.0
    };
    let steer_r = delta
        .iter()
        .zip(&speed)
        .map(|(&d, &v)| {
            let den = l + k * v * v;
            // Near an oversteering car's critical speed the model means nothing.
            if den > 0.5 * l {
                v * d / den
            } else {
                f64::NAN
            }
        })
        .collect();
    Some(Bins {
        speed,
        wheel_r,
        gyro,
        steer_r,
    })
}

/// The verdict on a gyro / yaw-rate slope `k` (correlation `rho`) against
/// `what`; (is_error, message).
fn gyro_verdict(k: f64, rho: f64, what: &str) -> Option<(bool, String)> {
    let strong = rho.abs() >= 0.7;
    let a = k.abs();
    if (DEG_PER_S_BAND.0..=DEG_PER_S_BAND.1).contains(&a) {
        let sign = if k < 0.0 {
            " and its sign is flipped"
        } else {
            ""
        };
        return Some((
            strong,
            format!(
                "{INPUT_PREFIX} the gyro z reads {k:.1} × the yaw rate from {what}: it looks like \
                 deg/s{sign}; imu.csv gx, gy, gz must be rad/s (multiply by π/180 = 0.0174533)"
            ),
        ));
    }
    if (-GYRO_RATIO_OK.1..=-GYRO_RATIO_OK.0).contains(&k) {
        return Some((
            strong,
            format!(
                "{INPUT_PREFIX} the gyro z reads {k:.2} × the yaw rate from {what}: its sign \
                 looks flipped (z must point up, a left turn positive); negate gz or fix the \
                 IMU axes / the column mapping"
            ),
        ));
    }
    if !(GYRO_RATIO_OK.0..=GYRO_RATIO_OK.1).contains(&k) {
        return Some((
            false,
            format!(
                "{INPUT_PREFIX} the gyro and {what} disagree: gyro z = {k:.2} × their yaw rate \
                 (correlation {rho:.2}); check the gyro units (rad/s) and axes, and the vehicle \
                 file's track width and tyre radius"
            ),
        ));
    }
    None
}

/// Gyro z against the rear-wheel yaw rate, over the moving bins.
fn gyro_vs_wheels(b: &Bins) -> Option<(f64, f64, usize)> {
    let xy: Vec<(f64, f64)> = (0..b.gyro.len())
        .filter(|&i| b.speed[i] > MOVING_M_S)
        .map(|i| (b.wheel_r[i], b.gyro[i]))
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    fit(&xy, TURNING_RAD_S)
}

/// Gyro z against the GPS course rate: fix pairs ≥ 1 s apart (≤ 3 s),
/// both moving, the course change over the mean gyro between them.
fn gyro_vs_course(log: &Log, b: &Bins) -> Option<(f64, f64, usize)> {
    let t0 = log.imu.first()?.t;
    let speed_at = |g: &GpsFix| {
        g.speed.or_else(|| {
            let k = ((g.t - t0) / BIN_S).floor();
            (k >= 0.0 && (k as usize) < b.speed.len())
                .then(|| b.speed[k as usize])
                .filter(|v| v.is_finite())
        })
    };
    let it: Vec<&GpsFix> = log.gps.iter().filter(|g| g.course.is_some()).collect();
    let imu_t: Vec<f64> = log.imu.iter().map(|s| s.t).collect();
    let mut xy = Vec::new();
    let mut i = 0;
    while i < it.len() {
        let a = it[i];
        let Some(j) = (i + 1..it.len()).find(|&j| it[j].t - a.t >= 1.0) else {
            break;
        };
        let c = it[j];
        let dt = c.t - a.t;
        let moving = speed_at(a).is_some_and(|v| v > MOVING_M_S)
            && speed_at(c).is_some_and(|v| v > MOVING_M_S);
        if dt <= 3.0 && moving {
            if let (Some(ca), Some(cc)) = (a.course, c.course) {
                // Course is clockwise from north: a left turn decreases it.
                let rate = -wrap_pi((cc - ca).to_radians()) / dt;
                let lo = imu_t.partition_point(|&t| t < a.t);
                let hi = imu_t.partition_point(|&t| t <= c.t);
                if hi > lo {
                    let g = log.imu[lo..hi].iter().map(|s| s.gz).sum::<f64>() / (hi - lo) as f64;
                    xy.push((rate, g));
                }
            }
        }
        i = j;
    }
    fit(&xy, TURNING_RAD_S)
}

/// The track metrics of one reading of the fixes.
#[derive(Debug, Clone, Copy)]
struct TrackMetrics {
    /// Σ chord / Σ wheel distance.
    q: f64,
    /// Median |bearing − course|, degrees.
    course_err: Option<f64>,
    /// Slope of the chords' turning on the wheels' yaw.
    turn: Option<f64>,
}

impl TrackMetrics {
    fn bad(&self) -> bool {
        !(TRACK_RATIO_OK.0..=TRACK_RATIO_OK.1).contains(&self.q)
            || self.course_err.is_some_and(|e| e > COURSE_BAD_DEG)
            || self.turn.is_some_and(|k| k < -0.5)
    }
    fn good(&self) -> bool {
        (TRACK_RATIO_GOOD.0..=TRACK_RATIO_GOOD.1).contains(&self.q)
            && self.course_err.is_none_or(|e| e < COURSE_GOOD_DEG)
            // Not mirrored (a straight or gently weaving log fits ~0 ± noise).
            && self.turn.is_none_or(|k| k > -0.5)
    }
}

/// The track metrics of the fixes read through `latlon` (as read, swapped,
/// radians → degrees), against the wheel distance and yaw.
fn track_metrics(
    log: &Log,
    vehicle: &Vehicle,
    latlon: impl Fn(&GpsFix) -> (f64, f64),
) -> Option<TrackMetrics> {
    let first = log.gps.first()?;
    let (lat0, lon0) = latlon(first);
    if !(lat0.abs() <= 90.0 && lon0.abs() <= 360.0) {
        return None;
    }
    let enu = Enu::new(lat0, lon0, 0.0);
    let scale = match log.wheel_unit {
        WheelUnit::AngularRadPerS => vehicle.tyre_radius_m,
        WheelUnit::LinearMPerS => 1.0,
    };
    // Cumulative wheel distance s(t) and yaw ψ(t) at the wheel samples.
    let track = vehicle.track_rear_m.max(0.1);
    let mut wt = Vec::with_capacity(log.wheels.len());
    let mut ws = Vec::with_capacity(log.wheels.len());
    let mut wpsi = Vec::with_capacity(log.wheels.len());
    let (mut s, mut psi) = (0.0, 0.0);
    for (i, w) in log.wheels.iter().enumerate() {
        if i > 0 {
            let p = &log.wheels[i - 1];
            let dt = (w.t - p.t).clamp(0.0, 1.0);
            let v = 0.125 * scale * (w.speed.iter().sum::<f64>() + p.speed.iter().sum::<f64>());
            let r = 0.5 * scale * ((w.speed[3] - w.speed[2]) + (p.speed[3] - p.speed[2])) / track;
            s += v * dt;
            psi += r * dt;
        }
        wt.push(w.t);
        ws.push(s);
        wpsi.push(psi);
    }
    if wt.len() < 2 {
        return None;
    }
    let interp = crate::estimator::preprocess::interp;
    let inside = |t: f64| t >= wt[0] && t <= wt[wt.len() - 1];
    // Windows: from fix a to the first fix b ≥ TRACK_WINDOW_M further by the
    // wheels, within 10 s (else the car is slow: restart at b).
    struct Win {
        chord: f64,
        arc: f64,
        bearing: f64,
        t_mid: f64,
        course: Option<f64>,
    }
    let mut wins: Vec<Win> = Vec::new();
    let pos = |g: &GpsFix| {
        let (la, lo) = latlon(g);
        let [e, n, _] = enu.to_enu(la, lo, 0.0);
        (e, n)
    };
    let gps: Vec<&GpsFix> = log.gps.iter().filter(|g| inside(g.t)).collect();
    let mut i = 0;
    while i + 1 < gps.len() {
        let a = gps[i];
        let sa = interp(&wt, &ws, a.t);
        let Some(j) = (i + 1..gps.len())
            .find(|&j| interp(&wt, &ws, gps[j].t) - sa >= TRACK_WINDOW_M || gps[j].t - a.t > 10.0)
        else {
            break;
        };
        let b = gps[j];
        let arc = interp(&wt, &ws, b.t) - sa;
        let dt = b.t - a.t;
        if arc >= TRACK_WINDOW_M && dt > 0.0 && arc / dt > MOVING_M_S {
            let (ea, na) = pos(a);
            let (eb, nb) = pos(b);
            let chord = (eb - ea).hypot(nb - na);
            // Circular mean of the courses in the window, as ENU yaw.
            let (mut cs, mut sn, mut nc) = (0.0, 0.0, 0);
            for g in &gps[i..=j] {
                if let Some(c) = g.course {
                    let y = crate::geo::course_deg_to_enu_yaw(c);
                    cs += y.cos();
                    sn += y.sin();
                    nc += 1;
                }
            }
            wins.push(Win {
                chord,
                arc,
                bearing: (nb - na).atan2(eb - ea),
                t_mid: 0.5 * (a.t + b.t),
                course: (nc > 0).then(|| sn.atan2(cs)),
            });
        }
        i = j;
    }
    if wins.len() < 3 {
        return None;
    }
    let q = wins.iter().map(|w| w.chord).sum::<f64>() / wins.iter().map(|w| w.arc).sum::<f64>();
    let mut course_errs: Vec<f64> = wins
        .iter()
        .filter_map(|w| w.course.map(|c| wrap_pi(w.bearing - c).abs().to_degrees()))
        .collect();
    let course_err = crate::stats::median(&mut course_errs);
    // Turning: successive windows' bearing change against the wheel yaw change.
    let xy: Vec<(f64, f64)> = wins
        .windows(2)
        .map(|p| {
            let dpsi = interp(&wt, &wpsi, p[1].t_mid) - interp(&wt, &wpsi, p[0].t_mid);
            (dpsi, wrap_pi(p[1].bearing - p[0].bearing))
        })
        .collect();
    // Needs turns of > 0.3 rad between windows to say anything: the bearing
    // of a 20 m chord between fixes with ~2 m noise is good to ~0.1 rad.
    let turn = fit(&xy, 0.3).filter(|&(_, _, n)| n >= 3).map(|(k, _, _)| k);
    Some(TrackMetrics {
        q,
        course_err,
        turn,
    })
}

/// The GPS-track checks: radians, swapped, or a disagreement.
fn track_checks(log: &Log, vehicle: &Vehicle, f: &mut InputFindings) {
    let Some(m) = track_metrics(log, vehicle, |g| (g.lat, g.lon)) else {
        return;
    };
    f.measured.track_vs_wheels = Some(m.q);
    f.measured.course_vs_track_deg = m.course_err;
    f.measured.track_turn_vs_wheels = m.turn;
    if !m.bad() {
        return;
    }
    let all = |p: &dyn Fn(&GpsFix) -> bool| log.gps.iter().all(p);
    let rad = (all(&|g| g.lat.abs() <= PI / 2.0 && g.lon.abs() <= PI))
        .then(|| track_metrics(log, vehicle, |g| (g.lat.to_degrees(), g.lon.to_degrees())))
        .flatten();
    if rad.is_some_and(|r| r.good()) {
        f.errors.push(format!(
            "{INPUT_PREFIX} the GPS fixes are {:.3} × as far apart as the wheels say and every \
             |lat|, |lon| ≤ π: lat/lon look like radians; gps.csv lat and lon must be degrees \
             (multiply by 180/π = 57.2958)",
            m.q
        ));
        return;
    }
    let swap = all(&|g| g.lat.abs() <= 90.0 && g.lon.abs() <= 90.0)
        .then(|| track_metrics(log, vehicle, |g| (g.lon, g.lat)))
        .flatten();
    if swap.is_some_and(|s| s.good()) {
        f.errors.push(format!(
            "{INPUT_PREFIX} the GPS track does not fit the wheels as read (distance × {:.2}{}{}) \
             but does with lat and lon exchanged: the lat and lon columns look swapped; \
             check gps.csv's header or the column mapping",
            m.q,
            m.course_err
                .map(|e| format!(", course off by {e:.0}°"))
                .unwrap_or_default(),
            m.turn
                .filter(|&k| k < 0.0)
                .map(|_| ", turns mirrored".to_string())
                .unwrap_or_default(),
        ));
        return;
    }
    let mut hint = String::new();
    let r = vehicle.tyre_radius_m;
    if log.wheel_unit == WheelUnit::AngularRadPerS && (m.q * r - 1.0).abs() < 0.15 {
        hint = format!(
            " (× {:.2} is about 1 / the tyre radius: are the wheel speeds m/s in w_* columns? \
             name them v_*)",
            m.q
        );
    } else if log.wheel_unit == WheelUnit::AngularRadPerS && (m.q / r - 1.0).abs() < 0.15 {
        hint = " (about the tyre radius: is the vehicle's tyre_radius_m right?)".into();
    }
    f.warnings.push(format!(
        "{INPUT_PREFIX} the GPS track and the wheel speeds disagree by far more than a wheel-scale \
         error explains: fix-to-fix distance {:.2} × the wheel distance{}{}{hint}; check lat/lon \
         (degrees, not swapped), the wheel units and the vehicle's tyre radius",
        m.q,
        m.course_err
            .map(|e| format!(", chord vs GPS course {e:.0}° apart"))
            .unwrap_or_default(),
        m.turn
            .map(|k| format!(", turns × {k:.2}"))
            .unwrap_or_default(),
    ));
}

/// The steering check: the gyro over the single-track model's steady-state
/// yaw rate, over the moving, turning bins.
fn steering_gain(b: &Bins) -> Option<(f64, f64, usize)> {
    let xy: Vec<(f64, f64)> = (0..b.gyro.len())
        .filter(|&i| b.speed[i] > MOVING_M_S)
        .map(|i| (b.steer_r[i], b.gyro[i]))
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    fit(&xy, TURNING_RAD_S)
}

/// Checks a log against the vehicle before it is fused (module docs).
pub fn check_inputs(log: &Log, vehicle: &Vehicle, _cfg: &Config) -> InputFindings {
    let mut f = InputFindings::default();
    rate_checks(log, &mut f);
    if !f.errors.is_empty() {
        // A time base in the wrong unit makes every rate-based check wrong.
        return f;
    }
    gravity_check(log, &mut f);
    let b = bins(log, vehicle);
    let mut gyro_ok = true;
    if let Some(b) = &b {
        let w = gyro_vs_wheels(b).filter(|&(_, _, n)| n >= MIN_TURNING);
        let c = gyro_vs_course(log, b).filter(|&(_, _, n)| n >= MIN_TURNING);
        f.measured.gyro_vs_wheels = w.map(|x| x.0);
        f.measured.gyro_vs_course = c.map(|x| x.0);
        let vw = w.and_then(|(k, rho, _)| gyro_verdict(k, rho, "the rear wheels"));
        let vc = c.and_then(|(k, rho, _)| gyro_verdict(k, rho, "the GPS course"));
        // Wheels first; the course when the wheels say nothing.
        let v = match (vw, vc, w) {
            (Some(v), _, _) => Some(v),
            (None, Some(v), None) => Some(v),
            _ => None,
        };
        if let Some((err, msg)) = v {
            gyro_ok = false;
            if err {
                f.errors.push(msg);
            } else {
                f.warnings.push(msg);
            }
        }
    }
    track_checks(log, vehicle, &mut f);
    if let Some(b) = &b {
        if let Some((g, _, n)) = steering_gain(b) {
            if n >= MIN_TURNING {
                f.measured.steering_gain = Some(g);
                // With a wrong gyro the gain says nothing about the vehicle.
                if gyro_ok && !(STEER_GAIN_OK.0..=STEER_GAIN_OK.1).contains(&g) {
                    f.warnings.push(format!(
                        "{INPUT_PREFIX} the steering ratio or the vehicle file does not fit this \
                         car (fitted × {g:.2}: the gyro's yaw rate over the one the vehicle \
                         `{}` predicts from the steering, steering ratio {}, wheelbase {} m); \
                         use the right --vehicle or fix steering_ratio in its file",
                        vehicle.name, vehicle.steering_ratio, vehicle.wheelbase_m
                    ));
                }
            }
        }
    }
    f
}

// ---------------------------------------------------------------------------
// Estimate checks.

/// The fused track against the fixes, accumulated one fix at a time:
/// Σ d² (distance of each fix, rejected included, to the track at its
/// latency-corrected time) and Σ of the d² that the fix's σ (as the
/// navigation KF takes it, [`crate::estimator::nav::fix_sd`]) and the
/// track's σ predict.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TrackFit {
    pub n: usize,
    pub sum_d2: f64,
    pub sum_expected_d2: f64,
}

impl TrackFit {
    /// One fix at distance² `d2` from the track, its 1-σ `sd_fix` (per axis)
    /// and the track's `sd_x`, `sd_y` there.
    pub fn push(&mut self, d2: f64, sd_fix: f64, sd_x: f64, sd_y: f64) {
        if d2.is_finite() && sd_fix.is_finite() && sd_x.is_finite() && sd_y.is_finite() {
            self.n += 1;
            self.sum_d2 += d2;
            self.sum_expected_d2 += 2.0 * sd_fix * sd_fix + sd_x * sd_x + sd_y * sd_y;
        }
    }

    /// RMS distance, m, and the RMS the σ predict, m.
    pub fn rms(&self) -> Option<(f64, f64)> {
        (self.n > 0).then(|| {
            let n = self.n as f64;
            ((self.sum_d2 / n).sqrt(), (self.sum_expected_d2 / n).sqrt())
        })
    }

    /// The fit of rows (in time order) to the fixes, the fixes shifted by
    /// `latency` s. Rows outside the fixes' time are not extrapolated.
    pub fn of_rows<'a>(
        rows: impl IntoIterator<Item = &'a crate::trajectory::EstimateRow>,
        gps: &[GpsFix],
        latency: f64,
        noise: &crate::config::GpsConfig,
    ) -> TrackFit {
        let mut w = TrackFitWalk::new(gps, latency, noise);
        for r in rows {
            w.row(r);
        }
        w.fit
    }
}

/// [`TrackFit`] over a stream of rows (in time order): each fix is scored
/// against the two rows around its time, linearly interpolated.
pub struct TrackFitWalk<'a> {
    gps: &'a [GpsFix],
    latency: f64,
    /// The fixes' σ as the navigation KF takes it (hacc × `hacc_scale`,
    /// else `sigma_m`).
    noise: crate::config::GpsConfig,
    next: usize,
    prev: Option<crate::trajectory::EstimateRow>,
    enu: Option<Enu>,
    pub fit: TrackFit,
}

impl<'a> TrackFitWalk<'a> {
    pub fn new(gps: &'a [GpsFix], latency: f64, noise: &crate::config::GpsConfig) -> Self {
        TrackFitWalk {
            gps,
            latency,
            noise: *noise,
            next: 0,
            prev: None,
            enu: gps.first().map(|g| Enu::new(g.lat, g.lon, 0.0)),
            fit: TrackFit::default(),
        }
    }

    /// The next row.
    /// The stamp (less the latency) of the next fix not yet scored, s.
    pub fn next_fix_t(&self) -> Option<f64> {
        self.gps.get(self.next).map(|g| g.t - self.latency)
    }

    pub fn row(&mut self, r: &crate::trajectory::EstimateRow) {
        let Some(enu) = &self.enu else { return };
        let Some(p) = self.prev.replace(*r) else {
            // Fixes before the first row are not scored.
            while self.next < self.gps.len() && self.gps[self.next].t - self.latency < r.t {
                self.next += 1;
            }
            return;
        };
        while self.next < self.gps.len() {
            let g = &self.gps[self.next];
            let t = g.t - self.latency;
            if t > r.t {
                break;
            }
            self.next += 1;
            let a = if r.t > p.t {
                (t - p.t) / (r.t - p.t)
            } else {
                0.0
            };
            let lerp = |x: f64, y: f64| x + a * (y - x);
            let [e, n, _] = enu.to_enu(lerp(p.lat, r.lat), lerp(p.lon, r.lon), 0.0);
            let [ge, gn, _] = enu.to_enu(g.lat, g.lon, 0.0);
            let d2 = (e - ge).powi(2) + (n - gn).powi(2);
            self.fit.push(
                d2,
                crate::estimator::nav::fix_sd(g.hacc, &self.noise),
                lerp(p.sd_x, r.sd_x),
                lerp(p.sd_y, r.sd_y),
            );
        }
    }
}

/// Degrees of freedom of a sensor's innovation in `nis_mean`.
pub fn sensor_dof(sensor: &str) -> f64 {
    match sensor {
        "gps" => 2.0,
        _ => 1.0,
    }
}

/// The consistency band of a mean NIS or NEES per degree of freedom.
pub const PER_DOF_OK: (f64, f64) = (0.3, 3.0);
/// Mean NEES per dof above which the stated position σ are too small (see
/// [`check_estimate`]).
pub const NEES_HIGH: f64 = 5.0;
/// A latency this close to a bound is on it, s.
const ON_BOUND_S: f64 = 1e-3;

/// Checks an estimate (module docs); `track` is the fused track against the
/// fixes when the log has any.
pub fn check_estimate(
    s: &crate::run::Summary,
    cfg: &Config,
    track: Option<&TrackFit>,
) -> Vec<String> {
    let mut w = Vec::new();
    let p = ESTIMATE_PREFIX;
    if let Some(l) = s.estimated.gps_latency_s {
        let max = cfg.gps.latency_max_s;
        if (l - -0.2).abs() < ON_BOUND_S || (l - max).abs() < ON_BOUND_S {
            w.push(format!(
                "{p} the fitted GPS latency {l:.3} s is on its bound [−0.2, {max}] s: the fit did \
                 not find a minimum; the time stamps of the GPS and the other streams may not \
                 share a clock; set --gps-latency if you know it, or raise gps.latency_max_s"
            ));
        }
    }
    if let Some(k) = s.estimated.wheel_scale {
        if !(0.9..=1.1).contains(&k) {
            w.push(format!(
                "{p} the fitted wheel scale is {k:.3} (the effective rolling radius over the \
                 vehicle's tyre radius, normally within ±10 %): check tyre_radius_m of the \
                 vehicle file and the wheel-speed units (w_* rad/s, v_* m/s)"
            ));
        }
    }
    let fixes = s.samples.get(stream::GPS).copied().unwrap_or(0);
    if fixes > 0 && s.rejected_fixes * 10 > fixes {
        w.push(format!(
            "{p} {} of {fixes} GPS fixes ({:.0} %) were rejected: the fixes and the dead \
             reckoning disagree; check the GPS latency (--gps-latency), gps.sigma_m / hacc, \
             and the input units",
            s.rejected_fixes,
            100.0 * s.rejected_fixes as f64 / fixes as f64
        ));
    }
    for (sensor, &nis) in &s.nis_mean {
        let per = nis / sensor_dof(sensor);
        // Only the high side: the default course and speed noises are
        // deliberately conservative (NIS/dof 0.03–0.3 on every clean sample
        // log), and a warning on every clean run would make --strict useless.
        // An innovation larger than the filter expects is what hurts.
        if per.is_finite() && per > PER_DOF_OK.1 {
            let advice = match sensor.as_str() {
                "gps" => "gps.sigma_m (or the receiver's hacc) and nav.position_noise",
                "gps_course" => {
                    "measurement.course_deg, or try --config with gps.use_course = false"
                }
                "gps_speed" => "measurement.speed_m_s, or gps.use_speed = false",
                _ => "its measurement noise in the config",
            };
            let how = if per > PER_DOF_OK.1 {
                "larger than the filter expects"
            } else {
                "smaller than the filter expects"
            };
            w.push(format!(
                "{p} the mean NIS per degree of freedom of {sensor} is {per:.2} (consistent: \
                 about 1): its innovations are {how}; check {advice} (`rcv-est tune` fits them)"
            ));
        }
    }
    if let Some(c) = &s.cep {
        if let Some(nees) = c.nees_mean {
            let per = nees / 2.0;
            // Above NEES_HIGH only: the track's error follows the fixes'
            // Gauss–Markov bias (τ ≈ 30 s), so a one-minute log holds ~2
            // independent samples of it, and the mean NEES/dof of a
            // consistent filter then ranges ~0.1…3.7 (99 %, Gamma(2, ½));
            // the clean sample logs give 0.15 (RAV4) to 3.02 (slalom).
            if per > NEES_HIGH {
                w.push(format!(
                    "{p} the mean NEES per degree of freedom against the reference is {per:.2} \
                     (consistent: about 1): the stated sd_x, sd_y are {} for the actual error",
                    if per > 1.0 { "too small" } else { "too large" }
                ));
            }
        }
        if let Some(raw) = &s.cep_raw_gps {
            if c.rms_m > raw.rms_m {
                w.push(format!(
                    "{p} the fused track is worse than its raw fixes against the reference (RMS \
                     {:.2} m vs {:.2} m): check the GPS latency (--gps-latency), the vehicle \
                     file and the input units, or try --config with gps.use_course = false",
                    c.rms_m, raw.rms_m
                ));
            }
        }
    }
    if let Some((rms, expected)) = track.and_then(TrackFit::rms) {
        // 3 × the expected RMS: χ² with 2 dof makes a consistent track's RMS
        // scatter by a few %, a bias of the fixes (Gauss–Markov) by tens of %.
        if track.is_some_and(|t| t.n >= 10) && rms > 3.0 * expected {
            w.push(format!(
                "{p} the fused track is {rms:.1} m RMS from its fixes (rejected included), \
                 {:.1} × what their stated σ and the track's σ allow ({expected:.1} m): the fixes \
                 or the dead reckoning are wrong; check hacc / gps.sigma_m, the GPS latency \
                 (--gps-latency) and the input units",
                rms / expected
            ));
        }
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slope_through_the_origin() {
        let xy: Vec<(f64, f64)> = (0..20)
            .map(|i| {
                let x = (i as f64 - 10.0) * 0.03;
                (x, 57.3 * x)
            })
            .collect();
        let (k, rho, n) = fit(&xy, 0.05).unwrap();
        assert!((k - 57.3).abs() < 1e-9 && rho > 0.999 && n == 17);
    }

    #[test]
    fn verdicts_name_the_unit_and_the_sign() {
        assert!(gyro_verdict(57.0, 0.99, "x").unwrap().1.contains("deg/s"));
        let (err, m) = gyro_verdict(-1.0, -0.99, "x").unwrap();
        assert!(err && m.contains("sign"));
        assert!(!gyro_verdict(0.4, 0.9, "x").unwrap().0);
        assert!(gyro_verdict(1.05, 0.9, "x").is_none());
    }

    #[test]
    fn track_fit_rms() {
        let mut t = TrackFit::default();
        t.push(8.0, 2.0, 0.0, 0.0);
        t.push(8.0, 2.0, 0.0, 0.0);
        let (rms, exp) = t.rms().unwrap();
        assert!((rms - 8f64.sqrt()).abs() < 1e-12 && (exp - 8f64.sqrt()).abs() < 1e-12);
    }
}
