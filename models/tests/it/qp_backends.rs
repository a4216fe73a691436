//! The Riccati interior point (`RiccatiQp`) against clarabel as the oracle, on every QP of
//! the SQP solves of the CSTR's growth-bound estimate (`estimate::cstr_estimate_…`): a
//! backend that hands the SQP the Riccati solution and records clarabel's on the same QP.

use nmpc::qp::{QpData, QpError, QpGuess, QpSolution, QpSolver, QpStatus, QpStructure};
use nmpc::{Bounds, ClarabelQp, ControllerConfig, RiccatiQp, Sqp, SqpSettings, WarmStart};
use nmpc_certify::estimate::{Sampling, StateBox};
use nmpc_certify::WithoutTerminalCost;
use nmpc_models::zoo::cstr::{self, cstr as cstr_model};

type Cstr = WithoutTerminalCost<cstr_model::Model>;

/// Owned values of a [`QpData`].
#[derive(Clone, Debug, Default)]
struct OwnedQp {
    v: [Vec<f64>; 16],
}

impl OwnedQp {
    fn of(d: &QpData<'_>) -> Self {
        Self {
            v: [
                d.hessian.to_vec(),
                d.gradient.to_vec(),
                d.dynamics_jacobian.to_vec(),
                d.residual.to_vec(),
                d.lower.to_vec(),
                d.upper.to_vec(),
                d.path_jacobian.to_vec(),
                d.path_lower.to_vec(),
                d.path_upper.to_vec(),
                d.terminal_jacobian.to_vec(),
                d.terminal_lower.to_vec(),
                d.terminal_upper.to_vec(),
                d.soft_l1_lower.to_vec(),
                d.soft_l1_upper.to_vec(),
                d.soft_l2_lower.to_vec(),
                d.soft_l2_upper.to_vec(),
            ],
        }
    }

    fn data(&self) -> QpData<'_> {
        let v = &self.v;
        QpData {
            hessian: &v[0],
            gradient: &v[1],
            dynamics_jacobian: &v[2],
            residual: &v[3],
            lower: &v[4],
            upper: &v[5],
            path_jacobian: &v[6],
            path_lower: &v[7],
            path_upper: &v[8],
            terminal_jacobian: &v[9],
            terminal_lower: &v[10],
            terminal_upper: &v[11],
            soft_l1_lower: &v[12],
            soft_l1_upper: &v[13],
            soft_l2_lower: &v[14],
            soft_l2_upper: &v[15],
        }
    }
}

/// One QP of the SQP, solved by both backends.
#[derive(Clone, Debug)]
struct Record {
    riccati: QpStatus,
    clarabel: QpStatus,
    riccati_objective: f64,
    clarabel_objective: f64,
    /// `‖Δw_riccati − Δw_clarabel‖∞` (NaN unless both solved).
    step_difference: f64,
    iterations: u32,
}

/// A backend that solves every QP with the Riccati interior point (whose solution the SQP
/// takes) and with clarabel, and records both.
struct Twin {
    structure: QpStructure,
    riccati: RiccatiQp,
    clarabel: ClarabelQp,
    current: OwnedQp,
    clarabel_solution: QpSolution,
    records: Vec<Record>,
}

/// `½ΔᵀHΔ + gᵀΔ` of the QP (stage blocks `H_k`, then `H_N`).
fn qp_objective(structure: &QpStructure, qp: &QpData<'_>, step: &[f64]) -> f64 {
    let d = structure.dims;
    let (nx, nz) = (d.nx, d.nz());
    let mut v: f64 = qp.gradient.iter().zip(step).map(|(g, s)| g * s).sum();
    for k in 0..=d.horizon {
        let n = if k < d.horizon { nz } else { nx };
        let h = &qp.hessian[k * nz * nz..k * nz * nz + n * n];
        let y = &step[k * nz..k * nz + n];
        for i in 0..n {
            for j in 0..n {
                v += 0.5 * y[i] * h[i + j * n] * y[j];
            }
        }
    }
    v
}

impl QpSolver for Twin {
    type Settings = ();

    const CONVEX_BLOCKS_REQUIRED: bool = true;

    fn new(s: &QpStructure, initial: &QpData<'_>, _: &()) -> Result<Self, QpError> {
        Ok(Self {
            structure: s.clone(),
            riccati: RiccatiQp::new(s, initial, &Default::default())?,
            clarabel: ClarabelQp::new(s, initial, &Default::default())?,
            current: OwnedQp::of(initial),
            clarabel_solution: QpSolution::new(&s.dims),
            records: Vec::new(),
        })
    }

    fn update(&mut self, data: &QpData<'_>) -> Result<(), QpError> {
        self.current = OwnedQp::of(data);
        self.riccati.update(data)?;
        self.clarabel.update(data)
    }

    fn update_initial_residual(&mut self, r0: &[f64]) -> Result<(), QpError> {
        let nx = r0.len();
        self.current.v[3][..nx].copy_from_slice(r0);
        self.riccati.update_initial_residual(r0)?;
        self.clarabel.update_initial_residual(r0)
    }

    fn warm_start(&mut self, guess: &QpGuess<'_>) {
        self.riccati.warm_start(guess);
    }

    fn solve(&mut self, deadline: Option<nmpc::clock::Instant>, out: &mut QpSolution) -> QpStatus {
        let riccati = self.riccati.solve(deadline, out);
        let clarabel = self.clarabel.solve(deadline, &mut self.clarabel_solution);
        let data = self.current.data();
        let objective = |status: QpStatus, step: &[f64]| {
            if status == QpStatus::Solved {
                qp_objective(&self.structure, &data, step)
            } else {
                f64::NAN
            }
        };
        let step_difference = if riccati == QpStatus::Solved && clarabel == QpStatus::Solved {
            out.step
                .iter()
                .zip(&self.clarabel_solution.step)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
        } else {
            f64::NAN
        };
        let record = Record {
            riccati,
            clarabel,
            riccati_objective: objective(riccati, &out.step),
            clarabel_objective: objective(clarabel, &self.clarabel_solution.step),
            step_difference,
            iterations: out.iterations,
        };
        self.records.push(record);
        riccati
    }
}

/// The estimate test's OCP of horizon `k` (`estimate::cstr_estimate_on_its_operating_box…`).
fn cstr_config(k: usize) -> ControllerConfig {
    let mut config = ControllerConfig::new(k, cstr::DT);
    config.bounds = Bounds {
        state_lower: Some(vec![0.4, 345.0]),
        state_upper: Some(vec![0.6, 355.0]),
        control_lower: Some(vec![cstr::COOLANT[0]]),
        control_upper: Some(vec![cstr::COOLANT[1]]),
        ..Bounds::default()
    };
    config
}

/// Sample 69 of the estimate's 200 Halton samples of X = [0.4, 0.6] × [345, 355]: hot and
/// diluted, one of the 25 whose V_3 failed with `QpFailure`.
const CYCLED: [f64; 2] = [0.4765625, 351.17283950617286];

/// The SQP of horizon `k` from `x` with the estimator's cold guess (`x` repeated, `u = 0`,
/// which the SQP clamps into `U`), its QPs solved by both backends.
fn cold_solve(k: usize, x: &[f64]) -> (nmpc::SolveStatus, Vec<Record>) {
    let model = WithoutTerminalCost(cstr_model::Model);
    let settings = SqpSettings {
        warm_start: WarmStart::Cold,
        ..SqpSettings::default()
    };
    let ocp = cstr_config(k).ocp(model).unwrap();
    let mut sqp = Sqp::<Cstr, Twin>::with_qp_settings(ocp, settings, ()).unwrap();
    sqp.set_initial_guess(&x.repeat(k + 1), &vec![0.0; k])
        .unwrap();
    let status = sqp.solve(x).unwrap().status;
    (status, sqp.qp().records.clone())
}

/// The first QP of V_3(CYCLED) (u from 0 clamped to 280 K: the step must raise the coolant
/// temperature by ≈ 20 K against a penalty of only ≈ 2·10⁻⁴ (ΔT_c)², and no bound is
/// active at the solution). Mehrotra's method used to cycle on it with period four,
/// `μ ≈ 10⁻²` and every residual at rounding, until its iteration limit (`QpFailure`);
/// clarabel solves it in 9 iterations.
#[test]
fn riccati_solves_the_cstr_qp_on_which_mehrotra_cycled() {
    let (status, records) = cold_solve(3, &CYCLED);
    let first = &records[0];
    assert_eq!(first.clarabel, QpStatus::Solved);
    assert_eq!(
        first.riccati,
        QpStatus::Solved,
        "{} iterations",
        first.iterations
    );
    let v = first.clarabel_objective;
    // Measured: 1·10⁻¹⁶ and 5.8·10⁻⁷ (on Δu ≈ 20 K), in 18 iterations.
    assert!(
        (first.riccati_objective - v).abs() <= 1e-10 * (1.0 + v.abs()),
        "{} against {v}",
        first.riccati_objective
    );
    assert!(first.step_difference <= 1e-5, "{}", first.step_difference);
    assert_eq!(status, nmpc::SolveStatus::Solved);
}

/// Every QP of the cold V_k solves from the estimate's 200 samples at the horizons where
/// 25, 13 and 5 of them had failed (k = 3, 4, 5): the Riccati backend solves each QP that
/// clarabel solves, to clarabel's objective; every SQP solve ends solved.
#[test]
fn riccati_solves_every_cstr_qp_that_clarabel_solves_on_the_operating_box() {
    let set = StateBox::from_config::<Cstr>(&cstr_config(1)).unwrap();
    let samples = set.samples(&Sampling::Halton { samples: 200 }).unwrap();
    for k in 3..=5 {
        let (mut qps, mut worst_objective, mut worst_step) = (0, 0.0f64, 0.0f64);
        for x in samples.chunks(2) {
            let (status, records) = cold_solve(k, x);
            assert_eq!(status, nmpc::SolveStatus::Solved, "k = {k}, x = {x:?}");
            for r in records.iter().filter(|r| r.clarabel == QpStatus::Solved) {
                assert_eq!(r.riccati, QpStatus::Solved, "k = {k}, x = {x:?}");
                let v = r.clarabel_objective;
                worst_objective =
                    worst_objective.max((r.riccati_objective - v).abs() / (1.0 + v.abs()));
                worst_step = worst_step.max(r.step_difference);
                qps += 1;
            }
        }
        // Measured at k = 3, 4, 5: objectives to 0.9, 12 and 5·10⁻⁹ relative, steps to
        // 1.9·10⁻³, 1.3·10⁻⁴ and 4.7·10⁻⁵ (in K, on coolant steps of tens of K): the
        // backend stops on `μ ≤ 10⁻⁹`, and a side that is barely active keeps a slack of
        // about μ/λ, large where the multipliers are as small as this QP's gradients.
        assert!(worst_objective <= 1e-7, "k = {k}: {worst_objective}");
        assert!(worst_step <= 1e-2, "k = {k}: {worst_step}");
        assert!(qps >= 200, "k = {k}: {qps} QPs");
    }
}
