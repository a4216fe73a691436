//! The SQP solver: closed loops, nonlinear problems with known optima, statuses and errors,
//! and the allocation-free solve loop.

#[cfg(feature = "clarabel")]
mod allocations;
#[cfg(feature = "clarabel")]
mod closed_loop;
mod maratos;
#[cfg(feature = "clarabel")]
mod nonlinear;
#[cfg(feature = "clarabel")]
mod soft;
#[cfg(feature = "clarabel")]
mod statuses;
