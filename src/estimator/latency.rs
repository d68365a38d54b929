//! GPS latency from the log itself.
//!
//! A fix stamped t describes the position at t − L. Dead reckoning (the
//! dynamics block's vx, vy and ψ, integrated; from a pass that does not use
//! the GPS course) gives the shape of the track independently of the fixes;
//! the latency is the time shift that best aligns the fixes with it.
//!
//! Within windows of `WINDOW_S` (short enough for dead reckoning not to
//! drift), the residual of each fix against dead reckoning is modelled as
//!   r_i = p_gps,i − p_dr(t_i − L₀) ≈ b_w + θ_w J (p_dr,i − p̄_w) − ΔL · v_dr,i,
//! with b_w a constant 2-D offset per window (GPS bias, dead-reckoning start
//! point), θ_w a small rotation per window (heading error of dead
//! reckoning; J the 90° rotation) and v_dr the dead-reckoned velocity.
//! b_w and θ_w are eliminated window by window (centering, then a Schur
//! complement), ΔL follows in closed form by least squares pooled over the
//! windows; L₀ is updated and the fit repeated until it settles. Both a
//! changing speed (acceleration) and a changing direction (turns) make the
//! shift visible; neither a constant offset nor a heading error can
//! masquerade as one. Fixes whose residual is more than 4 robust standard
//! deviations off are left out (outliers). None is returned when the log
//! carries too little motion to tell.
use crate::estimator::dynamics::DynState;
use crate::estimator::preprocess::GpsIn;

/// One fix in a window: (index, residual, dead-reckoned position, dead-reckoned velocity).
type FixRow = (usize, [f64; 2], [f64; 2], [f64; 2]);

/// Window length, s.
pub const WINDOW_S: f64 = 30.0;

/// Fixes with their times moved to t − latency.
pub fn shift(gps: &[GpsIn], latency: f64) -> Vec<GpsIn> {
    gps.iter()
        .map(|g| GpsIn {
            t: g.t - latency,
            ..*g
        })
        .collect()
}

/// Dead-reckoned ENU track at the state times, starting at (0, 0).
fn dead_reckon(states: &[DynState]) -> Vec<[f64; 4]> {
    let mut out = Vec::with_capacity(states.len());
    let (mut e, mut n) = (0.0, 0.0);
    for k in 0..states.len() {
        let s = &states[k];
        let (sp, cp) = s.psi.sin_cos();
        let (ve, vn) = (cp * s.vx - sp * s.vy, sp * s.vx + cp * s.vy);
        if k > 0 {
            let a = &states[k - 1];
            let (sa, ca) = a.psi.sin_cos();
            let (ae, an) = (ca * a.vx - sa * a.vy, sa * a.vx + ca * a.vy);
            let dt = s.t - a.t;
            e += 0.5 * (ae + ve) * dt;
            n += 0.5 * (an + vn) * dt;
        }
        out.push([e, n, ve, vn]);
    }
    out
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

/// Estimates the latency, s, within [−0.2 s, `max_s`]; None when the log
/// cannot tell (too few fixes or too little motion).
pub fn estimate(states: &[DynState], gps: &[GpsIn], max_s: f64) -> Option<f64> {
    if gps.len() < 10 || states.len() < 10 {
        return None;
    }
    let ts: Vec<f64> = states.iter().map(|s| s.t).collect();
    let dr = dead_reckon(states);
    let mut l = 0.0;
    let mut keep = vec![true; gps.len()];
    for iter in 0..8 {
        // Residuals, positions and velocities at the shifted times, by window.
        let t0 = gps[0].t;
        let mut win: Vec<Vec<FixRow>> = Vec::new();
        for (i, g) in gps.iter().enumerate() {
            if !keep[i] {
                continue;
            }
            if let Some(d) = interp4(&ts, &dr, g.t - l) {
                let w = ((g.t - t0) / WINDOW_S) as usize;
                if win.len() <= w {
                    win.resize(w + 1, Vec::new());
                }
                win[w].push((i, [g.e - d[0], g.n - d[1]], [d[0], d[1]], [d[2], d[3]]));
            }
        }
        let (mut num, mut den) = (0.0, 0.0);
        let mut fits: Vec<(usize, f64)> = Vec::new(); // per window: index, θ
        for (w, rows) in win.iter().enumerate() {
            if rows.len() < 5 {
                continue;
            }
            let n = rows.len() as f64;
            let mean = |f: &dyn Fn(&FixRow) -> [f64; 2]| {
                let s = rows.iter().fold([0.0, 0.0], |a, r| {
                    let v = f(r);
                    [a[0] + v[0], a[1] + v[1]]
                });
                [s[0] / n, s[1] / n]
            };
            let (rm, pm, vm) = (mean(&|r| r.1), mean(&|r| r.2), mean(&|r| r.3));
            let (mut aa, mut ac, mut cc, mut ay, mut cy) = (0.0, 0.0, 0.0, 0.0, 0.0);
            for r in rows {
                let y = [r.1[0] - rm[0], r.1[1] - rm[1]];
                let a = [-(r.2[1] - pm[1]), r.2[0] - pm[0]]; // J (p − p̄)
                let c = [-(r.3[0] - vm[0]), -(r.3[1] - vm[1])]; // −(v − v̄)
                aa += a[0] * a[0] + a[1] * a[1];
                ac += a[0] * c[0] + a[1] * c[1];
                cc += c[0] * c[0] + c[1] * c[1];
                ay += a[0] * y[0] + a[1] * y[1];
                cy += c[0] * y[0] + c[1] * y[1];
            }
            if aa > 1e-9 {
                den += cc - ac * ac / aa;
                num += cy - ac * ay / aa;
            } else {
                den += cc;
                num += cy;
            }
            fits.push((w, if aa > 1e-9 { ay / aa } else { 0.0 }));
        }
        if den < 1.0 {
            return None; // less than 1 (m/s)² of velocity change: cannot tell
        }
        let dl = num / den;
        l = (l + dl).clamp(-0.2, max_s);
        // Outlier screening once the shift is roughly right.
        if iter == 2 {
            let mut res: Vec<(usize, f64)> = Vec::new();
            for (w, theta) in &fits {
                let rows = &win[*w];
                let n = rows.len() as f64;
                let s = rows.iter().fold([0.0; 6], |a, r| {
                    [
                        a[0] + r.1[0],
                        a[1] + r.1[1],
                        a[2] + r.2[0],
                        a[3] + r.2[1],
                        a[4] + r.3[0],
                        a[5] + r.3[1],
                    ]
                });
                for r in rows {
                    let y = [r.1[0] - s[0] / n, r.1[1] - s[1] / n];
                    let a = [-(r.2[1] - s[3] / n), r.2[0] - s[2] / n];
                    let c = [-(r.3[0] - s[4] / n), -(r.3[1] - s[5] / n)];
                    let e = y[0] - theta * a[0] - dl * c[0];
                    let f = y[1] - theta * a[1] - dl * c[1];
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
    Some(l)
}
