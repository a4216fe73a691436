//! The solver's clock (time limits, timings; [`QpSolver::solve`](crate::QpSolver::solve)'s
//! deadline): `std::time::Instant` with the `std` feature; without it there is no
//! clock, and [`Instant`] is a stand-in whose time never advances.
//!
//! Without `std` every measured duration ([`Timing`](crate::Timing), the controller's solve
//! times) is therefore zero, and a time limit (`SqpSettings::max_time`) cannot be kept:
//! [`SqpSettings::validate`](crate::SqpSettings::validate) rejects one, so that a limit is
//! never silently ignored. `max_iter` bounds the work of a solve either way.

#[cfg(feature = "std")]
pub use std::time::Instant;

/// Whether this build has a clock (`std`), so that time limits can be kept.
pub(crate) const HAS_CLOCK: bool = cfg!(feature = "std");

#[cfg(not(feature = "std"))]
pub use no_clock::Instant;

#[cfg(not(feature = "std"))]
mod no_clock {
    use core::ops::Add;
    use core::time::Duration;

    /// An instant of a clock that never advances (a `no_std` build has no clock).
    #[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
    pub struct Instant;

    impl Instant {
        /// The one instant.
        #[inline]
        pub fn now() -> Self {
            Instant
        }

        /// Zero: the clock never advances.
        #[inline]
        pub fn elapsed(&self) -> Duration {
            Duration::ZERO
        }
    }

    impl Add<Duration> for Instant {
        type Output = Instant;
        #[inline]
        fn add(self, _: Duration) -> Instant {
            Instant
        }
    }
}
