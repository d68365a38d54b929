//! WGS-84 geodesy: geodetic ↔ ECEF ↔ ENU and the Local frame.
//!
//! Exact transforms of eq. 2.5–2.11 of the thesis (not the per-track
//! constants of eq. 3.2): geodetic → ECEF in closed form, ECEF → geodetic by
//! Bowring's method iterated to sub-micrometre, and the rotation to a local
//! East-North-Up tangent plane. The Local frame of eq. 3.3 is that ENU plane
//! rotated so that its x-axis points along an initial heading.

/// WGS-84 semi-major axis a, m.
pub const WGS84_A: f64 = 6_378_137.0;
/// WGS-84 flattening f.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// First eccentricity squared e² = f (2 − f).
pub const WGS84_E2: f64 = WGS84_F * (2.0 - WGS84_F);

/// Geodetic (lat°, lon°, h m) → ECEF (m), eq. 2.5–2.7.
pub fn geodetic_to_ecef(lat_deg: f64, lon_deg: f64, h: f64) -> [f64; 3] {
    let (lat, lon) = (lat_deg.to_radians(), lon_deg.to_radians());
    let (sl, cl) = lat.sin_cos();
    let n = WGS84_A / (1.0 - WGS84_E2 * sl * sl).sqrt();
    [
        (n + h) * cl * lon.cos(),
        (n + h) * cl * lon.sin(),
        (n * (1.0 - WGS84_E2) + h) * sl,
    ]
}

/// ECEF (m) → geodetic (lat°, lon°, h m), Bowring's method with iterations.
pub fn ecef_to_geodetic(p: [f64; 3]) -> (f64, f64, f64) {
    let [x, y, z] = p;
    let lon = y.atan2(x);
    let r = x.hypot(y);
    let b = WGS84_A * (1.0 - WGS84_F);
    let ep2 = (WGS84_A * WGS84_A - b * b) / (b * b);
    // (sin, cos) of the angle whose tangent is u / v.
    let unit = |u: f64, v: f64| {
        let h = (u * u + v * v).sqrt();
        if h > 0.0 {
            (u / h, v / h)
        } else {
            (0.0, 1.0)
        }
    };
    // Bowring's initial parametric latitude β (tan β = a z / (b r)), then
    // fixed-point refinement of the latitude φ and of β (tan β = (1 − f)
    // tan φ), carried as (sin, cos) pairs so that a round costs one square
    // root instead of two arctangents and three sines; cubic convergence:
    // on the Earth's surface two or three rounds reach the fixed point.
    let (mut sb, mut cb) = unit(WGS84_A * z, b * r);
    let (mut sl, mut cl) = (f64::NAN, f64::NAN);
    for _ in 0..5 {
        let (s, c) = unit(
            z + ep2 * b * sb.powi(3),
            r - WGS84_E2 * WGS84_A * cb.powi(3),
        );
        if s == sl && c == cl {
            break;
        }
        (sl, cl) = (s, c);
        (sb, cb) = unit((1.0 - WGS84_F) * sl, cl);
    }
    let lat = sl.atan2(cl);
    let n = WGS84_A / (1.0 - WGS84_E2 * sl * sl).sqrt();
    let h = if cl.abs() > 1e-10 {
        r / cl - n
    } else {
        z.abs() / sl.abs() - n * (1.0 - WGS84_E2)
    };
    (lat.to_degrees(), lon.to_degrees(), h)
}

/// A local East-North-Up tangent plane at an origin (eq. 2.8–2.11).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Enu {
    origin_ecef: [f64; 3],
    /// Rows: east, north, up unit vectors in ECEF.
    rot: [[f64; 3]; 3],
    /// Origin latitude, degrees.
    pub lat0: f64,
    /// Origin longitude, degrees.
    pub lon0: f64,
    /// Origin height, m.
    pub h0: f64,
}

impl Enu {
    /// The ENU plane at (lat°, lon°, h m).
    pub fn new(lat_deg: f64, lon_deg: f64, h: f64) -> Self {
        let (sl, cl) = lat_deg.to_radians().sin_cos();
        let (so, co) = lon_deg.to_radians().sin_cos();
        Enu {
            origin_ecef: geodetic_to_ecef(lat_deg, lon_deg, h),
            rot: [
                [-so, co, 0.0],
                [-sl * co, -sl * so, cl],
                [cl * co, cl * so, sl],
            ],
            lat0: lat_deg,
            lon0: lon_deg,
            h0: h,
        }
    }

    /// Geodetic → ENU (east, north, up), m.
    pub fn to_enu(&self, lat_deg: f64, lon_deg: f64, h: f64) -> [f64; 3] {
        let p = geodetic_to_ecef(lat_deg, lon_deg, h);
        let d = [
            p[0] - self.origin_ecef[0],
            p[1] - self.origin_ecef[1],
            p[2] - self.origin_ecef[2],
        ];
        let r = &self.rot;
        [
            r[0][0] * d[0] + r[0][1] * d[1] + r[0][2] * d[2],
            r[1][0] * d[0] + r[1][1] * d[1] + r[1][2] * d[2],
            r[2][0] * d[0] + r[2][1] * d[1] + r[2][2] * d[2],
        ]
    }

    /// ENU (m) → geodetic (lat°, lon°, h m); NaN for an origin that is not
    /// on the Earth (NaN: a log without GPS and without a reference).
    pub fn to_geodetic(&self, enu: [f64; 3]) -> (f64, f64, f64) {
        if !self.origin_ecef.iter().all(|v| v.is_finite()) {
            return (f64::NAN, f64::NAN, f64::NAN);
        }
        let r = &self.rot;
        let mut p = self.origin_ecef;
        for (i, pi) in p.iter_mut().enumerate() {
            *pi += r[0][i] * enu[0] + r[1][i] * enu[1] + r[2][i] * enu[2];
        }
        ecef_to_geodetic(p)
    }
}

/// The Local frame of eq. 3.3: ENU at an origin, rotated so that x points
/// along `heading0` (rad, ENU, counter-clockwise from east); y to its left.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalFrame {
    pub enu: Enu,
    /// Initial heading ψ0, rad, ENU counter-clockwise from east.
    heading0: f64,
    /// (sin ψ0, cos ψ0): every estimate row is rotated with them.
    sin_cos0: (f64, f64),
}

impl LocalFrame {
    /// A Local frame with origin (lat°, lon°, h m) and initial heading ψ0 (rad).
    pub fn new(lat_deg: f64, lon_deg: f64, h: f64, heading0: f64) -> Self {
        LocalFrame {
            enu: Enu::new(lat_deg, lon_deg, h),
            heading0,
            sin_cos0: heading0.sin_cos(),
        }
    }

    /// The same origin with initial heading ψ0 (rad).
    pub fn with_heading(self, heading0: f64) -> Self {
        LocalFrame {
            heading0,
            sin_cos0: heading0.sin_cos(),
            ..self
        }
    }

    /// Initial heading ψ0, rad, ENU counter-clockwise from east.
    pub fn heading0(&self) -> f64 {
        self.heading0
    }

    /// (sin ψ0, cos ψ0).
    pub fn heading0_sin_cos(&self) -> (f64, f64) {
        self.sin_cos0
    }

    /// Geodetic → Local (x, y), m; the height is taken as the origin's.
    pub fn to_local(&self, lat_deg: f64, lon_deg: f64) -> (f64, f64) {
        let [e, n, _] = self.enu.to_enu(lat_deg, lon_deg, self.enu.h0);
        self.enu_to_local(e, n)
    }

    /// Local (x, y) → geodetic (lat°, lon°) at the origin's height.
    pub fn to_geodetic(&self, x: f64, y: f64) -> (f64, f64) {
        let (e, n) = self.local_to_enu(x, y);
        let (lat, lon, _) = self.enu.to_geodetic([e, n, 0.0]);
        (lat, lon)
    }

    /// ENU (e, n) → Local (x, y).
    pub fn enu_to_local(&self, e: f64, n: f64) -> (f64, f64) {
        let (s, c) = self.sin_cos0;
        (c * e + s * n, -s * e + c * n)
    }

    /// Local (x, y) → ENU (e, n).
    pub fn local_to_enu(&self, x: f64, y: f64) -> (f64, f64) {
        let (s, c) = self.sin_cos0;
        (c * x - s * y, s * x + c * y)
    }
}

/// NMEA course over ground (degrees clockwise from true north) → ENU yaw (rad,
/// counter-clockwise from east).
pub fn course_deg_to_enu_yaw(course_deg: f64) -> f64 {
    wrap_pi((90.0 - course_deg).to_radians())
}

/// Wraps an angle to (−π, π].
pub fn wrap_pi(a: f64) -> f64 {
    let mut w = a.rem_euclid(std::f64::consts::TAU);
    if w > std::f64::consts::PI {
        w -= std::f64::consts::TAU;
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap() {
        assert!((wrap_pi(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_pi(-0.5) + 0.5).abs() < 1e-15);
        assert!((course_deg_to_enu_yaw(0.0) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!(course_deg_to_enu_yaw(90.0).abs() < 1e-12);
    }
}
