//! The input checks ([`check_inputs`]): units, axes, rates and the vehicle
//! against what the log itself measures.
use super::{
    BIN_S, COURSE_BAD_DEG, COURSE_GOOD_DEG, DEG_PER_S_BAND, GRAVITY_AXIS_M_S2, GYRO_RATIO_OK,
    INPUT_PREFIX, MIN_TURNING, MOVING_M_S, STEER_GAIN_OK, TRACK_RATIO_GOOD, TRACK_RATIO_OK,
    TRACK_WINDOW_M, TURNING_RAD_S,
};
use std::f64::consts::PI;

use serde::Serialize;

use crate::config::Config;
use crate::geo::{wrap_pi, Enu};
use crate::log::{stream, GpsFix, ImuReading, Log, SteerAngle, WheelUnit};
use crate::vehicle::Vehicle;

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

/// A median period between fixes from which the GPS rate is warned about,
/// s (0.2 Hz or slower).
pub const GPS_SLOW_PERIOD_S: f64 = 5.0;

/// The rate checks: a refusal when the IMU is below 1 Hz (naming ms or µs
/// when × 1000 or × 10⁶ gives an IMU rate), warnings for the other streams.
fn rate_checks<I: ImuReading>(log: &Log<I>, imu: &ImuSummary, f: &mut InputFindings) {
    // A plausible IMU rate, Hz: anything from a slow logger to a fast MEMS part.
    let imu_like = |hz: f64| (5.0..=5000.0).contains(&hz);
    if let Some(hz) = imu.rate_hz {
        if hz < 1.0 {
            let span = imu.span.map_or(0.0, |(a, b)| b - a);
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
        // 0.5 Hz receivers exist; at a fix every 5 s or more the latency
        // fit and the heading have too little to work with. The stamps are
        // written to the millisecond or finer: a median period within 1 ms
        // of 5 s is 5 s.
        if 1.0 / hz >= GPS_SLOW_PERIOD_S - 1e-3 {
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
fn gravity_check(imu: &ImuSummary, f: &mut InputFindings) {
    let [ax, ay, az] = imu.means();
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

fn bins<I: ImuReading>(log: &Log<I>, imu: &ImuSummary, vehicle: &Vehicle) -> Option<Bins> {
    let (t0, n) = bin_grid(imu.span)?;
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
    let gyro = imu.gyro_bins.clone();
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
/// both moving, the course change over the mean gyro between them
/// ([`ImuSummary::pair_gz`]).
fn gyro_vs_course<I: ImuReading>(
    log: &Log<I>,
    imu: &ImuSummary,
    b: &Bins,
) -> Option<(f64, f64, usize)> {
    let (t0, _) = imu.span?;
    let speed_at = |g: &GpsFix| {
        g.speed.or_else(|| {
            let k = ((g.t - t0) / BIN_S).floor();
            (k >= 0.0 && (k as usize) < b.speed.len())
                .then(|| b.speed[k as usize])
                .filter(|v| v.is_finite())
        })
    };
    let it: Vec<&GpsFix> = log.gps.iter().filter(|g| g.course.is_some()).collect();
    let mut xy = Vec::new();
    for (&(i, j), g) in course_pairs(&log.gps).iter().zip(&imu.pair_gz) {
        let (a, c) = (it[i], it[j]);
        let dt = c.t - a.t;
        let moving = speed_at(a).is_some_and(|v| v > MOVING_M_S)
            && speed_at(c).is_some_and(|v| v > MOVING_M_S);
        if dt <= 3.0 && moving {
            if let (Some(ca), Some(cc), Some(g)) = (a.course, c.course, g) {
                // Course is clockwise from north: a left turn decreases it.
                let rate = -wrap_pi((cc - ca).to_radians()) / dt;
                xy.push((rate, *g));
            }
        }
    }
    fit(&xy, TURNING_RAD_S)
}

/// The pairs of fixes with a course whose course rate is compared with
/// the gyro: (i, j) indices among those fixes, each pair from the last
/// one's second fix to the first fix at least 1 s after it.
fn course_pairs(gps: &[GpsFix]) -> Vec<(usize, usize)> {
    let t: Vec<f64> = gps
        .iter()
        .filter(|g| g.course.is_some())
        .map(|g| g.t)
        .collect();
    let mut pairs = Vec::new();
    let mut i = 0;
    while i < t.len() {
        let Some(j) = (i + 1..t.len()).find(|&j| t[j] - t[i] >= 1.0) else {
            break;
        };
        pairs.push((i, j));
        i = j;
    }
    pairs
}

/// The bins' start, s (the first IMU stamp), and their number; None when
/// the IMU spans none or an absurd number of them.
fn bin_grid(span: Option<(f64, f64)>) -> Option<(f64, usize)> {
    let (t0, t1) = span?;
    let n = ((t1 - t0) / BIN_S).ceil() as usize + 1;
    // Bounded: a log of a day at 0.25 s is 350 000 bins.
    (1..=5_000_000).contains(&n).then_some((t0, n))
}

/// What the input checks read of the IMU stream, made in one pass over its
/// samples in time order ([`ImuSummary::of`], or [`ImuSummaryMaker`] fed a
/// sample at a time by a reader that does not hold the stream): its rate
/// and span, the mean specific force per axis, the gyro's bin means and
/// its mean over each pair of [`course_pairs`].
#[derive(Debug, Clone, PartialEq)]
pub struct ImuSummary {
    /// Median rate, Hz.
    pub rate_hz: Option<f64>,
    /// First and last stamp, s.
    pub span: Option<(f64, f64)>,
    /// Sums and counts of the finite ax, ay, az readings, m/s².
    sums: [(f64, usize); 3],
    /// Mean gyro z per bin of [`BIN_S`] from the first stamp, rad/s (NaN:
    /// an empty bin).
    gyro_bins: Vec<f64>,
    /// Mean gyro z over each course pair's span (None: no IMU sample in it).
    pair_gz: Vec<Option<f64>>,
}

impl ImuSummary {
    /// The summary of `log`'s IMU stream, its course pairs from `log`'s fixes.
    pub fn of<I: ImuReading>(log: &Log<I>) -> Self {
        let span = log.ends_of(stream::IMU);
        let mut m = ImuSummaryMaker::new(span, &log.gps);
        for s in &log.imu {
            m.push(s.t(), s.ax(), s.ay(), s.az(), s.gz());
        }
        m.finish(log.rate_hz(stream::IMU))
    }

    /// The mean of each axis over its finite readings.
    fn means(&self) -> [Option<f64>; 3] {
        self.sums.map(|(sum, n)| (n > 0).then(|| sum / n as f64))
    }
}

/// [`ImuSummary`] made a sample at a time, in time order.
pub struct ImuSummaryMaker {
    span: Option<(f64, f64)>,
    sums: [(f64, usize); 3],
    grid: Option<(f64, usize)>,
    bin_sum: Vec<f64>,
    bin_n: Vec<u32>,
    /// Course pairs' (start, end) stamps, s, and their running sums.
    pairs: Vec<(f64, f64)>,
    pair_sum: Vec<(f64, usize)>,
    /// The pair the last sample was in (or the next one).
    k: usize,
}

impl ImuSummaryMaker {
    /// A summary of an IMU stream spanning `span` (its first and last
    /// stamps), with the course pairs of `gps`.
    pub fn new(span: Option<(f64, f64)>, gps: &[GpsFix]) -> Self {
        let grid = bin_grid(span);
        let n = grid.map_or(0, |g| g.1);
        let t: Vec<f64> = gps
            .iter()
            .filter(|g| g.course.is_some())
            .map(|g| g.t)
            .collect();
        let pairs: Vec<(f64, f64)> = course_pairs(gps)
            .iter()
            .map(|&(i, j)| (t[i], t[j]))
            .collect();
        ImuSummaryMaker {
            span,
            sums: [(0.0, 0); 3],
            grid,
            bin_sum: vec![0.0; n],
            bin_n: vec![0; n],
            pair_sum: vec![(-0.0, 0); pairs.len()],
            pairs,
            k: 0,
        }
    }

    /// One sample: stamp, s; specific force, m/s² (None: not in the log);
    /// gyro z, rad/s.
    pub fn push(&mut self, t: f64, ax: Option<f64>, ay: f64, az: Option<f64>, gz: f64) {
        for (acc, v) in self.sums.iter_mut().zip([ax, Some(ay), az]) {
            if let Some(v) = v.filter(|v| v.is_finite()) {
                acc.0 += v;
                acc.1 += 1;
            }
        }
        if let Some((t0, n)) = self.grid {
            let k = ((t - t0) / BIN_S).floor();
            if k >= 0.0 && (k as usize) < n && gz.is_finite() {
                self.bin_sum[k as usize] += gz;
                self.bin_n[k as usize] += 1;
            }
        }
        // A sample is in each pair whose span holds it: two at a stamp
        // shared by consecutive pairs.
        while self.k < self.pairs.len() && t > self.pairs[self.k].1 {
            self.k += 1;
        }
        for k in self.k..(self.k + 2).min(self.pairs.len()) {
            let (a, c) = self.pairs[k];
            if a <= t && t <= c {
                self.pair_sum[k].0 += gz;
                self.pair_sum[k].1 += 1;
            }
        }
    }

    /// The summary, with the stream's median rate `rate_hz`.
    pub fn finish(self, rate_hz: Option<f64>) -> ImuSummary {
        let gyro_bins = self
            .bin_sum
            .iter()
            .zip(&self.bin_n)
            .map(|(s, &c)| if c > 0 { s / c as f64 } else { f64::NAN })
            .collect();
        ImuSummary {
            rate_hz,
            span: self.span,
            sums: self.sums,
            gyro_bins,
            pair_gz: self
                .pair_sum
                .iter()
                .map(|&(s, n)| (n > 0).then(|| s / n as f64))
                .collect(),
        }
    }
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
fn track_metrics<I: ImuReading>(
    log: &Log<I>,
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
fn track_checks<I: ImuReading>(log: &Log<I>, vehicle: &Vehicle, f: &mut InputFindings) {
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
pub fn check_inputs<I: ImuReading>(log: &Log<I>, vehicle: &Vehicle, cfg: &Config) -> InputFindings {
    check_inputs_with(log, &ImuSummary::of(log), vehicle, cfg)
}

/// [`check_inputs`] of a log whose IMU stream is read apart from it
/// (`log.imu` is not read): `imu` is that stream's summary.
pub fn check_inputs_with<I: ImuReading>(
    log: &Log<I>,
    imu: &ImuSummary,
    vehicle: &Vehicle,
    _cfg: &Config,
) -> InputFindings {
    let mut f = InputFindings::default();
    rate_checks(log, imu, &mut f);
    if !f.errors.is_empty() {
        // A time base in the wrong unit makes every rate-based check wrong.
        return f;
    }
    gravity_check(imu, &mut f);
    let b = bins(log, imu, vehicle);
    let mut gyro_ok = true;
    if let Some(b) = &b {
        let w = gyro_vs_wheels(b).filter(|&(_, _, n)| n >= MIN_TURNING);
        let c = gyro_vs_course(log, imu, b).filter(|&(_, _, n)| n >= MIN_TURNING);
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
}
