//! The integration tests of `nmpc-certify`, one binary with a module per topic (run one
//! with `cargo test -p nmpc-certify --test it estimate::`, say): α_N and the horizon search
//! in exact arithmetic, α_{T,δ} of Theorem 2.3, the growth-bound estimator and the
//! closed-loop monitor, against closed forms, brute force and simulations. The chapters'
//! closed-form certificates are tested with their models in `nmpc-models`, and on the
//! problem zoo the estimator is tested there too.

mod continuous;
mod discrete;
mod estimate;
mod monitor;
