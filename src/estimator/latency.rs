//! GPS latency from the log itself.
//!
//! A fix stamped t describes the position at t − L. Dead reckoning (the
//! dynamics block's vx, vy and ψ, integrated) gives the shape of the track
//! independently of the fixes; the latency is the time shift that best aligns
//! the fixes with it. Within windows of `WINDOW_S` (short enough for dead
//! reckoning not to drift), the residual of each fix against dead reckoning
//! is modelled as r_i = p_gps,i − p_dr(t_i − L₀) ≈ b_w − ΔL · v_dr(t_i − L₀),
//! with b_w a constant 2-D offset per window (GPS bias, dead-reckoning start
//! point) and v_dr the dead-reckoned velocity vector. ΔL follows in closed form
//! by least squares pooled over the windows; L₀ is updated and the fit
//! repeated until it settles. Both a changing speed (acceleration) and a
//! changing direction (turns) make the shift visible; a constant offset
//! cannot masquerade as one. Fixes whose residual is more than 4 robust
//! standard deviations off are left out (outliers). None is returned when
//! the log carries too little motion to tell (Σ|v − v̄|² too small).
use crate::estimator::dynamics::DynState;
use crate::estimator::preprocess::GpsIn;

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
    for iter in 0..6 {
        // Residuals and velocities at the shifted times, grouped by window.
        let mut rows: Vec<(usize, [f64; 2], [f64; 2], usize)> = Vec::new();
        let t0 = gps[0].t;
        for (i, g) in gps.iter().enumerate() {
            if !keep[i] {
                continue;
            }
            if let Some(d) = interp4(&ts, &dr, g.t - l) {
                let w = ((g.t - t0) / WINDOW_S) as usize;
                rows.push((w, [g.e - d[0], g.n - d[1]], [d[2], d[3]], i));
            }
        }
        let nw = rows.iter().map(|r| r.0).max()? + 1;
        let mut mean = vec![[0.0; 5]; nw]; // Σr_e, Σr_n, Σv_e, Σv_n, count
        for (w, r, v, _) in &rows {
            let m = &mut mean[*w];
            m[0] += r[0];
            m[1] += r[1];
            m[2] += v[0];
            m[3] += v[1];
            m[4] += 1.0;
        }
        let (mut num, mut den) = (0.0, 0.0);
        for (w, r, v, _) in &rows {
            let m = &mean[*w];
            if m[4] < 5.0 {
                continue;
            }
            let dv = [v[0] - m[2] / m[4], v[1] - m[3] / m[4]];
            let dr = [r[0] - m[0] / m[4], r[1] - m[1] / m[4]];
            num += dr[0] * dv[0] + dr[1] * dv[1];
            den += dv[0] * dv[0] + dv[1] * dv[1];
        }
        if den < 1.0 {
            return None; // less than 1 (m/s)² of velocity change in all: cannot tell
        }
        let dl = -num / den;
        l = (l + dl).clamp(-0.2, max_s);
        // Outlier screening once the shift is roughly right.
        if iter == 2 {
            let mut res: Vec<(usize, f64)> = rows
                .iter()
                .filter(|r| mean[r.0][4] >= 5.0)
                .map(|(w, r, v, i)| {
                    let m = &mean[*w];
                    let e = r[0] - m[0] / m[4] + dl * (v[0] - m[2] / m[4]);
                    let n = r[1] - m[1] / m[4] + dl * (v[1] - m[3] / m[4]);
                    (*i, e.hypot(n))
                })
                .collect();
            let mut mags: Vec<f64> = res.iter().map(|r| r.1).collect();
            mags.sort_by(f64::total_cmp);
            let med = mags.get(mags.len() / 2).copied().unwrap_or(0.0);
            let lim = 4.0 * 1.4826 * med.max(1e-3);
            for (i, m) in res.drain(..) {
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
