//! `calibrate`: on simulated logs whose car differs from the vehicle file by
//! known amounts (the `simulate` car options: an independent truth), the
//! fitted stiffness, inertia and IMU yaw land near the simulated car's; the
//! CLI writes a vehicle TOML that `fuse --vehicle` reads and refuses to
//! overwrite without `--force`.
use rcv_est::calibrate::{calibrate, CalibReport};
use rcv_est::config::Config;
use rcv_est::mounting::Mounting;
use rcv_est::sim::car::CarDiff;
use rcv_est::sim::{simulate, Scenario, SimConfig};
use rcv_est::Vehicle;

use crate::common::rcv_est;

/// The simulated car's factors (the table): tyres 25 % softer,
/// mass and yaw inertia 20 % higher.
const CORNERING_SCALE: f64 = 0.75;
const MASS_SCALE: f64 = 1.2;
/// The simulated IMU's yaw, degrees.
const IMU_YAW_DEG: f64 = 2.0;

/// Where the simulated IMU and GPS antenna sit, m from the CoG.
const IMU_POSITION_M: [f64; 3] = [1.2, 0.3, 0.0];
const ANTENNA_POSITION_M: [f64; 3] = [-0.8, 0.0, 0.0];

/// The nominal file with the IMU's and the antenna's positions told, as a
/// tape measure would (the rest is what calibrate must find).
fn told_vehicle() -> Vehicle {
    let mut v = Vehicle::rcv();
    v.mounting.imu_position_m = IMU_POSITION_M;
    v.mounting.gps_antenna_position_m = ANTENNA_POSITION_M;
    v
}

fn mismatched_slalom(seed: u64) -> rcv_est::Log {
    mismatched(Scenario::Slalom, seed)
}

fn mismatched(scenario: Scenario, seed: u64) -> rcv_est::Log {
    let mut c = SimConfig::new(scenario);
    c.seed = seed;
    c.car = CarDiff {
        mounting: Some(Mounting {
            imu_position_m: IMU_POSITION_M,
            imu_rotation_deg: [0.0, 0.0, IMU_YAW_DEG],
            gps_antenna_position_m: ANTENNA_POSITION_M,
            reference_position_m: [0.0; 3],
        }),
        cornering_scale: CORNERING_SCALE,
        mass_scale: MASS_SCALE,
    };
    simulate(&c, &Vehicle::rcv())
}

fn param(r: &CalibReport, name: &str) -> (f64, bool) {
    let p = r
        .params
        .iter()
        .find(|p| p.name == name)
        .unwrap_or_else(|| panic!("no parameter {name} in the report"));
    (p.after, p.fitted)
}

/// All five mismatches at once, the IMU and antenna positions told (as a
/// tape measure would): the stiffness and inertia over the mass within
/// 15 % and 20 % of the simulated car's, the IMU yaw within 0.3° (the
/// issue's target; from the accelerations' directions in the run-up and
/// the braking), roll and
/// pitch (the simulated IMU has none; the road's bank and slope come from
/// road.csv) within 0.2°. The mass stays the file's, so the truth is the
/// ratio: Cα,true / m_true = 0.75 Cα / (1.2 m), Jz,true / m_true = Jz / m.
/// Measured (docs/calibrate.sh, seeds 1–3): Cf/m −6 %, Cr/m −5 %, Jz/m
/// −6 %, IMU yaw +0.19° to +0.23°.
#[test]
fn finds_the_simulated_car_on_a_mismatched_slalom() {
    let nominal = Vehicle::rcv();
    let base = told_vehicle();
    for seed in [1, 2] {
        let log = mismatched_slalom(seed);
        let (v, r) = calibrate(&[log], &base, &Config::default(), &mut |_| {}).unwrap();
        let m = nominal.mass_kg;
        let ratio = CORNERING_SCALE / MASS_SCALE;
        for (name, fitted, want) in [
            (
                "front stiffness",
                v.cornering_stiffness_front_n_per_rad,
                nominal.cornering_stiffness_front_n_per_rad * ratio,
            ),
            (
                "rear stiffness",
                v.cornering_stiffness_rear_n_per_rad,
                nominal.cornering_stiffness_rear_n_per_rad * ratio,
            ),
        ] {
            let err = fitted / m / (want / m) - 1.0;
            eprintln!("seed {seed}: {name} {fitted:.0} N/rad, error over the mass {err:+.3}");
            assert!(err.abs() < 0.15, "seed {seed}: {name} off by {err:+.3}");
        }
        let jz_err = v.yaw_inertia_kg_m2 / nominal.yaw_inertia_kg_m2 - 1.0;
        eprintln!("seed {seed}: yaw inertia error over the mass {jz_err:+.3}");
        assert!(
            jz_err.abs() < 0.2,
            "seed {seed}: yaw inertia off by {jz_err:+.3}"
        );
        let [roll, pitch, yaw] = v.mounting.imu_rotation_deg;
        eprintln!("seed {seed}: IMU roll {roll:.3}°, pitch {pitch:.3}°, yaw {yaw:.3}°");
        assert!(
            (yaw - IMU_YAW_DEG).abs() <= 0.3,
            "seed {seed}: IMU yaw {yaw}"
        );
        assert!(
            roll.abs() < 0.2 && pitch.abs() < 0.2,
            "seed {seed}: {roll} {pitch}"
        );
        // Told positions are kept, not fitted; the mass is never fitted.
        assert_eq!(v.mounting.imu_position_m, [1.2, 0.3, 0.0]);
        assert_eq!(param(&r, "mass_kg"), (m, false));
        assert!(!param(&r, "mounting.imu_position_m[0] (x)").1);
        assert!(r.rms_ay_after < r.rms_ay_before && r.rms_yaw_rate_after < r.rms_yaw_rate_before);
    }
}

/// All five mismatches on the straight-uturn (the one U-turn at 3.5 m/s²
/// and the braking): the targets themselves, cornering stiffness
/// over the mass within 15 %, yaw inertia within 20 %, IMU yaw within
/// 0.3° (the accelerometer's x against the wheels' dvx/dt tells the yaw in
/// braking and in the turn), over two seeds.
#[test]
fn finds_the_simulated_car_on_a_mismatched_straight_uturn() {
    let nominal = Vehicle::rcv();
    let base = told_vehicle();
    let ratio = CORNERING_SCALE / MASS_SCALE;
    for seed in [1, 2] {
        let log = mismatched(Scenario::StraightUturn, seed);
        let (v, _) = calibrate(&[log], &base, &Config::default(), &mut |_| {}).unwrap();
        for (fitted, want) in [
            (
                v.cornering_stiffness_front_n_per_rad,
                nominal.cornering_stiffness_front_n_per_rad,
            ),
            (
                v.cornering_stiffness_rear_n_per_rad,
                nominal.cornering_stiffness_rear_n_per_rad,
            ),
        ] {
            let err = fitted / (want * ratio) - 1.0;
            eprintln!("seed {seed}: stiffness {fitted:.0} N/rad, error over the mass {err:+.3}");
            assert!(err.abs() <= 0.15, "seed {seed}: stiffness off by {err:+.3}");
        }
        let jz_err = v.yaw_inertia_kg_m2 / nominal.yaw_inertia_kg_m2 - 1.0;
        assert!(
            jz_err.abs() <= 0.2,
            "seed {seed}: yaw inertia off by {jz_err:+.3}"
        );
        let yaw = v.mounting.imu_rotation_deg[2];
        eprintln!("seed {seed}: IMU yaw {yaw:.3}°");
        assert!(
            (yaw - IMU_YAW_DEG).abs() <= 0.3,
            "seed {seed}: IMU yaw {yaw}"
        );
    }
}

/// The nominal car with the sensors at the CoG and the base file not
/// saying where the IMU is: the written IMU lever arm is near zero and its
/// yaw near zero, whether fitted or kept from the base (the base is the
/// simulated car here, so a calibrated file that explains the log no
/// better than it is rightly not written: `MIN_GAIN`).
#[test]
fn nominal_car_fits_an_imu_at_the_cog() {
    let mut c = SimConfig::new(Scenario::Slalom);
    c.seed = 3;
    let log = simulate(&c, &Vehicle::rcv());
    let (v, r) = calibrate(&[log], &Vehicle::rcv(), &Config::default(), &mut |_| {}).unwrap();
    let [x, y, _] = v.mounting.imu_position_m;
    let yaw = v.mounting.imu_rotation_deg[2];
    let fitted = param(&r, "mounting.imu_position_m[0] (x)").1;
    eprintln!("IMU at ({x:.3}, {y:.3}) m, yawed {yaw:.3}° (fitted: {fitted})");
    assert!(x.abs() < 0.25 && y.abs() < 0.25, "IMU position ({x}, {y})");
    assert!(yaw.abs() < 0.3, "IMU yaw {yaw}");
    // Kept means kept: the base's values and a warning saying why.
    if !fitted {
        assert_eq!(v.cornering_stiffness_front_n_per_rad, 23000.0);
        assert!(r.warnings.iter().any(|w| w.contains("kept the base")));
    }
}

/// The yaw inertia on the one-way circle (all five mismatches, positions
/// told), over three seeds: within 20 % of the simulated car's (the target)
/// and within two of its own standard errors (a σ that says ±6 % must not
/// hide a 25 % miss: before the drive forces on the steered wheels were in
/// the fit's model, it was 24–27 % low at σ 10 %). The truth is the
/// nominal file's Jz: the fit keeps the file's mass, and Jz/m is the
/// simulated car's (both × 1.2).
#[test]
fn yaw_inertia_on_the_circle_is_within_target_and_its_sigma() {
    let nominal = Vehicle::rcv();
    let base = told_vehicle();
    for seed in [1, 2, 3] {
        let log = mismatched(Scenario::Circle, seed);
        let (v, r) = calibrate(&[log], &base, &Config::default(), &mut |_| {}).unwrap();
        let p = r
            .params
            .iter()
            .find(|p| p.name == "yaw_inertia_kg_m2")
            .unwrap();
        assert!(p.fitted, "seed {seed}: {:?}", p.kept_reason);
        let want = nominal.yaw_inertia_kg_m2;
        let err = v.yaw_inertia_kg_m2 - want;
        let sigma = p.sigma.unwrap();
        eprintln!(
            "seed {seed}: yaw inertia {:.0} ± {sigma:.0} kg m², error {:+.3}",
            v.yaw_inertia_kg_m2,
            err / want
        );
        assert!((err / want).abs() < 0.2, "seed {seed}: off by {err}");
        assert!(
            err.abs() < 2.0 * sigma,
            "seed {seed}: {err} against σ {sigma}"
        );
    }
}

/// The GPS antenna's x from the GPS course when the base file does not
/// give it (the IMU's position given): within 0.1 m and three standard
/// errors of the simulated antenna (0.8 m behind the CoG) on the slalom and
/// the straight-uturn, over two seeds; on the one-way circle, where r/vx is
/// the path's constant curvature, kept and named. The CoG's position is
/// kept with its correlation against the stiffness balance.
#[test]
fn antenna_lever_arm_where_the_gps_course_tells_it() {
    let mut base = Vehicle::rcv();
    base.mounting.imu_position_m = IMU_POSITION_M;
    let name = "mounting.gps_antenna_position_m[0] (x)";
    for (scenario, seed) in [
        (Scenario::Slalom, 1),
        (Scenario::Slalom, 2),
        (Scenario::StraightUturn, 1),
        (Scenario::StraightUturn, 2),
        (Scenario::Circle, 1),
    ] {
        let log = mismatched(scenario, seed);
        let (v, r) = calibrate(&[log], &base, &Config::default(), &mut |_| {}).unwrap();
        let p = r.params.iter().find(|p| p.name == name).unwrap();
        let x = v.mounting.gps_antenna_position_m[0];
        eprintln!(
            "{scenario:?} seed {seed}: antenna x {x:.3} ± {:?} m",
            p.sigma
        );
        if scenario == Scenario::Circle {
            assert!(!p.fitted && x == 0.0, "{p:?}");
            assert!(p.kept_reason.as_deref().unwrap().contains("cannot tell"));
        } else {
            assert!(p.fitted, "{p:?}");
            let err = x + 0.8;
            assert!(
                err.abs() < 0.1 && err.abs() < 3.0 * p.sigma.unwrap(),
                "{p:?}"
            );
        }
        let cog = r
            .params
            .iter()
            .find(|p| p.name == "cog_to_front_m")
            .unwrap();
        assert!(!cog.fitted);
        assert!(cog.kept_reason.as_deref().unwrap().contains("correlation"));
    }
}

/// `rcv-est -q calibrate LOG [--vehicle BASE] -o CAL`, which must succeed.
fn calibrate_cli(log: &std::path::Path, base: Option<&std::path::Path>, cal: &std::path::Path) {
    let mut c = rcv_est();
    c.args(["-q", "calibrate"]).arg(log);
    if let Some(b) = base {
        c.arg("--vehicle").arg(b);
    }
    c.arg("-o").arg(cal).assert().success();
}

/// `fuse --truth`'s vy RMS (m/s) of a log with a vehicle file.
fn fused_vy(log: &std::path::Path, vehicle: &std::path::Path, out: &std::path::Path) -> f64 {
    rcv_est()
        .args(["-q", "fuse"])
        .arg(log)
        .arg("--vehicle")
        .arg(vehicle)
        .arg("--truth")
        .arg(log.join("truth.csv"))
        .arg("-o")
        .arg(out)
        .arg("--force")
        .assert()
        .success();
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    s["cep"]["rms_vy"].as_f64().unwrap()
}

/// Issue 15's target: the nominal car at 0.4 g steady cornering (the
/// circle of 20 m at 8.86 m/s: 8.86² / 20 = 3.92 m/s²), after `calibrate`,
/// fuses with vy RMS ≤ 0.04 m/s (the target itself, over two seeds).
#[test]
fn nominal_car_at_four_tenths_g_stays_within_the_target() {
    let d = tempfile::tempdir().unwrap();
    for seed in ["1", "2"] {
        let log = d.path().join(format!("log-{seed}"));
        rcv_est()
            .args([
                "-q",
                "simulate",
                "--scenario",
                "circle",
                "--cruise-speed",
                "8.86",
            ])
            .args(["--seed", seed, "-o"])
            .arg(&log)
            .assert()
            .success();
        let cal = d.path().join(format!("cal-{seed}.toml"));
        calibrate_cli(&log, None, &cal);
        let vy = fused_vy(&log, &cal, &d.path().join(format!("out-{seed}")));
        eprintln!("seed {seed}: vy RMS {vy:.4} m/s after calibrate");
        assert!(vy <= 0.04, "seed {seed}: vy RMS {vy}");
    }
}

/// Issue 15's target on the one-way circle with all five mismatches (the
/// positions told in `[mounting]`): after `calibrate`, `fuse` keeps vy RMS
/// ≤ 0.04 m/s, the IMU yaw (from the speed-up and the braking: the circle
/// has no straight) is within 0.3° and the stiffness over the mass within
/// 15 % of the simulated car's and the yaw inertia within 20 %; over two
/// seeds.
#[test]
fn mismatched_circle_meets_the_target() {
    let d = tempfile::tempdir().unwrap();
    let told = d.path().join("told.toml");
    let base = told_vehicle();
    std::fs::write(&told, toml::to_string(&base).unwrap()).unwrap();
    let want = base.cornering_stiffness_front_n_per_rad * CORNERING_SCALE / MASS_SCALE;
    for seed in ["1", "2"] {
        let log = d.path().join(format!("log-{seed}"));
        rcv_est()
            .args(["-q", "simulate", "--scenario", "circle", "--seed", seed])
            .args(["--cornering-scale", "0.75", "--mass-scale", "1.2"])
            .args(["--imu-position", "1.2,0.3,0", "--imu-rotation-deg", "0,0,2"])
            .arg("--gps-antenna=-0.8,0,0")
            .arg("-o")
            .arg(&log)
            .assert()
            .success();
        let cal = d.path().join(format!("cal-{seed}.toml"));
        calibrate_cli(&log, Some(&told), &cal);
        let v = Vehicle::from_file(&cal).unwrap();
        let yaw = v.mounting.imu_rotation_deg[2];
        let cf = v.cornering_stiffness_front_n_per_rad / want - 1.0;
        let cr = v.cornering_stiffness_rear_n_per_rad / want - 1.0;
        let jz = v.yaw_inertia_kg_m2 / base.yaw_inertia_kg_m2 - 1.0;
        let vy = fused_vy(&log, &cal, &d.path().join(format!("out-{seed}")));
        eprintln!("seed {seed}: vy RMS {vy:.4} m/s, IMU yaw {yaw:.3}°, Cf {cf:+.3}, Cr {cr:+.3}");
        assert!(vy <= 0.04, "seed {seed}: vy RMS {vy}");
        assert!(
            (yaw - IMU_YAW_DEG).abs() <= 0.3,
            "seed {seed}: IMU yaw {yaw}"
        );
        assert!(cf.abs() < 0.15 && cr.abs() < 0.15, "seed {seed}: {cf} {cr}");
        assert!(jz.abs() < 0.2, "seed {seed}: yaw inertia off by {jz:+.3}");
    }
}

/// The command line: a vehicle file that `fuse --vehicle` reads, the
/// header, `--json`, and no overwrite without `--force`.
#[test]
fn cli_writes_a_vehicle_fuse_accepts_and_keeps_an_existing_file() {
    let d = tempfile::tempdir().unwrap();
    let log = d.path().join("log");
    rcv_est()
        .args([
            "-q",
            "simulate",
            "--scenario",
            "slalom",
            "--seed",
            "4",
            "-o",
        ])
        .arg(&log)
        .assert()
        .success();
    let out = d.path().join("vehicle.toml");
    let run = rcv_est()
        .arg("calibrate")
        .arg(&log)
        .arg("-o")
        .arg(&out)
        .arg("--json")
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let v: serde_json::Value = serde_json::from_slice(&run).unwrap();
    let params = v["report"]["params"].as_array().unwrap();
    assert!(params
        .iter()
        .any(|p| p["name"] == "yaw_inertia_kg_m2" && p["fitted"] == true));
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.starts_with("# rcv-est"), "{text}");
    assert!(
        text.contains("cornering_stiffness_front_n_per_rad: 23000 →"),
        "{text}"
    );
    let parsed = Vehicle::from_file(&out).unwrap();
    assert!(parsed.cornering_stiffness_front_n_per_rad != 23000.0);
    rcv_est()
        .args(["-q", "fuse"])
        .arg(&log)
        .arg("--vehicle")
        .arg(&out)
        .arg("-o")
        .arg(d.path().join("fused"))
        .assert()
        .success();
    std::fs::write(&out, "keep me").unwrap();
    rcv_est()
        .arg("calibrate")
        .arg(&log)
        .arg("-o")
        .arg(&out)
        .assert()
        .failure()
        .stderr(predicates::str::contains("--force"));
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "keep me");
}

/// The value of dotted TOML `name` ("a.b[2] (label)") in `doc`; a
/// `[mounting]` key or `steering_offset_rad` the file leaves out is 0, their
/// default (SPEC, the vehicle file).
fn toml_value(doc: &toml::Value, name: &str) -> Option<f64> {
    let path = name.split(" (").next().unwrap();
    let (path, index) = match path.split_once('[') {
        Some((p, i)) => (p, Some(i.trim_end_matches(']').parse::<usize>().unwrap())),
        None => (path, None),
    };
    let mut v = doc;
    for key in path.split('.') {
        match v.get(key) {
            Some(x) => v = x,
            None if path.starts_with("mounting.") || path == "steering_offset_rad" => {
                return Some(0.0)
            }
            None => return None,
        }
    }
    let v = match index {
        Some(i) => &v[i],
        None => v,
    };
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

/// What the report says is kept is what the file holds: on the bundled
/// RAV4 minute (one turn direction, little excitation) `calibrate` keeps
/// the vehicle, and every parameter it names as kept has, in the written
/// file, the value of the committed `vehicles/rav4.toml` (it used to write
/// the dropped parameters' fitted values: an IMU 2 m behind the CoG, a
/// stiffness seven times the file's).
#[test]
fn every_parameter_reported_kept_is_the_base_files_value() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("cal.toml");
    let run = rcv_est()
        .args(["-q", "calibrate"])
        .arg(crate::common::sample("comma2k19-rav4"))
        .args(["--vehicle", "rav4", "--json", "-o"])
        .arg(&out)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let v: serde_json::Value = serde_json::from_slice(&run).unwrap();
    let doc = |p: &std::path::Path| {
        toml::Value::Table(toml::from_str(&std::fs::read_to_string(p).unwrap()).unwrap())
    };
    let base = doc(&crate::common::root().join("vehicles/rav4.toml"));
    let written = doc(&out);
    let mut kept = 0;
    for p in v["report"]["params"].as_array().unwrap() {
        if p["fitted"] == true {
            continue;
        }
        let name = p["name"].as_str().unwrap();
        let (Some(b), Some(w)) = (toml_value(&base, name), toml_value(&written, name)) else {
            panic!("{name}: not in both files");
        };
        assert_eq!(
            w, b,
            "{name} is reported kept but the file has {w}, the base {b}"
        );
        kept += 1;
    }
    assert!(kept >= 10, "{kept} parameters kept");
}

/// The Magic Formula on the nominal car at 0.4 g steady cornering (the
/// circle of 20 m at 8.86 m/s), seeds 1–3, from a base file whose µ is
/// wrong (0.7, and 1.4): the logs reach the nonlinear range, so µ, C and E
/// are all tried. At the slip angles of one steady operating point the
/// curve's bend is one number, (1/µ²)((1 + E)/(3C²) + 1/6) in the cubic
/// term of Fy(α), so C and E trade against µ: they are kept and named as
/// untold, and µ alone is fitted. The fitted µ must be the simulated
/// car's, 1.0 (`vehicles/rcv.toml`'s `[magic_formula] mu`, which the
/// simulator drives), within two of its own standard errors, or be
/// reported untold: before the fit's model had the road's bank and the
/// load transfer the simulator has, it said 0.67–0.69 ± 0.08–0.10.
#[test]
fn magic_formula_friction_at_one_operating_point_is_the_simulated_cars_or_untold() {
    const TRUE_MU: f64 = 1.0;
    assert_eq!(Vehicle::rcv().magic_formula.mu, TRUE_MU);
    let mut cfg = Config::default();
    cfg.dynamics.tyre = rcv_est::model::tyre::TyreModel::MagicFormula;
    for seed in [1, 2, 3] {
        let mut c = SimConfig::new(Scenario::Circle);
        c.seed = seed;
        c.manoeuvre.cruise_m_s = 8.86;
        let a = 8.86f64.powi(2) / c.manoeuvre.circle_radius_m;
        c.manoeuvre.max_lat_acc_m_s2 = c.manoeuvre.max_lat_acc_m_s2.max(1.05 * a);
        let log = simulate(&c, &Vehicle::rcv());
        for base_mu in [0.7, 1.4] {
            let mut base = Vehicle::rcv();
            base.magic_formula.mu = base_mu;
            let (_, r) = calibrate(std::slice::from_ref(&log), &base, &cfg, &mut |_| {}).unwrap();
            let p = r
                .params
                .iter()
                .find(|p| p.name == "magic_formula.mu")
                .unwrap();
            if p.fitted {
                let sigma = p.sigma.unwrap();
                eprintln!(
                    "seed {seed}, base µ {base_mu}: µ {:.3} ± {sigma:.3}",
                    p.after
                );
                assert!(
                    (p.after - TRUE_MU).abs() <= 2.0 * sigma,
                    "seed {seed}, base µ {base_mu}: µ {} ± {sigma}",
                    p.after
                );
            } else {
                let why = p.kept_reason.as_deref().unwrap_or("");
                eprintln!("seed {seed}, base µ {base_mu}: µ kept ({why})");
                assert!(why.contains("cannot tell"), "seed {seed}: {p:?}");
            }
            for name in ["magic_formula.c", "magic_formula.e"] {
                let p = r.params.iter().find(|p| p.name == name).unwrap();
                let why = p.kept_reason.as_deref().unwrap_or("");
                assert!(
                    !p.fitted && why.contains("cannot tell"),
                    "seed {seed}: {p:?}"
                );
            }
        }
    }
}
