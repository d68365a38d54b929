//! Horizontal accuracy of a trajectory against a reference (SPEC section 5).
//!
//! Why: the thesis judges its estimator by the CEP of its positions against
//! an RTK/VBOX reference (eq. 2.36–2.37); `rcv-est cep`, `fuse --truth`,
//! the figures and the report all need the same numbers, computed once here.
//!
//! Definitions (all pure computation, no I/O):
//!
//! - **Epochs**: the reference's timestamps. The trajectory is linearly
//!   interpolated to each of them; reference epochs before the trajectory's
//!   first or after its last sample are dropped (no extrapolation, no
//!   nearest-neighbour matching). Interpolation is done in metres, in the
//!   reference's East-North-Up plane (WGS-84, [`crate::geo`]), never in degrees.
//! - **Frame**: the reference's Local frame (eq. 3.3): origin at the first
//!   reference sample (at its height, or 0 m when it has none), x-axis along
//!   the reference's *initial direction of travel*: the direction from the
//!   first sample to the first sample more than [`FRAME_MIN_DISPLACEMENT_M`]
//!   (3 m) away from it. A reference that never moves that far uses the yaw
//!   of its first sample when it has one, else east.
//! - **Error** e = trajectory − reference, metres, in that frame (no alignment).
//! - `sigma_x_m`, `sigma_y_m`: eq. 2.36 with µ = the reference, i.e. the root
//!   mean square of e per axis. `cep_m`: eq. 2.37, the RAND-234
//!   approximation, implemented as `0.62·min(σx, σy) + 0.56·max(σx, σy)`
//!   (the smaller σ on 0.62, as SPEC section 5 says; good to 0.5 % while
//!   σmin/σmax ≥ 0.3). `cep50_m`, `cep95_m`: percentiles of |e| with linear
//!   interpolation between order statistics (position p·(n−1) of the sorted
//!   errors, numpy's default). `rms_m` = DRMS = √(mean |e|²), `drms2_m` = 2·DRMS.
//! - `along_rms_m`, `cross_rms_m`: e projected on the reference's direction
//!   of travel at each epoch and on its left normal. The direction is that of
//!   the chord between the reference samples around the epoch, widened
//!   symmetrically (up to [`TRAVEL_WINDOW`] samples each side) until it is at
//!   least [`TRAVEL_MIN_CHORD_M`] (1 m) long; where the reference stands still
//!   the last direction is kept (the frame's x-axis before any).
//! - `nees_mean`: mean of eᵀP⁻¹e over the epochs where the trajectory has a
//!   position covariance P (from `sd_x`, `sd_y`, diagonal in the trajectory's
//!   own Local frame, rotated into the reference frame); null otherwise.
//! - `rms_vx`, `rms_vy`, `rms_yaw_rate` (only when asked): RMS of trajectory −
//!   reference over the epochs where both have the value; null when none.
//! - `rms_yaw_deg` (only when asked): RMS of the heading error, degrees,
//!   each error wrapped to (−180°, 180°]; the trajectory's yaw is
//!   interpolated along the shorter arc. `rms_beta_deg` (only when asked):
//!   RMS of the side-slip error β = atan2(vy, vx), degrees, over the epochs
//!   where the reference's speed √(vx² + vy²) exceeds [`BETA_MIN_SPEED_M_S`]
//!   (3 m/s; below it β is the angle of a velocity that is mostly noise).
//! - **Gaps**: a trajectory is never interpolated across a step longer than
//!   [`GAP_PERIODS`] (3) of its median sample periods
//!   ([`crate::io::checks::median_period`]); reference epochs inside such a
//!   gap are not scored ([`track_max_gap`]; `CepOptions::max_gap_s` sets
//!   another limit). So raw fixes with a 20-s outage are scored at their
//!   fixes, not along a straight line across the outage (the figures shade
//!   outages by the gap rule of SPEC section 1,
//!   [`crate::plot::scale::outages`]).
//! - `time_offset_s` = δ: the trajectory's timestamps were shifted by +δ
//!   before scoring (the trajectory at reference time τ is the original at
//!   τ − δ). A receiver whose fixes are stamped 0.1 s late gives δ ≈ −0.1.
//!   With [`CepOptions::estimate_offset`], δ minimises the position RMS over
//!   ±[`CepOptions::offset_range_s`]: a coarse scan in 20 ms steps, then a
//!   golden-section search around the best step down to 10 µs.
use serde::{Deserialize, Serialize};

pub mod by;
mod tally;
mod track;
pub use track::{RowFields, RowTrack, ScoredRow, SpilledTrack, Track};

use crate::error::{Error, Result};
use crate::geo::LocalFrame;
use crate::log::{GpsFix, RefSample};
use crate::trajectory::StateRow;

/// Distance from the first reference sample that fixes the frame's x-axis, m.
pub const FRAME_MIN_DISPLACEMENT_M: f64 = 3.0;
/// Shortest chord that defines the direction of travel at an epoch, m.
pub const TRAVEL_MIN_CHORD_M: f64 = 1.0;
/// Largest half-width of the chord window, samples.
pub const TRAVEL_WINDOW: usize = 50;
/// Step of the coarse scan of the time offset, s.
const OFFSET_COARSE_STEP_S: f64 = 0.02;
/// Tolerance of the golden-section search of the time offset, s.
const OFFSET_TOL_S: f64 = 1e-5;
/// The reference's speed above which the side-slip error is scored, m/s.
pub const BETA_MIN_SPEED_M_S: f64 = 3.0;
/// A trajectory is not interpolated across a step longer than this many of
/// its median sample periods (see the module doc's **Gaps**).
pub const GAP_PERIODS: f64 = 3.0;

/// The longest step of `traj` that is interpolated across, s:
/// [`GAP_PERIODS`] × its median sample period; `None` (no limit) for fewer
/// than two points.
pub fn track_max_gap(traj: &[TrackPoint]) -> Option<f64> {
    max_gap_of(traj)
}

/// [`track_max_gap`] of any [`Track`]: the steps between its times taken
/// straight from them (what [`crate::io::checks::median_period`] takes of
/// the times), without a copy of the times beside them.
fn max_gap_of<T: Track + ?Sized>(traj: &T) -> Option<f64> {
    // The median step counted per distinct step (a sorted trajectory's
    // steps are few distinct values), not a list of every step.
    let mut stamps = crate::stats::StampStats::default();
    for i in 0..traj.len() {
        stamps.push(traj.t(i));
    }
    stamps.median_period().map(|m| GAP_PERIODS * m)
}

/// One point of a trajectory to score (an estimate row, a GPS fix, a
/// reference sample), with what it carries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackPoint {
    /// Time, s.
    pub t: f64,
    /// WGS-84 latitude, degrees.
    pub lat: f64,
    /// WGS-84 longitude, degrees.
    pub lon: f64,
    /// Horizontal position covariance in East-North: `[σ_ee, σ_en, σ_nn]`, m².
    pub cov_en: Option<[f64; 3]>,
    /// Body-frame longitudinal velocity, m/s.
    pub vx: Option<f64>,
    /// Body-frame lateral velocity, m/s.
    pub vy: Option<f64>,
    /// Yaw rate, rad/s.
    pub yaw_rate: Option<f64>,
    /// Heading, degrees, ENU, counter-clockwise from east.
    pub yaw: Option<f64>,
}

impl TrackPoint {
    /// A point with a position only.
    pub fn at(t: f64, lat: f64, lon: f64) -> Self {
        TrackPoint {
            t,
            lat,
            lon,
            cov_en: None,
            vx: None,
            vy: None,
            yaw_rate: None,
            yaw: None,
        }
    }

    /// Points from estimator rows. `heading0` is the initial heading of the
    /// rows' Local frame (rad, ENU, counter-clockwise from east), used to
    /// rotate `sd_x`, `sd_y` into East-North; `None` fits it from the rows'
    /// `x, y` against their `lat, lon` ([`estimate_frame_heading`]). A row
    /// carries a covariance when `sd_x > 0` and `sd_y > 0`.
    pub fn from_estimates(rows: &[StateRow], heading0: Option<f64>) -> Vec<TrackPoint> {
        let h = heading0
            .or_else(|| estimate_frame_heading(rows))
            .unwrap_or(0.0);
        let sin_cos = h.sin_cos();
        rows.iter().map(|r| track::row_point(r, sin_cos)).collect()
    }

    /// Points from GPS fixes; `hacc` (1-σ, m) is taken as the σ of each
    /// horizontal axis: P = hacc²·I.
    pub fn from_gps(fixes: &[GpsFix]) -> Vec<TrackPoint> {
        fixes
            .iter()
            .map(|f| TrackPoint {
                cov_en: f.hacc.filter(|h| *h > 0.0).map(|h| [h * h, 0.0, h * h]),
                ..TrackPoint::at(f.t, f.lat, f.lon)
            })
            .collect()
    }

    /// Points from reference samples (to score one reference against another).
    pub fn from_reference(refs: &[RefSample]) -> Vec<TrackPoint> {
        refs.iter()
            .map(|r| TrackPoint {
                vx: r.vx,
                vy: r.vy,
                yaw_rate: r.yaw_rate,
                yaw: r.yaw,
                ..TrackPoint::at(r.t, r.lat, r.lon)
            })
            .collect()
    }
}

/// The initial heading (rad, ENU, counter-clockwise from east) of the Local
/// frame the rows' `x, y` are in, fitted from their `lat, lon`: the rotation
/// that best maps the centred `(x, y)` onto the centred East-North positions
/// (least squares). `None` when the rows do not move (spread under 1 m).
pub fn estimate_frame_heading(rows: &[StateRow]) -> Option<f64> {
    let first = rows.first()?;
    let frame = LocalFrame::new(first.lat, first.lon, 0.0, 0.0);
    let en: Vec<(f64, f64)> = rows.iter().map(|r| frame.to_local(r.lat, r.lon)).collect();
    let n = rows.len() as f64;
    let (mx, my) = rows
        .iter()
        .fold((0.0, 0.0), |(a, b), r| (a + r.x / n, b + r.y / n));
    let (me, mn) = en
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p.0 / n, b + p.1 / n));
    let (mut dot, mut cross, mut spread) = (0.0, 0.0, 0.0);
    for (r, p) in rows.iter().zip(&en) {
        let (x, y) = (r.x - mx, r.y - my);
        let (e, nn) = (p.0 - me, p.1 - mn);
        dot += x * e + y * nn;
        cross += x * nn - y * e;
        spread += x * x + y * y;
    }
    (spread / n >= 1.0).then(|| cross.atan2(dot))
}

/// What to compute and how.
#[derive(Debug, Clone, PartialEq)]
pub struct CepOptions {
    /// Also report `rms_vx` (m/s).
    pub vx: bool,
    /// Also report `rms_vy` (m/s).
    pub vy: bool,
    /// Also report `rms_yaw_rate` (rad/s).
    pub yaw_rate: bool,
    /// Also report `rms_yaw_deg` (heading, degrees).
    pub yaw: bool,
    /// Also report `rms_beta_deg` (side-slip, degrees, above 3 m/s).
    pub beta: bool,
    /// Search the time shift of the trajectory that minimises the position RMS.
    pub estimate_offset: bool,
    /// Half-width of that search, s (default 1 s).
    pub offset_range_s: f64,
    /// Fixed time shift added to the trajectory's stamps when not estimated, s.
    pub time_offset_s: f64,
    /// Drop reference epochs that fall in a gap of the trajectory longer than
    /// this, s (`None`: [`track_max_gap`], 3 of the trajectory's median periods).
    pub max_gap_s: Option<f64>,
}

impl Default for CepOptions {
    fn default() -> Self {
        CepOptions {
            vx: false,
            vy: false,
            yaw_rate: false,
            yaw: false,
            beta: false,
            estimate_offset: false,
            offset_range_s: 1.0,
            time_offset_s: 0.0,
            max_gap_s: None,
        }
    }
}

/// The object of SPEC section 5 (`cep --json`, `summary.json`'s `"cep"`).
/// Lengths in metres; `rms_vx`, `rms_vy` in m/s, `rms_yaw_rate` in rad/s.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Accuracy {
    /// Number of epochs scored.
    pub n: usize,
    /// Eq. 2.37: 0.62·min(σx, σy) + 0.56·max(σx, σy), m.
    pub cep_m: f64,
    /// Median horizontal error, m.
    pub cep50_m: f64,
    /// 95th percentile of the horizontal error, m.
    pub cep95_m: f64,
    /// DRMS, m.
    pub rms_m: f64,
    /// 2 × DRMS, m.
    pub drms2_m: f64,
    /// Largest horizontal error, m.
    pub max_m: f64,
    /// Eq. 2.36 about the reference, x axis, m.
    pub sigma_x_m: f64,
    /// Eq. 2.36 about the reference, y axis, m.
    pub sigma_y_m: f64,
    /// Mean error (bias) along x, m.
    pub mean_x_m: f64,
    /// Mean error (bias) along y, m.
    pub mean_y_m: f64,
    /// RMS of the error along the reference's direction of travel, m.
    pub along_rms_m: f64,
    /// RMS of the error across it, m.
    pub cross_rms_m: f64,
    /// Mean eᵀP⁻¹e (about 2 for a consistent filter); null without covariances.
    pub nees_mean: Option<f64>,
    /// Time shift applied to the trajectory, s.
    pub time_offset_s: f64,
    /// RMS vx error, m/s (present when asked; null when no epoch has both).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rms_vx: Option<Option<f64>>,
    /// RMS vy error, m/s (present when asked).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rms_vy: Option<Option<f64>>,
    /// RMS yaw-rate error, rad/s (present when asked).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rms_yaw_rate: Option<Option<f64>>,
    /// RMS heading error, degrees (present when asked).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rms_yaw_deg: Option<Option<f64>>,
    /// RMS side-slip error above 3 m/s, degrees (present when asked).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rms_beta_deg: Option<Option<f64>>,
}

/// The error at one scored epoch, in the reference's Local frame (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EpochError {
    /// Reference time, s.
    pub t: f64,
    /// Error along the frame's x axis, m.
    pub ex: f64,
    /// Error along the frame's y axis, m.
    pub ey: f64,
    /// Horizontal error |e|, m.
    pub h: f64,
    /// Error along the reference's direction of travel, m.
    pub along: f64,
    /// Error across it (+ = left of the reference), m.
    pub cross: f64,
    /// The reference's position in the frame, m.
    pub ref_x: f64,
    /// See `ref_x`.
    pub ref_y: f64,
    /// eᵀP⁻¹e where the trajectory has a covariance.
    pub nees: Option<f64>,
}

/// Everything [`evaluate`] found: the summary, the per-epoch errors (for the
/// figures) and the frame they are in.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    pub accuracy: Accuracy,
    /// One entry per scored reference epoch, in time order.
    pub errors: Vec<EpochError>,
    /// The reference's Local frame.
    pub frame: LocalFrame,
}

/// The reference's Local frame (see the module doc); `None` for an empty reference.
pub fn reference_frame(reference: &[RefSample]) -> Option<LocalFrame> {
    let r0 = reference.first()?;
    let east = LocalFrame::new(r0.lat, r0.lon, r0.alt.unwrap_or(0.0), 0.0);
    let moved = reference.iter().find_map(|r| {
        let (e, n) = east.to_local(r.lat, r.lon);
        (e.hypot(n) > FRAME_MIN_DISPLACEMENT_M).then(|| n.atan2(e))
    });
    let heading = moved.or_else(|| r0.yaw.map(f64::to_radians)).unwrap_or(0.0);
    Some(east.with_heading(heading))
}

/// The trajectory in the reference's plane: times and East-North positions,
/// the positions computed once for a search of the time offset (which
/// interpolates the trajectory at every reference epoch for every offset it
/// tries) and otherwise where they are read (once per scored epoch, so no
/// log-length copy is held).
struct Prepared<'a, T: ?Sized> {
    traj: &'a T,
    enu: crate::geo::Enu,
    en: Option<(Vec<f64>, Vec<f64>)>,
}

impl<T: Track + ?Sized> Prepared<'_, T> {
    /// East, north of point `i` (of `point`, the same point), m.
    fn en(&self, i: usize, point: &TrackPoint) -> (f64, f64) {
        match &self.en {
            Some((e, n)) => (e[i], n[i]),
            None => {
                let [e, n, _] = self.enu.to_enu(point.lat, point.lon, self.enu.h0);
                (e, n)
            }
        }
    }
}

/// The reference in its own frame.
struct RefPrepared<'a> {
    refs: &'a [RefSample],
    frame: LocalFrame,
    /// Local x, y, m.
    x: Vec<f64>,
    y: Vec<f64>,
    /// Unit vector of the direction of travel in the Local frame.
    travel: Vec<(f64, f64)>,
}

fn check_sorted(what: &str, t: impl Iterator<Item = f64>) -> Result<()> {
    let mut prev = f64::NEG_INFINITY;
    for (i, t) in t.enumerate() {
        if !t.is_finite() || t < prev {
            return Err(Error::Other(format!(
                "{what}: sample {} has time {t} s after {prev} s (times must be finite and ascending)",
                i + 1
            )));
        }
        prev = t;
    }
    Ok(())
}

fn prepare_ref(reference: &[RefSample]) -> Result<RefPrepared<'_>> {
    let frame = reference_frame(reference)
        .ok_or_else(|| Error::Other("the reference has no samples".into()))?;
    let (x, y): (Vec<f64>, Vec<f64>) = reference
        .iter()
        .map(|r| frame.to_local(r.lat, r.lon))
        .unzip();
    let n = x.len();
    let mut travel = Vec::with_capacity(n);
    let mut last = (1.0, 0.0);
    for i in 0..n {
        for k in 1..=TRAVEL_WINDOW {
            let (a, b) = (i.saturating_sub(k), (i + k).min(n - 1));
            let (dx, dy) = (x[b] - x[a], y[b] - y[a]);
            let len = dx.hypot(dy);
            if len >= TRAVEL_MIN_CHORD_M {
                last = (dx / len, dy / len);
                break;
            }
            if a == 0 && b == n - 1 {
                break;
            }
        }
        travel.push(last);
    }
    Ok(RefPrepared {
        refs: reference,
        frame,
        x,
        y,
        travel,
    })
}

fn prepare_traj<'a, T: Track + ?Sized>(
    traj: &'a T,
    frame: &LocalFrame,
    precompute: bool,
) -> Prepared<'a, T> {
    let en = precompute.then(|| {
        (0..traj.len())
            .map(|i| {
                let p = traj.point(i);
                let [e, n, _] = frame.enu.to_enu(p.lat, p.lon, frame.enu.h0);
                (e, n)
            })
            .unzip()
    });
    Prepared {
        traj,
        enu: frame.enu,
        en,
    }
}

/// The trajectory interpolated at one time.
struct Interp {
    e: f64,
    n: f64,
    cov: Option<[f64; 3]>,
    vx: Option<f64>,
    vy: Option<f64>,
    yaw_rate: Option<f64>,
    /// Degrees.
    yaw: Option<f64>,
}

fn lerp_opt(a: Option<f64>, b: Option<f64>, w: f64) -> Option<f64> {
    Some(a? + w * (b? - a?))
}

/// How far outside the trajectory's span a time still counts as on its
/// end, as a fraction of the span: two readers of one file that round a
/// time differently (1 ulp) must not lose the last epoch to "extrapolation".
const END_TOLERANCE: f64 = 1e-9;

/// An angle difference in degrees wrapped to (−180°, 180°].
pub fn wrap_deg(d: f64) -> f64 {
    let w = d.rem_euclid(360.0);
    if w > 180.0 {
        w - 360.0
    } else {
        w
    }
}

/// Interpolation of an angle in degrees along the shorter arc.
fn lerp_deg(a: Option<f64>, b: Option<f64>, w: f64) -> Option<f64> {
    Some(a? + w * wrap_deg(b? - a?))
}

/// Linear interpolation of the trajectory at time `s` (its own clock);
/// `None` outside its span (beyond [`END_TOLERANCE`] of it) or inside a gap
/// longer than `max_gap`.
fn interpolate<T: Track + ?Sized>(p: &Prepared<T>, s: f64, max_gap: Option<f64>) -> Option<Interp> {
    let tr = p.traj;
    if tr.is_empty() {
        return None;
    }
    let (first_t, last_t) = (tr.t(0), tr.t(tr.len() - 1));
    let tol = END_TOLERANCE * (last_t - first_t);
    if s < first_t - tol || s > last_t + tol {
        return None;
    }
    let s = s.clamp(first_t, last_t);
    let j = tr.first_after(s);
    if j == tr.len() {
        // s == last.t
        let k = tr.len() - 1;
        let last = tr.point(k);
        let (e, n) = p.en(k, &last);
        return Some(Interp {
            e,
            n,
            cov: last.cov_en,
            vx: last.vx,
            vy: last.vy,
            yaw_rate: last.yaw_rate,
            yaw: last.yaw,
        });
    }
    // tr[j-1].t <= s < tr[j].t, and j >= 1 since s >= first.t.
    let a = tr.point(j - 1);
    let (ea, na) = p.en(j - 1, &a);
    if s == a.t {
        // On a sample: no interpolation, whatever the gap after it.
        return Some(Interp {
            e: ea,
            n: na,
            cov: a.cov_en,
            vx: a.vx,
            vy: a.vy,
            yaw_rate: a.yaw_rate,
            yaw: a.yaw,
        });
    }
    let dt = tr.t(j) - a.t;
    if max_gap.is_some_and(|g| dt > g) {
        return None;
    }
    let b = tr.point(j);
    let (eb, nb) = p.en(j, &b);
    let w = (s - a.t) / dt;
    let cov = match (a.cov_en, b.cov_en) {
        (Some(ca), Some(cb)) => Some([
            ca[0] + w * (cb[0] - ca[0]),
            ca[1] + w * (cb[1] - ca[1]),
            ca[2] + w * (cb[2] - ca[2]),
        ]),
        _ => None,
    };
    Some(Interp {
        e: ea + w * (eb - ea),
        n: na + w * (nb - na),
        cov,
        vx: lerp_opt(a.vx, b.vx, w),
        vy: lerp_opt(a.vy, b.vy, w),
        yaw_rate: lerp_opt(a.yaw_rate, b.yaw_rate, w),
        yaw: lerp_deg(a.yaw, b.yaw, w),
    })
}

/// Position RMS at one time shift (∞ when no epoch overlaps).
fn rms_at<T: Track + ?Sized>(
    p: &Prepared<T>,
    r: &RefPrepared,
    delta: f64,
    max_gap: Option<f64>,
) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for (i, rs) in r.refs.iter().enumerate() {
        if let Some(q) = interpolate(p, rs.t - delta, max_gap) {
            let (x, y) = r.frame.enu_to_local(q.e, q.n);
            sum += (x - r.x[i]).powi(2) + (y - r.y[i]).powi(2);
            n += 1;
        }
    }
    if n == 0 {
        f64::INFINITY
    } else {
        (sum / n as f64).sqrt()
    }
}

/// The time shift in ±`range` that minimises the position RMS.
fn best_offset<T: Track + ?Sized>(
    p: &Prepared<T>,
    r: &RefPrepared,
    range: f64,
    max_gap: Option<f64>,
) -> Option<f64> {
    let steps = (range / OFFSET_COARSE_STEP_S).ceil().max(1.0) as i64;
    let step = range / steps as f64;
    let f = |d: f64| rms_at(p, r, d, max_gap);
    let mut best: Option<(f64, f64)> = None;
    for k in -steps..=steps {
        let d = k as f64 * step;
        let v = f(d);
        if v.is_finite() && best.is_none_or(|(_, bv)| v < bv) {
            best = Some((d, v));
        }
    }
    let (d0, v0) = best?;
    // Golden-section search on [d0 − step, d0 + step] ∩ [−range, range].
    let (mut a, mut b) = ((d0 - step).max(-range), (d0 + step).min(range));
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    while b - a > OFFSET_TOL_S {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d);
        }
    }
    let m = 0.5 * (a + b);
    let vm = f(m);
    Some(if vm <= v0 { m } else { d0 })
}

/// Percentile `p` ∈ [0, 1] of sorted values, linear between order statistics.
pub fn percentile_sorted(sorted: &[f64], p: f64) -> f64 {
    match sorted.len() {
        0 => f64::NAN,
        1 => sorted[0],
        n => {
            let h = p.clamp(0.0, 1.0) * (n - 1) as f64;
            let lo = h.floor() as usize;
            let hi = (lo + 1).min(n - 1);
            sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
        }
    }
}

/// Eq. 2.37 with the smaller σ on 0.62 (see the module doc), m.
pub fn cep_eq237(sigma_x: f64, sigma_y: f64) -> f64 {
    0.62 * sigma_x.min(sigma_y) + 0.56 * sigma_x.max(sigma_y)
}

/// The error of a trajectory and a reference that share no epoch: both
/// time spans, and what to do when the two are on different clocks.
fn no_overlap_message<T: Track + ?Sized>(traj: &T, reference: &[RefSample], delta: f64) -> String {
    let (t0, t1) = (traj.t(0), traj.t(traj.len() - 1));
    let (r0, r1) = (reference[0].t, reference[reference.len() - 1].t);
    let shift = if delta != 0.0 {
        format!(" (shifted by {delta} s)")
    } else {
        String::new()
    };
    format!(
        "no reference epoch inside the trajectory's time span: the trajectory spans \
         {t0:.3} s to {t1:.3} s{shift}, the reference {r0:.3} s to {r1:.3} s; if the reference \
         is on another clock (e.g. time of day), add --truth-time-offset S (S = {:.3} s would \
         align the two starts); else it is another drive's reference",
        t0 - r0
    )
}

/// Scores `traj` against `reference` (both in ascending time) as SPEC
/// section 5 defines it; see the module doc for every definition.
///
/// Fails when either input is empty or not in time order, or when no
/// reference epoch falls inside the trajectory's time span.
/// Why a track without latitude and longitude is not scored.
pub const NO_LAT_LON: &str = "the track has no lat/lon (a log fused without GPS and without a \
     reference: dead reckoning in the Local frame only, x and y in metres from its start); \
     nothing to compare with a reference: fuse it again with --truth, which anchors the start \
     to the reference's first point";

pub fn evaluate(
    traj: &[TrackPoint],
    reference: &[RefSample],
    opts: &CepOptions,
) -> Result<Evaluation> {
    evaluate_track(traj, reference, opts)
}

/// [`evaluate`] of any [`Track`] (the same numbers for the same points):
/// estimator rows are scored through [`RowTrack`] without a copy of them.
pub fn evaluate_track<T: Track + ?Sized>(
    traj: &T,
    reference: &[RefSample],
    opts: &CepOptions,
) -> Result<Evaluation> {
    evaluate_keeping(traj, reference, opts, true)
}

/// [`evaluate_track`]'s accuracy alone (the same numbers), without the
/// list of per-epoch errors: for a caller that reports the summary only.
pub fn accuracy_of_track<T: Track + ?Sized>(
    traj: &T,
    reference: &[RefSample],
    opts: &CepOptions,
) -> Result<Accuracy> {
    evaluate_keeping(traj, reference, opts, false).map(|e| e.accuracy)
}

/// [`evaluate_track`], the per-epoch errors kept when `keep_errors`
/// (else [`Evaluation::errors`] is empty).
fn evaluate_keeping<T: Track + ?Sized>(
    traj: &T,
    reference: &[RefSample],
    opts: &CepOptions,
    keep_errors: bool,
) -> Result<Evaluation> {
    if traj.is_empty() {
        return Err(Error::Other("the trajectory has no samples".into()));
    }
    if !(0..traj.len()).any(|i| {
        let p = traj.point(i);
        p.lat.is_finite() && p.lon.is_finite()
    }) {
        return Err(Error::Other(NO_LAT_LON.into()));
    }
    check_sorted("trajectory", (0..traj.len()).map(|i| traj.t(i)))?;
    check_sorted("reference", reference.iter().map(|r| r.t))?;
    // The gap limit first: its steps are freed before the reference's
    // arrays are made.
    let max_gap = opts.max_gap_s.or_else(|| max_gap_of(traj));
    let r = prepare_ref(reference)?;
    let p = prepare_traj(traj, &r.frame, opts.estimate_offset);
    let delta = if opts.estimate_offset {
        best_offset(&p, &r, opts.offset_range_s.abs(), max_gap).ok_or_else(|| {
            Error::Other(format!(
                "no reference epoch within ±{} s of the trajectory's time span",
                opts.offset_range_s
            ))
        })?
    } else {
        opts.time_offset_s
    };

    let (s, c) = r.frame.heading0_sin_cos();
    let mut errors = Vec::new();
    let mut tally = tally::Tally::new(reference.len());
    for (i, rs) in reference.iter().enumerate() {
        let Some(q) = interpolate(&p, rs.t - delta, max_gap) else {
            continue;
        };
        let (x, y) = r.frame.enu_to_local(q.e, q.n);
        let (ex, ey) = (x - r.x[i], y - r.y[i]);
        let (ux, uy) = r.travel[i];
        let nees = q.cov.and_then(|[a, b, d]| {
            // P_local = R P_en Rᵀ, R = ENU → Local = [[c, s], [−s, c]].
            let pxx = c * c * a + 2.0 * s * c * b + s * s * d;
            let pxy = -s * c * a + (c * c - s * s) * b + s * c * d;
            let pyy = s * s * a - 2.0 * s * c * b + c * c * d;
            let det = pxx * pyy - pxy * pxy;
            (det > 0.0 && det.is_finite())
                .then(|| (pyy * ex * ex - 2.0 * pxy * ex * ey + pxx * ey * ey) / det)
        });
        let e = EpochError {
            t: rs.t,
            ex,
            ey,
            h: ex.hypot(ey),
            along: ex * ux + ey * uy,
            cross: -ex * uy + ey * ux,
            ref_x: r.x[i],
            ref_y: r.y[i],
            nees,
        };
        let diff = |a: Option<f64>, b: Option<f64>| Some(a? - b?);
        let beta = match (q.vx, q.vy, rs.vx, rs.vy) {
            (Some(vx), Some(vy), Some(rvx), Some(rvy)) if rvx.hypot(rvy) > BETA_MIN_SPEED_M_S => {
                Some(wrap_deg((vy.atan2(vx) - rvy.atan2(rvx)).to_degrees()))
            }
            _ => None,
        };
        let d = [
            diff(q.vx, rs.vx),
            diff(q.vy, rs.vy),
            diff(q.yaw_rate, rs.yaw_rate),
            diff(q.yaw, rs.yaw).map(wrap_deg),
            beta,
        ];
        tally.push(&e, d);
        if keep_errors {
            errors.push(e);
        }
    }
    if tally.is_empty() {
        return Err(Error::Other(no_overlap_message(traj, reference, delta)));
    }
    let accuracy = tally.accuracy(opts, delta);
    Ok(Evaluation {
        accuracy,
        errors,
        frame: r.frame,
    })
}

/// The raw GPS fixes `gps` scored against `reference`: the one definition
/// behind `summary.json`'s `cep_raw_gps`, the report's raw-GPS column and the
/// figures' raw-GPS numbers ([`evaluate`] with the default options: at the
/// reference's epochs, never across an outage of the fixes).
pub fn evaluate_raw_gps(gps: &[GpsFix], reference: &[RefSample]) -> Result<Evaluation> {
    evaluate(
        &TrackPoint::from_gps(gps),
        reference,
        &CepOptions::default(),
    )
}

/// [`evaluate_raw_gps`]'s accuracy alone (the same numbers), without the
/// list of per-epoch errors: for a caller that reports the summary only.
pub fn accuracy_of_raw_gps(gps: &[GpsFix], reference: &[RefSample]) -> Result<Accuracy> {
    let fixes = TrackPoint::from_gps(gps);
    accuracy_of_track(fixes.as_slice(), reference, &CepOptions::default())
}

/// [`evaluate`] for estimator rows: `frame` is the Local frame their `x, y`
/// and `sd_x, sd_y` are in (`None`: its heading is fitted from the rows).
pub fn evaluate_estimates(
    rows: &[StateRow],
    frame: Option<&LocalFrame>,
    reference: &[RefSample],
    opts: &CepOptions,
) -> Result<Evaluation> {
    evaluate_track(
        &RowTrack::new(rows, frame.map(|f| f.heading0())),
        reference,
        opts,
    )
}

#[cfg(test)]
mod tests;
