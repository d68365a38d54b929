//! Estimated trajectories: the rows of `estimates.csv` (SPEC section 4).
//!
//! The contract between the estimator and everything downstream (`cep`,
//! `plot`, `report`, the MCAP writer): one [`StateRow`] per estimator step.

/// The columns of `estimates.csv`, in the order they are written.
pub const ESTIMATE_COLUMNS: [&str; 16] = [
    "t",
    "x",
    "y",
    "lat",
    "lon",
    "yaw",
    "vx",
    "vy",
    "yaw_rate",
    "beta",
    "sd_x",
    "sd_y",
    "sd_yaw",
    "sd_vx",
    "sd_vy",
    "sd_yaw_rate",
];

/// The columns of `estimates.csv` that are empty when the state is not
/// estimated (side-slip without a steering stream; lat/lon without GPS and
/// without a reference; SPEC section 4): the one list of them. Every field of [`StateRow`] reads an empty cell as NaN;
/// `read_estimates_csv` refuses it in any other column.
pub const MAY_BE_EMPTY: [&str; 5] = ["lat", "lon", "vy", "beta", "sd_vy"];

/// One estimator step.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Deserialize)]
pub struct StateRow {
    /// Time, s (the log's clock).
    #[serde(deserialize_with = "nan_if_empty")]
    pub t: f64,
    /// Local-frame position (eq. 3.3), m.
    #[serde(deserialize_with = "nan_if_empty")]
    pub x: f64,
    /// Local-frame position, m.
    #[serde(deserialize_with = "nan_if_empty")]
    pub y: f64,
    /// WGS-84 latitude, degrees; NaN (an empty cell) without GPS and
    /// without a reference (dead reckoning in the Local frame only).
    #[serde(deserialize_with = "nan_if_empty")]
    pub lat: f64,
    /// WGS-84 longitude, degrees; NaN (an empty cell) as `lat`.
    #[serde(deserialize_with = "nan_if_empty")]
    pub lon: f64,
    /// Yaw, degrees, ENU, counter-clockwise from east (the reference's convention).
    #[serde(deserialize_with = "nan_if_empty")]
    pub yaw: f64,
    /// Body-frame longitudinal velocity, m/s.
    #[serde(deserialize_with = "nan_if_empty")]
    pub vx: f64,
    /// Body-frame lateral velocity, m/s; NaN (an empty cell) when not estimated.
    #[serde(deserialize_with = "nan_if_empty")]
    pub vy: f64,
    /// Yaw rate, rad/s.
    #[serde(deserialize_with = "nan_if_empty")]
    pub yaw_rate: f64,
    /// Side-slip angle β = atan(vy / vx), rad; NaN (an empty cell) when not estimated.
    #[serde(deserialize_with = "nan_if_empty")]
    pub beta: f64,
    /// 1-σ of x, m.
    #[serde(deserialize_with = "nan_if_empty")]
    pub sd_x: f64,
    /// 1-σ of y, m.
    #[serde(deserialize_with = "nan_if_empty")]
    pub sd_y: f64,
    /// 1-σ of yaw, degrees.
    #[serde(deserialize_with = "nan_if_empty")]
    pub sd_yaw: f64,
    /// 1-σ of vx, m/s.
    #[serde(deserialize_with = "nan_if_empty")]
    pub sd_vx: f64,
    /// 1-σ of vy, m/s; NaN (an empty cell) when not estimated.
    #[serde(deserialize_with = "nan_if_empty")]
    pub sd_vy: f64,
    /// 1-σ of the yaw rate, rad/s.
    #[serde(deserialize_with = "nan_if_empty")]
    pub sd_yaw_rate: f64,
}

/// A number, or NaN for an empty cell (a state not estimated, one of
/// [`MAY_BE_EMPTY`]; the reader refuses it elsewhere).
fn nan_if_empty<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let v: Option<f64> = serde::Deserialize::deserialize(d)?;
    Ok(v.unwrap_or(f64::NAN))
}

impl StateRow {
    /// The row as numbers in [`ESTIMATE_COLUMNS`] order.
    pub fn values(&self) -> [f64; 16] {
        [
            self.t,
            self.x,
            self.y,
            self.lat,
            self.lon,
            self.yaw,
            self.vx,
            self.vy,
            self.yaw_rate,
            self.beta,
            self.sd_x,
            self.sd_y,
            self.sd_yaw,
            self.sd_vx,
            self.sd_vy,
            self.sd_yaw_rate,
        ]
    }

    /// A row from numbers in [`ESTIMATE_COLUMNS`] order.
    pub fn from_values(v: [f64; 16]) -> Self {
        StateRow {
            t: v[0],
            x: v[1],
            y: v[2],
            lat: v[3],
            lon: v[4],
            yaw: v[5],
            vx: v[6],
            vy: v[7],
            yaw_rate: v[8],
            beta: v[9],
            sd_x: v[10],
            sd_y: v[11],
            sd_yaw: v[12],
            sd_vx: v[13],
            sd_vy: v[14],
            sd_yaw_rate: v[15],
        }
    }
}
