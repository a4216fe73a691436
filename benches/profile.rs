//! One pass of warm-started solves along a recorded thesis loop, for profilers.
//!
//! ```sh
//! cargo build --release --example profile
//! valgrind --tool=callgrind --toggle-collect='*profile_loop*' \
//!     target/release/examples/profile ch5_sinusoid_n28 riccati
//! callgrind_annotate --inclusive=yes callgrind.out.<pid> | head -60
//! ```
//!
//! A further argument `rti` profiles one real-time iteration (preparation + feedback) per
//! recorded state instead of a full solve; `--riccati-tol T` sets the Riccati backend's
//! `tol_gap` and `tol_feas` to `T` (to measure what the QP tolerance costs in iterations),
//! `--warm-floor F` its `warm_start_floor` (the floor of a warm start's slacks and
//! multipliers), `--globalization merit|filter|full` the loop's step acceptance, `--no-soc`
//! turns the filter's second-order correction off, `--regularization mirror|clip` sets the
//! convexification, `--no-recentre` turns off the Riccati backend's re-centring of stalled
//! warm starts (`recentre_stalled_warm_start`).
//!
//! `benches/profile.sh` runs this for every scenario and sums the inclusive instruction
//! counts into the parts of a solve (kernels, QP assembly, QP solve, globalisation, rest).
//! Only `profile_loop` is collected: the loop's recording at set-up is not.
#![warn(missing_docs)]

#[path = "support/mod.rs"]
mod support;

use std::hint::black_box;

use nmpc::{ClarabelQp, Model, QpSolver, RiccatiQp, SqpMode};
use support::Replay;

/// Solves every recorded state once, in order (solve 0 cold, the others warm-started),
/// by full SQP or, in [`SqpMode::RealTimeIteration`], by one real-time iteration each.
#[inline(never)]
fn profile_loop<M: Model + Clone, Q: QpSolver>(
    r: &Replay<M>,
    sqp: &mut nmpc::Sqp<M, Q>,
    mode: SqpMode,
) -> (f64, u64, usize, u32) {
    let (mut total, mut qp_iterations, mut iterations, mut worst_qp) = (0.0, 0, 0, 0);
    for n in 0..r.len() {
        let sol = match mode {
            SqpMode::RealTimeIteration => r.rti(sqp, n),
            _ => r.solve(sqp, n),
        };
        total += sol.objective;
        qp_iterations += u64::from(sol.qp_iterations);
        worst_qp = worst_qp.max(sol.qp_iterations);
        iterations += sol.iterations;
    }
    (total, qp_iterations, iterations, worst_qp)
}

/// The command line after the scenario.
struct Options<'a> {
    backend: &'a str,
    mode: SqpMode,
    /// Overrides the Riccati backend's `tol_gap` and `tol_feas`.
    riccati_tol: Option<f64>,
    /// Overrides the Riccati backend's `warm_start_floor`.
    warm_floor: Option<f64>,
    /// Overrides the loop's globalisation.
    globalization: Option<nmpc::Globalization>,
    /// Turns the second-order correction off.
    no_soc: bool,
    /// Overrides the loop's regularisation.
    regularization: Option<nmpc::Regularization>,
    /// Turns the re-centring of stalled warm starts off.
    no_recentre: bool,
}

/// The positive, finite value following option `name`.
fn positive<'a>(name: &str, rest: &mut impl Iterator<Item = &'a String>) -> Result<f64, String> {
    let t = rest.next().ok_or(format!("{name} needs a value"))?;
    let t: f64 = t.parse().map_err(|e| format!("{name} {t}: {e}"))?;
    if !(t.is_finite() && t > 0.0) {
        return Err(format!("{name} {t}: must be positive"));
    }
    Ok(t)
}

impl<'a> Options<'a> {
    /// `BACKEND [rti] [--riccati-tol T] [--warm-floor F]`.
    fn parse(args: &'a [String]) -> Result<Self, String> {
        let (backend, rest) = args.split_first().ok_or("missing backend")?;
        if !matches!(backend.as_str(), "riccati" | "clarabel") {
            return Err(format!("unknown backend {backend}"));
        }
        let mut options = Options {
            backend,
            mode: SqpMode::Full,
            riccati_tol: None,
            warm_floor: None,
            globalization: None,
            no_soc: false,
            regularization: None,
            no_recentre: false,
        };
        let mut rest = rest.iter();
        while let Some(arg) = rest.next() {
            match arg.as_str() {
                "rti" => options.mode = SqpMode::RealTimeIteration,
                "--no-soc" => options.no_soc = true,
                "--no-recentre" => options.no_recentre = true,
                "--regularization" => {
                    options.regularization = Some(match rest.next().map(String::as_str) {
                        Some("mirror") => nmpc::Regularization::Mirror,
                        Some("clip") => nmpc::Regularization::Clip,
                        other => return Err(format!("--regularization {other:?}: mirror|clip")),
                    })
                }
                "--riccati-tol" => options.riccati_tol = Some(positive(arg, &mut rest)?),
                "--warm-floor" => options.warm_floor = Some(positive(arg, &mut rest)?),
                "--globalization" => {
                    options.globalization = Some(match rest.next().map(String::as_str) {
                        Some("merit") => nmpc::Globalization::MeritLineSearch,
                        Some("filter") => nmpc::Globalization::Filter,
                        Some("full") => nmpc::Globalization::FullStep,
                        other => {
                            return Err(format!("--globalization {other:?}: merit|filter|full"))
                        }
                    })
                }
                other => return Err(format!("unknown argument {other}")),
            }
        }
        Ok(options)
    }
}

fn run<M: Model + Clone>(mut r: Replay<M>, options: &Options) {
    let mode = options.mode;
    if let Some(g) = options.globalization {
        r.settings.globalization = g;
    }
    if let Some(reg) = options.regularization {
        r.settings.regularization = reg;
    }
    if options.no_soc {
        r.settings.second_order_correction = false;
    }
    let (total, qp_iterations, iterations, worst_qp) = match options.backend {
        "riccati" => {
            let mut settings = r.riccati.clone().expect("riccati");
            if let Some(t) = options.riccati_tol {
                settings.tol_gap = t;
                settings.tol_feas = t;
            }
            if let Some(f) = options.warm_floor {
                settings.warm_start_floor = f;
            }
            if options.no_recentre {
                settings.recentre_stalled_warm_start = false;
            }
            let mut sqp = r.solver::<RiccatiQp>(settings, mode);
            profile_loop(&r, &mut sqp, mode)
        }
        "clarabel" => {
            let mut sqp = r.solver::<ClarabelQp>(r.clarabel.clone().expect("clarabel"), mode);
            profile_loop(&r, &mut sqp, mode)
        }
        other => unreachable!("backend {other} passed Options::parse"),
    };
    println!(
        "{}: {} solves, Σ V_N = {}, {:.2} SQP and {:.2} QP iterations per solve, \
         {worst_qp} QP iterations in the worst",
        r.name,
        r.len(),
        black_box(total),
        iterations as f64 / r.len() as f64,
        qp_iterations as f64 / r.len() as f64
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let parsed = args
        .split_first()
        .ok_or_else(|| "missing scenario".to_string())
        .and_then(|(name, rest)| Ok((name.as_str(), Options::parse(rest)?)));
    let (name, options) = match parsed {
        Ok(parsed) => parsed,
        Err(e) => {
            eprintln!("{e}\nusage: profile SCENARIO riccati|clarabel [rti] [--riccati-tol T] [--warm-floor F] [--globalization merit|filter|full] [--no-soc] [--regularization mirror|clip] [--no-recentre]");
            std::process::exit(2);
        }
    };
    match name {
        "ch3_holonomic_n2" => run(support::holonomic_n2(), &options),
        "ch4_reduced_n25" => run(support::acceleration_reduced_n25(), &options),
        "ch4_robot6_n25" => run(support::acceleration_robot_n25(), &options),
        "ch4_robot6_free_n25" => run(support::acceleration_robot_free_n25(), &options),
        "ch5_sinusoid_n28" => run(support::path_following_sinusoid_n28(), &options),
        "ch5_square_n35" => run(support::path_following_square_n35(), &options),
        "ch6_newton_euler_n20" => run(support::arm_newton_euler_n20(), &options),
        "ch6_lagrangian_n20" => run(support::arm_lagrangian_n20(), &options),
        other => {
            eprintln!("unknown scenario {other}");
            std::process::exit(2);
        }
    }
}
