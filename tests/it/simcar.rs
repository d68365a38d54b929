//! Integration tests: a simulated car that differs from its vehicle file
//! (issue 15: `simulate --imu-position/--imu-rotation-deg/--gps-antenna/
//! --cornering-scale/--mass-scale`).
//!
//! Each test simulates the same seed twice, once with the car as the file
//! says and once changed; the noise draws are the same in both, so the
//! differences are the closed forms of rigid-body kinematics (a lever arm
//! adds ω̇ × p + ω × (ω × p) to the specific force and ω × p to the
//! velocity, a yawed IMU sees Rᵀ f) and of the Magic Formula's scaling.
use rcv_est::geo::Enu;
use rcv_est::log::{Log, SteerAngle};
use rcv_est::mounting::Mounting;
use rcv_est::sim::{simulate, Scenario, SimConfig};
use rcv_est::vehicle::Vehicle;

use crate::common::{rcv_est, read_numeric_csv};

const SEEDS: [u64; 3] = [1, 7, 2016];

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    s / n as f64
}

/// The steady part of the circle: the middle 60 % of the samples at cruise speed.
fn steady_window(log: &Log, speed: f64) -> (f64, f64) {
    let at: Vec<f64> = log
        .truth
        .iter()
        .filter(|s| (s.vx.unwrap() - speed).abs() < 0.05)
        .map(|s| s.t)
        .collect();
    let (a, b) = (at[0], at[at.len() - 1]);
    (a + 0.2 * (b - a), b - 0.2 * (b - a))
}

fn circle(seed: u64, change: impl Fn(&mut SimConfig)) -> (Log, Log, SimConfig) {
    let mut cfg = SimConfig::new(Scenario::Circle);
    cfg.seed = seed;
    let base = simulate(&cfg, &Vehicle::rcv());
    change(&mut cfg);
    let changed = simulate(&cfg, &Vehicle::rcv());
    (base, changed, cfg)
}

#[test]
fn imu_ahead_and_left_reads_the_centripetal_and_tangential_terms() {
    let p = [1.2, 0.3, 0.0];
    for seed in SEEDS {
        let (base, moved, _) = circle(seed, |c| {
            c.car.mounting = Some(Mounting {
                imu_position_m: p,
                ..Default::default()
            })
        });
        assert_eq!(base.imu.len(), moved.imu.len());
        // Every sample: Δax = −r² px − ṙ py, Δay = −r² py + ṙ px, with r the
        // gyro's (noise 0.002 rad/s); the driver's corrections make ṙ up to
        // ≈ 0.05 rad/s² per sample, but its mean over laps is ≈ 0.
        let (t0, t1) = steady_window(&base, 8.0);
        let (mut n, mut sum_x, mut sum_y) = (0, 0.0f64, 0.0f64);
        for (a, b) in base.imu.iter().zip(&moved.imu) {
            if !(t0..=t1).contains(&a.t) {
                continue;
            }
            let r = a.gz;
            let dax = b.ax.unwrap() - a.ax.unwrap();
            let day = b.ay - a.ay;
            sum_x += dax + r * r * p[0];
            sum_y += day + r * r * p[1];
            assert_eq!(a.gz, b.gz, "gyro moved with the lever arm");
            n += 1;
        }
        assert!(n > 1000, "{n} steady samples");
        // Mean residuals: ṙ's mean × p plus the gyro noise's σ_g² px ≈ 5e-6
        // m/s² (measured through the CLI, seeds 1, 7, 2016: |mean| ≤ 2e-5).
        let (mx, my) = (sum_x / n as f64, sum_y / n as f64);
        assert!(
            mx.abs() < 0.002 && my.abs() < 0.002,
            "seed {seed}: lever-arm residuals {mx}, {my}"
        );
        // The centripetal term itself: v²/R² · px = 0.16 × 1.2 = 0.192 m/s².
        let dax = mean(
            base.imu
                .iter()
                .zip(&moved.imu)
                .filter(|(a, _)| (t0..=t1).contains(&a.t))
                .map(|(a, b)| b.ax.unwrap() - a.ax.unwrap()),
        );
        assert!((dax + 0.192).abs() < 0.01, "seed {seed}: Δax {dax}");
    }
}

#[test]
fn yawed_imu_turns_the_accelerations_by_its_angle() {
    let yaw = 2.0f64;
    for seed in SEEDS {
        let (base, turned, _) = circle(seed, |c| {
            c.car.mounting = Some(Mounting {
                imu_rotation_deg: [0.0, 0.0, yaw],
                ..Default::default()
            })
        });
        let (t0, t1) = steady_window(&base, 8.0);
        let pairs: Vec<_> = base
            .imu
            .iter()
            .zip(&turned.imu)
            .filter(|(a, _)| (t0..=t1).contains(&a.t))
            .collect();
        // IMU x = c·fx + s·fy, IMU y = −s·fx + c·fy (Rz(ψ)ᵀ); the base log's
        // means carry σ 0.05/√n ≈ 0.001 m/s² of noise.
        let (s, c) = yaw.to_radians().sin_cos();
        let fx = mean(pairs.iter().map(|(a, _)| a.ax.unwrap()));
        let fy = mean(pairs.iter().map(|(a, _)| a.ay));
        let ax = mean(pairs.iter().map(|(_, b)| b.ax.unwrap()));
        let ay = mean(pairs.iter().map(|(_, b)| b.ay));
        assert!(
            (ax - (c * fx + s * fy)).abs() < 0.003,
            "seed {seed}: ax {ax}"
        );
        assert!(
            (ay - (-s * fx + c * fy)).abs() < 0.003,
            "seed {seed}: ay {ay}"
        );
        // The angle is visible: ≈ sin 2° × v²/R = 0.11 m/s² on x.
        assert!(ax - fx > 0.09, "seed {seed}: {ax} vs {fx}");
    }
}

#[test]
fn antenna_behind_the_cog_moves_the_fixes_by_its_lever_arm() {
    let p = [-0.8, 0.2, 1.0];
    for seed in SEEDS {
        let (base, moved, cfg) = circle(seed, |c| {
            c.car.mounting = Some(Mounting {
                gps_antenna_position_m: p,
                ..Default::default()
            })
        });
        let enu = Enu::new(cfg.origin_lat_deg, cfg.origin_lon_deg, cfg.origin_height_m);
        assert_eq!(base.gps.len(), moved.gps.len());
        let (t0, t1) = steady_window(&base, 8.0);
        let mut n = 0;
        for (a, b) in base.gps.iter().zip(&moved.gps) {
            if !(t0..=t1).contains(&a.t) {
                continue;
            }
            // Heading from the reference, the sample nearest the fix (20 Hz:
            // ≤ 25 ms × 0.4 rad/s = 0.01 rad off).
            let tr = base
                .truth
                .iter()
                .min_by(|x, y| (x.t - a.t).abs().total_cmp(&(y.t - a.t).abs()))
                .unwrap();
            let psi = tr.yaw.unwrap().to_radians();
            let [ea, na, ua] = enu.to_enu(a.lat, a.lon, a.alt.unwrap());
            let [eb, nb, ub] = enu.to_enu(b.lat, b.lon, b.alt.unwrap());
            let (s, c) = psi.sin_cos();
            let (de, dn) = (c * p[0] - s * p[1], s * p[0] + c * p[1]);
            assert!(
                ((eb - ea) - de).abs() < 0.02 && ((nb - na) - dn).abs() < 0.02,
                "seed {seed} t {}: offset ({}, {}) vs ({de}, {dn})",
                a.t,
                eb - ea,
                nb - na
            );
            assert!(((ub - ua) - p[2]).abs() < 1e-3);
            // Speed at the lever arm: (vx − r py, vy + r px) with the CoG's
            // velocity and yaw rate from the reference (σ 0.01 m/s, 0.002 rad/s).
            let (vx, vy, r) = (tr.vx.unwrap(), tr.vy.unwrap(), tr.yaw_rate.unwrap());
            let want = (vx - r * p[1]).hypot(vy + r * p[0]) - vx.hypot(vy);
            let got = b.speed.unwrap() - a.speed.unwrap();
            assert!((got - want).abs() < 0.01, "speed Δ {got} vs {want}");
            n += 1;
        }
        assert!(n > 100, "{n}");
    }
}

/// Mean rear slip angle (rad) on the steady circle: δ_r − (vy − lr r)/vx.
fn rear_slip(log: &Log, veh: &Vehicle) -> f64 {
    let (t0, t1) = steady_window(log, 8.0);
    let tr: Vec<_> = log
        .truth
        .iter()
        .filter(|s| (t0..=t1).contains(&s.t))
        .collect();
    let vx = mean(tr.iter().map(|s| s.vx.unwrap()));
    let vy = mean(tr.iter().map(|s| s.vy.unwrap()));
    let r = mean(tr.iter().map(|s| s.yaw_rate.unwrap()));
    let dr = mean(
        log.steering
            .iter()
            .filter(|s| (t0..=t1).contains(&s.t))
            .map(|s| match s.angle {
                SteerAngle::RoadWheels(d) => 0.5 * (d[2] + d[3]),
                SteerAngle::SteeringWheel(_) => unreachable!(),
            }),
    );
    dr - (vy - veh.lr() * r) / vx
}

#[test]
fn softer_tyres_and_a_heavier_car_slip_by_the_closed_form() {
    // Magic Formula with B = Cα / (C µ Fz): the same lateral force needs the
    // same B α, so α ∝ 1 / Cα (cornering scale); with the mass, force and
    // load both scale, B ∝ 1/m and α ∝ m (steady circle: no inertia term).
    let veh = Vehicle::rcv();
    for seed in SEEDS {
        let (base, soft, _) = circle(seed, |c| c.car.cornering_scale = 0.75);
        let (_, heavy, _) = circle(seed, |c| c.car.mass_scale = 1.2);
        let a0 = rear_slip(&base, &veh);
        let (a_soft, a_heavy) = (rear_slip(&soft, &veh), rear_slip(&heavy, &veh));
        assert!(a0.abs() > 0.01, "seed {seed}: rear slip {a0}");
        assert!(
            (a_soft / a0 - 1.0 / 0.75).abs() < 0.05,
            "seed {seed}: slip ratio {} vs 1.333",
            a_soft / a0
        );
        assert!(
            (a_heavy / a0 - 1.2).abs() < 0.05,
            "seed {seed}: slip ratio {} vs 1.2",
            a_heavy / a0
        );
    }
}

#[test]
fn cli_mounting_options_reach_the_files() {
    let d = tempfile::tempdir().unwrap();
    let (a, b) = (d.path().join("a"), d.path().join("b"));
    let sim = |out: &std::path::Path, extra: &[&str]| {
        rcv_est()
            .args(["-q", "simulate", "--scenario", "circle", "--seed", "3"])
            .args(extra)
            .arg("-o")
            .arg(out)
            .assert()
            .success();
    };
    sim(&a, &[]);
    sim(
        &b,
        &[
            "--imu-position",
            "1.2,0.3,0",
            "--gps-antenna",
            "-0.8,0,0",
            "--imu-rotation-deg",
            "0,0,2",
            "--cornering-scale",
            "0.75",
            "--mass-scale",
            "1.2",
        ],
    );
    let (h, ra) = read_numeric_csv(&a.join("imu.csv"));
    let (_, rb) = read_numeric_csv(&b.join("imu.csv"));
    let ax = h.iter().position(|c| c == "ax").unwrap();
    // Parked at the start: only the 2° yaw shows, ax gains sin 2° · ay (bank).
    let m = mean(
        ra.iter()
            .zip(&rb)
            .filter(|(r, _)| r[0] < 4.0)
            .map(|(x, y)| y[ax] - x[ax]),
    );
    let ay = h.iter().position(|c| c == "ay").unwrap();
    let ay0 = mean(ra.iter().filter(|r| r[0] < 4.0).map(|r| r[ay]));
    assert!((m - 2f64.to_radians().sin() * ay0).abs() < 0.002, "{m}");
    // Bad values are refused by name.
    rcv_est()
        .args([
            "simulate",
            "--scenario",
            "circle",
            "--imu-position",
            "1,2",
            "-o",
        ])
        .arg(d.path().join("c"))
        .assert()
        .failure()
        .stderr(predicates::str::contains("three numbers"));
    rcv_est()
        .args([
            "simulate",
            "--scenario",
            "circle",
            "--mass-scale",
            "9",
            "-o",
        ])
        .arg(d.path().join("c"))
        .assert()
        .failure()
        .stderr(predicates::str::contains("[0.2, 5]"));
}
