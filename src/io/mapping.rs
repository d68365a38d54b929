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
//!   the key (a key or value of the wrong kind also its line and column);
//!   so is a file that is not valid TOML. The layout is read by serde
//!   (`deny_unknown_fields`), the units and column names checked after.
//!
//! See also `docs/mapping.md`.
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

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
        // Where in `text` an error's span starts, for the message.
        let at = |e: &toml::de::Error| {
            e.span().map_or(String::new(), |sp| {
                let before = text.get(..sp.start).unwrap_or(text);
                let line = before.matches('\n').count() + 1;
                let col = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
                format!(" at line {line}, column {col}")
            })
        };
        // Syntax first, then the layout (serde), each layout error with the
        // dotted key it is about.
        let de = toml::Deserializer::parse(text)
            .map_err(|e| bad(format!("not valid TOML{}: {}", at(&e), e.message())))?;
        let file: FileToml = serde_path_to_error::deserialize(de).map_err(|e| {
            let key = e.path().to_string();
            let inner = e.into_inner();
            bad(format!(
                "`{key}`: {}{}",
                inner.message().trim_end(),
                at(&inner)
            ))
        })?;
        let mut streams = BTreeMap::new();
        for (name, table) in [
            (stream::IMU, file.imu),
            (stream::WHEELS, file.wheels),
            (stream::STEERING, file.steering),
            (stream::GPS, file.gps),
            (stream::ROAD, file.road),
            (stream::TRUTH, file.truth),
        ] {
            let Some(t) = table else { continue };
            let mut sm = StreamMapping {
                topic: t.topic,
                ..Default::default()
            };
            if let Some(f) = t.file {
                if f.is_empty() || f.contains(['/', '\\']) {
                    return Err(bad(format!(
                        "`{name}.file` must be a plain file name, got `{f}`"
                    )));
                }
                sm.file = Some(f);
            }
            for (col, spec) in t.columns {
                let key = format!("{name}.columns.{col}");
                let canon = canonical(name, &col).ok_or_else(|| {
                    let known: Vec<&str> = canonical_columns(name).iter().map(|c| c.name).collect();
                    bad(format!(
                        "unknown column `{key}` (columns of {name}: {})",
                        known.join(", ")
                    ))
                })?;
                sm.columns
                    .insert(col, column_spec(&key, canon, spec.0).map_err(bad)?);
            }
            streams.insert(name.to_string(), sm);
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

/// The mapping file as written: one optional table per stream.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileToml {
    imu: Option<StreamToml>,
    wheels: Option<StreamToml>,
    steering: Option<StreamToml>,
    gps: Option<StreamToml>,
    road: Option<StreamToml>,
    truth: Option<StreamToml>,
}

/// One stream's table.
#[derive(Deserialize)]
#[serde(deny_unknown_fields, expecting = "a table ([stream])")]
struct StreamToml {
    file: Option<String>,
    topic: Option<String>,
    #[serde(default)]
    columns: BTreeMap<String, ColumnToml>,
}

/// A column's value: the user's header name (a string), or a table.
struct ColumnToml(ColumnTable);

/// A column's table (module doc); a bare header name is `name` alone.
#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct ColumnTable {
    name: Option<String>,
    field: Option<String>,
    unit: Option<String>,
    scale: Option<f64>,
    offset: Option<f64>,
}

impl<'de> Deserialize<'de> for ColumnToml {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct StringOrTable;
        impl<'de> serde::de::Visitor<'de> for StringOrTable {
            type Value = ColumnToml;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a header name or a table { name = \"..\", unit = \"..\" }")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> std::result::Result<ColumnToml, E> {
                Ok(ColumnToml(ColumnTable {
                    name: Some(v.to_string()),
                    ..Default::default()
                }))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                map: A,
            ) -> std::result::Result<ColumnToml, A::Error> {
                ColumnTable::deserialize(serde::de::value::MapAccessDeserializer::new(map))
                    .map(ColumnToml)
            }
        }
        d.deserialize_any(StringOrTable)
    }
}

/// The column `key` (`stream.columns.name`, for messages) of canonical
/// column `canon` from its table: the unit or scale checked and turned into
/// the scale to SPEC units. Err: the message.
fn column_spec(
    key: &str,
    canon: Canonical,
    t: ColumnTable,
) -> std::result::Result<ColumnSpec, String> {
    for (k, v) in [("scale", t.scale), ("offset", t.offset)] {
        if v.is_some_and(|x| !x.is_finite()) {
            return Err(format!("`{key}.{k}` must be a finite number"));
        }
    }
    let field = t.field;
    let name = match (t.name, &field) {
        (Some(n), _) => n,
        (None, Some(f)) => f.clone(),
        (None, None) => return Err(format!("`{key}` needs a `name` (or a `field`)")),
    };
    let scale = match (t.unit, t.scale) {
        (Some(_), Some(_)) => {
            return Err(format!("`{key}`: give either `unit` or `scale`, not both"))
        }
        (Some(u), None) => {
            let (q, f) =
                named_unit(&u).ok_or_else(|| format!("`{key}.unit`: unknown unit `{u}`"))?;
            if q != canon.quantity {
                return Err(format!(
                    "`{key}.unit`: `{u}` is {}, but `{}` is {}",
                    q.describe(),
                    canon.name,
                    canon.quantity.describe()
                ));
            }
            f / canon.factor
        }
        (None, s) => s.unwrap_or(1.0),
    };
    if scale == 0.0 {
        return Err(format!("`{key}.scale` must not be 0"));
    }
    Ok(ColumnSpec {
        name,
        field,
        scale,
        offset: t.offset.unwrap_or(0.0),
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
            (
                "[imu]\nfiel = \"a.csv\"",
                "`imu.fiel`: unknown field `fiel`",
            ),
            ("[imus]\nfile = \"a.csv\"", "`imus`: unknown field `imus`"),
            ("[imu.columns]\ngq = \"x\"", "imu.columns.gq"),
            (
                "[imu.columns]\ngz = { name = \"x\", unit = \"deg\" }",
                "imu.columns.gz.unit",
            ),
            (
                "[imu.columns]\ngz = { name = \"x\", unit = \"furlong\" }",
                "furlong",
            ),
            (
                "[imu.columns]\ngz = { nam = \"x\" }",
                "`imu.columns.gz.nam`: unknown field",
            ),
            ("[imu.columns]\ngz = { unit = \"deg/s\" }", "needs a `name`"),
            (
                "[imu.columns]\ngz = { name = \"x\", unit = \"deg/s\", scale = 2 }",
                "not both",
            ),
            ("[imu\nfile=", "not valid TOML"),
            ("[imu]\nfiel = \"a.csv\"", "at line 2, column 1"),
            (
                "[gps]\ntopic = 3",
                "invalid type: integer `3`, expected a string",
            ),
            ("gps = 3", "expected a table ([stream])"),
            ("[imu.columns]\ngz = 3", "expected a header name or a table"),
            (
                "[imu.columns]\ngz = { name = \"x\", scale = inf }",
                "imu.columns.gz.scale",
            ),
            (
                "[imu]\nfile = \"a/b.csv\"",
                "imu.file` must be a plain file name",
            ),
        ] {
            let e = parse(text).unwrap_err().to_string();
            assert!(e.contains(needle), "{text:?}: {e}");
            assert!(e.starts_with("m.toml: "), "{e}");
        }
    }
}
