//! The GPS antenna's lever arm along the body's x from the GPS course
//! (issue 15): the antenna moves at v + ω × p, so its course is off the
//! CoG's by p_x r / vx (radians, to first order), a yaw-rate-correlated
//! offset against the heading the gyro integrates.
use nalgebra::{DMatrix, DVector};

use crate::geo::wrap_pi;

use super::signals::{least_squares, Series};

/// Slowest speed (GPS and wheels) of a fix used, m/s: the course's noise
/// grows as 1/speed.
const MIN_SPEED_M_S: f64 = 3.0;
/// Fewest fixes for the antenna's x.
const MIN_FIXES: usize = 50;
/// A fix whose residual is beyond this many RMS is left out (a course
/// jump) and the rest solved again.
const OUTLIER_RMS: f64 = 4.0;

/// The antenna's x from the CoG (m), its standard error (m) and the fixes
/// used, from every log's GPS course against the gyro's heading.
///
/// Per fix k of log l (speed at least [`MIN_SPEED_M_S`], inside a driving
/// segment): the heading ψ(t) = ∫ (g_z − b_g) dt from the log's start (the
/// fit's gyro bias b_g per log), the CoG's course ψ + atan2(vy, vx) with
/// the fitted dynamics' vy, and
///
///   χ_k − ψ(t_k) − atan2(vy, vx) = ψ0,l + d_l (t_k − t̄_l) + p_x r / vx
///
/// linear least squares in p_x, a heading offset ψ0 per log (the unknown
/// initial heading) and a drift d per log (what is left of the gyro's
/// bias), each row weighted by the speed (the course's noise is the
/// velocity's over the speed). What tells p_x is r/vx changing over the log
/// (a slalom, a U-turn between straights); on a constant circle r/vx is the
/// path's constant curvature and p_x cannot be told from ψ0 (a large
/// standard error). None with fewer than [`MIN_FIXES`] fixes or a singular
/// system.
pub fn antenna_x(
    series: &[Series],
    vy: &[Vec<f64>],
    gyro_bias: &[f64],
) -> Option<(f64, f64, usize)> {
    let k = 1 + 2 * series.len();
    let mut rows: Vec<(Vec<f64>, f64)> = Vec::new();
    for (li, s) in series.iter().enumerate() {
        let n = s.t.len();
        if n < 2 || s.fixes.is_empty() {
            continue;
        }
        // The gyro's heading, trapezoidal.
        let mut psi = vec![0.0; n];
        for i in 1..n {
            psi[i] = psi[i - 1]
                + 0.5 * (s.gz[i] + s.gz[i - 1] - 2.0 * gyro_bias[li]) * (s.t[i] - s.t[i - 1]);
        }
        let mut picked: Vec<(f64, f64, f64, f64)> = Vec::new();
        for f in &s.fixes {
            let [t, chi, speed] = *f;
            let Some(i) = s.segments.iter().find_map(|&(a, b)| {
                (s.t[a] <= t && t < s.t[b - 1]).then(|| s.t[a..b].partition_point(|&x| x <= t) + a)
            }) else {
                continue;
            };
            let i = i.clamp(1, n - 1);
            let w = (t - s.t[i - 1]) / (s.t[i] - s.t[i - 1]).max(1e-9);
            let at = |x: &[f64]| x[i - 1] + w * (x[i] - x[i - 1]);
            let (vx, r, vy_i, h) = (at(&s.vx), at(&s.gz) - gyro_bias[li], at(&vy[li]), at(&psi));
            if speed < MIN_SPEED_M_S || vx < MIN_SPEED_M_S || !vy_i.is_finite() {
                continue;
            }
            picked.push((t, wrap_pi(chi - h - vy_i.atan2(vx)), r / vx, speed));
        }
        if picked.is_empty() {
            continue;
        }
        // Unwrapped about the log's circular mean, so ψ0 can be any angle.
        let (ss, cs) = picked
            .iter()
            .fold((0.0, 0.0), |(a, b), p| (a + p.1.sin(), b + p.1.cos()));
        let mean = ss.atan2(cs);
        let t_mid = picked.iter().map(|p| p.0).sum::<f64>() / picked.len() as f64;
        for &(t, e, curv, speed) in &picked {
            let mut row = vec![0.0; k];
            row[0] = curv * speed;
            row[1 + 2 * li] = speed;
            row[2 + 2 * li] = (t - t_mid) * speed;
            rows.push((row, (wrap_pi(e - mean) + mean) * speed));
        }
    }
    let mut keep = vec![true; rows.len()];
    for pass in 0..3 {
        let idx: Vec<usize> = (0..rows.len()).filter(|&i| keep[i]).collect();
        if idx.len() < MIN_FIXES {
            return None;
        }
        let a = DMatrix::from_fn(idx.len(), k, |i, j| rows[idx[i]].0[j]);
        let b = DVector::from_fn(idx.len(), |i, _| rows[idx[i]].1);
        let used: Vec<usize> = (0..k).filter(|&j| a.column(j).amax() > 0.0).collect();
        if used.first() != Some(&0) {
            return None;
        }
        let a = a.select_columns(&used);
        let (x, cov, e) = least_squares(&a, &b)?;
        let rms = (e.norm_squared() / e.len() as f64).sqrt();
        let outliers: Vec<usize> = idx
            .iter()
            .zip(e.iter())
            .filter(|(_, r)| r.abs() > OUTLIER_RMS * rms)
            .map(|(&i, _)| i)
            .collect();
        if outliers.is_empty() || pass == 2 {
            let se = cov[(0, 0)].sqrt();
            return se.is_finite().then_some((x[0], se, idx.len()));
        }
        for i in outliers {
            keep[i] = false;
        }
    }
    None
}
