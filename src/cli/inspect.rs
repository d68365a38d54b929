//! `rcv-est inspect LOG`: what is in a log — streams, sample counts, rates,
//! time spans, gaps, bad rows, repeats and the reader's warnings.
//!
//! The statistics come from [`rcv_est::inspect::inspect`]; this module only
//! reads the log and prints them, as a table or (`--json`) as the JSON
//! object documented in [`rcv_est::inspect`].
use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use crate::cli::log_args::LogReadArgs;
use crate::cli::{GlobalArgs, Outcome};
use rcv_est::inspect::{inspect, LogStats};

/// Options of `rcv-est inspect`.
#[derive(Debug, Args)]
pub struct InspectArgs {
    /// A log: directory of CSV files or .mcap file.
    pub log: PathBuf,
    /// Print one JSON object (keys documented in the crate docs of `rcv_est::inspect`).
    #[arg(long)]
    pub json: bool,
    /// How many gaps to list per stream in the table (all in JSON).
    #[arg(long, value_name = "N", default_value_t = 10)]
    pub max_gaps: usize,
    #[command(flatten)]
    pub read: LogReadArgs,
}

pub fn run(args: InspectArgs, _g: &GlobalArgs) -> anyhow::Result<Outcome> {
    let opts = args.read.to_read_options()?;
    let is_mcap = args.log.is_file()
        && args
            .log
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("mcap"));
    let stats = if is_mcap {
        // Any MCAP file: its channels first; a log `fuse` cannot read is
        // described, not refused.
        let (channels, sources) = rcv_est::io::mcap::channels::channels(&args.log, &opts)
            .with_context(|| format!("cannot inspect {}", args.log.display()))?;
        let mut stats = match rcv_est::io::read_log(&args.log, &opts) {
            Ok(log) => inspect(&log),
            Err(e) => {
                let mut s = inspect(&rcv_est::log::Log {
                    source: args.log.display().to_string(),
                    ..Default::default()
                });
                s.error = Some(e.to_string());
                s
            }
        };
        stats.channels = channels;
        stats.sources = sources;
        stats
    } else {
        // A log directory: what is there, also when fuse would refuse it (a
        // required file absent, streams that do not overlap), said in its
        // warnings.
        let log = if args.log.is_dir() {
            rcv_est::io::csv::read_log_dir_partial(&args.log, &opts)
        } else {
            rcv_est::io::read_log(&args.log, &opts)
        }
        .with_context(|| format!("cannot inspect {}", args.log.display()))?;
        inspect(&log)
    };
    let text = if args.json {
        serde_json::to_string_pretty(&stats)? + "\n"
    } else {
        table(&stats, args.max_gaps)
    };
    super::print_stdout(&text)?;
    Ok(Outcome::Success)
}

fn opt(v: Option<f64>, scale: f64, decimals: usize) -> String {
    v.map_or_else(|| "-".into(), |x| format!("{:.decimals$}", x * scale))
}

/// The human-readable report.
pub fn table(s: &LogStats, max_gaps: usize) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "log:      {}", s.log);
    if let (Some(a), Some(b), Some(d)) = (s.start_s, s.end_s, s.duration_s) {
        let _ = writeln!(o, "span:     {a:.3} .. {b:.3} s ({d:.3} s)");
    }
    if let Some(u) = s.wheel_unit {
        let _ = writeln!(o, "wheels:   {u}");
    }
    if let Some(k) = s.steering {
        let k = if k == "road_wheels" {
            "road-wheel angles"
        } else {
            "steering-wheel angle"
        };
        let _ = writeln!(o, "steering: {k}");
    }
    channel_table(&mut o, s);
    if let Some(e) = &s.error {
        let _ = writeln!(o);
        let _ = writeln!(o, "fuse cannot read this log: {e}");
    }
    let _ = writeln!(o);
    let _ = writeln!(
        o,
        "{:<9} {:>8} {:>9} {:>10} {:>10} {:>10} {:>13} {:>13} {:>9} {:>5} {:>5} {:>5}",
        "stream",
        "samples",
        "rate_Hz",
        "dt_min_ms",
        "dt_med_ms",
        "dt_max_ms",
        "start_s",
        "end_s",
        "span_s",
        "gaps",
        "bad",
        "dup"
    );
    for st in &s.streams {
        let _ = writeln!(
            o,
            "{:<9} {:>8} {:>9} {:>10} {:>10} {:>10} {:>13} {:>13} {:>9.3} {:>5} {:>5} {:>5}",
            st.stream,
            st.samples,
            opt(st.rate_hz, 1.0, 2),
            opt(st.min_dt_s, 1e3, 2),
            opt(st.median_dt_s, 1e3, 2),
            opt(st.max_dt_s, 1e3, 2),
            opt(st.start_s, 1.0, 3),
            opt(st.end_s, 1.0, 3),
            st.span_s,
            st.gaps.len(),
            st.bad_rows,
            st.duplicates
        );
    }
    let _ = writeln!(o);
    let _ = writeln!(o, "fields:");
    for st in &s.streams {
        let _ = writeln!(o, "  {:<9} {}", st.stream, st.fields.join(", "));
    }
    let with_gaps: Vec<_> = s.streams.iter().filter(|st| !st.gaps.is_empty()).collect();
    if !with_gaps.is_empty() {
        let _ = writeln!(o);
        let _ = writeln!(
            o,
            "gaps (intervals > {} median intervals and {} s):",
            rcv_est::stats::GAP_PERIODS,
            rcv_est::stats::GAP_MIN_S
        );
        for st in with_gaps {
            for g in st.gaps.iter().take(max_gaps) {
                let _ = writeln!(
                    o,
                    "  {:<9} {:.3} .. {:.3} s ({:.3} s)",
                    st.stream, g.start_s, g.end_s, g.length_s
                );
            }
            if st.gaps.len() > max_gaps {
                let _ = writeln!(
                    o,
                    "  {:<9} ... and {} more",
                    st.stream,
                    st.gaps.len() - max_gaps
                );
            }
        }
    }
    if !s.warnings.is_empty() {
        let _ = writeln!(o);
        let _ = writeln!(o, "warnings:");
        for w in &s.warnings {
            let _ = writeln!(o, "  {w}");
        }
    }
    o
}

/// The MCAP channels and what `fuse` would take from them (nothing for a
/// CSV directory).
fn channel_table(o: &mut String, s: &LogStats) {
    if s.channels.is_empty() && s.sources.is_empty() {
        return;
    }
    let _ = writeln!(o);
    let _ = writeln!(o, "channels:");
    let _ = writeln!(
        o,
        "  {:<34} {:<28} {:<10} {:<5} {:>8} {:>9} {:>9}  stream",
        "topic", "schema", "schema_enc", "enc", "messages", "span_s", "rate_Hz"
    );
    for c in &s.channels {
        let _ = writeln!(
            o,
            "  {:<34} {:<28} {:<10} {:<5} {:>8} {:>9.3} {:>9}  {}",
            c.topic,
            c.schema.as_deref().unwrap_or("-"),
            c.schema_encoding.as_deref().unwrap_or("-"),
            c.message_encoding,
            c.messages,
            c.span_s,
            opt(c.rate_hz, 1.0, 2),
            c.stream.as_deref().unwrap_or("-")
        );
    }
    let _ = writeln!(o);
    let _ = writeln!(o, "fuse would take:");
    for src in &s.sources {
        let state = if src.usable {
            format!(
                "`{}` ({})",
                src.topic,
                rcv_est::log::count_text(src.messages, "message", "messages")
            )
        } else if src.required {
            "MISSING".to_string()
        } else {
            "-".to_string()
        };
        let _ = writeln!(o, "  {:<9} {state}", src.stream);
        if let Some(n) = &src.note {
            let _ = writeln!(o, "  {:<9}   {n}", "");
        }
    }
}
