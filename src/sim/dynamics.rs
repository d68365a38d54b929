//! Truth vehicle dynamics and the simulated driver.
//!
//! **Body.** Planar state (x, y, ψ, vx, vy, r): position in the ENU plane of
//! the log's origin, m; yaw ψ, rad, ENU counter-clockwise from east; body
//! velocities vx (forward), vy (left), m/s; yaw rate r, rad/s. Lateral and
//! yaw dynamics are the double-track model of eq. 2.25–2.26
//! ([`crate::model::DoubleTrack`]) with Magic Formula tyres (eq. 2.20) and
//! load transfer (the previous step's specific forces shift the loads).
//! Longitudinal: the four in-wheel motors share the drive/brake force
//! equally (force in each wheel's frame), rolling resistance and air drag
//! oppose motion, and the road slope adds −m g sin(slope); the rotating
//! parts add their mass to the longitudinal inertia:
//! (m + m_rot)(v̇x − r vy) = ΣFx. The tyres roll without longitudinal slip.
//! The road is a plane tilted by constant bank and slope angles *as the
//! vehicle sees them* (the constants of eq. 3.1): gravity adds −m g sin(bank)
//! along body y (bank + = left side up), so the lateral specific force an
//! accelerometer reads is a_y + g sin(bank) (eq. 2.32).
//!
//! **Low speed.** Below [`V_KIN_LO`] the body follows a kinematic 4WS
//! bicycle (vy and r relax with time constant [`TAU_KIN_S`] to the values
//! the steering geometry sets: tan β = (lr tan δf + lf tan δr)/L,
//! r = vx (tan δf − tan δr)/L); above [`V_KIN_HI`] the full double track;
//! between, the derivatives are blended with a smoothstep weight. So slip
//! angles never blow up at standstill. The vehicle never reverses (vx ≥ 0)
//! and is held still (all velocities 0) while parked.
//!
//! **Integration.** Classical RK4 at a fixed step (1 ms by default), inputs
//! held over a step.
//!
//! **Driver** (run at [`CONTROL_HZ`], zero-order hold):
//! - Speed: PI on the path's speed profile with the profile's acceleration
//!   and the known resistances as feed-forward; force limited to
//!   +3 m/s² / −6 m/s² times the longitudinal inertia.
//! - Path: a Stanley-type law in curvature form on the *course* (velocity
//!   direction) χ = ψ + atan(vy / vx): κ_cmd = κ_path(s + v·0.25 s) − k_y e_y
//!   − k_χ (χ − θ_path) − k_i ∫e_y ds, with gains set in the distance domain
//!   (e_y'' + k_χ e_y' + k_y e_y = 0 per metre, ω = 0.25 /m, ζ = 0.8), so
//!   speed-independent. The curvature becomes front/rear bicycle angles by the
//!   kinematic relation tan δf − tan δr = L κ, then per-wheel angles by
//!   Ackermann geometry about the common instantaneous centre
//!   (tan δi = (κ (xi − lf) + tan δf) / (1 − yi κ)).
//! - Rear steering (four-wheel-steered vehicles only): δr = −k(v) δf with
//!   k(v) = clamp(0.5 (1 − v / 10 m/s), −0.3, 0.5): counter-phase at low
//!   speed (k = 0.5 at standstill, smaller turning circle), zero at 10 m/s,
//!   in phase above (k < 0). Two-wheel-steered vehicles keep δr = 0.
//! - Every road-wheel angle is clamped to ±`max_steer_rad`; the bicycle
//!   angles change at most [`STEER_RATE_RAD_S`].
use crate::model::{DoubleTrack, TyreModel, WheelInputs};
use crate::sim::path::Path;
use crate::vehicle::{Vehicle, G};

/// Below this speed (m/s) the body is purely kinematic.
pub const V_KIN_LO: f64 = 1.0;
/// Above this speed (m/s) the body is the full double-track model.
pub const V_KIN_HI: f64 = 2.0;
/// Relaxation time of vy and r to their kinematic values, s.
pub const TAU_KIN_S: f64 = 0.02;
/// Rate of the driver's decisions, Hz.
pub const CONTROL_HZ: f64 = 100.0;
/// Largest steering rate of the bicycle angles, rad/s.
pub const STEER_RATE_RAD_S: f64 = 1.0;
/// Rolling-resistance coefficient, dimensionless (assumed).
pub const ROLLING_RESISTANCE: f64 = 0.012;
/// Drag area Cd·A, m² (assumed), with air density 1.2 kg/m³.
pub const DRAG_AREA_M2: f64 = 0.8;

/// The body state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct State {
    /// East, m.
    pub x: f64,
    /// North, m.
    pub y: f64,
    /// Yaw, rad, ENU counter-clockwise from east (unwrapped).
    pub psi: f64,
    /// Body longitudinal velocity, m/s.
    pub vx: f64,
    /// Body lateral velocity, m/s.
    pub vy: f64,
    /// Yaw rate, rad/s.
    pub r: f64,
}

impl State {
    fn add(&self, d: &State, h: f64) -> State {
        State {
            x: self.x + h * d.x,
            y: self.y + h * d.y,
            psi: self.psi + h * d.psi,
            vx: self.vx + h * d.vx,
            vy: self.vy + h * d.vy,
            r: self.r + h * d.r,
        }
    }
}

/// What the sensors need at one instant besides the state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Snapshot {
    /// Time, s.
    pub t: f64,
    pub state: State,
    /// Specific force along body x, m/s² (accelerometer, eq. 2.32 without noise).
    pub fx: f64,
    /// Specific force along body y, m/s² (includes g sin(bank)).
    pub fy: f64,
    /// Road-wheel angles fl, fr, rl, rr, rad.
    pub delta: [f64; 4],
    /// Yaw acceleration ṙ, rad/s² (lever-arm terms of an IMU off the CoG).
    pub r_dot: f64,
}

/// Constant road angles seen by the vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Road {
    /// Bank, rad, + = left side up.
    pub bank: f64,
    /// Slope, rad, + = uphill.
    pub slope: f64,
}

/// Phase of the drive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Parked before the start.
    ParkedStart,
    /// Following the path.
    Driving,
    /// Braking to a halt at the end of the path.
    Stopping,
    /// Parked at the end.
    ParkedEnd,
}

/// The simulated vehicle and its driver.
#[derive(Debug, Clone)]
pub struct Sim<'a> {
    model: DoubleTrack,
    veh: &'a Vehicle,
    path: &'a Path,
    road: Road,
    /// Mass m, kg.
    m: f64,
    /// Longitudinal inertia m + m_rot, kg.
    m_long: f64,
    pub state: State,
    pub phase: Phase,
    /// Current inputs.
    inputs: WheelInputs,
    /// Bicycle angles front, rear, rad (rate-limited).
    bike: (f64, f64),
    /// Specific forces of the last evaluation, m/s² (load transfer).
    spec: (f64, f64),
    /// Path index hint, arc length s m.
    hint: usize,
    pub s: f64,
    /// Integral states: speed error, m/s·s; cross-track, m·m.
    int_v: f64,
    int_y: f64,
    /// Derivatives at the current state and inputs, if already evaluated.
    k1: Option<(State, f64, f64)>,
}

fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// Rear-to-front steering ratio law of the module doc: δr = −k(v) δf.
pub fn rear_steer_ratio(v: f64) -> f64 {
    (0.5 * (1.0 - v / 10.0)).clamp(-0.3, 0.5)
}

/// Road-wheel angles fl, fr, rl, rr (rad) for bicycle angles (δf, δr) by
/// Ackermann geometry about their common instantaneous centre.
pub fn ackermann(veh: &Vehicle, df: f64, dr: f64) -> [f64; 4] {
    let (tf, tr) = (df.tan(), dr.tan());
    let kappa = (tf - tr) / veh.wheelbase_m;
    let lim = veh.max_steer_rad;
    let mut out = [0.0; 4];
    for (i, (xi, yi)) in veh.wheel_positions().into_iter().enumerate() {
        let num = kappa * (xi - veh.lf()) + tf;
        let den = 1.0 - yi * kappa;
        out[i] = (num / den).atan().clamp(-lim, lim);
    }
    if !veh.four_wheel_steering {
        out[2] = 0.0;
        out[3] = 0.0;
    }
    out
}

impl<'a> Sim<'a> {
    /// A vehicle parked at the start of `path`, heading along it.
    pub fn new(veh: &'a Vehicle, path: &'a Path, road: Road) -> Self {
        let p0 = path.pts[0];
        Sim {
            model: DoubleTrack::new(veh, TyreModel::MagicFormula, true),
            veh,
            path,
            road,
            m: veh.mass_kg,
            m_long: veh.mass_kg + veh.rotating_mass_kg,
            state: State {
                x: p0.x,
                y: p0.y,
                psi: p0.theta,
                ..Default::default()
            },
            phase: Phase::ParkedStart,
            inputs: WheelInputs::default(),
            bike: (0.0, 0.0),
            spec: (G * road.slope.sin(), G * road.bank.sin()),
            hint: 0,
            s: 0.0,
            int_v: 0.0,
            int_y: 0.0,
            k1: None,
        }
    }

    /// Resistances along body x (rolling, drag, slope), N, at speed vx.
    fn resistance(&self, vx: f64) -> f64 {
        -ROLLING_RESISTANCE * self.m * G * (vx / 0.1).tanh()
            - 0.5 * 1.2 * DRAG_AREA_M2 * vx * vx.abs()
            - self.m * G * self.road.slope.sin()
    }

    /// Derivatives of the state and the specific forces (fx, fy), m/s².
    fn deriv(&self, s: &State) -> (State, f64, f64) {
        let (sp, cp) = s.psi.sin_cos();
        let mut d = State {
            x: s.vx * cp - s.vy * sp,
            y: s.vx * sp + s.vy * cp,
            psi: s.r,
            ..Default::default()
        };
        if matches!(self.phase, Phase::ParkedStart | Phase::ParkedEnd) {
            return (d, G * self.road.slope.sin(), G * self.road.bank.sin());
        }
        let u = &self.inputs;
        let g_y = -self.m * G * self.road.bank.sin();
        let res = self.resistance(s.vx);
        let w = smoothstep((s.vx - V_KIN_LO) / (V_KIN_HI - V_KIN_LO));
        // Kinematic: drive force only, vy and r relax to the geometry's.
        let (mut kx, mut ky, mut kr) = (0.0, 0.0, 0.0);
        if w < 1.0 {
            let fx_drive: f64 = (0..4).map(|i| u.fx[i] * u.delta[i].cos()).sum();
            let (tf, tr) = (self.bike.0.tan(), self.bike.1.tan());
            let l = self.veh.wheelbase_m;
            let vy_k = s.vx * (self.veh.lr() * tf + self.veh.lf() * tr) / l;
            let r_k = s.vx * (tf - tr) / l;
            kx = (fx_drive + res) / self.m_long + s.r * s.vy;
            ky = (vy_k - s.vy) / TAU_KIN_S;
            kr = (r_k - s.r) / TAU_KIN_S;
        }
        let (mut dx, mut dy, mut dr) = (0.0, 0.0, 0.0);
        if w > 0.0 {
            let f = self.model.forces(s.vx, s.vy, s.r, u, self.spec);
            dx = (f.fx + res) / self.m_long + s.r * s.vy;
            dy = (f.fy + g_y) / self.m - s.r * s.vx;
            dr = f.mz / self.veh.yaw_inertia_kg_m2;
        }
        d.vx = w * dx + (1.0 - w) * kx;
        d.vy = w * dy + (1.0 - w) * ky;
        d.r = w * dr + (1.0 - w) * kr;
        // Specific forces: kinematic acceleration minus gravity.
        let fx = d.vx - s.r * s.vy + G * self.road.slope.sin();
        let fy = d.vy + s.r * s.vx + G * self.road.bank.sin();
        (d, fx, fy)
    }

    /// The snapshot at time `t` (evaluates the derivatives once).
    pub fn snapshot(&mut self, t: f64) -> Snapshot {
        let k1 = self.deriv(&self.state);
        let (d, fx, fy) = k1;
        self.spec = (fx, fy);
        self.k1 = Some(k1);
        Snapshot {
            t,
            state: self.state,
            fx,
            fy,
            delta: self.inputs.delta,
            r_dot: d.r,
        }
    }

    /// One RK4 step of `h` seconds.
    pub fn step(&mut self, h: f64) {
        let s0 = self.state;
        let (k1, fx, fy) = self.k1.take().unwrap_or_else(|| self.deriv(&s0));
        self.spec = (fx, fy);
        let (k2, ..) = self.deriv(&s0.add(&k1, 0.5 * h));
        let (k3, ..) = self.deriv(&s0.add(&k2, 0.5 * h));
        let (k4, ..) = self.deriv(&s0.add(&k3, h));
        let mut s = s0;
        for (dst, a, b, c, e) in [
            (&mut s.x, k1.x, k2.x, k3.x, k4.x),
            (&mut s.y, k1.y, k2.y, k3.y, k4.y),
            (&mut s.psi, k1.psi, k2.psi, k3.psi, k4.psi),
            (&mut s.vx, k1.vx, k2.vx, k3.vx, k4.vx),
            (&mut s.vy, k1.vy, k2.vy, k3.vy, k4.vy),
            (&mut s.r, k1.r, k2.r, k3.r, k4.r),
        ] {
            *dst += h / 6.0 * (a + 2.0 * b + 2.0 * c + e);
        }
        if s.vx <= 0.0 || !s.vx.is_finite() {
            s.vx = 0.0;
            s.vy = 0.0;
            s.r = 0.0;
        }
        self.state = s;
    }

    /// The driver: one decision at time `t` (s), `park_s` seconds parked first.
    pub fn control(&mut self, t: f64, park_s: f64) {
        self.k1 = None;
        let dt = 1.0 / CONTROL_HZ;
        let st = self.state;
        let (hint, s_arc, e_y) = self.path.project(st.x, st.y, self.hint);
        self.hint = hint;
        self.s = s_arc;
        let end = self.path.length();
        match self.phase {
            Phase::ParkedStart if t >= park_s => self.phase = Phase::Driving,
            Phase::Driving if s_arc >= end - 0.3 || (s_arc > end - 5.0 && st.vx < 0.3) => {
                self.phase = Phase::Stopping
            }
            Phase::Stopping if st.vx <= 0.0 => self.phase = Phase::ParkedEnd,
            _ => {}
        }
        let force = match self.phase {
            Phase::ParkedStart | Phase::ParkedEnd => {
                self.state.vx = 0.0;
                self.state.vy = 0.0;
                self.state.r = 0.0;
                0.0
            }
            Phase::Stopping => -1.5 * self.m_long - self.resistance(st.vx),
            Phase::Driving => {
                let v_ref = self.path.speed_at(s_arc + 0.3);
                let a_ff = self.path.accel_at(s_arc);
                let err = v_ref - st.vx;
                self.int_v = (self.int_v + err * dt).clamp(-2.0, 2.0);
                let a = a_ff + 1.5 * err + 0.4 * self.int_v;
                (self.m_long * a - self.resistance(st.vx))
                    .clamp(-6.0 * self.m_long, 3.0 * self.m_long)
            }
        };
        self.inputs.fx = [0.25 * force; 4];

        // Path following (also while parked: the wheels are set but nothing moves).
        let v = st.vx.max(0.0);
        let p = self.path.at(s_arc);
        let chi = st.psi + st.vy.atan2(st.vx.max(0.5));
        let e_chi = crate::geo::wrap_pi(chi - p.theta);
        let k_ff = self.path.at(s_arc + v * 0.25).kappa;
        let (omega, zeta) = (0.25, 0.8);
        let (ky, kchi, ki) = (omega * omega, 2.0 * zeta * omega, 0.002);
        if matches!(self.phase, Phase::Driving) {
            self.int_y = (self.int_y + e_y * v * dt).clamp(-5.0, 5.0);
        }
        let kappa = k_ff - ky * e_y - kchi * e_chi - ki * self.int_y;
        let k = if self.veh.four_wheel_steering {
            rear_steer_ratio(v)
        } else {
            0.0
        };
        let lim = self.veh.max_steer_rad;
        let l = self.veh.wheelbase_m;
        // tan δf − tan(−k δf) = L κ, solved with tan(kδ) ≈ k tan δ.
        let df_t = (l * kappa / (1.0 + k)).atan().clamp(-lim, lim);
        let dr_t = (-k * df_t).clamp(-lim, lim);
        let max_d = STEER_RATE_RAD_S * dt;
        let df = self.bike.0 + (df_t - self.bike.0).clamp(-max_d, max_d);
        let dr = self.bike.1 + (dr_t - self.bike.1).clamp(-max_d, max_d);
        self.bike = (df, dr);
        self.inputs.delta = ackermann(self.veh, df, dr);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ackermann_wheels_share_one_turning_centre() {
        let v = Vehicle::rcv();
        let d = ackermann(&v, 0.1, -0.05);
        // Each wheel's axis (perpendicular to its heading) passes through the
        // same point: intersect fl's and rr's axes, check fr and rl.
        let pos = v.wheel_positions();
        let axis = |i: usize| {
            let (s, c) = d[i].sin_cos();
            (pos[i], (-s, c))
        };
        let ((p1, u1), (p2, u2)) = (axis(0), axis(3));
        let det = u1.0 * (-u2.1) - u1.1 * (-u2.0);
        let t = ((p2.0 - p1.0) * (-u2.1) - (p2.1 - p1.1) * (-u2.0)) / det;
        let c = (p1.0 + t * u1.0, p1.1 + t * u1.1);
        for i in [1, 2] {
            let (p, u) = axis(i);
            // Cross product of (c − p) with the axis direction is 0.
            let cross = (c.0 - p.0) * u.1 - (c.1 - p.1) * u.0;
            assert!(cross.abs() < 1e-9, "wheel {i}: {cross}");
        }
        // Inner (left) front wheel steers more than the outer.
        assert!(d[0] > d[1] && d[1] > 0.0);
    }

    #[test]
    fn two_wheel_steering_keeps_the_rear_straight() {
        let v = Vehicle::rav4();
        let d = ackermann(&v, 0.2, -0.1);
        assert_eq!((d[2], d[3]), (0.0, 0.0));
    }

    #[test]
    fn rear_steer_law() {
        assert_eq!(rear_steer_ratio(0.0), 0.5);
        assert_eq!(rear_steer_ratio(10.0), 0.0);
        assert!(rear_steer_ratio(12.0) < 0.0);
        assert_eq!(rear_steer_ratio(100.0), -0.3);
    }
}
