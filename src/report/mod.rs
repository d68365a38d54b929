//! Reports of a `fuse` run: one self-contained `report.html` (inline CSS,
//! figures embedded as base64 PNG data URIs, no network), `report.md`
//! (figures referenced as files) and the machine-readable `report.json`.
//!
//! [`write_report`] reads a fuse output folder (`estimates.csv`,
//! `summary.json`, `innovations.csv`), draws the figures that are missing
//! into `figures/` (see [`crate::plot`]), and writes the three files
//! atomically. The accuracy table (raw GPS against the estimate) comes from
//! `summary.json`'s `cep` and `cep_raw_gps`; when the summary has none and a
//! reference is given, it is computed here with [`crate::metrics::cep`].
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use base64::Engine as _;
use serde_json::{json, Value};

use crate::error::{Error, Result};
use crate::io::output::{check_writable, write_bytes_atomic};
use crate::metrics::cep;
use crate::plot::load::{load, PlotInputs};
use crate::plot::{plot_all, Existing, Figure, PlotConfig, PlotData};
use crate::stats::chi2_band95;

/// Names of the files of a report.
pub mod files {
    pub const HTML: &str = "report.html";
    pub const MARKDOWN: &str = "report.md";
    pub const JSON: &str = "report.json";
    /// Folder of the figures inside the run directory.
    pub const FIGURES_DIR: &str = "figures";
}

/// Options of a report.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportConfig {
    /// Reference trajectory (`--truth`); else the log's own reference, if any.
    pub truth: Option<PathBuf>,
    /// The log, for its raw GPS fixes; else `summary.json`'s `log` when that
    /// path can be read.
    pub log: Option<PathBuf>,
    /// Overwrite the report files and redraw every figure.
    pub force: bool,
    /// Figure width, px.
    pub width: u32,
    /// Figure height, px.
    pub height: u32,
    /// Figure resolution, dpi.
    pub dpi: u32,
    /// Fixed error colour range of the trajectory figure, m.
    pub error_range: Option<(f64, f64)>,
}

impl Default for ReportConfig {
    fn default() -> Self {
        ReportConfig {
            truth: None,
            log: None,
            force: false,
            width: 1280,
            height: 800,
            dpi: 96,
            error_range: None,
        }
    }
}

/// What [`write_report`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportOutput {
    pub html: PathBuf,
    pub markdown: PathBuf,
    pub json: PathBuf,
    /// The figures (drawn now or kept).
    pub figures: Vec<Figure>,
    /// Things the report could not do (an unreadable log, ...), also in report.json's `notes`.
    pub notes: Vec<String>,
}

/// Per-sensor NIS summary.
#[derive(Debug, Clone, PartialEq)]
struct NisStats {
    n: usize,
    dof: f64,
    mean: f64,
    inside_pct: f64,
    rejected: usize,
}

/// Writes `report.html`, `report.md` and `report.json` into `run_dir`, a
/// folder written by `rcv-est fuse`. Fails with a message saying to run
/// `fuse` first when `run_dir` has no `summary.json`.
pub fn write_report(run_dir: &Path, cfg: &ReportConfig) -> Result<ReportOutput> {
    let summary_path = run_dir.join("summary.json");
    if !run_dir.is_dir() {
        return Err(Error::MissingFile {
            path: run_dir.into(),
        });
    }
    if !summary_path.is_file() {
        let looks_like_log = ["imu.csv", "gps.csv", "wheels.csv"]
            .iter()
            .any(|f| run_dir.join(f).is_file());
        let what = if looks_like_log {
            "this looks like a log, not a fuse output folder"
        } else {
            "not a fuse output folder (no summary.json)"
        };
        return Err(Error::BadLog {
            path: run_dir.into(),
            message: format!(
                "{what}: run `rcv-est fuse LOG -o DIR` first, then `rcv-est report DIR`"
            ),
        });
    }
    let out = |n: &str| run_dir.join(n);
    for n in [files::HTML, files::MARKDOWN, files::JSON] {
        check_writable(&out(n), cfg.force)?;
    }
    let text = std::fs::read_to_string(&summary_path).map_err(|e| Error::io(&summary_path, e))?;
    let summary: Value = serde_json::from_str(&text).map_err(|e| Error::BadRow {
        path: summary_path.clone(),
        line: e.line() as u64,
        message: format!("column {}: {e}", e.column()),
    })?;

    let mut notes = Vec::new();
    let data = load_data(run_dir, &summary, cfg, &mut notes)?;

    let plot_cfg = PlotConfig {
        out_dir: out(files::FIGURES_DIR),
        existing: if cfg.force {
            Existing::Overwrite
        } else {
            Existing::Keep
        },
        width: cfg.width,
        height: cfg.height,
        dpi: cfg.dpi,
        error_range: cfg.error_range,
    };
    let figures = plot_all(&data, &plot_cfg)?;

    // Accuracy: from the summary, else computed now.
    let mut acc_est = summary.get("cep").filter(|v| v.is_object()).cloned();
    let mut acc_gps = summary
        .get("cep_raw_gps")
        .filter(|v| v.is_object())
        .cloned();
    if acc_est.is_none() && !data.truth.is_empty() {
        match cep::evaluate(
            &cep::TrackPoint::from_estimates(&data.est, None),
            &data.truth,
            &cep::CepOptions::default(),
        ) {
            Ok(ev) => acc_est = serde_json::to_value(ev.accuracy).ok(),
            Err(e) => notes.push(format!("accuracy of the estimate not computed: {e}")),
        }
        if acc_gps.is_none() && !data.gps.is_empty() {
            // Epochs inside GPS outages are left out (the fixes are not
            // interpolated across gaps longer than 3 median intervals).
            let times: Vec<f64> = data.gps.iter().map(|g| g.t).collect();
            let opts = cep::CepOptions {
                max_gap_s: crate::plot::scale::median_interval(&times).map(|m| 3.0 * m),
                ..cep::CepOptions::default()
            };
            if let Ok(ev) = cep::evaluate(&cep::TrackPoint::from_gps(&data.gps), &data.truth, &opts)
            {
                acc_gps = serde_json::to_value(ev.accuracy).ok();
            }
        }
    }
    let nis = nis_stats(&data);

    let ctx = Context {
        run_dir,
        summary: &summary,
        acc_est: acc_est.as_ref(),
        acc_gps: acc_gps.as_ref(),
        nis: &nis,
        figures: &figures,
        notes: &notes,
    };
    let report_json = ctx.json();
    let md = ctx.markdown();
    let html = ctx.html()?;
    let json_text = serde_json::to_string_pretty(&report_json)
        .map_err(|e| Error::Other(format!("report.json: {e}")))?;
    write_bytes_atomic(
        &out(files::JSON),
        cfg.force,
        format!("{json_text}\n").as_bytes(),
    )?;
    write_bytes_atomic(&out(files::MARKDOWN), cfg.force, md.as_bytes())?;
    write_bytes_atomic(&out(files::HTML), cfg.force, html.as_bytes())?;
    Ok(ReportOutput {
        html: out(files::HTML),
        markdown: out(files::MARKDOWN),
        json: out(files::JSON),
        figures,
        notes,
    })
}

/// Reads the run's estimate, innovations, reference and GPS. A log that
/// cannot be read only costs the GPS dots (noted); a bad estimate or
/// reference is an error.
fn load_data(
    run_dir: &Path,
    summary: &Value,
    cfg: &ReportConfig,
    notes: &mut Vec<String>,
) -> Result<PlotData> {
    let est = run_dir.join("estimates.csv");
    let truth = cfg.truth.clone().or_else(|| {
        let t = run_dir.join("truth.csv");
        t.is_file().then_some(t)
    });
    let mut data = load(&PlotInputs {
        est: est.clone(),
        truth: truth.clone(),
        log: None,
    })?;
    let log_path = cfg.log.clone().or_else(|| {
        summary
            .get("log")
            .and_then(Value::as_str)
            .map(PathBuf::from)
            .filter(|p| p.exists())
    });
    match &log_path {
        Some(p) => match load(&PlotInputs {
            est,
            truth: None,
            log: Some(p.clone()),
        }) {
            Ok(with_log) => {
                data.gps = with_log.gps;
                if data.truth.is_empty() {
                    data.truth = with_log.truth;
                }
            }
            Err(e) => notes.push(format!("log not read, figures without raw GPS: {e}")),
        },
        None => notes.push(
            "the log was not found (summary.json's `log` is not a readable path): figures without raw GPS"
                .into(),
        ),
    }
    if data.truth.is_empty() {
        notes.push("no reference: accuracy and error figures left out".into());
    }
    if let Some(name) = run_dir.file_name() {
        data.name = name.to_string_lossy().into_owned();
    }
    Ok(data)
}

fn nis_stats(data: &PlotData) -> BTreeMap<String, NisStats> {
    let mut by: BTreeMap<String, Vec<&crate::plot::Innovation>> = BTreeMap::new();
    for i in data.innovations.iter().filter(|i| i.nis.is_finite()) {
        by.entry(i.sensor.clone()).or_default().push(i);
    }
    by.into_iter()
        .map(|(k, v)| {
            let n = v.len();
            // The most common dof.
            let mut counts: BTreeMap<i64, usize> = BTreeMap::new();
            for i in &v {
                *counts.entry(i.dof.round() as i64).or_default() += 1;
            }
            let dof = counts
                .iter()
                .max_by_key(|(_, c)| **c)
                .map(|(d, _)| *d as f64)
                .unwrap_or(0.0);
            let inside = v
                .iter()
                .filter(|i| {
                    let (a, b) = chi2_band95(i.dof);
                    i.nis >= a && i.nis <= b
                })
                .count();
            let stats = NisStats {
                n,
                dof,
                mean: v.iter().map(|i| i.nis).sum::<f64>() / n.max(1) as f64,
                inside_pct: 100.0 * inside as f64 / n.max(1) as f64,
                rejected: v.iter().filter(|i| !i.accepted).count(),
            };
            (k, stats)
        })
        .collect()
}

/// The rows of the accuracy table: (label, key in the SPEC section 5 object, unit).
const ACCURACY_ROWS: [(&str, &str, &str); 14] = [
    ("epochs", "n", ""),
    ("CEP50", "cep50_m", "m"),
    ("CEP95", "cep95_m", "m"),
    ("CEP (eq. 2.37)", "cep_m", "m"),
    ("DRMS", "rms_m", "m"),
    ("2DRMS", "drms2_m", "m"),
    ("max", "max_m", "m"),
    ("σx", "sigma_x_m", "m"),
    ("σy", "sigma_y_m", "m"),
    ("bias x", "mean_x_m", "m"),
    ("bias y", "mean_y_m", "m"),
    ("along-track RMS", "along_rms_m", "m"),
    ("cross-track RMS", "cross_rms_m", "m"),
    ("mean NEES", "nees_mean", ""),
];

struct Context<'a> {
    run_dir: &'a Path,
    summary: &'a Value,
    acc_est: Option<&'a Value>,
    acc_gps: Option<&'a Value>,
    nis: &'a BTreeMap<String, NisStats>,
    figures: &'a [Figure],
    notes: &'a [String],
}

fn fmt_num(v: Option<&Value>) -> String {
    match v {
        Some(Value::Number(n)) => match (n.as_u64(), n.as_f64()) {
            (Some(u), _) => u.to_string(),
            (_, Some(f)) if f.abs() >= 1000.0 => format!("{f:.1}"),
            (_, Some(f)) => format!("{f:.3}"),
            _ => n.to_string(),
        },
        Some(Value::Null) | None => "–".into(),
        Some(other) => other.to_string(),
    }
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn md_esc(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

impl Context<'_> {
    fn s(&self, key: &str) -> Option<&Value> {
        self.summary.get(key)
    }
    fn str_of(&self, key: &str) -> String {
        match self.s(key) {
            Some(Value::String(s)) => s.clone(),
            Some(Value::Null) | None => "–".into(),
            Some(v) => v.to_string(),
        }
    }
    fn warnings(&self) -> Vec<String> {
        self.s("warnings")
            .and_then(Value::as_array)
            .map(|a| {
                a.iter()
                    .map(|w| {
                        w.as_str()
                            .map(str::to_string)
                            .unwrap_or_else(|| w.to_string())
                    })
                    .collect()
            })
            .unwrap_or_default()
    }
    fn fig_rel(f: &Figure) -> String {
        format!("{}/{}", files::FIGURES_DIR, f.kind.file_name())
    }

    /// Key–value rows of "what was run".
    fn run_rows(&self) -> Vec<(String, String)> {
        let mut rows = vec![
            ("log".to_string(), self.str_of("log")),
            ("vehicle".into(), self.str_of("vehicle")),
            ("filter".into(), self.str_of("filter")),
            ("config".into(), self.str_of("config")),
            (
                "duration".into(),
                format!("{} s", fmt_num(self.s("duration_s"))),
            ),
            (
                "runtime".into(),
                format!("{} s", fmt_num(self.s("runtime_s"))),
            ),
            (
                "rejected GPS fixes".into(),
                fmt_num(self.s("rejected_fixes")),
            ),
            (
                "GPS latency applied".into(),
                format!("{} s", fmt_num(self.s("gps_latency_applied_s"))),
            ),
            ("rcv-est version (fuse)".into(), self.str_of("version")),
            (
                "rcv-est version (report)".into(),
                env!("CARGO_PKG_VERSION").into(),
            ),
        ];
        if let Some(Value::Object(m)) = self.s("estimated") {
            for (k, v) in m {
                rows.push((format!("estimated {k}"), fmt_num(Some(v))));
            }
        }
        if let Some(Value::Object(m)) = self.s("samples") {
            let rates = self.s("rates_hz");
            let list: Vec<String> = m
                .iter()
                .map(|(k, v)| {
                    let hz = rates.and_then(|r| r.get(k));
                    format!("{k} {} ({} Hz)", fmt_num(Some(v)), fmt_num(hz))
                })
                .collect();
            rows.push(("samples".into(), list.join(", ")));
        }
        rows
    }

    fn json(&self) -> Value {
        let nis: serde_json::Map<String, Value> = self
            .nis
            .iter()
            .map(|(k, s)| {
                (
                    k.clone(),
                    json!({"n": s.n, "dof": s.dof, "mean": s.mean,
                           "inside_95_pct": s.inside_pct, "rejected": s.rejected}),
                )
            })
            .collect();
        json!({
            "report_version": env!("CARGO_PKG_VERSION"),
            "run_dir": self.run_dir.display().to_string(),
            "run": {
                "log": self.s("log"),
                "vehicle": self.s("vehicle"),
                "filter": self.s("filter"),
                "config": self.s("config"),
                "version": self.s("version"),
                "duration_s": self.s("duration_s"),
                "runtime_s": self.s("runtime_s"),
                "samples": self.s("samples"),
                "rates_hz": self.s("rates_hz"),
            },
            "accuracy": {"raw_gps": self.acc_gps, "estimate": self.acc_est},
            "estimated": self.s("estimated"),
            "gps_latency_applied_s": self.s("gps_latency_applied_s"),
            "warnings": self.warnings(),
            "rejected_fixes": self.s("rejected_fixes"),
            "rejected_fix_times_s": self.s("rejected_fix_times_s"),
            "nis": nis,
            "figures": self.figures.iter().map(|f| json!({
                "file": Self::fig_rel(f), "caption": f.kind.caption()})).collect::<Vec<_>>(),
            "notes": self.notes,
        })
    }

    fn title(&self) -> String {
        let name = self
            .run_dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| self.run_dir.display().to_string());
        format!("rcv-est report: {name}")
    }

    fn markdown(&self) -> String {
        let mut m = String::new();
        let _ = writeln!(m, "# {}\n", md_esc(&self.title()));
        let _ = writeln!(m, "## Run\n\n| | |\n|---|---|");
        for (k, v) in self.run_rows() {
            let _ = writeln!(m, "| {} | {} |", md_esc(&k), md_esc(&v));
        }
        if self.acc_est.is_some() || self.acc_gps.is_some() {
            let _ = writeln!(m, "\n## Accuracy against the reference\n");
            let _ = writeln!(m, "| metric | raw GPS | estimate |\n|---|---:|---:|");
            for (label, key, unit) in ACCURACY_ROWS {
                let u = if unit.is_empty() {
                    String::new()
                } else {
                    format!(" ({unit})")
                };
                let _ = writeln!(
                    m,
                    "| {label}{u} | {} | {} |",
                    fmt_num(self.acc_gps.and_then(|a| a.get(key))),
                    fmt_num(self.acc_est.and_then(|a| a.get(key)))
                );
            }
        }
        if !self.nis.is_empty() {
            let _ = writeln!(m, "\n## Filter consistency (NIS)\n");
            let _ = writeln!(
                m,
                "| sensor | updates | dof | mean NIS | inside χ² 95 % band | rejected |\n|---|---:|---:|---:|---:|---:|"
            );
            for (k, s) in self.nis {
                let _ = writeln!(
                    m,
                    "| {} | {} | {} | {:.2} | {:.1} % | {} |",
                    md_esc(k),
                    s.n,
                    s.dof,
                    s.mean,
                    s.inside_pct,
                    s.rejected
                );
            }
        }
        let warnings = self.warnings();
        let _ = writeln!(m, "\n## Warnings\n");
        if warnings.is_empty() && self.notes.is_empty() {
            let _ = writeln!(m, "None.");
        }
        for w in warnings.iter().chain(self.notes) {
            let _ = writeln!(m, "- {}", md_esc(w));
        }
        let _ = writeln!(m, "\n## Figures\n");
        for f in self.figures {
            let _ = writeln!(m, "![{}]({})\n", md_esc(f.kind.caption()), Self::fig_rel(f));
            let _ = writeln!(m, "*{}*\n", md_esc(f.kind.caption()));
        }
        m
    }

    fn html(&self) -> Result<String> {
        let mut h = String::new();
        let title = esc(&self.title());
        let _ = write!(
            h,
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>{title}</title>\n<style>\n{CSS}</style>\n</head>\n<body>\n<h1>{title}</h1>\n"
        );
        let _ = writeln!(h, "<h2>Run</h2>\n<table class=\"kv\">");
        for (k, v) in self.run_rows() {
            let _ = writeln!(h, "<tr><th>{}</th><td>{}</td></tr>", esc(&k), esc(&v));
        }
        let _ = writeln!(h, "</table>");
        if self.acc_est.is_some() || self.acc_gps.is_some() {
            let _ = writeln!(
                h,
                "<h2>Accuracy against the reference</h2>\n<table class=\"num\">\n<tr><th>metric</th><th>raw GPS</th><th>estimate</th></tr>"
            );
            for (label, key, unit) in ACCURACY_ROWS {
                let u = if unit.is_empty() {
                    String::new()
                } else {
                    format!(" ({unit})")
                };
                let _ = writeln!(
                    h,
                    "<tr><th>{}{}</th><td>{}</td><td>{}</td></tr>",
                    esc(label),
                    esc(&u),
                    esc(&fmt_num(self.acc_gps.and_then(|a| a.get(key)))),
                    esc(&fmt_num(self.acc_est.and_then(|a| a.get(key))))
                );
            }
            let _ = writeln!(h, "</table>");
        }
        if !self.nis.is_empty() {
            let _ = writeln!(
                h,
                "<h2>Filter consistency (NIS)</h2>\n<table class=\"num\">\n<tr><th>sensor</th><th>updates</th><th>dof</th><th>mean NIS</th><th>inside χ² 95 % band</th><th>rejected</th></tr>"
            );
            for (k, s) in self.nis {
                let _ = writeln!(
                    h,
                    "<tr><th>{}</th><td>{}</td><td>{}</td><td>{:.2}</td><td>{:.1} %</td><td>{}</td></tr>",
                    esc(k),
                    s.n,
                    s.dof,
                    s.mean,
                    s.inside_pct,
                    s.rejected
                );
            }
            let _ = writeln!(h, "</table>");
        }
        let warnings = self.warnings();
        let _ = writeln!(h, "<h2>Warnings</h2>");
        if warnings.is_empty() && self.notes.is_empty() {
            let _ = writeln!(h, "<p>None.</p>");
        } else {
            let _ = writeln!(h, "<ul>");
            for w in warnings.iter().chain(self.notes) {
                let _ = writeln!(h, "<li>{}</li>", esc(w));
            }
            let _ = writeln!(h, "</ul>");
        }
        let _ = writeln!(h, "<h2>Figures</h2>");
        for f in self.figures {
            let bytes = std::fs::read(&f.path).map_err(|e| Error::io(&f.path, e))?;
            let b64 = base64::engine::general_purpose::STANDARD.encode(bytes);
            let cap = esc(f.kind.caption());
            let _ = writeln!(
                h,
                "<figure><img alt=\"{cap}\" src=\"data:image/png;base64,{b64}\"><figcaption>{cap}</figcaption></figure>"
            );
        }
        let _ = writeln!(h, "</body>\n</html>");
        Ok(h)
    }
}

const CSS: &str = "body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222;line-height:1.45}
h1{font-size:1.6em;border-bottom:2px solid #1f77b4;padding-bottom:.2em}
h2{font-size:1.25em;margin-top:1.8em}
table{border-collapse:collapse;margin:.5em 0}
th,td{border:1px solid #ddd;padding:.3em .7em;text-align:left}
table.num td{text-align:right;font-variant-numeric:tabular-nums}
table.kv th{background:#f5f5f5;font-weight:600}
table.num tr:first-child th{background:#f0f4f8}
figure{margin:1.5em 0}
img{max-width:100%;height:auto;border:1px solid #eee}
figcaption{color:#555;font-size:.95em}
";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn html_escaping() {
        assert_eq!(
            esc("<a href=\"x\">&</a>"),
            "&lt;a href=&quot;x&quot;&gt;&amp;&lt;/a&gt;"
        );
    }

    #[test]
    fn numbers_format() {
        assert_eq!(fmt_num(Some(&json!(12))), "12");
        assert_eq!(fmt_num(Some(&json!(0.12345))), "0.123");
        assert_eq!(fmt_num(Some(&Value::Null)), "–");
        assert_eq!(fmt_num(None), "–");
    }
}
