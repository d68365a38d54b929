//! Pre-processing (thesis section 3.3.1): sensor streams → filter inputs.
//!
//! - the IMU's reading carried to the CoG and turned into the body axes
//!   when the vehicle's `[mounting]` says it sits elsewhere ([`super::mounting`]);
//! - the lateral acceleration corrected for the road bank (eq. 3.1):
//!   the accelerometer reads a_y + g sin φ on a road banked by φ, so
//!   a_y = a_y,meas − g sin φ (φ from `road.csv`, else the configured constant);
//! - wheel speeds in m/s (angular speeds times the tyre radius, eq. 3.5);
//! - steering as road-wheel angles (steering-wheel angle / ratio, front only);
//! - GPS fixes in a local East-North-Up plane at the first fix (exact WGS-84,
//!   eq. 2.5–2.11), course converted from NMEA (clockwise from north, degrees)
//!   to ENU yaw (counter-clockwise from east, radians), so that a log heading
//!   east and one heading north give the same body-frame results;
//! - the Local frame of eq. 3.3: origin at the first fix, x along the initial
//!   heading.
use crate::geo::{course_deg_to_enu_yaw, wrap_pi, Enu, LocalFrame};
use crate::log::{ImuReading, Log, WheelUnit};
use crate::vehicle::{Vehicle, G};

/// One IMU step as the filters take it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuIn {
    /// s.
    pub t: f64,
    /// Bank-corrected lateral specific force, m/s² (eq. 3.1).
    pub ay: f64,
    /// Yaw rate, rad/s.
    pub gz: f64,
}

/// Wheel speeds in m/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelsIn {
    /// s.
    pub t: f64,
    /// fl, fr, rl, rr circumferential speeds with the nominal radius, m/s.
    pub v: [f64; 4],
}

/// Road-wheel angles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteerIn {
    /// s.
    pub t: f64,
    /// fl, fr, rl, rr, rad.
    pub delta: [f64; 4],
}

/// One GPS fix in the ENU plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpsIn {
    /// Time the fix describes, s (stamp minus latency once a latency is applied).
    pub t: f64,
    /// Index of the fix in the log's GPS stream.
    pub index: usize,
    /// East, m.
    pub e: f64,
    /// North, m.
    pub n: f64,
    /// Course as ENU yaw of the velocity, rad.
    pub course: Option<f64>,
    /// Speed over ground, m/s.
    pub speed: Option<f64>,
    /// 1-σ horizontal accuracy, m.
    pub hacc: Option<f64>,
}

/// The pre-processed log.
#[derive(Debug, Clone, PartialEq)]
pub struct Prepared {
    pub imu: Vec<ImuIn>,
    pub wheels: Vec<WheelsIn>,
    pub steer: Vec<SteerIn>,
    /// Fixes at their own stamps (no latency applied).
    pub gps: Vec<GpsIn>,
    /// Local frame (eq. 3.3); for a log without GPS, at [`Prepared::anchor`]
    /// or else at [`UNANCHORED`] (no latitude and longitude).
    pub frame: LocalFrame,
    /// Initial heading estimate, rad ENU (None without any usable GPS motion).
    pub heading0: Option<f64>,
    /// 1-σ of `heading0` in units of the fixes' `hacc` (rad per unit of
    /// `gps.hacc_scale`) when it is the direction of a displacement between
    /// two fixes with `hacc`; None when it is a course or from fixes
    /// without `hacc` (the configured prior `initial.yaw` then stands).
    pub heading0_sd: Option<f64>,
    /// A log without GPS: the reference sample its dead reckoning starts
    /// from ([`reference_anchor`]).
    pub anchor: Option<crate::log::RefSample>,
}

/// Linear interpolation of (t, v) samples at time t, clamped at the ends.
pub fn interp(ts: &[f64], vs: &[f64], t: f64) -> f64 {
    match ts.len() {
        0 => 0.0,
        1 => vs[0],
        _ => {
            let i = ts.partition_point(|&x| x <= t);
            if i == 0 {
                vs[0]
            } else if i >= ts.len() {
                vs[ts.len() - 1]
            } else {
                let (t0, t1) = (ts[i - 1], ts[i]);
                let a = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
                vs[i - 1] + a * (vs[i] - vs[i - 1])
            }
        }
    }
}

/// Pre-processes a log for one vehicle; `bank_rad` is used when the log has no road stream.
pub fn prepare(log: &Log, vehicle: &Vehicle, bank_rad: f64, min_speed: f64) -> Prepared {
    let imu = prepare_imu(log, vehicle, bank_rad);
    let wheels = prepare_wheels(log, vehicle);
    let steer = prepare_steer(log, vehicle);
    prepare_rest(log, min_speed, (imu, wheels, steer))
}

/// [`prepare`], freeing each of the log's IMU, wheel and steering streams
/// as soon as its pre-processed stream is made: on a long log the raw
/// streams and the pre-processed ones are then not all held at once (the
/// in-memory `fuse`, which reads only the fixes past pre-processing).
pub fn prepare_releasing<I: ImuReading>(
    log: &mut Log<I>,
    vehicle: &Vehicle,
    bank_rad: f64,
    min_speed: f64,
) -> Prepared {
    let imu = prepare_imu_releasing(log, vehicle, bank_rad, KEEP_BYTES);
    let scale = wheel_scale(log.wheel_unit, vehicle);
    let raw = std::mem::take(&mut log.wheels);
    let wheels = converted_releasing(raw, KEEP_BYTES, |_, w| wheels_in(w, scale));
    let raw = std::mem::take(&mut log.steering);
    let steer = converted_releasing(raw, KEEP_BYTES, |_, s| steer_in(s, vehicle));
    prepare_rest(log, min_speed, (imu, wheels, steer))
}

/// The IMU stream at the CoG, bank-corrected (eq. 3.1).
fn prepare_imu(log: &Log, vehicle: &Vehicle, bank_rad: f64) -> Vec<ImuIn> {
    let bank = Bank::of(log, bank_rad);
    // The IMU's reading carried to the CoG and the body axes ([mounting]).
    let at_cog = crate::estimator::mounting::imu_at_cog(&log.imu, &vehicle.mounting);
    log.imu
        .iter()
        .zip(at_cog)
        .map(|(s, (ay, gz))| bank.imu_in(s.t, ay, gz))
        .collect()
}

/// Samples taken between two hand-backs of a raw stream's memory
/// in [`converted_releasing`].
const RELEASE_BLOCK: usize = 1 << 14;

/// Bytes of a raw stream below which [`converted_releasing`] stops
/// handing memory back and frees the rest at once: a block this large is
/// mapped on its own by glibc's allocator and its release leaves the
/// allocator's thresholds as they were (a smaller one would raise them
/// and move later blocks onto the heap).
const KEEP_BYTES: usize = 40 << 20;

/// [`prepare_imu`] of the log's IMU stream, which it frees: taken from the
/// last sample to the first, the raw stream's memory handed back behind
/// them down to `keep_bytes` ([`KEEP_BYTES`]), so that the raw and the
/// pre-processed streams are not both held whole (the same samples, the
/// same arithmetic).
fn prepare_imu_releasing<I: ImuReading>(
    log: &mut Log<I>,
    vehicle: &Vehicle,
    bank_rad: f64,
    keep_bytes: usize,
) -> Vec<ImuIn> {
    let bank = Bank::of(log, bank_rad);
    // At the CoG the reading is used as it is (no copy of it).
    let m = &vehicle.mounting;
    let at_cog = (!m.imu_at_cog()).then(|| crate::estimator::mounting::imu_at_cog(&log.imu, m));
    let raw = std::mem::take(&mut log.imu);
    converted_releasing(raw, keep_bytes, |i, s| {
        let (ay, gz) = at_cog.as_ref().map_or((s.ay(), s.gz()), |v| v[i]);
        bank.imu_in(s.t(), ay, gz)
    })
}

/// `f(index, sample)` of every sample of `raw`, which it frees: taken from
/// the last sample to the first, the raw stream's memory handed back
/// behind them down to `keep_bytes` ([`KEEP_BYTES`]), so that the raw
/// and the pre-processed streams are not both held whole (the same
/// samples, the same arithmetic).
fn converted_releasing<T, U>(
    mut raw: Vec<T>,
    keep_bytes: usize,
    f: impl Fn(usize, &T) -> U,
) -> Vec<U> {
    let keep = keep_bytes / std::mem::size_of::<T>().max(1);
    let mut out = Vec::with_capacity(raw.len());
    while let Some(s) = raw.pop() {
        out.push(f(raw.len(), &s));
        if raw.len() % RELEASE_BLOCK == 0 && raw.len() > keep {
            raw.shrink_to_fit();
        }
    }
    drop(raw);
    out.reverse();
    out
}

/// The road bank the IMU's lateral reading is corrected for: `road.csv`'s
/// (interpolated) or the configured constant.
pub struct Bank {
    t: Vec<f64>,
    bank: Vec<f64>,
    constant: f64,
}

impl Bank {
    /// The bank of `log`'s road stream, else `constant`, rad.
    pub fn of<I>(log: &Log<I>, constant: f64) -> Self {
        Bank {
            t: log.road.iter().map(|r| r.t).collect(),
            bank: log.road.iter().map(|r| r.bank).collect(),
            constant,
        }
    }

    /// The filters' IMU step of a reading at the CoG (ay, gz) at time t.
    pub fn imu_in(&self, t: f64, ay: f64, gz: f64) -> ImuIn {
        let bank = if self.t.is_empty() {
            self.constant
        } else {
            interp(&self.t, &self.bank, t)
        };
        ImuIn {
            t,
            ay: ay - G * bank.sin(),
            gz,
        }
    }
}

/// The factor from a log's wheel speeds to circumferential speeds, m/s.
fn wheel_scale(unit: WheelUnit, vehicle: &Vehicle) -> f64 {
    match unit {
        WheelUnit::AngularRadPerS => vehicle.tyre_radius_m,
        WheelUnit::LinearMPerS => 1.0,
    }
}

/// A wheel sample as circumferential speeds, m/s (`scale`: [`wheel_scale`]).
fn wheels_in(w: &crate::log::WheelSample, scale: f64) -> WheelsIn {
    WheelsIn {
        t: w.t,
        v: w.speed.map(|x| x * scale),
    }
}

/// A steering sample as road-wheel angles, rad.
fn steer_in(s: &crate::log::SteeringSample, vehicle: &Vehicle) -> SteerIn {
    SteerIn {
        t: s.t,
        delta: vehicle.road_wheel_angles(&s.angle),
    }
}

/// The wheel speeds as circumferential speeds, m/s.
fn prepare_wheels<I>(log: &Log<I>, vehicle: &Vehicle) -> Vec<WheelsIn> {
    let scale = wheel_scale(log.wheel_unit, vehicle);
    log.wheels.iter().map(|w| wheels_in(w, scale)).collect()
}

/// The road-wheel angles of the steering stream.
fn prepare_steer<I>(log: &Log<I>, vehicle: &Vehicle) -> Vec<SteerIn> {
    log.steering.iter().map(|s| steer_in(s, vehicle)).collect()
}

/// The fixes, the frame and the initial heading, around the three streams.
fn prepare_rest<I: ImuReading>(
    log: &Log<I>,
    min_speed: f64,
    (imu, wheels, steer): (Vec<ImuIn>, Vec<WheelsIn>, Vec<SteerIn>),
) -> Prepared {
    let anchor = reference_anchor(log);
    let (lat0, lon0, h0) = log
        .gps
        .first()
        .map(|g| (g.lat, g.lon, g.alt.unwrap_or(0.0)))
        .or(anchor.map(|a| (a.lat, a.lon, a.alt.unwrap_or(0.0))))
        .unwrap_or(UNANCHORED);
    let enu = Enu::new(lat0, lon0, h0);
    let gps: Vec<GpsIn> = log
        .gps
        .iter()
        .enumerate()
        .map(|(index, g)| {
            let [e, n, _] = enu.to_enu(g.lat, g.lon, h0);
            GpsIn {
                t: g.t,
                index,
                e,
                n,
                course: g.course.map(course_deg_to_enu_yaw),
                speed: g.speed,
                hacc: g.hacc,
            }
        })
        .collect();
    let first_heading = initial_heading(&gps, min_speed);
    let heading0_sd = first_heading.and_then(|h| h.1);
    let heading0 = first_heading
        .map(|h| h.0)
        .or(anchor.and_then(|a| a.yaw).map(|y| wrap_pi(y.to_radians())));
    Prepared {
        imu,
        wheels,
        steer,
        frame: LocalFrame::new(lat0, lon0, h0, heading0.unwrap_or(0.0)),
        heading0,
        heading0_sd,
        gps,
        anchor,
    }
}

/// Displacement from the heading's origin beyond which its direction is
/// taken as the initial heading when no course is reported, m.
const HEADING_DISPLACEMENT_MIN_M: f64 = 5.0;

/// The same in units of the two ends' combined position σ, √(σ₀² + σᵢ²):
/// the direction's 1-σ is then at most 1/2 rad. A phone's fixes (hacc 5 m)
/// moved 5 m by their noise alone while the car stood, and gave a heading
/// 53° off.
const HEADING_DISPLACEMENT_MIN_HACC: f64 = 2.0;

/// A fix reporting a speed over ground below this says the car stands, m/s:
/// its displacement from the first fix is the fixes' noise, not a heading.
const STANDSTILL_SPEED_M_S: f64 = 0.5;

/// The initial heading, rad ENU, with its 1-σ per unit of `hacc` (rad;
/// see [`Prepared::heading0_sd`]): the first course reported at speed ≥
/// `min_speed` (σ None), else the direction of the first displacement long
/// enough to tell it ([`HeadingScan`]).
pub fn initial_heading(gps: &[GpsIn], min_speed: f64) -> Option<(f64, Option<f64>)> {
    if let Some(c) = gps
        .iter()
        .find(|g| g.speed.is_some_and(|s| s >= min_speed) && g.course.is_some())
        .and_then(|g| g.course)
    {
        return Some((c, None));
    }
    let mut scan = HeadingScan::default();
    gps.iter().find_map(|g| scan.push(g))
}

/// The heading from the fixes' displacement, fed one fix at a time (the
/// in-memory [`initial_heading`] and the streamed `fuse`'s scan of
/// `gps.csv` share it, so both take the same heading).
///
/// Fixes whose speed over ground says the car stands (below
/// [`STANDSTILL_SPEED_M_S`]) give no heading: the leading ones are the
/// standstill set, whose mean is the displacement's origin and whose
/// scatter about that mean (per axis, √(Σ|pᵢ − p̄|² / (2(n − 1)))) is the
/// fixes' measured position σ. A receiver understating its `hacc` is then
/// judged by the noise it showed: each end's σ is the larger of its stated
/// `hacc` and that scatter. The heading is the direction from the origin to
/// the first fix not standing (speed at least the threshold, or none
/// reported) farther than 5 m and twice the two ends' combined σ, with
/// 1-σ that combined σ over the distance (None when neither `hacc` nor a
/// scatter is known).
#[derive(Debug, Clone, Default)]
pub struct HeadingScan {
    /// The leading standstill fixes' (e, n), m.
    still: Vec<(f64, f64)>,
    /// The first fix's `hacc`, m.
    first_hacc: Option<f64>,
    /// The displacement's origin (e, n, σ m), fixed at the first fix not
    /// standing.
    origin: Option<(f64, f64, Option<f64>)>,
    /// The standstill set's measured position σ, m.
    scatter: Option<f64>,
    /// Whether a fix was pushed.
    started: bool,
}

impl HeadingScan {
    /// Takes the next fix; the heading (rad ENU) and its 1-σ per unit of
    /// `hacc` once the displacement tells it, else None.
    pub fn push(&mut self, g: &GpsIn) -> Option<(f64, Option<f64>)> {
        if !self.started {
            self.started = true;
            self.first_hacc = g.hacc;
        }
        let stands = g.speed.is_some_and(|s| s.abs() < STANDSTILL_SPEED_M_S);
        if self.origin.is_none() {
            if stands {
                self.still.push((g.e, g.n));
                return None;
            }
            self.origin = Some(self.fix_origin(g));
        }
        if stands {
            return None;
        }
        let (e0, n0, sd0) = self.origin?;
        let sd = max_opt(g.hacc, self.scatter);
        let pair = sd0.zip(sd).map(|(a, b)| a.hypot(b));
        let d = (g.e - e0).hypot(g.n - n0);
        let min = HEADING_DISPLACEMENT_MIN_HACC * pair.unwrap_or(0.0);
        (d > HEADING_DISPLACEMENT_MIN_M.max(min)).then(|| {
            let heading = wrap_pi((g.n - n0).atan2(g.e - e0));
            (heading, pair.map(|h| h / d))
        })
    }

    /// The origin once the car moves: the standstill fixes' mean with σ the
    /// larger of the first fix's `hacc` and their scatter, else the first
    /// moving fix itself.
    fn fix_origin(&mut self, g: &GpsIn) -> (f64, f64, Option<f64>) {
        let n = self.still.len();
        if n == 0 {
            return (g.e, g.n, g.hacc);
        }
        let k = n as f64;
        let e0 = self.still.iter().map(|p| p.0).sum::<f64>() / k;
        let n0 = self.still.iter().map(|p| p.1).sum::<f64>() / k;
        if n >= 2 {
            let ss: f64 = self
                .still
                .iter()
                .map(|p| (p.0 - e0).powi(2) + (p.1 - n0).powi(2))
                .sum();
            self.scatter = Some((ss / (2.0 * (k - 1.0))).sqrt());
        }
        (e0, n0, max_opt(self.first_hacc, self.scatter))
    }
}

/// The larger of two optional values (either alone when the other is None).
fn max_opt(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(x), Some(y)) => Some(x.max(y)),
        (x, y) => x.or(y),
    }
}

/// Eq. 3.5: the mean of the four wheel speeds, m/s.
pub fn wheel_mean(v: &[f64; 4]) -> f64 {
    0.25 * (v[0] + v[1] + v[2] + v[3])
}

/// Eq. 3.4 as we apply it: vx = v̄ / (1 + k |r|), with v̄ from eq. 3.5, the
/// yaw rate r in rad/s and the slope k in s/rad.
pub fn regression_vx(v_mean: f64, yaw_rate: f64, k: f64) -> f64 {
    v_mean / (1.0 + k * yaw_rate.abs())
}

/// The origin (lat°, lon°, h m) of a log without GPS and without a
/// reference: not on the Earth (NaN), so that every latitude and longitude
/// derived from it is NaN, an empty cell in `estimates.csv` (SPEC section
/// 4), rather than a made-up point at 0°N 0°E.
pub const UNANCHORED: (f64, f64, f64) = (f64::NAN, f64::NAN, 0.0);

/// Where a log without GPS starts, from its reference: the reference sample
/// nearest its first sensor stamp (position and, if given, yaw). None when
/// the log has fixes or no reference. Dead reckoning then starts at the
/// reference's point and heading, so its lat/lon are comparable with it.
fn reference_anchor<I: ImuReading>(log: &Log<I>) -> Option<crate::log::RefSample> {
    if !log.gps.is_empty() {
        return None;
    }
    let t0 = log.span()?.0;
    log.truth
        .iter()
        .min_by(|a, b| (a.t - t0).abs().total_cmp(&(b.t - t0).abs()))
        .copied()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The IMU stream taken last to first with its memory handed back is
    /// the one [`prepare_imu`] makes, bit for bit, over several release
    /// blocks, with a road stream and an IMU off the CoG or at it.
    #[test]
    fn the_releasing_imu_preparation_is_the_plain_one() {
        use crate::log::{ImuSample, RoadSample};
        let n = 3 * RELEASE_BLOCK + 77;
        let mut log = Log {
            imu: (0..n)
                .map(|i| {
                    let t = 0.01 * i as f64;
                    ImuSample {
                        t,
                        ax: Some(0.1 * t.sin()),
                        ay: (0.3 * t).cos(),
                        az: Some(9.8),
                        gx: None,
                        gy: Some(0.001),
                        gz: 0.2 * (0.05 * t).sin(),
                    }
                })
                .collect(),
            road: (0..60)
                .map(|i| RoadSample {
                    t: 10.0 * i as f64,
                    bank: 0.01 * (i as f64).sin(),
                    slope: 0.0,
                })
                .collect(),
            ..Log::default()
        };
        for shifted in [false, true] {
            let mut v = crate::vehicle::Vehicle::default();
            if shifted {
                v.mounting.imu_position_m = [0.4, -0.2, 0.3];
                v.mounting.imu_rotation_deg = [0.0, 1.0, 3.0];
            }
            let plain = prepare_imu(&log, &v, 0.02);
            let mut owned = log.clone();
            let keep = RELEASE_BLOCK * std::mem::size_of::<ImuSample>();
            let released = prepare_imu_releasing(&mut owned, &v, 0.02, keep);
            assert!(owned.imu.is_empty());
            assert_eq!(format!("{plain:?}"), format!("{released:?}"));
        }
        log.road.clear();
        let v = crate::vehicle::Vehicle::default();
        let plain = prepare_imu(&log, &v, 0.02);
        let released = prepare_imu_releasing(&mut log.clone(), &v, 0.02, 0);
        assert_eq!(format!("{plain:?}"), format!("{released:?}"));
    }

    fn fix(index: usize, e: f64, n: f64, hacc: Option<f64>) -> GpsIn {
        GpsIn {
            t: index as f64,
            index,
            e,
            n,
            course: None,
            speed: None,
            hacc,
        }
    }

    /// Without courses: fixes of hacc 3 m (combined 4.24 m) are taken for a
    /// heading only 8.49 m apart; the first beyond, 10 m north, gives 90°
    /// with σ 4.24 / 10 rad. Without hacc, 5 m suffice, and σ is None.
    #[test]
    fn the_heading_from_two_fixes_waits_for_a_distance_beyond_their_noise() {
        let h = Some(3.0);
        let gps = [
            fix(0, 0.0, 0.0, h),
            fix(1, 6.0, 0.0, h),
            fix(2, 0.0, 10.0, h),
        ];
        let (heading, sd) = initial_heading(&gps, 3.0).unwrap();
        assert!((heading - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((sd.unwrap() - 18f64.sqrt() / 10.0).abs() < 1e-12);
        let gps: Vec<GpsIn> = gps.iter().map(|g| GpsIn { hacc: None, ..*g }).collect();
        let (heading, sd) = initial_heading(&gps, 3.0).unwrap();
        assert!(heading.abs() < 1e-12);
        assert_eq!(sd, None);
    }

    /// Three standing fixes (speed 0) at (0, 0), (2, 0), (1, 3) with a
    /// stated hacc of 0.5 m: the middle one is 2 m off, beyond twice their
    /// combined hacc, yet gives no heading. Their mean (1, 1) is the origin;
    /// their scatter √((1 + 1 + 1 + 1 + 0 + 4) / (2 · 2)) = √2 m is each
    /// end's σ, so the heading waits for a moving fix more than
    /// 2 · √(2 + 2) = 4, i.e. 5 m, away: (1, 5.5) at 4.5 m is too near,
    /// (1, 9) stands, and (7, 1) gives 0 rad with σ 2 / 6 rad.
    #[test]
    fn standing_fixes_give_no_heading_and_their_scatter_sets_the_distance() {
        let still = |i, e, n| GpsIn {
            speed: Some(0.0),
            ..fix(i, e, n, Some(0.5))
        };
        let moving = |i, e, n| GpsIn {
            speed: Some(2.0),
            ..fix(i, e, n, Some(0.5))
        };
        let gps = [
            still(0, 0.0, 0.0),
            still(1, 2.0, 0.0),
            still(2, 1.0, 3.0),
            moving(3, 1.0, 5.5),
            still(4, 1.0, 9.0),
            moving(5, 7.0, 1.0),
        ];
        let (heading, sd) = initial_heading(&gps, 3.0).unwrap();
        assert!(heading.abs() < 1e-12, "{heading}");
        assert!((sd.unwrap() - 2.0 / 6.0).abs() < 1e-12);
    }

    #[test]
    fn eq_3_5_and_3_4_by_hand() {
        assert_eq!(wheel_mean(&[10.0, 11.0, 9.0, 10.0]), 10.0);
        // 11 m/s at 0.6 rad/s with k = 1/6: divisor 1.10 → 10 m/s.
        assert!((regression_vx(11.0, -0.6, 1.0 / 6.0) - 10.0).abs() < 1e-12);
    }

    #[test]
    fn interpolation_by_hand() {
        let t = [0.0, 1.0, 3.0];
        let v = [0.0, 10.0, 30.0];
        assert_eq!(interp(&t, &v, 0.5), 5.0);
        assert_eq!(interp(&t, &v, 2.0), 20.0);
        assert_eq!(interp(&t, &v, -1.0), 0.0);
        assert_eq!(interp(&t, &v, 9.0), 30.0);
    }
}
