//! The fast decimal parser of CSV cells (Clinger's fast path): exact,
//! allocation-free, the standard parser the fallback and the reference.

/// The bytes of `w` (eight bytes, the first in the low bits) below 45:
/// their high bits set, every other bit clear. Exact per byte: `(b & 0x7f)
/// + 83` never carries into the next byte and reaches 128 exactly when
/// `b & 0x7f` ≥ 45; or-ing `w` excludes the bytes ≥ 128.
pub(super) fn below_45(w: u64) -> u64 {
    const LOW7: u64 = 0x7f7f_7f7f_7f7f_7f7f;
    const HIGH: u64 = 0x8080_8080_8080_8080;
    !(((w & LOW7) + 0x5353_5353_5353_5353) | w) & HIGH
}

/// Powers of ten that are exact in an f64 (10²² < 2⁵³·2²²).
pub(super) const EXACT_POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// The common case of a cell, `[+-]digits[.digits]` with at most 15
/// significant digits, parsed without going through `str` (Clinger's fast
/// path: the digits m < 10¹⁵ < 2⁵³ and 10^k, k ≤ 22, are exact doubles, so
/// the one IEEE division m / 10^k is the correctly rounded value, the same
/// as `str::parse` gives). None for anything else (exponents, more digits,
/// `inf`, bad text): the caller then takes the standard parser, which also
/// words the error. Why: the UTF-8 check and the general parser were a
/// large part of the CSV reading (`docs/performance.md`).
#[inline(always)]
pub(super) fn parse_decimal(b: &[u8]) -> Option<f64> {
    let (neg, digits) = match b.first()? {
        b'-' => (true, &b[1..]),
        b'+' => (false, &b[1..]),
        _ => (false, b),
    };
    // No overflow check per digit: up to 19 digits cannot overflow (10¹⁹
    // < 2⁶⁴); longer ones (leading zeros can make them valid) take the
    // careful loop below.
    let mut m: u64 = 0;
    let mut i = 0;
    digit_run(digits, &mut i, &mut m);
    let int_digits = i;
    let mut k = 0;
    if digits.get(i) == Some(&b'.') {
        i += 1;
        let frac = i;
        digit_run(digits, &mut i, &mut m);
        k = i - frac;
    }
    if i != digits.len() || int_digits + k == 0 {
        return None;
    }
    if int_digits + k > 19 {
        return parse_decimal_long(neg, digits);
    }
    // m ≥ 10¹⁵ exactly when there are more than 15 significant digits.
    if m >= 1_000_000_000_000_000 {
        return None;
    }
    let v = m as f64 / *EXACT_POW10.get(k)?;
    Some(if neg { -v } else { v })
}

/// Appends the decimal digits of `b` from `*i` on to `m` (m ← 10 m + d,
/// wrapping), stopping at the first non-digit; `*i` ends there.
#[inline(always)]
pub(super) fn digit_run(b: &[u8], i: &mut usize, m: &mut u64) {
    while let Some(&c) = b.get(*i) {
        let d = c.wrapping_sub(b'0');
        if d > 9 {
            break;
        }
        *m = m.wrapping_mul(10).wrapping_add(u64::from(d));
        *i += 1;
    }
}

/// [`parse_decimal`] of well-formed `digits[.digits]` with more than 19
/// digits: counts significant digits as it goes, so m cannot overflow.
#[cold]
#[inline(never)]
pub(super) fn parse_decimal_long(neg: bool, digits: &[u8]) -> Option<f64> {
    let mut m: u64 = 0;
    let mut significant = 0usize;
    let mut frac: Option<usize> = None;
    for &c in digits {
        if c == b'.' {
            frac = Some(0);
            continue;
        }
        if m != 0 || c != b'0' {
            significant += 1;
            if significant > 15 {
                return None;
            }
        }
        m = m * 10 + u64::from(c - b'0');
        if let Some(f) = frac.as_mut() {
            *f += 1;
        }
    }
    let v = m as f64 / *EXACT_POW10.get(frac.unwrap_or(0))?;
    Some(if neg { -v } else { v })
}

#[cfg(test)]
mod tests {
    use super::parse_decimal;
    use proptest::prelude::*;

    /// The reference is the standard library's correctly rounded parser.
    fn std_parse(s: &str) -> Option<f64> {
        s.parse().ok()
    }

    #[test]
    fn fast_path_cases_by_hand() {
        for s in [
            "0",
            "-0",
            "+0",
            "0.0",
            "-0.0",
            "1",
            "1.",
            ".5",
            "-.5",
            "46408.580034",
            "0.1",
            "0.000123",
            "123456789012345",
            "-12345.6789012345",
            "9.99999999999999",
            "0.0000000000000000000001",
        ] {
            let fast = parse_decimal(s.as_bytes()).unwrap_or_else(|| panic!("{s} not taken"));
            let std = std_parse(s).unwrap();
            assert_eq!(fast.to_bits(), std.to_bits(), "{s}");
        }
        // Outside the fast path: left to the standard parser.
        for s in [
            "",
            "-",
            "+",
            ".",
            "1e3",
            "1.5E-3",
            "inf",
            "NaN",
            "1..2",
            "1,5",
            "0x10",
            " 1",
            "1234567890123456",
            "0.00000000000000000000001",
            "1.0000000000000000",
        ] {
            assert!(parse_decimal(s.as_bytes()).is_none(), "{s}");
        }
    }

    proptest! {
        /// Any `[+-]digits[.digits]` string: the fast path either declines
        /// or gives the standard parser's value bit for bit.
        #[test]
        fn fast_path_equals_std_parse(
            sign in prop::sample::select(vec!["", "-", "+"]),
            int in "[0-9]{0,18}",
            frac in prop::option::of("[0-9]{0,24}"),
        ) {
            let s = match &frac {
                Some(f) => format!("{sign}{int}.{f}"),
                None => format!("{sign}{int}"),
            };
            match (parse_decimal(s.as_bytes()), std_parse(&s)) {
                (Some(a), Some(b)) => prop_assert_eq!(a.to_bits(), b.to_bits(), "{}", s),
                (Some(a), None) => prop_assert!(false, "{} gave {} but std rejects it", s, a),
                (None, _) => {}
            }
        }

        /// Leading zeros (more than 19 digits in all take the careful
        /// loop): the same as the standard parser, and taken up to 15
        /// significant digits and 22 decimals.
        #[test]
        fn fast_path_with_leading_zeros(
            sign in prop::sample::select(vec!["", "-"]),
            lead in "0{0,22}",
            int in "[1-9]?[0-9]{0,3}",
            frac_lead in "0{0,22}",
            frac in "[1-9]?[0-9]{0,4}",
        ) {
            let s = format!("{sign}{lead}{int}.{frac_lead}{frac}");
            let k = frac_lead.len() + frac.len();
            let significant = format!("{int}{frac_lead}{frac}").trim_start_matches('0').len();
            match (parse_decimal(s.as_bytes()), std_parse(&s)) {
                (Some(a), Some(b)) => prop_assert_eq!(a.to_bits(), b.to_bits(), "{}", s),
                (Some(a), None) => prop_assert!(false, "{} gave {} but std rejects it", s, a),
                (None, _) => prop_assert!(k > 22 || significant > 15, "{} not taken", s),
            }
        }
    }
}
