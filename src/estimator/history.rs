//! The sensor errors over time: the wheel scale, the gyro and lateral
//! accelerometer biases and the GPS bias with their 1-σ, as the two blocks
//! estimate them (SPEC section 4, `sensor_errors.csv`; the `sensor_errors`
//! figure). Taken at the navigation KF's history states ([`nav::Decimator`],
//! smoothed when the run is), so an hour's log keeps a few thousand rows.
//!
//! The blocks' estimates are combined as [`super::SensorErrors`] reports
//! them at the end: wheel scale s = s_dyn (1 + δs) when the fixes' positions
//! estimate the scale (δs of the navigation KF), else s_dyn; gyro bias
//! b = b_dyn − δr (δr = 0 when the heading is anchored by courses). The
//! blocks run in cascade and their cross-covariance is not kept, so the σ
//! are first-order with the two treated as independent:
//! σ_s² = ((1 + δs) σ_s,dyn)² + (s_dyn σ_δs)², σ_b² = σ_b,dyn² + σ_δr².
//!
//! [`nav::Decimator`]: super::nav::Decimator
use crate::config::{Config, Method};

use super::dynamics::DynState;
use super::nav::NavPoint;

/// Which sensor errors a run estimates; the others are NaN in a
/// [`SensorErrorSample`] (empty cells) and null in `summary.json`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Estimates {
    pub wheel_scale: bool,
    pub gyro_bias: bool,
    pub ay_bias: bool,
    pub gps_bias: bool,
    /// The navigation KF's δs is part of the wheel scale (the fixes'
    /// positions estimate the scale; [`super::SpeedScalePlan::from_positions`]).
    pub scale_from_positions: bool,
}

impl Estimates {
    /// What a run with `cfg` estimates: the sensor errors with the full
    /// model, where configured; the wheel scale only with fixes (without,
    /// it stays at its prior); the GPS bias with `nav.gps_bias` and fixes.
    pub fn of(cfg: &Config, has_gps: bool, scale_from_positions: bool) -> Self {
        let full = cfg.method == Method::RcvEst;
        Estimates {
            wheel_scale: full && cfg.states.wheel_scale && has_gps,
            gyro_bias: full && cfg.states.gyro_bias,
            ay_bias: full && cfg.states.ay_bias,
            gps_bias: cfg.nav.gps_bias && has_gps,
            scale_from_positions,
        }
    }
}

/// The sensor errors at one state; NaN where not estimated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorErrorSample {
    /// Time, s (the log's clock).
    pub t: f64,
    /// Effective rolling radius over the nominal, and its 1-σ.
    pub wheel_scale: f64,
    pub sd_wheel_scale: f64,
    /// Gyro z bias and its 1-σ, rad/s.
    pub gyro_bias_rad_s: f64,
    pub sd_gyro_bias_rad_s: f64,
    /// Lateral accelerometer bias and its 1-σ, m/s².
    pub ay_bias_m_s2: f64,
    pub sd_ay_bias_m_s2: f64,
    /// GPS bias east, north and their 1-σ, m (the navigation KF's b_e, b_n).
    pub gps_bias_m: [f64; 2],
    pub sd_gps_bias_m: [f64; 2],
}

/// The columns of `sensor_errors.csv`, in the order of
/// [`SensorErrorSample::values`].
pub const SENSOR_ERROR_COLUMNS: [&str; 11] = [
    "t",
    "wheel_scale",
    "sd_wheel_scale",
    "gyro_bias_rad_s",
    "sd_gyro_bias_rad_s",
    "ay_bias_m_s2",
    "sd_ay_bias_m_s2",
    "gps_bias_e_m",
    "gps_bias_n_m",
    "sd_gps_bias_e_m",
    "sd_gps_bias_n_m",
];

impl SensorErrorSample {
    /// The sample of dynamics state `s` with its navigation point `n`.
    pub fn of(e: &Estimates, s: &DynState, n: &NavPoint) -> Self {
        let or_nan = |on: bool, v: f64| if on { v } else { f64::NAN };
        let (ds, sd_ds) = if e.scale_from_positions {
            (n.scale, n.sd_scale)
        } else {
            (0.0, 0.0)
        };
        SensorErrorSample {
            t: s.t,
            wheel_scale: or_nan(e.wheel_scale, s.wheel_scale * (1.0 + ds)),
            sd_wheel_scale: or_nan(
                e.wheel_scale,
                ((1.0 + ds) * s.sd_wheel_scale).hypot(s.wheel_scale * sd_ds),
            ),
            gyro_bias_rad_s: or_nan(e.gyro_bias, s.gyro_bias - n.heading.dr),
            sd_gyro_bias_rad_s: or_nan(e.gyro_bias, s.sd_gyro_bias.hypot(n.sd_dr)),
            ay_bias_m_s2: or_nan(e.ay_bias, s.ay_bias),
            sd_ay_bias_m_s2: or_nan(e.ay_bias, s.sd_ay_bias),
            gps_bias_m: n.bias.map(|b| or_nan(e.gps_bias, b)),
            sd_gps_bias_m: n.sd_bias.map(|b| or_nan(e.gps_bias, b)),
        }
    }

    /// The sample as numbers in [`SENSOR_ERROR_COLUMNS`] order.
    pub fn values(&self) -> [f64; 11] {
        [
            self.t,
            self.wheel_scale,
            self.sd_wheel_scale,
            self.gyro_bias_rad_s,
            self.sd_gyro_bias_rad_s,
            self.ay_bias_m_s2,
            self.sd_ay_bias_m_s2,
            self.gps_bias_m[0],
            self.gps_bias_m[1],
            self.sd_gps_bias_m[0],
            self.sd_gps_bias_m[1],
        ]
    }

    /// A sample from numbers in [`SENSOR_ERROR_COLUMNS`] order.
    pub fn from_values(v: [f64; 11]) -> Self {
        SensorErrorSample {
            t: v[0],
            wheel_scale: v[1],
            sd_wheel_scale: v[2],
            gyro_bias_rad_s: v[3],
            sd_gyro_bias_rad_s: v[4],
            ay_bias_m_s2: v[5],
            sd_ay_bias_m_s2: v[6],
            gps_bias_m: [v[7], v[8]],
            sd_gps_bias_m: [v[9], v[10]],
        }
    }
}

/// The history of a run: one sample per kept navigation point (`points`,
/// with the row index into `states`).
pub fn of_run(
    e: &Estimates,
    states: &[DynState],
    points: &[(usize, NavPoint)],
) -> Vec<SensorErrorSample> {
    points
        .iter()
        .filter_map(|(r, n)| Some(SensorErrorSample::of(e, states.get(*r)?, n)))
        .collect()
}

/// [`of_run`] over states read once in time order (a long log's, from
/// their temporary file): the states at the points' rows picked as they
/// pass.
pub fn of_run_in_order(
    e: &Estimates,
    states: impl Iterator<Item = DynState>,
    points: &[(usize, NavPoint)],
) -> Vec<SensorErrorSample> {
    let wanted: std::collections::BTreeSet<usize> = points.iter().map(|p| p.0).collect();
    let mut at = std::collections::BTreeMap::new();
    let last = wanted.last().copied();
    for (r, s) in states.enumerate() {
        if Some(r) > last {
            break;
        }
        if wanted.contains(&r) {
            at.insert(r, s);
        }
    }
    points
        .iter()
        .filter_map(|(r, n)| Some(SensorErrorSample::of(e, at.get(r)?, n)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The combination of the two blocks, by hand: s = 1.02 (1 + 0.01) =
    /// 1.0302, σ_s = hypot(1.01 × 0.003, 1.02 × 0.004) = hypot(0.00303,
    /// 0.00408); b = 0.001 − 0.0004 = 0.0006, σ_b = hypot(3e-4, 4e-4) = 5e-4.
    #[test]
    fn the_blocks_combine_as_the_summary_reports_them() {
        let s = DynState {
            t: 3.0,
            wheel_scale: 1.02,
            sd_wheel_scale: 0.003,
            gyro_bias: 0.001,
            sd_gyro_bias: 3e-4,
            ay_bias: 0.05,
            sd_ay_bias: 0.01,
            ..DynState::default()
        };
        let n = NavPoint {
            en: [0.0; 2],
            cov: [0.0; 3],
            bias: [0.5, -0.25],
            scale: 0.01,
            heading: super::super::nav::HeadingFix {
                dpsi: 0.0,
                var: 0.0,
                dr: 4e-4,
            },
            sd_bias: [0.3, 0.4],
            sd_scale: 0.004,
            sd_dr: 4e-4,
        };
        let all = Estimates {
            wheel_scale: true,
            gyro_bias: true,
            ay_bias: true,
            gps_bias: true,
            scale_from_positions: true,
        };
        let x = SensorErrorSample::of(&all, &s, &n);
        assert!((x.wheel_scale - 1.0302).abs() < 1e-12);
        assert!((x.sd_wheel_scale - 0.00303f64.hypot(0.00408)).abs() < 1e-12);
        assert!((x.gyro_bias_rad_s - 6e-4).abs() < 1e-15);
        assert!((x.sd_gyro_bias_rad_s - 5e-4).abs() < 1e-15);
        assert_eq!((x.ay_bias_m_s2, x.sd_ay_bias_m_s2), (0.05, 0.01));
        assert_eq!((x.gps_bias_m, x.sd_gps_bias_m), ([0.5, -0.25], [0.3, 0.4]));
        // With a speed of its own the dynamics' scale stands alone; what is
        // not estimated is NaN.
        let some = Estimates {
            wheel_scale: true,
            ..Estimates::default()
        };
        let x = SensorErrorSample::of(&some, &s, &n);
        assert_eq!((x.wheel_scale, x.sd_wheel_scale), (1.02, 0.003));
        assert!(x.values()[3..].iter().all(|v| v.is_nan()));
        assert_eq!(
            SensorErrorSample::from_values(x.values()).values()[..3],
            x.values()[..3]
        );
    }

    /// The history over states read once in time order is the history over
    /// the held states.
    #[test]
    fn the_history_over_states_in_order_is_the_history_over_held_states() {
        let states: Vec<DynState> = (0..300)
            .map(|i| DynState {
                t: 0.01 * i as f64,
                wheel_scale: 1.0 + 1e-4 * i as f64,
                gyro_bias: 1e-5 * i as f64,
                ..DynState::default()
            })
            .collect();
        let points: Vec<(usize, NavPoint)> = [3, 40, 41, 299, 500]
            .iter()
            .map(|&r| {
                let p = NavPoint {
                    en: [0.0; 2],
                    cov: [0.0; 3],
                    bias: [0.0; 2],
                    scale: 1e-3 * r as f64,
                    heading: super::super::nav::HeadingFix {
                        dpsi: 0.0,
                        var: 0.0,
                        dr: 0.0,
                    },
                    sd_bias: [0.0; 2],
                    sd_scale: 0.0,
                    sd_dr: 0.0,
                };
                (r, p)
            })
            .collect();
        let e = Estimates::of(&crate::config::Config::default(), true, true);
        let held = of_run(&e, &states, &points);
        let walked = of_run_in_order(&e, states.iter().copied(), &points);
        assert_eq!(held.len(), 4, "a point past the states is left out");
        assert!(held == walked);
    }
}
