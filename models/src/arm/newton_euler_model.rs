//! The joint-velocity controlled 3R arm whose torques come from the recursive Newton-Euler
//! algorithm in screw form (thesis §6.2-§6.4, eqs. (6.2)-(6.15), (6.19), appendix C).
use nmpc::prelude::*;

/// Planar 3R arm of three thin rods, joint velocities as controls, joint torques by the
/// Newton-Euler recursion over the product of exponentials (thesis chapter 6).
///
/// # Geometry and frames
/// The arm moves in the `x-y` plane; every joint turns about `z`. Gravity points along
/// `-y` (`y` is up) with `g = 9.81 m/s²`; at `q = 0` the arm is stretched horizontally
/// along `+x`. Frame 0 sits at joint 1 (the base); the frame of link `i` sits at the link's
/// **centre of mass**, its `x` axis along the rod, so that the spatial inertia `I_i` is
/// diagonal (a thin rod: `diag(0, ml²/12, ml²/12, m, m, m)` in the `(ω, v)` order of
/// appendix C; the zero is the rod's moment about its own axis). The end-effector frame
/// sits at the tip, `l/2` beyond the last centre of mass.
///
/// # Kinematics (6.2)-(6.5)
/// `S_i = (ω, v)` is the screw axis of joint `i` in frame `i-1` at the home position
/// (6.3): `ω = z` and `v = -ω × r` with `r` the joint's position in frame `i-1`.
/// `T_{i-1,i}(q_i) = e^{[S_i] q_i} M_i` (6.2) with `M_i` the translation between the frames
/// at `q = 0`, and `T_{0,4} = T_{0,1} T_{1,2} T_{2,3} M_4` (6.5) gives the end effector.
/// The exponential of a unit-rotation screw is `e^{[S]θ} = (Θ, (I − Θ)(ω × v) + ωωᵀv θ)`
/// with Rodrigues' `Θ = I + sin θ [ω] + (1 − cos θ)[ω]²`.
///
/// # Dynamics (6.6)-(6.11), and where the thesis is corrected
/// - (6.8)-(6.11) add the joint twist in frame `i` coordinates, so they need the screw axis
///   in frame `i`, `A_i = Ad_{M_i⁻¹}(S_i)`; the thesis writes `S_i` in both places. Since
///   `e^{[S]q} M = M e^{[Ad_{M⁻¹} S] q}`, this is the same `T_{i-1,i}`.
/// - (6.6) initialises `V̇_0 = 0` and says gravity is "added in" on the way back; we let it
///   enter as a fictitious upward acceleration of the base, `V̇_0 = (0, -𝔤)` with
///   `𝔤 = (0, -g, 0)`, which is exactly equivalent to adding every link's weight.
/// - (6.10) transmits the outer wrench with `Ad*_{T_{i,i+1}}`; with `Ad*` the transpose of
///   `Ad` as in (C.4), the map from frame `i+1` to frame `i` is `Ad_{T_{i+1,i}}ᵀ`, the
///   transpose of the adjoint that (6.8) used for link `i+1`. We use that.
/// - (6.9) is used literally: `V̇_i = A_i q̈_i + Ad_{T_{i,i-1}} V̇_{i-1} +
///   ad_{Ad_{T_{i,i-1}} V_{i-1}}(A_i q̇_i)` (equal to Lynch-Park's `ad_{V_i}(A_i) q̇_i`).
///
/// # Discretisation and the joint accelerations
/// `q⁺ = q + τu` (6.13): the joint velocity `u` is held over each interval. The torque
/// `Γ(q, q̇, q̈)` needs velocities and accelerations at the grid points, so the previous
/// control is carried in the state, `x = (q, u_prev)`, and both come from second-order
/// central differences of the joint path through the grid points `q_{k-1}, q_k, q_{k+1}`:
/// `q̇_k = (q_{k+1} − q_{k-1})/(2τ) = (u + u_prev)/2` and
/// `q̈_k = (q_{k+1} − 2q_k + q_{k-1})/τ² = (u − u_prev)/τ`. (The reading `q̇ = u` of the
/// thesis' `Γ(q, u, u̇)` would pair the velocity of the interval ahead, a first-order
/// forward difference, with this central acceleration at the grid point; the central pair
/// is consistent and `O(τ²)`.) At rest `u_prev = 0`.
///
/// # Cost (6.15), (6.19)
/// `ℓ = Q‖x(q) − x*‖² + R‖u‖² + φ S‖Γ‖²` with `Q = 200`, `R = 20`, `S = 1` (§6.5). The
/// parameters are `p = (φ, x*₁, x*₂)`: the preference weight (6.20) of the stage, set by the
/// closed loop from the global time index (see `super::preference`), and the target of the
/// end effector. `φ = 0` gives the regulation MPC of Table 6.3.
///
/// # Path constraint
/// The joint torques `Γ` themselves, so that torque limits can be imposed by path bounds
/// (rows without finite bounds are dropped by the QP layer: the scenarios leave them
/// unbounded, as the thesis does for this model).
#[nmpc_model]
// The model language's loops are index loops over constant ranges.
#[allow(clippy::needless_range_loop)]
pub mod newton_euler {
    /// Number of joints `n`.
    pub const N: usize = 3;
    /// State dimension: joint angles `q` and the previous control `u_prev`.
    pub const NX: usize = 2 * N;
    /// Parameters: `(φ, x*₁, x*₂)`.
    pub const NP: usize = 3;
    /// Sampling time `τ` \[s\] (the thesis does not give one; see the chapter docs).
    pub const TAU: f64 = 0.1;
    /// Rod length `l` \[m\] (§6.4.1).
    pub const LENGTH: f64 = 0.5;
    /// Rod mass `m` \[kg\] (§6.4.1).
    pub const MASS: f64 = 1.0;
    /// Gravitational acceleration `g` \[m/s²\], pointing along `-y`.
    pub const GRAVITY: f64 = 9.81;
    /// Weight `Q` of the end-effector error (§6.5).
    pub const Q_WEIGHT: f64 = 200.0;
    /// Weight `R` of the joint velocities (§6.5).
    pub const R_WEIGHT: f64 = 20.0;
    /// Weight `S` of the joint torques (§6.5).
    pub const S_WEIGHT: f64 = 1.0;

    /// A vector of `R³`.
    pub type Vec3 = [f64; 3];
    /// A 3×3 matrix, row-major.
    pub type Mat3 = [[f64; 3]; 3];
    /// A twist `(ω, v)` or a wrench `(m, f)` (appendix C).
    pub type Vec6 = [f64; 6];
    /// A 6×6 matrix acting on twists or wrenches, row-major.
    pub type Mat6 = [[f64; 6]; 6];
    /// An element `(Θ, b)` of SE(3) (C.1).
    pub type Pose = (Mat3, Vec3);

    /// The identity of SO(3).
    pub fn identity3() -> Mat3 {
        [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    }

    /// `[w]`, the skew-symmetric matrix with `[w] a = w × a` (C.2).
    pub fn skew(w: &Vec3) -> Mat3 {
        [[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]]
    }

    /// The matrix product `AB`.
    pub fn mat3_mul(a: &Mat3, b: &Mat3) -> Mat3 {
        let mut c = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                for k in 0..3 {
                    c[i][j] += a[i][k] * b[k][j];
                }
            }
        }
        c
    }

    /// `Aw`.
    pub fn mat3_vec(a: &Mat3, w: &Vec3) -> Vec3 {
        let mut out = [0.0; 3];
        for i in 0..3 {
            for k in 0..3 {
                out[i] += a[i][k] * w[k];
            }
        }
        out
    }

    /// `Aᵀ`.
    pub fn transpose3(a: &Mat3) -> Mat3 {
        let mut t = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                t[i][j] = a[j][i];
            }
        }
        t
    }

    /// `a × b`.
    pub fn cross(a: &Vec3, b: &Vec3) -> Vec3 {
        mat3_vec(&skew(a), b)
    }

    /// The group product `(Θ₁, b₁)(Θ₂, b₂) = (Θ₁Θ₂, Θ₁b₂ + b₁)` of SE(3) (C.1).
    pub fn compose(a: &Pose, b: &Pose) -> Pose {
        let rb = mat3_vec(&a.0, &b.1);
        (
            mat3_mul(&a.0, &b.0),
            [rb[0] + a.1[0], rb[1] + a.1[1], rb[2] + a.1[2]],
        )
    }

    /// The inverse `(Θ, b)⁻¹ = (Θᵀ, −Θᵀb)`.
    pub fn inverse(t: &Pose) -> Pose {
        let rt = transpose3(&t.0);
        let rb = mat3_vec(&rt, &t.1);
        (rt, [-rb[0], -rb[1], -rb[2]])
    }

    /// A pure translation by `b`.
    pub fn translation(b: &Vec3) -> Pose {
        (identity3(), *b)
    }

    /// `e^{[S]θ}` for a screw `S = (ω, v)` with `‖ω‖ = 1` (a revolute joint, case (i) of
    /// (6.3)): `(Θ, (I − Θ)(ω × v) + ωωᵀv θ)`, Rodrigues' `Θ = I + sin θ[ω] + (1 − cos θ)[ω]²`.
    pub fn exp_screw(s: &Vec6, theta: f64) -> Pose {
        let w = [s[0], s[1], s[2]];
        let v = [s[3], s[4], s[5]];
        let wx = skew(&w);
        let wx2 = mat3_mul(&wx, &wx);
        let (sn, cs) = (theta.sin(), theta.cos());
        let mut rot = identity3();
        for i in 0..3 {
            for j in 0..3 {
                rot[i][j] += sn * wx[i][j] + (1.0 - cs) * wx2[i][j];
            }
        }
        let axis_point = cross(&w, &v);
        let pitch = w[0] * v[0] + w[1] * v[1] + w[2] * v[2];
        let turned = mat3_vec(&rot, &axis_point);
        let mut b = [0.0; 3];
        for i in 0..3 {
            b[i] = axis_point[i] - turned[i] + w[i] * pitch * theta;
        }
        (rot, b)
    }

    /// `Ad_X = [[Θ, 0], [[b]Θ, Θ]]` of `X = (Θ, b)` (C.3): maps twists in the coordinates of
    /// the frame `X` describes into those of the frame it is described in.
    pub fn adjoint(t: &Pose) -> Mat6 {
        let br = mat3_mul(&skew(&t.1), &t.0);
        let mut ad = [[0.0; 6]; 6];
        for i in 0..3 {
            for j in 0..3 {
                ad[i][j] = t.0[i][j];
                ad[i + 3][j + 3] = t.0[i][j];
                ad[i + 3][j] = br[i][j];
            }
        }
        ad
    }

    /// `ad_V = [[[ω], 0], [[v], [ω]]]` of `V = (ω, v)` (C.5), so `ad_V(Y) = [V, Y]`.
    pub fn lie_bracket_matrix(twist: &Vec6) -> Mat6 {
        let w = skew(&[twist[0], twist[1], twist[2]]);
        let v = skew(&[twist[3], twist[4], twist[5]]);
        let mut ad = [[0.0; 6]; 6];
        for i in 0..3 {
            for j in 0..3 {
                ad[i][j] = w[i][j];
                ad[i + 3][j + 3] = w[i][j];
                ad[i + 3][j] = v[i][j];
            }
        }
        ad
    }

    /// `Aw`.
    pub fn mat6_vec(a: &Mat6, w: &Vec6) -> Vec6 {
        let mut out = [0.0; 6];
        for i in 0..6 {
            for k in 0..6 {
                out[i] += a[i][k] * w[k];
            }
        }
        out
    }

    /// `Aᵀw`: the dual maps `Ad*` (C.4) and `ad*` (C.6) are the transposes of `Ad`, `ad`.
    pub fn mat6_t_vec(a: &Mat6, w: &Vec6) -> Vec6 {
        let mut out = [0.0; 6];
        for i in 0..6 {
            for k in 0..6 {
                out[i] += a[k][i] * w[k];
            }
        }
        out
    }

    /// Position of joint `i` (0-based) in frame `i-1` at the home position: the base
    /// frame sits at joint 1, the other frames half a rod beyond their joint.
    pub fn joint_in_parent(i: usize) -> Vec3 {
        if i == 0 {
            [0.0, 0.0, 0.0]
        } else {
            [0.5 * LENGTH, 0.0, 0.0]
        }
    }

    /// `M_i = T_{i-1,i}(0)` (6.2) for `i = 0..N` (0-based; `i = N` is the end-effector
    /// frame): a translation along `x` from frame `i-1` to the centre of mass of link `i`
    /// (to the tip for `i = N`).
    pub fn home(i: usize) -> Pose {
        if i == N {
            translation(&[0.5 * LENGTH, 0.0, 0.0])
        } else {
            let j = joint_in_parent(i);
            translation(&[j[0] + 0.5 * LENGTH, j[1], j[2]])
        }
    }

    /// `S_i` (6.3): the screw axis of joint `i` in frame `i-1`, `ω = z`, `v = −ω × r`.
    pub fn screw_in_parent(i: usize) -> Vec6 {
        let w = [0.0, 0.0, 1.0];
        let v = cross(&w, &joint_in_parent(i));
        [w[0], w[1], w[2], -v[0], -v[1], -v[2]]
    }

    /// `A_i = Ad_{M_i⁻¹}(S_i)`: the same screw axis in frame `i`.
    pub fn screw_in_link(i: usize) -> Vec6 {
        mat6_vec(&adjoint(&inverse(&home(i))), &screw_in_parent(i))
    }

    /// `T_{i-1,i}(q_i) = e^{[S_i] q_i} M_i` (6.2), (6.7).
    pub fn link_pose(i: usize, q: f64) -> Pose {
        compose(&exp_screw(&screw_in_parent(i), q), &home(i))
    }

    /// The spatial inertia `I_i` of a thin rod along `x` about its centre of mass, in the
    /// `(ω, v)` order: `diag(0, ml²/12, ml²/12, m, m, m)`.
    pub fn spatial_inertia() -> Mat6 {
        let rod = MASS * LENGTH * LENGTH / 12.0;
        let diagonal = [0.0, rod, rod, MASS, MASS, MASS];
        let mut g = [[0.0; 6]; 6];
        for k in 0..6 {
            g[k][k] = diagonal[k];
        }
        g
    }

    /// Joint torques `Γ = h(q, q̇, q̈)` by the recursive Newton-Euler algorithm
    /// (6.6)-(6.11), no load at the end effector (`W_{n+1} = 0`).
    pub fn torques(q: &[f64; N], qd: &[f64; N], qdd: &[f64; N]) -> [f64; N] {
        let inertia = spatial_inertia();
        // Forward recursion (6.7)-(6.9), from the base outwards. `to_link[i]` is
        // Ad_{T_{i,i-1}} = Ad_{T_{i-1,i}⁻¹}, kept for the backward recursion.
        let mut to_link = [[[0.0; 6]; 6]; N];
        let mut twist = [[0.0; 6]; N];
        let mut accel = [[0.0; 6]; N];
        let mut v_prev = [0.0; 6];
        let mut a_prev = [0.0, 0.0, 0.0, 0.0, GRAVITY, 0.0];
        for i in 0..N {
            let ad_inv = adjoint(&inverse(&link_pose(i, q[i])));
            let a = screw_in_link(i);
            let carried = mat6_vec(&ad_inv, &v_prev);
            let mut joint_twist = [0.0; 6];
            let mut v = [0.0; 6];
            for k in 0..6 {
                joint_twist[k] = a[k] * qd[i];
                v[k] = carried[k] + joint_twist[k];
            }
            let carried_accel = mat6_vec(&ad_inv, &a_prev);
            let bracket = mat6_vec(&lie_bracket_matrix(&carried), &joint_twist);
            let mut dv = [0.0; 6];
            for k in 0..6 {
                dv[k] = a[k] * qdd[i] + carried_accel[k] + bracket[k];
            }
            to_link[i] = ad_inv;
            twist[i] = v;
            accel[i] = dv;
            v_prev = v;
            a_prev = dv;
        }
        // Backward recursion (6.10)-(6.11), from the tip inwards.
        let mut gamma = [0.0; N];
        let mut wrench = [0.0; 6];
        for i in (0..N).rev() {
            let mut transmitted = [0.0; 6];
            if i + 1 < N {
                transmitted = mat6_t_vec(&to_link[i + 1], &wrench);
            }
            let momentum = mat6_vec(&inertia, &twist[i]);
            let gyroscopic = mat6_t_vec(&lie_bracket_matrix(&twist[i]), &momentum);
            let inertial = mat6_vec(&inertia, &accel[i]);
            for k in 0..6 {
                wrench[k] = transmitted[k] + inertial[k] - gyroscopic[k];
            }
            let a = screw_in_link(i);
            let mut t = 0.0;
            for k in 0..6 {
                t += a[k] * wrench[k];
            }
            gamma[i] = t;
        }
        gamma
    }

    /// The end-effector position `x(q) = g(q)`: the translation of
    /// `T_{0,4} = T_{0,1} T_{1,2} T_{2,3} M_4` (6.5), in the plane.
    pub fn end_effector(q: &[f64; N]) -> [f64; 2] {
        let mut t = link_pose(0, q[0]);
        for i in 1..N {
            t = compose(&t, &link_pose(i, q[i]));
        }
        t = compose(&t, &home(N));
        [t.1[0], t.1[1]]
    }

    /// The joint angles, velocities and accelerations of the stage: `q` and the central
    /// differences `q̇ = (u + u_prev)/2`, `q̈ = (u − u_prev)/τ`.
    pub fn joint_motion(x: &[f64; NX], u: &[f64; N]) -> ([f64; N], [f64; N], [f64; N]) {
        let mut q = [0.0; N];
        let mut qd = [0.0; N];
        let mut qdd = [0.0; N];
        for i in 0..N {
            q[i] = x[i];
            qd[i] = 0.5 * (u[i] + x[N + i]);
            qdd[i] = (u[i] - x[N + i]) / TAU;
        }
        (q, qd, qdd)
    }

    /// The joint torques `Γ` of the stage (the grid point at the start of the interval).
    pub fn stage_torques(x: &[f64; NX], u: &[f64; N]) -> [f64; N] {
        let (q, qd, qdd) = joint_motion(x, u);
        torques(&q, &qd, &qdd)
    }

    /// `q⁺ = q + τu` (6.13), `u_prev⁺ = u`.
    #[dynamics(discrete)]
    pub fn f(x: [f64; NX], u: [f64; N], _p: [f64; NP]) -> [f64; NX] {
        let mut next = [0.0; NX];
        for i in 0..N {
            next[i] = x[i] + TAU * u[i];
            next[N + i] = u[i];
        }
        next
    }

    /// `ℓ = Q‖x(q) − x*‖² + R‖u‖² + φ S‖Γ‖²` (6.19) with `p = (φ, x*₁, x*₂)`.
    #[stage_cost]
    pub fn l(x: [f64; NX], u: [f64; N], p: [f64; NP]) -> f64 {
        let (q, qd, qdd) = joint_motion(&x, &u);
        let gamma = torques(&q, &qd, &qdd);
        let tip = end_effector(&q);
        let mut cost = Q_WEIGHT * ((tip[0] - p[1]).powi(2) + (tip[1] - p[2]).powi(2));
        for i in 0..N {
            cost += R_WEIGHT * u[i] * u[i] + p[0] * S_WEIGHT * gamma[i] * gamma[i];
        }
        cost
    }

    /// The joint torques `Γ`, for optional torque limits.
    #[path_constraint]
    pub fn torque(x: [f64; NX], u: [f64; N], _p: [f64; NP]) -> [f64; N] {
        stage_torques(&x, &u)
    }
}
