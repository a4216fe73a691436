//! What every benchmark of the root package shares: the thesis scenarios as recorded closed
//! loops ([`Replay`]), the clock, and the benchmarks themselves ([`bench`], where the QP of
//! one SQP iteration comes from the solver, [`bench::first_qp_backend`]).
//!
//! # Recorded closed loops
//! A [`Replay`] is one closed loop of a chapter's scenario, run once at set-up with the
//! chapter's own run function (`nmpc_models::*::run…`, the same code as the scenario tests
//! and `nmpc demo`), and kept as the states `x(n)`, the per-stage parameters the loop set
//! before solve `n` (paths, preference weights), and the value function `V_N(x(n))` the loop
//! found. A benchmark then re-solves from those states in order with a solver built from the
//! same OCP and settings: solve `n` is warm-started from solve `n − 1` exactly as in the loop
//! (the shift of [`nmpc::WarmStart`] depends only on the previous solution), and solve 0
//! starts cold after [`nmpc::Sqp::reset`], as the loop did. With the backend the loop used,
//! the re-solves reproduce its objectives to rounding ([`Replay::check`]).
#![allow(dead_code)]

pub mod bench;

use std::time::Duration;

use nmpc::{
    ClarabelSettings, Model, Ocp, QpSolver, RiccatiSettings, Solution, SolveStatus, Sqp, SqpMode,
    SqpSettings,
};
use nmpc_models::acceleration::{
    self, double_integrator, robot, Orientation, RegulationSettings, INITIAL_CONDITIONS,
};
use nmpc_models::arm::{self, lagrangian, newton_euler, ArmSettings, Formulation, Objective};
use nmpc_models::path_following::{self, augmented, closed_loop as pf_loop};
use nmpc_models::point_stabilization::{self, holonomic, Setup as PointSetup};
use nmpc_models::{RunLength, ScenarioRun};

/// One recorded closed loop of a thesis scenario, ready to be re-solved.
#[derive(Clone, Debug)]
pub struct Replay<M: Model> {
    /// Short identifier, e.g. `"ch5_sinusoid_n28"`.
    pub name: String,
    /// What the loop is, for reports.
    pub description: String,
    /// The OCP as the loop built it (parameters of step 0).
    pub ocp: Ocp<M>,
    /// The loop's SQP settings.
    pub settings: SqpSettings,
    /// The Riccati backend's settings, if the scenario can use that backend.
    pub riccati: Option<RiccatiSettings>,
    /// The clarabel backend's settings, if the scenario can use that backend.
    pub clarabel: Option<ClarabelSettings>,
    /// Which backend recorded the loop (`"riccati"` or `"clarabel"`).
    pub recorded_with: &'static str,
    /// `x(n)` for every solve of the loop.
    pub states: Vec<Vec<f64>>,
    /// Per solve, the parameters of stages `0..=N` (empty when they never change).
    pub params: Vec<Vec<Vec<f64>>>,
    /// `V_N(x(n))` of the recorded loop.
    pub objectives: Vec<f64>,
    /// SQP iterations of the recorded loop.
    pub iterations: Vec<usize>,
}

impl<M: Model + Clone> Replay<M> {
    fn from_run(
        name: &str,
        description: String,
        ocp: Ocp<M>,
        settings: SqpSettings,
        recorded_with: &'static str,
        run: &ScenarioRun,
        mut params: impl FnMut(usize, &[f64]) -> Vec<Vec<f64>>,
    ) -> Self {
        let r = &run.record;
        let states: Vec<Vec<f64>> = (0..r.steps()).map(|n| r.x(n).to_vec()).collect();
        let params = states
            .iter()
            .enumerate()
            .map(|(n, x)| params(n, x))
            .filter(|p| !p.is_empty())
            .collect();
        Replay {
            name: name.into(),
            description,
            ocp,
            settings,
            riccati: None,
            clarabel: None,
            recorded_with,
            states,
            params,
            objectives: r.value_function.clone(),
            iterations: r.iterations.clone(),
        }
    }

    /// Number of recorded solves.
    pub fn len(&self) -> usize {
        self.states.len()
    }

    /// The horizon N.
    pub fn horizon(&self) -> usize {
        self.ocp.horizon()
    }

    /// A solver for the recorded OCP with backend `Q`, in `mode`.
    pub fn solver<Q: QpSolver>(&self, qp: Q::Settings, mode: SqpMode) -> Sqp<M, Q> {
        let settings = SqpSettings {
            mode,
            ..self.settings.clone()
        };
        Sqp::with_qp_settings(self.ocp.clone(), settings, qp)
            .unwrap_or_else(|e| panic!("{}: solver set-up: {e}", self.name))
    }

    /// The recorded OCP with the parameters of step `n`.
    pub fn ocp_at(&self, n: usize) -> Ocp<M> {
        let mut ocp = self.ocp.clone();
        if let Some(stages) = self.params.get(n) {
            for (k, p) in stages.iter().enumerate() {
                ocp.set_stage_params(k, p).expect("recorded parameters");
            }
        }
        ocp
    }

    /// Sets the parameters the loop used at step `n` (nothing for constant parameters).
    pub fn set_params<Q: QpSolver>(&self, sqp: &mut Sqp<M, Q>, n: usize) {
        if let Some(stages) = self.params.get(n) {
            for (k, p) in stages.iter().enumerate() {
                sqp.set_stage_params(k, p).expect("recorded parameters");
            }
        }
    }

    /// Solve `n` of the loop: parameters of step `n`, a cold start at `n = 0` (as the loop
    /// had), otherwise the warm start left by the previous call (which must have been solve
    /// `n − 1` for the warm start of the loop).
    pub fn solve<'s, Q: QpSolver>(&self, sqp: &'s mut Sqp<M, Q>, n: usize) -> Solution<'s> {
        if n == 0 {
            sqp.reset();
        }
        self.set_params(sqp, n);
        sqp.solve(&self.states[n]).expect("recorded state")
    }

    /// One real-time iteration at step `n`: parameters, preparation (shift, linearise, load
    /// the QP), feedback with `x(n)`. At `n = 0` the solver is reset first.
    pub fn rti<'s, Q: QpSolver>(&self, sqp: &'s mut Sqp<M, Q>, n: usize) -> Solution<'s> {
        if n == 0 {
            sqp.reset();
        }
        self.set_params(sqp, n);
        // A failed preparation is reported by the feedback's status.
        let _ = sqp.prepare();
        sqp.feedback(&self.states[n]).expect("recorded state")
    }

    /// Re-solves the whole loop with `sqp` and returns the statistics; the objectives are
    /// compared with the recorded ones.
    pub fn check<Q: QpSolver>(&self, sqp: &mut Sqp<M, Q>) -> LoopStats {
        let mut stats = LoopStats::default();
        for n in 0..self.len() {
            let start = thread_cpu_time();
            let sol = self.solve(sqp, n);
            let cpu = thread_cpu_time().saturating_sub(start);
            stats.add(&sol, self.objectives[n]);
            stats.cpu.push(cpu);
        }
        stats
    }
}

/// Statistics of a re-solved loop.
#[derive(Clone, Debug, Default)]
pub struct LoopStats {
    /// Number of solves.
    pub solves: usize,
    /// Solves that did not end `Solved` (or `RealTimeIteration`).
    pub failures: usize,
    /// SQP iterations, summed.
    pub iterations: usize,
    /// SQP iterations of the first solve (the cold start of a loop).
    pub first_iterations: usize,
    /// QP iterations, summed.
    pub qp_iterations: u64,
    /// Largest |V − V_recorded| / max(|V_recorded|, 1e-300).
    pub max_relative_deviation: f64,
    /// Sum of the timing parts, over the solves.
    pub total: Duration,
    /// Time in the model kernels.
    pub model: Duration,
    /// Time in the QP assembly (convexification, loading the backend).
    pub qp_assembly: Duration,
    /// Time in the QP backend.
    pub qp_solve: Duration,
    /// Time in the line search or step.
    pub globalization: Duration,
    /// Thread CPU time of each solve (including parameter updates).
    pub cpu: Vec<Duration>,
}

impl LoopStats {
    fn add(&mut self, sol: &Solution<'_>, recorded: f64) {
        if self.solves == 0 {
            self.first_iterations = sol.iterations;
        }
        self.solves += 1;
        if !matches!(
            sol.status,
            SolveStatus::Solved | SolveStatus::RealTimeIteration
        ) {
            self.failures += 1;
        }
        self.iterations += sol.iterations;
        self.qp_iterations += u64::from(sol.qp_iterations);
        let dev = (sol.objective - recorded).abs() / recorded.abs().max(1e-300);
        if dev.is_finite() {
            self.max_relative_deviation = self.max_relative_deviation.max(dev);
        } else {
            self.max_relative_deviation = f64::INFINITY;
        }
        let t = &sol.timing;
        self.total += t.total;
        self.model += t.model;
        self.qp_assembly += t.qp_assembly;
        self.qp_solve += t.qp_solve;
        self.globalization += t.globalization;
    }

    /// Quantile `q ∈ [0, 1]` of the per-solve CPU times, in µs (NaN without solves).
    pub fn cpu_quantile(&self, q: f64) -> f64 {
        let mut v: Vec<f64> = self.cpu.iter().map(|d| d.as_secs_f64() * 1e6).collect();
        if v.is_empty() {
            return f64::NAN;
        }
        v.sort_by(f64::total_cmp);
        v[((v.len() - 1) as f64 * q).round() as usize]
    }

    /// A one-line summary: iterations, the per-solve CPU time quantiles and the mean time
    /// split in µs (wall clock, from the solver's own timing).
    pub fn summary(&self) -> String {
        let n = self.solves.max(1) as f64;
        let us = |d: Duration| d.as_secs_f64() * 1e6 / n;
        let cold = self.cpu.first().map_or(f64::NAN, |d| d.as_secs_f64() * 1e6);
        format!(
            "{} solves, {} not converged, cold start (solve 0) {} SQP its in {:.1} µs CPU, \
             SQP its/solve {:.2}, QP its/QP {:.1}, \
             max rel. deviation from the recorded V_N {:.1e}; CPU µs per solve: median {:.1}, \
             p90 {:.1}, max {:.1}; mean µs: total {:.1} = model {:.1} \
             + QP assembly {:.1} + QP solve {:.1} + globalisation {:.1} (+ rest {:.1})",
            self.solves,
            self.failures,
            self.first_iterations,
            cold,
            self.iterations as f64 / n,
            self.qp_iterations as f64 / self.iterations.max(1) as f64,
            self.max_relative_deviation,
            self.cpu_quantile(0.5),
            self.cpu_quantile(0.9),
            self.cpu_quantile(1.0),
            us(self.total),
            us(self.model),
            us(self.qp_assembly),
            us(self.qp_solve),
            us(self.globalization),
            us(self.total)
                - us(self.model)
                - us(self.qp_assembly)
                - us(self.qp_solve)
                - us(self.globalization),
        )
    }
}

fn expect_run(name: &str, run: Result<ScenarioRun, nmpc_models::ScenarioError>) -> ScenarioRun {
    run.unwrap_or_else(|e| panic!("{name}: the scenario did not run: {e}"))
}

/// Chapter 3, §3.5.1: the holonomic robot at N = 2 (τ = 0.025 s, Table 3.1 weights,
/// wheel speeds ≤ 12 rad/s) from x₀ = (2, 2, π) to ‖x‖ ≤ 0.05; Riccati backend and
/// clarabel at their default settings.
pub fn holonomic_n2() -> Replay<holonomic::Model> {
    let setup = PointSetup::thesis();
    let x0 = point_stabilization::table::INITIAL_CONDITIONS[4];
    let options = point_stabilization::RunOptions::default();
    let qp = RiccatiSettings::default();
    let run = expect_run(
        "holonomic",
        point_stabilization::run::<nmpc::RiccatiQp>(
            &setup,
            x0,
            "bench",
            "bench".into(),
            &options,
            qp.clone(),
            None,
        ),
    );
    let ocp = setup.ocp().expect("thesis set-up");
    let mut r = Replay::from_run(
        "ch3_holonomic_n2",
        format!("ch. 3 holonomic robot, N = 2, x0 = {x0:?}"),
        ocp,
        options.settings,
        "riccati",
        &run,
        |_, _| Vec::new(),
    );
    r.riccati = Some(qp);
    r.clarabel = Some(ClarabelSettings::default());
    r
}

/// Chapter 4, §4.5.2: the reduced model (4.6), N = 25, τ = 0.1 s, tightened admissible set,
/// from the first initial state of the chapter; Riccati (recorded) and clarabel.
pub fn acceleration_reduced_n25() -> Replay<double_integrator::Model> {
    let settings = RegulationSettings::thesis();
    let x0 = INITIAL_CONDITIONS[0];
    let run = expect_run(
        "reduced",
        acceleration::run_reduced(&settings, x0, RunLength::Full),
    );
    let ocp = settings.double_integrator_ocp().expect("thesis set-up");
    let mut r = Replay::from_run(
        "ch4_reduced_n25",
        format!("ch. 4 double integrator (4.6), N = 25, x0 = {x0:?}"),
        ocp,
        SqpSettings::default(),
        "riccati",
        &run,
        |_, _| Vec::new(),
    );
    r.riccati = Some(RiccatiSettings::default());
    r.clarabel = Some(ClarabelSettings::default());
    r
}

/// Chapter 4: the 6-state model (2.45) with the thesis' fixed orientation, N = 25, from the
/// chapter's second initial state (the equality bounds x₃ = x₆ = 0 are equality rows of the
/// Riccati backend); Riccati (recorded) and clarabel.
pub fn acceleration_robot_n25() -> Replay<robot::Model> {
    let settings = RegulationSettings::thesis();
    let x0 = acceleration::embed(INITIAL_CONDITIONS[1]);
    let orientation = acceleration::FIXED_ORIENTATION;
    let run = expect_run(
        "robot",
        acceleration::run_robot(&settings, &orientation, x0, RunLength::Full),
    );
    let ocp = settings.robot_ocp(&orientation).expect("thesis set-up");
    let mut r = Replay::from_run(
        "ch4_robot6_n25",
        format!("ch. 4 6-state robot (2.45), fixed orientation, N = 25, x0 = {x0:?}"),
        ocp,
        SqpSettings::default(),
        "riccati",
        &run,
        |_, _| Vec::new(),
    );
    r.riccati = Some(RiccatiSettings::default());
    r.clarabel = Some(ClarabelSettings::default());
    r
}

/// Chapter 4: the 6-state model with the free orientation (our extension), N = 25;
/// Riccati (recorded) and clarabel.
pub fn acceleration_robot_free_n25() -> Replay<robot::Model> {
    let settings = RegulationSettings::thesis();
    let x0 = acceleration::FREE_ORIENTATION_START;
    let orientation = Orientation::Free(acceleration::FREE_ORIENTATION);
    let run = expect_run(
        "robot free",
        acceleration::run_robot(&settings, &orientation, x0, RunLength::Full),
    );
    let ocp = settings.robot_ocp(&orientation).expect("set-up");
    let mut r = Replay::from_run(
        "ch4_robot6_free_n25",
        format!("ch. 4 6-state robot (2.45), free orientation, N = 25, x0 = {x0:?}"),
        ocp,
        SqpSettings::default(),
        "riccati",
        &run,
        |_, _| Vec::new(),
    );
    r.riccati = Some(RiccatiSettings::default());
    r.clarabel = Some(ClarabelSettings::default());
    r
}

/// The clarabel settings of the path-following problems: equilibration off (with it
/// clarabel stops at `InsufficientProgress` on these QPs, see the chapter 5 report).
pub fn path_following_clarabel() -> ClarabelSettings {
    ClarabelSettings {
        equilibrate: false,
        ..ClarabelSettings::default()
    }
}

/// A chapter 5 loop of `setup` from robot state `x0`, at most `max_steps` steps.
fn path_following(
    name: &str,
    description: String,
    setup: &path_following::Setup,
    x0: [f64; 3],
    max_steps: usize,
) -> Replay<augmented::Model> {
    let options = path_following::RunOptions {
        max_steps,
        ..path_following::RunOptions::default()
    };
    let thesis = path_following::SINUSOID_THESIS;
    let run = expect_run(
        name,
        path_following::run::<nmpc::RiccatiQp>(
            setup,
            x0,
            "bench",
            "bench".into(),
            &options,
            RiccatiSettings::default(),
            &thesis,
        ),
    );
    let z0 = pf_loop::initial_state(setup, x0);
    let ocp = setup.ocp(z0[3]).expect("set-up");
    let approximator = setup.approximator();
    let mut polys = Vec::new();
    let mut r = Replay::from_run(
        name,
        description,
        ocp,
        options.settings,
        "riccati",
        &run,
        |_, z| {
            approximator.fit(z[3], &mut polys).expect("path fit");
            polys
                .iter()
                .map(|p| setup.stage_params(p).to_vec())
                .collect()
        },
    );
    r.riccati = Some(RiccatiSettings::default());
    r.clarabel = Some(path_following_clarabel());
    r
}

/// Chapter 5, §5.5.2: the sinusoid (5.22), N = 28, τ = 0.2 s, per-stage path fits, from the
/// first of the chapter's initial states, until the end of the path.
pub fn path_following_sinusoid_n28() -> Replay<augmented::Model> {
    let setup = path_following::Setup::sinusoid().expect("thesis set-up");
    let x0 = path_following::SINUSOID_INITIAL_STATES[0];
    path_following(
        "ch5_sinusoid_n28",
        format!("ch. 5 sinusoid, N = 28, x0 = {x0:?}"),
        &setup,
        x0,
        path_following::RunOptions::default().max_steps,
    )
}

/// Chapter 5: the via points on the square, N = 35, τ = 0.1 s, the regression (5.24).
pub fn path_following_square_n35() -> Replay<augmented::Model> {
    let setup = path_following::Setup::square().expect("thesis set-up");
    let x0 = path_following::SQUARE_INITIAL_STATES[0];
    path_following(
        "ch5_square_n35",
        format!("ch. 5 square via points, N = 35, x0 = {x0:?}"),
        &setup,
        x0,
        path_following::RunOptions::default().max_steps,
    )
}

/// The sinusoid of chapter 5 at another horizon `n` (the scaling benchmark): the loop runs
/// at most `max_steps` steps (below N̂ = 29 the controller is not certified, but every
/// horizon follows the path).
pub fn path_following_sinusoid(n: usize, max_steps: usize) -> Replay<augmented::Model> {
    let mut setup = path_following::Setup::sinusoid().expect("thesis set-up");
    setup.horizon = n;
    let x0 = path_following::SINUSOID_INITIAL_STATES[0];
    path_following(
        &format!("ch5_sinusoid_n{n}"),
        format!("ch. 5 sinusoid, N = {n}, x0 = {x0:?}, ≤ {max_steps} steps"),
        &setup,
        x0,
        max_steps,
    )
}

/// A chapter 6 loop: the dual controller from q₀ = 0 (Table 6.3's "Dual" row), N = 20.
fn arm_loop<M: Model + Clone>(
    name: &str,
    formulation: Formulation,
    ocp: impl Fn(&ArmSettings) -> Ocp<M>,
) -> Replay<M> {
    let settings = ArmSettings::new(formulation, Objective::Dual, [0.0; 3]);
    let run = expect_run(name, arm::run(&settings));
    let horizon = settings.horizon;
    let mut r = Replay::from_run(
        name,
        format!("ch. 6 arm, {formulation:?}, dual objective, q0 = 0, N = {horizon}"),
        ocp(&settings),
        settings.sqp.clone(),
        "riccati",
        &run,
        |n, _| {
            (0..=horizon)
                .map(|j| settings.stage_params(n, j).to_vec())
                .collect()
        },
    );
    r.riccati = Some(RiccatiSettings::default());
    r.clarabel = Some(ClarabelSettings::default());
    r
}

/// Chapter 6: the Newton-Euler arm, dual objective, q₀ = 0, N = 20.
pub fn arm_newton_euler_n20() -> Replay<newton_euler::Model> {
    arm_loop("ch6_newton_euler_n20", Formulation::NewtonEuler, |s| {
        s.newton_euler_ocp().expect("set-up")
    })
}

/// Chapter 6: the Lagrangian arm, dual objective, q₀ = 0, N = 20.
pub fn arm_lagrangian_n20() -> Replay<lagrangian::Model> {
    arm_loop("ch6_lagrangian_n20", Formulation::Lagrangian, |s| {
        s.lagrangian_ocp().expect("set-up")
    })
}

/// A problem of the zoo (`nmpc_models::zoo`) as a recorded loop: its closed loop of
/// `p.loop_steps` steps at nmpc's default settings (Riccati backend, every solve after the
/// first warm-started by [`nmpc::WarmStart::ShiftPropagate`]), as `nmpc_models::zoo::cases`
/// runs it.
pub fn zoo<M: Model + Clone>(p: nmpc_models::zoo::Problem<M>) -> Replay<M> {
    let settings = SqpSettings::default();
    let record = p
        .closed_loop(settings.clone(), p.loop_steps)
        .unwrap_or_else(|e| panic!("{}: the closed loop did not run: {}", p.name, e.0));
    let states: Vec<Vec<f64>> = (0..record.steps()).map(|n| record.x(n).to_vec()).collect();
    Replay {
        name: p.name.into(),
        description: format!("zoo {}, N = {}, x0 = {:?}", p.name, p.ocp.horizon(), p.x0),
        ocp: p.ocp,
        settings,
        riccati: Some(RiccatiSettings::default()),
        clarabel: Some(ClarabelSettings::default()),
        recorded_with: "riccati",
        states,
        params: Vec::new(),
        objectives: record.value_function.clone(),
        iterations: record.iterations.clone(),
    }
}

/// The clock the benchmarks read: wall time, or this thread's CPU time with
/// `NMPC_BENCH_CLOCK=cpu` (the more faithful measure on a machine shared with other jobs).
#[derive(Clone, Copy)]
pub enum Clock {
    /// Wall time since this instant.
    Wall(std::time::Instant),
    /// Thread CPU time since this value.
    Cpu(Duration),
}

/// Whether `NMPC_BENCH_CLOCK=cpu` is set.
pub fn use_cpu_clock() -> bool {
    std::env::var("NMPC_BENCH_CLOCK").is_ok_and(|v| v == "cpu")
}

#[repr(C)]
struct Timespec {
    tv_sec: i64,
    tv_nsec: i64,
}

extern "C" {
    /// POSIX `clock_gettime` from the C library that std links on Linux.
    fn clock_gettime(clock: i32, out: *mut Timespec) -> i32;
}

/// CPU time of the calling thread (`clock_gettime(CLOCK_THREAD_CPUTIME_ID)`, Linux).
pub fn thread_cpu_time() -> Duration {
    const CLOCK_THREAD_CPUTIME_ID: i32 = 3;
    let mut t = Timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `t` is a valid, writable timespec; the call only writes into it.
    let rc = unsafe { clock_gettime(CLOCK_THREAD_CPUTIME_ID, &mut t) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID) failed");
    Duration::new(t.tv_sec as u64, t.tv_nsec as u32)
}

impl Clock {
    /// Starts the clock selected by `NMPC_BENCH_CLOCK`.
    pub fn start() -> Self {
        if use_cpu_clock() {
            Clock::Cpu(thread_cpu_time())
        } else {
            Clock::Wall(std::time::Instant::now())
        }
    }

    /// Time since [`Clock::start`].
    pub fn elapsed(self) -> Duration {
        match self {
            Clock::Wall(t) => t.elapsed(),
            Clock::Cpu(t) => thread_cpu_time().saturating_sub(t),
        }
    }
}
