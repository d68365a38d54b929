//! `rcv-est simulate`: write a synthetic log with its reference (SPEC section 7).
//!
//! Checks the options, turns them into a [`SimConfig`], runs the library's
//! [`simulate`] and writes the log as a CSV directory (`imu.csv`,
//! `wheels.csv`, `steering.csv`, `gps.csv`, `road.csv`, `truth.csv`) or as
//! one MCAP file (`--format mcap`: `-o` ending in `.mcap` is the file,
//! else the file is `DIR/log.mcap`).
use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, ValueEnum};

use crate::cli::{GlobalArgs, Outcome};
use rcv_est::mounting::Mounting;
use rcv_est::sim::{
    simulate, Scenario, SimConfig, DEFAULT_GPS_RATE_HZ, DEFAULT_IMU_RATE_HZ, DEFAULT_SEED,
};
use rcv_est::vehicle::Vehicle;

/// Manoeuvres (thesis section 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ScenarioArg {
    /// Straight, a U-turn, straight back (more U-turns with --duration).
    StraightUturn,
    /// Slalom through cones 24 m apart at 10 m/s (more passes with --duration).
    Slalom,
    /// Circle of 20 m radius at 8 m/s, 3 laps (more with --duration).
    Circle,
}

impl From<ScenarioArg> for Scenario {
    fn from(s: ScenarioArg) -> Self {
        match s {
            ScenarioArg::StraightUturn => Scenario::StraightUturn,
            ScenarioArg::Slalom => Scenario::Slalom,
            ScenarioArg::Circle => Scenario::Circle,
        }
    }
}

/// Output format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SimFormat {
    /// A directory of CSV files (SPEC section 2).
    Csv,
    /// One MCAP file (SPEC section 3).
    Mcap,
}

/// Options of `rcv-est simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Manoeuvre.
    #[arg(long, value_enum)]
    pub scenario: ScenarioArg,
    /// Output directory (with --format mcap: a .mcap file, or a directory for log.mcap).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Seed of the random number generators (same seed, same files).
    #[arg(long, default_value_t = DEFAULT_SEED)]
    pub seed: u64,
    /// Vehicle: rcv, rav4 or a TOML file.
    #[arg(long, default_value = "rcv")]
    pub vehicle: String,
    /// Repeat the manoeuvre until the log lasts about this long, s (1–86400; memory grows with it, ~1 GB a day).
    #[arg(long, value_name = "S", value_parser = in_range(1.0, 86400.0))]
    pub duration: Option<f64>,
    /// GPS latency: a fix stamped t reports the position at t − S, s (0–5).
    #[arg(long, value_name = "S", default_value_t = 0.0, value_parser = in_range(0.0, 5.0))]
    pub gps_latency: f64,
    /// Fraction of GPS fixes that jump 20–50 m (0–1).
    #[arg(long, value_name = "RATE", default_value_t = 0.0, value_parser = in_range(0.0, 1.0))]
    pub gps_outliers: f64,
    /// No GPS fixes stamped from FROM to TO seconds after the log's start (repeatable).
    #[arg(long, value_name = "FROM:TO", value_parser = parse_outage)]
    pub gps_outage: Vec<(f64, f64)>,
    /// Effective rolling radius over the vehicle's tyre radius, minus 1 (−0.5–0.5).
    #[arg(long, value_name = "F", default_value_t = 0.0, value_parser = in_range(-0.5, 0.5), allow_negative_numbers = true)]
    pub wheel_radius_error: f64,
    /// Constant bias of the yaw-rate gyro, rad/s (−0.1–0.1).
    #[arg(long, value_name = "RAD_S", default_value_t = 0.0, value_parser = in_range(-0.1, 0.1), allow_negative_numbers = true)]
    pub gyro_bias: f64,
    /// IMU sample rate, Hz (1–1000; phones: 10).
    #[arg(long, value_name = "HZ", default_value_t = DEFAULT_IMU_RATE_HZ, value_parser = in_range(1.0, 1000.0))]
    pub imu_rate: f64,
    /// GPS fix rate, Hz (0.1–50; phones: 1).
    #[arg(long, value_name = "HZ", default_value_t = DEFAULT_GPS_RATE_HZ, value_parser = in_range(0.1, 50.0))]
    pub gps_rate: f64,
    /// GPS course and speed lag the position by S: a fix stamped t reports the position at t − latency and course and speed at t − latency − S, s (0–5).
    #[arg(long, value_name = "S", default_value_t = 0.0, value_parser = in_range(0.0, 5.0))]
    pub gps_course_lag: f64,
    /// One vehicle speed (the rear wheels' mean, rad/s) in all four wheel columns, as phone and OBD logs have.
    #[arg(long)]
    pub single_speed: bool,
    /// The `hacc` written is F × the true 1-σ horizontal error per axis (0.1–10; phones report ~2–3×).
    #[arg(long, value_name = "F", default_value_t = 1.0, value_parser = in_range(0.1, 10.0), conflicts_with = "no_hacc")]
    pub hacc_scale: f64,
    /// Write no `hacc`: no column in gps.csv, no field (unknown covariance) in MCAP.
    #[arg(long)]
    pub no_hacc: bool,
    /// The GPS stream starts S before the others: IMU, wheel and steering samples stamped before the first fix + S are dropped (fixes, road and truth kept), s (0–10).
    #[arg(long, value_name = "S", default_value_t = 0.0, value_parser = in_range(0.0, 10.0))]
    pub gps_start_offset: f64,
    /// The simulated IMU sits at X,Y,Z from the CoG (x forward, y left, z up), m (±20; default: the vehicle file's [mounting]).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_position, allow_hyphen_values = true)]
    pub imu_position: Option<[f64; 3]>,
    /// The simulated IMU's axes are turned by roll, pitch, yaw (z-y-x) from the body's, degrees (±180; default: the file's).
    #[arg(long, value_name = "R,P,Y", value_parser = parse_rotation, allow_hyphen_values = true)]
    pub imu_rotation_deg: Option<[f64; 3]>,
    /// The simulated GPS antenna sits at X,Y,Z from the CoG, m (±20; default: the file's).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_position, allow_hyphen_values = true)]
    pub gps_antenna: Option<[f64; 3]>,
    /// The simulated car's cornering stiffness (both axles) is F × the vehicle file's (0.2–5).
    #[arg(long, value_name = "F", default_value_t = 1.0, value_parser = in_range(0.2, 5.0))]
    pub cornering_scale: f64,
    /// The simulated car's mass and yaw inertia are F × the vehicle file's (0.2–5).
    #[arg(long, value_name = "F", default_value_t = 1.0, value_parser = in_range(0.2, 5.0))]
    pub mass_scale: f64,
    /// Cruise speed of the manoeuvre, m/s (1–40; default: the scenario's, 10, circle 8); the profile's lateral-acceleration limit rises to let the circle be driven at it.
    #[arg(long, value_name = "M_S", value_parser = in_range(1.0, 40.0))]
    pub cruise_speed: Option<f64>,
    /// Radius of the circle scenario, m (5–500; default 20): steady cornering at speed²/radius.
    #[arg(long, value_name = "M", value_parser = in_range(5.0, 500.0))]
    pub circle_radius: Option<f64>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = SimFormat::Csv)]
    pub format: SimFormat,
    /// With --format mcap: IMU and GPS as ROS 2 CDR messages.
    #[arg(long)]
    pub ros2: bool,
    /// Overwrite existing outputs.
    #[arg(long)]
    pub force: bool,
}

/// A clap value parser of a number in [`lo`, `hi`] (the option's unit).
fn in_range(
    lo: f64,
    hi: f64,
) -> impl Fn(&str) -> Result<f64, String> + Clone + Send + Sync + 'static {
    move |s| parse_in(s, lo, hi)
}

fn parse_in(s: &str, lo: f64, hi: f64) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a number"))?;
    if !(v.is_finite() && (lo..=hi).contains(&v)) {
        return Err(format!("{v} is not in [{lo}, {hi}]"));
    }
    Ok(v)
}

/// Three comma-separated numbers, each in [−lim, lim].
fn parse_triple(s: &str, lim: f64) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = s.split(',').collect();
    let [a, b, c] = parts[..] else {
        return Err(format!("`{s}`: expected three numbers X,Y,Z"));
    };
    Ok([
        parse_in(a, -lim, lim)?,
        parse_in(b, -lim, lim)?,
        parse_in(c, -lim, lim)?,
    ])
}

fn parse_position(s: &str) -> Result<[f64; 3], String> {
    parse_triple(s, 20.0)
}

fn parse_rotation(s: &str) -> Result<[f64; 3], String> {
    parse_triple(s, 180.0)
}

/// `FROM:TO`, seconds, 0 ≤ FROM < TO.
pub fn parse_outage(s: &str) -> Result<(f64, f64), String> {
    let (a, b) = s
        .split_once(':')
        .ok_or_else(|| format!("`{s}`: expected FROM:TO (seconds)"))?;
    let a = parse_in(a, 0.0, f64::MAX).map_err(|e| format!("FROM: {e}"))?;
    let b = parse_in(b, 0.0, f64::MAX).map_err(|e| format!("TO: {e}"))?;
    if a >= b {
        return Err(format!("`{s}`: FROM must be before TO"));
    }
    Ok((a, b))
}

impl SimulateArgs {
    /// The library configuration of these options; `file` is the vehicle
    /// file's mounting, which the position and rotation options override.
    pub fn to_config_for(&self, file: &Mounting) -> SimConfig {
        let mut c = self.to_config();
        let any = self.imu_position.is_some()
            || self.imu_rotation_deg.is_some()
            || self.gps_antenna.is_some();
        if any {
            c.car.mounting = Some(Mounting {
                imu_position_m: self.imu_position.unwrap_or(file.imu_position_m),
                imu_rotation_deg: self.imu_rotation_deg.unwrap_or(file.imu_rotation_deg),
                gps_antenna_position_m: self.gps_antenna.unwrap_or(file.gps_antenna_position_m),
                reference_position_m: file.reference_position_m,
            });
        }
        c
    }

    /// The library configuration of these options (mounting: the vehicle file's).
    pub fn to_config(&self) -> SimConfig {
        let mut c = SimConfig::new(self.scenario.into());
        c.seed = self.seed;
        c.duration_s = self.duration;
        c.gps.latency_s = self.gps_latency;
        c.gps.outlier_rate = self.gps_outliers;
        c.gps.outages = self.gps_outage.clone();
        c.wheels.radius_error = self.wheel_radius_error;
        c.imu.gyro_bias_rad_s = self.gyro_bias;
        c.imu.rate_hz = self.imu_rate;
        c.gps.rate_hz = self.gps_rate;
        c.gps.course_lag_s = self.gps_course_lag;
        c.wheels.single_speed = self.single_speed;
        c.gps.hacc_scale = (!self.no_hacc).then_some(self.hacc_scale);
        c.gps.start_offset_s = self.gps_start_offset;
        c.car.cornering_scale = self.cornering_scale;
        c.car.mass_scale = self.mass_scale;
        let m = &mut c.manoeuvre;
        if let Some(v) = self.cruise_speed {
            m.cruise_m_s = v;
        }
        if let Some(r) = self.circle_radius {
            m.circle_radius_m = r;
        }
        if c.scenario == rcv_est::sim::Scenario::Circle {
            // The speed profile caps speed² × curvature at this limit: keep
            // it above the circle's own lateral acceleration.
            let a = m.cruise_m_s.powi(2) / m.circle_radius_m;
            m.max_lat_acc_m_s2 = m.max_lat_acc_m_s2.max(1.05 * a);
        }
        c
    }
}

pub fn run(args: SimulateArgs, g: &GlobalArgs) -> anyhow::Result<Outcome> {
    let vehicle = Vehicle::by_name_or_file(&args.vehicle)
        .with_context(|| format!("reading vehicle `{}`", args.vehicle))?;
    let cfg = args.to_config_for(&vehicle.mounting);
    cfg.validate()
        .map_err(|e| anyhow::anyhow!("simulation options: {e}"))?;
    // Refuse early, before simulating, if the outputs exist.
    let out = &args.output;
    let mcap_path = if out.extension().is_some_and(|e| e == "mcap") {
        out.clone()
    } else {
        out.join("log.mcap")
    };
    match args.format {
        SimFormat::Csv => {
            for name in ["imu.csv", "wheels.csv", "steering.csv", "gps.csv"] {
                rcv_est::io::output::check_writable(&out.join(name), args.force)?;
            }
        }
        SimFormat::Mcap => rcv_est::io::output::check_writable(&mcap_path, args.force)?,
    }
    let started = std::time::Instant::now();
    let log = simulate(&cfg, &vehicle);
    let written = match args.format {
        SimFormat::Csv => {
            rcv_est::io::csv::write_log_dir(&log, out, args.force)
                .with_context(|| format!("writing {}", out.display()))?;
            out.clone()
        }
        SimFormat::Mcap => {
            rcv_est::io::mcap::write_log(&log, &mcap_path, args.force, args.ros2)
                .with_context(|| format!("writing {}", mcap_path.display()))?;
            mcap_path
        }
    };
    if !g.quiet {
        let span = log.span().map_or(0.0, |(a, b)| b - a);
        eprintln!(
            "rcv-est: wrote {} ({}, {} on the Arlanda track, seed {}): {:.1} s, {} IMU, {} wheel, {} steering, {} GPS, {} reference samples{}",
            written.display(),
            cfg.scenario.name(),
            vehicle.name,
            cfg.seed,
            span,
            log.imu.len(),
            log.wheels.len(),
            log.steering.len(),
            log.gps.len(),
            log.truth.len(),
            if g.verbose > 0 {
                format!(" in {:.2} s", started.elapsed().as_secs_f64())
            } else {
                String::new()
            }
        );
    }
    Ok(Outcome::Success)
}
