//! Stage dimensions as compile-time constants where they are known.
//!
//! The stage blocks of the Riccati recursion ([`crate::riccati`]) are tiny (`NX + NU` is 4
//! to 12 in the thesis' models), so loops whose trip counts the compiler cannot see spend
//! more on loop control and bounds checks than on arithmetic. The hot kernels are therefore generic over a
//! [`Shape`]: [`Fixed`] reads `NX` and `NU` from the model type, so that after
//! monomorphisation every loop bound is a constant and the kernels unroll; [`Dynamic`]
//! reads them from [`OcpDims`] at run time (for backends built without a model type).
//! There is one implementation of each kernel, instantiated once per model that uses it.

use core::marker::PhantomData;

use crate::layout::OcpDims;
use crate::model::Model;

/// The stage dimensions `NX` and `NU`.
pub trait Shape: Copy {
    /// The shape of problems of dimensions `d` (which must agree with a fixed shape).
    fn of(d: &OcpDims) -> Self;
    /// `NX`.
    fn nx(self) -> usize;
    /// `NU`.
    fn nu(self) -> usize;
    /// `NX + NU`.
    #[inline]
    fn nz(self) -> usize {
        self.nx() + self.nu()
    }
}

/// Dimensions read at run time.
#[derive(Clone, Copy, Debug)]
pub struct Dynamic {
    nx: usize,
    nu: usize,
}

impl Shape for Dynamic {
    fn of(d: &OcpDims) -> Self {
        Self { nx: d.nx, nu: d.nu }
    }

    #[inline]
    fn nx(self) -> usize {
        self.nx
    }

    #[inline]
    fn nu(self) -> usize {
        self.nu
    }
}

/// The dimensions of model `M`, as constants.
pub struct Fixed<M>(PhantomData<fn() -> M>);

impl<M> Clone for Fixed<M> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<M> Copy for Fixed<M> {}

impl<M: Model> Shape for Fixed<M> {
    fn of(d: &OcpDims) -> Self {
        debug_assert_eq!((d.nx, d.nu), (M::NX, M::NU));
        Self(PhantomData)
    }

    #[inline]
    fn nx(self) -> usize {
        M::NX
    }

    #[inline]
    fn nu(self) -> usize {
        M::NU
    }
}
