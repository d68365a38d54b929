//! What the report pages show, as text: the rows of each section, built
//! from `summary.json`, the accuracy objects and the NIS statistics, and
//! handed to the templates ([`super::render`]). Number formats live here.
use std::collections::BTreeMap;

use serde::Serialize;
use serde_json::Value;

use crate::stats::chi2_band95;

/// Per-sensor NIS summary of `innovations.csv`.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct NisStats {
    pub n: usize,
    pub dof: f64,
    pub mean: f64,
    pub inside_pct: f64,
    pub rejected: usize,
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

/// The state errors, shown when an accuracy object has them (the
/// reference carries the state: `fuse --truth` scores whatever it has).
const STATE_ROWS: [(&str, &str, &str); 5] = [
    ("vx RMS", "rms_vx", "m/s"),
    ("vy RMS", "rms_vy", "m/s"),
    ("yaw-rate RMS", "rms_yaw_rate", "rad/s"),
    ("heading RMS", "rms_yaw_deg", "°"),
    ("side-slip RMS (above 3 m/s)", "rms_beta_deg", "°"),
];

/// Readable names of the `estimated` keys of `summary.json`.
const ESTIMATED_NAMES: [(&str, &str); 5] = [
    ("gps_latency_s", "GPS latency"),
    ("gps_speed_latency_s", "GPS speed-over-ground latency"),
    ("wheel_scale", "wheel scale (effective / nominal radius)"),
    ("gyro_bias_rad_s", "gyro bias"),
    ("ay_bias_m_s2", "lateral accelerometer bias"),
];

/// Unit suffixes of the `estimated` keys, longest first, with their units.
const UNIT_SUFFIXES: [(&str, &str); 3] = [("_rad_s", "rad/s"), ("_m_s2", "m/s²"), ("_s", "s")];

/// A number from a JSON value for the tables: integers as they are, else
/// three decimals (one from 1000 up); "–" for null or absent.
pub(super) fn fmt_num(v: Option<&Value>) -> String {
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

/// `x` to three significant figures: fixed notation from 1e-4 to below
/// 1e6 (0.000500, 12.3, 1230), scientific outside (1.23e-5); "–" when not finite.
pub fn sig3(x: f64) -> String {
    if !x.is_finite() {
        return "–".into();
    }
    if x == 0.0 {
        return "0".into();
    }
    let mag = |v: f64| v.abs().log10().floor() as i32;
    // Round first: 9.996 is 10.0, whose magnitude is one more.
    let scale = 10f64.powi(2 - mag(x));
    let r = (x * scale).round() / scale;
    let m = mag(r);
    if !(-4..6).contains(&m) {
        return format!("{r:.2e}");
    }
    let decimals = (2 - m).max(0) as usize;
    format!("{r:.decimals$}")
}

/// The unit of an `estimated` key from its suffix ("" for a ratio) and the
/// key of its standard error (the unit suffix preceded by `_sd`).
fn unit_and_sd_key(key: &str) -> (&'static str, String) {
    for (suffix, unit) in UNIT_SUFFIXES {
        if let Some(stem) = key.strip_suffix(suffix) {
            return (unit, format!("{stem}_sd{suffix}"));
        }
    }
    ("", format!("{key}_sd"))
}

/// The rows of the estimated values: (name, "value ± σ unit"), the σ where
/// the run estimated one; "not estimated" for a null value.
pub(super) fn estimated_rows(estimated: Option<&Value>) -> Vec<(String, String)> {
    let Some(Value::Object(m)) = estimated else {
        return Vec::new();
    };
    let is_sd = |k: &str| m.keys().any(|base| unit_and_sd_key(base).1 == k);
    m.iter()
        .filter(|(k, _)| !is_sd(k))
        .map(|(k, v)| {
            let name = ESTIMATED_NAMES
                .iter()
                .find(|(key, _)| key == k)
                .map_or(k.as_str(), |(_, n)| n);
            let (unit, sd_key) = unit_and_sd_key(k);
            let text = match v.as_f64() {
                None => "not estimated".to_string(),
                Some(x) => {
                    let sd = m.get(&sd_key).and_then(Value::as_f64);
                    let value = match sd {
                        Some(s) => format!("{} ± {}", sig3(x), sig3(s)),
                        None => sig3(x),
                    };
                    format!("{value} {unit}").trim_end().to_string()
                }
            };
            (name.to_string(), text)
        })
        .collect()
}

/// The accuracy table: (metric with unit, raw GPS, estimate). The state
/// errors appear when either column has them.
pub(super) fn accuracy_rows(gps: Option<&Value>, est: Option<&Value>) -> Vec<[String; 3]> {
    let has = |key: &str| [gps, est].iter().flatten().any(|a| a.get(key).is_some());
    ACCURACY_ROWS
        .iter()
        .chain(STATE_ROWS.iter().filter(|(_, key, _)| has(key)))
        .map(|(label, key, unit)| {
            let label = if unit.is_empty() {
                label.to_string()
            } else {
                format!("{label} ({unit})")
            };
            [
                label,
                fmt_num(gps.and_then(|a| a.get(*key))),
                fmt_num(est.and_then(|a| a.get(*key))),
            ]
        })
        .collect()
}

/// The 95 % band of the mean of `n` independent χ²(`dof`) values:
/// the χ²(n·dof) quantiles 0.025 and 0.975 over n.
pub fn mean_band95(n: usize, dof: f64) -> Option<(f64, f64)> {
    if n == 0 || dof.is_nan() || dof <= 0.0 {
        return None;
    }
    let nf = n as f64;
    let (lo, hi) = chi2_band95(nf * dof);
    (lo.is_finite() && hi.is_finite()).then(|| (lo / nf, hi / nf))
}

/// The verdict of the χ² test of a mean normalised squared error (NIS or
/// NEES): inside its 95 % band, consistent; above, the filter claims more
/// than it achieves; below, less.
pub fn verdict(mean: f64, band: Option<(f64, f64)>) -> &'static str {
    match band {
        Some((_, hi)) if mean > hi => "overconfident (covariance too small)",
        Some((lo, _)) if mean < lo => "underconfident (covariance too large)",
        Some(_) => "consistent",
        None => "–",
    }
}

/// One row of the consistency table.
#[derive(Debug, Clone, Serialize)]
pub(super) struct Consistency {
    pub name: String,
    pub n: usize,
    pub dof: String,
    pub mean: String,
    pub band: String,
    pub inside: String,
    pub rejected: String,
    pub verdict: &'static str,
}

/// Under the consistency table: what the test assumes.
pub(super) const CONSISTENCY_NOTE: &str = "Verdict: the χ² test of the mean (Bar-Shalom, Li and Kirubarajan 2001, ch. 5.4), consistent when the mean lies in the 95 % band of the mean of that many independent χ² values. Successive updates are correlated, so the band is narrower than the mean's real spread: a mean just outside it is a hint, one far outside a finding.";

fn band_text(b: Option<(f64, f64)>) -> String {
    b.map_or("–".into(), |(lo, hi)| format!("{lo:.2} – {hi:.2}"))
}

/// The consistency rows: the NIS of each sensor, then the position NEES
/// against the reference (dof 2) when the estimate's accuracy has one.
pub(super) fn consistency_rows(
    nis: &BTreeMap<String, NisStats>,
    acc_est: Option<&Value>,
) -> Vec<Consistency> {
    let mut rows: Vec<Consistency> = nis
        .iter()
        .map(|(k, s)| {
            let band = mean_band95(s.n, s.dof);
            Consistency {
                name: format!("NIS {k}"),
                n: s.n,
                dof: format!("{}", s.dof),
                mean: format!("{:.2}", s.mean),
                band: band_text(band),
                inside: format!("{:.1} %", s.inside_pct),
                rejected: s.rejected.to_string(),
                verdict: verdict(s.mean, band),
            }
        })
        .collect();
    let nees = acc_est.and_then(|a| Some((a.get("nees_mean")?.as_f64()?, a.get("n")?.as_u64()?)));
    if let Some((mean, n)) = nees {
        let band = mean_band95(n as usize, 2.0);
        rows.push(Consistency {
            name: "NEES position (against the reference)".into(),
            n: n as usize,
            dof: "2".into(),
            mean: format!("{mean:.2}"),
            band: band_text(band),
            inside: "–".into(),
            rejected: "–".into(),
            verdict: verdict(mean, band),
        });
    }
    rows
}

/// The configuration of `summary.json` as TOML (the file format of
/// `--config`), null entries left out; `None` when there is none.
pub(super) fn config_toml(config: Option<&Value>) -> Option<String> {
    fn strip_nulls(v: &Value) -> Value {
        match v {
            Value::Object(m) => Value::Object(
                m.iter()
                    .filter(|(_, x)| !x.is_null())
                    .map(|(k, x)| (k.clone(), strip_nulls(x)))
                    .collect(),
            ),
            Value::Array(a) => Value::Array(a.iter().map(strip_nulls).collect()),
            other => other.clone(),
        }
    }
    let c = config.filter(|c| c.is_object())?;
    Some(
        toml::to_string_pretty(&strip_nulls(c))
            .unwrap_or_else(|e| format!("# not expressible as TOML ({e}):\n{c}\n")),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn numbers_format() {
        assert_eq!(fmt_num(Some(&json!(12))), "12");
        assert_eq!(fmt_num(Some(&json!(0.12345))), "0.123");
        assert_eq!(fmt_num(Some(&Value::Null)), "–");
        assert_eq!(fmt_num(None), "–");
    }

    #[test]
    fn three_significant_figures() {
        assert_eq!(sig3(0.0005), "0.000500");
        assert_eq!(sig3(-0.012345), "-0.0123");
        assert_eq!(sig3(1.0042), "1.00");
        assert_eq!(sig3(9.996), "10.0");
        assert_eq!(sig3(123456.0), "123000");
        assert_eq!(sig3(1.234e-5), "1.23e-5");
        assert_eq!(sig3(0.0), "0");
        assert_eq!(sig3(f64::NAN), "–");
    }

    #[test]
    fn estimated_values_carry_units_and_sigma() {
        let e = json!({"gps_latency_s": 0.1234, "gps_latency_sd_s": 0.00456,
                       "gyro_bias_rad_s": 0.0005, "wheel_scale": 1.0123,
                       "ay_bias_m_s2": null});
        let rows: BTreeMap<String, String> = estimated_rows(Some(&e)).into_iter().collect();
        assert_eq!(rows.len(), 4, "{rows:?}");
        assert_eq!(rows["GPS latency"], "0.123 ± 0.00456 s");
        assert_eq!(rows["gyro bias"], "0.000500 rad/s");
        assert_eq!(rows["wheel scale (effective / nominal radius)"], "1.01");
        assert_eq!(rows["lateral accelerometer bias"], "not estimated");
        // The σ of the wheel scale and the biases (summary.json's `_sd` keys).
        let e = json!({"wheel_scale": 1.0123, "wheel_scale_sd": 0.003_123,
                       "gyro_bias_rad_s": 0.0005, "gyro_bias_sd_rad_s": 1.234e-5,
                       "ay_bias_m_s2": -0.0456, "ay_bias_sd_m_s2": 0.00789});
        let rows: BTreeMap<String, String> = estimated_rows(Some(&e)).into_iter().collect();
        assert_eq!(rows.len(), 3, "{rows:?}");
        assert_eq!(
            rows["wheel scale (effective / nominal radius)"],
            "1.01 ± 0.00312"
        );
        assert_eq!(rows["gyro bias"], "0.000500 ± 1.23e-5 rad/s");
        assert_eq!(rows["lateral accelerometer bias"], "-0.0456 ± 0.00789 m/s²");
    }

    #[test]
    fn consistency_verdicts() {
        // χ²(200) quantiles 0.025, 0.975: 162.73, 241.06 (NIST tables,
        // Wilson–Hilferty to 0.1) → the band of a mean of 100 χ²(2).
        let (lo, hi) = mean_band95(100, 2.0).unwrap();
        assert!(
            (lo - 1.6273).abs() < 2e-3 && (hi - 2.4106).abs() < 2e-3,
            "{lo} {hi}"
        );
        assert_eq!(verdict(2.0, Some((lo, hi))), "consistent");
        assert!(verdict(3.0, Some((lo, hi))).starts_with("overconfident"));
        assert!(verdict(1.0, Some((lo, hi))).starts_with("underconfident"));
        let nis = BTreeMap::from([(
            "gps".to_string(),
            NisStats {
                n: 100,
                dof: 2.0,
                mean: 2.1,
                inside_pct: 94.0,
                rejected: 1,
            },
        )]);
        let rows = consistency_rows(&nis, Some(&json!({"n": 100, "nees_mean": 9.0})));
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0].verdict, "consistent");
        assert!(rows[1].verdict.starts_with("overconfident"));
    }

    #[test]
    fn state_rows_only_when_present() {
        let est = json!({"n": 3, "rms_vx": 0.05, "rms_yaw_deg": null});
        let rows = accuracy_rows(None, Some(&est));
        let labels: Vec<&str> = rows.iter().map(|r| r[0].as_str()).collect();
        assert!(labels.contains(&"vx RMS (m/s)"));
        assert!(labels.contains(&"heading RMS (°)"));
        assert!(!labels.contains(&"vy RMS (m/s)"));
        assert_eq!(rows.len(), 16);
    }

    #[test]
    fn config_as_toml() {
        let c = json!({"smooth": true, "gps": {"latency_s": null, "gate_nis_per_dof": 6.9}});
        let t = config_toml(Some(&c)).unwrap();
        assert!(t.contains("smooth = true"), "{t}");
        assert!(
            t.contains("[gps]") && t.contains("gate_nis_per_dof = 6.9"),
            "{t}"
        );
        assert!(!t.contains("latency_s"));
    }
}
