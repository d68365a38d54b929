//! `rcv-est summarize DIR... [-o FILE] [--format csv|json] [--html FILE]`:
//! merge the `summary.json` files of `fuse` output folders into one fleet
//! table (one row per log).
//!
//! Each DIR is a fuse output folder (it holds `summary.json`) or a parent of
//! such folders, searched one level deep (what `fuse a b c -o out/` and
//! one-log-per-task fleet runs leave behind). Finding and reading the files
//! happens here; the table itself is [`rcv_est::fleet`]. Rows are sorted by log
//! path, so the same folders always give the same bytes.
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::{Args, ValueEnum};

use crate::cli::{GlobalArgs, Outcome};
use rcv_est::fleet::{row_from_json, sort_rows, to_csv, to_html, to_json, FleetRow};
use rcv_est::io::output::write_bytes_atomic;
use rcv_est::pipeline::files::SUMMARY_JSON;

/// Table format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TableFormat {
    /// Comma-separated, a header line then one line per log.
    Csv,
    /// `{"totals": {..}, "rows": [..]}`.
    Json,
}

/// Options of `rcv-est summarize`.
#[derive(Debug, Args)]
pub struct SummarizeArgs {
    /// fuse output folders, or folders holding them (searched one level deep).
    #[arg(required = true, value_name = "DIR")]
    pub dirs: Vec<PathBuf>,
    /// Write the table to FILE instead of stdout.
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Table format.
    #[arg(long, value_enum, default_value = "csv")]
    pub format: TableFormat,
    /// Also write the table as a self-contained HTML page.
    #[arg(long, value_name = "FILE")]
    pub html: Option<PathBuf>,
    /// Overwrite existing output files.
    #[arg(long)]
    pub force: bool,
}

/// The summary files under one DIR argument: DIR/summary.json, else
/// DIR/*/summary.json (sorted).
fn find(dir: &Path) -> anyhow::Result<Vec<(PathBuf, PathBuf)>> {
    let own = dir.join(SUMMARY_JSON);
    if own.is_file() {
        return Ok(vec![(dir.to_path_buf(), own)]);
    }
    let entries =
        std::fs::read_dir(dir).with_context(|| format!("cannot read {}", dir.display()))?;
    let mut found = Vec::new();
    for e in entries {
        let e = e.with_context(|| format!("cannot read {}", dir.display()))?;
        let sub = e.path();
        let file = sub.join(SUMMARY_JSON);
        if sub.is_dir() && file.is_file() {
            found.push((sub, file));
        }
    }
    found.sort();
    if found.is_empty() {
        anyhow::bail!(
            "{}: no {SUMMARY_JSON} in it or in its sub-folders (is it a `rcv-est fuse` output folder?)",
            dir.display()
        );
    }
    Ok(found)
}

/// Reads the rows of all DIR arguments, sorted; a folder found twice counts once.
pub fn collect(dirs: &[PathBuf]) -> anyhow::Result<Vec<FleetRow>> {
    let mut files = Vec::new();
    for d in dirs {
        files.extend(find(d)?);
    }
    files.sort();
    files.dedup();
    let mut rows = Vec::with_capacity(files.len());
    for (dir, file) in &files {
        let text = std::fs::read_to_string(file)
            .with_context(|| format!("cannot read {}", file.display()))?;
        rows.push(row_from_json(file, dir, &text)?);
    }
    sort_rows(&mut rows);
    Ok(rows)
}

pub fn run(args: SummarizeArgs, g: &GlobalArgs) -> anyhow::Result<Outcome> {
    for p in args.output.iter().chain(args.html.iter()) {
        rcv_est::io::output::check_writable(p, args.force)?;
    }
    let rows = collect(&args.dirs)?;
    let table = match args.format {
        TableFormat::Csv => to_csv(&rows)?,
        TableFormat::Json => to_json(&rows)?,
    };
    match &args.output {
        Some(p) => {
            write_bytes_atomic(p, args.force, table.as_bytes())?;
            if !g.quiet {
                eprintln!(
                    "{} → {}",
                    rcv_est::log::count_text(rows.len() as u64, "log", "logs"),
                    p.display()
                );
            }
        }
        None => super::print_stdout(&table)?,
    }
    if let Some(p) = &args.html {
        write_bytes_atomic(
            p,
            args.force,
            to_html(&rows, "rcv-est fleet summary")?.as_bytes(),
        )?;
        if !g.quiet {
            eprintln!("HTML table → {}", p.display());
        }
    }
    Ok(Outcome::Success)
}
