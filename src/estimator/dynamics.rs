//! The dynamics block (thesis section 3.3.2): a UKF over the vehicle model.
//!
//! Two state layouts share one event loop:
//! - [`FullModel`] (rcv-est's default), x = [vx, vy, r, ψ, b_g, b_ay, k_w]:
//!   vx is a state (random walk) measured by each wheel's hub speed
//!   h_i = v_hub,i(vx, vy, r, δ_i) / k_w, where k_w is the wheel scale
//!   (effective rolling radius over the nominal, eq. 2.31); the gyro reads
//!   r + b_g, the lateral accelerometer a_y(x, δ) + b_ay (mounting tilt,
//!   eq. 2.32); the GPS course measures ψ + β and the GPS speed √(vx²+vy²).
//! - [`ThesisModel`], x = [vy, r, ψ]: vx is an input from the wheel speeds
//!   (eq. 3.5, optionally 3.4); the GPS course is taken as the heading ψ.
//!
//! The loop is multi-rate (lecture notes 9-1): it predicts to each IMU
//! sample's and each GPS fix's own time stamp and updates with that
//! measurement only. Wheel and steering samples do not get a prediction of
//! their own when the next IMU sample (or fix) follows within
//! [`HOLD_MAX_S`]: a steering change inside an interval enters that
//! interval's prediction as the time average of the held angles (the same
//! ∫δ dt as the piecewise-constant input, one prediction instead of two),
//! and a wheel sample is applied as an update at the nearer of the last and
//! the next prediction's stamps (a time offset of at most half an IMU
//! period, 5 ms at 100 Hz, zero on average). On the bundled RAV4 log
//! (89 Hz wheels) this moved the position RMS from 0.383 to 0.411 m forward
//! and from 0.568 to 0.587 m smoothed; applying every sample at the next
//! stamp instead (a 0–10 ms delay) gave 0.444 m forward. The simulated
//! scenarios (`eval --seeds 1-3`) did not change beyond ±0.5 %. Across a
//! longer gap (no IMU sample or fix within [`HOLD_MAX_S`]) wheel and
//! steering samples are processed at their own stamps, as before. This
//! halves the predictions per IMU step (1.87 → 1.04 on a 100 Hz log with
//! 33 Hz wheels and 50 Hz steering).
//!
//! A sensor error that is not selected is frozen (its variance kept at
//! 1e-12, no process noise), so it stays at its nominal value.
use std::cell::Cell;

use nalgebra::{SMatrix, SVector, Vector1, Vector4};

use crate::config::{Config, Method, VxMethod};
use crate::estimator::preprocess::{regression_vx, wheel_mean, GpsIn, ImuIn, Prepared};
use crate::estimator::vehicle_model::{Steer, VehicleModel};
use crate::filter::smoother::{rts_smooth_gain, GainStep};
use crate::filter::ukf::{StateSpace, Ukf};
use crate::geo::wrap_pi;
use crate::vehicle::Vehicle;

/// Variance given to a frozen state.
const FROZEN_VAR: f64 = 1e-12;

/// Longest time, s, by which a wheel or steering sample is held for the
/// next IMU/GPS prediction instead of getting a prediction of its own.
pub const HOLD_MAX_S: f64 = 0.02;

/// Inputs held between events (zero-order hold).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Input {
    /// Road-wheel angles (rad) with their trigonometry.
    pub steer: Steer,
    /// Longitudinal velocity input (thesis layout only), m/s.
    pub vx: f64,
}

impl Input {
    /// Inputs from road-wheel angles `delta` (rad) and vx (m/s).
    pub fn new(delta: &[f64; 4], vx: f64) -> Self {
        Input {
            steer: Steer::new(delta),
            vx,
        }
    }
}

/// The dynamics estimate at one instant, whatever the layout.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DynState {
    pub t: f64,
    /// m/s.
    pub vx: f64,
    /// m/s.
    pub vy: f64,
    /// Yaw rate, rad/s.
    pub r: f64,
    /// Yaw, rad ENU.
    pub psi: f64,
    pub sd_vx: f64,
    pub sd_vy: f64,
    pub sd_r: f64,
    pub sd_psi: f64,
    /// Gyro bias, rad/s (0 when not estimated).
    pub gyro_bias: f64,
    /// Lateral accelerometer bias, m/s².
    pub ay_bias: f64,
    /// Wheel scale (1 when not estimated).
    pub wheel_scale: f64,
}

/// One innovation, for NIS plots and consistency figures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Innovation {
    pub t: f64,
    pub sensor: &'static str,
    pub nis: f64,
    pub dof: usize,
    pub accepted: bool,
    /// ln det S of the innovation covariance before the update (NaN when it
    /// could not be formed): with `nis`, the innovation's Gaussian
    /// log-likelihood −½ (nis + ln det S + dof ln 2π) (used by `tune`).
    pub ln_det_s: f64,
}

/// What a state layout provides to the event loop.
pub trait DynModel<const N: usize>: StateSpace<N> {
    /// Propagates a state over dt.
    fn f(&self, x: &SVector<f64, N>, u: &Input, dt: f64) -> SVector<f64, N>;
    /// Discrete process noise for a step of dt.
    fn q(&self, dt: f64) -> SMatrix<f64, N, N>;
    /// Gyro z prediction.
    fn h_gyro(&self, x: &SVector<f64, N>) -> f64;
    /// The gyro model as a row H (it is linear: h_gyro(x) = H x).
    fn gyro_row(&self) -> SMatrix<f64, 1, N>;
    /// The vehicle model's lateral specific force at x, m/s²: a function of
    /// the active states x[..ACTIVE] ([`StateSpace::ACTIVE`]) and the input
    /// only (what [`AyMemo`] relies on).
    fn ay_body(&self, x: &SVector<f64, N>, u: &Input) -> f64;
    /// The accelerometer reading given `a` = [`DynModel::ay_body`] at x
    /// (adds the layout's sensor terms, e.g. a bias state), m/s².
    fn ay_sensor(&self, a: f64, _x: &SVector<f64, N>) -> f64 {
        a
    }
    /// Lateral accelerometer prediction, m/s².
    fn h_ay(&self, x: &SVector<f64, N>, u: &Input) -> f64 {
        self.ay_sensor(self.ay_body(x, u), x)
    }
    /// Wheel speed predictions (None: wheels are an input of this layout).
    fn h_wheels(&self, x: &SVector<f64, N>, u: &Input) -> Option<[f64; 4]>;
    /// GPS course prediction, rad ENU.
    fn h_course(&self, x: &SVector<f64, N>, u: &Input) -> f64;
    /// GPS speed prediction (None: not used by this layout).
    fn h_speed(&self, x: &SVector<f64, N>, u: &Input) -> Option<f64>;
    /// The estimate in layout-free form (of the input, only `u.vx` is read).
    fn read(&self, t: f64, x: &SVector<f64, N>, p: &SMatrix<f64, N, N>, u: &Input) -> DynState;
    /// Sets the input fed by a wheel sample (thesis layout); no-op otherwise.
    fn wheel_input(&self, _u: &mut Input, _v: &[f64; 4], _x: &SVector<f64, N>) {}
}

/// [`DynModel::h_ay`] over the sigma points of one lateral-accelerometer
/// update (one input), with the vehicle model evaluated once for all the
/// points that share the active states with the first point it is called
/// at, bit for bit.
///
/// Why it is exact: [`DynModel::ay_body`] reads only the active states
/// (and the input), and the sigma points of a passive column (j ≥
/// [`StateSpace::ACTIVE`], see there) carry the central point's active
/// states unchanged (x + 0); [`crate::filter::ukf::Ukf::update`] evaluates
/// the central point first. So the reused value is the very number a new
/// evaluation would give: 7 instead of 15 model evaluations per update for
/// [`FullModel`], 5 instead of 7 for [`ThesisModel`], outputs bit-identical.
#[derive(Debug, Default)]
pub struct AyMemo<const N: usize>(Cell<Option<(SVector<f64, N>, f64)>>);

impl<const N: usize> AyMemo<N> {
    /// An empty memo (for one update).
    pub fn new() -> Self {
        AyMemo(Cell::new(None))
    }

    /// `model.h_ay(x, u)`, m/s², the vehicle-model part reused when x's
    /// active states are those of the first call (compared bit for bit).
    pub fn h_ay<M: DynModel<N>>(&self, model: &M, x: &SVector<f64, N>, u: &Input) -> f64 {
        let d = M::ACTIVE.min(N);
        let a = match self.0.get() {
            Some((k, a)) if (0..d).all(|i| k[i].to_bits() == x[i].to_bits()) => a,
            first => {
                let a = model.ay_body(x, u);
                if first.is_none() {
                    self.0.set(Some((*x, a)));
                }
                a
            }
        };
        model.ay_sensor(a, x)
    }
}

/// x = [vx, vy, r, ψ, b_g, b_ay, k_w].
pub struct FullModel {
    pub vm: VehicleModel,
    q_diag: [f64; 7],
    /// GPS antenna from the CoG (x, y), m: course and speed are the
    /// antenna's, v + ω × p (`[mounting] gps_antenna_position_m`).
    antenna: [f64; 3],
}

impl FullModel {
    pub const N: usize = 7;

    pub fn new(v: &Vehicle, cfg: &Config) -> Self {
        let p = &cfg.process;
        let s = &cfg.states;
        FullModel {
            antenna: v.mounting.gps_antenna_position_m,
            vm: VehicleModel::new(v, &cfg.dynamics),
            q_diag: [
                p.vx.powi(2),
                p.vy.powi(2),
                p.yaw_rate.powi(2),
                p.yaw.powi(2),
                if s.gyro_bias {
                    p.gyro_bias.powi(2)
                } else {
                    0.0
                },
                if s.ay_bias { p.ay_bias.powi(2) } else { 0.0 },
                if s.wheel_scale {
                    p.wheel_scale.powi(2)
                } else {
                    0.0
                },
            ],
        }
    }

    /// Initial state and covariance.
    pub fn init(
        cfg: &Config,
        vx0: f64,
        r0: f64,
        psi0: f64,
    ) -> (SVector<f64, 7>, SMatrix<f64, 7, 7>) {
        let i = &cfg.initial;
        let s = &cfg.states;
        let f = |on: bool, sd: f64| if on { sd * sd } else { FROZEN_VAR };
        let x = SVector::<f64, 7>::from_column_slice(&[vx0, 0.0, r0, psi0, 0.0, 0.0, 1.0]);
        let p = SMatrix::<f64, 7, 7>::from_diagonal(&SVector::<f64, 7>::from_column_slice(&[
            i.vx * i.vx,
            i.vy * i.vy,
            i.yaw_rate * i.yaw_rate,
            i.yaw * i.yaw,
            f(s.gyro_bias, i.gyro_bias),
            f(s.ay_bias, i.ay_bias),
            f(s.wheel_scale, i.wheel_scale),
        ]));
        (x, p)
    }
}

/// [`wrap_pi`] with a fast path: an angle already in (−π, π] is returned as
/// it is (`wrap_pi` would send a negative one through `rem_euclid`, an
/// `fmod` call, and back, changing at most its last bit). The sigma-point
/// arithmetic wraps ≈ 100 angles per IMU step, almost all in range.
#[inline]
fn wrap(a: f64) -> f64 {
    if a > -std::f64::consts::PI && a <= std::f64::consts::PI {
        a
    } else {
        wrap_pi(a)
    }
}

/// a ⊖ b for a state whose component `angle` is an angle.
fn residual_wrapped<const N: usize>(
    a: &SVector<f64, N>,
    b: &SVector<f64, N>,
    angle: usize,
) -> SVector<f64, N> {
    let mut d = a - b;
    d[angle] = wrap(d[angle]);
    d
}

/// x ⊕ dx for a state whose component `angle` is an angle.
fn add_wrapped<const N: usize>(
    x: &SVector<f64, N>,
    dx: &SVector<f64, N>,
    angle: usize,
) -> SVector<f64, N> {
    let mut s = x + dx;
    s[angle] = wrap(s[angle]);
    s
}

/// Active states vx, vy, r (D = 3): [`VehicleModel::integrate`] reads vx,
/// vy, r and the steering only (vx held constant over the step, the
/// sub-step count from vx), ψ is advanced by ∫r dt and wrapped, and b_g,
/// b_ay, k_w are random walks that `f` copies. So f(x ⊕ d) = f(x) ⊕ d for
/// any d that moves only ψ, b_g, b_ay, k_w: 8 of the 15 sigma points need
/// no integration.
impl StateSpace<7> for FullModel {
    const ACTIVE: usize = 3;
    fn residual(&self, a: &SVector<f64, 7>, b: &SVector<f64, 7>) -> SVector<f64, 7> {
        residual_wrapped(a, b, 3)
    }
    fn add(&self, x: &SVector<f64, 7>, dx: &SVector<f64, 7>) -> SVector<f64, 7> {
        add_wrapped(x, dx, 3)
    }
}

impl DynModel<7> for FullModel {
    fn f(&self, x: &SVector<f64, 7>, u: &Input, dt: f64) -> SVector<f64, 7> {
        let (vy, r, psi) = self.vm.integrate(x[0], x[1], x[2], x[3], &u.steer, dt);
        let mut out = *x;
        out[1] = vy;
        out[2] = r;
        out[3] = wrap(psi);
        out
    }
    fn q(&self, dt: f64) -> SMatrix<f64, 7, 7> {
        SMatrix::<f64, 7, 7>::from_diagonal(&SVector::<f64, 7>::from_column_slice(&self.q_diag))
            * dt
    }
    fn h_gyro(&self, x: &SVector<f64, 7>) -> f64 {
        x[2] + x[4]
    }
    fn gyro_row(&self) -> SMatrix<f64, 1, 7> {
        SMatrix::<f64, 1, 7>::from_row_slice(&[0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0])
    }
    fn ay_body(&self, x: &SVector<f64, 7>, u: &Input) -> f64 {
        self.vm.lateral_accel(x[0], x[1], x[2], &u.steer)
    }
    fn ay_sensor(&self, a: f64, x: &SVector<f64, 7>) -> f64 {
        a + x[5]
    }
    fn h_wheels(&self, x: &SVector<f64, 7>, u: &Input) -> Option<[f64; 4]> {
        let k = x[6].max(0.5);
        Some(
            self.vm
                .hub_speeds(x[0], x[1], x[2], &u.steer)
                .map(|v| v / k),
        )
    }
    fn h_course(&self, x: &SVector<f64, 7>, _u: &Input) -> f64 {
        let (vx, vy) = crate::mounting::point_velocity(x[0], x[1], x[2], self.antenna);
        wrap(x[3] + vy.atan2(vx.abs().max(0.1)))
    }
    fn h_speed(&self, x: &SVector<f64, 7>, _u: &Input) -> Option<f64> {
        let (vx, vy) = crate::mounting::point_velocity(x[0], x[1], x[2], self.antenna);
        Some(vx.hypot(vy))
    }
    fn read(&self, t: f64, x: &SVector<f64, 7>, p: &SMatrix<f64, 7, 7>, _u: &Input) -> DynState {
        DynState {
            t,
            vx: x[0],
            vy: x[1],
            r: x[2],
            psi: x[3],
            sd_vx: p[(0, 0)].max(0.0).sqrt(),
            sd_vy: p[(1, 1)].max(0.0).sqrt(),
            sd_r: p[(2, 2)].max(0.0).sqrt(),
            sd_psi: p[(3, 3)].max(0.0).sqrt(),
            gyro_bias: x[4],
            ay_bias: x[5],
            wheel_scale: x[6],
        }
    }
}

/// x = [vy, r, ψ], vx an input (the thesis's layout).
pub struct ThesisModel {
    pub vm: VehicleModel,
    q_diag: [f64; 3],
    vx_method: VxMethod,
    k: f64,
    /// 1-σ of the wheel noise, m/s, and the relative 1-σ of the wheel-derived vx.
    sd_vx: f64,
    sd_vx_fraction: f64,
}

impl ThesisModel {
    pub fn new(v: &Vehicle, cfg: &Config) -> Self {
        let p = &cfg.process;
        ThesisModel {
            vm: VehicleModel::new(v, &cfg.dynamics),
            q_diag: [p.vy.powi(2), p.yaw_rate.powi(2), p.yaw.powi(2)],
            vx_method: cfg.thesis.vx,
            k: cfg.thesis.regression_k_s,
            sd_vx: cfg.measurement.wheel_m_s,
            sd_vx_fraction: cfg.thesis.vx_sd_fraction,
        }
    }

    pub fn init(cfg: &Config, r0: f64, psi0: f64) -> (SVector<f64, 3>, SMatrix<f64, 3, 3>) {
        let i = &cfg.initial;
        (
            SVector::<f64, 3>::new(0.0, r0, psi0),
            SMatrix::<f64, 3, 3>::from_diagonal(&SVector::<f64, 3>::new(
                i.vy * i.vy,
                i.yaw_rate * i.yaw_rate,
                i.yaw * i.yaw,
            )),
        )
    }
}

/// Active states vy, r (D = 2; vx is an input): ψ is advanced by ∫r dt and
/// wrapped, and not read, so 2 of the 7 sigma points need no integration
/// (see the [`FullModel`] impl).
impl StateSpace<3> for ThesisModel {
    const ACTIVE: usize = 2;
    fn residual(&self, a: &SVector<f64, 3>, b: &SVector<f64, 3>) -> SVector<f64, 3> {
        residual_wrapped(a, b, 2)
    }
    fn add(&self, x: &SVector<f64, 3>, dx: &SVector<f64, 3>) -> SVector<f64, 3> {
        add_wrapped(x, dx, 2)
    }
}

impl DynModel<3> for ThesisModel {
    fn f(&self, x: &SVector<f64, 3>, u: &Input, dt: f64) -> SVector<f64, 3> {
        let (vy, r, psi) = self.vm.integrate(u.vx, x[0], x[1], x[2], &u.steer, dt);
        SVector::<f64, 3>::new(vy, r, wrap(psi))
    }
    fn q(&self, dt: f64) -> SMatrix<f64, 3, 3> {
        SMatrix::<f64, 3, 3>::from_diagonal(&SVector::<f64, 3>::from_column_slice(&self.q_diag))
            * dt
    }
    fn h_gyro(&self, x: &SVector<f64, 3>) -> f64 {
        x[1]
    }
    fn gyro_row(&self) -> SMatrix<f64, 1, 3> {
        SMatrix::<f64, 1, 3>::new(0.0, 1.0, 0.0)
    }
    fn ay_body(&self, x: &SVector<f64, 3>, u: &Input) -> f64 {
        self.vm.lateral_accel(u.vx, x[0], x[1], &u.steer)
    }
    fn h_wheels(&self, _x: &SVector<f64, 3>, _u: &Input) -> Option<[f64; 4]> {
        None
    }
    fn h_course(&self, x: &SVector<f64, 3>, _u: &Input) -> f64 {
        x[2]
    }
    fn h_speed(&self, _x: &SVector<f64, 3>, _u: &Input) -> Option<f64> {
        None
    }
    fn read(&self, t: f64, x: &SVector<f64, 3>, p: &SMatrix<f64, 3, 3>, u: &Input) -> DynState {
        DynState {
            t,
            vx: u.vx,
            vy: x[0],
            r: x[1],
            psi: x[2],
            sd_vx: self.sd_vx.hypot(self.sd_vx_fraction * u.vx),
            sd_vy: p[(0, 0)].max(0.0).sqrt(),
            sd_r: p[(1, 1)].max(0.0).sqrt(),
            sd_psi: p[(2, 2)].max(0.0).sqrt(),
            gyro_bias: 0.0,
            ay_bias: 0.0,
            wheel_scale: 1.0,
        }
    }
    fn wheel_input(&self, u: &mut Input, v: &[f64; 4], x: &SVector<f64, 3>) {
        let mean = wheel_mean(v);
        u.vx = match self.vx_method {
            VxMethod::WheelMean => mean,
            VxMethod::Regression => regression_vx(mean, x[1], self.k),
        };
    }
}

/// The result of a dynamics pass: one state per IMU sample.
#[derive(Debug, Clone, Default)]
pub struct DynRun {
    pub states: Vec<DynState>,
    pub innovations: Vec<Innovation>,
    pub repairs: u64,
    pub rejected_steps: u64,
}

#[derive(Clone, Copy)]
enum Ev {
    Steer(usize),
    Wheels(usize),
    Imu(usize),
    Gps(usize),
}

/// The streams merged into one time-ordered sequence of events, on the fly
/// (ties: steering, wheels, IMU, GPS). Each stream is time-sorted (an
/// invariant of [`crate::log::Log`] that `preprocess` and `latency::shift`
/// keep), so no event list is built.
struct Merge<'a> {
    prep: &'a Prepared,
    gps: &'a [GpsIn],
    /// Next index into steering, wheels, IMU, GPS.
    next: [usize; 4],
}

impl<'a> Merge<'a> {
    fn new(prep: &'a Prepared, gps: &'a [GpsIn]) -> Self {
        Merge {
            prep,
            gps,
            next: [0; 4],
        }
    }

    /// Time stamp of the next sample of stream k (∞ when exhausted).
    fn peek_t(&self, k: usize) -> f64 {
        let i = self.next[k];
        let t = match k {
            0 => self.prep.steer.get(i).map(|s| s.t),
            1 => self.prep.wheels.get(i).map(|s| s.t),
            2 => self.prep.imu.get(i).map(|s| s.t),
            _ => self.gps.get(i).map(|s| s.t),
        };
        t.unwrap_or(f64::INFINITY)
    }

    /// Time of the next IMU sample or fix: the next prediction point.
    fn next_predict_t(&self) -> f64 {
        self.peek_t(2).min(self.peek_t(3))
    }
}

impl Iterator for Merge<'_> {
    type Item = (f64, Ev);
    fn next(&mut self) -> Option<(f64, Ev)> {
        let mut best = None;
        let mut bt = f64::INFINITY;
        for k in 0..4 {
            let t = self.peek_t(k);
            // Strictly earlier wins, so ties go to the lower stream index.
            if t < bt {
                bt = t;
                best = Some(k);
            }
        }
        let k = best?;
        let i = self.next[k];
        self.next[k] += 1;
        let ev = match k {
            0 => Ev::Steer(i),
            1 => Ev::Wheels(i),
            2 => Ev::Imu(i),
            _ => Ev::Gps(i),
        };
        Some((bt, ev))
    }
}

/// The steering input over the interval being predicted: the angles held
/// now, and ∫δ dt since the interval began when they changed inside it.
struct HeldSteer {
    /// ∫δ dt from the interval start to `since`, rad s.
    integral: [f64; 4],
    /// Start of the current angles' stretch, s.
    since: f64,
    /// Whether the angles changed inside the interval.
    changed: bool,
}

impl HeldSteer {
    fn new(t: f64) -> Self {
        HeldSteer {
            integral: [0.0; 4],
            since: t,
            changed: false,
        }
    }

    /// The angles change from `cur` to others at time t.
    fn change(&mut self, cur: &Steer, t: f64) {
        let dt = t - self.since;
        for i in 0..4 {
            self.integral[i] += cur.delta[i] * dt;
        }
        self.since = t;
        self.changed = true;
    }

    /// The input to predict with from t0 to t1 (current angles `cur`);
    /// restarts the integral at t1.
    fn take(&mut self, cur: &Steer, t0: f64, t1: f64) -> Steer {
        let out = if self.changed && t1 > t0 {
            let dt = t1 - self.since;
            let mut d = [0.0; 4];
            for i in 0..4 {
                d[i] = (self.integral[i] + cur.delta[i] * dt) / (t1 - t0);
            }
            Steer::new(&d)
        } else {
            *cur
        };
        *self = HeldSteer::new(t1);
        out
    }
}

/// The dynamics UKF driven one sample at a time: the event loop of [`run`]
/// as an online filter. Feed it the merged streams in time order (ties:
/// steering, wheels, IMU, GPS) with, for wheel and steering samples, the
/// stamp of the next IMU sample or fix (∞ when none follows), which decides
/// whether the sample is held for the next prediction ([`HOLD_MAX_S`]).
/// [`run`] is a loop over it, so the batch pass and a streamed one give the
/// same numbers for the same samples. Without smoothing, [`DynFilter::imu`]
/// returns the state of each IMU sample as it is processed; the GPS
/// innovations gather in [`DynFilter::innovations`] (a streaming caller
/// drains them).
pub struct DynFilter<'a, M: DynModel<N>, const N: usize> {
    model: &'a M,
    cfg: &'a Config,
    smooth: bool,
    ukf: Ukf<N>,
    u: Input,
    /// Stamp of the last prediction, s.
    t: f64,
    held: HeldSteer,
    /// Wheel samples (stamp, speeds in m/s) waiting for the next prediction.
    pending: Vec<(f64, [f64; 4])>,
    // Smoother bookkeeping: one gain-form step per prediction (closed when
    // the prediction from it is made; the open one is the current state);
    // each IMU row points at one, with the vx input of the row (all that
    // `read` takes from the input).
    steps: Vec<GainStep<N>>,
    row_step: Vec<(u32, f64)>,
    r_gyro: SMatrix<f64, 1, 1>,
    h_gyro: SMatrix<f64, 1, N>,
    r_ay: SMatrix<f64, 1, 1>,
    r_wheel: SMatrix<f64, 4, 4>,
    /// One vehicle speed for four wheels: the rear pair's mean, with the
    /// noise of one wheel.
    r_single: SMatrix<f64, 1, 1>,
    r_speed: SMatrix<f64, 1, 1>,
    /// GPS course and speed innovations so far (in time order).
    pub innovations: Vec<Innovation>,
}

impl<'a, M: DynModel<N>, const N: usize> DynFilter<'a, M, N> {
    /// A filter at state and covariance `(x0, p0)`, starting at `t0` (s, the earliest stamp
    /// of any stream), with the first wheel speeds (m/s) and first road-wheel
    /// angles (rad) of the log as the initial inputs. `smooth` keeps what the
    /// RTS pass needs; `capacity` (IMU samples, fixes) reserves it exactly.
    pub fn new(
        model: &'a M,
        (x0, p0): (SVector<f64, N>, SMatrix<f64, N, N>),
        cfg: &'a Config,
        smooth: bool,
        first: (Option<[f64; 4]>, Option<[f64; 4]>),
        t0: f64,
        capacity: (usize, usize),
    ) -> Self {
        let ukf = Ukf::new(x0, p0, &cfg.ukf);
        let mut u = Input::default();
        if let Some(w) = first.0 {
            model.wheel_input(&mut u, &w, &ukf.x);
        }
        if let Some(d) = first.1 {
            u.steer = Steer::new(&d);
        }
        let m = &cfg.measurement;
        let mut steps = Vec::new();
        let mut row_step = Vec::new();
        if smooth {
            steps.reserve(capacity.0 + capacity.1 + 2);
            row_step.reserve(capacity.0);
        }
        DynFilter {
            model,
            cfg,
            smooth,
            ukf,
            u,
            t: t0,
            held: HeldSteer::new(t0),
            pending: Vec::new(),
            steps,
            row_step,
            r_gyro: SMatrix::<f64, 1, 1>::new(m.gyro_rad_s.powi(2)),
            h_gyro: model.gyro_row(),
            r_ay: SMatrix::<f64, 1, 1>::new(m.ay_m_s2.powi(2)),
            r_wheel: SMatrix::<f64, 4, 4>::identity() * m.wheel_m_s.powi(2),
            r_single: SMatrix::<f64, 1, 1>::new(m.wheel_m_s.powi(2)),
            r_speed: SMatrix::<f64, 1, 1>::new(m.speed_m_s.powi(2)),
            innovations: Vec::new(),
        }
    }

    /// Predicts from the last stamp to `te` with the held inputs, then
    /// applies the pending wheel samples.
    fn advance(&mut self, te: f64) {
        self.advance_gyro(te, None);
    }

    /// [`Self::advance`], then the linear gyro update with `gz` (rad/s)
    /// when given. Without smoothing and without pending wheel samples, the
    /// prediction and the gyro update are one
    /// [`Ukf::predict_update_linear`]: the same numbers as the two steps,
    /// one covariance factorisation fewer (the predicted covariance is
    /// only updated, never drawn from; its check is folded into the
    /// updated one's, see there). With smoothing the prediction is checked
    /// and factorised on its own, as its P enters the smoother's step.
    fn advance_gyro(&mut self, te: f64, gz: Option<f64>) {
        let scalar = |a: &Vector1<f64>, b: &Vector1<f64>| a - b;
        let mut gyro_done = false;
        let model = self.model;
        let dt = te - self.t;
        if dt > 0.0 {
            let q = model.q(dt);
            let up = Input {
                steer: self.held.take(&self.u.steer, self.t, te),
                vx: self.u.vx,
            };
            if self.smooth {
                let before = (self.ukf.x, self.ukf.p);
                let rec = self.ukf.predict(model, &q, |x| model.f(x, &up, dt));
                self.steps.push(match rec {
                    Some(r) => GainStep::with_factor(
                        &before.0,
                        &before.1,
                        &r.x_pred,
                        &r.p_pred,
                        r.p_pred_factor.as_ref(),
                        &r.cross,
                    ),
                    // Rejected prediction: the state carries over unchanged.
                    None => GainStep::carried(&before.0),
                });
            } else if let Some(gz) = gz.filter(|_| self.pending.is_empty()) {
                self.ukf.predict_update_linear(
                    model,
                    &q,
                    |x| model.f(x, &up, dt),
                    &Vector1::new(gz),
                    &self.h_gyro,
                    &self.r_gyro,
                    scalar,
                    None,
                );
                gyro_done = true;
            } else {
                self.ukf.predict_only(model, &q, |x| model.f(x, &up, dt));
            }
            self.t = te;
        }
        let uu = self.u;
        for (_, v) in self.pending.drain(..) {
            if v[1] == v[0] && v[2] == v[0] && v[3] == v[0] {
                // One vehicle speed in all four columns (phone, OBD and many
                // CAN logs): four equal speeds in a turn would contradict
                // the yaw rate, so it is taken as what such a speed is, the
                // mean of the rear hub speeds (= vx at the rear axle).
                // Four equal speeds of a real four-wheel log (standstill,
                // straight ahead) say the same.
                if model.h_wheels(&self.ukf.x, &uu).is_some() {
                    let rear = |x: &SVector<f64, N>| {
                        let h = model.h_wheels(x, &uu).unwrap_or([0.0; 4]);
                        Vector1::new(0.5 * (h[2] + h[3]))
                    };
                    self.ukf.update(
                        model,
                        &Vector1::new(v[0]),
                        &self.r_single,
                        rear,
                        |a, b| a - b,
                        None,
                    );
                }
                continue;
            }
            if model.h_wheels(&self.ukf.x, &uu).is_some() {
                let z = Vector4::from_column_slice(&v);
                self.ukf.update(
                    model,
                    &z,
                    &self.r_wheel,
                    |x| Vector4::from_column_slice(&model.h_wheels(x, &uu).unwrap_or([0.0; 4])),
                    |a, b| a - b,
                    None,
                );
            }
        }
        if let Some(gz) = gz.filter(|_| !gyro_done) {
            self.ukf.update_linear(
                model,
                &Vector1::new(gz),
                &self.h_gyro,
                &self.r_gyro,
                scalar,
                None,
            );
        }
    }

    /// A steering sample at `te` (road-wheel angles, rad); `next_predict_t`:
    /// stamp of the next IMU sample or fix, s.
    pub fn steer(&mut self, te: f64, delta: &[f64; 4], next_predict_t: f64) {
        if next_predict_t - te > HOLD_MAX_S {
            // A gap: predict to this sample's own stamp first.
            self.advance(te);
        }
        if te > self.t {
            self.held.change(&self.u.steer, te);
        }
        self.u.steer = Steer::new(delta);
    }

    /// A wheel sample at `te` (speeds, m/s); `next_predict_t` as for [`Self::steer`].
    pub fn wheels(&mut self, te: f64, v: &[f64; 4], next_predict_t: f64) {
        if next_predict_t - te > HOLD_MAX_S {
            self.advance(te);
        }
        self.model.wheel_input(&mut self.u, v, &self.ukf.x);
        self.pending.push((te, *v));
        if te - self.t <= next_predict_t - te {
            // Nearer the last prediction than the next: update now,
            // at the last prediction's stamp (no prediction of its own).
            let now = self.t;
            self.advance(now);
        }
    }

    /// An IMU sample: predict to its stamp, update with gyro and lateral
    /// accelerometer. Returns the state (forward filter only; None when smoothing).
    pub fn imu(&mut self, s: &ImuIn) -> Option<DynState> {
        self.advance_gyro(s.t, Some(s.gz));
        let model = self.model;
        let uu = self.u;
        let scalar = |a: &Vector1<f64>, b: &Vector1<f64>| a - b;
        let ay = AyMemo::new();
        self.ukf.update(
            model,
            &Vector1::new(s.ay),
            &self.r_ay,
            |x| Vector1::new(ay.h_ay(model, x, &uu)),
            scalar,
            None,
        );
        if self.smooth {
            self.row_step.push((self.steps.len() as u32, self.u.vx));
            None
        } else {
            Some(model.read(s.t, &self.ukf.x, &self.ukf.p, &self.u))
        }
    }

    /// A GPS fix (already shifted by the latency): predict to its stamp,
    /// update with course and speed above `min_speed_m_s`.
    pub fn gps(&mut self, g: &GpsIn) {
        self.advance(g.t);
        let model = self.model;
        let cfg = self.cfg;
        let m = &cfg.measurement;
        let uu = self.u;
        let scalar = |a: &Vector1<f64>, b: &Vector1<f64>| a - b;
        let angle = |a: &Vector1<f64>, b: &Vector1<f64>| Vector1::new(wrap(a[0] - b[0]));
        // The fix's own speed decides whether its course means anything;
        // a receiver that writes no speed (GGA-only logs, many exports)
        // still has a course worth using when the filter's own speed says
        // the car moves.
        let speed = match g.speed {
            Some(s) => s,
            None => model.h_speed(&self.ukf.x, &uu).unwrap_or(uu.vx.abs()),
        };
        if speed < m.min_speed_m_s {
            return;
        }
        if let Some(c) = g.course.filter(|_| cfg.gps.use_course) {
            let sd = m.course_deg.to_radians().hypot(m.course_speed_m_s / speed);
            let r = SMatrix::<f64, 1, 1>::new(sd * sd);
            let o = self.ukf.update(
                model,
                &Vector1::new(c),
                &r,
                |x| Vector1::new(model.h_course(x, &uu)),
                angle,
                Some(cfg.gps.gate_nis_per_dof * 2.0),
            );
            self.innovations.push(Innovation {
                t: g.t,
                sensor: "gps_course",
                nis: o.nis,
                dof: 1,
                accepted: o.accepted,
                ln_det_s: o.ln_det_s,
            });
        }
        let Some(speed) = g.speed else { return };
        if cfg.gps.use_speed && model.h_speed(&self.ukf.x, &uu).is_some() {
            let o = self.ukf.update(
                model,
                &Vector1::new(speed),
                &self.r_speed,
                |x| Vector1::new(model.h_speed(x, &uu).unwrap_or(0.0)),
                scalar,
                Some(cfg.gps.gate_nis_per_dof * 2.0),
            );
            self.innovations.push(Innovation {
                t: g.t,
                sensor: "gps_speed",
                nis: o.nis,
                dof: 1,
                accepted: o.accepted,
                ln_det_s: o.ln_det_s,
            });
        }
    }

    /// The filter's counters: (covariance repairs, numerically rejected steps).
    pub fn counters(&self) -> (u64, u64) {
        (self.ukf.repairs, self.ukf.rejected)
    }

    /// Ends the pass: applies wheel samples after the last IMU sample and
    /// fix, runs the RTS pass when smoothing (`imu_t`: the IMU stamps, s, in
    /// order; unused without smoothing), and returns the counters, the
    /// innovations not drained and, when smoothing, the smoothed states.
    pub fn finish(mut self, imu_t: impl IntoIterator<Item = f64>) -> DynRun {
        if !self.pending.is_empty() {
            let te = self
                .t
                .max(self.pending.last().map(|p| p.0).unwrap_or(self.t));
            self.advance(te);
        }
        let mut out = DynRun::default();
        if self.smooth {
            let model = self.model;
            self.steps.push(GainStep::last(&self.ukf.x, &self.ukf.p));
            rts_smooth_gain(
                &mut self.steps,
                |a, b| model.residual(a, b),
                |a, b| model.add(a, b),
            );
            out.states.reserve_exact(self.row_step.len());
            for (&(si, vx), t) in self.row_step.iter().zip(imu_t) {
                let st = &self.steps[si as usize];
                let uu = Input {
                    steer: Steer::default(),
                    vx,
                };
                out.states.push(model.read(t, &st.x, &st.a, &uu));
            }
        }
        out.innovations = std::mem::take(&mut self.innovations);
        out.repairs = self.ukf.repairs;
        out.rejected_steps = self.ukf.rejected;
        out
    }

    /// The current (filtered) state in layout-free form, at the last stamp.
    pub fn state(&self) -> DynState {
        self.model.read(self.t, &self.ukf.x, &self.ukf.p, &self.u)
    }
}

/// The earliest stamp of the four streams, s (0 when all are empty).
pub fn first_stamp(stamps: [Option<f64>; 4]) -> f64 {
    let t = stamps.into_iter().flatten().fold(f64::INFINITY, f64::min);
    if t.is_finite() {
        t
    } else {
        0.0
    }
}

/// Runs one dynamics pass (forward UKF, then the unscented RTS smoother when
/// `smooth`), with GPS fixes already shifted by the latency: a loop of
/// [`DynFilter`] over the merged streams.
pub fn run<M: DynModel<N>, const N: usize>(
    model: &M,
    x0: SVector<f64, N>,
    p0: SMatrix<f64, N, N>,
    prep: &Prepared,
    gps: &[GpsIn],
    cfg: &Config,
    smooth: bool,
) -> DynRun {
    let mut evs = Merge::new(prep, gps);
    let t0 = first_stamp([
        prep.steer.first().map(|s| s.t),
        prep.wheels.first().map(|s| s.t),
        prep.imu.first().map(|s| s.t),
        gps.first().map(|s| s.t),
    ]);
    let mut f = DynFilter::new(
        model,
        (x0, p0),
        cfg,
        smooth,
        (
            prep.wheels.first().map(|w| w.v),
            prep.steer.first().map(|s| s.delta),
        ),
        t0,
        (prep.imu.len(), gps.len()),
    );
    let mut states = Vec::new();
    if !smooth {
        states.reserve(prep.imu.len());
    }
    while let Some((te, ev)) = evs.next() {
        match ev {
            Ev::Steer(i) => f.steer(te, &prep.steer[i].delta, evs.next_predict_t()),
            Ev::Wheels(i) => f.wheels(te, &prep.wheels[i].v, evs.next_predict_t()),
            Ev::Imu(i) => {
                if let Some(s) = f.imu(&prep.imu[i]) {
                    states.push(s);
                }
            }
            Ev::Gps(i) => f.gps(&gps[i]),
        }
    }
    let mut out = f.finish(prep.imu.iter().map(|s| s.t));
    if !smooth {
        out.states = states;
    }
    out
}

/// Runs the dynamics pass of the configured method.
pub fn run_method(
    v: &Vehicle,
    prep: &Prepared,
    gps: &[GpsIn],
    cfg: &Config,
    smooth: bool,
) -> DynRun {
    let vx0 = prep.wheels.first().map(|w| wheel_mean(&w.v)).unwrap_or(0.0);
    let r0 = prep.imu.first().map(|s| s.gz).unwrap_or(0.0);
    let psi0 = prep.heading0.unwrap_or(0.0);
    match cfg.method {
        Method::RcvEst => {
            let m = FullModel::new(v, cfg);
            let (x0, p0) = FullModel::init(cfg, vx0, r0, psi0);
            run(&m, x0, p0, prep, gps, cfg, smooth)
        }
        Method::Thesis => {
            let m = ThesisModel::new(v, cfg);
            let (x0, p0) = ThesisModel::init(cfg, r0, psi0);
            run(&m, x0, p0, prep, gps, cfg, smooth)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A layout's state space without its passive-state declaration
    /// ([`StateSpace::ACTIVE`] left at N): the UKF then integrates every
    /// sigma point, the reference for the reduced prediction.
    struct AllActive<'a, M>(&'a M);
    impl<M: StateSpace<N>, const N: usize> StateSpace<N> for AllActive<'_, M> {
        fn residual(&self, a: &SVector<f64, N>, b: &SVector<f64, N>) -> SVector<f64, N> {
            self.0.residual(a, b)
        }
        fn add(&self, x: &SVector<f64, N>, dx: &SVector<f64, N>) -> SVector<f64, N> {
            self.0.add(x, dx)
        }
    }

    /// A fully correlated covariance: A Aᵀ, A = diag(sd) (I + 0.3 M) with M
    /// a fixed dense pattern (entries in [−1, 1]).
    fn correlated<const N: usize>(sd: &[f64; N]) -> SMatrix<f64, N, N> {
        let a = SMatrix::<f64, N, N>::from_fn(|i, j| {
            let m = ((7 * i + 3 * j + 1) as f64).sin();
            sd[i] * (if i == j { 1.0 } else { 0.0 } + 0.3 * m)
        });
        a * a.transpose()
    }

    /// The reduced prediction (passive sigma points shifted, not integrated)
    /// against the full one, from (x, P) and with input `u`, for the
    /// thesis's α and a wide α = 1 (sigma points far out, ψ wrapping past π).
    /// Returns the largest difference, relative to the state's 1-σ for x
    /// and to √(Pᵢᵢ Pⱼⱼ) for P and the cross-covariance.
    fn reduced_vs_full<M: DynModel<N>, const N: usize>(
        model: &M,
        x: SVector<f64, N>,
        p: SMatrix<f64, N, N>,
        u: &Input,
    ) -> f64 {
        let mut worst: f64 = 0.0;
        for alpha in [1e-3, 1.0] {
            let params = crate::filter::ukf::SigmaParams {
                alpha,
                ..Default::default()
            };
            for dt in [0.01, 0.25] {
                let q = model.q(dt);
                let mut a = Ukf::new(x, p, &params);
                let mut b = a.clone();
                let (mut na, mut nb) = (0, 0);
                let ra = a.predict(model, &q, |s| {
                    na += 1;
                    model.f(s, u, dt)
                });
                let rb = b.predict(&AllActive(model), &q, |s| {
                    nb += 1;
                    model.f(s, u, dt)
                });
                assert_eq!((na, nb), (1 + 2 * M::ACTIVE, 1 + 2 * N));
                let (ra, rb) = (ra.expect("finite"), rb.expect("finite"));
                let pn = rb.p_pred;
                let dx = model.residual(&ra.x_pred, &rb.x_pred);
                for i in 0..N {
                    worst = worst.max(dx[i].abs() / pn[(i, i)].sqrt());
                    for j in 0..N {
                        let s = (pn[(i, i)] * pn[(j, j)]).sqrt();
                        let sc = (p[(i, i)] * pn[(j, j)]).sqrt();
                        worst = worst.max((ra.p_pred[(i, j)] - pn[(i, j)]).abs() / s);
                        worst = worst.max((ra.cross[(i, j)] - rb.cross[(i, j)]).abs() / sc);
                    }
                }
                // The forward-only path takes the same points.
                let mut c = Ukf::new(x, p, &params);
                assert!(c.predict_only(model, &q, |s| model.f(s, u, dt)));
                assert_eq!((c.x, c.p), (a.x, a.p));
            }
        }
        worst
    }

    /// The transition promise behind [`StateSpace::ACTIVE`] (f(x ⊕ d) =
    /// f(x) ⊕ d for d in the passive states) holds for both layouts, and the
    /// reduced prediction equals the full one to rounding, from a fully
    /// correlated covariance, in the dynamic and the kinematic-blend regime.
    #[test]
    fn passive_sigma_points_give_the_full_prediction() {
        let cfg = Config::default();
        let veh = Vehicle::rcv();
        let full = FullModel::new(&veh, &cfg);
        let thesis = ThesisModel::new(&veh, &cfg);
        let sd7 = [0.3, 0.1, 0.05, 0.05, 0.004, 0.08, 0.02];
        let p7 = correlated(&sd7);
        let p3 = correlated(&[0.1, 0.05, 0.05]);
        for vx in [8.0, 1.5] {
            let u = Input::new(&[0.06, 0.07, -0.04, -0.03], vx);
            for psi in [0.7, std::f64::consts::PI - 3e-5] {
                let x7 = SVector::<f64, 7>::from_column_slice(&[
                    vx, -0.15, 0.4, psi, 0.003, -0.05, 1.01,
                ]);
                let d =
                    SVector::<f64, 7>::from_column_slice(&[0.0, 0.0, 0.0, 0.3, 0.01, 0.2, -0.02]);
                let e = full.residual(
                    &full.f(&full.add(&x7, &d), &u, 0.1),
                    &full.add(&full.f(&x7, &u, 0.1), &d),
                );
                assert!(e.norm() < 1e-14, "{e}");
                let w = reduced_vs_full(&full, x7, p7, &u);
                assert!(w < 1e-12, "full, vx {vx}, psi {psi}: {w:e}");
                let x3 = SVector::<f64, 3>::new(-0.15, 0.4, psi);
                let d = SVector::<f64, 3>::new(0.0, 0.0, 0.3);
                let e = thesis.residual(
                    &thesis.f(&thesis.add(&x3, &d), &u, 0.1),
                    &thesis.add(&thesis.f(&x3, &u, 0.1), &d),
                );
                assert!(e.norm() < 1e-14, "{e}");
                let w = reduced_vs_full(&thesis, x3, p3, &u);
                assert!(w < 1e-12, "thesis, vx {vx}, psi {psi}: {w:e}");
            }
        }
    }

    /// The memoised a_y update gives bit for bit the state and covariance of
    /// the plain one (every sigma point evaluated), for both layouts.
    #[test]
    fn ay_memo_gives_the_plain_update() {
        fn check<M: DynModel<N>, const N: usize>(m: &M, x: SVector<f64, N>, p: SMatrix<f64, N, N>) {
            let u = Input::new(&[0.06, 0.07, -0.04, -0.03], 8.0);
            let r = SMatrix::<f64, 1, 1>::new(0.05);
            let z = Vector1::new(m.h_ay(&x, &u) + 0.3);
            let mut a = Ukf::new(x, p, &Config::default().ukf);
            let mut b = a.clone();
            let memo = AyMemo::new();
            let scalar = |a: &Vector1<f64>, b: &Vector1<f64>| a - b;
            let oa = a.update(
                m,
                &z,
                &r,
                |s| Vector1::new(memo.h_ay(m, s, &u)),
                scalar,
                None,
            );
            let ob = b.update(m, &z, &r, |s| Vector1::new(m.h_ay(s, &u)), scalar, None);
            assert!(oa.accepted && ob.accepted);
            assert_eq!((a.x, a.p, oa.nis), (b.x, b.p, ob.nis));
            assert!(a.x != x, "the update moved the state");
        }
        let (cfg, veh) = (Config::default(), Vehicle::rcv());
        let x7 = SVector::<f64, 7>::from_column_slice(&[8.0, -0.15, 0.4, 0.7, 0.003, -0.05, 1.01]);
        let p7 = correlated(&[0.3, 0.1, 0.05, 0.05, 0.004, 0.08, 0.02]);
        check(&FullModel::new(&veh, &cfg), x7, p7);
        let x3 = SVector::<f64, 3>::new(-0.15, 0.4, 0.7);
        check(
            &ThesisModel::new(&veh, &cfg),
            x3,
            correlated(&[0.1, 0.05, 0.05]),
        );
    }

    /// A steering change inside a predicted interval enters it as the time
    /// average of the held angles: 0 rad for 3 ms, then 0.1 rad for 7 ms
    /// → 0.07 rad over the 10 ms interval; without a change, the angles as held.
    #[test]
    fn held_steering_is_the_time_average_over_the_interval() {
        let mut h = HeldSteer::new(1.0);
        let zero = Steer::new(&[0.0; 4]);
        h.change(&zero, 1.003);
        let cur = Steer::new(&[0.1, 0.1, -0.1, 0.0]);
        let avg = h.take(&cur, 1.0, 1.010);
        let want = [0.07, 0.07, -0.07, 0.0];
        for i in 0..4 {
            assert!((avg.delta[i] - want[i]).abs() < 1e-12, "{:?}", avg.delta);
            assert!((avg.sin[i] - want[i].sin()).abs() < 1e-12);
        }
        assert!((avg.tan_front - 0.07f64.tan()).abs() < 1e-12);
        // The next interval starts fresh: no change, the current angles.
        assert_eq!(h.take(&cur, 1.010, 1.020), cur);
    }
}
