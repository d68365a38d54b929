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
use std::path::{Path, PathBuf};

use base64::Engine as _;
use serde_json::{json, Value};

use crate::error::{Error, Result};
use crate::io::output::{check_writable, write_bytes_atomic};
use crate::metrics::cep;
use crate::plot::load::{load, PlotInputs};
use crate::plot::{plot_all, Existing, Figure, ImageFormat, PlotConfig, PlotData};
use crate::stats::chi2_band95;

pub mod render;
mod view;

use view::{fmt_num, NisStats};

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
    /// Draw the figures as SVG (`--svg`): `report.html` embeds them as SVG
    /// data URIs, `report.md` links the `.svg` files.
    pub svg: bool,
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
            svg: false,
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
    let (data, reference) = load_data(run_dir, &summary, cfg, &mut notes)?;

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
        format: if cfg.svg {
            ImageFormat::Svg
        } else {
            ImageFormat::Png
        },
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
            if let Ok(ev) = cep::evaluate_raw_gps(&data.gps, &data.truth) {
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
        reference,
    };
    let report_json = ctx.json();
    let md = ctx.markdown()?;
    let html = ctx.html()?;
    let json_text = serde_json::to_string_pretty(&report_json)
        .map_err(|e| Error::Serialize(format!("report.json: {e}")))?;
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
/// reference is an error. The reference is `--truth`, else summary.json's
/// `truth` when that file is there, else `truth.csv` in the run folder, else
/// the log's own; its stamps are shifted by summary.json's
/// `truth_time_offset_s` as `fuse` shifted them. Also returns what the
/// reference was, for the report's run table.
fn load_data(
    run_dir: &Path,
    summary: &Value,
    cfg: &ReportConfig,
    notes: &mut Vec<String>,
) -> Result<(PlotData, String)> {
    let est = run_dir.join("estimates.csv");
    let named = summary.get("truth").and_then(Value::as_str);
    let truth = cfg
        .truth
        .clone()
        .or_else(|| named.map(PathBuf::from).filter(|p| p.is_file()))
        .or_else(|| {
            let t = run_dir.join("truth.csv");
            t.is_file().then_some(t)
        });
    let mut reference = truth
        .as_ref()
        .map(|t| crate::provenance::absolute(t))
        .unwrap_or_default();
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
                if data.truth.is_empty() && !with_log.truth.is_empty() {
                    data.truth = with_log.truth;
                    reference = format!("{} (the log's own)", p.display());
                }
            }
            Err(e) => notes.push(format!("log not read, figures without raw GPS: {e}")),
        },
        None => notes.push(
            "the log was not found (summary.json's `log` is not a readable path): figures without raw GPS"
                .into(),
        ),
    }
    if let Some(offset) = summary.get("truth_time_offset_s").and_then(Value::as_f64) {
        crate::pipeline::shift_reference(&mut data.truth, offset);
        reference = format!("{reference}, stamps + {offset} s");
    }
    if data.truth.is_empty() {
        match named {
            Some(n) => {
                notes.push(format!(
                    "the reference {n} (summary.json's `truth`) was not found: the accuracy table is summary.json's, the error figures are left out (give it with --truth)"
                ));
                reference = format!("{n} (not found)");
            }
            None => notes.push("no reference: accuracy and error figures left out".into()),
        }
    }
    if let Some(name) = run_dir.file_name() {
        data.name = name.to_string_lossy().into_owned();
    }
    Ok((data, reference))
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

struct Context<'a> {
    run_dir: &'a Path,
    summary: &'a Value,
    acc_est: Option<&'a Value>,
    acc_gps: Option<&'a Value>,
    nis: &'a BTreeMap<String, NisStats>,
    figures: &'a [Figure],
    notes: &'a [String],
    /// The reference the report used (or summary.json named), "" for none.
    reference: String,
}

/// One figure of a page: its caption and its source (a data URI in the
/// HTML, the relative file in the Markdown).
#[derive(serde::Serialize)]
struct FigureView {
    caption: &'static str,
    src: String,
}

/// Everything a report template shows, as text.
#[derive(serde::Serialize)]
struct View {
    title: String,
    css: &'static str,
    run: Vec<(String, String)>,
    estimated: Vec<(String, String)>,
    accuracy: Vec<[String; 3]>,
    consistency: Vec<view::Consistency>,
    consistency_note: &'static str,
    warnings: Vec<String>,
    config_toml: Option<String>,
    figures: Vec<FigureView>,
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
        let name = f
            .path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| f.kind.file_name());
        format!("{}/{name}", files::FIGURES_DIR)
    }

    /// The fused span: "a – b s (d s)" from `log_span_s`, else the duration.
    fn span(&self) -> String {
        let span = self
            .s("log_span_s")
            .and_then(Value::as_array)
            .and_then(|a| Some((a.first()?.as_f64()?, a.get(1)?.as_f64()?)));
        match span {
            Some((a, b)) => format!("{a:.3} – {b:.3} s on the log's clock ({:.3} s)", b - a),
            None => format!("{} s", fmt_num(self.s("duration_s"))),
        }
    }

    /// Key–value rows of "what was run": what was compared with what, how and when.
    fn run_rows(&self) -> Vec<(String, String)> {
        let reference = if self.reference.is_empty() {
            "none".to_string()
        } else {
            self.reference.clone()
        };
        let mut rows = vec![
            ("log".to_string(), self.str_of("log")),
            ("reference".into(), reference),
            ("log span".into(), self.span()),
            ("command".into(), self.str_of("command")),
            ("date (fuse, UTC)".into(), self.str_of("date_utc")),
            ("output folder".into(), self.str_of("out_dir")),
            ("vehicle".into(), self.str_of("vehicle")),
            ("filter".into(), self.str_of("filter")),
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
                "truth": self.s("truth"),
                "command": self.s("command"),
                "date_utc": self.s("date_utc"),
                "log_span_s": self.s("log_span_s"),
                "vehicle": self.s("vehicle"),
                "filter": self.s("filter"),
                "config": self.s("config"),
                "version": self.s("version"),
                "duration_s": self.s("duration_s"),
                "runtime_s": self.s("runtime_s"),
                "samples": self.s("samples"),
                "rates_hz": self.s("rates_hz"),
            },
            "reference": self.reference,
            "accuracy": {"raw_gps": self.acc_gps, "estimate": self.acc_est},
            "estimated": self.s("estimated"),
            "gps_latency_applied_s": self.s("gps_latency_applied_s"),
            "warnings": self.warnings(),
            "rejected_fixes": self.s("rejected_fixes"),
            "rejected_fix_times_s": self.s("rejected_fix_times_s"),
            "nis": nis,
            "consistency": view::consistency_rows(self.nis, self.acc_est),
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

    /// The view of both pages; `figure_src` gives each figure's source.
    fn view(&self, figure_src: impl Fn(&Figure) -> Result<String>) -> Result<View> {
        let has_accuracy = self.acc_est.is_some() || self.acc_gps.is_some();
        let mut warnings = self.warnings();
        warnings.extend(self.notes.iter().cloned());
        Ok(View {
            title: self.title(),
            css: CSS,
            run: self.run_rows(),
            estimated: view::estimated_rows(self.s("estimated")),
            accuracy: if has_accuracy {
                view::accuracy_rows(self.acc_gps, self.acc_est)
            } else {
                Vec::new()
            },
            consistency: view::consistency_rows(self.nis, self.acc_est),
            consistency_note: view::CONSISTENCY_NOTE,
            warnings,
            config_toml: view::config_toml(self.s("config")),
            figures: self
                .figures
                .iter()
                .map(|f| {
                    Ok(FigureView {
                        caption: f.kind.caption(),
                        src: figure_src(f)?,
                    })
                })
                .collect::<Result<_>>()?,
        })
    }

    fn markdown(&self) -> Result<String> {
        let v = self.view(|f| Ok(Self::fig_rel(f)))?;
        render::render(render::REPORT_MD, &v)
    }

    fn html(&self) -> Result<String> {
        let v = self.view(|f| {
            let bytes = std::fs::read(&f.path).map_err(|e| Error::io(&f.path, e))?;
            let b64 = base64::engine::general_purpose::STANDARD.encode(bytes);
            let svg = f
                .path
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("svg"));
            let mime = if svg { "image/svg+xml" } else { "image/png" };
            Ok(format!("data:{mime};base64,{b64}"))
        })?;
        render::render(render::REPORT_HTML, &v)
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
pre{background:#f7f7f7;padding:.6em;overflow:auto;font-size:.9em}
p.note{color:#555;font-size:.9em}
";
