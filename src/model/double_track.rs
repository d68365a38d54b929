//! The double-track (four-wheel) planar vehicle model, eq. 2.25–2.26.
//!
//! Body frame x forward, y left, z up. States vx, vy (m/s) and yaw rate r
//! (rad/s); inputs the four road-wheel angles δᵢ (four-wheel steering) and,
//! optionally, longitudinal tyre forces. Lateral tyre forces come from
//! [`TyreModel`]; vertical loads are static or, with `load_transfer`, shifted
//! by the longitudinal and lateral accelerations (CoG height over wheelbase
//! and track). The single-track (bicycle) model of eq. 2.24 is the same
//! body with each axle's two wheels merged at the centre line
//! ([`DoubleTrack::single_track`]).
//!
//! At very low speed the slip angles are singular (v → 0); callers switch to a
//! kinematic model there (see `estimator/` and `sim/`). Here wheel velocities
//! below `V_MIN` are clamped so that no NaN can come out.
use crate::model::slip::slip_angles;
pub use crate::model::slip::V_MIN;
use crate::model::tyre::TyreModel;
use crate::vehicle::{Vehicle, G};

/// Per-wheel inputs of the model.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WheelInputs {
    /// Road-wheel angles fl, fr, rl, rr, rad, + = left.
    pub delta: [f64; 4],
    /// Longitudinal tyre forces fl, fr, rl, rr in the wheel frame, N.
    pub fx: [f64; 4],
}

/// Forces on the body and what an IMU at the CoG would read.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BodyForces {
    /// Sum of forces along body x, N.
    pub fx: f64,
    /// Sum of forces along body y, N.
    pub fy: f64,
    /// Yaw moment about the CoG, N m.
    pub mz: f64,
    /// Lateral tyre forces in the wheel frames, N.
    pub fy_wheel: [f64; 4],
    /// Vertical loads used, N.
    pub fz: [f64; 4],
    /// Slip angles, rad.
    pub alpha: [f64; 4],
}

/// State derivatives and the specific forces of the body.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Derivatives {
    /// dvx/dt, m/s².
    pub dvx: f64,
    /// dvy/dt, m/s².
    pub dvy: f64,
    /// dr/dt, rad/s².
    pub dr: f64,
    /// Longitudinal specific force (what an accelerometer reads), m/s².
    pub ax: f64,
    /// Lateral specific force, m/s² (= ΣFy/m = dvy/dt + r vx).
    pub ay: f64,
}

/// The double-track model of one vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct DoubleTrack {
    /// Which lateral tyre force model.
    pub tyre: TyreModel,
    /// Shift vertical loads with the accelerations (needs `cog_height_m`).
    pub load_transfer: bool,
    m: f64,
    jz: f64,
    pos: [(f64, f64); 4],
    c_alpha: [f64; 4],
    fz0: [f64; 4],
    h: f64,
    wheelbase: f64,
    track: [f64; 2],
    mf: crate::vehicle::MagicFormula,
    /// Σ Cα, N/rad, and Σ Cα (x² + y²), N m²/rad (for the time constant).
    c_sum: f64,
    cx2_sum: f64,
}

impl DoubleTrack {
    /// The double-track model of `v` with the given tyre model.
    pub fn new(v: &Vehicle, tyre: TyreModel, load_transfer: bool) -> Self {
        let (cf, cr) = (
            v.cornering_stiffness_front_n_per_rad,
            v.cornering_stiffness_rear_n_per_rad,
        );
        let (zf, zr) = (v.static_load_front_n(), v.static_load_rear_n());
        DoubleTrack {
            tyre,
            load_transfer,
            m: v.mass_kg,
            jz: v.yaw_inertia_kg_m2,
            pos: v.wheel_positions(),
            c_alpha: [cf, cf, cr, cr],
            fz0: [zf, zf, zr, zr],
            h: v.cog_height_m,
            wheelbase: v.wheelbase_m,
            track: [v.track_front_m, v.track_rear_m],
            mf: v.magic_formula,
            c_sum: 0.0,
            cx2_sum: 0.0,
        }
        .with_sums()
    }

    /// Fills the stiffness sums of [`DoubleTrack::lateral_time_constant`].
    fn with_sums(mut self) -> Self {
        self.c_sum = self.c_alpha.iter().sum();
        self.cx2_sum = self
            .c_alpha
            .iter()
            .zip(&self.pos)
            .map(|(c, p)| c * (p.0 * p.0 + p.1 * p.1))
            .sum();
        self
    }

    /// The single-track model of eq. 2.24: the same vehicle with zero track,
    /// so both wheels of an axle see the same slip angle.
    pub fn single_track(v: &Vehicle, tyre: TyreModel) -> Self {
        let mut m = Self::new(v, tyre, false);
        for p in &mut m.pos {
            p.1 = 0.0;
        }
        m.with_sums()
    }

    /// Mass m, kg.
    pub fn mass(&self) -> f64 {
        self.m
    }

    /// Sum of all four cornering stiffnesses, N/rad.
    pub fn total_cornering_stiffness(&self) -> f64 {
        self.c_alpha.iter().sum()
    }

    /// Vertical loads, N, given the body's specific forces (m/s²) for load transfer.
    pub fn vertical_loads(&self, ax: f64, ay: f64) -> [f64; 4] {
        if !self.load_transfer {
            return self.fz0;
        }
        let long = 0.5 * self.m * ax * self.h / self.wheelbase; // per wheel
        let lat_total = self.m * ay * self.h; // moment, shared by the axles by static load
        let share_f = self.fz0[0] / (self.fz0[0] + self.fz0[2]);
        let lat_f = lat_total * share_f / self.track[0];
        let lat_r = lat_total * (1.0 - share_f) / self.track[1];
        // Positive ay (leftward force) loads the right wheels.
        let z = [
            self.fz0[0] - long - lat_f,
            self.fz0[1] - long + lat_f,
            self.fz0[2] + long - lat_r,
            self.fz0[3] + long + lat_r,
        ];
        let mg = self.m * G;
        z.map(|f| f.clamp(0.0, mg))
    }

    /// Tyre and body forces at state (vx, vy, r); `acc` = (ax, ay) for load
    /// transfer. The simulator's model: slip angles with the C library's
    /// `atan` (the estimator's [`DoubleTrack::lateral_derivatives_trig`] has
    /// its own, see there).
    pub fn forces(&self, vx: f64, vy: f64, r: f64, u: &WheelInputs, acc: (f64, f64)) -> BodyForces {
        let mut sin = [0.0; 4];
        let mut cos = [0.0; 4];
        for i in 0..4 {
            (sin[i], cos[i]) = u.delta[i].sin_cos();
        }
        let fx = &u.fx;
        let fz = self.vertical_loads(acc.0, acc.1);
        let mut out = BodyForces {
            fz,
            ..Default::default()
        };
        for i in 0..4 {
            let (xi, yi) = self.pos[i];
            let (s, c) = (sin[i], cos[i]);
            // Wheel-frame velocity; slip from the wheel's own heading.
            let (vlong, vlat) = self.wheel_velocity(i, vx, vy, r, s, c);
            let alpha = -(vlat / vlong.abs().max(V_MIN)).atan();
            let fy = self
                .tyre
                .lateral_force(alpha, self.c_alpha[i], fz[i], &self.mf);
            let fxw = fx[i];
            let fxb = fxw * c - fy * s;
            let fyb = fxw * s + fy * c;
            out.fx += fxb;
            out.fy += fyb;
            out.mz += xi * fyb - yi * fxb;
            out.fy_wheel[i] = fy;
            out.alpha[i] = alpha;
        }
        out
    }

    /// (dvy/dt, dr/dt, a_y) of eq. 2.25–2.26 without longitudinal tyre
    /// forces and at static loads, from the sines and cosines of the
    /// road-wheel angles: the lateral part of [`DoubleTrack::derivatives`]
    /// that the estimator evaluates at every sigma point.
    ///
    /// The same sums as [`DoubleTrack::forces`] with Fx = 0 and the loads
    /// at zero acceleration (which load transfer leaves static), term for
    /// term, but written for this case alone: no force record is filled,
    /// the four wheels are computed side by side, and the slip angles take
    /// [`slip_angles`]'s inlined arctangent (within 2.2·10⁻¹⁶ relative of
    /// the C library's, see `model::slip`). What it saves is measured in
    /// `docs/performance.md`.
    #[inline(always)]
    pub fn lateral_derivatives_trig(
        &self,
        vx: f64,
        vy: f64,
        r: f64,
        sin: &[f64; 4],
        cos: &[f64; 4],
    ) -> (f64, f64, f64) {
        // Lane by lane (the four wheels side by side, which the compiler
        // can keep in vector registers): wheel velocities, slip angles,
        // lateral forces, then the sums in wheel order.
        let (mut v_lat, mut v_long) = ([0.0; 4], [0.0; 4]);
        for i in 0..4 {
            (v_long[i], v_lat[i]) = self.wheel_velocity(i, vx, vy, r, sin[i], cos[i]);
        }
        let alpha = slip_angles(&v_lat, &v_long);
        let mut fy = [0.0; 4];
        for i in 0..4 {
            fy[i] = self
                .tyre
                .lateral_force(alpha[i], self.c_alpha[i], self.fz0[i], &self.mf);
        }
        let (mut fy_sum, mut mz) = (0.0, 0.0);
        for i in 0..4 {
            let (xi, yi) = self.pos[i];
            // Body-frame components of the wheel's lateral force (eq. 2.25).
            let (fxb, fyb) = (-(fy[i] * sin[i]), fy[i] * cos[i]);
            fy_sum += fyb;
            mz += xi * fyb - yi * fxb;
        }
        let ay = fy_sum / self.m;
        (ay - r * vx, mz / self.jz, ay)
    }

    /// Velocity of wheel `i` along and across its own heading (sin δᵢ = `s`,
    /// cos δᵢ = `c`), m/s, at body state (vx, vy, r): the wheel point's
    /// velocity rotated into the wheel frame.
    #[inline(always)]
    fn wheel_velocity(&self, i: usize, vx: f64, vy: f64, r: f64, s: f64, c: f64) -> (f64, f64) {
        let (xi, yi) = self.pos[i];
        let vxi = vx - r * yi;
        let vyi = vy + r * xi;
        (c * vxi + s * vyi, -s * vxi + c * vyi)
    }

    /// State derivatives (eq. 2.25–2.26) at (vx, vy, r).
    pub fn derivatives(
        &self,
        vx: f64,
        vy: f64,
        r: f64,
        u: &WheelInputs,
        acc: (f64, f64),
    ) -> Derivatives {
        let f = self.forces(vx, vy, r, u, acc);
        let ax = f.fx / self.m;
        let ay = f.fy / self.m;
        Derivatives {
            dvx: ax + r * vy,
            dvy: ay - r * vx,
            dr: f.mz / self.jz,
            ax,
            ay,
        }
    }

    /// Shortest time constant of the lateral dynamics at speed `vx`, s
    /// (m·vx/ΣCα and Jz·vx/Σ Cα x²): sets the integration step.
    #[inline]
    pub fn lateral_time_constant(&self, vx: f64) -> f64 {
        let v = vx.abs().max(V_MIN);
        (self.m * v / self.c_sum).min(self.jz * v / self.cx2_sum)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The estimator's lean lateral derivatives are the full model's
    /// (`derivatives` on `forces`, C library `atan`) at Fx = 0, to rounding,
    /// for both tyre models, both bodies, skids included.
    #[test]
    fn lateral_derivatives_equal_the_full_model_at_zero_fx() {
        let v = Vehicle::rcv();
        let models = [
            DoubleTrack::new(&v, TyreModel::Linear, false),
            DoubleTrack::new(&v, TyreModel::MagicFormula, false),
            DoubleTrack::new(&v, TyreModel::Linear, true),
            DoubleTrack::single_track(&v, TyreModel::Linear),
        ];
        let states = [
            (10.0, 0.3, 0.2),
            (25.0, -0.8, -0.4),
            (2.0, 1.5, 1.0), // |v_lat| > 0.66 |v_long|: the reduced arctangent
            (0.05, 0.0, 0.0),
            (-3.0, 0.2, 0.1),
        ];
        let steer = [[0.05, 0.052, -0.01, -0.01], [0.4, 0.38, 0.1, 0.1], [0.0; 4]];
        for m in &models {
            for &(vx, vy, r) in &states {
                for delta in &steer {
                    let u = WheelInputs {
                        delta: *delta,
                        fx: [0.0; 4],
                    };
                    let full = m.derivatives(vx, vy, r, &u, (0.0, 0.0));
                    let (sin, cos) = (delta.map(f64::sin), delta.map(f64::cos));
                    let (dvy, dr, ay) = m.lateral_derivatives_trig(vx, vy, r, &sin, &cos);
                    for (got, want) in [(dvy, full.dvy), (dr, full.dr), (ay, full.ay)] {
                        let tol = 1e-12 * (1.0 + want.abs());
                        assert!((got - want).abs() < tol, "{got} vs {want} at {vx} {vy} {r}");
                    }
                }
            }
        }
    }
}
