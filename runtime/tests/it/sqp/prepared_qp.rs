//! The read-only view of the prepared QP (`Sqp::prepared_qp`): it is exactly what the
//! backend received, its solution by an independent backend (clarabel) is the step the
//! real-time iteration takes, and in full mode it is the first QP of the next solve.

use crate::fixtures::Holonomic;
use nmpc_runtime::clock::Instant;
use nmpc_runtime::qp::{QpData, QpError, QpGuess, QpSolution, QpStatus, QpStructure};
use nmpc_runtime::{
    ClarabelQp, Model, Ocp, OcpDims, QpSolver, RiccatiQp, Sqp, SqpMode, SqpSettings,
};

/// The sixteen value slices of a QP, in the order of [`QpData`]'s fields.
type Values = [Vec<f64>; 16];

fn fields<'a>(q: &QpData<'a>) -> [&'a [f64]; 16] {
    [
        q.hessian,
        q.gradient,
        q.dynamics_jacobian,
        q.residual,
        q.lower,
        q.upper,
        q.path_jacobian,
        q.path_lower,
        q.path_upper,
        q.terminal_jacobian,
        q.terminal_lower,
        q.terminal_upper,
        q.soft_l1_lower,
        q.soft_l1_upper,
        q.soft_l2_lower,
        q.soft_l2_upper,
    ]
}

fn owned(q: &QpData<'_>) -> Values {
    fields(q).map(<[f64]>::to_vec)
}

fn data(v: &Values) -> QpData<'_> {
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

/// Asserts that two QPs have the same values, bit for bit (infinite bounds compare equal),
/// naming the first field and entry where they differ.
fn assert_same(a: &Values, b: &Values, what: &str) {
    for (field, (a, b)) in a.iter().zip(b).enumerate() {
        assert_eq!(a.len(), b.len(), "{what}: length of field {field}");
        if let Some(i) = (0..a.len()).find(|&i| a[i].to_bits() != b[i].to_bits()) {
            panic!(
                "{what}: field {field} of QpData differs at {i}: {} vs {}",
                a[i], b[i]
            );
        }
    }
}

/// A backend that records the structure it was built with and the values of every
/// `update`, and passes everything on to `Q`.
struct Recording<Q> {
    inner: Q,
    structure: QpStructure,
    updates: Vec<Values>,
}

impl<Q: QpSolver> QpSolver for Recording<Q> {
    type Settings = Q::Settings;
    const CONVEX_BLOCKS_REQUIRED: bool = Q::CONVEX_BLOCKS_REQUIRED;

    fn new(s: &QpStructure, initial: &QpData<'_>, settings: &Q::Settings) -> Result<Self, QpError> {
        Ok(Self {
            inner: Q::new(s, initial, settings)?,
            structure: s.clone(),
            updates: Vec::new(),
        })
    }

    fn for_model<M: Model>(
        s: &QpStructure,
        initial: &QpData<'_>,
        settings: &Q::Settings,
    ) -> Result<Self, QpError> {
        Ok(Self {
            inner: Q::for_model::<M>(s, initial, settings)?,
            structure: s.clone(),
            updates: Vec::new(),
        })
    }

    fn update(&mut self, data: &QpData<'_>) -> Result<(), QpError> {
        self.updates.push(owned(data));
        self.inner.update(data)
    }

    fn update_initial_residual(&mut self, r0: &[f64]) -> Result<(), QpError> {
        self.inner.update_initial_residual(r0)
    }

    fn warm_start(&mut self, guess: &QpGuess<'_>) {
        self.inner.warm_start(guess)
    }

    fn solve(&mut self, deadline: Option<Instant>, out: &mut QpSolution) -> QpStatus {
        self.inner.solve(deadline, out)
    }
}

/// The holonomic robot of the allocation tests (N = 10, τ = 0.1, state and wheel-speed
/// bounds), whose exact Hessian is indefinite along a turning trajectory.
fn ocp() -> Ocp<Holonomic> {
    let lim = Holonomic::WHEEL_LIMIT;
    let pi = std::f64::consts::PI;
    let model = Holonomic::new(0.1, [1.0; 3], [0.05; 3], 0.127, 0.223, 0.205);
    Ocp::new(model, 10)
        .unwrap()
        .state_bounds(&[-2.0, -2.0, -pi], &[2.0, 2.0, pi])
        .unwrap()
        .path_bounds(&[-lim; 4], &[lim; 4])
        .unwrap()
}

fn solver<Q: QpSolver>(settings: SqpSettings) -> Sqp<Holonomic, Q> {
    Sqp::with_qp_settings(ocp(), settings, Default::default()).unwrap()
}

/// `steps` closed-loop steps from `x0` with the model as plant; returns the last state.
fn closed_loop<Q: QpSolver>(sqp: &mut Sqp<Holonomic, Q>, x0: &[f64], steps: usize) -> Vec<f64> {
    let model = sqp.ocp().model().clone();
    let mut x = x0.to_vec();
    let mut next = x.clone();
    for _ in 0..steps {
        let sol = sqp.solve(&x).unwrap();
        assert!(sol.status.has_iterate(), "{:?}", sol.status);
        model.dynamics(&x, sol.u(0), &[], 0.0, &mut next);
        std::mem::swap(&mut x, &mut next);
    }
    x
}

const X0: [f64; 3] = [1.0, -0.6, 1.5];

#[test]
fn the_prepared_qp_is_there_only_while_the_preparation_is_pending() {
    let rti = SqpSettings {
        mode: SqpMode::RealTimeIteration,
        ..SqpSettings::default()
    };
    let mut sqp = solver::<RiccatiQp>(rti);
    assert!(sqp.prepared_qp().is_none(), "before any preparation");
    sqp.prepare().unwrap();
    assert!(sqp.prepared_qp().is_some());
    sqp.set_params(&[]).unwrap();
    assert!(sqp.prepared_qp().is_none(), "stale after new parameters");
    sqp.prepare().unwrap();
    let x = sqp.prepared_qp().unwrap().point[..3].to_vec();
    sqp.feedback(&x).unwrap();
    assert!(sqp.prepared_qp().is_none(), "after the feedback");
    sqp.prepare().unwrap();
    sqp.reset();
    assert!(sqp.prepared_qp().is_none(), "after a reset");
}

#[test]
fn the_prepared_qp_is_what_the_backend_received() {
    for mode in [SqpMode::RealTimeIteration, SqpMode::Full] {
        let settings = SqpSettings {
            mode,
            ..SqpSettings::default()
        };
        let mut sqp = solver::<Recording<RiccatiQp>>(settings);
        closed_loop(&mut sqp, &X0, 5);
        let before = sqp.qp().updates.len();
        sqp.prepare().unwrap();
        let recorded = &sqp.qp().updates;
        assert_eq!(
            recorded.len(),
            before + 1,
            "{mode:?}: one update per preparation"
        );
        let view = sqp.prepared_qp().unwrap();
        assert_eq!(*view.structure, sqp.qp().structure, "{mode:?}");
        assert_same(&owned(&view.data), &recorded[before], &format!("{mode:?}"));
        // The preparation's r_0 is zero (x̂ is not known yet).
        assert!(view.data.residual[..3].iter().all(|r| *r == 0.0));
    }
}

#[test]
fn clarabel_solves_the_prepared_qp_to_the_step_of_the_real_time_iteration() {
    let rti = SqpSettings {
        mode: SqpMode::RealTimeIteration,
        ..SqpSettings::default()
    };
    let mut sqp = solver::<RiccatiQp>(rti);
    closed_loop(&mut sqp, &X0, 5);
    sqp.prepare().unwrap();
    let view = sqp.prepared_qp().unwrap();
    let (structure, point) = (view.structure.clone(), view.point.to_vec());
    let d: OcpDims = structure.dims;
    // The measured state is off the prediction, so that r_0 = x̂ − x_0 matters.
    let x_hat: Vec<f64> = point[d.x(0)]
        .iter()
        .zip([0.05, -0.03, 0.1])
        .map(|(x, e)| x + e)
        .collect();
    let mut values = owned(&view.data);
    for ((r, xh), x) in values[3][..d.nx].iter_mut().zip(&x_hat).zip(&point[d.x(0)]) {
        *r = xh - x;
    }
    let mut clarabel = ClarabelQp::new(&structure, &data(&values), &Default::default()).unwrap();
    let mut oracle = QpSolution::new(&d);
    assert_eq!(clarabel.solve(None, &mut oracle), QpStatus::Solved);

    let sol = sqp.feedback(&x_hat).unwrap();
    assert!(sol.status.has_iterate(), "{:?}", sol.status);
    let mut largest = 0.0f64;
    for k in 0..=d.horizon {
        let mut compare = |range: std::ops::Range<usize>, taken: &[f64]| {
            for ((t, w), s) in taken
                .iter()
                .zip(&point[range.clone()])
                .zip(&oracle.step[range])
            {
                largest = largest.max((t - w - s).abs());
            }
        };
        compare(d.x(k), sol.x(k));
        if k < d.horizon {
            compare(d.u(k), sol.u(k));
        }
    }
    let scale = oracle.step.iter().fold(0.0f64, |m, s| m.max(s.abs()));
    assert!(scale > 1e-3, "a trivial step ({scale}) would test nothing");
    assert!(
        largest <= 1e-6 * scale.max(1.0),
        "the step differs from clarabel's by {largest:e}"
    );
}

#[test]
fn in_full_mode_the_prepared_qp_is_the_first_qp_of_the_next_solve() {
    // With Levenberg–Marquardt damping, so that the preparation must add it as the solve's
    // first iteration does.
    let full = SqpSettings {
        damping: 1e-2,
        ..SqpSettings::default()
    };
    let mut sqp = solver::<Recording<RiccatiQp>>(full);
    closed_loop(&mut sqp, &X0, 5);
    sqp.prepare().unwrap();
    let view = sqp.prepared_qp().unwrap();
    let (prepared, x0) = (owned(&view.data), view.point[..3].to_vec());
    let before = sqp.qp().updates.len();
    let sol = sqp.solve(&x0).unwrap();
    assert!(
        sol.iterations >= 1,
        "the solve took no step: {:?}",
        sol.status
    );
    assert_same(&sqp.qp().updates[before], &prepared, "the solve's first QP");
}
