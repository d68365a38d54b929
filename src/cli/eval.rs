//! `rcv-est eval`: accuracy over simulated manoeuvres × seeds × variants,
//! and on logs that carry a reference (default: the bundled RAV4 log).
//!
//! Prints one row per case and a summary per manoeuvre (mean and worst);
//! `--json` prints the rows.
use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, ValueEnum};

use crate::cli::{GlobalArgs, Outcome};
use rcv_est::config::{Config, Method};
use rcv_est::eval::{mean_max, EvalRow, EvalSettings, Injection, RealLog, Variant};
use rcv_est::sim::Scenario;
use rcv_est::vehicle::Vehicle;

/// A configuration variant to evaluate side by side.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum VariantArg {
    /// The configuration as given (smoothing on by default).
    Default,
    /// The same without the RTS smoothers.
    Forward,
    /// The thesis pipeline (`--method thesis`), forward only.
    Thesis,
    /// The same without the GPS bias states.
    NoGpsBias,
    /// The same with the GPS latency fixed at 0 s instead of estimated (a
    /// latency given in `--real` still applies to that log).
    NoLatency,
    /// The same with the latency also fitted to the fixes' speed over
    /// ground (`gps.latency_from_speed`; the simulator stamps speed and
    /// position at the same epoch).
    LatencySpeed,
    /// The same without GPS gating (every fix accepted, in both blocks).
    NoGating,
    /// The same without the sensor-error states (gyro bias, lateral
    /// accelerometer bias, wheel scale).
    NoSensorBias,
}

/// Manoeuvres.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ScenarioArg {
    StraightUturn,
    Slalom,
    Circle,
}

/// Options of `rcv-est eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Manoeuvres to simulate (default: all three).
    #[arg(long, value_enum, value_delimiter = ',')]
    pub scenario: Vec<ScenarioArg>,
    /// Seeds, e.g. `1-5` or `1,2,7`.
    #[arg(long, default_value = "1-5")]
    pub seeds: String,
    /// Variants to compare, comma-separated.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "default,forward"
    )]
    pub variants: Vec<VariantArg>,
    /// Base configuration (TOML).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Vehicle to simulate and estimate.
    #[arg(long, default_value = "rcv")]
    pub vehicle: String,
    /// Logs with a reference (truth.csv inside) to evaluate too, as DIR or
    /// DIR:VEHICLE[:LATENCY_S] (default: sample-logs/comma2k19-rav4 with the
    /// RAV4 vehicle, latency estimated, when it exists).
    #[arg(long, value_name = "DIR[:VEHICLE[:LATENCY]]")]
    pub real: Vec<String>,
    /// Do not evaluate any real log.
    #[arg(long)]
    pub no_real: bool,
    /// Inject a GPS latency into the simulated logs, s.
    #[arg(long, default_value_t = 0.0)]
    pub gps_latency: f64,
    /// Inject GPS outliers (fraction of fixes).
    #[arg(long, default_value_t = 0.0)]
    pub gps_outliers: f64,
    /// Inject an effective rolling-radius error (fraction).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub wheel_radius_error: f64,
    /// Inject a gyro bias, rad/s.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub gyro_bias: f64,
    /// Print the rows as JSON.
    #[arg(long)]
    pub json: bool,
}

fn parse_seeds(s: &str) -> anyhow::Result<Vec<u64>> {
    let mut out = Vec::new();
    for part in s.split(',').filter(|p| !p.is_empty()) {
        if let Some((a, b)) = part.split_once('-') {
            let (a, b): (u64, u64) = (a.trim().parse()?, b.trim().parse()?);
            anyhow::ensure!(a <= b && b - a < 10_000, "bad seed range {part}");
            out.extend(a..=b);
        } else {
            out.push(part.trim().parse()?);
        }
    }
    anyhow::ensure!(!out.is_empty(), "no seeds");
    Ok(out)
}

fn variant(v: VariantArg, base: &Config) -> Variant {
    let mut c = base.clone();
    let name = match v {
        VariantArg::Default => "default",
        VariantArg::Forward => {
            c.smooth = false;
            "forward"
        }
        VariantArg::Thesis => {
            c.method = Method::Thesis;
            c.smooth = false;
            "thesis"
        }
        VariantArg::NoGpsBias => {
            c.nav.gps_bias = false;
            "no-gps-bias"
        }
        VariantArg::NoLatency => {
            c.gps.latency_s = Some(0.0);
            "no-latency"
        }
        VariantArg::LatencySpeed => {
            c.gps.latency_from_speed = true;
            "latency-speed"
        }
        VariantArg::NoGating => {
            c.gps.gate_nis_per_dof = f64::MAX;
            "no-gating"
        }
        VariantArg::NoSensorBias => {
            c.states.gyro_bias = false;
            c.states.ay_bias = false;
            c.states.wheel_scale = false;
            "no-sensor-bias"
        }
    };
    Variant {
        name: name.into(),
        config: c,
    }
}

/// Checks the options and builds the library's settings.
pub fn settings(a: &EvalArgs) -> anyhow::Result<EvalSettings> {
    let base = match &a.config {
        Some(p) => Config::from_file(p).context("reading --config")?,
        None => Config::default(),
    };
    let scenarios = if a.scenario.is_empty() {
        vec![Scenario::StraightUturn, Scenario::Slalom, Scenario::Circle]
    } else {
        a.scenario
            .iter()
            .map(|s| match s {
                ScenarioArg::StraightUturn => Scenario::StraightUturn,
                ScenarioArg::Slalom => Scenario::Slalom,
                ScenarioArg::Circle => Scenario::Circle,
            })
            .collect()
    };
    let mut real = Vec::new();
    let mut specs = a.real.clone();
    if specs.is_empty() && !a.no_real {
        let d = PathBuf::from("sample-logs/comma2k19-rav4");
        if d.is_dir() {
            specs.push(format!("{}:rav4", d.display()));
        }
    }
    if a.no_real {
        specs.clear();
    }
    for spec in specs {
        let mut parts = spec.splitn(3, ':');
        let dir = PathBuf::from(parts.next().unwrap_or_default());
        let vehicle = Vehicle::by_name_or_file(parts.next().unwrap_or("rcv"))?;
        let latency_s = parts
            .next()
            .map(|l| l.parse::<f64>())
            .transpose()
            .context("bad latency in --real")?;
        let log = rcv_est::io::read_log(&dir, &Default::default())
            .with_context(|| format!("reading {}", dir.display()))?;
        anyhow::ensure!(
            !log.truth.is_empty(),
            "{}: no truth.csv to score against",
            dir.display()
        );
        real.push(RealLog {
            name: dir
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| dir.display().to_string()),
            log,
            vehicle,
            latency_s,
        });
    }
    Ok(EvalSettings {
        scenarios,
        seeds: parse_seeds(&a.seeds)?,
        vehicle: Vehicle::by_name_or_file(&a.vehicle)?,
        injection: Injection {
            gps_latency_s: a.gps_latency,
            gps_outliers: a.gps_outliers,
            wheel_radius_error: a.wheel_radius_error,
            gyro_bias_rad_s: a.gyro_bias,
        },
        variants: a.variants.iter().map(|v| variant(*v, &base)).collect(),
        real_logs: real,
    })
}

fn f(v: Option<f64>, d: usize) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.d$}"),
        _ => "-".into(),
    }
}

pub fn run(args: EvalArgs, g: &GlobalArgs) -> anyhow::Result<Outcome> {
    let s = settings(&args)?;
    let bar = crate::cli::progress::bar(0, "eval", g.quiet || args.json);
    let rows = rcv_est::eval::evaluate_with_progress(&s, &|done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    });
    bar.finish_and_clear();
    if args.json {
        super::print_stdout(&format!("{}\n", serde_json::to_string_pretty(&rows)?))?;
    } else if !g.quiet {
        super::print_stdout(&table(&rows))?;
    }
    Ok(if rows.iter().any(|r| r.error.is_some()) {
        Outcome::SomeFailed
    } else {
        Outcome::Success
    })
}

/// The human-readable table: every row, then mean/worst per case and variant.
pub fn table(rows: &[EvalRow]) -> String {
    let mut out = String::new();
    out += &format!(
        "{:<16} {:>4} {:<12} {:>7} {:>7} {:>5} {:>6} {:>6} {:>7} {:>6} {:>6} {:>7} {:>8}\n",
        "case",
        "seed",
        "variant",
        "raw_m",
        "rms_m",
        "ratio",
        "vx",
        "vy",
        "r",
        "nees",
        "lat_s",
        "scale",
        "gyro_b"
    );
    for r in rows {
        if let Some(e) = &r.error {
            out += &format!(
                "{:<16} {:>4} {:<12} error: {e}\n",
                r.case,
                f(r.seed.map(|s| s as f64), 0),
                r.variant
            );
            continue;
        }
        out += &format!(
            "{:<16} {:>4} {:<12} {:>7.3} {:>7.3} {:>5.2} {:>6} {:>6} {:>7} {:>6} {:>6} {:>7} {:>8}\n",
            r.case,
            r.seed.map(|s| s.to_string()).unwrap_or_else(|| "-".into()),
            r.variant,
            r.raw_rms_m,
            r.rms_m,
            r.ratio,
            f(r.rms_vx, 3),
            f(r.rms_vy, 3),
            f(r.rms_yaw_rate, 4),
            f(r.nees_mean, 2),
            f(Some(r.latency_s), 3),
            f(r.wheel_scale, 4),
            f(r.gyro_bias_rad_s, 5),
        );
    }
    if rows.iter().any(|r| r.outliers.is_some()) {
        out += "\nGPS outliers: case seed variant outliers rejected% good-rejected% max-shift-m\n";
        for r in rows.iter().filter(|r| r.outliers.is_some()) {
            out += &format!(
                "{:<16} {:>4} {:<12} {:>5} {:>7} {:>7} {:>7}\n",
                r.case,
                r.seed.map(|s| s.to_string()).unwrap_or_else(|| "-".into()),
                r.variant,
                r.outliers.unwrap_or(0),
                f(r.outliers_rejected.map(|x| 100.0 * x), 1),
                f(r.good_rejected.map(|x| 100.0 * x), 2),
                f(r.outlier_shift_m, 3),
            );
        }
    }
    out += "\nsummary (mean / worst over seeds)\n";
    out += &format!(
        "{:<16} {:<12} {:>13} {:>13} {:>13} {:>13} {:>15} {:>13} {:>15} {:>17}\n",
        "case",
        "variant",
        "rms_m",
        "ratio",
        "vx",
        "vy",
        "yaw_rate",
        "|lat err| s",
        "|scale err|",
        "|gyro b err| rad/s"
    );
    let mut keys: Vec<(String, String)> = Vec::new();
    for r in rows {
        let k = (r.case.clone(), r.variant.clone());
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    for (case, variant) in keys {
        let sel: Vec<&EvalRow> = rows
            .iter()
            .filter(|r| r.case == case && r.variant == variant && r.error.is_none())
            .collect();
        let mm = |g: &dyn Fn(&EvalRow) -> Option<f64>, d: usize| {
            let (m, x) = mean_max(&sel, g);
            format!("{} / {}", f(Some(m), d), f(Some(x), d))
        };
        out += &format!(
            "{:<16} {:<12} {:>13} {:>13} {:>13} {:>13} {:>15} {:>13} {:>15} {:>17}\n",
            case,
            variant,
            mm(&|r| Some(r.rms_m), 3),
            mm(&|r| Some(r.ratio), 2),
            mm(&|r| r.rms_vx, 3),
            mm(&|r| r.rms_vy, 3),
            mm(&|r| r.rms_yaw_rate, 4),
            mm(&|r| r.latency_true_s.map(|t| (r.latency_s - t).abs()), 3),
            mm(
                &|r| r
                    .wheel_scale
                    .zip(r.wheel_scale_true)
                    .map(|(a, b)| (a - b).abs()),
                4
            ),
            mm(
                &|r| r
                    .gyro_bias_rad_s
                    .zip(r.gyro_bias_true_rad_s)
                    .map(|(a, b)| (a - b).abs()),
                5
            ),
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The header names all 13 values of a row (case, seed, variant, raw_m,
    /// rms_m, ratio, vx, vy, r, nees, lat_s, scale and the gyro bias).
    #[test]
    fn table_header_names_every_column() {
        let t = table(&[]);
        let header = t.lines().next().unwrap();
        assert_eq!(header.split_whitespace().count(), 13, "{header}");
        assert!(header.ends_with("gyro_b"), "{header}");
    }

    /// Each feature variant switches off exactly its feature.
    #[test]
    fn variants_switch_off_their_feature_only() {
        let base = Config::default();
        let c = variant(VariantArg::NoLatency, &base).config;
        assert_eq!(c.gps.latency_s, Some(0.0));
        assert_eq!(
            Config {
                gps: base.gps,
                ..c.clone()
            },
            base
        );
        let c = variant(VariantArg::NoGating, &base).config;
        assert!(c.gps.gate_nis_per_dof > 1e300);
        assert_eq!(
            Config {
                gps: base.gps,
                ..c.clone()
            },
            base
        );
        let c = variant(VariantArg::LatencySpeed, &base).config;
        assert!(c.gps.latency_from_speed);
        assert_eq!(
            Config {
                gps: base.gps,
                ..c.clone()
            },
            base
        );
        let c = variant(VariantArg::NoSensorBias, &base).config;
        assert!(!c.states.gyro_bias && !c.states.ay_bias && !c.states.wheel_scale);
        assert_eq!(
            Config {
                states: base.states,
                ..c.clone()
            },
            base
        );
    }

    /// With 20–50 m jumps in the fixes, the gated filter rejects them and the
    /// ungated one rejects nothing.
    #[test]
    fn no_gating_accepts_the_outliers_the_gate_rejects() {
        let base = Config::default();
        let s = EvalSettings {
            scenarios: vec![Scenario::Circle],
            seeds: vec![3],
            vehicle: Vehicle::rcv(),
            injection: Injection {
                gps_outliers: 0.03,
                ..Injection::default()
            },
            variants: vec![
                variant(VariantArg::Default, &base),
                variant(VariantArg::NoGating, &base),
            ],
            real_logs: Vec::new(),
        };
        let rows = rcv_est::eval::evaluate(&s);
        assert_eq!(rows.len(), 2);
        assert!(rows[0].outliers.unwrap_or(0) > 0);
        assert_eq!(rows[0].outliers_rejected, Some(1.0));
        assert_eq!(rows[1].rejected_fixes, 0);
        assert_eq!(rows[1].outliers_rejected, Some(0.0));
    }
}
