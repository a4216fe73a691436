//! Stability certificates of the thesis (growth bounds, performance index α, minimal
//! stabilising horizons, admissible sets, closed-loop monitor). See issue 5.
