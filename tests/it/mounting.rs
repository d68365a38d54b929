//! Integration tests: the vehicle's `[mounting]` in the estimator and in
//! `fuse` (issue 15, item 1).
//!
//! The checks are rigid-body kinematics (a point p of the body is at
//! position + R(ψ) p and moves at v + ω × p) and comparisons of the same
//! simulated log fused with and without the mounting the simulator used.
use rcv_est::estimator::estimate;
use rcv_est::mounting::Mounting;
use rcv_est::pipeline::score;
use rcv_est::sim::{simulate, Scenario, SimConfig};
use rcv_est::vehicle::Vehicle;

use crate::common::{rcv_est, read_numeric_csv};

/// The mounting: IMU 1.2 m ahead, 0.3 m left, yawed 2°; antenna
/// 0.8 m behind the CoG.
fn odd() -> Mounting {
    Mounting {
        imu_position_m: [1.2, 0.3, 0.0],
        imu_rotation_deg: [0.0, 0.0, 2.0],
        gps_antenna_position_m: [-0.8, 0.0, 0.0],
        ..Default::default()
    }
}

fn vy_rms(log: &rcv_est::log::Log, veh: &Vehicle) -> f64 {
    let est = estimate(log, veh, &Default::default()).unwrap();
    let (acc, _) = score(&log.truth, &est.rows, est.frame.heading0(), log).unwrap();
    acc.rms_vy.flatten().unwrap()
}

#[test]
fn a_zero_mounting_section_parses_to_the_default() {
    let base = include_str!("../../vehicles/rcv.toml");
    let text = format!("{base}\n[mounting]\nimu_position_m = [0.0, 0.0, 0.0]\n");
    let v = Vehicle::from_toml_str(&text, std::path::Path::new("x.toml")).unwrap();
    assert_eq!(v, Vehicle::rcv());
    let bad = format!("{base}\n[mounting]\nimu_position_m = [0.0, 0.0]\n");
    assert!(Vehicle::from_toml_str(&bad, std::path::Path::new("x.toml")).is_err());
    let bad = format!("{base}\n[mounting]\nimu_rotation_deg = [0.0, 0.0, 400.0]\n");
    let e = Vehicle::from_toml_str(&bad, std::path::Path::new("x.toml")).unwrap_err();
    assert!(e.to_string().contains("mounting.imu_rotation_deg"), "{e}");
}

#[test]
fn the_mounting_given_undoes_most_of_what_it_costs_in_vy() {
    // The same car with the sensors off the CoG: fused as if at the CoG the
    // side-slip suffers; with the mounting in the vehicle file it comes back
    // near the CoG-mounted car's.
    for seed in [1, 2] {
        let mut cfg = SimConfig::new(Scenario::Slalom);
        cfg.seed = seed;
        let at_cog = vy_rms(&simulate(&cfg, &Vehicle::rcv()), &Vehicle::rcv());
        cfg.car.mounting = Some(odd());
        let log = simulate(&cfg, &Vehicle::rcv());
        let blind = vy_rms(&log, &Vehicle::rcv());
        let told = vy_rms(
            &log,
            &Vehicle {
                mounting: odd(),
                ..Vehicle::rcv()
            },
        );
        eprintln!("seed {seed}: vy RMS at CoG {at_cog:.4}, blind {blind:.4}, told {told:.4} m/s");
        // Measured (docs/mounting.sh's binary, seeds 1–2): at the CoG 0.0206
        // and 0.0211 m/s, blind 0.0267 and 0.0270 (× 1.28–1.30), told 0.0209
        // and 0.0214 (× 1.01).
        assert!(
            blind > 1.2 * at_cog,
            "seed {seed}: the mounting should cost: {blind} vs {at_cog}"
        );
        assert!(told < 1.05 * at_cog, "seed {seed}: {told} vs {at_cog}");
    }
}

#[test]
fn output_point_gps_moves_the_rows_by_the_lever_arm() {
    let d = tempfile::tempdir().unwrap();
    let log = d.path().join("log");
    rcv_est()
        .args([
            "-q",
            "simulate",
            "--scenario",
            "circle",
            "--gps-antenna",
            "-0.8,0,0",
            "-o",
        ])
        .arg(&log)
        .assert()
        .success();
    let veh = d.path().join("car.toml");
    let base = include_str!("../../vehicles/rcv.toml");
    std::fs::write(
        &veh,
        format!("{base}\n[mounting]\ngps_antenna_position_m = [-0.8, 0.0, 0.0]\n"),
    )
    .unwrap();
    let fuse = |point: &str, out: &str| {
        rcv_est()
            .args(["-q", "fuse", "--output-point", point, "--vehicle"])
            .arg(&veh)
            .arg(&log)
            .arg("-o")
            .arg(d.path().join(out))
            .assert()
            .success();
        read_numeric_csv(&d.path().join(out).join("estimates.csv"))
    };
    let (h, cog) = fuse("cog", "a");
    let (_, gps) = fuse("gps", "b");
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    let (x, y, vx, vy, r) = (col("x"), col("y"), col("vx"), col("vy"), col("yaw_rate"));
    assert_eq!(cog.len(), gps.len());
    for (a, b) in cog.iter().zip(&gps) {
        // |Δ position| = |p| = 0.8 m; vx unchanged (p_y = 0); vy − 0.8 r.
        let dist = (b[x] - a[x]).hypot(b[y] - a[y]);
        assert!((dist - 0.8).abs() < 1e-3, "{dist}");
        assert!((b[vx] - a[vx]).abs() < 1e-4);
        assert!((b[vy] - (a[vy] - 0.8 * a[r])).abs() < 1e-4);
    }
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.path().join("b").join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(s["output_point"]["estimates"], "gps");
    assert_eq!(s["output_point"]["estimates_position_m"][0], -0.8);
}
