//! Slip angles, α = −atan(v_lat / |v_long|) (eq. 2.17), with an arctangent
//! that the compiler can inline.
//!
//! Why it exists: the dynamics UKF evaluates the tyre forces of four wheels
//! at 21 sigma-point states per IMU step, 84 arctangents per step. The C
//! library's `atan` is an out-of-line call that saves and restores the
//! floating-point environment and checks for its slow, correctly rounded
//! path (its cost is in `docs/performance.md`). [`atan`] here is S. L. Moshier's Cephes
//! `atan` (range reduction to |x| ≤ 0.66 by the identities
//! atan x = π/2 − atan(1/x) and atan x = π/4 + atan((x − 1)/(x + 1)), then a
//! degree 4/5 rational function of x², the extra bits of π/4 added
//! separately): relative error below 2.2·10⁻¹⁶ (≈ 1 ulp), inlined. Slip
//! angles are small, so the unreduced branch is
//! the one taken and predicted.
//!
//! The simulator (`sim/`) keeps the C library's `atan`: the logs the
//! estimator is tested on are not made with the estimator's arithmetic.

/// Wheel speeds below this (m/s) are clamped when forming slip angles.
pub const V_MIN: f64 = 0.1;

/// tan(3π/8) = 1 + √2: above it, atan x = π/2 − atan(1/x).
const TAN_3PI_8: f64 = 2.414_213_562_373_095;
/// Below it the rational function is used directly.
const REDUCE_BELOW: f64 = 0.66;
/// π/2 − fl(π/2): the bits of π/2 that an f64 does not hold.
const PI_2_LO: f64 = 6.123_233_995_736_766e-17;

/// Numerator P(z) coefficients (z = x²), highest power first (Cephes atan.c).
const P: [f64; 5] = [
    -8.750_608_600_031_904e-1,
    -1.615_753_718_733_365e1,
    -7.500_855_792_314_705e1,
    -1.228_866_684_490_136e2,
    -6.485_021_904_942_025e1,
];
/// Denominator Q(z) coefficients, leading 1 omitted, highest power first.
const Q: [f64; 5] = [
    2.485_846_490_142_306e1,
    1.650_270_098_316_988e2,
    4.328_810_604_912_903e2,
    4.853_903_996_359_137e2,
    1.945_506_571_482_614e2,
];

/// Arctangent of `x`, rad, within 2.2·10⁻¹⁶ relative of the exact value
/// (tested against the C library's on a grid from 10⁻³⁰⁰ to 10³⁰⁰; NaN for
/// NaN, ±π/2 for ±∞).
#[inline]
pub fn atan(x: f64) -> f64 {
    atan_ratio(x, 1.0)
}

/// atan(y / x), rad, for x > 0, with one division: the range reduction is
/// done on the ratio's parts, (|y| − x)/(|y| + x) and −x/|y| in place of
/// (a − 1)/(a + 1) and −1/a for a = |y|/x (which also skips the rounding
/// of a).
#[inline(always)]
pub fn atan_ratio(y: f64, x: f64) -> f64 {
    let a = y.abs();
    let (num, den, base, lo) = if a > TAN_3PI_8 * x {
        (-x, a, std::f64::consts::FRAC_PI_2, PI_2_LO)
    } else if a > REDUCE_BELOW * x {
        (a - x, a + x, std::f64::consts::FRAC_PI_4, 0.5 * PI_2_LO)
    } else {
        (a, x, 0.0, 0.0)
    };
    let r = base + (atan_reduced(num / den) + lo);
    r.copysign(y)
}

/// atan t for |t| ≤ 0.66: t + t·z·P(z)/Q(z), z = t².
#[inline(always)]
fn atan_reduced(t: f64) -> f64 {
    let z = t * t;
    let p = (((P[0] * z + P[1]) * z + P[2]) * z + P[3]) * z + P[4];
    let q = ((((z + Q[0]) * z + Q[1]) * z + Q[2]) * z + Q[3]) * z + Q[4];
    t * (z * p / q) + t
}

/// Slip angle α of a wheel, rad, from its velocity along (`v_long`) and
/// across (`v_lat`) its heading, m/s: α = −atan(v_lat / max(|v_long|, V_MIN)),
/// positive when the wheel's heading points left of its velocity.
#[inline]
pub fn slip_angle(v_lat: f64, v_long: f64) -> f64 {
    -atan_ratio(v_lat, v_long.abs().max(V_MIN))
}

/// [`slip_angle`] of four wheels at once (the same numbers, lane by lane).
///
/// When every wheel's |v_lat| ≤ 0.66 |v_long| (slip angles below 33°: all
/// but a skid) no range reduction is needed and the four arctangents are
/// one branch-free block that the compiler keeps in vector registers;
/// otherwise each wheel is [`slip_angle`], with [`atan_ratio`]'s
/// reduction. Both give the numbers of [`slip_angle`] (atan is odd and
/// the unreduced steps are exact under negation; only the sign of a zero
/// angle may differ).
#[inline(always)]
pub fn slip_angles(v_lat: &[f64; 4], v_long: &[f64; 4]) -> [f64; 4] {
    let x = v_long.map(|v| v.abs().max(V_MIN));
    let mut out = [0.0; 4];
    if (0..4).all(|i| v_lat[i].abs() <= REDUCE_BELOW * x[i]) {
        for i in 0..4 {
            out[i] = -atan_reduced(v_lat[i] / x[i]);
        }
    } else {
        for i in 0..4 {
            out[i] = slip_angle(v_lat[i], v_long[i]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place between two finite doubles of
    /// the same sign.
    fn ulps(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    #[test]
    fn atan_is_within_two_ulp_of_the_c_library() {
        let mut worst = 0;
        // Log-spaced over the whole range, both signs, plus the reduction edges.
        let mut xs: Vec<f64> = (-3000..=3000)
            .map(|i| 10f64.powf(i as f64 / 10.0))
            .collect();
        xs.extend((0..=20_000).map(|i| i as f64 * 2e-4)); // 0 .. 4, dense
        xs.extend([REDUCE_BELOW, TAN_3PI_8, 1.0, f64::MIN_POSITIVE, f64::MAX]);
        for &x in &xs {
            for x in [x, -x] {
                let (got, want) = (atan(x), x.atan());
                worst = worst.max(ulps(got, want));
            }
        }
        assert!(worst <= 2, "worst {worst} ulp");
    }

    #[test]
    fn atan_special_values() {
        assert_eq!(atan(0.0), 0.0);
        assert!(atan(-0.0).is_sign_negative());
        assert_eq!(atan(f64::INFINITY), std::f64::consts::FRAC_PI_2);
        assert_eq!(atan(f64::NEG_INFINITY), -std::f64::consts::FRAC_PI_2);
        assert!(atan(f64::NAN).is_nan());
        // atan 1 = π/4 exactly to the double.
        assert_eq!(atan(1.0), std::f64::consts::FRAC_PI_4);
    }

    #[test]
    fn slip_angle_of_a_wheel_moving_left_of_its_heading_is_negative() {
        // Velocity 10 m/s forward and 1 m/s to the left: the heading points
        // right of the velocity, α = −atan(0.1).
        assert!((slip_angle(1.0, 10.0) + 0.1f64.atan()).abs() < 1e-16);
        // Reversing does not flip the sign (|v_long|), standstill is finite.
        assert_eq!(slip_angle(1.0, -10.0), slip_angle(1.0, 10.0));
        assert!((slip_angle(0.05, 0.0) + 0.5f64.atan()).abs() < 1e-16);
        // Both paths of the four-wheel form: all small, and one skidding.
        for (lat, long) in [
            ([1.0, -3.0, 0.0, -0.0], [10.0, 20.0, -5.0, 0.01]),
            ([1.0, -3.0, 0.0, 40.0], [10.0, 2.0, -5.0, 0.01]),
        ] {
            let four = slip_angles(&lat, &long);
            for i in 0..4 {
                assert_eq!(four[i], slip_angle(lat[i], long[i]));
            }
        }
    }

    #[test]
    fn atan_ratio_is_within_three_ulp_of_atan_of_the_ratio() {
        // y/x rounds by ½ ulp before the C library's atan sees it; the
        // reduced form skips that rounding, so allow one ulp more.
        let mut worst = 0;
        for i in -400..=400 {
            for j in [1e-3, 0.1, 0.7, 1.0, 3.0, 1e3] {
                let y = 10f64.powf(i as f64 / 40.0) * if i % 2 == 0 { 1.0 } else { -1.0 };
                let (got, want) = (atan_ratio(y, j), (y / j).atan());
                worst = worst.max(ulps(got, want));
            }
        }
        assert!(worst <= 3, "worst {worst} ulp");
    }
}
