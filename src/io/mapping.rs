//! Column and topic mapping file (TOML): read other headers, units and
//! topics without editing the user's files (`--mapping FILE`).
//!
//! SPEC sections 2 and 3 fix the canonical file names, column names, units
//! and MCAP topics. A mapping file says, per stream, where a user's data
//! differs from them:
//!
//! ```toml
//! [imu]
//! file = "inertial.csv"        # CSV file name in the log directory (default imu.csv)
//! topic = "/sensors/imu"       # MCAP topic (default /imu)
//!
//! [imu.columns]
//! t  = "timestamp"                              # plain rename
//! gz = { name = "yaw_rate", unit = "deg/s" }    # rename and named unit
//! ay = { name = "acc_y", scale = 9.80665 }      # rename, value = raw · scale + offset
//! ```
//!
//! - Streams (tables): `imu`, `wheels`, `steering`, `gps`, `road`, `truth`
//!   (`truth` also governs `--truth FILE` reference CSVs).
//! - Stream keys: `file`, `topic`, `columns`. Every key of `columns` is a
//!   canonical column of that stream (see [`canonical_columns`]); its value is
//!   either the user's header name (a string) or a table with `name`
//!   (required) and either `unit` (a named unit, converted to the column's
//!   canonical unit) or `scale` (a factor, default 1), plus an optional
//!   `offset` (added after scaling, in the canonical unit, default 0).
//! - Named units: time `s ms us ns`; angle `rad deg`; angular rate
//!   `rad/s deg/s rpm`; speed `m/s km/h mph kn`; acceleration `m/s2 m/s^2 g`;
//!   length `m cm mm km ft`. A unit of the wrong kind for a column (e.g.
//!   `deg` on `gz`, an angular rate) is an error.
//! - Unknown streams, keys, canonical columns or units are errors that name
//!   the key; so is a file that is not valid TOML.
//!
//! See also `docs/mapping.md`.
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::log::stream;

/// Where and how to find one canonical column in a user's file.
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnSpec {
    /// Header name in the user's file (CSV header, JSON key); when the
    /// mapping gives only `field`, the field path.
    pub name: String,
    /// Field path in a ROS 2 CDR message (`twist.twist.linear.x`,
    /// `velocity[2]`), from the mapping's `field`; decoded with the
    /// channel's own schema ([`crate::io::mcap::ros2dyn`]).
    pub field: Option<String>,
    /// Value in SPEC units = raw · scale + offset.
    pub scale: f64,
    /// See `scale`.
    pub offset: f64,
}

/// The physical quantity of a canonical column; fixes which units apply.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Time, canonical unit s.
    Time,
    /// Angle, canonical unit rad or deg (see [`Canonical::factor`]).
    Angle,
    /// Angular rate, canonical unit rad/s.
    AngularRate,
    /// Speed, canonical unit m/s.
    Speed,
    /// Acceleration / specific force, canonical unit m/s².
    Acceleration,
    /// Length, canonical unit m.
    Length,
}

impl Quantity {
    fn describe(self) -> &'static str {
        match self {
            Quantity::Time => "a time",
            Quantity::Angle => "an angle",
            Quantity::AngularRate => "an angular rate",
            Quantity::Speed => "a speed",
            Quantity::Acceleration => "an acceleration",
            Quantity::Length => "a length",
        }
    }
}

/// A canonical column of a stream and its unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Canonical {
    /// Column name as SPEC section 2 spells it.
    pub name: &'static str,
    /// Its quantity.
    pub quantity: Quantity,
    /// Its canonical unit as a factor to the SI base unit of the quantity
    /// (1 for SI; π/180 for the columns kept in degrees: lat, lon, course, yaw).
    pub factor: f64,
}

const DEG: f64 = std::f64::consts::PI / 180.0;

const fn c(name: &'static str, quantity: Quantity) -> Canonical {
    Canonical {
        name,
        quantity,
        factor: 1.0,
    }
}

const fn d(name: &'static str) -> Canonical {
    Canonical {
        name,
        quantity: Quantity::Angle,
        factor: DEG,
    }
}

use Quantity::{Acceleration as Acc, Angle, AngularRate as Rate, Length, Speed, Time};

const IMU_COLS: &[Canonical] = &[
    c("t", Time),
    c("ax", Acc),
    c("ay", Acc),
    c("az", Acc),
    c("gx", Rate),
    c("gy", Rate),
    c("gz", Rate),
];
const WHEEL_COLS: &[Canonical] = &[
    c("t", Time),
    c("w_fl", Rate),
    c("w_fr", Rate),
    c("w_rl", Rate),
    c("w_rr", Rate),
    c("v_fl", Speed),
    c("v_fr", Speed),
    c("v_rl", Speed),
    c("v_rr", Speed),
    c("v", Speed),
];
const STEER_COLS: &[Canonical] = &[
    c("t", Time),
    c("d_fl", Angle),
    c("d_fr", Angle),
    c("d_rl", Angle),
    c("d_rr", Angle),
    c("sw", Angle),
];
const GPS_COLS: &[Canonical] = &[
    c("t", Time),
    d("lat"),
    d("lon"),
    c("alt", Length),
    d("course"),
    c("speed", Speed),
    c("hacc", Length),
];
const ROAD_COLS: &[Canonical] = &[c("t", Time), c("bank", Angle), c("slope", Angle)];
const TRUTH_COLS: &[Canonical] = &[
    c("t", Time),
    d("lat"),
    d("lon"),
    c("alt", Length),
    c("vx", Speed),
    c("vy", Speed),
    d("yaw"),
    c("yaw_rate", Rate),
];

/// The canonical columns of a stream (SPEC section 2), empty for an unknown stream.
pub fn canonical_columns(stream_name: &str) -> &'static [Canonical] {
    match stream_name {
        stream::IMU => IMU_COLS,
        stream::WHEELS => WHEEL_COLS,
        stream::STEERING => STEER_COLS,
        stream::GPS => GPS_COLS,
        stream::ROAD => ROAD_COLS,
        stream::TRUTH => TRUTH_COLS,
        _ => &[],
    }
}

/// One canonical column of a stream, if it exists.
pub fn canonical(stream_name: &str, column: &str) -> Option<Canonical> {
    canonical_columns(stream_name)
        .iter()
        .find(|c| c.name == column)
        .copied()
}

/// A named unit: its quantity and its factor to the SI base unit.
pub fn named_unit(unit: &str) -> Option<(Quantity, f64)> {
    Some(match unit {
        "s" => (Time, 1.0),
        "ms" => (Time, 1e-3),
        "us" | "µs" => (Time, 1e-6),
        "ns" => (Time, 1e-9),
        "rad" => (Angle, 1.0),
        "deg" => (Angle, DEG),
        "rad/s" => (Rate, 1.0),
        "deg/s" => (Rate, DEG),
        "rpm" => (Rate, 2.0 * std::f64::consts::PI / 60.0),
        "m/s" => (Speed, 1.0),
        "km/h" | "kph" => (Speed, 1.0 / 3.6),
        "mph" => (Speed, 0.44704),
        "kn" | "knots" => (Speed, 1852.0 / 3600.0),
        "m/s2" | "m/s^2" | "m/s²" => (Acc, 1.0),
        "g" => (Acc, 9.80665),
        "m" => (Length, 1.0),
        "cm" => (Length, 0.01),
        "mm" => (Length, 0.001),
        "km" => (Length, 1000.0),
        "ft" => (Length, 0.3048),
        _ => return None,
    })
}

/// The mapping of one stream.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StreamMapping {
    /// CSV file name in a log directory (None: `<stream>.csv`).
    pub file: Option<String>,
    /// MCAP topic (None: `/<stream>`).
    pub topic: Option<String>,
    /// Canonical column name → where it is in the user's data.
    pub columns: BTreeMap<String, ColumnSpec>,
}

/// How to find the SPEC's files, columns and topics in a user's data.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mapping {
    /// Stream name → its mapping (only streams the file mentions).
    pub streams: BTreeMap<String, StreamMapping>,
    /// The file it was read from, for messages.
    pub source: Option<PathBuf>,
}

impl Mapping {
    /// Reads a mapping TOML file.
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                Error::MissingFile { path: path.into() }
            } else {
                Error::io(path, e)
            }
        })?;
        Self::from_toml(&text, path)
    }

    /// Parses mapping TOML text; `path` names it in errors.
    pub fn from_toml(text: &str, path: &Path) -> Result<Self> {
        let bad = |message: String| Error::BadConfig {
            path: path.into(),
            message,
        };
        let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            let at = e.span().map_or(String::new(), |sp| {
                let before = text.get(..sp.start).unwrap_or(text);
                let line = before.matches('\n').count() + 1;
                let col = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
                format!(" at line {line}, column {col}")
            });
            bad(format!("not valid TOML{at}: {}", e.message()))
        })?;
        let mut streams = BTreeMap::new();
        for (name, value) in &table {
            if !stream::ALL.contains(&name.as_str()) {
                return Err(bad(format!(
                    "unknown stream `{name}` (expected one of {})",
                    stream::ALL.join(", ")
                )));
            }
            let t = value
                .as_table()
                .ok_or_else(|| bad(format!("`{name}` must be a table ([{name}])")))?;
            let mut sm = StreamMapping::default();
            for (key, v) in t {
                match key.as_str() {
                    "file" => {
                        let f = v
                            .as_str()
                            .ok_or_else(|| bad(format!("`{name}.file` must be a string")))?;
                        if f.is_empty() || f.contains(['/', '\\']) {
                            return Err(bad(format!(
                                "`{name}.file` must be a plain file name, got `{f}`"
                            )));
                        }
                        sm.file = Some(f.to_string());
                    }
                    "topic" => {
                        let tp = v
                            .as_str()
                            .ok_or_else(|| bad(format!("`{name}.topic` must be a string")))?;
                        sm.topic = Some(tp.to_string());
                    }
                    "columns" => {
                        let cols = v.as_table().ok_or_else(|| {
                            bad(format!(
                                "`{name}.columns` must be a table ([{name}.columns])"
                            ))
                        })?;
                        for (col, spec) in cols {
                            let key = format!("{name}.columns.{col}");
                            let canon = canonical(name, col).ok_or_else(|| {
                                let known: Vec<&str> =
                                    canonical_columns(name).iter().map(|c| c.name).collect();
                                bad(format!(
                                    "unknown column `{key}` (columns of {name}: {})",
                                    known.join(", ")
                                ))
                            })?;
                            sm.columns
                                .insert(col.clone(), column_spec(&key, canon, spec, &bad)?);
                        }
                    }
                    other => {
                        return Err(bad(format!(
                            "unknown key `{name}.{other}` (expected file, topic, columns)"
                        )))
                    }
                }
            }
            streams.insert(name.clone(), sm);
        }
        Ok(Mapping {
            streams,
            source: Some(path.into()),
        })
    }

    /// File name of a stream in a CSV log directory (default `<stream>.csv`).
    pub fn file(&self, stream: &str) -> String {
        self.streams
            .get(stream)
            .and_then(|s| s.file.clone())
            .unwrap_or_else(|| format!("{stream}.csv"))
    }

    /// MCAP topic of a stream (default `/<stream>`).
    pub fn topic(&self, stream: &str) -> String {
        self.streams
            .get(stream)
            .and_then(|s| s.topic.clone())
            .unwrap_or_else(|| format!("/{stream}"))
    }

    /// Source column of canonical column `column` of `stream` (default: same name, unit scale).
    pub fn column(&self, stream: &str, column: &str) -> ColumnSpec {
        self.mapped_column(stream, column)
            .cloned()
            .unwrap_or_else(|| ColumnSpec {
                name: column.to_string(),
                field: None,
                scale: 1.0,
                offset: 0.0,
            })
    }

    /// The mapping file's entry for a column, if it has one.
    pub fn mapped_column(&self, stream: &str, column: &str) -> Option<&ColumnSpec> {
        self.streams.get(stream)?.columns.get(column)
    }
}

fn column_spec(
    key: &str,
    canon: Canonical,
    spec: &toml::Value,
    bad: &dyn Fn(String) -> Error,
) -> Result<ColumnSpec> {
    if let Some(name) = spec.as_str() {
        return Ok(ColumnSpec {
            name: name.to_string(),
            field: None,
            scale: 1.0,
            offset: 0.0,
        });
    }
    let t = spec.as_table().ok_or_else(|| {
        bad(format!(
            "`{key}` must be a header name or a table {{ name = \"..\", unit = \"..\" }}"
        ))
    })?;
    let num = |k: &str| -> Result<Option<f64>> {
        match t.get(k) {
            None => Ok(None),
            Some(v) => v
                .as_float()
                .or_else(|| v.as_integer().map(|i| i as f64))
                .filter(|x| x.is_finite())
                .map(Some)
                .ok_or_else(|| bad(format!("`{key}.{k}` must be a finite number"))),
        }
    };
    for k in t.keys() {
        if !["name", "field", "unit", "scale", "offset"].contains(&k.as_str()) {
            return Err(bad(format!(
                "unknown key `{key}.{k}` (expected name, field, unit, scale, offset)"
            )));
        }
    }
    let string = |k: &str| -> Result<Option<String>> {
        t.get(k)
            .map(|v| {
                v.as_str()
                    .map(str::to_string)
                    .ok_or_else(|| bad(format!("`{key}.{k}` must be a string")))
            })
            .transpose()
    };
    let field = string("field")?;
    let name = match (string("name")?, &field) {
        (Some(n), _) => n,
        (None, Some(f)) => f.clone(),
        (None, None) => return Err(bad(format!("`{key}` needs a `name` (or a `field`)"))),
    };
    let scale = num("scale")?;
    let offset = num("offset")?.unwrap_or(0.0);
    let scale = match (t.get("unit"), scale) {
        (Some(_), Some(_)) => {
            return Err(bad(format!(
                "`{key}`: give either `unit` or `scale`, not both"
            )))
        }
        (Some(u), None) => {
            let u = u
                .as_str()
                .ok_or_else(|| bad(format!("`{key}.unit` must be a string")))?;
            let (q, f) =
                named_unit(u).ok_or_else(|| bad(format!("`{key}.unit`: unknown unit `{u}`")))?;
            if q != canon.quantity {
                return Err(bad(format!(
                    "`{key}.unit`: `{u}` is {}, but `{}` is {}",
                    q.describe(),
                    canon.name,
                    canon.quantity.describe()
                )));
            }
            f / canon.factor
        }
        (None, s) => s.unwrap_or(1.0),
    };
    if scale == 0.0 {
        return Err(bad(format!("`{key}.scale` must not be 0")));
    }
    Ok(ColumnSpec {
        name,
        field,
        scale,
        offset,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<Mapping> {
        Mapping::from_toml(s, Path::new("m.toml"))
    }

    #[test]
    fn defaults() {
        let m = Mapping::default();
        assert_eq!(m.file("imu"), "imu.csv");
        assert_eq!(m.topic("gps"), "/gps");
        assert_eq!(m.column("imu", "gz").name, "gz");
    }

    #[test]
    fn full_example() {
        let m = parse(
            r#"
[imu]
file = "inertial.csv"
topic = "/sensors/imu"
[imu.columns]
t = "timestamp"
gz = { name = "yaw_rate", unit = "deg/s" }
ay = { name = "acc_y", scale = 9.80665 }
[gps.columns]
speed = { name = "v", unit = "km/h" }
course = { name = "heading", unit = "rad" }
[truth.columns]
yaw = { name = "hdg", unit = "deg", offset = 90 }
"#,
        )
        .unwrap();
        assert_eq!(m.file("imu"), "inertial.csv");
        assert_eq!(m.topic("imu"), "/sensors/imu");
        assert_eq!(m.column("imu", "t").name, "timestamp");
        let gz = m.column("imu", "gz");
        assert_eq!(gz.name, "yaw_rate");
        assert!((gz.scale - std::f64::consts::PI / 180.0).abs() < 1e-15);
        assert_eq!(m.column("imu", "ay").scale, 9.80665);
        assert!((m.column("gps", "speed").scale - 1.0 / 3.6).abs() < 1e-15);
        // course is kept in degrees: a radian source is multiplied by 180/π.
        assert!((m.column("gps", "course").scale - 180.0 / std::f64::consts::PI).abs() < 1e-12);
        let yaw = m.column("truth", "yaw");
        assert_eq!((yaw.scale, yaw.offset), (1.0, 90.0));
    }

    #[test]
    fn errors_name_the_key() {
        for (text, needle) in [
            ("[imu]\nfiel = \"a.csv\"", "imu.fiel"),
            ("[imus]\nfile = \"a.csv\"", "imus"),
            ("[imu.columns]\ngq = \"x\"", "imu.columns.gq"),
            (
                "[imu.columns]\ngz = { name = \"x\", unit = \"deg\" }",
                "imu.columns.gz.unit",
            ),
            (
                "[imu.columns]\ngz = { name = \"x\", unit = \"furlong\" }",
                "furlong",
            ),
            ("[imu.columns]\ngz = { nam = \"x\" }", "imu.columns.gz.nam"),
            ("[imu.columns]\ngz = { unit = \"deg/s\" }", "needs a `name`"),
            (
                "[imu.columns]\ngz = { name = \"x\", unit = \"deg/s\", scale = 2 }",
                "not both",
            ),
            ("[imu\nfile=", "not valid TOML"),
        ] {
            let e = parse(text).unwrap_err().to_string();
            assert!(e.contains(needle), "{text:?}: {e}");
            assert!(e.starts_with("m.toml: "), "{e}");
        }
    }
}
