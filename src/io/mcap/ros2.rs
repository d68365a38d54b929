//! ROS 2 messages in MCAP: `sensor_msgs/msg/Imu` and `sensor_msgs/msg/NavSatFix`.
//!
//! Why: ROS 2 bags (rosbag2 with the MCAP storage plugin) carry these as CDR
//! (message encoding `cdr`, schema encoding `ros2msg`). The messages are
//! **decoded with the `cdr` crate (0.2.4) into the plain serde structs below**,
//! whose fields are in `.msg` order, so the crate's CDR rules (alignment counted
//! from after the 4-byte encapsulation header, strings as a u32 length that
//! includes the NUL, fixed arrays such as `float64[9]` without a length) give
//! the ROS 2 wire layout. Writing uses the same structs with little-endian CDR
//! (`00 01 00 00`), which is what ROS 2 on every common platform records.
//!
//! The top-level fields are decoded one at a time with one
//! [`cdr::Deserializer`], so that a message that does not decode is reported
//! with the name of the field where it failed.
use serde::{Deserialize, Serialize};

/// Schema name of the IMU message.
pub const IMU_NAME: &str = "sensor_msgs/msg/Imu";
/// Schema name of the GNSS fix message.
pub const NAVSATFIX_NAME: &str = "sensor_msgs/msg/NavSatFix";

const SEP: &str =
    "================================================================================";

/// `ros2msg` schema text of `sensor_msgs/msg/Imu`: the `.msg` text followed by
/// every type it uses, each after a line of 80 `=` and `MSG: pkg/Type`, as
/// rosbag2 writes it.
pub fn imu_schema() -> String {
    format!(
        "std_msgs/Header header\n\
         geometry_msgs/Quaternion orientation\n\
         float64[9] orientation_covariance\n\
         geometry_msgs/Vector3 angular_velocity\n\
         float64[9] angular_velocity_covariance\n\
         geometry_msgs/Vector3 linear_acceleration\n\
         float64[9] linear_acceleration_covariance\n\
         {SEP}\nMSG: std_msgs/Header\n{HEADER}\
         {SEP}\nMSG: builtin_interfaces/Time\n{TIME}\
         {SEP}\nMSG: geometry_msgs/Quaternion\n\
         float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n\
         {SEP}\nMSG: geometry_msgs/Vector3\n\
         float64 x\nfloat64 y\nfloat64 z\n"
    )
}

/// `ros2msg` schema text of `sensor_msgs/msg/NavSatFix` (see [`imu_schema`]).
pub fn navsatfix_schema() -> String {
    format!(
        "std_msgs/Header header\n\
         NavSatStatus status\n\
         float64 latitude\n\
         float64 longitude\n\
         float64 altitude\n\
         float64[9] position_covariance\n\
         uint8 COVARIANCE_TYPE_UNKNOWN=0\n\
         uint8 COVARIANCE_TYPE_APPROXIMATED=1\n\
         uint8 COVARIANCE_TYPE_DIAGONAL_KNOWN=2\n\
         uint8 COVARIANCE_TYPE_KNOWN=3\n\
         uint8 position_covariance_type\n\
         {SEP}\nMSG: std_msgs/Header\n{HEADER}\
         {SEP}\nMSG: builtin_interfaces/Time\n{TIME}\
         {SEP}\nMSG: sensor_msgs/NavSatStatus\n\
         int8 STATUS_NO_FIX=-1\n\
         int8 STATUS_FIX=0\n\
         int8 STATUS_SBAS_FIX=1\n\
         int8 STATUS_GBAS_FIX=2\n\
         int8 status\n\
         uint16 SERVICE_GPS=1\n\
         uint16 SERVICE_GLONASS=2\n\
         uint16 SERVICE_COMPASS=4\n\
         uint16 SERVICE_GALILEO=8\n\
         uint16 service\n"
    )
}

const HEADER: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";
const TIME: &str = "int32 sec\nuint32 nanosec\n";

/// `builtin_interfaces/Time`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, 0 ≤ nanosec < 10⁹.
    pub nanosec: u32,
}

impl Time {
    /// The stamp in seconds; `None` for an all-zero stamp, which recorders
    /// write when they did not fill it in.
    pub fn seconds(&self) -> Option<f64> {
        (self.sec != 0 || self.nanosec != 0)
            .then(|| f64::from(self.sec) + f64::from(self.nanosec) / 1e9)
    }

    /// A stamp from seconds, rounded to the nanosecond (clamped to the i32 range).
    pub fn from_seconds(t: f64) -> Self {
        let ns = (t * 1e9).round();
        let total = if ns.is_finite() {
            ns.clamp(i32::MIN as f64 * 1e9, i32::MAX as f64 * 1e9) as i64
        } else {
            0
        };
        let sec = total.div_euclid(1_000_000_000);
        let nanosec = total.rem_euclid(1_000_000_000);
        Time {
            sec: sec as i32,
            nanosec: nanosec as u32,
        }
    }
}

/// `std_msgs/Header`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

/// `geometry_msgs/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

/// `geometry_msgs/Vector3`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// `sensor_msgs/msg/Imu` (REP-103 body frame: x forward, y left, z up).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Imu {
    pub header: Header,
    pub orientation: Quaternion,
    /// Row-major 3×3; element 0 = −1 means "no orientation estimate".
    pub orientation_covariance: [f64; 9],
    /// Angular rate, rad/s.
    pub angular_velocity: Vector3,
    pub angular_velocity_covariance: [f64; 9],
    /// Specific force, m/s².
    pub linear_acceleration: Vector3,
    pub linear_acceleration_covariance: [f64; 9],
}

/// `sensor_msgs/msg/NavSatStatus`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct NavSatStatus {
    /// −1 no fix, 0 fix, 1 SBAS, 2 GBAS.
    pub status: i8,
    /// Bit mask: 1 GPS, 2 GLONASS, 4 COMPASS, 8 GALILEO.
    pub service: u16,
}

/// `sensor_msgs/msg/NavSatFix`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct NavSatFix {
    pub header: Header,
    pub status: NavSatStatus,
    /// WGS-84 latitude, degrees.
    pub latitude: f64,
    /// WGS-84 longitude, degrees.
    pub longitude: f64,
    /// Height above the WGS-84 ellipsoid, m (NaN when not available).
    pub altitude: f64,
    /// Row-major 3×3 in ENU, m².
    pub position_covariance: [f64; 9],
    /// 0 unknown, 1 approximated, 2 diagonal known, 3 known.
    pub position_covariance_type: u8,
}

/// Why a CDR message did not decode: the top-level field and the reason.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldError {
    /// Field name in the `.msg` (`header`, `linear_acceleration`, ...) or
    /// `encapsulation` for the 4-byte header.
    pub field: &'static str,
    pub message: String,
}

fn field_err(field: &'static str, message: impl Into<String>) -> FieldError {
    FieldError {
        field,
        message: message.into(),
    }
}

/// Little endian?, after checking the 4-byte encapsulation header. Only
/// plain CDR (`00 00` big-endian, `00 01` little-endian) is what ROS 2
/// records; parameter lists and XCDR2 are refused.
pub(super) fn encapsulation(data: &[u8]) -> Result<bool, FieldError> {
    match data {
        [0, 0, _, _, ..] => Ok(false),
        [0, 1, _, _, ..] => Ok(true),
        [a, b, _, _, ..] => Err(field_err(
            "encapsulation",
            format!("unsupported CDR encapsulation {a:02x} {b:02x} (expected 00 01 or 00 00)"),
        )),
        _ => Err(field_err(
            "encapsulation",
            "message shorter than the 4-byte CDR header",
        )),
    }
}

/// The `cdr` crate allocates a string's claimed length before reading it, so
/// the one string of these messages (`header.frame_id`, a u32 length at body
/// offset 8, after the stamp) is checked against the bytes that are there.
fn check_frame_id_len(body: &[u8], little: bool) -> Result<(), FieldError> {
    let Some(len) = body.get(8..12) else {
        return Err(field_err("header", "message ends inside the header"));
    };
    let b = [len[0], len[1], len[2], len[3]];
    let n = if little {
        u32::from_le_bytes(b)
    } else {
        u32::from_be_bytes(b)
    } as usize;
    if n > body.len().saturating_sub(12) {
        return Err(field_err(
            "header",
            format!(
                "frame_id claims {n} bytes, only {} left",
                body.len().saturating_sub(12)
            ),
        ));
    }
    Ok(())
}

/// Decodes the top-level fields in order with one deserializer of byte
/// order `$order`, naming the field that fails.
macro_rules! decode_fields {
    ($body:expr, $order:ty, $ty:ident { $($field:ident),* $(,)? }) => {{
        let mut de = cdr::Deserializer::<_, _, $order>::new($body, cdr::Infinite);
        $ty {
            $($field: serde::Deserialize::deserialize(&mut de)
                .map_err(|e| field_err(stringify!($field), e.to_string()))?,)*
        }
    }};
}

/// Decodes a CDR `sensor_msgs/msg/Imu` (with its encapsulation header).
pub fn decode_imu(data: &[u8]) -> Result<Imu, FieldError> {
    let little = encapsulation(data)?;
    let body = &data[4..];
    check_frame_id_len(body, little)?;
    macro_rules! imu {
        ($order:ty) => {
            decode_fields!(
                body,
                $order,
                Imu {
                    header,
                    orientation,
                    orientation_covariance,
                    angular_velocity,
                    angular_velocity_covariance,
                    linear_acceleration,
                    linear_acceleration_covariance,
                }
            )
        };
    }
    Ok(if little {
        imu!(cdr::LittleEndian)
    } else {
        imu!(cdr::BigEndian)
    })
}

/// Decodes a CDR `sensor_msgs/msg/NavSatFix` (with its encapsulation header).
pub fn decode_navsatfix(data: &[u8]) -> Result<NavSatFix, FieldError> {
    let little = encapsulation(data)?;
    let body = &data[4..];
    check_frame_id_len(body, little)?;
    macro_rules! fix {
        ($order:ty) => {
            decode_fields!(
                body,
                $order,
                NavSatFix {
                    header,
                    status,
                    latitude,
                    longitude,
                    altitude,
                    position_covariance,
                    position_covariance_type,
                }
            )
        };
    }
    Ok(if little {
        fix!(cdr::LittleEndian)
    } else {
        fix!(cdr::BigEndian)
    })
}

/// Encodes a message as little-endian CDR with its encapsulation header.
pub fn encode<T: Serialize>(msg: &T) -> Result<Vec<u8>, String> {
    cdr::serialize::<_, _, cdr::CdrLe>(msg, cdr::Infinite).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn imu() -> Imu {
        Imu {
            header: Header {
                stamp: Time {
                    sec: 12,
                    nanosec: 345,
                },
                frame_id: "imu".into(),
            },
            orientation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            },
            orientation_covariance: [-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            angular_velocity: Vector3 {
                x: 0.1,
                y: 0.2,
                z: 0.3,
            },
            angular_velocity_covariance: [0.0; 9],
            linear_acceleration: Vector3 {
                x: 1.0,
                y: 2.0,
                z: 9.8,
            },
            linear_acceleration_covariance: [0.5; 9],
        }
    }

    #[test]
    fn layout_is_the_ros2_wire_layout() {
        // Hand count, offsets from after the 4-byte header: stamp 0..8,
        // frame_id length 8..12, "imu\0" 12..16 (already 8-aligned),
        // orientation 16..48, covariance 48..120, angular_velocity 120..144,
        // covariance ..216, linear_acceleration ..240, covariance ..312.
        let b = encode(&imu()).unwrap();
        assert_eq!(&b[..4], &[0, 1, 0, 0]);
        assert_eq!(b.len(), 4 + 312);
        assert_eq!(&b[4..8], &12i32.to_le_bytes());
        assert_eq!(&b[8..12], &345u32.to_le_bytes());
        assert_eq!(&b[12..16], &4u32.to_le_bytes());
        assert_eq!(&b[16..20], b"imu\0");
        assert_eq!(&b[4 + 40..4 + 48], &1.0f64.to_le_bytes());
        assert_eq!(&b[4 + 48..4 + 56], &(-1.0f64).to_le_bytes());
        assert_eq!(&b[4 + 136..4 + 144], &0.3f64.to_le_bytes());
        assert_eq!(&b[4 + 232..4 + 240], &9.8f64.to_le_bytes());
    }

    #[test]
    fn decodes_little_and_big_endian() {
        let m = imu();
        assert_eq!(decode_imu(&encode(&m).unwrap()).unwrap(), m);
        let be = cdr::serialize::<_, _, cdr::CdrBe>(&m, cdr::Infinite).unwrap();
        assert_eq!(&be[..2], &[0, 0]);
        assert_eq!(decode_imu(&be).unwrap(), m);
        let fix = NavSatFix {
            status: NavSatStatus {
                status: -1,
                service: 1,
            },
            latitude: 59.3,
            position_covariance_type: 2,
            ..NavSatFix::default()
        };
        assert_eq!(decode_navsatfix(&encode(&fix).unwrap()).unwrap(), fix);
    }

    #[test]
    fn refuses_other_encapsulations_and_short_messages() {
        let mut b = encode(&imu()).unwrap();
        b[1] = 0x07; // XCDR2
        assert_eq!(decode_imu(&b).unwrap_err().field, "encapsulation");
        assert_eq!(decode_imu(&[0, 1]).unwrap_err().field, "encapsulation");
        let b = encode(&imu()).unwrap();
        assert_eq!(
            decode_imu(&b[..b.len() - 1]).unwrap_err().field,
            "linear_acceleration_covariance"
        );
    }

    #[test]
    fn time_from_seconds_rounds_to_the_nanosecond() {
        assert_eq!(
            Time::from_seconds(46408.580034),
            Time {
                sec: 46408,
                nanosec: 580_034_000
            }
        );
        assert_eq!(
            Time::from_seconds(-1.25),
            Time {
                sec: -2,
                nanosec: 750_000_000
            }
        );
        assert_eq!(Time::default().seconds(), None);
        assert_eq!(
            Time {
                sec: 1,
                nanosec: 500_000_000
            }
            .seconds(),
            Some(1.5)
        );
    }
}
