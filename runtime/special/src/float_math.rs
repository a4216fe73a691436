//! The elementary functions of `f64` that models, generated kernels and the solver call, with
//! or without the standard library.
//!
//! `core` (the part of Rust's standard library that needs no operating system) has `f64`'s
//! arithmetic, `abs`, `min`, `max`, `copysign` and `signum`, but not `sin`, `sqrt` or `exp`:
//! those are methods of `std`. [`FloatMath`] provides them as trait methods of the same names
//! and signatures. With the cargo feature `std` (on by default) each one calls `std`'s method,
//! so a `std` build computes exactly what it would without this trait; without it each one
//! calls the pure-Rust port of musl's libm ([`libm`]), accurate to about one ulp (the
//! results may differ from `std`'s in the last bits).
//!
//! Code written once for both builds brings the trait into scope, `use
//! nmpc_special::FloatMath as _;`, and calls `x.sin()` as usual: with `std` the inherent
//! method is chosen (inherent methods take precedence over trait methods), without it the
//! trait's. `#[nmpc_model]` emits that import into every model module, so a model's own code
//! needs nothing.

/// `f64`'s elementary functions, from `std` or from libm.
///
/// `core` has `f64`'s arithmetic, `abs`, `min`, `max`, `copysign` and `signum`, but not
/// `sin`, `sqrt` or `exp`. With the cargo feature `std` (on by default) each method calls
/// `std`'s method of the same name, so a `std` build computes exactly what it would without
/// this trait; without it each calls libm (accurate to about one ulp; results may differ
/// from `std`'s in the last bits). Bring it into scope with `use nmpc_special::FloatMath as
/// _;` and call `x.sin()` as usual: inherent methods take precedence, so `std` builds use
/// them. `#[nmpc_model]` emits that import into every model module.
pub trait FloatMath: Sized {
    /// Sine (radians).
    fn sin(self) -> Self;
    /// Cosine (radians).
    fn cos(self) -> Self;
    /// Tangent (radians).
    fn tan(self) -> Self;
    /// Hyperbolic tangent.
    fn tanh(self) -> Self;
    /// `e^x`.
    fn exp(self) -> Self;
    /// `e^x − 1`, accurate near 0.
    fn exp_m1(self) -> Self;
    /// Natural logarithm.
    fn ln(self) -> Self;
    /// Square root (NaN below 0).
    fn sqrt(self) -> Self;
    /// `√(x² + y²)` without overflow or underflow in the squares.
    fn hypot(self, y: Self) -> Self;
    /// The four-quadrant arctangent of `self / x` (`self` is y), in `[−π, π]`.
    fn atan2(self, x: Self) -> Self;
    /// `x^y` for a real exponent.
    fn powf(self, y: Self) -> Self;
    /// `x^n` for an integer exponent, by repeated squaring.
    fn powi(self, n: i32) -> Self;
    /// Largest integer not above `x`.
    fn floor(self) -> Self;
    /// Smallest integer not below `x`.
    fn ceil(self) -> Self;
    /// Nearest integer, halves away from zero.
    fn round(self) -> Self;
}

/// The `std` implementation: every method is `std`'s inherent method of the same name
/// (`f64::sin(x)` names the inherent method, which takes precedence over this trait's).
#[cfg(feature = "std")]
impl FloatMath for f64 {
    #[inline(always)]
    fn sin(self) -> f64 {
        f64::sin(self)
    }
    #[inline(always)]
    fn cos(self) -> f64 {
        f64::cos(self)
    }
    #[inline(always)]
    fn tan(self) -> f64 {
        f64::tan(self)
    }
    #[inline(always)]
    fn tanh(self) -> f64 {
        f64::tanh(self)
    }
    #[inline(always)]
    fn exp(self) -> f64 {
        f64::exp(self)
    }
    #[inline(always)]
    fn exp_m1(self) -> f64 {
        f64::exp_m1(self)
    }
    #[inline(always)]
    fn ln(self) -> f64 {
        f64::ln(self)
    }
    #[inline(always)]
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn hypot(self, y: f64) -> f64 {
        f64::hypot(self, y)
    }
    #[inline(always)]
    fn atan2(self, x: f64) -> f64 {
        f64::atan2(self, x)
    }
    #[inline(always)]
    fn powf(self, y: f64) -> f64 {
        f64::powf(self, y)
    }
    #[inline(always)]
    fn powi(self, n: i32) -> f64 {
        f64::powi(self, n)
    }
    #[inline(always)]
    fn floor(self) -> f64 {
        f64::floor(self)
    }
    #[inline(always)]
    fn ceil(self) -> f64 {
        f64::ceil(self)
    }
    #[inline(always)]
    fn round(self) -> f64 {
        f64::round(self)
    }
}

/// The `no_std` implementation: libm, and `powi` by the same repeated squaring as the
/// `std` build's (LLVM's `powi`, compiler-rt's `__powidf2`).
#[cfg(not(feature = "std"))]
impl FloatMath for f64 {
    #[inline]
    fn sin(self) -> f64 {
        libm::sin(self)
    }
    #[inline]
    fn cos(self) -> f64 {
        libm::cos(self)
    }
    #[inline]
    fn tan(self) -> f64 {
        libm::tan(self)
    }
    #[inline]
    fn tanh(self) -> f64 {
        libm::tanh(self)
    }
    #[inline]
    fn exp(self) -> f64 {
        libm::exp(self)
    }
    #[inline]
    fn exp_m1(self) -> f64 {
        libm::expm1(self)
    }
    #[inline]
    fn ln(self) -> f64 {
        libm::log(self)
    }
    #[inline]
    fn sqrt(self) -> f64 {
        libm::sqrt(self)
    }
    #[inline]
    fn hypot(self, y: f64) -> f64 {
        libm::hypot(self, y)
    }
    #[inline]
    fn atan2(self, x: f64) -> f64 {
        libm::atan2(self, x)
    }
    #[inline]
    fn powf(self, y: f64) -> f64 {
        libm::pow(self, y)
    }
    #[inline]
    fn powi(self, n: i32) -> f64 {
        powi_by_squaring(self, n)
    }
    #[inline]
    fn floor(self) -> f64 {
        libm::floor(self)
    }
    #[inline]
    fn ceil(self) -> f64 {
        libm::ceil(self)
    }
    #[inline]
    fn round(self) -> f64 {
        libm::round(self)
    }
}

/// `x^n` by binary exponentiation, `1/x^|n|` for `n < 0` (compiler-rt's `__powidf2`, which
/// `std`'s `powi` calls for a non-constant exponent).
#[cfg_attr(feature = "std", allow(dead_code))]
fn powi_by_squaring(mut x: f64, n: i32) -> f64 {
    let reciprocal = n < 0;
    let mut m = n.unsigned_abs();
    let mut r = 1.0;
    loop {
        if m & 1 == 1 {
            r *= x;
        }
        m /= 2;
        if m == 0 {
            break;
        }
        x *= x;
    }
    if reciprocal {
        1.0 / r
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both implementations against each other: the one of this build (std's methods with
    /// the default features) and libm, which is what a `no_std` build uses.
    #[test]
    fn libm_agrees_with_std_to_a_few_ulps() {
        let close = |a: f64, b: f64| (a - b).abs() <= 4.0 * f64::EPSILON * a.abs().max(1.0);
        for i in -200..=200 {
            let x = f64::from(i) * 0.037 + 0.001;
            let y = 1.3 - f64::from(i) * 0.011;
            assert!(close(FloatMath::sin(x), libm::sin(x)));
            assert!(close(FloatMath::cos(x), libm::cos(x)));
            assert!(close(FloatMath::tanh(x), libm::tanh(x)));
            assert!(close(FloatMath::exp(x), libm::exp(x)));
            assert!(close(FloatMath::exp_m1(x), libm::expm1(x)));
            assert!(close(FloatMath::atan2(y, x), libm::atan2(y, x)));
            assert!(close(FloatMath::hypot(x, y), libm::hypot(x, y)));
            assert!(close(FloatMath::sqrt(x.abs()), libm::sqrt(x.abs())));
            assert!(close(FloatMath::ln(x.abs()), libm::log(x.abs())));
            assert!(close(FloatMath::powf(x.abs(), y), libm::pow(x.abs(), y)));
            for n in -5..=7 {
                assert!(close(FloatMath::powi(x, n), powi_by_squaring(x, n)));
            }
        }
    }

    #[test]
    fn powi_by_squaring_is_exact_on_small_integers() {
        assert_eq!(powi_by_squaring(3.0, 0), 1.0);
        assert_eq!(powi_by_squaring(3.0, 5), 243.0);
        assert_eq!(powi_by_squaring(-2.0, 3), -8.0);
        assert_eq!(powi_by_squaring(2.0, -3), 0.125);
        assert_eq!(powi_by_squaring(0.0, -1), f64::INFINITY);
    }
}
