//! The integration tests of `nmpc-models`, one binary with a module per topic (run one
//! with `cargo test -p nmpc-models --test it path_following::`, say): the chapters'
//! closed-form certificates against hand derivations, brute force and simulations, and the
//! growth-bound estimator on models of the problem zoo, the zoo's corridor loop with hard
//! and soft state bounds, the Riccati QP backend against clarabel on the CSTR's QPs, and the re-centring of its
//! stalled warm starts on the cart-pole's real-time iterations.
//! (The closed loops of the chapters are the facade's tests, `tests/it/`.)

mod acceleration;
mod admissible;
mod corridor;
mod estimate;
mod path_following;
mod point_stabilization;
mod qp_backends;
mod warm_starts;
