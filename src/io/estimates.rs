//! `estimates.csv` (SPEC section 4): writing, and reading back for `cep`,
//! `plot` and `report`.
use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};
use crate::io::cells::Rows;
use crate::io::output::write_atomic;
use crate::trajectory::{StateRow, ESTIMATE_COLUMNS, MAY_BE_EMPTY};

/// Decimals of each column of [`ESTIMATE_COLUMNS`]: latitude and longitude
/// 9 (0.1 mm), times and angles in rad 6, the rest 4.
pub const ESTIMATE_DECIMALS: [usize; 16] = [6, 4, 4, 9, 9, 4, 4, 4, 6, 6, 4, 4, 4, 4, 4, 6];

/// Writes `estimates.csv` atomically, with [`ESTIMATE_DECIMALS`] decimals
/// per column (the text is the same as `format!("{:.N}")` would give, see
/// [`push_fixed`], but formed without `core::fmt`; see `docs/performance.md`).
pub fn write_estimates_csv(path: &Path, rows: &[StateRow], force: bool) -> Result<()> {
    write_estimates_csv_from(path, force, |emit| rows.iter().try_for_each(emit))
}

/// [`write_estimates_csv`] of the rows `rows` hands, one at a time in time
/// order, to the line writer it is given (rows that are not all held: a
/// long log's, read back from a temporary file).
pub fn write_estimates_csv_from(
    path: &Path,
    force: bool,
    rows: impl FnOnce(&mut dyn FnMut(&StateRow) -> Result<()>) -> Result<()>,
) -> Result<()> {
    write_atomic(path, force, |w| {
        let e = |err: std::io::Error| Error::io(path, err);
        writeln!(w, "{}", ESTIMATE_COLUMNS.join(",")).map_err(e)?;
        let mut line = Vec::with_capacity(256);
        rows(&mut |r| {
            line.clear();
            push_row(&mut line, r);
            w.write_all(&line).map_err(e)
        })
    })
}

/// Appends one `estimates.csv` line (with its newline) for `r`.
pub fn push_row(line: &mut Vec<u8>, r: &StateRow) {
    for (k, (v, d)) in r.values().iter().zip(ESTIMATE_DECIMALS).enumerate() {
        if k > 0 {
            line.push(b',');
        }
        // A state not estimated (NaN: side-slip without steering) is an
        // empty cell (SPEC section 4).
        if !v.is_nan() {
            push_fixed(line, *v, d);
        }
    }
    line.push(b'\n');
}

const POW10: [u64; 10] = [
    1,
    10,
    100,
    1_000,
    10_000,
    100_000,
    1_000_000,
    10_000_000,
    100_000_000,
    1_000_000_000,
];

/// Appends `v` with `decimals` digits after the point, exactly as
/// `format!("{v:.decimals$}")` writes it: the decimal nearest to the binary
/// value, ties to even, a `-` for every negative value (also one that
/// rounds to zero, and −0). Exact integer arithmetic: v = m·2^e with
/// m < 2⁵³, so m·10^d < 2⁸³ fits a u128 and is shifted right by −e with
/// the rounding done on the remainder. Falls back to `format!` for
/// |v| ≥ 2⁵², non-finite values and more than 9 decimals.
///
/// Speed (one call per cell of every row, 16 per IMU step): `decimals`
/// becomes a constant of [`push_fixed_d`] (so dividing by 10^d is a
/// multiplication, not a hardware division), and the text is written in
/// place into 32 bytes the line has grown by and then cut to length (no
/// temporary buffers and no `memcpy` calls).
pub fn push_fixed(out: &mut Vec<u8>, v: f64, decimals: usize) {
    match decimals {
        0 => push_fixed_d::<0>(out, v),
        1 => push_fixed_d::<1>(out, v),
        2 => push_fixed_d::<2>(out, v),
        3 => push_fixed_d::<3>(out, v),
        4 => push_fixed_d::<4>(out, v),
        5 => push_fixed_d::<5>(out, v),
        6 => push_fixed_d::<6>(out, v),
        7 => push_fixed_d::<7>(out, v),
        8 => push_fixed_d::<8>(out, v),
        9 => push_fixed_d::<9>(out, v),
        _ => out.extend_from_slice(format!("{v:.decimals$}").as_bytes()),
    }
}

/// [`push_fixed`] with `D` ≤ 9 decimals.
fn push_fixed_d<const D: usize>(out: &mut Vec<u8>, v: f64) {
    let bits = v.to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i32;
    let frac = bits & ((1u64 << 52) - 1);
    let (m, e) = if biased == 0 {
        (frac, -1074)
    } else {
        (frac | (1u64 << 52), biased - 1075)
    };
    if biased == 0x7ff || e >= 0 {
        out.extend_from_slice(format!("{v:.D$}").as_bytes());
        return;
    }
    let p = POW10[D];
    let n = u128::from(m) * u128::from(p);
    let shift = (-e) as u32;
    let q = if shift >= 128 {
        0 // n < 2⁸³: far below one half
    } else {
        let q = n >> shift;
        let rem = n - (q << shift);
        let half = 1u128 << (shift - 1);
        if rem > half || (rem == half && q & 1 == 1) {
            q + 1
        } else {
            q
        }
    };
    // |v| < 2⁵²: at most 16 integer digits, a sign, a point and 9
    // decimals, 27 bytes.
    let start = out.len();
    out.resize(start + 32, 0);
    let buf = &mut out[start..];
    let mut len = 0;
    if bits >> 63 == 1 {
        buf[0] = b'-';
        len = 1;
    }
    // 64-bit arithmetic when the scaled value fits (every |v| < 1.8e10 at
    // 9 decimals): the 128-bit division is a library call.
    let (int, fr) = match u64::try_from(q) {
        Ok(q) => (q / p, q % p),
        Err(_) => ((q / u128::from(p)) as u64, (q % u128::from(p)) as u64),
    };
    len += write_u64(&mut buf[len..len + 17], int);
    if D > 0 {
        // The fraction as D digits, zero-padded: two digits per
        // division, from a table of "00".."99".
        buf[len] = b'.';
        let digits = &mut buf[len + 1..len + 1 + D];
        let mut f = fr;
        let mut k = D;
        while k >= 2 {
            let pair = (f % 100) as usize * 2;
            digits[k - 2..k].copy_from_slice(&DIGIT_PAIRS[pair..pair + 2]);
            f /= 100;
            k -= 2;
        }
        if k == 1 {
            digits[0] = b'0' + (f % 10) as u8;
        }
        len += 1 + D;
    }
    out.truncate(start + len);
}

/// "00", "01", …, "99", concatenated.
const DIGIT_PAIRS: &[u8; 200] = b"0001020304050607080910111213141516171819\
2021222324252627282930313233343536373839\
4041424344454647484950515253545556575859\
6061626364656667686970717273747576777879\
8081828384858687888990919293949596979899";

/// Writes the decimal digits of `n` (< 10¹⁷) at the start of `buf`;
/// returns how many.
fn write_u64(buf: &mut [u8], n: u64) -> usize {
    let digits = n.checked_ilog10().unwrap_or(0) as usize + 1;
    let mut n = n;
    for i in (0..digits).rev() {
        buf[i] = b'0' + (n % 10) as u8;
        n /= 10;
    }
    digits
}

/// Reads an `estimates.csv` written by [`write_estimates_csv`] (column order
/// free; every column of [`ESTIMATE_COLUMNS`] required, each finite, or
/// empty in a column of [`MAY_BE_EMPTY`]).
pub fn read_estimates_csv(path: &Path) -> Result<Vec<StateRow>> {
    // `StateRow`'s fields are the columns; serde reads them by name.
    let rows = Rows::open(path, &ESTIMATE_COLUMNS)?.read(|row: StateRow, rec| {
        for (v, name) in row.values().iter().zip(ESTIMATE_COLUMNS) {
            // An empty cell reads as NaN: kept in a column that may be empty.
            if v.is_nan() && rec.cell(name).is_empty() {
                if MAY_BE_EMPTY.contains(&name) {
                    continue;
                }
                return Err(rec.bad_cell(name, "empty cell:"));
            }
            rec.finite(name, *v)?;
        }
        Ok((row, rec.line))
    })?;
    if let Some(w) = rows.windows(2).find(|w| w[1].0.t < w[0].0.t) {
        return Err(Error::TimeBackwards {
            path: path.into(),
            line: w[1].1,
            previous: w[0].0.t,
            t: w[1].0.t,
        });
    }
    if rows.is_empty() {
        return Err(Error::Empty { path: path.into() });
    }
    Ok(rows.into_iter().map(|(r, _)| r).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixed(v: f64, d: usize) -> String {
        let mut b = Vec::new();
        push_fixed(&mut b, v, d);
        String::from_utf8(b).unwrap()
    }

    /// The reference is the standard library's exact formatter.
    #[test]
    fn push_fixed_equals_std_format() {
        let mut vals = vec![
            0.0,
            -0.0,
            0.5,
            1.5,
            2.5,
            -2.5,
            0.125,
            0.375,
            1e-12,
            -1e-12,
            5e-324,
            -5e-324,
            0.000_05,
            0.000_15,
            1.000_05,
            123_456.789_012_345,
            4_503_599_627_370_495.5,
            4_503_599_627_370_496.0,
            1e300,
            -1e300,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            59.329_323_1,
            18.068_580_8,
            -0.000_049_999_999,
        ];
        // Exact ties at every decimal count: k / 2^j, and pseudo-random values
        // over many magnitudes (splitmix64).
        for j in 1..12 {
            for k in 0..40 {
                vals.push(k as f64 / f64::from(1u32 << j));
                vals.push(-(k as f64) / f64::from(1u32 << j) * 1e-3);
            }
        }
        let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
        for _ in 0..200_000 {
            x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = x;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^= z >> 31;
            let mant = (z >> 11) as f64 / (1u64 << 53) as f64;
            let exp = ((z & 0x3f) as i32) - 40;
            let sign = if z & 0x40 == 0 { 1.0 } else { -1.0 };
            vals.push(sign * mant * 2f64.powi(exp));
        }
        for v in vals {
            for d in 0..=10 {
                assert_eq!(fixed(v, d), format!("{v:.d$}"), "{v:e} with {d} decimals");
            }
        }
        // Appending keeps what the line holds.
        let mut b = b"x,".to_vec();
        push_fixed(&mut b, -1.5, 2);
        push_fixed(&mut b, 4_503_599_627_370_495.5, 9);
        assert_eq!(b, b"x,-1.504503599627370495.500000000");
    }

    /// A row of `estimates.csv` with the cell of `empty` (a column name)
    /// left empty, read back.
    fn read_with_empty(empty: &str) -> Result<Vec<StateRow>> {
        let cells: Vec<&str> = ESTIMATE_COLUMNS
            .iter()
            .map(|&c| if c == empty { "" } else { "1" })
            .collect();
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("estimates.csv");
        let text = format!("{}\n{}\n", ESTIMATE_COLUMNS.join(","), cells.join(","));
        std::fs::write(&p, text).unwrap();
        read_estimates_csv(&p)
    }

    #[test]
    fn only_the_columns_that_may_be_empty_read_an_empty_cell() {
        for c in ESTIMATE_COLUMNS {
            let r = read_with_empty(c);
            if MAY_BE_EMPTY.contains(&c) {
                let v = r.expect("may be empty")[0].values();
                for (x, name) in v.iter().zip(ESTIMATE_COLUMNS) {
                    assert_eq!(x.is_nan(), name == c, "{name}");
                }
            } else {
                let e = r.expect_err("must not be empty").to_string();
                assert!(e.contains(&format!(":2: column `{c}`: empty cell")), "{e}");
            }
        }
    }
}
