//! Checks the hand-written fixture models against independent generic implementations
//! differentiated with dual numbers (num-dual), so that solver tests rest on correct
//! derivatives. The robot dynamics are re-implemented in the thesis' original form
//! (eq. 2.48, quotients by `u3`), not in the sinc form of the fixtures, and evaluated at
//! `u3 ≠ 0`; at `u3 = 0` they are compared with the limit form and central differences.

// Index loops mirror the formulas they check.
#![allow(clippy::needless_range_loop, clippy::type_complexity)]

mod fixtures;

use fixtures::generic::Generic;
use fixtures::{Holonomic, Lq, PathFollowing, Tracking};
use nalgebra::DVector;
use nmpc_runtime::{Model, Sparsity, StageDerivatives, TerminalDerivatives};
use num_dual::{gradient, hessian, jacobian, Dual2DVec64, DualDVec64};

fn split<T: Clone>(z: &DVector<T>, nx: usize) -> (Vec<T>, Vec<T>) {
    let v: Vec<T> = z.iter().cloned().collect();
    (v[..nx].to_vec(), v[nx..].to_vec())
}

fn assert_close(what: &str, ours: &[f64], theirs: &[f64], tol: f64) {
    assert_eq!(ours.len(), theirs.len(), "{what}: length");
    for (i, (a, b)) in ours.iter().zip(theirs).enumerate() {
        assert!(
            (a - b).abs() <= tol * (1.0 + b.abs()),
            "{what}[{i}]: hand-written {a} vs dual numbers {b}"
        );
    }
}

/// Entries outside the declared pattern must be exactly zero.
fn assert_pattern(what: &str, p: &Sparsity, m: &[f64], rows: usize, cols: usize, symmetric: bool) {
    for j in 0..cols {
        for i in 0..rows {
            if !p.contains(i, j, symmetric) {
                assert_eq!(
                    m[i + j * rows],
                    0.0,
                    "{what}: ({i}, {j}) outside the pattern"
                );
            }
        }
    }
}

/// Compares every kernel of `m` at `(x, u, p)` with multipliers `(σ, μ, ν)` against the
/// dual-number derivatives of the generic implementation.
#[allow(clippy::too_many_arguments)]
fn check<M: Generic>(
    m: &M,
    x: &[f64],
    u: &[f64],
    p: &[f64],
    pn: &[f64],
    sigma: f64,
    mu: &[f64],
    nu: &[f64],
    nut: &[f64],
) {
    let (nx, nu_, ng, ngt) = (M::NX, M::NU, M::NG, M::NGT);
    let nz = nx + nu_;
    let z = DVector::from_iterator(nz, x.iter().chain(u).copied());
    let dt = 0.0;

    // Dynamics value and Jacobian.
    let (fv, fj) = jacobian(
        |z: DVector<DualDVec64>| {
            let (x, u) = split(&z, nx);
            DVector::from_vec(m.f(&x, &u, p))
        },
        &z,
    );
    let mut f = vec![0.0; nx];
    m.dynamics(x, u, p, dt, &mut f);
    assert_close("dynamics", &f, fv.as_slice(), 1e-12);
    let mut jac = vec![0.0; nx * nz];
    m.dynamics_jacobian(x, u, p, dt, &mut jac);
    assert_close("dynamics_jacobian", &jac, fj.as_slice(), 1e-10);
    assert_pattern(
        "dynamics_jacobian",
        &M::DYNAMICS_JACOBIAN_SPARSITY,
        &jac,
        nx,
        nz,
        false,
    );

    // Cost and gradient.
    let (lv, lg) = gradient(
        |z: DVector<DualDVec64>| {
            let (x, u) = split(&z, nx);
            m.l(&x, &u, p)
        },
        &z,
    );
    assert_close("stage_cost", &[m.stage_cost(x, u, p, dt)], &[lv], 1e-12);
    let mut g = vec![0.0; nz];
    m.stage_cost_gradient(x, u, p, dt, &mut g);
    assert_close("stage_cost_gradient", &g, lg.as_slice(), 1e-10);

    // Path constraints.
    let mut gv = vec![0.0; ng];
    let mut gj = vec![0.0; ng * nz];
    m.path_constraints(x, u, p, dt, &mut gv);
    m.path_constraints_jacobian(x, u, p, dt, &mut gj);
    if ng > 0 {
        let (cv, cj) = jacobian(
            |z: DVector<DualDVec64>| {
                let (x, u) = split(&z, nx);
                DVector::from_vec(m.g(&x, &u, p))
            },
            &z,
        );
        assert_close("path_constraints", &gv, cv.as_slice(), 1e-12);
        assert_close("path_constraints_jacobian", &gj, cj.as_slice(), 1e-10);
        assert_pattern(
            "path_constraints_jacobian",
            &M::PATH_CONSTRAINTS_JACOBIAN_SPARSITY,
            &gj,
            ng,
            nz,
            false,
        );
    }

    // Hessian of the Lagrangian σℓ + μᵀf + νᵀg.
    let (_, _, lh) = hessian(
        |z: DVector<Dual2DVec64>| {
            let (xs, us) = split(&z, nx);
            let mut l = m.l(&xs, &us, p) * sigma;
            for (fi, mi) in m.f(&xs, &us, p).into_iter().zip(mu) {
                l += fi * *mi;
            }
            for (gi, ni) in m.g(&xs, &us, p).into_iter().zip(nu) {
                l += gi * *ni;
            }
            l
        },
        &z,
    );
    let mut h = vec![0.0; nz * nz];
    m.lagrangian_hessian(x, u, p, dt, sigma, mu, nu, &mut h);
    assert_close("lagrangian_hessian", &h, lh.as_slice(), 1e-9);
    assert_pattern(
        "lagrangian_hessian",
        &M::LAGRANGIAN_HESSIAN_SPARSITY,
        &h,
        nz,
        nz,
        true,
    );

    // The fused kernels agree with the individual ones.
    let mut fused = [
        vec![0.0; nx],
        vec![0.0; nx * nz],
        vec![0.0; nz],
        vec![0.0; ng],
        vec![0.0; ng * nz],
        vec![0.0; nz * nz],
    ];
    let [a, b, c_, d, e, hh] = &mut fused;
    let cost = m.stage_derivatives(
        x,
        u,
        p,
        dt,
        sigma,
        mu,
        nu,
        StageDerivatives {
            dynamics: a,
            dynamics_jacobian: b,
            cost_gradient: c_,
            constraints: d,
            constraints_jacobian: e,
            lagrangian_hessian: hh,
        },
    );
    assert_close("stage_derivatives: cost", &[cost], &[lv], 1e-12);
    for (what, fused, single) in [
        ("stage_derivatives: dynamics", &fused[0], &f),
        ("stage_derivatives: jacobian", &fused[1], &jac),
        ("stage_derivatives: gradient", &fused[2], &g),
        ("stage_derivatives: constraints", &fused[3], &gv),
        ("stage_derivatives: constraints jacobian", &fused[4], &gj),
        ("stage_derivatives: hessian", &fused[5], &h),
    ] {
        assert_close(what, fused, single, 1e-13);
    }
    let (mut vf, mut vg) = (vec![0.0; nx], vec![0.0; ng]);
    let vl = m.stage_values(x, u, p, dt, &mut vf, &mut vg);
    assert_close("stage_values", &[vl], &[lv], 1e-13);
    assert_close("stage_values: dynamics", &vf, &f, 1e-13);
    assert_close("stage_values: constraints", &vg, &gv, 1e-13);

    // Terminal kernels.
    let xv = DVector::from_column_slice(x);
    let (tv, tg) = gradient(|x: DVector<DualDVec64>| m.terminal(x.as_slice(), pn), &xv);
    let (_, _, th) = hessian(
        |x: DVector<Dual2DVec64>| {
            let mut l = m.terminal(x.as_slice(), pn) * sigma;
            for (gi, ni) in m.gt(x.as_slice(), pn).into_iter().zip(nut) {
                l += gi * *ni;
            }
            l
        },
        &xv,
    );
    let (mut tgrad, mut tcon, mut tjac, mut thess) = (
        vec![0.0; nx],
        vec![0.0; ngt],
        vec![0.0; ngt * nx],
        vec![0.0; nx * nx],
    );
    let tcost = m.terminal_derivatives(
        x,
        pn,
        sigma,
        nut,
        TerminalDerivatives {
            cost_gradient: &mut tgrad,
            constraints: &mut tcon,
            constraints_jacobian: &mut tjac,
            lagrangian_hessian: &mut thess,
        },
    );
    assert_close(
        "terminal_cost",
        &[tcost, m.terminal_cost(x, pn)],
        &[tv, tv],
        1e-12,
    );
    assert_close("terminal_cost_gradient", &tgrad, tg.as_slice(), 1e-10);
    assert_close("terminal_lagrangian_hessian", &thess, th.as_slice(), 1e-9);
    if ngt > 0 {
        let (cv, cj) = jacobian(
            |x: DVector<DualDVec64>| DVector::from_vec(m.gt(x.as_slice(), pn)),
            &xv,
        );
        assert_close("terminal_constraints", &tcon, cv.as_slice(), 1e-12);
        assert_close("terminal_constraints_jacobian", &tjac, cj.as_slice(), 1e-10);
    }
}

#[test]
fn linear_quadratic_model_derivatives() {
    let m = Lq::default();
    let p = [0.3, -0.2, 0.1];
    check(
        &m,
        &[0.5, -1.0, 2.0],
        &[0.3, -0.7],
        &p,
        &p,
        1.3,
        &[0.2, -0.4, 0.9],
        &[],
        &[],
    );
}

#[test]
fn holonomic_model_derivatives() {
    let m = Holonomic::thesis();
    for (x, u) in [
        ([1.0, -2.0, 0.7], [0.4, -1.1, 0.9]),
        ([-0.3, 0.2, 3.0], [1.2, 0.5, -2.5]),
        ([0.0, 0.0, -1.0], [0.2, 0.1, 12.0]),
    ] {
        check(
            &m,
            &x,
            &u,
            &[],
            &[],
            0.7,
            &[1.5, -0.8, 0.3],
            &[0.1, 0.2, -0.3, 0.4],
            &[],
        );
    }
    // A sampling time long enough that the sinc argument exceeds its series range.
    let long = Holonomic::new(0.5, [1.0, 2.0, 3.0], [0.1, 0.2, 0.3], 0.127, 0.223, 0.205);
    check(
        &long,
        &[0.2, 0.1, 0.4],
        &[0.3, 0.2, 5.0],
        &[],
        &[],
        1.0,
        &[0.5, 0.7, -0.2],
        &[0.0; 4],
        &[],
    );
}

#[test]
fn holonomic_model_is_smooth_at_zero_angular_speed() {
    let m = Holonomic::thesis();
    let (x, u) = ([0.3, -0.4, 1.1], [0.8, -0.6, 0.0]);
    // Limit form below eq. 2.48: x⁺ = x + τ (u1 cos x3 − u2 sin x3, u1 sin x3 + u2 cos x3, 0).
    let mut f = [0.0; 3];
    m.dynamics(&x, &u, &[], 0.0, &mut f);
    let (s, c) = x[2].sin_cos();
    let want = [
        x[0] + m.tau * (u[0] * c - u[1] * s),
        x[1] + m.tau * (u[0] * s + u[1] * c),
        x[2],
    ];
    assert_close("dynamics at u3 = 0", &f, &want, 1e-15);
    // Jacobian and Hessian at u3 = 0 against central differences of the values / Jacobian.
    let mut jac = [0.0; 18];
    m.dynamics_jacobian(&x, &u, &[], 0.0, &mut jac);
    let mu = [0.7, -1.3, 0.2];
    let mut h = [0.0; 36];
    m.lagrangian_hessian(&x, &u, &[], 0.0, 0.0, &mu, &[0.0; 4], &mut h);
    let eps = 1e-6;
    for j in 0..6 {
        let mut zp = [x[0], x[1], x[2], u[0], u[1], u[2]];
        let mut zm = zp;
        zp[j] += eps;
        zm[j] -= eps;
        let (mut fp, mut fm) = ([0.0; 3], [0.0; 3]);
        m.dynamics(&zp[..3], &zp[3..], &[], 0.0, &mut fp);
        m.dynamics(&zm[..3], &zm[3..], &[], 0.0, &mut fm);
        for i in 0..3 {
            let fd = (fp[i] - fm[i]) / (2.0 * eps);
            assert!((jac[i + 3 * j] - fd).abs() < 1e-8, "jacobian ({i},{j})");
        }
        let (mut jp, mut jm) = ([0.0; 18], [0.0; 18]);
        m.dynamics_jacobian(&zp[..3], &zp[3..], &[], 0.0, &mut jp);
        m.dynamics_jacobian(&zm[..3], &zm[3..], &[], 0.0, &mut jm);
        for i in 0..6 {
            let fd: f64 = (0..3)
                .map(|r| mu[r] * (jp[r + 3 * i] - jm[r + 3 * i]) / (2.0 * eps))
                .sum();
            assert!(
                (h[i + 6 * j] - fd).abs() < 1e-8,
                "hessian ({i},{j}): {} vs {fd}",
                h[i + 6 * j]
            );
        }
    }
}

#[test]
fn tracking_model_derivatives() {
    let m = Tracking::new();
    let p = [0.1, 0.2, -0.3, 0.4, 0.5, -0.6];
    check(
        &m,
        &[1.0, -0.5, 0.3],
        &[0.7, 0.4, -0.8],
        &p,
        &p,
        0.9,
        &[0.3, -0.2, 0.5],
        &[0.1, -0.2, 0.3, -0.4, 0.5, -0.6],
        &[0.7],
    );
}

#[test]
fn path_following_model_derivatives() {
    let m = PathFollowing::thesis();
    for (x, u) in [
        ([-3.0, 2.0, 0.4, -7.0], [1.2, -0.5, 0.8, 0.9]),
        ([0.5, -1.0, -2.0, -1.0], [-1.5, 1.1, -0.3, 0.2]),
    ] {
        check(&m, &x, &u, &[], &[], 1.0, &[0.4, -0.9, 0.6, 0.2], &[], &[]);
    }
}
