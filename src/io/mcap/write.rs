//! Writing MCAP: a whole [`Log`] ([`write_log`]) and `estimates.mcap`
//! ([`write_estimates_mcap`]).
//!
//! Why: a log converted to MCAP can be replayed in Foxglove next to the
//! estimates, and `read_log` of a written log gives the same log (the JSON
//! numbers are written by serde_json in the shortest form that parses back
//! to the same f64, and parsed back exactly with its `float_roundtrip`).
//!
//! Both files: zstd chunks (1 MiB), message indexes, summary with statistics,
//! CRCs; messages on all channels in time order; `log_time` = `publish_time`
//! = the sample's `t` in nanoseconds plus the log's UNIX offset
//! ([`Log::unix_offset_ns`], none for a log on one clock; 0 for times before
//! 1970), and the message carries `t` itself (JSON field or ROS header stamp).
//!
//! ROS 2 mode of [`write_log`] (`ros2 = true`), IMU and GPS as CDR:
//! - `sensor_msgs/msg/Imu`, frame `base_link`: orientation unknown
//!   (`orientation_covariance[0] = -1`, as REP-145 says), rate and force
//!   covariances 0 (unknown); an absent optional axis is NaN.
//! - `sensor_msgs/msg/NavSatFix`, frame `gps`, status 0 (fix), service 1
//!   (GPS); altitude NaN when absent; with `hacc`: covariance diagonal
//!   (hacc², hacc², (2·hacc)²), type 1 (approximated: the vertical is the
//!   common 2 × horizontal rule, not measured), else zeros and type 0.
//!   `course` and `speed` have no NavSatFix field and are dropped.
//!
//! `estimates.mcap`:
//! - `/estimate`: JSON rows with the `estimates.csv` columns
//!   (schema `rcv_est.Estimate`).
//! - `/estimate/fix`: `foxglove.LocationFix` of the estimated position,
//!   frame `base_link`. The filter's sd_x, sd_y are in the Local frame, whose
//!   axes are rotated from east/north by the initial heading, so the ENU
//!   covariance is written as the rotation-invariant isotropic part:
//!   diagonal ((sd_x² + sd_y²)/2, same, 0), type 2 (diagonal known); the
//!   vertical variance is 0 because altitude is not estimated: it is the
//!   altitude of the latest GPS fix at or before the row (before the first
//!   fix, the first altitude; 0 without any). Rows without lat/lon (a log
//!   without GPS fused without a reference) have no message here; their
//!   `/estimate` rows hold null lat, lon.
//! - `/gps/raw`: `foxglove.LocationFix` of the raw fixes, frame `gps`:
//!   diagonal (hacc², hacc², 0), type 2, when the fix has `hacc`, else zeros
//!   and type 0; altitude 0 when absent.
use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::path::Path;

use mcap::records::MessageHeader;
use mcap::{Compression, McapError, WriteOptions, Writer};
use serde::Serialize;
use serde_json::{json, Value};

use super::read::{GPS_COLS, IMU_COLS, ROAD_COLS, STEER_COLS, TRUTH_COLS, WHEEL_COLS};
use super::ros2;
use crate::error::{Error, Result};
use crate::io::output::write_atomic;
use crate::log::{stream, GpsFix, Log, SteerAngle, WheelUnit};
use crate::trajectory::{StateRow, ESTIMATE_COLUMNS};

fn werr(path: &Path, e: McapError) -> Error {
    match e {
        McapError::Io(source) => Error::io(path, source),
        e => Error::Encode {
            path: path.into(),
            message: format!("writing MCAP: {e}"),
        },
    }
}

/// `log_time` of a time `t` (s) of a log whose t = 0 is at UNIX time
/// `offset` ns ([`Log::unix_offset_ns`]; `None`: t itself), ns; 0 for a
/// time before 1970 or NaN.
fn unix_nanos(t: f64, offset: Option<i64>) -> u64 {
    let ns = (t * 1e9).round();
    if !ns.is_finite() {
        return 0;
    }
    let ns = ns.clamp(-(u64::MAX as f64), u64::MAX as f64) as i128 + offset.unwrap_or(0) as i128;
    ns.clamp(0, u64::MAX as i128) as u64
}

/// Units of the CSV columns, for the schemas' descriptions.
fn unit(col: &str) -> &'static str {
    match col {
        "t" => "time, s",
        "ax" | "ay" | "az" => "specific force, m/s^2 (body x fwd, y left, z up)",
        "gx" | "gy" | "gz" => "angular rate, rad/s",
        c if c.starts_with("w_") => "wheel angular speed, rad/s",
        c if c.starts_with("v_") => "wheel speed, m/s",
        c if c.starts_with("d_") => "road-wheel angle, rad, + = left",
        "sw" => "steering-wheel angle, rad, + = left",
        "lat" => "WGS-84 latitude, deg",
        "lon" => "WGS-84 longitude, deg",
        "alt" => "height above the ellipsoid, m",
        "course" => "course over ground, deg clockwise from true north",
        "speed" => "speed over ground, m/s",
        "hacc" => "1-sigma horizontal accuracy, m",
        "bank" => "road bank angle, rad",
        "slope" => "road slope angle, rad",
        "vx" | "vy" => "body-frame velocity, m/s",
        "yaw" => "yaw, deg, ENU, counter-clockwise from east",
        "yaw_rate" => "yaw rate, rad/s",
        "x" | "y" => "Local-frame position, m",
        "beta" => "side-slip angle, rad",
        "sd_x" | "sd_y" => "1-sigma of x / y, m",
        "sd_yaw" => "1-sigma of yaw, deg",
        "sd_vx" | "sd_vy" => "1-sigma of vx / vy, m/s",
        "sd_yaw_rate" => "1-sigma of the yaw rate, rad/s",
        _ => "",
    }
}

/// A `jsonschema` schema of an object with number fields.
fn object_schema(title: &str, cols: &[&str], required: &[&str]) -> Vec<u8> {
    let props: serde_json::Map<String, Value> = cols
        .iter()
        .map(|c| {
            (
                c.to_string(),
                json!({"type": "number", "description": unit(c)}),
            )
        })
        .collect();
    let v = json!({
        "title": title,
        "type": "object",
        "properties": props,
        "required": required,
    });
    serde_json::to_vec_pretty(&v).unwrap_or_default()
}

/// `foxglove.LocationFix` as a `jsonschema` (Foxglove's schema, trimmed to
/// the fields written here).
fn location_fix_schema() -> Vec<u8> {
    let v = json!({
        "title": "foxglove.LocationFix",
        "description": "A navigation satellite fix for any Global Navigation Satellite System",
        "type": "object",
        "properties": {
            "timestamp": {
                "type": "object", "title": "time",
                "properties": {"sec": {"type": "integer", "minimum": 0},
                               "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}},
                "description": "Timestamp of the message"},
            "frame_id": {"type": "string", "description": "Frame for the sensor"},
            "latitude": {"type": "number", "description": "Latitude in degrees"},
            "longitude": {"type": "number", "description": "Longitude in degrees"},
            "altitude": {"type": "number", "description": "Altitude in meters"},
            "position_covariance": {
                "type": "array", "items": {"type": "number"}, "minItems": 9, "maxItems": 9,
                "description": "Position covariance (m^2) defined relative to a tangential plane through the reported position. The components are East, North, and Up (ENU), in row-major order."},
            "position_covariance_type": {
                "type": "integer",
                "oneOf": [{"title": "UNKNOWN", "const": 0}, {"title": "APPROXIMATED", "const": 1},
                          {"title": "DIAGONAL_KNOWN", "const": 2}, {"title": "KNOWN", "const": 3}],
                "description": "If `position_covariance` is available, `position_covariance_type` must be set to indicate the type of covariance."}
        }
    });
    serde_json::to_vec_pretty(&v).unwrap_or_default()
}

/// A JSON object of number fields; `None` fields are left out.
fn json_row(fields: &[(&str, Option<f64>)]) -> Vec<u8> {
    let mut out = Vec::with_capacity(24 * fields.len());
    out.push(b'{');
    let mut first = true;
    for (name, v) in fields {
        let Some(v) = v else { continue };
        if !first {
            out.push(b',');
        }
        first = false;
        // Names are our own identifiers and need no escaping.
        out.push(b'"');
        out.extend_from_slice(name.as_bytes());
        out.extend_from_slice(b"\":");
        if v.is_finite() {
            let _ = serde_json::to_writer(&mut out, v);
        } else {
            out.extend_from_slice(b"null");
        }
    }
    out.push(b'}');
    out
}

#[derive(Serialize)]
struct Stamp {
    sec: u64,
    nsec: u32,
}

#[derive(Serialize)]
struct LocationFix<'a> {
    timestamp: Stamp,
    frame_id: &'a str,
    latitude: f64,
    longitude: f64,
    altitude: f64,
    position_covariance: [f64; 9],
    position_covariance_type: u8,
}

fn location_fix(
    t: f64,
    clock: Option<i64>,
    frame_id: &str,
    lat: f64,
    lon: f64,
    alt: f64,
    var_h: Option<f64>,
) -> Vec<u8> {
    let ns = unix_nanos(t, clock);
    let fin = |x: f64| if x.is_finite() { x } else { 0.0 };
    let (cov, kind) = match var_h.filter(|v| v.is_finite()) {
        Some(v) => ([v, 0.0, 0.0, 0.0, v, 0.0, 0.0, 0.0, 0.0], 2),
        None => ([0.0; 9], 0),
    };
    let m = LocationFix {
        timestamp: Stamp {
            sec: ns / 1_000_000_000,
            nsec: (ns % 1_000_000_000) as u32,
        },
        frame_id,
        latitude: fin(lat),
        longitude: fin(lon),
        altitude: fin(alt),
        position_covariance: cov,
        position_covariance_type: kind,
    };
    serde_json::to_vec(&m).unwrap_or_default()
}

/// An MCAP writer with the options of this module.
fn writer<W: Write + Seek>(w: W) -> std::result::Result<Writer<W>, McapError> {
    Writer::with_options(
        w,
        WriteOptions::new()
            .compression(Some(Compression::Zstd))
            .chunk_size(Some(1 << 20))
            .compression_threads(0)
            .library(concat!("rcv-est ", env!("CARGO_PKG_VERSION"))),
    )
}

/// Time-ordered (log time, channel, sample index) of several streams, the
/// log time on the clock `clock` ([`unix_nanos`]).
fn merged(streams: &[(u16, Vec<f64>)], clock: Option<i64>) -> Vec<(u64, u16, usize)> {
    let mut all: Vec<(u64, u16, usize)> = streams
        .iter()
        .flat_map(|(ch, ts)| {
            ts.iter()
                .enumerate()
                .map(move |(i, t)| (unix_nanos(*t, clock), *ch, i))
        })
        .collect();
    all.sort_unstable();
    all
}

fn write_all<W: Write + Seek>(
    w: &mut Writer<W>,
    order: &[(u64, u16, usize)],
    mut encode: impl FnMut(u16, usize) -> std::result::Result<Vec<u8>, String>,
    path: &Path,
) -> Result<()> {
    let mut seq: BTreeMap<u16, u32> = BTreeMap::new();
    for &(t, ch, i) in order {
        let data = encode(ch, i).map_err(|e| Error::Encode {
            path: path.into(),
            message: e.to_string(),
        })?;
        let s = seq.entry(ch).or_insert(0);
        *s = s.wrapping_add(1);
        w.write_to_known_channel(
            &MessageHeader {
                channel_id: ch,
                sequence: *s,
                log_time: t,
                publish_time: t,
            },
            &data,
        )
        .map_err(|e| werr(path, e))?;
    }
    Ok(())
}

/// Writes a log as MCAP (see the module documentation).
pub(super) fn write_log(log: &Log, path: &Path, force: bool, ros2: bool) -> Result<()> {
    let topic = |s: &str| crate::io::mapping::Mapping::default().topic(s);
    write_atomic(path, force, |out| {
        let e = |err| werr(path, err);
        let mut w = writer(&mut *out).map_err(e)?;
        let none = BTreeMap::new();
        let json_channel = |w: &mut Writer<_>, name: &str, cols: &[&str], req: &[&str], s: &str| {
            let schema = w
                .add_schema(name, "jsonschema", &object_schema(name, cols, req))
                .map_err(e)?;
            w.add_channel(schema, &topic(s), "json", &none).map_err(e)
        };
        let mut streams: Vec<(u16, Vec<f64>)> = Vec::new();
        // Channel ids by stream, in stream::ALL order.
        let mut ids = [u16::MAX; 6];
        let wheel_cols: &[&str] = match log.wheel_unit {
            WheelUnit::AngularRadPerS => &WHEEL_COLS[..5],
            WheelUnit::LinearMPerS => &[
                WHEEL_COLS[0],
                WHEEL_COLS[5],
                WHEEL_COLS[6],
                WHEEL_COLS[7],
                WHEEL_COLS[8],
            ],
        };
        for (k, s) in stream::ALL.iter().enumerate() {
            let times = log.times(s);
            if times.is_empty() {
                continue;
            }
            let id = match *s {
                stream::IMU if ros2 => {
                    let sc = w
                        .add_schema(ros2::IMU_NAME, "ros2msg", ros2::imu_schema().as_bytes())
                        .map_err(e)?;
                    w.add_channel(sc, &topic(s), "cdr", &none).map_err(e)?
                }
                stream::GPS if ros2 => {
                    let sc = w
                        .add_schema(
                            ros2::NAVSATFIX_NAME,
                            "ros2msg",
                            ros2::navsatfix_schema().as_bytes(),
                        )
                        .map_err(e)?;
                    w.add_channel(sc, &topic(s), "cdr", &none).map_err(e)?
                }
                stream::IMU => {
                    json_channel(&mut w, "rcv_est.Imu", &IMU_COLS, &["t", "ay", "gz"], s)?
                }
                stream::WHEELS => {
                    json_channel(&mut w, "rcv_est.Wheels", wheel_cols, wheel_cols, s)?
                }
                stream::STEERING => {
                    json_channel(&mut w, "rcv_est.Steering", &STEER_COLS, &["t"], s)?
                }
                stream::GPS => {
                    json_channel(&mut w, "rcv_est.GpsFix", &GPS_COLS, &["t", "lat", "lon"], s)?
                }
                stream::ROAD => json_channel(&mut w, "rcv_est.Road", &ROAD_COLS, &ROAD_COLS, s)?,
                _ => json_channel(
                    &mut w,
                    "rcv_est.Reference",
                    &TRUTH_COLS,
                    &["t", "lat", "lon"],
                    s,
                )?,
            };
            ids[k] = id;
            streams.push((id, times));
        }
        let order = merged(&streams, log.unix_offset_ns);
        let which = |ch: u16| ids.iter().position(|i| *i == ch);
        write_all(
            &mut w,
            &order,
            |ch, i| {
                Ok(match which(ch).map(|k| stream::ALL[k]) {
                    Some(stream::IMU) => {
                        let s = &log.imu[i];
                        if ros2 {
                            let nan = f64::NAN;
                            let m = ros2::Imu {
                                header: ros2::Header {
                                    stamp: ros2::Time::from_seconds(s.t),
                                    frame_id: "base_link".into(),
                                },
                                orientation: ros2::Quaternion {
                                    x: 0.0,
                                    y: 0.0,
                                    z: 0.0,
                                    w: 1.0,
                                },
                                orientation_covariance: [
                                    -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                ],
                                angular_velocity: ros2::Vector3 {
                                    x: s.gx.unwrap_or(nan),
                                    y: s.gy.unwrap_or(nan),
                                    z: s.gz,
                                },
                                angular_velocity_covariance: [0.0; 9],
                                linear_acceleration: ros2::Vector3 {
                                    x: s.ax.unwrap_or(nan),
                                    y: s.ay,
                                    z: s.az.unwrap_or(nan),
                                },
                                linear_acceleration_covariance: [0.0; 9],
                            };
                            ros2::encode(&m)?
                        } else {
                            json_row(&[
                                ("t", Some(s.t)),
                                ("ax", s.ax),
                                ("ay", Some(s.ay)),
                                ("az", s.az),
                                ("gx", s.gx),
                                ("gy", s.gy),
                                ("gz", Some(s.gz)),
                            ])
                        }
                    }
                    Some(stream::WHEELS) => {
                        let s = &log.wheels[i];
                        json_row(&[
                            ("t", Some(s.t)),
                            (wheel_cols[1], Some(s.speed[0])),
                            (wheel_cols[2], Some(s.speed[1])),
                            (wheel_cols[3], Some(s.speed[2])),
                            (wheel_cols[4], Some(s.speed[3])),
                        ])
                    }
                    Some(stream::STEERING) => {
                        let s = &log.steering[i];
                        match s.angle {
                            SteerAngle::RoadWheels(d) => json_row(&[
                                ("t", Some(s.t)),
                                ("d_fl", Some(d[0])),
                                ("d_fr", Some(d[1])),
                                ("d_rl", Some(d[2])),
                                ("d_rr", Some(d[3])),
                            ]),
                            SteerAngle::SteeringWheel(sw) => {
                                json_row(&[("t", Some(s.t)), ("sw", Some(sw))])
                            }
                        }
                    }
                    Some(stream::GPS) => {
                        let s = &log.gps[i];
                        if ros2 {
                            navsatfix(s)?
                        } else {
                            json_row(&[
                                ("t", Some(s.t)),
                                ("lat", Some(s.lat)),
                                ("lon", Some(s.lon)),
                                ("alt", s.alt),
                                ("course", s.course),
                                ("speed", s.speed),
                                ("hacc", s.hacc),
                            ])
                        }
                    }
                    Some(stream::ROAD) => {
                        let s = &log.road[i];
                        json_row(&[
                            ("t", Some(s.t)),
                            ("bank", Some(s.bank)),
                            ("slope", Some(s.slope)),
                        ])
                    }
                    _ => {
                        let s = &log.truth[i];
                        json_row(&[
                            ("t", Some(s.t)),
                            ("lat", Some(s.lat)),
                            ("lon", Some(s.lon)),
                            ("alt", s.alt),
                            ("vx", s.vx),
                            ("vy", s.vy),
                            ("yaw", s.yaw),
                            ("yaw_rate", s.yaw_rate),
                        ])
                    }
                })
            },
            path,
        )?;
        w.finish().map_err(e)?;
        Ok(())
    })
}

fn navsatfix(s: &GpsFix) -> std::result::Result<Vec<u8>, String> {
    let (cov, kind) = match s.hacc {
        Some(h) => {
            let v = h * h;
            ([v, 0.0, 0.0, 0.0, v, 0.0, 0.0, 0.0, 4.0 * v], 1)
        }
        None => ([0.0; 9], 0),
    };
    let m = ros2::NavSatFix {
        header: ros2::Header {
            stamp: ros2::Time::from_seconds(s.t),
            frame_id: "gps".into(),
        },
        status: ros2::NavSatStatus {
            status: 0,
            service: 1,
        },
        latitude: s.lat,
        longitude: s.lon,
        altitude: s.alt.unwrap_or(f64::NAN),
        position_covariance: cov,
        position_covariance_type: kind,
    };
    ros2::encode(&m)
}

/// Writes `estimates.mcap` (see the module documentation).
pub(super) fn write_estimates_mcap(
    path: &Path,
    rows: &[StateRow],
    gps: &[GpsFix],
    clock: Option<i64>,
    force: bool,
) -> Result<()> {
    write_atomic(path, force, |out| {
        let e = |err| werr(path, err);
        let mut w = writer(&mut *out).map_err(e)?;
        let none = BTreeMap::new();
        let est_schema = w
            .add_schema(
                "rcv_est.Estimate",
                "jsonschema",
                &object_schema("rcv_est.Estimate", &ESTIMATE_COLUMNS, &ESTIMATE_COLUMNS),
            )
            .map_err(e)?;
        let fix_schema = w
            .add_schema("foxglove.LocationFix", "jsonschema", &location_fix_schema())
            .map_err(e)?;
        let est = w
            .add_channel(est_schema, super::read::ESTIMATE_TOPIC, "json", &none)
            .map_err(e)?;
        let fix = w
            .add_channel(fix_schema, "/estimate/fix", "json", &none)
            .map_err(e)?;
        let raw = w
            .add_channel(fix_schema, "/gps/raw", "json", &none)
            .map_err(e)?;
        let row_t: Vec<f64> = rows.iter().map(|r| r.t).collect();
        // Rows without lat/lon (no GPS, no reference) have no location fix.
        let located: Vec<&StateRow> = rows
            .iter()
            .filter(|r| r.lat.is_finite() && r.lon.is_finite())
            .collect();
        let fix_t: Vec<f64> = located.iter().map(|r| r.t).collect();
        let gps_t: Vec<f64> = gps.iter().map(|g| g.t).collect();
        let order = merged(&[(est, row_t), (fix, fix_t), (raw, gps_t)], clock);
        // Altitude for /estimate/fix: latest fix at or before the row.
        let mut alt_idx = 0usize;
        let mut alt = gps.iter().find_map(|g| g.alt).unwrap_or(0.0);
        write_all(
            &mut w,
            &order,
            |ch, i| {
                if ch == est {
                    let r = &rows[i];
                    let v = r.values();
                    let fields: Vec<(&str, Option<f64>)> = ESTIMATE_COLUMNS
                        .iter()
                        .zip(v.iter())
                        .map(|(c, x)| (*c, Some(*x)))
                        .collect();
                    Ok(json_row(&fields))
                } else if ch == fix {
                    let r = located[i];
                    while alt_idx < gps.len() && gps[alt_idx].t <= r.t {
                        if let Some(a) = gps[alt_idx].alt {
                            alt = a;
                        }
                        alt_idx += 1;
                    }
                    let var = 0.5 * (r.sd_x * r.sd_x + r.sd_y * r.sd_y);
                    Ok(location_fix(
                        r.t,
                        clock,
                        "base_link",
                        r.lat,
                        r.lon,
                        alt,
                        Some(var),
                    ))
                } else {
                    let g = &gps[i];
                    Ok(location_fix(
                        g.t,
                        clock,
                        "gps",
                        g.lat,
                        g.lon,
                        g.alt.unwrap_or(0.0),
                        g.hacc.map(|h| h * h),
                    ))
                }
            },
            path,
        )?;
        w.finish().map_err(e)?;
        Ok(())
    })
}
