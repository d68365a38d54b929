//! The gravity-direction input check (`rcv_est::sanity`): the SPEC's IMU
//! frame has gravity on +z (the simulator writes az = g cos(bank) cos(slope)
//! ≈ +9.81 m/s²); a log whose accelerometer axes are swapped is refused,
//! naming the axis and the fix.
use rcv_est::config::Config;
use rcv_est::sanity::{check_inputs, INPUT_PREFIX};
use rcv_est::sim::{simulate, Scenario, SimConfig};
use rcv_est::vehicle::Vehicle;

use crate::common::{rcv_est, sample};

fn errors(log: &rcv_est::Log) -> Vec<String> {
    check_inputs(log, &Vehicle::rcv(), &Config::default()).errors
}

#[test]
fn swapped_axes_are_refused_naming_the_axis() {
    let log = simulate(&SimConfig::new(Scenario::Circle), &Vehicle::rcv());
    // As simulated: no gravity error (the circle's own mean ay is ≈ 2.8 m/s²).
    assert!(!errors(&log).iter().any(|e| e.contains("gravity")));
    // ay ↔ az: gravity on +y.
    let mut y_up = log.clone();
    for s in &mut y_up.imu {
        let az = s.az.unwrap();
        s.az = Some(s.ay);
        s.ay = az;
    }
    let e = errors(&y_up);
    let g: Vec<&String> = e.iter().filter(|e| e.contains("gravity")).collect();
    assert_eq!(g.len(), 1, "{e:?}");
    assert!(g[0].starts_with(INPUT_PREFIX), "{}", g[0]);
    assert!(g[0].contains("gravity is on +y"), "{}", g[0]);
    assert!(
        g[0].contains("imu_rotation_deg") && g[0].contains("mapping"),
        "{}",
        g[0]
    );
    // ax ↔ az, ax negated: gravity on −x.
    let mut x_down = log.clone();
    for s in &mut x_down.imu {
        let az = s.az.unwrap();
        s.az = s.ax;
        s.ax = Some(-az);
    }
    assert!(errors(&x_down)
        .iter()
        .any(|e| e.contains("gravity is on −x")));
    // z down (FRD): az negated.
    let mut z_down = log;
    for s in &mut z_down.imu {
        s.az = s.az.map(|v| -v);
    }
    assert!(errors(&z_down)
        .iter()
        .any(|e| e.contains("gravity is on −z") && e.contains("z-down")));
}

#[test]
fn fuse_refuses_a_log_with_gravity_on_y() {
    // The circle sample with the imu.csv columns ay and az swapped by name.
    let d = tempfile::tempdir().unwrap();
    for e in std::fs::read_dir(sample("circle")).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_owned();
        let mut text = std::fs::read_to_string(&p).unwrap();
        if name == "imu.csv" {
            text = text.replacen("t,ax,ay,az,", "t,ax,az,ay,", 1);
        }
        std::fs::write(d.path().join(name), text).unwrap();
    }
    let out = tempfile::tempdir().unwrap();
    let o = rcv_est()
        .arg("fuse")
        .arg(d.path())
        .arg("-o")
        .arg(out.path())
        .arg("--no-smooth")
        .assert()
        .code(1);
    let stderr = String::from_utf8_lossy(&o.get_output().stderr).into_owned();
    assert!(stderr.contains("gravity is on +y"), "{stderr}");
}
