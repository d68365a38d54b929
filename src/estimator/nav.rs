//! The navigation block (thesis section 3.3.3): a linear KF that dead-reckons
//! the position from the body velocities and heading and corrects it with
//! GPS positions.
//!
//! State x = [e, n, b_e, b_n] in the ENU plane at the first fix: position, m,
//! and the GPS bias of eq. 2.35 as a first-order Gauss–Markov process
//! (correlation time τ, stationary σ_b), selectable. Prediction over dt:
//! p ← p + R(ψ) [vx, vy]ᵀ dt, b ← e^{−dt/τ} b, with
//! Q_p = dt² (R diag(σ_vx², σ_vy²) Rᵀ + σ_ψ² (R' v)(R' v)ᵀ) + q² dt I from the
//! dynamics block's own uncertainty. Update: z = p + b + v with
//! R = hacc² (or the configured σ) per axis, gated on NIS per degree of
//! freedom; after `max_consecutive_rejects` rejections in a row the next fix
//! is taken with the position covariance inflated (re-acquisition after an
//! outage or a jump of the vehicle's own estimate).
use nalgebra::{Matrix2, Matrix2x4, Matrix4, Vector2, Vector4};

use crate::config::Config;
use crate::estimator::dynamics::{DynState, Innovation};
use crate::estimator::preprocess::GpsIn;
use crate::filter::kf::Kf;
use crate::filter::smoother::{rts_smooth, SmootherStep};

/// Positions per dynamics state, with what the GPS updates did.
#[derive(Debug, Clone, Default)]
pub struct NavRun {
    /// ENU east, north per state, m.
    pub en: Vec<[f64; 2]>,
    /// Position covariance [ee, en, nn] per state, m².
    pub cov: Vec<[f64; 3]>,
    /// GPS bias per state, m.
    pub bias: Vec<[f64; 2]>,
    pub innovations: Vec<Innovation>,
    /// Indices (in the log's GPS stream) of the rejected fixes.
    pub rejected: Vec<usize>,
    /// Σ log-likelihood of the GPS innovations (robust: NIS capped at the gate).
    pub loglik: f64,
    /// Number of fixes used.
    pub used: usize,
}

struct Nav<'a> {
    kf: Kf<4>,
    cfg: &'a Config,
    h: Matrix2x4<f64>,
}

impl Nav<'_> {
    /// Predicts over dt; returns the transition matrix F used.
    fn predict(&mut self, a: &DynState, b: &DynState, dt: f64) -> Matrix4<f64> {
        if dt <= 0.0 {
            return Matrix4::identity();
        }
        // Mid-interval velocity and heading.
        let psi = a.psi + 0.5 * crate::geo::wrap_pi(b.psi - a.psi);
        let (vx, vy) = (0.5 * (a.vx + b.vx), 0.5 * (a.vy + b.vy));
        let (s, c) = psi.sin_cos();
        let rot = Matrix2::new(c, -s, s, c);
        let v = Vector2::new(vx, vy);
        let d = rot * v * dt;
        let dpsi = Matrix2::new(-s, -c, c, -s) * v * dt;
        let sv = Matrix2::new(a.sd_vx.powi(2), 0.0, 0.0, a.sd_vy.powi(2));
        let qn = self.cfg.nav.position_noise.powi(2) * dt;
        let qp = rot * sv * rot.transpose() * dt * dt
            + dpsi * dpsi.transpose() * a.sd_psi.powi(2)
            + Matrix2::identity() * qn;
        let nav = &self.cfg.nav;
        let phi = (-dt / nav.gps_bias_tau_s).exp();
        let qb = if nav.gps_bias {
            nav.gps_bias_sd_m.powi(2) * (1.0 - phi * phi)
        } else {
            0.0
        };
        let mut f = Matrix4::identity();
        f[(2, 2)] = phi;
        f[(3, 3)] = phi;
        let mut q = Matrix4::zeros();
        q.fixed_view_mut::<2, 2>(0, 0).copy_from(&qp);
        q[(2, 2)] = qb;
        q[(3, 3)] = qb;
        self.kf.predict(&f, &Vector4::new(d[0], d[1], 0.0, 0.0), &q);
        f
    }
}

/// Runs the navigation KF over the dynamics states with GPS fixes already
/// shifted by the latency; with `smooth`, the RTS backward pass follows.
pub fn run(states: &[DynState], gps: &[GpsIn], cfg: &Config, smooth: bool) -> NavRun {
    let mut out = NavRun::default();
    if states.is_empty() {
        return out;
    }
    out.en.reserve_exact(states.len());
    out.cov.reserve_exact(states.len());
    out.bias.reserve_exact(states.len());
    let mut gps: Vec<GpsIn> = gps.to_vec();
    gps.sort_by(|a, b| a.t.total_cmp(&b.t));
    let nav = &cfg.nav;
    let (e0, n0) = gps.first().map(|g| (g.e, g.n)).unwrap_or((0.0, 0.0));
    let sd0 = if gps.is_empty() {
        0.0
    } else {
        nav.initial_sd_m
    };
    let bias_var = if nav.gps_bias {
        nav.gps_bias_sd_m.powi(2)
    } else {
        1e-6
    };
    let p0 = Matrix4::from_diagonal(&Vector4::new(
        sd0 * sd0 + 1e-6,
        sd0 * sd0 + 1e-6,
        bias_var,
        bias_var,
    ));
    let mut h = Matrix2x4::zeros();
    h[(0, 0)] = 1.0;
    h[(1, 1)] = 1.0;
    if nav.gps_bias {
        h[(0, 2)] = 1.0;
        h[(1, 3)] = 1.0;
    }
    let mut f = Nav {
        kf: Kf::new(Vector4::new(e0, n0, 0.0, 0.0), p0),
        cfg,
        h,
    };
    let gate = cfg.gps.gate_nis_per_dof * 2.0;
    let mut steps: Vec<SmootherStep<4>> = Vec::new();
    let mut row_step: Vec<usize> = Vec::with_capacity(states.len());
    let push_step = |steps: &mut Vec<SmootherStep<4>>, kf: &Kf<4>| {
        if smooth {
            steps.push(SmootherStep {
                x: kf.x,
                p: kf.p,
                x_pred: kf.x,
                p_pred: kf.p,
                cross: kf.p,
            });
        }
    };
    let mut consecutive = 0usize;
    let mut gi = gps.partition_point(|g| g.t < states[0].t);
    push_step(&mut steps, &f.kf);
    let record = |out: &mut NavRun, kf: &Kf<4>| {
        out.en.push([kf.x[0], kf.x[1]]);
        out.cov.push([kf.p[(0, 0)], kf.p[(0, 1)], kf.p[(1, 1)]]);
        out.bias.push([kf.x[2], kf.x[3]]);
    };
    for k in 0..states.len() {
        if k > 0 {
            let (a, b) = (&states[k - 1], &states[k]);
            let mut t = a.t;
            // Fixes inside (t_{k-1}, t_k]: predict to each, update.
            while gi < gps.len() && gps[gi].t <= b.t {
                let g = gps[gi];
                gi += 1;
                let before = (f.kf.x, f.kf.p);
                let fm = f.predict(a, b, g.t - t);
                close_step(&mut steps, smooth, before, &fm, &f.kf);
                push_step(&mut steps, &f.kf);
                t = g.t;
                let sd = g.hacc.unwrap_or(cfg.gps.sigma_m).max(0.01);
                let r = Matrix2::identity() * sd * sd;
                let z = Vector2::new(g.e, g.n);
                let mut o = f.kf.update(&z, &f.h, &r, Some(gate));
                if !o.accepted && !o.numerical_failure {
                    consecutive += 1;
                    if consecutive > cfg.gps.max_consecutive_rejects {
                        // Re-acquire: the estimate, not the fixes, is off.
                        let nu = z - f.h * f.kf.x;
                        let extra = nu.norm_squared() + 4.0 * sd * sd;
                        f.kf.p[(0, 0)] += extra;
                        f.kf.p[(1, 1)] += extra;
                        o = f.kf.update(&z, &f.h, &r, None);
                        consecutive = 0;
                    } else {
                        out.rejected.push(g.index);
                    }
                } else if o.accepted {
                    consecutive = 0;
                }
                let s = f.h * f.kf.p * f.h.transpose() + r;
                let ld = s.determinant().max(1e-300).ln();
                out.loglik -= 0.5 * (o.nis.min(gate) + ld);
                if o.accepted {
                    out.used += 1;
                }
                out.innovations.push(Innovation {
                    t: g.t,
                    sensor: "gps",
                    nis: o.nis,
                    dof: 2,
                    accepted: o.accepted,
                });
                if smooth {
                    let last = steps.len() - 1;
                    steps[last].x = f.kf.x;
                    steps[last].p = f.kf.p;
                }
            }
            let before = (f.kf.x, f.kf.p);
            let fm = f.predict(a, b, b.t - t);
            close_step(&mut steps, smooth, before, &fm, &f.kf);
            push_step(&mut steps, &f.kf);
        }
        if smooth {
            row_step.push(steps.len() - 1);
        } else {
            record(&mut out, &f.kf);
        }
    }
    if smooth {
        rts_smooth(&mut steps, |a, b| a - b, |a, b| a + b);
        for &s in &row_step {
            let st = &steps[s];
            out.en.push([st.x[0], st.x[1]]);
            out.cov.push([st.p[(0, 0)], st.p[(0, 1)], st.p[(1, 1)]]);
            out.bias.push([st.x[2], st.x[3]]);
        }
    }
    out
}

/// Completes the last smoother step with the prediction just made from it
/// (linear KF: the cross-covariance is C = P_k Fᵀ).
fn close_step(
    steps: &mut [SmootherStep<4>],
    smooth: bool,
    before: (Vector4<f64>, Matrix4<f64>),
    fm: &Matrix4<f64>,
    kf: &Kf<4>,
) {
    if !smooth {
        return;
    }
    if let Some(last) = steps.last_mut() {
        last.x = before.0;
        last.p = before.1;
        last.x_pred = kf.x;
        last.p_pred = kf.p;
        last.cross = before.1 * fm.transpose();
    }
}
