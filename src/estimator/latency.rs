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

/// What the fit reads of a pass's states: the state times, s, the
/// dead-reckoned ENU track at them (e, n, m; v_e, v_n, m/s; starting at
/// (0, 0)) and its along-track acceleration, m/s². Built once for every
/// fit of a pass ([`estimate_on`]).
#[derive(Debug, Clone, Default)]
pub struct DeadReckoning {
    ts: Vec<f64>,
    dr: Vec<[f64; 4]>,
    acc: Vec<f64>,
}

/// States dead-reckoned between two releases of their memory
/// ([`DeadReckoning::of_owned`]).
const RELEASE_BLOCK: usize = 1 << 16;

impl DeadReckoning {
    /// The dead reckoning of `states` (time-ordered).
    pub fn of(states: &[DynState]) -> Self {
        Self::of_iter(states.iter().copied(), states.len())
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
        Self::of_iter(popped, n)
    }

    /// [`DeadReckoning::of`] of states spilled by a backward pass, read
    /// in time order a block at a time: the same numbers, bit for bit.
    pub fn of_spilled(states: &crate::spill::Spilled<DynState>) -> crate::error::Result<Self> {
        states.read_in_time_order(|each| Self::of_iter(each, states.len()))
    }

    /// Trapezoidal integration of the ENU velocity of `states` (`n` of
    /// them, in time order).
    fn of_iter(states: impl Iterator<Item = DynState>, n: usize) -> Self {
        let mut ts = Vec::with_capacity(n);
        let mut dr = Vec::with_capacity(n);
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
            ts.push(s.t);
            dr.push([e, nn, ve, vn]);
            prev = Some(s);
        }
        let acc = along_track_acceleration(&ts, &dr);
        DeadReckoning { ts, dr, acc }
    }
}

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

/// Along-track acceleration d|v|/dt of the dead-reckoned track at the state
/// times, m/s², by central differences over about ±0.1 s.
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
    estimate_on(&DeadReckoning::of(states), gps, max_s, noise, evidence)
}

/// [`estimate`] on the dead reckoning `track` of the states.
pub fn estimate_on(
    track: &DeadReckoning,
    gps: &[GpsIn],
    max_s: f64,
    noise: &GpsNoise,
    evidence: Evidence,
) -> Option<LatencyFit> {
    let DeadReckoning { ts, dr, acc } = track;
    if gps.len() < 10 || ts.len() < 10 {
        return None;
    }
    let mut l = 0.0;
    let mut info = 0.0;
    let mut keep = vec![true; gps.len()];
    let mut keep_speed = vec![true; gps.len()];
    for iter in 0..8 {
        // Residuals, positions and velocities at the shifted times, by window.
        let t0 = gps[0].t;
        let mut win: Vec<Vec<FixRow>> = Vec::new();
        for (i, g) in gps.iter().enumerate() {
            if !keep[i] {
                continue;
            }
            if let Some(d) = interp4(ts, dr, g.t - l) {
                let w = ((g.t - t0) / WINDOW_S) as usize;
                if win.len() <= w {
                    win.resize(w + 1, Vec::new());
                }
                win[w].push((i, [g.e - d[0], g.n - d[1]], [d[0], d[1]], [d[2], d[3]]));
            }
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
            let rows: Vec<SpeedRow> = gps
                .iter()
                .enumerate()
                .filter(|(i, _)| keep[*i] && keep_speed[*i])
                .filter_map(|(i, g)| {
                    let s = g.speed?;
                    let d = interp4(ts, dr, g.t - l)?;
                    let v = d[2].hypot(d[3]);
                    if s < SPEED_MIN_M_S || v < SPEED_MIN_M_S {
                        return None;
                    }
                    let k = ts.partition_point(|&x| x <= g.t - l).min(ts.len() - 1);
                    Some(SpeedRow {
                        i,
                        w: ((g.t - t0) / WINDOW_S) as usize,
                        r: s - v,
                        v,
                        c: -acc[k],
                    })
                })
                .collect();
            if let Some((n, d)) = speed_evidence(&rows, &mut keep_speed, iter == 2) {
                num += n;
                den += d;
            }
        }
        if den <= 0.0 {
            return None;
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
            return None;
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
    Some(LatencyFit {
        latency_s: l,
        sd_s: 1.0 / info.sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The dead-reckoned track at the state times (the tests' fixes are
    /// made from it).
    fn dead_reckon(states: &[DynState]) -> Vec<[f64; 4]> {
        DeadReckoning::of(states).dr
    }

    #[test]
    fn dead_reckoning_of_owned_states_is_bit_for_bit_the_borrowed_one() {
        // More states than two release blocks, on a track that turns and
        // changes speed, so every block boundary is crossed.
        let n = 2 * RELEASE_BLOCK + 123;
        let states: Vec<DynState> = (0..n)
            .map(|k| {
                let t = k as f64 * 0.01 + 1e-3 * (k as f64 * 0.37).sin();
                DynState {
                    t,
                    vx: 8.0 + (t * 0.05).sin(),
                    vy: 0.1 * (t * 0.3).cos(),
                    psi: 0.4 * t,
                    ..DynState::default()
                }
            })
            .collect();
        let borrowed = DeadReckoning::of(&states);
        let owned = DeadReckoning::of_owned(states);
        let bits = |d: &DeadReckoning| -> Vec<u64> {
            let ts = d.ts.iter().copied();
            let dr = d.dr.iter().flatten().copied();
            ts.chain(dr)
                .chain(d.acc.iter().copied())
                .map(f64::to_bits)
                .collect()
        };
        assert_eq!(owned.ts.len(), n);
        assert_eq!(bits(&owned), bits(&borrowed));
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
