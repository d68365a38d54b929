//! Integration tests: the map and evo exports of `fuse` (`--format
//! geojson,kml,tum` and `reference.tum` with `--truth`).
//!
//! Expected values come from the run's other files: `estimates.csv` and
//! `gps.csv` (what the map files must carry, point for point), and the
//! position RMS of `summary.json`'s `cep`, which `reference.tum` against
//! `estimates.tum` must reproduce when both are in one plane (as evo's APE
//! would compute it; a different origin or heading would add metres).
use std::path::Path;

use crate::common::{rcv_est, read_numeric_csv, sample};

fn tum(path: &Path) -> Vec<[f64; 3]> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| {
            let v: Vec<f64> = l.split(' ').map(|c| c.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect()
}

/// The horizontal RMS of `est` (linearly interpolated) at `reference`'s
/// stamps inside its span.
fn ape_rms(reference: &[[f64; 3]], est: &[[f64; 3]]) -> f64 {
    let (mut sum, mut n) = (0.0, 0);
    for r in reference {
        let j = est.partition_point(|e| e[0] <= r[0]);
        if j == 0 || j == est.len() {
            continue;
        }
        let (a, b) = (est[j - 1], est[j]);
        let w = (r[0] - a[0]) / (b[0] - a[0]);
        let (x, y) = (a[1] + w * (b[1] - a[1]), a[2] + w * (b[2] - a[2]));
        sum += (x - r[1]).powi(2) + (y - r[2]).powi(2);
        n += 1;
    }
    (sum / n as f64).sqrt()
}

#[test]
fn geojson_kml_and_reference_tum() {
    let out = tempfile::tempdir().unwrap();
    let dir = out.path().join("run");
    let log = sample("slalom");
    rcv_est()
        .arg("fuse")
        .arg(&log)
        .arg("-o")
        .arg(&dir)
        .args(["--format", "csv,geojson,kml,tum", "--truth"])
        .arg(log.join("truth.csv"))
        .assert()
        .success();
    let (header, rows) = read_numeric_csv(&dir.join("estimates.csv"));
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (lat, lon, vy) = (col("lat"), col("lon"), col("vy"));
    let (_, fixes) = read_numeric_csv(&log.join("gps.csv"));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();

    // GeoJSON: the LineString point for point, [lon, lat]; the per-point
    // vy array equal to estimates.csv's column; one Point per fix.
    let g: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("estimates.geojson")).unwrap())
            .unwrap();
    assert_eq!(g["type"], "FeatureCollection");
    let f = g["features"].as_array().unwrap();
    let line = &f[0];
    assert_eq!(line["geometry"]["type"], "LineString");
    let coords = line["geometry"]["coordinates"].as_array().unwrap();
    assert_eq!(coords.len(), rows.len());
    for k in [0, rows.len() / 2, rows.len() - 1] {
        // estimates.csv has 9 decimals, the map 8: within 5e-9°.
        assert!((coords[k][0].as_f64().unwrap() - rows[k][lon]).abs() < 6e-9);
        assert!((coords[k][1].as_f64().unwrap() - rows[k][lat]).abs() < 6e-9);
        let v = line["properties"]["coordinateProperties"]["vy"][k]
            .as_f64()
            .unwrap();
        // Both rounded to estimates.csv's 4 decimals of vy.
        assert!((v - rows[k][vy]).abs() < 2e-4, "{v} vs {}", rows[k][vy]);
    }
    let points: Vec<&serde_json::Value> = f[1..]
        .iter()
        .filter(|p| p["geometry"]["type"] == "Point")
        .collect();
    assert_eq!(points.len(), fixes.len());
    let rejected = points
        .iter()
        .filter(|p| p["properties"]["rejected"] == true)
        .count();
    assert_eq!(rejected as u64, summary["rejected_fixes"].as_u64().unwrap());

    // KML: one LineString with every row, one Placemark per fix.
    let kml = std::fs::read_to_string(dir.join("estimates.kml")).unwrap();
    assert!(kml.starts_with("<?xml") && kml.trim_end().ends_with("</kml>"));
    assert_eq!(kml.matches("<LineString>").count(), 1);
    assert_eq!(kml.matches("<Point>").count(), fixes.len());
    let line_coords = kml
        .split("<coordinates>")
        .nth(1)
        .unwrap()
        .split("</coordinates>")
        .next()
        .unwrap();
    assert_eq!(line_coords.split_whitespace().count(), rows.len());

    // reference.tum: every truth row, in the plane of estimates.tum.
    let r = tum(&dir.join("reference.tum"));
    let e = tum(&dir.join("estimates.tum"));
    let (_, truth) = read_numeric_csv(&log.join("truth.csv"));
    assert_eq!(r.len(), truth.len());
    let rms = summary["cep"]["rms_m"].as_f64().unwrap();
    let ape = ape_rms(&r, &e);
    assert!(
        (ape - rms).abs() < 0.01 * rms,
        "APE {ape} m vs cep RMS {rms} m"
    );

    // No reference: no reference.tum.
    let dir2 = out.path().join("run2");
    rcv_est()
        .arg("fuse")
        .arg(&log)
        .arg("-o")
        .arg(&dir2)
        .args(["--format", "tum", "-q"])
        .assert()
        .success();
    assert!(dir2.join("estimates.tum").exists());
    assert!(!dir2.join("reference.tum").exists());
}
