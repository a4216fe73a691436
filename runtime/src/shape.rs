//! Kernel dimensions as compile-time constants where they are known: the runtime's one
//! scheme of dimension specialisation.
//!
//! The blocks the solver works on are tiny (`NX + NU` is 4 to 12 in the thesis' models; the
//! convexifier's components are mostly 2 to 9 variables), so loops whose trip counts the
//! compiler cannot see spend more on loop control and bounds checks than on arithmetic. A
//! hot kernel is therefore written once, generic over a type that carries its dimensions,
//! and monomorphised: where the dimensions are constants every loop bound is one and the
//! loops unroll; the arithmetic and its order are the same in every instantiation, so
//! every instantiation computes the same bits. The instantiation is picked **once, at
//! set-up**, and stored as a function pointer, so a solve never dispatches on a size.
//!
//! Two kinds of dimensions, one pattern:
//!
//! - **Stage shapes** ([`Shape`]: `NX`, `NU`), of the Riccati recursion
//!   ([`crate::riccati`]) and the Riccati backend's residuals. They are known from the
//!   model type: [`Fixed`] reads them from `M::NX`, `M::NU`; [`Dynamic`] reads them from
//!   [`OcpDims`] at run time (for backends built without a model type). The shape is
//!   chosen by type where the storage is built.
//! - **Orders** ([`Order`]: `n` of an `n × n` block), of the convexifier's eigen-decomposition
//!   and Cholesky test ([`crate::linalg`]). They are known only at set-up (the sizes of the
//!   connected components of a sparsity pattern), so [`for_order`] maps a run-time `n` to
//!   its instantiation: [`Const<n>`](Const) up to order 9, the run-time order `usize`
//!   above. That mapping lives only there.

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

/// The order `n` of a square kernel (one on `n × n` blocks).
pub trait Order: Copy {
    /// Whether `n` is a compile-time constant ([`Const`]) rather than read at run time.
    const CONSTANT: bool;
    /// The order `n` (which must agree with a constant order).
    fn of(n: usize) -> Self;
    /// `n`.
    fn n(self) -> usize;
}

/// The order `N`, as a constant.
#[derive(Clone, Copy, Debug)]
pub struct Const<const N: usize>;

impl<const N: usize> Order for Const<N> {
    const CONSTANT: bool = true;

    #[inline]
    fn of(n: usize) -> Self {
        debug_assert_eq!(n, N);
        Self
    }

    #[inline]
    fn n(self) -> usize {
        N
    }
}

/// The order read at run time.
impl Order for usize {
    const CONSTANT: bool = false;

    #[inline]
    fn of(n: usize) -> Self {
        n
    }

    #[inline]
    fn n(self) -> usize {
        self
    }
}

/// A kernel written once for every [`Order`], instantiated by [`for_order`].
pub trait OrderGeneric {
    /// One instantiation: a function pointer, or a struct of them.
    type Kernel;
    /// The kernel for the order `order`.
    fn instantiate<O: Order>(order: O) -> Self::Kernel;
}

/// `K` instantiated for order `n`: with [`Const<n>`](Const) for `1 ≤ n ≤ 9`, with the
/// run-time order (`usize`) otherwise. Called at set-up; the caller keeps the result.
///
/// The orders of the convexifier's components are mostly 2 to 9, where the loop control
/// that a constant order removes costs about as much as the arithmetic; the arithmetic
/// grows as `n³` and the loop control as `n²`, so each further copy would mostly add code.
pub fn for_order<K: OrderGeneric>(n: usize) -> K::Kernel {
    match n {
        1 => K::instantiate(Const::<1>::of(n)),
        2 => K::instantiate(Const::<2>::of(n)),
        3 => K::instantiate(Const::<3>::of(n)),
        4 => K::instantiate(Const::<4>::of(n)),
        5 => K::instantiate(Const::<5>::of(n)),
        6 => K::instantiate(Const::<6>::of(n)),
        7 => K::instantiate(Const::<7>::of(n)),
        8 => K::instantiate(Const::<8>::of(n)),
        9 => K::instantiate(Const::<9>::of(n)),
        _ => K::instantiate(n),
    }
}

/// The largest order that [`for_order`] instantiates with a constant (for the tests).
#[cfg(test)]
pub const LARGEST_CONST_ORDER: usize = 9;

#[cfg(test)]
mod tests {
    use super::*;

    /// Reports the order it was instantiated for and whether it is a constant.
    struct Probe;

    impl OrderGeneric for Probe {
        type Kernel = (usize, bool);
        fn instantiate<O: Order>(order: O) -> (usize, bool) {
            (order.n(), O::CONSTANT)
        }
    }

    #[test]
    fn every_order_gets_its_own_instantiation_up_to_the_largest_constant_one() {
        for n in 0..=2 * LARGEST_CONST_ORDER {
            let constant = (1..=LARGEST_CONST_ORDER).contains(&n);
            assert_eq!(for_order::<Probe>(n), (n, constant), "n = {n}");
        }
    }
}
