//! GPS latency from the log itself.
//!
//! A fix stamped t describes the position at t − L. Dead reckoning (the
//! dynamics block's vx, vy and ψ, integrated; from a pass that does not use
//! the GPS course) gives the shape of the track independently of the fixes;
//! the latency is the time shift that best aligns the fixes with it.
//!
//! Within windows of `WINDOW_S` (short enough for dead reckoning not to
//! drift), the residual of each fix against dead reckoning is modelled as
//!   r_i = p_gps,i − p_dr(t_i − L₀)
//!       ≈ b_w + θ_w J (p_dr,i − p̄_w) + s_w (p_dr,i − p̄_w) − ΔL · v_dr,i,
//! with b_w a constant 2-D offset per window (GPS bias, dead-reckoning start
//! point), θ_w a small rotation per window (heading error of dead
//! reckoning; J the 90° rotation), s_w a small scale per window (the error
//! of the dead reckoning's speed scale: the pass's wheel scale is held at
//! its prior when the fixes carry no speed, and a 1 % error is 6 m over a
//! window at 20 m/s, far more than the latency's signature; with a GPS
//! speed it still took the RAV4 log's fit from 0.067 s to 0.076 s and its
//! track from 0.520 m to 0.481 m RMS) and v_dr the dead-reckoned velocity.
//! A steady acceleration on a straight leg stretches the track much as a
//! scale error does, so the latency is told by changes of speed and by
//! turns.
//! b_w, θ_w and s_w are eliminated window by window (centering, then a Schur
//! complement), ΔL follows in closed form by least squares pooled over the
//! windows; L₀ is updated and the fit repeated until it settles. The least
//! squares are generalised: every column of a window is whitened by the
//! innovations of a scalar KF over the GPS error model of the navigation KF
//! (Gauss–Markov bias, eq. 2.35, plus white noise; [`GpsNoise`]). A bias
//! that wanders over tens of seconds looks much like the latency's
//! signature (−ΔL·v varies on the same time scale), and ordinary least
//! squares takes it for signal; whitening weights the fit towards the
//! fix-to-fix changes where the bias is small. 1/√(Σ whitened ΔL-column²)
//! is the estimate's standard error under that model; the reported one is
//! the largest over the model with its correlation time τ, τ/2 and τ/4
//! (the least known part of a receiver's error: the estimate keeps the
//! model's weights, its variance is taken under the shorter τ too, since a
//! bias that wanders faster than modelled looks more like the latency's
//! signature and GLS alone then claims too much). Both a
//! changing speed (acceleration) and a changing direction (turns) make the
//! shift visible; neither a constant offset nor a heading error can
//! masquerade as one. Fixes whose residual is more than 4 robust standard
//! deviations off are left out (outliers). None is returned when the log
//! carries too little motion to tell.
//!
//! With `gps.latency_from_speed`, the fixes' speed over ground joins the
//! fit ([`speed_evidence`]): s_gps,i − |v_dr(t_i − L₀)| ≈ k_w·|v_dr| −
//! ΔL·a_i, with a_i the along-track acceleration and a wheel-scale error
//! k_w per window. A 2 m/s² change of speed against 0.05 m/s of speed
//! noise dates a fix to 0.025 s, where its position (2 m of noise) needs
//! many fixes and turns to reach 0.05 s: on the simulated manoeuvres the
//! error falls from 0.026–0.035 s to 0.002–0.005 s (mean). It is off by
//! default because it assumes the speed is as late as the position, and a
//! receiver's Doppler speed need not be: on the bundled RAV4 log the speed
//! alone says 0.17 ± 0.004 s, the positions 0.08 ± 0.06 s, and the
//! reference is matched best at 0.083 s.
use nalgebra::{Matrix4, Matrix5, Vector4, Vector5};

use crate::estimator::dynamics::DynState;
use crate::estimator::preprocess::GpsIn;

/// One fix in a window: (index, residual, dead-reckoned position, dead-reckoned velocity).
type FixRow = (usize, [f64; 2], [f64; 2], [f64; 2]);

/// One window's fit: (window index, M_uu⁻¹, r_u, M_uL) of its normal
/// equations in the nuisance parameters u = [b_e, b_n, θ, s] and ΔL.
type WindowFit = (usize, Matrix4<f64>, Vector4<f64>, Vector4<f64>);

/// Window length, s.
pub const WINDOW_S: f64 = 30.0;

/// 1-σ of the prior on the latency, s, centred on 0: receivers stamp their
/// fixes 0–0.2 s late. It joins the normal equations as one more
/// observation of L, so a log that tells the latency well (the RAV4's
/// u-blox) is barely moved, and one that tells it poorly (0.5 Hz
/// fixes: ± 0.36 s) is not shifted by its noise (an error of 0.1 s is 2 m
/// along track at 20 m/s). The reported σ is the posterior's.
pub const LATENCY_PRIOR_SD_S: f64 = 0.2;

/// Fixes with their times moved to t − latency.
pub fn shift(gps: &[GpsIn], latency: f64) -> Vec<GpsIn> {
    gps.iter()
        .map(|g| GpsIn {
            t: g.t - latency,
            ..*g
        })
        .collect()
}

/// One state of the dead-reckoned track: its time, s; the ENU position
/// (e, n, m; starting at (0, 0)) and velocity (v_e, v_n, m/s); and the
/// along-track acceleration d|v|/dt, m/s², by central differences over
/// about ±0.1 s.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DrPoint {
    pub t: f64,
    pub e: f64,
    pub n: f64,
    pub ve: f64,
    pub vn: f64,
    pub acc: f64,
}

impl crate::spill::SpillRecord for DrPoint {
    const LEN: usize = 6;
    fn store(&self, out: &mut [f64]) {
        out.copy_from_slice(&[self.t, self.e, self.n, self.ve, self.vn, self.acc]);
    }
    fn load(v: &[f64]) -> Self {
        DrPoint {
            t: v[0],
            e: v[1],
            n: v[2],
            ve: v[3],
            vn: v[4],
            acc: v[5],
        }
    }
}

/// What the fit reads of a pass's states: the dead-reckoned track at the
/// state times ([`DrPoint`]), held, or on a long log in a temporary file
/// that each iteration of the fit reads in time order. Built once for
/// every fit of a pass ([`estimate_on`]).
#[derive(Debug, Clone)]
pub struct DeadReckoning(Track);

#[derive(Debug, Clone)]
enum Track {
    Held(Vec<DrPoint>),
    Spilled(crate::spill::Spilled<DrPoint>),
}

impl Default for DeadReckoning {
    fn default() -> Self {
        DeadReckoning(Track::Held(Vec::new()))
    }
}

/// States dead-reckoned between two releases of their memory
/// ([`DeadReckoning::of_owned`]).
const RELEASE_BLOCK: usize = 1 << 16;

impl DeadReckoning {
    /// The dead reckoning of `states` (time-ordered).
    pub fn of(states: &[DynState]) -> Self {
        Self::held(states.iter().copied(), states.len())
    }

    /// [`DeadReckoning::of`], the states freed as they are integrated
    /// (every [`RELEASE_BLOCK`]), so that a long log's states and its track
    /// are not both held whole: the same numbers, bit for bit.
    pub fn of_owned(mut states: Vec<DynState>) -> Self {
        let n = states.len();
        states.reverse();
        let popped = std::iter::from_fn(move || {
            let s = states.pop()?;
            if states.len() % RELEASE_BLOCK == 0 {
                states.shrink_to_fit();
            }
            Some(s)
        });
        Self::held(popped, n)
    }

    /// [`DeadReckoning::of`] of states spilled by a backward pass, read in
    /// time order a block at a time, written to a temporary file as it is
    /// made: the same numbers, bit for bit, with neither held whole. The
    /// error: a file that could not be read or written.
    pub fn of_spilled(states: &crate::spill::Spilled<DynState>) -> crate::error::Result<Self> {
        let len = <DrPoint as crate::spill::SpillRecord>::LEN;
        let mut w = crate::spill::SpillWriter::new(len, states.len())?;
        states.read_in_time_order(|each| integrate(each, |p| w.push(&p)))?;
        let file = w.finish()?.into_file();
        Ok(DeadReckoning(Track::Spilled(
            crate::spill::Spilled::in_order(file),
        )))
    }

    fn held(states: impl Iterator<Item = DynState>, n: usize) -> Self {
        let mut v = Vec::with_capacity(n);
        integrate(states, |p| v.push(p));
        DeadReckoning(Track::Held(v))
    }

    /// States in the track.
    pub fn len(&self) -> usize {
        match &self.0 {
            Track::Held(v) => v.len(),
            Track::Spilled(s) => s.len(),
        }
    }

    /// Whether the track is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The track read at nondecreasing times ([`Scan::at`]).
    fn scan(&self) -> Scan<'_> {
        let mut cursor = match &self.0 {
            Track::Held(v) => crate::spill::Cursor::held(v),
            Track::Spilled(s) => crate::spill::Cursor::in_time_order(s),
        };
        let prev = cursor.take();
        Scan { cursor, prev }
    }
}

/// Trapezoidal integration of the ENU velocity of `states` (in time
/// order), each point handed to `out` in time order once its along-track
/// acceleration is known.
fn integrate(states: impl Iterator<Item = DynState>, out: impl FnMut(DrPoint)) {
    let mut acc = Acceleration::new(out);
    let (mut e, mut nn) = (0.0, 0.0);
    let mut prev: Option<DynState> = None;
    for s in states {
        let (sp, cp) = s.psi.sin_cos();
        let (ve, vn) = (cp * s.vx - sp * s.vy, sp * s.vx + cp * s.vy);
        if let Some(a) = prev {
            let (sa, ca) = a.psi.sin_cos();
            let (ae, an) = (ca * a.vx - sa * a.vy, sa * a.vx + ca * a.vy);
            let dt = s.t - a.t;
            e += 0.5 * (ae + ve) * dt;
            nn += 0.5 * (an + vn) * dt;
        }
        acc.push(DrPoint {
            t: s.t,
            e,
            n: nn,
            ve,
            vn,
            acc: 0.0,
        });
        prev = Some(s);
    }
    acc.finish();
}

/// Half-width of the along-track acceleration's central difference, s.
const ACC_HALF_WINDOW_S: f64 = 0.1;

/// The along-track acceleration of points that come in time order: point
/// k's is (|v|_hi − |v|_lo) / (t_hi − t_lo) over the first point lo no
/// more than [`ACC_HALF_WINDOW_S`] before it and the last point hi no more
/// than that after it (0 when they coincide), so a point is handed on once
/// a point more than that after it has come, or at the end; the points
/// from lo on wait in a window of about ±0.1 s.
struct Acceleration<F: FnMut(DrPoint)> {
    /// Points from `lo` on, with their speed |v|, m/s.
    window: std::collections::VecDeque<(DrPoint, f64)>,
    /// Index of `window[0]` among all points.
    base: usize,
    /// The next point to hand on, and the lo and hi of the last handed on.
    k: usize,
    lo: usize,
    hi: usize,
    out: F,
}

impl<F: FnMut(DrPoint)> Acceleration<F> {
    fn new(out: F) -> Self {
        Acceleration {
            window: std::collections::VecDeque::new(),
            base: 0,
            k: 0,
            lo: 0,
            hi: 0,
            out,
        }
    }

    fn t(&self, i: usize) -> f64 {
        self.window[i - self.base].0.t
    }

    fn push(&mut self, p: DrPoint) {
        self.window.push_back((p, p.ve.hypot(p.vn)));
        let newest = self.base + self.window.len() - 1;
        while self.k < newest && p.t - self.t(self.k) > ACC_HALF_WINDOW_S {
            self.hand_on(newest);
        }
    }

    /// Hands on point k, with the points before `end` known.
    fn hand_on(&mut self, end: usize) {
        let k = self.k;
        while self.lo < k && self.t(k) - self.t(self.lo) > ACC_HALF_WINDOW_S {
            self.lo += 1;
        }
        self.hi = self.hi.max(k);
        while self.hi + 1 < end && self.t(self.hi + 1) - self.t(k) <= ACC_HALF_WINDOW_S {
            self.hi += 1;
        }
        let (lo, hi) = (self.lo - self.base, self.hi - self.base);
        let dt = self.window[hi].0.t - self.window[lo].0.t;
        let mut p = self.window[k - self.base].0;
        p.acc = if hi > lo && dt > 0.0 {
            (self.window[hi].1 - self.window[lo].1) / dt
        } else {
            0.0
        };
        (self.out)(p);
        self.k += 1;
        while self.base < self.lo {
            self.window.pop_front();
            self.base += 1;
        }
    }

    fn finish(mut self) {
        let end = self.base + self.window.len();
        while self.k < end {
            self.hand_on(end);
        }
    }
}

/// The dead-reckoned track read at nondecreasing times, in one pass.
struct Scan<'a> {
    cursor: crate::spill::Cursor<'a, DrPoint>,
    /// The last point at or before the last time asked for.
    prev: Option<DrPoint>,
}

impl Scan<'_> {
    /// The track at time t (no earlier than the last asked for), linearly
    /// interpolated between the points around it: [e, n, v_e, v_n] and
    /// the along-track acceleration of the point after t; None before the
    /// first point's time and from the last point's on.
    fn at(&mut self, t: f64) -> Option<([f64; 4], f64)> {
        while self.cursor.peek().is_some_and(|p| p.t <= t) {
            self.prev = self.cursor.take();
        }
        let (p0, p1) = (self.prev?, *self.cursor.peek()?);
        if p0.t > t {
            return None;
        }
        let a = if p1.t > p0.t {
            (t - p0.t) / (p1.t - p0.t)
        } else {
            0.0
        };
        let lerp = |x0: f64, x1: f64| x0 + a * (x1 - x0);
        let d = [
            lerp(p0.e, p1.e),
            lerp(p0.n, p1.n),
            lerp(p0.ve, p1.ve),
            lerp(p0.vn, p1.vn),
        ];
        Some((d, p1.acc))
    }

    /// A read error of the track's file, which ended it early.
    fn failed(&mut self) -> Option<crate::error::Error> {
        self.cursor.failed()
    }
}

/// The GPS error model the fit weights the fixes with (generalised least
/// squares): per axis a Gauss–Markov part (eq. 2.35) plus a white part.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpsNoise {
    /// Stationary 1-σ of the Gauss–Markov part, m (0: white noise only).
    pub bias_sd_m: f64,
    /// Its correlation time, s.
    pub bias_tau_s: f64,
    /// 1-σ of the white part of a fix without `hacc`, m.
    pub white_sd_m: f64,
    /// Factor on a fix's `hacc` (`gps.hacc_scale`).
    pub hacc_scale: f64,
}

impl GpsNoise {
    /// The model the navigation KF uses for the same fixes.
    pub fn from_config(cfg: &crate::config::Config) -> Self {
        let sb = if cfg.nav.gps_bias {
            cfg.nav.gps_bias_sd_m
        } else {
            0.0
        };
        GpsNoise {
            bias_sd_m: sb,
            bias_tau_s: cfg.nav.gps_bias_tau_s,
            white_sd_m: cfg.gps.sigma_m,
            hacc_scale: cfg.gps.hacc_scale,
        }
    }

    /// Variance of the white part of a fix, m²: hacc (or the default σ) is
    /// the whole error, the Gauss–Markov part is not counted twice.
    fn white_var(&self, hacc: Option<f64>) -> f64 {
        let sd = hacc
            .map_or(self.white_sd_m, |h| h * self.hacc_scale)
            .max(0.01);
        (sd * sd - self.bias_sd_m.powi(2)).max(0.04 * sd * sd)
    }
}

/// Whitens the columns of one axis of a window under the GPS error model:
/// the innovations of a scalar KF over the Gauss–Markov + white noise
/// process, each over its own √S (the same linear map for every column, so
/// least squares on the output is generalised least squares on the input).
/// `cols[i]` are the K columns at fix i, `t` the fix times, `rw` the white
/// variances.
fn whiten<const K: usize>(cols: &mut [[f64; K]], t: &[f64], rw: &[f64], noise: &GpsNoise) {
    let mut g = [0.0; K];
    for (col, [phi, k, rs]) in cols.iter_mut().zip(whitening_gains(t, rw, noise)) {
        for j in 0..K {
            let pred = phi * g[j];
            let e = col[j] - pred;
            g[j] = pred + k * e;
            col[j] = e * rs;
        }
    }
}

/// Shortest Gauss–Markov correlation time the reported σ allows for, as a
/// fraction of the configured one: [`LatencyFit::sd_s`] is the largest
/// standard error over τ, τ/2 and τ/4.
pub const TAU_FRACTIONS: [f64; 3] = [1.0, 0.5, 0.25];

/// The scalar KF of [`whiten`] at each fix: (φ_i, K_i, 1/√S_i).
fn whitening_gains(t: &[f64], rw: &[f64], noise: &GpsNoise) -> Vec<[f64; 3]> {
    let sb2 = noise.bias_sd_m.powi(2);
    let mut p = sb2;
    (0..t.len())
        .map(|i| {
            let phi = if i == 0 {
                1.0
            } else if noise.bias_tau_s <= 0.0 {
                0.0
            } else {
                (-(t[i] - t[i - 1]).abs() / noise.bias_tau_s).exp()
            };
            if i > 0 {
                p = phi * phi * p + sb2 * (1.0 - phi * phi);
            }
            let s = p + rw[i];
            let k = p / s;
            p *= 1.0 - k;
            [phi, k, 1.0 / s.sqrt()]
        })
        .collect()
}

/// u = Lᵀ c̃ for the whitening map L of [`whiten`] (ỹ = L y): the weights
/// the GLS estimate puts on the raw residuals, Σ c̃ ỹ = Σ u y. L is the
/// innovation map of the scalar KF g_i = a_i g_(i−1) + K_i y_i with
/// a_i = (1 − K_i) φ_i and ỹ_i = (y_i − φ_i g_(i−1)) / √S_i, so its
/// transpose is the backward recursion λ_j = a_(j+1) λ_(j+1) −
/// φ_(j+1) c̃_(j+1) / √S_(j+1), u_j = c̃_j / √S_j + K_j λ_j.
fn gls_weights(c: &[f64], gains: &[[f64; 3]]) -> Vec<f64> {
    let n = c.len();
    let mut u = vec![0.0; n];
    let mut lambda = 0.0;
    for j in (0..n).rev() {
        if j + 1 < n {
            let [phi, k, rs] = gains[j + 1];
            lambda = (1.0 - k) * phi * lambda - phi * c[j + 1] * rs;
        }
        let [_, k, rs] = gains[j];
        u[j] = c[j] * rs + k * lambda;
    }
    u
}

/// uᵀ Σ u for the covariance Σ of `noise` at the fix times `t` (white
/// variances `rw`): Σ_i u_i² (σ_b² + rw_i) + 2 σ_b² Σ_(i>j) u_i u_j
/// e^(−(t_i − t_j)/τ), by a forward recursion over j.
fn quadratic_form(u: &[f64], t: &[f64], rw: &[f64], noise: &GpsNoise) -> f64 {
    let sb2 = noise.bias_sd_m.powi(2);
    let mut h = 0.0;
    let mut q = 0.0;
    for i in 0..u.len() {
        if i > 0 {
            let phi = if noise.bias_tau_s > 0.0 {
                (-(t[i] - t[i - 1]).abs() / noise.bias_tau_s).exp()
            } else {
                0.0
            };
            h = phi * (h + u[i - 1]);
        }
        q += u[i] * u[i] * (sb2 + rw[i]) + 2.0 * sb2 * u[i] * h;
    }
    q
}

/// Slowest fix (GPS and dead-reckoned speed), m/s, whose speed enters the
/// fit: below it the speed over ground is biased by its own noise (a
/// Rayleigh floor) and the along-track direction is ill-defined.
pub const SPEED_MIN_M_S: f64 = 3.0;

/// One fix's speed over ground in the fit (see [`speed_evidence`]).
struct SpeedRow {
    /// Index of the fix.
    i: usize,
    /// Window.
    w: usize,
    /// Residual s_gps − |v_dr|, m/s.
    r: f64,
    /// Dead-reckoned speed, m/s.
    v: f64,
    /// Its ΔL column: minus the along-track acceleration, m/s².
    c: f64,
}

/// The speed-over-ground part of the fit. A fix stamped t reports the
/// speed at t − L, so against dead reckoning
///   s_gps,i − |v_dr(t_i − L₀)| ≈ k_w·|v_dr,i| − ΔL · a_i + noise,
/// with a_i the along-track acceleration and k_w a wheel-scale error per
/// window (nuisance, eliminated). The speed's white noise σ_s is not
/// known from the file; it is the robust spread (1.4826 · median |e|) of
/// the residuals of the speed-only fit, so a log's own noise sets the
/// weight. Returns the normal-equation parts (num, den) on ΔL, divided by
/// σ_s², or None when too few fixes carry a usable speed; with `screen`,
/// marks fixes more than 4 σ_s off in `keep`.
fn speed_evidence(rows: &[SpeedRow], keep: &mut [bool], screen: bool) -> Option<(f64, f64)> {
    let nw = rows.iter().map(|r| r.w + 1).max().unwrap_or(0);
    // Per window sums: Σv², Σvc, Σvr, Σc², Σcr.
    let mut sums = vec![[0.0f64; 5]; nw];
    for r in rows {
        let s = &mut sums[r.w];
        s[0] += r.v * r.v;
        s[1] += r.v * r.c;
        s[2] += r.v * r.r;
        s[3] += r.c * r.c;
        s[4] += r.c * r.r;
    }
    let (mut num, mut den) = (0.0, 0.0);
    for s in &sums {
        if s[0] > 0.0 {
            den += s[3] - s[1] * s[1] / s[0];
            num += s[4] - s[1] * s[2] / s[0];
        }
    }
    if rows.len() < 10 || den <= 0.0 {
        return None;
    }
    let dl = num / den;
    let resid = |r: &SpeedRow| {
        let s = &sums[r.w];
        let k = (s[2] - dl * s[1]) / s[0];
        r.r - k * r.v - dl * r.c
    };
    let mut mags: Vec<f64> = rows.iter().map(|r| resid(r).abs()).collect();
    mags.sort_by(f64::total_cmp);
    let sd = (1.4826 * mags[mags.len() / 2]).max(0.01);
    if screen {
        for r in rows {
            if resid(r).abs() > 4.0 * sd {
                keep[r.i] = false;
            }
        }
    }
    Some((num / (sd * sd), den / (sd * sd)))
}

/// What of the fixes the latency is fitted to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Evidence {
    /// Their positions (the default).
    Positions,
    /// Their speed over ground alone (the speed's own delay, a diagnostic).
    Speed,
    /// Both, as one delay (`gps.latency_from_speed`).
    Both,
}

/// A latency fitted to a log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatencyFit {
    /// The latency, s.
    pub latency_s: f64,
    /// Its standard error, s: 1/√(information) at the last iteration, the
    /// positions' information being the least over the Gauss–Markov
    /// correlation times of [`TAU_FRACTIONS`] (the estimate keeps the
    /// model's weights; only their variance is taken at the other τ).
    pub sd_s: f64,
}

/// Estimates the latency, s, within [−0.2 s, `max_s`]; None when the log
/// cannot tell (too few fixes or too little motion). The fixes are weighted
/// by generalised least squares under `noise` (the Gauss–Markov part of the
/// GPS error is correlated over tens of seconds, like the latency's
/// signature, and ordinary least squares would take it for signal).
/// `evidence` says which parts of the fixes are fitted (module docs).
pub fn estimate(
    states: &[DynState],
    gps: &[GpsIn],
    max_s: f64,
    noise: &GpsNoise,
    evidence: Evidence,
) -> Option<LatencyFit> {
    // A held track has no file to fail.
    estimate_on(&DeadReckoning::of(states), gps, max_s, noise, evidence)
        .ok()
        .flatten()
}

/// [`estimate`] on the dead reckoning `track` of the states (`gps` in
/// time order, as a log's fixes are). The error: a spilled track whose
/// file could not be read.
pub fn estimate_on(
    track: &DeadReckoning,
    gps: &[GpsIn],
    max_s: f64,
    noise: &GpsNoise,
    evidence: Evidence,
) -> crate::error::Result<Option<LatencyFit>> {
    if gps.len() < 10 || track.len() < 10 {
        return Ok(None);
    }
    let mut l = 0.0;
    let mut info = 0.0;
    let mut keep = vec![true; gps.len()];
    let mut keep_speed = vec![true; gps.len()];
    for iter in 0..8 {
        // Residuals, positions and velocities at the shifted times, by window.
        let t0 = gps[0].t;
        let mut win: Vec<Vec<FixRow>> = Vec::new();
        let mut scan = track.scan();
        for (i, g) in gps.iter().enumerate() {
            if !keep[i] {
                continue;
            }
            if let Some((d, _)) = scan.at(g.t - l) {
                let w = ((g.t - t0) / WINDOW_S) as usize;
                if win.len() <= w {
                    win.resize(w + 1, Vec::new());
                }
                win[w].push((i, [g.e - d[0], g.n - d[1]], [d[0], d[1]], [d[2], d[3]]));
            }
        }
        if let Some(e) = scan.failed() {
            return Err(e);
        }
        let (mut num, mut den) = (0.0, 0.0);
        // Per window: index, [b_e, b_n, θ] at this iteration's ΔL-free fit, and
        // the parts needed to refit with ΔL.
        let mut fits: Vec<WindowFit> = Vec::new();
        // Var(Σ c̃ ỹ) under the model with τ × each of TAU_FRACTIONS.
        let mut var_num = [0.0; TAU_FRACTIONS.len()];
        for (w, rows) in win.iter().enumerate() {
            if rows.len() < 5 {
                continue;
            }
            let n = rows.len() as f64;
            let pm = rows
                .iter()
                .fold([0.0, 0.0], |a, r| [a[0] + r.2[0], a[1] + r.2[1]]);
            let pm = [pm[0] / n, pm[1] / n];
            let t: Vec<f64> = rows.iter().map(|r| gps[r.0].t).collect();
            let rw: Vec<f64> = rows
                .iter()
                .map(|r| noise.white_var(gps[r.0].hacc))
                .collect();
            // Columns per axis: y, offset, rotation J (p − p̄), scale p − p̄, −v.
            let mut east: Vec<[f64; 5]> = rows
                .iter()
                .map(|r| [r.1[0], 1.0, -(r.2[1] - pm[1]), r.2[0] - pm[0], -r.3[0]])
                .collect();
            let mut north: Vec<[f64; 5]> = rows
                .iter()
                .map(|r| [r.1[1], 1.0, r.2[0] - pm[0], r.2[1] - pm[1], -r.3[1]])
                .collect();
            whiten(&mut east, &t, &rw, noise);
            whiten(&mut north, &t, &rw, noise);
            let mut m = Matrix5::<f64>::zeros();
            let mut rhs = Vector5::<f64>::zeros();
            for (c, axis) in [(&east, 0usize), (&north, 1usize)] {
                for row in c.iter() {
                    let mut x = Vector5::zeros();
                    x[axis] = row[1];
                    x[2] = row[2];
                    x[3] = row[3];
                    x[4] = row[4];
                    m += x * x.transpose();
                    rhs += x * row[0];
                }
            }
            let mut muu: Matrix4<f64> = m.fixed_view::<4, 4>(0, 0).into();
            // A window without displacement carries no rotation or scale: a
            // tiny ridge.
            let ridge = 1e-9 * (muu[(0, 0)] + muu[(1, 1)]) + 1e-12;
            muu[(2, 2)] += ridge;
            muu[(3, 3)] += ridge;
            let Some(inv) = muu.try_inverse() else {
                continue;
            };
            let mul: Vector4<f64> = m.fixed_view::<4, 1>(0, 4).into();
            let ru: Vector4<f64> = rhs.fixed_view::<4, 1>(0, 0).into();
            den += m[(4, 4)] - (mul.transpose() * inv * mul)[0];
            num += rhs[4] - (mul.transpose() * inv * ru)[0];
            // The variance of Σ c̃ ỹ if the bias wandered faster than the
            // model says (same σ_b and white part, shorter τ).
            let proj = inv * mul;
            let gains = whitening_gains(&t, &rw, noise);
            for (axis, c) in [(0usize, &east), (1usize, &north)] {
                let ct: Vec<f64> = c
                    .iter()
                    .map(|r| {
                        let x = Vector4::new(
                            if axis == 0 { r[1] } else { 0.0 },
                            if axis == 1 { r[1] } else { 0.0 },
                            r[2],
                            r[3],
                        );
                        r[4] - x.dot(&proj)
                    })
                    .collect();
                let u = gls_weights(&ct, &gains);
                for (v, f) in var_num.iter_mut().zip(TAU_FRACTIONS) {
                    let alt = GpsNoise {
                        bias_tau_s: f * noise.bias_tau_s,
                        ..*noise
                    };
                    *v += quadratic_form(&u, &t, &rw, &alt);
                }
            }
            fits.push((w, inv, ru, mul));
        }
        // Position information: as modelled (den), and the largest
        // sampling variance of its estimate num/den over the correlation
        // times (den² / max var_num; den itself when τ is as modelled).
        let worst = var_num.iter().copied().fold(0.0, f64::max);
        let mut pos_info_worst = if worst > 0.0 { den * den / worst } else { 0.0 };
        if evidence == Evidence::Speed {
            (num, den) = (0.0, 0.0);
            pos_info_worst = 0.0;
        }
        let pos_den = den;
        if evidence != Evidence::Positions {
            let t0 = gps[0].t;
            let mut scan = track.scan();
            let rows: Vec<SpeedRow> = gps
                .iter()
                .enumerate()
                .filter(|(i, _)| keep[*i] && keep_speed[*i])
                .filter_map(|(i, g)| {
                    let s = g.speed?;
                    let (d, acc) = scan.at(g.t - l)?;
                    let v = d[2].hypot(d[3]);
                    if s < SPEED_MIN_M_S || v < SPEED_MIN_M_S {
                        return None;
                    }
                    Some(SpeedRow {
                        i,
                        w: ((g.t - t0) / WINDOW_S) as usize,
                        r: s - v,
                        v,
                        c: -acc,
                    })
                })
                .collect();
            if let Some(e) = scan.failed() {
                return Err(e);
            }
            if let Some((n, d)) = speed_evidence(&rows, &mut keep_speed, iter == 2) {
                num += n;
                den += d;
            }
        }
        if den <= 0.0 {
            return Ok(None);
        }
        let prior_info = LATENCY_PRIOR_SD_S.powi(-2);
        let dl = (num - l * prior_info) / (den + prior_info);
        let tells = match evidence {
            // Less than about 1 (m/s)² of (whitened) velocity change: the
            // log cannot tell.
            Evidence::Positions | Evidence::Both => den * noise.white_var(None) >= 1.0,
            // A standard error above 1 s.
            Evidence::Speed => den >= 1.0,
        };
        if !dl.is_finite() || !tells {
            return Ok(None);
        }
        l = (l + dl).clamp(-0.2, max_s);
        // The reported σ: the speed's information and the prior as they
        // are, the positions' at their worst correlation time.
        info = den - pos_den + pos_info_worst.min(pos_den) + prior_info;
        // Outlier screening once the shift is roughly right.
        if iter == 2 {
            let mut res: Vec<(usize, f64)> = Vec::new();
            for (w, inv, ru, mul) in &fits {
                let rows = &win[*w];
                let beta = inv * (ru - mul * dl);
                let n = rows.len() as f64;
                let pm = rows
                    .iter()
                    .fold([0.0, 0.0], |a, r| [a[0] + r.2[0], a[1] + r.2[1]]);
                let pm = [pm[0] / n, pm[1] / n];
                for r in rows {
                    let (de, dn) = (r.2[0] - pm[0], r.2[1] - pm[1]);
                    let e = r.1[0] - beta[0] + beta[2] * dn - beta[3] * de + dl * r.3[0];
                    let f = r.1[1] - beta[1] - beta[2] * de - beta[3] * dn + dl * r.3[1];
                    res.push((r.0, e.hypot(f)));
                }
            }
            let mut mags: Vec<f64> = res.iter().map(|r| r.1).collect();
            mags.sort_by(f64::total_cmp);
            let med = mags.get(mags.len() / 2).copied().unwrap_or(0.0);
            let lim = 4.0 * 1.4826 * med.max(1e-3);
            for (i, m) in res {
                if m > lim {
                    keep[i] = false;
                }
            }
        }
        if dl.abs() < 1e-4 && iter > 2 {
            break;
        }
    }
    Ok(Some(LatencyFit {
        latency_s: l,
        sd_s: 1.0 / info.sqrt(),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The dead-reckoned track at the state times (the tests' fixes are
    /// made from it).
    fn dead_reckon(states: &[DynState]) -> Vec<[f64; 4]> {
        held(&DeadReckoning::of(states))
            .iter()
            .map(|p| [p.e, p.n, p.ve, p.vn])
            .collect()
    }

    fn held(d: &DeadReckoning) -> &[DrPoint] {
        match &d.0 {
            Track::Held(v) => v,
            Track::Spilled(_) => panic!("a held track"),
        }
    }

    /// Linear interpolation of the track at t, as the fit reads it: by a
    /// binary search, where [`Scan`] walks.
    fn interp4(ts: &[f64], v: &[[f64; 4]], t: f64) -> Option<[f64; 4]> {
        let i = ts.partition_point(|&x| x <= t);
        if i == 0 || i >= ts.len() {
            return None;
        }
        let (t0, t1) = (ts[i - 1], ts[i]);
        let a = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
        let mut o = [0.0; 4];
        for j in 0..4 {
            o[j] = v[i - 1][j] + a * (v[i][j] - v[i - 1][j]);
        }
        Some(o)
    }

    /// The along-track acceleration computed whole, as [`Acceleration`]
    /// does point by point.
    fn along_track_acceleration(ts: &[f64], dr: &[[f64; 4]]) -> Vec<f64> {
        let n = ts.len();
        let speed: Vec<f64> = dr.iter().map(|d| d[2].hypot(d[3])).collect();
        let mut lo = 0;
        let mut hi = 0;
        (0..n)
            .map(|k| {
                while lo < k && ts[k] - ts[lo] > 0.1 {
                    lo += 1;
                }
                hi = hi.max(k);
                while hi + 1 < n && ts[hi + 1] - ts[k] <= 0.1 {
                    hi += 1;
                }
                let dt = ts[hi] - ts[lo];
                if hi > lo && dt > 0.0 {
                    (speed[hi] - speed[lo]) / dt
                } else {
                    0.0
                }
            })
            .collect()
    }

    /// States over more than two release blocks, on a track that turns
    /// and changes speed, with stamps that jitter and repeat.
    fn jittered_states(n: usize) -> Vec<DynState> {
        (0..n)
            .map(|k| {
                let t = k as f64 * 0.01 + 1e-3 * (k as f64 * 0.37).sin();
                // A zero step at every 1000th stamp.
                let t = if k % 1000 == 1 {
                    (k - 1) as f64 * 0.01 + 1e-3 * ((k - 1) as f64 * 0.37).sin()
                } else {
                    t
                };
                DynState {
                    t,
                    vx: 8.0 + (t * 0.05).sin() + 2.0 * (t * 0.9).sin(),
                    vy: 0.1 * (t * 0.3).cos(),
                    psi: 0.4 * t,
                    ..DynState::default()
                }
            })
            .collect()
    }

    /// Held, owned or spilled (states and track in temporary files), the
    /// dead reckoning is the same bit for bit; its acceleration, made
    /// point by point in a window, is the one computed whole.
    #[test]
    fn dead_reckoning_held_owned_and_spilled_is_bit_for_bit_the_same() {
        let n = 2 * RELEASE_BLOCK + 123;
        let states = jittered_states(n);
        let borrowed = DeadReckoning::of(&states);
        let mut w = crate::spill::SpillWriter::new(15, n).expect("spill");
        for s in &states {
            w.push(s);
        }
        let spilled_states =
            crate::spill::Spilled::in_order(w.finish().expect("spill").into_file());
        let spilled = DeadReckoning::of_spilled(&spilled_states).expect("spilled");
        let owned = DeadReckoning::of_owned(states.clone());
        let bits = |v: &[DrPoint]| -> Vec<u64> {
            v.iter()
                .flat_map(|p| [p.t, p.e, p.n, p.ve, p.vn, p.acc])
                .map(f64::to_bits)
                .collect()
        };
        let Track::Spilled(file) = &spilled.0 else {
            panic!("a spilled track")
        };
        assert_eq!(held(&owned).len(), n);
        assert_eq!(bits(held(&owned)), bits(held(&borrowed)));
        assert_eq!(bits(&file.load().expect("read")), bits(held(&borrowed)));
        let ts: Vec<f64> = states.iter().map(|s| s.t).collect();
        let dr = dead_reckon(&states);
        let whole = along_track_acceleration(&ts, &dr);
        let made: Vec<f64> = held(&borrowed).iter().map(|p| p.acc).collect();
        assert_eq!(whole.len(), made.len());
        assert!(whole
            .iter()
            .zip(&made)
            .all(|(a, b)| a.to_bits() == b.to_bits()));
        assert!(made.iter().any(|a| a.abs() > 0.1), "the track accelerates");
    }

    /// The walk through the track gives the binary search's interpolation
    /// and acceleration at nondecreasing times, in and out of its span.
    #[test]
    fn the_scan_reads_the_track_as_the_binary_search_does() {
        let states = jittered_states(5_000);
        let d = DeadReckoning::of(&states);
        let ts: Vec<f64> = states.iter().map(|s| s.t).collect();
        let dr = dead_reckon(&states);
        let acc: Vec<f64> = held(&d).iter().map(|p| p.acc).collect();
        let mut scan = d.scan();
        let mut t = -0.5;
        let mut inside = 0;
        while t < 51.0 {
            let want = interp4(&ts, &dr, t).map(|v| {
                let k = ts.partition_point(|&x| x <= t).min(ts.len() - 1);
                (v, acc[k])
            });
            assert_eq!(scan.at(t), want, "at {t}");
            inside += usize::from(want.is_some());
            t += 0.0137;
        }
        assert!(inside > 3_000);
        assert!(scan.at(ts[ts.len() - 1]).is_none());
    }

    /// Two fixes 1 s apart, σ_b = σ_w = 1 m, τ = 1 s (φ = e⁻¹): the noise
    /// covariance is Σ = [[2, e⁻¹], [e⁻¹, 2]], so 1ᵀΣ⁻¹1 = 2/(2 + e⁻¹); the
    /// whitened column of ones must carry exactly that information.
    #[test]
    fn whitening_gives_the_gls_information_by_hand() {
        let noise = GpsNoise {
            bias_sd_m: 1.0,
            bias_tau_s: 1.0,
            white_sd_m: 1.0,
            hacc_scale: 1.0,
        };
        let mut cols = vec![[1.0], [1.0]];
        whiten(&mut cols, &[0.0, 1.0], &[1.0, 1.0], &noise);
        let info: f64 = cols.iter().map(|c| c[0] * c[0]).sum();
        let e1 = (-1.0f64).exp();
        assert!((info - 2.0 / (2.0 + e1)).abs() < 1e-12, "{info}");
        // Without a bias the map is a division by σ_w.
        let white = GpsNoise {
            bias_sd_m: 0.0,
            ..noise
        };
        let mut cols = vec![[3.0], [-4.0]];
        whiten(&mut cols, &[0.0, 1.0], &[4.0, 4.0], &white);
        assert!((cols[0][0] - 1.5).abs() < 1e-12 && (cols[1][0] + 2.0).abs() < 1e-12);
    }

    /// Five irregular fixes, σ_b = 1.2 m, τ = 4 s, white variances 1–2 m².
    fn five_fixes() -> (Vec<f64>, Vec<f64>, GpsNoise) {
        let t = vec![0.0, 0.25, 0.75, 1.0, 2.5];
        let rw = vec![1.0, 2.0, 1.5, 1.0, 1.2];
        let noise = GpsNoise {
            bias_sd_m: 1.2,
            bias_tau_s: 4.0,
            white_sd_m: 1.0,
            hacc_scale: 1.0,
        };
        (t, rw, noise)
    }

    /// Σ c̃ ỹ with ỹ the whitened y equals Σ u y with u = Lᵀ c̃ (the adjoint
    /// of the whitening map, [`gls_weights`]), for arbitrary c̃ and y; and
    /// under the model's own covariance uᵀ Σ u = c̃ᵀ L Σ Lᵀ c̃ = Σ c̃², the
    /// innovations being white with unit variance.
    #[test]
    fn gls_weights_are_the_transpose_of_the_whitening() {
        let (t, rw, noise) = five_fixes();
        let y = [0.3, -1.2, 2.0, 0.7, -0.4];
        let c = [1.0, -0.5, 0.25, 2.0, -1.5];
        let mut cols: Vec<[f64; 1]> = y.iter().map(|&v| [v]).collect();
        whiten(&mut cols, &t, &rw, &noise);
        let lhs: f64 = c.iter().zip(&cols).map(|(a, b)| a * b[0]).sum();
        let u = gls_weights(&c, &whitening_gains(&t, &rw, &noise));
        let rhs: f64 = u.iter().zip(&y).map(|(a, b)| a * b).sum();
        assert!((lhs - rhs).abs() < 1e-12, "{lhs} vs {rhs}");
        let q = quadratic_form(&u, &t, &rw, &noise);
        let cc: f64 = c.iter().map(|x| x * x).sum();
        assert!((q / cc - 1.0).abs() < 1e-12, "{q} vs {cc}");
    }

    /// [`quadratic_form`] against the covariance matrix written out:
    /// Σ_ij = σ_b² e^(−|t_i − t_j|/τ) + δ_ij rw_i, at another τ.
    #[test]
    fn quadratic_form_is_the_covariance_written_out() {
        let (t, rw, noise) = five_fixes();
        let alt = GpsNoise {
            bias_tau_s: 1.0,
            ..noise
        };
        let u = [0.5, -1.0, 2.0, 0.1, -0.7];
        let mut q = 0.0;
        for i in 0..5 {
            for j in 0..5 {
                let mut s = 1.44 * (-(t[i] - t[j]).abs()).exp();
                if i == j {
                    s += rw[i];
                }
                q += u[i] * s * u[j];
            }
        }
        let got = quadratic_form(&u, &t, &rw, &alt);
        assert!((got - q).abs() < 1e-12, "{got} vs {q}");
    }

    /// A turning track whose speed rises and falls (8 ± 2 m/s), its speed
    /// scaled by `scale`, at 100 Hz for 60 s.
    fn turning_track(scale: f64) -> Vec<DynState> {
        (0..6000)
            .map(|k| {
                let t = k as f64 * 0.01;
                DynState {
                    t,
                    vx: scale * (8.0 + 2.0 * (0.3 * t).sin()),
                    psi: 0.04 * t,
                    ..DynState::default()
                }
            })
            .collect()
    }

    /// Noise-free 10 Hz fixes of `states`' dead reckoning delayed by 0.15 s
    /// and offset by (3, −1) m, stated at 10 cm (so the data outweigh the
    /// 0.2 s prior a thousandfold), with the matching error model.
    fn delayed_fixes(states: &[DynState]) -> (Vec<GpsIn>, GpsNoise) {
        let ts: Vec<f64> = states.iter().map(|s| s.t).collect();
        let dr = dead_reckon(states);
        let gps = (2..590)
            .map(|i| {
                let t = i as f64 * 0.1;
                let d = interp4(&ts, &dr, t - 0.15).unwrap();
                GpsIn {
                    t,
                    index: i,
                    e: d[0] + 3.0,
                    n: d[1] - 1.0,
                    course: None,
                    speed: None,
                    hacc: Some(0.1),
                }
            })
            .collect();
        let noise = GpsNoise {
            bias_sd_m: 0.05,
            bias_tau_s: 60.0,
            white_sd_m: 0.1,
            hacc_scale: 1.0,
        };
        (gps, noise)
    }

    /// The delayed fixes of a turning track: the latency comes back.
    #[test]
    fn recovers_a_known_delay_from_clean_fixes() {
        let states = turning_track(1.0);
        let (gps, noise) = delayed_fixes(&states);
        let l = estimate(&states, &gps, 0.5, &noise, Evidence::Positions)
            .unwrap()
            .latency_s;
        assert!((l - 0.15).abs() < 1e-3, "{l}");
    }

    /// The same fixes against the track dead-reckoned with a 1 % speed
    /// scale error (a wheel scale held at its prior when the fixes carry no
    /// speed): the per-window scale nuisance takes the stretch, and the
    /// 0.15 s delay comes back.
    #[test]
    fn a_speed_scale_error_is_not_taken_for_latency() {
        let (gps, noise) = delayed_fixes(&turning_track(1.0));
        let l = estimate(&turning_track(1.01), &gps, 0.5, &noise, Evidence::Positions)
            .unwrap()
            .latency_s;
        assert!((l - 0.15).abs() < 0.01, "{l}");
    }

    /// A circle of 20 m radius at 100 Hz for 60 s, at 8 m/s from the
    /// start or (`from_rest`) speeding up from rest over the first 5 s.
    fn circle_track(from_rest: bool) -> Vec<DynState> {
        let mut psi = 0.0;
        (0..6000)
            .map(|k| {
                let t = k as f64 * 0.01;
                let vx = if from_rest {
                    8.0 * (t / 5.0).min(1.0)
                } else {
                    8.0
                };
                let s = DynState {
                    t,
                    vx,
                    psi,
                    ..DynState::default()
                };
                psi += 0.01 * vx / 20.0;
                s
            })
            .collect()
    }

    /// On a constant circle a time shift is a rotation about the centre:
    /// −ΔL·v = −ΔL·ω J (p − c), a rotation of every window's track plus an
    /// offset, both nuisances of the fit. The delayed fixes of a circle
    /// driven at constant speed from its first fix to its last therefore
    /// tell nothing of the delay, and the fit must say so (None: 0 s is
    /// used, with a warning) rather than return a number. The same circle
    /// entered from rest is dated by its speeding up alone.
    #[test]
    fn a_constant_circle_tells_the_latency_only_where_its_speed_changes() {
        let constant = circle_track(false);
        let (gps, noise) = delayed_fixes(&constant);
        let fit = estimate(&constant, &gps, 0.5, &noise, Evidence::Positions);
        assert!(fit.is_none(), "{fit:?}");
        let from_rest = circle_track(true);
        let (gps, noise) = delayed_fixes(&from_rest);
        let fit = estimate(&from_rest, &gps, 0.5, &noise, Evidence::Positions).unwrap();
        assert!((fit.latency_s - 0.15).abs() < 0.01, "{fit:?}");
        assert!(fit.sd_s < 0.5 * LATENCY_PRIOR_SD_S, "{fit:?}");
    }

    /// Straight east with a speed that rises and falls (8 ± 2 m/s, period
    /// 20 s). Fixes delayed by 0.15 s whose positions carry a ±3 m
    /// alternating error (no help in dating them), and whose speed is the
    /// delayed speed times 1.02 (a wheel-scale error of dead reckoning):
    /// the speed evidence eliminates the scale and dates the fixes; the
    /// positions alone cannot.
    #[test]
    fn speed_over_ground_dates_the_fixes_despite_a_scale_error() {
        let v = |t: f64| 8.0 + 2.0 * (std::f64::consts::TAU * t / 20.0).sin();
        let states: Vec<DynState> = (0..6000)
            .map(|k| {
                let t = k as f64 * 0.01;
                DynState {
                    t,
                    vx: v(t),
                    ..DynState::default()
                }
            })
            .collect();
        let ts: Vec<f64> = states.iter().map(|s| s.t).collect();
        let dr = dead_reckon(&states);
        let gps: Vec<GpsIn> = (20..590)
            .map(|i| {
                let t = i as f64 * 0.1;
                let d = interp4(&ts, &dr, t - 0.15).unwrap();
                let err = if i % 2 == 0 { 3.0 } else { -3.0 };
                GpsIn {
                    t,
                    index: i,
                    e: d[0] + err,
                    n: d[1] - err,
                    course: None,
                    speed: Some(1.02 * v(t - 0.15)),
                    hacc: Some(3.0),
                }
            })
            .collect();
        let noise = GpsNoise {
            bias_sd_m: 0.0,
            bias_tau_s: 60.0,
            white_sd_m: 3.0,
            hacc_scale: 1.0,
        };
        let with = estimate(&states, &gps, 0.5, &noise, Evidence::Both).unwrap();
        assert!((with.latency_s - 0.15).abs() < 2e-3, "{with:?}");
        let without = estimate(&states, &gps, 0.5, &noise, Evidence::Positions).unwrap();
        assert!(without.sd_s > 20.0 * with.sd_s, "{without:?} vs {with:?}");
        // The speed alone says the same, and a position-free fit is no
        // less sure than the joint one.
        let speed = estimate(&states, &gps, 0.5, &noise, Evidence::Speed).unwrap();
        assert!((speed.latency_s - 0.15).abs() < 2e-3, "{speed:?}");
        assert!(speed.sd_s >= with.sd_s, "{speed:?} vs {with:?}");
    }

    /// Straight east at vx = 5 + 0.5 t, white fixes of σ = 2 m, no bias:
    /// per 30 s window the rotation column lives on the north axis only and
    /// the offset and scale columns (1, p_i − p̄_w) on the east axis, so the
    /// information on ΔL is Σ_w Σ_i r_i² / σ² with r the residual of v_i
    /// regressed on (1, p_i − p̄_w), p = 5 t + 0.25 t², plus the prior's
    /// 1/σ_L²; the standard error is its −½ power.
    #[test]
    fn standard_error_is_the_gls_information_by_hand() {
        let states: Vec<DynState> = (0..6000)
            .map(|k| {
                let t = k as f64 * 0.01;
                DynState {
                    t,
                    vx: 5.0 + 0.5 * t,
                    ..DynState::default()
                }
            })
            .collect();
        let ts: Vec<f64> = states.iter().map(|s| s.t).collect();
        let dr = dead_reckon(&states);
        let times: Vec<f64> = (2..590).map(|i| i as f64 * 0.1).collect();
        let gps: Vec<GpsIn> = times
            .iter()
            .enumerate()
            .map(|(i, &t)| {
                let d = interp4(&ts, &dr, t).unwrap();
                GpsIn {
                    t,
                    index: i,
                    e: d[0],
                    n: d[1],
                    course: None,
                    speed: None,
                    hacc: Some(2.0),
                }
            })
            .collect();
        let noise = GpsNoise {
            bias_sd_m: 0.0,
            bias_tau_s: 60.0,
            white_sd_m: 2.0,
            hacc_scale: 1.0,
        };
        let fit = estimate(&states, &gps, 0.5, &noise, Evidence::Positions).unwrap();
        assert!(fit.latency_s.abs() < 1e-3, "{fit:?}");
        let mut info = 0.0;
        for w in 0..2 {
            let tw: Vec<f64> = times
                .iter()
                .copied()
                .filter(|&t| ((t - times[0]) / WINDOW_S) as usize == w)
                .collect();
            let n = tw.len() as f64;
            let v: Vec<f64> = tw.iter().map(|&t| 5.0 + 0.5 * t).collect();
            let p: Vec<f64> = tw.iter().map(|&t| 5.0 * t + 0.25 * t * t).collect();
            let (vm, pm) = (v.iter().sum::<f64>() / n, p.iter().sum::<f64>() / n);
            let spp: f64 = p.iter().map(|x| (x - pm).powi(2)).sum();
            let spv: f64 = p.iter().zip(&v).map(|(x, y)| (x - pm) * (y - vm)).sum();
            let svv: f64 = v.iter().map(|y| (y - vm).powi(2)).sum();
            info += (svv - spv * spv / spp) / 4.0;
        }
        let sd = 1.0 / f64::sqrt(info + LATENCY_PRIOR_SD_S.powi(-2));
        assert!((fit.sd_s / sd - 1.0).abs() < 1e-3, "{} vs {sd}", fit.sd_s);
    }
}
