//! Exact rational numbers for certificates whose verdict must not depend on rounding.
//!
//! Parameters are given as decimal strings and read exactly: `"0.05"` is 1/20, whereas the
//! double nearest to 0.05 is 3602879701896397/72057594037927936. [`from_f64`] is available
//! for callers that only have a double; it converts the double's exact binary value, which
//! is in general *not* the decimal the user had in mind (so `from_f64(0.1)` ≠ 1/10).

use crate::CertificateError;
use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};

/// Parses an exact rational from a decimal (`"0.05"`, `"-1.5e-3"`, `"2"`, `"1E2"`) or a
/// fraction (`"1/20"`, `"-3/4"`). Surrounding whitespace is ignored.
///
/// A decimal `m.f·10^e` is the rational `(m f) / 10^{len(f)} · 10^e` exactly.
pub fn parse_decimal(input: &str) -> Result<BigRational, CertificateError> {
    let err = |reason: &str| CertificateError::Parse {
        input: input.to_string(),
        reason: reason.to_string(),
    };
    let s = input.trim();
    if s.is_empty() {
        return Err(err("empty string"));
    }
    if let Some((num, den)) = s.split_once('/') {
        let num = parse_decimal(num)?;
        let den = parse_decimal(den)?;
        if den.is_zero() {
            return Err(err("zero denominator"));
        }
        return Ok(num / den);
    }
    let (mantissa, exponent) = match s.find(['e', 'E']) {
        Some(pos) => {
            let exp: i64 = s[pos + 1..]
                .parse()
                .map_err(|_| err("exponent is not an integer"))?;
            (&s[..pos], exp)
        }
        None => (s, 0),
    };
    let (negative, digits) = match mantissa.strip_prefix('-') {
        Some(rest) => (true, rest),
        None => (false, mantissa.strip_prefix('+').unwrap_or(mantissa)),
    };
    let (int_part, frac_part) = match digits.split_once('.') {
        Some((i, f)) => (i, f),
        None => (digits, ""),
    };
    if int_part.is_empty() && frac_part.is_empty() {
        return Err(err("no digits"));
    }
    if !int_part
        .chars()
        .chain(frac_part.chars())
        .all(|c| c.is_ascii_digit())
    {
        return Err(err(
            "expected digits, an optional point and an optional exponent",
        ));
    }
    if exponent.unsigned_abs() > 10_000 {
        return Err(err("exponent out of range (|e| > 10000)"));
    }
    let all_digits = format!("{int_part}{frac_part}");
    let mut numer: BigInt = all_digits.parse().map_err(|_| err("bad digits"))?;
    if negative {
        numer = -numer;
    }
    let scale = exponent - frac_part.len() as i64;
    let ten = BigInt::from(10);
    let power = num_traits::pow(ten, scale.unsigned_abs() as usize);
    Ok(if scale >= 0 {
        BigRational::from_integer(numer * power)
    } else {
        BigRational::new(numer, power)
    })
}

/// The exact binary value of a finite double (`Err` for NaN and infinities).
pub fn from_f64(x: f64) -> Result<BigRational, CertificateError> {
    CertificateError::check_finite("x", x)?;
    BigRational::from_float(x).ok_or(CertificateError::NonFinite { name: "x" })
}

/// The integer `n` as a rational.
pub fn int(n: i64) -> BigRational {
    BigRational::from_integer(BigInt::from(n))
}

/// The rational `n/d` (`d ≠ 0`; callers pass literal denominators).
pub fn ratio(n: i64, d: i64) -> BigRational {
    BigRational::new(BigInt::from(n), BigInt::from(d))
}

/// The nearest double to `q` (correctly rounded; ±∞ beyond the double range).
pub fn to_f64(q: &BigRational) -> f64 {
    // `to_f64` of a `Ratio<BigInt>` only fails for NaN, which a rational never is.
    q.to_f64().unwrap_or(f64::NAN)
}

/// ⌈q⌉ as a `u64`, or `Err` if it is negative or too large.
pub fn ceil_u64(name: &'static str, q: &BigRational) -> Result<u64, CertificateError> {
    to_u64(name, &q.ceil().to_integer())
}

/// ⌊q⌋ as a `u64`, or `Err` if it is negative or too large.
pub fn floor_u64(name: &'static str, q: &BigRational) -> Result<u64, CertificateError> {
    to_u64(name, &q.floor().to_integer())
}

fn to_u64(name: &'static str, n: &BigInt) -> Result<u64, CertificateError> {
    if n.is_negative() {
        return Err(CertificateError::invalid(
            name,
            format!("is negative ({n})"),
        ));
    }
    n.to_u64()
        .ok_or_else(|| CertificateError::invalid(name, format!("is too large ({n})")))
}

/// `Err` unless `q > 0`.
pub fn check_positive(name: &'static str, q: &BigRational) -> Result<(), CertificateError> {
    if q.is_positive() {
        Ok(())
    } else {
        Err(CertificateError::invalid(
            name,
            format!("must be > 0, got {q}"),
        ))
    }
}

/// The rational one.
pub fn one() -> BigRational {
    BigRational::one()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimals_are_exact() {
        assert_eq!(parse_decimal("0.05").unwrap(), ratio(1, 20));
        assert_eq!(parse_decimal(" 0.025 ").unwrap(), ratio(1, 40));
        assert_eq!(parse_decimal("-1.5e-3").unwrap(), ratio(-3, 2000));
        assert_eq!(parse_decimal("1E2").unwrap(), int(100));
        assert_eq!(parse_decimal("+.5").unwrap(), ratio(1, 2));
        assert_eq!(parse_decimal("7.").unwrap(), int(7));
        assert_eq!(parse_decimal("1/20").unwrap(), ratio(1, 20));
        assert_eq!(parse_decimal("0.1/0.3").unwrap(), ratio(1, 3));
        // The double 0.05 is not 1/20: the string path must be used for exact verdicts.
        assert_ne!(from_f64(0.05).unwrap(), ratio(1, 20));
        assert_eq!(from_f64(0.375).unwrap(), ratio(3, 8));
    }

    #[test]
    fn bad_strings_are_errors() {
        for bad in [
            "", "abc", "1.2.3", "1e", "1/0", "--1", ".", "1e99999", "0x10",
        ] {
            assert!(parse_decimal(bad).is_err(), "{bad:?} should not parse");
        }
        assert!(from_f64(f64::NAN).is_err());
    }

    #[test]
    fn rounding_to_integers() {
        assert_eq!(ceil_u64("q", &ratio(161, 2)).unwrap(), 81);
        assert_eq!(floor_u64("q", &ratio(161, 2)).unwrap(), 80);
        assert_eq!(ceil_u64("q", &int(81)).unwrap(), 81);
        assert!(ceil_u64("q", &int(-1)).is_err());
    }
}
