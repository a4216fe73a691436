//! Discretisation of continuous models: the stage maps `(x, u, p, dt) ↦ (x⁺, ℓ)` that every
//! stage kernel (and its derivatives) is built from.
//!
//! # Discrete models
//! `x⁺ = f(x, u, p)` and `ℓ(x, u, p)` are the model's own expressions; `dt` does not appear.
//!
//! # Continuous models: `K` classical RK4 steps
//! For `ẋ = f_c(x, u, p)` with running cost `ℓ_c(x, u, p)` and `u`, `p` held constant over the
//! interval, the cost is carried as a quadrature state `q̇ = ℓ_c(x, u, p)`, `q(0) = 0`, and the
//! augmented system `(x, q)` is integrated by `K` steps of the classical Runge–Kutta scheme
//! with step `h = dt/K` (`dt` is the run-time input `Input::Dt`). One step from `(x, q)`:
//!
//! ```text
//! k1 = f_c(x),             l1 = ℓ_c(x)
//! k2 = f_c(x + h/2·k1),    l2 = ℓ_c(x + h/2·k1)
//! k3 = f_c(x + h/2·k2),    l3 = ℓ_c(x + h/2·k2)
//! k4 = f_c(x + h·k3),      l4 = ℓ_c(x + h·k3)
//! x ← x + h/6·(k1 + 2k2 + 2k3 + k4),   q ← q + h/6·(l1 + 2l2 + 2l3 + l4)
//! ```
//!
//! Because `ℓ_c` does not depend on `q`, the quadrature rides along at the cost of evaluating
//! `ℓ_c` at the same four stage points. After `K` steps `x⁺ = x_K` and the stage cost is
//! `ℓ = q_K ≈ ∫₀^dt ℓ_c(x(t), u, p) dt`. Each stage evaluation is the model's expression with
//! the state leaves substituted by the stage point ([`Graph::substitute`]), so the whole flow
//! is one DAG over `(x, u, p, dt)` and is differentiated exactly like a discrete model: the
//! kernels' derivatives are those of the discretised map (the RK4 "internal numerical
//! differentiation"), not a discretisation of the ODE's sensitivities.
//!
//! Path constraints are evaluated at the start of the interval and terminal functions at one
//! instant; neither is discretised.

use std::collections::HashMap;

use crate::ir::{Graph, Input, NodeId, TimeDomain};

/// The discretised stage map of a model.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StageMap {
    /// `x⁺`, `NX` roots.
    pub next_state: Vec<NodeId>,
    /// `ℓ` (for a continuous model the RK4 quadrature of the running cost).
    pub cost: NodeId,
}

/// The stage map of `model`'s dynamics and stage cost, built in `graph` (which must hold the
/// model's expressions, e.g. a copy of `model.graph`); `dynamics` and `cost` are the roots to
/// discretise (the model's, or their images after e-graph pass 1).
pub fn stage_map(
    graph: &mut Graph,
    time_domain: TimeDomain,
    nx: usize,
    dynamics: &[NodeId],
    cost: NodeId,
) -> StageMap {
    match time_domain {
        TimeDomain::Discrete => StageMap {
            next_state: dynamics.to_vec(),
            cost,
        },
        TimeDomain::Continuous { rk4_steps } => rk4(graph, nx, dynamics, cost, rk4_steps),
    }
}

/// `K = rk4_steps` RK4 steps of the augmented system `(ẋ, q̇) = (f_c, ℓ_c)` over `dt`; see
/// the [module documentation](self). `K = 0` is treated as `K = 1` (the front end rejects it).
fn rk4(graph: &mut Graph, nx: usize, xdot: &[NodeId], ldot: NodeId, steps: usize) -> StageMap {
    let steps = steps.max(1);
    let dt = graph.input(Input::Dt);
    let h = if steps == 1 {
        dt
    } else {
        let inv = graph.constant(1.0 / steps as f64);
        graph.mul(dt, inv)
    };
    let half = graph.constant(0.5);
    let half_h = graph.mul(half, h);
    let sixth = graph.constant(1.0 / 6.0);
    let sixth_h = graph.mul(sixth, h);
    let two = graph.constant(2.0);
    let leaves: Vec<NodeId> = (0..nx)
        .map(|i| graph.input(Input::State(i as u32)))
        .collect();
    let mut roots: Vec<NodeId> = xdot.to_vec();
    roots.push(ldot);

    // (f_c, ℓ_c) at the state point `point`.
    let eval_at = |graph: &mut Graph, point: &[NodeId]| -> Vec<NodeId> {
        let replace: HashMap<NodeId, NodeId> =
            leaves.iter().copied().zip(point.iter().copied()).collect();
        graph.substitute(&roots, &replace)
    };
    // point + scale · k (componentwise over the states).
    let shifted = |graph: &mut Graph, point: &[NodeId], scale: NodeId, k: &[NodeId]| {
        point
            .iter()
            .zip(k)
            .map(|(&p, &ki)| {
                let s = graph.mul(scale, ki);
                graph.add(p, s)
            })
            .collect::<Vec<_>>()
    };

    let mut x: Vec<NodeId> = leaves.clone();
    let mut q: Option<NodeId> = None;
    for _ in 0..steps {
        let s1 = eval_at(graph, &x);
        let p2 = shifted(graph, &x, half_h, &s1[..nx]);
        let s2 = eval_at(graph, &p2);
        let p3 = shifted(graph, &x, half_h, &s2[..nx]);
        let s3 = eval_at(graph, &p3);
        let p4 = shifted(graph, &x, h, &s3[..nx]);
        let s4 = eval_at(graph, &p4);
        // Weighted stage sum k1 + 2k2 + 2k3 + k4 for every component of (x, q).
        let increments: Vec<NodeId> = (0..=nx)
            .map(|i| {
                let k23 = graph.add(s2[i], s3[i]);
                let twice = graph.mul(two, k23);
                let k14 = graph.add(s1[i], s4[i]);
                let sum = graph.add(k14, twice);
                graph.mul(sixth_h, sum)
            })
            .collect();
        x = x
            .iter()
            .zip(&increments)
            .map(|(&xi, &di)| graph.add(xi, di))
            .collect();
        q = Some(match q {
            None => increments[nx],
            Some(q) => graph.add(q, increments[nx]),
        });
    }
    StageMap {
        next_state: x,
        cost: q.expect("at least one RK4 step"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::{evaluate, Inputs, UnaryOp};

    /// ẋ0 = x1, ẋ1 = −sin(x0) + u0 (a pendulum), ℓ_c = x0² + u0².
    fn pendulum(g: &mut Graph) -> (Vec<NodeId>, NodeId) {
        let x0 = g.input(Input::State(0));
        let x1 = g.input(Input::State(1));
        let u0 = g.input(Input::Control(0));
        let s = g.unary(UnaryOp::Sin, x0);
        let ns = g.neg(s);
        let a = g.add(ns, u0);
        let xx = g.mul(x0, x0);
        let uu = g.mul(u0, u0);
        let l = g.add(xx, uu);
        (vec![x1, a], l)
    }

    /// Hand-written RK4 of the same system, the oracle.
    fn rk4_by_hand(x: [f64; 2], u: f64, dt: f64, steps: usize) -> ([f64; 2], f64) {
        let f = |x: [f64; 2]| ([x[1], -x[0].sin() + u], x[0] * x[0] + u * u);
        let h = dt / steps as f64;
        let (mut x, mut q) = (x, 0.0);
        for _ in 0..steps {
            let (k1, l1) = f(x);
            let (k2, l2) = f([x[0] + h / 2.0 * k1[0], x[1] + h / 2.0 * k1[1]]);
            let (k3, l3) = f([x[0] + h / 2.0 * k2[0], x[1] + h / 2.0 * k2[1]]);
            let (k4, l4) = f([x[0] + h * k3[0], x[1] + h * k3[1]]);
            for i in 0..2 {
                x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            q += h / 6.0 * (l1 + 2.0 * l2 + 2.0 * l3 + l4);
        }
        (x, q)
    }

    #[test]
    fn rk4_on_the_dag_matches_a_hand_written_rk4() {
        for steps in [1, 3] {
            let mut g = Graph::new();
            let (xdot, l) = pendulum(&mut g);
            let m = stage_map(
                &mut g,
                TimeDomain::Continuous { rk4_steps: steps },
                2,
                &xdot,
                l,
            );
            let (x, u, dt) = ([0.7, -0.4], 0.3, 0.1);
            let inputs = Inputs {
                x: &x,
                u: &[u],
                dt,
                ..Default::default()
            };
            let mut roots = m.next_state.clone();
            roots.push(m.cost);
            let got = evaluate(&g, &roots, &inputs);
            let (want_x, want_q) = rk4_by_hand(x, u, dt, steps);
            for (a, b) in got.iter().zip(want_x.iter().chain([&want_q])) {
                assert!((a - b).abs() <= 1e-14 * b.abs().max(1.0), "{a} vs {b}");
            }
        }
    }

    #[test]
    fn rk4_integrates_a_polynomial_flow_exactly() {
        // ẋ = 1, ℓ_c = x³: x(t) = x0 + t, ∫₀^dt (x0 + t)³ dt is a quartic, exact for RK4
        // (Simpson's rule in t is exact for cubics, and the stage points are exact here).
        let mut g = Graph::new();
        let x0 = g.input(Input::State(0));
        let one = g.constant(1.0);
        let cube = g.unary(UnaryOp::Powi(3), x0);
        let m = stage_map(
            &mut g,
            TimeDomain::Continuous { rk4_steps: 2 },
            1,
            &[one],
            cube,
        );
        let (x, dt) = (0.4, 0.5);
        let inputs = Inputs {
            x: &[x],
            dt,
            ..Default::default()
        };
        let got = evaluate(&g, &[m.next_state[0], m.cost], &inputs);
        let exact = ((x + dt).powi(4) - x.powi(4)) / 4.0;
        assert!((got[0] - (x + dt)).abs() < 1e-15);
        assert!((got[1] - exact).abs() < 1e-15, "{} vs {exact}", got[1]);
    }

    #[test]
    fn discrete_models_are_untouched() {
        let mut g = Graph::new();
        let (f, l) = pendulum(&mut g);
        let before = g.len();
        let m = stage_map(&mut g, TimeDomain::Discrete, 2, &f, l);
        assert_eq!(m.next_state, f);
        assert_eq!(m.cost, l);
        assert_eq!(g.len(), before);
    }
}
