//! The Maratos effect and the second-order correction, on Powell's example (Nocedal &
//! Wright, *Numerical Optimization*, 2nd ed., Example 15.4):
//! `min 2(u₁² + u₂² − 1) − u₁  s.t.  u₁² + u₂² = 1`, solution `u* = (1, 0)`, multiplier
//! `−3/2` (objective `−1`). From points on the circle near `u*` the full SQP step raises
//! both the objective and the constraint violation, so a filter (or merit) line search
//! rejects it; the second-order correction's step is accepted and keeps the convergence
//! fast.
//!
//! As an OCP: one stage, a state that only carries `x_0` (`x⁺ = x`), the two controls,
//! and the circle as an equality path constraint (`lower = upper = 1`).

use nmpc_runtime::{
    Model, Ocp, QpSolver, RiccatiQp, SolveStatus, Sparsity, Sqp, SqpSettings, TimeDomain,
};

struct Powell;

impl Model for Powell {
    const NAME: &'static str = "powell";
    const NX: usize = 1;
    const NU: usize = 2;
    const NP: usize = 0;
    const NG: usize = 1;
    const NGT: usize = 0;
    const TIME_DOMAIN: TimeDomain = TimeDomain::Discrete;
    const DYNAMICS_JACOBIAN_SPARSITY: Sparsity = Sparsity::Entries(&[(0, 0)]);

    fn dynamics(&self, x: &[f64], _: &[f64], _: &[f64], _: f64, out: &mut [f64]) {
        out[0] = x[0];
    }
    fn dynamics_jacobian(&self, _: &[f64], _: &[f64], _: &[f64], _: f64, out: &mut [f64]) {
        out.copy_from_slice(&[1.0, 0.0, 0.0]);
    }
    fn stage_cost(&self, _: &[f64], u: &[f64], _: &[f64], _: f64) -> f64 {
        2.0 * (u[0] * u[0] + u[1] * u[1] - 1.0) - u[0]
    }
    fn stage_cost_gradient(&self, _: &[f64], u: &[f64], _: &[f64], _: f64, out: &mut [f64]) {
        out.copy_from_slice(&[0.0, 4.0 * u[0] - 1.0, 4.0 * u[1]]);
    }
    fn path_constraints(&self, _: &[f64], u: &[f64], _: &[f64], _: f64, out: &mut [f64]) {
        out[0] = u[0] * u[0] + u[1] * u[1];
    }
    fn path_constraints_jacobian(&self, _: &[f64], u: &[f64], _: &[f64], _: f64, out: &mut [f64]) {
        out.copy_from_slice(&[0.0, 2.0 * u[0], 2.0 * u[1]]);
    }
    fn lagrangian_hessian(
        &self,
        _: &[f64],
        _: &[f64],
        _: &[f64],
        _: f64,
        sigma: f64,
        _: &[f64],
        nu: &[f64],
        out: &mut [f64],
    ) {
        let h = 4.0 * sigma + 2.0 * nu[0];
        out.copy_from_slice(&[0.0, 0.0, 0.0, 0.0, h, 0.0, 0.0, 0.0, h]);
    }
}

/// Status, SQP iterations, objective and `u_0` of the solve from `(cos a, sin a)`.
fn solve<Q: QpSolver>(
    angle: f64,
    second_order_correction: bool,
) -> (SolveStatus, usize, f64, [f64; 2]) {
    let ocp = Ocp::new(Powell, 1)
        .unwrap()
        .path_bounds(&[1.0], &[1.0])
        .unwrap();
    let settings = SqpSettings {
        second_order_correction,
        ..SqpSettings::default()
    };
    let mut sqp = Sqp::<_, Q>::with_qp_settings(ocp, settings, Default::default()).unwrap();
    sqp.set_initial_guess(&[0.0, 0.0], &[angle.cos(), angle.sin()])
        .unwrap();
    let sol = sqp.solve(&[0.0]).unwrap();
    (
        sol.status,
        sol.iterations,
        sol.objective,
        [sol.u(0)[0], sol.u(0)[1]],
    )
}

/// Measured (Riccati): SQP iterations without / with the correction from the angles
/// 0.05, 0.2, 0.5, 1: 5/3, 5/4, 6/5, 8/7.
fn correction_saves_iterations<Q: QpSolver>() {
    let mut saved = 0;
    for angle in [0.05, 0.2, 0.5, 1.0] {
        let without = solve::<Q>(angle, false);
        let with = solve::<Q>(angle, true);
        for (status, _, objective, u) in [without, with] {
            assert_eq!(status, SolveStatus::Solved, "from {angle}");
            assert!((objective + 1.0).abs() < 1e-8, "from {angle}: {objective}");
            assert!(
                (u[0] - 1.0).abs() < 1e-8 && u[1].abs() < 1e-8,
                "from {angle}: {u:?}"
            );
        }
        assert!(
            with.1 <= without.1,
            "from {angle}: {} > {}",
            with.1,
            without.1
        );
        saved += without.1 - with.1;
    }
    assert!(saved >= 2, "the correction saved {saved} iterations");
    // Next to the solution the corrected SQP converges like Newton's method.
    assert!(solve::<Q>(0.05, true).1 <= 3);
}

#[test]
fn second_order_correction_overcomes_the_maratos_effect() {
    correction_saves_iterations::<RiccatiQp>();
}

#[cfg(feature = "clarabel")]
#[test]
fn second_order_correction_with_clarabel() {
    correction_saves_iterations::<nmpc_runtime::ClarabelQp>();
}
