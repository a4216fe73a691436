//! Special functions that generated kernels call, safe at their removable singularities.
//!
//! The code generator rewrites removable singularities of a model into these functions
//! (for example `(sin(a + h) - sin(a)) / u` with `h = τu` becomes a product with
//! `sinc(τu/2)`), and differentiates them with their own derivative operators
//! ([`sinc_d1`], [`sinc_d2`], [`sinc_d3`]) instead of with the quotient rule, whose
//! result would be `0/0` at the singular point.
//!
//! The compile-time engine uses it for constant folding and the runtime re-exports it for
//! the generated code. It also holds [`FloatMath`], the elementary functions (`sin`,
//! `sqrt`, …) that generated code and the solver call, from `std` or, without the cargo
//! feature `std` (on by default), from [`libm`]: the crate is `no_std` then, as are the
//! runtime and an exported controller built without their `std` features.
#![cfg_attr(not(feature = "std"), no_std)]
#![warn(missing_docs)]

mod float_math;

pub use float_math::FloatMath;
#[allow(unused_imports)] // with `std`, `f64`'s inherent methods are chosen instead
use float_math::FloatMath as _;

/// Below this magnitude the functions use their Taylor series, above it the closed form.
///
/// At `|z| = 1` the series below, truncated after the `z^24` term, has a remainder under
/// `1/25! ≈ 6e-26`, and the closed forms lose at most about one decimal digit to
/// cancellation; both are therefore accurate to a few ulps on their side of the switch.
const SERIES_LIMIT: f64 = 1.0;

/// Number of terms kept in each Taylor series (in powers of `z²`).
const TERMS: usize = 13;

/// Coefficients `c_k = (-1)^k / (2k+1)!` of `sinc(z) = Σ c_k z^{2k}`.
const fn sinc_coefficients() -> [f64; TERMS] {
    let mut c = [0.0; TERMS];
    let mut k = 0;
    let mut factorial = 1.0; // (2k+1)!
    while k < TERMS {
        if k > 0 {
            factorial *= (2 * k) as f64 * (2 * k + 1) as f64;
        }
        let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
        c[k] = sign / factorial;
        k += 1;
    }
    c
}

const C: [f64; TERMS] = sinc_coefficients();

/// Evaluates `Σ_{k ≥ n} c_k · (2k)!/(2k−n)! · z^{2k−n}`, the `n`-th derivative of the
/// sinc series, by Horner's rule in `w = z²`.
fn series_derivative(n: usize, z: f64) -> f64 {
    let w = z * z;
    // The k-th term of the n-th derivative is c_k · falling(2k, n) · z^(2k−n); terms with
    // 2k < n vanish. Let k0 = ceil(n/2); then z^(2k−n) = z^(2k0−n) · w^(k−k0).
    let k0 = n.div_ceil(2);
    let mut acc = 0.0;
    let mut k = TERMS;
    while k > k0 {
        k -= 1;
        let mut falling = 1.0;
        let mut i = 0;
        while i < n {
            falling *= (2 * k - i) as f64;
            i += 1;
        }
        acc = acc * w + C[k] * falling;
    }
    if (2 * k0 - n) == 1 {
        acc * z
    } else {
        acc
    }
}

/// The unnormalised cardinal sine, `sinc(z) = sin(z)/z`, with `sinc(0) = 1`.
///
/// Smooth (entire) everywhere; accurate to a few ulps, including near `z = 0` where the
/// plain quotient would be `0/0`.
pub fn sinc(z: f64) -> f64 {
    if z.abs() < SERIES_LIMIT {
        series_derivative(0, z)
    } else {
        z.sin() / z
    }
}

/// First derivative of [`sinc`]: `(z cos z − sin z)/z²`, equal to `0` at `z = 0`.
pub fn sinc_d1(z: f64) -> f64 {
    if z.abs() < SERIES_LIMIT {
        series_derivative(1, z)
    } else {
        let (s, c) = (z.sin(), z.cos());
        (z * c - s) / (z * z)
    }
}

/// Second derivative of [`sinc`]: `((2 − z²) sin z − 2z cos z)/z³`, equal to `−1/3` at 0.
pub fn sinc_d2(z: f64) -> f64 {
    if z.abs() < SERIES_LIMIT {
        series_derivative(2, z)
    } else {
        let (s, c) = (z.sin(), z.cos());
        ((2.0 - z * z) * s - 2.0 * z * c) / (z * z * z)
    }
}

/// Third derivative of [`sinc`]: `((3z² − 6) sin z + (6z − z³) cos z)/z⁴`, equal to `0`
/// at `z = 0`.
pub fn sinc_d3(z: f64) -> f64 {
    if z.abs() < SERIES_LIMIT {
        series_derivative(3, z)
    } else {
        let (s, c) = (z.sin(), z.cos());
        let z2 = z * z;
        ((3.0 * z2 - 6.0) * s + (6.0 * z - z2 * z) * c) / (z2 * z2)
    }
}

/// `sign(a)`: `1` for `a > 0`, `−1` for `a < 0`, and `0` at `a = 0` (unlike `f64::signum`,
/// which returns `±1` for `±0`). It is the derivative convention of `|a|` at `0`.
pub fn sign(a: f64) -> f64 {
    if a > 0.0 {
        1.0
    } else if a < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// `step(a)`: `1` for `a ≥ 0`, else `0` (the derivative of `max(a, 0)` with the tie taken
/// by the first argument).
pub fn step(a: f64) -> f64 {
    if a >= 0.0 {
        1.0
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central difference of `f` at `z` with step `h`.
    fn central(f: fn(f64) -> f64, z: f64, h: f64) -> f64 {
        (f(z + h) - f(z - h)) / (2.0 * h)
    }

    #[test]
    fn values_at_zero_are_the_limits() {
        assert_eq!(sinc(0.0), 1.0);
        assert_eq!(sinc_d1(0.0), 0.0);
        assert!((sinc_d2(0.0) + 1.0 / 3.0).abs() < 1e-16);
        assert_eq!(sinc_d3(0.0), 0.0);
    }

    #[test]
    fn series_and_closed_form_agree_at_the_switch() {
        for &z in &[0.999_999_999f64, -0.999_999_999, 1.0, -1.0] {
            let (s, c) = (z.sin(), z.cos());
            let closed = [
                s / z,
                (z * c - s) / (z * z),
                ((2.0 - z * z) * s - 2.0 * z * c) / (z * z * z),
                ((3.0 * z * z - 6.0) * s + (6.0 * z - z * z * z) * c) / (z * z * z * z),
            ];
            for (n, expected) in closed.iter().enumerate() {
                let got = series_derivative(n, z);
                assert!(
                    (got - expected).abs() <= 1e-14 * expected.abs().max(1e-3),
                    "n={n} z={z}: series {got} vs closed {expected}"
                );
            }
        }
    }

    #[test]
    fn derivatives_match_central_differences() {
        let h = 1e-5;
        for i in -40..=40 {
            let z = i as f64 * 0.173;
            assert!((sinc_d1(z) - central(sinc, z, h)).abs() < 1e-9, "d1 at {z}");
            assert!(
                (sinc_d2(z) - central(sinc_d1, z, h)).abs() < 1e-9,
                "d2 at {z}"
            );
            assert!(
                (sinc_d3(z) - central(sinc_d2, z, h)).abs() < 1e-9,
                "d3 at {z}"
            );
        }
    }

    #[test]
    fn near_zero_the_quotient_form_is_matched_without_cancellation() {
        // sinc(z) = 1 - z²/6 + z⁴/120 - ...: compare with the leading terms directly.
        for &z in &[1e-9, -1e-9, 1e-4, -1e-4, 1e-2] {
            let w: f64 = z * z;
            assert!((sinc(z) - (1.0 - w / 6.0 + w * w / 120.0 - w * w * w / 5040.0)).abs() < 1e-15);
            assert!((sinc_d1(z) - (-z / 3.0 + z * w / 30.0 - z * w * w / 840.0)).abs() < 1e-15);
        }
    }
}
