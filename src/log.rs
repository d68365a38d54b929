//! The one in-memory log type: time-stamped sensor streams.
//!
//! Every reader (CSV directory, MCAP file, simulator) produces a [`Log`];
//! every consumer (estimator, `inspect`, plots) takes one. Values are in the
//! canonical units and frames of SPEC section 2: SI units, angles in radians
//! (except GPS/reference angles, kept in the degrees the SPEC files use),
//! body frame x forward, y left, z up; wheels ordered fl, fr, rl, rr.
//! Within each stream, samples are sorted by `t` with no exact repeats.
use std::collections::BTreeMap;

/// Stream names, as used in file names, topics, `inspect` and `summary.json`.
pub mod stream {
    pub const IMU: &str = "imu";
    pub const WHEELS: &str = "wheels";
    pub const STEERING: &str = "steering";
    pub const GPS: &str = "gps";
    pub const ROAD: &str = "road";
    pub const TRUTH: &str = "truth";
    /// All streams in their canonical order.
    pub const ALL: [&str; 6] = [IMU, WHEELS, STEERING, GPS, ROAD, TRUTH];
}

/// One of the six streams of a log, the key of [`PerStream`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum StreamId {
    Imu,
    Wheels,
    Steering,
    Gps,
    Road,
    Truth,
}

impl StreamId {
    /// Every stream, in the canonical order ([`stream::ALL`]).
    pub const ALL: [StreamId; 6] = [
        StreamId::Imu,
        StreamId::Wheels,
        StreamId::Steering,
        StreamId::Gps,
        StreamId::Road,
        StreamId::Truth,
    ];

    /// The stream's name in file names, topics and `summary.json`.
    pub fn name(self) -> &'static str {
        stream::ALL[self as usize]
    }
}

/// One value per stream of a log, read and written by [`StreamId`]: what
/// bare `[T; 6]` arrays indexed by position were, with the order in one
/// place.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PerStream<T>([T; 6]);

impl<T> PerStream<T> {
    /// The value of each stream from `f`.
    pub fn from_fn(mut f: impl FnMut(StreamId) -> T) -> Self {
        PerStream(StreamId::ALL.map(&mut f))
    }

    /// Every stream with its value, in the canonical order.
    pub fn iter(&self) -> impl Iterator<Item = (StreamId, &T)> {
        StreamId::ALL.into_iter().zip(self.0.iter())
    }
}

impl<T: Clone> PerStream<T> {
    /// `v` for every stream.
    pub fn splat(v: T) -> Self {
        PerStream::from_fn(|_| v.clone())
    }
}

impl<T> std::ops::Index<StreamId> for PerStream<T> {
    type Output = T;
    fn index(&self, k: StreamId) -> &T {
        &self.0[k as usize]
    }
}

impl<T> std::ops::IndexMut<StreamId> for PerStream<T> {
    fn index_mut(&mut self, k: StreamId) -> &mut T {
        &mut self.0[k as usize]
    }
}

/// One IMU sample (`imu.csv`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ImuSample {
    /// Time, s.
    pub t: f64,
    /// Specific force along body x, m/s² (optional in the files).
    pub ax: Option<f64>,
    /// Specific force along body y, m/s² (required).
    pub ay: f64,
    /// Specific force along body z, m/s² (optional).
    pub az: Option<f64>,
    /// Angular rate about body x, rad/s (optional).
    pub gx: Option<f64>,
    /// Angular rate about body y, rad/s (optional).
    pub gy: Option<f64>,
    /// Angular rate about body z (yaw rate), rad/s (required).
    pub gz: f64,
}

/// An IMU sample as the fuse path reads it when the IMU sits at the CoG
/// in body axes (a zero `[mounting]` IMU position and rotation): the time,
/// the specific force and the yaw rate, without the roll and pitch rates
/// that only turning the IMU's axes reads. Held whole while a log is
/// checked, it is under half an [`ImuSample`]'s size.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ImuLean {
    /// Time, s.
    pub t: f64,
    /// Specific force along body x, m/s²; NaN when the log has none.
    pub ax: f64,
    /// Specific force along body y, m/s².
    pub ay: f64,
    /// Specific force along body z, m/s²; NaN when the log has none.
    pub az: f64,
    /// Yaw rate, rad/s.
    pub gz: f64,
}

impl From<ImuSample> for ImuLean {
    fn from(s: ImuSample) -> Self {
        ImuLean {
            t: s.t,
            ax: s.ax.unwrap_or(f64::NAN),
            ay: s.ay,
            az: s.az.unwrap_or(f64::NAN),
            gz: s.gz,
        }
    }
}

/// What the log's checks and pre-processing read of an IMU sample, full
/// ([`ImuSample`]) or lean ([`ImuLean`]).
pub trait ImuReading: Copy + Default + std::fmt::Debug + From<ImuSample> {
    /// Whether it keeps the roll and pitch rates ([`ImuSample`]'s `gx`,
    /// `gy`), which turning the IMU's axes into the body's reads.
    const ROLL_PITCH_RATES: bool;
    /// Time, s.
    fn t(&self) -> f64;
    /// Moves the sample in time to `t`, s (a clock jump undone).
    fn set_t(&mut self, t: f64);
    /// Specific force along body x, m/s² (None: not in the log, or not a number).
    fn ax(&self) -> Option<f64>;
    /// Specific force along body y, m/s².
    fn ay(&self) -> f64;
    /// Specific force along body z, m/s² (None: not in the log, or not a number).
    fn az(&self) -> Option<f64>;
    /// Yaw rate, rad/s.
    fn gz(&self) -> f64;
    /// Roll and pitch rates, rad/s (None: not in the log; always None
    /// without [`Self::ROLL_PITCH_RATES`]).
    fn gx_gy(&self) -> [Option<f64>; 2];
}

impl ImuReading for ImuSample {
    const ROLL_PITCH_RATES: bool = true;
    fn t(&self) -> f64 {
        self.t
    }
    fn set_t(&mut self, t: f64) {
        self.t = t;
    }
    fn ax(&self) -> Option<f64> {
        self.ax
    }
    fn ay(&self) -> f64 {
        self.ay
    }
    fn az(&self) -> Option<f64> {
        self.az
    }
    fn gz(&self) -> f64 {
        self.gz
    }
    fn gx_gy(&self) -> [Option<f64>; 2] {
        [self.gx, self.gy]
    }
}

impl ImuReading for ImuLean {
    const ROLL_PITCH_RATES: bool = false;
    fn t(&self) -> f64 {
        self.t
    }
    fn set_t(&mut self, t: f64) {
        self.t = t;
    }
    fn ax(&self) -> Option<f64> {
        (!self.ax.is_nan()).then_some(self.ax)
    }
    fn ay(&self) -> f64 {
        self.ay
    }
    fn az(&self) -> Option<f64> {
        (!self.az.is_nan()).then_some(self.az)
    }
    fn gz(&self) -> f64 {
        self.gz
    }
    fn gx_gy(&self) -> [Option<f64>; 2] {
        [None, None]
    }
}

/// The unit of a wheel-speed stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WheelUnit {
    /// Wheel angular speed, rad/s (`w_*` columns); eq. 3.5 multiplies by the tyre radius.
    #[default]
    AngularRadPerS,
    /// Wheel circumferential speed, m/s (`v_*` columns).
    LinearMPerS,
}

/// One wheel-speed sample (`wheels.csv`); unit given by [`Log::wheel_unit`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelSample {
    /// Time, s.
    pub t: f64,
    /// fl, fr, rl, rr (the thesis's wheels 1–4), rad/s or m/s.
    pub speed: [f64; 4],
}

/// A steering measurement: road-wheel angles or a steering-wheel angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SteerAngle {
    /// Road-wheel angles fl, fr, rl, rr, rad, + = left (`d_*` columns).
    RoadWheels([f64; 4]),
    /// Steering-wheel angle, rad, + = left (`sw` column); divided by the
    /// vehicle's steering ratio, front axle only.
    SteeringWheel(f64),
}

/// One steering sample (`steering.csv`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteeringSample {
    /// Time, s.
    pub t: f64,
    pub angle: SteerAngle,
}

/// One GPS fix (`gps.csv`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpsFix {
    /// Time stamp of the fix, s (the receiver's latency is not removed here).
    pub t: f64,
    /// WGS-84 latitude, degrees.
    pub lat: f64,
    /// WGS-84 longitude, degrees.
    pub lon: f64,
    /// Height above the ellipsoid, m.
    pub alt: Option<f64>,
    /// Course over ground, degrees clockwise from true north (NMEA).
    pub course: Option<f64>,
    /// Speed over ground, m/s.
    pub speed: Option<f64>,
    /// 1-σ horizontal accuracy, m.
    pub hacc: Option<f64>,
}

impl GpsFix {
    /// A fix with a position only (as [`RefSample::at`]).
    pub fn at(t: f64, lat: f64, lon: f64) -> Self {
        GpsFix {
            t,
            lat,
            lon,
            alt: None,
            course: None,
            speed: None,
            hacc: None,
        }
    }
}

/// One road-geometry sample (`road.csv`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoadSample {
    /// Time, s.
    pub t: f64,
    /// Road bank angle, rad (eq. 3.1), + = left side up.
    pub bank: f64,
    /// Road slope angle, rad, + = uphill.
    pub slope: f64,
}

/// A count of GPS fixes in words: "1 fix", "2 fixes".
pub fn fixes_text(n: usize) -> String {
    if n == 1 {
        "1 fix".into()
    } else {
        format!("{n} fixes")
    }
}

/// A count in words, singular for one: `count_text(1, "log", "logs")` is
/// "1 log", `count_text(2, "log", "logs")` "2 logs".
pub fn count_text(n: u64, one: &str, many: &str) -> String {
    if n == 1 {
        format!("1 {one}")
    } else {
        format!("{n} {many}")
    }
}

/// One reference (RTK/VBOX) sample (`truth.csv` or `--truth`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefSample {
    /// Time, s.
    pub t: f64,
    /// WGS-84 latitude, degrees.
    pub lat: f64,
    /// WGS-84 longitude, degrees.
    pub lon: f64,
    /// Height, m.
    pub alt: Option<f64>,
    /// Body-frame longitudinal velocity, m/s.
    pub vx: Option<f64>,
    /// Body-frame lateral velocity, m/s.
    pub vy: Option<f64>,
    /// Yaw, degrees, ENU, counter-clockwise from east.
    pub yaw: Option<f64>,
    /// Yaw rate, rad/s.
    pub yaw_rate: Option<f64>,
}

impl RefSample {
    /// A sample with a position only (as `metrics::cep::TrackPoint::at`).
    pub fn at(t: f64, lat: f64, lon: f64) -> Self {
        RefSample {
            t,
            lat,
            lon,
            alt: None,
            vx: None,
            vy: None,
            yaw: None,
            yaw_rate: None,
        }
    }
}

/// A log: the sensor streams of one recording, whatever the file format.
/// Its IMU samples are [`ImuSample`]s but in the fuse path of a log whose
/// IMU needs no turning or moving ([`ImuLean`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Log<I = ImuSample> {
    /// Where it came from (a directory or a file), for messages.
    pub source: String,
    pub imu: Vec<I>,
    /// Unit of [`Log::wheels`].
    pub wheel_unit: WheelUnit,
    pub wheels: Vec<WheelSample>,
    pub steering: Vec<SteeringSample>,
    pub gps: Vec<GpsFix>,
    pub road: Vec<RoadSample>,
    /// Reference trajectory carried inside the log (a `truth.csv` or a `/truth` topic).
    pub truth: Vec<RefSample>,
    /// Rows skipped (with the flag that allows it), per stream.
    pub bad_rows: BTreeMap<String, u64>,
    /// Exact repeats of a timestamp dropped, per stream.
    pub duplicates: BTreeMap<String, u64>,
    /// Human-readable warnings gathered while reading.
    pub warnings: Vec<String>,
    /// UNIX time of the log's t = 0, ns, when the recording's own clock
    /// gives it and `t` is not UNIX time already: an MCAP log whose
    /// `log_time` is UNIX time while its messages carry another clock's `t`
    /// (SPEC section 3). `None`: `t` is the only clock (it may be UNIX time
    /// itself). `estimates.mcap` writes `log_time` = t + this.
    pub unix_offset_ns: Option<i64>,
}

impl<I: ImuReading> Log<I> {
    /// Timestamps of one stream by name (empty for an unknown name).
    pub fn times(&self, stream: &str) -> Vec<f64> {
        self.stamps(stream).collect()
    }

    /// Timestamps of one stream by name, read in place (none for an
    /// unknown name).
    pub fn stamps(&self, stream: &str) -> Stamps<'_, I> {
        match stream {
            stream::IMU => Stamps::Imu(self.imu.iter()),
            stream::WHEELS => Stamps::Wheels(self.wheels.iter()),
            stream::STEERING => Stamps::Steering(self.steering.iter()),
            stream::GPS => Stamps::Gps(self.gps.iter()),
            stream::ROAD => Stamps::Road(self.road.iter()),
            stream::TRUTH => Stamps::Truth(self.truth.iter()),
            _ => Stamps::None,
        }
    }

    /// Samples of one stream by name (0 for an unknown name).
    pub fn len_of(&self, stream: &str) -> usize {
        self.stamps(stream).len()
    }

    /// The first and last stamp of one stream by name, s (None when empty).
    pub fn ends_of(&self, stream: &str) -> Option<(f64, f64)> {
        let mut t = self.stamps(stream);
        Some((t.clone().next()?, t.next_back()?))
    }

    /// Number of samples per non-empty stream, in canonical order.
    pub fn sample_counts(&self) -> BTreeMap<String, usize> {
        stream::ALL
            .iter()
            .map(|s| (s.to_string(), self.len_of(s)))
            .filter(|(_, n)| *n > 0)
            .collect()
    }

    /// Time span `(first, last)` over all sensor streams (not the truth), if any.
    pub fn span(&self) -> Option<(f64, f64)> {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for s in [
            stream::IMU,
            stream::WHEELS,
            stream::STEERING,
            stream::GPS,
            stream::ROAD,
        ] {
            if let Some((a, b)) = self.ends_of(s) {
                lo = lo.min(a);
                hi = hi.max(b);
            }
        }
        (lo <= hi).then_some((lo, hi))
    }

    /// Frees the IMU, wheel, steering, road and reference streams, keeping
    /// the fixes and the notes of the reading: for a caller that has
    /// pre-processed them and counted them, and needs only the fixes past
    /// that (on a long log they are most of its memory). The log's counts,
    /// rates and span then describe the fixes alone.
    pub fn release_sensor_streams(&mut self) {
        self.imu = Vec::new();
        self.wheels = Vec::new();
        self.steering = Vec::new();
        self.road = Vec::new();
        self.truth = Vec::new();
    }

    /// The log with its IMU samples of another kind: all else moved, the
    /// IMU stream freed (for a log whose IMU has been pre-processed).
    pub fn without_imu<J>(self) -> Log<J> {
        Log {
            source: self.source,
            imu: Vec::new(),
            wheel_unit: self.wheel_unit,
            wheels: self.wheels,
            steering: self.steering,
            gps: self.gps,
            road: self.road,
            truth: self.truth,
            bad_rows: self.bad_rows,
            duplicates: self.duplicates,
            warnings: self.warnings,
            unix_offset_ns: self.unix_offset_ns,
        }
    }

    /// Median sample rate of a stream, Hz (None with fewer than two samples).
    pub fn rate_hz(&self, stream: &str) -> Option<f64> {
        let med = crate::stats::median_step(self.stamps(stream))?;
        (med > 0.0).then(|| 1.0 / med)
    }
}

/// The timestamps of one stream of a [`Log`], read in place ([`Log::stamps`]).
#[derive(Clone)]
pub enum Stamps<'a, I> {
    Imu(std::slice::Iter<'a, I>),
    Wheels(std::slice::Iter<'a, WheelSample>),
    Steering(std::slice::Iter<'a, SteeringSample>),
    Gps(std::slice::Iter<'a, GpsFix>),
    Road(std::slice::Iter<'a, RoadSample>),
    Truth(std::slice::Iter<'a, RefSample>),
    None,
}

impl<I: ImuReading> Iterator for Stamps<'_, I> {
    type Item = f64;
    fn next(&mut self) -> Option<f64> {
        match self {
            Stamps::Imu(it) => it.next().map(|s| s.t()),
            Stamps::Wheels(it) => it.next().map(|s| s.t),
            Stamps::Steering(it) => it.next().map(|s| s.t),
            Stamps::Gps(it) => it.next().map(|s| s.t),
            Stamps::Road(it) => it.next().map(|s| s.t),
            Stamps::Truth(it) => it.next().map(|s| s.t),
            Stamps::None => None,
        }
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let n = match self {
            Stamps::Imu(it) => it.len(),
            Stamps::Wheels(it) => it.len(),
            Stamps::Steering(it) => it.len(),
            Stamps::Gps(it) => it.len(),
            Stamps::Road(it) => it.len(),
            Stamps::Truth(it) => it.len(),
            Stamps::None => 0,
        };
        (n, Some(n))
    }
}

impl<I: ImuReading> DoubleEndedIterator for Stamps<'_, I> {
    fn next_back(&mut self) -> Option<f64> {
        match self {
            Stamps::Imu(it) => it.next_back().map(|s| s.t()),
            Stamps::Wheels(it) => it.next_back().map(|s| s.t),
            Stamps::Steering(it) => it.next_back().map(|s| s.t),
            Stamps::Gps(it) => it.next_back().map(|s| s.t),
            Stamps::Road(it) => it.next_back().map(|s| s.t),
            Stamps::Truth(it) => it.next_back().map(|s| s.t),
            Stamps::None => None,
        }
    }
}

impl<I: ImuReading> ExactSizeIterator for Stamps<'_, I> {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stream_ids_name_the_streams_in_the_canonical_order() {
        let names: Vec<&str> = StreamId::ALL.iter().map(|k| k.name()).collect();
        assert_eq!(names, ["imu", "wheels", "steering", "gps", "road", "truth"]);
    }

    /// A stream's stamps read in place: in order and from the end, with
    /// their count and ends, for a stream of three samples, of one, and
    /// an empty or unknown one.
    #[test]
    fn stamps_give_counts_ends_and_times() {
        let log: Log<ImuLean> = Log {
            imu: [0.0, 0.01, 0.03]
                .map(|t| ImuLean {
                    t,
                    ..ImuLean::default()
                })
                .to_vec(),
            gps: vec![GpsFix::at(0.5, 59.0, 18.0)],
            ..Log::default()
        };
        assert_eq!(log.times(stream::IMU), [0.0, 0.01, 0.03]);
        let back: Vec<f64> = log.stamps(stream::IMU).rev().collect();
        assert_eq!(back, [0.03, 0.01, 0.0]);
        assert_eq!(log.len_of(stream::IMU), 3);
        assert_eq!(log.ends_of(stream::IMU), Some((0.0, 0.03)));
        assert_eq!(log.ends_of(stream::GPS), Some((0.5, 0.5)));
        assert_eq!(
            (log.len_of(stream::WHEELS), log.ends_of(stream::WHEELS)),
            (0, None)
        );
        assert_eq!((log.len_of("nope"), log.ends_of("nope")), (0, None));
        assert_eq!(log.span(), Some((0.0, 0.5)));
    }

    #[test]
    fn per_stream_values_are_read_and_written_by_stream() {
        let mut v = PerStream::from_fn(|k| k.name().len());
        assert_eq!(v[StreamId::Steering], 8);
        v[StreamId::Gps] = 99;
        let seen: Vec<(StreamId, usize)> = v.iter().map(|(k, x)| (k, *x)).collect();
        assert_eq!(
            seen,
            [
                (StreamId::Imu, 3),
                (StreamId::Wheels, 6),
                (StreamId::Steering, 8),
                (StreamId::Gps, 99),
                (StreamId::Road, 4),
                (StreamId::Truth, 5),
            ]
        );
        assert_eq!(PerStream::splat(false), PerStream::<bool>::default());
    }

    #[test]
    fn fixes_singular_and_plural() {
        assert_eq!(super::fixes_text(0), "0 fixes");
        assert_eq!(super::fixes_text(1), "1 fix");
        assert_eq!(super::fixes_text(2), "2 fixes");
        assert_eq!(super::count_text(1, "log", "logs"), "1 log");
        assert_eq!(super::count_text(0, "log", "logs"), "0 logs");
    }
}
