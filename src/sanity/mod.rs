//! Self-checks of a run: does the input look like what the SPEC asks for,
//! and does the estimate look consistent with it?
//!
//! Both halves are pure functions. [`check_inputs`] (`inputs.rs`) takes a
//! [`Log`](crate::log::Log), the [`Vehicle`](crate::vehicle::Vehicle) and
//! the [`Config`](crate::config::Config) and returns [`InputFindings`]
//! (hard errors, warnings, and the ratios it fitted); [`check_estimate`]
//! (`estimate.rs`) takes the fields of a finished
//! [`Summary`](crate::pipeline::Summary) and a [`TrackFit`] (the fused track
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
//!   and steering below 1 Hz: a warning. GPS at 0.2 Hz or slower (a fix
//!   every 5 s or more): a warning (0.5 Hz receivers exist and are fine).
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
//!   outside 0.85…1.18 (±15 % on a log scale) means the steering ratio or
//!   the vehicle file does not fit the car. On simulated logs of the car
//!   the file describes the gain is 0.93–1.01 (slalom transients pull it
//!   down); another car's file is off by its wheelbase, ratio and
//!   understeer (the RAV4 simulated and checked with the RCV's file:
//!   0.75–0.79; the RCV with the RAV4's: 1.30–1.45); a wrong steering ratio
//!   is usually off by a factor.
//!
//! # The estimate checks
//!
//! A fitted GPS latency on its bound (−0.2 s or `gps.latency_max_s`); a
//! wheel scale outside 0.9…1.1; more than 10 % of the fixes rejected; the
//! mean NIS per degree of freedom of a sensor above 3 (χ²/dof has mean 1
//! for a consistent filter; a factor 3 is a wrong noise level, not chance,
//! over tens of updates), or of the GPS positions below 0.3 (courses and
//! speeds: not below, their default noises are wide by design); NEES per
//! dof above 5 with a reference, or below 0.3 on a log of at least six
//! correlation times of the GPS bias (shorter logs with a correlated GPS
//! error scatter widely below: a minute gives 0.05…3.7); the track farther
//! from its fixes (RMS, rejected included) than their stated scatter
//! √(mean 2 σ²) allows (σ as the run used them, the self-repair's when it
//! re-ran; when it widened them, beyond the configured σ's scatter is said
//! too): a consistent track fitted to the fixes is at most
//! that far, and the allowance is the 99 % quantile of the RMS over the
//! independent samples the fixes' correlated error holds
//! ([`TrackFit::allowance`]); and
//! the track worse than its raw fixes against the reference.
mod estimate;
mod inputs;

pub use estimate::*;
pub use inputs::*;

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
pub const STEER_GAIN_OK: (f64, f64) = (0.85, 1.18);
