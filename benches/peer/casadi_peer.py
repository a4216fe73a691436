#!/usr/bin/env python3
"""The CasADi + IPOPT side of the side-by-side benchmark (issue 7).

Reads the JSON written by `cargo run --release --example peer_export` (the recorded thesis
and zoo closed loops: OCP dimensions, bounds per stage, parameters per step and stage, the states
x(n), and nmpc's objective, iterations and solve time per state), solves the SAME OCP from
every recorded state with IPOPT, warm-started from its own previous solution, and prints a
table per scenario: objective agreement, iterations, median solve time of each, ratio.

    python3 casadi_peer.py LOOPS.json [--warm primal-dual|primal|none] [--json OUT.json]

The OCP (as in nmpc: `runtime/src/model.rs`, `runtime/src/ocp.rs`):

    min  sum_{k=0}^{N-1} l(x_k, u_k, p_k) + l_T(x_N, p_N)
    s.t. x_0 = x_hat,  x_{k+1} = f(x_k, u_k, p_k),
         state bounds on x_1..x_N, control bounds on u_0..u_{N-1},
         path bounds on g(x_k, u_k, p_k), k = 0..N-1, terminal bounds on g_T(x_N, p_N),

with the model equations of `models/src/*/*_model.rs` and `models/src/zoo/*_model.rs`
written again below with CasADi SX expressions (the constants are copied from those files;
the thesis models have no terminal cost l_T). acados_peer.py imports these model classes
(`model_for`, `terminal_cost`), so both peers solve the same expressions. Where nmpc's model is written in
a form CasADi cannot evaluate, an equivalent smooth form is used:

* holonomic robot and augmented path-following model: the literal exact discretisation
  (2.48) divides by u3 and is 0/0 at u3 = 0. Here it is written as
  R_e = tau*sinc(tau*u3/2)*R(x3 + tau*u3/2) (the form nmpc's e-graph pass produces), with
  sinc(h) = sin(h)/h for |h| >= 1e-4 and its Taylor polynomial 1 - h^2/6 + h^4/120 below
  (the branch error is below 1e-20; the divisor is guarded so no branch produces NaN).
* Newton-Euler arm: the joint torques enter the cost through the recursive Newton-Euler
  algorithm in nmpc's model; here through the closed-form inverse dynamics
  M(q) qdd + C(q, qd) qd + G(q) of the Lagrangian model file, the same function (the
  chapter 6 tests find 3.6e-14 Nm between the two over 1e5 samples).
* continuous models (chapter 4 and the zoo): one classical RK4 step per interval (two for
  the CSTR) for the dynamics and
  the running cost as a quadrature state, exactly nmpc's `#[dynamics(continuous,
  rk4_steps = 1)]` discretisation.

IPOPT gets the SQP's tolerances: tol = dual_inf_tol = tol_stationarity, constr_viol_tol =
tol_primal, compl_inf_tol = tol_complementarity, and exact Hessians (its default). Warm
start (default `primal-dual`): the previous primal-dual solution shifted by one stage as
the scenario's nmpc warm start does (`shift-propagate`: last control duplicated, last
state propagated through f; `shift-repeat-penultimate`: controls (u_1, ..., u_{N-2},
u_{N-2}, u_{N-1}), x_{N-1} and x_N propagated), with IPOPT's warm_start_init_point. The time of a solve is IPOPT's own `t_proc_total`
(CPU time inside the solver, function evaluations included; Python overhead excluded).
"""

import argparse
import json
import math
import statistics
import sys
import time

import casadi as ca
import numpy as np

INF = float("inf")


# ----------------------------------------------------------------------------------------
# Model equations (see the module docstring for where they come from).


def sinc(h):
    """sin(h)/h with the Taylor branch near 0 (smooth, no NaN in any branch)."""
    small = ca.fabs(h) < 1e-4
    safe = ca.if_else(small, 1.0, h)
    return ca.if_else(small, 1 - h**2 / 6 + h**4 / 120, ca.sin(safe) / safe)


def planar_exact_step(x1, x2, x3, u1, u2, u3, tau):
    """x+ = x + R_e(tau, x3, u3) u of (2.47)-(2.48) in the sinc form."""
    h = 0.5 * tau * u3
    k = tau * sinc(h)
    m = x3 + h
    c, s = ca.cos(m), ca.sin(m)
    return [x1 + k * (c * u1 - s * u2), x2 + k * (s * u1 + c * u2), x3 + tau * u3]


class Holonomic:
    """models/src/point_stabilization/holonomic_model.rs; p = (tau, q1..q3, r1..r3)."""

    A_PLUS_B = 0.223 + 0.205
    WHEEL_RADIUS = 0.127
    continuous = False

    def f(self, x, u, p, dt):
        return ca.vertcat(*planar_exact_step(x[0], x[1], x[2], u[0], u[1], u[2], p[0]))

    def l(self, x, u, p, dt):
        return sum(p[1 + i] * x[i] ** 2 + p[4 + i] * u[i] ** 2 for i in range(3))

    def g(self, x, u, p, dt):
        ab, r = self.A_PLUS_B, self.WHEEL_RADIUS
        return ca.vertcat(
            (u[0] - u[1] - ab * u[2]) / r,
            (u[0] + u[1] + ab * u[2]) / r,
            (u[0] - u[1] + ab * u[2]) / r,
            (u[0] + u[1] - ab * u[2]) / r,
        )

    def g_terminal(self, x, p):
        return ca.SX(0, 1)


def braking_limits(x, v, a):
    """(g+, g-) of one axis: x + max(v,0)^2/(2a), x - min(v,0)^2/(2a)."""
    square = v * v
    signed = v * ca.fabs(v)
    return [x + (square + signed) / (4 * a), x - (square - signed) / (4 * a)]


def rk4_with_cost(fc, lc, x, u, p, dt, steps=1):
    """nmpc's continuous discretisation: `steps` RK4 steps of dx = fc, dq = lc, q(0) = 0."""
    h = dt / steps
    q = 0
    for _ in range(steps):
        k1, c1 = fc(x, u, p), lc(x, u, p)
        x2 = x + 0.5 * h * k1
        k2, c2 = fc(x2, u, p), lc(x2, u, p)
        x3 = x + 0.5 * h * k2
        k3, c3 = fc(x3, u, p), lc(x3, u, p)
        x4 = x + h * k3
        k4, c4 = fc(x4, u, p), lc(x4, u, p)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        q = q + h / 6 * (c1 + 2 * c2 + 2 * c3 + c4)
    return x, q


class DoubleIntegrator:
    """models/src/acceleration/double_integrator_model.rs; x = (x1, x2, x4, x5), p = (a1, a2)."""

    LAMBDA = 0.01
    continuous = True

    def fc(self, x, u, p):
        return ca.vertcat(x[2], x[3], u[0], u[1])

    def lc(self, x, u, p):
        return sum(x[i] ** 2 for i in range(4)) + sum(self.LAMBDA * u[i] ** 2 for i in range(2))

    def f(self, x, u, p, dt):
        return rk4_with_cost(self.fc, self.lc, x, u, p, dt)[0]

    def l(self, x, u, p, dt):
        return rk4_with_cost(self.fc, self.lc, x, u, p, dt)[1]

    def rows(self, x, p):
        return ca.vertcat(*braking_limits(x[0], x[2], p[0]), *braking_limits(x[1], x[3], p[1]))

    def g(self, x, u, p, dt):
        return self.rows(x, p)

    def g_terminal(self, x, p):
        return self.rows(x, p)


class Robot:
    """models/src/acceleration/robot_model.rs; x = (x1..x6), u = (u1..u3), p = (a1, a2, u3bar)."""

    LAMBDA = 0.01
    continuous = True

    @staticmethod
    def world_velocity(x):
        c, s = ca.cos(x[2]), ca.sin(x[2])
        return c * x[3] - s * x[4], s * x[3] + c * x[4]

    def fc(self, x, u, p):
        w0, w1 = self.world_velocity(x)
        return ca.vertcat(w0, w1, x[5], u[0], u[1], u[2])

    def lc(self, x, u, p):
        return sum(x[i] ** 2 for i in range(6)) + sum(self.LAMBDA * u[i] ** 2 for i in range(3))

    def f(self, x, u, p, dt):
        return rk4_with_cost(self.fc, self.lc, x, u, p, dt)[0]

    def l(self, x, u, p, dt):
        return rk4_with_cost(self.fc, self.lc, x, u, p, dt)[1]

    def rows(self, x, p):
        w0, w1 = self.world_velocity(x)
        return ca.vertcat(
            *braking_limits(x[0], x[3], p[0]),
            *braking_limits(x[1], x[4], p[1]),
            *braking_limits(x[0], w0, p[0]),
            *braking_limits(x[1], w1, p[1]),
            *braking_limits(x[2], x[5], p[2]),
            x[3] * x[3] + x[4] * x[4],
        )

    def g(self, x, u, p, dt):
        return self.rows(x, p)

    def g_terminal(self, x, p):
        return self.rows(x, p)


class Augmented:
    """models/src/path_following/augmented_model.rs; z = (x1, x2, x3, theta), w = (u1, u2, u3, v),
    p = (tau, q1, q2, q3, qhat, r1, r2, r3, rhat, theta_c, c_{j,i} for j = 1..3, i = 0..5)."""

    DEGREE = 5
    NC = DEGREE + 1
    TAU, Q, R, CENTRE, COEFFICIENTS = 0, 1, 5, 9, 10
    continuous = False

    def path(self, theta, p):
        s = theta - p[self.CENTRE]
        value, slope = [], []
        for j in range(3):
            v, d = 0, 0
            for i in reversed(range(self.NC)):
                d = d * s + v
                v = v * s + p[self.COEFFICIENTS + j * self.NC + i]
            value.append(v)
            slope.append(d)
        return value, slope

    @staticmethod
    def reference_control(x3, dp, v, tau):
        u3 = dp[2] * v
        h = 0.5 * tau * u3
        m = x3 + h
        k = v / sinc(h)
        return [
            k * (ca.cos(m) * dp[0] + ca.sin(m) * dp[1]),
            k * (ca.cos(m) * dp[1] - ca.sin(m) * dp[0]),
            u3,
        ]

    def f(self, z, w, p, dt):
        tau = p[self.TAU]
        planar = planar_exact_step(z[0], z[1], z[2], w[0], w[1], w[2], tau)
        return ca.vertcat(*planar, z[3] + tau * w[3])

    def l(self, z, w, p, dt):
        point, slope = self.path(z[3], p)
        u_ref = self.reference_control(z[2], slope, w[3], p[self.TAU])
        cost = p[self.Q + 3] * z[3] ** 2 + p[self.R + 3] * w[3] ** 2
        for i in range(3):
            e = z[i] - point[i]
            du = w[i] - u_ref[i]
            cost += p[self.Q + i] * e * e + p[self.R + i] * du * du
        return cost

    def g(self, z, w, p, dt):
        return ca.SX(0, 1)

    def g_terminal(self, x, p):
        return ca.SX(0, 1)


class Arm:
    """The closed form of models/src/arm/lagrangian_model.rs (rods of 1 kg, 0.5 m)."""

    N = 3
    TAU = 0.1
    MASSES = [1.0, 1.0, 1.0]
    LENGTHS = [0.5, 0.5, 0.5]
    GRAVITY = 9.81
    Q_WEIGHT, R_WEIGHT, S_WEIGHT = 200.0, 20.0, 1.0
    continuous = False

    def com(self, i):
        return 0.5 * self.LENGTHS[i]

    def rod_inertia(self, i):
        return self.MASSES[i] * self.LENGTHS[i] ** 2 / 12

    def coefficients(self):
        m, l = self.MASSES, self.LENGTHS
        r1, r2, r3 = self.com(0), self.com(1), self.com(2)
        i1, i2, i3 = self.rod_inertia(0), self.rod_inertia(1), self.rod_inertia(2)
        a3 = i3 + m[2] * r3 * r3
        a2 = i2 + m[1] * r2 * r2 + m[2] * l[1] * l[1] + a3
        a1 = i1 + m[0] * r1 * r1 + (m[1] + m[2]) * l[0] * l[0] + a2
        h12 = (m[1] * r2 + m[2] * l[1]) * l[0]
        h13 = m[2] * l[0] * r3
        h23 = m[2] * l[1] * r3
        return [a1, a2, a3], h12, h13, h23

    def mass_matrix(self, q):
        a, h12, h13, h23 = self.coefficients()
        c2, c3, c23 = ca.cos(q[1]), ca.cos(q[2]), ca.cos(q[1] + q[2])
        m11 = a[0] + 2 * h12 * c2 + 2 * h13 * c23 + 2 * h23 * c3
        m12 = a[1] + h12 * c2 + h13 * c23 + 2 * h23 * c3
        m13 = a[2] + h13 * c23 + h23 * c3
        m22 = a[1] + 2 * h23 * c3
        m23 = a[2] + h23 * c3
        m33 = a[2]
        return [[m11, m12, m13], [m12, m22, m23], [m13, m23, m33]]

    def mass_matrix_partials(self, q):
        _, h12, h13, h23 = self.coefficients()
        s2, s3, s23 = ca.sin(q[1]), ca.sin(q[2]), ca.sin(q[1] + q[2])
        d2_11 = -2 * (h12 * s2 + h13 * s23)
        d2_12 = -(h12 * s2 + h13 * s23)
        d2_13 = -h13 * s23
        d3_11 = -2 * (h13 * s23 + h23 * s3)
        d3_12 = -(h13 * s23 + 2 * h23 * s3)
        d3_13 = -(h13 * s23 + h23 * s3)
        d3_22 = -2 * h23 * s3
        d3_23 = -h23 * s3
        zero = [[0, 0, 0], [0, 0, 0], [0, 0, 0]]
        return [
            zero,
            [[d2_11, d2_12, d2_13], [d2_12, 0, 0], [d2_13, 0, 0]],
            [[d3_11, d3_12, d3_13], [d3_12, d3_22, d3_23], [d3_13, d3_23, 0]],
        ]

    def coriolis_matrix(self, q, qd):
        dm = self.mass_matrix_partials(q)
        n = self.N
        c = [[0] * n for _ in range(n)]
        for i in range(n):
            for j in range(n):
                for k in range(n):
                    c[i][j] += 0.5 * (dm[k][i][j] + dm[j][i][k] - dm[i][j][k]) * qd[k]
        return c

    def gravity_torques(self, q):
        m, l, g = self.MASSES, self.LENGTHS, self.GRAVITY
        c1, c12, c123 = ca.cos(q[0]), ca.cos(q[0] + q[1]), ca.cos(q[0] + q[1] + q[2])
        g3 = g * m[2] * self.com(2) * c123
        g2 = g * (m[1] * self.com(1) + m[2] * l[1]) * c12 + g3
        g1 = g * (m[0] * self.com(0) + (m[1] + m[2]) * l[0]) * c1 + g2
        return [g1, g2, g3]

    @staticmethod
    def mat_vec(a, w):
        return [sum(a[i][k] * w[k] for k in range(3)) for i in range(3)]

    def inverse_dynamics(self, q, qd, qdd):
        inertial = self.mat_vec(self.mass_matrix(q), qdd)
        coriolis = self.mat_vec(self.coriolis_matrix(q, qd), qd)
        gravity = self.gravity_torques(q)
        return [inertial[i] + coriolis[i] + gravity[i] for i in range(3)]

    @staticmethod
    def solve_spd(a, b):
        """A = L D L^T without pivoting, as the Lagrangian model file does."""
        n = 3
        low = [[0] * n for _ in range(n)]
        d = [0] * n
        for j in range(n):
            dj = a[j][j]
            for k in range(j):
                dj = dj - low[j][k] * low[j][k] * d[k]
            d[j] = dj
            for i in range(j + 1, n):
                lij = a[i][j]
                for k in range(j):
                    lij = lij - low[i][k] * low[j][k] * d[k]
                low[i][j] = lij / dj
        y = [0] * n
        for i in range(n):
            y[i] = b[i]
            for k in range(i):
                y[i] = y[i] - low[i][k] * y[k]
        sol = [0] * n
        for i in reversed(range(n)):
            sol[i] = y[i] / d[i]
            for k in range(i + 1, n):
                sol[i] = sol[i] - low[k][i] * sol[k]
        return sol

    def forward_dynamics(self, q, qd, gamma):
        coriolis = self.mat_vec(self.coriolis_matrix(q, qd), qd)
        gravity = self.gravity_torques(q)
        rhs = [gamma[i] - coriolis[i] - gravity[i] for i in range(3)]
        return self.solve_spd(self.mass_matrix(q), rhs)

    def end_effector(self, q):
        angle, tip = 0, [0, 0]
        for i in range(3):
            angle = angle + q[i]
            tip[0] = tip[0] + self.LENGTHS[i] * ca.cos(angle)
            tip[1] = tip[1] + self.LENGTHS[i] * ca.sin(angle)
        return tip

    def tracking(self, q, p):
        tip = self.end_effector(q)
        return self.Q_WEIGHT * ((tip[0] - p[1]) ** 2 + (tip[1] - p[2]) ** 2)


class NewtonEuler(Arm):
    """models/src/arm/newton_euler_model.rs: x = (q, u_prev), u = joint speeds, p = (phi, x*)."""

    def motion(self, x, u):
        q = [x[i] for i in range(3)]
        qd = [0.5 * (u[i] + x[3 + i]) for i in range(3)]
        qdd = [(u[i] - x[3 + i]) / self.TAU for i in range(3)]
        return q, qd, qdd

    def f(self, x, u, p, dt):
        return ca.vertcat(*[x[i] + self.TAU * u[i] for i in range(3)], *[u[i] for i in range(3)])

    def l(self, x, u, p, dt):
        q, qd, qdd = self.motion(x, u)
        gamma = self.inverse_dynamics(q, qd, qdd)
        cost = self.tracking(q, p)
        for i in range(3):
            cost += self.R_WEIGHT * u[i] ** 2 + p[0] * self.S_WEIGHT * gamma[i] ** 2
        return cost

    def g(self, x, u, p, dt):
        q, qd, qdd = self.motion(x, u)
        return ca.vertcat(*self.inverse_dynamics(q, qd, qdd))

    def g_terminal(self, x, p):
        return ca.SX(0, 1)


class Lagrangian(Arm):
    """models/src/arm/lagrangian_model.rs: x = (q, qd), u = joint torques, p = (phi, x*)."""

    def f(self, x, u, p, dt):
        q = [x[i] for i in range(3)]
        qd = [x[3 + i] for i in range(3)]
        qdd = self.forward_dynamics(q, qd, [u[i] for i in range(3)])
        t = self.TAU
        return ca.vertcat(
            *[q[i] + t * qd[i] + 0.5 * t * t * qdd[i] for i in range(3)],
            *[qd[i] + t * qdd[i] for i in range(3)],
        )

    def l(self, x, u, p, dt):
        q = [x[i] for i in range(3)]
        cost = self.tracking(q, p)
        for i in range(3):
            cost += self.R_WEIGHT * x[3 + i] ** 2 + p[0] * self.S_WEIGHT * u[i] ** 2
        return cost

    def g(self, x, u, p, dt):
        return ca.SX(0, 1)

    def g_terminal(self, x, p):
        return ca.SX(0, 1)


# ----------------------------------------------------------------------------------------
# The problem zoo (models/src/zoo/*_model.rs, constants copied from those files): all
# continuous, discretised by nmpc's RK4 step(s) with the running cost as a quadrature
# state, plus a terminal cost `lt(x_N, p_N)`.


class Continuous:
    """A continuous model: `fc`, `lc` and `RK4_STEPS` give f and l as nmpc discretises them."""

    continuous = True
    RK4_STEPS = 1

    def f(self, x, u, p, dt):
        return rk4_with_cost(self.fc, self.lc, x, u, p, dt, self.RK4_STEPS)[0]

    def l(self, x, u, p, dt):
        return rk4_with_cost(self.fc, self.lc, x, u, p, dt, self.RK4_STEPS)[1]

    def g(self, x, u, p, dt):
        return ca.SX(0, 1)

    def g_terminal(self, x, p):
        return ca.SX(0, 1)


class CartPole(Continuous):
    """models/src/zoo/cart_pole_model.rs: x = (p, theta, v, omega), theta = 0 hanging, u = F."""

    CART_MASS, POLE_MASS, LENGTH, GRAVITY = 1.0, 0.1, 0.8, 9.81
    UPRIGHT = math.pi
    Q = [1e3, 1e3, 1e-2, 1e-2]
    R = 1e-2

    def fc(self, x, u, p):
        mc, mp, l, g = self.CART_MASS, self.POLE_MASS, self.LENGTH, self.GRAVITY
        s, c = ca.sin(x[1]), ca.cos(x[1])
        w2 = x[3] * x[3]
        delta = mc + mp * s * s
        acc = (u[0] + mp * s * (l * w2 + g * c)) / delta
        alpha = (-u[0] * c - mp * l * w2 * c * s - (mc + mp) * g * s) / (l * delta)
        return ca.vertcat(x[2], x[3], acc, alpha)

    def deviation(self, x):
        e = [x[0], x[1] - self.UPRIGHT, x[2], x[3]]
        return sum(self.Q[i] * e[i] * e[i] for i in range(4))

    def lc(self, x, u, p):
        return self.deviation(x) + self.R * u[0] * u[0]

    def lt(self, x, p):
        return self.deviation(x)


class Cstr(Continuous):
    """models/src/zoo/cstr_model.rs (Chen & Allgoewer 1998): x = (C_A, T), u = T_c, minutes."""

    RK4_STEPS = 2
    DILUTION = 100.0 / 100.0
    FEED_CONCENTRATION, FEED_TEMPERATURE = 1.0, 350.0
    K0, ACTIVATION = 7.2e10, 8750.0
    HEATING = 5e4 / (1000.0 * 0.239)
    COOLING = 5e4 / (100.0 * 1000.0 * 0.239)
    STEADY_STATE = [0.5, 350.0, 300.0]

    def fc(self, x, u, p):
        rate = self.K0 * ca.exp(-self.ACTIVATION / x[1]) * x[0]
        return ca.vertcat(
            self.DILUTION * (self.FEED_CONCENTRATION - x[0]) - rate,
            self.DILUTION * (self.FEED_TEMPERATURE - x[1]) + self.HEATING * rate + self.COOLING * (u[0] - x[1]),
        )

    def state_cost(self, x):
        c = (x[0] - self.STEADY_STATE[0]) / 0.5
        t = (x[1] - self.STEADY_STATE[1]) / 10.0
        return c * c + t * t

    def lc(self, x, u, p):
        v = (u[0] - self.STEADY_STATE[2]) / 10.0
        return self.state_cost(x) + 0.1 * v * v

    def lt(self, x, p):
        return 10.0 * self.state_cost(x)


class Unicycle(Continuous):
    """models/src/zoo/unicycle_model.rs: x = (px, py, theta), u = (v, omega), p = goal."""

    OBSTACLES = [[1.5, 0.1, 0.5], [3.0, -0.4, 0.4], [2.5, 0.9, 0.3]]

    def fc(self, x, u, p):
        return ca.vertcat(u[0] * ca.cos(x[2]), u[0] * ca.sin(x[2]), u[1])

    def lc(self, x, u, p):
        return (
            (x[0] - p[0]) ** 2 + (x[1] - p[1]) ** 2 + 0.1 * x[2] * x[2] + 0.1 * (u[0] * u[0] + u[1] * u[1])
        )

    def lt(self, x, p):
        return 10.0 * ((x[0] - p[0]) ** 2 + (x[1] - p[1]) ** 2)

    def clearance(self, x):
        return ca.vertcat(*[(x[0] - cx) ** 2 + (x[1] - cy) ** 2 - r * r for cx, cy, r in self.OBSTACLES])

    def g(self, x, u, p, dt):
        return self.clearance(x)

    def g_terminal(self, x, p):
        return self.clearance(x)


class Quadrotor(Continuous):
    """models/src/zoo/quadrotor_model.rs (Luukkonen 2011): x = (xi, eta, xi_dot, omega), u = thrusts."""

    MASS, ARM = 0.468, 0.225
    YAW_RATIO = 1.140e-7 / 2.980e-6
    IXX, IZZ = 4.856e-3, 8.801e-3
    GRAVITY = 9.81
    HOVER_THRUST = MASS * GRAVITY / 4.0

    def fc(self, x, u, p):
        sphi, cphi = ca.sin(x[3]), ca.cos(x[3])
        sth, cth = ca.sin(x[4]), ca.cos(x[4])
        spsi, cpsi = ca.sin(x[5]), ca.cos(x[5])
        pr, q, r = x[9], x[10], x[11]
        a = (u[0] + u[1] + u[2] + u[3]) / self.MASS
        tau_phi = self.ARM * (u[3] - u[1])
        tau_theta = self.ARM * (u[2] - u[0])
        tau_psi = self.YAW_RATIO * (u[0] - u[1] + u[2] - u[3])
        ixx, izz = self.IXX, self.IZZ
        return ca.vertcat(
            x[6],
            x[7],
            x[8],
            pr + sphi * sth / cth * q + cphi * sth / cth * r,
            cphi * q - sphi * r,
            (sphi * q + cphi * r) / cth,
            a * (cpsi * sth * cphi + spsi * sphi),
            a * (spsi * sth * cphi - cpsi * sphi),
            a * cth * cphi - self.GRAVITY,
            (tau_phi - (izz - ixx) * q * r) / ixx,
            (tau_theta - (ixx - izz) * pr * r) / ixx,
            tau_psi / izz,
        )

    def state_cost(self, x, p):
        s = 0
        for i in range(3):
            s += 10.0 * (x[i] - p[i]) ** 2
            s += x[3 + i] ** 2 + x[6 + i] ** 2 + 0.1 * x[9 + i] ** 2
        return s

    def lc(self, x, u, p):
        return self.state_cost(x, p) + sum((u[i] - self.HOVER_THRUST) ** 2 for i in range(4))

    def lt(self, x, p):
        return 10.0 * self.state_cost(x, p)


class Chain(Continuous):
    """models/src/zoo/chain_model.rs: `masses` masses, the first fixed at the origin, the last
    one's velocity the control; x = (p_1..p_{M-2}, p_{M-1}, v_1..v_{M-2}), p = reference state."""

    MASS, STIFFNESS, REST_LENGTH, GRAVITY = 0.033, 1.0, 0.033, 9.81
    Q_POSITION, Q_VELOCITY, R = 1.0, 1.0, 0.01

    def __init__(self, masses):
        self.masses = masses
        self.free = masses - 2
        self.nx = 6 * self.free + 3

    def position(self, x, i, c):
        return 0 if i == 0 else x[3 * (i - 1) + c]

    def fc(self, x, u, p):
        m, free = self.masses, self.free
        out = [0] * self.nx
        force = [0] * (3 * (m - 1))
        for j in range(m - 1):
            d = [self.position(x, j + 1, c) - self.position(x, j, c) for c in range(3)]
            norm = ca.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
            scale = self.STIFFNESS * (1.0 - self.REST_LENGTH / norm)
            for c in range(3):
                force[3 * j + c] = scale * d[c]
        for i in range(free):
            for c in range(3):
                out[3 * i + c] = x[3 * (free + 1) + 3 * i + c]
                out[3 * (free + 1) + 3 * i + c] = (force[3 * (i + 1) + c] - force[3 * i + c]) / self.MASS
            out[3 * (free + 1) + 3 * i + 2] -= self.GRAVITY
        for c in range(3):
            out[3 * free + c] = u[c]
        return ca.vertcat(*out)

    def state_cost(self, x, p):
        s = 0
        for i in range(self.nx):
            w = self.Q_POSITION if i < 3 * (self.free + 1) else self.Q_VELOCITY
            s += w * (x[i] - p[i]) ** 2
        return s

    def lc(self, x, u, p):
        return self.state_cost(x, p) + sum(self.R * u[c] * u[c] for c in range(3))

    def lt(self, x, p):
        return self.state_cost(x, p)



MODELS = {
    "holonomic": Holonomic,
    "double_integrator": DoubleIntegrator,
    "robot": Robot,
    "augmented": Augmented,
    "newton_euler": NewtonEuler,
    "lagrangian": Lagrangian,
    "cart_pole": CartPole,
    "cstr": Cstr,
    "unicycle": Unicycle,
    "quadrotor": Quadrotor,
}


def model_for(name):
    """The model class instance of a scenario's `model` field (`chain_nxNN` for the chains)."""
    if name.startswith("chain_nx"):
        nx = int(name[len("chain_nx") :])
        return Chain((nx - 3) // 6 + 2)
    return MODELS[name]()


def terminal_cost(model, x, p):
    """The model's terminal cost (zero for the thesis models, which have none)."""
    lt = getattr(model, "lt", None)
    return lt(x, p) if lt is not None else 0


# ----------------------------------------------------------------------------------------
# The OCP as one NLP.


def lower(values):
    return [(-INF if b is None else b) for b in values]


def upper(values):
    return [(INF if b is None else b) for b in values]


class Ocp:
    """The multiple-shooting NLP of one scenario, w = (x_0, u_0, ..., x_{N-1}, u_{N-1}, x_N),
    with parameters P = (x_hat, p_0, ..., p_N)."""

    def __init__(self, sc, opts):
        self.sc = sc
        model = model_for(sc["model"])
        nx, nu, np_, n = sc["nx"], sc["nu"], sc["np"], sc["horizon"]
        self.nx, self.nu, self.np, self.n = nx, nu, np_, n
        dt = sc["dt"] or 0.0
        self.model, self.dt = model, dt
        nz = nx + nu
        w = ca.SX.sym("w", n * nz + nx)
        P = ca.SX.sym("P", nx + (n + 1) * np_)
        xs = [w[k * nz : k * nz + nx] for k in range(n + 1)]
        us = [w[k * nz + nx : (k + 1) * nz] for k in range(n)]
        ps = [P[nx + k * np_ : nx + (k + 1) * np_] for k in range(n + 1)]
        J = 0
        g, lbg, ubg = [], [], []
        # Which rows of g go into the NLP, per stage: only those with a finite side (nmpc
        # drops rows without finite bounds from its QPs too).
        self.g_blocks = []  # (kind, k, [row indices]) in NLP order, for shifting duals
        for k in range(n):
            J += model.l(xs[k], us[k], ps[k], dt)
            g.append(xs[k + 1] - model.f(xs[k], us[k], ps[k], dt))
            lbg += [0.0] * nx
            ubg += [0.0] * nx
            self.g_blocks.append(("dyn", k, list(range(nx))))
            lo, hi = lower(sc["path_lower"][k]), upper(sc["path_upper"][k])
            rows = [i for i in range(sc["ng"]) if math.isfinite(lo[i]) or math.isfinite(hi[i])]
            if rows:
                gk = model.g(xs[k], us[k], ps[k], dt)
                g.append(ca.vertcat(*[gk[i] for i in rows]))
                lbg += [lo[i] for i in rows]
                ubg += [hi[i] for i in rows]
            self.g_blocks.append(("path", k, rows))
        J += terminal_cost(model, xs[n], ps[n])
        lo, hi = lower(sc["terminal_lower"]), upper(sc["terminal_upper"])
        rows = [i for i in range(sc["ngt"]) if math.isfinite(lo[i]) or math.isfinite(hi[i])]
        if rows:
            gt = model.g_terminal(xs[n], ps[n])
            g.append(ca.vertcat(*[gt[i] for i in rows]))
            lbg += [lo[i] for i in rows]
            ubg += [hi[i] for i in rows]
        self.g_blocks.append(("terminal", n, rows))
        # Initial condition as the equality bounds of x_0 below (IPOPT removes fixed
        # variables), so no row for it.
        self.lbg, self.ubg = np.array(lbg), np.array(ubg)
        lbw, ubw = [], []
        for k in range(n + 1):
            lbw += lower(sc["state_lower"][k])
            ubw += upper(sc["state_upper"][k])
            if k < n:
                lbw += lower(sc["control_lower"][k])
                ubw += upper(sc["control_upper"][k])
        self.lbw, self.ubw = np.array(lbw), np.array(ubw)
        s = sc["settings"]
        self.warm_start = s.get("warm_start", "shift-propagate")
        scale = opts.tol_scale
        ipopt = {
            "print_level": 0,
            "tol": scale * s["tol_stationarity"],
            "dual_inf_tol": scale * s["tol_stationarity"],
            "constr_viol_tol": scale * s["tol_primal"],
            "compl_inf_tol": scale * s["tol_complementarity"],
            "max_iter": 3000,
            "sb": "yes",
        }
        if opts.warm == "primal-dual":
            ipopt.update(
                {
                    "warm_start_init_point": "yes",
                    "warm_start_bound_push": 1e-9,
                    "warm_start_bound_frac": 1e-9,
                    "warm_start_slack_bound_push": 1e-9,
                    "warm_start_slack_bound_frac": 1e-9,
                    "warm_start_mult_bound_push": 1e-9,
                    "mu_init": 1e-5,
                }
            )
        nlp = {"x": w, "p": P, "f": J, "g": ca.vertcat(*g) if g else ca.SX(0, 1)}
        self.solver = ca.nlpsol("peer", "ipopt", nlp, {"ipopt": ipopt, "print_time": False})
        self.w, self.P = w, P
        # One step of the dynamics, for the warm start's propagated last state.
        x, u, p = ca.SX.sym("x", nx), ca.SX.sym("u", nu), ca.SX.sym("p", np_)
        self.step = ca.Function("step", [x, u, p], [model.f(x, u, p, dt)])
        self.objective = ca.Function("objective", [w, P], [J])

    def params(self, step, x_hat):
        stages = self.sc["params"][step if self.sc["params_per_step"] else 0]
        return np.concatenate([np.array(x_hat, dtype=float)] + [np.array(p, dtype=float) for p in stages])

    def cold_guess(self, x_hat):
        """nmpc's cold start: every state x_hat, controls zero, projected onto the bounds."""
        nz = self.nx + self.nu
        w0 = np.zeros(self.n * nz + self.nx)
        for k in range(self.n + 1):
            w0[k * nz : k * nz + self.nx] = x_hat
        return np.clip(w0, self.lbw, self.ubw)

    def shift(self, w, lam_w, lam_g, P):
        """The previous solution shifted by one stage, as nmpc's warm start of the scenario
        (`self.warm_start`) does: new stage k takes old stage src(k)'s control and
        multipliers, and the states from `first` on are propagated through f."""
        nx, nu, n = self.nx, self.nu, self.n
        nz = nx + nu
        repeat = self.warm_start == "shift-repeat-penultimate" and n >= 2
        src = [k if repeat and k + 2 >= n else min(k + 1, n - 1) for k in range(n)]
        first = n - 1 if repeat else n
        w = np.array(w).ravel()
        lw = np.array(lam_w).ravel()
        new, new_lw = w.copy(), lw.copy()
        for k in range(n):
            u_new, u_old = slice(k * nz + nx, (k + 1) * nz), slice(src[k] * nz + nx, (src[k] + 1) * nz)
            new[u_new], new_lw[u_new] = w[u_old], lw[u_old]
        for k in range(n + 1):
            # x_k's multipliers (and the state where it is not propagated, or its
            # propagation fails) from x_{k+1}; x_N keeps its own.
            x_new, x_old = slice(k * nz, k * nz + nx), slice(min(k + 1, n) * nz, min(k + 1, n) * nz + nx)
            new_lw[x_new] = lw[x_old]
            new[x_new] = w[x_old]
        for k in range(first, n + 1):
            x_prev = new[(k - 1) * nz : (k - 1) * nz + nx]
            u_prev = new[(k - 1) * nz + nx : k * nz]
            p_prev = P[nx + (k - 1) * self.np : nx + k * self.np]
            nxt = np.array(self.step(x_prev, u_prev, p_prev)).ravel()
            if np.all(np.isfinite(nxt)):
                new[k * nz : k * nz + nx] = nxt
        lg = np.array(lam_g).ravel()
        # The duals of g are laid out block by block (dynamics, path per stage, terminal);
        # stage k takes stage src(k)'s blocks (rows of different stages may differ).
        offsets, at = {}, 0
        for kind, k, rows in self.g_blocks:
            offsets[(kind, k)] = (at, rows)
            at += len(rows)
        new_lg = lg.copy()
        for kind in ("dyn", "path"):
            for k in range(n):
                if src[k] == k:
                    continue
                dst, rd = offsets[(kind, k)]
                s, rs = offsets[(kind, src[k])]
                if rd == rs and rd:
                    new_lg[dst : dst + len(rd)] = lg[s : s + len(rs)]
        return new, new_lw, new_lg


def solve_loop(sc, opts):
    ocp = Ocp(sc, opts)
    nx, n = ocp.nx, ocp.n
    results = []
    prev = None
    for step, x_hat in enumerate(sc["states"]):
        x_hat = np.array(x_hat, dtype=float)
        P = ocp.params(step, x_hat)
        lbw, ubw = ocp.lbw.copy(), ocp.ubw.copy()
        lbw[:nx] = x_hat
        ubw[:nx] = x_hat
        args = {"p": P, "lbx": lbw, "ubx": ubw, "lbg": ocp.lbg, "ubg": ocp.ubg}
        if prev is None or opts.warm == "none":
            args["x0"] = ocp.cold_guess(x_hat)
        else:
            w0, lw0, lg0 = ocp.shift(prev["x"], prev["lam_x"], prev["lam_g"], P)
            w0[:nx] = x_hat
            args["x0"] = np.clip(w0, lbw, ubw)
            if opts.warm == "primal-dual":
                args["lam_x0"] = lw0
                args["lam_g0"] = lg0
        t = time.perf_counter()
        sol = ocp.solver(**args)
        wall = time.perf_counter() - t
        st = ocp.solver.stats()
        prev = sol
        results.append(
            {
                "objective": float(sol["f"]),
                "iterations": int(st.get("iter_count", -1)),
                "success": bool(st.get("success", False)),
                "status": st.get("return_status", "?"),
                "cpu_us": 1e6 * float(st.get("t_proc_total", wall)),
                # CPU time in CasADi's function evaluations (objective, constraints and
                # their derivatives) within that total.
                "eval_cpu_us": 1e6
                * sum(
                    float(st.get(k, 0.0))
                    for k in (
                        "t_proc_nlp_f",
                        "t_proc_nlp_g",
                        "t_proc_nlp_grad_f",
                        "t_proc_nlp_jac_g",
                        "t_proc_nlp_hess_l",
                    )
                ),
                "wall_us": 1e6 * float(st.get("t_wall_total", wall)),
                "python_wall_us": 1e6 * wall,
            }
        )
    return results


def relative(a, b):
    return abs(a - b) / max(abs(b), 1e-300)


def report(sc, res):
    ours = sc["ours"]
    n = len(res)
    rel = [relative(r["objective"], v) for r, v in zip(res, ours["objective"]) if v is not None]
    ok_ours = sum(1 for s in ours["status"] if s == "Solved")
    ok_peer = sum(1 for r in res if r["success"])
    ours_cpu = statistics.median(ours["cpu_us"])
    peer_cpu = statistics.median(r["cpu_us"] for r in res)
    eval_share = sum(r["eval_cpu_us"] for r in res) / max(sum(r["cpu_us"] for r in res), 1e-300)
    ours_wall = statistics.median(ours["wall_us"])
    peer_wall = statistics.median(r["wall_us"] for r in res)
    absolute = [abs(r["objective"] - v) for r, v in zip(res, ours["objective"]) if v is not None]
    within = sum(1 for x in rel if x <= 1e-6)
    lower_peer = sum(1 for r, v in zip(res, ours["objective"]) if v is not None and r["objective"] < v * (1 - 1e-6))
    return {
        "name": sc["name"],
        "description": sc["description"],
        "backend": sc["backend"],
        "solves": n,
        "solved_ours": ok_ours,
        "solved_ipopt": ok_peer,
        "rel_max": max(rel) if rel else float("nan"),
        "rel_median": statistics.median(rel) if rel else float("nan"),
        "abs_max": max(absolute) if absolute else float("nan"),
        "within_1e-6": within,
        "ipopt_lower": lower_peer,
        "its_ours": statistics.mean(ours["iterations"]),
        "its_ipopt": statistics.mean(r["iterations"] for r in res),
        "cpu_us_ours": ours_cpu,
        "cpu_us_ipopt": peer_cpu,
        "wall_us_ours": ours_wall,
        "wall_us_ipopt": peer_wall,
        "ipopt_eval_share": eval_share,
        "ratio_cpu": peer_cpu / ours_cpu,
        "ratio_wall": peer_wall / ours_wall,
    }


def print_table(rows):
    print(
        "| scenario | solves | solved (nmpc / IPOPT) | rel. obj. diff max / median | abs. max | "
        "≤ 1e-6 | IPOPT lower | SQP its (mean) | IPOPT its (mean) | nmpc median µs (CPU / wall) | "
        "IPOPT median µs (CPU / wall) | IPOPT in CasADi evaluations | ratio (CPU / wall) |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        print(
            f"| {r['name']} ({r['backend']}) | {r['solves']} | {r['solved_ours']} / {r['solved_ipopt']} | "
            f"{r['rel_max']:.1e} / {r['rel_median']:.1e} | {r['abs_max']:.1e} | {r['within_1e-6']} | {r['ipopt_lower']} | "
            f"{r['its_ours']:.2f} | {r['its_ipopt']:.1f} | {r['cpu_us_ours']:.1f} / {r['wall_us_ours']:.1f} | "
            f"{r['cpu_us_ipopt']:.0f} / {r['wall_us_ipopt']:.0f} | {100 * r['ipopt_eval_share']:.0f}% | "
            f"{r['ratio_cpu']:.1f}× / {r['ratio_wall']:.1f}× |"
        )


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("loops", help="JSON written by the peer_export example")
    ap.add_argument("--warm", choices=["primal-dual", "primal", "none"], default="primal-dual")
    ap.add_argument(
        "--tol-scale",
        type=float,
        default=1.0,
        help="multiply IPOPT's tolerances (default: nmpc's SQP tolerances) by this factor",
    )
    ap.add_argument("--json", help="also write the per-scenario summary and per-solve results here")
    ap.add_argument("--only", nargs="*", default=[], help="scenario name filters")
    opts = ap.parse_args()
    with open(opts.loops) as fh:
        data = json.load(fh)
    rows, detail = [], {}
    for sc in data["scenarios"]:
        if opts.only and not any(f in sc["name"] for f in opts.only):
            continue
        t = time.perf_counter()
        res = solve_loop(sc, opts)
        row = report(sc, res)
        rows.append(row)
        detail[sc["name"]] = res
        print(
            f"{sc['name']}: {len(res)} IPOPT solves in {time.perf_counter() - t:.1f} s",
            file=sys.stderr,
        )
    print(
        f"\nCasADi {ca.__version__} + IPOPT, warm start: {opts.warm}, "
        f"tolerances × {opts.tol_scale:g}\n"
    )
    print_table(rows)
    if opts.json:
        with open(opts.json, "w") as fh:
            json.dump({"summary": rows, "solves": detail}, fh)


if __name__ == "__main__":
    main()
