//! `rcv-est tune LOG [--truth T] -o tuned.toml`: fit the noise parameters
//! of the config to a log and write a config file to keep.
//!
//! Checks the options and builds a [`TunePlan`] (the base config, vehicle
//! and read options exactly as `fuse` builds them, plus the search
//! settings of [`rcv_est::tune::TuneSettings`]); refuses an existing output
//! without `--force` before any work; reads the log and the reference; runs
//! the library's [`rcv_est::tune::tune`]; writes the tuned config atomically as
//! TOML with a comment header (how it was made, the score before and
//! after), which `fuse --config` reads as it is; prints a table (or
//! `--json`).
use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, ValueEnum};

use crate::cli::log_args::LogReadArgs;
use crate::cli::{GlobalArgs, Outcome};
use rcv_est::config::Config;
use rcv_est::io::ReadOptions;
use rcv_est::tune::{fmt_value, Objective, TuneReport, TuneSettings, PARAMS};
use rcv_est::vehicle::Vehicle;

/// What to minimise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ObjectiveArg {
    /// Negative log-likelihood of the forward filters' GPS innovations (no reference needed).
    Innovations,
    /// Position RMS against --truth.
    Truth,
}

/// Options of `rcv-est tune`.
#[derive(Debug, Args)]
pub struct TuneArgs {
    /// The log: a directory of CSV files or a .mcap file.
    pub log: PathBuf,
    /// The tuned config (TOML), for `fuse --config`.
    #[arg(short, long, value_name = "FILE", default_value = "tuned.toml")]
    pub output: PathBuf,
    #[command(flatten)]
    pub run: crate::cli::common_args::VehicleArgs,
    /// Base configuration (TOML) to start from; parameters not fitted keep its values.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// GPS latency, s (else estimated once from the log and held during the search).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub gps_latency: Option<f64>,
    /// Reference trajectory (truth CSV, NMEA, VBO): the truth objective, and the accuracy in the report.
    #[arg(long, value_name = "FILE")]
    pub truth: Option<PathBuf>,
    /// What to minimise [default: truth with --truth, else innovations].
    #[arg(long, value_enum)]
    pub objective: Option<ObjectiveArg>,
    /// Parameters to fit, comma-separated dotted config names (default: the GPS, navigation and main dynamics noises; see the README).
    #[arg(long, value_name = "NAMES", value_delimiter = ',')]
    pub params: Vec<String>,
    /// Most estimator runs of the search.
    #[arg(long, value_name = "N", default_value_t = rcv_est::tune::DEFAULT_MAX_EVALS)]
    pub max_evals: usize,
    /// Run the RTS smoothers for the truth objective (the default).
    #[arg(long, overrides_with = "no_smooth")]
    pub smooth: bool,
    /// Forward filters only for the truth objective.
    #[arg(long, overrides_with = "smooth")]
    pub no_smooth: bool,
    /// Overwrite an existing output file.
    #[arg(long)]
    pub force: bool,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Exit 3 when the log has a warning (reading, input self-checks): a gate for CI.
    #[arg(long)]
    pub strict: bool,
    #[command(flatten)]
    pub read: LogReadArgs,
}

/// Everything `tune` needs, checked, without clap.
#[derive(Debug, Clone)]
pub struct TunePlan {
    /// The log to fit to.
    pub log: PathBuf,
    /// The config file to write.
    pub output: PathBuf,
    /// Overwrite `output` when it exists.
    pub force: bool,
    /// The base config (file + command-line overrides), validated.
    pub base: Config,
    /// Where the base came from, for the header ("defaults" or the file).
    pub base_source: String,
    /// The vehicle.
    pub vehicle: Vehicle,
    /// How to read the log (and the reference).
    pub read: ReadOptions,
    /// Reference trajectory file.
    pub truth: Option<PathBuf>,
    /// The search.
    pub search: TuneSettings,
}

/// Checks the options and builds the plan.
pub fn plan(args: &TuneArgs) -> anyhow::Result<TunePlan> {
    let (vehicle, base) = args.run.load(
        args.config.as_deref(),
        args.gps_latency,
        args.smooth,
        args.no_smooth,
    )?;
    let objective = match (args.objective, &args.truth) {
        (Some(ObjectiveArg::Truth), None) => {
            anyhow::bail!("--objective truth needs --truth FILE")
        }
        (Some(ObjectiveArg::Truth), Some(_)) | (None, Some(_)) => Objective::Truth,
        (Some(ObjectiveArg::Innovations), _) | (None, None) => Objective::Innovations,
    };
    if args.max_evals == 0 {
        anyhow::bail!("--max-evals must be at least 1");
    }
    for n in &args.params {
        if rcv_est::tune::param(n).is_none() {
            let known: Vec<&str> = PARAMS.iter().map(|p| p.name).collect();
            anyhow::bail!(
                "--params: unknown parameter `{n}` (known: {})",
                known.join(", ")
            );
        }
    }
    Ok(TunePlan {
        log: args.log.clone(),
        output: args.output.clone(),
        force: args.force,
        base,
        base_source: args
            .config
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_else(|| "the defaults".into()),
        vehicle,
        read: args.read.to_read_options()?,
        truth: args.truth.clone(),
        search: TuneSettings {
            objective,
            params: args.params.clone(),
            max_evals: args.max_evals,
            ..TuneSettings::default()
        },
    })
}

pub fn run(args: TuneArgs, g: &GlobalArgs) -> anyhow::Result<Outcome> {
    let p = plan(&args)?;
    // Refuse an existing output before any work.
    rcv_est::io::output::check_writable(&p.output, p.force)
        .with_context(|| format!("writing {}", p.output.display()))?;
    let reference = match &p.truth {
        Some(t) => Some(
            rcv_est::io::reference::read_reference(t, &p.read)
                .with_context(|| format!("reading the reference {}", t.display()))?,
        ),
        None => None,
    };
    let log = rcv_est::io::read_log(&p.log, &p.read)
        .with_context(|| format!("reading the log {}", p.log.display()))?;
    // The input self-checks: a log the estimator cannot use is refused.
    let checks = rcv_est::sanity::check_inputs(&log, &p.vehicle, &p.base);
    if !checks.errors.is_empty() {
        anyhow::bail!("{}: {}", p.log.display(), checks.errors.join("; "));
    }
    let mut warnings = log.warnings.clone();
    warnings.extend(checks.warnings);
    if let Some(r) = &reference {
        warnings.extend(r.warnings.iter().cloned());
    }
    if !g.quiet {
        crate::cli::fuse::print_warnings(&warnings, None);
    }
    let start = std::time::Instant::now();
    let bar = crate::cli::progress::fraction_bar("tune", g.quiet || args.json);
    let tuned = rcv_est::tune::tune_with_progress(
        &log,
        &p.vehicle,
        &p.base,
        reference.as_ref().map(|r| r.samples.as_slice()),
        &p.search,
        &mut |f| crate::cli::progress::set_fraction(&bar, f),
    );
    bar.finish_and_clear();
    let (tuned, report) = tuned.with_context(|| format!("tuning on {}", p.log.display()))?;
    let runtime_s = start.elapsed().as_secs_f64();
    let mut made_from = vec![
        format!("log: {}", p.log.display()),
        format!("vehicle: {}", p.vehicle.name),
        format!("base config: {}", p.base_source),
    ];
    if let Some(t) = &p.truth {
        made_from.push(format!("reference: {}", t.display()));
    }
    made_from.push(format!("command: {}", command_line()));
    let text = rcv_est::tune::to_toml_with_header(&tuned, &report, &made_from);
    rcv_est::io::output::write_bytes_atomic(&p.output, p.force, text.as_bytes())
        .with_context(|| format!("writing {}", p.output.display()))?;
    if args.json {
        let v = serde_json::json!({
            "log": p.log.display().to_string(),
            "output": p.output.display().to_string(),
            "runtime_s": runtime_s,
            "report": report,
        });
        super::print_stdout(&format!("{}\n", serde_json::to_string_pretty(&v)?))?;
    } else if !g.quiet {
        super::print_stdout(&table(&report, &p, runtime_s))?;
    }
    if g.verbose > 0 {
        for k in &report.skipped {
            eprintln!("rcv-est: {} not tuned: {}", k.name, k.reason);
        }
    }
    if args.strict && !warnings.is_empty() {
        if !g.quiet {
            eprintln!("rcv-est: --strict: the log warned");
        }
        return Ok(Outcome::ThresholdFailed);
    }
    Ok(Outcome::Success)
}

/// Width of the parameter-name column of a before → after table: the
/// longest name, at least that of the header `parameter`.
pub(crate) fn name_width<'a>(names: impl Iterator<Item = &'a str>) -> usize {
    names
        .map(str::len)
        .max()
        .unwrap_or(0)
        .max("parameter".len())
}

/// This process's command line on one line (for a written file's header).
pub(crate) fn command_line() -> String {
    let command: Vec<String> = std::env::args()
        .map(|a| a.replace(['\n', '\r'], " "))
        .collect();
    command.join(" ")
}

/// The human-readable table: parameters before → after, then the scores.
fn table(r: &TuneReport, p: &TunePlan, runtime_s: f64) -> String {
    let mut s = format!(
        "{}: objective {}, {} in {:.1} s{} → {}\n",
        p.log.display(),
        r.objective.name(),
        rcv_est::log::count_text(r.evaluations as u64, "evaluation", "evaluations"),
        runtime_s,
        if r.converged {
            ""
        } else {
            " (stopped at --max-evals)"
        },
        p.output.display()
    );
    let w = name_width(r.params.iter().map(|x| x.name.as_str()));
    s += &format!(
        "  {:w$}  {:>10}    {:>10}  unit\n",
        "parameter", "before", "after"
    );
    for x in &r.params {
        s += &format!(
            "  {:w$}  {:>10} → {:>10}  {}{}\n",
            x.name,
            fmt_value(x.before),
            fmt_value(x.after),
            x.unit,
            if x.at_bound { " (at bound)" } else { "" }
        );
    }
    for k in &r.skipped {
        s += &format!("  {:w$}  not tuned: {}\n", k.name, k.reason);
    }
    s += &format!(
        "  objective, {}: {:.4} → {:.4}\n",
        r.score_name, r.score_before, r.score_after
    );
    if r.objective == Objective::Truth {
        s += &format!(
            "  innovation NLL per innovation: {:.4} → {:.4}\n",
            r.before.innovation_nll, r.after.innovation_nll
        );
    } else if let (Some(a), Some(b)) = (r.before.rms_m, r.after.rms_m) {
        s += &format!("  position RMS against the reference: {a:.4} → {b:.4} m\n");
    }
    for (sensor, a) in &r.before.nis_per_dof {
        let b = r.after.nis_per_dof.get(sensor).copied().unwrap_or(f64::NAN);
        s += &format!("  mean NIS/dof {sensor}: {a:.3} → {b:.3} (1 when consistent)\n");
    }
    if let (Some(a), Some(b)) = (r.before.nees_mean, r.after.nees_mean) {
        s += &format!("  mean position NEES: {a:.3} → {b:.3} (2 when consistent)\n");
    }
    s
}
