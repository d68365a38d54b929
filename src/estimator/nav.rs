//! The navigation block (thesis section 3.3.3): a linear KF that dead-reckons
//! the position from the body velocities and heading and corrects it with
//! GPS positions.
//!
//! State x = [e, n, b_e, b_n, δψ, δs, δr] in the ENU plane at the first fix:
//! position, m; the GPS bias of eq. 2.35 as a first-order Gauss–Markov
//! process (correlation time τ, stationary σ_b), selectable; δψ, rad, the
//! error of the dynamics block's heading ψ (true heading = ψ + δψ); and δs,
//! dimensionless, the error of its speed scale (true velocity = (1 + δs) v);
//! δr, rad/s, the error of its yaw rate (used only when unanchored, below).
//! Prediction over dt (the thesis's dead reckoning p ← p + R(ψ) v dt with
//! the errors: p ← p + (1 + δs) R(ψ + δψ) [vx, vy]ᵀ dt, an extended KF
//! linearised at the current δψ, δs estimate),
//! b ← e^{−dt/τ} b, δψ ← e^{−dt/τ_ψ} δψ, δs ← δs + w (a random walk of
//! `process.wheel_scale`², the dynamics' own wheel-scale walk), with
//! Q_p = dt² R diag(σ_vx², σ_vy²) Rᵀ + q² dt I from the dynamics block's own
//! uncertainty.
//!
//! Why the δψ state: the heading error of dead reckoning is not white. It is
//! the dynamics UKF's ψ error, which changes slowly (gyro bias and noise
//! integrated between GPS course updates), so over a distance D the position
//! error grows like D · δψ. Treated as white noise per step (Q ∝ dt² σ_ψ²),
//! it would vanish as dt → 0: through a 30 s GPS outage the position σ grew
//! by 0.04 m over 260 m, where the dynamics' own heading σ (0.39°) alone
//! implies ~0.9 m across track on a 129 m straight leg (test
//! `faults::gps_outage_covariance_reflects_dead_reckoning_drift`). The δψ
//! state is this crate's addition to the thesis's filter. δψ is a
//! Gauss–Markov process whose stationary σ is the dynamics' own σ_ψ(t)
//! (`sd_psi`): Q_ψ = (1 − φ_ψ²) σ_ψ(t_k)² + max(0, σ_ψ(t_k)² − σ_ψ(t_{k−1})²),
//! φ_ψ = e^{−dt/τ_ψ}; the second term follows the dynamics' σ_ψ when it grows
//! (no course updates, e.g. in a GPS outage), fully correlated in time.
//! Position fixes observe δψ through the cross-covariance, as a track does.
//!
//! Why the δs state: in the thesis's cascade the fixes' positions never
//! reach the dynamics block, whose wheel scale is held only by the GPS
//! speed. A receiver without a speed (GGA-only logs, many CSV exports) or
//! with a poor one (phones: lagging by a second) leaves a scale error that
//! dead reckoning turns into a growing along-track error; between fixes 1–2
//! s apart this is metres. The positions see it as distance travelled,
//! fix to fix, so δs makes the scale observable where the fixes are. Its
//! prior σ is [`NavFilter::new`]'s `scale_sd`: small when the dynamics
//! block has its own speed evidence, the wheel scale's prior when not.
//!
//! Why δr, and the unanchored heading: without GPS courses (a GGA-only
//! receiver, `gps.use_course = false`) nothing re-anchors the dynamics'
//! ψ, and its gyro bias is held only by the wheel-speed yaw rate, which a
//! left–right wheel-radius difference of a few 0.01 % biases by
//! 10⁻³ rad/s: the RAV4 minute without its course column drifted 8° in
//! heading. The heading error then does not decorrelate: δψ is a random
//! walk (φ_ψ = 1) driven by δψ̇ = δr, δr a random walk of
//! `process.gyro_bias`² from the prior σ `initial.gyro_bias`, and the
//! positions, which see the heading as the direction of travel, estimate
//! both. The output heading and yaw rate are then ψ + δψ and r + δr. With
//! courses (anchored) δr stays exactly 0 and is not coupled.
//!
//! Update: z = p + b + v with R = hacc² (or the configured σ²) minus the
//! bias variance σ_b² per axis (the fix's error is counted once), gated on
//! NIS per degree of freedom; after `max_consecutive_rejects`
//! rejections in a row the next fix is taken with the position covariance
//! inflated (re-acquisition after an outage or a jump of the vehicle's own
//! estimate). A larger P after an outage widens the gate by itself.
use nalgebra::{Matrix2, SMatrix, SVector, Vector2};

use crate::config::Config;
use crate::estimator::dynamics::{DynState, Innovation};
use crate::estimator::preprocess::GpsIn;
use crate::filter::kf::Kf;
use crate::filter::smoother::{
    second_core, smooth_backward, GainSender, GainStep, Steps, GAIN_THREAD_MIN_STEPS,
};

/// Positions per dynamics state, with what the GPS updates did.
#[derive(Debug, Clone, Default)]
pub struct NavRun {
    /// ENU east, north per state, m.
    pub en: Vec<[f64; 2]>,
    /// Position covariance [ee, en, nn] per state, m².
    pub cov: Vec<[f64; 3]>,
    /// GPS bias per state, m.
    pub bias: Vec<[f64; 2]>,
    /// Speed-scale error δs per state (true velocity = (1 + δs) v).
    pub scale: Vec<f64>,
    /// Heading and yaw-rate corrections per state (all zero when anchored).
    pub heading: Vec<HeadingFix>,
    pub innovations: Vec<Innovation>,
    /// Indices (in the log's GPS stream) of the rejected fixes.
    pub rejected: Vec<usize>,
    /// The points of the states kept for the sensor-error history, with
    /// their row index: the first state of each [`HISTORY_PERIOD_S`] from
    /// the first, and the last (smoothed when the pass is). A streaming
    /// caller drains it after each [`NavFilter::step`] (the last state is
    /// then its own to add).
    pub history: Vec<(usize, NavPoint)>,
}

/// Spacing of the sensor-error history, s: the errors (scale, biases)
/// change over tens of seconds, and an hour's log keeps 3600 points.
pub const HISTORY_PERIOD_S: f64 = 1.0;

/// Keeps the first stamp of each [`HISTORY_PERIOD_S`] from the first one.
#[derive(Debug, Clone, Copy)]
pub struct Decimator {
    next: f64,
}

impl Default for Decimator {
    fn default() -> Self {
        Decimator {
            next: f64::NEG_INFINITY,
        }
    }
}

impl Decimator {
    /// Whether the state at `t` (s, nondecreasing over the calls) is kept.
    pub fn keep(&mut self, t: f64) -> bool {
        if t < self.next {
            return false;
        }
        self.next = if self.next.is_finite() {
            self.next + HISTORY_PERIOD_S * ((t - self.next) / HISTORY_PERIOD_S + 1.0).floor()
        } else {
            t + HISTORY_PERIOD_S
        };
        true
    }
}

/// Number of states: e, n, b_e, b_n, δψ, δs, δr.
const NS: usize = 7;
type Vs = SVector<f64, NS>;
type Ms = SMatrix<f64, NS, NS>;

/// Index of δψ in the state.
const PSI: usize = 4;
/// Index of δs in the state.
const SCALE: usize = 5;
/// Index of δr in the state.
const RATE: usize = 6;

/// Correlation time of the dynamics heading error δψ while the dynamics
/// block has GPS courses, s. The dynamics UKF pulls ψ towards the GPS course
/// at every fix (4–10 Hz) when moving, so its error decorrelates within
/// seconds; without courses (an outage) the growth of its σ_ψ enters Q_ψ as
/// a random walk, fully correlated, whatever τ_ψ. (5 s against 30 s: the
/// same outage consistency, and RAV4 forward position RMS 0.368 m against
/// 0.452 m; a consider-state variant that never learns δψ kept σ 3–5 times
/// the true error in a 30 s outage.)
const HEADING_ERROR_TAU_S: f64 = 5.0;

struct Nav<'a> {
    kf: Kf<NS>,
    cfg: &'a Config,
    h: SMatrix<f64, 2, NS>,
    /// The last dt (s) and its two Gauss–Markov decays (GPS bias, heading
    /// error): dt repeats from one IMU interval to the next, so the two
    /// `exp` calls run only when it changes (same numbers).
    decay: (f64, f64, f64),
    /// The dynamics block has GPS courses: δψ decorrelates (τ_ψ) and δr is
    /// unused; else δψ is a random walk driven by δr (module doc).
    anchored: bool,
}

impl Nav<'_> {
    /// The output point of a state estimate x with covariance p.
    fn point(&self, x: &Vs, p: &Ms) -> NavPoint {
        let sd = |i: usize| p[(i, i)].max(0.0).sqrt();
        NavPoint {
            en: [x[0], x[1]],
            cov: [p[(0, 0)], p[(0, 1)], p[(1, 1)]],
            bias: [x[2], x[3]],
            scale: x[SCALE],
            heading: self.heading_fix(x, p),
            sd_bias: [sd(2), sd(3)],
            sd_scale: sd(SCALE),
            sd_dr: if self.anchored { 0.0 } else { sd(RATE) },
        }
    }

    fn heading_fix(&self, x: &Vs, p: &Ms) -> HeadingFix {
        if self.anchored {
            HeadingFix::default()
        } else {
            HeadingFix {
                dpsi: x[PSI],
                var: p[(PSI, PSI)].max(0.0),
                dr: x[RATE],
            }
        }
    }

    /// Predicts over dt; returns the transition matrix F used.
    fn predict(&mut self, a: &DynState, b: &DynState, dt: f64) -> Ms {
        if dt <= 0.0 {
            return Ms::identity();
        }
        // Mid-interval velocity and heading.
        let psi = a.psi + 0.5 * crate::geo::wrap_pi(b.psi - a.psi);
        let (vx, vy) = (0.5 * (a.vx + b.vx), 0.5 * (a.vy + b.vy));
        let v = Vector2::new(vx, vy);
        // Extended KF: the step p ← p + (1 + δs) R(ψ + δψ + ½ δr dt) v dt
        // linearised at the current estimate, not at δψ = δs = 0. Unanchored,
        // δψ reaches degrees (the dynamics' heading drifts), and the
        // first-order term at 0 moves the track along its normal only: its
        // along-track shortfall 1 − cos δψ (0.15 % of the distance at 3°)
        // drifts with δψ, and the GPS bias states took it up as a metre of
        // along-track offset on the RAV4 minute without courses.
        let x = &self.kf.x;
        let rate_arm = if self.anchored { 0.0 } else { 0.5 * dt };
        let psi_hat = psi + x[PSI] + rate_arm * x[RATE];
        let k = 1.0 + x[SCALE];
        let (s, c) = psi_hat.sin_cos();
        let rot = Matrix2::new(c, -s, s, c);
        let d = rot * v * dt;
        let dpsi = Matrix2::new(-s, -c, c, -s) * v * dt * k;
        // f(x̂) − F x̂ for the position rows: the step at the estimate minus
        // its linear part.
        let lin = dpsi * (x[PSI] + rate_arm * x[RATE]) + d * x[SCALE];
        let step = d * k - lin;
        let sv = Matrix2::new(a.sd_vx.powi(2), 0.0, 0.0, a.sd_vy.powi(2));
        let qn = self.cfg.nav.position_noise.powi(2) * dt;
        let qp = rot * sv * rot.transpose() * dt * dt + Matrix2::identity() * qn;
        let nav = &self.cfg.nav;
        if self.decay.0.to_bits() != dt.to_bits() {
            self.decay = (
                dt,
                (-dt / nav.gps_bias_tau_s).exp(),
                (-dt / HEADING_ERROR_TAU_S).exp(),
            );
        }
        let (_, phi, mut phi_psi) = self.decay;
        if !self.anchored {
            phi_psi = 1.0;
        }
        let qb = if nav.gps_bias {
            nav.gps_bias_sd_m.powi(2) * (1.0 - phi * phi)
        } else {
            0.0
        };
        // δψ: Gauss–Markov with the dynamics' σ_ψ as its stationary σ.
        let (va, vb) = (a.sd_psi.powi(2), b.sd_psi.powi(2));
        let q_psi = (1.0 - phi_psi * phi_psi) * vb + (vb - va).max(0.0);
        let mut f = Ms::identity();
        f[(2, 2)] = phi;
        f[(3, 3)] = phi;
        f[(0, PSI)] = dpsi[0];
        f[(1, PSI)] = dpsi[1];
        f[(PSI, PSI)] = phi_psi;
        f[(0, SCALE)] = d[0];
        f[(1, SCALE)] = d[1];
        if !self.anchored {
            // δψ(t + dt) = δψ + δr dt; its effect on p over the step, half.
            f[(PSI, RATE)] = dt;
            f[(0, RATE)] = rate_arm * dpsi[0];
            f[(1, RATE)] = rate_arm * dpsi[1];
        }
        let mut q = Ms::zeros();
        q.fixed_view_mut::<2, 2>(0, 0).copy_from(&qp);
        q[(2, 2)] = qb;
        q[(3, 3)] = qb;
        q[(PSI, PSI)] = q_psi;
        q[(SCALE, SCALE)] = self.cfg.process.wheel_scale.powi(2) * dt;
        if !self.anchored {
            q[(RATE, RATE)] = self.cfg.process.gyro_bias.powi(2) * dt;
        }
        let mut u = Vs::zeros();
        u[0] = step[0];
        u[1] = step[1];
        self.kf.predict(&f, &u, &q);
        f
    }
}

/// The navigation KF's output at one dynamics state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavPoint {
    /// ENU east, north, m.
    pub en: [f64; 2],
    /// Position covariance [ee, en, nn], m².
    pub cov: [f64; 3],
    /// GPS bias, m.
    pub bias: [f64; 2],
    /// Speed-scale error δs (true velocity = (1 + δs) v).
    pub scale: f64,
    /// Heading error δψ (rad), its variance (rad²) and the yaw-rate error δr
    /// (rad/s): true heading = ψ + δψ, true yaw rate = r + δr. Zero when
    /// anchored (see the module doc).
    pub heading: HeadingFix,
    /// 1-σ of `bias` (m), of `scale` and of the yaw-rate error δr (rad/s;
    /// 0 when anchored).
    pub sd_bias: [f64; 2],
    pub sd_scale: f64,
    pub sd_dr: f64,
}

/// The navigation KF's correction of the dynamics' heading and yaw rate.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HeadingFix {
    /// Heading error δψ, rad.
    pub dpsi: f64,
    /// Variance of ψ + δψ, rad².
    pub var: f64,
    /// Yaw-rate error δr, rad/s.
    pub dr: f64,
}

/// The navigation KF driven one dynamics state at a time: the loop of
/// [`filter_pass`] as an online filter ([`filter_pass`] is a loop over it, so both give the
/// same numbers). [`NavFilter::step`] takes the next dynamics state with the
/// fixes not yet used whose stamps are ≤ its own; the forward point comes
/// back at once. Innovations and rejected fixes gather in [`NavFilter::out`]
/// (a streaming caller drains `innovations`).
pub struct NavFilter<'a> {
    f: Nav<'a>,
    smooth: bool,
    gate: f64,
    consecutive: usize,
    /// The previous dynamics state (None before the first).
    prev: Option<DynState>,
    /// The smoother's closed steps (spilled to a temporary file on a long
    /// pass, `cfg.spill`) and the open one (the current state, closed by the
    /// next prediction).
    steps: Steps<NS>,
    open: Option<GainStep<NS>>,
    /// Steps closed so far, and the gain thread they go to instead of
    /// `steps` when the pass has one ([`forward`]).
    closed: usize,
    gains: Option<GainSender<Closed>>,
    row_step: Vec<usize>,
    /// The history's decimation, the rows it keeps when smoothing (the
    /// smoothed points are known only at the end), the rows so far and the
    /// last forward point.
    decim: Decimator,
    keep_rows: Vec<usize>,
    rows: usize,
    last: Option<NavPoint>,
    /// Innovations, rejected fixes, log-likelihood, fixes used (and, after
    /// [`NavFilter::finish`] with smoothing, the smoothed positions).
    pub out: NavRun,
}

impl<'a> NavFilter<'a> {
    /// A filter starting at the first fix's position `first_fix` (ENU, m;
    /// None: no GPS in the log, start at 0 with σ 0) with the first dynamics
    /// state's heading σ, the prior σ of the speed-scale error `scale_sd`
    /// (dimensionless; 0 without fixes); `capacity`: dynamics states, for
    /// the smoother (above `cfg.spill`'s threshold it spills; the error:
    /// its temporary file cannot be created).
    pub fn new(
        cfg: &'a Config,
        smooth: bool,
        first_fix: Option<(f64, f64)>,
        first_sd_psi: f64,
        scale_sd: f64,
        anchored: bool,
        capacity: usize,
    ) -> crate::error::Result<Self> {
        let nav = &cfg.nav;
        let (e0, n0) = first_fix.unwrap_or((0.0, 0.0));
        let sd0 = if first_fix.is_none() {
            0.0
        } else {
            nav.initial_sd_m
        };
        let bias_var = if nav.gps_bias {
            nav.gps_bias_sd_m.powi(2)
        } else {
            1e-6
        };
        let p0 = Ms::from_diagonal(&Vs::from([
            sd0 * sd0 + 1e-6,
            sd0 * sd0 + 1e-6,
            bias_var,
            bias_var,
            first_sd_psi.powi(2),
            if first_fix.is_none() {
                0.0
            } else {
                scale_sd * scale_sd
            },
            if first_fix.is_none() || anchored {
                0.0
            } else {
                cfg.initial.gyro_bias.powi(2)
            },
        ]));
        let mut h = SMatrix::<f64, 2, NS>::zeros();
        h[(0, 0)] = 1.0;
        h[(1, 1)] = 1.0;
        if nav.gps_bias {
            h[(0, 2)] = 1.0;
            h[(1, 3)] = 1.0;
        }
        let mut nf = NavFilter {
            f: Nav {
                kf: Kf::new(Vs::from([e0, n0, 0.0, 0.0, 0.0, 0.0, 0.0]), p0),
                cfg,
                h,
                decay: (f64::NAN, 1.0, 1.0),
                anchored,
            },
            smooth,
            gate: cfg.gps.gate_nis_per_dof * 2.0,
            consecutive: 0,
            prev: None,
            steps: if smooth {
                Steps::new(&cfg.spill, capacity + 1)?
            } else {
                Steps::none()
            },
            open: None,
            closed: 0,
            gains: None,
            row_step: Vec::new(),
            decim: Decimator::default(),
            keep_rows: Vec::new(),
            rows: 0,
            last: None,
            out: NavRun::default(),
        };
        if smooth {
            nf.row_step.reserve_exact(capacity);
        }
        nf.push_step();
        Ok(nf)
    }

    fn push_step(&mut self) {
        if self.smooth {
            let kf = &self.f.kf;
            if let Some(done) = self.open.replace(GainStep::last(&kf.x, &kf.p)) {
                self.steps.push(done);
                self.closed += 1;
            }
        }
    }

    /// Completes the open smoother step with the prediction just made from
    /// `before` = (x_k, P_k) with the transition `fm` (linear KF: the
    /// cross-covariance is C = P_k Fᵀ), or hands it to the gain thread.
    fn close_step(&mut self, before: (Vs, Ms), fm: &Ms) {
        if !self.smooth {
            return;
        }
        let kf = &self.f.kf;
        match &mut self.gains {
            Some(g) => {
                if self.open.take().is_some() {
                    g.push((before.0, before.1, kf.x, kf.p, *fm));
                    self.closed += 1;
                }
            }
            None => {
                if let Some(last) = self.open.as_mut() {
                    *last = gain_of((before.0, before.1, kf.x, kf.p, *fm));
                }
            }
        }
    }

    /// The next dynamics state `b` with the fixes (shifted by the latency, in
    /// time order) not yet used whose stamps are ≤ `b.t`; for the first
    /// state, fixes are ignored (the batch [`filter_pass`] skips fixes before it).
    /// Returns the filtered point at `b` (None when smoothing).
    pub fn step<'g>(
        &mut self,
        b: &DynState,
        fixes: impl IntoIterator<Item = &'g GpsIn>,
    ) -> Option<NavPoint> {
        let cfg = self.f.cfg;
        let nav = &cfg.nav;
        let gate = self.gate;
        let smooth = self.smooth;
        if let Some(a) = self.prev {
            let a = &a;
            let mut t = a.t;
            // Fixes inside (t_{k-1}, t_k]: predict to each, update.
            for g in fixes {
                let before = (self.f.kf.x, self.f.kf.p);
                let fm = self.f.predict(a, b, g.t - t);
                self.close_step(before, &fm);
                self.push_step();
                t = g.t;
                let f = &mut self.f;
                let out = &mut self.out;
                let sd = fix_sd(g.hacc, &cfg.gps);
                let r = Matrix2::identity() * white_var(sd, nav);
                let z = Vector2::new(g.e, g.n);
                let mut o = f.kf.update(&z, &f.h, &r, Some(gate));
                if !o.accepted && !o.numerical_failure {
                    self.consecutive += 1;
                    if self.consecutive > cfg.gps.max_consecutive_rejects {
                        // Re-acquire: the estimate, not the fixes, is off.
                        let nu = z - f.h * f.kf.x;
                        let extra = nu.norm_squared() + 4.0 * sd * sd;
                        f.kf.p[(0, 0)] += extra;
                        f.kf.p[(1, 1)] += extra;
                        o = f.kf.update(&z, &f.h, &r, None);
                        self.consecutive = 0;
                    } else {
                        out.rejected.push(g.index);
                    }
                } else if o.accepted {
                    self.consecutive = 0;
                }
                out.innovations
                    .push(Innovation::of_update(g.t, "gps", 2, &o));
            }
            let before = (self.f.kf.x, self.f.kf.p);
            let fm = self.f.predict(a, b, b.t - t);
            self.close_step(before, &fm);
            self.push_step();
        }
        self.prev = Some(*b);
        let row = self.rows;
        self.rows += 1;
        let keep = self.decim.keep(b.t);
        if smooth {
            // The open step's index.
            self.row_step.push(self.closed);
            if keep {
                self.keep_rows.push(row);
            }
            None
        } else {
            let p = self.f.point(&self.f.kf.x, &self.f.kf.p);
            if keep {
                self.out.history.push((row, p));
            }
            self.last = Some(p);
            Some(p)
        }
    }

    /// Ends the pass: with smoothing, runs the RTS pass and fills the
    /// positions of [`NavRun`]; returns it. The error: a spilled pass whose
    /// temporary file could not be written or read back.
    pub fn finish(self) -> crate::error::Result<NavRun> {
        let mut cols = Columns::filled(if self.smooth { self.row_step.len() } else { 0 });
        let smooth = self.smooth;
        let mut out = self.finish_with(|r, p, _| cols.set(r, p))?;
        if smooth {
            cols.into_run(&mut out);
        }
        Ok(out)
    }

    /// [`NavFilter::finish`], handing each smoothed point to
    /// `emit(row, point, kept)` from the last row to the first instead of
    /// filling the per-state outputs of [`NavRun`] (left empty); `kept`:
    /// the point is also in the history. Without smoothing `emit` is not
    /// called (the points came from [`NavFilter::step`]).
    pub fn finish_with(
        mut self,
        mut emit: impl FnMut(usize, &NavPoint, bool),
    ) -> crate::error::Result<NavRun> {
        if self.smooth {
            if let Some(done) = self.open.take() {
                self.steps.push(done);
            }
            let steps = std::mem::replace(&mut self.steps, Steps::none());
            let n = self.row_step.len();
            if n > 0 && self.keep_rows.last() != Some(&(n - 1)) {
                self.keep_rows.push(n - 1);
            }
            let keep = &mut self.keep_rows;
            let out = &mut self.out;
            // The rows point at nondecreasing steps, which come last first.
            let (rows, f) = (&self.row_step, &self.f);
            let mut r = n;
            smooth_backward(
                steps,
                |a, b| a - b,
                |a, b| a + b,
                |k, st| {
                    while r > 0 && rows[r - 1] == k {
                        r -= 1;
                        let p = f.point(&st.x, &st.a);
                        let kept = keep.last() == Some(&r);
                        if kept {
                            keep.pop();
                            out.history.push((r, p));
                        }
                        emit(r, &p, kept);
                    }
                },
            )?;
            self.out.history.reverse();
        } else if let Some(p) = self.last {
            let last = self.rows - 1;
            if self.out.history.last().map(|h| h.0) != Some(last) {
                self.out.history.push((last, p));
            }
        }
        Ok(self.out)
    }
}

/// Runs the navigation KF over the dynamics states with GPS fixes already
/// shifted by the latency, with the prior σ `scale_sd` of the speed-scale
/// error (see [`NavFilter::new`]); with `smooth`, the RTS backward pass
/// follows. A loop of [`NavFilter`]. The error: a spilled smoother whose
/// temporary file could not be written ([`crate::spill`]).
pub fn filter_pass(
    states: &[DynState],
    gps: &[GpsIn],
    cfg: &Config,
    scale_sd: f64,
    smooth: bool,
) -> crate::error::Result<NavRun> {
    filter_pass_keeping(states, gps, cfg, scale_sd, smooth, true)
}

/// [`filter_pass`]; a forward pass (`smooth` false) without `points` keeps
/// no per-state outputs (`en`, `cov`, `bias`, `scale`, `heading` empty):
/// the innovations and the history are all a caller scoring the fixes
/// reads, and on a long log the outputs are a large part of the memory.
pub fn filter_pass_keeping(
    states: &[DynState],
    gps: &[GpsIn],
    cfg: &Config,
    scale_sd: f64,
    smooth: bool,
    points: bool,
) -> crate::error::Result<NavRun> {
    if states.is_empty() {
        return Ok(NavRun::default());
    }
    let keep = !smooth && points;
    let thread = gain_thread(smooth, states.len());
    let each = states.iter().copied();
    let (f, cols) = forward(
        each,
        &states[0],
        states.len(),
        gps,
        cfg,
        scale_sd,
        (smooth, keep, thread),
    )?;
    let mut out = f.finish()?;
    if keep {
        cols.into_run(&mut out);
    }
    Ok(out)
}

/// The dynamics states a smoothed navigation pass reads: held, or, on a
/// long log, in the temporary file the dynamics backward pass wrote them
/// to (the last first).
pub enum StatesIn {
    Held(Vec<DynState>),
    Spilled(crate::spill::Spilled<DynState>),
}

impl StatesIn {
    /// Number of states.
    pub fn len(&self) -> usize {
        match self {
            StatesIn::Held(v) => v.len(),
            StatesIn::Spilled(s) => s.len(),
        }
    }

    /// Whether there is no state.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A smoothed [`filter_pass`] that hands each smoothed point with its
/// dynamics state to `emit(state, point, kept)`, from the last state to the
/// first ([`NavFilter::finish_with`]), instead of keeping the per-state
/// outputs. Held states it owns and frees behind it every `release_every`
/// states, so that what `emit` makes of them (the output rows) takes their
/// place in memory instead of adding to it; spilled ones it reads forward
/// for the filter and as written for the backward pass, a block at a time.
pub fn smoothed_pass_emitting(
    states: StatesIn,
    gps: &[GpsIn],
    cfg: &Config,
    scale_sd: f64,
    release_every: usize,
    mut emit: impl FnMut(&DynState, &NavPoint, bool),
) -> crate::error::Result<NavRun> {
    if states.is_empty() {
        return Ok(NavRun::default());
    }
    let n = states.len();
    let thread = gain_thread(true, n);
    let modes = (true, false, thread);
    match states {
        StatesIn::Held(mut states) => {
            let each = states.iter().copied();
            let (f, _) = forward(each, &states[0], n, gps, cfg, scale_sd, modes)?;
            f.finish_with(|r, p, kept| {
                if let Some(s) = states.get(r) {
                    emit(s, p, kept);
                }
                if r % release_every.max(1) == 0 {
                    states.truncate(r);
                    states.shrink_to_fit();
                }
            })
        }
        StatesIn::Spilled(spilled) => {
            let modes = (true, thread);
            let Some(f) = forward_spilled(&spilled, gps, cfg, scale_sd, modes, &mut |_, _| {})?
            else {
                return Ok(NavRun::default());
            };
            // The backward pass asks for the states last first: read as
            // written, in step with it.
            let mut failed = None;
            let mut written = spilled.as_written();
            let (mut at, mut current) = (n, None);
            let run = f.finish_with(|r, p, kept| {
                while at > r {
                    at -= 1;
                    current = match written.next() {
                        Some(Ok(s)) => Some(s),
                        Some(Err(e)) => {
                            failed.get_or_insert(e);
                            None
                        }
                        None => None,
                    };
                }
                if let Some(s) = &current {
                    emit(s, p, kept);
                }
            })?;
            match failed {
                Some(e) => Err(e),
                None => Ok(run),
            }
        }
    }
}

/// [`filter_pass_keeping`] forward over states spilled in time order (a
/// long log's forward pass), read a block at a time: the same numbers.
/// Each state is handed to `emit` with its navigation point as the filter
/// makes it, in time order (a long forward run's rows, written as they are
/// made); the run keeps no per-state outputs.
pub fn forward_pass_in_order(
    states: &crate::spill::Spilled<DynState>,
    gps: &[GpsIn],
    cfg: &Config,
    scale_sd: f64,
    emit: &mut dyn FnMut(&DynState, &NavPoint),
) -> crate::error::Result<NavRun> {
    let modes = (false, gain_thread(false, states.len()));
    match forward_spilled(states, gps, cfg, scale_sd, modes, emit)? {
        Some(f) => f.finish(),
        None => Ok(NavRun::default()),
    }
}

/// [`forward_with`] over states in a temporary file, read in time order;
/// None when there is none.
fn forward_spilled<'a>(
    states: &crate::spill::Spilled<DynState>,
    gps: &[GpsIn],
    cfg: &'a Config,
    scale_sd: f64,
    modes: (bool, bool),
    sink: &mut dyn FnMut(&DynState, &NavPoint),
) -> crate::error::Result<Option<NavFilter<'a>>> {
    let Some(first) = states.in_time_order().next().transpose()? else {
        return Ok(None);
    };
    let n = states.len();
    let run = states.read_in_time_order(|each| {
        forward_with(each, &first, n, gps, cfg, scale_sd, modes, sink)
    })?;
    run.map(Some)
}

/// Whether a pass over `n` states forms its smoother gains on a second thread.
fn gain_thread(smooth: bool, n: usize) -> bool {
    smooth && n >= GAIN_THREAD_MIN_STEPS && second_core()
}

/// The forward loop of [`filter_pass`] over non-empty `states`: the filter
/// after the last state and, when `keep`, its forward points in order;
/// `thread`: a smoothed pass forms its gains on a second thread.
fn forward<'a>(
    states: impl Iterator<Item = DynState>,
    first: &DynState,
    n: usize,
    gps: &[GpsIn],
    cfg: &'a Config,
    scale_sd: f64,
    (smooth, keep, thread): (bool, bool, bool),
) -> crate::error::Result<(NavFilter<'a>, Columns)> {
    let mut cols = Columns::default();
    if keep {
        cols.reserve(n);
    }
    let mut sink = |_: &DynState, p: &NavPoint| {
        if keep {
            cols.push(p);
        }
    };
    let f = forward_with(
        states,
        first,
        n,
        gps,
        cfg,
        scale_sd,
        (smooth, thread),
        &mut sink,
    )?;
    Ok((f, cols))
}

/// [`forward`], each state handed to `sink` with its navigation point as
/// the filter makes it, in time order.
#[allow(clippy::too_many_arguments)]
fn forward_with<'a>(
    mut states: impl Iterator<Item = DynState>,
    first: &DynState,
    n: usize,
    gps: &[GpsIn],
    cfg: &'a Config,
    scale_sd: f64,
    (smooth, thread): (bool, bool),
    sink: &mut dyn FnMut(&DynState, &NavPoint),
) -> crate::error::Result<NavFilter<'a>> {
    let mut gps: Vec<GpsIn> = gps.to_vec();
    gps.sort_by(|a, b| a.t.total_cmp(&b.t));
    let mut f = NavFilter::new(
        cfg,
        smooth,
        gps.first().map(|g| (g.e, g.n)),
        first.sd_psi,
        scale_sd,
        heading_anchored(cfg, gps.iter().any(|g| g.course.is_some())),
        n,
    )?;
    let mut gi = gps.partition_point(|g| g.t < first.t);
    let mut feed = |f: &mut NavFilter<'a>| {
        for (k, b) in states.by_ref().enumerate() {
            let lo = gi;
            if k > 0 {
                while gi < gps.len() && gps[gi].t <= b.t {
                    gi += 1;
                }
            }
            if let Some(p) = f.step(&b, &gps[lo..gi]) {
                sink(&b, &p);
            }
        }
    };
    // A smoothed pass forms its smoother gains (a Cholesky factorisation,
    // two triangular solves and products per prediction) on a second
    // thread, beside the filter: the same arithmetic, so the same numbers.
    if thread {
        std::thread::scope(|scope| {
            let (tx, rx) = std::sync::mpsc::sync_channel::<Vec<Closed>>(2);
            let mut steps = std::mem::replace(&mut f.steps, Steps::none());
            let worker = scope.spawn(move || {
                for chunk in rx {
                    for c in chunk {
                        steps.push(gain_of(c));
                    }
                }
                steps
            });
            f.gains = Some(GainSender::new(tx));
            feed(&mut f);
            if let Some(mut g) = f.gains.take() {
                g.flush();
            }
            f.steps = worker
                .join()
                .unwrap_or_else(|e| std::panic::resume_unwind(e));
        });
    } else {
        feed(&mut f);
    }
    Ok(f)
}

/// The per-state outputs of a pass, one column per quantity.
#[derive(Debug, Default)]
struct Columns {
    en: Vec<[f64; 2]>,
    cov: Vec<[f64; 3]>,
    bias: Vec<[f64; 2]>,
    scale: Vec<f64>,
    heading: Vec<HeadingFix>,
}

impl Columns {
    /// `n` zero entries, to be set by row.
    fn filled(n: usize) -> Self {
        Columns {
            en: vec![[0.0; 2]; n],
            cov: vec![[0.0; 3]; n],
            bias: vec![[0.0; 2]; n],
            scale: vec![0.0; n],
            heading: vec![HeadingFix::default(); n],
        }
    }

    fn reserve(&mut self, n: usize) {
        self.en.reserve_exact(n);
        self.cov.reserve_exact(n);
        self.bias.reserve_exact(n);
        self.scale.reserve_exact(n);
        self.heading.reserve_exact(n);
    }

    fn push(&mut self, p: &NavPoint) {
        self.en.push(p.en);
        self.cov.push(p.cov);
        self.bias.push(p.bias);
        self.scale.push(p.scale);
        self.heading.push(p.heading);
    }

    fn set(&mut self, r: usize, p: &NavPoint) {
        self.en[r] = p.en;
        self.cov[r] = p.cov;
        self.bias[r] = p.bias;
        self.scale[r] = p.scale;
        self.heading[r] = p.heading;
    }

    fn into_run(self, out: &mut NavRun) {
        out.en = self.en;
        out.cov = self.cov;
        out.bias = self.bias;
        out.scale = self.scale;
        out.heading = self.heading;
    }
}

/// Whether the dynamics block's heading is anchored by GPS courses: the
/// configuration uses them (`gps.use_course`) and the log `has_course`.
/// Without, the navigation KF estimates the heading error (module doc).
pub fn heading_anchored(cfg: &Config, has_course: bool) -> bool {
    cfg.gps.use_course && has_course
}

/// A fix's whole 1-σ error per axis, m: its `hacc` times `gps.hacc_scale`,
/// else `gps.sigma_m`; at least 1 cm.
pub fn fix_sd(hacc: Option<f64>, gps: &crate::config::GpsConfig) -> f64 {
    hacc.map_or(gps.sigma_m, |h| h * gps.hacc_scale).max(0.01)
}

/// Variance of the white part of a fix's error per axis, m²: `sd` (hacc or
/// `gps.sigma_m`) is the fix's whole 1-σ error, and the part the Gauss–Markov
/// bias states carry (σ_b²) is not counted twice; at least (0.2 sd)².
fn white_var(sd: f64, nav: &crate::config::NavConfig) -> f64 {
    let sb2 = if nav.gps_bias {
        nav.gps_bias_sd_m.powi(2)
    } else {
        0.0
    };
    (sd * sd - sb2).max(0.04 * sd * sd)
}

/// A smoothed pass's closed step before its gain is formed: x_k, P_k,
/// x_{k+1|k}, P_{k+1|k} and the transition F.
type Closed = (Vs, Ms, Vs, Ms, Ms);

/// The gain step of a closed step (linear KF: C = P_k Fᵀ).
fn gain_of((x, p, x_pred, p_pred, fm): Closed) -> GainStep<NS> {
    GainStep::new(&x, &p, &x_pred, &p_pred, &(p * fm.transpose()))
}

#[cfg(test)]
mod white_var_tests {
    use super::*;

    /// hacc is the whole error: with a 1 m bias modelled, a 2.5 m fix keeps
    /// 6.25 − 1 = 5.25 m² of white noise; never less than (0.2 hacc)²; without
    /// bias states, all of it.
    #[test]
    fn the_bias_variance_is_not_counted_twice() {
        let mut nav = crate::config::NavConfig {
            gps_bias: true,
            gps_bias_sd_m: 1.0,
            ..Default::default()
        };
        assert!((white_var(2.5, &nav) - 5.25).abs() < 1e-12);
        assert!((white_var(0.5, &nav) - 0.01).abs() < 1e-12);
        nav.gps_bias = false;
        assert!((white_var(2.5, &nav) - 6.25).abs() < 1e-12);
    }
}

#[cfg(test)]
mod extended_tests {
    use super::*;

    /// Without courses the dynamics' heading drifts by degrees and δψ
    /// carries it. The car drives north at 15 m/s for 60 s; the dynamics'
    /// heading is off by δψ(t) = 0.05 + 0.002 t rad (2.9° → 9.7°, a gyro
    /// bias of 0.002 rad/s), and noise-free fixes at 10 Hz (hacc 0.3 m) lie
    /// on the true track. Dead reckoning at the estimated heading ψ + δψ̂
    /// then matches the fixes; linearised at δψ = 0 instead, each step
    /// falls short along the track by 1 − cos δψ (0.1 % to 1.4 %, a
    /// changing rate of up to 0.2 m/s that neither the constant-scale δs
    /// nor the fixes' σ covers). Bounds: the smoothed track within 0.1 m
    /// of the truth (a third of the fixes' σ, which 600 exact fixes
    /// average far below) and the final δψ within 0.2° of its true value.
    #[test]
    fn a_degrees_off_heading_leaves_no_along_track_error() {
        let mut cfg = Config::default();
        cfg.gps.use_course = false;
        let dpsi = |t: f64| 0.05 + 0.002 * t;
        let north = std::f64::consts::FRAC_PI_2;
        let states: Vec<DynState> = (0..=6000)
            .map(|k| {
                let t = k as f64 * 0.01;
                DynState {
                    t,
                    vx: 15.0,
                    psi: north - dpsi(t),
                    sd_vx: 0.02,
                    sd_vy: 0.01,
                    sd_r: 0.001,
                    sd_psi: 0.2,
                    wheel_scale: 1.0,
                    ..DynState::default()
                }
            })
            .collect();
        let gps: Vec<GpsIn> = (0..=600)
            .map(|i| {
                let t = i as f64 * 0.1;
                GpsIn {
                    t,
                    index: i,
                    e: 0.0,
                    n: 15.0 * t,
                    course: None,
                    speed: None,
                    hacc: Some(0.3),
                }
            })
            .collect();
        let out =
            filter_pass(&states, &gps, &cfg, cfg.initial.wheel_scale, true).expect("in memory");
        let mut sum2 = 0.0;
        for (s, p) in states.iter().zip(&out.en) {
            sum2 += p[0].powi(2) + (p[1] - 15.0 * s.t).powi(2);
        }
        let rms = (sum2 / states.len() as f64).sqrt();
        assert!(rms < 0.1, "track RMS {rms} m");
        let last = out.heading.last().unwrap();
        let err = (last.dpsi - dpsi(60.0)).to_degrees();
        assert!(err.abs() < 0.2, "δψ off by {err}°");
    }

    /// The smoothed points handed out by [`smoothed_pass_emitting`], last
    /// first, with the states freed behind them every 7, are the columns
    /// and the history of [`filter_pass`] bit for bit, each with its own
    /// state; in memory and with the smoother spilled. A curving drive with
    /// wavy fixes, so that every output moves.
    #[test]
    fn emitted_smoothed_points_are_the_filter_pass_columns() {
        let base = DynState {
            sd_vx: 0.02,
            sd_vy: 0.01,
            sd_r: 0.001,
            sd_psi: 0.05,
            wheel_scale: 1.0,
            ..DynState::default()
        };
        let wave = |t: f64, a: f64, w: f64| a * (w * t).sin();
        let states: Vec<DynState> = (0..=3000)
            .map(|k| k as f64 * 0.01)
            .map(|t| DynState {
                t,
                vx: 10.0 + wave(t, 1.0, 0.3),
                vy: wave(t + 3.0, 0.1, 0.5),
                r: wave(t, 0.05, 0.2),
                psi: wave(t, 0.4, 0.1),
                ..base
            })
            .collect();
        let gps: Vec<GpsIn> = (0..=300)
            .map(|i| (i, i as f64 * 0.1))
            .map(|(index, t)| GpsIn {
                t,
                index,
                e: 10.0 * t + wave(t, 1.0, 1.3),
                n: wave(t, 2.0 * t, 0.1),
                course: (index % 2 == 0).then_some(0.3),
                speed: None,
                hacc: Some(0.5 + 0.1 * (index % 3) as f64),
            })
            .collect();
        for above in [None, Some(0)] {
            let cfg = Config {
                spill: crate::spill::SpillPolicy { above_steps: above },
                ..Config::default()
            };
            let want = filter_pass(&states, &gps, &cfg, 0.01, true).expect("a pass");
            // The gains formed on a second thread or not: the same numbers.
            for thread in [false, true] {
                let each = states.iter().copied();
                let n = states.len();
                let modes = (true, false, thread);
                let (f, _) = forward(each, &states[0], n, &gps, &cfg, 0.01, modes).unwrap();
                let r = f.finish().expect("a pass");
                let same = (&r.en, &r.cov, &r.scale, &r.innovations);
                assert_eq!(same, (&want.en, &want.cov, &want.scale, &want.innovations));
            }
            let mut got = Vec::new();
            let mut kept = Vec::new();
            let run = smoothed_pass_emitting(
                StatesIn::Held(states.clone()),
                &gps,
                &cfg,
                0.01,
                7,
                |s, p, k| {
                    got.push((s.t, *p));
                    if k {
                        kept.push(s.t);
                    }
                },
            )
            .expect("a pass");
            assert_eq!(got.len(), states.len());
            for (i, (t, p)) in got.iter().rev().enumerate() {
                assert_eq!(t.to_bits(), states[i].t.to_bits(), "state {i}");
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&p.en), bits(&want.en[i]), "en {i}");
                assert_eq!(bits(&p.cov), bits(&want.cov[i]), "cov {i}");
                assert_eq!(p.scale.to_bits(), want.scale[i].to_bits(), "scale {i}");
                assert_eq!(p.heading, want.heading[i], "heading {i}");
            }
            let hist: Vec<f64> = want.history.iter().map(|h| states[h.0].t).collect();
            kept.reverse();
            assert_eq!(kept, hist, "the history's states");
            assert_eq!(run.history, want.history);
            assert_eq!(run.rejected, want.rejected);
            assert_eq!(run.innovations, want.innovations);
            assert!(run.en.is_empty(), "no columns kept");
        }
    }
}
