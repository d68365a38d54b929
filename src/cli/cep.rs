//! `rcv-est cep`: accuracy of trajectories against a reference (SPEC section 5).
//!
//! Reads the reference ([`rcv_est::io::reference::read_reference`]) and each
//! EST ([`rcv_est::io::track::read_track`]), scores them with
//! [`rcv_est::metrics::cep::evaluate`] and prints a table (one row per EST,
//! side by side) or, with `--json`, SPEC section 5's object. With several
//! ESTs `--json` prints an array of those objects in command-line order, each
//! with a `"file"` key added (an EST that could not be scored gives
//! `{"file", "error"}`). Exit 3 when `--max-cep` / `--max-rms` is exceeded,
//! 1 when an input could not be read or scored (the others are still scored).
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use crate::cli::{GlobalArgs, Outcome};
use rcv_est::io::mapping::Mapping;
use rcv_est::io::ReadOptions;
use rcv_est::metrics::cep::by::{by_outage, by_window, Segment};
use rcv_est::metrics::cep::{evaluate, Accuracy, CepOptions};

fn non_negative(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!("expected a finite number ≥ 0, got {s:?}")),
    }
}

fn positive(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("expected a finite number > 0, got {s:?}")),
    }
}

/// How `--by` splits a track.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum By {
    /// Windows of this many seconds from the track's start.
    Seconds(f64),
    /// The outages of the GPS fixes and the stretches between them.
    Outage,
}

fn by(s: &str) -> Result<By, String> {
    if s.eq_ignore_ascii_case("outage") {
        return Ok(By::Outage);
    }
    positive(s)
        .map(By::Seconds)
        .map_err(|_| format!("expected a window length in seconds (> 0) or `outage`, got {s:?}"))
}

/// Options of `rcv-est cep`.
#[derive(Debug, Args)]
#[command(
    after_help = "Errors are taken at the reference's timestamps, the trajectory \
    linearly interpolated (no extrapolation, never across a gap longer than 3 of its median \
    sample periods), in the reference's Local frame (origin at its \
    first point, x along its initial direction of travel). EST may be an estimates.csv, a \
    log's gps.csv, a truth CSV, an NMEA or a VBO file."
)]
pub struct CepArgs {
    /// Reference trajectory: truth CSV (t, lat, lon, ...), NMEA 0183 (GGA/RMC) or VBOX .vbo.
    #[arg(long, value_name = "TRUTH")]
    pub truth: PathBuf,
    /// Trajectories to score: estimates.csv, gps.csv, or any reference format.
    #[arg(required = true, value_name = "EST")]
    pub est: Vec<PathBuf>,
    /// Print SPEC section 5's JSON object (an array of them for several ESTs).
    #[arg(long)]
    pub json: bool,
    /// Exit 3 when the CEP of eq. 2.37 (`cep_m`) exceeds M metres.
    #[arg(long, value_name = "M", value_parser = non_negative)]
    pub max_cep: Option<f64>,
    /// Exit 3 when the horizontal RMS (DRMS, `rms_m`) exceeds M metres.
    #[arg(long, value_name = "M", value_parser = non_negative)]
    pub max_rms: Option<f64>,
    /// Also report the RMS of the body longitudinal velocity error (m/s).
    #[arg(long)]
    pub vx: bool,
    /// Also report the RMS of the body lateral velocity error (m/s).
    #[arg(long)]
    pub vy: bool,
    /// Also report the RMS of the yaw-rate error (rad/s).
    #[arg(long)]
    pub yaw_rate: bool,
    /// Also report the RMS of the heading error (degrees, wrapped to ±180°).
    #[arg(long)]
    pub yaw: bool,
    /// Also report the RMS of the side-slip error β = atan2(vy, vx) (degrees),
    /// over the epochs where the reference moves faster than 3 m/s.
    #[arg(long)]
    pub beta: bool,
    /// Find the time shift of each EST (within ±--offset-range) that minimises
    /// the position RMS; report it as time_offset_s and score after the shift.
    #[arg(long)]
    pub estimate_offset: bool,
    /// Half-width of the --estimate-offset search, seconds.
    #[arg(long, value_name = "S", default_value_t = 1.0, value_parser = positive)]
    pub offset_range: f64,
    /// Skip reference epochs that fall in a gap of the EST longer than S seconds
    /// (default: 3 × the EST's median sample period).
    #[arg(long, value_name = "S", value_parser = positive)]
    pub max_gap: Option<f64>,
    /// Seconds added to the reference's time stamps (a reference on another clock,
    /// e.g. an NMEA or VBOX file in time of day).
    #[arg(long, value_name = "S", default_value_t = 0.0, allow_negative_numbers = true,
          value_parser = crate::cli::fuse::finite)]
    pub truth_time_offset: f64,
    /// Column mapping file (TOML) for the reference and GPS CSVs.
    #[arg(long, value_name = "FILE")]
    pub mapping: Option<PathBuf>,
    /// Also give the statistics per part of each EST: `--by N`, per window
    /// of N seconds from its start; `--by outage`, per outage of the GPS
    /// fixes and per stretch of fixes between (a table per EST; a
    /// `segments` array in --json).
    #[arg(long, value_name = "N|outage", value_parser = by)]
    pub by: Option<By>,
    /// The GPS fixes whose outages `--by outage` uses: a gps.csv, NMEA or VBO
    /// file, or a log (directory or .mcap). Default: the EST itself when it
    /// is a GPS or reference file; for an estimates.csv, the log named by
    /// the summary.json beside it.
    #[arg(long, value_name = "FILE", requires = "by")]
    pub gps: Option<PathBuf>,
    /// Refuse an NMEA or VBO file at its first bad or checksum-less GGA/RMC
    /// sentence or bad VBO row (by default it is skipped with a warning).
    #[arg(long)]
    pub strict_nmea: bool,
}

impl CepArgs {
    /// The library's options.
    pub fn to_options(&self) -> CepOptions {
        CepOptions {
            vx: self.vx,
            vy: self.vy,
            yaw_rate: self.yaw_rate,
            yaw: self.yaw,
            beta: self.beta,
            estimate_offset: self.estimate_offset,
            offset_range_s: self.offset_range,
            time_offset_s: 0.0,
            max_gap_s: self.max_gap,
        }
    }
}

/// One element of the `--json` array (several ESTs), keys in SPEC order.
#[derive(serde::Serialize)]
#[serde(untagged)]
enum JsonItem<'a> {
    Scored {
        file: &'a str,
        #[serde(flatten)]
        accuracy: &'a Accuracy,
        #[serde(skip_serializing_if = "Option::is_none")]
        segments: Option<&'a [Segment]>,
    },
    Failed {
        file: &'a str,
        error: &'a str,
    },
}

/// One EST's object of `--json` with `--by` (SPEC section 5's object and
/// its `segments`).
#[derive(serde::Serialize)]
struct WithSegments<'a> {
    #[serde(flatten)]
    accuracy: &'a Accuracy,
    segments: &'a [Segment],
}

/// The result for one EST.
struct Scored {
    file: String,
    result: Result<Accuracy, String>,
    /// Its `--by` segments.
    segments: Option<Vec<Segment>>,
}

fn fmt_opt(v: Option<f64>, decimals: usize) -> String {
    v.map_or("-".into(), |v| format!("{v:.decimals$}"))
}

/// The columns of a horizontal error's spread, in both tables' order.
const SPREAD_COLUMNS: [&str; 5] = ["CEP50 m", "CEP95 m", "RMS m", "CEP2.37 m", "max m"];

/// The side-by-side table (one row per EST).
fn table(rows: &[Scored], opts: &CepOptions) -> String {
    let mut header: Vec<&str> = vec!["EST", "n"];
    header.extend(SPREAD_COLUMNS);
    header.extend([
        "bias x m", "bias y m", "σx m", "σy m", "along m", "cross m", "NEES", "dt s",
    ]);
    if opts.vx {
        header.push("vx RMS m/s");
    }
    if opts.vy {
        header.push("vy RMS m/s");
    }
    if opts.yaw_rate {
        header.push("r RMS rad/s");
    }
    if opts.yaw {
        header.push("yaw RMS °");
    }
    if opts.beta {
        header.push("β RMS °");
    }
    let mut cells: Vec<Vec<String>> = vec![header.iter().map(|s| s.to_string()).collect()];
    for s in rows {
        let mut c = vec![s.file.clone()];
        match &s.result {
            Ok(a) => {
                c.push(a.n.to_string());
                for v in [
                    a.cep50_m,
                    a.cep95_m,
                    a.rms_m,
                    a.cep_m,
                    a.max_m,
                    a.mean_x_m,
                    a.mean_y_m,
                    a.sigma_x_m,
                    a.sigma_y_m,
                    a.along_rms_m,
                    a.cross_rms_m,
                ] {
                    c.push(format!("{v:.3}"));
                }
                c.push(fmt_opt(a.nees_mean, 2));
                c.push(format!("{:.3}", a.time_offset_s));
                for (on, v, d) in [
                    (opts.vx, a.rms_vx, 3),
                    (opts.vy, a.rms_vy, 3),
                    (opts.yaw_rate, a.rms_yaw_rate, 4),
                    (opts.yaw, a.rms_yaw_deg, 3),
                    (opts.beta, a.rms_beta_deg, 3),
                ] {
                    if on {
                        c.push(fmt_opt(v.flatten(), d));
                    }
                }
            }
            Err(_) => c.push("failed".into()),
        }
        cells.push(c);
    }
    align(&cells)
}

/// Rows of cells as columns, the first left-aligned, the others right-aligned.
fn align(cells: &[Vec<String>]) -> String {
    let ncol = cells.iter().map(Vec::len).max().unwrap_or(0);
    let width: Vec<usize> = (0..ncol)
        .map(|k| {
            cells
                .iter()
                .filter_map(|r| r.get(k))
                .map(|s| s.chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut out = String::new();
    for r in cells {
        let line: Vec<String> = r
            .iter()
            .enumerate()
            .map(|(k, s)| {
                let pad = width[k].saturating_sub(s.chars().count());
                if k == 0 {
                    format!("{s}{}", " ".repeat(pad))
                } else {
                    format!("{}{s}", " ".repeat(pad))
                }
            })
            .collect();
        out.push_str(line.join("  ").trim_end());
        out.push('\n');
    }
    out
}

/// The `--by` table of one EST: a row per segment, times in the
/// reference's seconds.
fn segments_table(file: &str, by: By, segments: &[Segment]) -> String {
    let what = match by {
        By::Seconds(n) => format!("by {n} s"),
        By::Outage => "by GPS outage".into(),
    };
    let header = ["part", "from s", "to s", "n"]
        .into_iter()
        .chain(SPREAD_COLUMNS)
        .chain(["along m", "cross m"]);
    let mut cells: Vec<Vec<String>> = vec![header.map(str::to_string).collect()];
    for g in segments {
        let kind = serde_json::to_value(g.kind)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default();
        let mut c = vec![
            kind,
            format!("{:.3}", g.t0_s),
            format!("{:.3}", g.t1_s),
            g.n.to_string(),
        ];
        for v in [
            g.cep50_m,
            g.cep95_m,
            g.rms_m,
            g.cep_m,
            g.max_m,
            g.along_rms_m,
            g.cross_rms_m,
        ] {
            c.push(fmt_opt(v, 3));
        }
        cells.push(c);
    }
    format!("\n{file} {what}:\n{}", align(&cells))
}

/// The times of the GPS fixes whose outages `--by outage` uses (see
/// `CepArgs::gps`), on the EST's clock.
fn fix_times(
    args: &CepArgs,
    est: &std::path::Path,
    track: &rcv_est::io::track::Track,
    read: &ReadOptions,
) -> anyhow::Result<Vec<f64>> {
    use rcv_est::io::track::TrackKind;
    let from_log = |log: &std::path::Path| -> anyhow::Result<Vec<f64>> {
        let log = rcv_est::io::read_log(log, read)
            .with_context(|| format!("reading the log {} for its GPS fixes", log.display()))?;
        Ok(log.gps.iter().map(|g| g.t).collect())
    };
    if let Some(gps) = &args.gps {
        if gps.is_dir()
            || gps
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
        {
            return from_log(gps);
        }
        let t = rcv_est::io::track::read_track(gps, read)
            .with_context(|| format!("reading the --gps file {}", gps.display()))?;
        return Ok(t.points.iter().map(|p| p.t).collect());
    }
    if track.kind != TrackKind::Estimates {
        return Ok(track.points.iter().map(|p| p.t).collect());
    }
    let summary = est.with_file_name("summary.json");
    let log = std::fs::read_to_string(&summary)
        .ok()
        .and_then(|s| serde_json::from_str::<serde_json::Value>(&s).ok())
        .and_then(|v| v.get("log").and_then(|l| l.as_str()).map(PathBuf::from));
    match log {
        Some(log) => from_log(&log),
        None => anyhow::bail!(
            "{}: --by outage needs the GPS fixes, and no summary.json beside this \
             estimates.csv names its log: give --gps FILE (the log's gps.csv, the log \
             directory or its .mcap)",
            est.display()
        ),
    }
}

/// A median distance to the reference above which a track is not scored,
/// m: no receiver is a kilometre off; such a track is not of the same place
/// (a log without GPS, lat/lon swapped or in radians, another drive).
const FAR_TRACK_M: f64 = 1000.0;

/// Refuses a track whose CEP50 (`cep50_m`, m) says it is not where its
/// reference is.
fn refuse_far_track(file: &str, cep50_m: f64) -> anyhow::Result<()> {
    if cep50_m > FAR_TRACK_M {
        anyhow::bail!(
            "{file}: the track is {:.1} km from its reference (CEP50): not the same place; \
             a log fused without GPS (its lat/lon are not georeferenced), lat/lon swapped \
             or in radians, or another drive's reference",
            cep50_m / 1000.0
        );
    }
    Ok(())
}

pub fn run(args: CepArgs, g: &GlobalArgs) -> anyhow::Result<Outcome> {
    let mapping = match &args.mapping {
        Some(p) => Mapping::from_file(p).with_context(|| "reading the --mapping file")?,
        None => Mapping::default(),
    };
    let read = ReadOptions {
        mapping,
        strict_nmea: args.strict_nmea,
        ..Default::default()
    };
    let opts = args.to_options();
    let reference = rcv_est::io::reference::read_reference(&args.truth, &read)
        .with_context(|| format!("reading the reference {}", args.truth.display()))?;
    if !g.quiet {
        crate::cli::fuse::print_warnings(&reference.warnings, None);
    }
    let mut reference = reference.samples;
    rcv_est::pipeline::shift_reference(&mut reference, args.truth_time_offset);
    let mut scored = Vec::new();
    let mut failed = false;
    let mut over = false;
    for est in &args.est {
        let file = est.display().to_string();
        let result = rcv_est::io::track::read_track(est, &read)
            .map_err(anyhow::Error::from)
            .and_then(|track| {
                if !g.quiet {
                    crate::cli::fuse::print_warnings(&track.warnings, None);
                }
                let ev = evaluate(&track.points, &reference, &opts)
                    .with_context(|| format!("{file}: scoring against {}", args.truth.display()))?;
                refuse_far_track(&file, ev.accuracy.cep50_m)?;
                let Some(by) = args.by else {
                    return Ok((ev, None));
                };
                // The track's span and the fixes on the reference's clock.
                let delta = ev.accuracy.time_offset_s;
                let (first, last) = (&track.points[0], &track.points[track.points.len() - 1]);
                let (start, end) = (first.t + delta, last.t + delta);
                let segments = match by {
                    By::Seconds(n) => by_window(&ev.errors, start, end, n),
                    By::Outage => {
                        let t = fix_times(&args, est, &track, &read)?;
                        let gaps: Vec<(f64, f64)> = rcv_est::stats::gaps(&t)
                            .into_iter()
                            .map(|(a, len)| (a + delta, len))
                            .collect();
                        by_outage(&ev.errors, start, end, &gaps)
                    }
                };
                Ok((ev, Some(segments)))
            });
        let mut segments = None;
        let result = match result {
            Ok((ev, segs)) => {
                segments = segs;
                let a = ev.accuracy;
                if g.verbose > 0 {
                    eprintln!(
                        "rcv-est: {file}: {} epochs, reference frame x-axis at {:.2}° from east",
                        a.n,
                        ev.frame.heading0().to_degrees()
                    );
                }
                for (on, name, v) in [
                    (opts.vx, "vx", a.rms_vx),
                    (opts.vy, "vy", a.rms_vy),
                    (opts.yaw_rate, "yaw rate", a.rms_yaw_rate),
                    (opts.yaw, "yaw (heading)", a.rms_yaw_deg),
                    (
                        opts.beta,
                        "vx and vy above 3 m/s (side-slip)",
                        a.rms_beta_deg,
                    ),
                ] {
                    if on && v.flatten().is_none() && !g.quiet {
                        eprintln!(
                            "rcv-est: warning: {file}: no epoch where both the EST and the reference have {name}"
                        );
                    }
                }
                for (limit, name, v) in [
                    (args.max_cep, "CEP (eq. 2.37)", a.cep_m),
                    (args.max_rms, "RMS", a.rms_m),
                ] {
                    if let Some(m) = limit {
                        if v > m {
                            over = true;
                            eprintln!("rcv-est: {file}: {name} {v:.3} m exceeds {m} m");
                        }
                    }
                }
                Ok(a)
            }
            Err(e) => {
                failed = true;
                eprintln!("rcv-est: error: {e:#}");
                Err(format!("{e:#}"))
            }
        };
        scored.push(Scored {
            file,
            result,
            segments,
        });
    }
    // A lone EST that failed prints only its error.
    let single_failed = scored.len() == 1 && failed;
    if args.json && !single_failed {
        let text = if scored.len() == 1 {
            match (&scored[0].result, &scored[0].segments) {
                (Ok(a), Some(segments)) => serde_json::to_string_pretty(&WithSegments {
                    accuracy: a,
                    segments,
                })?,
                (Ok(a), None) => serde_json::to_string_pretty(a)?,
                (Err(_), _) => String::new(),
            }
        } else {
            let items: Vec<JsonItem> = scored
                .iter()
                .map(|s| match &s.result {
                    Ok(a) => JsonItem::Scored {
                        file: &s.file,
                        accuracy: a,
                        segments: s.segments.as_deref(),
                    },
                    Err(e) => JsonItem::Failed {
                        file: &s.file,
                        error: e,
                    },
                })
                .collect();
            serde_json::to_string_pretty(&items)?
        };
        super::print_stdout(&format!("{text}\n"))?;
    } else if !g.quiet && !single_failed {
        super::print_stdout(&table(&scored, &opts))?;
        if let Some(by) = args.by {
            for s in &scored {
                if let Some(segments) = &s.segments {
                    super::print_stdout(&segments_table(&s.file, by, segments))?;
                }
            }
        }
    }
    Ok(if failed {
        Outcome::SomeFailed
    } else if over {
        Outcome::ThresholdFailed
    } else {
        Outcome::Success
    })
}
