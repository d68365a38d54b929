//! The output-error fit: the lateral dynamics simulated over every driving
//! segment of every log, driven by the logged steering and the wheels'
//! speed, against the logged yaw rate and lateral acceleration; the
//! parameters by Levenberg–Marquardt, their standard errors from the
//! Gauss–Newton covariance (see the module doc of [`crate::calibrate`]).
use nalgebra::{DMatrix, DVector, Vector3};

use crate::config::BodyModel;
use crate::model::double_track::{DoubleTrack, WheelInputs};
use crate::model::tyre::TyreModel;
use crate::mounting::{lever_acceleration, rotation_deg};
use crate::vehicle::{Vehicle, G};

use super::signals::{Series, Steer};

/// Residuals of the first second of a segment are left out, s: the
/// simulated state starts at vy = 0 and forgets that start within a few
/// lateral time constants (m·vx/ΣCα, well under 0.1 s for a car).
const SETTLE_S: f64 = 1.0;
/// Road-wheel angles fl, fr, rl, rr (rad), their sines and cosines.
type Wheels = ([f64; 4], [f64; 4], [f64; 4]);

/// Most Levenberg–Marquardt iterations.
pub const MAX_ITERATIONS: usize = 40;

/// What one fitted number is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Knob {
    /// Front cornering stiffness per tyre (fitted as its logarithm).
    StiffnessFront,
    /// Rear cornering stiffness per tyre (logarithm).
    StiffnessRear,
    /// Yaw inertia (logarithm).
    YawInertia,
    /// Steering ratio (logarithm; steering-wheel logs only).
    SteeringRatio,
    /// Steering zero offset, rad.
    SteeringOffset,
    /// Magic Formula peak friction µ (logarithm).
    Friction,
    /// Magic Formula shape factor C (logarithm).
    MfShape,
    /// Magic Formula curvature factor E, dimensionless.
    MfCurvature,
    /// IMU yaw, degrees.
    ImuYaw,
    /// IMU position x from the CoG, m.
    ImuX,
    /// IMU position y from the CoG, m.
    ImuY,
    /// CoG to front axle, m (the wheels and the sensors' lever arms stay
    /// where they are on the body; only for its standard error and
    /// correlations, not fitted).
    CogToFront,
    /// Gyro z bias of log `i`, rad/s (a nuisance: not written).
    GyroBias(usize),
    /// Lateral accelerometer bias of log `i`, m/s² (a nuisance).
    AyBias(usize),
    /// Longitudinal accelerometer bias of log `i`, m/s² (a nuisance: the
    /// road's slope, g sin θ, as well as the sensor's own).
    AxBias(usize),
}

impl Knob {
    /// True when the fit works on the logarithm of the value.
    pub fn logarithmic(self) -> bool {
        matches!(
            self,
            Knob::StiffnessFront
                | Knob::StiffnessRear
                | Knob::YawInertia
                | Knob::SteeringRatio
                | Knob::Friction
                | Knob::MfShape
        )
    }

    /// True for the Magic Formula's shape C and curvature E.
    pub fn is_tyre_shape(self) -> bool {
        matches!(self, Knob::MfShape | Knob::MfCurvature)
    }

    /// The finite-difference step in the fitted coordinate.
    fn step(self) -> f64 {
        match self {
            _ if self.logarithmic() => 1e-4,
            Knob::SteeringOffset => 1e-5,
            Knob::ImuYaw => 1e-3,
            Knob::ImuX | Knob::ImuY | Knob::CogToFront => 1e-3,
            Knob::GyroBias(_) => 1e-5,
            _ => 1e-4,
        }
    }
}

/// A trial point: the vehicle as it would be written, plus the nuisances.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    /// The vehicle.
    pub vehicle: Vehicle,
    /// Gyro z bias per log, rad/s.
    pub gyro_bias: Vec<f64>,
    /// Lateral accelerometer bias per log, m/s².
    pub ay_bias: Vec<f64>,
    /// Longitudinal accelerometer bias per log, m/s².
    pub ax_bias: Vec<f64>,
}

impl Trial {
    /// The value of a knob, in its own unit.
    pub fn get(&self, k: Knob) -> f64 {
        let v = &self.vehicle;
        match k {
            Knob::StiffnessFront => v.cornering_stiffness_front_n_per_rad,
            Knob::StiffnessRear => v.cornering_stiffness_rear_n_per_rad,
            Knob::YawInertia => v.yaw_inertia_kg_m2,
            Knob::SteeringRatio => v.steering_ratio,
            Knob::SteeringOffset => v.steering_offset_rad,
            Knob::Friction => v.magic_formula.mu,
            Knob::MfShape => v.magic_formula.c,
            Knob::MfCurvature => v.magic_formula.e,
            Knob::ImuYaw => v.mounting.imu_rotation_deg[2],
            Knob::ImuX => v.mounting.imu_position_m[0],
            Knob::ImuY => v.mounting.imu_position_m[1],
            Knob::CogToFront => v.cog_to_front_m,
            Knob::GyroBias(i) => self.gyro_bias[i],
            Knob::AyBias(i) => self.ay_bias[i],
            Knob::AxBias(i) => self.ax_bias[i],
        }
    }

    /// Sets a knob, in its own unit.
    pub fn set(&mut self, k: Knob, x: f64) {
        let v = &mut self.vehicle;
        match k {
            Knob::StiffnessFront => v.cornering_stiffness_front_n_per_rad = x,
            Knob::StiffnessRear => v.cornering_stiffness_rear_n_per_rad = x,
            Knob::YawInertia => v.yaw_inertia_kg_m2 = x,
            Knob::SteeringRatio => v.steering_ratio = x,
            Knob::SteeringOffset => v.steering_offset_rad = x,
            Knob::Friction => v.magic_formula.mu = x,
            Knob::MfShape => v.magic_formula.c = x,
            Knob::MfCurvature => v.magic_formula.e = x,
            Knob::ImuYaw => v.mounting.imu_rotation_deg[2] = x,
            Knob::ImuX => v.mounting.imu_position_m[0] = x,
            Knob::ImuY => v.mounting.imu_position_m[1] = x,
            Knob::CogToFront => {
                // Moving the CoG forward by d moves every lever arm from it
                // back by d.
                let d = x - v.cog_to_front_m;
                v.cog_to_front_m = x;
                for q in [
                    &mut v.mounting.imu_position_m,
                    &mut v.mounting.gps_antenna_position_m,
                    &mut v.mounting.reference_position_m,
                ] {
                    q[0] -= d;
                }
            }
            Knob::GyroBias(i) => self.gyro_bias[i] = x,
            Knob::AyBias(i) => self.ay_bias[i] = x,
            Knob::AxBias(i) => self.ax_bias[i] = x,
        }
    }

    /// The knob in the fitted coordinate (its logarithm or itself).
    fn coord(&self, k: Knob) -> f64 {
        let x = self.get(k);
        if k.logarithmic() {
            x.ln()
        } else {
            x
        }
    }

    fn set_coord(&mut self, k: Knob, u: f64) {
        self.set(k, if k.logarithmic() { u.exp() } else { u });
    }
}

/// The model settings of the fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelSettings {
    /// Tyre model (the config's `dynamics.tyre`).
    pub tyre: TyreModel,
    /// Body model (the config's `dynamics.model`).
    pub body: BodyModel,
    /// 1-σ weight of a yaw-rate residual, rad/s.
    pub sigma_gyro: f64,
    /// 1-σ weight of a lateral-acceleration residual, m/s².
    pub sigma_ay: f64,
    /// 1-σ weight of a longitudinal-acceleration residual, m/s².
    pub sigma_ax: f64,
}

/// Residuals per fitted sample, in this order.
pub const CHANNELS: usize = 3;

/// The simulated outputs of one log: the residuals in the order
/// (gyro, ay, ax) per fitted sample. The accelerometer's x is compared
/// with the body's longitudinal specific force from the wheels
/// (dvx/dt − r vy, plus a bias for the slope) seen in the IMU's turned
/// axes: a_x,meas = a_x cos ψ + a_y sin ψ, which tells the IMU's yaw ψ
/// wherever a_y varies (on a one-way turn too, where a_y alone confounds ψ
/// with the steering offset and the stiffness balance); 0 when the log has
/// no accelerometer x.
pub fn residuals(trial: &Trial, series: &[Series], m: &ModelSettings) -> Vec<f64> {
    run(trial, series, m, &mut |_, _, _, _| {})
}

/// The simulated lateral velocity vy (m/s) of every log at every IMU
/// stamp: NaN outside the driving segments.
pub fn lateral_velocity(trial: &Trial, series: &[Series], m: &ModelSettings) -> Vec<Vec<f64>> {
    let mut out: Vec<Vec<f64>> = series.iter().map(|s| vec![f64::NAN; s.t.len()]).collect();
    run(trial, series, m, &mut |li, i, vy, _| out[li][i] = vy);
    out
}

/// The simulation behind [`residuals`]; `state` is told (log, sample, vy,
/// r) at every sample of every driving segment.
///
/// The model is `fuse`'s lateral model plus what the log's car has and
/// that model leaves out: the drive forces on the steered wheels
/// ([`drive_force_terms`]), the road's bank (dvy/dt gets −g sin(bank): on a
/// banked turn the tyres hold m g sin(bank) more than m r vx, which the
/// accelerometer reads) and, with the Magic Formula, the load transfer
/// (each wheel's peak is µ Fz at its own load; the inner wheels, lighter,
/// saturate first). Why: the fit's values are the car's, not numbers that
/// make up for a model short of those terms; without the last two the
/// Magic Formula's µ came out a third low at 0.4 g.
fn run(
    trial: &Trial,
    series: &[Series],
    m: &ModelSettings,
    state: &mut dyn FnMut(usize, usize, f64, f64),
) -> Vec<f64> {
    let v = &trial.vehicle;
    // Load transfer where the loads matter: the Magic Formula's peak is
    // µ Fz per wheel (the linear tyre does not see Fz), across a track.
    let load_transfer = m.tyre == TyreModel::MagicFormula
        && m.body == BodyModel::DoubleTrack
        && v.cog_height_m > 0.0;
    let model = match m.body {
        BodyModel::DoubleTrack => DoubleTrack::new(v, m.tyre, load_transfer),
        BodyModel::SingleTrack => DoubleTrack::single_track(v, m.tyre),
    };
    // (dvy/dt, dr/dt, a_y) at the road-wheel angles `d` (sines, cosines):
    // at static loads, or with the loads shifted by the specific forces
    // `spec` (m/s², held over a step as the simulator holds them); gravity's
    // gravity's −g sin(bank) along body y (`g_bank` = g sin(bank), m/s²)
    // added to dvy/dt (the accelerometer reads the tyres' ΣFy/m, the bank
    // included).
    let lat = |vx: f64, vy: f64, r: f64, d: &Wheels, spec: (f64, f64), g_bank: f64| {
        let (dvy, dr, ay) = if load_transfer {
            let u = WheelInputs {
                delta: d.0,
                fx: [0.0; 4],
            };
            let f = model.forces(vx, vy, r, &u, spec);
            let ay = f.fy / v.mass_kg;
            (ay - r * vx, f.mz / v.yaw_inertia_kg_m2, ay)
        } else {
            model.lateral_derivatives_trig(vx, vy, r, &d.1, &d.2)
        };
        (dvy - g_bank, dr, ay)
    };
    let rot = rotation_deg(v.mounting.imu_rotation_deg);
    let rt = rot.transpose();
    let p = v.mounting.imu_position_m;
    let mut wheels = v.wheel_positions();
    if m.body == BodyModel::SingleTrack {
        for w in &mut wheels {
            w.1 = 0.0;
        }
    }
    let m_long = v.mass_kg + v.rotating_mass_kg;
    let mut out = Vec::new();
    for (li, s) in series.iter().enumerate() {
        let (bg, ba, bx) = (trial.gyro_bias[li], trial.ay_bias[li], trial.ax_bias[li]);
        for &(a, b) in &s.segments {
            let t0 = s.t[a];
            let trig = |i: usize| -> Wheels {
                let d = v.road_wheel_angles(&match s.steer[i] {
                    Steer::RoadWheels(d) => crate::log::SteerAngle::RoadWheels(d),
                    Steer::SteeringWheel(x) => crate::log::SteerAngle::SteeringWheel(x),
                });
                let mut sin = [0.0; 4];
                let mut cos = [0.0; 4];
                for k in 0..4 {
                    (sin[k], cos[k]) = d[k].sin_cos();
                }
                (d, sin, cos)
            };
            let (mut vy, mut r) = (0.0, s.gz[a] - bg);
            // The specific forces of the last evaluation (load transfer).
            let mut spec = (0.0, s.acc[a][1] - ba);
            for i in a..b {
                let wheels_d = trig(i);
                let (sin, cos) = (wheels_d.1, wheels_d.2);
                let vx = s.vx[i];
                let g_bank = G * s.bank[i].sin();
                let j = (i + 1).min(b - 1);
                let k = i.saturating_sub(1).max(a);
                let dvx = (s.vx[j] - s.vx[k]) / (s.t[j] - s.t[k]).max(1e-3);
                // The drive and brake forces on the steered wheels (held
                // over the step like the steering).
                let (fy_x, mz_x) = drive_force_terms(m_long * (dvx - r * vy), &wheels, &sin, &cos);
                let (dvy_x, dr_x) = (fy_x / v.mass_kg, mz_x / v.yaw_inertia_kg_m2);
                let (_, dr, ay) = lat(vx, vy, r, &wheels_d, spec, g_bank);
                let (dr, ay) = (dr + dr_x, ay + dvy_x);
                spec = (dvx - r * vy, ay);
                state(li, i, vy, r);
                if s.t[i] - t0 >= SETTLE_S {
                    // The IMU's reading of the CoG's motion at its lever arm.
                    let ax = dvx - r * vy + bx;
                    let fz = if s.acc[i][2].is_finite() {
                        s.acc[i][2]
                    } else {
                        G
                    };
                    let w = Vector3::new(0.0, 0.0, r);
                    let lever = lever_acceleration(w, Vector3::new(0.0, 0.0, dr), p);
                    let f = Vector3::new(ax + lever.x, ay + lever.y, fz);
                    let f_imu = rt * f;
                    let g_imu = rt * w;
                    out.push((s.gz[i] - bg - g_imu.z) / m.sigma_gyro);
                    out.push((s.acc[i][1] - ba - f_imu.y) / m.sigma_ay);
                    out.push(if s.acc[i][0].is_finite() {
                        (s.acc[i][0] - f_imu.x) / m.sigma_ax
                    } else {
                        0.0
                    });
                }
                if i + 1 < b {
                    // Heun's method over the step to the next sample, with
                    // the inputs of this one held, as `fuse` holds its
                    // inputs over a prediction step. Why not the inputs of
                    // the step's midpoint: they fit the simulated car's
                    // tyres and inertia more closely on a slalom, but the
                    // file is for `fuse`'s model, and on another manoeuvre
                    // it did worse there (docs/calibrate.md has the
                    // figures).
                    let h = s.t[i + 1] - s.t[i];
                    let sub = (h / (0.5 * model.lateral_time_constant(vx)))
                        .ceil()
                        .max(1.0);
                    let hs = h / sub;
                    for _ in 0..sub as usize {
                        let (dvy1, dr1, _) = lat(vx, vy, r, &wheels_d, spec, g_bank);
                        let (dvy1, dr1) = (dvy1 + dvy_x, dr1 + dr_x);
                        let (vy2, r2) = (vy + hs * dvy1, r + hs * dr1);
                        let (dvy2, dr2, _) = lat(vx, vy2, r2, &wheels_d, spec, g_bank);
                        let (dvy2, dr2) = (dvy2 + dvy_x, dr2 + dr_x);
                        vy += 0.5 * hs * (dvy1 + dvy2);
                        r += 0.5 * hs * (dr1 + dr2);
                    }
                }
            }
        }
    }
    out
}

/// The lateral force (N) and yaw moment about the CoG (N m) of the
/// longitudinal tyre forces: a total `force` (N, along the body's x) shared
/// equally by the four wheels, each along its own heading, at `wheels`
/// (x, y from the CoG, m) turned by δᵢ (sines and cosines): ΔFy = Σ Fxᵢ sin δᵢ,
/// ΔMz = Σ (xᵢ Fxᵢ sin δᵢ − yᵢ Fxᵢ cos δᵢ), the terms of eq. 2.25–2.26 that
/// the estimator's lateral model leaves out.
///
/// Why: on a turn the drive force of a speed-up (and the brake force of a
/// stop) on the steered wheels turns the car by itself, in proportion to
/// the longitudinal acceleration; on a constant-radius turn the yaw
/// acceleration ṙ = κ dvx/dt is in the same proportion, so a model without
/// those terms explains that part of Jz ṙ by a smaller yaw inertia. The
/// equal share is the four-in-wheel-motor drivetrain of the simulator and
/// the RCV (the vehicle file has no drive or brake split).
pub fn drive_force_terms(
    force: f64,
    wheels: &[(f64, f64); 4],
    sin: &[f64; 4],
    cos: &[f64; 4],
) -> (f64, f64) {
    let fx = 0.25 * force / (cos.iter().sum::<f64>() * 0.25).max(0.1);
    let (mut fy, mut mz) = (0.0, 0.0);
    for k in 0..4 {
        let (x, y) = wheels[k];
        fy += fx * sin[k];
        mz += x * fx * sin[k] - y * fx * cos[k];
    }
    (fy, mz)
}

/// The outcome of one Levenberg–Marquardt fit.
#[derive(Debug, Clone, PartialEq)]
pub struct Fitted {
    /// The trial at the minimum.
    pub trial: Trial,
    /// Covariance of the knobs in the fitted coordinates (log or linear),
    /// inflated for the residuals' correlation; NaN where singular.
    pub covariance: DMatrix<f64>,
    /// Sum of squared weighted residuals at the start and at the end.
    pub cost_before: f64,
    pub cost_after: f64,
    /// Residual RMS of the yaw rate (rad/s), the lateral and the
    /// longitudinal acceleration (m/s²) at the start and at the end.
    pub rms_before: [f64; CHANNELS],
    pub rms_after: [f64; CHANNELS],
    /// Iterations used.
    pub iterations: usize,
    /// True when the fit stopped on a small step, not on the iteration limit.
    pub converged: bool,
    /// Number of residuals.
    pub residuals: usize,
}

/// Sum of squared weighted residuals.
pub fn cost(r: &[f64]) -> f64 {
    r.iter().map(|x| x * x).sum()
}

/// RMS of the (gyro, ay, ax) residuals in their units.
pub fn channel_rms(r: &[f64], m: &ModelSettings) -> [f64; CHANNELS] {
    let n = (r.len() / CHANNELS).max(1) as f64;
    let mut q = [0.0; CHANNELS];
    for c in r.chunks_exact(CHANNELS) {
        for k in 0..CHANNELS {
            q[k] += c[k] * c[k];
        }
    }
    let w = [m.sigma_gyro, m.sigma_ay, m.sigma_ax];
    [0, 1, 2].map(|k| (q[k] / n).sqrt() * w[k])
}

/// Lag-one autocorrelation of each channel, clamped to [0, 0.99].
fn lag_one(r: &[f64]) -> f64 {
    let mut rho: f64 = 0.0;
    for ch in 0..CHANNELS {
        let x: Vec<f64> = r.iter().skip(ch).step_by(CHANNELS).copied().collect();
        let (mut num, mut den) = (0.0, 0.0);
        for w in x.windows(2) {
            num += w[0] * w[1];
            den += w[0] * w[0];
        }
        if den > 0.0 {
            rho = rho.max(num / den);
        }
    }
    rho.clamp(0.0, 0.99)
}

/// Fits `knobs` from `start` by Levenberg–Marquardt on the weighted
/// residuals; `progress` is told each iteration.
pub fn fit(
    start: &Trial,
    knobs: &[Knob],
    series: &[Series],
    m: &ModelSettings,
    progress: &mut dyn FnMut(usize),
) -> Fitted {
    let mut trial = start.clone();
    let mut r = residuals(&trial, series, m);
    let cost_before = cost(&r);
    let rms_before = channel_rms(&r, m);
    let mut c = cost_before;
    let mut lambda = 1e-3;
    let n = knobs.len();
    let mut converged = false;
    let mut iterations = 0;
    for it in 0..MAX_ITERATIONS {
        iterations = it + 1;
        progress(iterations);
        let j = jacobian(&trial, knobs, series, m, &r);
        let jtj = j.transpose() * &j;
        let g = j.transpose() * DVector::from_column_slice(&r);
        let mut improved = false;
        for _ in 0..12 {
            let mut a = jtj.clone();
            for k in 0..n {
                a[(k, k)] += lambda * jtj[(k, k)].max(1e-12);
            }
            let Some(step) = a.lu().solve(&g) else {
                lambda *= 10.0;
                continue;
            };
            let mut cand = trial.clone();
            for (k, &knob) in knobs.iter().enumerate() {
                // r = y − ŷ, J = ∂r/∂u, so the Gauss–Newton step is −(JᵀJ)⁻¹Jᵀr.
                cand.set_coord(knob, trial.coord(knob) - step[k]);
            }
            let rc = residuals(&cand, series, m);
            let cc = cost(&rc);
            if cc.is_finite() && cc < c {
                let small = (c - cc) <= 1e-9 * c
                    || step
                        .iter()
                        .zip(knobs)
                        .all(|(s, k)| s.abs() < 1e-2 * k.step());
                trial = cand;
                r = rc;
                c = cc;
                lambda = (lambda * 0.3).max(1e-9);
                improved = true;
                converged = small;
                break;
            }
            lambda *= 10.0;
        }
        if !improved || converged {
            converged = true;
            break;
        }
    }
    let covariance = covariance_at(&trial, knobs, series, m, &r)
        .unwrap_or_else(|| DMatrix::from_element(n, n, f64::NAN));
    Fitted {
        rms_after: channel_rms(&r, m),
        trial,
        covariance,
        cost_before,
        cost_after: c,
        rms_before,
        iterations,
        converged,
        residuals: r.len(),
    }
}

/// The covariance of `knobs` (fitted coordinates) at `trial`, whose
/// residuals are `r`: s² (JᵀJ)⁻¹ with s² the residual variance per degree
/// of freedom, times (1 + ρ)/(1 − ρ) for the residuals' lag-one
/// correlation ρ (fewer independent samples); NaN where JᵀJ is singular.
/// None without residuals.
pub fn covariance_at(
    trial: &Trial,
    knobs: &[Knob],
    series: &[Series],
    m: &ModelSettings,
    r: &[f64],
) -> Option<DMatrix<f64>> {
    let n = knobs.len();
    let j = jacobian(trial, knobs, series, m, r);
    if j.is_empty() {
        return None;
    }
    let jtj = j.transpose() * &j;
    let dof = (r.len().saturating_sub(n)).max(1) as f64;
    let rho = lag_one(r);
    let s2 = cost(r) / dof * (1.0 + rho) / (1.0 - rho);
    Some(
        jtj.try_inverse()
            .map(|x| x * s2)
            .unwrap_or_else(|| DMatrix::from_element(n, n, f64::NAN)),
    )
}

/// ∂r/∂u by forward differences.
fn jacobian(
    trial: &Trial,
    knobs: &[Knob],
    series: &[Series],
    m: &ModelSettings,
    r0: &[f64],
) -> DMatrix<f64> {
    let mut j = DMatrix::<f64>::zeros(r0.len(), knobs.len());
    for (k, &knob) in knobs.iter().enumerate() {
        let mut t = trial.clone();
        let h = knob.step();
        t.set_coord(knob, trial.coord(knob) + h);
        let r = residuals(&t, series, m);
        for (i, (a, b)) in r.iter().zip(r0).enumerate() {
            j[(i, k)] = (a - b) / h;
        }
    }
    j
}
