//! Integration tests: the simulator (`rcv_est::sim`) and `rcv-est simulate`.
//!
//! The numbers checked come from closed forms (circular motion: r = v/R,
//! a_y = v²/R; eq. 2.31 ω = v / R_eff; eq. 2.32 a_y + g sin(bank); the
//! Rayleigh median 1.1774 σ) with tolerances argued from the sample sizes.
use rcv_est::geo::Enu;
use rcv_est::log::{Log, SteerAngle};
use rcv_est::sim::sensors::{rng, GpsError};
use rcv_est::sim::{simulate, Scenario, SimConfig};
use rcv_est::vehicle::{Vehicle, G};

use crate::common::{rcv_est, read_numeric_csv};

/// Truth positions (east, north), m, in the ENU plane of the config's origin.
fn truth_en(log: &Log, cfg: &SimConfig) -> Vec<(f64, f64, f64)> {
    let enu = Enu::new(cfg.origin_lat_deg, cfg.origin_lon_deg, cfg.origin_height_m);
    log.truth
        .iter()
        .map(|s| {
            let [e, n, _] = enu.to_enu(s.lat, s.lon, cfg.origin_height_m);
            (s.t, e, n)
        })
        .collect()
}

/// Linear interpolation of (t, e, n) samples at time t.
fn interp_en(tr: &[(f64, f64, f64)], t: f64) -> (f64, f64) {
    let i = tr.partition_point(|s| s.0 <= t).clamp(1, tr.len() - 1);
    let (a, b) = (tr[i - 1], tr[i]);
    let w = (t - a.0) / (b.0 - a.0);
    (a.1 + w * (b.1 - a.1), a.2 + w * (b.2 - a.2))
}

/// Horizontal GPS errors against the reference at the fixes' times.
fn gps_errors(log: &Log, cfg: &SimConfig, shift_s: f64) -> Vec<f64> {
    let enu = Enu::new(cfg.origin_lat_deg, cfg.origin_lon_deg, cfg.origin_height_m);
    let tr = truth_en(log, cfg);
    log.gps
        .iter()
        .filter(|f| f.t - shift_s >= tr[0].0 && f.t - shift_s <= tr[tr.len() - 1].0)
        .map(|f| {
            let [e, n, _] = enu.to_enu(f.lat, f.lon, cfg.origin_height_m);
            let (te, tn) = interp_en(&tr, f.t - shift_s);
            (e - te).hypot(n - tn)
        })
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    s / n as f64
}

/// Kåsa least-squares circle fit: centre and radius.
#[allow(clippy::needless_range_loop)]
fn fit_circle(p: &[(f64, f64)]) -> (f64, f64, f64) {
    // Minimise Σ (x² + y² − 2 a x − 2 b y − c)²: 3×3 normal equations.
    let mut m = [[0.0; 4]; 3];
    for &(x, y) in p {
        let row = [2.0 * x, 2.0 * y, 1.0];
        let rhs = x * x + y * y;
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] += row[i] * row[j];
            }
            m[i][3] += row[i] * rhs;
        }
    }
    // Gaussian elimination.
    for c in 0..3 {
        let piv = (c..3)
            .max_by(|&a, &b| m[a][c].abs().total_cmp(&m[b][c].abs()))
            .unwrap();
        m.swap(c, piv);
        for r in 0..3 {
            if r != c {
                let f = m[r][c] / m[c][c];
                for k in c..4 {
                    m[r][k] -= f * m[c][k];
                }
            }
        }
    }
    let (a, b, c) = (m[0][3] / m[0][0], m[1][3] / m[1][1], m[2][3] / m[2][2]);
    (a, b, (c + a * a + b * b).sqrt())
}

#[test]
fn circle_yaw_rate_and_lateral_acceleration_match_the_closed_form() {
    // A radius and speed other than the defaults: R = 25 m, v = 7 m/s.
    let (radius, speed) = (25.0, 7.0);
    let mut cfg = SimConfig::new(Scenario::Circle);
    cfg.manoeuvre.circle_radius_m = radius;
    cfg.manoeuvre.cruise_m_s = speed;
    cfg.manoeuvre.laps = 3;
    let log = simulate(&cfg, &Vehicle::rcv());
    let tr = truth_en(&log, &cfg);
    // Steady part: the samples at cruise speed, middle 60 % of them in time.
    let at_speed: Vec<usize> = (0..log.truth.len())
        .filter(|&i| (log.truth[i].vx.unwrap() - speed).abs() < 0.05)
        .collect();
    let (t_a, t_b) = (
        log.truth[at_speed[0]].t,
        log.truth[*at_speed.last().unwrap()].t,
    );
    let (t0, t1) = (t_a + 0.2 * (t_b - t_a), t_b - 0.2 * (t_b - t_a));
    assert!(
        t1 - t0 > 2.0 * std::f64::consts::PI * radius / speed,
        "not a full lap: {t0}..{t1}"
    );
    let steady: Vec<usize> = (0..log.truth.len())
        .filter(|&i| (t0..=t1).contains(&log.truth[i].t))
        .collect();
    let pts: Vec<(f64, f64)> = steady.iter().map(|&i| (tr[i].1, tr[i].2)).collect();
    let (_, _, r_fit) = fit_circle(&pts);
    let v = mean(steady.iter().map(|&i| {
        let s = &log.truth[i];
        s.vx.unwrap().hypot(s.vy.unwrap())
    }));
    let yaw_rate = mean(steady.iter().map(|&i| log.truth[i].yaw_rate.unwrap()));
    // The IMU reads a_y + g sin(bank) (eq. 2.32); the bank is in road.csv.
    let bank = log.road[0].bank;
    let ay = mean(
        log.imu
            .iter()
            .filter(|s| (t0..=t1).contains(&s.t))
            .map(|s| s.ay - G * bank.sin()),
    );
    let rel = |a: f64, b: f64| (a - b).abs() / b;
    eprintln!(
        "circle: R_fit {r_fit:.4} m, v {v:.4} m/s, r {yaw_rate:.5} vs v/R {:.5} rad/s, ay {ay:.4} vs v²/R {:.4} m/s²",
        v / r_fit,
        v * v / r_fit
    );
    assert!(rel(r_fit, radius) < 0.02, "radius {r_fit} vs {radius}");
    assert!(rel(v, speed) < 0.02, "speed {v} vs {speed}");
    assert!(
        rel(yaw_rate, v / r_fit) < 0.02,
        "yaw rate {yaw_rate} vs v/R {}",
        v / r_fit
    );
    assert!(
        rel(ay, v * v / r_fit) < 0.02,
        "lateral acceleration {ay} vs v²/R {}",
        v * v / r_fit
    );
    // The IMU's gz is the truth's yaw rate (no bias configured).
    let gz = mean(
        log.imu
            .iter()
            .filter(|s| (t0..=t1).contains(&s.t))
            .map(|s| s.gz),
    );
    assert!(rel(gz, v / r_fit) < 0.02, "gz {gz}");
}

#[test]
fn logs_start_and_end_parked_and_respect_the_steering_limit() {
    for scenario in [Scenario::StraightUturn, Scenario::Slalom, Scenario::Circle] {
        let cfg = SimConfig::new(scenario);
        let veh = Vehicle::rcv();
        let log = simulate(&cfg, &veh);
        let (start, end) = log.span().unwrap();
        let parked = |t: f64| t < start + cfg.park_s - 0.5 || t > end - cfg.park_s + 0.5;
        // Reference speeds carry 0.01 m/s noise: 6 σ.
        for s in log.truth.iter().filter(|s| parked(s.t)) {
            assert!(s.vx.unwrap().abs() < 0.06, "{scenario:?} moving at {}", s.t);
        }
        for s in log.wheels.iter().filter(|s| parked(s.t)) {
            assert_eq!(s.speed, [0.0; 4], "{scenario:?} wheels at {}", s.t);
        }
        let vmax = log.truth.iter().map(|s| s.vx.unwrap()).fold(0.0, f64::max);
        assert!(vmax > 0.9 * cfg.manoeuvre.cruise_m_s, "{scenario:?} {vmax}");
        // Road-wheel angles within ±max_steer (+ 6 σ of the 0.001 rad noise).
        for s in &log.steering {
            let SteerAngle::RoadWheels(d) = s.angle else {
                panic!("road-wheel angles expected")
            };
            assert!(d.iter().all(|x| x.abs() <= veh.max_steer_rad + 0.006));
        }
        // Parked at the start: ay = g sin(bank) (eq. 2.32), 400 samples of
        // 0.05 m/s² noise → σ of the mean 0.0025.
        let ay0 = mean(
            log.imu
                .iter()
                .filter(|s| s.t < start + cfg.park_s - 1.0)
                .map(|s| s.ay),
        );
        assert!((ay0 - G * cfg.bank_rad.sin()).abs() < 0.01, "{ay0}");
    }
}

#[test]
fn two_wheel_steered_vehicle_has_straight_rear_wheels() {
    let cfg = SimConfig::new(Scenario::Slalom);
    let log = simulate(&cfg, &Vehicle::rav4());
    let mut front_max: f64 = 0.0;
    for s in &log.steering {
        let SteerAngle::RoadWheels(d) = s.angle else {
            panic!()
        };
        assert_eq!((d[2], d[3]), (0.0, 0.0));
        front_max = front_max.max(d[0].abs());
    }
    assert!(front_max > 0.01, "{front_max}");
}

#[test]
fn same_seed_same_log_other_seed_other_noise() {
    let mut cfg = SimConfig::new(Scenario::Slalom);
    cfg.seed = 11;
    let veh = Vehicle::rcv();
    let a = simulate(&cfg, &veh);
    let b = simulate(&cfg, &veh);
    assert_eq!(a, b);
    cfg.seed = 12;
    let c = simulate(&cfg, &veh);
    assert_ne!(a.gps, c.gps);
    assert_ne!(a.imu, c.imu);
    assert_ne!(a.truth, c.truth);
}

#[test]
fn latency_shifts_the_fixes_by_its_value() {
    // Without position noise a fix is the state at its measurement time, so
    // it matches the reference at t − latency (to the reference's 2 cm noise)
    // and misses the reference at t by about v · latency.
    let mut cfg = SimConfig::new(Scenario::Circle);
    cfg.gps.cep50_m = 0.0;
    cfg.gps.latency_s = 0.5;
    let log = simulate(&cfg, &Vehicle::rcv());
    let v = cfg.manoeuvre.cruise_m_s;
    let moving: Vec<f64> = log.gps.iter().map(|f| f.speed.unwrap()).collect::<Vec<_>>();
    let shifted = gps_errors(&log, &cfg, cfg.gps.latency_s);
    let unshifted = gps_errors(&log, &cfg, 0.0);
    assert!(
        shifted.iter().all(|e| *e < 0.15),
        "{:?}",
        shifted.iter().cloned().fold(0.0, f64::max)
    );
    // At cruise speed the unshifted error is the chord of 0.5 s of the circle.
    let r = cfg.manoeuvre.circle_radius_m;
    let chord = 2.0 * r * (v * 0.5 / (2.0 * r)).sin();
    // Fixes at cruise speed both at their measurement time and 0.5 s later
    // (two fixes on), so that the vehicle did not brake in between.
    assert_eq!(unshifted.len(), moving.len());
    let at_cruise: Vec<f64> = (0..unshifted.len().saturating_sub(2))
        .filter(|&i| (moving[i] - v).abs() < 0.1 && (moving[i + 2] - v).abs() < 0.1)
        .map(|i| unshifted[i])
        .collect();
    assert!(at_cruise.len() > 50);
    for e in at_cruise {
        assert!((e - chord).abs() < 0.15, "{e} vs {chord}");
    }
    // No fix is stamped before the latency has passed.
    assert!(log.gps[0].t >= cfg.gps.latency_s);
}

#[test]
fn outage_removes_exactly_its_fixes() {
    let cfg = SimConfig::new(Scenario::StraightUturn);
    let mut with = cfg.clone();
    with.gps.outages = vec![(10.0, 20.0)];
    let veh = Vehicle::rcv();
    let a = simulate(&cfg, &veh);
    let b = simulate(&with, &veh);
    assert!(b.gps.iter().all(|f| !(10.0..20.0).contains(&f.t)));
    // Everything outside the outage is unchanged (the error process runs on).
    let kept: Vec<_> = a
        .gps
        .iter()
        .filter(|f| !(10.0..20.0).contains(&f.t))
        .cloned()
        .collect();
    assert_eq!(kept, b.gps);
    assert_eq!(a.gps.len() - b.gps.len(), 40, "10 s at 4 Hz");
    assert_eq!(a.imu, b.imu);
}

#[test]
fn outliers_come_at_their_rate() {
    // 20 % of ~240 fixes: binomial σ = √(0.2·0.8/240) ≈ 0.026; 4 σ ≈ 0.1.
    // Regular errors beyond 15 m have probability e^(−15²/(2·2.12²)) ≈ 1e−11.
    let mut cfg = SimConfig::new(Scenario::Circle);
    cfg.gps.outlier_rate = 0.2;
    let log = simulate(&cfg, &Vehicle::rcv());
    let e = gps_errors(&log, &cfg, 0.0);
    let frac = e.iter().filter(|x| **x > 15.0).count() as f64 / e.len() as f64;
    assert!((frac - 0.2).abs() < 0.1, "{frac}");
    assert!(e.iter().all(|x| *x < 60.0));
}

#[test]
fn gps_error_process_has_the_configured_cep50() {
    // 100 h at 4 Hz. The bias (τ = 30 s, 70 % of the variance) makes the
    // samples correlated: effective size ≥ n (1 − φ)/(1 + φ) ≈ 6000, so the
    // median's σ ≈ 0.85 σ_axis / √6000 ≈ 0.023 m; tolerance 0.1 m (> 4 σ).
    let mut r = rng(5, 1);
    let mut g = GpsError::new(2.5, 0.7, 30.0, &mut r);
    let errs: Vec<f64> = (0..1_440_000)
        .map(|_| {
            let e = g.next(0.25, &mut r);
            e[0].hypot(e[1])
        })
        .collect();
    let m = median(errs);
    eprintln!("GPS error process CEP50 over 100 h: {m:.4} m");
    assert!((m - 2.5).abs() < 0.1, "CEP50 {m}");
}

#[test]
fn simulated_gps_cep50_is_about_2_5_m() {
    // End to end (ENU → WGS-84 → back), white error only so that the fixes
    // are independent: ~240 fixes, median σ ≈ 0.85 · 2.12 / √240 ≈ 0.12 m;
    // tolerance 0.45 m (≈ 4 σ).
    let mut cfg = SimConfig::new(Scenario::Circle);
    cfg.gps.bias_share = 0.0;
    let log = simulate(&cfg, &Vehicle::rcv());
    let e = gps_errors(&log, &cfg, 0.0);
    assert!(e.len() > 200);
    let m = median(e);
    eprintln!("simulated GPS CEP50 (white error only): {m:.3} m");
    assert!((m - 2.5).abs() < 0.45, "CEP50 {m}");
    // hacc is the per-axis 1 σ: CEP50 / 1.1774.
    let hacc = log.gps[0].hacc.unwrap();
    assert!((hacc - 2.5 / 1.177_41).abs() < 1e-3, "{hacc}");
}

#[test]
fn wheel_speeds_follow_the_effective_radius() {
    // Eq. 2.31: ω = v_hub / R_eff with R_eff = (1 + e) R_nominal, so on a
    // straight at cruise ω · R_nominal · (1 + e) = vx. ω noise 0.03 rad/s on
    // ~30 rad/s, hundreds of samples: the mean ratio is good to < 1e-4.
    let mut cfg = SimConfig::new(Scenario::StraightUturn);
    cfg.wheels.radius_error = 0.03;
    let veh = Vehicle::rcv();
    let log = simulate(&cfg, &veh);
    let vx_at = |t: f64| {
        let i = log
            .truth
            .partition_point(|s| s.t <= t)
            .clamp(1, log.truth.len() - 1);
        let (a, b) = (&log.truth[i - 1], &log.truth[i]);
        let w = (t - a.t) / (b.t - a.t);
        let (ya, yb) = (a.yaw_rate.unwrap(), b.yaw_rate.unwrap());
        (
            a.vx.unwrap() * (1.0 - w) + b.vx.unwrap() * w,
            ya.abs().max(yb.abs()),
        )
    };
    let mut ratios = Vec::new();
    for s in &log.wheels {
        let (vx, yr) = vx_at(s.t);
        if vx > 9.5 && yr < 0.01 {
            let w = mean(s.speed.iter().copied());
            ratios.push(w * veh.tyre_radius_m * (1.0 + cfg.wheels.radius_error) / vx);
        }
    }
    assert!(ratios.len() > 100, "{}", ratios.len());
    let r = mean(ratios.into_iter());
    assert!((r - 1.0).abs() < 2e-3, "{r}");
}

#[test]
fn gyro_bias_adds_to_gz() {
    let mut cfg = SimConfig::new(Scenario::Slalom);
    let veh = Vehicle::rcv();
    let a = simulate(&cfg, &veh);
    cfg.imu.gyro_bias_rad_s = 0.01;
    let b = simulate(&cfg, &veh);
    for (x, y) in a.imu.iter().zip(&b.imu) {
        assert!((y.gz - x.gz - 0.01).abs() < 1e-12);
    }
}

#[test]
fn long_logs_repeat_the_manoeuvre() {
    let mut cfg = SimConfig::new(Scenario::StraightUturn);
    cfg.duration_s = Some(300.0);
    let log = simulate(&cfg, &Vehicle::rcv());
    let (a, b) = log.span().unwrap();
    assert!(b - a >= 290.0 && b - a < 400.0, "{}", b - a);
}

/// Truth velocity (t, east, north), m/s, from the reference's yaw, vx, vy.
fn truth_velocity_en(log: &Log) -> Vec<(f64, f64, f64)> {
    log.truth
        .iter()
        .map(|s| {
            let (sp, cp) = s.yaw.unwrap().to_radians().sin_cos();
            let (vx, vy) = (s.vx.unwrap(), s.vy.unwrap());
            (s.t, vx * cp - vy * sp, vx * sp + vy * cp)
        })
        .collect()
}

/// Mean sample rate of a stream from its count over its span, Hz.
fn count_rate(t: &[f64]) -> f64 {
    (t.len() - 1) as f64 / (t[t.len() - 1] - t[0])
}

#[test]
fn imu_and_gps_rates_set_the_sample_counts() {
    let veh = Vehicle::rcv();
    for (imu_hz, gps_hz) in [(10.0, 1.0), (250.0, 0.5)] {
        let mut cfg = SimConfig::new(Scenario::Slalom);
        cfg.imu.rate_hz = imu_hz;
        cfg.gps.rate_hz = gps_hz;
        let log = simulate(&cfg, &veh);
        let (imu, gps) = (log.times("imu"), log.times("gps"));
        assert!(gps.len() > 20, "{}", gps.len());
        assert!((count_rate(&imu) - imu_hz).abs() < 1e-6 * imu_hz);
        assert!((count_rate(&gps) - gps_hz).abs() < 1e-6 * gps_hz);
        // The other streams keep their rates.
        assert!((count_rate(&log.times("wheels")) - 33.0).abs() < 1e-6);
    }
}

#[test]
fn course_lag_delays_course_and_speed_but_not_the_position() {
    // Noise-free positions with 0.3 s latency and a 1 s course lag: the
    // position matches the reference at t − 0.3, course and speed the
    // reference at t − 1.3 (velocity noise 0.05 m/s per axis, reference
    // 0.01 m/s: 6 σ ≈ 0.3 m/s), and not at t − 0.3, where accelerating at
    // 2 m/s² and turning at ≥ 0.5 rad/s the difference exceeds 1.5 m/s / 10°.
    let (latency, lag) = (0.3, 1.0);
    let mut cfg = SimConfig::new(Scenario::StraightUturn);
    cfg.gps.cep50_m = 0.0;
    cfg.gps.latency_s = latency;
    cfg.gps.course_lag_s = lag;
    let log = simulate(&cfg, &Vehicle::rcv());
    let pos = gps_errors(&log, &cfg, latency);
    assert!(pos.iter().all(|e| *e < 0.15), "position not at t − latency");
    let tv = truth_velocity_en(&log);
    let deg = |d: f64| (d + 180.0).rem_euclid(360.0) - 180.0;
    // Largest speed and course differences (course only above 5 m/s).
    let misfit = |shift: f64| {
        let (mut ds, mut dc) = (0.0f64, 0.0f64);
        for f in log.gps.iter().filter(|f| f.t - shift >= tv[0].0) {
            let (ve, vn) = interp_en(&tv, f.t - shift);
            ds = ds.max((f.speed.unwrap() - ve.hypot(vn)).abs());
            if ve.hypot(vn) > 5.0 {
                let c = ve.atan2(vn).to_degrees();
                dc = dc.max(deg(f.course.unwrap() - c).abs());
            }
        }
        (ds, dc)
    };
    let (ds_lag, dc_lag) = misfit(latency + lag);
    let (ds_now, dc_now) = misfit(latency);
    eprintln!(
        "course lag: speed {ds_lag:.3} vs {ds_now:.3} m/s, course {dc_lag:.2} vs {dc_now:.2}°"
    );
    assert!(ds_lag < 0.3 && dc_lag < 3.0, "{ds_lag} {dc_lag}");
    assert!(ds_now > 1.5 && dc_now > 10.0, "{ds_now} {dc_now}");
}

#[test]
fn single_speed_writes_the_rear_mean_in_all_four_columns() {
    // All four equal; on straights at cruise ω R_eff = vx (eq. 2.31).
    let mut cfg = SimConfig::new(Scenario::StraightUturn);
    cfg.wheels.single_speed = true;
    let veh = Vehicle::rcv();
    let log = simulate(&cfg, &veh);
    assert!(log
        .wheels
        .iter()
        .all(|s| s.speed.iter().all(|w| *w == s.speed[0])));
    let tv = truth_velocity_en(&log);
    let ratios: Vec<f64> = log
        .wheels
        .iter()
        .filter_map(|s| {
            let i = log.truth.partition_point(|r| r.t <= s.t).max(1) - 1;
            let r = &log.truth[i];
            let v = interp_en(&tv, s.t);
            let fast = v.0.hypot(v.1) > 9.5 && r.yaw_rate.unwrap().abs() < 0.01;
            fast.then(|| s.speed[0] * veh.tyre_radius_m / v.0.hypot(v.1))
        })
        .collect();
    assert!(ratios.len() > 100, "{}", ratios.len());
    let r = mean(ratios.into_iter());
    assert!((r - 1.0).abs() < 2e-3, "{r}");
}

#[test]
fn hacc_scale_multiplies_hacc_and_changes_nothing_else() {
    let cfg = SimConfig::new(Scenario::Circle);
    let veh = Vehicle::rcv();
    let a = simulate(&cfg, &veh);
    let mut scaled = cfg.clone();
    scaled.gps.hacc_scale = Some(2.5);
    let b = simulate(&scaled, &veh);
    let mut none = cfg.clone();
    none.gps.hacc_scale = None;
    let c = simulate(&none, &veh);
    assert_eq!(a.gps.len(), b.gps.len());
    // The default hacc is the per-axis σ = CEP50 / 1.1774 (Rayleigh median).
    let sigma = cfg.gps.cep50_m / 1.177_41;
    for ((x, y), z) in a.gps.iter().zip(&b.gps).zip(&c.gps) {
        assert!((x.hacc.unwrap() - sigma).abs() < 1e-4);
        assert!((y.hacc.unwrap() - 2.5 * sigma).abs() < 1e-4);
        assert_eq!(z.hacc, None);
        let strip = |f: &rcv_est::log::GpsFix| rcv_est::log::GpsFix { hacc: None, ..*f };
        assert_eq!((strip(x), strip(y)), (*z, *z));
    }
    assert_eq!((&a.imu, &a.wheels), (&b.imu, &b.wheels));
}

#[test]
fn start_offset_starts_the_gps_before_the_other_streams() {
    let mut cfg = SimConfig::new(Scenario::Slalom);
    cfg.imu.rate_hz = 10.0;
    let veh = Vehicle::rcv();
    let a = simulate(&cfg, &veh);
    cfg.gps.start_offset_s = 1.1;
    let b = simulate(&cfg, &veh);
    let g0 = b.gps[0].t;
    // Each stream starts within one of its periods after first fix + 1.1 s.
    for (name, period) in [("imu", 0.1), ("wheels", 1.0 / 33.0), ("steering", 0.02)] {
        let t0 = b.times(name)[0];
        assert!(
            t0 >= g0 + 1.1 && t0 < g0 + 1.1 + period,
            "{name}: {t0} vs {g0}"
        );
    }
    // Fixes, road and reference unchanged; the kept samples are unchanged too.
    assert_eq!((&a.gps, &a.road, &a.truth), (&b.gps, &b.road, &b.truth));
    assert_eq!(a.imu[a.imu.len() - b.imu.len()..], b.imu[..]);
    assert_eq!(a.wheels[a.wheels.len() - b.wheels.len()..], b.wheels[..]);
}

// ---- the command line ----

const FILES: [&str; 6] = [
    "imu.csv",
    "wheels.csv",
    "steering.csv",
    "gps.csv",
    "road.csv",
    "truth.csv",
];

#[test]
fn cli_writes_the_log_and_refuses_to_overwrite() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("log");
    rcv_est()
        .args(["-q", "simulate", "--scenario", "slalom", "-o"])
        .arg(&out)
        .assert()
        .success();
    for f in FILES {
        let (header, rows) = read_numeric_csv(&out.join(f));
        assert_eq!(header[0], "t", "{f}");
        assert!(!rows.is_empty(), "{f}");
    }
    let (header, _) = read_numeric_csv(&out.join("gps.csv"));
    assert_eq!(
        header,
        ["t", "lat", "lon", "alt", "course", "speed", "hacc"]
    );
    rcv_est()
        .args(["-q", "simulate", "--scenario", "slalom", "-o"])
        .arg(&out)
        .assert()
        .code(1)
        .stderr(predicates::str::contains("--force"));
    rcv_est()
        .args(["-q", "simulate", "--scenario", "slalom", "--force", "-o"])
        .arg(&out)
        .assert()
        .success();
}

#[test]
fn cli_same_seed_same_bytes_other_seed_other_bytes() {
    let d = tempfile::tempdir().unwrap();
    let run = |name: &str, seed: &str| {
        let out = d.path().join(name);
        rcv_est()
            .args([
                "-q",
                "simulate",
                "--scenario",
                "straight-uturn",
                "--seed",
                seed,
                "-o",
            ])
            .arg(&out)
            .assert()
            .success();
        out
    };
    let (a, b, c) = (run("a", "3"), run("b", "3"), run("c", "4"));
    for f in FILES {
        let fa = std::fs::read(a.join(f)).unwrap();
        assert_eq!(fa, std::fs::read(b.join(f)).unwrap(), "{f}");
        if f != "road.csv" {
            assert_ne!(fa, std::fs::read(c.join(f)).unwrap(), "{f}");
        }
    }
}

#[test]
fn cli_options_reach_the_files() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    rcv_est()
        .args([
            "-q",
            "simulate",
            "--scenario",
            "circle",
            "--gps-outage",
            "12.5:20",
            "--gyro-bias",
            "-0.02",
            "--wheel-radius-error",
            "-0.01",
            "-o",
        ])
        .arg(&out)
        .assert()
        .success();
    let (h, rows) = read_numeric_csv(&out.join("gps.csv"));
    assert_eq!(h[0], "t");
    assert!(rows.iter().all(|r| !(12.5..20.0).contains(&r[0])));
    assert!(rows.iter().any(|r| r[0] < 12.5) && rows.iter().any(|r| r[0] >= 20.0));
    // Parked for the first seconds: gz is bias + noise (σ 0.002 rad/s).
    let (h, rows) = read_numeric_csv(&out.join("imu.csv"));
    let gz = h.iter().position(|c| c == "gz").unwrap();
    let m = mean(rows.iter().filter(|r| r[0] < 4.0).map(|r| r[gz]));
    assert!((m + 0.02).abs() < 0.001, "{m}");
}

#[test]
fn cli_phone_options_reach_the_files() {
    // A phone-like log: 10 Hz IMU, 1 Hz GPS with hacc 2.5× σ, course lag,
    // one vehicle speed, GPS starting 1.1 s before the IMU.
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    rcv_est()
        .args(["-q", "simulate", "--scenario", "slalom"])
        .args(["--imu-rate", "10", "--gps-rate", "1", "--hacc-scale", "2.5"])
        .args(["--gps-course-lag", "1", "--single-speed"])
        .args(["--gps-start-offset", "1.1", "-o"])
        .arg(&out)
        .assert()
        .success();
    let times = |f: &str| -> Vec<f64> {
        let (_, rows) = read_numeric_csv(&out.join(f));
        rows.iter().map(|r| r[0]).collect()
    };
    let (imu, gps) = (times("imu.csv"), times("gps.csv"));
    assert!(
        (count_rate(&imu) - 10.0).abs() < 1e-3,
        "{}",
        count_rate(&imu)
    );
    assert!(
        (count_rate(&gps) - 1.0).abs() < 1e-3,
        "{}",
        count_rate(&gps)
    );
    let lead = imu[0] - gps[0];
    assert!((1.1..1.2).contains(&lead), "{lead}");
    let (h, rows) = read_numeric_csv(&out.join("gps.csv"));
    let hacc = h.iter().position(|c| c == "hacc").unwrap();
    assert!(rows
        .iter()
        .all(|r| (r[hacc] - 2.5 * 2.5 / 1.177_41).abs() < 2e-3));
    let (h, rows) = read_numeric_csv(&out.join("wheels.csv"));
    assert_eq!(h, ["t", "w_fl", "w_fr", "w_rl", "w_rr"]);
    assert!(rows.iter().all(|r| r[1..].iter().all(|w| *w == r[1])));
    assert!(rows.iter().any(|r| r[1] > 20.0));

    let out2 = d.path().join("no-hacc");
    rcv_est()
        .args(["-q", "simulate", "--scenario", "circle", "--no-hacc", "-o"])
        .arg(&out2)
        .assert()
        .success();
    let (h, _) = read_numeric_csv(&out2.join("gps.csv"));
    assert_eq!(h, ["t", "lat", "lon", "alt", "course", "speed"]);
}

#[test]
fn cli_usage_errors_exit_2() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    for args in [
        vec!["--scenario", "figure-eight"],
        vec!["--scenario", "circle", "--gps-outage", "20:10"],
        vec!["--scenario", "circle", "--gps-outage", "abc"],
        vec!["--scenario", "circle", "--gps-outliers", "1.5"],
        vec!["--scenario", "circle", "--duration", "0"],
        vec!["--scenario", "circle", "--gps-latency", "-1"],
        vec!["--scenario", "circle", "--format", "parquet"],
        vec!["--scenario", "circle", "--imu-rate", "0.5"],
        vec!["--scenario", "circle", "--imu-rate", "2000"],
        vec!["--scenario", "circle", "--gps-rate", "0.05"],
        vec!["--scenario", "circle", "--gps-rate", "60"],
        vec!["--scenario", "circle", "--gps-course-lag", "6"],
        vec!["--scenario", "circle", "--hacc-scale", "0"],
        vec!["--scenario", "circle", "--hacc-scale", "2", "--no-hacc"],
        vec!["--scenario", "circle", "--gps-start-offset", "11"],
    ] {
        rcv_est()
            .arg("simulate")
            .args(&args)
            .arg("-o")
            .arg(&out)
            .assert()
            .code(2);
    }
    for (flag, value, message) in [
        ("--imu-rate", "2000", "2000 is not in [1, 1000]"),
        ("--hacc-scale", "0", "0 is not in [0.1, 10]"),
    ] {
        rcv_est()
            .args(["simulate", "--scenario", "circle", flag, value, "-o"])
            .arg(&out)
            .assert()
            .code(2)
            .stderr(predicates::str::contains(message));
    }
    assert!(!out.exists());
}

#[test]
fn cli_unknown_vehicle_file_is_exit_1() {
    let d = tempfile::tempdir().unwrap();
    rcv_est()
        .args([
            "-q",
            "simulate",
            "--scenario",
            "circle",
            "--vehicle",
            "no-such.toml",
            "-o",
        ])
        .arg(d.path().join("o"))
        .assert()
        .code(1)
        .stderr(predicates::str::contains("no-such.toml"));
}
