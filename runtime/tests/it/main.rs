//! The runtime's integration tests, one binary with a module per topic (run one topic with
//! `cargo test -p nmpc-runtime --test it sqp::`, say).
//!
//! The modules that compare against or use the `clarabel` backend are compiled only with
//! the `clarabel` feature (on by default).

mod controller;
mod fixture_derivatives;
mod fixtures;
mod generated;
mod qp;
mod sqp;
