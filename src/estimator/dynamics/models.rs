//! The two state layouts of the dynamics UKF: [`FullModel`] (the default,
//! seven states) and [`ThesisModel`] (the thesis' three).

use super::*;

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
pub(super) fn wrap(a: f64) -> f64 {
    if a > -std::f64::consts::PI && a <= std::f64::consts::PI {
        a
    } else {
        wrap_pi(a)
    }
}

/// a ⊖ b for a state whose component `angle` is an angle.
pub(super) fn residual_wrapped<const N: usize>(
    a: &SVector<f64, N>,
    b: &SVector<f64, N>,
    angle: usize,
) -> SVector<f64, N> {
    let mut d = a - b;
    d[angle] = wrap(d[angle]);
    d
}

/// x ⊕ dx for a state whose component `angle` is an angle.
pub(super) fn add_wrapped<const N: usize>(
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
            sd_gyro_bias: p[(4, 4)].max(0.0).sqrt(),
            sd_ay_bias: p[(5, 5)].max(0.0).sqrt(),
            sd_wheel_scale: p[(6, 6)].max(0.0).sqrt(),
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
            sd_gyro_bias: 0.0,
            sd_ay_bias: 0.0,
            sd_wheel_scale: 0.0,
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
