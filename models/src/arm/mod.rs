//! Chapter 6: the torque-minimising planar 3R arm, with the Newton-Euler model
//! ([`newton_euler`], §6.2-§6.5) and the Lagrangian model ([`lagrangian`], §6.6), the
//! sigmoid preference function ([`preference`], (6.19)-(6.20)) and the closed loops of
//! Tables 6.3 and 6.4 ([`run()`], [`cases`]).
//!
//! # The system
//! Three thin rods of `m = 1` kg and `l = 0.5` m (§6.4.1) in the vertical `x-y` plane,
//! gravity `g = 9.81` m/s² along `-y`, `q = 0` the arm stretched along `+x`. The target of
//! the end effector is `x* = (0.5, 0.5)` m; no orientation is asked for, so the arm is
//! redundant and free to settle where holding it costs little torque.
//!
//! # Choices where the thesis is silent
//! | what | choice | why |
//! |---|---|---|
//! | sampling time `τ` | 0.1 s | a 2 s prediction at `N = 20`; the regulation figures of Table 6.3 lie between those of τ = 0.05 s and 0.1 s (the peak grows roughly like 1/τ) |
//! | horizon `N` | 20 | issue 7's benchmark size; the effort changes by 2% from `N` = 20 to 40 (by 20% at `N` = 10) |
//! | gravity | along `-y`, `V̇_0 = (0, -𝔤)` | a vertical plane (the arm "falls" in Table 6.1, trial 2) |
//! | link frames | at the centres of mass | diagonal spatial inertias |
//! | joint accelerations (NE) | state `(q, u_prev)`, central differences `q̇ = (u + u_prev)/2`, `q̈ = (u − u_prev)/τ` | consistent second-order differences at the grid points |
//! | `U` (NE) | joint speeds within ±π rad/s | a typical joint speed limit |
//! | `U` (Lagrangian) | joint torques within ±40 Nm | twice the largest holding torque |
//! | `Q`, `X` | unbounded | revolute joints without stops; no obstacles |
//! | `k` in `φ(k)` | global step `n` + stage `j` | see [`preference`] |
//! | cost sum | `Σ_{k=0}^{N-1} ℓ(x_k, u_k)`, no terminal cost | the runtime's reading of `Σ_{k=1}^N` (as for eqs. 2.5 and 5.7: the `N` stages from the measured state); §6.1 asks for no terminal cost or constraint |
//! | effort | `E = Σ τ‖Γ_n‖²` \[Nm²s\] with `S = I` | (6.12) for the piecewise-constant torque record; the thesis prints Nm², and the plain sum `Σ‖Γ_n‖²` is reported too |
//! | SQP | tolerance `10⁻⁴`, cost Hessians (exact for NE), clipped, Riccati QPs | [`run::solver_settings`] |
//!
//! # Corrections of the thesis' equations
//! See the docs of [`newton_euler`]: the screw axes of (6.8)-(6.11) are those of frame `i`,
//! `A_i = Ad_{M_i⁻¹} S_i` (the thesis writes `S_i`, the axis in frame `i−1` of (6.2)); the
//! wrench is carried inwards by `Ad_{T_{i+1,i}}ᵀ` (the thesis' `Ad*_{T_{i,i+1}}` with (C.4)
//! maps the other way); gravity enters as the base acceleration, not as `V̇_0 = 0` (6.6).
//! The Lagrangian forward dynamics (6.26) reads `M⁻¹(Γ − C − G)`; it is `M⁻¹(Γ − Cq̇ − G)`.

mod lagrangian_model;
mod newton_euler_model;
pub mod preference;
pub mod run;

pub use lagrangian_model::lagrangian;
pub use newton_euler_model::newton_euler;
pub use run::{run, ArmSettings, Backend, Formulation, Objective};

use crate::scenario::{Case, ScenarioRun};

/// Scenario of Table 6.3: dual objective against regulation from `q₀ = 0`.
pub const DUAL_VS_REGULATION: &str = "ch6-dual-vs-regulation";
/// Scenario of Table 6.4 and Figs. 6.6-6.7: the dual controllers from six initial poses.
pub const POSES: &str = "ch6-poses";

/// The initial poses `q₀ = (kπ/3, 0, 0)`, `k = 0..5`, of Table 6.4 (the arm stretched at
/// six angles, at rest).
pub fn table_6_4_poses() -> [[f64; 3]; 6] {
    std::array::from_fn(|k| [k as f64 * std::f64::consts::PI / 3.0, 0.0, 0.0])
}

/// The labels of [`table_6_4_poses`].
const POSE_LABELS: [&str; 6] = ["0", "π/3", "2π/3", "π", "4π/3", "5π/3"];

/// Table 6.3 (Newton-Euler model, `q₀ = 0`): error \[m\], effort \[Nm²\], peak \[Nm\] of the
/// dual and the regulation controller.
pub const TABLE_6_3: [(Objective, [f64; 3]); 2] = [
    (Objective::Dual, [0.001, 164.3, 14.3]),
    (Objective::Regulation, [0.0003, 1929.0, 89.8]),
];

/// Table 6.4, per pose of [`table_6_4_poses`]: peak \[Nm\], effort \[Nm²\] and time per solve
/// \[s\] of the dual controller with the Lagrangian ("dynamic") model, then with the
/// Newton-Euler model.
pub const TABLE_6_4: [([f64; 3], [f64; 3]); 6] = [
    ([20.8, 646.0, 0.081], [23.9, 389.0, 0.043]),
    ([12.8, 291.0, 0.097], [16.4, 710.0, 0.072]),
    ([16.9, 198.0, 0.049], [12.0, 159.0, 0.040]),
    ([15.3, 408.0, 0.137], [20.8, 293.0, 0.042]),
    ([14.0, 348.0, 0.088], [16.5, 491.0, 0.044]),
    ([18.4, 486.0, 0.088], [13.8, 707.0, 0.038]),
];

fn formulation_name(f: Formulation) -> &'static str {
    match f {
        Formulation::NewtonEuler => "Newton-Euler",
        Formulation::Lagrangian => "Lagrangian",
    }
}

fn objective_name(o: Objective) -> &'static str {
    match o {
        Objective::Dual => "dual",
        Objective::Regulation => "regulation",
    }
}

/// Sets the thesis' figure of metric `name` (if the run has it).
fn set_thesis(run: &mut ScenarioRun, name: &str, value: f64) {
    if let Some(m) = run.metrics.iter_mut().find(|m| m.name == name) {
        m.thesis = Some(value);
    }
}

/// A case of `scenario` running `settings`, with the thesis' figures `thesis`
/// (`(metric, value)` pairs).
fn case(
    scenario: &'static str,
    label: String,
    settings: ArmSettings,
    thesis: Vec<(&'static str, f64)>,
) -> Case {
    let name = label.clone();
    Case::new(scenario, label, move |length| {
        let mut r = run(&settings.clone().with_length(length))?;
        r.scenario = scenario.into();
        r.label = name.clone();
        for (metric, value) in &thesis {
            set_thesis(&mut r, metric, *value);
        }
        Ok(r)
    })
}

/// The closed-loop cases of chapter 6:
/// - [`DUAL_VS_REGULATION`] (Table 6.3): both objectives with both models from `q₀ = 0`;
///   the thesis' figures are those of the Newton-Euler model (it gives none for the
///   Lagrangian one here);
/// - [`POSES`] (Table 6.4, Figs. 6.6-6.7): the dual controller of each model from each pose
///   of [`table_6_4_poses`].
///
/// The pose `q₀ = 0` of Table 6.4 is the run of Table 6.3's "Dual" row, for which the two
/// tables print different figures (389 vs 164.3 Nm², 23.9 vs 14.3 Nm); each case carries
/// its own table's.
pub fn cases() -> Vec<Case> {
    let mut cases = Vec::new();
    for formulation in [Formulation::NewtonEuler, Formulation::Lagrangian] {
        for (objective, [error, effort, peak]) in TABLE_6_3 {
            let label = format!(
                "{}, {}, q0 = (0, 0, 0)",
                formulation_name(formulation),
                objective_name(objective)
            );
            let thesis = if formulation == Formulation::NewtonEuler {
                vec![("error", error), ("effort", effort), ("peak torque", peak)]
            } else {
                Vec::new()
            };
            let settings = ArmSettings::new(formulation, objective, [0.0; 3]);
            cases.push(case(DUAL_VS_REGULATION, label, settings, thesis));
        }
    }
    for formulation in [Formulation::NewtonEuler, Formulation::Lagrangian] {
        for (k, q0) in table_6_4_poses().into_iter().enumerate() {
            let label = format!(
                "{}, dual, q0 = ({}, 0, 0)",
                formulation_name(formulation),
                POSE_LABELS[k]
            );
            let (lagrangian, newton_euler) = TABLE_6_4[k];
            let [peak, effort, time] = match formulation {
                Formulation::NewtonEuler => newton_euler,
                Formulation::Lagrangian => lagrangian,
            };
            let thesis = vec![
                ("peak torque", peak),
                ("effort", effort),
                ("mean solve time", time),
            ];
            let settings = ArmSettings::new(formulation, Objective::Dual, q0);
            cases.push(case(POSES, label, settings, thesis));
        }
    }
    cases
}
