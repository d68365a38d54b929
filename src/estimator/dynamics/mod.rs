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
//! period, zero on average). Why: it halves the predictions per IMU step;
//! the accuracy it costs is measured in `docs/performance.md`. Across a
//! longer gap wheel and steering samples are processed at their own stamps.
//!
//! A sensor error that is not selected is frozen (its variance kept at
//! 1e-12, no process noise), so it stays at its nominal value.
//!
//! Modules by job: [`models`] (the two layouts), [`event_loop`] (the loop).
use std::cell::Cell;

use nalgebra::{SMatrix, SVector, Vector1, Vector4};

use crate::config::{Config, Method, VxMethod};
use crate::estimator::preprocess::{regression_vx, wheel_mean, GpsIn, ImuIn, Prepared};
use crate::estimator::vehicle_model::{Steer, VehicleModel};
use crate::filter::smoother::{smooth_backward_as, GainStep, Steps};
use crate::filter::ukf::{StateSpace, Ukf, UpdateOutcome};
use crate::geo::wrap_pi;
use crate::vehicle::Vehicle;

mod event_loop;
mod models;

pub use event_loop::*;
pub use models::*;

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
    /// 1-σ of `gyro_bias` (rad/s), `ay_bias` (m/s²) and `wheel_scale`
    /// (dimensionless): for the sensor-error history (≈ 0 when a state is
    /// held, 0 in the thesis layout, which has none of them).
    pub sd_gyro_bias: f64,
    pub sd_ay_bias: f64,
    pub sd_wheel_scale: f64,
}

impl DynState {
    /// Sets every σ to NaN: the state of a pass that did not smooth its
    /// covariances ([`Smoothing::Means`]).
    pub fn forget_sd(&mut self) {
        for sd in [
            &mut self.sd_vx,
            &mut self.sd_vy,
            &mut self.sd_r,
            &mut self.sd_psi,
            &mut self.sd_gyro_bias,
            &mut self.sd_ay_bias,
            &mut self.sd_wheel_scale,
        ] {
            *sd = f64::NAN;
        }
    }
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

impl Innovation {
    /// The record of one update of `dof` components from `sensor` at `t`, s.
    pub fn of_update(t: f64, sensor: &'static str, dof: usize, o: &UpdateOutcome) -> Self {
        Innovation {
            t,
            sensor,
            nis: o.nis,
            dof,
            accepted: o.accepted,
            ln_det_s: o.ln_det_s,
        }
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A smoothed pass that forms its gains on a second thread gives the
    /// states, σ and innovations of one that forms them inline, bit for
    /// bit, for both smoothers (slalom and circle).
    #[test]
    fn the_gain_thread_changes_no_number() {
        use crate::sim::{simulate, Scenario, SimConfig};
        let v = Vehicle::rcv();
        for scenario in [Scenario::Slalom, Scenario::Circle] {
            let mut sim = SimConfig::new(scenario);
            sim.duration_s = Some(30.0);
            let log = simulate(&sim, &v);
            let cfg = Config::default();
            let (bank, vmin) = (cfg.road.bank_rad, cfg.measurement.min_speed_m_s);
            let prep = crate::estimator::preprocess::prepare(&log, &v, bank, vmin);
            for smoothing in [Smoothing::Full, Smoothing::Means] {
                let run = |thread| {
                    let m = FullModel::new(&v, &cfg);
                    let (x0, p0) = FullModel::init(&cfg, 5.0, 0.0, 0.0);
                    let on = (&prep, prep.gps.as_slice());
                    filter_pass_on(&m, (x0, p0), on, &cfg, smoothing, true, thread).unwrap()
                };
                let (a, b) = (run(true), run(false));
                assert!(a.states.len() > 1000);
                let bits = |r: &DynRun| -> Vec<u64> {
                    r.states
                        .iter()
                        .flat_map(|s| [s.vx, s.vy, s.r, s.psi, s.sd_vx, s.sd_psi, s.wheel_scale])
                        .map(f64::to_bits)
                        .collect()
                };
                assert_eq!(bits(&a), bits(&b), "{scenario:?} {smoothing:?}");
                assert_eq!(a.forward, b.forward);
                assert_eq!(a.innovations, b.innovations);
            }
        }
    }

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
                assert_eq!((c.x, c.p()), (a.x, a.p()));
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
            assert_eq!((a.x, a.p(), oa.nis), (b.x, b.p(), ob.nis));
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
