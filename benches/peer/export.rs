//! Our side of the side-by-side comparisons with CasADi + IPOPT (`benches/peer/run.sh`) and
//! acados (`benches/peer/run_acados.sh`): re-solves every recorded thesis loop and every
//! zoo loop (`benches/support`) and writes, per scenario, the OCP (dimensions, sampling
//! time, bounds per stage, parameters per step and stage, tolerances), the recorded states,
//! and our objective, iterations (SQP and QP), status and solve time per state as JSON, for
//! the full SQP and for the real-time iteration.
//!
//! ```sh
//! cargo run --release --example peer_export -- OUT.json [FILTER...]
//! ```
//!
//! Each loop is re-solved `REPEATS` times in order (solve `n` warm-started from solve
//! `n − 1`, solve 0 cold, as in the loop) with the backend that recorded it; the time of a
//! solve is its median over the repetitions, by wall clock and by the thread's CPU clock.
//! The real-time iteration (preparation + feedback, `SqpMode::RealTimeIteration`) is timed
//! the same way at the same states (`ours.rti_*`), and the cold start from the first state
//! is repeated with the cost-only (Gauss–Newton) Hessian (`ours.cold_cost_only_*`).
//! Non-finite bounds are written as `null`.
#![warn(missing_docs)]

#[path = "../support/mod.rs"]
mod support;

use std::fmt::Write as _;
use std::time::Instant;

use nmpc::{ClarabelQp, HessianApproximation, Model, QpSolver, RiccatiQp, SqpMode};
use nmpc::{Sqp, SqpSettings};
use nmpc_models::zoo::{self, chain};
use support::{thread_cpu_time, Replay};

/// Repetitions of each loop for the timing.
const REPEATS: usize = 5;

/// A JSON number, or `null` for a non-finite value.
fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v:e}")
    } else {
        "null".into()
    }
}

fn array(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|&x| num(x)).collect();
    format!("[{}]", items.join(","))
}

fn matrix<'a>(rows: impl Iterator<Item = &'a [f64]>) -> String {
    let items: Vec<String> = rows.map(array).collect();
    format!("[{}]", items.join(","))
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Re-solves the loop with backend `Q` and writes the scenario's JSON object.
fn export<M: Model + Clone, Q: QpSolver>(
    r: &Replay<M>,
    model: &str,
    backend: &str,
    qp: Q::Settings,
) -> String {
    let mut sqp = r.solver::<Q>(qp.clone(), SqpMode::Full);
    let len = r.len();
    let mut wall = vec![Vec::new(); len];
    let mut cpu = vec![Vec::new(); len];
    let mut objective = vec![0.0; len];
    let mut iterations = vec![0usize; len];
    let mut status = vec![String::new(); len];
    let mut qp_iterations = vec![0u32; len];
    for _ in 0..REPEATS {
        for n in 0..len {
            if n == 0 {
                sqp.reset();
            }
            r.set_params(&mut sqp, n);
            let (t, c) = (Instant::now(), thread_cpu_time());
            let sol = sqp.solve(&r.states[n]).expect("recorded state");
            cpu[n].push((thread_cpu_time() - c).as_secs_f64() * 1e6);
            wall[n].push(t.elapsed().as_secs_f64() * 1e6);
            objective[n] = sol.objective;
            iterations[n] = sol.iterations;
            qp_iterations[n] = sol.qp_iterations;
            status[n] = format!("{:?}", sol.status);
        }
    }
    let wall: Vec<f64> = wall.iter_mut().map(|v| median(v)).collect();
    let cpu: Vec<f64> = cpu.iter_mut().map(|v| median(v)).collect();

    // The real-time iteration at the same states: preparation (shift, linearise, load the
    // QP) and feedback, both timed; solve 0 after a reset, as in the loop.
    let mut rti = r.solver::<Q>(qp.clone(), SqpMode::RealTimeIteration);
    let mut rti_cpu = vec![Vec::new(); len];
    let mut rti_wall = vec![Vec::new(); len];
    let mut rti_objective = vec![0.0; len];
    let mut rti_qp_iterations = vec![0u32; len];
    for _ in 0..REPEATS {
        for n in 0..len {
            let (t, c) = (Instant::now(), thread_cpu_time());
            let sol = r.rti(&mut rti, n);
            rti_cpu[n].push((thread_cpu_time() - c).as_secs_f64() * 1e6);
            rti_wall[n].push(t.elapsed().as_secs_f64() * 1e6);
            rti_objective[n] = sol.objective;
            rti_qp_iterations[n] = sol.qp_iterations;
        }
    }
    let rti_wall: Vec<f64> = rti_wall.iter_mut().map(|v| median(v)).collect();
    let rti_cpu: Vec<f64> = rti_cpu.iter_mut().map(|v| median(v)).collect();

    // The cold start from the first state with the cost-only Hessian.
    let mut gn = Sqp::<M, Q>::with_qp_settings(
        r.ocp_at(0),
        SqpSettings {
            hessian: HessianApproximation::CostOnly,
            ..r.settings.clone()
        },
        qp,
    )
    .expect("solver set-up");
    let (gn_iterations, gn_objective, gn_status) = {
        let sol = gn.solve(&r.states[0]).expect("recorded state");
        (sol.iterations, sol.objective, format!("{:?}", sol.status))
    };

    let ocp = &r.ocp;
    let d = ocp.dims();
    let n = d.horizon;
    let s = &r.settings;
    let mut out = String::new();
    let _ = write!(
        out,
        "{{\"name\":\"{}\",\"description\":\"{}\",\"model\":\"{model}\",\"backend\":\"{backend}\",\
         \"nx\":{},\"nu\":{},\"np\":{},\"ng\":{},\"ngt\":{},\"horizon\":{n},\"dt\":{},",
        r.name,
        r.description.replace('"', "'"),
        d.nx,
        d.nu,
        d.np,
        d.ng,
        d.ngt,
        num(ocp.interval()),
    );
    let _ = write!(
        out,
        "\"settings\":{{\"tol_stationarity\":{},\"tol_primal\":{},\"tol_complementarity\":{},\
         \"max_iter\":{},\"warm_start\":\"{}\"}},",
        num(s.tol_stationarity),
        num(s.tol_primal),
        num(s.tol_complementarity),
        s.max_iter,
        match s.warm_start {
            nmpc::WarmStart::ShiftPropagate => "shift-propagate",
            nmpc::WarmStart::ShiftRepeatPenultimate => "shift-repeat-penultimate",
            other => panic!("the harness mirrors the shift warm starts only, not {other:?}"),
        }
    );
    let _ = write!(
        out,
        "\"state_lower\":{},\"state_upper\":{},\"control_lower\":{},\"control_upper\":{},\
         \"path_lower\":{},\"path_upper\":{},\"terminal_lower\":{},\"terminal_upper\":{},",
        matrix((0..=n).map(|k| ocp.state_bounds_of(k).0)),
        matrix((0..=n).map(|k| ocp.state_bounds_of(k).1)),
        matrix((0..n).map(|k| ocp.control_bounds_of(k).0)),
        matrix((0..n).map(|k| ocp.control_bounds_of(k).1)),
        matrix((0..n).map(|k| ocp.path_bounds_of(k).0)),
        matrix((0..n).map(|k| ocp.path_bounds_of(k).1)),
        array(ocp.terminal_bounds_of().0),
        array(ocp.terminal_bounds_of().1),
    );
    // Parameters per step (per stage); constant parameters as one step.
    let params: Vec<String> = if r.params.is_empty() {
        vec![matrix((0..=n).map(|k| ocp.stage_params_of(k)))]
    } else {
        r.params
            .iter()
            .map(|stages| matrix(stages.iter().map(Vec::as_slice)))
            .collect()
    };
    let _ = write!(
        out,
        "\"params_per_step\":{},\"params\":[{}],",
        !r.params.is_empty(),
        params.join(",")
    );
    let statuses: Vec<String> = status.iter().map(|s| format!("\"{s}\"")).collect();
    let iterations: Vec<String> = iterations.iter().map(|i| i.to_string()).collect();
    let counts = |v: &[u32]| {
        v.iter()
            .map(|i| i.to_string())
            .collect::<Vec<_>>()
            .join(",")
    };
    let _ = write!(
        out,
        "\"states\":{},\"ours\":{{\"objective\":{},\"iterations\":[{}],\"status\":[{}],\
         \"wall_us\":{},\"cpu_us\":{},\"rti_objective\":{},\"rti_wall_us\":{},\
         \"rti_cpu_us\":{},\"qp_iterations\":[{}],\"rti_qp_iterations\":[{}],\
         \"cold_cost_only_iterations\":{gn_iterations},\
         \"cold_cost_only_objective\":{},\"cold_cost_only_status\":\"{gn_status}\"}}}}",
        matrix(r.states.iter().map(Vec::as_slice)),
        array(&objective),
        iterations.join(","),
        statuses.join(","),
        array(&wall),
        array(&cpu),
        array(&rti_objective),
        array(&rti_wall),
        array(&rti_cpu),
        counts(&qp_iterations),
        counts(&rti_qp_iterations),
        num(gn_objective),
    );
    eprintln!(
        "{}: {} solves, median CPU {:.1} µs (RTI {:.1} µs)",
        r.name,
        len,
        median(&mut cpu.clone()),
        median(&mut rti_cpu.clone())
    );
    out
}

/// The scenario `name` (built by `make`) if it passes the filters, exported with the
/// backend that recorded it.
fn scenario<M: Model + Clone>(
    filters: &[String],
    name: &str,
    model: &str,
    make: impl FnOnce() -> Replay<M>,
) -> Option<String> {
    if !(filters.is_empty() || filters.iter().any(|f| name.contains(f.as_str()))) {
        return None;
    }
    let r = make();
    let model = model.replace("{nx}", &r.ocp.dims().nx.to_string());
    let model = model.as_str();
    Some(match r.recorded_with {
        "riccati" => {
            let qp = r.riccati.clone().expect("riccati settings");
            export::<M, RiccatiQp>(&r, model, "riccati", qp)
        }
        _ => {
            let qp = r.clarabel.clone().expect("clarabel settings");
            export::<M, ClarabelQp>(&r, model, "clarabel", qp)
        }
    })
}

fn main() {
    let mut args = std::env::args().skip(1);
    let Some(path) = args.next() else {
        eprintln!("usage: peer_export OUT.json [FILTER...]");
        std::process::exit(2);
    };
    let filters: Vec<String> = args.collect();
    let f = &filters;
    let all = [
        scenario(f, "ch3_holonomic_n2", "holonomic", support::holonomic_n2),
        scenario(
            f,
            "ch4_reduced_n25",
            "double_integrator",
            support::acceleration_reduced_n25,
        ),
        scenario(
            f,
            "ch4_robot6_n25",
            "robot",
            support::acceleration_robot_n25,
        ),
        scenario(
            f,
            "ch4_robot6_free_n25",
            "robot",
            support::acceleration_robot_free_n25,
        ),
        scenario(
            f,
            "ch5_sinusoid_n28",
            "augmented",
            support::path_following_sinusoid_n28,
        ),
        scenario(
            f,
            "ch5_square_n35",
            "augmented",
            support::path_following_square_n35,
        ),
        scenario(
            f,
            "ch6_newton_euler_n20",
            "newton_euler",
            support::arm_newton_euler_n20,
        ),
        scenario(
            f,
            "ch6_lagrangian_n20",
            "lagrangian",
            support::arm_lagrangian_n20,
        ),
        scenario(f, "cart_pole_n40", "cart_pole", || {
            support::zoo(zoo::cart_pole::problem().expect("zoo set-up"))
        }),
        scenario(f, "cstr_n15", "cstr", || {
            support::zoo(zoo::cstr::problem().expect("zoo set-up"))
        }),
        scenario(f, "unicycle_obstacles_n40", "unicycle", || {
            support::zoo(zoo::unicycle::problem().expect("zoo set-up"))
        }),
        scenario(f, "quadrotor_n30", "quadrotor", || {
            support::zoo(zoo::quadrotor::problem().expect("zoo set-up"))
        }),
    ];
    let mut items: Vec<String> = all.into_iter().flatten().collect();
    // The chains of 3 … 8 masses (nx = 9 … 39), without and with the wall; the model name
    // carries nx (`chain_nx9`, …).
    for wall in [chain::Wall::None, chain::WALL] {
        let name = |m: usize| match wall {
            chain::Wall::None => format!("chain{m}_n40"),
            chain::Wall::At(_) => format!("chain{m}_wall_n40"),
        };
        macro_rules! chain {
            ($model:expr, $m:expr) => {
                items.extend(scenario(f, &name($m), "chain_nx{nx}", || {
                    support::zoo(chain::problem($model, $m, wall).expect("zoo set-up"))
                }))
            };
        }
        chain!(chain::chain3::Model, 3);
        chain!(chain::chain4::Model, 4);
        chain!(chain::chain5::Model, 5);
        chain!(chain::chain6::Model, 6);
        chain!(chain::chain7::Model, 7);
        chain!(chain::chain8::Model, 8);
    }
    let json = format!("{{\"scenarios\":[{}]}}\n", items.join(",\n"));
    if let Err(e) = std::fs::write(&path, json) {
        eprintln!("cannot write {path}: {e}");
        std::process::exit(1);
    }
    eprintln!("wrote {} scenarios to {path}", items.len());
}
