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
//! The loop is multi-rate (lecture notes 9-1): it predicts to each
//! measurement's own time stamp and updates with that measurement only.
//! A sensor error that is not selected is frozen (its variance kept at
//! 1e-12, no process noise), so it stays at its nominal value.
use nalgebra::{SMatrix, SVector, Vector1, Vector4};

use crate::config::{Config, Method, VxMethod};
use crate::estimator::preprocess::{regression_vx, wheel_mean, GpsIn, Prepared};
use crate::estimator::vehicle_model::VehicleModel;
use crate::filter::smoother::{rts_smooth, SmootherStep};
use crate::filter::ukf::{StateSpace, Ukf};
use crate::geo::wrap_pi;
use crate::vehicle::Vehicle;

/// Variance given to a frozen state.
const FROZEN_VAR: f64 = 1e-12;

/// Inputs held between events (zero-order hold).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Input {
    /// Road-wheel angles, rad.
    pub delta: [f64; 4],
    /// Longitudinal velocity input (thesis layout only), m/s.
    pub vx: f64,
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
    /// Lateral accelerometer prediction.
    fn h_ay(&self, x: &SVector<f64, N>, u: &Input) -> f64;
    /// Wheel speed predictions (None: wheels are an input of this layout).
    fn h_wheels(&self, x: &SVector<f64, N>, u: &Input) -> Option<[f64; 4]>;
    /// GPS course prediction, rad ENU.
    fn h_course(&self, x: &SVector<f64, N>, u: &Input) -> f64;
    /// GPS speed prediction (None: not used by this layout).
    fn h_speed(&self, x: &SVector<f64, N>, u: &Input) -> Option<f64>;
    /// The estimate in layout-free form.
    fn read(&self, t: f64, x: &SVector<f64, N>, p: &SMatrix<f64, N, N>, u: &Input) -> DynState;
    /// Sets the input fed by a wheel sample (thesis layout); no-op otherwise.
    fn wheel_input(&self, _u: &mut Input, _v: &[f64; 4], _x: &SVector<f64, N>) {}
}

/// x = [vx, vy, r, ψ, b_g, b_ay, k_w].
pub struct FullModel {
    pub vm: VehicleModel,
    q_diag: [f64; 7],
}

impl FullModel {
    pub const N: usize = 7;

    pub fn new(v: &Vehicle, cfg: &Config) -> Self {
        let p = &cfg.process;
        let s = &cfg.states;
        FullModel {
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

/// a ⊖ b for a state whose component `angle` is an angle.
fn residual_wrapped<const N: usize>(
    a: &SVector<f64, N>,
    b: &SVector<f64, N>,
    angle: usize,
) -> SVector<f64, N> {
    let mut d = a - b;
    d[angle] = wrap_pi(d[angle]);
    d
}

/// x ⊕ dx for a state whose component `angle` is an angle.
fn add_wrapped<const N: usize>(
    x: &SVector<f64, N>,
    dx: &SVector<f64, N>,
    angle: usize,
) -> SVector<f64, N> {
    let mut s = x + dx;
    s[angle] = wrap_pi(s[angle]);
    s
}

impl StateSpace<7> for FullModel {
    fn residual(&self, a: &SVector<f64, 7>, b: &SVector<f64, 7>) -> SVector<f64, 7> {
        residual_wrapped(a, b, 3)
    }
    fn add(&self, x: &SVector<f64, 7>, dx: &SVector<f64, 7>) -> SVector<f64, 7> {
        add_wrapped(x, dx, 3)
    }
}

impl DynModel<7> for FullModel {
    fn f(&self, x: &SVector<f64, 7>, u: &Input, dt: f64) -> SVector<f64, 7> {
        let (vy, r, psi) = self.vm.integrate(x[0], x[1], x[2], x[3], &u.delta, dt);
        let mut out = *x;
        out[1] = vy;
        out[2] = r;
        out[3] = wrap_pi(psi);
        out
    }
    fn q(&self, dt: f64) -> SMatrix<f64, 7, 7> {
        SMatrix::<f64, 7, 7>::from_diagonal(&SVector::<f64, 7>::from_column_slice(&self.q_diag))
            * dt
    }
    fn h_gyro(&self, x: &SVector<f64, 7>) -> f64 {
        x[2] + x[4]
    }
    fn h_ay(&self, x: &SVector<f64, 7>, u: &Input) -> f64 {
        self.vm.lateral_accel(x[0], x[1], x[2], &u.delta) + x[5]
    }
    fn h_wheels(&self, x: &SVector<f64, 7>, u: &Input) -> Option<[f64; 4]> {
        let k = x[6].max(0.5);
        Some(
            self.vm
                .hub_speeds(x[0], x[1], x[2], &u.delta)
                .map(|v| v / k),
        )
    }
    fn h_course(&self, x: &SVector<f64, 7>, _u: &Input) -> f64 {
        wrap_pi(x[3] + x[1].atan2(x[0].abs().max(0.1)))
    }
    fn h_speed(&self, x: &SVector<f64, 7>, _u: &Input) -> Option<f64> {
        Some(x[0].hypot(x[1]))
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

impl StateSpace<3> for ThesisModel {
    fn residual(&self, a: &SVector<f64, 3>, b: &SVector<f64, 3>) -> SVector<f64, 3> {
        residual_wrapped(a, b, 2)
    }
    fn add(&self, x: &SVector<f64, 3>, dx: &SVector<f64, 3>) -> SVector<f64, 3> {
        add_wrapped(x, dx, 2)
    }
}

impl DynModel<3> for ThesisModel {
    fn f(&self, x: &SVector<f64, 3>, u: &Input, dt: f64) -> SVector<f64, 3> {
        let (vy, r, psi) = self.vm.integrate(u.vx, x[0], x[1], x[2], &u.delta, dt);
        SVector::<f64, 3>::new(vy, r, wrap_pi(psi))
    }
    fn q(&self, dt: f64) -> SMatrix<f64, 3, 3> {
        SMatrix::<f64, 3, 3>::from_diagonal(&SVector::<f64, 3>::from_column_slice(&self.q_diag))
            * dt
    }
    fn h_gyro(&self, x: &SVector<f64, 3>) -> f64 {
        x[1]
    }
    fn h_ay(&self, x: &SVector<f64, 3>, u: &Input) -> f64 {
        self.vm.lateral_accel(u.vx, x[0], x[1], &u.delta)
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

/// Merges the streams into one time-ordered event list (ties: steering,
/// wheels, IMU, GPS).
fn events(prep: &Prepared, gps: &[GpsIn]) -> Vec<(f64, Ev)> {
    let mut ev: Vec<(f64, u8, Ev)> =
        Vec::with_capacity(prep.imu.len() + prep.wheels.len() + prep.steer.len() + gps.len());
    ev.extend(
        prep.steer
            .iter()
            .enumerate()
            .map(|(i, s)| (s.t, 0, Ev::Steer(i))),
    );
    ev.extend(
        prep.wheels
            .iter()
            .enumerate()
            .map(|(i, s)| (s.t, 1, Ev::Wheels(i))),
    );
    ev.extend(
        prep.imu
            .iter()
            .enumerate()
            .map(|(i, s)| (s.t, 2, Ev::Imu(i))),
    );
    ev.extend(gps.iter().enumerate().map(|(i, s)| (s.t, 3, Ev::Gps(i))));
    ev.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    ev.into_iter().map(|(t, _, e)| (t, e)).collect()
}

/// Runs one dynamics pass (forward UKF, then the unscented RTS smoother when
/// `smooth`), with GPS fixes already shifted by the latency.
pub fn run<M: DynModel<N>, const N: usize>(
    model: &M,
    x0: SVector<f64, N>,
    p0: SMatrix<f64, N, N>,
    prep: &Prepared,
    gps: &[GpsIn],
    cfg: &Config,
    smooth: bool,
) -> DynRun {
    let evs = events(prep, gps);
    let mut ukf = Ukf::new(x0, p0, &cfg.ukf);
    let mut u = Input::default();
    if let Some(w) = prep.wheels.first() {
        model.wheel_input(&mut u, &w.v, &ukf.x);
    }
    if let Some(s) = prep.steer.first() {
        u.delta = s.delta;
    }
    let m = &cfg.measurement;
    let r_gyro = SMatrix::<f64, 1, 1>::new(m.gyro_rad_s.powi(2));
    let r_ay = SMatrix::<f64, 1, 1>::new(m.ay_m_s2.powi(2));
    let r_wheel = SMatrix::<f64, 4, 4>::identity() * m.wheel_m_s.powi(2);
    let r_speed = SMatrix::<f64, 1, 1>::new(m.speed_m_s.powi(2));
    let scalar = |a: &Vector1<f64>, b: &Vector1<f64>| a - b;
    let angle = |a: &Vector1<f64>, b: &Vector1<f64>| Vector1::new(wrap_pi(a[0] - b[0]));

    let mut out = DynRun::default();
    out.states.reserve(prep.imu.len());
    // Smoother bookkeeping: one step per prediction; each IMU row points at one.
    let mut steps: Vec<SmootherStep<N>> = Vec::new();
    let mut row_step: Vec<(usize, Input)> = Vec::new();
    let mut t = evs.first().map(|e| e.0).unwrap_or(0.0);
    if smooth {
        steps.push(SmootherStep {
            x: ukf.x,
            p: ukf.p,
            x_pred: ukf.x,
            p_pred: ukf.p,
            cross: ukf.p,
        });
    }
    for (te, ev) in evs {
        let dt = te - t;
        if dt > 0.0 {
            let q = model.q(dt);
            let uu = u;
            let before = (ukf.x, ukf.p);
            let rec = ukf.predict(model, &q, |x| model.f(x, &uu, dt));
            if smooth {
                let last = steps.len() - 1;
                steps[last].x = before.0;
                steps[last].p = before.1;
                match rec {
                    Some(r) => {
                        steps[last].x_pred = r.x_pred;
                        steps[last].p_pred = r.p_pred;
                        steps[last].cross = r.cross;
                    }
                    None => {
                        // Rejected prediction: the state carries over unchanged.
                        steps[last].x_pred = before.0;
                        steps[last].p_pred = before.1;
                        steps[last].cross = before.1;
                    }
                }
                steps.push(SmootherStep {
                    x: ukf.x,
                    p: ukf.p,
                    x_pred: ukf.x,
                    p_pred: ukf.p,
                    cross: ukf.p,
                });
            }
            t = te;
        }
        match ev {
            Ev::Steer(i) => u.delta = prep.steer[i].delta,
            Ev::Wheels(i) => {
                let v = prep.wheels[i].v;
                model.wheel_input(&mut u, &v, &ukf.x);
                let uu = u;
                if model.h_wheels(&ukf.x, &uu).is_some() {
                    let z = Vector4::from_column_slice(&v);
                    ukf.update(
                        model,
                        &z,
                        &r_wheel,
                        |x| Vector4::from_column_slice(&model.h_wheels(x, &uu).unwrap_or([0.0; 4])),
                        |a, b| a - b,
                        None,
                    );
                }
            }
            Ev::Imu(i) => {
                let s = prep.imu[i];
                let uu = u;
                ukf.update(
                    model,
                    &Vector1::new(s.gz),
                    &r_gyro,
                    |x| Vector1::new(model.h_gyro(x)),
                    scalar,
                    None,
                );
                ukf.update(
                    model,
                    &Vector1::new(s.ay),
                    &r_ay,
                    |x| Vector1::new(model.h_ay(x, &uu)),
                    scalar,
                    None,
                );
                if smooth {
                    row_step.push((steps.len() - 1, u));
                } else {
                    out.states.push(model.read(s.t, &ukf.x, &ukf.p, &u));
                }
            }
            Ev::Gps(i) => {
                let g = gps[i];
                let uu = u;
                let Some(speed) = g.speed else { continue };
                if speed < m.min_speed_m_s {
                    continue;
                }
                if let Some(c) = g.course.filter(|_| cfg.gps.use_course) {
                    let sd = m.course_deg.to_radians().hypot(m.course_speed_m_s / speed);
                    let r = SMatrix::<f64, 1, 1>::new(sd * sd);
                    let o = ukf.update(
                        model,
                        &Vector1::new(c),
                        &r,
                        |x| Vector1::new(model.h_course(x, &uu)),
                        angle,
                        Some(cfg.gps.gate_nis_per_dof * 2.0),
                    );
                    out.innovations.push(Innovation {
                        t: g.t,
                        sensor: "gps_course",
                        nis: o.nis,
                        dof: 1,
                        accepted: o.accepted,
                        ln_det_s: o.ln_det_s,
                    });
                }
                if cfg.gps.use_speed && model.h_speed(&ukf.x, &uu).is_some() {
                    let o = ukf.update(
                        model,
                        &Vector1::new(speed),
                        &r_speed,
                        |x| Vector1::new(model.h_speed(x, &uu).unwrap_or(0.0)),
                        scalar,
                        Some(cfg.gps.gate_nis_per_dof * 2.0),
                    );
                    out.innovations.push(Innovation {
                        t: g.t,
                        sensor: "gps_speed",
                        nis: o.nis,
                        dof: 1,
                        accepted: o.accepted,
                        ln_det_s: o.ln_det_s,
                    });
                }
            }
        }
    }
    if smooth {
        let last = steps.len() - 1;
        steps[last].x = ukf.x;
        steps[last].p = ukf.p;
        rts_smooth(
            &mut steps,
            |a, b| model.residual(a, b),
            |a, b| model.add(a, b),
        );
        for (k, ((si, uu), imu)) in row_step.iter().zip(&prep.imu).enumerate() {
            let _ = k;
            out.states
                .push(model.read(imu.t, &steps[*si].x, &steps[*si].p, uu));
        }
    }
    out.repairs = ukf.repairs;
    out.rejected_steps = ukf.rejected;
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
