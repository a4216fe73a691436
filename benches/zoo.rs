//! Cold-start SQP iterations and closed loops of the problem zoo (`nmpc_models::zoo`),
//! per Hessian approximation, globalisation and regularisation; prints Markdown tables
//! for `benches/RESULTS.md`.
//!
//! ```sh
//! cargo run --release --example zoo                 # cold starts, every problem
//! cargo run --release --example zoo -- --loop       # and the closed loops
//! cargo run --release --example zoo -- cart_pole    # problems whose name contains this
//! cargo run --release --example zoo -- --rti chain8  # only the default settings' real-time
//!                                                    # iterations along the loop (for callgrind)
//! cargo run --release --example zoo -- --rti --cost-only chain8  # the same with the
//!                                                    # cost-only (Gauss–Newton) Hessian
//! cargo run --release --example zoo -- --loop --qp-iterations cart_pole  # and each
//!                                                    # step's QP iterations
//! ```
//!
//! Iteration counts are deterministic; no timing is printed.
#![warn(missing_docs)]

use nmpc::{Globalization, HessianApproximation, Model, Regularization, SqpSettings};
use nmpc_models::zoo::{self, chain, ColdStart, Problem};

/// The settings compared: name and settings (with `--rti` only the default settings'
/// real-time iteration).
fn variants() -> Vec<(&'static str, SqpSettings)> {
    let d = SqpSettings::default();
    if std::env::args().any(|a| a == "--rti") {
        let cost_only = std::env::args().any(|a| a == "--cost-only");
        let rti = SqpSettings {
            mode: nmpc::SqpMode::RealTimeIteration,
            hessian: if cost_only {
                HessianApproximation::CostOnly
            } else {
                d.hessian
            },
            ..d
        };
        let name = if cost_only {
            "cost-only RTI"
        } else {
            "default RTI"
        };
        return vec![(name, rti)];
    }
    let with = |h, g, r| SqpSettings {
        hessian: h,
        globalization: g,
        regularization: r,
        ..d.clone()
    };
    let damped = |c, r| SqpSettings {
        damping: c,
        ..with(HessianApproximation::Exact, Globalization::Filter, r)
    };
    use Globalization::*;
    use HessianApproximation::*;
    use Regularization::*;
    vec![
        ("exact mirror merit", with(Exact, MeritLineSearch, Mirror)),
        ("exact mirror filter", with(Exact, Filter, Mirror)),
        (
            "exact mirror filter no SOC",
            SqpSettings {
                second_order_correction: false,
                ..with(Exact, Filter, Mirror)
            },
        ),
        ("exact mirror full", with(Exact, FullStep, Mirror)),
        ("exact clip merit", with(Exact, MeritLineSearch, Clip)),
        ("exact clip filter (default)", with(Exact, Filter, Clip)),
        ("exact clip full", with(Exact, FullStep, Clip)),
        ("exact mirror LM 1 filter", damped(1.0, Mirror)),
        ("exact mirror LM 10 filter", damped(10.0, Mirror)),
        ("exact clip LM 10 filter", damped(10.0, Clip)),
        ("GN merit", with(CostOnly, MeritLineSearch, Mirror)),
        ("GN filter", with(CostOnly, Filter, Mirror)),
        (
            "GN filter no SOC",
            SqpSettings {
                second_order_correction: false,
                ..with(CostOnly, Filter, Mirror)
            },
        ),
        ("GN full", with(CostOnly, FullStep, Mirror)),
    ]
}

fn cell(c: &ColdStart) -> String {
    if c.status.is_solved() {
        format!("{}", c.iterations)
    } else {
        format!("{} ({:?})", c.iterations, c.status)
    }
}

fn run<M: Model + Clone>(p: &Problem<M>, closed_loop: bool) {
    let mut row = format!("| {} | {} / {} |", p.name, M::NX, M::NU);
    for (_, s) in variants() {
        match p.cold_start(s) {
            Ok(c) => row += &format!(" {} |", cell(&c)),
            Err(e) => row += &format!(" error: {} |", e.0),
        }
    }
    println!("{row}");
    if closed_loop {
        for (name, s) in variants() {
            match p.closed_loop(s, p.loop_steps) {
                Ok(r) => {
                    let solved = r.status.iter().filter(|s| s.is_solved()).count();
                    let worst = r.iterations.iter().max().copied().unwrap_or(0);
                    let mean = r.iterations.iter().sum::<usize>() as f64 / r.steps() as f64;
                    let total: f64 = r.value_function.iter().sum();
                    let qp = &r.qp_iterations;
                    let qp_first = qp.first().copied().unwrap_or(0);
                    let qp_worst = qp.iter().max().copied().unwrap_or(0);
                    let qp_worst_at = qp.iter().position(|&i| i == qp_worst).unwrap_or(0);
                    let qp_mean = qp.iter().sum::<u32>() as f64 / r.steps() as f64;
                    if std::env::args().any(|a| a == "--qp-iterations") {
                        eprintln!("QP iterations per step: {qp:?}");
                    }
                    eprintln!(
                        "loop | {} | {name} | {} | {solved} | {worst} | {mean:.2} | \
                         {qp_first} | {qp_worst} (step {qp_worst_at}) | {qp_mean:.2} | {total:.6e} |",
                        p.name,
                        r.steps()
                    );
                }
                Err(e) => eprintln!("loop | {} | {name} | error: {} |", p.name, e.0),
            }
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let closed_loop = args.iter().any(|a| a == "--loop" || a == "--rti");
    let filters: Vec<&String> = args.iter().filter(|a| !a.starts_with("--")).collect();
    let wanted =
        |name: &str| filters.is_empty() || filters.iter().any(|f| name.contains(f.as_str()));
    let header: Vec<&str> = variants().iter().map(|v| v.0).collect();
    println!("| problem | nx / nu | {} |", header.join(" | "));
    println!("|---|---|{}", "---:|".repeat(header.len()));
    if closed_loop {
        eprintln!(
            "loop | problem | settings | steps | solved | worst SQP its | mean SQP its | \
             QP its first solve | worst QP its | mean QP its | Σ V_N |"
        );
    }
    macro_rules! go {
        ($p:expr) => {
            match $p {
                Ok(p) if wanted(p.name) => run(&p, closed_loop),
                Ok(_) => {}
                Err(e) => eprintln!("set-up failed: {e:?}"),
            }
        };
    }
    go!(zoo::cart_pole::problem());
    go!(zoo::cstr::problem());
    go!(zoo::unicycle::problem());
    go!(zoo::quadrotor::problem());
    for wall in [chain::Wall::None, chain::WALL] {
        go!(chain::problem(chain::chain3::Model, 3, wall));
        go!(chain::problem(chain::chain4::Model, 4, wall));
        go!(chain::problem(chain::chain5::Model, 5, wall));
        go!(chain::problem(chain::chain6::Model, 6, wall));
        go!(chain::problem(chain::chain7::Model, 7, wall));
        go!(chain::problem(chain::chain8::Model, 8, wall));
    }
}
