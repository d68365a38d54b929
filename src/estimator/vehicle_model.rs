//! The vehicle model as the dynamics UKF uses it: the double-track (or
//! single-track) body of `model/`, blended with a kinematic model at low
//! speed and integrated with sub-steps.
//!
//! Why: with linear tyres the lateral dynamics have a time constant of
//! m·vx/ΣCα — milliseconds below a few m/s — and slip angles are singular at
//! standstill, where real logs start and end. So:
//! - below `v_kinematic_m_s` the model is kinematic: vy and r relax (time
//!   constant `kinematic_tau_s`) to the values of a rolling bicycle with four-
//!   wheel steering, vy = vx (lf tan δr + lr tan δf)/L, r = vx (tan δf − tan δr)/L,
//!   which are exact at standstill (everything zero);
//! - above `v_dynamic_m_s` it is the dynamic model (eq. 2.25–2.26);
//! - in between the two derivatives are blended linearly in vx;
//! - the integration (Heun, second order) takes sub-steps no longer than
//!   `substep_fraction` × the lateral time constant, so it stays stable
//!   whatever the IMU rate.
//!
//! Speed: the UKF evaluates the model at 15 sigma points and two Heun
//! stages per sub-step, all at the same steering. Everything that depends on
//! the road-wheel angles only (their sines and cosines, the tangents of the
//! kinematic model) is computed once per step in a [`Steer`], not per call.
use crate::config::{BodyModel, DynamicsConfig};
use crate::model::DoubleTrack;
use crate::vehicle::Vehicle;

/// Road-wheel angles with the trigonometry the model needs of them.
/// The default is straight ahead (δ = 0: cos δ = 1), which a log without a
/// steering stream holds throughout.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Steer {
    /// Road-wheel angles fl, fr, rl, rr, rad.
    pub delta: [f64; 4],
    /// sin δᵢ.
    pub sin: [f64; 4],
    /// cos δᵢ.
    pub cos: [f64; 4],
    /// tan of the mean front angle, tan((δ_fl + δ_fr)/2).
    pub tan_front: f64,
    /// tan of the mean rear angle.
    pub tan_rear: f64,
}

impl Default for Steer {
    /// Straight ahead: a zero `Steer` (cos δ = 0) would make every hub speed
    /// 0 whatever vx is, and the wheel speeds would say nothing.
    fn default() -> Self {
        Steer::new(&[0.0; 4])
    }
}

impl Steer {
    /// The trigonometry of road-wheel angles `delta` (rad).
    pub fn new(delta: &[f64; 4]) -> Self {
        let mut s = Steer {
            delta: *delta,
            sin: [0.0; 4],
            cos: [1.0; 4],
            tan_front: (0.5 * (delta[0] + delta[1])).tan(),
            tan_rear: (0.5 * (delta[2] + delta[3])).tan(),
        };
        for i in 0..4 {
            (s.sin[i], s.cos[i]) = delta[i].sin_cos();
        }
        s
    }
}

/// The blended, sub-stepped model of one vehicle.
#[derive(Debug, Clone)]
pub struct VehicleModel {
    body: DoubleTrack,
    cfg: DynamicsConfig,
    lf: f64,
    lr: f64,
    wheelbase: f64,
    pos: [(f64, f64); 4],
}

impl VehicleModel {
    pub fn new(v: &Vehicle, cfg: &DynamicsConfig) -> Self {
        let body = match cfg.model {
            BodyModel::DoubleTrack => DoubleTrack::new(v, cfg.tyre, false),
            BodyModel::SingleTrack => DoubleTrack::single_track(v, cfg.tyre),
        };
        VehicleModel {
            body,
            cfg: *cfg,
            lf: v.lf(),
            lr: v.lr(),
            wheelbase: v.wheelbase_m,
            pos: v.wheel_positions(),
        }
    }

    /// Weight of the dynamic model at speed vx (0 = kinematic, 1 = dynamic).
    #[inline]
    pub fn blend(&self, vx: f64) -> f64 {
        let (a, b) = (self.cfg.v_kinematic_m_s, self.cfg.v_dynamic_m_s);
        ((vx.abs() - a) / (b - a)).clamp(0.0, 1.0)
    }

    /// Kinematic (vy, r) of a rolling four-wheel-steered bicycle at speed vx.
    #[inline]
    pub fn kinematic(&self, vx: f64, st: &Steer) -> (f64, f64) {
        let (tf, tr) = (st.tan_front, st.tan_rear);
        (
            vx * (self.lf * tr + self.lr * tf) / self.wheelbase,
            vx * (tf - tr) / self.wheelbase,
        )
    }

    /// (dvy/dt, dr/dt, lateral specific force) at (vx, vy, r).
    ///
    /// Always inlined into `integrate`: left to LLVM's heuristics it was
    /// outlined after an unrelated change elsewhere in the crate (the cost
    /// is in `docs/performance.md`).
    #[inline(always)]
    pub fn derivatives(&self, vx: f64, vy: f64, r: f64, st: &Steer) -> (f64, f64, f64) {
        let l = self.blend(vx);
        let (mut dvy, mut dr, mut ay) = (0.0, 0.0, 0.0);
        if l > 0.0 {
            let (a, b, c) = self
                .body
                .lateral_derivatives_trig(vx, vy, r, &st.sin, &st.cos);
            dvy += l * a;
            dr += l * b;
            ay += l * c;
        }
        if l < 1.0 {
            let (vyk, rk) = self.kinematic(vx, st);
            let tau = self.cfg.kinematic_tau_s;
            let dvyk = (vyk - vy) / tau;
            dvy += (1.0 - l) * dvyk;
            dr += (1.0 - l) * (rk - r) / tau;
            ay += (1.0 - l) * (dvyk + r * vx);
        }
        (dvy, dr, ay)
    }

    /// Lateral specific force a_y the model predicts, m/s².
    #[inline]
    pub fn lateral_accel(&self, vx: f64, vy: f64, r: f64, st: &Steer) -> f64 {
        self.derivatives(vx, vy, r, st).2
    }

    /// Integrates (vy, r, ψ) over dt at constant vx and steering; returns the new values.
    pub fn integrate(
        &self,
        vx: f64,
        vy: f64,
        r: f64,
        psi: f64,
        st: &Steer,
        dt: f64,
    ) -> (f64, f64, f64) {
        if dt <= 0.0 {
            return (vy, r, psi);
        }
        let tau = self
            .body
            .lateral_time_constant(vx)
            .min(self.cfg.kinematic_tau_s);
        let hmax = (self.cfg.substep_fraction * tau).max(1e-5);
        let n = ((dt / hmax).ceil() as usize).clamp(1, 10_000);
        let h = dt / n as f64;
        let (mut vy, mut r, mut psi) = (vy, r, psi);
        for _ in 0..n {
            let (a1, b1, _) = self.derivatives(vx, vy, r, st);
            let (vy1, r1) = (vy + h * a1, r + h * b1);
            let (a2, b2, _) = self.derivatives(vx, vy1, r1, st);
            psi += 0.5 * h * (r + r1);
            vy += 0.5 * h * (a1 + a2);
            r += 0.5 * h * (b1 + b2);
        }
        (vy, r, psi)
    }

    /// Hub speed of each wheel along its own heading, m/s (fl, fr, rl, rr).
    #[inline]
    pub fn hub_speeds(&self, vx: f64, vy: f64, r: f64, st: &Steer) -> [f64; 4] {
        let mut out = [0.0; 4];
        for i in 0..4 {
            let (xi, yi) = self.pos[i];
            let (s, c) = (st.sin[i], st.cos[i]);
            out[i] = c * (vx - r * yi) + s * (vy + r * xi);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::TyreModel;

    /// Steady-state cornering of the linear single-track model against the
    /// closed form: r/δ = (vx/L) / (1 + K vx²), K = m (lr Cr − lf Cf) / (L² Cf Cr)
    /// with axle stiffnesses Cf = 2 Cα,f, Cr = 2 Cα,r (understeer gradient).
    #[test]
    fn steady_state_yaw_rate_matches_the_understeer_gradient() {
        let mut v = Vehicle::rav4();
        v.cornering_stiffness_rear_n_per_rad = 80_000.0; // make it understeer
        let cfg = DynamicsConfig {
            tyre: TyreModel::Linear,
            ..Default::default()
        };
        for model in [BodyModel::SingleTrack, BodyModel::DoubleTrack] {
            let m = VehicleModel::new(&v, &DynamicsConfig { model, ..cfg });
            let (vx, delta) = (20.0, 0.01);
            let d = [delta, delta, 0.0, 0.0];
            let (mut vy, mut r, mut psi) = (0.0, 0.0, 0.0);
            for _ in 0..2000 {
                (vy, r, psi) = m.integrate(vx, vy, r, psi, &Steer::new(&d), 0.01);
            }
            let (cf, cr) = (2.0 * 60_000.0, 2.0 * 80_000.0);
            let (lf, lr, l) = (v.lf(), v.lr(), v.wheelbase_m);
            let k = v.mass_kg * (lr * cr - lf * cf) / (l * l * cf * cr);
            let expected = vx / l / (1.0 + k * vx * vx) * delta;
            // The closed form is linear in δ; the model keeps cos δ and atan: O(δ²) ≈ 1e-4.
            let tol = if model == BodyModel::SingleTrack {
                2e-4
            } else {
                5e-3
            };
            assert!(
                (r - expected).abs() < tol * expected,
                "{model:?}: {r} vs {expected}"
            );
            assert!(psi.is_finite());
        }
    }

    #[test]
    fn standstill_is_exact_and_finite() {
        let m = VehicleModel::new(&Vehicle::rcv(), &DynamicsConfig::default());
        let (vy, r, psi) = m.integrate(
            0.0,
            0.0,
            0.0,
            1.0,
            &Steer::new(&[0.2, 0.2, -0.1, -0.1]),
            0.01,
        );
        assert_eq!((vy, r, psi), (0.0, 0.0, 1.0));
        // Slightly moving and stiff: must stay finite and bounded.
        let (vy, r, _) = m.integrate(2.0, 0.5, 0.3, 0.0, &Steer::new(&[0.2, 0.2, 0.0, 0.0]), 0.01);
        assert!(vy.is_finite() && r.is_finite() && vy.abs() < 1.0 && r.abs() < 1.0);
    }
}
