//! The SQP solver: closed loops, nonlinear problems with known optima, statuses and errors,
//! the allocation-free solve loop, and the view of the prepared QP.

#[cfg(feature = "clarabel")]
mod allocations;
#[cfg(feature = "clarabel")]
mod closed_loop;
mod maratos;
#[cfg(feature = "clarabel")]
mod nonlinear;
#[cfg(feature = "clarabel")]
mod prepared_qp;
#[cfg(feature = "clarabel")]
mod soft;
#[cfg(feature = "clarabel")]
mod statuses;
