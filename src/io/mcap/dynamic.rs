//! A channel of any ROS 2 type read into one stream: the mapping's `field`
//! paths (or a known type's default paths) planned against the channel's
//! schema text ([`super::ros2dyn`]), with the unit conversions of the mapping.
//!
//! Why here and not in `read.rs`: which fields a stream needs, the defaults
//! of the common types and the messages that say what to map are one job;
//! the reader only asks for a [`DynChannel`] and hands it each message.
use super::ros2;
use super::ros2dyn::{DecodeError, Plan, Schema};
use crate::io::mapping::Mapping;
use crate::log::stream;

/// Default field paths of the canonical columns for the standard types
/// (used when the mapping names no `field` for that column).
fn default_path(stream_name: &str, schema: &str, column: &str) -> Option<&'static str> {
    let schema = schema.replace("/msg/", "/");
    Some(match (stream_name, schema.as_str(), column) {
        (stream::IMU, "sensor_msgs/Imu", c) => match c {
            "ax" => "linear_acceleration.x",
            "ay" => "linear_acceleration.y",
            "az" => "linear_acceleration.z",
            "gx" => "angular_velocity.x",
            "gy" => "angular_velocity.y",
            "gz" => "angular_velocity.z",
            _ => return None,
        },
        (stream::GPS, "sensor_msgs/NavSatFix", c) => match c {
            "lat" => "latitude",
            "lon" => "longitude",
            "alt" => "altitude",
            _ => return None,
        },
        _ => return None,
    })
}

/// Whether the mapping gives a `field` path for any column of the stream.
pub fn has_field_mapping(mapping: &Mapping, stream_name: &str) -> bool {
    mapping
        .streams
        .get(stream_name)
        .is_some_and(|s| s.columns.values().any(|c| c.field.is_some()))
}

/// The columns a stream cannot do without, as alternatives (any one set
/// complete is enough), for the message of a channel that gives none.
fn required_sets(stream_name: &str) -> &'static [&'static [&'static str]] {
    match stream_name {
        stream::IMU => &[&["ay", "gz"]],
        stream::WHEELS => &[
            &["v"],
            &["v_fl", "v_fr", "v_rl", "v_rr"],
            &["w_fl", "w_fr", "w_rl", "w_rr"],
        ],
        stream::STEERING => &[&["d_fl", "d_fr"], &["sw"]],
        stream::GPS | stream::TRUTH => &[&["lat", "lon"]],
        stream::ROAD => &[&["bank", "slope"]],
        _ => &[],
    }
}

/// The mapping keys that would give a stream its required columns from a
/// ROS 2 topic, e.g. `[wheels.columns] v = { field = "…" }`.
pub fn mapping_hint(stream_name: &str) -> String {
    let sets: Vec<String> = required_sets(stream_name)
        .iter()
        .map(|set| {
            set.iter()
                .map(|c| format!("{c} = {{ field = \"…\" }}"))
                .collect::<Vec<_>>()
                .join(", ")
        })
        .collect();
    format!(
        "`[{stream_name}] topic = \"…\"` with `[{stream_name}.columns]` {}",
        sets.join(" or ")
    )
}

/// One channel's decoding plan: slot of each canonical column, conversions,
/// the header stamp's slots.
pub struct DynChannel {
    plan: Plan,
    /// Per canonical column: (slot, scale, offset).
    cols: Vec<Option<(usize, f64, f64)>>,
    /// Slots of `header.stamp.sec` and `.nanosec`, when the message has a
    /// header and the mapping gives no `t`.
    stamp: Option<(usize, usize)>,
    slots: usize,
    /// Per canonical column, the field path (or the column name), for errors.
    pub names: Vec<String>,
}

impl DynChannel {
    /// The plan for a channel of type `schema_name` on `topic` read as the
    /// stream `stream_name` with canonical `columns`; an error says which
    /// mapping keys to set.
    pub fn new(
        stream_name: &str,
        columns: &[&str],
        topic: &str,
        schema_name: &str,
        schema_text: Option<&str>,
        mapping: &Mapping,
    ) -> std::result::Result<Self, String> {
        let at = format!("topic `{topic}` ({schema_name}) as the {stream_name} stream");
        let text = schema_text
            .filter(|t| !t.trim().is_empty())
            .ok_or_else(|| {
                format!("{at}: the channel's schema has no ros2msg text to decode it")
            })?;
        let schema = Schema::parse(schema_name, text).map_err(|e| format!("{at}: {e}"))?;
        let mut paths: Vec<String> = Vec::new();
        let mut cols = Vec::new();
        let mut names = Vec::new();
        let mut keys = Vec::new();
        for col in columns {
            let spec = mapping.mapped_column(stream_name, col);
            let path = match spec.and_then(|s| s.field.clone()) {
                Some(f) => Some(f),
                None => default_path(stream_name, schema_name, col).map(str::to_string),
            };
            let (scale, offset) = spec.map_or((1.0, 0.0), |s| (s.scale, s.offset));
            match path {
                Some(p) => {
                    cols.push(Some((paths.len(), scale, offset)));
                    names.push(p.clone());
                    keys.push(format!("{stream_name}.columns.{col}"));
                    paths.push(p);
                }
                None => {
                    cols.push(None);
                    names.push(col.to_string());
                }
            }
        }
        let complete = required_sets(stream_name).iter().any(|set| {
            set.iter().all(|c| {
                columns
                    .iter()
                    .position(|x| x == c)
                    .is_some_and(|i| cols[i].is_some())
            })
        });
        if !complete {
            let mut numeric = schema.numeric_paths();
            numeric.truncate(24);
            return Err(format!(
                "{at}: no field gives its required columns: set {} (numeric fields of \
                 {schema_name}: {})",
                mapping_hint(stream_name),
                numeric.join(", ")
            ));
        }
        let stamp = (cols[0].is_none() && schema.has_header_stamp()).then(|| {
            paths.push("header.stamp.sec".into());
            paths.push("header.stamp.nanosec".into());
            (paths.len() - 2, paths.len() - 1)
        });
        let refs: Vec<&str> = paths.iter().map(String::as_str).collect();
        let plan = Plan::new(schema, &refs).map_err(|e| {
            // Name the mapping key of the path that failed.
            let key = paths
                .iter()
                .zip(&keys)
                .find(|(p, _)| e.contains(&format!("`{p}`")))
                .map_or(String::new(), |(_, k)| format!("`{k}`: "));
            format!("{at}: {key}{e}")
        })?;
        Ok(DynChannel {
            plan,
            cols,
            stamp,
            slots: paths.len(),
            names,
        })
    }

    /// Decodes one message into the canonical values `v` (scaled); returns
    /// the sample time: the mapped `t`, else the header stamp when not all
    /// zero, else `t_log`.
    pub fn decode(
        &self,
        data: &[u8],
        t_log: f64,
        v: &mut [Option<f64>],
    ) -> std::result::Result<f64, DecodeError> {
        let mut raw = vec![None; self.slots];
        self.plan.decode(data, &mut raw)?;
        for (i, c) in self.cols.iter().enumerate() {
            v[i] = c.and_then(|(slot, scale, offset)| {
                raw[slot].map(|x| {
                    if scale != 1.0 || offset != 0.0 {
                        x * scale + offset
                    } else {
                        x
                    }
                })
            });
        }
        let stamp = self.stamp.and_then(|(s, n)| {
            let sec = raw[s]? as i32;
            let nanosec = raw[n]? as u32;
            ros2::Time { sec, nanosec }.seconds()
        });
        Ok(v[0].or(stamp).unwrap_or(t_log))
    }
}
