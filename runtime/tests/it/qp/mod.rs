//! The QP subproblems: both backends on linear-quadratic problems with known solutions, on
//! equality rows, and on indefinite Hessians with a positive definite reduced Hessian.

#[cfg(feature = "clarabel")]
mod fixed_bounds;
#[cfg(feature = "clarabel")]
mod linear_quadratic;
#[cfg(feature = "clarabel")]
mod reduced_hessian;
#[cfg(feature = "clarabel")]
mod soft;
