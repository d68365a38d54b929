//! What a `fuse` run compared with what, and when: the provenance keys of
//! `summary.json` (SPEC section 4) that let `report RUN_DIR`, run from any
//! directory, find the log and the reference again and say how the run was
//! made.
//!
//! Also the clean-up of a re-run: `fuse --force` into a folder that holds a
//! report of an earlier run removes that report, so that no `report.html`
//! describes estimates it was not made from.
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// The provenance keys of `summary.json`, flattened into its top level.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    /// The output folder, absolute.
    #[serde(default)]
    pub out_dir: String,
    /// The reference scored against, absolute (`--truth FILE`); for
    /// `--truth auto`, the log's own `truth.csv`, or the log followed by
    /// "(its /truth topic)". Absent without a reference.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truth: Option<String>,
    /// Added to the reference's stamps before scoring, s (`--truth-time-offset`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truth_time_offset_s: Option<f64>,
    /// The command line of the run, shell-quoted; absent when the run was
    /// not made from the command line.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub command: Option<String>,
    /// When the run was made: UTC, RFC 3339, whole seconds.
    #[serde(default)]
    pub date_utc: String,
    /// First and last stamp of the fused samples, s, on the log's own clock.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub log_span_s: Option<[f64; 2]>,
}

/// `path` made absolute against the working directory (not resolving
/// symbolic links), as text; `path` as given if that fails.
pub fn absolute(path: &Path) -> String {
    std::path::absolute(path)
        .unwrap_or_else(|_| path.to_path_buf())
        .display()
        .to_string()
}

/// The current process's command line, shell-quoted so that it can be
/// pasted back into a POSIX shell.
pub fn command_line() -> String {
    let args: Vec<String> = std::env::args_os()
        .map(|a| a.to_string_lossy().into_owned())
        .collect();
    shell_words::join(args)
}

/// Now, UTC, RFC 3339 to the second (`2026-12-17T22:38:08Z`).
pub fn now_rfc3339() -> String {
    humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string()
}

/// The reference of a run, for the `truth` key: `truth` (the `--truth`
/// file) made absolute, or with `auto` the log's own (`truth.csv` in the
/// log's folder, else its `/truth` topic). `None` when nothing was scored.
pub fn reference_name(
    log_path: &Path,
    truth: Option<&Path>,
    auto: bool,
    scored: bool,
) -> Option<String> {
    if !scored {
        return None;
    }
    if let Some(t) = truth {
        return Some(absolute(t));
    }
    if !auto {
        return None;
    }
    let own = if log_path.is_dir() {
        log_path.join("truth.csv")
    } else {
        log_path
            .parent()
            .map(|d| d.join("truth.csv"))
            .unwrap_or_default()
    };
    Some(if own.is_file() {
        absolute(&own)
    } else {
        format!("{} (its /truth topic)", absolute(log_path))
    })
}

/// Removes the report files of an earlier run from `out_dir`
/// (`report.html`, `report.md`, `report.json` and the figures `report`
/// draws into `figures/`), so that a re-run with `--force` leaves no report
/// of other estimates. Other files are left alone. Returns what it removed.
pub fn remove_stale_report(out_dir: &Path) -> Result<Vec<PathBuf>> {
    use crate::report::files;
    let mut paths: Vec<PathBuf> = [files::HTML, files::MARKDOWN, files::JSON]
        .iter()
        .map(|n| out_dir.join(n))
        .collect();
    let figures = out_dir.join(files::FIGURES_DIR);
    for kind in crate::plot::FigureKind::ALL {
        for format in [crate::plot::ImageFormat::Png, crate::plot::ImageFormat::Svg] {
            paths.push(figures.join(kind.file_name_as(format)));
        }
    }
    let mut removed = Vec::new();
    for p in paths {
        match std::fs::remove_file(&p) {
            Ok(()) => removed.push(p),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(Error::io(&p, e)),
        }
    }
    Ok(removed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rfc3339_shape() {
        let d = now_rfc3339();
        // YYYY-MM-DDTHH:MM:SSZ
        assert_eq!(d.len(), 20, "{d}");
        assert_eq!(&d[4..5], "-");
        assert_eq!(&d[10..11], "T");
        assert!(d.ends_with('Z'));
    }

    #[test]
    fn reference_names() {
        let dir = tempfile::tempdir().unwrap();
        let log = dir.path().join("log");
        std::fs::create_dir(&log).unwrap();
        assert_eq!(reference_name(&log, None, true, false), None);
        assert_eq!(reference_name(&log, None, false, true), None);
        let topic = reference_name(&log, None, true, true).unwrap();
        assert!(topic.ends_with("(its /truth topic)"), "{topic}");
        std::fs::write(log.join("truth.csv"), "t\n").unwrap();
        let own = reference_name(&log, None, true, true).unwrap();
        assert!(Path::new(&own).is_absolute() && own.ends_with("truth.csv"));
        let given = reference_name(&log, Some(Path::new("r.csv")), false, true).unwrap();
        assert!(Path::new(&given).is_absolute() && given.ends_with("r.csv"));
    }

    #[test]
    fn stale_report_removed_other_files_kept() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        std::fs::create_dir(d.join("figures")).unwrap();
        for f in [
            "report.html",
            "report.md",
            "figures/trajectory.png",
            "mine.txt",
        ] {
            std::fs::write(d.join(f), "x").unwrap();
        }
        let removed = remove_stale_report(d).unwrap();
        assert_eq!(removed.len(), 3);
        assert!(!d.join("report.html").exists());
        assert!(!d.join("figures/trajectory.png").exists());
        assert!(d.join("mine.txt").exists());
    }
}
