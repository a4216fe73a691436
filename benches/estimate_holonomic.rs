//! The growth-bound estimator on the holonomic robot of thesis chapter 3 (N = 2 set-up,
//! τ = 0.025 s, X = [−2, 2]² × [−π, π], the wheel-speed limit): S samples, K horizons, on
//! one core. Prints γ̂_k next to the analytic γ_k of (3.12) and the median wall time of
//! `--repeats` runs (the issue's target: 1,000 samples, K = 10 under 2 s).
//!
//! ```text
//! cargo run --release --example estimate_holonomic -- [samples] [K] [repeats] [thesis|3.6] [always|adaptive|failure]
//! ```

use std::time::Instant;

use nmpc::RiccatiQp;
use nmpc_certify::estimate::{estimate, ColdStarts, EstimatorSettings, Sampling, StateBox};
use nmpc_certify::exact::to_f64;
use nmpc_models::point_stabilization::certificate::{
    MecanumRobot, PointStabilization, PointStabilizationCertificate, PositionBox,
};
use nmpc_models::point_stabilization::{Setup, Weights};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let samples: usize = args.first().map_or(Ok(1000), |a| a.parse())?;
    let kmax: usize = args.get(1).map_or(Ok(10), |a| a.parse())?;
    let repeats: usize = args.get(2).map_or(Ok(3), |a| a.parse())?;
    let weights = match args.get(3).map(String::as_str) {
        Some("thesis") => Weights::table_3_1(0.05),
        _ => Weights::assumption_3_6(1.0, 2.0, 0.05),
    };
    let cold_starts = match args.get(4).map(String::as_str) {
        Some("always") => ColdStarts::Always,
        Some("failure") => ColdStarts::OnFailure,
        _ => ColdStarts::Adaptive,
    };
    let setup = Setup {
        weights,
        ..Setup::thesis()
    };
    let pi = std::f64::consts::PI;
    let set = StateBox::new(vec![-2.0, -2.0, -pi], vec![2.0, 2.0, pi])?;
    let settings = EstimatorSettings {
        max_horizon: kmax,
        sampling: Sampling::Halton { samples },
        cold_starts,
        ..EstimatorSettings::default()
    };
    let problem = |k| {
        Setup {
            horizon: k,
            ..setup
        }
        .ocp()
    };
    let mut times = Vec::new();
    let mut est = None;
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        est = Some(estimate::<_, RiccatiQp>(
            problem,
            &set,
            &settings,
            Default::default(),
        )?);
        times.push(t.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    let est = est.expect("at least one run");
    let params = PointStabilization::from_decimals("0.05", "0.025")?;
    let robot = MecanumRobot::SUMMIT_XL_STEEL;
    let bounds = PositionBox {
        x1_bar: 2.0,
        x2_bar: 2.0,
    };
    let cert = PointStabilizationCertificate::compute(&params, Some((&robot, &bounds)))?;
    println!(
        "holonomic robot, {} samples, K = {kmax}, cold starts {cold_starts:?}, weights {:?} \
         (k_m = {} for (3.12))",
        est.sample_count(),
        weights,
        cert.best_k_m
    );
    println!(" k   γ̂_k (samples)  γ̂_k (ascent)  γ_k (3.12)  failed  cold better  cold gain");
    for (k, h) in est.horizons.iter().enumerate() {
        let analytic = to_f64(&params.gamma_closed_form(cert.best_k_m, k as u64 + 1)?);
        println!(
            "{:>2}   {:>13.6}  {:>12.6}  {:>10.6}  {:>6}  {:>11}  {:>9.1e}",
            k + 1,
            h.sampled_sup,
            est.gamma[k],
            analytic,
            h.failed_samples(),
            h.cold_better,
            h.largest_cold_gain
        );
    }
    println!("shortest horizon: {:?}", est.horizon());
    for e in est.alpha.iter().take(4) {
        println!("α_{} ≈ {:.6}", e.horizon, e.approx);
    }
    println!(
        "time: median {:.3} s of {} runs (min {:.3}, max {:.3})",
        times[times.len() / 2],
        times.len(),
        times[0],
        times[times.len() - 1]
    );
    Ok(())
}
