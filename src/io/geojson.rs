//! `estimates.geojson` (`fuse --format geojson`): the estimate and the GPS
//! fixes for a map (geojson.io, QGIS, kepler.gl, Foxglove's Map panel).
//!
//! Why: an engineer wants to see the track on a map without a script. The
//! file is an RFC 7946 `FeatureCollection` in WGS-84 longitude, latitude
//! (that order, degrees, 8 decimals ≈ 1 mm):
//! - one `LineString` feature, `"name": "estimate"`, one coordinate per
//!   estimate row; its per-point values are in `properties.
//!   coordinateProperties` (the convention of geojson.io and Mapbox's
//!   togeojson): one array per `estimates.csv` column other than `lat, lon`,
//!   index k belonging to coordinate k, in that file's units and rounded to
//!   its decimals ([`crate::io::estimates::ESTIMATE_DECIMALS`]); its
//!   geometry is null when the rows have no lat/lon (a log without GPS
//!   fused without a reference), the values are still there;
//! - one `Point` feature per GPS fix, `"name": "fix"`, with `t` (s, the
//!   log's clock), `hacc` (1-σ m, when the fix has it) and `rejected`
//!   (whether the navigation filter's gate rejected it).
use std::collections::BTreeSet;
use std::path::Path;

use serde_json::{json, Map, Value};

use crate::error::{Error, Result};
use crate::io::output::write_atomic;
use crate::io::MapExport;
use crate::log::GpsFix;
use crate::trajectory::{StateRow, ESTIMATE_COLUMNS};

/// Degrees rounded to 8 decimals (about 1 mm on the ground).
pub(crate) fn deg8(v: f64) -> f64 {
    (v * 1e8).round() / 1e8
}

/// The GeoJSON document (see the module doc). `rejected` holds the indices
/// into `gps` of the fixes the gate rejected; `name` names the collection
/// (the log).
pub fn feature_collection(
    rows: &[StateRow],
    gps: &[GpsFix],
    rejected: &BTreeSet<usize>,
    name: &str,
) -> Value {
    let coords: Vec<Value> = rows
        .iter()
        .map(|r| json!([deg8(r.lon), deg8(r.lat)]))
        .collect();
    let mut per_point = Map::new();
    for (k, col) in ESTIMATE_COLUMNS.iter().enumerate() {
        if matches!(*col, "lat" | "lon") {
            continue;
        }
        let scale = 10f64.powi(crate::io::estimates::ESTIMATE_DECIMALS[k] as i32);
        let v: Vec<Value> = rows
            .iter()
            .map(|r| finite((r.values()[k] * scale).round() / scale))
            .collect();
        per_point.insert((*col).to_string(), Value::Array(v));
    }
    // Without lat/lon (no GPS, no reference) the estimate is a feature
    // without a location: RFC 7946 section 3.2 allows a null geometry.
    let geometry = if rows.iter().all(|r| r.lat.is_finite() && r.lon.is_finite()) {
        json!({"type": "LineString", "coordinates": coords})
    } else {
        Value::Null
    };
    let mut features = vec![json!({
        "type": "Feature",
        "geometry": geometry,
        "properties": {"name": "estimate", "coordinateProperties": per_point},
    })];
    for (i, g) in gps.iter().enumerate() {
        let mut p = Map::new();
        p.insert("name".into(), json!("fix"));
        p.insert("t".into(), finite(g.t));
        if let Some(h) = g.hacc {
            p.insert("hacc".into(), finite(h));
        }
        p.insert("rejected".into(), json!(rejected.contains(&i)));
        features.push(json!({
            "type": "Feature",
            "geometry": {"type": "Point", "coordinates": [deg8(g.lon), deg8(g.lat)]},
            "properties": p,
        }));
    }
    json!({"type": "FeatureCollection", "name": name, "features": features})
}

/// A number, or null for NaN/∞ (JSON has no such numbers).
fn finite(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        Value::Null
    }
}

/// Writes `estimates.geojson` atomically (an existing file only with `force`).
pub fn write_geojson(path: &Path, map: &MapExport, force: bool) -> Result<()> {
    let doc = feature_collection(map.rows, map.gps, map.rejected, map.name);
    write_atomic(path, force, |w| {
        serde_json::to_writer(&mut *w, &doc).map_err(|e| Error::Encode {
            path: path.into(),
            message: e.to_string(),
        })?;
        std::io::Write::write_all(w, b"\n").map_err(|e| Error::io(path, e))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lon_lat_order_and_per_point_arrays() {
        let rows = [
            StateRow {
                t: 1.0,
                lat: 59.5,
                lon: 17.25,
                vx: 3.0,
                ..StateRow::default()
            },
            StateRow {
                t: 1.01,
                lat: 59.500000004,
                lon: 17.250000006,
                vx: f64::NAN,
                ..StateRow::default()
            },
        ];
        let gps = [GpsFix {
            t: 0.5,
            lat: 59.4,
            lon: 17.1,
            alt: None,
            course: None,
            speed: None,
            hacc: Some(2.0),
        }];
        let v = feature_collection(&rows, &gps, &BTreeSet::from([0]), "log");
        let f = &v["features"];
        assert_eq!(f[0]["geometry"]["coordinates"][0], json!([17.25, 59.5]));
        // 8 decimals: 59.500000004 → 59.5 (4e-9° is 0.4 mm).
        assert_eq!(
            f[0]["geometry"]["coordinates"][1],
            json!([17.25000001, 59.5])
        );
        let cp = &f[0]["properties"]["coordinateProperties"];
        assert_eq!(cp["t"], json!([1.0, 1.01]));
        assert_eq!(cp["vx"], json!([3.0, null]));
        assert!(cp.get("lat").is_none() && cp.get("lon").is_none());
        assert_eq!(cp.as_object().unwrap().len(), ESTIMATE_COLUMNS.len() - 2);
        assert_eq!(f[1]["geometry"]["coordinates"], json!([17.1, 59.4]));
        assert_eq!(f[1]["properties"]["rejected"], json!(true));
        assert_eq!(f[1]["properties"]["hacc"], json!(2.0));
    }
}
